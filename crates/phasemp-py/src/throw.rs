//! The throwing task (biorob-sim's throw, docs/arm.md §6) for Python: the
//! simulated arm throws a ball from the end of its club at a target on the
//! floor, for `run_experiment`'s `rollout.kind = "throw"` and for an
//! ask/tell loop of one's own.

use crate::arm::joints_of;
use crate::convert::{matrix, settings_from, to_array1, to_array2};
use crate::{PhasempError, error, error_with_causes};
use biorob_sim::throw::{Flight, Throw as SimThrow, lab, track_throw};
use biorob_sim::{ArmModel, DesiredTrajectory, Joints, NJ, TrackOptions};
use nalgebra::DMatrix;
use phasemp_core::params::Parameterization;
use phasemp_experiment::config::LoadedConfig;
use phasemp_experiment::experiment::Setup;
use phasemp_experiment::plant::throw::{self, ThrowOptions, build_throwing};
use phasemp_experiment::registry::Registry;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};

/// A throw on the simulated arm, set up by the `throw` plant's own code
/// (`phasemp_experiment::plant::throw`): the ball leaves the club's end
/// when `joint` (1-based) passes `position` (its `crossing`-th crossing),
/// and flies onto the floor; the target lies where `aimed_along` places
/// it. The keywords `options` are the plant's `[rollout.options]`
/// (target_distance, lateral_offset, floor_height, max_flight_time), with
/// its defaults.
#[pyclass(module = "phasemp_rs", frozen)]
pub struct Throw {
    model: ArmModel,
    throw: SimThrow,
    options: ThrowOptions,
    track: TrackOptions,
}

#[pymethods]
impl Throw {
    #[new]
    #[pyo3(signature = (joint = 1, position = 0.1, crossing = 1, model_path = None, **options))]
    fn new(
        py: Python<'_>,
        joint: usize,
        position: f64,
        crossing: usize,
        model_path: Option<PathBuf>,
        options: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let model = match model_path {
            Some(path) => phasemp_experiment::arm::load_model(&path).map_err(error)?,
            None => ArmModel::load_default().map_err(error)?,
        };
        if !(1..=NJ).contains(&joint) {
            return Err(PhasempError::new_err(format!("joint: is {joint}, expected 1 to {NJ}")));
        }
        let options: ThrowOptions = settings_from(py, None, options, "options", serde_json::from_value)?;
        if let Err((field, message)) = options.problem() {
            return Err(PhasempError::new_err(format!("{field}: {message}")));
        }
        let throw = throw::set_up(&model, &options, joint - 1, position, crossing).map_err(error)?;
        Ok(Self { model, throw, options, track: TrackOptions::default() })
    }

    /// The throw that the `throw` plant of the config `path` plays (built
    /// by the plant's builder, so aimed along the original movement as a
    /// run's is), the config's original movement (`mu_0`) as the desired
    /// link angles (T, 4) the plant gives the arm, and their rate in Hz:
    /// `(throw, q_des, rate)`.
    #[staticmethod]
    fn from_config<'py>(
        py: Python<'py>,
        path: PathBuf,
    ) -> PyResult<(Self, Bound<'py, numpy::PyArray2<f64>>, f64)> {
        let loaded = LoadedConfig::read(&path).map_err(error_with_causes)?;
        if loaded.config.rollout.kind != "throw" {
            return Err(PhasempError::new_err(format!(
                "{}: rollout.kind is \"{}\", expected \"throw\"",
                path.display(),
                loaded.config.rollout.kind
            )));
        }
        let built: Arc<Mutex<Option<(Self, DesiredTrajectory)>>> = Arc::default();
        let slot = built.clone();
        let registry = Registry::builtin().with_plant("throw", move |context| {
            let plant = build_throwing(context)?;
            let desired = plant.desired(&context.param.initial_mean(), "the original movement (mu_0)")?;
            let throw = Self {
                model: plant.model().clone(),
                throw: plant.throw().clone(),
                options: *plant.options(),
                track: plant.track_options().clone(),
            };
            *slot.lock().expect("the builder does not panic") = Some((throw, desired));
            Ok(Box::new(plant))
        });
        py.detach(|| Setup::with_registry(loaded, &registry).map(drop)).map_err(error_with_causes)?;
        let (throw, desired) = built.lock().expect("the builder does not panic").take().expect("built");
        let q = desired.positions();
        let q = DMatrix::from_fn(q.len(), NJ, |i, j| q[i][j]);
        Ok((throw, to_array2(py, &q), desired.rate_hz()))
    }

    /// The plant's `[rollout.options]` this throw was set up with, as a dict.
    #[getter]
    fn options<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let json = serde_json::to_string(&self.options).map_err(error)?;
        PyModule::import(py, "json")?.call_method1("loads", (json,))
    }

    /// The release point the target is measured from, the throw's unit
    /// horizontal direction and the target (world frame, m), as a dict.
    #[getter]
    fn layout<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let l = self.throw.layout();
        let d = PyDict::new(py);
        d.set_item("origin", l.origin.to_vec())?;
        d.set_item("direction", l.direction.to_vec())?;
        d.set_item("target", l.target.to_vec())?;
        Ok(d)
    }

    /// The height of the ball's centre when it lands: the floor's plus
    /// the ball's radius, m.
    #[getter]
    fn landing_height(&self) -> f64 {
        self.throw.landing_height()
    }

    /// This throw with the target `distance` m (default: the options'
    /// `target_distance`) from where executing `q_des` (T, 4 at `rate` Hz)
    /// releases the ball, along the direction it leaves in, and `lateral` m
    /// (default: `lateral_offset`) to its left, as the `throw` plant aims
    /// along the original movement.
    #[pyo3(signature = (q_des, rate, distance = None, lateral = None))]
    fn aimed_along(
        &self,
        py: Python<'_>,
        q_des: &Bound<'_, PyAny>,
        rate: f64,
        distance: Option<f64>,
        lateral: Option<f64>,
    ) -> PyResult<Self> {
        let distance = distance.unwrap_or(self.options.target_distance);
        let lateral = lateral.unwrap_or(self.options.lateral_offset);
        if !(distance.is_finite() && distance > 0.0 && lateral.is_finite()) {
            return Err(PhasempError::new_err(format!(
                "distance: is {distance} (lateral {lateral}), expected a distance > 0 m and a finite offset"
            )));
        }
        let desired = desired(q_des, rate)?;
        let (_, flight) = py
            .detach(|| track_throw(&self.model, &desired, &self.track, &self.throw, false))
            .map_err(error)?;
        if flight.release.is_none() {
            return Err(PhasempError::new_err("q_des never passes the release position"));
        }
        Ok(Self {
            model: self.model.clone(),
            throw: self.throw.aimed_along(&flight, distance, lateral),
            options: self.options,
            track: self.track.clone(),
        })
    }

    /// The ball's flight from `position` (m) at `velocity` (m/s), without
    /// the arm, in the same world as a throw's (for checks against the
    /// projectile). Returns the dict of `execute` without the arm's keys.
    #[pyo3(signature = (position, velocity, beta_distance = 2.0))]
    fn launch<'py>(
        &self,
        py: Python<'py>,
        position: [f64; 3],
        velocity: [f64; 3],
        beta_distance: f64,
    ) -> PyResult<Bound<'py, PyDict>> {
        check_beta(beta_distance)?;
        if !position.iter().chain(&velocity).all(|x| x.is_finite()) {
            return Err(PhasempError::new_err("position and velocity: expected finite numbers"));
        }
        let flight = py.detach(|| lab::launch(&self.throw, position, velocity));
        let d = PyDict::new(py);
        put_flight(py, &d, &flight, beta_distance)?;
        Ok(d)
    }

    /// Executes the desired link angles `q_des` (T, 4) at `rate` Hz with
    /// the ball on the club, until it has landed (`whole_movement`: and not
    /// before the movement's end). Returns a dict: end, landed, release
    /// (time, position, velocity, or None), landing (x, y, z or None),
    /// landing_time, distance (m to the target, inf if not landed), reward
    /// (exp(-beta_distance * distance), 0 if not landed), flight (n, 4:
    /// time, x, y, z), time, link, torque (the arm at 480 Hz),
    /// positive_work and torque_squared (per joint), flagged.
    #[pyo3(signature = (q_des, rate, beta_distance = 2.0, whole_movement = false))]
    fn execute<'py>(
        &self,
        py: Python<'py>,
        q_des: &Bound<'py, PyAny>,
        rate: f64,
        beta_distance: f64,
        whole_movement: bool,
    ) -> PyResult<Bound<'py, PyDict>> {
        check_beta(beta_distance)?;
        let desired = desired(q_des, rate)?;
        let (executed, flight) = py
            .detach(|| track_throw(&self.model, &desired, &self.track, &self.throw, whole_movement))
            .map_err(error)?;
        let d = PyDict::new(py);
        put_flight(py, &d, &flight, beta_distance)?;
        let rows = |v: &[Joints]| DMatrix::from_fn(v.len(), NJ, |i, j| v[i][j]);
        d.set_item("time", to_array1(py, executed.time.clone()))?;
        d.set_item("link", to_array2(py, &rows(&executed.link)))?;
        d.set_item("torque", to_array2(py, &rows(&executed.torque)))?;
        d.set_item("positive_work", executed.energy.positive_work.to_vec())?;
        d.set_item("torque_squared", executed.energy.torque_squared.to_vec())?;
        d.set_item("flagged", executed.status.flagged())?;
        Ok(d)
    }
}

fn check_beta(beta_distance: f64) -> PyResult<()> {
    if beta_distance.is_finite() && beta_distance > 0.0 {
        return Ok(());
    }
    Err(PhasempError::new_err(format!("beta_distance: is {beta_distance}, expected > 0")))
}

fn put_flight(py: Python<'_>, d: &Bound<'_, PyDict>, f: &Flight, beta_distance: f64) -> PyResult<()> {
    let end = serde_json::to_value(f.end).map_err(error)?;
    d.set_item("end", end.as_str().unwrap_or_default())?;
    d.set_item("landed", f.landed())?;
    let release = match &f.release {
        Some(r) => {
            let release = PyDict::new(py);
            release.set_item("time", r.time)?;
            release.set_item("position", r.position.to_vec())?;
            release.set_item("velocity", r.velocity.to_vec())?;
            Some(release)
        }
        None => None,
    };
    d.set_item("release", release)?;
    d.set_item("landing", f.landing.map(|p| p.to_vec()))?;
    d.set_item("landing_time", f.landing_time)?;
    d.set_item("distance", f.distance)?;
    d.set_item("reward", f.reward(beta_distance))?;
    let path = DMatrix::from_fn(f.path.len(), 4, |i, j| f.path[i][j]);
    d.set_item("flight", to_array2(py, &path))
}

fn desired(q_des: &Bound<'_, PyAny>, rate: f64) -> PyResult<DesiredTrajectory> {
    let rows = joints_of(&matrix(q_des, "q_des")?, "q_des")?;
    DesiredTrajectory::new(rate, rows).map_err(error)
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Throw>()
}
