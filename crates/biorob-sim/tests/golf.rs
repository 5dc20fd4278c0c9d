//! The putting task's physics against closed forms (docs/arm.md §5): the
//! ball's rolling distance, the strike's momentum transfer, the hole's
//! capture rule, and a putter at rest.

use std::sync::OnceLock;

use biorob_sim::golf::lab::BallLab;
use biorob_sim::golf::{GreenSettings, Putt, PuttEnd, track_putt};
use biorob_sim::{ArmModel, DemoConfig, DesiredTrajectory, Executed, TrackOptions, demonstration, track};

fn model() -> &'static ArmModel {
    static M: OnceLock<ArmModel> = OnceLock::new();
    M.get_or_init(|| ArmModel::load_default().expect("shipped model"))
}

fn lab_putt(hole_distance: f64) -> Putt {
    let green = GreenSettings { hole_distance, length: 12.0, ..GreenSettings::default() };
    Putt::from_layout(model(), green, [0.3, -0.2], [0.6, 0.8]).expect("putt")
}

/// Distance the ball travelled along the putt.
fn travelled(putt: &Putt, p: [f64; 3]) -> f64 {
    putt.along_across([p[0], p[1]]).0
}

#[test]
fn a_rolling_ball_stops_after_v_squared_over_2a() {
    let putt = lab_putt(11.0);
    let a = putt.green().deceleration();
    for v in [0.5, 1.0, 2.0] {
        let mut lab = BallLab::new(&putt);
        lab.launch_rolling(v);
        let r = lab.run(20.0);
        assert_eq!(r.end, PuttEnd::Stopped, "v = {v}");
        let (d, expected) = (travelled(&putt, r.final_position), v * v / (2.0 * a));
        // Measured within 0.06 %; the task asks for 2 %.
        assert!((d / expected - 1.0).abs() < 0.003, "v = {v}: {d} m, expected {expected} m");
    }
}

#[test]
fn a_sliding_ball_skids_then_rolls_as_the_closed_form_says() {
    // Skid: friction mu m g at the contact slows the ball by mu g + a and
    // spins it up by (5/2) mu g / r - a / r (a solid sphere, I = 2/5 m r^2,
    // the resistance torque against the spin). They meet, v = w r, at
    // t* = v0 / (7/2 mu g), at v1 = v0 - (mu g + a) t*; then it rolls
    // v1^2 / (2 a).
    let putt = lab_putt(11.0);
    let a = putt.green().deceleration();
    let mu_g = putt.ball().green_friction * 9.81;
    let v0 = 2.0;
    let mut lab = BallLab::new(&putt);
    lab.launch_sliding(v0);
    let r = lab.run(20.0);
    let t_star = v0 / (3.5 * mu_g);
    let v1 = v0 - (mu_g + a) * t_star;
    let skid = v0 * t_star - 0.5 * (mu_g + a) * t_star * t_star;
    let expected = skid + v1 * v1 / (2.0 * a);
    let d = travelled(&putt, r.final_position);
    // Measured within 0.08 %.
    assert!((d / expected - 1.0).abs() < 0.003, "{d} m, expected {expected} m");
}

#[test]
fn a_strike_transfers_momentum_as_restitution_says() {
    let putt = lab_putt(11.0);
    let (e, m) = (putt.ball().restitution, putt.ball().mass);
    for (mass, speed) in [(0.3, 1.0), (1.0, 0.7), (5.0, 1.5)] {
        let mut lab = BallLab::new(&putt);
        lab.add_head(mass, speed, 0.002);
        let mut fastest: f64 = 0.0;
        for _ in 0..60 {
            lab.step();
            fastest = fastest.max(lab.ball_speed());
        }
        let expected = (1.0 + e) * mass / (mass + m) * speed;
        // Measured within 0.01 %; the task asks for 5 %.
        assert!((fastest / expected - 1.0).abs() < 0.001, "M = {mass}: {fastest} m/s, expected {expected}");
        let head = lab.head_speed().unwrap();
        let head_expected = (mass - e * m) / (mass + m) * speed;
        assert!((head / head_expected - 1.0).abs() < 0.001, "head {head}, expected {head_expected}");
    }
}

/// The aim (docs/arm.md §5): a head of mass `M` striking along its face's
/// normal at `V_n` while sliding across the ball at `V_t` gives it the
/// normal impulse `J_n = (1 + e) V_n m M / (M + m)` and the friction
/// impulse that stops the slip, `J_t = V_t / (7 / (2 m) + 1 / M)` (the
/// ball's contact point speeds up by `(1/m + r^2 / I) J_t`, `I = 2/5 m
/// r^2`, the head's slows by `J_t / M`), at most `mu J_n`; the ball
/// leaves `atan(J_t / J_n)` off the normal, towards the slide.
#[test]
fn a_face_sliding_across_the_ball_turns_it_as_the_impulses_say() {
    let putt = lab_putt(11.0);
    let (e, m, mu) = (putt.ball().restitution, putt.ball().mass, 0.3);
    let (mass, speed) = (0.31, 1.5);
    for across in [0.0, 0.05, 0.15, -0.15, 0.6] {
        let mut lab = BallLab::new(&putt);
        lab.add_sliding_head(mass, speed, across, 0.002);
        let r = lab.run(0.3);
        let aim = r.aim_error.expect("the ball moved");
        let normal = (1.0 + e) * speed * m * mass / (mass + m);
        let stick = across / (3.5 / m + 1.0 / mass);
        let tangential = stick.signum() * stick.abs().min(mu * normal);
        let expected = (tangential / normal).atan();
        assert!(
            (aim - expected).abs() < 0.1 * expected.abs() + 2e-4,
            "across {across} m/s: {:.3} deg, expected {:.3} deg",
            aim.to_degrees(),
            expected.to_degrees()
        );
    }
}

/// The face's normal is the head's y axis, which joints 2-4 (pitch about
/// parallel y axes) do not turn: by the forward kinematics only joint 1
/// (the yaw) turns it, one for one. The ball's aim that joint 2 moves at
/// the impact (docs/arm.md §5, aim) is the face sliding across the ball,
/// not the face turning.
#[test]
fn only_joint_1_turns_the_face_s_normal() {
    let (_, rec) = recording();
    let t = rec.crossing(0, 0.1).unwrap();
    let q = rec.link[t];
    let normal = |q: &[f64; 4]| model().putter_head_pose(q).unwrap().rotation * nalgebra::Vector3::y();
    let n0 = normal(&q);
    assert!(n0.z.abs() < 1e-12, "the face is vertical: {n0}");
    for j in 1..4 {
        for delta in [-0.15, 0.05, 0.15] {
            let mut moved = q;
            moved[j] += delta;
            assert!((normal(&moved) - n0).norm() < 1e-12, "joint {} by {delta} turned the face", j + 1);
        }
    }
    for delta in [-0.02, 0.01] {
        let mut turned = q;
        turned[0] += delta;
        let n = normal(&turned);
        let angle = (n0.x * n.y - n0.y * n.x).atan2(n0.dot(&n));
        assert!((angle - delta).abs() < 1e-12, "joint 1 by {delta} turned the face by {angle}");
    }
}

/// Launches a rolling ball so that its centre's path passes `offset`
/// metres beside the hole's centre and comes over the hole at `arrival` m/s.
fn roll_to_hole(arrival: f64, offset: f64) -> biorob_sim::golf::PuttResult {
    let d = 1.0;
    let putt = lab_putt(d);
    let a = putt.green().deceleration();
    let radius = putt.ball().hole_diameter / 2.0;
    let angle = (offset / d).asin();
    let entry = d * angle.cos() - (radius * radius - offset * offset).max(0.0).sqrt();
    let v0 = (arrival * arrival + 2.0 * a * entry).sqrt();
    let mut lab = BallLab::new(&putt);
    lab.launch_rolling_along(v0, angle);
    lab.run(20.0)
}

#[test]
fn the_hole_captures_below_the_capture_speed_only() {
    let v_c = model().golf().unwrap().ball.capture_speed;
    assert_eq!(roll_to_hole(0.97 * v_c, 0.0).end, PuttEnd::Holed);
    assert_ne!(roll_to_hole(1.03 * v_c, 0.0).end, PuttEnd::Holed);
    // Off centre the chord is shorter: at 30 mm of a 54 mm radius the
    // capture speed is v_c sqrt(1 - (30/54)^2) = 0.83 v_c.
    assert_eq!(roll_to_hole(0.80 * v_c, 0.03).end, PuttEnd::Holed);
    assert_ne!(roll_to_hole(0.86 * v_c, 0.03).end, PuttEnd::Holed);
    // A ball beside the hole passes it at any speed.
    assert_ne!(roll_to_hole(0.2, 0.06).end, PuttEnd::Holed);
}

fn recording() -> &'static (DesiredTrajectory, Executed) {
    static R: OnceLock<(DesiredTrajectory, Executed)> = OnceLock::new();
    R.get_or_init(|| {
        let demo = demonstration(&DemoConfig::default()).unwrap();
        let rec = track(model(), &demo, &TrackOptions::default()).unwrap();
        (demo, rec)
    })
}

#[test]
fn a_putter_at_rest_does_not_move_the_ball() {
    // The head held 5.6 mm behind the impact (0.01 rad of joint 1 at a
    // 0.56 m radius): the ball is simulated beside it, and must stay put.
    let (_, rec) = recording();
    let putt = Putt::new(model(), GreenSettings::default(), &rec.link, rec.rate_hz, 0, 0.1).unwrap();
    let t = rec.crossing(0, 0.1).unwrap();
    let mut q = rec.link[t];
    q[0] -= 0.01;
    let hold = DesiredTrajectory::new(rec.rate_hz, vec![q; 960]).unwrap();
    let (_, r) = track_putt(model(), &hold, &TrackOptions::default(), &putt, false).unwrap();
    assert_eq!(r.end, PuttEnd::NotStruck);
    let b = putt.layout().ball;
    let moved = (0..3).map(|i| (r.final_position[i] - b[i]).powi(2)).sum::<f64>().sqrt();
    assert!(moved < 1e-4, "the ball moved {moved} m");
    assert!(r.final_position[2] < b[2], "the ball was never simulated (it settles into the green)");
}

#[test]
fn a_ball_inside_the_putter_at_the_start_is_refused() {
    let (_, rec) = recording();
    let putt = Putt::new(model(), GreenSettings::default(), &rec.link, rec.rate_hz, 0, 0.1).unwrap();
    // Start with the head 0.02 rad past the impact: the face is inside the ball.
    let t = rec.crossing(0, 0.1).unwrap();
    let mut q = rec.link[t];
    q[0] += 0.02;
    let hold = DesiredTrajectory::new(rec.rate_hz, vec![q; 10]).unwrap();
    let err = track_putt(model(), &hold, &TrackOptions::default(), &putt, false).unwrap_err();
    assert!(err.to_string().contains("inside the putter head"), "{err}");
}

#[test]
fn the_head_box_moves_with_the_link_as_the_kinematics_say() {
    // The f64 kinematics place the ball against the face at the impact of
    // the recording: replaying the recording, the face first touches the
    // ball within a millisecond or two of that time.
    let (demo, rec) = recording();
    let putt = Putt::new(model(), GreenSettings::default(), &rec.link, rec.rate_hz, 0, 0.1).unwrap();
    let (_, r) = track_putt(model(), demo, &TrackOptions::default(), &putt, false).unwrap();
    let impact = r.impact_time.expect("the original putt strikes the ball");
    let planned = putt.layout().impact_time;
    // Measured 0.7 ms late (the ball first moves in the step after the
    // contact); a head box on the wrong link or at the wrong pose misses
    // the ball or strikes it tens of milliseconds off (1 ms is 0.75 mm of
    // head travel).
    assert!((impact - planned).abs() < 0.004, "impact at {impact} s, planned {planned} s");
    assert!(r.launch_speed > putt.layout().head_speed, "{} vs {}", r.launch_speed, putt.layout().head_speed);
}

#[test]
fn an_extreme_swing_gives_finite_results() {
    let (_, rec) = recording();
    let putt = Putt::new(model(), GreenSettings::default(), &rec.link, rec.rate_hz, 0, 0.1).unwrap();
    let start = rec.link[0];
    let swing: Vec<_> = (0..240)
        .map(|i| {
            let mut q = start;
            q[0] = -1.0 + 2.5 * (i as f64 / 60.0).min(1.0);
            q[1] += 0.5 * (i as f64 / 60.0).min(1.0);
            q
        })
        .collect();
    let desired = DesiredTrajectory::new(rec.rate_hz, swing).unwrap();
    let (ex, r) = track_putt(model(), &desired, &TrackOptions::default(), &putt, true).unwrap();
    assert!(r.path.iter().flatten().all(|x| x.is_finite()));
    assert!(r.final_distance.is_finite() || r.end == PuttEnd::NonFinite);
    assert!(ex.energy.total_positive_work().is_finite() && ex.energy.total_torque_squared() > 0.0);
}

// Measured 2026-12-16, links every 2 ms (every 1 ms from the release)
// against every 1 ms throughout: launch speed 1.198686 against 1.198675 m/s,
// aim -0.0526247 against -0.0526148 rad, final distance 1.29750 against
// 1.29758 m. When the release fell inside a 2 ms link step and that step
// went on with the ball in it, the ball left at 1.1875 m/s, 0.0095 rad off.
#[test]
fn the_strike_is_resolved_at_the_physics_step_whatever_the_link_step() {
    let (demo, rec) = recording();
    let putt = Putt::new(model(), GreenSettings::default(), &rec.link, rec.rate_hz, 0, 0.1).unwrap();
    let strike = |links_every: usize| {
        let solver = biorob_sim::SolverSettings { links_every, ..Default::default() };
        let opts = TrackOptions { solver, ..TrackOptions::default() };
        track_putt(model(), demo, &opts, &putt, false).unwrap().1
    };
    let (every, other) = (strike(1), strike(2));
    let aim = |r: &biorob_sim::golf::PuttResult| r.aim_error.expect("struck");
    eprintln!(
        "launch {} vs {} m/s, aim {} vs {} rad, final distance {} vs {} m",
        other.launch_speed,
        every.launch_speed,
        aim(&other),
        aim(&every),
        other.final_distance,
        every.final_distance
    );
    assert_eq!(other.impact_time, every.impact_time);
    assert!((other.launch_speed - every.launch_speed).abs() < 4e-5);
    assert!((aim(&other) - aim(&every)).abs() < 4e-5);
    assert!((other.final_distance - every.final_distance).abs() < 3e-4);
}

/// The warm start's launch-speed estimate: a ball launched without spin at
/// `launch_speed_for(d)` stops `d` metres on, in the simulated green.
#[test]
fn the_launch_speed_estimate_sends_a_sliding_ball_its_distance() {
    let putt = lab_putt(11.0);
    for d in [0.5, 1.5, 4.0] {
        let v0 = putt.launch_speed_for(d);
        assert!((putt.sliding_distance(v0) / d - 1.0).abs() < 1e-12);
        let mut lab = BallLab::new(&putt);
        lab.launch_sliding(v0);
        let r = lab.run(20.0);
        let travelled = travelled(&putt, r.final_position);
        assert!((travelled / d - 1.0).abs() < 0.003, "{v0} m/s for {d} m travelled {travelled} m");
    }
    // The rolling ball alone would go further: the skid costs distance.
    let v = putt.launch_speed_for(2.0);
    assert!(v * v / (2.0 * putt.green().deceleration()) > 2.0 * 1.5);
}

/// The head-speed estimate: a free head of mass `M` at `head_speed_for(v,
/// M)` launches the ball at `v`; the mass a measured ratio implies gives
/// that ratio back.
#[test]
fn the_head_speed_estimate_launches_the_ball_at_the_asked_speed() {
    let putt = lab_putt(11.0);
    for (mass, v) in [(0.3, 1.0), (1.0, 1.8), (5.0, 2.5)] {
        let speed = putt.head_speed_for(v, mass);
        let mut lab = BallLab::new(&putt);
        lab.add_head(mass, speed, 0.002);
        let mut fastest: f64 = 0.0;
        for _ in 0..60 {
            lab.step();
            fastest = fastest.max(lab.ball_speed());
        }
        assert!((fastest / v - 1.0).abs() < 0.001, "M = {mass}: {fastest} m/s, asked {v}");
        let implied = putt.effective_head_mass(v / speed).unwrap();
        assert!((implied / mass - 1.0).abs() < 1e-9, "{implied} kg from the ratio, {mass} kg");
    }
    let e = putt.ball().restitution;
    assert_eq!(putt.effective_head_mass(1.0 + e), None);
}
