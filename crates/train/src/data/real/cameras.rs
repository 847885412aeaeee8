//! `cameras/`: one camera JSON for the whole sequence or `camera_KKKK.json` per frame (DESIGN.md
//! camera JSON), or, without the folder, per-frame cameras built from the `focal` / `princpt`
//! of LHM pose files (LHM's parameters are in camera space, so the camera is the fixed
//! 180-degree turn about x that the pose loader applies to the body).

use super::meta::VideoMeta;
use super::poses::PoseFiles;
use crate::data::check::{data_err, from_render, read_json_value, require_files};
use crate::data::sequence::ViewCameras;
use render::Camera;
use serde_json::Value;
use std::path::{Path, PathBuf};

/// The camera folder's name inside a sequence folder.
pub const CAMERAS_DIR: &str = "cameras";

/// World-to-camera matrix of LHM-derived cameras: body parameters are in OpenCV camera space
/// and read into y-up by a 180-degree rotation about x, which is its own inverse.
pub const LHM_VIEWMAT: [[f32; 4]; 4] = [
    [1.0, 0.0, 0.0, 0.0],
    [0.0, -1.0, 0.0, 0.0],
    [0.0, 0.0, -1.0, 0.0],
    [0.0, 0.0, 0.0, 1.0],
];

/// Where the cameras of a sequence were read from.
#[derive(Debug, Clone, PartialEq)]
pub enum CameraFiles {
    /// One camera JSON for every frame.
    One(PathBuf),
    /// `cameras/camera_KKKK.json` per frame.
    PerFrame(Vec<PathBuf>),
    /// Built from `focal` / `princpt` of each LHM pose file.
    FromPoses(Vec<PathBuf>),
}

impl CameraFiles {
    /// The file frame `k`'s camera came from.
    pub fn file(&self, k: usize) -> PathBuf {
        match self {
            CameraFiles::One(p) => p.clone(),
            CameraFiles::PerFrame(v) | CameraFiles::FromPoses(v) => {
                v.get(k).or(v.last()).cloned().unwrap_or_default()
            }
        }
    }
}

/// The file name of frame `k`'s camera in the per-frame form.
pub fn camera_name(k: usize) -> String {
    format!("camera_{k:04}.json")
}

/// Reads the cameras of the sequence in `dir`, each checked against `meta`'s image size.
pub(crate) fn load_cameras(
    dir: &Path,
    meta: &VideoMeta,
    poses: &PoseFiles,
) -> crate::Result<(ViewCameras, CameraFiles)> {
    let cdir = dir.join(CAMERAS_DIR);
    if !cdir.is_dir() {
        return from_poses(&cdir, meta, poses);
    }
    let json = json_files(&cdir)?;
    match json.len() {
        0 => Err(data_err(
            &cdir,
            format!(
                "holds no camera JSON (expected one camera.json, or {} ... per frame)",
                camera_name(0)
            ),
        )),
        1 => {
            let cam = load_one(&json[0], meta)?;
            Ok((ViewCameras::Fixed(cam), CameraFiles::One(json[0].clone())))
        }
        _ => {
            let files: Vec<PathBuf> = (0..meta.frames)
                .map(|k| cdir.join(camera_name(k)))
                .collect();
            require_files(&files, "camera")?;
            let cams = files
                .iter()
                .map(|p| load_one(p, meta))
                .collect::<crate::Result<Vec<_>>>()?;
            Ok((ViewCameras::PerFrame(cams), CameraFiles::PerFrame(files)))
        }
    }
}

fn json_files(cdir: &Path) -> crate::Result<Vec<PathBuf>> {
    let list = |e: std::io::Error| data_err(cdir, format!("cannot list: {e}"));
    let mut out = Vec::new();
    for e in std::fs::read_dir(cdir).map_err(list)? {
        let p = e.map_err(list)?.path();
        let is_json = p
            .extension()
            .and_then(|x| x.to_str())
            .is_some_and(|x| x.eq_ignore_ascii_case("json"));
        if is_json && p.is_file() {
            out.push(p);
        }
    }
    out.sort();
    Ok(out)
}

fn load_one(path: &Path, meta: &VideoMeta) -> crate::Result<Camera> {
    let cam = Camera::load(path).map_err(|e| from_render(e, path))?;
    check_size(path, &cam, meta)?;
    Ok(cam)
}

fn check_size(path: &Path, cam: &Camera, meta: &VideoMeta) -> crate::Result<()> {
    if (cam.width, cam.height) != (meta.width, meta.height) {
        return Err(data_err(
            path,
            format!(
                "camera is {}x{} but video.json says the frames are {}x{}",
                cam.width, cam.height, meta.width, meta.height
            ),
        ));
    }
    Ok(())
}

fn from_poses(
    cdir: &Path,
    meta: &VideoMeta,
    poses: &PoseFiles,
) -> crate::Result<(ViewCameras, CameraFiles)> {
    let PoseFiles::Lhm(files) = poses else {
        return Err(data_err(
            cdir,
            "missing folder (expected camera.json or camera_KKKK.json per frame; only LHM \
             per-frame pose JSON with 'focal' and 'princpt' can stand in for it, and smplx/ \
             holds a .npz)",
        ));
    };
    let cams = files
        .iter()
        .map(|p| lhm_camera(p, meta))
        .collect::<crate::Result<Vec<_>>>()?;
    Ok((
        ViewCameras::PerFrame(cams),
        CameraFiles::FromPoses(files.clone()),
    ))
}

/// Two numbers from `key` (a pair, or one number used twice for `focal`).
fn pair(path: &Path, v: &Value, key: &str, scalar_ok: bool) -> crate::Result<[f32; 2]> {
    let missing = || {
        data_err(
            path,
            format!(
                "no cameras/ folder, and key '{key}' (expected [x, y]) is missing or not \
                 numbers, so no camera can be built from this pose file"
            ),
        )
    };
    let x = v.get(key).ok_or_else(missing)?;
    let nums: Vec<f64> = match x {
        Value::Number(n) if scalar_ok => n.as_f64().map(|f| vec![f, f]).ok_or_else(missing)?,
        Value::Array(a) => a
            .iter()
            .map(Value::as_f64)
            .collect::<Option<Vec<_>>>()
            .ok_or_else(missing)?,
        _ => return Err(missing()),
    };
    if nums.len() != 2 {
        return Err(missing());
    }
    Ok([nums[0] as f32, nums[1] as f32])
}

fn lhm_camera(path: &Path, meta: &VideoMeta) -> crate::Result<Camera> {
    let v = read_json_value(path)?;
    let [fx, fy] = pair(path, &v, "focal", true)?;
    let [cx, cy] = pair(path, &v, "princpt", false)?;
    let cam = Camera {
        width: meta.width,
        height: meta.height,
        fx,
        fy,
        cx,
        cy,
        viewmat: LHM_VIEWMAT,
    };
    cam.validate().map_err(|e| from_render(e, path))?;
    Ok(cam)
}
