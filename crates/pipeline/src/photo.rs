//! Photo to avatar: the front end ([`vision::analyse`]) then the static backbone, the Garment
//! Labeling Module and the split into a body layer and garment layers
//! ([`avatar::pipeline`]). `forwardrobe parse` stops after [`analyse`]; `reconstruct`
//! runs [`reconstruct_photo`].

use crate::{Models, PipelineError, Result};
use avatar::backbone::import::ImportBackbone;
use avatar::backbone::projective::{ProjectiveBackbone, ProjectiveOptions};
use avatar::backbone::refine::RefineOptions;
use avatar::label::logistic::LogisticClassifier;
use avatar::label::rule::RuleClassifier;
use avatar::label::GarmentClassifier;
use avatar::pipeline::{reconstruct, reconstruct_imported, PhotoInput, Reconstruction};
use avatar::SampleOptions;
use body::ShapeParams;
use std::path::{Path, PathBuf};
use vision::analyse::{
    analyse_photo_observed, AnalyseOptions, GarmentLabels, PhotoAnalysis, Stage,
};
use vision::describe::DescriberChoice;
use vision::segment::ColorModelSegmenter;

/// How the photo front end runs.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PhotoOptions {
    /// Field of view prior and whether several people are accepted.
    pub analyse: AnalyseOptions,
    /// How the garment is described.
    pub describer: DescriberChoice,
    /// An existing folder that gets each front-end stage's pictures as the stage finishes
    /// (person mask, landmarks, fit, part map, segmentation), so a run that fails later still
    /// leaves the pictures of what ran.
    pub stage_pictures: Option<PathBuf>,
}

/// Which garment labeller splits the static avatar.
#[derive(Debug, Clone, Default, PartialEq)]
pub enum Labeller {
    /// The shipped trained logistic weights (the default).
    #[default]
    Shipped,
    /// Trained weights from a JSON file.
    Weights(PathBuf),
    /// The rule-based labeller.
    Rules,
}

/// A static backbone made elsewhere: a 3DGS PLY and the pose it was made in.
#[derive(Debug, Clone, PartialEq)]
pub struct ImportOptions {
    /// The PLY.
    pub ply: PathBuf,
    /// The LHM-style SMPL-X JSON of its pose; `None`: the photo's fitted pose.
    pub pose: Option<PathBuf>,
}

/// How a photo becomes an avatar.
#[derive(Debug, Clone, PartialEq)]
pub struct ReconstructOptions {
    /// The front end.
    pub photo: PhotoOptions,
    /// Number of Gaussians of the projective backbone (unused with `import`).
    pub gaussians: usize,
    /// Seed of the projective backbone's sampling (unused with `import`).
    pub seed: u64,
    /// Steps of photometric refinement of the Gaussians the photo sees against it (0: none;
    /// default [`DEFAULT_REFINE`]).
    pub refine: usize,
    /// Share of the Gaussians in the pixel-aligned front (`avatar::backbone::front`), in
    /// `0..=MAX_FRONT_SHARE`; 0: every Gaussian sampled on the body surface.
    pub front_share: f32,
    /// The garment labeller.
    pub labeller: Labeller,
    /// An imported static backbone instead of the projective one.
    pub import: Option<ImportOptions>,
}

impl Default for ReconstructOptions {
    fn default() -> Self {
        ReconstructOptions {
            photo: PhotoOptions::default(),
            gaussians: 40_000,
            seed: 0x5eed,
            refine: DEFAULT_REFINE,
            front_share: 0.5,
            labeller: Labeller::Shipped,
            import: None,
        }
    }
}

/// A photo's analysis and the avatar made from it.
pub struct PhotoAvatar<'m> {
    /// The front end's result.
    pub analysis: PhotoAnalysis,
    /// The reconstruction (the avatar, its static form and labelling, timings).
    pub reconstruction: Reconstruction<'m>,
}

impl PhotoAvatar<'_> {
    /// The avatar.
    pub fn avatar(&self) -> &avatar::Avatar {
        &self.reconstruction.avatar
    }

    /// Writes the debug pictures of the reconstruction into `dir`; returns the re-render
    /// numbers against the photo.
    pub fn write_debug(&self, dir: &Path) -> Result<avatar::debug::DebugNumbers> {
        Ok(avatar::debug::write_debug(
            &self.reconstruction,
            &self.analysis.photo,
            &self.analysis.parse.mask,
            dir,
        )?)
    }
}

/// A photo path must name a regular file.
fn check_photo_path(path: &Path) -> Result<()> {
    let why = match std::fs::metadata(path) {
        Ok(m) if m.is_file() => return Ok(()),
        Ok(_) => "not a regular file",
        Err(_) => "no such file",
    };
    Err(PipelineError::Invalid(format!("{}: {why}", path.display())))
}

/// Photometric refinement steps by default: the Gaussians the photo sees are refined against
/// it, 40 steps at up to 0.4 MP and 10 at up to 1 MP, which raised the shared photos'
/// re-render 5.6-9.3 dB over no refinement for about 2 s on 2 idle cores (BENCHMARKS, "The
/// silhouette's edge");
/// the hidden ones keep their colours.
pub const DEFAULT_REFINE: usize = 50;

/// Most photometric refinement steps (`--refine`).
pub const MAX_REFINE: usize = 10_000;

/// The largest `--front-share`: the surface samples keep at least a tenth of the Gaussians, as
/// they are the avatar's sides and back.
pub const MAX_FRONT_SHARE: f32 = 0.9;

/// Runs the photo front end on the photo at `path`.
pub fn analyse(
    models: &Models,
    path: &Path,
    opts: &PhotoOptions,
    progress: &dyn Fn(&str),
) -> Result<PhotoAnalysis> {
    opts.analyse.validate()?;
    check_photo_path(path)?;
    let describer = opts.describer.describer()?;
    analyse_observed(models, path, opts, describer.as_ref(), progress)
}

/// The front end with the stage pictures of `opts` written as each stage finishes.
fn analyse_observed(
    models: &Models,
    path: &Path,
    opts: &PhotoOptions,
    describer: &dyn vision::describe::GarmentDescriber,
    progress: &dyn Fn(&str),
) -> Result<PhotoAnalysis> {
    let mut failed: Option<PipelineError> = None;
    let mut observe = |stage: Stage<'_>| {
        if let (Some(dir), None) = (&opts.stage_pictures, &failed) {
            failed = write_stage(models, &stage, dir).err();
        }
    };
    let analysed = analyse_photo_observed(
        models.body,
        path,
        &opts.analyse,
        describer,
        progress,
        &mut observe,
    );
    if let Some(e) = failed {
        return Err(e);
    }
    Ok(analysed?)
}

/// Writes the pictures of one front-end stage into `dir`.
pub fn write_stage(models: &Models, stage: &Stage<'_>, dir: &Path) -> Result<()> {
    let save = |img: &image::RgbImage, name: &str| -> Result<()> {
        Ok(avatar::imaging::save_png(img, &dir.join(name))?)
    };
    match stage {
        Stage::Parsed { photo, parse } => {
            let mask = image::DynamicImage::ImageLuma8(parse.mask_image()).to_rgb8();
            save(&mask, "stage1_person_mask.png")?;
            save(
                &vision::landmarks::overlay::parse_overlay(photo, parse),
                "stage1_landmarks.png",
            )
        }
        Stage::Fitted { photo, fit } => save(&fit.overlay(models.body, photo)?, "stage2_fit.png"),
        Stage::Segmented {
            photo,
            parts,
            frame,
            segmentation,
        } => {
            let parts = match frame {
                Some(f) => f.expand_parts(parts),
                None => (*parts).clone(),
            };
            save(&parts.to_rgb_image(), "stage3_parts.png")?;
            save(&segmentation.to_rgb_image(), "stage4_segmentation.png")?;
            save(
                &garment_overlay(photo, segmentation),
                "stage4_garment_overlay.png",
            )
        }
    }
}

impl ReconstructOptions {
    /// Refuses option sets that cannot work: no Gaussians, or sampling options given with an
    /// imported backbone (which has its own Gaussians).
    pub fn validate(&self) -> Result<()> {
        self.photo.analyse.validate()?;
        if self.import.is_some() {
            let d = ReconstructOptions::default();
            if self.gaussians != d.gaussians || self.seed != d.seed {
                return Err(PipelineError::Invalid(
                    "--gaussians and --seed set the projective backbone's sampling; an imported \
                     PLY brings its own Gaussians, so they would be ignored"
                        .into(),
                ));
            }
        } else {
            avatar::check_gaussian_count(self.gaussians, "--gaussians")?;
        }
        if !(0.0..=MAX_FRONT_SHARE).contains(&self.front_share) {
            return Err(PipelineError::Invalid(format!(
                "--front-share is {}; expected 0..={MAX_FRONT_SHARE}",
                self.front_share
            )));
        }
        if self.refine > MAX_REFINE {
            return Err(PipelineError::Invalid(format!(
                "--refine is {}; expected 0..={MAX_REFINE}",
                self.refine
            )));
        }
        Ok(())
    }
}

/// Photo at `path` to avatar, with `progress` told each stage.
pub fn reconstruct_photo<'m>(
    models: &'m Models,
    path: &Path,
    opts: &ReconstructOptions,
    progress: &dyn Fn(&str),
) -> Result<PhotoAvatar<'m>> {
    opts.validate()?;
    // Everything read from a file is read before any work, so a bad file fails fast.
    let describer = opts.photo.describer.describer()?;
    let owned;
    let classifier: &dyn GarmentClassifier = match &opts.labeller {
        Labeller::Shipped => models.classifier()?,
        Labeller::Weights(p) => {
            owned = Box::new(LogisticClassifier::load(p)?) as Box<dyn GarmentClassifier>;
            owned.as_ref()
        }
        Labeller::Rules => {
            owned = Box::new(RuleClassifier::default()) as Box<dyn GarmentClassifier>;
            owned.as_ref()
        }
    };
    let mut import = match &opts.import {
        Some(imp) => {
            let pose = match &imp.pose {
                Some(p) => Some(
                    body::motion::lhm::load_lhm_file(p, 30.0)?
                        .poses
                        .into_iter()
                        .next()
                        .ok_or_else(|| {
                            PipelineError::Invalid(format!("{}: no pose", p.display()))
                        })?,
                ),
                None => None,
            };
            let has_pose = pose.is_some();
            Some((
                ImportBackbone::from_ply(&imp.ply, pose.unwrap_or_default())?,
                has_pose,
            ))
        }
        None => None,
    };
    check_photo_path(path)?;
    let analysis = analyse_observed(models, path, &opts.photo, describer.as_ref(), progress)?;
    if let Some((imp, false)) = import.as_mut() {
        imp.pose = analysis.fit.pose.clone();
    }
    let mut analysis = analysis;
    let mut reconstruction = reconstruct_analysed(
        models,
        &analysis,
        opts,
        import.as_ref().map(|(i, _)| i),
        classifier,
        progress,
    )
    .map_err(|e| e.in_file(path))?;
    analysis.warnings.extend(neutral_fill_note(&reconstruction));
    let split = crate::layers::split_garment_layers(&analysis, &mut reconstruction)
        .map_err(|e| e.in_file(path))?;
    analysis.warnings.extend(split);
    analysis
        .warnings
        .extend(drop_empty_garments(&mut reconstruction).map_err(|e| e.in_file(path))?);
    Ok(PhotoAvatar {
        analysis,
        reconstruction,
    })
}

/// The line saying how many Gaussians lie outside the photo and took the neutral fill
/// (`None` when none did).
fn neutral_fill_note(r: &Reconstruction<'_>) -> Option<String> {
    use avatar::backbone::colour::{ColourSource, NEUTRAL_FILL};
    let n = r
        .details
        .sources
        .iter()
        .filter(|&&s| s == ColourSource::OutsidePhoto)
        .count();
    (n > 0).then(|| {
        format!(
            "{n} of {} Gaussians lie outside the photo, beyond what it shows of their body part: \
             they keep the fitted body model's shape with a neutral grey fill (sRGB {:.2})",
            r.details.sources.len(),
            NEUTRAL_FILL[0]
        )
    })
}

/// A garment layer holding fewer than this share of the avatar's Gaussians is no garment: the
/// labelling found (almost) nothing of what the description named.
pub const MIN_GARMENT_SHARE_OF_AVATAR: f64 = 0.002;

/// Moves garment layers the labelling left (nearly) empty back into the body layer, so the
/// avatar never carries an empty garment; returns a warning for each.
fn drop_empty_garments(r: &mut Reconstruction<'_>) -> Result<Vec<String>> {
    let total = r.avatar.total();
    let mut warnings = Vec::new();
    let (keep, drop): (Vec<_>, Vec<_>) = std::mem::take(&mut r.avatar.garments)
        .into_iter()
        .partition(|g| g.gaussians.len() as f64 >= MIN_GARMENT_SHARE_OF_AVATAR * total as f64);
    for g in drop {
        warnings.push(format!(
            "the {} the photo shows got only {} of {total} Gaussians in the labelling: it is \
             left in the body layer{}",
            g.description.category,
            g.gaussians.len(),
            if keep.is_empty() {
                " and the avatar is body-only; `tryon` can dress it"
            } else {
                ""
            }
        ));
        r.avatar.body.extend(&g.gaussians)?;
    }
    if keep.is_empty() {
        r.is_garment.iter_mut().for_each(|v| *v = false);
    }
    r.avatar.garments = keep;
    Ok(warnings)
}

fn reconstruct_analysed<'m>(
    models: &'m Models,
    a: &PhotoAnalysis,
    opts: &ReconstructOptions,
    import: Option<&ImportBackbone>,
    classifier: &dyn GarmentClassifier,
    progress: &dyn Fn(&str),
) -> Result<Reconstruction<'m>> {
    let backbone = ProjectiveBackbone {
        opts: ProjectiveOptions {
            sample: SampleOptions {
                count: opts.gaussians,
                seed: opts.seed,
                ..Default::default()
            },
            refine: RefineOptions {
                steps: opts.refine,
                ..Default::default()
            },
            front_share: opts.front_share,
            regional_back: true,
            drop_border_background: true,
            ..Default::default()
        },
    };
    let gmask = a.garment_mask();
    let hair: Vec<bool> = a
        .segmentation
        .labels
        .iter()
        .map(|&l| l == vision::segment::SegLabel::Hair)
        .collect();
    let pin = PhotoInput {
        photo: &a.photo,
        person_mask: &a.parse.mask,
        garment_mask: &gmask,
        hair_mask: Some(&hair),
        shape: ShapeParams::Macro(a.fit.sliders),
        pose0: &a.fit.pose,
        camera: &a.fit.camera,
        description: a.main_garment(),
    };
    // The canonical views are segmented the way the photo was.
    let colour = ColorModelSegmenter {
        normalise_chroma: a.labels_from == GarmentLabels::ChromaNormalised,
        ..Default::default()
    };
    let segmenter: &dyn vision::segment::GarmentSegmenter = if a.labels_from == GarmentLabels::Prior
    {
        &vision::segment::prior::PriorSegmenter
    } else {
        &colour
    };
    Ok(match import {
        Some(imp) => reconstruct_imported(
            models.body,
            &pin,
            imp,
            &backbone.opts.refine,
            segmenter,
            classifier,
            progress,
        )?,
        None => reconstruct(
            models.body,
            &pin,
            &backbone,
            segmenter,
            classifier,
            progress,
        )?,
    })
}

/// Writes the files of `forwardrobe parse` for `a` into `dir` (an existing folder): the
/// person mask, landmarks, fitted pose (native motion `.npz`), fit and camera JSON, garment
/// mask and description, and overlays of the fit, landmarks and garment. With `debug`, the
/// part map and segmentation pictures go there too.
pub fn write_analysis(
    models: &Models,
    a: &PhotoAnalysis,
    dir: &Path,
    debug: Option<&Path>,
) -> Result<()> {
    let save = |img: &dyn Fn(&Path) -> image::ImageResult<()>, name: &Path| {
        img(name)
            .map_err(|e| PipelineError::Invalid(format!("cannot write {}: {e}", name.display())))
    };
    let write = |name: &str, text: String| {
        let p = dir.join(name);
        std::fs::write(&p, text)
            .map_err(|e| PipelineError::Invalid(format!("cannot write {}: {e}", p.display())))
    };
    let (w, h) = (a.photo.width(), a.photo.height());
    save(&|p| a.parse.mask_image().save(p), &dir.join("mask.png"))?;
    write("landmarks.json", a.parse.to_json())?;
    let motion = body::motion::Motion::new(30.0, vec![a.fit.pose.clone()])?;
    body::motion::write_native(&motion, &dir.join("pose.npz"))?;
    let mut fit_json: serde_json::Value = serde_json::from_str(&a.fit.to_json(models.body))
        .map_err(|e| PipelineError::Invalid(format!("fit.json: {e}")))?;
    fit_json["warnings"] = serde_json::json!(a.warnings);
    let fit_json = serde_json::to_string_pretty(&fit_json)
        .map_err(|e| PipelineError::Invalid(format!("fit.json: {e}")))?;
    write("fit.json", fit_json)?;
    a.fit.camera.save(&dir.join("camera.json"))?;
    let gmask = image::GrayImage::from_raw(
        w,
        h,
        a.segmentation
            .garment_mask()
            .iter()
            .map(|&m| if m { 255 } else { 0 })
            .collect(),
    )
    .ok_or_else(|| PipelineError::Invalid("garment mask size".into()))?;
    save(&|p| gmask.save(p), &dir.join("garment_mask.png"))?;
    write(
        "garment.json",
        serde_json::to_string_pretty(&a.garments)
            .map_err(|e| PipelineError::Invalid(format!("garment.json: {e}")))?,
    )?;
    let fit_overlay = a.fit.overlay(models.body, &a.photo)?;
    save(&|p| fit_overlay.save(p), &dir.join("overlay_fit.png"))?;
    let lm = vision::landmarks::overlay::parse_overlay(&a.photo, &a.parse);
    save(&|p| lm.save(p), &dir.join("overlay_landmarks.png"))?;
    let g = garment_overlay(&a.photo, &a.segmentation);
    save(&|p| g.save(p), &dir.join("overlay_garment.png"))?;
    if let Some(d) = debug {
        std::fs::create_dir_all(d)
            .map_err(|e| PipelineError::Invalid(format!("cannot create {}: {e}", d.display())))?;
        let parts = a.parts.to_rgb_image();
        save(&|p| parts.save(p), &d.join("parts.png"))?;
        let seg = a.segmentation.to_rgb_image();
        save(&|p| seg.save(p), &d.join("segmentation.png"))?;
    }
    Ok(())
}

/// The photo with its garment pixels tinted by their label's colour.
pub fn garment_overlay(
    photo: &image::RgbImage,
    seg: &vision::segment::Segmentation,
) -> image::RgbImage {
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
