//! Garment segmentation: per-pixel labels background / skin / hair / upper garment / lower
//! garment (or dress) / other, from a colour-model segmenter seeded by the body-part map
//! (default, no model) or any ONNX human-parsing model with a label map.

pub mod color_model;
pub mod exposure;
pub mod gmm;
pub mod lab;
mod labels;
pub mod monochrome;
pub mod morph;
pub mod onnx;
pub mod prior;
pub mod synthetic;
pub mod working;

pub use color_model::ColorModelSegmenter;
pub use labels::{mask_iou, SegLabel, Segmentation};
pub use onnx::OnnxParsingSegmenter;
pub use working::{WorkingFrame, WORKING_LONG_SIDE};

use crate::error::VisionError;
use crate::parts::PartMap;

/// Anything that turns a photo (with its person mask and body-part map) into garment labels.
pub trait GarmentSegmenter {
    /// Labels every pixel of `rgb`; `person_mask` is a soft mask in [0, 1], row-major, one value
    /// per pixel; `parts` is the posed body rasterised with the photo's camera.
    fn segment(
        &self,
        rgb: &image::RgbImage,
        person_mask: &[f32],
        parts: &PartMap,
    ) -> Result<Segmentation, VisionError>;
}

/// Checks that the image, the person mask and the part map agree in size.
pub(crate) fn check_sizes(
    rgb: &image::RgbImage,
    person_mask: &[f32],
    parts: &PartMap,
) -> Result<(usize, usize), VisionError> {
    let (w, h) = (rgb.width() as usize, rgb.height() as usize);
    if w == 0 || h == 0 {
        return Err(VisionError::Invalid("segment: empty image".into()));
    }
    if person_mask.len() != w * h {
        return Err(VisionError::Invalid(format!(
            "segment: person mask has {} values, the image {w}x{h} needs {}",
            person_mask.len(),
            w * h
        )));
    }
    if parts.width != w || parts.height != h {
        return Err(VisionError::Invalid(format!(
            "segment: part map is {}x{}, the image {w}x{h}",
            parts.width, parts.height
        )));
    }
    Ok((w, h))
}
