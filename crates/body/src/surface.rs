//! Points on a mesh surface: deterministic area-weighted sampling, barycentric
//! evaluation of positions and interpolated skinning weights.

use crate::model::SkinWeights;

/// A point on a triangle mesh: face index and barycentrics.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfacePoint {
    /// Face index.
    pub face: u32,
    /// Barycentric coordinates (sum 1).
    pub bary: [f32; 3],
}

pub use common::SplitMix64;

/// Triangle area.
pub fn triangle_area(a: [f32; 3], b: [f32; 3], c: [f32; 3]) -> f32 {
    let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
    let v = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
    let n = [
        u[1] * v[2] - u[2] * v[1],
        u[2] * v[0] - u[0] * v[2],
        u[0] * v[1] - u[1] * v[0],
    ];
    0.5 * (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt()
}

/// `n` points sampled uniformly by area over the faces with `face_weight`
/// (e.g. 1 everywhere, or more on the head), deterministic for `seed`.
pub fn sample_surface(
    vertices: &[[f32; 3]],
    faces: &[[u32; 3]],
    face_weight: impl Fn(usize) -> f32,
    n: usize,
    seed: u64,
) -> Vec<SurfacePoint> {
    let mut cdf = Vec::with_capacity(faces.len());
    let mut acc = 0.0f64;
    for (i, f) in faces.iter().enumerate() {
        let [a, b, c] = f.map(|k| vertices[k as usize]);
        acc += (triangle_area(a, b, c) * face_weight(i).max(0.0)) as f64;
        cdf.push(acc);
    }
    if acc <= 0.0 {
        return Vec::new();
    }
    let mut rng = SplitMix64::new(seed);
    (0..n)
        .map(|_| {
            let r = rng.next_f64() * acc;
            let face = cdf.partition_point(|&c| c <= r).min(faces.len() - 1);
            // Uniform barycentrics: fold the unit square onto the triangle.
            let (mut u, mut v) = (rng.next_f64() as f32, rng.next_f64() as f32);
            if u + v > 1.0 {
                u = 1.0 - u;
                v = 1.0 - v;
            }
            SurfacePoint {
                face: face as u32,
                bary: [1.0 - u - v, u, v],
            }
        })
        .collect()
}

/// Position of a surface point on a mesh.
pub fn surface_position(vertices: &[[f32; 3]], faces: &[[u32; 3]], p: &SurfacePoint) -> [f32; 3] {
    let f = faces[p.face as usize];
    let mut out = [0.0; 3];
    for k in 0..3 {
        let v = vertices[f[k] as usize];
        for c in 0..3 {
            out[c] += p.bary[k] * v[c];
        }
    }
    out
}

/// Skinning weights of surface points, interpolated from the vertex weights.
pub fn surface_weights(
    skin: &SkinWeights,
    faces: &[[u32; 3]],
    points: &[SurfacePoint],
) -> SkinWeights {
    let mut out = SkinWeights {
        offsets: Vec::with_capacity(points.len() + 1),
        joints: Vec::new(),
        weights: Vec::new(),
    };
    out.offsets.push(0);
    let mut row: Vec<(u16, f32)> = Vec::with_capacity(24);
    for p in points {
        row.clear();
        let f = faces[p.face as usize];
        for (&vi, &b) in f.iter().zip(&p.bary) {
            for (j, w) in skin.influences(vi as usize) {
                let w = w * b;
                match row.iter_mut().find(|(jj, _)| *jj as usize == j) {
                    Some(e) => e.1 += w,
                    None => row.push((j as u16, w)),
                }
            }
        }
        row.sort_by_key(|e| e.0);
        for &(j, w) in &row {
            if w != 0.0 {
                out.joints.push(j);
                out.weights.push(w);
            }
        }
        out.offsets.push(out.joints.len() as u32);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sampling_is_deterministic_and_area_weighted() {
        // Two triangles, the second three times as large.
        let v = [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [3.0, 0.0, 0.0],
            [0.0, 3.0, 0.0],
        ];
        let f = [[0, 1, 2], [0, 3, 4]];
        let a = sample_surface(&v, &f, |_| 1.0, 20000, 7);
        let b = sample_surface(&v, &f, |_| 1.0, 20000, 7);
        assert_eq!(a, b);
        let big = a.iter().filter(|p| p.face == 1).count() as f32 / a.len() as f32;
        // Areas 0.5 and 4.5: 90 % on the big one; 20000 draws give sd ~0.2 %.
        assert!((big - 0.9).abs() < 0.01, "{big}");
        assert!(a.iter().all(|p| p.bary.iter().all(|&x| x >= 0.0)));
    }

    #[test]
    fn interpolated_weights_sum_to_one() {
        let skin = SkinWeights::from_dense(&[1.0, 0.0, 0.0, 1.0, 0.5, 0.5], 2, 0.0);
        let f = [[0u32, 1, 2]];
        let w = surface_weights(
            &skin,
            &f,
            &[SurfacePoint {
                face: 0,
                bary: [0.2, 0.3, 0.5],
            }],
        );
        let d = w.to_dense(2);
        assert!((d[0] - 0.45).abs() < 1e-6 && (d[1] - 0.55).abs() < 1e-6);
    }
}
