//! The `phasemp` command's library: everything the command does, callable
//! from other programs (the Python package runs experiments through it).
//!
//! - [`config`]: experiment configs (TOML) with located errors;
//! - [`trajectory`], [`mcap_io`], [`csv_io`]: trajectory files;
//! - [`experiment`]: demonstration, fit, target, parameter mode;
//! - [`run`]: `optimize` with checkpoints, resume and the run directory;
//! - [`arm`]: the simulated arm: model, executed trajectories, `demo`, `simulate`;
//! - [`summary`], [`figures`], [`commands`]: what a run writes and shows;
//! - [`atomic`]: files and directories that appear whole or not at all.
//!
//! Errors are [`error::Error`]; [`error::Error::exit_code`] maps them to the
//! command's exit codes.

#![warn(missing_docs)]

pub mod arm;
pub mod atomic;
pub mod commands;
pub mod config;
pub mod csv_io;
pub mod error;
pub mod experiment;
pub mod figures;
pub mod mcap_io;
pub mod run;
pub mod summary;
pub mod trajectory;
