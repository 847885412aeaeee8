//! Darken-only shading target, reliability mask and the shading loss (Eq. 18-19).

use train::loss::shading::ShadingMasks;
use train::loss::shading::{
    background_band, luminance, reliability_mask, shading_loss, shading_target, ShadingParams,
};
use train::TrainError;

/// The garment mask alone (no background band).
fn gm(garment: &[f32]) -> ShadingMasks<'_> {
    ShadingMasks {
        garment,
        person: None,
    }
}

const W: usize = 24;
const H: usize = 20;
const N: usize = W * H;

/// The project's SplitMix64 (`common::rng`).
use common::SplitMix64 as Rng;

fn grey(v: f32) -> [f32; 3] {
    [v, v, v]
}

#[test]
fn luminance_is_rec709() {
    let y = luminance(&[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.5, 0.5, 0.5]);
    assert_eq!(y.len(), 4);
    assert!((y[0] - 0.2126).abs() < 1e-7);
    assert!((y[1] - 0.7152).abs() < 1e-7);
    assert!((y[2] - 0.0722).abs() < 1e-7);
    assert!((y[3] - 0.5).abs() < 1e-6);
}

#[test]
fn target_is_darken_only() {
    let p = ShadingParams::default();
    let base: Vec<f32> = [
        grey(0.5),
        grey(0.5),
        grey(0.5),
        grey(0.5),
        grey(0.0),
        [0.6, 0.3, 0.2],
    ]
    .concat();
    let frame: Vec<f32> = [
        grey(0.5),        // equal: 1
        grey(0.25),       // darker: 0.5
        grey(0.9),        // brighter: clamped to 1
        grey(0.01),       // much darker: clamped to s_min
        grey(0.0),        // black base and frame: 0 / eps -> s_min
        [0.3, 0.15, 0.1], // half the colour: 0.5
    ]
    .concat();
    let s = shading_target(&frame, &base, &p).unwrap();
    assert_eq!(s[0], 1.0);
    assert!((s[1] - 0.5).abs() < 1e-6);
    assert_eq!(s[2], 1.0);
    assert_eq!(s[3], p.s_min);
    assert_eq!(s[4], p.s_min);
    assert!((s[5] - 0.5).abs() < 1e-6);
    // Random images: never above 1, never below s_min, 1 exactly where equal.
    let mut r = Rng(1);
    let base: Vec<f32> = (0..N * 3).map(|_| r.next_f64() as f32).collect();
    let frame: Vec<f32> = (0..N * 3).map(|_| r.next_f64() as f32).collect();
    let s = shading_target(&frame, &base, &p).unwrap();
    assert!(s.iter().all(|&v| (p.s_min..=1.0).contains(&v)));
    let s = shading_target(&base, &base, &p).unwrap();
    assert!(s
        .iter()
        .zip(luminance(&base))
        .all(|(&v, y)| v == 1.0 || y < p.eps));
}

/// A flat grey base with a garment rectangle, a dark patch and a striped patch inside it.
fn scene() -> (Vec<f32>, Vec<f32>) {
    let mut base = vec![0.5f32; N * 3];
    let mut mask = vec![0.0f32; N];
    for i in 3..17 {
        for j in 2..22 {
            mask[i * W + j] = 1.0;
        }
    }
    // Dark patch rows 6-8, cols 5-7.
    for i in 6..9 {
        for j in 5..8 {
            for c in 0..3 {
                base[(i * W + j) * 3 + c] = 0.02;
            }
        }
    }
    // Stripes (texture) rows 10-14, cols 14-19: alternating columns 0.2 / 0.8.
    for i in 10..15 {
        for j in 14..20 {
            let v = if j % 2 == 0 { 0.2 } else { 0.8 };
            for c in 0..3 {
                base[(i * W + j) * 3 + c] = v;
            }
        }
    }
    (base, mask)
}

#[test]
fn reliability_mask_excludes_boundaries_dark_and_texture() {
    let (base, mask) = scene();
    let p = ShadingParams::default();
    assert_eq!(p.erode, 2);
    let r = reliability_mask(&base, &mask, W, H, &p).unwrap();
    let at = |i: usize, j: usize| r[i * W + j];
    // Outside the garment and within 2 px of its border: 0.
    assert_eq!(at(1, 10), 0.0);
    assert_eq!(at(3, 10), 0.0);
    assert_eq!(at(4, 10), 0.0);
    assert_eq!(at(10, 2), 0.0);
    assert_eq!(at(10, 3), 0.0);
    assert_eq!(at(10, 21), 0.0);
    // Two pixels in: reliable.
    assert_eq!(at(5, 10), 1.0);
    assert_eq!(at(10, 4), 1.0);
    assert_eq!(at(14, 10), 1.0);
    // Dark pixels and their high-gradient rim: 0.
    for i in 6..9 {
        for j in 5..8 {
            assert_eq!(at(i, j), 0.0, "dark ({i}, {j})");
        }
    }
    assert_eq!(at(7, 8), 0.0, "gradient next to the dark patch");
    assert_eq!(at(7, 10), 1.0, "flat beyond the rim");
    // Stripes: 0.
    for i in 10..15 {
        for j in 14..20 {
            assert_eq!(at(i, j), 0.0, "texture ({i}, {j})");
        }
    }
    // Flat interior: 1.
    assert_eq!(at(12, 9), 1.0);
    let count: f32 = r.iter().sum();
    assert!(count > 50.0, "{count} reliable pixels");
    assert!(r.iter().all(|&v| v == 0.0 || v == 1.0));
}

#[test]
fn shading_loss_gradient_matches_finite_differences() {
    let (base, mask) = scene();
    let p = ShadingParams::default();
    let mut r = Rng(2);
    // Frame darker than the base by a random factor (plus some brighter pixels).
    let frame: Vec<f32> = base
        .chunks(3)
        .flat_map(|c| {
            let k = 0.3 + 0.9 * r.next_f64() as f32;
            [c[0] * k, c[1] * k, c[2] * k]
        })
        .collect();
    let s_hat: Vec<f32> = (0..N).map(|_| (0.2 + 0.8 * r.next_f64()) as f32).collect();
    let (l, g) = shading_loss(&s_hat, &frame, &base, gm(&mask), W, H, &p).unwrap();
    assert!(l > 0.0 && l.is_finite());
    let reliable = reliability_mask(&base, &mask, W, H, &p).unwrap();
    // SmoothL1 is piecewise quadratic / linear, so central differences are exact (up to the
    // f64 loss rounding, ~1e-16 / step, and the f32 rounding of the returned gradient,
    // relative 6e-8) except where `s_hat - S*` lies within a step of +-beta: there the
    // second derivative jumps by 1/beta and the error is at most step / (2 beta) per unit
    // gradient (~1.2e-3 relative for step 2^-12, beta 0.1).
    let star = shading_target(&frame, &base, &p).unwrap();
    let step = 1.0f32 / 4096.0;
    let (mut err, mut err_kink, mut gmax) = (0.0f64, 0.0f64, 0.0f64);
    for k in 0..N {
        let mut sp = s_hat.clone();
        sp[k] += step;
        let lp = shading_loss(&sp, &frame, &base, gm(&mask), W, H, &p)
            .unwrap()
            .0;
        let xp = sp[k] as f64;
        sp[k] = s_hat[k] - step;
        let lm = shading_loss(&sp, &frame, &base, gm(&mask), W, H, &p)
            .unwrap()
            .0;
        let xm = sp[k] as f64;
        let fd = (lp - lm) / (xp - xm);
        let e = (fd - g[k] as f64).abs();
        let x = (s_hat[k] - star[k]).abs();
        if (x - p.beta).abs() <= step {
            err_kink = err_kink.max(e);
        } else {
            err = err.max(e);
        }
        gmax = gmax.max((g[k] as f64).abs());
        if reliable[k] == 0.0 {
            assert_eq!(g[k], 0.0);
        }
    }
    println!(
        "shading: max |grad - fd| = {err:.3e} ({err_kink:.3e} at SmoothL1 knees), \
         max |grad| = {gmax:.3e}, relative {:.3e}",
        err / gmax
    );
    assert!(gmax > 0.0);
    assert!(err <= 1e-6 * gmax, "{err:.3e} vs {gmax:.3e}");
    assert!(err_kink <= 2e-3 * gmax, "{err_kink:.3e} vs {gmax:.3e}");
}

#[test]
fn perfect_prediction_gives_zero_loss() {
    let (base, mask) = scene();
    let p = ShadingParams::default();
    let frame: Vec<f32> = base.iter().map(|v| v * 0.6).collect();
    let star = shading_target(&frame, &base, &p).unwrap();
    let (l, g) = shading_loss(&star, &frame, &base, gm(&mask), W, H, &p).unwrap();
    assert_eq!(l, 0.0);
    assert!(g.iter().all(|&v| v == 0.0));
    // An empty garment mask: zero, not NaN.
    let (l, _) = shading_loss(&vec![0.5; N], &frame, &base, gm(&vec![0.0; N]), W, H, &p).unwrap();
    assert_eq!(l, 0.0);
}

#[test]
fn size_mismatches_are_invalid() {
    let (base, mask) = scene();
    let p = ShadingParams::default();
    let s = vec![1.0f32; N];
    let cases = [
        shading_loss(&s[..N - 1], &base, &base, gm(&mask), W, H, &p),
        shading_loss(&s, &base[..N * 3 - 3], &base, gm(&mask), W, H, &p),
        shading_loss(&s, &base, &base, gm(&mask[..N - 1]), W, H, &p),
        shading_loss(
            &s,
            &base,
            &base,
            gm(&mask),
            W,
            H,
            &ShadingParams {
                beta: 0.0,
                ..ShadingParams::default()
            },
        ),
    ];
    for c in cases {
        assert!(matches!(c, Err(TrainError::Invalid(_))), "{c:?}");
    }
}

/// Brute-force `B`: within `band` (Chebyshev) of a garment pixel and no garment pixel (with
/// `band_over_body`) or no person pixel (without) within `erode`.
fn band_brute(garment: &[f32], person: &[f32], w: usize, h: usize, p: &ShadingParams) -> Vec<f32> {
    let excluded = if p.band_over_body { garment } else { person };
    let near = |m: &[f32], i: usize, j: usize, r: usize| {
        (i.saturating_sub(r)..(i + r + 1).min(h))
            .any(|a| (j.saturating_sub(r)..(j + r + 1).min(w)).any(|b| m[a * w + b] > 0.5))
    };
    let mut out = vec![0.0; w * h];
    for i in 0..h {
        for j in 0..w {
            if near(garment, i, j, p.background_band) && !near(excluded, i, j, p.erode) {
                out[i * w + j] = 1.0;
            }
        }
    }
    out
}

#[test]
fn background_band_matches_brute_force_and_targets_one() {
    let (w, h) = (48usize, 40usize);
    let n = w * h;
    let p = ShadingParams {
        background_band: 6,
        ..ShadingParams::default()
    };
    // 8 px over background and body by default, all zeros when off; a saved run without the
    // fields reads back as off (and as background only).
    assert_eq!(ShadingParams::default().background_band, 8);
    assert!(ShadingParams::default().band_over_body);
    let old: ShadingParams = serde_json::from_str(r#"{"erode": 2}"#).unwrap();
    assert_eq!(old.background_band, 0);
    assert!(!old.band_over_body);
    let background_only = ShadingParams {
        band_over_body: false,
        ..p.clone()
    };
    let mut rng = Rng(7);
    for trial in 0..4 {
        // A random garment blob inside a person blob grown by a random margin.
        let (ci, cj) = (
            10 + (rng.next_f64() * 20.0) as usize,
            10 + (rng.next_f64() * 28.0) as usize,
        );
        let (ri, rj) = (
            3 + (rng.next_f64() * 6.0) as usize,
            3 + (rng.next_f64() * 8.0) as usize,
        );
        let grow = trial;
        let mut garment = vec![0.0f32; n];
        let mut person = vec![0.0f32; n];
        for i in 0..h {
            for j in 0..w {
                let (di, dj) = (i.abs_diff(ci), j.abs_diff(cj));
                if di <= ri && dj <= rj {
                    garment[i * w + j] = 1.0;
                }
                if di <= ri + grow && dj <= rj + grow + 4 {
                    person[i * w + j] = 1.0;
                }
            }
        }
        let bg = background_band(&garment, &person, w, h, &background_only).unwrap();
        assert_eq!(
            bg,
            band_brute(&garment, &person, w, h, &background_only),
            "trial {trial}"
        );
        assert!(
            bg.iter().any(|&v| v > 0.0),
            "trial {trial}: the band is empty"
        );
        assert!(bg.iter().zip(&person).all(|(&v, &q)| v == 0.0 || q == 0.0));
        // Over the body too: a superset, never on the garment, and on the body ring wherever
        // the person is wider than the garment by more than the erosion.
        let b = background_band(&garment, &person, w, h, &p).unwrap();
        assert_eq!(b, band_brute(&garment, &person, w, h, &p), "trial {trial}");
        assert!(b.iter().zip(&bg).all(|(&v, &u)| v >= u));
        assert!(b.iter().zip(&garment).all(|(&v, &q)| v == 0.0 || q == 0.0));
        if grow > p.erode {
            assert!(
                b.iter().zip(&person).any(|(&v, &q)| v > 0.0 && q > 0.0),
                "trial {trial}: the band misses the body"
            );
        }
        let off = ShadingParams {
            background_band: 0,
            ..ShadingParams::default()
        };
        assert!(background_band(&garment, &person, w, h, &off)
            .unwrap()
            .iter()
            .all(|&v| v == 0.0));

        // The loss: a band pixel darkened to 0.5 is pulled back towards 1 with the linear
        // SmoothL1 slope over |R u B|; the rest of the band at 1 and R at S* cost nothing.
        let base = vec![0.5f32; n * 3];
        let frame: Vec<f32> = base.iter().map(|v| v * 0.8).collect();
        let star = shading_target(&frame, &base, &p).unwrap();
        let reliable = reliability_mask(&base, &garment, w, h, &p).unwrap();
        let mut s_hat: Vec<f32> = (0..n)
            .map(|k| if b[k] > 0.0 { 1.0 } else { star[k] })
            .collect();
        let masks = ShadingMasks {
            garment: &garment,
            person: Some(&person),
        };
        let (l0, _) = shading_loss(&s_hat, &frame, &base, masks, w, h, &p).unwrap();
        assert_eq!(l0, 0.0);
        let k = b.iter().position(|&v| v > 0.0).unwrap();
        s_hat[k] = 0.5;
        let (l, g) = shading_loss(&s_hat, &frame, &base, masks, w, h, &p).unwrap();
        let z = reliable.iter().chain(&b).map(|&v| v as f64).sum::<f64>() + p.norm_eps as f64;
        assert!((l - (0.5 - 0.5 * p.beta as f64) / z).abs() < 1e-9, "{l}");
        assert!(
            (g[k] as f64 + 1.0 / z).abs() < 1e-7 / z,
            "{} vs {}",
            g[k],
            -1.0 / z
        );
        assert!(g.iter().enumerate().all(|(q, &v)| q == k || v == 0.0));
        // Without the person mask the same pixel is outside R and costs nothing.
        let (l, _) = shading_loss(&s_hat, &frame, &base, gm(&garment), w, h, &p).unwrap();
        assert_eq!(l, 0.0);
    }
    // Sizes are checked.
    assert!(matches!(
        background_band(&[0.0; 4], &[0.0; 3], 2, 2, &p),
        Err(TrainError::Invalid(_))
    ));
}
