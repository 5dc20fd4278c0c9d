//! Sweeps for Python: the pieces `phasemp_rs.sweep` (python/phasemp_rs/
//! sweep.py) runs locally or as Ray tasks. The sweep file is read and
//! checked, and every case's config written, by `sweep_cases`; each case is
//! run (or skipped, or resumed) by `sweep_run_case`, wherever it runs; the
//! table is gathered by `sweep_collect`. The same pieces as `phasemp sweep`.

use crate::error_with_causes;
use phasemp_experiment::run::RunOptions;
use phasemp_experiment::sweep::{self, CaseOutcome, Sweep};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::collections::HashMap;
use std::path::PathBuf;

/// Reads and checks the sweep file `config` and writes every case's config
/// into `out/cases/`; returns `[(case name, config path)]` in the sweep's
/// order. Nothing is written if any case is bad.
#[pyfunction]
fn sweep_cases(py: Python<'_>, config: PathBuf, out: PathBuf) -> PyResult<Vec<(String, PathBuf)>> {
    py.detach(|| {
        let plan = Sweep::read(&config)?;
        let paths = plan.prepare(&out)?;
        Ok(plan.cases.iter().map(|c| c.name.clone()).zip(paths).collect())
    })
    .map_err(|e: phasemp_experiment::error::Error| error_with_causes(e))
}

/// Runs one case (its config file) into `out/<name>`: nothing if complete,
/// a resume if interrupted, else a new run. Returns a dict: status
/// ("skipped", "ran" or "failed"), wall_s, cpu_s (this process's CPU time,
/// meaningful when it ran one case at a time), error. A name that is not
/// one plain path component raises PhasempError.
#[pyfunction]
#[pyo3(signature = (config, out, name, threads = None))]
fn sweep_run_case<'py>(
    py: Python<'py>,
    config: PathBuf,
    out: PathBuf,
    name: String,
    threads: Option<usize>,
) -> PyResult<Bound<'py, PyDict>> {
    sweep::check_case_name(&name).map_err(error_with_causes)?;
    let options = RunOptions { threads, ..Default::default() };
    let outcome = py.detach(|| sweep::run_case(&config, &out, &name, &options, true));
    let d = PyDict::new(py);
    match outcome {
        CaseOutcome::Skipped => d.set_item("status", "skipped")?,
        CaseOutcome::Ran { wall, cpu } => {
            d.set_item("status", "ran")?;
            d.set_item("wall_s", wall)?;
            d.set_item("cpu_s", cpu)?;
        }
        CaseOutcome::Failed(e) => {
            d.set_item("status", "failed")?;
            d.set_item("error", e)?;
        }
    }
    Ok(d)
}

/// Gathers `out/sweep.csv` from the cases' run directories; `failures`
/// maps the names of cases that failed to their errors. Returns its path.
#[pyfunction]
fn sweep_collect(
    py: Python<'_>,
    config: PathBuf,
    out: PathBuf,
    failures: HashMap<String, String>,
) -> PyResult<PathBuf> {
    py.detach(|| {
        let plan = Sweep::read(&config)?;
        let mut failures: Vec<(String, String)> = failures.into_iter().collect();
        failures.sort();
        sweep::collect(&plan, &out, &failures, &phasemp_experiment::registry::Registry::builtin())
    })
    .map_err(|e: phasemp_experiment::error::Error| error_with_causes(e))
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(sweep_cases, m)?)?;
    m.add_function(wrap_pyfunction!(sweep_run_case, m)?)?;
    m.add_function(wrap_pyfunction!(sweep_collect, m)?)
}
