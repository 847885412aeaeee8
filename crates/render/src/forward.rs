//! Front-to-back alpha blending of the binned splats. Rows of 16x16 tiles run in parallel and
//! write straight into row-major outputs; inside a tile each splat visits only the pixels of its
//! alpha >= 1/255 ellipse, row by row, skipping rows whose pixels have all terminated.

use std::mem::MaybeUninit;

use rayon::prelude::*;

use crate::cpu::{self, Level};
use crate::fastmath::exp_neg;
use crate::pool;
use crate::project::{ALPHA_MAX, ALPHA_MIN, T_MIN};
use crate::splat::Splat;
use crate::tiles::{TileBins, TILE, TILE_PX};
use crate::uninit;

/// Row-major per-pixel results of the blend.
#[derive(Clone, Debug, Default)]
pub struct BlendOut {
    /// Blended colour without background, `[H*W*3]`.
    pub rgb: Vec<f32>,
    /// Final transmittance `[H*W]`.
    pub t: Vec<f32>,
    /// Accumulated depth sum(w_i z_i) `[H*W]` (empty unless asked for).
    pub depth: Vec<f32>,
    /// Number of blended splats `[H*W]` (empty unless asked for).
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
    /// 1 / a (one division per tile instead of two per row).
    inv_a: f32,
    /// b^2 - a c, the dy^2 coefficient of the discriminant.
    dq: f32,
    /// 2 a s_cut, its constant term.
    d0: f32,
    /// Centre x relative to the tile's first pixel centre.
    cx: f32,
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
            inv_a: 1.0 / sp.conic[0],
            dq: sp.conic[1] * sp.conic[1] - sp.conic[0] * sp.conic[2],
            d0: 2.0 * sp.conic[0] * sp.s_cut,
            cx: sp.xy[0] - ox as f32 - 0.5,
        })
    }

    /// The box's local column range `(x0, x1)` when it fits one chunk of `lanes` pixels. Every
    /// row then evaluates that one chunk with the box columns as its mask instead of solving for
    /// its exact span: pixels of the box outside the span fail `s <= s_cut` in the kernel anyway
    /// (the spans are a superset of those pixels), so the same pixels blend.
    #[inline]
    pub fn narrow(&self, lanes: usize) -> Option<(usize, usize)> {
        (self.x1 - self.x0 < lanes).then_some((self.x0, self.x1))
    }

    /// Column span `[lo, hi]` (local, inclusive) of row offset `dy`, if any.
    #[inline]
    pub fn row(&self, sp: &Splat, dy: f32) -> Option<(usize, usize)> {
        let b = sp.conic[1];
        // 0.5 a dx^2 + b dy dx + 0.5 c dy^2 <= s_cut, solved for dx = mx - px.
        let disc = self.dq * dy * dy + self.d0;
        if !(disc >= 0.0) {
            return None;
        }
        let sq = disc.sqrt();
        let slack = 1e-3 * (1.0 + sq);
        // Pixel centre ox + lx + 0.5 within [lo, hi] (relative to the tile's first centre).
        let lo = self.cx + (b * dy - sq) * self.inv_a - slack;
        let hi = self.cx + (b * dy + sq) * self.inv_a + slack;
        // `!(lo <= hi)` also rejects NaN; infinities saturate in the casts below.
        if !(lo <= hi) || !(lo - hi).is_finite() {
            return None;
        }
        let l = ceil_i(lo).max(self.x0 as i32);
        let h = floor_i(hi).min(self.x1 as i32);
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

/// Hints the cache to fetch `sp` (tile lists visit splats in depth order, which is random in
/// memory; the load of the next splat would otherwise stall the loop).
#[inline(always)]
pub fn prefetch(sp: &Splat) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
        let p = (sp as *const Splat).cast::<i8>();
        // SAFETY: prefetching is only a hint; both addresses lie inside `*sp`.
        unsafe {
            _mm_prefetch::<_MM_HINT_T0>(p);
            _mm_prefetch::<_MM_HINT_T0>(p.add(std::mem::size_of::<Splat>() - 1));
        }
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

impl TileState {
    fn new() -> Box<TileState> {
        Box::new(TileState {
            t: [0.0; TILE_PX],
            r: [0.0; TILE_PX],
            g: [0.0; TILE_PX],
            b: [0.0; TILE_PX],
            d: [0.0; TILE_PX],
            n: [0; TILE_PX],
            last: [0; TILE_PX],
            live: [0.0; TILE_PX],
            row_done: [0; TILE],
        })
    }
}

/// Row-major output buffers shared by the tile tasks, each writing only its own pixels.
#[derive(Clone, Copy)]
struct PixelPtrs {
    rgb: *mut MaybeUninit<f32>,
    t: *mut MaybeUninit<f32>,
    last: *mut MaybeUninit<u32>,
    depth: *mut MaybeUninit<f32>,
    n: *mut MaybeUninit<u32>,
    /// `1 - T` per pixel, written only when `bg` is given.
    alpha: *mut MaybeUninit<f32>,
    want_depth: bool,
    want_n: bool,
    /// Background composited into `rgb` (`rgb + T * bg`), if any.
    bg: Option<[f32; 3]>,
}

// SAFETY: the pointers address buffers that outlive the parallel pass, and every task writes
// only the pixels of its own tile (tiles are disjoint), so no two threads touch one element.
unsafe impl Send for PixelPtrs {}
// SAFETY: as above.
unsafe impl Sync for PixelPtrs {}

impl PixelPtrs {
    /// Copies the `cols` first columns of local row `ly` of `st` to pixel `p` onwards.
    ///
    /// # Safety
    /// Pixels `p..p + cols` must lie inside the image and belong to the calling task's tile.
    #[inline(always)]
    unsafe fn write_row(&self, st: &TileState, ly: usize, p: usize, cols: usize) {
        let i = ly * TILE;
        // SAFETY: the caller guarantees the range is in bounds and written by this task alone.
        unsafe {
            let rgb = std::slice::from_raw_parts_mut(self.rgb.add(p * 3), cols * 3);
            if let Some(bg) = self.bg {
                for (lx, c) in rgb.chunks_exact_mut(3).enumerate() {
                    let t = st.t[i + lx];
                    c[0].write(st.r[i + lx] + t * bg[0]);
                    c[1].write(st.g[i + lx] + t * bg[1]);
                    c[2].write(st.b[i + lx] + t * bg[2]);
                }
                let alpha = std::slice::from_raw_parts_mut(self.alpha.add(p), cols);
                for (a, &t) in alpha.iter_mut().zip(&st.t[i..i + cols]) {
                    a.write(1.0 - t);
                }
            } else {
                for (lx, c) in rgb.chunks_exact_mut(3).enumerate() {
                    c[0].write(st.r[i + lx]);
                    c[1].write(st.g[i + lx]);
                    c[2].write(st.b[i + lx]);
                }
            }
            copy_row(
                std::slice::from_raw_parts_mut(self.t.add(p), cols),
                &st.t[i..i + cols],
            );
            copy_row(
                std::slice::from_raw_parts_mut(self.last.add(p), cols),
                &st.last[i..i + cols],
            );
            if self.want_n {
                copy_row(
                    std::slice::from_raw_parts_mut(self.n.add(p), cols),
                    &st.n[i..i + cols],
                );
            }
            if self.want_depth {
                copy_row(
                    std::slice::from_raw_parts_mut(self.depth.add(p), cols),
                    &st.d[i..i + cols],
                );
            }
        }
    }
}

/// Blends every tile into row-major outputs for a `width` x `height` image, one task per tile
/// (fine-grained enough to balance two threads even at 128x128, where there are 64 tiles).
pub fn blend(
    splats: &[Splat],
    bins: &TileBins,
    width: usize,
    height: usize,
    want_depth: bool,
    want_n: bool,
) -> BlendOut {
    blend_composite(splats, bins, width, height, want_depth, want_n, None).0
}

/// [`blend`], and with `bg` given, the background composited into `rgb` (`rgb + T * bg`, the
/// values of a separate pass) and the alpha image `1 - T` written by the tile tasks too.
pub(crate) fn blend_composite(
    splats: &[Splat],
    bins: &TileBins,
    width: usize,
    height: usize,
    want_depth: bool,
    want_n: bool,
    bg: Option<[f32; 3]>,
) -> (BlendOut, Option<Vec<f32>>) {
    let npx = width * height;
    // Every pixel of every tile is written below, so the outputs start uninitialised.
    let mut rgb = uninit::vec::<f32>(npx * 3);
    let mut t_out = pool::F32.take_uninit(npx);
    let mut last_out = pool::U32.take_uninit(npx);
    let mut depth_out = uninit::vec::<f32>(if want_depth { npx } else { 0 });
    let mut n_out = uninit::vec::<u32>(if want_n { npx } else { 0 });
    let mut alpha_out = uninit::vec::<f32>(if bg.is_some() { npx } else { 0 });
    let ptrs = PixelPtrs {
        rgb: rgb.as_mut_ptr(),
        t: t_out.as_mut_ptr(),
        last: last_out.as_mut_ptr(),
        depth: depth_out.as_mut_ptr(),
        n: n_out.as_mut_ptr(),
        alpha: alpha_out.as_mut_ptr(),
        want_depth,
        want_n,
        bg,
    };
    (0..bins.n_tiles())
        .into_par_iter()
        .for_each_init(TileState::new, |st, tile| {
            let (tx, ty) = (tile % bins.tiles_x, tile / bins.tiles_x);
            let (ox, oy) = (tx * TILE, ty * TILE);
            let cols = (width - ox).min(TILE);
            let rows = (height - oy).min(TILE);
            if want_depth {
                blend_tile::<true>(splats, bins, tile, ox, oy, cols, rows, st);
            } else {
                blend_tile::<false>(splats, bins, tile, ox, oy, cols, rows, st);
            }
            for ly in 0..rows {
                // SAFETY: row oy + ly, columns ox..ox + cols are inside the image and belong
                // to this tile only.
                unsafe { ptrs.write_row(st, ly, (oy + ly) * width + ox, cols) };
            }
        });
    // SAFETY: the tiles cover the image, so every pixel of every output was written above.
    unsafe {
        let out = BlendOut {
            rgb: uninit::assume_init(rgb),
            t: uninit::assume_init(t_out),
            depth: uninit::assume_init(depth_out),
            n: uninit::assume_init(n_out),
            last: uninit::assume_init(last_out),
        };
        (out, bg.map(|_| uninit::assume_init(alpha_out)))
    }
}

/// Writes `src` into the uninitialised `dst` (same length).
#[inline(always)]
fn copy_row<T: Copy>(dst: &mut [MaybeUninit<T>], src: &[T]) {
    for (d, &v) in dst.iter_mut().zip(src) {
        d.write(v);
    }
}

#[allow(clippy::too_many_arguments)]
fn blend_tile<const D: bool>(
    splats: &[Splat],
    bins: &TileBins,
    tile: usize,
    ox: usize,
    oy: usize,
    cols: usize,
    rows: usize,
    st: &mut TileState,
) {
    #[cfg(target_arch = "x86_64")]
    match cpu::level() {
        // SAFETY: `level` checked that the CPU supports the build's features.
        Level::Avx512 => unsafe {
            return blend_tile_avx512::<D>(splats, bins, tile, ox, oy, cols, rows, st);
        },
        // SAFETY: as above.
        Level::Avx2 => unsafe {
            return blend_tile_avx2::<D>(splats, bins, tile, ox, oy, cols, rows, st);
        },
        Level::Portable => {}
    }
    blend_tile_impl::<D>(splats, bins, tile, ox, oy, cols, rows, st);
}

/// [`blend_tile_impl`] compiled for AVX-512F/VL (32 vector registers, mask registers; still
/// 8-lane vectors, no contraction, so the same values as the other builds).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512vl,avx2,fma")]
#[allow(clippy::too_many_arguments)]
unsafe fn blend_tile_avx512<const D: bool>(
    splats: &[Splat],
    bins: &TileBins,
    tile: usize,
    ox: usize,
    oy: usize,
    cols: usize,
    rows: usize,
    st: &mut TileState,
) {
    blend_tile_impl::<D>(splats, bins, tile, ox, oy, cols, rows, st);
}

/// [`blend_tile_impl`] compiled for AVX2 + FMA (no fused multiply-adds are emitted: Rust does
/// not contract `a * b + c`, so the arithmetic is the same as the portable build).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[allow(clippy::too_many_arguments)]
unsafe fn blend_tile_avx2<const D: bool>(
    splats: &[Splat],
    bins: &TileBins,
    tile: usize,
    ox: usize,
    oy: usize,
    cols: usize,
    rows: usize,
    st: &mut TileState,
) {
    blend_tile_impl::<D>(splats, bins, tile, ox, oy, cols, rows, st);
}

#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn blend_tile_impl<const D: bool>(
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
    // Pixel centres of the tile's columns (exact: small integers plus 0.5).
    let mut pcx = [0.0f32; TILE];
    for (j, p) in pcx.iter_mut().enumerate() {
        *p = (ox + j) as f32 + 0.5;
    }
    let lo = bins.offsets[tile] as usize;
    let hi = bins.offsets[tile + 1] as usize;
    let list = &bins.gids[lo..hi];
    for (k, &gid) in list.iter().enumerate() {
        if rows_live == 0 {
            break;
        }
        if let Some(&next) = list.get(k + PREFETCH) {
            prefetch(&splats[next as usize]);
        }
        let sp = &splats[gid as usize];
        let Some(spans) = Spans::new(sp, ox, oy) else {
            continue;
        };
        let tag = k as u32 + 1;
        let narrow = spans.narrow(LANES);
        if let Some((xa, xb)) = narrow.filter(|&(xa, xb)| xb - xa < HALF) {
            // Box at most 4 columns wide: two rows share one 8-lane chunk.
            let cols = ((2u32 << xb) - (1u32 << xa)) as u16;
            let o0 = xa.min(TILE - HALF);
            let mut ly = spans.y0;
            while ly <= spans.y1 {
                let run0 = st.row_done[ly] & cols != cols;
                if ly < spans.y1 && run0 && st.row_done[ly + 1] & cols != cols {
                    let (s0, s1) = blend_pair::<D>(sp, oy, ly, &pcx, o0, xa, xb, tag, st);
                    if s0 {
                        mark_done(st, ly, &mut rows_live);
                    }
                    if s1 {
                        mark_done(st, ly + 1, &mut rows_live);
                    }
                    ly += 2;
                    continue;
                }
                if run0 {
                    let dy = sp.xy[1] - ((oy + ly) as f32 + 0.5);
                    let o8 = xa.min(TILE - LANES);
                    if blend_lanes::<D>(sp, dy, &pcx, o8, xa, xb, tag, ly * TILE, st) {
                        mark_done(st, ly, &mut rows_live);
                    }
                }
                ly += 1;
            }
            continue;
        }
        for ly in spans.y0..=spans.y1 {
            if st.row_done[ly] == full_row {
                continue;
            }
            let dy = sp.xy[1] - ((oy + ly) as f32 + 0.5);
            if let Some((xa, xb)) = narrow {
                // Skip the chunk when all its box pixels have terminated.
                let cols = ((2u32 << xb) - (1u32 << xa)) as u16;
                if st.row_done[ly] & cols == cols {
                    continue;
                }
                let base = ly * TILE;
                let o0 = xa.min(TILE - LANES);
                if blend_lanes::<D>(sp, dy, &pcx, o0, xa, xb, tag, base, st) {
                    mark_done(st, ly, &mut rows_live);
                }
                continue;
            }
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
            let stopped = if xb - xa < LANES {
                blend_lanes::<D>(sp, dy, &pcx, xa.min(TILE - LANES), xa, xb, tag, base, st)
            } else {
                let s0 = blend_lanes::<D>(sp, dy, &pcx, 0, xa, xb, tag, base, st);
                blend_lanes::<D>(sp, dy, &pcx, LANES, xa, xb, tag, base, st) | s0
            };
            if stopped {
                let mut done = 0u16;
                for (lx, &l) in st.live[base..base + TILE].iter().enumerate() {
                    if l == 0.0 {
                        done |= 1 << lx;
                    }
                }
                st.row_done[ly] = done;
                if done == full_row {
                    rows_live -= 1;
                }
            }
        }
    }
}

/// Recomputes the terminated-pixel mask of row `ly` after some pixel of it stopped.
#[inline(always)]
fn mark_done(st: &mut TileState, ly: usize, rows_live: &mut usize) {
    let base = ly * TILE;
    let mut done = 0u16;
    for (lx, &l) in st.live[base..base + TILE].iter().enumerate() {
        if l == 0.0 {
            done |= 1 << lx;
        }
    }
    st.row_done[ly] = done;
    if done == 0xFFFF {
        *rows_live -= 1;
    }
}

/// Half a chunk: the columns per row when two rows share one chunk.
const HALF: usize = LANES / 2;

/// [`blend_lanes`] over two rows at once: lanes 0..4 are columns `o0..o0 + 4` of row `ly`,
/// lanes 4..8 the same columns of row `ly + 1` (same per-pixel operations). Returns whether
/// some pixel of each row terminated.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn blend_pair<const D: bool>(
    sp: &Splat,
    oy: usize,
    ly: usize,
    pcx: &[f32; TILE],
    o0: usize,
    xa: usize,
    xb: usize,
    tag: u32,
    st: &mut TileState,
) -> (bool, bool) {
    let [a, b, c] = sp.conic;
    let o = sp.opacity;
    let s_cut = sp.s_cut;
    let x = sp.xy[0];
    let [cr, cg, cb] = sp.color;
    let z = sp.depth;
    let dy0 = sp.xy[1] - ((oy + ly) as f32 + 0.5);
    let dy1 = sp.xy[1] - ((oy + ly + 1) as f32 + 0.5);
    let (xa, w) = ((xa - o0) as u32, (xb - xa) as u32);
    let q0 = ly * TILE + o0;
    let q1 = q0 + TILE;
    macro_rules! gather {
        ($f:ident) => {{
            let mut v = [Default::default(); LANES];
            v[..HALF].copy_from_slice(&st.$f[q0..q0 + HALF]);
            v[HALF..].copy_from_slice(&st.$f[q1..q1 + HALF]);
            v
        }};
    }
    macro_rules! scatter {
        ($f:ident, $v:expr) => {{
            st.$f[q0..q0 + HALF].copy_from_slice(&$v[..HALF]);
            st.$f[q1..q1 + HALF].copy_from_slice(&$v[HALF..]);
        }};
    }
    let (mut t, mut r, mut g, mut bl): ([f32; LANES], [f32; LANES], [f32; LANES], [f32; LANES]) =
        (gather!(t), gather!(r), gather!(g), gather!(b));
    let mut d: [f32; LANES] = if D { gather!(d) } else { [0.0; LANES] };
    let (mut n, mut last, mut live): ([u32; LANES], [u32; LANES], [f32; LANES]) =
        (gather!(n), gather!(last), gather!(live));
    let mut stop_lane = [false; LANES];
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
        let (dy, col) = (dyv[j], colv[j]);
        let cyy = c * dy * dy;
        let dx = x - pxv[j];
        let s = 0.5 * (a * dx * dx + cyy) + b * dx * dy;
        let vis = exp_neg(s.min(s_cut));
        let alpha = (o * vis).min(ALPHA_MAX);
        let inside = col.wrapping_sub(xa) <= w;
        let ok = inside & (live[j] > 0.0) & (s >= 0.0) & (s <= s_cut) & (alpha >= ALPHA_MIN);
        let tj = t[j];
        let nt = tj * (1.0 - alpha);
        let stop = ok & (nt <= T_MIN);
        let go = ok & !stop;
        // Unconditional updates with a zero colour / alpha where the lane does not blend (the
        // same values as selects: x + w * 0 = x and t * (1 - 0) = t for finite inputs, tags
        // grow along the list): a select written back to its own address compiles to a masked
        // store, which is slow on AMD cores.
        let wt = alpha * tj;
        let (mr, mg, mb, mz) = if go {
            (cr, cg, cb, z)
        } else {
            (0.0, 0.0, 0.0, 0.0)
        };
        r[j] += wt * mr;
        g[j] += wt * mg;
        bl[j] += wt * mb;
        if D {
            d[j] += wt * mz;
        }
        t[j] = tj * (1.0 - if go { alpha } else { 0.0 });
        n[j] += go as u32;
        // Signed max (tags < 2^31): the unsigned form folds back into a masked store.
        last[j] = (last[j] as i32).max(go as i32 * tag as i32) as u32;
        live[j] *= if stop { 0.0 } else { 1.0 };
        stop_lane[j] = stop;
    }
    scatter!(t, t);
    scatter!(r, r);
    scatter!(g, g);
    scatter!(b, bl);
    if D {
        scatter!(d, d);
    }
    scatter!(n, n);
    scatter!(last, last);
    scatter!(live, live);
    (
        stop_lane[..HALF].iter().any(|&v| v),
        stop_lane[HALF..].iter().any(|&v| v),
    )
}

/// How many list entries ahead the splat loops prefetch.
pub const PREFETCH: usize = 4;

/// Pixels per blending chunk (one AVX2 vector).
const LANES: usize = 8;

/// Blends one splat over the pixels `xa..=xb` of one tile row that lie in columns
/// `o..o + LANES`, all lanes at once and branch-free (pixels are independent; the per-pixel operations are exactly those of
/// [`splat_alpha`] and the naive renderer). Returns whether some pixel terminated.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn blend_lanes<const D: bool>(
    sp: &Splat,
    dy: f32,
    pcx: &[f32; TILE],
    o0: usize,
    xa: usize,
    xb: usize,
    tag: u32,
    base: usize,
    st: &mut TileState,
) -> bool {
    let [a, b, c] = sp.conic;
    let o = sp.opacity;
    let s_cut = sp.s_cut;
    let x = sp.xy[0];
    let [cr, cg, cb] = sp.color;
    let z = sp.depth;
    let cyy = c * dy * dy;
    let (xa, w) = (xa.wrapping_sub(o0) as u32, (xb - xa) as u32);
    let q = base + o0;
    let t = &mut st.t[q..q + LANES];
    let r = &mut st.r[q..q + LANES];
    let g = &mut st.g[q..q + LANES];
    let bl = &mut st.b[q..q + LANES];
    let d = &mut st.d[q..q + LANES];
    let n = &mut st.n[q..q + LANES];
    let last = &mut st.last[q..q + LANES];
    let live = &mut st.live[q..q + LANES];
    let pcx = &pcx[o0..o0 + LANES];
    let mut any_stop = 0u32;
    for j in 0..LANES {
        let dx = x - pcx[j];
        let s = 0.5 * (a * dx * dx + cyy) + b * dx * dy;
        // Lanes beyond s_cut are discarded below; capping s there keeps exp away from
        // subnormal results (microcode-slow) on far pixels of thin splats.
        let vis = exp_neg(s.min(s_cut));
        let alpha = (o * vis).min(ALPHA_MAX);
        let inside = (j as u32).wrapping_sub(xa) <= w;
        let ok = inside & (live[j] > 0.0) & (s >= 0.0) & (s <= s_cut) & (alpha >= ALPHA_MIN);
        let tj = t[j];
        let nt = tj * (1.0 - alpha);
        let stop = ok & (nt <= T_MIN);
        let go = ok & !stop;
        // Unconditional updates with a zero colour / alpha where the lane does not blend (the
        // same values as selects: x + w * 0 = x and t * (1 - 0) = t for finite inputs, tags
        // grow along the list): a select written back to its own address compiles to a masked
        // store, which is slow on AMD cores.
        let wt = alpha * tj;
        let (mr, mg, mb, mz) = if go {
            (cr, cg, cb, z)
        } else {
            (0.0, 0.0, 0.0, 0.0)
        };
        r[j] += wt * mr;
        g[j] += wt * mg;
        bl[j] += wt * mb;
        if D {
            d[j] += wt * mz;
        }
        t[j] = tj * (1.0 - if go { alpha } else { 0.0 });
        n[j] += go as u32;
        // Signed max (tags < 2^31): the unsigned form folds back into a masked store.
        last[j] = (last[j] as i32).max(go as i32 * tag as i32) as u32;
        live[j] *= if stop { 0.0 } else { 1.0 };
        any_stop |= stop as u32;
    }
    any_stop != 0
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
