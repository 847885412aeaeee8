//! Re-posing MakeHuman's A-pose rest into SMPL-X's T-pose: one world rotation
//! per SMPL-X joint, applied by linear blend skinning with the folded weights.
//!
//! With the rotations fixed the re-pose is affine in the vertex positions
//! (joints are linear in the vertices), so a shape delta `d` re-poses as
//! `repose(v0 + d) - repose(v0)`.

use crate::joints::{joint_index, mirror_joint, JOINT_NAMES, JOINT_PARENTS, NUM_JOINTS};
use crate::model::SkinWeights;
use glam::{DMat3, DQuat, DVec3};

/// How far the collar joints take part in raising the arms (radians about z);
/// MakeHuman's own T-pose lifts its clavicle by 10 degrees.
pub const COLLAR_RAISE: f64 = 10.0 * std::f64::consts::PI / 180.0;

/// Outward angle of the hip-to-ankle line in the T-pose (SMPL-X's legs are
/// slightly apart: about 2 degrees).
pub const LEG_SPREAD: f64 = 2.0 * std::f64::consts::PI / 180.0;

fn idx(name: &str) -> usize {
    // Only called with names from the fixed SMPL-X table below.
    joint_index(name).unwrap_or(0)
}

/// Minimal rotation taking direction `from` to direction `to`.
fn arc(from: DVec3, to: DVec3) -> DMat3 {
    DMat3::from_quat(DQuat::from_rotation_arc(from.normalize(), to.normalize()))
}

/// `S R S` with `S = diag(-1, 1, 1)`: the rotation mirrored through the mid-plane.
pub fn mirror_rotation(r: DMat3) -> DMat3 {
    let s = DMat3::from_diagonal(DVec3::new(-1.0, 1.0, 1.0));
    s * r * s
}

/// World rotations of the 55 joints that take the A-pose with joints `j` to
/// the T-pose. `tip(j)` gives the A-pose end point of finger joint `j`'s last
/// segment (the finger tip). Left-side rotations are computed, right-side ones
/// are their mirror images, mid-line joints stay unrotated.
pub fn tpose_rotations(j: &[DVec3], tip: &dyn Fn(usize) -> Option<DVec3>) -> Vec<DMat3> {
    let mut q = vec![DMat3::IDENTITY; NUM_JOINTS];
    let seg = |a: usize, b: usize| j[b] - j[a];
    for k in 0..NUM_JOINTS {
        let name = JOINT_NAMES[k];
        if !name.starts_with("left_") {
            continue;
        }
        let qp = q[JOINT_PARENTS[k] as usize];
        let base = &name[5..];
        q[k] = match base {
            "collar" => DMat3::from_rotation_z(COLLAR_RAISE) * qp,
            "shoulder" => arc(qp * seg(k, idx("left_elbow")), DVec3::X) * qp,
            "elbow" => arc(qp * seg(k, idx("left_wrist")), DVec3::X) * qp,
            "wrist" => {
                let d = (qp * seg(k, idx("left_middle1"))).normalize();
                let s = qp * (j[idx("left_index1")] - j[idx("left_pinky1")]);
                let e3 = (s - s.dot(d) * d).normalize();
                let e2 = e3.cross(d);
                DMat3::from_cols(d, e2, e3).transpose() * qp
            }
            "hip" => {
                let u = seg(k, idx("left_ankle"));
                let alpha = u.x.atan2(-u.y);
                DMat3::from_rotation_z(LEG_SPREAD - alpha) * qp
            }
            "ankle" => {
                let f = seg(k, idx("left_foot"));
                DMat3::from_rotation_y(-f.x.atan2(f.z))
            }
            b if ["index", "middle", "ring", "pinky"]
                .iter()
                .any(|f| b.starts_with(f)) =>
            {
                let level = b.as_bytes()[b.len() - 1];
                let end = if level == b'3' {
                    tip(k)
                } else {
                    Some(j[k + 1])
                };
                match end {
                    Some(e) => {
                        let u = qp * (e - j[k]);
                        let target = if level == b'1' {
                            DVec3::new(u.x, 0.0, u.z)
                        } else {
                            qp * (j[k] - j[k - 1])
                        };
                        arc(u, target) * qp
                    }
                    None => qp,
                }
            }
            _ => qp,
        };
    }
    for k in 0..NUM_JOINTS {
        if JOINT_NAMES[k].starts_with("right_") {
            q[k] = mirror_rotation(q[mirror_joint(k)]);
        }
    }
    q
}

/// Posed joint positions and skinning transforms `(Q_j, t_j)` with
/// `x' = Q_j x + t_j`, for rest joints `j` and world rotations `q` (SMPL FK).
pub fn transforms(j: &[DVec3], q: &[DMat3]) -> Vec<(DMat3, DVec3)> {
    let mut posed = vec![DVec3::ZERO; NUM_JOINTS];
    let mut out = Vec::with_capacity(NUM_JOINTS);
    for k in 0..NUM_JOINTS {
        let p = JOINT_PARENTS[k];
        posed[k] = if p < 0 {
            j[k]
        } else {
            let p = p as usize;
            posed[p] + q[p] * (j[k] - j[p])
        };
        out.push((q[k], posed[k] - q[k] * j[k]));
    }
    out
}

/// Linear blend skinning of `vertices` with `skin` and per-joint transforms.
pub fn skin_vertices(vertices: &[DVec3], skin: &SkinWeights, xf: &[(DMat3, DVec3)]) -> Vec<DVec3> {
    use rayon::prelude::*;
    vertices
        .par_iter()
        .enumerate()
        .map(|(v, &x)| {
            let mut acc = DVec3::ZERO;
            for (jn, w) in skin.influences(v) {
                let (r, t) = xf[jn];
                acc += w as f64 * (r * x + t);
            }
            acc
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mirrored_rotation_mirrors_vectors() {
        let r = DMat3::from_rotation_z(0.3) * DMat3::from_rotation_x(0.2);
        let v = DVec3::new(0.3, -0.2, 0.5);
        let s = DVec3::new(-1.0, 1.0, 1.0);
        let a = mirror_rotation(r) * (v * s);
        let b = (r * v) * s;
        assert!((a - b).length() < 1e-12);
    }
}
