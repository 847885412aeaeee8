//! The backward's per-Gaussian step (sum of the slot gradients, projection VJP, SH gradients)
//! for eight Gaussians at once in [`F8`] lanes.
//!
//! The formulas are the generic ones the one-at-a-time `GradCtx::one` runs too
//! ([`geometry_lanes`], [`geometry_vjp_lanes`], the SH `*_lanes` functions; every `F8`
//! operation is the `f32` one per lane, early exits become masks), so the gradients are
//! bit-identical to it. The slot sums and the sigmoid stay per lane.

// Lane and channel loops index several arrays at once.
#![allow(clippy::needless_range_loop)]

use crate::backward::SlotGrad;
use crate::cloud::{sigmoid, GaussianCloud};
use crate::fastmath::exp_f;
use crate::lanes::{Real, F8, N};
use crate::project::{geometry_lanes, geometry_vjp_lanes, ProjCam};
use crate::sh;
use crate::tiles::TileBins;

/// Gradients of a block of `N` Gaussians (zero for those with no slot or culled).
#[derive(Clone, Copy)]
pub(crate) struct Grads8 {
    /// dL/dmean.
    pub means: [[f32; 3]; N],
    /// dL/dquat.
    pub quats: [[f32; 4]; N],
    /// dL/dlog_scale.
    pub log_scales: [[f32; 3]; N],
    /// dL/dlogit_opacity.
    pub opacities: [f32; N],
    /// dL/dcolour, `[N * 3]`.
    pub colors: [f32; N * 3],
    /// dL/dSH, lane-major `[N][48]` (the first `K * 3` of each lane used).
    pub sh: [[f32; 48]; N],
}

/// Gradients of Gaussians `i0..i0 + N`; `with_sh` adds the SH gradients and their view
/// direction term (colours from SH), `k` SH coefficients per channel.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(crate) fn grads8(
    cloud: &GaussianCloud,
    pc: &ProjCam,
    bins: &TileBins,
    slots: &[SlotGrad],
    k: usize,
    with_sh: bool,
    i0: usize,
) -> Grads8 {
    let mut out = Grads8 {
        means: [[0.0; 3]; N],
        quats: [[0.0; 4]; N],
        log_scales: [[0.0; 3]; N],
        opacities: [0.0; N],
        colors: [0.0; N * 3],
        sh: [[0.0; 48]; N],
    };
    let mut acc = [SlotGrad::default(); N];
    let mut has = [false; N];
    for l in 0..N {
        let i = i0 + l;
        let (lo, hi) = (bins.g_off[i] as usize, bins.g_off[i + 1] as usize);
        has[l] = lo != hi;
        let a = &mut acc[l];
        for &slot in &bins.g_slots[lo..hi] {
            let sg = &slots[slot as usize];
            a.xy[0] += sg.xy[0];
            a.xy[1] += sg.xy[1];
            for j in 0..3 {
                a.conic[j] += sg.conic[j];
                a.color[j] += sg.color[j];
            }
            a.opacity += sg.opacity;
        }
    }
    if !has.iter().any(|&h| h) {
        return out;
    }
    // Plain loops, not closures: a closure is compiled without the caller's target features,
    // and `exp_f`'s `mul_add` would become a libm call there.
    let (mut mean, mut quat, mut scale) =
        ([F8::default(); 3], [F8::default(); 4], [F8::default(); 3]);
    let (mut v_xy, mut v_conic, mut col) =
        ([F8::default(); 2], [F8::default(); 3], [F8::default(); 3]);
    for l in 0..N {
        let i = i0 + l;
        for c in 0..3 {
            mean[c].0[l] = cloud.means[i][c];
            scale[c].0[l] = exp_f(cloud.log_scales[i][c]);
            v_conic[c].0[l] = acc[l].conic[c];
            col[c].0[l] = acc[l].color[c];
        }
        for c in 0..4 {
            quat[c].0[l] = cloud.quats[i][c];
        }
        for c in 0..2 {
            v_xy[c].0[l] = acc[l].xy[c];
        }
    }
    let g = geometry_lanes(pc, mean, quat, scale);
    let (gm, gq, gs) = geometry_vjp_lanes(pc, &g, scale, v_xy, v_conic);
    let mut gm = gm;
    if with_sh {
        let (d, len) = sh::view_dir_lanes(mean, pc.centre);
        let mut b = [F8::default(); 16];
        sh::basis_lanes(d, k, &mut b);
        let k3 = k * 3;
        let mut coeffs = [F8::default(); 48];
        for l in 0..N {
            let cf = &cloud.sh[(i0 + l) * k3..(i0 + l + 1) * k3];
            for (j, &v) in cf.iter().enumerate() {
                coeffs[j].0[l] = v;
            }
        }
        let raw = sh::eval_raw_lanes(&b, k, &coeffs[..k3]);
        let (half, zero) = (F8::splat(0.5), F8::splat(0.0));
        let mut vraw = [F8::default(); 3];
        for j in 0..3 {
            vraw[j] = F8::select((raw[j] + half).ge(zero), col[j], zero);
        }
        let mut gb = [F8::default(); 16];
        for kk in 0..k {
            for ch in 0..3 {
                let v = b[kk] * vraw[ch];
                for l in 0..N {
                    out.sh[l][kk * 3 + ch] = v.0[l];
                }
            }
            gb[kk] = coeffs[kk * 3] * vraw[0]
                + coeffs[kk * 3 + 1] * vraw[1]
                + coeffs[kk * 3 + 2] * vraw[2];
        }
        let vd = sh::basis_vjp_lanes(d, k, &gb);
        let dot = vd[0] * d[0] + vd[1] * d[1] + vd[2] * d[2];
        let pos = len.gt(zero);
        for j in 0..3 {
            gm[j] = F8::select(pos, gm[j] + (vd[j] - d[j] * dot) / len, gm[j]);
        }
    }
    for l in 0..N {
        if !(has[l] && g.ok.get(l)) {
            out.sh[l] = [0.0; 48];
            continue;
        }
        let op = sigmoid(cloud.logit_opacities[i0 + l]);
        out.opacities[l] = acc[l].opacity * op * (1.0 - op);
        out.colors[l * 3..l * 3 + 3].copy_from_slice(&acc[l].color);
        out.means[l] = gm.map(|v| v.0[l]);
        out.quats[l] = gq.map(|v| v.0[l]);
        out.log_scales[l] = gs.map(|v| v.0[l]);
    }
    out
}
