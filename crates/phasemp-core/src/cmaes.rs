//! CMA-ES with an ask/tell interface, beside RWR (docs/method.md §4.3).
//!
//! The standard `(mu/mu_w, lambda)`-CMA-ES of N. Hansen, *The CMA Evolution
//! Strategy: A Tutorial* (2016): positive recombination weights over the
//! best half of the population, cumulative step-size adaptation, and the
//! rank-one and rank-`mu` covariance updates. It maximizes the reward: the
//! samples are ranked by reward, highest first. Sampling, projection onto
//! the bounds, the best sample, the statistics and the serialized state
//! (random generator included) work as in [`crate::rwr`], so the driver,
//! a run's checkpoint and Python take either through
//! [`crate::optimizer::Optimizer`].
//!
//! Written here rather than taken from the `cmaes` crate: that crate runs
//! the objective itself (`CMAES::run`, `next`) instead of handing out the
//! samples (ask/tell, needed for a robot that runs them), and its state,
//! random generator included, cannot be saved and restored, so a run could
//! neither be checkpointed nor resumed bit for bit.
//!
//! ```
//! use phasemp_core::cmaes::CmaesSettings;
//! // Maximize exp(-|x - (3, -1)|^2) from (0, 0).
//! let mut es = CmaesSettings::new(vec![0.0, 0.0], vec![1.0, 1.0], 10, 7).check().unwrap();
//! for _ in 0..60 {
//!     let samples = es.ask().unwrap();
//!     let rewards: Vec<f64> = samples
//!         .row_iter()
//!         .map(|x| (-((x[0] - 3.0).powi(2) + (x[1] + 1.0).powi(2))).exp())
//!         .collect();
//!     es.tell(&rewards, None).unwrap();
//! }
//! assert!((es.mean()[0] - 3.0).abs() < 1e-3 && (es.mean()[1] + 1.0).abs() < 1e-3);
//! ```

use crate::rwr::{Best, Bounds, IterationStats, RwrError};
use nalgebra::{DMatrix, DVector, SymmetricEigen};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Errors from configuring or driving CMA-ES.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum CmaesError {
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
    /// Fewer than two samples per iteration (the best half must hold one).
    #[error("samples per iteration must be at least 2 for CMA-ES, got {0}")]
    TooFewSamples(usize),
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
    /// Bad bounds, or a reward or call out of turn: the same rules as RWR's.
    #[error(transparent)]
    Rwr(#[from] RwrError),
    /// A saved state could not be read.
    #[error("invalid optimizer state: {0}")]
    State(String),
    /// The covariance matrix lost its positive eigenvalues or finiteness.
    #[error("the covariance matrix is not usable (largest eigenvalue {largest:e})")]
    Covariance {
        /// Its largest eigenvalue.
        largest: f64,
    },
}

/// Unchecked CMA-ES settings; [`CmaesSettings::check`] turns them into a [`Cmaes`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CmaesSettings {
    /// Initial mean `m_0`.
    pub mean: Vec<f64>,
    /// Diagonal of the initial covariance matrix `C_0` (variances, > 0).
    pub variance: Vec<f64>,
    /// Population size `lambda`, the samples per iteration (>= 2).
    pub samples: usize,
    /// Seed of the sampling generator.
    pub seed: u64,
    /// Feasible set; `None` means unbounded.
    pub bounds: Option<Bounds>,
    /// Initial step size `sigma_0` (default 1): the first samples are drawn
    /// from `N(m_0, sigma_0^2 C_0)`, so at 1 they explore as RWR's first
    /// iteration does with the same variances.
    pub sigma: f64,
}

impl CmaesSettings {
    /// Settings with a diagonal initial covariance, no bounds, `sigma_0 = 1`.
    pub fn new(mean: Vec<f64>, variance: Vec<f64>, samples: usize, seed: u64) -> Self {
        Self { mean, variance, samples, seed, bounds: None, sigma: 1.0 }
    }

    /// The same settings with bounds.
    pub fn with_bounds(mut self, bounds: Bounds) -> Self {
        self.bounds = Some(bounds);
        self
    }

    /// Validates the settings and starts the optimizer.
    pub fn check(self) -> Result<Cmaes, CmaesError> {
        let p = self.mean.len();
        check_shape(p, self.samples)?;
        check_len("variance", self.variance.len(), p)?;
        check_all_finite("mean", &self.mean)?;
        for (i, &v) in self.variance.iter().enumerate() {
            if !(v.is_finite() && v > 0.0) {
                return Err(bad("variance", i, v, "a finite number > 0"));
            }
        }
        if !(self.sigma.is_finite() && self.sigma > 0.0) {
            return Err(bad("sigma", 0, self.sigma, "a finite number > 0"));
        }
        let bounds = self.bounds.clone().unwrap_or_else(|| Bounds::unbounded(p));
        bounds.check(p)?;
        Ok(Cmaes {
            mean: DVector::from_vec(self.mean),
            sigma: self.sigma,
            cov: DMatrix::from_diagonal(&DVector::from_vec(self.variance)),
            path_sigma: DVector::zeros(p),
            path_c: DVector::zeros(p),
            samples: self.samples,
            seed: self.seed,
            bounds,
            rng: ChaCha8Rng::seed_from_u64(self.seed),
            iteration: 0,
            pending: None,
            pending_floor: 0.0,
            history: Vec::new(),
            best: None,
        })
    }
}

/// The strategy parameters of Hansen's tutorial (its Table 1, positive
/// weights only) for `n` parameters and population `lambda`. They follow
/// from the two sizes alone, so a saved state does not hold them.
#[derive(Debug, Clone, PartialEq)]
pub struct Parameters {
    /// Parents `mu = floor(lambda / 2)`.
    pub mu: usize,
    /// Recombination weights `w_i`, `i = 1..mu`, proportional to
    /// `ln((lambda + 1) / 2) - ln i`, summing to 1.
    pub weights: Vec<f64>,
    /// Variance-effective selection mass `mu_eff = 1 / sum w_i^2`.
    pub mu_eff: f64,
    /// Cumulation constant of the step-size path, `(mu_eff + 2) / (n + mu_eff + 5)`.
    pub c_sigma: f64,
    /// Step-size damping, `1 + 2 max(0, sqrt((mu_eff - 1) / (n + 1)) - 1) + c_sigma`.
    pub d_sigma: f64,
    /// Cumulation constant of the covariance path, `(4 + mu_eff / n) / (n + 4 + 2 mu_eff / n)`.
    pub c_c: f64,
    /// Rank-one learning rate, `2 / ((n + 1.3)^2 + mu_eff)`.
    pub c_1: f64,
    /// Rank-`mu` learning rate, `min(1 - c_1, 2 (mu_eff - 2 + 1/mu_eff) / ((n + 2)^2 + mu_eff))`.
    pub c_mu: f64,
    /// `E||N(0, I)|| ~ sqrt(n) (1 - 1/(4n) + 1/(21 n^2))`.
    pub chi_n: f64,
}

impl Parameters {
    /// The defaults for `n >= 1` parameters and `lambda >= 2` samples.
    pub fn new(n: usize, lambda: usize) -> Self {
        let mu = lambda / 2;
        let raw: Vec<f64> = (1..=mu).map(|i| ((lambda as f64 + 1.0) / 2.0).ln() - (i as f64).ln()).collect();
        let total: f64 = raw.iter().sum();
        let weights: Vec<f64> = raw.iter().map(|w| w / total).collect();
        let mu_eff = 1.0 / weights.iter().map(|w| w * w).sum::<f64>();
        let n = n as f64;
        let c_sigma = (mu_eff + 2.0) / (n + mu_eff + 5.0);
        let d_sigma = 1.0 + 2.0 * (((mu_eff - 1.0) / (n + 1.0)).sqrt() - 1.0).max(0.0) + c_sigma;
        let c_c = (4.0 + mu_eff / n) / (n + 4.0 + 2.0 * mu_eff / n);
        let alpha_cov = 2.0;
        let c_1 = alpha_cov / ((n + 1.3).powi(2) + mu_eff);
        let c_mu = (1.0 - c_1)
            .min(alpha_cov * (mu_eff - 2.0 + 1.0 / mu_eff) / ((n + 2.0).powi(2) + alpha_cov * mu_eff / 2.0));
        let chi_n = n.sqrt() * (1.0 - 1.0 / (4.0 * n) + 1.0 / (21.0 * n * n));
        Self { mu, weights, mu_eff, c_sigma, d_sigma, c_c, c_1, c_mu, chi_n }
    }
}

/// CMA-ES: samples from `N(m, sigma^2 C)`, updated from the ranks of their rewards.
///
/// Its whole state, random generator included, serializes with serde and
/// is checked when read back ([`Cmaes::to_json`] / [`Cmaes::from_json`]).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(try_from = "CmaesState")]
pub struct Cmaes {
    mean: DVector<f64>,
    sigma: f64,
    cov: DMatrix<f64>,
    path_sigma: DVector<f64>,
    path_c: DVector<f64>,
    samples: usize,
    seed: u64,
    bounds: Bounds,
    rng: ChaCha8Rng,
    iteration: usize,
    pending: Option<DMatrix<f64>>,
    pending_floor: f64,
    history: Vec<IterationStats>,
    best: Option<Best>,
}

/// The serialized form of [`Cmaes`], before its checks.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct CmaesState {
    mean: DVector<f64>,
    sigma: f64,
    cov: DMatrix<f64>,
    path_sigma: DVector<f64>,
    path_c: DVector<f64>,
    samples: usize,
    seed: u64,
    bounds: Bounds,
    rng: ChaCha8Rng,
    iteration: usize,
    pending: Option<DMatrix<f64>>,
    pending_floor: f64,
    history: Vec<IterationStats>,
    best: Option<Best>,
}

impl TryFrom<CmaesState> for Cmaes {
    type Error = CmaesError;

    fn try_from(s: CmaesState) -> Result<Self, CmaesError> {
        let p = s.mean.len();
        check_shape(p, s.samples)?;
        check_len("covariance rows", s.cov.nrows(), p)?;
        check_len("covariance columns", s.cov.ncols(), p)?;
        check_len("step-size path", s.path_sigma.len(), p)?;
        check_len("covariance path", s.path_c.len(), p)?;
        s.bounds.check(p)?;
        for (what, values) in [
            ("mean", s.mean.as_slice()),
            ("covariance", s.cov.as_slice()),
            ("step-size path", s.path_sigma.as_slice()),
            ("covariance path", s.path_c.as_slice()),
        ] {
            check_all_finite(what, values)?;
        }
        if !(s.sigma.is_finite() && s.sigma > 0.0) {
            return Err(bad("sigma", 0, s.sigma, "a finite number > 0"));
        }
        if let Some(pending) = &s.pending {
            check_len("pending sample rows", pending.nrows(), s.samples)?;
            check_len("pending sample columns", pending.ncols(), p)?;
            check_all_finite("pending samples", pending.as_slice())?;
        }
        if let Some(best) = &s.best {
            check_len("best theta", best.theta.len(), p)?;
        }
        Ok(Self {
            mean: s.mean,
            sigma: s.sigma,
            cov: s.cov,
            path_sigma: s.path_sigma,
            path_c: s.path_c,
            samples: s.samples,
            seed: s.seed,
            bounds: s.bounds,
            rng: s.rng,
            iteration: s.iteration,
            pending: s.pending,
            pending_floor: s.pending_floor,
            history: s.history,
            best: s.best,
        })
    }
}

/// The serialized state, its history given separately (empty for [`Lean`]).
#[derive(Serialize)]
struct StateRef<'a> {
    mean: &'a DVector<f64>,
    sigma: f64,
    cov: &'a DMatrix<f64>,
    path_sigma: &'a DVector<f64>,
    path_c: &'a DVector<f64>,
    samples: usize,
    seed: u64,
    bounds: &'a Bounds,
    rng: &'a ChaCha8Rng,
    iteration: usize,
    pending: &'a Option<DMatrix<f64>>,
    pending_floor: f64,
    history: &'a [IterationStats],
    best: &'a Option<Best>,
}

impl Cmaes {
    fn state_ref<'a>(&'a self, history: &'a [IterationStats]) -> StateRef<'a> {
        StateRef {
            mean: &self.mean,
            sigma: self.sigma,
            cov: &self.cov,
            path_sigma: &self.path_sigma,
            path_c: &self.path_c,
            samples: self.samples,
            seed: self.seed,
            bounds: &self.bounds,
            rng: &self.rng,
            iteration: self.iteration,
            pending: &self.pending,
            pending_floor: self.pending_floor,
            history,
            best: &self.best,
        }
    }
}

impl Serialize for Cmaes {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        self.state_ref(&self.history).serialize(s)
    }
}

/// A CMA-ES state without its history, serialized as [`Cmaes`] is with an
/// empty one (a run's checkpoint keeps the history in its records).
pub struct Lean<'a>(pub &'a Cmaes);

impl Serialize for Lean<'_> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        self.0.state_ref(&[]).serialize(s)
    }
}

/// The eigen-decomposition `C = B diag(d) B^T` that samples and whitens,
/// with every eigenvalue raised to at least `floor`.
struct Eigen {
    vectors: DMatrix<f64>,
    values: DVector<f64>,
    floor: f64,
}

/// Smallest eigenvalue kept, relative to the largest: beyond this
/// condition number the matrix is taken to have lost a direction, and that
/// direction keeps a little variance instead of none (a zero eigenvalue
/// would make `C^{-1/2}` infinite).
const CONDITION_LIMIT: f64 = 1e14;

impl Eigen {
    fn of(cov: &DMatrix<f64>) -> Result<Self, CmaesError> {
        let e = SymmetricEigen::new(cov.clone());
        let largest = e.eigenvalues.max();
        if !(largest.is_finite() && largest > 0.0) || e.eigenvectors.iter().any(|v| !v.is_finite()) {
            return Err(CmaesError::Covariance { largest });
        }
        let least = largest / CONDITION_LIMIT;
        let floor = if e.eigenvalues.min() < least { least } else { 0.0 };
        let values = e.eigenvalues.map(|d| d.max(least));
        Ok(Self { vectors: e.eigenvectors, values, floor })
    }

    /// `B diag(sqrt(d)) z`: a standard normal `z` with covariance `C`.
    fn colour(&self, z: &DVector<f64>) -> DVector<f64> {
        &self.vectors * z.component_mul(&self.values.map(f64::sqrt))
    }

    /// `C^{-1/2} y = B diag(1/sqrt(d)) B^T y`.
    fn whiten(&self, y: &DVector<f64>) -> DVector<f64> {
        let scaled = (self.vectors.transpose() * y).component_div(&self.values.map(f64::sqrt));
        &self.vectors * scaled
    }
}

impl Cmaes {
    /// The projected samples of this iteration, `lambda x P`:
    /// `theta_k = project(m + sigma B diag(sqrt(d)) z_k)`, `z_k` standard normal.
    ///
    /// Asking again before `tell` returns the same samples.
    pub fn ask(&mut self) -> Result<DMatrix<f64>, CmaesError> {
        if let Some(pending) = &self.pending {
            return Ok(pending.clone());
        }
        let eigen = Eigen::of(&self.cov)?;
        let p = self.mean.len();
        let mut samples = DMatrix::zeros(self.samples, p);
        let mut z = DVector::zeros(p);
        for k in 0..self.samples {
            z.iter_mut().for_each(|e| *e = StandardNormal.sample(&mut self.rng));
            let x = &self.mean + eigen.colour(&z) * self.sigma;
            let mut theta: Vec<f64> = x.iter().copied().collect();
            self.bounds.project(&mut theta);
            samples.row_mut(k).copy_from_slice(&theta);
        }
        self.pending = Some(samples.clone());
        self.pending_floor = eigen.floor;
        Ok(samples)
    }

    /// Updates mean, paths, covariance and step size from the rewards of the
    /// pending samples (higher is better) and returns the iteration's
    /// statistics, `step_size` the new `sigma`.
    ///
    /// Rewards must be finite and >= 0; on error nothing changes and the
    /// same samples stay pending. If all rewards are 0 nothing can be
    /// ranked and the state is left unchanged (`updated: false`), as RWR does.
    pub fn tell(&mut self, rewards: &[f64], mean_reward: Option<f64>) -> Result<IterationStats, CmaesError> {
        let samples = self.pending.as_ref().ok_or(RwrError::NotAsked)?;
        if rewards.len() != samples.nrows() {
            return Err(RwrError::RewardCount { got: rewards.len(), expected: samples.nrows() }.into());
        }
        check_rewards(rewards, mean_reward)?;
        let eigen = Eigen::of(&self.cov)?;
        let samples = self.pending.take().expect("checked above");
        let updated = rewards.iter().any(|r| *r > 0.0);
        if updated {
            self.update(&samples, rewards, &eigen);
        }
        self.record_best(&samples, rewards);
        let stats = self.stats(rewards, mean_reward, updated);
        self.history.push(stats.clone());
        self.iteration += 1;
        Ok(stats)
    }

    /// One generation of the tutorial's update, with the projected samples'
    /// steps `y_i = (theta_i:lambda - m) / sigma` of the best `mu`.
    fn update(&mut self, samples: &DMatrix<f64>, rewards: &[f64], eigen: &Eigen) {
        let n = self.mean.len();
        let par = Parameters::new(n, self.samples);
        let steps: Vec<DVector<f64>> = ranking(rewards)
            .into_iter()
            .take(par.mu)
            .map(|i| (samples.row(i).transpose() - &self.mean) / self.sigma)
            .collect();
        let mut step = DVector::zeros(n);
        for (w, y) in par.weights.iter().zip(&steps) {
            step.axpy(*w, y, 1.0);
        }
        // c_m = 1: the new mean is the weighted mean of feasible samples,
        // so it stays inside the (convex) box.
        self.mean += &step * self.sigma;
        let cs = par.c_sigma;
        self.path_sigma =
            &self.path_sigma * (1.0 - cs) + eigen.whiten(&step) * (cs * (2.0 - cs) * par.mu_eff).sqrt();
        let h_sigma = self.h_sigma(&par);
        let cc = par.c_c;
        self.path_c = &self.path_c * (1.0 - cc) + &step * (h_sigma * (cc * (2.0 - cc) * par.mu_eff).sqrt());
        let delta = (1.0 - h_sigma) * cc * (2.0 - cc);
        let mut cov = &self.cov * (1.0 + par.c_1 * delta - par.c_1 - par.c_mu);
        cov.ger(par.c_1, &self.path_c, &self.path_c, 1.0);
        for (w, y) in par.weights.iter().zip(&steps) {
            cov.ger(par.c_mu * w, y, y, 1.0);
        }
        self.cov = (&cov + cov.transpose()) * 0.5;
        self.sigma *= ((cs / par.d_sigma) * (self.path_sigma.norm() / par.chi_n - 1.0)).exp();
    }

    /// 1 while the step-size path is not too long for its age (the
    /// tutorial's `h_sigma`), else 0: stalls the rank-one path while the
    /// step size grows fast.
    fn h_sigma(&self, par: &Parameters) -> f64 {
        let n = self.mean.len() as f64;
        let age = 2.0 * (self.iteration as f64 + 1.0);
        let norm = self.path_sigma.norm() / (1.0 - (1.0 - par.c_sigma).powf(age)).sqrt();
        if norm < (1.4 + 2.0 / (n + 1.0)) * par.chi_n { 1.0 } else { 0.0 }
    }

    fn record_best(&mut self, samples: &DMatrix<f64>, rewards: &[f64]) {
        let i = ranking(rewards)[0];
        if self.best.as_ref().is_none_or(|b| rewards[i] > b.reward) {
            let theta = samples.row(i).iter().copied().collect();
            self.best = Some(Best { theta, reward: rewards[i], iteration: self.iteration });
        }
    }

    fn stats(&self, rewards: &[f64], policy_mean_reward: Option<f64>, updated: bool) -> IterationStats {
        let (mean, std) = crate::rwr::mean_and_std(rewards);
        IterationStats {
            iteration: self.iteration,
            mean_reward: mean,
            std_reward: std,
            max_reward: rewards.iter().copied().fold(0.0, f64::max),
            zero_rewards: rewards.iter().filter(|r| **r == 0.0).count(),
            policy_mean_reward,
            updated,
            jitter: self.pending_floor,
            best_reward: self.best.as_ref().map_or(0.0, |b| b.reward),
            step_size: Some(self.sigma),
        }
    }

    /// The mean `m`.
    pub fn mean(&self) -> &DVector<f64> {
        &self.mean
    }

    /// The mean projected onto the feasible set (what evaluating `m` means).
    pub fn projected_mean(&self) -> Vec<f64> {
        let mut theta: Vec<f64> = self.mean.iter().copied().collect();
        self.bounds.project(&mut theta);
        theta
    }

    /// The step size `sigma`.
    pub fn sigma(&self) -> f64 {
        self.sigma
    }

    /// The covariance matrix `C` (the samples' covariance is `sigma^2 C`).
    pub fn cov(&self) -> &DMatrix<f64> {
        &self.cov
    }

    /// The evolution paths `(p_sigma, p_c)`.
    pub fn paths(&self) -> (&DVector<f64>, &DVector<f64>) {
        (&self.path_sigma, &self.path_c)
    }

    /// Completed iterations.
    pub fn iteration(&self) -> usize {
        self.iteration
    }

    /// Samples per iteration, `lambda`.
    pub fn samples(&self) -> usize {
        self.samples
    }

    /// The seed the generator started from.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// The feasible set.
    pub fn bounds(&self) -> &Bounds {
        &self.bounds
    }

    /// Samples asked and not yet told, if any.
    pub fn pending(&self) -> Option<&DMatrix<f64>> {
        self.pending.as_ref()
    }

    /// Statistics of every completed iteration.
    pub fn history(&self) -> &[IterationStats] {
        &self.history
    }

    /// The best sample so far.
    pub fn best(&self) -> Option<&Best> {
        self.best.as_ref()
    }

    /// This optimizer with `history` as its per-iteration statistics, one a
    /// completed iteration (read back from a [`Lean`] state).
    pub fn with_history(mut self, history: Vec<IterationStats>) -> Result<Self, CmaesError> {
        check_len("history", history.len(), self.iteration)?;
        self.history = history;
        Ok(self)
    }

    /// The whole state as JSON; every number round-trips exactly.
    pub fn to_json(&self) -> String {
        serde_json::to_string(self).expect("the state holds only finite numbers and strings")
    }

    /// The optimizer saved by [`Cmaes::to_json`]; a corrupt or inconsistent
    /// state is an error that says what is wrong.
    pub fn from_json(json: &str) -> Result<Self, CmaesError> {
        serde_json::from_str(json).map_err(|e| CmaesError::State(e.to_string()))
    }
}

/// Sample indices by reward, highest first; equal rewards keep their
/// sample order, so the ranking is deterministic.
fn ranking(rewards: &[f64]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..rewards.len()).collect();
    order.sort_by(|&a, &b| rewards[b].total_cmp(&rewards[a]));
    order
}

fn check_rewards(rewards: &[f64], mean_reward: Option<f64>) -> Result<(), RwrError> {
    let all = rewards.iter().copied().chain(mean_reward);
    match all.enumerate().find(|(_, r)| !(r.is_finite() && *r >= 0.0)) {
        Some((index, value)) => Err(RwrError::BadReward { index, value }),
        None => Ok(()),
    }
}

fn check_shape(p: usize, samples: usize) -> Result<(), CmaesError> {
    if p == 0 {
        return Err(CmaesError::NoParameters);
    }
    if samples < 2 {
        return Err(CmaesError::TooFewSamples(samples));
    }
    crate::rwr::check_size(p, samples).map_err(RwrError::from)?;
    Ok(())
}

fn check_all_finite(what: &'static str, values: &[f64]) -> Result<(), CmaesError> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(bad(what, index, values[index], "a finite number")),
        None => Ok(()),
    }
}

fn check_len(what: &'static str, got: usize, expected: usize) -> Result<(), CmaesError> {
    if got == expected { Ok(()) } else { Err(CmaesError::Length { what, got, expected }) }
}

fn bad(what: &'static str, index: usize, value: f64, expected: &'static str) -> CmaesError {
    CmaesError::BadValue { what, index, value, expected }
}
