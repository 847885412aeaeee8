//! Evaluation: image metrics (SSIM, PSNR) and the continuity metric with its monolithic baseline.

pub mod baseline;
pub mod continuity;
pub mod ssim;

pub use ssim::{psnr, ssim, ssim_masked};
