//! Camera paths for animations: the photo's input camera, a turntable around the body, a fixed
//! camera, or per-frame cameras from a JSON file.

use std::path::Path;

use render::Camera;

use crate::error::{AvatarError, Result};

/// Where the frames are seen from.
#[derive(Clone, Debug, PartialEq)]
pub enum CameraPath {
    /// One camera for every frame (the input camera, a front camera or a file's camera).
    Fixed(Camera),
    /// An orbit around `target` on a horizontal circle.
    Turntable {
        /// Point looked at (world).
        target: [f32; 3],
        /// Orbit radius (m).
        radius: f32,
        /// Camera height above the target (m).
        lift: f32,
        /// Image width and height.
        size: [u32; 2],
        /// Focal length in pixels.
        focal: f32,
        /// Full turns over the animation.
        turns: f32,
    },
    /// One camera per frame (cycled when the motion is longer).
    PerFrame(Vec<Camera>),
}

impl CameraPath {
    /// A camera in front of the body (+z), framing a person of height `height` centred at
    /// `target`, image `size`.
    pub fn front(target: [f32; 3], height: f32, size: [u32; 2]) -> Result<CameraPath> {
        let (radius, focal) = framing(height, size);
        let eye = [target[0], target[1], target[2] + radius];
        let cam = Camera::look_at(eye, target, [0.0, 1.0, 0.0], size[0], size[1], focal, focal)
            .map_err(AvatarError::from)?;
        Ok(CameraPath::Fixed(cam))
    }

    /// A turntable of `turns` full turns around `target` framing a person of `height`.
    pub fn turntable(target: [f32; 3], height: f32, size: [u32; 2], turns: f32) -> CameraPath {
        let (radius, focal) = framing(height, size);
        CameraPath::Turntable {
            target,
            radius,
            lift: 0.1 * height,
            size,
            focal,
            turns,
        }
    }

    /// Cameras from a JSON file: one DESIGN.md camera object, or an array of them (per frame).
    pub fn from_file(path: &Path) -> Result<CameraPath> {
        // A camera file is a few hundred bytes a camera: 64 MB holds any real path.
        let bytes =
            common::files::read_regular(path, 64 << 20).map_err(|e| AvatarError::io(path, e))?;
        let text = String::from_utf8(bytes)
            .map_err(|_| AvatarError::format(path, "camera JSON: not UTF-8 text".to_string()))?;
        let v: serde_json::Value = serde_json::from_str(&text)
            .map_err(|e| AvatarError::format(path, format!("camera JSON: {e}")))?;
        let one = |v: &serde_json::Value| {
            Camera::from_json_str(&v.to_string(), path)
                .map_err(|e| AvatarError::format(path, format!("camera: {e}")))
        };
        match &v {
            serde_json::Value::Array(a) if a.is_empty() => Err(AvatarError::format(
                path,
                "an empty array of cameras".to_string(),
            )),
            serde_json::Value::Array(a) => {
                let cams = a.iter().map(one).collect::<Result<Vec<_>>>()?;
                let (w, h) = (cams[0].width, cams[0].height);
                if let Some(k) = cams.iter().position(|c| (c.width, c.height) != (w, h)) {
                    return Err(AvatarError::format(
                        path,
                        format!(
                            "camera {k} is {}x{}, camera 0 {w}x{h}: the frames of one animation \
                             share one image size",
                            cams[k].width, cams[k].height
                        ),
                    ));
                }
                Ok(CameraPath::PerFrame(cams))
            }
            _ => Ok(CameraPath::Fixed(one(&v)?)),
        }
    }

    /// The camera of frame `k` of `n`.
    pub fn camera(&self, k: usize, n: usize) -> Result<Camera> {
        match self {
            CameraPath::Fixed(c) => Ok(c.clone()),
            CameraPath::PerFrame(v) => Ok(v[k % v.len()].clone()),
            CameraPath::Turntable {
                target,
                radius,
                lift,
                size,
                focal,
                turns,
            } => {
                let a = std::f32::consts::TAU * turns * k as f32 / n.max(1) as f32;
                let eye = [
                    target[0] + radius * a.sin(),
                    target[1] + lift,
                    target[2] + radius * a.cos(),
                ];
                Camera::look_at(
                    eye,
                    *target,
                    [0.0, 1.0, 0.0],
                    size[0],
                    size[1],
                    *focal,
                    *focal,
                )
                .map_err(AvatarError::from)
            }
        }
    }

    /// Image size of the path's cameras.
    pub fn size(&self) -> [u32; 2] {
        match self {
            CameraPath::Fixed(c) => [c.width, c.height],
            CameraPath::PerFrame(v) => [v[0].width, v[0].height],
            CameraPath::Turntable { size, .. } => *size,
        }
    }
}

/// Orbit radius and focal length (pixels) that frame a person of `height` with margin.
fn framing(height: f32, size: [u32; 2]) -> (f32, f32) {
    let radius = 3.0;
    let extent = height.max(0.3) * 1.25;
    let focal = size[1].min(size[0]) as f32 * radius / extent;
    (radius, focal)
}
