//! Which part of the body a garment dresses, and splitting a clothing layer at the waist.
//!
//! The labelling makes one garment layer of all the clothes in the photo: a crop top over a
//! skirt is one layer described as the skirt. Trousers tried on such an avatar must replace the
//! skirt and leave the top, so try-on splits the target's layer at the waist and removes only
//! the half the new garment dresses. The waist is where the layer itself is thinnest on the
//! torso between the hips and the chest (the bare midriff, or just above a skirt's waistband
//! when nothing is worn above it); when the layer covers that whole span evenly (a long top over
//! the waistband) it is the height of the spine1 joint.

use vision::parts::BodyPart;

use crate::canonical::CanonicalBody;
use crate::gaussians::AvatarGaussians;

/// The part of the body a garment category dresses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Slot {
    /// Above the waist: tops, jackets, coats.
    Upper,
    /// Below the waist: skirts, trousers, shorts.
    Lower,
    /// Both (dresses, jumpsuits) or unknown (`other`).
    Whole,
}

/// The slot of a description category (`vision::describe::CATEGORIES`).
pub fn slot_of(category: &str) -> Slot {
    match category {
        "top" | "jacket" | "coat" => Slot::Upper,
        "skirt" | "trousers" | "shorts" => Slot::Lower,
        _ => Slot::Whole,
    }
}

/// SMPL-X joints bounding the search for the waist: pelvis, spine1, spine3.
const PELVIS: usize = 0;
const SPINE1: usize = 3;
const SPINE3: usize = 9;
/// Height bins of the waist search (metres).
const BIN: f32 = 0.01;
/// The thinnest bin is a gap when it holds at most this fraction of the median non-empty bin.
const GAP: f32 = 0.25;

/// The canonical height of the waist of layer `g` on `body` (see the module doc).
pub fn waist_height(body: &CanonicalBody, g: &AvatarGaussians) -> f32 {
    waist_of(
        body,
        &g.anchors(body),
        &crate::backbone::gaussian_parts(g, body.model),
    )
}

/// [`waist_height`] from the layer's canonical anchors and their body parts.
fn waist_of(body: &CanonicalBody, anchors: &[[f32; 3]], parts: &[u8]) -> f32 {
    let joints = &body.da.kinematics.joints;
    let (lo, hi) = (joints[PELVIS][1], joints[SPINE3][1]);
    let fallback = joints[SPINE1][1];
    if !(hi > lo + 2.0 * BIN) {
        return fallback;
    }
    let nb = ((hi - lo) / BIN) as usize;
    let mut count = vec![0usize; nb];
    for (a, &p) in anchors.iter().zip(parts) {
        if p != BodyPart::Torso as u8 || a[1] < lo || a[1] >= hi {
            continue;
        }
        count[(((a[1] - lo) / BIN) as usize).min(nb - 1)] += 1;
    }
    let mut filled: Vec<usize> = count.iter().copied().filter(|&c| c > 0).collect();
    if filled.is_empty() {
        return fallback;
    }
    filled.sort_unstable();
    let median = filled[filled.len() / 2];
    // The lowest of the thinnest bins (ties go down: just above a lone skirt's waistband).
    let (k, &c) = count
        .iter()
        .enumerate()
        .min_by_key(|&(k, &c)| (c, k))
        .expect("at least three bins");
    if c as f32 <= GAP * median as f32 {
        lo + (k as f32 + 0.5) * BIN
    } else {
        fallback
    }
}

/// Indices of `g`'s Gaussians whose anchors lie above and at or below the waist
/// ([`waist_height`]), and that height.
pub fn split_at_waist(body: &CanonicalBody, g: &AvatarGaussians) -> (Vec<usize>, Vec<usize>, f32) {
    let anchors = g.anchors(body);
    let y = waist_of(
        body,
        &anchors,
        &crate::backbone::gaussian_parts(g, body.model),
    );
    let (upper, lower) = (0..g.len()).partition(|&i| anchors[i][1] > y);
    (upper, lower, y)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn categories_map_to_slots() {
        for c in ["top", "jacket", "coat"] {
            assert_eq!(slot_of(c), Slot::Upper, "{c}");
        }
        for c in ["skirt", "trousers", "shorts"] {
            assert_eq!(slot_of(c), Slot::Lower, "{c}");
        }
        for c in ["dress", "jumpsuit", "other", "cape"] {
            assert_eq!(slot_of(c), Slot::Whole, "{c}");
        }
        // Every known category has a slot on purpose.
        for c in vision::describe::CATEGORIES {
            let _ = slot_of(c);
        }
    }
}
