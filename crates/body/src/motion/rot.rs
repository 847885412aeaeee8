//! Axis-angle / quaternion conversions and slerp, in f64 so that converting a
//! rotation back and forth adds no visible rounding.

use glam::{DQuat, DVec3};

/// Quaternion of an axis-angle vector (radians).
pub fn quat_from_aa(aa: [f32; 3]) -> DQuat {
    DQuat::from_scaled_axis(DVec3::new(aa[0] as f64, aa[1] as f64, aa[2] as f64))
}

/// Axis-angle vector of a unit quaternion, with the angle in `[0, pi]`.
pub fn aa_from_quat(q: DQuat) -> [f32; 3] {
    // q and -q are the same rotation; pick w >= 0 so the angle is at most pi.
    let q = if q.w < 0.0 { -q } else { q };
    let v = DVec3::new(q.x, q.y, q.z);
    let s = v.length();
    let aa = if s < 1e-12 {
        // angle = 2 atan2(s, w) ~ 2 s for tiny s: aa ~ 2 v (exact to O(s^3)).
        v * 2.0
    } else {
        v * (2.0 * s.atan2(q.w) / s)
    };
    [aa.x as f32, aa.y as f32, aa.z as f32]
}

/// Spherical interpolation from `a` (t = 0) to `b` (t = 1) along the shorter arc.
pub fn slerp(a: DQuat, b: DQuat, t: f64) -> DQuat {
    let mut b = b;
    let mut dot = a.dot(b);
    if dot < 0.0 {
        b = -b;
        dot = -dot;
    }
    if dot > 1.0 - 1e-12 {
        return (a * (1.0 - t) + b * t).normalize();
    }
    let theta = dot.min(1.0).acos();
    let s = theta.sin();
    let wa = (theta * (1.0 - t)).sin() / s;
    let wb = (theta * t).sin() / s;
    (a * wa + b * wb).normalize()
}

/// Composes two axis-angle rotations: the rotation `a * b` (b applied first).
pub fn compose_aa(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    aa_from_quat(quat_from_aa(a) * quat_from_aa(b))
}

/// Angle (radians) of the rotation taking `a` to `b`.
pub fn angle_between(a: [f32; 3], b: [f32; 3]) -> f64 {
    let d = quat_from_aa(a).dot(quat_from_aa(b)).abs().min(1.0);
    2.0 * d.acos()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn aa_round_trip() {
        for aa in [
            [0.3f32, -0.2, 0.1],
            [0.0, 3.0, 0.0],
            [1e-9, 0.0, 0.0],
            [0.0; 3],
        ] {
            let back = aa_from_quat(quat_from_aa(aa));
            for k in 0..3 {
                // f64 math then one f32 rounding: error ~ 1 ulp of values <= pi.
                assert!((back[k] - aa[k]).abs() < 1e-6, "{aa:?} -> {back:?}");
            }
        }
    }

    #[test]
    fn slerp_midway_about_one_axis() {
        let m = aa_from_quat(slerp(
            quat_from_aa([0.2, 0.0, 0.0]),
            quat_from_aa([0.6, 0.0, 0.0]),
            0.5,
        ));
        // Rotations about one axis interpolate linearly in angle; f32 output rounding only.
        assert!(
            (m[0] - 0.4).abs() < 1e-6 && m[1].abs() < 1e-7 && m[2].abs() < 1e-7,
            "{m:?}"
        );
    }

    #[test]
    fn slerp_takes_short_way_across_pi() {
        // 170 degrees and -170 degrees about y are 20 degrees apart; midway is 180 degrees.
        let a = quat_from_aa([0.0, 170f32.to_radians(), 0.0]);
        let b = quat_from_aa([0.0, -170f32.to_radians(), 0.0]);
        let m = aa_from_quat(slerp(a, b, 0.5));
        assert!((m[1].abs() - std::f32::consts::PI).abs() < 1e-5, "{m:?}");
    }
}
