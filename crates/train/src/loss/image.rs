//! Image-space reconstruction terms of `L_rec` (paper Sec. 3.4) with their analytic gradients.
//!
//! [`image_loss`] compares a render (`rgb` `[H*W*3]` with the background composited, `alpha`
//! `[H*W]`, as `render::render` returns them) with an [`ImageTarget`] and returns the weighted
//! total, the unweighted value of every term and `dL/d(rgb)`, `dL/d(alpha)`, ready for
//! `render::backward`. The target is composited onto [`ImageTarget::background`] with its
//! person mask first (`m * rgb + (1 - m) * background`), so the photo's own background never
//! enters the loss; render with the same background.
//!
//! Terms (each normalised so that its value is a per-value mean, weights in
//! [`ImageLossWeights`]); `d = render - target` per value:
//! - `l1`: full-image L1, `sum |d| / (3 H W)`.
//! - `l2`: full-image mean squared error, `sum d^2 / (3 H W)` (what PSNR measures: it weighs
//!   the few large errors at a misplaced silhouette, which L1 treats like many small ones).
//! - `fg_l1`: foreground L1, `sum m_p |d| / (3 sum m_p)` with the person mask `m_p`.
//! - `garment_l1`: garment-masked L1, `sum m_g |d| / (3 sum m_g)`.
//! - `gradient`: L1 between the forward differences of render and target along x and y, on the
//!   pixel pairs inside the garment (pair weight `m_g(p) m_g(q)`), normalised by the pair weights.
//! - `ssim`: `1 - SSIM`, with the 11x11 Gaussian window (sigma 1.5) and the constants of
//!   `common::metrics::ssim`, reflect borders, the map averaged over all pixels and channels.
//! - `silhouette`: `alpha` against the person mask, mean squared error or binary cross-entropy.
//! - `anchor`: weak image-space anchor, `sum R |render - base| / (3 sum R)` to the render without
//!   dynamics on reliable pixels `R` (given, or the person pixels where the base render is
//!   already within [`ImageLossWeights::anchor_tau`] of the target).
//!
//! Everything is accumulated in f64 (so finite differences can check the gradients), rows in
//! parallel and sums in row order (deterministic). Terms with zero weight are not computed.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use common::metrics::ssim::{K1, K2, RADIUS, SIGMA};

use crate::{Result, TrainError};

/// Added to mask sums before dividing (an empty mask gives a zero term, not NaN).
pub const NORM_EPS: f64 = 1e-8;

/// Alpha is clamped to `[BCE_CLAMP, 1 - BCE_CLAMP]` inside the binary cross-entropy.
pub const BCE_CLAMP: f64 = 1e-4;

/// The silhouette penalty.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Silhouette {
    /// Mean squared error `(alpha - m_p)^2`.
    #[default]
    L2,
    /// Binary cross-entropy `-(m_p ln alpha + (1 - m_p) ln(1 - alpha))`, alpha clamped to
    /// `[BCE_CLAMP, 1 - BCE_CLAMP]` (zero gradient where the clamp is active).
    Bce,
}

/// Weights of the image-space terms (a zero weight skips the term).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ImageLossWeights {
    /// Full-image L1.
    pub l1: f32,
    /// Full-image mean squared error.
    pub l2: f32,
    /// Foreground (person-mask) L1.
    pub foreground_l1: f32,
    /// Garment-masked L1.
    pub garment_l1: f32,
    /// Image-gradient L1 in the garment region.
    pub gradient: f32,
    /// `1 - SSIM`.
    pub ssim: f32,
    /// Silhouette (alpha vs person mask).
    pub silhouette: f32,
    /// Which silhouette penalty.
    pub silhouette_kind: Silhouette,
    /// Weak anchor to the render without dynamics (used only when an [`Anchor`] is given).
    pub anchor: f32,
    /// Reliability threshold of the anchor when no mask is given: a person pixel is reliable
    /// where the channel-mean `|base - target|` is below this.
    pub anchor_tau: f32,
}

impl Default for ImageLossWeights {
    /// 3DGS-like photometric weights (L1 with a 0.2 D-SSIM share), the garment terms on par with
    /// the foreground term, and a weak anchor.
    fn default() -> Self {
        ImageLossWeights {
            l1: 0.5,
            l2: 0.0,
            foreground_l1: 1.0,
            garment_l1: 1.0,
            gradient: 0.5,
            ssim: 0.2,
            silhouette: 0.5,
            silhouette_kind: Silhouette::L2,
            anchor: 0.05,
            anchor_tau: 0.05,
        }
    }
}

/// The render without dynamics, for the weak image-space anchor.
#[derive(Clone, Copy, Debug)]
pub struct Anchor<'a> {
    /// The base render `[H*W*3]` (same camera and background as the render).
    pub base_rgb: &'a [f32],
    /// Per-pixel reliability `[H*W]` in [0, 1]; `None`: derived (see
    /// [`ImageLossWeights::anchor_tau`]).
    pub reliable: Option<&'a [f32]>,
}

/// What a render is compared with. Images are row-major, channel-interleaved, values in [0, 1].
#[derive(Clone, Copy, Debug)]
pub struct ImageTarget<'a> {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// The target frame `[H*W*3]`.
    pub rgb: &'a [f32],
    /// Person mask `[H*W]` in [0, 1].
    pub person_mask: &'a [f32],
    /// Garment mask `[H*W]` in [0, 1].
    pub garment_mask: &'a [f32],
    /// Background the target is composited onto (the render's background).
    pub background: [f32; 3],
    /// The base render for the anchor term, if any.
    pub anchor: Option<Anchor<'a>>,
}

/// The value and gradients of [`image_loss`].
#[derive(Clone, Debug, PartialEq)]
pub struct ImageLoss {
    /// `sum weight * term`.
    pub total: f64,
    /// Unweighted value of each computed term, in the order of [`ImageLossWeights`].
    pub terms: Vec<(&'static str, f64)>,
    /// `dL/d(rgb)` `[H*W*3]` of `total`.
    pub dl_drgb: Vec<f32>,
    /// `dL/d(alpha)` `[H*W]` of `total`.
    pub dl_dalpha: Vec<f32>,
}

fn check_len(what: &str, expected: usize, got: usize) -> Result<()> {
    if expected == got {
        Ok(())
    } else {
        Err(TrainError::Invalid(format!(
            "image_loss: {what} has {got} values, expected {expected}"
        )))
    }
}

fn check_weights(w: &ImageLossWeights) -> Result<()> {
    let all = [
        ("l1", w.l1),
        ("l2", w.l2),
        ("foreground_l1", w.foreground_l1),
        ("garment_l1", w.garment_l1),
        ("gradient", w.gradient),
        ("ssim", w.ssim),
        ("silhouette", w.silhouette),
        ("anchor", w.anchor),
        ("anchor_tau", w.anchor_tau),
    ];
    for (name, v) in all {
        if !(v.is_finite() && v >= 0.0) {
            return Err(TrainError::Invalid(format!(
                "ImageLossWeights.{name}: expected a finite value >= 0, got {v}"
            )));
        }
    }
    Ok(())
}

#[inline]
fn sgn(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// Per-row partial sums: indices into the `[f64; N_SUMS]` of each row.
const N_SUMS: usize = 7;
const S_L1: usize = 0;
const S_FG: usize = 1;
const S_GAR: usize = 2;
const S_GRAD: usize = 3;
const S_SIL: usize = 4;
const S_ANC: usize = 5;
const S_L2: usize = 6;

/// Computes the image-space loss of a render against `target` (see the module docs).
///
/// `rgb` is `[H*W*3]`, `alpha` `[H*W]`. Errors with [`TrainError::Invalid`] when a buffer does
/// not have the size the target's `width` and `height` give, or a weight is negative or not
/// finite.
pub fn image_loss(
    rgb: &[f32],
    alpha: &[f32],
    target: &ImageTarget,
    w: &ImageLossWeights,
) -> Result<ImageLoss> {
    check_weights(w)?;
    let (wd, ht) = (target.width, target.height);
    if wd == 0 || ht == 0 {
        return Err(TrainError::Invalid(format!(
            "image_loss: empty image {wd}x{ht}"
        )));
    }
    let n = wd * ht;
    check_len("rgb", n * 3, rgb.len())?;
    check_len("alpha", n, alpha.len())?;
    check_len("target rgb", n * 3, target.rgb.len())?;
    check_len("person mask", n, target.person_mask.len())?;
    check_len("garment mask", n, target.garment_mask.len())?;
    if let Some(a) = &target.anchor {
        check_len("anchor base rgb", n * 3, a.base_rgb.len())?;
        if let Some(r) = a.reliable {
            check_len("anchor reliability mask", n, r.len())?;
        }
    }
    let pm = target.person_mask;
    let gm = target.garment_mask;
    let bg = target.background.map(f64::from);

    // The target composited onto the background.
    let mut tc = vec![0.0f64; n * 3];
    tc.par_chunks_mut(wd * 3).enumerate().for_each(|(i, row)| {
        for j in 0..wd {
            let p = i * wd + j;
            let m = pm[p] as f64;
            for c in 0..3 {
                row[j * 3 + c] = m * target.rgb[p * 3 + c] as f64 + (1.0 - m) * bg[c];
            }
        }
    });

    let on_l1 = w.l1 > 0.0;
    let on_l2 = w.l2 > 0.0;
    let on_fg = w.foreground_l1 > 0.0;
    let on_gar = w.garment_l1 > 0.0;
    let on_grad = w.gradient > 0.0;
    let on_ssim = w.ssim > 0.0;
    let on_sil = w.silhouette > 0.0;
    let anchor = target.anchor.filter(|_| w.anchor > 0.0);

    // Anchor reliability.
    let reliable: Option<Vec<f64>> = anchor.map(|a| match a.reliable {
        Some(r) => r.iter().map(|&v| v as f64).collect(),
        None => {
            let tau = w.anchor_tau as f64;
            (0..n)
                .into_par_iter()
                .with_min_len(1024)
                .map(|p| {
                    let e = (0..3)
                        .map(|c| (a.base_rgb[p * 3 + c] as f64 - tc[p * 3 + c]).abs())
                        .sum::<f64>()
                        / 3.0;
                    if e < tau {
                        pm[p] as f64
                    } else {
                        0.0
                    }
                })
                .collect()
        }
    });

    // Normalisers: [sum m_p, sum m_g, sum of garment pair weights, sum R], row by row.
    let norms: Vec<[f64; 4]> = (0..ht)
        .into_par_iter()
        .map(|i| {
            let mut s = [0.0f64; 4];
            for j in 0..wd {
                let p = i * wd + j;
                s[0] += pm[p] as f64;
                s[1] += gm[p] as f64;
                if j + 1 < wd {
                    s[2] += gm[p] as f64 * gm[p + 1] as f64;
                }
                if i + 1 < ht {
                    s[2] += gm[p] as f64 * gm[p + wd] as f64;
                }
                if let Some(r) = &reliable {
                    s[3] += r[p];
                }
            }
            s
        })
        .collect();
    let mut norm = [0.0f64; 4];
    for s in &norms {
        for k in 0..4 {
            norm[k] += s[k];
        }
    }
    let z_l1 = 3.0 * n as f64;
    let z_fg = 3.0 * norm[0] + NORM_EPS;
    let z_gar = 3.0 * norm[1] + NORM_EPS;
    let z_grad = 3.0 * norm[2] + NORM_EPS;
    let z_anc = 3.0 * norm[3] + NORM_EPS;
    let z_sil = n as f64;
    let c_l1 = w.l1 as f64 / z_l1;
    let c_l2 = w.l2 as f64 / z_l1;
    let c_fg = w.foreground_l1 as f64 / z_fg;
    let c_gar = w.garment_l1 as f64 / z_gar;
    let c_grad = w.gradient as f64 / z_grad;
    let c_anc = w.anchor as f64 / z_anc;
    let c_sil = w.silhouette as f64 / z_sil;

    let ssim = if on_ssim {
        Some(ssim_with_grad(rgb, &tc, wd, ht))
    } else {
        None
    };

    let mut dl_drgb = vec![0.0f32; n * 3];
    let mut dl_dalpha = vec![0.0f32; n];
    let d = |p: usize, c: usize| rgb[p * 3 + c] as f64 - tc[p * 3 + c];
    let sums: Vec<[f64; N_SUMS]> = dl_drgb
        .par_chunks_mut(wd * 3)
        .zip(dl_dalpha.par_chunks_mut(wd))
        .enumerate()
        .map(|(i, (grow, arow))| {
            let mut s = [0.0f64; N_SUMS];
            for j in 0..wd {
                let p = i * wd + j;
                let mp = pm[p] as f64;
                let mg = gm[p] as f64;
                for c in 0..3 {
                    let dv = d(p, c);
                    let sg = sgn(dv);
                    let mut g = 0.0f64;
                    if on_l1 {
                        s[S_L1] += dv.abs();
                        g += c_l1 * sg;
                    }
                    if on_l2 {
                        s[S_L2] += dv * dv;
                        g += c_l2 * 2.0 * dv;
                    }
                    if on_fg {
                        s[S_FG] += mp * dv.abs();
                        g += c_fg * mp * sg;
                    }
                    if on_gar {
                        s[S_GAR] += mg * dv.abs();
                        g += c_gar * mg * sg;
                    }
                    if on_grad {
                        // Pairs (p, right) and (p, below) are owned (summed) by this pixel; the
                        // pairs with the left and upper neighbours only add their gradient.
                        if j + 1 < wd {
                            let om = mg * gm[p + 1] as f64;
                            let e = d(p + 1, c) - dv;
                            s[S_GRAD] += om * e.abs();
                            g -= c_grad * om * sgn(e);
                        }
                        if i + 1 < ht {
                            let om = mg * gm[p + wd] as f64;
                            let e = d(p + wd, c) - dv;
                            s[S_GRAD] += om * e.abs();
                            g -= c_grad * om * sgn(e);
                        }
                        if j > 0 {
                            let om = mg * gm[p - 1] as f64;
                            g += c_grad * om * sgn(dv - d(p - 1, c));
                        }
                        if i > 0 {
                            let om = mg * gm[p - wd] as f64;
                            g += c_grad * om * sgn(dv - d(p - wd, c));
                        }
                    }
                    if let Some((_, sg_grad)) = &ssim {
                        g -= w.ssim as f64 * sg_grad[p * 3 + c];
                    }
                    if let (Some(a), Some(r)) = (&anchor, &reliable) {
                        let da = rgb[p * 3 + c] as f64 - a.base_rgb[p * 3 + c] as f64;
                        s[S_ANC] += r[p] * da.abs();
                        g += c_anc * r[p] * sgn(da);
                    }
                    grow[j * 3 + c] = g as f32;
                }
                if on_sil {
                    let al = alpha[p] as f64;
                    let ga = match w.silhouette_kind {
                        Silhouette::L2 => {
                            let e = al - mp;
                            s[S_SIL] += e * e;
                            c_sil * 2.0 * e
                        }
                        Silhouette::Bce => {
                            let a = al.clamp(BCE_CLAMP, 1.0 - BCE_CLAMP);
                            s[S_SIL] -= mp * a.ln() + (1.0 - mp) * (1.0 - a).ln();
                            if al > BCE_CLAMP && al < 1.0 - BCE_CLAMP {
                                c_sil * (a - mp) / (a * (1.0 - a))
                            } else {
                                0.0
                            }
                        }
                    };
                    arow[j] = ga as f32;
                }
            }
            s
        })
        .collect();
    let mut tot = [0.0f64; N_SUMS];
    for s in &sums {
        for k in 0..N_SUMS {
            tot[k] += s[k];
        }
    }

    let mut terms: Vec<(&'static str, f64)> = Vec::new();
    let mut total = 0.0f64;
    let mut push = |name: &'static str, weight: f32, value: f64| {
        total += weight as f64 * value;
        terms.push((name, value));
    };
    if on_l1 {
        push("l1", w.l1, tot[S_L1] / z_l1);
    }
    if on_l2 {
        push("l2", w.l2, tot[S_L2] / z_l1);
    }
    if on_fg {
        push("fg_l1", w.foreground_l1, tot[S_FG] / z_fg);
    }
    if on_gar {
        push("garment_l1", w.garment_l1, tot[S_GAR] / z_gar);
    }
    if on_grad {
        push("gradient", w.gradient, tot[S_GRAD] / z_grad);
    }
    if let Some((mean, _)) = &ssim {
        push("ssim", w.ssim, 1.0 - mean);
    }
    if on_sil {
        push("silhouette", w.silhouette, tot[S_SIL] / z_sil);
    }
    if anchor.is_some() {
        push("anchor", w.anchor, tot[S_ANC] / z_anc);
    }
    Ok(ImageLoss {
        total,
        terms,
        dl_drgb,
        dl_dalpha,
    })
}

/// A 1D linear operator along one image axis, CSR: output `o` is
/// `sum_k wt[k] * input[idx[k]]` over `k` in `start[o]..start[o + 1]`.
struct Op1 {
    start: Vec<usize>,
    idx: Vec<usize>,
    wt: Vec<f64>,
}

/// The normalised 11-tap Gaussian of `common::metrics::ssim`, in f64.
fn kernel() -> [f64; 2 * RADIUS + 1] {
    let mut k = [0.0f64; 2 * RADIUS + 1];
    let sigma = SIGMA as f64;
    for (i, v) in k.iter_mut().enumerate() {
        let x = i as f64 - RADIUS as f64;
        *v = (-0.5 * x * x / (sigma * sigma)).exp();
    }
    let s: f64 = k.iter().sum();
    for v in &mut k {
        *v /= s;
    }
    k
}

impl Op1 {
    /// The Gaussian blur along an axis of length `n` with reflect borders.
    fn blur(n: usize) -> Op1 {
        let k = kernel();
        let r = RADIUS as isize;
        let mut start = Vec::with_capacity(n + 1);
        let mut idx = Vec::with_capacity(n * k.len());
        let mut wt = Vec::with_capacity(n * k.len());
        start.push(0);
        for o in 0..n {
            for (t, kv) in k.iter().enumerate() {
                idx.push(common::metrics::ssim::reflect(
                    o as isize + t as isize - r,
                    n,
                ));
                wt.push(*kv);
            }
            start.push(idx.len());
        }
        Op1 { start, idx, wt }
    }

    /// The transposed operator (the blur's adjoint), entries in ascending output order.
    fn transpose(&self, n: usize) -> Op1 {
        let mut count = vec![0usize; n + 1];
        for &i in &self.idx {
            count[i + 1] += 1;
        }
        for i in 0..n {
            count[i + 1] += count[i];
        }
        let mut fill = count.clone();
        let mut idx = vec![0usize; self.idx.len()];
        let mut wt = vec![0.0f64; self.idx.len()];
        for o in 0..n {
            for k in self.start[o]..self.start[o + 1] {
                let i = self.idx[k];
                idx[fill[i]] = o;
                wt[fill[i]] = self.wt[k];
                fill[i] += 1;
            }
        }
        Op1 {
            start: count,
            idx,
            wt,
        }
    }

    /// The entries `(weight, input index)` of output `o`.
    #[inline(always)]
    fn taps(&self, o: usize) -> impl Iterator<Item = (f64, usize)> + '_ {
        let span = self.start[o]..self.start[o + 1];
        self.wt[span.clone()]
            .iter()
            .copied()
            .zip(self.idx[span].iter().copied())
    }

    /// The input indices outputs `outputs` read: `lo..hi`.
    fn reads(&self, outputs: std::ops::Range<usize>) -> std::ops::Range<usize> {
        let span = self.start[outputs.start]..self.start[outputs.end];
        let idx = &self.idx[span];
        let lo = idx.iter().copied().min().unwrap_or(0);
        let hi = idx.iter().copied().max().map_or(0, |m| m + 1);
        lo..hi
    }

    /// Applies the operator along one row (`src` and `dst` of the row's length). Outputs at
    /// least [`RADIUS`] from both ends (where the blur and its transpose are the plain
    /// symmetric kernel) take a vectorisable fast path.
    #[inline(always)]
    fn row(&self, src: &[f64], dst: &mut [f64]) {
        let w = dst.len();
        let r = RADIUS;
        let inner = if w > 2 * r { r..w - r } else { 0..0 };
        let (left, right) = if inner.is_empty() {
            (0..w, w..w)
        } else {
            (0..r, inner.end..w)
        };
        for x in left.chain(right) {
            let mut s = 0.0f64;
            for (wt, i) in self.taps(x) {
                s += wt * src[i];
            }
            dst[x] = s;
        }
        if !inner.is_empty() {
            let k = kernel();
            let out = &mut dst[inner];
            out.fill(0.0);
            let m = out.len();
            for (t, kv) in k.iter().enumerate() {
                for (o, v) in out.iter_mut().zip(&src[t..t + m]) {
                    *o += kv * v;
                }
            }
        }
    }

    /// Output row `y` of the operator along y: `dst = sum over taps of wt * row(idx)`.
    #[inline(always)]
    fn column<'a>(&self, y: usize, row: impl Fn(usize) -> &'a [f64], dst: &mut [f64]) {
        dst.fill(0.0);
        for (wt, r) in self.taps(y) {
            for (o, s) in dst.iter_mut().zip(row(r)) {
                *o += wt * s;
            }
        }
    }
}

/// The separable blur and its adjoint on a `w x h` image.
struct Blur {
    x: Op1,
    y: Op1,
    xt: Op1,
    yt: Op1,
}

impl Blur {
    fn new(w: usize, h: usize) -> Blur {
        let x = Op1::blur(w);
        let y = Op1::blur(h);
        let xt = x.transpose(w);
        let yt = y.transpose(h);
        Blur { x, y, xt, yt }
    }
}

/// Output rows per work item of the SSIM passes: a band's blurred rows and its halo stay in
/// the core's cache between the x and the y pass.
const BAND: usize = 32;

/// One band's SSIM partials [G_mu, G_aa, G_ab] of every channel, `[ch][q][row][x]`, and the
/// band's SSIM sum.
struct BandPartials {
    rows: usize,
    sum: f64,
    values: Vec<f64>,
}

/// Mean SSIM of `a` (f32, interleaved RGB) against `b` (f64, interleaved RGB) over all pixels and
/// channels, and its gradient with respect to `a` (interleaved).
///
/// Per pixel `s = (2 mu_a mu_b + C1)(2 cov + C2) / ((mu_a^2 + mu_b^2 + C1)(var_a + var_b + C2))`
/// with `mu = B x`, `var_a = B(a^2) - mu_a^2`, `cov = B(ab) - mu_a mu_b`, `B` the blur. With
/// `G_mu = ds/dmu_a`, `G_aa = ds/dB(a^2)`, `G_ab = ds/dB(ab)` (scaled by the mean's 1/(3HW)),
/// the gradient is `B^T G_mu + 2 a B^T G_aa + b B^T G_ab`.
///
/// Two parallel passes over bands of [`BAND`] rows: the moments and partials of a band (its
/// x-blurred rows with their halo computed in a buffer that stays in cache), then the
/// adjoint of a band from the partials' rows around it.
fn ssim_with_grad(a: &[f32], b: &[f64], w: usize, h: usize) -> (f64, Vec<f64>) {
    let blur = Blur::new(w, h);
    let c1 = (K1 as f64) * (K1 as f64);
    let c2 = (K2 as f64) * (K2 as f64);
    let scale = 1.0 / (3.0 * (w * h) as f64);
    let bands = h.div_ceil(BAND);
    let band = |k: usize| k * BAND..((k + 1) * BAND).min(h);
    // Pass 1: the five moments of each band, then its SSIM and partials.
    let ctx = SsimCtx {
        a,
        b,
        w,
        blur: &blur,
        c1,
        c2,
        scale,
    };
    let fast = common::cpu::avx2();
    let parts: Vec<BandPartials> = (0..bands)
        .into_par_iter()
        .map(|k| {
            #[cfg(target_arch = "x86_64")]
            if fast {
                // SAFETY: the CPU supports AVX2 (`common::cpu::avx2`), the only requirement of the AVX2
                // build of the portable pass.
                return unsafe { band_moments_avx2(&ctx, band(k)) };
            }
            let _ = fast;
            band_moments(&ctx, band(k))
        })
        .collect();
    let total: f64 = parts.iter().map(|p| p.sum).sum();
    // Row y of partial q of channel ch.
    let partial = |ch: usize, q: usize, y: usize| -> &[f64] {
        let p = &parts[y / BAND];
        let at = ((ch * 3 + q) * p.rows + y % BAND) * w;
        &p.values[at..at + w]
    };
    // Pass 2: grad = B^T g_mu + 2 a B^T g_aa + b B^T g_ab, band by band.
    let mut grad = vec![0.0f64; w * h * 3];
    grad.par_chunks_mut(BAND * w * 3)
        .enumerate()
        .for_each(|(k, out)| {
            #[cfg(target_arch = "x86_64")]
            if fast {
                // SAFETY: as for pass 1.
                unsafe { band_adjoint_avx2(&ctx, &partial, band(k), out) };
                return;
            }
            band_adjoint(&ctx, &partial, band(k), out)
        });
    (total * scale, grad)
}

/// The constants of the SSIM passes.
struct SsimCtx<'a> {
    a: &'a [f32],
    b: &'a [f64],
    w: usize,
    blur: &'a Blur,
    c1: f64,
    c2: f64,
    scale: f64,
}

/// Pass 1 of [`ssim_with_grad`] on the output rows `rows_range`: the five moments, then the
/// SSIM and its partials.
#[inline(always)]
fn band_moments(ctx: &SsimCtx, rows_range: std::ops::Range<usize>) -> BandPartials {
    let SsimCtx {
        a,
        b,
        w,
        blur,
        c1,
        c2,
        scale,
        ..
    } = *ctx;
    let out_rows = rows_range;
    let rows = out_rows.len();
    let src = blur.y.reads(out_rows.clone());
    let nsrc = src.len();
    // x-blurred [a, b, a^2, b^2, ab] of the rows the band reads, `[q][row][x]`.
    let mut xb = vec![0.0f64; 5 * nsrc * w];
    let mut line = vec![0.0f64; 5 * w];
    let mut values = vec![0.0f64; 9 * rows * w];
    let mut m = vec![0.0f64; 5 * w];
    let mut g = vec![0.0f64; 4 * w];
    let mut sum = 0.0f64;
    for ch in 0..3 {
        for (i, r) in src.clone().enumerate() {
            let (va, rest) = line.split_at_mut(w);
            let (vb, rest) = rest.split_at_mut(w);
            let (aa, rest) = rest.split_at_mut(w);
            let (bb, ab) = rest.split_at_mut(w);
            for x in 0..w {
                let p = r * w + x;
                let (u, v) = (a[p * 3 + ch] as f64, b[p * 3 + ch]);
                (va[x], vb[x], aa[x], bb[x], ab[x]) = (u, v, u * u, v * v, u * v);
            }
            for q in 0..5 {
                let at = (q * nsrc + i) * w;
                blur.x.row(&line[q * w..(q + 1) * w], &mut xb[at..at + w]);
            }
        }
        for (j, y) in out_rows.clone().enumerate() {
            for q in 0..5 {
                let plane = &xb[q * nsrc * w..(q + 1) * nsrc * w];
                let row = |r: usize| &plane[(r - src.start) * w..(r - src.start + 1) * w];
                blur.y.column(y, row, &mut m[q * w..(q + 1) * w]);
            }
            let (m0, rest) = m.split_at(w);
            let (m1, rest) = rest.split_at(w);
            let (m2, rest) = rest.split_at(w);
            let (m3, m4) = rest.split_at(w);
            let (g_mu, rest) = g.split_at_mut(w);
            let (g_aa, rest) = rest.split_at_mut(w);
            let (g_ab, s_row) = rest.split_at_mut(w);
            for x in 0..w {
                let (ma, mb) = (m0[x], m1[x]);
                let va = m2[x] - ma * ma;
                let vb = m3[x] - mb * mb;
                let cov = m4[x] - ma * mb;
                let n1 = 2.0 * ma * mb + c1;
                let n2 = 2.0 * cov + c2;
                let d1 = ma * ma + mb * mb + c1;
                let d2 = va + vb + c2;
                let s = n1 * n2 / (d1 * d2);
                s_row[x] = s;
                let ds_dva = -s / d2;
                let ds_dcov = 2.0 * s / n2;
                let ds_dma = s * (2.0 * mb / n1 - 2.0 * ma / d1);
                g_mu[x] = scale * (ds_dma - 2.0 * ma * ds_dva - mb * ds_dcov);
                g_aa[x] = scale * ds_dva;
                g_ab[x] = scale * ds_dcov;
            }
            for &v in s_row.iter() {
                sum += v;
            }
            for q in 0..3 {
                let at = ((ch * 3 + q) * rows + j) * w;
                values[at..at + w].copy_from_slice(&g[q * w..(q + 1) * w]);
            }
        }
    }
    BandPartials { rows, sum, values }
}

/// [`band_moments`] compiled with AVX2 (four f64 lanes; no multiply-add is fused, so the
/// bits are the portable build's).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn band_moments_avx2(ctx: &SsimCtx, rows: std::ops::Range<usize>) -> BandPartials {
    band_moments(ctx, rows)
}

/// Pass 2 of [`ssim_with_grad`] on the output rows `rows` (whose interleaved gradient is
/// `out`): B^T g_mu + 2 a B^T g_aa + b B^T g_ab from the partials' rows around them.
#[inline(always)]
fn band_adjoint<'p>(
    ctx: &SsimCtx,
    partial: &impl Fn(usize, usize, usize) -> &'p [f64],
    rows: std::ops::Range<usize>,
    out: &mut [f64],
) {
    let SsimCtx { a, b, w, blur, .. } = *ctx;
    let mut t = vec![0.0f64; w];
    let mut back = vec![0.0f64; 3 * w];
    for (j, y) in rows.enumerate() {
        let grow = &mut out[j * w * 3..(j + 1) * w * 3];
        for ch in 0..3 {
            for q in 0..3 {
                blur.yt.column(y, |r| partial(ch, q, r), &mut t);
                blur.xt.row(&t, &mut back[q * w..(q + 1) * w]);
            }
            for x in 0..w {
                let p = y * w + x;
                let (va, vb) = (a[p * 3 + ch] as f64, b[p * 3 + ch]);
                grow[x * 3 + ch] = back[x] + 2.0 * back[w + x] * va + back[2 * w + x] * vb;
            }
        }
    }
}

/// [`band_adjoint`] compiled with AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn band_adjoint_avx2<'p>(
    ctx: &SsimCtx,
    partial: &impl Fn(usize, usize, usize) -> &'p [f64],
    rows: std::ops::Range<usize>,
    out: &mut [f64],
) {
    band_adjoint(ctx, partial, rows, out)
}

#[cfg(test)]
mod tests {
    use super::ssim_with_grad;

    /// The portable and the AVX2 builds of the SSIM passes give the same bits (nothing is
    /// fused; on a CPU without AVX2 both runs are portable).
    #[test]
    fn portable_and_avx2_ssim_agree_bit_for_bit() {
        let (w, h) = (41usize, 70usize);
        let mut r = common::SplitMix64::scrambled(8);
        let a: Vec<f32> = (0..w * h * 3).map(|_| r.next_f32()).collect();
        let b: Vec<f64> = (0..w * h * 3).map(|_| r.next_f64()).collect();
        let run = || ssim_with_grad(&a, &b, w, h);
        let (p, f) = (common::cpu::portable(run), run());
        assert!(p.0 == f.0 && p.1 == f.1);
    }
}
