//! Writes the Rust side of the MuJoCo cross-check (tests/python) as CSV.
//!
//! ```text
//! cargo run -p biorob-sim --example crosscheck -- release OUT.csv [MODEL.xml [LINKS_EVERY]]
//! cargo run -p biorob-sim --example crosscheck -- track OUT.csv [MODEL.xml [LINKS_EVERY]]
//! ```
//!
//! `release`: the arm released from rest at a non-equilibrium pose with the
//! motors off, every physics step for 0.3 s (`time,q1..q4,theta1..theta4`).
//! `track`: the default demonstration tracked by the controller, at the
//! sensor rate (`time,qd1..qd4,q1..q4,theta1..theta4,tau1..tau4`).
//! `LINKS_EVERY`: physics steps per Rapier step of the links
//! (`SolverSettings::links_every`, default 2).

use std::fmt::Write as _;
use std::process::ExitCode;

use biorob_sim::{
    Arm, ArmModel, ArmState, DemoConfig, Joints, MotorDrive, NJ, SolverSettings, TrackOptions, demonstration,
    track,
};

/// Link and motor angles of the release experiment (joint 1's spring is
/// deflected by 0.1 rad, the pitch springs carry no load: not an equilibrium).
const RELEASE_Q: Joints = [0.2, 0.5, 0.6, 0.3];
const RELEASE_THETA: Joints = [0.1, 0.5, 0.6, 0.3];
const RELEASE_SECONDS: f64 = 0.3;

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.len() < 2 {
        eprintln!("usage: crosscheck release|track OUT.csv [MODEL.xml [LINKS_EVERY]]");
        return ExitCode::from(2);
    }
    let mut solver = SolverSettings::default();
    if let Some(n) = args.get(3) {
        match n.parse() {
            Ok(n) => solver.links_every = n,
            Err(_) => {
                eprintln!("LINKS_EVERY must be a whole number of physics steps, got {n:?}");
                return ExitCode::from(2);
            }
        }
    }
    let model = match args.get(2) {
        Some(p) => ArmModel::from_file(p),
        None => ArmModel::load_default(),
    };
    let result = model.and_then(|m| match args[0].as_str() {
        "release" => release(&m, &solver),
        "track" => track_demo(&m, &solver),
        other => Err(biorob_sim::SimError::InvalidInput(format!("unknown mode {other}"))),
    });
    match result.map(|csv| std::fs::write(&args[1], csv)) {
        Ok(Ok(())) => ExitCode::SUCCESS,
        Ok(Err(e)) => {
            eprintln!("cannot write {}: {e}", args[1]);
            ExitCode::FAILURE
        }
        Err(e) => {
            eprintln!("{e}");
            ExitCode::FAILURE
        }
    }
}

fn release(model: &ArmModel, solver: &SolverSettings) -> Result<String, biorob_sim::SimError> {
    let mut arm = Arm::new(model, solver)?;
    arm.set_state(&ArmState::at_rest(RELEASE_Q, RELEASE_THETA))?;
    for j in 0..NJ {
        arm.set_drive(j, MotorDrive::Off)?;
    }
    let mut csv = header(&["time", "q", "theta"]);
    let steps = (RELEASE_SECONDS / arm.timestep()).round() as usize;
    for _ in 0..=steps {
        let s = arm.state();
        row(&mut csv, arm.time(), &[&s.q, &s.theta]);
        arm.step();
    }
    Ok(csv)
}

fn track_demo(model: &ArmModel, solver: &SolverSettings) -> Result<String, biorob_sim::SimError> {
    let demo = demonstration(&DemoConfig::default())?;
    let ex = track(model, &demo, &TrackOptions { solver: solver.clone(), ..TrackOptions::default() })?;
    let mut csv = header(&["time", "qd", "q", "theta", "tau"]);
    for i in 0..ex.len() {
        let qd = demo.positions()[i];
        row(&mut csv, ex.time[i], &[&qd, &ex.link[i], &ex.motor[i], &ex.torque[i]]);
    }
    Ok(csv)
}

fn header(groups: &[&str]) -> String {
    let mut cols = vec![groups[0].to_string()];
    for g in &groups[1..] {
        cols.extend((1..=NJ).map(|j| format!("{g}{j}")));
    }
    cols.join(",") + "\n"
}

fn row(csv: &mut String, t: f64, groups: &[&Joints]) {
    write!(csv, "{t}").expect("string");
    for g in groups {
        for x in g.iter() {
            write!(csv, ",{x}").expect("string");
        }
    }
    csv.push('\n');
}
