//! A GIF of one subject for looking at, and a contact sheet PNG of a few frames.

use crate::error::{Result, SynthError};
use std::path::Path;

/// Writes `frames` (RGB8, `w` x `h`) as a looping GIF at `fps`, atomically.
pub fn write_gif(path: &Path, frames: &[Vec<u8>], w: u16, h: u16, fps: f32) -> Result<()> {
    let mut buf = Vec::new();
    {
        let mut enc =
            gif::Encoder::new(&mut buf, w, h, &[]).map_err(|e| SynthError::io(path, e))?;
        enc.set_repeat(gif::Repeat::Infinite)
            .map_err(|e| SynthError::io(path, e))?;
        let delay = (100.0 / fps.max(1.0)).round() as u16;
        for f in frames {
            let mut fr = gif::Frame::from_rgb_speed(w, h, f, 20);
            fr.delay = delay;
            enc.write_frame(&fr).map_err(|e| SynthError::io(path, e))?;
        }
    }
    render::write_atomic(path, &buf)?;
    Ok(())
}

/// A contact sheet: the frames at `picks` side by side (RGB8), with the sheet's width.
pub fn contact_sheet(frames: &[Vec<u8>], w: usize, h: usize, picks: &[usize]) -> (Vec<u8>, usize) {
    let picks: Vec<usize> = picks
        .iter()
        .copied()
        .filter(|&k| k < frames.len())
        .collect();
    let sw = w * picks.len().max(1);
    let mut out = vec![255u8; sw * h * 3];
    for (i, &k) in picks.iter().enumerate() {
        for y in 0..h {
            let src = &frames[k][y * w * 3..(y + 1) * w * 3];
            let at = (y * sw + i * w) * 3;
            out[at..at + w * 3].copy_from_slice(src);
        }
    }
    (out, sw)
}

/// Writes an RGB8 PNG atomically.
pub fn write_png(path: &Path, data: &[u8], w: usize, h: usize) -> Result<()> {
    use image::ImageEncoder as _;
    let mut buf = Vec::new();
    image::codecs::png::PngEncoder::new(&mut buf)
        .write_image(data, w as u32, h as u32, image::ExtendedColorType::Rgb8)
        .map_err(|e| SynthError::io(path, e))?;
    render::write_atomic(path, &buf)?;
    Ok(())
}
