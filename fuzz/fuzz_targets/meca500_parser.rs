//! Arbitrary bytes in arbitrary chunks never panic the Meca500 `MessageParser` or
//! `CommandParser`; every `Ok` message or command re-encodes, and the re-encoding parses back
//! to the same value (decimals within the 1e-6 formatting resolution) and re-encodes to the
//! same bytes.
#![no_main]

use endoctl::meca500::protocol::{
    Command, CommandParser, MAX_FRAME, Message, MessageParser, ParseError, Payload,
};
use libfuzzer_sys::fuzz_target;

const TOL: f64 = 1e-6;

fn close(a: &[f64], b: &[f64]) -> bool {
    a.iter().zip(b).all(|(x, y)| (x - y).abs() <= TOL)
}

fn same_message(a: &Message, b: &Message) -> bool {
    use Payload::*;
    a.code == b.code
        && match (&a.payload, &b.payload) {
            (Joints(x), Joints(y)) | (Pose(x), Pose(y)) => close(x, y),
            (TimedJoints { t_us: s, q_deg: x }, TimedJoints { t_us: t, q_deg: y })
            | (TimedPose { t_us: s, pose: x }, TimedPose { t_us: t, pose: y }) => {
                s == t && close(x, y)
            }
            (Seconds(x), Seconds(y)) => close(&[*x], &[*y]),
            (x, y) => x == y,
        }
}

fn same_command(a: &Command, b: &Command) -> bool {
    use Command::*;
    match (a, b) {
        (SetVelTimeout(x), SetVelTimeout(y))
        | (SetMonitoringInterval(x), SetMonitoringInterval(y)) => close(&[*x], &[*y]),
        (MoveJointsVel(x), MoveJointsVel(y))
        | (MoveLinVelTrf(x), MoveLinVelTrf(y))
        | (MoveLinVelWrf(x), MoveLinVelWrf(y)) => close(x, y),
        _ => a == b,
    }
}

fn check_message(m: &Message) {
    let mut buf = [0u8; MAX_FRAME + 1];
    let n = m.encode(&mut buf).expect("a parsed message re-encodes");
    let frame = &buf[..n - 1];
    let again = Message::parse(frame).expect("a re-encoded message parses");
    assert!(same_message(m, &again), "{m:?} -> {again:?}");
    let mut buf2 = [0u8; MAX_FRAME + 1];
    let n2 = again.encode(&mut buf2).expect("re-encodes");
    assert_eq!(&buf[..n], &buf2[..n2], "encoding is a fixed point");
}

fn check_command(c: &Command) {
    let mut buf = [0u8; MAX_FRAME + 1];
    let n = c.encode(&mut buf).expect("a parsed command re-encodes");
    let again = Command::parse(&buf[..n - 1]).expect("a re-encoded command parses");
    assert!(same_command(c, &again), "{c:?} -> {again:?}");
    let mut buf2 = [0u8; MAX_FRAME + 1];
    let n2 = again.encode(&mut buf2).expect("re-encodes");
    assert_eq!(&buf[..n], &buf2[..n2], "encoding is a fixed point");
}

fuzz_target!(|data: &[u8]| {
    // First byte: chunk length seed; the rest is the stream.
    let Some((&seed, stream)) = data.split_first() else {
        return;
    };
    let mut mp = MessageParser::<MAX_FRAME>::new();
    let mut small = MessageParser::<16>::new();
    let mut cp = CommandParser::<MAX_FRAME>::new();
    let mut rest = stream;
    let mut step = usize::from(seed % 64) + 1;
    while !rest.is_empty() {
        let (chunk, tail) = rest.split_at(step.min(rest.len()));
        rest = tail;
        mp.push(chunk, |r| match r {
            Ok(m) => check_message(&m),
            Err(ParseError::Oversized { len }) => assert!(len > MAX_FRAME),
            Err(_) => {}
        });
        small.push(chunk, |r| {
            if let Err(ParseError::Oversized { len }) = r {
                assert!(len > 16);
            }
        });
        cp.push(chunk, |r| {
            if let Ok(c) = r {
                check_command(&c);
            }
        });
        // Vary the chunking along the stream.
        step = (step * 7 + usize::from(seed)) % 97 + 1;
    }
    // Direct parse of the whole input as one frame, too.
    if let Ok(m) = Message::parse(stream) {
        check_message(&m);
    }
    if let Ok(c) = Command::parse(stream) {
        check_command(&c);
    }
});
