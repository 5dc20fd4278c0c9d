//! What a plant or a task adds to a run's outputs: its sections of
//! `summary.json`, its files, the MCAP topics of its executions, its
//! columns of `history.csv` and `sweep.csv`. The run, the summary and the
//! sweep write what an [`Extension`] gives them and know nothing of it; a
//! plant kind brings figures of its sections ([`SectionFigure`]) that the
//! front end draws.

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

/// A figure of the runs whose `summary.json` has the section `section`,
/// drawn by the front end (the command draws SVG; the library draws
/// nothing). A plant kind brings its figures with its registration
/// ([`crate::registry::PlantKind`]), so a redraw from a run directory
/// draws them as the run did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SectionFigure {
    /// The summary section whose presence asks for the figure.
    pub section: &'static str,
    /// What is drawn.
    pub figure: Figure,
}

/// What a [`SectionFigure`] draws.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Figure {
    /// A drawing of the front end's own, by name (the built-in plants'
    /// green, flight and energy figures); a front end without it reports
    /// an error naming it.
    Drawing(&'static str),
    /// Curves read from the run's CSV files, described here and drawn by
    /// any front end.
    Plot(Plot),
}

/// A figure of stacked panels sharing the abscissa.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plot {
    /// The file written into the run directory, e.g. `lag.svg`.
    pub file: &'static str,
    /// The abscissa's label.
    pub x_label: &'static str,
    /// The panels, top to bottom.
    pub panels: &'static [PlotPanel],
}

/// One panel of a [`Plot`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlotPanel {
    /// Its caption.
    pub title: &'static str,
    /// The ordinate's label.
    pub y_label: &'static str,
    /// Its curves.
    pub series: &'static [Series],
}

/// A curve: the columns `x` and `y` of the CSV file `file` of the run
/// directory, with a header row (an empty field is no point).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Series {
    /// The legend label.
    pub label: &'static str,
    /// The file, e.g. `lag.csv`.
    pub file: &'static str,
    /// The abscissa's column header.
    pub x: &'static str,
    /// The ordinate's column header.
    pub y: &'static str,
}
