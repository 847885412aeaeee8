//! Errors of the body crate.

use std::path::PathBuf;

/// Everything that can go wrong loading or evaluating a body model or motion.
#[derive(Debug, thiserror::Error)]
pub enum BodyError {
    /// A file could not be opened or read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// A file was read but its content is not what was expected.
    #[error("{path}: {message}")]
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong, naming the key and the expected shape where relevant.
        message: String,
    },
    /// A parameter passed in code is invalid (wrong length, NaN, ...).
    #[error("invalid input: {0}")]
    Invalid(String),
}

impl BodyError {
    /// A format error for `path` with `message`.
    pub fn format(path: impl Into<PathBuf>, message: impl Into<String>) -> Self {
        BodyError::Format {
            path: path.into(),
            message: message.into(),
        }
    }

    /// An I/O error for `path`.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        BodyError::Io {
            path: path.into(),
            source,
        }
    }
}
