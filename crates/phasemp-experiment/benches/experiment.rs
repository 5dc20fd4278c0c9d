//! Benchmarks of the pipeline on the shipped experiments, built as the
//! command builds them (`Setup::new`):
//! - `arm_rollout`: one early-stopped Sec. V-B arm rollout of `mu_0`
//!   (trajectory, decompression, tracking stopped 4 samples after the
//!   crossing, crossing and reward) from `experiments/v_b_double.toml`, the
//!   unit of work of a Sec. V-B run; physics and tracking alone are benched
//!   in biorob-sim (`cargo bench -p biorob-sim --bench rollout`);
//! - the whole Sec. V-A multi-phase optimization (100 x 50 ideal rollouts)
//!   on one thread from `experiments/v_a_multi_phase.toml`, without files;
//! - writing the shipped recording's MCAP (`data/original_trajectory.mcap`:
//!   5959 samples of link angles on `/joint_states`, motor angles and
//!   torques on `/motor_states`) to a file, atomically, not fsynced.
//!
//! `cargo bench -p phasemp-experiment --bench experiment`

use criterion::{Criterion, criterion_group, criterion_main};
use phasemp_core::driver::Executor;
use phasemp_core::prelude::*;
use phasemp_experiment::atomic::Durability;
use phasemp_experiment::config::LoadedConfig;
use phasemp_experiment::experiment::Setup;
use phasemp_experiment::mcap_io::{self, JointState, Topic};
use std::hint::black_box;
use std::path::Path;

fn shipped(name: &str) -> Setup {
    let config = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../experiments").join(name);
    Setup::new(LoadedConfig::read(&config).expect("the shipped config reads")).expect("setup")
}

fn arm_rollout(c: &mut Criterion) {
    let setup = shipped("v_b_double.toml");
    let mu0 = setup.param().initial_mean();
    assert_eq!(setup.evaluate(&mu0).status, Status::Crossed);
    let mut g = c.benchmark_group("arm_rollout");
    g.sample_size(10);
    g.bench_function("v_b_double_evaluate_mu0", |b| b.iter(|| setup.evaluate(black_box(&mu0))));
    g.finish();
}

fn sec_va_optimization(c: &mut Criterion) {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let mut g = c.benchmark_group("sec V-A");
    g.sample_size(10);
    g.bench_function("multi-phase 100 x 50, one thread", |b| {
        b.iter(|| {
            // A fresh setup each time, so the phase-basis cache starts empty.
            let setup = shipped("v_a_multi_phase.toml");
            let mut rwr = setup.optimizer(None).unwrap();
            pool.install(|| Executor::new(&setup).run(&mut rwr, 100).unwrap());
            rwr.projected_mean()
        })
    });
    g.finish();
}

fn mcap_write(c: &mut Criterion) {
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/original_trajectory.mcap");
    let [link, motor] = ["/joint_states", "/motor_states"].map(|t| mcap_io::read(&data, t).expect("shipped"));
    let bytes = std::fs::read(&data).unwrap();
    let torques: Vec<f64> = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| m.unwrap())
        .filter(|m| m.channel.topic == "/motor_states")
        .flat_map(|m| JointState::decode(&m.data).unwrap().effort)
        .collect();
    let torque = nalgebra::DMatrix::from_row_slice(motor.len(), motor.names.len(), &torques);
    let topics = [
        Topic { name: "/joint_states", trajectory: &link, effort: None },
        Topic { name: "/motor_states", trajectory: &motor, effort: Some(&torque) },
    ];
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("original_trajectory.mcap");
    let mut g = c.benchmark_group("mcap write");
    g.bench_function("original_trajectory.mcap", |b| {
        b.iter(|| mcap_io::write_topics_and_points(&path, &topics, &[], Durability::Unsynced).unwrap())
    });
    g.finish();
}

criterion_group!(benches, arm_rollout, sec_va_optimization, mcap_write);
criterion_main!(benches);
