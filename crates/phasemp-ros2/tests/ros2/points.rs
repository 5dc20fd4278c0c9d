//! The points sent and the recording's resampling, against closed forms:
//! the spline reproduces a straight line exactly.

use crate::helpers::{names, state};
use nalgebra::DMatrix;
use phasemp_ros2::points::{Points, Recording, RecordingError};

#[test]
fn the_points_are_at_the_chosen_rate_and_end_at_the_trajectorys_end() {
    // q = 0.3 + 2 t (joint 1), -t (joint 2) at 480 Hz for 1.0125 s.
    let (dt, n) = (1.0 / 480.0, 487);
    let q = DMatrix::from_fn(n, 2, |i, j| if j == 0 { 0.3 + 2.0 * i as f64 * dt } else { -(i as f64) * dt });
    let p = Points::sampled(&q, dt, 100.0).unwrap();
    let end = (n - 1) as f64 * dt;
    assert_eq!(p.times.len(), 103, "0, 0.01, ..., 1.01 and the end");
    assert!(p.times[..102].iter().enumerate().all(|(k, t)| (t - k as f64 / 100.0).abs() < 1e-15));
    assert_eq!(p.duration(), end);
    for (k, t) in p.times.iter().enumerate() {
        assert!((p.positions[(k, 0)] - (0.3 + 2.0 * t)).abs() < 1e-12);
        assert!((p.positions[(k, 1)] + t).abs() < 1e-12);
        assert!((p.velocities[(k, 0)] - 2.0).abs() < 1e-9);
        assert!((p.velocities[(k, 1)] + 1.0).abs() < 1e-9);
    }
    let dense = Points::at_samples(&q, dt).unwrap();
    assert_eq!(dense.times.len(), n);
    assert_eq!(dense.positions, q);
}

#[test]
fn a_recording_picks_its_joints_by_name_skips_messages_without_them_and_resamples_by_stamp() {
    let joints = names(&["elbow", "shoulder"]);
    let mut r = Recording::new(&joints);
    // Irregular stamps from 100 s on; the robot's order has a gripper first
    // and the joints reversed; every fifth message is the gripper alone.
    let stamps: Vec<f64> =
        (0..200).map(|k| 100.0 + k as f64 / 480.0 + 3e-4 * ((k * 7 % 5) as f64 - 2.0) / 5.0).collect();
    let line = |t: f64| (1.0 - 0.5 * (t - 100.0), 0.25 * (t - 100.0));
    for (k, &t) in stamps.iter().enumerate() {
        if k % 5 == 0 {
            assert!(!r.push(&state(t, &["gripper"], &[0.0])), "the gripper alone is not the robot heard");
        }
        let (elbow, shoulder) = line(t);
        assert!(r.push(&state(t, &["gripper", "shoulder", "elbow"], &[9.0, shoulder, elbow])));
    }
    // A repeated stamp and one going back are skipped, though the robot is heard.
    assert!(r.push(&state(stamps[199], &["shoulder", "elbow"], &[5.0, 5.0])));
    assert!(r.push(&state(stamps[100], &["elbow", "shoulder"], &[5.0, 5.0])));
    // A message whose positions lack a joint is skipped.
    assert!(!r.push(&state(200.0, &["shoulder", "elbow"], &[0.0])));
    assert_eq!((r.len(), r.skipped), (200, 40 + 2 + 1));
    let (q, dt) = r.resampled().unwrap();
    let (start, end) = (stamps[0], stamps[199]);
    // The stamps are whole nanoseconds.
    assert!((dt - (end - start) / 199.0).abs() < 1e-11);
    assert_eq!(q.nrows(), 200);
    for k in 0..200 {
        let (elbow, shoulder) = line(start + k as f64 * dt);
        assert!((q[(k, 0)] - elbow).abs() < 1e-9 && (q[(k, 1)] - shoulder).abs() < 1e-9, "sample {k}");
    }
    assert_eq!(r.last().unwrap(), &[line(end).0, line(end).1]);
}

#[test]
fn a_recording_of_fewer_than_two_samples_cannot_be_measured() {
    let mut r = Recording::new(&names(&["a"]));
    assert_eq!(r.resampled().unwrap_err(), RecordingError::TooShort(0));
    r.push(&state(1.0, &["a"], &[0.0]));
    let e = r.resampled().unwrap_err();
    assert!(e.to_string().contains("1 joint states with every joint were recorded"), "{e}");
}
