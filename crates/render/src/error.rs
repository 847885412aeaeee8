//! Error type of the `render` crate.

use std::path::PathBuf;

/// Everything that can go wrong in this crate; every variant names what was wrong and where.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// Reading or writing a file failed at the OS level.
    #[error("{path}: {source}")]
    Io {
        /// File concerned.
        path: PathBuf,
        /// Underlying error.
        #[source]
        source: std::io::Error,
    },
    /// A camera JSON file is malformed.
    #[error("{path}: camera: {msg}")]
    Camera {
        /// File concerned (empty when parsed from a string).
        path: PathBuf,
        /// What is wrong, naming the key and the expected shape.
        msg: String,
    },
    /// A PLY file is malformed.
    #[error("{path}: PLY: {msg}")]
    Ply {
        /// File concerned.
        path: PathBuf,
        /// What is wrong, naming the header line or property.
        msg: String,
    },
    /// An in-memory argument has the wrong shape.
    #[error("{what}: expected {expected}, got {got}")]
    Shape {
        /// Which argument or field.
        what: String,
        /// Expected shape or length.
        expected: String,
        /// Actual shape or length.
        got: String,
    },
    /// An argument has an invalid value.
    #[error("{0}")]
    Invalid(String),
}

impl RenderError {
    /// Builds a [`RenderError::Shape`] for a slice whose length is wrong.
    pub fn len(what: &str, expected: usize, got: usize) -> Self {
        RenderError::Shape {
            what: what.to_string(),
            expected: format!("length {expected}"),
            got: format!("length {got}"),
        }
    }
}

/// Result alias of this crate.
pub type Result<T> = std::result::Result<T, RenderError>;
