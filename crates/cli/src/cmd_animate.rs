//! `forwardrobe animate` (an avatar driven by a motion, rendered to GIF / MP4 / PNG folder) and
//! `forwardrobe export-ply` (one posed frame as a 3DGS PLY): [`pipeline::animate`].

use std::path::PathBuf;

use anyhow::{Context, Result};
use avatar::Avatar;
use indicatif::{ProgressBar, ProgressStyle};
use pipeline::animate::{
    animate, check_writable, output_for, posed_frame, write_garment_views, AnimationKind,
    CameraSpec, DriveOptions, DynamicsChoice, FilmOptions, Rig,
};
use pipeline::Models;

/// Switches and motion options shared by `animate` and `export-ply`.
#[derive(clap::Args, Clone)]
pub struct DriveArgs {
    /// Motion: a procedural name (walk, twirl, sway, kick, squat, wave) or a motion file/folder.
    #[arg(long)]
    pub motion: String,
    /// Frame rate the motion is sampled at.
    #[arg(long, default_value_t = 30.0)]
    pub fps: f32,
    /// Turn seam closing off (ablation; only for assets not yet initialised).
    #[arg(long)]
    pub no_seam_closing: bool,
    /// Turn the skinning re-query off (ablation; only for assets not yet initialised).
    #[arg(long)]
    pub no_skin_requery: bool,
    /// Turn garment-body composition off (ablation).
    #[arg(long)]
    pub no_composition: bool,
    /// Garment Dynamic Module checkpoint (default: the one shipped with the project).
    #[arg(long, conflicts_with_all = ["no_dynamics", "baseline"])]
    pub model: Option<PathBuf>,
    /// Switch the Garment Dynamic Module off (LBS of the garment only), for comparisons.
    #[arg(long)]
    pub no_dynamics: bool,
    /// Animate the monolithic baseline instead (LHM's behaviour: one layer, nearest-vertex
    /// skinning, no seam closing, no composition), for comparisons.
    #[arg(long)]
    pub baseline: bool,
}

impl DriveArgs {
    /// The library options these arguments ask for.
    pub fn options(&self) -> DriveOptions {
        DriveOptions {
            motion: self.motion.clone(),
            fps: self.fps,
            seam_closing: !self.no_seam_closing,
            skin_requery: !self.no_skin_requery,
            composition: !self.no_composition,
            dynamics: match (&self.model, self.no_dynamics) {
                (Some(p), _) => DynamicsChoice::Checkpoint(p.clone()),
                (None, true) => DynamicsChoice::Off,
                (None, false) => DynamicsChoice::Shipped,
            },
            baseline: self.baseline,
        }
    }
}

/// Arguments of `animate`.
#[derive(clap::Args)]
pub struct AnimateArgs {
    /// The avatar (`.fwr`).
    pub avatar: PathBuf,
    #[command(flatten)]
    pub drive: DriveArgs,
    /// Output: `.gif`, `.mp4` (needs ffmpeg; falls back to GIF) or a folder of PNGs.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Camera: `input` (the photo's), `front`, `turntable` or a camera JSON file (one camera or
    /// an array of per-frame cameras). Default: input when the avatar has one, else front.
    #[arg(long)]
    pub camera: Option<String>,
    /// Image size for `front` / `turntable`.
    #[arg(long, default_value_t = 512)]
    pub size: u32,
    /// At most this many frames (default: the whole motion).
    #[arg(long)]
    pub frames: Option<usize>,
    /// Background colour r,g,b in [0,1].
    #[arg(long, default_value = "1,1,1")]
    pub background: String,
    /// Also write a contact sheet of six frames to this PNG.
    #[arg(long)]
    pub sheet: Option<PathBuf>,
    /// Write canonical views of the garment before/after continuity init here.
    #[arg(long)]
    pub debug_dir: Option<PathBuf>,
}

/// Arguments of `export-ply`.
#[derive(clap::Args)]
pub struct ExportPlyArgs {
    /// The avatar (`.fwr`).
    pub avatar: PathBuf,
    #[command(flatten)]
    pub drive: DriveArgs,
    /// Frame of the motion.
    #[arg(long, default_value_t = 0)]
    pub frame: usize,
    /// Output PLY.
    #[arg(short, long)]
    pub output: PathBuf,
}

/// Runs `animate`.
pub fn run_animate(a: AnimateArgs) -> Result<()> {
    let film = FilmOptions {
        camera: a.camera.as_deref().map(CameraSpec::parse).transpose()?,
        size: a.size,
        frames: a.frames,
        background: crate::cmd_render::parse_rgb(&a.background)?,
    };
    let drive = a.drive.options();
    drive.validate()?;
    let (out_path, kind, fell_back) = output_for(&a.output);
    if fell_back {
        eprintln!(
            "ffmpeg was not found on PATH, so no MP4 can be written; writing a GIF to {} instead",
            out_path.display()
        );
    }
    check_writable(&out_path, kind)?;
    if let Some(s) = &a.sheet {
        check_writable(s, AnimationKind::Gif)?;
    }
    let models = Models::load()?;
    let av = Avatar::load(&a.avatar, models.body)?;
    if let Some(d) = &a.debug_dir {
        let motion = drive.load_motion()?;
        let rig = Rig::new(&models, &av, &motion, &drive, None)?;
        write_garment_views(&av, &rig.anim, d)?;
    }
    let bar = ProgressBar::new(0);
    bar.set_style(
        ProgressStyle::with_template("{msg} [{bar:30}] {pos}/{len} frames ({eta})")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar.set_message("animating");
    let anim = animate(&models, &av, &drive, &film, &|k, n| {
        bar.set_length(n as u64);
        bar.set_position(k as u64);
    })
    .with_context(|| format!("animating {}", a.avatar.display()))?;
    bar.finish_and_clear();
    let written = anim.write(&out_path, kind)?;
    if let Some(s) = &a.sheet {
        pipeline::images::save_png(s, &anim.contact_sheet(6))?;
    }
    eprintln!(
        "wrote {} ({} frames, {}x{}, motion {}, {} Gaussians)",
        written.display(),
        anim.frames.len(),
        anim.width,
        anim.height,
        a.drive.motion,
        anim.gaussians
    );
    Ok(())
}

/// Runs `export-ply`.
pub fn run_export_ply(a: ExportPlyArgs) -> Result<()> {
    let drive = a.drive.options();
    drive.validate()?;
    check_writable(&a.output, AnimationKind::Gif)?;
    let models = Models::load()?;
    let av = Avatar::load(&a.avatar, models.body)?;
    let cloud = posed_frame(&models, &av, &drive, a.frame)?;
    render::write_ply(&a.output, &cloud)
        .with_context(|| format!("writing {}", a.output.display()))?;
    eprintln!(
        "wrote {} ({} Gaussians, motion {} frame {})",
        a.output.display(),
        cloud.means.len(),
        a.drive.motion,
        a.frame
    );
    Ok(())
}
