//! `forwardrobe parse photo.jpg -o DIR`: person parsing (MediaPipe), body fit, body-part map,
//! garment segmentation and description, with overlays ([`pipeline::photo::analyse`]).
//! Everything is written into a temporary folder first and moved into DIR at the end, so a
//! failed run leaves nothing half-written.

use anyhow::{Context, Result};
use pipeline::photo::{analyse, write_analysis, PhotoOptions};
use pipeline::Models;
use std::path::PathBuf;
use vision::analyse::AnalyseOptions;
use vision::describe::DescriberChoice;

/// Arguments of `parse`.
#[derive(clap::Args)]
pub struct ParseArgs {
    /// The photo (PNG or JPEG) of one person, full body.
    pub photo: PathBuf,
    /// Output folder (created; files in it with the same names are replaced).
    #[arg(short = 'o', long = "output")]
    pub output: PathBuf,
    /// Fixed garment description: skirt, dress, trousers, shorts (or any known category) or a JSON file.
    #[arg(long, conflicts_with_all = ["vlm_endpoint", "vlm_model"])]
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
    /// Which person to use when the photo holds several, by size: 0 is the largest.
    #[arg(long, default_value_t = 0)]
    pub person: usize,
    /// Also write debug pictures (part map, segmentation labels) here.
    #[arg(long)]
    pub debug_dir: Option<PathBuf>,
}

/// The describer the garment and VLM flags ask for.
pub fn describer_choice(
    garment: Option<&str>,
    vlm_endpoint: Option<&str>,
    vlm_model: Option<&str>,
) -> DescriberChoice {
    match (garment, vlm_endpoint, vlm_model) {
        (Some(g), _, _) => DescriberChoice::Fixed(g.to_string()),
        (None, Some(e), Some(m)) => DescriberChoice::Vlm {
            endpoint: e.to_string(),
            model: m.to_string(),
        },
        _ => DescriberChoice::Heuristic,
    }
}

/// Runs `parse`.
pub fn run(a: ParseArgs) -> Result<()> {
    let opts = PhotoOptions {
        analyse: AnalyseOptions {
            fov_deg: a.fov,
            person: a.person,
        },
        describer: describer_choice(
            a.garment.as_deref(),
            a.vlm_endpoint.as_deref(),
            a.vlm_model.as_deref(),
        ),
        stage_pictures: a.debug_dir.clone(),
    };
    if let Some(d) = &a.debug_dir {
        std::fs::create_dir_all(d).with_context(|| format!("cannot create {}", d.display()))?;
    }
    let models = Models::load()?;
    let analysis = analyse(&models, &a.photo, &opts, &|_| {})?;
    pipeline::folder::write_folder(&a.output, |dir| {
        write_analysis(&models, &analysis, dir, a.debug_dir.as_deref())
    })?;
    for w in &analysis.warnings {
        eprintln!("warning: {w}");
    }
    let times: Vec<String> = analysis
        .timings
        .iter()
        .map(|(k, v)| format!("{k} {v:.3} s"))
        .collect();
    eprintln!(
        "parse {}: {}x{}, {}; 2D error {:.2} % of height, silhouette IoU {:.2}; garment {}",
        a.photo.display(),
        analysis.photo.width(),
        analysis.photo.height(),
        times.join(", "),
        100.0 * analysis.fit.reprojection_rel,
        analysis.fit.silhouette_iou.unwrap_or(0.0),
        analysis.garment_summary()
    );
    Ok(())
}
