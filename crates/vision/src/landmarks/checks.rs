//! Sanity checks on a parse: the body parts a photo does not show.

use super::names::*;
use super::Landmark;

/// Visibility below which a landmark counts as not seen.
pub const VISIBLE: f32 = 0.5;

/// Whether a landmark lies inside a `width` x `height` image and is visible.
pub fn is_seen(l: &Landmark, width: u32, height: u32) -> bool {
    l.visibility >= VISIBLE
        && l.x >= 0.0
        && l.y >= 0.0
        && l.x <= width as f32
        && l.y <= height as f32
}

/// Names of the key body landmarks (shoulders down to the feet) that are not seen.
pub fn missing_parts(lms: &[Landmark], width: u32, height: u32) -> Vec<&'static str> {
    let key = [
        LEFT_SHOULDER,
        RIGHT_SHOULDER,
        LEFT_HIP,
        RIGHT_HIP,
        LEFT_KNEE,
        RIGHT_KNEE,
        LEFT_ANKLE,
        RIGHT_ANKLE,
        LEFT_HEEL,
        RIGHT_HEEL,
        LEFT_FOOT_INDEX,
        RIGHT_FOOT_INDEX,
    ];
    key.iter()
        .filter(|&&k| lms.get(k).is_some_and(|l| !is_seen(l, width, height)))
        .map(|&k| LANDMARK_NAMES[k])
        .collect()
}
