//! Garment descriptions (the paper's tau): category, skirt-like decision, colour, texture,
//! material and length, from image heuristics, a fixed category or JSON file, or any
//! OpenAI-compatible vision-language endpoint.

pub mod colour;
mod description;
pub mod fixed;
pub mod heuristic;
pub mod http;
pub mod openai;
pub mod texture;

pub use description::{GarmentDescription, CATEGORIES, LENGTHS, TEXTURES};
pub use fixed::FixedDescriber;
pub use heuristic::HeuristicDescriber;
pub use openai::OpenAiDescriber;

use crate::error::VisionError;
use crate::parts::PartMap;
use crate::segment::Segmentation;

/// Anything that describes the person's main garment.
pub trait GarmentDescriber {
    /// Describes the garment in `rgb`, with its segmentation and body-part map.
    fn describe(
        &self,
        rgb: &image::RgbImage,
        seg: &Segmentation,
        parts: &PartMap,
    ) -> Result<GarmentDescription, VisionError>;
}
