//! Pinhole camera in the OpenCV convention (x right, y down, looking down +z) and its JSON form.

use std::path::Path;

use glam::{Mat3, Vec3};
use serde::{Deserialize, Serialize};

use crate::error::{RenderError, Result};

/// A pinhole camera: image size, intrinsics in pixels and a world-to-camera matrix.
#[derive(Clone, Debug, PartialEq)]
pub struct Camera {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Focal length along x in pixels.
    pub fx: f32,
    /// Focal length along y in pixels.
    pub fy: f32,
    /// Principal point x in pixels.
    pub cx: f32,
    /// Principal point y in pixels.
    pub cy: f32,
    /// World-to-camera 4x4 matrix, row-major (`viewmat[row][col]`).
    pub viewmat: [[f32; 4]; 4],
}

/// On-disk camera JSON (see DESIGN.md).
#[derive(Serialize, Deserialize)]
#[allow(non_snake_case)]
struct CameraFile {
    width: u32,
    height: u32,
    K: [[f64; 3]; 3],
    viewmat: [[f64; 4]; 4],
}

impl Camera {
    /// A camera at `eye` looking at `target` with world `up`, OpenCV axes, principal point at the image centre.
    pub fn look_at(
        eye: [f32; 3],
        target: [f32; 3],
        up: [f32; 3],
        width: u32,
        height: u32,
        fx: f32,
        fy: f32,
    ) -> Result<Camera> {
        let eye = Vec3::from(eye);
        let fwd = Vec3::from(target) - eye;
        let right = fwd.cross(Vec3::from(up));
        if !(fwd.length() > 1e-12 && right.length() > 1e-12) {
            return Err(RenderError::Invalid(
                "Camera::look_at: eye equals target or up is parallel to the view direction".into(),
            ));
        }
        let z = fwd.normalize();
        let x = right.normalize();
        let y = z.cross(x);
        let r = [x, y, z];
        let mut viewmat = [[0.0f32; 4]; 4];
        for (i, row) in r.iter().enumerate() {
            viewmat[i] = [row.x, row.y, row.z, -row.dot(eye)];
        }
        viewmat[3] = [0.0, 0.0, 0.0, 1.0];
        let cam = Camera {
            width,
            height,
            fx,
            fy,
            cx: width as f32 * 0.5,
            cy: height as f32 * 0.5,
            viewmat,
        };
        cam.validate()?;
        Ok(cam)
    }

    /// The 3x3 world-to-camera rotation (row-major).
    pub fn rotation(&self) -> [[f32; 3]; 3] {
        let v = &self.viewmat;
        [
            [v[0][0], v[0][1], v[0][2]],
            [v[1][0], v[1][1], v[1][2]],
            [v[2][0], v[2][1], v[2][2]],
        ]
    }

    /// The world-to-camera translation.
    pub fn translation(&self) -> [f32; 3] {
        [self.viewmat[0][3], self.viewmat[1][3], self.viewmat[2][3]]
    }

    /// Camera centre in world space, `-R^T t`.
    pub fn centre(&self) -> [f32; 3] {
        let r = self.rotation();
        let t = self.translation();
        let mut c = [0.0f32; 3];
        for (j, cj) in c.iter_mut().enumerate() {
            *cj = -(r[0][j] * t[0] + r[1][j] * t[1] + r[2][j] * t[2]);
        }
        c
    }

    /// Checks sizes, intrinsics and that the rotation is orthonormal.
    pub fn validate(&self) -> Result<()> {
        let bad = |msg: String| RenderError::Camera {
            path: Default::default(),
            msg,
        };
        if self.width == 0 || self.height == 0 || self.width > 16384 || self.height > 16384 {
            return Err(bad(format!(
                "width/height: expected 1..=16384, got {}x{}",
                self.width, self.height
            )));
        }
        for (name, v) in [("fx", self.fx), ("fy", self.fy)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(bad(format!(
                    "K {name}: expected a positive finite number, got {v}"
                )));
            }
        }
        for (name, v) in [("cx", self.cx), ("cy", self.cy)] {
            if !v.is_finite() {
                return Err(bad(format!("K {name}: expected a finite number, got {v}")));
            }
        }
        if self.viewmat.iter().flatten().any(|v| !v.is_finite()) {
            return Err(bad("viewmat: expected finite numbers".into()));
        }
        if self.viewmat[3] != [0.0, 0.0, 0.0, 1.0] {
            return Err(bad(format!(
                "viewmat: expected last row [0,0,0,1], got {:?}",
                self.viewmat[3]
            )));
        }
        let r = self.rotation();
        let m = Mat3::from_cols_array_2d(&r).transpose();
        let err = (m * m.transpose() - Mat3::IDENTITY)
            .to_cols_array()
            .iter()
            .fold(0.0f32, |a, v| a.max(v.abs()));
        if err > 1e-3 || m.determinant() < 0.0 {
            return Err(bad(format!(
                "viewmat: expected a rotation in the upper-left 3x3 (orthonormal, det +1), off by {err:.2e}, det {:.3}",
                m.determinant()
            )));
        }
        Ok(())
    }

    /// Parses the DESIGN.md camera JSON; `path` is only used in error messages.
    pub fn from_json_str(s: &str, path: &Path) -> Result<Camera> {
        let f: CameraFile = serde_json::from_str(s).map_err(|e| RenderError::Camera {
            path: path.to_path_buf(),
            msg: format!(
                "{e} (expected {{\"width\": W, \"height\": H, \"K\": 3x3 array, \"viewmat\": 4x4 array}})"
            ),
        })?;
        let k = f.K;
        if k[0][1] != 0.0 || k[1][0] != 0.0 || k[2] != [0.0, 0.0, 1.0] {
            return Err(RenderError::Camera {
                path: path.to_path_buf(),
                msg: format!("K: expected [[fx,0,cx],[0,fy,cy],[0,0,1]], got {k:?}"),
            });
        }
        let mut viewmat = [[0.0f32; 4]; 4];
        for (dst, src) in viewmat.iter_mut().zip(f.viewmat.iter()) {
            for (d, s) in dst.iter_mut().zip(src.iter()) {
                *d = *s as f32;
            }
        }
        let cam = Camera {
            width: f.width,
            height: f.height,
            fx: k[0][0] as f32,
            fy: k[1][1] as f32,
            cx: k[0][2] as f32,
            cy: k[1][2] as f32,
            viewmat,
        };
        cam.validate().map_err(|e| match e {
            RenderError::Camera { msg, .. } => RenderError::Camera {
                path: path.to_path_buf(),
                msg,
            },
            other => other,
        })?;
        Ok(cam)
    }

    /// Reads a camera JSON file.
    pub fn load(path: &Path) -> Result<Camera> {
        // One camera is a few hundred bytes; 1 MB bounds a hostile input (`/dev/zero`).
        let io = |source| RenderError::Io {
            path: path.to_path_buf(),
            source,
        };
        let bytes = common::files::read_regular(path, 1 << 20).map_err(io)?;
        let s = String::from_utf8(bytes).map_err(|_| {
            io(std::io::Error::new(
                std::io::ErrorKind::InvalidData,
                "not UTF-8 text",
            ))
        })?;
        Camera::from_json_str(&s, path)
    }

    /// The DESIGN.md JSON text of this camera.
    pub fn to_json_string(&self) -> String {
        let f = CameraFile {
            width: self.width,
            height: self.height,
            K: [
                [self.fx as f64, 0.0, self.cx as f64],
                [0.0, self.fy as f64, self.cy as f64],
                [0.0, 0.0, 1.0],
            ],
            viewmat: self.viewmat.map(|r| r.map(|v| v as f64)),
        };
        // Serialising plain numbers cannot fail.
        serde_json::to_string_pretty(&f).unwrap_or_default()
    }

    /// Writes the camera JSON atomically (temp file + rename).
    pub fn save(&self, path: &Path) -> Result<()> {
        crate::write_atomic(path, self.to_json_string().as_bytes())
    }
}
