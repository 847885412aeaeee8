//! The error type of the pipeline.

use std::path::PathBuf;

/// Everything a pipeline step can fail with; each names its file or option.
#[derive(Debug, thiserror::Error)]
pub enum PipelineError {
    /// Options that cannot work (out of range, contradicting each other).
    #[error("{0}")]
    Invalid(String),
    /// A step failed on a file.
    #[error("{path}: {source}")]
    File {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        #[source]
        source: Box<PipelineError>,
    },
    /// From the photo front end.
    #[error(transparent)]
    Vision(#[from] vision::VisionError),
    /// From the avatar crate.
    #[error(transparent)]
    Avatar(#[from] avatar::AvatarError),
    /// From the dynamic module.
    #[error(transparent)]
    Dynamics(#[from] dynamics::DynamicsError),
    /// From the body model.
    #[error(transparent)]
    Body(#[from] body::BodyError),
    /// From the rasterizer.
    #[error(transparent)]
    Render(#[from] render::RenderError),
}

impl PipelineError {
    /// This error, said of `path`.
    pub fn in_file(self, path: &std::path::Path) -> PipelineError {
        PipelineError::File {
            path: path.to_path_buf(),
            source: Box::new(self),
        }
    }
}

/// Result with [`PipelineError`].
pub type Result<T> = std::result::Result<T, PipelineError>;
