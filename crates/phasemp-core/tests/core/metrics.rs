use nalgebra::DMatrix;
use phasemp_core::metrics::{Timed, compare, mean_squared_acceleration, path_deviation, trajectory_metrics};

#[test]
fn a_constant_velocity_has_the_same_peak_near_and_far() {
    let q = DMatrix::from_fn(201, 1, |t, _| t as f64 * 0.01 * 0.5);
    let m = trajectory_metrics(Timed { positions: &q, dt: 0.01 }, &q, 0, 0.5, 0.5).unwrap();
    assert!((m.crossing_time.unwrap() - 0.99).abs() < 1e-12);
    assert!((m.duration - 2.0).abs() < 1e-12);
    assert!((m.peak_speed_near.unwrap()[0] - 0.5).abs() < 1e-12);
    assert!((m.peak_speed_far[0] - 0.5).abs() < 1e-12);
    assert_eq!(m.path_deviation, 0.0);
    assert!(m.mean_sq_accel < 1e-20);
}

#[test]
fn the_window_splits_near_from_far() {
    // Speed 1 until 1 s, 3 after; 0.5 is passed at 0.5 s, 2.5 at 1.5 s.
    let dt = 0.01;
    let q = DMatrix::from_fn(301, 1, |t, _| {
        let time = t as f64 * dt;
        if time <= 1.0 { time } else { 1.0 + 3.0 * (time - 1.0) }
    });
    let m = trajectory_metrics(Timed { positions: &q, dt }, &q, 0, 0.5, 0.2).unwrap();
    assert!((m.peak_speed_near.unwrap()[0] - 1.0).abs() < 1e-9);
    assert!((m.peak_speed_far[0] - 3.0).abs() < 1e-9);
    let m = trajectory_metrics(Timed { positions: &q, dt }, &q, 0, 2.5, 0.2).unwrap();
    assert!((m.peak_speed_near.unwrap()[0] - 3.0).abs() < 1e-9);
    assert!((m.peak_speed_far[0] - 3.0).abs() < 1e-9);
    // Without a crossing, every sample is "far".
    let m = trajectory_metrics(Timed { positions: &q, dt }, &q, 0, 10.0, 0.1).unwrap();
    assert!(m.peak_speed_near.is_none() && m.crossing_time.is_none());
    assert!((m.peak_speed_far[0] - 3.0).abs() < 1e-9);
}

#[test]
fn path_deviation_ignores_timing_and_measures_offsets() {
    // A quarter circle, and the same path sampled at other (non-uniform) times.
    let circle = |n: usize, warp: fn(f64) -> f64| {
        DMatrix::from_fn(n, 2, move |i, j| {
            let a = warp(i as f64 / (n - 1) as f64) * std::f64::consts::FRAC_PI_2;
            if j == 0 { a.cos() } else { a.sin() }
        })
    };
    let reference = circle(2001, |s| s);
    let warped = circle(137, |s| s * s);
    assert!(path_deviation(&warped, &reference) < 1e-6);
    let shifted = &warped + DMatrix::from_fn(137, 2, |_, j| if j == 0 { 0.0 } else { 0.1 });
    // Moving the path up by 0.1 puts its far end (1, 0.1) 0.1 from the reference.
    let d = path_deviation(&shifted, &reference);
    assert!((d - 0.1).abs() < 1e-6, "{d}");
}

#[test]
fn mean_squared_acceleration_of_a_parabola() {
    let dt = 0.02;
    let q = DMatrix::from_fn(100, 2, |t, j| {
        let time = t as f64 * dt;
        if j == 0 { 1.5 * time * time } else { -0.5 * time * time }
    });
    // qddot = (3, -1) everywhere: ||qddot||^2 = 10.
    assert!((mean_squared_acceleration(&q, dt) - 10.0).abs() < 1e-6);
}

#[test]
fn comparing_a_trajectory_with_itself_gives_unit_ratios() {
    let q = DMatrix::from_fn(300, 2, |t, j| (t as f64 * 0.02 + j as f64).sin());
    let c =
        compare(Timed { positions: &q, dt: 0.01 }, Timed { positions: &q, dt: 0.01 }, 0, 0.5, 0.5).unwrap();
    assert_eq!(c.original, c.optimized);
    assert!(c.peak_speed_far_ratio.iter().all(|r| *r == 1.0));
    assert!(c.peak_speed_near_ratio.unwrap().iter().all(|r| *r == 1.0));
}
