//! `smplx/`: the per-frame SMPL-X parameters of a real-video sequence, either an LHM-style folder
//! of per-frame JSON files (one per frame, sorted by name) or one motion `.npz`.

use super::meta::VideoMeta;
use crate::data::check::{data_err, from_body};
use body::motion::lhm::{frame_files, load_lhm_folder};
use body::Pose;
use std::path::{Path, PathBuf};

/// The pose folder's name inside a sequence folder.
pub const SMPLX_DIR: &str = "smplx";

/// Where the poses of a sequence were read from.
#[derive(Debug, Clone, PartialEq)]
pub enum PoseFiles {
    /// LHM per-frame JSON files, frame `k` from element `k`.
    Lhm(Vec<PathBuf>),
    /// One motion `.npz` holding every frame.
    Npz(PathBuf),
}

impl PoseFiles {
    /// The file frame `k`'s pose came from.
    pub fn file(&self, k: usize) -> PathBuf {
        match self {
            PoseFiles::Lhm(files) => files.get(k).or(files.last()).cloned().unwrap_or_default(),
            PoseFiles::Npz(p) => p.clone(),
        }
    }
}

/// Poses read from `smplx/`.
#[derive(Debug, Clone)]
pub(crate) struct LoadedPoses {
    /// One pose per frame, y-up canonical frame, as [`body::motion::Motion::poses`]: the
    /// pelvis term of the world turn is still to be added for the body that is driven.
    pub poses: Vec<Pose>,
    /// The world turn the loader applied ([`body::motion::Motion::world_turn`]).
    pub world_turn: Option<[f32; 3]>,
    /// Shape coefficients the files carry.
    pub betas: Option<Vec<f32>>,
    /// Where they came from.
    pub files: PoseFiles,
}

/// Reads `dir/smplx/`, checking there is exactly one pose per frame of `meta`.
pub(crate) fn load_poses(dir: &Path, meta: &VideoMeta) -> crate::Result<LoadedPoses> {
    let sdir = dir.join(SMPLX_DIR);
    if !sdir.is_dir() {
        return Err(data_err(
            &sdir,
            "missing folder (expected LHM per-frame SMPL-X JSON files, or one motion .npz)",
        ));
    }
    let json = frame_files(&sdir).map_err(|e| from_body(e, &sdir))?;
    let npz = npz_files(&sdir)?;
    match (json.is_empty(), npz.len()) {
        (false, 0) => load_json(&sdir, json, meta),
        (true, 1) => load_npz(&npz[0], meta),
        (true, 0) => Err(data_err(
            &sdir,
            "holds no .json frame files and no .npz motion (expected LHM per-frame JSON, e.g. \
             00000.json, or one motion .npz)",
        )),
        (true, n) => Err(data_err(
            &sdir,
            format!("holds {n} .npz files, expected one motion .npz (or LHM per-frame JSON)"),
        )),
        (false, _) => Err(data_err(
            &sdir,
            "holds both .json frame files and a .npz motion; keep one of the two",
        )),
    }
}

fn npz_files(sdir: &Path) -> crate::Result<Vec<PathBuf>> {
    let entries =
        std::fs::read_dir(sdir).map_err(|e| data_err(sdir, format!("cannot list: {e}")))?;
    let mut out = Vec::new();
    for e in entries {
        let p = e
            .map_err(|e| data_err(sdir, format!("cannot list: {e}")))?
            .path();
        let is_npz = p
            .extension()
            .and_then(|x| x.to_str())
            .is_some_and(|x| x.eq_ignore_ascii_case("npz"));
        if is_npz && p.is_file() {
            out.push(p);
        }
    }
    out.sort();
    Ok(out)
}

fn load_json(sdir: &Path, files: Vec<PathBuf>, meta: &VideoMeta) -> crate::Result<LoadedPoses> {
    if files.len() != meta.frames {
        return Err(data_err(
            sdir,
            format!(
                "{} pose files (.json) for {} frames (video.json 'frames'); one per frame expected",
                files.len(),
                meta.frames
            ),
        ));
    }
    let m = load_lhm_folder(sdir, meta.fps).map_err(|e| frame_error(from_body(e, sdir), &files))?;
    Ok(LoadedPoses {
        poses: m.poses,
        world_turn: m.world_turn,
        betas: m.betas,
        files: PoseFiles::Lhm(files),
    })
}

/// Words an error of one LHM file with the sequence frame it holds (the loader counts frames
/// within the file, always frame 0).
fn frame_error(e: crate::TrainError, files: &[PathBuf]) -> crate::TrainError {
    match e {
        crate::TrainError::Data { path, msg } => match files.iter().position(|f| *f == path) {
            Some(k) => {
                let msg = format!("frame {k}: {}", msg.replacen(" frame 0,", "", 1));
                crate::TrainError::Data { path, msg }
            }
            None => crate::TrainError::Data { path, msg },
        },
        other => other,
    }
}

fn load_npz(path: &Path, meta: &VideoMeta) -> crate::Result<LoadedPoses> {
    let m = body::motion::load_motion_with_fps(path, meta.fps).map_err(|e| from_body(e, path))?;
    if m.num_frames() != meta.frames {
        return Err(data_err(
            path,
            format!(
                "{} poses for {} frames (video.json 'frames'); one per frame expected",
                m.num_frames(),
                meta.frames
            ),
        ));
    }
    if (m.fps - meta.fps).abs() > 1e-3 * meta.fps {
        return Err(data_err(
            path,
            format!(
                "motion is at {} fps but video.json says {} fps",
                m.fps, meta.fps
            ),
        ));
    }
    Ok(LoadedPoses {
        poses: m.poses,
        world_turn: m.world_turn,
        betas: m.betas,
        files: PoseFiles::Npz(path.to_path_buf()),
    })
}
