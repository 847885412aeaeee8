//! The two-pass parse of one photo.

use super::checks::{missing_parts, second_person};
use super::image_io::{check_size, load_rgb};
use super::model::{infer, RawOutput};
use super::names::{AUX_CENTRE, AUX_SIZE, NUM_LANDMARKS};
use super::roi::{Roi, CROP};
use super::sample::{box_downscale, crop_input, warp_to_image};
use super::{sigmoid, Landmark, PersonParse};
use crate::error::VisionError;
use image::RgbImage;
use std::path::Path;

/// Knobs of [`parse_person`].
#[derive(Debug, Clone, Copy)]
pub struct ParseOptions {
    /// Pose presence below which the photo counts as having no person.
    pub min_presence: f32,
    /// ROI scale around the auxiliary landmarks (MediaPipe: 1.25).
    pub roi_scale: f32,
    /// Refuse photos that seem to hold more than one person (else warn).
    pub refuse_multiple: bool,
}

impl Default for ParseOptions {
    fn default() -> Self {
        ParseOptions {
            min_presence: 0.5,
            roi_scale: 1.25,
            refuse_multiple: true,
        }
    }
}

/// Runs the network on the crop `roi` of `img`; the crop is sampled from a
/// box-downscaled copy when the ROI is much larger than the crop (no aliasing).
fn run_pass(img: &RgbImage, roi: &Roi) -> Result<RawOutput, VisionError> {
    let k = ((roi.size / CROP as f32).floor() as u32).clamp(1, 16);
    let input = if k > 1 {
        let small = box_downscale(img, k);
        crop_input(&small, &roi.scaled(1.0 / k as f32))
    } else {
        crop_input(img, roi)
    };
    infer(&input)
}

fn to_photo(raw: &[f32; 5], roi: &Roi) -> Landmark {
    let p = roi.crop_to_image(raw[0], raw[1]);
    Landmark {
        x: p[0],
        y: p[1],
        z: raw[2] * roi.scale(),
        visibility: sigmoid(raw[3]),
        presence: sigmoid(raw[4]),
    }
}

/// Parses the photo at `path` (see [`parse_person`]); errors name the file.
pub fn parse_file(
    path: &Path,
    opts: &ParseOptions,
) -> Result<(RgbImage, PersonParse), VisionError> {
    let img = load_rgb(path)?;
    let parse = parse_person(&img, opts).map_err(|e| match e {
        VisionError::NoPerson(m) => VisionError::NoPerson(format!("{}: {m}", path.display())),
        VisionError::MultiplePeople(m) => {
            VisionError::MultiplePeople(format!("{}: {m}", path.display()))
        }
        other => other,
    })?;
    Ok((img, parse))
}

/// Finds the person in `img`: pass 1 on the letterboxed whole photo, pass 2
/// on the tracking ROI pass 1's auxiliary landmarks give; landmarks and mask
/// are mapped back to the photo. Errors when no person (or, with
/// `refuse_multiple`, more than one) is found; partial bodies give warnings.
pub fn parse_person(img: &RgbImage, opts: &ParseOptions) -> Result<PersonParse, VisionError> {
    let (w, h) = (img.width(), img.height());
    check_size(w, h)?;
    let first_roi = Roi::letterbox(w, h);
    let first = run_pass(img, &first_roi)?;
    let c = to_photo(&first.landmarks[AUX_CENTRE], &first_roi);
    let s = to_photo(&first.landmarks[AUX_SIZE], &first_roi);
    let roi = Roi::from_aux([c.x, c.y], [s.x, s.y], opts.roi_scale);
    if !(roi.size > 8.0 && roi.size.is_finite()) {
        return Err(VisionError::NoPerson(format!(
            "the first pass found no body region (presence {:.2})",
            first.presence
        )));
    }
    let mut second = run_pass(img, &roi)?;
    let mut roi = roi;
    let mut warnings = Vec::new();
    if !(second.presence >= opts.min_presence) && first.presence >= opts.min_presence {
        // Partial bodies can throw the tracking crop off: keep the whole-photo pass.
        warnings.push(format!(
            "the tracking crop lost the person (presence {:.2}); using the whole-photo pass (presence {:.2})",
            second.presence, first.presence
        ));
        second = first.clone();
        roi = first_roi;
    }
    if !(second.presence >= opts.min_presence) {
        return Err(VisionError::NoPerson(format!(
            "pose presence {:.2} is below {:.2} (first pass {:.2})",
            second.presence, opts.min_presence, first.presence
        )));
    }
    let first_mask: Vec<f32> = first.segmentation.iter().map(|&x| sigmoid(x)).collect();
    if let Some(m) = second_person(&first_mask, &first_roi, &roi) {
        if opts.refuse_multiple {
            return Err(VisionError::MultiplePeople(format!(
                "{m}; crop the photo to one person"
            )));
        }
        warnings.push(format!("possibly more than one person: {m}"));
    }
    let landmarks: Vec<Landmark> = second.landmarks[..NUM_LANDMARKS]
        .iter()
        .map(|r| to_photo(r, &roi))
        .collect();
    let aux = [
        to_photo(&second.landmarks[AUX_CENTRE], &roi),
        to_photo(&second.landmarks[AUX_SIZE], &roi),
    ];
    let world = second.world[..NUM_LANDMARKS]
        .iter()
        .map(|p| {
            let xy = roi.rotate_to_image([p[0], p[1]]);
            [xy[0], xy[1], p[2]]
        })
        .collect();
    let mask = warp_to_image(&second.segmentation, &roi, w, h, 0.0, sigmoid);
    let missing = missing_parts(&landmarks, w, h);
    if !missing.is_empty() {
        warnings.push(format!(
            "partial body: {} not visible (hidden or outside the photo)",
            missing.join(", ")
        ));
    }
    Ok(PersonParse {
        width: w,
        height: h,
        landmarks,
        aux,
        world,
        mask,
        presence: second.presence,
        first_roi,
        roi,
        warnings,
    })
}
