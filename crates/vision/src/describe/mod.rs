//! Garment descriptions (the paper's tau): category, skirt-like decision, colour, texture,
//! material and length, from image heuristics, a fixed category or JSON file, or any
//! OpenAI-compatible vision-language endpoint.

mod choice;
pub mod colour;
mod description;
pub mod fixed;
pub mod heuristic;
pub mod http;
mod legs;
pub mod openai;
pub mod texture;

pub use choice::DescriberChoice;
pub use description::{GarmentDescription, CATEGORIES, LENGTHS, TEXTURES};
pub use fixed::FixedDescriber;
pub use heuristic::HeuristicDescriber;
pub use openai::OpenAiDescriber;

use crate::error::VisionError;
use crate::parts::PartMap;
use crate::segment::{Segmentation, WorkingFrame};

/// Anything that describes the person's main garment.
pub trait GarmentDescriber {
    /// Describes the garment in `rgb`, with its segmentation and body-part map.
    fn describe(
        &self,
        rgb: &image::RgbImage,
        seg: &Segmentation,
        parts: &PartMap,
    ) -> Result<GarmentDescription, VisionError>;

    /// As [`GarmentDescriber::describe`], with the body-part map given at the reduced working
    /// resolution of `frame` (`rgb` and `seg` are full resolution). The default expands the
    /// part map to full resolution; describers that can work at the reduced resolution do.
    fn describe_in_frame(
        &self,
        rgb: &image::RgbImage,
        seg: &Segmentation,
        parts: &PartMap,
        frame: &WorkingFrame,
    ) -> Result<GarmentDescription, VisionError> {
        self.describe(rgb, seg, &frame.expand_parts(parts))
    }

    /// Warnings of the calls so far (a describer that fell back says so here), emptied by the
    /// call. The default has none.
    fn take_warnings(&self) -> Vec<String> {
        Vec::new()
    }
}
