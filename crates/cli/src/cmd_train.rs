//! `forwardrobe train --data DIR -o model.ckpt`: trains the Garment Dynamic Module on a
//! synthetic (`forwardrobe synth`) or real-video (crates/train/DATA.md) set, with a progress
//! bar of the loss terms, periodic checkpoints and `--resume`.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{bail, Context, Result};
use dynamics::DynamicsConfig;
use indicatif::{ProgressBar, ProgressStyle};
use train::data::TrainSet;
use train::trainer::{sidecars, TrainOptions, Trainer};

/// Arguments of `train`.
#[derive(clap::Args)]
pub struct TrainArgs {
    /// The dataset folder.
    #[arg(long)]
    pub data: PathBuf,
    /// The checkpoint to write (sidecars `.train.json` and `.optim` are written beside it).
    #[arg(short, long)]
    pub output: PathBuf,
    /// The training options (defaults: the shipped checkpoint's recipe).
    #[command(flatten)]
    pub train: TrainOptions,
    /// Continue the run saved at `--output` (its options and sample stream; `--iterations`
    /// may raise the total).
    #[arg(long)]
    pub resume: bool,
    /// A JSON file of option overrides, a partial training-options object such as
    /// `{"image": {"l1": 2.0, "silhouette": 1.0}, "regular": {"laplacian": 0.5}}` (the
    /// defaults are in the `.train.json` written beside every checkpoint).
    #[arg(long)]
    pub options: Option<PathBuf>,
    /// Train without the shading branch (the gain is held at 1 by `g_min = 1`, which the
    /// checkpoint records, and the shading loss is off): the "w/o shading" ablation's model for
    /// `eval --ablation --no-shading-model`.
    #[arg(long)]
    pub no_shading: bool,
    /// Print one JSON line of losses per this many iterations instead of the progress bar.
    #[arg(long)]
    pub log_every: Option<usize>,
    /// The flags given on the command line (filled by `main` from clap's matches), so that
    /// `--resume` can refuse those it would ignore.
    #[arg(skip)]
    pub given: Vec<String>,
}

/// The flags `--resume` honours; any other given flag is refused.
const RESUME_FLAGS: [&str; 5] = [
    "--data",
    "--output",
    "--resume",
    "--iterations",
    "--log-every",
];

/// Runs `train`.
pub fn run(a: TrainArgs) -> Result<()> {
    a.train.validate()?;
    avatar::check_gaussian_count(a.train.gaussians, "--gaussians")?;
    if a.resume {
        let ignored: Vec<&str> = a
            .given
            .iter()
            .map(String::as_str)
            .filter(|f| !RESUME_FLAGS.contains(f))
            .collect();
        if !ignored.is_empty() {
            bail!(
                "--resume continues with the options and module saved beside the checkpoint \
                 (only --iterations may raise the total); drop {}",
                ignored.join(", ")
            );
        }
    }
    if a.resume && (!a.output.is_file() || !sidecars(&a.output).0.is_file()) {
        bail!(
            "--resume: {} has no checkpoint with a training state beside it",
            a.output.display()
        );
    }
    // The options file is read and checked before the (slow) dataset validation and avatar
    // reconstruction.
    let opts = match &a.options {
        Some(p) => a.train.with_overrides_file(p)?,
        None => a.train.clone(),
    };
    opts.validate()?;
    let model = body::builtin::builtin().context("loading the built-in body")?;
    let set = TrainSet::open(&a.data)?;
    let progress = |m: &str| eprintln!("{m}");
    let t0 = Instant::now();
    let mut tr = if a.resume {
        Trainer::resume(
            model,
            &set,
            &a.output,
            Some(a.train.iterations).filter(|_| a.given.iter().any(|f| f == "--iterations")),
            &progress,
        )?
    } else {
        if let Some(dir) = a.output.parent().filter(|d| !d.as_os_str().is_empty()) {
            if !dir.is_dir() {
                bail!("{}: the output folder does not exist", dir.display());
            }
        }
        let mut opts = opts;
        let mut config = DynamicsConfig::default();
        if a.no_shading {
            config.g_min = 1.0;
            opts.shading_weight = 0.0;
        }
        Trainer::new(model, &set, config, opts, &progress)?
    };
    let prep_s = t0.elapsed().as_secs_f64();
    let total = tr.options.iterations;
    let start = tr.iteration;
    eprintln!(
        "training on {} sequences ({} garment Gaussians in all), iterations {start}..{total}, \
         prepared in {prep_s:.1} s",
        tr.sequences().len(),
        tr.subjects().iter().map(|s| s.num_garment()).sum::<usize>()
    );
    let bar = if a.log_every.is_none() {
        let b = ProgressBar::new((total - start.min(total)) as u64);
        b.set_style(
            ProgressStyle::with_template("{bar:30} {pos}/{len} {per_sec} eta {eta} {msg}")
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        Some(b)
    } else {
        None
    };
    let log_every = a.log_every.unwrap_or(25).max(1);
    let (mut s_img, mut s_sh, mut s_reg, mut k) = (0.0, 0.0, 0.0, 0usize);
    let t1 = Instant::now();
    while tr.iteration < total {
        let r = tr.step()?;
        s_img += r.image;
        s_sh += r.shading;
        s_reg += r.regular;
        k += 1;
        if let Some(b) = &bar {
            b.inc(1);
            b.set_message(format!(
                "image {:.4} shading {:.4} reg {:.5}",
                r.image, r.shading, r.regular
            ));
        }
        if k == log_every || tr.iteration == total {
            let n = k as f64;
            tr.log(s_img / n, s_sh / n, s_reg / n);
            if a.log_every.is_some() {
                let terms: serde_json::Map<String, serde_json::Value> = r
                    .terms
                    .iter()
                    .map(|(n, v)| (n.clone(), serde_json::json!(v)))
                    .collect();
                println!(
                    "{}",
                    serde_json::json!({
                        "iteration": tr.iteration,
                        "image": s_img / n,
                        "shading": s_sh / n,
                        "regular": s_reg / n,
                        "last_terms": terms,
                        "it_per_s": (tr.iteration - start) as f64 / t1.elapsed().as_secs_f64(),
                    })
                );
            }
            (s_img, s_sh, s_reg, k) = (0.0, 0.0, 0.0, 0);
        }
        let every = tr.options.checkpoint_every;
        if every > 0 && tr.iteration % every == 0 && tr.iteration < total {
            tr.save(&a.output)?;
        }
    }
    tr.save(&a.output)?;
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    let secs = t1.elapsed().as_secs_f64();
    eprintln!(
        "wrote {} after {} iterations ({:.2} it/s over {:.1} s; preparation {:.1} s)",
        a.output.display(),
        tr.iteration,
        (tr.iteration - start) as f64 / secs.max(1e-9),
        secs,
        prep_s
    );
    Ok(())
}
