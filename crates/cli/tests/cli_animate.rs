//! `forwardrobe animate` / `export-ply`: output frame count and bad inputs.

use std::process::Command;

fn forwardrobe() -> Command {
    Command::new(env!("CARGO_BIN_EXE_forwardrobe"))
}

fn fixture(dir: &std::path::Path) -> std::path::PathBuf {
    let model = body::builtin::builtin().unwrap();
    let av = avatar::animate::fixture::skirt_avatar(model, 6000, true).unwrap();
    let p = dir.join("a.fwr");
    av.save(&p, model).unwrap();
    p
}

#[test]
fn animate_writes_a_gif_with_the_right_frame_count_and_export_ply_works() {
    let dir = tempfile::tempdir().unwrap();
    let av = fixture(dir.path());
    let gif = dir.path().join("out.gif");
    let out = forwardrobe()
        .args([
            "animate",
            av.to_str().unwrap(),
            "--motion",
            "kick",
            "--frames",
            "5",
        ])
        .args([
            "--size",
            "64",
            "--camera",
            "turntable",
            "-o",
            gif.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let bytes = std::fs::read(&gif).unwrap();
    assert_eq!(avatar::animate::output::gif_frame_count(&bytes).unwrap(), 5);

    let ply = dir.path().join("f.ply");
    let out = forwardrobe()
        .args([
            "export-ply",
            av.to_str().unwrap(),
            "--motion",
            "kick",
            "--frame",
            "12",
        ])
        .args(["-o", ply.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let cloud = render::read_ply(&ply).unwrap();
    // The 6,000 Gaussians and the skirt's bridging copies (the continuity initialisation).
    let model = body::builtin::builtin().unwrap();
    let stored = avatar::Avatar::load(&av, model).unwrap();
    let animated = avatar::Animator::new(model, &stored, &avatar::AnimatorOptions::full())
        .unwrap()
        .len();
    assert!(animated > 6000);
    assert_eq!(cloud.means.len(), animated);
}

#[test]
fn animate_rejects_unknown_motions_and_unwritable_outputs() {
    let dir = tempfile::tempdir().unwrap();
    let av = fixture(dir.path());
    let gif = dir.path().join("out.gif");
    let out = forwardrobe()
        .args(["animate", av.to_str().unwrap(), "--motion", "moonwalk"])
        .args(["-o", gif.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("moonwalk") && err.contains("procedural"),
        "{err}"
    );
    assert!(!gif.exists());

    let bad = dir.path().join("no/such/folder/out.gif");
    let out = forwardrobe()
        .args(["animate", av.to_str().unwrap(), "--motion", "walk"])
        .args(["-o", bad.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("does not exist"), "{err}");

    let out = forwardrobe()
        .args([
            "export-ply",
            av.to_str().unwrap(),
            "--motion",
            "kick",
            "--frame",
            "100000",
        ])
        .args(["-o", dir.path().join("f.ply").to_str().unwrap()])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("frames"));
}

fn animate_to(
    av: &std::path::Path,
    out: &std::path::Path,
    extra: &[&str],
    path_env: Option<&str>,
) -> std::process::Output {
    let mut c = forwardrobe();
    c.args([
        "animate",
        av.to_str().unwrap(),
        "--motion",
        "kick",
        "--frames",
        "4",
    ])
    .args([
        "--size",
        "64",
        "--camera",
        "front",
        "-o",
        out.to_str().unwrap(),
    ])
    .args(extra);
    if let Some(p) = path_env {
        c.env("PATH", p);
    }
    c.output().unwrap()
}

/// With ffmpeg on PATH (`.ci/run` installs it) the MP4 is written; without it the command says
/// so and writes a GIF beside it instead.
#[test]
fn animate_writes_mp4_through_ffmpeg_or_falls_back_to_gif_with_a_message() {
    let dir = tempfile::tempdir().unwrap();
    let av = fixture(dir.path());
    let mp4 = dir.path().join("out.mp4");
    let have_ffmpeg = avatar::animate::output::ffmpeg_available();
    if have_ffmpeg {
        let out = animate_to(&av, &mp4, &[], None);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let bytes = std::fs::read(&mp4).unwrap();
        // An ISO-BMFF file: the first box is `ftyp`.
        assert_eq!(&bytes[4..8], b"ftyp");
    } else {
        eprintln!("ffmpeg not on PATH: only the fallback is exercised");
    }
    let mp4b = dir.path().join("nof.mp4");
    let out = animate_to(&av, &mp4b, &[], Some("/nonexistent"));
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let msg = String::from_utf8_lossy(&out.stderr);
    assert!(msg.contains("ffmpeg was not found"), "{msg}");
    assert!(!mp4b.exists());
    let gif = dir.path().join("nof.gif");
    let bytes = std::fs::read(&gif).unwrap();
    assert_eq!(avatar::animate::output::gif_frame_count(&bytes).unwrap(), 4);
}

/// `--baseline` animates the monolithic baseline: the same Gaussians, one layer.
#[test]
fn animate_baseline_renders_the_monolithic_avatar() {
    let dir = tempfile::tempdir().unwrap();
    let av = fixture(dir.path());
    let gif = dir.path().join("b.gif");
    let out = animate_to(&av, &gif, &["--baseline"], None);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let bytes = std::fs::read(&gif).unwrap();
    assert_eq!(avatar::animate::output::gif_frame_count(&bytes).unwrap(), 4);
    let ply = dir.path().join("b.ply");
    let out = forwardrobe()
        .args([
            "export-ply",
            av.to_str().unwrap(),
            "--motion",
            "kick",
            "--frame",
            "3",
            "--baseline",
        ])
        .args(["-o", ply.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(render::read_ply(&ply).unwrap().means.len(), 6000);
}
