use nalgebra::DMatrix;
use phasemp_core::crossing::{
    CrossingCounter, CrossingError, crosses, first_crossing, nth_crossing, velocities,
};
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
    let target = Target::new(1, 0.1, nalgebra::DVector::from_vec(vec![1.0, 2.0]));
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

/// The n-th crossing written from the documented rule, independently of
/// the counter: crossing intervals found by [`crosses`], each after the
/// previous one's end, which is the first later sample not at `p`.
fn nth_by_rule(q: &[f64], p: f64, n: usize) -> Option<usize> {
    let mut from = 0;
    for k in 1..=n {
        let t = (from..q.len().saturating_sub(1)).find(|&t| crosses(q[t], q[t + 1], p))?;
        if k == n {
            return Some(t);
        }
        from = (t + 1..q.len()).find(|&s| q[s] != p)?;
    }
    None
}

#[test]
fn later_crossings_count_passages_through_the_position() {
    let at = |values: &[f64], p, n| nth_crossing(&one_joint(values), 1.0, 0, p, n).unwrap().map(|c| c.index);
    // Up, down, up through 0.5: three crossings, then none.
    let zigzag = [0.0, 1.0, 0.0, 1.0];
    assert_eq!([1, 2, 3, 4].map(|n| at(&zigzag, 0.5, n)), [Some(0), Some(1), Some(2), None]);
    // Reaching the position, resting on it and going on is one crossing.
    let through = [0.0, 0.5, 0.5, 1.0, 0.0];
    assert_eq!([1, 2, 3].map(|n| at(&through, 0.5, n)), [Some(0), Some(3), None]);
    // Touching it and going back is a crossing, and so is reaching it again.
    let touches = [-1.0, 0.0, -1.0, 0.0, 1.0];
    assert_eq!([1, 2, 3].map(|n| at(&touches, 0.0, n)), [Some(0), Some(2), None]);
    // The second crossing's velocity is at its own interval.
    let c = nth_crossing(&one_joint(&zigzag), 0.5, 0, 0.5, 2)
        .expect("a valid lookup")
        .expect("the zigzag crosses 0.5 twice");
    assert_eq!((c.index, c.time, c.velocity[0]), (1, 0.5, -2.0));
    assert_eq!(nth_crossing(&one_joint(&zigzag), 1.0, 0, 0.5, 0), Err(CrossingError::NoCrossingNumber));
    assert_eq!(CrossingCounter::new(0.5, 0).unwrap_err(), CrossingError::NoCrossingNumber);
}

#[test]
fn the_counter_fed_sample_by_sample_finds_the_crossing_once_known() {
    let q = [0.0, 1.0, 0.5, 0.5, 0.0, 1.0];
    let mut counter = CrossingCounter::new(0.5, 2).unwrap();
    let answers: Vec<Option<usize>> = q.iter().map(|&x| counter.push(x)).collect();
    // The second crossing (down, resting at 0.5) is known at sample 2 and kept.
    assert_eq!(answers, [None, None, Some(1), Some(1), Some(1), Some(1)]);
    assert_eq!((counter.found(), counter.seen()), (Some(1), 2));
    let mut all = CrossingCounter::new(0.5, usize::MAX).unwrap();
    q.iter().for_each(|&x| _ = all.push(x));
    assert_eq!((all.found(), all.seen()), (None, 3), "up, down (with a rest), up");
}

proptest::proptest! {
    /// On random walks over a grid that lands on the position exactly, the
    /// n-th crossing is the rule's, the first is `first_crossing`'s, and
    /// later ones come strictly later.
    #[test]
    fn nth_crossing_follows_the_rule(steps in proptest::collection::vec(-2i32..=2, 2..60), p in -2i32..=2) {
        let mut level = 0i32;
        let q: Vec<f64> = steps.iter().map(|s| { level += s; f64::from(level) * 0.25 }).collect();
        let p = f64::from(p) * 0.25;
        let m = one_joint(&q);
        let first = first_crossing(&m, 1.0, 0, p).unwrap().map(|c| c.index);
        proptest::prop_assert_eq!(nth_crossing(&m, 1.0, 0, p, 1).unwrap().map(|c| c.index), first);
        let mut previous = None;
        for n in 1..=q.len() {
            let found = nth_crossing(&m, 1.0, 0, p, n).unwrap().map(|c| c.index);
            proptest::prop_assert_eq!(found, nth_by_rule(&q, p, n), "crossing {}", n);
            if let (Some(a), Some(b)) = (previous, found) {
                proptest::prop_assert!(b > a);
            }
            if found.is_none() {
                break;
            }
            previous = found;
        }
    }
}

#[test]
fn a_target_at_a_later_crossing_measures_the_original_there() {
    // Joint 1 goes up through 0.5, down through it, up again; joint 2 ramps.
    let q = DMatrix::from_row_slice(5, 2, &[0.0, 0.0, 1.0, 0.1, 0.0, 0.2, 1.0, 0.3, 1.5, 0.4]);
    let target =
        Target::new(0, 0.5, nalgebra::DVector::zeros(0)).at_crossing(2).with_ratio_of(&q, 1.0, 0.5).unwrap();
    assert_eq!(target.velocity.as_slice(), &[-0.5, 0.1], "half of joint 1's -1 rad/s going down");
    let found = target.crossing_on(&q, 1.0).expect("a valid lookup").expect("the target crossing is there");
    assert_eq!(found.index, 1);
    let fourth = Target::new(0, 0.5, nalgebra::DVector::zeros(0)).at_crossing(4).with_ratio_of(&q, 1.0, 2.0);
    let e = fourth.unwrap_err();
    assert_eq!(e, RewardError::OriginalDoesNotCross { joint: 0, position: 0.5, crossing: 4 });
    assert_eq!(e.to_string(), "the original trajectory's joint 1 crosses 0.5 fewer than 4 times");
    let zero = Target { crossing: 0, ..target };
    assert_eq!(zero.check(2), Err(RewardError::Crossing(CrossingError::NoCrossingNumber)));
}
