//! What RWR and CMA-ES share (docs/method.md §2.7, §4.3): a Gaussian
//! search distribution's mean and covariance, the samples an iteration
//! draws from one seeded generator held in the state and projects onto
//! the bounds, the samples asked and not yet told, the best sample and
//! every iteration's statistics; and the checks of their settings, of a
//! saved state and of the rewards told. Each optimizer adds its update and
//! what only it holds (RWR its minimum variance, CMA-ES its step size and
//! paths), and keeps its own serialized form.

use crate::limits;
use crate::rwr::{Best, Bounds, IterationStats, RwrError};
use nalgebra::{DMatrix, DVector};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// The state both optimizers hold.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Search {
    pub(crate) mean: DVector<f64>,
    pub(crate) cov: DMatrix<f64>,
    pub(crate) samples: usize,
    pub(crate) seed: u64,
    pub(crate) bounds: Bounds,
    pub(crate) rng: ChaCha8Rng,
    pub(crate) iteration: usize,
    pub(crate) pending: Option<DMatrix<f64>>,
    /// What sampling the pending samples added to the covariance (RWR's
    /// jitter, CMA-ES's eigenvalue floor), reported with them.
    pub(crate) pending_jitter: f64,
    pub(crate) history: Vec<IterationStats>,
    pub(crate) best: Option<Best>,
}

/// Which initial variances an optimizer takes.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Variances {
    /// `>= 0` (RWR: a zero keeps that parameter fixed).
    NonNegative,
    /// `> 0` (CMA-ES: a zero would make `C` singular).
    Positive,
}

impl Search {
    /// The start of a search from `mean`, the diagonal `variance`,
    /// `samples` per iteration and `seed`, checked; unbounded without `bounds`.
    pub(crate) fn start(
        mean: Vec<f64>,
        variance: Vec<f64>,
        samples: usize,
        seed: u64,
        bounds: Option<Bounds>,
        variances: Variances,
    ) -> Result<Self, RwrError> {
        let p = mean.len();
        check_shape(p, samples)?;
        check_len("variance", variance.len(), p)?;
        check_all_finite("mean", &mean)?;
        let (valid, expected): (fn(f64) -> bool, _) = match variances {
            Variances::NonNegative => (|v| v >= 0.0, "a finite number >= 0"),
            Variances::Positive => (|v| v > 0.0, "a finite number > 0"),
        };
        if let Some(i) = variance.iter().position(|&v| !(v.is_finite() && valid(v))) {
            return Err(bad("variance", i, variance[i], expected));
        }
        let bounds = bounds.unwrap_or_else(|| Bounds::unbounded(p));
        bounds.check(p)?;
        Ok(Self {
            mean: DVector::from_vec(mean),
            cov: DMatrix::from_diagonal(&DVector::from_vec(variance)),
            samples,
            seed,
            bounds,
            rng: ChaCha8Rng::seed_from_u64(seed),
            iteration: 0,
            pending: None,
            pending_jitter: 0.0,
            history: Vec::new(),
            best: None,
        })
    }

    /// Checks a state read back: sizes, finiteness, bounds, what is pending.
    pub(crate) fn checked(self) -> Result<Self, RwrError> {
        let p = self.mean.len();
        check_shape(p, self.samples)?;
        check_len("covariance rows", self.cov.nrows(), p)?;
        check_len("covariance columns", self.cov.ncols(), p)?;
        self.bounds.check(p)?;
        check_all_finite("mean", self.mean.as_slice())?;
        check_all_finite("covariance", self.cov.as_slice())?;
        if let Some(pending) = &self.pending {
            check_len("pending sample rows", pending.nrows(), self.samples)?;
            check_len("pending sample columns", pending.ncols(), p)?;
            check_all_finite("pending samples", pending.as_slice())?;
        }
        if let Some(best) = &self.best {
            check_len("best theta", best.theta.len(), p)?;
        }
        Ok(self)
    }

    /// Draws an iteration's samples, one a row: for each, a standard normal
    /// `eps` from the generator, `sample(mean, eps, theta)` writing the
    /// unprojected sample into `theta`, then its projection. They stay
    /// pending, with `jitter`, until told.
    pub(crate) fn draw(
        &mut self,
        jitter: f64,
        mut sample: impl FnMut(&DVector<f64>, &DVector<f64>, &mut [f64]),
    ) -> DMatrix<f64> {
        let p = self.mean.len();
        let mut samples = DMatrix::zeros(self.samples, p);
        let mut eps = DVector::zeros(p);
        let mut theta = vec![0.0; p];
        for i in 0..self.samples {
            eps.iter_mut().for_each(|e| *e = StandardNormal.sample(&mut self.rng));
            sample(&self.mean, &eps, &mut theta);
            self.bounds.project(&mut theta);
            samples.row_mut(i).copy_from_slice(&theta);
        }
        self.pending = Some(samples.clone());
        self.pending_jitter = jitter;
        samples
    }

    /// Checks rewards told for the pending samples (one each, finite and
    /// `>= 0`, the mean's too); on error nothing changes.
    pub(crate) fn check_told(&self, rewards: &[f64], mean_reward: Option<f64>) -> Result<(), RwrError> {
        let samples = self.pending.as_ref().ok_or(RwrError::NotAsked)?;
        if rewards.len() != samples.nrows() {
            return Err(RwrError::RewardCount { got: rewards.len(), expected: samples.nrows() });
        }
        let all = rewards.iter().copied().chain(mean_reward);
        match all.enumerate().find(|(_, r)| !(r.is_finite() && *r >= 0.0)) {
            Some((index, value)) => Err(RwrError::BadReward { index, value }),
            None => Ok(()),
        }
    }

    /// The pending samples, once [`Search::check_told`] accepted their rewards.
    pub(crate) fn take_pending(&mut self) -> DMatrix<f64> {
        self.pending.take().expect("the rewards were checked against pending samples")
    }

    /// Ends the iteration told: sample `best` (the best reward's) kept if it
    /// beats the best so far, the statistics recorded and returned.
    pub(crate) fn finish(
        &mut self,
        samples: &DMatrix<f64>,
        rewards: &[f64],
        best: usize,
        told: Told,
    ) -> IterationStats {
        if self.best.as_ref().is_none_or(|b| rewards[best] > b.reward) {
            let theta = samples.row(best).iter().copied().collect();
            self.best = Some(Best { theta, reward: rewards[best], iteration: self.iteration });
        }
        let (mean, std) = mean_and_std(rewards);
        let stats = IterationStats {
            iteration: self.iteration,
            mean_reward: mean,
            std_reward: std,
            max_reward: rewards.iter().copied().fold(0.0, f64::max),
            zero_rewards: rewards.iter().filter(|r| **r == 0.0).count(),
            policy_mean_reward: told.mean_reward,
            updated: told.updated,
            jitter: self.pending_jitter,
            best_reward: self.best.as_ref().map_or(0.0, |b| b.reward),
            step_size: told.step_size,
        };
        self.history.push(stats.clone());
        self.iteration += 1;
        stats
    }

    /// The mean projected onto the feasible set (what evaluating it means).
    pub(crate) fn projected_mean(&self) -> Vec<f64> {
        let mut theta: Vec<f64> = self.mean.iter().copied().collect();
        self.bounds.project(&mut theta);
        theta
    }

    /// `history` as the statistics, one a completed iteration.
    pub(crate) fn set_history(&mut self, history: Vec<IterationStats>) -> Result<(), RwrError> {
        check_len("history", history.len(), self.iteration)?;
        self.history = history;
        Ok(())
    }
}

/// What an iteration's report says besides its rewards.
pub(crate) struct Told {
    /// The projected mean's reward, if evaluated.
    pub(crate) mean_reward: Option<f64>,
    /// Whether the distribution was updated.
    pub(crate) updated: bool,
    /// CMA-ES's step size after the update.
    pub(crate) step_size: Option<f64>,
}

/// Mean and population standard deviation of the rewards, finite for any
/// finite rewards: when the sum or the squares overflow (rewards near
/// `f64::MAX`), computed on the rewards divided by the largest and scaled back.
fn mean_and_std(rewards: &[f64]) -> (f64, f64) {
    let (mean, std) = moments(rewards, 1.0);
    if mean.is_finite() && std.is_finite() {
        return (mean, std);
    }
    let largest = rewards.iter().copied().fold(0.0, f64::max);
    let (mean, std) = moments(rewards, largest);
    (mean * largest, std * largest)
}

/// Mean and population standard deviation of `rewards / unit`.
fn moments(rewards: &[f64], unit: f64) -> (f64, f64) {
    let n = rewards.len() as f64;
    let mean = rewards.iter().map(|r| r / unit).sum::<f64>() / n;
    let var = rewards.iter().map(|r| (r / unit - mean) * (r / unit - mean)).sum::<f64>() / n;
    (mean, var.sqrt())
}

/// At least one parameter and one sample, and a covariance (`P x P`) and
/// an iteration's samples (`S x P`) within [`limits::MAX_VALUES`].
fn check_shape(p: usize, samples: usize) -> Result<(), RwrError> {
    if p == 0 {
        return Err(RwrError::NoParameters);
    }
    if samples == 0 {
        return Err(RwrError::NoSamples);
    }
    limits::check("the covariance", &[("parameters", p), ("parameters", p)])?;
    limits::check("an iteration's samples", &[("samples", samples), ("parameters", p)])?;
    Ok(())
}

/// Checks that every entry of `values` is finite.
pub(crate) fn check_all_finite(what: &'static str, values: &[f64]) -> Result<(), RwrError> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(bad(what, index, values[index], "a finite number")),
        None => Ok(()),
    }
}

/// Checks that `what` has one entry per parameter.
pub(crate) fn check_len(what: &'static str, got: usize, expected: usize) -> Result<(), RwrError> {
    if got == expected { Ok(()) } else { Err(RwrError::Length { what, got, expected }) }
}

/// `what[index]` is `value`, not what was `expected`.
pub(crate) fn bad(what: &'static str, index: usize, value: f64, expected: &'static str) -> RwrError {
    RwrError::BadValue { what, index, value, expected }
}
