//! Silhouette matching: Gaussians on the rim of the body silhouette move outward along their
//! normal until the avatar's outline from the photo's camera meets the person mask, so a loose
//! skirt or dress flares out from the legs and bridges the gap between them.

use rayon::prelude::*;
use render::mesh::NO_FACE;

use crate::imaging::Projector;
use common::grid::PointGrid;

/// Settings of the silhouette fit.
#[derive(Clone, Debug, PartialEq)]
pub struct SilhouetteOptions {
    /// A Gaussian is on the rim when |cos(normal, view ray)| is below this.
    pub rim_cos: f32,
    /// Longest offset in metres.
    pub max_offset: f32,
    /// Longest offset of a rim Gaussian outside a loose-garment row (hair, loose sleeves).
    pub max_rim_offset: f32,
    /// Longest inward pull (metres) of rim Gaussians that fall outside the person mask.
    pub max_inset: f32,
    /// Offsets shorter than this many pixels are dropped (mask softness, fit noise).
    pub min_pixels: f32,
    /// A mask run counts as loose (hull mode) when it is wider than its body pixels by this
    /// fraction of the person's height in pixels.
    pub loose_fraction: f32,
    /// Depth semi-axis of the loose cross-section relative to its width semi-axis.
    pub depth_ratio: f32,
    /// Neighbour radius of the smoothing pass (metres, canonical space).
    pub smooth_radius: f32,
}

impl Default for SilhouetteOptions {
    fn default() -> Self {
        SilhouetteOptions {
            rim_cos: 0.4,
            max_offset: 0.35,
            max_inset: 0.03,
            max_rim_offset: 0.04,
            loose_fraction: 0.03,
            depth_ratio: 0.8,
            min_pixels: 2.0,
            smooth_radius: 0.03,
        }
    }
}

/// What the fit needs per Gaussian, all in the photo pose except `canon`.
pub struct RimInput<'a> {
    /// Posed centres.
    pub posed: &'a [[f32; 3]],
    /// Posed unit normals.
    pub posed_normals: &'a [[f32; 3]],
    /// Canonical centres (for smoothing).
    pub canon: &'a [[f32; 3]],
    /// Body-silhouette face id per pixel (mesh z-buffer of the posed body).
    pub face_id: &'a [u32],
    /// Person mask (true = person), photo resolution.
    pub person: &'a [bool],
    /// Body group of each mesh face (to tell another limb from the same one).
    pub face_group: &'a [u8],
    /// Group of each Gaussian.
    pub group: &'a [u8],
    /// Whether each Gaussian may take part in the loose-garment hull (not arms, hands, head).
    pub hull_ok: &'a [bool],
    /// Mask runs per row.
    pub runs: &'a super::hull::RowRuns,
    /// Person height in pixels.
    pub person_px: f32,
    /// Camera-space depth of the body's root (centre of the hull cross-sections).
    pub root_depth: f32,
}

/// Offset lengths (metres) along the normal for every Gaussian (0 for most).
pub fn fit_offsets(
    proj: &Projector,
    camera_centre: [f32; 3],
    inp: &RimInput,
    opts: &SilhouetteOptions,
) -> Vec<f32> {
    let (w, h) = (proj.width, proj.height);
    let n = inp.posed.len();
    let raw: Vec<f32> = (0..n)
        .into_par_iter()
        .with_min_len(1024)
        .map(|i| {
            let p = inp.posed[i];
            let nr = inp.posed_normals[i];
            if inp.hull_ok[i] {
                if let Some(t) = loose(proj, inp, opts, p, nr) {
                    return t;
                }
            }
            let ray = [
                p[0] - camera_centre[0],
                p[1] - camera_centre[1],
                p[2] - camera_centre[2],
            ];
            let len = (ray[0] * ray[0] + ray[1] * ray[1] + ray[2] * ray[2]).sqrt();
            let cos = (ray[0] * nr[0] + ray[1] * nr[1] + ray[2] * nr[2]) / len.max(1e-9);
            if cos.abs() > opts.rim_cos {
                return 0.0;
            }
            let eps = 0.01;
            let (Some(a), Some(b)) = (
                proj.project(p),
                proj.project([p[0] + eps * nr[0], p[1] + eps * nr[1], p[2] + eps * nr[2]]),
            ) else {
                return 0.0;
            };
            let d = [b[0] - a[0], b[1] - a[1]];
            let px_per_m = (d[0] * d[0] + d[1] * d[1]).sqrt() / eps;
            if !(px_per_m > 1e-3) {
                return 0.0;
            }
            let dir = [d[0] / (px_per_m * eps), d[1] / (px_per_m * eps)];
            if let Some(px) = pixel(a, w, h) {
                if !inp.person[px] {
                    // Outside the person: pull in until the mask starts (fit too wide here).
                    let max_in = (opts.max_inset * px_per_m) as usize;
                    return inward(a, dir, max_in, inp, w, h).map_or(0.0, |l| -l / px_per_m);
                }
            }
            let max_px = (opts.max_offset * px_per_m).min((w + h) as f32) as usize;
            march(a, dir, max_px, inp, inp.group[i], w, h)
                .filter(|&l| l >= opts.min_pixels)
                .map_or(0.0, |l| (l / px_per_m).min(opts.max_rim_offset))
        })
        .collect();
    let mut out = smooth(&raw, inp, opts);
    keep_inside_mask(&mut out, proj, inp);
    out
}

/// Shortens every outward offset whose end falls outside the person mask to the longest that
/// stays inside (bisection, to about 1 % of the offset): every point of the person projects
/// into its mask from the photo's camera, so an offset that leaves it (smoothing carried a
/// rim Gaussian's march to a neighbour whose normal points off the body, beside the neck or
/// behind the head) makes a floater the photo contradicts. Offsets whose start is already
/// outside are left to the inward pull.
fn keep_inside_mask(offsets: &mut [f32], proj: &Projector, inp: &RimInput) {
    let (w, h) = (proj.width, proj.height);
    let inside = |i: usize, l: f32| {
        let (p, n) = (inp.posed[i], inp.posed_normals[i]);
        proj.project([p[0] + l * n[0], p[1] + l * n[1], p[2] + l * n[2]])
            .and_then(|a| pixel(a, w, h))
            .is_some_and(|k| inp.person[k])
    };
    offsets
        .par_iter_mut()
        .enumerate()
        .with_min_len(1024)
        .for_each(|(i, l)| {
            if *l <= 0.0 || inside(i, *l) || !inside(i, 0.0) {
                return;
            }
            let (mut lo, mut hi) = (0.0f32, *l);
            for _ in 0..7 {
                let mid = 0.5 * (lo + hi);
                if inside(i, mid) {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            *l = lo;
        });
}

/// Hull-mode offset if the Gaussian's mask run is loose.
fn loose(
    proj: &Projector,
    inp: &RimInput,
    opts: &SilhouetteOptions,
    p: [f32; 3],
    n: [f32; 3],
) -> Option<f32> {
    let a = proj.project(p)?;
    let run = inp.runs.at(a[0], a[1], 2.0)?;
    if (run.excess() as f32) < opts.loose_fraction * inp.person_px {
        return None;
    }
    let c = proj.to_camera(p);
    let nc = proj.rotate(n);
    let z = c[2];
    let f = proj.focal();
    let to_x = |px: f32| (px - proj.cx()) * z / f;
    let (xl, xr) = (to_x(run.x0 as f32), to_x(run.x1 as f32 + 1.0));
    let half = 0.5 * (xr - xl);
    if !(half > 1e-3) {
        return None;
    }
    let t = super::hull::hull_offset(
        c,
        nc,
        0.5 * (xl + xr),
        inp.root_depth,
        half,
        opts.depth_ratio * half,
    )
    .unwrap_or(0.0);
    Some(t.min(opts.max_offset))
}

fn pixel(a: [f32; 3], w: usize, h: usize) -> Option<usize> {
    let (x, y) = (a[0], a[1]);
    (x >= 0.0 && y >= 0.0 && (x as usize) < w && (y as usize) < h)
        .then(|| y as usize * w + x as usize)
}

/// Steps from `a` against `dir` until the person mask starts; the distance in pixels.
fn inward(
    a: [f32; 3],
    dir: [f32; 2],
    max_px: usize,
    inp: &RimInput,
    w: usize,
    h: usize,
) -> Option<f32> {
    (1..=max_px).find_map(|t| {
        let p = [a[0] - dir[0] * t as f32, a[1] - dir[1] * t as f32, 0.0];
        let i = pixel(p, w, h)?;
        inp.person[i].then_some(t as f32)
    })
}

/// Walks from `a` along `dir` (unit, pixels): leaves the body silhouette, then counts person
/// pixels until the mask ends (full length) or another body region starts (half the gap, so the
/// two sides meet in the middle). `None` if the walk never leaves the body.
fn march(
    a: [f32; 3],
    dir: [f32; 2],
    max_px: usize,
    inp: &RimInput,
    own: u8,
    w: usize,
    h: usize,
) -> Option<f32> {
    let mut left_body_at: Option<usize> = None;
    for t in 1..=max_px {
        let x = a[0] + dir[0] * t as f32;
        let y = a[1] + dir[1] * t as f32;
        if !(x >= 0.0 && y >= 0.0 && (x as usize) < w && (y as usize) < h) {
            return left_body_at.map(|s| (t - s) as f32);
        }
        let i = y as usize * w + x as usize;
        let f = inp.face_id[i];
        match left_body_at {
            None => {
                if f == NO_FACE {
                    if !inp.person[i] {
                        return Some(0.0);
                    }
                    left_body_at = Some(t);
                } else if t > 8 && inp.face_group[f as usize] != own {
                    // Still on the body, but on another region: the normal points across it.
                    return None;
                }
            }
            Some(s) => {
                if !inp.person[i] {
                    return Some((t - s) as f32);
                }
                if f != NO_FACE {
                    return Some(0.5 * (t - s) as f32);
                }
            }
        }
    }
    left_body_at.map(|s| (max_px - s) as f32)
}

/// One pass of averaging over rim neighbours (non-zero offsets) with similar normals.
fn smooth(raw: &[f32], inp: &RimInput, opts: &SilhouetteOptions) -> Vec<f32> {
    let r = opts.smooth_radius;
    let grid = PointGrid::new(inp.canon, r, |i| raw[i] > 0.0);
    (0..raw.len())
        .into_par_iter()
        .with_min_len(1024)
        .map(|i| {
            if raw[i] <= 0.0 {
                return raw[i];
            }
            let (mut s, mut c) = (0.0f32, 0.0f32);
            let ni = inp.posed_normals[i];
            grid.for_near(inp.canon[i], 1, |j| {
                let nj = inp.posed_normals[j];
                if common::grid::dist2(inp.canon[i], inp.canon[j]) <= r * r
                    && ni[0] * nj[0] + ni[1] * nj[1] + ni[2] * nj[2] > 0.8
                {
                    s += raw[j];
                    c += 1.0;
                }
            });
            if c > 0.0 {
                s / c
            } else {
                raw[i]
            }
        })
        .collect()
}
