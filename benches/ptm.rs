//! PTM forward-kinematics cost per sample, with the paper's Algorithm 1 as the baseline in the
//! same run.
//!
//! The motion is a closed loop sampled at 100 Hz (so cycling through it never jumps): the anchor
//! circles the nominal pose with radius 6.5 mm at 2.4 mm/s while rolling and pitching ±5°.
//!
//! Run: `cargo bench --bench ptm`. Groups:
//! - `ptm_warm/tracker_f64`, `ptm_warm/tracker_f32`: `Tracker::update`, one sample per call.
//! - `ptm_warm/tracker_f64_no_predictor`: the same without the constant-velocity predictor.
//! - `ptm_warm/algorithm1_f64`: Algorithm 1 (finite-difference Jacobian over x, y, z, roll, pitch,
//!   yaw, fresh LU each iteration), warm-started from its own previous solution.
//! - `ptm_cold/tracker_f64_20mm`: a fresh tracker per call, guess 20 mm from the truth.
//! - `ptm_cold/algorithm1_f64_20mm`: Algorithm 1 from the same guesses.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing
)]

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use endoctl::Real;
use endoctl::nalgebra::{self, Isometry3, Translation3, UnitQuaternion, Vector3};
use endoctl::ptm::{Geometry, Tracker, TrackerConfig, algorithm1};

const N: usize = 1700;

fn loop_poses() -> Vec<Isometry3<f64>> {
    let g = Geometry::<f64>::posterior();
    let n = g.nominal_pose();
    (0..N)
        .map(|k| {
            let a = 2.0 * std::f64::consts::PI * k as f64 / N as f64;
            let t = n.translation.vector + Vector3::new(0.0, 6.5 * a.cos(), 6.5 * a.sin());
            let r = UnitQuaternion::from_euler_angles(
                5f64.to_radians() * a.sin(),
                5f64.to_radians() * a.cos(),
                0.0,
            );
            Isometry3::from_parts(Translation3::from(t), r * n.rotation)
        })
        .collect()
}

fn geometry<T: Real>() -> Geometry<T> {
    let g = Geometry::<f64>::posterior();
    Geometry::new(g.anchors().map(|a| a.cast()), g.bases().map(|b| b.cast())).unwrap()
}

fn warm_tracker<T: Real>(c: &mut Criterion, name: &str, predict: bool) {
    let g = geometry::<T>();
    let poses = loop_poses();
    let lengths: Vec<[T; 6]> = poses
        .iter()
        .map(|p| g.string_lengths(&nalgebra::convert::<_, Isometry3<T>>(*p)))
        .collect();
    let mut cfg = TrackerConfig::default();
    cfg.predict = predict;
    let mut tracker = Tracker::new(g, cfg, nalgebra::convert(poses[0])).unwrap();
    // One lap to warm the tracker and its linearization.
    for l in &lengths {
        tracker.update(l).unwrap();
    }
    let mut k = 0usize;
    c.bench_function(name, |b| {
        b.iter(|| {
            k = (k + 1) % N;
            black_box(tracker.update(black_box(&lengths[k])).unwrap())
        })
    });
}

fn warm(c: &mut Criterion) {
    warm_tracker::<f64>(c, "ptm_warm/tracker_f64", true);
    warm_tracker::<f32>(c, "ptm_warm/tracker_f32", true);
    warm_tracker::<f64>(c, "ptm_warm/tracker_f64_no_predictor", false);

    let g = geometry::<f64>();
    let poses = loop_poses();
    let lengths: Vec<[f64; 6]> = poses.iter().map(|p| g.string_lengths(p)).collect();
    let mut prev = poses[0];
    for l in &lengths {
        prev = algorithm1::solve(&g, l, &prev, 1e-10, 50).unwrap().pose;
    }
    let mut k = 0usize;
    c.bench_function("ptm_warm/algorithm1_f64", |b| {
        b.iter(|| {
            k = (k + 1) % N;
            let s = algorithm1::solve(&g, black_box(&lengths[k]), &prev, 1e-10, 50).unwrap();
            prev = s.pose;
            black_box(s)
        })
    });
}

fn cold(c: &mut Criterion) {
    let g = geometry::<f64>();
    let poses = loop_poses();
    // Guesses 20 mm from the truth in a fixed set of directions, with the nominal orientation.
    let cases: Vec<([f64; 6], Isometry3<f64>)> = poses
        .iter()
        .step_by(17)
        .enumerate()
        .map(|(i, p)| {
            let a = i as f64 * 2.399_963; // golden angle: spread the directions
            let z = 1.0 - 2.0 * ((i as f64 + 0.5) / 100.0);
            let r = (1.0 - z * z).sqrt();
            let d = Vector3::new(r * a.cos(), r * a.sin(), z) * 20.0;
            let guess = Isometry3::from_parts(
                Translation3::from(p.translation.vector + d),
                g.nominal_pose().rotation,
            );
            (g.string_lengths(p), guess)
        })
        .collect();
    let mut k = 0usize;
    c.bench_function("ptm_cold/tracker_f64_20mm", |b| {
        b.iter(|| {
            k = (k + 1) % cases.len();
            let (l, guess) = &cases[k];
            let mut t = Tracker::new(g, TrackerConfig::default(), *guess).unwrap();
            black_box(t.update(black_box(l)).unwrap())
        })
    });
    let mut k = 0usize;
    c.bench_function("ptm_cold/algorithm1_f64_20mm", |b| {
        b.iter(|| {
            k = (k + 1) % cases.len();
            let (l, guess) = &cases[k];
            black_box(algorithm1::solve(&g, black_box(l), guess, 1e-10, 50))
        })
    });
}

criterion_group!(benches, warm, cold);
criterion_main!(benches);
