//! The error type of the vision crate.

use std::path::PathBuf;

/// Everything that can go wrong in person parsing, body fitting, garment segmentation and description.
#[derive(Debug, thiserror::Error)]
pub enum VisionError {
    /// An image file could not be read or decoded.
    #[error("cannot read image {path}: {reason}")]
    Image {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        reason: String,
    },
    /// The input is unusable (too small, empty, wrong size, ...).
    #[error("invalid input: {0}")]
    Invalid(String),
    /// The segmentation holds no garment: the person gets a body-only avatar (the front end
    /// turns this into a warning, never an error of its own).
    #[error("no garment found: {0}")]
    NoGarment(String),
    /// No person was found in the photo.
    #[error("no person found: {0}")]
    NoPerson(String),
    /// The ONNX model failed to load or run.
    #[error("pose model: {0}")]
    Model(String),
    /// The body fit failed.
    #[error("body fit: {0}")]
    Fit(String),
    /// An error of the body crate.
    #[error(transparent)]
    Body(#[from] body::BodyError),
    /// An error of the render crate.
    #[error(transparent)]
    Render(#[from] render::RenderError),
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// A file's contents are malformed (JSON schema, label map, ...).
    #[error("{path}: {message}")]
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A stage of the front end failed on the photo `path`.
    #[error("{path}: {source}")]
    InPhoto {
        /// The photo.
        path: PathBuf,
        /// What went wrong.
        #[source]
        source: Box<VisionError>,
    },
    /// A vision-language endpoint failed (down, timed out, malformed replies).
    #[error("garment describer endpoint {endpoint}: {message}")]
    Endpoint {
        /// The endpoint URL.
        endpoint: String,
        /// What went wrong.
        message: String,
    },
}

impl VisionError {
    /// This error, said of the photo `path` (errors that already name a file are kept as they are).
    pub fn in_file(self, path: &std::path::Path) -> VisionError {
        match self {
            e @ (VisionError::Image { .. }
            | VisionError::Io { .. }
            | VisionError::Format { .. }
            | VisionError::InPhoto { .. }) => e,
            e => VisionError::InPhoto {
                path: path.to_path_buf(),
                source: Box::new(e),
            },
        }
    }
}
