//! Whole experiments from TOML configs, as the `phasemp optimize` command runs them.

use crate::{PhasempError, error, error_with_causes};
use phasemp_experiment::config::LoadedConfig;
use phasemp_experiment::run::{self, Finished, RunOptions, Silent};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;

/// Runs the experiment of a TOML config into `out_dir` (which must not
/// exist yet, unless `force`), exactly as `phasemp optimize` does (without
/// the figures: `phasemp report DIR` draws them), and returns its summary
/// (the content of summary.json) as a dict. `plants` maps plant kinds to
/// Python callables `(positions, dt) -> positions` or `-> (positions, dt)`
/// that a config selects with `rollout.kind`.
#[pyfunction]
#[pyo3(signature = (config_path, out_dir, threads = None, force = false, plants = None))]
fn run_experiment<'py>(
    py: Python<'py>,
    config_path: PathBuf,
    out_dir: PathBuf,
    threads: Option<usize>,
    force: bool,
    plants: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyAny>> {
    let registry = crate::plant::registry(plants)?;
    let options = RunOptions { out: out_dir, threads, force, registry, ..Default::default() };
    let finished = py
        .detach(|| {
            let loaded = LoadedConfig::read(&config_path)?;
            run::start(loaded, &options, &mut Silent)
        })
        .map_err(error_with_causes)?;
    let Finished::Complete { summary, .. } = finished else {
        return Err(PhasempError::new_err("the run stopped before its last iteration"));
    };
    let json = serde_json::to_string(&summary).map_err(error)?;
    PyModule::import(py, "json")?.call_method1("loads", (json,))
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(run_experiment, m)?)
}
