//! The synthetic layout (`forwardrobe synth`, README "Synthetic data"), read through
//! [`synth::dataset`] and turned into [`Sequence`]s: macro-slider shape, the subject's cameras
//! and motion, and τ in the vision crate's vocabulary.

use super::check::from_synth;
use super::sequence::{Sequence, Source, ViewCameras};
use body::ShapeParams;
use rayon::prelude::*;
use std::path::Path;
use synth::dataset::{Dataset, Subject};
use synth::layout::Split;
use synth::texture::TextureKind;
use synth::GarmentKind;
use vision::describe::GarmentDescription;

/// The file that marks a synthetic set.
pub const DATASET_JSON: &str = "dataset.json";

/// τ of a synthetic subject in the vision crate's vocabulary: the texture names map to
/// `striped` / `checked` / `dotted` / `patterned`, lengths outside the vision list map to the
/// nearest (`full` trousers to `ankle`, `short` shorts to `mini`, tops to none), colours to 8-bit.
pub fn description_of(d: &synth::GarmentDescription) -> GarmentDescription {
    let texture = match d.texture {
        TextureKind::Solid => "solid",
        TextureKind::Stripes => "striped",
        TextureKind::Checks => "checked",
        TextureKind::Dots => "dotted",
        TextureKind::Noise => "patterned",
    };
    let length = match (d.category, d.length.as_str()) {
        (GarmentKind::Top, _) => None,
        (_, "full") => Some("ankle".to_string()),
        (_, "short") => Some("mini".to_string()),
        (_, l) => Some(l.to_string()),
    };
    GarmentDescription {
        category: d.category.name().into(),
        skirt_like: d.skirt_like,
        colour: d.colour.clone(),
        colour_rgb: d
            .colour_rgb
            .map(|v| (v.clamp(0.0, 1.0) * 255.0).round() as u8),
        texture: texture.into(),
        material: d.material.clone(),
        length,
        source: "synthetic truth".into(),
    }
}

/// A synthetic subject as a sequence (not yet verified).
pub fn sequence_of(id: &str, subject: Subject) -> Sequence {
    Sequence {
        id: id.to_string(),
        root: subject.dir.clone(),
        frames: subject.meta.frames,
        fps: subject.meta.fps,
        views: subject
            .cameras
            .iter()
            .cloned()
            .map(ViewCameras::Fixed)
            .collect(),
        poses: subject.motion.poses.clone(),
        shape: ShapeParams::Macro(subject.meta.spec.macro_sliders()),
        description: description_of(&subject.meta.description),
        input: (subject.meta.input.frame, subject.meta.input.view),
        source: Source::Synthetic(Box::new(subject)),
    }
}

/// Opens the synthetic set in `root`: every subject opened and verified, and its split.
pub(crate) fn open_synthetic(root: &Path) -> crate::Result<(Vec<Sequence>, Split)> {
    let ds = Dataset::open(root).map_err(|e| from_synth(e, &root.join(DATASET_JSON)))?;
    let sequences = ds
        .meta
        .subjects
        .par_iter()
        .map(|id| {
            let dir = common::files::inside(root, id)
                .map_err(|m| crate::data::check::data_err(root.join(DATASET_JSON), m))?;
            let s = Subject::open(&dir).map_err(|e| from_synth(e, &dir.join("subject.json")))?;
            let seq = sequence_of(id, s);
            seq.verify()?;
            Ok(seq)
        })
        .collect::<crate::Result<Vec<_>>>()?;
    Ok((sequences, ds.split))
}
