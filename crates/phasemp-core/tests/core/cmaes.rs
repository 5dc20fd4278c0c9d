//! CMA-ES against Hansen's tutorial (docs/method.md §4.3): its constants in
//! closed form, one generation recomputed by hand, convergence on
//! quadratics, and the state's round trip.

use nalgebra::{DMatrix, DVector};
use phasemp_core::cmaes::{Cmaes, CmaesError, CmaesSettings, Parameters};
use phasemp_core::driver::{Executor, optimize};
use phasemp_core::optimizer::{AskTell, Method, Optimizer};
use phasemp_core::rollout::{Evaluator, Outcome};
use phasemp_core::rwr::{Bounds, RwrSettings};
use std::ops::ControlFlow;

fn cmaes(mean: Vec<f64>, variance: Vec<f64>, samples: usize, seed: u64) -> Cmaes {
    CmaesSettings::new(mean, variance, samples, seed).check().unwrap()
}

/// Reward `1 / (1 + f)` of the ellipsoid `f = sum_i scale^(i/(n-1)) x_i^2`
/// (rank-based CMA-ES sees only the order of the rewards).
struct Ellipsoid {
    scale: f64,
}

impl Ellipsoid {
    fn f(&self, x: &[f64]) -> f64 {
        let n = x.len();
        let exponent = |i: usize| if n == 1 { 0.0 } else { i as f64 / (n - 1) as f64 };
        x.iter().enumerate().map(|(i, v)| self.scale.powf(exponent(i)) * v * v).sum()
    }
}

impl Evaluator for Ellipsoid {
    fn evaluate(&self, theta: &[f64]) -> Outcome {
        Outcome::rewarded(1.0 / (1.0 + self.f(theta)))
    }
}

#[test]
fn strategy_parameters_are_the_tutorials_for_two_parameters_and_six_samples() {
    // Hand-computed from the tutorial's Table 1 for n = 2, lambda = 6
    // (the default population of n = 2): mu = 3, w' = ln 3.5 - ln i.
    let p = Parameters::new(2, 6);
    assert_eq!(p.mu, 3);
    let raw = [3.5f64.ln(), 3.5f64.ln() - 2f64.ln(), 3.5f64.ln() - 3f64.ln()];
    let sum: f64 = raw.iter().sum();
    for (w, r) in p.weights.iter().zip(raw) {
        assert!((w - r / sum).abs() < 1e-15);
    }
    let mu_eff = sum * sum / raw.iter().map(|r| r * r).sum::<f64>();
    assert!((p.mu_eff - mu_eff).abs() < 1e-12 && (p.mu_eff - 2.0286).abs() < 1e-4, "{}", p.mu_eff);
    let close = |a: f64, b: f64| (a - b).abs() < 1e-12;
    assert!(close(p.c_sigma, (mu_eff + 2.0) / (2.0 + mu_eff + 5.0)));
    // sqrt((mu_eff - 1) / 3) < 1, so the damping is 1 + c_sigma.
    assert!(close(p.d_sigma, 1.0 + p.c_sigma));
    assert!(close(p.c_c, (4.0 + mu_eff / 2.0) / (6.0 + mu_eff)));
    assert!(close(p.c_1, 2.0 / (3.3f64.powi(2) + mu_eff)));
    assert!(close(p.c_mu, 2.0 * (mu_eff - 2.0 + 1.0 / mu_eff) / (16.0 + mu_eff)));
    assert!(close(p.chi_n, 2f64.sqrt() * (1.0 - 1.0 / 8.0 + 1.0 / 84.0)));
    // A large population: c_mu is capped at 1 - c_1, the damping grows.
    let big = Parameters::new(2, 2000);
    assert!(close(big.c_mu, 1.0 - big.c_1), "{big:?}");
    assert!(big.d_sigma > 1.0 + big.c_sigma);
}

#[test]
fn the_first_generation_is_the_tutorials_update_in_closed_form() {
    // C_0 diagonal: C^{-1/2} = diag(1/sqrt(v)), both paths start at 0.
    let (m0, v, sigma0) = (vec![1.0, -2.0], vec![0.5, 2.0], 0.7);
    let mut es =
        CmaesSettings { sigma: sigma0, ..CmaesSettings::new(m0.clone(), v.clone(), 6, 3) }.check().unwrap();
    let x = es.ask().unwrap();
    let rewards = [0.1, 0.0, 0.7, 0.3, 0.05, 0.2];
    es.tell(&rewards, None).unwrap();
    let p = Parameters::new(2, 6);
    // Ranked by reward: samples 2, 3, 5.
    let m = DVector::from_vec(m0);
    let y: Vec<DVector<f64>> = [2, 3, 5].iter().map(|&i| (x.row(i).transpose() - &m) / sigma0).collect();
    let yw = &y[0] * p.weights[0] + &y[1] * p.weights[1] + &y[2] * p.weights[2];
    let mean = &m + &yw * sigma0;
    let whitened = DVector::from_fn(2, |i, _| yw[i] / v[i].sqrt());
    let ps = &whitened * (p.c_sigma * (2.0 - p.c_sigma) * p.mu_eff).sqrt();
    // h_sigma: ||p_sigma|| / sqrt(1 - (1 - c_sigma)^2) against (1.4 + 2/3) chi_n.
    let h = if ps.norm() / (1.0 - (1.0 - p.c_sigma).powi(2)).sqrt() < (1.4 + 2.0 / 3.0) * p.chi_n {
        1.0
    } else {
        0.0
    };
    let pc = &yw * (h * (p.c_c * (2.0 - p.c_c) * p.mu_eff).sqrt());
    let c0 = DMatrix::from_diagonal(&DVector::from_vec(v));
    let rank_mu: DMatrix<f64> = y.iter().zip(&p.weights).map(|(y, w)| y * y.transpose() * *w).sum();
    let delta = (1.0 - h) * p.c_c * (2.0 - p.c_c);
    let cov = &c0 * (1.0 - p.c_1 - p.c_mu + p.c_1 * delta) + &pc * pc.transpose() * p.c_1 + rank_mu * p.c_mu;
    let sigma = sigma0 * ((p.c_sigma / p.d_sigma) * (ps.norm() / p.chi_n - 1.0)).exp();
    assert!((es.mean() - &mean).amax() < 1e-14, "{} vs {mean}", es.mean());
    assert!((es.paths().0 - &ps).amax() < 1e-14);
    assert!((es.paths().1 - &pc).amax() < 1e-14);
    assert!((es.cov() - &cov).amax() < 1e-14, "{} vs {cov}", es.cov());
    assert!((es.sigma() - sigma).abs() < 1e-14);
    assert_eq!(es.history()[0].step_size, Some(es.sigma()));
    assert_eq!(es.best().unwrap().reward, 0.7);
}

#[test]
fn samples_are_drawn_from_sigma_squared_c() {
    let mut es =
        CmaesSettings { sigma: 2.0, ..CmaesSettings::new(vec![3.0, -1.0], vec![1.0, 0.25], 20000, 11) }
            .check()
            .unwrap();
    let s = es.ask().unwrap();
    let mean = s.row_mean();
    assert!((mean[0] - 3.0).abs() < 0.05 && (mean[1] + 1.0).abs() < 0.02, "{mean}");
    let var = s.row_variance();
    assert!((var[0] - 4.0).abs() < 0.15 && (var[1] - 1.0).abs() < 0.04, "{var}");
    // Asking again before tell gives the same samples.
    assert_eq!(es.ask().unwrap(), s);
}

#[test]
fn it_converges_on_an_ill_conditioned_quadratic_and_learns_its_shape() {
    let f = Ellipsoid { scale: 1e4 };
    let mut es = cmaes(vec![1.0; 5], vec![1.0; 5], 10, 5);
    optimize(&mut es, &f, 400, |_, _| ControlFlow::Continue(())).unwrap();
    let m: Vec<f64> = es.mean().iter().copied().collect();
    assert!(f.f(&m) < 1e-10, "f(mean) = {:e} after 400 x 10", f.f(&m));
    // C approaches the inverse Hessian: the eigenvalues spread like 1 / scale.
    let e = es.cov().clone().symmetric_eigen().eigenvalues;
    let spread = e.max() / e.min();
    assert!(spread > 1e3 && spread < 1e5, "eigenvalue spread {spread:e}, the Hessian's 1e4");
}

#[test]
fn the_step_size_shrinks_near_the_optimum_and_grows_on_a_slope() {
    let f = Ellipsoid { scale: 1.0 };
    let mut near = cmaes(vec![0.0; 3], vec![1.0; 3], 8, 2);
    optimize(&mut near, &f, 30, |_, _| ControlFlow::Continue(())).unwrap();
    assert!(near.sigma() < 0.2, "sigma {} at the optimum", near.sigma());
    // A linear reward: the mean should run and the step size grow.
    struct Slope;
    impl Evaluator for Slope {
        fn evaluate(&self, theta: &[f64]) -> Outcome {
            Outcome::rewarded((theta[0] + 1e9).max(0.0))
        }
    }
    let mut far = cmaes(vec![0.0; 3], vec![1.0; 3], 8, 2);
    optimize(&mut far, &Slope, 30, |_, _| ControlFlow::Continue(())).unwrap();
    assert!(far.sigma() > 5.0 && far.mean()[0] > 20.0, "sigma {} mean {}", far.sigma(), far.mean());
}

#[test]
fn samples_are_projected_and_the_mean_stays_feasible() {
    let bounds =
        Bounds { lower: vec![0.5, 10.0], upper: vec![f64::INFINITY, 20.0], integer: vec![false, true] };
    let mut es = CmaesSettings::new(vec![0.5, 15.0], vec![1.0, 100.0], 40, 5)
        .with_bounds(bounds.clone())
        .check()
        .unwrap();
    for _ in 0..5 {
        let s = es.ask().unwrap();
        assert!(s.column(0).iter().all(|v| *v >= 0.5));
        assert!(s.column(1).iter().all(|v| (10.0..=20.0).contains(v) && v.fract() == 0.0));
        // Rewards that pull below the bounds: the mean, a weighted mean of
        // feasible samples, stays inside them.
        let rewards: Vec<f64> = s.row_iter().map(|r| (-(r[0] + r[1])).exp() + 1e-300).collect();
        es.tell(&rewards, None).unwrap();
        assert!(es.mean()[0] >= 0.5 && (10.0..=20.0).contains(&es.mean()[1]), "{}", es.mean());
    }
    let theta = es.projected_mean();
    assert_eq!(theta[1].fract(), 0.0);
}

#[test]
fn all_zero_rewards_leave_the_state_unchanged_and_bad_rewards_are_refused() {
    let mut es = cmaes(vec![0.0, 0.0], vec![1.0, 1.0], 6, 4);
    es.ask().unwrap();
    let before = (es.mean().clone(), es.cov().clone(), es.sigma(), es.paths().0.clone());
    assert_eq!(es.tell(&[1.0; 5], None).unwrap_err().to_string(), "got 5 rewards for 6 samples");
    let e = es.tell(&[0.0, 1.0, f64::NAN, 0.0, 0.0, 0.0], None).unwrap_err();
    assert!(e.to_string().contains("reward 2 is NaN"), "{e}");
    let stats = es.tell(&[0.0; 6], Some(0.0)).unwrap();
    assert!(!stats.updated);
    assert_eq!((es.mean().clone(), es.cov().clone(), es.sigma(), es.paths().0.clone()), before);
    assert_eq!(es.iteration(), 1);
    assert!(matches!(es.tell(&[1.0; 6], None), Err(CmaesError::Rwr(_))), "tell without ask");
}

#[test]
fn bad_settings_are_errors() {
    let ok = CmaesSettings::new(vec![0.0, 0.0], vec![1.0, 1.0], 6, 1);
    let cases = [
        (CmaesSettings { samples: 1, ..ok.clone() }, "at least 2"),
        (
            CmaesSettings { variance: vec![1.0, 0.0], ..ok.clone() },
            "variance[1] is 0, expected a finite number > 0",
        ),
        (CmaesSettings { variance: vec![1.0], ..ok.clone() }, "variance has 1 entries, expected 2"),
        (CmaesSettings { sigma: 0.0, ..ok.clone() }, "sigma[0] is 0"),
        (CmaesSettings { sigma: f64::NAN, ..ok.clone() }, "sigma[0] is NaN"),
        (CmaesSettings { mean: vec![], variance: vec![], ..ok.clone() }, "empty"),
        (CmaesSettings { mean: vec![f64::INFINITY, 0.0], ..ok.clone() }, "mean[0] is inf"),
        (ok.clone().with_bounds(Bounds::unbounded(3)), "lower has 3 entries"),
    ];
    for (settings, says) in cases {
        let e = settings.check().unwrap_err().to_string();
        assert!(e.contains(says), "{e} lacks {says:?}");
    }
}

#[test]
fn the_state_round_trips_bit_identically_and_asks_the_same_samples() {
    let f = Ellipsoid { scale: 10.0 };
    let bounds = Bounds {
        lower: vec![-2.0, 0.0, 1.0],
        upper: vec![2.0, f64::INFINITY, 50.0],
        integer: vec![false, false, true],
    };
    let mut es = CmaesSettings::new(vec![0.5, 0.5, 20.0], vec![1.0, 1.0, 25.0], 9, 8)
        .with_bounds(bounds)
        .check()
        .unwrap();
    optimize(&mut es, &f, 7, |_, _| ControlFlow::Continue(())).unwrap();
    let back = Cmaes::from_json(&es.to_json()).unwrap();
    assert_eq!(back, es);
    assert_eq!(back.to_json(), es.to_json());
    // Mid-iteration (samples pending), and on from there.
    let (mut a, mut b) = (es.clone(), back);
    let asked = a.ask().unwrap();
    let mut b = {
        b.ask().unwrap();
        Cmaes::from_json(&b.to_json()).unwrap()
    };
    let bits = |m: &DMatrix<f64>| m.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&b.ask().unwrap()), bits(&asked));
    optimize(&mut a, &f, 12, |_, _| ControlFlow::Continue(())).unwrap();
    optimize(&mut b, &f, 12, |_, _| ControlFlow::Continue(())).unwrap();
    assert_eq!(bits(&a.ask().unwrap()), bits(&b.ask().unwrap()));
    assert_eq!(a.to_json(), b.to_json());
    // Without its history, it reads back and takes the history kept elsewhere.
    let lean = serde_json::to_string(&phasemp_core::cmaes::Lean(&a)).unwrap();
    let restored = Cmaes::from_json(&lean).unwrap();
    assert!(restored.history().is_empty());
    assert_eq!(restored.with_history(a.history().to_vec()).unwrap(), a);
}

#[test]
fn a_corrupt_state_is_an_error_that_says_what() {
    let mut es = cmaes(vec![0.0, 0.0], vec![1.0, 1.0], 6, 4);
    es.ask().unwrap();
    let json: serde_json::Value = serde_json::from_str(&es.to_json()).unwrap();
    for (key, value, says) in [
        ("sigma", serde_json::json!(-1.0), "sigma[0] is -1"),
        (
            "path_c",
            serde_json::json!([[0.0, 0.0, 0.0], 3, null]),
            "covariance path has 3 entries, expected 2",
        ),
        ("samples", serde_json::json!(1), "at least 2"),
        ("bogus", serde_json::json!(1), "unknown field `bogus`"),
    ] {
        let mut bad = json.clone();
        bad[key] = value;
        let e = Cmaes::from_json(&bad.to_string()).unwrap_err().to_string();
        assert!(e.contains(says), "{key}: {e}");
    }
}

#[test]
fn the_optimizer_enum_keeps_rwr_states_as_they_were() {
    let rwr = RwrSettings::new(vec![0.0, 1.0], vec![1.0, 2.0], 5, 3).check().unwrap();
    let wrapped = Optimizer::Rwr(rwr.clone());
    assert_eq!(wrapped.to_json(), format!("{{\"rwr\":{}}}", rwr.to_json()));
    let es = cmaes(vec![0.0, 1.0], vec![1.0, 2.0], 5, 3);
    let wrapped = Optimizer::Cmaes(es.clone());
    assert_eq!(wrapped.to_json(), format!("{{\"cmaes\":{}}}", es.to_json()));
    assert_eq!(Optimizer::from_json(&wrapped.to_json()).unwrap().method(), Method::Cmaes);
    assert!(Optimizer::from_json("{\"cma\":{}}").is_err());
    // The driver runs either through the enum, as a run does.
    let f = Ellipsoid { scale: 1.0 };
    let mut opt = wrapped;
    let ended = Executor::new(&f).run(&mut opt, 3).unwrap();
    assert_eq!((ended.iterations, opt.iteration()), (3, 3));
    assert_eq!(opt.sample_cov(), {
        let Optimizer::Cmaes(e) = &opt else { unreachable!() };
        e.cov() * (e.sigma() * e.sigma())
    });
}

/// An ellipsoid whose rollouts take a theta-dependent time, so that
/// parallel rollouts finish out of order.
struct Slow(Ellipsoid);

impl Evaluator for Slow {
    fn evaluate(&self, theta: &[f64]) -> Outcome {
        let micros = (theta[0].abs() * 1e3) as u64 % 200;
        std::thread::sleep(std::time::Duration::from_micros(micros));
        self.0.evaluate(theta)
    }
}

#[test]
fn a_run_does_not_depend_on_the_thread_count() {
    let f = Slow(Ellipsoid { scale: 100.0 });
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        let mut es = cmaes(vec![1.0; 6], vec![0.5; 6], 16, 9);
        pool.install(|| optimize(&mut es, &f, 25, |_, _| ControlFlow::Continue(())).unwrap());
        es.to_json()
    };
    assert_eq!(run(1), run(2));
}
