//! What a plant or a task adds to a run's outputs: its sections of
//! `summary.json`, its files, the MCAP topics of its executions, its
//! columns of `history.csv` and `sweep.csv`. The run, the summary and the
//! sweep write what an [`Extension`] gives them and know nothing of it; the
//! command draws a figure for a section it has a drawing for.

use super::execution::{Execution, Flags};
use crate::atomic::Durability;
use crate::error::Error;
use crate::mcap_io::PointTopic;
use std::path::Path;

/// One iteration of a finished run, as an extension sees it.
#[derive(Debug, Clone, Copy)]
pub struct Iteration<'a> {
    /// The policy mean after the update.
    pub mean: &'a [f64],
    /// The rollouts the plant flagged in it, by cause.
    pub flags: Option<&'a Flags>,
}

/// A finished run, as its extensions see it.
#[derive(Debug, Clone, Copy)]
pub struct FinishedRun<'a> {
    /// `mu_0` executed whole, and the stem of its files
    /// (`executed_initial`).
    pub initial: (&'a str, &'a Execution),
    /// The final policy mean executed whole, and the stem of its files
    /// (`executed_optimized`).
    pub optimized: (&'a str, &'a Execution),
    /// Every iteration, in order.
    pub iterations: &'a [Iteration<'a>],
    /// The best sample's `theta`, if any sample was rewarded.
    pub best: Option<&'a [f64]>,
    /// The run's `output.topic`, for trajectory files of its own.
    pub topic: &'a str,
    /// How the files are made durable.
    pub durability: Durability<'a>,
}

/// A column of `history.csv`: its header and one value per iteration.
#[derive(Debug, Clone, PartialEq)]
pub struct Column {
    /// The header.
    pub header: String,
    /// One value per iteration (empty where there is none).
    pub values: Vec<String>,
}

/// A column of `sweep.csv`, read from a case's `summary.json`: the value at
/// `pointer` (a JSON pointer) in its section `section`, empty where the
/// case has none.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SweepColumn {
    /// The header.
    pub header: &'static str,
    /// The summary section.
    pub section: &'static str,
    /// Where in the section, e.g. `/optimized/positive_work`.
    pub pointer: &'static str,
}

/// What a plant or a task adds to a run's outputs. Every method adds
/// nothing by default.
pub trait Extension: Send + Sync {
    /// Its sections of `summary.json`, by key, in order.
    fn summary(&self, _run: &FinishedRun) -> Result<Vec<(&'static str, serde_json::Value)>, Error> {
        Ok(Vec::new())
    }

    /// Writes its files of the run into `dir`; returns what the summary
    /// should warn of.
    fn write(&self, _run: &FinishedRun, _dir: &Path) -> Result<Vec<String>, Error> {
        Ok(Vec::new())
    }

    /// The point topics it adds to `execution`'s MCAP file.
    fn points<'a>(&'a self, _execution: &'a Execution) -> Vec<PointTopic<'a>> {
        Vec::new()
    }

    /// Its columns of `history.csv`.
    fn history(&self, _iterations: &[Iteration]) -> Vec<Column> {
        Vec::new()
    }
}
