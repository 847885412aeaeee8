//! Evaluation: the continuity metric with its monolithic baseline. The image metrics (PSNR,
//! SSIM, LPIPS) live in [`common::metrics`].

pub mod baseline;
pub mod continuity;
