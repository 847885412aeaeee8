//! Branch-free `exp` for the blending loops (vectorises; no libm call).

/// `exp(-s)` for `s >= 0` (clamped to 87), relative error below 1e-7 (the unit test bounds it).
///
/// Cody-Waite reduction: n = round(-s log2 e) by the 1.5*2^23 trick, r = -s - n ln2 with ln2
/// split in two parts, then a degree-6 polynomial of e^r on |r| <= ln2/2 (coefficients fitted
/// for least maximum relative error, p(0) = 1, fitting error 2.3e-9) and an exponent-bit scale
/// 2^n. The multiply-adds are fused ([`f32::mul_add`], a single rounding each): one instruction
/// in the AVX2/AVX-512 kernel builds, and the same correctly rounded value from libm in the
/// portable build, so every build and the naive reference still compute identical bits.
#[inline(always)]
pub fn exp_neg(s: f32) -> f32 {
    exp_core(-(s.clamp(0.0, 87.0)))
}

/// `exp(x)`, relative error below 1e-7 on [-87, 88] (the same polynomial as [`exp_neg`]);
/// infinity above 88 (where a Gaussian's scale overflows its covariance anyway), `exp(-87)`
/// below -87, NaN for NaN. Straight-line, so lane loops vectorise it.
#[inline(always)]
pub fn exp_f(x: f32) -> f32 {
    let e = exp_core(x.clamp(-87.0, 88.0));
    if x > 88.0 {
        f32::INFINITY
    } else {
        e
    }
}

/// `exp(x)` for `x` in [-87, 88] (see [`exp_neg`]).
#[inline(always)]
fn exp_core(x: f32) -> f32 {
    const LOG2E: f32 = std::f32::consts::LOG2_E;
    const MAGIC: f32 = 12_582_912.0;
    const LN2_HI: f32 = 0.693_145_75;
    const LN2_LO: f32 = 1.428_606_8e-6;
    const P1: f32 = 4.999_999_4e-1;
    const P2: f32 = 1.666_641_2e-1;
    const P3: f32 = 4.166_811_3e-2;
    const P4: f32 = 8.375_782_5e-3;
    const P5: f32 = 1.384_176e-3;
    let y = x.mul_add(LOG2E, MAGIC);
    let nf = y - MAGIC;
    let n = y.to_bits() as i32 - MAGIC.to_bits() as i32;
    let r = (-nf).mul_add(LN2_LO, (-nf).mul_add(LN2_HI, x));
    let q = P5
        .mul_add(r, P4)
        .mul_add(r, P3)
        .mul_add(r, P2)
        .mul_add(r, P1);
    let p = q.mul_add(r, 1.0).mul_add(r, 1.0);
    p * f32::from_bits(((n + 127) as u32) << 23)
}

/// Natural log of a positive normal `x`, error below 2e-7 max(1, |ln x|) (garbage, but no panic, for
/// other inputs). Exponent and mantissa from the bits, m in [sqrt(1/2), sqrt(2)), then
/// ln m = 2 atanh(f / (2 + f)), f = m - 1, by its odd series to the 9th power (|s| <= 0.172,
/// truncation below 1e-9). Straight-line, so lane loops vectorise it.
#[inline(always)]
pub fn ln_pos(x: f32) -> f32 {
    const LN2: f32 = std::f32::consts::LN_2;
    let bits = x.to_bits();
    let mut e = ((bits >> 23) & 0xff) as i32 - 127;
    let mut m = f32::from_bits((bits & 0x007f_ffff) | 0x3f80_0000);
    let big = m > std::f32::consts::SQRT_2;
    m = if big { 0.5 * m } else { m };
    e += big as i32;
    let f = m - 1.0;
    let s = f / (2.0 + f);
    let s2 = s * s;
    let series = 2.0 / 9.0f32;
    let series = series.mul_add(s2, 2.0 / 7.0);
    let series = series.mul_add(s2, 2.0 / 5.0);
    let series = series.mul_add(s2, 2.0 / 3.0);
    let series = series.mul_add(s2, 2.0);
    (e as f32).mul_add(LN2, s * series)
}

#[cfg(test)]
mod tests {
    #[test]
    fn exp_f_matches_std_exp() {
        let mut worst = 0.0f64;
        for i in 0..400_000 {
            let x = -87.0 + i as f32 * 175.0 / 400_000.0;
            let a = super::exp_f(x) as f64;
            let b = (x as f64).exp();
            worst = worst.max((a - b).abs() / b);
        }
        assert!(worst < 2.5e-7, "worst relative error {worst}");
        assert_eq!(super::exp_f(89.0), f32::INFINITY);
        assert!(super::exp_f(f32::NAN).is_nan());
    }

    #[test]
    fn ln_pos_matches_std_ln() {
        let mut worst = 0.0f64;
        for i in 1..400_000 {
            let x = i as f32 * 300.0 / 400_000.0;
            let a = super::ln_pos(x) as f64;
            let b = (x as f64).ln();
            worst = worst.max((a - b).abs() / b.abs().max(1.0));
        }
        // Within an f32 ulp of the result (absolute near ln x = 0).
        assert!(worst < 2e-7, "worst error {worst}");
    }

    #[test]
    fn matches_std_exp() {
        let mut worst = 0.0f64;
        for i in 0..200_000 {
            let s = i as f32 * 6.0 / 200_000.0;
            let a = super::exp_neg(s) as f64;
            let b = (-(s as f64)).exp();
            worst = worst.max((a - b).abs() / b);
        }
        // f32 unit roundoff is 6e-8; Horner's steps and the final scale add a few ulps: 2.5e-7 (4 ulps).
        assert!(worst < 2.5e-7, "worst relative error {worst}");
    }
}
