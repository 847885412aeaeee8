//! Structure-of-arrays Gaussian cloud in the INRIA 3DGS parameter layout.

use crate::error::{RenderError, Result};

/// Number of SH coefficients per channel for a degree: `(deg + 1)^2`.
pub fn sh_coeffs(degree: u32) -> usize {
    ((degree + 1) * (degree + 1)) as usize
}

/// A set of 3D Gaussians with raw (unactivated) parameters.
///
/// Quaternions are wxyz (normalised when used), scales are natural logs, opacities are logits,
/// and `sh` holds `[N, (sh_degree+1)^2, 3]` coefficients flattened row-major.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct GaussianCloud {
    /// Centres in world space (metres).
    pub means: Vec<[f32; 3]>,
    /// Rotations as quaternions w, x, y, z (need not be normalised).
    pub quats: Vec<[f32; 4]>,
    /// Per-axis log standard deviations.
    pub log_scales: Vec<[f32; 3]>,
    /// Opacity logits (opacity = sigmoid).
    pub logit_opacities: Vec<f32>,
    /// SH coefficients `[N * K * 3]`, K = (sh_degree+1)^2; colour = max(SH(dir) + 0.5, 0).
    pub sh: Vec<f32>,
    /// SH degree, 0 to 3.
    pub sh_degree: u32,
}

impl GaussianCloud {
    /// An empty cloud of the given SH degree.
    pub fn new(sh_degree: u32) -> Self {
        GaussianCloud {
            sh_degree,
            ..Default::default()
        }
    }

    /// Appends every Gaussian of `other` (taking its SH degree; both must share it when this
    /// cloud is not empty).
    pub fn append(&mut self, other: &GaussianCloud) {
        self.sh_degree = other.sh_degree;
        self.means.extend_from_slice(&other.means);
        self.quats.extend_from_slice(&other.quats);
        self.log_scales.extend_from_slice(&other.log_scales);
        self.logit_opacities
            .extend_from_slice(&other.logit_opacities);
        self.sh.extend_from_slice(&other.sh);
    }

    /// The Gaussians `idx` of this cloud, in that order.
    pub fn subset(&self, idx: &[usize]) -> GaussianCloud {
        let k3 = self.sh_k() * 3;
        GaussianCloud {
            means: idx.iter().map(|&i| self.means[i]).collect(),
            quats: idx.iter().map(|&i| self.quats[i]).collect(),
            log_scales: idx.iter().map(|&i| self.log_scales[i]).collect(),
            logit_opacities: idx.iter().map(|&i| self.logit_opacities[i]).collect(),
            sh: idx
                .iter()
                .flat_map(|&i| self.sh[i * k3..(i + 1) * k3].iter().copied())
                .collect(),
            sh_degree: self.sh_degree,
        }
    }

    /// Number of Gaussians.
    pub fn len(&self) -> usize {
        self.means.len()
    }

    /// True when the cloud holds no Gaussian.
    pub fn is_empty(&self) -> bool {
        self.means.is_empty()
    }

    /// SH coefficients per channel, `(sh_degree+1)^2`.
    pub fn sh_k(&self) -> usize {
        sh_coeffs(self.sh_degree)
    }

    /// Appends one Gaussian; `sh` must hold `K * 3` values (coefficient-major, RGB inner).
    pub fn push(
        &mut self,
        mean: [f32; 3],
        quat: [f32; 4],
        log_scale: [f32; 3],
        logit_opacity: f32,
        sh: &[f32],
    ) -> Result<()> {
        let k3 = self.sh_k() * 3;
        if sh.len() != k3 {
            return Err(RenderError::len("GaussianCloud::push sh", k3, sh.len()));
        }
        self.means.push(mean);
        self.quats.push(quat);
        self.log_scales.push(log_scale);
        self.logit_opacities.push(logit_opacity);
        self.sh.extend_from_slice(sh);
        Ok(())
    }

    /// Checks that all arrays agree in length and the SH degree is 0 to 3.
    pub fn validate(&self) -> Result<()> {
        if self.sh_degree > 3 {
            return Err(RenderError::Invalid(format!(
                "GaussianCloud.sh_degree: expected 0..=3, got {}",
                self.sh_degree
            )));
        }
        self.validate_geometry()?;
        let n = self.means.len();
        let k3 = self.sh_k() * 3;
        if self.sh.len() != n * k3 {
            return Err(RenderError::len(
                "GaussianCloud.sh (N*K*3)",
                n * k3,
                self.sh.len(),
            ));
        }
        Ok(())
    }

    /// Checks that the geometry arrays (means, quats, log-scales, opacities) agree in length.
    pub fn validate_geometry(&self) -> Result<()> {
        let n = self.means.len();
        for (name, len) in [
            ("GaussianCloud.quats", self.quats.len()),
            ("GaussianCloud.log_scales", self.log_scales.len()),
            ("GaussianCloud.logit_opacities", self.logit_opacities.len()),
        ] {
            if len != n {
                return Err(RenderError::len(name, n, len));
            }
        }
        Ok(())
    }
}

/// Logistic sigmoid.
pub fn sigmoid(x: f32) -> f32 {
    1.0 / (1.0 + (-x).exp())
}

/// Inverse of [`sigmoid`] for `p` in (0, 1).
pub fn logit(p: f32) -> f32 {
    (p / (1.0 - p)).ln()
}
