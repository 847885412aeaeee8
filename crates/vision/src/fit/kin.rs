//! Forward kinematics of the first [`NUM_FIT_JOINTS`] SMPL-X joints in f64
//! (body, jaw and eyes; no fingers): the fitter's inner loop.

use body::joints::JOINT_PARENTS;
use body::kinematics::rodrigues;

/// Joints the fitter poses: pelvis .. right_eye_smplhf (SMPL-X order; parents precede children).
pub const NUM_FIT_JOINTS: usize = 25;

/// Row-major 3x3 product.
pub fn mat_mul(a: &[f64; 9], b: &[f64; 9]) -> [f64; 9] {
    let mut m = [0.0; 9];
    for i in 0..3 {
        for j in 0..3 {
            m[i * 3 + j] = a[i * 3] * b[j] + a[i * 3 + 1] * b[3 + j] + a[i * 3 + 2] * b[6 + j];
        }
    }
    m
}

/// Row-major 3x3 times a vector.
pub fn mat_vec(a: &[f64; 9], v: [f64; 3]) -> [f64; 3] {
    [
        a[0] * v[0] + a[1] * v[1] + a[2] * v[2],
        a[3] * v[0] + a[4] * v[1] + a[5] * v[2],
        a[6] * v[0] + a[7] * v[1] + a[8] * v[2],
    ]
}

/// Global rotation and position of each fitted joint.
#[derive(Debug, Clone)]
pub struct Frames {
    /// Global rotations, row-major.
    pub rot: [[f64; 9]; NUM_FIT_JOINTS],
    /// Global positions.
    pub pos: [[f64; 3]; NUM_FIT_JOINTS],
}

/// FK of `axis_angle` (one per fitted joint) on `rest` joints, root translated by `trans`.
pub fn fk(
    rest: &[[f64; 3]; NUM_FIT_JOINTS],
    axis_angle: &[[f64; 3]; NUM_FIT_JOINTS],
    trans: [f64; 3],
) -> Frames {
    let mut f = Frames {
        rot: [[0.0; 9]; NUM_FIT_JOINTS],
        pos: [[0.0; 3]; NUM_FIT_JOINTS],
    };
    for j in 0..NUM_FIT_JOINTS {
        let r = rodrigues(axis_angle[j]);
        let p = JOINT_PARENTS[j];
        if p < 0 {
            f.rot[j] = r;
            f.pos[j] = [
                rest[j][0] + trans[0],
                rest[j][1] + trans[1],
                rest[j][2] + trans[2],
            ];
        } else {
            let p = p as usize;
            let off = [
                rest[j][0] - rest[p][0],
                rest[j][1] - rest[p][1],
                rest[j][2] - rest[p][2],
            ];
            let o = mat_vec(&f.rot[p], off);
            f.rot[j] = mat_mul(&f.rot[p], &r);
            f.pos[j] = [f.pos[p][0] + o[0], f.pos[p][1] + o[1], f.pos[p][2] + o[2]];
        }
    }
    f
}

impl Frames {
    /// A point rigidly attached to joint `j`, given at `rest_point` in the rest pose.
    pub fn attach(
        &self,
        rest: &[[f64; 3]; NUM_FIT_JOINTS],
        j: usize,
        rest_point: [f64; 3],
    ) -> [f64; 3] {
        let d = [
            rest_point[0] - rest[j][0],
            rest_point[1] - rest[j][1],
            rest_point[2] - rest[j][2],
        ];
        let o = mat_vec(&self.rot[j], d);
        [
            self.pos[j][0] + o[0],
            self.pos[j][1] + o[1],
            self.pos[j][2] + o[2],
        ]
    }
}
