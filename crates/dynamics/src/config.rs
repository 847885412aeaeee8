//! The module's hyper-parameters: sizes (the architecture) and the residual bounds.

use serde::{Deserialize, Serialize};

/// Hyper-parameters of the Garment Dynamic Module.
///
/// The size fields fix the architecture (a checkpoint only loads into the same sizes); the
/// `lambda_*`, `b_sh` and `g_min` fields are the bounds of Eq. 15-17 and only change how the
/// raw head outputs are mapped.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct DynamicsConfig {
    /// Motion window length T (odd; frames t - T/2 ..= t + T/2).
    pub window: usize,
    /// Width of the motion encoder and fusion transformer tokens.
    pub d_model: usize,
    /// Attention heads (divides `d_model`).
    pub heads: usize,
    /// Transformer blocks of the temporal motion encoder E_mot.
    pub motion_layers: usize,
    /// Transformer blocks fusing the condition tokens (motion, semantic, image).
    pub fusion_layers: usize,
    /// Width of the per-Gaussian MLP.
    pub hidden: usize,
    /// Size of the per-Gaussian learned local feature z_i.
    pub z_dim: usize,
    /// Size of the source-image feature f_img (e.g. DINOv2-S: 384).
    pub img_dim: usize,
    /// Width of the skinning adapter F_skin.
    pub skin_hidden: usize,
    /// Bound of the canonical position residual, metres (Eq. 15).
    pub lambda_x: f32,
    /// Bound of the opacity-logit residual.
    pub lambda_opacity: f32,
    /// Bound of the log-scale residual.
    pub lambda_scale: f32,
    /// Bound of each quaternion component residual.
    pub lambda_rot: f32,
    /// Bound of the SH DC residual (Eq. 16).
    pub lambda_sh: f32,
    /// Bound of the skinning-logit change (Eq. 14).
    pub lambda_w: f32,
    /// Shadow strength scale lambda_sh of Eq. 17 (named `lambda_shade` to tell it from
    /// `lambda_sh`).
    pub lambda_shade: f32,
    /// Shadow response offset b_sh (Eq. 17).
    pub b_sh: f32,
    /// Lowest shading gain g_min (Eq. 17).
    pub g_min: f32,
    /// The epsilon of log(w_hat + eps) (Eq. 14).
    pub skin_eps: f32,
}

impl Default for DynamicsConfig {
    fn default() -> Self {
        DynamicsConfig {
            window: 9,
            d_model: 64,
            heads: 4,
            motion_layers: 2,
            fusion_layers: 1,
            hidden: 64,
            z_dim: 16,
            img_dim: 384,
            skin_hidden: 64,
            lambda_x: 0.05,
            lambda_opacity: 1.0,
            lambda_scale: 0.3,
            lambda_rot: 0.1,
            lambda_sh: 0.2,
            lambda_w: 1.0,
            lambda_shade: 1.0,
            b_sh: 1.0,
            g_min: 0.5,
            skin_eps: 1e-6,
        }
    }
}

impl DynamicsConfig {
    /// Errors when sizes or bounds are unusable.
    pub fn validate(&self) -> crate::Result<()> {
        let bad = |m: String| Err(crate::DynamicsError::Invalid(m));
        if self.window == 0 || self.window.is_multiple_of(2) {
            return bad(format!(
                "motion window must be odd and positive, got {}",
                self.window
            ));
        }
        if self.heads == 0 || self.d_model == 0 || !self.d_model.is_multiple_of(self.heads) {
            return bad(format!(
                "d_model {} must be a positive multiple of heads {}",
                self.d_model, self.heads
            ));
        }
        if self.hidden == 0 || self.skin_hidden == 0 {
            return bad("hidden widths must be positive".into());
        }
        let bounds = [
            ("lambda_x", self.lambda_x),
            ("lambda_opacity", self.lambda_opacity),
            ("lambda_scale", self.lambda_scale),
            ("lambda_rot", self.lambda_rot),
            ("lambda_sh", self.lambda_sh),
            ("lambda_w", self.lambda_w),
            ("lambda_shade", self.lambda_shade),
            ("skin_eps", self.skin_eps),
        ];
        for (name, v) in bounds {
            if !(v.is_finite() && v >= 0.0) {
                return bad(format!("{name} must be finite and >= 0, got {v}"));
            }
        }
        if !self.b_sh.is_finite() {
            return bad(format!("b_sh must be finite, got {}", self.b_sh));
        }
        if !(self.g_min > 0.0 && self.g_min <= 1.0) {
            return bad(format!("g_min must be in (0, 1], got {}", self.g_min));
        }
        Ok(())
    }

    /// The configurable architecture-defining fields as `name=value` pairs; a checkpoint must
    /// match these and the feature sizes (`features::feature_sizes`).
    pub fn architecture(&self) -> Vec<(&'static str, usize)> {
        vec![
            ("window", self.window),
            ("d_model", self.d_model),
            ("heads", self.heads),
            ("motion_layers", self.motion_layers),
            ("fusion_layers", self.fusion_layers),
            ("hidden", self.hidden),
            ("z_dim", self.z_dim),
            ("img_dim", self.img_dim),
            ("skin_hidden", self.skin_hidden),
        ]
    }
}
