//! The fitter's parameter vector: root orientation, body joint rotations,
//! root translation, log focal length and the height slider.

use super::kin::NUM_FIT_JOINTS;
use body::Pose;

/// SMPL-X joints whose rotations are fitted (besides the root): spine,
/// neck, head, collars, shoulders, elbows, hips, knees, ankles.
pub const FIT_BODY: [usize; 17] = [3, 6, 9, 12, 15, 13, 14, 16, 17, 18, 19, 1, 2, 4, 5, 7, 8];

/// Offset of the root translation in the vector.
pub const TRANS: usize = 3 + 3 * FIT_BODY.len();
/// Offset of the log focal length.
pub const LOG_FOCAL: usize = TRANS + 3;
/// Offset of the height slider.
pub const HEIGHT: usize = LOG_FOCAL + 1;
/// Length of the vector.
pub const NUM_PARAMS: usize = HEIGHT + 1;

/// Axis-angle of every fitted joint (zero for joints not fitted).
pub fn axis_angles(p: &[f64]) -> [[f64; 3]; NUM_FIT_JOINTS] {
    let mut aa = [[0.0; 3]; NUM_FIT_JOINTS];
    aa[0] = [p[0], p[1], p[2]];
    for (k, &j) in FIT_BODY.iter().enumerate() {
        aa[j] = [p[3 + 3 * k], p[4 + 3 * k], p[5 + 3 * k]];
    }
    aa
}

/// Sets joint `j`'s rotation in the vector (ignored for joints not fitted).
pub fn set_joint(p: &mut [f64], j: usize, aa: [f64; 3]) {
    let off = if j == 0 {
        Some(0)
    } else {
        FIT_BODY.iter().position(|&b| b == j).map(|k| 3 + 3 * k)
    };
    if let Some(o) = off {
        p[o..o + 3].copy_from_slice(&aa);
    }
}

/// The full 55-joint pose of a parameter vector.
pub fn to_pose(p: &[f64]) -> Pose {
    let mut pose = Pose::rest();
    let mut aa = axis_angles(p);
    // The root may have turned past pi: bring it back to the shortest equivalent rotation.
    let n = (aa[0][0].powi(2) + aa[0][1].powi(2) + aa[0][2].powi(2)).sqrt();
    if n > std::f64::consts::PI {
        let k = 1.0 - 2.0 * std::f64::consts::PI * (n / (2.0 * std::f64::consts::PI)).round() / n;
        aa[0] = aa[0].map(|x| x * k);
    }
    for (j, a) in aa.iter().enumerate() {
        pose.axis_angle[j] = a.map(|x| x as f32);
    }
    pose.translation = [p[TRANS] as f32, p[TRANS + 1] as f32, p[TRANS + 2] as f32];
    pose
}
