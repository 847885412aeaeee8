//! Training the Garment Dynamic Module: images rendered by the project's rasterizer, image
//! losses and their gradients, the chain back to the residuals (`avatar::animate::backward`),
//! through the module's per-Gaussian networks in plain Rust, and a surrogate loss that feeds
//! the gradients of the condition vectors and of every parameter into burn ([`step`]). Single reference frame as input (the
//! avatar is reconstructed from each sequence's input photo), every other frame and view a
//! target, as in the paper. Seeded: the sample order comes from a SplitMix64 stream and the
//! weights from the module's own seeded initialisation.

pub mod overrides;
pub mod step;
pub mod subject;

use std::path::{Path, PathBuf};

use avatar::AnimatorOptions;
use body::BodyModel;
use burn::module::Module;
use burn::optim::{AdamConfig, GradientsParams, ModuleOptimizer, OptimizerRecord};
use burn::tensor::{Device, Tensor};
use common::SplitMix64;
use dynamics::{DynamicsConfig, GarmentDynamics};
use serde::{Deserialize, Serialize};

use crate::data::{Sequence, TrainSet};
use crate::error::{Result, TrainError};
use crate::loss::chamfer::ChamferParams;
use crate::loss::image::ImageLossWeights;
use crate::loss::regular::RegularWeights;
use crate::loss::shading::ShadingParams;
use step::{sample_loss, StepReport, Target};
use subject::PreparedSubject;

/// Background of the synthetic frames (the real layout's frames are matted onto the same).
pub const BACKGROUND: [f32; 3] = synth::subject::BACKGROUND;

/// Training options: one type for the command line (clap), the `--options` JSON and the
/// `.train.json` beside each checkpoint (serde), so a resumed run continues identically. The
/// defaults are written once, in [`Default`]; the flags read them from there. The loss weights
/// have no flags of their own: they are set through a JSON file of overrides.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq, clap::Args)]
pub struct TrainOptions {
    /// Iterations in all (a resumed run continues up to this count).
    #[arg(long, default_value_t = TrainOptions::default().iterations)]
    pub iterations: usize,
    /// Adam learning rate (at the start of the run).
    #[arg(long, default_value_t = TrainOptions::default().lr)]
    pub lr: f64,
    /// Samples per Adam step: their losses are averaged before one backward (1: one sample
    /// per step, what runs saved before it existed used).
    #[serde(default = "one_sample")]
    #[arg(long, default_value_t = TrainOptions::default().batch)]
    pub batch: usize,
    /// Seed of the sample order and of the module's initialisation.
    #[arg(long, default_value_t = TrainOptions::default().seed)]
    pub seed: u64,
    /// Gaussians of each reconstructed avatar.
    #[arg(long, default_value_t = TrainOptions::default().gaussians)]
    pub gaussians: usize,
    /// At most this many training sequences (all when not given).
    #[arg(long)]
    pub max_subjects: Option<usize>,
    /// Image-space loss weights.
    #[arg(skip = TrainOptions::default().image)]
    pub image: ImageLossWeights,
    /// Residual regulariser weights.
    #[arg(skip = TrainOptions::default().regular)]
    pub regular: RegularWeights,
    /// Shading pseudo-target parameters.
    #[arg(skip = TrainOptions::default().shading)]
    pub shading: ShadingParams,
    /// Weight of the shading (darken-only) loss.
    #[arg(long, default_value_t = TrainOptions::default().shading_weight)]
    pub shading_weight: f32,
    /// The silhouette chamfer of the projected garment centres (0 weights: off).
    #[serde(default = "chamfer_off")]
    #[arg(skip = TrainOptions::default().chamfer)]
    pub chamfer: ChamferParams,
    /// Save a checkpoint every this many iterations (0: only at the end).
    #[arg(long, default_value_t = TrainOptions::default().checkpoint_every)]
    pub checkpoint_every: usize,
    /// Train the skinning adapter F_skin (Eq. 14) through the centres' gradient.
    #[serde(default = "default_true")]
    #[arg(skip = TrainOptions::default().train_skin)]
    pub train_skin: bool,
}

fn default_true() -> bool {
    true
}

fn one_sample() -> usize {
    1
}

/// What a run saved before the chamfer existed trained with.
fn chamfer_off() -> ChamferParams {
    ChamferParams {
        outside: 0.0,
        uncovered: 0.0,
        ..ChamferParams::default()
    }
}

/// Most training iterations one run may ask for.
pub const MAX_ITERATIONS: usize = 10_000_000;
/// Largest batch (samples a step).
pub const MAX_BATCH: usize = 1024;

impl TrainOptions {
    /// Refuses values out of their stated ranges before any data is read: iterations
    /// 1..=10,000,000, batch 1..=1024, a finite positive learning rate.
    pub fn validate(&self) -> Result<()> {
        if !(1..=MAX_ITERATIONS).contains(&self.iterations) {
            return Err(TrainError::Invalid(format!(
                "--iterations is {}; expected 1..={MAX_ITERATIONS}",
                self.iterations
            )));
        }
        if !(1..=MAX_BATCH).contains(&self.batch) {
            return Err(TrainError::Invalid(format!(
                "--batch is {}; expected 1..={MAX_BATCH}",
                self.batch
            )));
        }
        if !(self.lr.is_finite() && self.lr > 0.0) {
            return Err(TrainError::Invalid(format!(
                "--lr is {}; expected a finite rate above 0",
                self.lr
            )));
        }
        Ok(())
    }
}

impl Default for TrainOptions {
    /// The weights the shipped checkpoint was trained with, chosen on held-out sets (see
    /// BENCHMARKS.md, "Dynamic module"): a full-image L1 of 10 (at 0.5 the garment terms, which
    /// are normalised by far fewer pixels, outweighed a background pixel ~70 to 1 and the
    /// module traded full-canvas accuracy for the garment region) and a full-image MSE of 20
    /// (what PSNR measures: without it the full canvas fell below the baseline's on avatars
    /// without stray Gaussians), garment L1 2, silhouette 4, shading 0.1 with its 8 px band of
    /// true background and body around the true garment, the silhouette chamfer at 300, a
    /// constant learning rate, and 3000 one-sample iterations (1500 were worse in the garment
    /// region and twice as seed-dependent; two samples per step for 1500 steps were in
    /// between).
    fn default() -> Self {
        TrainOptions {
            iterations: 3000,
            lr: 1e-3,
            batch: 1,
            seed: 1,
            gaussians: 20_000,
            max_subjects: None,
            image: ImageLossWeights {
                l1: 10.0,
                l2: 20.0,
                garment_l1: 2.0,
                silhouette: 4.0,
                ..ImageLossWeights::default()
            },
            regular: RegularWeights::default(),
            shading: ShadingParams::default(),
            shading_weight: 0.1,
            chamfer: ChamferParams::default(),
            checkpoint_every: 250,
            train_skin: true,
        }
    }
}

/// What a checkpoint's sidecar (`<ckpt>.train.json`) records for resuming.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct TrainState {
    /// Iterations done.
    pub iteration: usize,
    /// Samples drawn so far (the sample stream is replayed to this point on resume).
    pub samples_drawn: u64,
    /// The options of the run.
    pub options: TrainOptions,
    /// The dataset it trained on.
    pub data: PathBuf,
    /// Mean losses per logged block of iterations: (iteration, image, shading, regular).
    pub history: Vec<(usize, f64, f64, f64)>,
}

/// Paths of a checkpoint's sidecars: the training state, the optimizer state, and the module
/// in burn's own record format (which keeps the parameter ids the optimizer state refers to).
pub fn sidecars(ckpt: &Path) -> (PathBuf, PathBuf, PathBuf) {
    let s = ckpt.as_os_str().to_string_lossy();
    (
        PathBuf::from(format!("{s}.train.json")),
        PathBuf::from(format!("{s}.optim")),
        PathBuf::from(format!("{s}.module")),
    )
}

/// A training run in memory.
pub struct Trainer<'m> {
    /// The module's architecture.
    pub config: DynamicsConfig,
    /// The options.
    pub options: TrainOptions,
    device: Device,
    model: Option<GarmentDynamics>,
    optim: ModuleOptimizer,
    sequences: Vec<Sequence>,
    subjects: Vec<PreparedSubject<'m>>,
    rng: SplitMix64,
    samples_drawn: u64,
    /// Iterations done.
    pub iteration: usize,
    history: Vec<(usize, f64, f64, f64)>,
    data: PathBuf,
}

impl<'m> Trainer<'m> {
    /// The learning rate of every step (constant; a cosine decay and tail averaging of the
    /// weights were measured and dropped, BENCHMARKS "Dynamic module").
    pub fn learning_rate(&self) -> f64 {
        self.options.lr
    }

    /// A new run on the training split of `set`; `progress` hears what is being prepared.
    pub fn new(
        model: &'m BodyModel,
        set: &TrainSet,
        config: DynamicsConfig,
        options: TrainOptions,
        progress: &dyn Fn(&str),
    ) -> Result<Trainer<'m>> {
        config.validate()?;
        options.validate()?;
        let device = Device::flex().autodiff();
        let net = GarmentDynamics::new(&config, options.seed, &device)?;
        Self::with_module(model, set, config, options, net, progress)
    }

    fn with_module(
        model: &'m BodyModel,
        set: &TrainSet,
        config: DynamicsConfig,
        options: TrainOptions,
        net: GarmentDynamics,
        progress: &dyn Fn(&str),
    ) -> Result<Trainer<'m>> {
        let mut seqs: Vec<Sequence> = set.train().into_iter().cloned().collect();
        if let Some(m) = options.max_subjects {
            seqs.truncate(m);
        }
        if seqs.is_empty() {
            return Err(TrainError::Data {
                path: set.root.clone(),
                msg: "the training split holds no sequences".into(),
            });
        }
        let mut subjects = Vec::new();
        for (i, s) in seqs.iter().enumerate() {
            progress(&format!(
                "reconstructing {} ({}/{}) from its input frame",
                s.id,
                i + 1,
                seqs.len()
            ));
            subjects.push(PreparedSubject::new(
                model,
                i,
                s,
                options.gaussians,
                &AnimatorOptions::full(),
            )?);
        }
        Ok(Trainer {
            device: Device::flex().autodiff(),
            model: Some(net),
            optim: AdamConfig::new().init(),
            rng: SplitMix64::scrambled(options.seed ^ 0x005e_ed0f_7a1e),
            samples_drawn: 0,
            iteration: 0,
            history: Vec::new(),
            data: set.root.clone(),
            config,
            options,
            sequences: seqs,
            subjects,
        })
    }

    /// Continues the run saved at `ckpt` (module, optimizer state, sample stream, options).
    /// `iterations` raises the total when given.
    pub fn resume(
        model: &'m BodyModel,
        set: &TrainSet,
        ckpt: &Path,
        iterations: Option<usize>,
        progress: &dyn Fn(&str),
    ) -> Result<Trainer<'m>> {
        let (state_path, optim_path, module_path) = sidecars(ckpt);
        let text = std::fs::read_to_string(&state_path).map_err(|source| TrainError::Io {
            path: state_path.clone(),
            source,
        })?;
        let state: TrainState = serde_json::from_str(&text).map_err(|e| TrainError::Data {
            path: state_path.clone(),
            msg: format!("not a training state: {e}"),
        })?;
        let device = Device::flex().autodiff();
        let (_, config) = dynamics::checkpoint::load_module(ckpt, &device)?;
        let net = GarmentDynamics::new(&config, 0, &device)?
            .try_load_file(&module_path)
            .map_err(|e| TrainError::Weights {
                path: module_path.clone(),
                msg: format!("could not read the module record: {e:?}"),
            })?;
        let mut options = state.options.clone();
        if let Some(n) = iterations {
            options.iterations = n;
        }
        let mut t = Self::with_module(model, set, config, options, net, progress)?;
        let record = OptimizerRecord::load(&optim_path).map_err(|e| TrainError::Weights {
            path: optim_path.clone(),
            msg: format!("could not read the optimizer state: {e:?}"),
        })?;
        t.optim = AdamConfig::new().init().load_record(record);
        for _ in 0..state.samples_drawn {
            t.rng.next_u64();
        }
        t.samples_drawn = state.samples_drawn;
        t.iteration = state.iteration;
        t.history = state.history;
        Ok(t)
    }

    /// The sequences trained on (the training split, truncated to `max_subjects`).
    pub fn sequences(&self) -> &[Sequence] {
        &self.sequences
    }

    /// The prepared subjects (same order as [`Trainer::sequences`]).
    pub fn subjects(&self) -> &[PreparedSubject<'m>] {
        &self.subjects
    }

    /// The module being trained.
    pub fn module(&self) -> &GarmentDynamics {
        self.model
            .as_ref()
            .expect("the module is only taken during a step")
    }

    fn draw(&mut self, n: usize) -> usize {
        self.samples_drawn += 1;
        (self.rng.next_u64() % n.max(1) as u64) as usize
    }

    /// One iteration: draws `batch` (subject, target frame, view) samples, computes every loss
    /// of each, averages them and takes one Adam step. The report is the samples' mean.
    pub fn step(&mut self) -> Result<StepReport> {
        let net = self
            .model
            .take()
            .expect("the module is present between steps");
        let batch = self.options.batch.max(1);
        let mut losses = Vec::with_capacity(batch);
        let mut reports = Vec::with_capacity(batch);
        for _ in 0..batch {
            match self.sample(&net) {
                Ok((loss, report)) => {
                    losses.push(loss);
                    reports.push(report);
                }
                Err(e) => {
                    self.model = Some(net);
                    return Err(e);
                }
            }
        }
        let loss = match losses.len() {
            1 => losses.remove(0),
            n => Tensor::cat(losses, 0).sum().div_scalar(n as f32),
        };
        let grads = loss.backward();
        let gp = GradientsParams::from_grads(grads, &net);
        let net = self.optim.step(self.learning_rate(), net, gp);
        self.iteration += 1;
        self.model = Some(net);
        Ok(StepReport::mean(reports))
    }

    /// Draws one (subject, target frame, view) sample and returns its loss and report.
    fn sample(&mut self, net: &GarmentDynamics) -> Result<(Tensor<1>, StepReport)> {
        let si = self.draw(self.subjects.len());
        let targets = self.sequences[si].targets();
        if targets.is_empty() {
            return Err(TrainError::Data {
                path: self.sequences[si].root.clone(),
                msg: "the sequence has no target frames besides its input".into(),
            });
        }
        let (frame, view) = targets[self.draw(targets.len())];
        let seq = &self.sequences[si];
        let data = seq.load_frame(view, frame)?;
        let camera = seq.camera(view, frame)?;
        sample_loss(
            net,
            &mut self.subjects[si],
            &seq.poses,
            frame,
            seq.fps,
            &Target {
                frame: &data,
                camera,
                background: BACKGROUND,
            },
            &self.options,
            &self.config,
            &self.device,
        )
    }

    /// Records a block's mean losses in the history saved with the checkpoint.
    pub fn log(&mut self, image: f64, shading: f64, regular: f64) {
        self.history.push((self.iteration, image, shading, regular));
    }

    /// Saves the module to `path` (the checkpoint `animate` and `eval` read) and, beside it,
    /// the optimizer state and the training state for [`Trainer::resume`].
    pub fn save(&self, path: &Path) -> Result<()> {
        dynamics::checkpoint::save_module(self.module(), &self.config, path)?;
        let (state_path, optim_path, module_path) = sidecars(path);
        self.module()
            .clone()
            .save_file(&module_path)
            .map_err(|e| TrainError::Weights {
                path: module_path.clone(),
                msg: format!("could not write the module record: {e:?}"),
            })?;
        let state = TrainState {
            iteration: self.iteration,
            samples_drawn: self.samples_drawn,
            options: self.options.clone(),
            data: self.data.clone(),
            history: self.history.clone(),
        };
        let text = serde_json::to_string_pretty(&state)
            .map_err(|e| TrainError::Invalid(format!("training state: {e}")))?;
        render::write_atomic(&state_path, text.as_bytes())?;
        let tmp = PathBuf::from(format!("{}.partial", optim_path.to_string_lossy()));
        self.optim
            .to_record()
            .save(&tmp)
            .map_err(|e| TrainError::Weights {
                path: optim_path.clone(),
                msg: format!("could not write the optimizer state: {e:?}"),
            })?;
        std::fs::rename(&tmp, &optim_path).map_err(|source| TrainError::Io {
            path: optim_path.clone(),
            source,
        })?;
        Ok(())
    }
}
