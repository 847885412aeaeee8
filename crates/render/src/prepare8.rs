//! Eight Gaussians at a time: the projection, SH colour and pixel box of `splat::prepare` in
//! structure-of-arrays lanes ([`F8`]), vectorised across the Gaussians.
//!
//! The formulas are the generic ones the one-at-a-time path also runs ([`geometry_lanes`],
//! [`sh_color_lanes`], [`box_lanes`]; every `F8` operation is the `f32` one per lane, no
//! fast-math), so the records are bit-identical to it. Only the sigmoid's libm `exp` runs one
//! lane at a time (the scales' `exp` and the cut's `ln` are the branch-free `fastmath` ones).

use std::mem::MaybeUninit;

use crate::cloud::{sigmoid, GaussianCloud};
use crate::fastmath::{exp_f, ln_pos};
use crate::lanes::{Real, F8, N};
use crate::project::{geometry_lanes, ProjCam, ALPHA_MIN};
use crate::record::{box_lanes, lane_record, sh_color_lanes, Lane, Splat, EMPTY_BOX};

/// Gaussians per block.
pub(crate) const LANES: usize = N;

/// Lane `l` of an array of `F8`s.
#[inline(always)]
fn at<const M: usize>(v: &[F8; M], l: usize) -> [f32; M] {
    v.map(|x| x.0[l])
}

/// Writes the records and radii of Gaussians `i0..i0 + LANES` into `sp` and `rd`
/// (both `LANES` long).
#[inline(always)]
pub(crate) fn prepare8(
    cloud: &GaussianCloud,
    pc: &ProjCam,
    colors: Option<&[f32]>,
    i0: usize,
    sp: &mut [MaybeUninit<Splat>],
    rd: &mut [MaybeUninit<[i32; 2]>],
) {
    let means: &[[f32; 3]; LANES] = cloud.means[i0..i0 + LANES].try_into().unwrap();
    let quats: &[[f32; 4]; LANES] = cloud.quats[i0..i0 + LANES].try_into().unwrap();
    let log_s: &[[f32; 3]; LANES] = cloud.log_scales[i0..i0 + LANES].try_into().unwrap();
    let logit: &[f32; LANES] = cloud.logit_opacities[i0..i0 + LANES].try_into().unwrap();
    let mut mean = [F8::default(); 3];
    let mut quat = [F8::default(); 4];
    let mut scale = [F8::default(); 3];
    let (mut opacity, mut ln_o) = (F8::default(), F8::default());
    for l in 0..LANES {
        for c in 0..3 {
            mean[c].0[l] = means[l][c];
            scale[c].0[l] = log_s[l][c];
        }
        for c in 0..4 {
            quat[c].0[l] = quats[l][c];
        }
        // libm, one lane at a time.
        opacity.0[l] = sigmoid(logit[l]);
    }
    for l in 0..LANES {
        for sc in scale.iter_mut() {
            sc.0[l] = exp_f(sc.0[l]);
        }
        ln_o.0[l] = ln_pos(opacity.0[l] / ALPHA_MIN);
    }
    let g = geometry_lanes(pc, mean, quat, scale);
    let color = match colors {
        Some(c) => {
            let c = &c[i0 * 3..(i0 + LANES) * 3];
            let mut col = [F8::default(); 3];
            for l in 0..LANES {
                for ch in 0..3 {
                    col[ch].0[l] = c[l * 3 + ch];
                }
            }
            col
        }
        None => match cloud.sh_k() {
            1 => sh_colors::<1, 3>(cloud, pc, i0, mean),
            4 => sh_colors::<4, 12>(cloud, pc, i0, mean),
            9 => sh_colors::<9, 27>(cloud, pc, i0, mean),
            k => {
                debug_assert_eq!(k, 16);
                sh_colors::<16, 48>(cloud, pc, i0, mean)
            }
        },
    };
    // The integer radii as i32 (saturating, as `geometry`), and back as floats for the box.
    let c = F8::splat;
    let rxi = g.rx.min(c(1e9));
    let ryi = g.ry.min(c(1e9));
    let radii = [rxi.via_i32(), ryi.via_i32()];
    let var = [g.cov2d[0], g.cov2d[2]];
    let (b, has, s_cut) = box_lanes(pc, g.xy, var, radii, opacity, ln_o);
    for l in 0..LANES {
        let lane = Lane {
            ok: g.ok.get(l),
            xy: at(&g.xy, l),
            conic: at(&g.conic, l),
            depth: g.t[2].0[l],
            var: at(&var, l),
            radii: [rxi.0[l] as i32, ryi.0[l] as i32],
            color: at(&color, l),
            opacity: opacity.0[l],
            ln_o: ln_o.0[l],
        };
        let bl = at(&b, l);
        let bbox = if has.get(l) {
            [bl[0] as i32, bl[1] as i32, bl[2] as i32, bl[3] as i32]
        } else {
            EMPTY_BOX
        };
        let (s, r) = lane_record(&lane, bbox, s_cut.0[l]);
        sp[l].write(s);
        rd[l].write(r);
    }
}

/// SH colours of the block's lanes for `K` coefficients per channel (`K3 = 3 K`).
#[inline(always)]
fn sh_colors<const K: usize, const K3: usize>(
    cloud: &GaussianCloud,
    pc: &ProjCam,
    i0: usize,
    mean: [F8; 3],
) -> [F8; 3] {
    let sh = &cloud.sh[i0 * K3..(i0 + LANES) * K3];
    let mut coeffs = [F8::default(); K3];
    for l in 0..LANES {
        let c: &[f32; K3] = sh[l * K3..(l + 1) * K3].try_into().unwrap();
        for j in 0..K3 {
            coeffs[j].0[l] = c[j];
        }
    }
    sh_color_lanes(K, mean, pc.centre, &coeffs)
}
