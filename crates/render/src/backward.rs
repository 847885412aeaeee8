//! Back-to-front gradient pass of the blend, one tile per task, one gradient slot per
//! (tile, splat) intersection so the later per-Gaussian reduce runs in a fixed order and the
//! result does not depend on the number of threads.

use std::mem::MaybeUninit;

use rayon::prelude::*;

use crate::cpu::{self, Level};
use crate::fastmath::exp_neg;
use crate::forward::{prefetch, Spans, PREFETCH};
use crate::pool;
use crate::project::{ALPHA_MAX, ALPHA_MIN};
use crate::splat::Splat;
use crate::tiles::{TileBins, TILE, TILE_PX};
use crate::uninit;

/// Screen-space gradient of one splat within one tile.
#[derive(Clone, Copy, Debug, Default)]
pub struct SlotGrad {
    /// dL/d(projected centre).
    pub xy: [f32; 2],
    /// dL/d(conic a, b, c).
    pub conic: [f32; 3],
    /// dL/d(activated opacity).
    pub opacity: f32,
    /// dL/d(colour).
    pub color: [f32; 3],
}

/// Per-intersection gradients of the backward blend, recycled between calls ([`pool`]).
pub static SLOTS: pool::VecPool<SlotGrad> = pool::VecPool::new();

/// Inputs of the backward blend shared by all tiles.
pub struct BlendGrads<'a> {
    /// Splats of the forward pass.
    pub splats: &'a [Splat],
    /// Tile lists of the forward pass.
    pub bins: &'a TileBins,
    /// Final transmittance per pixel, row-major.
    pub t_final: &'a [f32],
    /// One past the last blended list index per pixel, row-major.
    pub last: &'a [u32],
    /// Image width.
    pub width: usize,
    /// Image height.
    pub height: usize,
    /// Background colour.
    pub background: [f32; 3],
    /// dL/drgb `[H*W*3]`.
    pub dl_drgb: &'a [f32],
    /// dL/dalpha `[H*W]`.
    pub dl_dalpha: &'a [f32],
}

/// Runs the blend backward for all tiles; returns one gradient per intersection slot.
pub fn blend_backward(ctx: &BlendGrads) -> Vec<SlotGrad> {
    let bins = ctx.bins;
    // Every slot is written by its tile below, so the buffer starts uninitialised.
    let mut slots = SLOTS.take_uninit(bins.gids.len());
    let mut parts: Vec<&mut [MaybeUninit<SlotGrad>]> = Vec::with_capacity(bins.n_tiles());
    let mut rest: &mut [MaybeUninit<SlotGrad>] = &mut slots;
    for t in 0..bins.n_tiles() {
        let len = (bins.offsets[t + 1] - bins.offsets[t]) as usize;
        let (head, tail) = rest.split_at_mut(len);
        parts.push(head);
        rest = tail;
    }
    parts
        .into_par_iter()
        .enumerate()
        .for_each(|(tile, out)| tile_backward(ctx, tile, out));
    // SAFETY: the tiles partition the slots and `tile_backward` writes each of its slots.
    unsafe { uninit::assume_init(slots) }
}

/// Pixels per gradient chunk (one AVX2 vector).
const LANES: usize = 8;

/// Per-tile running state of the backward pass, structure of arrays.
struct Acc {
    t: [f32; TILE_PX],
    buf: [[f32; TILE_PX]; 3],
    v: [[f32; TILE_PX]; 3],
    tail: [f32; TILE_PX],
    last: [u32; TILE_PX],
}

/// Per-lane partial gradient sums of one splat in one tile (reduced in a fixed order).
#[derive(Clone, Copy)]
struct LaneGrad {
    xy: [[f32; LANES]; 2],
    conic: [[f32; LANES]; 3],
    opacity: [f32; LANES],
    color: [[f32; LANES]; 3],
}

impl LaneGrad {
    const ZERO: LaneGrad = LaneGrad {
        xy: [[0.0; LANES]; 2],
        conic: [[0.0; LANES]; 3],
        opacity: [0.0; LANES],
        color: [[0.0; LANES]; 3],
    };
}

#[inline(always)]
fn lane_sum(v: &[f32; LANES]) -> f32 {
    ((v[0] + v[4]) + (v[1] + v[5])) + ((v[2] + v[6]) + (v[3] + v[7]))
}

fn tile_backward(ctx: &BlendGrads, tile: usize, out: &mut [MaybeUninit<SlotGrad>]) {
    #[cfg(target_arch = "x86_64")]
    match cpu::level() {
        // SAFETY: `level` checked that the CPU supports the build's features.
        Level::Avx512 => unsafe { return tile_backward_avx512(ctx, tile, out) },
        // SAFETY: as above.
        Level::Avx2 => unsafe { return tile_backward_avx2(ctx, tile, out) },
        Level::Portable => {}
    }
    tile_backward_impl(ctx, tile, out);
}

/// [`tile_backward_impl`] compiled for AVX-512F/VL (more registers, same arithmetic).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512vl,avx2,fma")]
unsafe fn tile_backward_avx512(ctx: &BlendGrads, tile: usize, out: &mut [MaybeUninit<SlotGrad>]) {
    tile_backward_impl(ctx, tile, out);
}

/// [`tile_backward_impl`] compiled for AVX2 + FMA (Rust does not contract `a * b + c`, so the
/// arithmetic is the same as the portable build).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn tile_backward_avx2(ctx: &BlendGrads, tile: usize, out: &mut [MaybeUninit<SlotGrad>]) {
    tile_backward_impl(ctx, tile, out);
}

#[allow(clippy::needless_range_loop)] // row index addresses several per-row arrays
#[inline(always)]
fn tile_backward_impl(ctx: &BlendGrads, tile: usize, out: &mut [MaybeUninit<SlotGrad>]) {
    let bins = ctx.bins;
    let ox = (tile % bins.tiles_x) * TILE;
    let oy = (tile / bins.tiles_x) * TILE;
    let mut acc = Acc {
        t: [0.0; TILE_PX],
        buf: [[0.0; TILE_PX]; 3],
        v: [[0.0; TILE_PX]; 3],
        tail: [0.0; TILE_PX],
        last: [0; TILE_PX],
    };
    let mut row_max = [0u32; TILE];
    let bg = ctx.background;
    for ly in 0..TILE {
        for lx in 0..TILE {
            let (x, y) = (ox + lx, oy + ly);
            if x >= ctx.width || y >= ctx.height {
                continue;
            }
            let i = ly * TILE + lx;
            let p = y * ctx.width + x;
            let v = [
                ctx.dl_drgb[p * 3],
                ctx.dl_drgb[p * 3 + 1],
                ctx.dl_drgb[p * 3 + 2],
            ];
            let tf = ctx.t_final[p];
            acc.t[i] = tf;
            acc.last[i] = ctx.last[p];
            for ch in 0..3 {
                acc.v[ch][i] = v[ch];
            }
            // T_final (dL/dalpha - bg . dL/drgb): the part of dL/dalpha_i scaled by 1/(1-alpha_i).
            acc.tail[i] = tf * (ctx.dl_dalpha[p] - (bg[0] * v[0] + bg[1] * v[1] + bg[2] * v[2]));
            row_max[ly] = row_max[ly].max(ctx.last[p]);
        }
    }
    let mut pcx = [0.0f32; TILE];
    for (j, p) in pcx.iter_mut().enumerate() {
        *p = (ox + j) as f32 + 0.5;
    }
    let max_last = row_max.iter().copied().max().unwrap_or(0);
    let lo = bins.offsets[tile] as usize;
    let gids = &bins.gids[lo..lo + max_last as usize];
    for o in &mut out[max_last as usize..] {
        o.write(SlotGrad::default());
    }
    for (k, &gid) in gids.iter().enumerate().rev() {
        if k >= PREFETCH {
            prefetch(&ctx.splats[gids[k - PREFETCH] as usize]);
        }
        let sp = &ctx.splats[gid as usize];
        let Some(spans) = Spans::new(sp, ox, oy) else {
            out[k].write(SlotGrad::default());
            continue;
        };
        let mut lg = LaneGrad::ZERO;
        let mut any = false;
        let k32 = k as u32;
        let narrow = spans.narrow(LANES);
        if let Some((xa, xb)) = narrow.filter(|&(xa, xb)| xb - xa < HALF) {
            // Box at most 4 columns wide: two rows share one 8-lane chunk (as forward).
            let o0 = xa.min(TILE - HALF);
            let run = |last: &[u32; TILE_PX], ly: usize| {
                k32 < row_max[ly] && hit(&last[ly * TILE..], xa, xb, k32)
            };
            let mut ly = spans.y0;
            while ly <= spans.y1 {
                let run0 = run(&acc.last, ly);
                if ly < spans.y1 && run0 && run(&acc.last, ly + 1) {
                    any = true;
                    grad_pair(sp, &mut acc, &pcx, oy, ly, o0, xa, xb, k32, &mut lg);
                    ly += 2;
                    continue;
                }
                if run0 {
                    any = true;
                    let dy = sp.xy[1] - ((oy + ly) as f32 + 0.5);
                    let o8 = xa.min(TILE - LANES);
                    grad_lanes(sp, &mut acc, &pcx, o8, xa, xb, k32, dy, ly * TILE, &mut lg);
                }
                ly += 1;
            }
        } else {
            for ly in spans.y0..=spans.y1 {
                if k32 >= row_max[ly] {
                    continue;
                }
                let dy = sp.xy[1] - ((oy + ly) as f32 + 0.5);
                if let Some((xa, xb)) = narrow {
                    // As in the forward pass: the box columns as mask, no per-row span. Skipped
                    // when no box pixel of the row blended this splat (adds only zeros).
                    let base = ly * TILE;
                    if !hit(&acc.last[base..], xa, xb, k32) {
                        continue;
                    }
                    any = true;
                    let o0 = xa.min(TILE - LANES);
                    grad_lanes(sp, &mut acc, &pcx, o0, xa, xb, k32, dy, base, &mut lg);
                    continue;
                }
                let Some((xa, xb)) = spans.row(sp, dy) else {
                    continue;
                };
                any = true;
                let base = ly * TILE;
                // Chunks where no pixel of the span blended this splat add only zeros: skipped.
                if xb - xa < LANES {
                    if hit(&acc.last[base..], xa, xb, k32) {
                        let o0 = xa.min(TILE - LANES);
                        grad_lanes(sp, &mut acc, &pcx, o0, xa, xb, k32, dy, base, &mut lg);
                    }
                } else {
                    if hit(&acc.last[base..], xa, LANES - 1, k32) {
                        grad_lanes(sp, &mut acc, &pcx, 0, xa, xb, k32, dy, base, &mut lg);
                    }
                    if hit(&acc.last[base..], LANES, xb, k32) {
                        grad_lanes(sp, &mut acc, &pcx, LANES, xa, xb, k32, dy, base, &mut lg);
                    }
                }
            }
        }
        out[k].write(if !any {
            SlotGrad::default()
        } else {
            SlotGrad {
                xy: [lane_sum(&lg.xy[0]), lane_sum(&lg.xy[1])],
                conic: [
                    lane_sum(&lg.conic[0]),
                    lane_sum(&lg.conic[1]),
                    lane_sum(&lg.conic[2]),
                ],
                opacity: lane_sum(&lg.opacity),
                color: [
                    lane_sum(&lg.color[0]),
                    lane_sum(&lg.color[1]),
                    lane_sum(&lg.color[2]),
                ],
            }
        });
    }
}

/// Half a chunk: the columns per row when two rows share one chunk.
const HALF: usize = LANES / 2;

/// [`grad_lanes`] over two rows at once: lanes 0..4 are columns `o0..o0 + 4` of row `ly`,
/// lanes 4..8 the same columns of row `ly + 1` (same per-pixel operations).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn grad_pair(
    sp: &Splat,
    acc: &mut Acc,
    pcx: &[f32; TILE],
    oy: usize,
    ly: usize,
    o0: usize,
    xa: usize,
    xb: usize,
    k32: u32,
    lg: &mut LaneGrad,
) {
    let [a, b, c] = sp.conic;
    let o = sp.opacity;
    let s_cut = sp.s_cut;
    let x = sp.xy[0];
    let col = sp.color;
    let dy0 = sp.xy[1] - ((oy + ly) as f32 + 0.5);
    let dy1 = sp.xy[1] - ((oy + ly + 1) as f32 + 0.5);
    let (xa, wd) = ((xa - o0) as u32, (xb - xa) as u32);
    let q0 = ly * TILE + o0;
    let q1 = q0 + TILE;
    macro_rules! gather {
        ($e:expr) => {{
            let mut v = [Default::default(); LANES];
            v[..HALF].copy_from_slice(&$e[q0..q0 + HALF]);
            v[HALF..].copy_from_slice(&$e[q1..q1 + HALF]);
            v
        }};
    }
    macro_rules! scatter {
        ($e:expr, $v:expr) => {{
            $e[q0..q0 + HALF].copy_from_slice(&$v[..HALF]);
            $e[q1..q1 + HALF].copy_from_slice(&$v[HALF..]);
        }};
    }
    let mut t: [f32; LANES] = gather!(acc.t);
    let tail: [f32; LANES] = gather!(acc.tail);
    let last: [u32; LANES] = gather!(acc.last);
    let (v0, v1, v2): ([f32; LANES], [f32; LANES], [f32; LANES]) =
        (gather!(acc.v[0]), gather!(acc.v[1]), gather!(acc.v[2]));
    let (mut b0, mut b1, mut b2): ([f32; LANES], [f32; LANES], [f32; LANES]) = (
        gather!(acc.buf[0]),
        gather!(acc.buf[1]),
        gather!(acc.buf[2]),
    );
    let (mut dyv, mut pxv, mut colv) = ([dy0; LANES], [0.0f32; LANES], [0u32; LANES]);
    let pc4 = &pcx[o0..o0 + HALF];
    for j in 0..HALF {
        dyv[HALF + j] = dy1;
        pxv[j] = pc4[j];
        pxv[HALF + j] = pc4[j];
        colv[j] = j as u32;
        colv[HALF + j] = j as u32;
    }
    for j in 0..LANES {
        let dy = dyv[j];
        let cyy = c * dy * dy;
        let dx = x - pxv[j];
        let s = 0.5 * (a * dx * dx + cyy) + b * dx * dy;
        let vis = exp_neg(s.min(s_cut));
        let ov = o * vis;
        let alpha0 = ov.min(ALPHA_MAX);
        let inside = colv[j].wrapping_sub(xa) <= wd;
        let ok = inside & (k32 < last[j]) & (s >= 0.0) & (s <= s_cut) & (alpha0 >= ALPHA_MIN);
        let alpha = if ok { alpha0 } else { 0.0 };
        let ra = 1.0 / (1.0 - alpha);
        let tj = t[j] * ra;
        let w = alpha * tj;
        let (c0, c1, c2) = (v0[j], v1[j], v2[j]);
        let v_alpha = (col[0] * tj - b0[j] * ra) * c0
            + (col[1] * tj - b1[j] * ra) * c1
            + (col[2] * tj - b2[j] * ra) * c2
            + tail[j] * ra;
        // The masked dL/drgb (w = 0 there) instead of a masked sum, which would compile to
        // masked stores; a non-finite dL/drgb of a pixel the splat does not reach stays out.
        let (m0, m1, m2) = if ok { (c0, c1, c2) } else { (0.0, 0.0, 0.0) };
        lg.color[0][j] += w * m0;
        lg.color[1][j] += w * m1;
        lg.color[2][j] += w * m2;
        // Unconditional: where !ok, alpha = 0 makes w = 0 and tj = t[j] exactly, so these
        // equal the selects (which compile to masked stores, slow on AMD cores).
        b0[j] += col[0] * w;
        b1[j] += col[1] * w;
        b2[j] += col[2] * w;
        t[j] = tj;
        let gv = ok & (ov <= ALPHA_MAX);
        let va = if gv { v_alpha } else { 0.0 };
        let v_sigma = -o * vis * va;
        lg.opacity[j] += vis * va;
        lg.conic[0][j] += 0.5 * dx * dx * v_sigma;
        lg.conic[1][j] += dx * dy * v_sigma;
        lg.conic[2][j] += 0.5 * dy * dy * v_sigma;
        lg.xy[0][j] += v_sigma * (a * dx + b * dy);
        lg.xy[1][j] += v_sigma * (b * dx + c * dy);
    }
    scatter!(acc.t, t);
    scatter!(acc.buf[0], b0);
    scatter!(acc.buf[1], b1);
    scatter!(acc.buf[2], b2);
}

/// Whether a pixel of `row[lo..=hi]` blended list entry `k32` (chunks where none did add only
/// zeros and are skipped).
#[inline(always)]
fn hit(row: &[u32], lo: usize, hi: usize, k32: u32) -> bool {
    row[lo..=hi].iter().any(|&l| k32 < l)
}

/// Gradient contributions of one splat over the pixels `xa..=xb` of one tile row that lie in
/// columns `o0..o0 + LANES`, branch-free across the lanes (pixels are independent).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn grad_lanes(
    sp: &Splat,
    acc: &mut Acc,
    pcx: &[f32; TILE],
    o0: usize,
    xa: usize,
    xb: usize,
    k32: u32,
    dy: f32,
    base: usize,
    lg: &mut LaneGrad,
) {
    let [a, b, c] = sp.conic;
    let o = sp.opacity;
    let s_cut = sp.s_cut;
    let x = sp.xy[0];
    let col = sp.color;
    let cyy = c * dy * dy;
    let (xa, wd) = (xa.wrapping_sub(o0) as u32, (xb - xa) as u32);
    let q = base + o0;
    let pcx = &pcx[o0..o0 + LANES];
    let t = &mut acc.t[q..q + LANES];
    let tail = &acc.tail[q..q + LANES];
    let last = &acc.last[q..q + LANES];
    let [v0, v1, v2] = &acc.v;
    let (v0, v1, v2) = (&v0[q..q + LANES], &v1[q..q + LANES], &v2[q..q + LANES]);
    let [b0, b1, b2] = &mut acc.buf;
    let (b0, b1, b2) = (
        &mut b0[q..q + LANES],
        &mut b1[q..q + LANES],
        &mut b2[q..q + LANES],
    );
    for j in 0..LANES {
        let dx = x - pcx[j];
        let s = 0.5 * (a * dx * dx + cyy) + b * dx * dy;
        // Lanes beyond s_cut are discarded; the cap keeps exp away from subnormals.
        let vis = exp_neg(s.min(s_cut));
        let ov = o * vis;
        let alpha0 = ov.min(ALPHA_MAX);
        let inside = (j as u32).wrapping_sub(xa) <= wd;
        let ok = inside & (k32 < last[j]) & (s >= 0.0) & (s <= s_cut) & (alpha0 >= ALPHA_MIN);
        let alpha = if ok { alpha0 } else { 0.0 };
        let ra = 1.0 / (1.0 - alpha);
        let tj = t[j] * ra;
        let w = alpha * tj;
        let (c0, c1, c2) = (v0[j], v1[j], v2[j]);
        let v_alpha = (col[0] * tj - b0[j] * ra) * c0
            + (col[1] * tj - b1[j] * ra) * c1
            + (col[2] * tj - b2[j] * ra) * c2
            + tail[j] * ra;
        // The masked dL/drgb (w = 0 there) instead of a masked sum, which would compile to
        // masked stores; a non-finite dL/drgb of a pixel the splat does not reach stays out.
        let (m0, m1, m2) = if ok { (c0, c1, c2) } else { (0.0, 0.0, 0.0) };
        lg.color[0][j] += w * m0;
        lg.color[1][j] += w * m1;
        lg.color[2][j] += w * m2;
        // Unconditional: where !ok, alpha = 0 makes w = 0 and tj = t[j] exactly, so these
        // equal the selects (which compile to masked stores, slow on AMD cores).
        b0[j] += col[0] * w;
        b1[j] += col[1] * w;
        b2[j] += col[2] * w;
        t[j] = tj;
        let gv = ok & (ov <= ALPHA_MAX);
        let va = if gv { v_alpha } else { 0.0 };
        let v_sigma = -o * vis * va;
        lg.opacity[j] += vis * va;
        lg.conic[0][j] += 0.5 * dx * dx * v_sigma;
        lg.conic[1][j] += dx * dy * v_sigma;
        lg.conic[2][j] += 0.5 * dy * dy * v_sigma;
        lg.xy[0][j] += v_sigma * (a * dx + b * dy);
        lg.xy[1][j] += v_sigma * (b * dx + c * dy);
    }
}
