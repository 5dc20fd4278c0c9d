//! Arm rollouts for RWR: the Sec. V-B evaluator (docs/arm.md §4), on the
//! compressed, fitted original putt.

use std::ops::ControlFlow;
use std::sync::{Arc, OnceLock};

use biorob_sim::{
    ArmModel, ArmRollout, ArmRolloutSettings, DemoConfig, Executed, NJ, RolloutError, StopCondition,
    TrackOptions, demonstration, executed_crossing, link_matrix, original_trajectory,
};
use nalgebra::DMatrix;
use phasemp_core::crossing::Crossing;
use phasemp_core::params::{MultiPhase, MultiPhaseSettings, Parameterization};
use phasemp_core::presets::SEC_V_B;
use phasemp_core::primitive::{FitSettings, FittedDemo, Primitive};
use phasemp_core::reward::Target;
use phasemp_core::rollout::{Evaluator, Outcome, Status};
use phasemp_core::rwr::{Rwr, RwrSettings};
use phasemp_core::spline::{Sampled, compress};

const RATE: f64 = 480.0;
/// Samples of the compressed original, `T0`.
const T0: usize = 500;

/// The model and the executed original putt, built once for all tests.
fn fixture() -> &'static (Arc<ArmModel>, Executed) {
    static F: OnceLock<(Arc<ArmModel>, Executed)> = OnceLock::new();
    F.get_or_init(|| {
        let model = Arc::new(ArmModel::load_default().expect("shipped model loads"));
        let original = original_trajectory(&model, &DemoConfig::default()).expect("original");
        (model, original)
    })
}

/// The paper's Sec. V-B on the executed original, from the core's pieces.
struct Setup {
    /// The executed original's first crossing of 0.1 rad by joint 1 (`v_orig`).
    original_crossing: Crossing,
    /// The original compressed to `T0` samples.
    compressed: Sampled,
    /// The multi-phase mode of the primitive fitted to `compressed`.
    param: MultiPhase,
    /// `ratio x v_orig` on joint 1, `v_orig` on the others.
    target: Target,
}

/// Compresses the executed original to `T0 = 500` samples, fits the
/// primitive (`N = 20`, `h_psi = 100`), builds the multi-phase mode
/// (`M = 9`) and the target: joint 1 through 0.1 rad at `ratio` times the
/// velocity measured on the executed link angles at their own rate.
fn setup(ratio: f64) -> Setup {
    let original = &fixture().1;
    let link = link_matrix(original);
    let target = Target::velocity_ratio(&link, 1.0 / original.rate_hz, 0, 0.1, ratio).expect("target");
    let original_crossing = executed_crossing(original, 0, 0.1).unwrap().expect("the original crosses");
    let compressed = compress(&link, original.rate_hz, T0).expect("compress");
    let fit = Primitive::fit(&compressed.positions, &FitSettings::default()).expect("fit");
    let demo = FittedDemo::new(fit.primitive, compressed.dt, T0).expect("fitted demonstration");
    let param = MultiPhaseSettings::default().check(&demo).expect("mode");
    Setup { original_crossing, compressed, param, target }
}

fn rollout(setup: &Setup, settings: ArmRolloutSettings) -> ArmRollout<MultiPhase> {
    ArmRollout::new(setup.param.clone(), fixture().0.clone(), setup.target.clone(), settings)
        .expect("rollout")
}

/// docs/method.md §2.5 by hand: the first `t` with `(q_t - p)(q_{t+1} - p) <= 0`,
/// `q_t != q_{t+1}`, and the forward difference of every joint there.
fn crossing_by_hand(q: &[[f64; NJ]], rate: f64, joint: usize, p: f64) -> Option<(usize, [f64; NJ])> {
    let t = (0..q.len() - 1)
        .find(|&t| (q[t][joint] - p) * (q[t + 1][joint] - p) <= 0.0 && q[t][joint] != q[t + 1][joint])?;
    Some((t, std::array::from_fn(|j| (q[t + 1][j] - q[t][j]) * rate)))
}

fn matrix_rows(m: &DMatrix<f64>) -> Vec<[f64; NJ]> {
    (0..m.nrows()).map(|i| std::array::from_fn(|j| m[(i, j)])).collect()
}

#[test]
fn setup_measures_v_orig_on_the_executed_original_at_480_hz() {
    let original = &fixture().1;
    let s = setup(0.5);
    let (t, v) = crossing_by_hand(&original.link, RATE, 0, 0.1).expect("the original crosses 0.1 rad");
    assert_eq!(s.original_crossing.index, t);
    assert_eq!(original.rate_hz, RATE);
    for (j, &v) in v.iter().enumerate() {
        assert!((s.original_crossing.velocity[j] - v).abs() < 1e-12);
        let want = if j == 0 { 0.5 * v } else { v };
        assert!((s.target.velocity[j] - want).abs() < 1e-12, "joint {}", j + 1);
    }
    assert_eq!((s.target.joint, s.target.position), (0, 0.1));
    // docs/method.md §2.6: T0 = 500 samples from the first to the last, dt = (n-1)/f/(T0-1).
    assert_eq!(s.compressed.positions.shape(), (500, NJ));
    assert!((s.compressed.dt - 5958.0 / RATE / 499.0).abs() < 1e-15);
    assert_eq!(s.param.initial_mean()[8], 500.0);
    // The ratio only changes the target joint.
    let d = setup(2.0);
    assert!((d.target.velocity[0] - 4.0 * s.target.velocity[0]).abs() < 1e-12);
    assert_eq!(d.target.velocity.rows(1, 3), s.target.velocity.rows(1, 3));
}

/// At `mu_0` the desired trajectory is the fitted reproduction of the
/// original, so the executed crossing should be that reproduction's ideal
/// crossing changed by one more pass through the arm, as the original is
/// the demonstration changed by one pass: the same lag and about the same
/// velocity gain.
#[test]
fn at_the_initial_mean_the_arm_reproduces_the_original_crossing_up_to_the_fit() {
    let original = &fixture().1;
    let s = setup(1.0);
    let r = rollout(&s, ArmRolloutSettings::default());
    let mu0 = s.param.initial_mean();
    let run = r.run(&mu0).unwrap().expect("finite");
    assert_eq!(run.outcome.status, Status::Crossed);
    assert!(!run.flagged(), "{:?}", run.executed.status);
    let c = run.outcome.crossing.clone().unwrap();

    // One pass through the arm: demonstration -> original.
    let demo = demonstration(&DemoConfig::default()).unwrap();
    let (t_demo, v_demo) = crossing_by_hand(demo.positions(), RATE, 0, 0.1).unwrap();
    let (t_orig, v_orig) = crossing_by_hand(&original.link, RATE, 0, 0.1).unwrap();
    let lag = (t_orig as f64 - t_demo as f64) / RATE;
    let gain = v_orig[0] / v_demo[0];
    assert!(lag > 0.0, "the arm lags");

    // The reproduction under ideal tracking: the desired trajectory itself.
    assert_eq!(run.desired.positions().len(), original.len(), "T0 decompresses to the original's length");
    let (t_fit, v_fit) = crossing_by_hand(run.desired.positions(), RATE, 0, 0.1).unwrap();

    // The second pass lags like the first, within one original lag.
    let lag_mu0 = c.time - t_fit as f64 / RATE;
    assert!(lag_mu0 > 0.0 && (lag_mu0 - lag).abs() <= lag, "lag {lag_mu0} vs {lag}");
    // Its velocity gain agrees with the first pass's within half of the
    // gain's own effect |gain - 1|.
    let gain_mu0 = c.velocity[0] / v_fit[0];
    assert!(
        (gain_mu0 - gain).abs() <= 0.5 * (gain - 1.0).abs(),
        "gain {gain_mu0} at mu_0 vs {gain} for the original"
    );
    // So relative to the original, only the fit's own smoothing remains.
    let fit_loss = v_fit[0] / v_demo[0];
    let rel = c.velocity[0] / v_orig[0];
    assert!((rel - fit_loss).abs() <= 0.5 * (gain - 1.0).abs(), "v/v_orig {rel} vs fit {fit_loss}");
    // The reward is that of docs/method.md §2.5, from the velocity of every joint.
    let err = (&c.velocity - &s.target.velocity).norm();
    assert!((run.outcome.reward - (-10.0 * err).exp()).abs() < 1e-15);
    // The evaluator gives the same outcome.
    assert_eq!(r.evaluate(&mu0), run.outcome);
}

#[test]
fn an_early_stopped_rollout_has_the_full_rollouts_crossing() {
    let s = setup(2.0);
    let early = rollout(&s, ArmRolloutSettings::default());
    let full = rollout(&s, ArmRolloutSettings::default().with_early_stop(None));
    let mut fast = s.param.initial_mean();
    fast[8] = 420.0; // a faster, higher putt than the demonstration
    fast[9] = 1.2;
    for theta in [s.param.initial_mean(), fast] {
        let a = early.run(&theta).unwrap().unwrap();
        let b = full.run(&theta).unwrap().unwrap();
        assert!(a.executed.status.stopped_early && !b.executed.status.stopped_early);
        let c = a.outcome.crossing.clone().expect("crosses");
        assert_eq!(a.executed.len(), c.index + 2 + early.settings().early_stop.unwrap());
        assert_eq!(b.executed.len(), b.desired.positions().len());
        assert_eq!(a.outcome, b.outcome, "bit-identical crossing and reward");
        let n = a.executed.len();
        assert_eq!(a.executed.link[..], b.executed.link[..n], "the early rollout is a prefix");
        // The crossing is on the executed link angles at 480 Hz.
        let (t, v) = crossing_by_hand(&b.executed.link, RATE, 0, 0.1).unwrap();
        assert_eq!(c.index, t);
        assert_eq!(c.time, t as f64 / RATE);
        assert_eq!(c.velocity.as_slice(), &v[..]);
        assert_eq!(executed_crossing(&b.executed, 0, 0.1).unwrap(), Some(c));
    }
}

#[test]
fn a_theta_that_never_reaches_the_position_gives_no_crossing_and_reward_0() {
    let s = setup(2.0);
    let r = rollout(&s, ArmRolloutSettings::default());
    // lambda scales the whole trajectory: the putt peaks near 0.4 rad, so a
    // tenth of it stays far below 0.1 rad.
    let mut theta = s.param.initial_mean();
    theta[9] = 0.1;
    let peak = |q: &[[f64; NJ]]| q.iter().map(|q| q[0]).fold(f64::NEG_INFINITY, f64::max);
    let run = r.run(&theta).unwrap().unwrap();
    assert!(peak(run.desired.positions()) < 0.05);
    assert_eq!(run.outcome, Outcome::uncrossed(Status::NoCrossing));
    assert!(!run.executed.status.stopped_early, "ran to the end looking for the crossing");
    assert_eq!(run.executed.len(), run.desired.positions().len());
    assert!(peak(&run.executed.link) < 0.1);
    assert_eq!(r.evaluate(&theta), run.outcome);
}

#[test]
fn a_flagged_rollout_keeps_its_reward_and_is_counted() {
    let s = setup(2.0);
    let r = rollout(&s, ArmRolloutSettings::default());
    // The 12.4 s putt squeezed into T = 20 samples (0.47 s): joint 1's
    // torque saturates.
    let mut theta = s.param.initial_mean();
    theta[8] = 20.0;
    let run = r.run(&theta).unwrap().unwrap();
    assert!(run.flagged());
    assert!(run.executed.status.saturated_steps[0] > 0);
    assert_eq!(run.outcome.status, Status::Crossed);
    let c = run.outcome.crossing.clone().unwrap();
    assert_eq!(run.outcome, Outcome::from_crossing(Some(c), &s.target, 10.0));
    assert!(run.outcome.reward > 0.0);
    let copy = r.clone();
    assert_eq!(copy.flag_counts(), r.flag_counts(), "a clone starts at the current counts");
    assert_eq!(copy.evaluate(&theta), run.outcome);
    assert_eq!(copy.flag_counts().tracked, 2, "and counts on its own");
    let counts = r.take_flag_counts();
    assert_eq!((counts.tracked, counts.flagged, counts.saturated, counts.non_finite), (1, 1, 1, 0));
    assert_eq!(r.flag_counts().tracked, 0, "take resets");
}

#[test]
fn bad_theta_and_settings_are_errors_not_panics() {
    let s = setup(2.0);
    let r = rollout(&s, ArmRolloutSettings::default());
    assert!(matches!(r.evaluate(&[1.0; 3]).status, Status::Failed(_)));
    let mut theta = s.param.initial_mean();
    theta[8] = f64::NAN;
    assert!(matches!(r.evaluate(&theta).status, Status::Failed(_)));
    assert_eq!(r.flag_counts().tracked, 0, "nothing reached the tracker");

    let model = fixture().0.clone();
    let bad = |settings: ArmRolloutSettings| {
        matches!(
            ArmRollout::new(s.param.clone(), model.clone(), s.target.clone(), settings),
            Err(RolloutError::Settings(_))
        )
    };
    assert!(bad(ArmRolloutSettings::default().with_desired_rate(0.0)));
    assert!(bad(ArmRolloutSettings::default().with_beta(-1.0)));
    let stop = TrackOptions { stop: StopCondition::AtTime(1.0), ..Default::default() };
    assert!(bad(ArmRolloutSettings::default().with_track(stop)));
    // A three-joint primitive does not fit the four-joint arm.
    let three = DMatrix::from_fn(100, 3, |t, d| (t as f64 * 0.03 + d as f64).sin());
    let p = Primitive::fit(&three, &FitSettings::default()).unwrap().primitive;
    let param = MultiPhaseSettings::default().check(&FittedDemo::new(p, 0.01, 100).unwrap()).unwrap();
    assert!(matches!(
        ArmRollout::new(param, model, s.target.clone(), ArmRolloutSettings::default()),
        Err(RolloutError::Settings(_))
    ));
    let json = r#"{"early_stop": null, "beta": 5.0}"#;
    let parsed: ArmRolloutSettings = serde_json::from_str(json).unwrap();
    assert_eq!(parsed, ArmRolloutSettings::default().with_early_stop(None).with_beta(5.0));
    assert!(serde_json::from_str::<ArmRolloutSettings>(r#"{"beta2": 1}"#).is_err());
}

fn bits(rwr: &Rwr) -> Vec<u64> {
    let history = rwr.history().iter().flat_map(|h| [h.mean_reward, h.std_reward, h.max_reward]);
    rwr.mean().iter().chain(rwr.cov().iter()).copied().chain(history).map(f64::to_bits).collect()
}

/// Two RWR iterations of 6 arm rollouts each, on a rayon pool of `threads`.
fn tiny_run(threads: usize) -> (Vec<u64>, Vec<Outcome>) {
    let s = setup(2.0);
    let r = rollout(&s, ArmRolloutSettings::default());
    let settings = RwrSettings::new(s.param.initial_mean(), SEC_V_B.variance(s.param.m()), 6, 7)
        .with_bounds(s.param.bounds());
    let mut rwr = settings.check().unwrap();
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    let mut outcomes = Vec::new();
    pool.install(|| {
        phasemp_core::driver::optimize(&mut rwr, &r, 2, |_, report| {
            assert_eq!(report.failed + report.non_finite, 0);
            ControlFlow::Continue(())
        })
        .unwrap();
        // The final mean, evaluated inside the pool too.
        outcomes = phasemp_core::driver::evaluate_all(&r, &[rwr.projected_mean()]);
    });
    assert_eq!(rwr.iteration(), 2);
    assert_eq!(r.flag_counts().tracked, 2 * 7 + 1, "samples and mean of each iteration, final mean");
    (bits(&rwr), outcomes)
}

#[test]
fn a_tiny_rwr_run_is_bit_identical_on_one_and_two_threads() {
    let (one, o1) = tiny_run(1);
    let (two, o2) = tiny_run(2);
    assert_eq!(one, two);
    assert_eq!(o1, o2);
    let crossing: &Crossing = o1[0].crossing.as_ref().expect("the updated mean still crosses");
    assert!(crossing.velocity.iter().all(|v| v.is_finite()));
}

#[test]
fn link_matrix_has_one_row_per_sample() {
    let original = &fixture().1;
    let m = link_matrix(original);
    assert_eq!(m.shape(), (original.len(), NJ));
    assert_eq!(matrix_rows(&m), original.link);
}

#[test]
fn arm_rollouts_can_be_shared_across_threads() {
    fn send_sync<T: Send + Sync>() {}
    send_sync::<ArmRollout<MultiPhase>>();
}

/// Two targets on the arm: the rollout runs until the later crossing (and
/// its early-stop samples), and the reward is eq. (7) over both executed
/// crossing velocities, found here by hand on the executed link angles.
#[test]
fn two_targets_are_both_measured_on_the_executed_movement() {
    let s = setup(2.0);
    let link = link_matrix(&fixture().1);
    let backswing =
        Target::velocity_ratio(&link, 1.0 / RATE, 0, -0.2, 0.5).expect("the original passes -0.2 rad");
    let settings = ArmRolloutSettings::default();
    let extra = settings.early_stop.unwrap();
    let both = ArmRollout::with_targets(
        s.param.clone(),
        fixture().0.clone(),
        vec![s.target.clone(), backswing.clone()],
        settings,
    )
    .unwrap();
    let run = both.run(&s.param.initial_mean()).unwrap().expect("finite");
    let q = &run.executed.link;
    let (t_down, v_down) = crossing_by_hand(q, RATE, 0, 0.1).expect("the downswing crosses 0.1 rad");
    let (t_back, v_back) = crossing_by_hand(q, RATE, 0, -0.2).expect("the backswing crosses -0.2 rad");
    assert!(t_back < t_down);
    assert_eq!(q.len(), t_down + 2 + extra, "stopped {extra} samples after the later crossing");
    let sq = |v: [f64; NJ], t: &Target| (0..NJ).map(|j| (v[j] - t.velocity[j]).powi(2)).sum::<f64>();
    let expected = (-10.0 * (sq(v_down, &s.target) + sq(v_back, &backswing)).sqrt()).exp();
    assert_eq!(run.outcome.status, Status::Crossed);
    assert!(
        (run.outcome.reward - expected).abs() <= 1e-12 * expected,
        "{} vs {expected}",
        run.outcome.reward
    );
    assert_eq!(run.outcome.crossing.as_ref().unwrap().index, t_down, "the first target's crossing");
}

/// A target at the second crossing of -0.2 rad (the downswing; the
/// backswing passes it first): the rollout runs until that crossing and its
/// early-stop samples, and is rewarded there, found by hand as the second
/// interval that crosses (no executed sample lands exactly on -0.2 rad).
#[test]
fn a_target_at_its_second_crossing_is_measured_and_stopped_there() {
    let s = setup(2.0);
    let link = link_matrix(&fixture().1);
    let unset = Target::new(0, -0.2, nalgebra::DVector::zeros(0)).at_crossing(2);
    let downswing = unset.with_ratio_of(&link, 1.0 / RATE, 1.5).expect("the original passes -0.2 rad twice");
    let settings = ArmRolloutSettings::default();
    let extra = settings.early_stop.unwrap();
    let rollout =
        ArmRollout::with_targets(s.param.clone(), fixture().0.clone(), vec![downswing.clone()], settings)
            .unwrap();
    let run = rollout.run(&s.param.initial_mean()).unwrap().expect("finite");
    let q = &run.executed.link;
    let (t_back, _) = crossing_by_hand(q, RATE, 0, -0.2).expect("the backswing crosses -0.2 rad");
    assert!(q.iter().all(|x| x[0] != -0.2));
    let (t, v) = crossing_by_hand(&q[t_back + 1..], RATE, 0, -0.2).expect("the downswing crosses -0.2 rad");
    let t_down = t_back + 1 + t;
    assert!(v[0] > 0.0, "the downswing moves forwards: {v:?}");
    assert_eq!(q.len(), t_down + 2 + extra, "stopped {extra} samples after the second crossing");
    let c = run.outcome.crossing.as_ref().expect("crossed");
    assert_eq!(c.index, t_down);
    let sq: f64 = (0..NJ).map(|j| (v[j] - downswing.velocity[j]).powi(2)).sum();
    assert!((run.outcome.reward - (-10.0 * sq.sqrt()).exp()).abs() < 1e-12, "{:?}", run.outcome);
}
