//! Back-to-front gradient pass of the blend, one tile per task, one gradient slot per
//! (tile, splat) intersection so the later per-Gaussian reduce runs in a fixed order and the
//! result does not depend on the number of threads.

use rayon::prelude::*;

use crate::forward::{row_alphas, Spans};
use crate::project::ALPHA_MAX;
use crate::splat::Splat;
use crate::tiles::{TileBins, TILE, TILE_PX};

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
    let mut slots = vec![SlotGrad::default(); bins.gids.len()];
    let mut parts: Vec<&mut [SlotGrad]> = Vec::with_capacity(bins.n_tiles());
    let mut rest: &mut [SlotGrad] = &mut slots;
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
    slots
}

/// Mask of a full row (every pixel considered).
const ONES: [f32; TILE] = [1.0; TILE];

/// Per-tile running state of the backward pass.
struct Acc {
    t: [f32; TILE_PX],
    buf: [[f32; 3]; TILE_PX],
    v: [[f32; 3]; TILE_PX],
    tail: [f32; TILE_PX],
    last: [u32; TILE_PX],
}

#[allow(clippy::needless_range_loop)] // row index addresses several per-row arrays
fn tile_backward(ctx: &BlendGrads, tile: usize, out: &mut [SlotGrad]) {
    let bins = ctx.bins;
    let ox = (tile % bins.tiles_x) * TILE;
    let oy = (tile / bins.tiles_x) * TILE;
    let mut acc = Acc {
        t: [0.0; TILE_PX],
        buf: [[0.0; 3]; TILE_PX],
        v: [[0.0; 3]; TILE_PX],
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
            acc.v[i] = v;
            // T_final (dL/dalpha - bg . dL/drgb): the part of dL/dalpha_i scaled by 1/(1-alpha_i).
            acc.tail[i] = tf * (ctx.dl_dalpha[p] - (bg[0] * v[0] + bg[1] * v[1] + bg[2] * v[2]));
            row_max[ly] = row_max[ly].max(ctx.last[p]);
        }
    }
    let max_last = row_max.iter().copied().max().unwrap_or(0);
    let lo = bins.offsets[tile] as usize;
    let gids = &bins.gids[lo..lo + max_last as usize];
    for (k, &gid) in gids.iter().enumerate().rev() {
        let sp = &ctx.splats[gid as usize];
        let Some(spans) = Spans::new(sp, ox, oy) else {
            continue;
        };
        let mut g = SlotGrad::default();
        let k32 = k as u32;
        for ly in spans.y0..=spans.y1 {
            if k32 >= row_max[ly] {
                continue;
            }
            let dy = sp.xy[1] - ((oy + ly) as f32 + 0.5);
            let Some((xa, xb)) = spans.row(sp, dy) else {
                continue;
            };
            let mut al = [0.0f32; TILE];
            let mut vis = [0.0f32; TILE];
            row_alphas(
                sp,
                dy,
                (ox + xa) as f32 + 0.5,
                &ONES[xa..=xb],
                &mut al,
                &mut vis,
            );
            for lx in xa..=xb {
                let i = ly * TILE + lx;
                let alpha = al[lx - xa];
                if alpha == 0.0 || k32 >= acc.last[i] {
                    continue;
                }
                let dx = sp.xy[0] - ((ox + lx) as f32 + 0.5);
                pixel_grad(sp, &mut acc, i, alpha, vis[lx - xa], dx, dy, &mut g);
            }
        }
        out[k] = g;
    }
}

#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn pixel_grad(
    sp: &Splat,
    acc: &mut Acc,
    i: usize,
    alpha: f32,
    vis: f32,
    dx: f32,
    dy: f32,
    g: &mut SlotGrad,
) {
    let [a, b, c] = sp.conic;
    let col = sp.color;
    let ra = 1.0 / (1.0 - alpha);
    let t = acc.t[i] * ra;
    let w = alpha * t;
    let v = acc.v[i];
    g.color[0] += w * v[0];
    g.color[1] += w * v[1];
    g.color[2] += w * v[2];
    let bf = acc.buf[i];
    let v_alpha = (col[0] * t - bf[0] * ra) * v[0]
        + (col[1] * t - bf[1] * ra) * v[1]
        + (col[2] * t - bf[2] * ra) * v[2]
        + acc.tail[i] * ra;
    acc.buf[i] = [bf[0] + col[0] * w, bf[1] + col[1] * w, bf[2] + col[2] * w];
    acc.t[i] = t;
    if sp.opacity * vis <= ALPHA_MAX {
        let v_sigma = -sp.opacity * vis * v_alpha;
        g.opacity += vis * v_alpha;
        g.conic[0] += 0.5 * dx * dx * v_sigma;
        g.conic[1] += dx * dy * v_sigma;
        g.conic[2] += 0.5 * dy * dy * v_sigma;
        g.xy[0] += v_sigma * (a * dx + b * dy);
        g.xy[1] += v_sigma * (b * dx + c * dy);
    }
}
