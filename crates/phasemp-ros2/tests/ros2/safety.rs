//! The limit checks against closed forms: a sine's peak speed and peak
//! position, and the rest-to-rest move to the start pose.

use crate::helpers::names;
use phasemp_ros2::points::{Points, rest_to_rest};
use phasemp_ros2::safety::{Bound, Limits};

/// `q_j(t) = A_j sin(w t)` at step `dt` over one period.
fn sine(amplitudes: &[f64], w: f64, dt: f64) -> Points {
    let n = (2.0 * std::f64::consts::PI / w / dt).round() as usize + 1;
    let times: Vec<f64> = (0..n).map(|i| i as f64 * dt).collect();
    let q = nalgebra::DMatrix::from_fn(n, amplitudes.len(), |i, j| amplitudes[j] * (w * times[i]).sin());
    let v = nalgebra::DMatrix::from_fn(n, amplitudes.len(), |i, j| amplitudes[j] * w * (w * times[i]).cos());
    Points { times, positions: q, velocities: v }
}

#[test]
fn a_trajectory_inside_its_limits_passes_and_one_beyond_them_is_caught_where_it_leaves_them() {
    let (a, w) = ([0.5, 0.2], 4.0);
    let points = sine(&a, w, 1e-3);
    let joints = names(&["j1", "j2"]);
    // Peak speed A w = 2.0 and 0.8 rad/s at t = 0; peak position A at t = pi / (2 w).
    let inside = Limits::new(&[[-0.51, 0.51], [-0.21, 0.21]], &[2.01, 0.81], 2).unwrap();
    inside.check(&points, &joints, "the trajectory").unwrap();
    let slow = Limits::new(&[[-0.51, 0.51], [-0.21, 0.21]], &[2.01, 0.79], 2).unwrap();
    let v = slow.check(&points, &joints, "the trajectory").unwrap_err();
    assert_eq!((v.index, v.bound, v.time, v.joint.as_str()), (1, Bound::Speed, 0.0, "j2"));
    assert_eq!(v.cause(), "velocity_limit");
    let low = Limits::new(&[[-0.51, 0.49], [-0.21, 0.21]], &[2.01, 0.81], 2).unwrap();
    let v = low.check(&points, &joints, "the trajectory").unwrap_err();
    assert_eq!((v.index, v.bound, v.cause()), (0, Bound::Upper, "position_limit"));
    // sin(w t) = 0.49 / 0.5 first at t = asin(0.98) / w.
    let first = (0.98f64).asin() / w;
    assert!(v.time >= first && v.time < first + 1e-3, "{} vs {first}", v.time);
    assert!(v.to_string().contains("the trajectory leaves the limits at"), "{v}");
    assert!(v.to_string().contains("joint 1 (j1) has a position"), "{v}");
    assert!(v.to_string().contains("above the upper limit 0.49 rad"), "{v}");
    let negative = Limits::new(&[[-0.4, 0.51], [-0.21, 0.21]], &[2.01, 0.81], 2).unwrap();
    let v = negative.check(&points, &joints, "the trajectory").unwrap_err();
    assert_eq!(v.bound, Bound::Lower);
    assert!(v.time > std::f64::consts::PI / w, "the sine goes below -0.4 in its second half");
}

#[test]
fn a_non_finite_point_leaves_every_limit() {
    let mut points = sine(&[0.1], 1.0, 0.01);
    points.positions[(3, 0)] = f64::NAN;
    let limits = Limits::new(&[[-1.0, 1.0]], &[5.0], 1).unwrap();
    let v = limits.check(&points, &names(&["j"]), "the trajectory").unwrap_err();
    assert_eq!((v.time, v.bound), (0.03, Bound::Lower));
}

#[test]
fn the_move_to_the_start_pose_peaks_at_one_and_a_half_times_its_mean_speed_in_the_middle() {
    let (from, to, duration) = ([0.0, 1.0], [0.6, 0.4], 2.0);
    let m = rest_to_rest(&from, &to, duration, 101);
    for j in 0..2 {
        assert!((m.positions[(0, j)] - from[j]).abs() < 1e-15);
        assert!((m.positions[(100, j)] - to[j]).abs() < 1e-15);
        assert_eq!(m.velocities[(0, j)], 0.0);
        assert!(m.velocities[(100, j)].abs() < 1e-15);
        let peak = 1.5 * (to[j] - from[j]) / duration;
        assert!((m.velocities[(50, j)] - peak).abs() < 1e-14, "{} vs {peak}", m.velocities[(50, j)]);
    }
    // The speed limit of joint 1 just below 1.5 * 0.6 / 2 = 0.45 rad/s catches it there.
    let limits = Limits::new(&[[-1.0, 1.0], [-1.0, 1.1]], &[0.449, 1.0], 2).unwrap();
    let v = limits.check(&m, &names(&["a", "b"]), "the move to the start pose").unwrap_err();
    assert_eq!((v.index, v.bound), (0, Bound::Speed));
    assert!(v.time > 0.8 && v.time < 1.0, "{}", v.time);
}
