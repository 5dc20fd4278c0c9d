//! The library's error type. Its variants say what failed: what the user
//! asked for (a config, a sweep file, a command's use) or what happened
//! when it ran; a front end decides what each means to its caller (the
//! command's exit codes are in its `main.rs`).

use crate::atomic::IoError;
use crate::config::ConfigError;
use crate::trajectory::TrajectoryError;
use std::path::PathBuf;

/// Everything that can stop a command.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A bad config: what the user wrote.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// A request that cannot be carried out as asked: what the user asked
    /// for (an output directory in the way, a run in progress, a resume of
    /// another run).
    #[error("{0}")]
    Usage(String),
    /// A trajectory file that cannot be read or used.
    #[error(transparent)]
    Trajectory(#[from] TrajectoryError),
    /// A file that cannot be read or written.
    #[error(transparent)]
    Io(#[from] IoError),
    /// The computation failed.
    #[error("{what}")]
    Core {
        /// What was being computed.
        what: String,
        /// Why it failed.
        #[source]
        source: phasemp_core::Error,
    },
    /// The arm simulation failed, or its model file is missing or invalid
    /// (the message names the file).
    #[error("{what}: {source}")]
    Sim {
        /// What was being done.
        what: String,
        /// Why it failed.
        #[source]
        source: biorob_sim::RolloutError,
    },
    /// A plant could not execute a trajectory: a plant of
    /// the caller's, e.g. a Python callable, that failed.
    #[error("{what}: {message}")]
    Plant {
        /// What was being executed.
        what: String,
        /// Why it failed.
        message: String,
    },
    /// A checkpoint or run-directory file that cannot be used.
    #[error("{}: {message}", path.display())]
    RunFile {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A bad sweep file or case: what the user wrote.
    #[error("{}: {message}", file.display())]
    Sweep {
        /// The sweep file.
        file: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A figure could not be drawn.
    #[error("{}: cannot draw the figure: {message}", path.display())]
    Figure {
        /// The SVG file.
        path: PathBuf,
        /// Why.
        message: String,
    },
}

impl Error {
    /// A problem with a run-directory file.
    pub fn run_file(path: &std::path::Path, message: impl Into<String>) -> Error {
        Error::RunFile { path: path.to_path_buf(), message: message.into() }
    }
}

/// Converts any core error type into [`Error::Core`] for `what`.
pub fn core<E: Into<phasemp_core::Error>>(what: &str) -> impl FnOnce(E) -> Error + '_ {
    move |e| Error::Core { what: what.to_string(), source: e.into() }
}

/// Converts a simulator error into [`Error::Sim`] for `what`.
pub fn sim<E: Into<biorob_sim::RolloutError>>(what: &str) -> impl FnOnce(E) -> Error + '_ {
    move |e| Error::Sim { what: what.to_string(), source: e.into() }
}

/// `e` and its causes, each once (a cause its parent already quotes is
/// left out).
pub fn chain(e: &dyn std::error::Error) -> String {
    let mut text = e.to_string();
    let mut cause = e.source();
    while let Some(c) = cause {
        let c_text = c.to_string();
        if !text.contains(&c_text) {
            text = format!("{text}: {c_text}");
        }
        cause = c.source();
    }
    text
}
