//! The paper's evaluation tables on held-out sequences (Sec. 4.1): every prediction and its
//! true frame on the same white-padded, body-centred canvas (the square around the posed
//! body's projection, from the sequence's own cameras and poses), PSNR / SSIM / LPIPS over the
//! whole canvas and over the true garment region, averaged over frames.
//!
//! Table 2 rows: the monolithic baseline (LHM's behaviour), ours without the dynamic module,
//! ours. Table 3 (`--ablation`) rows: w/o VLM-guided init (no seam closing, no skinning
//! re-query), w/o dynamic, w/o composition, w/o shading, full. "w/o shading" is the model
//! trained without the shading branch when one is given ([`EvalModels::no_shading`], the
//! paper's ablation), else the full model with its gain held at 1 at inference.

use avatar::eval::baseline::monolithic_avatar;
use avatar::imaging::Projector;
use avatar::{Animator, AnimatorOptions, Avatar, CanonicalBody, ContinuityOptions};
use body::BodyModel;
use dynamics::{Dynamics, GarmentDriver};
use render::RenderOptions;
use serde::Serialize;
use vision::describe::GarmentDescription;

use crate::data::{Sequence, TrainSet};
use crate::error::{Result, TrainError};
use crate::metrics::lpips::Lpips;
use crate::metrics::{bbox_of_points, BodyCanvas, MetricMeans, MetricRow};
use crate::trainer::subject::reconstruct_sequence;

/// One row of a table.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum EvalVariant {
    /// One layer, nearest-vertex skinning, no seam closing, no composition, no dynamics.
    Baseline,
    /// Ours without the continuity initialisation (seam closing and skinning re-query off).
    NoVlmInit,
    /// Ours without the dynamic module (LBS of the continuity-initialised garment).
    NoDynamics,
    /// Ours without the garment-body composition.
    NoComposition,
    /// Ours with the shading gain held at 1.
    NoShading,
    /// Ours.
    Full,
}

impl EvalVariant {
    /// Table 2's rows.
    pub const TABLE2: [EvalVariant; 3] = [
        EvalVariant::Baseline,
        EvalVariant::NoDynamics,
        EvalVariant::Full,
    ];
    /// Table 3's rows.
    pub const TABLE3: [EvalVariant; 5] = [
        EvalVariant::NoVlmInit,
        EvalVariant::NoDynamics,
        EvalVariant::NoComposition,
        EvalVariant::NoShading,
        EvalVariant::Full,
    ];

    /// The row key (`--json`).
    pub fn key(self) -> &'static str {
        match self {
            EvalVariant::Baseline => "baseline",
            EvalVariant::NoVlmInit => "no_vlm_init",
            EvalVariant::NoDynamics => "no_dynamics",
            EvalVariant::NoComposition => "no_composition",
            EvalVariant::NoShading => "no_shading",
            EvalVariant::Full => "full",
        }
    }

    /// The row label, as the paper words it.
    pub fn label(self) -> &'static str {
        match self {
            EvalVariant::Baseline => "Baseline (monolithic, LHM-like)",
            EvalVariant::NoVlmInit => "w/o VLM-guided init",
            EvalVariant::NoDynamics => "w/o dynamic",
            EvalVariant::NoComposition => "w/o composition",
            EvalVariant::NoShading => "w/o shading",
            EvalVariant::Full => "Ours (full)",
        }
    }

    fn uses_dynamics(self) -> bool {
        !matches!(self, EvalVariant::Baseline | EvalVariant::NoDynamics)
    }

    fn animator_options(self) -> AnimatorOptions {
        let full = AnimatorOptions::full();
        match self {
            EvalVariant::Baseline => AnimatorOptions {
                continuity: ContinuityOptions::NONE,
                composition: false,
                ..full
            },
            EvalVariant::NoVlmInit => AnimatorOptions {
                continuity: ContinuityOptions::NONE,
                ..full
            },
            EvalVariant::NoComposition => AnimatorOptions {
                composition: false,
                ..full
            },
            _ => full,
        }
    }
}

/// Options of the evaluation.
#[derive(Clone, Debug)]
pub struct EvalOptions {
    /// Gaussians of each reconstructed avatar.
    pub gaussians: usize,
    /// Target frames per sequence, sampled uniformly over the frames after the input (the
    /// paper: 10), each from every view.
    pub frames_per_sequence: usize,
    /// Side of the square canvas, pixels.
    pub canvas: usize,
    /// At most this many test sequences.
    pub max_sequences: Option<usize>,
    /// Evaluate every sequence of the set, not only its test split (for a set held out whole,
    /// e.g. generated with another seed than the training set).
    pub all_sequences: bool,
    /// Write a contact sheet per sequence and view into this folder (`<id>_view<k>.png`: one
    /// row per target frame; the truth, then each row's prediction, on the canvas). They are
    /// staged in `<folder>.partial` and moved in only when the whole evaluation succeeds.
    pub sheets: Option<std::path::PathBuf>,
}

impl Default for EvalOptions {
    fn default() -> Self {
        EvalOptions {
            gaussians: 20_000,
            frames_per_sequence: 10,
            canvas: 256,
            max_sequences: None,
            all_sequences: false,
            sheets: None,
        }
    }
}

/// The evaluated rows, in the order asked.
pub type EvalTable = Vec<(EvalVariant, MetricMeans)>;

/// The tables of one evaluation: over everything, per sequence and per camera view.
#[derive(Clone, Debug)]
pub struct EvalReport {
    /// Means over every evaluated frame and view.
    pub table: EvalTable,
    /// Means over each sequence's frames, by sequence id, in evaluation order.
    pub sequences: Vec<(String, EvalTable)>,
    /// Means over each camera view (index 0: the input camera), over every sequence that has
    /// that view.
    pub views: Vec<EvalTable>,
}

fn finish(variants: &[EvalVariant], rows: Vec<MetricRow>) -> EvalTable {
    variants
        .iter()
        .zip(rows)
        .map(|(v, r)| (*v, r.means()))
        .collect()
}

/// A contact sheet being filled: `cols x rows` cells of `side x side` RGB pixels.
struct Sheet {
    img: image::RgbImage,
    side: usize,
}

impl Sheet {
    fn new(cols: usize, rows: usize, side: usize) -> Sheet {
        let (w, h) = ((cols * side) as u32, (rows * side) as u32);
        Sheet {
            img: image::RgbImage::from_pixel(w, h, image::Rgb([255, 255, 255])),
            side,
        }
    }

    /// Puts a `side x side` interleaved RGB image in `[0, 1]` into cell (`col`, `row`).
    fn put(&mut self, col: usize, row: usize, rgb: &[f32]) {
        let s = self.side;
        for (p, c) in rgb.chunks_exact(3).enumerate().take(s * s) {
            let (x, y) = ((col * s + p % s) as u32, (row * s + p / s) as u32);
            let q = [c[0], c[1], c[2]].map(|v| (v.clamp(0.0, 1.0) * 255.0).round() as u8);
            self.img.put_pixel(x, y, image::Rgb(q));
        }
    }

    fn save(&self, path: &std::path::Path) -> Result<()> {
        self.img.save(path).map_err(|e| TrainError::Io {
            path: path.to_path_buf(),
            source: std::io::Error::other(e.to_string()),
        })
    }
}

/// Where the contact sheets are written while the evaluation runs: a sibling `<dir>.partial`
/// folder, moved into `dir` only when every sequence has been evaluated and removed when the
/// evaluation fails (so a failed run leaves no sheets behind).
struct SheetStaging {
    dir: std::path::PathBuf,
    staging: std::path::PathBuf,
    done: bool,
}

impl SheetStaging {
    fn new(dir: &std::path::Path) -> Result<SheetStaging> {
        let staging = std::path::PathBuf::from(format!("{}.partial", dir.display()));
        let io = |source| TrainError::Io {
            path: staging.clone(),
            source,
        };
        if staging.exists() {
            std::fs::remove_dir_all(&staging).map_err(io)?;
        }
        std::fs::create_dir_all(&staging).map_err(io)?;
        Ok(SheetStaging {
            dir: dir.to_path_buf(),
            staging,
            done: false,
        })
    }

    /// Moves every staged sheet into the final folder (created if needed).
    fn commit(mut self) -> Result<()> {
        let io = |path: &std::path::Path| {
            let path = path.to_path_buf();
            move |source| TrainError::Io { path, source }
        };
        std::fs::create_dir_all(&self.dir).map_err(io(&self.dir))?;
        for entry in std::fs::read_dir(&self.staging).map_err(io(&self.staging))? {
            let from = entry.map_err(io(&self.staging))?.path();
            if let Some(name) = from.file_name() {
                let to = self.dir.join(name);
                std::fs::rename(&from, &to).map_err(io(&to))?;
            }
        }
        std::fs::remove_dir_all(&self.staging).map_err(io(&self.staging))?;
        self.done = true;
        Ok(())
    }
}

impl Drop for SheetStaging {
    fn drop(&mut self) {
        if !self.done {
            let _ = std::fs::remove_dir_all(&self.staging);
        }
    }
}

fn new_rows(variants: &[EvalVariant]) -> Vec<MetricRow> {
    variants.iter().map(|v| MetricRow::new(v.label())).collect()
}

/// Target frames of a sequence: `n` frames spread uniformly over those after the input frame.
pub fn target_frames(seq: &Sequence, n: usize) -> Vec<usize> {
    let f0 = seq.input.0;
    let rest: Vec<usize> = (0..seq.frames).filter(|&k| k != f0).collect();
    if rest.is_empty() || n == 0 {
        return Vec::new();
    }
    let n = n.min(rest.len());
    (0..n).map(|i| rest[i * rest.len() / n]).collect()
}

/// The dynamic-module checkpoints an evaluation uses.
#[derive(Clone, Copy, Debug, Default)]
pub struct EvalModels<'a> {
    /// The full model (every row but the baseline and "w/o dynamic" needs it).
    pub full: Option<&'a Dynamics>,
    /// A model trained without the shading branch (`forwardrobe train --no-shading`) for the
    /// "w/o shading" row; without it that row is the full model with its gain held at 1.
    pub no_shading: Option<&'a Dynamics>,
}

/// The animator and the dynamic module's inputs of one variant of one avatar.
struct VariantRig<'m, 'd> {
    anim: Animator<'m>,
    /// The module attached to `anim` (its gain held at 1 for the "w/o shading" row).
    module: Option<GarmentDriver<'d>>,
}

fn rig<'m, 'd>(
    model: &'m BodyModel,
    body: &CanonicalBody,
    avatar: &Avatar,
    description: &GarmentDescription,
    v: EvalVariant,
    models: EvalModels<'d>,
) -> Result<VariantRig<'m, 'd>> {
    let mut anim = if v == EvalVariant::Baseline {
        Animator::new(
            model,
            &monolithic_avatar(body, avatar)?,
            &v.animator_options(),
        )?
    } else {
        Animator::new(model, avatar, &v.animator_options())?
    };
    let chosen = match (v, models.no_shading) {
        (EvalVariant::NoShading, Some(d)) => Some((d, false)),
        _ => models.full.map(|d| (d, v == EvalVariant::NoShading)),
    };
    let module = match (v.uses_dynamics(), chosen) {
        (true, Some((d, hold_gain))) => {
            let driver = GarmentDriver::attach(d, &mut anim, description)?;
            Some(if hold_gain {
                driver.holding_gain()
            } else {
                driver
            })
        }
        (true, None) => {
            return Err(TrainError::Invalid(format!(
                "the row {:?} needs a dynamic-module checkpoint (--model)",
                v.label()
            )))
        }
        _ => None,
    };
    Ok(VariantRig { anim, module })
}

/// The true frame composited onto white by its person mask (the canvas's padding colour).
fn on_white(rgb: &[f32], person: &[f32]) -> Vec<f32> {
    rgb.chunks(3)
        .zip(person)
        .flat_map(|(c, &m)| {
            let m = m.clamp(0.0, 1.0);
            [0, 1, 2].map(|k| c[k] * m + (1.0 - m))
        })
        .collect()
}

/// Evaluates `variants` on the test split of `set` (every sequence with
/// [`EvalOptions::all_sequences`]); `progress` hears what runs.
pub fn evaluate(
    model: &BodyModel,
    set: &TrainSet,
    models: EvalModels,
    variants: &[EvalVariant],
    lpips: Option<&Lpips>,
    opts: &EvalOptions,
    progress: &dyn Fn(&str),
) -> Result<EvalReport> {
    let mut seqs = if opts.all_sequences {
        set.sequences.iter().collect()
    } else {
        set.test()
    };
    if let Some(m) = opts.max_sequences {
        seqs.truncate(m);
    }
    if seqs.is_empty() {
        return Err(TrainError::Data {
            path: set.root.clone(),
            msg: if opts.all_sequences {
                "the set holds no sequences".into()
            } else {
                "the test split holds no sequences".into()
            },
        });
    }
    let staging = match &opts.sheets {
        Some(dir) => Some(SheetStaging::new(dir)?),
        None => None,
    };
    let mut rows = new_rows(variants);
    let mut sequences = Vec::with_capacity(seqs.len());
    let mut view_rows: Vec<Vec<MetricRow>> = Vec::new();
    let white = RenderOptions {
        background: [1.0; 3],
        ..Default::default()
    };
    for (si, seq) in seqs.iter().enumerate() {
        progress(&format!(
            "{} ({}/{}): reconstructing from its input frame",
            seq.id,
            si + 1,
            seqs.len()
        ));
        let avatar = reconstruct_sequence(model, seq, opts.gaussians)?;
        let body = CanonicalBody::new(model, &avatar.shape.to_params())?;
        let rigs: Vec<VariantRig> = variants
            .iter()
            .map(|&v| rig(model, &body, &avatar, &seq.description, v, models))
            .collect::<Result<_>>()?;
        let true_body = CanonicalBody::new(model, &seq.shape)?;
        let mut seq_rows = new_rows(variants);
        while view_rows.len() < seq.num_views() {
            view_rows.push(new_rows(variants));
        }
        let frames = target_frames(seq, opts.frames_per_sequence);
        let mut sheets: Vec<Sheet> = match &opts.sheets {
            Some(_) => (0..seq.num_views())
                .map(|_| Sheet::new(variants.len() + 1, frames.len(), opts.canvas))
                .collect(),
            None => Vec::new(),
        };
        for (row_k, &k) in frames.iter().enumerate() {
            let pose = &seq.poses[k];
            // Each row's posed avatar at this frame (the same for every view).
            let clouds: Vec<render::GaussianCloud> = rigs
                .iter()
                .map(|r| {
                    let res = match &r.module {
                        Some(d) => Some(d.residual(&seq.poses, k, seq.fps)?),
                        None => None,
                    };
                    Ok(r.anim.frame(pose, res.as_ref())?)
                })
                .collect::<Result<_>>()?;
            let mesh = true_body.posed_mesh(&true_body.transforms_to(pose)?)?;
            let views = view_rows.iter_mut().take(seq.num_views()).enumerate();
            for (view, rows_of_view) in views {
                let cam = seq.camera(view, k)?;
                let (w, h) = (cam.width as usize, cam.height as usize);
                let proj = Projector::new(cam);
                let pts: Vec<[f32; 2]> = mesh
                    .iter()
                    .filter_map(|&p| proj.project(p).map(|q| [q[0], q[1]]))
                    .collect();
                let bbox = bbox_of_points(&pts).ok_or_else(|| {
                    TrainError::Invalid(format!("{}: frame {k}: the body is not in view", seq.id))
                })?;
                let canvas = BodyCanvas::new(bbox, opts.canvas)?;
                let truth = seq.load_frame(view, k)?;
                let gt = canvas.apply(&on_white(&truth.rgb, &truth.person), w, h, 3);
                if let Some(sh) = sheets.get_mut(view) {
                    sh.put(0, row_k, &gt);
                }
                let gmask: Option<Vec<bool>> = truth.garment.as_ref().map(|g| {
                    let b: Vec<bool> = g.iter().map(|&x| x > 0.5).collect();
                    canvas.apply_mask(&b, w, h)
                });
                for (i, cloud) in clouds.iter().enumerate() {
                    let out = render::render(cloud, cam, &white)?;
                    let pred = canvas.apply(&out.rgb.data, w, h, 3);
                    if let Some(sh) = sheets.get_mut(view) {
                        sh.put(i + 1, row_k, &pred);
                    }
                    let m = rows[i].push_frame(&pred, &gt, opts.canvas, gmask.as_deref(), lpips)?;
                    seq_rows[i].push(&m);
                    rows_of_view[i].push(&m);
                }
            }
        }
        if let Some(st) = &staging {
            for (view, sh) in sheets.iter().enumerate() {
                sh.save(&st.staging.join(format!("{}_view{view}.png", seq.id)))?;
            }
        }
        sequences.push((seq.id.clone(), finish(variants, seq_rows)));
    }
    if let Some(st) = staging {
        st.commit()?;
    }
    Ok(EvalReport {
        table: finish(variants, rows),
        sequences,
        views: view_rows.into_iter().map(|r| finish(variants, r)).collect(),
    })
}
