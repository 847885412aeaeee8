//! Debug pictures of a reconstruction: visibility and colour sources from the photo's camera,
//! canonical colours, labels on the canonical front/back renders, the two layers rendered apart,
//! and the re-render from the input camera beside the photo.

use std::path::Path;

use render::{GaussianCloud, RenderOptions};

use crate::backbone::colour::ColourSource;
use crate::error::Result;
use crate::gaussians::AvatarGaussians;
use crate::imaging::{image_to_rgb, mean_background, rgb_to_f32, save_png};
use crate::pipeline::Reconstruction;
use common::metrics::psnr_masked;

/// Numbers measured while drawing.
#[derive(Clone, Debug, Default)]
pub struct DebugNumbers {
    /// Re-render vs photo PSNR inside the person mask (dB).
    pub psnr_in_mask: f32,
    /// IoU of the re-render's alpha (> 0.5) with the person mask.
    pub silhouette_iou: f32,
    /// The Gaussians in front on the person mask's border: their centres project inside the
    /// mask within [`BORDER_BAND_PX`] of its outside, at most [`FRONT_TOLERANCE_M`] behind
    /// the rendered depth there.
    pub border_gaussians: usize,
    /// How many of those have a base colour within [`BACKGROUND_DISTANCE`] of the photo's
    /// background beside them (the mean of the outside pixels in their window) and nearer it
    /// than the person's pixels in that window: background copied into the avatar.
    pub border_background: usize,
}

use crate::backbone::border::border_background;
pub use crate::backbone::border::{BACKGROUND_DISTANCE, BORDER_BAND_PX, FRONT_TOLERANCE_M};

fn side_by_side(a: &image::RgbImage, b: &image::RgbImage) -> image::RgbImage {
    let mut out = image::RgbImage::new(a.width() + b.width(), a.height().max(b.height()));
    image::imageops::replace(&mut out, a, 0, 0);
    image::imageops::replace(&mut out, b, a.width() as i64, 0);
    out
}

fn with_colours(cloud: &GaussianCloud, cols: &[[f32; 3]]) -> (GaussianCloud, Vec<f32>) {
    (cloud.clone(), cols.iter().flatten().copied().collect())
}

/// The re-render of the posed avatar (its body and garment layers as they are saved) from the
/// input camera, with the numbers.
pub fn rerender(
    r: &Reconstruction,
    photo: &image::RgbImage,
    person: &[f32],
) -> Result<(image::RgbImage, DebugNumbers)> {
    let (img, n, _) = rerender_with_border(r, photo, person)?;
    Ok((img, n))
}

/// The photo's camera of a reconstruction (the first canonical view's without one).
fn input_camera(r: &Reconstruction) -> render::Camera {
    r.avatar
        .camera
        .clone()
        .unwrap_or_else(|| r.views[0].camera.clone())
}

/// The saved layers posed for the re-render, their base colours and the indices of their
/// background-coloured border Gaussians.
struct BorderMarks {
    posed: GaussianCloud,
    colours: Vec<[f32; 3]>,
    flagged: Vec<usize>,
}

/// [`rerender`], with the [`BorderMarks`].
fn rerender_with_border(
    r: &Reconstruction,
    photo: &image::RgbImage,
    person: &[f32],
) -> Result<(image::RgbImage, DebugNumbers, BorderMarks)> {
    let cam = input_camera(r);
    let tr = r.body.transforms_to(&r.avatar.pose0)?;
    let mut layers = r.avatar.body.clone();
    for g in &r.avatar.garments {
        layers.extend(&g.gaussians)?;
    }
    let (posed, _) = layers.posed_cloud(&r.body, &tr)?;
    let bg = mean_background(photo, person);
    let out = render::render(
        &posed,
        &cam,
        &RenderOptions {
            background: bg,
            want_depth: true,
            ..Default::default()
        },
    )?;
    let mask: Vec<bool> = person.iter().map(|&m| m >= 0.5).collect();
    let alpha: Vec<bool> = out.alpha.data.iter().map(|&a| a > 0.5).collect();
    let photo_f = rgb_to_f32(photo);
    let colours: Vec<[f32; 3]> = (0..layers.len()).map(|i| layers.base_colour(i)).collect();
    let (border_gaussians, flagged) = match &out.depth {
        Some(d) => border_background(&posed, &colours, &photo_f, &mask, &d.data, &cam),
        None => (0, Vec::new()),
    };
    let n = DebugNumbers {
        psnr_in_mask: psnr_masked(&out.rgb.data, &photo_f, &mask) as f32,
        silhouette_iou: vision::segment::mask_iou(&mask, &alpha),
        border_gaussians,
        border_background: flagged.len(),
    };
    Ok((
        image_to_rgb(&out.rgb),
        n,
        BorderMarks {
            posed,
            colours,
            flagged,
        },
    ))
}

/// Writes every debug picture into `dir`; returns the re-render numbers.
pub fn write_debug(
    r: &Reconstruction,
    photo: &image::RgbImage,
    person: &[f32],
    dir: &Path,
) -> Result<DebugNumbers> {
    std::fs::create_dir_all(dir).map_err(|e| crate::AvatarError::io(dir, e))?;
    let (rr, numbers, marks) = rerender_with_border(r, photo, person)?;
    save_png(
        &side_by_side(photo, &rr),
        &dir.join("rerender_vs_photo.png"),
    )?;
    let g = &r.static_avatar.gaussians;
    let cam = input_camera(r);
    let white = RenderOptions {
        background: [1.0; 3],
        ..Default::default()
    };
    let grey = RenderOptions {
        background: [0.45, 0.5, 0.55],
        ..Default::default()
    };
    // The background-coloured border Gaussians in magenta over the faded avatar.
    let mut faded: Vec<[f32; 3]> = marks
        .colours
        .iter()
        .map(|c| c.map(|v| 0.35 + 0.3 * v))
        .collect();
    for &i in &marks.flagged {
        faded[i] = [1.0, 0.0, 1.0];
    }
    let cols: Vec<f32> = faded.iter().flatten().copied().collect();
    let img = render::render_colors(&marks.posed, &cols, &cam, &white)?;
    save_png(
        &image_to_rgb(&img.rgb),
        &dir.join("border_background_input_view.png"),
    )?;
    let tr = r.body.transforms_to(&r.avatar.pose0)?;
    let (posed, _) = g.posed_cloud(&r.body, &tr)?;
    // Colour sources from the input camera: seen green, front copy yellow, nearest blue, grey none,
    // magenta the neutral fill outside the photo.
    let src: Vec<[f32; 3]> = r
        .details
        .sources
        .iter()
        .map(|s| match s {
            ColourSource::Seen => [0.1, 0.75, 0.2],
            ColourSource::Front => [0.95, 0.8, 0.1],
            ColourSource::Nearest => [0.2, 0.35, 0.9],
            ColourSource::Fallback => [0.5, 0.5, 0.5],
            ColourSource::OutsidePhoto => [0.85, 0.3, 0.8],
        })
        .collect();
    let (c, cols) = with_colours(&posed, &src);
    let img = render::render_colors(&c, &cols, &cam, &white)?;
    save_png(
        &image_to_rgb(&img.rgb),
        &dir.join("visibility_input_view.png"),
    )?;
    let canon = g.canonical_cloud(&r.body);
    let (c, cols) = with_colours(&canon, &src);
    let mut row = Vec::new();
    for v in &r.views {
        let img = render::render_colors(&c, &cols, &v.camera, &white)?;
        row.push(image_to_rgb(&img.rgb));
    }
    save_png(
        &side_by_side(&row[0], &row[1]),
        &dir.join("visibility_canonical_front_back.png"),
    )?;
    // Canonical colours and their segmentations.
    save_png(
        &side_by_side(&r.views[0].rgb, &r.views[1].rgb),
        &dir.join("colours_canonical_front_back.png"),
    )?;
    save_png(
        &side_by_side(
            &r.views[0].segmentation.to_rgb_image(),
            &r.views[1].segmentation.to_rgb_image(),
        ),
        &dir.join("segmentation_canonical_front_back.png"),
    )?;
    // Labels: m_i as red (garment) to grey (body).
    let lab: Vec<[f32; 3]> = r
        .membership
        .iter()
        .map(|&m| [0.55 + 0.4 * m, 0.55 - 0.45 * m, 0.55 - 0.45 * m])
        .collect();
    let (c, cols) = with_colours(&canon, &lab);
    let mut row = Vec::new();
    for v in &r.views {
        let img = render::render_colors(&c, &cols, &v.camera, &white)?;
        row.push(image_to_rgb(&img.rgb));
    }
    save_png(
        &side_by_side(&row[0], &row[1]),
        &dir.join("labels_canonical_front_back.png"),
    )?;
    let (c, cols) = with_colours(&posed, &lab);
    let img = render::render_colors(&c, &cols, &cam, &white)?;
    save_png(
        &side_by_side(photo, &image_to_rgb(&img.rgb)),
        &dir.join("labels_input_view.png"),
    )?;
    // The layers apart, canonical front view and input view; a body-only avatar shows an
    // empty garment panel.
    let no_garment = AvatarGaussians::default();
    let garment = r
        .avatar
        .garments
        .first()
        .map_or(&no_garment, |g| &g.gaussians);
    let body_c = r.avatar.body.canonical_cloud(&r.body);
    let garm_c = garment.canonical_cloud(&r.body);
    let mut row = Vec::new();
    for cl in [&body_c, &garm_c] {
        row.push(image_to_rgb(
            &render::render(cl, &r.views[0].camera, &grey)?.rgb,
        ));
    }
    save_png(
        &side_by_side(&row[0], &row[1]),
        &dir.join("layers_body_garment_canonical.png"),
    )?;
    let mut row = Vec::new();
    for l in [&r.avatar.body, garment] {
        let (pc, _) = l.posed_cloud(&r.body, &tr)?;
        row.push(image_to_rgb(&render::render(&pc, &cam, &grey)?.rgb));
    }
    save_png(
        &side_by_side(&row[0], &row[1]),
        &dir.join("layers_body_garment_input_view.png"),
    )?;
    Ok(numbers)
}
