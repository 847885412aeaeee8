//! The Forwardrobe pipeline as a library: one photo of a clothed person to a garment-aware,
//! animatable 3D Gaussian avatar, and what can be done with it. The command-line tool is
//! argument parsing over these calls; any other front end (the browser viewer's server, a
//! batch job, a binding) calls the same.
//!
//! Step by step:
//! - [`Models::load`]: the body model (and, on first use, the pose network, the labelling
//!   weights and the shipped Garment Dynamic Module), once per process.
//! - [`photo::analyse`]: parse, fit, segment and describe a photo ([`vision::analyse`]).
//! - [`photo::reconstruct_photo`]: the whole photo to avatar step; the result saves as `.fwr`.
//! - [`animate::animate`]: an avatar driven by any motion with its garments driven by the
//!   dynamic module, rendered from the photo's camera, a front camera or a turntable;
//!   [`animate::Rig`] poses frame by frame, [`animate::posed_frame`] gives one frame.
//! - [`edit::recolor_file`], [`edit::tryon_files`]: garment edits on avatar files.
//!
//! See `examples/photo_to_gif.rs` for the whole chain in a few lines.

#![warn(missing_docs)]

pub mod animate;
pub mod continuity;
pub mod edit;
mod error;
pub mod export;
pub mod folder;
pub mod gltf;
pub mod images;
pub mod layers;
mod models;
pub mod photo;
pub mod spz;
pub mod web;

pub use error::{PipelineError, Result};
pub use models::Models;
