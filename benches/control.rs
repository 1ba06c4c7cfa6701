//! Control-law cost per tick, with a plain scalar implementation of the same filters as the
//! baseline in the same run.
//!
//! Run: `cargo bench --bench control`. Groups:
//! - `control/filters_f64`, `control/filters_f32`: one 6-axis admittance step, the file
//!   deflection estimate and compensator, and one PD step (what the 100 Hz and 500 Hz loops do).
//! - `control/baseline_scalar_f64`: the same three recursions written as plain loops over `[f64; 6]`
//!   (no nalgebra, no validation), the floor for this arithmetic.
//! - `control/hybrid_tick_f64`, `control/hybrid_tick_f32`: `Hybrid::step` (variant c) at 500 Hz
//!   with the force loop every 5th tick, one tick per call (the PTM solve is not included).
//! - `control/hybrid_force_tick_f64`: every tick runs the force loop (force_hz = tick_hz): the
//!   worst tick.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing
)]

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use endoctl::Real;
use endoctl::control::{
    Admittance, AdmittanceConfig, Hybrid, HybridConfig, HybridInput, Pd, PdConfig, Variant,
};
use endoctl::deflection::FileModel;
use endoctl::ft::Wrench;
use endoctl::nalgebra::{self, Isometry3, UnitQuaternion, Vector3};

fn lit<T: Real>(x: f64) -> T {
    nalgebra::convert(x)
}

fn wrenches<T: Real>() -> Vec<Wrench<T>> {
    (0..64)
        .map(|i| {
            let a = i as f64 * 0.1;
            let f = Vector3::new(lit(0.3 * a.sin()), lit(0.2 * a.cos()), lit(-0.4));
            let l: T = lit(8.0);
            Wrench::new(
                f,
                Vector3::new(T::zero(), T::zero(), l).cross(&f)
                    + Vector3::new(T::zero(), T::zero(), lit(2.0)),
            )
        })
        .collect()
}

fn filters<T: Real>(c: &mut Criterion, name: &str) {
    let mut adm = Admittance::new(&AdmittanceConfig::<T>::table_ii(), lit(100.0)).unwrap();
    let mut pd = Pd::new(&PdConfig::<T>::table_ii(), lit(500.0)).unwrap();
    let file = FileModel::<T>::protaper_s1();
    let k_f: T = lit(2.0);
    let ws = wrenches::<T>();
    let mut k = 0usize;
    c.bench_function(name, |b| {
        b.iter(|| {
            k = (k + 1) & 63; // 64 samples: a mask, not a division, in the timed loop
            let w = black_box(&ws[k]);
            let mut v = adm.step(&(-w.to_vector())).unwrap();
            if let Some(d) = file.estimate(w) {
                v[0] += k_f * d.delta_mm.x;
                v[1] += k_f * d.delta_mm.y;
            }
            black_box(pd.step(&(v * lit::<T>(0.01))).unwrap())
        })
    });
}

fn baseline(c: &mut Criterion) {
    // The same recursions with the coefficients precomputed, on plain arrays.
    let p = AdmittanceConfig::<f64>::table_ii();
    let dt = 0.01;
    let mut alpha = [0.0; 6];
    let mut beta = [0.0; 6];
    for i in 0..6 {
        let tm = 2.0 * p.m[i] / dt;
        alpha[i] = (tm - p.b[i]) / (tm + p.b[i]);
        beta[i] = -p.k[i] / (tm + p.b[i]);
    }
    let kp = [5.0, 5.0, 5.0, 1.5, 1.5, 1.5];
    let kd = [0.0015, 0.0015, 0.0015, 0.0005, 0.0005, 0.0005];
    let gamma = (-2.0 * std::f64::consts::PI * 50.0 / 500.0f64).exp();
    let (mut xp, mut yp, mut ep, mut de) = ([0.0f64; 6], [0.0f64; 6], [0.0f64; 6], [0.0f64; 6]);
    let ws = wrenches::<f64>();
    let mut k = 0usize;
    c.bench_function("control/baseline_scalar_f64", |b| {
        b.iter(|| {
            k = (k + 1) & 63; // 64 samples: a mask, not a division, in the timed loop
            let w = black_box(&ws[k]);
            let x = [
                -w.force.x,
                -w.force.y,
                -w.force.z,
                -w.torque.x,
                -w.torque.y,
                -w.torque.z,
            ];
            let mut u = [0.0; 6];
            for i in 0..6 {
                let y = (alpha[i] * yp[i] + beta[i] * (x[i] + xp[i])).clamp(-10.0, 10.0);
                xp[i] = x[i];
                yp[i] = y;
                let e = y * 0.01;
                de[i] = gamma * de[i] + (1.0 - gamma) * (e - ep[i]) * 500.0;
                ep[i] = e;
                u[i] = (kp[i] * e + kd[i] * de[i]).clamp(-10.0, 10.0);
            }
            black_box(u)
        })
    });
}

fn hybrid<T: Real>(c: &mut Criterion, name: &str, every_tick: bool) {
    let mut params = HybridConfig::<T>::table_ii(Variant::Hybrid);
    if every_tick {
        params.force_hz = params.tick_hz;
    }
    let mut h = Hybrid::new(params).unwrap();
    let file = FileModel::<T>::protaper_s1();
    let p_d: Isometry3<T> = Isometry3::translation(lit(-10.0), T::zero(), T::zero());
    let poses: Vec<Isometry3<T>> = (0..64)
        .map(|i| {
            let a = i as f64 * 0.05;
            Isometry3::from_parts(
                (p_d.translation.vector
                    + Vector3::new(lit(0.1 * a.sin()), lit(0.05 * a.cos()), T::zero()))
                .into(),
                UnitQuaternion::from_euler_angles(lit(0.001 * a), T::zero(), T::zero()),
            )
        })
        .collect();
    let ws = wrenches::<T>();
    let desired = Wrench::new(
        Vector3::new(T::zero(), T::zero(), lit(-0.4)),
        Vector3::zeros(),
    );
    let mut k = 0usize;
    c.bench_function(name, |b| {
        b.iter(|| {
            k = (k + 1) & 63;
            let input = HybridInput {
                pose: Some(&poses[k]),
                registered: Some(&p_d),
                wrench: &ws[k],
                desired: &desired,
                file: &file,
                feedforward: None,
            };
            black_box(h.step(black_box(&input)).unwrap())
        })
    });
}

fn benches(c: &mut Criterion) {
    filters::<f64>(c, "control/filters_f64");
    filters::<f32>(c, "control/filters_f32");
    baseline(c);
    hybrid::<f64>(c, "control/hybrid_tick_f64", false);
    hybrid::<f32>(c, "control/hybrid_tick_f32", false);
    hybrid::<f64>(c, "control/hybrid_force_tick_f64", true);
}

criterion_group!(control, benches);
criterion_main!(control);
