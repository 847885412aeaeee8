//! A uniform 3D grid over a point set for nearest-neighbour, radius and k-nearest queries.

/// Points bucketed into cubic cells (CSR by cell).
#[derive(Clone, Debug)]
pub struct PointGrid {
    lo: [f32; 3],
    cell: f32,
    dims: [usize; 3],
    start: Vec<u32>,
    items: Vec<u32>,
}

impl PointGrid {
    /// A grid with cell size `cell` over the points `pts` for which `keep` is true.
    pub fn new(pts: &[[f32; 3]], cell: f32, keep: impl Fn(usize) -> bool) -> Self {
        let mut lo = [f32::INFINITY; 3];
        let mut hi = [f32::NEG_INFINITY; 3];
        for (i, p) in pts.iter().enumerate() {
            if keep(i) {
                for c in 0..3 {
                    lo[c] = lo[c].min(p[c]);
                    hi[c] = hi[c].max(p[c]);
                }
            }
        }
        if lo[0].partial_cmp(&hi[0]).is_none_or(|o| o.is_gt()) {
            lo = [0.0; 3];
            hi = [0.0; 3];
        }
        let cell = cell.max(1e-4);
        let dims = std::array::from_fn(|c| (((hi[c] - lo[c]) / cell) as usize + 1).min(1024));
        let n_cells = dims[0] * dims[1] * dims[2];
        let mut count = vec![0u32; n_cells + 1];
        let mut cell_of = vec![u32::MAX; pts.len()];
        let g = PointGrid {
            lo,
            cell,
            dims,
            start: Vec::new(),
            items: Vec::new(),
        };
        for (i, p) in pts.iter().enumerate() {
            if keep(i) {
                let c = g.cell_index(g.coords(*p));
                cell_of[i] = c as u32;
                count[c + 1] += 1;
            }
        }
        for c in 0..n_cells {
            count[c + 1] += count[c];
        }
        let mut fill = count.clone();
        let mut items = vec![0u32; count[n_cells] as usize];
        for (i, &c) in cell_of.iter().enumerate() {
            if c != u32::MAX {
                items[fill[c as usize] as usize] = i as u32;
                fill[c as usize] += 1;
            }
        }
        PointGrid {
            start: count,
            items,
            ..g
        }
    }

    fn coords(&self, p: [f32; 3]) -> [usize; 3] {
        std::array::from_fn(|c| {
            (((p[c] - self.lo[c]) / self.cell).max(0.0) as usize).min(self.dims[c] - 1)
        })
    }

    fn cell_index(&self, k: [usize; 3]) -> usize {
        (k[2] * self.dims[1] + k[1]) * self.dims[0] + k[0]
    }

    /// Calls `f(index)` for every point in the cells within `rings` cells of `p`.
    pub fn for_near(&self, p: [f32; 3], rings: usize, mut f: impl FnMut(usize)) {
        let k = self.coords(p);
        let r = rings as isize;
        for dz in -r..=r {
            for dy in -r..=r {
                for dx in -r..=r {
                    let q = [k[0] as isize + dx, k[1] as isize + dy, k[2] as isize + dz];
                    if (0..3).any(|c| q[c] < 0 || q[c] >= self.dims[c] as isize) {
                        continue;
                    }
                    let c = self.cell_index([q[0] as usize, q[1] as usize, q[2] as usize]);
                    for &i in &self.items[self.start[c] as usize..self.start[c + 1] as usize] {
                        f(i as usize);
                    }
                }
            }
        }
    }

    /// The nearest point to `p` accepted by `accept`, within `rings` cells; (index, distance²).
    pub fn nearest(
        &self,
        pts: &[[f32; 3]],
        p: [f32; 3],
        rings: usize,
        accept: impl Fn(usize) -> bool,
    ) -> Option<(usize, f32)> {
        let mut best: Option<(usize, f32)> = None;
        for r in 1..=rings.max(1) {
            self.for_near(p, r, |i| {
                if accept(i) {
                    let d = dist2(pts[i], p);
                    if best.is_none_or(|b| d < b.1 || (d == b.1 && i < b.0)) {
                        best = Some((i, d));
                    }
                }
            });
            // Anything found within r-1 rings is exact once the ring radius covers it.
            if let Some(b) = best {
                if b.1.sqrt() <= (r as f32 - 0.0) * self.cell {
                    break;
                }
            }
        }
        best
    }
    /// Calls `f(index)` for every point in the cells that can hold points within distance `r`
    /// of `q` (a superset of those points).
    pub fn for_near_radius(&self, q: [f32; 3], r: f32, f: impl FnMut(usize)) {
        let rings = (r / self.cell).ceil().max(1.0);
        let rings = if rings.is_finite() {
            rings.min(1024.0) as usize
        } else {
            1024
        };
        self.for_near(q, rings, f);
    }

    /// The point accepted by `keep` at build time nearest to `q` within distance `r` (ties to
    /// the lower index), with its squared distance: exact, whatever the grid's cell size.
    pub fn nearest_within(&self, pts: &[[f32; 3]], q: [f32; 3], r: f32) -> Option<(usize, f32)> {
        let r2 = r * r;
        let mut best: Option<(usize, f32)> = None;
        self.for_near_radius(q, r, |i| {
            let d = dist2(pts[i], q);
            if d <= r2 && best.is_none_or(|b| d < b.1 || (d == b.1 && i < b.0)) {
                best = Some((i, d));
            }
        });
        best
    }
}

/// Squared distance.
#[inline]
pub fn dist2(a: [f32; 3], b: [f32; 3]) -> f32 {
    let d = [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    d[0] * d[0] + d[1] * d[1] + d[2] * d[2]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::SplitMix64;

    #[test]
    fn nearest_within_matches_brute_force_inside_and_outside_the_box() {
        let mut rng = SplitMix64::new(3);
        let pts: Vec<[f32; 3]> = (0..2000)
            .map(|_| [rng.next_f32(), rng.next_f32(), rng.next_f32()])
            .collect();
        let keep = |i: usize| !i.is_multiple_of(3);
        let g = PointGrid::new(&pts, 0.05, keep);
        for _ in 0..400 {
            // Queries reach 0.2 beyond the unit box, where the grid clamps its cells.
            let q = [0; 3].map(|_| rng.range(-0.2, 1.2));
            let r = rng.range(0.01, 0.3);
            let brute = (0..pts.len())
                .filter(|&i| keep(i))
                .map(|i| (i, dist2(pts[i], q)))
                .filter(|x| x.1 <= r * r)
                .min_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
            assert_eq!(
                g.nearest_within(&pts, q, r),
                brute,
                "query {q:?} radius {r}"
            );
        }
    }
}
