//! Which Gaussians the photo's camera sees: a mesh z-buffer of the posed body and a depth test.

use render::mesh::NO_FACE;
use render::MeshRaster;

use crate::imaging::Projector;

/// Depth slack of the visibility test: absolute metres plus a fraction of the depth.
pub const DEPTH_SLACK_M: f32 = 0.015;
/// Relative part of the depth slack.
pub const DEPTH_SLACK_REL: f32 = 0.004;

/// Per point: projected image position and depth (NaN when behind the camera).
pub fn project_all(proj: &Projector, pts: &[[f32; 3]]) -> Vec<[f32; 3]> {
    use rayon::prelude::*;
    pts.par_iter()
        .with_min_len(4096)
        .map(|&p| proj.project(p).unwrap_or([f32::NAN; 3]))
        .collect()
}

/// True where a projected point is in the image and not behind the z-buffered mesh surface.
/// Points off the mesh silhouette (z-buffer empty) count as visible.
pub fn visible(raster: &MeshRaster, uvz: &[[f32; 3]]) -> Vec<bool> {
    let (w, h) = (raster.width, raster.height);
    uvz.iter()
        .map(|p| {
            let [x, y, z] = *p;
            if !(x >= 0.0 && y >= 0.0 && (x as usize) < w && (y as usize) < h) {
                return false;
            }
            let i = y as usize * w + x as usize;
            raster.face_id[i] == NO_FACE
                || z <= raster.depth[i] + DEPTH_SLACK_M + DEPTH_SLACK_REL * z
        })
        .collect()
}

/// Slack of the test against the avatar's own rendered depth (expected depth is a blend).
pub const AVATAR_DEPTH_SLACK_M: f32 = 0.03;

/// Clears `vis` where a Gaussian lies behind the avatar's own rendered (expected) depth `depth`
/// (`w x h`, 0 where empty): offset Gaussians off the mesh silhouette get a real test too.
pub fn occluded_by_avatar(vis: &mut [bool], uvz: &[[f32; 3]], depth: &[f32], w: usize, h: usize) {
    if depth.len() != w * h {
        return;
    }
    for (v, p) in vis.iter_mut().zip(uvz) {
        if !*v {
            continue;
        }
        let [x, y, z] = *p;
        if x >= 0.0 && y >= 0.0 && (x as usize) < w && (y as usize) < h {
            let d = depth[y as usize * w + x as usize];
            if d > 0.0 && z > d + AVATAR_DEPTH_SLACK_M + DEPTH_SLACK_REL * z {
                *v = false;
            }
        }
    }
}
