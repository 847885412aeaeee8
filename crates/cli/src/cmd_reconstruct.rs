//! `forwardrobe reconstruct photo.jpg -o alice.fwr`: photo -> person parse -> body fit ->
//! garment segmentation and description -> projective static avatar -> garment labelling ->
//! avatar file (body layer + garment asset + theta_0/camera), with progress, timings per stage
//! and debug pictures ([`pipeline::photo::reconstruct_photo`]). The avatar file is written
//! atomically; on any error nothing is written.

use anyhow::{Context, Result};
use pipeline::photo::{
    reconstruct_photo, ImportOptions, Labeller, PhotoOptions, ReconstructOptions,
};
use pipeline::Models;
use std::path::PathBuf;
use std::time::Instant;
use vision::analyse::AnalyseOptions;

/// Arguments of `reconstruct`.
#[derive(clap::Args)]
pub struct ReconstructArgs {
    /// The photo (PNG or JPEG) of one person, full body.
    pub photo: PathBuf,
    /// Output avatar file (`.fwr`).
    #[arg(short = 'o', long = "output")]
    pub output: PathBuf,
    /// Fixed garment description: skirt, dress, trousers, shorts (or any known category) or a JSON file.
    #[arg(long)]
    pub garment: Option<String>,
    /// Write debug pictures here.
    #[arg(long)]
    pub debug_dir: Option<PathBuf>,
    /// Number of Gaussians (projective backbone; not with --import-ply), less the few on the
    /// silhouette that took the background's colour in the refinement and are dropped.
    #[arg(long, default_value_t = 40_000, conflicts_with = "import_ply")]
    pub gaussians: usize,
    /// Random seed of the sampling (projective backbone; not with --import-ply).
    #[arg(long, default_value_t = 0x5eed, conflicts_with = "import_ply")]
    pub seed: u64,
    /// Trained labelling weights (JSON from the logistic classifier); default: the shipped ones.
    #[arg(long)]
    pub label_weights: Option<PathBuf>,
    /// Use the rule-based labeller instead of the shipped trained weights.
    #[arg(long, conflicts_with = "label_weights")]
    pub rule_labels: bool,
    /// Prior vertical field of view of the photo's camera in degrees.
    #[arg(long, default_value_t = 50.0)]
    pub fov: f64,
    /// Steps of photometric refinement against the photo (differentiable rasterizer, at up to
    /// 0.4 MP, the last fifth at up to 1 MP; 0: none): the Gaussians the photo sees in every
    /// parameter, the hidden ones in shape only (they end at the silhouette's edge).
    #[arg(long, default_value_t = pipeline::photo::DEFAULT_REFINE)]
    pub refine: usize,
    /// Share of the Gaussians in the pixel-aligned front: one Gaussian per cell of the photo's
    /// person pixels, placed on the cell's ray (0: none; not with --import-ply).
    #[arg(long, default_value_t = 0.5, conflicts_with = "import_ply")]
    pub front_share: f32,
    /// Static backbone from a 3DGS PLY made elsewhere (e.g. LHM's export) instead of the
    /// projective one; anchored at the nearest body surface point.
    #[arg(long)]
    pub import_ply: Option<PathBuf>,
    /// The pose the imported PLY was made in (LHM-style SMPL-X JSON); default: the photo's fit.
    #[arg(long, requires = "import_ply")]
    pub import_pose: Option<PathBuf>,
    /// Which person to use when the photo holds several, by size: 0 is the largest.
    #[arg(long, default_value_t = 0)]
    pub person: usize,
}

impl ReconstructArgs {
    /// The library options these arguments ask for.
    pub fn options(&self) -> ReconstructOptions {
        ReconstructOptions {
            photo: PhotoOptions {
                analyse: AnalyseOptions {
                    fov_deg: self.fov,
                    person: self.person,
                },
                describer: crate::cmd_parse::describer_choice(self.garment.as_deref(), None, None),
                stage_pictures: self.debug_dir.clone(),
            },
            gaussians: self.gaussians,
            seed: self.seed,
            refine: self.refine,
            front_share: self.front_share,
            labeller: match (&self.label_weights, self.rule_labels) {
                (Some(p), _) => Labeller::Weights(p.clone()),
                (None, true) => Labeller::Rules,
                (None, false) => Labeller::Shipped,
            },
            import: self.import_ply.as_ref().map(|p| ImportOptions {
                ply: p.clone(),
                pose: self.import_pose.clone(),
            }),
        }
    }
}

/// Runs `reconstruct`.
pub fn run(a: ReconstructArgs) -> Result<()> {
    let opts = a.options();
    opts.validate()?;
    let t0 = Instant::now();
    let step = |what: &str| eprintln!("[{:6.2} s] {what}", t0.elapsed().as_secs_f64());
    step("loading the body model and the pose network");
    let models = Models::load()?;
    models.warm_up_photo()?;
    let load_s = t0.elapsed().as_secs_f64();
    if let Some(d) = &a.debug_dir {
        // The stage pictures go here as each stage finishes, before any error can stop the run.
        std::fs::create_dir_all(d).with_context(|| format!("cannot create {}", d.display()))?;
    }
    let made = reconstruct_photo(&models, &a.photo, &opts, &step)?;
    step("writing the avatar");
    if let Some(parent) = a.output.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent)
            .with_context(|| format!("cannot create {}", parent.display()))?;
    }
    made.avatar()
        .save(&a.output, models.body)
        .with_context(|| format!("writing {}", a.output.display()))?;
    if let Some(d) = &a.debug_dir {
        step("debug pictures");
        let n = made.write_debug(d)?;
        eprintln!(
            "re-render from the input camera: PSNR {:.2} dB inside the person mask, silhouette IoU {:.3}",
            n.psnr_in_mask, n.silhouette_iou
        );
        eprintln!(
            "mask border: {} of the {} Gaussians in front on it are background-coloured",
            n.border_background, n.border_gaussians
        );
    }
    for w in &made.analysis.warnings {
        eprintln!("warning: {w}");
    }
    let av = made.avatar();
    let garments: Vec<String> = av
        .garments
        .iter()
        .map(|g| {
            format!(
                "{} {} ({})",
                g.name,
                g.gaussians.len(),
                g.description.category
            )
        })
        .collect();
    eprintln!(
        "{} -> {}: {} Gaussians, body layer {}, garment layers [{}] (garment {}); {:.2} s in all",
        a.photo.display(),
        a.output.display(),
        av.total(),
        av.body.len(),
        garments.join(", "),
        made.analysis.garment_summary(),
        t0.elapsed().as_secs_f64()
    );
    eprintln!("timings:");
    let load = [("load models".to_string(), load_s)];
    let stages = load
        .iter()
        .chain(&made.analysis.timings)
        .chain(&made.reconstruction.timings);
    for (k, v) in stages {
        eprintln!("  {k:<32} {v:8.3} s");
    }
    Ok(())
}
