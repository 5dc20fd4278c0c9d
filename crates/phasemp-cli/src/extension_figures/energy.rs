//! `energy.svg` (plants with motors, the summary's `energy` section): each
//! motor's torque and the motors' positive work so far, for the original
//! and the optimized movement as executed.

use crate::figures::{OPTIMIZED, ORIGINAL, Panel, draw_with, line};
use phasemp_experiment::atomic::Durability;
use phasemp_experiment::error::Error;
use phasemp_experiment::files;
use phasemp_experiment::formats;
use phasemp_experiment::plant::arm::MOTORS;
use phasemp_experiment::trajectory;
use std::path::Path;

/// Draws `energy.svg` into the run directory `dir`.
pub(crate) fn draw(dir: &Path, _section: &serde_json::Value, durability: Durability) -> Result<(), Error> {
    draw_energy(dir, &dir.join("energy.svg"), durability)
}

/// Torque per joint, then the positive work of all motors so far, from
/// `motors_executed_{initial,optimized}.csv`.
fn draw_energy(dir: &Path, path: &Path, durability: Durability) -> Result<(), Error> {
    let read = |stem: &str| {
        let file = dir.join(format!("{}_{stem}.csv", MOTORS));
        formats::read(&file, trajectory::DEFAULT_TOPIC)
    };
    let runs = [
        ("original", ORIGINAL, read(files::EXECUTED_INITIAL)?),
        ("optimized", OPTIMIZED, read(files::EXECUTED_OPTIMIZED)?),
    ];
    let joints = runs[0].2.names.len() / 2;
    let mut panels = Vec::new();
    for j in 0..joints {
        let name = runs[0].2.names[j].trim_start_matches("tau_").to_string();
        let mut p = Panel {
            title: format!("motor torque, joint {} ({name})", j + 1),
            y_label: "N m".into(),
            ..Panel::default()
        };
        for (label, color, t) in &runs {
            p.lines.push(line(label, *color, &t.times, t.positions.column(j).iter().copied()));
        }
        panels.push(p);
    }
    let mut work =
        Panel { title: "positive work of all motors so far".into(), y_label: "J".into(), ..Panel::default() };
    for (label, color, t) in &runs {
        let total = t.positions.row_iter().map(|r| r.iter().skip(joints).sum::<f64>());
        let last = t.positions.row(t.len() - 1).iter().skip(joints).sum::<f64>();
        work.lines.push(line(&format!("{label} ({last:.3} J)"), *color, &t.times, total));
    }
    panels.push(work);
    draw_with(path, "time (s)", &panels, durability)
}
