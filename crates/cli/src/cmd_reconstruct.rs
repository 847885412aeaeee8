//! `forwardrobe reconstruct photo.jpg -o alice.fwr`: photo -> person parse -> body fit ->
//! garment segmentation and description -> projective static avatar -> garment labelling ->
//! avatar file (body layer + garment asset + theta_0/camera), with progress, timings per stage
//! and debug pictures. The avatar file is written atomically; on any error nothing is written.

use anyhow::{bail, Context, Result};
use avatar::backbone::import::ImportBackbone;
use avatar::backbone::projective::{ProjectiveBackbone, ProjectiveOptions};
use avatar::backbone::refine::RefineOptions;
use avatar::label::logistic::LogisticClassifier;
use avatar::label::rule::RuleClassifier;
use avatar::label::GarmentClassifier;
use avatar::pipeline::{reconstruct, reconstruct_imported, PhotoInput};
use avatar::SampleOptions;
use body::ShapeParams;
use std::path::{Path, PathBuf};
use std::time::Instant;
use vision::describe::{FixedDescriber, GarmentDescriber, HeuristicDescriber};
use vision::fit::{fit_body, FitObservations, FitOptions};
use vision::landmarks::{parse_file, ParseOptions};
use vision::segment::{ColorModelSegmenter, GarmentSegmenter};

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
    /// Number of Gaussians.
    #[arg(long, default_value_t = 40_000)]
    pub gaussians: usize,
    /// Random seed of the sampling.
    #[arg(long, default_value_t = 0x5eed)]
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
    /// Steps of photometric refinement against the photo (differentiable rasterizer; 0: none).
    #[arg(long, default_value_t = 0)]
    pub refine: usize,
    /// Static backbone from a 3DGS PLY made elsewhere (e.g. LHM's export) instead of the
    /// projective one; anchored at the nearest body surface point.
    #[arg(long)]
    pub import_ply: Option<PathBuf>,
    /// The pose the imported PLY was made in (LHM-style SMPL-X JSON); default: the photo's fit.
    #[arg(long, requires = "import_ply")]
    pub import_pose: Option<PathBuf>,
    /// Go on (with a warning) when the photo seems to hold more than one person.
    #[arg(long)]
    pub allow_multiple: bool,
}

fn describer(g: &Option<String>) -> Result<Box<dyn GarmentDescriber>> {
    let Some(g) = g else {
        return Ok(Box::new(HeuristicDescriber::default()));
    };
    let p = Path::new(g);
    Ok(Box::new(if g.ends_with(".json") || p.is_file() {
        FixedDescriber::from_json_file(p)?
    } else {
        FixedDescriber::from_category(g).with_context(|| format!("--garment {g}"))?
    }))
}

fn step(t0: Instant, what: &str) {
    eprintln!("[{:6.2} s] {what}", t0.elapsed().as_secs_f64());
}

/// Runs `reconstruct`.
pub fn run(a: ReconstructArgs) -> Result<()> {
    if !a.photo.is_file() {
        bail!("{}: no such file", a.photo.display());
    }
    if a.gaussians == 0 {
        bail!("--gaussians must be at least 1");
    }
    let describer = describer(&a.garment)?;
    let classifier: Box<dyn GarmentClassifier> = match &a.label_weights {
        Some(p) => Box::new(LogisticClassifier::load(p)?),
        None if a.rule_labels => Box::new(RuleClassifier::default()),
        None => Box::new(LogisticClassifier::shipped()?),
    };
    // The imported PLY (and its pose) are read before any work, so a bad file fails fast.
    let import_pose = match &a.import_pose {
        Some(p) => Some(
            body::motion::lhm::load_lhm_file(p, 30.0)?
                .poses
                .into_iter()
                .next()
                .with_context(|| format!("{}: no pose", p.display()))?,
        ),
        None => None,
    };
    let mut import = match &a.import_ply {
        Some(p) => Some(ImportBackbone::from_ply(
            p,
            import_pose.clone().unwrap_or_default(),
        )?),
        None => None,
    };
    let t0 = Instant::now();
    let mut stages: Vec<(String, f64)> = Vec::new();
    let mut lap = Instant::now();
    let mut mark = |name: &str, stages: &mut Vec<(String, f64)>| {
        stages.push((name.to_string(), lap.elapsed().as_secs_f64()));
        lap = Instant::now();
    };
    step(t0, "loading the body model and the pose network");
    let model = body::builtin::builtin()?;
    vision::landmarks::model::warm_up()?;
    mark("load models", &mut stages);

    step(t0, "person parsing");
    let opts = ParseOptions {
        refuse_multiple: !a.allow_multiple,
        ..Default::default()
    };
    let (photo, parse) = parse_file(&a.photo, &opts)?;
    mark("person parsing", &mut stages);
    step(t0, "body fit");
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
    mark("body fit", &mut stages);
    step(t0, "garment segmentation and description");
    let posed = fit.posed_vertices(model)?;
    let parts = vision::parts::part_map(model, &posed, &fit.camera)?;
    let segmenter = ColorModelSegmenter::default();
    let seg = segmenter.segment(&photo, &parse.mask, &parts)?;
    let desc = describer.describe(&photo, &seg, &parts)?;
    let gmask: Vec<f32> = seg
        .labels
        .iter()
        .map(|l| l.is_garment() as u8 as f32)
        .collect();
    mark("segmentation + description", &mut stages);

    if let (Some(imp), None) = (import.as_mut(), &import_pose) {
        imp.pose = fit.pose.clone();
    }
    let backbone = ProjectiveBackbone {
        opts: ProjectiveOptions {
            sample: SampleOptions {
                count: a.gaussians,
                seed: a.seed,
                ..Default::default()
            },
            refine: RefineOptions {
                steps: a.refine,
                ..Default::default()
            },
            ..Default::default()
        },
    };
    let pin = PhotoInput {
        photo: &photo,
        person_mask: &parse.mask,
        garment_mask: &gmask,
        shape: ShapeParams::Macro(fit.sliders),
        pose0: &fit.pose,
        camera: &fit.camera,
        description: &desc,
    };
    let rec = match &import {
        Some(imp) => reconstruct_imported(
            model,
            &pin,
            imp,
            &backbone.opts.refine,
            &segmenter,
            classifier.as_ref(),
            &|s| step(t0, s),
        ),
        None => reconstruct(
            model,
            &pin,
            &backbone,
            &segmenter,
            classifier.as_ref(),
            &|s| step(t0, s),
        ),
    }
    .with_context(|| format!("{}: reconstruction", a.photo.display()))?;
    mark("avatar + labelling", &mut stages);

    step(t0, "writing the avatar");
    if let Some(parent) = a.output.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent)
            .with_context(|| format!("cannot create {}", parent.display()))?;
    }
    rec.avatar
        .save(&a.output, model)
        .with_context(|| format!("writing {}", a.output.display()))?;
    mark("write avatar", &mut stages);
    if let Some(d) = &a.debug_dir {
        step(t0, "debug pictures");
        let n = avatar::debug::write_debug(&rec, &photo, &parse.mask, d)?;
        eprintln!(
            "re-render from the input camera: PSNR {:.2} dB inside the person mask, silhouette IoU {:.3}",
            n.psnr_in_mask, n.silhouette_iou
        );
        mark("debug pictures", &mut stages);
    }
    for w in parse.warnings.iter().chain(&fit.warnings) {
        eprintln!("warning: {w}");
    }
    let ng = rec.avatar.garments[0].gaussians.len();
    eprintln!(
        "{} -> {}: {} Gaussians, body layer {}, garment layer {} ({}, skirt_like {}); {:.2} s in all",
        a.photo.display(),
        a.output.display(),
        rec.avatar.total(),
        rec.avatar.body.len(),
        ng,
        desc.category,
        desc.skirt_like,
        t0.elapsed().as_secs_f64()
    );
    eprintln!("timings:");
    for (k, v) in stages.iter().chain(rec.timings.iter()) {
        eprintln!("  {k:<32} {:8.3} s", v);
    }
    Ok(())
}
