//! Writing a parse: `landmarks.json` and the mask PNG.

use super::names::LANDMARK_NAMES;
use super::{Landmark, PersonParse, Roi};
use serde::Serialize;

/// The JSON form of a parse (everything but the mask).
#[derive(Debug, Serialize)]
pub struct LandmarksJson<'a> {
    /// Photo width.
    pub width: u32,
    /// Photo height.
    pub height: u32,
    /// Landmark names, in order.
    pub names: &'a [&'static str],
    /// Landmarks in photo pixels.
    pub landmarks: &'a [Landmark],
    /// World landmarks in metres (photo axes: x right, y down, z away).
    pub world: &'a [[f32; 3]],
    /// Pose presence.
    pub presence: f32,
    /// ROI of the second pass.
    pub roi: Roi,
    /// Warnings.
    pub warnings: &'a [String],
}

impl PersonParse {
    /// The JSON document of this parse.
    pub fn to_json(&self) -> String {
        let j = LandmarksJson {
            width: self.width,
            height: self.height,
            names: &LANDMARK_NAMES,
            landmarks: &self.landmarks,
            world: &self.world,
            presence: self.presence,
            roi: self.roi,
            warnings: &self.warnings,
        };
        serde_json::to_string_pretty(&j).unwrap_or_else(|_| "{}".into())
    }

    /// The soft mask as an 8-bit grayscale image.
    pub fn mask_image(&self) -> image::GrayImage {
        let data = self
            .mask
            .iter()
            .map(|&m| (m.clamp(0.0, 1.0) * 255.0).round() as u8)
            .collect();
        image::GrayImage::from_raw(self.width, self.height, data)
            .unwrap_or_else(|| image::GrayImage::new(self.width, self.height))
    }
}
