//! The convex warm start: the plan corrected on a plant that tracks
//! imperfectly ends at a local minimum of the plant's velocity error, the
//! covariance follows the documented sensitivity rule, and the ask/tell
//! protocol rejects bad input.

use crate::common::{Setup, paper_setup};
use nalgebra::DVector;
use phasemp_core::plan::{PlanProblem, plan};
use phasemp_core::prelude::*;
use phasemp_core::warm::{WarmError, WarmStartState, crossing_velocities};

/// Ideal tracking, except that every joint's velocity at each crossing is
/// scaled by `gain` (a plant that overshoots joint 1, say).
struct DistortedPlant {
    ideal: IdealRollout<MultiPhase>,
    target: Target,
    gain: Vec<f64>,
}

impl DistortedPlant {
    /// Each target's crossing on this plant.
    fn crossings(&self, theta: &[f64]) -> Vec<Option<Crossing>> {
        let mut crossings = self.ideal.crossings(theta).unwrap();
        for c in crossings.iter_mut().flatten() {
            c.velocity.iter_mut().zip(&self.gain).for_each(|(v, g)| *v *= g);
        }
        crossings
    }
}

impl Evaluator for DistortedPlant {
    fn evaluate(&self, theta: &[f64]) -> Outcome {
        Outcome::from_crossings(self.crossings(theta), self.ideal.targets(), 10.0)
    }
}

/// Sec. V-A on the synthetic putt: joint 1 through 0.1 rad at twice its speed.
fn target(s: &Setup) -> Target {
    let original = s.primitive.trajectory(&uniform_phase(s.t0).unwrap(), 1.0).unwrap();
    Target::velocity_ratio(&original, s.dt, 0, 0.1, 2.0).unwrap()
}

fn mode(s: &Setup) -> MultiPhase {
    MultiPhaseSettings::default().check(&s.demo).unwrap()
}

fn plant(s: &Setup, gain: &[f64]) -> DistortedPlant {
    let target = target(s);
    let ideal = IdealRollout::new(mode(s), target.clone(), 10.0).unwrap();
    DistortedPlant { ideal, target, gain: gain.to_vec() }
}

/// The plan problem of `target` on the setup's demonstration (amplitude 1, the paper's mode).
fn problem(s: &Setup, target: Target) -> PlanProblem {
    PlanProblem::new(s.demo.clone(), vec![target])
}

fn start(s: &Setup, settings: WarmStartSettings) -> WarmStart {
    WarmStart::new(problem(s, target(s)), PlanSettings::default(), settings).unwrap()
}

/// `||v - v*||` on `plant` of the plan at amplitude `lambda` asking
/// `ratio` times the target velocity of joint 1.
fn plant_error(s: &Setup, plant: &DistortedPlant, lambda: f64, ratio: f64) -> f64 {
    let t = &plant.target;
    let mut asked = t.clone();
    asked.velocity[0] = ratio * t.velocity[0];
    let p = plan(&PlanProblem { lambda, ..problem(s, asked) }, &PlanSettings::default()).unwrap();
    let v = plant.evaluate(&p.theta).crossing.unwrap().velocity;
    (v - &t.velocity).norm()
}

#[test]
fn the_correction_ends_at_a_local_minimum_of_the_plant_error() {
    let s = paper_setup();
    let plant = plant(&s, &[1.08, 1.3, 0.8, 1.0]);
    let settings = WarmStartSettings::default();
    let w = warm_start(start(&s, settings.clone()), &plant).unwrap();
    // Uncorrected, joint 1 overshoots by 8%; corrected, it is on target
    // to within what the other joints' errors trade it for.
    let first = w.rounds[0].error.unwrap();
    assert!(w.rounds[0].accepted && (w.rounds[0].lambda, w.rounds[0].ratio) == (1.0, 1.0));
    assert!(first > 0.05 && w.error < 0.2 * first, "error {first} -> {}", w.error);
    assert!((w.velocity[0] / plant.target.velocity[0] - 1.0).abs() < 0.01, "{:?}", w.velocity);
    let kept: Vec<f64> = w.rounds.iter().filter(|r| r.accepted).map(|r| r.error.unwrap()).collect();
    assert!(kept.windows(2).all(|e| e[1] < e[0]), "kept errors must decrease: {kept:?}");
    // The reported point is what the plant measures for the reported theta.
    let v = plant.evaluate(&w.theta).crossing.unwrap().velocity;
    assert_eq!(v.as_slice(), w.velocity.as_slice());
    // No step of lambda or ratio improves on it by more than the tolerance.
    let e = plant_error(&s, &plant, w.lambda, w.ratio);
    assert!((e - w.error).abs() < 1e-12);
    for (dl, dr) in [(0.02, 0.0), (-0.02, 0.0), (0.0, 0.01), (0.0, -0.01)] {
        let n = plant_error(&s, &plant, w.lambda + dl, w.ratio + dr);
        assert!(n > e - settings.tolerance, "({dl}, {dr}): {n} < {e}");
    }
}

#[test]
fn the_covariance_follows_the_measured_sensitivities() {
    let s = paper_setup();
    let plant = plant(&s, &[1.0; 4]);
    let w = warm_start(start(&s, WarmStartSettings::default()), &plant).unwrap();
    let bounds = mode(&s).bounds();
    let cap = [vec![10.0; 8], vec![1000.0, 0.1]].concat();
    let v0 = DVector::from_vec(w.velocity.clone());
    for i in 0..w.theta.len() {
        // The documented step: 1% of max(|theta_i|, 1), whole steps for T.
        let mut h = 0.01 * w.theta[i].abs().max(1.0);
        if bounds.integer[i] {
            h = h.round().max(1.0);
        }
        let mut stepped = w.theta.clone();
        stepped[i] += h;
        let v = plant.evaluate(&stepped).crossing.unwrap().velocity;
        let sensitivity = (v - &v0).norm() / h;
        let variance = (0.01 / sensitivity).powi(2).min(cap[i]);
        assert!((w.sensitivity[i] / sensitivity - 1.0).abs() < 1e-12, "parameter {i}");
        assert!((w.variance[i] / variance - 1.0).abs() < 1e-12, "parameter {i}");
    }
    let executed: usize = w.rounds.iter().map(|r| r.rollouts).sum();
    assert!(w.rounds.iter().all(|r| r.rollouts == 3 || (r.rollouts == 0 && r.error.is_none())));
    assert_eq!(w.rollouts, executed + w.theta.len());
}

#[test]
fn without_rounds_the_ideal_plan_is_kept() {
    let s = paper_setup();
    let settings = WarmStartSettings { max_rounds: 0, ..WarmStartSettings::default() };
    let w = warm_start(start(&s, settings), &plant(&s, &[1.1, 1.0, 1.0, 1.0])).unwrap();
    let p = plan(&problem(&s, target(&s)), &PlanSettings::default()).unwrap();
    assert_eq!(w.theta, p.theta);
    assert_eq!(w.rollouts, 1 + p.theta.len());
    assert_eq!((w.lambda, w.ratio, w.rounds.len(), w.rounds[0].rollouts), (1.0, 1.0, 1, 1));
}

#[test]
fn the_warm_start_does_not_depend_on_the_thread_count() {
    let s = paper_setup();
    let plant = plant(&s, &[1.05, 1.0, 1.0, 1.0]);
    let run = |threads| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| warm_start(start(&s, WarmStartSettings::default()), &plant).unwrap())
    };
    assert_eq!(run(1), run(3));
}

#[test]
fn ask_tell_rejects_bad_input() {
    let s = paper_setup();
    let mut w = start(&s, WarmStartSettings::default());
    assert_eq!(w.tell(&[]), Err(WarmError::NothingAsked));
    let first = w.ask().unwrap().to_vec();
    assert_eq!(first.len(), 3);
    assert_eq!(w.ask().unwrap(), first.as_slice(), "ask is the same until tell");
    assert_eq!(w.tell(&[None]), Err(WarmError::BatchSize { expected: 3, got: 1 }));
    let short = Some(DVector::zeros(3));
    assert_eq!(
        w.tell(&[None, short, None]),
        Err(WarmError::VelocityLength { index: 1, got: 3, expected: 4 })
    );
    // A non-finite velocity is no crossing; the plan itself must cross.
    let nan = Some(DVector::from_element(4, f64::NAN));
    let e = w.tell(&[nan, None, None]).unwrap_err();
    assert_eq!(e, WarmError::NoCrossing { targets: vec![(0, 0.1)] });
    assert!(e.to_string().contains("does not pass joint 1 through 0.1 rad"), "{e}");
    let outcomes: Vec<Outcome> = first.iter().map(|t| plant(&s, &[1.0; 4]).evaluate(t)).collect();
    w.tell(&crossing_velocities(&outcomes)).unwrap();
    assert_eq!(w.rollouts(), 3);
    assert!(!w.is_done() && w.plan().is_some());
}

#[test]
fn bad_settings_are_named() {
    let s = paper_setup();
    let new = |settings| WarmStart::new(problem(&s, target(&s)), PlanSettings::default(), settings);
    let spread = WarmStartSettings { velocity_spread: 0.0, ..WarmStartSettings::default() };
    assert!(matches!(new(spread), Err(WarmError::BadSetting { what: "velocity_spread", .. })));
    let cap = WarmStartSettings { max_variance: Some(vec![1.0; 3]), ..WarmStartSettings::default() };
    let e = new(cap);
    assert!(matches!(e, Err(WarmError::Length { what: "max_variance", got: 3, expected: 10 })), "{e:?}");
    // At least one target: there is nothing to correct without one.
    let none = PlanProblem::new(s.demo.clone(), vec![]);
    let e = WarmStart::new(none, PlanSettings::default(), WarmStartSettings::default()).unwrap_err();
    assert_eq!(e, WarmError::NoTarget);
    let far = Target { position: 10.0, ..target(&s) };
    let start = WarmStart::new(problem(&s, far), PlanSettings::default(), WarmStartSettings::default());
    let err = start.unwrap().ask().unwrap_err();
    assert!(matches!(err, WarmError::Plan { lambda: 1.0, .. }), "{err}");
    // The base problem's amplitude is where the correction starts.
    let base = PlanProblem { lambda: 1.1, ..problem(&s, target(&s)) };
    let mut start =
        WarmStart::new(base.clone(), PlanSettings::default(), WarmStartSettings::default()).unwrap();
    assert_eq!(start.ask().unwrap()[0], plan(&base, &PlanSettings::default()).unwrap().theta);
}

#[test]
fn a_replayed_state_resumes_bit_identically() {
    let s = paper_setup();
    let plant = plant(&s, &[1.08, 1.3, 0.8, 1.0]);
    let whole = warm_start(start(&s, WarmStartSettings::default()), &plant).unwrap();
    let mut first = start(&s, WarmStartSettings::default());
    for _ in 0..2 {
        let thetas = first.ask().unwrap().to_vec();
        first
            .tell(&crossing_velocities(&thetas.iter().map(|t| plant.evaluate(t)).collect::<Vec<_>>()))
            .unwrap();
    }
    first.ask().unwrap(); // asked, not told: the state holds told batches only
    let json = serde_json::to_string(&first.state()).unwrap();
    let mut resumed = start(&s, WarmStartSettings::default());
    resumed.replay(&serde_json::from_str(&json).unwrap()).unwrap();
    assert_eq!(resumed.rollouts(), first.rollouts());
    assert_eq!(warm_start(resumed, &plant).unwrap(), whole);
    // Another target asks other thetas: the state does not belong to it.
    let other = Target { position: 0.05, ..target(&s) };
    let mut wrong =
        WarmStart::new(problem(&s, other), PlanSettings::default(), WarmStartSettings::default()).unwrap();
    assert_eq!(wrong.replay(&first.state()), Err(WarmError::ReplayMismatch { batch: 0 }));
}

/// Every ask answered by `plant`, by hand, until the warm start is done;
/// `is_done` and `result` say so only at the end.
fn drive(w: &mut WarmStart, plant: &DistortedPlant) {
    loop {
        let thetas = w.ask().unwrap().to_vec();
        if thetas.is_empty() {
            break;
        }
        assert!(!w.is_done() && w.result().is_none());
        let outcomes: Vec<Outcome> = thetas.iter().map(|t| plant.evaluate(t)).collect();
        w.tell(&crossing_velocities(&outcomes)).unwrap();
    }
    assert!(w.is_done());
}

#[test]
fn asked_and_told_by_hand_it_gives_what_warm_start_gives() {
    let s = paper_setup();
    let plant = plant(&s, &[1.08, 1.3, 0.8, 1.0]);
    let mut w = start(&s, WarmStartSettings::default());
    drive(&mut w, &plant);
    let whole = warm_start(start(&s, WarmStartSettings::default()), &plant).unwrap();
    assert_eq!(w.result(), Some(&whole));
    assert_eq!((w.plan().unwrap().theta.as_slice(), w.rollouts()), (whole.theta.as_slice(), whole.rollouts));
    // The reported reward is eq. (7) of the reported error: what the plant
    // gives the reported theta.
    let reward = plant.evaluate(&whole.theta).reward;
    assert!((whole.reward(10.0) / reward - 1.0).abs() < 1e-12, "{} against {reward}", whole.reward(10.0));
    assert!((whole.reward(3.0) - (-3.0 * whole.error).exp()).abs() < 1e-15);
}

/// docs/method.md §4.2: a round executes the trial `u` and its neighbours
/// `u + (lambda_step, 0)`, `u + (0, ratio_step)`: the plans at those
/// amplitudes and asked velocities.
#[test]
fn the_neighbours_are_the_plans_one_step_away_in_lambda_and_in_rho() {
    let s = paper_setup();
    let t = target(&s);
    let mut w = start(&s, WarmStartSettings::default());
    let asked = w.ask().unwrap().to_vec();
    let settings = PlanSettings::default();
    let lambda = plan(&PlanProblem { lambda: 1.0 + 0.02, ..problem(&s, t.clone()) }, &settings).unwrap();
    let mut faster = t.clone();
    faster.velocity[0] = (1.0 + 0.01) * t.velocity[0];
    let rho = plan(&problem(&s, faster), &settings).unwrap();
    assert_eq!(asked[1], lambda.theta);
    assert_eq!(asked[2], rho.theta);
}

/// A trial that executes and does not cross (a round after the first) is a
/// rejected round that cost its rollouts, not an error; only the plan
/// itself must cross.
#[test]
fn a_later_trial_that_does_not_cross_is_a_rejected_round() {
    let s = paper_setup();
    let plant = plant(&s, &[1.08, 1.3, 0.8, 1.0]);
    let mut w = start(&s, WarmStartSettings::default());
    let first = w.ask().unwrap().to_vec();
    w.tell(&crossing_velocities(&first.iter().map(|t| plant.evaluate(t)).collect::<Vec<_>>())).unwrap();
    let second = w.ask().unwrap().len();
    assert_eq!(second, 3);
    w.tell(&vec![None; second]).unwrap();
    drive(&mut w, &plant);
    let r = &w.result().unwrap().rounds[1];
    assert_eq!((r.error, r.accepted, r.rollouts), (None, false, 3));
}

/// docs/method.md §4.2: a trial with no plan (here `rho < 0`, the target
/// joint asked to cross backwards) is a rejected round without a rollout,
/// and the correction goes on: the damping `mu`, divided by 3 by the kept
/// first round, grows tenfold after each rejection until the step
/// `-(J^T J + mu diag(J^T J))^-1 J^T r` stays at `rho > 0`. The told
/// velocities make `J = (0, e_1)` and `r = 3 e_1`, so that the step is
/// `(0, -3 / (1 + mu))` (the trust region of 100 does not clip it).
#[test]
fn trials_without_a_plan_are_rejected_rounds_without_rollouts() {
    let s = paper_setup();
    let t = target(&s);
    let settings =
        WarmStartSettings { max_ratio_change: 100.0, max_rounds: 1, ..WarmStartSettings::default() };
    let mut w = start(&s, settings);
    assert_eq!(w.ask().unwrap().len(), 3);
    let v0 = {
        let mut v = t.velocity.clone();
        v[0] += 3.0;
        v
    };
    let mut v_rho = v0.clone();
    v_rho[0] += 0.01;
    // The forward difference and the residual the warm start takes, with their rounding.
    let (j, r) = ((v_rho[0] - v0[0]) / 0.01, v0[0] - t.velocity[0]);
    w.tell(&[Some(v0.clone()), Some(v0.clone()), Some(v_rho)]).unwrap();
    // The next executed trial: three rollouts at the first rho > 0.
    assert_eq!(w.ask().unwrap().len(), 3);
    w.tell(&[Some(v0.clone()), Some(v0.clone()), Some(v0.clone())]).unwrap();
    let thetas = w.ask().unwrap().len();
    w.tell(&vec![None; thetas]).unwrap();
    let rounds = &w.result().unwrap().rounds;
    let ratio = |k: i32| 1.0 - j * r / (j * j * (1.0 + 1e-3 / 3.0 * 10f64.powi(k)));
    let expected: Vec<f64> = (0..5).map(ratio).collect();
    assert!(expected[..4].iter().all(|r| *r < 0.0) && expected[4] > 0.0, "{expected:?}");
    assert_eq!(rounds.len(), 6, "{rounds:?}");
    for (k, r) in rounds[1..].iter().enumerate() {
        assert_eq!((r.lambda, r.accepted), (1.0, false), "round {k}: {r:?}");
        assert!((r.ratio - expected[k]).abs() < 1e-9, "round {k}: {r:?}, expected ratio {}", expected[k]);
        let executed = k == 4;
        assert_eq!((r.error.is_some(), r.rollouts), (executed, if executed { 3 } else { 0 }), "round {k}");
    }
}

/// Replay restores a fresh warm start only: one already asked (or told) is
/// refused, even for an empty state.
#[test]
fn only_a_fresh_warm_start_replays() {
    let s = paper_setup();
    let mut w = start(&s, WarmStartSettings::default());
    w.ask().unwrap();
    assert_eq!(w.replay(&WarmStartState::default()), Err(WarmError::ReplayMismatch { batch: 0 }));
    let mut fresh = start(&s, WarmStartSettings::default());
    assert_eq!(fresh.replay(&WarmStartState::default()), Ok(()));
}

/// The settings' documented ranges, at their edges: at most 1000 rounds;
/// every variance cap finite and > 0, one per parameter.
#[test]
fn settings_are_checked_at_their_limits() {
    let s = paper_setup();
    let dim = mode(&s).dim();
    let new =
        |settings| WarmStart::new(problem(&s, target(&s)), PlanSettings::default(), settings).map(|_| ());
    let rounds = |max_rounds| WarmStartSettings { max_rounds, ..WarmStartSettings::default() };
    assert_eq!(new(rounds(1000)), Ok(()));
    assert!(matches!(new(rounds(1001)), Err(WarmError::BadSetting { what: "max_rounds", .. })));
    let cap = |v: Vec<f64>| WarmStartSettings { max_variance: Some(v), ..WarmStartSettings::default() };
    assert_eq!(new(cap(vec![0.5; dim])), Ok(()));
    for bad in [0.0, -1.0, f64::INFINITY, f64::NAN] {
        let mut v = vec![0.5; dim];
        v[dim - 1] = bad;
        let e = new(cap(v));
        assert!(matches!(e, Err(WarmError::BadSetting { what: "max_variance", .. })), "cap {bad}: {e:?}");
    }
}

/// Joint 1 through 0.1 rad at twice its speed on the downswing and
/// through -0.2 rad at half its speed on the backswing.
fn two_targets(s: &Setup) -> Vec<Target> {
    let original = s.primitive.trajectory(&uniform_phase(s.t0).unwrap(), 1.0).unwrap();
    let slow = Target::velocity_ratio(&original, s.dt, 0, -0.2, 0.5).unwrap();
    vec![target(s), slow]
}

fn two_target_plant(s: &Setup, gain: &[f64]) -> DistortedPlant {
    let targets = two_targets(s);
    let ideal = IdealRollout::with_targets(mode(s), targets.clone(), 10.0).unwrap();
    DistortedPlant { ideal, target: targets[0].clone(), gain: gain.to_vec() }
}

/// `sqrt(sum_k ||v_k - v*_k||^2)` on `plant` of the plan at amplitude
/// `lambda`, target `k`'s joint asked `ratios[k]` times its velocity,
/// written out from the documented rule.
fn stacked_plant_error(s: &Setup, plant: &DistortedPlant, lambda: f64, ratios: &[f64]) -> f64 {
    let targets = plant.ideal.targets();
    let mut asked = targets.to_vec();
    for (t, r) in asked.iter_mut().zip(ratios) {
        t.velocity[t.joint] *= r;
    }
    let p =
        plan(&PlanProblem { lambda, ..PlanProblem::new(s.demo.clone(), asked) }, &PlanSettings::default())
            .unwrap();
    let crossings = plant.crossings(&p.theta);
    let sq: f64 = crossings
        .iter()
        .zip(targets)
        .map(|(c, t)| (&c.as_ref().expect("crossed").velocity - &t.velocity).norm_squared())
        .sum();
    sq.sqrt()
}

/// Two targets: `u = (lambda, rho_1, rho_2)` is corrected on the stacked
/// residual, each round executes the trial and its three neighbours, and it
/// ends where no step of any entry improves the stacked error.
#[test]
fn two_targets_are_corrected_together_to_a_local_minimum() {
    let s = paper_setup();
    let plant = two_target_plant(&s, &[1.08, 1.3, 0.8, 1.0]);
    let settings = WarmStartSettings::default();
    let start = WarmStart::new(
        PlanProblem::new(s.demo.clone(), two_targets(&s)),
        PlanSettings::default(),
        settings.clone(),
    )
    .unwrap();
    let w = warm_start(start, &plant).unwrap();
    let r0 = &w.rounds[0];
    assert!(r0.accepted && (r0.lambda, r0.ratio, r0.later_ratios.as_slice()) == (1.0, 1.0, &[1.0][..]));
    assert!(w.rounds.iter().all(|r| r.rollouts == 4 || (r.rollouts == 0 && r.error.is_none())));
    let first = r0.error.unwrap();
    assert!(first > 0.05 && w.error < 0.1 * first, "error {first} -> {}", w.error);
    // The reported velocity is both targets' crossing velocities, stacked.
    let stacked: Vec<f64> = plant
        .crossings(&w.theta)
        .iter()
        .flat_map(|c| c.as_ref().unwrap().velocity.iter().copied().collect::<Vec<_>>())
        .collect();
    assert_eq!(stacked, w.velocity);
    let (rho1, rho2) = (w.ratio, w.later_ratios[0]);
    let e = stacked_plant_error(&s, &plant, w.lambda, &[rho1, rho2]);
    assert!((e - w.error).abs() < 1e-12, "{e} vs {}", w.error);
    for (dl, d1, d2) in [
        (0.02, 0.0, 0.0),
        (-0.02, 0.0, 0.0),
        (0.0, 0.01, 0.0),
        (0.0, -0.01, 0.0),
        (0.0, 0.0, 0.01),
        (0.0, 0.0, -0.01),
    ] {
        let n = stacked_plant_error(&s, &plant, w.lambda + dl, &[rho1 + d1, rho2 + d2]);
        assert!(n > e - settings.tolerance, "({dl}, {d1}, {d2}): {n} < {e}");
    }
    // The plant overshoots joint 1 by 8% at both crossings: each target's
    // joint is asked about 1/1.08 of its velocity (0.1% off, measured).
    for rho in [rho1, rho2] {
        assert!((rho * 1.08 - 1.0).abs() < 5e-3, "rho {rho}: {:?}", w.rounds);
    }
    println!(
        "two targets: error {first} -> {} in {} rollouts, u = ({}, {rho1}, {rho2})",
        w.error, w.rollouts, w.lambda
    );
}

/// A trial where one target is not crossed tells `None` for the whole
/// stacked velocity.
#[test]
fn a_missed_target_loses_the_stacked_velocity() {
    let s = paper_setup();
    let mut targets = two_targets(&s);
    targets[1].position = 5.0;
    let ideal = IdealRollout::with_targets(mode(&s), targets, 10.0).unwrap();
    let theta = mode(&s).initial_mean();
    let outcome = ideal.evaluate(&theta);
    assert!(outcome.crossing.is_some() && outcome.later_crossings == vec![None]);
    assert_eq!(crossing_velocities(&[outcome]), vec![None]);
    let both = two_target_plant(&s, &[1.0; 4]);
    let told = crossing_velocities(&[both.evaluate(&theta)]);
    let v = told[0].as_ref().expect("both crossed");
    let c = both.crossings(&theta);
    assert_eq!(v.rows(0, 4), c[0].as_ref().unwrap().velocity.rows(0, 4));
    assert_eq!(v.rows(4, 4), c[1].as_ref().unwrap().velocity.rows(0, 4));
}
