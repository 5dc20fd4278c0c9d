//! The commands besides `optimize`: `fit`, `report`, `compare`.

use phasemp_core::prelude::*;
use phasemp_experiment::atomic;
use phasemp_experiment::config::LoadedConfig;
use phasemp_experiment::demonstration::Demonstration;
use phasemp_experiment::error::{Error, core};
use phasemp_experiment::formats;
use phasemp_experiment::rundir::{self, Found, Maker, Marker};
use phasemp_experiment::summary::Summary;
use phasemp_experiment::trajectory::Trajectory;
use serde::Serialize;
use std::fmt::Write;
use std::path::{Path, PathBuf};

/// Redraws the figures of a run directory from its files.
pub fn report(dir: &Path) -> Result<(), Error> {
    if !dir.join(phasemp_experiment::files::SUMMARY).exists() {
        return Err(Error::Usage(format!(
            "{} is not a finished run directory (no summary.json)",
            dir.display()
        )));
    }
    crate::figures::redraw_run(dir)
}

/// What `fit` found.
#[derive(Debug, Clone, Serialize)]
pub struct Fitted {
    /// Joint names.
    pub names: Vec<String>,
    /// Number of joints.
    pub joints: usize,
    /// Recording rate, Hz.
    pub rate: f64,
    /// Samples after resampling.
    pub resample: usize,
    /// Step of the resampled samples, s.
    pub dt: f64,
    /// Shape basis functions `N`.
    pub n: usize,
    /// Shape basis variance.
    pub variance: f64,
    /// Ridge penalty.
    pub ridge: f64,
    /// Numerical rank of the fit.
    pub rank: usize,
    /// RMS residual, rad.
    pub rms_residual: f64,
    /// Weights, one list of `N` per joint.
    pub weights: Vec<Vec<f64>>,
}

/// Fits the configured primitive and writes `out/`: `primitive.json`, the
/// reproduction at the recording's rate as `reproduction.{csv,mcap}`, and
/// `fit.svg` (demonstration against reproduction, every joint).
pub fn fit(loaded: &LoadedConfig, out: &Path, force: bool) -> Result<Fitted, Error> {
    check_output(out, force, Maker::Fit, loaded)?;
    let demo = Demonstration::load(loaded)?;
    demo.warnings().iter().for_each(|w| eprintln!("warning: {w}"));
    let c = &loaded.config;
    let w = demo.fit.primitive.weights();
    let fitted = Fitted {
        names: demo.names().to_vec(),
        joints: w.ncols(),
        rate: demo.rate,
        resample: c.demonstration.resample,
        dt: demo.sampled.dt,
        n: c.primitive.n,
        variance: c.primitive.variance,
        ridge: c.primitive.ridge,
        rank: demo.fit.rank,
        rms_residual: demo.fit.rms_residual,
        weights: (0..w.ncols()).map(|j| w.column(j).iter().copied().collect()).collect(),
    };
    let sampled = Sampled { dt: demo.sampled.dt, positions: demo.reproduction.clone() };
    let robot = decompress(&sampled, demo.rate).map_err(core("decompressing the reproduction"))?;
    let reproduction = Trajectory::at_rate(fitted.names.clone(), robot, demo.rate);
    let written = publish_whole(out, force, Maker::Fit, loaded, |work| {
        write_fit(work, &fitted, &demo.recording, &reproduction, &c.output.topic)
    });
    written?;
    Ok(fitted)
}

/// Checks before any work that `maker` may write `out` (and its `.partial`
/// and `.old` beside it).
fn check_output(out: &Path, force: bool, maker: Maker, loaded: &LoadedConfig) -> Result<(), Error> {
    rundir::check_output(out, force, maker, &loaded.inputs())?;
    rundir::check_old(out, force)?;
    let work = atomic::sibling(out, "partial");
    match rundir::inspect(&work)? {
        Found::Absent | Found::Empty => Ok(()),
        Found::Made(m) if m == maker => Ok(()),
        _ => rundir::remove_made(&work, Some(maker), "the working directory of this output"),
    }
}

/// Writes `out` whole: `write` fills its working directory `out.partial`
/// (made with `maker`'s marker and lock), which is then renamed to `out`;
/// on failure the working directory is removed and `out` is as it was.
fn publish_whole(
    out: &Path,
    force: bool,
    maker: Maker,
    loaded: &LoadedConfig,
    write: impl FnOnce(&Path) -> Result<(), Error>,
) -> Result<(), Error> {
    let work = atomic::sibling(out, "partial");
    rundir::clear_unfinished(&work, maker)?;
    let marker = Marker::new(maker, &[loaded.source.as_bytes()]);
    let lock = rundir::create(&work, &marker, rundir::LOCK)?;
    let written = write(&work).and_then(|()| {
        drop(lock);
        rundir::publish(&work, out, force)
    });
    if written.is_err() {
        let _ = std::fs::remove_dir_all(&work);
    }
    written
}

fn write_fit(
    dir: &Path,
    fitted: &Fitted,
    demo: &Trajectory,
    reproduction: &Trajectory,
    topic: &str,
) -> Result<(), Error> {
    let json = serde_json::to_string_pretty(fitted).expect("fits serialize");
    atomic::write_bytes(&dir.join("primitive.json"), json.as_bytes())?;
    for ext in ["csv", "mcap"] {
        formats::write(&dir.join(format!("reproduction.{ext}")), topic, reproduction)?;
    }
    use crate::figures::{Line, Panel};
    let panels: Vec<Panel> = demo
        .names
        .iter()
        .enumerate()
        .map(|(d, name)| Panel {
            title: format!("joint {} ({name}): demonstration and primitive", d + 1),
            y_label: "position (rad)".into(),
            lines: vec![
                Line {
                    label: "demonstration".into(),
                    color: plotters::style::RGBColor(31, 119, 180),
                    x: demo.times.clone(),
                    y: demo.positions.column(d).iter().copied().collect(),
                },
                Line {
                    label: "primitive".into(),
                    color: plotters::style::RGBColor(214, 39, 40),
                    x: reproduction.times.clone(),
                    y: reproduction.positions.column(d).iter().copied().collect(),
                },
            ],
            ..Panel::default()
        })
        .collect();
    crate::figures::draw(&dir.join("fit.svg"), "time (s)", &panels)
}

/// A plain-text table comparing runs on the quantities of the paper's claim.
pub fn comparison_table(dirs: &[PathBuf], summaries: &[Summary]) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{:<28} {:<14} {:>8} {:>10} {:>10} {:>8} {:>9} {:>10} {:>10} {:>12}",
        "run",
        "mode",
        "reward",
        "v_cross",
        "v_target",
        "error",
        "duration",
        "far_ratio",
        "path_dev",
        "mean_sq_acc"
    );
    for (dir, s) in dirs.iter().zip(summaries) {
        let j = s.target.joint - 1;
        let o = &s.optimized;
        let v = o
            .metrics
            .trajectory
            .crossing_velocity
            .as_ref()
            .map(|v| format!("{:.4}", v[j]))
            .unwrap_or_else(|| "none".into());
        let err = o.target_error.map(|e| format!("{:.2}%", 100.0 * e)).unwrap_or_else(|| "-".into());
        let far = s
            .peak_speed_far_ratio
            .get(j)
            .copied()
            .flatten()
            .map(|r| format!("{r:.3}"))
            .unwrap_or_else(|| "-".into());
        let _ = writeln!(
            out,
            "{:<28} {:<14} {:>8.4} {:>10} {:>10.4} {:>8} {:>9.3} {:>10} {:>10.4} {:>12.4}",
            dir.display().to_string(),
            s.mode.as_str(),
            o.metrics.reward,
            v,
            s.target.velocity[j],
            err,
            o.metrics.trajectory.duration,
            far,
            o.metrics.trajectory.path_deviation,
            o.metrics.trajectory.mean_sq_accel
        );
    }
    out
}

/// Whether the comparison figure may be written to `out`: a name ending in
/// `.svg`, not inside a directory phasemp made (a run's files are the
/// run's), and, if it exists, only with `force` and only an SVG file.
pub fn check_figure_out(out: &Path, force: bool) -> Result<(), Error> {
    let svg = out.extension().is_some_and(|e| e.eq_ignore_ascii_case("svg"));
    if !svg {
        return Err(Error::Usage(format!(
            "--out {}: the comparison figure is an SVG file; give a name ending in .svg",
            out.display()
        )));
    }
    let parent = atomic::parent_dir(out);
    if let Found::Made(m) = rundir::inspect(&parent)? {
        return Err(Error::Usage(format!(
            "--out {}: {} is a directory {} made, whose files are its own; write the figure elsewhere",
            out.display(),
            parent.display(),
            m.command()
        )));
    }
    match std::fs::symlink_metadata(out) {
        Err(_) => Ok(()),
        Ok(_) if !force => {
            Err(Error::Usage(format!("{} already exists (pass --force to replace it)", out.display())))
        }
        Ok(meta) if meta.is_file() && is_svg(out) => Ok(()),
        Ok(_) => Err(Error::Usage(format!(
            "{} is not an SVG file; --force replaces only an SVG figure: move it, or choose another --out",
            out.display()
        ))),
    }
}

/// Whether the file at `path` begins as an SVG document does.
fn is_svg(path: &Path) -> bool {
    let mut head = [0u8; 256];
    let Ok(n) = std::fs::File::open(path).and_then(|mut f| std::io::Read::read(&mut f, &mut head)) else {
        return false;
    };
    let text = String::from_utf8_lossy(&head[..n]);
    let text = text.trim_start();
    text.starts_with("<svg") || (text.starts_with("<?xml") && text.contains("<svg"))
}

/// Draws the comparison figure of `runs` into `out`.
pub fn comparison_figure(runs: &[PathBuf], out: &Path) -> Result<(), Error> {
    crate::figures::draw_comparison(runs, out)
}

/// What `plan` found (besides `plan.json`).
#[derive(Debug, Clone)]
pub struct Planned {
    /// The plan and its problem.
    pub planned: phasemp_experiment::experiment::Planned,
    /// The joint of the target, 1-based, and its name.
    pub joint: (usize, String),
}

/// Plans the timing for the config's target (`phasemp_core::plan`, with
/// `[plan]`) and writes `out/`: `plan.json` (the plan), the planned
/// trajectory at the recording's rate as `planned.{csv,mcap}`, the fitted
/// `theta`'s as `fitted.{csv,mcap}`, and `rate.svg` (`b(z)`), `phase.svg`
/// (`z_t`) and `velocity.svg` (the target joint's velocity), each against the
/// original. The directory appears whole or not at all.
pub fn plan(loaded: LoadedConfig, out: &Path, force: bool) -> Result<Planned, Error> {
    check_output(out, force, Maker::Plan, &loaded)?;
    let setup = phasemp_experiment::experiment::Setup::new(loaded)?;
    let planned = match &setup.planned {
        Some(p) => p.clone(),
        None => phasemp_experiment::experiment::plan_target(&setup.loaded, &setup.demo, &setup.targets)?,
    };
    publish_whole(out, force, Maker::Plan, &setup.loaded, |work| write_plan(work, &setup, &planned))?;
    let joint = (setup.joint + 1, setup.demo.names()[setup.joint].clone());
    Ok(Planned { planned, joint })
}

fn write_plan(
    dir: &Path,
    setup: &phasemp_experiment::experiment::Setup,
    planned: &phasemp_experiment::experiment::Planned,
) -> Result<(), Error> {
    use crate::figures::{Line, Panel};
    use plotters::style::RGBColor;
    let demo = &setup.demo;
    let p = &planned.plan;
    let c = &setup.loaded.config;
    let (dt, t0) = (demo.sampled.dt, c.demonstration.resample);
    let json = serde_json::to_string_pretty(p).expect("plans serialize");
    atomic::write_bytes(&dir.join("plan.json"), json.as_bytes())?;
    let problem = &planned.problem;
    let fit_mode = problem.mode.check(&problem.demo).map_err(core("building the multi-phase mode"))?;
    let fitted = fit_mode.trajectory(&p.theta).map_err(core("the fitted theta's trajectory"))?;
    let fitted_phase = fit_mode.phase(&p.theta).map_err(core("the fitted theta's phase"))?;
    let names = demo.names().to_vec();
    let topic = &c.output.topic;
    for (stem, positions) in [("planned", &p.trajectory), ("fitted", &fitted)] {
        let robot = decompress(&Sampled { dt, positions: positions.clone() }, demo.rate)
            .map_err(core("decompressing the plan"))?;
        let t = Trajectory::at_rate(names.clone(), robot, demo.rate);
        for ext in ["csv", "mcap"] {
            formats::write(&dir.join(format!("{stem}.{ext}")), topic, &t)?;
        }
    }
    if !c.output.figures {
        return Ok(());
    }
    let (blue, red, green) = (RGBColor(31, 119, 180), RGBColor(214, 39, 40), RGBColor(44, 160, 44));
    let line = |label: &str, color, x: Vec<f64>, y: Vec<f64>| Line { label: label.into(), color, x, y };
    let times = |n: usize| (0..n).map(|i| i as f64 * dt).collect::<Vec<_>>();
    let b0 = (PHASE_RANGE / ((t0 - 1) as f64 * dt)).powi(2);
    let rate = Panel {
        title: "squared phase rate b(z) = zdot^2".into(),
        y_label: "b (1/s^2)".into(),
        lines: vec![
            line("original", blue, vec![0.0, PHASE_RANGE], vec![b0, b0]),
            line("planned", red, p.z_grid.clone(), p.b.clone()),
        ],
        ..Panel::default()
    };
    crate::figures::draw(&dir.join("rate.svg"), "phase z", &[rate])?;
    let original_phase = uniform_phase(t0).map_err(core("the original phase"))?;
    let phase = Panel {
        title: "phase z_t".into(),
        y_label: "z".into(),
        lines: vec![
            line("original", blue, times(t0), original_phase),
            line("planned", red, times(p.phase.len()), p.phase.clone()),
            line("fitted theta", green, times(fitted_phase.len()), fitted_phase),
        ],
        ..Panel::default()
    };
    crate::figures::draw(&dir.join("phase.svg"), "time (s)", &[phase])?;
    let j = setup.joint;
    let velocity = |q: &nalgebra::DMatrix<f64>| -> Vec<f64> {
        (0..q.nrows().saturating_sub(1)).map(|t| (q[(t + 1, j)] - q[(t, j)]) / dt).collect()
    };
    let (vo, vp, vf) = (velocity(&demo.reproduction), velocity(&p.trajectory), velocity(&fitted));
    let target = planned.target();
    let goal = target.velocity[target.joint];
    let vel = Panel {
        title: format!(
            "joint {} ({}) velocity; target {goal:.4} rad/s at {} rad",
            j + 1,
            names[j],
            target.position
        ),
        y_label: "velocity (rad/s)".into(),
        lines: vec![
            line("original", blue, times(vo.len()), vo),
            line("planned", red, times(vp.len()), vp),
            line("fitted theta", green, times(vf.len()), vf),
        ],
        hlines: vec![(goal, RGBColor(120, 120, 120))],
        ..Panel::default()
    };
    crate::figures::draw(&dir.join("velocity.svg"), "time (s)", &[vel])
}
