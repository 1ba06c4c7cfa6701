//! The station file's entry points: text or path → [`StationConfig`] (parse, then build), the
//! built-in twin file, and the twin's device addresses. Kept apart from the plain types of
//! `station.rs` so that the builder, which fills those types, is not imported back by them.

use std::net::SocketAddr;
use std::path::Path;

use super::build::build;
use super::error::ConfigError;
use super::parse::parse;
use super::station::{FtDevice, StationConfig};

/// The digital twin's station file (`endoctl-host/twin.toml`), built into the crate.
pub const TWIN_TOML: &str = include_str!("../../twin.toml");

impl StationConfig {
    /// The digital twin's station ([`TWIN_TOML`]), its device addresses still the `:0`
    /// placeholders (see [`with_device_addrs`](Self::with_device_addrs)).
    ///
    /// ```
    /// let twin = endoctl_host::config::StationConfig::twin()?;
    /// assert_eq!(twin.files.len(), 3);
    /// # Ok::<(), endoctl_host::config::ConfigError>(())
    /// ```
    pub fn twin() -> Result<Self, ConfigError> {
        Self::from_toml_str(TWIN_TOML)
    }

    /// The same station with the devices at the given addresses: what the twin does with the
    /// ports it bound. `ft` replaces a Net F/T's address; an EtherCAT F/T has none and is kept.
    ///
    /// ```
    /// use endoctl_host::config::{FtDevice, StationConfig};
    /// let robot = "127.0.0.1:40001".parse().unwrap();
    /// let ft = "127.0.0.1:40002".parse().unwrap();
    /// let board = "127.0.0.1:40003".parse().unwrap();
    /// let twin = StationConfig::twin()?.with_device_addrs(robot, ft, board);
    /// assert_eq!((twin.robot.addr, twin.board.addr), (robot, board));
    /// assert!(matches!(twin.ft, FtDevice::NetFt { addr, .. } if addr == ft));
    /// # Ok::<(), endoctl_host::config::ConfigError>(())
    /// ```
    pub fn with_device_addrs(
        mut self,
        robot: SocketAddr,
        ft: SocketAddr,
        board: SocketAddr,
    ) -> Self {
        self.robot.addr = robot;
        if let FtDevice::NetFt { addr, .. } = &mut self.ft {
            *addr = ft;
        }
        self.board.addr = board;
        self
    }

    /// Parses and validates a station file's text.
    ///
    /// ```
    /// use endoctl_host::config::StationConfig;
    /// let twin = StationConfig::from_toml_str(include_str!("../../twin.toml"))?;
    /// assert_eq!(twin.station.period.as_micros(), 2_000);
    /// let bad = include_str!("../../twin.toml").replace("hold_time_ms = 20", "hold_time_ms = -5");
    /// let e = StationConfig::from_toml_str(&bad).unwrap_err();
    /// assert_eq!(e.to_string(), "[controller] hold_time_ms: must be > 0 (got -5)");
    /// # Ok::<(), endoctl_host::config::ConfigError>(())
    /// ```
    pub fn from_toml_str(text: &str) -> Result<Self, ConfigError> {
        build(parse(text)?)
    }

    /// Reads, parses and validates the station file at `path`; an unreadable file is
    /// [`ConfigError::Io`] naming the path.
    ///
    /// ```
    /// use endoctl_host::config::{ConfigError, StationConfig};
    /// let e = StationConfig::load("no-such-station.toml").unwrap_err();
    /// assert!(matches!(e, ConfigError::Io { .. }));
    /// assert!(e.to_string().contains("no-such-station.toml"));
    /// ```
    pub fn load(path: impl AsRef<Path>) -> Result<Self, ConfigError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_toml_str(&text)
    }
}
