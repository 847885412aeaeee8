//! Seeded random draws for subject generation (SplitMix64 underneath, so
//! the same seed gives the same subject on every platform and thread count).

use common::SplitMix64;

/// A seeded generator with the few draws the generator needs.
#[derive(Debug, Clone)]
pub struct Rng(SplitMix64);

impl Rng {
    /// A generator for `seed` mixed with a stream number (e.g. the subject index).
    pub fn new(seed: u64, stream: u64) -> Self {
        let mut s = SplitMix64::new(seed ^ stream.wrapping_mul(0x9E37_79B9_7F4A_7C15));
        s.next_u64();
        Rng(s)
    }

    /// Uniform in [0, 1).
    pub fn unit(&mut self) -> f32 {
        self.0.next_f64() as f32
    }

    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * self.unit()
    }

    /// Uniform index in `0..n` (`n` > 0).
    pub fn index(&mut self, n: usize) -> usize {
        ((self.0.next_f64() * n as f64) as usize).min(n.saturating_sub(1))
    }

    /// A new 64-bit seed.
    pub fn seed(&mut self) -> u64 {
        self.0.next_u64()
    }
}
