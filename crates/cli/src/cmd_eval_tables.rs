//! `forwardrobe eval --data DIR --model model.ckpt [--ablation]`: the paper's Table 2 (baseline,
//! ours w/o dynamic, ours) and Table 3 (ablations) on the test split of a dataset, PSNR / SSIM /
//! LPIPS over the white-padded body-centred canvas and over the garment region.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{bail, Context, Result};
use train::data::TrainSet;
use train::eval::{evaluate, EvalModels, EvalOptions, EvalTable, EvalVariant};
use train::metrics::lpips::Lpips;

/// Arguments of the tables.
#[derive(clap::Args)]
pub struct TablesArgs {
    /// The dataset folder (its test split is evaluated, or all of it with `--split all`).
    #[arg(long)]
    pub data: Option<PathBuf>,
    /// Which sequences: `test` (the set's test split) or `all` (a set never trained on).
    #[arg(long, default_value = "test", value_parser = ["test", "all"])]
    pub split: String,
    /// The dynamic-module checkpoint (default: the one shipped with the project).
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// The model trained without the shading branch (`train --no-shading`) for Table 3's
    /// "w/o shading" row (default: the shipped one when `--model` is not given, else the
    /// given model with its gain held at 1).
    #[arg(long)]
    pub no_shading_model: Option<PathBuf>,
    /// Table 3's rows (w/o VLM-guided init, w/o dynamic, w/o composition, w/o shading, full)
    /// instead of Table 2's.
    #[arg(long)]
    pub ablation: bool,
    /// LPIPS(alex) weights (safetensors with the lpips package's key names); without them the
    /// LPIPS columns are empty.
    #[arg(long)]
    pub lpips: Option<PathBuf>,
    /// Target frames per sequence (each from every view).
    #[arg(long, default_value_t = 10)]
    pub frames: usize,
    /// Gaussians per reconstructed avatar.
    #[arg(long, default_value_t = 20_000)]
    pub gaussians: usize,
    /// Canvas side in pixels.
    #[arg(long, default_value_t = 256)]
    pub canvas: usize,
    /// At most this many test sequences.
    #[arg(long)]
    pub max_sequences: Option<usize>,
    /// Write a contact sheet per sequence and view into this folder (created if missing): one
    /// row per target frame, the truth and then each table row's prediction.
    #[arg(long)]
    pub sheets: Option<PathBuf>,
    /// Also the tables of each sequence and of each camera view (view 0 is the input camera).
    #[arg(long)]
    pub breakdown: bool,
    /// Machine-readable rows keyed by variant (with `--breakdown`, also `sequences` and `views`).
    #[arg(long)]
    pub json: bool,
}

fn table_json(table: &EvalTable) -> Result<serde_json::Map<String, serde_json::Value>> {
    let mut out = serde_json::Map::new();
    for (v, m) in table {
        out.insert(v.key().into(), serde_json::to_value(m)?);
    }
    Ok(out)
}

fn cell(v: Option<f64>, digits: usize) -> String {
    v.map_or("-".into(), |x| format!("{x:.digits$}"))
}

/// Prints a table in the paper's layout.
pub fn print_table(title: &str, table: &EvalTable) {
    println!("{title}");
    println!(
        "  {:<32} {:>8} {:>7} {:>7} | {:>8} {:>7} {:>7} | {:>6}",
        "method", "PSNR", "SSIM", "LPIPS", "g.PSNR", "g.SSIM", "g.LPIPS", "frames"
    );
    for (v, m) in table {
        println!(
            "  {:<32} {:>8} {:>7} {:>7} | {:>8} {:>7} {:>7} | {:>6}",
            v.label(),
            cell(m.psnr, 2),
            cell(m.ssim, 4),
            cell(m.lpips, 4),
            cell(m.garment_psnr, 2),
            cell(m.garment_ssim, 4),
            cell(m.garment_lpips, 4),
            m.frames
        );
    }
}

/// The dynamic module at `path`, or the shipped one.
fn load_dynamics(path: Option<&std::path::Path>) -> Result<dynamics::Dynamics> {
    Ok(match path {
        Some(p) => dynamics::Dynamics::load(p)?,
        None => dynamics::Dynamics::shipped()
            .context("loading the shipped dynamic-module checkpoint")?,
    })
}

/// Runs the tables.
pub fn run(a: TablesArgs) -> Result<()> {
    let Some(data) = &a.data else {
        bail!("eval needs --data DIR (or the subcommand `continuity`)");
    };
    if a.frames == 0 || a.gaussians == 0 {
        bail!("need --frames >= 1 and --gaussians >= 1");
    }
    // The canvas is a square image per frame and per method: 4096 px is 200 MB of f32 RGB.
    if !(32..=4096).contains(&a.canvas) {
        bail!("--canvas is {}; expected 32..=4096", a.canvas);
    }
    avatar::check_gaussian_count(a.gaussians, "--gaussians")?;
    let t0 = Instant::now();
    let model = body::builtin::builtin().context("loading the built-in body")?;
    // The models are checked before the dataset (whose validation is slower).
    let no_shading = match &a.no_shading_model {
        Some(p) => {
            if !a.ablation {
                bail!("--no-shading-model is only used by --ablation (Table 3)");
            }
            let d = load_dynamics(Some(p))?;
            if d.config().g_min < 1.0 {
                bail!(
                    "{}: this module was trained with the shading branch (g_min {}); the \
                     \"w/o shading\" row needs one from `forwardrobe train --no-shading`",
                    p.display(),
                    d.config().g_min
                );
            }
            Some(d)
        }
        None if a.ablation && a.model.is_none() => Some(
            dynamics::Dynamics::shipped_no_shading()
                .context("loading the shipped w/o-shading checkpoint")?,
        ),
        None => None,
    };
    let set = TrainSet::open(data)?;
    let dynamics = load_dynamics(a.model.as_deref())?;
    let lpips = match &a.lpips {
        Some(p) => Some(Lpips::load(p)?),
        None => None,
    };
    let variants: &[EvalVariant] = if a.ablation {
        &EvalVariant::TABLE3
    } else {
        &EvalVariant::TABLE2
    };
    let opts = EvalOptions {
        gaussians: a.gaussians,
        frames_per_sequence: a.frames,
        canvas: a.canvas,
        max_sequences: a.max_sequences,
        all_sequences: a.split == "all",
        sheets: a.sheets.clone(),
    };
    if let Some(dir) = &a.sheets {
        // The sheets are staged beside the folder and moved in at the end (see EvalOptions).
        if let Some(parent) = dir.parent().filter(|p| !p.as_os_str().is_empty()) {
            if !parent.is_dir() {
                bail!(
                    "--sheets {}: {} is not a folder",
                    dir.display(),
                    parent.display()
                );
            }
        }
    }
    let report = evaluate(
        model,
        &set,
        EvalModels {
            full: Some(&dynamics),
            no_shading: no_shading.as_ref(),
        },
        variants,
        lpips.as_ref(),
        &opts,
        &|m| eprintln!("[{:7.1} s] {m}", t0.elapsed().as_secs_f64()),
    )?;
    let table = &report.table;
    if a.json {
        let mut out = table_json(table)?;
        if a.breakdown {
            let mut seqs = serde_json::Map::new();
            for (id, t) in &report.sequences {
                seqs.insert(id.clone(), table_json(t)?.into());
            }
            out.insert("sequences".into(), seqs.into());
            let views = report
                .views
                .iter()
                .map(|t| table_json(t).map(serde_json::Value::from))
                .collect::<Result<Vec<_>>>()?;
            out.insert("views".into(), views.into());
        }
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        if a.breakdown {
            for (id, t) in &report.sequences {
                print_table(&format!("sequence {id}"), t);
            }
            for (k, t) in report.views.iter().enumerate() {
                let what = if k == 0 { " (the input camera)" } else { "" };
                print_table(&format!("view {k}{what}"), t);
            }
        }
        let split = if a.split == "all" {
            "every sequence"
        } else {
            "test split"
        };
        let title = if a.ablation {
            let shading = if no_shading.is_some() {
                "w/o shading: trained without the shading branch"
            } else {
                "w/o shading: this model's gain held at 1"
            };
            format!("Table 3 (ablation), {split} ({shading})")
        } else {
            format!("Table 2, {split}")
        };
        print_table(&title, table);
    }
    eprintln!("{:.1} s in all", t0.elapsed().as_secs_f64());
    Ok(())
}
