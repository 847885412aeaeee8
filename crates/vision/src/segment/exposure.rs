//! Exposure levelling for the garment rules: an under-exposed photo's colours are all darker and
//! closer together (Lab distances shrink with lightness), so a navy top over blue jeans reads as
//! one garment and bare legs in shade as cloth. The garment rules see the photo brightened
//! until its highlights reach [`LEVEL`], as a camera's auto-levels would; the colours the
//! description reports and the reconstruction keep the photo's own.

/// The share of pixels allowed above the white point (specular highlights, a lamp).
pub const HIGHLIGHT_SHARE: f64 = 0.005;
/// The level the photo's highlights are brought up to (sRGB value of the brightest channel);
/// photos whose highlights reach it are left as they are, and the gain grows smoothly below it.
pub const LEVEL: f32 = 235.0;
/// The most the photo is brightened (a night shot stays dark rather than turning to noise).
pub const MAX_GAIN: f32 = 3.0;

/// The gain that brings all but [`HIGHLIGHT_SHARE`] of the whole photo's pixels (every second
/// row and column) to a brightest channel at or under [`LEVEL`]: 1 when they already reach it,
/// at most [`MAX_GAIN`]. Measured on the whole photo, not the person, so dark skin or dark
/// clothes in a well-exposed photo are left as they are.
pub fn gain(rgb: &image::RgbImage) -> f32 {
    let mut hist = [0u64; 256];
    for row in rgb.rows().step_by(2) {
        for p in row.step_by(2) {
            hist[p.0.iter().copied().max().unwrap_or(0) as usize] += 1;
        }
    }
    let total: u64 = hist.iter().sum();
    let allowed = (HIGHLIGHT_SHARE * total as f64) as u64;
    let mut above = 0u64;
    for v in (1..256).rev() {
        above += hist[v];
        if above > allowed {
            return (LEVEL / v as f32).clamp(1.0, MAX_GAIN);
        }
    }
    1.0
}

/// `rgb` with every channel scaled by `gain` (clamped to 255); `None` for a gain of 1.
pub fn apply(rgb: &image::RgbImage, gain: f32) -> Option<image::RgbImage> {
    if gain <= 1.0 {
        return None;
    }
    let lut: Vec<u8> = (0..256)
        .map(|v| (v as f32 * gain).round().min(255.0) as u8)
        .collect();
    let mut out = rgb.clone();
    for p in out.pixels_mut() {
        p.0 = p.0.map(|c| lut[c as usize]);
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_dark_photo_is_brightened_to_the_level_and_a_normal_one_left() {
        let mut dark = image::RgbImage::from_pixel(40, 40, image::Rgb([50, 40, 30]));
        for x in 0..40 {
            for y in 0..2 {
                dark.put_pixel(x, y, image::Rgb([110, 112, 94]));
            }
        }
        // The top rows (5 % of the pixels, more than the highlight share) reach the level.
        let g = gain(&dark);
        assert!((g - 235.0 / 112.0).abs() < 1e-6, "{g}");
        let out = apply(&dark, g).expect("brightened");
        assert_eq!(out.get_pixel(0, 0).0[1], 235);
        assert_eq!(out.get_pixel(5, 5).0, [105, 84, 63]);
        // Highlights at the level or above: left alone; just under it: a gain just over 1.
        let normal = image::RgbImage::from_pixel(40, 40, image::Rgb([240, 200, 180]));
        assert_eq!(gain(&normal), 1.0);
        assert!(apply(&normal, 1.0).is_none());
        let nearly = image::RgbImage::from_pixel(40, 40, image::Rgb([230, 200, 180]));
        assert!((gain(&nearly) - 235.0 / 230.0).abs() < 1e-6);
        // A night shot: at most 3x.
        let night = image::RgbImage::from_pixel(10, 10, image::Rgb([20, 20, 20]));
        assert_eq!(gain(&night), 3.0);
    }
}
