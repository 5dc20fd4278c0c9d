//! The convex phase plan under ideal tracking: velocity targets
//! met on the time samples by the rule of docs/method.md §2.5, several at once, infeasible
//! sets named, the closed-form uniform case, and the fit to `theta`.

use crate::common::paper_setup;
use nalgebra::{DMatrix, DVector};
use phasemp_core::plan::{PlanError, PlanProblem, PlanSettings, path_derivatives, plan};
use phasemp_core::prelude::*;
use std::ops::ControlFlow;

/// A target asking `velocity` of `joint` (0-based) of a 4-joint primitive:
/// the plan reads only that entry, so the others are 0.
fn asked(joint: usize, position: f64, velocity: f64) -> Target {
    let velocity = DVector::from_fn(4, |d, _| if d == joint { velocity } else { 0.0 });
    Target::new(joint, position, velocity)
}

/// The velocity `t` asks of its joint.
fn goal(t: &Target) -> f64 {
    t.velocity[t.joint]
}

/// The Sec. V-A primitive's problem of `targets` (amplitude 1, the paper's mode).
fn problem(s: &crate::common::Setup, targets: &[Target]) -> PlanProblem {
    PlanProblem::new(s.demo.clone(), targets.to_vec())
}

/// The original trajectory (uniform phase of `T0`, `lambda = 1`) and the
/// velocity of joint 0 at its first crossing of `position` on it.
fn original_velocity(s: &crate::common::Setup, position: f64) -> (DMatrix<f64>, f64) {
    let original = s.primitive.trajectory(&uniform_phase(s.t0).unwrap(), 1.0).unwrap();
    let v = first_crossing(&original, s.dt, 0, position).unwrap().unwrap().velocity[0];
    (original, v)
}

/// Velocity of `joint` at its first crossing of `position` on `q` (docs/method.md §2.5).
fn crossing_velocity(q: &DMatrix<f64>, dt: f64, joint: usize, position: f64) -> f64 {
    first_crossing(q, dt, joint, position).unwrap().expect("crosses").velocity[joint]
}

/// The time samples follow the planned rate: `T` is the duration
/// `int dz / sqrt(b)` in steps (within half a step), and the phase advances
/// by `sqrt(b) dt` per step (up to the clock scaling, at most half a step
/// over the whole movement, ~0.1% here, and midpoint interpolation).
fn check_time_samples(p: &phasemp_core::plan::Plan, dt: f64) {
    let rate = |z: f64| {
        let i = p.z_grid.partition_point(|g| *g <= z).clamp(1, p.z_grid.len() - 1);
        let (z0, z1) = (p.z_grid[i - 1], p.z_grid[i]);
        let b = p.b[i - 1] + (p.b[i] - p.b[i - 1]) * (z - z0) / (z1 - z0);
        b.sqrt()
    };
    let mut duration = 0.0;
    for (w, b) in p.z_grid.windows(2).zip(p.b.windows(2)) {
        duration += 2.0 * (w[1] - w[0]) / (b[0].sqrt() + b[1].sqrt());
    }
    let planned = (p.steps - 1) as f64 * dt;
    assert!((planned - duration).abs() <= 0.5 * dt + 1e-9, "T - 1 = {} steps for {duration} s", p.steps - 1);
    for t in 0..p.steps - 1 {
        let step = p.phase[t + 1] - p.phase[t];
        let expected = rate(0.5 * (p.phase[t] + p.phase[t + 1])) * dt;
        assert!((step / expected - 1.0).abs() < 3e-3, "step {t}: {step} vs {expected}");
    }
}

#[test]
fn derivatives_match_finite_differences() {
    let s = paper_setup();
    // Not smaller: the trajectory's own rounding is ~1e-12.
    let h = 1e-2;
    let amplitudes = [
        Amplitude::paper(),
        Amplitude::new(AmplitudeForm::Start, None, &s.primitive).unwrap(),
        Amplitude::new(AmplitudeForm::Start, Some(&[0, 2]), &s.primitive).unwrap(),
        Amplitude::new(AmplitudeForm::Zero, Some(&[1]), &s.primitive).unwrap(),
    ];
    for amplitude in &amplitudes {
        for z in [0.0, 3.3, 47.0, 61.2, 99.9, 100.0] {
            let [q, d1, d2] = path_derivatives(&s.primitive, z, 1.3, amplitude).unwrap();
            let at = |z: f64| s.primitive.trajectory_with(&[z], 1.3, amplitude).unwrap();
            let (lo, mid, hi) = (at(z - h), at(z), at(z + h));
            for d in 0..4 {
                assert!((q[d] - mid[(0, d)]).abs() < 1e-10, "q at {z}: {} vs {}", q[d], mid[(0, d)]);
                let fd1 = (hi[(0, d)] - lo[(0, d)]) / (2.0 * h);
                let fd2 = (hi[(0, d)] - 2.0 * mid[(0, d)] + lo[(0, d)]) / (h * h);
                assert!((d1[d] - fd1).abs() < 1e-6 * (1.0 + fd1.abs()), "q' at {z}: {} vs {fd1}", d1[d]);
                assert!((d2[d] - fd2).abs() < 1e-6 * (1.0 + fd2.abs()), "q'' at {z}: {} vs {fd2}", d2[d]);
            }
        }
    }
}

#[test]
fn without_targets_the_plan_is_the_uniform_phase() {
    let s = paper_setup();
    let p = plan(&problem(&s, &[]), &PlanSettings::default()).unwrap();
    let b0 = (100.0 / ((s.t0 - 1) as f64 * s.dt)).powi(2);
    let worst = p.b.iter().map(|b| (b / b0 - 1.0).abs()).fold(0.0, f64::max);
    assert!(worst < 1e-6, "b deviates from the uniform rate by {worst} (relative)");
    assert_eq!(p.steps, s.t0);
    let uniform = uniform_phase(s.t0).unwrap();
    let dz = p.phase.iter().zip(&uniform).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    assert!(dz < 1e-4, "phase deviates from uniform by {dz}");
    assert!(p.alpha.iter().all(|a| (a - 1.0).abs() < 1e-4), "alpha {:?}", p.alpha);
    assert_eq!(p.theta.len(), 10);
    assert_eq!(p.theta[8], s.t0 as f64);
}

#[test]
fn sec_va_target_is_met_and_far_speed_is_no_worse_than_rwr() {
    let s = paper_setup();
    let (original, v_orig) = original_velocity(&s, 0.1);
    let goal = 2.0 * v_orig;
    let p = plan(&problem(&s, &[asked(0, 0.1, goal)]), &PlanSettings::default()).unwrap();

    // Measured independently on the plan's time samples.
    assert_eq!(p.trajectory.nrows(), p.steps);
    assert_eq!(p.phase.len(), p.steps);
    let v = crossing_velocity(&p.trajectory, s.dt, 0, 0.1);
    let error = (v / goal - 1.0).abs();
    assert!(error < 5e-3, "plan crosses at {v}, target {goal} (error {error})");
    check_time_samples(&p, s.dt);
    let again = s.primitive.trajectory(&p.phase, 1.0).unwrap();
    assert!((&again - &p.trajectory).amax() < 1e-12);

    // RWR multi-phase, as tests/core/experiment.rs runs it.
    let multi = MultiPhaseSettings::default().check(&s.demo).unwrap();
    let rwr_target = Target::velocity_ratio(&original, s.dt, 0, 0.1, 2.0).unwrap();
    let variance = [vec![10.0; 8], vec![1000.0, 0.1]].concat();
    let settings = RwrSettings::new(multi.initial_mean(), variance, 50, 1).with_bounds(multi.bounds());
    let mut rwr = settings.check().unwrap();
    let rwr_target_velocity = rwr_target.velocity.clone();
    let rollout = IdealRollout::new(multi.clone(), rwr_target, 10.0).unwrap();
    optimize(&mut rwr, &rollout, 100, |_, _| ControlFlow::Continue(())).unwrap();
    let rwr_q = multi.trajectory(&rwr.projected_mean()).unwrap();

    let dt = s.dt;
    let timed = |q| Timed { positions: q, dt };
    let plan_cmp = compare(timed(&original), timed(&p.trajectory), 0, 0.1, 1, 0.5).unwrap();
    let rwr_cmp = compare(timed(&original), timed(&rwr_q), 0, 0.1, 1, 0.5).unwrap();
    let (plan_far, rwr_far) = (plan_cmp.peak_speed_far_ratio[0], rwr_cmp.peak_speed_far_ratio[0]);
    let v_rwr = rwr_cmp.optimized.crossing_velocity.as_ref().unwrap()[0];

    // The fitted theta under ideal tracking.
    let fitted = multi.trajectory(&p.theta).unwrap();
    let v_fit = crossing_velocity(&fitted, dt, 0, 0.1);
    let fit_phase = multi.phase(&p.theta).unwrap();
    let ext = |z: &[f64], t: usize| z.get(t).copied().unwrap_or(100.0);
    let fit_error = (0..fit_phase.len().max(p.phase.len()))
        .map(|t| (ext(&fit_phase, t) - ext(&p.phase, t)).abs())
        .fold(0.0, f64::max);
    let fit_cmp = compare(timed(&original), timed(&fitted), 0, 0.1, 1, 0.5).unwrap();
    println!(
        "Sec. V-A: target {goal:.4}; plan {v:.4} (error {error:.2e}, T = {}, {} solves, far x {plan_far:.3}); \
         RWR {v_rwr:.4} (far x {rwr_far:.3}); fitted theta {v_fit:.4} (error {:.2e}, max |dz| {fit_error:.3}, \
         far x {:.3}); theta {:?}",
        p.steps,
        p.solves,
        (v_fit / goal - 1.0).abs(),
        fit_cmp.peak_speed_far_ratio[0],
        p.theta
    );
    // The full reward of docs/method.md §2.5 (every joint's crossing velocity), for the record.
    let full = |q: &DMatrix<f64>| {
        let c = first_crossing(q, dt, 0, 0.1).unwrap().unwrap();
        reward(c.velocity.as_slice(), rwr_target_velocity.as_slice(), 10.0).unwrap()
    };
    println!(
        "docs/method.md §2.5 reward: plan {:.4}, fitted theta {:.4}, RWR {:.4}",
        full(&p.trajectory),
        full(&fitted),
        full(&rwr_q)
    );
    assert!(plan_far <= rwr_far, "far-speed ratio: plan {plan_far}, RWR {rwr_far}");
    // The report of the fit is what an independent evaluation of theta gives.
    assert!((fit_error - p.fit.max_phase_error).abs() < 1e-9);
    assert!((p.fit.achieved[0].unwrap() - v_fit).abs() < 1e-12);
    assert!((p.fit.velocity_error - (v_fit / goal - 1.0).abs()).abs() < 1e-12);
    assert!((p.velocity_error - error).abs() < 1e-12);
    // Anchored at the crossing, theta crosses like the plan.
    assert!(p.fit.anchored);
    assert!(p.fit.velocity_error < 5e-3, "theta crosses at {v_fit}, target {goal}");
}

#[test]
fn two_targets_on_one_joint_are_met_together() {
    let s = paper_setup();
    let (_, fast) = original_velocity(&s, 0.1);
    let (_, back) = original_velocity(&s, -0.2);
    assert!(back < 0.0, "the backswing passes -0.2 rad moving backwards");
    let targets = [asked(0, 0.1, 2.0 * fast), asked(0, -0.2, 0.5 * back)];
    let p = plan(&problem(&s, &targets), &PlanSettings::default()).unwrap();
    check_time_samples(&p, s.dt);
    for c in &targets {
        let v = crossing_velocity(&p.trajectory, s.dt, c.joint, c.position);
        assert!((v / goal(c) - 1.0).abs() < 5e-3, "{c:?}: plan crosses at {v}");
    }
    let multi = MultiPhaseSettings::default().check(&s.demo).unwrap();
    let fitted = multi.trajectory(&p.theta).unwrap();
    let fit: Vec<f64> =
        targets.iter().map(|c| crossing_velocity(&fitted, s.dt, c.joint, c.position)).collect();
    println!(
        "two targets {:?}: plan {:?} (T = {}, {} solves), fitted theta {fit:?} (max |dz| {:.3})",
        targets.iter().map(goal).collect::<Vec<_>>(),
        p.achieved,
        p.steps,
        p.solves,
        p.fit.max_phase_error
    );
    for (c, a) in targets.iter().zip(&p.fit.achieved) {
        assert_eq!(*a, Some(crossing_velocity(&fitted, s.dt, c.joint, c.position)));
    }
    assert!(p.fit.anchored && p.fit.velocity_error < 5e-3, "fitted theta crosses at {fit:?}");
}

/// A target at the second crossing of -0.2 rad (the downswing, moving
/// forwards; the first is the backswing's, moving back) is planned at that
/// passage of the path, and the ideal rollouts measure it there.
#[test]
fn a_target_at_its_second_crossing_is_planned_there() {
    let s = paper_setup();
    let original = s.primitive.trajectory(&uniform_phase(s.t0).unwrap(), 1.0).unwrap();
    let second = |q: &DMatrix<f64>| nth_crossing(q, s.dt, 0, -0.2, 2).unwrap().expect("crosses twice");
    let (back, down) = (crossing_velocity(&original, s.dt, 0, -0.2), second(&original).velocity[0]);
    assert!(back < 0.0 && down > 0.0, "back {back}, down {down}");
    let target = asked(0, -0.2, 1.5 * down).at_crossing(2);
    let p = plan(&problem(&s, std::slice::from_ref(&target)), &PlanSettings::default()).unwrap();
    check_time_samples(&p, s.dt);
    let v = second(&p.trajectory).velocity[0];
    assert!(
        (v / goal(&target) - 1.0).abs() < 5e-3,
        "the plan's second crossing at {v}, asked {}",
        goal(&target)
    );
    assert_eq!(p.achieved, vec![Some(v)]);
    // The fitted theta's rollout meets it at the same crossing.
    let multi = MultiPhaseSettings::default().check(&s.demo).unwrap();
    let rollout = IdealRollout::new(multi.clone(), target.clone(), 10.0).unwrap();
    let fitted = multi.trajectory(&p.theta).unwrap();
    assert_eq!(rollout.crossing(&p.theta).unwrap(), Some(second(&fitted)));
    assert!(p.fit.velocity_error < 5e-3, "{:?}", p.fit);
    // There is no third crossing to plan.
    let third = asked(0, -0.2, down).at_crossing(3);
    let e = plan(&problem(&s, &[third]), &PlanSettings::default()).unwrap_err();
    assert!(matches!(e, PlanError::NoCrossing { index: 0, .. }), "{e}");
    assert!(e.to_string().contains("(crossing 3)") && e.to_string().contains("fewer than 3 times"), "{e}");
}

#[test]
fn infeasible_targets_name_the_offending_constraint() {
    let s = paper_setup();
    let (_, fast) = original_velocity(&s, 0.1);
    let good = asked(0, 0.1, 2.0 * fast);
    let run =
        |targets: &[Target], settings: &PlanSettings| plan(&problem(&s, targets), settings).unwrap_err();
    let defaults = PlanSettings::default();

    // The downswing passes 0.1 rad forwards: no retiming makes it go backwards.
    let backwards = asked(0, 0.1, -fast);
    let e = run(&[good.clone(), backwards], &defaults);
    assert!(matches!(e, PlanError::WrongDirection { index: 1, .. }), "{e}");
    let named = format!("velocity target 2 (joint 1 through 0.1 rad at {} rad/s)", -fast);
    assert!(e.to_string().starts_with(&named), "{e}");

    // A speed limit below the target.
    let limited = PlanSettings { speed_limits: Some(vec![1.5 * fast, 10.0, 10.0, 10.0]), ..defaults.clone() };
    let e = run(std::slice::from_ref(&good), &limited);
    assert!(matches!(e, PlanError::SpeedLimit { index: 0, joint: 0, .. }), "{e}");

    // Two rates at the same point of the path.
    let e = run(&[good.clone(), asked(0, 0.1, 1.5 * fast)], &defaults);
    assert!(matches!(e, PlanError::Conflict { first: 0, second: 1, .. }), "{e}");

    // A position the joint never reaches, a joint that does not exist, a
    // velocity of the wrong length or not finite on another joint.
    let e = run(&[good.clone(), asked(0, 5.0, 2.0 * fast)], &defaults);
    assert!(matches!(e, PlanError::NoCrossing { index: 1, .. }), "{e}");
    let e = run(&[Target { joint: 4, ..good.clone() }], &defaults);
    assert!(matches!(e, PlanError::BadConstraint { index: 0, .. }), "{e}");
    assert!(
        e.to_string().ends_with("(joint 5 through 0.1 rad): joint index 4 out of range for 4 joints"),
        "{e}"
    );
    let short = Target { velocity: DVector::from_element(3, 2.0 * fast), ..good.clone() };
    let e = run(&[short], &defaults);
    assert!(e.to_string().contains("velocity has 3 entries, expected one per joint (4)"), "{e}");
    let mut nan = good.clone();
    nan.velocity[2] = f64::NAN;
    let e = run(&[good.clone(), nan], &defaults);
    assert!(matches!(e, PlanError::BadConstraint { index: 1, .. }), "{e}");
    assert!(e.to_string().contains("velocity of joint 3 is not finite"), "{e}");
    // The other entries do not change the plan.
    let mut other = good.clone();
    other.velocity[1] = 0.3;
    let plan_of = |t: &Target| plan(&problem(&s, std::slice::from_ref(t)), &defaults).unwrap();
    assert_eq!(plan_of(&other), plan_of(&good));

    // Joint 0 turns around (q' = 0, q'' != 0) where no retiming keeps its
    // acceleration under 1e-3 rad/s^2 above the minimum phase rate: the
    // solver proves it, with or without a target.
    let tiny = PlanSettings { accel_limits: Some(vec![1e-3, 10.0, 10.0, 10.0]), ..defaults.clone() };
    let e = run(&[], &tiny);
    assert!(matches!(e, PlanError::Infeasible { target: None, .. }), "{e}");
    let e = run(&[good], &tiny);
    assert!(
        matches!(e, PlanError::AccelLimit { index: 0, .. } | PlanError::Infeasible { target: Some(0), .. }),
        "{e}"
    );
}

#[test]
fn generous_limits_are_respected_and_bad_settings_rejected() {
    let s = paper_setup();
    let (_, fast) = original_velocity(&s, 0.1);
    let good = asked(0, 0.1, 2.0 * fast);
    let one = problem(&s, std::slice::from_ref(&good));
    // Limits below the original's peaks (no target): the plan slows down
    // where they bite and keeps to them on its samples, up to sampling.
    let (original, _) = original_velocity(&s, 0.1);
    let peak_speed = velocities(&original, s.dt).unwrap().column(0).amax();
    let accel = |q: &DMatrix<f64>| {
        let v = velocities(q, s.dt).unwrap();
        velocities(&v, s.dt).unwrap().column(0).amax()
    };
    let peak_accel = accel(&original);
    let (speed_limit, accel_limit) = (0.8 * peak_speed, 0.8 * peak_accel);
    let settings = PlanSettings {
        speed_limits: Some(vec![speed_limit, 10.0, 10.0, 10.0]),
        accel_limits: Some(vec![accel_limit, f64::INFINITY, f64::INFINITY, f64::INFINITY]),
        ..PlanSettings::default()
    };
    let p = plan(&problem(&s, &[]), &settings).unwrap();
    let speed = velocities(&p.trajectory, s.dt).unwrap().column(0).amax();
    println!(
        "limits: speed {speed} <= {speed_limit}, accel {} <= {accel_limit}, T = {}",
        accel(&p.trajectory),
        p.steps
    );
    assert!(speed <= speed_limit * 1.005, "peak speed {speed}, limit {speed_limit}");
    assert!(
        accel(&p.trajectory) <= accel_limit * 1.02,
        "peak accel {}, limit {accel_limit}",
        accel(&p.trajectory)
    );
    assert!(p.steps > s.t0, "slower: T = {}", p.steps);
    // Doubling the crossing speed needs more acceleration than that: the
    // solver proves it and names the target.
    let accel_only = PlanSettings { speed_limits: None, ..settings.clone() };
    let e = plan(&one, &accel_only).unwrap_err();
    assert!(matches!(e, PlanError::Infeasible { target: Some(0), .. }), "{e}");
    // Under a speed limit above the target, the target holds.
    let fine = PlanSettings {
        speed_limits: Some(vec![1.2 * goal(&good), 10.0, 10.0, 10.0]),
        accel_limits: None,
        ..settings
    };
    let p = plan(&one, &fine).unwrap();
    let v = crossing_velocity(&p.trajectory, s.dt, 0, 0.1);
    assert!((v / goal(&good) - 1.0).abs() < 5e-3, "plan crosses at {v}, target {}", goal(&good));

    for bad in [
        PlanSettings { grid: 2, ..PlanSettings::default() },
        PlanSettings { min_rate_ratio: 0.0, ..PlanSettings::default() },
        PlanSettings { accel_weight: -1.0, ..PlanSettings::default() },
        PlanSettings { rate_weight: 0.0, smooth_weight: 0.0, ..PlanSettings::default() },
        PlanSettings { speed_limits: Some(vec![0.0; 4]), ..PlanSettings::default() },
        PlanSettings { refine_iterations: 1001, ..PlanSettings::default() },
    ] {
        assert!(matches!(bad.check(), Err(PlanError::BadSetting { .. })), "{bad:?}");
    }
    assert_eq!(PlanSettings { refine_iterations: 1000, ..PlanSettings::default() }.check(), Ok(()));
    let short = PlanSettings { speed_limits: Some(vec![1.0; 3]), ..PlanSettings::default() };
    let e = plan(&one, &short).unwrap_err();
    assert!(matches!(e, PlanError::LimitLength { got: 3, expected: 4, .. }), "{e}");
    // The amplitude is the problem's: finite, non-zero and within the mode's bounds.
    for lambda in [f64::NAN, 0.0, 2e3] {
        let e = plan(&PlanProblem { lambda, ..one.clone() }, &PlanSettings::default()).unwrap_err();
        assert!(matches!(e, PlanError::BadProblem { what: "lambda", .. }), "{e}");
    }
}

mod robustness {
    use super::*;
    use proptest::prelude::*;

    fn any_value() -> impl Strategy<Value = f64> {
        prop_oneof![
            4 => -3.0..3.0f64,
            1 => Just(0.0),
            1 => Just(f64::NAN),
            1 => Just(f64::INFINITY),
            1 => any::<f64>(),
        ]
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

        #[test]
        fn random_targets_and_settings_never_panic(
            targets in proptest::collection::vec((0usize..3, any_value(), any_value()), 0..4),
            grid in 0usize..300, lambda in any_value(), min_rate in any_value(),
            limit in proptest::option::of(any_value()), hold in any_value(), dt in any_value(),
        ) {
            let demo = DMatrix::from_fn(100, 2, |t, j| (t as f64 * 0.05 + j as f64).sin());
            let primitive = Primitive::fit(&demo, &FitSettings::default()).unwrap().primitive;
            let targets: Vec<Target> = targets
                .into_iter()
                .map(|(joint, position, velocity)| {
                    let velocity = DVector::from_fn(2, |d, _| if d == joint { velocity } else { 0.0 });
                    Target::new(joint, position, velocity)
                })
                .collect();
            let settings = PlanSettings {
                grid,
                min_rate_ratio: min_rate,
                speed_limits: limit.map(|l| vec![l; 2]),
                accel_limits: limit.map(|l| vec![10.0 * l; 2]),
                hold_steps: hold,
                refine_iterations: 2,
                ..PlanSettings::default()
            };
            for dt in [dt, 0.01] {
                let Ok(demo) = FittedDemo::new(primitive.clone(), dt, 100) else { continue };
                let problem = PlanProblem { lambda, ..PlanProblem::new(demo, targets.clone()) };
                if let Ok(p) = plan(&problem, &settings) {
                    prop_assert!(p.phase.iter().all(|z| z.is_finite()));
                    prop_assert_eq!(p.phase.len(), p.steps);
                    prop_assert!(p.b.iter().all(|b| b.is_finite() && *b > 0.0));
                }
            }
        }
    }
}

#[test]
fn a_duration_term_shortens_the_movement_and_t_max_bounds_it() {
    let s = paper_setup();
    let faster = PlanSettings { duration_weight: 1.0, ..PlanSettings::default() };
    let p = plan(&problem(&s, &[]), &faster).unwrap();
    assert!(p.steps < s.t0, "T = {} with a duration term", p.steps);
    assert!(matches!(
        PlanSettings { duration_weight: f64::NAN, ..PlanSettings::default() }.check(),
        Err(PlanError::BadSetting { what: "duration_weight", .. })
    ));
    let short = PlanProblem {
        mode: MultiPhaseSettings { t_max: Some(s.t0 - 100), ..MultiPhaseSettings::default() },
        ..problem(&s, &[])
    };
    let e = plan(&short, &PlanSettings::default()).unwrap_err();
    assert!(matches!(e, PlanError::TooLong { steps, max } if steps == s.t0 && max == s.t0 - 100), "{e}");
}
