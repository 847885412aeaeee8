//! Every broken motion input gives an error naming the file and the key or
//! expected shape, never a panic.

use body::motion::{load_motion, procedural, resolve_motion, ProceduralKind};
use std::path::PathBuf;

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/motion")
        .join(name)
}

/// Loads `name`, expects an error, and checks its message has every `needle`.
fn expect_err(name: &str, needles: &[&str]) -> String {
    let msg = match load_motion(&fixture(name)) {
        Ok(m) => panic!(
            "{name} loaded ({} frames), expected an error",
            m.num_frames()
        ),
        Err(e) => e.to_string(),
    };
    for n in needles {
        assert!(msg.contains(n), "error for {name} lacks {n:?}: {msg}");
    }
    msg
}

#[test]
fn truncated_npz() {
    expect_err("bad_truncated.npz", &["bad_truncated.npz", ".npz"]);
}

#[test]
fn wrong_shape_names_key_and_expected_shape() {
    expect_err(
        "bad_wrong_shape.npz",
        &["bad_wrong_shape.npz", "'pose_body'", "[4, 60]", "[4, 63]"],
    );
    expect_err(
        "bad_poses_shape.npz",
        &["bad_poses_shape.npz", "'poses'", "[4, 100]", "165", "156"],
    );
    expect_err(
        "bad_frame_count.npz",
        &["bad_frame_count.npz", "'trans'", "[3, 3]", "[4, 3]"],
    );
}

#[test]
fn nan_names_key_frame_and_joint() {
    expect_err(
        "bad_nan.npz",
        &[
            "bad_nan.npz",
            "'pose_body'",
            "frame 2",
            "joint 4 (left_knee)",
            "NaN",
        ],
    );
}

#[test]
fn missing_key() {
    expect_err(
        "bad_missing_trans.npz",
        &["bad_missing_trans.npz", "missing key 'trans'", "[4, 3]"],
    );
}

#[test]
fn unknown_layout_lists_keys_and_layouts() {
    expect_err(
        "bad_unknown_layout.npz",
        &[
            "bad_unknown_layout.npz",
            "unknown key layout",
            "bar, foo",
            "root_orient",
            "poses [N,156]",
            "full_pose",
        ],
    );
}

#[test]
fn zero_fps() {
    expect_err(
        "bad_zero_fps.npz",
        &["bad_zero_fps.npz", "'mocap_frame_rate'", "> 0"],
    );
}

#[test]
fn not_a_motion_file_and_missing_file() {
    expect_err(
        "bad_not_motion.bin",
        &["bad_not_motion.bin", "not a motion file"],
    );
    expect_err("does_not_exist.npz", &["does_not_exist.npz"]);
}

#[test]
fn lhm_bad_frames() {
    expect_err("bad_lhm_json", &["00001.json", "invalid JSON"]);
    expect_err(
        "bad_lhm_shape",
        &["00001.json", "'body_pose'", "60 numbers", "[21, 3] or [63]"],
    );
    expect_err(
        "bad_lhm_missing",
        &["00001.json", "missing key 'root_pose'", "[3]"],
    );
    expect_err(
        "bad_lhm_type",
        &["00001.json", "'trans'", "array of numbers", "[3]"],
    );
}

#[test]
fn empty_folder_and_empty_file() {
    let dir = tempfile::tempdir().unwrap();
    let msg = load_motion(dir.path()).unwrap_err().to_string();
    assert!(
        msg.contains("no .json") && msg.contains(&*dir.path().to_string_lossy()),
        "{msg}"
    );
    let f = dir.path().join("empty.npz");
    std::fs::write(&f, b"").unwrap();
    let msg = load_motion(&f).unwrap_err().to_string();
    assert!(msg.contains("empty.npz") && msg.contains("empty"), "{msg}");
}

#[test]
fn every_truncation_of_a_valid_file_is_an_error_not_a_panic() {
    let dir = tempfile::tempdir().unwrap();
    for name in ["amass_smplx_split_f32.npz", "amass_smplx_split_f64.npz"] {
        let bytes = std::fs::read(fixture(name)).unwrap();
        for cut in (1..bytes.len()).step_by(37) {
            let p = dir.path().join("cut.npz");
            std::fs::write(&p, &bytes[..cut]).unwrap();
            let r = load_motion(&p);
            assert!(r.is_err(), "{name} cut at {cut} of {} loaded", bytes.len());
            assert!(r.unwrap_err().to_string().contains("cut.npz"));
        }
    }
}

#[test]
fn bad_procedural_requests() {
    let msg = resolve_motion("moonwalk", 30.0).unwrap_err().to_string();
    assert!(
        msg.contains("moonwalk") && msg.contains("walk, twirl, sway, kick, squat, wave"),
        "{msg}"
    );
    let msg = body::motion::procedural_named("jig", 30.0, None)
        .unwrap_err()
        .to_string();
    assert!(msg.contains("jig") && msg.contains("squat"), "{msg}");
    assert_eq!(
        body::motion::procedural_named("Kick", 30.0, None)
            .unwrap()
            .num_frames(),
        60
    );
    assert!(procedural(ProceduralKind::Walk, 0.0, None).is_err());
    assert!(procedural(ProceduralKind::Walk, f32::NAN, None).is_err());
    assert!(procedural(ProceduralKind::Walk, 30.0, Some(0)).is_err());
    let m = body::motion::Motion::new(30.0, vec![]);
    assert!(m.is_err(), "zero frames");
    let mut p = body::Pose::rest();
    p.axis_angle[7][1] = f32::INFINITY;
    let msg = body::motion::Motion::new(30.0, vec![body::Pose::rest(), p])
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("frame 1") && msg.contains("left_ankle"),
        "{msg}"
    );
}
