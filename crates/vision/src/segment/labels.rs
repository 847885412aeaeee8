//! The segmentation result type.

use std::path::Path;

use crate::error::VisionError;

/// A garment-segmentation label.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
#[repr(u8)]
pub enum SegLabel {
    /// Not the person.
    Background = 0,
    /// Bare skin (face, hands, arms, legs).
    Skin = 1,
    /// Hair.
    Hair = 2,
    /// Upper garment (top, shirt, the bodice of a dress).
    Upper = 3,
    /// Lower garment (skirt, trousers, shorts, the skirt of a dress).
    Lower = 4,
    /// Anything else on the person (shoes, bags, accessories).
    Other = 5,
}

impl SegLabel {
    /// Every label, in `repr` order.
    pub const ALL: [SegLabel; 6] = [
        SegLabel::Background,
        SegLabel::Skin,
        SegLabel::Hair,
        SegLabel::Upper,
        SegLabel::Lower,
        SegLabel::Other,
    ];

    /// The label's lower-case name (`background`, `skin`, `hair`, `upper`, `lower`, `other`).
    pub fn name(self) -> &'static str {
        match self {
            SegLabel::Background => "background",
            SegLabel::Skin => "skin",
            SegLabel::Hair => "hair",
            SegLabel::Upper => "upper",
            SegLabel::Lower => "lower",
            SegLabel::Other => "other",
        }
    }

    /// Parses a label name (as [`SegLabel::name`]; also `dress` for `lower`, `shoes` for `other`).
    pub fn from_name(s: &str) -> Option<SegLabel> {
        Some(match s.trim().to_ascii_lowercase().as_str() {
            "background" | "bg" => SegLabel::Background,
            "skin" => SegLabel::Skin,
            "hair" => SegLabel::Hair,
            "upper" => SegLabel::Upper,
            "lower" | "dress" => SegLabel::Lower,
            "other" | "shoes" => SegLabel::Other,
            _ => return None,
        })
    }

    /// A display colour for debug images.
    pub fn colour(self) -> [u8; 3] {
        match self {
            SegLabel::Background => [0, 0, 0],
            SegLabel::Skin => [250, 190, 150],
            SegLabel::Hair => [110, 50, 10],
            SegLabel::Upper => [40, 110, 240],
            SegLabel::Lower => [240, 60, 60],
            SegLabel::Other => [120, 220, 120],
        }
    }

    /// True for the two garment labels.
    pub fn is_garment(self) -> bool {
        matches!(self, SegLabel::Upper | SegLabel::Lower)
    }
}

/// Per-pixel garment labels of one image.
#[derive(Clone, Debug, PartialEq)]
pub struct Segmentation {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// Label per pixel, row-major.
    pub labels: Vec<SegLabel>,
}

impl Segmentation {
    /// A segmentation that is background everywhere.
    pub fn background(width: usize, height: usize) -> Segmentation {
        Segmentation {
            width,
            height,
            labels: vec![SegLabel::Background; width * height],
        }
    }

    /// Pixels labelled `label`.
    pub fn mask_of(&self, label: SegLabel) -> Vec<bool> {
        self.labels.iter().map(|&l| l == label).collect()
    }

    /// The garment mask: upper or lower garment.
    pub fn garment_mask(&self) -> Vec<bool> {
        self.labels.iter().map(|l| l.is_garment()).collect()
    }

    /// The lower-garment (or dress) mask.
    pub fn lower_mask(&self) -> Vec<bool> {
        self.mask_of(SegLabel::Lower)
    }

    /// The upper-garment mask.
    pub fn upper_mask(&self) -> Vec<bool> {
        self.mask_of(SegLabel::Upper)
    }

    /// Number of pixels labelled `label`.
    pub fn count(&self, label: SegLabel) -> usize {
        self.labels.iter().filter(|&&l| l == label).count()
    }

    /// The labels as an RGB image (colours from [`SegLabel::colour`]).
    pub fn to_rgb_image(&self) -> image::RgbImage {
        let mut img = image::RgbImage::new(self.width as u32, self.height as u32);
        for (px, l) in img.pixels_mut().zip(&self.labels) {
            *px = image::Rgb(l.colour());
        }
        img
    }

    /// The labels as an RGB PNG file in memory.
    pub fn to_rgb_png(&self) -> Result<Vec<u8>, VisionError> {
        let mut out = std::io::Cursor::new(Vec::new());
        self.to_rgb_image()
            .write_to(&mut out, image::ImageFormat::Png)
            .map_err(|e| VisionError::Invalid(format!("encoding the segmentation PNG: {e}")))?;
        Ok(out.into_inner())
    }

    /// Writes the colour PNG to `path` (atomically: temp file + rename).
    pub fn write_png(&self, path: &Path) -> Result<(), VisionError> {
        let bytes = self.to_rgb_png()?;
        render::write_atomic(path, &bytes).map_err(VisionError::from)
    }
}

/// Intersection over union of two masks of equal length (1 when both are empty).
pub fn mask_iou(a: &[bool], b: &[bool]) -> f32 {
    let (mut inter, mut uni) = (0usize, 0usize);
    for (&x, &y) in a.iter().zip(b) {
        inter += (x && y) as usize;
        uni += (x || y) as usize;
    }
    if uni == 0 {
        1.0
    } else {
        inter as f32 / uni as f32
    }
}
