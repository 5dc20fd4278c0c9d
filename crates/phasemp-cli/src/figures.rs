//! SVG figures of a run (the paper's Figs. 3-10) and of a comparison of
//! runs, drawn with plotters from the files of the run directory, so that
//! `phasemp report` can redraw them at any time.
//!
//! - `trajectories.svg`: every joint, original and optimized, with the
//!   crossing of the point of interest marked (Figs. 3-5, 8-9, left);
//! - `velocities.svg`: joint velocities, crossings and the target velocity
//!   marked (Figs. 3-5, 8-9, right);
//! - `phase.svg`: the phase before and after (Figs. 6, 10);
//! - `reward.svg`: mean reward per iteration with +-1 std (Fig. 7);
//! - one figure for each section of `summary.json` that the registry's
//!   plant kinds bring a figure of (`RunResults::figures`): the command's
//!   own drawings or any described plot.
//!
//! Runs on an executing plant add the optimized trajectory as the plant
//! executed it, and mark the crossings on what was executed (where the
//! reward is measured).

use phasemp_core::crossing::nth_crossing;
use phasemp_experiment::atomic::{self, Durability};
use phasemp_experiment::error::Error;
use phasemp_experiment::files;
use phasemp_experiment::formats;
use phasemp_experiment::plant::SectionFigure;
use phasemp_experiment::registry::Registry;
use phasemp_experiment::run::RunResults;
use phasemp_experiment::summary::{self, Summary, TargetSummary};
use phasemp_experiment::trajectory::{self, Trajectory};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

pub(crate) const ORIGINAL: RGBColor = RGBColor(31, 119, 180);
pub(crate) const OPTIMIZED: RGBColor = RGBColor(214, 39, 40);
pub(crate) const TARGET: RGBColor = RGBColor(44, 160, 44);
const EXECUTED: RGBColor = RGBColor(255, 127, 14);
pub(crate) const PALETTE: [RGBColor; 6] = [
    RGBColor(214, 39, 40),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(44, 160, 44),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
];

/// One curve.
pub struct Line {
    /// Legend label.
    pub label: String,
    /// Color.
    pub color: RGBColor,
    /// Abscissae.
    pub x: Vec<f64>,
    /// Ordinates.
    pub y: Vec<f64>,
}

/// A shaded band: points `(x, low, high)`.
pub type Band = Vec<(f64, f64, f64)>;

/// One plot of a figure.
#[derive(Default)]
pub struct Panel {
    /// Caption.
    pub title: String,
    /// Y axis label.
    pub y_label: String,
    /// Curves.
    pub lines: Vec<Line>,
    /// Bands `(x, low, high)` drawn under the lines.
    pub bands: Vec<(RGBColor, Band)>,
    /// Marked points `(x, y, color, label)`.
    pub points: Vec<(f64, f64, RGBColor, String)>,
    /// Horizontal reference lines.
    pub hlines: Vec<(f64, RGBColor)>,
    /// The abscissa counts (iterations): label integers only.
    pub integer_x: bool,
}

/// Draws `panels` stacked vertically into the SVG `path`.
pub fn draw(path: &Path, x_label: &str, panels: &[Panel]) -> Result<(), Error> {
    draw_with(path, x_label, panels, Durability::Synced)
}

/// [`draw`], the file written with `durability`.
pub(crate) fn draw_with(
    path: &Path,
    x_label: &str,
    panels: &[Panel],
    durability: Durability,
) -> Result<(), Error> {
    let height = 60 + 280 * panels.len() as u32;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (960, height)).into_drawing_area();
        let fail = |e: String| Error::Figure { path: path.to_path_buf(), message: e };
        root.fill(&WHITE).map_err(|e| fail(e.to_string()))?;
        for (area, panel) in root.split_evenly((panels.len(), 1)).iter().zip(panels) {
            draw_panel(area, x_label, panel).map_err(fail)?;
        }
        root.present().map_err(|e| fail(e.to_string()))?;
    }
    Ok(atomic::write_bytes_with(path, durability, svg.as_bytes())?)
}

/// Most points a curve is drawn with: a longer one keeps, in each of
/// `MAX_POINTS / 2` equal runs of its samples, the lowest and the highest
/// (in their order), so its envelope and extremes stay as they are. A
/// panel's plot area is under 900 of the figure's 960 pixels wide: a run
/// per pixel column, and fewer points to write.
pub const MAX_POINTS: usize = 1800;

/// The points of a curve to draw (see [`MAX_POINTS`]).
pub fn decimated(x: &[f64], y: &[f64]) -> Vec<(f64, f64)> {
    let n = x.len().min(y.len());
    if n <= MAX_POINTS {
        return x.iter().copied().zip(y.iter().copied()).take(n).collect();
    }
    let buckets = MAX_POINTS / 2;
    let mut out = Vec::with_capacity(MAX_POINTS);
    for b in 0..buckets {
        let (lo, hi) = (b * n / buckets, ((b + 1) * n / buckets).max(b * n / buckets + 1));
        let run = lo..hi.min(n);
        let lowest = run.clone().min_by(|&i, &j| y[i].total_cmp(&y[j])).expect("non-empty run");
        let highest = run.max_by(|&i, &j| y[i].total_cmp(&y[j])).expect("non-empty run");
        out.push((x[lowest.min(highest)], y[lowest.min(highest)]));
        if lowest != highest {
            out.push((x[lowest.max(highest)], y[lowest.max(highest)]));
        }
    }
    out
}

fn draw_panel(area: &DrawingArea<SVGBackend, Shift>, x_label: &str, panel: &Panel) -> Result<(), String> {
    let (x0, x1, y0, y1) = extent(panel);
    let mut chart = ChartBuilder::on(area)
        .caption(&panel.title, ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(36)
        .y_label_area_size(64)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|e| e.to_string())?;
    let integer = |x: &f64| if x.fract() == 0.0 { format!("{x:.0}") } else { String::new() };
    let mut mesh = chart.configure_mesh();
    mesh.x_desc(x_label).y_desc(&panel.y_label).light_line_style(WHITE.mix(0.0));
    if panel.integer_x {
        mesh.x_labels(((x1 - x0).round() as usize + 1).min(11)).x_label_formatter(&integer);
    }
    mesh.draw().map_err(|e| e.to_string())?;
    for (color, band) in &panel.bands {
        let mut poly: Vec<(f64, f64)> = band.iter().map(|(x, lo, _)| (*x, *lo)).collect();
        poly.extend(band.iter().rev().map(|(x, _, hi)| (*x, *hi)));
        chart
            .draw_series(std::iter::once(Polygon::new(poly, color.mix(0.2).filled())))
            .map_err(|e| e.to_string())?;
    }
    for (y, color) in &panel.hlines {
        chart
            .draw_series(DashedLineSeries::new(vec![(x0, *y), (x1, *y)], 6, 4, color.stroke_width(1)))
            .map_err(|e| e.to_string())?;
    }
    for line in &panel.lines {
        let color = line.color;
        let series = chart
            .draw_series(LineSeries::new(decimated(&line.x, &line.y), color.stroke_width(2)))
            .map_err(|e| e.to_string())?;
        // An unlabelled line (one of a family) has no legend entry.
        if !line.label.is_empty() {
            series
                .label(line.label.clone())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2)));
        }
    }
    for (x, y, color, label) in &panel.points {
        let c = *color;
        let series = chart
            .draw_series(std::iter::once(Circle::new((*x, *y), 5, c.filled())))
            .map_err(|e| e.to_string())?;
        if !label.is_empty() {
            series.label(label.clone()).legend(move |(x, y)| Circle::new((x + 10, y), 4, c.filled()));
        }
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.3))
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(|e| e.to_string())
}

/// Axis ranges holding everything in the panel, with a margin.
fn extent(panel: &Panel) -> (f64, f64, f64, f64) {
    let mut xs: Vec<f64> = panel.lines.iter().flat_map(|l| l.x.iter().copied()).collect();
    let mut ys: Vec<f64> = panel.lines.iter().flat_map(|l| l.y.iter().copied()).collect();
    for (_, band) in &panel.bands {
        xs.extend(band.iter().map(|b| b.0));
        ys.extend(band.iter().flat_map(|b| [b.1, b.2]));
    }
    xs.extend(panel.points.iter().map(|p| p.0));
    ys.extend(panel.points.iter().map(|p| p.1));
    ys.extend(panel.hlines.iter().map(|h| h.0));
    let range = |v: &[f64]| {
        let (lo, hi) = v
            .iter()
            .filter(|x| x.is_finite())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(*x), b.max(*x)));
        if !lo.is_finite() {
            (0.0, 1.0)
        } else if hi - lo < 1e-9 {
            (lo - 0.5, hi + 0.5)
        } else {
            (lo, hi)
        }
    };
    let (x0, x1) = range(&xs);
    let (y0, y1) = range(&ys);
    let pad = 0.08 * (y1 - y0);
    (x0, x1, y0 - pad, y1 + pad)
}

/// The data of a run directory that the figures show, read from its files.
struct RunData {
    summary: Summary,
    original: Trajectory,
    optimized: Trajectory,
    /// Executing plants: the optimized trajectory as the plant executed it.
    executed: Option<Trajectory>,
}

impl RunData {
    fn results<'a>(&'a self, figures: &'a [SectionFigure]) -> RunResults<'a> {
        RunResults {
            summary: &self.summary,
            original: &self.original,
            optimized: &self.optimized,
            executed: self.executed.as_ref(),
            figures,
        }
    }
}

fn read_run(dir: &Path) -> Result<RunData, Error> {
    let summary = summary::read(dir)?;
    let read = |stem: &str| formats::read(&dir.join(format!("{stem}.csv")), trajectory::DEFAULT_TOPIC);
    let executed_file = dir.join(format!("{}.csv", files::EXECUTED_OPTIMIZED));
    let executed = if executed_file.exists() { Some(read(files::EXECUTED_OPTIMIZED)?) } else { None };
    Ok(RunData { summary, original: read(files::ORIGINAL)?, optimized: read(files::OPTIMIZED)?, executed })
}

/// Forward-difference velocities of a trajectory, at the times of their
/// first sample (docs/method.md §2.5).
fn forward_velocities(t: &Trajectory) -> (Vec<f64>, nalgebra::DMatrix<f64>) {
    let n = t.len().max(1) - 1;
    let v = nalgebra::DMatrix::from_fn(n, t.names.len(), |i, j| {
        (t.positions[(i + 1, j)] - t.positions[(i, j)]) / (t.times[i + 1] - t.times[i])
    });
    (t.times[..n].to_vec(), v)
}

/// `target`'s crossing `(time, velocities)` in `t`.
fn crossing(t: &Trajectory, target: &TargetSummary) -> Option<(f64, Vec<f64>)> {
    let dt = t.times.get(1)? - t.times[0];
    let n = target.crossing;
    let c = nth_crossing(&t.positions, dt, target.joint - 1, target.position, n).ok()??;
    Some((t.times[c.index], c.velocity.iter().copied().collect()))
}

/// Draws every figure of the run directory `dir` from its files, the
/// built-in kinds' figures of its summary sections included.
pub fn redraw_run(dir: &Path) -> Result<(), Error> {
    redraw_run_with(dir, &Registry::builtin())
}

/// [`redraw_run`] with the figures of `registry`'s kinds.
pub fn redraw_run_with(dir: &Path, registry: &Registry) -> Result<(), Error> {
    draw_run(dir, &read_run(dir)?.results(registry.figures()), Durability::Synced)
}

/// Draws every figure of the run directory `dir`, its results `run`,
/// written with `durability`.
pub fn draw_run(dir: &Path, run: &RunResults, durability: Durability) -> Result<(), Error> {
    let d = durability;
    // The two large figures side by side, each with a small one.
    let (first, second) = rayon::join(
        || {
            draw_trajectories(run, &dir.join("trajectories.svg"), d)?;
            draw_phase(dir, run.summary, &dir.join("phase.svg"), d)
        },
        || {
            draw_velocities(run, &dir.join("velocities.svg"), d)?;
            draw_reward(dir, &dir.join("reward.svg"), d)
        },
    );
    first.and(second)?;
    for figure in run.figures {
        if let Some(section) = run.summary.sections.get(figure.section) {
            crate::extension_figures::draw(dir, figure, section, d)?;
        }
    }
    Ok(())
}

pub(crate) fn line(label: &str, color: RGBColor, x: &[f64], y: impl Iterator<Item = f64>) -> Line {
    Line { label: label.into(), color, x: x.to_vec(), y: y.collect() }
}

/// The run's targets: `targets` of a run with several, else `target`.
fn targets_of<'a>(run: &RunResults<'a>) -> Vec<&'a TargetSummary> {
    match run.summary.targets.as_slice() {
        [] => vec![&run.summary.target],
        many => many.iter().map(|t| &t.target).collect(),
    }
}

fn draw_trajectories(run: &RunResults, path: &Path, durability: Durability) -> Result<(), Error> {
    let targets = targets_of(run);
    let mut panels = Vec::new();
    for (d, name) in run.original.names.iter().enumerate() {
        let mut p = Panel {
            title: format!("joint {} ({name})", d + 1),
            y_label: "position (rad)".into(),
            ..Panel::default()
        };
        p.lines.push(line(
            "original",
            ORIGINAL,
            &run.original.times,
            run.original.positions.column(d).iter().copied(),
        ));
        p.lines.push(line(
            if run.executed.is_some() { "optimized (desired)" } else { "optimized" },
            OPTIMIZED,
            &run.optimized.times,
            run.optimized.positions.column(d).iter().copied(),
        ));
        if let Some(ex) = &run.executed {
            p.lines.push(line(
                "optimized, as executed",
                EXECUTED,
                &ex.times,
                ex.positions.column(d).iter().copied(),
            ));
        }
        for target in targets.iter().filter(|t| t.joint - 1 == d) {
            p.hlines.push((target.position, TARGET));
            let result_color = if run.executed.is_some() { EXECUTED } else { OPTIMIZED };
            for (t, color, label) in [
                (run.original, ORIGINAL, "original crossing"),
                (run.result(), result_color, "optimized crossing"),
            ] {
                if let Some((time, _)) = crossing(t, target) {
                    p.points.push((time, target.position, color, format!("{label} at {time:.3} s")));
                }
            }
        }
        panels.push(p);
    }
    draw_with(path, "time (s)", &panels, durability)
}

fn draw_velocities(run: &RunResults, path: &Path, durability: Durability) -> Result<(), Error> {
    let (to, vo) = forward_velocities(run.original);
    let (tp, vp) = forward_velocities(run.optimized);
    let executed = run.executed.map(forward_velocities);
    let result_color = if run.executed.is_some() { EXECUTED } else { OPTIMIZED };
    let targets = targets_of(run);
    let crossings: Vec<_> =
        targets.iter().map(|t| [crossing(run.original, t), crossing(run.result(), t)]).collect();
    let mut panels = Vec::new();
    for (d, name) in run.original.names.iter().enumerate() {
        let mut p = Panel {
            title: format!("joint {} ({name}) velocity", d + 1),
            y_label: "velocity (rad/s)".into(),
            ..Panel::default()
        };
        p.lines.push(line("original", ORIGINAL, &to, vo.column(d).iter().copied()));
        let label = if run.executed.is_some() { "optimized (desired)" } else { "optimized" };
        p.lines.push(line(label, OPTIMIZED, &tp, vp.column(d).iter().copied()));
        if let Some((te, ve)) = &executed {
            p.lines.push(line("optimized, as executed", EXECUTED, te, ve.column(d).iter().copied()));
        }
        for (target, crossings) in targets.iter().zip(&crossings) {
            for (c, color, label) in
                [(&crossings[0], ORIGINAL, "original"), (&crossings[1], result_color, "optimized")]
            {
                if let Some((time, v)) = c {
                    p.points.push((*time, v[d], color, format!("{label} at the crossing: {:.3}", v[d])));
                }
            }
            if let Some((time, _)) = &crossings[1] {
                p.points.push((
                    *time,
                    target.velocity[d],
                    TARGET,
                    format!("target {:.3}", target.velocity[d]),
                ));
            }
        }
        panels.push(p);
    }
    draw_with(path, "time (s)", &panels, durability)
}

/// A small CSV table: header and rows of text fields.
pub(crate) fn read_table(path: &Path) -> Result<(Vec<String>, Vec<Vec<String>>), Error> {
    let text = phasemp_experiment::input::read_text(path)
        .map_err(|e| phasemp_experiment::atomic::IoError::new(path, "cannot read", e))?;
    let mut lines = text.lines().filter(|l| !l.is_empty());
    let header = lines
        .next()
        .ok_or_else(|| Error::run_file(path, "empty file"))?
        .split(',')
        .map(String::from)
        .collect();
    Ok((header, lines.map(|l| l.split(',').map(String::from).collect()).collect()))
}

pub(crate) fn column(
    path: &Path,
    header: &[String],
    rows: &[Vec<String>],
    name: &str,
) -> Result<Vec<f64>, Error> {
    let c = header
        .iter()
        .position(|h| h == name)
        .ok_or_else(|| Error::run_file(path, format!("no column {name}")))?;
    rows.iter()
        .map(|r| r.get(c).and_then(|v| if v.is_empty() { Some(f64::NAN) } else { v.parse().ok() }))
        .collect::<Option<Vec<f64>>>()
        .ok_or_else(|| Error::run_file(path, format!("column {name} holds a row that is not a number")))
}

fn draw_phase(dir: &Path, summary: &Summary, path: &Path, durability: Durability) -> Result<(), Error> {
    let file = dir.join(files::PHASE);
    let (header, rows) = read_table(&file)?;
    let time = column(&file, &header, &rows, "time")?;
    let z = column(&file, &header, &rows, "z")?;
    let mut p = Panel {
        title: format!("phase before and after ({})", summary.mode.as_str()),
        y_label: "phase z".into(),
        ..Panel::default()
    };
    for (curve, color) in [("original", ORIGINAL), ("optimized", OPTIMIZED)] {
        let pick: Vec<usize> = (0..rows.len()).filter(|&i| rows[i][0] == curve).collect();
        let x: Vec<f64> = pick.iter().map(|&i| time[i]).collect();
        p.lines.push(line(curve, color, &x, pick.iter().map(|&i| z[i])));
    }
    draw_with(path, "time (s)", &[p], durability)
}

fn draw_reward(dir: &Path, path: &Path, durability: Durability) -> Result<(), Error> {
    let file = dir.join(files::HISTORY);
    let (header, rows) = read_table(&file)?;
    let it = column(&file, &header, &rows, "iteration")?;
    let mean = column(&file, &header, &rows, "mean_reward")?;
    let std = column(&file, &header, &rows, "std_reward")?;
    let policy = column(&file, &header, &rows, "policy_mean_reward")?;
    let band = it.iter().zip(&mean).zip(&std).map(|((x, m), s)| (*x, m - s, m + s)).collect();
    let p = Panel {
        title: "expected reward per iteration (mean ± 1 std of the samples)".into(),
        y_label: "reward".into(),
        lines: vec![
            line("mean sample reward", OPTIMIZED, &it, mean.into_iter()),
            line("reward of the policy mean", ORIGINAL, &it, policy.into_iter()),
        ],
        bands: vec![(OPTIMIZED, band)],
        integer_x: true,
        ..Panel::default()
    };
    draw_with(path, "iteration", &[p], durability)
}

/// Draws the comparison of several runs (e.g. the three Sec. V-A modes):
/// the joint of interest's position and velocity, original and each run's.
pub fn draw_comparison(runs: &[PathBuf], path: &Path) -> Result<(), Error> {
    let data = runs.iter().map(|d| read_run(d)).collect::<Result<Vec<_>, _>>()?;
    let first = &data[0];
    let target = &first.summary.target;
    let j = target.joint - 1;
    let mut pos = Panel {
        title: format!("joint {} ({}) position", target.joint, target.joint_name),
        y_label: "position (rad)".into(),
        ..Panel::default()
    };
    let mut vel = Panel {
        title: format!("joint {} ({}) velocity", target.joint, target.joint_name),
        y_label: "velocity (rad/s)".into(),
        ..Panel::default()
    };
    pos.hlines.push((target.position, TARGET));
    let (to, vo) = forward_velocities(&first.original);
    pos.lines.push(line(
        "original",
        ORIGINAL,
        &first.original.times,
        first.original.positions.column(j).iter().copied(),
    ));
    vel.lines.push(line("original", ORIGINAL, &to, vo.column(j).iter().copied()));
    for (k, run) in data.iter().enumerate() {
        let color = PALETTE[k % PALETTE.len()];
        let label = match &run.executed {
            Some(_) => {
                format!("{} {}x, as executed", run.summary.mode.as_str(), run.summary.target.ratio)
            }
            None => run.summary.mode.as_str().to_string(),
        };
        let label = label.as_str();
        let result = run.results(&[]).result();
        let (tp, vp) = forward_velocities(result);
        pos.lines.push(line(label, color, &result.times, result.positions.column(j).iter().copied()));
        vel.lines.push(line(label, color, &tp, vp.column(j).iter().copied()));
        if let Some((time, _)) = crossing(result, target) {
            vel.points.push((
                time,
                run.summary.target.velocity[j],
                color,
                format!("{label}: target at its crossing"),
            ));
        }
    }
    draw(path, "time (s)", &[pos, vel])
}

/// `sweep.svg` from a sweep's `sweep.csv`: with a `target.ratio` column,
/// the velocity ratio achieved at the crossing against the one asked for,
/// one colour per `optimizer.mode`, and the line where they are equal;
/// else each case's reward.
pub fn draw_sweep(table: &Path, path: &Path) -> Result<(), Error> {
    let (header, rows) = read_table(table)?;
    let col = |name: &str| header.iter().position(|h| h == name);
    let (Some(status), Some(reward), Some(achieved)) = (col("status"), col("reward"), col("achieved_ratio"))
    else {
        return Err(Error::run_file(table, "not a sweep table (no status, reward or achieved_ratio column)"));
    };
    let done: Vec<&Vec<String>> = rows.iter().filter(|r| r[status] == "complete").collect();
    let number = |r: &Vec<String>, c: usize| r[c].parse::<f64>().ok();
    let mode = |r: &Vec<String>| col("optimizer.mode").map_or("all cases".to_string(), |c| r[c].clone());
    let mut modes: Vec<String> = done.iter().map(|r| mode(r)).collect();
    modes.dedup();
    modes.sort();
    modes.dedup();
    let mut p = Panel::default();
    match col("target.ratio") {
        Some(asked) => {
            p.title = "velocity ratio at the crossing: achieved against asked".into();
            p.y_label = "achieved ratio".into();
            let xs: Vec<f64> = done.iter().filter_map(|r| number(r, asked)).collect();
            let (lo, hi) =
                xs.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| (a.min(x), b.max(x)));
            if lo.is_finite() {
                p.lines.push(Line { label: "asked".into(), color: TARGET, x: vec![lo, hi], y: vec![lo, hi] });
            }
            for (k, m) in modes.iter().enumerate() {
                let color = PALETTE[k % PALETTE.len()];
                let mut first = true;
                for r in done.iter().filter(|r| &mode(r) == m) {
                    if let (Some(x), Some(y)) = (number(r, asked), number(r, achieved)) {
                        p.points.push((x, y, color, if first { m.clone() } else { String::new() }));
                        first = false;
                    }
                }
            }
            draw(path, "asked ratio", &[p])
        }
        None => {
            p.title = "reward of each case".into();
            p.y_label = "reward".into();
            for (i, r) in done.iter().enumerate() {
                if let Some(y) = number(r, reward) {
                    let k = modes.iter().position(|m| *m == mode(r)).unwrap_or(0);
                    p.points.push((i as f64 + 1.0, y, PALETTE[k % PALETTE.len()], String::new()));
                }
            }
            p.integer_x = true;
            draw(path, "case", &[p])
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_long_curve_keeps_its_extremes_in_at_most_max_points() {
        let n = 1_000_000;
        let x: Vec<f64> = (0..n).map(|i| i as f64).collect();
        let mut y: Vec<f64> = x.iter().map(|t| (t * 1e-4).sin()).collect();
        y[123_457] = 5.0; // a spike of one sample
        y[987_653] = -7.0;
        let d = decimated(&x, &y);
        assert!(d.len() <= MAX_POINTS, "{}", d.len());
        assert!(d.contains(&(123_457.0, 5.0)) && d.contains(&(987_653.0, -7.0)));
        assert!(d.windows(2).all(|w| w[0].0 < w[1].0), "points stay in time order");
        let (lo, hi) =
            d.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| (a.min(p.1), b.max(p.1)));
        assert_eq!((lo, hi), (-7.0, 5.0));
        // A short curve is drawn as it is.
        assert_eq!(decimated(&x[..10], &y[..10]).len(), 10);
    }
}
