//! The driver's checkpoint after every rollout: rollouts one at a time are
//! each handed to the checkpoint, in order; a run stopped mid-iteration and
//! resumed from the state before that iteration's ask, with the finished
//! rollouts' outcomes given back, evaluates only the others and ends as the
//! uninterrupted run, to the bit.

use phasemp_core::driver::{Checkpoint, Executor, IterationReport};
use phasemp_core::rollout::{Evaluator, Outcome};
use phasemp_core::rwr::{Rwr, RwrSettings};
use std::sync::Mutex;

/// `exp(-|theta - 1|^2)`, counting its rollouts.
struct Bowl {
    thetas: Mutex<Vec<Vec<f64>>>,
}

impl Evaluator for Bowl {
    fn evaluate(&self, theta: &[f64]) -> Outcome {
        self.thetas.lock().unwrap().push(theta.to_vec());
        Outcome::rewarded((-theta.iter().map(|x| (x - 1.0).powi(2)).sum::<f64>()).exp())
    }
}

fn bowl() -> Bowl {
    Bowl { thetas: Mutex::new(Vec::new()) }
}

fn rwr() -> Rwr {
    RwrSettings::new(vec![0.0, 0.5], vec![0.3, 0.3], 6, 11).check().unwrap()
}

/// Saves each finished rollout of the iteration in progress and the
/// optimizer after each iteration; fails (a kill) once rollout `kill.1`
/// of iteration `kill.0` is saved.
struct Log {
    /// The optimizer after the last completed iteration.
    state: Rwr,
    /// The iteration in progress's rollouts: index, theta, outcome.
    rollouts: Vec<(usize, Vec<f64>, Outcome)>,
    kill: Option<(usize, usize)>,
    /// Every index handed to `rollout`, in order, with its iteration.
    seen: Vec<(usize, usize)>,
}

impl Checkpoint for &mut Log {
    type Error = &'static str;

    fn save(&mut self, optimizer: &Rwr, _: &IterationReport) -> Result<(), Self::Error> {
        self.state = optimizer.clone();
        self.rollouts.clear();
        Ok(())
    }

    fn one_at_a_time(&self) -> bool {
        true
    }

    fn saved(&mut self, _: &Rwr, index: usize, theta: &[f64]) -> Result<Option<Outcome>, Self::Error> {
        let saved = self.rollouts.iter().find(|r| r.0 == index);
        assert!(saved.is_none_or(|r| r.1 == theta), "the resumed ask gives other thetas");
        Ok(saved.map(|r| r.2.clone()))
    }

    fn rollout(
        &mut self,
        optimizer: &Rwr,
        index: usize,
        theta: &[f64],
        outcome: &Outcome,
    ) -> Result<(), Self::Error> {
        self.seen.push((optimizer.iteration(), index));
        self.rollouts.push((index, theta.to_vec(), outcome.clone()));
        if self.kill == Some((optimizer.iteration(), index)) {
            return Err("killed");
        }
        Ok(())
    }
}

#[test]
fn a_run_stopped_mid_iteration_resumes_at_the_next_rollout_bit_for_bit() {
    let (whole_rollouts, mut whole) = (bowl(), rwr());
    let mut log = Log { state: whole.clone(), rollouts: Vec::new(), kill: None, seen: Vec::new() };
    Executor::new(&whole_rollouts).checkpoint(&mut log).run(&mut whole, 4).unwrap();
    // 7 rollouts an iteration (6 samples and the mean), handed over in order.
    let order: Vec<(usize, usize)> = (0..4).flat_map(|i| (0..7).map(move |k| (i, k))).collect();
    assert_eq!(log.seen, order);

    let (rollouts, mut stopped) = (bowl(), rwr());
    let mut log = Log { state: stopped.clone(), rollouts: Vec::new(), kill: Some((2, 3)), seen: Vec::new() };
    assert!(Executor::new(&rollouts).checkpoint(&mut log).run(&mut stopped, 4).is_err());
    assert_eq!(rollouts.thetas.lock().unwrap().len(), 2 * 7 + 4);
    // Resumed from the state before iteration 3's ask, with its 4 rollouts.
    let mut resumed = log.state.clone();
    assert_eq!(resumed.iteration(), 2);
    log.kill = None;
    log.seen.clear();
    let again = bowl();
    Executor::new(&again).checkpoint(&mut log).run(&mut resumed, 4).unwrap();
    assert_eq!(log.seen[..3], [(2, 4), (2, 5), (2, 6)], "only the unfinished rollouts run");
    let all = whole_rollouts.thetas.lock().unwrap();
    let (before, after) = (rollouts.thetas.lock().unwrap(), again.thetas.lock().unwrap());
    assert_eq!(before.len() + after.len(), all.len(), "no finished rollout runs again");
    assert_eq!([&before[..], &after[..]].concat(), *all, "the same thetas, in the same order");
    assert_eq!(resumed.to_json(), whole.to_json());
}
