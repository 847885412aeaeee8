//! The default garment segmenter: Gaussian-mixture colour models in CIE Lab, seeded by the
//! body-part map, refined by EM, labelled per pixel by MAP with a part-based spatial prior and
//! cleaned up by label morphology. Needs no model file.

use rayon::prelude::*;

use super::exposure;
use super::gmm::Gmm;
use super::lab::image_to_lab;
use super::monochrome::{drop_chroma, is_monochrome};
use super::morph::{fill_holes, majority_filter, remove_small};
use super::prior::{class_prior, distance_to_change, CLASSES};
use super::working::{WorkingFrame, WORKING_LONG_SIDE};
use super::{check_sizes, GarmentSegmenter, SegLabel, Segmentation};
use crate::error::VisionError;
use crate::parts::{BodyPart, PartMap};

/// Colour-model segmenter settings (see the module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct ColorModelSegmenter {
    /// Gaussian components per class.
    pub components: usize,
    /// EM iterations per fit.
    pub em_iters: usize,
    /// Label/refit rounds after the seeded fit.
    pub rounds: usize,
    /// Most samples used per fit (evenly strided).
    pub max_samples: usize,
    /// Seed pixels must be this far inside their part, as a fraction of the person's height.
    pub seed_inset: f32,
    /// 3x3 majority-filter passes.
    pub smoothing_passes: usize,
    /// Components smaller than this fraction of the person's area are merged into a neighbour.
    pub min_component: f32,
    /// Holes inside a garment smaller than this fraction of the person's area are filled.
    pub max_hole: f32,
    /// Long side (pixels) of the person's box at the working resolution; larger photos are
    /// segmented shrunk to it and the labels mapped back (see [`WorkingFrame`]).
    pub working_long_side: usize,
    /// Judge skin against the photo's own colourfulness: a washed-out photo's chroma is
    /// stretched until its skin reaches [`REFERENCE_SKIN_CHROMA`], and a greyscale one drops
    /// the chroma tests. For photos the default segmenter finds no garment in (the front end
    /// retries with it before the body-part prior).
    pub normalise_chroma: bool,
}

impl Default for ColorModelSegmenter {
    fn default() -> Self {
        ColorModelSegmenter {
            components: 3,
            em_iters: 8,
            rounds: 2,
            max_samples: 6000,
            seed_inset: 0.012,
            smoothing_passes: 2,
            min_component: 0.002,
            max_hole: 0.03,
            working_long_side: WORKING_LONG_SIDE,
            normalise_chroma: false,
        }
    }
}

/// Squared chroma Mahalanobis distance from the skin model below which a pixel looks like skin.
const SKIN_CHROMA_D2: f32 = 9.0;
/// A garment part whose seeds look like skin at least this often is bare.
const BARE_SKIN_FRACTION: f32 = 0.8;
/// A lower part this skin-like is bare when its other seeds are the upper garment.
const HALF_BARE_FRACTION: f32 = 0.4;

/// Index of a class in [`CLASSES`].
const SKIN: usize = 0;
const HAIR: usize = 1;
const UPPER: usize = 2;
const LOWER: usize = 3;
const OTHER: usize = 4;

impl GarmentSegmenter for ColorModelSegmenter {
    fn segment(
        &self,
        rgb: &image::RgbImage,
        person_mask: &[f32],
        parts: &PartMap,
    ) -> Result<Segmentation, VisionError> {
        let (w, h) = check_sizes(rgb, person_mask, parts)?;
        match WorkingFrame::from_soft_mask(person_mask, w, h, self.working_long_side) {
            Some(frame) => {
                self.segment_in_frame(rgb, person_mask, &frame.shrink_parts(parts), &frame)
            }
            None => Ok(self.segment_native(rgb, person_mask, parts, exposure::gain(rgb))),
        }
    }
}

impl ColorModelSegmenter {
    /// Segments at the reduced resolution of `frame` (`parts` is the part map of the working
    /// image, e.g. rendered with [`WorkingFrame::camera`]) and maps the labels back to the full
    /// resolution of `rgb`, restricted to the full-resolution person mask.
    pub fn segment_in_frame(
        &self,
        rgb: &image::RgbImage,
        person_mask: &[f32],
        parts: &PartMap,
        frame: &WorkingFrame,
    ) -> Result<Segmentation, VisionError> {
        let (w, h) = (rgb.width() as usize, rgb.height() as usize);
        if w != frame.full_width || h != frame.full_height || person_mask.len() != w * h {
            return Err(VisionError::Invalid(format!(
                "segment: image {w}x{h} with {} mask values, the working frame is for {}x{}",
                person_mask.len(),
                frame.full_width,
                frame.full_height
            )));
        }
        if parts.width != frame.width || parts.height != frame.height {
            return Err(VisionError::Invalid(format!(
                "segment: part map is {}x{}, the working frame {}x{}",
                parts.width, parts.height, frame.width, frame.height
            )));
        }
        let small = self.segment_native(
            &frame.shrink_rgb(rgb),
            &frame.shrink_mask(person_mask),
            parts,
            exposure::gain(rgb),
        );
        let fg: Vec<bool> = person_mask.iter().map(|&m| m >= 0.5).collect();
        Ok(frame.expand_labels(&small, &fg))
    }

    /// Segments at the resolution of `rgb` (sizes already checked), its colours scaled by the
    /// whole photo's exposure `gain` ([`exposure::gain`]).
    fn segment_native(
        &self,
        rgb: &image::RgbImage,
        person_mask: &[f32],
        parts: &PartMap,
        gain: f32,
    ) -> Segmentation {
        let (w, h) = (rgb.width() as usize, rgb.height() as usize);
        let fg: Vec<bool> = person_mask.iter().map(|&m| m >= 0.5).collect();
        let fg_count = fg.iter().filter(|&&f| f).count();
        let mut seg = Segmentation::background(w, h);
        if fg_count == 0 {
            return seg;
        }
        let brightened = exposure::apply(rgb, gain);
        let mut lab = image_to_lab(brightened.as_ref().unwrap_or(rgb));
        let person_height = person_rows(&fg, w) as f32;
        let mut seeds = seed_classes(parts, &fg, w, h, self.seed_inset * person_height);
        // A tinted monochrome photo (sepia, a duotone filter) is segmented as greyscale: its
        // one hue would make every pixel skin-coloured.
        let monochrome = is_monochrome(&lab, &fg);
        if monochrome {
            drop_chroma(&mut lab);
        }
        let achromatic =
            monochrome || (self.normalise_chroma && normalise_chroma(&mut lab, &seeds[SKIN]));
        seeds[SKIN] = skin_locus_seeds(&lab, std::mem::take(&mut seeds[SKIN]), achromatic);
        let models = self.fit_seeded(&lab, w, &seeds, achromatic);
        // Nearest body part of every pixel (off-body pixels take their nearest on-body part).
        let (on_body, nearest) = super::prior::nearest_body_part(parts);
        let shin: Vec<u8> = ["left_knee", "right_knee"]
            .iter()
            .filter_map(|n| body::joints::joint_index(n).map(|j| j as u8))
            .collect();
        let priors: Vec<[f32; 5]> = (0..w * h)
            .into_par_iter()
            .map(|i| {
                let src = nearest[i];
                if src == u32::MAX {
                    class_prior(BodyPart::Background, true)
                } else {
                    let s = src as usize;
                    let mut p = class_prior(parts.labels[s], !on_body[i]);
                    if parts.labels[s] == BodyPart::Legs && shin.contains(&parts.joint[s]) {
                        // Shins are bare as often as covered.
                        p[SKIN] = p[SKIN].max(p[LOWER]);
                    }
                    p
                }
                .map(|p| p.max(1e-4).ln())
            })
            .collect();
        let mut models = models;
        let mut cls = map_labels(&lab, &fg, &priors, &models);
        for _ in 0..self.rounds {
            let refit: Vec<Option<Gmm>> = (0..CLASSES.len())
                .into_par_iter()
                .map(|c| {
                    let idx: Vec<usize> = (0..w * h).filter(|&i| cls[i] == c as u8).collect();
                    if idx.len() < 20 {
                        return models[c].clone();
                    }
                    let samples = strided(&lab, &idx, self.max_samples);
                    Gmm::fit(&samples, self.components, self.em_iters).or(models[c].clone())
                })
                .collect();
            models = refit;
            cls = map_labels(&lab, &fg, &priors, &models);
        }
        for (l, (&c, &f)) in seg.labels.iter_mut().zip(cls.iter().zip(&fg)) {
            if f {
                *l = CLASSES[c as usize];
            }
        }
        self.clean(&mut seg, parts, fg_count);
        seg
    }

    /// Fits one mixture per class to its seeds; non-skin seeds that look like skin (bare skin
    /// inside a garment part, up to 70 % of it) are dropped before the final fit, and a garment
    /// class whose seeds mostly look like skin gets no model (that garment is absent).
    fn fit_seeded(
        &self,
        lab: &[[f32; 3]],
        w: usize,
        seeds: &[Vec<usize>; 5],
        achromatic: bool,
    ) -> Vec<Option<Gmm>> {
        let fit = |idx: &[usize]| -> Option<Gmm> {
            if idx.len() < 20 {
                return None;
            }
            Gmm::fit(
                &strided(lab, idx, self.max_samples),
                self.components,
                self.em_iters,
            )
        };
        let mut models: Vec<Option<Gmm>> = seeds.par_iter().map(|s| fit(s)).collect();
        // A greyscale photo has no skin chroma to tell bare skin from cloth by.
        let chroma = ChromaModel::fit(lab, &seeds[SKIN]).filter(|_| !achromatic);
        // A seed looks like skin only if the skin mixture and the skin chroma (with its
        // lightness floor) both say so: face seeds can hold hair and shadow, which would make
        // black cloth "skin" for the mixture alone.
        let chroma_skin = |i: usize| chroma.as_ref().is_none_or(|c| c.skin_like(lab[i]));
        if let Some(skin) = models[SKIN].clone() {
            let thr = percentile(
                seeds[SKIN]
                    .iter()
                    .map(|&i| skin.log_density(lab[i]))
                    .collect(),
                0.2,
            );
            for c in [HAIR, UPPER, LOWER, OTHER] {
                let keep: Vec<usize> = seeds[c]
                    .iter()
                    .copied()
                    .filter(|&i| skin.log_density(lab[i]) < thr || !chroma_skin(i))
                    .collect();
                if keep.len() * 10 >= seeds[c].len() * 3 && keep.len() < seeds[c].len() {
                    models[c] = fit(&keep).or(models[c].take());
                } else if keep.len() * 10 < seeds[c].len() * 3 && matches!(c, UPPER | LOWER) {
                    // Mostly bare skin: the part is not covered by that garment (a top alone, or
                    // a lower garment over a bare torso); a model of the skin would claim it.
                    models[c] = None;
                }
            }
        }
        if let Some(chroma) = &chroma {
            for c in [UPPER, LOWER] {
                if models[c].is_some() && !self.garment_present(lab, w, seeds, chroma, c) {
                    models[c] = None;
                }
            }
        }
        models
    }

    /// Whether the seeds of garment class `c` (upper or lower) show a garment rather than bare
    /// skin. Seeds are judged by chroma (a*, b*) against the skin of the face and hands, which
    /// shading changes much less than lightness: a part whose seeds are mostly skin-coloured is
    /// bare, and so is a lower part that is half skin-coloured and whose lower rows are skin
    /// (the hem of a long top, or shadow, covers only its top rows).
    fn garment_present(
        &self,
        lab: &[[f32; 3]],
        w: usize,
        seeds: &[Vec<usize>; 5],
        chroma: &ChromaModel,
        c: usize,
    ) -> bool {
        let n = seeds[c].len();
        if n < 20 {
            return true;
        }
        let covered: Vec<usize> = seeds[c]
            .iter()
            .copied()
            .filter(|&i| !chroma.skin_like(lab[i]))
            .collect();
        let skin_fraction = 1.0 - covered.len() as f32 / n as f32;
        if skin_fraction >= BARE_SKIN_FRACTION {
            return false;
        }
        if c == LOWER && skin_fraction >= HALF_BARE_FRACTION {
            // Any lower garment covers the whole seed band below the crotch; a long top's hem
            // or the shadow of the crotch only its upper rows.
            let mut rows: Vec<usize> = seeds[c].iter().map(|&i| i / w).collect();
            rows.sort_unstable();
            let mid = rows[rows.len() / 2];
            let below = seeds[c].iter().filter(|&&i| i / w > mid).count();
            let below_covered = covered.iter().filter(|&&i| i / w > mid).count();
            if below >= 10 && (below - below_covered) as f32 >= BARE_SKIN_FRACTION * below as f32 {
                return false;
            }
        }
        true
    }

    /// Majority filtering, small-component merging and hole filling in the garments.
    fn clean(&self, seg: &mut Segmentation, parts: &PartMap, fg_count: usize) {
        let (w, h) = (seg.width, seg.height);
        for _ in 0..self.smoothing_passes {
            seg.labels = majority_filter(&seg.labels, w, h);
        }
        let min_size = ((self.min_component * fg_count as f32) as usize).max(8);
        remove_small(&mut seg.labels, w, h, min_size);
        let max_hole = ((self.max_hole * fg_count as f32) as usize).max(1);
        let keep = |i: usize| matches!(parts.labels[i], BodyPart::Hands | BodyPart::Face);
        for g in [SegLabel::Lower, SegLabel::Upper] {
            fill_holes(&mut seg.labels, w, h, g, max_hole, keep);
        }
    }
}

/// Below this median skin chroma (sqrt(a*^2 + b*^2) over the face and hand seeds) a photo is
/// taken for greyscale: chroma says nothing about skin.
pub const ACHROMATIC_CHROMA: f32 = 2.0;

/// Skin in a normally saturated photo has at least this median chroma; a washed-out photo's
/// chroma is stretched until its skin reaches it (at most [`MAX_CHROMA_GAIN`] times), so the
/// skin tests see the contrasts they were built on. Measured on the skin itself, not the whole
/// person, so an outfit of black and grey is not mistaken for a washed-out photo.
pub const REFERENCE_SKIN_CHROMA: f32 = 12.0;

/// See [`REFERENCE_SKIN_CHROMA`].
pub const MAX_CHROMA_GAIN: f32 = 4.0;

/// Stretches the chroma (a*, b*) of a washed-out photo in place, judged on the skin seeds
/// `skin` ([`REFERENCE_SKIN_CHROMA`]); returns whether the photo is greyscale
/// ([`ACHROMATIC_CHROMA`]), left as it is. Without skin seeds nothing changes.
fn normalise_chroma(lab: &mut [[f32; 3]], skin: &[usize]) -> bool {
    let mut c: Vec<f32> = skin
        .iter()
        .map(|&i| (lab[i][1] * lab[i][1] + lab[i][2] * lab[i][2]).sqrt())
        .collect();
    if c.len() < 20 {
        return false;
    }
    let k = c.len() / 2;
    let median = *c.select_nth_unstable_by(k, f32::total_cmp).1;
    if median < ACHROMATIC_CHROMA {
        return true;
    }
    if median < REFERENCE_SKIN_CHROMA {
        let gain = (REFERENCE_SKIN_CHROMA / median).min(MAX_CHROMA_GAIN);
        for p in lab.iter_mut() {
            p[1] *= gain;
            p[2] *= gain;
        }
    }
    false
}

/// Per-pixel MAP class (index into [`CLASSES`]); 255 outside the person.
fn map_labels(
    lab: &[[f32; 3]],
    fg: &[bool],
    log_priors: &[[f32; 5]],
    models: &[Option<Gmm>],
) -> Vec<u8> {
    (0..lab.len())
        .into_par_iter()
        .map(|i| {
            if !fg[i] {
                return u8::MAX;
            }
            let mut best = (0u8, f32::NEG_INFINITY);
            for (c, m) in models.iter().enumerate() {
                let Some(m) = m else { continue };
                let s = log_priors[i][c] + m.log_density(lab[i]);
                if s > best.1 {
                    best = (c as u8, s);
                }
            }
            best.0
        })
        .collect()
}

/// Seed pixels of each class (indices into the image), from the part map: face and hands give
/// skin, head top/back hair, torso upper garment, thighs lower garment, feet other. Only
/// pixels inside the person and at least `inset` pixels inside their part are used (half
/// that for hands and feet, which are small).
fn seed_classes(parts: &PartMap, fg: &[bool], w: usize, h: usize, inset: f32) -> [Vec<usize>; 5] {
    let raw: Vec<u8> = parts.labels.iter().map(|&p| p as u8).collect();
    let dist = distance_to_change(&raw, w, h);
    let thigh: Vec<u8> = ["pelvis", "left_hip", "right_hip"]
        .iter()
        .filter_map(|n| body::joints::joint_index(n).map(|j| j as u8))
        .collect();
    // Lower-garment seeds stay near the crotch, which even short shorts cover.
    let upper_thigh = parts.crotch_y + 0.15 * (parts.knee_y - parts.crotch_y).max(0.0);
    let mut seeds: [Vec<usize>; 5] = Default::default();
    for i in 0..w * h {
        if !fg[i] {
            continue;
        }
        let part = parts.labels[i];
        let need = match part {
            BodyPart::Hands | BodyPart::Feet => inset * 0.5,
            _ => inset,
        };
        if (dist[i] as f32) < need {
            continue;
        }
        let c = match part {
            BodyPart::Face | BodyPart::Hands => SKIN,
            BodyPart::HeadBack => HAIR,
            BodyPart::Torso => UPPER,
            BodyPart::Legs if thigh.contains(&parts.joint[i]) && (i / w) as f32 <= upper_thigh => {
                LOWER
            }
            BodyPart::Feet => OTHER,
            _ => continue,
        };
        seeds[c].push(i);
    }
    seeds
}

/// Skin seeds are taken only where the colour can be skin at all (hue angle of (a*, b*) between
/// [`SKIN_HUE_DEG`], chroma at least [`SKIN_MIN_CHROMA`], lightness at least
/// [`SKIN_MIN_LIGHTNESS`]): a face mask, sunglasses, a beard, hair over the face or gloves
/// would otherwise give the skin mixture a component of cloth (black trousers read as skin).
/// In an `achromatic` photo only the lightness counts. Keeps every seed when fewer than
/// [`SKIN_LOCUS_MIN_SHARE`] of them pass (a greyscale photo not taken for one, or a strongly
/// tinted one, where the locus says nothing).
fn skin_locus_seeds(lab: &[[f32; 3]], skin: Vec<usize>, achromatic: bool) -> Vec<usize> {
    let kept: Vec<usize> = skin
        .iter()
        .copied()
        .filter(|&i| {
            let [l, a, b] = lab[i];
            let hue = b.atan2(a).to_degrees();
            l >= SKIN_MIN_LIGHTNESS
                && (achromatic
                    || (a.hypot(b) >= SKIN_MIN_CHROMA
                        && (SKIN_HUE_DEG[0]..=SKIN_HUE_DEG[1]).contains(&hue)))
        })
        .collect();
    if kept.len() >= 20 && kept.len() as f32 >= SKIN_LOCUS_MIN_SHARE * skin.len() as f32 {
        kept
    } else {
        skin
    }
}

/// Hue angles (degrees, CIE Lab) skin spans under daylight and tungsten light, with margin.
pub const SKIN_HUE_DEG: [f32; 2] = [5.0, 100.0];
/// Below this chroma a pixel's hue is noise: too grey to be told for skin.
pub const SKIN_MIN_CHROMA: f32 = 4.0;
/// Skin in shadow is rarely darker than this lightness (black cloth and hair often are).
pub const SKIN_MIN_LIGHTNESS: f32 = 15.0;
/// Skin seeds are filtered by the skin locus only when at least this share of them (and 20)
/// pass it.
pub const SKIN_LOCUS_MIN_SHARE: f32 = 0.2;

/// Lab samples at `idx`, evenly strided down to at most `max` samples.
fn strided(lab: &[[f32; 3]], idx: &[usize], max: usize) -> Vec<[f32; 3]> {
    let step = idx.len().div_ceil(max.max(1)).max(1);
    idx.iter().step_by(step).map(|&i| lab[i]).collect()
}

/// The `q` quantile of `v` (0 for an empty list).
fn percentile(mut v: Vec<f32>, q: f32) -> f32 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f32::total_cmp);
    v[((v.len() - 1) as f32 * q) as usize]
}

/// Number of image rows that contain the person.
fn person_rows(fg: &[bool], w: usize) -> usize {
    fg.chunks_exact(w).filter(|r| r.iter().any(|&f| f)).count()
}

/// A single Gaussian over chroma (a*, b*), fitted robustly (trimmed) to skin seeds.
#[derive(Clone, Debug)]
struct ChromaModel {
    mean: [f32; 2],
    inv_cov: [[f32; 2]; 2],
    /// Darkest lightness that can still be this skin (chroma of very dark pixels is near zero
    /// whatever their colour, so black cloth must not pass as skin on chroma alone).
    l_min: f32,
}

impl ChromaModel {
    fn fit(lab: &[[f32; 3]], idx: &[usize]) -> Option<ChromaModel> {
        if idx.len() < 20 {
            return None;
        }
        let mut pts: Vec<[f32; 2]> = idx.iter().map(|&i| [lab[i][1], lab[i][2]]).collect();
        let mut ls: Vec<f32> = idx.iter().map(|&i| lab[i][0]).collect();
        ls.sort_by(f32::total_cmp);
        // 10th percentile of the skin seeds' lightness, less a margin for shadow.
        let l_min = (ls[ls.len() / 10] - 15.0).max(12.0);
        let mut m = ChromaModel::from_points(&pts, l_min)?;
        for _ in 0..2 {
            let mut d: Vec<(f32, [f32; 2])> = pts.iter().map(|&p| (m.d2p(p), p)).collect();
            d.sort_by(|a, b| a.0.total_cmp(&b.0));
            let keep = (d.len() * 9 / 10).max(10);
            pts = d[..keep].iter().map(|x| x.1).collect();
            m = ChromaModel::from_points(&pts, l_min)?;
        }
        Some(m)
    }

    fn from_points(pts: &[[f32; 2]], l_min: f32) -> Option<ChromaModel> {
        let n = pts.len() as f32;
        if n < 2.0 {
            return None;
        }
        let mean = pts
            .iter()
            .fold([0.0f32; 2], |a, p| [a[0] + p[0], a[1] + p[1]]);
        let mean = [mean[0] / n, mean[1] / n];
        let mut c = [0.0f32; 3];
        for p in pts {
            let (x, y) = (p[0] - mean[0], p[1] - mean[1]);
            c[0] += x * x;
            c[1] += x * y;
            c[2] += y * y;
        }
        let floor = 1.0;
        let (sxx, sxy, syy) = (c[0] / n + floor, c[1] / n, c[2] / n + floor);
        let det = sxx * syy - sxy * sxy;
        if det <= 0.0 {
            return None;
        }
        Some(ChromaModel {
            mean,
            inv_cov: [[syy / det, -sxy / det], [-sxy / det, sxx / det]],
            l_min,
        })
    }

    fn d2p(&self, p: [f32; 2]) -> f32 {
        let (x, y) = (p[0] - self.mean[0], p[1] - self.mean[1]);
        let m = &self.inv_cov;
        x * (m[0][0] * x + m[0][1] * y) + y * (m[1][0] * x + m[1][1] * y)
    }

    /// Whether a pixel looks like this skin: skin chroma and not darker than skin can be.
    fn skin_like(&self, lab: [f32; 3]) -> bool {
        lab[0] >= self.l_min && self.d2p([lab[1], lab[2]]) < SKIN_CHROMA_D2
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use common::colour::rgb8_to_lab;

    #[test]
    fn skin_seeds_leave_out_a_black_face_mask_and_keep_every_skin_tone() {
        // Face seeds: light, medium and dark skin, then as many of a black mask, black hair
        // and a grey visor.
        let skin = [
            [236, 200, 180],
            [198, 134, 100],
            [110, 70, 50],
            [70, 45, 35],
        ];
        let cloth = [[12, 12, 14], [30, 28, 30], [128, 128, 130]];
        let mut lab: Vec<[f32; 3]> = Vec::new();
        for c in skin.iter().cycle().take(40) {
            lab.push(rgb8_to_lab(*c));
        }
        for c in cloth.iter().cycle().take(40) {
            lab.push(rgb8_to_lab(*c));
        }
        let kept = skin_locus_seeds(&lab, (0..lab.len()).collect(), false);
        assert_eq!(kept, (0..40).collect::<Vec<_>>());
        // A greyscale photo not taken for one: nothing passes the locus, so every seed stays.
        let grey: Vec<[f32; 3]> = (0..50).map(|i| [i as f32, 0.0, 0.0]).collect();
        assert_eq!(skin_locus_seeds(&grey, (0..50).collect(), false).len(), 50);
        // Taken for one, only the lightness counts: the black seeds go.
        let kept = skin_locus_seeds(&grey, (0..50).collect(), true);
        assert_eq!(kept, (15..50).collect::<Vec<_>>());
    }
}
