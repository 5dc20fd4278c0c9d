use crate::common::{direct_row, max_abs_diff, paper_setup};
use nalgebra::DMatrix;
use phasemp_core::crossing::first_crossing;
use phasemp_core::params::{
    MultiPhaseSettings, ParamError, Parameterization, ShapeOffsetSettings, ShapeOnly, UniformPhaseSettings,
    check_step_range,
};
use phasemp_core::phase::uniform_phase;
use phasemp_core::primitive::AmplitudeForm;
use phasemp_core::primitive::FittedDemo;
use phasemp_core::reward::Target;
use phasemp_core::rollout::{Evaluator, IdealRollout, Status};
use rand::{RngExt, SeedableRng};

#[test]
fn multi_phase_has_the_papers_parameters_and_bounds() {
    let s = paper_setup();
    let mp = MultiPhaseSettings::default().check(&s.demo).unwrap();
    let names = mp.names();
    assert_eq!(names.len(), 10);
    assert_eq!((names[0].as_str(), names[7].as_str()), ("alpha_2", "alpha_9"));
    assert_eq!((names[8].as_str(), names[9].as_str()), ("T", "lambda"));
    assert_eq!(mp.initial_mean(), vec![1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 500.0, 1.0]);
    let b = mp.bounds();
    assert!(b.lower[..8].iter().all(|v| *v == 1e-3) && b.upper[..8].iter().all(|v| v.is_infinite()));
    assert_eq!((b.lower[8], b.upper[8], b.integer[8]), (10.0, 10000.0, true));
    assert_eq!((b.lower[9], b.upper[9]), (1e-3, 1e3));
    let unpacked = mp.unpack(&[2.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 3.0, 612.4, 0.8]).unwrap();
    assert_eq!(unpacked.alpha, vec![1.0, 2.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 3.0]);
    assert_eq!((unpacked.steps, unpacked.lambda), (612, 0.8));
}

#[test]
fn the_initial_mean_reproduces_the_fitted_movement() {
    let s = paper_setup();
    let original = s.primitive.trajectory(&uniform_phase(s.t0).unwrap(), 1.0).unwrap();
    let mp = MultiPhaseSettings::default().check(&s.demo).unwrap();
    assert!((mp.trajectory(&mp.initial_mean()).unwrap() - &original).amax() < 1e-9);
    let up = UniformPhaseSettings::default().check(&s.demo).unwrap();
    assert_eq!(up.trajectory(&up.initial_mean()).unwrap(), original);
    let so = ShapeOnly::new(&s.demo).unwrap();
    assert!((so.trajectory(&so.initial_mean()).unwrap() - &original).amax() < 1e-9);
    assert_eq!(so.names().len(), 80);
    assert_eq!(so.names()[20], "w[1,2]");
}

#[test]
fn amplitude_and_duration_do_what_they_say() {
    let s = paper_setup();
    let mp = MultiPhaseSettings::default().check(&s.demo).unwrap();
    let mut theta = mp.initial_mean();
    let base = mp.trajectory(&theta).unwrap();
    theta[9] = 1.7;
    assert!((mp.trajectory(&theta).unwrap() - &base * 1.7).amax() < 1e-12);
    theta[8] = 731.0;
    assert_eq!(mp.trajectory(&theta).unwrap().nrows(), 731);
    assert_eq!(mp.phase(&theta).unwrap().len(), 731);
}

#[test]
fn halving_t_of_the_uniform_phase_doubles_the_speed() {
    let s = paper_setup();
    let up = UniformPhaseSettings::default().check(&s.demo).unwrap();
    let slow = up.first_crossing(&[500.0], 0, 0.1).unwrap().unwrap();
    let fast = up.first_crossing(&[250.0], 0, 0.1).unwrap().unwrap();
    // z advances 100/249 per step instead of 100/499: about twice the speed.
    let ratio = fast.velocity[0] / slow.velocity[0];
    assert!((ratio - 499.0 / 249.0).abs() < 0.05, "{ratio}");
    assert!((fast.time / slow.time - 0.5).abs() < 0.02);
}

#[test]
fn the_uniform_phase_is_t_evenly_spaced_phases() {
    let s = paper_setup();
    let up = UniformPhaseSettings::default().check(&s.demo).unwrap();
    assert_eq!(up.names(), ["T"]);
    let z = up.phase(&[250.0]).unwrap();
    assert_eq!(z.len(), 250);
    let step = 100.0 / 249.0;
    assert!(z.iter().enumerate().all(|(t, z)| (z - t as f64 * step).abs() < 1e-12));
}

/// The screened scan of a rollout must find exactly the crossing of the
/// full trajectory, including positions the movement only grazes.
#[test]
fn fast_crossings_equal_crossings_of_the_full_trajectory() {
    let s = paper_setup();
    let mp = MultiPhaseSettings::default().check(&s.demo).unwrap();
    let up = UniformPhaseSettings::default().check(&s.demo).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(42);
    let original = mp.trajectory(&mp.initial_mean()).unwrap();
    let extremes = [original.column(0).max(), original.column(0).min(), original[(0, 0)]];
    for i in 0..700 {
        let mut theta: Vec<f64> = (0..8).map(|_| rng.random_range(0.001..12.0)).collect();
        theta.push(rng.random_range(20.0..1500.0f64).round());
        // A negative amplitude mirrors the movement (and the screen's blocks).
        theta.push(if i % 7 == 3 { rng.random_range(-2.0..-0.2) } else { rng.random_range(0.2..2.0) });
        let joint = i % 4;
        let q = mp.trajectory(&theta).unwrap();
        let position = if i % 5 == 0 {
            extremes[i % 3] * theta[9] * rng.random_range(0.999..1.001)
        } else {
            rng.random_range(q.column(joint).min()..=q.column(joint).max())
        };
        let expected = first_crossing(&q, s.dt, joint, position).unwrap();
        assert_eq!(mp.first_crossing(&theta, joint, position).unwrap(), expected, "theta {theta:?}");
        let t = [theta[8]];
        let expected = first_crossing(&up.trajectory(&t).unwrap(), s.dt, joint, position).unwrap();
        assert_eq!(up.first_crossing(&t, joint, position).unwrap(), expected);
    }
}

#[test]
fn trajectories_agree_with_an_independent_evaluation() {
    let s = paper_setup();
    let mp = MultiPhaseSettings::default().check(&s.demo).unwrap();
    let theta = [2.0, 0.5, 1.0, 3.0, 1.0, 0.2, 1.0, 4.0, 420.0, 1.1];
    let alpha = [vec![1.0], theta[..8].to_vec()].concat();
    let z = crate::common::direct_phase(&alpha, 420, s.dt, 1.0);
    assert!(max_abs_diff(&mp.phase(&theta).unwrap(), &z) < 1e-9);
    let centers: Vec<f64> = (0..20).map(|k| k as f64 * 100.0 / 19.0).collect();
    let q = mp.trajectory(&theta).unwrap();
    let w = s.primitive.weights();
    for t in [0, 1, 200, 419] {
        let row = crate::common::direct_row(z[t], &centers, 100.0);
        for d in 0..4 {
            let expected: f64 = 1.1 * row.iter().enumerate().map(|(n, p)| p * w[(n, d)]).sum::<f64>();
            // The weights are large (~1e4) and cancel: compare at the scale they set.
            assert!((q[(t, d)] - expected).abs() < 1e-9 * w.amax().max(1.0), "t {t} d {d}");
        }
    }
}

#[test]
fn bad_thetas_are_errors() {
    let s = paper_setup();
    let mp = MultiPhaseSettings::default().check(&s.demo).unwrap();
    let mut theta = mp.initial_mean();
    assert!(matches!(mp.trajectory(&theta[..5]), Err(ParamError::ThetaLength { got: 5, expected: 10, .. })));
    theta[3] = 0.0;
    assert!(matches!(mp.trajectory(&theta), Err(ParamError::Phase(_))));
    theta[3] = 1.0;
    for t in [1.0, f64::NAN, 1e9] {
        theta[8] = t;
        assert!(matches!(mp.trajectory(&theta), Err(ParamError::BadSteps { .. })), "T = {t}");
    }
    theta[8] = 500.0;
    theta[9] = f64::INFINITY;
    assert!(mp.first_crossing(&theta, 0, 0.1).is_err());
    let bad = MultiPhaseSettings { m: 0, ..Default::default() };
    assert!(bad.check(&s.demo).is_err());
    let bad = MultiPhaseSettings { t_min: Some(100), t_max: Some(50), ..Default::default() };
    assert!(bad.check(&s.demo).is_err());
    // The step and T0 are checked once, by the fitted demonstration.
    for (dt, t0) in [(-1.0, s.t0), (f64::NAN, s.t0), (s.dt, 1)] {
        assert!(FittedDemo::new(s.primitive.clone(), dt, t0).is_err(), "dt {dt}, T0 {t0}");
    }
}

/// A valid `theta` whose phase weights are so large that the integrated
/// rate overflows has no phase: its rollout is `non_finite`, never a
/// movement that merely does not cross.
#[test]
fn an_overflowing_phase_is_a_non_finite_rollout() {
    let s = paper_setup();
    let multi = MultiPhaseSettings::default().check(&s.demo).unwrap();
    let original = multi.trajectory(&multi.initial_mean()).unwrap();
    let target = Target::velocity_ratio(&original, s.dt, 0, 0.1, 2.0).unwrap();
    let rollout = IdealRollout::new(multi.clone(), target, 10.0).unwrap();
    let mut theta = multi.initial_mean();
    theta[..8].fill(f64::MAX);
    let outcome = rollout.evaluate(&theta);
    assert_eq!((outcome.status, outcome.reward), (Status::NonFinite, 0.0));
    assert!(multi.trajectory(&theta).is_err_and(|e| e.is_non_finite()));
    // One large weight among ordinary ones is still a movement.
    theta[..8].fill(1.0);
    theta[3] = 1e300;
    assert_eq!(rollout.evaluate(&theta).status, Status::Crossed);
}

/// The default crossing search reads the whole trajectory: a NaN position
/// before any crossing makes the rollout `non_finite`.
#[test]
fn a_non_finite_shape_is_a_non_finite_rollout() {
    let s = paper_setup();
    let shape = ShapeOnly::new(&s.demo).unwrap();
    let mut theta = shape.initial_mean();
    let original = shape.trajectory(&theta).unwrap();
    let target = Target::velocity_ratio(&original, s.dt, 0, 0.1, 2.0).unwrap();
    let rollout = IdealRollout::new(shape, target, 10.0).unwrap();
    // Finite weights whose weighted sum overflows.
    theta.fill(f64::MAX);
    assert_eq!(rollout.evaluate(&theta).status, Status::NonFinite);
}

/// The amplitude forms against their definitions (docs/method.md §2.2),
/// written from the paper's form at amplitude 1: about the start pose,
/// `q = q_0 + lambda (q_1 - q_0)` with `q(0) = q_0` exactly; for chosen
/// joints only, the others exactly `q_1`.
#[test]
fn the_amplitude_scales_about_the_chosen_pose_and_joints() {
    use phasemp_core::primitive::AmplitudeForm;
    let s = paper_setup();
    let paper = MultiPhaseSettings::default().check(&s.demo).unwrap();
    let mode = |amplitude, joints: &[usize]| {
        let settings =
            MultiPhaseSettings { amplitude, amplitude_joints: joints.to_vec(), ..Default::default() };
        settings.check(&s.demo).unwrap()
    };
    let mut theta = vec![0.7, 1.4, 1.0, 2.2, 0.5, 1.0, 1.3, 0.9, 430.0, 1.7];
    let q = |m: &phasemp_core::params::MultiPhase, theta: &[f64]| m.trajectory(theta).unwrap();
    let lambda = theta[9];
    theta[9] = 1.0;
    let q1 = q(&paper, &theta);
    theta[9] = lambda;
    let q0: Vec<f64> = q1.row(0).iter().copied().collect();

    let start = q(&mode(AmplitudeForm::Start, &[]), &theta);
    assert_eq!(start.row(0).iter().copied().collect::<Vec<_>>(), q0);
    let expected = DMatrix::from_fn(q1.nrows(), 4, |t, d| q0[d] + lambda * (q1[(t, d)] - q0[d]));
    assert!(max_abs_diff(start.as_slice(), expected.as_slice()) < 1e-12);

    let start_13 = q(&mode(AmplitudeForm::Start, &[1, 3]), &theta);
    for d in 0..4 {
        let (got, want) =
            (start_13.column(d), if d == 0 || d == 2 { expected.column(d) } else { q1.column(d) });
        assert!(max_abs_diff(got.as_slice(), want.as_slice()) < 1e-12, "joint {d}");
    }
    let zero_2 = q(&mode(AmplitudeForm::Zero, &[2]), &theta);
    assert_eq!(zero_2.column(0), q1.column(0));
    let scaled = q1.column(1) * lambda;
    assert!(max_abs_diff(zero_2.column(1).as_slice(), scaled.as_slice()) < 1e-12);
    // The paper's form for every joint, named or by default, is the paper's trajectory.
    assert_eq!(q(&mode(AmplitudeForm::Zero, &[1, 2, 3, 4]), &theta), q(&paper, &theta));
}

/// The screened crossing scan finds what a scan of the whole trajectory
/// finds, to the bit, for every amplitude form, on random parameters and
/// positions all along joint 1's range.
#[test]
fn every_amplitude_form_crosses_where_its_trajectory_does() {
    use phasemp_core::primitive::AmplitudeForm;
    let s = paper_setup();
    let mut rng = rand::rngs::StdRng::seed_from_u64(7);
    for (amplitude, joints) in [
        (AmplitudeForm::Start, vec![]),
        (AmplitudeForm::Start, vec![1]),
        (AmplitudeForm::Start, vec![2, 3]),
        (AmplitudeForm::Zero, vec![1, 4]),
    ] {
        let settings = MultiPhaseSettings { amplitude, amplitude_joints: joints, ..Default::default() };
        let mode = settings.check(&s.demo).unwrap();
        for _ in 0..60 {
            let mut theta: Vec<f64> = (0..8).map(|_| rng.random_range(0.2..3.0)).collect();
            theta.push(rng.random_range(100.0..900.0));
            theta.push(rng.random_range(0.3..2.5));
            let position = rng.random_range(-0.6..0.4);
            let q = mode.trajectory(&theta).unwrap();
            for joint in [0, 2] {
                let scanned = first_crossing(&q, s.dt, joint, position).unwrap();
                assert_eq!(mode.first_crossing(&theta, joint, position).unwrap(), scanned);
            }
        }
    }
}

#[test]
fn amplitude_joints_are_checked() {
    let s = paper_setup();
    for joints in [vec![0], vec![5], vec![2, 2]] {
        let settings = MultiPhaseSettings { amplitude_joints: joints.clone(), ..Default::default() };
        let e = settings.check(&s.demo).unwrap_err();
        assert!(matches!(e, ParamError::AmplitudeJoints { joints: 4, .. }), "{joints:?}: {e}");
        assert!(e.to_string().contains("from 1 to 4"), "{e}");
    }
}

/// Several targets: rewarded as eq. (7) over their stacked velocity
/// vectors, written out here; a target that is not crossed makes the
/// rollout a `no_crossing`, whatever the others.
#[test]
fn several_targets_are_rewarded_together() {
    let s = paper_setup();
    let multi = MultiPhaseSettings::default().check(&s.demo).unwrap();
    let original = multi.trajectory(&multi.initial_mean()).unwrap();
    let fast = Target::velocity_ratio(&original, s.dt, 0, 0.1, 2.0).unwrap();
    let slow = Target::velocity_ratio(&original, s.dt, 0, -0.2, 0.5).unwrap();
    let both = IdealRollout::with_targets(multi.clone(), vec![fast.clone(), slow.clone()], 10.0).unwrap();
    let theta = vec![0.7, 1.4, 1.0, 2.2, 0.5, 1.0, 1.3, 0.9, 430.0, 1.2];
    let q = multi.trajectory(&theta).unwrap();
    let v = |t: &Target| {
        first_crossing(&q, s.dt, t.joint, t.position).unwrap().expect("the target is crossed").velocity
    };
    let sq = |t: &Target| (v(t) - &t.velocity).norm_squared();
    let expected = (-10.0 * (sq(&fast) + sq(&slow)).sqrt()).exp();
    let outcome = both.evaluate(&theta);
    assert_eq!(outcome.status, Status::Crossed);
    assert!((outcome.reward - expected).abs() < 1e-12 * expected, "{} vs {expected}", outcome.reward);
    // Each alone is the paper's reward, and together they ask more.
    let alone = IdealRollout::new(multi.clone(), fast.clone(), 10.0).unwrap().evaluate(&theta);
    assert!((alone.reward - (-10.0 * sq(&fast).sqrt()).exp()).abs() < 1e-12);
    assert!(outcome.reward < alone.reward);
    assert_eq!(outcome.crossing, alone.crossing);
    let never = Target { position: 5.0, ..slow };
    let outcome = IdealRollout::with_targets(multi, vec![fast, never], 10.0).unwrap().evaluate(&theta);
    assert_eq!((outcome.status, outcome.reward), (Status::NoCrossing, 0.0));
}

/// The shape offset of docs/method.md §4.4, written from the docs: `K`
/// normalized Gaussians over [0, 100] with a standard deviation of one
/// spacing, measured from their values at z = 0.
fn direct_offset(z: f64, k: usize, d: &[f64]) -> f64 {
    let spacing = 100.0 / (k - 1) as f64;
    let centers: Vec<f64> = (0..k).map(|i| i as f64 * spacing).collect();
    let (now, start) =
        (direct_row(z, &centers, spacing * spacing), direct_row(0.0, &centers, spacing * spacing));
    now.iter().zip(&start).zip(d).map(|((a, b), d)| (a - b) * d).sum()
}

#[test]
fn the_shape_offset_is_the_documented_sum_added_to_the_multi_phase_movement() {
    let s = paper_setup();
    let mut rng = rand::rngs::StdRng::seed_from_u64(11);
    for form in [AmplitudeForm::Zero, AmplitudeForm::Start] {
        let settings = MultiPhaseSettings { amplitude: form, ..Default::default() };
        let multi = settings.check(&s.demo).unwrap();
        let shape =
            ShapeOffsetSettings { joints: vec![3, 2], functions: 6, bound: 0.08, ..Default::default() };
        let mode = shape.check(settings.check(&s.demo).unwrap()).unwrap();
        assert_eq!(mode.dim(), 10 + 2 * 6);
        assert_eq!(mode.names()[10], "offset[1,3]");
        assert_eq!(mode.names()[21], "offset[6,2]");
        for _ in 0..20 {
            let mut theta = mode.initial_mean();
            theta[..8].iter_mut().for_each(|a| *a = rng.random_range(0.2..3.0));
            theta[8] = rng.random_range(300.0..700.0f64).round();
            theta[9] = rng.random_range(0.6..1.4);
            theta[10..].iter_mut().for_each(|d| *d = rng.random_range(-0.08..0.08));
            let q = mode.trajectory(&theta).unwrap();
            let base = multi.trajectory(&theta[..10]).unwrap();
            let z = mode.phase(&theta).unwrap();
            assert_eq!(z, multi.phase(&theta[..10]).unwrap());
            for t in 0..q.nrows() {
                // Joints 1 and 4 are not offset: the multi-phase movement to the bit.
                assert_eq!((q[(t, 0)], q[(t, 3)]), (base[(t, 0)], base[(t, 3)]));
                for (c, joint) in [(0, 2), (1, 1)] {
                    let d = &theta[10 + 6 * c..16 + 6 * c];
                    let offset = q[(t, joint)] - base[(t, joint)];
                    assert!((offset - direct_offset(z[t], 6, d)).abs() < 1e-12);
                    let (lo, hi) = d.iter().fold((f64::MAX, f64::MIN), |(l, h), v| (l.min(*v), h.max(*v)));
                    assert!(offset.abs() <= hi - lo + 1e-15 && hi - lo <= 2.0 * shape.bound);
                }
            }
            // Every phase starts at z = 0, where the offset is 0 exactly.
            assert_eq!(q.row(0), base.row(0));
        }
    }
}

#[test]
fn the_shape_offset_has_its_bounds_and_rejects_bad_settings() {
    let s = paper_setup();
    let multi = || MultiPhaseSettings::default().check(&s.demo).unwrap();
    assert!(ShapeOffsetSettings::default().is_default());
    assert!(!ShapeOffsetSettings { functions: 6, ..Default::default() }.is_default());
    let mode = ShapeOffsetSettings::default().check(multi()).unwrap();
    assert_eq!(mode.offset_joints(), &[0, 1, 2, 3]);
    assert_eq!(mode.dim(), 10 + 4 * 5);
    assert_eq!((mode.dt(), mode.joints()), (s.dt, 4));
    let b = mode.bounds();
    assert_eq!((b.lower.len(), b.upper.len(), b.integer.len()), (30, 30, 30));
    assert_eq!(b.lower[..10], multi().bounds().lower[..]);
    assert!(b.lower[10..].iter().all(|v| *v == -0.05) && b.upper[10..].iter().all(|v| *v == 0.05));
    assert!(!b.integer[10..].iter().any(|i| *i));
    assert_eq!(mode.initial_mean()[10..], [0.0; 20]);
    assert_eq!(
        mode.trajectory(&mode.initial_mean()).unwrap(),
        multi().trajectory(&multi().initial_mean()).unwrap()
    );
    // The edges of what is accepted: the last joint, two functions.
    let edge = ShapeOffsetSettings { joints: vec![4], functions: 2, bound: 1e-9, ..Default::default() };
    let edge = edge.check(multi()).unwrap();
    assert_eq!((edge.offset_joints(), edge.dim()), (&[3][..], 12));
    let bad = |shape: ShapeOffsetSettings| shape.check(multi()).unwrap_err();
    assert!(matches!(
        bad(ShapeOffsetSettings { functions: 1, ..Default::default() }),
        ParamError::BadSetting { .. }
    ));
    assert!(matches!(
        bad(ShapeOffsetSettings { bound: 0.0, ..Default::default() }),
        ParamError::BadSetting { what: "shape bound", .. }
    ));
    let many = ShapeOffsetSettings { functions: 101, ..Default::default() };
    assert!(matches!(many.check_values(), Err(ParamError::BadSetting { what: "shape functions", .. })));
    assert_eq!(ShapeOffsetSettings { functions: 100, ..Default::default() }.check_values(), Ok(()));
    for joints in [vec![0], vec![5], vec![2, 2]] {
        let e = bad(ShapeOffsetSettings { joints, ..Default::default() });
        assert!(matches!(e, ParamError::ShapeJoints { joints: 4, .. }), "{e}");
    }
    let mut theta = mode.initial_mean();
    theta[12] = f64::NAN;
    assert!(matches!(mode.trajectory(&theta), Err(ParamError::BadSetting { what: "shape offset", .. })));
    assert!(matches!(mode.trajectory(&theta[..29]), Err(ParamError::ThetaLength { expected: 30, .. })));
}

/// The bump of `shape.around_target` (docs/arm.md §5, aim), written from
/// its doc: `a (1 - u^2)^3` for `u = (z - z_c) / w` inside `|u| < 1`.
fn direct_bump(z: f64, centre: f64, width: f64, a: f64) -> f64 {
    let u = (z - centre) / width;
    if u.abs() < 1.0 { a * (1.0 - u * u).powi(3) } else { 0.0 }
}

#[test]
fn the_offset_around_the_target_is_one_bounded_bump_centred_on_its_crossing() {
    let s = paper_setup();
    let multi = || MultiPhaseSettings::default().check(&s.demo).unwrap();
    // Joint 1 through 0.1 rad, as the putt's impact.
    let target = Some((0, 0.1));
    let shape =
        ShapeOffsetSettings { joints: vec![2], bound: 0.15, around_target: Some(3.0), ..Default::default() };
    let mode = shape.check_at(multi(), target).unwrap();
    assert_eq!(mode.dim(), 11);
    assert_eq!(mode.names()[10], "offset[1,2]");
    let b = mode.bounds();
    assert_eq!((b.lower[10], b.upper[10], b.integer[10]), (-0.15, 0.15, false));
    assert_eq!(mode.initial_mean()[10], 0.0);
    // The centre: the phase where the initial mean's joint 1 passes 0.1 rad,
    // interpolated between the samples around it.
    let base = multi();
    let mean = base.initial_mean();
    let q0 = base.trajectory(&mean).unwrap();
    let z = base.phase(&mean).unwrap();
    let c = first_crossing(&q0, base.dt(), 0, 0.1).unwrap().unwrap().index;
    let u = (0.1 - q0[(c, 0)]) / (q0[(c + 1, 0)] - q0[(c, 0)]);
    let centre = z[c] + u * (z[c + 1] - z[c]);
    let bump = mode.bump().expect("a bump");
    assert!((bump.centre - centre).abs() < 1e-12, "{} against {centre}", bump.centre);
    assert_eq!(bump.width, 3.0);
    let mut rng = rand::rngs::StdRng::seed_from_u64(5);
    for a in [0.15, -0.15, 0.07] {
        let mut theta = mean.clone();
        theta.push(a);
        // A timing that is not the initial one: the bump follows the phase.
        theta[..8].iter_mut().for_each(|x| *x = rng.random_range(0.5..2.0));
        let q = mode.trajectory(&theta).unwrap();
        let plain = base.trajectory(&theta[..10]).unwrap();
        let z = mode.phase(&theta).unwrap();
        let mut largest: f64 = 0.0;
        for t in 0..q.nrows() {
            for j in [0, 2, 3] {
                assert_eq!(q[(t, j)], plain[(t, j)], "joint {} moved", j + 1);
            }
            let offset = q[(t, 1)] - plain[(t, 1)];
            assert!((offset - direct_bump(z[t], centre, 3.0, a)).abs() < 1e-12, "t = {t}");
            largest = largest.max(offset.abs());
        }
        // The bound bounds the offset, which reaches the weight at the centre.
        assert!(largest <= a.abs() + 1e-15 && largest > 0.99 * a.abs(), "{largest} for {a}");
        assert_eq!((q.row(0), q.row(q.nrows() - 1)), (plain.row(0), plain.row(q.nrows() - 1)));
    }
    // Without the target, or one never crossed, or a bad width: errors.
    let bad = |shape: &ShapeOffsetSettings, target| shape.check_at(multi(), target).unwrap_err();
    assert!(matches!(bad(&shape, None), ParamError::BadSetting { .. }));
    assert!(matches!(bad(&shape, Some((0, 50.0))), ParamError::BadSetting { .. }));
    for w in [0.0, -1.0, f64::NAN, 101.0] {
        let e = bad(&ShapeOffsetSettings { around_target: Some(w), ..shape.clone() }, target);
        assert!(matches!(e, ParamError::BadSetting { what: "shape.around_target", .. }), "{e}");
    }
}

/// Everything a mode says about `theta`, through the trait (generic, so
/// that an `Arc` goes through its own impl).
fn described<P: Parameterization>(p: &P, theta: &[f64]) -> String {
    let b = p.bounds();
    format!(
        "{:?} {:?} {} {} {} {:?} {:?} {:?} {:?} {:?}",
        p.names(),
        p.initial_mean(),
        p.dt(),
        p.joints(),
        p.dim(),
        (b.lower, b.upper, b.integer),
        p.phase(theta).unwrap(),
        p.trajectory(theta).unwrap().as_slice(),
        p.first_crossing(theta, 0, 0.1).unwrap(),
        p.first_crossing(theta, 1, 1e3).unwrap(),
    )
}

#[test]
fn a_shared_mode_is_the_mode() {
    // The bindings hold modes as `Arc<dyn Parameterization>`: every method
    // must reach the mode itself.
    let s = paper_setup();
    let mode = MultiPhaseSettings::default().check(&s.demo).unwrap();
    let shared: std::sync::Arc<dyn Parameterization> = std::sync::Arc::new(mode.clone());
    let mut theta = mode.initial_mean();
    theta[2] = 1.7;
    theta[8] = 612.0;
    assert!(mode.first_crossing(&theta, 0, 0.1).unwrap().is_some());
    assert_eq!(described(&std::sync::Arc::clone(&shared), &theta), described(&mode, &theta));
}

/// A mode whose trajectory is given: for the trait's default crossing search.
struct Given(DMatrix<f64>);

impl Parameterization for Given {
    fn names(&self) -> Vec<String> {
        vec!["x".into()]
    }
    fn bounds(&self) -> phasemp_core::rwr::Bounds {
        phasemp_core::rwr::Bounds::unbounded(1)
    }
    fn initial_mean(&self) -> Vec<f64> {
        vec![0.0]
    }
    fn dt(&self) -> f64 {
        0.5
    }
    fn joints(&self) -> usize {
        self.0.ncols()
    }
    fn phase(&self, _: &[f64]) -> Result<Vec<f64>, ParamError> {
        Ok(uniform_phase(self.0.nrows()).unwrap())
    }
    fn trajectory(&self, _: &[f64]) -> Result<DMatrix<f64>, ParamError> {
        Ok(self.0.clone())
    }
}

#[test]
fn the_default_crossing_search_tells_a_miss_from_an_overflow() {
    // Every joint rises 0, 1, 2, 3, 4; then joint 3 is NaN at (0-based) sample 3.
    let mut q = DMatrix::from_fn(5, 3, |t, _| t as f64);
    let crossing = Given(q.clone()).first_crossing(&[0.0], 0, 2.5).unwrap().expect("it crosses 2.5");
    assert_eq!((crossing.index, crossing.velocity[0]), (2, 2.0));
    assert_eq!(Given(q.clone()).first_crossing(&[0.0], 0, 9.0).unwrap(), None);
    q[(3, 2)] = f64::NAN;
    let e = Given(q).first_crossing(&[0.0], 0, 9.0).unwrap_err();
    assert_eq!(e, ParamError::NonFinite { sample: 3, joint: 2 });
    assert!(e.is_non_finite());
    assert!(!ParamError::ThetaLength { got: 1, expected: 2, names: "a, b".into() }.is_non_finite());
}

#[test]
fn the_default_step_range_and_a_bad_lambda_max() {
    // t_min defaults to max(M + 1, 10).
    assert_eq!(MultiPhaseSettings { m: 12, ..Default::default() }.step_range(500), (13, 10_000));
    assert_eq!(MultiPhaseSettings::default().step_range(500), (10, 10_000));
    let s = paper_setup();
    let mode = MultiPhaseSettings { k_phi: 2.5, m: 7, ..Default::default() }.check(&s.demo).unwrap();
    assert_eq!((mode.k_phi(), mode.m()), (2.5, 7));
    for lambda_max in [f64::INFINITY, 5e-4] {
        let e = MultiPhaseSettings { lambda_max, ..Default::default() }.check(&s.demo).unwrap_err();
        assert!(matches!(e, ParamError::BadSetting { what: "lambda_max", .. }), "{e}");
    }
}

#[test]
fn the_shape_only_mode_runs_the_uniform_phase_at_the_demonstrations_step() {
    let s = paper_setup();
    let so = ShapeOnly::new(&s.demo).unwrap();
    assert_eq!(so.dt(), s.dt);
    assert_eq!(so.phase(&so.initial_mean()).unwrap(), uniform_phase(500).unwrap());
}

#[test]
fn multi_phase_settings_that_must_be_positive_and_finite() {
    let s = paper_setup();
    for value in [0.0, -1.0, f64::INFINITY, f64::NAN] {
        for (what, settings) in [
            ("k_phi", MultiPhaseSettings { k_phi: value, ..Default::default() }),
            ("alpha_min", MultiPhaseSettings { alpha_min: value, ..Default::default() }),
            ("lambda_min", MultiPhaseSettings { lambda_min: value, ..Default::default() }),
        ] {
            let e = settings.check(&s.demo).unwrap_err();
            assert!(
                matches!(e, ParamError::BadSetting { what: w, .. } if w == what),
                "{what} = {value}: {e}"
            );
            // The same check without a demonstration, as a config makes it.
            let without = settings.check_values().unwrap_err();
            assert_eq!(without.to_string(), e.to_string(), "{what} = {value}");
        }
    }
    let none = MultiPhaseSettings { m: 0, ..Default::default() };
    assert!(matches!(none.check_values(), Err(ParamError::BadSetting { what: "m", .. })));
    assert!(matches!(none.check(&s.demo), Err(ParamError::BadSetting { what: "m", .. })));
    assert_eq!(MultiPhaseSettings::default().check_values(), Ok(()));
}

#[test]
fn a_step_range_from_two_up() {
    assert_eq!(check_step_range(2, 2), Ok(()));
    assert!(matches!(check_step_range(1, 5), Err(ParamError::BadSetting { what: "t_min", .. })));
    assert!(matches!(check_step_range(10, 9), Err(ParamError::BadSetting { what: "t_max", .. })));
    let s = paper_setup();
    let uniform = UniformPhaseSettings { t_min: Some(20), t_max: Some(19) };
    assert!(matches!(uniform.check(&s.demo), Err(ParamError::BadSetting { what: "t_max", .. })));
}

/// Where the screen cannot certify the last samples or several samples in a
/// row (a slow movement grazing the position, or one ending next to it),
/// the screened scan must still equal the full trajectory's crossing.
#[test]
fn fast_crossings_equal_full_ones_where_slow_samples_graze_the_position() {
    let s = paper_setup();
    let mp = MultiPhaseSettings::default().check(&s.demo).unwrap();
    let mut misses = 0;
    for steps in [2000.0, 9000.0] {
        let mut theta = mp.initial_mean();
        theta[8] = steps;
        let q = mp.trajectory(&theta).unwrap();
        let last = q.nrows() - 1;
        for joint in 0..4 {
            let column = q.column(joint);
            for position in [
                column[last] + 1e-13,
                column[last] - 1e-13,
                column.max() + 1e-13,
                column.min() - 1e-13,
                column.max() - 1e-9,
                column.min() + 1e-9,
            ] {
                let expected = first_crossing(&q, s.dt, joint, position).unwrap();
                misses += expected.is_none() as usize;
                assert_eq!(
                    mp.first_crossing(&theta, joint, position).unwrap(),
                    expected,
                    "T {steps}, joint {joint}, {position}"
                );
            }
        }
    }
    assert!(misses > 0);
}

/// A movement that ends next to the position without reaching it: the scan
/// must stop at the last sample (it may not look past the end).
#[test]
fn a_movement_ending_just_short_of_the_position_does_not_cross_it() {
    use phasemp_core::primitive::{FitSettings, Primitive};
    // A rise that is steepest at the end, so the fit ends at its largest value.
    let demo = DMatrix::from_fn(300, 1, |t, _| (t as f64 / 299.0).powi(3));
    let primitive = Primitive::fit(&demo, &FitSettings::default()).unwrap().primitive;
    let fitted = FittedDemo::new(primitive, 0.01, 300).unwrap();
    let mp = MultiPhaseSettings::default().check(&fitted).unwrap();
    let up = UniformPhaseSettings::default().check(&fitted).unwrap();
    for steps in [300.0, 3000.0] {
        let mut theta = mp.initial_mean();
        theta[8] = steps;
        let q = mp.trajectory(&theta).unwrap();
        let end = q[(q.nrows() - 1, 0)];
        assert_eq!(q.column(0).max(), end, "the premise: the movement ends at its largest value");
        for position in [end + 1e-15, end + 1e-12] {
            assert_eq!(mp.first_crossing(&theta, 0, position).unwrap(), None);
            assert_eq!(up.first_crossing(&[steps], 0, position).unwrap(), None);
        }
        assert!(mp.first_crossing(&theta, 0, end).unwrap().is_some());
    }
}

/// A mode built on a warmed cache of its own settings rolls out as one
/// built cold; a cache of other settings (its bases would be of another
/// `M` or `k_phi`) is refused.
#[test]
fn a_warmed_phase_cache_changes_no_rollout_and_a_foreign_one_is_refused() {
    let s = paper_setup();
    let settings = MultiPhaseSettings::default();
    let cache = settings.phase_cache();
    cache.warm(490..=510, &std::sync::atomic::AtomicBool::new(false));
    let warm = settings.check_with_cache(&s.demo, std::sync::Arc::new(cache)).unwrap();
    let cold = settings.check(&s.demo).unwrap();
    let mut theta = cold.initial_mean();
    theta[2] = 1.7;
    for t in [490.0, 500.0, 510.0, 520.0] {
        theta[8] = t;
        let bits = |m: &dyn Parameterization| {
            m.phase(&theta).unwrap().iter().map(|z| z.to_bits()).collect::<Vec<_>>()
        };
        assert_eq!(bits(&warm), bits(&cold), "T = {t}");
    }
    for other in [
        MultiPhaseSettings { m: 8, ..Default::default() },
        MultiPhaseSettings { k_phi: 0.5, ..Default::default() },
    ] {
        let foreign = std::sync::Arc::new(other.phase_cache());
        let e = settings.check_with_cache(&s.demo, foreign).unwrap_err();
        assert!(matches!(e, ParamError::BadSetting { what: "phase cache", .. }), "{e}");
    }
}
