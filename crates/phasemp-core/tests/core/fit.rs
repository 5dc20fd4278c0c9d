use nalgebra::DMatrix;
use phasemp_core::basis::shape_basis;
use phasemp_core::phase::uniform_phase;
use phasemp_core::primitive::{FitSettings, Primitive, PrimitiveError};

fn settings(n: usize, variance: f64, ridge: f64) -> FitSettings {
    FitSettings { n, variance, ridge }
}

#[test]
fn recovers_the_weights_of_a_trajectory_in_the_span_of_the_basis() {
    // A well-conditioned basis, so the weights themselves are identifiable.
    let (t, n) = (300, 6);
    let psi = shape_basis(&uniform_phase(t).unwrap(), n, 150.0).unwrap();
    let w = DMatrix::from_fn(n, 2, |i, j| (i as f64 * 0.7 + j as f64).sin());
    let fit = Primitive::fit(&(&psi * &w), &settings(n, 150.0, 0.0)).unwrap();
    assert_eq!(fit.rank, n);
    assert!((fit.primitive.weights() - &w).amax() < 1e-9);
    assert!(fit.rms_residual < 1e-12);
}

#[test]
fn least_squares_matches_the_normal_equations() {
    let (t, n) = (200, 8);
    let tau = DMatrix::from_fn(t, 3, |i, j| ((i as f64) * 0.05 + j as f64).cos() + 0.01 * (i % 7) as f64);
    let psi = shape_basis(&uniform_phase(t).unwrap(), n, 60.0).unwrap();
    for ridge in [0.0, 1e-3, 0.5] {
        let lhs = psi.transpose() * &psi + DMatrix::identity(n, n) * ridge;
        let expected = lhs.cholesky().unwrap().solve(&(psi.transpose() * &tau));
        let fit = Primitive::fit(&tau, &settings(n, 60.0, ridge)).unwrap();
        assert!((fit.primitive.weights() - &expected).amax() < 1e-8, "ridge {ridge}");
    }
}

#[test]
fn ridge_shrinks_the_weights() {
    let t = 400;
    let tau = DMatrix::from_fn(t, 1, |i, _| (i as f64 * 0.03).sin());
    let norm = |ridge| Primitive::fit(&tau, &settings(20, 100.0, ridge)).unwrap().primitive.weights().norm();
    assert!(norm(0.0) > norm(1e-6) && norm(1e-6) > norm(1e-2) && norm(1e-2) > norm(10.0));
}

#[test]
fn the_residual_of_the_papers_fit_is_orthogonal_to_the_basis() {
    // The defining property of least squares: Psi^T (Psi w - tau) = 0.
    let setup = crate::common::paper_setup();
    let tau = phasemp_core::spline::compress(&crate::common::synthetic_putt(), 480.0, 500).unwrap().positions;
    let z = uniform_phase(500).unwrap();
    let psi = shape_basis(&z, 20, 100.0).unwrap();
    let residual = setup.primitive.trajectory(&z, 1.0).unwrap() - &tau;
    let normal = psi.transpose() * &residual;
    assert!(normal.amax() < 1e-9 * (psi.transpose() * &tau).amax(), "{}", normal.amax());
}

#[test]
fn a_rank_deficient_system_gets_the_minimum_norm_solution_not_nan() {
    // Huge variance: every basis function is the same constant.
    let tau = DMatrix::from_element(30, 1, 2.0);
    let fit = Primitive::fit(&tau, &settings(5, 1e300, 0.0)).unwrap();
    assert!(fit.rank < 5);
    let w = fit.primitive.weights();
    assert!(w.iter().all(|v| v.is_finite()));
    // Each column is 1/5 everywhere, so any w with sum 10 fits; the
    // minimum-norm one spreads it evenly.
    assert!(w.iter().all(|v| (v - 2.0).abs() < 1e-9), "{w}");
}

#[test]
fn the_amplitude_scales_the_trajectory() {
    let setup = crate::common::paper_setup();
    let z = uniform_phase(100).unwrap();
    let q1 = setup.primitive.trajectory(&z, 1.0).unwrap();
    let q2 = setup.primitive.trajectory(&z, 2.5).unwrap();
    assert!((q2 - q1 * 2.5).amax() < 1e-12);
}

#[test]
fn bad_demonstrations_are_rejected() {
    let ok = DMatrix::from_element(50, 2, 1.0);
    let s = FitSettings::default();
    assert_eq!(
        Primitive::fit(&DMatrix::zeros(10, 2), &s).unwrap_err(),
        PrimitiveError::TooFewSamples { samples: 10, basis: 20 }
    );
    assert_eq!(Primitive::fit(&DMatrix::zeros(50, 0), &s).unwrap_err(), PrimitiveError::NoJoints);
    let mut bad = ok.clone();
    bad[(7, 1)] = f64::NAN;
    assert!(matches!(Primitive::fit(&bad, &s), Err(PrimitiveError::NonFinite { sample: 7, joint: 1, .. })));
    bad[(7, 1)] = f64::INFINITY;
    assert!(matches!(Primitive::fit(&bad, &s), Err(PrimitiveError::NonFinite { .. })));
    assert!(matches!(Primitive::fit(&ok, &settings(0, 100.0, 0.0)), Err(PrimitiveError::Basis(_))));
    assert!(matches!(Primitive::fit(&ok, &settings(5, -1.0, 0.0)), Err(PrimitiveError::Basis(_))));
    assert_eq!(Primitive::fit(&ok, &settings(5, 1.0, -1.0)).unwrap_err(), PrimitiveError::BadRidge(-1.0));
    let primitive = Primitive::fit(&ok, &s).unwrap().primitive;
    assert!(primitive.trajectory(&[1.0, f64::NAN], 1.0).is_err());
    assert!(primitive.trajectory(&[1.0], f64::INFINITY).is_err());
    assert!(primitive.with_weights(DMatrix::zeros(3, 2)).is_err());
}
