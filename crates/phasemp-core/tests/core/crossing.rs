use nalgebra::DMatrix;
use phasemp_core::crossing::{CrossingError, crosses, first_crossing, velocities};
use phasemp_core::reward::{RewardError, Target, reward};

fn one_joint(values: &[f64]) -> DMatrix<f64> {
    DMatrix::from_column_slice(values.len(), 1, values)
}

#[test]
fn a_ramp_crosses_where_the_closed_form_says() {
    // q = 0.3 t dt with dt = 0.1: passes 1.0 between samples 33 and 34.
    let q = DMatrix::from_fn(100, 2, |t, j| if j == 0 { 0.3 * t as f64 * 0.1 } else { -(t as f64) * 0.01 });
    let c = first_crossing(&q, 0.1, 0, 1.0).unwrap().unwrap();
    assert_eq!(c.index, 33);
    assert!((c.time - 3.3).abs() < 1e-12);
    assert!((c.velocity[0] - 0.3).abs() < 1e-12);
    assert!((c.velocity[1] + 0.1).abs() < 1e-12, "velocity of every joint at that index");
}

#[test]
fn touching_and_plateaus_follow_the_rule() {
    // Landing exactly on p counts at the interval that reaches it.
    assert_eq!(first_crossing(&one_joint(&[0.0, 0.5, 1.0]), 1.0, 0, 0.5).unwrap().unwrap().index, 0);
    // A plateau at p is skipped (q_t == q_t+1) until the joint moves off it.
    assert_eq!(first_crossing(&one_joint(&[0.5, 0.5, 0.5, 0.7]), 1.0, 0, 0.5).unwrap().unwrap().index, 2);
    // Going down through p counts as well.
    assert_eq!(first_crossing(&one_joint(&[1.0, 0.8, 0.2]), 1.0, 0, 0.5).unwrap().unwrap().index, 1);
    // Only the first crossing counts.
    assert_eq!(first_crossing(&one_joint(&[0.0, 1.0, 0.0, 1.0]), 1.0, 0, 0.5).unwrap().unwrap().index, 0);
    assert_eq!(first_crossing(&one_joint(&[0.0, 0.2, 0.4]), 1.0, 0, 0.5).unwrap(), None);
}

#[test]
fn values_extremely_close_to_p_do_not_fake_a_crossing() {
    // (q_t - p)(q_t+1 - p) = 1e-400 underflows to 0 in floating point.
    assert!(!crosses(1e-200, 2e-200, 0.0));
    assert!(crosses(-1e-200, 2e-200, 0.0));
    assert!(!crosses(f64::NAN, 1.0, 0.5));
}

#[test]
fn velocities_are_forward_differences() {
    let v = velocities(&one_joint(&[0.0, 1.0, 4.0, 9.0]), 0.5).unwrap();
    assert_eq!(v.as_slice(), &[2.0, 6.0, 10.0]);
    assert!(matches!(velocities(&one_joint(&[1.0]), 0.5), Err(CrossingError::TooShort(1))));
    // Two samples, the shortest trajectory with a velocity: one row.
    let two = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 0.5, 0.0]);
    assert_eq!(velocities(&two, 0.25).unwrap(), DMatrix::from_row_slice(1, 2, &[2.0, -4.0]));
    assert_eq!(first_crossing(&two, 0.25, 0, 0.1).unwrap().expect("joint 1 crosses 0.1").index, 0);
}

#[test]
fn reward_is_exp_minus_beta_norm() {
    let r = reward(&[2.0, 0.1, -0.2], &[1.7, 0.5, -0.2], 10.0).unwrap();
    assert!((r - (-10.0 * 0.5f64).exp()).abs() < 1e-15);
    assert_eq!(reward(&[1.0], &[5.0], 0.0).unwrap(), 1.0);
    assert!(matches!(reward(&[1.0], &[1.0, 2.0], 10.0), Err(RewardError::LengthMismatch { .. })));
    assert!(matches!(reward(&[1.0], &[1.0], -1.0), Err(RewardError::BadValue { .. })));
}

#[test]
fn the_papers_target_doubles_one_joint_and_keeps_the_others() {
    let q = DMatrix::from_fn(100, 2, |t, j| if j == 0 { 0.3 * t as f64 * 0.1 } else { 0.02 * t as f64 });
    let target = Target::velocity_ratio(&q, 0.1, 0, 1.0, 2.0).unwrap();
    assert_eq!(target.joint, 0);
    assert!((target.velocity[0] - 0.6).abs() < 1e-12 && (target.velocity[1] - 0.2).abs() < 1e-12);
    assert!(matches!(
        Target::velocity_ratio(&q, 0.1, 0, 100.0, 2.0),
        Err(RewardError::OriginalDoesNotCross { joint: 0, .. })
    ));
}

#[test]
fn a_target_is_checked_against_the_trajectories_it_is_for() {
    let target = Target { joint: 1, position: 0.1, velocity: nalgebra::DVector::from_vec(vec![1.0, 2.0]) };
    assert_eq!(target.check(2), Ok(()));
    let err = |t: &Target, joints| t.check(joints).unwrap_err();
    assert_eq!(err(&target, 1), RewardError::Crossing(CrossingError::NoSuchJoint { joint: 1, joints: 1 }));
    assert_eq!(err(&target, 3), RewardError::LengthMismatch { velocity: 3, target: 2 });
    let far = Target { position: f64::INFINITY, ..target.clone() };
    assert!(matches!(err(&far, 2), RewardError::Crossing(CrossingError::BadPosition(_))));
    let nan = Target { velocity: nalgebra::DVector::from_vec(vec![1.0, f64::NAN]), ..target };
    assert!(matches!(err(&nan, 2), RewardError::BadValue { what: "target velocity", .. }));
}

#[test]
fn bad_crossing_input_is_rejected() {
    let q = one_joint(&[0.0, 1.0]);
    assert!(matches!(first_crossing(&q, 0.0, 0, 0.5), Err(CrossingError::BadTimeStep(_))));
    assert!(matches!(
        first_crossing(&q, 1.0, 1, 0.5),
        Err(CrossingError::NoSuchJoint { joint: 1, joints: 1 })
    ));
    assert!(matches!(first_crossing(&q, 1.0, 0, f64::NAN), Err(CrossingError::BadPosition(_))));
}
