//! Writes a dataset: every subject's frames, metadata and records into a staging folder beside
//! the target ([`common::staging`]), moved into place at the end, so a failed or interrupted
//! run leaves nothing half-written.

use crate::binio::{points_bytes, sim_bytes, PointRecords};
use crate::error::{Result, SynthError};
use crate::garment::GarmentKind;
use crate::layout::*;
use crate::rng::Rng;
use crate::spec::SubjectSpec;
use crate::subject::{generate_subject, load_spec_motion, FrameImages, MakeOptions, Subject};
use std::path::{Path, PathBuf};

/// Most subjects in one set.
pub const MAX_SUBJECTS: usize = 100_000;
/// Most cameras per subject.
pub const MAX_VIEWS: usize = 64;

/// Options of a dataset.
#[derive(Debug, Clone)]
pub struct DatasetOptions {
    /// Number of subjects (> 0).
    pub subjects: usize,
    /// Seed of the set.
    pub seed: u64,
    /// Cameras per subject (> 0; view 0 is the front).
    pub views: usize,
    /// Per-subject generation options.
    pub make: MakeOptions,
    /// Garment kinds to cycle through (None: all kinds, cycled from a random start).
    pub garments: Option<Vec<GarmentKind>>,
    /// Motion for every subject (None: a random procedural motion each).
    pub motion: Option<String>,
    /// Fraction of subjects in the test split.
    pub test_fraction: f32,
}

/// The specs of a dataset's subjects (deterministic for the options).
pub fn dataset_specs(opts: &DatasetOptions) -> Vec<SubjectSpec> {
    let mut r = Rng::new(opts.seed, 0xda7a);
    let offset = r.index(GarmentKind::ALL.len());
    (0..opts.subjects)
        .map(|i| {
            let kind = match &opts.garments {
                Some(list) if !list.is_empty() => list[i % list.len()],
                _ => GarmentKind::ALL[(i + offset) % GarmentKind::ALL.len()],
            };
            SubjectSpec::random(r.seed(), Some(kind), opts.motion.as_deref(), opts.views)
        })
        .collect()
}

fn png(path: &Path, w: u32, h: u32, data: &[u8], color: image::ExtendedColorType) -> Result<()> {
    use image::ImageEncoder as _;
    let mut buf = Vec::new();
    image::codecs::png::PngEncoder::new(&mut buf)
        .write_image(data, w, h, color)
        .map_err(|e| SynthError::io(path, e))?;
    std::fs::write(path, &buf).map_err(|e| SynthError::io(path, e))
}

fn json(path: &Path, v: &impl serde::Serialize) -> Result<()> {
    let s = serde_json::to_string_pretty(v).map_err(|e| SynthError::io(path, e))?;
    std::fs::write(path, s).map_err(|e| SynthError::io(path, e))
}

fn mkdir(p: &Path) -> Result<()> {
    std::fs::create_dir_all(p).map_err(|e| SynthError::io(p, format!("cannot create folder: {e}")))
}

/// Writes one frame's images under `dir`.
pub fn write_frame(dir: &Path, size: u32, f: &FrameImages) -> Result<()> {
    let d = view_dir(dir, f.view);
    if f.frame == 0 {
        mkdir(&d)?;
    }
    png(
        &image_path(dir, f.view, "rgb", f.frame),
        size,
        size,
        &f.rgb,
        image::ExtendedColorType::Rgb8,
    )?;
    png(
        &image_path(dir, f.view, "person", f.frame),
        size,
        size,
        &f.person,
        image::ExtendedColorType::L8,
    )?;
    png(
        &image_path(dir, f.view, "garment", f.frame),
        size,
        size,
        &f.garment,
        image::ExtendedColorType::L8,
    )
}

/// Writes everything of a generated subject except its frames under `dir`.
pub fn write_subject_meta(dir: &Path, id: &str, s: &Subject, opts: &MakeOptions) -> Result<()> {
    mkdir(&dir.join("cameras"))?;
    for (v, c) in s.cameras.iter().enumerate() {
        c.save(&camera_path(dir, v))?;
    }
    let motion = body::motion::Motion::new(opts.sim.fps, s.poses.clone())?;
    body::motion::write_native(&motion, &dir.join("motion.npz"))?;
    let g = &s.garment;
    json(
        &dir.join("garment.json"),
        &GarmentFile {
            kind: g.kind,
            vertices: g.vertices.clone(),
            faces: g.faces.clone(),
            pinned: (0..g.pinned.len() as u32)
                .filter(|&i| g.pinned[i as usize])
                .collect(),
            body_vertex: g.body_vertex.clone(),
        },
    )?;
    let p = dir.join("garment_sim.bin");
    std::fs::write(&p, sim_bytes(&s.sim.garment)).map_err(|e| SynthError::io(&p, e))?;
    let sp = &s.splats;
    let recs = PointRecords {
        labels: sp.labels.clone(),
        faces: sp
            .body_points
            .iter()
            .chain(&sp.garment_points)
            .map(|q| q.face)
            .collect(),
        bary: sp
            .body_points
            .iter()
            .chain(&sp.garment_points)
            .map(|q| q.bary)
            .collect(),
        canonical: sp.canonical.clone(),
        anchor: sp.anchor.clone(),
    };
    let p = dir.join("points.bin");
    std::fs::write(&p, points_bytes(&recs)).map_err(|e| SynthError::io(&p, e))?;
    json(
        &dir.join("subject.json"),
        &SubjectMeta {
            id: id.to_string(),
            frames: s.poses.len(),
            fps: opts.sim.fps,
            size: opts.size,
            views: s.cameras.len(),
            description: s.spec.description(),
            garment: g.kind,
            garment_vertices: g.vertices.len(),
            points: sp.len(),
            input: InputView { frame: 0, view: 0 },
            spec: s.spec.clone(),
        },
    )
}

/// Checks that `out` can receive a dataset: absent or an empty folder, parent creatable.
pub fn check_output(out: &Path) -> Result<()> {
    if out.exists() {
        let empty = std::fs::read_dir(out)
            .map_err(|e| SynthError::io(out, format!("exists and is not a readable folder: {e}")))?
            .next()
            .is_none();
        if !empty {
            return Err(SynthError::io(
                out,
                "output folder exists and is not empty; choose a new one",
            ));
        }
    }
    Ok(())
}

/// Summary of a written dataset.
#[derive(Debug, Clone)]
pub struct DatasetSummary {
    /// Where it is.
    pub root: PathBuf,
    /// Subject ids with their garment kinds and motions.
    pub subjects: Vec<(String, GarmentKind, String)>,
}

/// Generates and writes a dataset to `out`; `tick` is called per simulated frame and rendered view-frame.
pub fn write_dataset(
    opts: &DatasetOptions,
    out: &Path,
    tick: &(dyn Fn() + Sync),
) -> Result<DatasetSummary> {
    crate::subject::check_range("--subjects", opts.subjects, 1, MAX_SUBJECTS)?;
    crate::subject::check_range("--views", opts.views, 1, MAX_VIEWS)?;
    opts.make.validate()?;
    check_output(out)?;
    let specs = dataset_specs(opts);
    // Fail early on a motion that does not load, before any work.
    for s in &specs {
        load_spec_motion(s, opts.make.sim.fps)?;
    }
    let staged = common::staging::StagedDir::beside(out).map_err(|e| {
        SynthError::io(
            out,
            format!("cannot create a staging folder beside it: {e}"),
        )
    })?;
    let subjects = write_into(opts, &specs, staged.path(), tick)?;
    staged.commit(false).map_err(|e| {
        SynthError::io(out, format!("cannot move the finished set into place: {e}"))
    })?;
    Ok(DatasetSummary {
        root: out.to_path_buf(),
        subjects,
    })
}

fn write_into(
    opts: &DatasetOptions,
    specs: &[SubjectSpec],
    root: &Path,
    tick: &(dyn Fn() + Sync),
) -> Result<Vec<(String, GarmentKind, String)>> {
    let mut ids = Vec::new();
    for (i, spec) in specs.iter().enumerate() {
        let id = subject_name(i);
        let dir = root.join(&id);
        mkdir(&dir)?;
        let s = generate_subject(
            spec,
            &opts.make,
            |f| write_frame(&dir, opts.make.size, &f),
            tick,
        )?;
        write_subject_meta(&dir, &id, &s, &opts.make)?;
        ids.push((id, spec.garment, spec.motion.clone()));
    }
    let names: Vec<String> = ids.iter().map(|x| x.0.clone()).collect();
    let n_test = if names.len() < 2 {
        0
    } else {
        ((names.len() as f32 * opts.test_fraction).round() as usize).clamp(1, names.len() - 1)
    };
    let split = Split {
        train: names[..names.len() - n_test].to_vec(),
        test: names[names.len() - n_test..].to_vec(),
    };
    json(&root.join("split.json"), &split)?;
    json(
        &root.join("dataset.json"),
        &DatasetMeta {
            format_version: FORMAT_VERSION,
            seed: opts.seed,
            subjects: names,
            frames: opts.make.frames,
            fps: opts.make.sim.fps,
            size: opts.make.size,
            views: opts.views,
            body_model: body::builtin::BUILTIN_ID.to_string(),
        },
    )?;
    Ok(ids)
}
