//! The error type of the avatar crate.

use std::path::PathBuf;

/// Everything that can go wrong building, labelling, saving or loading an avatar.
#[derive(Debug, thiserror::Error)]
pub enum AvatarError {
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// A file was read but its content is wrong (version, body model, sizes, NaN, ...).
    #[error("{path}: {message}")]
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A parameter passed in code is invalid.
    #[error("invalid input: {0}")]
    Invalid(String),
    /// An error of the body crate.
    #[error(transparent)]
    Body(#[from] body::BodyError),
    /// An error of the render crate.
    #[error(transparent)]
    Render(#[from] render::RenderError),
    /// An error of the vision crate.
    #[error(transparent)]
    Vision(#[from] vision::VisionError),
}

impl AvatarError {
    /// A format error naming `path`.
    pub fn format(path: impl Into<PathBuf>, message: impl Into<String>) -> Self {
        AvatarError::Format {
            path: path.into(),
            message: message.into(),
        }
    }

    /// An I/O error naming `path`.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        AvatarError::Io {
            path: path.into(),
            source,
        }
    }
}

/// Result with [`AvatarError`].
pub type Result<T> = std::result::Result<T, AvatarError>;
