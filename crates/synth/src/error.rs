//! Errors of the synth crate.

use std::path::PathBuf;

/// Everything that can go wrong making or reading synthetic data.
#[derive(Debug, thiserror::Error)]
pub enum SynthError {
    /// A parameter is invalid (unknown garment, zero frames, ...).
    #[error("invalid input: {0}")]
    Invalid(String),
    /// A file or folder could not be read or written.
    #[error("{path}: {message}")]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
    /// A file was read but its content is wrong.
    #[error("{path}: {message}")]
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// The body layer failed (model, motion file, ...).
    #[error(transparent)]
    Body(#[from] body::BodyError),
    /// The renderer failed.
    #[error("render: {0}")]
    Render(#[from] render::RenderError),
}

impl SynthError {
    /// An I/O error on `path`.
    pub fn io(path: &std::path::Path, e: impl std::fmt::Display) -> Self {
        SynthError::Io {
            path: path.to_path_buf(),
            message: e.to_string(),
        }
    }

    /// A format error on `path`.
    pub fn format(path: &std::path::Path, message: impl Into<String>) -> Self {
        SynthError::Format {
            path: path.to_path_buf(),
            message: message.into(),
        }
    }
}

/// Result alias of the crate.
pub type Result<T> = std::result::Result<T, SynthError>;
