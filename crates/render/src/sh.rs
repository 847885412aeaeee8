//! Real spherical harmonics of degree 0-3 in the gsplat/INRIA basis, with derivatives.
//!
//! The basis is evaluated on the normalised direction exactly as the gsplat polynomial forms
//! (which fold `x^2+y^2+z^2 = 1` into some terms), so the derivatives match autograd of that code.

use crate::lanes::Real;

/// SH DC basis constant: colour = SH_C0 * dc + 0.5 (the one home of this number).
pub const SH_C0: f32 = 0.282_094_8;
const C1: f32 = 0.488_602_52;
const K4: f32 = 0.546_274_2;
const K5: f32 = 1.092_548_5;
const K6A: f32 = 0.946_174_7;
const K6B: f32 = 0.315_391_57;
const K9: f32 = -0.590_043_6;
const K10: f32 = 1.445_305_7;
const K11A: f32 = -2.285_229;
const K11B: f32 = 0.457_045_8;
const K12A: f32 = 1.865_881_7;
const K12B: f32 = 1.119_529;

/// Basis values `b[0..K]` at unit direction `d`; only the first `k` entries are written.
#[inline]
pub fn basis(d: [f32; 3], k: usize, b: &mut [f32; 16]) {
    basis_lanes(d, k, b);
}

/// [`basis`] over [`Real`] lanes (the same operations).
#[inline(always)]
pub(crate) fn basis_lanes<T: Real>(d: [T; 3], k: usize, b: &mut [T; 16]) {
    let c = T::splat;
    let [x, y, z] = d;
    b[0] = c(SH_C0);
    if k <= 1 {
        return;
    }
    b[1] = c(-C1) * y;
    b[2] = c(C1) * z;
    b[3] = c(-C1) * x;
    if k <= 4 {
        return;
    }
    let z2 = z * z;
    let fc1 = x * x - y * y;
    let fs1 = c(2.0) * x * y;
    b[4] = c(K4) * fs1;
    b[5] = c(-K5) * z * y;
    b[6] = c(K6A) * z2 - c(K6B);
    b[7] = c(-K5) * z * x;
    b[8] = c(K4) * fc1;
    if k <= 9 {
        return;
    }
    let t0c = c(K11A) * z2 + c(K11B);
    let fc2 = x * fc1 - y * fs1;
    let fs2 = x * fs1 + y * fc1;
    b[9] = c(K9) * fs2;
    b[10] = c(K10) * z * fs1;
    b[11] = t0c * y;
    b[12] = z * (c(K12A) * z2 - c(K12B));
    b[13] = t0c * x;
    b[14] = c(K10) * z * fc1;
    b[15] = c(K9) * fc2;
}

/// Gradient of `sum_k g[k] * b_k(d)` with respect to the (unit) direction `d`.
#[inline]
pub fn basis_vjp(d: [f32; 3], k: usize, g: &[f32; 16]) -> [f32; 3] {
    basis_vjp_lanes(d, k, g)
}

/// [`basis_vjp`] over [`Real`] lanes (the same operations, in the same order).
#[inline(always)]
pub(crate) fn basis_vjp_lanes<T: Real>(d: [T; 3], k: usize, g: &[T; 16]) -> [T; 3] {
    let c = T::splat;
    let [x, y, z] = d;
    let mut v = [c(0.0); 3];
    if k <= 1 {
        return v;
    }
    v[1] = v[1] - c(C1) * g[1];
    v[2] = v[2] + c(C1) * g[2];
    v[0] = v[0] - c(C1) * g[3];
    if k <= 4 {
        return v;
    }
    // b4 = K4*2xy
    v[0] = v[0] + c(2.0 * K4) * y * g[4];
    v[1] = v[1] + c(2.0 * K4) * x * g[4];
    // b5 = -K5 z y
    v[1] = v[1] - c(K5) * z * g[5];
    v[2] = v[2] - c(K5) * y * g[5];
    // b6 = K6A z^2 - K6B
    v[2] = v[2] + c(2.0 * K6A) * z * g[6];
    // b7 = -K5 z x
    v[0] = v[0] - c(K5) * z * g[7];
    v[2] = v[2] - c(K5) * x * g[7];
    // b8 = K4 (x^2 - y^2)
    v[0] = v[0] + c(2.0 * K4) * x * g[8];
    v[1] = v[1] - c(2.0 * K4) * y * g[8];
    if k <= 9 {
        return v;
    }
    let z2 = z * z;
    let x2my2 = x * x - y * y;
    // b9 = K9 (3x^2 y - y^3)
    v[0] = v[0] + c(K9 * 6.0) * x * y * g[9];
    v[1] = v[1] + c(K9 * 3.0) * x2my2 * g[9];
    // b10 = K10 z 2xy
    v[0] = v[0] + c(2.0 * K10) * z * y * g[10];
    v[1] = v[1] + c(2.0 * K10) * z * x * g[10];
    v[2] = v[2] + c(2.0 * K10) * x * y * g[10];
    // b11 = (K11A z^2 + K11B) y
    let t0c = c(K11A) * z2 + c(K11B);
    v[1] = v[1] + t0c * g[11];
    v[2] = v[2] + c(2.0 * K11A) * z * y * g[11];
    // b12 = K12A z^3 - K12B z
    v[2] = v[2] + (c(3.0 * K12A) * z2 - c(K12B)) * g[12];
    // b13 = (K11A z^2 + K11B) x
    v[0] = v[0] + t0c * g[13];
    v[2] = v[2] + c(2.0 * K11A) * z * x * g[13];
    // b14 = K10 z (x^2 - y^2)
    v[0] = v[0] + c(2.0 * K10) * z * x * g[14];
    v[1] = v[1] - c(2.0 * K10) * z * y * g[14];
    v[2] = v[2] + c(K10) * x2my2 * g[14];
    // b15 = K9 (x^3 - 3 x y^2)
    v[0] = v[0] + c(K9 * 3.0) * x2my2 * g[15];
    v[1] = v[1] - c(K9 * 6.0) * x * y * g[15];
    v
}

/// Unnormalised view direction `mean - centre`, its unit vector and length.
#[inline]
pub fn view_dir(mean: [f32; 3], centre: [f32; 3]) -> ([f32; 3], f32) {
    view_dir_lanes(mean, centre)
}

/// [`view_dir`] over [`Real`] lanes (the same operations).
#[inline(always)]
pub(crate) fn view_dir_lanes<T: Real>(mean: [T; 3], centre: [f32; 3]) -> ([T; 3], T) {
    let c = T::splat;
    let d = [
        mean[0] - c(centre[0]),
        mean[1] - c(centre[1]),
        mean[2] - c(centre[2]),
    ];
    let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
    let inv = T::select(len.gt(c(0.0)), c(1.0) / len, c(0.0));
    ([d[0] * inv, d[1] * inv, d[2] * inv], len)
}

/// Raw SH value `sum_k b_k c_k` per channel (before the +0.5 and clamp); `coeffs` is `[K*3]`.
#[inline]
pub fn eval_raw(b: &[f32; 16], k: usize, coeffs: &[f32]) -> [f32; 3] {
    eval_raw_lanes(b, k, coeffs)
}

/// [`eval_raw`] over [`Real`] lanes (the same operations, in the same order).
#[inline(always)]
pub(crate) fn eval_raw_lanes<T: Real>(b: &[T; 16], k: usize, coeffs: &[T]) -> [T; 3] {
    let mut c = [T::splat(0.0); 3];
    for (i, &bi) in b.iter().enumerate().take(k) {
        c[0] = c[0] + bi * coeffs[i * 3];
        c[1] = c[1] + bi * coeffs[i * 3 + 1];
        c[2] = c[2] + bi * coeffs[i * 3 + 2];
    }
    c
}
