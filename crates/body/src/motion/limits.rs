//! Plausible human joint ranges: per joint, per axis-angle component, in
//! radians, in SMPL-X's convention (rest frames world-aligned, y up, x the
//! body's left, z forward). Components of the axis-angle vector are only a
//! proxy for anatomical angles, so the ranges are generous; what they must
//! catch is the implausible: a knee bending backwards (hyperextension), a hip
//! flexed past the chest, a head turned round.
//!
//! Signs (left side; the right side is the mirror image, `(x, y, z) -> (x, -y, -z)`):
//! hip flexion (thigh forward) is -x and abduction +z; knee flexion is +x
//! (never negative); ankle plantarflexion (toes down) is +x; spine bending
//! forward and a head nod are +x, twists are about y; lowering the arm from
//! the T-pose is -z on the shoulder, raising it forward -y; elbow flexion is -y.

use crate::joints::{mirror_joint, JOINT_NAMES, NUM_JOINTS};
use crate::pose::Pose;
use std::f32::consts::PI;

/// `[min, max]` radians for the x, y and z axis-angle components.
pub type AxisLimits = [[f32; 2]; 3];

/// One value outside its range.
#[derive(Debug, Clone, PartialEq)]
pub struct LimitViolation {
    /// Joint index (SMPL-X order).
    pub joint: usize,
    /// Axis (0 = x, 1 = y, 2 = z).
    pub axis: usize,
    /// The value found.
    pub value: f32,
    /// The allowed `[min, max]`.
    pub range: [f32; 2],
}

impl std::fmt::Display for LimitViolation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "joint {} ({}) axis {} = {:.3} rad outside [{:.3}, {:.3}]",
            self.joint,
            JOINT_NAMES[self.joint],
            ["x", "y", "z"][self.axis],
            self.value,
            self.range[0],
            self.range[1]
        )
    }
}

const fn sym(a: f32) -> [f32; 2] {
    [-a, a]
}

/// Limits of a joint on the body's mid-line or left side, by name.
fn left_or_mid(name: &str) -> AxisLimits {
    let base = name.strip_prefix("left_").unwrap_or(name);
    match base {
        // The root may face any way.
        "pelvis" => [sym(PI), sym(PI), sym(PI)],
        "hip" => [[-2.1, 0.6], sym(0.8), [-0.5, 1.0]],
        "knee" => [[0.0, 2.4], sym(0.3), sym(0.2)],
        "ankle" => [[-0.8, 0.7], sym(0.5), sym(0.4)],
        "foot" => [sym(0.6), sym(0.3), sym(0.3)],
        "spine1" | "spine2" | "spine3" => [[-0.5, 0.9], sym(0.6), sym(0.5)],
        "neck" | "head" => [[-0.6, 0.7], sym(0.8), sym(0.5)],
        "collar" => [sym(0.4), sym(0.4), sym(0.4)],
        "shoulder" => [sym(1.8), [-1.8, 1.2], [-1.6, 1.3]],
        "elbow" => [sym(1.2), [-2.6, 0.05], sym(0.3)],
        "wrist" => [sym(1.2), sym(1.2), sym(1.2)],
        "jaw" => [[-0.1, 0.6], sym(0.2), sym(0.2)],
        "eye_smplhf" => [sym(0.6), sym(0.6), sym(0.6)],
        b if b.starts_with("thumb") => [sym(1.6), sym(1.6), sym(1.6)],
        // index, middle, ring, pinky: curling towards the palm is -z (palm down in the T-pose).
        _ => [sym(0.8), sym(0.8), [-1.8, 0.5]],
    }
}

/// The limits of joint `j` (SMPL-X order); right-side joints mirror the left ones.
pub fn joint_limits(j: usize) -> AxisLimits {
    let name = JOINT_NAMES[j.min(NUM_JOINTS - 1)];
    if name.starts_with("right_") {
        let l = left_or_mid(JOINT_NAMES[mirror_joint(j)]);
        [l[0], [-l[1][1], -l[1][0]], [-l[2][1], -l[2][0]]]
    } else {
        left_or_mid(name)
    }
}

/// Every component of `pose` outside its joint's range.
pub fn pose_violations(pose: &Pose) -> Vec<LimitViolation> {
    let mut out = Vec::new();
    for (j, aa) in pose.axis_angle.iter().enumerate().take(NUM_JOINTS) {
        let lim = joint_limits(j);
        for axis in 0..3 {
            let v = aa[axis];
            let r = lim[axis];
            if !(v >= r[0] && v <= r[1]) {
                out.push(LimitViolation {
                    joint: j,
                    axis,
                    value: v,
                    range: r,
                });
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::joints::joint_index;

    #[test]
    fn knees_cannot_hyperextend_and_right_mirrors_left() {
        let lk = joint_limits(joint_index("left_knee").unwrap());
        let rk = joint_limits(joint_index("right_knee").unwrap());
        assert_eq!(lk[0][0], 0.0);
        assert_eq!(rk[0][0], 0.0);
        let lh = joint_limits(joint_index("left_hip").unwrap());
        let rh = joint_limits(joint_index("right_hip").unwrap());
        assert_eq!(rh[2], [-lh[2][1], -lh[2][0]]);
        let mut p = Pose::rest();
        p.axis_angle[4] = [-0.1, 0.0, 0.0];
        let v = pose_violations(&p);
        assert_eq!(v.len(), 1);
        assert_eq!((v[0].joint, v[0].axis), (4, 0));
        assert!(pose_violations(&Pose::rest()).is_empty());
    }
}
