//! What the arm costs, from the physics step up:
//! - `arm/physics_step`: one 1 ms physics step of the arm holding a pose
//!   (the motor PD drive set, link stops applied, and every second step
//!   Rapier's pipeline for the links' 2 ms step: the mean of the two),
//!   restarted from rest every [`HOLD_STEPS`] steps;
//! - `arm/build_world`: a new Rapier world for one rollout;
//! - `track/full_putt_12.4s`: one tracking of the whole 12.4 s default
//!   putt (12,413 physics steps, controller at 1 kHz, sensors at 480 Hz),
//!   and `track/stop_after_crossing`, stopped shortly after joint 1's
//!   crossing of 0.1 rad;
//! - the putting task: one putt of the default movement towards a hole
//!   1.5 m away, until the ball stops (what a putt rollout without an
//!   energy term costs), and with the whole movement.
//!
//! A whole Sec. V-B rollout (the multi-phase trajectory, decompression,
//! tracking stopped after the crossing, reward) is benched where the
//! pipeline builds it from the shipped config: `arm_rollout` in
//! `cargo bench -p phasemp-experiment --bench experiment`.

use std::hint::black_box;

use biorob_sim::golf::{GreenSettings, Putt, track_putt};
use biorob_sim::{
    Arm, ArmModel, ArmState, DemoConfig, MotorDrive, NJ, SolverSettings, StopCondition, TrackOptions,
    demonstration, equilibrium_motor_angles, track,
};
use criterion::{Criterion, criterion_group, criterion_main};

/// The default putt's address pose, rad.
const ADDRESS: [f64; NJ] = [0.0, 0.5, 0.6, 0.3];

/// Steps of a hold before it starts again from rest: held longer, the
/// arm's residual rates decay into subnormal floats (after about 7,000
/// steps), whose arithmetic costs Rapier's step two to three times as
/// much; a rollout never holds that still.
const HOLD_STEPS: u64 = 1000;

/// The address pose at rest, each spring holding its link.
fn address_at_rest(model: &ArmModel) -> ArmState {
    ArmState::at_rest(ADDRESS, equilibrium_motor_angles(model, &ADDRESS))
}

/// The arm at rest at the address pose, every motor holding it with the
/// controller's motor-side gains.
fn holding_arm(model: &ArmModel) -> Arm {
    let mut arm = Arm::new(model, &SolverSettings::default()).expect("arm");
    let start = address_at_rest(model);
    let theta = start.theta;
    arm.set_state(&start).expect("state");
    let c = &model.controller;
    for (j, &target) in theta.iter().enumerate() {
        let drive = MotorDrive::Pd {
            target,
            kp: c.kp_motor[j],
            kd: c.kd_motor[j],
            max_torque: model.joints()[j].max_torque,
        };
        arm.set_drive(j, drive).expect("drive");
    }
    arm
}

fn physics(c: &mut Criterion) {
    let model = ArmModel::load_default().expect("model");
    let mut g = c.benchmark_group("arm");
    let mut arm = holding_arm(&model);
    let start = address_at_rest(&model);
    g.bench_function("physics_step", |b| {
        b.iter_custom(|iters| {
            let mut elapsed = std::time::Duration::ZERO;
            let mut left = iters;
            while left > 0 {
                let n = left.min(HOLD_STEPS);
                arm.set_state(&start).expect("state");
                let t0 = std::time::Instant::now();
                for _ in 0..n {
                    black_box(&mut arm).step();
                }
                elapsed += t0.elapsed();
                left -= n;
            }
            elapsed
        })
    });
    g.bench_function("build_world", |b| {
        b.iter(|| Arm::new(black_box(&model), &SolverSettings::default()).expect("arm"))
    });
    g.finish();
}

fn tracking(c: &mut Criterion) {
    let model = ArmModel::load_default().expect("model");
    let demo = demonstration(&DemoConfig::default()).expect("demo");
    let full = TrackOptions::default();
    let early = TrackOptions {
        stop: StopCondition::AfterCrossing { joint: 0, position: 0.1, extra_samples: 1 },
        ..Default::default()
    };
    let mut g = c.benchmark_group("track");
    g.sample_size(10);
    g.bench_function("full_putt_12.4s", |b| b.iter(|| track(&model, black_box(&demo), &full).unwrap()));
    g.bench_function("stop_after_crossing", |b| b.iter(|| track(&model, black_box(&demo), &early).unwrap()));
    let recording = track(&model, &demo, &full).expect("recording");
    let green = GreenSettings { hole_distance: 1.5, ..GreenSettings::default() };
    let putt = Putt::new(&model, green, &recording.link, recording.rate_hz, 0, 0.1).expect("putt");
    for (name, whole) in [("putt_until_the_ball_stops", false), ("putt_whole_movement", true)] {
        g.bench_function(name, |b| {
            b.iter(|| track_putt(&model, black_box(&demo), &full, &putt, whole).unwrap())
        });
    }
    g.finish();
}

criterion_group!(benches, physics, tracking);
criterion_main!(benches);
