//! A plant added from outside the library in one file: ideal tracking with
//! a constant lag of `lag` samples (the execution holds the first pose for
//! `lag` samples, then follows the desired trajectory). It is registered
//! with one line and run from a TOML config like the built-in plants.

use nalgebra::DMatrix;
use phasemp_core::crossing::first_crossing;
use phasemp_core::prelude::*;
use phasemp_experiment::config::LoadedConfig;
use phasemp_experiment::error::Error;
use phasemp_experiment::experiment::AnyParam;
use phasemp_experiment::plant::{Execution, Plant, PlantContext, Plants};
use phasemp_experiment::run::{self, Finished, RunOptions, Silent};
use phasemp_experiment::trajectory::{self, Trajectory};
use serde::Deserialize;
use std::path::Path;

/// `[rollout.options]` of the lagged plant.
#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
struct LagOptions {
    /// Samples of lag.
    lag: usize,
}

struct Lagged {
    param: AnyParam,
    target: Target,
    beta: f64,
    lag: usize,
    names: Vec<String>,
}

fn build(context: &PlantContext) -> Result<Box<dyn Plant>, Error> {
    let options: LagOptions = context.options()?;
    Ok(Box::new(Lagged {
        param: context.param.clone(),
        target: context.target.clone(),
        beta: context.loaded.config.reward.beta,
        lag: options.lag,
        names: context.demo.names().to_vec(),
    }))
}

impl Lagged {
    fn lagged(&self, theta: &[f64]) -> Result<DMatrix<f64>, String> {
        let q = self.param.trajectory(theta).map_err(|e| e.to_string())?;
        Ok(DMatrix::from_fn(q.nrows() + self.lag, q.ncols(), |i, j| q[(i.saturating_sub(self.lag), j)]))
    }
}

impl Evaluator for Lagged {
    fn evaluate(&self, theta: &[f64]) -> Outcome {
        let q = match self.lagged(theta) {
            Ok(q) => q,
            Err(e) => return Outcome::failed(e),
        };
        match first_crossing(&q, self.param.dt(), self.target.joint, self.target.position) {
            Ok(c) => Outcome::from_crossing(c, &self.target, self.beta),
            Err(e) => Outcome::failed(e),
        }
    }
}

impl Plant for Lagged {
    fn execute(&self, theta: &[f64], what: &str) -> Result<Execution, Error> {
        let positions = self.lagged(theta).map_err(|e| Error::Usage(format!("{what}: {e}")))?;
        let dt = self.param.dt();
        let times = (0..positions.nrows()).map(|i| i as f64 * dt).collect();
        let trajectory = Trajectory { names: self.names.clone(), times, positions };
        Ok(Execution {
            trajectory,
            dt,
            executed: true,
            channels: Vec::new(),
            outcome: self.evaluate(theta),
            energy: None,
            motors: None,
            putt: None,
        })
    }

    fn describe(&self, what: &str) -> String {
        format!("{what} with a lag of {} samples", self.lag)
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
    trajectory::write(path, "/joint_states", &t).unwrap();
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
        plants: Plants::builtin().with("lagged", build),
        ..Default::default()
    };
    let Finished::Complete { summary, dir: out } = run::start(loaded, &options, &mut Silent).unwrap() else {
        panic!("the run did not complete");
    };
    assert_eq!(summary.rollout, "lagged");
    // The summary measured the lagged execution: it crosses 7 samples after
    // the ideal trajectory of the same theta, with the same velocity.
    let theta: Vec<f64> = summary.optimized.theta.0.iter().map(|(_, v)| *v).collect();
    let setup = phasemp_experiment::experiment::Setup::with_plants(
        config(dir.path(), "[rollout.options]\nlag = 0\n"),
        &options.plants,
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
    let plants = Plants::builtin().with("lagged", build);
    let e = phasemp_experiment::experiment::Setup::with_plants(
        config(dir.path(), "[rollout.options]\nlog = 7\n"),
        &plants,
    )
    .err()
    .unwrap();
    assert!(e.to_string().contains("lagged.toml:16:7: rollout.options.log: unknown field `log`"), "{e}");
    let e = phasemp_experiment::experiment::Setup::with_plants(config(dir.path(), ""), &Plants::builtin())
        .err()
        .unwrap();
    assert!(e.to_string().contains("rollout.kind: is \"lagged\", expected one of \"ideal\", \"arm\""), "{e}");
    assert_eq!(e.exit_code(), 2);
}
