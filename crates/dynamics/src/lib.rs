//! The Garment Dynamic Module (paper Sec. 3.3, Eq. 10-17) in burn.
//!
//! - [`features`]: plain-Rust input builders: per-Gaussian asset features g_i
//!   ([`AssetFeatures`]), motion window tokens ([`MotionWindow`]) and the semantic code of the
//!   garment description ([`SemanticCode`]).
//! - [`model`]: the learned module [`GarmentDynamics`] (burn; trainable on an autodiff device).
//! - [`infer`]: the same forward pass in plain Rust for per-frame animation, with the
//!   time-independent per-Gaussian part cached per asset ([`Prepared`]); and, for training,
//!   the per-Gaussian networks' forward and backward ([`infer::backward`]).
//! - [`checkpoint`]: safetensors checkpoints with a JSON header.
//! - [`Dynamics`]: the inference wrapper the animator uses; [`GarmentDriver`]: it attached to
//!   one animator, giving each frame's residual.

#![warn(missing_docs)]

pub mod checkpoint;
pub mod config;
pub mod driver;
pub mod dynamics;
pub mod error;
pub mod features;
pub mod infer;
pub mod model;
pub mod tensors;
pub mod weights;

pub use config::DynamicsConfig;
pub use driver::GarmentDriver;
pub use dynamics::Dynamics;
pub use error::{DynamicsError, Result};
pub use features::{AssetFeatures, MotionWindow, SemanticCode};
pub use infer::Prepared;
pub use model::{DynamicsOutputs, GarmentDynamics};
pub use tensors::AssetTensors;
