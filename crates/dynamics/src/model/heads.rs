//! The bounded residual heads (Eq. 15-17): raw outputs to dx, d_alpha, d_log_scale, d_rot,
//! d_sh and the shading gain.

use burn::module::Module;
use burn::tensor::Tensor;

use super::layers::softplus;
use crate::config::DynamicsConfig;

/// Raw head outputs per Gaussian: dx (3), d_alpha (1), d_log_scale (3), d_rot (4), d_sh (3),
/// rho (1).
pub const RAW_DIM: usize = 15;

/// The residuals of one frame, burn tensors of `N` rows (so a trainer can backpropagate a
/// surrogate loss `sum(grad * output)` built from the rasterizer's gradients).
#[derive(Clone, Debug)]
pub struct DynamicsOutputs {
    /// Canonical position residual lambda_x tanh(.) `[N, 3]`, metres.
    pub dx: Tensor<2>,
    /// Opacity-logit residual `[N, 1]`.
    pub d_opacity: Tensor<2>,
    /// Log-scale residual `[N, 3]`.
    pub d_log_scale: Tensor<2>,
    /// Quaternion (wxyz) residual `[N, 4]`, added before normalisation.
    pub d_rot: Tensor<2>,
    /// SH DC residual lambda_SH tanh(.) `[N, 3]`.
    pub d_sh: Tensor<2>,
    /// Shading gain g in [g_min, 1] `[N, 1]`.
    pub gain: Tensor<2>,
    /// Raw shadow response rho `[N, 1]`.
    pub rho: Tensor<2>,
}

/// The bounds of the heads (copied from [`DynamicsConfig`]; constants of the module).
#[derive(Module, Debug)]
pub struct Bounds {
    /// Position bound, metres.
    pub lambda_x: f32,
    /// Opacity-logit bound.
    pub lambda_opacity: f32,
    /// Log-scale bound.
    pub lambda_scale: f32,
    /// Quaternion component bound.
    pub lambda_rot: f32,
    /// SH DC bound.
    pub lambda_sh: f32,
    /// Skinning-logit bound.
    pub lambda_w: f32,
    /// Shadow strength scale.
    pub lambda_shade: f32,
    /// Shadow response offset.
    pub b_sh: f32,
    /// Lowest gain.
    pub g_min: f32,
}

impl Bounds {
    /// The bounds of `cfg`.
    pub fn from_config(cfg: &DynamicsConfig) -> Self {
        Bounds {
            lambda_x: cfg.lambda_x,
            lambda_opacity: cfg.lambda_opacity,
            lambda_scale: cfg.lambda_scale,
            lambda_rot: cfg.lambda_rot,
            lambda_sh: cfg.lambda_sh,
            lambda_w: cfg.lambda_w,
            lambda_shade: cfg.lambda_shade,
            b_sh: cfg.b_sh,
            g_min: cfg.g_min,
        }
    }

    /// softplus(-b_sh): the shadow strength of rho = 0, subtracted so an untrained head
    /// (rho = 0) gives a gain of exactly 1.
    pub fn d0(&self) -> f32 {
        let x = -self.b_sh;
        x.max(0.0) + (-x.abs()).exp().ln_1p()
    }

    /// Maps raw outputs `[N, RAW_DIM]` to the bounded residuals.
    ///
    /// Shading (Eq. 17, normalised at rho = 0): d = softplus(rho - b_sh) - softplus(-b_sh),
    /// g = clamp(exp(-lambda_shade d), g_min, 1). The upper clamp is written
    /// `e - detach(relu(e - 1))`: the value is min(e, 1), the gradient passes straight through.
    /// With an ordinary clamp, a few steps in which the image asks for brighter garment pixels
    /// push e above 1, where the gain's gradient is zero for good: trained on the synthetic set
    /// the gain stayed at exactly 1 everywhere (BENCHMARKS.md "Dynamic module").
    pub fn apply(&self, raw: Tensor<2>) -> DynamicsOutputs {
        let col = |a: usize, n: usize| raw.clone().narrow(1, a, n);
        let rho = col(14, 1);
        let d = softplus(rho.clone() - self.b_sh) - self.d0();
        let e = (d * (-self.lambda_shade)).exp();
        let e = e.clone() - (e - 1.0).clamp_min(0.0).detach();
        let gain = (e - self.g_min).clamp_min(0.0) + self.g_min;
        DynamicsOutputs {
            dx: col(0, 3).tanh() * self.lambda_x,
            d_opacity: col(3, 1).tanh() * self.lambda_opacity,
            d_log_scale: col(4, 3).tanh() * self.lambda_scale,
            d_rot: col(7, 4).tanh() * self.lambda_rot,
            d_sh: col(11, 3).tanh() * self.lambda_sh,
            gain,
            rho,
        }
    }
}
