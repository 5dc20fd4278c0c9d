//! `optimizer.stop` (docs/method.md §4.5): a run ends once its policy mean
//! succeeded, by the task's own test, in `consecutive` iterations in a row.
//! The state of the rule is the records' trailing run of successes, so a
//! resumed run stops exactly where an uninterrupted one does.

use crate::checkpoint::Record;
use crate::config::StopConfig;
use phasemp_core::driver::{IterationReport, Observer};
use phasemp_core::prelude::*;
use serde::{Deserialize, Serialize};
use std::ops::ControlFlow;

/// How many of the last records' policy means succeeded in a row.
pub(crate) fn streak(records: &[Record]) -> usize {
    records.iter().rev().take_while(|r| r.report.mean_succeeded).count()
}

/// Whether `rule` ends a run whose iterations so far are `records`.
pub(crate) fn reached(rule: &StopConfig, records: &[Record]) -> bool {
    rule.enabled() && streak(records) >= rule.consecutive
}

/// The rule as an observer of the optimization loop, starting from the
/// records a run resumes with.
pub(crate) struct Rule {
    needed: usize,
    streak: usize,
}

impl Rule {
    /// The rule of `config` after `records`.
    pub(crate) fn new(config: &StopConfig, records: &[Record]) -> Self {
        Self { needed: config.consecutive, streak: streak(records) }
    }
}

impl Observer<Optimizer> for Rule {
    fn observe(&mut self, _: &Optimizer, report: &IterationReport) -> ControlFlow<()> {
        self.streak = if report.mean_succeeded { self.streak + 1 } else { 0 };
        if self.needed > 0 && self.streak >= self.needed {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    }
}

/// What a run's rollouts count is made of.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Iterations {
    /// `optimizer.iterations`.
    pub(crate) asked: usize,
    /// `optimizer.samples`.
    pub(crate) samples: usize,
    /// Rollouts of the warm start (0 without one).
    pub(crate) warm: usize,
}

/// `summary.json`'s `stop`: the rule, whether it ended the run, and when
/// the policy mean first succeeded.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StopSummary {
    /// `optimizer.stop.consecutive`.
    pub consecutive: usize,
    /// What success is, as the task defines it (`null`: the task has no
    /// test of success, so the rule never ends its runs).
    pub success: Option<String>,
    /// The rule ended the run before `optimizer.iterations`.
    pub stopped_early: bool,
    /// The iteration after which the run ended, 1-based.
    pub iteration: usize,
    /// Why the run ended there.
    pub reason: String,
    /// The first iteration whose policy mean succeeded, 1-based.
    pub first_success: Option<usize>,
    /// Rollouts of the run: the warm start's and every iteration's (its
    /// samples and its policy mean).
    pub rollouts: usize,
    /// Rollouts up to and including the first successful policy mean's.
    pub rollouts_to_first_success: Option<usize>,
}

impl StopSummary {
    /// The summary of a run of `records` under `rule`, whose task defines
    /// success as `success`.
    pub(crate) fn of(
        rule: &StopConfig,
        success: Option<String>,
        records: &[Record],
        iterations: Iterations,
    ) -> Self {
        let done = records.len();
        let stopped_early = reached(rule, records) && done < iterations.asked;
        let per_iteration = iterations.samples + 1;
        let first_success = records.iter().position(|r| r.report.mean_succeeded).map(|k| k + 1);
        let n = rule.consecutive;
        let reason = if stopped_early {
            format!("the policy mean succeeded in {n} consecutive iterations ({} to {done})", done + 1 - n)
        } else if success.is_none() {
            "the task has no test of success: every iteration ran".to_string()
        } else {
            format!(
                "every iteration ran: the policy mean did not succeed in {n} consecutive iterations before"
            )
        };
        Self {
            consecutive: n,
            success,
            stopped_early,
            iteration: done,
            reason,
            first_success,
            rollouts: iterations.warm + done * per_iteration,
            rollouts_to_first_success: first_success.map(|k| iterations.warm + k * per_iteration),
        }
    }
}
