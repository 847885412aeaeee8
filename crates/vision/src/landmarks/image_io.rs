//! Reading a photo for parsing: decode, turn upright by its EXIF orientation, convert to RGB,
//! reject what cannot be used (not a regular file, too big to be a photo, truncated, too small
//! or too large).

use crate::error::VisionError;
use image::{DynamicImage, ImageDecoder, RgbImage};
use std::path::Path;

/// Largest accepted file, bytes (a photo of the largest accepted size compresses far below).
pub const MAX_FILE_BYTES: u64 = 512 << 20;

/// Smallest accepted side in pixels.
pub const MIN_SIDE: u32 = 64;
/// Largest accepted side in pixels (beyond this the photo is refused, not silently shrunk).
pub const MAX_SIDE: u32 = 16384;

/// Loads `path` as 8-bit RGB, upright by its EXIF orientation (greyscale, 16-bit and alpha
/// images are converted, alpha dropped), checking its size before decoding; errors name the
/// file.
pub fn load_rgb(path: &Path) -> Result<RgbImage, VisionError> {
    let bad = |reason: String| VisionError::Image {
        path: path.to_path_buf(),
        reason,
    };
    let meta = std::fs::metadata(path).map_err(|e| bad(e.to_string()))?;
    if !meta.is_file() {
        return Err(bad("not a regular file".into()));
    }
    if meta.len() > MAX_FILE_BYTES {
        return Err(bad(format!(
            "{} bytes; photos above {MAX_FILE_BYTES} bytes are not read",
            meta.len()
        )));
    }
    let bytes = std::fs::read(path).map_err(|e| bad(e.to_string()))?;
    decode_rgb(&bytes).map_err(bad)
}

/// Decodes an encoded photo as [`load_rgb`] does; the error is the reason alone.
pub fn decode_rgb(bytes: &[u8]) -> Result<RgbImage, String> {
    let unreadable = |e: image::ImageError| format!("not a readable PNG/JPEG image ({e})");
    let reader = image::ImageReader::new(std::io::Cursor::new(bytes))
        .with_guessed_format()
        .map_err(|e| e.to_string())?;
    let format = reader.format();
    if let Some(why) = format.and_then(|f| truncated(f, bytes)) {
        return Err(why);
    }
    let mut decoder = reader.into_decoder().map_err(unreadable)?;
    let (w, h) = decoder.dimensions();
    check_size(w, h).map_err(|e| e.to_string())?;
    let orientation = decoder.orientation().map_err(unreadable)?;
    let mut img = DynamicImage::from_decoder(decoder).map_err(unreadable)?;
    img.apply_orientation(orientation);
    Ok(img.to_rgb8())
}

/// Why `bytes` in `format` are cut short, if they are: a JPEG without its end-of-image marker
/// near the end, a PNG without its `IEND` chunk (decoders fill the missing part silently).
fn truncated(format: image::ImageFormat, bytes: &[u8]) -> Option<String> {
    let tail = &bytes[bytes.len().saturating_sub(64)..];
    match format {
        image::ImageFormat::Jpeg if !tail.windows(2).any(|w| w == [0xFF, 0xD9]) => {
            Some("truncated JPEG: no end-of-image marker".into())
        }
        image::ImageFormat::Png if !tail.windows(4).any(|w| w == b"IEND") => {
            Some("truncated PNG: no IEND chunk".into())
        }
        _ => None,
    }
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

#[cfg(test)]
mod tests {
    use super::*;

    fn jpeg(img: &RgbImage, exif: Option<Vec<u8>>) -> Vec<u8> {
        use image::ImageEncoder;
        let mut out = Vec::new();
        let mut enc = image::codecs::jpeg::JpegEncoder::new_with_quality(&mut out, 95);
        if let Some(e) = exif {
            enc.set_exif_metadata(e).unwrap();
        }
        enc.write_image(
            img.as_raw(),
            img.width(),
            img.height(),
            image::ExtendedColorType::Rgb8,
        )
        .unwrap();
        out
    }

    /// A little-endian TIFF/EXIF block holding only the orientation tag.
    fn exif_orientation(o: u16) -> Vec<u8> {
        let mut e = b"II*\0".to_vec();
        e.extend(8u32.to_le_bytes());
        e.extend(1u16.to_le_bytes());
        e.extend(0x0112u16.to_le_bytes());
        e.extend(3u16.to_le_bytes());
        e.extend(1u32.to_le_bytes());
        e.extend(o.to_le_bytes());
        e.extend([0, 0]);
        e.extend(0u32.to_le_bytes());
        e
    }

    /// 80 x 120, red in the top rows, blue elsewhere.
    fn upright() -> RgbImage {
        RgbImage::from_fn(80, 120, |_, y| {
            if y < 20 {
                image::Rgb([220, 20, 20])
            } else {
                image::Rgb([20, 20, 220])
            }
        })
    }

    #[test]
    fn exif_orientation_turns_the_photo_upright() {
        // Stored rotated a quarter turn clockwise... with orientation 8 the viewer turns it
        // back: the decoded image is upright again.
        let stored = image::imageops::rotate90(&upright());
        let bytes = jpeg(&stored, Some(exif_orientation(8)));
        let img = decode_rgb(&bytes).unwrap();
        assert_eq!(img.dimensions(), (80, 120));
        let top = img.get_pixel(40, 5).0;
        let bottom = img.get_pixel(40, 110).0;
        assert!(top[0] > 150 && top[2] < 100, "top {top:?}");
        assert!(bottom[2] > 150 && bottom[0] < 100, "bottom {bottom:?}");
        // Orientation 3 (upside down).
        let stored = image::imageops::rotate180(&upright());
        let img = decode_rgb(&jpeg(&stored, Some(exif_orientation(3)))).unwrap();
        assert!(img.get_pixel(40, 5).0[0] > 150);
    }

    #[test]
    fn truncated_images_and_non_files_are_refused() {
        let bytes = jpeg(&upright(), None);
        assert!(decode_rgb(&bytes).is_ok());
        let cut = &bytes[..bytes.len() * 2 / 3];
        let err = decode_rgb(cut).unwrap_err();
        assert!(err.contains("truncated JPEG"), "{err}");
        let mut png = Vec::new();
        upright()
            .write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
            .unwrap();
        assert!(decode_rgb(&png).is_ok());
        let err = decode_rgb(&png[..png.len() - 20]).unwrap_err();
        assert!(err.contains("truncated PNG"), "{err}");
        let err = load_rgb(Path::new("/dev/zero")).unwrap_err().to_string();
        assert!(
            err.contains("not a regular file") && err.contains("/dev/zero"),
            "{err}"
        );
    }

    #[test]
    fn greyscale_sixteen_bit_and_rgba_photos_are_read() {
        let grey = image::GrayImage::from_pixel(80, 90, image::Luma([77]));
        let rgba = image::RgbaImage::from_pixel(80, 90, image::Rgba([10, 20, 30, 128]));
        let deep = image::ImageBuffer::<image::Rgb<u16>, _>::from_pixel(
            80,
            90,
            image::Rgb([65535u16, 0, 0]),
        );
        for img in [
            DynamicImage::ImageLuma8(grey),
            DynamicImage::ImageRgba8(rgba),
            DynamicImage::ImageRgb16(deep),
        ] {
            let mut png = Vec::new();
            img.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
                .unwrap();
            let rgb = decode_rgb(&png).unwrap();
            assert_eq!(rgb.dimensions(), (80, 90));
        }
    }
}
