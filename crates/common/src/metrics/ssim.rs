//! SSIM (Wang et al. 2004) with a Gaussian window, as scikit-image's
//! `structural_similarity(gaussian_weights=True, sigma=1.5, use_sample_covariance=False,
//! data_range=1)`: an 11x11 separable Gaussian (sigma 1.5, truncated at 3.5 sigma), K1 = 0.01,
//! K2 = 0.03, the SSIM map averaged over the pixels at least 5 from the border and over the
//! channels. Images are row-major, channel-interleaved f32 in [0, 1]. No dependencies.

/// Gaussian sigma of the window.
pub const SIGMA: f32 = 1.5;
/// Window radius (11x11 window).
pub const RADIUS: usize = 5;
/// Stabiliser constants (data range 1).
pub const K1: f32 = 0.01;
/// See [`K1`].
pub const K2: f32 = 0.03;

fn kernel() -> [f32; 2 * RADIUS + 1] {
    let mut k = [0.0f32; 2 * RADIUS + 1];
    let mut s = 0.0f64;
    let mut kd = [0.0f64; 2 * RADIUS + 1];
    for (i, v) in kd.iter_mut().enumerate() {
        let x = i as f64 - RADIUS as f64;
        *v = (-0.5 * x * x / (SIGMA as f64 * SIGMA as f64)).exp();
        s += *v;
    }
    for (o, v) in k.iter_mut().zip(kd) {
        *o = (v / s) as f32;
    }
    k
}

/// Index with symmetric ("reflect", d c b a | a b c d) boundary handling (scikit-image's
/// `mode="reflect"` of the Gaussian filter).
pub fn reflect(i: isize, n: usize) -> usize {
    let n = n as isize;
    let mut i = i;
    loop {
        if i < 0 {
            i = -i - 1;
        } else if i >= n {
            i = 2 * n - i - 1;
        } else {
            return i as usize;
        }
    }
}

/// Separable Gaussian blur of a single-channel image.
fn blur(src: &[f32], w: usize, h: usize, k: &[f32], tmp: &mut [f32], dst: &mut [f32]) {
    let r = RADIUS as isize;
    for y in 0..h {
        for x in 0..w {
            let mut s = 0.0f32;
            for (t, kv) in k.iter().enumerate() {
                s += kv * src[y * w + reflect(x as isize + t as isize - r, w)];
            }
            tmp[y * w + x] = s;
        }
    }
    for y in 0..h {
        for x in 0..w {
            let mut s = 0.0f32;
            for (t, kv) in k.iter().enumerate() {
                s += kv * tmp[reflect(y as isize + t as isize - r, h) * w + x];
            }
            dst[y * w + x] = s;
        }
    }
}

/// The SSIM map of one channel (`w * h`).
pub fn ssim_map_channel(a: &[f32], b: &[f32], w: usize, h: usize) -> Vec<f32> {
    assert_eq!(a.len(), w * h, "ssim: image a has the wrong size");
    assert_eq!(b.len(), w * h, "ssim: image b has the wrong size");
    let k = kernel();
    let n = w * h;
    let mut tmp = vec![0.0f32; n];
    let mut mu_a = vec![0.0f32; n];
    let mut mu_b = vec![0.0f32; n];
    let mut e_aa = vec![0.0f32; n];
    let mut e_bb = vec![0.0f32; n];
    let mut e_ab = vec![0.0f32; n];
    blur(a, w, h, &k, &mut tmp, &mut mu_a);
    blur(b, w, h, &k, &mut tmp, &mut mu_b);
    let prod: Vec<f32> = a.iter().map(|v| v * v).collect();
    blur(&prod, w, h, &k, &mut tmp, &mut e_aa);
    let prod: Vec<f32> = b.iter().map(|v| v * v).collect();
    blur(&prod, w, h, &k, &mut tmp, &mut e_bb);
    let prod: Vec<f32> = a.iter().zip(b).map(|(x, y)| x * y).collect();
    blur(&prod, w, h, &k, &mut tmp, &mut e_ab);
    let c1 = K1 * K1;
    let c2 = K2 * K2;
    (0..n)
        .map(|i| {
            let (ma, mb) = (mu_a[i], mu_b[i]);
            let va = e_aa[i] - ma * ma;
            let vb = e_bb[i] - mb * mb;
            let cov = e_ab[i] - ma * mb;
            ((2.0 * ma * mb + c1) * (2.0 * cov + c2)) / ((ma * ma + mb * mb + c1) * (va + vb + c2))
        })
        .collect()
}

/// The per-pixel SSIM map averaged over the channels of `c`-channel interleaved images.
pub fn ssim_map(a: &[f32], b: &[f32], w: usize, h: usize, c: usize) -> Vec<f32> {
    assert_eq!(a.len(), w * h * c, "ssim: image a has the wrong size");
    assert_eq!(b.len(), w * h * c, "ssim: image b has the wrong size");
    let mut acc = vec![0.0f32; w * h];
    for ch in 0..c {
        let pa: Vec<f32> = a.iter().skip(ch).step_by(c).copied().collect();
        let pb: Vec<f32> = b.iter().skip(ch).step_by(c).copied().collect();
        for (o, v) in acc.iter_mut().zip(ssim_map_channel(&pa, &pb, w, h)) {
            *o += v / c as f32;
        }
    }
    acc
}

/// Mean SSIM as scikit-image computes it: the map with a [`RADIUS`]-pixel border cropped,
/// averaged (in f64) over pixels and channels. Images smaller than 11x11 give NaN.
pub fn ssim(a: &[f32], b: &[f32], w: usize, h: usize, c: usize) -> f32 {
    if w <= 2 * RADIUS || h <= 2 * RADIUS {
        return f32::NAN;
    }
    let m = ssim_map(a, b, w, h, c);
    let mut s = 0.0f64;
    let mut n = 0usize;
    for y in RADIUS..h - RADIUS {
        for x in RADIUS..w - RADIUS {
            s += m[y * w + x] as f64;
            n += 1;
        }
    }
    (s / n as f64) as f32
}

/// Mean of the SSIM map over the pixels where `mask` is set (a region SSIM; NaN when empty).
pub fn ssim_masked(a: &[f32], b: &[f32], w: usize, h: usize, c: usize, mask: &[bool]) -> f32 {
    assert_eq!(mask.len(), w * h, "ssim: mask has the wrong size");
    let m = ssim_map(a, b, w, h, c);
    let mut s = 0.0f64;
    let mut n = 0usize;
    for (v, &k) in m.iter().zip(mask) {
        if k {
            s += *v as f64;
            n += 1;
        }
    }
    if n == 0 {
        f32::NAN
    } else {
        (s / n as f64) as f32
    }
}
