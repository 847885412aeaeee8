//! Per-Gaussian screen-space records used by the blending kernels, and their preparation.

use std::mem::MaybeUninit;

use rayon::prelude::*;

use crate::cloud::{sigmoid, GaussianCloud};
use crate::fastmath::{exp_f, ln_pos};
use crate::pool;
use crate::prepare8::{prepare8, LANES};
use crate::project::{geometry_core, ProjCam, ALPHA_MIN};
use crate::record::{lane_box, lane_record, Lane};
pub use crate::record::{sh_color, Splat, EMPTY_BOX};
use crate::uninit;

/// Splat records of [`prepare`], recycled between calls ([`pool`]).
pub static SPLATS: pool::VecPool<Splat> = pool::VecPool::new();
/// Reference radii of [`prepare`], recycled between calls.
pub static RADII: pool::VecPool<[i32; 2]> = pool::VecPool::new();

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

/// Projects all Gaussians in parallel; `colors` (N*3) replaces SH colours when given.
pub fn prepare(cloud: &GaussianCloud, pc: &ProjCam, colors: Option<&[f32]>) -> Prepared {
    let n = cloud.len();
    // `prepare_chunk` writes every record, so the (recycled) buffers start uninitialised.
    let mut splats = SPLATS.take_uninit(n);
    let mut radii = RADII.take_uninit(n);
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
    let full = sp.len() / LANES * LANES;
    for (b, (s8, r8)) in sp[..full]
        .chunks_exact_mut(LANES)
        .zip(rd[..full].chunks_exact_mut(LANES))
        .enumerate()
    {
        prepare8(cloud, pc, colors, i0 + b * LANES, s8, r8);
    }
    for (j, (s, r)) in sp.iter_mut().zip(rd.iter_mut()).enumerate().skip(full) {
        let (a, b) = prepare_one(cloud, pc, colors, i0 + j);
        s.write(a);
        r.write(b);
    }
}

/// Splat record and reference radii of Gaussian `i`.
#[inline(always)]
pub(crate) fn prepare_one(
    cloud: &GaussianCloud,
    pc: &ProjCam,
    colors: Option<&[f32]>,
    i: usize,
) -> (Splat, [i32; 2]) {
    let ls = cloud.log_scales[i];
    let scale = [exp_f(ls[0]), exp_f(ls[1]), exp_f(ls[2])];
    let (g, ok) = geometry_core(pc, cloud.means[i], cloud.quats[i], scale);
    let color = match colors {
        Some(c) => [c[i * 3], c[i * 3 + 1], c[i * 3 + 2]],
        None => sh_color(cloud, i, pc.centre),
    };
    let opacity = sigmoid(cloud.logit_opacities[i]);
    let lane = Lane {
        ok,
        xy: g.xy,
        conic: g.conic,
        depth: g.t[2],
        var: [g.cov2d[0], g.cov2d[2]],
        radii: g.radii,
        color,
        opacity,
        ln_o: ln_pos(opacity / ALPHA_MIN),
    };
    let (b, s_cut) = lane_box(pc, &lane);
    lane_record(&lane, b, s_cut)
}

#[cfg(test)]
mod lane_tests {
    use super::{prepare, prepare_one};
    use crate::cloud::GaussianCloud;
    use crate::project::ProjCam;
    use crate::scene::front_camera;

    /// Blocks of 8 give the same records, bit for bit, as the one-at-a-time path, for every SH
    /// degree, given colours, and culled or unusable Gaussians among the lanes.
    #[test]
    fn blocks_match_one_at_a_time() {
        let cam = front_camera(96, 80).unwrap();
        let pc = ProjCam::new(&cam);
        let mut seed = 7u64;
        let mut rnd = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 40) as f32 / (1u64 << 24) as f32) * 2.0 - 1.0
        };
        for degree in 0..=3u32 {
            let mut cloud = GaussianCloud::new(degree);
            let k3 = cloud.sh_k() * 3;
            for i in 0..37 {
                let mut mean = [0.5 * rnd(), 0.8 * rnd(), 0.3 * rnd()];
                let mut log_scale = [-4.0 + rnd(), -4.0 + rnd(), -5.0 + rnd()];
                let mut quat = [rnd(), rnd(), rnd(), rnd()];
                let mut sh: Vec<f32> = (0..k3).map(|_| rnd()).collect();
                match i % 9 {
                    1 => mean[2] = -40.0,        // behind the camera
                    2 => log_scale[0] = 200.0,   // overflowing scale
                    3 => quat = [0.0; 4],        // no rotation
                    4 => sh[0] = f32::NAN,       // unusable colour
                    5 => mean[0] = 50.0,         // off screen
                    6 => log_scale = [-30.0; 3], // tiny
                    _ => {}
                }
                cloud.push(mean, quat, log_scale, 3.0 * rnd(), &sh).unwrap();
            }
            let colors: Vec<f32> = (0..cloud.len() * 3).map(|_| rnd()).collect();
            for cols in [None, Some(&colors[..])] {
                let p = prepare(&cloud, &pc, cols);
                let seen = p.splats.iter().filter(|s| s.bbox[2] >= s.bbox[0]).count();
                assert!(seen >= 10, "degree {degree}: only {seen} visible");
                for i in 0..cloud.len() {
                    let (s, r) = prepare_one(&cloud, &pc, cols, i);
                    let bits = |s: &super::Splat| {
                        let f = [s.xy[0], s.xy[1], s.conic[0], s.conic[1], s.conic[2]];
                        let g = [
                            s.opacity, s.s_cut, s.color[0], s.color[1], s.color[2], s.depth,
                        ];
                        (f.map(f32::to_bits), g.map(f32::to_bits), s.bbox)
                    };
                    assert_eq!(bits(&p.splats[i]), bits(&s), "degree {degree} gaussian {i}");
                    assert_eq!(p.radii[i], r, "degree {degree} gaussian {i}");
                }
            }
        }
    }
}
