//! Tile binning: depth sort of the visible splats, then a counting sort by 16x16 tile that keeps
//! depth order inside every tile, plus the per-Gaussian list of its slots (for the gradient reduce).

use crate::pool;
use crate::sort::radix_sort_pairs;
use crate::splat::Splat;
use crate::uninit;

/// Tile edge in pixels.
pub const TILE: usize = 16;
/// Pixels per tile.
pub const TILE_PX: usize = TILE * TILE;

/// Sorted per-tile splat lists.
#[derive(Clone, Debug, Default)]
pub struct TileBins {
    /// Tiles per row.
    pub tiles_x: usize,
    /// Tile rows.
    pub tiles_y: usize,
    /// `offsets[t]..offsets[t+1]` is tile `t`'s range in `gids` (front to back).
    pub offsets: Vec<u32>,
    /// Gaussian index of every (tile, splat) intersection.
    pub gids: Vec<u32>,
    /// `g_off[g]..g_off[g+1]` indexes `g_slots`: the intersections of Gaussian `g`, in tile order.
    pub g_off: Vec<u32>,
    /// Intersection slots (indices into `gids`) grouped per Gaussian.
    pub g_slots: Vec<u32>,
}

#[inline]
fn tile_rect(b: &[i32; 4]) -> [usize; 4] {
    [
        b[0] as usize / TILE,
        b[1] as usize / TILE,
        b[2] as usize / TILE,
        b[3] as usize / TILE,
    ]
}

impl TileBins {
    /// Number of tiles.
    pub fn n_tiles(&self) -> usize {
        self.tiles_x * self.tiles_y
    }

    /// Hands the large lists to the buffer pool for a later call (`self` is left empty).
    pub(crate) fn recycle(&mut self) {
        pool::U32.give(std::mem::take(&mut self.gids));
        pool::U32.give(std::mem::take(&mut self.g_slots));
        pool::U32.give(std::mem::take(&mut self.g_off));
    }

    /// Bins `splats` for a `width` x `height` image.
    pub fn build(splats: &[Splat], width: usize, height: usize) -> TileBins {
        let tiles_x = width.div_ceil(TILE);
        let tiles_y = height.div_ceil(TILE);
        let n_tiles = tiles_x * tiles_y;
        let n = splats.len();
        // Depth order of the visible splats (depth > 0, so the f32 bits sort like the value).
        let mut keys = pool::U32.take_empty(n);
        let mut order = pool::U32.take_empty(n);
        let mut g_off = pool::U32.take_empty(n + 1);
        // Tile rectangles in a compact side array: the passes below visit the splats in depth
        // order, i.e. randomly in memory, and a 16-byte record misses the cache far less.
        let mut rects = pool::RECTS.take_filled(n, [0u32; 4]);
        // Intersections per tile (independent of the order, so counted here in memory order).
        let mut counts = vec![0u32; n_tiles + 1];
        let mut total = 0u32;
        g_off.push(0);
        for (i, s) in splats.iter().enumerate() {
            if s.bbox[2] >= s.bbox[0] {
                keys.push(s.depth.to_bits());
                order.push(i as u32);
                let r = tile_rect(&s.bbox);
                rects[i] = [r[0] as u32, r[1] as u32, r[2] as u32, r[3] as u32];
                for ty in r[1]..=r[3] {
                    for c in &mut counts[ty * tiles_x + r[0]..=ty * tiles_x + r[2]] {
                        *c += 1;
                    }
                }
                total += ((r[2] - r[0] + 1) * (r[3] - r[1] + 1)) as u32;
            }
            g_off.push(total);
        }
        let (mut a, mut b) = (pool::U32.take_empty(n), pool::U32.take_empty(n));
        radix_sort_pairs(&mut keys, &mut order, &mut a, &mut b);
        pool::U32.give(a);
        pool::U32.give(b);
        pool::U32.give(keys);
        let mut offsets = vec![0u32; n_tiles + 1];
        let mut sum = 0u32;
        for t in 0..n_tiles {
            offsets[t] = sum;
            sum += counts[t];
        }
        offsets[n_tiles] = sum;
        let mut cursor = offsets.clone();
        // Every slot of both lists is written exactly once below (the per-tile cursors cover
        // their tile's range; every Gaussian fills its `g_off` range).
        let mut gids = pool::U32.take_uninit(sum as usize);
        let mut g_slots = pool::U32.take_uninit(sum as usize);
        for &g in &order {
            let r = rects[g as usize].map(|v| v as usize);
            let mut j = g_off[g as usize] as usize;
            for ty in r[1]..=r[3] {
                for tx in r[0]..=r[2] {
                    let t = ty * tiles_x + tx;
                    let slot = cursor[t];
                    cursor[t] += 1;
                    gids[slot as usize].write(g);
                    g_slots[j].write(slot);
                    j += 1;
                }
            }
        }
        pool::U32.give(order);
        pool::RECTS.give(rects);
        // SAFETY: see above: every element of both lists was written.
        let (gids, g_slots) = unsafe { (uninit::assume_init(gids), uninit::assume_init(g_slots)) };
        TileBins {
            tiles_x,
            tiles_y,
            offsets,
            gids,
            g_off,
            g_slots,
        }
    }
}
