use biorob_sim::*;
fn report(m: &ArmModel, ex: &Executed) {
    let mut mn = [f64::MAX; 4]; let mut mx = [f64::MIN; 4]; let mut tm = [0.0f64;4]; let mut th = [(f64::MAX, f64::MIN);4];
    for i in 0..ex.len() { for j in 0..4 { mn[j] = mn[j].min(ex.link[i][j]); mx[j] = mx[j].max(ex.link[i][j]); tm[j] = tm[j].max(ex.torque[i][j].abs()); th[j].0 = th[j].0.min(ex.motor[i][j]); th[j].1 = th[j].1.max(ex.motor[i][j]); } }
    println!("q min {:?}\nq max {:?}\ntheta {:?}\ntau max {:?}\nstatus {:?} flagged {}", mn, mx, th, tm, ex.status, ex.status.flagged());
    let _ = m;
}
fn main() {
    let m = ArmModel::load_default().unwrap();
    let addr = [0.0, 0.5, 0.6, 0.3];
    let mut pos = vec![addr; 240];
    pos.extend(vec![[2.0, 2.5, 2.6, 2.3]; 960]);
    let d = DesiredTrajectory::new(480.0, pos).unwrap();
    let ex = track(&m, &d, &TrackOptions::default()).unwrap();
    report(&m, &ex);
    let mut pos = vec![addr; 240];
    pos.extend(vec![[-2.0, -1.5, -1.4, -1.7]; 960]);
    let d = DesiredTrajectory::new(480.0, pos).unwrap();
    let ex = track(&m, &d, &TrackOptions::default()).unwrap();
    report(&m, &ex);
    let demo = demonstration(&DemoConfig::default()).unwrap();
    let fast = DesiredTrajectory::new(48000.0, demo.positions().to_vec()).unwrap();
    let ex = track(&m, &fast, &TrackOptions { extra_time: 1.0, ..Default::default() }).unwrap();
    report(&m, &ex);
}
