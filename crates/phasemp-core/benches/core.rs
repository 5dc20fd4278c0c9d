//! Benchmarks of the hot paths: one ideal rollout, the phase, and
//! resample + fit (the whole Sec. V-A experiment is benched in
//! phasemp-experiment, on the shipped config); and how one ideal rollout
//! and the path deviation scale with the number of samples `T`.
//!
//! `cargo bench -p phasemp-core --bench core`, or one group:
//! `cargo bench -p phasemp-core --bench core -- "scaling over T"`

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use phasemp_core::prelude::*;
use std::hint::black_box;

#[path = "../tests/core/common.rs"]
mod common;

/// The multi-phase mode of the synthetic putt compressed to `t0` samples,
/// and the paper's 2x target.
fn setup(t0: usize) -> (MultiPhase, Target) {
    let sampled = compress(&common::synthetic_putt(), common::RATE, t0).unwrap();
    let primitive = Primitive::fit(&sampled.positions, &FitSettings::default()).unwrap().primitive;
    let demo = FittedDemo::new(primitive, sampled.dt, t0).unwrap();
    let param = MultiPhaseSettings::default().check(&demo).unwrap();
    let original = param.trajectory(&param.initial_mean()).unwrap();
    let target = Target::velocity_ratio(&original, sampled.dt, 0, 0.1, 2.0).unwrap();
    (param, target)
}

/// A typical sample of the first iteration (alphas spread out, the
/// amplitude up as in the optimized runs) with `T = steps`.
fn sample_theta(steps: usize) -> [f64; 10] {
    [3.7, 3.8, 5.6, 7.1, 3.2, 3.5, 4.7, 6.4, steps as f64, 1.3]
}

fn ideal_rollout(c: &mut Criterion) {
    let (param, target) = setup(500);
    let rollout = IdealRollout::new(param, target, 10.0).unwrap();
    let theta = sample_theta(500);
    rollout.evaluate(&theta);
    c.bench_function("ideal rollout (T=500, N=20, M=9, D=4)", |b| {
        b.iter(|| rollout.evaluate(black_box(&theta)))
    });
    let phases = phasemp_core::phase::PhaseCache::new(9, 1.0, 1 << 20);
    let alpha = [1.0, 3.7, 3.8, 5.6, 7.1, 3.2, 3.5, 4.7, 6.4];
    phases.phase(&alpha, 500).unwrap();
    c.bench_function("phase, cached basis (T=500, M=9)", |b| b.iter(|| phases.phase(black_box(&alpha), 500)));
    c.bench_function("phase, fresh basis (T=500, M=9)", |b| {
        b.iter(|| phasemp_core::phase::phase(black_box(&alpha), 500, 0.025, 1.0))
    });
}

fn resample_and_fit(c: &mut Criterion) {
    let demo = common::synthetic_putt();
    c.bench_function("compress 5959x4 to 500 + fit N=20", |b| {
        b.iter(|| {
            let s = compress(black_box(&demo), common::RATE, 500).unwrap();
            Primitive::fit(&s.positions, &FitSettings::default()).unwrap()
        })
    });
}

/// One ideal rollout and the path deviation of its trajectory from the
/// original, at `T = T0` from 500 to 32000 samples (the run's `resample`):
/// both should take about twice as long per doubling.
fn scaling_over_steps(c: &mut Criterion) {
    let mut group = c.benchmark_group("scaling over T");
    group.sample_size(20);
    for t0 in [500, 1000, 2000, 4000, 8000, 16000, 32000] {
        let (param, target) = setup(t0);
        let theta = sample_theta(t0);
        let original = param.trajectory(&param.initial_mean()).unwrap();
        let optimized = param.trajectory(&theta).unwrap();
        let rollout = IdealRollout::new(param, target, 10.0).unwrap();
        rollout.evaluate(&theta);
        group.bench_with_input(BenchmarkId::new("ideal rollout", t0), &theta, |b, theta| {
            b.iter(|| rollout.evaluate(black_box(theta)))
        });
        group.bench_with_input(BenchmarkId::new("path deviation", t0), &optimized, |b, optimized| {
            b.iter(|| phasemp_core::metrics::path_deviation(black_box(optimized), &original))
        });
    }
    group.finish();
}

criterion_group!(benches, ideal_rollout, resample_and_fit, scaling_over_steps);
criterion_main!(benches);
