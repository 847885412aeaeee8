//! Per-garment-Gaussian features g_i (Sec. 3.3 "Dynamic conditioning") and the inputs of the
//! skinning adapter F_skin (Eq. 14).
//!
//! Positions are normalised to the body's canonical frame: relative to the Da-pose pelvis and
//! divided by the body height, so one checkpoint serves bodies of any size.
//!
//! The learned local feature z_i is *not* part of these features: it is a per-Gaussian latent
//! of one asset and cannot live in a checkpoint shared by all garments. It is an explicit,
//! optional input of [`crate::Dynamics::residual`] and [`crate::GarmentDynamics::forward`]
//! (zeros when absent).

use avatar::canonical::CanonicalBody;
use body::SkinWeights;

use crate::error::{DynamicsError, Result};

/// Skinning influences kept per Gaussian (the adapter works over these slots).
pub const TOP_K: usize = 8;
/// Octaves of the sin/cos positional encoding of the normalised position.
pub const POS_FREQS: usize = 4;
/// Number of body-part buckets of the dense skinning feature (the 22 SMPL-X body joints;
/// face joints fold into the head, finger joints into their wrist).
pub const NUM_BUCKETS: usize = 22;
/// Size of g_i: position (3), positional encoding (6 * POS_FREQS), log-scale (3), opacity (1),
/// SH DC (3), body-part weights (22), garment mask m_i (1).
pub const ASSET_DIM: usize = 3 + 6 * POS_FREQS + 3 + 1 + 3 + NUM_BUCKETS + 1;
/// Size of the F_skin input: position (3), positional encoding, log-scale (3), w_hat (TOP_K),
/// m_i (1), offsets from the TOP_K joints (3 * TOP_K).
pub const SKIN_DIM: usize = 3 + 6 * POS_FREQS + 3 + TOP_K + 1 + 3 * TOP_K;
/// Logit given to padded skinning slots (softmax makes them exactly 0).
pub const PAD_LOGIT: f32 = -1.0e4;

/// Column of m_i in g_i.
const ASSET_MASK_COL: usize = ASSET_DIM - 1;
/// Column of m_i in the F_skin input.
const SKIN_MASK_COL: usize = 3 + 6 * POS_FREQS + 3 + TOP_K;

/// The body-part bucket of SMPL-X joint `j`.
pub fn joint_bucket(j: usize) -> usize {
    match j {
        0..=21 => j,
        22..=24 => 15,
        25..=39 => 20,
        _ => 21,
    }
}

/// Features of one garment's Gaussians, row-major `[N, dim]`.
#[derive(Clone, Debug, PartialEq)]
pub struct AssetFeatures {
    n: usize,
    asset: Vec<f32>,
    skin_in: Vec<f32>,
    top_joints: Vec<u16>,
    top_weights: Vec<f32>,
    top_count: Vec<u8>,
    sh_k: usize,
    image: Option<Vec<f32>>,
}

/// The canonical frame of a body: pelvis, height and Da-pose joint positions.
struct Frame {
    pelvis: [f32; 3],
    height: f32,
    joints: Vec<[f32; 3]>,
}

impl Frame {
    fn of(body: &CanonicalBody) -> Result<Frame> {
        let joints = body.da.joints.clone();
        let pelvis = *joints
            .first()
            .ok_or_else(|| DynamicsError::Invalid("canonical body has no joints".into()))?;
        let (lo, hi) = body
            .da
            .vertices
            .iter()
            .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), v| {
                (lo.min(v[1]), hi.max(v[1]))
            });
        let height = hi - lo;
        if !(height.is_finite() && height > 0.1) {
            return Err(DynamicsError::Invalid(format!(
                "canonical body height {height} m is not usable"
            )));
        }
        Ok(Frame {
            pelvis,
            height,
            joints,
        })
    }

    fn normalise(&self, x: [f32; 3]) -> [f32; 3] {
        [0, 1, 2].map(|c| (x[c] - self.pelvis[c]) / self.height)
    }
}

/// Writes the positional encoding of `p` into `out` (6 * POS_FREQS values).
fn posenc(p: [f32; 3], out: &mut [f32]) {
    let mut k = 0;
    for f in 0..POS_FREQS {
        let w = std::f32::consts::PI * (1u32 << f) as f32;
        for c in p {
            out[k] = (w * c).sin();
            out[k + 1] = (w * c).cos();
            k += 2;
        }
    }
}

fn check_len(name: &str, got: usize, want: usize) -> Result<()> {
    if got != want {
        return Err(DynamicsError::Invalid(format!(
            "{name} has {got} entries, expected {want} (one per garment Gaussian)"
        )));
    }
    Ok(())
}

fn check_finite(name: &str, v: impl IntoIterator<Item = f32>) -> Result<()> {
    if let Some(i) = v.into_iter().position(|x| !x.is_finite()) {
        return Err(DynamicsError::Invalid(format!(
            "{name} has a non-finite value at index {i}"
        )));
    }
    Ok(())
}

impl AssetFeatures {
    /// Features of `canonical_means.len()` garment Gaussians (canonical Da-pose centres,
    /// raw log-scales, opacity logits, SH DC coefficients and skinning weights) on `body`.
    ///
    /// The garment mask m_i is 1 for every Gaussian (see [`AssetFeatures::with_garment_mask`]),
    /// the SH coefficient count used for the residual is 1 (see
    /// [`AssetFeatures::with_sh_k`]) and there is no image feature.
    pub fn new(
        canonical_means: &[[f32; 3]],
        log_scales: &[[f32; 3]],
        logit_opacities: &[f32],
        sh_dc: &[[f32; 3]],
        skin: &SkinWeights,
        body: &CanonicalBody,
    ) -> Result<Self> {
        let n = canonical_means.len();
        check_len("log_scales", log_scales.len(), n)?;
        check_len("logit_opacities", logit_opacities.len(), n)?;
        check_len("sh_dc", sh_dc.len(), n)?;
        check_len("skin weights", skin.num_points(), n)?;
        check_finite("canonical_means", canonical_means.iter().flatten().copied())?;
        check_finite("log_scales", log_scales.iter().flatten().copied())?;
        check_finite("logit_opacities", logit_opacities.iter().copied())?;
        check_finite("sh_dc", sh_dc.iter().flatten().copied())?;
        check_finite("skin weights", skin.weights.iter().copied())?;
        if skin.offsets.windows(2).any(|w| w[1] < w[0])
            || skin.offsets.last().map(|&o| o as usize) != Some(skin.joints.len())
            || skin.joints.len() != skin.weights.len()
        {
            return Err(DynamicsError::Invalid(
                "skin weights: offsets do not match the joint/weight lists".into(),
            ));
        }
        let frame = Frame::of(body)?;
        let nj = frame.joints.len();
        if let Some(&j) = skin.joints.iter().find(|&&j| j as usize >= nj) {
            return Err(DynamicsError::Invalid(format!(
                "skin weights name joint {j}, the body has {nj} joints"
            )));
        }
        let log_h = frame.height.ln();
        let mut out = AssetFeatures {
            n,
            asset: vec![0.0; n * ASSET_DIM],
            skin_in: vec![0.0; n * SKIN_DIM],
            top_joints: vec![0; n * TOP_K],
            top_weights: vec![0.0; n * TOP_K],
            top_count: vec![0; n],
            sh_k: 1,
            image: None,
        };
        let mut infl: Vec<(usize, f32)> = Vec::new();
        for i in 0..n {
            let p = frame.normalise(canonical_means[i]);
            let ls = log_scales[i].map(|s| (s - log_h) * 0.25 + 1.0);
            infl.clear();
            infl.extend(skin.influences(i));
            infl.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
            infl.truncate(TOP_K);
            // Renormalise the kept influences (what LBS with these slots uses).
            let total: f32 = infl.iter().map(|x| x.1.max(0.0)).sum();
            let norm = if total > 0.0 { 1.0 / total } else { 0.0 };
            let g = &mut out.asset[i * ASSET_DIM..(i + 1) * ASSET_DIM];
            g[..3].copy_from_slice(&p);
            posenc(p, &mut g[3..3 + 6 * POS_FREQS]);
            let mut k = 3 + 6 * POS_FREQS;
            g[k..k + 3].copy_from_slice(&ls);
            k += 3;
            g[k] = 1.0 / (1.0 + (-logit_opacities[i]).exp());
            k += 1;
            g[k..k + 3].copy_from_slice(&sh_dc[i]);
            k += 3;
            for (j, w) in skin.influences(i) {
                g[k + joint_bucket(j)] += w;
            }
            g[ASSET_MASK_COL] = 1.0;

            let s = &mut out.skin_in[i * SKIN_DIM..(i + 1) * SKIN_DIM];
            s[..3 + 6 * POS_FREQS].copy_from_slice(&g[..3 + 6 * POS_FREQS]);
            let mut k = 3 + 6 * POS_FREQS;
            s[k..k + 3].copy_from_slice(&ls);
            k += 3;
            out.top_count[i] = infl.len() as u8;
            for (slot, &(j, w)) in infl.iter().enumerate() {
                let w = w.max(0.0) * norm;
                out.top_joints[i * TOP_K + slot] = j as u16;
                out.top_weights[i * TOP_K + slot] = w;
                s[k + slot] = w;
                let jp = frame.joints[j];
                let off = k + TOP_K + 1 + 3 * slot;
                for c in 0..3 {
                    s[off + c] = (canonical_means[i][c] - jp[c]) / frame.height * 4.0;
                }
            }
            s[SKIN_MASK_COL] = 1.0;
        }
        Ok(out)
    }

    /// The garment Gaussians of an [`avatar::animate::Animator`] (its canonical centres after
    /// continuity init, its garment skinning rows, its template attributes and SH count), in
    /// the order of the animator's [`avatar::animate::GarmentResidual`].
    pub fn from_animator(anim: &avatar::animate::Animator) -> Result<Self> {
        let nb = anim.body_range().end;
        let n = anim.len();
        let t = anim.canonical_cloud();
        let k = t.sh_k();
        let sh_dc: Vec<[f32; 3]> = (nb..n)
            .map(|i| [t.sh[i * k * 3], t.sh[i * k * 3 + 1], t.sh[i * k * 3 + 2]])
            .collect();
        let skin = skin_rows(anim.skin(), nb..n)?;
        let mut f = AssetFeatures::new(
            &anim.canonical_means()[nb..],
            &t.log_scales[nb..],
            &t.logit_opacities[nb..],
            &sh_dc,
            &skin,
            &anim.body,
        )?;
        f.sh_k = k;
        Ok(f)
    }

    /// Sets the garment labels m_i in [0, 1] (default 1 for every Gaussian).
    pub fn with_garment_mask(mut self, mask: &[f32]) -> Result<Self> {
        check_len("garment mask", mask.len(), self.n)?;
        if let Some(i) = mask.iter().position(|m| !(0.0..=1.0).contains(m)) {
            return Err(DynamicsError::Invalid(format!(
                "garment mask value {} at index {i} is not in [0, 1]",
                mask[i]
            )));
        }
        for (i, &m) in mask.iter().enumerate() {
            self.asset[i * ASSET_DIM + ASSET_MASK_COL] = m;
            self.skin_in[i * SKIN_DIM + SKIN_MASK_COL] = m;
        }
        Ok(self)
    }

    /// Sets the SH coefficient count K of the avatar (the residual's `d_sh` has N * K * 3
    /// values with the change in the DC slot).
    pub fn with_sh_k(mut self, k: usize) -> Result<Self> {
        if k == 0 {
            return Err(DynamicsError::Invalid(
                "SH coefficient count must be positive".into(),
            ));
        }
        self.sh_k = k;
        Ok(self)
    }

    /// Attaches the source-image feature f_img (e.g. a DINOv2 embedding; its length must be the
    /// checkpoint's `img_dim`, checked when used).
    pub fn with_image_feature(mut self, feature: Vec<f32>) -> Result<Self> {
        check_finite("image feature", feature.iter().copied())?;
        self.image = Some(feature);
        Ok(self)
    }

    /// Number of garment Gaussians.
    pub fn len(&self) -> usize {
        self.n
    }

    /// True without Gaussians.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// g_i, row-major `[N, ASSET_DIM]`.
    pub fn asset(&self) -> &[f32] {
        &self.asset
    }

    /// The F_skin inputs, row-major `[N, SKIN_DIM]`.
    pub fn skin_input(&self) -> &[f32] {
        &self.skin_in
    }

    /// The top-K joints `[N, TOP_K]` (padded slots repeat joint 0 with weight 0).
    pub fn top_joints(&self) -> &[u16] {
        &self.top_joints
    }

    /// The renormalised top-K weights w_hat `[N, TOP_K]` (0 in padded slots).
    pub fn top_weights(&self) -> &[f32] {
        &self.top_weights
    }

    /// Number of used slots per Gaussian.
    pub fn top_count(&self) -> &[u8] {
        &self.top_count
    }

    /// log(w_hat + eps) per slot, [`PAD_LOGIT`] in padded slots, `[N, TOP_K]`.
    pub fn log_w_hat(&self, eps: f32) -> Vec<f32> {
        let mut out = vec![PAD_LOGIT; self.n * TOP_K];
        for i in 0..self.n {
            for s in 0..self.top_count[i] as usize {
                out[i * TOP_K + s] = (self.top_weights[i * TOP_K + s] + eps).ln();
            }
        }
        out
    }

    /// SH coefficients per Gaussian of the avatar.
    pub fn sh_k(&self) -> usize {
        self.sh_k
    }

    /// The image feature, if attached.
    pub fn image_feature(&self) -> Option<&[f32]> {
        self.image.as_deref()
    }

    /// The skinning weights given by top-K slots and per-slot weights `w` (`[N, TOP_K]`).
    pub fn skin_from_slots(&self, w: &[f32]) -> SkinWeights {
        let mut out = SkinWeights {
            offsets: Vec::with_capacity(self.n + 1),
            joints: Vec::new(),
            weights: Vec::new(),
        };
        out.offsets.push(0);
        for i in 0..self.n {
            for s in 0..self.top_count[i] as usize {
                out.joints.push(self.top_joints[i * TOP_K + s]);
                out.weights.push(w[i * TOP_K + s]);
            }
            out.offsets.push(out.joints.len() as u32);
        }
        out
    }
}

/// Rows `range` of `skin` as their own weights.
pub fn skin_rows(skin: &SkinWeights, range: std::ops::Range<usize>) -> Result<SkinWeights> {
    if range.end > skin.num_points() {
        return Err(DynamicsError::Invalid(format!(
            "skin rows {range:?} out of {} points",
            skin.num_points()
        )));
    }
    let a = skin.offsets[range.start] as usize;
    let b = skin.offsets[range.end] as usize;
    Ok(SkinWeights {
        offsets: skin.offsets[range.start..=range.end]
            .iter()
            .map(|o| o - a as u32)
            .collect(),
        joints: skin.joints[a..b].to_vec(),
        weights: skin.weights[a..b].to_vec(),
    })
}
