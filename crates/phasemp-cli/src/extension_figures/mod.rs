//! The command's own drawings of the sections that plants and tasks add
//! to `summary.json` (a kind names one with `Figure::Drawing`), and the
//! drawing of any `Figure::Plot` description.

mod energy;
mod flight;
mod green;
mod plot;

use phasemp_experiment::atomic::Durability;
use phasemp_experiment::error::Error;
use phasemp_experiment::files;
use phasemp_experiment::plant::{Figure, SectionFigure};
use std::path::Path;

/// Draws a figure into the run directory from its section and the run's files.
type Draw = fn(&Path, &serde_json::Value, Durability) -> Result<(), Error>;

/// The drawings by the name `Figure::Drawing` gives.
const DRAWINGS: [(&str, Draw); 3] =
    [("energy", energy::draw), ("green", green::draw), ("flight", flight::draw)];

/// Draws `figure` of the section `section` into the run directory `dir`;
/// a drawing the command does not have is an error naming it.
pub(crate) fn draw(
    dir: &Path,
    figure: &SectionFigure,
    section: &serde_json::Value,
    durability: Durability,
) -> Result<(), Error> {
    match figure.figure {
        Figure::Plot(plot) => plot::draw(dir, &plot, durability),
        Figure::Drawing(name) => match DRAWINGS.iter().find(|(n, _)| *n == name) {
            Some((_, draw)) => draw(dir, section, durability),
            None => Err(Error::run_file(
                &dir.join(files::SUMMARY),
                format!(
                    "its section {:?} asks for the figure {name:?}, which phasemp does not draw (it draws {})",
                    figure.section,
                    DRAWINGS.map(|(n, _)| format!("{n:?}")).join(", ")
                ),
            )),
        },
    }
}
