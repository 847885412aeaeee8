//! Forwardrobe's browser viewer. [`bundle::Bundle`] turns an avatar and a motion into the files
//! the page reads (manifest, per-layer PLY and skinning, the motion's joint matrices and moved
//! Gaussians); [`bundle::export_web`] writes them with the page and the vendored Spark and
//! three.js as a static folder; [`server`] serves the same page with a live avatar behind it
//! (motion switching and upload, recolour, try-on, downloads).

#![warn(missing_docs)]

pub mod assets;
pub mod bundle;
mod error;
pub mod server;

pub use error::{Result, ViewerError};
