//! Building the diffused skinning field: surface-band voxels fixed to the
//! nearest surface weights, the rest filled by Jacobi iterations of the
//! Laplacian, solved coarse to fine.

use super::geometry::closest_point_on_triangle;
use super::SkinningField;
use crate::error::BodyError;
use crate::model::SkinWeights;
use rayon::prelude::*;

/// Options for [`SkinningField::build`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FieldOptions {
    /// Voxels along the longest side of the padded bounding box (voxels are cubes).
    pub resolution: usize,
    /// Padding around the mesh bounding box, as a fraction of its longest side.
    pub padding: f32,
    /// Voxels whose centre is within `band` voxel sizes of the surface are fixed
    /// (default sqrt(3): every corner of the cell around a surface point is fixed).
    pub band: f32,
    /// Influences kept per voxel in the stored field (renormalised).
    pub top_k: usize,
    /// Jacobi iterations at the finest level (coarser levels run more, see `build`).
    pub iterations: usize,
}

impl Default for FieldOptions {
    fn default() -> Self {
        FieldOptions {
            resolution: 128,
            padding: 0.08,
            band: 1.75,
            top_k: 8,
            iterations: 24,
        }
    }
}

/// Number of coarse-to-fine levels; dimensions are padded to a multiple of `2^(LEVELS-1)`.
const LEVELS: usize = 4;

/// A dense multi-channel voxel grid used during the build.
struct Grid {
    dims: [usize; 3],
    channels: usize,
    values: Vec<f32>,
    fixed: Vec<bool>,
}

impl Grid {
    fn len(&self) -> usize {
        self.dims[0] * self.dims[1] * self.dims[2]
    }
}

/// Fixes every voxel within the band to the weights at its nearest surface point.
fn fix_surface_band(
    grid: &mut Grid,
    origin: [f32; 3],
    h: f32,
    band: f32,
    vertices: &[[f32; 3]],
    faces: &[[u32; 3]],
    dense_w: &[f32],
) {
    let [nx, ny, nz] = grid.dims;
    let nc = grid.channels;
    let reach = band * h;
    // Bucket triangles by the z-slices their padded bounding box covers.
    let mut buckets: Vec<Vec<u32>> = vec![Vec::new(); nz];
    for (t, f) in faces.iter().enumerate() {
        let zs = f.map(|i| vertices[i as usize][2]);
        let lo = zs.iter().cloned().fold(f32::INFINITY, f32::min) - reach;
        let hi = zs.iter().cloned().fold(f32::NEG_INFINITY, f32::max) + reach;
        let z0 = (((lo - origin[2]) / h - 0.5).ceil().max(0.0)) as usize;
        let z1 = (((hi - origin[2]) / h - 0.5).floor()) as isize;
        if z1 < 0 {
            continue;
        }
        for bucket in buckets.iter_mut().take((z1 as usize + 1).min(nz)).skip(z0) {
            bucket.push(t as u32);
        }
    }
    let slab = nx * ny;
    grid.values
        .par_chunks_mut(slab * nc)
        .zip(grid.fixed.par_chunks_mut(slab))
        .enumerate()
        .for_each(|(z, (vals, fixed))| {
            let pz = origin[2] + (z as f32 + 0.5) * h;
            let mut best = vec![(f32::INFINITY, u32::MAX, [0.0f32; 3]); slab];
            for &t in &buckets[z] {
                let f = faces[t as usize];
                let [a, b, c] = f.map(|i| vertices[i as usize]);
                let lo_x = a[0].min(b[0]).min(c[0]) - reach;
                let hi_x = a[0].max(b[0]).max(c[0]) + reach;
                let lo_y = a[1].min(b[1]).min(c[1]) - reach;
                let hi_y = a[1].max(b[1]).max(c[1]) + reach;
                let x0 = (((lo_x - origin[0]) / h - 0.5).ceil().max(0.0)) as usize;
                let x1 = ((((hi_x - origin[0]) / h - 0.5).floor()) as isize).min(nx as isize - 1);
                let y0 = (((lo_y - origin[1]) / h - 0.5).ceil().max(0.0)) as usize;
                let y1 = ((((hi_y - origin[1]) / h - 0.5).floor()) as isize).min(ny as isize - 1);
                if x1 < x0 as isize || y1 < y0 as isize {
                    continue;
                }
                for y in y0..=y1 as usize {
                    let py = origin[1] + (y as f32 + 0.5) * h;
                    for x in x0..=x1 as usize {
                        let px = origin[0] + (x as f32 + 0.5) * h;
                        let (d2, bary) = closest_point_on_triangle([px, py, pz], a, b, c);
                        let cell = &mut best[y * nx + x];
                        // Ties broken by triangle index so the result is order independent.
                        if d2 < cell.0 || (d2 == cell.0 && t < cell.1) {
                            *cell = (d2, t, bary);
                        }
                    }
                }
            }
            for (i, &(d2, t, bary)) in best.iter().enumerate() {
                if t == u32::MAX || d2 > reach * reach {
                    continue;
                }
                fixed[i] = true;
                let f = faces[t as usize];
                let out = &mut vals[i * nc..(i + 1) * nc];
                out.fill(0.0);
                for (k, &vi) in f.iter().enumerate() {
                    let w = &dense_w[vi as usize * nc..(vi as usize + 1) * nc];
                    for (o, &x) in out.iter_mut().zip(w) {
                        *o += bary[k] * x;
                    }
                }
            }
        });
}

/// The next coarser grid: a voxel is fixed if any child is, with the mean of its fixed children.
fn coarsen(fine: &Grid) -> Grid {
    let [fx, fy, fz] = fine.dims;
    let dims = [fx / 2, fy / 2, fz / 2];
    let nc = fine.channels;
    let n = dims[0] * dims[1] * dims[2];
    let mut values = vec![1.0 / nc as f32; n * nc];
    let mut fixed = vec![false; n];
    for z in 0..dims[2] {
        for y in 0..dims[1] {
            for x in 0..dims[0] {
                let ci = (z * dims[1] + y) * dims[0] + x;
                let mut count = 0;
                let mut acc = vec![0.0f32; nc];
                for dz in 0..2 {
                    for dy in 0..2 {
                        for dx in 0..2 {
                            let fi = ((2 * z + dz) * fy + 2 * y + dy) * fx + 2 * x + dx;
                            if fine.fixed[fi] {
                                count += 1;
                                for (a, &v) in
                                    acc.iter_mut().zip(&fine.values[fi * nc..(fi + 1) * nc])
                                {
                                    *a += v;
                                }
                            }
                        }
                    }
                }
                if count > 0 {
                    fixed[ci] = true;
                    for (o, a) in values[ci * nc..(ci + 1) * nc].iter_mut().zip(&acc) {
                        *o = a / count as f32;
                    }
                }
            }
        }
    }
    Grid {
        dims,
        channels: nc,
        values,
        fixed,
    }
}

/// Initialises the free voxels of `fine` from the solved `coarse` grid (nearest parent).
fn prolong(coarse: &Grid, fine: &mut Grid) {
    let [fx, fy, _] = fine.dims;
    let [cx, cy, _] = coarse.dims;
    let nc = fine.channels;
    for i in 0..fine.len() {
        if fine.fixed[i] {
            continue;
        }
        let (x, y, z) = (i % fx, (i / fx) % fy, i / (fx * fy));
        let ci = ((z / 2) * cy + y / 2) * cx + x / 2;
        fine.values[i * nc..(i + 1) * nc].copy_from_slice(&coarse.values[ci * nc..(ci + 1) * nc]);
    }
}

/// Jacobi iterations of the discrete Laplace equation on the free voxels
/// (Neumann boundary at the box faces). Each update is the mean of the six
/// neighbours, summed in a mirror-symmetric order (x pair first), so a
/// left/right symmetric input gives an exactly symmetric output.
fn diffuse(grid: &mut Grid, iterations: usize) {
    let [nx, ny, nz] = grid.dims;
    let nc = grid.channels;
    let mut next = grid.values.clone();
    let slab = nx * ny;
    for _ in 0..iterations {
        let cur = &grid.values;
        let fixed = &grid.fixed;
        next.par_chunks_mut(slab * nc)
            .enumerate()
            .for_each(|(z, out)| {
                let zm = z.saturating_sub(1);
                let zp = (z + 1).min(nz - 1);
                for y in 0..ny {
                    let ym = y.saturating_sub(1);
                    let yp = (y + 1).min(ny - 1);
                    for x in 0..nx {
                        let i = (z * ny + y) * nx + x;
                        let o = &mut out[(y * nx + x) * nc..(y * nx + x + 1) * nc];
                        if fixed[i] {
                            o.copy_from_slice(&cur[i * nc..(i + 1) * nc]);
                            continue;
                        }
                        let xm = x.saturating_sub(1);
                        let xp = (x + 1).min(nx - 1);
                        let at = |xx: usize, yy: usize, zz: usize| ((zz * ny + yy) * nx + xx) * nc;
                        let (a, b) = (at(xm, y, z), at(xp, y, z));
                        let (c, d) = (at(x, ym, z), at(x, yp, z));
                        let (e, f) = (at(x, y, zm), at(x, y, zp));
                        for k in 0..nc {
                            let sx = cur[a + k] + cur[b + k];
                            let sy = cur[c + k] + cur[d + k];
                            let sz = cur[e + k] + cur[f + k];
                            o[k] = (sx + sy + sz) * (1.0 / 6.0);
                        }
                    }
                }
            });
        std::mem::swap(&mut grid.values, &mut next);
    }
}

impl SkinningField {
    /// Builds the field for a mesh (normally the canonical Da-posed body) with
    /// per-vertex skinning `weights` over `num_joints` joints.
    pub fn build(
        vertices: &[[f32; 3]],
        faces: &[[u32; 3]],
        weights: &SkinWeights,
        num_joints: usize,
        opts: &FieldOptions,
    ) -> Result<SkinningField, BodyError> {
        if weights.num_points() != vertices.len() {
            return Err(BodyError::Invalid(format!(
                "skinning field: {} weight rows for {} vertices",
                weights.num_points(),
                vertices.len()
            )));
        }
        if faces.is_empty() || opts.resolution < 8 || opts.top_k == 0 || num_joints > 256 {
            return Err(BodyError::Invalid(
                "skinning field: needs faces, resolution >= 8, top_k >= 1 and at most 256 joints"
                    .into(),
            ));
        }
        let mut lo = [f32::INFINITY; 3];
        let mut hi = [f32::NEG_INFINITY; 3];
        for f in faces {
            for &i in f {
                let v = vertices.get(i as usize).ok_or_else(|| {
                    BodyError::Invalid("skinning field: face index out of range".into())
                })?;
                for c in 0..3 {
                    lo[c] = lo[c].min(v[c]);
                    hi[c] = hi[c].max(v[c]);
                }
            }
        }
        let extent = (0..3).map(|c| hi[c] - lo[c]).fold(0.0f32, f32::max);
        if !extent.is_finite() || extent <= 0.0 {
            return Err(BodyError::Invalid(
                "skinning field: degenerate or non-finite mesh".into(),
            ));
        }
        let padded = extent * (1.0 + 2.0 * opts.padding);
        let h = padded / opts.resolution as f32;
        let step = 1usize << (LEVELS - 1);
        let mut dims = [0usize; 3];
        let mut origin = [0.0f32; 3];
        for c in 0..3 {
            let need = ((hi[c] - lo[c]) + 2.0 * opts.padding * extent) / h;
            dims[c] = (need.ceil() as usize).div_ceil(step).max(1) * step;
            let centre = 0.5 * (lo[c] + hi[c]);
            origin[c] = centre - 0.5 * dims[c] as f32 * h;
        }
        let nc = num_joints;
        let dense_w = weights.to_dense(nc);
        let n = dims[0] * dims[1] * dims[2];
        let mut fine = Grid {
            dims,
            channels: nc,
            values: vec![1.0 / nc as f32; n * nc],
            fixed: vec![false; n],
        };
        fix_surface_band(&mut fine, origin, h, opts.band, vertices, faces, &dense_w);

        // Coarse-to-fine: coarser levels converge the long-range fill cheaply.
        let mut pyramid = vec![fine];
        for _ in 1..LEVELS {
            let g = coarsen(pyramid.last().expect("pyramid has a level"));
            pyramid.push(g);
        }
        let mut level_iters = opts.iterations;
        let mut iters: Vec<usize> = Vec::with_capacity(LEVELS);
        for _ in 0..LEVELS {
            iters.push(level_iters);
            level_iters *= 3;
        }
        for lvl in (0..LEVELS).rev() {
            if lvl + 1 < LEVELS {
                let (lower, upper) = pyramid.split_at_mut(lvl + 1);
                prolong(&upper[0], &mut lower[lvl]);
            }
            diffuse(&mut pyramid[lvl], iters[lvl]);
        }
        let fine = pyramid.swap_remove(0);
        Ok(SkinningField::from_dense(
            origin,
            h,
            dims,
            nc,
            opts.top_k,
            &fine.values,
        ))
    }
}
