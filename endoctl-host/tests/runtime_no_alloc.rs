//! The tick path allocates nothing: the loop's pieces run, after construction, under a counting
//! global allocator.
//!
//! The counter is `allocation_counter`, which installs a global allocator wrapping the system one
//! and counts per thread, so the test harness's own threads cannot disturb the figures. A
//! hand-written `unsafe impl GlobalAlloc` would need `unsafe`, which the crate's lint table
//! forbids for every target (a `forbid` cannot be lifted by an `allow` in this file).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use endoctl::time::{Duration, Instant};
use endoctl_host::runtime::queue::bounded;
use endoctl_host::runtime::{
    Clock, FakeClock, Lateness, LoopControl, MonotonicClock, Periodic, Until, run_loop,
};

/// (allocations, bytes) made on this thread by `f`.
fn counted(f: impl FnOnce()) -> (u64, u64) {
    let info = allocation_counter::measure(f);
    (info.count_total, info.bytes_total)
}

#[test]
fn the_counter_sees_an_allocation() {
    // The instrument works: without this the zeros below would prove nothing.
    let (n, bytes) = counted(|| drop(std::hint::black_box(vec![0_u8; 100])));
    assert_eq!((n, bytes), (1, 100));
}

#[test]
fn schedule_statistics_and_queue_allocate_nothing_per_tick() {
    let clock = FakeClock::new(Instant::ZERO);
    clock.set_wake_latency(Duration::from_micros(25));
    let mut schedule = Periodic::new(Instant::ZERO, Duration::from_micros(2_000)).unwrap();
    let mut stats = Lateness::new();
    let (mut tx, mut rx) = bounded::<[f64; 8]>(16).unwrap();
    let mut sent = 0_u64;
    let (n, bytes) = counted(|| {
        for k in 0..10_000_u64 {
            let timing = schedule.wait_next(&clock);
            stats.record(&timing);
            if tx.try_push([k as f64; 8]).is_ok() {
                sent += 1;
            }
            if k % 1_000 == 999 {
                clock.advance(Duration::from_micros(4_500)); // an overrun now and then
            }
            if k % 50 == 0 {
                rx.drain(|_| {});
            }
        }
        let _ = std::hint::black_box(stats.report());
    });
    assert_eq!((n, bytes), (0, 0));
    assert_eq!(stats.ticks(), 10_000);
    assert_eq!(stats.overruns(), 9);
    assert!(tx.dropped() > 0 && sent > 0);
}

#[test]
fn the_runner_allocates_nothing() {
    let clock = FakeClock::new(Instant::ZERO);
    let work = clock.clone();
    let (mut tx, _rx) = bounded::<u64>(8).unwrap();
    let mut report = None;
    let (n, bytes) = counted(|| {
        report = Some(
            run_loop(
                &clock,
                Duration::from_micros(2_000),
                Until::ticks(5_000),
                |t| {
                    work.advance(Duration::from_micros(if t.index % 700 == 0 {
                        3_000
                    } else {
                        200
                    }));
                    let _ = tx.try_push(t.index);
                    LoopControl::Continue
                },
            )
            .unwrap(),
        );
    });
    assert_eq!((n, bytes), (0, 0));
    let report = report.unwrap();
    assert_eq!(report.ticks, 5_000);
    assert!(report.overruns > 0);
}

#[test]
fn the_monotonic_clock_allocates_nothing() {
    let clock = MonotonicClock::new();
    let (n, bytes) = counted(|| {
        for _ in 0..20 {
            let deadline = clock.now().saturating_add(Duration::from_micros(300));
            clock.sleep_until(deadline);
        }
    });
    assert_eq!((n, bytes), (0, 0));
}
