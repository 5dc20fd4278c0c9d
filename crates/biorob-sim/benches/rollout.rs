//! One tracking rollout of the 12.4 s default putt, in full and stopped
//! shortly after joint 1's crossing of 0.1 rad (the Sec. V-B rollout), and
//! one Sec. V-B evaluation at `mu_0` (trajectory, decompression, tracking,
//! crossing and reward).

use biorob_sim::{
    ArmModel, ArmRolloutSettings, DemoConfig, SecVbSettings, StopCondition, TrackOptions, demonstration,
    original_trajectory, sec_vb_setup, track,
};
use criterion::{Criterion, criterion_group, criterion_main};
use phasemp_core::params::Parameterization;
use phasemp_core::rollout::Evaluator;
use std::hint::black_box;
use std::sync::Arc;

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
    let original = original_trajectory(&model, &DemoConfig::default()).expect("original");
    let setup = sec_vb_setup(&original, &SecVbSettings::default()).expect("setup");
    let rollout = setup.rollout(Arc::new(model.clone()), ArmRolloutSettings::default()).expect("rollout");
    let mu0 = setup.param.initial_mean();
    g.bench_function("sec_vb_evaluate_mu0", |b| b.iter(|| rollout.evaluate(black_box(&mu0))));
    g.finish();
}

criterion_group!(benches, rollouts);
criterion_main!(benches);
