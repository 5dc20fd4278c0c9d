//! Parameter modes (docs/method.md §2.7): what `theta` means and how it becomes a
//! trajectory. The paper's main mode is [`MultiPhase`]
//! (`theta = [alpha_2..alpha_M, T, lambda]`); the two baselines of Sec. V-A
//! are [`UniformPhase`] (`theta = [T]`) and [`ShapeOnly`] (`theta = w`).
//! [`MultiPhaseShape`] adds a bounded shape offset to the multi-phase mode
//! (docs/method.md §4.4).

mod with_shape;
pub use with_shape::{ImpactBump, MultiPhaseShape, ShapeOffsetSettings};

use crate::basis::BasisError;
use crate::crossing::{Crossing, CrossingError, check_target, crosses};
use crate::phase::{PhaseCache, PhaseError, uniform_phase};
use crate::primitive::{Amplitude, AmplitudeForm, FittedDemo, Primitive, PrimitiveError};
use crate::reward::Target;
use crate::rwr::Bounds;
use crate::screen::{Level, Screen, Side};
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};
use std::sync::Arc;
use thiserror::Error;

/// Errors from building a parameter mode or mapping `theta`.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ParamError {
    /// `theta` had the wrong length.
    #[error("theta has {got} entries, expected {expected} ({names})")]
    ThetaLength {
        /// Entries given.
        got: usize,
        /// Entries expected.
        expected: usize,
        /// The expected parameter names.
        names: String,
    },
    /// The number of time steps was not a finite number in `[2, t_max]`.
    #[error("number of time steps T is {value}, expected a number from 2 to t_max = {max}")]
    BadSteps {
        /// The value given.
        value: f64,
        /// The largest allowed.
        max: usize,
    },
    /// A setting out of range.
    #[error("{what} is {value}, expected {expected}")]
    BadSetting {
        /// The setting.
        what: &'static str,
        /// Its value.
        value: f64,
        /// What was expected.
        expected: &'static str,
    },
    /// The phase could not be computed.
    #[error(transparent)]
    Phase(#[from] PhaseError),
    /// The trajectory could not be computed.
    #[error(transparent)]
    Primitive(#[from] PrimitiveError),
    /// The crossing could not be computed.
    #[error(transparent)]
    Crossing(#[from] CrossingError),
    /// `amplitude_joints` names a joint twice or one the demonstration does not have.
    #[error("amplitude_joints is {given:?}, expected distinct joint numbers from 1 to {joints}")]
    AmplitudeJoints {
        /// Joints of the demonstration.
        joints: usize,
        /// What was given.
        given: Vec<usize>,
    },
    /// The shape offset's `joints` name a joint twice or one the demonstration does not have.
    #[error("shape joints are {given:?}, expected distinct joint numbers from 1 to {joints}")]
    ShapeJoints {
        /// Joints of the demonstration.
        joints: usize,
        /// What was given.
        given: Vec<usize>,
    },
    /// The trajectory of `theta` has a NaN or infinite position.
    #[error("the trajectory has a non-finite position (sample {sample}, joint {})", .joint + 1)]
    NonFinite {
        /// 0-based sample.
        sample: usize,
        /// 0-based joint.
        joint: usize,
    },
}

impl ParamError {
    /// Whether `theta` was valid but its movement overflowed (a NaN or
    /// infinite phase or position): a rollout outcome, not bad input.
    pub fn is_non_finite(&self) -> bool {
        matches!(self, Self::NonFinite { .. } | Self::Phase(PhaseError::NonFinite(_)))
    }
}

impl From<BasisError> for ParamError {
    fn from(e: BasisError) -> Self {
        Self::Phase(e.into())
    }
}

/// What `theta` means: a map from parameters to a trajectory sampled at the
/// fixed step `dt` of the demonstration, with the bounds of its feasible set.
pub trait Parameterization: Send + Sync {
    /// Names of the entries of `theta`.
    fn names(&self) -> Vec<String>;

    /// Lower/upper bounds and integrality of `theta` (docs/method.md §2.7 projection).
    fn bounds(&self) -> Bounds;

    /// The `theta` that reproduces the demonstration (the paper's `mu_0`).
    fn initial_mean(&self) -> Vec<f64>;

    /// The time step of the samples, s.
    fn dt(&self) -> f64;

    /// Number of joints `D`.
    fn joints(&self) -> usize;

    /// The normalized phase `z_t`, `t = 1..T`.
    fn phase(&self, theta: &[f64]) -> Result<Vec<f64>, ParamError>;

    /// The trajectory, `T x D`.
    fn trajectory(&self, theta: &[f64]) -> Result<DMatrix<f64>, ParamError>;

    /// The first crossing of `joint` through `position`; implementations
    /// may compute only the samples the answer needs.
    fn first_crossing(
        &self,
        theta: &[f64],
        joint: usize,
        position: f64,
    ) -> Result<Option<Crossing>, ParamError> {
        let q = self.trajectory(theta)?;
        unless_hidden(&q, crate::crossing::first_crossing(&q, self.dt(), joint, position)?)
    }

    /// The `n`-th crossing (from 1) of `joint` through `position`
    /// ([`crate::crossing::nth_crossing`]); the first is
    /// [`Parameterization::first_crossing`]'s.
    fn nth_crossing(
        &self,
        theta: &[f64],
        joint: usize,
        position: f64,
        n: usize,
    ) -> Result<Option<Crossing>, ParamError> {
        if n == 1 {
            return self.first_crossing(theta, joint, position);
        }
        let q = self.trajectory(theta)?;
        unless_hidden(&q, crate::crossing::nth_crossing(&q, self.dt(), joint, position, n)?)
    }

    /// `target`'s crossing on the trajectory of `theta`.
    fn target_crossing(&self, theta: &[f64], target: &Target) -> Result<Option<Crossing>, ParamError> {
        self.nth_crossing(theta, target.joint, target.position, target.crossing)
    }

    /// Number of parameters.
    fn dim(&self) -> usize {
        self.names().len()
    }
}

/// `found` on trajectory `q`, unless it is no crossing and `q` has a
/// non-finite sample: comparisons with NaN are false, so the crossing may be
/// one hidden.
fn unless_hidden(q: &DMatrix<f64>, found: Option<Crossing>) -> Result<Option<Crossing>, ParamError> {
    if found.is_some() {
        return Ok(found);
    }
    match q.iter().position(|v| !v.is_finite()) {
        Some(i) => Err(ParamError::NonFinite { sample: i % q.nrows(), joint: i / q.nrows() }),
        None => Ok(None),
    }
}

/// A shared mode is a mode (bindings hold modes behind `Arc<dyn ...>`).
impl<P: Parameterization + ?Sized> Parameterization for std::sync::Arc<P> {
    fn names(&self) -> Vec<String> {
        (**self).names()
    }
    fn bounds(&self) -> Bounds {
        (**self).bounds()
    }
    fn initial_mean(&self) -> Vec<f64> {
        (**self).initial_mean()
    }
    fn dt(&self) -> f64 {
        (**self).dt()
    }
    fn joints(&self) -> usize {
        (**self).joints()
    }
    fn phase(&self, theta: &[f64]) -> Result<Vec<f64>, ParamError> {
        (**self).phase(theta)
    }
    fn trajectory(&self, theta: &[f64]) -> Result<DMatrix<f64>, ParamError> {
        (**self).trajectory(theta)
    }
    fn first_crossing(
        &self,
        theta: &[f64],
        joint: usize,
        position: f64,
    ) -> Result<Option<Crossing>, ParamError> {
        (**self).first_crossing(theta, joint, position)
    }
}

/// Settings of the multi-phase mode; [`MultiPhaseSettings::check`] builds it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MultiPhaseSettings {
    /// Number of phase basis functions `M` (paper: 9).
    pub m: usize,
    /// Phase-rate variance factor, `h_phi = k_phi * T` (paper: 1).
    pub k_phi: f64,
    /// Smallest `alpha_m` of the feasible set (default 1e-3).
    pub alpha_min: f64,
    /// Smallest `T` (default `max(M+1, 10)`).
    pub t_min: Option<usize>,
    /// Largest `T` (default `20 * T0`).
    pub t_max: Option<usize>,
    /// Smallest amplitude (default 1e-3).
    pub lambda_min: f64,
    /// Largest amplitude (default 1e3).
    pub lambda_max: f64,
    /// What `lambda` scales the movement about: `zero` (the paper's,
    /// default) or `start`, the start pose (docs/method.md §2.2). Not
    /// written at its default.
    #[serde(skip_serializing_if = "AmplitudeForm::is_zero")]
    pub amplitude: AmplitudeForm,
    /// The joints `lambda` scales, numbered from 1 as in configs; the others
    /// keep amplitude 1. Empty (the default): every joint. Not written at
    /// its default.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub amplitude_joints: Vec<usize>,
}

impl Default for MultiPhaseSettings {
    fn default() -> Self {
        Self {
            m: 9,
            k_phi: 1.0,
            alpha_min: 1e-3,
            t_min: None,
            t_max: None,
            lambda_min: 1e-3,
            lambda_max: 1e3,
            amplitude: AmplitudeForm::Zero,
            amplitude_joints: Vec::new(),
        }
    }
}

impl MultiPhaseSettings {
    /// The range of `T` for a demonstration of `t0` samples, defaults
    /// resolved: `t_min` or `max(M + 1, 10)`, `t_max` or `20 T0`
    /// (docs/method.md §2.7).
    pub fn step_range(&self, t0: usize) -> (usize, usize) {
        (self.t_min.unwrap_or((self.m + 1).max(10)), self.t_max.unwrap_or(20 * t0))
    }

    /// The multi-phase mode of the fitted demonstration `demo`.
    pub fn check(&self, demo: &FittedDemo) -> Result<MultiPhase, ParamError> {
        self.check_with_cache(demo, Arc::new(self.phase_cache()))
    }

    /// The empty phase-basis cache of the mode these settings give, to
    /// [`PhaseCache::warm`] before the demonstration is known.
    pub fn phase_cache(&self) -> PhaseCache {
        PhaseCache::new(self.m, self.k_phi, PHASE_CACHE_CAPACITY)
    }

    /// [`MultiPhaseSettings::check`] with the cache of
    /// [`MultiPhaseSettings::phase_cache`], warmed or not (the mode and its
    /// clones share it).
    pub fn check_with_cache(
        &self,
        demo: &FittedDemo,
        cache: Arc<PhaseCache>,
    ) -> Result<MultiPhase, ParamError> {
        self.check_values()?;
        let (t_min, t_max) = self.step_range(demo.t0());
        let steps = StepRange::new(t_min, t_max)?;
        let amplitude = self.amplitude_of(demo.primitive())?;
        if !cache.is_for(self.m, self.k_phi) {
            return Err(ParamError::BadSetting {
                what: "phase cache",
                value: self.k_phi,
                expected: "the cache of these settings (MultiPhaseSettings::phase_cache)",
            });
        }
        let screen = Screen::new(demo.primitive());
        let settings = self.clone();
        Ok(MultiPhase { demo: demo.clone(), m: self.m, settings, steps, amplitude, cache, screen })
    }

    /// Checks the settings that do not depend on the demonstration: the
    /// basis (`m`, `k_phi`) and the feasible set of `alpha` and `lambda`.
    /// The range of `T` is checked by [`check_step_range`] once resolved.
    pub fn check_values(&self) -> Result<(), ParamError> {
        if self.m == 0 {
            return Err(ParamError::BadSetting { what: "m", value: 0.0, expected: "an integer >= 1" });
        }
        positive("k_phi", self.k_phi)?;
        positive("alpha_min", self.alpha_min)?;
        positive("lambda_min", self.lambda_min)?;
        if !(self.lambda_max.is_finite() && self.lambda_max >= self.lambda_min) {
            return Err(ParamError::BadSetting {
                what: "lambda_max",
                value: self.lambda_max,
                expected: "a finite number >= lambda_min",
            });
        }
        Ok(())
    }

    /// The amplitude these settings give `primitive`'s trajectories.
    pub fn amplitude_of(&self, primitive: &Primitive) -> Result<Amplitude, ParamError> {
        let joints = primitive.joints();
        let chosen = zero_based(&self.amplitude_joints, joints)
            .ok_or_else(|| ParamError::AmplitudeJoints { joints, given: self.amplitude_joints.clone() })?;
        let chosen = (!chosen.is_empty()).then_some(chosen.as_slice());
        Ok(Amplitude::new(self.amplitude, chosen, primitive)?)
    }
}

/// The paper's main mode: `theta = [alpha_2..alpha_M, T, lambda]`, `alpha_1 = 1`.
#[derive(Debug, Clone)]
pub struct MultiPhase {
    demo: FittedDemo,
    m: usize,
    settings: MultiPhaseSettings,
    steps: StepRange,
    amplitude: Amplitude,
    cache: Arc<PhaseCache>,
    screen: Screen,
}

/// Buffers of a multi-phase rollout, reused by the rollouts of a thread so
/// that the hot path does not allocate.
#[derive(Default)]
struct Scratch {
    alpha: Vec<f64>,
    sums: Vec<f64>,
}

thread_local! {
    static SCRATCH: std::cell::RefCell<Scratch> = std::cell::RefCell::default();
}

/// Matrix elements of phase-rate bases a [`MultiPhase`] keeps: 32 MiB, about
/// 900 distinct `T` around 500.
const PHASE_CACHE_CAPACITY: usize = 1 << 22;

/// The meaning of a multi-phase `theta`.
#[derive(Debug, Clone, PartialEq)]
pub struct MultiPhaseTheta {
    /// All `M` phase weights, `alpha_1 = 1` first.
    pub alpha: Vec<f64>,
    /// Number of time steps.
    pub steps: usize,
    /// Amplitude.
    pub lambda: f64,
}

impl MultiPhase {
    /// Splits `theta` into phase weights, `T` (rounded) and amplitude.
    pub fn unpack(&self, theta: &[f64]) -> Result<MultiPhaseTheta, ParamError> {
        self.check_len(theta)?;
        let mut alpha = Vec::with_capacity(self.m);
        alpha.push(1.0);
        alpha.extend_from_slice(&theta[..self.m - 1]);
        let steps = self.steps.steps_of(theta[self.m - 1])?;
        Ok(MultiPhaseTheta { alpha, steps, lambda: theta[self.m] })
    }

    /// The primitive whose timing this mode changes.
    pub fn primitive(&self) -> &Primitive {
        self.demo.primitive()
    }

    /// The fitted demonstration this mode was built on.
    pub fn demo(&self) -> &FittedDemo {
        &self.demo
    }

    /// Number of phase basis functions `M`.
    pub fn m(&self) -> usize {
        self.m
    }

    /// The phase-rate variance factor `k_phi`.
    pub fn k_phi(&self) -> f64 {
        self.settings.k_phi
    }

    /// What `lambda` scales.
    pub fn amplitude(&self) -> &Amplitude {
        &self.amplitude
    }

    fn check_len(&self, theta: &[f64]) -> Result<(), ParamError> {
        check_theta_len(theta, self.m + 1, || self.names())
    }

    fn phase_and_amplitude(&self, theta: &[f64]) -> Result<(Vec<f64>, f64), ParamError> {
        let t = self.unpack(theta)?;
        Ok((self.cache.phase(&t.alpha, t.steps)?, t.lambda))
    }
}

impl Parameterization for MultiPhase {
    fn names(&self) -> Vec<String> {
        let mut names: Vec<String> = (2..=self.m).map(|m| format!("alpha_{m}")).collect();
        names.push("T".into());
        names.push("lambda".into());
        names
    }

    fn bounds(&self) -> Bounds {
        let s = &self.settings;
        let mut bounds = Bounds::unbounded(self.m + 1);
        for i in 0..self.m - 1 {
            bounds.lower[i] = s.alpha_min;
        }
        self.steps.apply(&mut bounds, self.m - 1);
        bounds.lower[self.m] = s.lambda_min;
        bounds.upper[self.m] = s.lambda_max;
        bounds
    }

    fn initial_mean(&self) -> Vec<f64> {
        let mut mean = vec![1.0; self.m + 1];
        mean[self.m - 1] = self.demo.t0() as f64;
        mean
    }

    fn dt(&self) -> f64 {
        self.demo.dt()
    }

    fn joints(&self) -> usize {
        self.demo.joints()
    }

    fn phase(&self, theta: &[f64]) -> Result<Vec<f64>, ParamError> {
        Ok(self.phase_and_amplitude(theta)?.0)
    }

    fn trajectory(&self, theta: &[f64]) -> Result<DMatrix<f64>, ParamError> {
        let (z, lambda) = self.phase_and_amplitude(theta)?;
        Ok(self.primitive().trajectory_with(&z, lambda, &self.amplitude)?)
    }

    fn first_crossing(
        &self,
        theta: &[f64],
        joint: usize,
        position: f64,
    ) -> Result<Option<Crossing>, ParamError> {
        self.check_len(theta)?;
        let steps = self.steps.steps_of(theta[self.m - 1])?;
        let lambda = theta[self.m];
        SCRATCH.with_borrow_mut(|Scratch { alpha, sums }| {
            alpha.clear();
            alpha.push(1.0);
            alpha.extend_from_slice(&theta[..self.m - 1]);
            let z = self.cache.running(alpha, steps, sums)?;
            let scaled = Scaled { primitive: self.primitive(), lambda, amplitude: &self.amplitude };
            crossing_on_phase(scaled, &self.screen, (|t| z.at(t), z.len()), self.dt(), joint, position)
        })
    }
}

/// Settings of the uniform-phase baseline (Fig. 4): `theta = [T]`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct UniformPhaseSettings {
    /// Smallest `T` (default 10).
    pub t_min: Option<usize>,
    /// Largest `T` (default `20 * T0`).
    pub t_max: Option<usize>,
}

impl UniformPhaseSettings {
    /// The range of `T` for a demonstration of `t0` samples, defaults
    /// resolved: `t_min` or 10, `t_max` or `20 T0` (docs/method.md §2.7).
    pub fn step_range(&self, t0: usize) -> (usize, usize) {
        (self.t_min.unwrap_or(10), self.t_max.unwrap_or(20 * t0))
    }

    /// The uniform-phase mode of the fitted demonstration `demo`.
    pub fn check(&self, demo: &FittedDemo) -> Result<UniformPhase, ParamError> {
        let (t_min, t_max) = self.step_range(demo.t0());
        let steps = StepRange::new(t_min, t_max)?;
        let screen = Screen::new(demo.primitive());
        Ok(UniformPhase { demo: demo.clone(), steps, screen })
    }
}

/// The uniform-phase baseline: `z_t = Z (t-1)/(T-1)`, amplitude 1, `theta = [T]`.
#[derive(Debug, Clone)]
pub struct UniformPhase {
    demo: FittedDemo,
    steps: StepRange,
    screen: Screen,
}

impl UniformPhase {
    fn z(&self, theta: &[f64]) -> Result<Vec<f64>, ParamError> {
        check_theta_len(theta, 1, || self.names())?;
        Ok(uniform_phase(self.steps.steps_of(theta[0])?)?)
    }
}

impl Parameterization for UniformPhase {
    fn names(&self) -> Vec<String> {
        vec!["T".into()]
    }

    fn bounds(&self) -> Bounds {
        let mut bounds = Bounds::unbounded(1);
        self.steps.apply(&mut bounds, 0);
        bounds
    }

    fn initial_mean(&self) -> Vec<f64> {
        vec![self.demo.t0() as f64]
    }

    fn dt(&self) -> f64 {
        self.demo.dt()
    }

    fn joints(&self) -> usize {
        self.demo.joints()
    }

    fn phase(&self, theta: &[f64]) -> Result<Vec<f64>, ParamError> {
        self.z(theta)
    }

    fn trajectory(&self, theta: &[f64]) -> Result<DMatrix<f64>, ParamError> {
        Ok(self.demo.primitive().trajectory(&self.z(theta)?, 1.0)?)
    }

    fn first_crossing(
        &self,
        theta: &[f64],
        joint: usize,
        position: f64,
    ) -> Result<Option<Crossing>, ParamError> {
        let z = self.z(theta)?;
        let scaled = Scaled { primitive: self.demo.primitive(), lambda: 1.0, amplitude: &Amplitude::paper() };
        crossing_on_phase(scaled, &self.screen, (|t| z[t], z.len()), self.demo.dt(), joint, position)
    }
}

/// The shape-only baseline (Fig. 3): `theta` = every shape weight, joint by
/// joint (`w[1,1]..w[N,1], w[1,2], ...`); uniform phase of `T0` samples.
#[derive(Debug, Clone)]
pub struct ShapeOnly {
    primitive: Primitive,
    dt: f64,
    psi: DMatrix<f64>,
}

impl ShapeOnly {
    /// The shape-only mode of the fitted demonstration `demo`: its
    /// primitive on the uniform phase of its `T0` samples.
    pub fn new(demo: &FittedDemo) -> Result<Self, ParamError> {
        let primitive = demo.primitive().clone();
        let psi = primitive.basis().matrix(&uniform_phase(demo.t0())?)?;
        Ok(Self { primitive, dt: demo.dt(), psi })
    }

    fn weights(&self, theta: &[f64]) -> Result<DMatrix<f64>, ParamError> {
        let (n, d) = self.primitive.weights().shape();
        check_theta_len(theta, n * d, || self.names())?;
        if let Some(v) = theta.iter().find(|v| !v.is_finite()) {
            return Err(ParamError::BadSetting { what: "shape weight", value: *v, expected: "finite" });
        }
        Ok(DMatrix::from_column_slice(n, d, theta))
    }
}

impl Parameterization for ShapeOnly {
    fn names(&self) -> Vec<String> {
        let (n, d) = self.primitive.weights().shape();
        (0..d).flat_map(|j| (0..n).map(move |i| format!("w[{},{}]", i + 1, j + 1))).collect()
    }

    fn bounds(&self) -> Bounds {
        Bounds::unbounded(self.primitive.weights().len())
    }

    fn initial_mean(&self) -> Vec<f64> {
        self.primitive.weights().as_slice().to_vec()
    }

    fn dt(&self) -> f64 {
        self.dt
    }

    fn joints(&self) -> usize {
        self.primitive.joints()
    }

    fn phase(&self, theta: &[f64]) -> Result<Vec<f64>, ParamError> {
        self.weights(theta)?;
        Ok(uniform_phase(self.psi.nrows())?)
    }

    fn trajectory(&self, theta: &[f64]) -> Result<DMatrix<f64>, ParamError> {
        Ok(&self.psi * self.weights(theta)?)
    }
}

/// Allowed range of `T`.
#[derive(Debug, Clone, Copy)]
struct StepRange {
    min: usize,
    max: usize,
}

impl StepRange {
    fn new(min: usize, max: usize) -> Result<Self, ParamError> {
        if min < 2 {
            return Err(ParamError::BadSetting {
                what: "t_min",
                value: min as f64,
                expected: "an integer >= 2",
            });
        }
        if max < min {
            return Err(ParamError::BadSetting {
                what: "t_max",
                value: max as f64,
                expected: "an integer >= t_min",
            });
        }
        Ok(Self { min, max })
    }

    /// `T` from its (possibly unprojected) parameter value: rounded, from 2
    /// up to the largest allowed (which also bounds the memory a rollout takes).
    fn steps_of(&self, value: f64) -> Result<usize, ParamError> {
        let t = value.round();
        if t.is_finite() && t >= 2.0 && t <= self.max as f64 {
            Ok(t as usize)
        } else {
            Err(ParamError::BadSteps { value, max: self.max })
        }
    }

    fn apply(&self, bounds: &mut Bounds, index: usize) {
        bounds.lower[index] = self.min as f64;
        bounds.upper[index] = self.max as f64;
        bounds.integer[index] = true;
    }
}

/// Checks a resolved range `[t_min, t_max]` of `T`: `t_min >= 2`, `t_max >= t_min`.
pub fn check_step_range(t_min: usize, t_max: usize) -> Result<(), ParamError> {
    StepRange::new(t_min, t_max).map(|_| ())
}

/// Joint numbers from 1 as 0-based joints of a demonstration of `joints`
/// joints; `None` if one is 0, beyond `joints` or listed twice.
fn zero_based(numbers: &[usize], joints: usize) -> Option<Vec<usize>> {
    let valid =
        numbers.iter().enumerate().all(|(i, &j)| (1..=joints).contains(&j) && !numbers[..i].contains(&j));
    valid.then(|| numbers.iter().map(|j| j - 1).collect())
}

fn positive(what: &'static str, value: f64) -> Result<(), ParamError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(ParamError::BadSetting { what, value, expected: "a finite number > 0" })
    }
}

fn check_theta_len(
    theta: &[f64],
    expected: usize,
    names: impl Fn() -> Vec<String>,
) -> Result<(), ParamError> {
    if theta.len() == expected {
        Ok(())
    } else {
        Err(ParamError::ThetaLength { got: theta.len(), expected, names: names().join(", ") })
    }
}

/// A primitive with its amplitude: what a crossing scan evaluates.
#[derive(Clone, Copy)]
struct Scaled<'a> {
    primitive: &'a Primitive,
    lambda: f64,
    amplitude: &'a Amplitude,
}

/// The first crossing of the scaled primitive over the phase `z(0..len)`,
/// with the same result as [`crate::crossing::first_crossing`] of the full
/// trajectory: the crossing joint is evaluated only where `screen` cannot
/// tell which side of `position` it is on, and every joint only at the two
/// samples the velocity needs (with the arithmetic of [`Primitive::trajectory_with`]).
fn crossing_on_phase(
    scaled: Scaled,
    screen: &Screen,
    (z, len): (impl Fn(usize) -> f64, usize),
    dt: f64,
    joint: usize,
    position: f64,
) -> Result<Option<Crossing>, ParamError> {
    let Scaled { primitive, lambda, amplitude } = scaled;
    check_target(joint, primitive.joints(), position)?;
    if !lambda.is_finite() {
        return Err(PrimitiveError::BadAmplitude(lambda).into());
    }
    // The screen tabulates the paper's form at amplitude 1.
    let l = amplitude.of(joint, lambda);
    let level = screen.level(joint, l, amplitude.paper_position(joint, l, position));
    let exact = |t: usize| primitive.joint_position(z(t), lambda, amplitude, joint);
    Ok(first_crossing_index(&level, (&z, len), exact, position).map(|t| {
        let velocity = velocity_between(scaled, z(t), z(t + 1), dt);
        Crossing { index: t, time: t as f64 * dt, velocity }
    }))
}

/// The first `t` at which the exact positions `exact(t)`, `exact(t + 1)`
/// cross `position`, evaluating them only where `level` cannot certify
/// both samples strictly on the same side.
fn first_crossing_index(
    level: &Level,
    (z, len): (&impl Fn(usize) -> f64, usize),
    exact: impl Fn(usize) -> f64,
    position: f64,
) -> Option<usize> {
    let mut previous = level.side(z(0));
    // The exact position of sample `t` when the last step needed it.
    let mut previous_exact = None;
    let mut t = 0;
    while t + 1 < len {
        if let Some(run) = level.run(z(t)) {
            // Samples in a run of blocks certified on one side (sample `t`
            // among them) cannot cross one another: on to the last of them.
            previous = run.side;
            while t + 1 < len && run.contains(z(t + 1)) {
                t += 1;
                previous_exact = None;
            }
            if t + 1 == len {
                return None;
            }
        }
        let next = level.side(z(t + 1));
        // Two samples certified strictly on the same side cannot cross.
        if previous == Side::Unknown || previous != next {
            let a = previous_exact.unwrap_or_else(|| exact(t));
            let b = exact(t + 1);
            if crosses(a, b, position) {
                return Some(t);
            }
            previous_exact = Some(b);
        } else {
            previous_exact = None;
        }
        previous = next;
        t += 1;
    }
    None
}

/// `(q(z_b) - q(z_a)) / dt` for every joint.
fn velocity_between(scaled: Scaled, z_a: f64, z_b: f64, dt: f64) -> DVector<f64> {
    let Scaled { primitive, lambda, amplitude } = scaled;
    let d = primitive.joints();
    let mut a = DVector::zeros(d);
    let mut b = DVector::zeros(d);
    primitive.position_into(z_a, lambda, amplitude, a.as_mut_slice());
    primitive.position_into(z_b, lambda, amplitude, b.as_mut_slice());
    a.iter_mut().zip(&b).for_each(|(a, b)| *a = (b - *a) / dt);
    a
}
