//! Which vector instruction set the hot kernels are dispatched to at run time.
//!
//! The crate is built for baseline x86-64; the forward and backward tile kernels have copies
//! compiled with `#[target_feature]` for each level (the per-Gaussian prepare and gradient VJP
//! only an AVX2 one: in AVX-512 copies LLVM stopped inlining their baseline helpers, which was
//! slower). Rust never contracts `a * b + c` into a fused multiply-add, so every copy computes
//! the same values: the choice only changes speed (AVX-512 gives the 8-lane code 32 vector
//! registers and mask registers).

/// The best kernel build the CPU runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Level {
    /// AVX-512F/VL, AVX2 and FMA.
    Avx512,
    /// AVX2 and FMA.
    Avx2,
    /// Baseline build.
    Portable,
}

/// Detects [`Level`] (the detection macros cache their answer, so this is cheap).
#[inline]
pub(crate) fn level() -> Level {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::is_x86_feature_detected as has;
        if has!("avx2") && has!("fma") {
            if has!("avx512f") && has!("avx512vl") {
                return Level::Avx512;
            }
            return Level::Avx2;
        }
    }
    Level::Portable
}
