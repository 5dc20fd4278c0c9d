//! `flight.svg` (throw runs, the summary's `throw` section): the ball's
//! flight for the original and the optimized movement, from above (with
//! the target and the landing points) and from the side, in the throw's
//! frame.

use crate::figures::{Line, OPTIMIZED, ORIGINAL, Panel, TARGET, draw_with};
use phasemp_experiment::atomic::Durability;
use phasemp_experiment::error::Error;
use phasemp_experiment::files;
use phasemp_experiment::formats;
use phasemp_experiment::plant::throw::{FLIGHT, FLIGHT_TOPIC, ThrowSummary};
use plotters::style::RGBColor;
use std::path::Path;

/// Draws `flight.svg` into the run directory `dir` from the summary's
/// `throw` section.
pub(crate) fn draw(dir: &Path, section: &serde_json::Value, durability: Durability) -> Result<(), Error> {
    let throw: ThrowSummary = serde_json::from_value(section.clone())
        .map_err(|e| Error::run_file(&dir.join(files::SUMMARY), format!("its throw section: {e}")))?;
    draw_flight(dir, &throw, &dir.join("flight.svg"), durability)
}

/// From above: along the throw's line from the release point (x) and
/// across it, positive to the left (y); from the side: along the line (x)
/// and height (z), all in metres.
fn draw_flight(dir: &Path, throw: &ThrowSummary, path: &Path, durability: Durability) -> Result<(), Error> {
    let (o, d) = (throw.layout.origin, throw.layout.direction);
    let frame = |x: f64, y: f64| {
        let (dx, dy) = (x - o[0], y - o[1]);
        (dx * d[0] + dy * d[1], -dx * d[1] + dy * d[0])
    };
    let mut top = Panel {
        title: "the flights from above".into(),
        y_label: "across the line (m)".into(),
        ..Panel::default()
    };
    let mut side =
        Panel { title: "the flights from the side".into(), y_label: "height (m)".into(), ..Panel::default() };
    for (stem, label, color, figures) in [
        (files::EXECUTED_INITIAL, "original", ORIGINAL, &throw.original),
        (files::EXECUTED_OPTIMIZED, "optimized", OPTIMIZED, &throw.optimized),
    ] {
        let flight = formats::read(&dir.join(format!("{FLIGHT}_{stem}.csv")), FLIGHT_TOPIC)?;
        let (along, across): (Vec<f64>, Vec<f64>) =
            flight.positions.row_iter().map(|r| frame(r[0], r[1])).unzip();
        let height = flight.positions.column(2).iter().copied().collect();
        let end = match figures.distance {
            Some(distance) => format!("{distance:.3} m from the target"),
            None => "not landed".to_string(),
        };
        top.lines.push(Line { label: format!("{label} ({end})"), color, x: along.clone(), y: across });
        side.lines.push(Line { label: label.to_string(), color, x: along, y: height });
        if let Some(p) = figures.landing {
            let (x, y) = frame(p[0], p[1]);
            top.points.push((x, y, color, format!("{label} landing")));
        }
    }
    let (tx, ty) = frame(throw.layout.target[0], throw.layout.target[1]);
    top.points.push((tx, ty, TARGET, format!("target, {:.2} m", throw.options.target_distance)));
    top.points.push((0.0, 0.0, RGBColor(0, 0, 0), "release (original)".into()));
    side.hlines.push((throw.options.floor_height, RGBColor(0, 0, 0)));
    draw_with(path, "along the throw's line from the release (m)", &[top, side], durability)
}
