use nalgebra::{DMatrix, DVector};
use phasemp_core::driver::optimize;
use phasemp_core::rollout::{Evaluator, Outcome};
use phasemp_core::rwr::{Bounds, Rwr, RwrError, RwrSettings};
use std::ops::ControlFlow;

fn rwr(mean: Vec<f64>, variance: Vec<f64>, samples: usize, seed: u64) -> Rwr {
    RwrSettings::new(mean, variance, samples, seed).check().unwrap()
}

/// Reward `exp(-10 ||theta - center||)`, the shape of eq. (7).
struct Peak(Vec<f64>);

impl Evaluator for Peak {
    fn evaluate(&self, theta: &[f64]) -> Outcome {
        let d: f64 = theta.iter().zip(&self.0).map(|(a, b)| (a - b) * (a - b)).sum();
        Outcome::rewarded((-10.0 * d.sqrt()).exp())
    }
}

#[test]
fn the_update_is_equations_10_and_11_with_the_previous_mean() {
    let mut opt = rwr(vec![1.0, -2.0], vec![0.5, 2.0], 6, 3);
    let samples = opt.ask().unwrap();
    let rewards = [0.1, 0.0, 0.7, 0.3, 0.05, 0.2];
    let mu = opt.mean().clone();
    opt.tell(&rewards, None).unwrap();
    let total: f64 = rewards.iter().sum();
    let mut mean = DVector::zeros(2);
    let mut cov = DMatrix::zeros(2, 2);
    for (i, r) in rewards.iter().enumerate() {
        let th = samples.row(i).transpose();
        mean += &th * (*r / total);
        let d = &th - &mu;
        cov += &d * d.transpose() * (*r / total);
    }
    assert!((opt.mean() - mean).amax() < 1e-14);
    assert!((opt.cov() - cov).amax() < 1e-14);
    assert_eq!(opt.iteration(), 1);
}

#[test]
fn samples_follow_the_policy() {
    let mut opt = rwr(vec![3.0, -1.0], vec![4.0, 0.25], 20000, 11);
    let s = opt.ask().unwrap();
    let mean = s.row_mean();
    assert!((mean[0] - 3.0).abs() < 0.05 && (mean[1] + 1.0).abs() < 0.02, "{mean}");
    let var = s.row_variance();
    assert!((var[0] - 4.0).abs() < 0.15 && (var[1] - 0.25).abs() < 0.01, "{var}");
}

#[test]
fn samples_are_projected_onto_the_feasible_set() {
    let bounds =
        Bounds { lower: vec![0.5, 10.0], upper: vec![f64::INFINITY, 20.0], integer: vec![false, true] };
    let mut opt =
        RwrSettings::new(vec![0.5, 15.0], vec![1.0, 100.0], 500, 5).with_bounds(bounds).check().unwrap();
    let s = opt.ask().unwrap();
    assert!(s.column(0).iter().all(|v| *v >= 0.5));
    assert!(s.column(1).iter().all(|v| (10.0..=20.0).contains(v) && v.fract() == 0.0));
    assert!(s.column(0).iter().any(|v| *v == 0.5) && s.column(1).iter().any(|v| *v == 20.0));
}

#[test]
fn ask_is_idempotent_until_tell() {
    let mut opt = rwr(vec![0.0], vec![1.0], 4, 1);
    let a = opt.ask().unwrap();
    assert_eq!(opt.ask().unwrap(), a);
    opt.tell(&[1.0, 0.0, 0.0, 0.0], None).unwrap();
    assert_ne!(opt.ask().unwrap(), a);
}

#[test]
fn all_zero_rewards_leave_the_policy_unchanged() {
    let mut opt = rwr(vec![1.0, 2.0], vec![1.0, 1.0], 5, 2);
    opt.ask().unwrap();
    let (mean, cov) = (opt.mean().clone(), opt.cov().clone());
    let stats = opt.tell(&[0.0; 5], Some(0.0)).unwrap();
    assert!(!stats.updated);
    assert_eq!(stats.zero_rewards, 5);
    assert_eq!((opt.mean(), opt.cov()), (&mean, &cov));
    assert_eq!(opt.iteration(), 1);
}

#[test]
fn bad_rewards_are_errors_and_keep_the_samples_pending() {
    let mut opt = rwr(vec![0.0], vec![1.0], 3, 9);
    assert_eq!(opt.tell(&[1.0, 1.0, 1.0], None), Err(RwrError::NotAsked));
    let samples = opt.ask().unwrap();
    assert_eq!(opt.tell(&[1.0], None), Err(RwrError::RewardCount { got: 1, expected: 3 }));
    assert!(matches!(opt.tell(&[1.0, -0.1, 0.0], None), Err(RwrError::BadReward { index: 1, .. })));
    assert!(matches!(opt.tell(&[1.0, f64::NAN, 0.0], None), Err(RwrError::BadReward { index: 1, .. })));
    assert!(matches!(opt.tell(&[1.0, f64::INFINITY, 0.0], None), Err(RwrError::BadReward { .. })));
    assert!(matches!(opt.tell(&[1.0, 1.0, 0.0], Some(-1.0)), Err(RwrError::BadReward { index: 3, .. })));
    assert_eq!(opt.pending(), Some(&samples));
    assert_eq!(opt.iteration(), 0);
    opt.tell(&[1.0, 0.5, 0.0], Some(0.2)).unwrap();
}

#[test]
fn a_collapsed_covariance_gets_jitter_not_a_panic() {
    // Zero variance is singular; so is the rank-one covariance left after
    // all reward lands on one sample.
    let mut opt = rwr(vec![1.0, 1.0], vec![0.0, 0.0], 4, 1);
    let s = opt.ask().unwrap();
    assert!(s.iter().all(|v| (v - 1.0).abs() < 1e-4));
    let stats = opt.tell(&[1.0, 0.0, 0.0, 0.0], None).unwrap();
    assert!(stats.jitter > 0.0);
    let mut opt = rwr(vec![0.0, 0.0, 0.0], vec![1.0, 1.0, 1.0], 5, 1);
    opt.ask().unwrap();
    opt.tell(&[0.0, 0.0, 1.0, 0.0, 0.0], None).unwrap();
    opt.ask().unwrap();
    assert!(opt.tell(&[1.0; 5], None).unwrap().jitter > 0.0);
}

#[test]
fn invalid_settings_are_rejected() {
    let check = |s: RwrSettings| s.check().unwrap_err();
    assert_eq!(check(RwrSettings::new(vec![], vec![], 1, 0)), RwrError::NoParameters);
    assert_eq!(check(RwrSettings::new(vec![0.0], vec![1.0], 0, 0)), RwrError::NoSamples);
    assert!(matches!(check(RwrSettings::new(vec![0.0], vec![1.0, 2.0], 1, 0)), RwrError::Length { .. }));
    assert!(matches!(check(RwrSettings::new(vec![f64::NAN], vec![1.0], 1, 0)), RwrError::BadValue { .. }));
    assert!(matches!(check(RwrSettings::new(vec![0.0], vec![-1.0], 1, 0)), RwrError::BadValue { .. }));
    let inverted = Bounds { lower: vec![1.0], upper: vec![0.0], integer: vec![false] };
    assert!(matches!(
        check(RwrSettings::new(vec![0.0], vec![1.0], 1, 0).with_bounds(inverted)),
        RwrError::BadValue { .. }
    ));
    let no_integer = Bounds { lower: vec![0.2], upper: vec![0.8], integer: vec![true] };
    assert!(matches!(
        check(RwrSettings::new(vec![0.5], vec![1.0], 1, 0).with_bounds(no_integer)),
        RwrError::BadValue { .. }
    ));
}

#[test]
fn converges_on_a_peaked_reward() {
    let mut opt = rwr(vec![0.0, 0.0], vec![4.0, 4.0], 40, 21);
    optimize(&mut opt, &Peak(vec![1.5, -0.5]), 40, |_, _| ControlFlow::Continue(())).unwrap();
    assert!((opt.mean()[0] - 1.5).abs() < 0.05 && (opt.mean()[1] + 0.5).abs() < 0.05, "{}", opt.mean());
    let best = opt.best().unwrap();
    assert!(best.reward > 0.5 && opt.history().len() == 40);
    assert!(opt.history().iter().all(|h| h.policy_mean_reward.is_some()));
}

#[test]
fn a_saved_state_resumes_bit_identically() {
    let peak = Peak(vec![1.0, 2.0, 3.0]);
    let run = |stop_after: Option<usize>| {
        let mut opt = rwr(vec![0.0; 3], vec![2.0; 3], 15, 77);
        if let Some(k) = stop_after {
            optimize(&mut opt, &peak, k, |_, _| ControlFlow::Continue(())).unwrap();
            // Save between ask and tell too: the pending samples must survive.
            opt.ask().unwrap();
            opt = Rwr::from_json(&opt.to_json()).unwrap();
        }
        optimize(&mut opt, &peak, 12, |_, _| ControlFlow::Continue(())).unwrap();
        opt
    };
    let straight = run(None);
    let resumed = run(Some(5));
    assert_eq!(straight, resumed);
    assert_eq!(straight.to_json(), resumed.to_json());
}

#[test]
fn results_do_not_depend_on_the_thread_count() {
    let peak = Peak(vec![1.0, -1.0]);
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let mut opt = rwr(vec![0.0, 0.0], vec![1.0, 1.0], 33, 5);
            optimize(&mut opt, &peak, 10, |_, _| ControlFlow::Continue(())).unwrap();
            opt
        })
    };
    let one = run(1);
    assert_eq!(one, run(2));
    assert_eq!(one, run(4));
}

#[test]
fn a_corrupt_state_is_an_error_not_a_panic() {
    let mut opt = rwr(vec![0.0, 0.0], vec![1.0, 1.0], 3, 5);
    opt.ask().unwrap();
    let json: serde_json::Value = serde_json::to_value(&opt).unwrap();
    let mut wrong_mean = json.clone();
    wrong_mean["mean"] = serde_json::json!([[0.0, 0.0, 0.0], 3, 1]);
    assert!(serde_json::from_value::<Rwr>(wrong_mean).is_err());
    let mut unknown = json.clone();
    unknown["surprise"] = serde_json::json!(1);
    assert!(serde_json::from_value::<Rwr>(unknown).is_err());
    assert!(matches!(Rwr::from_json("{\"mean\": 1}"), Err(RwrError::State(_))));
    // Infinite bounds survive the JSON round trip.
    let bounded = RwrSettings::new(vec![1.0], vec![1.0], 2, 0)
        .with_bounds(Bounds { lower: vec![0.5], upper: vec![f64::INFINITY], integer: vec![false] })
        .check()
        .unwrap();
    let back: Rwr = serde_json::from_str(&serde_json::to_string(&bounded).unwrap()).unwrap();
    assert_eq!(back.bounds().upper[0], f64::INFINITY);
}

/// `opt` with `samples` (`S x P`) as its pending, asked samples: the saved
/// state's `pending` replaced, so that the next `tell` updates with
/// hand-made projected samples (the public way in for chosen samples).
fn with_pending(opt: &Rwr, samples: &DMatrix<f64>) -> Rwr {
    let mut state: serde_json::Value = serde_json::to_value(opt).unwrap();
    state["pending"] = serde_json::to_value(samples).unwrap();
    Rwr::from_json(&state.to_string()).unwrap()
}

/// Eqs. (10)-(11) of docs/method.md §2.7 written out with plain loops:
/// `mu' = sum R_i theta_i / sum R_i`,
/// `Sigma' = sum R_i (theta_i - mu)(theta_i - mu)^T / sum R_i + min_variance I`,
/// `mu` the previous mean.
fn closed_form_update(
    rows: &[Vec<f64>],
    rewards: &[f64],
    previous: &[f64],
    min_variance: f64,
) -> (Vec<f64>, Vec<Vec<f64>>) {
    let p = previous.len();
    let total: f64 = rewards.iter().sum();
    let mut mean = vec![0.0; p];
    let mut cov = vec![vec![0.0; p]; p];
    for (theta, r) in rows.iter().zip(rewards) {
        for a in 0..p {
            mean[a] += r * theta[a] / total;
            for b in 0..p {
                cov[a][b] += r * (theta[a] - previous[a]) * (theta[b] - previous[b]) / total;
            }
        }
    }
    for (a, row) in cov.iter_mut().enumerate() {
        row[a] += min_variance;
    }
    (mean, cov)
}

/// The policy is `mean`, `cov` within `tol` (largest absolute difference, printed).
fn assert_policy(opt: &Rwr, mean: &[f64], cov: &[Vec<f64>], tol: f64) {
    let p = mean.len();
    let dm = (0..p).map(|a| (opt.mean()[a] - mean[a]).abs()).fold(0.0, f64::max);
    let dc = (0..p * p).map(|k| (opt.cov()[(k / p, k % p)] - cov[k / p][k % p]).abs()).fold(0.0, f64::max);
    println!("policy vs closed form: mean within {dm:.1e}, covariance within {dc:.1e}");
    assert!(dm < tol, "mean {}, expected {mean:?}", opt.mean());
    assert!(dc < tol, "covariance {}, expected {cov:?}", opt.cov());
}

fn matrix_of(rows: &[Vec<f64>]) -> DMatrix<f64> {
    DMatrix::from_fn(rows.len(), rows[0].len(), |i, j| rows[i][j])
}

#[test]
fn the_m_step_on_hand_made_samples_is_its_closed_form_with_a_full_covariance() {
    // Rewards summing to 2 (not 1, so that the normalization shows), one of
    // them 0; a weighted mean away from the previous mean, so that eq. (11)
    // around the new mean would differ by (mu' - mu)(mu' - mu)^T.
    let previous = vec![1.0, -2.0, 0.5];
    let rows = vec![
        vec![2.0, -1.0, 0.0],
        vec![0.0, -3.5, 1.0],
        vec![3.0, 0.0, -1.0],
        vec![1.5, -2.5, 2.0],
        vec![-1.0, -2.0, 0.5],
    ];
    let rewards = [0.8, 0.2, 0.6, 0.0, 0.4];
    let min_variance = 0.05;
    let settings = RwrSettings { min_variance, ..RwrSettings::new(previous.clone(), vec![1.0; 3], 5, 4) };
    let mut opt = with_pending(&settings.clone().check().unwrap(), &matrix_of(&rows));
    let stats = opt.tell(&rewards, None).unwrap();
    assert!(stats.updated);
    let (mean, cov) = closed_form_update(&rows, &rewards, &previous, min_variance);
    // Sums of a few products of O(1) numbers in the same order: measured
    // equal to the last bit here, within 4.4e-16 (1 ulp of entries near 4)
    // in the sampling test below; 1e-14 is ~20 ulps, for FMA or another
    // summation order. The breaks tried move entries by 0.05 to 1.
    assert_policy(&opt, &mean, &cov, 1e-14);
    // The update is a full covariance (the off-diagonal entries are not small).
    assert!(cov[0][1].abs() > 0.5 && cov[0][2].abs() > 0.5 && cov[1][2].abs() > 0.1, "{cov:?}");
    // It is positive definite: the next samples are drawn without jitter.
    opt.ask().unwrap();
    assert_eq!(opt.tell(&[1.0; 5], None).unwrap().jitter, 0.0);

    // With two rewarded samples and no min_variance, Sigma' is a sum of two
    // outer products: rank 2 in 3 dimensions. It is stored as eq. (11)
    // gives it, and only the sampling adds jitter.
    let singular = RwrSettings { min_variance: 0.0, ..settings };
    let mut opt = with_pending(&singular.check().unwrap(), &matrix_of(&rows));
    let rank_two = [0.0, 0.0, 1.0, 0.0, 3.0];
    opt.tell(&rank_two, None).unwrap();
    let (mean, cov) = closed_form_update(&rows, &rank_two, &previous, 0.0);
    assert_policy(&opt, &mean, &cov, 1e-14);
    opt.ask().unwrap();
    assert!(opt.tell(&[1.0; 5], None).unwrap().jitter > 0.0);
}

#[test]
fn samples_from_a_strongly_correlated_covariance_have_its_mean_and_covariance() {
    // Bring the policy to a known full covariance by one tell: 2P samples
    // m +- sqrt(P) L e_k with equal rewards give, by eq. (11) around the
    // previous mean mu, Sigma' = L L^T + (m - mu)(m - mu)^T + min_variance I
    // (checked against the closed form), with a correlation of 0.92 between
    // the first two parameters: the policy of every iteration after the first.
    let p = 3;
    let n = 40_000;
    let previous = vec![0.5, -1.0, 2.0];
    let l = [[2.0, 0.0, 0.0], [1.9, 0.6, 0.0], [-0.7, 0.3, 0.5]];
    let m = [0.8, -1.2, 2.3];
    let mut rows = Vec::new();
    for k in 0..p {
        for sign in [1.0, -1.0] {
            rows.push(
                m.iter().zip(&l).map(|(m, row)| m + sign * (p as f64).sqrt() * row[k]).collect::<Vec<f64>>(),
            );
        }
    }
    let mut rewards = vec![1.0; rows.len()];
    // The other asked samples get reward 0 and do not enter the update.
    rows.resize(n, vec![0.0; p]);
    rewards.resize(n, 0.0);
    let min_variance = 0.01;
    // No bounds: the projection leaves every draw as it is.
    let settings = RwrSettings { min_variance, ..RwrSettings::new(previous.clone(), vec![1.0; p], n, 8) }
        .with_bounds(Bounds::unbounded(p));
    let mut opt = with_pending(&settings.check().unwrap(), &matrix_of(&rows));
    opt.tell(&rewards, None).unwrap();
    let (mean, cov) = closed_form_update(&rows, &rewards, &previous, min_variance);
    assert_policy(&opt, &mean, &cov, 1e-14);
    let corr = |a: usize, b: usize| cov[a][b] / (cov[a][a] * cov[b][b]).sqrt();
    assert!(corr(0, 1) > 0.9, "correlation {}", corr(0, 1));

    let s = opt.ask().unwrap();
    assert_eq!(s.nrows(), n);
    let nf = n as f64;
    let sample_mean: Vec<f64> = (0..p).map(|a| s.column(a).sum() / nf).collect();
    let mut worst: f64 = 0.0;
    for a in 0..p {
        // Standard error of a sample mean: sqrt(Sigma_aa / n). 4.5 of them is
        // a 7e-6 two-sided chance per component for a correct sampler.
        let se = (cov[a][a] / nf).sqrt();
        let z = (sample_mean[a] - mean[a]) / se;
        println!("mean[{a}]: {} vs {} ({z:+.2} standard errors)", sample_mean[a], mean[a]);
        worst = worst.max(z.abs());
        assert!(z.abs() < 4.5, "mean[{a}] = {} vs {} ({z:.1} standard errors)", sample_mean[a], mean[a]);
    }
    for a in 0..p {
        for b in a..p {
            let c = s
                .column(a)
                .iter()
                .zip(s.column(b).iter())
                .map(|(x, y)| (x - sample_mean[a]) * (y - sample_mean[b]))
                .sum::<f64>()
                / (nf - 1.0);
            // Standard error of a Gaussian sample covariance:
            // sqrt((Sigma_aa Sigma_bb + Sigma_ab^2) / n); 5 of them is a 6e-7
            // two-sided chance per entry.
            let se = ((cov[a][a] * cov[b][b] + cov[a][b] * cov[a][b]) / nf).sqrt();
            let z = (c - cov[a][b]) / se;
            println!("cov[{a}][{b}]: {c} vs {} ({z:+.2} standard errors)", cov[a][b]);
            worst = worst.max(z.abs());
            assert!(z.abs() < 5.0, "cov[{a}][{b}] = {c} vs {} ({z:.1} standard errors)", cov[a][b]);
        }
    }
    println!("largest deviation: {worst:.2} standard errors over {n} samples");
}

/// docs/method.md §2.7's feasible set at its edges: a parameter whose bounds
/// are equal is fixed there, also an integer one (its range holds one
/// integer); `min_variance` must be finite and >= 0.
#[test]
fn the_narrowest_valid_bounds_are_accepted_and_min_variance_is_checked() {
    let bounds = Bounds { lower: vec![0.5, 2.0], upper: vec![0.5, 2.0], integer: vec![false, true] };
    let mut opt =
        RwrSettings::new(vec![0.0, 0.0], vec![4.0, 4.0], 20, 3).with_bounds(bounds).check().unwrap();
    let samples = opt.ask().unwrap();
    assert!(samples.column(0).iter().all(|v| *v == 0.5), "{samples}");
    assert!(samples.column(1).iter().all(|v| *v == 2.0), "{samples}");
    for bad in [-1e-9, f64::INFINITY, f64::NAN] {
        let s = RwrSettings { min_variance: bad, ..RwrSettings::new(vec![0.0], vec![1.0], 1, 0) };
        assert!(
            matches!(s.check(), Err(RwrError::BadValue { what: "min_variance", .. })),
            "min_variance {bad} was accepted"
        );
    }
}

/// The per-iteration report of docs/method.md §2.7 on hand-made rewards:
/// mean, population standard deviation, largest reward, zero count, and
/// the best sample so far, which a later equal reward does not replace
/// (the first sample to reach it is kept, in an iteration and across them).
#[test]
fn the_report_and_the_best_sample_follow_hand_made_rewards() {
    let mut opt = rwr(vec![0.0, 0.0], vec![1.0, 1.0], 4, 5);
    assert_eq!((opt.samples(), opt.seed(), opt.iteration()), (4, 5, 0));
    let first = opt.ask().unwrap();
    let stats = opt.tell(&[0.2, 0.9, 0.5, 0.1], None).unwrap();
    let mean = (0.2 + 0.9 + 0.5 + 0.1) / 4.0;
    let var = [0.2f64, 0.9, 0.5, 0.1].iter().map(|r| (r - mean).powi(2)).sum::<f64>() / 4.0;
    assert!((stats.mean_reward - mean).abs() < 1e-15);
    assert!((stats.std_reward - var.sqrt()).abs() < 1e-15, "{} against {}", stats.std_reward, var.sqrt());
    assert_eq!((stats.max_reward, stats.zero_rewards, stats.best_reward), (0.9, 0, 0.9));
    let best = opt.best().unwrap().clone();
    assert_eq!((best.theta.clone(), best.reward), (first.row(1).iter().copied().collect::<Vec<_>>(), 0.9));
    assert_eq!(best.iteration, stats.iteration);
    // An equal reward later is not better.
    opt.ask().unwrap();
    let stats = opt.tell(&[0.9, 0.3, 0.9, 0.0], None).unwrap();
    assert_eq!((stats.zero_rewards, stats.best_reward), (1, 0.9));
    assert_eq!(opt.best().unwrap(), &best);
    // A better one replaces it: the first of two equal ones.
    let third = opt.ask().unwrap();
    let stats = opt.tell(&[0.95, 0.95, 0.0, 0.0], None).unwrap();
    let best = opt.best().unwrap();
    assert_eq!(
        (best.theta.clone(), best.reward, best.iteration),
        (third.row(0).iter().copied().collect::<Vec<_>>(), 0.95, stats.iteration)
    );
}

/// docs/method.md §2.7: the jitter starts at 1e-12 of the largest variance
/// and grows tenfold, so it is that times a power of 10, whatever the scale.
#[test]
fn the_jitter_is_scaled_by_the_largest_variance() {
    let mut opt = rwr(vec![0.0, 0.0, 0.0], vec![300.0, 700.0, 50.0], 5, 2);
    opt.ask().unwrap();
    opt.tell(&[0.0, 0.0, 1.0, 0.0, 0.0], None).unwrap();
    let largest = opt.cov().diagonal().amax();
    opt.ask().unwrap();
    let jitter = opt.tell(&[1.0; 5], None).unwrap().jitter;
    let decades = (jitter / (1e-12 * largest)).log10();
    assert!(
        jitter > 0.0 && (decades - decades.round()).abs() < 1e-9,
        "jitter {jitter}, largest variance {largest}"
    );
}

/// docs/method.md §2.7's feasible set: a bound that is not a number, a
/// lower bound of `+inf` or an upper one of `-inf` (nothing can lie within
/// it) is an error that names the entry.
#[test]
fn bounds_that_are_not_numbers_or_hold_nothing_are_rejected() {
    let check = |lower: f64, upper: f64| {
        let bounds = Bounds { lower: vec![0.0, lower], upper: vec![1.0, upper], integer: vec![false; 2] };
        RwrSettings::new(vec![0.5, 0.0], vec![1.0; 2], 1, 0).with_bounds(bounds).check().map(|_| ())
    };
    let named = |e: Result<(), RwrError>, which: &str| matches!(e, Err(RwrError::BadValue { what, index: 1, .. }) if what == which);
    assert!(named(check(0.0, f64::NAN), "upper"));
    assert!(named(check(f64::NEG_INFINITY, f64::NEG_INFINITY), "upper"));
    assert!(named(check(f64::NAN, 1.0), "lower"));
    assert!(named(check(f64::INFINITY, f64::INFINITY), "lower"));
    assert_eq!(check(f64::NEG_INFINITY, f64::INFINITY), Ok(()));
}

/// The reported standard deviation is the population one of docs/method.md
/// §2.7 also where the rewards agree in all but their last digits (rewards
/// near the optimum): for two rewards it is half their difference, exactly
/// in real numbers. Here they are an odd number of ulps apart, so that
/// their mean is rounded, which a one-pass `sum r^2 - n mean^2` would
/// amplify past the variance itself (cancellation).
#[test]
fn the_reward_spread_is_right_for_nearly_equal_rewards() {
    let low = 0.7f64;
    let high = f64::from_bits(low.to_bits() + 4_500_001);
    let half = (high - low) / 2.0;
    assert!(half > 0.0 && half < 1e-9 * low);
    let mut opt = rwr(vec![0.0], vec![1.0], 2, 3);
    opt.ask().unwrap();
    let stats = opt.tell(&[low, high], None).unwrap();
    assert!((stats.std_reward / half - 1.0).abs() < 1e-9, "{} against {half}", stats.std_reward);
}

/// `opt` with `cov` as its covariance: the saved state edited (a state is
/// checked for dimensions and finiteness only, so this is the public way
/// in for a covariance eq. (11) cannot give).
fn with_cov(opt: &Rwr, cov: &DMatrix<f64>) -> Rwr {
    let mut state: serde_json::Value = serde_json::to_value(opt).unwrap();
    state["cov"] = serde_json::to_value(cov).unwrap();
    Rwr::from_json(&state.to_string()).unwrap()
}

/// docs/method.md §2.7: a covariance that is not positive definite gets
/// `jitter * I`, from 1e-12 of the largest variance, growing tenfold until
/// the factorization succeeds: with an eigenvalue of -3e-8 (largest
/// variance 1) that is the first power of ten above 3e-8, 1e-7, after five
/// failed tries; where not even the largest variance suffices, an error.
#[test]
fn the_jitter_grows_tenfold_until_the_covariance_factors() {
    let opt = rwr(vec![0.0, 0.0], vec![1.0, 1.0], 3, 4);
    let mut indefinite = with_cov(&opt, &DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, -3e-8]));
    indefinite.ask().unwrap();
    let jitter = indefinite.tell(&[1.0, 0.0, 0.0], None).unwrap().jitter;
    assert!((jitter / 1e-7 - 1.0).abs() < 1e-12, "jitter {jitter}");
    let mut hopeless = with_cov(&opt, &DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, -2.0]));
    // The error names the largest jitter tried: 1e-12 of the largest diagonal entry in
    // magnitude (2), grown 10^12 times.
    match hopeless.ask() {
        Err(RwrError::Covariance { jitter }) => assert!((jitter - 2.0).abs() < 1e-9, "jitter {jitter}"),
        other => panic!("expected a covariance error, got {other:?}"),
    }
}

/// JSON has no infinities: an unbounded entry is the text "inf" or "-inf";
/// any other text is an error that quotes it, not some bound.
#[test]
fn a_bound_is_a_number_inf_or_minus_inf() {
    let opt = rwr(vec![0.0, 0.0], vec![1.0, 1.0], 3, 4);
    let mut state: serde_json::Value = serde_json::to_value(&opt).unwrap();
    assert_eq!(state["bounds"]["lower"], serde_json::json!(["-inf", "-inf"]));
    assert_eq!(state["bounds"]["upper"], serde_json::json!(["inf", "inf"]));
    state["bounds"]["lower"] = serde_json::json!([-1.5, "-inf"]);
    let back = Rwr::from_json(&state.to_string()).unwrap();
    assert_eq!(back.bounds().lower, vec![-1.5, f64::NEG_INFINITY]);
    assert_eq!(back.bounds().upper, vec![f64::INFINITY; 2]);
    for bad in ["-infinity", "inf "] {
        state["bounds"]["lower"] = serde_json::json!([0.0, bad]);
        let e = Rwr::from_json(&state.to_string());
        assert!(matches!(&e, Err(RwrError::State(m)) if m.contains(bad)), "{bad}: {e:?}");
    }
}

#[test]
fn rewards_whose_sum_overflows_weigh_the_samples_by_their_ratios() {
    // Eqs. (10)-(11) weigh sample i by R_i / sum_j R_j, which no common
    // factor changes: rewards scaled by 2^1023, finite but summing past
    // f64::MAX, must give the update of the unscaled ones (bit for bit,
    // since a power of two scales without rounding) and finite statistics.
    let rewards = [1.0, 0.5, 0.25, 1.0, 0.75];
    let huge: Vec<f64> = rewards.iter().map(|r| r * 2f64.powi(1023)).collect();
    assert!(huge.iter().all(|r| r.is_finite()) && huge.iter().sum::<f64>().is_infinite());
    let (mut big, mut small) =
        (rwr(vec![1.0, -2.0], vec![4.0, 1.0], 5, 3), rwr(vec![1.0, -2.0], vec![4.0, 1.0], 5, 3));
    let samples = big.ask().unwrap();
    small.ask().unwrap();
    let stats = big.tell(&huge, None).unwrap();
    small.tell(&rewards, None).unwrap();
    assert_eq!(big.mean(), small.mean());
    assert_eq!(big.cov(), small.cov());
    let rows: Vec<Vec<f64>> = samples.row_iter().map(|r| r.iter().copied().collect()).collect();
    let (mean, cov) = closed_form_update(&rows, &rewards, &[1.0, -2.0], 0.0);
    assert_policy(&big, &mean, &cov, 1e-12);
    let n = rewards.len() as f64;
    let plain_mean = rewards.iter().sum::<f64>() / n;
    let plain_std = (rewards.iter().map(|r| (r - plain_mean).powi(2)).sum::<f64>() / n).sqrt();
    let scale = 2f64.powi(1023);
    assert!((stats.mean_reward / scale - plain_mean).abs() < 1e-15, "{}", stats.mean_reward);
    assert!((stats.std_reward / scale - plain_std).abs() < 1e-15, "{}", stats.std_reward);
    assert!(Rwr::from_json(&big.to_json()).is_ok(), "the statistics are a valid state");
}
