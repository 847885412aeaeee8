//! The canonical body: the subject's shaped body in the Da-pose, its normals, and the
//! transforms that take canonical points to any pose (relative LBS, `A_theta * A_da^-1`).

use body::forward::{PosedBody, ShapedBody};
use body::kinematics::{forward_kinematics, relative_skinning, Kinematics, Rigid};
use body::surface::SurfacePoint;
use body::{BodyModel, MacroSliders, Pose, ShapeParams};
use glam::{Mat3, Vec3};
use serde::{Deserialize, Serialize};

use crate::error::{AvatarError, Result};

/// Body shape parameters in a serialisable form (the asset header stores this).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum ShapeJson {
    /// The template itself.
    Neutral,
    /// MakeHuman macro sliders (built-in body).
    Macro {
        /// The six sliders.
        sliders: MacroSliders,
    },
    /// SMPL-X betas and expression coefficients.
    Betas {
        /// Shape coefficients.
        betas: Vec<f32>,
        /// Expression coefficients.
        expression: Vec<f32>,
    },
}

impl ShapeJson {
    /// From the body crate's shape parameters.
    pub fn from_params(p: &ShapeParams) -> Self {
        match p {
            ShapeParams::Neutral => ShapeJson::Neutral,
            ShapeParams::Macro(s) => ShapeJson::Macro { sliders: *s },
            ShapeParams::Betas { betas, expression } => ShapeJson::Betas {
                betas: betas.clone(),
                expression: expression.clone(),
            },
        }
    }

    /// To the body crate's shape parameters.
    pub fn to_params(&self) -> ShapeParams {
        match self {
            ShapeJson::Neutral => ShapeParams::Neutral,
            ShapeJson::Macro { sliders } => ShapeParams::Macro(*sliders),
            ShapeJson::Betas { betas, expression } => ShapeParams::Betas {
                betas: betas.clone(),
                expression: expression.clone(),
            },
        }
    }

    /// True when every number is finite.
    pub fn is_finite(&self) -> bool {
        match self {
            ShapeJson::Neutral => true,
            ShapeJson::Macro { sliders: s } => {
                [s.gender, s.age, s.muscle, s.weight, s.height, s.proportions]
                    .iter()
                    .all(|v| v.is_finite())
            }
            ShapeJson::Betas { betas, expression } => {
                betas.iter().chain(expression).all(|v| v.is_finite())
            }
        }
    }
}

/// The subject's body in the canonical Da-pose.
#[derive(Clone, Debug)]
pub struct CanonicalBody<'m> {
    /// The body model (its faces are the anchors' faces).
    pub model: &'m BodyModel,
    /// The shape.
    pub shape: ShapeParams,
    /// Shaped rest (T-pose) vertices and joints.
    pub shaped: ShapedBody,
    /// The Da-pose: vertices and kinematics.
    pub da: PosedBody,
    /// Unit vertex normals of the Da-pose mesh (area-weighted face normals).
    pub normals: Vec<[f32; 3]>,
}

impl<'m> CanonicalBody<'m> {
    /// The body of `model` in `shape`, posed to [`Pose::da_pose`].
    pub fn new(model: &'m BodyModel, shape: &ShapeParams) -> Result<Self> {
        let shaped = model.shape(shape)?;
        let da = model.pose_shaped(&shaped, &Pose::da_pose())?;
        let normals = vertex_normals(&da.vertices, &model.faces);
        Ok(CanonicalBody {
            model,
            shape: shape.clone(),
            shaped,
            da,
            normals,
        })
    }

    /// Forward kinematics of `pose` on this body's skeleton.
    pub fn kinematics(&self, pose: &Pose) -> Result<Kinematics> {
        Ok(forward_kinematics(
            &self.shaped.joints,
            &self.model.parents,
            pose,
        )?)
    }

    /// Per-joint transforms taking canonical (Da-pose) points to `pose`.
    pub fn transforms_to(&self, pose: &Pose) -> Result<Vec<Rigid>> {
        let kin = self.kinematics(pose)?;
        Ok(relative_skinning(&self.da.kinematics, &kin))
    }

    /// The Da-pose mesh moved by `transforms` (from [`CanonicalBody::transforms_to`]) with the
    /// vertex skinning weights: the same deformation the Gaussians get.
    pub fn posed_mesh(&self, transforms: &[Rigid]) -> Result<Vec<[f32; 3]>> {
        let mut out = vec![[0.0f32; 3]; self.da.vertices.len()];
        body::lbs::skin_points(transforms, &self.da.vertices, &self.model.skin, &mut out)?;
        Ok(out)
    }

    /// Canonical position of a surface point.
    pub fn position(&self, p: &SurfacePoint) -> [f32; 3] {
        body::surface::surface_position(&self.da.vertices, &self.model.faces, p)
    }

    /// Canonical unit normal of a surface point (interpolated vertex normals).
    pub fn normal(&self, p: &SurfacePoint) -> [f32; 3] {
        let f = self.model.faces[p.face as usize];
        let mut n = Vec3::ZERO;
        for (k, &v) in f.iter().enumerate() {
            n += Vec3::from(self.normals[v as usize]) * p.bary[k];
        }
        n.normalize_or_zero().to_array()
    }

    /// A rotation whose third column is the face normal and first column the first edge.
    pub fn face_frame(&self, face: u32) -> Mat3 {
        let [a, b, c] =
            self.model.faces[face as usize].map(|k| Vec3::from(self.da.vertices[k as usize]));
        let n = (b - a).cross(c - a).normalize_or_zero();
        let t1 = (b - a).normalize_or_zero();
        if n == Vec3::ZERO || t1 == Vec3::ZERO {
            return Mat3::IDENTITY;
        }
        Mat3::from_cols(t1, n.cross(t1), n)
    }

    /// Checks an anchor against the model's faces.
    pub fn check_anchor(&self, face: u32, bary: [f32; 3]) -> std::result::Result<(), String> {
        if face as usize >= self.model.faces.len() {
            return Err(format!(
                "anchor face {face} is beyond the {} faces of body model {}",
                self.model.faces.len(),
                self.model.id
            ));
        }
        let s: f32 = bary.iter().sum();
        if bary.iter().any(|b| !b.is_finite() || *b < -1e-3) || (s - 1.0).abs() > 1e-3 {
            return Err(format!(
                "anchor barycentrics {bary:?} are not a convex combination"
            ));
        }
        Ok(())
    }
}

/// Area-weighted unit vertex normals of a triangle mesh (zero for unused vertices).
pub fn vertex_normals(vertices: &[[f32; 3]], faces: &[[u32; 3]]) -> Vec<[f32; 3]> {
    let mut acc = vec![Vec3::ZERO; vertices.len()];
    for f in faces {
        let [a, b, c] = f.map(|k| Vec3::from(vertices[k as usize]));
        let n = (b - a).cross(c - a);
        for &k in f {
            acc[k as usize] += n;
        }
    }
    acc.iter()
        .map(|n| n.normalize_or_zero().to_array())
        .collect()
}

/// Checks that `pose` has the SMPL-X joint count and finite values.
pub fn check_pose(pose: &Pose) -> Result<()> {
    pose.check_finite().map_err(AvatarError::from)
}
