//! The backward of `Animator::frame_into` (`avatar::animate::backward`) against central finite
//! differences of the forward (and of the whole frame, animator + rasterizer) along random
//! directions. Each check also shows it would catch a broken gradient: the same comparison
//! against a zeroed and a sign-flipped gradient must fail.

use avatar::animate::backward::{lbs_frames, residual_grads, ResidualGrads, SlotTable};
use avatar::animate::cameras::CameraPath;
use avatar::{Animator, AnimatorOptions, GarmentResidual};
use render::{Camera, RenderOptions};

struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f32 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 40) as f32 / (1u64 << 24) as f32) * 2.0 - 1.0
    }
}

/// L = sum(w_rgb * rgb) + sum(w_a * alpha) for fixed random weights.
fn loss(
    anim: &Animator,
    pose: &body::Pose,
    r: &GarmentResidual,
    cam: &Camera,
    w: &[f32],
    wa: &[f32],
) -> f64 {
    let cloud = anim.frame(pose, Some(r)).unwrap();
    let out = render::render(&cloud, cam, &RenderOptions::default()).unwrap();
    let a: f64 = out
        .rgb
        .data
        .iter()
        .zip(w)
        .map(|(x, y)| (*x as f64) * (*y as f64))
        .sum();
    let b: f64 = out
        .alpha
        .data
        .iter()
        .zip(wa)
        .map(|(x, y)| (*x as f64) * (*y as f64))
        .sum();
    a + b
}

fn residual(ng: usize, k3: usize, rng: &mut Rng, scale: f32) -> GarmentResidual {
    GarmentResidual {
        dx: (0..ng)
            .map(|_| [0; 3].map(|_| 0.01 * scale * rng.next()))
            .collect(),
        d_logit_opacity: (0..ng).map(|_| 0.2 * scale * rng.next()).collect(),
        d_log_scale: (0..ng)
            .map(|_| [0; 3].map(|_| 0.1 * scale * rng.next()))
            .collect(),
        d_rotation: (0..ng)
            .map(|_| [0; 4].map(|_| 0.1 * scale * rng.next()))
            .collect(),
        d_sh: (0..ng * k3)
            .map(|k| {
                if k % k3 < 3 {
                    0.2 * scale * rng.next()
                } else {
                    0.0
                }
            })
            .collect(),
        shading_gain: (0..ng).map(|_| 0.8 + 0.1 * scale * rng.next()).collect(),
    }
}

fn dot(g: &ResidualGrads, d: &GarmentResidual, k3: usize) -> f64 {
    let mut s = 0.0f64;
    for i in 0..g.dx.len() {
        for c in 0..3 {
            s += (g.dx[i][c] * d.dx[i][c]) as f64;
            s += (g.d_log_scale[i][c] * d.d_log_scale[i][c]) as f64;
            s += (g.d_sh_dc[i][c] * d.d_sh[i * k3 + c]) as f64;
        }
        for c in 0..4 {
            s += (g.d_rotation[i][c] * d.d_rotation[i][c]) as f64;
        }
        s += (g.d_logit_opacity[i] * d.d_logit_opacity[i]) as f64;
        s += (g.gain[i] * d.shading_gain[i]) as f64;
    }
    s
}

fn add(r: &GarmentResidual, d: &GarmentResidual, e: f32) -> GarmentResidual {
    let v3 = |a: &[[f32; 3]], b: &[[f32; 3]]| {
        a.iter()
            .zip(b)
            .map(|(x, y)| [0, 1, 2].map(|c| x[c] + e * y[c]))
            .collect()
    };
    GarmentResidual {
        dx: v3(&r.dx, &d.dx),
        d_logit_opacity: r
            .d_logit_opacity
            .iter()
            .zip(&d.d_logit_opacity)
            .map(|(x, y)| x + e * y)
            .collect(),
        d_log_scale: v3(&r.d_log_scale, &d.d_log_scale),
        d_rotation: r
            .d_rotation
            .iter()
            .zip(&d.d_rotation)
            .map(|(x, y)| [0, 1, 2, 3].map(|c| x[c] + e * y[c]))
            .collect(),
        d_sh: r.d_sh.iter().zip(&d.d_sh).map(|(x, y)| x + e * y).collect(),
        shading_gain: r
            .shading_gain
            .iter()
            .zip(&d.shading_gain)
            .map(|(x, y)| x + e * y)
            .collect(),
    }
}

/// A 3,000-Gaussian skirt avatar (composition off) and frame 10 of the kick.
fn skirt_at_kick() -> (Animator<'static>, body::Pose) {
    let model = body::builtin::builtin().unwrap();
    let av = avatar::animate::fixture::skirt_avatar(model, 3000, true).unwrap();
    let opts = AnimatorOptions {
        composition: false,
        ..AnimatorOptions::full()
    };
    let anim = Animator::new(model, &av, &opts).unwrap();
    let m = body::motion::resolve_motion("kick", 30.0).unwrap();
    (anim, m.frame(10))
}

/// A linear functional of every parameter of the posed cloud, with its (constant) gradient.
struct Linear {
    g: render::Gradients,
}

impl Linear {
    fn new(n: usize, k3: usize, rng: &mut Rng) -> Linear {
        Linear {
            g: render::Gradients {
                means: (0..n).map(|_| [0; 3].map(|_| rng.next())).collect(),
                quats: (0..n).map(|_| [0; 4].map(|_| rng.next())).collect(),
                log_scales: (0..n).map(|_| [0; 3].map(|_| rng.next())).collect(),
                logit_opacities: (0..n).map(|_| rng.next()).collect(),
                sh: (0..n * k3).map(|_| rng.next()).collect(),
                colors: Vec::new(),
            },
        }
    }

    fn eval(&self, c: &render::GaussianCloud) -> f64 {
        let g = &self.g;
        let mut s = 0.0f64;
        for i in 0..c.means.len() {
            for k in 0..3 {
                s += (g.means[i][k] * c.means[i][k]) as f64;
                s += (g.log_scales[i][k] * c.log_scales[i][k]) as f64;
            }
            for k in 0..4 {
                s += (g.quats[i][k] * c.quats[i][k]) as f64;
            }
            s += (g.logit_opacities[i] * c.logit_opacities[i]) as f64;
        }
        s + c
            .sh
            .iter()
            .zip(&g.sh)
            .map(|(a, b)| (a * b) as f64)
            .sum::<f64>()
    }
}

/// The chain is exact: a linear functional of the posed cloud (so no rasterizer
/// non-differentiability enters) differentiated by central differences along random
/// directions of each residual kind. Composition off: its spreading of dx onto body Gaussians
/// is not differentiated (documented in the chain module).
#[test]
fn residual_gradients_match_finite_differences_of_the_posed_cloud() {
    let (anim, pose) = skirt_at_kick();
    let ng = anim.num_garment();
    let k3 = anim.canonical_cloud().sh_k() * 3;
    let mut rng = Rng(11);
    let r = residual(ng, k3, &mut rng, 1.0);
    let lin = Linear::new(anim.len(), k3, &mut rng);
    let frames = lbs_frames(&anim, &pose).unwrap();
    let rg = residual_grads(&anim, &frames, &r, &lin.g).unwrap();
    for (ki, kind) in ["dx", "opacity", "scale", "rotation", "sh", "gain"]
        .iter()
        .enumerate()
    {
        let d = direction(kind, ng, k3, 200 + ki as u64);
        let eps = 1e-3f32;
        let cp = anim.frame(&pose, Some(&add(&r, &d, eps))).unwrap();
        let cm = anim.frame(&pose, Some(&add(&r, &d, -eps))).unwrap();
        let fd = (lin.eval(&cp) - lin.eval(&cm)) / (2.0 * eps as f64);
        let an = dot(&rg, &d, k3);
        let tol = rounding_tolerance(&lin, &cp, &cm, eps);
        eprintln!("{kind}: finite difference {fd:.5}, chain {an:.5}, tolerance {tol:.5}");
        check_catches(kind, fd, an, tol);
    }
}

/// The finite-difference tolerance of a linear functional L = sum_k g_k c_k of the float32
/// posed clouds `cp` and `cm` at +eps and -eps. Parameters equal in both (every one the
/// direction does not move) are computed identically and cancel exactly in the difference;
/// each one that moved carries the rounding of a few float32 operations, taken as 4 units of
/// 2^-24 relative, independent between parameters. So L+ - L- has standard deviation
/// 4 * 2^-24 * sqrt(sum over moved k of (g_k c+_k)^2 + (g_k c-_k)^2), and the quotient 1 / (2 eps)
/// times that. Six standard deviations bound an exact chain ([`check_catches`] adds 1e-4
/// relative for the O(eps^2) truncation of the non-linear rotation path; the functional is
/// linear in dx, opacity, scale and SH).
fn rounding_tolerance(
    lin: &Linear,
    cp: &render::GaussianCloud,
    cm: &render::GaussianCloud,
    eps: f32,
) -> f64 {
    let g = &lin.g;
    let mut s2 = 0.0f64;
    let mut add = |g: f32, a: f32, b: f32| {
        if a != b {
            s2 += ((g as f64) * (a as f64)).powi(2) + ((g as f64) * (b as f64)).powi(2);
        }
    };
    for i in 0..cp.means.len() {
        for k in 0..3 {
            add(g.means[i][k], cp.means[i][k], cm.means[i][k]);
            add(g.log_scales[i][k], cp.log_scales[i][k], cm.log_scales[i][k]);
        }
        for k in 0..4 {
            add(g.quats[i][k], cp.quats[i][k], cm.quats[i][k]);
        }
        add(
            g.logit_opacities[i],
            cp.logit_opacities[i],
            cm.logit_opacities[i],
        );
    }
    for ((g, a), b) in g.sh.iter().zip(&cp.sh).zip(&cm.sh) {
        add(*g, *a, *b);
    }
    let sigma = 4.0 * (2.0f64).powi(-24) * s2.sqrt();
    6.0 * sigma / (2.0 * eps as f64)
}

/// Asserts the chain `an` agrees with the finite difference `fd` within `tol` (plus 1e-4
/// relative), and that a zeroed or sign-flipped chain would not: the test can fail.
fn check_catches(kind: &str, fd: f64, an: f64, tol: f64) {
    let bound = tol + 1e-4 * fd.abs();
    let agrees = |x: f64| (fd - x).abs() < bound;
    assert!(
        agrees(an),
        "{kind}: finite difference {fd} vs chain {an} (tolerance {bound})"
    );
    assert!(
        !agrees(0.0) && !agrees(-an),
        "{kind}: the derivative {fd} is within {bound} of zero: this direction cannot tell a \
         broken gradient from the right one"
    );
}

fn direction(kind: &str, ng: usize, k3: usize, seed: u64) -> GarmentResidual {
    let mut d = residual(ng, k3, &mut Rng(seed), 1.0);
    let keep = |name: &str| kind == "all" || kind == name;
    if !keep("dx") {
        d.dx.iter_mut().for_each(|v| *v = [0.0; 3]);
    }
    if !keep("opacity") {
        d.d_logit_opacity.iter_mut().for_each(|v| *v = 0.0);
    }
    if !keep("scale") {
        d.d_log_scale.iter_mut().for_each(|v| *v = [0.0; 3]);
    }
    if !keep("rotation") {
        d.d_rotation.iter_mut().for_each(|v| *v = [0.0; 4]);
    }
    if !keep("sh") {
        d.d_sh.iter_mut().for_each(|v| *v = 0.0);
    }
    if keep("gain") {
        d.shading_gain.iter_mut().for_each(|v| *v -= 0.8);
    } else {
        d.shading_gain.iter_mut().for_each(|v| *v = 0.0);
    }
    d
}

/// End to end through the rasterizer for the colour and opacity paths, which are smooth
/// (position, scale and rotation changes also move Gaussians across the renderer's 3-sigma
/// cut-offs and alpha thresholds, steps that no analytic gradient sees).
#[test]
fn residual_gradients_match_finite_differences_of_the_rendered_frame() {
    let (anim, pose) = skirt_at_kick();
    let CameraPath::Fixed(cam) = CameraPath::front([0.0, 0.9, 0.0], 1.8, [96, 96]).unwrap() else {
        panic!("front camera is fixed")
    };
    let ng = anim.num_garment();
    let k3 = anim.canonical_cloud().sh_k() * 3;
    let mut rng = Rng(7);
    let r = residual(ng, k3, &mut rng, 1.0);
    let (w, h) = (cam.width as usize, cam.height as usize);
    let wrgb: Vec<f32> = (0..w * h * 3).map(|_| rng.next()).collect();
    let walpha: Vec<f32> = (0..w * h).map(|_| rng.next()).collect();

    let cloud = anim.frame(&pose, Some(&r)).unwrap();
    let out = render::render(&cloud, &cam, &RenderOptions::default()).unwrap();
    let g = render::backward(&cloud, &cam, &out.state, &wrgb, &walpha).unwrap();
    let frames = lbs_frames(&anim, &pose).unwrap();
    let rg = residual_grads(&anim, &frames, &r, &g).unwrap();

    for (ki, kind) in ["opacity", "sh", "gain"].iter().enumerate() {
        let d = direction(kind, ng, k3, 100 + ki as u64);
        let eps = 2e-3f32;
        let lp = loss(&anim, &pose, &add(&r, &d, eps), &cam, &wrgb, &walpha);
        let lm = loss(&anim, &pose, &add(&r, &d, -eps), &cam, &wrgb, &walpha);
        let fd = (lp - lm) / (2.0 * eps as f64);
        let an = dot(&rg, &d, k3);
        // float32 rendering of ~9K pixel sums: the difference quotient carries ~1e-3 relative
        // noise at this step, and the curvature of the blend about as much; 5 % bounds both
        // with room while catching any missing factor or sign.
        let rel = (fd - an).abs() / fd.abs().max(an.abs()).max(1e-3);
        eprintln!("{kind}: finite difference {fd:.5}, chain {an:.5}, relative error {rel:.4}");
        check_catches(kind, fd, an, 0.05 * fd.abs());
    }
}

/// The garment rows of an animator's skinning as a slot table: each garment Gaussian's
/// influences in slots (padded to the largest count), their weights, and weights back to rows.
struct Slots {
    joints: Vec<u16>,
    count: Vec<u8>,
    slots: usize,
    weights: Vec<f32>,
}

impl Slots {
    fn of(anim: &Animator) -> Slots {
        let (nb, ng) = (anim.len() - anim.num_garment(), anim.num_garment());
        let skin = anim.skin();
        let slots = (nb..nb + ng)
            .map(|i| skin.influences(i).count())
            .max()
            .unwrap_or(0);
        let mut s = Slots {
            joints: vec![0; ng * slots],
            count: vec![0; ng],
            slots,
            weights: vec![0.0; ng * slots],
        };
        for i in 0..ng {
            for (k, (j, w)) in skin.influences(nb + i).enumerate() {
                s.joints[i * slots + k] = j as u16;
                s.weights[i * slots + k] = w;
                s.count[i] += 1;
            }
        }
        s
    }

    fn table(&self) -> SlotTable<'_> {
        SlotTable {
            joints: &self.joints,
            count: &self.count,
            slots: self.slots,
        }
    }

    /// The garment rows with weights `w` in the slots.
    fn skin(&self, w: &[f32]) -> body::SkinWeights {
        let mut out = body::SkinWeights {
            offsets: vec![0],
            joints: Vec::new(),
            weights: Vec::new(),
        };
        for i in 0..self.count.len() {
            for s in 0..self.count[i] as usize {
                out.joints.push(self.joints[i * self.slots + s]);
                out.weights.push(w[i * self.slots + s]);
            }
            out.offsets.push(out.joints.len() as u32);
        }
        out
    }
}

/// The skinning-weight gradient of the garment's slots (what F_skin of Eq. 14 receives)
/// against central differences of a linear functional of the posed centres. The centres are
/// linear in the weights, so the quotient is exact up to float32 rounding (bounded as in
/// [`rounding_tolerance`]).
#[test]
fn skin_slot_gradients_match_finite_differences_of_the_posed_centres() {
    let (mut anim, pose) = skirt_at_kick();
    let ng = anim.num_garment();
    let k3 = anim.canonical_cloud().sh_k() * 3;
    let mut rng = Rng(5);
    let r = residual(ng, k3, &mut rng, 1.0);
    let slots = Slots::of(&anim);
    let mut lin = Linear::new(anim.len(), k3, &mut rng);
    lin.g.quats.iter_mut().for_each(|q| *q = [0.0; 4]);
    lin.g.log_scales.iter_mut().for_each(|s| *s = [0.0; 3]);
    lin.g.logit_opacities.iter_mut().for_each(|o| *o = 0.0);
    lin.g.sh.iter_mut().for_each(|s| *s = 0.0);
    let d: Vec<f32> = (0..ng * slots.slots)
        .map(|k| {
            if (k % slots.slots) < slots.count[k / slots.slots] as usize {
                rng.next()
            } else {
                0.0
            }
        })
        .collect();
    let table = slots.table();
    let gw = avatar::animate::backward::skin_slot_grads(&anim, &pose, &table, &r, &lin.g).unwrap();
    assert_eq!(gw.len(), ng * slots.slots);
    let an: f64 = gw.iter().zip(&d).map(|(a, b)| (a * b) as f64).sum();
    let eps = 1e-3f32;
    let mut at = |e: f32| {
        let w: Vec<f32> = slots
            .weights
            .iter()
            .zip(&d)
            .map(|(a, b)| a + e * b)
            .collect();
        anim.set_garment_skin(slots.skin(&w)).unwrap();
        let c = anim.frame(&pose, Some(&r)).unwrap();
        (lin.eval(&c), c)
    };
    let (lp, cp) = at(eps);
    let (lm, cm) = at(-eps);
    let fd = (lp - lm) / (2.0 * eps as f64);
    let tol = rounding_tolerance(&lin, &cp, &cm, eps);
    eprintln!("skin slots: finite difference {fd:.5}, chain {an:.5}, tolerance {tol:.5}");
    check_catches("skin slots", fd, an, tol);
}
