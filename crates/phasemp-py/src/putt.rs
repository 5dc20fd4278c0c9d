//! The putting task (biorob-sim's golf, docs/arm.md §5) for Python: the
//! simulated arm putts a ball towards a hole, for `run_experiment`'s
//! `rollout.kind = "putt"` and for an ask/tell loop of one's own.

use crate::arm::joints_of;
use crate::convert::{matrix, settings_from, to_array1, to_array2};
use crate::{PhasempError, error, error_with_causes};
use biorob_sim::golf::{GreenSettings, Putt as SimPutt, PuttResult, track_putt};
use biorob_sim::{ArmModel, DesiredTrajectory, Joints, NJ, TrackOptions};
use nalgebra::DMatrix;
use phasemp_core::params::Parameterization;
use phasemp_experiment::config::LoadedConfig;
use phasemp_experiment::experiment::Setup;
use phasemp_experiment::plant::putt::{self, build_putting};
use phasemp_experiment::registry::Registry;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};

/// A putt on the simulated arm, set up by the `putt` plant's own code
/// (`phasemp_experiment::plant::putt`): the ball lies where the putter's
/// face meets it when `joint` (1-based) passes `position` for the
/// `crossing`-th time in `reference` (link angles (T, 4) at `rate` Hz,
/// e.g. the recording), the hole `hole_distance` m further along the
/// face's normal (see `aimed_along`). The keywords `options` are the
/// plant's `[rollout.options]` (hole_distance, stimpmeter, length, width,
/// max_roll_time), with its defaults.
#[pyclass(module = "phasemp_rs", frozen)]
pub struct Putt {
    model: ArmModel,
    putt: SimPutt,
    track: TrackOptions,
}

#[pymethods]
impl Putt {
    #[new]
    #[pyo3(signature = (reference, rate, joint = 1, position = 0.1, crossing = 1, model_path = None, **options))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        reference: &Bound<'_, PyAny>,
        rate: f64,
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
        let reference = joints_of(&matrix(reference, "reference")?, "reference")?;
        let green: GreenSettings = settings_from(py, None, options, "options", serde_json::from_value)?;
        let putt =
            putt::place(&model, green, &reference, rate, joint - 1, position, crossing).map_err(error)?;
        Ok(Self { model, putt, track: TrackOptions::default() })
    }

    /// The putt that the `putt` plant of the config `path` plays (built by
    /// the plant's builder, so placed and aimed along the original
    /// movement as a run's is), the config's original movement (`mu_0`)
    /// as the desired link angles (T, 4) the plant gives the arm, and
    /// their rate in Hz: `(putt, q_des, rate)`.
    #[staticmethod]
    fn from_config<'py>(
        py: Python<'py>,
        path: PathBuf,
    ) -> PyResult<(Self, Bound<'py, numpy::PyArray2<f64>>, f64)> {
        let loaded = LoadedConfig::read(&path).map_err(error_with_causes)?;
        let built: Arc<Mutex<Option<(Self, DesiredTrajectory)>>> = Arc::default();
        let slot = built.clone();
        let registry = Registry::builtin().with_plant("putt", move |context| {
            let plant = build_putting(context)?;
            let desired = plant.desired(&context.param.initial_mean(), "the original movement (mu_0)")?;
            let putt = Self {
                model: plant.model().clone(),
                putt: plant.putt().clone(),
                track: plant.track_options().clone(),
            };
            *slot.lock().expect("the builder does not panic") = Some((putt, desired));
            Ok(Box::new(plant))
        });
        if loaded.config.rollout.kind != "putt" {
            return Err(PhasempError::new_err(format!(
                "{}: rollout.kind is \"{}\", expected \"putt\"",
                path.display(),
                loaded.config.rollout.kind
            )));
        }
        py.detach(|| Setup::with_registry(loaded, &registry).map(drop)).map_err(error_with_causes)?;
        let (putt, desired) = built.lock().expect("the builder does not panic").take().expect("built");
        let q = desired.positions();
        let q = DMatrix::from_fn(q.len(), NJ, |i, j| q[i][j]);
        Ok((putt, to_array2(py, &q), desired.rate_hz()))
    }

    /// The green's settings this putt plays on (the plant's
    /// `[rollout.options]`), as a dict.
    #[getter]
    fn options<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let json = serde_json::to_string(self.putt.green()).map_err(error)?;
        PyModule::import(py, "json")?.call_method1("loads", (json,))
    }

    /// Where the ball lies, the putt's unit direction and the hole's centre
    /// (world frame, m), as a dict.
    #[getter]
    fn layout<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let l = self.putt.layout();
        let d = PyDict::new(py);
        d.set_item("ball", l.ball.to_vec())?;
        d.set_item("direction", l.direction.to_vec())?;
        d.set_item("hole", l.hole.to_vec())?;
        d.set_item("impact_time", l.impact_time)?;
        d.set_item("head_speed", l.head_speed)?;
        Ok(d)
    }

    /// This putt with the hole on the line along which executing `q_des`
    /// (T, 4 at `rate` Hz) sends the ball, as the `putt` plant aims along
    /// the original movement.
    fn aimed_along(&self, py: Python<'_>, q_des: &Bound<'_, PyAny>, rate: f64) -> PyResult<Self> {
        let desired = desired(q_des, rate)?;
        let (_, result) =
            py.detach(|| track_putt(&self.model, &desired, &self.track, &self.putt, false)).map_err(error)?;
        Ok(Self {
            model: self.model.clone(),
            putt: self.putt.aimed_along(&result),
            track: self.track.clone(),
        })
    }

    /// Executes the desired link angles `q_des` (T, 4) at `rate` Hz with
    /// the ball on the green, until the ball has stopped, dropped or left
    /// the green (`whole_movement`: and not before the movement's end).
    /// Returns a dict: end, holed, final_distance (m), aim_error (rad or
    /// None), launch_speed (m/s), impact_time (s or None), reward (1 if
    /// holed, else exp(-beta_distance * final_distance)), ball (n, 4: time,
    /// x, y, z), time, link, torque (the arm at 480 Hz), positive_work and
    /// torque_squared (per joint), flagged.
    #[pyo3(signature = (q_des, rate, beta_distance = 2.0, whole_movement = false))]
    fn execute<'py>(
        &self,
        py: Python<'py>,
        q_des: &Bound<'py, PyAny>,
        rate: f64,
        beta_distance: f64,
        whole_movement: bool,
    ) -> PyResult<Bound<'py, PyDict>> {
        if !(beta_distance.is_finite() && beta_distance > 0.0) {
            return Err(PhasempError::new_err(format!("beta_distance: is {beta_distance}, expected > 0")));
        }
        let desired = desired(q_des, rate)?;
        let (executed, result) = py
            .detach(|| track_putt(&self.model, &desired, &self.track, &self.putt, whole_movement))
            .map_err(error)?;
        let d = PyDict::new(py);
        put_result(&d, &result, beta_distance)?;
        let rows = |v: &[Joints]| DMatrix::from_fn(v.len(), NJ, |i, j| v[i][j]);
        d.set_item("time", to_array1(py, executed.time.clone()))?;
        d.set_item("link", to_array2(py, &rows(&executed.link)))?;
        d.set_item("torque", to_array2(py, &rows(&executed.torque)))?;
        d.set_item("positive_work", executed.energy.positive_work.to_vec())?;
        d.set_item("torque_squared", executed.energy.torque_squared.to_vec())?;
        d.set_item("flagged", executed.status.flagged())?;
        let ball = DMatrix::from_fn(result.path.len(), 4, |i, j| result.path[i][j]);
        d.set_item("ball", to_array2(py, &ball))?;
        Ok(d)
    }
}

fn put_result(d: &Bound<'_, PyDict>, r: &PuttResult, beta_distance: f64) -> PyResult<()> {
    let end = serde_json::to_value(r.end).map_err(error)?;
    d.set_item("end", end.as_str().unwrap_or_default())?;
    d.set_item("holed", r.holed())?;
    d.set_item("final_distance", r.final_distance)?;
    d.set_item("aim_error", r.aim_error)?;
    d.set_item("launch_speed", r.launch_speed)?;
    d.set_item("impact_time", r.impact_time)?;
    d.set_item("reward", r.reward(beta_distance))
}

fn desired(q_des: &Bound<'_, PyAny>, rate: f64) -> PyResult<DesiredTrajectory> {
    let rows = joints_of(&matrix(q_des, "q_des")?, "q_des")?;
    DesiredTrajectory::new(rate, rows).map_err(error)
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Putt>()
}
