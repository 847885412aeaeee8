//! Image metrics, one home for all: PSNR, SSIM (scikit-image's conventions) and, with the
//! `lpips` feature, LPIPS(alex) as a differentiable burn graph.
//!
//! Images are row-major, channel-interleaved f32 with values in [0, 1]; masks are row-major
//! `bool`, one per pixel.

#[cfg(feature = "lpips")]
pub mod lpips;
pub mod ssim;

pub use ssim::{ssim, ssim_map, ssim_masked};

/// PSNR in dB for data range 1 over all values of two equally long images:
/// `10 log10(1 / MSE)`, accumulated in f64 in index order. Identical images give `+inf`.
///
/// # Panics
///
/// When `a` and `b` differ in length.
pub fn psnr(a: &[f32], b: &[f32]) -> f64 {
    assert_eq!(a.len(), b.len(), "psnr: images differ in size");
    let se: f64 = a
        .iter()
        .zip(b)
        .map(|(x, y)| (f64::from(*x) - f64::from(*y)).powi(2))
        .sum();
    10.0 * (a.len().max(1) as f64 / se).log10()
}

/// PSNR in dB for data range 1 between two 3-channel interleaved images over the pixels where
/// `mask` is set (times the 3 channels). Identical pixels give `+inf`; an empty mask gives NaN.
///
/// # Panics
///
/// When `a` and `b` differ in length or `mask` does not hold one entry per 3-channel pixel.
pub fn psnr_masked(a: &[f32], b: &[f32], mask: &[bool]) -> f64 {
    assert_eq!(a.len(), b.len(), "psnr: images differ in size");
    assert_eq!(
        a.len(),
        3 * mask.len(),
        "psnr: mask must hold one entry per pixel"
    );
    let (mut se, mut n) = (0.0f64, 0usize);
    for ((pa, pb), _) in a
        .chunks_exact(3)
        .zip(b.chunks_exact(3))
        .zip(mask)
        .filter(|(_, &m)| m)
    {
        for (x, y) in pa.iter().zip(pb) {
            se += (f64::from(*x) - f64::from(*y)).powi(2);
        }
        n += 3;
    }
    if n == 0 {
        return f64::NAN;
    }
    10.0 * (n as f64 / se).log10()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn psnr_of_a_known_error() {
        // A constant error of 0.1 is an MSE of 0.01: 20 dB.
        let a = vec![0.5f32; 12];
        let b = vec![0.6f32; 12];
        assert!((psnr(&a, &b) - 20.0).abs() < 1e-4);
        assert_eq!(psnr(&a, &a), f64::INFINITY);
    }

    #[test]
    fn masked_psnr_reads_only_the_masked_pixels() {
        let a = vec![0.5f32; 12];
        let mut b = a.clone();
        b[0..3].copy_from_slice(&[0.9, 0.9, 0.9]);
        b[3..6].copy_from_slice(&[0.6, 0.6, 0.6]);
        let m = [false, true, false, false];
        assert!((psnr_masked(&a, &b, &m) - 20.0).abs() < 1e-4);
        assert!(psnr_masked(&a, &b, &[false; 4]).is_nan());
    }
}
