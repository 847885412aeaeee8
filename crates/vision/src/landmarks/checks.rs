//! Sanity checks on a parse: partial bodies (warnings) and more than one person (an error).

use super::names::*;
use super::roi::{Roi, CROP};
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

/// Sizes of the 4-connected components of `mask > 0.5` on a `CROP` x `CROP` grid, largest first.
pub fn component_sizes(mask_prob: &[f32]) -> Vec<usize> {
    let n = CROP;
    let mut label = vec![0u32; n * n];
    let mut sizes = Vec::new();
    let mut stack = Vec::new();
    for start in 0..n * n {
        if label[start] != 0 || mask_prob[start] <= 0.5 {
            continue;
        }
        let id = sizes.len() as u32 + 1;
        let mut count = 0;
        label[start] = id;
        stack.push(start);
        while let Some(p) = stack.pop() {
            count += 1;
            let (r, c) = (p / n, p % n);
            let mut visit = |q: usize| {
                if label[q] == 0 && mask_prob[q] > 0.5 {
                    label[q] = id;
                    stack.push(q);
                }
            };
            if r > 0 {
                visit(p - n);
            }
            if r + 1 < n {
                visit(p + n);
            }
            if c > 0 {
                visit(p - 1);
            }
            if c + 1 < n {
                visit(p + 1);
            }
        }
        sizes.push(count);
    }
    sizes.sort_unstable_by(|a, b| b.cmp(a));
    sizes
}

/// Describes a second person when the whole-image mask of pass 1 (crop
/// resolution, probabilities, over `first`) holds a second large separate
/// region, or much of it lies outside the ROI the person was parsed in.
pub fn second_person(first_mask: &[f32], first: &Roi, second: &Roi) -> Option<String> {
    let sizes = component_sizes(first_mask);
    if sizes.len() >= 2 && sizes[1] as f32 >= 0.3 * sizes[0] as f32 && sizes[1] >= 200 {
        return Some(format!(
            "the person mask has two large separate regions ({} and {} pixels at 256x256)",
            sizes[0], sizes[1]
        ));
    }
    let (mut total, mut outside) = (0usize, 0usize);
    for i in 0..CROP {
        for j in 0..CROP {
            if first_mask[i * CROP + j] <= 0.5 {
                continue;
            }
            total += 1;
            let p = first.crop_to_image(j as f32 + 0.5, i as f32 + 0.5);
            let c = second.image_to_crop(p[0], p[1]);
            let n = CROP as f32;
            if !(c[0] >= 0.0 && c[1] >= 0.0 && c[0] <= n && c[1] <= n) {
                outside += 1;
            }
        }
    }
    if total > 200 && outside as f32 > 0.25 * total as f32 {
        return Some(format!(
            "{:.0} % of the person mask lies outside the region of the person found",
            100.0 * outside as f32 / total as f32
        ));
    }
    None
}
