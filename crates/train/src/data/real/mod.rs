//! The real-video layout (crates/train/DATA.md): one folder per sequence with `video.json`,
//! `frames/`, `masks/`, `smplx/` and `cameras/`, read into a [`Sequence`] and checked whole.

pub mod cameras;
pub mod meta;
pub mod poses;

pub use cameras::{CameraFiles, CAMERAS_DIR};
pub use meta::{read_video_json, VideoMeta, VIDEO_KEYS};
pub use poses::{PoseFiles, SMPLX_DIR};

use super::check::data_err;
use super::sequence::{ImageKind, Sequence, Source};
use body::ShapeParams;
use std::path::{Path, PathBuf};
use vision::describe::GarmentDescription;

/// The metadata file of a sequence folder.
pub const VIDEO_JSON: &str = "video.json";
/// The RGB frame folder.
pub const FRAMES_DIR: &str = "frames";
/// The mask folder.
pub const MASKS_DIR: &str = "masks";
/// RGB frame extensions accepted, in order of preference.
pub const RGB_EXTENSIONS: [&str; 3] = ["png", "jpg", "jpeg"];

/// The file information of a real-video sequence.
#[derive(Debug, Clone, PartialEq)]
pub struct RealFiles {
    /// Extension of the RGB frames (`png`, `jpg` or `jpeg`; the same for every frame).
    pub rgb_ext: String,
    /// Whether `masks/garment_KKKK.png` exists for every frame.
    pub garment_masks: bool,
    /// Where the poses came from.
    pub poses: PoseFiles,
    /// Where the cameras came from.
    pub cameras: CameraFiles,
}

impl RealFiles {
    /// Path of image `kind` of frame `k` in the sequence folder `root`.
    pub fn image_path(&self, root: &Path, k: usize, kind: ImageKind) -> PathBuf {
        match kind {
            ImageKind::Rgb => root
                .join(FRAMES_DIR)
                .join(format!("rgb_{k:04}.{}", self.rgb_ext)),
            ImageKind::Person | ImageKind::Garment => root
                .join(MASKS_DIR)
                .join(format!("{}_{k:04}.png", kind.name())),
        }
    }
}

/// The description used when `video.json` has none: category `other`, not skirt-like, with
/// `source` saying it is a default.
pub fn default_description() -> GarmentDescription {
    GarmentDescription {
        category: "other".into(),
        skirt_like: false,
        colour: "unknown".into(),
        colour_rgb: [128, 128, 128],
        texture: "solid".into(),
        material: "unknown".into(),
        length: None,
        source: "default (no description in video.json)".into(),
    }
}

/// Opens and checks the sequence folder `dir` as `id`.
pub fn open_sequence(dir: &Path, id: &str) -> crate::Result<Sequence> {
    let meta = read_video_json(&dir.join(VIDEO_JSON))?;
    let fdir = dir.join(FRAMES_DIR);
    if !fdir.is_dir() {
        return Err(data_err(
            &fdir,
            "missing folder (expected frames/rgb_0000.png or .jpg, one per frame)",
        ));
    }
    let rgb_ext = rgb_extension(&fdir, meta.frames);
    let garment_masks = has_garment_masks(&dir.join(MASKS_DIR))?;
    let loaded = poses::load_poses(dir, &meta)?;
    let (view, camera_files) = cameras::load_cameras(dir, &meta, &loaded.files)?;
    let shape = match (&meta.macro_sliders, &meta.betas, loaded.betas) {
        (Some(m), _, _) => ShapeParams::Macro(*m),
        (None, Some(b), _) => ShapeParams::Betas {
            betas: b.clone(),
            expression: Vec::new(),
        },
        (None, None, Some(b)) => ShapeParams::Betas {
            betas: b,
            expression: Vec::new(),
        },
        (None, None, None) => ShapeParams::Neutral,
    };
    let poses = rigid_turn(loaded.poses, loaded.world_turn, &shape, dir)?;
    let seq = Sequence {
        id: id.to_string(),
        root: dir.to_path_buf(),
        frames: meta.frames,
        fps: meta.fps,
        views: vec![view],
        poses,
        shape,
        description: meta.description.clone().unwrap_or_else(default_description),
        input: (meta.input_frame, 0),
        source: Source::RealVideo(RealFiles {
            rgb_ext,
            garment_masks,
            poses: loaded.files,
            cameras: camera_files,
        }),
    };
    seq.verify()?;
    Ok(seq)
}

/// The poses with the world turn's pelvis term added for the built-in body (the body training
/// drives) in `shape`, so the posed body is the file's camera-space body turned rigidly, as the
/// cameras are. SMPL-X betas do not shape the built-in body: its neutral pelvis is used then.
fn rigid_turn(
    poses: Vec<body::Pose>,
    world_turn: Option<[f32; 3]>,
    shape: &ShapeParams,
    dir: &Path,
) -> crate::Result<Vec<body::Pose>> {
    if world_turn.is_none() {
        return Ok(poses);
    }
    let model = body::builtin::builtin().map_err(|e| data_err(dir, e.to_string()))?;
    let shape = match shape {
        ShapeParams::Betas { .. } => &ShapeParams::Neutral,
        s => s,
    };
    let pelvis = model
        .shape(shape)
        .map_err(|e| data_err(dir, format!("shaping the built-in body: {e}")))?
        .joints[0];
    let d = body::motion::pivot_offset(world_turn, pelvis);
    Ok(poses
        .into_iter()
        .map(|mut p| {
            p.translation = std::array::from_fn(|c| p.translation[c] + d[c]);
            p
        })
        .collect())
}

/// The extension of the first RGB frame found (`png` when there is none, so the missing-file
/// error names `rgb_0000.png`).
fn rgb_extension(fdir: &Path, frames: usize) -> String {
    (0..frames)
        .find_map(|k| {
            RGB_EXTENSIONS
                .iter()
                .find(|e| fdir.join(format!("rgb_{k:04}.{e}")).is_file())
        })
        .unwrap_or(&RGB_EXTENSIONS[0])
        .to_string()
}

/// Whether `masks/` holds garment masks (then every frame must have one).
fn has_garment_masks(mdir: &Path) -> crate::Result<bool> {
    if !mdir.is_dir() {
        return Err(data_err(
            mdir,
            "missing folder (expected masks/person_0000.png, one per frame)",
        ));
    }
    let list = |e: std::io::Error| data_err(mdir, format!("cannot list: {e}"));
    for e in std::fs::read_dir(mdir).map_err(list)? {
        let name = e.map_err(list)?.file_name();
        if name.to_string_lossy().starts_with("garment_") {
            return Ok(true);
        }
    }
    Ok(false)
}
