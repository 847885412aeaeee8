//! The one home of the helpers every Forwardrobe crate uses: the seeded random number
//! generator ([`rng`]), the choice of SIMD builds ([`cpu`]), atomic file writes ([`atomic`]), sRGB / linear / CIE Lab conversions
//! ([`colour`]), bounded reads and the non-finite check of input files ([`files`]), a uniform point grid for neighbour queries ([`grid`]) and the image metrics
//! ([`metrics`]: PSNR, SSIM and, with the `lpips` feature, LPIPS).
//!
//! It sits below every other crate and depends on none of them.

pub mod atomic;
pub mod colour;
pub mod cpu;
pub mod files;
pub mod grid;
pub mod metrics;
pub mod rng;
pub mod staging;

pub use atomic::write_atomic;
pub use rng::SplitMix64;
