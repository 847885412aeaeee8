//! The heuristic describer: the skirt-like decision (one lower-garment region bridging the
//! legs below the crotch), dress vs separate top, length from the hem against the knee and
//! ankle heights, colour from a named palette and texture from the region's statistics.

use super::colour::{colour_name, dominant_colour};
pub use super::legs::{
    hem_position, leg_hems, leg_position, length_name, width_step_hem, without_feet, BAND_MAX,
    BAND_REMAINS, LOOSE_OVER_TIGHT, SHORTS_MAX_HEM,
};
use super::legs::{hem_split_fraction, leg_gap, lowest_row};
use super::texture::classify_texture;
use super::{GarmentDescriber, GarmentDescription};
use crate::error::VisionError;
use crate::parts::{BodyPart, PartMap};
use crate::segment::exposure;
use crate::segment::gmm::Gmm;
use crate::segment::lab::image_to_lab;
use crate::segment::monochrome::is_monochrome;
use crate::segment::{SegLabel, Segmentation, WorkingFrame, WORKING_LONG_SIDE};
use common::colour::{delta_e, rgb8_to_lab};

/// Heuristic describer settings.
#[derive(Clone, Debug, PartialEq)]
pub struct HeuristicDescriber {
    /// A row bridges the legs when this fraction of the gap between them is lower garment.
    pub bridge_fill: f32,
    /// Skirt-like when this fraction of the informative rows bridge.
    pub bridge_rows: f32,
    /// Top and lower garment count as one dress when their mean colours are closer (Lab).
    pub dress_delta_e: f32,
    /// Rows count as informative when the gap between the fitted legs is at least this
    /// fraction of the narrower leg's width.
    pub legs_apart: f32,
    /// A lower garment reaching both ankles is a long skirt or dress (not trousers) only when
    /// it bridges the rows where the fitted legs are at least this many narrower-leg widths
    /// apart: wide trousers on legs held close fill a narrower gap (the shared black-trousers
    /// photo's bridged gaps reach 0.54).
    pub wide_apart: f32,
    /// Not skirt-like when this fraction of the rows towards the hem split into one run per leg.
    pub hem_split: f32,
    /// Skirt-like whatever the hem looks like when the gap rows bridge and this fraction of
    /// the lower garment below the crotch lies off the fitted legs: flared fabric, not trouser
    /// legs (on the vision tests' synthetic subjects trousers and shorts reach at most 0.46,
    /// skirts and dresses at least 0.57). A light shoe or the hem's own colour breaking the
    /// segmentation near the ground splits a skirt's hem into runs per leg.
    pub hangs_off: f32,
    /// One colour model: neither region's pixels are worse explained (mean log-likelihood,
    /// nats) by the other region's mixture than by their own by more than this.
    pub one_model_nats: f32,
    /// One fabric under uneven light: the top and the lower garment also count as one garment
    /// when both are coloured (Lab chroma at least this), their mean colours have nearly the
    /// same chromaticity ([`Self::shaded_chromaticity`]) and differ in brightness by at most
    /// [`Self::shaded_brightness`] (a bodice in the shade of the arms and the bust, a skirt in
    /// the light). Muted colours count (a beige dress: chroma 5-7); grey, black and white
    /// garments are left to the Lab rules: every black top and black pair of trousers has the
    /// same chromaticity (the shared photos' black, grey and denim garments: chroma 0.8-4.4).
    pub shaded_min_chroma: f32,
    /// Largest distance between the two regions' mean chromaticities (r, g, b over their sum)
    /// for [`Self::shaded_min_chroma`]'s rule.
    pub shaded_chromaticity: f32,
    /// Largest brightness ratio (either way) between the two regions for
    /// [`Self::shaded_min_chroma`]'s rule.
    pub shaded_brightness: f32,
    /// Lower garments reaching below the knee are shorts (over leg wear) when the thigh and
    /// the shin parts differ in mean colour by more than this (Lab).
    pub shorts_delta_e: f32,
    /// Long side (pixels) of the person's box at the working resolution (see
    /// [`WorkingFrame`]); larger segmentations are described shrunk to it.
    pub working_long_side: usize,
}

impl Default for HeuristicDescriber {
    fn default() -> Self {
        HeuristicDescriber {
            bridge_fill: 0.8,
            bridge_rows: 0.5,
            dress_delta_e: 14.0,
            legs_apart: 0.25,
            wide_apart: 0.75,
            hem_split: 0.4,
            hangs_off: 0.6,
            one_model_nats: 2.0,
            shaded_min_chroma: 5.0,
            shaded_chromaticity: 0.045,
            shaded_brightness: 2.0,
            shorts_delta_e: 15.0,
            working_long_side: WORKING_LONG_SIDE,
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
    /// Of the rows in the lower half between the crotch and the hem, the fraction where the
    /// lower garment is two separate runs (one per leg); `None` without such rows.
    pub hem_split_fraction: Option<f32>,
    /// The decision.
    pub skirt_like: bool,
}

impl HeuristicDescriber {
    /// The skirt-like rule alone, on `seg` as given: [`GarmentDescriber::describe`] measures
    /// the segmentation after [`without_feet`], so pass that to see what it decided on.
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
        let (mut informative_wide, mut bridged_wide) = (0usize, 0usize);
        for y in y0..=y1.min(h.saturating_sub(1)) {
            let Some((a, b, leg_w)) = leg_gap(parts, y) else {
                continue;
            };
            // Only rows where the fitted legs are visibly apart tell a skirt from trousers.
            if b < a + 3 || ((b - a) as f32) < self.legs_apart * leg_w as f32 {
                continue;
            }
            let row = &seg.labels[y * w..(y + 1) * w];
            let filled = row[a..b].iter().filter(|&&l| l == SegLabel::Lower).count();
            let is_bridged = filled as f32 >= self.bridge_fill * (b - a) as f32;
            if (b - a) as f32 >= self.wide_apart * leg_w as f32 {
                informative_wide += 1;
                bridged_wide += is_bridged as usize;
            }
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
        let hem_split_fraction = hem_split_fraction(seg, parts);
        let gap_filled = if informative >= 3 {
            bridged as f32 >= self.bridge_rows * informative as f32
                && (informative_low < 2 || bridged_low as f32 >= 0.3 * informative_low as f32)
        } else {
            off_body_fraction > 0.15
        };
        // Trousers reach their hem on each leg separately; a skirt's hem is one run.
        // Lower garment down to the ankle on each leg's own pixels: trousers, even when they
        // are wide enough to fill the gap between legs held close together.
        let both_ankles = leg_hems(seg, parts)
            .iter()
            .all(|u| u.is_some_and(|u| u >= 1.8));
        // Rows with the legs wide apart that (nearly) all bridge are a long skirt or dress,
        // which reaches the ankles too; wide trousers on legs held close fill a narrower gap.
        let fully_bridged = informative_wide >= 3 && bridged_wide * 10 >= informative_wide * 9;
        let flared = informative >= 3 && off_body_fraction >= self.hangs_off;
        let skirt_like = gap_filled
            && (flared
                || (hem_split_fraction.is_none_or(|f| f < self.hem_split)
                    && (!both_ankles || fully_bridged)));
        BridgeEvidence {
            informative_rows: informative,
            bridged_rows: bridged,
            off_body_fraction,
            hem_split_fraction,
            skirt_like,
        }
    }

    /// True when the top and the lower garment form one garment: they touch along the waist,
    /// have the same colour and no band of something else separates them at the waist, or the
    /// lower garment covers 3/4 of the torso.
    pub fn is_one_piece(&self, rgb: &image::RgbImage, seg: &Segmentation, parts: &PartMap) -> bool {
        self.one_piece_with(rgb, seg, parts, false)
    }

    /// [`Self::is_one_piece`] for a skirt-like lower garment: a dress may also be one coloured
    /// fabric under uneven light ([`Self::same_fabric_shaded`]). A top and trousers of one
    /// colour stay two garments unless the Lab rules join them (a tracksuit is not a
    /// jumpsuit).
    pub fn is_dress(&self, rgb: &image::RgbImage, seg: &Segmentation, parts: &PartMap) -> bool {
        self.one_piece_with(rgb, seg, parts, true)
    }

    fn one_piece_with(
        &self,
        rgb: &image::RgbImage,
        seg: &Segmentation,
        parts: &PartMap,
        shaded: bool,
    ) -> bool {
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
        let same_mean = match (
            mean_lab(rgb, seg, SegLabel::Upper),
            mean_lab(rgb, seg, SegLabel::Lower),
        ) {
            (Some(u), Some(l)) => delta_e(u, l) < self.dress_delta_e,
            _ => false,
        };
        let one_colour = (same_mean && self.model_gap(rgb, seg) < self.one_model_nats)
            || (shaded && self.same_fabric_shaded(rgb, seg));
        one_colour && waist_band(rgb, seg, parts).is_none_or(|b| !b.boundary)
    }

    /// The rule of [`Self::shaded_min_chroma`]: the top and the lower garment are one coloured
    /// fabric under uneven light (same chromaticity, brightness within a factor).
    pub fn same_fabric_shaded(&self, rgb: &image::RgbImage, seg: &Segmentation) -> bool {
        let (Some(u), Some(l)) = (
            mean_rgb(rgb, seg, SegLabel::Upper),
            mean_rgb(rgb, seg, SegLabel::Lower),
        ) else {
            return false;
        };
        let chroma = |c: [f32; 3]| {
            let lab = rgb8_to_lab(c.map(|v| v.round().clamp(0.0, 255.0) as u8));
            lab[1].hypot(lab[2])
        };
        let (su, sl) = (u.iter().sum::<f32>(), l.iter().sum::<f32>());
        if su <= 0.0 || sl <= 0.0 {
            return false;
        }
        let dist = (0..3)
            .map(|c| (u[c] / su - l[c] / sl).powi(2))
            .sum::<f32>()
            .sqrt();
        let ratio = su.max(sl) / su.min(sl);
        // In a tinted monochrome photo (sepia) every garment has the tint's chromaticity
        // (judged on the whole person: skin and cloth of one hue); checked last, being the
        // costly test.
        let monochrome = || {
            let person: Vec<bool> = seg
                .labels
                .iter()
                .map(|&l| l != SegLabel::Background)
                .collect();
            is_monochrome(&image_to_lab(rgb), &person)
        };
        chroma(u).min(chroma(l)) >= self.shaded_min_chroma
            && dist <= self.shaded_chromaticity
            && ratio <= self.shaded_brightness
            && !monochrome()
    }

    /// How much worse (mean log-likelihood, nats) the upper and lower garment pixels are
    /// explained by the other region's colour mixture than by their own (the smaller of the two:
    /// a patterned garment split unevenly between the labels is explained one way round).
    pub fn model_gap(&self, rgb: &image::RgbImage, seg: &Segmentation) -> f32 {
        let (u, l) = (
            region_lab(rgb, seg, SegLabel::Upper),
            region_lab(rgb, seg, SegLabel::Lower),
        );
        cross_gap(&u, &l)
    }

    /// Shorts over leg wear: when the lower garment's thigh part (crotch to 40 % of the thigh)
    /// and shin part differ in colour, the row below mid-thigh where the colour turns to the
    /// shin's (the shorts' hem).
    pub fn shorts_hem(
        &self,
        rgb: &image::RgbImage,
        seg: &Segmentation,
        parts: &PartMap,
    ) -> Option<usize> {
        let (w, h) = (seg.width, seg.height);
        let (crotch, knee, ankle) = (parts.crotch_y, parts.knee_y, parts.ankle_y);
        if !(crotch < knee && knee < ankle) {
            return None;
        }
        let raw = rgb.as_raw();
        let row_lab = |y: usize| -> Vec<[f32; 3]> {
            (0..w)
                .filter(|&x| seg.labels[y * w + x] == SegLabel::Lower)
                .map(|x| {
                    let k = 3 * (y * w + x);
                    rgb8_to_lab([raw[k], raw[k + 1], raw[k + 2]])
                })
                .collect()
        };
        let band = |a: f32, b: f32| -> Vec<[f32; 3]> {
            let (a, b) = (a.max(0.0) as usize, (b.max(0.0) as usize).min(h));
            (a..b).flat_map(row_lab).collect()
        };
        let thigh = band(crotch, crotch + 0.4 * (knee - crotch));
        let shin = band(knee + 0.15 * (ankle - knee), knee + 0.7 * (ankle - knee));
        if thigh.len() < 30 || shin.len() < 30 {
            return None;
        }
        let (mt, ms) = (mean(&thigh), mean(&shin));
        if delta_e(mt, ms) < self.shorts_delta_e || cross_gap(&thigh, &shin) < self.one_model_nats {
            return None;
        }
        // The hem: the first row below 40 % of the thigh where 3 rows in a row are nearer
        // the shin colour.
        let mut run = 0usize;
        let y0 = (crotch + 0.4 * (knee - crotch)).max(0.0) as usize;
        let y1 = ((knee + 0.15 * (ankle - knee)).max(0.0) as usize).min(h);
        for y in y0..y1 {
            let px = row_lab(y);
            if px.is_empty() {
                continue;
            }
            let m = mean(&px);
            if delta_e(m, ms) < delta_e(m, mt) {
                run += 1;
                if run == 3 {
                    return Some(y - 2);
                }
            } else {
                run = 0;
            }
        }
        Some(y1.saturating_sub(1))
    }
}

/// What the waist band between the torso and the hips shows.
#[derive(Clone, Debug, PartialEq)]
pub struct WaistBand {
    /// Rows of the band (between the spine2 joint and halfway from the hips to the crotch).
    pub rows: usize,
    /// Most consecutive rows where less than half of the person between the hip joints is
    /// garment (a bare midriff or a belt of something else).
    pub bare_run: usize,
    /// True when the band separates the top from the lower garment.
    pub boundary: bool,
}

/// The waist band evidence (`None` without the joints).
pub fn waist_band(rgb: &image::RgbImage, seg: &Segmentation, parts: &PartMap) -> Option<WaistBand> {
    let j = |n: &str| {
        body::joints::joint_index(n)
            .and_then(|i| parts.joints_2d.get(i))
            .copied()
    };
    let (sp, lh, rh) = (j("spine2")?, j("left_hip")?, j("right_hip")?);
    let (w, h) = (seg.width, seg.height);
    let hip_y = 0.5 * (lh[1] + rh[1]);
    let y0 = sp[1].min(hip_y).max(0.0) as usize;
    let y1 = ((0.5 * (hip_y + parts.crotch_y.max(hip_y))).max(0.0) as usize).min(h);
    let xa = lh[0].min(rh[0]).max(0.0) as usize;
    let xb = (lh[0].max(rh[0]).max(0.0) as usize + 1).min(w);
    if y0 >= y1 || xa >= xb {
        return None;
    }
    // Skin-coloured garment pixels count as bare: the colour models may take a bare midriff
    // for part of a top of similar lightness.
    let skin = Gmm::fit(&region_lab(rgb, seg, SegLabel::Skin), 2, 6);
    let mut garment_px = region_lab(rgb, seg, SegLabel::Upper);
    garment_px.extend(region_lab(rgb, seg, SegLabel::Lower));
    let garment_model = Gmm::fit(&garment_px, 3, 6);
    let raw = rgb.as_raw();
    let (mut run, mut best) = (0usize, 0usize);
    for y in y0..y1 {
        let (mut fg, mut garment) = (0usize, 0usize);
        for x in xa..xb {
            let i = y * w + x;
            let l = seg.labels[i];
            if l == SegLabel::Background {
                continue;
            }
            fg += 1;
            if !l.is_garment() {
                continue;
            }
            let bare = match (&skin, &garment_model) {
                (Some(s), Some(g)) => {
                    let c = rgb8_to_lab([raw[3 * i], raw[3 * i + 1], raw[3 * i + 2]]);
                    s.log_density(c) > g.log_density(c) + 1.0
                }
                _ => false,
            };
            garment += (!bare) as usize;
        }
        if fg >= 3 && garment * 2 < fg {
            run += 1;
            best = best.max(run);
        } else {
            run = 0;
        }
    }
    let rows = y1 - y0;
    Some(WaistBand {
        rows,
        bare_run: best,
        boundary: best >= 1.max(rows / 40),
    })
}

/// How much worse (mean log-likelihood, nats) samples `a` and `b` are explained by a colour
/// mixture fitted to the other set than by their own; the smaller of the two directions.
fn cross_gap(a: &[[f32; 3]], b: &[[f32; 3]]) -> f32 {
    let (Some(ga), Some(gb)) = (Gmm::fit(a, 2, 6), Gmm::fit(b, 2, 6)) else {
        return 0.0;
    };
    let mean_ll = |g: &Gmm, xs: &[[f32; 3]]| {
        xs.iter().map(|&x| g.log_density(x).max(-50.0)).sum::<f32>() / xs.len().max(1) as f32
    };
    (mean_ll(&gb, b) - mean_ll(&ga, b)).min(mean_ll(&ga, a) - mean_ll(&gb, a))
}

/// Lab of the pixels labelled `label` (strided down to at most 4000).
fn region_lab(rgb: &image::RgbImage, seg: &Segmentation, label: SegLabel) -> Vec<[f32; 3]> {
    let raw = rgb.as_raw();
    let idx: Vec<usize> = (0..seg.labels.len())
        .filter(|&i| seg.labels[i] == label)
        .collect();
    let step = idx.len().div_ceil(4000).max(1);
    idx.iter()
        .step_by(step)
        .map(|&i| rgb8_to_lab([raw[3 * i], raw[3 * i + 1], raw[3 * i + 2]]))
        .collect()
}

fn mean(v: &[[f32; 3]]) -> [f32; 3] {
    let mut s = [0.0f32; 3];
    for x in v {
        for d in 0..3 {
            s[d] += x[d];
        }
    }
    s.map(|c| c / v.len().max(1) as f32)
}

impl GarmentDescriber for HeuristicDescriber {
    fn describe(
        &self,
        rgb: &image::RgbImage,
        seg: &Segmentation,
        parts: &PartMap,
    ) -> Result<GarmentDescription, VisionError> {
        check_sizes(rgb, seg, parts)?;
        let fg: Vec<bool> = seg
            .labels
            .iter()
            .map(|&l| l != SegLabel::Background)
            .collect();
        match WorkingFrame::from_mask(&fg, seg.width, seg.height, self.working_long_side) {
            Some(frame) => self.describe_in_frame(rgb, seg, &frame.shrink_parts(parts), &frame),
            None => self.describe_native(rgb, seg, parts, exposure::gain(rgb)),
        }
    }

    fn describe_in_frame(
        &self,
        rgb: &image::RgbImage,
        seg: &Segmentation,
        parts: &PartMap,
        frame: &WorkingFrame,
    ) -> Result<GarmentDescription, VisionError> {
        if parts.width != frame.width || parts.height != frame.height {
            return Err(VisionError::Invalid(format!(
                "describe: part map is {}x{}, the working frame {}x{}",
                parts.width, parts.height, frame.width, frame.height
            )));
        }
        if rgb.width() as usize != frame.full_width
            || rgb.height() as usize != frame.full_height
            || seg.width != frame.full_width
            || seg.height != frame.full_height
        {
            return Err(VisionError::Invalid(format!(
                "describe: image {}x{} and segmentation {}x{}, the working frame is for {}x{}",
                rgb.width(),
                rgb.height(),
                seg.width,
                seg.height,
                frame.full_width,
                frame.full_height
            )));
        }
        self.describe_native(
            &frame.shrink_rgb(rgb),
            &frame.shrink_labels(seg),
            parts,
            exposure::gain(rgb),
        )
    }
}

/// Checks that the image, the segmentation and the part map agree in size.
fn check_sizes(
    rgb: &image::RgbImage,
    seg: &Segmentation,
    parts: &PartMap,
) -> Result<(), VisionError> {
    {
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
    }
    Ok(())
}

impl HeuristicDescriber {
    /// Describes at the resolution of `rgb` (sizes already checked), the rules seeing its
    /// colours scaled by the whole photo's exposure `gain` ([`exposure::gain`]).
    fn describe_native(
        &self,
        rgb: &image::RgbImage,
        seg: &Segmentation,
        parts: &PartMap,
        gain: f32,
    ) -> Result<GarmentDescription, VisionError> {
        // The rules judge the photo at a normal exposure; the colour and texture reported are
        // the photo's own.
        let photo = rgb;
        let brightened = exposure::apply(rgb, gain);
        let rgb = brightened.as_ref().unwrap_or(rgb);
        let seg = &without_feet(seg, parts);
        let lower = seg.count(SegLabel::Lower);
        let upper = seg.count(SegLabel::Upper);
        if lower == 0 && upper == 0 {
            return Err(VisionError::NoGarment(
                "the segmentation has no upper or lower garment pixels".into(),
            ));
        }
        let mut shorts_hem: Option<usize> = None;
        let (category, skirt_like, region): (&str, bool, Vec<SegLabel>) = if lower == 0 {
            ("top", false, vec![SegLabel::Upper])
        } else {
            let ev = self.bridge_evidence(seg, parts);
            let one_piece = upper > 0
                && if ev.skirt_like {
                    self.is_dress(rgb, seg, parts)
                } else {
                    self.is_one_piece(rgb, seg, parts)
                };
            // A leg garment whose hem is knee length or shorter (the length classes' "knee"
            // reaches to the upper shin: long basketball and board shorts) is shorts; cropped
            // trousers reach mid-calf ("midi") or lower.
            let above_knee = hem_position(seg, parts).is_some_and(|u| u < SHORTS_MAX_HEM);
            if !one_piece && !ev.skirt_like && !above_knee {
                shorts_hem = self
                    .shorts_hem(rgb, seg, parts)
                    .or_else(|| width_step_hem(seg, parts));
            }
            match (one_piece, ev.skirt_like) {
                (true, true) => ("dress", true, vec![SegLabel::Upper, SegLabel::Lower]),
                (true, false) => ("jumpsuit", false, vec![SegLabel::Upper, SegLabel::Lower]),
                (false, true) => ("skirt", true, vec![SegLabel::Lower]),
                (false, false) if above_knee || shorts_hem.is_some() => {
                    ("shorts", false, vec![SegLabel::Lower])
                }
                (false, false) => ("trousers", false, vec![SegLabel::Lower]),
            }
        };
        let w = seg.width;
        let mask: Vec<bool> = seg
            .labels
            .iter()
            .enumerate()
            .map(|(i, l)| region.contains(l) && shorts_hem.is_none_or(|y| i / w <= y))
            .collect();
        let idx: Vec<usize> = (0..mask.len()).filter(|&i| mask[i]).collect();
        let colour_rgb = dominant_colour(photo, &idx).unwrap_or([128, 128, 128]);
        let length = if lower == 0 {
            None
        } else if let Some(y) = shorts_hem {
            Some(length_name(leg_position(parts, y as f32 + 0.5)).to_string())
        } else {
            hem_position(seg, parts).map(|u| length_name(u).to_string())
        };
        Ok(GarmentDescription {
            category: category.into(),
            skirt_like,
            colour: colour_name(colour_rgb).into(),
            colour_rgb,
            texture: classify_texture(photo, &mask).into(),
            material: "unknown".into(),
            length,
            source: "heuristic".into(),
        })
    }
}

/// The upper garment worn with a lower one (a top over trousers, shorts or a skirt), described
/// from the segmentation's upper-garment pixels: category `top`, its dominant colour and
/// texture, no length. `None` without upper-garment pixels. `rgb` and `seg` share one size.
pub fn describe_upper(rgb: &image::RgbImage, seg: &Segmentation) -> Option<GarmentDescription> {
    let mask: Vec<bool> = seg.labels.iter().map(|&l| l == SegLabel::Upper).collect();
    let idx: Vec<usize> = (0..mask.len()).filter(|&i| mask[i]).collect();
    if idx.is_empty() || rgb.width() as usize != seg.width || rgb.height() as usize != seg.height {
        return None;
    }
    let colour_rgb = dominant_colour(rgb, &idx).unwrap_or([128, 128, 128]);
    Some(GarmentDescription {
        category: "top".into(),
        skirt_like: false,
        colour: colour_name(colour_rgb).into(),
        colour_rgb,
        texture: classify_texture(rgb, &mask).into(),
        material: "unknown".into(),
        length: None,
        source: "heuristic".into(),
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

/// Mean sRGB colour (0-255) of the pixels labelled `label`.
fn mean_rgb(rgb: &image::RgbImage, seg: &Segmentation, label: SegLabel) -> Option<[f32; 3]> {
    mean_of(rgb, seg, label, |p| p.map(f32::from))
}

/// Mean Lab colour of the pixels labelled `label`.
fn mean_lab(rgb: &image::RgbImage, seg: &Segmentation, label: SegLabel) -> Option<[f32; 3]> {
    mean_of(rgb, seg, label, rgb8_to_lab)
}

/// Mean of `f` over the pixels labelled `label`.
fn mean_of(
    rgb: &image::RgbImage,
    seg: &Segmentation,
    label: SegLabel,
    f: impl Fn([u8; 3]) -> [f32; 3],
) -> Option<[f32; 3]> {
    let mut s = [0.0f64; 3];
    let mut n = 0usize;
    for (p, &l) in rgb.pixels().zip(&seg.labels) {
        if l == label {
            for (acc, v) in s.iter_mut().zip(f(p.0)) {
                *acc += v as f64;
            }
            n += 1;
        }
    }
    (n > 0).then(|| s.map(|v| (v / n as f64) as f32))
}
