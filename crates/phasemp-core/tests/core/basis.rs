use crate::common::{direct_row, max_abs_diff};
use phasemp_core::basis::{BasisError, GaussianBasis, phase_rate_basis, shape_basis};

#[test]
fn shape_basis_matches_the_direct_formula() {
    let centers: Vec<f64> = (0..20).map(|k| k as f64 * 100.0 / 19.0).collect();
    let z: Vec<f64> = (0..=400).map(|i| -50.0 + i as f64 * 0.5).collect();
    let psi = shape_basis(&z, 20, 100.0).unwrap();
    assert_eq!(psi.shape(), (z.len(), 20));
    for (i, &x) in z.iter().enumerate() {
        let row: Vec<f64> = psi.row(i).iter().copied().collect();
        assert!(max_abs_diff(&row, &direct_row(x, &centers, 100.0)) < 1e-13, "x = {x}");
    }
}

#[test]
fn rows_sum_to_one_and_stay_finite_far_from_all_centers() {
    let basis = GaussianBasis::shape(20, 1.0).unwrap();
    let mut row = vec![0.0; 20];
    for x in [-1e12, -1e6, -3.0, 0.0, 37.3, 100.0, 250.0, 1e6, 1e12] {
        basis.row(x, &mut row);
        assert!(row.iter().all(|v| v.is_finite() && *v >= 0.0), "x = {x}: {row:?}");
        assert!((row.iter().sum::<f64>() - 1.0).abs() < 1e-14, "x = {x}");
    }
    // Far below the first center everything sits on the first function.
    basis.row(-1e6, &mut row);
    assert_eq!(row[0], 1.0);
    basis.row(1e6, &mut row);
    assert_eq!(row[19], 1.0);
}

#[test]
fn a_basis_is_symmetric_about_the_middle_of_its_centers() {
    let basis = GaussianBasis::shape(7, 80.0).unwrap();
    let (mut a, mut b) = (vec![0.0; 7], vec![0.0; 7]);
    for x in [3.0, 17.5, 42.0] {
        basis.row(x, &mut a);
        basis.row(100.0 - x, &mut b);
        for k in 0..7 {
            assert!((a[k] - b[6 - k]).abs() < 1e-14);
        }
    }
}

#[test]
fn phase_rate_basis_uses_time_steps_and_variance_k_phi_t() {
    let (t, m, k_phi) = (120, 5, 1.5);
    let phi = phase_rate_basis(t, m, k_phi).unwrap();
    assert_eq!(phi.shape(), (t - 1, m));
    let centers: Vec<f64> = (0..m).map(|k| k as f64 * t as f64 / (m - 1) as f64).collect();
    for step in 1..t {
        let row: Vec<f64> = phi.row(step - 1).iter().copied().collect();
        let expected = direct_row(step as f64, &centers, k_phi * t as f64);
        assert!(max_abs_diff(&row, &expected) < 1e-13, "t = {step}");
    }
}

/// Narrow phase-rate bases (`T / ((M-1)^2 k_phi)` large: neighbouring
/// Gaussians are thousands of variances apart) used to give NaN rows; every
/// row must stay finite, sum to 1 and match the direct formula.
#[test]
fn narrow_phase_rate_bases_stay_finite_and_exact() {
    for (t, m, k_phi) in [(500, 9, 0.01), (800, 2, 1e-3), (48_500, 9, 1.0), (500, 9, 1e-6)] {
        let phi = phase_rate_basis(t, m, k_phi).unwrap();
        let centers: Vec<f64> = (0..m).map(|k| k as f64 * t as f64 / (m - 1) as f64).collect();
        for step in (1..t).step_by((t / 97).max(1)).chain([1, t / 2, t - 1]) {
            let row: Vec<f64> = phi.row(step - 1).iter().copied().collect();
            assert!(row.iter().all(|v| v.is_finite()), "T {t}, M {m}, k_phi {k_phi}, t {step}: {row:?}");
            assert!((row.iter().sum::<f64>() - 1.0).abs() < 1e-12, "T {t}, t {step}");
            let expected = direct_row(step as f64, &centers, k_phi * t as f64);
            assert!(max_abs_diff(&row, &expected) < 1e-12, "T {t}, M {m}, k_phi {k_phi}, t {step}");
        }
    }
}

#[test]
fn one_phase_function_is_a_constant_rate() {
    let phi = phase_rate_basis(50, 1, 1.0).unwrap();
    assert!(phi.iter().all(|v| *v == 1.0));
}

#[test]
fn bad_basis_parameters_are_rejected() {
    assert_eq!(shape_basis(&[1.0], 0, 100.0), Err(BasisError::NoFunctions));
    assert_eq!(shape_basis(&[1.0], 3, 0.0), Err(BasisError::BadVariance(0.0)));
    assert_eq!(shape_basis(&[1.0], 3, -2.0), Err(BasisError::BadVariance(-2.0)));
    assert!(matches!(shape_basis(&[1.0], 3, f64::NAN), Err(BasisError::BadVariance(_))));
    assert!(matches!(shape_basis(&[1.0, f64::NAN], 3, 1.0), Err(BasisError::BadPoint { index: 1, .. })));
    assert_eq!(phase_rate_basis(1, 3, 1.0), Err(BasisError::TooFewSteps(1)));
    assert_eq!(phase_rate_basis(10, 3, 0.0), Err(BasisError::BadVarianceFactor(0.0)));
}

#[test]
fn a_basis_states_its_size_variance_and_centers() {
    // docs/method.md §2.2 and §2.4: N centers (n-1) Z/(N-1), M centers (m-1) T/(M-1).
    let shape = GaussianBasis::shape(5, 100.0).unwrap();
    assert_eq!((shape.len(), shape.is_empty(), shape.variance()), (5, false, 100.0));
    assert_eq!((0..5).map(|k| shape.center(k)).collect::<Vec<_>>(), vec![0.0, 25.0, 50.0, 75.0, 100.0]);
    let rate = GaussianBasis::phase_rate(400, 3, 30.0).unwrap();
    assert_eq!((rate.len(), rate.is_empty(), rate.variance()), (3, false, 12000.0));
    assert_eq!((0..3).map(|k| rate.center(k)).collect::<Vec<_>>(), vec![0.0, 200.0, 400.0]);
    let one = GaussianBasis::shape(1, 2.0).unwrap();
    assert_eq!((one.len(), one.is_empty(), one.center(0)), (1, false, 0.0));
}

/// Centers off the origin and neighbours so far apart (s^2/h = 1000) that
/// the per-center factor exp(-s^2/h) underflows: every value that is a
/// normal number still has full relative precision against the direct
/// formula (the neighbours of the nearest center are e^-600 and less), and
/// the ones that underflow there are 0 or below it here too.
#[test]
fn every_normal_value_is_relatively_exact_on_an_offset_narrow_basis() {
    let (first, spacing, count, h) = (50.0, 1.0, 20, 1e-3);
    let basis = GaussianBasis::new(first, spacing, count, h).unwrap();
    let centers: Vec<f64> = (0..count).map(|k| first + k as f64 * spacing).collect();
    let mut row = vec![0.0; count];
    for k in [0, 1, 7, 18, 19] {
        for d in [-0.15, -0.05, 0.0, 0.1, 0.19] {
            let x = centers[k] + d;
            basis.row(x, &mut row);
            let expected = direct_row(x, &centers, h);
            for (j, (got, want)) in row.iter().zip(&expected).enumerate() {
                if *want >= f64::MIN_POSITIVE {
                    assert!((got / want - 1.0).abs() < 1e-9, "x {x}, center {j}: {got} against {want}");
                } else {
                    assert!(*got < 1e-300, "x {x}, center {j}: {got} against {want}");
                }
            }
        }
    }
}
