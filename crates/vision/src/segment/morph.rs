//! Label-image morphology: majority filtering, connected components, small-component removal
//! and hole filling.

use super::SegLabel;

/// One pass of a 3x3 majority (mode) filter over the foreground; background stays background
/// and no pixel becomes background. Ties keep the centre label.
pub fn majority_filter(labels: &[SegLabel], w: usize, h: usize) -> Vec<SegLabel> {
    use rayon::prelude::*;
    let mut out = labels.to_vec();
    out.par_chunks_exact_mut(w.max(1))
        .enumerate()
        .for_each(|(y, row)| {
            for (x, o) in row.iter_mut().enumerate() {
                let c = labels[y * w + x];
                if c == SegLabel::Background {
                    continue;
                }
                let mut counts = [0u8; 6];
                for yy in y.saturating_sub(1)..(y + 2).min(h) {
                    for xx in x.saturating_sub(1)..(x + 2).min(w) {
                        counts[labels[yy * w + xx] as usize] += 1;
                    }
                }
                counts[0] = 0;
                let mut best = c;
                for l in SegLabel::ALL {
                    if counts[l as usize] > counts[best as usize] {
                        best = l;
                    }
                }
                *o = best;
            }
        });
    out
}

/// 4-connected components of equal labels: component id per pixel and each component's
/// (label, size).
pub fn components(labels: &[SegLabel], w: usize, h: usize) -> (Vec<u32>, Vec<(SegLabel, usize)>) {
    let mut id = vec![u32::MAX; w * h];
    let mut info = Vec::new();
    let mut stack = Vec::new();
    for start in 0..w * h {
        if id[start] != u32::MAX {
            continue;
        }
        let l = labels[start];
        let c = info.len() as u32;
        id[start] = c;
        stack.push(start);
        let mut size = 0;
        while let Some(i) = stack.pop() {
            size += 1;
            let (y, x) = (i / w, i % w);
            let mut nb = [usize::MAX; 4];
            if x > 0 {
                nb[0] = i - 1;
            }
            if x + 1 < w {
                nb[1] = i + 1;
            }
            if y > 0 {
                nb[2] = i - w;
            }
            if y + 1 < h {
                nb[3] = i + w;
            }
            for j in nb {
                if j != usize::MAX && id[j] == u32::MAX && labels[j] == l {
                    id[j] = c;
                    stack.push(j);
                }
            }
        }
        info.push((l, size));
    }
    (id, info)
}

/// Relabels foreground components smaller than `min_size` pixels with the label they share
/// the longest border with (ignoring background); repeated until stable (at most 4 passes).
pub fn remove_small(labels: &mut [SegLabel], w: usize, h: usize, min_size: usize) {
    for _ in 0..4 {
        let (id, info) = components(labels, w, h);
        let mut border: Vec<[u32; 6]> = vec![[0; 6]; info.len()];
        for y in 0..h {
            for x in 0..w {
                let i = y * w + x;
                let ci = id[i] as usize;
                if info[ci].1 >= min_size || info[ci].0 == SegLabel::Background {
                    continue;
                }
                let mut add = |j: usize| {
                    if id[j] != id[i] {
                        border[ci][labels[j] as usize] += 1;
                    }
                };
                if x > 0 {
                    add(i - 1);
                }
                if x + 1 < w {
                    add(i + 1);
                }
                if y > 0 {
                    add(i - w);
                }
                if y + 1 < h {
                    add(i + w);
                }
            }
        }
        let mut target: Vec<Option<SegLabel>> = vec![None; info.len()];
        for (ci, b) in border.iter().enumerate() {
            let (l, size) = info[ci];
            if size >= min_size || l == SegLabel::Background {
                continue;
            }
            let best = SegLabel::ALL[1..]
                .iter()
                .copied()
                .filter(|&c| c != l)
                .max_by_key(|&c| (b[c as usize], std::cmp::Reverse(c as u8)));
            if let Some(c) = best.filter(|&c| b[c as usize] > 0) {
                target[ci] = Some(c);
            }
        }
        if target.iter().all(Option::is_none) {
            return;
        }
        for (l, &c) in labels.iter_mut().zip(&id) {
            if let Some(t) = target[c as usize] {
                *l = t;
            }
        }
    }
}

/// Fills components (of any foreground label other than `label`) that touch only `label`
/// (never the background or the image border) and are smaller than `max_size`, unless
/// `keep(pixel)` says the component should stay.
pub fn fill_holes(
    labels: &mut [SegLabel],
    w: usize,
    h: usize,
    label: SegLabel,
    max_size: usize,
    keep: impl Fn(usize) -> bool,
) {
    let (id, info) = components(labels, w, h);
    let mut enclosed = vec![true; info.len()];
    let mut kept = vec![0usize; info.len()];
    for y in 0..h {
        for x in 0..w {
            let i = y * w + x;
            let ci = id[i] as usize;
            if info[ci].0 == label || info[ci].0 == SegLabel::Background {
                enclosed[ci] = false;
                continue;
            }
            if keep(i) {
                kept[ci] += 1;
            }
            if x == 0 || y == 0 || x + 1 == w || y + 1 == h {
                enclosed[ci] = false;
                continue;
            }
            for j in [i - 1, i + 1, i - w, i + w] {
                if id[j] != id[i] && labels[j] != label {
                    enclosed[ci] = false;
                }
            }
        }
    }
    for (l, &c) in labels.iter_mut().zip(&id) {
        let c = c as usize;
        if enclosed[c] && info[c].1 < max_size && kept[c] * 3 < info[c].1 {
            *l = label;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn small_islands_and_holes_go() {
        let (w, h) = (8, 8);
        let mut l = vec![SegLabel::Upper; w * h];
        l[3 * w + 3] = SegLabel::Skin;
        l[0] = SegLabel::Background;
        let mut a = l.clone();
        remove_small(&mut a, w, h, 3);
        assert_eq!(a[3 * w + 3], SegLabel::Upper);
        assert_eq!(a[0], SegLabel::Background);
        let mut b = l.clone();
        fill_holes(&mut b, w, h, SegLabel::Upper, 10, |_| false);
        assert_eq!(b[3 * w + 3], SegLabel::Upper);
        let mut c = l;
        fill_holes(&mut c, w, h, SegLabel::Upper, 10, |_| true);
        assert_eq!(c[3 * w + 3], SegLabel::Skin);
        let f = majority_filter(&c, w, h);
        assert_eq!(f[3 * w + 3], SegLabel::Upper);
    }
}
