//! Host only (std): blocking TCP driver for the Meca500 control port (10000), with the real-time
//! feed on the control port (`SetCtrlPortMonitoring(1)`). It owns the socket, the bring-up
//! typestate and its latched errors; it uses the core's protocol codec
//! ([`crate::meca500::protocol`]) and std's TCP.
//!
//! The driver moves bytes: it holds no control logic. Bring-up is a typestate that cannot be
//! called out of order: [`Meca500::connect`] → [`Meca500<Connected>`] →
//! [`activate`](Meca500::activate) → [`Meca500<Activated>`] → [`home`](Meca500::home) (which
//! also sends `SetVelTimeout`) → [`Meca500<Homed>`], the only state with
//! [`move_joints_vel`](Meca500::move_joints_vel):
//!
//! ```compile_fail
//! use endoctl::host::drivers::meca500::{DriverConfig, Meca500};
//! let mut robot = Meca500::connect("127.0.0.1:10000".parse().unwrap(), DriverConfig::default()).unwrap();
//! robot.move_joints_vel(&[0.0; 6]); // not homed: does not compile
//! ```
//!
//! One bring-up and a few control ticks against the simulator:
//!
//! ```
//! use std::time::Duration;
//! use endoctl::host::drivers::meca500::{DriverConfig, Meca500};
//! use endoctl::host::meca500_sim::{SimConfig, Simulator};
//!
//! let sim = Simulator::start(SimConfig::new("127.0.0.1:0".parse()?))?;
//! let robot = Meca500::connect(sim.local_addr(), DriverConfig::default())?;
//! let mut robot = robot.activate()?.home()?;
//! for _ in 0..10 {
//!     robot.move_joints_vel(&[10.0, 0.0, 0.0, 0.0, 0.0, 0.0])?; // one command per tick
//!     std::thread::sleep(Duration::from_millis(10));
//! }
//! let q = robot.read_joints()?;
//! assert!(q.q_deg[0] > 0.5);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! Faults (docs/faults.md F10) become a typed [`DriverError`]: socket error, timeout (no reply, or the
//! feed silent for [`DriverConfig::feed_timeout`]), command refused (1xxx with the code), motion
//! error 3005, E-stop 3070, safe stop 308x, malformed frame. The first fault is latched: every
//! later call returns it, nothing is retried, and the host simply stops streaming, so the robot's
//! own velocity timeout stops it. The only way on is a new connection
//! ([`reconnect`](Meca500::reconnect)), which starts again from [`Connected`]: the driver never
//! resumes by itself.

use std::fmt;
use std::io::{self, Read, Write};
use std::marker::PhantomData;
use std::net::{SocketAddr, TcpStream};
use std::prelude::rust_2024::*;
use std::thread;
use std::time::{Duration, Instant};

use heapless::Vec as HVec;

use crate::meca500::protocol::{
    Command, EncodeError, MAX_FRAME, Message, MessageParser, ParseError, Payload, RobotStatus,
};

/// Idle wait between two empty reads while waiting for a reply.
const POLL: Duration = Duration::from_micros(200);
/// Longest timeout [`DriverConfig`] accepts.
pub const MAX_TIMEOUT: Duration = Duration::from_secs(3600);
/// Longest [`DriverConfig::tick_budget`] accepted: 100 ms, fifty 2 ms periods; a budget beyond it
/// is no longer a tick's budget.
pub const MAX_TICK_BUDGET: Duration = Duration::from_millis(100);

/// `t + d` without overflow (`d` is at most [`MAX_TIMEOUT`] after validation).
fn after(t: Instant, d: Duration) -> Instant {
    t.checked_add(d.min(MAX_TIMEOUT)).unwrap_or(t)
}

/// Timeouts and the settings the driver sends at bring-up.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub struct DriverConfig {
    /// TCP connect timeout.
    pub connect_timeout: Duration,
    /// Longest wait for a reply (welcome, activation, homing, sync, reads).
    pub reply_timeout: Duration,
    /// Once activated, the longest silence of the control port (the feed streams every
    /// monitoring interval) before [`DriverError::Timeout`].
    pub feed_timeout: Duration,
    /// `SetVelTimeout` sent by [`Meca500::home`], s (robot range 0.001–1).
    pub vel_timeout_s: f64,
    /// `SetMonitoringInterval` sent at connect, s (robot range 0.001–1).
    pub monitoring_interval_s: f64,
    /// Longest time [`Meca500::move_joints_vel`] may spend writing its command, the budget of
    /// one tick's write (0 < budget ≤ [`MAX_TICK_BUDGET`]). Choose it below the control period:
    /// the control loop is never blocked by the robot link. A command that cannot be written
    /// within it (the robot stopped reading and the socket's buffers are full) is
    /// [`DriverError::WriteStalled`], latched like every fault (docs/faults.md F10).
    pub tick_budget: Duration,
}

impl Default for DriverConfig {
    /// Connect 1 s, replies 10 s (homing a real arm takes seconds), feed 200 ms, velocity
    /// timeout 0.05 s, monitoring every 0.01 s, a tick's write 1 ms (half the 2 ms period).
    fn default() -> Self {
        Self {
            connect_timeout: Duration::from_secs(1),
            reply_timeout: Duration::from_secs(10),
            feed_timeout: Duration::from_millis(200),
            vel_timeout_s: 0.05,
            monitoring_interval_s: 0.01,
            tick_budget: Duration::from_millis(1),
        }
    }
}

impl DriverConfig {
    /// Sets [`reply_timeout`](Self::reply_timeout).
    pub fn with_reply_timeout(mut self, t: Duration) -> Self {
        self.reply_timeout = t;
        self
    }

    /// Sets [`feed_timeout`](Self::feed_timeout).
    pub fn with_feed_timeout(mut self, t: Duration) -> Self {
        self.feed_timeout = t;
        self
    }

    /// Sets [`vel_timeout_s`](Self::vel_timeout_s).
    pub fn with_vel_timeout_s(mut self, t: f64) -> Self {
        self.vel_timeout_s = t;
        self
    }

    /// Sets [`monitoring_interval_s`](Self::monitoring_interval_s).
    pub fn with_monitoring_interval_s(mut self, t: f64) -> Self {
        self.monitoring_interval_s = t;
        self
    }

    /// Sets [`tick_budget`](Self::tick_budget).
    ///
    /// ```
    /// use std::time::Duration;
    /// use endoctl::host::drivers::meca500::DriverConfig;
    /// let c = DriverConfig::default().with_tick_budget(Duration::from_micros(500));
    /// assert_eq!(c.tick_budget, Duration::from_micros(500));
    /// ```
    pub fn with_tick_budget(mut self, t: Duration) -> Self {
        self.tick_budget = t;
        self
    }

    /// Checks the settings as [`Meca500::connect`] does (the robot times 0.001–1 s, every
    /// timeout positive and at most [`MAX_TIMEOUT`], the tick budget positive and at most
    /// [`MAX_TICK_BUDGET`]), so that a configuration can be refused before connecting.
    ///
    /// ```
    /// use endoctl::host::drivers::meca500::DriverConfig;
    /// assert!(DriverConfig::default().validate().is_ok());
    /// assert!(DriverConfig::default().with_vel_timeout_s(2.0).validate().is_err());
    /// ```
    pub fn validate(&self) -> Result<(), DriverError> {
        let in_range = |t: f64| (0.001..=1.0).contains(&t);
        let timeout_ok = |d: Duration| !d.is_zero() && d <= MAX_TIMEOUT;
        if in_range(self.vel_timeout_s)
            && in_range(self.monitoring_interval_s)
            && timeout_ok(self.connect_timeout)
            && timeout_ok(self.reply_timeout)
            && timeout_ok(self.feed_timeout)
            && !self.tick_budget.is_zero()
            && self.tick_budget <= MAX_TICK_BUDGET
        {
            Ok(())
        } else {
            Err(DriverError::InvalidConfig)
        }
    }
}

/// Why the driver stopped (docs/faults.md F10). Small and `Copy`; carries the robot's code where there
/// is one.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum DriverError {
    /// A socket error.
    Io {
        /// The OS error kind.
        kind: io::ErrorKind,
    },
    /// The robot closed the connection.
    Closed,
    /// No reply within [`DriverConfig::reply_timeout`], or the control port silent for
    /// [`DriverConfig::feed_timeout`].
    Timeout {
        /// How long the driver waited, ms.
        waited_ms: u32,
    },
    /// Another client controls the robot (`[3001]`).
    InUse,
    /// The first message was not the `[3000]` welcome; `code` is what came instead.
    BadWelcome {
        /// The code received.
        code: u16,
    },
    /// A command was refused: a 1xxx code (1005 not activated, 1006 not homed, 1011 in error,
    /// …) or 3003 (command too long).
    Refused {
        /// The robot's code.
        code: u16,
    },
    /// Motion error (`[3005]`).
    MotionError,
    /// E-stop pressed (`[3070]`).
    EStop,
    /// A safe-stop condition (`[3080]`–`[3087]`).
    SafeStop {
        /// The robot's code.
        code: u16,
    },
    /// The robot reports an error or lost activation in `[2007]` without a more specific event.
    RobotError,
    /// The robot's motion is paused (for example the safety stop after a dropped connection):
    /// it would not follow. Resuming is an operator action ([`Meca500::resume_motion`]).
    Paused,
    /// A frame from the robot could not be parsed.
    Malformed {
        /// Why.
        error: ParseError,
    },
    /// A command could not be encoded (for example a non-finite velocity, docs/faults.md F2).
    Encode {
        /// Why.
        error: EncodeError,
    },
    /// A tick's command could not be written within [`DriverConfig::tick_budget`]: the robot
    /// stopped reading and the socket's buffers are full. Part of the frame may be on the wire,
    /// so the link is unusable; latched (docs/faults.md F10).
    WriteStalled {
        /// The budget, µs.
        budget_us: u32,
        /// Bytes of the frame written before the budget ran out.
        written: u16,
        /// Length of the frame, bytes.
        len: u16,
    },
    /// [`DriverConfig`] out of range (timeouts must be positive and at most [`MAX_TIMEOUT`],
    /// robot times 0.001–1 s, the tick budget positive and at most [`MAX_TICK_BUDGET`]).
    InvalidConfig,
}

impl DriverError {
    /// The robot's message code behind this error, if any.
    ///
    /// ```
    /// use endoctl::host::drivers::meca500::DriverError;
    /// assert_eq!(DriverError::Refused { code: 1005 }.robot_code(), Some(1005));
    /// assert_eq!(DriverError::EStop.robot_code(), Some(3070));
    /// assert_eq!(DriverError::Closed.robot_code(), None);
    /// ```
    pub fn robot_code(&self) -> Option<u16> {
        match self {
            Self::Refused { code } | Self::SafeStop { code } | Self::BadWelcome { code } => {
                Some(*code)
            }
            Self::InUse => Some(3001),
            Self::MotionError => Some(3005),
            Self::EStop => Some(3070),
            _ => None,
        }
    }
}

impl fmt::Display for DriverError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Io { kind } => write!(f, "socket error: {kind}"),
            Self::Closed => write!(f, "the robot closed the connection"),
            Self::Timeout { waited_ms } => write!(f, "no reply from the robot in {waited_ms} ms"),
            Self::InUse => write!(f, "another client controls the robot [3001]"),
            Self::BadWelcome { code } => write!(f, "expected the [3000] welcome, got [{code}]"),
            Self::Refused { code } => write!(f, "command refused [{code}]"),
            Self::MotionError => write!(f, "motion error [3005]"),
            Self::EStop => write!(f, "E-stop [3070]"),
            Self::SafeStop { code } => write!(f, "safe stop [{code}]"),
            Self::RobotError => write!(f, "the robot reports an error or lost activation"),
            Self::Paused => write!(f, "the robot's motion is paused"),
            Self::Malformed { error } => write!(f, "malformed frame from the robot: {error}"),
            Self::Encode { error } => write!(f, "command not encodable: {error}"),
            Self::WriteStalled {
                budget_us,
                written,
                len,
            } => write!(
                f,
                "the robot stopped reading: {written} of {len} bytes written in the {budget_us} µs tick budget"
            ),
            Self::InvalidConfig => write!(f, "driver configuration out of range"),
        }
    }
}

impl std::error::Error for DriverError {}

fn io_error(e: &io::Error) -> DriverError {
    match e.kind() {
        io::ErrorKind::TimedOut | io::ErrorKind::WouldBlock => {
            DriverError::Timeout { waited_ms: 0 }
        }
        io::ErrorKind::ConnectionReset
        | io::ErrorKind::ConnectionAborted
        | io::ErrorKind::BrokenPipe
        | io::ErrorKind::UnexpectedEof => DriverError::Closed,
        kind => DriverError::Io { kind },
    }
}

fn millis(d: Duration) -> u32 {
    u32::try_from(d.as_millis()).unwrap_or(u32::MAX)
}

/// Joint positions with the robot's timestamp.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TimedJoints {
    /// Robot timestamp, µs.
    pub t_us: u64,
    /// Joint positions, degrees.
    pub q_deg: [f64; 6],
}

/// Typestate: connected, feed on the control port, motors off (or in whatever state another
/// session left them: the driver never resumes by itself).
#[derive(Debug)]
pub struct Connected;
/// Typestate: motors activated.
#[derive(Debug)]
pub struct Activated;
/// Typestate: homed and `SetVelTimeout` sent: velocity streaming allowed.
#[derive(Debug)]
pub struct Homed;

mod sealed {
    pub trait Sealed {}
    impl Sealed for super::Connected {}
    impl Sealed for super::Activated {}
    impl Sealed for super::Homed {}
}

/// What a driver can do now: its bring-up state, or `Faulted` once a fault is latched (then
/// it refuses everything until a new connection).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LinkState {
    /// [`Connected`].
    Connected,
    /// [`Activated`].
    Activated,
    /// [`Homed`]: streaming allowed.
    Homed,
    /// A fault was latched: no more commands are sent on this connection.
    Faulted(DriverError),
}

/// One of [`Connected`], [`Activated`], [`Homed`].
pub trait DriverState: sealed::Sealed {
    /// The [`LinkState`] of this bring-up state when no fault is latched.
    const STATE: LinkState;
}
impl DriverState for Connected {
    const STATE: LinkState = LinkState::Connected;
}
impl DriverState for Activated {
    const STATE: LinkState = LinkState::Activated;
}
impl DriverState for Homed {
    const STATE: LinkState = LinkState::Homed;
}

/// Which wait a write may spend.
#[derive(Clone, Copy)]
enum Budget {
    /// Up to [`DriverConfig::reply_timeout`] (bring-up).
    Reply,
    /// Up to [`DriverConfig::tick_budget`] (a control tick).
    Tick,
}

/// Bytes per socket read in the driver's pump.
const READ_CHUNK: usize = 128;
/// Reads per pump at most (64 KiB).
const READS_PER_PUMP: usize = 512;

struct Link {
    addr: SocketAddr,
    config: DriverConfig,
    stream: TcpStream,
    parser: MessageParser,
    status: Option<RobotStatus>,
    joints: Option<TimedJoints>,
    target: Option<TimedJoints>,
    cycle_us: Option<u64>,
    last_rx: Instant,
    fault: Option<DriverError>,
    armed: bool,
    next_id: u32,
}

impl Link {
    fn open(addr: SocketAddr, config: DriverConfig) -> Result<Self, DriverError> {
        config.validate()?;
        let stream =
            TcpStream::connect_timeout(&addr, config.connect_timeout).map_err(|e| io_error(&e))?;
        stream.set_nodelay(true).map_err(|e| io_error(&e))?;
        stream.set_nonblocking(true).map_err(|e| io_error(&e))?;
        Ok(Self {
            addr,
            config,
            stream,
            parser: MessageParser::new(),
            status: None,
            joints: None,
            target: None,
            cycle_us: None,
            last_rx: Instant::now(),
            fault: None,
            armed: false,
            next_id: 1,
        })
    }

    fn latch(&mut self, e: DriverError) -> DriverError {
        if self.fault.is_none() {
            // From now on nothing is sent: the robot's velocity timeout stops the arm.
            self.fault = Some(e);
        }
        self.fault.unwrap_or(e)
    }

    fn check(&self) -> Result<(), DriverError> {
        match self.fault {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }

    /// Writes `cmd`, waiting up to the reply timeout for the socket (bring-up commands).
    fn send(&mut self, cmd: &Command) -> Result<(), DriverError> {
        self.send_within(cmd, Budget::Reply)
    }

    /// Writes `cmd`; while the socket's buffers are full it waits, but never longer than the
    /// budget (module docs of [`DriverConfig::tick_budget`]).
    fn send_within(&mut self, cmd: &Command, budget: Budget) -> Result<(), DriverError> {
        self.check()?;
        let mut buf = [0u8; MAX_FRAME + 1];
        let n = match cmd.encode(&mut buf) {
            Ok(n) => n,
            Err(error) => return Err(self.latch(DriverError::Encode { error })),
        };
        let frame = buf.get(..n).unwrap_or_default();
        let mut bytes = frame;
        let limit = match budget {
            Budget::Reply => self.config.reply_timeout,
            Budget::Tick => self.config.tick_budget,
        };
        let start = Instant::now();
        let deadline = after(start, limit);
        // Bounded: each wait sleeps at most POLL, so the deadline passes within this count.
        let max_iters = limit.as_micros() / POLL.as_micros() + 2;
        for _ in 0..max_iters {
            if bytes.is_empty() {
                return Ok(());
            }
            match self.stream.write(bytes) {
                Ok(0) => return Err(self.latch(DriverError::Closed)),
                Ok(k) => bytes = bytes.get(k..).unwrap_or_default(),
                Err(e) if e.kind() == io::ErrorKind::WouldBlock => {
                    let now = Instant::now();
                    if now >= deadline {
                        break;
                    }
                    thread::sleep(POLL.min(deadline.saturating_duration_since(now)));
                }
                Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
                Err(e) => return Err(self.latch(io_error(&e))),
            }
        }
        if bytes.is_empty() {
            return Ok(());
        }
        let e = match budget {
            Budget::Reply => DriverError::Timeout {
                waited_ms: millis(limit),
            },
            Budget::Tick => DriverError::WriteStalled {
                budget_us: u32::try_from(limit.as_micros()).unwrap_or(u32::MAX),
                written: u16::try_from(frame.len() - bytes.len()).unwrap_or(u16::MAX),
                len: u16::try_from(frame.len()).unwrap_or(u16::MAX),
            },
        };
        Err(self.latch(e))
    }

    /// Handles one message: updates the state, latches faults.
    fn absorb(&mut self, msg: &Message) {
        let code = msg.code;
        let text_flag = |msg: &Message| match &msg.payload {
            Payload::Text(t) => t.trim() != "0",
            _ => true,
        };
        match (&msg.payload, code) {
            (_, 1000..=1999 | 3003) => {
                self.latch(DriverError::Refused { code });
            }
            (_, 3001) => {
                self.latch(DriverError::InUse);
            }
            (_, 3005) => {
                self.latch(DriverError::MotionError);
            }
            (_, 3070) if text_flag(msg) => {
                self.latch(DriverError::EStop);
            }
            (_, 3080..=3087) if text_flag(msg) => {
                self.latch(DriverError::SafeStop { code });
            }
            (Payload::Status(s), _) => {
                self.status = Some(*s);
                if self.armed && (s.error || !s.activated) {
                    self.latch(DriverError::RobotError);
                } else if self.armed && s.paused {
                    self.latch(DriverError::Paused);
                }
            }
            (Payload::TimedJoints { t_us, q_deg }, 2210) => {
                self.joints = Some(TimedJoints {
                    t_us: *t_us,
                    q_deg: *q_deg,
                });
            }
            (Payload::TimedJoints { t_us, q_deg }, 2200) => {
                self.target = Some(TimedJoints {
                    t_us: *t_us,
                    q_deg: *q_deg,
                });
            }
            (Payload::Timestamp(t), 2230) => self.cycle_us = Some(*t),
            _ => {}
        }
    }

    /// Reads what is available and handles every message; `want` is offered each message and
    /// the first it accepts is returned. Returns whether the socket had data.
    ///
    /// Allocation-free (the control thread polls this every tick): a read takes at most
    /// [`READ_CHUNK`] bytes, and since every frame ends with a NUL after at least one byte, it
    /// yields at most `READ_CHUNK / 2` messages, which a fixed-capacity list holds.
    fn pump(
        &mut self,
        want: &mut impl FnMut(&Message) -> bool,
        found: &mut Option<Message>,
    ) -> Result<bool, DriverError> {
        let mut buf = [0u8; READ_CHUNK];
        let mut got_data = false;
        // Bounded: at most READS_PER_PUMP reads (64 KiB) per call.
        for _ in 0..READS_PER_PUMP {
            match self.stream.read(&mut buf) {
                Ok(0) => return Err(self.latch(DriverError::Closed)),
                Ok(n) => {
                    got_data = true;
                    self.last_rx = Instant::now();
                    let mut msgs: HVec<Result<Message, ParseError>, { READ_CHUNK / 2 }> =
                        HVec::new();
                    let mut overflow = false;
                    self.parser.push(buf.get(..n).unwrap_or_default(), |m| {
                        overflow |= msgs.push(m).is_err();
                    });
                    if overflow {
                        // Cannot happen (see above); refuse rather than drop a message.
                        self.latch(DriverError::Malformed {
                            error: ParseError::Oversized { len: n },
                        });
                    }
                    for m in msgs {
                        match m {
                            Ok(msg) => {
                                self.absorb(&msg);
                                if found.is_none() && want(&msg) {
                                    *found = Some(msg);
                                }
                            }
                            Err(error) => {
                                self.latch(DriverError::Malformed { error });
                            }
                        }
                    }
                }
                Err(e) if e.kind() == io::ErrorKind::WouldBlock => break,
                Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
                Err(e) => return Err(self.latch(io_error(&e))),
            }
        }
        Ok(got_data)
    }

    /// Non-blocking: handles what arrived; checks the feed is alive once armed.
    fn poll(&mut self) -> Result<(), DriverError> {
        self.check()?;
        let mut found = None;
        self.pump(&mut |_| false, &mut found)?;
        self.check()?;
        let silent = self.last_rx.elapsed();
        if self.armed && silent > self.config.feed_timeout {
            let waited_ms = millis(silent);
            return Err(self.latch(DriverError::Timeout { waited_ms }));
        }
        Ok(())
    }

    /// Blocks until a message `want` accepts arrives (bounded by the reply timeout).
    fn wait_for(&mut self, mut want: impl FnMut(&Message) -> bool) -> Result<Message, DriverError> {
        self.check()?;
        let timeout = self.config.reply_timeout;
        let deadline = after(Instant::now(), timeout);
        let max_iters = timeout.as_micros() / POLL.as_micros() + 2;
        let mut found = None;
        for _ in 0..max_iters {
            let got = self.pump(&mut want, &mut found)?;
            self.check()?;
            if let Some(msg) = found.take() {
                return Ok(msg);
            }
            if Instant::now() >= deadline {
                break;
            }
            if !got {
                thread::sleep(POLL);
            }
        }
        Err(self.latch(DriverError::Timeout {
            waited_ms: millis(timeout),
        }))
    }

    fn next_id(&mut self) -> u32 {
        let id = self.next_id;
        self.next_id = self.next_id.wrapping_add(1).max(1);
        id
    }

    /// `SyncCmdQueue(n)` and wait for `[2097][n]`: everything sent before has been answered.
    fn sync(&mut self) -> Result<(), DriverError> {
        let id = self.next_id();
        self.send(&Command::SyncCmdQueue(id))?;
        self.wait_for(|m| m.code == 2097 && m.payload == Payload::Id(id))
            .map(|_| ())
    }

    fn status_now(&mut self) -> Result<RobotStatus, DriverError> {
        self.sync()?;
        self.send(&Command::GetStatusRobot)?;
        let msg = self.wait_for(|m| m.code == 2007)?;
        match msg.payload {
            Payload::Status(s) => Ok(s),
            _ => Err(self.latch(DriverError::RobotError)),
        }
    }
}

/// A Meca500 on its control port, in bring-up state `S` ([`Connected`], [`Activated`],
/// [`Homed`]).
pub struct Meca500<S: DriverState> {
    link: Link,
    _state: PhantomData<S>,
}

impl<S: DriverState> fmt::Debug for Meca500<S> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Meca500")
            .field("addr", &self.link.addr)
            .field("state", &core::any::type_name::<S>())
            .field("fault", &self.link.fault)
            .finish()
    }
}

impl<S: DriverState> Meca500<S> {
    fn into_state<T: DriverState>(self) -> Meca500<T> {
        Meca500 {
            link: self.link,
            _state: PhantomData,
        }
    }

    /// The first fault seen on this connection, if any. Once set, every call returns it.
    pub fn fault(&self) -> Option<DriverError> {
        self.link.fault
    }

    /// Whether a fault was latched (the driver then refuses everything).
    pub fn is_faulted(&self) -> bool {
        self.link.fault.is_some()
    }

    /// The bring-up state, or [`LinkState::Faulted`] with the latched fault.
    ///
    /// ```
    /// use endoctl::host::drivers::meca500::{DriverConfig, LinkState, Meca500};
    /// use endoctl::host::meca500_sim::{SimConfig, Simulator};
    /// let sim = Simulator::start(SimConfig::new("127.0.0.1:0".parse()?))?;
    /// let robot = Meca500::connect(sim.local_addr(), DriverConfig::default())?;
    /// assert_eq!(robot.state(), LinkState::Connected);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn state(&self) -> LinkState {
        match self.link.fault {
            Some(e) => LinkState::Faulted(e),
            None => S::STATE,
        }
    }

    /// The last `[2007]` status received.
    pub fn status(&self) -> Option<RobotStatus> {
        self.link.status
    }

    /// The last measured joints (`[2210]`, streamed every monitoring interval).
    pub fn joints(&self) -> Option<TimedJoints> {
        self.link.joints
    }

    /// The last target joints (`[2200]`).
    pub fn target_joints(&self) -> Option<TimedJoints> {
        self.link.target
    }

    /// The last end-of-cycle timestamp (`[2230]`, µs).
    pub fn cycle_us(&self) -> Option<u64> {
        self.link.cycle_us
    }

    /// Handles everything that has arrived without blocking; once activated, a control port
    /// silent for [`DriverConfig::feed_timeout`] is a [`DriverError::Timeout`].
    pub fn poll(&mut self) -> Result<(), DriverError> {
        self.link.poll()
    }

    /// `SyncCmdQueue`: returns when every command sent before has been answered (a refusal
    /// among them is returned as its error).
    pub fn sync(&mut self) -> Result<(), DriverError> {
        self.link.sync()
    }

    /// `GetStatusRobot`, synchronously.
    pub fn read_status(&mut self) -> Result<RobotStatus, DriverError> {
        self.link.status_now()
    }

    /// `GetRtJointPos`, synchronously: the measured joints with their timestamp.
    pub fn read_joints(&mut self) -> Result<TimedJoints, DriverError> {
        self.link.sync()?;
        self.link.send(&Command::GetRtJointPos)?;
        let msg = self.link.wait_for(|m| m.code == 2210)?;
        match msg.payload {
            Payload::TimedJoints { t_us, q_deg } => Ok(TimedJoints { t_us, q_deg }),
            _ => Err(self.link.latch(DriverError::RobotError)),
        }
    }

    /// Sends one command as is, without waiting (for commands the typed API does not cover).
    /// The robot still refuses motion it is not ready for (1005/1006/1011); that refusal
    /// comes back as [`DriverError::Refused`] from a later call.
    pub fn send_command(&mut self, cmd: &Command) -> Result<(), DriverError> {
        self.link.send(cmd)
    }

    /// Closes this connection and opens a new one to the same robot, starting again from
    /// [`Connected`] whatever the state or fault: nothing is resumed.
    pub fn reconnect(self) -> Result<Meca500<Connected>, DriverError> {
        let (addr, config) = (self.link.addr, self.link.config);
        drop(self);
        Meca500::connect(addr, config)
    }

    /// Closes the connection (the robot pauses if it was moving).
    pub fn disconnect(self) {
        drop(self);
    }
}

impl Meca500<Connected> {
    /// Connects to the control port, checks the `[3000]` welcome, asks for the feed on the
    /// control port (`SetCtrlPortMonitoring(1)`, waits for `[2007]`), sets the monitoring
    /// interval and the measured-joints feed (`SetRealTimeMonitoring(2210)`).
    pub fn connect(addr: SocketAddr, config: DriverConfig) -> Result<Self, DriverError> {
        let mut link = Link::open(addr, config)?;
        let first = link.wait_for(|_| true);
        match first {
            Ok(msg) if msg.code == 3000 => {}
            Ok(msg) => return Err(link.latch(DriverError::BadWelcome { code: msg.code })),
            Err(e) => return Err(e),
        }
        link.send(&Command::SetCtrlPortMonitoring(true))?;
        link.wait_for(|m| m.code == 2007)?;
        link.send(&Command::SetMonitoringInterval(
            config.monitoring_interval_s,
        ))?;
        let mut codes = HVec::new();
        let _ = codes.push(2210);
        link.send(&Command::SetRealTimeMonitoring(codes))?;
        link.sync()?;
        Ok(Self {
            link,
            _state: PhantomData,
        })
    }

    /// `ResetError` (waits for `[2005]` or `[2006]`). An operator action: it never restarts
    /// motion, and it does not clear a fault latched by this driver (reconnect for that).
    pub fn reset_error(&mut self) -> Result<(), DriverError> {
        self.link.send(&Command::ResetError)?;
        self.link.wait_for(|m| matches!(m.code, 2005 | 2006))?;
        Ok(())
    }

    /// `ResumeMotion` (waits for `[2043]`): an operator action after a pause, for example the
    /// safety stop the robot makes when a connection drops. Never called by the driver itself.
    pub fn resume_motion(&mut self) -> Result<(), DriverError> {
        self.link.send(&Command::ResumeMotion)?;
        self.link.wait_for(|m| m.code == 2043)?;
        Ok(())
    }

    /// `ActivateRobot`: waits for `[2000]`/`[2001]` and a status that says activated, not in
    /// error and not paused ([`DriverError::Paused`]: see [`resume_motion`](Self::resume_motion)).
    pub fn activate(mut self) -> Result<Meca500<Activated>, DriverError> {
        self.link.send(&Command::ActivateRobot)?;
        self.link.wait_for(|m| matches!(m.code, 2000 | 2001))?;
        let s = self.link.status_now()?;
        if !s.activated || s.error {
            return Err(self.link.latch(DriverError::RobotError));
        }
        if s.paused {
            return Err(self.link.latch(DriverError::Paused));
        }
        self.link.armed = true;
        self.link.last_rx = Instant::now();
        Ok(self.into_state())
    }
}

impl Meca500<Activated> {
    /// `Home` (waits for `[2002]`/`[2003]`), then `SetVelTimeout(config.vel_timeout_s)`, so
    /// that in [`Homed`] the robot stops by itself when the host stops streaming.
    pub fn home(mut self) -> Result<Meca500<Homed>, DriverError> {
        self.link.send(&Command::Home)?;
        self.link.wait_for(|m| matches!(m.code, 2002 | 2003))?;
        self.link
            .send(&Command::SetVelTimeout(self.link.config.vel_timeout_s))?;
        let s = self.link.status_now()?;
        if !s.homed || s.error {
            return Err(self.link.latch(DriverError::RobotError));
        }
        if s.paused {
            return Err(self.link.latch(DriverError::Paused));
        }
        Ok(self.into_state())
    }

    /// `DeactivateRobot` (waits for `[2004]`).
    pub fn deactivate(mut self) -> Result<Meca500<Connected>, DriverError> {
        self.link.armed = false;
        self.link.send(&Command::DeactivateRobot)?;
        self.link.wait_for(|m| m.code == 2004)?;
        Ok(self.into_state())
    }
}

impl Meca500<Homed> {
    /// One control tick: handles what arrived (any fault is returned and nothing is sent), then
    /// sends `MoveJointsVel(w)` (deg/s). Call once per tick; when the calls stop, the robot
    /// ramps to zero after the velocity timeout. A non-finite `w` is refused (and latched).
    /// Bounded in time: the reads never wait, and the write waits at most
    /// [`DriverConfig::tick_budget`] for a full socket, then fails with
    /// [`DriverError::WriteStalled`] (F10): the control loop is never blocked by the robot link.
    pub fn move_joints_vel(&mut self, w_deg_s: &[f64; 6]) -> Result<(), DriverError> {
        self.link.poll()?;
        self.link
            .send_within(&Command::MoveJointsVel(*w_deg_s), Budget::Tick)
    }

    /// `SetVelTimeout(t)` (s, 0.001–1).
    pub fn set_vel_timeout(&mut self, t_s: f64) -> Result<(), DriverError> {
        if !(0.001..=1.0).contains(&t_s) {
            return Err(DriverError::InvalidConfig);
        }
        self.link.send(&Command::SetVelTimeout(t_s))
    }

    /// `SetCheckpoint(id)` and wait for `[3030][id]`: the queue is done and the robot stands
    /// still.
    pub fn wait_checkpoint(&mut self, id: u32) -> Result<(), DriverError> {
        self.link.send(&Command::SetCheckpoint(id))?;
        self.link
            .wait_for(|m| m.code == 3030 && m.payload == Payload::Id(id))
            .map(|_| ())
    }

    /// `DeactivateRobot` (waits for `[2004]`).
    pub fn deactivate(mut self) -> Result<Meca500<Connected>, DriverError> {
        self.link.armed = false;
        self.link.send(&Command::DeactivateRobot)?;
        self.link.wait_for(|m| m.code == 2004)?;
        Ok(self.into_state())
    }
}
