//! A soft matte of the person along its mask's edge. A photo's silhouette pixels mix the
//! person and the background; the network's mask is hard there and a pixel or two generous
//! or tight, so a refinement pulled to it either covers background or leaves a hard,
//! stair-stepped outline. The matte gives each pixel near the edge the share of the person
//! its colour shows.

use rayon::prelude::*;

use super::front::MaskRoom;

/// Pixels from the mask's edge, either side, that the matte sets: the network's mask misses
/// the photo's edge by up to two pixels, and the mixed pixels lie within one of that edge.
const BAND_PX: f32 = 3.0;

/// Pixels beyond the mask's edge from which the photo surely shows the background.
const CLEAR_PX: f32 = 2.0;

/// Pixels inside the mask's edge from which the photo surely shows the person.
const CORE_PX: f32 = 3.0;

/// Least RGB distance (`[0, 1]`) between the person's and the background's colour beside an
/// edge pixel for the pixel's colour to tell how much of it is the person.
const CONTRAST: f32 = 0.15;

/// The mask `person` (with its [`MaskRoom`] `room`) with every pixel within [`BAND_PX`] of
/// its edge, on either side, set to the share of the person in the pixel's colour: the
/// projection of its colour onto the line from the background's colour beside it to the
/// person's. The two colours are read along the line from the pixel to the edge's nearest
/// point, [`CLEAR_PX`] beyond and [`CORE_PX`] inside the edge (each the mean of the 3x3
/// pixels there on its own side). A pixel keeps the mask's value where those colours are too
/// alike to tell ([`CONTRAST`]: a dark garment on a dark background), or where the line runs
/// off the photo or across a thin part (a finger) to the other side.
pub fn matte_border(photo: &[f32], person: &[f32], room: &MaskRoom) -> Vec<f32> {
    let (w, h) = (room.width, room.height);
    let xy = |q: usize| ((q % w) as f32, (q / w) as f32);
    // The mean colour of the 3x3 pixels around (x, y) on the side `outside` of the mask.
    let side_colour = |x: f32, y: f32, outside: bool| -> Option<[f32; 3]> {
        let (cx, cy) = (x.round() as i64, y.round() as i64);
        let (mut sum, mut n) = ([0.0f32; 3], 0.0f32);
        for yy in cy - 1..=cy + 1 {
            for xx in cx - 1..=cx + 1 {
                if xx < 0 || yy < 0 || xx >= w as i64 || yy >= h as i64 {
                    continue;
                }
                let q = yy as usize * w + xx as usize;
                if room.outside[q] == outside {
                    (0..3).for_each(|c| sum[c] += photo[q * 3 + c]);
                    n += 1.0;
                }
            }
        }
        // Most of the window on the wanted side, its centre included.
        let centre_ok = cx >= 0
            && cy >= 0
            && (cx as usize) < w
            && (cy as usize) < h
            && room.outside[cy as usize * w + cx as usize] == outside;
        (centre_ok && n >= 5.0).then(|| sum.map(|v| v / n))
    };
    person
        .par_iter()
        .enumerate()
        .with_min_len(4096)
        .map(|(i, &m)| {
            let outside = room.outside[i];
            // The nearest pixel across the edge.
            let e = if outside {
                room.near_inside[i]
            } else {
                room.near[i]
            };
            if e == usize::MAX {
                return m;
            }
            let ((x, y), (ex, ey)) = (xy(i), xy(e));
            let (dx, dy) = (ex - x, ey - y);
            let d = (dx * dx + dy * dy).sqrt();
            if d > BAND_PX || d == 0.0 {
                return m;
            }
            // Unit vector from the person out to the background.
            let (ux, uy) = if outside {
                (-dx / d, -dy / d)
            } else {
                (dx / d, dy / d)
            };
            // The edge lies half-way between the last inside and the first outside pixel.
            let (inner, outer) = if outside { (e, i) } else { (i, e) };
            let ((ix, iy), (ox, oy)) = (xy(inner), xy(outer));
            let (mx, my) = ((ix + ox) * 0.5, (iy + oy) * 0.5);
            let colours = (
                side_colour(mx - ux * CORE_PX, my - uy * CORE_PX, false),
                side_colour(mx + ux * CLEAR_PX, my + uy * CLEAR_PX, true),
            );
            let (Some(f), Some(b)) = colours else {
                return m;
            };
            let fb: [f32; 3] = std::array::from_fn(|c| f[c] - b[c]);
            let n2: f32 = fb.iter().map(|v| v * v).sum();
            if n2 < CONTRAST * CONTRAST {
                return m;
            }
            let t = (0..3)
                .map(|c| (photo[i * 3 + c] - b[c]) * fb[c])
                .sum::<f32>()
                / n2;
            t.clamp(0.0, 1.0)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A `w` x `h` photo whose left `edge` columns are the person (dark blue) and the rest a
    /// white background, with column `edge - 1` mixing the two at `share`; the mask takes
    /// columns `< mask_edge`.
    fn picture(
        w: usize,
        h: usize,
        edge: usize,
        share: f32,
        mask_edge: usize,
    ) -> (Vec<f32>, Vec<f32>) {
        let person = [0.1f32, 0.1, 0.4];
        let mut photo = vec![1.0f32; w * h * 3];
        let mut mask = vec![0.0f32; w * h];
        for y in 0..h {
            for x in 0..w {
                let i = y * w + x;
                let a = match x {
                    _ if x + 1 < edge => 1.0,
                    _ if x + 1 == edge => share,
                    _ => 0.0,
                };
                (0..3).for_each(|c| photo[i * 3 + c] = a * person[c] + (1.0 - a));
                if x < mask_edge {
                    mask[i] = 1.0;
                }
            }
        }
        (photo, mask)
    }

    #[test]
    fn mixed_edge_pixels_take_their_share() {
        let (w, h) = (24, 12);
        // The mask is a pixel generous: it takes column 12, which shows the background.
        let (photo, mask) = picture(w, h, 12, 0.4, 13);
        let room = MaskRoom::new(&mask, w, h);
        let matte = matte_border(&photo, &mask, &room);
        let at = |x: usize| matte[6 * w + x];
        assert!((at(11) - 0.4).abs() < 1e-4, "mixed pixel {}", at(11));
        assert!(at(12) < 1e-4, "generous pixel {}", at(12));
        assert!((at(8) - 1.0).abs() < 1e-4, "inside {}", at(8));
        assert!(at(14) < 1e-4, "outside {}", at(14));
        // Far from the edge the mask as it was, whatever the colour there.
        assert_eq!(at(2), 1.0);
        assert_eq!(at(20), 0.0);
        let (mut light, mask) = picture(w, h, 12, 0.4, 13);
        light[(6 * w + 7) * 3..(6 * w + 8) * 3].copy_from_slice(&[1.0, 1.0, 1.0]);
        let room = MaskRoom::new(&mask, w, h);
        assert_eq!(matte_border(&light, &mask, &room)[6 * w + 7], 1.0);
    }

    #[test]
    fn alike_colours_keep_the_mask() {
        let (w, h) = (24, 12);
        let (mut photo, mask) = picture(w, h, 12, 0.4, 13);
        // A background as dark as the person: the colour cannot tell.
        for p in photo.chunks_mut(3).filter(|p| p[0] > 0.5) {
            p.copy_from_slice(&[0.12, 0.1, 0.35]);
        }
        let room = MaskRoom::new(&mask, w, h);
        let matte = matte_border(&photo, &mask, &room);
        assert_eq!(matte, mask);
    }
}
