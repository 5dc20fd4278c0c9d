//! The simulated elastic arm (biorob-sim) for Python.

use crate::convert::{matrix, to_array1, to_array2};
use crate::{PhasempError, error};
use biorob_sim::{ArmModel, DesiredTrajectory, Joints, NJ, TrackOptions, track};
use nalgebra::DMatrix;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;

/// The simulated 4-joint elastic arm of a model file (MJCF, data/biorob.xml).
#[pyclass(module = "phasemp_rs", frozen)]
pub struct Arm {
    model: ArmModel,
}

#[pymethods]
impl Arm {
    #[new]
    #[pyo3(signature = (model_path = None))]
    fn new(model_path: Option<PathBuf>) -> PyResult<Self> {
        let model = match model_path {
            Some(path) => phasemp_experiment::arm::load_model(&path).map_err(error)?,
            None => ArmModel::load_default().map_err(error)?,
        };
        Ok(Self { model })
    }

    /// Tracks a desired trajectory (T, 4) of link angles given at `rate` Hz,
    /// starting at rest in its first pose, with the model's PD controller and
    /// compensation. Returns a dict of arrays at the sensor rate (480 Hz):
    /// time (n,), link, motor, torque, desired (n, 4), and flagged (bool:
    /// saturated, hit a stop or range, or blew up).
    fn track<'py>(
        &self,
        py: Python<'py>,
        q_des: &Bound<'py, PyAny>,
        rate: f64,
    ) -> PyResult<Bound<'py, PyDict>> {
        let desired = joints_of(&matrix(q_des, "q_des")?, "q_des")?;
        let desired = DesiredTrajectory::new(rate, desired).map_err(error)?;
        let executed = py.detach(|| track(&self.model, &desired, &TrackOptions::default())).map_err(error)?;
        let d = PyDict::new(py);
        d.set_item("rate", executed.rate_hz)?;
        d.set_item("time", to_array1(py, executed.time.clone()))?;
        d.set_item("link", to_array2(py, &rows_to_matrix(&executed.link)))?;
        d.set_item("motor", to_array2(py, &rows_to_matrix(&executed.motor)))?;
        d.set_item("torque", to_array2(py, &rows_to_matrix(&executed.torque)))?;
        d.set_item("desired", to_array2(py, &rows_to_matrix(&executed.desired)))?;
        d.set_item("flagged", executed.status.flagged())?;
        Ok(d)
    }
}

/// The rows of the argument `name` as the arm's joint arrays.
pub(crate) fn joints_of(m: &DMatrix<f64>, name: &str) -> PyResult<Vec<Joints>> {
    if m.ncols() != NJ {
        return Err(PhasempError::new_err(format!(
            "{name}: expected {NJ} columns (joints), got {}",
            m.ncols()
        )));
    }
    Ok((0..m.nrows()).map(|i| std::array::from_fn(|j| m[(i, j)])).collect())
}

fn rows_to_matrix(rows: &[Joints]) -> DMatrix<f64> {
    DMatrix::from_fn(rows.len(), NJ, |i, j| rows[i][j])
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Arm>()
}
