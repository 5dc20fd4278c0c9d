//! The convex plan is the minimizer of its documented objective, not only a
//! feasible timing: the objective of docs/method.md §4.1 written out here
//! from the text, evaluated on the plan's public `b`, is stationary at every
//! free grid point (the KKT conditions with the constraints the plan
//! reports) and no feasible perturbation of `b` lowers it.
//!
//! The QP's own matrices, solution and multipliers are private; what is
//! public is the plan's grid `z_grid` and its `b` (the solution of the solve
//! the refinement kept, `max(x, x_min) b_0`), and `path_derivatives` for `q'`, `q''`.
//! The held values of the targets are the targets corrected by the
//! refinement (not public), so the held points are recognized on `b` as the
//! window around the crossing where the joint's velocity is the same.

use nalgebra::DMatrix;
use phasemp_core::plan::{Plan, PlanProblem, PlanSettings, path_derivatives, plan};
use phasemp_core::prelude::*;

/// The phase range `Z` of docs/method.md §1.
const Z: f64 = 100.0;

/// A 2-joint demonstration of `T0 = 200` samples at 0.01 s: joint 0 rises
/// through 0.5 rad early, joint 1 turns from 0.5 rad towards -0.2 rad.
fn small_demo() -> FittedDemo {
    let t0 = 200;
    let demo = DMatrix::from_fn(t0, 2, |t, d| {
        let s = t as f64 / (t0 - 1) as f64;
        if d == 0 { (3.0 * s).sin() } else { 0.5 * (2.0 * s).cos() }
    });
    let primitive = Primitive::fit(&demo, &FitSettings::default()).unwrap().primitive;
    FittedDemo::new(primitive, 0.01, t0).unwrap()
}

/// The objective of docs/method.md §4.1 on a grid, in `b` (1/s^2).
struct Objective {
    settings: PlanSettings,
    dz: f64,
    /// Original phase rate `zdot_0 = Z / ((T0-1) dt)` and `b_0 = zdot_0^2`.
    rate0: f64,
    b0: f64,
    /// `tau = dz / zdot_0`, the weight of every term.
    tau: f64,
    /// `(T0-1)^2 dt^2 / Z`, the unit of the phase acceleration.
    unit: f64,
    /// `q(z_i)`, `q'(z_i)`, `q''(z_i)` per grid point and joint.
    q: Vec<Vec<f64>>,
    d1: Vec<Vec<f64>>,
    d2: Vec<Vec<f64>>,
}

impl Objective {
    fn new(demo: &FittedDemo, settings: &PlanSettings) -> Self {
        let g = settings.grid;
        let dz = Z / (g - 1) as f64;
        let t0 = demo.t0() as f64;
        let rate0 = Z / ((t0 - 1.0) * demo.dt());
        let (mut q, mut d1, mut d2) = (Vec::new(), Vec::new(), Vec::new());
        for i in 0..g {
            let [a, b, c] =
                path_derivatives(demo.primitive(), i as f64 * dz, 1.0, &Amplitude::paper()).unwrap();
            q.push(a);
            d1.push(b);
            d2.push(c);
        }
        Objective {
            settings: settings.clone(),
            dz,
            rate0,
            b0: rate0 * rate0,
            tau: dz / rate0,
            unit: (t0 - 1.0).powi(2) * demo.dt().powi(2) / Z,
            q,
            d1,
            d2,
        }
    }

    /// Joint accelerations on segment `i`: `a = q'' b_i + q' (b_{i+1} - b_i) / (2 dz)`.
    fn accel(&self, b: &[f64], i: usize, d: usize) -> f64 {
        self.d2[i][d] * b[i] + self.d1[i][d] * (b[i + 1] - b[i]) / (2.0 * self.dz)
    }

    /// The objective: per grid point `rate_weight (x_i - 1)^2` and
    /// `duration_weight (1 - x_i) / 2`, per segment (a point and the next)
    /// `accel_weight ||a_i - q''(z_i) b_0||^2` and
    /// `smooth_weight (zddot_i (T0-1)^2 dt^2 / Z)^2`, all times `tau`.
    fn value(&self, b: &[f64]) -> f64 {
        let s = &self.settings;
        let joints = self.d1[0].len();
        let mut f = 0.0;
        for (i, bi) in b.iter().enumerate() {
            let x = bi / self.b0;
            f += self.tau * (s.rate_weight * (x - 1.0).powi(2) + s.duration_weight * (1.0 - x) / 2.0);
            if i + 1 == b.len() {
                break;
            }
            let zddot = (b[i + 1] - b[i]) / (2.0 * self.dz);
            f += self.tau * s.smooth_weight * (zddot * self.unit).powi(2);
            for d in 0..joints {
                f += self.tau * s.accel_weight * (self.accel(b, i, d) - self.d2[i][d] * self.b0).powi(2);
            }
        }
        f
    }

    /// The gradient of [`Objective::value`] in `x = b / b_0`, and per grid
    /// point the sum of the absolute values of its terms (the scale the
    /// cancellation at an optimum is measured against).
    fn gradient(&self, b: &[f64]) -> (Vec<f64>, Vec<f64>) {
        let s = &self.settings;
        let joints = self.d1[0].len();
        let (mut g, mut scale) = (vec![0.0; b.len()], vec![0.0; b.len()]);
        let mut add = |i: usize, v: f64| {
            g[i] += v;
            scale[i] += v.abs();
        };
        for (i, bi) in b.iter().enumerate() {
            let x = bi / self.b0;
            add(i, self.tau * 2.0 * s.rate_weight * (x - 1.0));
            add(i, -self.tau * s.duration_weight / 2.0);
            if i + 1 == b.len() {
                break;
            }
            // d/dx_i and d/dx_{i+1} of zddot_i * unit and of a_i - a0_i.
            let k = self.b0 / (2.0 * self.dz);
            let smooth = (b[i + 1] - b[i]) / (2.0 * self.dz) * self.unit;
            add(i, -self.tau * s.smooth_weight * 2.0 * smooth * self.unit * k);
            add(i + 1, self.tau * s.smooth_weight * 2.0 * smooth * self.unit * k);
            for d in 0..joints {
                let r = self.accel(b, i, d) - self.d2[i][d] * self.b0;
                let w = self.tau * s.accel_weight * 2.0 * r;
                add(i, w * (self.d2[i][d] * self.b0 - self.d1[i][d] * k));
                add(i + 1, w * self.d1[i][d] * k);
            }
        }
        (g, scale)
    }
}

/// The grid points held by the targets: the window around each target's
/// crossing where the joint's velocity `q_j' sqrt(b)` is the same, to 1e-7
/// relative (measured equal to 4e-16 inside the window here, and 2e-3 or
/// more apart from the first points outside it).
fn held_points(p: &Plan, obj: &Objective, targets: &[Target]) -> Vec<bool> {
    let g = p.b.len();
    let mut held = vec![false; g];
    let velocity = |i: usize, j: usize| obj.d1[i][j] * p.b[i].sqrt();
    for t in targets {
        let j = t.joint;
        let side = |i: usize| obj.q[i][j] - t.position;
        let c = (0..g - 1).find(|&i| side(i) * side(i + 1) <= 0.0).expect("the path crosses");
        let v = velocity(c, j);
        assert!((v / t.velocity[j] - 1.0).abs() < 1e-2, "held velocity {v}, target {}", t.velocity[j]);
        let same = |i: usize| (velocity(i, j) / v - 1.0).abs() < 1e-7;
        let (mut lo, mut hi) = (c, c);
        while lo > 0 && same(lo - 1) {
            lo -= 1;
        }
        while hi + 1 < g && same(hi + 1) {
            hi += 1;
        }
        held[lo..=hi].iter_mut().for_each(|h| *h = true);
    }
    held
}

/// What [`check_optimal`] measured.
struct Measured {
    /// Largest KKT residual at a point not held, relative to the largest
    /// term of the gradient.
    kkt: f64,
    /// Largest decrease of the objective along a feasible direction, relative to it.
    decrease: f64,
    /// Points held, at the minimum rate, at a speed limit (within 1e-6).
    counts: (usize, usize, usize),
}

/// The KKT conditions (the held points recognized on `b`) and feasible
/// perturbations of the plan of `targets` on the small demonstration.
fn check_optimal(targets: &[Target], settings: &PlanSettings) -> Measured {
    let demo = small_demo();
    let p = plan(&PlanProblem::new(demo.clone(), targets.to_vec()), settings).unwrap();
    let obj = Objective::new(&demo, settings);
    let g = settings.grid;
    assert_eq!(p.b.len(), g);
    for (i, z) in p.z_grid.iter().enumerate() {
        assert!((z - i as f64 * obj.dz).abs() < 1e-12, "grid point {i} at {z}");
    }
    let held = held_points(&p, &obj, targets);
    let min_b = (settings.min_rate_ratio * obj.rate0).powi(2);
    // The largest b the speed limits allow at each point (inf where none).
    let max_b: Vec<f64> = (0..g)
        .map(|i| {
            let limits = settings.speed_limits.iter().flatten().enumerate();
            limits.map(|(d, v)| v * v / (obj.d1[i][d] * obj.d1[i][d])).fold(f64::INFINITY, f64::min)
        })
        .collect();

    // (b) KKT on the points not held (at held points, equalities, the
    // multiplier is free). The only other constraints of a point are
    // b >= b_min and b <= max_b, so with the gradient g_i of the objective in
    // x = b / b_0 the conditions are: g_i = lambda_min - lambda_max with both
    // multipliers >= 0 and each times its constraint's slack 0. The residual
    // with the best multipliers, relative to the largest gradient term: for
    // the lower bound max(0, -g) + max(0, g) s_min, for the upper bound
    // max(0, g) + max(0, -g) s_max, with the relative slacks
    // s_min = 1 - b_min / b, s_max = 1 - b / max_b in [0, 1]; far from both
    // bounds it is |g|, the plain stationarity.
    let (grad, scale) = obj.gradient(&p.b);
    let big = scale.iter().copied().fold(0.0, f64::max);
    let mut kkt: f64 = 0.0;
    for i in (0..g).filter(|&i| !held[i]) {
        let gi = grad[i] / big;
        let s_min = 1.0 - min_b / p.b[i];
        let s_max = 1.0 - p.b[i] / max_b[i];
        assert!(s_min >= -1e-9 && s_max >= -1e-9, "point {i} is infeasible: slacks {s_min}, {s_max}");
        let lower = (-gi).max(0.0) + gi.max(0.0) * s_min;
        let upper = gi.max(0.0) + (-gi).max(0.0) * s_max;
        kkt = kkt.max(lower.min(upper));
    }

    // (a) Feasible perturbations b + eps b_0 d: smooth bumps of 17 points
    // every 5 points, and the step towards the original timing (x = 1), all
    // zero on the held points (the targets' equalities stay exact); each
    // moved to its best step within the minimum rate and the speed limits.
    let mut directions: Vec<Vec<f64>> = Vec::new();
    let half = 8;
    for c in (0..g).step_by(5) {
        let d: Vec<f64> = (0..g)
            .map(|i| {
                let u = (i as f64 - c as f64) / half as f64;
                if u.abs() < 1.0 { (0.5 * std::f64::consts::PI * u).cos().powi(2) } else { 0.0 }
            })
            .collect();
        if (0..g).any(|i| d[i] > 0.0 && held[i]) {
            continue;
        }
        directions.push(d);
    }
    directions.push((0..g).map(|i| if held[i] { 0.0 } else { 1.0 - p.b[i] / obj.b0 }).collect());
    let f0 = obj.value(&p.b);
    let (mut decrease, mut gradient_error): (f64, f64) = (0.0, 0.0);
    for d in &directions {
        let moved = |eps: f64| -> Vec<f64> { p.b.iter().zip(d).map(|(b, d)| b + eps * obj.b0 * d).collect() };
        // The feasible steps: every moved point within [b_min, max_b].
        let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
        for i in (0..g).filter(|&i| d[i] != 0.0) {
            let step = obj.b0 * d[i];
            let (below, above) = ((min_b - p.b[i]) / step, (max_b[i] - p.b[i]) / step);
            if step > 0.0 {
                lo = lo.max(below);
                hi = hi.min(above);
            } else {
                lo = lo.max(above);
                hi = hi.min(below);
            }
        }
        // The objective is quadratic along the line: its slope and curvature
        // from two probes (exact up to rounding, so the probes can be far),
        // then the best feasible step, and the two probes made feasible.
        let h = 1e-1;
        let (fp, fm) = (obj.value(&moved(h)), obj.value(&moved(-h)));
        let slope = (fp - fm) / (2.0 * h);
        let curvature = (fp + fm - 2.0 * f0) / (h * h);
        assert!(curvature > 0.0, "the objective is strictly convex along every direction");
        // The gradient of (b) is that of this objective: along d it is the
        // slope of the probes (measured within 8e-16 of the largest gradient
        // term times |d|_1; 5e-15 is ~6 times that).
        let along: f64 = grad.iter().zip(d).map(|(g, d)| g * d).sum();
        let size: f64 = big * d.iter().map(|d| d.abs()).sum::<f64>();
        gradient_error = gradient_error.max((slope - along).abs() / size);
        let best = (-slope / curvature).clamp(lo.min(0.0), hi.max(0.0));
        for eps in [best, h.clamp(lo.min(0.0), hi.max(0.0)), (-h).clamp(lo.min(0.0), hi.max(0.0))] {
            decrease = decrease.max((f0 - obj.value(&moved(eps))) / f0);
        }
    }
    let count = |f: &dyn Fn(usize) -> bool| (0..g).filter(|&i| f(i)).count();
    let counts = (
        count(&|i| held[i]),
        count(&|i| p.b[i] <= min_b * (1.0 + 1e-6)),
        count(&|i| p.b[i] >= max_b[i] * (1.0 - 1e-6)),
    );
    println!(
        "plan optimality: objective {f0:.6e}, T = {}, {} solves; {} directions; held/at min/at limit {counts:?}; \
         KKT residual {kkt:.2e}, largest decrease {decrease:.2e}, gradient vs probes {gradient_error:.1e}",
        p.steps,
        p.solves,
        directions.len()
    );
    assert!(gradient_error < 5e-15, "the gradient is not that of the objective: {gradient_error:.1e}");
    Measured { kkt, decrease, counts }
}

/// Joint 0 through 0.5 rad at twice its original velocity there.
fn twice_through_half(demo: &FittedDemo) -> Target {
    let original = demo.primitive().trajectory(&uniform_phase(demo.t0()).unwrap(), 1.0).unwrap();
    let target = Target::velocity_ratio(&original, demo.dt(), 0, 0.5, 2.0).unwrap();
    assert_eq!(target.velocity.len(), 2);
    target
}

#[test]
fn the_plan_minimizes_its_objective_under_a_target() {
    let demo = small_demo();
    let settings = PlanSettings { grid: 201, ..PlanSettings::default() };
    let m = check_optimal(&[twice_through_half(&demo)], &settings);
    assert!(m.counts.0 >= 3, "held points {:?}", m.counts);
    // Measured: KKT residual 1.6e-12 (Clarabel's tolerance), largest
    // decrease 1.2e-15 of the objective (the rounding of its 201-term sum).
    // The tolerances are ~6 and ~8 times those; a rate_weight 10 % off in
    // the program gives a residual of 3e-6 and a decrease of 1e-9.
    assert!(m.kkt < 1e-11, "KKT residual {:.2e}", m.kkt);
    assert!(m.decrease < 1e-14, "a feasible perturbation lowers the objective by {:.2e}", m.decrease);
}

#[test]
fn with_a_duration_term_and_a_speed_limit_the_plan_is_still_the_minimizer() {
    // The duration term pushes the timing faster until joint 1's speed limit
    // (above the original peak of 0.5 rad/s) holds it over a stretch of the path.
    let demo = small_demo();
    let settings = PlanSettings {
        grid: 201,
        duration_weight: 3.0,
        speed_limits: Some(vec![10.0, 0.55]),
        ..PlanSettings::default()
    };
    let m = check_optimal(&[twice_through_half(&demo)], &settings);
    assert!(m.counts.2 >= 5, "the speed limit bites: {:?}", m.counts);
    // Measured: KKT residual 4.5e-11 and largest decrease 4.5e-11, both from
    // the interior-point solution sitting ~4e-9 (in b / b_0) inside the speed
    // limit: moving onto it gains that much. The tolerances are ~4 times
    // those; a rate_weight 10 % off gives a residual of 2e-6, the duration
    // term's 1/2 dropped 8e-4.
    assert!(m.kkt < 2e-10, "KKT residual {:.2e}", m.kkt);
    assert!(m.decrease < 2e-10, "a feasible perturbation lowers the objective by {:.2e}", m.decrease);
}
