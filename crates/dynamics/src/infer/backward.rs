//! The per-Gaussian MLP (FiLM layers and bounded heads, Eq. 11-17) and the skinning adapter
//! (Eq. 14) for training: their forward and backward in plain Rust over fixed chunks of
//! Gaussians, the layers as matrix products of a chunk ([`super::matmul`]), the forward's
//! activations kept for the backward. A training step runs these two
//! per-Gaussian networks here and only the condition vector (motion encoder, fusion, FiLM
//! projection) in burn: burn's autodiff walked `[N, hidden]` tensors once per operation,
//! forward and back, which was most of a step (BENCHMARKS, "A training step in plain Rust").
//!
//! The gradients are those of burn's graph for the same formulas (checked against it in
//! `tests/backward_vs_burn.rs`), reduced chunk by chunk in a fixed order, so they are the same
//! bits for any thread count.

use rayon::prelude::*;

use super::fast::{exp, tanh, HEAD_PAD};
use super::matmul::{matmul, Stored};
use super::ops::Dense;
use super::{InferModel, Prepared};
use crate::features::{AssetFeatures, ASSET_DIM, SKIN_DIM, TOP_K};
use crate::model::RAW_DIM;

/// Gaussians per work item (and per partial gradient): a chunk's activations stay in the
/// core's cache between the products.
const CHUNK: usize = 128;

/// The gradient of a dense layer: `weight` `[d_in, d_out]` row-major and `bias` `[d_out]`.
#[derive(Clone, Debug, PartialEq)]
pub struct DenseGrad {
    /// `[d_in, d_out]`, row-major (burn's `Linear` layout).
    pub weight: Vec<f32>,
    /// `[d_out]`.
    pub bias: Vec<f32>,
}

impl DenseGrad {
    fn zeros(d_in: usize, d_out: usize) -> Self {
        DenseGrad {
            weight: vec![0.0; d_in * d_out],
            bias: vec![0.0; d_out],
        }
    }

    fn add(&mut self, other: &DenseGrad) {
        for (a, b) in self.weight.iter_mut().zip(&other.weight) {
            *a += b;
        }
        for (a, b) in self.bias.iter_mut().zip(&other.bias) {
            *a += b;
        }
    }

    /// Adds `x^T g` to the weight and the column sums of `g` to the bias, for a chunk's
    /// inputs `x` `[rows, d_in]` and output gradients `g` `[rows, d_out]`.
    fn accumulate(&mut self, x: &[f32], g: &[f32], rows: usize) {
        let (d_in, d_out) = (self.weight.len() / self.bias.len().max(1), self.bias.len());
        matmul(
            &mut self.weight,
            true,
            x,
            Stored::Transposed,
            g,
            Stored::AsIs,
            d_in,
            d_out,
            rows,
        );
        for row in g.chunks_exact(d_out) {
            for (b, v) in self.bias.iter_mut().zip(row) {
                *b += v;
            }
        }
    }
}

/// The per-Gaussian MLP's forward of one frame.
#[derive(Clone, Debug)]
pub struct MlpForward {
    /// Bounded outputs `[N, RAW_DIM]` (the layout of [`super::Bounded`]).
    pub bounded: Vec<f32>,
    /// The raw shadow response rho `[N]`.
    pub rho: Vec<f32>,
    /// The FiLM vector it ran with.
    film: Vec<f32>,
    /// Each chunk's activations, for [`InferModel::mlp_backward`].
    acts: Vec<MlpActs>,
}

/// Gradients of the per-Gaussian MLP's parameters and of its FiLM input.
#[derive(Clone, Debug, PartialEq)]
pub struct MlpGrads {
    /// First layer on [g_i, z_i] (the rows of z, which is zero, get no gradient).
    pub gauss_in: DenseGrad,
    /// Hidden layer.
    pub gauss_mid: DenseGrad,
    /// Heads (`RAW_DIM` outputs).
    pub gauss_head: DenseGrad,
    /// The FiLM vector [gamma1, beta1, gamma2, beta2] (`4 * hidden`).
    pub film: Vec<f32>,
}

impl MlpGrads {
    /// Adds another pass's parameter gradients (the FiLM vectors stay apart: each frame has
    /// its own).
    pub fn add_parameters(&mut self, other: &MlpGrads) {
        self.gauss_in.add(&other.gauss_in);
        self.gauss_mid.add(&other.gauss_mid);
        self.gauss_head.add(&other.gauss_head);
    }
}

/// The skinning adapter's forward: adapted weights and the bounded logit change.
#[derive(Clone, Debug)]
pub struct SkinForward {
    /// softmax(log(w_hat + eps) + delta) `[N, TOP_K]`.
    pub weights: Vec<f32>,
    /// delta = lambda_w tanh(F_skin(...)) `[N, TOP_K]`.
    pub delta: Vec<f32>,
}

/// Gradients of the skinning adapter's parameters.
#[derive(Clone, Debug, PartialEq)]
pub struct SkinGrads {
    /// Layer 1.
    pub skin_in: DenseGrad,
    /// Layer 2.
    pub skin_mid: DenseGrad,
    /// Output layer.
    pub skin_out: DenseGrad,
}

impl SkinGrads {
    fn zeros(h1: usize, h2: usize) -> Self {
        SkinGrads {
            skin_in: DenseGrad::zeros(SKIN_DIM, h1),
            skin_mid: DenseGrad::zeros(h1, h2),
            skin_out: DenseGrad::zeros(h2, TOP_K),
        }
    }

    fn add(&mut self, o: &SkinGrads) {
        self.skin_in.add(&o.skin_in);
        self.skin_mid.add(&o.skin_mid);
        self.skin_out.add(&o.skin_out);
    }
}

/// The logistic function with the fast exp.
#[inline(always)]
fn sigmoid(x: f32) -> f32 {
    1.0 / (1.0 + exp(-x))
}

/// d silu(u) / du from u and sigmoid(u).
#[inline(always)]
fn silu_slope(u: f32, s: f32) -> f32 {
    s * (1.0 + u * (1.0 - s))
}

/// `out = x W + b` for the rows of a chunk.
fn dense(l: &Dense, x: &[f32], rows: usize, out: &mut [f32]) {
    matmul(
        out,
        false,
        x,
        Stored::AsIs,
        &l.weight,
        Stored::AsIs,
        rows,
        l.d_out,
        l.d_in,
    );
    add_bias(&mut out[..rows * l.d_out], &l.bias);
}

/// `g_x = g_y W^T` for the rows of a chunk (the input gradient of `y = x W + b`).
fn dense_back(l: &Dense, g_y: &[f32], rows: usize, g_x: &mut [f32]) {
    matmul(
        g_x,
        false,
        g_y,
        Stored::AsIs,
        &l.weight,
        Stored::Transposed,
        rows,
        l.d_in,
        l.d_out,
    );
}

/// Adds `bias` to every row of `x`.
#[inline(always)]
fn add_bias(x: &mut [f32], bias: &[f32]) {
    for row in x.chunks_exact_mut(bias.len()) {
        for (v, b) in row.iter_mut().zip(bias) {
            *v += b;
        }
    }
}

/// Elementwise kernels of the passes, each compiled portable and with AVX2 and called with
/// `fast` (from [`common::cpu::avx2`]) to pick one; no multiply-add is fused in either, so both give the
/// same bits.
mod elementwise {
    use super::{sigmoid, silu_slope};

    /// Defines `pub fn $name(fast: bool, args...)` running `$body` built with AVX2 when
    /// `fast`, portable otherwise.
    macro_rules! multiversion {
        ($(#[$m:meta])* fn $name:ident($($arg:ident : $ty:ty),* $(,)?) $body:block) => {
            $(#[$m])*
            #[allow(clippy::too_many_arguments)]
            pub fn $name(fast: bool, $($arg: $ty),*) {
                #[inline(always)]
                #[allow(clippy::too_many_arguments)]
                fn imp($($arg: $ty),*) $body
                #[cfg(target_arch = "x86_64")]
                #[target_feature(enable = "avx2")]
                #[allow(clippy::too_many_arguments)]
                unsafe fn avx2($($arg: $ty),*) {
                    imp($($arg),*)
                }
                #[cfg(target_arch = "x86_64")]
                if fast {
                    // SAFETY: `fast` says the CPU supports AVX2, the only requirement of the
                    // AVX2 build of the portable kernel.
                    unsafe { avx2($($arg),*) };
                    return;
                }
                let _ = fast;
                imp($($arg),*)
            }
        };
    }

    multiversion! {
        /// `u = x (g + 1) + b` per row (`g`, `b` one row wide), `s = sigmoid(u)`, `a = u s`.
        fn film_silu(x: &[f32], g: &[f32], b: &[f32], u: &mut [f32], s: &mut [f32], a: &mut [f32]) {
            let h = g.len();
            let b = &b[..h];
            for (((xr, ur), sr), ar) in x
                .chunks_exact(h)
                .zip(u.chunks_exact_mut(h))
                .zip(s.chunks_exact_mut(h))
                .zip(a.chunks_exact_mut(h))
            {
                for j in 0..h {
                    let v = xr[j] * (g[j] + 1.0) + b[j];
                    let sg = sigmoid(v);
                    ur[j] = v;
                    sr[j] = sg;
                    ar[j] = v * sg;
                }
            }
        }
    }

    multiversion! {
        /// `s = sigmoid(x)`, `a = x s`.
        fn silu(x: &[f32], s: &mut [f32], a: &mut [f32]) {
            for ((x, s), a) in x.iter().zip(s.iter_mut()).zip(a.iter_mut()) {
                let sg = sigmoid(*x);
                *s = sg;
                *a = x * sg;
            }
        }
    }

    multiversion! {
        /// The backward of [`film_silu`] for upstream `g_a`: adds the FiLM gain's and bias's
        /// gradients (summed over rows) and writes the input's, `g_x`.
        fn film_silu_back(
            g_a: &[f32],
            x: &[f32],
            u: &[f32],
            s: &[f32],
            g: &[f32],
            g_gain: &mut [f32],
            g_bias: &mut [f32],
            g_x: &mut [f32],
        ) {
            let h = g.len();
            let (g_gain, g_bias) = (&mut g_gain[..h], &mut g_bias[..h]);
            for ((((gar, xr), ur), sr), gxr) in g_a
                .chunks_exact(h)
                .zip(x.chunks_exact(h))
                .zip(u.chunks_exact(h))
                .zip(s.chunks_exact(h))
                .zip(g_x.chunks_exact_mut(h))
            {
                for j in 0..h {
                    let g_u = gar[j] * silu_slope(ur[j], sr[j]);
                    g_gain[j] += g_u * xr[j];
                    g_bias[j] += g_u;
                    gxr[j] = g_u * (g[j] + 1.0);
                }
            }
        }
    }

    multiversion! {
        /// `g_x = g_a silu'(x)` from x and sigmoid(x).
        fn silu_back(g_a: &[f32], x: &[f32], s: &[f32], g_x: &mut [f32]) {
            for (((gx, ga), x), s) in g_x.iter_mut().zip(g_a).zip(x).zip(s) {
                *gx = ga * silu_slope(*x, *s);
            }
        }
    }
}

/// The per-frame constants of the per-Gaussian MLP's passes.
struct MlpPass<'a> {
    model: &'a InferModel,
    film: [&'a [f32]; 4],
    d0: f32,
    scale: [f32; RAW_DIM - 1],
    fast: bool,
}

/// One chunk's activations of the per-Gaussian MLP (`rows x hidden` each, the head
/// `rows x HEAD_PAD`).
#[derive(Clone, Debug)]
struct MlpActs {
    rows: usize,
    u1: Vec<f32>,
    s1: Vec<f32>,
    a1: Vec<f32>,
    h2: Vec<f32>,
    u2: Vec<f32>,
    s2: Vec<f32>,
    a2: Vec<f32>,
    raw: Vec<f32>,
}

impl<'a> MlpPass<'a> {
    fn new(model: &'a InferModel, film: &'a [f32]) -> Self {
        let h = model.hidden;
        let b = &model.bounds;
        let (lx, lo, ls, lr, lsh) = (
            b.lambda_x,
            b.lambda_opacity,
            b.lambda_scale,
            b.lambda_rot,
            b.lambda_sh,
        );
        MlpPass {
            model,
            film: [
                &film[..h],
                &film[h..2 * h],
                &film[2 * h..3 * h],
                &film[3 * h..4 * h],
            ],
            d0: b.d0(),
            scale: [lx, lx, lx, lo, ls, ls, ls, lr, lr, lr, lr, lsh, lsh, lsh],
            fast: common::cpu::avx2(),
        }
    }

    /// The activations of a chunk from its bases `[rows, hidden]`.
    fn activations(&self, base: &[f32]) -> MlpActs {
        let h = self.model.hidden;
        let rows = base.len() / h;
        let z = || vec![0.0f32; rows * h];
        let mut a = MlpActs {
            rows,
            u1: z(),
            s1: z(),
            a1: z(),
            h2: z(),
            u2: z(),
            s2: z(),
            a2: z(),
            raw: vec![0.0; rows * HEAD_PAD],
        };
        let [g1, b1, g2, b2] = self.film;
        elementwise::film_silu(self.fast, base, g1, b1, &mut a.u1, &mut a.s1, &mut a.a1);
        dense(&self.model.gauss_mid, &a.a1, rows, &mut a.h2);
        elementwise::film_silu(self.fast, &a.h2, g2, b2, &mut a.u2, &mut a.s2, &mut a.a2);
        dense(&self.model.head_padded, &a.a2, rows, &mut a.raw);
        a
    }

    /// (gain, e, pass): the shading gain of raw rho, the exp before the upper clamp, and
    /// whether the lower clamp passes the gradient (as burn's `clamp_min`, also at the bound:
    /// with `g_min = 1`, the "w/o shading" model, it passes wherever the gain is 1).
    #[inline(always)]
    fn gain(&self, rho: f32) -> (f32, f32, bool) {
        let b = &self.model.bounds;
        let x = rho - b.b_sh;
        let d = x.max(0.0) + exp(-x.abs()).ln_1p() - self.d0;
        let e = exp(d * -b.lambda_shade);
        let e1 = e - (e - 1.0).max(0.0);
        let above = e1 - b.g_min;
        (above.max(0.0) + b.g_min, e, above >= 0.0)
    }

    /// The bounded outputs and raw rho of a chunk.
    fn forward(&self, base: &[f32], bounded: &mut [f32], rho: &mut [f32]) -> MlpActs {
        let acts = self.activations(base);
        for ((raw, orow), r) in acts
            .raw
            .chunks_exact(HEAD_PAD)
            .zip(bounded.chunks_exact_mut(RAW_DIM))
            .zip(rho.iter_mut())
        {
            for k in 0..RAW_DIM - 1 {
                orow[k] = tanh(raw[k]) * self.scale[k];
            }
            *r = raw[RAW_DIM - 1];
            orow[RAW_DIM - 1] = self.gain(*r).0;
        }
        acts
    }

    /// The parameter and FiLM gradients of a chunk.
    fn backward(&self, c: &MlpChunk, acts: &MlpActs) -> MlpGrads {
        let m = self.model;
        let h = m.hidden;
        let rows = acts.rows;
        let b = &m.bounds;
        // The heads' raw gradients. Gain: the lower clamp passes where it is above g_min,
        // the upper one always (straight through), d e / d d = -lambda e, and d softplus(x)
        // / dx = sigmoid(x).
        let mut g_raw = vec![0.0f32; rows * HEAD_PAD];
        for (i, (gr, raw)) in g_raw
            .chunks_exact_mut(HEAD_PAD)
            .zip(acts.raw.chunks_exact(HEAD_PAD))
            .enumerate()
        {
            let go = &c.g_out[i * RAW_DIM..(i + 1) * RAW_DIM];
            for k in 0..RAW_DIM - 1 {
                let th = tanh(raw[k]);
                gr[k] = go[k] * self.scale[k] * (1.0 - th * th);
            }
            let rho = raw[RAW_DIM - 1];
            let (_, e, pass) = self.gain(rho);
            let g_e = if pass { go[RAW_DIM - 1] } else { 0.0 };
            gr[RAW_DIM - 1] = g_e * e * -b.lambda_shade * sigmoid(rho - b.b_sh) + c.g_rho[i];
        }
        let mut out = MlpGrads {
            gauss_in: DenseGrad::zeros(ASSET_DIM, h),
            gauss_mid: DenseGrad::zeros(h, h),
            gauss_head: DenseGrad::zeros(h, HEAD_PAD),
            film: vec![0.0; 4 * h],
        };
        let [g1, _, g2, _] = self.film;
        let (f1, f2) = out.film.split_at_mut(2 * h);
        let (fg1, fb1) = f1.split_at_mut(h);
        let (fg2, fb2) = f2.split_at_mut(h);
        // Head, FiLM 2, hidden layer, FiLM 1, input layer.
        let mut g_a = vec![0.0f32; rows * h];
        let mut g_h = vec![0.0f32; rows * h];
        out.gauss_head.accumulate(&acts.a2, &g_raw, rows);
        dense_back(&m.head_padded, &g_raw, rows, &mut g_a);
        let f = self.fast;
        elementwise::film_silu_back(
            f, &g_a, &acts.h2, &acts.u2, &acts.s2, g2, fg2, fb2, &mut g_h,
        );
        out.gauss_mid.accumulate(&acts.a1, &g_h, rows);
        dense_back(&m.gauss_mid, &g_h, rows, &mut g_a);
        elementwise::film_silu_back(f, &g_a, c.base, &acts.u1, &acts.s1, g1, fg1, fb1, &mut g_h);
        out.gauss_in.accumulate(c.asset, &g_h, rows);
        out
    }
}

/// The gradient inputs of one chunk's MLP backward.
struct MlpChunk<'a> {
    base: &'a [f32],
    asset: &'a [f32],
    g_out: &'a [f32],
    g_rho: &'a [f32],
}

impl InferModel {
    fn check_film(&self, prep: &Prepared, film: &[f32]) -> Result<(), String> {
        if prep.hidden != self.hidden {
            return Err(format!(
                "prepared with hidden width {}, the module has {}",
                prep.hidden, self.hidden
            ));
        }
        if film.len() != 4 * self.hidden {
            return Err(format!(
                "the FiLM vector has {} values, the module needs {}",
                film.len(),
                4 * self.hidden
            ));
        }
        Ok(())
    }

    /// The per-Gaussian MLP's forward for the FiLM vector `film` (`4 * hidden`, the output of
    /// the module's `film` layer on the condition vector) over a prepared asset.
    pub fn mlp_forward(&self, prep: &Prepared, film: &[f32]) -> Result<MlpForward, String> {
        self.check_film(prep, film)?;
        let h = self.hidden;
        let p = MlpPass::new(self, film);
        let mut bounded = vec![0.0f32; prep.n * RAW_DIM];
        let mut rho = vec![0.0f32; prep.n];
        let acts = bounded
            .par_chunks_mut(CHUNK * RAW_DIM)
            .zip(rho.par_chunks_mut(CHUNK))
            .zip(prep.base.par_chunks(CHUNK * h))
            .map(|((o, r), b)| p.forward(b, o, r))
            .collect();
        Ok(MlpForward {
            bounded,
            rho,
            film: film.to_vec(),
            acts,
        })
    }

    /// The gradients of a loss with respect to the per-Gaussian MLP's parameters and to the
    /// FiLM vector of the forward `fwd` (of this module on `prep`), given the loss's gradients
    /// `g_out` with respect to the bounded outputs `[N, RAW_DIM]` (gain in the last column)
    /// and `g_rho` `[N]` with respect to raw rho directly. `asset` is the features the
    /// prepared bases came from (`[N, ASSET_DIM]`; the local features z are zero, so their
    /// weights get no gradient).
    pub fn mlp_backward(
        &self,
        prep: &Prepared,
        asset: &[f32],
        fwd: &MlpForward,
        g_out: &[f32],
        g_rho: &[f32],
    ) -> Result<MlpGrads, String> {
        let film = &fwd.film;
        self.check_film(prep, film)?;
        let n = prep.n;
        if fwd.rho.len() != n || fwd.acts.len() != n.div_ceil(CHUNK) {
            return Err(format!(
                "backward of {n} Gaussians got the forward of {}",
                fwd.rho.len()
            ));
        }
        if asset.len() != n * ASSET_DIM || g_out.len() != n * RAW_DIM || g_rho.len() != n {
            return Err(format!(
                "backward of {n} Gaussians got {} asset values, {} output and {} rho gradients",
                asset.len(),
                g_out.len(),
                g_rho.len()
            ));
        }
        let h = self.hidden;
        let p = MlpPass::new(self, film);
        let parts: Vec<MlpGrads> = (0..n.div_ceil(CHUNK))
            .into_par_iter()
            .map(|k| {
                let r = k * CHUNK..((k + 1) * CHUNK).min(n);
                let c = MlpChunk {
                    base: &prep.base[r.start * h..r.end * h],
                    asset: &asset[r.start * ASSET_DIM..r.end * ASSET_DIM],
                    g_out: &g_out[r.start * RAW_DIM..r.end * RAW_DIM],
                    g_rho: &g_rho[r],
                };
                p.backward(&c, &fwd.acts[k])
            })
            .collect();
        let mut g = MlpGrads {
            gauss_in: DenseGrad::zeros(ASSET_DIM, h),
            gauss_mid: DenseGrad::zeros(h, h),
            gauss_head: DenseGrad::zeros(h, HEAD_PAD),
            film: vec![0.0; 4 * h],
        };
        for part in &parts {
            g.gauss_in.add(&part.gauss_in);
            g.gauss_mid.add(&part.gauss_mid);
            g.gauss_head.add(&part.gauss_head);
            for (x, y) in g.film.iter_mut().zip(&part.film) {
                *x += y;
            }
        }
        // The first layer back to all its input rows (z's get none), the head to RAW_DIM
        // columns.
        g.gauss_in.weight.resize(self.gauss_in.d_in * h, 0.0);
        let head = &g.gauss_head;
        g.gauss_head = DenseGrad {
            weight: head
                .weight
                .chunks_exact(HEAD_PAD)
                .flat_map(|row| row[..RAW_DIM].iter().copied())
                .collect(),
            bias: head.bias[..RAW_DIM].to_vec(),
        };
        Ok(g)
    }

    /// The skinning adapter's forward (as [`InferModel::skin_slots`]) keeping the logit
    /// change delta the skinning regulariser penalises.
    pub fn skin_forward(&self, inputs: &AssetFeatures, eps: f32) -> SkinForward {
        let n = inputs.len();
        let x = inputs.skin_input();
        let logw = inputs.log_w_hat(eps);
        let mut weights = vec![0.0f32; n * TOP_K];
        let mut delta = vec![0.0f32; n * TOP_K];
        let fast = common::cpu::avx2();
        weights
            .par_chunks_mut(CHUNK * TOP_K)
            .zip(delta.par_chunks_mut(CHUNK * TOP_K))
            .enumerate()
            .for_each(|(c, (wo, dout))| {
                let rows = c * CHUNK..c * CHUNK + wo.len() / TOP_K;
                let acts =
                    self.skin_activations(&x[rows.start * SKIN_DIM..rows.end * SKIN_DIM], fast);
                for (i, (wrow, drow)) in wo
                    .chunks_exact_mut(TOP_K)
                    .zip(dout.chunks_exact_mut(TOP_K))
                    .enumerate()
                {
                    for (d, &o) in drow.iter_mut().zip(&acts.o[i * TOP_K..(i + 1) * TOP_K]) {
                        *d = self.bounds.lambda_w * tanh(o);
                    }
                    let g = rows.start + i;
                    softmax_row(&logw[g * TOP_K..(g + 1) * TOP_K], drow, wrow);
                }
            });
        SkinForward { weights, delta }
    }

    /// The skinning adapter's activations of a chunk of inputs `[rows, SKIN_DIM]`.
    fn skin_activations(&self, x: &[f32], fast: bool) -> SkinActs {
        let rows = x.len() / SKIN_DIM;
        let (h1, h2) = (self.skin_in.d_out, self.skin_mid.d_out);
        let mut a = SkinActs {
            rows,
            h1: vec![0.0; rows * h1],
            s1: vec![0.0; rows * h1],
            a1: vec![0.0; rows * h1],
            h2: vec![0.0; rows * h2],
            s2: vec![0.0; rows * h2],
            a2: vec![0.0; rows * h2],
            o: vec![0.0; rows * TOP_K],
        };
        dense(&self.skin_in, x, rows, &mut a.h1);
        elementwise::silu(fast, &a.h1, &mut a.s1, &mut a.a1);
        dense(&self.skin_mid, &a.a1, rows, &mut a.h2);
        elementwise::silu(fast, &a.h2, &mut a.s2, &mut a.a2);
        dense(&self.skin_out, &a.a2, rows, &mut a.o);
        a
    }

    /// The gradients of a loss with respect to the skinning adapter's parameters, given its
    /// gradients `g_weights` with respect to the adapted weights and `g_delta` with respect
    /// to delta directly (both `[N, TOP_K]`); `fwd` is this adapter's [`SkinForward`].
    pub fn skin_backward(
        &self,
        inputs: &AssetFeatures,
        fwd: &SkinForward,
        g_weights: &[f32],
        g_delta: &[f32],
    ) -> Result<SkinGrads, String> {
        let n = inputs.len();
        let k = n * TOP_K;
        if fwd.weights.len() != k || g_weights.len() != k || g_delta.len() != k {
            return Err(format!(
                "skinning backward of {n} Gaussians got {} weights, {} and {} gradients",
                fwd.weights.len(),
                g_weights.len(),
                g_delta.len()
            ));
        }
        let x = inputs.skin_input();
        let (h1, h2) = (self.skin_in.d_out, self.skin_mid.d_out);
        let lw = self.bounds.lambda_w;
        let fast = common::cpu::avx2();
        let parts: Vec<SkinGrads> = (0..n.div_ceil(CHUNK))
            .into_par_iter()
            .map(|c| {
                let r = c * CHUNK..((c + 1) * CHUNK).min(n);
                let xs = &x[r.start * SKIN_DIM..r.end * SKIN_DIM];
                let acts = self.skin_activations(xs, fast);
                let rows = acts.rows;
                let sl = r.start * TOP_K..r.end * TOP_K;
                let (w, gw, gd) = (
                    &fwd.weights[sl.clone()],
                    &g_weights[sl.clone()],
                    &g_delta[sl],
                );
                // Softmax, tanh bound: the output layer's gradient.
                let mut g_o = vec![0.0f32; rows * TOP_K];
                for i in 0..rows {
                    let s = i * TOP_K..(i + 1) * TOP_K;
                    let dot: f32 = w[s.clone()]
                        .iter()
                        .zip(&gw[s.clone()])
                        .map(|(a, b)| a * b)
                        .sum();
                    for q in s {
                        let g_logit = w[q] * (gw[q] - dot);
                        let th = tanh(acts.o[q]);
                        g_o[q] = (g_logit + gd[q]) * lw * (1.0 - th * th);
                    }
                }
                let mut g = SkinGrads::zeros(h1, h2);
                let mut g_a2 = vec![0.0f32; rows * h2];
                let mut g_h2 = vec![0.0f32; rows * h2];
                g.skin_out.accumulate(&acts.a2, &g_o, rows);
                dense_back(&self.skin_out, &g_o, rows, &mut g_a2);
                elementwise::silu_back(fast, &g_a2, &acts.h2, &acts.s2, &mut g_h2);
                g.skin_mid.accumulate(&acts.a1, &g_h2, rows);
                let mut g_a1 = vec![0.0f32; rows * h1];
                let mut g_h1 = vec![0.0f32; rows * h1];
                dense_back(&self.skin_mid, &g_h2, rows, &mut g_a1);
                elementwise::silu_back(fast, &g_a1, &acts.h1, &acts.s1, &mut g_h1);
                g.skin_in.accumulate(xs, &g_h1, rows);
                g
            })
            .collect();
        let mut total = SkinGrads::zeros(h1, h2);
        for p in &parts {
            total.add(p);
        }
        Ok(total)
    }
}

/// One chunk's activations of the skinning adapter.
struct SkinActs {
    rows: usize,
    h1: Vec<f32>,
    s1: Vec<f32>,
    a1: Vec<f32>,
    h2: Vec<f32>,
    s2: Vec<f32>,
    a2: Vec<f32>,
    o: Vec<f32>,
}

/// `out = softmax(logw + delta)` of one row.
fn softmax_row(logw: &[f32], delta: &[f32], out: &mut [f32]) {
    for q in 0..out.len() {
        out[q] = logw[q] + delta[q];
    }
    super::ops::softmax(out);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::GarmentDynamics;
    use crate::weights::export;
    use crate::DynamicsConfig;
    use burn::tensor::Device;
    use common::SplitMix64;

    /// The portable and the AVX2 builds of every pass give the same bits (no multiply-add is
    /// fused in either; on a CPU without AVX2 both runs are portable).
    #[test]
    fn portable_and_avx2_passes_agree_bit_for_bit() {
        let cfg = DynamicsConfig::default();
        let module = GarmentDynamics::new(&cfg, 3, &Device::flex()).expect("module");
        let mut tensors = export(&module).expect("export");
        let mut r = SplitMix64::scrambled(5);
        for t in tensors.values_mut() {
            for v in &mut t.values {
                *v += 0.3 * r.normal();
            }
        }
        let infer = InferModel::from_tensors(&cfg, &tensors).expect("plain weights");
        let n = 300;
        let asset: Vec<f32> = (0..n * ASSET_DIM).map(|_| r.range(-1.0, 1.0)).collect();
        let h = cfg.hidden;
        let prep = Prepared {
            n,
            hidden: h,
            sh_k: 1,
            base: (0..n * h).map(|_| r.range(-2.0, 2.0)).collect(),
            image: None,
        };
        let film: Vec<f32> = (0..4 * h).map(|_| r.range(-0.5, 0.5)).collect();
        let g_out: Vec<f32> = (0..n * RAW_DIM).map(|_| r.range(-1.0, 1.0)).collect();
        let g_rho: Vec<f32> = (0..n).map(|_| r.range(-1.0, 1.0)).collect();
        let run = || {
            let fwd = infer.mlp_forward(&prep, &film).expect("forward");
            let g = infer
                .mlp_backward(&prep, &asset, &fwd, &g_out, &g_rho)
                .expect("backward");
            (fwd.bounded, fwd.rho, g)
        };
        let (a, b) = (common::cpu::portable(run), run());
        assert!(a.0 == b.0 && a.1 == b.1, "forwards differ");
        assert!(a.2 == b.2, "gradients differ");
        assert!(a.2.gauss_mid.weight.iter().any(|&v| v != 0.0));
        // The skinning adapter's kernels.
        let x: Vec<f32> = (0..1000).map(|_| r.range(-8.0, 8.0)).collect();
        let g: Vec<f32> = (0..1000).map(|_| r.range(-1.0, 1.0)).collect();
        let silu_both = |fast: bool| {
            let (mut s, mut a, mut gx) = (vec![0.0; 1000], vec![0.0; 1000], vec![0.0; 1000]);
            elementwise::silu(fast, &x, &mut s, &mut a);
            elementwise::silu_back(fast, &g, &x, &s, &mut gx);
            (s, a, gx)
        };
        assert!(silu_both(false) == silu_both(common::cpu::avx2()));
    }
}
