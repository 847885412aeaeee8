//! Branch-free `exp` for the blending loops (vectorises; no libm call).

/// `exp(-s)` for `s >= 0` (clamped to 87), relative error within a few f32 ulps.
///
/// Cody-Waite reduction: n = round(-s log2 e) by the 1.5*2^23 trick, r = -s - n ln2 with ln2
/// split in two parts (exact products), then a degree-7 Taylor polynomial of e^r on
/// |r| <= ln2/2 (truncation (ln2/2)^8/8! < 5e-9) and an exponent-bit scale 2^n.
#[inline(always)]
pub fn exp_neg(s: f32) -> f32 {
    const LOG2E: f32 = std::f32::consts::LOG2_E;
    const MAGIC: f32 = 12_582_912.0;
    const LN2_HI: f32 = 0.693_145_75;
    const LN2_LO: f32 = 1.428_606_8e-6;
    let x = -(s.clamp(0.0, 87.0));
    let y = x * LOG2E + MAGIC;
    let nf = y - MAGIC;
    let n = y.to_bits() as i32 - MAGIC.to_bits() as i32;
    let r = (x - nf * LN2_HI) - nf * LN2_LO;
    let p = 1.0
        + r * (1.0
            + r * (0.5
                + r * (1.0 / 6.0
                    + r * (1.0 / 24.0
                        + r * (1.0 / 120.0 + r * (1.0 / 720.0 + r * (1.0 / 5040.0)))))));
    p * f32::from_bits(((n + 127) as u32) << 23)
}

#[cfg(test)]
mod tests {
    #[test]
    fn matches_std_exp() {
        let mut worst = 0.0f64;
        for i in 0..200_000 {
            let s = i as f32 * 6.0 / 200_000.0;
            let a = super::exp_neg(s) as f64;
            let b = (-(s as f64)).exp();
            worst = worst.max((a - b).abs() / b);
        }
        // f32 unit roundoff is 6e-8; Horner's 7 steps and the final scale add a few ulps: 2.5e-7 (4 ulps).
        assert!(worst < 2.5e-7, "worst relative error {worst}");
    }
}
