//! sRGB, linear RGB and CIE L*a*b* (D65, 2 degree observer), with the IEC 61966-2-1 transfer
//! function and the sRGB primaries' matrices. Every colour-space conversion of the project is
//! here: the segmentation's and describer's Lab statistics and the recolouring.

/// The D65 white point in XYZ (Y = 1).
pub const WHITE_D65: [f32; 3] = [0.950_47, 1.0, 1.088_83];

/// sRGB transfer function, encoded value in [0, 1] to linear light.
pub fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// Inverse sRGB transfer function, linear light in [0, 1] to the encoded value.
pub fn linear_to_srgb(c: f32) -> f32 {
    if c <= 0.003_130_8 {
        c * 12.92
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    }
}

fn f_lab(t: f32) -> f32 {
    let d = 6.0f32 / 29.0;
    if t > d * d * d {
        t.cbrt()
    } else {
        t / (3.0 * d * d) + 4.0 / 29.0
    }
}

fn f_lab_inv(t: f32) -> f32 {
    let d = 6.0f32 / 29.0;
    if t > d {
        t * t * t
    } else {
        3.0 * d * d * (t - 4.0 / 29.0)
    }
}

/// sRGB in [0, 1] (values outside are clamped) to CIE Lab (L in [0, 100]).
pub fn srgb_to_lab(c: [f32; 3]) -> [f32; 3] {
    let [r, g, b] = c.map(|v| srgb_to_linear(v.clamp(0.0, 1.0)));
    let x = 0.412_456_4 * r + 0.357_576_1 * g + 0.180_437_5 * b;
    let y = 0.212_672_9 * r + 0.715_152_2 * g + 0.072_175 * b;
    let z = 0.019_333_9 * r + 0.119_192 * g + 0.950_304_1 * b;
    let (fx, fy, fz) = (
        f_lab(x / WHITE_D65[0]),
        f_lab(y / WHITE_D65[1]),
        f_lab(z / WHITE_D65[2]),
    );
    [116.0 * fy - 16.0, 500.0 * (fx - fy), 200.0 * (fy - fz)]
}

/// CIE Lab to sRGB, clamped to [0, 1].
pub fn lab_to_srgb(lab: [f32; 3]) -> [f32; 3] {
    let fy = (lab[0] + 16.0) / 116.0;
    let fx = fy + lab[1] / 500.0;
    let fz = fy - lab[2] / 200.0;
    let (x, y, z) = (
        WHITE_D65[0] * f_lab_inv(fx),
        WHITE_D65[1] * f_lab_inv(fy),
        WHITE_D65[2] * f_lab_inv(fz),
    );
    let r = 3.240_454_2 * x - 1.537_138_5 * y - 0.498_531_4 * z;
    let g = -0.969_266 * x + 1.876_010_8 * y + 0.041_556 * z;
    let b = 0.055_643_4 * x - 0.204_025_9 * y + 1.057_225_2 * z;
    [r, g, b].map(|v| linear_to_srgb(v.max(0.0)).clamp(0.0, 1.0))
}

/// 8-bit sRGB to CIE Lab.
pub fn rgb8_to_lab(rgb: [u8; 3]) -> [f32; 3] {
    srgb_to_lab(rgb.map(|c| c as f32 / 255.0))
}

/// CIE Lab to 8-bit sRGB (clamped, rounded).
pub fn lab_to_rgb8(lab: [f32; 3]) -> [u8; 3] {
    lab_to_srgb(lab).map(|c| (c * 255.0).round().clamp(0.0, 255.0) as u8)
}

/// Euclidean distance in Lab (CIE76 delta E).
pub fn delta_e(a: [f32; 3], b: [f32; 3]) -> f32 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn white_black_and_a_known_red() {
        let w = rgb8_to_lab([255, 255, 255]);
        assert!((w[0] - 100.0).abs() < 0.01 && w[1].abs() < 0.01 && w[2].abs() < 0.01);
        let k = rgb8_to_lab([0, 0, 0]);
        assert!(k.iter().all(|v| v.abs() < 1e-4));
        // Pure sRGB red is L 53.24, a 80.09, b 67.20 (D65).
        let r = rgb8_to_lab([255, 0, 0]);
        for (got, want) in r.iter().zip([53.24, 80.09, 67.20]) {
            assert!((got - want).abs() < 0.02, "{r:?}");
        }
    }

    #[test]
    fn float_round_trip_within_a_thousandth() {
        for c in [
            [0.1, 0.5, 0.9],
            [0.54, 0.11, 0.24],
            [1.0, 1.0, 1.0],
            [0.0; 3],
        ] {
            let back = lab_to_srgb(srgb_to_lab(c));
            for k in 0..3 {
                assert!((back[k] - c[k]).abs() < 1e-3, "{c:?} -> {back:?}");
            }
        }
    }

    #[test]
    fn eight_bit_round_trip_is_exact_to_one_level() {
        for c in [
            [10u8, 200, 30],
            [200, 10, 90],
            [128, 128, 128],
            [30, 40, 200],
        ] {
            let back = lab_to_rgb8(rgb8_to_lab(c));
            for k in 0..3 {
                assert!(
                    (back[k] as i32 - c[k] as i32).abs() <= 1,
                    "{c:?} -> {back:?}"
                );
            }
        }
    }
}
