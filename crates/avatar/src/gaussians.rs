//! Anchored Gaussians (Eq. 1 and 5): each has a canonical anchor q_i on the body surface (face
//! and barycentrics), an offset dx_i, rotation, scale, opacity, SH colour and skinning weights,
//! stored as structure-of-arrays.

use body::kinematics::Rigid;
use body::surface::SurfacePoint;
use body::SkinWeights;
use glam::{Mat3, Quat, Vec3};
use rayon::prelude::*;
use render::GaussianCloud;

use crate::canonical::CanonicalBody;
use crate::error::{AvatarError, Result};

/// SH DC basis constant: colour = C0 * dc + 0.5 (the rasterizer's).
pub use render::SH_C0;

/// A set of anchored canonical Gaussians.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct AvatarGaussians {
    /// Anchor face on the body model's faces.
    pub anchor_face: Vec<u32>,
    /// Anchor barycentrics on that face.
    pub anchor_bary: Vec<[f32; 3]>,
    /// Canonical offset dx_i from the anchor (metres, canonical frame).
    pub offsets: Vec<[f32; 3]>,
    /// Canonical rotations, quaternion wxyz.
    pub quats: Vec<[f32; 4]>,
    /// Per-axis log standard deviations.
    pub log_scales: Vec<[f32; 3]>,
    /// Opacity logits.
    pub logit_opacities: Vec<f32>,
    /// SH coefficients `[N * (deg+1)^2 * 3]` (INRIA layout).
    pub sh: Vec<f32>,
    /// SH degree 0-3.
    pub sh_degree: u32,
    /// Skinning weights (CSR, one row per Gaussian).
    pub skin: SkinWeights,
    /// Learned per-Gaussian feature z_i `[N * feature_dim]` (empty until learned).
    pub features: Vec<f32>,
    /// Length of each z_i (0: no features yet).
    pub feature_dim: usize,
}

/// Colour `[0,1]` to the SH DC coefficient.
pub fn rgb_to_dc(c: f32) -> f32 {
    (c - 0.5) / SH_C0
}

/// SH DC coefficient to colour (clamped at 0).
pub fn dc_to_rgb(dc: f32) -> f32 {
    (SH_C0 * dc + 0.5).max(0.0)
}

impl AvatarGaussians {
    /// Number of Gaussians.
    pub fn len(&self) -> usize {
        self.anchor_face.len()
    }

    /// True when empty.
    pub fn is_empty(&self) -> bool {
        self.anchor_face.is_empty()
    }

    /// SH coefficients per channel.
    pub fn sh_k(&self) -> usize {
        ((self.sh_degree + 1) * (self.sh_degree + 1)) as usize
    }

    /// The anchor of Gaussian `i`.
    pub fn anchor(&self, i: usize) -> SurfacePoint {
        SurfacePoint {
            face: self.anchor_face[i],
            bary: self.anchor_bary[i],
        }
    }

    /// The base (DC) colour of Gaussian `i`.
    pub fn base_colour(&self, i: usize) -> [f32; 3] {
        let k3 = self.sh_k() * 3;
        let s = &self.sh[i * k3..i * k3 + 3];
        [dc_to_rgb(s[0]), dc_to_rgb(s[1]), dc_to_rgb(s[2])]
    }

    /// Sets the DC colour of Gaussian `i` (higher SH bands untouched).
    pub fn set_base_colour(&mut self, i: usize, c: [f32; 3]) {
        let k3 = self.sh_k() * 3;
        for (j, v) in c.iter().enumerate() {
            self.sh[i * k3 + j] = rgb_to_dc(*v);
        }
    }

    /// Checks lengths, SH degree, finiteness and skin rows; the message names the bad array.
    pub fn validate(&self) -> std::result::Result<(), String> {
        let n = self.len();
        if self.sh_degree > 3 {
            return Err(format!("SH degree {} (expected 0..=3)", self.sh_degree));
        }
        let lens = [
            ("anchor_bary", self.anchor_bary.len(), n),
            ("offsets", self.offsets.len(), n),
            ("quats", self.quats.len(), n),
            ("log_scales", self.log_scales.len(), n),
            ("logit_opacities", self.logit_opacities.len(), n),
            ("sh", self.sh.len(), n * self.sh_k() * 3),
            ("skin rows", self.skin.num_points(), n),
            ("features", self.features.len(), n * self.feature_dim),
        ];
        for (name, got, want) in lens {
            if got != want {
                return Err(format!("{name} has {got} values, expected {want}"));
            }
        }
        fn finite(name: &str, v: &mut dyn Iterator<Item = f32>) -> std::result::Result<(), String> {
            match common::files::non_finite(v) {
                Some(nf) => Err(format!(
                    "{name} holds {} NaN or infinite values (the first at value {})",
                    nf.count, nf.first
                )),
                None => Ok(()),
            }
        }
        finite(
            "anchor_bary",
            &mut self.anchor_bary.iter().flatten().copied(),
        )?;
        finite("offsets", &mut self.offsets.iter().flatten().copied())?;
        finite("quats", &mut self.quats.iter().flatten().copied())?;
        finite("log_scales", &mut self.log_scales.iter().flatten().copied())?;
        finite("logit_opacities", &mut self.logit_opacities.iter().copied())?;
        finite("sh", &mut self.sh.iter().copied())?;
        finite("skin weights", &mut self.skin.weights.iter().copied())?;
        finite("features", &mut self.features.iter().copied())?;
        if self.skin.offsets.first() != Some(&0)
            || self.skin.offsets.windows(2).any(|w| w[1] < w[0])
            || self.skin.offsets.last().map(|&o| o as usize) != Some(self.skin.joints.len())
            || self.skin.joints.len() != self.skin.weights.len()
        {
            return Err("skin weights: malformed CSR offsets".into());
        }
        if self
            .quats
            .iter()
            .any(|q| q.iter().map(|x| x * x).sum::<f32>() < 1e-12)
        {
            return Err("quats: a zero quaternion".into());
        }
        Ok(())
    }

    /// The Gaussians at `idx`, in that order.
    pub fn select(&self, idx: &[usize]) -> AvatarGaussians {
        let k3 = self.sh_k() * 3;
        let d = self.feature_dim;
        let mut skin = SkinWeights {
            offsets: vec![0],
            joints: Vec::new(),
            weights: Vec::new(),
        };
        for &i in idx {
            let (a, b) = (
                self.skin.offsets[i] as usize,
                self.skin.offsets[i + 1] as usize,
            );
            skin.joints.extend_from_slice(&self.skin.joints[a..b]);
            skin.weights.extend_from_slice(&self.skin.weights[a..b]);
            skin.offsets.push(skin.joints.len() as u32);
        }
        AvatarGaussians {
            anchor_face: idx.iter().map(|&i| self.anchor_face[i]).collect(),
            anchor_bary: idx.iter().map(|&i| self.anchor_bary[i]).collect(),
            offsets: idx.iter().map(|&i| self.offsets[i]).collect(),
            quats: idx.iter().map(|&i| self.quats[i]).collect(),
            log_scales: idx.iter().map(|&i| self.log_scales[i]).collect(),
            logit_opacities: idx.iter().map(|&i| self.logit_opacities[i]).collect(),
            sh: idx
                .iter()
                .flat_map(|&i| self.sh[i * k3..(i + 1) * k3].iter().copied())
                .collect(),
            sh_degree: self.sh_degree,
            skin,
            features: idx
                .iter()
                .flat_map(|&i| self.features[i * d..(i + 1) * d].iter().copied())
                .collect(),
            feature_dim: d,
        }
    }

    /// Canonical anchor positions q_i on `body`.
    pub fn anchors(&self, body: &CanonicalBody) -> Vec<[f32; 3]> {
        (0..self.len())
            .into_par_iter()
            .with_min_len(2048)
            .map(|i| body.position(&self.anchor(i)))
            .collect()
    }

    /// Canonical centres x_i = q_i + dx_i on `body`.
    pub fn canonical_means(&self, body: &CanonicalBody) -> Vec<[f32; 3]> {
        let mut m = self.anchors(body);
        for (p, d) in m.iter_mut().zip(&self.offsets) {
            for c in 0..3 {
                p[c] += d[c];
            }
        }
        m
    }

    /// The canonical Gaussians as a renderable cloud.
    pub fn canonical_cloud(&self, body: &CanonicalBody) -> GaussianCloud {
        GaussianCloud {
            means: self.canonical_means(body),
            quats: self.quats.clone(),
            log_scales: self.log_scales.clone(),
            logit_opacities: self.logit_opacities.clone(),
            sh: self.sh.clone(),
            sh_degree: self.sh_degree,
        }
    }

    /// The Gaussians moved by `transforms` (canonical to a pose, see
    /// [`CanonicalBody::transforms_to`]): centres by LBS, rotations by the orthonormalised
    /// blended frame. Also returns each Gaussian's posing rotation.
    pub fn posed_cloud(
        &self,
        body: &CanonicalBody,
        transforms: &[Rigid],
    ) -> Result<(GaussianCloud, Vec<Mat3>)> {
        let canon = self.canonical_means(body);
        let n = self.len();
        let mut means = vec![[0.0f32; 3]; n];
        let mut frames = vec![[0.0f32; 9]; n];
        body::lbs::skin_points_and_frames(transforms, &canon, &self.skin, &mut means, &mut frames)
            .map_err(AvatarError::from)?;
        let rots: Vec<Mat3> = frames
            .par_iter()
            .with_min_len(2048)
            .map(orthonormal)
            .collect();
        let quats = self
            .quats
            .par_iter()
            .zip(&rots)
            .with_min_len(2048)
            .map(|(q, r)| {
                let q0 = Quat::from_xyzw(q[1], q[2], q[3], q[0]).normalize();
                let qq = (Quat::from_mat3(r) * q0).normalize();
                [qq.w, qq.x, qq.y, qq.z]
            })
            .collect();
        Ok((
            GaussianCloud {
                means,
                quats,
                log_scales: self.log_scales.clone(),
                logit_opacities: self.logit_opacities.clone(),
                sh: self.sh.clone(),
                sh_degree: self.sh_degree,
            },
            rots,
        ))
    }

    /// Appends all Gaussians of `other` (same SH degree and feature size).
    pub fn extend(&mut self, other: &AvatarGaussians) -> Result<()> {
        if self.is_empty() && self.sh.is_empty() {
            self.sh_degree = other.sh_degree;
            self.feature_dim = other.feature_dim;
        }
        if other.sh_degree != self.sh_degree || other.feature_dim != self.feature_dim {
            return Err(AvatarError::Invalid(format!(
                "extend: SH degree {} / feature size {} vs {} / {}",
                other.sh_degree, other.feature_dim, self.sh_degree, self.feature_dim
            )));
        }
        let base = self.skin.joints.len() as u32;
        if self.skin.offsets.is_empty() {
            self.skin.offsets.push(0);
        }
        self.anchor_face.extend_from_slice(&other.anchor_face);
        self.anchor_bary.extend_from_slice(&other.anchor_bary);
        self.offsets.extend_from_slice(&other.offsets);
        self.quats.extend_from_slice(&other.quats);
        self.log_scales.extend_from_slice(&other.log_scales);
        self.logit_opacities
            .extend_from_slice(&other.logit_opacities);
        self.sh.extend_from_slice(&other.sh);
        self.features.extend_from_slice(&other.features);
        self.skin.joints.extend_from_slice(&other.skin.joints);
        self.skin.weights.extend_from_slice(&other.skin.weights);
        self.skin
            .offsets
            .extend(other.skin.offsets.iter().skip(1).map(|o| o + base));
        Ok(())
    }
}

/// The orthonormal rotation nearest in spirit to a blended 3x3 LBS frame (row-major): its first
/// column normalised, the second made orthogonal to it, the third their cross product.
pub fn orthonormal(f: &[f32; 9]) -> Mat3 {
    let m = Mat3::from_cols_array(f).transpose();
    let x = m.x_axis.normalize_or_zero();
    let y = (m.y_axis - x * x.dot(m.y_axis)).normalize_or_zero();
    if x == Vec3::ZERO || y == Vec3::ZERO {
        return Mat3::IDENTITY;
    }
    Mat3::from_cols(x, y, x.cross(y))
}
