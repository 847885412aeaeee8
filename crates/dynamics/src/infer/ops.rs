//! Plain-Rust kernels mirroring the burn layers of [`crate::model::layers`] operation by
//! operation (same formulas, f32).

use crate::model::layers::LN_EPS;

/// A dense layer: `weight` `[d_in, d_out]` row-major and `bias` `[d_out]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Dense {
    /// Input width.
    pub d_in: usize,
    /// Output width.
    pub d_out: usize,
    /// Row-major `[d_in, d_out]`.
    pub weight: Vec<f32>,
    /// `[d_out]`.
    pub bias: Vec<f32>,
}

impl Dense {
    /// `out = x W + b` for one row `x` (`d_in`) into `out` (`d_out`).
    #[inline]
    pub fn row(&self, x: &[f32], out: &mut [f32]) {
        out.copy_from_slice(&self.bias);
        for (xi, w) in x.iter().zip(self.weight.chunks_exact(self.d_out)) {
            if *xi != 0.0 {
                for (o, wj) in out.iter_mut().zip(w) {
                    *o += xi * wj;
                }
            }
        }
    }

    /// `out = X W + b` for `rows` rows of `x` into `out`.
    pub fn rows(&self, x: &[f32], out: &mut [f32]) {
        for (xr, or) in x
            .chunks_exact(self.d_in)
            .zip(out.chunks_exact_mut(self.d_out))
        {
            self.row(xr, or);
        }
    }

    /// `X W + b` as a new buffer.
    pub fn apply(&self, x: &[f32]) -> Vec<f32> {
        let n = x.len() / self.d_in.max(1);
        let mut out = vec![0.0; n * self.d_out];
        self.rows(x, &mut out);
        out
    }
}

/// Layer norm parameters.
#[derive(Clone, Debug, PartialEq)]
pub struct LayerNorm {
    /// Gain.
    pub gamma: Vec<f32>,
    /// Bias.
    pub beta: Vec<f32>,
}

impl LayerNorm {
    /// Normalises each row of `x` (width `gamma.len()`).
    pub fn apply(&self, x: &[f32]) -> Vec<f32> {
        let d = self.gamma.len();
        let mut out = vec![0.0; x.len()];
        for (xr, or) in x.chunks_exact(d).zip(out.chunks_exact_mut(d)) {
            let mean = xr.iter().sum::<f32>() / d as f32;
            let var = xr.iter().map(|v| (v - mean) * (v - mean)).sum::<f32>() / d as f32;
            let inv = 1.0 / (var + LN_EPS).sqrt();
            for k in 0..d {
                or[k] = (xr[k] - mean) * inv * self.gamma[k] + self.beta[k];
            }
        }
        out
    }
}

/// SiLU.
#[inline]
pub fn silu(x: f32) -> f32 {
    x / (1.0 + (-x).exp())
}

/// Stable softplus.
#[inline]
pub fn softplus(x: f32) -> f32 {
    x.max(0.0) + (-x.abs()).exp().ln_1p()
}

/// In-place softmax of one row.
pub fn softmax(row: &mut [f32]) {
    let m = row.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    let mut s = 0.0;
    for v in row.iter_mut() {
        *v = (*v - m).exp();
        s += *v;
    }
    for v in row.iter_mut() {
        *v /= s;
    }
}

/// A pre-norm transformer block (mirror of [`crate::model::layers::Block`]).
#[derive(Clone, Debug, PartialEq)]
pub struct BlockW {
    /// Norm before attention.
    pub norm1: LayerNorm,
    /// q, k, v projection.
    pub qkv: Dense,
    /// Output projection.
    pub proj: Dense,
    /// Norm before the MLP.
    pub norm2: LayerNorm,
    /// MLP in.
    pub fc1: Dense,
    /// MLP out.
    pub fc2: Dense,
    /// Heads.
    pub heads: usize,
}

impl BlockW {
    /// Applies the block to `t` tokens of width d in place.
    pub fn apply(&self, x: &mut [f32]) {
        let d = self.proj.d_out;
        let t = x.len() / d;
        let h = self.heads;
        let hd = d / h;
        let qkv = self.qkv.apply(&self.norm1.apply(x));
        let scale = (hd as f32).sqrt();
        let mut att = vec![0.0f32; t * d];
        let mut p = vec![0.0f32; t];
        for head in 0..h {
            let (qo, ko, vo) = (head * hd, d + head * hd, 2 * d + head * hd);
            for i in 0..t {
                let q = &qkv[i * 3 * d + qo..i * 3 * d + qo + hd];
                for (j, pj) in p.iter_mut().enumerate() {
                    let k = &qkv[j * 3 * d + ko..j * 3 * d + ko + hd];
                    *pj = q.iter().zip(k).map(|(a, b)| a * b).sum::<f32>() / scale;
                }
                softmax(&mut p);
                let out = &mut att[i * d + head * hd..i * d + (head + 1) * hd];
                for (j, pj) in p.iter().enumerate() {
                    let v = &qkv[j * 3 * d + vo..j * 3 * d + vo + hd];
                    for (o, vv) in out.iter_mut().zip(v) {
                        *o += pj * vv;
                    }
                }
            }
        }
        let pr = self.proj.apply(&att);
        x.iter_mut().zip(&pr).for_each(|(a, b)| *a += b);
        let mut m = self.fc1.apply(&self.norm2.apply(x));
        m.iter_mut().for_each(|v| *v = silu(*v));
        let m = self.fc2.apply(&m);
        x.iter_mut().zip(&m).for_each(|(a, b)| *a += b);
    }
}
