//! Texture class of a garment region: solid, striped, checked, dotted or patterned, from the
//! high-pass lightness variance, the gradient-orientation histogram and the shape of the
//! minority-colour blobs.

use common::colour::rgb8_to_lab;

/// High-pass lightness standard deviation (L units) below which a region is solid.
const SOLID_STD: f32 = 5.0;
/// Gradient magnitude (L units per pixel, Sobel / 8) counted as an edge.
const EDGE: f32 = 3.0;

/// Classifies the texture of the pixels where `mask` is true (row-major `w` x `h`).
pub fn classify_texture(rgb: &image::RgbImage, mask: &[bool]) -> &'static str {
    let (w, h) = (rgb.width() as usize, rgb.height() as usize);
    let l: Vec<f32> = rgb.pixels().map(|p| rgb8_to_lab(p.0)[0]).collect();
    // Interior: mask pixels whose 5x5 neighbourhood is all mask (no region-boundary edges).
    let interior = erode(mask, w, h, 2);
    let count = interior.iter().filter(|&&m| m).count();
    if count < 64 {
        return "solid";
    }
    let blur = box_blur_masked(&l, mask, w, h, 4);
    let mut var = 0.0f64;
    for i in (0..w * h).filter(|&i| interior[i]) {
        var += ((l[i] - blur[i]) as f64).powi(2);
    }
    let std = (var / count as f64).sqrt() as f32;
    if std < SOLID_STD {
        return "solid";
    }
    let mut hist = [0.0f32; 8];
    for y in 1..h - 1 {
        for x in 1..w - 1 {
            let i = y * w + x;
            if !interior[i] {
                continue;
            }
            let gx = (l[i - w + 1] + 2.0 * l[i + 1] + l[i + w + 1])
                - (l[i - w - 1] + 2.0 * l[i - 1] + l[i + w - 1]);
            let gy = (l[i + w - 1] + 2.0 * l[i + w] + l[i + w + 1])
                - (l[i - w - 1] + 2.0 * l[i - w] + l[i - w + 1]);
            let m = (gx * gx + gy * gy).sqrt() / 8.0;
            if m < EDGE {
                continue;
            }
            let a = gy.atan2(gx).rem_euclid(std::f32::consts::PI);
            let b = ((a / std::f32::consts::PI * 8.0 + 0.5) as usize) % 8;
            hist[b] += m;
        }
    }
    let total: f32 = hist.iter().sum();
    if total <= 0.0 {
        return "solid";
    }
    let band = |b: usize| (hist[(b + 7) % 8] + hist[b] + hist[(b + 1) % 8]) / total;
    let (best, best_share) = (0..8)
        .map(|b| (b, band(b)))
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .unwrap_or((0, 0.0));
    let perp = band((best + 4) % 8);
    if best_share > 0.62 && perp < 0.2 {
        return "striped";
    }
    if dotted(&l, &blur, &interior, w, h) {
        return "dotted";
    }
    if best_share + perp > 0.8 && perp > 0.25 {
        return "checked";
    }
    "patterned"
}

/// Many small compact blobs of the minority lightness class.
fn dotted(l: &[f32], blur: &[f32], interior: &[bool], w: usize, h: usize) -> bool {
    let idx: Vec<usize> = (0..w * h).filter(|&i| interior[i]).collect();
    let above = idx.iter().filter(|&&i| l[i] > blur[i]).count();
    let minority_bright = above * 2 < idx.len();
    let minority: Vec<bool> = (0..w * h)
        .map(|i| {
            interior[i]
                && ((l[i] > blur[i] + 3.0) == minority_bright)
                && (l[i] - blur[i]).abs() > 3.0
        })
        .collect();
    let total_minority = minority.iter().filter(|&&m| m).count();
    if total_minority == 0 {
        return false;
    }
    let mut seen = vec![false; w * h];
    let (mut blobs, mut blob_px) = (0usize, 0usize);
    let mut stack = Vec::new();
    for s in 0..w * h {
        if !minority[s] || seen[s] {
            continue;
        }
        seen[s] = true;
        stack.push(s);
        let (mut n, mut x0, mut x1, mut y0, mut y1) = (0usize, w, 0, h, 0);
        while let Some(i) = stack.pop() {
            n += 1;
            let (y, x) = (i / w, i % w);
            x0 = x0.min(x);
            x1 = x1.max(x);
            y0 = y0.min(y);
            y1 = y1.max(y);
            for j in [i.wrapping_sub(1), i + 1, i.wrapping_sub(w), i + w] {
                if j < w * h
                    && minority[j]
                    && !seen[j]
                    && (j / w).abs_diff(y) + (j % w).abs_diff(x) == 1
                {
                    seen[j] = true;
                    stack.push(j);
                }
            }
        }
        let (bw, bh) = (x1 - x0 + 1, y1 - y0 + 1);
        let fill = n as f32 / (bw * bh) as f32;
        let aspect = bw.max(bh) as f32 / bw.min(bh) as f32;
        if n >= 4 && n * 100 < idx.len() && fill > 0.45 && aspect < 2.2 {
            blobs += 1;
            blob_px += n;
        }
    }
    blobs >= 8 && blob_px * 10 >= total_minority * 6 && total_minority * 100 < idx.len() * 35
}

/// Binary erosion with a (2r+1)^2 square.
fn erode(mask: &[bool], w: usize, h: usize, r: usize) -> Vec<bool> {
    let mut out = vec![false; w * h];
    for y in r..h.saturating_sub(r) {
        for x in r..w.saturating_sub(r) {
            out[y * w + x] = (y - r..=y + r).all(|yy| (x - r..=x + r).all(|xx| mask[yy * w + xx]));
        }
    }
    out
}

/// Mean of `v` over the mask pixels in a (2r+1)^2 window (0 outside the mask).
fn box_blur_masked(v: &[f32], mask: &[bool], w: usize, h: usize, r: usize) -> Vec<f32> {
    // Summed-area tables of masked values and counts.
    let mut s = vec![0.0f64; (w + 1) * (h + 1)];
    let mut c = vec![0u32; (w + 1) * (h + 1)];
    for y in 0..h {
        for x in 0..w {
            let i = y * w + x;
            let (m, val) = if mask[i] { (1, v[i] as f64) } else { (0, 0.0) };
            let k = (y + 1) * (w + 1) + x + 1;
            s[k] = val + s[k - 1] + s[k - w - 1] - s[k - w - 2];
            c[k] = m + c[k - 1] + c[k - w - 1] - c[k - w - 2];
        }
    }
    let mut out = vec![0.0f32; w * h];
    for y in 0..h {
        for x in 0..w {
            if !mask[y * w + x] {
                continue;
            }
            let (x0, x1, y0, y1) = (
                x.saturating_sub(r),
                (x + r + 1).min(w),
                y.saturating_sub(r),
                (y + r + 1).min(h),
            );
            let at = |yy: usize, xx: usize| yy * (w + 1) + xx;
            let sum = s[at(y1, x1)] - s[at(y0, x1)] - s[at(y1, x0)] + s[at(y0, x0)];
            let n = c[at(y1, x1)] + c[at(y0, x0)] - c[at(y0, x1)] - c[at(y1, x0)];
            out[y * w + x] = (sum / n.max(1) as f64) as f32;
        }
    }
    out
}
