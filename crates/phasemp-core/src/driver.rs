//! The ask / evaluate / tell loop, with rollouts evaluated in parallel.

use crate::rollout::{Evaluator, Outcome, Status};
use crate::rwr::{IterationStats, Rwr, RwrError};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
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
}

/// Evaluates every row of `thetas`, in parallel on the current rayon pool.
/// The results are in row order and do not depend on the thread count.
pub fn evaluate_all<E: Evaluator + ?Sized>(evaluator: &E, thetas: &[Vec<f64>]) -> Vec<Outcome> {
    thetas.par_iter().map(|theta| evaluator.evaluate(theta)).collect()
}

/// Runs iterations until `rwr` has completed `iterations` of them (so a
/// resumed optimizer continues where it stopped). Each iteration evaluates
/// the samples and the projected policy mean together; `observe` sees the
/// optimizer after each `tell` (e.g. to checkpoint) and may stop the run.
pub fn optimize<E, F>(rwr: &mut Rwr, evaluator: &E, iterations: usize, mut observe: F) -> Result<(), RwrError>
where
    E: Evaluator + ?Sized,
    F: FnMut(&Rwr, &IterationReport) -> ControlFlow<()>,
{
    while rwr.iteration() < iterations {
        let report = step(rwr, evaluator)?;
        if observe(rwr, &report).is_break() {
            break;
        }
    }
    Ok(())
}

/// One ask / evaluate / tell iteration.
pub fn step<E: Evaluator + ?Sized>(rwr: &mut Rwr, evaluator: &E) -> Result<IterationReport, RwrError> {
    let samples = rwr.ask()?;
    let mut batch: Vec<Vec<f64>> = samples.row_iter().map(|r| r.iter().copied().collect()).collect();
    batch.push(rwr.projected_mean());
    let mut outcomes = evaluate_all(evaluator, &batch);
    let mean_outcome = outcomes.pop().expect("the batch holds the mean");
    let rewards: Vec<f64> = outcomes.iter().map(|o| o.reward).collect();
    let stats = rwr.tell(&rewards, Some(mean_outcome.reward))?;
    let count = |f: fn(&Status) -> bool| outcomes.iter().filter(|o| f(&o.status)).count();
    Ok(IterationReport {
        stats,
        no_crossing: count(|s| *s == Status::NoCrossing),
        non_finite: count(|s| *s == Status::NonFinite),
        failed: count(|s| matches!(s, Status::Failed(_))),
    })
}
