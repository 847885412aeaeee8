//! Sampling and resampling: slerp of joint rotations, lerp of translation,
//! wrap-around for looping motions, clamping otherwise.

use body::motion::rot::angle_between;
use body::motion::Motion;
use body::Pose;

/// Three frames at 30 fps: left_knee flexes 0, 0.2, 0.4 rad; root moves 1 m per frame along x;
/// left_shoulder turns about a mixed axis.
fn ramp() -> Motion {
    let poses = (0..3)
        .map(|k| {
            let mut p = Pose::rest();
            p.axis_angle[4] = [0.2 * k as f32, 0.0, 0.0];
            p.axis_angle[16] = [0.3 * k as f32, -0.5, 0.2 * k as f32];
            p.translation = [k as f32, 0.5, 0.0];
            p
        })
        .collect();
    Motion::new(30.0, poses).unwrap()
}

#[test]
fn doubling_fps_doubles_frames_and_interpolates_midway() {
    let m = ramp();
    assert_eq!(m.duration(), 0.1);
    let r = m.resample(60.0).unwrap();
    assert_eq!((r.num_frames(), r.fps), (6, 60.0));
    // Even frames are the originals, exactly (no interpolation at a = 0).
    for k in 0..3 {
        assert_eq!(r.poses[2 * k], m.poses[k]);
    }
    // Odd frames lie midway: a single-axis rotation interpolates linearly in angle
    // (f64 slerp, one f32 rounding: ~1e-7), translation exactly (0.5 is representable).
    let mid = &r.poses[1];
    assert!(
        (mid.axis_angle[4][0] - 0.1).abs() < 1e-6,
        "{:?}",
        mid.axis_angle[4]
    );
    assert_eq!(mid.translation, [0.5, 0.5, 0.0]);
    assert!((r.poses[3].axis_angle[4][0] - 0.3).abs() < 1e-6);
    // A mixed-axis rotation's midpoint is equidistant from both ends (geodesic midpoint).
    let (a, b, c) = (
        m.poses[0].axis_angle[16],
        mid.axis_angle[16],
        m.poses[1].axis_angle[16],
    );
    let (ab, bc, ac) = (
        angle_between(a, b),
        angle_between(b, c),
        angle_between(a, c),
    );
    assert!(
        (ab - bc).abs() < 1e-6 && (ab + bc - ac).abs() < 1e-6,
        "{ab} {bc} {ac}"
    );
    assert!(ac > 0.1, "the test rotation must actually move");
    // Past the last frame a non-looping motion holds it.
    assert_eq!(r.poses[5], m.poses[2]);
}

#[test]
fn halving_fps_keeps_every_other_frame() {
    let m = ramp().resample(60.0).unwrap();
    let back = m.resample(30.0).unwrap();
    assert_eq!(back.num_frames(), 3);
    assert_eq!(back.poses, ramp().poses);
}

#[test]
fn looping_sample_wraps_from_last_to_first() {
    let mut m = ramp();
    m.looping = true;
    // t = 2.5 frames: midway between frame 2 (x = 2) and frame 0 (x = 0).
    let p = m.sample(2.5 / 30.0);
    assert!((p.translation[0] - 1.0).abs() < 1e-6, "{:?}", p.translation);
    assert!((p.axis_angle[4][0] - 0.2).abs() < 1e-6);
    // One period later is the same pose; negative times wrap too.
    let q = m.sample(2.5 / 30.0 + m.duration());
    assert!((q.translation[0] - p.translation[0]).abs() < 1e-5);
    let n = m.sample(-0.5 / 30.0);
    assert!((n.translation[0] - 1.0).abs() < 1e-5);
    assert_eq!(m.frame(3), m.poses[0]);
    // A looping motion resampled keeps its period: 3 frames at 30 fps -> 6 at 60 fps,
    // the last one midway back to the start.
    let r = m.resample(60.0).unwrap();
    assert_eq!(r.num_frames(), 6);
    assert!((r.poses[5].translation[0] - 1.0).abs() < 1e-6);
}

#[test]
fn non_looping_sample_clamps() {
    let m = ramp();
    assert_eq!(m.sample(-1.0), m.poses[0]);
    assert_eq!(m.sample(10.0), m.poses[2]);
    assert_eq!(m.sample(f32::NAN), m.poses[0]);
    assert_eq!(m.frame(99), m.poses[2]);
    assert!(m.resample(0.0).is_err());
    assert!(m.resample(f32::INFINITY).is_err());
}
