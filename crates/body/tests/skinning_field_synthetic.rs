//! The diffused skinning field on a small procedural mesh with known weights:
//! a torso tube over two leg tubes, mirror-symmetric in x.

use body::skinning_field::{FieldOptions, SkinningField};
use body::SkinWeights;

/// A closed tube along y at (cx, cz) with radius r, from y0 to y1.
fn tube(
    cx: f32,
    cz: f32,
    r: f32,
    y0: f32,
    y1: f32,
    verts: &mut Vec<[f32; 3]>,
    faces: &mut Vec<[u32; 3]>,
) {
    let (ns, nr) = (24usize, 16usize);
    let base = verts.len() as u32;
    for i in 0..=nr {
        let y = y0 + (y1 - y0) * i as f32 / nr as f32;
        for s in 0..ns {
            let a = std::f32::consts::TAU * s as f32 / ns as f32;
            verts.push([cx + r * a.cos(), y, cz + r * a.sin()]);
        }
    }
    for i in 0..nr as u32 {
        for s in 0..ns as u32 {
            let a = base + i * ns as u32 + s;
            let b = base + i * ns as u32 + (s + 1) % ns as u32;
            faces.push([a, b, a + ns as u32]);
            faces.push([b, b + ns as u32, a + ns as u32]);
        }
    }
}

/// Torso (joint 0) over legs (joints 1 = left at +x, 2 = right), 3 joints.
fn two_legs() -> (Vec<[f32; 3]>, Vec<[u32; 3]>, SkinWeights) {
    let mut v = Vec::new();
    let mut f = Vec::new();
    tube(0.0, 0.0, 0.2, 0.0, 0.6, &mut v, &mut f);
    tube(0.1, 0.0, 0.07, -0.8, 0.05, &mut v, &mut f);
    tube(-0.1, 0.0, 0.07, -0.8, 0.05, &mut v, &mut f);
    let mut dense = Vec::new();
    for p in &v {
        let torso = ((p[1] + 0.1) / 0.2).clamp(0.0, 1.0);
        let leg = 1.0 - torso;
        let (l, r) = if p[0] > 0.0 {
            (leg, 0.0)
        } else if p[0] < 0.0 {
            (0.0, leg)
        } else {
            (leg / 2.0, leg / 2.0)
        };
        dense.extend([torso, l, r]);
    }
    (v, f, SkinWeights::from_dense(&dense, 3, 0.0))
}

fn opts(res: usize) -> FieldOptions {
    FieldOptions {
        resolution: res,
        ..Default::default()
    }
}

#[test]
fn weights_are_a_partition_of_unity_everywhere() {
    let (v, f, w) = two_legs();
    let field = SkinningField::build(&v, &f, &w, 3, &opts(48)).unwrap();
    for i in 0..2000 {
        let t = i as f32 / 2000.0;
        let p = [
            (t * 37.0).sin() * 0.4,
            -0.9 + 1.6 * t,
            (t * 53.0).cos() * 0.3,
        ];
        let q = field.query(p);
        let s: f32 = q.iter().sum();
        assert!(q.iter().all(|&x| x >= 0.0));
        // Sum of at most 3 f32 terms after one division: a few ulps of 1.
        assert!((s - 1.0).abs() < 1e-5, "sum {s} at {p:?}");
    }
}

#[test]
fn surface_points_get_their_surface_weights() {
    let (v, f, w) = two_legs();
    let field = SkinningField::build(&v, &f, &w, 3, &opts(64)).unwrap();
    let dense = w.to_dense(3);
    let mut worst: f32 = 0.0;
    for (i, p) in v.iter().enumerate() {
        let q = field.query(*p);
        // Away from the torso/leg transition (y in [-0.1, 0.1]) by more than two voxels
        // (h ~ 2.5 cm) the surface weights are constant over the interpolation cell, so the
        // field must reproduce them up to f16 storage (~5e-4 relative).
        if p[1].abs() > 0.15 {
            for j in 0..3 {
                worst = worst.max((q[j] - dense[i * 3 + j]).abs());
            }
        }
    }
    assert!(worst < 1e-3, "worst {worst}");
}

#[test]
fn mid_plane_between_the_legs_is_symmetric() {
    let (v, f, w) = two_legs();
    let field = SkinningField::build(&v, &f, &w, 3, &opts(64)).unwrap();
    for i in 0..50 {
        let y = -0.7 + 0.6 * i as f32 / 50.0;
        let q = field.query([0.0, y, 0.01 * (i as f32 - 25.0) / 25.0]);
        assert!(
            (q[1] - q[2]).abs() < 1e-3,
            "y {y}: left {} right {}",
            q[1],
            q[2]
        );
        // Off the mid-plane the nearer leg dominates.
        let ql = field.query([0.05, y, 0.0]);
        assert!(ql[1] > ql[2], "y {y}");
    }
}

#[test]
fn gaussian_query_blends_along_its_axes() {
    let (v, f, w) = two_legs();
    let field = SkinningField::build(&v, &f, &w, 3, &opts(64)).unwrap();
    let axes = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0];
    let mut out = vec![0.0; 3];
    // A wide Gaussian centred between the legs, elongated along x: both legs equally.
    field.query_gaussian([0.0, -0.4, 0.0], &axes, [0.05, 0.01, 0.01], &mut out);
    assert!((out[1] - out[2]).abs() < 1e-3 && (out.iter().sum::<f32>() - 1.0).abs() < 1e-5);
    // A tiny Gaussian on the left leg: the left leg.
    field.query_gaussian([0.17, -0.6, 0.0], &axes, [0.001, 0.001, 0.001], &mut out);
    assert!(out[1] > 0.99, "{out:?}");
}

#[test]
fn save_load_round_trip_is_exact() {
    let (v, f, w) = two_legs();
    let mut field = SkinningField::build(&v, &f, &w, 3, &opts(32)).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("field.safetensors");
    field.save(&path).unwrap();
    let loaded = SkinningField::load(&path).unwrap();
    // Stored as f16: compare against the f16-rounded field.
    for x in &mut field.weights {
        *x = half::f16::from_f32(*x).to_f32();
    }
    assert_eq!(loaded, field);
    std::fs::write(&path, b"garbage").unwrap();
    let e = SkinningField::load(&path).unwrap_err().to_string();
    assert!(e.contains("field.safetensors"), "{e}");
}
