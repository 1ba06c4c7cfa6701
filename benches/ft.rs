//! F/T decode cost per cycle, with the cheapest possible decode as the baseline in the same run.
//!
//! Run: `cargo bench --bench ft`. Each iteration decodes 64 images (the counter advancing), in
//! elements/s:
//! - `ft/baseline_le_scale_f64`: eight little-endian words and six multiplications, no checks;
//! - `ft/ati_decoder_f64` / `_f32`: `AtiDecoder::decode` (length, status, full scale, freshness,
//!   counts / CPF, N·m → N·mm) into an `FtSample`;
//! - `ft/netft_decoder_f64`: `NetFtDecoder::decode` on 36-byte big-endian records.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing
)]

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use endoctl::Instant;
use endoctl::ft::{
    AtiDecoder, AtiInputs, AtiScaling, AtiStatus, ForceUnit, NetFtDecoder, NetFtRecord, TorqueUnit,
};

const N: usize = 64;

fn images() -> Vec<[u8; 32]> {
    (0..N)
        .map(|i| {
            let k = i as i32;
            AtiInputs {
                counts: [k * 1_000, -k * 3_000, 400_000 + k, k, -k, 7 * k],
                status: AtiStatus::from_raw(0),
                sample_counter: i as u32,
            }
            .encode()
        })
        .collect()
}

fn scaling<T: endoctl::Real>() -> AtiScaling<T> {
    AtiScaling::new(
        1_000_000,
        1_000_000,
        ForceUnit::Newton,
        TorqueUnit::NewtonMetre,
    )
    .unwrap()
}

fn bench(c: &mut Criterion) {
    let imgs = images();
    let records: Vec<[u8; 36]> = (0..N)
        .map(|i| {
            NetFtRecord {
                rdt_sequence: i as u32,
                ft_sequence: i as u32,
                status: 0,
                counts: [i as i32; 6],
            }
            .encode()
        })
        .collect();
    // What is timed is right (checked once, outside the timing; `cargo bench -- --test` runs it).
    let mut check = AtiDecoder::<f64>::new(scaling());
    for (i, img) in imgs.iter().enumerate() {
        let w = check.decode(Instant::ZERO, img).valid_wrench().unwrap();
        assert!((w.force.z - (0.4 + i as f64 * 1e-6)).abs() < 1e-12);
    }
    let mut check = NetFtDecoder::<f64>::new(scaling());
    assert!(
        records
            .iter()
            .all(|r| check.decode(Instant::ZERO, r).is_valid())
    );
    let mut g = c.benchmark_group("ft");
    g.throughput(Throughput::Elements(N as u64));
    g.bench_function("baseline_le_scale_f64", |b| {
        b.iter(|| {
            let mut acc = 0.0f64;
            for img in black_box(&imgs) {
                let mut w = [0u32; 8];
                for (x, c) in w.iter_mut().zip(img.chunks_exact(4)) {
                    *x = u32::from_le_bytes(c.try_into().unwrap());
                }
                for x in &w[..6] {
                    acc += f64::from(*x as i32) * 1e-6;
                }
                acc += f64::from(w[7]);
            }
            acc
        })
    });
    let mut counter = 0u64;
    g.bench_function("ati_decoder_f64", |b| {
        let mut dec = AtiDecoder::<f64>::new(scaling())
            .with_max_counts([i32::MAX; 6])
            .unwrap();
        b.iter(|| {
            let mut valid = 0;
            for img in black_box(&imgs) {
                counter += 1;
                valid += usize::from(dec.decode(Instant::from_micros(counter), img).is_valid());
            }
            dec.reset();
            valid
        })
    });
    g.bench_function("ati_decoder_f32", |b| {
        let mut dec = AtiDecoder::<f32>::new(scaling())
            .with_max_counts([i32::MAX; 6])
            .unwrap();
        b.iter(|| {
            let mut valid = 0;
            for img in black_box(&imgs) {
                valid += usize::from(dec.decode(Instant::ZERO, img).is_valid());
            }
            dec.reset();
            valid
        })
    });
    g.bench_function("netft_decoder_f64", |b| {
        let mut dec = NetFtDecoder::<f64>::new(scaling());
        b.iter(|| {
            let mut valid = 0;
            for rec in black_box(&records) {
                valid += usize::from(dec.decode(Instant::ZERO, rec).is_valid());
            }
            valid
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
