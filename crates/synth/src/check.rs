//! Physical sanity measures of a simulation against the actual posed body
//! mesh: signed distance of garment vertices (closest point on the mesh),
//! edge strain statistics.

use crate::vec3::{add, dot, normalize, scale, sub, vertex_normals};
use common::grid::PointGrid;

/// Closest point on triangle (a, b, c) to p, with its barycentrics.
pub fn closest_on_triangle(
    p: [f32; 3],
    a: [f32; 3],
    b: [f32; 3],
    c: [f32; 3],
) -> ([f32; 3], [f32; 3]) {
    let ab = sub(b, a);
    let ac = sub(c, a);
    let ap = sub(p, a);
    let (d1, d2) = (dot(ab, ap), dot(ac, ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return (a, [1.0, 0.0, 0.0]);
    }
    let bp = sub(p, b);
    let (d3, d4) = (dot(ab, bp), dot(ac, bp));
    if d3 >= 0.0 && d4 <= d3 {
        return (b, [0.0, 1.0, 0.0]);
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return (add(a, scale(ab, v)), [1.0 - v, v, 0.0]);
    }
    let cp = sub(p, c);
    let (d5, d6) = (dot(ab, cp), dot(ac, cp));
    if d6 >= 0.0 && d5 <= d6 {
        return (c, [0.0, 0.0, 1.0]);
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return (add(a, scale(ac, w)), [1.0 - w, 0.0, w]);
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return (add(b, scale(sub(c, b), w)), [0.0, 1.0 - w, w]);
    }
    let denom = 1.0 / (va + vb + vc);
    let (v, w) = (vb * denom, vc * denom);
    (add(a, add(scale(ab, v), scale(ac, w))), [1.0 - v - w, v, w])
}

/// A posed body mesh prepared for signed-distance queries near its surface.
pub struct MeshDistance<'a> {
    vertices: &'a [[f32; 3]],
    faces: &'a [[u32; 3]],
    normals: Vec<[f32; 3]>,
    centroids: Vec<[f32; 3]>,
    grid: PointGrid,
    reach: f32,
}

impl<'a> MeshDistance<'a> {
    /// Prepares the mesh; queries look `reach` metres around the point (plus the largest face size).
    pub fn new(vertices: &'a [[f32; 3]], faces: &'a [[u32; 3]], reach: f32) -> Self {
        let centroids: Vec<[f32; 3]> = faces
            .iter()
            .map(|f| {
                let [a, b, c] = f.map(|k| vertices[k as usize]);
                scale(add(add(a, b), c), 1.0 / 3.0)
            })
            .collect();
        let grid = PointGrid::new(&centroids, 0.04, |_| true);
        MeshDistance {
            vertices,
            faces,
            normals: vertex_normals(vertices, faces),
            centroids,
            grid,
            reach,
        }
    }

    /// Signed distance to the mesh (negative inside, by the interpolated vertex
    /// normal at the closest point); `None` when no face is within reach.
    pub fn signed_distance(&self, p: [f32; 3]) -> Option<f32> {
        let mut best: Option<(f32, u32, [f32; 3], [f32; 3])> = None;
        self.grid.for_near_radius(p, self.reach + 0.04, |fi| {
            let fi = fi as u32;
            let f = self.faces[fi as usize];
            let [a, b, c] = f.map(|k| self.vertices[k as usize]);
            let (q, bary) = closest_on_triangle(p, a, b, c);
            let d = crate::vec3::dist2(p, q);
            if best.is_none_or(|(bd, bf, _, _)| d < bd || (d == bd && fi < bf)) {
                best = Some((d, fi, q, bary));
            }
        });
        let _ = &self.centroids;
        let (d2, fi, q, bary) = best?;
        let f = self.faces[fi as usize];
        let mut n = [0.0f32; 3];
        for k in 0..3 {
            n = add(n, scale(self.normals[f[k] as usize], bary[k]));
        }
        let s = dot(sub(p, q), normalize(n));
        Some(if s < 0.0 { -d2.sqrt() } else { d2.sqrt() })
    }
}

/// Fraction of `values` with `|v| <= bound`.
pub fn fraction_within(values: &[f32], bound: f32) -> f64 {
    if values.is_empty() {
        return 1.0;
    }
    values.iter().filter(|v| v.abs() <= bound).count() as f64 / values.len() as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closest_point_regions() {
        let (a, b, c) = ([0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]);
        let q = closest_on_triangle([0.2, 0.2, 1.0], a, b, c).0;
        assert!((q[0] - 0.2).abs() < 1e-6 && (q[1] - 0.2).abs() < 1e-6 && q[2] == 0.0);
        assert_eq!(closest_on_triangle([-1.0, -1.0, 0.0], a, b, c).0, a);
        assert_eq!(
            closest_on_triangle([0.5, -1.0, 0.0], a, b, c).0,
            [0.5, 0.0, 0.0]
        );
        let q = closest_on_triangle([1.0, 1.0, 0.0], a, b, c).0;
        assert!((q[0] - 0.5).abs() < 1e-6 && (q[1] - 0.5).abs() < 1e-6);
    }

    #[test]
    fn signed_distance_of_a_tetrahedron() {
        // Outward-wound tetrahedron: centre inside, far corner outside.
        let v = [
            [0.0, 0.0, 0.0],
            [0.1, 0.0, 0.0],
            [0.0, 0.1, 0.0],
            [0.0, 0.0, 0.1],
        ];
        let f = [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]];
        let m = MeshDistance::new(&v, &f, 0.2);
        assert!(m.signed_distance([0.02, 0.02, 0.02]).unwrap() < 0.0);
        assert!(m.signed_distance([0.1, 0.1, 0.1]).unwrap() > 0.0);
        let d = m.signed_distance([0.03, 0.03, -0.05]).unwrap();
        assert!((d - 0.05).abs() < 1e-6, "{d}");
    }
}
