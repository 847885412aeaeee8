//! `forwardrobe synth`: synthetic clothed people with simulated garments
//! (dataset generation), and `forwardrobe synth preview` (a GIF of one subject).

use anyhow::{bail, Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::PathBuf;
use std::time::Instant;
use synth::{GarmentKind, MakeOptions};

/// Arguments of `synth`.
#[derive(clap::Args)]
#[command(args_conflicts_with_subcommands = true)]
pub struct SynthArgs {
    /// `preview`: a GIF of one subject.
    #[command(subcommand)]
    pub sub: Option<SynthSub>,
    /// Dataset options.
    #[command(flatten)]
    pub gen: GenArgs,
}

/// Sub-commands of `synth`.
#[derive(clap::Subcommand)]
pub enum SynthSub {
    /// Write a GIF (and a contact-sheet PNG beside it) of one simulated subject.
    Preview(PreviewArgs),
}

/// Dataset generation options.
#[derive(clap::Args)]
pub struct GenArgs {
    /// Number of subjects.
    #[arg(long, default_value_t = 10)]
    pub subjects: usize,
    /// Frames per subject (30 fps).
    #[arg(long, default_value_t = 120)]
    pub frames: usize,
    /// Image size in pixels (square).
    #[arg(long, default_value_t = 512)]
    pub size: u32,
    /// Seed of the set.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Cameras per subject (view 0 is the front).
    #[arg(long, default_value_t = 2)]
    pub views: usize,
    /// Garment kinds to cycle through, comma-separated (skirt,dress,trousers,shorts,top); default all.
    #[arg(long)]
    pub garment: Option<String>,
    /// Motion for every subject: walk|twirl|sway|kick|squat|wave|FILE; default a random procedural one each.
    #[arg(long)]
    pub motion: Option<String>,
    /// XPBD substeps per frame.
    #[arg(long, default_value_t = 16)]
    pub substeps: usize,
    /// Output folder (must not exist or be empty).
    #[arg(short, long)]
    pub out: Option<PathBuf>,
}

/// Arguments of `synth preview`.
#[derive(clap::Args)]
pub struct PreviewArgs {
    /// Garment kind.
    #[arg(long, default_value = "skirt")]
    pub garment: String,
    /// Motion: walk|twirl|sway|kick|squat|wave|FILE.
    #[arg(long, default_value = "twirl")]
    pub motion: String,
    /// Frames.
    #[arg(long, default_value_t = 90)]
    pub frames: usize,
    /// Image size.
    #[arg(long, default_value_t = 384)]
    pub size: u32,
    /// Subject seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Camera: 0 front, 1 the subject's second view.
    #[arg(long, default_value_t = 0)]
    pub view: usize,
    /// Output GIF.
    #[arg(short, long)]
    pub out: PathBuf,
}

fn parse_garments(s: &str) -> Result<Vec<GarmentKind>> {
    s.split(',')
        .map(|g| GarmentKind::from_name(g).with_context(|| format!("--garment {s}")))
        .collect()
}

/// Runs `synth`.
pub fn run(a: SynthArgs) -> Result<()> {
    match a.sub {
        Some(SynthSub::Preview(p)) => preview(p),
        None => generate(a.gen),
    }
}

fn generate(g: GenArgs) -> Result<()> {
    let Some(out) = g.out.clone() else {
        bail!("synth: the output folder is required (-o DIR)");
    };
    let garments = g.garment.as_deref().map(parse_garments).transpose()?;
    let mut make = MakeOptions {
        frames: g.frames,
        size: g.size,
        ..Default::default()
    };
    make.sim.substeps = g.substeps;
    let opts = synth::DatasetOptions {
        subjects: g.subjects,
        seed: g.seed,
        views: g.views,
        make,
        garments,
        motion: g.motion.clone(),
        test_fraction: 0.2,
    };
    let total = (g.subjects * g.frames * (1 + g.views)) as u64;
    let bar = ProgressBar::new(total);
    bar.set_style(
        ProgressStyle::with_template(
            "{elapsed_precise} [{bar:40}] {percent}% simulate+render, eta {eta}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let t0 = Instant::now();
    let tick = || bar.inc(1);
    let summary = synth::write_dataset(&opts, &out, &tick)
        .with_context(|| format!("synth: generating into {}", out.display()))?;
    bar.finish_and_clear();
    let secs = t0.elapsed().as_secs_f64();
    for (id, kind, motion) in &summary.subjects {
        println!("{id}: {} / {motion}", kind.name());
    }
    println!(
        "wrote {} subjects x {} frames x {} views at {}x{} to {} in {:.1} s ({:.1} s per subject)",
        g.subjects,
        g.frames,
        g.views,
        g.size,
        g.size,
        out.display(),
        secs,
        secs / g.subjects.max(1) as f64
    );
    Ok(())
}

fn preview(p: PreviewArgs) -> Result<()> {
    let kind = GarmentKind::from_name(&p.garment).context("--garment")?;
    let spec = synth::SubjectSpec::random(p.seed, Some(kind), Some(&p.motion), 2);
    if p.view >= spec.view_azimuths.len() {
        bail!(
            "--view {}: the subject has {} views",
            p.view,
            spec.view_azimuths.len()
        );
    }
    let opts = MakeOptions {
        frames: p.frames,
        size: p.size,
        ..Default::default()
    };
    let t0 = Instant::now();
    let mut frames = Vec::new();
    synth::generate_subject(
        &spec,
        &opts,
        |f| {
            if f.view == p.view {
                frames.push(f.rgb);
            }
            Ok(())
        },
        &|| {},
    )
    .with_context(|| format!("synth preview: {} / {}", p.garment, p.motion))?;
    let s = p.size as usize;
    synth::preview::write_gif(&p.out, &frames, p.size as u16, p.size as u16, 30.0)?;
    let n = frames.len();
    let picks: Vec<usize> = (0..6).map(|i| i * (n.saturating_sub(1)) / 5).collect();
    let (sheet, w) = synth::preview::contact_sheet(&frames, s, s, &picks);
    let sheet_path = p.out.with_extension("sheet.png");
    synth::preview::write_png(&sheet_path, &sheet, w, s)?;
    println!(
        "wrote {} ({} frames) and {} (frames {:?}) in {:.1} s",
        p.out.display(),
        n,
        sheet_path.display(),
        picks,
        t0.elapsed().as_secs_f64()
    );
    Ok(())
}
