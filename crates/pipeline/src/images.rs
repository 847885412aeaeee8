//! Writing the rasterizer's images as PNG (or, by the file's extension, JPEG) files, atomically:
//! a failure leaves no partial file.

use crate::{PipelineError, Result};
use image::ImageEncoder as _;
use std::path::Path;

/// Writes a grey, RGB or RGBA [`render::Image`] (values in [0, 1]) to `path`: JPEG for a
/// `.jpg` / `.jpeg` name (grey or RGB), PNG for `.png` or no extension; any other extension is
/// refused, so the bytes always match the name.
pub fn save_png(path: &Path, img: &render::Image) -> Result<()> {
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase());
    match ext.as_deref() {
        None | Some("png") => {}
        Some("jpg" | "jpeg") => return save_jpeg(path, img),
        Some(other) => {
            return Err(PipelineError::Invalid(format!(
                "{}: cannot write a .{other} image; use .png or .jpg",
                path.display()
            )))
        }
    }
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

/// Writes a grey or RGB image as JPEG (quality 92).
fn save_jpeg(path: &Path, img: &render::Image) -> Result<()> {
    let color = match img.channels {
        1 => image::ExtendedColorType::L8,
        3 => image::ExtendedColorType::Rgb8,
        c => {
            return Err(PipelineError::Invalid(format!(
                "{}: JPEG holds grey or RGB, not {c} channels; use .png",
                path.display()
            )))
        }
    };
    let mut buf = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut buf, 92)
        .write_image(&img.to_u8(), img.width as u32, img.height as u32, color)
        .map_err(|e| PipelineError::Invalid(format!("encoding {}: {e}", path.display())))?;
    render::write_atomic(path, &buf)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::save_png;

    fn grey(v: f32) -> render::Image {
        render::Image {
            width: 4,
            height: 3,
            channels: 3,
            data: vec![v; 36],
        }
    }

    #[test]
    fn the_bytes_match_the_extension_and_others_are_refused() {
        let dir = tempfile::tempdir().unwrap();
        let png = dir.path().join("a.png");
        save_png(&png, &grey(0.5)).unwrap();
        assert_eq!(&std::fs::read(&png).unwrap()[..4], b"\x89PNG");
        let jpg = dir.path().join("a.JPG");
        save_png(&jpg, &grey(0.5)).unwrap();
        assert_eq!(&std::fs::read(&jpg).unwrap()[..2], &[0xff, 0xd8]);
        let bmp = dir.path().join("a.bmp");
        let err = save_png(&bmp, &grey(0.5)).unwrap_err().to_string();
        assert!(err.contains("a.bmp") && err.contains(".png"), "{err}");
        assert!(!bmp.exists());
    }
}
