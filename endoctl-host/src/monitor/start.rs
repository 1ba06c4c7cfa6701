//! [`Monitor::start`]: the feed thread and the HTTP server thread.

use std::net::SocketAddr;
use std::sync::mpsc::{SyncSender, sync_channel};
use std::sync::{Arc, OnceLock};

use super::server::{App, router};
use super::{CanalGeometry, Live, MonitorError, MonitorOptions, Token};
use crate::operator::CommandSender;
use crate::station::Status;

/// The bound of the monitor's queue from the hub (statuses; beyond it the hub drops and counts).
pub const SUBSCRIBER_CAPACITY: usize = 1_024;

/// A running monitor (module docs of [`monitor`](super)). Its threads end with the process.
#[derive(Debug)]
pub struct Monitor {
    addr: SocketAddr,
    token: Token,
    live: Live,
    commands: Arc<OnceLock<CommandSender>>,
}

impl Monitor {
    /// Binds `options.addr` and starts serving; returns the monitor and the hub subscriber to
    /// pass to [`crate::launch::launch`]. Commands are refused (503) until [`Self::connect`].
    ///
    /// ```
    /// use endoctl_host::monitor::{CanalGeometry, Monitor, MonitorOptions};
    /// let (monitor, subscriber) =
    ///     Monitor::start(&MonitorOptions::loopback(0), CanalGeometry::straight(21.0))?;
    /// assert!(monitor.url().starts_with("http://127.0.0.1:"));
    /// assert!(monitor.url().ends_with(monitor.token().as_str()));
    /// drop(subscriber); // the station has gone
    /// # Ok::<(), endoctl_host::monitor::MonitorError>(())
    /// ```
    pub fn start(
        options: &MonitorOptions,
        geometry: CanalGeometry,
    ) -> Result<(Self, SyncSender<Status>), MonitorError> {
        options.check()?;
        let token = Token::random()?;
        let listener = std::net::TcpListener::bind(options.addr).map_err(MonitorError::Bind)?;
        listener.set_nonblocking(true).map_err(MonitorError::Bind)?;
        let addr = listener.local_addr().map_err(MonitorError::Bind)?;
        let runtime = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
            .map_err(MonitorError::Thread)?;
        let live = Live::default();
        let commands = Arc::new(OnceLock::new());
        let (tx, rx) = sync_channel::<Status>(SUBSCRIBER_CAPACITY);
        {
            let live = live.clone();
            std::thread::Builder::new()
                .name("monitor-feed".into())
                .spawn(move || {
                    for status in rx {
                        live.observe(&status);
                    }
                    live.end();
                })
                .map_err(MonitorError::Thread)?;
        }
        let app = App {
            live: live.clone(),
            token: token.clone(),
            commands: Arc::clone(&commands),
            geometry: Arc::new(geometry),
        };
        std::thread::Builder::new()
            .name("monitor-http".into())
            .spawn(move || {
                runtime.block_on(async move {
                    match tokio::net::TcpListener::from_std(listener) {
                        Ok(l) => {
                            if let Err(e) = axum::serve(l, router(app)).await {
                                tracing::warn!(%e, "monitor: server stopped");
                            }
                        }
                        Err(e) => tracing::warn!(%e, "monitor: listener"),
                    }
                });
            })
            .map_err(MonitorError::Thread)?;
        Ok((
            Self {
                addr,
                token,
                live,
                commands,
            },
            tx,
        ))
    }

    /// What the hosts call: nothing without `options`; else [`Self::start`], the subscriber
    /// added to `subscribers`, and the address printed on stderr as
    /// `monitor: http://ADDR/?token=...`.
    ///
    /// ```
    /// use endoctl_host::monitor::{CanalGeometry, Monitor};
    /// let mut subscribers = Vec::new();
    /// let m = Monitor::start_for(None, CanalGeometry::straight(21.0), &mut subscribers)?;
    /// assert!(m.is_none() && subscribers.is_empty());
    /// # Ok::<(), endoctl_host::monitor::MonitorError>(())
    /// ```
    pub fn start_for(
        options: Option<&MonitorOptions>,
        geometry: CanalGeometry,
        subscribers: &mut Vec<SyncSender<Status>>,
    ) -> Result<Option<Self>, MonitorError> {
        let Some(options) = options else {
            return Ok(None);
        };
        let (monitor, subscriber) = Self::start(options, geometry)?;
        subscribers.push(subscriber);
        eprintln!("monitor: {}", monitor.url());
        Ok(Some(monitor))
    }

    /// Lets the page's commands through to the station (the first sender given stays).
    pub fn connect(&self, commands: CommandSender) {
        let _ = self.commands.set(commands);
    }

    /// The page's address with the token (what the host prints at start).
    pub fn url(&self) -> String {
        format!("http://{}/?token={}", self.addr, self.token.as_str())
    }

    /// The bound address.
    pub fn local_addr(&self) -> SocketAddr {
        self.addr
    }

    /// The command token.
    pub fn token(&self) -> &Token {
        &self.token
    }

    /// The page's view of the run.
    pub fn live(&self) -> &Live {
        &self.live
    }
}
