//! The optimizers behind one interface: reward-weighted regression (the
//! paper's, [`crate::rwr`]) or CMA-ES ([`crate::cmaes`], docs/method.md §4.3).
//!
//! [`AskTell`] is what the driver needs of an optimizer; [`Optimizer`]
//! holds either one, so a run's checkpoint and Python hold one type whose
//! state says which it is. It serializes as `{"rwr": ...}` or
//! `{"cmaes": ...}`, an RWR state exactly as [`Rwr`] alone writes it.
//!
//! ```
//! use phasemp_core::cmaes::CmaesSettings;
//! use phasemp_core::optimizer::{AskTell, Method, Optimizer};
//! let es = CmaesSettings::new(vec![0.0], vec![1.0], 8, 3).check().unwrap();
//! let mut opt = Optimizer::Cmaes(es);
//! let samples = opt.ask().unwrap();
//! opt.tell(&vec![1.0; samples.nrows()], None).unwrap();
//! let back = Optimizer::from_json(&opt.to_json()).unwrap();
//! assert_eq!((back.method(), back.iteration()), (Method::Cmaes, 1));
//! ```

use crate::cmaes::{self, Cmaes, CmaesError};
use crate::rwr::{self, Best, Bounds, IterationStats, Rwr, RwrError};
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

/// An optimizer the driver can run: samples out, rewards in.
pub trait AskTell {
    /// Why an ask or a tell failed.
    type Error;
    /// The projected samples of this iteration, one a row (the same until `tell`).
    fn ask(&mut self) -> Result<DMatrix<f64>, Self::Error>;
    /// The rewards of the asked samples (and, only reported, of the
    /// projected mean); updates the search distribution.
    fn tell(&mut self, rewards: &[f64], mean_reward: Option<f64>) -> Result<IterationStats, Self::Error>;
    /// The mean projected onto the feasible set.
    fn projected_mean(&self) -> Vec<f64>;
    /// Completed iterations.
    fn iteration(&self) -> usize;
}

impl AskTell for Rwr {
    type Error = RwrError;
    fn ask(&mut self) -> Result<DMatrix<f64>, RwrError> {
        Rwr::ask(self)
    }
    fn tell(&mut self, rewards: &[f64], mean_reward: Option<f64>) -> Result<IterationStats, RwrError> {
        Rwr::tell(self, rewards, mean_reward)
    }
    fn projected_mean(&self) -> Vec<f64> {
        Rwr::projected_mean(self)
    }
    fn iteration(&self) -> usize {
        Rwr::iteration(self)
    }
}

impl AskTell for Cmaes {
    type Error = CmaesError;
    fn ask(&mut self) -> Result<DMatrix<f64>, CmaesError> {
        Cmaes::ask(self)
    }
    fn tell(&mut self, rewards: &[f64], mean_reward: Option<f64>) -> Result<IterationStats, CmaesError> {
        Cmaes::tell(self, rewards, mean_reward)
    }
    fn projected_mean(&self) -> Vec<f64> {
        Cmaes::projected_mean(self)
    }
    fn iteration(&self) -> usize {
        Cmaes::iteration(self)
    }
}

/// Which optimizer (`optimizer.method`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// Reward-weighted regression, eqs. (9)-(11) (the paper's).
    #[default]
    Rwr,
    /// CMA-ES (docs/method.md §4.3).
    Cmaes,
}

impl Method {
    /// The config spelling.
    pub fn as_str(self) -> &'static str {
        match self {
            Method::Rwr => "rwr",
            Method::Cmaes => "cmaes",
        }
    }

    /// True for the default, RWR.
    pub fn is_rwr(&self) -> bool {
        *self == Method::Rwr
    }
}

/// RWR or CMA-ES, with its whole state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Optimizer {
    /// Reward-weighted regression.
    Rwr(Rwr),
    /// CMA-ES.
    Cmaes(Cmaes),
}

/// An [`Optimizer`]'s state without its history (see [`rwr::Lean`]), tagged as it is.
#[derive(Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Lean<'a> {
    /// RWR's.
    Rwr(rwr::Lean<'a>),
    /// CMA-ES's.
    Cmaes(cmaes::Lean<'a>),
}

/// Calls the same method on whichever optimizer it is.
macro_rules! either {
    ($self:expr, $o:ident => $e:expr) => {
        match $self {
            Optimizer::Rwr($o) => $e,
            Optimizer::Cmaes($o) => $e,
        }
    };
}

impl Optimizer {
    /// Which one it is.
    pub fn method(&self) -> Method {
        match self {
            Optimizer::Rwr(_) => Method::Rwr,
            Optimizer::Cmaes(_) => Method::Cmaes,
        }
    }

    /// The mean of the search distribution.
    pub fn mean(&self) -> &DVector<f64> {
        either!(self, o => o.mean())
    }

    /// Samples per iteration.
    pub fn samples(&self) -> usize {
        either!(self, o => o.samples())
    }

    /// The seed the generator started from.
    pub fn seed(&self) -> u64 {
        either!(self, o => o.seed())
    }

    /// The feasible set.
    pub fn bounds(&self) -> &Bounds {
        either!(self, o => o.bounds())
    }

    /// The best sample so far.
    pub fn best(&self) -> Option<&Best> {
        either!(self, o => o.best())
    }

    /// Statistics of every completed iteration.
    pub fn history(&self) -> &[IterationStats] {
        either!(self, o => o.history())
    }

    /// Samples asked and not yet told, if any.
    pub fn pending(&self) -> Option<&DMatrix<f64>> {
        either!(self, o => o.pending())
    }

    /// The covariance of the samples: RWR's `Sigma`, CMA-ES's `sigma^2 C`.
    pub fn sample_cov(&self) -> DMatrix<f64> {
        match self {
            Optimizer::Rwr(o) => o.cov().clone(),
            Optimizer::Cmaes(o) => o.cov() * (o.sigma() * o.sigma()),
        }
    }

    /// The optimizer with `history` as its statistics (see [`Rwr::with_history`]).
    pub fn with_history(self, history: Vec<IterationStats>) -> Result<Self, crate::Error> {
        Ok(match self {
            Optimizer::Rwr(o) => Optimizer::Rwr(o.with_history(history)?),
            Optimizer::Cmaes(o) => Optimizer::Cmaes(o.with_history(history)?),
        })
    }

    /// The state without its history, for a checkpoint whose size does not grow.
    pub fn lean(&self) -> Lean<'_> {
        match self {
            Optimizer::Rwr(o) => Lean::Rwr(rwr::Lean(o)),
            Optimizer::Cmaes(o) => Lean::Cmaes(cmaes::Lean(o)),
        }
    }

    /// The whole state as JSON, `{"rwr": ...}` or `{"cmaes": ...}`.
    pub fn to_json(&self) -> String {
        serde_json::to_string(self).expect("the state holds only finite numbers and strings")
    }

    /// The optimizer saved by [`Optimizer::to_json`], checked.
    pub fn from_json(json: &str) -> Result<Self, crate::Error> {
        serde_json::from_str(json).map_err(|e| RwrError::State(e.to_string()).into())
    }
}

impl AskTell for Optimizer {
    type Error = crate::Error;
    fn ask(&mut self) -> Result<DMatrix<f64>, crate::Error> {
        Ok(either!(self, o => o.ask()?))
    }
    fn tell(&mut self, rewards: &[f64], mean_reward: Option<f64>) -> Result<IterationStats, crate::Error> {
        Ok(either!(self, o => o.tell(rewards, mean_reward)?))
    }
    fn projected_mean(&self) -> Vec<f64> {
        either!(self, o => o.projected_mean())
    }
    fn iteration(&self) -> usize {
        either!(self, o => o.iteration())
    }
}
