//! The convex warm start (docs/method.md §4.2) with ask/tell: a convex plan corrected on the
//! plant, then a sensitivity-scaled initial covariance for RWR.

use crate::convert::{matrix, settings_from, to_array1, to_array2, vector};
use crate::functions::Primitive;
use crate::{error, error_with_causes};
use nalgebra::{DMatrix, DVector};
use numpy::PyArray2;
use phasemp_core::plan::{PlanProblem, PlanSettings};
use phasemp_core::reward::Target;
use phasemp_core::warm::{self, WarmStartResult, WarmStartSettings};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

/// A warm start for RWR from the convex plan of one or several velocity
/// targets, corrected on the plant that runs the rollouts (ideal tracking,
/// a simulator or a robot).
///
/// target: (joint, position, velocity), joint 0-based, velocity the target
/// crossing velocity of every joint (as target_velocity() returns); or a
/// list of such tuples, several targets in one movement.
/// The warm start's settings are the keys of a config's [warm_start]
/// section (max_rounds, tolerance, lambda_step, ratio_step,
/// max_lambda_change, max_ratio_change, velocity_spread, sensitivity_step,
/// max_variance; defaults as there), as a dict `settings` or as keyword
/// arguments. plan_settings: a dict of [plan] keys, as plan() takes them;
/// mode: a dict of [phase] keys, the multi-phase mode of theta; lam: the
/// starting amplitude (default 1). Unknown keys raise PhasempError naming
/// them.
///
/// ask() gives the thetas to execute, (n, P); tell(velocities) takes the
/// crossing velocity each one measured, (n, D) (with K targets (n, K D),
/// every target's velocity in order), a row with a NaN (or any non-finite
/// entry) where a target joint did not cross. Once done, ask()
/// is empty and result has the initial mean and covariance diagonal.
#[pyclass(module = "phasemp_rs")]
pub struct WarmStart {
    inner: warm::WarmStart,
}

#[pymethods]
impl WarmStart {
    #[new]
    #[pyo3(signature = (primitive, dt, target, settings = None, *, plan_settings = None, mode = None, lam = 1.0,
                        **kwargs))]
    #[allow(clippy::too_many_arguments)]
    fn new<'py>(
        py: Python<'py>,
        primitive: &Primitive,
        dt: f64,
        target: Bound<'py, PyAny>,
        settings: Option<&Bound<'py, PyDict>>,
        plan_settings: Option<&Bound<'py, PyDict>>,
        mode: Option<&Bound<'py, PyDict>>,
        lam: f64,
        kwargs: Option<&Bound<'py, PyDict>>,
    ) -> PyResult<Self> {
        let targets = targets_of(&target)?;
        let settings: WarmStartSettings =
            settings_from(py, settings, kwargs, "warm start settings", serde_json::from_value)?;
        let plan: PlanSettings =
            settings_from(py, plan_settings, None, "plan settings", serde_json::from_value)?;
        let mode = crate::plan::multi_phase(py, mode)?;
        let problem = PlanProblem { demo: primitive.fitted(dt)?, targets, lambda: lam, mode };
        let inner = warm::WarmStart::new(problem, plan, settings).map_err(error_with_causes)?;
        Ok(Self { inner })
    }

    /// The thetas to execute next, (n, P): the same until tell(); empty,
    /// (0, P), once the warm start is done. Planning them (a few convex
    /// programs) runs without the GIL.
    fn ask<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let inner = &mut self.inner;
        let thetas = py.detach(|| inner.ask().map(<[Vec<f64>]>::to_vec)).map_err(error_with_causes)?;
        let p = thetas.first().map(Vec::len).or_else(|| self.inner.result().map(|r| r.theta.len()));
        let p = p.expect("ask is empty only once the result is there");
        Ok(to_array2(py, &DMatrix::from_fn(thetas.len(), p, |i, j| thetas[i][j])))
    }

    /// Tells the crossing velocities the plant measured for the thetas of
    /// the last ask(), in order: (n, D), or (n, K D) with K targets, each
    /// row every target's velocity in order; a row with a NaN (or any
    /// non-finite entry) where a target joint did not cross.
    fn tell(&mut self, py: Python<'_>, velocities: &Bound<'_, PyAny>) -> PyResult<()> {
        let v = matrix(velocities, "velocities")?;
        let rows: Vec<Option<DVector<f64>>> = v.row_iter().map(|r| Some(r.transpose())).collect();
        let inner = &mut self.inner;
        py.detach(|| inner.tell(&rows)).map_err(error_with_causes)
    }

    /// What the warm start was told so far, as JSON: checkpoint it, and
    /// restore it with replay() on a fresh WarmStart built the same way.
    fn state(&self) -> String {
        serde_json::to_string(&self.inner.state()).expect("warm start states serialize")
    }

    /// Brings this fresh WarmStart (same primitive, dt, target and
    /// settings as the saved one) to the point state() saved, bit for bit,
    /// by replaying the told batches: no rollout, a few plans per batch.
    fn replay(&mut self, py: Python<'_>, state: &str) -> PyResult<()> {
        let state: warm::WarmStartState =
            serde_json::from_str(state).map_err(|e| error(format!("not a saved warm start state: {e}")))?;
        let inner = &mut self.inner;
        py.detach(|| inner.replay(&state)).map_err(error_with_causes)
    }

    /// Whether the warm start is done (result is there).
    #[getter]
    fn done(&self) -> bool {
        self.inner.is_done()
    }

    /// Rollouts told so far.
    #[getter]
    fn rollouts(&self) -> usize {
        self.inner.rollouts()
    }

    /// None until done; then a dict: theta (the initial mean), variance
    /// (the initial covariance diagonal), sensitivity (||dv/dtheta_i||),
    /// lambda, ratio and later_ratios (the other targets') of the corrected
    /// plan, velocity (theta's crossing velocity on the plant, every
    /// target's stacked), error (||velocity - target||), rollouts, and
    /// rounds (dicts of lambda, ratio, later_ratios, error or None,
    /// accepted, rollouts).
    #[getter]
    fn result<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        self.inner.result().map(|r| result_to_py(py, r)).transpose()
    }

    /// The reward of the result's theta on the plant, exp(-beta error)
    /// (eq. 7). Raises PhasempError until done.
    #[pyo3(signature = (beta = 10.0))]
    fn reward(&self, beta: f64) -> PyResult<f64> {
        let r = self.inner.result().ok_or_else(|| error("the warm start is not done: no reward yet"))?;
        Ok(r.reward(beta))
    }

    fn __repr__(&self) -> String {
        let t = self.inner.target();
        format!(
            "WarmStart(joint={}, position={}, rollouts={}, done={})",
            t.joint,
            t.position,
            self.inner.rollouts(),
            if self.inner.is_done() { "True" } else { "False" }
        )
    }
}

fn result_to_py<'py>(py: Python<'py>, r: &WarmStartResult) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("theta", to_array1(py, r.theta.clone()))?;
    d.set_item("variance", to_array1(py, r.variance.clone()))?;
    d.set_item("sensitivity", to_array1(py, r.sensitivity.clone()))?;
    d.set_item("lambda", r.lambda)?;
    d.set_item("ratio", r.ratio)?;
    d.set_item("later_ratios", r.later_ratios.clone())?;
    d.set_item("velocity", to_array1(py, r.velocity.clone()))?;
    d.set_item("error", r.error)?;
    d.set_item("rollouts", r.rollouts)?;
    let rounds = PyList::empty(py);
    for c in &r.rounds {
        let round = PyDict::new(py);
        round.set_item("lambda", c.lambda)?;
        round.set_item("ratio", c.ratio)?;
        round.set_item("later_ratios", c.later_ratios.clone())?;
        round.set_item("error", c.error)?;
        round.set_item("accepted", c.accepted)?;
        round.set_item("rollouts", c.rollouts)?;
        rounds.append(round)?;
    }
    d.set_item("rounds", rounds)?;
    Ok(d)
}

/// One `(joint, position, velocity[, crossing])` tuple, or a list of them.
fn targets_of(target: &Bound<'_, PyAny>) -> PyResult<Vec<Target>> {
    let one = |(joint, position, velocity, crossing): (usize, f64, Bound<'_, PyAny>, usize)| {
        let velocity = DVector::from_vec(vector(&velocity, "target velocity")?);
        Ok(Target::new(joint, position, velocity).at_crossing(crossing))
    };
    if let Ok(single) = crate::plan::target_parts(target) {
        return Ok(vec![one(single)?]);
    }
    let many: Vec<Bound<'_, PyAny>> = target.extract().map_err(|_| {
        error("target: expected (joint, position, velocity[, crossing]) or a list of such tuples")
    })?;
    many.iter().map(|item| one(crate::plan::target_parts(item)?)).collect()
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<WarmStart>()
}
