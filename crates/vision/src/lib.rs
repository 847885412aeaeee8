//! Image-side priors: person parsing with the MediaPipe pose model, body fit, garment mask and garment description.

pub mod analyse;
pub mod describe;
pub mod error;
pub mod fit;
pub mod frame_cut;
pub mod landmarks;
pub mod parts;
pub mod segment;

pub use error::VisionError;
