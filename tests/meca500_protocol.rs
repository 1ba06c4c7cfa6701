//! Property tests of the Meca500 text codec: encode → parse round trips for every command and
//! payload kind (decimals within the 1e-6 formatting resolution, the second encoding identical
//! to the first), and arbitrary byte streams in arbitrary chunks never panic the parsers nor
//! make them drop a well-formed frame that follows a terminator (docs/faults.md F10: a lost error
//! message would hide a robot fault).
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing
)]

use endoctl::meca500::protocol::{
    Command, CommandParser, MAX_FRAME, Message, MessageParser, ParseError, Payload, RobotStatus,
};
use heapless::{String, Vec as HVec};
use proptest::prelude::*;

/// Formatting resolution: six decimals, round to nearest, plus f64 rounding at 1e9.
const TOL: f64 = 1e-6;

fn value() -> BoxedStrategy<f64> {
    prop_oneof![
        -1e9..=1e9f64,
        -1000.0..1000.0f64,
        -1e-5..1e-5f64,
        Just(0.0),
        Just(-0.0),
        Just(1e9),
        Just(-1e9),
    ]
    .boxed()
}

fn six() -> BoxedStrategy<[f64; 6]> {
    prop::array::uniform6(value()).boxed()
}

fn codes() -> impl Strategy<Value = HVec<u16, 16>> {
    prop::collection::vec(any::<u16>(), 0..=16).prop_map(|v| HVec::from_slice(&v).unwrap())
}

fn other_command() -> impl Strategy<Value = Command> {
    // The `X_` prefix keeps the name away from the known commands (which parse back typed).
    (
        "X_[A-Za-z0-9_]{0,29}",
        "([!-'*-~]([ -'*-~]{0,158}[!-'*-~])?)?",
    )
        .prop_map(|(n, a)| Command::Other {
            name: String::try_from(n.as_str()).unwrap(),
            args: String::try_from(a.as_str()).unwrap(),
        })
}

fn command() -> BoxedStrategy<Command> {
    use Command::*;
    let simple = prop::sample::select(vec![
        ActivateRobot,
        DeactivateRobot,
        Home,
        ResetError,
        PauseMotion,
        ResumeMotion,
        ClearMotion,
        GetStatusRobot,
        GetJoints,
        GetPose,
        GetRtJointPos,
        GetRtCartPos,
        GetRtTargetJointPos,
        GetRtTargetCartPos,
        GetRobotSerial,
        GetFwVersionFull,
        GetRealTimeMonitoring,
        GetMonitoringInterval,
        GetCmdPendingCount,
    ]);
    prop_oneof![
        simple,
        any::<u32>().prop_map(SyncCmdQueue),
        any::<u32>().prop_map(SetCheckpoint),
        value().prop_map(SetVelTimeout),
        value().prop_map(SetMonitoringInterval),
        any::<bool>().prop_map(SetCtrlPortMonitoring),
        codes().prop_map(SetRealTimeMonitoring),
        any::<u64>().prop_map(SetRtc),
        six().prop_map(MoveJointsVel),
        six().prop_map(MoveLinVelTrf),
        six().prop_map(MoveLinVelWrf),
        other_command(),
    ]
    .boxed()
}

fn text_code() -> impl Strategy<Value = u16> {
    any::<u16>().prop_filter("a text code", |c| {
        !matches!(
            c,
            2007 | 2026 | 2027 | 2200 | 2201 | 2210 | 2211 | 2230 | 2097 | 3030 | 2117 | 2116
        )
    })
}

fn message() -> BoxedStrategy<Message> {
    let m = |code: u16, payload: Payload| Message { code, payload };
    prop_oneof![
        prop::array::uniform7(any::<bool>())
            .prop_map(move |f| m(2007, Payload::Status(RobotStatus::from_flags(f)))),
        six().prop_map(move |q| m(2026, Payload::Joints(q))),
        six().prop_map(move |p| m(2027, Payload::Pose(p))),
        (
            prop::sample::select(vec![2200u16, 2210]),
            any::<u64>(),
            six()
        )
            .prop_map(move |(c, t_us, q_deg)| m(c, Payload::TimedJoints { t_us, q_deg })),
        (
            prop::sample::select(vec![2201u16, 2211]),
            any::<u64>(),
            six()
        )
            .prop_map(move |(c, t_us, pose)| m(c, Payload::TimedPose { t_us, pose })),
        any::<u64>().prop_map(move |t| m(2230, Payload::Timestamp(t))),
        (prop::sample::select(vec![2097u16, 3030]), any::<u32>())
            .prop_map(move |(c, id)| m(c, Payload::Id(id))),
        codes().prop_map(move |c| m(2117, Payload::Codes(c))),
        value().prop_map(move |s| m(2116, Payload::Seconds(s))),
        (text_code(), "[\x01-\x7f]{0,160}").prop_map(|(c, t)| Message::text(c, &t).unwrap()),
    ]
    .boxed()
}

fn close(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| (x - y).abs() <= TOL)
}

fn command_close(a: &Command, b: &Command) -> bool {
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

fn message_close(a: &Message, b: &Message) -> bool {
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

fn encode_cmd(c: &Command) -> Vec<u8> {
    let mut buf = [0u8; MAX_FRAME + 1];
    let n = c.encode(&mut buf).unwrap();
    buf[..n].to_vec()
}

fn encode_msg(m: &Message) -> Vec<u8> {
    let mut buf = [0u8; MAX_FRAME + 1];
    let n = m.encode(&mut buf).unwrap();
    buf[..n].to_vec()
}

/// Splits `bytes` at the given fractions of its length.
fn chunks<'a>(bytes: &'a [u8], cuts: &[prop::sample::Index]) -> Vec<&'a [u8]> {
    let mut at: Vec<usize> = cuts.iter().map(|c| c.index(bytes.len() + 1)).collect();
    at.sort_unstable();
    let mut out = Vec::new();
    let mut start = 0;
    for a in at {
        out.push(&bytes[start..a]);
        start = a;
    }
    out.push(&bytes[start..]);
    out
}

fn garbage() -> BoxedStrategy<Vec<u8>> {
    prop_oneof![
        prop::collection::vec(any::<u8>(), 0..64),
        prop::collection::vec(any::<u8>(), 0..1500),
        // Near-valid frames: brackets, digits, commas, the odd NUL.
        prop::collection::vec(
            prop::sample::select(b"[]0123456789,.-e\0 x(".to_vec()),
            0..200
        ),
    ]
    .boxed()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn command_round_trip(cmd in command()) {
        let bytes = encode_cmd(&cmd);
        prop_assert_eq!(bytes.last(), Some(&0));
        prop_assert!(bytes.len() <= MAX_FRAME + 1);
        let parsed = Command::parse(&bytes[..bytes.len() - 1]).unwrap();
        prop_assert!(command_close(&cmd, &parsed), "{:?} -> {:?}", cmd, parsed);
        prop_assert_eq!(encode_cmd(&parsed), bytes);
    }

    #[test]
    fn message_round_trip(msg in message()) {
        let bytes = encode_msg(&msg);
        prop_assert_eq!(bytes.last(), Some(&0));
        prop_assert!(bytes.len() <= MAX_FRAME + 1);
        let parsed = Message::parse(&bytes[..bytes.len() - 1]).unwrap();
        prop_assert!(message_close(&msg, &parsed), "{:?} -> {:?}", msg, parsed);
        prop_assert_eq!(encode_msg(&parsed), bytes);
    }

    #[test]
    fn messages_survive_garbage_in_any_chunking(
        items in prop::collection::vec((garbage(), message()), 1..6),
        cuts in prop::collection::vec(any::<prop::sample::Index>(), 0..12),
    ) {
        let mut stream = Vec::new();
        let mut expected = Vec::new();
        for (junk, msg) in &items {
            stream.extend_from_slice(junk);
            stream.push(0);
            let frame = encode_msg(msg);
            expected.push(Message::parse(&frame[..frame.len() - 1]).unwrap());
            stream.extend_from_slice(&frame);
        }
        let mut parser: MessageParser = MessageParser::new();
        let mut got = Vec::new();
        for chunk in chunks(&stream, &cuts) {
            parser.push(chunk, |m| got.push(m));
        }
        // Every good frame arrives, in order (garbage may add frames of its own).
        let mut oks = got.iter().filter_map(|r| r.as_ref().ok());
        for want in &expected {
            prop_assert!(oks.any(|m| m == want), "lost {:?} in {:?}", want, got);
        }
        // The last good frame is the last thing reported.
        prop_assert_eq!(got.last(), Some(&Ok(expected.last().unwrap().clone())));
    }

    #[test]
    fn commands_survive_garbage_in_any_chunking(
        items in prop::collection::vec((garbage(), command(), any::<bool>()), 1..6),
        cuts in prop::collection::vec(any::<prop::sample::Index>(), 0..12),
    ) {
        let mut stream = Vec::new();
        let mut expected = Vec::new();
        for (junk, cmd, newline) in &items {
            stream.extend_from_slice(junk);
            stream.push(if *newline { b'\n' } else { 0 });
            let mut frame = encode_cmd(cmd);
            expected.push(Command::parse(&frame[..frame.len() - 1]).unwrap());
            if *newline {
                *frame.last_mut().unwrap() = b'\r';
                frame.push(b'\n');
            }
            stream.extend_from_slice(&frame);
        }
        let mut parser: CommandParser = CommandParser::new();
        let mut got = Vec::new();
        for chunk in chunks(&stream, &cuts) {
            parser.push(chunk, |c| got.push(c));
        }
        let mut oks = got.iter().filter_map(|r| r.as_ref().ok());
        for want in &expected {
            prop_assert!(oks.any(|c| c == want), "lost {:?} in {:?}", want, got);
        }
        prop_assert_eq!(got.last(), Some(&Ok(expected.last().unwrap().clone())));
    }

    #[test]
    fn arbitrary_bytes_never_panic(
        bytes in prop::collection::vec(any::<u8>(), 0..3000),
        cuts in prop::collection::vec(any::<prop::sample::Index>(), 0..16),
    ) {
        let mut mp = MessageParser::<64>::new();
        let mut cp = CommandParser::<64>::new();
        let mut n = 0usize;
        for chunk in chunks(&bytes, &cuts) {
            mp.push(chunk, |m| {
                n += 1;
                if let Err(ParseError::Oversized { len }) = m {
                    assert!(len > 64);
                }
            });
            cp.push(chunk, |_| n += 1);
        }
        // At most one report per terminator per parser, plus one oversized frame in progress.
        let terminators = bytes.iter().filter(|&&b| b == 0 || b == b'\n').count();
        prop_assert!(n <= 2 * (terminators + 1));
    }
}

#[test]
fn lone_nul_after_connect_is_silent() {
    let mut p: CommandParser = CommandParser::new();
    let mut got = Vec::new();
    p.push(b"\0", |c| got.push(c));
    p.push(b"\0\0-GetRobotSerial\0", |c| got.push(c));
    assert_eq!(got, [Ok(Command::GetRobotSerial)]);
}
