//! Where each BlazePose landmark sits on the body: a point rigidly attached
//! to one SMPL-X joint, placed on the shaped rest mesh (joints for limbs,
//! surface vertices for the nose, ears, eyes, heels and toes).

use super::kin::NUM_FIT_JOINTS;
use crate::error::VisionError;
use crate::landmarks::names::*;
use body::BodyModel;

/// How a landmark's rest position is found on a shaped body.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Anchor {
    /// The joint itself.
    Joint,
    /// The joint plus an offset in metres (x outward on the joint's side, y up, z forward), scaled by body height.
    Offset([f64; 3]),
    /// A template vertex.
    Vertex(u32),
}

/// One landmark-to-body correspondence.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MarkerDef {
    /// BlazePose landmark index.
    pub landmark: usize,
    /// SMPL-X joint the point moves with.
    pub joint: usize,
    /// Where it sits in the rest pose.
    pub anchor: Anchor,
}

/// BlazePose's hip points sit lower and wider than SMPL-X hip joints (near the greater trochanter).
pub const HIP_OFFSET: [f64; 3] = [0.0, -0.03, 0.0];

fn surface_vertices(model: &BodyModel) -> Vec<u32> {
    let mut used = vec![false; model.num_vertices()];
    for f in &model.faces {
        for &v in f {
            used[v as usize] = true;
        }
    }
    (0..model.num_vertices() as u32)
        .filter(|&v| used[v as usize])
        .collect()
}

/// Picks the vertex maximising `score` among those passing `keep`.
fn pick(
    verts: &[[f32; 3]],
    cand: &[u32],
    keep: impl Fn([f32; 3]) -> bool,
    score: impl Fn([f32; 3]) -> f32,
    what: &str,
) -> Result<u32, VisionError> {
    cand.iter()
        .copied()
        .filter(|&v| keep(verts[v as usize]))
        .max_by(|&a, &b| score(verts[a as usize]).total_cmp(&score(verts[b as usize])))
        .ok_or_else(|| VisionError::Fit(format!("the body model has no vertex for the {what}")))
}

/// The landmark-to-body correspondences for `model`, with surface vertices
/// chosen on its template (T-pose, y up, z forward, x the body's left).
pub fn marker_defs(model: &BodyModel) -> Result<Vec<MarkerDef>, VisionError> {
    let v = &model.template;
    let j = model.regressor.regress(v);
    let cand = surface_vertices(model);
    let mut out = Vec::new();
    let joint = |landmark, joint| MarkerDef {
        landmark,
        joint,
        anchor: Anchor::Joint,
    };
    let head_y = j[15][1];
    let nose = pick(
        v,
        &cand,
        |p| p[1] > head_y && p[0].abs() < 0.015,
        |p| p[2],
        "nose",
    )?;
    out.push(MarkerDef {
        landmark: NOSE,
        joint: 15,
        anchor: Anchor::Vertex(nose),
    });
    for (lm, eye, side) in [(LEFT_EYE, 23usize, 1.0f32), (RIGHT_EYE, 24, -1.0)] {
        let e = j[eye];
        let vert = pick(
            v,
            &cand,
            |p| (p[0] - e[0]).abs() < 0.012 && (p[1] - e[1]).abs() < 0.012 && p[0] * side > 0.0,
            |p| p[2],
            "eye",
        )?;
        out.push(MarkerDef {
            landmark: lm,
            joint: 15,
            anchor: Anchor::Vertex(vert),
        });
    }
    let eye_y = 0.5 * (j[23][1] + j[24][1]);
    let head_z = j[15][2];
    for (lm, side) in [(LEFT_EAR, 1.0f32), (RIGHT_EAR, -1.0)] {
        let vert = pick(
            v,
            &cand,
            |p| (p[1] - (eye_y - 0.02)).abs() < 0.02 && (p[2] - head_z).abs() < 0.04,
            |p| p[0] * side,
            "ear",
        )?;
        out.push(MarkerDef {
            landmark: lm,
            joint: 15,
            anchor: Anchor::Vertex(vert),
        });
    }
    for (lm, jt) in [
        (LEFT_SHOULDER, 16),
        (RIGHT_SHOULDER, 17),
        (LEFT_ELBOW, 18),
        (RIGHT_ELBOW, 19),
        (LEFT_WRIST, 20),
        (RIGHT_WRIST, 21),
        (LEFT_KNEE, 4),
        (RIGHT_KNEE, 5),
        (LEFT_ANKLE, 7),
        (RIGHT_ANKLE, 8),
    ] {
        out.push(joint(lm, jt));
    }
    for (lm, jt) in [(LEFT_HIP, 1), (RIGHT_HIP, 2)] {
        out.push(MarkerDef {
            landmark: lm,
            joint: jt,
            anchor: Anchor::Offset(HIP_OFFSET),
        });
    }
    for (heel, toe, ankle, foot, side) in [
        (LEFT_HEEL, LEFT_FOOT_INDEX, 7usize, 10usize, 1.0f32),
        (RIGHT_HEEL, RIGHT_FOOT_INDEX, 8, 11, -1.0),
    ] {
        let a = j[ankle];
        let below = |p: [f32; 3]| p[1] < a[1] && p[0] * side > 0.0;
        let hv = pick(v, &cand, below, |p| -p[2] - 2.0 * p[1], "heel")?;
        let tv = pick(v, &cand, below, |p| p[2], "toe")?;
        out.push(MarkerDef {
            landmark: heel,
            joint: ankle,
            anchor: Anchor::Vertex(hv),
        });
        out.push(MarkerDef {
            landmark: toe,
            joint: foot,
            anchor: Anchor::Vertex(tv),
        });
    }
    debug_assert!(out.iter().all(|m| m.joint < NUM_FIT_JOINTS));
    Ok(out)
}

/// Rest position of a marker on a shaped body (`vertices`, `joints` of the same shape).
pub fn rest_position(
    def: &MarkerDef,
    vertices: &[[f32; 3]],
    joints: &[[f32; 3]],
    height_scale: f64,
) -> [f64; 3] {
    let jp = joints[def.joint].map(|x| x as f64);
    match def.anchor {
        Anchor::Joint => jp,
        Anchor::Offset(o) => {
            let side = if jp[0] < 0.0 { -1.0 } else { 1.0 };
            [
                jp[0] + side * o[0] * height_scale,
                jp[1] + o[1] * height_scale,
                jp[2] + o[2] * height_scale,
            ]
        }
        Anchor::Vertex(v) => vertices[v as usize].map(|x| x as f64),
    }
}
