//! The full body forward pass: shape blend, joint regression, forward
//! kinematics, pose correctives and LBS of the mesh.

use crate::error::BodyError;
use crate::kinematics::{forward_kinematics, Kinematics};
use crate::lbs::skin_points;
use crate::model::{BlendShapes, BodyModel, ShapeParams};
use crate::pose::Pose;
use rayon::prelude::*;

/// Vertices per rayon task in blend-shape evaluation.
const CHUNK: usize = 1024;

/// A body in a given shape, rest pose: the input to posing.
#[derive(Debug, Clone, PartialEq)]
pub struct ShapedBody {
    /// Shaped rest-pose vertices.
    pub vertices: Vec<[f32; 3]>,
    /// Rest joints regressed from the shaped vertices.
    pub joints: Vec<[f32; 3]>,
}

/// A posed body.
#[derive(Debug, Clone, PartialEq)]
pub struct PosedBody {
    /// Posed vertices (translation included).
    pub vertices: Vec<[f32; 3]>,
    /// Posed joints (translation included).
    pub joints: Vec<[f32; 3]>,
    /// The kinematics that produced them (skinning transforms for other points).
    pub kinematics: Kinematics,
}

/// `base + sum_k coeffs[k] * delta_k`, evaluated in parallel over vertex chunks.
fn blend_into(shapes: &BlendShapes, coeffs: &[f32], out: &mut [[f32; 3]]) {
    let n3 = shapes.num_vertices * 3;
    let active: Vec<(usize, f32)> = coeffs
        .iter()
        .copied()
        .enumerate()
        .filter(|(_, c)| *c != 0.0)
        .collect();
    out.par_chunks_mut(CHUNK)
        .enumerate()
        .for_each(|(ci, chunk)| {
            let start = ci * CHUNK * 3;
            let flat = chunk.as_flattened_mut();
            for &(k, c) in &active {
                let d = &shapes.deltas[k * n3 + start..k * n3 + start + flat.len()];
                for (x, dx) in flat.iter_mut().zip(d) {
                    *x += c * dx;
                }
            }
        });
}

/// The 486-number pose feature of SMPL-X: `(R_j - I)` row-major for joints 1..54.
pub fn pose_feature(kin: &Kinematics) -> Vec<f32> {
    let mut f = Vec::with_capacity((kin.local_rotations.len() - 1) * 9);
    for r in &kin.local_rotations[1..] {
        for (i, x) in r.iter().enumerate() {
            f.push(if i % 4 == 0 { x - 1.0 } else { *x });
        }
    }
    f
}

impl BodyModel {
    /// The body in `shape`, rest pose, with its regressed joints.
    pub fn shape(&self, shape: &ShapeParams) -> Result<ShapedBody, BodyError> {
        let coeffs = self.shape_coefficients(shape)?;
        if coeffs.len() > self.shape_dirs.count {
            return Err(BodyError::Invalid(format!(
                "{} shape coefficients for {} blend shapes",
                coeffs.len(),
                self.shape_dirs.count
            )));
        }
        let mut vertices = self.template.clone();
        if !coeffs.is_empty() {
            blend_into(&self.shape_dirs, &coeffs, &mut vertices);
        }
        let joints = self.regressor.regress(&vertices);
        Ok(ShapedBody { vertices, joints })
    }

    /// Poses an already shaped body: FK, pose correctives (if the model has
    /// them) and LBS of every vertex.
    pub fn pose_shaped(&self, shaped: &ShapedBody, pose: &Pose) -> Result<PosedBody, BodyError> {
        let kinematics = forward_kinematics(&shaped.joints, &self.parents, pose)?;
        let mut rest = shaped.vertices.clone();
        if let Some(pd) = &self.pose_dirs {
            blend_into(pd, &pose_feature(&kinematics), &mut rest);
        }
        let mut vertices = vec![[0.0; 3]; rest.len()];
        skin_points(&kinematics.skinning, &rest, &self.skin, &mut vertices)?;
        Ok(PosedBody {
            vertices,
            joints: kinematics.joints.clone(),
            kinematics,
        })
    }

    /// Shape then pose: the full forward pass.
    pub fn forward(&self, shape: &ShapeParams, pose: &Pose) -> Result<PosedBody, BodyError> {
        let shaped = self.shape(shape)?;
        self.pose_shaped(&shaped, pose)
    }
}
