//! A plant added from outside the library in one file: ideal tracking with
//! a constant lag of `lag` samples (the execution holds the first pose for
//! `lag` samples, then follows the desired trajectory), with "motors" whose
//! work is `sum v^2 dt` per joint. It is registered with one line (its
//! [`PlantKind`]) and run from a TOML config like the built-in plants; it
//! gets several targets, later crossings and the energy term from the
//! run's task, adds a section to `summary.json`, a file, an MCAP topic and
//! a column of `history.csv` through its extension, and brings a column of
//! `sweep.csv` and a figure with its kind.

use nalgebra::DMatrix;
use phasemp_core::crossing::{first_crossing, nth_crossing};
use phasemp_core::prelude::*;
use phasemp_experiment::config::LoadedConfig;
use phasemp_experiment::error::Error;
use phasemp_experiment::formats;
use phasemp_experiment::mcap_io::PointTopic;
use phasemp_experiment::mode::AnyParam;
use phasemp_experiment::plant::extension::{Column, FinishedRun, Iteration, Plot, PlotPanel, Series};
use phasemp_experiment::plant::signal::MotorEnergy;
use phasemp_experiment::plant::{
    Execution, Extension, Failure, Figure, Measured, Plant, PlantContext, SectionFigure, Signal, SweepColumn,
};
use phasemp_experiment::registry::{PlantKind, Registry};
use phasemp_experiment::run::{self, Finished, RunOptions, Silent};
use phasemp_experiment::trajectory::Trajectory;
use serde::Deserialize;
use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering::SeqCst};

/// `[rollout.options]` of the lagged plant.
#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
struct LagOptions {
    /// Samples of lag.
    lag: usize,
}

struct Lagged {
    param: AnyParam,
    targets: Vec<Target>,
    lag: usize,
    names: Vec<String>,
    /// The `/lag` point: when the lag ends, at the origin.
    marker: [[f64; 4]; 1],
}

fn build(context: &PlantContext) -> Result<Box<dyn Plant>, Error> {
    let options: LagOptions = context.options()?;
    Ok(Box::new(Lagged {
        param: context.param.clone(),
        targets: context.targets.to_vec(),
        lag: options.lag,
        names: context.demo.names().to_vec(),
        marker: [[options.lag as f64 * context.param.dt(), 0.0, 0.0, 0.0]],
    }))
}

impl Lagged {
    fn lagged(&self, theta: &[f64]) -> Result<Trajectory, String> {
        let q = self.param.trajectory(theta).map_err(|e| e.to_string())?;
        let positions =
            DMatrix::from_fn(q.nrows() + self.lag, q.ncols(), |i, j| q[(i.saturating_sub(self.lag), j)]);
        let times = (0..positions.nrows()).map(|i| i as f64 * self.param.dt()).collect();
        Ok(Trajectory { names: self.names.clone(), times, positions })
    }
}

/// The "motors'" work of `q` at step `dt`: `sum v^2 dt` per joint, `v` the
/// forward differences; the torque effort is the same.
fn work(q: &DMatrix<f64>, dt: f64) -> MotorEnergy {
    let per_joint: Vec<f64> = (0..q.ncols())
        .map(|j| (1..q.nrows()).map(|i| ((q[(i, j)] - q[(i - 1, j)]) / dt).powi(2) * dt).sum())
        .collect();
    MotorEnergy { positive_work: per_joint.clone(), torque_squared: per_joint }
}

/// The plant executes, records and measures; the run's task rewards.
impl Plant for Lagged {
    fn rollout(&self, theta: &[f64]) -> Measured {
        match self.lagged(theta) {
            Ok(q) => {
                let dt = self.param.dt();
                Measured::on(&q.positions, dt, &self.targets).with(work(&q.positions, dt))
            }
            Err(e) => Measured::failed(Failure::Failed(e)),
        }
    }

    fn execute(&self, theta: &[f64], what: &str) -> Result<Execution, Error> {
        let trajectory =
            self.lagged(theta).map_err(|message| Error::Plant { what: what.to_string(), message })?;
        let energy = work(&trajectory.positions, self.param.dt());
        let mut execution = Execution::recorded(trajectory, self.param.dt(), &self.targets);
        execution.measured = execution.measured.with(energy);
        Ok(execution)
    }

    fn describe(&self, what: &str) -> String {
        format!("{what} with a lag of {} samples", self.lag)
    }

    fn signals(&self) -> Vec<&'static str> {
        vec![MotorEnergy::NAME]
    }

    fn extension(&self) -> Option<&dyn Extension> {
        Some(self)
    }
}

/// The lagged plant's kind: its builder, its column of `sweep.csv` and its
/// figure.
const KIND: PlantKind = PlantKind { name: "lagged", build, columns: &[LAG_COLUMN], figures: &[LAG_FIGURE] };

/// The lag's section in `summary.json`, in `sweep.csv`.
const LAG_COLUMN: SweepColumn = SweepColumn { header: "lag_samples", section: "lag", pointer: "/samples" };

/// `lag.svg`: joint 1 of the optimized mean, desired and as executed, from
/// `lag.csv`.
const LAG_FIGURE: SectionFigure = SectionFigure {
    section: "lag",
    figure: Figure::Plot(Plot {
        file: "lag.svg",
        x_label: "time (s)",
        panels: &[PlotPanel {
            title: "joint 1 of the optimized mean, lagged",
            y_label: "position (rad)",
            series: &[
                Series { label: "desired", file: "lag.csv", x: "time", y: "desired" },
                Series { label: "as executed", file: "lag.csv", x: "time", y: "executed" },
            ],
        }],
    }),
};

/// What the lag adds to a run: `"lag": {"samples": .., "executed_samples": ..}`
/// in `summary.json`, `lag.csv` (joint 1 of the optimized mean: time,
/// desired, executed; the desired position is empty for the last `lag`
/// samples), a `/lag` point (the time the lag ends) in each execution's
/// MCAP file, and `lag_samples` in `history.csv`.
impl Extension for Lagged {
    fn summary(&self, run: &FinishedRun) -> Result<Vec<(&'static str, serde_json::Value)>, Error> {
        let executed = run.optimized.1.trajectory.len();
        Ok(vec![("lag", serde_json::json!({"samples": self.lag, "executed_samples": executed}))])
    }

    fn write(&self, run: &FinishedRun, dir: &Path) -> Result<Vec<String>, Error> {
        let executed = &run.optimized.1.trajectory;
        let mut text = String::from("time,desired,executed\n");
        for (i, time) in executed.times.iter().enumerate() {
            // The execution holds q[0] for `lag` samples: q[i] is executed at i + lag.
            let desired = executed.positions.get((i + self.lag, 0)).map_or(String::new(), f64::to_string);
            text += &format!("{time},{desired},{}\n", executed.positions[(i, 0)]);
        }
        phasemp_experiment::atomic::write_bytes_with(&dir.join("lag.csv"), run.durability, text.as_bytes())?;
        Ok(vec!["the lag is simulated".into()])
    }

    fn points<'a>(&'a self, execution: &'a Execution) -> Vec<PointTopic<'a>> {
        let _ = execution;
        vec![PointTopic { name: "/lag", frame_id: "world", samples: &self.marker }]
    }

    fn history(&self, iterations: &[Iteration]) -> Vec<Column> {
        vec![Column { header: "lag_samples".into(), values: vec![self.lag.to_string(); iterations.len()] }]
    }
}

/// A two-joint demonstration whose joint 1 passes 0.1 rad once.
fn write_demo(path: &Path) {
    let n = 400;
    let q = DMatrix::from_fn(n, 2, |i, j| {
        let s = i as f64 / (n - 1) as f64;
        if j == 0 { 0.4 * (std::f64::consts::PI * s).sin() - 0.1 } else { 0.2 * s }
    });
    let t = Trajectory::at_rate(vec!["a".into(), "b".into()], q, 100.0);
    formats::write(path, "/joint_states", &t).unwrap();
}

fn config(dir: &Path, options: &str) -> LoadedConfig {
    let demo = dir.join("demo.csv");
    write_demo(&demo);
    let text = format!(
        "[demonstration]\npath = {:?}\nresample = 100\n[primitive]\nn = 10\n[phase]\nm = 3\n[optimizer]\niterations = 4\nsamples = 8\n[target]\nratio = 1.5\n[rollout]\nkind = \"lagged\"\n{options}",
        demo.to_str().unwrap()
    );
    LoadedConfig::parse(&dir.join("lagged.toml"), text).unwrap()
}

#[test]
fn a_plant_registered_from_outside_runs_an_experiment_from_a_toml_config() {
    let dir = tempfile::tempdir().unwrap();
    let loaded = config(dir.path(), "[rollout.options]\nlag = 7\n");
    let options = RunOptions {
        out: dir.path().join("run"),
        registry: Registry::builtin().with_kind(&KIND),
        ..Default::default()
    };
    let Finished::Complete { summary, dir: out } = run::start(loaded, &options, &mut Silent).unwrap() else {
        panic!("the run did not complete");
    };
    assert_eq!(summary.rollout, "lagged");
    // The summary measured the lagged execution: it crosses 7 samples after
    // the ideal trajectory of the same theta, with the same velocity.
    let theta: Vec<f64> = summary.optimized.theta.0.iter().map(|(_, v)| *v).collect();
    let setup = phasemp_experiment::experiment::Setup::with_registry(
        config(dir.path(), "[rollout.options]\nlag = 0\n"),
        &options.registry,
    )
    .unwrap();
    let q = setup.param().trajectory(&theta).unwrap();
    let dt = setup.param().dt();
    let unlagged = first_crossing(&q, dt, 0, 0.1).unwrap().unwrap();
    let lagged = &summary.optimized.metrics.trajectory;
    assert!((lagged.crossing_time.unwrap() - (unlagged.time + 7.0 * dt)).abs() < 1e-12);
    assert_eq!(lagged.crossing_velocity.as_deref(), Some(unlagged.velocity.as_slice()));
    // An executing plant's files are written like the arm's.
    for file in ["executed_optimized.csv", "executed_initial.mcap", "summary.json", "history.csv"] {
        assert!(out.join(file).is_file(), "{file} missing");
    }
}

#[test]
fn an_unknown_kind_or_plant_option_is_a_located_config_error() {
    let dir = tempfile::tempdir().unwrap();
    let registry = Registry::builtin().with_kind(&KIND);
    let e = phasemp_experiment::experiment::Setup::with_registry(
        config(dir.path(), "[rollout.options]\nlog = 7\n"),
        &registry,
    )
    .err()
    .unwrap();
    // At the unknown key itself, as an unknown key of the config's own tables is.
    assert!(e.to_string().contains("lagged.toml:16:1: rollout.options.log: unknown field `log`"), "{e}");
    let e =
        phasemp_experiment::experiment::Setup::with_registry(config(dir.path(), ""), &Registry::builtin())
            .err()
            .unwrap();
    assert!(e.to_string().contains("rollout.kind: is \"lagged\", expected one of \"ideal\", \"arm\""), "{e}");
    assert!(matches!(e, Error::Config(_)), "{e:?}");
}

/// Two targets (joint 1 at 0.1 rad on its way up, 1.5 times as fast, and
/// on its way down, its second crossing, at its original velocity), with
/// the energy term: the run's reward is eq. (7) over both crossings of the
/// lagged execution times `exp(-w W / W_0)`, recomputed here from the
/// summary's parameters.
const TWO_TARGETS_WITH_ENERGY: &str = "[rollout.options]\nlag = 5\n[task]\nenergy_weight = 0.5\n";

fn two_target_config(dir: &Path) -> LoadedConfig {
    let demo = dir.join("demo.csv");
    write_demo(&demo);
    let text = format!(
        "[demonstration]\npath = {:?}\nresample = 100\n[primitive]\nn = 10\n[phase]\nm = 3\n[optimizer]\niterations = 3\nsamples = 8\n\
         [[target]]\njoint = 1\nposition = 0.1\nratio = 1.5\n[[target]]\njoint = 1\nposition = 0.1\ncrossing = 2\nratio = 1.0\n\
         [rollout]\nkind = \"lagged\"\n{TWO_TARGETS_WITH_ENERGY}",
        demo.to_str().unwrap()
    );
    LoadedConfig::parse(&dir.join("lagged.toml"), text).unwrap()
}

#[test]
fn a_plant_of_one_file_gets_two_targets_a_later_crossing_and_the_energy_term_and_adds_its_outputs() {
    let dir = tempfile::tempdir().unwrap();
    let registry = Registry::builtin().with_kind(&KIND);
    let options = RunOptions {
        out: dir.path().join("run"),
        registry: registry.clone(),
        figures: Some(phasemp_cli::figures::draw_run),
        ..Default::default()
    };
    let Finished::Complete { summary, dir: out } =
        run::start(two_target_config(dir.path()), &options, &mut Silent).unwrap()
    else {
        panic!("the run did not complete");
    };
    // The reward, from the parameters alone.
    let setup =
        phasemp_experiment::experiment::Setup::with_registry(two_target_config(dir.path()), &registry)
            .unwrap();
    let (param, dt, lag) = (setup.param(), setup.param().dt(), 5);
    let lagged = |theta: &[f64]| {
        let q = param.trajectory(theta).unwrap();
        DMatrix::from_fn(q.nrows() + lag, q.ncols(), |i, j| q[(i.saturating_sub(lag), j)])
    };
    let values =
        |named: &phasemp_experiment::summary::Named| named.0.iter().map(|(_, v)| *v).collect::<Vec<_>>();
    let theta = values(&summary.optimized.theta);
    let mu0 = values(&summary.initialization.as_ref().unwrap().mean);
    let q = lagged(&theta);
    let mut squared = 0.0;
    assert_eq!(summary.targets.len(), 2);
    for (n, report) in [1, 2].into_iter().zip(&summary.targets) {
        let c = nth_crossing(&q, dt, 0, 0.1, n).unwrap().expect("the optimized mean crosses both times");
        let wanted = &report.target.velocity;
        squared += c.velocity.iter().zip(wanted).map(|(v, w)| (v - w).powi(2)).sum::<f64>();
    }
    let total = |q: &DMatrix<f64>| work(q, dt).total_positive_work();
    let expected = (-10.0 * squared.sqrt()).exp() * (-0.5 * total(&q) / total(&lagged(&mu0))).exp();
    let reward = summary.optimized.metrics.reward;
    assert!((reward - expected).abs() <= 1e-12 * expected, "reward {reward}, recomputed {expected}");
    assert!(reward > 0.0);
    // The extension's outputs.
    assert_eq!(summary.sections["lag"]["samples"], 5);
    let unlagged = param.trajectory(&theta).unwrap();
    let lag_csv = std::fs::read_to_string(out.join("lag.csv")).unwrap();
    let rows: Vec<Vec<&str>> = lag_csv.lines().skip(1).map(|l| l.split(',').collect()).collect();
    let executed = out.join("executed_optimized.csv");
    let executed = formats::read(&executed, "/joint_states").unwrap();
    assert_eq!(rows.len(), executed.len());
    for (i, row) in rows.iter().enumerate() {
        assert_eq!(row[2].parse::<f64>().unwrap(), executed.positions[(i, 0)]);
        let desired = unlagged.get((i, 0)).map_or(String::new(), |v| v.to_string());
        assert_eq!(row[1], desired, "row {i}: the desired position is the unlagged one");
    }
    assert_figure_holds_the_series(&out.join("lag.svg"), &rows);
    // A redraw from the run directory with the same registry draws it again.
    let drawn = std::fs::read(out.join("lag.svg")).unwrap();
    std::fs::remove_file(out.join("lag.svg")).unwrap();
    phasemp_cli::figures::redraw_run_with(&out, &registry).unwrap();
    assert_eq!(std::fs::read(out.join("lag.svg")).unwrap(), drawn);
    assert!(summary.warnings.iter().any(|w| w == "the lag is simulated"));
    let history = std::fs::read_to_string(out.join("history.csv")).unwrap();
    let header: Vec<&str> = history.lines().next().unwrap().split(',').collect();
    let at = header.iter().position(|h| *h == "lag_samples").expect("a lag_samples column");
    assert!(history.lines().skip(1).all(|row| row.split(',').nth(at) == Some("5")), "{history}");
    let mcap = std::fs::read(out.join("executed_optimized.mcap")).unwrap();
    let summary_section = mcap::Summary::read(&mcap).unwrap().unwrap();
    let topics: Vec<&str> = summary_section.channels.values().map(|c| c.topic.as_str()).collect();
    assert!(topics.contains(&"/lag") && topics.contains(&"/joint_states"), "{topics:?}");
    // The sweep's column: a one-case sweep of this config.
    let base = dir.path().join("lagged.toml");
    std::fs::write(&base, two_target_config(dir.path()).source.clone()).unwrap();
    let sweep_file = dir.path().join("sweep.toml");
    std::fs::write(&sweep_file, "base = \"lagged.toml\"\n[grid]\n\"optimizer.seed\" = [2]\n").unwrap();
    let plan = phasemp_experiment::sweep::Sweep::read(&sweep_file).unwrap();
    let report =
        phasemp_experiment::sweep::run(&plan, &dir.path().join("sweep"), 1, &options, &|_, _| {}).unwrap();
    let table = std::fs::read_to_string(&report.table).unwrap();
    let mut lines = table.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let at = header.iter().position(|h| *h == "lag_samples").expect("a lag_samples column in sweep.csv");
    assert_eq!(lines.next().unwrap().split(',').nth(at), Some("5"), "{table}");
}

#[test]
fn a_task_that_needs_a_signal_the_plant_does_not_report_is_a_config_error_naming_both() {
    let dir = tempfile::tempdir().unwrap();
    let loaded = config(dir.path(), "[task]\nenergy_weight = 1.0\n");
    let text = loaded.source.replace("kind = \"lagged\"", "kind = \"ideal\"");
    let loaded = LoadedConfig::parse(&dir.path().join("ideal.toml"), text).unwrap();
    let e = phasemp_experiment::experiment::Setup::new(loaded).err().unwrap();
    let message = e.to_string();
    assert!(
        message.contains("task.energy_weight: is 1, which needs the motors' torques and work"),
        "{message}"
    );
    assert!(message.contains("rollout.kind = \"ideal\" reports none"), "{message}");
    assert!(matches!(e, Error::Config(_)), "{e:?}");
}

/// `lag.svg` has the figure's title, both curves' labels, and one curve of
/// as many points as `lag.csv` has rows with that column filled: the
/// desired one (all rows but the last `lag`) and the executed one (all).
fn assert_figure_holds_the_series(path: &Path, rows: &[Vec<&str>]) {
    let svg = std::fs::read_to_string(path).expect("lag.svg is written");
    let texts: Vec<&str> = svg
        .split("<text")
        .skip(1)
        .filter_map(|element| Some(element.split_once('>')?.1.split("</text>").next()?.trim()))
        .collect();
    for text in ["joint 1 of the optimized mean, lagged", "desired", "as executed", "time (s)"] {
        assert!(texts.contains(&text), "{text:?} is not a text of lag.svg: {texts:?}");
    }
    let curves: Vec<usize> = svg
        .split("<polyline")
        .skip(1)
        .filter_map(|element| {
            let points = element.split("points=\"").nth(1)?.split('"').next()?;
            Some(points.split_whitespace().count())
        })
        .collect();
    let filled = |c: usize| rows.iter().filter(|r| !r[c].is_empty()).count();
    for (c, name) in [(1, "desired"), (2, "executed")] {
        assert!(curves.contains(&filled(c)), "no curve of {} points ({name}) in {curves:?}", filled(c));
    }
}

/// A kind whose figure names a drawing the command does not have: the run
/// is an error naming it, and publishes nothing.
#[test]
fn a_figure_the_command_cannot_draw_is_an_error_naming_it_and_publishes_nothing() {
    const UNDRAWABLE: PlantKind = PlantKind {
        name: "lagged",
        build,
        columns: &[],
        figures: &[SectionFigure { section: "lag", figure: Figure::Drawing("spiral") }],
    };
    let dir = tempfile::tempdir().unwrap();
    let options = RunOptions {
        out: dir.path().join("run"),
        registry: Registry::builtin().with_kind(&UNDRAWABLE),
        figures: Some(phasemp_cli::figures::draw_run),
        ..Default::default()
    };
    let e =
        run::start(config(dir.path(), "[rollout.options]\nlag = 3\n"), &options, &mut Silent).unwrap_err();
    let message = e.to_string();
    assert!(message.contains("its section \"lag\" asks for the figure \"spiral\""), "{message}");
    assert!(message.contains("it draws \"energy\", \"green\", \"flight\""), "{message}");
    assert!(!options.out.exists(), "a failed run publishes no directory");
}

/// Rollouts in flight, the most there ever were, and those done.
#[derive(Default)]
struct InFlight {
    now: AtomicUsize,
    most: AtomicUsize,
    done: AtomicUsize,
}

/// A plant whose rollouts may not run in parallel (a robot): ideal
/// tracking that counts its rollouts in flight, and reports a fault once
/// `fault_after` rollouts are done.
struct OneAtATime {
    inner: Lagged,
    counts: Arc<InFlight>,
    fault_after: usize,
}

impl Plant for OneAtATime {
    fn rollout(&self, theta: &[f64]) -> Measured {
        let now = self.counts.now.fetch_add(1, SeqCst) + 1;
        self.counts.most.fetch_max(now, SeqCst);
        // Long enough for a second thread to start a rollout meanwhile.
        std::thread::sleep(std::time::Duration::from_millis(3));
        let measured = self.inner.rollout(theta);
        self.counts.now.fetch_sub(1, SeqCst);
        self.counts.done.fetch_add(1, SeqCst);
        measured
    }

    fn execute(&self, theta: &[f64], what: &str) -> Result<Execution, Error> {
        self.inner.execute(theta, what)
    }

    fn describe(&self, what: &str) -> String {
        self.inner.describe(what)
    }

    fn parallel(&self) -> bool {
        false
    }

    fn fault(&self) -> Option<String> {
        let done = self.counts.done.load(SeqCst);
        (done >= self.fault_after).then(|| format!("the robot went silent after {done} rollouts"))
    }
}

fn one_at_a_time(counts: &Arc<InFlight>, fault_after: usize) -> Registry {
    let counts = counts.clone();
    Registry::builtin().with_plant("lagged", move |context| {
        let inner = Lagged {
            param: context.param.clone(),
            targets: context.targets.to_vec(),
            lag: 0,
            names: context.demo.names().to_vec(),
            marker: [[0.0; 4]],
        };
        Ok(Box::new(OneAtATime { inner, counts: counts.clone(), fault_after }) as Box<dyn Plant>)
    })
}

#[test]
fn a_plant_that_may_not_run_in_parallel_gets_one_rollout_at_a_time_and_its_fault_stops_the_run() {
    let dir = tempfile::tempdir().unwrap();
    let counts = Arc::new(InFlight::default());
    let registry = one_at_a_time(&counts, usize::MAX);
    let options =
        RunOptions { out: dir.path().join("run"), threads: Some(2), registry, ..Default::default() };
    let Finished::Complete { .. } = run::start(config(dir.path(), ""), &options, &mut Silent).unwrap() else {
        panic!("the run did not complete");
    };
    assert_eq!(counts.most.load(SeqCst), 1, "rollouts overlapped");
    // 4 iterations of 8 samples and the mean, and mu_0 for the summary.
    assert_eq!(counts.done.load(SeqCst), 4 * 9 + 1);

    // A fault in the second iteration: the run stops with the plant's
    // message, the first iteration's checkpoint kept.
    let counts = Arc::new(InFlight::default());
    let out = dir.path().join("faulty");
    let options = RunOptions {
        out: out.clone(),
        threads: Some(2),
        registry: one_at_a_time(&counts, 9 + 3),
        ..Default::default()
    };
    let e = run::start(config(dir.path(), ""), &options, &mut Silent).unwrap_err();
    assert!(e.to_string().contains("iteration 2: the robot went silent after 18 rollouts"), "{e}");
    // A plant error: the command exits with 1.
    assert!(matches!(e, Error::Plant { .. }), "{e:?}");
    assert!(!out.exists());
    let records = std::fs::read_to_string(run::work_dir(&out).join("records.jsonl")).unwrap();
    assert_eq!(records.lines().count(), 1, "{records}");
}
