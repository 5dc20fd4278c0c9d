//! # phasemp-experiment
//!
//! phasemp's application library, shared by the `phasemp` command and the
//! Python package: an experiment from its config to its run directory.
//!
//! - [`config`]: experiment configs (TOML) with located errors;
//! - [`trajectory`], [`mcap_io`], [`csv_io`]: trajectory files;
//! - [`demonstration`]: the recording, resampled and fitted;
//! - [`mode`]: what `theta` is;
//! - [`experiment`]: the pipeline: targets, mode, plant and task of a run;
//! - [`checkpoint`]: a run's checkpoint and records, and what a resume checks;
//! - [`files`]: the names of a run's files;
//! - [`plant`]: what executes the trajectories and measures them;
//! - [`task`]: what a run rewards;
//! - [`registry`]: the plant and task kinds, by name;
//! - [`run`]: an experiment with checkpoints, resume and the run directory;
//! - [`rundir`]: the directories phasemp makes: markers, locks, removal;
//! - [`arm`]: the simulated arm: model, executed trajectories, `demo`, `simulate`;
//! - [`summary`]: what a run measured;
//! - [`atomic`]: files and directories that appear whole or not at all;
//! - [`input`]: the files a user names, read only if regular and of a bounded size;
//! - [`digest`]: fingerprints of recordings, model files and run records.
//!
//! Figures are drawn by the front end that has a plotting library (the
//! command does, through [`run::RunOptions::figures`]); this crate writes
//! the data they are drawn from.
//!
//! Errors are [`error::Error`]; the command maps them to its exit codes.

#![warn(missing_docs)]

pub mod arm;
pub mod atomic;
pub mod checkpoint;
pub mod config;
pub mod csv_io;
pub mod demonstration;
pub mod digest;
pub mod error;
pub mod experiment;
pub mod files;
pub mod input;
pub mod mcap_io;
pub mod mode;
pub mod plant;
pub mod registry;
pub mod run;
pub mod rundir;
pub mod summary;
pub mod sweep;
pub mod task;
pub mod trajectory;
