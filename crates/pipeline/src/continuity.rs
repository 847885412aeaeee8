//! The continuity evaluation on synthetic subjects (`forwardrobe eval continuity`, and the
//! demo's small run): skirt and dress subjects under procedural motions, an avatar from each
//! frame-0 photo on the true fit (true shape, pose, camera and masks, so the continuity effect
//! is isolated from fitting errors), animated with the baseline and each ablation, compared
//! with the true frames ([`avatar::eval::continuity`]).

use crate::{Models, PipelineError, Result};
use avatar::eval::continuity::{
    evaluate, Case, ContinuityEvalOptions, Row, Table, TruthFrame, Variant,
};
use body::ShapeParams;
use synth::{GarmentKind, MakeOptions};
use vision::describe::GarmentDescription;

/// What the evaluation runs on.
#[derive(Debug, Clone, PartialEq)]
pub struct ContinuitySettings {
    /// Number of subjects (cycling skirt and dress, then the motions).
    pub subjects: usize,
    /// Frames per subject (at least 2).
    pub frames: usize,
    /// Image size in pixels (at least 32).
    pub size: u32,
    /// Gaussians per avatar.
    pub gaussians: usize,
    /// First subject seed.
    pub seed: u64,
    /// Procedural motion names.
    pub motions: Vec<String>,
}

impl ContinuitySettings {
    /// Refuses settings that cannot run, before any work.
    pub fn validate(&self) -> Result<()> {
        if self.subjects == 0 || self.frames < 2 || self.size < 32 || self.gaussians == 0 {
            return Err(PipelineError::Invalid(
                "need --subjects >= 1, --frames >= 2, --size >= 32 and --gaussians >= 1".into(),
            ));
        }
        avatar::check_gaussian_count(self.gaussians, "--gaussians")?;
        if self.motions.is_empty() {
            return Err(PipelineError::Invalid("--motions: no motion named".into()));
        }
        for m in &self.motions {
            body::motion::resolve_motion(m, 30.0)
                .map_err(|e| PipelineError::Invalid(format!("--motions: {m:?}: {e}")))?;
        }
        Ok(())
    }
}

/// The description the synthetic truth gives a subject in `kind`.
fn description(kind: GarmentKind, spec: &synth::SubjectSpec) -> GarmentDescription {
    let d = spec.description();
    let cat = match kind {
        GarmentKind::Dress => "dress",
        _ => "skirt",
    };
    GarmentDescription {
        category: cat.into(),
        skirt_like: true,
        colour: d.colour.clone(),
        colour_rgb: d
            .colour_rgb
            .map(|v| (v.clamp(0.0, 1.0) * 255.0).round() as u8),
        texture: "solid".into(),
        material: d.material.clone(),
        length: Some(d.length.clone()),
        source: "synthetic truth".into(),
    }
}

/// Builds case `i` of `s`.
pub fn make_case(i: usize, s: &ContinuitySettings) -> Result<Case> {
    let kinds = [GarmentKind::Skirt, GarmentKind::Dress];
    let kind = kinds[i % 2];
    let motion = &s.motions[(i / 2) % s.motions.len()];
    let seed = s.seed + i as u64;
    let what = || format!("synthetic subject {seed} ({kind:?}, {motion})");
    let (subj, frames) = synth::make_subject(
        seed,
        Some(kind),
        Some(motion),
        &MakeOptions {
            frames: s.frames,
            size: s.size,
            ramp: 6,
            ..Default::default()
        },
    )
    .map_err(|e| PipelineError::Invalid(format!("{}: {e}", what())))?;
    let f0 = frames
        .iter()
        .find(|f| f.view == 0 && f.frame == 0)
        .ok_or_else(|| PipelineError::Invalid(format!("{}: no frames", what())))?;
    let photo = image::RgbImage::from_raw(s.size, s.size, f0.rgb.clone())
        .ok_or_else(|| PipelineError::Invalid(format!("{}: photo size", what())))?;
    let truth = (0..subj.cameras.len())
        .map(|v| {
            frames
                .iter()
                .filter(|f| f.view == v)
                .map(|f| TruthFrame {
                    rgb: f.rgb.iter().map(|&x| x as f32 / 255.0).collect(),
                    garment: f.garment.iter().map(|&x| x > 127).collect(),
                })
                .collect()
        })
        .collect();
    Ok(Case {
        label: format!("{kind:?}/{motion}/seed {seed}").to_lowercase(),
        motion: motion.clone(),
        photo,
        person_mask: f0.person.iter().map(|&v| v as f32 / 255.0).collect(),
        garment_mask: f0.garment.iter().map(|&v| v as f32 / 255.0).collect(),
        shape: ShapeParams::Macro(subj.spec.macro_sliders()),
        poses: subj.poses.clone(),
        cameras: subj.cameras.clone(),
        truth,
        background: synth::subject::BACKGROUND,
        description: description(kind, &subj.spec),
    })
}

/// The cases of `s`, made in parallel.
pub fn make_cases(s: &ContinuitySettings) -> Result<Vec<Case>> {
    use rayon::prelude::*;
    (0..s.subjects)
        .into_par_iter()
        .map(|i| make_case(i, s))
        .collect()
}

/// Runs the evaluation; `frame` hears every rendered frame (case, variant, view, frame, rgb,
/// garment mask) for debug strips.
pub fn run_continuity(
    models: &Models,
    s: &ContinuitySettings,
    progress: &dyn Fn(&str),
    frame: &mut avatar::eval::continuity::FrameSink,
) -> Result<(Vec<Case>, Table)> {
    s.validate()?;
    progress(&format!("generating {} synthetic subjects", s.subjects));
    let cases = make_cases(s)?;
    let opts = ContinuityEvalOptions {
        gaussians: s.gaussians,
        ..Default::default()
    };
    let table = evaluate(models.body, &cases, &opts, progress, frame)?;
    Ok((cases, table))
}

/// The table as JSON: per motion an object of rows by variant name, and the rows over all
/// subjects and motions at the top level.
pub fn table_json(table: &Table) -> serde_json::Value {
    let row = |r: &Row| serde_json::to_value(r).unwrap_or(serde_json::Value::Null);
    let mut out = serde_json::Map::new();
    for (m, rows) in table {
        let mut o = serde_json::Map::new();
        for (v, r) in rows {
            o.insert(v.name().into(), row(r));
        }
        out.insert(m.clone(), serde_json::Value::Object(o));
    }
    if let Some((_, rows)) = table.iter().find(|(m, _)| m == "all") {
        for (v, r) in rows {
            out.insert(v.name().into(), row(r));
        }
    }
    serde_json::Value::Object(out)
}

/// Whether `v` is one of the rows the debug strips show.
pub fn shown_in_strips(v: Variant) -> bool {
    matches!(v, Variant::Baseline | Variant::Full)
}
