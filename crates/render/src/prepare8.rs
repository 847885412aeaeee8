//! Eight Gaussians at a time: the projection, SH colour and pixel box of `splat::prepare` over
//! a block of lanes, each step a loop over the block.
//!
//! Every lane runs the same straight-line per-Gaussian code as the one-at-a-time path
//! ([`geometry_core`], [`sh_color_of`], [`lane_box`]; no early exits, no fast-math), so the
//! records are bit-identical to it. Grouping puts a block's libm calls (`exp`, `ln`) back to
//! back and lets the out-of-order core overlap the independent Gaussians; LLVM vectorises only
//! small parts of the loops (a full SoA version over 8-wide vectors is still to be done).

use std::mem::MaybeUninit;

use crate::cloud::{sigmoid, GaussianCloud};
use crate::project::{geometry_core, ProjCam, ALPHA_MIN};
use crate::splat::{lane_box, lane_record, sh_color_of, Lane, Splat};

/// Gaussians per block.
pub(crate) const LANES: usize = 8;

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
    // libm calls, one lane at a time.
    let mut scale = [[0.0f32; 3]; LANES];
    let mut opacity = [0.0f32; LANES];
    let mut ln_o = [0.0f32; LANES];
    for l in 0..LANES {
        let ls = log_s[l];
        scale[l] = [ls[0].exp(), ls[1].exp(), ls[2].exp()];
        opacity[l] = sigmoid(logit[l]);
        ln_o[l] = (opacity[l] / ALPHA_MIN).ln();
    }
    let mut lanes = [Lane::default(); LANES];
    for l in 0..LANES {
        let (g, ok) = geometry_core(pc, means[l], quats[l], scale[l]);
        lanes[l] = Lane {
            ok,
            xy: g.xy,
            conic: g.conic,
            depth: g.t[2],
            var: [g.cov2d[0], g.cov2d[2]],
            radii: g.radii,
            color: [0.0; 3],
            opacity: opacity[l],
            ln_o: ln_o[l],
        };
    }
    match colors {
        Some(c) => {
            let c = &c[i0 * 3..(i0 + LANES) * 3];
            for (l, lane) in lanes.iter_mut().enumerate() {
                lane.color = [c[l * 3], c[l * 3 + 1], c[l * 3 + 2]];
            }
        }
        None => match cloud.sh_k() {
            1 => sh_colors::<1>(cloud, pc, i0, &mut lanes),
            4 => sh_colors::<4>(cloud, pc, i0, &mut lanes),
            9 => sh_colors::<9>(cloud, pc, i0, &mut lanes),
            k => {
                debug_assert_eq!(k, 16);
                sh_colors::<16>(cloud, pc, i0, &mut lanes)
            }
        },
    }
    let mut boxes = [([0i32; 4], 0.0f32); LANES];
    for l in 0..LANES {
        boxes[l] = lane_box(pc, &lanes[l]);
    }
    for l in 0..LANES {
        let (s, r) = lane_record(&lanes[l], boxes[l].0, boxes[l].1);
        sp[l].write(s);
        rd[l].write(r);
    }
}

/// SH colours of the block's lanes for `K` coefficients per channel.
#[inline(always)]
fn sh_colors<const K: usize>(
    cloud: &GaussianCloud,
    pc: &ProjCam,
    i0: usize,
    lanes: &mut [Lane; LANES],
) {
    let means: &[[f32; 3]; LANES] = cloud.means[i0..i0 + LANES].try_into().unwrap();
    let sh = &cloud.sh[i0 * K * 3..(i0 + LANES) * K * 3];
    for l in 0..LANES {
        let c = &sh[l * K * 3..(l + 1) * K * 3];
        lanes[l].color = sh_color_of(K, means[l], pc.centre, c);
    }
}
