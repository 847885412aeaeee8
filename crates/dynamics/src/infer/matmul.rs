//! Small dense products for the training passes, on the `gemm` crate's microkernels (the ones
//! burn's CPU backend uses), single-threaded: the passes run one chunk of Gaussians per rayon
//! task, so the order of every sum depends only on the matrix sizes.

/// How a matrix operand is stored.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stored {
    /// Row-major as the product uses it.
    AsIs,
    /// Row-major as its transpose (a `rows x cols` operand held as `cols x rows`).
    Transposed,
}

/// `(row stride, column stride)` of a `rows x cols` operand stored `how`.
fn strides(rows: usize, cols: usize, how: Stored) -> (isize, isize) {
    match how {
        Stored::AsIs => (cols as isize, 1),
        Stored::Transposed => (1, rows as isize),
    }
}

/// `c = a b` (or `c += a b` when `accumulate`), with `c` row-major `m x n`, `a` an `m x k`
/// operand and `b` a `k x n` one, each stored as given.
///
/// # Panics
/// When a slice is shorter than its matrix (a caller's bug, never the user's input).
#[allow(clippy::too_many_arguments)]
pub fn matmul(
    c: &mut [f32],
    accumulate: bool,
    a: &[f32],
    a_stored: Stored,
    b: &[f32],
    b_stored: Stored,
    m: usize,
    n: usize,
    k: usize,
) {
    assert!(c.len() >= m * n, "matmul: c holds {} of {m} x {n}", c.len());
    assert!(a.len() >= m * k, "matmul: a holds {} of {m} x {k}", a.len());
    assert!(b.len() >= k * n, "matmul: b holds {} of {k} x {n}", b.len());
    if m == 0 || n == 0 {
        return;
    }
    if k == 0 {
        if !accumulate {
            c[..m * n].fill(0.0);
        }
        return;
    }
    let (a_rs, a_cs) = strides(m, k, a_stored);
    let (b_rs, b_cs) = strides(k, n, b_stored);
    // SAFETY: the three pointers address `m x n`, `m x k` and `k x n` matrices inside their
    // slices (the lengths are checked above and the strides stay within them), `c` does not
    // alias `a` or `b` (it is borrowed mutably), and the product runs on this thread only.
    unsafe {
        gemm::gemm(
            m,
            n,
            k,
            c.as_mut_ptr(),
            1,
            n as isize,
            accumulate,
            a.as_ptr(),
            a_cs,
            a_rs,
            b.as_ptr(),
            b_cs,
            b_rs,
            1.0,
            1.0,
            false,
            false,
            false,
            gemm::Parallelism::None,
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn naive(
        a: &[f32],
        at: Stored,
        b: &[f32],
        bt: Stored,
        m: usize,
        n: usize,
        k: usize,
    ) -> Vec<f32> {
        let get = |x: &[f32], how: Stored, rows: usize, cols: usize, i: usize, j: usize| match how {
            Stored::AsIs => x[i * cols + j],
            Stored::Transposed => x[j * rows + i],
        };
        let mut c = vec![0.0f32; m * n];
        for i in 0..m {
            for j in 0..n {
                c[i * n + j] = (0..k)
                    .map(|p| get(a, at, m, k, i, p) as f64 * get(b, bt, k, n, p, j) as f64)
                    .sum::<f64>() as f32;
            }
        }
        c
    }

    #[test]
    fn products_of_every_layout_equal_the_naive_ones() {
        let (m, n, k) = (37, 19, 23);
        let a: Vec<f32> = (0..m * k)
            .map(|i| ((i * 7919) % 101) as f32 / 50.0 - 1.0)
            .collect();
        let b: Vec<f32> = (0..k * n)
            .map(|i| ((i * 104_729) % 97) as f32 / 48.0 - 1.0)
            .collect();
        for at in [Stored::AsIs, Stored::Transposed] {
            for bt in [Stored::AsIs, Stored::Transposed] {
                let want = naive(&a, at, &b, bt, m, n, k);
                let mut c = vec![0.5f32; m * n];
                matmul(&mut c, false, &a, at, &b, bt, m, n, k);
                let mut acc = vec![0.5f32; m * n];
                matmul(&mut acc, true, &a, at, &b, bt, m, n, k);
                for i in 0..m * n {
                    // k = 23 products of magnitude <= 1 summed in float32: a few 1e-6.
                    assert!((c[i] - want[i]).abs() < 1e-5, "{at:?} {bt:?} [{i}]");
                    assert!(
                        (acc[i] - 0.5 - want[i]).abs() < 1e-5,
                        "{at:?} {bt:?} += [{i}]"
                    );
                }
            }
        }
    }
}
