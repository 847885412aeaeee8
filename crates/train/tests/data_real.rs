//! The real-video layout (crates/train/DATA.md): a tiny sequence written here opens and loads,
//! sets of sequences and their split, and every bad input is a data error naming its file.

use npyz::WriterBuilder;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use train::data::real::CameraFiles;
use train::data::{ImageKind, Layout, Source, TrainSet, ViewCameras};
use train::TrainError;

const W: u32 = 32;
const H: u32 = 32;
const N: usize = 4;

/// How the test sequence is written.
#[derive(Clone, Copy)]
struct Opts {
    jpg: bool,
    garment: bool,
    cameras: Cams,
    npz: bool,
}

#[derive(Clone, Copy, PartialEq)]
enum Cams {
    One,
    PerFrame,
    FromPoses,
}

impl Default for Opts {
    fn default() -> Self {
        Opts {
            jpg: false,
            garment: true,
            cameras: Cams::One,
            npz: false,
        }
    }
}

fn camera_json(w: u32, h: u32) -> Value {
    json!({
        "width": w, "height": h,
        "K": [[40.0, 0.0, 16.0], [0.0, 40.0, 16.0], [0.0, 0.0, 1.0]],
        "viewmat": [[1.0, 0.0, 0.0, 0.0], [0.0, -1.0, 0.0, 0.0], [0.0, 0.0, -1.0, 3.0], [0.0, 0.0, 0.0, 1.0]]
    })
}

fn write_json(path: &Path, v: &Value) {
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    std::fs::write(path, serde_json::to_string_pretty(v).unwrap()).unwrap();
}

fn rgb_image(w: u32, h: u32, k: usize) -> image::RgbImage {
    image::RgbImage::from_fn(w, h, |x, y| {
        image::Rgb([(x * 8) as u8, (y * 8) as u8, (k * 40) as u8])
    })
}

fn write_rgb(path: &Path, w: u32, h: u32, k: usize) {
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    rgb_image(w, h, k).save(path).unwrap();
}

fn write_mask(path: &Path, w: u32, h: u32, x0: u32) {
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    image::GrayImage::from_fn(w, h, |x, _| image::Luma([if x >= x0 { 255 } else { 0 }]))
        .save(path)
        .unwrap();
}

fn lhm_frame(k: usize) -> Value {
    json!({
        "root_pose": [0.0, 0.0, 0.0],
        "body_pose": vec![[0.1 * k as f64, 0.0, 0.0]; 21],
        "lhand_pose": vec![0.0; 45],
        "rhand_pose": vec![0.0; 45],
        "jaw_pose": [0.0, 0.0, 0.0],
        "trans": [0.0, 0.2, 3.0],
        "betas": [0.5, -0.25, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        "focal": [40.0, 41.0],
        "princpt": [16.0, 15.5]
    })
}

fn description() -> Value {
    json!({"category": "skirt", "skirt_like": true, "colour": "red", "colour_rgb": [200, 30, 40],
           "texture": "solid", "material": "cotton", "length": "knee"})
}

fn video_json() -> Value {
    json!({"fps": 30, "frames": N, "width": W, "height": H, "input": {"frame": 1},
           "description": description()})
}

fn rgb_path(dir: &Path, k: usize, ext: &str) -> PathBuf {
    dir.join("frames").join(format!("rgb_{k:04}.{ext}"))
}

fn mask_path(dir: &Path, what: &str, k: usize) -> PathBuf {
    dir.join("masks").join(format!("{what}_{k:04}.png"))
}

fn write_npz_motion(path: &Path, full_pose: &[f32], n: usize) {
    let mut npz = npyz::npz::NpzWriter::new(std::io::Cursor::new(Vec::new()));
    let mut put = |name: &str, shape: &[u64], data: &[f32]| {
        let mut w = npz
            .array::<f32>(name, Default::default())
            .unwrap()
            .default_dtype()
            .shape(shape)
            .begin_nd()
            .unwrap();
        w.extend(data.iter().copied()).unwrap();
        w.finish().unwrap();
    };
    put("full_pose", &[n as u64, 165], full_pose);
    put("transl", &[n as u64, 3], &vec![0.0; 3 * n]);
    put("fps", &[1], &[30.0]);
    let bytes = npz.zip_writer().finish().unwrap().into_inner();
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    std::fs::write(path, bytes).unwrap();
}

fn write_sequence(dir: &Path, o: Opts) {
    write_json(&dir.join("video.json"), &video_json());
    let ext = if o.jpg { "jpg" } else { "png" };
    for k in 0..N {
        write_rgb(&rgb_path(dir, k, ext), W, H, k);
        write_mask(&mask_path(dir, "person", k), W, H, 8);
        if o.garment {
            write_mask(&mask_path(dir, "garment", k), W, H, 16);
        }
        if !o.npz {
            write_json(
                &dir.join("smplx").join(format!("{k:05}.json")),
                &lhm_frame(k),
            );
        }
        if o.cameras == Cams::PerFrame {
            write_json(
                &dir.join("cameras").join(format!("camera_{k:04}.json")),
                &camera_json(W, H),
            );
        }
    }
    if o.npz {
        let mut fp = vec![0.0f32; 165 * N];
        for k in 0..N {
            fp[k * 165 + 3] = 0.2 * k as f32;
        }
        write_npz_motion(&dir.join("smplx").join("motion.npz"), &fp, N);
    }
    if o.cameras == Cams::One {
        write_json(&dir.join("cameras").join("camera.json"), &camera_json(W, H));
    }
}

fn err_of(dir: &Path) -> String {
    match TrainSet::open(dir) {
        Ok(_) => panic!("{} opened, expected an error", dir.display()),
        Err(e @ TrainError::Data { .. }) => e.to_string(),
        Err(e) => panic!("expected TrainError::Data, got {e:?}"),
    }
}

/// Writes a good sequence, breaks it with `mutate`, and checks the open error names `needles`.
fn expect_err(mutate: impl Fn(&Path), needles: &[&str]) {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("seq");
    write_sequence(&dir, Opts::default());
    mutate(&dir);
    let e = err_of(&dir);
    eprintln!("{e}");
    for n in needles {
        assert!(e.contains(n), "error {e:?} should mention {n:?}");
    }
}

#[test]
fn a_sequence_opens_and_loads() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("seq");
    write_sequence(&dir, Opts::default());
    let set = TrainSet::open(&dir).unwrap();
    assert_eq!(set.layout, Layout::RealVideo);
    assert_eq!(set.sequences.len(), 1);
    assert_eq!(set.train().len(), 1);
    assert!(set.test().is_empty());
    let s = &set.sequences[0];
    assert_eq!(s.id, "seq");
    assert_eq!((s.frames, s.fps), (N, 30.0));
    assert_eq!(s.input, (1, 0));
    assert_eq!(s.num_views(), 1);
    let cam = s.camera(0, 3).unwrap();
    assert_eq!((cam.width, cam.height, cam.fx, cam.cx), (W, H, 40.0, 16.0));
    assert_eq!(cam.viewmat[2][3], 3.0);
    assert!(!s.views[0].is_per_frame());
    assert_eq!(s.poses.len(), N);
    // Body joints are kept as written; the root turns into the y-up frame.
    assert!((s.poses[2].axis_angle[1][0] - 0.2).abs() < 1e-6);
    assert!((s.poses[2].translation[1] + 0.2).abs() < 1e-6);
    match &s.shape {
        body::ShapeParams::Betas { betas, .. } => assert_eq!(betas[..2], [0.5, -0.25]),
        other => panic!("shape {other:?}"),
    }
    assert_eq!(s.description.category, "skirt");
    assert!(s.description.skirt_like);
    assert_eq!(s.description.length.as_deref(), Some("knee"));
    assert_eq!(s.targets().len(), N - 1);
    assert!(!s.targets().contains(&(1, 0)));
    let f = s.load_frame(0, 2).unwrap();
    assert_eq!((f.width, f.height, f.pixels()), (W, H, 1024));
    assert_eq!(f.rgb.len(), 3 * 1024);
    // Pixel (row 3, col 5) = [40, 24, 80] / 255.
    let i = (3 * W as usize + 5) * 3;
    assert!((f.rgb[i] - 40.0 / 255.0).abs() < 1e-6);
    assert!((f.rgb[i + 1] - 24.0 / 255.0).abs() < 1e-6);
    assert!((f.rgb[i + 2] - 80.0 / 255.0).abs() < 1e-6);
    assert_eq!((f.person[7], f.person[8]), (0.0, 1.0));
    let g = f.garment.as_ref().unwrap();
    assert_eq!((g[15], g[16]), (0.0, 1.0));
    let input = s.load_input().unwrap();
    assert!((input.rgb[2] - 40.0 / 255.0).abs() < 1e-6);
    assert!(s.load_frame(1, 0).is_err() && s.load_frame(0, N).is_err());
    assert!(s
        .image_path(0, 3, ImageKind::Person)
        .unwrap()
        .ends_with("masks/person_0003.png"));
}

#[test]
fn a_set_of_sequences_with_its_split() {
    let tmp = tempfile::tempdir().unwrap();
    let root = tmp.path();
    write_sequence(&root.join("seq_a"), Opts::default());
    write_sequence(
        &root.join("seq_b"),
        Opts {
            jpg: true,
            garment: false,
            cameras: Cams::PerFrame,
            npz: true,
        },
    );
    write_sequence(
        &root.join("seq_c"),
        Opts {
            cameras: Cams::FromPoses,
            ..Default::default()
        },
    );
    // No split.json: everything is train, sub-folders in name order.
    let set = TrainSet::open(root).unwrap();
    let ids: Vec<&str> = set.sequences.iter().map(|s| s.id.as_str()).collect();
    assert_eq!(ids, ["seq_a", "seq_b", "seq_c"]);
    assert_eq!(set.train().len(), 3);

    let b = set.get("seq_b").unwrap();
    assert!(!b.has_garment_masks());
    assert!(b.views[0].is_per_frame());
    assert!((b.poses[3].axis_angle[1][0] - 0.6).abs() < 1e-6);
    assert_eq!(b.shape, body::ShapeParams::Neutral);
    let f = b.load_frame(0, 1).unwrap();
    assert!(f.garment.is_none());
    assert_eq!(f.rgb.len(), 3 * 1024);
    let Source::RealVideo(files) = &b.source else {
        panic!("not real video")
    };
    assert_eq!(files.rgb_ext, "jpg");

    let c = set.get("seq_c").unwrap();
    let cam = c.camera(0, 2).unwrap();
    assert_eq!((cam.fx, cam.fy, cam.cx, cam.cy), (40.0, 41.0, 16.0, 15.5));
    assert_eq!(cam.viewmat[1][1], -1.0);
    let Source::RealVideo(files) = &c.source else {
        panic!("not real video")
    };
    assert!(matches!(files.cameras, CameraFiles::FromPoses(_)));
    c.load_frame(0, 3).unwrap();

    // A list and a split.
    write_json(&root.join("sequences.json"), &json!(["seq_c", "seq_a"]));
    write_json(
        &root.join("split.json"),
        &json!({"train": ["seq_a"], "test": ["seq_c"]}),
    );
    let set = TrainSet::open(root).unwrap();
    assert_eq!(set.sequences.len(), 2);
    assert_eq!(set.train()[0].id, "seq_a");
    assert_eq!(set.test()[0].id, "seq_c");

    // A split naming an unknown or doubled sequence.
    write_json(
        &root.join("split.json"),
        &json!({"train": ["seq_a"], "test": ["seq_z"]}),
    );
    let e = err_of(root);
    assert!(e.contains("split.json") && e.contains("seq_z"), "{e}");
    write_json(
        &root.join("split.json"),
        &json!({"train": ["seq_a"], "test": ["seq_a"]}),
    );
    let e = err_of(root);
    assert!(e.contains("split.json") && e.contains("both"), "{e}");
    write_json(&root.join("split.json"), &json!({"train": "seq_a"}));
    assert!(err_of(root).contains("split.json"));
    // A listed folder without video.json.
    std::fs::remove_file(root.join("split.json")).unwrap();
    write_json(&root.join("sequences.json"), &json!(["seq_a", "seq_y"]));
    let e = err_of(root);
    assert!(e.contains("seq_y") && e.contains("video.json"), "{e}");
}

#[test]
fn unknown_layout_says_what_was_looked_for() {
    let tmp = tempfile::tempdir().unwrap();
    let e = err_of(tmp.path());
    for n in [
        "unknown dataset layout",
        "dataset.json",
        "video.json",
        "sequences.json",
    ] {
        assert!(e.contains(n), "{e}");
    }
    let e = err_of(&tmp.path().join("absent"));
    assert!(e.contains("absent") && e.contains("no such folder"), "{e}");
}

#[test]
fn missing_frames_name_the_first_and_the_count() {
    expect_err(
        |d| {
            std::fs::remove_file(rgb_path(d, 2, "png")).unwrap();
            std::fs::remove_file(mask_path(d, "person", 3)).unwrap();
        },
        &["rgb_0002.png", "2 of 12"],
    );
    // Garment masks are all or none.
    expect_err(
        |d| std::fs::remove_file(mask_path(d, "garment", 1)).unwrap(),
        &["garment_0001.png", "1 of 12"],
    );
    expect_err(
        |d| std::fs::remove_dir_all(d.join("masks")).unwrap(),
        &["masks", "missing folder"],
    );
}

#[test]
fn mask_and_frame_sizes_must_agree() {
    expect_err(
        |d| write_mask(&mask_path(d, "person", 1), 16, 16, 4),
        &["person_0001.png", "16x16", "rgb_0001.png", "32x32"],
    );
    expect_err(
        |d| {
            write_rgb(&rgb_path(d, 2, "png"), 30, 32, 2);
            write_mask(&mask_path(d, "person", 2), 30, 32, 8);
            write_mask(&mask_path(d, "garment", 2), 30, 32, 8);
        },
        &["rgb_0002.png", "30x32", "camera.json", "32x32"],
    );
    expect_err(
        |d| write_json(&d.join("cameras").join("camera.json"), &camera_json(40, 32)),
        &["camera.json", "40x32", "video.json"],
    );
    expect_err(
        |d| std::fs::write(rgb_path(d, 3, "png"), b"not a png").unwrap(),
        &["rgb_0003.png"],
    );
}

#[test]
fn bad_poses_name_file_frame_and_joint() {
    // A value that overflows f32 becomes inf (JSON has no NaN).
    expect_err(
        |d| {
            let mut f = lhm_frame(1);
            f["body_pose"][3][1] = json!(1e300);
            write_json(&d.join("smplx").join("00001.json"), &f);
        },
        &["00001.json", "frame 1:", "body_pose", "joint 4 (left_knee)"],
    );
    expect_err(
        |d| {
            std::fs::remove_dir_all(d.join("smplx")).unwrap();
            let mut fp = vec![0.0f32; 165 * N];
            fp[2 * 165 + 3 * 4 + 1] = f32::NAN;
            write_npz_motion(&d.join("smplx").join("motion.npz"), &fp, N);
        },
        &["motion.npz", "frame 2", "joint 4"],
    );
    // Pose counts.
    expect_err(
        |d| std::fs::remove_file(d.join("smplx").join("00003.json")).unwrap(),
        &["smplx", "3 pose files", "4 frames"],
    );
    expect_err(
        |d| {
            std::fs::remove_dir_all(d.join("smplx")).unwrap();
            write_npz_motion(&d.join("smplx").join("motion.npz"), &vec![0.0; 165 * 5], 5);
        },
        &["motion.npz", "5 poses for 4 frames"],
    );
    expect_err(
        |d| {
            let mut f = lhm_frame(2);
            f.as_object_mut().unwrap().remove("body_pose");
            write_json(&d.join("smplx").join("00002.json"), &f);
        },
        &["00002.json", "body_pose"],
    );
    expect_err(
        |d| std::fs::write(d.join("smplx").join("00000.json"), "{ not json").unwrap(),
        &["00000.json", "JSON"],
    );
    expect_err(
        |d| std::fs::remove_dir_all(d.join("smplx")).unwrap(),
        &["smplx", "missing folder"],
    );
}

#[test]
fn bad_json_keys_name_the_file_and_key() {
    let edit = |f: fn(&mut serde_json::Map<String, Value>)| {
        move |d: &Path| {
            let mut v = video_json();
            f(v.as_object_mut().unwrap());
            write_json(&d.join("video.json"), &v);
        }
    };
    expect_err(
        edit(|o| {
            o.remove("fps");
        }),
        &["video.json", "missing key 'fps'"],
    );
    expect_err(
        edit(|o| {
            o.insert("frames".into(), json!("four"));
        }),
        &["video.json", "'frames'", "\"four\""],
    );
    expect_err(
        edit(|o| {
            o.insert("input".into(), json!({"frame": 9}));
        }),
        &["video.json", "'input'"],
    );
    expect_err(
        edit(|o| {
            o.insert("fsp".into(), json!(30));
        }),
        &["video.json", "unknown key 'fsp'"],
    );
    expect_err(
        edit(|o| {
            o.insert("description".into(), json!({"category": "cape"}));
        }),
        &["video.json", "description"],
    );
    expect_err(
        |d| std::fs::write(d.join("video.json"), "[1, 2").unwrap(),
        &["video.json", "invalid JSON"],
    );
    expect_err(
        |d| {
            let mut c = camera_json(W, H);
            c.as_object_mut().unwrap().remove("K");
            write_json(&d.join("cameras").join("camera.json"), &c);
        },
        &["camera.json", "K"],
    );
    // Cameras from the poses need focal and princpt in every pose file.
    expect_err(
        |d| {
            std::fs::remove_dir_all(d.join("cameras")).unwrap();
            let mut f = lhm_frame(3);
            f.as_object_mut().unwrap().remove("princpt");
            write_json(&d.join("smplx").join("00003.json"), &f);
        },
        &["00003.json", "princpt"],
    );
}

#[test]
fn load_checks_again_what_changed_after_open() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("seq");
    write_sequence(&dir, Opts::default());
    let set = TrainSet::open(&dir).unwrap();
    let s = &set.sequences[0];
    std::fs::write(rgb_path(&dir, 1, "png"), b"garbage").unwrap();
    let e = s.load_frame(0, 1).unwrap_err().to_string();
    assert!(e.contains("rgb_0001.png"), "{e}");
    write_mask(&mask_path(&dir, "garment", 2), 16, 32, 4);
    let e = s.load_frame(0, 2).unwrap_err().to_string();
    assert!(e.contains("garment_0002.png") && e.contains("16x32"), "{e}");
    std::fs::remove_file(mask_path(&dir, "person", 3)).unwrap();
    let e = s.load_frame(0, 3).unwrap_err().to_string();
    assert!(e.contains("person_0003.png"), "{e}");
    let _ = ViewCameras::Fixed(s.camera(0, 0).unwrap().clone());
}
