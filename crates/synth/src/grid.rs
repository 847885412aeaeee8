//! A uniform hash grid over points for nearest-neighbour queries within a radius.

use crate::vec3::dist2;
use std::collections::HashMap;

/// Points bucketed into cubic cells of side `cell`.
#[derive(Debug, Clone)]
pub struct PointGrid {
    cell: f32,
    /// Cell key -> range into `order`.
    buckets: HashMap<(i32, i32, i32), (u32, u32)>,
    /// Point indices sorted by cell.
    order: Vec<u32>,
}

impl PointGrid {
    /// Buckets `points` (or the subset `subset` of them) into cells of side `cell` (> 0).
    pub fn new(points: &[[f32; 3]], subset: Option<&[u32]>, cell: f32) -> Self {
        let cell = cell.max(1e-4);
        let key = |p: [f32; 3]| {
            (
                (p[0] / cell).floor() as i32,
                (p[1] / cell).floor() as i32,
                (p[2] / cell).floor() as i32,
            )
        };
        let mut keyed: Vec<((i32, i32, i32), u32)> = match subset {
            Some(s) => s.iter().map(|&i| (key(points[i as usize]), i)).collect(),
            None => (0..points.len() as u32)
                .map(|i| (key(points[i as usize]), i))
                .collect(),
        };
        keyed.sort_unstable();
        let mut buckets = HashMap::new();
        let mut start = 0usize;
        for i in 1..=keyed.len() {
            if i == keyed.len() || keyed[i].0 != keyed[start].0 {
                buckets.insert(keyed[start].0, (start as u32, i as u32));
                start = i;
            }
        }
        PointGrid {
            cell,
            buckets,
            order: keyed.into_iter().map(|(_, i)| i).collect(),
        }
    }

    /// Calls `f(index)` for every bucketed point in the cells overlapping the
    /// cube of half-side `r` around `q` (a superset of the points within `r`).
    pub fn for_each_near(&self, q: [f32; 3], r: f32, mut f: impl FnMut(u32)) {
        let lo = q.map(|x| ((x - r) / self.cell).floor() as i32);
        let hi = q.map(|x| ((x + r) / self.cell).floor() as i32);
        for ix in lo[0]..=hi[0] {
            for iy in lo[1]..=hi[1] {
                for iz in lo[2]..=hi[2] {
                    if let Some(&(a, b)) = self.buckets.get(&(ix, iy, iz)) {
                        for &i in &self.order[a as usize..b as usize] {
                            f(i);
                        }
                    }
                }
            }
        }
    }

    /// The bucketed point of `points` nearest to `q` within `r` (ties to the lower index), with its squared distance.
    pub fn nearest(&self, points: &[[f32; 3]], q: [f32; 3], r: f32) -> Option<(u32, f32)> {
        let mut best: Option<(u32, f32)> = None;
        let r2 = r * r;
        self.for_each_near(q, r, |i| {
            let d = dist2(points[i as usize], q);
            if d <= r2 && best.is_none_or(|(bi, bd)| d < bd || (d == bd && i < bi)) {
                best = Some((i, d));
            }
        });
        best
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_matches_brute_force() {
        let mut rng = crate::rng::Rng::new(3, 0);
        let pts: Vec<[f32; 3]> = (0..2000)
            .map(|_| [rng.unit(), rng.unit(), rng.unit()])
            .collect();
        let g = PointGrid::new(&pts, None, 0.05);
        for _ in 0..200 {
            let q = [rng.unit(), rng.unit(), rng.unit()];
            let brute = (0..pts.len())
                .map(|i| (i as u32, dist2(pts[i], q)))
                .filter(|x| x.1 <= 0.01)
                .min_by(|a, b| a.1.total_cmp(&b.1));
            assert_eq!(g.nearest(&pts, q, 0.1).map(|x| x.0), brute.map(|x| x.0));
        }
    }
}
