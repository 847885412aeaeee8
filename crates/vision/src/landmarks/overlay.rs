//! Debug pictures of a parse: the mask tinted over the photo, the skeleton and the ROI drawn on top.

use super::{PersonParse, Roi, CROP};
use image::{Rgb, RgbImage};

/// BlazePose skeleton edges drawn in overlays.
pub const SKELETON: [(usize, usize); 22] = [
    (11, 12),
    (11, 13),
    (13, 15),
    (12, 14),
    (14, 16),
    (11, 23),
    (12, 24),
    (23, 24),
    (23, 25),
    (25, 27),
    (24, 26),
    (26, 28),
    (27, 29),
    (29, 31),
    (27, 31),
    (28, 30),
    (30, 32),
    (28, 32),
    (0, 2),
    (0, 5),
    (2, 7),
    (5, 8),
];

/// Draws a line of `colour` from `a` to `b` (pixel coordinates), `thick` pixels wide.
pub fn draw_line(img: &mut RgbImage, a: [f32; 2], b: [f32; 2], colour: [u8; 3], thick: i32) {
    let len = ((b[0] - a[0]).hypot(b[1] - a[1])).ceil().max(1.0) as usize;
    if len > 100_000 {
        return;
    }
    for k in 0..=len {
        let t = k as f32 / len as f32;
        let x = a[0] + t * (b[0] - a[0]);
        let y = a[1] + t * (b[1] - a[1]);
        draw_dot(img, [x, y], colour, thick / 2);
    }
}

/// Fills a square dot of radius `r` at pixel coordinates `p`.
pub fn draw_dot(img: &mut RgbImage, p: [f32; 2], colour: [u8; 3], r: i32) {
    let (cx, cy) = (p[0].floor() as i64, p[1].floor() as i64);
    for dy in -r as i64..=r as i64 {
        for dx in -r as i64..=r as i64 {
            let (x, y) = (cx + dx, cy + dy);
            if x >= 0 && y >= 0 && (x as u32) < img.width() && (y as u32) < img.height() {
                img.put_pixel(x as u32, y as u32, Rgb(colour));
            }
        }
    }
}

/// Draws the outline of a ROI.
pub fn draw_roi(img: &mut RgbImage, roi: &Roi, colour: [u8; 3], thick: i32) {
    let n = CROP as f32;
    let c = [
        roi.crop_to_image(0.0, 0.0),
        roi.crop_to_image(n, 0.0),
        roi.crop_to_image(n, n),
        roi.crop_to_image(0.0, n),
    ];
    for k in 0..4 {
        draw_line(img, c[k], c[(k + 1) % 4], colour, thick);
    }
    // A tick on the up side shows the rotation.
    draw_line(
        img,
        roi.centre,
        roi.crop_to_image(n * 0.5, 0.0),
        colour,
        thick,
    );
}

/// The photo with the mask tinted green, the ROIs, and the skeleton (left side orange, right side blue).
pub fn parse_overlay(photo: &RgbImage, parse: &PersonParse) -> RgbImage {
    let mut img = photo.clone();
    for (p, &m) in img.pixels_mut().zip(&parse.mask) {
        let g = [40.0, 220.0, 60.0];
        for c in 0..3 {
            p.0[c] = (p.0[c] as f32 * (1.0 - 0.45 * m) + g[c] * 0.45 * m) as u8;
        }
    }
    let thick = ((img.width().max(img.height()) / 300) as i32).max(2);
    draw_roi(&mut img, &parse.first_roi, [120, 120, 120], thick);
    draw_roi(&mut img, &parse.roi, [255, 255, 0], thick);
    for &(a, b) in &SKELETON {
        let (la, lb) = (&parse.landmarks[a], &parse.landmarks[b]);
        let left = a % 2 == 1 && b % 2 == 1;
        let colour = if left { [255, 140, 0] } else { [30, 120, 255] };
        draw_line(&mut img, [la.x, la.y], [lb.x, lb.y], colour, thick);
    }
    for l in &parse.landmarks {
        let colour = if l.visibility >= 0.5 {
            [255, 0, 0]
        } else {
            [128, 0, 128]
        };
        draw_dot(&mut img, [l.x, l.y], colour, thick + 1);
    }
    img
}
