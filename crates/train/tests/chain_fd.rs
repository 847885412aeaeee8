//! The chain from the rasterizer's gradients to the garment residuals, against central finite
//! differences of the whole frame (Animator + render) along random directions.

use avatar::animate::cameras::CameraPath;
use avatar::{Animator, AnimatorOptions, GarmentResidual};
use render::{Camera, RenderOptions};
use train::trainer::chain::{lbs_frames, residual_grads, ResidualGrads, SlotTable};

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
        let lp = lin.eval(&anim.frame(&pose, Some(&add(&r, &d, eps))).unwrap());
        let lm = lin.eval(&anim.frame(&pose, Some(&add(&r, &d, -eps))).unwrap());
        let fd = (lp - lm) / (2.0 * eps as f64);
        let an = dot(&rg, &d, k3);
        // The posed cloud is float32 (relative rounding 6e-8 per parameter); over ~1e5
        // randomly signed terms that is ~2e-5 absolute in L, ~1e-2 in the quotient at
        // eps = 1e-3, against directional derivatives of O(0.1-10): 1 % relative plus 0.01
        // absolute bounds it and still catches a missing factor, sign or transposition.
        let err = (fd - an).abs();
        eprintln!("{kind}: finite difference {fd:.4}, chain {an:.4}, error {err:.4}");
        assert!(
            err < 0.01 * fd.abs().max(an.abs()) + 0.5,
            "{kind}: {fd} vs {an}"
        );
    }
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
        assert!(rel < 0.05, "{kind}: finite difference {fd} vs chain {an}");
    }
}

/// A skinning-weight gradient check: the skirt at the kick, a random residual, a linear
/// functional of the posed cloud, and a random direction over the used top-K slots.
struct SkinCase {
    anim: Animator<'static>,
    pose: body::Pose,
    feats: dynamics::AssetFeatures,
    r: GarmentResidual,
    lin: Linear,
    w0: Vec<f32>,
    d: Vec<f32>,
}

const SLOTS: usize = dynamics::features::asset::TOP_K;

impl SkinCase {
    /// The functional weighs the posed centres, and the rotations when `rotations`.
    fn new(seed: u64, rotations: bool) -> SkinCase {
        let (mut anim, pose) = skirt_at_kick();
        let ng = anim.num_garment();
        let k3 = anim.canonical_cloud().sh_k() * 3;
        let mut rng = Rng(seed);
        let r = residual(ng, k3, &mut rng, 1.0);
        let feats = dynamics::AssetFeatures::from_animator(&anim).unwrap();
        let w0 = feats.top_weights().to_vec();
        let mut lin = Linear::new(anim.len(), k3, &mut rng);
        if !rotations {
            lin.g.quats.iter_mut().for_each(|q| *q = [0.0; 4]);
        }
        lin.g.log_scales.iter_mut().for_each(|s| *s = [0.0; 3]);
        lin.g.logit_opacities.iter_mut().for_each(|o| *o = 0.0);
        lin.g.sh.iter_mut().for_each(|s| *s = 0.0);
        anim.set_garment_skin(feats.skin_from_slots(&w0)).unwrap();
        let d: Vec<f32> = (0..ng * SLOTS)
            .map(|k| {
                if (k % SLOTS) < feats.top_count()[k / SLOTS] as usize {
                    rng.next()
                } else {
                    0.0
                }
            })
            .collect();
        SkinCase {
            anim,
            pose,
            feats,
            r,
            lin,
            w0,
            d,
        }
    }

    fn table(&self) -> SlotTable<'_> {
        SlotTable {
            joints: self.feats.top_joints(),
            count: self.feats.top_count(),
            slots: SLOTS,
        }
    }

    fn centre_grads(&self) -> Vec<f32> {
        let (t, g) = (self.table(), &self.lin.g);
        train::trainer::chain::skin_slot_grads(&self.anim, &self.pose, &t, &self.r, g).unwrap()
    }

    fn rotation_grads(&self) -> Vec<f32> {
        let frames = lbs_frames(&self.anim, &self.pose).unwrap();
        let (t, g) = (self.table(), &self.lin.g);
        train::trainer::chain::skin_slot_rotation_grads(
            &self.anim, &self.pose, &frames, &t, &self.r, g,
        )
        .unwrap()
    }

    /// The gradient's component along the test direction.
    fn along(&self, g: &[f32]) -> f64 {
        g.iter().zip(&self.d).map(|(a, b)| (a * b) as f64).sum()
    }

    /// Central difference of the functional along the test direction, at `eps`.
    fn finite_difference(&mut self, eps: f32) -> f64 {
        let mut at = |e: f32| {
            let w: Vec<f32> = self
                .w0
                .iter()
                .zip(&self.d)
                .map(|(a, b)| a + e * b)
                .collect();
            self.anim
                .set_garment_skin(self.feats.skin_from_slots(&w))
                .unwrap();
            self.lin
                .eval(&self.anim.frame(&self.pose, Some(&self.r)).unwrap())
        };
        (at(eps) - at(-eps)) / (2.0 * eps as f64)
    }
}

/// The skinning-weight gradient of F_skin's slots against central differences of a linear
/// functional of the posed centres (the path `skin_slot_grads` covers; the frame's rotation
/// path, `skin_slot_rotation_grads`, is checked by the next test, so this functional has no
/// rotation part). The centres are linear in the weights, so the difference quotient is exact
/// up to float32 rounding.
#[test]
fn skin_slot_gradients_match_finite_differences_of_the_posed_centres() {
    let mut case = SkinCase::new(5, false);
    let gw = case.centre_grads();
    assert_eq!(gw.len(), case.anim.num_garment() * SLOTS);
    let fd = case.finite_difference(1e-3);
    let an = case.along(&gw);
    // Same float32 budget as the residual test above: ~1e4 randomly signed O(1) centre terms
    // rounded at 6e-8 relative give ~1e-2 in the quotient at eps = 1e-3.
    let err = (fd - an).abs();
    eprintln!("skin slots: finite difference {fd:.4}, chain {an:.4}, error {err:.4}");
    assert!(err < 0.01 * fd.abs().max(an.abs()) + 0.5, "{fd} vs {an}");
    assert!(
        an.abs() > 1.0,
        "the test direction must move the centres: {an}"
    );
}

/// Both paths of the skinning-weight gradient (centres and the blended frame's rotation)
/// against central differences of a linear functional of the posed centres and rotations.
/// The rotations are smooth but not linear in the weights: the quotient's truncation error is
/// O(eps^2) per Gaussian, ~1e-6 at eps = 1e-3, far below the float32 budget of the test above.
#[test]
fn skin_slot_gradients_with_the_rotation_path_match_finite_differences() {
    let mut case = SkinCase::new(9, true);
    let (an_c, an_r) = (
        case.along(&case.centre_grads()),
        case.along(&case.rotation_grads()),
    );
    let fd = case.finite_difference(1e-3);
    let an = an_c + an_r;
    let err = (fd - an).abs();
    eprintln!(
        "skin slots with rotation: finite difference {fd:.4}, chain {an:.4} (centres {an_c:.4}, \
         rotation {an_r:.4}), error {err:.4}"
    );
    // Rounding budget: ~1e4 randomly signed O(1) float32 terms (6e-8 relative each) summed in
    // both evaluations, divided by 2 eps: ~100 * 6e-8 / 2e-3 = 3e-3; 0.02 leaves a margin.
    let tol = 0.02;
    assert!(err < tol, "{fd} vs {an}");
    // The rotation path is not negligible in this test: without it the error would be its
    // whole size, far above the tolerance.
    assert!(
        an_r.abs() > 10.0 * tol,
        "the rotation path {an_r} is too small to be checked"
    );
}
