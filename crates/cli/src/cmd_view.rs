//! `forwardrobe view` (the avatar in a browser, served locally), `forwardrobe export-web` (the
//! same page as a static folder) and `forwardrobe export` (glb / ply / spz): [`viewer`] and
//! [`pipeline::export`].

use std::net::{IpAddr, SocketAddr};
use std::path::PathBuf;

use anyhow::{Context, Result};
use avatar::Avatar;
use pipeline::animate::{DriveOptions, DynamicsChoice};
use pipeline::export::{export_file, ExportFormat, ExportOptions};
use pipeline::gltf::SplatNames;
use pipeline::Models;
use viewer::bundle::{export_web, Bundle};
use viewer::server::{serve, ServeOptions};

/// How the page's avatar is driven.
#[derive(clap::Args, Clone)]
pub struct WebDriveArgs {
    /// Motion: a procedural name (walk, twirl, sway, kick, squat, wave) or a motion file/folder.
    #[arg(long, default_value = "walk")]
    pub motion: String,
    /// Frame rate the motion is sampled at (as `animate --fps`).
    #[arg(long, default_value_t = 30.0)]
    pub fps: f32,
    /// At most this many frames of the motion go to the page (1..=600; with the dynamic
    /// module a 40K avatar's frame is about 0.3 MB).
    #[arg(long, default_value_t = 150)]
    pub frames: usize,
    /// Garment Dynamic Module checkpoint (default: the one shipped with the project).
    #[arg(long, conflicts_with = "no_dynamics")]
    pub model: Option<PathBuf>,
    /// Switch the Garment Dynamic Module off (LBS of the garment only).
    #[arg(long)]
    pub no_dynamics: bool,
}

impl WebDriveArgs {
    fn options(&self) -> DriveOptions {
        let mut d = DriveOptions::new(&self.motion);
        d.fps = self.fps;
        d.dynamics = match (&self.model, self.no_dynamics) {
            (Some(p), _) => DynamicsChoice::Checkpoint(p.clone()),
            (None, true) => DynamicsChoice::Off,
            (None, false) => DynamicsChoice::Shipped,
        };
        d
    }
}

/// Arguments of `view`.
#[derive(clap::Args)]
pub struct ViewArgs {
    /// The avatar (`.fwr`).
    pub avatar: PathBuf,
    #[command(flatten)]
    pub drive: WebDriveArgs,
    /// A folder of garments (`.fwg`, `.fwr`) the page can try on.
    #[arg(long)]
    pub wardrobe: Option<PathBuf>,
    /// Port (0: any free port).
    #[arg(long, default_value_t = 8080)]
    pub port: u16,
    /// Address to listen on (127.0.0.1: this machine only).
    #[arg(long, default_value = "127.0.0.1")]
    pub host: IpAddr,
    /// Size of the GIF the page's download button renders.
    #[arg(long, default_value_t = 256)]
    pub gif_size: u32,
}

/// Arguments of `export-web`.
#[derive(clap::Args)]
pub struct ExportWebArgs {
    /// The avatar (`.fwr`).
    pub avatar: PathBuf,
    #[command(flatten)]
    pub drive: WebDriveArgs,
    /// Output folder (new, empty, or an earlier export, which is replaced).
    #[arg(short, long)]
    pub output: PathBuf,
}

/// Arguments of `export`.
#[derive(clap::Args)]
pub struct ExportArgs {
    /// The avatar (`.fwr`).
    pub avatar: PathBuf,
    /// glb (glTF 2.0 with KHR_gaussian_splatting, skin and motion), ply (INRIA 3DGS) or spz.
    #[arg(long)]
    pub format: String,
    /// Motion for the glb's animation, or whose frame `--frame` writes (default: none, the
    /// avatar at rest).
    #[arg(long)]
    pub motion: Option<String>,
    /// Frame rate the motion is sampled at.
    #[arg(long, default_value_t = 30.0)]
    pub fps: f32,
    /// For ply / spz with --motion: write this posed frame (default: the canonical avatar).
    #[arg(long)]
    pub frame: Option<usize>,
    /// Switch the Garment Dynamic Module off for --frame.
    #[arg(long)]
    pub no_dynamics: bool,
    /// glb attribute names: `draft` (`_ROTATION`, ...; passes the Khronos glTF-Validator) or
    /// `rc` (the release candidate's `KHR_gaussian_splatting:ROTATION`, ...).
    #[arg(long, default_value = "draft", value_parser = ["draft", "rc"])]
    pub gltf_names: String,
    /// Output file (its extension must match --format).
    #[arg(short, long)]
    pub output: PathBuf,
}

/// Runs `view`.
pub fn run_view(a: ViewArgs) -> Result<()> {
    let drive = a.drive.options();
    drive.validate()?;
    let models = Models::load()?;
    let opts = ServeOptions {
        avatar: a.avatar.clone(),
        drive,
        wardrobe: a.wardrobe.clone(),
        addr: SocketAddr::new(a.host, a.port),
        max_frames: a.drive.frames,
        gif_size: a.gif_size,
    };
    serve(models, opts, |addr| {
        println!(
            "serving {} at http://{addr}/ (Ctrl-C stops)",
            a.avatar.display()
        );
    })?;
    println!("stopped");
    Ok(())
}

/// Runs `export-web`.
pub fn run_export_web(a: ExportWebArgs) -> Result<()> {
    let drive = a.drive.options();
    drive.validate()?;
    let models = Models::load()?;
    let av = Avatar::load(&a.avatar, models.body)
        .with_context(|| format!("reading {}", a.avatar.display()))?;
    let title = a
        .avatar
        .file_name()
        .map(|n| n.to_string_lossy().to_string())
        .unwrap_or_default();
    let bundle = Bundle::build(&models, &av, &drive, &title, a.drive.frames)?;
    export_web(&bundle, &a.output)?;
    let bytes: usize = bundle.files.values().map(Vec::len).sum();
    println!(
        "wrote {} ({} Gaussians, {} frames of {}, {:.1} MB of data): open index.html through any static file server",
        a.output.display(),
        bundle.manifest["gaussians"],
        bundle.manifest["motion"]["frames"],
        bundle.manifest["motion"]["name"],
        bytes as f64 / 1e6
    );
    Ok(())
}

/// Runs `export`.
pub fn run_export(a: ExportArgs) -> Result<()> {
    let format = ExportFormat::parse(&a.format)?;
    let drive = a.motion.as_ref().map(|m| {
        let mut d = DriveOptions::new(m);
        d.fps = a.fps;
        if a.no_dynamics {
            d.dynamics = DynamicsChoice::Off;
        }
        d
    });
    if let Some(d) = &drive {
        d.validate()?;
    }
    let opts = ExportOptions {
        format,
        drive,
        frame: a.frame,
        gltf_names: if a.gltf_names == "rc" {
            SplatNames::ReleaseCandidate
        } else {
            SplatNames::Draft
        },
    };
    let models = Models::load()?;
    let av = Avatar::load(&a.avatar, models.body)
        .with_context(|| format!("reading {}", a.avatar.display()))?;
    let written = export_file(&models, &av, &opts, &a.output)?;
    println!(
        "wrote {} ({}, {} Gaussians{})",
        a.output.display(),
        format.extension(),
        written,
        match (&opts.drive, opts.frame) {
            (Some(d), Some(k)) => format!(", motion {} frame {k}", d.motion),
            (Some(d), None) if format == ExportFormat::Glb =>
                format!(", animated with {}", d.motion),
            _ => String::new(),
        }
    );
    Ok(())
}
