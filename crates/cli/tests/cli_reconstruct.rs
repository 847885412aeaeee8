//! End-to-end checks of `reconstruct`: a generated synthetic subject's photo goes in, an avatar
//! file that loads comes out (with debug pictures, with and without `--refine`); bad input
//! exits non-zero with a message naming the problem and writes nothing.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn forwardrobe() -> Command {
    Command::new(env!("CARGO_BIN_EXE_forwardrobe"))
}

/// Writes the front photo of synthetic subject `seed` (skirt, 256 px) as PNG into `dir`.
fn synthetic_photo(dir: &Path, seed: u64) -> PathBuf {
    let opts = synth::MakeOptions {
        frames: 1,
        size: 256,
        ..Default::default()
    };
    let (_, frames) =
        synth::make_subject(seed, Some(synth::GarmentKind::Skirt), Some("walk"), &opts).unwrap();
    let f = frames.iter().find(|f| f.view == 0).unwrap();
    let img = image::RgbImage::from_raw(256, 256, f.rgb.clone()).unwrap();
    let p = dir.join(format!("subject{seed}.png"));
    img.save(&p).unwrap();
    p
}

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

fn files_in(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .map(|r| {
            r.filter_map(|e| e.ok())
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

#[test]
fn reconstructs_a_synthetic_subject_and_the_avatar_loads() {
    let dir = tempfile::tempdir().unwrap();
    let photo = synthetic_photo(dir.path(), 7);
    let out = dir.path().join("out").join("alice.fwr");
    let dbg = dir.path().join("debug");
    let o = forwardrobe()
        .arg("reconstruct")
        .arg(&photo)
        .arg("-o")
        .arg(&out)
        .args([
            "--garment",
            "skirt",
            "--gaussians",
            "8000",
            "--refine",
            "10",
        ])
        .arg("--debug-dir")
        .arg(&dbg)
        .output()
        .unwrap();
    let s = text(&o);
    assert!(o.status.success(), "{s}");
    assert!(s.contains("refine 10 steps"), "{s}");
    assert!(s.contains("garment layer"), "{s}");
    let model = body::builtin::builtin().unwrap();
    let a = avatar::Avatar::load(&out, model).unwrap();
    // The 8,000 asked for, less the few on the silhouette that took the background's colour.
    assert!(
        (7840..=8000).contains(&a.total()),
        "{} Gaussians",
        a.total()
    );
    assert_eq!(a.garments.len(), 1);
    assert!(!a.garments[0].gaussians.is_empty() && !a.body.is_empty());
    let pngs = files_in(&dbg);
    assert!(
        pngs.iter().filter(|f| f.ends_with(".png")).count() >= 3,
        "{pngs:?}"
    );

    // The posed avatar as a 3DGS PLY, imported back as the static backbone (made in the
    // photo's fitted pose, which is the default of --import-pose).
    let body = avatar::CanonicalBody::new(model, &a.shape.to_params()).unwrap();
    let mut all = a.body.clone();
    all.extend(&a.garments[0].gaussians).unwrap();
    let tr = body.transforms_to(&a.pose0).unwrap();
    let (cloud, _) = all.posed_cloud(&body, &tr).unwrap();
    let ply = dir.path().join("posed.ply");
    render::write_ply(&ply, &cloud).unwrap();
    let out2 = dir.path().join("imported.fwr");
    let o = forwardrobe()
        .arg("reconstruct")
        .arg(&photo)
        .arg("-o")
        .arg(&out2)
        .args(["--garment", "skirt", "--import-ply"])
        .arg(&ply)
        .output()
        .unwrap();
    let s = text(&o);
    assert!(o.status.success(), "{s}");
    assert!(s.contains("imported PLY"), "{s}");
    let b = avatar::Avatar::load(&out2, model).unwrap();
    assert_eq!(b.total(), a.total());
    assert!(!b.garments[0].gaussians.is_empty());
}

#[test]
fn bad_inputs_fail_cleanly_without_output() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x.fwr");
    let run = |args: &[&std::ffi::OsStr]| {
        let o = forwardrobe()
            .arg("reconstruct")
            .args(args)
            .output()
            .unwrap();
        assert!(!o.status.success(), "should fail: {args:?}\n{}", text(&o));
        assert!(!out.exists(), "{} written after a failure", out.display());
        text(&o)
    };
    // Missing photo.
    let missing = dir.path().join("nobody.png");
    let s = run(&[missing.as_os_str(), "-o".as_ref(), out.as_os_str()]);
    assert!(
        s.contains("nobody.png") && s.contains("no such file"),
        "{s}"
    );
    // Not an image.
    let junk = dir.path().join("junk.png");
    std::fs::write(&junk, b"this is not a PNG").unwrap();
    let s = run(&[junk.as_os_str(), "-o".as_ref(), out.as_os_str()]);
    assert!(s.contains("junk.png"), "{s}");
    // An empty picture: no person.
    let blank = dir.path().join("blank.png");
    image::RgbImage::from_pixel(128, 128, image::Rgb([200, 200, 200]))
        .save(&blank)
        .unwrap();
    let s = run(&[blank.as_os_str(), "-o".as_ref(), out.as_os_str()]);
    assert!(s.contains("blank.png"), "{s}");
    // Bad options.
    let photo = synthetic_photo(dir.path(), 8);
    let s = run(&[
        photo.as_os_str(),
        "-o".as_ref(),
        out.as_os_str(),
        "--gaussians".as_ref(),
        "0".as_ref(),
    ]);
    assert!(s.contains("--gaussians"), "{s}");
    let s = run(&[
        photo.as_os_str(),
        "-o".as_ref(),
        out.as_os_str(),
        "--garment".as_ref(),
        "spacesuit".as_ref(),
    ]);
    assert!(s.contains("spacesuit"), "{s}");
    let s = run(&[
        photo.as_os_str(),
        "-o".as_ref(),
        out.as_os_str(),
        "--label-weights".as_ref(),
        junk.as_os_str(),
    ]);
    assert!(s.contains("junk.png"), "{s}");
    // A PLY without the 3DGS properties.
    let pts = dir.path().join("points.ply");
    let mut bytes = b"ply\nformat binary_little_endian 1.0\nelement vertex 1\n\
property float x\nproperty float y\nproperty float z\nend_header\n"
        .to_vec();
    bytes.extend_from_slice(&[0u8; 12]);
    std::fs::write(&pts, bytes).unwrap();
    let s = run(&[
        photo.as_os_str(),
        "-o".as_ref(),
        out.as_os_str(),
        "--import-ply".as_ref(),
        pts.as_os_str(),
    ]);
    assert!(s.contains("points.ply"), "{s}");
    eprintln!("PLY error: {s}");
    assert_eq!(
        files_in(dir.path())
            .iter()
            .filter(|f| f.ends_with(".fwr"))
            .count(),
        0
    );
}
