//! Silhouette chamfer: a geometric term on the projected garment centres that reaches further
//! than a splat's footprint. The photometric and alpha terms only move a Gaussian by the pixels
//! it covers, so a hem that flares 10 px beyond the skinned one (a twirl) gives the centres no
//! gradient at all; this term pulls them by distance.
//!
//! With `u_i` the projected centre of garment Gaussian `i` (pixels), `P` the true person mask
//! and `G` the true garment mask:
//! - outside: every centre outside `P` is pulled to its nearest `P` pixel `n_i`,
//!   `L_out = mean_i 0.5 |u_i - n_i|^2` over all projected centres (inside `P` a centre costs
//!   nothing: it may be hidden behind the body);
//! - uncovered: every `G` pixel `q` the render leaves uncovered (alpha below
//!   [`ChamferParams::coverage`]) pulls its nearest centre `c(q)` towards it,
//!   `L_unc = mean_q 0.5 |u_c(q) - q|^2`.
//!
//! Distances are in units of the image's larger side, so the weights do not depend on the
//! resolution. The nearest-mask-pixel map is an exact Euclidean feature transform
//! (Felzenszwalb-Huttenlocher lower envelope, run on rows then columns).

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::error::{Result, TrainError};

/// Parameters of [`silhouette_chamfer`]. The default weights (300) make the term O(0.1) at a
/// 15 px gap on a 256 px frame, on par with the image terms; at 100 the garment-region gain of
/// the trained module was half as large on a held-out set (BENCHMARKS.md).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ChamferParams {
    /// Weight of the outside term.
    pub outside: f32,
    /// Weight of the uncovered term.
    pub uncovered: f32,
    /// A true garment pixel is uncovered where the rendered alpha is below this.
    pub coverage: f32,
}

impl Default for ChamferParams {
    fn default() -> Self {
        ChamferParams {
            outside: 300.0,
            uncovered: 300.0,
            coverage: 0.5,
        }
    }
}

/// The value and the gradient with respect to each projected centre.
#[derive(Clone, Debug, PartialEq)]
pub struct ChamferLoss {
    /// Weighted total.
    pub total: f64,
    /// Unweighted outside and uncovered terms.
    pub terms: [f64; 2],
    /// dL/du per centre (pixels), zero for centres not projected.
    pub grad: Vec<[f32; 2]>,
}

const FAR: f32 = 1e20;

/// 1-D squared-distance transform of `f` (0 at sites, [`FAR`] elsewhere) with the index of the
/// nearest site: the lower envelope of parabolas.
fn dt_1d(f: &[f32], d: &mut [f32], arg: &mut [usize], v: &mut [usize], z: &mut [f32]) {
    let n = f.len();
    let mut k = 0usize;
    let first = (0..n).find(|&q| f[q] < FAR);
    let Some(q0) = first else {
        d.fill(FAR);
        arg.fill(usize::MAX);
        return;
    };
    v[0] = q0;
    z[0] = f32::NEG_INFINITY;
    z[1] = f32::INFINITY;
    for q in q0 + 1..n {
        if f[q] >= FAR {
            continue;
        }
        loop {
            let p = v[k];
            let s = ((f[q] + (q * q) as f32) - (f[p] + (p * p) as f32)) / (2.0 * (q - p) as f32);
            // z[0] = -inf, so this stops at k = 0 at the latest.
            if s <= z[k] {
                k -= 1;
            } else {
                k += 1;
                v[k] = q;
                z[k] = s;
                z[k + 1] = f32::INFINITY;
                break;
            }
        }
    }
    let mut k = 0usize;
    for q in 0..n {
        while z[k + 1] < q as f32 {
            k += 1;
        }
        let p = v[k];
        let dq = q as f32 - p as f32;
        d[q] = dq * dq + f[p];
        arg[q] = p;
    }
}

/// For every pixel of a `w x h` image, the index of the nearest pixel where `mask` is true
/// (`None` when the mask is empty): an exact Euclidean feature transform.
pub fn nearest_mask_pixel(mask: &[bool], w: usize, h: usize) -> Option<Vec<u32>> {
    if !mask.iter().any(|&m| m) {
        return None;
    }
    // Rows: distance and nearest column within each row.
    let mut row_d = vec![FAR; w * h];
    let mut row_x = vec![0u32; w * h];
    row_d
        .par_chunks_mut(w)
        .zip(row_x.par_chunks_mut(w))
        .enumerate()
        .for_each(|(y, (d, xs))| {
            let f: Vec<f32> = (0..w)
                .map(|x| if mask[y * w + x] { 0.0 } else { FAR })
                .collect();
            let (mut arg, mut v, mut z) = (vec![0; w], vec![0; w], vec![0.0; w + 1]);
            dt_1d(&f, d, &mut arg, &mut v, &mut z);
            for (o, a) in xs.iter_mut().zip(&arg) {
                *o = if *a == usize::MAX { 0 } else { *a as u32 };
            }
        });
    // Columns over the row distances.
    let cols: Vec<Vec<u32>> = (0..w)
        .into_par_iter()
        .map(|x| {
            let f: Vec<f32> = (0..h).map(|y| row_d[y * w + x]).collect();
            let (mut d, mut arg, mut v, mut z) =
                (vec![0.0; h], vec![0; h], vec![0; h], vec![0.0; h + 1]);
            dt_1d(&f, &mut d, &mut arg, &mut v, &mut z);
            (0..h)
                .map(|y| {
                    let yy = arg[y];
                    (yy * w) as u32 + row_x[yy * w + x]
                })
                .collect()
        })
        .collect();
    let mut out = vec![0u32; w * h];
    for (x, col) in cols.iter().enumerate() {
        for (y, &i) in col.iter().enumerate() {
            out[y * w + x] = i;
        }
    }
    Some(out)
}

/// Cell side of the centre grid used to find each uncovered pixel's nearest centre.
const CELL: usize = 8;

/// The silhouette chamfer of the projected garment centres `centres` (pixels; `None` for a
/// centre behind the camera) against the true `person` and `garment` masks and the rendered
/// `alpha`, all `w x h`.
pub fn silhouette_chamfer(
    centres: &[Option<[f32; 2]>],
    person: &[bool],
    garment: &[bool],
    alpha: &[f32],
    w: usize,
    h: usize,
    params: &ChamferParams,
) -> Result<ChamferLoss> {
    let n = w * h;
    if person.len() != n || garment.len() != n || alpha.len() != n {
        return Err(TrainError::Invalid(format!(
            "silhouette chamfer: masks and alpha must be {w}x{h} = {n} values, got {}, {} and {}",
            person.len(),
            garment.len(),
            alpha.len()
        )));
    }
    let scale = w.max(h).max(1) as f32;
    let inv2 = 1.0 / (scale * scale);
    let mut grad = vec![[0.0f32; 2]; centres.len()];
    let projected = centres.iter().filter(|c| c.is_some()).count().max(1) as f64;
    // Outside the person.
    let mut l_out = 0.0f64;
    if params.outside > 0.0 {
        if let Some(near) = nearest_mask_pixel(person, w, h) {
            let c_out = params.outside / projected as f32;
            for (c, g) in centres.iter().zip(grad.iter_mut()) {
                let Some(u) = c else { continue };
                let px = u[0].clamp(0.0, (w - 1) as f32) as usize;
                let py = u[1].clamp(0.0, (h - 1) as f32) as usize;
                let inside_image = u[0] >= 0.0 && u[1] >= 0.0 && u[0] < w as f32 && u[1] < h as f32;
                if inside_image && person[py * w + px] {
                    continue;
                }
                let q = near[py * w + px] as usize;
                let d = [u[0] - (q % w) as f32 - 0.5, u[1] - (q / w) as f32 - 0.5];
                let (dx, dy) = (d[0] as f64, d[1] as f64);
                l_out += 0.5 * (dx * dx + dy * dy) * inv2 as f64;
                g[0] += c_out * d[0] * inv2;
                g[1] += c_out * d[1] * inv2;
            }
        }
    }
    let l_out = l_out / projected;
    // Uncovered garment pixels pull their nearest centre.
    let mut l_unc = 0.0f64;
    if params.uncovered > 0.0 {
        let uncovered: Vec<usize> = (0..n)
            .filter(|&p| garment[p] && alpha[p] < params.coverage)
            .collect();
        let (gw, gh) = (w.div_ceil(CELL), h.div_ceil(CELL));
        let mut cells: Vec<Vec<u32>> = vec![Vec::new(); gw * gh];
        for (i, c) in centres.iter().enumerate() {
            if let Some(u) = c {
                if u[0] >= 0.0 && u[1] >= 0.0 && u[0] < w as f32 && u[1] < h as f32 {
                    cells[(u[1] as usize / CELL) * gw + u[0] as usize / CELL].push(i as u32);
                }
            }
        }
        let nearest = |p: usize| -> Option<(usize, f32)> {
            let (qx, qy) = ((p % w) as f32 + 0.5, (p / w) as f32 + 0.5);
            let (cx, cy) = ((p % w) / CELL, (p / w) / CELL);
            let mut best: Option<(usize, f32)> = None;
            for ring in 0..gw.max(gh) {
                // Every centre in a ring r cell is at least (r - 1) * CELL away.
                if let Some((_, d2)) = best {
                    let lim = (ring.saturating_sub(1) * CELL) as f32;
                    if lim * lim > d2 {
                        break;
                    }
                }
                let (x0, x1) = (cx.saturating_sub(ring), (cx + ring).min(gw - 1));
                let (y0, y1) = (cy.saturating_sub(ring), (cy + ring).min(gh - 1));
                for yy in y0..=y1 {
                    for xx in x0..=x1 {
                        let on_ring = xx + ring == cx
                            || xx == cx + ring
                            || yy + ring == cy
                            || yy == cy + ring;
                        if !on_ring {
                            continue;
                        }
                        for &i in &cells[yy * gw + xx] {
                            let Some(u) = centres[i as usize] else {
                                continue;
                            };
                            let d2 = (u[0] - qx).powi(2) + (u[1] - qy).powi(2);
                            if best
                                .is_none_or(|(bi, bd)| d2 < bd || (d2 == bd && (i as usize) < bi))
                            {
                                best = Some((i as usize, d2));
                            }
                        }
                    }
                }
            }
            best
        };
        let pulls: Vec<(usize, [f32; 2])> = uncovered
            .par_iter()
            .with_min_len(64)
            .filter_map(|&p| {
                let (i, _) = nearest(p)?;
                let u = centres[i]?;
                let q = [(p % w) as f32 + 0.5, (p / w) as f32 + 0.5];
                Some((i, [u[0] - q[0], u[1] - q[1]]))
            })
            .collect();
        let m = pulls.len().max(1) as f32;
        let c_unc = params.uncovered / m;
        for (i, d) in pulls {
            l_unc += 0.5 * ((d[0] as f64).powi(2) + (d[1] as f64).powi(2)) * inv2 as f64;
            grad[i][0] += c_unc * d[0] * inv2;
            grad[i][1] += c_unc * d[1] * inv2;
        }
        l_unc /= m as f64;
    }
    Ok(ChamferLoss {
        total: params.outside as f64 * l_out + params.uncovered as f64 * l_unc,
        terms: [l_out, l_unc],
        grad,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lcg(s: &mut u64) -> f32 {
        *s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (*s >> 40) as f32 / (1u64 << 24) as f32
    }

    #[test]
    fn the_feature_transform_is_exact_against_brute_force() {
        let (w, h) = (37, 23);
        let mut s = 3u64;
        for density in [0.002f32, 0.05, 0.5] {
            let mask: Vec<bool> = (0..w * h).map(|_| lcg(&mut s) < density).collect();
            if !mask.iter().any(|&m| m) {
                continue;
            }
            let near = nearest_mask_pixel(&mask, w, h).unwrap();
            for p in 0..w * h {
                let d2 = |q: usize| {
                    let dx = (p % w) as i64 - (q % w) as i64;
                    let dy = (p / w) as i64 - (q / w) as i64;
                    dx * dx + dy * dy
                };
                let best = (0..w * h).filter(|&q| mask[q]).map(d2).min().unwrap();
                assert!(mask[near[p] as usize]);
                assert_eq!(d2(near[p] as usize), best, "pixel {p}, density {density}");
            }
        }
        assert!(nearest_mask_pixel(&[false; 12], 4, 3).is_none());
    }

    #[test]
    fn chamfer_gradient_matches_finite_differences() {
        let (w, h) = (48, 40);
        // A person disc and a garment ellipse in its lower half; the render covers the top.
        let person: Vec<bool> = (0..w * h)
            .map(|p| {
                let (x, y) = ((p % w) as f32 - 24.0, (p / w) as f32 - 20.0);
                x * x + y * y < 15.0 * 15.0
            })
            .collect();
        let garment: Vec<bool> = (0..w * h).map(|p| person[p] && (p / w) > 22).collect();
        let alpha: Vec<f32> = (0..w * h)
            .map(|p| if (p / w) < 28 { 1.0 } else { 0.0 })
            .collect();
        let mut s = 9u64;
        let centres: Vec<Option<[f32; 2]>> = (0..60)
            .map(|i| {
                if i == 7 {
                    None
                } else {
                    Some([lcg(&mut s) * 60.0 - 6.0, lcg(&mut s) * 50.0 - 5.0])
                }
            })
            .collect();
        let p = ChamferParams::default();
        let l = silhouette_chamfer(&centres, &person, &garment, &alpha, w, h, &p).unwrap();
        assert!(l.terms[0] > 0.0 && l.terms[1] > 0.0, "{:?}", l.terms);
        assert_eq!(l.grad[7], [0.0, 0.0]);
        let eps = 1e-3f32;
        let mut checked = 0;
        for i in 0..centres.len() {
            for c in 0..2 {
                let Some(u) = centres[i] else { continue };
                // The masks' nearest pixel is constant inside a pixel: skip steps across a
                // pixel edge.
                if u.iter().any(|x| (x - x.round()).abs() < 4.0 * eps) {
                    continue;
                }
                let at = |e: f32| {
                    let mut cs = centres.clone();
                    let mut v = u;
                    v[c] += e;
                    cs[i] = Some(v);
                    silhouette_chamfer(&cs, &person, &garment, &alpha, w, h, &p)
                        .unwrap()
                        .total
                };
                let (lp, l0, lm) = (at(eps), l.total, at(-eps));
                let fd = (lp - lm) / (2.0 * eps as f64);
                let an = l.grad[i][c] as f64;
                // A kink (an uncovered pixel's nearest centre switching) makes the one-sided
                // slopes disagree: the gradient is one-sided there, skip it.
                let (fwd, bwd) = ((lp - l0) / eps as f64, (l0 - lm) / eps as f64);
                if (fwd - bwd).abs() > 1e-2 * fd.abs().max(1e-6) {
                    continue;
                }
                // Piecewise quadratic in u, so the central difference is exact between kinks
                // (pixel edges and nearest-centre switches skipped above); what is left is
                // u + eps rounded to float32: |u| <= 60 px at 6e-8 relative is <= 4e-6 px
                // against the 1e-3 px step, 0.4 % relative; 1 % bounds it.
                if (fd - an).abs() > 1e-6 + 1e-2 * an.abs() {
                    panic!("centre {i} axis {c}: finite difference {fd} vs {an}");
                }
                checked += usize::from(an != 0.0);
            }
        }
        assert!(checked > 20, "only {checked} nonzero gradients");
    }
}
