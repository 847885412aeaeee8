//! Per-Gaussian screen-space records used by the blending kernels, and their preparation.

use std::mem::MaybeUninit;

use rayon::prelude::*;

use crate::cloud::{sigmoid, GaussianCloud};
use crate::pool;
use crate::project::{geometry, ProjCam, ALPHA_MIN};
use crate::sh;
use crate::uninit;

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

/// Where per-Gaussian colours come from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ColorSource {
    /// Evaluated from the cloud's SH at the view direction.
    Sh,
    /// Given per Gaussian by the caller.
    Precomputed,
}

/// Projection of every Gaussian: packed splats and the reference radii.
pub struct Prepared {
    /// One record per Gaussian (culled ones have an empty box and zero opacity).
    pub splats: Vec<Splat>,
    /// Radii per axis as in gsplat (0 when culled).
    pub radii: Vec<[i32; 2]>,
}

/// Colour of Gaussian `i` from SH: max(SH(dir)+0.5, 0); NaN when the SH value is not finite.
#[inline]
pub fn sh_color(cloud: &GaussianCloud, i: usize, centre: [f32; 3]) -> [f32; 3] {
    let k = cloud.sh_k();
    let (d, _) = sh::view_dir(cloud.means[i], centre);
    let mut b = [0.0f32; 16];
    sh::basis(d, k, &mut b);
    let raw = sh::eval_raw(&b, k, &cloud.sh[i * k * 3..(i + 1) * k * 3]);
    if !raw.iter().all(|v| v.is_finite()) {
        // `max` would hide a NaN; keep it so the caller skips the splat.
        return [f32::NAN; 3];
    }
    [
        (raw[0] + 0.5).max(0.0),
        (raw[1] + 0.5).max(0.0),
        (raw[2] + 0.5).max(0.0),
    ]
}

/// Projects all Gaussians in parallel; `colors` (N*3) replaces SH colours when given.
pub fn prepare(cloud: &GaussianCloud, pc: &ProjCam, colors: Option<&[f32]>) -> Prepared {
    let n = cloud.len();
    // `prepare_chunk` writes every record, so the (recycled) buffers start uninitialised.
    let mut splats = pool::SPLATS.take_uninit(n);
    let mut radii = pool::RADII.take_uninit(n);
    #[cfg(target_arch = "x86_64")]
    let fast =
        std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma");
    splats
        .par_chunks_mut(256)
        .zip(radii.par_chunks_mut(256))
        .enumerate()
        .for_each(|(ci, (sp, rd))| {
            let i0 = ci * 256;
            #[cfg(target_arch = "x86_64")]
            if fast {
                // SAFETY: the CPU supports AVX2 and FMA (checked above).
                unsafe { prepare_chunk_avx2(cloud, pc, colors, i0, sp, rd) };
                return;
            }
            prepare_chunk(cloud, pc, colors, i0, sp, rd);
        });
    // SAFETY: the chunks cover 0..n and `prepare_chunk` writes each of their elements.
    unsafe {
        Prepared {
            splats: uninit::assume_init(splats),
            radii: uninit::assume_init(radii),
        }
    }
}

/// [`prepare_chunk`] compiled for AVX2 + FMA (inline rounding, wider matrix code; Rust does not
/// contract `a * b + c`, so the results are the same as the portable build).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn prepare_chunk_avx2(
    cloud: &GaussianCloud,
    pc: &ProjCam,
    colors: Option<&[f32]>,
    i0: usize,
    sp: &mut [MaybeUninit<Splat>],
    rd: &mut [MaybeUninit<[i32; 2]>],
) {
    prepare_chunk(cloud, pc, colors, i0, sp, rd);
}

/// Projects Gaussians `i0..i0 + sp.len()` into `sp` and `rd`.
#[inline(always)]
fn prepare_chunk(
    cloud: &GaussianCloud,
    pc: &ProjCam,
    colors: Option<&[f32]>,
    i0: usize,
    sp: &mut [MaybeUninit<Splat>],
    rd: &mut [MaybeUninit<[i32; 2]>],
) {
    for (j, (s, r)) in sp.iter_mut().zip(rd.iter_mut()).enumerate() {
        let (a, b) = prepare_one(cloud, pc, colors, i0 + j);
        s.write(a);
        r.write(b);
    }
}

/// Splat record and reference radii of Gaussian `i`.
#[inline(always)]
fn prepare_one(
    cloud: &GaussianCloud,
    pc: &ProjCam,
    colors: Option<&[f32]>,
    i: usize,
) -> (Splat, [i32; 2]) {
    let (w, h) = (pc.w as i32, pc.h as i32);
    let culled = (
        Splat {
            bbox: EMPTY_BOX,
            ..Default::default()
        },
        [0, 0],
    );
    let Some(g) = geometry(pc, cloud.means[i], cloud.quats[i], cloud.log_scales[i]) else {
        return culled;
    };
    let color = match colors {
        Some(c) => [c[i * 3], c[i * 3 + 1], c[i * 3 + 2]],
        None => sh_color(cloud, i, pc.centre),
    };
    let opacity = sigmoid(cloud.logit_opacities[i]);
    if !(color.iter().all(|c| c.is_finite()) && opacity.is_finite()) {
        return culled;
    }
    let mut sp = Splat {
        xy: g.xy,
        conic: g.conic,
        opacity,
        s_cut: 0.0,
        color,
        depth: g.t[2],
        bbox: EMPTY_BOX,
    };
    // alpha = o exp(-s) >= 1/255  <=>  s <= ln(255 o); the margin keeps the test conservative in f32.
    if opacity >= ALPHA_MIN {
        let s_max = (opacity / ALPHA_MIN).ln() + 1e-3;
        sp.s_cut = s_max;
        let ex = ((2.0 * s_max * g.cov2d[0]).sqrt() * 1.0001 + 1e-3).min(g.radii[0] as f32);
        let ey = ((2.0 * s_max * g.cov2d[2]).sqrt() * 1.0001 + 1e-3).min(g.radii[1] as f32);
        // Pixel j is sampled at j + 0.5.
        let x0 = (g.xy[0] - ex - 0.5).ceil().max(0.0);
        let x1 = (g.xy[0] + ex - 0.5).floor().min((w - 1) as f32);
        let y0 = (g.xy[1] - ey - 0.5).ceil().max(0.0);
        let y1 = (g.xy[1] + ey - 0.5).floor().min((h - 1) as f32);
        if x0 <= x1 && y0 <= y1 {
            sp.bbox = [x0 as i32, y0 as i32, x1 as i32, y1 as i32];
        }
    }
    (sp, g.radii)
}
