//! Meca500 text codec throughput, with the cheapest possible framing as the baseline in the same
//! run.
//!
//! Run: `cargo bench --bench meca500_protocol`. Groups:
//! - `meca500_protocol/parse_feed`: a realistic control-port feed (400 cycles of `[2200]`,
//!   `[2201]`, `[2210]`, `[2211]`, `[2230]` with varied values, about 135 KiB), in bytes/s:
//!   - `baseline_split_nul`: `split` at NUL summing frame lengths (no buffering, no parsing),
//!     the floor;
//!   - `frame_buffer_1460`: `FrameBuffer` framing only, fed in 1460-byte TCP segments;
//!   - `message_parser_1460`: `MessageParser` (framing + decoding), 1460-byte segments;
//!   - `message_parser_whole`: `MessageParser`, the whole feed in one push.
//! - `meca500_protocol/encode`: 64 encodings per iteration, reported in elements/s:
//!   - `baseline_core_fmt_move_joints_vel`: `core::fmt` `{:.6}` into a stack buffer (no
//!     trimming, no validation);
//!   - `command_move_joints_vel`: `Command::MoveJointsVel(..).encode`;
//!   - `message_timed_joints`: `[2210][t,q1..q6]` via `Message::encode` (the simulator's feed).
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing
)]

use std::fmt::Write as _;
use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use endoctl::meca500::protocol::{
    Command, FrameBuffer, MAX_FRAME, Message, MessageParser, Payload,
};

fn joints(i: usize) -> [f64; 6] {
    let a = i as f64 * 0.013;
    [
        100.0 * a.sin(),
        -45.0 + 30.0 * a.cos(),
        12.345678 * (1.0 + a).sin(),
        170.0 * (0.3 * a).sin(),
        -0.000123 * i as f64,
        1000.0 * (0.1 * a).cos(),
    ]
}

fn pose(i: usize) -> [f64; 6] {
    let q = joints(i);
    [190.0 + q[0], q[1], 308.0 - q[2], q[3], 90.0 - q[4], q[5]]
}

fn feed() -> Vec<u8> {
    let mut out = Vec::new();
    let mut buf = [0u8; MAX_FRAME + 1];
    for i in 0..400 {
        let t_us = 1_000_000_000 + 15_000 * i as u64;
        let msgs = [
            Message {
                code: 2200,
                payload: Payload::TimedJoints {
                    t_us,
                    q_deg: joints(i),
                },
            },
            Message {
                code: 2201,
                payload: Payload::TimedPose {
                    t_us,
                    pose: pose(i),
                },
            },
            Message {
                code: 2210,
                payload: Payload::TimedJoints {
                    t_us,
                    q_deg: joints(i + 1),
                },
            },
            Message {
                code: 2211,
                payload: Payload::TimedPose {
                    t_us,
                    pose: pose(i + 1),
                },
            },
            Message {
                code: 2230,
                payload: Payload::Timestamp(t_us),
            },
        ];
        for m in &msgs {
            let n = m.encode(&mut buf).unwrap();
            out.extend_from_slice(&buf[..n]);
        }
    }
    out
}

fn parse_feed(c: &mut Criterion) {
    let feed = feed();
    let mut g = c.benchmark_group("meca500_protocol/parse_feed");
    g.throughput(Throughput::Bytes(feed.len() as u64));
    g.bench_function("baseline_split_nul", |b| {
        b.iter(|| {
            black_box(&feed)
                .split(|&b| b == 0)
                .map(<[u8]>::len)
                .sum::<usize>()
        })
    });
    g.bench_function("frame_buffer_1460", |b| {
        let mut fb: FrameBuffer = FrameBuffer::new();
        b.iter(|| {
            let mut n = 0usize;
            for seg in black_box(&feed).chunks(1460) {
                fb.push(seg, |f| n += f.map_or(0, <[u8]>::len));
            }
            n
        })
    });
    g.bench_function("message_parser_1460", |b| {
        let mut p: MessageParser = MessageParser::new();
        b.iter(|| {
            let mut n = 0u64;
            for seg in black_box(&feed).chunks(1460) {
                p.push(seg, |m| n += u64::from(m.unwrap().code));
            }
            n
        })
    });
    g.bench_function("message_parser_whole", |b| {
        let mut p: MessageParser = MessageParser::new();
        b.iter(|| {
            let mut n = 0u64;
            p.push(black_box(&feed), |m| n += u64::from(m.unwrap().code));
            n
        })
    });
    g.finish();
}

/// A fixed-capacity `core::fmt::Write` sink (what a no_std caller would use with `write!`).
struct Sink {
    buf: [u8; 256],
    len: usize,
}

impl std::fmt::Write for Sink {
    fn write_str(&mut self, s: &str) -> std::fmt::Result {
        let end = self.len + s.len();
        self.buf
            .get_mut(self.len..end)
            .ok_or(std::fmt::Error)?
            .copy_from_slice(s.as_bytes());
        self.len = end;
        Ok(())
    }
}

fn encode(c: &mut Criterion) {
    let qs: Vec<[f64; 6]> = (0..64).map(|i| joints(i * 37)).collect();
    let mut g = c.benchmark_group("meca500_protocol/encode");
    g.throughput(Throughput::Elements(qs.len() as u64));
    g.bench_function("baseline_core_fmt_move_joints_vel", |b| {
        b.iter(|| {
            let mut total = 0;
            for q in black_box(&qs) {
                let mut s = Sink {
                    buf: [0; 256],
                    len: 0,
                };
                write!(
                    s,
                    "MoveJointsVel({:.6},{:.6},{:.6},{:.6},{:.6},{:.6})\0",
                    q[0], q[1], q[2], q[3], q[4], q[5]
                )
                .unwrap();
                total += s.len;
            }
            total
        })
    });
    g.bench_function("command_move_joints_vel", |b| {
        let mut buf = [0u8; 256];
        b.iter(|| {
            let mut total = 0;
            for q in black_box(&qs) {
                total += Command::MoveJointsVel(*q).encode(&mut buf).unwrap();
            }
            total
        })
    });
    g.bench_function("message_timed_joints", |b| {
        let mut buf = [0u8; 256];
        b.iter(|| {
            let mut total = 0;
            for (i, q) in black_box(&qs).iter().enumerate() {
                let m = Message {
                    code: 2210,
                    payload: Payload::TimedJoints {
                        t_us: 15_000 * i as u64,
                        q_deg: *q,
                    },
                };
                total += m.encode(&mut buf).unwrap();
            }
            total
        })
    });
    g.finish();
}

criterion_group!(benches, parse_feed, encode);
criterion_main!(benches);
