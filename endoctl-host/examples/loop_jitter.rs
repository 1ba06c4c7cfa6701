//! The loop's timing on this machine: runs `run_loop` with the monotonic clock and an empty (or
//! busy-waiting) tick body on a thread of its own and prints the lateness report as JSON.
//!
//! ```text
//! cargo run --release -p endoctl-host --example loop_jitter -- --ticks 5000 --period-us 2000
//! cargo run --release -p endoctl-host --example loop_jitter -- --spin-us 0      # sleep only
//! cargo run --release -p endoctl-host --example loop_jitter -- --rt 80          # SCHED_FIFO + mlockall
//! ```
//! The numbers belong in `docs/realtime.md`, never in a test.

use clap::Parser;
use endoctl::time::Duration;
use endoctl_host::runtime::rt::{RtPriority, request_realtime};
use endoctl_host::runtime::{Clock, LoopControl, MonotonicClock, Until, run_loop};

/// Measure the control loop's lateness with the monotonic clock.
#[derive(Parser, Debug)]
struct Args {
    /// Ticks to run.
    #[arg(long, default_value_t = 5_000)]
    ticks: u64,
    /// Loop period (µs).
    #[arg(long, default_value_t = 2_000)]
    period_us: u64,
    /// Busy-wait window before each deadline (µs); default: the clock's default.
    #[arg(long)]
    spin_us: Option<u64>,
    /// Busy work in the tick body (µs), to see overruns.
    #[arg(long, default_value_t = 0)]
    body_us: u64,
    /// Ask for SCHED_FIFO at this priority (1..=99) and locked memory first.
    #[arg(long)]
    rt: Option<u8>,
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args = Args::parse();
    let priority = args.rt.map(RtPriority::new).transpose()?;
    let spin = args
        .spin_us
        .map_or(MonotonicClock::DEFAULT_SPIN, Duration::from_micros);
    let period = Duration::from_micros(args.period_us);
    let ticks = args.ticks;
    let body = Duration::from_micros(args.body_us);

    let control = std::thread::Builder::new()
        .name("control".into())
        .spawn(move || {
            let realtime = priority.map(request_realtime);
            let clock = MonotonicClock::with_spin(spin);
            let report = run_loop(&clock, period, Until::ticks(ticks), |t| {
                let end = t.woke_at.saturating_add(body);
                while clock.now() < end {
                    std::hint::spin_loop();
                }
                LoopControl::Continue
            });
            (realtime, report)
        })?;
    let (realtime, report) = control.join().map_err(|_| "the control thread panicked")?;
    let report = report?;
    let realtime = realtime.map(|r| {
        serde_json::json!({
            "priority": r.priority.get(),
            "scheduling": r.scheduling.is_granted(),
            "memory_lock": r.memory_lock.is_granted(),
            "message": r.to_string(),
        })
    });
    let out = serde_json::json!({
        "period_us": args.period_us,
        "spin_us": spin.as_micros(),
        "body_us": args.body_us,
        "realtime": realtime,
        "lateness": report,
    });
    println!("{}", serde_json::to_string_pretty(&out)?);
    Ok(())
}
