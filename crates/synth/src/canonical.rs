//! A subject's body in its shape: the T-pose rest, the canonical Da-pose and
//! the per-vertex facts the garment builders and the simulator need.

use crate::error::Result;
use body::forward::{PosedBody, ShapedBody};
use body::{BodyModel, MacroSliders, Pose, ShapeParams};

/// Joint indices used by the builders (SMPL-X order).
pub mod joint {
    /// Pelvis.
    pub const PELVIS: usize = 0;
    /// Left hip.
    pub const L_HIP: usize = 1;
    /// Right hip.
    pub const R_HIP: usize = 2;
    /// Left knee.
    pub const L_KNEE: usize = 4;
    /// Left ankle.
    pub const L_ANKLE: usize = 7;
    /// Spine1 (lower back).
    pub const SPINE1: usize = 3;
    /// Neck.
    pub const NECK: usize = 12;
    /// Head.
    pub const HEAD: usize = 15;
    /// Left shoulder.
    pub const L_SHOULDER: usize = 16;
}

/// The body of one subject: shaped rest (T-pose) and canonical Da-pose.
pub struct SubjectBody {
    /// The body model (built-in).
    pub model: &'static BodyModel,
    /// Shaped T-pose vertices and joints.
    pub shaped: ShapedBody,
    /// The canonical Da-pose of the shaped body.
    pub da: PosedBody,
    /// Indices of the body-surface vertices (those `model.faces` use), ascending.
    pub surface: Vec<u32>,
    /// Dominant joint of every vertex.
    pub dominant: Vec<u16>,
}

impl SubjectBody {
    /// The built-in body in the shape `sliders`.
    pub fn new(sliders: MacroSliders) -> Result<Self> {
        let model = body::builtin::builtin()?;
        let shaped = model.shape(&ShapeParams::Macro(sliders))?;
        let da = model.pose_shaped(&shaped, &Pose::da_pose())?;
        let mut used = vec![false; model.num_vertices()];
        for f in &model.faces {
            for &v in f {
                used[v as usize] = true;
            }
        }
        let surface = (0..used.len() as u32)
            .filter(|&v| used[v as usize])
            .collect();
        let dominant = (0..model.num_vertices())
            .map(|v| {
                model
                    .skin
                    .influences(v)
                    .max_by(|a, b| a.1.total_cmp(&b.1))
                    .map_or(0, |(j, _)| j as u16)
            })
            .collect();
        Ok(SubjectBody {
            model,
            shaped,
            da,
            surface,
            dominant,
        })
    }

    /// Rest-pose (T-pose) joint position.
    pub fn rest_joint(&self, j: usize) -> [f32; 3] {
        self.shaped.joints[j]
    }

    /// True for vertices driven mainly by an arm or hand joint.
    pub fn is_arm(&self, v: usize) -> bool {
        let j = self.dominant[v] as usize;
        (16..=21).contains(&j) || j >= 25
    }
}
