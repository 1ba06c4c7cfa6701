//! Host only (std): a Meca500 R3 protocol simulator server that Mecademic's official client
//! accepts. It owns the TCP server, the sessions and the robot's protocol states
//! ([`RobotModel`]); it uses the core's protocol codec and kinematics, the shared arm model
//! ([`ArmModel`](crate::host::arm::ArmModel)) and std.
//!
//! [`Simulator::start`] binds a loopback TCP port and serves the control protocol of firmware
//! 9.3 (`docs/meca500.md`): the welcome `[3000]`, the exchange mecademicpy's `Connect()` needs, the
//! real-time feed on the control port after `SetCtrlPortMonitoring(1)` (2200, 2201, 2230 always,
//! 2210/2211 when enabled, every monitoring interval, integer µs timestamps), activation, homing,
//! velocity mode (`MoveJointsVel`, `MoveLinVelWrf`, `MoveLinVelTrf`) with the velocity timeout,
//! checkpoints, `SyncCmdQueue`, pause/clear/reset, and one control client at a time (a second
//! one gets `[3001]` and is closed).
//!
//! Each control connection is a sans-I/O [`Session`] (bytes in, bytes out, the time passed in,
//! bounded buffers) that the server's session thread connects to its `TcpStream`.
//!
//! The robot itself is the pure [`RobotModel`], stepped with the real elapsed time by the server;
//! tests can step it directly. Faults are injected through [`SimHandle::inject`]. Every loop is
//! bounded in count and time: the server stops by itself after [`SimConfig::max_runtime`].
//!
//! ```no_run
//! use endoctl::host::meca500_sim::{SimConfig, Simulator};
//! let sim = Simulator::start(SimConfig::new("127.0.0.1:0".parse()?))?;
//! println!("listening on {}", sim.local_addr());
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use std::prelude::rust_2024::*;
use std::{eprintln, format};
mod model;
mod session;

pub use model::{
    ACCEL_PER_SPEED_LIMIT, CART_SPEED_LIMITS, DEFAULT_VEL_TIMEOUT_S, MAX_STEP_S, MAX_SUBSTEP_S,
    Out, QUEUE_CAPACITY, RobotModel, joint_velocities_for_twist,
};
pub use session::{OUTPUT_CAP, OUTPUT_RESERVE, Session};

use std::collections::VecDeque;
use std::fmt;
use std::io::{self, Read, Write};
use std::net::{Shutdown, SocketAddr, TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::{self, JoinHandle};
use std::time::{Duration, Instant};

use crate::meca500::protocol::{MAX_FRAME, Message};
use crate::meca500::{flange_pose, mecademic_from_pose};

/// The welcome text (`[3000]`): model, revision and firmware version.
pub const WELCOME: &str = "Connected to Meca500 R3 v9.3.0";
/// The reply to a second control client (`[3001]`), which is then closed.
pub const ALREADY_CONNECTED: &str = "Another user is already connected, closing connection.";
/// `GetFwVersionFull` (`[2082]`); agrees with [`WELCOME`].
pub const FW_VERSION_FULL: &str = "9.3.0.1213-sim";
/// `GetRobotSerial` (`[2083]`).
pub const SERIAL: &str = "m500-00000001";
/// Default monitoring interval (s), as the robot reports it.
pub const DEFAULT_MONITORING_INTERVAL_S: f64 = 0.015;
/// Bytes written by [`Injection::Garbage`]: a frame that is not `[code][payload]`.
pub const GARBAGE: &[u8] = b"[22x0][\x01garbage,,]\0";
/// Polling period of the accept and session loops.
const POLL: Duration = Duration::from_millis(1);
/// Longest duration added to an `Instant` (keeps the addition from overflowing).
const MAX_WAIT: Duration = Duration::from_secs(7 * 24 * 3600);

/// `t + d`, with `d` capped at a week so that the addition cannot overflow.
fn after(t: Instant, d: Duration) -> Instant {
    t.checked_add(d.min(MAX_WAIT)).unwrap_or(t)
}

/// What to serve and for how long.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub struct SimConfig {
    /// Address to listen on (port 0 = any free port). Must be loopback unless
    /// `allow_non_loopback`.
    pub bind: SocketAddr,
    /// Permit a non-loopback `bind`.
    pub allow_non_loopback: bool,
    /// The server (and any session) stops by itself after this long.
    pub max_runtime: Duration,
    /// Log the exchange (without the cyclic feed) to stderr.
    pub log: bool,
    /// Joints at start (degrees).
    pub initial_joints_deg: [f64; 6],
}

impl SimConfig {
    /// Loopback only, 10 min runtime, no log, joints at zero.
    ///
    /// ```
    /// use endoctl::host::meca500_sim::SimConfig;
    /// let cfg = SimConfig::new("127.0.0.1:0".parse().unwrap());
    /// assert!(!cfg.allow_non_loopback);
    /// ```
    pub fn new(bind: SocketAddr) -> Self {
        Self {
            bind,
            allow_non_loopback: false,
            max_runtime: Duration::from_secs(600),
            log: false,
            initial_joints_deg: [0.0; 6],
        }
    }

    /// Sets [`max_runtime`](Self::max_runtime).
    pub fn with_max_runtime(mut self, max_runtime: Duration) -> Self {
        self.max_runtime = max_runtime;
        self
    }

    /// Sets [`log`](Self::log).
    pub fn with_log(mut self, log: bool) -> Self {
        self.log = log;
        self
    }

    /// Sets [`allow_non_loopback`](Self::allow_non_loopback).
    pub fn with_allow_non_loopback(mut self, allow: bool) -> Self {
        self.allow_non_loopback = allow;
        self
    }

    /// Sets [`initial_joints_deg`](Self::initial_joints_deg).
    pub fn with_initial_joints_deg(mut self, q_deg: [f64; 6]) -> Self {
        self.initial_joints_deg = q_deg;
        self
    }
}

/// Why the simulator could not start.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum SimError {
    /// The bind address is not loopback and non-loopback binds were not allowed.
    NonLoopback,
    /// Binding or configuring the listener failed.
    Io {
        /// The OS error kind.
        kind: io::ErrorKind,
    },
    /// The server thread could not be spawned.
    Spawn,
}

impl fmt::Display for SimError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::NonLoopback => write!(f, "refusing a non-loopback bind address"),
            Self::Io { kind } => write!(f, "listener I/O error: {kind}"),
            Self::Spawn => write!(f, "could not spawn the server thread"),
        }
    }
}

impl std::error::Error for SimError {}

/// A fault to inject.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum Injection {
    /// Motion error: `[3005]`, the robot stops and refuses motion (1011) until `ResetError`.
    MotionError,
    /// E-stop: `[3070][1]`, motors off, in error until `ResetError`.
    EStop,
    /// A safe-stop condition `[308x][1]` (code 3080–3087).
    SafeStop(u16),
    /// Close the control connection (the robot pauses with a safety stop).
    DropConnection,
    /// Neither read nor answer anything (feed included) for this long.
    Stall(Duration),
    /// Write [`GARBAGE`] on the control connection.
    Garbage,
}

/// The simulator: see the module documentation.
#[derive(Debug)]
pub struct Simulator;

struct State {
    model: RobotModel,
    last: Instant,
    outbox: VecDeque<Out>,
    link_faults: VecDeque<Injection>,
    control_connected: bool,
    sessions: u32,
    rejected: u32,
}

impl State {
    fn advance(&mut self, now: Instant) {
        let dt = now.saturating_duration_since(self.last).as_secs_f64();
        self.last = now;
        let outbox = &mut self.outbox;
        self.model.step(dt, &mut |o| outbox.push_back(o));
    }
}

struct Shared {
    stop: AtomicBool,
    state: Mutex<State>,
    log: bool,
}

impl Shared {
    fn lock(&self) -> MutexGuard<'_, State> {
        // A poisoned lock only means another thread panicked mid-update; the state is still
        // plain data, keep serving.
        self.state
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
    }
}

/// A running simulator. Dropping it stops the server and joins its threads.
pub struct SimHandle {
    addr: SocketAddr,
    shared: Arc<Shared>,
    thread: Option<JoinHandle<()>>,
}

impl fmt::Debug for SimHandle {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("SimHandle")
            .field("addr", &self.addr)
            .finish()
    }
}

impl Simulator {
    /// Binds `config.bind` and serves in background threads until [`SimHandle::shutdown`], drop,
    /// or `config.max_runtime`.
    pub fn start(config: SimConfig) -> Result<SimHandle, SimError> {
        if !config.bind.ip().is_loopback() && !config.allow_non_loopback {
            return Err(SimError::NonLoopback);
        }
        let listener =
            TcpListener::bind(config.bind).map_err(|e| SimError::Io { kind: e.kind() })?;
        listener
            .set_nonblocking(true)
            .map_err(|e| SimError::Io { kind: e.kind() })?;
        let addr = listener
            .local_addr()
            .map_err(|e| SimError::Io { kind: e.kind() })?;
        let shared = Arc::new(Shared {
            stop: AtomicBool::new(false),
            state: Mutex::new(State {
                model: RobotModel::new(config.initial_joints_deg),
                last: Instant::now(),
                outbox: VecDeque::new(),
                link_faults: VecDeque::new(),
                control_connected: false,
                sessions: 0,
                rejected: 0,
            }),
            log: config.log,
        });
        let worker = Arc::clone(&shared);
        let thread = thread::Builder::new()
            .name("meca500-sim".into())
            .spawn(move || serve(listener, worker, config))
            .map_err(|_| SimError::Spawn)?;
        Ok(SimHandle {
            addr,
            shared,
            thread: Some(thread),
        })
    }
}

impl SimHandle {
    /// The address the server listens on.
    pub fn local_addr(&self) -> SocketAddr {
        self.addr
    }

    /// Injects a fault. Robot faults take effect at once; link faults on the current control
    /// connection within a polling period (1 ms).
    pub fn inject(&self, injection: Injection) {
        let mut state = self.shared.lock();
        state.advance(Instant::now());
        let State { model, outbox, .. } = &mut *state;
        let mut push = |o| outbox.push_back(o);
        match injection {
            Injection::MotionError => model.inject_motion_error(&mut push),
            Injection::EStop => model.inject_estop(&mut push),
            Injection::SafeStop(code) => model.inject_safe_stop(code, &mut push),
            Injection::DropConnection | Injection::Stall(_) | Injection::Garbage => {
                state.link_faults.push_back(injection);
            }
        }
    }

    /// A copy of the robot model, advanced to now.
    pub fn robot(&self) -> RobotModel {
        let mut state = self.shared.lock();
        state.advance(Instant::now());
        state.model.clone()
    }

    /// The joints now (degrees) and the velocity commands received so far, without copying the
    /// model (what the digital twin's plant reads every millisecond).
    ///
    /// ```
    /// use endoctl::host::meca500_sim::{SimConfig, Simulator};
    /// let sim = Simulator::start(SimConfig::new("127.0.0.1:0".parse()?).with_initial_joints_deg([10.0, 0.0, 0.0, 0.0, 0.0, 0.0]))?;
    /// let (q, commands) = sim.joints_deg();
    /// assert_eq!((q[0], commands), (10.0, 0));
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn joints_deg(&self) -> ([f64; 6], u64) {
        let mut state = self.shared.lock();
        state.advance(Instant::now());
        (state.model.joints_deg(), state.model.velocity_commands())
    }

    /// Control sessions accepted so far.
    pub fn sessions(&self) -> u32 {
        self.shared.lock().sessions
    }

    /// Clients refused with `[3001]` so far.
    pub fn rejected(&self) -> u32 {
        self.shared.lock().rejected
    }

    /// Whether a control client is connected.
    pub fn control_connected(&self) -> bool {
        self.shared.lock().control_connected
    }

    /// Stops the server and joins its threads.
    pub fn shutdown(mut self) {
        self.stop_and_join();
    }

    /// Blocks until the server stops by itself (after its `max_runtime`).
    pub fn wait(mut self) {
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }

    fn stop_and_join(&mut self) {
        self.shared.stop.store(true, Ordering::SeqCst);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

impl Drop for SimHandle {
    fn drop(&mut self) {
        self.stop_and_join();
    }
}

fn log_line(enabled: bool, dir: &str, text: &str) {
    if enabled {
        eprintln!("meca500-sim {dir} {text}");
    }
}

/// Accept loop: bounded by `max_runtime` (and so in count, one iteration per poll period).
fn serve(listener: TcpListener, shared: Arc<Shared>, config: SimConfig) {
    let start = Instant::now();
    let deadline = after(start, config.max_runtime);
    let max_iters = config.max_runtime.min(MAX_WAIT).as_millis() / POLL.as_millis().max(1) + 1;
    let mut session: Option<JoinHandle<()>> = None;
    let mut iters: u128 = 0;
    while iters < max_iters && !shared.stop.load(Ordering::SeqCst) && Instant::now() < deadline {
        iters += 1;
        match listener.accept() {
            Ok((stream, peer)) => {
                // The robot handles a close before a later connect: give a session whose
                // client has just gone a moment to notice (bounded) before calling it busy.
                let mut busy = shared.lock().control_connected;
                for _ in 0..100 {
                    if !busy {
                        break;
                    }
                    thread::sleep(POLL);
                    busy = shared.lock().control_connected;
                }
                if busy {
                    log_line(
                        shared.log,
                        "xx",
                        &format!("{peer}: [3001] (already in use)"),
                    );
                    shared.lock().rejected += 1;
                    reject(stream);
                } else {
                    if let Some(old) = session.take() {
                        let _ = old.join();
                    }
                    {
                        let mut state = shared.lock();
                        state.control_connected = true;
                        state.sessions += 1;
                        state.link_faults.clear();
                    }
                    log_line(shared.log, "++", &format!("control client {peer}"));
                    let worker = Arc::clone(&shared);
                    match thread::Builder::new()
                        .name("meca500-sim-session".into())
                        .spawn(move || run_session(stream, &worker, deadline))
                    {
                        Ok(t) => session = Some(t),
                        Err(_) => shared.lock().control_connected = false,
                    }
                }
            }
            Err(e) if e.kind() == io::ErrorKind::WouldBlock => thread::sleep(POLL),
            Err(_) => thread::sleep(POLL),
        }
    }
    shared.stop.store(true, Ordering::SeqCst);
    if let Some(t) = session.take() {
        let _ = t.join();
    }
}

fn reject(mut stream: TcpStream) {
    let _ = stream.set_write_timeout(Some(Duration::from_millis(200)));
    let mut buf = [0u8; MAX_FRAME];
    if let Some(n) = Message::text(3001, ALREADY_CONNECTED)
        .ok()
        .and_then(|msg| msg.encode(&mut buf).ok())
    {
        let _ = stream.write_all(buf.get(..n).unwrap_or_default());
    }
    let _ = stream.flush();
    let _ = stream.shutdown(Shutdown::Both);
}

/// Flange pose `[x, y, z, α, β, γ]` (mm, degrees, Mecademic's mobile XYZ Euler angles) of joints
/// `q_deg`.
///
/// ```
/// use endoctl::host::meca500_sim::pose_of;
/// let p = pose_of(&[0.0; 6]);
/// assert!((p[0] - 190.0).abs() < 1e-9 && (p[2] - 308.0).abs() < 1e-9 && (p[4] - 90.0).abs() < 1e-6);
/// ```
pub fn pose_of(q_deg: &[f64; 6]) -> [f64; 6] {
    let q_rad = q_deg.map(f64::to_radians);
    let ([x, y, z], [a, b, g]) = mecademic_from_pose(&flange_pose(&q_rad));
    [x, y, z, a, b, g]
}

/// One control connection: moves bytes between `stream` and a [`Session`]; bounded by
/// `deadline`, and in count as a safety net.
fn run_session(mut stream: TcpStream, shared: &Shared, deadline: Instant) {
    let _ = stream.set_nodelay(true);
    // Non-blocking reads: socket timeouts are coarse (scheduler ticks), sleeps are not.
    if stream.set_nonblocking(true).is_err() {
        return end_session(shared);
    }
    let now = Instant::now();
    let status = {
        let mut state = shared.lock();
        state.advance(now);
        state.outbox.clear();
        state.model.status()
    };
    let mut session = Session::new(now, status, shared.log);
    let mut rbuf = [0u8; 4096];
    // Bytes read and not yet taken by the session: `rbuf[start..end]`.
    let (mut start, mut end) = (0usize, 0usize);
    // Every iteration makes at least one system call (≥ 1 µs): a safety net behind the
    // deadline.
    let max_iters = deadline
        .saturating_duration_since(now)
        .as_micros()
        .saturating_add(1);
    let mut iters: u128 = 0;
    'session: while iters < max_iters {
        iters += 1;
        let now = Instant::now();
        if shared.stop.load(Ordering::SeqCst) || now >= deadline {
            break;
        }
        // Link faults.
        let faults: Vec<Injection> = shared.lock().link_faults.drain(..).collect();
        for f in faults {
            match f {
                Injection::DropConnection => {
                    log_line(shared.log, "xx", "dropping the connection (injected)");
                    break 'session;
                }
                Injection::Stall(d) => session.stall(now, d),
                Injection::Garbage => session.garbage(),
                _ => {}
            }
        }
        if let Some(left) = session.stalled(now) {
            thread::sleep(POLL.min(left));
            continue;
        }
        if flush(&mut stream, &mut session).is_err() {
            break;
        }
        // Commands: read only once the session took what was read before.
        let mut idle = false;
        if start >= end {
            match stream.read(&mut rbuf) {
                Ok(0) => break,
                Ok(n) => (start, end) = (0, n),
                Err(e) if e.kind() == io::ErrorKind::WouldBlock => idle = true,
                Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
                Err(_) => break,
            }
        }
        {
            let mut state = shared.lock();
            state.advance(Instant::now());
            let State { model, outbox, .. } = &mut *state;
            for o in outbox.drain(..) {
                session.event(o);
            }
            start += session.receive(model, rbuf.get(start..end).unwrap_or_default());
            session.poll(model, Instant::now());
        }
        if flush(&mut stream, &mut session).is_err() {
            break;
        }
        if idle {
            let to_feed = session
                .next_feed()
                .saturating_duration_since(Instant::now());
            thread::sleep(to_feed.clamp(Duration::from_micros(50), POLL));
        }
    }
    let _ = stream.shutdown(Shutdown::Both);
    end_session(shared);
}

/// Sends the session's pending output.
fn flush(stream: &mut TcpStream, session: &mut Session) -> io::Result<()> {
    let n = session.transmit().len();
    if n > 0 {
        write_all(stream, session.transmit())?;
        session.sent(n);
    }
    Ok(())
}

fn end_session(shared: &Shared) {
    let mut state = shared.lock();
    state.advance(Instant::now());
    state.model.connection_dropped();
    state.outbox.clear();
    state.control_connected = false;
    drop(state);
    log_line(shared.log, "--", "control client gone");
}

/// `write_all` on a non-blocking socket, bounded to one second.
fn write_all(stream: &mut TcpStream, mut bytes: &[u8]) -> io::Result<()> {
    let deadline = Instant::now() + Duration::from_secs(1);
    for _ in 0..20_000 {
        if bytes.is_empty() {
            return Ok(());
        }
        match stream.write(bytes) {
            Ok(0) => return Err(io::ErrorKind::WriteZero.into()),
            Ok(n) => bytes = bytes.get(n..).unwrap_or_default(),
            Err(e) if e.kind() == io::ErrorKind::WouldBlock => {
                if Instant::now() >= deadline {
                    break;
                }
                thread::sleep(Duration::from_micros(50));
            }
            Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Err(io::ErrorKind::TimedOut.into())
}
