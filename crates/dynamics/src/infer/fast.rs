//! Branch-free, auto-vectorisable exp / SiLU / tanh and the per-Gaussian frame kernel, compiled
//! twice: portable, and with AVX2 enabled (chosen at run time). No FMA contraction happens in
//! either, so both give the same bits.

use super::ops::Dense;
use crate::model::{Bounds, RAW_DIM};

/// Output columns of the padded head (RAW_DIM rounded up to a multiple of 8).
pub const HEAD_PAD: usize = 16;

/// exp(x) to ~2 ulp (Cephes polynomial, magic-number rounding); x clamped to [-87, 88].
#[inline(always)]
pub fn exp(x: f32) -> f32 {
    const MAGIC: f32 = 12_582_912.0; // 1.5 * 2^23
    let x = x.clamp(-87.0, 88.0);
    let k = (x * std::f32::consts::LOG2_E + MAGIC) - MAGIC;
    let r = x - k * 0.693_359_4 - k * -2.121_944_4e-4;
    let p = 1.987_569_1e-4;
    let p = p * r + 1.398_199_9e-3;
    let p = p * r + 8.333_452e-3;
    let p = p * r + 4.166_579_6e-2;
    let p = p * r + 0.166_666_65;
    let p = p * r + 0.5;
    let p = p * (r * r) + r + 1.0;
    let scale = f32::from_bits(((k as i32 + 127) as u32) << 23);
    p * scale
}

/// SiLU with the fast exp.
#[inline(always)]
pub fn silu(x: f32) -> f32 {
    x / (1.0 + exp(-x))
}

/// tanh with the fast exp.
#[inline(always)]
pub fn tanh(x: f32) -> f32 {
    1.0 - 2.0 / (exp(2.0 * x) + 1.0)
}

/// The per-frame constants of the per-Gaussian MLP.
pub struct Kernel<'a> {
    /// FiLM gain and bias of layer 1 and 2 (`hidden` each).
    pub film: [&'a [f32]; 4],
    /// Hidden layer.
    pub mid: &'a Dense,
    /// Head padded to [`HEAD_PAD`] outputs.
    pub head: &'a Dense,
    /// Bounds.
    pub bounds: &'a Bounds,
}

/// `out = x W + b` for one row; blocks of `BLOCK` outputs are accumulated in a local array
/// (kept in registers), the remainder column by column. The sum order over inputs is the
/// same as in [`Dense::row`].
#[inline(always)]
pub(crate) fn dense_row<const BLOCK: usize>(l: &Dense, x: &[f32], out: &mut [f32]) {
    let n = l.d_out;
    let full = n / BLOCK * BLOCK;
    for jb in (0..full).step_by(BLOCK) {
        let mut acc = [0.0f32; BLOCK];
        acc.copy_from_slice(&l.bias[jb..jb + BLOCK]);
        for (xi, w) in x.iter().zip(l.weight.chunks_exact(n)) {
            let w: &[f32; BLOCK] = match w[jb..jb + BLOCK].try_into() {
                Ok(w) => w,
                Err(_) => continue,
            };
            for (a, wj) in acc.iter_mut().zip(w) {
                *a += xi * wj;
            }
        }
        out[jb..jb + BLOCK].copy_from_slice(&acc);
    }
    for j in full..n {
        let mut a = l.bias[j];
        for (xi, w) in x.iter().zip(l.weight.chunks_exact(n)) {
            a += xi * w[j];
        }
        out[j] = a;
    }
}

/// `out = silu(x * (g + 1) + b)`.
#[inline(always)]
fn film_silu(x: &[f32], g: &[f32], b: &[f32], out: &mut [f32]) {
    for (((o, x), g), b) in out.iter_mut().zip(x).zip(g).zip(b) {
        *o = silu(x * (g + 1.0) + b);
    }
}

/// `x = silu(x * (g + 1) + b)`.
#[inline(always)]
fn film_silu_inplace(x: &mut [f32], g: &[f32], b: &[f32]) {
    for ((x, g), b) in x.iter_mut().zip(g).zip(b) {
        *x = silu(*x * (g + 1.0) + b);
    }
}

#[inline(always)]
fn rows_impl(k: &Kernel, base: &[f32], out: &mut [f32]) {
    let h = k.mid.d_in;
    let [g1, b1, g2, b2] = k.film;
    let b = k.bounds;
    let d0 = b.d0();
    let mut a1 = vec![0.0f32; h];
    let mut h2 = vec![0.0f32; h];
    let mut raw = [0.0f32; HEAD_PAD];
    let scale = [
        b.lambda_x,
        b.lambda_x,
        b.lambda_x,
        b.lambda_opacity,
        b.lambda_scale,
        b.lambda_scale,
        b.lambda_scale,
        b.lambda_rot,
        b.lambda_rot,
        b.lambda_rot,
        b.lambda_rot,
        b.lambda_sh,
        b.lambda_sh,
        b.lambda_sh,
    ];
    for (orow, brow) in out.chunks_exact_mut(RAW_DIM).zip(base.chunks_exact(h)) {
        film_silu(brow, g1, b1, &mut a1);
        dense_row::<16>(k.mid, &a1, &mut h2);
        film_silu_inplace(&mut h2, g2, b2);
        dense_row::<HEAD_PAD>(k.head, &h2, &mut raw);
        for ((o, r), s) in orow.iter_mut().zip(&raw).zip(&scale) {
            *o = tanh(*r) * s;
        }
        let x = raw[RAW_DIM - 1] - b.b_sh;
        let d = x.max(0.0) + exp(-x.abs()).ln_1p() - d0;
        let e = exp(d * -b.lambda_shade);
        let e = e - (e - 1.0).max(0.0);
        orow[RAW_DIM - 1] = (e - b.g_min).max(0.0) + b.g_min;
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn rows_avx2(k: &Kernel, base: &[f32], out: &mut [f32]) {
    rows_impl(k, base, out)
}

/// Bounded residuals `[rows, RAW_DIM]` into `out` from cached bases `[rows, hidden]`.
pub fn rows(k: &Kernel, base: &[f32], out: &mut [f32]) {
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2 (checked just above), the only requirement of
        // `rows_avx2` beyond those of the portable kernel it compiles.
        unsafe { rows_avx2(k, base, out) };
        return;
    }
    rows_impl(k, base, out)
}

/// One chunk's inputs of the per-Gaussian first layer: asset features `[rows, ASSET_DIM]`
/// and local features `[rows, z_dim]` (zeros when `None`).
pub struct BaseChunk<'a> {
    /// Asset features.
    pub asset: &'a [f32],
    /// Local features z.
    pub z: Option<&'a [f32]>,
    /// Width of z.
    pub z_dim: usize,
}

#[inline(always)]
fn base_rows_impl(l: &Dense, c: &BaseChunk, out: &mut [f32]) {
    let ad = crate::features::ASSET_DIM;
    let mut row = vec![0.0f32; ad + c.z_dim];
    for (i, o) in out.chunks_exact_mut(l.d_out).enumerate() {
        row[..ad].copy_from_slice(&c.asset[i * ad..(i + 1) * ad]);
        match c.z {
            Some(z) => row[ad..].copy_from_slice(&z[i * c.z_dim..(i + 1) * c.z_dim]),
            None => row[ad..].fill(0.0),
        }
        dense_row::<16>(l, &row, o);
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn base_rows_avx2(l: &Dense, c: &BaseChunk, out: &mut [f32]) {
    base_rows_impl(l, c, out)
}

/// The first per-Gaussian layer `[x_i, z_i] W + b` of a chunk into `out` (`[rows, d_out]`).
pub fn base_rows(l: &Dense, c: &BaseChunk, out: &mut [f32]) {
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2 (checked just above), the only requirement of
        // `base_rows_avx2` beyond those of the portable kernel it compiles.
        unsafe { base_rows_avx2(l, c, out) };
        return;
    }
    base_rows_impl(l, c, out)
}
