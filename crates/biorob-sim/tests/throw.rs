//! The throwing task's physics against closed forms (docs/arm.md §6): the
//! flight against the projectile's range, the release against the club
//! end's motion, and the target's placement.

use std::sync::OnceLock;

use biorob_sim::throw::lab::launch;
use biorob_sim::throw::{FlightEnd, Throw, ThrowSettings, track_throw};
use biorob_sim::{ArmModel, DemoConfig, DesiredTrajectory, TrackOptions, demonstration};

fn model() -> &'static ArmModel {
    static M: OnceLock<ArmModel> = OnceLock::new();
    M.get_or_init(|| ArmModel::load_default().expect("shipped model"))
}

fn demo() -> &'static DesiredTrajectory {
    static D: OnceLock<DesiredTrajectory> = OnceLock::new();
    D.get_or_init(|| demonstration(&DemoConfig::default()).expect("demonstration"))
}

fn throw() -> Throw {
    Throw::new(model(), ThrowSettings::default()).expect("throw")
}

/// Where a projectile from `p` with velocity `v` under gravity `g` (down)
/// has its centre at height `h`, and when: `z = z0 + v_z t - g t^2 / 2`.
fn projectile_landing(p: [f64; 3], v: [f64; 3], g: f64, h: f64) -> ([f64; 2], f64) {
    let t = (v[2] + (v[2] * v[2] + 2.0 * g * (p[2] - h)).sqrt()) / g;
    ([p[0] + v[0] * t, p[1] + v[1] * t], t)
}

#[test]
fn a_thrown_ball_lands_where_the_projectile_range_says() {
    let throw = throw();
    let g = -model().gravity()[2];
    let h = throw.landing_height();
    let mut worst: f64 = 0.0;
    for (p, v) in [
        ([0.5, 0.0, 0.03], [0.2, 0.7, 0.06]),
        ([0.0, 0.0, 0.5], [2.0, 0.0, 1.0]),
        ([0.3, -0.2, 0.0], [-1.0, 1.5, 3.0]),
        ([0.0, 0.0, 1.0], [0.0, 3.0, -1.0]),
    ] {
        let flight = launch(&throw, p, v);
        assert_eq!(flight.end, FlightEnd::Landed, "from {p:?} at {v:?}");
        let landing = flight.landing.expect("landed");
        let (expected, t) = projectile_landing(p, v, g, h);
        let range = (expected[0] - p[0]).hypot(expected[1] - p[1]);
        let error = (landing[0] - expected[0]).hypot(landing[1] - expected[1]) / range;
        worst = worst.max(error);
        // Measured within 0.028 % (Rapier's semi-implicit Euler steps of
        // 1 ms); the task asks for 1 %.
        assert!(error < 1e-3, "from {p:?} at {v:?}: landed {landing:?}, expected {expected:?} ({error})");
        assert!((landing[2] - h).abs() < 1e-9);
        let time = flight.landing_time.expect("landed");
        assert!((time - t).abs() < 1e-3 * t, "landed after {time} s, expected {t} s");
        let first = flight.path[0];
        assert_eq!([first[1], first[2], first[3]], p);
        assert!(flight.path.windows(2).all(|w| w[1][0] > w[0][0]), "the path's times increase");
    }
    eprintln!("worst relative landing error {worst:.2e}");
}

#[test]
fn a_ball_that_falls_too_long_is_still_flying() {
    let settings = ThrowSettings { max_flight_time: 0.1, ..ThrowSettings::default() };
    let throw = Throw::new(model(), settings).unwrap();
    let flight = launch(&throw, [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]);
    assert_eq!(flight.end, FlightEnd::StillFlying);
    assert_eq!(flight.landing, None);
    assert_eq!(flight.reward(2.0), 0.0);
}

#[test]
fn the_ball_leaves_the_club_end_at_the_crossing_with_its_velocity() {
    let throw = throw();
    let (executed, flight) = track_throw(model(), demo(), &TrackOptions::default(), &throw, true).unwrap();
    let release = flight.release.clone().expect("the demonstration passes 0.1 rad");
    assert_eq!(flight.end, FlightEnd::Landed);
    // Released in the sensor interval where joint 1 first crosses 0.1 rad.
    let t = executed.crossing(0, 0.1).expect("crossed");
    let (t0, t1) = (executed.time[t], executed.time[t + 1]);
    assert!(release.time >= t0 - 1e-3 && release.time <= t1 + 1e-3, "{} not in [{t0}, {t1}]", release.time);
    // From the club end's position: the head's centre at the release, and
    // a central difference of it over the executed link angles.
    let at = |i: usize| model().putter_head_pose(&executed.link[i]).unwrap().translation.vector;
    let i = executed.time.iter().position(|&s| s >= release.time).unwrap();
    let head = at(i);
    let p = release.position;
    assert!((head.x - p[0]).hypot(head.y - p[1]).hypot(head.z - p[2]) < 2e-3, "{head:?} vs {p:?}");
    let v = (at(i + 1) - at(i - 1)) * (executed.rate_hz / 2.0);
    let r = release.velocity;
    let speed = v.norm();
    let dv = (v.x - r[0]).hypot(v.y - r[1]).hypot(v.z - r[2]);
    assert!(speed > 0.3, "the club end moves at {speed} m/s");
    assert!(dv < 0.05 * speed, "released at {r:?}, the head moves at {v:?}");
    assert!(r[2] > 0.0, "the club end rises at the release");
    eprintln!("released at {release:?}, landed at {:?}", flight.landing);
    // Without the whole movement, the rollout ends at the release, with
    // the same flight.
    let (short, same) = track_throw(model(), demo(), &TrackOptions::default(), &throw, false).unwrap();
    assert!(short.status.stopped_early && short.len() < executed.len());
    assert_eq!(same, flight);
    // Then the flight is the projectile's from there.
    let g = -model().gravity()[2];
    let (expected, _) = projectile_landing(p, r, g, throw.landing_height());
    let landing = flight.landing.unwrap();
    let range = (expected[0] - p[0]).hypot(expected[1] - p[1]);
    assert!((landing[0] - expected[0]).hypot(landing[1] - expected[1]) < 1e-3 * range);
}

#[test]
fn the_target_lies_along_the_release_direction_and_the_reward_follows_its_distance() {
    let base = throw();
    let (p, v) = ([0.5, 0.1, 0.03], [0.3, 0.4, 0.05]);
    let first = launch(&base, p, v);
    let aimed = base.aimed_along(&first, 0.5, 0.2);
    let target = aimed.layout().target;
    // 0.5 m along (0.6, 0.8) from the release point, 0.2 m to its left (-0.8, 0.6).
    let expected = [0.5 + 0.5 * 0.6 - 0.2 * 0.8, 0.1 + 0.5 * 0.8 + 0.2 * 0.6];
    assert!((target[0] - expected[0]).abs() < 1e-12 && (target[1] - expected[1]).abs() < 1e-12);
    let flight = launch(&aimed, p, v);
    let landing = flight.landing.unwrap();
    let d = (landing[0] - target[0]).hypot(landing[1] - target[1]);
    assert!((flight.distance - d).abs() < 1e-12);
    assert!((flight.reward(3.0) - (-3.0 * d).exp()).abs() < 1e-12);
}

#[test]
fn a_joint_that_never_reaches_the_release_position_keeps_the_ball() {
    let settings = ThrowSettings { position: 1.5, ..ThrowSettings::default() };
    let throw = Throw::new(model(), settings).unwrap();
    let (executed, flight) = track_throw(model(), demo(), &TrackOptions::default(), &throw, false).unwrap();
    assert_eq!(flight.end, FlightEnd::NotReleased);
    assert!(flight.release.is_none() && flight.path.is_empty());
    assert_eq!(flight.reward(2.0), 0.0);
    assert!(!executed.status.stopped_early, "tracked to the movement's end");
}

#[test]
fn bad_release_settings_name_the_field() {
    for (settings, field) in [
        (ThrowSettings { joint: 4, ..ThrowSettings::default() }, "joint"),
        (ThrowSettings { position: f64::NAN, ..ThrowSettings::default() }, "position"),
        (ThrowSettings { crossing: 0, ..ThrowSettings::default() }, "crossing"),
        (ThrowSettings { floor_height: f64::INFINITY, ..ThrowSettings::default() }, "floor_height"),
        (ThrowSettings { max_flight_time: 0.0, ..ThrowSettings::default() }, "max_flight_time"),
        (ThrowSettings { max_flight_time: 1e300, ..ThrowSettings::default() }, "max_flight_time"),
    ] {
        let message = Throw::new(model(), settings).unwrap_err().to_string();
        assert!(message.contains(field), "{message}");
    }
}
