use biorob_sim::*;
fn main() {
    let m = ArmModel::load_default().unwrap();
    let demo = demonstration(&DemoConfig::default()).unwrap();
    let t0 = std::time::Instant::now();
    let ex = track(&m, &demo, &TrackOptions::default()).unwrap();
    println!("took {:?} n {}", t0.elapsed(), ex.len());
    let mut se = [0.0; 4]; let mut mx = [0.0f64; 4];
    for i in 0..ex.len() { for j in 0..4 { let e = ex.link[i][j] - ex.desired[i][j]; se[j] += e*e; mx[j] = mx[j].max(e.abs()); } }
    println!("rms {:?}", se.map(|s| (s / ex.len() as f64).sqrt()));
    println!("max {:?}", mx);
    println!("status {:?}", ex.status);
    let cd = first_crossing(demo.positions(), 0, 0.1).unwrap();
    let ce = ex.crossing(0, 0.1).unwrap();
    println!("crossing desired {} exec {} vel_d {} vel_e {:?}", cd, ce, (demo.positions()[cd+1][0]-demo.positions()[cd][0])*480.0, ex.velocity(ce));
    let tmax = ex.torque.iter().fold([0.0f64;4], |a, t| std::array::from_fn(|j| a[j].max(t[j].abs())));
    println!("max torque {:?}", tmax);
    for k in (0..ex.len()).step_by(240) { println!("{:.2} d {:?} q {:?} tau {:?}", ex.time[k], ex.desired[k].map(|x| (x*1000.0).round()/1000.0), ex.link[k].map(|x| (x*1000.0).round()/1000.0), ex.torque[k].map(|x| (x*100.0).round()/100.0)); }
}
