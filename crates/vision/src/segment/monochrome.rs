//! Tinted monochrome photos (greyscale, sepia, cyanotype, a duotone filter): every colour a
//! function of lightness, so hue and chroma say nothing about skin or cloth.

/// Width (L*) of the lightness bins [`is_monochrome`] compares colours within.
const BIN_L: f32 = 5.0;

/// Below this root-mean-square distance (a*, b*) of the person's pixels from their lightness
/// bin's mean colour, and below [`ONE_HUE_RMS`] from the one line through grey that fits them
/// all, the photo is monochrome. Greyscale and sepia-toned versions of the shared photos
/// measure 0.0-0.4 from the bins (JPEG noise), the colour photos 3.6-6.6.
pub const MONOCHROME_RMS: f32 = 1.5;

/// See [`MONOCHROME_RMS`]: one hue. A sepia tone's hue drifts with lightness (the shared
/// photos' sepia versions: 1.1-2.0 from the line); flat colours of other lightnesses (skin and
/// a red dress, a cel-shaded drawing) each fill bins of their own but lie far from one line.
pub const ONE_HUE_RMS: f32 = 3.0;

/// Whether the pixels of `lab` where `fg` is set have one colour per lightness and one hue
/// ([`MONOCHROME_RMS`], [`ONE_HUE_RMS`]). False with fewer than 100 such pixels.
pub fn is_monochrome(lab: &[[f32; 3]], fg: &[bool]) -> bool {
    let bins = (100.0 / BIN_L) as usize + 1;
    let bin = |l: f32| ((l / BIN_L).max(0.0) as usize).min(bins - 1);
    let mut sum = vec![[0.0f64; 3]; bins];
    // Second moments of (a*, b*) about grey, for the line of one hue.
    let mut m = [0.0f64; 3];
    for (p, _) in lab.iter().zip(fg).filter(|(_, &f)| f) {
        let s = &mut sum[bin(p[0])];
        let (a, b) = (p[1] as f64, p[2] as f64);
        s[0] += a;
        s[1] += b;
        s[2] += 1.0;
        m[0] += a * a;
        m[1] += a * b;
        m[2] += b * b;
    }
    let n: f64 = sum.iter().map(|s| s[2]).sum();
    if n < 100.0 {
        return false;
    }
    let mut sq = 0.0f64;
    for (p, _) in lab.iter().zip(fg).filter(|(_, &f)| f) {
        let s = &sum[bin(p[0])];
        let (ma, mb) = (s[0] / s[2], s[1] / s[2]);
        sq += (p[1] as f64 - ma).powi(2) + (p[2] as f64 - mb).powi(2);
    }
    // The smaller eigenvalue of the second-moment matrix: the mean squared distance from the
    // best line through grey.
    let (xx, xy, yy) = (m[0] / n, m[1] / n, m[2] / n);
    let off_line = 0.5 * (xx + yy) - (0.25 * (xx - yy).powi(2) + xy * xy).sqrt();
    sq / n < (MONOCHROME_RMS as f64).powi(2) && off_line.max(0.0) < (ONE_HUE_RMS as f64).powi(2)
}

/// `lab` with its chroma dropped (a* = b* = 0): a monochrome photo segmented on lightness.
pub fn drop_chroma(lab: &mut [[f32; 3]]) {
    for p in lab {
        p[1] = 0.0;
        p[2] = 0.0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use common::colour::rgb8_to_lab;

    fn lab_of(px: &[[u8; 3]]) -> Vec<[f32; 3]> {
        px.iter().map(|&c| rgb8_to_lab(c)).collect()
    }

    #[test]
    fn greyscale_and_sepia_are_monochrome_and_a_photo_of_skin_and_cloth_is_not() {
        let ramp = |tint: fn(u8) -> [u8; 3]| -> Vec<[u8; 3]> { (0..=255u8).map(tint).collect() };
        let grey = lab_of(&ramp(|v| [v, v, v]));
        // Sepia: one warm hue, stronger in the mid-tones.
        let sepia = lab_of(&ramp(|v| {
            let t = v as f32 / 255.0;
            let s = 40.0 * t * (1.0 - t);
            [
                (v as f32 + s).min(255.0) as u8,
                v,
                (v as f32 - s).max(0.0) as u8,
            ]
        }));
        // Skin beside blue and red cloth of the same lightness.
        let colour = lab_of(
            &(0..256)
                .map(|i| match i % 3 {
                    0 => [224, 178, 150],
                    1 => [60, 90, 200],
                    _ => [200, 40, 50],
                })
                .collect::<Vec<_>>(),
        );
        // Skin and a red dress of other lightnesses: one colour per lightness, two hues.
        let two_hues = lab_of(
            &(0..256)
                .map(|i| {
                    if i % 2 == 0 {
                        [224, 178, 150]
                    } else {
                        [150, 20, 30]
                    }
                })
                .collect::<Vec<_>>(),
        );
        let all = vec![true; 256];
        assert!(!is_monochrome(&two_hues, &all));
        assert!(is_monochrome(&grey, &all));
        assert!(is_monochrome(&sepia, &all));
        assert!(!is_monochrome(&colour, &all));
        // Too few pixels say nothing.
        assert!(!is_monochrome(&grey[..50], &all[..50]));
    }
}
