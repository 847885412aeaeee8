//! Garment-body composition (training-free): body Gaussians near garment Gaussians in canonical
//! space (waist, collar, cuffs, hem) get precomputed neighbour lists with smooth falloff
//! weights; each frame the garment's canonical displacement (the dynamic residual dx) is carried
//! to them before LBS, and their skinning weights are blended toward their garment neighbours'
//! once, so the junction deforms with the garment and no gap opens there.

use body::SkinWeights;
use rayon::prelude::*;

use crate::error::{AvatarError, Result};
use common::grid::{dist2, PointGrid};

/// Options of the composition step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ComposeOptions {
    /// Body Gaussians within this canonical distance of a garment Gaussian are junction ones (m).
    pub radius: f32,
    /// Garment neighbours kept per junction body Gaussian.
    pub max_neighbours: usize,
    /// Blend junction body skinning weights toward the garment's (static, once).
    pub blend_skin: bool,
}

impl Default for ComposeOptions {
    fn default() -> Self {
        ComposeOptions {
            radius: 0.04,
            max_neighbours: 8,
            blend_skin: true,
        }
    }
}

/// Falloff kernel: 1 at distance 0, 0 at `radius`, smooth at both ends.
#[inline]
pub fn falloff(d2: f32, radius: f32) -> f32 {
    let t = 1.0 - d2 / (radius * radius);
    if t <= 0.0 {
        0.0
    } else {
        t * t
    }
}

/// Precomputed body -> garment neighbour lists (CSR over junction body Gaussians).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Composition {
    /// Body Gaussian index of each junction row.
    pub body: Vec<u32>,
    /// Row offsets into `garment` / `weight` (`body.len() + 1` entries).
    pub offsets: Vec<u32>,
    /// Garment Gaussian index (into the garment Gaussians passed to [`Composition::build`]).
    pub garment: Vec<u32>,
    /// Weight a_bg; a row sums to beta_b = falloff of its nearest garment Gaussian (<= 1).
    pub weight: Vec<f32>,
}

impl Composition {
    /// Finds the junctions between body centres `body_means` and garment centres
    /// `garment_means` (both canonical).
    pub fn build(
        body_means: &[[f32; 3]],
        garment_means: &[[f32; 3]],
        opts: &ComposeOptions,
    ) -> Composition {
        let r = opts.radius.max(1e-4);
        let mut out = Composition {
            offsets: vec![0],
            ..Default::default()
        };
        if garment_means.is_empty() || body_means.is_empty() {
            return out;
        }
        let grid = PointGrid::new(garment_means, r, |_| true);
        let rows: Vec<Vec<(u32, f32)>> = body_means
            .par_iter()
            .with_min_len(512)
            .map(|&p| {
                let mut near: Vec<(u32, f32)> = Vec::new();
                grid.for_near(p, 1, |g| {
                    let d2 = dist2(p, garment_means[g]);
                    if d2 < r * r {
                        near.push((g as u32, d2));
                    }
                });
                if near.is_empty() {
                    return near;
                }
                near.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
                near.truncate(opts.max_neighbours.max(1));
                let beta = falloff(near[0].1, r);
                let k: Vec<f32> = near.iter().map(|e| falloff(e.1, r)).collect();
                let s: f32 = k.iter().sum();
                if !(s > 0.0) || !(beta > 0.0) {
                    return Vec::new();
                }
                near.iter()
                    .zip(&k)
                    .map(|(e, &w)| (e.0, beta * w / s))
                    .collect()
            })
            .collect();
        for (b, row) in rows.into_iter().enumerate() {
            if row.is_empty() {
                continue;
            }
            out.body.push(b as u32);
            for (g, w) in row {
                out.garment.push(g);
                out.weight.push(w);
            }
            out.offsets.push(out.garment.len() as u32);
        }
        out
    }

    /// Number of junction body Gaussians.
    pub fn len(&self) -> usize {
        self.body.len()
    }

    /// True when there is no junction.
    pub fn is_empty(&self) -> bool {
        self.body.is_empty()
    }

    /// beta_b of junction row `k` (how strongly that body Gaussian follows the garment).
    pub fn strength(&self, k: usize) -> f32 {
        self.weight[self.offsets[k] as usize..self.offsets[k + 1] as usize]
            .iter()
            .sum()
    }

    /// Adds each junction body Gaussian's share of the garment displacements `garment_dx`
    /// (canonical, one per garment Gaussian) to `body_means` (canonical, before LBS).
    pub fn apply(&self, garment_dx: &[[f32; 3]], body_means: &mut [[f32; 3]]) -> Result<()> {
        if let Some(&g) = self.garment.iter().max() {
            if g as usize >= garment_dx.len() {
                return Err(AvatarError::Invalid(format!(
                    "composition: {} garment displacements, the neighbour lists need {}",
                    garment_dx.len(),
                    g + 1
                )));
            }
        }
        for (k, &b) in self.body.iter().enumerate() {
            let mut d = [0.0f32; 3];
            for e in self.offsets[k] as usize..self.offsets[k + 1] as usize {
                let w = self.weight[e];
                let x = garment_dx[self.garment[e] as usize];
                for c in 0..3 {
                    d[c] += w * x[c];
                }
            }
            let m = &mut body_means[b as usize];
            for c in 0..3 {
                m[c] += d[c];
            }
        }
        Ok(())
    }

    /// The body weights with each junction row blended toward its garment neighbours':
    /// w_b' = (1 - beta_b) w_b + sum_g a_bg w_g (still sums to 1).
    pub fn blend_skin(
        &self,
        body_skin: &SkinWeights,
        garment_skin: &SkinWeights,
        num_joints: usize,
    ) -> SkinWeights {
        let mut dense_rows: Vec<Option<Vec<f32>>> = vec![None; body_skin.num_points()];
        for (k, &b) in self.body.iter().enumerate() {
            let mut row = vec![0.0f32; num_joints];
            let beta = self.strength(k);
            let (a0, a1) = (
                body_skin.offsets[b as usize] as usize,
                body_skin.offsets[b as usize + 1] as usize,
            );
            for e in a0..a1 {
                row[body_skin.joints[e] as usize] += (1.0 - beta) * body_skin.weights[e];
            }
            for e in self.offsets[k] as usize..self.offsets[k + 1] as usize {
                let g = self.garment[e] as usize;
                let w = self.weight[e];
                let (g0, g1) = (
                    garment_skin.offsets[g] as usize,
                    garment_skin.offsets[g + 1] as usize,
                );
                for f in g0..g1 {
                    row[garment_skin.joints[f] as usize] += w * garment_skin.weights[f];
                }
            }
            dense_rows[b as usize] = Some(row);
        }
        let mut out = SkinWeights {
            offsets: vec![0],
            joints: Vec::new(),
            weights: Vec::new(),
        };
        for (b, row) in dense_rows.iter().enumerate() {
            match row {
                Some(r) => {
                    for (j, w) in crate::continuity::requery::sparse_row(r) {
                        out.joints.push(j);
                        out.weights.push(w);
                    }
                }
                None => {
                    let (a0, a1) = (
                        body_skin.offsets[b] as usize,
                        body_skin.offsets[b + 1] as usize,
                    );
                    out.joints.extend_from_slice(&body_skin.joints[a0..a1]);
                    out.weights.extend_from_slice(&body_skin.weights[a0..a1]);
                }
            }
            out.offsets.push(out.joints.len() as u32);
        }
        out
    }
}
