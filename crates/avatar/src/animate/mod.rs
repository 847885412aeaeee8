//! Animation: the body layer and the garment assets driven by a motion through LBS (Eq. 15,
//! with the dynamic residual as an optional hook), composition at the garment-body junctions,
//! and camera paths for rendering frames.

pub mod backward;
pub mod cameras;
pub mod fixture;
pub mod output;

use std::ops::Range;
use std::time::Instant;

use body::{BodyModel, Pose, SkinWeights};
use glam::Quat;
use rayon::prelude::*;
use render::GaussianCloud;

use crate::asset::Avatar;
use crate::canonical::{CanonicalBody, ShapeJson};
use crate::compose::{ComposeOptions, Composition};
use crate::continuity::{initialise_avatar, ContinuityOptions, ContinuityRecord};
use crate::error::{AvatarError, Result};
use crate::gaussians::{orthonormal, SH_C0};

pub use cameras::CameraPath;

/// Switches of an [`Animator`] (the ablation variants flip these).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct AnimatorOptions {
    /// Continuity init for garments whose asset has not had it yet (applied in memory).
    pub continuity: ContinuityOptions,
    /// Garment-body composition on/off.
    pub composition: bool,
    /// Composition parameters.
    pub compose: ComposeOptions,
}

impl AnimatorOptions {
    /// The full method: continuity init and composition on.
    pub fn full() -> Self {
        AnimatorOptions {
            continuity: ContinuityOptions::ALL,
            composition: true,
            compose: ComposeOptions::default(),
        }
    }
}

/// Per-frame residuals of the Garment Dynamic Module (Eq. 12-16) for all garment Gaussians of
/// the avatar, in layer order (garment 0 first). Empty vectors mean "no residual of that kind".
#[derive(Clone, Debug, Default, PartialEq)]
pub struct GarmentResidual {
    /// Canonical position residual lambda_x dx (Eq. 15), metres.
    pub dx: Vec<[f32; 3]>,
    /// Added to the opacity logits.
    pub d_logit_opacity: Vec<f32>,
    /// Added to the log-scales.
    pub d_log_scale: Vec<[f32; 3]>,
    /// Added to the canonical quaternions (wxyz) before normalisation.
    pub d_rotation: Vec<[f32; 4]>,
    /// Added to the SH coefficients (already scaled by lambda_SH), `[N * K * 3]`.
    pub d_sh: Vec<f32>,
    /// Shading gain g in [g_min, 1] per Gaussian: the rendered colour is scaled by g (Eq. 16).
    pub shading_gain: Vec<f32>,
}

/// Wall time of the stages of one frame, milliseconds.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FrameTimings {
    /// Residual and composition (canonical displacements before LBS).
    pub composition_ms: f64,
    /// Forward kinematics + LBS of centres and frames + rotations.
    pub lbs_ms: f64,
    /// Copying scales, opacities and SH (with the residual's refinements) into the frame.
    pub assemble_ms: f64,
}

/// An avatar ready to animate: canonical body, all layers concatenated (body first, then the
/// garments) with continuity-initialised garments and composition-blended junction weights.
pub struct Animator<'m> {
    /// The canonical body of the avatar's shape.
    pub body: CanonicalBody<'m>,
    /// Options it was built with.
    pub options: AnimatorOptions,
    /// Per garment: the continuity record in effect (from the file, or applied here).
    pub continuity: Vec<Option<ContinuityRecord>>,
    /// The photo pose theta_0.
    pub pose0: Pose,
    /// The photo camera.
    pub camera: Option<render::Camera>,
    n_body: usize,
    garment_ranges: Vec<Range<usize>>,
    canon: Vec<[f32; 3]>,
    skin: SkinWeights,
    template: GaussianCloud,
    composition: Composition,
    /// The body's own rows before the junction blend (kept when composition blends skinning,
    /// so new garment weights re-blend the junction).
    body_skin: Option<SkinWeights>,
}

/// `rows` followed by the rows of `more`.
fn append_rows(mut rows: SkinWeights, more: &SkinWeights) -> SkinWeights {
    let base = rows.joints.len() as u32;
    rows.joints.extend_from_slice(&more.joints);
    rows.weights.extend_from_slice(&more.weights);
    rows.offsets
        .extend(more.offsets.iter().skip(1).map(|o| o + base));
    rows
}

impl<'m> Animator<'m> {
    /// Prepares `avatar` (made for `model`) for animation.
    pub fn new(model: &'m BodyModel, avatar: &Avatar, opts: &AnimatorOptions) -> Result<Self> {
        if model.id != avatar.body_model {
            return Err(AvatarError::Invalid(format!(
                "avatar made for body model {:?}, animating with {:?}",
                avatar.body_model, model.id
            )));
        }
        let body = CanonicalBody::new(model, &ShapeJson::to_params(&avatar.shape))?;
        Self::with_body(body, avatar, opts)
    }

    /// As [`Animator::new`] with an already built canonical body of the avatar's shape.
    pub fn with_body(
        body: CanonicalBody<'m>,
        avatar: &Avatar,
        opts: &AnimatorOptions,
    ) -> Result<Self> {
        let mut av = avatar.clone();
        let applied = initialise_avatar(&mut av, &body, &opts.continuity)?;
        let continuity = av.garments.iter().map(|g| g.continuity.clone()).collect();
        let _ = applied;
        let mut all = av.body.clone();
        let n_body = all.len();
        let mut garment_ranges = Vec::new();
        for g in &av.garments {
            let s = all.len();
            all.extend(&g.gaussians)?;
            garment_ranges.push(s..all.len());
        }
        let mut canon = all.canonical_means(&body);
        let nj = body.model.num_joints();
        let mut skin = all.skin.clone();
        let mut body_skin = None;
        let composition = if opts.composition && n_body > 0 && all.len() > n_body {
            let c = Composition::build(&canon[..n_body], &canon[n_body..], &opts.compose);
            if opts.compose.blend_skin && !c.is_empty() {
                let garments = all.select(&(n_body..all.len()).collect::<Vec<_>>());
                let blended = c.blend_skin(&av.body.skin, &garments.skin, nj);
                skin = append_rows(blended, &garments.skin);
                body_skin = Some(av.body.skin.clone());
            }
            c
        } else {
            Composition {
                offsets: vec![0],
                ..Default::default()
            }
        };
        canon.shrink_to_fit();
        let template = GaussianCloud {
            means: canon.clone(),
            quats: all
                .quats
                .iter()
                .map(|q| {
                    let n = q.iter().map(|x| x * x).sum::<f32>().sqrt();
                    q.map(|x| x / n)
                })
                .collect(),
            log_scales: all.log_scales.clone(),
            logit_opacities: all.logit_opacities.clone(),
            sh: all.sh.clone(),
            sh_degree: all.sh_degree,
        };
        Ok(Animator {
            body,
            options: *opts,
            continuity,
            pose0: av.pose0.clone(),
            camera: av.camera.clone(),
            n_body,
            garment_ranges,
            canon,
            skin,
            template,
            composition,
            body_skin,
        })
    }

    /// Total Gaussians.
    pub fn len(&self) -> usize {
        self.canon.len()
    }

    /// True when there are no Gaussians.
    pub fn is_empty(&self) -> bool {
        self.canon.is_empty()
    }

    /// Index range of the body layer in the frame clouds.
    pub fn body_range(&self) -> Range<usize> {
        0..self.n_body
    }

    /// Index ranges of the garments in the frame clouds.
    pub fn garment_ranges(&self) -> &[Range<usize>] {
        &self.garment_ranges
    }

    /// Number of garment Gaussians (the length of a [`GarmentResidual`]'s vectors).
    pub fn num_garment(&self) -> usize {
        self.canon.len() - self.n_body
    }

    /// Canonical centres of all Gaussians (garments after continuity init).
    pub fn canonical_means(&self) -> &[[f32; 3]] {
        &self.canon
    }

    /// The skinning weights used (garments re-queried, junction body rows blended).
    pub fn skin(&self) -> &SkinWeights {
        &self.skin
    }

    /// Replaces the garment rows of the skinning weights (layer order, garment 0 first) with
    /// `skin`, e.g. the adapted weights of the dynamic module's skinning adapter (Eq. 14); with
    /// composition on, the junction body rows are re-blended toward the new garment weights.
    pub fn set_garment_skin(&mut self, skin: SkinWeights) -> Result<()> {
        let ng = self.num_garment();
        let nj = self.body.model.num_joints();
        let consistent = skin.offsets.first() == Some(&0)
            && skin.offsets.windows(2).all(|w| w[0] <= w[1])
            && skin.offsets.last().map(|&o| o as usize) == Some(skin.joints.len())
            && skin.joints.len() == skin.weights.len();
        if !consistent || skin.num_points() != ng {
            return Err(AvatarError::Invalid(format!(
                "garment skinning weights for {} points (well-formed: {consistent}), \
                 the avatar has {ng} garment Gaussians",
                skin.num_points()
            )));
        }
        if skin.joints.iter().any(|&j| j as usize >= nj)
            || skin.weights.iter().any(|w| !w.is_finite())
        {
            return Err(AvatarError::Invalid(format!(
                "garment skinning weights name a joint outside the body's {nj} or are not finite"
            )));
        }
        // With composition, the junction body rows follow the new garment weights too.
        let body_rows = match &self.body_skin {
            Some(own) => self.composition.blend_skin(own, &skin, nj),
            None => {
                let mut rows = std::mem::take(&mut self.skin);
                let cut = rows.offsets[self.n_body] as usize;
                rows.joints.truncate(cut);
                rows.weights.truncate(cut);
                rows.offsets.truncate(self.n_body + 1);
                rows
            }
        };
        self.skin = append_rows(body_rows, &skin);
        Ok(())
    }

    /// The composition neighbour lists (empty when composition is off).
    pub fn composition(&self) -> &Composition {
        &self.composition
    }

    /// The canonical avatar (Da-pose) as a cloud.
    pub fn canonical_cloud(&self) -> &GaussianCloud {
        &self.template
    }

    /// The posed avatar at `pose` with the optional dynamic residual.
    pub fn frame(&self, pose: &Pose, residual: Option<&GarmentResidual>) -> Result<GaussianCloud> {
        let mut out = self.template.clone();
        self.frame_into(pose, residual, &mut out)?;
        Ok(out)
    }

    /// As [`Animator::frame`] into a reused cloud (allocation-free after the first frame);
    /// returns the stage timings.
    pub fn frame_into(
        &self,
        pose: &Pose,
        residual: Option<&GarmentResidual>,
        out: &mut GaussianCloud,
    ) -> Result<FrameTimings> {
        let t0 = Instant::now();
        let n = self.len();
        let canon = self.displaced_canonical(residual, std::mem::take(&mut out.means))?;
        let t1 = Instant::now();
        let transforms = self.body.transforms_to(pose)?;
        let mut means = vec![[0.0f32; 3]; n];
        let mut frames = vec![[0.0f32; 9]; n];
        body::lbs::skin_points_and_frames(&transforms, &canon, &self.skin, &mut means, &mut frames)
            .map_err(AvatarError::from)?;
        out.quats.resize(n, [1.0, 0.0, 0.0, 0.0]);
        let dq = residual.map(|r| r.d_rotation.as_slice()).unwrap_or(&[]);
        let nb = self.n_body;
        out.quats
            .par_iter_mut()
            .zip(frames.par_iter())
            .enumerate()
            .with_min_len(2048)
            .for_each(|(i, (q, f))| {
                let q0 = residual_quat(&self.template.quats[i], i, nb, dq);
                let qq = (Quat::from_mat3(&orthonormal(f)) * q0).normalize();
                *q = [qq.w, qq.x, qq.y, qq.z];
            });
        out.means = means;
        let t2 = Instant::now();
        copy_attributes(&self.template, out, nb, residual);
        let t3 = Instant::now();
        Ok(FrameTimings {
            composition_ms: (t1 - t0).as_secs_f64() * 1e3,
            lbs_ms: (t2 - t1).as_secs_f64() * 1e3,
            assemble_ms: (t3 - t2).as_secs_f64() * 1e3,
        })
    }

    /// The canonical (Da-pose) cloud of one frame before skinning: the garment residual and
    /// the composition applied to the centres, the residual's rotation, scale, opacity and
    /// colour refinements applied to the rest. Skinning it with [`Animator::skin`] and
    /// [`Animator::joint_transforms`] gives [`Animator::frame`] (the rotation through the
    /// orthonormalised blended frame), which is how an external skinning renderer (the
    /// browser viewer) reproduces a frame.
    pub fn canonical_frame_into(
        &self,
        residual: Option<&GarmentResidual>,
        out: &mut GaussianCloud,
    ) -> Result<()> {
        out.means = self.displaced_canonical(residual, std::mem::take(&mut out.means))?;
        let dq = residual.map(|r| r.d_rotation.as_slice()).unwrap_or(&[]);
        let nb = self.n_body;
        out.quats.clear();
        if dq.is_empty() {
            // No rotation residual: the template's (already unit) rotations, bit for bit.
            out.quats.extend_from_slice(&self.template.quats);
        } else {
            out.quats
                .extend(self.template.quats.iter().enumerate().map(|(i, q)| {
                    let q = residual_quat(q, i, nb, dq);
                    [q.w, q.x, q.y, q.z]
                }));
        }
        copy_attributes(&self.template, out, nb, residual);
        Ok(())
    }

    /// The per-joint transforms from the canonical body to `pose` (what LBS blends).
    pub fn joint_transforms(&self, pose: &Pose) -> Result<Vec<body::kinematics::Rigid>> {
        self.body.transforms_to(pose)
    }

    /// The canonical centres with the residual's displacements and the composition, written
    /// into `canon` (its buffer reused).
    fn displaced_canonical(
        &self,
        residual: Option<&GarmentResidual>,
        mut canon: Vec<[f32; 3]>,
    ) -> Result<Vec<[f32; 3]>> {
        if let Some(r) = residual {
            check_residual(r, self.num_garment(), self.template.sh_k())?;
        }
        canon.clear();
        canon.extend_from_slice(&self.canon);
        if let Some(r) = residual.filter(|r| !r.dx.is_empty()) {
            for (m, d) in canon[self.n_body..].iter_mut().zip(&r.dx) {
                for c in 0..3 {
                    m[c] += d[c];
                }
            }
            self.composition.apply(&r.dx, &mut canon[..self.n_body])?;
        }
        Ok(canon)
    }
}

/// The canonical rotation of Gaussian `i` (wxyz) with the residual's `dq` added for garment
/// Gaussians (index `nb` and on), normalised.
fn residual_quat(q0: &[f32; 4], i: usize, nb: usize, dq: &[[f32; 4]]) -> Quat {
    let mut q = *q0;
    if i >= nb && !dq.is_empty() {
        let d = dq[i - nb];
        q = [q[0] + d[0], q[1] + d[1], q[2] + d[2], q[3] + d[3]];
    }
    Quat::from_xyzw(q[1], q[2], q[3], q[0]).normalize()
}

fn check_residual(r: &GarmentResidual, ng: usize, k: usize) -> Result<()> {
    let lens = [
        ("dx", r.dx.len(), ng),
        ("d_logit_opacity", r.d_logit_opacity.len(), ng),
        ("d_log_scale", r.d_log_scale.len(), ng),
        ("d_rotation", r.d_rotation.len(), ng),
        ("d_sh", r.d_sh.len(), ng * k * 3),
        ("shading_gain", r.shading_gain.len(), ng),
    ];
    for (name, got, want) in lens {
        if got != 0 && got != want {
            return Err(AvatarError::Invalid(format!(
                "garment residual {name} has {got} values, the avatar's garments need {want}"
            )));
        }
    }
    Ok(())
}

/// Scales, opacities and SH from the template, with the residual's refinements on the garment.
fn copy_attributes(
    t: &GaussianCloud,
    out: &mut GaussianCloud,
    nb: usize,
    residual: Option<&GarmentResidual>,
) {
    out.sh_degree = t.sh_degree;
    out.log_scales.clone_from(&t.log_scales);
    out.logit_opacities.clone_from(&t.logit_opacities);
    out.sh.clone_from(&t.sh);
    let Some(r) = residual else { return };
    for (s, d) in out.log_scales[nb..].iter_mut().zip(&r.d_log_scale) {
        for c in 0..3 {
            s[c] += d[c];
        }
    }
    for (o, d) in out.logit_opacities[nb..].iter_mut().zip(&r.d_logit_opacity) {
        *o += d;
    }
    let k3 = t.sh_k() * 3;
    for (s, d) in out.sh[nb * k3..].iter_mut().zip(&r.d_sh) {
        *s += d;
    }
    for (i, &g) in r.shading_gain.iter().enumerate() {
        let s = &mut out.sh[(nb + i) * k3..(nb + i + 1) * k3];
        // colour = g (SH + 0.5): every coefficient scaled, the DC also shifted.
        s.iter_mut().for_each(|x| *x *= g);
        for x in &mut s[..3] {
            *x += (g - 1.0) * 0.5 / SH_C0;
        }
    }
}
