//! Why the monitor could not start.

/// Why the monitor could not start.
#[derive(Debug)]
pub enum MonitorError {
    /// The address is not loopback and remote viewing was not allowed.
    NotLoopback(std::net::SocketAddr),
    /// The address could not be bound.
    Bind(std::io::Error),
    /// The random token could not be drawn.
    Token(String),
    /// A thread or the runtime could not start.
    Thread(std::io::Error),
}

impl core::fmt::Display for MonitorError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::NotLoopback(a) => write!(
                f,
                "monitor: {a} is not a loopback address; add --monitor-allow-remote to serve it"
            ),
            Self::Bind(e) => write!(f, "monitor: bind: {e}"),
            Self::Token(e) => write!(f, "monitor: token: {e}"),
            Self::Thread(e) => write!(f, "monitor: thread: {e}"),
        }
    }
}

impl std::error::Error for MonitorError {}
