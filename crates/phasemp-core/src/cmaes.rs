//! CMA-ES with an ask/tell interface, beside RWR (docs/method.md §4.3).
//!
//! The standard `(mu/mu_w, lambda)`-CMA-ES of N. Hansen, *The CMA Evolution
//! Strategy: A Tutorial* (2016): positive recombination weights over the
//! best half of the population, cumulative step-size adaptation, and the
//! rank-one and rank-`mu` covariance updates. It maximizes the reward: the
//! samples are ranked by reward, highest first. Sampling from the
//! generator held in the state, projection onto the bounds, the pending
//! samples, the best sample, the statistics and the checks of settings and
//! saved states are RWR's, shared with [`crate::rwr`]; the update, the step
//! size and the paths are this module's, so the driver, a run's checkpoint
//! and Python take either through [`crate::optimizer::Optimizer`].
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
use crate::search::{Search, Told, Variances, bad, check_all_finite, check_len};
use nalgebra::{DMatrix, DVector, SymmetricEigen};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Errors from configuring or driving CMA-ES.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum CmaesError {
    /// Fewer than two samples per iteration (the best half must hold one).
    #[error("samples per iteration must be at least 2 for CMA-ES, got {0}")]
    TooFewSamples(usize),
    /// Settings, a saved state, bounds, or a reward or call out of turn
    /// that break the rules RWR's do.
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
        check_samples(self.samples)?;
        check_sigma(self.sigma)?;
        let p = self.mean.len();
        let search = Search::start(
            self.mean,
            self.variance,
            self.samples,
            self.seed,
            self.bounds,
            Variances::Positive,
        )?;
        Ok(Cmaes { search, sigma: self.sigma, path_sigma: DVector::zeros(p), path_c: DVector::zeros(p) })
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
    search: Search,
    sigma: f64,
    path_sigma: DVector<f64>,
    path_c: DVector<f64>,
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
        check_samples(s.samples)?;
        let search = Search {
            mean: s.mean,
            cov: s.cov,
            samples: s.samples,
            seed: s.seed,
            bounds: s.bounds,
            rng: s.rng,
            iteration: s.iteration,
            pending: s.pending,
            pending_jitter: s.pending_floor,
            history: s.history,
            best: s.best,
        }
        .checked()?;
        let p = search.mean.len();
        check_len("step-size path", s.path_sigma.len(), p)?;
        check_len("covariance path", s.path_c.len(), p)?;
        check_all_finite("step-size path", s.path_sigma.as_slice())?;
        check_all_finite("covariance path", s.path_c.as_slice())?;
        check_sigma(s.sigma)?;
        Ok(Self { search, sigma: s.sigma, path_sigma: s.path_sigma, path_c: s.path_c })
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
        let s = &self.search;
        StateRef {
            mean: &s.mean,
            sigma: self.sigma,
            cov: &s.cov,
            path_sigma: &self.path_sigma,
            path_c: &self.path_c,
            samples: s.samples,
            seed: s.seed,
            bounds: &s.bounds,
            rng: &s.rng,
            iteration: s.iteration,
            pending: &s.pending,
            pending_floor: s.pending_jitter,
            history,
            best: &s.best,
        }
    }
}

impl Serialize for Cmaes {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        self.state_ref(&self.search.history).serialize(s)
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
        if let Some(pending) = &self.search.pending {
            return Ok(pending.clone());
        }
        let eigen = Eigen::of(&self.search.cov)?;
        let sigma = self.sigma;
        Ok(self.search.draw(eigen.floor, |mean, z, theta| {
            let x = mean + eigen.colour(z) * sigma;
            theta.copy_from_slice(x.as_slice());
        }))
    }

    /// Updates mean, paths, covariance and step size from the rewards of the
    /// pending samples (higher is better) and returns the iteration's
    /// statistics, `step_size` the new `sigma`.
    ///
    /// Rewards must be finite and >= 0; on error nothing changes and the
    /// same samples stay pending. If all rewards are 0 nothing can be
    /// ranked and the state is left unchanged (`updated: false`), as RWR does.
    pub fn tell(&mut self, rewards: &[f64], mean_reward: Option<f64>) -> Result<IterationStats, CmaesError> {
        self.search.check_told(rewards, mean_reward)?;
        let eigen = Eigen::of(&self.search.cov)?;
        let samples = self.search.take_pending();
        let updated = rewards.iter().any(|r| *r > 0.0);
        if updated {
            self.update(&samples, rewards, &eigen);
        }
        let best = ranking(rewards)[0];
        let told = Told { mean_reward, updated, step_size: Some(self.sigma) };
        Ok(self.search.finish(&samples, rewards, best, told))
    }

    /// One generation of the tutorial's update, with the projected samples'
    /// steps `y_i = (theta_i:lambda - m) / sigma` of the best `mu`.
    fn update(&mut self, samples: &DMatrix<f64>, rewards: &[f64], eigen: &Eigen) {
        let n = self.search.mean.len();
        let par = Parameters::new(n, self.search.samples);
        let steps: Vec<DVector<f64>> = ranking(rewards)
            .into_iter()
            .take(par.mu)
            .map(|i| (samples.row(i).transpose() - &self.search.mean) / self.sigma)
            .collect();
        let mut step = DVector::zeros(n);
        for (w, y) in par.weights.iter().zip(&steps) {
            step.axpy(*w, y, 1.0);
        }
        // c_m = 1: the new mean is the weighted mean of feasible samples,
        // so it stays inside the (convex) box.
        self.search.mean += &step * self.sigma;
        let cs = par.c_sigma;
        self.path_sigma =
            &self.path_sigma * (1.0 - cs) + eigen.whiten(&step) * (cs * (2.0 - cs) * par.mu_eff).sqrt();
        let h_sigma = self.h_sigma(&par);
        let cc = par.c_c;
        self.path_c = &self.path_c * (1.0 - cc) + &step * (h_sigma * (cc * (2.0 - cc) * par.mu_eff).sqrt());
        let delta = (1.0 - h_sigma) * cc * (2.0 - cc);
        let mut cov = &self.search.cov * (1.0 + par.c_1 * delta - par.c_1 - par.c_mu);
        cov.ger(par.c_1, &self.path_c, &self.path_c, 1.0);
        for (w, y) in par.weights.iter().zip(&steps) {
            cov.ger(par.c_mu * w, y, y, 1.0);
        }
        self.search.cov = (&cov + cov.transpose()) * 0.5;
        self.sigma *= ((cs / par.d_sigma) * (self.path_sigma.norm() / par.chi_n - 1.0)).exp();
    }

    /// 1 while the step-size path is not too long for its age (the
    /// tutorial's `h_sigma`), else 0: stalls the rank-one path while the
    /// step size grows fast.
    fn h_sigma(&self, par: &Parameters) -> f64 {
        let n = self.search.mean.len() as f64;
        let age = 2.0 * (self.search.iteration as f64 + 1.0);
        let norm = self.path_sigma.norm() / (1.0 - (1.0 - par.c_sigma).powf(age)).sqrt();
        if norm < (1.4 + 2.0 / (n + 1.0)) * par.chi_n { 1.0 } else { 0.0 }
    }

    /// The mean `m`.
    pub fn mean(&self) -> &DVector<f64> {
        &self.search.mean
    }

    /// The mean projected onto the feasible set (what evaluating `m` means).
    pub fn projected_mean(&self) -> Vec<f64> {
        self.search.projected_mean()
    }

    /// The step size `sigma`.
    pub fn sigma(&self) -> f64 {
        self.sigma
    }

    /// The covariance matrix `C` (the samples' covariance is `sigma^2 C`).
    pub fn cov(&self) -> &DMatrix<f64> {
        &self.search.cov
    }

    /// The evolution paths `(p_sigma, p_c)`.
    pub fn paths(&self) -> (&DVector<f64>, &DVector<f64>) {
        (&self.path_sigma, &self.path_c)
    }

    /// Completed iterations.
    pub fn iteration(&self) -> usize {
        self.search.iteration
    }

    /// Samples per iteration, `lambda`.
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

    /// This optimizer with `history` as its per-iteration statistics, one a
    /// completed iteration (read back from a [`Lean`] state).
    pub fn with_history(mut self, history: Vec<IterationStats>) -> Result<Self, CmaesError> {
        self.search.set_history(history)?;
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

/// At least two samples, so that the best half holds one.
fn check_samples(samples: usize) -> Result<(), CmaesError> {
    if samples < 2 { Err(CmaesError::TooFewSamples(samples)) } else { Ok(()) }
}

fn check_sigma(sigma: f64) -> Result<(), RwrError> {
    if sigma.is_finite() && sigma > 0.0 { Ok(()) } else { Err(bad("sigma", 0, sigma, "a finite number > 0")) }
}
