//! dev
use endoctl::sim::surgery::{Surgery, SurgeryConfig};
fn main() {
    let seed = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(1);
    let mut s = Surgery::new(SurgeryConfig::new(seed)).unwrap();
    let t0 = std::time::Instant::now();
    let sum = s.run(5.0, |p| eprintln!("{:7.1} {:?} {} tip {:.2} lat {:.2} tau {:.2}", p.t_s, p.state, p.file, p.tip_depth_mm, p.lateral_force_n, p.torque_z_nmm));
    let wall = t0.elapsed().as_secs_f64();
    for a in s.audit() { println!("{:8.3} {:?} -> {:?} {:?} file {}", a.t_s, a.from, a.to, a.reason, a.file); }
    println!("{sum:#?}\nrealtime {}", sum.sim_time_s / wall);
}
