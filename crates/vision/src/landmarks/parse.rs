//! The two-pass parse of one photo.

use super::checks::missing_parts;
use super::image_io::{check_size, load_rgb};
use super::model::{infer, RawOutput};
use super::names::{AUX_CENTRE, AUX_SIZE, NUM_LANDMARKS};
use super::roi::{Roi, CROP};
use super::sample::{box_downscale, crop_input, warp_to_image};
use super::{sigmoid, Landmark, PersonParse};
use crate::error::VisionError;
use image::RgbImage;
use rayon::prelude::*;
use std::path::Path;

/// Knobs of [`parse_person`].
#[derive(Debug, Clone, Copy)]
pub struct ParseOptions {
    /// Pose presence below which the photo counts as having no person.
    pub min_presence: f32,
    /// ROI scale around the auxiliary landmarks (MediaPipe: 1.25).
    pub roi_scale: f32,
    /// Which person to parse when the photo holds several, by size: 0 is the largest.
    pub person: usize,
}

impl Default for ParseOptions {
    fn default() -> Self {
        ParseOptions {
            min_presence: 0.5,
            roi_scale: 1.25,
            person: 0,
        }
    }
}

/// The shortest person (mask height in pixels) an avatar is made of: below it the face, hands
/// and garment edges are a few pixels wide and the body fit has too little to go on.
pub const MIN_PERSON_HEIGHT_PX: u32 = 200;

/// The most people looked for in one photo.
pub const MAX_PEOPLE: usize = 4;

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
        VisionError::Invalid(m) => VisionError::Invalid(format!("{}: {m}", path.display())),
        other => other,
    })?;
    Ok((img, parse))
}

/// One person found by the two passes: the ROI the results come from and the network's output
/// there, the whole-photo pass's ROI, and warnings about the passes.
struct Detection {
    first_roi: Roi,
    roi: Roi,
    output: RawOutput,
    warnings: Vec<String>,
}

/// When searching for more people, a first pass under this presence ends the search of its
/// crop without the second pass: nothing there (empty crops measure 1e-7 to 1e-4, a person
/// 0.9 and up).
pub const NO_PERSON_PRESENCE: f32 = 0.01;

/// Pass 1 on `first_roi` (the letterboxed whole photo, or a window of it), pass 2 on the
/// tracking ROI pass 1's auxiliary landmarks give; `Err` says why no person was found.
/// With `more`, the search is for people besides one already found ([`NO_PERSON_PRESENCE`]).
fn detect(
    img: &RgbImage,
    first_roi: Roi,
    opts: &ParseOptions,
    more: bool,
) -> Result<Result<Detection, String>, VisionError> {
    let first = run_pass(img, &first_roi)?;
    if more && !(first.presence >= NO_PERSON_PRESENCE) {
        return Ok(Err(format!(
            "the first pass found nobody (presence {:.2})",
            first.presence
        )));
    }
    let c = to_photo(&first.landmarks[AUX_CENTRE], &first_roi);
    let s = to_photo(&first.landmarks[AUX_SIZE], &first_roi);
    let roi = Roi::from_aux([c.x, c.y], [s.x, s.y], opts.roi_scale);
    if !(roi.size > 8.0 && roi.size.is_finite()) {
        return Ok(Err(format!(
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
        return Ok(Err(format!(
            "pose presence {:.2} is below {:.2} (first pass {:.2})",
            second.presence, opts.min_presence, first.presence
        )));
    }
    Ok(Ok(Detection {
        first_roi,
        roi,
        output: second,
        warnings,
    }))
}

/// A found person's mask in the photo, its bounding box `[x0, y0, x1, y1)` and pixel count.
struct Found {
    detection: Detection,
    mask: Vec<f32>,
    bbox: [u32; 4],
    area: usize,
}

/// The bounding box and pixel count of `mask >= 0.5` (`None` when empty).
fn mask_box(mask: &[f32], w: u32) -> Option<([u32; 4], usize)> {
    let mut b = [u32::MAX, u32::MAX, 0, 0];
    let mut area = 0;
    for (i, _) in mask.iter().enumerate().filter(|(_, &m)| m >= 0.5) {
        let (x, y) = ((i as u32) % w, (i as u32) / w);
        b = [b[0].min(x), b[1].min(y), b[2].max(x + 1), b[3].max(y + 1)];
        area += 1;
    }
    (area > 0).then_some((b, area))
}

/// Area of the intersection of two boxes over the smaller box's area.
fn overlap(a: &[u32; 4], b: &[u32; 4]) -> f32 {
    let iw = a[2].min(b[2]).saturating_sub(a[0].max(b[0])) as f32;
    let ih = a[3].min(b[3]).saturating_sub(a[1].max(b[1])) as f32;
    let size = |r: &[u32; 4]| ((r[2] - r[0]) * (r[3] - r[1])).max(1) as f32;
    iw * ih / size(a).min(size(b))
}

/// Mean colour of the photo's outer ring (2 % of each side): the fill that hides a person.
fn border_colour(img: &RgbImage) -> image::Rgb<u8> {
    let (w, h) = (img.width(), img.height());
    let (mx, my) = ((w / 50).max(1), (h / 50).max(1));
    let mut sum = [0u64; 3];
    let mut n = 0u64;
    for (x, y, p) in img.enumerate_pixels() {
        if x < mx || y < my || x >= w - mx || y >= h - my {
            for c in 0..3 {
                sum[c] += p[c] as u64;
            }
            n += 1;
        }
    }
    image::Rgb(sum.map(|s| (s / n.max(1)) as u8))
}

/// Paints `bbox`, grown by a tenth of its height on every side, with `fill`, and marks it in
/// `erased` (row-major, one flag per pixel).
fn erase(img: &mut RgbImage, erased: &mut [bool], bbox: &[u32; 4], fill: image::Rgb<u8>) {
    let w = img.width();
    let grow = (bbox[3] - bbox[1]) / 10;
    let x1 = (bbox[2] + grow).min(w);
    let y1 = (bbox[3] + grow).min(img.height());
    for y in bbox[1].saturating_sub(grow)..y1 {
        for x in bbox[0].saturating_sub(grow)..x1 {
            img.put_pixel(x, y, fill);
            erased[(y * w + x) as usize] = true;
        }
    }
}

/// Square windows of half the photo's longer side covering the photo (2 x 2 at most; windows
/// whose centres fall within a quarter side of each other merge).
fn windows(w: u32, h: u32) -> Vec<Roi> {
    let side = w.max(h) as f32 / 2.0;
    let centres = |len: u32| -> Vec<f32> {
        let (a, b) = (side / 2.0, len as f32 - side / 2.0);
        if b - a < side / 4.0 {
            vec![len as f32 / 2.0]
        } else {
            vec![a, b]
        }
    };
    let mut out = Vec::new();
    for &cy in &centres(h) {
        for &cx in &centres(w) {
            out.push(Roi {
                centre: [cx, cy],
                size: side,
                rotation: 0.0,
            });
        }
    }
    out
}

/// A window is searched when at least this share of its pixels in the photo is not painted over.
const MIN_UNERASED_WINDOW: f32 = 0.3;

/// The first person found in a window of the photo ([`windows`]) that is mostly not painted.
fn detect_in_windows(
    img: &RgbImage,
    erased: &[bool],
    opts: &ParseOptions,
) -> Result<Option<Detection>, VisionError> {
    let (w, h) = (img.width(), img.height());
    let open_enough = |roi: &Roi| {
        let half = roi.size / 2.0;
        let x0 = (roi.centre[0] - half).max(0.0) as u32;
        let x1 = ((roi.centre[0] + half) as u32).min(w);
        let y0 = (roi.centre[1] - half).max(0.0) as u32;
        let y1 = ((roi.centre[1] + half) as u32).min(h);
        let (mut inside, mut open) = (0usize, 0usize);
        for y in (y0..y1).step_by(4) {
            for x in (x0..x1).step_by(4) {
                inside += 1;
                open += usize::from(!erased[(y * w + x) as usize]);
            }
        }
        open as f32 >= MIN_UNERASED_WINDOW * inside.max(1) as f32
    };
    // The windows in parallel; the first in order that finds someone or fails decides, so the
    // answer (and any error) is the same at every thread count.
    let results: Vec<Result<Result<Detection, String>, VisionError>> = windows(w, h)
        .into_par_iter()
        .filter(open_enough)
        .map(|roi| detect(img, roi, opts, true))
        .collect();
    for r in results {
        match r {
            Ok(Ok(d)) => return Ok(Some(d)),
            Ok(Err(_)) => continue,
            Err(e) => return Err(e),
        }
    }
    Ok(None)
}

/// A person whose mask crosses the photo's bottom row over at least this share of the mask's
/// width is cut by the frame (a half-body photo): both legs or the hips, not a foot or a hem.
pub const CUT_WIDTH_SHARE: f32 = 0.2;

/// Whether `mask` (row-major, `w` wide) crosses one of the photo's bottom rows (the last 2 %,
/// at least two: a soft mask fades at the very edge) over [`CUT_WIDTH_SHARE`] of its own width.
fn cut_by_bottom(mask: &[f32], w: u32) -> bool {
    let w = w as usize;
    let Some((bbox, _)) = mask_box(mask, w as u32) else {
        return false;
    };
    let width = (bbox[2] - bbox[0]).max(1) as f32;
    let h = mask.len() / w.max(1);
    let rows = (h / 50).max(2).min(h);
    mask[(h - rows) * w..]
        .chunks_exact(w)
        .any(|row| row.iter().filter(|&&m| m >= 0.5).count() as f32 >= CUT_WIDTH_SHARE * width)
}

/// A found person smaller than this share of the largest is taken for a false find (a poster,
/// a shadow, a reflection) and not counted.
const MIN_PERSON_SHARE: f32 = 0.05;

/// Every person in `img` (at most [`MAX_PEOPLE`]), largest first: the two passes find one, its
/// box is painted over with `fill`, and the search goes on until no person is left. `Err`
/// holds why the very first search found nobody.
fn find_people(
    img: &RgbImage,
    fill: image::Rgb<u8>,
    opts: &ParseOptions,
) -> Result<Result<Vec<Found>, String>, VisionError> {
    let (w, h) = (img.width(), img.height());
    let mut work = img.clone();
    let mut erased = vec![false; (w * h) as usize];
    let mut found: Vec<Found> = Vec::new();
    while found.len() < MAX_PEOPLE {
        let more = !found.is_empty();
        let d = match detect(&work, Roi::letterbox(w, h), opts, more)? {
            Ok(d) => d,
            // A half-body photo (the legs below the frame) shows the network too little of a
            // body in the letterboxed whole photo: the same photo as the top of a square twice
            // its height looks like the full-body crops it knows.
            Err(why) if !more => match detect(&work, Roi::half_body(w, h), opts, false)? {
                Ok(d) => d,
                Err(_) => return Ok(Err(why)),
            },
            // A smaller person the whole-photo pass misses shows in a window of half the size.
            Err(_) => match detect_in_windows(&work, &erased, opts)? {
                Some(d) => d,
                None => break,
            },
        };
        let mut d = d;
        let mut mask = warp_to_image(&d.output.segmentation, &d.roi, w, h, 0.0, sigmoid);
        if found.is_empty() && d.first_roi == Roi::letterbox(w, h) && cut_by_bottom(&mask, w) {
            // The photo's bottom edge cuts the body: in the letterboxed photo the network
            // squeezes the whole body into the frame (hips and knees placed far too high).
            // Read as the top of a taller square it places the parts below the frame.
            if let Ok(half) = detect(&work, Roi::half_body(w, h), opts, false)? {
                mask = warp_to_image(&half.output.segmentation, &half.roi, w, h, 0.0, sigmoid);
                d = half;
            }
        }
        let Some((bbox, area)) = mask_box(&mask, w) else {
            if found.is_empty() {
                return Ok(Err("the person found has an empty mask".into()));
            }
            break;
        };
        if found.iter().any(|f| overlap(&f.bbox, &bbox) > 0.5) {
            break;
        }
        erase(&mut work, &mut erased, &bbox, fill);
        found.push(Found {
            detection: d,
            mask,
            bbox,
            area,
        });
    }
    let largest = found.iter().map(|f| f.area).max().unwrap_or(0);
    found.retain(|f| f.area as f32 >= MIN_PERSON_SHARE * largest as f32);
    found.sort_by_key(|f| std::cmp::Reverse(f.area));
    Ok(Ok(found))
}

/// Finds the people in `img` ([`find_people`]) and parses person `opts.person` (0: the
/// largest); with several people, that person is parsed again with the others painted over.
/// Landmarks and mask are mapped back to the photo. Errors when no person is found or
/// `opts.person` names one that is not there; several people and partial bodies give warnings.
pub fn parse_person(img: &RgbImage, opts: &ParseOptions) -> Result<PersonParse, VisionError> {
    let (w, h) = (img.width(), img.height());
    check_size(w, h)?;
    let fill = border_colour(img);
    let mut found = find_people(img, fill, opts)?.map_err(VisionError::NoPerson)?;
    let people = found.len();
    if opts.person >= people {
        return Err(VisionError::Invalid(format!(
            "--person {}: the photo holds {people} {} (0 is the largest)",
            opts.person,
            if people == 1 { "person" } else { "people" }
        )));
    }
    let chosen = found.swap_remove(opts.person);
    let tall = chosen.bbox[3] - chosen.bbox[1];
    if tall < MIN_PERSON_HEIGHT_PX {
        return Err(VisionError::Invalid(format!(
            "the person is {tall} pixels tall in this {w}x{h} photo; at least \
             {MIN_PERSON_HEIGHT_PX} are needed for an avatar (use a larger or closer photo)"
        )));
    }
    let mut warnings = Vec::new();
    let (d, mask) = if people == 1 {
        (chosen.detection, chosen.mask)
    } else {
        warnings.push(format!(
            "the photo holds {people} people; parsing person {} ({}, {} pixels; --person K picks \
             another, 0 the largest)",
            opts.person,
            if opts.person == 0 {
                "the largest"
            } else {
                "by size"
            },
            chosen.area
        ));
        let mut alone = img.clone();
        let mut erased = vec![false; (w * h) as usize];
        for f in &found {
            erase(&mut alone, &mut erased, &f.bbox, fill);
        }
        match detect(&alone, chosen.detection.first_roi, opts, false)? {
            Ok(d) => {
                let mask = warp_to_image(&d.output.segmentation, &d.roi, w, h, 0.0, sigmoid);
                let same = mask_box(&mask, w).is_some_and(|(b, _)| overlap(&b, &chosen.bbox) > 0.5);
                if same {
                    (d, mask)
                } else {
                    (chosen.detection, chosen.mask)
                }
            }
            Err(_) => (chosen.detection, chosen.mask),
        }
    };
    warnings.extend(d.warnings);
    let (first_roi, roi, second) = (d.first_roi, d.roi, d.output);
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
        people,
        first_roi,
        roi,
        warnings,
    })
}
