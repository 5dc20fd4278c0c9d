//! Parameter modes (what theta means) and ideal-tracking rollouts.

use crate::convert::{PyCrossing, crossing_to_py, matrix, settings_from, to_array1, to_array2, vector};
use crate::error;
use crate::functions::Primitive;
use nalgebra::DVector;
use numpy::{PyArray1, PyArray2};
use phasemp_core::params::{self, Parameterization};
use phasemp_core::reward::Target;
use phasemp_core::rollout::{Evaluator, IdealRollout, Status};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::sync::Arc;

/// What theta means: a map from parameters to a trajectory at the fixed
/// step dt. Base class of MultiPhase, UniformPhase and ShapeOnly.
#[pyclass(module = "phasemp_rs", subclass, frozen)]
pub struct Mode {
    inner: Arc<dyn Parameterization>,
}

#[pymethods]
impl Mode {
    /// Names of the entries of theta.
    #[getter]
    fn names(&self) -> Vec<String> {
        self.inner.names()
    }

    /// The time step of the samples, s.
    #[getter]
    fn dt(&self) -> f64 {
        self.inner.dt()
    }

    /// The theta that reproduces the demonstration (the paper's mu_0).
    fn initial_mean<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_array1(py, self.inner.initial_mean())
    }

    /// (lower, upper, integer) bounds of theta.
    fn bounds<'py>(
        &self,
        py: Python<'py>,
    ) -> (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>, Vec<bool>) {
        let b = self.inner.bounds();
        (to_array1(py, b.lower), to_array1(py, b.upper), b.integer)
    }

    /// The normalized phase z_1..z_T of theta.
    fn phase<'py>(&self, py: Python<'py>, theta: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let theta = vector(theta, "theta")?;
        Ok(to_array1(py, self.inner.phase(&theta).map_err(error)?))
    }

    /// The trajectory of theta, (T, D).
    fn trajectory<'py>(
        &self,
        py: Python<'py>,
        theta: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let theta = vector(theta, "theta")?;
        Ok(to_array2(py, &self.inner.trajectory(&theta).map_err(error)?))
    }

    /// The first crossing of theta's trajectory: None or (index, time, velocity).
    #[pyo3(signature = (theta, joint = 0, position = 0.1))]
    fn first_crossing<'py>(
        &self,
        py: Python<'py>,
        theta: &Bound<'py, PyAny>,
        joint: usize,
        position: f64,
    ) -> PyResult<PyCrossing<'py>> {
        let theta = vector(theta, "theta")?;
        let c = self.inner.first_crossing(&theta, joint, position).map_err(error)?;
        Ok(crossing_to_py(py, c))
    }

    /// The n-th crossing (from 1) of theta's trajectory: None or (index,
    /// time, velocity).
    #[pyo3(signature = (theta, joint = 0, position = 0.1, n = 1))]
    fn nth_crossing<'py>(
        &self,
        py: Python<'py>,
        theta: &Bound<'py, PyAny>,
        joint: usize,
        position: f64,
        n: usize,
    ) -> PyResult<PyCrossing<'py>> {
        let theta = vector(theta, "theta")?;
        let c = self.inner.nth_crossing(&theta, joint, position, n).map_err(error)?;
        Ok(crossing_to_py(py, c))
    }
}

/// The paper's mode: theta = [alpha_2..alpha_m, T, lambda], alpha_1 = 1.
///
/// Its settings are the keys of a config's [phase] section (m = 9, k_phi =
/// 1, alpha_min = 1e-3, t_min = max(m + 1, 10), t_max = 20 T0, lambda_min =
/// 1e-3, lambda_max = 1e3, amplitude = "zero", amplitude_joints = [] by
/// default; amplitude = "start" scales the movement about its start pose,
/// amplitude_joints lists the 1-based joints lambda scales), as a dict
/// `settings` or as keyword arguments; an unknown key raises PhasempError
/// naming it.
#[pyclass(module = "phasemp_rs", extends = Mode, frozen)]
pub struct MultiPhase;

#[pymethods]
impl MultiPhase {
    #[new]
    #[pyo3(signature = (primitive, settings = None, *, dt, **kwargs))]
    fn new<'py>(
        py: Python<'py>,
        primitive: &Primitive,
        settings: Option<&Bound<'py, PyDict>>,
        dt: f64,
        kwargs: Option<&Bound<'py, PyDict>>,
    ) -> PyResult<PyClassInitializer<Self>> {
        let settings: params::MultiPhaseSettings =
            settings_from(py, settings, kwargs, "multi-phase settings", serde_json::from_value)?;
        let mode = settings.check(&primitive.fitted(dt)?).map_err(error)?;
        Ok(PyClassInitializer::from(Mode { inner: Arc::new(mode) }).add_subclass(Self))
    }
}

/// The uniform-phase baseline: theta = [T].
///
/// Its settings are t_min (default 10) and t_max (default 20 T0), as a dict
/// `settings` or as keyword arguments; an unknown key raises PhasempError.
#[pyclass(module = "phasemp_rs", extends = Mode, frozen)]
pub struct UniformPhase;

#[pymethods]
impl UniformPhase {
    #[new]
    #[pyo3(signature = (primitive, settings = None, *, dt, **kwargs))]
    fn new<'py>(
        py: Python<'py>,
        primitive: &Primitive,
        settings: Option<&Bound<'py, PyDict>>,
        dt: f64,
        kwargs: Option<&Bound<'py, PyDict>>,
    ) -> PyResult<PyClassInitializer<Self>> {
        let settings: params::UniformPhaseSettings =
            settings_from(py, settings, kwargs, "uniform-phase settings", serde_json::from_value)?;
        let mode = settings.check(&primitive.fitted(dt)?).map_err(error)?;
        Ok(PyClassInitializer::from(Mode { inner: Arc::new(mode) }).add_subclass(Self))
    }
}

/// The shape-only baseline: theta = every shape weight, joint by joint.
#[pyclass(module = "phasemp_rs", extends = Mode, frozen)]
pub struct ShapeOnly;

#[pymethods]
impl ShapeOnly {
    #[new]
    #[pyo3(signature = (primitive, *, dt))]
    fn new(primitive: &Primitive, dt: f64) -> PyResult<PyClassInitializer<Self>> {
        let mode = params::ShapeOnly::new(&primitive.fitted(dt)?).map_err(error)?;
        Ok(PyClassInitializer::from(Mode { inner: Arc::new(mode) }).add_subclass(Self))
    }
}

/// Shape with phase: the multi-phase theta, then K offset weights of each
/// chosen joint, theta = [alpha_2..alpha_m, T, lambda, d_1,j..d_K,j, ...].
///
/// `phase` holds the keys of a config's [phase] section (as for
/// MultiPhase) and `shape` those of its [shape] section (joints: the
/// 1-based joints offset, [] for every joint; functions = 5; bound = 0.05
/// rad); an unknown key raises PhasempError naming it.
#[pyclass(module = "phasemp_rs", extends = Mode, frozen)]
pub struct MultiPhaseShape;

#[pymethods]
impl MultiPhaseShape {
    #[new]
    #[pyo3(signature = (primitive, *, dt, phase = None, shape = None))]
    fn new<'py>(
        py: Python<'py>,
        primitive: &Primitive,
        dt: f64,
        phase: Option<&Bound<'py, PyDict>>,
        shape: Option<&Bound<'py, PyDict>>,
    ) -> PyResult<PyClassInitializer<Self>> {
        let phase: params::MultiPhaseSettings =
            settings_from(py, phase, None, "multi-phase settings", serde_json::from_value)?;
        let shape: params::ShapeOffsetSettings =
            settings_from(py, shape, None, "shape offset settings", serde_json::from_value)?;
        let multi = phase.check(&primitive.fitted(dt)?).map_err(error)?;
        let mode = shape.check(multi).map_err(error)?;
        Ok(PyClassInitializer::from(Mode { inner: Arc::new(mode) }).add_subclass(Self))
    }
}

/// Where a reward looks: one target (`target`, every joint's velocity, at
/// `joint`'s `crossing`-th crossing of `position`) or several (`targets`,
/// each `(joint, position, velocity[, crossing])`).
struct Targets<'a, 'py> {
    target: Option<&'a Bound<'py, PyAny>>,
    joint: usize,
    position: f64,
    crossing: usize,
    targets: Option<&'a Bound<'py, PyAny>>,
}

impl Targets<'_, '_> {
    fn build(&self) -> PyResult<Vec<Target>> {
        match (self.target, self.targets) {
            (Some(target), None) => {
                let velocity = DVector::from_vec(vector(target, "target")?);
                Ok(vec![Target::new(self.joint, self.position, velocity).at_crossing(self.crossing)])
            }
            (None, Some(targets)) => targets.try_iter()?.map(|item| several_target(&item?)).collect(),
            _ => Err(error("give either target (one target's velocities) or targets (a list of them)")),
        }
    }
}

/// One of `targets`: `(joint, position, velocity of every joint[, crossing])`.
fn several_target(item: &Bound<'_, PyAny>) -> PyResult<Target> {
    let (joint, position, velocity, crossing) = crate::plan::target_parts(item)?;
    let velocity = DVector::from_vec(vector(&velocity, "target velocity")?);
    Ok(Target::new(joint, position, velocity).at_crossing(crossing))
}

fn rollout(mode: &Mode, targets: &Targets, beta: f64) -> PyResult<IdealRollout<Arc<dyn Parameterization>>> {
    IdealRollout::with_targets(Arc::clone(&mode.inner), targets.build()?, beta).map_err(error)
}

/// Ideal-tracking reward of one theta (Sec. V-A): 0 if it misses a crossing.
#[pyfunction]
#[pyo3(signature = (mode, theta, target = None, joint = 0, position = 0.1, beta = 10.0, *, crossing = 1, targets = None))]
#[allow(clippy::too_many_arguments)] // Python's keyword arguments
fn ideal_reward(
    mode: &Bound<'_, Mode>,
    theta: &Bound<'_, PyAny>,
    target: Option<&Bound<'_, PyAny>>,
    joint: usize,
    position: f64,
    beta: f64,
    crossing: usize,
    targets: Option<&Bound<'_, PyAny>>,
) -> PyResult<f64> {
    let rollout = rollout(mode.get(), &Targets { target, joint, position, crossing, targets }, beta)?;
    let theta = vector(theta, "theta")?;
    let outcome = rollout.evaluate(&theta);
    match outcome.status {
        Status::Failed(message) => Err(crate::PhasempError::new_err(message)),
        _ => Ok(outcome.reward),
    }
}

/// Ideal-tracking rewards of every row of thetas (S, P), in parallel
/// without the GIL; failed rollouts get 0.
#[pyfunction]
#[pyo3(signature = (mode, thetas, target = None, joint = 0, position = 0.1, beta = 10.0, *, crossing = 1, targets = None))]
#[allow(clippy::too_many_arguments)] // Python's keyword arguments
fn ideal_rewards<'py>(
    py: Python<'py>,
    mode: &Bound<'py, Mode>,
    thetas: &Bound<'py, PyAny>,
    target: Option<&Bound<'py, PyAny>>,
    joint: usize,
    position: f64,
    beta: f64,
    crossing: usize,
    targets: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let rollout = rollout(mode.get(), &Targets { target, joint, position, crossing, targets }, beta)?;
    let thetas = matrix(thetas, "thetas")?;
    let p = mode.get().inner.dim();
    if thetas.ncols() != p {
        return Err(crate::PhasempError::new_err(format!(
            "thetas: expected shape (S, {p}), one row of the mode's {p} parameters a sample, got ({}, {})",
            thetas.nrows(),
            thetas.ncols()
        )));
    }
    let rows: Vec<Vec<f64>> = thetas.row_iter().map(|r| r.iter().copied().collect()).collect();
    let outcomes = py.detach(|| phasemp_core::driver::evaluate_all(&rollout, &rows));
    Ok(to_array1(py, outcomes.iter().map(|o| o.reward).collect()))
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Mode>()?;
    m.add_class::<MultiPhase>()?;
    m.add_class::<UniformPhase>()?;
    m.add_class::<ShapeOnly>()?;
    m.add_class::<MultiPhaseShape>()?;
    m.add_function(wrap_pyfunction!(ideal_reward, m)?)?;
    m.add_function(wrap_pyfunction!(ideal_rewards, m)?)?;
    Ok(())
}
