use crate::common::{direct_phase, direct_row, max_abs_diff};
use phasemp_core::phase::{PhaseCache, PhaseError, phase, phase_rate, uniform_phase};

#[test]
fn equal_weights_give_exactly_the_uniform_phase() {
    for (t, m, k_phi) in [(2, 9, 1.0), (10, 9, 1.0), (500, 9, 1.0), (777, 4, 30.0), (300, 1, 0.1)] {
        for a in [1.0, 0.37, 12.0] {
            let z = phase(&vec![a; m], t, 0.02, k_phi).unwrap();
            assert!(max_abs_diff(&z, &uniform_phase(t).unwrap()) < 1e-12, "T={t} M={m} a={a}");
        }
    }
}

#[test]
fn starts_at_zero_ends_at_z_exactly_and_increases() {
    let alpha = [1.0, 4.0, 0.2, 7.0, 0.001];
    let z = phase(&alpha, 333, 0.01, 1.0).unwrap();
    assert_eq!(z[0], 0.0);
    assert_eq!(z[332], 100.0);
    assert!(z.windows(2).all(|w| w[1] > w[0]));
}

#[test]
fn scaling_all_weights_changes_nothing() {
    let alpha = [1.0, 3.0, 0.5, 2.0, 9.0, 1.5];
    let z = phase(&alpha, 400, 0.02, 1.0).unwrap();
    for c in [1e-3, 0.5, 7.0, 1e4] {
        let scaled: Vec<f64> = alpha.iter().map(|a| a * c).collect();
        assert!(max_abs_diff(&z, &phase(&scaled, 400, 0.02, 1.0).unwrap()) < 1e-12, "c = {c}");
    }
}

#[test]
fn the_time_step_cancels() {
    let alpha = [1.0, 3.0, 0.5];
    let z = phase(&alpha, 250, 0.02, 1.0).unwrap();
    for dt in [1e-6, 1.0 / 480.0, 3.0] {
        assert_eq!(z, phase(&alpha, 250, dt, 1.0).unwrap());
    }
}

#[test]
fn matches_an_independent_euler_integration() {
    for (alpha, t, k_phi) in [
        (vec![1.0, 2.0, 0.3, 5.0, 1.0, 0.7, 3.0, 2.2, 0.9], 500, 1.0),
        (vec![1.0, 4.0], 400, 30.0),
        (vec![1.0, 0.25], 600, 30.0),
        (vec![2.0], 17, 1.0),
    ] {
        let expected = direct_phase(&alpha, t, 0.0249, k_phi);
        assert!(max_abs_diff(&phase(&alpha, t, 0.0249, k_phi).unwrap(), &expected) < 1e-9);
    }
}

#[test]
fn figure_2_weights_bend_the_phase_the_way_the_paper_says() {
    // alpha_1 < alpha_2: slow first half; alpha_1 > alpha_2: fast first half.
    let slow_start = phase(&[1.0, 4.0], 400, 0.01, 30.0).unwrap();
    let fast_start = phase(&[1.0, 0.25], 600, 0.01, 30.0).unwrap();
    assert!(slow_start[200] < 40.0, "{}", slow_start[200]);
    assert!(fast_start[300] > 60.0, "{}", fast_start[300]);
}

#[test]
fn the_phase_rate_is_the_basis_times_the_weights() {
    // zdot_t = sum_m phi_m(t) alpha_m at t = 1..T-1 (eq. 4), the rows from
    // docs/method.md §2.1 directly: centers (m-1) T/(M-1), variance k_phi T.
    for (alpha, t_steps, k_phi) in [(vec![1.0, 3.0], 101, 1.0), (vec![1.0, 4.0, 0.5, 2.0, 7.0], 400, 30.0)] {
        let rate = phase_rate(&alpha, t_steps, k_phi).unwrap();
        assert_eq!(rate.len(), t_steps - 1);
        let m = alpha.len();
        let centers: Vec<f64> = (0..m).map(|k| k as f64 * t_steps as f64 / (m - 1) as f64).collect();
        let direct: Vec<f64> = (1..t_steps)
            .map(|t| {
                direct_row(t as f64, &centers, k_phi * t_steps as f64)
                    .iter()
                    .zip(&alpha)
                    .map(|(p, a)| p * a)
                    .sum()
            })
            .collect();
        assert!(max_abs_diff(&rate, &direct) < 1e-12, "{}", max_abs_diff(&rate, &direct));
    }
    // At t = 1 the first Gaussian (center 0) dominates, at t = T-1 the second.
    let rate = phase_rate(&[1.0, 3.0], 101, 1.0).unwrap();
    assert!(rate[0] < 1.5 && rate[99] > 2.5);
    assert!(rate.windows(2).all(|w| w[1] >= w[0]));
}

#[test]
fn uniform_phase_is_z_t_minus_1_over_t_minus_1() {
    let z = uniform_phase(5).unwrap();
    assert_eq!(z, vec![0.0, 25.0, 50.0, 75.0, 100.0]);
    assert!(uniform_phase(1).is_err());
}

#[test]
fn cached_and_fresh_phases_agree_to_the_bit() {
    let cache = PhaseCache::new(3, 1.0, 1 << 20);
    let alpha = [1.0, 0.3, 2.0];
    for t in [10, 500, 10, 499, 500] {
        assert_eq!(cache.phase(&alpha, t).unwrap(), phase(&alpha, t, 0.01, 1.0).unwrap());
    }
    // A cache too small to keep anything computes the same.
    assert_eq!(PhaseCache::new(3, 1.0, 0).phase(&alpha, 500).unwrap(), cache.phase(&alpha, 500).unwrap());
}

#[test]
fn the_cached_basis_is_the_phase_rate_basis() {
    // Row counts on and off the cache's blocks of rows.
    for (t, m) in [(2, 1), (9, 3), (10, 9), (17, 4), (500, 9), (777, 2)] {
        let cache = PhaseCache::new(m, 1.5, 1 << 20);
        for _ in 0..2 {
            assert_eq!(*cache.basis(t).unwrap(), phasemp_core::basis::phase_rate_basis(t, m, 1.5).unwrap());
        }
    }
}

#[test]
fn bad_phase_input_is_rejected() {
    assert!(matches!(phase(&[1.0, 0.0], 10, 0.1, 1.0), Err(PhaseError::BadAlpha { index: 1, .. })));
    assert!(matches!(phase(&[1.0, -1.0], 10, 0.1, 1.0), Err(PhaseError::BadAlpha { index: 1, .. })));
    assert!(matches!(phase(&[f64::NAN], 10, 0.1, 1.0), Err(PhaseError::BadAlpha { index: 0, .. })));
    assert!(matches!(phase(&[f64::INFINITY], 10, 0.1, 1.0), Err(PhaseError::BadAlpha { .. })));
    assert!(matches!(phase(&[1.0], 1, 0.1, 1.0), Err(PhaseError::Basis(_))));
    assert!(matches!(phase(&[], 10, 0.1, 1.0), Err(PhaseError::Basis(_))));
    assert_eq!(phase(&[1.0], 10, 0.0, 1.0), Err(PhaseError::BadTimeStep(0.0)));
    assert!(matches!(phase(&[1.0], 10, -1.0, 1.0), Err(PhaseError::BadTimeStep(_))));
    assert!(matches!(phase(&[1.0], 10, 0.1, -1.0), Err(PhaseError::Basis(_))));
    let cache = PhaseCache::new(2, 1.0, 100);
    assert!(matches!(cache.phase(&[1.0], 10), Err(PhaseError::AlphaLength { got: 1, expected: 2 })));
}

#[test]
fn the_last_sample_is_z_exactly_for_every_length() {
    // docs/method.md §2.4: the code sets the last sample to Z after scaling,
    // rather than trusting s_T * (Z / s_T) to round back to Z.
    let cache = PhaseCache::new(3, 1.0, 1 << 20);
    for t in 2..300 {
        for alpha in [[1.0, 0.37, 5.0], [1.0, 3.1, 0.2], [2.0, 2.0, 2.0]] {
            assert_eq!(phase(&alpha, t, 0.01, 1.0).unwrap().last(), Some(&100.0), "T = {t}, alpha {alpha:?}");
            assert_eq!(cache.phase(&alpha, t).unwrap().last(), Some(&100.0), "T = {t}, alpha {alpha:?}");
        }
    }
}
