//! The motion window M_t: per frame the 6D rotations of the root and the 21 body joints, their
//! angular velocities and accelerations (finite differences at the motion's frame rate), and
//! the root translation velocity and acceleration in the root's frame.

use body::Pose;
use glam::{Mat3, Quat, Vec3};

use crate::config::DynamicsConfig;
use crate::error::{DynamicsError, Result};

/// Joints in a token: the root (global orientation) and the 21 SMPL-X body joints.
pub const NUM_MOTION_JOINTS: usize = 22;
/// Features per frame token: 6D rotation (minus identity), angular velocity / 10, angular
/// acceleration / 100 per joint, root velocity (m/s) and root acceleration / 10, both in the
/// root frame.
pub const MOTION_DIM: usize = NUM_MOTION_JOINTS * (6 + 3 + 3) + 3 + 3;

const VEL_SCALE: f32 = 0.1;
const ACC_SCALE: f32 = 0.01;
const ROOT_ACC_SCALE: f32 = 0.1;

/// The motion tokens of one target frame, row-major `[T, MOTION_DIM]`.
#[derive(Clone, Debug, PartialEq)]
pub struct MotionWindow {
    window: usize,
    tokens: Vec<f32>,
}

/// Per-frame rotations of a pose as quaternions, and its translation.
struct Frame {
    quats: [Quat; NUM_MOTION_JOINTS],
    trans: Vec3,
}

fn frame_of(poses: &[Pose], i: usize) -> Result<Frame> {
    let p = &poses[i];
    if p.axis_angle.len() < NUM_MOTION_JOINTS {
        return Err(DynamicsError::Invalid(format!(
            "pose of frame {i} has {} joints, need at least {NUM_MOTION_JOINTS}",
            p.axis_angle.len()
        )));
    }
    if let Some(j) = p
        .axis_angle
        .iter()
        .position(|r| r.iter().any(|x| !x.is_finite()))
    {
        return Err(DynamicsError::Invalid(format!(
            "pose of frame {i} has a non-finite rotation (joint {j})"
        )));
    }
    if p.translation.iter().any(|x| !x.is_finite()) {
        return Err(DynamicsError::Invalid(format!(
            "pose of frame {i} has a non-finite translation"
        )));
    }
    let mut quats = [Quat::IDENTITY; NUM_MOTION_JOINTS];
    for (q, r) in quats.iter_mut().zip(&p.axis_angle) {
        *q = Quat::from_scaled_axis(Vec3::from_array(*r));
    }
    Ok(Frame {
        quats,
        trans: Vec3::from_array(p.translation),
    })
}

/// Frames `lo..=hi` of a clamped neighbourhood.
fn span(i: usize, n: usize) -> (usize, usize) {
    (i.saturating_sub(1), (i + 1).min(n - 1))
}

/// Angular velocities (rad/s, joint-local) of all joints and the root velocity (world, m/s)
/// at frame `i`, by central differences over clamped neighbours.
fn velocity(
    frames: &dyn Fn(usize) -> Result<Frame>,
    i: usize,
    n: usize,
    dt: f32,
) -> Result<[Vec3; NUM_MOTION_JOINTS + 1]> {
    let mut out = [Vec3::ZERO; NUM_MOTION_JOINTS + 1];
    let (lo, hi) = span(i, n);
    if lo == hi {
        return Ok(out);
    }
    let (a, b) = (frames(lo)?, frames(hi)?);
    let h = (hi - lo) as f32 * dt;
    for ((o, qa), qb) in out.iter_mut().zip(&a.quats).zip(&b.quats) {
        let mut rel = qa.inverse() * *qb;
        if rel.w < 0.0 {
            rel = -rel;
        }
        *o = rel.to_scaled_axis() / h;
    }
    out[NUM_MOTION_JOINTS] = (b.trans - a.trans) / h;
    Ok(out)
}

impl MotionWindow {
    /// Tokens of the window of `cfg.window` frames centred at frame `t` of `poses` (indices
    /// clamped at the sequence ends), with derivatives at `fps` frames per second.
    ///
    /// Errors ([`DynamicsError::Invalid`]) on an empty sequence, `t` out of range, a bad frame
    /// rate, or a pose with NaN/Inf or too few joints (naming the frame).
    pub fn new(poses: &[Pose], t: usize, fps: f32, cfg: &DynamicsConfig) -> Result<Self> {
        let n = poses.len();
        if n == 0 {
            return Err(DynamicsError::Invalid("motion has no frames".into()));
        }
        if t >= n {
            return Err(DynamicsError::Invalid(format!(
                "target frame {t} out of a motion of {n} frames"
            )));
        }
        if !(fps.is_finite() && fps > 0.0) {
            return Err(DynamicsError::Invalid(format!(
                "frame rate {fps} is not a positive number"
            )));
        }
        if cfg.window == 0 {
            return Err(DynamicsError::Invalid("motion window is empty".into()));
        }
        let dt = 1.0 / fps;
        let half = cfg.window / 2;
        let frames = |i: usize| frame_of(poses, i);
        let mut tokens = vec![0.0f32; cfg.window * MOTION_DIM];
        for (w, tok) in tokens.chunks_exact_mut(MOTION_DIM).enumerate() {
            let i = (t + w).saturating_sub(half).min(n - 1);
            let f = frames(i)?;
            let v = velocity(&frames, i, n, dt)?;
            let (lo, hi) = span(i, n);
            let mut acc = [Vec3::ZERO; NUM_MOTION_JOINTS + 1];
            if lo != hi {
                let (va, vb) = (velocity(&frames, lo, n, dt)?, velocity(&frames, hi, n, dt)?);
                let h = (hi - lo) as f32 * dt;
                for k in 0..=NUM_MOTION_JOINTS {
                    acc[k] = (vb[k] - va[k]) / h;
                }
            }
            let root_inv = f.quats[0].inverse();
            let mut k = 0;
            for j in 0..NUM_MOTION_JOINTS {
                let m = Mat3::from_quat(f.quats[j]);
                let six = [
                    m.x_axis.x - 1.0,
                    m.x_axis.y,
                    m.x_axis.z,
                    m.y_axis.x,
                    m.y_axis.y - 1.0,
                    m.y_axis.z,
                ];
                tok[k..k + 6].copy_from_slice(&six);
                tok[k + 6..k + 9].copy_from_slice(&(v[j] * VEL_SCALE).to_array());
                tok[k + 9..k + 12].copy_from_slice(&(acc[j] * ACC_SCALE).to_array());
                k += 12;
            }
            let rv = root_inv * v[NUM_MOTION_JOINTS];
            let ra = root_inv * acc[NUM_MOTION_JOINTS] * ROOT_ACC_SCALE;
            tok[k..k + 3].copy_from_slice(&rv.to_array());
            tok[k + 3..k + 6].copy_from_slice(&ra.to_array());
        }
        if let Some(i) = tokens.iter().position(|x| !x.is_finite()) {
            return Err(DynamicsError::Invalid(format!(
                "motion window of frame {t}: feature {i} is not finite"
            )));
        }
        Ok(MotionWindow {
            window: cfg.window,
            tokens,
        })
    }

    /// A window from ready tokens `[window, MOTION_DIM]` (e.g. for tests).
    pub fn from_tokens(window: usize, tokens: Vec<f32>) -> Result<Self> {
        if tokens.len() != window * MOTION_DIM || window == 0 {
            return Err(DynamicsError::Invalid(format!(
                "{} motion features do not make {window} tokens of {MOTION_DIM}",
                tokens.len()
            )));
        }
        if let Some(i) = tokens.iter().position(|x| !x.is_finite()) {
            return Err(DynamicsError::Invalid(format!(
                "motion feature {i} is not finite"
            )));
        }
        Ok(MotionWindow { window, tokens })
    }

    /// Window length T.
    pub fn window(&self) -> usize {
        self.window
    }

    /// The tokens, row-major `[T, MOTION_DIM]`.
    pub fn tokens(&self) -> &[f32] {
        &self.tokens
    }
}
