//! End-to-end checks of the `body` and `demo` commands: outputs exist and
//! parse, bad input exits non-zero with a clear message and writes nothing.

use std::process::Command;

fn forwardrobe() -> Command {
    Command::new(env!("CARGO_BIN_EXE_forwardrobe"))
}

#[test]
fn body_info_prints_the_builtin_summary() {
    let out = forwardrobe().args(["body", "info"]).output().unwrap();
    assert!(out.status.success());
    let s = String::from_utf8_lossy(&out.stdout);
    assert!(
        s.contains("builtin-makehuman-v1") && s.contains("55 (SMPL-X order)"),
        "{s}"
    );
}

#[test]
fn export_obj_writes_a_posed_mesh() {
    let dir = tempfile::tempdir().unwrap();
    let obj = dir.path().join("kick.obj");
    let out = forwardrobe()
        .args([
            "body",
            "export-obj",
            "--motion",
            "kick",
            "--frame",
            "30",
            "-o",
        ])
        .arg(&obj)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(&obj).unwrap();
    let verts = obj_vertices(&text);
    assert_eq!(verts.len(), 17278);
    assert!(text.lines().filter(|l| l.starts_with("f ")).count() > 20000);
    // At the top of the kick a foot is well in front of the body (z > 0.4 m).
    assert!(verts.iter().any(|v| v[2] > 0.4), "no vertex far in front");
}

#[test]
fn bad_model_file_fails_cleanly_without_output() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("SMPLX_BROKEN.npz");
    std::fs::write(&bad, b"not a zip").unwrap();
    let obj = dir.path().join("out.obj");
    let out = forwardrobe()
        .args(["body", "export-obj", "--model"])
        .arg(&bad)
        .args(["--motion", "walk", "-o"])
        .arg(&obj)
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("SMPLX_BROKEN.npz"), "{err}");
    assert!(!obj.exists());
}

#[test]
fn frame_out_of_range_fails_cleanly_without_output() {
    let dir = tempfile::tempdir().unwrap();
    let obj = dir.path().join("out.obj");
    let out = forwardrobe()
        .args([
            "body",
            "export-obj",
            "--motion",
            "walk",
            "--frame",
            "100000",
            "-o",
        ])
        .arg(&obj)
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("frame 100000"), "{err}");
    assert!(!obj.exists());
}

#[test]
fn demo_writes_its_outputs() {
    let dir = tempfile::tempdir().unwrap();
    let out = forwardrobe()
        .args([
            "demo",
            "--gaussians",
            "5000",
            "--size",
            "320",
            "--frames",
            "6",
        ])
        .args([
            "--eval-frames",
            "8",
            "--eval-size",
            "96",
            "--eval-gaussians",
            "3000",
        ])
        .arg("--out")
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    let index = dir.path().join("index.html");
    assert!(
        stdout.contains(&index.display().to_string()),
        "the demo does not print where its report is: {stdout}"
    );
    for f in [
        "body_rest_regions.png",
        "walk_008.png",
        "kick_030.png",
        "kick_030.obj",
        "input_skirt.png",
        "input_trousers.png",
        "reconstruct_skirt/labels_input_view.png",
        "reconstruct_trousers/labels_input_view.png",
        "continuity.json",
    ] {
        let p = dir.path().join(f);
        assert!(p.exists(), "{f} missing");
    }
    let img = image::open(dir.path().join("walk_008.png"))
        .unwrap()
        .to_rgb8();
    assert_eq!(img.dimensions(), (320, 320));
    // The body covers part of the white background: some pixels are clearly not white.
    let coloured = img
        .pixels()
        .filter(|p| p.0.iter().any(|&c| c < 200))
        .count();
    assert!(coloured > 500 && coloured < 320 * 320 / 2, "{coloured}");
    // The built-in skirt photo reconstructs into an avatar with a body layer and a garment
    // asset, and the file validates on load.
    let model = body::builtin::builtin().unwrap();
    let load = |name: &str| avatar::asset::Avatar::load(&dir.path().join(name), model).unwrap();
    let av = load("skirt.fwr");
    assert_eq!(av.garments.len(), 1);
    let n_garment = av.garments[0].gaussians.len();
    let n_body = av.body.len();
    // The 5,000 asked for, less the few on the silhouette that took the background's colour in
    // the refinement (under 2 %).
    assert!(
        (4900..=5000).contains(&(n_body + n_garment)),
        "{n_body} + {n_garment} Gaussians"
    );
    assert!(
        n_garment > 250 && n_garment < 2500,
        "garment layer {n_garment} of 5000"
    );
    // The garments swapped both ways: each swapped avatar loads and wears the other's garment.
    for (name, category) in [
        ("trousers_person_in_skirt.fwr", "skirt"),
        ("skirt_person_in_trousers.fwr", "trousers"),
    ] {
        let av = load(name);
        assert_eq!(av.garments.len(), 1, "{name}");
        assert_eq!(av.garments[0].description.category, category, "{name}");
        assert!(!av.body.is_empty(), "{name}");
    }
    // The report links every animation (GIF and contact sheet), and they exist.
    let html = std::fs::read_to_string(&index).unwrap();
    for stem in [
        "skirt_kick",
        "trousers_walk",
        "skirt_red_twirl",
        "trousers_person_in_skirt_kick",
        "skirt_person_in_trousers_walk",
    ] {
        for f in [format!("{stem}.gif"), format!("{stem}_sheet.png")] {
            assert!(
                html.contains(&format!("src=\"{f}\"")),
                "index.html lacks {f}"
            );
            assert!(dir.path().join(&f).is_file(), "{f} missing");
        }
    }
    let gif = std::fs::read(dir.path().join("skirt_kick.gif")).unwrap();
    assert!(gif.starts_with(b"GIF8"), "skirt_kick.gif is not a GIF");
    // The continuity table is in the report, one row per variant.
    for row in [
        "baseline",
        "no_seam_closing",
        "no_skin_requery",
        "no_composition",
        "full",
    ] {
        assert!(
            html.contains(&format!("<tr><td>{row}</td>")),
            "no {row} row"
        );
    }
    check_continuity_values(&dir.path().join("continuity.json"));
}

/// The values of `eval continuity`'s table (as the demo writes it) within their bounds: every
/// row measured the same frames, the split fraction is a fraction, the garment PSNR and SSIM
/// are those of a rendered garment (PSNR 8-60 dB: below 8 the garment is not drawn, above 60
/// it would be a copy of the truth; SSIM in (0, 1]), the per-motion rows of the only motion
/// equal the overall rows, and the continuity initialisation splits the skirt no more than the
/// monolithic baseline does (the paper's claim, Sec. 3.3).
fn check_continuity_values(path: &std::path::Path) {
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let names = [
        "baseline",
        "no_seam_closing",
        "no_skin_requery",
        "no_composition",
        "full",
    ];
    let field = |row: &serde_json::Value, k: &str| {
        row[k]
            .as_f64()
            .unwrap_or_else(|| panic!("{k} missing in {row}"))
    };
    let frames = field(&json["all"]["full"], "frames");
    assert!(frames >= 1.0, "no frames measured");
    for name in names {
        let row = &json["all"][name];
        assert_eq!(field(row, "frames"), frames, "{name}: frames");
        let split = field(row, "split_fraction");
        assert!((0.0..=1.0).contains(&split), "{name}: split {split}");
        let psnr = field(row, "garment_psnr");
        assert!((8.0..=60.0).contains(&psnr), "{name}: garment PSNR {psnr}");
        let ssim = field(row, "garment_ssim");
        assert!(ssim > 0.0 && ssim <= 1.0, "{name}: garment SSIM {ssim}");
        assert_eq!(
            &json[name], row,
            "{name}: the top-level row is the overall one"
        );
        assert_eq!(&json["kick"][name], row, "{name}: one motion, kick");
    }
    let (full, base) = (
        field(&json["all"]["full"], "split_fraction"),
        field(&json["all"]["baseline"], "split_fraction"),
    );
    assert!(full <= base, "full splits {full}, the baseline {base}");
    // Issue 21: the closing bridges the gap with copies instead of needles (the 4x stretch
    // left 5 in this run's setting, 146 on `eval continuity`'s two kick subjects), so none is
    // left; the copies are counted.
    let needles = field(&json["all"]["full"], "needles");
    assert_eq!(needles, 0.0, "the closing left {needles} needles");
    assert!(
        field(&json["all"]["full"], "garment_gaussians")
            > field(&json["all"]["no_seam_closing"], "garment_gaussians"),
        "no bridging copies were added"
    );
}

/// The `v x y z` lines of an OBJ file.
fn obj_vertices(text: &str) -> Vec<[f32; 3]> {
    text.lines()
        .filter_map(|l| l.strip_prefix("v "))
        .map(|l| {
            let v: Vec<f32> = l.split_whitespace().map(|x| x.parse().unwrap()).collect();
            [v[0], v[1], v[2]]
        })
        .collect()
}

fn body_fixture(rel: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../body/tests/fixtures")
        .join(rel)
}

/// The user's path of issue 25: an SMPL-X `.npz` model driven by an LHM folder given by its
/// parent (`NAME/` holding `smplx_params/`), one frame exported as OBJ, equals what the smplx
/// package returns for that frame turned 180 degrees about x (to 1e-4 m, f32 arithmetic and
/// the OBJ's 6 decimals; `crates/body/tests/motion_turn.rs` holds the same at 1.3e-6 m).
#[test]
fn export_obj_of_an_lhm_folder_matches_the_smplx_package_turned() {
    let dir = tempfile::tempdir().unwrap();
    let obj = dir.path().join("f1.obj");
    let out = forwardrobe()
        .args(["body", "export-obj", "--frame", "1", "--model"])
        .arg(body_fixture("smplx/SMPLX_SYNTHETIC.npz"))
        .arg("--motion")
        .arg(body_fixture("turn/lhm_video"))
        .arg("-o")
        .arg(&obj)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let verts = obj_vertices(&std::fs::read_to_string(&obj).unwrap());
    let mut npz = npyz::npz::NpzArchive::open(body_fixture("turn/turn_references.npz")).unwrap();
    let reference: Vec<f64> = npz
        .by_name("lhm_vertices")
        .unwrap()
        .unwrap()
        .into_vec()
        .unwrap();
    assert_eq!(verts.len(), 1500);
    let worst = verts
        .iter()
        .enumerate()
        .map(|(i, v)| {
            let r = &reference[(1500 + i) * 3..(1500 + i) * 3 + 3];
            (0..3)
                .map(|c| (v[c] as f64 - r[c]).powi(2))
                .sum::<f64>()
                .sqrt()
        })
        .fold(0.0, f64::max);
    assert!(worst < 1e-4, "worst vertex {worst:.3e} m");
}

#[test]
fn motion_info_reads_both_lhm_layouts() {
    for rel in ["turn/lhm_video", "turn/lhm_video/smplx_params"] {
        let out = forwardrobe()
            .args(["motion", "info", "--json"])
            .arg(body_fixture(rel))
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{rel}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(v["frames"], 3, "{rel}: {v}");
    }
}

/// Runs `line` (words split at spaces, `OUT` replaced by a path in a fresh folder) and asserts
/// it fails without a panic, with an error naming each of `names`, and writes nothing.
fn assert_refused(line: &str, names: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x");
    let o = out.to_str().unwrap();
    let args: Vec<&str> = line
        .split(' ')
        .map(|w| if w == "OUT" { o } else { w })
        .collect();
    let r = forwardrobe().args(&args).output().unwrap();
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(!r.status.success(), "{line}: accepted");
    assert!(!err.contains("panicked"), "{line}: {err}");
    assert!(
        names.iter().all(|n| err.contains(n)),
        "{line}: the error does not name {names:?}: {err}"
    );
    assert!(!out.exists(), "{line}: wrote output");
}

/// Flags a command would ignore are refused by name before any work (issue 23): each of
/// these fails at argument parsing, naming both flags, and writes nothing.
#[test]
fn flags_that_would_be_ignored_are_refused() {
    for (line, names) in [
        (
            "reconstruct p.png -o OUT --import-ply a.ply --gaussians 5",
            ["--gaussians", "--import-ply"],
        ),
        (
            "reconstruct p.png -o OUT --import-ply a.ply --seed 5",
            ["--seed", "--import-ply"],
        ),
        (
            "animate a.fwr --motion kick -o OUT --model m.ckpt --no-dynamics",
            ["--model", "--no-dynamics"],
        ),
        (
            "animate a.fwr --motion kick -o OUT --model m.ckpt --baseline",
            ["--model", "--baseline"],
        ),
        (
            "parse p.png -o OUT --garment skirt --vlm-endpoint http://x --vlm-model m",
            ["--garment", "--vlm-endpoint"],
        ),
    ] {
        assert_refused(line, &names);
    }
}

/// A Gaussian count past the limit is refused by name, at once, in every command that takes
/// one (it used to overflow a capacity and panic).
#[test]
fn huge_gaussian_counts_are_refused_before_any_work() {
    let huge = "18446744073709551615";
    for line in [
        format!("reconstruct p.png -o OUT --gaussians {huge}"),
        format!("eval continuity --gaussians {huge}"),
        format!("demo --out OUT --gaussians {huge}"),
        format!("bench body --points {huge}"),
    ] {
        assert_refused(&line, &[huge, "4000000"]);
    }
}

/// Options out of their stated range are refused by name before any work.
#[test]
fn out_of_range_options_are_refused() {
    for fov in ["0", "180", "inf", "NaN"] {
        let line = format!("reconstruct p.png -o OUT --fov {fov}");
        assert_refused(&line, &["--fov", "5..=150"]);
        let line = format!("parse p.png -o OUT --fov {fov}");
        assert_refused(&line, &["--fov", "5..=150"]);
    }
    assert_refused(
        "demo --out OUT --eval-size 0",
        &["--eval-size", "--eval-subjects 0"],
    );
    assert_refused("animate a.fwr --motion kick -o OUT --frames 0", &["a.fwr"]);
}
