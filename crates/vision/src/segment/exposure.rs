//! Exposure levelling for the garment rules: an under-exposed photo's colours are all darker and
//! closer together (Lab distances shrink with lightness), so a navy top over blue jeans reads as
//! one garment and bare legs in shade as cloth. The photo is brightened until its highlights
//! reach white, as a camera's auto-levels would, before it is segmented and described; the
//! reconstruction keeps the photo's own colours.

/// The share of pixels allowed above the white point (specular highlights, a lamp).
const HIGHLIGHT_SHARE: f64 = 0.005;
/// The white point the photo's highlights are brought to (sRGB value of the brightest channel).
pub const WHITE: f32 = 245.0;
/// Photos whose highlights already reach this value are left as they are.
const LEAVE_ABOVE: f32 = 225.0;
/// The most the photo is brightened (a night shot stays dark rather than turning to noise).
pub const MAX_GAIN: f32 = 3.0;

/// `rgb` brightened so that all but [`HIGHLIGHT_SHARE`] of its pixels have their brightest
/// channel at or under [`WHITE`], when its highlights fall short of [`LEAVE_ABOVE`] (gain at
/// most [`MAX_GAIN`]); `None` when it needs no change.
pub fn levelled(rgb: &image::RgbImage) -> Option<image::RgbImage> {
    let mut hist = [0u64; 256];
    for p in rgb.pixels() {
        hist[p.0.iter().copied().max().unwrap_or(0) as usize] += 1;
    }
    let total: u64 = hist.iter().sum();
    if total == 0 {
        return None;
    }
    let allowed = (HIGHLIGHT_SHARE * total as f64) as u64;
    let (mut above, mut white) = (0u64, 0usize);
    for v in (0..256).rev() {
        above += hist[v];
        if above > allowed {
            white = v;
            break;
        }
    }
    if white as f32 >= LEAVE_ABOVE || white == 0 {
        return None;
    }
    let gain = (WHITE / white as f32).min(MAX_GAIN);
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
    fn a_dark_photo_is_brightened_to_white_and_a_normal_one_left() {
        let mut dark = image::RgbImage::from_pixel(40, 40, image::Rgb([50, 40, 30]));
        for x in 0..40 {
            dark.put_pixel(x, 0, image::Rgb([110, 112, 115]));
        }
        let out = levelled(&dark).expect("brightened");
        // The top row (2.5 % of the pixels, more than the highlight share) reaches white.
        assert_eq!(out.get_pixel(0, 0).0[2], 245);
        assert_eq!(out.get_pixel(5, 5).0, [107, 85, 64]);
        let normal = image::RgbImage::from_pixel(40, 40, image::Rgb([240, 200, 180]));
        assert!(levelled(&normal).is_none());
        // A night shot: at most 3x.
        let night = image::RgbImage::from_pixel(10, 10, image::Rgb([20, 20, 20]));
        assert_eq!(
            levelled(&night).expect("brightened").get_pixel(0, 0).0,
            [60, 60, 60]
        );
    }
}
