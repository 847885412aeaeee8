//! Loose garments: where a row of the person mask is much wider than the body silhouette inside
//! it (a skirt or dress flaring out and bridging the legs), the Gaussians of that row move
//! along their normal onto an elliptic cross-section that spans the mask run (depth semi-axis a
//! fixed fraction of the width), never past the run's mid-plane, so the avatar's outline from
//! the photo's camera matches the mask and the skirt is a closed surface.

use render::mesh::NO_FACE;

/// One horizontal run of the person mask and the body silhouette inside it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Run {
    /// First and last mask column.
    pub x0: u32,
    /// Last mask column (inclusive).
    pub x1: u32,
    /// Leftmost body pixel in the run (`u32::MAX`: none).
    pub b0: u32,
    /// Rightmost body pixel in the run.
    pub b1: u32,
}

impl Run {
    /// How much wider the run is than its body pixels.
    pub fn excess(&self) -> u32 {
        if self.b0 == u32::MAX {
            return 0;
        }
        (self.x1 - self.x0).saturating_sub(self.b1 - self.b0)
    }
}

/// Mask runs of every row (CSR: `rows[r]..rows[r+1]` index `runs`).
pub struct RowRuns {
    /// Row starts.
    pub rows: Vec<u32>,
    /// Runs.
    pub runs: Vec<Run>,
}

impl RowRuns {
    /// Runs of `person` (w x h) with the body pixels of `face_id` inside each.
    pub fn new(person: &[bool], face_id: &[u32], w: usize, h: usize) -> Self {
        let mut rows = Vec::with_capacity(h + 1);
        let mut runs = Vec::new();
        rows.push(0);
        for y in 0..h {
            let row = &person[y * w..(y + 1) * w];
            let mut x = 0;
            while x < w {
                if !row[x] {
                    x += 1;
                    continue;
                }
                let x0 = x;
                let (mut b0, mut b1) = (u32::MAX, 0u32);
                while x < w && row[x] {
                    if face_id[y * w + x] != NO_FACE {
                        b0 = b0.min(x as u32);
                        b1 = b1.max(x as u32);
                    }
                    x += 1;
                }
                runs.push(Run {
                    x0: x0 as u32,
                    x1: (x - 1) as u32,
                    b0,
                    b1,
                });
            }
            rows.push(runs.len() as u32);
        }
        RowRuns { rows, runs }
    }

    /// The run of row `y` containing column `x`, or the nearest one within `slack` pixels.
    pub fn at(&self, x: f32, y: f32, slack: f32) -> Option<Run> {
        let h = self.rows.len() - 1;
        if !(y >= 0.0) || y as usize >= h {
            return None;
        }
        let r = y as usize;
        let runs = &self.runs[self.rows[r] as usize..self.rows[r + 1] as usize];
        runs.iter()
            .map(|run| {
                let d = if x < run.x0 as f32 {
                    run.x0 as f32 - x
                } else if x > run.x1 as f32 + 1.0 {
                    x - run.x1 as f32 - 1.0
                } else {
                    0.0
                };
                (d, *run)
            })
            .filter(|(d, _)| *d <= slack)
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .map(|x| x.1)
    }
}

/// The offset `t >= 0` along `n` that takes the camera-space point `c` onto the ellipse
/// centred at (`xc`, `zc`) with semi-axes `a` (camera x) and `b` (depth), stopping at the
/// mid-plane x = xc when the normal points across it. `None` when the point is already outside.
pub fn hull_offset(c: [f32; 3], n: [f32; 3], xc: f32, zc: f32, a: f32, b: f32) -> Option<f32> {
    let (px, pz) = ((c[0] - xc) / a, (c[2] - zc) / b);
    let inside = px * px + pz * pz;
    if inside >= 1.0 {
        return None;
    }
    let (dx, dz) = (n[0] / a, n[2] / b);
    let qa = dx * dx + dz * dz;
    if qa < 1e-9 {
        return None;
    }
    let qb = 2.0 * (px * dx + pz * dz);
    let qc = inside - 1.0;
    let t = (-qb + (qb * qb - 4.0 * qa * qc).max(0.0).sqrt()) / (2.0 * qa);
    let mut t = t.max(0.0);
    if (c[0] - xc) * n[0] < 0.0 && n[0].abs() > 1e-6 {
        t = t.min((xc - c[0]) / n[0]);
    }
    Some(t.max(0.0))
}
