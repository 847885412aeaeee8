//! The hostile-input suite: a corpus of bad files made here (truncated and corrupt images,
//! all-NaN and oversized PLY headers, `/dev/zero` as every kind of input, corrupt and flipped
//! `.fwr` files, npz archives that declare millions of frames or no vertices, mixed camera
//! arrays, NaN checkpoints, datasets that point outside themselves) and out-of-range options for
//! every command. Each case must end with a non-zero exit and an error of its class (a phrase
//! that names the option or the problem), within its time limit: no panic, no abort, no hang.
//! A few cases check behaviour that must succeed (a symlink output is written through).
//! `FORWARDROBE_FUZZ_VERBOSE=1` prints each case with the last line of its message.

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
    if std::env::var_os("FORWARDROBE_FUZZ_VERBOSE").is_some() {
        let last = text.trim().lines().last().unwrap_or("").trim();
        println!("{:?}\n    -> {last}", &c.args[..c.args.len().min(3)]);
    }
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
        // Comment length, disk number, internal and external attributes.
        central.extend_from_slice(&[0; 10]);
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

/// A complete SMPL-X `.npz` of `v` vertices: every joint regressed from vertex 0, every vertex
/// skinned to the pelvis with weight `weight`, no blend shapes.
fn smplx_model(path: &Path, v: usize, weight: f64) {
    let j = body::joints::NUM_JOINTS;
    let mut kintree = vec![0.0; 2 * j];
    for (k, &p) in body::joints::JOINT_PARENTS.iter().enumerate() {
        kintree[k] = p as f64;
        kintree[j + k] = k as f64;
    }
    let mut regressor = vec![0.0; j * v];
    let mut weights = vec![0.0; v * j];
    for k in 0..j {
        if v > 0 {
            regressor[k * v] = 1.0;
        }
    }
    for vi in 0..v {
        weights[vi * j] = weight;
    }
    let faces: Vec<f64> = if v >= 3 { vec![0.0, 1.0, 2.0] } else { vec![] };
    let template: Vec<f64> = (0..v * 3).map(|i| i as f64 * 0.1).collect();
    npz(
        path,
        &[
            ("v_template", npy(&[v, 3], &template)),
            ("f", npy(&[faces.len() / 3, 3], &faces)),
            ("J_regressor", npy(&[j, v], &regressor)),
            ("weights", npy(&[v, j], &weights)),
            ("shapedirs", npy(&[v, 3, 10], &vec![0.0; v * 30])),
            (
                "posedirs",
                npy(&[v, 3, (j - 1) * 9], &vec![0.0; v * 3 * (j - 1) * 9]),
            ),
            ("kintree_table", npy(&[2, j], &kintree)),
        ],
    );
}

fn copy_tree(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        let target = to.join(e.file_name());
        if e.file_type().unwrap().is_dir() {
            copy_tree(&e.path(), &target);
        } else {
            std::fs::copy(e.path(), target).unwrap();
        }
    }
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
        // An avatar whose height slider is 50 (MakeHuman's range is [0, 1]), and one whose
        // garment layer holds no Gaussians.
        let mut tall = av.clone();
        tall.shape = avatar::canonical::ShapeJson::Macro {
            sliders: body::MacroSliders {
                height: 50.0,
                ..Default::default()
            },
        };
        tall.save(&d.join("slider50.fwr"), model).unwrap();
        let mut bare = av.clone();
        bare.garments[0].gaussians = bare.garments[0].gaussians.select(&[]);
        bare.garments[0].continuity = None;
        bare.save(&d.join("empty_garment.fwr"), model).unwrap();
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
        // SMPL-X models: one with no vertices, one whose skinning weights are all zero.
        smplx_model(&d.join("empty_model.npz"), 0, 1.0);
        smplx_model(&d.join("zero_weights.npz"), 3, 0.0);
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
        // The same set with its camera turned around: the person is behind it.
        copy_tree(&d.join("tiny"), &d.join("behind"));
        let cam_path = d.join("behind/subject_0000/cameras/view_0.json");
        let mut cam: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&cam_path).unwrap()).unwrap();
        let z = cam["viewmat"][2][3].as_f64().unwrap();
        cam["viewmat"][2][3] = serde_json::json!(-z);
        std::fs::write(&cam_path, cam.to_string()).unwrap();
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
        case(
            &[
                "demo",
                "--input",
                &p("text.png"),
                "--eval-subjects",
                "0",
                "--gaussians",
                "2000",
                "--size",
                "320",
                "--frames",
                "2",
                "--out",
                &out("demo3"),
            ],
            "text.png",
        ),
        case(&["demo", "--out", &p("escape")], "holds no earlier demo"),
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
            &[
                "animate",
                &p("slider50.fwr"),
                "--motion",
                "walk",
                "-o",
                &out("s.gif"),
            ],
            "height = 50",
        ),
        case(
            &[
                "wardrobe",
                "add",
                "--dir",
                &out("wardrobe"),
                &p("empty_garment.fwr"),
            ],
            "no gaussians",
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
            "refused before reading",
        ),
        case(
            &["motion", "info", &p("huge_frames.npz")],
            "refused before reading",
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
            "no vertices",
        ),
        case(&["body", "info", "--model", "/dev/zero"], "/dev/zero"),
        case(
            &[
                "body",
                "export-obj",
                "--model",
                &p("empty_model.npz"),
                "-o",
                &out("e.obj"),
            ],
            "no vertices",
        ),
        case(
            &["body", "info", "--model", &p("zero_weights.npz")],
            "do not sum to 1",
        ),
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
                "train",
                "--data",
                &p("behind"),
                "--iterations",
                "1",
                "-o",
                &out("behind.ckpt"),
            ],
            "behind",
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
    // A failed demo leaves no files, not even a staging folder.
    let leftovers: Vec<String> = std::fs::read_dir(c.dir.path())
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().to_string())
        .filter(|n| n.contains("demo3") || n.contains(".partial-"))
        .collect();
    assert!(leftovers.is_empty(), "a failed run left {leftovers:?}");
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

#[test]
fn an_interrupted_synth_leaves_no_staging_folder_and_a_killed_ones_is_swept() {
    let d = tempfile::tempdir().unwrap();
    let staging = |d: &Path| -> Vec<String> {
        std::fs::read_dir(d)
            .unwrap()
            .flatten()
            .map(|e| e.file_name().to_string_lossy().to_string())
            .filter(|n| n.contains(".partial-"))
            .collect()
    };
    // A folder a killed run left behind (a PID beyond Linux's 2^22 limit runs no process).
    std::fs::create_dir(d.path().join(".set.partial-4294967294")).unwrap();
    let child = Command::new(bin())
        .args([
            "synth",
            "--subjects",
            "3",
            "--frames",
            "40",
            "--size",
            "128",
            "-o",
        ])
        .arg(d.path().join("set"))
        .env("RUST_BACKTRACE", "0")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let own = format!(".set.partial-{}", child.id());
    let t0 = Instant::now();
    while !staging(d.path()).contains(&own) {
        assert!(
            t0.elapsed() < Duration::from_secs(20),
            "no staging folder appeared"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    assert_eq!(
        staging(d.path()),
        vec![own],
        "the stale folder was not swept"
    );
    let killed = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    let out = child.wait_with_output().unwrap();
    assert_eq!(
        out.status.code(),
        Some(130),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stderr).contains("interrupted"));
    assert!(staging(d.path()).is_empty(), "{:?}", staging(d.path()));
    assert!(!d.path().join("set").exists());
}
