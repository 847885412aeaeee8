//! Procedural motions that need no file: walk, twirl, sway, kick, squat and
//! wave. Each is a pose as a function of the loop phase `phase` (one loop per
//! unit), built only from periodic functions of `phase`, so the pose at
//! phase 1 is the pose at phase 0 and every motion loops cleanly. Arms are
//! always lowered or purposeful (never the T-pose), knees never hyperextend
//! and every joint stays within [`super::limits`].
//!
//! SMPL-X signs (rotations relative to the parent, world-aligned rest frames):
//! hip flexion -x, knee flexion +x, ankle plantarflexion +x, left hip
//! abduction +z (right -z), lowering the left arm -z on the shoulder (right
//! +z), raising the left arm forward -y (right +y), left elbow flexion -y
//! (right +y), spine twist about y, spine bend forward / head nod +x. A
//! hanging limb swings forward with -x.
//!
//! All motions stay in place: the root translation only bobs, shifts sideways
//! or lowers (squat); no forward travel, so the loop needs no reset.

use super::rot::compose_aa;
use super::{Motion, MotionFormat};
use crate::error::BodyError;
use crate::pose::Pose;
use std::f32::consts::{FRAC_PI_2, TAU};

// Joint indices (SMPL-X order; checked against the names in a test).
const PELVIS: usize = 0;
const L_HIP: usize = 1;
const R_HIP: usize = 2;
const SPINE1: usize = 3;
const L_KNEE: usize = 4;
const R_KNEE: usize = 5;
const SPINE2: usize = 6;
const L_ANKLE: usize = 7;
const R_ANKLE: usize = 8;
const SPINE3: usize = 9;
const NECK: usize = 12;
const HEAD: usize = 15;
const L_SHOULDER: usize = 16;
const R_SHOULDER: usize = 17;
const L_ELBOW: usize = 18;
const R_ELBOW: usize = 19;

/// The procedural motions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ProceduralKind {
    /// Walking in place: hips swing +/-27 degrees in antiphase, knees flex in swing, arms swing opposite.
    Walk,
    /// A full 360 degree turn about the vertical per loop, with small steps and lowered arms.
    Twirl,
    /// Weight shifting from side to side.
    Sway,
    /// The right leg kicks forward (hip flexion to 80 degrees, knee extending), arms balance.
    Kick,
    /// A squat: hips, knees (to 100 degrees) and ankles flex together, arms reach forward.
    Squat,
    /// The right arm raised, the forearm waving.
    Wave,
}

impl ProceduralKind {
    /// Every procedural motion.
    pub const ALL: [ProceduralKind; 6] = [
        ProceduralKind::Walk,
        ProceduralKind::Twirl,
        ProceduralKind::Sway,
        ProceduralKind::Kick,
        ProceduralKind::Squat,
        ProceduralKind::Wave,
    ];

    /// The lower-case name (`"walk"`, ...).
    pub fn name(self) -> &'static str {
        match self {
            ProceduralKind::Walk => "walk",
            ProceduralKind::Twirl => "twirl",
            ProceduralKind::Sway => "sway",
            ProceduralKind::Kick => "kick",
            ProceduralKind::Squat => "squat",
            ProceduralKind::Wave => "wave",
        }
    }

    /// The motion named `name` (case-insensitive).
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL
            .into_iter()
            .find(|k| k.name().eq_ignore_ascii_case(name.trim()))
    }

    /// Length of one loop in seconds.
    pub fn period(self) -> f32 {
        match self {
            ProceduralKind::Walk => 1.1,
            ProceduralKind::Twirl => 4.0,
            ProceduralKind::Sway => 3.0,
            ProceduralKind::Kick => 2.0,
            ProceduralKind::Squat => 3.0,
            ProceduralKind::Wave => 2.0,
        }
    }

    /// The pose at loop phase `phase`: periodic with period 1 (one loop per
    /// unit), so `pose_at(1.0)` equals `pose_at(0.0)` up to rounding.
    pub fn pose_at(self, phase: f32) -> Pose {
        let mut p = Pose::rest();
        match self {
            ProceduralKind::Walk => walk(&mut p, phase),
            ProceduralKind::Twirl => twirl(&mut p, phase),
            ProceduralKind::Sway => sway(&mut p, phase),
            ProceduralKind::Kick => kick(&mut p, phase),
            ProceduralKind::Squat => squat(&mut p, phase),
            ProceduralKind::Wave => wave(&mut p, phase),
        }
        p
    }
}

/// A procedural motion at `fps`. One loop is `round(period * fps)` frames (at
/// least 2) and spans exactly that many frames' time; `frames` defaults to one
/// loop. The motion is marked looping when `frames` is a whole number of loops.
pub fn procedural(
    kind: ProceduralKind,
    fps: f32,
    frames: Option<usize>,
) -> Result<Motion, BodyError> {
    super::check_fps(fps, &format!("fps for procedural motion '{}'", kind.name()))?;
    let loop_frames = ((kind.period() * fps).round() as usize).max(2);
    let n = frames.unwrap_or(loop_frames);
    super::check_frames(n, &format!("procedural motion '{}'", kind.name()))?;
    if n == 0 {
        return Err(BodyError::Invalid(format!(
            "procedural motion '{}' asked for 0 frames, expected at least 1",
            kind.name()
        )));
    }
    let poses = (0..n)
        .map(|k| kind.pose_at(((k % loop_frames) as f64 / loop_frames as f64) as f32))
        .collect();
    Ok(Motion {
        fps,
        poses,
        betas: None,
        gender: None,
        format: MotionFormat::Procedural(kind),
        looping: n.is_multiple_of(loop_frames),
        world_turn: None,
    })
}

/// A procedural motion by name (`walk`, `twirl`, `sway`, `kick`, `squat`,
/// `wave`; case-insensitive), as [`procedural`]; an unknown name is an error listing them.
pub fn procedural_named(name: &str, fps: f32, frames: Option<usize>) -> Result<Motion, BodyError> {
    let kind = ProceduralKind::from_name(name).ok_or_else(|| {
        BodyError::Invalid(format!(
            "unknown procedural motion '{name}' (expected one of {})",
            ProceduralKind::ALL.map(|k| k.name()).join(", ")
        ))
    })?;
    procedural(kind, fps, frames)
}

/// A smooth periodic bump: 1 at `x` = 0 (mod 1), 0 at `x` = 0.5, narrow for large `power`.
fn bump(x: f32, power: i32) -> f32 {
    (0.5 + 0.5 * (TAU * x).cos()).powi(power)
}

fn rx(a: f32) -> [f32; 3] {
    [a, 0.0, 0.0]
}
fn ry(a: f32) -> [f32; 3] {
    [0.0, a, 0.0]
}
fn rz(a: f32) -> [f32; 3] {
    [0.0, 0.0, a]
}

/// Angle wrapped into `[-pi, pi]`.
fn wrap(a: f32) -> f32 {
    a - TAU * (a / TAU).round()
}

/// Shoulder rotation of an arm lowered `down` radians from the T-pose, then
/// swung forward by `forward` radians (hanging limb: forward is -x).
fn lowered_arm(left: bool, down: f32, forward: f32) -> [f32; 3] {
    let lower = if left { rz(-down) } else { rz(down) };
    compose_aa(rx(-forward), lower)
}

/// Elbow flexion (forearm bending forward in the arm's rest frame).
fn elbow(left: bool, flex: f32) -> [f32; 3] {
    if left {
        ry(-flex)
    } else {
        ry(flex)
    }
}

fn walk(p: &mut Pose, phase: f32) {
    let w = TAU * phase;
    let s = w.sin();
    let hip = 0.48; // 27.5 degrees
                    // Left thigh forward (flexion, -x) when s > 0; the right leg in antiphase.
    p.axis_angle[L_HIP] = rx(-hip * s);
    p.axis_angle[R_HIP] = rx(hip * s);
    // Swing phase of the left leg: hip flexion increasing, cos(w) > 0 (phases
    // -0.25..0.25); the knee peaks (~59 degrees) in early swing, as the thigh
    // passes the vertical, and keeps a little flexion in stance.
    let knee = |ph: f32| 0.08 + 0.95 * bump(ph - 0.04, 4);
    p.axis_angle[L_KNEE] = rx(knee(phase));
    p.axis_angle[R_KNEE] = rx(knee(phase + 0.5));
    // Toes up (dorsiflexion, -x) in swing to clear the floor.
    let ankle = |ph: f32| 0.05 - 0.2 * bump(ph - 0.98, 3);
    p.axis_angle[L_ANKLE] = rx(ankle(phase));
    p.axis_angle[R_ANKLE] = rx(ankle(phase + 0.5));
    // Arms 70 degrees below horizontal, swinging opposite to the same-side leg.
    let arm = 0.3;
    p.axis_angle[L_SHOULDER] = lowered_arm(true, 1.22, -arm * s);
    p.axis_angle[R_SHOULDER] = lowered_arm(false, 1.22, arm * s);
    p.axis_angle[L_ELBOW] = elbow(true, 0.35 - 0.15 * s);
    p.axis_angle[R_ELBOW] = elbow(false, 0.35 + 0.15 * s);
    // The pelvis turns with the swinging leg (left side forward is -y), the spine counter-turns.
    p.axis_angle[PELVIS] = ry(-0.07 * s);
    for j in [SPINE1, SPINE2, SPINE3] {
        p.axis_angle[j] = ry(0.023 * s);
    }
    // Pelvis highest at mid-stance (s = 0), lowest at double support; shifts over the stance leg.
    p.translation = [-0.015 * w.cos(), -0.02 + 0.012 * (2.0 * w).cos(), 0.0];
}

fn twirl(p: &mut Pose, phase: f32) {
    let w = TAU * phase;
    p.axis_angle[PELVIS] = ry(wrap(w));
    // Four small steps per turn.
    let st = 4.0 * phase;
    let step = 0.15 * (TAU * st).sin();
    p.axis_angle[L_HIP] = rx(-step);
    p.axis_angle[R_HIP] = rx(step);
    p.axis_angle[L_KNEE] = rx(0.05 + 0.35 * bump(st - 0.95, 3));
    p.axis_angle[R_KNEE] = rx(0.05 + 0.35 * bump(st - 0.45, 3));
    // Arms lowered 55 degrees, a little out from the body as it turns.
    let sway = 0.08 * (TAU * st).sin();
    p.axis_angle[L_SHOULDER] = lowered_arm(true, 0.96 + sway, 0.1);
    p.axis_angle[R_SHOULDER] = lowered_arm(false, 0.96 - sway, 0.1);
    p.axis_angle[L_ELBOW] = elbow(true, 0.5);
    p.axis_angle[R_ELBOW] = elbow(false, 0.5);
    p.axis_angle[HEAD] = rz(0.05 * w.sin());
    p.translation = [0.0, -0.01 + 0.006 * (2.0 * TAU * st).cos(), 0.0];
}

fn sway(p: &mut Pose, phase: f32) {
    let w = TAU * phase;
    let s = w.sin();
    // The pelvis shifts 6 cm to the left (+x) and right; the feet stay, so
    // both legs tilt the other way (+z moves a hanging foot to +x) and the
    // ankles keep the feet flat.
    let shift = 0.06 * s;
    let tilt = (shift / 0.85).atan();
    p.translation = [shift, -0.01 - 0.01 * (0.5 - 0.5 * (2.0 * w).cos()), 0.0];
    p.axis_angle[L_HIP] = rz(-tilt);
    p.axis_angle[R_HIP] = rz(-tilt);
    p.axis_angle[L_ANKLE] = rz(tilt);
    p.axis_angle[R_ANKLE] = rz(tilt);
    let knee = 0.08 + 0.06 * (0.5 - 0.5 * (2.0 * w).cos());
    p.axis_angle[L_KNEE] = rx(knee);
    p.axis_angle[R_KNEE] = rx(knee);
    // The trunk leans back over the centre (+z tilts the top to -x), the head rights itself.
    p.axis_angle[SPINE1] = compose_aa(rz(0.05 * s), ry(0.04 * s));
    p.axis_angle[SPINE2] = rz(0.03 * s);
    p.axis_angle[NECK] = rz(-0.04 * s);
    // Arms hang 75 degrees below horizontal and swing a little with the body.
    p.axis_angle[L_SHOULDER] = lowered_arm(true, 1.31 - 0.06 * s, 0.05);
    p.axis_angle[R_SHOULDER] = lowered_arm(false, 1.31 + 0.06 * s, 0.05);
    p.axis_angle[L_ELBOW] = elbow(true, 0.25);
    p.axis_angle[R_ELBOW] = elbow(false, 0.25);
}

fn kick(p: &mut Pose, phase: f32) {
    let w = TAU * phase;
    let e = 0.5 - 0.5 * w.cos(); // 0 at rest, 1 at the top of the kick (phase 0.5)
                                 // Right leg: hip flexion up to 80 degrees; the knee bends on the way up and
                                 // down (peak at phases 0.25, 0.75) and is straight at the top.
    p.axis_angle[R_HIP] = rx(-1.4 * e * e);
    p.axis_angle[R_KNEE] = rx(0.05 + 1.1 * w.sin().powi(2));
    p.axis_angle[R_ANKLE] = rx(0.3 * e);
    // Standing leg softens; its ankle keeps the foot flat.
    p.axis_angle[L_HIP] = rx(-0.08 * e);
    p.axis_angle[L_KNEE] = rx(0.08 + 0.12 * e);
    p.axis_angle[L_ANKLE] = rx(-0.12 * e - 0.08);
    // The trunk leans back against the kick.
    p.axis_angle[SPINE1] = rx(-0.12 * e);
    p.axis_angle[SPINE2] = rx(-0.08 * e);
    p.axis_angle[HEAD] = rx(0.1 * e);
    // Arms balance: left forward, right back, lowered 50 degrees.
    p.axis_angle[L_SHOULDER] = lowered_arm(true, 0.87 - 0.1 * e, 0.5 * e);
    p.axis_angle[R_SHOULDER] = lowered_arm(false, 0.87 - 0.1 * e, -0.4 * e);
    p.axis_angle[L_ELBOW] = elbow(true, 0.4 + 0.2 * e);
    p.axis_angle[R_ELBOW] = elbow(false, 0.4);
    p.translation = [0.0, -0.01 * e, 0.0];
}

fn squat(p: &mut Pose, phase: f32) {
    let w = TAU * phase;
    let e = 0.5 - 0.5 * w.cos(); // 0 standing, 1 at the bottom (phase 0.5)
                                 // World angles: pelvis tilts forward 0.35, thigh flexes to 1.5 (86 degrees),
                                 // shin tilts forward 0.25 (knee 1.75 = 100 degrees), foot stays flat.
    let (pelvis, thigh, shin) = (0.35 * e, 1.5 * e, 0.25 * e);
    p.axis_angle[PELVIS] = rx(pelvis);
    let hip = -(thigh + pelvis);
    p.axis_angle[L_HIP] = compose_aa(rz(0.08 * e), rx(hip));
    p.axis_angle[R_HIP] = compose_aa(rz(-0.08 * e), rx(hip));
    p.axis_angle[L_KNEE] = rx(thigh + shin);
    p.axis_angle[R_KNEE] = rx(thigh + shin);
    p.axis_angle[L_ANKLE] = rx(-shin);
    p.axis_angle[R_ANKLE] = rx(-shin);
    // Keep the trunk fairly upright and the eyes ahead.
    p.axis_angle[SPINE1] = rx(-0.15 * e);
    p.axis_angle[SPINE2] = rx(-0.1 * e);
    p.axis_angle[HEAD] = rx(-0.1 * e);
    // The pelvis sinks and moves back so the feet stay put (segments of
    // ~0.40 m thigh and ~0.42 m shin; standing pelvis 0.82 m above the ankles).
    let (l1, l2) = (0.40f32, 0.42f32);
    let height = l1 * thigh.cos() + l2 * shin.cos();
    let ankle_z = l1 * thigh.sin() - l2 * shin.sin();
    p.translation = [0.0, height - (l1 + l2), -ankle_z];
    // Arms swing from hanging (70 degrees down) forward to about horizontal, reaching ahead.
    p.axis_angle[L_SHOULDER] = lowered_arm(true, 1.22, 1.5 * e);
    p.axis_angle[R_SHOULDER] = lowered_arm(false, 1.22, 1.5 * e);
    p.axis_angle[L_ELBOW] = elbow(true, 0.2);
    p.axis_angle[R_ELBOW] = elbow(false, 0.2);
}

fn wave(p: &mut Pose, phase: f32) {
    let w = TAU * phase;
    // Right upper arm rotated about its own axis so the elbow bends upwards
    // (Rx(-90 deg) maps the forward bend +z to +y), then raised 20 degrees
    // above horizontal (-z lifts the right arm).
    p.axis_angle[R_SHOULDER] = compose_aa(rz(-0.35), rx(-FRAC_PI_2));
    // The forearm stands up and waves side to side, two waves per loop.
    p.axis_angle[R_ELBOW] = elbow(false, 1.3 + 0.35 * (2.0 * w).sin());
    p.axis_angle[L_SHOULDER] = lowered_arm(true, 1.31, 0.0);
    p.axis_angle[L_ELBOW] = elbow(true, 0.2);
    p.axis_angle[SPINE2] = rz(0.04 * w.sin());
    p.axis_angle[HEAD] = compose_aa(ry(-0.15), rz(0.05 * w.sin()));
    p.axis_angle[L_KNEE] = rx(0.05);
    p.axis_angle[R_KNEE] = rx(0.05);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::joints::joint_index;

    #[test]
    fn joint_constants_match_names() {
        for (c, n) in [
            (PELVIS, "pelvis"),
            (L_HIP, "left_hip"),
            (R_HIP, "right_hip"),
            (SPINE1, "spine1"),
            (L_KNEE, "left_knee"),
            (R_KNEE, "right_knee"),
            (SPINE2, "spine2"),
            (L_ANKLE, "left_ankle"),
            (R_ANKLE, "right_ankle"),
            (SPINE3, "spine3"),
            (NECK, "neck"),
            (HEAD, "head"),
            (L_SHOULDER, "left_shoulder"),
            (R_SHOULDER, "right_shoulder"),
            (L_ELBOW, "left_elbow"),
            (R_ELBOW, "right_elbow"),
        ] {
            assert_eq!(joint_index(n), Some(c), "{n}");
        }
    }
}
