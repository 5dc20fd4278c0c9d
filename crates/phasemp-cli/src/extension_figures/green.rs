//! `green.svg` (putt runs, the summary's `putt` section): the green seen
//! from above in the putt's frame, the ball's path for the original and
//! the optimized movement, for the policy mean after every iteration and
//! the best sample, and the hole.

use crate::figures::{Line, OPTIMIZED, ORIGINAL, Panel, TARGET, draw_with, read_table};
use phasemp_experiment::atomic::Durability;
use phasemp_experiment::error::Error;
use phasemp_experiment::files;
use phasemp_experiment::formats;
use phasemp_experiment::plant::putt::{BALL, BALL_LEARNING, BALL_TOPIC, PuttSummary};
use plotters::style::RGBColor;
use std::path::Path;

/// Draws `green.svg` into the run directory `dir` from the summary's
/// `putt` section.
pub(crate) fn draw(dir: &Path, section: &serde_json::Value, durability: Durability) -> Result<(), Error> {
    let path = dir.join("green.svg");
    let putt: PuttSummary = serde_json::from_value(section.clone())
        .map_err(|e| Error::run_file(&dir.join(files::SUMMARY), format!("its putt section: {e}")))?;
    draw_green(dir, &putt, &path, durability)
}

/// The green from above: distance along the putt's line from the ball
/// (x) and across it, positive to the left (y), both in metres.
fn draw_green(dir: &Path, putt: &PuttSummary, path: &Path, durability: Durability) -> Result<(), Error> {
    let (b, d) = (putt.layout.ball, putt.layout.direction);
    let frame = |x: f64, y: f64| {
        let (dx, dy) = (x - b[0], y - b[1]);
        (dx * d[0] + dy * d[1], -dx * d[1] + dy * d[0])
    };
    let mut p = Panel {
        title: "the green from above".into(),
        y_label: "across the line (m)".into(),
        ..Panel::default()
    };
    let learning = dir.join(BALL_LEARNING);
    if learning.exists() {
        learning_paths(&learning, &frame, &mut p)?;
    }
    for (stem, label, color, figures) in [
        (files::EXECUTED_INITIAL, "original", ORIGINAL, &putt.original),
        (files::EXECUTED_OPTIMIZED, "optimized", OPTIMIZED, &putt.optimized),
    ] {
        let file = dir.join(format!("{}_{stem}.csv", BALL));
        let ball = formats::read(&file, BALL_TOPIC)?;
        let (x, y): (Vec<f64>, Vec<f64>) = ball.positions.row_iter().map(|r| frame(r[0], r[1])).unzip();
        let end = if figures.holed {
            "holed".to_string()
        } else {
            format!("{:.2} m from the hole", figures.final_distance)
        };
        p.lines.push(Line { label: format!("{label} ({end})"), color, x, y });
    }
    let (hx, hy) = frame(putt.layout.hole[0], putt.layout.hole[1]);
    p.points.push((hx, hy, TARGET, format!("hole, {:.2} m", putt.green.hole_distance)));
    p.points.push((0.0, 0.0, RGBColor(0, 0, 0), "ball at rest".into()));
    draw_with(path, "along the putt's line (m)", &[p], durability)
}

/// The ball's path for every iteration's policy mean (grey, darker for
/// later iterations) and for the best sample, from `ball_learning.csv`.
fn learning_paths(path: &Path, frame: &dyn Fn(f64, f64) -> (f64, f64), p: &mut Panel) -> Result<(), Error> {
    let (header, rows) = read_table(path)?;
    if header != ["putt", "time", "x", "y", "z"] {
        return Err(Error::run_file(
            path,
            format!("header is {}, expected putt,time,x,y,z", header.join(",")),
        ));
    }
    let mut putts: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
    for (i, row) in rows.iter().enumerate() {
        let number = |c: usize| {
            row[c]
                .parse::<f64>()
                .map_err(|_| Error::run_file(path, format!("row {}: {:?} is not a number", i + 2, row[c])))
        };
        let point = frame(number(2)?, number(3)?);
        match putts.last_mut() {
            Some((name, points)) if *name == row[0] => points.push(point),
            _ => putts.push((row[0].clone(), vec![point])),
        }
    }
    let iterations = putts.iter().filter(|(n, _)| n != "best").count().max(1);
    for (k, (name, points)) in putts.into_iter().enumerate() {
        let (x, y) = points.into_iter().unzip();
        let (label, color) = if name == "best" {
            ("best sample".to_string(), TARGET)
        } else {
            let shade = (200.0 - 150.0 * k as f64 / iterations as f64) as u8;
            let label = if k == 0 {
                "policy mean after each iteration (darker: later)".into()
            } else {
                String::new()
            };
            (label, RGBColor(shade, shade, shade))
        };
        p.lines.push(Line { label, color, x, y });
    }
    Ok(())
}
