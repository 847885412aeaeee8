//! The heuristic describer: the skirt-like decision (one lower-garment region bridging the
//! legs below the crotch), dress vs separate top, length from the hem against the knee and
//! ankle heights, colour from a named palette and texture from the region's statistics.

use super::colour::{colour_name, dominant_colour};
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
        // (judged on the whole person: skin and cloth of one hue).
        let person: Vec<bool> = seg
            .labels
            .iter()
            .map(|&l| l != SegLabel::Background)
            .collect();
        if is_monochrome(&image_to_lab(rgb), &person) {
            return false;
        }
        chroma(u).min(chroma(l)) >= self.shaded_min_chroma
            && dist <= self.shaded_chromaticity
            && ratio <= self.shaded_brightness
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

/// Of the rows in the lower half between the crotch and the lower garment's hem, the fraction
/// (among rows with lower garment) where it is two or more runs that background separates
/// (gaps and runs under 2 pixels ignored).
fn hem_split_fraction(seg: &Segmentation, parts: &PartMap) -> Option<f32> {
    let w = seg.width;
    let hem = lowest_row(seg, SegLabel::Lower)?;
    let crotch = parts.crotch_y.max(0.0);
    if (hem as f32) <= crotch + 4.0 {
        return None;
    }
    let y0 = (crotch + 0.5 * (hem as f32 - crotch)) as usize;
    let (mut rows, mut split) = (0usize, 0usize);
    for y in y0..=hem {
        let row = &seg.labels[y * w..(y + 1) * w];
        // Runs of lower garment; a gap of one pixel does not end a run.
        let (mut runs, mut len, mut last) = (0usize, 0usize, None::<usize>);
        for x in (0..w).filter(|&x| row[x] == SegLabel::Lower) {
            // Runs are apart only where the person's silhouette is: a patch of other labels
            // inside one piece of cloth (a print, shading, a label error) does not split it.
            let apart = |p: usize| {
                x > p + 2
                    && row[p + 1..x]
                        .iter()
                        .filter(|&&l| l == SegLabel::Background)
                        .count()
                        >= 2
            };
            if last.is_some_and(apart) {
                runs += (len >= 2) as usize;
                len = 0;
            }
            len += 1;
            last = Some(x);
        }
        runs += (len >= 2) as usize;
        if runs > 0 {
            rows += 1;
            split += (runs >= 2) as usize;
        }
    }
    (rows >= 3).then(|| split as f32 / rows as f32)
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

/// The lowest hem (leg position, [`hem_position`]) of shorts: the upper limit of the "knee"
/// length class ([`length_name`]).
pub const SHORTS_MAX_HEM: f32 = 1.3;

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
/// in the image (the least foreshortened); the hem is the lowest row of that leg's lower
/// garment (main body, see [`main_body_lowest`]).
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
    let hem = main_body_lowest(&leg_lower_counts(seg, parts, side));
    let hem = hem.or_else(|| lowest_row(seg, SegLabel::Lower))? as f32 + 0.5;
    let thigh = (knee - hip).max(1.0);
    let shin = (ankle - knee).max(1.0);
    Some(if hem <= knee {
        (hem - hip) / thigh
    } else {
        1.0 + (hem - knee) / shin
    })
}

/// `seg` with the lower-garment pixels on the part map's feet below the ankle joints taken for
/// shoes (`Other`). A garment does not dress the feet, and a light shoe under a skirt whose
/// colours it shares would otherwise reach the ground on each leg apart, the mark of trousers.
pub fn without_feet(seg: &Segmentation, parts: &PartMap) -> Segmentation {
    let mut out = seg.clone();
    let w = seg.width.max(1);
    for (i, l) in out.labels.iter_mut().enumerate() {
        if *l == SegLabel::Lower
            && parts.labels[i] == BodyPart::Feet
            && leg_position(parts, (i / w) as f32 + 0.5) > 2.0
        {
            *l = SegLabel::Other;
        }
    }
    out
}

/// Position of image row `y` along the legs (0 at the hip joints, 1 at the knees, 2 at the
/// ankles; means of both legs).
pub fn leg_position(parts: &PartMap, y: f32) -> f32 {
    let j = |a: &str, b: &str| {
        let v: Vec<f32> = [a, b]
            .iter()
            .filter_map(|n| body::joints::joint_index(n).and_then(|i| parts.joints_2d.get(i)))
            .map(|p| p[1])
            .collect();
        v.iter().sum::<f32>() / v.len().max(1) as f32
    };
    let (hip, knee, ankle) = (
        j("left_hip", "right_hip"),
        j("left_knee", "right_knee"),
        j("left_ankle", "right_ankle"),
    );
    if y <= knee {
        (y - hip) / (knee - hip).max(1.0)
    } else {
        1.0 + (y - knee) / (ankle - knee).max(1.0)
    }
}

/// Position along each leg (left, right; as [`hem_position`]) of the lowest row of the lower
/// garment (main body) on that leg's own pixels of the part map.
pub fn leg_hems(seg: &Segmentation, parts: &PartMap) -> [Option<f32>; 2] {
    let j = |n: &str| {
        body::joints::joint_index(n)
            .and_then(|i| parts.joints_2d.get(i))
            .map(|p| p[1])
    };
    let low = [true, false].map(|left| main_body_lowest(&leg_lower_counts(seg, parts, left)));
    let mut out = [None; 2];
    for (k, side) in ["left", "right"].iter().enumerate() {
        let (Some(hip), Some(knee), Some(ankle), Some(hem)) = (
            j(&format!("{side}_hip")),
            j(&format!("{side}_knee")),
            j(&format!("{side}_ankle")),
            low[k],
        ) else {
            continue;
        };
        let y = hem as f32 + 0.5;
        out[k] = Some(if y <= knee {
            (y - hip) / (knee - hip).max(1.0)
        } else {
            1.0 + (y - knee) / (ankle - knee).max(1.0)
        });
    }
    out
}

/// The columns strictly between the two legs in row `y`: (first gap column, end, width of the
/// narrower leg), from the
/// part map's left- and right-leg pixels; `None` when a leg is missing or they overlap.
fn leg_gap(parts: &PartMap, y: usize) -> Option<(usize, usize, usize)> {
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
    Some((a.1 + 1, b.0, (a.1 + 1 - a.0).min(b.1 + 1 - b.0)))
}

/// Lowest row of the main body of a region given its pixel count per row: the lowest row
/// holding at least 3 pixels and a fifth of the widest row, so a thin mislabelled strip (a
/// pixel or two wide) trailing below the real hem does not count as hem.
fn main_body_lowest(counts: &[usize]) -> Option<usize> {
    let widest = counts.iter().copied().max()?;
    let need = 3.max(widest.div_ceil(5));
    counts.iter().rposition(|&c| c >= need)
}

/// Lowest row of the main body of `label` (see [`main_body_lowest`]).
fn lowest_row(seg: &Segmentation, label: SegLabel) -> Option<usize> {
    let counts: Vec<usize> = (0..seg.height)
        .map(|y| {
            seg.labels[y * seg.width..(y + 1) * seg.width]
                .iter()
                .filter(|&&l| l == label)
                .count()
        })
        .collect();
    main_body_lowest(&counts)
}

/// Shorts over leg wear of the same colour (tights, leggings) with a hem band of another
/// colour: between mid-thigh and the upper shin, a band of rows where both legs' lower garment
/// breaks off at once (the band), under rows where it is wide and over rows where it goes on,
/// narrower (loose fabric ending over a close-fitting layer). Returns the row above the band.
/// Trousers neither break off on both legs at once nor go on narrower after a break.
pub fn width_step_hem(seg: &Segmentation, parts: &PartMap) -> Option<usize> {
    let (w, h) = (seg.width, seg.height);
    let (crotch, knee, ankle) = (parts.crotch_y, parts.knee_y, parts.ankle_y);
    if !(crotch < knee && knee < ankle) {
        return None;
    }
    let x_of = |n: &str| {
        body::joints::joint_index(n)
            .and_then(|i| parts.joints_2d.get(i))
            .map(|p| p[0])
    };
    let mid = 0.5 * (x_of("left_hip")? + x_of("right_hip")?);
    let mid = (mid.max(0.0) as usize).min(w);
    let widths = |y: usize| {
        let row = &seg.labels[y * w..(y + 1) * w];
        let left = row[..mid].iter().filter(|&&l| l == SegLabel::Lower).count();
        let right = row[mid..].iter().filter(|&&l| l == SegLabel::Lower).count();
        [left, right]
    };
    let leg = ankle - crotch;
    let k = ((0.04 * leg) as usize).max(3);
    let max_band = ((BAND_MAX * leg) as usize).max(2);
    let y0 = ((crotch + 0.5 * (knee - crotch)).max(0.0) as usize).max(k);
    let y1 = ((knee + 0.35 * (ankle - knee)).max(0.0) as usize).min(h.saturating_sub(k + 1));
    let quantile = |rows: std::ops::Range<usize>, side: usize, q: f32| {
        let mut v: Vec<usize> = rows.map(|r| widths(r)[side]).collect();
        v.sort_unstable();
        let i = ((v.len() as f32 * q) as usize).min(v.len().saturating_sub(1));
        v.get(i).copied().unwrap_or(0)
    };
    let median = |rows: std::ops::Range<usize>, side: usize| quantile(rows, side, 0.5);
    let broken = |y: usize, above: [usize; 2]| {
        let wy = widths(y);
        (0..2).all(|s| (wy[s] as f32) <= BAND_REMAINS * above[s] as f32)
    };
    let mut y = y0;
    while y < y1 {
        // The garment's width over the thigh above: three band heights (a hem seen at an angle
        // narrows the garment over a few rows before the band), their upper fifth (a hand or a
        // ball in front of the thigh only narrows it).
        let back = y.saturating_sub(3 * k).max(y0.saturating_sub(k));
        let above = [quantile(back..y, 0, 0.8), quantile(back..y, 1, 0.8)];
        if above.iter().all(|&a| a >= 4) && broken(y, above) {
            let end = (y..(y + max_band + 1).min(h)).find(|&r| !broken(r, above))?;
            if end + k >= h || end == y {
                return None;
            }
            let below = [median(end..end + k, 0), median(end..end + k, 1)];
            // On both legs, and by LOOSE_OVER_TIGHT on average over them (one leg's outline
            // can be a few pixels off: an ink line, a hand).
            let ratio = |s: usize| above[s] as f32 / below[s].max(1) as f32;
            let goes_on_narrower = (0..2).all(|s| below[s] > 0 && ratio(s) > 1.0)
                && ratio(0) + ratio(1) >= 2.0 * LOOSE_OVER_TIGHT;
            return (end - y <= max_band && goes_on_narrower).then_some(y - 1);
        }
        y += 1;
    }
    None
}

/// See [`width_step_hem`]: in the band's rows both legs keep at most this share of the lower
/// garment's width above it. A band of another colour breaks the garment off; seen partly (a
/// stripe or piping half read as the garment, as in a greyscale photo) it still takes two
/// thirds of the width, which trousers never lose on both legs at once.
pub const BAND_REMAINS: f32 = 0.35;
/// See [`width_step_hem`]: the band is at most this share of the hip-to-ankle length.
pub const BAND_MAX: f32 = 0.15;
/// See [`width_step_hem`]: the garment above the band is wider than the leg wear below it on
/// both legs, and at least this much on average over them.
pub const LOOSE_OVER_TIGHT: f32 = 1.15;

/// Per-row counts of lower-garment pixels on the leg/foot pixels of one side.
fn leg_lower_counts(seg: &Segmentation, parts: &PartMap, left: bool) -> Vec<usize> {
    let w = seg.width;
    let mut counts = vec![0usize; seg.height];
    for (i, &l) in seg.labels.iter().enumerate() {
        if l == SegLabel::Lower
            && matches!(parts.labels[i], BodyPart::Legs | BodyPart::Feet)
            && parts.is_left(i) == Some(left)
        {
            counts[i / w] += 1;
        }
    }
    counts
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

#[cfg(test)]
mod tests {
    use super::*;

    /// A 100 x 200 part map with the hips at x 40 and 60, the crotch at row 60, the knees at
    /// row 120 and the ankles at row 180.
    fn parts() -> PartMap {
        let (w, h) = (100, 200);
        let mut joints = vec![[50.0f32, 100.0, 1.0]; body::joints::NUM_JOINTS];
        let mut put = |n: &str, x: f32, y: f32| {
            joints[body::joints::joint_index(n).unwrap()] = [x, y, 1.0];
        };
        put("left_hip", 40.0, 55.0);
        put("right_hip", 60.0, 55.0);
        PartMap {
            width: w,
            height: h,
            labels: vec![BodyPart::Background; w * h],
            joint: vec![0; w * h],
            depth: vec![f32::INFINITY; w * h],
            joints_2d: joints,
            crotch_y: 60.0,
            knee_y: 120.0,
            ankle_y: 180.0,
        }
    }

    /// Lower garment on both legs, row by row: `half_width(y)` pixels each side of x 35 and 65
    /// (0: none).
    fn legs(half_width: impl Fn(usize) -> usize) -> Segmentation {
        let mut seg = Segmentation::background(100, 200);
        for y in 60..180 {
            let hw = half_width(y);
            for centre in [35usize, 65] {
                for x in centre.saturating_sub(hw)..(centre + hw).min(100) {
                    if hw > 0 {
                        seg.labels[y * 100 + x] = SegLabel::Lower;
                    }
                }
            }
        }
        seg
    }

    #[test]
    fn a_hem_band_between_loose_shorts_and_tights_is_found() {
        // Shorts 12 px wide each side down to row 110, a white band to row 114, tights 8 px.
        let seg = legs(|y| match y {
            ..110 => 12,
            110..114 => 0,
            _ => 8,
        });
        assert_eq!(width_step_hem(&seg, &parts()), Some(109));
    }

    #[test]
    fn a_hem_band_seen_at_an_angle_and_partly_read_as_garment_is_found() {
        // As the greyscale basketball photo: the shorts narrow over the rows before the band
        // (the hem seen at an angle), the band keeps 4 of 24 px per leg, a hand narrows one
        // thigh higher up.
        let mut seg = legs(|y| match y {
            ..106 => 12,
            106..110 => 12 - (y - 105) * 2,
            110..113 => 2,
            _ => 8,
        });
        for y in 80..100 {
            for x in 53..75 {
                seg.labels[y * 100 + x] = SegLabel::Skin;
            }
        }
        // Row 109 keeps 8 of 24 px: the band starts there.
        assert_eq!(width_step_hem(&seg, &parts()), Some(108));
    }

    #[test]
    fn trousers_tapering_or_ending_have_no_hem_band() {
        // Tapered trousers: no break.
        let seg = legs(|y| 14 - (y - 60) / 12);
        assert_eq!(width_step_hem(&seg, &parts()), None);
        // A gap that does not end (the garment ends there: bare legs below).
        let seg = legs(|y| if y < 110 { 12 } else { 0 });
        assert_eq!(width_step_hem(&seg, &parts()), None);
        // A break on one leg only (a hand over the thigh).
        let mut seg = legs(|_| 10);
        for y in 100..104 {
            for x in 20..50 {
                seg.labels[y * 100 + x] = SegLabel::Skin;
            }
        }
        assert_eq!(width_step_hem(&seg, &parts()), None);
        // After the band, the same width goes on: a stripe across trousers, not shorts.
        let seg = legs(|y| if (110..114).contains(&y) { 0 } else { 12 });
        assert_eq!(width_step_hem(&seg, &parts()), None);
    }
}
