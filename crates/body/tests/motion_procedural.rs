//! Procedural motions: clean loops, joint ranges, lowered arms and the
//! character of each motion (checked on a simple adult rest skeleton).

use body::joints::{joint_index, JOINT_PARENTS, NUM_JOINTS};
use body::kinematics::forward_kinematics;
use body::motion::limits::pose_violations;
use body::motion::rot::{angle_between, quat_from_aa};
use body::motion::{procedural, resolve_motion, Motion, MotionFormat, ProceduralKind};
use body::Pose;
use glam::DVec3;

fn j(name: &str) -> usize {
    joint_index(name).unwrap()
}

fn motion(kind: ProceduralKind, fps: f32) -> Motion {
    procedural(kind, fps, None).unwrap()
}

/// An adult rest skeleton (metres, pelvis at the origin, SMPL-X-like proportions):
/// thigh 0.40 m, shin 0.42 m, upper arm 0.26 m, forearm 0.25 m.
fn rest_skeleton() -> Vec<[f32; 3]> {
    let mut r = vec![[0.0f32; 3]; NUM_JOINTS];
    let set = |r: &mut Vec<[f32; 3]>, n: &str, p: [f32; 3]| r[j(n)] = p;
    for (side, s) in [("left", 1.0f32), ("right", -1.0)] {
        set(&mut r, &format!("{side}_hip"), [0.06 * s, -0.09, 0.0]);
        set(&mut r, &format!("{side}_knee"), [0.08 * s, -0.49, 0.0]);
        set(&mut r, &format!("{side}_ankle"), [0.08 * s, -0.91, -0.03]);
        set(&mut r, &format!("{side}_foot"), [0.09 * s, -0.97, 0.10]);
        set(&mut r, &format!("{side}_collar"), [0.07 * s, 0.40, 0.0]);
        set(&mut r, &format!("{side}_shoulder"), [0.17 * s, 0.43, 0.0]);
        set(&mut r, &format!("{side}_elbow"), [0.43 * s, 0.43, 0.0]);
        set(&mut r, &format!("{side}_wrist"), [0.68 * s, 0.43, 0.0]);
        set(
            &mut r,
            &format!("{side}_eye_smplhf"),
            [0.03 * s, 0.65, 0.08],
        );
    }
    set(&mut r, "spine1", [0.0, 0.10, -0.01]);
    set(&mut r, "spine2", [0.0, 0.23, 0.0]);
    set(&mut r, "spine3", [0.0, 0.29, 0.01]);
    set(&mut r, "neck", [0.0, 0.50, -0.01]);
    set(&mut r, "head", [0.0, 0.58, 0.01]);
    set(&mut r, "jaw", [0.0, 0.60, 0.05]);
    // Finger joints: a little beyond the wrist, one step further per segment.
    for k in 25..NUM_JOINTS {
        let p = JOINT_PARENTS[k] as usize;
        let s = if k < 40 { 1.0 } else { -1.0 };
        r[k] = [r[p][0] + 0.03 * s, r[p][1], r[p][2]];
    }
    r
}

fn joints_of(pose: &Pose) -> Vec<DVec3> {
    let k = forward_kinematics(&rest_skeleton(), &JOINT_PARENTS, pose).unwrap();
    k.joints
        .iter()
        .map(|p| DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64))
        .collect()
}

#[test]
fn every_motion_loops_cleanly() {
    for kind in ProceduralKind::ALL {
        // The pose function itself: phase 1 is phase 0 (f32 trig of 2*pi: ~1e-6).
        let (a, b) = (kind.pose_at(0.0), kind.pose_at(1.0));
        for jj in 0..NUM_JOINTS {
            let d = angle_between(a.axis_angle[jj], b.axis_angle[jj]);
            assert!(d < 1e-5, "{kind:?} joint {jj}: phase 0 vs 1 differ by {d}");
        }
        for c in 0..3 {
            assert!(
                (a.translation[c] - b.translation[c]).abs() < 1e-6,
                "{kind:?}"
            );
        }
        let m = motion(kind, 30.0);
        assert!(m.looping, "{kind:?}");
        assert_eq!(m.format, MotionFormat::Procedural(kind));
        // Sampling one period later returns the start.
        let (s0, s1) = (m.sample(0.0), m.sample(m.duration()));
        assert_eq!(s0, s1, "{kind:?}");
        // The seam (last frame -> first) is no bigger a step than the steps inside the loop.
        let step = |p: &Pose, q: &Pose| {
            (0..NUM_JOINTS)
                .map(|jj| angle_between(p.axis_angle[jj], q.axis_angle[jj]))
                .fold(0.0f64, f64::max)
        };
        let n = m.num_frames();
        let inner = (0..n - 1)
            .map(|k| step(&m.poses[k], &m.poses[k + 1]))
            .fold(0.0, f64::max);
        let seam = step(&m.poses[n - 1], &m.poses[0]);
        assert!(inner > 1e-3, "{kind:?} does not move");
        assert!(
            seam <= 1.05 * inner,
            "{kind:?}: seam step {seam} vs largest inner step {inner}"
        );
    }
}

#[test]
fn every_frame_within_joint_limits() {
    for kind in ProceduralKind::ALL {
        for fps in [24.0, 30.0, 120.0] {
            let m = motion(kind, fps);
            for (k, p) in m.poses.iter().enumerate() {
                let v = pose_violations(p);
                assert!(v.is_empty(), "{kind:?} at {fps} fps frame {k}: {}", v[0]);
                for knee in [j("left_knee"), j("right_knee")] {
                    assert!(p.axis_angle[knee][0] >= 0.0, "{kind:?} knee hyperextends");
                }
            }
        }
    }
}

/// Direction of the upper arm (shoulder rotation applied to the T-pose direction).
fn arm_dir(p: &Pose, left: bool) -> DVec3 {
    let (jj, rest) = if left {
        (j("left_shoulder"), DVec3::X)
    } else {
        (j("right_shoulder"), -DVec3::X)
    };
    quat_from_aa(p.axis_angle[jj]) * rest
}

#[test]
fn arms_are_never_in_t_pose() {
    for kind in ProceduralKind::ALL {
        for p in &motion(kind, 30.0).poses {
            for left in [true, false] {
                if kind == ProceduralKind::Wave && !left {
                    continue; // the waving arm is raised on purpose
                }
                let rest = if left { DVec3::X } else { -DVec3::X };
                let angle = arm_dir(p, left)
                    .dot(rest)
                    .clamp(-1.0, 1.0)
                    .acos()
                    .to_degrees();
                assert!(
                    angle > 35.0,
                    "{kind:?} {} arm only {angle:.1} deg from T-pose",
                    if left { "left" } else { "right" }
                );
            }
        }
    }
}

#[test]
fn walk_gait() {
    let m = motion(ProceduralKind::Walk, 60.0);
    let (lh, rh, lk) = (j("left_hip"), j("right_hip"), j("left_knee"));
    let mut max_hip = 0.0f32;
    let (mut knee_min, mut knee_max) = (f32::MAX, 0.0f32);
    let mut corr = 0.0;
    for p in &m.poses {
        // Antiphase legs about x only.
        assert_eq!(p.axis_angle[lh][0], -p.axis_angle[rh][0]);
        max_hip = max_hip.max(p.axis_angle[lh][0].abs());
        knee_min = knee_min.min(p.axis_angle[lk][0]);
        knee_max = knee_max.max(p.axis_angle[lk][0]);
        // Forwardness of the left thigh and the left arm (z of their directions).
        let thigh = (quat_from_aa(p.axis_angle[lh]) * -DVec3::Y).z;
        corr += thigh * arm_dir(p, true).z;
    }
    assert!(
        (25f32.to_radians()..=30f32.to_radians()).contains(&max_hip),
        "hip swing {max_hip}"
    );
    assert!(
        knee_min >= 0.0 && (50f32.to_radians()..=62f32.to_radians()).contains(&knee_max),
        "knee {knee_min}..{knee_max}"
    );
    assert!(
        corr < 0.0,
        "the left arm must swing opposite to the left leg"
    );
    // FK: feet below knees below hips, and the forward-swinging foot is ahead.
    let (la, ra, lkn, lhp) = (
        j("left_ankle"),
        j("right_ankle"),
        j("left_knee"),
        j("left_hip"),
    );
    let mut ahead = 0usize;
    for p in &m.poses {
        let q = joints_of(p);
        // In swing the shin trails up to ~60 degrees from vertical: 0.42 m * cos(60) = 0.21 m.
        assert!(
            q[la].y < q[lkn].y - 0.2,
            "foot {} vs knee {}",
            q[la].y,
            q[lkn].y
        );
        assert!(q[lkn].y < q[lhp].y - 0.3);
        if p.axis_angle[lh][0] < -0.3 && q[la].z > q[ra].z + 0.1 {
            ahead += 1;
        }
    }
    assert!(
        ahead > 0,
        "the flexed left leg's foot must be in front of the right"
    );
}

#[test]
fn twirl_turns_once() {
    let m = motion(ProceduralKind::Twirl, 30.0);
    let mut total = 0.0f64;
    let n = m.num_frames();
    for k in 0..n {
        let (a, b) = (
            &m.poses[k].axis_angle[0],
            &m.poses[(k + 1) % n].axis_angle[0],
        );
        let rel = quat_from_aa(*b) * quat_from_aa(*a).inverse();
        let rel = if rel.w < 0.0 { -rel } else { rel };
        // Signed yaw step: the root only turns about y.
        total += 2.0 * rel.y.atan2(rel.w);
    }
    // 120 steps of 3 degrees, each computed to ~1e-7 rad.
    assert!(
        (total - std::f64::consts::TAU).abs() < 1e-4,
        "turned {total} rad"
    );
}

#[test]
fn kick_reaches_80_degrees_with_a_straight_knee() {
    let m = motion(ProceduralKind::Kick, 60.0);
    let (rh, rk) = (j("right_hip"), j("right_knee"));
    let top = m
        .poses
        .iter()
        .min_by(|a, b| a.axis_angle[rh][0].total_cmp(&b.axis_angle[rh][0]))
        .unwrap();
    let flex = -top.axis_angle[rh][0];
    assert!(
        (75f32.to_radians()..=85f32.to_radians()).contains(&flex),
        "hip flexion {flex}"
    );
    assert!(top.axis_angle[rk][0] < 0.1, "knee extended at the top");
    assert!(
        m.poses.iter().any(|p| p.axis_angle[rk][0] > 1.0),
        "knee chambers on the way up"
    );
    let q = joints_of(top);
    assert!(
        q[j("right_ankle")].y > q[rh].y - 0.25 && q[j("right_ankle")].z > 0.6,
        "foot up and forward"
    );
}

#[test]
fn squat_bends_knees_and_keeps_feet_in_place() {
    let m = motion(ProceduralKind::Squat, 30.0);
    let lk = j("left_knee");
    let knee_max = m
        .poses
        .iter()
        .map(|p| p.axis_angle[lk][0])
        .fold(0.0, f32::max);
    assert!(
        (95f32.to_radians()..=105f32.to_radians()).contains(&knee_max),
        "knee {knee_max}"
    );
    let a0 = joints_of(&m.poses[0])[j("left_ankle")];
    let mut low = 0.0f64;
    for p in &m.poses {
        let q = joints_of(p);
        // The test skeleton's legs (0.40 + 0.42 m) match the motion's model: drift is rounding
        // plus the small hip abduction, a few centimetres at most.
        assert!(
            (q[j("left_ankle")] - a0).length() < 0.06,
            "ankle drifts {:?}",
            q[j("left_ankle")] - a0
        );
        low = low.min(q[0].y);
        // Arms hang or reach forward, never sideways (x = cos 70 deg = 0.34 throughout).
        assert!(arm_dir(p, true).x < 0.5, "{:?}", arm_dir(p, true));
    }
    assert!(low < -0.3, "pelvis sinks {low}");
    let bottom = &m.poses[m.num_frames() / 2];
    assert!(
        arm_dir(bottom, true).z > 0.9 && arm_dir(bottom, false).z > 0.9,
        "arms forward at the bottom"
    );
}

#[test]
fn wave_raises_the_right_forearm() {
    let m = motion(ProceduralKind::Wave, 30.0);
    let re = j("right_elbow");
    let (mut lo, mut hi) = (f32::MAX, f32::MIN);
    for p in &m.poses {
        let q = joints_of(p);
        assert!(q[j("right_wrist")].y > q[re].y + 0.15, "forearm up");
        assert!(q[re].y > q[j("right_shoulder")].y, "upper arm raised");
        assert!(
            q[j("left_wrist")].y < q[j("left_shoulder")].y - 0.3,
            "left arm down"
        );
        lo = lo.min(p.axis_angle[re][1]);
        hi = hi.max(p.axis_angle[re][1]);
    }
    assert!(hi - lo > 0.5, "forearm waves ({lo}..{hi})");
}

#[test]
fn sway_shifts_weight_with_feet_planted() {
    let m = motion(ProceduralKind::Sway, 30.0);
    let xs: Vec<f32> = m.poses.iter().map(|p| p.translation[0]).collect();
    let (lo, hi) = xs
        .iter()
        .fold((f32::MAX, f32::MIN), |(a, b), &x| (a.min(x), b.max(x)));
    assert!(lo < -0.05 && hi > 0.05, "pelvis shift {lo}..{hi}");
    let a0 = joints_of(&m.poses[0])[j("left_ankle")];
    for p in &m.poses {
        let d = joints_of(p)[j("left_ankle")] - a0;
        assert!(d.x.abs() < 0.02, "left foot slides {d:?}");
    }
}

#[test]
fn frame_counts_names_and_resolve() {
    let m = procedural(ProceduralKind::Walk, 30.0, None).unwrap();
    assert_eq!(m.num_frames(), 33); // round(1.1 s * 30)
    let two = procedural(ProceduralKind::Walk, 30.0, Some(66)).unwrap();
    assert!(two.looping && two.poses[33] == m.poses[0]);
    assert!(
        !procedural(ProceduralKind::Walk, 30.0, Some(40))
            .unwrap()
            .looping
    );
    for kind in ProceduralKind::ALL {
        assert_eq!(ProceduralKind::from_name(kind.name()), Some(kind));
        let r = resolve_motion(&kind.name().to_uppercase(), 24.0).unwrap();
        assert_eq!((r.fps, r.format), (24.0, MotionFormat::Procedural(kind)));
    }
    // Deterministic.
    assert_eq!(
        motion(ProceduralKind::Squat, 30.0),
        motion(ProceduralKind::Squat, 30.0)
    );
}
