//! The Lab image of a photo; the conversions themselves are [`common::colour`]'s.

use rayon::prelude::*;

/// Lab of every pixel of an image, row-major.
pub fn image_to_lab(rgb: &image::RgbImage) -> Vec<[f32; 3]> {
    rgb.as_raw()
        .par_chunks_exact(3)
        .map(|c| common::colour::rgb8_to_lab([c[0], c[1], c[2]]))
        .collect()
}
