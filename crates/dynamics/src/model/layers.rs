//! Building blocks in burn: deterministic initialisation, layer norm, SiLU, softplus and a
//! pre-norm transformer block. Written out here (not burn-nn's attention) so the
//! plain-Rust inference (the `infer` module) can mirror every operation exactly.

use burn::module::{Module, Param};
use burn::nn::Linear;
use burn::tensor::activation::{sigmoid, softmax};
use burn::tensor::{Device, Tensor, TensorData};

use common::SplitMix64;

/// Epsilon of the layer norms.
pub const LN_EPS: f32 = 1e-5;

/// Deterministic parameter factory.
pub struct Init<'d> {
    rng: SplitMix64,
    device: &'d Device,
}

impl<'d> Init<'d> {
    /// Draws from `seed` and creates tensors on `device`.
    pub fn new(seed: u64, device: &'d Device) -> Self {
        Init {
            rng: SplitMix64::scrambled(seed),
            device,
        }
    }

    fn param<const D: usize>(&self, values: Vec<f32>, shape: [usize; D]) -> Param<Tensor<D>> {
        Param::from_tensor(Tensor::from_data(
            TensorData::new(values, shape),
            self.device,
        ))
    }

    /// A linear layer `[d_in, d_out]` with PyTorch's default U(-1/sqrt(d_in), 1/sqrt(d_in)).
    pub fn linear(&mut self, d_in: usize, d_out: usize) -> Linear {
        let k = 1.0 / (d_in.max(1) as f32).sqrt();
        let w = (0..d_in * d_out).map(|_| self.rng.range(-k, k)).collect();
        let b = (0..d_out).map(|_| self.rng.range(-k, k)).collect();
        Linear {
            weight: self.param(w, [d_in, d_out]),
            bias: Some(self.param(b, [d_out])),
        }
    }

    /// A linear layer with all weights and biases zero (residual heads start at 0).
    pub fn linear_zero(&mut self, d_in: usize, d_out: usize) -> Linear {
        Linear {
            weight: self.param(vec![0.0; d_in * d_out], [d_in, d_out]),
            bias: Some(self.param(vec![0.0; d_out], [d_out])),
        }
    }

    /// A `[rows, cols]` parameter drawn from N(0, std^2).
    pub fn normal(&mut self, rows: usize, cols: usize, std: f32) -> Param<Tensor<2>> {
        let v = (0..rows * cols).map(|_| std * self.rng.normal()).collect();
        self.param(v, [rows, cols])
    }

    /// A layer norm of width `d` (gain 1, bias 0).
    pub fn norm(&mut self, d: usize) -> Norm {
        Norm {
            gamma: self.param(vec![1.0; d], [d]),
            beta: self.param(vec![0.0; d], [d]),
        }
    }

    /// A transformer block of width `d` with `heads` heads and a 2d-wide MLP.
    pub fn block(&mut self, d: usize, heads: usize) -> Block {
        Block {
            norm1: self.norm(d),
            qkv: self.linear(d, 3 * d),
            proj: self.linear(d, d),
            norm2: self.norm(d),
            fc1: self.linear(d, 2 * d),
            fc2: self.linear(2 * d, d),
            heads,
        }
    }
}

/// SiLU, x * sigmoid(x).
pub fn silu<const D: usize>(x: Tensor<D>) -> Tensor<D> {
    x.clone() * sigmoid(x)
}

/// Numerically stable softplus, max(x, 0) + ln(1 + exp(-|x|)).
pub fn softplus<const D: usize>(x: Tensor<D>) -> Tensor<D> {
    x.clone().clamp_min(0.0) + x.abs().neg().exp().log1p()
}

/// Layer norm over the last axis.
#[derive(Module, Debug)]
pub struct Norm {
    /// Gain.
    pub gamma: Param<Tensor<1>>,
    /// Bias.
    pub beta: Param<Tensor<1>>,
}

impl Norm {
    /// Normalises each row of `x` `[rows, d]`.
    pub fn forward(&self, x: Tensor<2>) -> Tensor<2> {
        let mean = x.clone().mean_dim(1);
        let xc = x - mean;
        let var = xc.clone().square().mean_dim(1);
        let xn = xc / (var + LN_EPS).sqrt();
        xn * self.gamma.val().unsqueeze::<2>() + self.beta.val().unsqueeze::<2>()
    }
}

/// Pre-norm transformer block: x + MHA(LN(x)), then x + MLP(LN(x)) with SiLU.
#[derive(Module, Debug)]
pub struct Block {
    /// Norm before attention.
    pub norm1: Norm,
    /// Joint query/key/value projection `[d, 3d]`.
    pub qkv: Linear,
    /// Output projection.
    pub proj: Linear,
    /// Norm before the MLP.
    pub norm2: Norm,
    /// MLP in.
    pub fc1: Linear,
    /// MLP out.
    pub fc2: Linear,
    /// Attention heads.
    pub heads: usize,
}

impl Block {
    /// Applies the block to tokens `[T, d]`.
    pub fn forward(&self, x: Tensor<2>) -> Tensor<2> {
        self.forward_masked(x, None)
    }

    /// Applies the block to tokens `[T, d]` whose attention scores get the additive `mask`
    /// `[T, T]` (a large negative value keeps a token from attending to another: several
    /// independent sequences side by side).
    pub fn forward_masked(&self, x: Tensor<2>, mask: Option<Tensor<2>>) -> Tensor<2> {
        let [t, d] = x.dims();
        let h = self.heads;
        let hd = d / h;
        let qkv = self.qkv.forward(self.norm1.forward(x.clone()));
        let split = |i: usize| {
            qkv.clone()
                .narrow(1, i * d, d)
                .reshape([t, h, hd])
                .swap_dims(0, 1)
        };
        let (q, k, v) = (split(0), split(1), split(2));
        let mut scores = q.matmul(k.swap_dims(1, 2)) / (hd as f32).sqrt();
        if let Some(m) = mask {
            scores = scores + m.unsqueeze::<3>();
        }
        let att = softmax(scores, 2).matmul(v);
        let att = att.swap_dims(0, 1).reshape([t, d]);
        let x = x + self.proj.forward(att);
        let m = self
            .fc2
            .forward(silu(self.fc1.forward(self.norm2.forward(x.clone()))));
        x + m
    }
}
