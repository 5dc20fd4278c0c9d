//! Reward-weighted regression with an ask/tell interface (eqs. 9-11, docs/method.md §2.7).
//!
//! ```
//! use phasemp_core::rwr::RwrSettings;
//! // Maximize exp(-10 |x - 3|) over one parameter (the shape of eq. 7).
//! let settings = RwrSettings::new(vec![0.0], vec![4.0], 20, 7);
//! let mut rwr = settings.check().unwrap();
//! for _ in 0..30 {
//!     let samples = rwr.ask().unwrap();
//!     let rewards: Vec<f64> =
//!         samples.row_iter().map(|th| (-10.0 * (th[0] - 3.0).abs()).exp()).collect();
//!     rwr.tell(&rewards, None).unwrap();
//! }
//! assert!((rwr.mean()[0] - 3.0).abs() < 0.1);
//! ```

use crate::limits::LimitError;
use crate::search::{Search, Told, Variances, bad, check_len};
use nalgebra::{DMatrix, DVector};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Errors from configuring or driving the optimizer.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum RwrError {
    /// Settings with mismatched lengths.
    #[error("{what} has {got} entries, expected {expected} (one per parameter)")]
    Length {
        /// Which setting.
        what: &'static str,
        /// Entries given.
        got: usize,
        /// Parameters.
        expected: usize,
    },
    /// No parameters.
    #[error("the parameter vector is empty")]
    NoParameters,
    /// Zero samples per iteration.
    #[error("samples per iteration must be at least 1, got 0")]
    NoSamples,
    /// A setting value out of range.
    #[error("{what}[{index}] is {value}, expected {expected}")]
    BadValue {
        /// Which setting.
        what: &'static str,
        /// 0-based entry.
        index: usize,
        /// The value.
        value: f64,
        /// What was expected.
        expected: &'static str,
    },
    /// `tell` before `ask`.
    #[error("tell() called without a pending ask()")]
    NotAsked,
    /// Wrong number of rewards.
    #[error("got {got} rewards for {expected} samples")]
    RewardCount {
        /// Rewards given.
        got: usize,
        /// Samples asked.
        expected: usize,
    },
    /// A reward that is negative, NaN or infinite.
    #[error("reward {index} is {value}, expected a finite number >= 0")]
    BadReward {
        /// 0-based sample (or `samples` for the mean's reward).
        index: usize,
        /// The value.
        value: f64,
    },
    /// A saved state could not be read.
    #[error("invalid optimizer state: {0}")]
    State(String),
    /// The covariance could not be made positive definite.
    #[error("covariance is not positive definite even with jitter {jitter:e}")]
    Covariance {
        /// Largest jitter tried.
        jitter: f64,
    },
    /// So many parameters or samples that the covariance or an
    /// iteration's samples would exceed [`limits::MAX_VALUES`].
    #[error(transparent)]
    TooLarge(#[from] LimitError),
}

/// Box bounds and integrality of each parameter; the projection of docs/method.md §2.7.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Bounds {
    /// Lower bounds (`-inf` allowed).
    #[serde(with = "infinity_as_text")]
    pub lower: Vec<f64>,
    /// Upper bounds (`+inf` allowed).
    #[serde(with = "infinity_as_text")]
    pub upper: Vec<f64>,
    /// Parameters rounded to an integer before clamping.
    pub integer: Vec<bool>,
}

impl Bounds {
    /// No bounds on `p` real parameters.
    pub fn unbounded(p: usize) -> Self {
        Self { lower: vec![f64::NEG_INFINITY; p], upper: vec![f64::INFINITY; p], integer: vec![false; p] }
    }

    /// Projects `theta` in place: integers rounded, then clamped into
    /// `[lower, upper]` (entries beyond the bounds' length are left alone).
    pub fn project(&self, theta: &mut [f64]) {
        let bounds = self.lower.iter().zip(&self.upper).zip(&self.integer);
        for (v, ((lo, hi), integer)) in theta.iter_mut().zip(bounds) {
            if *integer {
                *v = v.round();
            }
            *v = v.max(*lo).min(*hi);
        }
    }

    pub(crate) fn check(&self, p: usize) -> Result<(), RwrError> {
        check_len("lower", self.lower.len(), p)?;
        check_len("upper", self.upper.len(), p)?;
        check_len("integer", self.integer.len(), p)?;
        for i in 0..p {
            let (lo, hi) = (self.lower[i], self.upper[i]);
            if lo.is_nan() || lo == f64::INFINITY {
                return Err(bad("lower", i, lo, "a number or -inf"));
            }
            if hi.is_nan() || hi == f64::NEG_INFINITY || hi < lo {
                return Err(bad("upper", i, hi, "a number or +inf, >= the lower bound"));
            }
            if self.integer[i] && lo.is_finite() && hi.is_finite() && lo.ceil() > hi.floor() {
                return Err(bad("upper", i, hi, "an integer range holding at least one integer"));
            }
        }
        Ok(())
    }
}

/// Unchecked optimizer settings; [`RwrSettings::check`] turns them into an [`Rwr`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RwrSettings {
    /// Initial mean `mu_0`.
    pub mean: Vec<f64>,
    /// Diagonal of the initial covariance `Sigma_0` (variances).
    pub variance: Vec<f64>,
    /// Samples `S` per iteration.
    pub samples: usize,
    /// Seed of the sampling generator.
    pub seed: u64,
    /// Feasible set; `None` means unbounded.
    pub bounds: Option<Bounds>,
    /// Added to the covariance diagonal after each update (default 0).
    pub min_variance: f64,
}

impl RwrSettings {
    /// Settings with a diagonal initial covariance, no bounds, no minimum variance.
    pub fn new(mean: Vec<f64>, variance: Vec<f64>, samples: usize, seed: u64) -> Self {
        Self { mean, variance, samples, seed, bounds: None, min_variance: 0.0 }
    }

    /// The same settings with bounds.
    pub fn with_bounds(mut self, bounds: Bounds) -> Self {
        self.bounds = Some(bounds);
        self
    }

    /// Validates the settings and starts the optimizer.
    pub fn check(self) -> Result<Rwr, RwrError> {
        if !(self.min_variance.is_finite() && self.min_variance >= 0.0) {
            return Err(bad("min_variance", 0, self.min_variance, "a finite number >= 0"));
        }
        let search = Search::start(
            self.mean,
            self.variance,
            self.samples,
            self.seed,
            self.bounds,
            Variances::NonNegative,
        )?;
        Ok(Rwr { search, min_variance: self.min_variance })
    }
}

/// Statistics of one completed iteration (Fig. 7 and docs/method.md §2.7).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IterationStats {
    /// 0-based index of the iteration.
    pub iteration: usize,
    /// Mean of the sample rewards `R_i`.
    pub mean_reward: f64,
    /// Population standard deviation of `R_i`.
    pub std_reward: f64,
    /// Largest `R_i`.
    pub max_reward: f64,
    /// Samples whose reward was exactly 0 (no crossing, non-finite, failed).
    pub zero_rewards: usize,
    /// Reward of the (projected) policy mean that generated the samples, if evaluated.
    pub policy_mean_reward: Option<f64>,
    /// False when every reward was 0 and the policy was left unchanged.
    pub updated: bool,
    /// Jitter added to the covariance diagonal to sample this iteration.
    pub jitter: f64,
    /// Best sample reward seen so far, this iteration included.
    pub best_reward: f64,
    /// CMA-ES: the step size `sigma` after the update (RWR has none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub step_size: Option<f64>,
}

/// The best sample seen so far.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Best {
    /// Its projected parameters.
    pub theta: Vec<f64>,
    /// Its reward.
    pub reward: f64,
    /// The iteration it came from.
    pub iteration: usize,
}

/// The optimizer: a Gaussian policy `N(mu, Sigma)` updated by eqs. (10)-(11).
///
/// Its whole state, random generator included, serializes with serde, so a
/// run can stop after any `ask` or `tell` and resume bit-identically
/// ([`Rwr::to_json`] / [`Rwr::from_json`]; with serde_json directly, enable
/// its `float_roundtrip` feature, or floats may come back 1 ulp off).
/// A saved state is checked when it is read back (dimensions, finiteness),
/// so a corrupt or hand-edited checkpoint gives an error, not a panic later.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(try_from = "RwrState")]
pub struct Rwr {
    search: Search,
    min_variance: f64,
}

/// The serialized form of [`Rwr`], before its checks.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RwrState {
    mean: DVector<f64>,
    cov: DMatrix<f64>,
    samples: usize,
    seed: u64,
    bounds: Bounds,
    min_variance: f64,
    rng: ChaCha8Rng,
    iteration: usize,
    pending: Option<DMatrix<f64>>,
    pending_jitter: f64,
    history: Vec<IterationStats>,
    best: Option<Best>,
}

impl TryFrom<RwrState> for Rwr {
    type Error = RwrError;

    fn try_from(s: RwrState) -> Result<Self, RwrError> {
        let search = Search {
            mean: s.mean,
            cov: s.cov,
            samples: s.samples,
            seed: s.seed,
            bounds: s.bounds,
            rng: s.rng,
            iteration: s.iteration,
            pending: s.pending,
            pending_jitter: s.pending_jitter,
            history: s.history,
            best: s.best,
        };
        Ok(Self { search: search.checked()?, min_variance: s.min_variance })
    }
}

/// The serialized state, its history given separately (empty for [`Lean`]).
#[derive(Serialize)]
struct StateRef<'a> {
    mean: &'a DVector<f64>,
    cov: &'a DMatrix<f64>,
    samples: usize,
    seed: u64,
    bounds: &'a Bounds,
    min_variance: f64,
    rng: &'a ChaCha8Rng,
    iteration: usize,
    pending: &'a Option<DMatrix<f64>>,
    pending_jitter: f64,
    history: &'a [IterationStats],
    best: &'a Option<Best>,
}

impl Rwr {
    fn state_ref<'a>(&'a self, history: &'a [IterationStats]) -> StateRef<'a> {
        let s = &self.search;
        StateRef {
            mean: &s.mean,
            cov: &s.cov,
            samples: s.samples,
            seed: s.seed,
            bounds: &s.bounds,
            min_variance: self.min_variance,
            rng: &s.rng,
            iteration: s.iteration,
            pending: &s.pending,
            pending_jitter: s.pending_jitter,
            history,
            best: &s.best,
        }
    }
}

impl Serialize for Rwr {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        self.state_ref(&self.search.history).serialize(s)
    }
}

impl Rwr {
    /// The projected samples `theta_i` of this iteration, `S x P`.
    ///
    /// Asking again before `tell` returns the same samples, so a process that
    /// stopped between the two can resume without drawing new ones.
    pub fn ask(&mut self) -> Result<DMatrix<f64>, RwrError> {
        if let Some(pending) = &self.search.pending {
            return Ok(pending.clone());
        }
        let (factor, jitter) = cholesky_with_jitter(&self.search.cov)?;
        let mut step = DVector::zeros(self.search.mean.len());
        Ok(self.search.draw(jitter, |mean, eps, theta| {
            // `mean + L eps`, computed as the operators compute it, into buffers.
            step.gemv(1.0, &factor, eps, 0.0);
            theta.iter_mut().zip(mean.iter().zip(&step)).for_each(|(t, (m, s))| *t = m + s);
        }))
    }

    /// Updates the policy with the rewards of the pending samples and
    /// returns the iteration's statistics. `mean_reward` is the reward of
    /// [`Rwr::projected_mean`] if the caller evaluated it (it is only reported).
    ///
    /// Rewards must be finite and >= 0; on error nothing changes and the
    /// same samples stay pending. If all rewards are 0 the policy is left
    /// unchanged (reported as `updated: false`).
    pub fn tell(&mut self, rewards: &[f64], mean_reward: Option<f64>) -> Result<IterationStats, RwrError> {
        self.search.check_told(rewards, mean_reward)?;
        let samples = self.search.take_pending();
        let (weighed, total) = weighed(rewards);
        let updated = total > 0.0;
        if updated {
            self.update(&samples, &weighed, total);
        }
        let best = first_largest(rewards);
        Ok(self.search.finish(&samples, rewards, best, Told { mean_reward, updated, step_size: None }))
    }

    /// Eqs. (10) and (11), the covariance around the previous mean.
    fn update(&mut self, samples: &DMatrix<f64>, rewards: &[f64], total: f64) {
        let s = &mut self.search;
        let p = s.mean.len();
        let mut mean = DVector::zeros(p);
        let mut cov = DMatrix::zeros(p, p);
        for (i, &r) in rewards.iter().enumerate() {
            let theta = samples.row(i).transpose();
            mean.axpy(r / total, &theta, 1.0);
            let diff = theta - &s.mean;
            cov.ger(r / total, &diff, &diff, 1.0);
        }
        cov = (&cov + cov.transpose()) * 0.5;
        for i in 0..p {
            cov[(i, i)] += self.min_variance;
        }
        s.mean = mean;
        s.cov = cov;
    }

    /// The policy mean `mu`.
    pub fn mean(&self) -> &DVector<f64> {
        &self.search.mean
    }

    /// The policy mean projected onto the feasible set (what evaluating `mu` means).
    pub fn projected_mean(&self) -> Vec<f64> {
        self.search.projected_mean()
    }

    /// The policy covariance `Sigma`.
    pub fn cov(&self) -> &DMatrix<f64> {
        &self.search.cov
    }

    /// Completed iterations.
    pub fn iteration(&self) -> usize {
        self.search.iteration
    }

    /// Samples per iteration.
    pub fn samples(&self) -> usize {
        self.search.samples
    }

    /// The seed the generator started from.
    pub fn seed(&self) -> u64 {
        self.search.seed
    }

    /// The feasible set.
    pub fn bounds(&self) -> &Bounds {
        &self.search.bounds
    }

    /// Samples asked and not yet told, if any.
    pub fn pending(&self) -> Option<&DMatrix<f64>> {
        self.search.pending.as_ref()
    }

    /// Statistics of every completed iteration.
    pub fn history(&self) -> &[IterationStats] {
        &self.search.history
    }

    /// The best sample so far.
    pub fn best(&self) -> Option<&Best> {
        self.search.best.as_ref()
    }

    /// The whole state as JSON, for a checkpoint. Every number round-trips
    /// exactly, so [`Rwr::from_json`] resumes bit-identically.
    pub fn to_json(&self) -> String {
        serde_json::to_string(self).expect("the state holds only finite numbers and strings")
    }

    /// This optimizer with `history` as its per-iteration statistics, one a
    /// completed iteration: for a caller that keeps them itself and saves
    /// the rest with [`Lean`] (whose size does not grow with the iterations).
    pub fn with_history(mut self, history: Vec<IterationStats>) -> Result<Self, RwrError> {
        self.search.set_history(history)?;
        Ok(self)
    }

    /// The optimizer saved by [`Rwr::to_json`]; a corrupt or inconsistent
    /// state is an error that says what is wrong.
    pub fn from_json(json: &str) -> Result<Self, RwrError> {
        serde_json::from_str(json).map_err(|e| RwrError::State(e.to_string()))
    }
}

/// An optimizer's state without its history, serialized as [`Rwr`] is with
/// an empty one: it reads back as an [`Rwr`] to give [`Rwr::with_history`]
/// the history kept elsewhere.
pub struct Lean<'a>(pub &'a Rwr);

impl Serialize for Lean<'_> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        self.0.state_ref(&[]).serialize(s)
    }
}

/// The first of the largest rewards: the iteration's best sample.
fn first_largest(rewards: &[f64]) -> usize {
    let first = (0, &rewards[0]);
    rewards.iter().enumerate().fold(first, |acc, cur| if cur.1 > acc.1 { cur } else { acc }).0
}

/// The rewards as eqs. (10)-(11) weigh them, and their sum. The update
/// depends only on the weights `R_i / sum_j R_j`, not on the rewards'
/// scale, so finite rewards whose sum overflows (near `f64::MAX`) are
/// scaled by `2^-k`, `2^k >= S`: exact for every reward that matters (a
/// power of two scales without rounding), it keeps the sum finite and
/// gives the weights the unbounded arithmetic would. Other rewards are
/// used as they are.
fn weighed(rewards: &[f64]) -> (std::borrow::Cow<'_, [f64]>, f64) {
    let total: f64 = rewards.iter().sum();
    if total.is_finite() {
        return (rewards.into(), total);
    }
    let scale = 0.5f64.powi(rewards.len().next_power_of_two().trailing_zeros() as i32);
    let scaled: Vec<f64> = rewards.iter().map(|r| r * scale).collect();
    let total = scaled.iter().sum();
    (scaled.into(), total)
}

/// Lower Cholesky factor of `cov`, adding `jitter * I` (from 1e-12 of the
/// largest variance, growing tenfold) until it is positive definite. A
/// covariance collapsed onto one sample by eq. (11) is the common case.
fn cholesky_with_jitter(cov: &DMatrix<f64>) -> Result<(DMatrix<f64>, f64), RwrError> {
    if let Some(c) = cov.clone().cholesky() {
        return Ok((c.l(), 0.0));
    }
    let p = cov.nrows();
    let largest = cov.diagonal().amax();
    let scale = if largest > 0.0 && largest.is_finite() { largest } else { 1.0 };
    let (mut jitter, mut tried) = (1e-12 * scale, 0.0);
    while jitter <= scale {
        if let Some(c) = (cov + DMatrix::identity(p, p) * jitter).cholesky() {
            return Ok((c.l(), jitter));
        }
        tried = jitter;
        jitter *= 10.0;
    }
    Err(RwrError::Covariance { jitter: tried })
}

/// JSON has no infinities: an unbounded entry is written as the string
/// `"inf"` or `"-inf"` and read back as that infinity.
mod infinity_as_text {
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    #[derive(Serialize, Deserialize)]
    #[serde(untagged)]
    enum Item {
        Number(f64),
        Text(String),
    }

    pub fn serialize<S: Serializer>(v: &[f64], s: S) -> Result<S::Ok, S::Error> {
        let items: Vec<Item> = v
            .iter()
            .map(|&x| match x {
                f64::INFINITY => Item::Text("inf".into()),
                f64::NEG_INFINITY => Item::Text("-inf".into()),
                x => Item::Number(x),
            })
            .collect();
        items.serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
        Vec::<Item>::deserialize(d)?
            .into_iter()
            .map(|item| match item {
                Item::Number(x) => Ok(x),
                Item::Text(t) if t == "inf" => Ok(f64::INFINITY),
                Item::Text(t) if t == "-inf" => Ok(f64::NEG_INFINITY),
                Item::Text(t) => Err(serde::de::Error::custom(format!(
                    "expected a number, \"inf\" or \"-inf\", got \"{t}\""
                ))),
            })
            .collect()
    }
}
