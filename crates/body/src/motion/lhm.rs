//! LHM-style motions: a folder of per-frame JSON files (sorted by file name,
//! e.g. `00000.json`, `00001.json`, ...), each an object with `root_pose` [3],
//! `body_pose` [21, 3] or [63], `lhand_pose` / `rhand_pose` [15, 3] or [45],
//! `jaw_pose`, `leye_pose`, `reye_pose` [3], `trans` [3], `betas` [n] and
//! optionally `focal`, `princpt` (camera intrinsics, ignored here).
//! `root_pose`, `body_pose` and `trans` are required; missing hand, jaw and
//! eye rotations are zero. LHM's own layout keeps the frames in
//! `motion_video/NAME/smplx_params/`: the folder `NAME` is accepted too.
//!
//! LHM's parameters live in SMPL-X's camera-space convention (OpenCV: x right,
//! y down, z forward from the camera), so a person standing upright has their
//! head towards -y. We turn the posed body into the y-up canonical frame
//! rigidly by `R`, 180 degrees about x, `(x, y, z) -> (x, -y, -z)`, about the
//! origin. SMPL-X's root orientation turns the body about its pelvis rest
//! position `J0(betas)`, so the rigid turn is `R_root' = R * R_root` and
//! `t' = R (t + J0) - J0 = R t + (R - I) J0`. The loader applies `R * R_root`
//! and `R * t` and records `R` as the motion's `world_turn`; the pelvis term
//! depends on the body the motion drives and is added by
//! [`Motion::for_body`]. (The person then faces the camera's -z, i.e. towards
//! the camera, which is what a photo shows.) The files carry no frame rate:
//! the caller gives it.

use super::{check_finite, rest_frames, rotate_world, Motion, MotionFormat};
use crate::error::BodyError;
use crate::pose::Pose;
use serde_json::Value;
use std::path::{Path, PathBuf};

/// The camera-space (y down) to y-up rotation: 180 degrees about x.
pub const CAMERA_TO_Y_UP: [f32; 3] = [std::f32::consts::PI, 0.0, 0.0];

/// (key, first joint, joint count, required, expected shape text)
const POSE_KEYS: [(&str, usize, usize, bool, &str); 7] = [
    ("root_pose", 0, 1, true, "[3]"),
    ("body_pose", 1, 21, true, "[21, 3] or [63]"),
    ("jaw_pose", 22, 1, false, "[3]"),
    ("leye_pose", 23, 1, false, "[3]"),
    ("reye_pose", 24, 1, false, "[3]"),
    ("lhand_pose", 25, 15, false, "[15, 3] or [45]"),
    ("rhand_pose", 40, 15, false, "[15, 3] or [45]"),
];

/// The JSON frame files of a folder, sorted by file name.
pub fn frame_files(dir: &Path) -> Result<Vec<PathBuf>, BodyError> {
    let entries = std::fs::read_dir(dir).map_err(|e| BodyError::io(dir, e))?;
    let mut files = Vec::new();
    for e in entries {
        let p = e.map_err(|e| BodyError::io(dir, e))?.path();
        let is_json = p
            .extension()
            .and_then(|x| x.to_str())
            .is_some_and(|x| x.eq_ignore_ascii_case("json"));
        if is_json && p.is_file() {
            files.push(p);
        }
    }
    files.sort_by(|a, b| a.file_name().cmp(&b.file_name()));
    Ok(files)
}

/// The sub-folder of an LHM motion folder that holds its per-frame JSON files.
pub const LHM_PARAMS_DIR: &str = "smplx_params";

/// The JSON frame files of an LHM motion: those of `dir` itself, or else those of
/// `dir/smplx_params/` (LHM's `motion_video/NAME/` layout). Errors when neither has any.
pub fn motion_frame_files(dir: &Path) -> Result<Vec<PathBuf>, BodyError> {
    let files = frame_files(dir)?;
    if !files.is_empty() {
        return Ok(files);
    }
    let params = dir.join(LHM_PARAMS_DIR);
    if params.is_dir() {
        let files = frame_files(&params)?;
        if !files.is_empty() {
            return Ok(files);
        }
    }
    Err(BodyError::format(
        dir,
        format!(
            "no .json frame files in the folder or in its {LHM_PARAMS_DIR}/ (expected LHM \
             per-frame JSON, e.g. 00000.json)"
        ),
    ))
}

/// Reads a folder of LHM per-frame JSON files (or a folder holding them in
/// `smplx_params/`) as a motion at `fps`. `betas` come from the first frame that has them.
pub fn load_lhm_folder(dir: &Path, fps: f32) -> Result<Motion, BodyError> {
    let files = motion_frame_files(dir)?;
    load_lhm_files(dir, &files, fps)
}

/// Reads one LHM JSON file as a one-frame motion at `fps`.
pub fn load_lhm_file(path: &Path, fps: f32) -> Result<Motion, BodyError> {
    load_lhm_files(path, &[path.to_path_buf()], fps)
}

fn load_lhm_files(source: &Path, files: &[PathBuf], fps: f32) -> Result<Motion, BodyError> {
    super::check_fps(fps, &format!("fps for {}", source.display()))?;
    super::check_frames(files.len(), &source.display().to_string())?;
    let mut poses = Vec::with_capacity(files.len());
    let mut betas = None;
    for f in files {
        let (pose, b) = read_frame(f)?;
        poses.push(pose);
        if betas.is_none() {
            betas = b;
        }
    }
    rotate_world(&mut poses, CAMERA_TO_Y_UP);
    let m = Motion {
        fps,
        poses,
        betas,
        gender: None,
        format: MotionFormat::LhmJson,
        looping: false,

        world_turn: Some(CAMERA_TO_Y_UP),
    };
    m.validate()
        .map_err(|e| BodyError::format(source, e.to_string()))?;
    Ok(m)
}

/// Parses one frame file into a pose (camera convention, not yet converted) and its betas.
fn read_frame(path: &Path) -> Result<(Pose, Option<Vec<f32>>), BodyError> {
    let text = std::fs::read_to_string(path).map_err(|e| BodyError::io(path, e))?;
    let v: Value = serde_json::from_str(&text)
        .map_err(|e| BodyError::format(path, format!("invalid JSON: {e}")))?;
    let Value::Object(obj) = v else {
        return Err(BodyError::format(
            path,
            "expected a JSON object with keys root_pose, body_pose, trans, ...",
        ));
    };
    let mut pose = rest_frames(1).remove(0);
    for (key, first, count, required, shape) in POSE_KEYS {
        let Some(val) = obj.get(key) else {
            if required {
                return Err(BodyError::format(
                    path,
                    format!("missing key '{key}' (expected shape {shape})"),
                ));
            }
            continue;
        };
        let nums = numbers(path, key, val, shape)?;
        if nums.len() != 3 * count {
            return Err(BodyError::format(
                path,
                format!(
                    "key '{key}' has {} numbers, expected shape {shape}",
                    nums.len()
                ),
            ));
        }
        check_finite(path, key, &nums, 3 * count, Some(first))?;
        for (j, c) in nums.chunks_exact(3).enumerate() {
            pose.axis_angle[first + j] = [c[0], c[1], c[2]];
        }
    }
    let trans_val = obj
        .get("trans")
        .ok_or_else(|| BodyError::format(path, "missing key 'trans' (expected shape [3])"))?;
    let t = numbers(path, "trans", trans_val, "[3]")?;
    if t.len() != 3 {
        return Err(BodyError::format(
            path,
            format!("key 'trans' has {} numbers, expected shape [3]", t.len()),
        ));
    }
    check_finite(path, "trans", &t, 3, None)?;
    pose.translation = [t[0], t[1], t[2]];
    let betas = match obj.get("betas") {
        Some(b) => {
            let b = numbers(path, "betas", b, "[n]")?;
            check_finite(path, "betas", &b, b.len(), None)?;
            (!b.is_empty()).then_some(b)
        }
        None => None,
    };
    Ok((pose, betas))
}

/// The numbers of a (possibly nested) JSON array, flattened, as f32.
fn numbers(path: &Path, key: &str, v: &Value, shape: &str) -> Result<Vec<f32>, BodyError> {
    fn walk(v: &Value, out: &mut Vec<f32>) -> bool {
        match v {
            Value::Number(n) => match n.as_f64() {
                Some(x) => {
                    out.push(x as f32);
                    true
                }
                None => false,
            },
            Value::Array(a) => a.iter().all(|x| walk(x, out)),
            _ => false,
        }
    }
    let mut out = Vec::new();
    if !matches!(v, Value::Array(_)) || !walk(v, &mut out) {
        return Err(BodyError::format(
            path,
            format!("key '{key}' must be an array of numbers with shape {shape}"),
        ));
    }
    Ok(out)
}
