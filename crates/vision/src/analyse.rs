//! The photo front end in one call: person parsing (MediaPipe), body fit, body-part map,
//! garment segmentation and garment description, with the warnings and timings of each stage.
//! `forwardrobe parse` and `forwardrobe reconstruct` both run exactly this.

use crate::describe::heuristic::describe_upper;
use crate::describe::{GarmentDescriber, GarmentDescription};
use crate::fit::{fit_body, BodyFit, FitObservations, FitOptions, Priors};
use crate::landmarks::{parse_file, parse_person, ParseOptions, PersonParse};
use crate::parts::PartMap;
use crate::segment::monochrome::is_monochrome;
use crate::segment::prior::prior_segmentation;
use crate::segment::{ColorModelSegmenter, GarmentSegmenter, Segmentation, WorkingFrame};
use crate::VisionError;
use body::BodyModel;
use image::RgbImage;
use std::path::Path;
use std::time::Instant;

/// What the front end is asked to do.
#[derive(Debug, Clone, PartialEq)]
pub struct AnalyseOptions {
    /// Prior vertical field of view of the photo's camera in degrees.
    pub fov_deg: f64,
    /// Which person to parse when the photo holds several, by size: 0 is the largest.
    pub person: usize,
}

/// The field-of-view priors accepted, degrees: telephoto to ultra-wide.
pub const FOV_RANGE_DEG: std::ops::RangeInclusive<f64> = 5.0..=150.0;

impl AnalyseOptions {
    /// Refuses a field of view outside [`FOV_RANGE_DEG`] (or not a number).
    pub fn validate(&self) -> Result<(), VisionError> {
        if !FOV_RANGE_DEG.contains(&self.fov_deg) {
            return Err(VisionError::Invalid(format!(
                "--fov {} degrees: expected a vertical field of view in {}..={}",
                self.fov_deg,
                FOV_RANGE_DEG.start(),
                FOV_RANGE_DEG.end()
            )));
        }
        Ok(())
    }
}

impl Default for AnalyseOptions {
    fn default() -> Self {
        AnalyseOptions {
            fov_deg: Priors::default().fov_deg,
            person: 0,
        }
    }
}

/// Everything the front end found in one photo.
#[derive(Debug, Clone)]
pub struct PhotoAnalysis {
    /// The photo (RGB, full resolution).
    pub photo: RgbImage,
    /// The person parse: landmarks and the soft person mask.
    pub parse: PersonParse,
    /// The fitted body: pose, shape sliders and camera.
    pub fit: BodyFit,
    /// The body-part map at the working resolution of `frame` (full resolution without one).
    pub parts: PartMap,
    /// The reduced working frame around the person segmentation ran in, if any.
    pub frame: Option<WorkingFrame>,
    /// The garment segmentation (full resolution).
    pub segmentation: Segmentation,
    /// The garments found, the main one first (the lower garment or one-piece when there is
    /// one, else the top), then a top worn over a lower garment. Empty when the person wears no
    /// garment the front end can find (a body-only avatar follows, and `warnings` says so).
    pub garments: Vec<GarmentDescription>,
    /// Which segmentation the garment labels come from ([`segment_garments`]).
    pub labels_from: GarmentLabels,
    /// Warnings of the parse and the fit, in that order.
    pub warnings: Vec<String>,
    /// Seconds per stage, in order.
    pub timings: Vec<(String, f64)>,
}

impl PhotoAnalysis {
    /// The garment mask (1 on garment pixels, 0 elsewhere), full resolution, row-major.
    /// All zero when no garment was found.
    pub fn garment_mask(&self) -> Vec<f32> {
        let any = !self.garments.is_empty();
        self.segmentation
            .labels
            .iter()
            .map(|l| (any && l.is_garment()) as u8 as f32)
            .collect()
    }

    /// The main garment (the first of [`PhotoAnalysis::garments`]).
    pub fn main_garment(&self) -> Option<&GarmentDescription> {
        self.garments.first()
    }

    /// The garments found, for a line of output: `skirt (skirt_like true) + top (skirt_like
    /// false)`, or `none (body-only)`.
    pub fn garment_summary(&self) -> String {
        if self.garments.is_empty() {
            return "none (body-only)".into();
        }
        self.garments
            .iter()
            .map(|d| format!("{} (skirt_like {})", d.category, d.skirt_like))
            .collect::<Vec<_>>()
            .join(" + ")
    }

    /// The body-part map at full resolution.
    pub fn full_parts(&self) -> PartMap {
        match &self.frame {
            Some(f) => f.expand_parts(&self.parts),
            None => self.parts.clone(),
        }
    }
}

/// What the front end has made when a stage finishes, shown to an observer (for debug
/// pictures that must exist even when a later stage fails).
pub enum Stage<'a> {
    /// The person parse of the photo.
    Parsed {
        /// The photo.
        photo: &'a RgbImage,
        /// Landmarks and person mask.
        parse: &'a PersonParse,
    },
    /// The body fit.
    Fitted {
        /// The photo.
        photo: &'a RgbImage,
        /// The fitted body.
        fit: &'a BodyFit,
    },
    /// The garment segmentation and the body-part map.
    Segmented {
        /// The photo.
        photo: &'a RgbImage,
        /// The body-part map, at the working resolution of `frame` when there is one.
        parts: &'a PartMap,
        /// The reduced working frame, if any.
        frame: Option<&'a WorkingFrame>,
        /// The segmentation.
        segmentation: &'a Segmentation,
    },
}

/// Reads the photo at `path` and runs [`analyse_image`]; errors name the file.
pub fn analyse_photo(
    model: &BodyModel,
    path: &Path,
    opts: &AnalyseOptions,
    describer: &dyn GarmentDescriber,
    progress: &dyn Fn(&str),
) -> Result<PhotoAnalysis, VisionError> {
    analyse_photo_observed(model, path, opts, describer, progress, &mut |_| {})
}

/// As [`analyse_photo`], showing `observe` each [`Stage`] as it finishes.
pub fn analyse_photo_observed(
    model: &BodyModel,
    path: &Path,
    opts: &AnalyseOptions,
    describer: &dyn GarmentDescriber,
    progress: &dyn Fn(&str),
    observe: &mut dyn FnMut(Stage<'_>),
) -> Result<PhotoAnalysis, VisionError> {
    opts.validate()?;
    let parsed = timed_parse(progress, || parse_file(path, &parse_options(opts)))?;
    analyse_parsed(model, parsed, opts, describer, progress, observe).map_err(|e| e.in_file(path))
}

/// Runs the front end on a photo already in memory.
pub fn analyse_image(
    model: &BodyModel,
    photo: RgbImage,
    opts: &AnalyseOptions,
    describer: &dyn GarmentDescriber,
    progress: &dyn Fn(&str),
) -> Result<PhotoAnalysis, VisionError> {
    opts.validate()?;
    let parsed = timed_parse(progress, || {
        let parse = parse_person(&photo, &parse_options(opts))?;
        Ok((photo, parse))
    })?;
    analyse_parsed(model, parsed, opts, describer, progress, &mut |_| {})
}

/// A parsed photo and the seconds the parse took.
type Parsed = (RgbImage, PersonParse, f64);

/// Runs the person parse `parse`, telling `progress`; returns its result and its seconds.
fn timed_parse(
    progress: &dyn Fn(&str),
    parse: impl FnOnce() -> Result<(RgbImage, PersonParse), VisionError>,
) -> Result<Parsed, VisionError> {
    let t = Instant::now();
    progress("person parsing");
    let (photo, p) = parse()?;
    Ok((photo, p, t.elapsed().as_secs_f64()))
}

fn parse_options(opts: &AnalyseOptions) -> ParseOptions {
    ParseOptions {
        person: opts.person,
        ..Default::default()
    }
}

/// Below this share of the person's pixels labelled garment, the colour segmentation is taken
/// to have found nothing and the body-part prior labels the garments instead.
pub const MIN_GARMENT_SHARE: f32 = 0.02;

/// The share of the person's pixels (`person_mask >= 0.5`) that `seg` labels upper or lower
/// garment.
pub fn garment_share(seg: &Segmentation, person_mask: &[f32]) -> f32 {
    let person = person_mask.iter().filter(|&&m| m >= 0.5).count();
    let garment = seg
        .labels
        .iter()
        .zip(person_mask)
        .filter(|(l, &m)| m >= 0.5 && l.is_garment())
        .count();
    garment as f32 / person.max(1) as f32
}

/// Which segmentation the garment labels come from ([`segment_garments`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GarmentLabels {
    /// The colour segmentation as it is.
    Colour,
    /// The colour segmentation with its chroma judged against the photo's own skin
    /// ([`ColorModelSegmenter::normalise_chroma`]): the plain one found no garment (a
    /// greyscale or washed-out photo).
    ChromaNormalised,
    /// The body-part prior inside the person mask: neither colour segmentation found a garment.
    Prior,
}

/// The garment segmentation of `photo`, falling back in turn: `segmenter` as it is, the same
/// with its chroma normalised, then the body-part prior, each taken when the one before labels
/// under [`MIN_GARMENT_SHARE`] of the person as garment. `parts` is at the resolution of
/// `frame` when there is one; the labels are at the photo's. Returns the labels, which
/// segmentation gave them and a warning for each fallback taken.
pub fn segment_garments(
    segmenter: &ColorModelSegmenter,
    photo: &RgbImage,
    person_mask: &[f32],
    parts: &PartMap,
    frame: Option<&WorkingFrame>,
) -> Result<(Segmentation, GarmentLabels, Vec<String>), VisionError> {
    let run = |s: &ColorModelSegmenter| match frame {
        Some(f) => s.segment_in_frame(photo, person_mask, parts, f),
        None => s.segment(photo, person_mask, parts),
    };
    let plain = run(segmenter)?;
    let share = garment_share(&plain, person_mask);
    if share >= MIN_GARMENT_SHARE {
        let mut warnings = Vec::new();
        if photo_is_monochrome(photo, person_mask) {
            warnings.push(
                "the photo is monochrome (greyscale or one tint, as sepia): garments and skin \
                 are told apart by lightness alone, and the garment colours are the tint's"
                    .to_string(),
            );
        }
        return Ok((plain, GarmentLabels::Colour, warnings));
    }
    let normalised = run(&ColorModelSegmenter {
        normalise_chroma: true,
        ..segmenter.clone()
    })?;
    let retry_share = garment_share(&normalised, person_mask);
    if retry_share >= MIN_GARMENT_SHARE {
        let why = format!(
            "the colour segmentation found almost no garment ({:.1} % of the person); with the \
             chroma judged against the photo's own skin (a greyscale or washed-out photo) it \
             finds {:.1} %",
            100.0 * share,
            100.0 * retry_share
        );
        return Ok((normalised, GarmentLabels::ChromaNormalised, vec![why]));
    }
    let why = format!(
        "the colour segmentation found almost no garment ({:.1} % of the person; a greyscale or \
         low-contrast photo, or clothes close to the background's colour): the garments come \
         from the body-part prior inside the person mask",
        100.0 * share
    );
    let prior = match frame {
        Some(f) => {
            let fg: Vec<bool> = person_mask.iter().map(|&m| m >= 0.5).collect();
            f.expand_labels(&prior_segmentation(&f.shrink_mask(person_mask), parts), &fg)
        }
        None => prior_segmentation(person_mask, parts),
    };
    Ok((prior, GarmentLabels::Prior, vec![why]))
}

/// Whether the person's pixels of `photo` (every third row and column) are monochrome
/// ([`is_monochrome`]).
fn photo_is_monochrome(photo: &RgbImage, person_mask: &[f32]) -> bool {
    let w = photo.width() as usize;
    let (mut lab, mut fg) = (Vec::new(), Vec::new());
    for (i, p) in photo.pixels().enumerate() {
        if (i / w).is_multiple_of(3) && (i % w).is_multiple_of(3) {
            lab.push(common::colour::rgb8_to_lab(p.0));
            fg.push(person_mask.get(i).is_some_and(|&m| m >= 0.5));
        }
    }
    is_monochrome(&lab, &fg)
}

/// A top worn over a lower garment shows as at least this share of the person's pixels
/// labelled upper garment; less is label noise (a belt, a hand, a sliver of shirt).
pub const MIN_TOP_SHARE: f32 = 0.05;

/// The description of the top worn over the main garment when the main garment is a lower one
/// (skirt, trousers, shorts) and the segmentation shows a top.
fn top_over_lower(
    garments: &[GarmentDescription],
    photo: &RgbImage,
    seg: &Segmentation,
    person_mask: &[f32],
    frame: &Option<WorkingFrame>,
) -> Option<GarmentDescription> {
    let main = garments.first()?;
    if !matches!(main.category.as_str(), "skirt" | "trousers" | "shorts") {
        return None;
    }
    let person = person_mask.iter().filter(|&&m| m >= 0.5).count().max(1);
    let upper = seg
        .labels
        .iter()
        .zip(person_mask)
        .filter(|(l, &m)| m >= 0.5 && **l == crate::segment::SegLabel::Upper)
        .count();
    if (upper as f32) < MIN_TOP_SHARE * person as f32 {
        return None;
    }
    upper_in_frame(photo, seg, frame)
}

/// [`describe_upper`] at the working resolution of `frame` when there is one.
fn upper_in_frame(
    photo: &RgbImage,
    seg: &Segmentation,
    frame: &Option<WorkingFrame>,
) -> Option<GarmentDescription> {
    match frame {
        Some(f) => describe_upper(&f.shrink_rgb(photo), &f.shrink_labels(seg)),
        None => describe_upper(photo, seg),
    }
}

/// Fit, part map, segmentation and description of a parsed photo.
fn analyse_parsed(
    model: &BodyModel,
    (photo, parse, parse_s): Parsed,
    opts: &AnalyseOptions,
    describer: &dyn GarmentDescriber,
    progress: &dyn Fn(&str),
    observe: &mut dyn FnMut(Stage<'_>),
) -> Result<PhotoAnalysis, VisionError> {
    observe(Stage::Parsed {
        photo: &photo,
        parse: &parse,
    });
    let mut timings = vec![("person parsing".to_string(), parse_s)];
    let mut lap = Instant::now();
    let mut mark = |name: &str, timings: &mut Vec<(String, f64)>| {
        timings.push((name.to_string(), lap.elapsed().as_secs_f64()));
        lap = Instant::now();
    };
    progress("body fit");
    let obs = FitObservations::from_parse(&parse);
    let fit_opts = FitOptions {
        priors: Priors {
            fov_deg: opts.fov_deg,
            ..Default::default()
        },
        ..Default::default()
    };
    let fit = fit_body(model, &obs, Some(&parse.mask), &fit_opts)?;
    observe(Stage::Fitted {
        photo: &photo,
        fit: &fit,
    });
    mark("body fit", &mut timings);

    progress("garment segmentation and description");
    let posed = fit.posed_vertices(model)?;
    let segmenter = ColorModelSegmenter::default();
    // Segmentation and description run on the person's box at a reduced working resolution;
    // the part map is rendered straight at that resolution with a scaled camera.
    let frame = WorkingFrame::from_soft_mask(
        &parse.mask,
        photo.width() as usize,
        photo.height() as usize,
        segmenter.working_long_side,
    );
    let parts = match &frame {
        Some(f) => crate::parts::part_map(model, &posed, &f.camera(&fit.camera))?,
        None => crate::parts::part_map(model, &posed, &fit.camera)?,
    };
    mark("part map", &mut timings);
    let mut warnings: Vec<String> = parse
        .warnings
        .iter()
        .chain(&fit.warnings)
        .cloned()
        .collect();
    let (mut segmentation, labels_from, seg_warnings) =
        segment_garments(&segmenter, &photo, &parse.mask, &parts, frame.as_ref())?;
    warnings.extend(seg_warnings);
    mark("segmentation", &mut timings);
    observe(Stage::Segmented {
        photo: &photo,
        parts: &parts,
        frame: frame.as_ref(),
        segmentation: &segmentation,
    });
    let described = match &frame {
        Some(f) => describer.describe_in_frame(&photo, &segmentation, &parts, f),
        None => describer.describe(&photo, &segmentation, &parts),
    };
    warnings.extend(describer.take_warnings());
    let main = match described {
        Ok(d) => Some(d),
        Err(VisionError::NoGarment(why)) => {
            warnings.push(format!(
                "no garment found ({why}): the avatar is body-only; `tryon` can dress it"
            ));
            None
        }
        Err(e) => return Err(e),
    };
    let mut garments: Vec<GarmentDescription> = main.into_iter().collect();
    let outside = crate::frame_cut::parts_outside(
        &parts,
        frame.as_ref(),
        photo.width() as usize,
        photo.height() as usize,
    );
    if !outside.is_empty() {
        warnings.push(format!(
            "outside the photo: {}; the avatar's parts there follow the fitted body model, \
             continuing the colour of the part the photo shows for a few centimetres and a \
             neutral grey fill beyond",
            outside.join(", ")
        ));
    }
    let lower_slot = |d: &GarmentDescription| {
        matches!(
            d.category.as_str(),
            "skirt" | "trousers" | "shorts" | "dress" | "jumpsuit"
        )
    };
    let reach = crate::frame_cut::leg_reach(&parts, frame.as_ref(), photo.height() as usize);
    let below_frame =
        outside.contains(&"hips") || reach.is_some_and(|r| r < crate::frame_cut::MIN_LEG_REACH);
    if below_frame && garments.first().is_some_and(lower_slot) {
        // The lower garment is below the frame: not visible, no category guessed. What the
        // segmentation took for it at the photo's edge (a waistband, or the top's own hem)
        // goes with the top, the one garment the photo shows.
        warnings.push(format!(
            "the lower garment is below the frame (the photo reaches {:.0} % of the way from \
             the hips to the knees): not visible, no category guessed (the rules saw a {})",
            100.0 * reach.unwrap_or(0.0).max(0.0),
            garments[0].category
        ));
        for l in &mut segmentation.labels {
            if *l == crate::segment::SegLabel::Lower {
                *l = crate::segment::SegLabel::Upper;
            }
        }
        garments = upper_in_frame(&photo, &segmentation, &frame)
            .into_iter()
            .collect();
    } else if crate::frame_cut::hem_cut_by_frame(&segmentation) {
        if let Some(main) = garments.first_mut().filter(|d| lower_slot(d)) {
            // Its hem lies below the photo: the length cannot be seen, and so neither can a
            // hem above the knee (what makes shorts).
            main.length = Some("unknown".into());
            if main.category == "shorts" {
                main.category = "trousers".into();
            }
            warnings.push(format!(
                "the {}'s hem is outside the photo: length unknown",
                main.category
            ));
        }
    }
    if let Some(top) = top_over_lower(&garments, &photo, &segmentation, &parse.mask, &frame) {
        garments.push(top);
    }
    mark("description", &mut timings);
    Ok(PhotoAnalysis {
        photo,
        parse,
        fit,
        parts,
        frame,
        segmentation,
        garments,
        labels_from,
        warnings,
        timings,
    })
}
