//! Training the Garment Dynamic Module: images rendered by the project's rasterizer, image
//! losses and their gradients, the chain back to the residuals (`avatar::animate::backward`), and a surrogate
//! loss that feeds those gradients into burn ([`step`]). Single reference frame as input (the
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
use dynamics::rng::SplitMix;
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

/// Training options (stored beside each checkpoint so a resumed run continues identically).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct TrainOptions {
    /// Iterations in all (a resumed run continues up to this count).
    pub iterations: usize,
    /// Adam learning rate (at the start of the run).
    pub lr: f64,
    /// The learning rate at the last iteration, as a fraction of `lr`, reached by a cosine
    /// decay over `iterations` (1: constant, what runs saved before it existed used).
    #[serde(default = "constant_lr")]
    pub lr_final: f64,
    /// Fraction of the run, at its end, whose iterates are averaged into the checkpoint
    /// (uniform tail averaging of the weights; 0: the last iterate, what runs saved before
    /// it existed used).
    #[serde(default)]
    pub average_tail: f64,
    /// Samples per Adam step: their losses are averaged before one backward (1: one sample
    /// per step, what runs saved before it existed used).
    #[serde(default = "one_sample")]
    pub batch: usize,
    /// Seed of the sample order and of the module's initialisation.
    pub seed: u64,
    /// Gaussians of each reconstructed avatar.
    pub gaussians: usize,
    /// At most this many training sequences (all when `None`).
    pub max_subjects: Option<usize>,
    /// Image-space loss weights.
    pub image: ImageLossWeights,
    /// Residual regulariser weights.
    pub regular: RegularWeights,
    /// Shading pseudo-target parameters.
    pub shading: ShadingParams,
    /// Weight of the shading loss.
    pub shading_weight: f32,
    /// The silhouette chamfer of the projected garment centres (0 weights: off).
    #[serde(default = "chamfer_off")]
    pub chamfer: ChamferParams,
    /// Save a checkpoint every this many iterations (0: only at the end).
    pub checkpoint_every: usize,
    /// Train the skinning adapter F_skin (Eq. 14) through the centres' gradient.
    #[serde(default = "default_true")]
    pub train_skin: bool,
}

fn default_true() -> bool {
    true
}

fn constant_lr() -> f64 {
    1.0
}

fn one_sample() -> usize {
    1
}

/// The iteration after which iterates are averaged: `iterations` less the averaged tail
/// (rounded), so iterates `start + 1 ..= iterations` make the checkpoint.
pub fn average_start(o: &TrainOptions) -> usize {
    let tail = (o.average_tail.clamp(0.0, 1.0) * o.iterations as f64).round() as usize;
    if tail == 0 {
        usize::MAX
    } else {
        o.iterations - tail.min(o.iterations)
    }
}

/// `mean += (x - mean) / k`: the running mean of `k` iterates after the `k`-th.
fn accumulate_mean(
    mean: &mut dynamics::weights::NamedTensors,
    x: &dynamics::weights::NamedTensors,
    k: f32,
) -> Result<()> {
    for (name, m) in mean.iter_mut() {
        let v = x
            .get(name)
            .filter(|v| v.values.len() == m.values.len())
            .ok_or_else(|| {
                TrainError::Invalid(format!("averaging: the module's {name} changed shape"))
            })?;
        for (a, &b) in m.values.iter_mut().zip(&v.values) {
            *a += (b - *a) / k;
        }
    }
    Ok(())
}

/// The learning rate at `iteration` (0-based) of `iterations`: `lr` at the first, `lr *
/// lr_final` at the last (and after it), a half cosine in between.
pub fn cosine_lr(lr: f64, lr_final: f64, iteration: usize, iterations: usize) -> f64 {
    let span = iterations.saturating_sub(1).max(1) as f64;
    let t = (iteration as f64 / span).min(1.0);
    lr * (lr_final + (1.0 - lr_final) * 0.5 * (1.0 + (std::f64::consts::PI * t).cos()))
}

/// What a run saved before the chamfer existed trained with.
fn chamfer_off() -> ChamferParams {
    ChamferParams {
        outside: 0.0,
        uncovered: 0.0,
        ..ChamferParams::default()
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
            lr_final: 1.0,
            average_tail: 0.0,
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
    /// Running mean of the iterates since [`Trainer::average_start`] (tail averaging).
    average: Option<dynamics::weights::NamedTensors>,
    sequences: Vec<Sequence>,
    subjects: Vec<PreparedSubject<'m>>,
    rng: SplitMix,
    samples_drawn: u64,
    /// Iterations done.
    pub iteration: usize,
    history: Vec<(usize, f64, f64, f64)>,
    data: PathBuf,
}

impl<'m> Trainer<'m> {
    /// The learning rate of the next step: `lr` decayed by a half cosine to `lr * lr_final`
    /// at the last iteration.
    pub fn learning_rate(&self) -> f64 {
        let o = &self.options;
        cosine_lr(o.lr, o.lr_final, self.iteration, o.iterations)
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
        let (lr, lr_final) = (options.lr, options.lr_final);
        if !(lr.is_finite() && lr > 0.0 && lr_final.is_finite() && (0.0..=1.0).contains(&lr_final))
        {
            return Err(TrainError::Invalid(format!(
                "training options: need lr > 0 and lr_final in [0, 1], got lr {lr}, lr_final \
                 {lr_final}"
            )));
        }
        let tail = options.average_tail;
        if !(tail.is_finite() && (0.0..1.0).contains(&tail)) {
            return Err(TrainError::Invalid(format!(
                "training options: need average_tail in [0, 1), got {tail}"
            )));
        }
        if options.batch == 0 {
            return Err(TrainError::Invalid(
                "training options: need batch >= 1, got 0".into(),
            ));
        }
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
            rng: SplitMix::new(options.seed ^ 0x005e_ed0f_7a1e),
            samples_drawn: 0,
            iteration: 0,
            average: None,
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
            if n != options.iterations && state.iteration > average_start(&options) {
                return Err(TrainError::Invalid(format!(
                    "{}: the run has begun averaging its last {} of {} iterations; its total \
                     can no longer change",
                    ckpt.display(),
                    options.iterations - average_start(&options),
                    options.iterations
                )));
            }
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
        if t.iteration > average_start(&t.options) {
            // Inside the averaged tail the checkpoint holds the running mean.
            t.average = Some(dynamics::checkpoint::read(ckpt)?.1);
        }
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
        let start = average_start(&self.options);
        // Back in place before anything else can fail.
        let net = &*self.model.insert(net);
        if self.iteration > start {
            let x = dynamics::weights::export(net).map_err(TrainError::Invalid)?;
            let k = (self.iteration - start) as f32;
            match &mut self.average {
                Some(mean) => accumulate_mean(mean, &x, k)?,
                None => self.average = Some(x),
            }
        }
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
        match &self.average {
            Some(mean) => dynamics::checkpoint::save_tensors(&self.config, mean, path)?,
            None => dynamics::checkpoint::save_module(self.module(), &self.config, path)?,
        }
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

#[cfg(test)]
mod lr_tests {
    use super::cosine_lr;

    #[test]
    fn cosine_schedule_runs_from_lr_to_its_final_fraction() {
        let (lr, f, n) = (1e-3, 0.05, 1500);
        assert_eq!(cosine_lr(lr, f, 0, n), lr);
        assert!((cosine_lr(lr, f, n - 1, n) - lr * f).abs() < 1e-15);
        assert!((cosine_lr(lr, f, n + 10, n) - lr * f).abs() < 1e-15);
        // Half-way: the mean of the two ends (cos(pi/2) = 0).
        let mid = cosine_lr(lr, f, 1, 3);
        assert!((mid - 0.5 * (lr + lr * f)).abs() < 1e-15, "{mid}");
        // Monotone, and constant when the fraction is 1 (the older runs' behaviour).
        let v: Vec<f64> = (0..n).map(|i| cosine_lr(lr, f, i, n)).collect();
        assert!(v.windows(2).all(|w| w[1] <= w[0]));
        assert!((0..n).all(|i| cosine_lr(lr, 1.0, i, n) == lr));
        assert_eq!(cosine_lr(lr, f, 0, 1), lr);
    }
}
