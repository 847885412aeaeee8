//! One synthetic subject end to end: body, garment, simulation through the
//! motion, and the ground-truth renders (RGB, person mask, garment mask) of
//! every frame from every camera.

use crate::canonical::SubjectBody;
use crate::error::{Result, SynthError};
use crate::garment::{build_garment, GarmentMesh};
use crate::sim::{pose_body, recorded_poses, simulate, SimConfig, SimOutput};
use crate::spec::SubjectSpec;
use crate::splats::{SubjectSplats, LABEL_GARMENT};
use body::motion::Motion;
use body::Pose;
use render::{Camera, RenderOptions};

/// Background colour of the RGB frames.
pub const BACKGROUND: [f32; 3] = [0.92, 0.92, 0.92];

/// Options of a subject's generation.
#[derive(Debug, Clone, PartialEq)]
pub struct MakeOptions {
    /// Recorded frames (> 0).
    pub frames: usize,
    /// Square image size in pixels.
    pub size: u32,
    /// Simulation timing.
    pub sim: SimConfig,
    /// Frames over which frame 0's standing pose blends into the motion.
    pub ramp: usize,
}

/// Most frames a subject records (two minutes at 30 fps).
pub const MAX_FRAMES: usize = 3600;
/// Largest image size.
pub const MAX_SIZE: u32 = 4096;
/// Most XPBD substeps per frame.
pub const MAX_SUBSTEPS: usize = 256;

/// `value` of option `name` within `lo..=hi`, or an error stating the range.
pub fn check_range<T: PartialOrd + std::fmt::Display>(
    name: &str,
    value: T,
    lo: T,
    hi: T,
) -> Result<()> {
    if value < lo || value > hi {
        return Err(SynthError::Invalid(format!(
            "{name} is {value}; expected {lo}..={hi}"
        )));
    }
    Ok(())
}

impl MakeOptions {
    /// Refuses values out of their ranges (frames 1..=3600, size 16..=4096, substeps 1..=256,
    /// fps in (0, 240]) before any allocation.
    pub fn validate(&self) -> Result<()> {
        check_range("--frames", self.frames, 1, MAX_FRAMES)?;
        check_range("--size", self.size, 16, MAX_SIZE)?;
        check_range("--substeps", self.sim.substeps, 1, MAX_SUBSTEPS)?;
        if !(self.sim.fps > 0.0 && self.sim.fps <= 240.0) {
            return Err(SynthError::Invalid(format!(
                "fps is {}; expected a frame rate in (0, 240]",
                self.sim.fps
            )));
        }
        Ok(())
    }
}

impl Default for MakeOptions {
    fn default() -> Self {
        MakeOptions {
            frames: 120,
            size: 512,
            sim: SimConfig::default(),
            ramp: 15,
        }
    }
}

/// The rendered images of one frame from one camera.
#[derive(Debug, Clone)]
pub struct FrameImages {
    /// Frame index.
    pub frame: usize,
    /// Camera index.
    pub view: usize,
    /// RGB, 8-bit, row-major.
    pub rgb: Vec<u8>,
    /// Person mask (0 or 255).
    pub person: Vec<u8>,
    /// Garment mask (0 or 255).
    pub garment: Vec<u8>,
}

/// A generated subject (its frames go to the sink given to [`generate_subject`]).
pub struct Subject {
    /// The spec.
    pub spec: SubjectSpec,
    /// The body.
    pub body: SubjectBody,
    /// The canonical garment.
    pub garment: GarmentMesh,
    /// The recorded poses.
    pub poses: Vec<Pose>,
    /// Cameras, one per view.
    pub cameras: Vec<Camera>,
    /// The simulation.
    pub sim: SimOutput,
    /// The Gaussians (per-point labels and canonical positions).
    pub splats: SubjectSplats,
}

/// The cameras of a subject: one per azimuth, at 3.4 m, framing a 2.3 m tall box.
pub fn cameras(spec: &SubjectSpec, size: u32) -> Result<Vec<Camera>> {
    let dist = 3.4f32;
    let f = size as f32 * dist / 2.3;
    spec.view_azimuths
        .iter()
        .map(|&az| {
            let a = az.to_radians();
            let eye = [dist * a.sin(), 0.1, dist * a.cos()];
            Ok(Camera::look_at(
                eye,
                [0.0, -0.05, 0.0],
                [0.0, 1.0, 0.0],
                size,
                size,
                f,
                f,
            )?)
        })
        .collect()
}

/// How much faster than the body crate's procedural twirl (one turn in 4 s,
/// 1.6 rad/s) the synthetic subjects spin: one turn in 1.6 s (3.9 rad/s), so
/// a skirt visibly swings out and trails the turn.
pub const TWIRL_SPEEDUP: f32 = 2.5;

/// The motion named `name` at `fps` as the synthetic subjects perform it:
/// [`body::motion::resolve_motion`], except that the procedural `twirl` is
/// played [`TWIRL_SPEEDUP`] times faster (sampled exactly, not interpolated).
pub fn synth_motion(name: &str, fps: f32) -> Result<Motion> {
    if name.trim().eq_ignore_ascii_case("twirl") && fps.is_finite() && fps > 0.0 {
        let mut m = body::motion::procedural_named("twirl", fps / TWIRL_SPEEDUP, None)?;
        m.fps = fps;
        return Ok(m);
    }
    Ok(body::motion::resolve_motion(name, fps)?)
}

/// The motion a spec names ([`synth_motion`]), resampled to `fps`; a file that fails to load is an error naming it.
pub fn load_spec_motion(spec: &SubjectSpec, fps: f32) -> Result<Motion> {
    let m = synth_motion(&spec.motion, fps)?;
    if (m.fps - fps).abs() > 1e-3 {
        return Ok(m.resample(fps)?);
    }
    Ok(m)
}

/// Generates a subject: simulates, then renders every frame from every
/// camera and hands the images to `sink` in frame-major order. `tick` is
/// called once per simulated frame and once per rendered view-frame.
pub fn generate_subject(
    spec: &SubjectSpec,
    opts: &MakeOptions,
    mut sink: impl FnMut(FrameImages) -> Result<()>,
    tick: &(dyn Fn() + Sync),
) -> Result<Subject> {
    opts.validate()?;
    spec.validate()?;
    let body = SubjectBody::new(spec.macro_sliders())?;
    let motion = load_spec_motion(spec, opts.sim.fps)?.for_body(body.shaped.joints[0]);
    let garment = build_garment(&body, spec.garment, &spec.garment_params)?;
    let poses = recorded_poses(&motion, opts.frames, opts.ramp);
    let sim = simulate(
        &body,
        &garment,
        spec.cloth_params(),
        &poses,
        &opts.sim,
        |_| tick(),
    )?;
    let cameras = cameras(spec, opts.size)?;
    let splats = SubjectSplats::new(&body, &garment, spec)?;
    let label_colors: Vec<f32> = splats
        .labels
        .iter()
        .flat_map(|&l| {
            if l == LABEL_GARMENT {
                [1.0; 3]
            } else {
                [0.0; 3]
            }
        })
        .collect();
    let rgb_opts = RenderOptions {
        background: BACKGROUND,
        ..Default::default()
    };
    let mask_opts = RenderOptions::default();
    for (k, pose) in poses.iter().enumerate() {
        let frame = pose_body(&body, pose)?;
        let (cloud, colors) = splats.frame(
            &frame.kin,
            &frame.vertices,
            &body.surface,
            &garment,
            &sim.garment[k],
        )?;
        for (v, cam) in cameras.iter().enumerate() {
            let out = render::render_colors(&cloud, &colors, cam, &rgb_opts)?;
            let lab = render::render_colors(&cloud, &label_colors, cam, &mask_opts)?;
            let person = out
                .alpha
                .data
                .iter()
                .map(|&a| if a > 0.5 { 255 } else { 0 })
                .collect();
            let garment_mask = lab
                .rgb
                .data
                .chunks_exact(3)
                .map(|c| if c[0] > 0.5 { 255 } else { 0 })
                .collect();
            sink(FrameImages {
                frame: k,
                view: v,
                rgb: out.rgb.to_u8(),
                person,
                garment: garment_mask,
            })?;
            tick();
        }
    }
    Ok(Subject {
        spec: spec.clone(),
        body,
        garment,
        poses,
        cameras,
        sim,
        splats,
    })
}

/// A subject for `seed` with the garment `garment` (None: random) and its
/// frames collected in memory: the library entry point (e.g. frame 0 of view
/// 0 as an input photo).
pub fn make_subject(
    seed: u64,
    garment: Option<crate::GarmentKind>,
    motion: Option<&str>,
    opts: &MakeOptions,
) -> Result<(Subject, Vec<FrameImages>)> {
    let spec = SubjectSpec::random(seed, garment, motion, 2);
    let mut frames = Vec::new();
    let s = generate_subject(
        &spec,
        opts,
        |f| {
            frames.push(f);
            Ok(())
        },
        &|| {},
    )?;
    Ok((s, frames))
}
