//! The crate's error type.

use std::path::PathBuf;

/// Everything that can go wrong in `biorob-sim`.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// The model file could not be read.
    #[error("cannot read model file {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The model file was read but is not a valid arm model.
    #[error("model file {path}: {message}")]
    Model {
        /// The file.
        path: PathBuf,
        /// What is wrong, naming the element or field.
        message: String,
    },
    /// An argument (trajectory, option, configuration) is unusable.
    #[error("invalid input: {0}")]
    InvalidInput(String),
}

impl SimError {
    pub(crate) fn model(path: &std::path::Path, message: impl Into<String>) -> Self {
        SimError::Model { path: path.to_path_buf(), message: message.into() }
    }
}
