//! Shared validation helpers: error construction, file existence, image header sizes and pose
//! values, so every check of every layout words its errors alike.

use crate::error::TrainError;
use body::joints::JOINT_NAMES;
use body::{BodyError, Pose};
use render::RenderError;
use std::path::{Path, PathBuf};
use synth::SynthError;

/// A [`TrainError::Data`] for `path`.
pub(crate) fn data_err(path: impl Into<PathBuf>, msg: impl Into<String>) -> TrainError {
    TrainError::Data {
        path: path.into(),
        msg: msg.into(),
    }
}

/// `path` relative to `root` for messages (the whole path when it is not under `root`).
pub(crate) fn rel(root: &Path, path: &Path) -> String {
    path.strip_prefix(root)
        .unwrap_or(path)
        .display()
        .to_string()
}

/// Errors on the first of `paths` that is not a file, with the count of missing ones;
/// `what` names the kind of file in the message (`image`, `camera`, ...).
pub(crate) fn require_files(paths: &[PathBuf], what: &str) -> crate::Result<()> {
    let missing: Vec<&PathBuf> = paths.iter().filter(|p| !p.is_file()).collect();
    match missing.first() {
        None => Ok(()),
        Some(first) => Err(data_err(
            *first,
            format!(
                "missing {what} file ({} of {} expected {what} files are missing, this is the first)",
                missing.len(),
                paths.len()
            ),
        )),
    }
}

/// Width and height of an image from its header (nothing is decoded).
pub(crate) fn image_size(path: &Path) -> crate::Result<(u32, u32)> {
    let reader = image::ImageReader::open(path)
        .map_err(|e| data_err(path, format!("cannot open image: {e}")))?
        .with_guessed_format()
        .map_err(|e| data_err(path, format!("cannot read image: {e}")))?;
    reader
        .into_dimensions()
        .map_err(|e| data_err(path, format!("not a readable PNG/JPEG image: {e}")))
}

/// Errors naming the frame and joint of the first non-finite value of `poses`;
/// `file_of(k)` is the file frame `k` came from.
pub(crate) fn check_poses(poses: &[Pose], file_of: &dyn Fn(usize) -> PathBuf) -> crate::Result<()> {
    for (k, p) in poses.iter().enumerate() {
        if p.axis_angle.len() != JOINT_NAMES.len() {
            return Err(data_err(
                file_of(k),
                format!(
                    "frame {k}: pose has {} joints, expected {}",
                    p.axis_angle.len(),
                    JOINT_NAMES.len()
                ),
            ));
        }
        if let Some(j) = p
            .axis_angle
            .iter()
            .position(|r| r.iter().any(|x| !x.is_finite()))
        {
            return Err(data_err(
                file_of(k),
                format!(
                    "frame {k}, joint {j} ({}): rotation {:?} is not finite",
                    JOINT_NAMES[j], p.axis_angle[j]
                ),
            ));
        }
        if p.translation.iter().any(|x| !x.is_finite()) {
            return Err(data_err(
                file_of(k),
                format!(
                    "frame {k}: root translation {:?} is not finite",
                    p.translation
                ),
            ));
        }
    }
    Ok(())
}

/// A body-crate error as a data error (on its own file, else on `fallback`).
pub(crate) fn from_body(e: BodyError, fallback: &Path) -> TrainError {
    match e {
        BodyError::Io { path, source } => data_err(path, format!("cannot read: {source}")),
        BodyError::Format { path, message } => data_err(path, message),
        BodyError::Invalid(msg) => data_err(fallback, msg),
    }
}

/// A render-crate error (camera files) as a data error (on its own file, else on `fallback`).
pub(crate) fn from_render(e: RenderError, fallback: &Path) -> TrainError {
    match e {
        RenderError::Io { path, source } => data_err(path, format!("cannot read: {source}")),
        RenderError::Camera { path, msg } => {
            let path = if path.as_os_str().is_empty() {
                fallback.to_path_buf()
            } else {
                path
            };
            data_err(path, format!("camera: {msg}"))
        }
        other => data_err(fallback, other.to_string()),
    }
}

/// A synth-crate error as a data error (on its own file, else on `fallback`).
pub(crate) fn from_synth(e: SynthError, fallback: &Path) -> TrainError {
    match e {
        SynthError::Io { path, message } => data_err(path, format!("cannot read: {message}")),
        SynthError::Format { path, message } => data_err(path, message),
        SynthError::Body(b) => from_body(b, fallback),
        SynthError::Render(r) => from_render(r, fallback),
        SynthError::Invalid(msg) => data_err(fallback, msg),
    }
}

/// Reads and parses a JSON file; errors name the file.
pub(crate) fn read_json_value(path: &Path) -> crate::Result<serde_json::Value> {
    let text =
        std::fs::read_to_string(path).map_err(|e| data_err(path, format!("cannot read: {e}")))?;
    serde_json::from_str(&text).map_err(|e| data_err(path, format!("invalid JSON: {e}")))
}
