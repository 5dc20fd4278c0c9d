//! Convex phase planning (docs/method.md §4.1) for Python.

use crate::convert::{settings_from, to_array1, to_array2, vector};
use crate::error;
use crate::functions::Primitive;
use nalgebra::DVector;
use phasemp_core::params::MultiPhaseSettings;
use phasemp_core::plan::{Plan, PlanProblem, PlanSettings};
use phasemp_core::reward::Target;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// Plans the timing of the primitive's path that meets velocity targets
/// under ideal tracking (a convex program solved by Clarabel), and fits the
/// paper's multi-phase parameters to it.
///
/// targets: (joint, position, velocity) tuples, joint 0-based, or
/// (joint, position, velocity, crossing), crossing which crossing of the
/// position is meant (from 1, default the first). The plan
/// constrains only the joint's own velocity (the path sets the others'):
/// velocity is that scalar, or a vector of every joint's velocity (as
/// target_velocity() returns) of which the plan reads the joint's entry. A
/// scalar v is the vector with v at the joint and 0 elsewhere (entries that
/// change nothing but must be finite, so not NaN). lam: the amplitude of the
/// path (default 1); mode: a dict of the multi-phase mode the plan is
/// fitted to, the keys of a config's [phase] section (default the paper's).
/// The plan's settings are the keys of a config's [plan] section (grid,
/// min_rate_ratio, speed_limits, accel_limits, accel_weight, rate_weight,
/// smooth_weight, duration_weight, hold_steps, refine_iterations,
/// refine_tolerance, fit_steps_range; defaults as there), as a dict
/// `settings` or as keyword arguments. Unknown keys raise PhasempError
/// naming them. Returns a dict: theta ([alpha_2..alpha_M, T, lambda]),
/// alpha, steps, dt, phase, trajectory, z_grid, b, achieved,
/// velocity_error, solves, and fit (phase, max_phase_error, achieved,
/// velocity_error, anchored).
#[pyfunction]
#[pyo3(signature = (primitive, dt, targets, settings = None, *, lam = 1.0, mode = None, **kwargs))]
#[allow(clippy::too_many_arguments)]
fn plan<'py>(
    py: Python<'py>,
    primitive: &Primitive,
    dt: f64,
    targets: Vec<Bound<'py, PyAny>>,
    settings: Option<&Bound<'py, PyDict>>,
    lam: f64,
    mode: Option<&Bound<'py, PyDict>>,
    kwargs: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    let settings: PlanSettings =
        settings_from(py, settings, kwargs, "plan settings", serde_json::from_value)?;
    let mode = multi_phase(py, mode)?;
    let joints = primitive.inner.joints();
    let targets = targets
        .iter()
        .map(|item| {
            let (joint, position, velocity, crossing) = target_parts(item)?;
            Ok(target(joint, position, &velocity, joints)?.at_crossing(crossing))
        })
        .collect::<PyResult<Vec<_>>>()?;
    let problem = PlanProblem { demo: primitive.fitted(dt)?, targets, lambda: lam, mode };
    let p = py.detach(|| phasemp_core::plan::plan(&problem, &settings)).map_err(error)?;
    plan_to_py(py, p)
}

/// The multi-phase settings of a dict of `[phase]` keys (none: the paper's).
pub(crate) fn multi_phase(py: Python<'_>, mode: Option<&Bound<'_, PyDict>>) -> PyResult<MultiPhaseSettings> {
    settings_from(py, mode, None, "mode settings", serde_json::from_value)
}

/// `(joint, position, velocity)` or `(joint, position, velocity, crossing)`,
/// `crossing` which crossing of the position is meant (from 1; default 1).
pub(crate) fn target_parts<'py>(
    item: &Bound<'py, PyAny>,
) -> PyResult<(usize, f64, Bound<'py, PyAny>, usize)> {
    if let Ok((joint, position, velocity)) = item.extract::<(usize, f64, Bound<'py, PyAny>)>() {
        return Ok((joint, position, velocity, 1));
    }
    item.extract::<(usize, f64, Bound<'py, PyAny>, usize)>().map_err(|_| {
        error("a target is (joint, position, velocity) or (joint, position, velocity, crossing), joint 0-based, crossing from 1")
    })
}

/// A plan target from Python: `velocity` a scalar (the joint's, 0 for the
/// others, which the plan does not read) or every joint's.
fn target(joint: usize, position: f64, velocity: &Bound<'_, PyAny>, joints: usize) -> PyResult<Target> {
    let ndim: usize =
        PyModule::import(velocity.py(), "numpy")?.call_method1("ndim", (velocity,))?.extract()?;
    let velocity = if ndim == 0 {
        let v: f64 =
            velocity.extract().map_err(|e| error(format!("target velocity: expected a number ({e})")))?;
        DVector::from_fn(joints, |d, _| if d == joint { v } else { 0.0 })
    } else {
        DVector::from_vec(vector(velocity, "target velocity")?)
    };
    Ok(Target::new(joint, position, velocity))
}

fn plan_to_py(py: Python<'_>, p: Plan) -> PyResult<Bound<'_, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("theta", to_array1(py, p.theta))?;
    d.set_item("alpha", to_array1(py, p.alpha))?;
    d.set_item("steps", p.steps)?;
    d.set_item("dt", p.dt)?;
    d.set_item("phase", to_array1(py, p.phase))?;
    d.set_item("trajectory", to_array2(py, &p.trajectory))?;
    d.set_item("z_grid", to_array1(py, p.z_grid))?;
    d.set_item("b", to_array1(py, p.b))?;
    d.set_item("achieved", p.achieved)?;
    d.set_item("velocity_error", p.velocity_error)?;
    d.set_item("solves", p.solves)?;
    let fit = PyDict::new(py);
    fit.set_item("phase", to_array1(py, p.fit.phase))?;
    fit.set_item("max_phase_error", p.fit.max_phase_error)?;
    fit.set_item("achieved", p.fit.achieved)?;
    fit.set_item("velocity_error", p.fit.velocity_error)?;
    fit.set_item("anchored", p.fit.anchored)?;
    d.set_item("fit", fit)?;
    Ok(d)
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(plan, m)?)
}
