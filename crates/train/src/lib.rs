//! Datasets, losses, metrics, the training loop and the evaluation tables of the Garment
//! Dynamic Module (paper Sec. 3.4 and 4).
//!
//! burn enters the project here and in `dynamics` only; image-space losses are plain Rust that
//! return dL/d(image) for the project's rasterizer backward, and the per-Gaussian residual
//! regularisers are burn tensors so their gradients flow straight into the network.

pub mod data;
pub mod error;
pub mod eval;
pub mod loss;
pub mod metrics;
pub mod trainer;

pub use error::{Result, TrainError};
