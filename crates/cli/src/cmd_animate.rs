//! `forwardrobe animate` (an avatar driven by a motion, rendered to GIF / MP4 / PNG folder) and
//! `forwardrobe export-ply` (one posed frame as a 3DGS PLY).

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use avatar::animate::cameras::CameraPath;
use avatar::animate::output::{self, OutputKind};
use avatar::{Animator, AnimatorOptions, Avatar, ContinuityOptions, GarmentResidual};
use body::motion::Motion;
use body::{BodyModel, Pose};
use dynamics::{AssetFeatures, Dynamics, MotionWindow, SemanticCode};
use indicatif::{ProgressBar, ProgressStyle};
use render::{GaussianCloud, RenderOptions};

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
    #[arg(long)]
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
    fn options(&self) -> AnimatorOptions {
        AnimatorOptions {
            continuity: ContinuityOptions {
                seam_closing: !self.no_seam_closing,
                skin_requery: !self.no_skin_requery,
            },
            composition: !self.no_composition && !self.baseline,
            ..AnimatorOptions::full()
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

fn load(path: &Path, drive: &DriveArgs) -> Result<(&'static BodyModel, Avatar)> {
    let model = body::builtin::builtin().context("loading the built-in body")?;
    let av = Avatar::load(path, model)?;
    if drive.baseline {
        let body = avatar::CanonicalBody::new(model, &av.shape.to_params())?;
        let base = avatar::eval::baseline::monolithic_avatar(&body, &av)?;
        return Ok((model, base));
    }
    Ok((model, av))
}

fn motion(d: &DriveArgs) -> Result<Motion> {
    if !(d.fps > 0.0 && d.fps <= 240.0) {
        bail!("--fps {} is out of range (0, 240]", d.fps);
    }
    body::motion::resolve_motion(&d.motion, d.fps).with_context(|| format!("motion {:?}", d.motion))
}

/// The motion's pose `k`, moved so frame 0's root sits where the photo pose's root is.
/// The dynamic module from `path`, or the shipped checkpoint.
pub fn load_dynamics(path: Option<&Path>) -> Result<Dynamics> {
    Ok(match path {
        Some(p) => Dynamics::load(p)?,
        None => Dynamics::shipped().context("loading the shipped dynamic-module checkpoint")?,
    })
}

/// The dynamic module driving one animator's garments.
pub struct GarmentDriver {
    dynamics: Dynamics,
    prepared: dynamics::Prepared,
    semantic: SemanticCode,
}

impl GarmentDriver {
    /// The driver for `anim` (made from `av`) as `drive` asks: `None` with `--no-dynamics`,
    /// for the baseline and for avatars without a garment. Applies the module's skinning
    /// adapter (Eq. 14) to the animator's garment weights.
    pub fn new(anim: &mut Animator, av: &Avatar, drive: &DriveArgs) -> Result<Option<Self>> {
        if drive.no_dynamics || drive.baseline || anim.num_garment() == 0 {
            return Ok(None);
        }
        Ok(Some(Self::with_model(anim, av, drive.model.as_deref())?))
    }

    /// The driver of checkpoint `model` (the shipped one when `None`) for `anim`, whose
    /// garment weights get the module's skinning adapter.
    pub fn with_model(anim: &mut Animator, av: &Avatar, model: Option<&Path>) -> Result<Self> {
        let d = load_dynamics(model)?;
        let features = AssetFeatures::from_animator(anim)?;
        anim.set_garment_skin(d.adapted_skin(&features)?)?;
        let features = AssetFeatures::from_animator(anim)?;
        let prepared = d.prepare(&features, None)?;
        let semantic = SemanticCode::from_description(&av.garments[0].description);
        Ok(GarmentDriver {
            dynamics: d,
            prepared,
            semantic,
        })
    }

    /// The garment residual at frame `k` of `poses` (sampled at `fps`).
    pub fn residual(&self, poses: &[Pose], k: usize, fps: f32) -> Result<GarmentResidual> {
        let w = MotionWindow::new(poses, k, fps, self.dynamics.config())?;
        Ok(self
            .dynamics
            .residual_prepared(&self.prepared, &w, &self.semantic)?)
    }
}

fn pose_at(m: &Motion, k: usize, pose0: &Pose) -> Pose {
    let mut p = m.frame(k);
    let t0 = m.frame(0).translation;
    p.translation = std::array::from_fn(|c| p.translation[c] + pose0.translation[c] - t0[c]);
    p
}

/// Centre and height of a cloud's bounding box.
pub fn framing(cloud: &GaussianCloud) -> ([f32; 3], f32) {
    let mut lo = [f32::INFINITY; 3];
    let mut hi = [f32::NEG_INFINITY; 3];
    for m in &cloud.means {
        for c in 0..3 {
            lo[c] = lo[c].min(m[c]);
            hi[c] = hi[c].max(m[c]);
        }
    }
    (
        std::array::from_fn(|c| 0.5 * (lo[c] + hi[c])),
        (hi[1] - lo[1]).max(0.3),
    )
}

fn camera_path(a: &AnimateArgs, anim: &Animator, first: &GaussianCloud) -> Result<CameraPath> {
    let (centre, height) = framing(first);
    let size = [a.size, a.size];
    if a.size == 0 || a.size > 4096 {
        bail!("--size {} is out of range 1..=4096", a.size);
    }
    let spec = a.camera.clone().unwrap_or_else(|| {
        if anim.camera.is_some() {
            "input".into()
        } else {
            "front".into()
        }
    });
    Ok(match spec.as_str() {
        "input" => match &anim.camera {
            Some(c) => CameraPath::Fixed(c.clone()),
            None => bail!(
                "{}: the avatar has no input camera; use --camera front|turntable|FILE",
                a.avatar.display()
            ),
        },
        "front" => CameraPath::front(centre, height, size)?,
        "turntable" => CameraPath::turntable(centre, height, size, 1.0),
        f => {
            let p = Path::new(f);
            if !p.exists() {
                bail!(
                    "--camera {f:?}: not input, front, turntable or an existing camera JSON file"
                );
            }
            CameraPath::from_file(p)?
        }
    })
}

/// Runs `animate`.
pub fn run_animate(a: AnimateArgs) -> Result<()> {
    let background = crate::cmd_render::parse_rgb(&a.background)?;
    let m = motion(&a.drive)?;
    let mut kind = OutputKind::of(&a.output);
    let mut out_path = a.output.clone();
    if kind == OutputKind::Mp4 && !output::ffmpeg_available() {
        out_path = a.output.with_extension("gif");
        eprintln!(
            "ffmpeg was not found on PATH, so no MP4 can be written; writing a GIF to {} instead",
            out_path.display()
        );
        kind = OutputKind::Gif;
    }
    output::check_writable(&out_path, kind)?;
    if let Some(s) = &a.sheet {
        output::check_writable(s, OutputKind::Gif)?;
    }
    let (model, av) = load(&a.avatar, &a.drive)?;
    let mut anim = Animator::new(model, &av, &a.drive.options())?;
    if let Some(d) = &a.debug_dir {
        debug_views(model, &av, &anim, d)?;
    }
    let driver = GarmentDriver::new(&mut anim, &av, &a.drive)?;
    let n = a.frames.unwrap_or(usize::MAX).min(m.num_frames()).max(1);
    let poses: Vec<Pose> = (0..n).map(|k| pose_at(&m, k, &anim.pose0)).collect();
    let first = anim.frame(&pose_at(&m, 0, &anim.pose0), None)?;
    let path = camera_path(&a, &anim, &first)?;
    let [w, h] = path.size();
    let opts = RenderOptions {
        background,
        ..Default::default()
    };
    let bar = ProgressBar::new(n as u64);
    bar.set_style(
        ProgressStyle::with_template("{msg} [{bar:30}] {pos}/{len} frames ({eta})")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar.set_message("animating");
    let mut frames = Vec::with_capacity(n);
    let mut cloud = first;
    for k in 0..n {
        let residual = match &driver {
            Some(d) => Some(d.residual(&poses, k, a.drive.fps)?),
            None => None,
        };
        anim.frame_into(&poses[k], residual.as_ref(), &mut cloud)?;
        let cam = path.camera(k, n)?;
        let img = render::render(&cloud, &cam, &opts)?;
        frames.push(img.rgb.to_u8());
        bar.inc(1);
    }
    bar.finish_and_clear();
    let written = output::write_animation(&out_path, kind, &frames, w, h, a.drive.fps)?;
    if let Some(s) = &a.sheet {
        let sheet = contact_sheet(&frames, w as usize, h as usize, 6);
        let img = render::Image {
            width: sheet.1,
            height: sheet.2,
            channels: 3,
            data: sheet.0.iter().map(|&b| b as f32 / 255.0).collect(),
        };
        crate::cmd_render::save_png(s, &img)?;
    }
    eprintln!(
        "wrote {} ({} frames, {}x{}, motion {}, {} Gaussians)",
        written.display(),
        n,
        w,
        h,
        a.drive.motion,
        anim.len()
    );
    Ok(())
}

/// `count` evenly spaced frames side by side: (rgb8, width, height).
pub fn contact_sheet(
    frames: &[Vec<u8>],
    w: usize,
    h: usize,
    count: usize,
) -> (Vec<u8>, usize, usize) {
    let k = count.min(frames.len()).max(1);
    let sw = w * k;
    let mut out = vec![255u8; sw * h * 3];
    for s in 0..k {
        let f = &frames[s * frames.len() / k];
        for y in 0..h {
            let src = &f[y * w * 3..(y + 1) * w * 3];
            out[(y * sw + s * w) * 3..(y * sw + (s + 1) * w) * 3].copy_from_slice(src);
        }
    }
    (out, sw, h)
}

/// Canonical garment views (front and from below) before and after continuity init.
fn debug_views(model: &BodyModel, av: &Avatar, anim: &Animator, dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let body = &anim.body;
    let before: GaussianCloud = {
        let mut c = GaussianCloud::new(av.body.sh_degree);
        for g in &av.garments {
            let gc = g.gaussians.canonical_cloud(body);
            append(&mut c, &gc);
        }
        c
    };
    let after = {
        let r = anim.garment_ranges();
        let t = anim.canonical_cloud();
        let idx: Vec<usize> = r.iter().flat_map(|r| r.clone()).collect();
        subset(t, &idx)
    };
    let _ = model;
    let j = &body.da.kinematics.joints;
    let hip = [0.0, 0.5 * (j[1][1] + j[2][1]), 0.0];
    let front = render::Camera::look_at(
        [0.0, hip[1] - 0.25, 2.2],
        [0.0, hip[1] - 0.25, 0.0],
        [0.0, 1.0, 0.0],
        512,
        512,
        700.0,
        700.0,
    )?;
    let bottom = render::Camera::look_at(
        [0.0, hip[1] - 2.2, 0.0],
        [0.0, hip[1], 0.0],
        [0.0, 0.0, -1.0],
        512,
        512,
        900.0,
        900.0,
    )?;
    let opts = RenderOptions {
        background: [1.0; 3],
        ..Default::default()
    };
    for (name, c) in [("before", &before), ("after", &after)] {
        for (view, cam) in [("front", &front), ("bottom", &bottom)] {
            let img = render::render(c, cam, &opts)?;
            crate::cmd_render::save_png(&dir.join(format!("garment_{name}_{view}.png")), &img.rgb)?;
        }
    }
    Ok(())
}

fn append(a: &mut GaussianCloud, b: &GaussianCloud) {
    a.sh_degree = b.sh_degree;
    a.means.extend_from_slice(&b.means);
    a.quats.extend_from_slice(&b.quats);
    a.log_scales.extend_from_slice(&b.log_scales);
    a.logit_opacities.extend_from_slice(&b.logit_opacities);
    a.sh.extend_from_slice(&b.sh);
}

/// The Gaussians `idx` of a cloud.
pub fn subset(c: &GaussianCloud, idx: &[usize]) -> GaussianCloud {
    let k3 = c.sh_k() * 3;
    GaussianCloud {
        means: idx.iter().map(|&i| c.means[i]).collect(),
        quats: idx.iter().map(|&i| c.quats[i]).collect(),
        log_scales: idx.iter().map(|&i| c.log_scales[i]).collect(),
        logit_opacities: idx.iter().map(|&i| c.logit_opacities[i]).collect(),
        sh: idx
            .iter()
            .flat_map(|&i| c.sh[i * k3..(i + 1) * k3].iter().copied())
            .collect(),
        sh_degree: c.sh_degree,
    }
}

/// Runs `export-ply`.
pub fn run_export_ply(a: ExportPlyArgs) -> Result<()> {
    let m = motion(&a.drive)?;
    if a.frame >= m.num_frames() {
        bail!(
            "--frame {}: motion {:?} has {} frames (0..={})",
            a.frame,
            a.drive.motion,
            m.num_frames(),
            m.num_frames() - 1
        );
    }
    output::check_writable(&a.output, OutputKind::Gif)?;
    let (model, av) = load(&a.avatar, &a.drive)?;
    let mut anim = Animator::new(model, &av, &a.drive.options())?;
    let driver = GarmentDriver::new(&mut anim, &av, &a.drive)?;
    let poses: Vec<Pose> = (0..m.num_frames())
        .map(|k| pose_at(&m, k, &anim.pose0))
        .collect();
    let residual = match &driver {
        Some(d) => Some(d.residual(&poses, a.frame, a.drive.fps)?),
        None => None,
    };
    let cloud = anim.frame(&poses[a.frame], residual.as_ref())?;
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
