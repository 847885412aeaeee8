//! Forward kinematics on the SMPL-X skeleton, SMPL convention: joint frames are
//! world-aligned in the rest pose, `G_j = G_parent * [R(aa_j) | J_j - J_parent]`,
//! and the skinning transform of joint `j` is `A_j = G_j * T(-J_j)`.
//!
//! Computed in f64 (55 joints, negligible cost) so that long chains (pelvis to
//! fingertip is 8 links) add no visible rounding; results are stored in f32.

use crate::error::BodyError;
use crate::pose::Pose;

/// A rigid transform stored as a row-major 3x3 rotation and a translation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rigid {
    /// Row-major rotation.
    pub rot: [f32; 9],
    /// Translation.
    pub trans: [f32; 3],
}

impl Rigid {
    /// The identity.
    pub const IDENTITY: Rigid = Rigid {
        rot: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        trans: [0.0; 3],
    };

    /// Applies the transform to a point.
    #[inline]
    pub fn apply(&self, p: [f32; 3]) -> [f32; 3] {
        let r = &self.rot;
        [
            r[0] * p[0] + r[1] * p[1] + r[2] * p[2] + self.trans[0],
            r[3] * p[0] + r[4] * p[1] + r[5] * p[2] + self.trans[1],
            r[6] * p[0] + r[7] * p[1] + r[8] * p[2] + self.trans[2],
        ]
    }

    /// The inverse transform.
    pub fn inverse(&self) -> Rigid {
        let r = &self.rot;
        let rt = [r[0], r[3], r[6], r[1], r[4], r[7], r[2], r[5], r[8]];
        let t = self.trans;
        let it = [
            -(rt[0] * t[0] + rt[1] * t[1] + rt[2] * t[2]),
            -(rt[3] * t[0] + rt[4] * t[1] + rt[5] * t[2]),
            -(rt[6] * t[0] + rt[7] * t[1] + rt[8] * t[2]),
        ];
        Rigid { rot: rt, trans: it }
    }
}

/// Rotation matrix (row-major, f64) of an axis-angle vector (Rodrigues).
pub fn rodrigues(aa: [f64; 3]) -> [f64; 9] {
    let theta = (aa[0] * aa[0] + aa[1] * aa[1] + aa[2] * aa[2]).sqrt();
    if theta < 1e-12 {
        // First-order expansion: I + [aa]_x (exact to O(theta^2)).
        return [1.0, -aa[2], aa[1], aa[2], 1.0, -aa[0], -aa[1], aa[0], 1.0];
    }
    let (x, y, z) = (aa[0] / theta, aa[1] / theta, aa[2] / theta);
    let (s, c) = theta.sin_cos();
    let t = 1.0 - c;
    [
        c + t * x * x,
        t * x * y - s * z,
        t * x * z + s * y,
        t * x * y + s * z,
        c + t * y * y,
        t * y * z - s * x,
        t * x * z - s * y,
        t * y * z + s * x,
        c + t * z * z,
    ]
}

fn mat_mul(a: &[f64; 9], b: &[f64; 9]) -> [f64; 9] {
    let mut m = [0.0; 9];
    for i in 0..3 {
        for j in 0..3 {
            m[i * 3 + j] = a[i * 3] * b[j] + a[i * 3 + 1] * b[3 + j] + a[i * 3 + 2] * b[6 + j];
        }
    }
    m
}

fn mat_vec(a: &[f64; 9], v: [f64; 3]) -> [f64; 3] {
    [
        a[0] * v[0] + a[1] * v[1] + a[2] * v[2],
        a[3] * v[0] + a[4] * v[1] + a[5] * v[2],
        a[6] * v[0] + a[7] * v[1] + a[8] * v[2],
    ]
}

/// Result of forward kinematics for one pose.
#[derive(Debug, Clone, PartialEq)]
pub struct Kinematics {
    /// Per-joint rotation matrices relative to the parent (row-major, f32).
    pub local_rotations: Vec<[f32; 9]>,
    /// Posed joint positions (root translation included).
    pub joints: Vec<[f32; 3]>,
    /// Global joint frames `G_j` (translation = posed joint position).
    pub global: Vec<Rigid>,
    /// Skinning transforms `A_j = G_j * T(-J_j)`: rest-space point to posed point.
    pub skinning: Vec<Rigid>,
}

/// Forward kinematics of `pose` on a skeleton with rest joints `rest_joints` and `parents`.
pub fn forward_kinematics(
    rest_joints: &[[f32; 3]],
    parents: &[i32],
    pose: &Pose,
) -> Result<Kinematics, BodyError> {
    pose.check_values()?;
    let n = parents.len();
    if rest_joints.len() != n || pose.axis_angle.len() != n {
        return Err(BodyError::Invalid(format!(
            "skeleton has {n} joints, rest joints {} and pose {}",
            rest_joints.len(),
            pose.axis_angle.len()
        )));
    }
    let to64 = |v: [f32; 3]| [v[0] as f64, v[1] as f64, v[2] as f64];
    let mut grot = vec![[0.0f64; 9]; n];
    let mut gpos = vec![[0.0f64; 3]; n];
    let mut local = Vec::with_capacity(n);
    let tr = to64(pose.translation);
    for j in 0..n {
        let r = rodrigues(to64(pose.axis_angle[j]));
        local.push(r.map(|x| x as f32));
        let jr = to64(rest_joints[j]);
        let p = parents[j];
        if p < 0 {
            grot[j] = r;
            gpos[j] = [jr[0] + tr[0], jr[1] + tr[1], jr[2] + tr[2]];
        } else {
            let p = p as usize;
            if p >= j {
                return Err(BodyError::Invalid(format!(
                    "joint {j} has parent {p}: parents must precede children"
                )));
            }
            let jp = to64(rest_joints[p]);
            let off = mat_vec(&grot[p], [jr[0] - jp[0], jr[1] - jp[1], jr[2] - jp[2]]);
            grot[j] = mat_mul(&grot[p], &r);
            gpos[j] = [
                gpos[p][0] + off[0],
                gpos[p][1] + off[1],
                gpos[p][2] + off[2],
            ];
        }
    }
    let mut global = Vec::with_capacity(n);
    let mut skinning = Vec::with_capacity(n);
    for j in 0..n {
        let jr = to64(rest_joints[j]);
        let rj = mat_vec(&grot[j], jr);
        global.push(Rigid {
            rot: grot[j].map(|x| x as f32),
            trans: gpos[j].map(|x| x as f32),
        });
        skinning.push(Rigid {
            rot: grot[j].map(|x| x as f32),
            trans: [
                (gpos[j][0] - rj[0]) as f32,
                (gpos[j][1] - rj[1]) as f32,
                (gpos[j][2] - rj[2]) as f32,
            ],
        });
    }
    Ok(Kinematics {
        local_rotations: local,
        joints: global.iter().map(|g| g.trans).collect(),
        global,
        skinning,
    })
}

/// Skinning transforms that take points posed by `from` to points posed by `to`
/// (e.g. canonical Da-pose to an animation frame): `A_to * A_from^-1` per joint.
pub fn relative_skinning(from: &Kinematics, to: &Kinematics) -> Vec<Rigid> {
    from.skinning
        .iter()
        .zip(&to.skinning)
        .map(|(f, t)| compose(t, &f.inverse()))
        .collect()
}

/// `a * b` (apply `b` first).
pub fn compose(a: &Rigid, b: &Rigid) -> Rigid {
    let ar = a.rot.map(|x| x as f64);
    let br = b.rot.map(|x| x as f64);
    let rot = mat_mul(&ar, &br);
    let bt = mat_vec(&ar, b.trans.map(|x| x as f64));
    Rigid {
        rot: rot.map(|x| x as f32),
        trans: [
            (bt[0] + a.trans[0] as f64) as f32,
            (bt[1] + a.trans[1] as f64) as f32,
            (bt[2] + a.trans[2] as f64) as f32,
        ],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rodrigues_is_a_rotation_and_matches_axis() {
        let r = rodrigues([0.0, 0.0, std::f64::consts::FRAC_PI_2]);
        // z-rotation by 90 degrees maps x to y.
        let v = mat_vec(&r, [1.0, 0.0, 0.0]);
        assert!((v[0]).abs() < 1e-12 && (v[1] - 1.0).abs() < 1e-12);
        let rt = [r[0], r[3], r[6], r[1], r[4], r[7], r[2], r[5], r[8]];
        let i = mat_mul(&r, &rt);
        for (k, x) in i.iter().enumerate() {
            let e = if k % 4 == 0 { 1.0 } else { 0.0 };
            assert!((x - e).abs() < 1e-12);
        }
    }

    #[test]
    fn rest_pose_gives_identity_skinning() {
        let joints = vec![[0.0, 0.0, 0.0], [0.1, -0.1, 0.0], [0.1, -0.5, 0.0]];
        let parents = vec![-1, 0, 1];
        let pose = Pose {
            axis_angle: vec![[0.0; 3]; 3],
            translation: [0.0; 3],
        };
        let k = forward_kinematics(&joints, &parents, &pose).unwrap();
        for a in &k.skinning {
            assert_eq!(*a, Rigid::IDENTITY);
        }
        assert_eq!(k.joints, joints);
    }

    #[test]
    fn child_rotates_about_its_own_joint() {
        let joints = vec![[0.0, 0.0, 0.0], [0.0, -0.5, 0.0]];
        let parents = vec![-1, 0];
        let mut pose = Pose {
            axis_angle: vec![[0.0; 3]; 2],
            translation: [1.0, 0.0, 0.0],
        };
        pose.axis_angle[1] = [std::f32::consts::FRAC_PI_2, 0.0, 0.0];
        let k = forward_kinematics(&joints, &parents, &pose).unwrap();
        // A point 0.4 below the knee swings to -z (backward) for +x flexion.
        let p = k.skinning[1].apply([0.0, -0.9, 0.0]);
        assert!(
            (p[0] - 1.0).abs() < 1e-6 && (p[1] + 0.5).abs() < 1e-6 && (p[2] + 0.4).abs() < 1e-6
        );
        let inv = k.skinning[1].inverse();
        let q = inv.apply(p);
        assert!((q[1] + 0.9).abs() < 1e-6);
    }
}
