//! The paper's PTM trajectory test (docs/system.md §4): 5000 s sampled every 10 ms, the anchor moving
//! at up to 2.5 mm/s through the 13 × 28 mm cylinder with ±10° roll/pitch, each solve warm-started
//! from the previous estimate. No failure is allowed; the f64 error must stay at or below 1e-9 mm.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing
)]

mod common;

use common::*;
use endoctl::Real;
use endoctl::ptm::{Geometry, Tracker, TrackerConfig};

struct Stats {
    samples: u64,
    max_mm: f64,
    max_deg: f64,
    max_speed: f64,
    iterations: u64,
    max_iterations: u32,
}

fn run<T: Real>(seconds: f64, seed: u64) -> Stats {
    let g64 = Geometry::<f64>::posterior();
    let g = Geometry::<T>::new(
        g64.anchors().map(|a| a.cast()),
        g64.bases().map(|b| b.cast()),
    )
    .unwrap();
    let mut walk = CylinderWalk::new(&g64, seed, 2.5);
    let mut tracker =
        Tracker::new(g, TrackerConfig::default(), cast_pose(&g64.nominal_pose())).unwrap();
    tracker
        .register(&g64.string_lengths(&g64.nominal_pose()).map(lit::<T>))
        .unwrap();
    let n = (seconds * 100.0).round() as u64;
    let mut s = Stats {
        samples: 0,
        max_mm: 0.0,
        max_deg: 0.0,
        max_speed: 0.0,
        iterations: 0,
        max_iterations: 0,
    };
    let mut prev = walk.pose(0.0);
    for k in 0..n {
        let truth = walk.pose(k as f64 * 0.01);
        let speed = (truth.translation.vector - prev.translation.vector).norm() / 0.01;
        s.max_speed = s.max_speed.max(speed);
        prev = truth;
        let l = g64.string_lengths(&truth).map(lit::<T>);
        let est = tracker
            .update(&l)
            .unwrap_or_else(|e| panic!("sample {k} (t = {} s): {e}", k as f64 * 0.01));
        let (dt, da) = pose_error(&est.pose, &truth);
        s.max_mm = s.max_mm.max(dt);
        s.max_deg = s.max_deg.max(da);
        s.iterations += u64::from(est.iterations);
        s.max_iterations = s.max_iterations.max(est.iterations);
        s.samples += 1;
    }
    s
}

#[test]
fn trajectory_5000_s_f64() {
    let s = run::<f64>(5000.0, 0x5EED_0001);
    println!(
        "f64: {} samples, max error {:.3e} mm / {:.3e} deg, max speed {:.3} mm/s, {:.3} iterations/sample (max {})",
        s.samples,
        s.max_mm,
        s.max_deg,
        s.max_speed,
        s.iterations as f64 / s.samples as f64,
        s.max_iterations
    );
    assert_eq!(s.samples, 500_000);
    assert!(
        s.max_speed <= 2.5 + 1e-9,
        "the generator broke its speed bound"
    );
    assert!(s.max_mm <= 1e-9, "max error {:e} mm", s.max_mm);
    assert!(s.max_deg <= 1e-8, "max error {:e} deg", s.max_deg);
}

#[test]
fn trajectory_500_s_f32() {
    let s = run::<f32>(500.0, 0x5EED_0002);
    println!(
        "f32: {} samples, max error {:.3e} mm / {:.3e} deg, {:.3} iterations/sample (max {})",
        s.samples,
        s.max_mm,
        s.max_deg,
        s.iterations as f64 / s.samples as f64,
        s.max_iterations
    );
    assert!(s.max_mm <= 1e-3, "max error {:e} mm", s.max_mm);
    assert!(s.max_deg <= 5e-3, "max error {:e} deg", s.max_deg);
}
