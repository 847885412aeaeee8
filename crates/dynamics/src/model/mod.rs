//! The learned module in burn: temporal motion encoder E_mot, semantic and image condition
//! tokens, the fusion transformer, the FiLM-modulated per-Gaussian MLP with its bounded heads
//! (Eq. 11-17) and the skinning adapter F_skin (Eq. 14).

pub mod heads;
pub mod layers;

use burn::module::{Module, Param};
use burn::nn::Linear;
use burn::tensor::activation::softmax;
use burn::tensor::{Device, Tensor};

use crate::config::DynamicsConfig;
use crate::features::{ASSET_DIM, MOTION_DIM, SEMANTIC_DIM, SKIN_DIM, TOP_K};
pub use heads::{Bounds, DynamicsOutputs, RAW_DIM};
use layers::{silu, Block, Init, Norm};

/// Std of the learned positional and token-type embeddings.
const EMBED_STD: f32 = 0.02;

/// The Garment Dynamic Module (paper Sec. 3.3) as a burn module.
///
/// Per frame the condition tokens (T motion tokens, one semantic, one image and a learned
/// summary token) are fused ONCE into a condition vector c_t; per Gaussian a small MLP on
/// [g_i, z_i] is modulated by c_t (FiLM), so a frame over ~15K Gaussians stays cheap. The last
/// layers start at zero: an untrained module predicts no residual and unit shading gain, and the
/// skinning adapter returns the input weights.
#[derive(Module, Debug)]
pub struct GarmentDynamics {
    /// Motion token embedding `[MOTION_DIM, d]`.
    pub motion_embed: Linear,
    /// Learned temporal positions `[T, d]`.
    pub motion_pos: Param<Tensor<2>>,
    /// E_mot blocks.
    pub motion_blocks: Vec<Block>,
    /// Semantic embedding (multi-hot -> token).
    pub sem_embed: Linear,
    /// Image feature projection (f_img -> token).
    pub img_embed: Linear,
    /// Summary token and token-type embeddings of the fusion: rows summary, semantic, image.
    pub fusion_tokens: Param<Tensor<2>>,
    /// Fusion blocks over [summary, motion tokens, semantic, image].
    pub fusion_blocks: Vec<Block>,
    /// Norm of the fused summary token (the condition vector c_t).
    pub fusion_norm: Norm,
    /// FiLM parameters (gamma1, beta1, gamma2, beta2) from c_t.
    pub film: Linear,
    /// Per-Gaussian input layer on [g_i, z_i] (time independent; cacheable per asset).
    pub gauss_in: Linear,
    /// Per-Gaussian hidden layer.
    pub gauss_mid: Linear,
    /// Residual heads (zero-initialised), RAW_DIM outputs.
    pub gauss_head: Linear,
    /// F_skin layer 1.
    pub skin_in: Linear,
    /// F_skin layer 2.
    pub skin_mid: Linear,
    /// F_skin output, TOP_K logit changes (zero-initialised).
    pub skin_out: Linear,
    /// The bounds of the heads.
    pub bounds: Bounds,
}

impl GarmentDynamics {
    /// A module of `cfg`'s sizes with weights drawn from `seed` on `device` (an autodiff device
    /// to train it). Deterministic: the same seed gives the same weights everywhere.
    pub fn new(cfg: &DynamicsConfig, seed: u64, device: &Device) -> crate::Result<Self> {
        cfg.validate()?;
        let d = cfg.d_model;
        let mut init = Init::new(seed, device);
        Ok(GarmentDynamics {
            motion_embed: init.linear(MOTION_DIM, d),
            motion_pos: init.normal(cfg.window, d, EMBED_STD),
            motion_blocks: (0..cfg.motion_layers)
                .map(|_| init.block(d, cfg.heads))
                .collect(),
            sem_embed: init.linear(SEMANTIC_DIM, d),
            img_embed: init.linear(cfg.img_dim, d),
            fusion_tokens: init.normal(3, d, EMBED_STD),
            fusion_blocks: (0..cfg.fusion_layers)
                .map(|_| init.block(d, cfg.heads))
                .collect(),
            fusion_norm: init.norm(d),
            film: init.linear(d, 4 * cfg.hidden),
            gauss_in: init.linear(ASSET_DIM + cfg.z_dim, cfg.hidden),
            gauss_mid: init.linear(cfg.hidden, cfg.hidden),
            gauss_head: init.linear_zero(cfg.hidden, RAW_DIM),
            skin_in: init.linear(SKIN_DIM, cfg.skin_hidden),
            skin_mid: init.linear(cfg.skin_hidden, cfg.skin_hidden),
            skin_out: init.linear_zero(cfg.skin_hidden, TOP_K),
            bounds: Bounds::from_config(cfg),
        })
    }

    /// The encoded motion tokens f_mot `[T, d]` of a window `[T, MOTION_DIM]`.
    pub fn encode_motion(&self, motion: Tensor<2>) -> Tensor<2> {
        let mut x = self.motion_embed.forward(motion) + self.motion_pos.val();
        for b in &self.motion_blocks {
            x = b.forward(x);
        }
        x
    }

    /// The condition vector c_t `[1, d]`: the fused summary token of [summary, f_mot (T),
    /// f_sem, f_img]. `sem` is the multi-hot code `[1, SEMANTIC_DIM]`, `img` the image
    /// feature `[1, img_dim]` (zeros when `None`).
    pub fn condition(
        &self,
        motion: Tensor<2>,
        sem: Tensor<2>,
        img: Option<Tensor<2>>,
    ) -> Tensor<2> {
        let device = motion.device();
        let f_mot = self.encode_motion(motion);
        let types = self.fusion_tokens.val();
        let img_dim = self.img_embed.weight.dims()[0];
        let img = img.unwrap_or_else(|| Tensor::zeros([1, img_dim], &device));
        let f_sem = self.sem_embed.forward(sem) + types.clone().narrow(0, 1, 1);
        let f_img = self.img_embed.forward(img) + types.clone().narrow(0, 2, 1);
        let mut x = Tensor::cat(vec![types.narrow(0, 0, 1), f_mot, f_sem, f_img], 0);
        for b in &self.fusion_blocks {
            x = b.forward(x);
        }
        self.fusion_norm.forward(x.narrow(0, 0, 1))
    }

    /// The condition vectors `[F, d]` of several motion windows (each `[T, MOTION_DIM]`)
    /// with one semantic code and image feature, as [`GarmentDynamics::condition`] of each:
    /// the windows go through the encoder and the fusion side by side in one graph, each
    /// attending only to its own tokens (one pass of burn's operations for all of them).
    pub fn conditions(
        &self,
        motions: Vec<Tensor<2>>,
        sem: Tensor<2>,
        img: Option<Tensor<2>>,
    ) -> Tensor<2> {
        let frames = motions.len();
        if frames == 1 {
            let m = motions.into_iter().next().expect("one window");
            return self.condition(m, sem, img);
        }
        let device = sem.device();
        let t = self.motion_pos.dims()[0];
        let mut x = self.motion_embed.forward(Tensor::cat(motions, 0))
            + self.motion_pos.val().repeat_dim(0, frames);
        let own = |len: usize| block_mask(frames, len, &device);
        let motion_mask = own(t);
        for b in &self.motion_blocks {
            x = b.forward_masked(x, Some(motion_mask.clone()));
        }
        let types = self.fusion_tokens.val();
        let img_dim = self.img_embed.weight.dims()[0];
        let img = img.unwrap_or_else(|| Tensor::zeros([1, img_dim], &device));
        let f_sem = self.sem_embed.forward(sem) + types.clone().narrow(0, 1, 1);
        let f_img = self.img_embed.forward(img) + types.clone().narrow(0, 2, 1);
        let summary = types.narrow(0, 0, 1);
        let mut tokens = Vec::with_capacity(4 * frames);
        for f in 0..frames {
            tokens.push(summary.clone());
            tokens.push(x.clone().narrow(0, f * t, t));
            tokens.push(f_sem.clone());
            tokens.push(f_img.clone());
        }
        let mut y = Tensor::cat(tokens, 0);
        let fusion_mask = own(t + 3);
        for b in &self.fusion_blocks {
            y = b.forward_masked(y, Some(fusion_mask.clone()));
        }
        let summaries = (0..frames)
            .map(|f| y.clone().narrow(0, f * (t + 3), 1))
            .collect();
        self.fusion_norm.forward(Tensor::cat(summaries, 0))
    }

    /// The time-independent first layer of the per-Gaussian MLP, `[N, hidden]`, on the asset
    /// features `[N, ASSET_DIM]` and local features z `[N, z_dim]`.
    pub fn gaussian_base(&self, asset: Tensor<2>, z: Tensor<2>) -> Tensor<2> {
        self.gauss_in.forward(Tensor::cat(vec![asset, z], 1))
    }

    /// The raw head outputs `[N, RAW_DIM]` from the cached base `[N, hidden]` and c_t.
    pub fn raw_from_base(&self, base: Tensor<2>, cond: Tensor<2>) -> Tensor<2> {
        let hdim = base.dims()[1];
        let film = self.film.forward(cond);
        let part = |i: usize| film.clone().narrow(1, i * hdim, hdim);
        let a1 = silu(base * (part(0) + 1.0) + part(1));
        let h2 = self.gauss_mid.forward(a1);
        let a2 = silu(h2 * (part(2) + 1.0) + part(3));
        self.gauss_head.forward(a2)
    }

    /// Residuals of all garment Gaussians for one frame (Eq. 11-17).
    ///
    /// `asset`: g_i `[N, ASSET_DIM]` ([`crate::AssetFeatures::asset`]); `z`: learned local
    /// features `[N, z_dim]` (zeros when there are none); `motion`: the window
    /// `[T, MOTION_DIM]`; `sem`: the multi-hot code `[1, SEMANTIC_DIM]`; `img`: f_img
    /// `[1, img_dim]` or `None`.
    pub fn forward(
        &self,
        asset: Tensor<2>,
        z: Tensor<2>,
        motion: Tensor<2>,
        sem: Tensor<2>,
        img: Option<Tensor<2>>,
    ) -> DynamicsOutputs {
        let cond = self.condition(motion, sem, img);
        let raw = self.raw_from_base(self.gaussian_base(asset, z), cond);
        self.bounds.apply(raw)
    }

    /// As [`GarmentDynamics::forward`] from a base computed once by
    /// [`GarmentDynamics::gaussian_base`] (reuse it across the frames of one asset).
    pub fn forward_from_base(
        &self,
        base: Tensor<2>,
        motion: Tensor<2>,
        sem: Tensor<2>,
        img: Option<Tensor<2>>,
    ) -> DynamicsOutputs {
        let cond = self.condition(motion, sem, img);
        self.bounds.apply(self.raw_from_base(base, cond))
    }

    /// The skinning adapter F_skin (Eq. 14): adapted weights `[N, TOP_K]` over each Gaussian's
    /// top-K joints, softmax(log(w_hat + eps) + lambda_w tanh(F_skin(x, log s, w_hat, m))).
    ///
    /// `skin_in`: [`crate::AssetFeatures::skin_input`] `[N, SKIN_DIM]`; `log_w_hat`:
    /// [`crate::AssetFeatures::log_w_hat`] `[N, TOP_K]` (padded slots hold a large negative
    /// logit and come out exactly 0).
    pub fn skin_adapter(&self, skin_in: Tensor<2>, log_w_hat: Tensor<2>) -> Tensor<2> {
        softmax(log_w_hat + self.skin_logit_delta(skin_in), 1)
    }

    /// The bounded logit change lambda_w tanh(F_skin(...)) `[N, TOP_K]` of Eq. 14 (what the
    /// skinning regulariser penalises).
    pub fn skin_logit_delta(&self, skin_in: Tensor<2>) -> Tensor<2> {
        let h = silu(self.skin_in.forward(skin_in));
        let h = silu(self.skin_mid.forward(h));
        self.skin_out.forward(h).tanh() * self.bounds.lambda_w
    }
}

/// Additive attention mask of `frames` sequences of `len` tokens side by side: 0 within a
/// sequence, a value far below any score between them (its softmax weight is exactly 0).
fn block_mask(frames: usize, len: usize, device: &Device) -> Tensor<2> {
    let n = frames * len;
    let values = (0..n * n)
        .map(|k| {
            if k / n / len == k % n / len {
                0.0
            } else {
                -1e9
            }
        })
        .collect();
    Tensor::from_data(burn::tensor::TensorData::new(values, [n, n]), device)
}
