//! Arbitrary bytes into the Meca500 simulator's control session (the sans-I/O `Session` the
//! server's TCP thread drives) never panic it and keep its memory bounded (docs/fuzzing.md).
//!
//! The input is a script of operations: bytes from the client in chunks of any size, time
//! passing (the robot model stepped, the feed polled), the client reading part or all of its
//! output or none of it, robot fault injections (motion error, e-stop, safe stop) and link ones
//! (stall, garbage). Asserted after every operation: the session's output never exceeds
//! `OUTPUT_CAP`, taking input never drops an answer (the `OUTPUT_RESERVE` is enough for any one
//! command), the motion queue never exceeds `QUEUE_CAPACITY`; every message the client reads
//! parses with the client's `MessageParser` unless garbage was injected.
#![no_main]

use std::sync::LazyLock;
use std::time::{Duration, Instant};

use endoctl::host::meca500_sim::{OUTPUT_CAP, QUEUE_CAPACITY, RobotModel, Session};
use endoctl::meca500::protocol::{MAX_FRAME, MessageParser};
use libfuzzer_sys::fuzz_target;

/// The session's clock starts here; only differences matter.
static EPOCH: LazyLock<Instant> = LazyLock::new(Instant::now);

/// Long time steps per input at most: each integrates up to 102 ms of motion in 1 ms
/// substeps; the rest of the steps are short, so that an input stays cheap. (The model's
/// [`MAX_STEP_S`](endoctl::host::meca500_sim::MAX_STEP_S) cap on one huge step is covered by its
/// unit tests: 10,000 substeps per input would cost the fuzzer more than everything else.)
const MAX_LONG_STEPS: u32 = 1;

fuzz_target!(|data: &[u8]| {
    let Some((&q0, mut rest)) = data.split_first() else {
        return;
    };
    let mut model = RobotModel::new([f64::from(q0 as i8); 6]);
    let mut now = *EPOCH;
    let mut s = Session::new(now, model.status(), false);
    let mut client = MessageParser::<MAX_FRAME>::new();
    let mut garbage = false;
    let mut long_steps = 0;
    while let Some((&op, tail)) = rest.split_first() {
        rest = tail;
        let arg = take(1, &mut rest).first().copied().unwrap_or(0);
        match op % 8 {
            // Client bytes: a chunk of up to 255 bytes, or (op 1) the rest of the input. What
            // the session does not take is offered again after the client read its output.
            0 | 1 => {
                let n = if op % 8 == 1 {
                    usize::MAX
                } else {
                    usize::from(arg)
                };
                let chunk = take(n, &mut rest);
                let mut left = chunk;
                let mut reads = 0;
                while !left.is_empty() && reads < 64 {
                    let dropped = s.dropped();
                    let k = s.receive(&mut model, left);
                    assert_eq!(s.dropped(), dropped, "an answer was dropped");
                    assert!(s.transmit().len() <= OUTPUT_CAP);
                    left = left.get(k..).unwrap_or_default();
                    if !left.is_empty() {
                        // The session pushed back: the client reads everything.
                        read(&mut s, &mut client, usize::MAX, garbage);
                        reads += 1;
                    }
                }
                assert!(
                    left.is_empty(),
                    "the session took nothing after a full read"
                );
            }
            // Time passes: 0–2.55 ms, or (once per input) up to 102 ms, then the feed.
            // (The model integrates in 1 ms substeps: short steps keep an input cheap.)
            2 | 3 => {
                let dt = if op % 8 == 3 && long_steps < MAX_LONG_STEPS {
                    long_steps += 1;
                    Duration::from_micros(u64::from(arg) * 400)
                } else {
                    Duration::from_micros(u64::from(arg) * 10)
                };
                now += dt;
                if s.stalled(now).is_none() {
                    model.step(dt.as_secs_f64(), &mut |o| s.event(o));
                    s.poll(&model, now);
                }
            }
            // The client reads part of its output (arg × 64 bytes), or all of it.
            4 => {
                let n = if arg == 255 {
                    usize::MAX
                } else {
                    usize::from(arg) * 64
                };
                read(&mut s, &mut client, n, garbage);
            }
            // Robot faults.
            5 => match arg % 4 {
                0 => model.inject_motion_error(&mut |o| s.event(o)),
                1 => model.inject_estop(&mut |o| s.event(o)),
                2 => model.inject_safe_stop(3078 + u16::from(arg % 12), &mut |o| s.event(o)),
                _ => model.connection_dropped(),
            },
            // Link faults.
            6 => {
                if arg & 1 == 0 {
                    s.garbage();
                    garbage = true;
                } else {
                    s.stall(now, Duration::from_millis(u64::from(arg)));
                }
            }
            // A poll without time passing.
            _ => s.poll(&model, now),
        }
        assert!(s.transmit().len() <= OUTPUT_CAP);
        assert!(model.pending_count() <= QUEUE_CAPACITY);
    }
    read(&mut s, &mut client, usize::MAX, garbage);
});

/// The first `n` bytes of `rest` (fewer at its end), taken off it.
fn take<'a>(n: usize, rest: &mut &'a [u8]) -> &'a [u8] {
    let (a, b) = rest.split_at(n.min(rest.len()));
    *rest = b;
    a
}

/// The client reads up to `n` bytes of the session's output; each message parses unless garbage
/// was injected.
fn read(s: &mut Session, client: &mut MessageParser<MAX_FRAME>, n: usize, garbage: bool) {
    let out = s.transmit();
    let n = n.min(out.len());
    client.push(&out[..n], |m| {
        if let Err(e) = m {
            assert!(
                garbage,
                "the session sent a message the client cannot parse: {e:?}"
            );
        }
    });
    s.sent(n);
}
