//! The garment kNN graph and the outer-boundary side information.

use std::collections::BTreeSet;

use avatar::animate::fixture::skirt_avatar;
use avatar::{CanonicalBody, ShapeJson};
use train::loss::graph::{BoundaryInfo, BoundaryParams, GarmentGraph, K_NEIGHBOURS};
use train::TrainError;

/// The project's SplitMix64 (`common::rng`).
use common::SplitMix64 as Rng;

fn random_points(n: usize, seed: u64, scale: [f32; 3]) -> Vec<[f32; 3]> {
    let mut r = Rng(seed);
    (0..n)
        .map(|_| {
            [
                r.next_f32() * scale[0],
                r.next_f32() * scale[1],
                r.next_f32() * scale[2],
            ]
        })
        .collect()
}

fn d2(a: [f32; 3], b: [f32; 3]) -> f32 {
    (0..3).map(|c| (a[c] - b[c]) * (a[c] - b[c])).sum()
}

/// Brute-force symmetric kNN edges over `all`, keeping the ones among the first `ng`.
fn brute_edges(all: &[[f32; 3]], ng: usize, k: usize) -> BTreeSet<[u32; 2]> {
    let mut edges = BTreeSet::new();
    for i in 0..ng {
        let mut near: Vec<(f32, usize)> = (0..all.len())
            .filter(|&j| j != i)
            .map(|j| (d2(all[i], all[j]), j))
            .collect();
        near.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        for &(_, j) in near.iter().take(k) {
            if j < ng {
                edges.insert([i.min(j) as u32, i.max(j) as u32]);
            }
        }
    }
    edges
}

fn check_structure(g: &GarmentGraph, pts: &[[f32; 3]]) {
    assert_eq!(g.n, pts.len());
    assert!(
        g.edges.windows(2).all(|w| w[0] < w[1]),
        "edges sorted, unique"
    );
    assert!(g.edges.iter().all(|e| e[0] < e[1]));
    assert_eq!(g.rest.len(), g.edges.len());
    assert_eq!(g.rest_len.len(), g.edges.len());
    for (e, (r, l)) in g.edges.iter().zip(g.rest.iter().zip(&g.rest_len)) {
        let (a, b) = (pts[e[0] as usize], pts[e[1] as usize]);
        for c in 0..3 {
            assert_eq!(r[c], a[c] - b[c]);
        }
        assert!((l - d2(a, b).sqrt()).abs() < 1e-6);
    }
    // Adjacency is the symmetric edge set, ascending per row.
    assert_eq!(g.offsets.len(), g.n + 1);
    let mut from_adj = BTreeSet::new();
    for i in 0..g.n {
        let row = g.neighbours_of(i);
        assert!(row.windows(2).all(|w| w[0] < w[1]));
        for &j in row {
            from_adj.insert([(i as u32).min(j), (i as u32).max(j)]);
            assert!(g.neighbours_of(j as usize).contains(&(i as u32)));
        }
    }
    let from_edges: BTreeSet<[u32; 2]> = g.edges.iter().copied().collect();
    assert_eq!(from_adj, from_edges);
    let mean = g.rest_len.iter().map(|&l| l as f64).sum::<f64>() / g.rest_len.len() as f64;
    assert!((g.spacing as f64 - mean).abs() < 1e-6);
}

#[test]
fn graph_is_the_exact_symmetric_knn_graph() {
    let pts = random_points(600, 1, [0.4, 0.6, 0.1]);
    let g = GarmentGraph::new(&pts, K_NEIGHBOURS).unwrap();
    check_structure(&g, &pts);
    let brute = brute_edges(&pts, pts.len(), K_NEIGHBOURS);
    let ours: BTreeSet<[u32; 2]> = g.edges.iter().copied().collect();
    assert_eq!(ours, brute);
    for i in 0..g.n {
        assert!(g.neighbours_of(i).len() >= K_NEIGHBOURS);
    }
    // Deterministic.
    assert_eq!(g, GarmentGraph::new(&pts, K_NEIGHBOURS).unwrap());
}

#[test]
fn graph_with_body_keeps_garment_garment_edges_only() {
    let garment = random_points(300, 2, [0.3, 0.3, 0.3]);
    let body = random_points(500, 3, [0.3, 0.3, 0.3]);
    let g = GarmentGraph::with_body(&garment, &body, K_NEIGHBOURS).unwrap();
    check_structure(&g, &garment);
    let all: Vec<[f32; 3]> = garment.iter().chain(&body).copied().collect();
    let brute = brute_edges(&all, garment.len(), K_NEIGHBOURS);
    let ours: BTreeSet<[u32; 2]> = g.edges.iter().copied().collect();
    assert_eq!(ours, brute);
    let alone = GarmentGraph::new(&garment, K_NEIGHBOURS).unwrap();
    assert!(g.n_edges() < alone.n_edges());
}

#[test]
fn graph_handles_tiny_and_degenerate_inputs() {
    let g = GarmentGraph::new(&[], K_NEIGHBOURS).unwrap();
    assert_eq!((g.n, g.n_edges(), g.spacing), (0, 0, 1.0));
    let three = [[0.0, 0.0, 0.0], [0.01, 0.0, 0.0], [0.0, 0.02, 0.0]];
    let g = GarmentGraph::new(&three, K_NEIGHBOURS).unwrap();
    assert_eq!(g.edges, vec![[0, 1], [0, 2], [1, 2]]);
    // Duplicated points: edges of length 0, spacing from the rest.
    let dup = [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.03]];
    let g = GarmentGraph::new(&dup, 1).unwrap();
    assert!(g.spacing > 0.0);
    let bad = GarmentGraph::new(&[[f32::NAN, 0.0, 0.0]], K_NEIGHBOURS);
    assert!(matches!(bad, Err(TrainError::Invalid(_))));
}

#[test]
fn boundary_normals_point_away_from_a_plane() {
    // A 21x21 vertex plane at z = 0 with normals +z.
    let mut verts = Vec::new();
    for i in 0..21 {
        for j in 0..21 {
            verts.push([i as f32 * 0.01, j as f32 * 0.01, 0.0]);
        }
    }
    let normals = vec![[0.0, 0.0, 1.0]; verts.len()];
    let centres = [
        [0.1, 0.1, 0.04],   // above, far: offset direction (+z)
        [0.101, 0.1, 0.02], // above, within far_offset: vertex normal
        [0.1, 0.1, -0.01],  // below (inside): vertex normal, negative clearance
        [0.5, 0.1, 0.0],    // beside the plane: offset direction is sideways but o.n = 0
    ];
    let p = BoundaryParams::default();
    let b = BoundaryInfo::from_surface(&centres, &verts, &normals, &p).unwrap();
    assert_eq!(b.len(), 4);
    let close = |a: [f32; 3], e: [f32; 3]| (0..3).all(|c| (a[c] - e[c]).abs() < 1e-5);
    assert!(close(b.normals[0], [0.0, 0.0, 1.0]));
    assert!(close(b.normals[1], [0.0, 0.0, 1.0]));
    assert!(close(b.normals[2], [0.0, 0.0, 1.0]));
    assert!(close(b.normals[3], [0.0, 0.0, 1.0]));
    assert!((b.clearance[0] - 0.04).abs() < 1e-6);
    assert!((b.clearance[2] + 0.01).abs() < 1e-6);
    assert_eq!(b.nearest_vertex[0], 10 * 21 + 10);
    assert_eq!(b.nearest_vertex[3], 20 * 21 + 10);
    assert!((b.weight[0] - (-0.04f32 / p.falloff).exp()).abs() < 1e-6);
    assert_eq!(b.weight[2], 1.0);
    // An oblique offset on the outer side (past the plane's edge) gives its own direction.
    let b = BoundaryInfo::from_surface(&[[0.1, 0.24, 0.03]], &verts, &normals, &p).unwrap();
    assert!(close(b.normals[0], [0.0, 0.8, 0.6]), "{:?}", b.normals[0]);
    let bad = BoundaryInfo::from_surface(&centres, &verts, &normals[..3], &p);
    assert!(matches!(bad, Err(TrainError::Invalid(_))));
}

#[test]
fn boundary_on_the_builtin_body_points_outward() {
    let model = body::builtin::builtin().unwrap();
    let avatar = skirt_avatar(model, 3000, true).unwrap();
    let body = CanonicalBody::new(model, &ShapeJson::to_params(&avatar.shape)).unwrap();
    let garment = avatar.garments[0].gaussians.canonical_means(&body);
    let body_means = avatar.body.canonical_means(&body);
    let g = GarmentGraph::with_body(&garment, &body_means, K_NEIGHBOURS).unwrap();
    check_structure(&g, &garment);
    assert!(
        g.spacing > 0.001 && g.spacing < 0.1,
        "spacing {}",
        g.spacing
    );
    let b = BoundaryInfo::from_body(&garment, &body, &BoundaryParams::default()).unwrap();
    assert_eq!(b.len(), garment.len());
    // The fixture lifts the skirt 1 cm along the normal: directions agree with the nearest
    // vertex normal and the clearance is about 1 cm.
    let mut agree = 0;
    for i in 0..b.len() {
        let nv = body.normals[b.nearest_vertex[i] as usize];
        let n = b.normals[i];
        let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        assert!((len - 1.0).abs() < 1e-4);
        if n[0] * nv[0] + n[1] * nv[1] + n[2] * nv[2] > 0.5 {
            agree += 1;
        }
        assert!(b.weight[i] > 0.0 && b.weight[i] <= 1.0);
    }
    assert!(
        agree as f32 > 0.95 * b.len() as f32,
        "{agree} of {}",
        b.len()
    );
    let mut c = b.clearance.clone();
    c.sort_by(f32::total_cmp);
    let median = c[c.len() / 2];
    assert!(median > 0.003 && median < 0.02, "median clearance {median}");
}
