//! The ask / evaluate / tell loop, with rollouts evaluated in parallel.
//!
//! [`Executor`] runs the loop with two kinds of hooks, as in the argmin
//! crate: a [`Checkpoint`] that saves the optimizer after every iteration
//! (so a run that is stopped resumes exactly where it was: the optimizer's
//! state, random generator included, is all there is), and [`Observer`]s
//! that watch it and may stop it. [`optimize`] is the loop with one
//! observer and no checkpoint. Any optimizer with ask/tell ([`AskTell`]:
//! [`Rwr`](crate::rwr::Rwr), [`Cmaes`](crate::cmaes::Cmaes), or either as an
//! [`Optimizer`](crate::optimizer::Optimizer)) runs in it.
//!
//! ```
//! use phasemp_core::driver::{Executor, IterationReport, Observer};
//! use phasemp_core::prelude::*;
//! use std::ops::ControlFlow;
//!
//! struct Peak;
//! impl Evaluator for Peak {
//!     fn evaluate(&self, theta: &[f64]) -> Outcome {
//!         let r = (-(theta[0] - 2.0).powi(2)).exp();
//!         Outcome::rewarded(r)
//!     }
//! }
//! /// Stops once the policy mean is good enough.
//! struct GoodEnough;
//! impl Observer for GoodEnough {
//!     fn observe(&mut self, _: &Rwr, report: &IterationReport) -> ControlFlow<()> {
//!         if report.stats.policy_mean_reward > Some(0.999) { ControlFlow::Break(()) } else { ControlFlow::Continue(()) }
//!     }
//! }
//! let mut rwr = RwrSettings::new(vec![0.0], vec![1.0], 50, 7).check().unwrap();
//! let mut saved = Vec::new(); // any Checkpoint; a closure over the state here
//! let ended = Executor::new(&Peak)
//!     .checkpoint(|rwr: &Rwr, _: &IterationReport| { saved.push(rwr.iteration()); Ok::<_, std::convert::Infallible>(()) })
//!     .observer(GoodEnough)
//!     .run(&mut rwr, 100)
//!     .unwrap();
//! assert!(ended.stopped && rwr.iteration() < 100);
//! assert_eq!(saved.last(), Some(&rwr.iteration()));
//! ```

use crate::crossing::Crossing;
use crate::optimizer::AskTell;
use crate::rollout::{Evaluator, Outcome, Status};
use crate::rwr::{IterationStats, Rwr, RwrError};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::marker::PhantomData;
use std::ops::ControlFlow;

/// One iteration as the driver saw it: the optimizer's statistics plus how
/// the rollouts ended.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IterationReport {
    /// The optimizer's statistics.
    pub stats: IterationStats,
    /// Rollouts that never crossed.
    pub no_crossing: usize,
    /// Rollouts that produced a non-finite value.
    pub non_finite: usize,
    /// Rollouts that failed otherwise.
    pub failed: usize,
    /// The policy mean's rollout: its crossing of every target, in order
    /// (`None`: not crossed, or an evaluator that reports no crossings).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub mean_crossings: Vec<Option<Crossing>>,
    /// The policy mean's rollout succeeded by the task's own test
    /// ([`Outcome::succeeded`]).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub mean_succeeded: bool,
}

/// Evaluates every row of `thetas`, in parallel on the current rayon pool.
/// The results are in row order and do not depend on the thread count.
pub fn evaluate_all<E: Evaluator + ?Sized>(evaluator: &E, thetas: &[Vec<f64>]) -> Vec<Outcome> {
    thetas.par_iter().map(|theta| evaluator.evaluate(theta)).collect()
}

/// Runs iterations until `optimizer` has completed `iterations` of them (so
/// a resumed optimizer continues where it stopped). Each iteration
/// evaluates the samples and the projected mean together; `observe` sees
/// the optimizer after each `tell` and may stop the run.
pub fn optimize<O, E, F>(
    optimizer: &mut O,
    evaluator: &E,
    iterations: usize,
    observe: F,
) -> Result<(), O::Error>
where
    O: AskTell,
    E: Evaluator + ?Sized,
    F: FnMut(&O, &IterationReport) -> ControlFlow<()>,
{
    let run = Executor::new(evaluator).observer(observe).run(optimizer, iterations);
    run.map(|_| ()).map_err(|e| match e {
        ExecutorError::Optimizer(e) => e,
        ExecutorError::Checkpoint(never) => match never {},
    })
}

/// Saves the optimizer after an iteration, so that a stopped run can
/// resume from there; and, for rollouts run one at a time, after each
/// rollout, so that a run stopped mid-iteration executes no finished
/// rollout again.
///
/// An iteration's rollouts are numbered from 0: the samples of the ask in
/// order, then the policy mean. The optimizer's ask is a function of its
/// state (random generator included), so a resumed optimizer asks the same
/// `theta`s again; [`Checkpoint::saved`] gives back the outcomes saved for
/// them, and only the others are evaluated.
pub trait Checkpoint<O = Rwr> {
    /// Why saving failed.
    type Error;
    /// Saves `optimizer`, which has just completed the iteration of `report`.
    fn save(&mut self, optimizer: &O, report: &IterationReport) -> Result<(), Self::Error>;

    /// True to evaluate each iteration's rollouts one at a time, in order,
    /// with [`Checkpoint::rollout`] after each (default: in parallel, with
    /// no call).
    fn one_at_a_time(&self) -> bool {
        false
    }

    /// The outcome saved for rollout `index` of `theta` in the iteration
    /// `optimizer` has asked for, or `None` to evaluate it.
    fn saved(
        &mut self,
        _optimizer: &O,
        _index: usize,
        _theta: &[f64],
    ) -> Result<Option<Outcome>, Self::Error> {
        Ok(None)
    }

    /// Rollout `index` of `theta` in the iteration `optimizer` has asked
    /// for has just been evaluated (only when [`Checkpoint::one_at_a_time`]).
    fn rollout(
        &mut self,
        _optimizer: &O,
        _index: usize,
        _theta: &[f64],
        _outcome: &Outcome,
    ) -> Result<(), Self::Error> {
        Ok(())
    }
}

impl<O, F, Err> Checkpoint<O> for F
where
    F: FnMut(&O, &IterationReport) -> Result<(), Err>,
{
    type Error = Err;
    fn save(&mut self, optimizer: &O, report: &IterationReport) -> Result<(), Err> {
        self(optimizer, report)
    }
}

/// No checkpoint.
pub struct NoCheckpoint;

impl<O> Checkpoint<O> for NoCheckpoint {
    type Error = std::convert::Infallible;
    fn save(&mut self, _: &O, _: &IterationReport) -> Result<(), Self::Error> {
        Ok(())
    }
}

/// Watches an optimization after every iteration (after its checkpoint)
/// and may stop it.
pub trait Observer<O = Rwr> {
    /// `optimizer` has just completed the iteration of `report`.
    fn observe(&mut self, optimizer: &O, report: &IterationReport) -> ControlFlow<()>;
}

impl<O, F: FnMut(&O, &IterationReport) -> ControlFlow<()>> Observer<O> for F {
    fn observe(&mut self, optimizer: &O, report: &IterationReport) -> ControlFlow<()> {
        self(optimizer, report)
    }
}

/// Why an [`Executor`] stopped with an error: the optimizer's (`O`, RWR's
/// by default) or the checkpoint's (`C`).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ExecutorError<C, O = RwrError> {
    /// An ask or tell failed.
    #[error(transparent)]
    Optimizer(O),
    /// The checkpoint could not be saved (the optimizer is one iteration
    /// ahead of the last saved state).
    #[error("saving the checkpoint failed")]
    Checkpoint(#[source] C),
}

/// How an [`Executor::run`] ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Ended {
    /// Iterations run by this call.
    pub iterations: usize,
    /// An observer stopped the run before the last iteration.
    pub stopped: bool,
}

/// The optimization loop with its hooks: ask, evaluate in parallel, tell,
/// save, observe; `O` is the optimizer it runs.
pub struct Executor<'a, E: ?Sized, C, O = Rwr> {
    evaluator: &'a E,
    checkpoint: C,
    observers: Vec<Box<dyn Observer<O> + 'a>>,
    optimizer: PhantomData<fn(&mut O)>,
}

impl<'a, E: Evaluator + ?Sized, O: AskTell> Executor<'a, E, NoCheckpoint, O> {
    /// A loop over `evaluator`'s rollouts, with no checkpoint or observer yet.
    pub fn new(evaluator: &'a E) -> Self {
        Self { evaluator, checkpoint: NoCheckpoint, observers: Vec::new(), optimizer: PhantomData }
    }
}

impl<'a, E: Evaluator + ?Sized, C: Checkpoint<O>, O: AskTell> Executor<'a, E, C, O> {
    /// Saves the optimizer with `checkpoint` after every iteration.
    pub fn checkpoint<D: Checkpoint<O>>(self, checkpoint: D) -> Executor<'a, E, D, O> {
        Executor { evaluator: self.evaluator, checkpoint, observers: self.observers, optimizer: PhantomData }
    }

    /// Adds an observer, called after the checkpoint in the order added.
    pub fn observer(mut self, observer: impl Observer<O> + 'a) -> Self {
        self.observers.push(Box::new(observer));
        self
    }

    /// Runs iterations until `optimizer` has completed `iterations` of them
    /// or an observer stops it; each is saved before the observers see it.
    pub fn run(
        &mut self,
        optimizer: &mut O,
        iterations: usize,
    ) -> Result<Ended, ExecutorError<C::Error, O::Error>> {
        let mut ended = Ended { iterations: 0, stopped: false };
        while optimizer.iteration() < iterations && !ended.stopped {
            let report = step_with(optimizer, self.evaluator, &mut self.checkpoint)?;
            ended.iterations += 1;
            self.checkpoint.save(optimizer, &report).map_err(ExecutorError::Checkpoint)?;
            for observer in &mut self.observers {
                ended.stopped |= observer.observe(optimizer, &report).is_break();
            }
        }
        ended.stopped &= optimizer.iteration() < iterations;
        Ok(ended)
    }
}

/// One ask / evaluate / tell iteration.
pub fn step<O: AskTell, E: Evaluator + ?Sized>(
    optimizer: &mut O,
    evaluator: &E,
) -> Result<IterationReport, O::Error> {
    step_with(optimizer, evaluator, &mut NoCheckpoint).map_err(|e| match e {
        ExecutorError::Optimizer(e) => e,
        ExecutorError::Checkpoint(never) => match never {},
    })
}

/// One iteration whose rollouts `checkpoint` may have saved and sees one
/// by one when it runs them one at a time.
fn step_with<O: AskTell, E: Evaluator + ?Sized, C: Checkpoint<O>>(
    optimizer: &mut O,
    evaluator: &E,
    checkpoint: &mut C,
) -> Result<IterationReport, ExecutorError<C::Error, O::Error>> {
    let samples = optimizer.ask().map_err(ExecutorError::Optimizer)?;
    let mut batch: Vec<Vec<f64>> = samples.row_iter().map(|r| r.iter().copied().collect()).collect();
    batch.push(optimizer.projected_mean());
    let mut outcomes = evaluate_missing(optimizer, evaluator, checkpoint, &batch)?;
    let mean_outcome = outcomes.pop().expect("the batch holds the mean");
    let rewards: Vec<f64> = outcomes.iter().map(|o| o.reward).collect();
    let stats = optimizer.tell(&rewards, Some(mean_outcome.reward)).map_err(ExecutorError::Optimizer)?;
    let count = |f: fn(&Status) -> bool| outcomes.iter().filter(|o| f(&o.status)).count();
    Ok(IterationReport {
        stats,
        no_crossing: count(|s| *s == Status::NoCrossing),
        non_finite: count(|s| *s == Status::NonFinite),
        failed: count(|s| matches!(s, Status::Failed(_))),
        mean_succeeded: mean_outcome.succeeded,
        mean_crossings: mean_outcome.crossings(),
    })
}

/// The outcome of every row of `batch`: the ones `checkpoint` saved, the
/// others evaluated, in parallel or one at a time as it asks. In row
/// order, whatever the thread count.
fn evaluate_missing<O: AskTell, E: Evaluator + ?Sized, C: Checkpoint<O>>(
    optimizer: &O,
    evaluator: &E,
    checkpoint: &mut C,
    batch: &[Vec<f64>],
) -> Result<Vec<Outcome>, ExecutorError<C::Error, O::Error>> {
    let mut outcomes = Vec::with_capacity(batch.len());
    for (index, theta) in batch.iter().enumerate() {
        outcomes.push(checkpoint.saved(optimizer, index, theta).map_err(ExecutorError::Checkpoint)?);
    }
    let missing: Vec<usize> = (0..batch.len()).filter(|&k| outcomes[k].is_none()).collect();
    if checkpoint.one_at_a_time() {
        for k in missing {
            let outcome = evaluator.evaluate(&batch[k]);
            checkpoint.rollout(optimizer, k, &batch[k], &outcome).map_err(ExecutorError::Checkpoint)?;
            outcomes[k] = Some(outcome);
        }
    } else {
        let evaluated: Vec<Outcome> = missing.par_iter().map(|&k| evaluator.evaluate(&batch[k])).collect();
        missing.into_iter().zip(evaluated).for_each(|(k, o)| outcomes[k] = Some(o));
    }
    Ok(outcomes.into_iter().map(|o| o.expect("every rollout saved or evaluated")).collect())
}
