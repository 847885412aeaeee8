//! Gaussian scales from the local sample spacing: the mean distance to the nearest canonical
//! neighbours (after offsets, so a flared skirt gets larger splats where its samples spread).

use rayon::prelude::*;

use common::grid::{dist2, PointGrid};

/// Neighbours averaged.
pub const K: usize = 4;

/// Mean distance to the `K` nearest other points, per point; `fallback` where none is close.
pub fn knn_spacing(pts: &[[f32; 3]], cell: f32, fallback: &[f32]) -> Vec<f32> {
    let grid = PointGrid::new(pts, cell, |_| true);
    (0..pts.len())
        .into_par_iter()
        .with_min_len(1024)
        .map(|i| {
            let mut best = [f32::INFINITY; K];
            grid.for_near(pts[i], 1, |j| {
                if j != i {
                    let d = dist2(pts[i], pts[j]);
                    if d < best[K - 1] {
                        let mut k = K - 1;
                        while k > 0 && best[k - 1] > d {
                            best[k] = best[k - 1];
                            k -= 1;
                        }
                        best[k] = d;
                    }
                }
            });
            if best[K - 1].is_finite() {
                best.iter().map(|d| d.sqrt()).sum::<f32>() / K as f32
            } else {
                fallback[i]
            }
        })
        .collect()
}
