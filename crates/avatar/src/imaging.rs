//! Small image-space helpers: projecting points with a camera, bilinear sampling of photos and
//! masks (pixel centres at +0.5, DESIGN.md), conversions to and from 8-bit images.

use render::Camera;

/// A camera reduced to what projection needs.
#[derive(Clone, Copy, Debug)]
pub struct Projector {
    r: [[f32; 3]; 3],
    t: [f32; 3],
    fx: f32,
    fy: f32,
    cx: f32,
    cy: f32,
    /// Image width.
    pub width: usize,
    /// Image height.
    pub height: usize,
}

impl Projector {
    /// From a camera.
    pub fn new(c: &Camera) -> Self {
        Projector {
            r: c.rotation(),
            t: c.translation(),
            fx: c.fx,
            fy: c.fy,
            cx: c.cx,
            cy: c.cy,
            width: c.width as usize,
            height: c.height as usize,
        }
    }

    /// Camera-space point.
    #[inline]
    pub fn to_camera(&self, p: [f32; 3]) -> [f32; 3] {
        let r = &self.r;
        [
            r[0][0] * p[0] + r[0][1] * p[1] + r[0][2] * p[2] + self.t[0],
            r[1][0] * p[0] + r[1][1] * p[1] + r[1][2] * p[2] + self.t[1],
            r[2][0] * p[0] + r[2][1] * p[1] + r[2][2] * p[2] + self.t[2],
        ]
    }

    /// Image x, y (pixels) and view depth; `None` behind or too close to the camera.
    #[inline]
    pub fn project(&self, p: [f32; 3]) -> Option<[f32; 3]> {
        let c = self.to_camera(p);
        if !(c[2] > 0.01) {
            return None;
        }
        Some([
            self.fx * c[0] / c[2] + self.cx,
            self.fy * c[1] / c[2] + self.cy,
            c[2],
        ])
    }

    /// Row-major pixel index of image point (x, y), if inside.
    #[inline]
    pub fn pixel(&self, x: f32, y: f32) -> Option<usize> {
        if x >= 0.0 && y >= 0.0 && (x as usize) < self.width && (y as usize) < self.height {
            Some(y as usize * self.width + x as usize)
        } else {
            None
        }
    }

    /// A world direction in camera axes.
    #[inline]
    pub fn rotate(&self, d: [f32; 3]) -> [f32; 3] {
        let r = &self.r;
        std::array::from_fn(|i| r[i][0] * d[0] + r[i][1] * d[1] + r[i][2] * d[2])
    }

    /// The world point at view depth `depth` on the ray through image point (x, y).
    pub fn unproject(&self, x: f32, y: f32, depth: f32) -> [f32; 3] {
        let c = [
            (x - self.cx) / self.fx * depth - self.t[0],
            (y - self.cy) / self.fy * depth - self.t[1],
            depth - self.t[2],
        ];
        let r = &self.r;
        std::array::from_fn(|i| r[0][i] * c[0] + r[1][i] * c[1] + r[2][i] * c[2])
    }

    /// The rotation from camera axes to world axes (`R^T`): its columns are the camera's axes.
    pub fn camera_to_world(&self) -> glam::Mat3 {
        glam::Mat3::from_cols(
            glam::Vec3::from(self.r[0]),
            glam::Vec3::from(self.r[1]),
            glam::Vec3::from(self.r[2]),
        )
    }

    /// Principal point x.
    pub fn cx(&self) -> f32 {
        self.cx
    }

    /// Focal length along x.
    pub fn focal(&self) -> f32 {
        self.fx
    }
}

/// Bilinear sample of a one-channel `w x h` float image at image point (x, y), clamped at edges.
#[inline]
pub fn bilinear1(data: &[f32], w: usize, h: usize, x: f32, y: f32) -> f32 {
    let (x, y) = (x - 0.5, y - 0.5);
    let x0 = x.floor().clamp(0.0, (w - 1) as f32) as usize;
    let y0 = y.floor().clamp(0.0, (h - 1) as f32) as usize;
    let x1 = (x0 + 1).min(w - 1);
    let y1 = (y0 + 1).min(h - 1);
    let fx = (x - x0 as f32).clamp(0.0, 1.0);
    let fy = (y - y0 as f32).clamp(0.0, 1.0);
    let a = data[y0 * w + x0] * (1.0 - fx) + data[y0 * w + x1] * fx;
    let b = data[y1 * w + x0] * (1.0 - fx) + data[y1 * w + x1] * fx;
    a * (1.0 - fy) + b * fy
}

/// Bilinear sample of an RGB float image `[h*w*3]` at (x, y), clamped at edges.
#[inline]
pub fn bilinear3(data: &[f32], w: usize, h: usize, x: f32, y: f32) -> [f32; 3] {
    let (x, y) = (x - 0.5, y - 0.5);
    let x0 = x.floor().clamp(0.0, (w - 1) as f32) as usize;
    let y0 = y.floor().clamp(0.0, (h - 1) as f32) as usize;
    let x1 = (x0 + 1).min(w - 1);
    let y1 = (y0 + 1).min(h - 1);
    let fx = (x - x0 as f32).clamp(0.0, 1.0);
    let fy = (y - y0 as f32).clamp(0.0, 1.0);
    let px = |xx: usize, yy: usize, c: usize| data[(yy * w + xx) * 3 + c];
    std::array::from_fn(|c| {
        let a = px(x0, y0, c) * (1.0 - fx) + px(x1, y0, c) * fx;
        let b = px(x0, y1, c) * (1.0 - fx) + px(x1, y1, c) * fx;
        a * (1.0 - fy) + b * fy
    })
}

/// An 8-bit RGB image as floats in [0, 1].
pub fn rgb_to_f32(img: &image::RgbImage) -> Vec<f32> {
    img.as_raw().iter().map(|&v| v as f32 / 255.0).collect()
}

/// A float RGB render as an 8-bit image.
pub fn image_to_rgb(img: &render::Image) -> image::RgbImage {
    let data = if img.channels == 3 {
        img.to_u8()
    } else {
        img.to_u8().iter().flat_map(|&v| [v, v, v]).collect()
    };
    image::RgbImage::from_raw(img.width as u32, img.height as u32, data)
        .unwrap_or_else(|| image::RgbImage::new(img.width as u32, img.height as u32))
}

/// Encodes an RGB image as PNG and writes it atomically.
pub fn save_png(img: &image::RgbImage, path: &std::path::Path) -> crate::Result<()> {
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageFormat::Png)
        .map_err(|e| crate::AvatarError::Invalid(format!("encoding {}: {e}", path.display())))?;
    render::write_atomic(path, &out.into_inner()).map_err(crate::AvatarError::from)
}

/// Mean photo colour outside the person mask.
pub fn mean_background(photo: &image::RgbImage, person: &[f32]) -> [f32; 3] {
    let (mut s, mut n) = ([0.0f64; 3], 0.0f64);
    for (p, &m) in photo.pixels().zip(person) {
        if m < 0.5 {
            (0..3).for_each(|c| s[c] += p.0[c] as f64 / 255.0);
            n += 1.0;
        }
    }
    if n == 0.0 {
        return [1.0; 3];
    }
    s.map(|v| (v / n) as f32)
}
