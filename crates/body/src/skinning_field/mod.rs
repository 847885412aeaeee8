//! The diffused skinning field of paper Eq. 9 (after DynaAvatar/PERSONA): a
//! voxel grid over the canonical body's padded bounding box holding skinning
//! weights everywhere in space, so points off the surface (a flared skirt)
//! get smooth weights. Stored sparsely: the `top_k` largest weights per voxel.

mod build;
mod cache;
mod geometry;

pub use build::FieldOptions;
pub use cache::{cache_dir, field_for_body};

/// Centre weight, +/-1 sigma weight and +/-2 sigma weight of the 13-sample query.
pub const GAUSSIAN_SAMPLE_WEIGHTS: [f32; 3] = [1.0, 0.5, 0.3];

/// A voxel grid of skinning weights, queried by trilinear interpolation.
#[derive(Debug, Clone, PartialEq)]
pub struct SkinningField {
    /// Corner of the grid (the first voxel's minimum corner).
    pub origin: [f32; 3],
    /// Voxel edge length in metres.
    pub voxel: f32,
    /// Voxels along x, y, z.
    pub dims: [usize; 3],
    /// Number of joints.
    pub num_joints: usize,
    /// Influences stored per voxel.
    pub top_k: usize,
    /// Joint of each stored influence, `[voxel][top_k]`.
    pub joints: Vec<u8>,
    /// Weight of each stored influence, `[voxel][top_k]`; each voxel sums to 1.
    pub weights: Vec<f32>,
}

impl SkinningField {
    /// Keeps the `top_k` largest of each voxel's dense weights, renormalised.
    pub(crate) fn from_dense(
        origin: [f32; 3],
        voxel: f32,
        dims: [usize; 3],
        num_joints: usize,
        top_k: usize,
        dense: &[f32],
    ) -> SkinningField {
        let n = dims[0] * dims[1] * dims[2];
        let k = top_k.min(num_joints);
        let mut joints = vec![0u8; n * k];
        let mut weights = vec![0.0f32; n * k];
        use rayon::prelude::*;
        joints
            .par_chunks_mut(k)
            .zip(weights.par_chunks_mut(k))
            .enumerate()
            .for_each(|(i, (js, ws))| {
                let row = &dense[i * num_joints..(i + 1) * num_joints];
                let mut order: Vec<usize> = (0..num_joints).collect();
                // Largest first; ties by joint index, so selection is deterministic.
                order.sort_by(|&a, &b| row[b].total_cmp(&row[a]).then(a.cmp(&b)));
                let mut sum = 0.0;
                for (slot, &j) in order.iter().take(k).enumerate() {
                    js[slot] = j as u8;
                    ws[slot] = row[j].max(0.0);
                    sum += ws[slot];
                }
                if sum > 0.0 {
                    ws.iter_mut().for_each(|w| *w /= sum);
                } else {
                    ws[0] = 1.0;
                }
            });
        SkinningField {
            origin,
            voxel,
            dims,
            num_joints,
            top_k: k,
            joints,
            weights,
        }
    }

    /// Trilinearly interpolated weights at `p` (clamped to the grid), added
    /// with factor `scale` into `out` (length `num_joints`).
    pub fn accumulate(&self, p: [f32; 3], scale: f32, out: &mut [f32]) {
        let mut base = [0usize; 3];
        let mut t = [0.0f32; 3];
        for c in 0..3 {
            let u = (p[c] - self.origin[c]) / self.voxel - 0.5;
            let u = if u.is_finite() { u } else { 0.0 };
            let max0 = self.dims[c].saturating_sub(2) as f32;
            let i0 = u.floor().clamp(0.0, max0);
            base[c] = i0 as usize;
            t[c] = if self.dims[c] > 1 {
                (u - i0).clamp(0.0, 1.0)
            } else {
                0.0
            };
        }
        let [nx, ny, _] = self.dims;
        for dz in 0..2usize {
            let wz = if dz == 0 { 1.0 - t[2] } else { t[2] };
            for dy in 0..2usize {
                let wy = if dy == 0 { 1.0 - t[1] } else { t[1] };
                for dx in 0..2usize {
                    let wx = if dx == 0 { 1.0 - t[0] } else { t[0] };
                    let w = scale * wx * wy * wz;
                    if w == 0.0 {
                        continue;
                    }
                    let x = (base[0] + dx).min(nx - 1);
                    let y = (base[1] + dy).min(ny - 1);
                    let z = (base[2] + dz).min(self.dims[2] - 1);
                    let v = ((z * ny + y) * nx + x) * self.top_k;
                    for s in 0..self.top_k {
                        out[self.joints[v + s] as usize] += w * self.weights[v + s];
                    }
                }
            }
        }
    }

    /// Weights at a point (dense, length `num_joints`, sums to 1).
    pub fn query(&self, p: [f32; 3]) -> Vec<f32> {
        let mut out = vec![0.0; self.num_joints];
        self.accumulate(p, 1.0, &mut out);
        normalise(&mut out);
        out
    }

    /// The paper's 13-sample query over an anisotropic Gaussian: the centre
    /// (weight 1.0) and +/-1 sigma (0.5) and +/-2 sigma (0.3) along each local
    /// axis; `axes` is the row-major rotation whose columns are the local axes,
    /// `sigma` the standard deviations. Clamped non-negative and normalised.
    pub fn query_gaussian(
        &self,
        mean: [f32; 3],
        axes: &[f32; 9],
        sigma: [f32; 3],
        out: &mut [f32],
    ) {
        out.iter_mut().for_each(|x| *x = 0.0);
        let [w0, w1, w2] = GAUSSIAN_SAMPLE_WEIGHTS;
        self.accumulate(mean, w0, out);
        for a in 0..3 {
            let dir = [axes[a], axes[3 + a], axes[6 + a]];
            for (mult, w) in [(1.0f32, w1), (2.0, w2)] {
                for sign in [-1.0f32, 1.0] {
                    let s = sign * mult * sigma[a];
                    let p = [
                        mean[0] + s * dir[0],
                        mean[1] + s * dir[1],
                        mean[2] + s * dir[2],
                    ];
                    self.accumulate(p, w, out);
                }
            }
        }
        normalise(out);
    }
}

/// Clamps to non-negative and divides by the sum (uniform if all zero).
fn normalise(w: &mut [f32]) {
    let mut sum = 0.0;
    for x in w.iter_mut() {
        *x = x.max(0.0);
        sum += *x;
    }
    if sum > 0.0 {
        w.iter_mut().for_each(|x| *x /= sum);
    } else {
        let u = 1.0 / w.len() as f32;
        w.iter_mut().for_each(|x| *x = u);
    }
}
