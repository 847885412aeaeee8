//! Stable least-significant-digit radix sort of (u32 key, u32 value) pairs.

/// Sorts `vals` by `keys` ascending, stably (equal keys keep their input order).
/// Both slices are permuted together; `scratch` buffers are reused between calls.
pub fn radix_sort_pairs(
    keys: &mut Vec<u32>,
    vals: &mut Vec<u32>,
    tmp_k: &mut Vec<u32>,
    tmp_v: &mut Vec<u32>,
) {
    let n = keys.len();
    debug_assert_eq!(n, vals.len());
    tmp_k.resize(n, 0);
    tmp_v.resize(n, 0);
    const BITS: u32 = 11;
    const BUCKETS: usize = 1 << BITS;
    let mut shift = 0u32;
    while shift < 32 {
        let mut count = [0u32; BUCKETS];
        for &k in keys.iter() {
            count[((k >> shift) as usize) & (BUCKETS - 1)] += 1;
        }
        // Skip a pass where every key has the same digit.
        if count.iter().any(|&c| c as usize == n) {
            shift += BITS;
            continue;
        }
        let mut sum = 0u32;
        for c in count.iter_mut() {
            let v = *c;
            *c = sum;
            sum += v;
        }
        for i in 0..n {
            let k = keys[i];
            let d = ((k >> shift) as usize) & (BUCKETS - 1);
            let dst = count[d] as usize;
            count[d] += 1;
            tmp_k[dst] = k;
            tmp_v[dst] = vals[i];
        }
        std::mem::swap(keys, tmp_k);
        std::mem::swap(vals, tmp_v);
        shift += BITS;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sorts_stably() {
        let mut s = 12345u64;
        let mut keys: Vec<u32> = (0..5000)
            .map(|_| {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                ((s >> 33) as u32) % 700
            })
            .collect();
        let mut vals: Vec<u32> = (0..5000).collect();
        let mut expect: Vec<(u32, u32)> = keys.iter().copied().zip(vals.iter().copied()).collect();
        expect.sort_by_key(|p| p.0);
        let (mut a, mut b) = (Vec::new(), Vec::new());
        radix_sort_pairs(&mut keys, &mut vals, &mut a, &mut b);
        let got: Vec<(u32, u32)> = keys.into_iter().zip(vals).collect();
        assert_eq!(got, expect);
    }
}
