use nalgebra::DMatrix;
use phasemp_core::metrics::{Timed, compare, mean_squared_acceleration, path_deviation, trajectory_metrics};
use proptest::prelude::*;

#[test]
fn a_constant_velocity_has_the_same_peak_near_and_far() {
    let q = DMatrix::from_fn(201, 1, |t, _| t as f64 * 0.01 * 0.5);
    let m = trajectory_metrics(Timed { positions: &q, dt: 0.01 }, &q, 0, 0.5, 1, 0.5).unwrap();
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
    let m = trajectory_metrics(Timed { positions: &q, dt }, &q, 0, 0.5, 1, 0.2).unwrap();
    assert!((m.peak_speed_near.unwrap()[0] - 1.0).abs() < 1e-9);
    assert!((m.peak_speed_far[0] - 3.0).abs() < 1e-9);
    let m = trajectory_metrics(Timed { positions: &q, dt }, &q, 0, 2.5, 1, 0.2).unwrap();
    assert!((m.peak_speed_near.unwrap()[0] - 3.0).abs() < 1e-9);
    assert!((m.peak_speed_far[0] - 3.0).abs() < 1e-9);
    // Without a crossing, every sample is "far".
    let m = trajectory_metrics(Timed { positions: &q, dt }, &q, 0, 10.0, 1, 0.1).unwrap();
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
    let c = compare(Timed { positions: &q, dt: 0.01 }, Timed { positions: &q, dt: 0.01 }, 0, 0.5, 1, 0.5)
        .unwrap();
    assert_eq!(c.original, c.optimized);
    assert!(c.peak_speed_far_ratio.iter().all(|r| *r == 1.0));
    assert!(c.peak_speed_near_ratio.unwrap().iter().all(|r| *r == 1.0));
}

/// The path deviation straight from its definition (docs/method.md §3), all
/// pairs: the reference that the tree search must match to the bit.
fn brute_force_path_deviation(path: &DMatrix<f64>, reference: &DMatrix<f64>) -> f64 {
    let rows = |m: &DMatrix<f64>| (0..m.nrows()).map(|i| m.row(i).iter().copied().collect()).collect();
    let (points, polyline): (Vec<Vec<f64>>, Vec<Vec<f64>>) = (rows(path), rows(reference));
    let squared = |a: &[f64], b: &[f64]| -> f64 { a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum() };
    let to_segment = |p: &[f64], a: &[f64], b: &[f64]| -> f64 {
        let (mut ab_ab, mut ap_ab) = (0.0, 0.0);
        for ((pi, ai), bi) in p.iter().zip(a).zip(b) {
            ab_ab += (bi - ai) * (bi - ai);
            ap_ab += (pi - ai) * (bi - ai);
        }
        let s = if ab_ab > 0.0 { (ap_ab / ab_ab).clamp(0.0, 1.0) } else { 0.0 };
        p.iter().zip(a).zip(b).map(|((pi, ai), bi)| (pi - (ai + s * (bi - ai))).powi(2)).sum()
    };
    let distance = |p: &[f64]| {
        if polyline.len() == 1 {
            return squared(p, &polyline[0]).sqrt();
        }
        polyline.windows(2).map(|s| to_segment(p, &s[0], &s[1])).fold(f64::INFINITY, f64::min).sqrt()
    };
    points.iter().map(|p| distance(p)).fold(0.0, f64::max)
}

fn assert_same_bits(path: &DMatrix<f64>, reference: &DMatrix<f64>) {
    let (fast, slow) = (path_deviation(path, reference), brute_force_path_deviation(path, reference));
    assert_eq!(fast.to_bits(), slow.to_bits(), "tree {fast:e}, all pairs {slow:e}");
}

/// A smooth curve in `dims` dimensions sampled at `n` points, `t` in `[0, 1]`
/// warped by `warp`.
fn curve(n: usize, dims: usize, warp: impl Fn(f64) -> f64) -> DMatrix<f64> {
    DMatrix::from_fn(n, dims, |i, d| {
        let t = warp(i as f64 / (n.max(2) - 1) as f64);
        (3.0 * t + d as f64).sin() + 0.3 * (7.0 * t * (d + 1) as f64).cos()
    })
}

#[test]
fn path_deviation_of_resampled_scaled_and_shifted_curves_is_the_all_pairs_value() {
    let reference = curve(1500, 4, |t| t);
    assert_same_bits(&reference, &reference);
    assert_eq!(path_deviation(&reference, &reference), 0.0);
    for (n, scale, shift) in [(1200, 1.0, 0.0), (2000, 1.3, 0.0), (900, 0.7, 0.05), (1500, 1.0, 1e-9)] {
        let path = curve(n, 4, |t| t * t * (3.0 - 2.0 * t)) * scale;
        let path = path.add_scalar(shift);
        assert_same_bits(&path, &reference);
        assert_same_bits(&reference, &path);
    }
}

/// Coordinates of a random walk, at one of several magnitudes (up to the
/// limits of `f64`), now and then a special value, a repeated row or a
/// jump.
fn walk(max_rows: usize) -> impl Strategy<Value = DMatrix<f64>> {
    let step = prop_oneof![
        6 => -1.0..1.0f64,
        1 => Just(0.0),
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => Just(f64::NEG_INFINITY),
        1 => -1e3..1e3f64,
    ];
    let magnitude =
        prop_oneof![Just(1.0), Just(1e-3), Just(1e6), Just(1e-130), Just(1e-300), Just(1e150), Just(1e300)];
    (0..=max_rows, 1..=4usize, magnitude).prop_flat_map(move |(rows, dims, magnitude)| {
        proptest::collection::vec(step.clone(), rows * dims).prop_map(move |steps| {
            let mut m = DMatrix::<f64>::zeros(rows, dims);
            for i in 0..rows {
                for d in 0..dims {
                    let s = steps[i * dims + d];
                    let previous = if i == 0 { 0.0 } else { m[(i - 1, d)] };
                    // Special values stand alone rather than spreading along the walk.
                    m[(i, d)] = if s.is_finite() {
                        (if previous.is_finite() { previous } else { 0.0 }) + s
                    } else {
                        s
                    };
                }
            }
            m * magnitude
        })
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, ..ProptestConfig::default() })]

    #[test]
    fn path_deviation_is_the_all_pairs_value_on_random_walks(path in walk(60), reference in walk(60)) {
        let (fast, slow) = (path_deviation(&path, &reference), brute_force_path_deviation(&path, &reference));
        prop_assert_eq!(fast.to_bits(), slow.to_bits(), "tree {:e}, all pairs {:e}", fast, slow);
    }

    #[test]
    fn path_deviation_is_the_all_pairs_value_near_the_reference(
        reference in walk(80), noise in proptest::collection::vec(-1.0..1.0f64, 0..320),
        size in prop_oneof![Just(0.0), Just(1e-12), Just(1e-6), Just(0.1), Just(3.0)],
    ) {
        // The reference itself, every point moved by a little: nearest points
        // at distances around `size`, the regime of a run's optimized path.
        let path = DMatrix::from_fn(reference.nrows(), reference.ncols(), |i, d| {
            let k = (i * reference.ncols() + d) % noise.len().max(1);
            reference[(i, d)] + size * noise.get(k).copied().unwrap_or(0.0)
        });
        let (fast, slow) = (path_deviation(&path, &reference), brute_force_path_deviation(&path, &reference));
        prop_assert_eq!(fast.to_bits(), slow.to_bits(), "tree {:e}, all pairs {:e}", fast, slow);
    }
}
