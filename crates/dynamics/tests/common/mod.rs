//! Shared fixtures: a canonical body, synthetic garment features, motions and perturbed weights.
#![allow(dead_code)]

use ::common::SplitMix64;
use avatar::canonical::CanonicalBody;
use body::{Pose, ShapeParams, SkinWeights};
use dynamics::weights::NamedTensors;
use dynamics::{AssetFeatures, DynamicsConfig, MotionWindow, SemanticCode};

/// The neutral built-in body in the Da-pose.
pub fn body() -> CanonicalBody<'static> {
    let model = body::builtin::builtin().expect("built-in body");
    CanonicalBody::new(model, &ShapeParams::Neutral).expect("canonical body")
}

/// `n` Gaussians on body vertices (lifted 1 cm), with the vertices' skinning weights.
pub fn asset(body: &CanonicalBody, n: usize, seed: u64) -> AssetFeatures {
    let mut r = SplitMix64::scrambled(seed);
    let nv = body.da.vertices.len();
    let skin_all = &body.model.skin;
    let mut means = Vec::new();
    let mut skin = SkinWeights {
        offsets: vec![0],
        joints: Vec::new(),
        weights: Vec::new(),
    };
    for _ in 0..n {
        let v = (r.next_u64() as usize) % nv;
        let p = body.da.vertices[v];
        means.push([0, 1, 2].map(|c| p[c] + 0.01 * body.normals[v][c]));
        for (j, w) in skin_all.influences(v) {
            skin.joints.push(j as u16);
            skin.weights.push(w);
        }
        skin.offsets.push(skin.joints.len() as u32);
    }
    let ls: Vec<[f32; 3]> = (0..n)
        .map(|_| [0; 3].map(|_| r.range(-6.0, -4.0)))
        .collect();
    let op: Vec<f32> = (0..n).map(|_| r.range(-2.0, 4.0)).collect();
    let dc: Vec<[f32; 3]> = (0..n).map(|_| [0; 3].map(|_| r.range(-1.0, 1.0))).collect();
    AssetFeatures::new(&means, &ls, &op, &dc, &skin, body).expect("features")
}

/// A walking-like motion of `n` frames.
pub fn motion(n: usize) -> Vec<Pose> {
    (0..n)
        .map(|i| {
            let t = i as f32 / 30.0;
            let mut p = Pose::rest();
            let s = (t * 6.0).sin();
            p.axis_angle[0] = [0.0, 0.3 * t, 0.0];
            p.axis_angle[1] = [0.5 * s, 0.0, 0.1];
            p.axis_angle[2] = [-0.5 * s, 0.0, -0.1];
            p.axis_angle[4] = [0.4 * (1.0 + s), 0.0, 0.0];
            p.axis_angle[16] = [0.0, 0.0, -1.0 + 0.2 * s];
            p.axis_angle[17] = [0.0, 0.0, 1.0 - 0.2 * s];
            p.translation = [0.0, 0.02 * s, 0.8 * t];
            p
        })
        .collect()
}

/// The window of frame `t` of [`motion`].
pub fn window(cfg: &DynamicsConfig, t: usize) -> MotionWindow {
    MotionWindow::new(&motion(40), t, 30.0, cfg).expect("window")
}

/// A skirt code.
pub fn sem() -> SemanticCode {
    SemanticCode::from_description(&avatar::animate::fixture::skirt_description())
}

/// Every tensor replaced by N(0, std^2) noise (so all heads are active).
pub fn perturbed(tensors: &NamedTensors, std: f32, seed: u64) -> NamedTensors {
    let mut r = SplitMix64::scrambled(seed);
    let mut out = tensors.clone();
    for t in out.values_mut() {
        for v in &mut t.values {
            *v += std * r.normal();
        }
    }
    out
}
