//! Motions: sequences of SMPL-X poses (55 joint rotations + root translation)
//! at a frame rate, read from AMASS `.npz` files, LHM-style JSON folders and
//! the project's own `.npz` format, or generated procedurally (walk, twirl,
//! sway, kick, squat, wave). Every motion is in the canonical y-up frame.
//!
//! Time convention: frame `k` is at `t = k / fps`; a motion of `N` frames
//! lasts [`Motion::duration`] `= N / fps` (each frame holds for `1 / fps`).
//! A looping motion's frame `N` is its frame `0` again, so sampling wraps and
//! interpolates from the last frame back to the first; a non-looping motion
//! clamps to its first and last frames.

pub mod amass;
pub mod detect;
pub mod lhm;
pub mod limits;
pub mod native;
pub mod procedural;
pub mod rot;

use crate::error::BodyError;
use crate::joints::{JOINT_NAMES, NUM_JOINTS};
use crate::pose::Pose;
use std::fmt;
use std::path::Path;

pub use detect::{load_motion, load_motion_with_fps, resolve_motion, DEFAULT_FOLDER_FPS};
pub use native::write_native;
pub use procedural::{procedural, procedural_named, ProceduralKind};

/// The highest frame rate a motion is read, generated or resampled at.
pub const MAX_FPS: f32 = 240.0;

/// The most frames a motion may hold: 100,000 (55 minutes at 30 fps, 67 MB of poses).
pub const MAX_FRAMES: usize = 100_000;

/// Refuses a frame rate outside (0, [`MAX_FPS`]]; `what` names the option or key.
pub fn check_fps(fps: f32, what: &str) -> Result<(), BodyError> {
    if !(fps.is_finite() && fps > 0.0 && fps <= MAX_FPS) {
        return Err(BodyError::Invalid(format!(
            "{what} is {fps}, expected a frame rate in (0, {MAX_FPS}]"
        )));
    }
    Ok(())
}

/// Refuses a frame count above [`MAX_FRAMES`] before anything is allocated for it.
pub fn check_frames(frames: usize, what: &str) -> Result<(), BodyError> {
    if frames > MAX_FRAMES {
        return Err(BodyError::Invalid(format!(
            "{what}: {frames} frames, more than the {MAX_FRAMES} a motion may hold"
        )));
    }
    Ok(())
}

/// Where a motion came from (the layout detected when it was read).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MotionFormat {
    /// AMASS SMPL-X `.npz` with split keys (`root_orient`, `pose_body`, ...).
    AmassSmplx,
    /// AMASS SMPL-X `.npz` with a flat `poses` [N, 165].
    AmassSmplxPoses,
    /// AMASS SMPL+H `.npz` with `poses` [N, 156].
    AmassSmplh,
    /// A folder of LHM-style per-frame JSON files (or one such file).
    LhmJson,
    /// The project's own `.npz` (`full_pose`, `transl`, `fps`).
    Native,
    /// Generated procedurally, no file.
    Procedural(ProceduralKind),
    /// Built in code.
    InMemory,
}

impl fmt::Display for MotionFormat {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            MotionFormat::AmassSmplx => write!(f, "AMASS SMPL-X npz (split keys)"),
            MotionFormat::AmassSmplxPoses => write!(f, "AMASS SMPL-X npz (poses [N,165])"),
            MotionFormat::AmassSmplh => write!(f, "AMASS SMPL+H npz (poses [N,156])"),
            MotionFormat::LhmJson => write!(f, "LHM JSON frames"),
            MotionFormat::Native => write!(f, "forwardrobe motion npz"),
            MotionFormat::Procedural(k) => write!(f, "procedural ({})", k.name()),
            MotionFormat::InMemory => write!(f, "in memory"),
        }
    }
}

/// A motion: `poses[k]` is the pose at time `k / fps`, in the y-up canonical frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Motion {
    /// Frames per second (> 0).
    pub fps: f32,
    /// One pose per frame (55 joints each); at least one.
    pub poses: Vec<Pose>,
    /// SMPL-X shape coefficients carried by the file, if any.
    pub betas: Option<Vec<f32>>,
    /// Gender string carried by the file (`"female"`, `"male"`, `"neutral"`), if any.
    pub gender: Option<String>,
    /// The layout it was read from.
    pub format: MotionFormat,
    /// Whether the last frame flows back into the first (sampling wraps around).
    pub looping: bool,
    /// The fixed world rotation (axis-angle) the loader turned the file's frame by, if any
    /// (AMASS z-up and LHM camera space to y-up). The root orientations already hold
    /// `R * R_root` and the translations `R * t`; a rigid turn of the posed body also needs
    /// `(R - I) * J0`, which depends on the pelvis rest position `J0` of the body the motion
    /// drives: [`Motion::for_body`] adds it.
    pub world_turn: Option<[f32; 3]>,
}

impl Motion {
    /// A validated non-looping motion built in code.
    pub fn new(fps: f32, poses: Vec<Pose>) -> Result<Self, BodyError> {
        let m = Motion {
            fps,
            poses,
            betas: None,
            gender: None,
            format: MotionFormat::InMemory,
            looping: false,
            world_turn: None,
        };
        m.validate()?;
        Ok(m)
    }

    /// Checks fps > 0, at least one frame, 55 finite joint rotations and a
    /// finite translation per frame; errors name the frame and joint.
    pub fn validate(&self) -> Result<(), BodyError> {
        if !(self.fps.is_finite() && self.fps > 0.0) {
            return Err(BodyError::Invalid(format!(
                "motion fps is {}, expected a finite number > 0",
                self.fps
            )));
        }
        if self.poses.is_empty() {
            return Err(BodyError::Invalid(
                "motion has no frames, expected at least 1".into(),
            ));
        }
        for (k, p) in self.poses.iter().enumerate() {
            p.check_finite()
                .map_err(|e| BodyError::Invalid(format!("motion frame {k}: {e}")))?;
        }
        if let Some(b) = &self.betas {
            if b.iter().any(|x| !x.is_finite()) {
                return Err(BodyError::Invalid("motion betas are not finite".into()));
            }
        }
        Ok(())
    }

    /// Number of frames.
    pub fn num_frames(&self) -> usize {
        self.poses.len()
    }

    /// Duration in seconds, `num_frames / fps` (the loop period for looping motions).
    pub fn duration(&self) -> f32 {
        self.poses.len() as f32 / self.fps
    }

    /// Frame `k` (clamped to the last frame; wrapped for looping motions).
    pub fn frame(&self, k: usize) -> Pose {
        let n = self.poses.len();
        if n == 0 {
            return Pose::rest();
        }
        let k = if self.looping { k % n } else { k.min(n - 1) };
        self.poses[k].clone()
    }

    /// The pose at time `t` seconds: slerp of each joint's rotation and lerp of
    /// the translation between the two nearest frames. Looping motions wrap
    /// around; others clamp to `[0, (N - 1) / fps]`. A non-finite `t` gives frame 0.
    pub fn sample(&self, t: f32) -> Pose {
        if !t.is_finite() {
            return self.frame(0);
        }
        self.sample_frame(t as f64 * self.fps as f64)
    }

    /// The pose at fractional frame position `u` (frame `k` at `u = k`).
    /// Positions within 1e-6 frames of a whole frame return that frame exactly.
    pub fn sample_frame(&self, u: f64) -> Pose {
        let n = self.poses.len();
        if n == 0 {
            return Pose::rest();
        }
        if !u.is_finite() {
            return self.poses[0].clone();
        }
        let u = if (u - u.round()).abs() < 1e-6 {
            u.round()
        } else {
            u
        };
        let (k0, k1, a) = if self.looping {
            let u = u.rem_euclid(n as f64);
            let k0 = (u.floor() as usize).min(n - 1);
            (k0, (k0 + 1) % n, u - k0 as f64)
        } else {
            let u = u.clamp(0.0, (n - 1) as f64);
            let k0 = (u.floor() as usize).min(n - 1);
            (k0, (k0 + 1).min(n - 1), u - k0 as f64)
        };
        if a <= 0.0 || k0 == k1 {
            return self.poses[k0].clone();
        }
        interpolate(&self.poses[k0], &self.poses[k1], a)
    }

    /// The same motion at `fps` frames per second: `round(N * fps / self.fps)`
    /// frames (at least 1) sampled with [`Motion::sample`], so the duration is kept.
    pub fn resample(&self, fps: f32) -> Result<Motion, BodyError> {
        check_fps(fps, "resample fps")?;
        let n = self.poses.len() as f64;
        let m = (n * fps as f64 / self.fps as f64).round().max(1.0);
        if m > MAX_FRAMES as f64 {
            return Err(BodyError::Invalid(format!(
                "resampling {} frames at {} fps to {fps} fps gives {m:.0} frames, more than the \
                 {MAX_FRAMES} a motion may hold",
                self.poses.len(),
                self.fps
            )));
        }
        let m = m as usize;
        let poses = (0..m)
            .map(|k| self.sample_frame(k as f64 * self.fps as f64 / fps as f64))
            .collect();
        Ok(Motion {
            fps,
            poses,
            betas: self.betas.clone(),
            gender: self.gender.clone(),
            format: self.format,
            looping: self.looping,
            world_turn: self.world_turn,
        })
    }

    /// The translation the world turn still owes a body whose pelvis rest position (joint 0
    /// of the shaped body, before any pose) is `pelvis`: [`pivot_offset`].
    pub fn pivot_offset(&self, pelvis: [f32; 3]) -> [f32; 3] {
        pivot_offset(self.world_turn, pelvis)
    }

    /// This motion fitted to a body whose pelvis rest position is `pelvis`: every translation
    /// gets [`Motion::pivot_offset`], so the posed body equals the file's posed body turned
    /// rigidly by the world turn about the origin (`t' = R (t + J0) - J0`). The result has
    /// no turn left to apply.
    pub fn for_body(&self, pelvis: [f32; 3]) -> Motion {
        let d = self.pivot_offset(pelvis);
        let mut m = self.clone();
        for p in &mut m.poses {
            p.translation = std::array::from_fn(|c| p.translation[c] + d[c]);
        }
        m.world_turn = None;
        m
    }
}

/// The pelvis term `(R - I) * pelvis` of a rigid world turn `R` (axis-angle) about the
/// origin, for a body whose pelvis rest position is `pelvis`; zero without a turn. A pose
/// turned as `R * R_root`, `R * t` plus this term is the posed body turned rigidly.
pub fn pivot_offset(world_turn: Option<[f32; 3]>, pelvis: [f32; 3]) -> [f32; 3] {
    let Some(r) = world_turn else {
        return [0.0; 3];
    };
    let j = glam::DVec3::new(pelvis[0] as f64, pelvis[1] as f64, pelvis[2] as f64);
    let d = rot::quat_from_aa(r) * j - j;
    [d.x as f32, d.y as f32, d.z as f32]
}

/// Interpolates two poses: slerp per joint, lerp of translation, at `a` in [0, 1].
pub fn interpolate(p0: &Pose, p1: &Pose, a: f64) -> Pose {
    let axis_angle = p0
        .axis_angle
        .iter()
        .zip(&p1.axis_angle)
        .map(|(r0, r1)| {
            if r0 == r1 {
                *r0
            } else {
                rot::aa_from_quat(rot::slerp(
                    rot::quat_from_aa(*r0),
                    rot::quat_from_aa(*r1),
                    a,
                ))
            }
        })
        .collect();
    let mut translation = [0.0f32; 3];
    for (k, t) in translation.iter_mut().enumerate() {
        let (x0, x1) = (p0.translation[k] as f64, p1.translation[k] as f64);
        *t = (x0 + (x1 - x0) * a) as f32;
    }
    Pose {
        axis_angle,
        translation,
    }
}

/// Errors with the frame and joint of the first non-finite value of a
/// row-major `[N, cols]` array read from `key` of `path`. `first_joint` is the
/// joint of column 0 (3 columns per joint); `None` for non-rotation keys.
pub(crate) fn check_finite(
    path: &Path,
    key: &str,
    data: &[f32],
    cols: usize,
    first_joint: Option<usize>,
) -> Result<(), BodyError> {
    let Some(i) = data.iter().position(|x| !x.is_finite()) else {
        return Ok(());
    };
    let cols = cols.max(1);
    let (frame, col) = (i / cols, i % cols);
    let what = match first_joint {
        Some(j0) => {
            let j = j0 + col / 3;
            let name = JOINT_NAMES.get(j).copied().unwrap_or("?");
            format!("frame {frame}, joint {j} ({name}), component {}", col % 3)
        }
        None => format!("frame {frame}, column {col}"),
    };
    Err(BodyError::format(
        path,
        format!("key '{key}' {what}: value {} is not finite", data[i]),
    ))
}

/// Builds `n` rest poses to be filled by the loaders.
pub(crate) fn rest_frames(n: usize) -> Vec<Pose> {
    vec![
        Pose {
            axis_angle: vec![[0.0; 3]; NUM_JOINTS],
            translation: [0.0; 3],
        };
        n
    ]
}

/// Copies a row-major `[N, 3 * count]` array into joints `first..first + count` of `poses`.
pub(crate) fn fill_joints(poses: &mut [Pose], data: &[f32], first: usize, count: usize) {
    let cols = 3 * count;
    for (p, row) in poses.iter_mut().zip(data.chunks_exact(cols)) {
        for (j, c) in row.chunks_exact(3).enumerate() {
            p.axis_angle[first + j] = [c[0], c[1], c[2]];
        }
    }
}

/// Applies a fixed world rotation `r` (axis-angle) to every frame: the root
/// orientation becomes `R * R_root` and the translation `R * t`. The pelvis term of the
/// rigid turn, `(R - I) * J0`, waits for the body ([`Motion::for_body`]): the loaders
/// record `r` as the motion's `world_turn`.
pub(crate) fn rotate_world(poses: &mut [Pose], r: [f32; 3]) {
    let q = rot::quat_from_aa(r);
    for p in poses {
        p.axis_angle[0] = rot::aa_from_quat(q * rot::quat_from_aa(p.axis_angle[0]));
        let t = p.translation;
        let v = q * glam::DVec3::new(t[0] as f64, t[1] as f64, t[2] as f64);
        p.translation = [v.x as f32, v.y as f32, v.z as f32];
    }
}
