#[path = "../tests/core/common.rs"]
mod common;
use phasemp_core::prelude::*;

fn main() {
    let demo = common::synthetic_putt();
    let s = compress(&demo, common::RATE, 500).unwrap();
    let fit = Primitive::fit(&s.positions, &FitSettings::default()).unwrap();
    let param = MultiPhaseSettings::default().check(fit.primitive.clone(), s.dt, 500).unwrap();
    let original = param.trajectory(&param.initial_mean()).unwrap();
    let target = Target::velocity_ratio(&original, s.dt, 0, 0.1, 2.0).unwrap();
    let rollout = IdealRollout::new(param, target.clone(), 10.0).unwrap();
    let theta = vec![3.7, 3.8, 5.6, 7.1, 3.2, 3.5, 4.7, 6.4, 500.0, 1.3];
    let n = 20000;
    let t0 = std::time::Instant::now();
    let mut acc = 0.0;
    for _ in 0..n {
        acc += rollout.evaluate(&theta).reward;
    }
    println!("rollout {:?} per call ({acc})", t0.elapsed() / n);
    let cache = phasemp_core::phase::PhaseCache::new(9, 1.0, 1 << 22);
    let alpha = [vec![1.0], theta[..8].to_vec()].concat();
    let t0 = std::time::Instant::now();
    for _ in 0..n {
        let z = cache.phase(&alpha, 500).unwrap();
        acc += z[100];
    }
    println!("phase {:?} per call ({acc})", t0.elapsed() / n);
    println!("crossing index {:?}", rollout.evaluate(&theta).crossing.map(|c| c.index));
}
// debug
pub fn dbg_reach() {}
