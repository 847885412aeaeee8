//! The dynamics crate's error type.

use std::path::PathBuf;

/// Errors of the dynamic module.
#[derive(Debug, thiserror::Error)]
pub enum DynamicsError {
    /// A checkpoint could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        source: std::io::Error,
    },
    /// A checkpoint that does not fit this architecture or is malformed.
    #[error("{path}: {msg}")]
    Checkpoint {
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        msg: String,
    },
    /// Inputs that do not fit the model (lengths, NaN, sizes).
    #[error("{0}")]
    Invalid(String),
    /// From the avatar crate.
    #[error(transparent)]
    Avatar(#[from] avatar::AvatarError),
    /// From the body model.
    #[error(transparent)]
    Body(#[from] body::BodyError),
}

/// Result with [`DynamicsError`].
pub type Result<T> = std::result::Result<T, DynamicsError>;
