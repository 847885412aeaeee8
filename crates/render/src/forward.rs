//! Front-to-back alpha blending of the binned splats. Rows of 16x16 tiles run in parallel and
//! write straight into row-major outputs; inside a tile each splat visits only the pixels of its
//! alpha >= 1/255 ellipse, row by row, skipping rows whose pixels have all terminated.

use rayon::prelude::*;

use crate::fastmath::exp_neg;
use crate::project::{ALPHA_MAX, ALPHA_MIN, T_MIN};
use crate::splat::Splat;
use crate::tiles::{TileBins, TILE, TILE_PX};

/// Row-major per-pixel results of the blend.
#[derive(Clone, Debug, Default)]
pub struct BlendOut {
    /// Blended colour without background, `[H*W*3]`.
    pub rgb: Vec<f32>,
    /// Final transmittance `[H*W]`.
    pub t: Vec<f32>,
    /// Accumulated depth sum(w_i z_i) `[H*W]` (empty unless asked for).
    pub depth: Vec<f32>,
    /// Number of blended splats `[H*W]`.
    pub n: Vec<u32>,
    /// One past the tile-list index of the last blended splat, 0 = none `[H*W]`.
    pub last: Vec<u32>,
}

/// Alpha and `exp(-sigma)` of a splat at offset (dx, dy) = centre - pixel centre, or `None`
/// when skipped. Forward, backward and the naive reference all decide through this formula.
#[inline(always)]
pub fn splat_alpha(sp: &Splat, dx: f32, dy: f32) -> Option<(f32, f32)> {
    let [a, b, c] = sp.conic;
    let s = 0.5 * (a * dx * dx + c * dy * dy) + b * dx * dy;
    if !(s >= 0.0 && s <= sp.s_cut) {
        return None;
    }
    let vis = exp_neg(s);
    let alpha = (sp.opacity * vis).min(ALPHA_MAX);
    if alpha < ALPHA_MIN {
        return None;
    }
    Some((alpha, vis))
}

/// Local inclusive row range and, per row, the column span of the splat inside the tile at
/// (`ox`, `oy`). The spans cover every pixel centre with sigma <= s_cut (plus slack); pixels
/// outside them would fail [`splat_alpha`] anyway.
pub struct Spans {
    /// First local row.
    pub y0: usize,
    /// Last local row (inclusive).
    pub y1: usize,
    x0: usize,
    x1: usize,
    ox: f32,
}

impl Spans {
    /// Clips the splat's box to the tile; `None` when they do not overlap.
    #[inline]
    pub fn new(sp: &Splat, ox: usize, oy: usize) -> Option<Spans> {
        let b = &sp.bbox;
        let (oxi, oyi) = (ox as i32, oy as i32);
        let x0 = b[0].max(oxi) - oxi;
        let y0 = b[1].max(oyi) - oyi;
        let x1 = b[2].min(oxi + TILE as i32 - 1) - oxi;
        let y1 = b[3].min(oyi + TILE as i32 - 1) - oyi;
        if x0 > x1 || y0 > y1 {
            return None;
        }
        Some(Spans {
            y0: y0 as usize,
            y1: y1 as usize,
            x0: x0 as usize,
            x1: x1 as usize,
            ox: ox as f32,
        })
    }

    /// Column span `[lo, hi]` (local, inclusive) of row offset `dy`, if any.
    #[inline]
    pub fn row(&self, sp: &Splat, dy: f32) -> Option<(usize, usize)> {
        let [a, b, c] = sp.conic;
        // 0.5 a dx^2 + b dy dx + 0.5 c dy^2 <= s_cut, solved for dx = mx - px.
        let disc = (b * b - a * c) * dy * dy + 2.0 * a * sp.s_cut;
        if !(disc >= 0.0) {
            return None;
        }
        let sq = disc.sqrt();
        let slack = 1e-3 * (1.0 + sq.abs());
        let lo = sp.xy[0] + (b * dy - sq) / a - slack;
        let hi = sp.xy[0] + (b * dy + sq) / a + slack;
        // Pixel centre ox + lx + 0.5 within [lo, hi].
        if !(lo.is_finite() && hi.is_finite()) {
            return None;
        }
        let l = ceil_i(lo - self.ox - 0.5).max(self.x0 as i32);
        let h = floor_i(hi - self.ox - 0.5).min(self.x1 as i32);
        if l > h {
            return None;
        }
        Some((l as usize, h as usize))
    }
}

/// Ceiling as i32 (saturating), without a libm call.
#[inline(always)]
fn ceil_i(x: f32) -> i32 {
    let i = x as i32;
    if (i as f32) < x {
        i + 1
    } else {
        i
    }
}

/// Floor as i32 (saturating), without a libm call.
#[inline(always)]
fn floor_i(x: f32) -> i32 {
    let i = x as i32;
    if (i as f32) > x {
        i - 1
    } else {
        i
    }
}

/// Per-tile pixel state, structure of arrays.
struct TileState {
    t: [f32; TILE_PX],
    r: [f32; TILE_PX],
    g: [f32; TILE_PX],
    b: [f32; TILE_PX],
    d: [f32; TILE_PX],
    n: [u32; TILE_PX],
    last: [u32; TILE_PX],
    live: [f32; TILE_PX],
    row_done: [u16; TILE],
}

/// Blends every tile into row-major outputs for a `width` x `height` image.
pub fn blend(
    splats: &[Splat],
    bins: &TileBins,
    width: usize,
    height: usize,
    want_depth: bool,
) -> BlendOut {
    let npx = width * height;
    let mut out = BlendOut {
        rgb: vec![0.0; npx * 3],
        t: vec![0.0; npx],
        depth: if want_depth {
            vec![0.0; npx]
        } else {
            Vec::new()
        },
        n: vec![0; npx],
        last: vec![0; npx],
    };
    let band = width * TILE;
    let mut depth_chunks: Vec<&mut [f32]> = if want_depth {
        out.depth.chunks_mut(band).collect()
    } else {
        (0..height.div_ceil(TILE))
            .map(|_| <&mut [f32]>::default())
            .collect()
    };
    out.rgb
        .par_chunks_mut(band * 3)
        .zip(out.t.par_chunks_mut(band))
        .zip(out.n.par_chunks_mut(band))
        .zip(out.last.par_chunks_mut(band))
        .zip(depth_chunks.par_iter_mut())
        .enumerate()
        .for_each(|(ty, ((((rgb, t), n), last), depth))| {
            let rows = t.len() / width;
            let mut st = Box::new(TileState {
                t: [0.0; TILE_PX],
                r: [0.0; TILE_PX],
                g: [0.0; TILE_PX],
                b: [0.0; TILE_PX],
                d: [0.0; TILE_PX],
                n: [0; TILE_PX],
                last: [0; TILE_PX],
                live: [0.0; TILE_PX],
                row_done: [0; TILE],
            });
            for tx in 0..bins.tiles_x {
                let tile = ty * bins.tiles_x + tx;
                let ox = tx * TILE;
                let cols = (width - ox).min(TILE);
                blend_tile(splats, bins, tile, ox, ty * TILE, cols, rows, &mut st);
                for ly in 0..rows {
                    for lx in 0..cols {
                        let i = ly * TILE + lx;
                        let p = ly * width + ox + lx;
                        rgb[p * 3] = st.r[i];
                        rgb[p * 3 + 1] = st.g[i];
                        rgb[p * 3 + 2] = st.b[i];
                        t[p] = st.t[i];
                        n[p] = st.n[i];
                        last[p] = st.last[i];
                        if !depth.is_empty() {
                            depth[p] = st.d[i];
                        }
                    }
                }
            }
        });
    out
}

#[allow(clippy::too_many_arguments)]
fn blend_tile(
    splats: &[Splat],
    bins: &TileBins,
    tile: usize,
    ox: usize,
    oy: usize,
    cols: usize,
    rows: usize,
    st: &mut TileState,
) {
    st.t.fill(1.0);
    st.r.fill(0.0);
    st.g.fill(0.0);
    st.b.fill(0.0);
    st.d.fill(0.0);
    st.n.fill(0);
    st.last.fill(0);
    st.live.fill(1.0);
    let full_row: u16 = 0xFFFF;
    let col_mask: u16 = if cols == TILE {
        full_row
    } else {
        (1u16 << cols) - 1
    };
    let mut rows_live = 0usize;
    for ly in 0..TILE {
        // Pixels outside the image count as terminated.
        st.row_done[ly] = if ly < rows { !col_mask } else { full_row };
        if ly < rows {
            rows_live += 1;
        }
        for lx in 0..TILE {
            if ly >= rows || lx >= cols {
                st.live[ly * TILE + lx] = 0.0;
            }
        }
    }
    let lo = bins.offsets[tile] as usize;
    let hi = bins.offsets[tile + 1] as usize;
    for (k, &gid) in bins.gids[lo..hi].iter().enumerate() {
        if rows_live == 0 {
            break;
        }
        let sp = &splats[gid as usize];
        let Some(spans) = Spans::new(sp, ox, oy) else {
            continue;
        };
        let tag = k as u32 + 1;
        for ly in spans.y0..=spans.y1 {
            if st.row_done[ly] == full_row {
                continue;
            }
            let dy = sp.xy[1] - ((oy + ly) as f32 + 0.5);
            let Some((xa, xb)) = spans.row(sp, dy) else {
                continue;
            };
            // Clip to the columns that are still running in this row.
            let live = !st.row_done[ly];
            let xa = xa.max(live.trailing_zeros() as usize);
            let xb = xb.min(15 - live.leading_zeros() as usize);
            if xa > xb {
                continue;
            }
            let base = ly * TILE;
            let newly = blend_row(sp, dy, (ox as f32) + 0.5, xa, xb, tag, base, st);
            if newly != 0 {
                st.row_done[ly] |= newly;
                if st.row_done[ly] == full_row {
                    rows_live -= 1;
                }
            }
        }
    }
}

/// Alphas of a splat over `mask.len()` consecutive pixels of one row starting at pixel centre
/// `pxa`; 0 where the pixel is masked off (`mask` 0) or the splat is skipped there.
/// Pure arithmetic so it vectorises; decides exactly like [`splat_alpha`].
#[inline(always)]
pub fn row_alphas(
    sp: &Splat,
    dy: f32,
    pxa: f32,
    mask: &[f32],
    out: &mut [f32; TILE],
    vis_out: &mut [f32; TILE],
) {
    let [a, b, c] = sp.conic;
    let o = sp.opacity;
    let s_cut = sp.s_cut;
    let x = sp.xy[0];
    let m = mask.len().min(TILE);
    for j in 0..m {
        let dx = x - (pxa + j as f32);
        let s = 0.5 * (a * dx * dx + c * dy * dy) + b * dx * dy;
        let vis = exp_neg(s);
        let alpha = (o * vis).min(ALPHA_MAX);
        let ok = (mask[j] > 0.0) & (s >= 0.0) & (s <= s_cut) & (alpha >= ALPHA_MIN);
        out[j] = if ok { alpha } else { 0.0 };
        vis_out[j] = vis;
    }
}

/// Blends one splat over pixels `xa..=xb` of one tile row; returns the bits of pixels that
/// terminated (0 when none did).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn blend_row(
    sp: &Splat,
    dy: f32,
    px0: f32,
    xa: usize,
    xb: usize,
    tag: u32,
    base: usize,
    st: &mut TileState,
) -> u16 {
    let (lo, hi) = (base + xa, base + xb + 1);
    let mut al = [0.0f32; TILE];
    let mut vis = [0.0f32; TILE];
    row_alphas(sp, dy, px0 + xa as f32, &st.live[lo..hi], &mut al, &mut vis);
    let [cr, cg, cb] = sp.color;
    let z = sp.depth;
    let mut any_stop = false;
    for (j, &a) in al.iter().enumerate().take(hi - lo) {
        if a == 0.0 {
            continue;
        }
        let i = lo + j;
        let t = st.t[i];
        let nt = t * (1.0 - a);
        if nt <= T_MIN {
            st.live[i] = 0.0;
            any_stop = true;
            continue;
        }
        let w = a * t;
        st.r[i] += w * cr;
        st.g[i] += w * cg;
        st.b[i] += w * cb;
        st.d[i] += w * z;
        st.t[i] = nt;
        st.n[i] += 1;
        st.last[i] = tag;
    }
    if !any_stop {
        return 0;
    }
    let mut done = 0u16;
    for (lx, &l) in st.live[base..base + TILE].iter().enumerate() {
        if l == 0.0 {
            done |= 1 << lx;
        }
    }
    done
}
