//! The silhouette term: IoU between the projected body mesh and the person
//! mask at a reduced resolution, used to choose the weight slider.

use crate::error::VisionError;
use body::BodyModel;
use render::{rasterize_mesh, Camera};

/// Longest side of the image the silhouette is compared at.
pub const SIL_SIDE: u32 = 256;

/// `camera` scaled to an image whose longer side is at most `side` pixels.
pub fn scaled_camera(camera: &Camera, side: u32) -> Camera {
    let k = (side as f32 / camera.width.max(camera.height) as f32).min(1.0);
    let mut c = camera.clone();
    c.width = ((camera.width as f32 * k).round() as u32).max(1);
    c.height = ((camera.height as f32 * k).round() as u32).max(1);
    let (kx, ky) = (
        c.width as f32 / camera.width as f32,
        c.height as f32 / camera.height as f32,
    );
    c.fx *= kx;
    c.fy *= ky;
    c.cx *= kx;
    c.cy *= ky;
    c
}

/// The person mask (`camera`'s full resolution) sampled at the pixel centres of `small`.
pub fn downsample_mask(mask: &[f32], camera: &Camera, small: &Camera) -> Vec<bool> {
    let (w, h) = (camera.width as usize, camera.height as usize);
    let mut out = Vec::with_capacity((small.width * small.height) as usize);
    for i in 0..small.height {
        for j in 0..small.width {
            let x = ((j as f32 + 0.5) * w as f32 / small.width as f32) as usize;
            let y = ((i as f32 + 0.5) * h as f32 / small.height as f32) as usize;
            out.push(
                mask.get(y.min(h - 1) * w + x.min(w - 1))
                    .is_some_and(|&m| m > 0.5),
            );
        }
    }
    out
}

/// Mesh silhouette of posed `vertices` under `camera`.
pub fn mesh_silhouette(
    model: &BodyModel,
    vertices: &[[f32; 3]],
    camera: &Camera,
) -> Result<Vec<bool>, VisionError> {
    let r = rasterize_mesh(vertices, &model.faces, camera)?;
    Ok(r.face_id
        .iter()
        .map(|&f| f != render::mesh::NO_FACE)
        .collect())
}

/// Intersection over union of two equally sized masks.
pub fn iou(a: &[bool], b: &[bool]) -> f32 {
    let (mut i, mut u) = (0usize, 0usize);
    for (&x, &y) in a.iter().zip(b) {
        i += (x && y) as usize;
        u += (x || y) as usize;
    }
    if u == 0 {
        0.0
    } else {
        i as f32 / u as f32
    }
}
