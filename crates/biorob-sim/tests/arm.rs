//! Behaviour of the simulated arm and its controller.

use biorob_sim::{
    Arm, ArmModel, ArmState, Compensation, DemoConfig, DesiredTrajectory, Executed, InitialState, Joints,
    MotorDrive, NJ, SimError, SolverSettings, StopCondition, TrackOptions, demonstration,
    equilibrium_motor_angles, first_crossing, original_trajectory, track,
};

const RATE: f64 = 480.0;

fn model() -> ArmModel {
    ArmModel::load_default().expect("shipped model loads")
}

fn address() -> Joints {
    let a = DemoConfig::default().address;
    [0.0, a[0], a[1], a[2]]
}

/// Largest |q - q_des| per joint over the samples from `from` on.
fn max_error(ex: &Executed, from: usize) -> Joints {
    let mut e = [0.0f64; NJ];
    for (q, d) in ex.link[from..].iter().zip(&ex.desired[from..]) {
        for j in 0..NJ {
            e[j] = e[j].max((q[j] - d[j]).abs());
        }
    }
    e
}

fn rms_error(ex: &Executed) -> Joints {
    let mut s = [0.0; NJ];
    for (q, d) in ex.link.iter().zip(&ex.desired) {
        for j in 0..NJ {
            s[j] += (q[j] - d[j]).powi(2);
        }
    }
    s.map(|x| (x / ex.len() as f64).sqrt())
}

/// Holds the address pose for 5 s, starting at rest with unloaded springs
/// (not an equilibrium: gravity is not yet balanced), and returns the
/// steady-state error (worst over the last second).
fn hold_error(model: &ArmModel, gravity: bool) -> Joints {
    let q = address();
    let desired = DesiredTrajectory::new(RATE, vec![q; 5 * RATE as usize + 1]).unwrap();
    let opts = TrackOptions {
        initial: InitialState::AtRest { q, theta: Some(q) },
        compensation: Compensation { gravity, stiction: true },
        ..Default::default()
    };
    let ex = track(model, &desired, &opts).unwrap();
    assert!(!ex.status.flagged(), "{:?}", ex.status);
    max_error(&ex, 4 * RATE as usize)
}

#[test]
fn holding_the_address_pose_needs_gravity_compensation() {
    let m = model();
    let with = hold_error(&m, true);
    let without = hold_error(&m, false);
    eprintln!("hold error with compensation {with:?}, without gravity compensation {without:?}");
    for (j, e) in with.iter().enumerate() {
        assert!(*e < 0.005, "joint {} error {e} with compensation", j + 1);
    }
    // Joint 1 yaws about the vertical: gravity does not load it. Every
    // pitch joint is visibly worse without compensation.
    for j in 1..NJ {
        assert!(without[j] > 2.0 * with[j] && without[j] > 0.005, "joint {}: {without:?} vs {with:?}", j + 1);
    }
}

/// Period of the spring deflection `q - theta` of joint `j` from its
/// zero crossings (same direction), s.
fn period(samples: &[f64], dt: f64) -> f64 {
    let ups: Vec<f64> = samples
        .windows(2)
        .enumerate()
        .filter(|(_, w)| w[0] < 0.0 && w[1] >= 0.0)
        .map(|(i, w)| (i as f64 + w[0] / (w[0] - w[1])) * dt)
        .collect();
    assert!(ups.len() >= 3, "too few oscillations");
    (ups[ups.len() - 1] - ups[0]) / (ups.len() - 1) as f64
}

#[test]
fn spring_coupled_joint_with_locked_rotor_oscillates_at_sqrt_k_over_i() {
    let m = model();
    let q = address();
    let theta = equilibrium_motor_angles(&m, &q);
    let mut start = q;
    start[0] += 0.05;
    let mut arm = Arm::new(&m, &SolverSettings::default()).unwrap();
    arm.set_state(&ArmState::at_rest(start, theta)).unwrap();
    for j in 0..NJ {
        arm.set_drive(j, MotorDrive::Locked).unwrap();
    }
    let mut deflection = Vec::new();
    for _ in 0..2000 {
        arm.step();
        let s = arm.state();
        deflection.push(s.q[0] - s.theta[0]);
        assert!(s.thetadot[0].abs() < 1e-9, "rotor must stay locked");
    }
    let omega = 2.0 * std::f64::consts::PI / period(&deflection, arm.timestep());
    let inertia = m.link_inertia_about_joint(0, &q).unwrap();
    let expected = (m.joints()[0].stiffness / inertia).sqrt();
    eprintln!("omega {omega} rad/s, sqrt(k/I) {expected} rad/s");
    assert!((omega / expected - 1.0).abs() < 0.05, "omega {omega} vs sqrt(k/I) {expected}");
}

#[test]
fn tracking_the_default_demonstration_is_close_and_lags() {
    let m = model();
    let ex = original_trajectory(&m, &DemoConfig::default()).unwrap();
    assert_eq!(ex.len(), 5959);
    assert_eq!(ex.rate_hz, 480.0);
    assert!(!ex.status.flagged(), "{:?}", ex.status);
    let rms = rms_error(&ex);
    eprintln!("tracking RMS error {rms:?}");
    for (j, e) in rms.iter().enumerate() {
        assert!(*e < 0.03, "joint {} RMS error {e}", j + 1);
    }
    let desired = first_crossing(&ex.desired, 0, 0.1).unwrap();
    let executed = ex.crossing(0, 0.1).unwrap();
    eprintln!("crossing of 0.1 rad: desired sample {desired}, executed {executed}");
    assert!(executed > desired, "executed crossing {executed} vs desired {desired}");
    // The elastic arm does not simply copy the demonstration.
    assert!(rms.iter().all(|&e| e > 1e-4));
}

fn assert_extreme_rollout_is_flagged_not_broken(m: &ArmModel, ex: &Executed, n: usize) {
    assert!(!ex.status.non_finite);
    assert_eq!(ex.len(), n);
    assert!(ex.status.flagged());
    let all = ex.link.iter().chain(&ex.motor).chain(&ex.torque);
    assert!(all.flatten().all(|x| x.is_finite()));
    for j in 0..NJ {
        let p = &m.joints()[j];
        let tau_max = ex.torque.iter().map(|t| t[j].abs()).fold(0.0, f64::max);
        assert!(tau_max <= p.max_torque + 1e-9, "joint {} torque {tau_max}", j + 1);
        let tol = 0.01;
        // The link stops are penalty torques: a small penetration is expected.
        let link_tol = 0.1;
        for (q, th) in ex.link.iter().zip(&ex.motor) {
            let [lo, hi] = p.link_range;
            assert!(q[j] >= lo - link_tol && q[j] <= hi + link_tol, "link {} at {}", j + 1, q[j]);
            assert!(
                th[j] >= p.motor_range[0] - tol && th[j] <= p.motor_range[1] + tol,
                "motor {} at {}",
                j + 1,
                th[j]
            );
            let phi = q[j] - th[j];
            assert!(
                phi >= p.spring_range[0] - tol && phi <= p.spring_range[1] + tol,
                "spring {} at {phi}",
                j + 1
            );
        }
    }
    assert!(ex.status.saturated_steps.iter().any(|&n| n > 0));
    let saturated = (0..NJ).any(|j| ex.torque.iter().any(|t| t[j].abs() >= m.joints()[j].max_torque - 1e-9));
    assert!(saturated, "some torque must reach its limit");
}

#[test]
fn a_two_radian_step_saturates_without_blowing_up() {
    let m = model();
    let q = address();
    let mut pos = vec![q; 240];
    pos.extend(vec![q.map(|x| x + 2.0); 960]);
    let d = DesiredTrajectory::new(RATE, pos).unwrap();
    let ex = track(&m, &d, &TrackOptions::default()).unwrap();
    assert_extreme_rollout_is_flagged_not_broken(&m, &ex, 1200);
    assert!(ex.status.desired_clamped_ticks[1] > 0, "2.5 rad is outside joint 2's range");
}

#[test]
fn a_hundred_times_faster_putt_saturates_without_blowing_up() {
    let m = model();
    let demo = demonstration(&DemoConfig::default()).unwrap();
    let fast = DesiredTrajectory::new(100.0 * RATE, demo.positions().to_vec()).unwrap();
    let opts = TrackOptions { extra_time: 1.0, ..Default::default() };
    let ex = track(&m, &fast, &opts).unwrap();
    let n = ((fast.duration() + 1.0) * RATE + 1e-9).floor() as usize + 1;
    assert_extreme_rollout_is_flagged_not_broken(&m, &ex, n);
}

fn bits(ex: &Executed) -> Vec<u64> {
    let arrays = ex.link.iter().chain(&ex.motor).chain(&ex.torque);
    arrays.flatten().map(|x| x.to_bits()).collect()
}

#[test]
fn same_seed_and_inputs_give_bit_identical_output_and_early_stop_is_a_prefix() {
    let m = model();
    let a = demonstration(&DemoConfig::default()).unwrap();
    let b = demonstration(&DemoConfig::default()).unwrap();
    let stop = StopCondition::AfterCrossing { joint: 0, position: 0.1, extra_samples: 5 };
    let opts = TrackOptions { stop, ..Default::default() };
    let ra = track(&m, &a, &opts).unwrap();
    let rb = track(&m, &b, &opts).unwrap();
    assert_eq!(bits(&ra), bits(&rb));
    assert_eq!(ra, rb);
    assert!(ra.status.stopped_early);
    let c = ra.crossing(0, 0.1).unwrap();
    assert_eq!(ra.len(), c + 2 + 5);
    // Stopping early changes nothing before the stop.
    let full =
        track(&m, &a, &TrackOptions { stop: StopCondition::AtTime(8.0), ..Default::default() }).unwrap();
    assert_eq!(full.link[..ra.len()], ra.link[..]);
    assert_eq!(full.torque[..ra.len()], ra.torque[..]);
}

#[test]
fn bad_model_files_give_errors_naming_file_and_field() {
    let path = biorob_sim::default_model_path();
    let xml = std::fs::read_to_string(&path).unwrap();
    let missing = ArmModel::from_file("/nonexistent/arm.xml").unwrap_err();
    assert!(matches!(missing, SimError::Io { .. }) && missing.to_string().contains("/nonexistent/arm.xml"));
    let cases = [
        (xml.replace("name=\"kp_motor\" data=\"", "name=\"kp_motor\" data=\"x "), "kp_motor"),
        (xml.replace("<numeric name=\"kd_link\"", "<numeric name=\"kd_link_renamed\""), "kd_link"),
        (xml.replace("name=\"spring3\"", "name=\"springy\""), "spring3"),
        (xml.replace("stiffness=\"30\"", "stiffness=\"-30\""), "stiffness"),
        (xml.replace("ctrlrange=\"-10 10\"", "ctrlrange=\"-10 12\""), "ctrlrange"),
        (xml.replace("<mujoco", "<mujoco><broken"), "arm.xml"),
        (xml.replace("mass=\"0.35\"", "mass=\"-0.35\""), "mass"),
        (xml.replace("<fixed name=\"q2\"", "<fixed name=\"qq2\""), "q2"),
        (
            xml.replace("name=\"link_stop_damping\" data=\"20\"", "name=\"link_stop_damping\" data=\"-1\""),
            "link_stop_damping",
        ),
    ];
    for (text, field) in cases {
        let err = ArmModel::from_str_at(&text, std::path::Path::new("/tmp/arm.xml")).unwrap_err();
        let msg = err.to_string();
        assert!(msg.contains("/tmp/arm.xml") && msg.contains(field), "{msg}");
    }
}

/// A body that moves with the arm and has no mass (a link, the putter, a
/// rotor) is refused, naming the file and the body: it would have no
/// dynamics, and the rollouts would run on a model that is not the arm.
#[test]
fn a_moving_body_without_mass_is_refused_naming_it() {
    let path = biorob_sim::default_model_path();
    let xml = std::fs::read_to_string(&path).unwrap();
    for (mass, body) in
        [("0.35\"", "link3"), ("0.25\" diaginertia=\"0.00005", "link4"), ("0.05\"", "putter_shaft")]
    {
        let zero = mass.replacen(mass.split('"').next().unwrap(), "0", 1);
        let massless = xml.replacen(&format!("mass=\"{mass}"), &format!("mass=\"{zero}"), 1);
        assert_ne!(massless, xml, "{mass}");
        let err = ArmModel::from_str_at(&massless, std::path::Path::new("/tmp/arm.xml")).unwrap_err();
        let msg = err.to_string();
        assert!(
            msg.contains("/tmp/arm.xml") && msg.contains(&format!("body {body}: <inertial> mass is 0")),
            "{msg}"
        );
    }
    // The first rotor's mass (1e-4 kg), and so every rotor's, counts too.
    let massless = xml.replacen("mass=\"1e-4\"", "mass=\"0\"", 1);
    let msg = ArmModel::from_str_at(&massless, std::path::Path::new("/tmp/arm.xml")).unwrap_err().to_string();
    assert!(msg.contains("<inertial> mass is 0"), "{msg}");
}

#[test]
fn bad_tracking_input_is_an_error_not_a_panic() {
    let m = model();
    let d = DesiredTrajectory::new(RATE, vec![address(); 10]).unwrap();
    let bad_stop = TrackOptions {
        stop: StopCondition::AfterCrossing { joint: 7, position: 0.0, extra_samples: 0 },
        ..Default::default()
    };
    assert!(track(&m, &d, &bad_stop).is_err());
    let bad_time = TrackOptions { extra_time: f64::NAN, ..Default::default() };
    assert!(track(&m, &d, &bad_time).is_err());
    let mut bad_gain = m.clone();
    bad_gain.controller.kp_motor[2] = 0.0;
    assert!(matches!(track(&bad_gain, &d, &TrackOptions::default()), Err(SimError::InvalidInput(_))));
}

#[test]
fn true_gravity_model_balances_the_rapier_arm() {
    // With the rotors locked at the static-equilibrium motor angles the
    // springs carry exactly the gravity load: nothing moves.
    let m = model();
    for q in [address(), [0.4, -0.3, 1.2, -0.8], [-1.0, 1.0, -0.5, 1.5]] {
        let mut arm = Arm::new(&m, &SolverSettings::default()).unwrap();
        arm.set_state(&ArmState::at_rest(q, equilibrium_motor_angles(&m, &q))).unwrap();
        for j in 0..NJ {
            arm.set_drive(j, MotorDrive::Locked).unwrap();
        }
        for _ in 0..500 {
            arm.step();
        }
        let s = arm.state();
        for j in 0..NJ {
            assert!((s.q[j] - q[j]).abs() < 2e-4, "pose {q:?}: joint {} drifted to {}", j + 1, s.q[j]);
        }
    }
}

#[test]
fn model_and_arm_can_be_shared_across_rollout_threads() {
    fn send_sync<T: Send + Sync>() {}
    fn send<T: Send>() {}
    send_sync::<ArmModel>();
    send::<Arm>();
    send_sync::<Executed>();
}

#[test]
fn configs_read_from_json_with_defaults_and_reject_unknown_fields() {
    let cfg: DemoConfig = serde_json::from_str(r#"{"seed": 3, "tremor_rms": [0, 0, 0, 0]}"#).unwrap();
    assert_eq!(cfg.seed, 3);
    assert_eq!(cfg.samples, DemoConfig::default().samples);
    assert!(serde_json::from_str::<DemoConfig>(r#"{"sead": 3}"#).is_err());
    let opts: TrackOptions = serde_json::from_str(r#"{"stop": {"AtTime": 1.5}}"#).unwrap();
    assert_eq!(opts.stop, StopCondition::AtTime(1.5));
    assert_eq!(opts.initial, InitialState::DesiredStart);
    let back: TrackOptions = serde_json::from_str(&serde_json::to_string(&opts).unwrap()).unwrap();
    assert_eq!(back, opts);
}

/// The largest |a - b| per joint over paired samples.
fn max_difference<'a>(pairs: impl Iterator<Item = (&'a Joints, &'a Joints)>) -> Joints {
    let mut d = [0.0f64; NJ];
    for (a, b) in pairs {
        for j in 0..NJ {
            d[j] = d[j].max((a[j] - b[j]).abs());
        }
    }
    d
}

/// The putt tracked with the links stepped every `links_every` physics
/// steps.
fn putt_with_link_step(m: &ArmModel, links_every: usize) -> Executed {
    let demo = demonstration(&DemoConfig::default()).unwrap();
    let solver = SolverSettings { links_every, ..SolverSettings::default() };
    track(m, &demo, &TrackOptions { solver, ..TrackOptions::default() }).unwrap()
}

// Measured 2026-12-16, links every 2 ms against every 1 ms over the putt:
// max |dq| 8.7e-5 / 5.2e-5 / 7.1e-5 / 1.4e-4 rad, |dtheta| 7.9e-5 / 2.0e-5 /
// 2.6e-5 / 4.9e-5 rad; joint 1 crosses 0.1 rad at the same sample, at
// 1.183924 instead of 1.184127 rad/s. With the springs pulled towards the
// rotors' end angles instead of the impulse-matched rest angles, the links
// were up to 2.8e-4 rad apart.
#[test]
fn links_stepped_every_other_physics_step_track_the_putt_as_every_step() {
    let m = model();
    let every = putt_with_link_step(&m, 1);
    let other = putt_with_link_step(&m, 2);
    let dq = max_difference(every.link.iter().zip(&other.link));
    let dtheta = max_difference(every.motor.iter().zip(&other.motor));
    let (c1, c2) = (every.crossing(0, 0.1).unwrap(), other.crossing(0, 0.1).unwrap());
    let (v1, v2) = (every.velocity(c1).unwrap()[0], other.velocity(c2).unwrap()[0]);
    eprintln!("max |dq| {dq:?}, |dtheta| {dtheta:?}; crossing samples {c1} {c2}, velocity {v1} {v2}");
    let (q_tol, theta_tol) = ([3e-4, 1.6e-4, 2.2e-4, 4.5e-4], [2.4e-4, 6e-5, 8e-5, 1.5e-4]);
    for j in 0..NJ {
        assert!(dq[j] < q_tol[j], "joint {}: link angles {} rad apart", j + 1, dq[j]);
        assert!(dtheta[j] < theta_tol[j], "joint {}: motor angles {} rad apart", j + 1, dtheta[j]);
    }
    assert_eq!(c1, c2);
    assert!((v1 - v2).abs() < 6e-4, "crossing velocity {v2} vs {v1}");
}

/// The release of the MuJoCo cross-check (tests/python): from rest at a
/// non-equilibrium pose, motors off, 0.3 s of physics steps.
fn release_with_link_step(m: &ArmModel, links_every: usize) -> Vec<ArmState> {
    let mut arm = Arm::new(m, &SolverSettings { links_every, ..SolverSettings::default() }).unwrap();
    arm.set_state(&ArmState::at_rest([0.2, 0.5, 0.6, 0.3], [0.1, 0.5, 0.6, 0.3])).unwrap();
    for j in 0..NJ {
        arm.set_drive(j, MotorDrive::Off).unwrap();
    }
    (0..=300)
        .map(|_| {
            arm.step();
            arm.state()
        })
        .collect()
}

// Measured 2026-12-16, links every 2 ms against every 1 ms: max |dq| 1.2e-4
// / 1.4e-3 / 3.3e-3 / 1.7e-3 rad, |dtheta| 1.2e-4 / 1.4e-3 / 3.4e-3 / 1.6e-3
// rad, while the links fall 0.82 / 0.67 / 0.31 rad. Joint 1 is a rotor
// swinging on its spring: without the impulse-matched rest angle it was
// 2.1e-3 rad apart.
#[test]
fn links_stepped_every_other_physics_step_release_as_every_step() {
    let m = model();
    let every = release_with_link_step(&m, 1);
    let other = release_with_link_step(&m, 2);
    let dq = max_difference(every.iter().zip(&other).map(|(a, b)| (&a.q, &b.q)));
    let dtheta = max_difference(every.iter().zip(&other).map(|(a, b)| (&a.theta, &b.theta)));
    eprintln!("release: max |dq| {dq:?}, |dtheta| {dtheta:?}");
    let (q_tol, theta_tol) = ([4e-4, 4.5e-3, 0.01, 5e-3], [4e-4, 4.5e-3, 0.01, 5e-3]);
    for j in 0..NJ {
        assert!(dq[j] < q_tol[j], "joint {}: link angles {} rad apart", j + 1, dq[j]);
        assert!(dtheta[j] < theta_tol[j], "joint {}: motor angles {} rad apart", j + 1, dtheta[j]);
    }
}
