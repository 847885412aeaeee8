//! An avatar driven by a motion: the animator (continuity initialisation, composition, LBS)
//! with the Garment Dynamic Module attached ([`dynamics::GarmentDriver`]), posed frame by frame
//! ([`Rig`]), rendered from a camera path into an [`Animation`], or one frame exported as PLY.

use crate::{Models, PipelineError, Result};
use avatar::animate::cameras::CameraPath;
use avatar::animate::output::{self, OutputKind};
use avatar::{Animator, AnimatorOptions, Avatar, ContinuityOptions};
use body::motion::Motion;
use body::Pose;
use dynamics::{Dynamics, GarmentDriver};
use render::{GaussianCloud, RenderOptions};
use std::path::{Path, PathBuf};

/// Which Garment Dynamic Module drives the garments.
#[derive(Debug, Clone, Default, PartialEq)]
pub enum DynamicsChoice {
    /// The checkpoint shipped with the project (the default).
    #[default]
    Shipped,
    /// A checkpoint file.
    Checkpoint(PathBuf),
    /// None: the garments follow the body by LBS alone.
    Off,
}

/// What drives the avatar and how its garments behave.
#[derive(Debug, Clone, PartialEq)]
pub struct DriveOptions {
    /// A procedural motion name (walk, twirl, sway, kick, squat, wave) or a motion file/folder.
    pub motion: String,
    /// Frame rate the motion is sampled at, in (0, 240].
    pub fps: f32,
    /// Seam closing of skirt-like garments (continuity initialisation).
    pub seam_closing: bool,
    /// Skinning re-query of the garment (continuity initialisation).
    pub skin_requery: bool,
    /// Garment-body composition.
    pub composition: bool,
    /// The dynamic module.
    pub dynamics: DynamicsChoice,
    /// Animate the monolithic baseline instead (LHM's behaviour: one layer, nearest-vertex
    /// skinning, no seam closing, no composition, no dynamic module).
    pub baseline: bool,
}

impl DriveOptions {
    /// The full method driven by `motion` at 30 fps with the shipped module.
    pub fn new(motion: &str) -> DriveOptions {
        DriveOptions {
            motion: motion.to_string(),
            fps: 30.0,
            seam_closing: true,
            skin_requery: true,
            composition: true,
            dynamics: DynamicsChoice::Shipped,
            baseline: false,
        }
    }

    /// Refuses settings that cannot be honoured: an fps out of (0, 240], or a module
    /// checkpoint for the baseline (which has no dynamic module).
    pub fn validate(&self) -> Result<()> {
        if !(self.fps > 0.0 && self.fps <= 240.0) {
            return Err(PipelineError::Invalid(format!(
                "--fps {} is out of range (0, 240]",
                self.fps
            )));
        }
        if self.baseline && matches!(self.dynamics, DynamicsChoice::Checkpoint(_)) {
            return Err(PipelineError::Invalid(
                "--model selects a dynamic-module checkpoint, but the baseline (--baseline) \
                 has no dynamic module"
                    .into(),
            ));
        }
        Ok(())
    }

    /// The animator options these settings ask for.
    pub fn animator_options(&self) -> AnimatorOptions {
        AnimatorOptions {
            continuity: ContinuityOptions {
                seam_closing: self.seam_closing,
                skin_requery: self.skin_requery,
            },
            composition: self.composition && !self.baseline,
            ..AnimatorOptions::full()
        }
    }

    /// The motion, read or generated at `fps`.
    pub fn load_motion(&self) -> Result<Motion> {
        self.validate()?;
        Ok(body::motion::resolve_motion(&self.motion, self.fps)?)
    }
}

/// The dynamic module a drive uses: borrowed from [`Models`] or read from a checkpoint.
pub enum LoadedDynamics<'m> {
    /// The shipped module, cached in [`Models`].
    Shipped(&'m Dynamics),
    /// A checkpoint read for this drive.
    Owned(Box<Dynamics>),
}

impl LoadedDynamics<'_> {
    /// The module.
    pub fn get(&self) -> &Dynamics {
        match self {
            LoadedDynamics::Shipped(d) => d,
            LoadedDynamics::Owned(d) => d,
        }
    }
}

/// The module `opts` asks for (`None` when off or for the baseline).
pub fn load_dynamics<'m>(
    models: &'m Models,
    opts: &DriveOptions,
) -> Result<Option<LoadedDynamics<'m>>> {
    if opts.baseline {
        return Ok(None);
    }
    Ok(match &opts.dynamics {
        DynamicsChoice::Off => None,
        DynamicsChoice::Shipped => Some(LoadedDynamics::Shipped(models.shipped_dynamics()?)),
        DynamicsChoice::Checkpoint(p) => {
            Some(LoadedDynamics::Owned(Box::new(Models::dynamics_from(p)?)))
        }
    })
}

/// An avatar ready to pose along a motion.
pub struct Rig<'m, 'd> {
    /// The animator.
    pub anim: Animator<'m>,
    /// The motion's poses, moved so frame 0's root sits where the photo pose's root is.
    pub poses: Vec<Pose>,
    /// Frames per second of `poses`.
    pub fps: f32,
    driver: Option<GarmentDriver<'d>>,
}

impl<'m, 'd> Rig<'m, 'd> {
    /// The rig of `avatar` (its monolithic baseline with `opts.baseline`) on `motion`, driven
    /// by `dynamics` when given and the avatar has a garment layer.
    pub fn new(
        models: &'m Models,
        avatar: &Avatar,
        motion: &Motion,
        opts: &DriveOptions,
        dynamics: Option<&'d Dynamics>,
    ) -> Result<Self> {
        opts.validate()?;
        let model = models.body;
        let owned;
        let avatar = if opts.baseline {
            let body = avatar::CanonicalBody::new(model, &avatar.shape.to_params())?;
            owned = avatar::eval::baseline::monolithic_avatar(&body, avatar)?;
            &owned
        } else {
            avatar
        };
        let mut anim = Animator::new(model, avatar, &opts.animator_options())?;
        let driver = match (dynamics, avatar.garments.first()) {
            (Some(d), Some(g)) if anim.num_garment() > 0 => {
                Some(GarmentDriver::attach(d, &mut anim, &g.description)?)
            }
            _ => None,
        };
        let poses = anchored_poses(motion, &anim.pose0);
        Ok(Rig {
            anim,
            poses,
            fps: motion.fps,
            driver,
        })
    }

    /// Number of frames.
    pub fn num_frames(&self) -> usize {
        self.poses.len()
    }

    /// Whether the dynamic module drives the garments.
    pub fn has_dynamics(&self) -> bool {
        self.driver.is_some()
    }

    /// The posed cloud of frame `k`, written into `out` (reusing its buffers).
    pub fn frame_into(&self, k: usize, out: &mut GaussianCloud) -> Result<()> {
        let k = k.min(self.poses.len().saturating_sub(1));
        let residual = match &self.driver {
            Some(d) => Some(d.residual(&self.poses, k, self.fps)?),
            None => None,
        };
        self.anim
            .frame_into(&self.poses[k], residual.as_ref(), out)?;
        Ok(())
    }

    /// The canonical (Da-pose) cloud of frame `k` before skinning: the dynamic module's
    /// residual and the composition applied ([`Animator::canonical_frame_into`]).
    pub fn canonical_frame(&self, k: usize) -> Result<GaussianCloud> {
        let k = k.min(self.poses.len().saturating_sub(1));
        let residual = match &self.driver {
            Some(d) => Some(d.residual(&self.poses, k, self.fps)?),
            None => None,
        };
        let mut c = GaussianCloud::new(self.anim.canonical_cloud().sh_degree);
        self.anim.canonical_frame_into(residual.as_ref(), &mut c)?;
        Ok(c)
    }

    /// The posed cloud of frame `k`.
    pub fn frame(&self, k: usize) -> Result<GaussianCloud> {
        let mut c = GaussianCloud::new(self.anim.canonical_cloud().sh_degree);
        self.frame_into(k, &mut c)?;
        Ok(c)
    }
}

/// The motion's poses with the root translation moved so that frame 0 sits at `pose0`'s root.
pub fn anchored_poses(motion: &Motion, pose0: &Pose) -> Vec<Pose> {
    let t0 = motion.frame(0).translation;
    (0..motion.num_frames())
        .map(|k| {
            let mut p = motion.frame(k);
            p.translation =
                std::array::from_fn(|c| p.translation[c] + pose0.translation[c] - t0[c]);
            p
        })
        .collect()
}

/// Where an animation is seen from.
#[derive(Debug, Clone, PartialEq)]
pub enum CameraSpec {
    /// The photo's own camera (the avatar must have one).
    Input,
    /// A camera in front of the body framing it.
    Front,
    /// One turn around the body over the animation.
    Turntable,
    /// A camera JSON file (one camera or an array of per-frame cameras).
    File(PathBuf),
}

impl CameraSpec {
    /// `input`, `front`, `turntable` or the path of an existing camera JSON file.
    pub fn parse(s: &str) -> Result<CameraSpec> {
        Ok(match s {
            "input" => CameraSpec::Input,
            "front" => CameraSpec::Front,
            "turntable" => CameraSpec::Turntable,
            f if Path::new(f).exists() => CameraSpec::File(PathBuf::from(f)),
            f => {
                return Err(PipelineError::Invalid(format!(
                    "--camera {f:?}: not input, front, turntable or an existing camera JSON file"
                )))
            }
        })
    }
}

/// How an animation is filmed.
#[derive(Debug, Clone, PartialEq)]
pub struct FilmOptions {
    /// The camera; `None`: the input camera when the avatar has one, else the front camera.
    pub camera: Option<CameraSpec>,
    /// Image size (square) of the front and turntable cameras, 1..=4096.
    pub size: u32,
    /// At most this many frames (`None`: the whole motion).
    pub frames: Option<usize>,
    /// Background colour.
    pub background: [f32; 3],
}

impl Default for FilmOptions {
    fn default() -> Self {
        FilmOptions {
            camera: None,
            size: 512,
            frames: None,
            background: [1.0; 3],
        }
    }
}

/// Rendered frames of an animation.
pub struct Animation {
    /// RGB8 frames, `width x height` each.
    pub frames: Vec<Vec<u8>>,
    /// Frame width.
    pub width: u32,
    /// Frame height.
    pub height: u32,
    /// Frames per second.
    pub fps: f32,
    /// Gaussians per frame.
    pub gaussians: usize,
}

impl Animation {
    /// Writes the frames to `path` as `kind` (GIF, MP4 through ffmpeg, or a PNG folder).
    pub fn write(&self, path: &Path, kind: OutputKind) -> Result<PathBuf> {
        Ok(output::write_animation(
            path,
            kind,
            &self.frames,
            self.width,
            self.height,
            self.fps,
        )?)
    }

    /// `count` evenly spaced frames side by side.
    pub fn contact_sheet(&self, count: usize) -> render::Image {
        let (w, h) = (self.width as usize, self.height as usize);
        let k = count.min(self.frames.len()).max(1);
        let sw = w * k;
        let mut out = vec![255u8; sw * h * 3];
        for s in 0..k {
            let f = &self.frames[s * self.frames.len() / k];
            for y in 0..h {
                let src = &f[y * w * 3..(y + 1) * w * 3];
                out[(y * sw + s * w) * 3..(y * sw + (s + 1) * w) * 3].copy_from_slice(src);
            }
        }
        render::Image {
            width: sw,
            height: h,
            channels: 3,
            data: out.iter().map(|&b| b as f32 / 255.0).collect(),
        }
    }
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

/// The camera path of `spec` for a rig whose first frame is `first`.
pub fn camera_path(
    spec: Option<&CameraSpec>,
    size: u32,
    anim: &Animator,
    first: &GaussianCloud,
) -> Result<CameraPath> {
    if size == 0 || size > 4096 {
        return Err(PipelineError::Invalid(format!(
            "--size {size} is out of range 1..=4096"
        )));
    }
    let (centre, height) = framing(first);
    let size2 = [size, size];
    let spec = spec.cloned().unwrap_or(if anim.camera.is_some() {
        CameraSpec::Input
    } else {
        CameraSpec::Front
    });
    Ok(match spec {
        CameraSpec::Input => match &anim.camera {
            Some(c) => CameraPath::Fixed(c.clone()),
            None => {
                return Err(PipelineError::Invalid(
                    "the avatar has no input camera; use --camera front|turntable|FILE".into(),
                ))
            }
        },
        CameraSpec::Front => CameraPath::front(centre, height, size2)?,
        CameraSpec::Turntable => CameraPath::turntable(centre, height, size2, 1.0),
        CameraSpec::File(p) => CameraPath::from_file(&p)?,
    })
}

/// Animates `avatar` as `drive` says, filmed as `film` says; `tick` is called after each frame.
pub fn animate(
    models: &Models,
    avatar: &Avatar,
    drive: &DriveOptions,
    film: &FilmOptions,
    tick: &dyn Fn(usize, usize),
) -> Result<Animation> {
    if film.frames == Some(0) {
        return Err(PipelineError::Invalid("--frames must be at least 1".into()));
    }
    with_rig(models, avatar, drive, |rig| {
        film_rig(rig, drive, film, tick)
    })
}

/// Runs `f` on the rig of `avatar` driven as `drive` says (its motion read and its dynamic
/// module loaded for the call).
pub fn with_rig<T>(
    models: &Models,
    avatar: &Avatar,
    drive: &DriveOptions,
    f: impl FnOnce(&Rig) -> Result<T>,
) -> Result<T> {
    let motion = drive.load_motion()?;
    let dynamics = load_dynamics(models, drive)?;
    let module = dynamics.as_ref().map(|d| d.get());
    let rig = Rig::new(models, avatar, &motion, drive, module)?;
    f(&rig)
}

/// Renders the frames of `rig` as `film` says.
fn film_rig(
    rig: &Rig,
    drive: &DriveOptions,
    film: &FilmOptions,
    tick: &dyn Fn(usize, usize),
) -> Result<Animation> {
    let n = film.frames.unwrap_or(usize::MAX).min(rig.num_frames());
    let n = n.max(1);
    let mut cloud = rig.anim.frame(&rig.poses[0], None)?;
    let path = camera_path(film.camera.as_ref(), film.size, &rig.anim, &cloud)?;
    let [w, h] = path.size();
    let opts = RenderOptions {
        background: film.background,
        ..Default::default()
    };
    let mut frames = Vec::with_capacity(n);
    for k in 0..n {
        rig.frame_into(k, &mut cloud)?;
        let img = render::render(&cloud, &path.camera(k, n)?, &opts)?;
        frames.push(img.rgb.to_u8());
        tick(k + 1, n);
    }
    Ok(Animation {
        frames,
        width: w,
        height: h,
        fps: drive.fps,
        gaussians: rig.anim.len(),
    })
}

/// Frame `frame` of `avatar` driven as `drive` says.
pub fn posed_frame(
    models: &Models,
    avatar: &Avatar,
    drive: &DriveOptions,
    frame: usize,
) -> Result<GaussianCloud> {
    with_rig(models, avatar, drive, |rig| {
        let n = rig.num_frames();
        if frame >= n {
            return Err(PipelineError::Invalid(format!(
                "--frame {frame}: motion {:?} has {n} frames (0..={})",
                drive.motion,
                n - 1
            )));
        }
        rig.frame(frame)
    })
}

/// Canonical views of the garment (front and from below) before and after the continuity
/// initialisation, written as `garment_{before,after}_{front,bottom}.png` into `dir`.
pub fn write_garment_views(avatar: &Avatar, anim: &Animator, dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| avatar::AvatarError::io(dir, e))?;
    let body = &anim.body;
    let mut before = GaussianCloud::new(avatar.body.sh_degree);
    for g in &avatar.garments {
        before.append(&g.gaussians.canonical_cloud(body));
    }
    let idx: Vec<usize> = anim
        .garment_ranges()
        .iter()
        .flat_map(|r| r.clone())
        .collect();
    let after = anim.canonical_cloud().subset(&idx);
    let j = &body.da.kinematics.joints;
    let hip_y = 0.5 * (j[1][1] + j[2][1]);
    let front = render::Camera::look_at(
        [0.0, hip_y - 0.25, 2.2],
        [0.0, hip_y - 0.25, 0.0],
        [0.0, 1.0, 0.0],
        512,
        512,
        700.0,
        700.0,
    )?;
    let bottom = render::Camera::look_at(
        [0.0, hip_y - 2.2, 0.0],
        [0.0, hip_y, 0.0],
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
            crate::images::save_png(&dir.join(format!("garment_{name}_{view}.png")), &img.rgb)?;
        }
    }
    Ok(())
}

/// Re-exported for callers choosing an output.
pub use avatar::animate::output::OutputKind as AnimationKind;

/// The output kind of `path`, falling back from MP4 to GIF (same name, `.gif`) when ffmpeg is
/// missing; returns the path to write and whether it fell back.
pub fn output_for(path: &Path) -> (PathBuf, OutputKind, bool) {
    let kind = OutputKind::of(path);
    if kind == OutputKind::Mp4 && !output::ffmpeg_available() {
        return (path.with_extension("gif"), OutputKind::Gif, true);
    }
    (path.to_path_buf(), kind, false)
}

/// Checks that `path` can take `kind` before any work.
pub fn check_writable(path: &Path, kind: OutputKind) -> Result<()> {
    Ok(output::check_writable(path, kind)?)
}
