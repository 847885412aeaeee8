//! Image-space loss terms: values and analytic gradients against central finite differences.
//!
//! The images are built so that no L1 kink is crossed by a finite-difference step: the
//! difference `d = render - target` has a checkerboard sign and a magnitude of at least 0.05,
//! so every `|d|` and every difference of horizontal or vertical neighbours' `d` (the
//! image-gradient term) stays at least 0.05 away from 0, and the anchor's `render - base` the
//! same. Steps are `h = 2^-14` (exact in f32 for values in [2^-10, 2)), and the step actually
//! taken is measured as `(x + h) - (x - h)` in f64.
//!
//! Tolerance: the loss accumulates in f64, so the piecewise-linear terms are exact up to f64
//! rounding of an O(1) sum divided by 2h (~1e-12 absolute, ~1e-9 of the largest entry), below
//! the f32 rounding of the returned gradient (relative 6e-8). The smooth terms add the
//! central-difference truncation error `h^2 f''' / 6`: the worst is the BCE silhouette at
//! alpha = 0.1, `f''' / f' ~ 2 / alpha^2 = 200`, giving `h^2 * 200 / 6 ~ 1.2e-7` relative; SSIM
//! stays below that. The checks allow 1e-5 of the largest gradient entry, ~100x the expected
//! worst case (the measured errors are printed).

use train::loss::image::{image_loss, Anchor, ImageLossWeights, ImageTarget, Silhouette};
use train::TrainError;

const W: usize = 24;
const H: usize = 20;
const N: usize = W * H;
const STEP: f32 = 1.0 / 16384.0;
const REL_TOL: f64 = 1e-5;

/// The project's SplitMix64 (`common::rng`).
use common::SplitMix64 as Rng;

/// Uniform f64 draws in a range for the fixtures.
trait Range64 {
    fn range64(&mut self, lo: f64, hi: f64) -> f64;
}

impl Range64 for Rng {
    fn range64(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next_f64()
    }
}

struct Scene {
    rgb: Vec<f32>,
    alpha: Vec<f32>,
    target: Vec<f32>,
    person: Vec<f32>,
    garment: Vec<f32>,
    base: Vec<f32>,
    reliable: Vec<f32>,
    background: [f32; 3],
}

fn scene(seed: u64) -> Scene {
    let mut r = Rng(seed);
    let background = [0.9f32, 0.85, 0.95];
    // Masks: soft values with exact zeros and ones.
    let mask = |r: &mut Rng| -> f32 {
        let u = r.next_f64();
        if u < 0.2 {
            0.0
        } else if u < 0.45 {
            1.0
        } else {
            r.range64(0.0, 1.0) as f32
        }
    };
    let person: Vec<f32> = (0..N).map(|_| mask(&mut r)).collect();
    let garment: Vec<f32> = (0..N).map(|_| mask(&mut r)).collect();
    let reliable: Vec<f32> = (0..N).map(|_| mask(&mut r)).collect();
    let target: Vec<f32> = (0..N * 3).map(|_| r.range64(0.35, 0.65) as f32).collect();
    let mut rgb = vec![0.0f32; N * 3];
    let mut base = vec![0.0f32; N * 3];
    for i in 0..H {
        for j in 0..W {
            let p = i * W + j;
            let sign = if (i + j) % 2 == 0 { 1.0 } else { -1.0 };
            let m = person[p] as f64;
            for c in 0..3 {
                let tc = m * target[p * 3 + c] as f64 + (1.0 - m) * background[c] as f64;
                // The composited targets lie in [0.35, 0.95], so renders stay in [0.05, 1.25]
                // (values above 1 are fine for the loss).
                let x = (tc + sign * r.range64(0.05, 0.3)) as f32;
                rgb[p * 3 + c] = x;
                // Base: a checkerboard offset from the render, a third of it close to the
                // target (so the derived anchor mask is not empty).
                let bsign = if (i + 2 * j + c) % 2 == 0 { 1.0 } else { -1.0 };
                base[p * 3 + c] = (x as f64 + bsign * r.range64(0.05, 0.2)) as f32;
            }
        }
    }
    // Make some base pixels nearly equal to the target so the derived mask has members.
    for p in (0..N).step_by(3) {
        for c in 0..3 {
            let m = person[p] as f64;
            let tc = m * target[p * 3 + c] as f64 + (1.0 - m) * background[c] as f64;
            let x = rgb[p * 3 + c] as f64;
            // Keep |x - base| >= 0.05 while |base - tc| is small: put base on the far side of
            // tc from x by 0.01.
            let b = tc + 0.01 * (tc - x).signum();
            if (x - b).abs() >= 0.05 {
                base[p * 3 + c] = b as f32;
            }
        }
    }
    let alpha: Vec<f32> = (0..N).map(|_| r.range64(0.1, 0.9) as f32).collect();
    Scene {
        rgb,
        alpha,
        target,
        person,
        garment,
        base,
        reliable,
        background,
    }
}

fn target<'a>(s: &'a Scene, anchor: Option<Anchor<'a>>) -> ImageTarget<'a> {
    ImageTarget {
        width: W,
        height: H,
        rgb: &s.target,
        person_mask: &s.person,
        garment_mask: &s.garment,
        background: s.background,
        anchor,
    }
}

fn only(f: impl FnOnce(&mut ImageLossWeights)) -> ImageLossWeights {
    let mut w = ImageLossWeights {
        l1: 0.0,
        l2: 0.0,
        foreground_l1: 0.0,
        garment_l1: 0.0,
        gradient: 0.0,
        ssim: 0.0,
        silhouette: 0.0,
        silhouette_kind: Silhouette::L2,
        anchor: 0.0,
        anchor_tau: 0.05,
    };
    f(&mut w);
    w
}

/// Max |analytic - central difference| over every rgb and alpha entry, and max |analytic|.
fn fd_check(s: &Scene, anchor: Option<Anchor>, w: &ImageLossWeights) -> (f64, f64) {
    let t = target(s, anchor);
    let base = image_loss(&s.rgb, &s.alpha, &t, w).expect("loss");
    assert!(base.total.is_finite());
    let mut err = 0.0f64;
    let mut gmax = 0.0f64;
    let mut rgb = s.rgb.clone();
    for k in 0..rgb.len() {
        let x = rgb[k];
        rgb[k] = x + STEP;
        let lp = image_loss(&rgb, &s.alpha, &t, w).expect("loss").total;
        let xp = rgb[k] as f64;
        rgb[k] = x - STEP;
        let lm = image_loss(&rgb, &s.alpha, &t, w).expect("loss").total;
        let xm = rgb[k] as f64;
        rgb[k] = x;
        let fd = (lp - lm) / (xp - xm);
        let an = base.dl_drgb[k] as f64;
        err = err.max((fd - an).abs());
        gmax = gmax.max(an.abs());
    }
    let mut alpha = s.alpha.clone();
    for k in 0..alpha.len() {
        let x = alpha[k];
        alpha[k] = x + STEP;
        let lp = image_loss(&s.rgb, &alpha, &t, w).expect("loss").total;
        let xp = alpha[k] as f64;
        alpha[k] = x - STEP;
        let lm = image_loss(&s.rgb, &alpha, &t, w).expect("loss").total;
        let xm = alpha[k] as f64;
        alpha[k] = x;
        let fd = (lp - lm) / (xp - xm);
        let an = base.dl_dalpha[k] as f64;
        err = err.max((fd - an).abs());
        gmax = gmax.max(an.abs());
    }
    (err, gmax)
}

fn assert_fd(name: &str, s: &Scene, anchor: Option<Anchor>, w: &ImageLossWeights) {
    let (err, gmax) = fd_check(s, anchor, w);
    println!(
        "{name}: max |grad - fd| = {err:.3e}, max |grad| = {gmax:.3e}, relative {:.3e}",
        err / gmax.max(1e-30)
    );
    assert!(gmax > 0.0, "{name}: gradient is all zero");
    assert!(
        err <= REL_TOL * gmax,
        "{name}: gradient check failed: {err:.3e} > {REL_TOL:e} * {gmax:.3e}"
    );
}

#[test]
fn l1_terms_gradients_match_finite_differences() {
    let s = scene(1);
    assert_fd("l1", &s, None, &only(|w| w.l1 = 1.0));
    assert_fd("l2", &s, None, &only(|w| w.l2 = 1.0));
    assert_fd("fg_l1", &s, None, &only(|w| w.foreground_l1 = 1.0));
    assert_fd("garment_l1", &s, None, &only(|w| w.garment_l1 = 1.0));
}

#[test]
fn gradient_term_gradient_matches_finite_differences() {
    let s = scene(2);
    assert_fd("gradient", &s, None, &only(|w| w.gradient = 1.0));
}

#[test]
fn ssim_gradient_matches_finite_differences() {
    let s = scene(3);
    assert_fd("ssim", &s, None, &only(|w| w.ssim = 1.0));
}

#[test]
fn silhouette_gradients_match_finite_differences() {
    let s = scene(4);
    assert_fd("silhouette l2", &s, None, &only(|w| w.silhouette = 1.0));
    assert_fd(
        "silhouette bce",
        &s,
        None,
        &only(|w| {
            w.silhouette = 1.0;
            w.silhouette_kind = Silhouette::Bce;
        }),
    );
}

#[test]
fn anchor_gradients_match_finite_differences() {
    let s = scene(5);
    let given = Anchor {
        base_rgb: &s.base,
        reliable: Some(&s.reliable),
    };
    assert_fd(
        "anchor (given mask)",
        &s,
        Some(given),
        &only(|w| w.anchor = 1.0),
    );
    let derived = Anchor {
        base_rgb: &s.base,
        reliable: None,
    };
    assert_fd(
        "anchor (derived mask)",
        &s,
        Some(derived),
        &only(|w| w.anchor = 1.0),
    );
}

#[test]
fn all_terms_together_match_finite_differences() {
    let s = scene(6);
    let a = Anchor {
        base_rgb: &s.base,
        reliable: None,
    };
    assert_fd("default weights", &s, Some(a), &ImageLossWeights::default());
}

#[test]
fn total_is_the_weighted_sum_of_the_terms() {
    let s = scene(7);
    let a = Anchor {
        base_rgb: &s.base,
        reliable: None,
    };
    let w = ImageLossWeights::default();
    let l = image_loss(&s.rgb, &s.alpha, &target(&s, Some(a)), &w).unwrap();
    let names: Vec<&str> = l.terms.iter().map(|t| t.0).collect();
    assert_eq!(
        names,
        [
            "l1",
            "fg_l1",
            "garment_l1",
            "gradient",
            "ssim",
            "silhouette",
            "anchor"
        ]
    );
    let weights = [
        w.l1,
        w.foreground_l1,
        w.garment_l1,
        w.gradient,
        w.ssim,
        w.silhouette,
        w.anchor,
    ];
    let sum: f64 = l
        .terms
        .iter()
        .zip(weights)
        .map(|(t, w)| t.1 * w as f64)
        .sum();
    assert!((sum - l.total).abs() < 1e-12 * l.total.abs().max(1.0));
    for (name, v) in &l.terms {
        assert!(v.is_finite() && *v > 0.0, "{name} = {v}");
    }
    // Deterministic.
    let again = image_loss(&s.rgb, &s.alpha, &target(&s, Some(a)), &w).unwrap();
    assert_eq!(l, again);
}

#[test]
fn render_equal_to_target_gives_zero_loss() {
    let s = scene(8);
    // The composited target as the render, the person mask as alpha.
    let mut rgb = vec![0.0f32; N * 3];
    for p in 0..N {
        for c in 0..3 {
            let m = s.person[p];
            rgb[p * 3 + c] = m * s.target[p * 3 + c] + (1.0 - m) * s.background[c];
        }
    }
    let a = Anchor {
        base_rgb: &rgb,
        reliable: None,
    };
    let l = image_loss(
        &rgb,
        &s.person,
        &target(&s, Some(a)),
        &ImageLossWeights::default(),
    )
    .unwrap();
    // f32 compositing vs the loss's f64 compositing differ by rounding only.
    for (name, v) in &l.terms {
        assert!(v.abs() < 1e-6, "{name} = {v}");
    }
    assert!(l.total.abs() < 1e-6);
}

#[test]
fn ssim_value_matches_the_metric() {
    let s = scene(9);
    let l = image_loss(&s.rgb, &s.alpha, &target(&s, None), &only(|w| w.ssim = 1.0)).unwrap();
    let mut tc = vec![0.0f32; N * 3];
    for p in 0..N {
        for c in 0..3 {
            let m = s.person[p] as f64;
            tc[p * 3 + c] =
                (m * s.target[p * 3 + c] as f64 + (1.0 - m) * s.background[c] as f64) as f32;
        }
    }
    let map = common::metrics::ssim::ssim_map(&s.rgb, &tc, W, H, 3);
    let mean = map.iter().map(|&v| v as f64).sum::<f64>() / N as f64;
    let ours = 1.0 - l.terms[0].1;
    println!("ssim: ours {ours:.8}, common::metrics::ssim {mean:.8}");
    assert!((ours - mean).abs() < 1e-5);
}

#[test]
fn empty_masks_give_zero_terms() {
    let s = scene(10);
    let zeros = vec![0.0f32; N];
    let t = ImageTarget {
        width: W,
        height: H,
        rgb: &s.target,
        person_mask: &zeros,
        garment_mask: &zeros,
        background: s.background,
        anchor: None,
    };
    let w = only(|w| {
        w.foreground_l1 = 1.0;
        w.garment_l1 = 1.0;
        w.gradient = 1.0;
    });
    let l = image_loss(&s.rgb, &s.alpha, &t, &w).unwrap();
    assert_eq!(l.total, 0.0);
    assert!(l.dl_drgb.iter().all(|&g| g == 0.0));
}

#[test]
fn size_mismatches_are_invalid() {
    let s = scene(11);
    let t = target(&s, None);
    let w = ImageLossWeights::default();
    let bad = [
        image_loss(&s.rgb[..N * 3 - 3], &s.alpha, &t, &w),
        image_loss(&s.rgb, &s.alpha[..N - 1], &t, &w),
        image_loss(
            &s.rgb,
            &s.alpha,
            &ImageTarget {
                garment_mask: &s.garment[..N - 1],
                ..t
            },
            &w,
        ),
        image_loss(
            &s.rgb,
            &s.alpha,
            &target(
                &s,
                Some(Anchor {
                    base_rgb: &s.base[..3],
                    reliable: None,
                }),
            ),
            &w,
        ),
        image_loss(
            &s.rgb,
            &s.alpha,
            &t,
            &ImageLossWeights {
                ssim: -1.0,
                ..ImageLossWeights::default()
            },
        ),
    ];
    for r in bad {
        assert!(matches!(r, Err(TrainError::Invalid(_))), "{r:?}");
    }
}

#[test]
fn ssim_over_several_row_bands_matches_the_metric_and_finite_differences() {
    // The SSIM passes work in bands of 32 rows: a 37 x 75 image has three (the last 11 rows),
    // so the blur's halo reaches across two band edges. The value against the metric, the
    // gradient against central differences at every entry of the rows around the edges.
    let (w, h) = (37usize, 75usize);
    let n = w * h;
    let mut r = Rng::scrambled(21);
    let rgb: Vec<f32> = (0..n * 3).map(|_| r.range(0.05, 0.95)).collect();
    let tgt: Vec<f32> = (0..n * 3).map(|_| r.range(0.05, 0.95)).collect();
    let ones = vec![1.0f32; n];
    let t = ImageTarget {
        width: w,
        height: h,
        rgb: &tgt,
        person_mask: &ones,
        garment_mask: &ones,
        background: [1.0; 3],
        anchor: None,
    };
    let wts = only(|w| w.ssim = 1.0);
    let base = image_loss(&rgb, &ones, &t, &wts).expect("loss");
    let map = common::metrics::ssim::ssim_map(&rgb, &tgt, w, h, 3);
    let mean = map.iter().map(|&v| v as f64).sum::<f64>() / n as f64;
    assert!(
        (1.0 - base.total - mean).abs() < 1e-5,
        "{} vs {mean}",
        1.0 - base.total
    );
    let mut err = 0.0f64;
    let mut gmax = 0.0f64;
    let mut x = rgb.clone();
    for y in [0usize, 30, 31, 32, 33, 63, 64, 65, 74] {
        for k in (y * w * 3)..((y + 1) * w * 3) {
            let v = x[k];
            x[k] = v + STEP;
            let lp = image_loss(&x, &ones, &t, &wts).expect("loss").total;
            let xp = x[k] as f64;
            x[k] = v - STEP;
            let lm = image_loss(&x, &ones, &t, &wts).expect("loss").total;
            let xm = x[k] as f64;
            x[k] = v;
            let fd = (lp - lm) / (xp - xm);
            let an = base.dl_drgb[k] as f64;
            err = err.max((fd - an).abs());
            gmax = gmax.max(an.abs());
        }
    }
    println!("ssim over bands: max |grad - fd| = {err:.3e}, max |grad| = {gmax:.3e}");
    assert!(gmax > 0.0);
    assert!(
        err <= REL_TOL * gmax,
        "{err:.3e} > {REL_TOL:e} * {gmax:.3e}"
    );
}
