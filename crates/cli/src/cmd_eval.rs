//! `forwardrobe eval continuity [--subjects N] [--json]`: synthetic skirt and dress subjects
//! under kick and walk, an avatar from each frame-0 photo on the true fit (true shape, pose,
//! camera and masks, so the continuity effect is isolated from fitting errors), animated with
//! the baseline and each ablation, compared with the true frames.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result};
use avatar::eval::continuity::Variant;
use pipeline::continuity::{run_continuity, shown_in_strips, table_json, ContinuitySettings};

/// `eval --data DIR --model CKPT [--ablation]` (the paper's tables), or `eval continuity`.
#[derive(clap::Args)]
#[command(args_conflicts_with_subcommands = true)]
pub struct EvalArgs {
    /// `continuity` (the skirt split), or none for the tables.
    #[command(subcommand)]
    pub command: Option<EvalCommand>,
    /// The tables' arguments.
    #[command(flatten)]
    pub tables: crate::cmd_eval_tables::TablesArgs,
}

/// Evaluation subcommands.
#[derive(clap::Subcommand)]
pub enum EvalCommand {
    /// Skirt split between the legs and garment-region PSNR/SSIM: baseline vs ablations vs full.
    Continuity(ContinuityArgs),
}

/// Arguments of `eval continuity`.
#[derive(clap::Args)]
pub struct ContinuityArgs {
    /// Number of subjects (cycling skirt/kick, dress/kick, skirt/walk, dress/walk).
    #[arg(long, default_value_t = 4)]
    pub subjects: usize,
    /// Frames per subject.
    #[arg(long, default_value_t = 36)]
    pub frames: usize,
    /// Image size in pixels.
    #[arg(long, default_value_t = 256)]
    pub size: u32,
    /// Gaussians per avatar.
    #[arg(long, default_value_t = 20_000)]
    pub gaussians: usize,
    /// First subject seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Motions to use (comma-separated procedural names).
    #[arg(long, default_value = "kick,walk")]
    pub motions: String,
    /// Machine-readable rows keyed by variant name.
    #[arg(long)]
    pub json: bool,
    /// Write baseline / full frames of each subject here (PNG strips).
    #[arg(long)]
    pub debug_dir: Option<PathBuf>,
}

/// Runs `eval`.
pub fn run(a: EvalArgs) -> Result<()> {
    match a.command {
        Some(EvalCommand::Continuity(c)) => continuity(c),
        None => crate::cmd_eval_tables::run(a.tables),
    }
}

fn continuity(a: ContinuityArgs) -> Result<()> {
    let settings = ContinuitySettings {
        subjects: a.subjects,
        frames: a.frames,
        size: a.size,
        gaussians: a.gaussians,
        seed: a.seed,
        motions: a
            .motions
            .split(',')
            .map(|m| m.trim().to_string())
            .filter(|m| !m.is_empty())
            .collect(),
    };
    settings.validate()?;
    if let Some(d) = &a.debug_dir {
        std::fs::create_dir_all(d).with_context(|| format!("cannot create {}", d.display()))?;
    }
    let t0 = Instant::now();
    let models = pipeline::Models::load()?;
    let size = a.size as usize;
    // Strips of (truth | baseline | full) for a few frames, per case.
    let mut strips: Vec<Vec<(usize, Variant, Vec<f32>)>> = vec![Vec::new(); a.subjects];
    let pick = |k: usize| k.is_multiple_of(6);
    let (cases, table) = run_continuity(
        &models,
        &settings,
        &|s| eprintln!("[{:6.1} s] {s}", t0.elapsed().as_secs_f64()),
        &mut |ci, v, vi, k, rgb, _| {
            if vi == 1 && a.debug_dir.is_some() && pick(k) && shown_in_strips(v) {
                strips[ci].push((k, v, rgb.to_vec()));
            }
        },
    )?;
    if let Some(d) = &a.debug_dir {
        for (ci, case) in cases.iter().enumerate() {
            let ks: Vec<usize> = (0..case.poses.len())
                .filter(|&k| k >= 1 && pick(k))
                .collect();
            let (w, h) = (size * ks.len(), size * 3);
            let mut img = image::RgbImage::new(w as u32, h as u32);
            for (col, &k) in ks.iter().enumerate() {
                let put = |img: &mut image::RgbImage, row: usize, src: &[f32]| {
                    for y in 0..size {
                        for x in 0..size {
                            let i = (y * size + x) * 3;
                            let px = [0, 1, 2].map(|c| (src[i + c].clamp(0.0, 1.0) * 255.0) as u8);
                            img.put_pixel(
                                (col * size + x) as u32,
                                (row * size + y) as u32,
                                image::Rgb(px),
                            );
                        }
                    }
                };
                put(&mut img, 0, &case.truth[1.min(case.truth.len() - 1)][k].rgb);
                for (kk, v, rgb) in &strips[ci] {
                    if *kk == k {
                        put(&mut img, if *v == Variant::Baseline { 1 } else { 2 }, rgb);
                    }
                }
            }
            let p = d.join(format!("continuity_{ci}.png"));
            img.save(&p)
                .with_context(|| format!("writing {}", p.display()))?;
        }
        eprintln!(
            "debug strips (view 1; rows: truth, baseline, full) in {}",
            d.display()
        );
    }
    if a.json {
        println!("{}", serde_json::to_string_pretty(&table_json(&table))?);
    } else {
        for (m, rows) in &table {
            let base = rows[0].1.split_fraction;
            println!("motion {m}:");
            println!(
                "  {:<16} {:>14} {:>14} {:>13} {:>12} {:>8} {:>9}",
                "variant",
                "split_fraction",
                "vs baseline",
                "garment_psnr",
                "garment_ssim",
                "needles",
                "garment_n"
            );
            for (v, r) in rows {
                let red = if base > 0.0 {
                    format!("{:+.1} %", 100.0 * (r.split_fraction - base) / base)
                } else {
                    "-".into()
                };
                println!(
                    "  {:<16} {:>14.4} {:>14} {:>13.2} {:>12.4} {:>8} {:>9}",
                    v.name(),
                    r.split_fraction,
                    red,
                    r.garment_psnr,
                    r.garment_ssim,
                    r.needles,
                    r.garment_gaussians
                );
            }
        }
    }
    eprintln!("{:.1} s in all", t0.elapsed().as_secs_f64());
    Ok(())
}
