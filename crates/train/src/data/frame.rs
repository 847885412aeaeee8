//! One decoded frame of one view: RGB and masks as floats, read from disk on demand.

use super::check::data_err;
use std::path::Path;

/// The images of one frame seen from one view, decoded.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameData {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Row-major `H x W x 3` RGB in `[0, 1]`.
    pub rgb: Vec<f32>,
    /// Row-major `H x W` person mask in `[0, 1]` (1 = person).
    pub person: Vec<f32>,
    /// Row-major `H x W` garment mask in `[0, 1]`, where the layout has one.
    pub garment: Option<Vec<f32>>,
}

impl FrameData {
    /// Number of pixels, `width * height`.
    pub fn pixels(&self) -> usize {
        self.width as usize * self.height as usize
    }
}

/// Decodes an image file by its content (PNG or JPEG); errors name the file.
fn decode(path: &Path) -> crate::Result<image::DynamicImage> {
    let reader = image::ImageReader::open(path)
        .map_err(|e| {
            data_err(
                path,
                format!("cannot open image (it was there when the set was opened): {e}"),
            )
        })?
        .with_guessed_format()
        .map_err(|e| data_err(path, format!("cannot read image: {e}")))?;
    reader
        .decode()
        .map_err(|e| data_err(path, format!("cannot decode image: {e}")))
}

/// Errors unless the decoded image is `want` (width, height); `against` says what it must match.
fn check_size(path: &Path, got: (u32, u32), want: (u32, u32), against: &str) -> crate::Result<()> {
    if got == want {
        return Ok(());
    }
    Err(data_err(
        path,
        format!(
            "image is {}x{} but {against} is {}x{}",
            got.0, got.1, want.0, want.1
        ),
    ))
}

/// Reads an RGB image as `H x W x 3` floats in `[0, 1]`, checking its size.
pub(crate) fn read_rgb(path: &Path, want: (u32, u32), against: &str) -> crate::Result<Vec<f32>> {
    let img = decode(path)?.to_rgb8();
    check_size(path, img.dimensions(), want, against)?;
    Ok(img.as_raw().iter().map(|&v| v as f32 / 255.0).collect())
}

/// Reads a mask (any colour type, taken as luminance) as `H x W` floats in `[0, 1]`.
pub(crate) fn read_mask(path: &Path, want: (u32, u32), against: &str) -> crate::Result<Vec<f32>> {
    let img = decode(path)?.to_luma8();
    check_size(path, img.dimensions(), want, against)?;
    Ok(img.as_raw().iter().map(|&v| v as f32 / 255.0).collect())
}
