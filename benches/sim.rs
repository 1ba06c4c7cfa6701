//! Cost of one closed-loop simulation tick (`endoctl::host::sim::surgery::Surgery::step`: plant,
//! sensors, `Controller::step`, contact and dentin removal) during Cleaning & Shaping.
//!
//! Run: `cargo bench --bench sim`. Group `sim`, `surgery_tick`: one plant + controller tick;
//! compare with `controller/step_f64` for the controller's share. The procedure's real-time
//! factor is 2 ms / `surgery_tick`.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing
)]

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use endoctl::host::sim::surgery::{Surgery, SurgeryConfig};
use endoctl::workflow::State;

fn bench(c: &mut Criterion) {
    let mut config = SurgeryConfig::new(1);
    config.max_time_s = 60.0;
    let mut sim = Surgery::new(config).unwrap();
    // Run into Cleaning & Shaping (about 2 s simulated).
    while sim.state() != State::CleaningShaping {
        sim.step();
    }
    let start = sim.clone();
    let mut group = c.benchmark_group("sim");
    group.bench_function("surgery_tick", |b| {
        let mut s = start.clone();
        let mut n = 0u32;
        b.iter(|| {
            // Restart every 5000 ticks (10 s) so that the file stays in Cleaning & Shaping (the
            // clone, once per 5000 ticks, is part of the measurement).
            if n == 5000 {
                s = start.clone();
                n = 0;
            }
            n += 1;
            s.step();
            black_box(s.state())
        });
    });
    group.finish();
    assert_eq!(start.state(), State::CleaningShaping);
}

criterion_group!(benches, bench);
criterion_main!(benches);
