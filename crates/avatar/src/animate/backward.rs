//! The backward of [`Animator::frame_into`]: the chain rule from the rasterizer's parameter
//! gradients (of the posed cloud) back to the garment residuals the dynamic module predicts in
//! canonical space, and to the garment's skinning weights, following exactly what
//! `frame_into` does with a [`GarmentResidual`] (the forward is in `mod.rs` beside this file;
//! `tests/animate_backward.rs` checks both against finite differences):
//!
//! - centres: x = A_i (x_c + dx_i) + b_i with A_i = sum_j w_ij R_j (LBS), so dL/d dx_i = A_i^T dL/dx
//!   (the composition's spreading of dx onto nearby body Gaussians is not differentiated: it
//!   is a smooth copy of the same displacement at the junction, a small share of the pixels);
//! - opacity logits and log-scales: added as they are, so the gradients pass unchanged;
//! - rotations: q = normalise(F_i * normalise(q_c + dq_i)) with F_i the orthonormalised LBS
//!   frame; dL/d dq = (I - u u^T) / |q_c + dq| * conj(F_i) * dL/dq;
//! - SH and shading gain: sh_final = g (sh + d_sh) + (g - 1) 0.5 / C0 on the DC (colour =
//!   g (SH(dir) + 0.5)), so dL/d d_sh = g dL/dsh and dL/dg = sum (sh + d_sh) dL/dsh +
//!   0.5 / C0 sum_c dL/dsh_dc.

use crate::gaussians::{orthonormal, SH_C0};
use crate::{Animator, GarmentResidual};
use body::kinematics::Rigid;
use glam::{Quat, Vec4};
use rayon::prelude::*;

use crate::error::{AvatarError, Result};

/// dL/d(each residual of every garment Gaussian), in [`GarmentResidual`]'s layout (`d_sh` only
/// for the DC coefficient, which is what the dynamic module predicts).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ResidualGrads {
    /// dL/d dx (canonical metres).
    pub dx: Vec<[f32; 3]>,
    /// dL/d(opacity-logit residual).
    pub d_logit_opacity: Vec<f32>,
    /// dL/d(log-scale residual).
    pub d_log_scale: Vec<[f32; 3]>,
    /// dL/d(quaternion residual, wxyz, added before normalisation).
    pub d_rotation: Vec<[f32; 4]>,
    /// dL/d(SH DC residual).
    pub d_sh_dc: Vec<[f32; 3]>,
    /// dL/d(shading gain).
    pub gain: Vec<f32>,
}

/// The blended LBS frames A_i (row-major 3x3) of every Gaussian of `anim` at `pose`: they
/// depend only on the skinning weights and the joint transforms, not on the centres.
pub fn lbs_frames(anim: &Animator, pose: &body::Pose) -> Result<Vec<[f32; 9]>> {
    let transforms = anim.body.transforms_to(pose)?;
    let canon = anim.canonical_means();
    let mut means = vec![[0.0f32; 3]; canon.len()];
    let mut frames = vec![[0.0f32; 9]; canon.len()];
    body::lbs::skin_points_and_frames(&transforms, canon, anim.skin(), &mut means, &mut frames)?;
    Ok(frames)
}

/// Chains the posed cloud's gradients `g` (from [`render::backward`] on the frame that
/// `anim.frame(pose, Some(residual))` produced) back to the residuals. `frames` are
/// [`lbs_frames`] at the same pose; empty residual vectors count as zero.
pub fn residual_grads(
    anim: &Animator,
    frames: &[[f32; 9]],
    residual: &GarmentResidual,
    g: &render::Gradients,
) -> Result<ResidualGrads> {
    let n = anim.len();
    let nb = n - anim.num_garment();
    let ng = anim.num_garment();
    let tpl = anim.canonical_cloud();
    let k3 = tpl.sh_k() * 3;
    if frames.len() != n || g.means.len() != n || g.quats.len() != n || g.sh.len() != n * k3 {
        return Err(AvatarError::Invalid(format!(
            "gradient chain: {n} Gaussians but {} frames, {} mean and {} SH gradients \
             (render with SH colours)",
            frames.len(),
            g.means.len(),
            g.sh.len() / k3.max(1)
        )));
    }
    let pick = |v: usize, len: usize| v == 0 || v == len;
    if !(pick(residual.dx.len(), ng)
        && pick(residual.d_rotation.len(), ng)
        && pick(residual.d_sh.len(), ng * k3)
        && pick(residual.shading_gain.len(), ng))
    {
        return Err(AvatarError::Invalid(
            "gradient chain: residual lengths do not match the avatar's garments".into(),
        ));
    }
    let rows: Vec<_> = (0..ng)
        .into_par_iter()
        .with_min_len(512)
        .map(|i| {
            let a = nb + i;
            let f = &frames[a];
            let gm = g.means[a];
            let dx = [0, 1, 2].map(|c| f[c] * gm[0] + f[3 + c] * gm[1] + f[6 + c] * gm[2]);
            // Rotation.
            let mut q0 = tpl.quats[a];
            if !residual.d_rotation.is_empty() {
                let d = residual.d_rotation[i];
                q0 = [q0[0] + d[0], q0[1] + d[1], q0[2] + d[2], q0[3] + d[3]];
            }
            let v = Vec4::new(q0[1], q0[2], q0[3], q0[0]);
            let len = v.length().max(1e-12);
            let u = v / len;
            let fq = Quat::from_mat3(&orthonormal(f)).normalize();
            let gq = g.quats[a];
            // dL/du = L(F)^T dL/dp = conj(F) * dL/dp (left multiplication by a unit quaternion
            // is orthogonal on R^4); glam's Quat stores xyzw.
            let gp = Quat::from_xyzw(gq[1], gq[2], gq[3], gq[0]);
            let gu = fq.conjugate() * gp;
            let gu = Vec4::new(gu.x, gu.y, gu.z, gu.w);
            let gv = (gu - u * u.dot(gu)) / len;
            let drot = [gv.w, gv.x, gv.y, gv.z];
            // SH and gain.
            let gain = residual.shading_gain.get(i).copied().unwrap_or(1.0);
            let sh = &tpl.sh[a * k3..(a + 1) * k3];
            let gsh = &g.sh[a * k3..(a + 1) * k3];
            let dsh = if residual.d_sh.is_empty() {
                None
            } else {
                Some(&residual.d_sh[i * k3..(i + 1) * k3])
            };
            let mut dg = 0.0f32;
            for k in 0..k3 {
                let s = sh[k] + dsh.map_or(0.0, |d| d[k]);
                dg += s * gsh[k];
            }
            dg += 0.5 / SH_C0 * (gsh[0] + gsh[1] + gsh[2]);
            let dsh_dc = [gain * gsh[0], gain * gsh[1], gain * gsh[2]];
            (dx, g.logit_opacities[a], g.log_scales[a], drot, dsh_dc, dg)
        })
        .collect();
    let mut out = ResidualGrads::default();
    for (dx, o, s, r, c, gg) in rows {
        out.dx.push(dx);
        out.d_logit_opacity.push(o);
        out.d_log_scale.push(s);
        out.d_rotation.push(r);
        out.d_sh_dc.push(c);
        out.gain.push(gg);
    }
    Ok(out)
}

/// Each garment Gaussian's top-K skinning slots: `slots` joint indices per Gaussian
/// (`joints`, `[N_garment * slots]`), of which the first `count[i]` are used.
#[derive(Clone, Copy, Debug)]
pub struct SlotTable<'a> {
    /// Joint of each slot.
    pub joints: &'a [u16],
    /// Used slots of each garment Gaussian.
    pub count: &'a [u8],
    /// Slots per Gaussian.
    pub slots: usize,
}

impl SlotTable<'_> {
    /// Checks the table against `ng` garment Gaussians (`what` names the caller).
    pub fn check(&self, what: &str, ng: usize) -> Result<()> {
        if self.joints.len() != ng * self.slots || self.count.len() != ng {
            return Err(AvatarError::Invalid(format!(
                "{what}: {ng} garment Gaussians but {} slot joints and {} slot counts",
                self.joints.len(),
                self.count.len()
            )));
        }
        if let Some(c) = self.count.iter().find(|&&c| c as usize > self.slots) {
            return Err(AvatarError::Invalid(format!(
                "{what}: a slot count of {c} in a table of {} slots",
                self.slots
            )));
        }
        Ok(())
    }

    /// The used slots' joints of garment Gaussian `i` (after [`SlotTable::check`]).
    pub fn used(&self, i: usize) -> &[u16] {
        let start = i * self.slots;
        &self.joints[start..start + self.count[i] as usize]
    }
}

/// The transform of joint `j` (a slot's joint), or an error naming `what`.
fn slot_transform<'t>(transforms: &'t [Rigid], j: u16, what: &str) -> Result<&'t Rigid> {
    transforms
        .get(j as usize)
        .ok_or_else(|| AvatarError::Invalid(format!("{what}: joint {j} is not in the body")))
}

/// dL/d(skinning weight) of every garment Gaussian's top-K slots (`[N_garment * slots]`, 0 in
/// padded slots), for the skinning adapter F_skin (Eq. 14), through the centres. The centre is
/// x = sum_s w_s (R_j(s) x' + t_j(s)) with x' the canonical centre plus dx, so
/// dL/dw_s = dL/dx . (R_j(s) x' + t_j(s)). The weights also blend the frame that rotates each
/// Gaussian: that path is not differentiated (passing it to the adapter was measured and
/// dropped, BENCHMARKS "Dynamic module").
pub fn skin_slot_grads(
    anim: &Animator,
    pose: &body::Pose,
    table: &SlotTable,
    residual: &GarmentResidual,
    g: &render::Gradients,
) -> Result<Vec<f32>> {
    let n = anim.len();
    let ng = anim.num_garment();
    let nb = n - ng;
    table.check("skin gradient", ng)?;
    if g.means.len() != n || !(residual.dx.is_empty() || residual.dx.len() == ng) {
        return Err(AvatarError::Invalid(format!(
            "skin gradient: {n} Gaussians but {} mean gradients, or a residual that does not \
             match the avatar's {ng} garment Gaussians",
            g.means.len()
        )));
    }
    let transforms = anim.body.transforms_to(pose)?;
    let canon = anim.canonical_means();
    let mut out = vec![0.0f32; ng * table.slots];
    out.par_chunks_mut(table.slots)
        .enumerate()
        .with_min_len(512)
        .try_for_each(|(i, row)| {
            let mut x = canon[nb + i];
            if let Some(d) = residual.dx.get(i) {
                x = [x[0] + d[0], x[1] + d[1], x[2] + d[2]];
            }
            let gm = g.means[nb + i];
            for (o, &j) in row.iter_mut().zip(table.used(i)) {
                let t = slot_transform(&transforms, j, "skin gradient")?;
                let p = t.apply(x);
                *o = gm[0] * p[0] + gm[1] * p[1] + gm[2] * p[2];
            }
            Ok::<(), AvatarError>(())
        })?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::SlotTable;

    #[test]
    fn a_slot_table_refuses_wrong_lengths_and_counts_over_its_slots() {
        let joints = [1u16, 2, 3, 4, 5, 6];
        let ok = SlotTable {
            joints: &joints,
            count: &[2, 3],
            slots: 3,
        };
        assert!(ok.check("t", 2).is_ok());
        assert_eq!(ok.used(0), &[1, 2]);
        assert_eq!(ok.used(1), &[4, 5, 6]);
        assert!(ok.check("t", 3).is_err(), "three Gaussians, two rows");
        let over = SlotTable {
            count: &[2, 4],
            ..ok
        };
        let err = over.check("t", 2).unwrap_err().to_string();
        assert!(err.contains("slot count of 4"), "{err}");
    }
}
