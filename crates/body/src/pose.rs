//! A body pose: one axis-angle rotation per SMPL-X joint (relative to its
//! parent, in the rest frame) plus the root translation.

use crate::error::BodyError;
use crate::joints::{joint_index, NUM_JOINTS};

/// A pose in SMPL-X's parameterisation: the 165-number `full_pose` plus `transl`.
#[derive(Debug, Clone, PartialEq)]
pub struct Pose {
    /// Axis-angle (radians) per joint, SMPL-X order; joint 0 is the global orientation.
    pub axis_angle: Vec<[f32; 3]>,
    /// Root translation in metres.
    pub translation: [f32; 3],
}

impl Default for Pose {
    fn default() -> Self {
        Pose::rest()
    }
}

impl Pose {
    /// The rest pose (T-pose): every rotation zero.
    pub fn rest() -> Self {
        Pose {
            axis_angle: vec![[0.0; 3]; NUM_JOINTS],
            translation: [0.0; 3],
        }
    }

    /// The canonical Da-pose of DESIGN.md: rest with left/right hips rotated
    /// +/- pi/9 about z, so the legs are spread.
    pub fn da_pose() -> Self {
        let mut p = Pose::rest();
        let a = std::f32::consts::PI / 9.0;
        p.axis_angle[1] = [0.0, 0.0, a];
        p.axis_angle[2] = [0.0, 0.0, -a];
        p
    }

    /// From a flat 165-number SMPL-X `full_pose` and a translation.
    pub fn from_full_pose(full_pose: &[f32], translation: [f32; 3]) -> Result<Self, BodyError> {
        if full_pose.len() != NUM_JOINTS * 3 {
            return Err(BodyError::Invalid(format!(
                "full pose has {} numbers, expected {}",
                full_pose.len(),
                NUM_JOINTS * 3
            )));
        }
        let p = Pose {
            axis_angle: full_pose
                .chunks_exact(3)
                .map(|c| [c[0], c[1], c[2]])
                .collect(),
            translation,
        };
        p.check_finite()?;
        Ok(p)
    }

    /// The flat 165-number `full_pose`.
    pub fn full_pose(&self) -> Vec<f32> {
        self.axis_angle.iter().flatten().copied().collect()
    }

    /// Sets the rotation of the joint named `name` (SMPL-X names).
    pub fn set(&mut self, name: &str, axis_angle: [f32; 3]) -> Result<(), BodyError> {
        let j = joint_index(name)
            .ok_or_else(|| BodyError::Invalid(format!("no joint named {name}")))?;
        self.axis_angle[j] = axis_angle;
        Ok(())
    }

    /// Errors on NaN/Inf or a joint count other than the SMPL-X 55.
    pub fn check_finite(&self) -> Result<(), BodyError> {
        if self.axis_angle.len() != NUM_JOINTS {
            return Err(BodyError::Invalid(format!(
                "pose has {} joints, expected {NUM_JOINTS}",
                self.axis_angle.len()
            )));
        }
        self.check_values()
    }

    /// Errors on NaN/Inf in any rotation or the translation (any joint count).
    pub fn check_values(&self) -> Result<(), BodyError> {
        if let Some(j) = self
            .axis_angle
            .iter()
            .position(|r| r.iter().any(|x| !x.is_finite()))
        {
            return Err(BodyError::Invalid(format!(
                "pose rotation of joint {j} ({}) is not finite",
                crate::joints::JOINT_NAMES.get(j).unwrap_or(&"?")
            )));
        }
        if self.translation.iter().any(|x| !x.is_finite()) {
            return Err(BodyError::Invalid("pose translation is not finite".into()));
        }
        Ok(())
    }
}
