//! Host only: one control connection of the simulator without any I/O (sans-I/O, in the style
//! of smoltcp): bytes in, bytes out, the time passed in. [`Session`] parses the client's
//! commands, answers them against a [`RobotModel`] the caller owns, queues the model's events,
//! the `[2007]` status changes and the real-time feed, and hands the bytes to send out through
//! [`Session::transmit`]. The server's session thread (`run_session`) moves bytes between a
//! `TcpStream` and a `Session`; tests and the fuzz target drive one directly.
//!
//! # Bounded memory
//! The input is never buffered beyond the command parser's one frame
//! ([`MAX_FRAME`] bytes, fixed size). The output is a buffer of at most [`OUTPUT_CAP`] bytes:
//! [`Session::receive`] takes input only while [`OUTPUT_RESERVE`] bytes are free — room for the
//! answer to any one command, the longest being a `ClearMotion` that discards a full motion queue
//! of checkpoints — and returns how many bytes it took, so a client that does not read its
//! answers is not read either (a TCP window's back-pressure). The feed, status changes and events
//! that do not fit while the output is full are dropped and counted
//! ([`Session::dropped`]), as a robot drops the feed of a client that does not read it.

use std::format;
use std::prelude::rust_2024::*;
use std::time::{Duration, Instant};

use heapless::Vec as HVec;

use super::model::{Out, QUEUE_CAPACITY, RobotModel};
use super::{DEFAULT_MONITORING_INTERVAL_S, FW_VERSION_FULL, GARBAGE, SERIAL, WELCOME, after};
use super::{log_line, pose_of};
use crate::meca500::protocol::{
    Command, CommandParser, MAX_FRAME, Message, ParseError, Payload, RobotStatus,
};

/// The most bytes a [`Session`] holds for sending.
pub const OUTPUT_CAP: usize = 64 * 1024;
/// Free output room [`Session::receive`] keeps before it takes more input: the longest answer to
/// one command (a `ClearMotion` discarding [`QUEUE_CAPACITY`] checkpoints, `[3040][n]` of at most
/// 19 bytes each, plus its reply) with margin.
pub const OUTPUT_RESERVE: usize = QUEUE_CAPACITY * 20 + 4 * MAX_FRAME;

/// One control connection, sans I/O (module docs).
#[derive(Debug)]
pub struct Session {
    parser: CommandParser,
    conn: Conn,
}

/// Per-connection settings and the output.
#[derive(Debug)]
struct Conn {
    ctrl_monitoring: bool,
    interval_s: f64,
    rt_codes: HVec<u16, 16>,
    last_status: RobotStatus,
    next_feed: Instant,
    stalled_until: Option<Instant>,
    out: Vec<u8>,
    dropped: u64,
    log: bool,
}

impl Session {
    /// A new connection at `now` with the robot in `status`; the welcome `[3000]` is queued.
    /// `log` logs the exchange (without the cyclic feed) to stderr.
    ///
    /// ```
    /// use endoctl::host::meca500_sim::{RobotModel, Session};
    /// let mut robot = RobotModel::new([0.0; 6]);
    /// let now = std::time::Instant::now();
    /// let mut s = Session::new(now, robot.status(), false);
    /// assert!(s.transmit().starts_with(b"[3000]["));
    /// let n = s.transmit().len();
    /// s.sent(n);
    /// assert_eq!(s.receive(&mut robot, b"ActivateRobot\0"), 14);
    /// assert_eq!(s.transmit(), b"[2000][Motors activated.]\0");
    /// ```
    pub fn new(now: Instant, status: RobotStatus, log: bool) -> Self {
        let mut conn = Conn {
            ctrl_monitoring: false,
            interval_s: DEFAULT_MONITORING_INTERVAL_S,
            rt_codes: HVec::new(),
            last_status: status,
            next_feed: now,
            stalled_until: None,
            out: Vec::with_capacity(4096),
            dropped: 0,
            log,
        };
        if let Ok(msg) = Message::text(3000, WELCOME) {
            conn.put(&msg);
        }
        Self {
            parser: CommandParser::new(),
            conn,
        }
    }

    /// Bytes received from the client: every complete command is answered against `model`.
    /// Takes input only while [`OUTPUT_RESERVE`] bytes of output are free (module docs) and
    /// returns how many of `bytes` it took; offer the rest again once output was sent.
    pub fn receive(&mut self, model: &mut RobotModel, bytes: &[u8]) -> usize {
        let mut used = 0;
        while used < bytes.len() && self.conn.out.len().saturating_add(OUTPUT_RESERVE) <= OUTPUT_CAP
        {
            let rest = bytes.get(used..).unwrap_or_default();
            // One frame at a time, so that the room is checked before each answer.
            let n = rest
                .iter()
                .position(|&b| b == 0 || b == b'\n')
                .map_or(rest.len(), |i| i + 1);
            let piece = rest.get(..n).unwrap_or_default();
            let conn = &mut self.conn;
            self.parser.push(piece, |r| conn.answer(model, r));
            used += n;
        }
        used
    }

    /// Queues an event of the robot (from [`RobotModel::step`] or a fault injection).
    pub fn event(&mut self, out: Out) {
        self.conn.put_out(out);
    }

    /// At `now`, with `model` advanced to it: queues the `[2007]` status if it changed and, with
    /// the control-port monitoring on, the real-time feed when it is due.
    pub fn poll(&mut self, model: &RobotModel, now: Instant) {
        let conn = &mut self.conn;
        conn.put_status_if_changed(model);
        if conn.ctrl_monitoring && now >= conn.next_feed {
            conn.put_feed(model);
            let period = Duration::try_from_secs_f64(conn.interval_s.clamp(0.001, 1.0))
                .unwrap_or(Duration::from_millis(15));
            conn.next_feed = after(conn.next_feed, period);
            if conn.next_feed < now {
                conn.next_feed = after(now, period);
            }
        }
    }

    /// When the next feed is due (the server sleeps until then when the client is idle).
    pub fn next_feed(&self) -> Instant {
        self.conn.next_feed
    }

    /// Neither read nor answer anything (feed included) for `d` from `now` (an injected stall).
    pub fn stall(&mut self, now: Instant, d: Duration) {
        if self.conn.log {
            log_line(true, "xx", &format!("stalling for {d:?} (injected)"));
        }
        self.conn.stalled_until = Some(after(now, d));
    }

    /// The time left of a stall at `now`, or `None` when not stalled (the feed restarts at the
    /// end of a stall).
    pub fn stalled(&mut self, now: Instant) -> Option<Duration> {
        let until = self.conn.stalled_until?;
        if now < until {
            return Some(until - now);
        }
        self.conn.stalled_until = None;
        self.conn.next_feed = now;
        None
    }

    /// Queues [`GARBAGE`] (an injected malformed frame).
    pub fn garbage(&mut self) {
        if self.conn.log {
            log_line(true, "xx", "sending garbage (injected)");
        }
        self.conn.put_bytes(GARBAGE);
    }

    /// The bytes to send, oldest first (at most [`OUTPUT_CAP`]).
    pub fn transmit(&self) -> &[u8] {
        &self.conn.out
    }

    /// The first `n` bytes of [`transmit`](Self::transmit) were sent.
    pub fn sent(&mut self, n: usize) {
        let n = n.min(self.conn.out.len());
        self.conn.out.drain(..n);
    }

    /// Messages dropped because the output was full (module docs).
    pub fn dropped(&self) -> u64 {
        self.conn.dropped
    }
}

impl Conn {
    /// Queues `msg`; logs it unless it is part of the cyclic feed.
    fn put(&mut self, msg: &Message) {
        self.put_logged(msg, !(2200..=2299).contains(&msg.code));
    }

    fn put_logged(&mut self, msg: &Message, log: bool) {
        let mut buf = [0u8; MAX_FRAME];
        if let Ok(n) = msg.encode(&mut buf) {
            let bytes = buf.get(..n).unwrap_or_default();
            if self.log && log {
                let text = String::from_utf8_lossy(bytes.strip_suffix(b"\0").unwrap_or(bytes));
                log_line(true, "<-", &text);
            }
            self.put_bytes(bytes);
        }
    }

    /// Appends `bytes` if they fit within [`OUTPUT_CAP`], else counts a drop.
    fn put_bytes(&mut self, bytes: &[u8]) {
        if self.out.len().saturating_add(bytes.len()) <= OUTPUT_CAP {
            self.out.extend_from_slice(bytes);
        } else {
            self.dropped = self.dropped.saturating_add(1);
        }
    }

    fn put_out(&mut self, out: Out) {
        let msg = match out {
            Out::Text(code, text) => Message::text(code, text).ok(),
            // 2097 and 3030 carry an id; other numeric events (3040, 3070, 308x, 2080) are text.
            Out::Number(code, n) => Message::new(code, Payload::Id(n))
                .or_else(|_| Message::text(code, &n.to_string()))
                .ok(),
        };
        if let Some(msg) = msg {
            self.put(&msg);
        }
    }

    fn put_status_if_changed(&mut self, model: &RobotModel) {
        let status = model.status();
        if status != self.last_status {
            self.last_status = status;
            self.put(&Message {
                code: 2007,
                payload: Payload::Status(status),
            });
        }
    }

    fn put_feed(&mut self, model: &RobotModel) {
        let t_us = model.time_us();
        let q_deg = model.joints_deg();
        let pose = pose_of(&q_deg);
        self.put(&timed_joints(2200, t_us, q_deg));
        self.put(&timed_pose(2201, t_us, pose));
        if self.rt_codes.contains(&2210) {
            self.put(&timed_joints(2210, t_us, q_deg));
        }
        if self.rt_codes.contains(&2211) {
            self.put(&timed_pose(2211, t_us, pose));
        }
        self.put(&Message {
            code: 2230,
            payload: Payload::Timestamp(t_us),
        });
    }

    /// Answers one parsed command (or its parse error).
    fn answer(&mut self, model: &mut RobotModel, r: Result<Command, ParseError>) {
        match r {
            Ok(cmd) => self.handle(model, &cmd),
            Err(e) => {
                if self.log {
                    log_line(true, "->", &format!("unparsable command: {e}"));
                }
                if let Some(o) = reply_for_parse_error(e) {
                    self.put_out(o);
                }
            }
        }
    }

    fn handle(&mut self, model: &mut RobotModel, cmd: &Command) {
        if self.log {
            log_line(true, "->", &format!("{cmd:?}"));
        }
        let mut outs: Vec<Out> = Vec::new();
        let mut push = |o| outs.push(o);
        let t_us = model.time_us();
        let q_deg = model.joints_deg();
        let mut reply: Option<Message> = None;
        match cmd {
            Command::ActivateRobot => model.activate(&mut push),
            Command::DeactivateRobot => model.deactivate(&mut push),
            Command::Home => model.home(&mut push),
            Command::ResetError => model.reset_error(&mut push),
            Command::PauseMotion => model.pause(&mut push),
            Command::ResumeMotion => model.resume(&mut push),
            Command::ClearMotion => model.clear_motion(&mut push),
            Command::GetStatusRobot => {
                self.last_status = model.status();
                reply = Some(Message {
                    code: 2007,
                    payload: Payload::Status(model.status()),
                });
            }
            Command::GetJoints => {
                reply = Some(Message {
                    code: 2026,
                    payload: Payload::Joints(q_deg),
                });
            }
            Command::GetPose => {
                reply = Some(Message {
                    code: 2027,
                    payload: Payload::Pose(pose_of(&q_deg)),
                });
            }
            Command::GetRtJointPos => reply = Some(timed_joints(2210, t_us, q_deg)),
            Command::GetRtCartPos => reply = Some(timed_pose(2211, t_us, pose_of(&q_deg))),
            Command::GetRtTargetJointPos => reply = Some(timed_joints(2200, t_us, q_deg)),
            Command::GetRtTargetCartPos => reply = Some(timed_pose(2201, t_us, pose_of(&q_deg))),
            Command::GetRobotSerial => reply = Message::text(2083, SERIAL).ok(),
            Command::GetFwVersionFull => reply = Message::text(2082, FW_VERSION_FULL).ok(),
            Command::GetRealTimeMonitoring => {
                reply = Some(Message {
                    code: 2117,
                    payload: Payload::Codes(self.rt_codes.clone()),
                });
            }
            Command::GetMonitoringInterval => {
                reply = Some(Message {
                    code: 2116,
                    payload: Payload::Seconds(self.interval_s),
                });
            }
            Command::GetCmdPendingCount => {
                let n = u32::try_from(model.pending_count()).unwrap_or(u32::MAX);
                push(Out::Number(2080, n));
            }
            Command::SyncCmdQueue(n) => push(Out::Number(2097, *n)),
            Command::SetCheckpoint(n) => model.set_checkpoint(*n, &mut push),
            Command::SetVelTimeout(t) => model.set_vel_timeout(*t, &mut push),
            Command::SetMonitoringInterval(t) => {
                if (0.001..=1.0).contains(t) {
                    self.interval_s = *t;
                } else {
                    push(Out::Text(1003, "Argument error."));
                }
            }
            Command::SetCtrlPortMonitoring(on) => {
                self.ctrl_monitoring = *on;
                push(Out::Text(
                    2096,
                    if *on {
                        "Monitoring on control port enabled."
                    } else {
                        "Monitoring on control port disabled."
                    },
                ));
                // mecademicpy waits for a [2007] right after enabling the feed.
                self.last_status = model.status();
                reply = Some(Message {
                    code: 2007,
                    payload: Payload::Status(model.status()),
                });
            }
            Command::SetRealTimeMonitoring(codes) => {
                self.rt_codes.clear();
                for c in codes.iter().filter(|c| matches!(**c, 2210 | 2211)) {
                    if !self.rt_codes.contains(c) {
                        let _ = self.rt_codes.push(*c);
                    }
                }
                reply = Some(Message {
                    code: 2117,
                    payload: Payload::Codes(self.rt_codes.clone()),
                });
            }
            Command::SetRtc(_) => {}
            Command::MoveJointsVel(w) => model.move_joints_vel(w, &mut push),
            Command::MoveLinVelTrf(t) => model.move_lin_vel(t, true, &mut push),
            Command::MoveLinVelWrf(t) => model.move_lin_vel(t, false, &mut push),
            Command::Other { .. } => push(Out::Text(1001, "Unknown command.")),
        }
        for o in outs {
            self.put_out(o);
        }
        if let Some(msg) = reply {
            self.put_logged(&msg, true);
        }
    }
}

fn timed_joints(code: u16, t_us: u64, q_deg: [f64; 6]) -> Message {
    Message {
        code,
        payload: Payload::TimedJoints { t_us, q_deg },
    }
}

fn timed_pose(code: u16, t_us: u64, pose: [f64; 6]) -> Message {
    Message {
        code,
        payload: Payload::TimedPose { t_us, pose },
    }
}

fn reply_for_parse_error(e: ParseError) -> Option<Out> {
    match e {
        ParseError::Empty => None,
        ParseError::Oversized { .. } | ParseError::TooLong { .. } => {
            Some(Out::Text(3003, "Command too long."))
        }
        ParseError::ArgCount { .. }
        | ParseError::NotNumeric { .. }
        | ParseError::NonFinite { .. }
        | ParseError::OutOfRange { .. }
        | ParseError::TooManyValues { .. } => Some(Out::Text(1003, "Argument error.")),
        _ => Some(Out::Text(1002, "Syntax error.")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn drain(s: &mut Session) -> Vec<u8> {
        let out = s.transmit().to_vec();
        s.sent(out.len());
        out
    }

    #[test]
    fn a_client_that_does_not_read_is_not_read() {
        let mut robot = RobotModel::new([0.0; 6]);
        let now = Instant::now();
        let mut s = Session::new(now, robot.status(), false);
        // 100 000 unknown commands, each answered with [1001][Unknown command.].
        let input = b"Foo\0".repeat(100_000);
        let taken = s.receive(&mut robot, &input);
        assert!(taken < input.len());
        assert!(s.transmit().len() <= OUTPUT_CAP - OUTPUT_RESERVE + 64);
        assert_eq!(s.dropped(), 0);
        // Once the client reads, the rest is taken.
        let mut left = input.get(taken..).unwrap_or_default();
        for _ in 0..100 {
            drain(&mut s);
            let n = s.receive(&mut robot, left);
            left = left.get(n..).unwrap_or_default();
            if left.is_empty() {
                break;
            }
        }
        assert!(left.is_empty());
    }

    #[test]
    fn the_longest_answer_fits_the_reserve() {
        let mut robot = RobotModel::new([0.0; 6]);
        let now = Instant::now();
        let mut s = Session::new(now, robot.status(), false);
        let mut sink = |_| {};
        robot.activate(&mut sink);
        robot.home(&mut sink);
        // A long motion, then a full queue of checkpoints behind it.
        robot.set_vel_timeout(1.0, &mut sink);
        robot.move_joints_vel(&[1.0; 6], &mut sink);
        for n in 0..QUEUE_CAPACITY {
            robot.set_checkpoint(u32::MAX - n as u32, &mut sink);
        }
        assert_eq!(robot.pending_count(), QUEUE_CAPACITY);
        drain(&mut s);
        s.receive(&mut robot, b"ClearMotion\0");
        let out = drain(&mut s);
        assert!(out.len() <= OUTPUT_RESERVE, "{}", out.len());
        assert_eq!(s.dropped(), 0);
        assert!(out.ends_with(b"[2044][The motion was cleared.]\0"));
    }

    #[test]
    fn a_full_output_drops_the_feed_and_counts_it() {
        let mut robot = RobotModel::new([0.0; 6]);
        let mut now = Instant::now();
        let mut s = Session::new(now, robot.status(), false);
        s.receive(
            &mut robot,
            b"SetCtrlPortMonitoring(1)\0SetMonitoringInterval(0.001)\0",
        );
        for _ in 0..10_000 {
            now += Duration::from_millis(1);
            s.poll(&robot, now);
        }
        assert!(s.transmit().len() <= OUTPUT_CAP);
        assert!(s.dropped() > 0);
    }
}
