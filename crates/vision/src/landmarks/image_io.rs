//! Reading a photo for parsing: decode, convert to RGB, reject what cannot be used.

use crate::error::VisionError;
use image::RgbImage;
use std::path::Path;

/// Smallest accepted side in pixels.
pub const MIN_SIDE: u32 = 64;
/// Largest accepted side in pixels (beyond this the photo is refused, not silently shrunk).
pub const MAX_SIDE: u32 = 16384;

/// Loads `path` as 8-bit RGB (grayscale and alpha images are converted),
/// checking its size; errors name the file.
pub fn load_rgb(path: &Path) -> Result<RgbImage, VisionError> {
    let bad = |reason: String| VisionError::Image {
        path: path.to_path_buf(),
        reason,
    };
    let bytes = std::fs::read(path).map_err(|e| bad(e.to_string()))?;
    let img = image::load_from_memory(&bytes)
        .map_err(|e| bad(format!("not a readable PNG/JPEG image ({e})")))?;
    let rgb = img.to_rgb8();
    check_size(rgb.width(), rgb.height()).map_err(|e| bad(e.to_string()))?;
    Ok(rgb)
}

/// Errors when an image is too small or too large to parse.
pub fn check_size(width: u32, height: u32) -> Result<(), VisionError> {
    if width < MIN_SIDE || height < MIN_SIDE {
        return Err(VisionError::Invalid(format!(
            "image is {width}x{height} pixels; at least {MIN_SIDE}x{MIN_SIDE} is needed to find a person"
        )));
    }
    if width > MAX_SIDE || height > MAX_SIDE {
        return Err(VisionError::Invalid(format!(
            "image is {width}x{height} pixels; sides above {MAX_SIDE} are not supported"
        )));
    }
    Ok(())
}
