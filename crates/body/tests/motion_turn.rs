//! A motion read from camera space (LHM JSON) or z-up (AMASS) is turned into the y-up frame
//! rigidly: the posed body equals the file's posed body rotated about the origin by the
//! documented turn. Checked against what the smplx package (0.1.28) returns for the same
//! parameters on the synthetic SMPL-X model, turned by the same rotation
//! (`fixtures/turn/make_turn_references.py` wrote the references), and on the built-in body,
//! whose pelvis rest position depends on its shape sliders.
//!
//! Tolerance 1e-4 m. The parameters are read as f32 (relative rounding 6e-8), the turn is
//! composed with the root rotation in f64 and stored back as an f32 axis-angle (about 1e-7 rad,
//! 1e-7 m at a 1 m lever), and vertices of |v| <= 4 m are f32 sums of blend and LBS terms
//! (the SMPL-X conformance test holds 1e-5 m on the same model); measured: about 1.3e-6 m.
//! The constant error the pelvis term removes is `|(R - I) J0|`: 5 mm to 7 cm on this
//! model's fixtures and up to 0.9 m on the built-in body (whose neutral pelvis sits at the
//! origin and moves by +/- 0.4 m with the sliders), so each test also checks that leaving the
//! term out fails it.

use body::motion::{load_motion, Motion};
use body::smplx::load_smplx;
use body::{BodyModel, MacroSliders, Pose, ShapeParams};
use npyz::npz::NpzArchive;
use std::path::{Path, PathBuf};

const TOL: f64 = 1e-4;

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(name)
}

fn reference(key: &str) -> Vec<f64> {
    let mut npz = NpzArchive::open(fixture("turn/turn_references.npz")).expect("references");
    npz.by_name(key)
        .expect("read")
        .unwrap_or_else(|| panic!("no key {key}"))
        .into_vec::<f64>()
        .expect("f64")
}

fn synthetic_model() -> BodyModel {
    load_smplx(&fixture("smplx/SMPLX_SYNTHETIC.npz")).expect("synthetic SMPL-X model")
}

/// The shape the file's betas give on the synthetic model (zero when the motion carries none).
fn betas_shape(m: &Motion) -> ShapeParams {
    ShapeParams::Betas {
        betas: m
            .betas
            .as_ref()
            .map(|b| b.iter().take(10).copied().collect())
            .unwrap_or_default(),
        expression: Vec::new(),
    }
}

/// The largest vertex and joint distance of every frame of `m` on `model` in `shape` to the
/// references `{prefix}_vertices` / `{prefix}_joints`, with the pelvis term added (`for_body`)
/// and without it.
fn worst_errors(model: &BodyModel, shape: &ShapeParams, m: &Motion, prefix: &str) -> [f64; 3] {
    let verts = reference(&format!("{prefix}_vertices"));
    let joints = reference(&format!("{prefix}_joints"));
    let shaped = model.shape(shape).expect("shape");
    let fitted = m.for_body(shaped.joints[0]);
    assert_eq!(fitted.world_turn, None, "for_body leaves no turn to apply");
    let nv = model.num_vertices();
    let mut worst = [0.0f64; 3];
    for k in 0..m.num_frames() {
        let posed = model.pose_shaped(&shaped, &fitted.frame(k)).expect("pose");
        let plain = model.pose_shaped(&shaped, &m.frame(k)).expect("pose");
        for (i, (v, p)) in posed.vertices.iter().zip(&plain.vertices).enumerate() {
            let r = &verts[(k * nv + i) * 3..(k * nv + i) * 3 + 3];
            worst[0] = worst[0].max(dist(v, r));
            worst[2] = worst[2].max(dist(p, r));
        }
        for (j, p) in posed.joints.iter().take(55).enumerate() {
            worst[1] = worst[1].max(dist(p, &joints[(k * 55 + j) * 3..(k * 55 + j) * 3 + 3]));
        }
    }
    worst
}

fn dist(a: &[f32; 3], b: &[f64]) -> f64 {
    (0..3)
        .map(|c| (a[c] as f64 - b[c]).powi(2))
        .sum::<f64>()
        .sqrt()
}

fn check(what: &str, m: &Motion, prefix: &str, shape: ShapeParams) {
    assert_eq!(m.num_frames(), 3, "{what}: frames");
    let [v, j, plain] = worst_errors(&synthetic_model(), &shape, m, prefix);
    println!(
        "{what}: worst vertex {v:.2e} m, joint {j:.2e} m (without the pelvis term {plain:.3} m)"
    );
    assert!(
        v < TOL && j < TOL,
        "{what}: vertex {v:.3e} m, joint {j:.3e} m"
    );
    assert!(
        plain > 10.0 * TOL,
        "{what}: the pelvis term must matter here"
    );
}

#[test]
fn lhm_folder_matches_smplx_turned_180_about_x() {
    // LHM's own layout: the folder given holds `smplx_params/`.
    let m = load_motion(&fixture("turn/lhm_video")).expect("LHM folder by its parent");
    assert_eq!(m.world_turn, Some([std::f32::consts::PI, 0.0, 0.0]));
    let shape = betas_shape(&m);
    check("LHM JSON", &m, "lhm", shape);
}

#[test]
fn amass_smplx_matches_smplx_turned_minus_90_about_x() {
    let m = load_motion(&fixture("turn/amass_smplx.npz")).expect("AMASS SMPL-X");
    assert_eq!(m.betas.as_ref().map(Vec::len), Some(10));
    let shape = betas_shape(&m);
    check("AMASS SMPL-X", &m, "amass_smplx", shape);
}

#[test]
fn amass_smplh_matches_smplx_turned_minus_90_about_x() {
    let m = load_motion(&fixture("turn/amass_smplh.npz")).expect("AMASS SMPL+H");
    assert_eq!(m.betas, None, "SMPL+H betas are not SMPL-X betas");
    check("AMASS SMPL+H", &m, "amass_smplh", betas_shape(&m));
}

#[test]
fn the_pelvis_term_survives_a_native_round_trip_and_a_resample() {
    let m = load_motion(&fixture("turn/amass_smplx.npz")).expect("AMASS SMPL-X");
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("m.npz");
    body::motion::write_native(&m, &path).expect("write");
    let back = load_motion(&path).expect("read back");
    assert_eq!(back.world_turn, m.world_turn);
    let [v, j, _] = worst_errors(&synthetic_model(), &betas_shape(&m), &back, "amass_smplx");
    assert!(
        v < TOL && j < TOL,
        "native copy: vertex {v:.3e}, joint {j:.3e}"
    );
    assert_eq!(m.resample(30.0).expect("resample").world_turn, m.world_turn);
}

/// The raw camera-space pose of one LHM frame file, as SMPL-X reads it (no turn).
fn raw_lhm_pose(path: &Path) -> Pose {
    let text = std::fs::read_to_string(path).expect("frame");
    let v: serde_json::Value = serde_json::from_str(&text).expect("json");
    let flat = |key: &str| -> Vec<f32> {
        let mut out = Vec::new();
        fn walk(v: &serde_json::Value, out: &mut Vec<f32>) {
            match v {
                serde_json::Value::Array(a) => a.iter().for_each(|x| walk(x, out)),
                x => out.push(x.as_f64().expect("number") as f32),
            }
        }
        walk(&v[key], &mut out);
        out
    };
    let mut p = Pose::rest();
    for (key, first) in [
        ("root_pose", 0),
        ("body_pose", 1),
        ("jaw_pose", 22),
        ("leye_pose", 23),
        ("reye_pose", 24),
        ("lhand_pose", 25),
        ("rhand_pose", 40),
    ] {
        for (j, c) in flat(key).chunks_exact(3).enumerate() {
            p.axis_angle[first + j] = [c[0], c[1], c[2]];
        }
    }
    let t = flat("trans");
    p.translation = [t[0], t[1], t[2]];
    p
}

#[test]
fn built_in_body_is_turned_rigidly_whatever_its_shape() {
    let model = body::builtin::builtin().expect("built-in body");
    let m = load_motion(&fixture("turn/lhm_video")).expect("LHM folder");
    let files = body::motion::lhm::motion_frame_files(&fixture("turn/lhm_video")).expect("files");
    let mut pelvis_heights = Vec::new();
    for sliders in [
        MacroSliders::default(),
        MacroSliders {
            gender: 1.0,
            height: 0.95,
            weight: 0.8,
            ..Default::default()
        },
        MacroSliders {
            gender: 0.0,
            age: 0.19,
            height: 0.1,
            ..Default::default()
        },
    ] {
        let shape = ShapeParams::Macro(sliders);
        let shaped = model.shape(&shape).expect("shape");
        pelvis_heights.push(shaped.joints[0][1]);
        let fitted = m.for_body(shaped.joints[0]);
        let (mut worst, mut plain) = (0.0f64, 0.0f64);
        for (k, f) in files.iter().enumerate() {
            let raw = model.pose_shaped(&shaped, &raw_lhm_pose(f)).expect("raw");
            let ours = model.pose_shaped(&shaped, &fitted.frame(k)).expect("ours");
            let unfitted = model.pose_shaped(&shaped, &m.frame(k)).expect("plain");
            for ((a, u), b) in ours
                .vertices
                .iter()
                .zip(&unfitted.vertices)
                .zip(&raw.vertices)
            {
                // 180 degrees about x: (x, y, z) -> (x, -y, -z).
                let r = [b[0] as f64, -b[1] as f64, -b[2] as f64];
                worst = worst.max(dist(a, &r));
                plain = plain.max(dist(u, &r));
            }
        }
        println!(
            "built-in {sliders:?}: worst vertex {worst:.2e} m (without the pelvis term {plain:.3} m)"
        );
        assert!(worst < TOL, "built-in body {sliders:?}: {worst:.3e} m");
        // The neutral shape has its pelvis at the origin (no term); the others do not.
        let j0 = shaped.joints[0];
        if j0.iter().map(|x| x * x).sum::<f32>().sqrt() > 0.01 {
            assert!(plain > 10.0 * TOL, "the pelvis term must matter: {plain}");
        }
    }
    let spread = pelvis_heights.iter().cloned().fold(f32::MIN, f32::max)
        - pelvis_heights.iter().cloned().fold(f32::MAX, f32::min);
    assert!(
        spread > 0.05,
        "the shapes must move the pelvis: {pelvis_heights:?}"
    );
}
