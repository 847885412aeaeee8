//! Reading every motion format (f32 and f64), the z-up / camera to y-up
//! conversions, the SMPL+H hand mapping and the native round trip.

use body::motion::rot::{angle_between, compose_aa, quat_from_aa};
use body::motion::{load_motion, load_motion_with_fps, write_native, Motion, MotionFormat};
use std::f32::consts::{FRAC_PI_2, PI};
use std::path::PathBuf;

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/motion")
        .join(name)
}

/// The generator's formula (make_fixtures.py).
fn val(k: usize, c: usize, seed: usize) -> f32 {
    (((c * 7 + seed) % 23) as f64 * 0.01 - 0.11 + 0.005 * k as f64) as f32
}

// Values are stored as f32 (or f64 rounded once to f32): equal to 1 ulp (~1e-8 at 0.1).
const EXACT: f32 = 1e-7;
// After an f64 quaternion round trip and one f32 rounding: a few ulp of values <= pi.
const ROT: f32 = 2e-6;

fn close(a: [f32; 3], b: [f32; 3], tol: f32) -> bool {
    (0..3).all(|i| (a[i] - b[i]).abs() <= tol)
}

/// Checks the joints of the split fixture's frame `k` (everything but the root).
fn check_smplx_joints(m: &Motion) {
    for k in 0..4 {
        let p = &m.poses[k];
        for j in 1..22 {
            let want = [0, 1, 2].map(|i| val(k, 3 * (j - 1) + i, 2));
            assert!(close(p.axis_angle[j], want, EXACT), "frame {k} joint {j}");
        }
        assert!(close(
            p.axis_angle[22],
            [0, 1, 2].map(|i| val(k, i, 3)),
            EXACT
        ));
        for e in 0..2 {
            let want = [0, 1, 2].map(|i| val(k, 3 * e + i, 4));
            assert!(close(p.axis_angle[23 + e], want, EXACT), "eye {e}");
        }
        for h in 0..30 {
            let want = [0, 1, 2].map(|i| val(k, 3 * h + i, 5));
            assert!(
                close(p.axis_angle[25 + h], want, EXACT),
                "frame {k} hand joint {h}"
            );
        }
    }
}

#[test]
fn amass_smplx_split_keys_f32() {
    let m = load_motion(&fixture("amass_smplx_split_f32.npz")).unwrap();
    assert_eq!(m.format, MotionFormat::AmassSmplx);
    assert_eq!((m.num_frames(), m.fps), (4, 60.0));
    assert!(!m.looping);
    assert_eq!(m.gender.as_deref(), Some("female"));
    let betas = m.betas.as_ref().unwrap();
    assert_eq!(betas.len(), 16);
    assert!((betas[3] - val(0, 3, 6)).abs() <= EXACT);
    check_smplx_joints(&m);
}

#[test]
fn amass_z_up_becomes_y_up() {
    let m = load_motion(&fixture("amass_smplx_split_f32.npz")).unwrap();
    // Frame 0: identity root and translation (0.1, 0.2, 1.0) in z-up.
    // (x, y, z) -> (x, z, -y): height along z becomes +y.
    let p0 = &m.poses[0];
    assert!(
        close(p0.translation, [0.1, 1.0, -0.2], 1e-6),
        "{:?}",
        p0.translation
    );
    assert!(
        close(p0.axis_angle[0], [-FRAC_PI_2, 0.0, 0.0], ROT),
        "{:?}",
        p0.axis_angle[0]
    );
    // Frame 1: a yaw of 0.5 about z-up's vertical becomes a yaw about y after the fixed rotation.
    let want = compose_aa([0.0, 0.5, 0.0], [-FRAC_PI_2, 0.0, 0.0]);
    let err = angle_between(m.poses[1].axis_angle[0], want);
    assert!(err < 2e-6, "root of frame 1 off by {err} rad");
    // The converted root maps the body's z-up "up" axis (z) to y-up's +y (no yaw in frame 0).
    let up = quat_from_aa(p0.axis_angle[0]) * glam::DVec3::Z;
    assert!((up - glam::DVec3::Y).length() < 1e-6, "{up:?}");
}

#[test]
fn amass_smplx_f64_compressed_matches_f32() {
    let a = load_motion(&fixture("amass_smplx_split_f32.npz")).unwrap();
    let b = load_motion(&fixture("amass_smplx_split_f64.npz")).unwrap();
    assert_eq!(b.format, MotionFormat::AmassSmplx);
    assert_eq!(b.gender.as_deref(), Some("female"), "bytes (S6) gender");
    check_smplx_joints(&b);
    for (pa, pb) in a.poses.iter().zip(&b.poses) {
        for j in 0..55 {
            // f64 -> f32 once vs f32 stored: identical up to the rotation round trip.
            assert!(close(pa.axis_angle[j], pb.axis_angle[j], ROT), "joint {j}");
        }
        assert!(close(pa.translation, pb.translation, 1e-6));
    }
}

#[test]
fn amass_smplx_poses_165_matches_split_keys() {
    let a = load_motion(&fixture("amass_smplx_split_f64.npz")).unwrap();
    let b = load_motion(&fixture("amass_smplx_poses_f64.npz")).unwrap();
    assert_eq!(b.format, MotionFormat::AmassSmplxPoses);
    assert_eq!(b.gender.as_deref(), Some("male"));
    assert_eq!(b.betas, a.betas);
    // Same numbers in the same 55-joint order: bit-identical after the same conversion.
    assert_eq!(a.poses, b.poses);
}

#[test]
fn amass_smplh_maps_hands_and_zeroes_face() {
    for name in ["amass_smplh_f32.npz", "amass_smplh_f64.npz"] {
        let m = load_motion(&fixture(name)).unwrap();
        assert_eq!(m.format, MotionFormat::AmassSmplh, "{name}");
        assert_eq!((m.num_frames(), m.fps), (4, 120.0), "mocap_framerate");
        assert_eq!(m.betas, None, "SMPL+H betas are not SMPL-X betas");
        for k in 0..4 {
            let p = &m.poses[k];
            let col = |c: usize| [0, 1, 2].map(|i| val(k, c + i, 7));
            for j in 1..22 {
                assert!(
                    close(p.axis_angle[j], col(3 * j), EXACT),
                    "{name} body joint {j}"
                );
            }
            for j in 22..25 {
                assert_eq!(p.axis_angle[j], [0.0; 3], "{name} jaw/eyes zero");
            }
            for h in 0..15 {
                assert!(
                    close(p.axis_angle[25 + h], col(66 + 3 * h), EXACT),
                    "left hand {h}"
                );
                assert!(
                    close(p.axis_angle[40 + h], col(111 + 3 * h), EXACT),
                    "right hand {h}"
                );
            }
            // Root: R * R_raw with R = -90 degrees about x.
            let want = compose_aa([-FRAC_PI_2, 0.0, 0.0], col(0));
            assert!(
                angle_between(p.axis_angle[0], want) < 2e-6,
                "{name} root {k}"
            );
        }
    }
}

#[test]
fn native_written_by_numpy() {
    let m = load_motion(&fixture("native_numpy.npz")).unwrap();
    assert_eq!(m.format, MotionFormat::Native);
    assert_eq!((m.num_frames(), m.fps), (4, 25.0));
    assert_eq!(m.betas.as_ref().map(Vec::len), Some(10));
    // Already y-up: no conversion, values exactly as stored.
    assert_eq!(m.poses[2].axis_angle[0], [0, 1, 2].map(|i| val(2, i, 8)));
    assert_eq!(
        m.poses[3].axis_angle[54],
        [0, 1, 2].map(|i| val(3, 162 + i, 8))
    );
    assert_eq!(m.poses[1].translation, [0.1, 0.2, 1.1f64 as f32]);
}

#[test]
fn native_round_trip_is_exact_and_atomic() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("walk.npz");
    let mut m = body::motion::procedural(body::motion::ProceduralKind::Walk, 30.0, None).unwrap();
    m.betas = Some(vec![0.5, -0.25, 1.0]);
    write_native(&m, &path).unwrap();
    let back = load_motion(&path).unwrap();
    assert_eq!(back.format, MotionFormat::Native);
    assert_eq!(back.poses, m.poses, "f32 stored as f32: bit-exact");
    assert_eq!((back.fps, back.looping), (30.0, true));
    assert_eq!(back.betas, m.betas);
    // Only the target is left in the folder (no temp files).
    let names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names, vec![std::ffi::OsString::from("walk.npz")]);
    // Overwriting works; a write into a missing folder fails and leaves nothing.
    write_native(&back, &path).unwrap();
    let bad = dir.path().join("no/such/dir/x.npz");
    assert!(write_native(&m, &bad).is_err());
    assert!(!bad.exists());
}

#[test]
fn lhm_folder_camera_to_y_up() {
    let m = load_motion(&fixture("lhm")).unwrap();
    assert_eq!(m.format, MotionFormat::LhmJson);
    assert_eq!(
        (m.num_frames(), m.fps),
        (3, 30.0),
        "3 JSON frames, README ignored"
    );
    assert_eq!(m.betas.as_ref().map(Vec::len), Some(10));
    for k in 0..3 {
        let p = &m.poses[k];
        for j in 1..22 {
            let want = [0, 1, 2].map(|i| val(k, 3 * (j - 1) + i, 10));
            assert!(
                close(p.axis_angle[j], want, EXACT),
                "frame {k} body joint {j}"
            );
        }
        for h in 0..15 {
            let l = [0, 1, 2].map(|i| val(k, 3 * h + i, 12));
            let r = [0, 1, 2].map(|i| val(k, 3 * h + i, 13));
            assert!(close(p.axis_angle[25 + h], l, EXACT) && close(p.axis_angle[40 + h], r, EXACT));
        }
        assert!(close(
            p.axis_angle[22],
            [0, 1, 2].map(|i| val(k, i, 14)),
            EXACT
        ));
        assert!(close(
            p.axis_angle[24],
            [0, 1, 2].map(|i| val(k, i, 16)),
            EXACT
        ));
        // 180 degrees about x: (x, y, z) -> (x, -y, -z).
        let t = [0.1, -(0.2 + 0.1 * k as f32), -3.0];
        assert!(
            close(p.translation, t, 1e-6),
            "frame {k} {:?}",
            p.translation
        );
    }
    // Identity root in camera space becomes a half turn about x.
    assert!(angle_between(m.poses[0].axis_angle[0], [PI, 0.0, 0.0]) < 2e-6);
    let m24 = load_motion_with_fps(&fixture("lhm"), 24.0).unwrap();
    assert_eq!(m24.fps, 24.0);
    let one = load_motion(&fixture("lhm/00001.json")).unwrap();
    assert_eq!(one.num_frames(), 1);
    assert_eq!(one.poses[0], m.poses[1]);
}
