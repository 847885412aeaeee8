//! `forwardrobe parse photo.jpg -o DIR`: person parsing (MediaPipe), body fit,
//! body-part map, garment segmentation and description, with overlays.
//! Everything is written into a temporary folder first and moved into DIR at
//! the end, so a failed run leaves nothing half-written.

use anyhow::{bail, Context, Result};
use body::motion::Motion;
use std::path::{Path, PathBuf};
use std::time::Instant;
use vision::describe::{
    FixedDescriber, GarmentDescriber, GarmentDescription, HeuristicDescriber, OpenAiDescriber,
};
use vision::fit::{fit_body, FitObservations, FitOptions};
use vision::landmarks::{overlay::parse_overlay, parse_file, ParseOptions};
use vision::segment::{ColorModelSegmenter, GarmentSegmenter, Segmentation, WorkingFrame};

/// Arguments of `parse`.
#[derive(clap::Args)]
pub struct ParseArgs {
    /// The photo (PNG or JPEG) of one person, full body.
    pub photo: PathBuf,
    /// Output folder (created; files in it with the same names are replaced).
    #[arg(short = 'o', long = "output")]
    pub output: PathBuf,
    /// Fixed garment description: skirt, dress, trousers, shorts (or any known category) or a JSON file.
    #[arg(long)]
    pub garment: Option<String>,
    /// OpenAI-compatible endpoint for the garment description (e.g. http://localhost:8000).
    #[arg(long, requires = "vlm_model")]
    pub vlm_endpoint: Option<String>,
    /// Model name for --vlm-endpoint.
    #[arg(long, requires = "vlm_endpoint")]
    pub vlm_model: Option<String>,
    /// Prior vertical field of view of the photo's camera in degrees.
    #[arg(long, default_value_t = 50.0)]
    pub fov: f64,
    /// Go on (with a warning) when the photo seems to hold more than one person.
    #[arg(long)]
    pub allow_multiple: bool,
    /// Also write debug pictures (part map, segmentation labels) here.
    #[arg(long)]
    pub debug_dir: Option<PathBuf>,
}

fn describer(a: &ParseArgs) -> Result<Box<dyn GarmentDescriber>> {
    if let Some(g) = &a.garment {
        let p = Path::new(g);
        let d = if g.ends_with(".json") || p.is_file() {
            FixedDescriber::from_json_file(p)?
        } else {
            FixedDescriber::from_category(g).with_context(|| format!("--garment {g}"))?
        };
        return Ok(Box::new(d));
    }
    if let (Some(e), Some(m)) = (&a.vlm_endpoint, &a.vlm_model) {
        return Ok(Box::new(OpenAiDescriber::new(e, m)));
    }
    Ok(Box::new(HeuristicDescriber::default()))
}

fn gray_png(mask: &[bool], w: u32, h: u32) -> Result<image::GrayImage> {
    let data = mask.iter().map(|&m| if m { 255 } else { 0 }).collect();
    image::GrayImage::from_raw(w, h, data).context("garment mask size")
}

fn garment_overlay(photo: &image::RgbImage, seg: &Segmentation) -> image::RgbImage {
    let mut img = photo.clone();
    for (p, l) in img.pixels_mut().zip(&seg.labels) {
        if l.is_garment() {
            let c = l.colour();
            for (dst, &ck) in p.0.iter_mut().zip(&c) {
                *dst = (*dst as f32 * 0.45 + ck as f32 * 0.55) as u8;
            }
        }
    }
    img
}

/// A fresh temporary folder beside `out`.
fn temp_dir_for(out: &Path) -> Result<PathBuf> {
    let parent = match out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    std::fs::create_dir_all(&parent)
        .with_context(|| format!("cannot create {}", parent.display()))?;
    let name = out
        .file_name()
        .map(|n| n.to_string_lossy().to_string())
        .unwrap_or_else(|| "parse".into());
    let tmp = parent.join(format!(".{name}.tmp-{}", std::process::id()));
    if tmp.exists() {
        std::fs::remove_dir_all(&tmp).ok();
    }
    std::fs::create_dir_all(&tmp).with_context(|| format!("cannot create {}", tmp.display()))?;
    Ok(tmp)
}

/// Moves the finished files of `tmp` into `out` (renaming the folder when `out` does not exist).
fn publish(tmp: &Path, out: &Path) -> Result<()> {
    if !out.exists() {
        return std::fs::rename(tmp, out)
            .with_context(|| format!("cannot move results to {}", out.display()));
    }
    if !out.is_dir() {
        bail!("{} exists and is not a folder", out.display());
    }
    for e in std::fs::read_dir(tmp)? {
        let e = e?;
        let dst = out.join(e.file_name());
        std::fs::rename(e.path(), &dst)
            .with_context(|| format!("cannot move results to {}", dst.display()))?;
    }
    std::fs::remove_dir_all(tmp).ok();
    Ok(())
}

/// Runs `parse`.
pub fn run(a: ParseArgs) -> Result<()> {
    if !a.photo.is_file() {
        bail!("{}: no such file", a.photo.display());
    }
    let describer = describer(&a)?;
    let tmp = temp_dir_for(&a.output)?;
    let res = run_into(&a, describer.as_ref(), &tmp).and_then(|()| publish(&tmp, &a.output));
    if res.is_err() {
        std::fs::remove_dir_all(&tmp).ok();
    }
    res
}

/// Saves an RGB or grayscale image, naming the file on failure.
fn save_png<P>(img: &image::ImageBuffer<P, Vec<u8>>, path: &Path) -> Result<()>
where
    P: image::Pixel<Subpixel = u8> + image::PixelWithColorType,
{
    img.save(path)
        .with_context(|| format!("cannot write {}", path.display()))
}

fn run_into(a: &ParseArgs, describer: &dyn GarmentDescriber, dir: &Path) -> Result<()> {
    let t0 = Instant::now();
    let model = body::builtin::builtin()?;
    vision::landmarks::model::warm_up()?;
    let t_load = t0.elapsed().as_secs_f64();

    let t = Instant::now();
    let opts = ParseOptions {
        refuse_multiple: !a.allow_multiple,
        ..Default::default()
    };
    let (photo, parse) = parse_file(&a.photo, &opts)?;
    let t_parse = t.elapsed().as_secs_f64();
    let mut warnings = parse.warnings.clone();

    let t = Instant::now();
    let obs = FitObservations::from_parse(&parse);
    let fit_opts = FitOptions {
        priors: vision::fit::Priors {
            fov_deg: a.fov,
            ..Default::default()
        },
        ..Default::default()
    };
    let fit = fit_body(model, &obs, Some(&parse.mask), &fit_opts)
        .with_context(|| format!("{}: body fit", a.photo.display()))?;
    warnings.extend(fit.warnings.iter().cloned());
    let t_fit = t.elapsed().as_secs_f64();

    let t = Instant::now();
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
        Some(f) => vision::parts::part_map(model, &posed, &f.camera(&fit.camera))?,
        None => vision::parts::part_map(model, &posed, &fit.camera)?,
    };
    let t_parts = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let seg = match &frame {
        Some(f) => segmenter.segment_in_frame(&photo, &parse.mask, &parts, f)?,
        None => segmenter.segment(&photo, &parse.mask, &parts)?,
    };
    let t_seg = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let desc: GarmentDescription = match &frame {
        Some(f) => describer.describe_in_frame(&photo, &seg, &parts, f)?,
        None => describer.describe(&photo, &seg, &parts)?,
    };
    let t_desc = t.elapsed().as_secs_f64();

    let t = Instant::now();
    let (w, h) = (photo.width(), photo.height());
    save_png(&parse.mask_image(), &dir.join("mask.png"))?;
    std::fs::write(dir.join("landmarks.json"), parse.to_json())?;
    let motion = Motion::new(30.0, vec![fit.pose.clone()])?;
    body::motion::native::write_native(&motion, &dir.join("pose.npz"))?;
    let mut fit_json: serde_json::Value = serde_json::from_str(&fit.to_json(model))?;
    fit_json["warnings"] = serde_json::json!(warnings);
    std::fs::write(
        dir.join("fit.json"),
        serde_json::to_string_pretty(&fit_json)?,
    )?;
    fit.camera.save(&dir.join("camera.json"))?;
    save_png(
        &gray_png(&seg.garment_mask(), w, h)?,
        &dir.join("garment_mask.png"),
    )?;
    std::fs::write(
        dir.join("garment.json"),
        serde_json::to_string_pretty(&desc)?,
    )?;
    save_png(&fit.overlay(model, &photo)?, &dir.join("overlay_fit.png"))?;
    save_png(
        &parse_overlay(&photo, &parse),
        &dir.join("overlay_landmarks.png"),
    )?;
    save_png(
        &garment_overlay(&photo, &seg),
        &dir.join("overlay_garment.png"),
    )?;
    if let Some(d) = &a.debug_dir {
        std::fs::create_dir_all(d).with_context(|| format!("cannot create {}", d.display()))?;
        save_png(&parts.to_rgb_image(), &d.join("parts.png"))?;
        save_png(&seg.to_rgb_image(), &d.join("segmentation.png"))?;
    }
    let t_write = t.elapsed().as_secs_f64();

    for wmsg in &warnings {
        eprintln!("warning: {wmsg}");
    }
    eprintln!(
        "parse {}: {}x{}, landmarks {:.3} s, fit {:.3} s, part map {:.3} s, segmentation {:.3} s, description {:.3} s, writing {:.3} s (model load {:.3} s); 2D error {:.2} % of height, silhouette IoU {:.2}; garment {} (skirt_like {})",
        a.photo.display(),
        w,
        h,
        t_parse,
        t_fit,
        t_parts,
        t_seg,
        t_desc,
        t_write,
        t_load,
        100.0 * fit.reprojection_rel,
        fit.silhouette_iou.unwrap_or(0.0),
        desc.category,
        desc.skirt_like
    );
    Ok(())
}
