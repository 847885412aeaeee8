//! The square, rotated region of interest a network crop is sampled from, and
//! the affine map between crop pixels and photo pixels.
//!
//! Coordinates are continuous pixel coordinates in both frames: pixel (row i,
//! col j) has its centre at (j + 0.5, i + 0.5). The crop is [`CROP`] pixels
//! square; its "up" axis (-v) points along [`Roi::up`] in the photo.

/// Side of the network's input crop in pixels.
pub const CROP: usize = 256;

/// A rotated square in photo pixels.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Roi {
    /// Centre (x, y) in photo pixels.
    pub centre: [f32; 2],
    /// Side length in photo pixels.
    pub size: f32,
    /// Rotation in radians: 0 when the crop's up axis is the photo's up
    /// (-y); positive turns the crop's up axis towards +x (clockwise on screen).
    pub rotation: f32,
}

impl Roi {
    /// The letterbox ROI of a whole `width` x `height` image: centred, side = the longer side, no rotation.
    pub fn letterbox(width: u32, height: u32) -> Roi {
        Roi {
            centre: [width as f32 * 0.5, height as f32 * 0.5],
            size: width.max(height) as f32,
            rotation: 0.0,
        }
    }

    /// The ROI that reads a `width` x `height` photo as the top half of a square twice its
    /// height, centred across: a half-body photo then fills the crop as the upper body of a
    /// full-body one would (the rows below the photo are the sampler's black fill).
    pub fn half_body(width: u32, height: u32) -> Roi {
        let size = 2.0 * height as f32;
        Roi {
            centre: [width as f32 * 0.5, height as f32],
            size,
            rotation: 0.0,
        }
    }

    /// MediaPipe's tracking ROI from the two auxiliary landmarks (photo
    /// pixels): centre at `centre`, side `2 |size_point - centre| * scale`,
    /// rotated so the crop's up axis points from `centre` to `size_point`.
    pub fn from_aux(centre: [f32; 2], size_point: [f32; 2], scale: f32) -> Roi {
        let dx = size_point[0] - centre[0];
        let dy = size_point[1] - centre[1];
        let len = (dx * dx + dy * dy).sqrt();
        // Up (0, -1) has rotation 0; (1, 0) has rotation +pi/2.
        let rotation = if len > 0.0 { dx.atan2(-dy) } else { 0.0 };
        Roi {
            centre,
            size: 2.0 * len * scale,
            rotation,
        }
    }

    /// Unit vector of the crop's up axis (-v) in the photo.
    pub fn up(&self) -> [f32; 2] {
        let (s, c) = self.rotation.sin_cos();
        [s, -c]
    }

    /// Unit vector of the crop's right axis (+u) in the photo.
    pub fn right(&self) -> [f32; 2] {
        let (s, c) = self.rotation.sin_cos();
        [c, s]
    }

    /// Photo pixels per crop pixel.
    pub fn scale(&self) -> f32 {
        self.size / CROP as f32
    }

    /// Crop coordinates (u, v) in `[0, CROP]` to photo coordinates (x, y).
    pub fn crop_to_image(&self, u: f32, v: f32) -> [f32; 2] {
        let s = self.scale();
        let a = (u - CROP as f32 * 0.5) * s;
        let b = (v - CROP as f32 * 0.5) * s;
        let r = self.right();
        let up = self.up();
        [
            self.centre[0] + a * r[0] - b * up[0],
            self.centre[1] + a * r[1] - b * up[1],
        ]
    }

    /// Photo coordinates (x, y) to crop coordinates (u, v): the inverse of [`Roi::crop_to_image`].
    pub fn image_to_crop(&self, x: f32, y: f32) -> [f32; 2] {
        let s = self.scale();
        let dx = x - self.centre[0];
        let dy = y - self.centre[1];
        let r = self.right();
        let up = self.up();
        let a = dx * r[0] + dy * r[1];
        let b = -(dx * up[0] + dy * up[1]);
        [a / s + CROP as f32 * 0.5, b / s + CROP as f32 * 0.5]
    }

    /// Rotates a vector given in crop axes (x right, y down) into photo axes.
    pub fn rotate_to_image(&self, v: [f32; 2]) -> [f32; 2] {
        let r = self.right();
        let up = self.up();
        [v[0] * r[0] - v[1] * up[0], v[0] * r[1] - v[1] * up[1]]
    }

    /// This ROI in an image scaled by `k` (photo coordinates times `k`).
    pub fn scaled(&self, k: f32) -> Roi {
        Roi {
            centre: [self.centre[0] * k, self.centre[1] * k],
            size: self.size * k,
            rotation: self.rotation,
        }
    }
}
