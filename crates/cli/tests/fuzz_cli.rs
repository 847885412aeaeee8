//! The hostile-input suite: a corpus of bad files made here (truncated and corrupt images,
//! all-NaN and oversized PLY headers, `/dev/zero` as every kind of input, corrupt and flipped
//! `.fwr` files, npz archives that declare millions of frames or no vertices, mixed camera
//! arrays, NaN checkpoints, datasets that point outside themselves) and out-of-range options for
//! every command. Each case must end with a non-zero exit and an error of its class (a phrase
//! that names the option or the problem), within its time limit: no panic, no abort, no hang.
//! A few cases check behaviour that must succeed (a symlink output is written through).

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_forwardrobe")
}

/// One case: the arguments, the phrase its error must hold (lower case), the time limit.
struct Case {
    args: Vec<String>,
    expect: &'static str,
    limit: Duration,
}

fn case(args: &[&str], expect: &'static str) -> Case {
    Case {
        args: args.iter().map(|s| s.to_string()).collect(),
        expect,
        limit: Duration::from_secs(30),
    }
}

/// What became of a case.
enum Outcome {
    Ok,
    Failed(String),
}

fn run(c: &Case) -> Outcome {
    let t0 = Instant::now();
    let mut child = Command::new(bin())
        .args(&c.args)
        .env("RUST_BACKTRACE", "0")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if t0.elapsed() > c.limit {
            child.kill().ok();
            child.wait().ok();
            return Outcome::Failed(format!("HANG (killed after {:?})", c.limit));
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let mut err = String::new();
    let mut out = String::new();
    use std::io::Read;
    child.stderr.take().unwrap().read_to_string(&mut err).ok();
    child.stdout.take().unwrap().read_to_string(&mut out).ok();
    let text = format!("{out}{err}");
    if text.contains("panicked at") {
        return Outcome::Failed(format!("PANIC: {}", text.trim()));
    }
    match status.code() {
        None => Outcome::Failed(format!("ABORT/SIGNAL ({status}): {}", text.trim())),
        Some(0) => Outcome::Failed(format!("EXIT 0: {}", text.trim())),
        Some(_) if !text.to_lowercase().contains(c.expect) => Outcome::Failed(format!(
            "WRONG CLASS (wanted {:?}): {}",
            c.expect,
            text.trim()
        )),
        Some(_) => Outcome::Ok,
    }
}

// ---- the corpus generator ----

fn png(path: &Path, w: u32, h: u32) {
    image::RgbImage::from_pixel(w, h, image::Rgb([120, 130, 140]))
        .save(path)
        .unwrap();
}

fn truncated_jpeg(path: &Path) {
    let img = image::RgbImage::from_fn(256, 256, |x, y| {
        image::Rgb([(x % 256) as u8, (y % 256) as u8, 90])
    });
    let mut bytes = Vec::new();
    image::DynamicImage::ImageRgb8(img)
        .write_to(
            &mut std::io::Cursor::new(&mut bytes),
            image::ImageFormat::Jpeg,
        )
        .unwrap();
    std::fs::write(path, &bytes[..bytes.len() * 6 / 10]).unwrap();
}

const PLY_PROPS: [&str; 17] = [
    "x", "y", "z", "nx", "ny", "nz", "f_dc_0", "f_dc_1", "f_dc_2", "opacity", "scale_0", "scale_1",
    "scale_2", "rot_0", "rot_1", "rot_2", "rot_3",
];

fn ply_header(n: u64) -> String {
    let mut h = format!("ply\nformat binary_little_endian 1.0\nelement vertex {n}\n");
    for p in PLY_PROPS {
        h.push_str(&format!("property float {p}\n"));
    }
    h + "end_header\n"
}

fn nan_ply(path: &Path) {
    let mut b = ply_header(2000).into_bytes();
    for _ in 0..2000 * PLY_PROPS.len() {
        b.extend_from_slice(&f32::NAN.to_le_bytes());
    }
    std::fs::write(path, b).unwrap();
}

fn huge_count_ply(path: &Path) {
    let mut b = ply_header(4_000_000_000).into_bytes();
    b.extend_from_slice(&[0u8; 64]);
    std::fs::write(path, b).unwrap();
}

fn camera_json(w: u32) -> String {
    let c = w as f32 / 2.0;
    format!(
        r#"{{"width":{w},"height":{w},"K":[[{f},0,{c}],[0,{f},{c}],[0,0,1]],"viewmat":[[1,0,0,0],[0,-1,0,0],[0,0,-1,3],[0,0,0,1]]}}"#,
        f = w as f32 * 1.2
    )
}

/// One `.npy` member: little-endian f8 data under a header declaring `shape`.
fn npy(shape: &[usize], data: &[f64]) -> Vec<u8> {
    let dims: Vec<String> = shape.iter().map(|d| d.to_string()).collect();
    let shape = if dims.len() == 1 {
        format!("({},)", dims[0])
    } else {
        format!("({})", dims.join(", "))
    };
    let mut header = format!("{{'descr': '<f8', 'fortran_order': False, 'shape': {shape}, }}");
    while (10 + header.len() + 1) % 64 != 0 {
        header.push(' ');
    }
    header.push('\n');
    let mut b = b"\x93NUMPY\x01\x00".to_vec();
    b.extend_from_slice(&(header.len() as u16).to_le_bytes());
    b.extend_from_slice(header.as_bytes());
    for v in data {
        b.extend_from_slice(&v.to_le_bytes());
    }
    b
}

/// A stored (uncompressed) zip of `members`.
fn npz(path: &Path, members: &[(&str, Vec<u8>)]) {
    let mut out = Vec::new();
    let mut central = Vec::new();
    for (name, data) in members {
        let name = format!("{name}.npy");
        let mut crc = flate2::Crc::new();
        crc.update(data);
        let (crc, len, off) = (crc.sum(), data.len() as u32, out.len() as u32);
        let common = |v: &mut Vec<u8>| {
            v.extend_from_slice(&[20, 0, 0, 0, 0, 0, 0, 0, 0, 0]);
            v.extend_from_slice(&crc.to_le_bytes());
            v.extend_from_slice(&len.to_le_bytes());
            v.extend_from_slice(&len.to_le_bytes());
            v.extend_from_slice(&(name.len() as u16).to_le_bytes());
            v.extend_from_slice(&[0, 0]);
        };
        out.extend_from_slice(b"PK\x03\x04");
        common(&mut out);
        out.extend_from_slice(name.as_bytes());
        out.extend_from_slice(data);
        central.extend_from_slice(b"PK\x01\x02\x14\x00");
        common(&mut central);
        central.extend_from_slice(&[0; 8]);
        central.extend_from_slice(&[0; 4]);
        central.extend_from_slice(&off.to_le_bytes());
        central.extend_from_slice(name.as_bytes());
    }
    let (cd_off, cd_len) = (out.len() as u32, central.len() as u32);
    out.extend_from_slice(&central);
    out.extend_from_slice(b"PK\x05\x06\x00\x00\x00\x00");
    let n = members.len() as u16;
    out.extend_from_slice(&n.to_le_bytes());
    out.extend_from_slice(&n.to_le_bytes());
    out.extend_from_slice(&cd_len.to_le_bytes());
    out.extend_from_slice(&cd_off.to_le_bytes());
    out.extend_from_slice(&[0, 0]);
    std::fs::write(path, out).unwrap();
}

struct Corpus {
    dir: tempfile::TempDir,
}

impl Corpus {
    fn p(&self, name: &str) -> String {
        self.dir.path().join(name).to_string_lossy().to_string()
    }

    fn make() -> Corpus {
        let c = Corpus {
            dir: tempfile::tempdir().unwrap(),
        };
        let d = c.dir.path();
        png(&d.join("grey.png"), 64, 64);
        std::fs::write(d.join("text.png"), b"this is not an image").unwrap();
        truncated_jpeg(&d.join("truncated.jpg"));
        nan_ply(&d.join("nan.ply"));
        let mut ok = render::GaussianCloud::new(0);
        for i in 0..50 {
            ok.push(
                [i as f32 * 0.01, 0.0, 0.0],
                [1.0, 0.0, 0.0, 0.0],
                [-4.0; 3],
                2.0,
                &[0.5, 0.2, 0.1],
            )
            .unwrap();
        }
        render::write_ply(&d.join("ok.ply"), &ok).unwrap();
        huge_count_ply(&d.join("huge.ply"));
        std::fs::write(d.join("cam.json"), camera_json(64)).unwrap();
        std::fs::write(
            d.join("cams_mixed.json"),
            format!("[{},{}]", camera_json(64), camera_json(32)),
        )
        .unwrap();
        let model = body::builtin::builtin().unwrap();
        let av = avatar::animate::fixture::skirt_avatar(model, 3000, true).unwrap();
        av.save(&d.join("a.fwr"), model).unwrap();
        let good = std::fs::read(d.join("a.fwr")).unwrap();
        std::fs::write(d.join("truncated.fwr"), &good[..good.len() / 2]).unwrap();
        let mut flipped = good.clone();
        let at = flipped.len() - 1000;
        flipped[at] ^= 0x40;
        std::fs::write(d.join("flipped.fwr"), flipped).unwrap();
        std::fs::write(
            d.join("garbage.fwr"),
            (0..4096u32)
                .map(|i| (i * 7919 % 251) as u8)
                .collect::<Vec<_>>(),
        )
        .unwrap();
        // Motions: 3M frames declared in a few bytes; an fps of 1e-9.
        npz(
            &d.join("huge_frames.npz"),
            &[
                ("poses", npy(&[3_000_000, 165], &[0.0; 8])),
                ("trans", npy(&[3_000_000, 3], &[0.0; 8])),
                ("mocap_framerate", npy(&[], &[30.0])),
            ],
        );
        npz(
            &d.join("slow_fps.npz"),
            &[
                ("poses", npy(&[2, 165], &[0.0; 330])),
                ("trans", npy(&[2, 3], &[0.0; 6])),
                ("mocap_framerate", npy(&[], &[1e-9])),
            ],
        );
        // An SMPL-X model with no vertices.
        npz(
            &d.join("empty_model.npz"),
            &[
                ("v_template", npy(&[0, 3], &[])),
                ("f", npy(&[0, 3], &[])),
                ("J_regressor", npy(&[55, 0], &[])),
                ("weights", npy(&[0, 55], &[])),
                ("shapedirs", npy(&[0, 3, 10], &[])),
                ("kintree_table", npy(&[2, 55], &[0.0; 110])),
            ],
        );
        // A checkpoint with one NaN in its tensor data.
        let shipped =
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../dynamics/assets/garment_dynamics.ckpt");
        let mut bad = std::fs::read(shipped).unwrap();
        let at = bad.len() - 64;
        bad[at..at + 4].copy_from_slice(&f32::NAN.to_le_bytes());
        std::fs::write(d.join("nan.ckpt"), bad).unwrap();
        // A real-video dataset whose sequence list leaves the dataset.
        std::fs::create_dir_all(d.join("escape")).unwrap();
        std::fs::write(d.join("escape/sequences.json"), r#"["/etc", "../x"]"#).unwrap();
        std::fs::write(d.join("a_file"), b"x").unwrap();
        // A one-subject synthetic set (2 frames, 32 px) for the training and evaluation cases.
        let status = Command::new(bin())
            .args([
                "synth",
                "--subjects",
                "1",
                "--frames",
                "2",
                "--size",
                "32",
                "--views",
                "1",
                "-o",
            ])
            .arg(d.join("tiny"))
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .status()
            .unwrap();
        assert!(status.success(), "synth of the tiny set failed");
        c
    }
}

#[test]
fn hostile_inputs_and_options_end_in_clear_errors() {
    let c = Corpus::make();
    let p = |n: &str| c.p(n);
    let (a, grey, cam) = (p("a.fwr"), p("grey.png"), p("cam.json"));
    let out = |n: &str| p(&format!("out_{n}"));
    let big = "18446744073709551615";
    let cases = vec![
        // Counts and sizes out of range, refused before any allocation.
        case(
            &[
                "reconstruct",
                &grey,
                "--gaussians",
                big,
                "-o",
                &out("1.fwr"),
            ],
            "--gaussians",
        ),
        case(
            &[
                "reconstruct",
                &grey,
                "--gaussians",
                "1000000000",
                "-o",
                &out("2.fwr"),
            ],
            "--gaussians",
        ),
        case(
            &[
                "reconstruct",
                &grey,
                "--refine",
                "4000000000",
                "-o",
                &out("3.fwr"),
            ],
            "--refine",
        ),
        case(
            &["reconstruct", &grey, "--fov", "0", "-o", &out("4.fwr")],
            "--fov",
        ),
        case(
            &["reconstruct", &grey, "--fov=-5", "-o", &out("5.fwr")],
            "--fov",
        ),
        case(
            &["reconstruct", &grey, "--fov", "180", "-o", &out("6.fwr")],
            "--fov",
        ),
        case(
            &["reconstruct", &grey, "--fov", "inf", "-o", &out("7.fwr")],
            "--fov",
        ),
        case(&["eval", "continuity", "--gaussians", big], "--gaussians"),
        case(&["bench", "animate", "--gaussians", big], "--gaussians"),
        case(&["bench", "body", "--points", big], "--points"),
        case(
            &["bench", "body", "--field-resolution", "100000"],
            "--field-resolution",
        ),
        case(
            &["demo", "--gaussians", big, "--out", &out("demo1")],
            "--gaussians",
        ),
        case(
            &["demo", "--eval-size", "0", "--out", &out("demo2")],
            "--eval-size",
        ),
        case(&["motion", "info", "walk", "--fps", "1e9"], "fps"),
        case(
            &[
                "motion",
                "convert",
                "walk",
                &out("m.npz"),
                "--resample",
                "1e9",
            ],
            "resample",
        ),
        case(
            &[
                "synth",
                "--subjects",
                "4294967295",
                "--frames",
                "2",
                "-o",
                &out("s1"),
            ],
            "--subjects",
        ),
        case(
            &[
                "synth",
                "--subjects",
                "1",
                "--frames",
                "4294967295",
                "-o",
                &out("s2"),
            ],
            "--frames",
        ),
        case(
            &[
                "synth",
                "--subjects",
                "1",
                "--frames",
                "1",
                "--substeps",
                "4000000000",
                "-o",
                &out("s3"),
            ],
            "--substeps",
        ),
        case(
            &[
                "synth",
                "preview",
                "--frames",
                "4294967295",
                "-o",
                &out("p.gif"),
            ],
            "--frames",
        ),
        case(
            &[
                "animate",
                &a,
                "--motion",
                "walk",
                "--frames",
                "0",
                "-o",
                &out("a.gif"),
            ],
            "--frames",
        ),
        case(
            &[
                "animate",
                &a,
                "--motion",
                "walk",
                "--fps",
                "1e9",
                "-o",
                &out("b.gif"),
            ],
            "--fps",
        ),
        case(
            &[
                "animate",
                &a,
                "--motion",
                "walk",
                "--size",
                "100000",
                "--camera",
                "front",
                "-o",
                &out("c.gif"),
            ],
            "--size",
        ),
        case(
            &["export-web", &a, "--frames", "100000", "-o", &out("web1")],
            "--frames",
        ),
        case(
            &["export-web", &a, "--frames", "0", "-o", &out("web2")],
            "--frames",
        ),
        case(
            &["export", &a, "--format", "obj", "-o", &out("x.obj")],
            "--format",
        ),
        case(
            &["export", &a, "--format", "glb", "-o", &out("x.ply")],
            "extension",
        ),
        case(
            &[
                "export",
                &a,
                "--format",
                "ply",
                "--frame",
                "3",
                "-o",
                &out("y.ply"),
            ],
            "--frame needs --motion",
        ),
        case(
            &[
                "export",
                &a,
                "--format",
                "ply",
                "--motion",
                "walk",
                "--frame",
                "100000",
                "-o",
                &out("z.ply"),
            ],
            "--frame 100000",
        ),
        case(
            &["recolor", &a, "--colour", "#zz", "-o", &out("r.fwr")],
            "colour",
        ),
        // Bad files, each named with its problem.
        case(
            &[
                "render",
                &p("nan.ply"),
                "--camera",
                &cam,
                "-o",
                &out("r1.png"),
            ],
            "nan or infinite",
        ),
        case(
            &[
                "render",
                &p("huge.ply"),
                "--camera",
                &cam,
                "-o",
                &out("r2.png"),
            ],
            "huge.ply",
        ),
        case(
            &[
                "render",
                "/dev/zero",
                "--camera",
                &cam,
                "-o",
                &out("r3.png"),
            ],
            "not a regular file",
        ),
        case(
            &[
                "render",
                &p("ok.ply"),
                "--camera",
                "/dev/zero",
                "-o",
                &out("r4.png"),
            ],
            "not a regular file",
        ),
        case(
            &["reconstruct", &p("truncated.jpg"), "-o", &out("t.fwr")],
            "truncated",
        ),
        case(
            &["reconstruct", &p("text.png"), "-o", &out("u.fwr")],
            "text.png",
        ),
        case(
            &["reconstruct", "/dev/zero", "-o", &out("v.fwr")],
            "not a regular file",
        ),
        case(
            &[
                "reconstruct",
                &grey,
                "--import-ply",
                &p("nan.ply"),
                "-o",
                &out("w.fwr"),
            ],
            "nan or infinite",
        ),
        case(
            &[
                "animate",
                "/dev/zero",
                "--motion",
                "walk",
                "-o",
                &out("d.gif"),
            ],
            "not a regular file",
        ),
        case(
            &[
                "animate",
                &p("garbage.fwr"),
                "--motion",
                "walk",
                "-o",
                &out("e.gif"),
            ],
            "garbage.fwr",
        ),
        case(
            &[
                "animate",
                &p("truncated.fwr"),
                "--motion",
                "walk",
                "-o",
                &out("f.gif"),
            ],
            "truncated.fwr",
        ),
        case(
            &[
                "animate",
                &p("flipped.fwr"),
                "--motion",
                "walk",
                "-o",
                &out("g.gif"),
            ],
            "checksum",
        ),
        case(
            &[
                "animate",
                &a,
                "--motion",
                &p("huge_frames.npz"),
                "-o",
                &out("h.gif"),
            ],
            "huge_frames.npz",
        ),
        case(
            &["motion", "info", &p("huge_frames.npz")],
            "huge_frames.npz",
        ),
        case(
            &[
                "motion",
                "convert",
                &p("slow_fps.npz"),
                &out("n.npz"),
                "--resample",
                "30",
            ],
            "fps",
        ),
        case(
            &[
                "animate",
                &a,
                "--motion",
                "walk",
                "--camera",
                &p("cams_mixed.json"),
                "-o",
                &out("i.gif"),
            ],
            "size",
        ),
        case(
            &[
                "animate",
                &a,
                "--motion",
                "walk",
                "--model",
                &p("nan.ckpt"),
                "-o",
                &out("j.gif"),
            ],
            "nan.ckpt",
        ),
        case(
            &[
                "animate",
                &a,
                "--motion",
                "walk",
                "--model",
                "/dev/zero",
                "-o",
                &out("k.gif"),
            ],
            "not a regular file",
        ),
        case(
            &["body", "info", "--model", &p("empty_model.npz")],
            "empty_model.npz",
        ),
        case(&["body", "info", "--model", "/dev/zero"], "/dev/zero"),
        case(
            &[
                "train",
                "--data",
                &p("escape"),
                "-o",
                &out("t.ckpt"),
                "--iterations",
                "1",
            ],
            "inside the dataset",
        ),
        case(
            &[
                "train",
                "--data",
                &p("escape"),
                "--options",
                "/dev/zero",
                "-o",
                &out("u.ckpt"),
            ],
            "not a regular file",
        ),
        // Training and evaluation ranges, checked before the set is prepared.
        case(
            &[
                "train",
                "--data",
                &p("tiny"),
                "--batch",
                "4000000000",
                "-o",
                &out("b.ckpt"),
            ],
            "--batch",
        ),
        case(
            &[
                "train",
                "--data",
                &p("tiny"),
                "--iterations",
                big,
                "-o",
                &out("i.ckpt"),
            ],
            "--iterations",
        ),
        case(
            &[
                "train",
                "--data",
                &p("tiny"),
                "--lr",
                "inf",
                "-o",
                &out("l.ckpt"),
            ],
            "--lr",
        ),
        case(
            &[
                "eval",
                "--data",
                &p("tiny"),
                "--split",
                "all",
                "--canvas",
                "100000",
            ],
            "--canvas",
        ),
        // Outputs: not a regular file, or a file where a folder must go.
        case(
            &["render", &p("ok.ply"), "--camera", &cam, "-o", "/dev/full"],
            "not a regular file",
        ),
        case(
            &["export", &a, "--format", "ply", "-o", &p("a_file/x.ply")],
            "a_file",
        ),
        case(
            &[
                "reconstruct",
                &grey,
                "--debug-dir",
                &p("a_file"),
                "-o",
                &out("x.fwr"),
            ],
            "a_file",
        ),
    ];
    let t0 = Instant::now();
    let results: Vec<(usize, Outcome)> = std::thread::scope(|s| {
        let chunks: Vec<Vec<(usize, &Case)>> = (0..2)
            .map(|k| {
                cases
                    .iter()
                    .enumerate()
                    .filter(|(i, _)| i % 2 == k)
                    .collect()
            })
            .collect();
        let handles: Vec<_> = chunks
            .into_iter()
            .map(|chunk| {
                s.spawn(move || {
                    chunk
                        .into_iter()
                        .map(|(i, c)| (i, run(c)))
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().unwrap())
            .collect()
    });
    let mut failures = Vec::new();
    for (i, r) in &results {
        if let Outcome::Failed(why) = r {
            failures.push(format!("  {:?}\n    {why}", cases[*i].args));
        }
    }
    // A failed debug-dir run leaves no avatar behind.
    assert!(
        !Path::new(&out("x.fwr")).exists(),
        "a failed reconstruct left its .fwr"
    );
    testkit::notice(&format!(
        "fuzz: {} cases in {:.1} s, {} failed",
        cases.len(),
        t0.elapsed().as_secs_f64(),
        failures.len()
    ));
    assert!(
        failures.is_empty(),
        "{} of {} cases failed:\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n")
    );
}

#[test]
fn a_symlink_output_is_written_through() {
    let c = Corpus::make();
    let target = c.dir.path().join("target.ply");
    let link = c.dir.path().join("link.ply");
    std::os::unix::fs::symlink(&target, &link).unwrap();
    let out = Command::new(bin())
        .args(["export", &c.p("a.fwr"), "--format", "ply", "-o"])
        .arg(&link)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(std::fs::symlink_metadata(&link)
        .unwrap()
        .file_type()
        .is_symlink());
    assert!(std::fs::read(&target).unwrap().starts_with(b"ply\n"));
}
