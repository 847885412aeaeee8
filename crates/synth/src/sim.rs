//! Drives the cloth with the skinned body over a motion: a pre-roll from the
//! canonical Da-pose into the first recorded pose, a settling hold, then one
//! record per motion frame with `substeps` XPBD substeps in between (the body
//! and the attachment targets move linearly within a frame).

use crate::canonical::SubjectBody;
use crate::cloth::{Cloth, ClothParams};
use crate::collide::BodyCollider;
use crate::error::{Result, SynthError};
use crate::garment::GarmentMesh;
use body::kinematics::{relative_skinning, Kinematics};
use body::motion::{interpolate, Motion};
use body::Pose;
use serde::{Deserialize, Serialize};

/// Timing of a simulation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SimConfig {
    /// Frames per second of the records.
    pub fps: f32,
    /// XPBD substeps per frame.
    pub substeps: usize,
    /// Pre-roll frames blending the Da-pose into the first pose.
    pub blend_in: usize,
    /// Frames holding the first pose so the cloth settles.
    pub settle: usize,
}

impl Default for SimConfig {
    fn default() -> Self {
        SimConfig {
            fps: 30.0,
            substeps: 16,
            blend_in: 20,
            settle: 40,
        }
    }
}

/// The near-rest standing pose of frame 0: arms lowered 60 degrees, elbows soft, legs 6 degrees apart.
pub fn stand_pose() -> Pose {
    let mut p = Pose::rest();
    p.axis_angle[16] = [0.0, 0.0, -1.05];
    p.axis_angle[17] = [0.0, 0.0, 1.05];
    p.axis_angle[18] = [0.0, -0.2, 0.0];
    p.axis_angle[19] = [0.0, 0.2, 0.0];
    p.axis_angle[1] = [0.0, 0.0, 0.1];
    p.axis_angle[2] = [0.0, 0.0, -0.1];
    p
}

/// The recorded poses: `frames` frames of `motion` (wrapping when it loops,
/// else holding its last frame), its start moved to the origin in x and z,
/// blended from [`stand_pose`] at frame 0 into the motion over `ramp` frames.
pub fn recorded_poses(motion: &Motion, frames: usize, ramp: usize) -> Vec<Pose> {
    let start = motion.frame(0).translation;
    let stand = stand_pose();
    (0..frames)
        .map(|k| {
            let mut m = motion.frame(k);
            m.translation[0] -= start[0];
            m.translation[2] -= start[2];
            let t = if ramp == 0 {
                1.0
            } else {
                (k as f64 / ramp as f64).min(1.0)
            };
            let a = t * t * (3.0 - 2.0 * t);
            interpolate(&stand, &m, a)
        })
        .collect()
}

/// What a simulation produced.
#[derive(Debug, Clone)]
pub struct SimOutput {
    /// Garment vertex positions of every recorded frame.
    pub garment: Vec<Vec<[f32; 3]>>,
    /// Cloth energy (kinetic + potential, J) at every simulated frame, pre-roll included.
    pub energy: Vec<f64>,
    /// Kinetic energy at every simulated frame.
    pub kinetic: Vec<f64>,
    /// Edge strains at every recorded frame.
    pub max_abs_strain: Vec<f32>,
    /// Number of pre-roll frames before the first record.
    pub preroll: usize,
}

/// Per-frame body state the simulator and the renderer share.
pub struct PosedFrame {
    /// Kinematics of the pose.
    pub kin: Kinematics,
    /// All posed body vertices.
    pub vertices: Vec<[f32; 3]>,
}

/// Poses the subject's body.
pub fn pose_body(body: &SubjectBody, pose: &Pose) -> Result<PosedFrame> {
    let posed = body.model.pose_shaped(&body.shaped, pose)?;
    Ok(PosedFrame {
        kin: posed.kinematics,
        vertices: posed.vertices,
    })
}

/// The garment skinned from the canonical Da-pose to `kin`.
pub fn skin_garment(
    body: &SubjectBody,
    garment: &GarmentMesh,
    kin: &Kinematics,
) -> Result<Vec<[f32; 3]>> {
    let rel = relative_skinning(&body.da.kinematics, kin);
    let mut out = vec![[0.0; 3]; garment.vertices.len()];
    body::lbs::skin_points(&rel, &garment.vertices, &garment.skin, &mut out)?;
    Ok(out)
}

/// Simulates `garment` on `body` through `poses` (the recorded frames).
pub fn simulate(
    body: &SubjectBody,
    garment: &GarmentMesh,
    params: ClothParams,
    poses: &[Pose],
    cfg: &SimConfig,
    mut on_frame: impl FnMut(usize),
) -> Result<SimOutput> {
    if poses.is_empty() {
        return Err(SynthError::Invalid(
            "simulation needs at least 1 frame".into(),
        ));
    }
    if cfg.substeps == 0 || cfg.fps.is_nan() || cfg.fps <= 0.0 {
        return Err(SynthError::Invalid(format!(
            "simulation needs fps > 0 and substeps > 0, got {} and {}",
            cfg.fps, cfg.substeps
        )));
    }
    let da = Pose::da_pose();
    let mut schedule: Vec<Pose> = (1..=cfg.blend_in)
        .map(|k| {
            let t = k as f64 / cfg.blend_in as f64;
            interpolate(&da, &poses[0], t * t * (3.0 - 2.0 * t))
        })
        .collect();
    schedule.extend(std::iter::repeat_n(poses[0].clone(), cfg.settle));
    let preroll = schedule.len();
    schedule.extend(poses.iter().cloned());

    let mut cloth = Cloth::new(&garment.vertices, &garment.faces, &garment.pinned, params);
    let dt = 1.0 / (cfg.fps * cfg.substeps as f32);
    let mut prev_body = body.da.vertices.clone();
    let mut prev_targets = garment.vertices.clone();
    let mut out = SimOutput {
        garment: Vec::with_capacity(poses.len()),
        energy: Vec::with_capacity(schedule.len()),
        kinetic: Vec::with_capacity(schedule.len()),
        max_abs_strain: Vec::with_capacity(poses.len()),
        preroll,
    };
    let mut targets = vec![[0.0f32; 3]; garment.vertices.len()];
    for (k, pose) in schedule.iter().enumerate() {
        let frame = pose_body(body, pose)?;
        let end_targets = skin_garment(body, garment, &frame.kin)?;
        let collider = BodyCollider::new(
            std::mem::take(&mut prev_body),
            frame.vertices,
            &body.model.faces,
            &body.surface,
        );
        // Heavy damping while settling, fading out before the first record.
        let extra = if k < preroll {
            12.0 * (1.0 - k as f32 / preroll as f32)
        } else {
            0.0
        };
        for s in 1..=cfg.substeps {
            let (s0, s1) = (
                (s - 1) as f32 / cfg.substeps as f32,
                s as f32 / cfg.substeps as f32,
            );
            for (t, (a, b)) in targets
                .iter_mut()
                .zip(prev_targets.iter().zip(&end_targets))
            {
                *t = crate::vec3::lerp(*a, *b, s1);
            }
            cloth.substep(dt, &targets, &collider, s0, s1, extra);
        }
        if cloth.x.iter().flatten().any(|x| !x.is_finite()) {
            return Err(SynthError::Invalid(format!(
                "cloth simulation diverged at frame {k}"
            )));
        }
        out.energy.push(cloth.energy());
        out.kinetic.push(cloth.kinetic_energy());
        if k >= preroll {
            out.garment.push(cloth.x.clone());
            let m = cloth.strains().iter().fold(0.0f32, |m, s| m.max(s.abs()));
            out.max_abs_strain.push(m);
            on_frame(k - preroll);
        }
        prev_body = collider_into_prev(collider);
        prev_targets = end_targets;
    }
    Ok(out)
}

fn collider_into_prev(c: BodyCollider) -> Vec<[f32; 3]> {
    c.into_current()
}
