//! Spatial priors from the body-part map: nearest body part of every pixel, distance to a part
//! boundary, and the class prior of each part.

use std::collections::VecDeque;

use crate::parts::BodyPart;

/// The foreground classes the colour models separate (background is the person mask's job).
pub const CLASSES: [super::SegLabel; 5] = [
    super::SegLabel::Skin,
    super::SegLabel::Hair,
    super::SegLabel::Upper,
    super::SegLabel::Lower,
    super::SegLabel::Other,
];

/// Class prior (skin, hair, upper, lower, other) of a pixel on `part`; `off_body` for pixels of
/// the person that the fitted body does not cover (loose garments, hair, fit errors).
pub fn class_prior(part: BodyPart, off_body: bool) -> [f32; 5] {
    let p = match part {
        BodyPart::Face => [0.80, 0.17, 0.015, 0.005, 0.01],
        BodyPart::HeadBack => [0.30, 0.67, 0.015, 0.005, 0.01],
        BodyPart::Hands => [0.80, 0.02, 0.11, 0.06, 0.01],
        BodyPart::Arms => [0.40, 0.08, 0.46, 0.05, 0.01],
        BodyPart::Torso => [0.12, 0.08, 0.62, 0.17, 0.01],
        BodyPart::Legs => [0.30, 0.01, 0.06, 0.61, 0.02],
        BodyPart::Feet => [0.25, 0.01, 0.01, 0.23, 0.50],
        BodyPart::Background => [0.2, 0.2, 0.2, 0.2, 0.2],
    };
    if off_body {
        // Loose things off the body are garments or hair more often than skin.
        [
            p[0] * 0.5,
            p[1] * 1.5 + 0.02,
            p[2] + 0.02,
            p[3] + 0.04,
            p[4],
        ]
    } else {
        p
    }
}

/// Multi-source BFS (4-neighbour): for every pixel, the index of the nearest source pixel and
/// the path length to it (`u32::MAX` where no source is reachable).
pub fn nearest_source(is_source: &[bool], w: usize, h: usize) -> (Vec<u32>, Vec<u32>) {
    let n = w * h;
    let mut nearest = vec![u32::MAX; n];
    let mut dist = vec![u32::MAX; n];
    let mut queue = VecDeque::new();
    for (i, &s) in is_source.iter().enumerate().take(n) {
        if s {
            nearest[i] = i as u32;
            dist[i] = 0;
            queue.push_back(i);
        }
    }
    while let Some(i) = queue.pop_front() {
        let (y, x) = (i / w, i % w);
        let d = dist[i] + 1;
        let mut visit = |j: usize| {
            if dist[j] == u32::MAX {
                dist[j] = d;
                nearest[j] = nearest[i];
                queue.push_back(j);
            }
        };
        if x > 0 {
            visit(i - 1);
        }
        if x + 1 < w {
            visit(i + 1);
        }
        if y > 0 {
            visit(i - w);
        }
        if y + 1 < h {
            visit(i + w);
        }
    }
    (nearest, dist)
}

/// For every pixel, the 4-neighbour path length to the nearest pixel with a different label
/// (pixels on the image border count as next to a change).
pub fn distance_to_change(labels: &[u8], w: usize, h: usize) -> Vec<u32> {
    let mut edge = vec![false; w * h];
    for y in 0..h {
        for x in 0..w {
            let i = y * w + x;
            let l = labels[i];
            edge[i] = x == 0
                || y == 0
                || x + 1 == w
                || y + 1 == h
                || labels[i - 1] != l
                || labels[i + 1] != l
                || labels[i - w] != l
                || labels[i + w] != l;
        }
    }
    nearest_source(&edge, w, h).1
}

/// Which pixels the fitted body covers, and for every pixel the index of the nearest covered
/// pixel (off-body pixels take their nearest on-body part; `u32::MAX` without any).
pub fn nearest_body_part(parts: &crate::parts::PartMap) -> (Vec<bool>, Vec<u32>) {
    let on_body: Vec<bool> = parts
        .labels
        .iter()
        .map(|&p| p != BodyPart::Background)
        .collect();
    let (nearest, _) = nearest_source(&on_body, parts.width, parts.height);
    (on_body, nearest)
}

/// The body-part prior alone as a segmentation: every person pixel (`person_mask >= 0.5`)
/// takes the most likely class of its nearest fitted body part (pixels the body does not cover
/// as off-body), every other pixel is background. The fallback when the colour models find no
/// garment (greyscale or low-contrast photos, clothes close to the background's colour).
pub fn prior_segmentation(
    person_mask: &[f32],
    parts: &crate::parts::PartMap,
) -> super::Segmentation {
    let (w, h) = (parts.width, parts.height);
    let (on_body, nearest) = nearest_body_part(parts);
    let labels = (0..w * h)
        .map(|i| {
            if person_mask.get(i).is_none_or(|&m| m < 0.5) || nearest[i] == u32::MAX {
                return super::SegLabel::Background;
            }
            let prior = class_prior(parts.labels[nearest[i] as usize], !on_body[i]);
            let best = (0..CLASSES.len())
                .max_by(|&a, &b| prior[a].total_cmp(&prior[b]).then(b.cmp(&a)))
                .unwrap_or(0);
            CLASSES[best]
        })
        .collect();
    super::Segmentation {
        width: w,
        height: h,
        labels,
    }
}

/// A segmenter that labels by [`prior_segmentation`] alone (used wherever the photo's colour
/// segmentation found no garment, so that the avatar's canonical views are labelled the same
/// way).
#[derive(Clone, Copy, Debug, Default)]
pub struct PriorSegmenter;

impl super::GarmentSegmenter for PriorSegmenter {
    fn segment(
        &self,
        rgb: &image::RgbImage,
        person_mask: &[f32],
        parts: &crate::parts::PartMap,
    ) -> Result<super::Segmentation, crate::VisionError> {
        super::check_sizes(rgb, person_mask, parts)?;
        Ok(prior_segmentation(person_mask, parts))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_prior_dresses_the_torso_and_legs_and_leaves_the_background() {
        use super::super::SegLabel;
        use crate::parts::PartMap;
        let (w, h) = (4, 3);
        let mut parts = PartMap {
            width: w,
            height: h,
            labels: vec![BodyPart::Background; w * h],
            joint: vec![0; w * h],
            depth: vec![f32::INFINITY; w * h],
            joints_2d: Vec::new(),
            crotch_y: 1.5,
            knee_y: 2.0,
            ankle_y: 2.5,
        };
        parts.labels[1] = BodyPart::Face;
        parts.labels[5] = BodyPart::Torso;
        parts.labels[9] = BodyPart::Legs;
        let mut mask = vec![1.0f32; w * h];
        mask[3] = 0.0;
        let seg = prior_segmentation(&mask, &parts);
        assert_eq!(seg.labels[1], SegLabel::Skin);
        assert_eq!(seg.labels[5], SegLabel::Upper);
        assert_eq!(
            seg.labels[6],
            SegLabel::Upper,
            "off the body: its nearest part's class"
        );
        assert_eq!(seg.labels[9], SegLabel::Lower);
        assert_eq!(
            seg.labels[3],
            SegLabel::Background,
            "outside the person mask"
        );
    }

    #[test]
    fn bfs_distances() {
        let (w, h) = (5, 3);
        let mut src = vec![false; w * h];
        src[0] = true;
        let (near, dist) = nearest_source(&src, w, h);
        assert_eq!(dist[w * 2 + 4], 6);
        assert!(near.iter().all(|&n| n == 0));
        let mut labels = vec![0u8; 49];
        for y in 1..6 {
            for x in 1..6 {
                labels[y * 7 + x] = 1;
            }
        }
        let d = distance_to_change(&labels, 7, 7);
        assert_eq!(d[3 * 7 + 3], 2);
        for p in class_prior(BodyPart::Legs, true) {
            assert!(p > 0.0);
        }
    }
}
