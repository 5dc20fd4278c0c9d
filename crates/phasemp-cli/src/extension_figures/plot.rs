//! Any `Figure::Plot`: its panels' curves read from the run's CSV files.

use crate::figures::{ORIGINAL, PALETTE, Panel, column, draw_with, line, read_table};
use phasemp_experiment::atomic::Durability;
use phasemp_experiment::error::Error;
use phasemp_experiment::plant::extension::{Plot, Series};
use std::path::Path;

/// Draws `plot` into the run directory `dir`.
pub(crate) fn draw(dir: &Path, plot: &Plot, durability: Durability) -> Result<(), Error> {
    let mut panels = Vec::with_capacity(plot.panels.len());
    for spec in plot.panels {
        let mut panel = Panel { title: spec.title.into(), y_label: spec.y_label.into(), ..Panel::default() };
        for (k, series) in spec.series.iter().enumerate() {
            let (x, y) = points(dir, series)?;
            let color = if k == 0 { ORIGINAL } else { PALETTE[(k - 1) % PALETTE.len()] };
            panel.lines.push(line(series.label, color, &x, y.into_iter()));
        }
        panels.push(panel);
    }
    draw_with(&dir.join(plot.file), plot.x_label, &panels, durability)
}

/// The points of `series`, without the rows where either field is empty.
fn points(dir: &Path, series: &Series) -> Result<(Vec<f64>, Vec<f64>), Error> {
    let file = dir.join(series.file);
    let (header, rows) = read_table(&file)?;
    let x = column(&file, &header, &rows, series.x)?;
    let y = column(&file, &header, &rows, series.y)?;
    Ok(x.into_iter().zip(y).filter(|(x, y)| !x.is_nan() && !y.is_nan()).unzip())
}
