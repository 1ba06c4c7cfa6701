//! Where the monitor listens.

use std::net::SocketAddr;

use super::MonitorError;

/// Where the monitor listens (`--monitor ADDR`, `--monitor-allow-remote`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MonitorOptions {
    /// The address to listen on (port 0: the OS picks one).
    pub addr: SocketAddr,
    /// Serve on an address that is not loopback (the page and its token travel unencrypted).
    pub allow_remote: bool,
}

impl MonitorOptions {
    /// Loopback only.
    ///
    /// ```
    /// use endoctl_host::monitor::MonitorOptions;
    /// let o = MonitorOptions::loopback(8080);
    /// assert_eq!(o.addr.to_string(), "127.0.0.1:8080");
    /// assert!(o.check().is_ok());
    /// ```
    pub fn loopback(port: u16) -> Self {
        Self {
            addr: SocketAddr::from(([127, 0, 0, 1], port)),
            allow_remote: false,
        }
    }

    /// Refuses an address that is not loopback unless [`Self::allow_remote`].
    ///
    /// ```
    /// use endoctl_host::monitor::MonitorOptions;
    /// let mut o = MonitorOptions { addr: "0.0.0.0:8080".parse()?, allow_remote: false };
    /// assert!(o.check().is_err());
    /// o.allow_remote = true;
    /// assert!(o.check().is_ok());
    /// # Ok::<(), std::net::AddrParseError>(())
    /// ```
    pub fn check(&self) -> Result<(), MonitorError> {
        if self.addr.ip().is_loopback() || self.allow_remote {
            Ok(())
        } else {
            Err(MonitorError::NotLoopback(self.addr))
        }
    }
}
