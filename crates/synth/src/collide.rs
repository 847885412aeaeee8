//! Collision of cloth vertices with the posed body: the body surface as
//! points with normals (its vertices), moving linearly over a frame; a cloth
//! vertex closer than `thickness` to the tangent plane of its nearest body
//! vertex is pushed out along that normal, with Coulomb-like friction
//! removing part of its motion relative to the body.

use crate::vec3::{add, dot, lerp, scale, sub, vertex_normals};
use common::grid::PointGrid;
use rayon::prelude::*;

/// How far from a body vertex a cloth vertex is tested, metres.
pub const SEARCH_RADIUS: f32 = 0.035;

/// The body over one frame: surface vertex positions at its start and end.
pub struct BodyCollider {
    prev: Vec<[f32; 3]>,
    cur: Vec<[f32; 3]>,
    normals: Vec<[f32; 3]>,
    grid: PointGrid,
}

impl BodyCollider {
    /// A collider from the posed body's vertices at the frame start (`prev`)
    /// and end (`cur`) and the body faces; only vertices the faces use collide.
    pub fn new(
        prev: Vec<[f32; 3]>,
        cur: Vec<[f32; 3]>,
        faces: &[[u32; 3]],
        surface: &[u32],
    ) -> Self {
        let normals = vertex_normals(&cur, faces);
        let on_surface = crate::garment::index_mask(cur.len(), surface);
        let grid = PointGrid::new(&cur, SEARCH_RADIUS, |i| on_surface[i]);
        BodyCollider {
            prev,
            cur,
            normals,
            grid,
        }
    }

    /// Body vertex `i` at frame fraction `s` in [0, 1].
    #[inline]
    pub fn at(&self, i: usize, s: f32) -> [f32; 3] {
        lerp(self.prev[i], self.cur[i], s)
    }

    /// Nearest body vertex to `q` at fraction `s` within the search radius.
    pub fn nearest(&self, q: [f32; 3], s: f32) -> Option<(usize, f32)> {
        let mut best: Option<(usize, f32)> = None;
        let r2 = SEARCH_RADIUS * SEARCH_RADIUS;
        self.grid.for_near_radius(q, SEARCH_RADIUS, |i| {
            let d = crate::vec3::dist2(self.at(i, s), q);
            if d <= r2 && best.is_none_or(|(bi, bd)| d < bd || (d == bd && i < bi)) {
                best = Some((i, d));
            }
        });
        best
    }

    /// Distance to the nearest body vertex at the frame end (`f32::INFINITY` beyond the search radius).
    pub fn clearance(&self, q: [f32; 3]) -> f32 {
        self.nearest(q, 1.0)
            .map_or(f32::INFINITY, |(_, d)| d.sqrt())
    }

    /// Pushes every movable vertex of `x` (moved from `x_prev` this substep)
    /// out of the body at fraction `s` (the previous substep was at `s_prev`).
    /// Returns the number of contacts.
    #[allow(clippy::too_many_arguments)]
    pub fn resolve(
        &self,
        x: &mut [[f32; 3]],
        x_prev: &[[f32; 3]],
        inv_mass: &[f32],
        s_prev: f32,
        s: f32,
        thickness: f32,
        friction: f32,
    ) -> usize {
        x.par_iter_mut()
            .zip(x_prev.par_iter())
            .zip(inv_mass.par_iter())
            .map(|((xi, &pi), &w)| {
                if w == 0.0 {
                    return 0;
                }
                let Some((j, _)) = self.nearest(*xi, s) else {
                    return 0;
                };
                let n = self.normals[j];
                let b = self.at(j, s);
                let d = dot(sub(*xi, b), n);
                if d >= thickness {
                    return 0;
                }
                let mut p = add(*xi, scale(n, thickness - d));
                // Friction: remove part of the tangential motion relative to the body.
                let body_move = sub(b, self.at(j, s_prev));
                let rel = sub(sub(p, pi), body_move);
                let tang = sub(rel, scale(n, dot(rel, n)));
                p = sub(p, scale(tang, friction.clamp(0.0, 1.0)));
                *xi = p;
                1
            })
            .sum()
    }
}

impl BodyCollider {
    /// The frame-end positions (the next frame's start).
    pub fn into_current(self) -> Vec<[f32; 3]> {
        self.cur
    }
}
