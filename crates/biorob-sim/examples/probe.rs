use biorob_sim::*;
fn main() {
    let m = ArmModel::load_default().unwrap();
    let q = [0.0, 0.5, 0.6, 0.3];
    println!("g_true {:?}\ng_est {:?}", m.gravity_torque_true(&q), m.gravity_torque_estimate(&q));
    println!("I1 {}", m.link_inertia_about_joint(0, &q));
    let g = m.gravity_torque_true(&q);
    let theta: Joints = std::array::from_fn(|j| q[j] + g[j] / m.joints[j].stiffness);
    let mut arm = Arm::new(&m, &SolverSettings::default()).unwrap();
    arm.set_state(&ArmState::at_rest(q, theta));
    println!("state0 {:?}", arm.state());
    for j in 0..4 { arm.set_drive(j, MotorDrive::Locked); }
    let t0 = std::time::Instant::now();
    for _ in 0..1000 { arm.step(); }
    println!("locked 1s: {:?} ({:?}/step)", arm.state(), t0.elapsed() / 1000);
    arm.set_state(&ArmState::at_rest(q, theta));
    for j in 0..4 { arm.set_drive(j, MotorDrive::Off); }
    for i in 0..300 { arm.step(); if i % 100 == 99 { println!("off {:?}", arm.state().q); } }
}
