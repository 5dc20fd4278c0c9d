//! Trajectory files: MCAP (`sensor_msgs/msg/JointState`) and CSV, the same
//! readers and writers as the `phasemp` command.

use crate::convert::{matrix, to_array1, to_array2, vector};
use crate::{PhasempError, error};
use numpy::{PyArray1, PyArray2};
use phasemp_experiment::formats;
use phasemp_experiment::trajectory::{self, Trajectory};
use pyo3::prelude::*;
use std::path::PathBuf;

type Loaded<'py> = (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray2<f64>>, Vec<String>);

/// Reads a trajectory file (.mcap or .csv): (times (n,), positions (n, D), names).
#[pyfunction]
#[pyo3(signature = (path, topic = trajectory::DEFAULT_TOPIC))]
fn load_trajectory<'py>(py: Python<'py>, path: PathBuf, topic: &str) -> PyResult<Loaded<'py>> {
    let t = py.detach(|| formats::read(&path, topic)).map_err(error)?;
    Ok((to_array1(py, t.times), to_array2(py, &t.positions), t.names))
}

/// Writes a trajectory file (.mcap or .csv) atomically: times (n,) in s,
/// strictly increasing; positions (n, D) in rad; one name per joint.
#[pyfunction]
#[pyo3(signature = (path, times, positions, names, topic = trajectory::DEFAULT_TOPIC))]
fn save_trajectory(
    py: Python<'_>,
    path: PathBuf,
    times: &Bound<'_, PyAny>,
    positions: &Bound<'_, PyAny>,
    names: Vec<String>,
    topic: &str,
) -> PyResult<()> {
    let (times, positions) = (vector(times, "times")?, matrix(positions, "positions")?);
    check_samples(&times, &positions, &names)?;
    let t = Trajectory { names, times, positions };
    py.detach(|| formats::write(&path, topic, &t)).map_err(error)
}

fn check_samples(times: &[f64], positions: &nalgebra::DMatrix<f64>, names: &[String]) -> PyResult<()> {
    let fail = |m: String| Err(PhasempError::new_err(m));
    if positions.nrows() != times.len() {
        return fail(format!(
            "positions have {} rows but there are {} times",
            positions.nrows(),
            times.len()
        ));
    }
    if positions.ncols() != names.len() {
        return fail(format!(
            "positions have {} columns but there are {} names",
            positions.ncols(),
            names.len()
        ));
    }
    if let Some(i) = (0..times.len()).find(|&i| !times[i].is_finite() || (i > 0 && times[i] <= times[i - 1]))
    {
        return fail(format!("times must be finite and strictly increasing; time {i} is {}", times[i]));
    }
    if let Some(v) = positions.iter().find(|v| !v.is_finite()) {
        return fail(format!("positions must be finite, found {v}"));
    }
    Ok(())
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(load_trajectory, m)?)?;
    m.add_function(wrap_pyfunction!(save_trajectory, m)?)?;
    Ok(())
}
