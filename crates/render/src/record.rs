//! The screen-space record of one projected Gaussian, and the branch-free pieces that make it
//! (SH colour, pixel box, culling), shared by the one-at-a-time path ([`crate::splat`]) and the
//! eight-lane one ([`crate::prepare8`]).

use crate::cloud::GaussianCloud;
use crate::lanes::Real;
use crate::project::{ProjCam, ALPHA_MIN};
use crate::sh;

/// Hot fields of one projected Gaussian, packed for the blending loops.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[repr(C)]
pub struct Splat {
    /// Projected centre (pixels).
    pub xy: [f32; 2],
    /// Inverse 2D covariance (a, b, c): sigma = 0.5 (a dx^2 + c dy^2) + b dx dy.
    pub conic: [f32; 3],
    /// Activated opacity.
    pub opacity: f32,
    /// Sigma above which alpha is surely below 1/255 (cheap reject before `exp`).
    pub s_cut: f32,
    /// RGB colour.
    pub color: [f32; 3],
    /// View depth (camera z).
    pub depth: f32,
    /// Inclusive pixel box `[x0, y0, x1, y1]` of pixels it can reach; empty when `x1 < x0`.
    pub bbox: [i32; 4],
}

/// Box of a culled splat.
pub const EMPTY_BOX: [i32; 4] = [0, 0, -1, -1];

/// Colour of Gaussian `i` from SH: max(SH(dir)+0.5, 0); NaN when the SH value is not finite.
#[inline]
pub fn sh_color(cloud: &GaussianCloud, i: usize, centre: [f32; 3]) -> [f32; 3] {
    let k = cloud.sh_k();
    sh_color_of(
        k,
        cloud.means[i],
        centre,
        &cloud.sh[i * k * 3..(i + 1) * k * 3],
    )
}

/// [`sh_color`] from one Gaussian's `k * 3` coefficients, without branches.
#[inline(always)]
pub(crate) fn sh_color_of(k: usize, mean: [f32; 3], centre: [f32; 3], coeffs: &[f32]) -> [f32; 3] {
    sh_color_lanes(k, mean, centre, coeffs)
}

/// [`sh_color`] over [`Real`] lanes (`coeffs[j]` holds coefficient `j` of every lane).
#[inline(always)]
pub(crate) fn sh_color_lanes<T: Real>(
    k: usize,
    mean: [T; 3],
    centre: [f32; 3],
    coeffs: &[T],
) -> [T; 3] {
    let (d, _) = sh::view_dir_lanes(mean, centre);
    let mut b = [T::splat(0.0); 16];
    sh::basis_lanes(d, k, &mut b);
    let raw = sh::eval_raw_lanes(&b, k, coeffs);
    // `max` would hide a NaN; keep it so the caller skips the splat.
    let finite = raw[0].finite() & raw[1].finite() & raw[2].finite();
    let (half, zero, nan) = (T::splat(0.5), T::splat(0.0), T::splat(f32::NAN));
    [
        T::select(finite, (raw[0] + half).max(zero), nan),
        T::select(finite, (raw[1] + half).max(zero), nan),
        T::select(finite, (raw[2] + half).max(zero), nan),
    ]
}

/// What the record of one Gaussian is made from (also the lanes of [`crate::prepare8`]).
#[derive(Clone, Copy, Default)]
pub(crate) struct Lane {
    /// Kept by the projection ([`crate::project::geometry_core`]'s flag).
    pub ok: bool,
    /// Projected centre (pixels).
    pub xy: [f32; 2],
    /// Inverse 2D covariance.
    pub conic: [f32; 3],
    /// View depth.
    pub depth: f32,
    /// 2D variances (cov2d diagonal).
    pub var: [f32; 2],
    /// Reference radii.
    pub radii: [i32; 2],
    /// RGB colour (NaN when the SH value is not finite).
    pub color: [f32; 3],
    /// Activated opacity.
    pub opacity: f32,
    /// ln(opacity / ALPHA_MIN) (libm; computed for every Gaussian, used when opacity >= ALPHA_MIN).
    pub ln_o: f32,
}

/// Pixel box and `s_cut` of a lane, without branches: `EMPTY_BOX` when it reaches no pixel.
#[inline(always)]
pub(crate) fn lane_box(pc: &ProjCam, l: &Lane) -> ([i32; 4], f32) {
    let radii = [l.radii[0] as f32, l.radii[1] as f32];
    let (b, has, s_cut) = box_lanes(pc, l.xy, l.var, radii, l.opacity, l.ln_o);
    let b = [b[0] as i32, b[1] as i32, b[2] as i32, b[3] as i32];
    (if has { b } else { EMPTY_BOX }, s_cut)
}

/// The box bounds `[x0, y0, x1, y1]` (floats), whether the splat reaches a pixel, and `s_cut`,
/// over [`Real`] lanes; `radii` are the integer radii as floats.
#[inline(always)]
pub(crate) fn box_lanes<T: Real>(
    pc: &ProjCam,
    xy: [T; 2],
    var: [T; 2],
    radii: [T; 2],
    opacity: T,
    ln_o: T,
) -> ([T; 4], T::Mask, T) {
    let c = T::splat;
    let (w, h) = (pc.w as i32, pc.h as i32);
    // alpha = o exp(-s) >= 1/255  <=>  s <= ln(255 o); the margin keeps the test conservative in f32.
    let s_max = ln_o + c(1e-3);
    let ex = ((c(2.0) * s_max * var[0]).sqrt() * c(1.0001) + c(1e-3)).min(radii[0]);
    let ey = ((c(2.0) * s_max * var[1]).sqrt() * c(1.0001) + c(1e-3)).min(radii[1]);
    // Pixel j is sampled at j + 0.5.
    let x0 = (xy[0] - ex - c(0.5)).ceil().max(c(0.0));
    let x1 = (xy[0] + ex - c(0.5)).floor().min(c((w - 1) as f32));
    let y0 = (xy[1] - ey - c(0.5)).ceil().max(c(0.0));
    let y1 = (xy[1] + ey - c(0.5)).floor().min(c((h - 1) as f32));
    let reach = opacity.ge(c(ALPHA_MIN));
    let has = reach & x0.le(x1) & y0.le(y1);
    ([x0, y0, x1, y1], has, T::select(reach, s_max, c(0.0)))
}

/// The record and reference radii of a lane (the culled record when it is not usable).
#[inline(always)]
pub(crate) fn lane_record(l: &Lane, bbox: [i32; 4], s_cut: f32) -> (Splat, [i32; 2]) {
    let usable = l.ok && l.color.iter().all(|c| c.is_finite()) && l.opacity.is_finite();
    if !usable {
        let culled = Splat {
            bbox: EMPTY_BOX,
            ..Default::default()
        };
        return (culled, [0, 0]);
    }
    let sp = Splat {
        xy: l.xy,
        conic: l.conic,
        opacity: l.opacity,
        s_cut,
        color: l.color,
        depth: l.depth,
        bbox,
    };
    (sp, l.radii)
}
