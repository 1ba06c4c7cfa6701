//! Meca500 kinematics cost per call, with a naive implementation as the baseline in the same run.
//!
//! Run: `cargo bench --bench meca500_kinematics`. Groups:
//! - `meca500/jacobian_f64`, `meca500/jacobian_f32`: the analytic geometric Jacobian.
//! - `meca500/jacobian_solve_f64`, `meca500/jacobian_solve_f32`: the Jacobian plus the LU solve of
//!   J q̇ = ξ (the core of Eq. 1).
//! - `meca500/twist_mapper_f64`, `meca500/twist_mapper_f32`: the full per-tick call
//!   `TwistMapper::joint_velocities` (input checks, file → flange twist with the TCP offset term,
//!   Jacobian, LU, singularity measure, solve, speed scaling).
//! - `meca500/baseline_fd_inverse_f64`: the naive way: a forward-difference Jacobian (7 calls of
//!   `flange_pose`, angular rows from the quaternion increment) and an explicit `try_inverse`.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing
)]

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use endoctl::Real;
use endoctl::meca500::{TwistMapper, TwistMapperConfig, flange_pose, jacobian};
use endoctl::nalgebra::{self, Isometry3, Matrix6, Translation3, UnitQuaternion, Vector6};

fn lit<T: Real>(x: f64) -> T {
    nalgebra::convert(x)
}

/// 64 working configurations (rad), away from singularities, and 64 file twists.
fn samples<T: Real>() -> (Vec<[T; 6]>, Vec<Vector6<T>>) {
    let qs = (0..64)
        .map(|i| {
            let a = i as f64 * 0.1;
            [
                0.3 * a.sin(),
                0.3 + 0.1 * a.cos(),
                -0.5 + 0.1 * a.sin(),
                0.4 * a.cos(),
                0.9 + 0.2 * a.sin(),
                a,
            ]
            .map(lit)
        })
        .collect();
    let tws = (0..64)
        .map(|i| {
            let a = i as f64 * 0.1;
            Vector6::new(a.sin(), a.cos(), 0.5, 0.01 * a.cos(), 0.0, 0.02).map(lit)
        })
        .collect();
    (qs, tws)
}

fn tcp<T: Real>() -> Isometry3<T> {
    Isometry3::from_parts(
        Translation3::new(lit(8.0), lit(-15.0), lit(78.0)),
        UnitQuaternion::from_euler_angles(lit(0.4), lit(-0.3), lit(1.2)),
    )
}

fn bench_jacobian<T: Real>(c: &mut Criterion, name: &str) {
    let (qs, _) = samples::<T>();
    let mut k = 0usize;
    c.bench_function(name, |b| {
        b.iter(|| {
            k = (k + 1) & 63; // a mask, not a division, in the timed loop
            black_box(jacobian(black_box(&qs[k])))
        })
    });
}

fn bench_solve<T: Real>(c: &mut Criterion, name: &str) {
    let (qs, tws) = samples::<T>();
    let mut k = 0usize;
    c.bench_function(name, |b| {
        b.iter(|| {
            k = (k + 1) & 63;
            let j = jacobian(black_box(&qs[k]));
            black_box(j.lu().solve(black_box(&tws[k])))
        })
    });
}

fn bench_mapper<T: Real>(c: &mut Criterion, name: &str) {
    let (qs, tws) = samples::<T>();
    let m = TwistMapper::new(&TwistMapperConfig::new(tcp::<T>())).unwrap();
    assert!(
        qs.iter()
            .zip(&tws)
            .all(|(q, t)| m.joint_velocities(q, t).is_ok())
    );
    let mut k = 0usize;
    c.bench_function(name, |b| {
        b.iter(|| {
            k = (k + 1) & 63;
            black_box(m.joint_velocities(black_box(&qs[k]), black_box(&tws[k])))
        })
    });
}

fn fd_jacobian(q: &[f64; 6]) -> Matrix6<f64> {
    let h = 1e-7;
    let p0 = flange_pose(q);
    let mut j = Matrix6::zeros();
    for i in 0..6 {
        let mut qp = *q;
        qp[i] += h;
        let p = flange_pose(&qp);
        let v = (p.translation.vector - p0.translation.vector) / h;
        let w = (p.rotation * p0.rotation.inverse()).scaled_axis() / h;
        for r in 0..3 {
            j[(r, i)] = v[r];
            j[(r + 3, i)] = w[r];
        }
    }
    j
}

fn baseline(c: &mut Criterion) {
    let (qs, tws) = samples::<f64>();
    let mut k = 0usize;
    c.bench_function("meca500/baseline_fd_inverse_f64", |b| {
        b.iter(|| {
            k = (k + 1) & 63;
            let j = fd_jacobian(black_box(&qs[k]));
            black_box(j.try_inverse().map(|inv| inv * black_box(&tws[k])))
        })
    });
}

fn benches(c: &mut Criterion) {
    bench_jacobian::<f64>(c, "meca500/jacobian_f64");
    bench_jacobian::<f32>(c, "meca500/jacobian_f32");
    bench_solve::<f64>(c, "meca500/jacobian_solve_f64");
    bench_solve::<f32>(c, "meca500/jacobian_solve_f32");
    bench_mapper::<f64>(c, "meca500/twist_mapper_f64");
    bench_mapper::<f32>(c, "meca500/twist_mapper_f32");
    baseline(c);
}

criterion_group!(meca500_kinematics, benches);
criterion_main!(meca500_kinematics);
