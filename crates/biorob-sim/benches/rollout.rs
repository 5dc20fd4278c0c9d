//! Physics only: one tracking of the 12.4 s default putt, in full and
//! stopped shortly after joint 1's crossing of 0.1 rad (what a Sec. V-B
//! rollout tracks). One whole Sec. V-B arm rollout (trajectory,
//! decompression, tracking, crossing and reward), set up from the shipped
//! config, is benched in `phasemp-experiment` (`benches/arm_rollout.rs`).
//! The putting task: one putt of the default movement towards a hole 1.5 m
//! away, until the ball stops (what a putt rollout without an energy term
//! costs), and with the whole movement.

use biorob_sim::golf::{GreenSettings, Putt, track_putt};
use biorob_sim::{ArmModel, DemoConfig, StopCondition, TrackOptions, demonstration, track};
use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;

fn rollouts(c: &mut Criterion) {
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

criterion_group!(benches, rollouts);
criterion_main!(benches);
