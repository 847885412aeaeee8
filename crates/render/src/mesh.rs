//! Small z-buffer triangle rasterizer: depth, face id and perspective-correct barycentrics.

use rayon::prelude::*;

use crate::camera::Camera;
use crate::error::{RenderError, Result};
use crate::project::NEAR;

/// Rows per parallel band.
const BAND: usize = 16;

/// Per-pixel result of [`rasterize_mesh`], row-major.
#[derive(Clone, Debug, PartialEq)]
pub struct MeshRaster {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// View depth (camera z) of the nearest surface, `f32::INFINITY` where none.
    pub depth: Vec<f32>,
    /// Index of the visible face, `u32::MAX` where none.
    pub face_id: Vec<u32>,
    /// Perspective-correct barycentrics of the visible face (weights of its 3 vertices).
    pub bary: Vec<[f32; 3]>,
}

/// Marker of an empty pixel in [`MeshRaster::face_id`].
pub const NO_FACE: u32 = u32::MAX;

/// Rasterizes a triangle mesh (both sides) with a z-buffer; pixel centres at (j+0.5, i+0.5).
/// Faces with a vertex closer than the near plane (z < 0.01) are skipped, not clipped.
/// Ties in depth go to the lower face index, so the result is deterministic.
pub fn rasterize_mesh(
    vertices: &[[f32; 3]],
    faces: &[[u32; 3]],
    camera: &Camera,
) -> Result<MeshRaster> {
    camera.validate()?;
    let (w, h) = (camera.width as usize, camera.height as usize);
    for (fi, f) in faces.iter().enumerate() {
        if let Some(&v) = f.iter().find(|&&v| v as usize >= vertices.len()) {
            return Err(RenderError::Invalid(format!(
                "rasterize_mesh: face {fi} uses vertex {v}, expected < {} (vertex count)",
                vertices.len()
            )));
        }
    }
    let r = camera.rotation();
    let t = camera.translation();
    // Screen x, y and view depth per vertex.
    let proj: Vec<[f32; 3]> = vertices
        .par_iter()
        .map(|p| {
            let c = [
                r[0][0] * p[0] + r[0][1] * p[1] + r[0][2] * p[2] + t[0],
                r[1][0] * p[0] + r[1][1] * p[1] + r[1][2] * p[2] + t[1],
                r[2][0] * p[0] + r[2][1] * p[1] + r[2][2] * p[2] + t[2],
            ];
            [
                camera.fx * c[0] / c[2] + camera.cx,
                camera.fy * c[1] / c[2] + camera.cy,
                c[2],
            ]
        })
        .collect();
    let n_bands = h.div_ceil(BAND);
    let mut band_faces: Vec<Vec<u32>> = vec![Vec::new(); n_bands];
    for (fi, f) in faces.iter().enumerate() {
        let v = [
            proj[f[0] as usize],
            proj[f[1] as usize],
            proj[f[2] as usize],
        ];
        if v.iter()
            .any(|p| !(p[2] >= NEAR) || !p[0].is_finite() || !p[1].is_finite())
        {
            continue;
        }
        let ymin = v[0][1].min(v[1][1]).min(v[2][1]);
        let ymax = v[0][1].max(v[1][1]).max(v[2][1]);
        let xmin = v[0][0].min(v[1][0]).min(v[2][0]);
        let xmax = v[0][0].max(v[1][0]).max(v[2][0]);
        if ymax < 0.0 || ymin > h as f32 || xmax < 0.0 || xmin > w as f32 {
            continue;
        }
        let b0 = ((ymin - 0.5).ceil().max(0.0) as usize) / BAND;
        let b1 = (((ymax - 0.5).floor().max(0.0) as usize).min(h - 1)) / BAND;
        for list in &mut band_faces[b0..=b1] {
            list.push(fi as u32);
        }
    }
    let mut out = MeshRaster {
        width: w,
        height: h,
        depth: vec![f32::INFINITY; w * h],
        face_id: vec![NO_FACE; w * h],
        bary: vec![[0.0; 3]; w * h],
    };
    out.depth
        .par_chunks_mut(w * BAND)
        .zip(out.face_id.par_chunks_mut(w * BAND))
        .zip(out.bary.par_chunks_mut(w * BAND))
        .enumerate()
        .for_each(|(band, ((depth, fid), bary))| {
            let y_lo = band * BAND;
            let rows = depth.len() / w;
            for &fi in &band_faces[band] {
                let f = faces[fi as usize];
                let v = [
                    proj[f[0] as usize],
                    proj[f[1] as usize],
                    proj[f[2] as usize],
                ];
                raster_face(fi, &v, w, y_lo, rows, depth, fid, bary);
            }
        });
    Ok(out)
}

#[allow(clippy::too_many_arguments)]
#[inline]
fn raster_face(
    fi: u32,
    v: &[[f32; 3]; 3],
    w: usize,
    y_lo: usize,
    rows: usize,
    depth: &mut [f32],
    fid: &mut [u32],
    bary: &mut [[f32; 3]],
) {
    let edge = |a: [f32; 3], b: [f32; 3], x: f32, y: f32| {
        (b[0] - a[0]) * (y - a[1]) - (b[1] - a[1]) * (x - a[0])
    };
    let area = edge(v[0], v[1], v[2][0], v[2][1]);
    if !(area.abs() > 1e-12) {
        return;
    }
    let inv_area = 1.0 / area;
    let xmin = v[0][0].min(v[1][0]).min(v[2][0]);
    let xmax = v[0][0].max(v[1][0]).max(v[2][0]);
    let ymin = v[0][1].min(v[1][1]).min(v[2][1]);
    let ymax = v[0][1].max(v[1][1]).max(v[2][1]);
    let x0 = (xmin - 0.5).ceil().max(0.0) as usize;
    let x1 = ((xmax - 0.5).floor().min(w as f32 - 1.0)).max(-1.0);
    let y0 = ((ymin - 0.5).ceil().max(y_lo as f32)) as usize;
    let y1 = (ymax - 0.5).floor().min((y_lo + rows) as f32 - 1.0);
    if x1 < 0.0 || y1 < y0 as f32 {
        return;
    }
    let (x1, y1) = (x1 as usize, y1 as usize);
    let iz = [1.0 / v[0][2], 1.0 / v[1][2], 1.0 / v[2][2]];
    for y in y0..=y1 {
        let py = y as f32 + 0.5;
        for x in x0..=x1 {
            let px = x as f32 + 0.5;
            let l0 = edge(v[1], v[2], px, py) * inv_area;
            let l1 = edge(v[2], v[0], px, py) * inv_area;
            let l2 = 1.0 - l0 - l1;
            if l0 < 0.0 || l1 < 0.0 || l2 < 0.0 {
                continue;
            }
            let s = l0 * iz[0] + l1 * iz[1] + l2 * iz[2];
            let z = 1.0 / s;
            let i = (y - y_lo) * w + x;
            if z < depth[i] || (z == depth[i] && fi < fid[i]) {
                depth[i] = z;
                fid[i] = fi;
                bary[i] = [l0 * iz[0] * z, l1 * iz[1] * z, l2 * iz[2] * z];
            }
        }
    }
}
