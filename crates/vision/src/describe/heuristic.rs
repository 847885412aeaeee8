//! The heuristic describer: the skirt-like decision (one lower-garment region bridging the
//! legs below the crotch), dress vs separate top, length from the hem against the knee and
//! ankle heights, colour from a named palette and texture from the region's statistics.

use super::colour::{colour_name, dominant_colour};
use super::texture::classify_texture;
use super::{GarmentDescriber, GarmentDescription};
use crate::error::VisionError;
use crate::parts::{BodyPart, PartMap};
use crate::segment::lab::{delta_e, rgb_to_lab};
use crate::segment::{SegLabel, Segmentation};

/// Heuristic describer settings.
#[derive(Clone, Debug, PartialEq)]
pub struct HeuristicDescriber {
    /// A row bridges the legs when this fraction of the gap between them is lower garment.
    pub bridge_fill: f32,
    /// Skirt-like when this fraction of the informative rows bridge.
    pub bridge_rows: f32,
    /// Top and lower garment count as one dress when their mean colours are closer (Lab).
    pub dress_delta_e: f32,
}

impl Default for HeuristicDescriber {
    fn default() -> Self {
        HeuristicDescriber {
            bridge_fill: 0.8,
            bridge_rows: 0.5,
            dress_delta_e: 14.0,
        }
    }
}

/// What the skirt-like rule saw (for debugging and tests).
#[derive(Clone, Debug, PartialEq)]
pub struct BridgeEvidence {
    /// Rows between the crotch and the hem where the legs are apart in the image.
    pub informative_rows: usize,
    /// Of those, rows where the gap between the legs is lower garment.
    pub bridged_rows: usize,
    /// Fraction of the lower garment below the crotch that lies off the fitted body.
    pub off_body_fraction: f32,
    /// The decision.
    pub skirt_like: bool,
}

impl HeuristicDescriber {
    /// The skirt-like rule alone.
    pub fn bridge_evidence(&self, seg: &Segmentation, parts: &PartMap) -> BridgeEvidence {
        let (w, h) = (seg.width, seg.height);
        let hem = lowest_row(seg, SegLabel::Lower).unwrap_or(0);
        let span = (parts.knee_y - parts.crotch_y).max(1.0);
        let y0 = (parts.crotch_y + 0.1 * span).ceil().max(0.0) as usize;
        let y1 = (hem as f32 - 0.03 * span - 1.0).floor().max(0.0) as usize;
        let (mut informative, mut bridged) = (0usize, 0usize);
        // Rows in the lower third of the range (towards the hem) are counted apart: wide
        // trousers can bridge near the crotch, but not between the shins.
        let y_low = y0 + (y1.saturating_sub(y0)) * 2 / 3;
        let (mut informative_low, mut bridged_low) = (0usize, 0usize);
        for y in y0..=y1.min(h.saturating_sub(1)) {
            let Some((a, b)) = leg_gap(parts, y) else {
                continue;
            };
            if b < a + 3 {
                continue;
            }
            let row = &seg.labels[y * w..(y + 1) * w];
            let filled = row[a..b].iter().filter(|&&l| l == SegLabel::Lower).count();
            let is_bridged = filled as f32 >= self.bridge_fill * (b - a) as f32;
            informative += 1;
            bridged += is_bridged as usize;
            if y >= y_low {
                informative_low += 1;
                bridged_low += is_bridged as usize;
            }
        }
        let (mut below, mut off) = (0usize, 0usize);
        let yc = parts.crotch_y.max(0.0) as usize;
        for y in yc.min(h)..h {
            for x in 0..w {
                let i = y * w + x;
                if seg.labels[i] == SegLabel::Lower {
                    below += 1;
                    off += (parts.labels[i] == BodyPart::Background) as usize;
                }
            }
        }
        let off_body_fraction = off as f32 / below.max(1) as f32;
        let skirt_like = if informative >= 3 {
            bridged as f32 >= self.bridge_rows * informative as f32
                && (informative_low < 2 || bridged_low as f32 >= 0.3 * informative_low as f32)
        } else {
            off_body_fraction > 0.15
        };
        BridgeEvidence {
            informative_rows: informative,
            bridged_rows: bridged,
            off_body_fraction,
            skirt_like,
        }
    }

    /// True when the top and the lower garment form one garment: they touch along the waist
    /// and have the same colour, or the lower garment covers 3/4 of the torso.
    pub fn is_one_piece(&self, rgb: &image::RgbImage, seg: &Segmentation, parts: &PartMap) -> bool {
        let (w, h) = (seg.width, seg.height);
        let torso = parts.count(BodyPart::Torso).max(1);
        let lower_on_torso = (0..w * h)
            .filter(|&i| parts.labels[i] == BodyPart::Torso && seg.labels[i] == SegLabel::Lower)
            .count();
        if lower_on_torso * 4 > torso * 3 {
            return true;
        }
        let mut contact = 0usize;
        for y in 0..h.saturating_sub(1) {
            for x in 0..w {
                let i = y * w + x;
                let (a, b) = (seg.labels[i], seg.labels[i + w]);
                contact += ((a == SegLabel::Upper && b == SegLabel::Lower)
                    || (a == SegLabel::Lower && b == SegLabel::Upper))
                    as usize;
            }
        }
        let top_width = top_row_width(seg, SegLabel::Lower);
        if top_width == 0 || (contact as f32) < 0.4 * top_width as f32 {
            return false;
        }
        match (
            mean_lab(rgb, seg, SegLabel::Upper),
            mean_lab(rgb, seg, SegLabel::Lower),
        ) {
            (Some(u), Some(l)) => delta_e(u, l) < self.dress_delta_e,
            _ => false,
        }
    }
}

impl GarmentDescriber for HeuristicDescriber {
    fn describe(
        &self,
        rgb: &image::RgbImage,
        seg: &Segmentation,
        parts: &PartMap,
    ) -> Result<GarmentDescription, VisionError> {
        if rgb.width() as usize != seg.width
            || rgb.height() as usize != seg.height
            || parts.width != seg.width
            || parts.height != seg.height
        {
            return Err(VisionError::Invalid(format!(
                "describe: image {}x{}, segmentation {}x{} and part map {}x{} differ in size",
                rgb.width(),
                rgb.height(),
                seg.width,
                seg.height,
                parts.width,
                parts.height
            )));
        }
        let lower = seg.count(SegLabel::Lower);
        let upper = seg.count(SegLabel::Upper);
        if lower == 0 && upper == 0 {
            return Err(VisionError::Invalid(
                "describe: the segmentation has no garment pixels".into(),
            ));
        }
        let (category, skirt_like, region): (&str, bool, Vec<SegLabel>) = if lower == 0 {
            ("top", false, vec![SegLabel::Upper])
        } else {
            let ev = self.bridge_evidence(seg, parts);
            let one_piece = upper > 0 && self.is_one_piece(rgb, seg, parts);
            let above_knee = hem_position(seg, parts).is_some_and(|u| u < 0.85);
            match (one_piece, ev.skirt_like) {
                (true, true) => ("dress", true, vec![SegLabel::Upper, SegLabel::Lower]),
                (true, false) => ("jumpsuit", false, vec![SegLabel::Upper, SegLabel::Lower]),
                (false, true) => ("skirt", true, vec![SegLabel::Lower]),
                (false, false) if above_knee => ("shorts", false, vec![SegLabel::Lower]),
                (false, false) => ("trousers", false, vec![SegLabel::Lower]),
            }
        };
        let mask: Vec<bool> = seg.labels.iter().map(|l| region.contains(l)).collect();
        let idx: Vec<usize> = (0..mask.len()).filter(|&i| mask[i]).collect();
        let colour_rgb = dominant_colour(rgb, &idx).unwrap_or([128, 128, 128]);
        let length = if lower == 0 {
            None
        } else {
            hem_position(seg, parts).map(|u| length_name(u).to_string())
        };
        Ok(GarmentDescription {
            category: category.into(),
            skirt_like,
            colour: colour_name(colour_rgb).into(),
            colour_rgb,
            texture: classify_texture(rgb, &mask).into(),
            material: "unknown".into(),
            length,
            source: "heuristic".into(),
        })
    }
}

/// Length class of a hem at leg position `u` (see [`hem_position`]).
pub fn length_name(u: f32) -> &'static str {
    if u < 0.65 {
        "mini"
    } else if u < 1.3 {
        "knee"
    } else if u < 1.8 {
        "midi"
    } else {
        "ankle"
    }
}

/// Position of the lower garment's hem along the leg: 0 at the hip joint, 1 at the knee, 2 at
/// the ankle (piecewise linear in image rows), measured on the leg whose thigh looks longest
/// in the image (the least foreshortened); the hem is that leg's lowest lower-garment row.
/// Ratios along a limb survive projection, so this holds for bent and swinging legs.
pub fn hem_position(seg: &Segmentation, parts: &PartMap) -> Option<f32> {
    let j = |n: &str| {
        body::joints::joint_index(n)
            .and_then(|i| parts.joints_2d.get(i))
            .map(|p| p[1])
    };
    let legs = [
        (true, j("left_hip")?, j("left_knee")?, j("left_ankle")?),
        (false, j("right_hip")?, j("right_knee")?, j("right_ankle")?),
    ];
    let &(side, hip, knee, ankle) = legs
        .iter()
        .max_by(|a, b| (a.2 - a.1).total_cmp(&(b.2 - b.1)))?;
    let w = seg.width;
    let mut hem: Option<usize> = None;
    for (i, &l) in seg.labels.iter().enumerate() {
        if l == SegLabel::Lower
            && matches!(parts.labels[i], BodyPart::Legs | BodyPart::Feet)
            && parts.is_left(i) == Some(side)
        {
            hem = Some(hem.map_or(i / w, |h| h.max(i / w)));
        }
    }
    let hem = hem.or_else(|| lowest_row(seg, SegLabel::Lower))? as f32 + 0.5;
    let thigh = (knee - hip).max(1.0);
    let shin = (ankle - knee).max(1.0);
    Some(if hem <= knee {
        (hem - hip) / thigh
    } else {
        1.0 + (hem - knee) / shin
    })
}

/// The columns strictly between the two legs in row `y`: (first gap column, end), from the
/// part map's left- and right-leg pixels; `None` when a leg is missing or they overlap.
fn leg_gap(parts: &PartMap, y: usize) -> Option<(usize, usize)> {
    let w = parts.width;
    let leg = |i: usize| {
        matches!(parts.labels[i], BodyPart::Legs | BodyPart::Feet)
            && parts.joint[i] != 0
            && parts.joint[i] != crate::parts::NO_JOINT
    };
    let (mut l, mut r) = ((w, 0usize, 0usize), (w, 0usize, 0usize));
    for x in 0..w {
        let i = y * w + x;
        if !leg(i) {
            continue;
        }
        let side = match parts.is_left(i) {
            Some(true) => &mut l,
            Some(false) => &mut r,
            None => continue,
        };
        side.0 = side.0.min(x);
        side.1 = side.1.max(x);
        side.2 += 1;
    }
    if l.2 == 0 || r.2 == 0 {
        return None;
    }
    let (a, b) = if l.0 < r.0 { (l, r) } else { (r, l) };
    if a.1 >= b.0 {
        return None;
    }
    Some((a.1 + 1, b.0))
}

/// Lowest image row with at least 3 pixels of `label`.
fn lowest_row(seg: &Segmentation, label: SegLabel) -> Option<usize> {
    (0..seg.height).rev().find(|&y| {
        seg.labels[y * seg.width..(y + 1) * seg.width]
            .iter()
            .filter(|&&l| l == label)
            .count()
            >= 3
    })
}

/// Width (pixel count) of `label` in its topmost row with at least 3 pixels, a few rows down.
fn top_row_width(seg: &Segmentation, label: SegLabel) -> usize {
    let w = seg.width;
    let count = |y: usize| {
        seg.labels[y * w..(y + 1) * w]
            .iter()
            .filter(|&&l| l == label)
            .count()
    };
    match (0..seg.height).find(|&y| count(y) >= 3) {
        Some(y) => count((y + 3).min(seg.height - 1)),
        None => 0,
    }
}

/// Mean Lab colour of the pixels labelled `label`.
fn mean_lab(rgb: &image::RgbImage, seg: &Segmentation, label: SegLabel) -> Option<[f32; 3]> {
    let mut s = [0.0f64; 3];
    let mut n = 0usize;
    for (p, &l) in rgb.pixels().zip(&seg.labels) {
        if l == label {
            let c = rgb_to_lab(p.0);
            for d in 0..3 {
                s[d] += c[d] as f64;
            }
            n += 1;
        }
    }
    (n > 0).then(|| s.map(|v| (v / n as f64) as f32))
}
