use nalgebra::DMatrix;
use phasemp_core::spline::{NaturalCubicSpline, Sampled, SplineError, compress, compress_at, decompress};

/// A C2 piecewise cubic with zero curvature at both ends, built from
/// truncated powers at knots 2 and 5 of [0, 8]: the natural spline
/// through its values at any knots containing {2, 5} is this function.
fn natural_cubic(x: f64) -> f64 {
    let tp = |x: f64, k: f64| if x > k { (x - k).powi(3) } else { 0.0 };
    // s''(8) = 6 (b1 (8-2) + b2 (8-5)) = 0 with b1 = 1 gives b2 = -2.
    1.0 - 0.5 * x + 0.1 * tp(x, 2.0) - 0.2 * tp(x, 5.0)
}

fn column(values: impl Iterator<Item = f64>) -> DMatrix<f64> {
    let v: Vec<f64> = values.collect();
    DMatrix::from_column_slice(v.len(), 1, &v)
}

#[test]
fn reproduces_a_natural_cubic_exactly() {
    let knots = [0.0, 0.7, 2.0, 3.1, 4.0, 5.0, 6.5, 8.0];
    let spline = NaturalCubicSpline::new(&knots, &column(knots.iter().map(|&x| natural_cubic(x)))).unwrap();
    let xs: Vec<f64> = (0..=800).map(|i| i as f64 * 0.01).collect();
    let got = spline.eval(&xs).unwrap();
    for (i, &x) in xs.iter().enumerate() {
        assert!((got[(i, 0)] - natural_cubic(x)).abs() < 1e-12, "x = {x}");
    }
}

#[test]
fn reproduces_straight_lines_and_passes_through_every_knot() {
    let knots: Vec<f64> = (0..50).map(|i| (i as f64).powf(1.3)).collect();
    let line = DMatrix::from_fn(50, 2, |i, j| 3.0 - 2.0 * knots[i] * (j as f64 + 1.0));
    let spline = NaturalCubicSpline::new(&knots, &line).unwrap();
    assert!(spline.second_derivatives().amax() < 1e-12);
    let wiggly = DMatrix::from_fn(50, 1, |i, _| ((i * i) % 11) as f64);
    let spline = NaturalCubicSpline::new(&knots, &wiggly).unwrap();
    assert!((spline.eval(&knots).unwrap() - &wiggly).amax() < 1e-12);
    let m = spline.second_derivatives();
    assert_eq!((m[(0, 0)], m[(49, 0)]), (0.0, 0.0));
}

#[test]
fn is_twice_continuously_differentiable_at_the_knots() {
    let knots = [0.0, 1.0, 1.5, 3.0, 4.2, 5.0];
    let y = column([0.0, 2.0, -1.0, 0.5, 0.3, 3.0].into_iter());
    let s = NaturalCubicSpline::new(&knots, &y).unwrap();
    let e = 1e-7;
    for &k in &knots[1..5] {
        let d = s.derivative(&[k - e, k + e]).unwrap();
        assert!((d[(0, 0)] - d[(1, 0)]).abs() < 1e-5, "slope jumps at {k}");
        let dd = |x: f64| {
            let d = s.derivative(&[x - e, x + e]).unwrap();
            (d[(1, 0)] - d[(0, 0)]) / (2.0 * e)
        };
        assert!((dd(k - 1e-4) - dd(k + 1e-4)).abs() < 1e-2, "curvature jumps at {k}");
    }
}

#[test]
fn compress_follows_the_papers_footnote() {
    let n = 5959;
    let rec = DMatrix::from_fn(n, 2, |i, j| ((i as f64) / 480.0 * (j as f64 + 0.5)).sin());
    let s = compress(&rec, 480.0, 500).unwrap();
    assert_eq!(s.positions.shape(), (500, 2));
    assert!((s.dt - 5958.0 / 480.0 / 499.0).abs() < 1e-15);
    assert_eq!(s.positions.row(0), rec.row(0));
    assert!((s.positions.row(499) - rec.row(n - 1)).amax() < 1e-12);
    for t in [1, 123, 250, 498] {
        let time = t as f64 * s.dt;
        assert!((s.positions[(t, 1)] - (time * 1.5).sin()).abs() < 1e-9);
    }
}

#[test]
fn decompress_returns_to_the_robot_rate() {
    let dt = 5958.0 / 480.0 / 499.0;
    let positions = DMatrix::from_fn(500, 1, |t, _| (t as f64 * dt * 0.8).sin());
    let out = decompress(&Sampled { dt, positions }, 480.0).unwrap();
    assert_eq!(out.nrows(), 5959);
    for k in [0, 1, 1000, 5958] {
        assert!((out[(k, 0)] - (k as f64 / 480.0 * 0.8).sin()).abs() < 1e-7, "k = {k}");
    }
    // A longer primitive (larger T, same dt) is a longer movement.
    let long = Sampled { dt, positions: DMatrix::from_element(1000, 1, 0.0) };
    assert_eq!(decompress(&long, 480.0).unwrap().nrows(), (999.0 * dt * 480.0).floor() as usize + 1);
}

#[test]
fn bad_spline_input_is_rejected() {
    let y = DMatrix::from_element(3, 1, 1.0);
    assert_eq!(NaturalCubicSpline::new(&[0.0], &DMatrix::zeros(1, 1)), Err(SplineError::TooFewKnots(1)));
    assert!(matches!(
        NaturalCubicSpline::new(&[0.0, 2.0, 1.0], &y),
        Err(SplineError::NotIncreasing { index: 2, .. })
    ));
    assert!(matches!(
        NaturalCubicSpline::new(&[0.0, 0.0, 1.0], &y),
        Err(SplineError::NotIncreasing { index: 1, .. })
    ));
    assert!(matches!(
        NaturalCubicSpline::new(&[0.0, f64::NAN, 1.0], &y),
        Err(SplineError::NotIncreasing { .. })
    ));
    assert!(matches!(NaturalCubicSpline::new(&[0.0, 1.0], &y), Err(SplineError::LengthMismatch { .. })));
    let mut bad = y.clone();
    bad[(1, 0)] = f64::NAN;
    assert!(matches!(
        NaturalCubicSpline::new(&[0.0, 1.0, 2.0], &bad),
        Err(SplineError::NonFinite { sample: 1, .. })
    ));
    let s = NaturalCubicSpline::new(&[0.0, 1.0, 2.0], &y).unwrap();
    assert!(matches!(s.eval(&[0.5, 2.5]), Err(SplineError::OutOfRange { index: 1, .. })));
    assert!(matches!(s.eval(&[f64::NAN]), Err(SplineError::OutOfRange { .. })));
    assert!(compress(&y, 0.0, 10).is_err());
    assert!(compress(&y, 480.0, 1).is_err());
    assert!(decompress(&Sampled { dt: 0.0, positions: y.clone() }, 480.0).is_err());
    assert!(decompress(&Sampled { dt: 1.0, positions: y.clone() }, 1e300).is_err());
}

/// The fewest knots: through two the natural spline is the straight line
/// (no interior knot, no curvature); through three, with one interior knot
/// at 1 of [0, 3], it is `c0 + c1 x + M1 (x^3/6 - (x-1)_+^3/4)`, whose
/// second derivative `M1 hat(x)` rises linearly from 0 at 0 to `M1` at the
/// interior knot and falls back to 0 at 3: the natural spline through its
/// values at {0, 1, 3}, whatever `M1`.
#[test]
fn through_two_or_three_knots_the_spline_is_its_closed_form() {
    let line = NaturalCubicSpline::new(&[1.0, 3.0], &column([2.0, -1.0].into_iter())).unwrap();
    let xs: Vec<f64> = (0..=20).map(|i| 1.0 + i as f64 * 0.1).collect();
    let (values, slopes) = (line.eval(&xs).unwrap(), line.derivative(&xs).unwrap());
    for (i, &x) in xs.iter().enumerate() {
        assert!((values[(i, 0)] - (2.0 - 1.5 * (x - 1.0))).abs() < 1e-14, "x = {x}");
        assert!((slopes[(i, 0)] + 1.5).abs() < 1e-14, "x = {x}");
    }
    let curvature = 2.0;
    let f = |x: f64| {
        let tp = if x > 1.0 { (x - 1.0).powi(3) } else { 0.0 };
        1.0 - 0.5 * x + curvature * (x.powi(3) / 6.0 - tp / 4.0)
    };
    let knots = [0.0, 1.0, 3.0];
    let s = NaturalCubicSpline::new(&knots, &column(knots.iter().map(|&x| f(x)))).unwrap();
    let m = s.second_derivatives();
    assert!((m[(0, 0)], m[(2, 0)]) == (0.0, 0.0) && (m[(1, 0)] - curvature).abs() < 1e-14, "{m}");
    let xs: Vec<f64> = (0..=300).map(|i| i as f64 * 0.01).collect();
    let got = s.eval(&xs).unwrap();
    for (i, &x) in xs.iter().enumerate() {
        assert!((got[(i, 0)] - f(x)).abs() < 1e-13, "x = {x}: {} against {}", got[(i, 0)], f(x));
    }
}

/// The errors name what is wrong (the `SplineError` fields): a knot out of
/// order with the time before it, a bad rate or step as the argument it is,
/// not as the spline error it would cause further on.
#[test]
fn bad_arguments_are_named_in_the_error() {
    let y = DMatrix::from_element(3, 1, 1.0);
    assert_eq!(
        NaturalCubicSpline::new(&[0.0, 2.0, 1.0], &y),
        Err(SplineError::NotIncreasing { index: 2, value: 1.0, previous: 2.0 })
    );
    assert_eq!(
        NaturalCubicSpline::new(&[0.0, 2.0, 2.0], &y),
        Err(SplineError::NotIncreasing { index: 2, value: 2.0, previous: 2.0 })
    );
    let samples = Sampled { dt: 0.1, positions: y.clone() };
    for rate in [0.0, -480.0, f64::INFINITY, f64::NAN] {
        let bad_rate =
            |e: Result<_, SplineError>| matches!(e, Err(SplineError::BadArgument { what: "rate", .. }));
        assert!(bad_rate(compress(&y, rate, 10).map(|_| ())), "compress at {rate} Hz");
        assert!(bad_rate(decompress(&samples, rate).map(|_| ())), "decompress at {rate} Hz");
    }
    for dt in [0.0, -0.1, f64::INFINITY, f64::NAN] {
        let e = decompress(&Sampled { dt, positions: y.clone() }, 480.0);
        assert!(matches!(e, Err(SplineError::BadArgument { what: "dt", .. })), "dt {dt}: {e:?}");
    }
}

#[test]
fn compress_at_resamples_the_spline_through_the_real_times() {
    // Irregular knots containing {2, 5} on [0, 8]: the natural spline
    // through them is `natural_cubic` itself, so every resampled value is
    // known in closed form.
    let knots = [0.0, 0.4, 2.0, 2.3, 3.9, 5.0, 5.05, 7.1, 8.0];
    let y = column(knots.iter().map(|&x| natural_cubic(x)));
    let sampled = compress_at(&knots, &y, 17).unwrap();
    assert_eq!(sampled.dt, 0.5);
    for k in 0..17 {
        let t = k as f64 * 0.5;
        assert!((sampled.positions[(k, 0)] - natural_cubic(t)).abs() < 1e-12, "t = {t}");
    }
    // Times from an offset: sample k at t_first + k dt.
    let shifted: Vec<f64> = knots.iter().map(|t| t + 100.0).collect();
    let moved = compress_at(&shifted, &y, 17).unwrap();
    assert!((moved.positions.clone() - &sampled.positions).amax() < 1e-9);
    let e = compress_at(&[0.0, 1.0, 1.0], &column([0.0, 1.0, 2.0].into_iter()), 5).unwrap_err();
    assert_eq!(e, SplineError::NotIncreasing { index: 2, value: 1.0, previous: 1.0 });
    assert!(matches!(compress_at(&knots, &y, 1), Err(SplineError::BadArgument { what: "T0", .. })));
}

#[test]
fn compress_at_on_equally_spaced_times_is_compress() {
    let rate = 480.0;
    let y = DMatrix::from_fn(97, 2, |i, j| ((i as f64) * 0.07 + j as f64).sin());
    let times: Vec<f64> = (0..97).map(|i| i as f64 / rate).collect();
    let (a, b) = (compress_at(&times, &y, 40).unwrap(), compress(&y, rate, 40).unwrap());
    assert!((a.dt - b.dt).abs() < 1e-15);
    assert!((a.positions - b.positions).amax() < 1e-12);
}
