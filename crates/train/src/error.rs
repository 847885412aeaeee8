//! The train crate's error type.

use std::path::PathBuf;

/// Errors of datasets, losses, metrics, training and evaluation.
#[derive(Debug, thiserror::Error)]
pub enum TrainError {
    /// The LPIPS network's weights or inputs.
    #[error(transparent)]
    Lpips(#[from] common::metrics::lpips::LpipsError),
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        source: std::io::Error,
    },
    /// A dataset file is missing, malformed or inconsistent.
    #[error("{path}: {msg}")]
    Data {
        /// The file or folder at fault.
        path: PathBuf,
        /// What is wrong with it.
        msg: String,
    },
    /// A weights or checkpoint file does not fit what reads it.
    #[error("{path}: {msg}")]
    Weights {
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        msg: String,
    },
    /// Inputs that do not fit together (sizes, lengths, values).
    #[error("{0}")]
    Invalid(String),
    /// From the avatar crate.
    #[error(transparent)]
    Avatar(#[from] avatar::AvatarError),
    /// From the renderer.
    #[error(transparent)]
    Render(#[from] render::RenderError),
    /// From the body model.
    #[error(transparent)]
    Body(#[from] body::BodyError),
    /// From the synthetic-data crate.
    #[error(transparent)]
    Synth(#[from] synth::SynthError),
    /// From the dynamic module.
    #[error(transparent)]
    Dynamics(#[from] dynamics::DynamicsError),
}

/// Result with [`TrainError`].
pub type Result<T> = std::result::Result<T, TrainError>;
