//! The garment neighbourhood graph of the deformation regularisers (paper Sec. 3.4) and the
//! outer-boundary side information.
//!
//! [`GarmentGraph`]: the K-nearest-neighbour graph (K = [`K_NEIGHBOURS`]) over the canonical
//! Gaussian centres, keeping garment-garment edges only, made symmetric (an edge `i - j` exists
//! when `j` is among the K nearest of `i` or `i` among those of `j`), stored once per pair as
//! `[i, j]` with `i < j` in ascending order, with the rest vector `x_i - x_j` and its length,
//! and a CSR adjacency (ascending neighbours) for the Laplacian. The search is exact (a uniform
//! grid, `common::grid::PointGrid`, with rings grown until the K-th distance is covered) and
//! ties go to the lower index, so the graph is deterministic.
//!
//! [`BoundaryInfo`]: for each garment Gaussian, the outward direction from the canonical body
//! surface (from the nearest body vertex), its clearance along the vertex normal and a weight
//! that fades with the clearance, for the asymmetric outer-boundary term.

// `!(x > y)` is used on purpose: it also rejects NaN, which `x <= y` would let through.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use avatar::CanonicalBody;
use common::grid::{dist2, PointGrid};

use crate::{Result, TrainError};

/// Neighbours per Gaussian of the graph (paper: K = 8).
pub const K_NEIGHBOURS: usize = 8;

/// The symmetric garment-garment kNN graph with rest geometry.
#[derive(Clone, Debug, PartialEq)]
pub struct GarmentGraph {
    /// Number of nodes (garment Gaussians, in the order of the centres given).
    pub n: usize,
    /// Undirected edges `[i, j]`, `i < j`, ascending.
    pub edges: Vec<[u32; 2]>,
    /// Rest vector `x_i - x_j` of each edge (canonical frame, metres).
    pub rest: Vec<[f32; 3]>,
    /// Rest length `|x_i - x_j|` of each edge.
    pub rest_len: Vec<f32>,
    /// CSR row starts of the adjacency (`n + 1`).
    pub offsets: Vec<u32>,
    /// Neighbours of each node, ascending within a row.
    pub neighbours: Vec<u32>,
    /// Mean rest length (1 when there are no edges): the length unit of the regularisers.
    pub spacing: f32,
}

fn check_points(what: &str, pts: &[[f32; 3]]) -> Result<()> {
    if let Some(i) = pts.iter().position(|p| p.iter().any(|v| !v.is_finite())) {
        return Err(TrainError::Invalid(format!(
            "{what}: point {i} is not finite ({:?})",
            pts[i]
        )));
    }
    if pts.len() >= u32::MAX as usize {
        return Err(TrainError::Invalid(format!(
            "{what}: {} points is too many",
            pts.len()
        )));
    }
    Ok(())
}

/// A grid cell size for `pts`: about `k` points per cell at the mean density of the bounding
/// box, never below 1/1000 of the largest extent (so `PointGrid` never caps its dimensions) nor
/// below `PointGrid`'s own floor.
fn cell_size(pts: &[[f32; 3]], k: usize) -> f32 {
    let mut lo = [f32::INFINITY; 3];
    let mut hi = [f32::NEG_INFINITY; 3];
    for p in pts {
        for c in 0..3 {
            lo[c] = lo[c].min(p[c]);
            hi[c] = hi[c].max(p[c]);
        }
    }
    let ext: [f32; 3] = std::array::from_fn(|c| (hi[c] - lo[c]).max(0.0));
    let emax = ext[0].max(ext[1]).max(ext[2]);
    if !(emax > 0.0) {
        return 1.0;
    }
    let vol: f64 = ext.iter().map(|&e| e.max(emax * 1e-2) as f64).product();
    let cell = (vol * k.max(1) as f64 / pts.len().max(1) as f64).cbrt() as f32;
    cell.max(emax / 1000.0).max(1e-4)
}

/// Exact k nearest neighbours (distance, then index) in `pts` of each of `queries`
/// (`queries[q]` is excluded from its own list when `self_index(q)` is `Some`).
fn knn(
    pts: &[[f32; 3]],
    queries: &[[f32; 3]],
    self_index: impl Fn(usize) -> Option<usize> + Sync,
    k: usize,
) -> Vec<Vec<u32>> {
    if pts.is_empty() || k == 0 {
        return vec![Vec::new(); queries.len()];
    }
    let cell = cell_size(pts, k);
    let grid = PointGrid::new(pts, cell, |_| true);
    // Rings that cover the whole grid from any cell.
    let max_rings = {
        let mut lo = [f32::INFINITY; 3];
        let mut hi = [f32::NEG_INFINITY; 3];
        for p in pts {
            for c in 0..3 {
                lo[c] = lo[c].min(p[c]);
                hi[c] = hi[c].max(p[c]);
            }
        }
        (0..3)
            .map(|c| ((hi[c] - lo[c]) / cell) as usize + 2)
            .max()
            .unwrap_or(2)
    };
    queries
        .par_iter()
        .enumerate()
        .with_min_len(256)
        .map_init(Vec::new, |near: &mut Vec<(f32, u32)>, (q, &p)| {
            let skip = self_index(q);
            let mut r = 1usize;
            loop {
                near.clear();
                grid.for_near(p, r, |j| {
                    if Some(j) != skip {
                        near.push((dist2(pts[j], p), j as u32));
                    }
                });
                near.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
                near.truncate(k);
                // Points outside the ring are farther than r cells from p.
                let covered = near.len() == k && near[k - 1].0.sqrt() <= r as f32 * cell;
                if covered || r >= max_rings {
                    break;
                }
                r += 1;
            }
            near.iter().map(|x| x.1).collect()
        })
        .collect()
}

impl GarmentGraph {
    /// The graph over the garment centres alone (every centre is a garment Gaussian).
    pub fn new(centres: &[[f32; 3]], k: usize) -> Result<Self> {
        check_points("GarmentGraph centres", centres)?;
        let lists = knn(centres, centres, Some, k);
        Ok(Self::from_lists(centres, &lists))
    }

    /// The paper's graph: the kNN graph over all canonical centres (the garment's and the
    /// body layer's `body` centres), keeping the garment-garment edges. Nodes are the garment
    /// centres in order; a garment Gaussian whose neighbours are mostly body Gaussians keeps
    /// fewer edges.
    pub fn with_body(garment: &[[f32; 3]], body: &[[f32; 3]], k: usize) -> Result<Self> {
        check_points("GarmentGraph garment centres", garment)?;
        check_points("GarmentGraph body centres", body)?;
        let all: Vec<[f32; 3]> = garment.iter().chain(body).copied().collect();
        let ng = garment.len();
        let mut lists = knn(&all, garment, Some, k);
        for l in &mut lists {
            l.retain(|&j| (j as usize) < ng);
        }
        Ok(Self::from_lists(garment, &lists))
    }

    fn from_lists(pts: &[[f32; 3]], lists: &[Vec<u32>]) -> Self {
        let n = pts.len();
        let mut edges: Vec<[u32; 2]> = lists
            .iter()
            .enumerate()
            .flat_map(|(i, l)| {
                l.iter()
                    .map(move |&j| [(i as u32).min(j), (i as u32).max(j)])
            })
            .filter(|e| e[0] != e[1])
            .collect();
        edges.sort_unstable();
        edges.dedup();
        let rest: Vec<[f32; 3]> = edges
            .iter()
            .map(|&[i, j]| {
                let (a, b) = (pts[i as usize], pts[j as usize]);
                [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
            })
            .collect();
        let rest_len: Vec<f32> = rest
            .iter()
            .map(|r| (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt())
            .collect();
        let mut count = vec![0u32; n + 1];
        for &[i, j] in &edges {
            count[i as usize + 1] += 1;
            count[j as usize + 1] += 1;
        }
        for i in 0..n {
            count[i + 1] += count[i];
        }
        let mut fill = count.clone();
        let mut neighbours = vec![0u32; count[n] as usize];
        // Edges are sorted, so each row fills in ascending order: for node v, first the
        // neighbours u < v (edges [u, v], ascending u), then the ones above (edges [v, w]).
        let mut lower: Vec<Vec<u32>> = vec![Vec::new(); n];
        for &[i, j] in &edges {
            lower[j as usize].push(i);
        }
        for (v, low) in lower.iter().enumerate() {
            for &u in low {
                neighbours[fill[v] as usize] = u;
                fill[v] += 1;
            }
        }
        for &[i, j] in &edges {
            neighbours[fill[i as usize] as usize] = j;
            fill[i as usize] += 1;
        }
        let spacing = if rest_len.is_empty() {
            1.0
        } else {
            (rest_len.iter().map(|&l| l as f64).sum::<f64>() / rest_len.len() as f64) as f32
        };
        GarmentGraph {
            n,
            edges,
            rest,
            rest_len,
            offsets: count,
            neighbours,
            spacing: if spacing > 0.0 { spacing } else { 1.0 },
        }
    }

    /// Number of undirected edges.
    pub fn n_edges(&self) -> usize {
        self.edges.len()
    }

    /// The neighbours of node `i` (ascending).
    pub fn neighbours_of(&self, i: usize) -> &[u32] {
        &self.neighbours[self.offsets[i] as usize..self.offsets[i + 1] as usize]
    }

    /// The largest node degree.
    pub fn max_degree(&self) -> usize {
        self.offsets
            .windows(2)
            .map(|w| (w[1] - w[0]) as usize)
            .max()
            .unwrap_or(0)
    }
}

/// How the outer-boundary directions and weights are derived.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct BoundaryParams {
    /// Offsets from the nearest vertex up to this length (metres, a couple of body-mesh edges)
    /// use the vertex normal as the direction (the nearest vertex of a point just off the
    /// surface is often beside it, not below it); longer ones on the outer side (a skirt
    /// bridging the legs) use the offset's own direction.
    pub far_offset: f32,
    /// Weight fall-off with the clearance: `w = exp(-max(clearance, 0) / falloff)` (metres;
    /// infinity gives weight 1 everywhere).
    pub falloff: f32,
}

impl Default for BoundaryParams {
    fn default() -> Self {
        BoundaryParams {
            far_offset: 0.03,
            falloff: 0.05,
        }
    }
}

/// Outer-boundary side information per garment Gaussian.
#[derive(Clone, Debug, PartialEq)]
pub struct BoundaryInfo {
    /// Unit outward direction `n_i` from the body surface.
    pub normals: Vec<[f32; 3]>,
    /// Signed distance along the nearest vertex's normal (negative: inside the body).
    pub clearance: Vec<f32>,
    /// Weight of the boundary term (1 on the body, fading with the clearance).
    pub weight: Vec<f32>,
    /// Index of the nearest body vertex.
    pub nearest_vertex: Vec<u32>,
}

impl BoundaryInfo {
    /// From the canonical body: its Da-pose vertices and vertex normals.
    pub fn from_body(
        centres: &[[f32; 3]],
        body: &CanonicalBody,
        params: &BoundaryParams,
    ) -> Result<Self> {
        Self::from_surface(centres, &body.da.vertices, &body.normals, params)
    }

    /// From a body surface given as vertices and unit vertex normals; vertices with a zero
    /// normal (in no face) are skipped. For each centre `x` with nearest vertex `v` (normal
    /// `n_v`) and offset `o = x - v`: the direction is `o / |o|` when
    /// `|o| > far_offset` and `o` lies on the outer side (`o . n_v > 0`), else `n_v`.
    pub fn from_surface(
        centres: &[[f32; 3]],
        vertices: &[[f32; 3]],
        normals: &[[f32; 3]],
        params: &BoundaryParams,
    ) -> Result<Self> {
        check_points("BoundaryInfo centres", centres)?;
        check_points("BoundaryInfo body vertices", vertices)?;
        if vertices.is_empty() {
            return Err(TrainError::Invalid(
                "BoundaryInfo: the body has no vertices".into(),
            ));
        }
        if normals.len() != vertices.len() {
            return Err(TrainError::Invalid(format!(
                "BoundaryInfo: {} normals for {} vertices",
                normals.len(),
                vertices.len()
            )));
        }
        if !(params.far_offset >= 0.0) || !(params.falloff > 0.0) {
            return Err(TrainError::Invalid(format!(
                "BoundaryParams: expected far_offset >= 0 and falloff > 0, got {params:?}"
            )));
        }
        // Only surface vertices: a vertex without a normal is in no face (body models carry
        // helper geometry, e.g. MakeHuman's clothing proxies, that is not body surface).
        let surface: Vec<u32> = (0..vertices.len() as u32)
            .filter(|&v| unit(normals[v as usize]).is_some())
            .collect();
        if surface.is_empty() {
            return Err(TrainError::Invalid(
                "BoundaryInfo: no body vertex has a normal".into(),
            ));
        }
        let pts: Vec<[f32; 3]> = surface.iter().map(|&v| vertices[v as usize]).collect();
        let nearest = knn(&pts, centres, |_| None, 1);
        let rows: Vec<([f32; 3], f32, f32, u32)> = centres
            .par_iter()
            .zip(&nearest)
            .with_min_len(256)
            .map(|(&x, near)| {
                let v = surface[near.first().copied().unwrap_or(0) as usize];
                let p = vertices[v as usize];
                let nv = unit(normals[v as usize]).unwrap_or([0.0, 0.0, 0.0]);
                let o = [x[0] - p[0], x[1] - p[1], x[2] - p[2]];
                let len = (o[0] * o[0] + o[1] * o[1] + o[2] * o[2]).sqrt();
                let along = o[0] * nv[0] + o[1] * nv[1] + o[2] * nv[2];
                let dir = if len > params.far_offset && along > 0.0 {
                    [o[0] / len, o[1] / len, o[2] / len]
                } else {
                    nv
                };
                let w = (-along.max(0.0) / params.falloff).exp();
                (dir, along, w, v)
            })
            .collect();
        Ok(BoundaryInfo {
            normals: rows.iter().map(|r| r.0).collect(),
            clearance: rows.iter().map(|r| r.1).collect(),
            weight: rows.iter().map(|r| r.2).collect(),
            nearest_vertex: rows.iter().map(|r| r.3).collect(),
        })
    }

    /// Number of Gaussians.
    pub fn len(&self) -> usize {
        self.normals.len()
    }

    /// True when there are no Gaussians.
    pub fn is_empty(&self) -> bool {
        self.normals.is_empty()
    }
}

fn unit(v: [f32; 3]) -> Option<[f32; 3]> {
    let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    if l > 1e-12 && l.is_finite() {
        Some([v[0] / l, v[1] / l, v[2] / l])
    } else {
        None
    }
}
