//! The viewer's error type.

/// What building a bundle or serving one can fail with.
#[derive(Debug, thiserror::Error)]
pub enum ViewerError {
    /// From the pipeline (reading the avatar, the motion, animating, editing).
    #[error(transparent)]
    Pipeline(#[from] pipeline::PipelineError),
    /// Options or requests that cannot work.
    #[error("{0}")]
    Invalid(String),
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: std::path::PathBuf,
        /// What went wrong.
        source: std::io::Error,
    },
}

/// Result with [`ViewerError`].
pub type Result<T> = std::result::Result<T, ViewerError>;
