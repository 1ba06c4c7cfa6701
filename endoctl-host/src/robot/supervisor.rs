//! The Meca500 link's slow side: a thread that takes a lost connection from the control thread,
//! drops it, reconnects (every [`RECONNECT_EVERY`], for as long as the station runs) and, when
//! the operator sends Reset, brings the robot up again ([`homed`]) and hands the control thread a
//! [`Homed`] driver. Everything here may block; the control thread only `try_send`s and
//! `try_recv`s ([`RobotLink`](super::RobotLink)).
//!
//! Why the operator's Reset, not the reconnect, brings the robot back: `ResetError` and
//! `ResumeMotion` are operator actions (`docs/faults.md` F10); a robot that faulted stays
//! stopped until a person has looked at it. The controller is Halted meanwhile and stays Halted
//! until the same Reset reaches it.

use std::net::SocketAddr;
use std::sync::mpsc::{Receiver, RecvTimeoutError, SyncSender, TrySendError, sync_channel};
use std::thread::JoinHandle;
use std::time::{Duration, Instant as StdInstant};

use endoctl::host::drivers::meca500::{Connected, DriverConfig, DriverError, Homed, Meca500};

use super::bring_up::homed;

/// Time between two connection attempts after a loss.
pub const RECONNECT_EVERY: Duration = Duration::from_millis(200);

/// From the control thread to the supervisor.
#[derive(Debug)]
pub enum Request {
    /// The link faulted: the driver (to be dropped here, off the control thread) and its error.
    Lost(Option<Box<Meca500<Homed>>>),
    /// The operator sent Reset: bring the robot up when the link is back.
    Reset,
    /// The station is stopping.
    Stop,
}

/// From the supervisor to the control thread.
#[derive(Debug)]
pub enum Report {
    /// A new connection is open (the robot is not moving; it waits for the operator's Reset).
    LinkUp,
    /// After a Reset: the robot is up again, here is its driver.
    Ready(Box<Meca500<Homed>>),
    /// A reconnect or bring-up failed (the supervisor keeps trying).
    Failed(DriverError),
}

/// The supervisor's channels, held by the control thread's [`RobotLink`](super::RobotLink).
#[derive(Debug)]
pub struct SupervisorPort {
    pub(super) requests: SyncSender<Request>,
    pub(super) reports: Receiver<Report>,
}

/// The supervisor thread.
#[derive(Debug)]
pub struct Supervisor {
    thread: Option<JoinHandle<()>>,
    stop: SyncSender<Request>,
}

enum Link {
    Up,
    Down { next_try: StdInstant },
    Connected(Box<Meca500<Connected>>),
}

impl Supervisor {
    /// Starts the thread for the robot at `addr`; returns it and the control thread's port.
    ///
    /// ```
    /// use endoctl::host::drivers::meca500::DriverConfig;
    /// let (sup, _port) = endoctl_host::robot::Supervisor::start("127.0.0.1:9".parse()?, DriverConfig::default())?;
    /// sup.stop();
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn start(
        addr: SocketAddr,
        config: DriverConfig,
    ) -> std::io::Result<(Self, SupervisorPort)> {
        // A handful of slots: the control thread sends at most one Lost per fault and one Reset
        // per operator command; a full queue drops a Reset (the operator sends it again).
        let (requests, inbox) = sync_channel(8);
        let (outbox, reports) = sync_channel(8);
        let thread = std::thread::Builder::new()
            .name("robot-supervisor".into())
            .spawn(move || run(addr, config, &inbox, &outbox))?;
        Ok((
            Self {
                thread: Some(thread),
                stop: requests.clone(),
            },
            SupervisorPort { requests, reports },
        ))
    }

    /// Stops the thread and waits for it.
    pub fn stop(mut self) {
        self.shutdown();
    }

    fn shutdown(&mut self) {
        let _ = self.stop.try_send(Request::Stop);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

impl Drop for Supervisor {
    fn drop(&mut self) {
        self.shutdown();
    }
}

fn send(outbox: &SyncSender<Report>, report: Report) {
    match outbox.try_send(report) {
        Ok(()) | Err(TrySendError::Disconnected(_)) => {}
        // The control thread reads every tick; a full queue means it is gone or stuck, and
        // the report is dropped rather than blocking the supervisor forever.
        Err(TrySendError::Full(r)) => tracing::warn!(?r, "robot supervisor: report queue full"),
    }
}

fn run(
    addr: SocketAddr,
    config: DriverConfig,
    inbox: &Receiver<Request>,
    outbox: &SyncSender<Report>,
) {
    let mut link = Link::Up;
    let mut reset_pending = false;
    loop {
        let wait = match &link {
            Link::Down { next_try } => next_try.saturating_duration_since(StdInstant::now()),
            _ => Duration::from_millis(100),
        };
        match inbox.recv_timeout(wait) {
            Ok(Request::Stop) | Err(RecvTimeoutError::Disconnected) => return,
            Ok(Request::Lost(driver)) => {
                drop(driver);
                tracing::warn!("robot link lost: reconnecting");
                link = Link::Down {
                    next_try: StdInstant::now(),
                };
                reset_pending = false;
            }
            Ok(Request::Reset) => reset_pending = !matches!(link, Link::Up),
            Err(RecvTimeoutError::Timeout) => {}
        }
        link = match link {
            Link::Down { next_try } if StdInstant::now() >= next_try => {
                match Meca500::connect(addr, config) {
                    Ok(c) => {
                        tracing::info!("robot link up again: waiting for the operator's Reset");
                        send(outbox, Report::LinkUp);
                        Link::Connected(Box::new(c))
                    }
                    Err(e) => {
                        send(outbox, Report::Failed(e));
                        Link::Down {
                            next_try: StdInstant::now() + RECONNECT_EVERY,
                        }
                    }
                }
            }
            Link::Connected(c) if reset_pending => {
                reset_pending = false;
                match homed(*c) {
                    Ok(h) => {
                        tracing::info!("robot up again after Reset");
                        send(outbox, Report::Ready(Box::new(h)));
                        Link::Up
                    }
                    Err(e) => {
                        tracing::warn!(%e, "robot bring-up after Reset failed");
                        send(outbox, Report::Failed(e));
                        Link::Down {
                            next_try: StdInstant::now() + RECONNECT_EVERY,
                        }
                    }
                }
            }
            Link::Connected(mut c) => match c.poll() {
                // Keep reading the feed so that the robot's output never backs up.
                Ok(()) => Link::Connected(c),
                Err(e) => {
                    tracing::warn!(%e, "robot link lost again while waiting for Reset");
                    send(outbox, Report::Failed(e));
                    Link::Down {
                        next_try: StdInstant::now() + RECONNECT_EVERY,
                    }
                }
            },
            other => other,
        };
    }
}
