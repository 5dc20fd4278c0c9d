//! The paper's Sec. V-A on the synthetic putt under ideal tracking.

use crate::common::paper_setup;
use phasemp_core::prelude::*;
use std::ops::ControlFlow;

struct Run {
    comparison: Comparison,
    target: Target,
}

fn run<P: Parameterization + Clone>(param: P, variance: Vec<f64>, iterations: usize) -> Run {
    let dt = param.dt();
    let original = param.trajectory(&param.initial_mean()).unwrap();
    let target = Target::velocity_ratio(&original, dt, 0, 0.1, 2.0).unwrap();
    let settings = RwrSettings::new(param.initial_mean(), variance, 50, 1).with_bounds(param.bounds());
    let mut rwr = settings.check().unwrap();
    let rollout = IdealRollout::new(param.clone(), target.clone(), 10.0).unwrap();
    optimize(&mut rwr, &rollout, iterations, |_, _| ControlFlow::Continue(())).unwrap();
    let optimized = param.trajectory(&rwr.projected_mean()).unwrap();
    let comparison =
        compare(Timed { positions: &original, dt }, Timed { positions: &optimized, dt }, 0, 0.1, 1, 0.5)
            .unwrap();
    Run { comparison, target }
}

#[test]
fn multi_phase_reaches_twice_the_velocity_and_keeps_the_speed_elsewhere() {
    let s = paper_setup();
    let multi = MultiPhaseSettings::default().check(&s.demo).unwrap();
    let variance = phasemp_core::presets::SEC_V_A.variance(9);
    let multi = run(multi, variance, 100);
    let v = multi.comparison.optimized.crossing_velocity.as_ref().unwrap()[0];
    let goal = multi.target.velocity[0];
    assert!((v / goal - 1.0).abs() < 0.02, "joint 1 crosses at {v}, target {goal}");

    // The baseline that can only rescale time uniformly needs the whole
    // movement faster: the paper's point (Figs. 4-5).
    let uniform = UniformPhaseSettings::default().check(&s.demo).unwrap();
    let uniform = run(uniform, vec![1000.0], 100);
    let v = uniform.comparison.optimized.crossing_velocity.as_ref().unwrap()[0];
    assert!((v / goal - 1.0).abs() < 0.05, "uniform phase crosses at {v}");
    let far = |r: &Run| r.comparison.peak_speed_far_ratio[0];
    assert!(far(&multi) < far(&uniform), "far-speed ratios: multi {} uniform {}", far(&multi), far(&uniform));
}
