//! Writing the rasterizer's images as PNG files (atomically: a failure leaves no partial file).

use crate::{PipelineError, Result};
use image::ImageEncoder as _;
use std::path::Path;

/// Writes a grey, RGB or RGBA [`render::Image`] (values in [0, 1]) to `path` as PNG.
pub fn save_png(path: &Path, img: &render::Image) -> Result<()> {
    let bytes = img.to_u8();
    let color = match img.channels {
        1 => image::ExtendedColorType::L8,
        3 => image::ExtendedColorType::Rgb8,
        4 => image::ExtendedColorType::Rgba8,
        c => {
            return Err(PipelineError::Invalid(format!(
                "{}: cannot write an image of {c} channels as PNG",
                path.display()
            )))
        }
    };
    let mut buf = Vec::new();
    image::codecs::png::PngEncoder::new(&mut buf)
        .write_image(&bytes, img.width as u32, img.height as u32, color)
        .map_err(|e| PipelineError::Invalid(format!("encoding {}: {e}", path.display())))?;
    render::write_atomic(path, &buf)?;
    Ok(())
}
