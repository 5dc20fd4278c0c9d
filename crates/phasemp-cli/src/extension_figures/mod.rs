//! Figures of the sections that plants and tasks add to `summary.json`:
//! one registration line each.

mod energy;
mod flight;
mod green;

use phasemp_experiment::atomic::Durability;
use phasemp_experiment::error::Error;
use std::path::Path;

/// A figure drawn for runs whose summary has `section`.
pub(crate) struct SectionFigure {
    /// The summary section.
    pub section: &'static str,
    /// Draws it into the run directory from the section and the run's files.
    pub draw: fn(&Path, &serde_json::Value, Durability) -> Result<(), Error>,
}

/// The figures of the built-in plants' sections.
pub(crate) const FIGURES: [SectionFigure; 3] = [
    SectionFigure { section: "energy", draw: energy::draw },
    SectionFigure { section: "putt", draw: green::draw },
    SectionFigure { section: "throw", draw: flight::draw },
];
