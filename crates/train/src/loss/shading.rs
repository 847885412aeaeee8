//! Residual shading supervision (paper Eq. 18-19): the darken-only pseudo target, the
//! reliability mask and the reliability-weighted SmoothL1 loss on the rendered shading gain.
//!
//! With `Y` the Rec.709 luminance (`0.2126 R + 0.7152 G + 0.0722 B`), the frame `I_t` and the
//! base render `I_base` (the render before dynamic shading):
//! - `S* = clamp(Y(I_t) / max(Y(I_base), eps), s_min, 1)`: only darkening is explained by the
//!   shading branch, never brightening.
//! - `R`: garment pixels (mask above [`ShadingParams::mask_threshold`]) whose whole
//!   `(2 erode + 1)^2` neighbourhood is garment (borders are uncertain), where the base is not
//!   dark (`Y(I_base) >= y_min`) and not textured (`|grad Y(I_base)| <= g_max`, each axis'
//!   difference the larger of the forward and backward one, so period-2 patterns count).
//! - `B` (only with a person mask and [`ShadingParams::background_band`] > 0): true
//!   non-garment pixels (the whole `(2 erode + 1)^2` neighbourhood outside the garment; with
//!   [`ShadingParams::band_over_body`] off, outside the person) within `background_band` pixels
//!   (Chebyshev) of the true garment. There the truth shows no garment at all, so nothing may
//!   be darkened: `S* = 1`. This is where a one-photo avatar's garment, wider and blurrier than
//!   the truth, spills over the background and the body (the legs below a hem, the arms);
//!   without `B` the gain learnt inside the garment carries over to those spilling Gaussians
//!   and darkens them.
//! - `L = sum_{R u B} SmoothL1(S_hat - S*) / (|R u B| + norm_eps)`, SmoothL1 with threshold
//!   `beta` (`0.5 x^2 / beta` below it, `|x| - 0.5 beta` above).
//!
//! Images are row-major, channel-interleaved RGB `[H*W*3]`; masks and the gain image `[H*W]`.

// `!(x > y)` is used on purpose: it also rejects NaN, which `x <= y` would let through.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::{Result, TrainError};

/// Rec.709 luminance weights.
pub const REC709: [f32; 3] = [0.2126, 0.7152, 0.0722];

/// Parameters of the pseudo target, the reliability mask and the loss.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ShadingParams {
    /// Floor of the base luminance in the ratio.
    pub eps: f32,
    /// Lower clamp of the pseudo target (the module's `g_min` or below).
    pub s_min: f32,
    /// Base pixels darker than this are unreliable.
    pub y_min: f32,
    /// Base pixels with a luminance gradient magnitude above this (per pixel) are unreliable.
    pub g_max: f32,
    /// Erosion radius of the garment mask, pixels.
    pub erode: usize,
    /// A pixel is garment where the mask exceeds this.
    pub mask_threshold: f32,
    /// SmoothL1 threshold.
    pub beta: f32,
    /// Added to `sum R` before dividing.
    pub norm_eps: f32,
    /// Width, pixels, of the true-background band around the true garment where the target
    /// is 1 (`B` in the module docs; 0: off, what runs saved before it existed used).
    #[serde(default)]
    pub background_band: usize,
    /// The band also covers the true body pixels near the garment (where the truth shows
    /// skin, not garment), not only the true background (false: what runs saved before it
    /// existed used).
    #[serde(default)]
    pub band_over_body: bool,
}

impl Default for ShadingParams {
    fn default() -> Self {
        ShadingParams {
            eps: 1e-3,
            s_min: 0.2,
            y_min: 0.05,
            g_max: 0.1,
            erode: 2,
            mask_threshold: 0.5,
            beta: 0.1,
            norm_eps: 1e-6,
            background_band: 8,
            band_over_body: true,
        }
    }
}

impl ShadingParams {
    fn check(&self) -> Result<()> {
        let pos = [
            ("eps", self.eps),
            ("beta", self.beta),
            ("norm_eps", self.norm_eps),
        ];
        for (name, v) in pos {
            if !(v.is_finite() && v > 0.0) {
                return Err(TrainError::Invalid(format!(
                    "ShadingParams.{name}: expected a finite value > 0, got {v}"
                )));
            }
        }
        if !(self.s_min.is_finite() && (0.0..=1.0).contains(&self.s_min)) {
            return Err(TrainError::Invalid(format!(
                "ShadingParams.s_min: expected a value in [0, 1], got {}",
                self.s_min
            )));
        }
        for (name, v) in [
            ("y_min", self.y_min),
            ("g_max", self.g_max),
            ("mask_threshold", self.mask_threshold),
        ] {
            if v.is_nan() {
                return Err(TrainError::Invalid(format!("ShadingParams.{name}: is NaN")));
            }
        }
        Ok(())
    }
}

fn check_len(what: &str, expected: usize, got: usize) -> Result<()> {
    if expected == got {
        Ok(())
    } else {
        Err(TrainError::Invalid(format!(
            "shading: {what} has {got} values, expected {expected}"
        )))
    }
}

/// Rec.709 luminance of an interleaved RGB image, one value per pixel (a trailing partial
/// pixel is ignored).
pub fn luminance(rgb: &[f32]) -> Vec<f32> {
    rgb.par_chunks_exact(3)
        .with_min_len(4096)
        .map(|c| REC709[0] * c[0] + REC709[1] * c[1] + REC709[2] * c[2])
        .collect()
}

/// The darken-only pseudo target `S* = clamp(Y(frame) / max(Y(base), eps), s_min, 1)` per
/// pixel. Errors when the two images differ in size or are not RGB.
pub fn shading_target(frame: &[f32], base: &[f32], params: &ShadingParams) -> Result<Vec<f32>> {
    params.check()?;
    check_len("frame", base.len(), frame.len())?;
    if !frame.len().is_multiple_of(3) {
        return Err(TrainError::Invalid(format!(
            "shading: RGB image length {} is not a multiple of 3",
            frame.len()
        )));
    }
    let (eps, s_min) = (params.eps as f64, params.s_min as f64);
    Ok(frame
        .par_chunks(3)
        .zip(base.par_chunks(3))
        .with_min_len(4096)
        .map(|(f, b)| {
            let yf = lum64(f);
            let yb = lum64(b);
            (yf / yb.max(eps)).clamp(s_min, 1.0) as f32
        })
        .collect())
}

#[inline]
fn lum64(c: &[f32]) -> f64 {
    REC709[0] as f64 * c[0] as f64 + REC709[1] as f64 * c[1] as f64 + REC709[2] as f64 * c[2] as f64
}

/// The reliability mask `R` (0 or 1 per pixel, see the module docs) of a `w x h` base render
/// `[H*W*3]` and garment mask `[H*W]`.
pub fn reliability_mask(
    base: &[f32],
    garment_mask: &[f32],
    w: usize,
    h: usize,
    params: &ShadingParams,
) -> Result<Vec<f32>> {
    params.check()?;
    let n = w * h;
    check_len("base render", n * 3, base.len())?;
    check_len("garment mask", n, garment_mask.len())?;
    if n == 0 {
        return Ok(Vec::new());
    }
    let y = luminance(base);
    let r = params.erode;
    let thr = params.mask_threshold;
    // Horizontal erosion: garment over the whole [x - r, x + r] run (outside the image is not).
    let mut hrun = vec![false; n];
    hrun.par_chunks_mut(w).enumerate().for_each(|(i, row)| {
        let m = &garment_mask[i * w..(i + 1) * w];
        for (x, o) in row.iter_mut().enumerate() {
            *o = x >= r && x + r < w && m[x - r..=x + r].iter().all(|&v| v > thr);
        }
    });
    let (y_min, g_max) = (params.y_min, params.g_max);
    let mut out = vec![0.0f32; n];
    out.par_chunks_mut(w).enumerate().for_each(|(i, row)| {
        for (x, o) in row.iter_mut().enumerate() {
            let p = i * w + x;
            let eroded = i >= r && i + r < h && (i - r..=i + r).all(|k| hrun[k * w + x]);
            if !eroded || !(y[p] >= y_min) {
                continue;
            }
            // Per axis the larger of the forward and backward differences (so period-2
            // stripes, which central differences miss, count as texture).
            let yrow = &y[i * w..(i + 1) * w];
            let gx = side_max(
                yrow[x],
                (x > 0).then(|| yrow[x - 1]),
                yrow.get(x + 1).copied(),
            );
            let gy = side_max(
                y[p],
                (i > 0).then(|| y[p - w]),
                (i + 1 < h).then(|| y[p + w]),
            );
            if (gx * gx + gy * gy).sqrt() <= g_max {
                *o = 1.0;
            }
        }
    });
    Ok(out)
}

/// Chebyshev dilation of a boolean mask by a square of radius `r`: `out[p]` is true when any
/// pixel of the `(2r + 1)^2` square around `p` (clipped to the image) is set.
fn dilate(mask: &[bool], w: usize, h: usize, r: usize) -> Vec<bool> {
    if r == 0 {
        return mask.to_vec();
    }
    // Along rows, then along columns, each window's count from running sums (O(1) per
    // pixel whatever the radius).
    let mut hrun = vec![false; w * h];
    hrun.par_chunks_mut(w).enumerate().for_each(|(i, row)| {
        let m = &mask[i * w..(i + 1) * w];
        let mut count = vec![0u32; w + 1];
        for x in 0..w {
            count[x + 1] = count[x] + m[x] as u32;
        }
        for (x, o) in row.iter_mut().enumerate() {
            *o = count[(x + r + 1).min(w)] > count[x.saturating_sub(r)];
        }
    });
    let mut below = vec![0u32; (h + 1) * w];
    for i in 0..h {
        let (done, next) = below.split_at_mut((i + 1) * w);
        let (prev, hr) = (&done[i * w..], &hrun[i * w..(i + 1) * w]);
        for ((o, p), &v) in next[..w].iter_mut().zip(prev).zip(hr) {
            *o = p + v as u32;
        }
    }
    let mut out = vec![false; w * h];
    out.par_chunks_mut(w).enumerate().for_each(|(i, row)| {
        let (k0, k1) = (i.saturating_sub(r), (i + r + 1).min(h));
        let (lo, hi) = (&below[k0 * w..(k0 + 1) * w], &below[k1 * w..(k1 + 1) * w]);
        for ((o, a), b) in row.iter_mut().zip(hi).zip(lo) {
            *o = a > b;
        }
    });
    out
}

/// The background band `B` (0 or 1 per pixel, see the module docs) of a `w x h` garment mask
/// and person mask (`[H*W]` each): all zeros when the band width is 0.
pub fn background_band(
    garment_mask: &[f32],
    person_mask: &[f32],
    w: usize,
    h: usize,
    params: &ShadingParams,
) -> Result<Vec<f32>> {
    params.check()?;
    let n = w * h;
    check_len("garment mask", n, garment_mask.len())?;
    check_len("person mask", n, person_mask.len())?;
    if params.background_band == 0 || n == 0 {
        return Ok(vec![0.0; n]);
    }
    let thr = params.mask_threshold;
    let garment: Vec<bool> = garment_mask.iter().map(|&v| v > thr).collect();
    let near = dilate(&garment, w, h, params.background_band);
    // Excluded: the (dilated) garment, or without `band_over_body` the (dilated) person.
    let excluded = if params.band_over_body {
        dilate(&garment, w, h, params.erode)
    } else {
        // NaN counts as person: never call a pixel background on bad data.
        let person: Vec<bool> = person_mask.iter().map(|&v| !(v <= thr)).collect();
        dilate(&person, w, h, params.erode)
    };
    Ok(near
        .iter()
        .zip(&excluded)
        .map(|(&g, &p)| if g && !p { 1.0 } else { 0.0 })
        .collect())
}

/// The larger magnitude of the backward and forward differences at `c`.
#[inline]
fn side_max(c: f32, before: Option<f32>, after: Option<f32>) -> f32 {
    let b = before.map_or(0.0, |v| (c - v).abs());
    let a = after.map_or(0.0, |v| (v - c).abs());
    a.max(b)
}

/// The masks the shading loss reads, `[H*W]` each.
#[derive(Clone, Copy, Debug)]
pub struct ShadingMasks<'a> {
    /// The true garment mask.
    pub garment: &'a [f32],
    /// The true person mask (enables the background band `B`; `None`: `R` only).
    pub person: Option<&'a [f32]>,
}

/// The shading loss (Eq. 19) of the rendered gain image `s_hat` `[H*W]` for the frame `target`
/// and the base render `base` (`[H*W*3]` each) with the true masks: the value and
/// `dL/d(s_hat)` `[H*W]`. Errors with [`TrainError::Invalid`] on size mismatches or bad params.
pub fn shading_loss(
    s_hat: &[f32],
    target: &[f32],
    base: &[f32],
    masks: ShadingMasks,
    w: usize,
    h: usize,
    params: &ShadingParams,
) -> Result<(f64, Vec<f32>)> {
    let n = w * h;
    check_len("shading gain image", n, s_hat.len())?;
    check_len("target frame", n * 3, target.len())?;
    let mut reliable = reliability_mask(base, masks.garment, w, h, params)?;
    let mut star = shading_target(target, base, params)?;
    if let Some(person) = masks.person {
        let band = background_band(masks.garment, person, w, h, params)?;
        for ((r, s), &b) in reliable.iter_mut().zip(star.iter_mut()).zip(&band) {
            if b > 0.0 {
                *r = 1.0;
                *s = 1.0;
            }
        }
    }
    let z = reliable.iter().map(|&v| v as f64).sum::<f64>() + params.norm_eps as f64;
    let beta = params.beta as f64;
    let mut grad = vec![0.0f32; n];
    let width = w.max(1);
    let rows: Vec<f64> = grad
        .par_chunks_mut(width)
        .enumerate()
        .map(|(i, g)| {
            let mut s = 0.0f64;
            for (x, o) in g.iter_mut().enumerate() {
                let p = i * width + x;
                let rr = reliable[p] as f64;
                if rr == 0.0 {
                    continue;
                }
                let d = s_hat[p] as f64 - star[p] as f64;
                let (l, dl) = if d.abs() < beta {
                    (0.5 * d * d / beta, d / beta)
                } else {
                    (d.abs() - 0.5 * beta, d.signum())
                };
                s += rr * l;
                *o = (rr * dl / z) as f32;
            }
            s
        })
        .collect();
    Ok((rows.iter().sum::<f64>() / z, grad))
}

#[cfg(test)]
mod tests {
    use super::dilate;

    /// The square dilation by its definition: any set pixel within `r` along both axes.
    fn naive(mask: &[bool], w: usize, h: usize, r: usize) -> Vec<bool> {
        let mut out = vec![false; w * h];
        for y in 0..h {
            for x in 0..w {
                out[y * w + x] = (y.saturating_sub(r)..(y + r + 1).min(h))
                    .any(|k| (x.saturating_sub(r)..(x + r + 1).min(w)).any(|j| mask[k * w + j]));
            }
        }
        out
    }

    #[test]
    fn dilation_by_running_counts_equals_the_definition() {
        let mut rng = common::SplitMix64::scrambled(3);
        for (w, h) in [(1usize, 1usize), (7, 3), (31, 17), (64, 40)] {
            for density in [0.01f32, 0.1, 0.5] {
                let mask: Vec<bool> = (0..w * h).map(|_| rng.next_f32() < density).collect();
                for r in [0usize, 1, 2, 8, 40] {
                    assert_eq!(
                        dilate(&mask, w, h, r),
                        naive(&mask, w, h, r),
                        "{w}x{h} r {r}"
                    );
                }
            }
        }
    }
}
