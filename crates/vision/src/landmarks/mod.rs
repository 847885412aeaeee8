//! Person parsing with MediaPipe's pose-landmark network in pure Rust: a
//! first pass on the letterboxed photo, a second pass on MediaPipe's tracking
//! ROI (centre and rotation from the auxiliary landmarks 33/34, side x1.25),
//! landmarks and the mask mapped back to the photo.

// `!(x >= y)` is used on purpose: it also rejects NaN. Index loops mirror the maths.
#![allow(clippy::neg_cmp_op_on_partial_ord, clippy::needless_range_loop)]

pub mod checks;
pub mod image_io;
pub mod model;
pub mod names;
pub mod output;
pub mod overlay;
pub mod parse;
pub mod roi;
pub mod sample;

pub use names::{LANDMARK_NAMES, NUM_LANDMARKS};
pub use parse::{parse_file, parse_person, ParseOptions, MAX_PEOPLE, MIN_PERSON_HEIGHT_PX};
pub use roi::{Roi, CROP};

/// One landmark in photo pixels.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Landmark {
    /// Column coordinate (pixel centres at +0.5).
    pub x: f32,
    /// Row coordinate.
    pub y: f32,
    /// Relative depth in photo pixels (smaller is closer; hips near 0).
    pub z: f32,
    /// Probability that the landmark is visible (not occluded).
    pub visibility: f32,
    /// Probability that the landmark is inside the crop.
    pub presence: f32,
}

/// The result of parsing one photo.
#[derive(Debug, Clone)]
pub struct PersonParse {
    /// Photo width in pixels.
    pub width: u32,
    /// Photo height in pixels.
    pub height: u32,
    /// The 33 BlazePose landmarks in photo pixels.
    pub landmarks: Vec<Landmark>,
    /// The two auxiliary landmarks (body centre, size/rotation point).
    pub aux: [Landmark; 2],
    /// The 33 world landmarks in metres, origin between the hips, axes of the
    /// photo (x right, y down, z away from the camera).
    pub world: Vec<[f32; 3]>,
    /// Soft person mask, `width * height`, row-major, in [0, 1].
    pub mask: Vec<f32>,
    /// Pose presence probability of the second pass.
    pub presence: f32,
    /// People found in the photo (this parse is of one of them).
    pub people: usize,
    /// The ROI of the first (letterbox) pass.
    pub first_roi: Roi,
    /// The ROI of the second pass (the one the results come from).
    pub roi: Roi,
    /// Human-readable warnings (partial body, low confidence).
    pub warnings: Vec<String>,
}

fn sigmoid(x: f32) -> f32 {
    1.0 / (1.0 + (-x).exp())
}
