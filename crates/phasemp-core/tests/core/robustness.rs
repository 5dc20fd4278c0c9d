//! Random values, valid or not, into every public function: errors are
//! fine, panics are not (proptest reports a panic as a failure).

use nalgebra::DMatrix;
use phasemp_core::prelude::*;
use phasemp_core::{basis, crossing, metrics, phase, spline};
use proptest::prelude::*;

/// Any f64, with the special values well represented.
fn any_value() -> impl Strategy<Value = f64> {
    prop_oneof![
        3 => -1e3..1e3f64,
        1 => Just(0.0),
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => Just(f64::NEG_INFINITY),
        1 => any::<f64>(),
    ]
}

fn matrix(max_rows: usize, max_cols: usize) -> impl Strategy<Value = DMatrix<f64>> {
    (0..=max_rows, 0..=max_cols).prop_flat_map(|(r, c)| {
        proptest::collection::vec(any_value(), r * c).prop_map(move |v| DMatrix::from_vec(r, c, v))
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

    #[test]
    fn bases_and_phases(
        z in proptest::collection::vec(any_value(), 0..20),
        n in 0usize..30, m in 0usize..12, t in 0usize..600,
        variance in any_value(), k_phi in any_value(), dt in any_value(),
        alpha in proptest::collection::vec(any_value(), 0..12),
    ) {
        let _ = basis::shape_basis(&z, n, variance);
        let _ = basis::phase_rate_basis(t, m, k_phi);
        let _ = phase::phase(&alpha, t, dt, k_phi);
        let _ = phase::phase_rate(&alpha, t, k_phi);
        let _ = phase::uniform_phase(t);
        let _ = phase::PhaseCache::new(m, k_phi, 1000).phase(&alpha, t);
    }

    #[test]
    fn fits_and_trajectories(demo in matrix(60, 4), n in 0usize..25, variance in any_value(),
                             ridge in any_value(), lambda in any_value(),
                             z in proptest::collection::vec(any_value(), 0..10)) {
        if let Ok(fit) = Primitive::fit(&demo, &FitSettings { n, variance, ridge }) {
            prop_assert!(fit.primitive.weights().iter().all(|w| w.is_finite()));
            let _ = fit.primitive.trajectory(&z, lambda);
        }
    }

    #[test]
    fn splines(x in proptest::collection::vec(any_value(), 0..12), y in matrix(12, 3),
               t in proptest::collection::vec(any_value(), 0..8),
               rate in any_value(), t0 in 0usize..2000, dt in any_value()) {
        if let Ok(s) = NaturalCubicSpline::new(&x, &y) {
            let _ = s.eval(&t);
            let _ = s.derivative(&t);
        }
        let _ = spline::compress(&y, rate, t0);
        let _ = spline::decompress(&Sampled { dt, positions: y.clone() }, rate);
    }

    #[test]
    fn crossings_rewards_and_metrics(q in matrix(30, 3), dt in any_value(), joint in 0usize..4,
                                     p in any_value(), beta in any_value(), ratio in any_value(),
                                     v in proptest::collection::vec(any_value(), 0..4),
                                     w in proptest::collection::vec(any_value(), 0..4)) {
        let _ = crossing::first_crossing(&q, dt, joint, p);
        let _ = crossing::velocities(&q, dt);
        let _ = reward(&v, &w, beta);
        let _ = Target::velocity_ratio(&q, dt, joint, p, ratio);
        let _ = metrics::trajectory_metrics(Timed { positions: &q, dt }, &q, joint, p, 1, 0.5);
        let _ = metrics::path_deviation(&q, &q);
        let _ = metrics::mean_squared_acceleration(&q, dt);
    }

    #[test]
    fn optimizer(mean in proptest::collection::vec(any_value(), 0..4),
                 variance in proptest::collection::vec(any_value(), 0..4),
                 samples in 0usize..6, seed in any::<u64>(),
                 rewards in proptest::collection::vec(any_value(), 0..7),
                 lower in any_value(), upper in any_value(), integer in any::<bool>()) {
        let p = mean.len();
        let bounds = Bounds { lower: vec![lower; p], upper: vec![upper; p], integer: vec![integer; p] };
        for settings in [RwrSettings::new(mean.clone(), variance.clone(), samples, seed),
                         RwrSettings::new(mean.clone(), variance.clone(), samples, seed).with_bounds(bounds)] {
            if let Ok(mut rwr) = settings.check() {
                let _ = rwr.tell(&rewards, None);
                for _ in 0..3 {
                    prop_assert!(rwr.ask().is_ok());
                    let _ = rwr.tell(&rewards, rewards.first().copied());
                }
                prop_assert_eq!(Rwr::from_json(&rwr.to_json()).unwrap(), rwr);
            }
        }
    }

    #[test]
    fn parameter_modes(theta in proptest::collection::vec(any_value(), 0..12), joint in 0usize..5,
                       p in any_value(), m in 0usize..10, k_phi in any_value()) {
        let demo = DMatrix::from_fn(100, 2, |t, j| (t as f64 * 0.05 + j as f64).sin());
        let primitive = Primitive::fit(&demo, &FitSettings::default()).unwrap().primitive;
        let settings = MultiPhaseSettings { m, k_phi, ..Default::default() };
        let fitted = FittedDemo::new(primitive, 0.01, 100).unwrap();
        if let Ok(mp) = settings.check(&fitted) {
            let _ = mp.trajectory(&theta);
            let _ = mp.first_crossing(&theta, joint, p);
            let target = Target::new(joint, p, nalgebra::DVector::from_element(2, 0.5));
            if let Ok(rollout) = IdealRollout::new(mp, target, 10.0) {
                let _ = rollout.evaluate(&theta);
            }
        }
        let up = UniformPhaseSettings::default().check(&fitted).unwrap();
        let _ = up.first_crossing(&theta, joint, p);
        let so = ShapeOnly::new(&fitted).unwrap();
        let _ = so.trajectory(&theta);
    }
}
