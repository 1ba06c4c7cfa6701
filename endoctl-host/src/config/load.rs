//! The station file's entry points: text or path → [`StationConfig`] (parse, then build), the
//! built-in twin file, and the twin's device addresses. Kept apart from the plain types of
//! `station.rs` so that the builder, which fills those types, is not imported back by them.

use std::net::SocketAddr;
use std::path::Path;

use super::build::build;
use super::error::ConfigError;
use super::parse::parse;
use super::station::{BoardDevice, FtDevice, StationConfig};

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
    /// assert_eq!((twin.robot.addr, twin.board.addr()), (robot, Some(board)));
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
        self.board = BoardDevice::Udp { addr: board };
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
        // Files it names are read relative to the working directory.
        build(parse(text)?, &|name| read(Path::new(name)))
    }

    /// [`from_toml_str`](Self::from_toml_str) with the files the station file names
    /// (`[ptm] unit_calibration`) read by `file` (the path as written → its text, `None` if
    /// there is no such file): what replay does with the files a recording carries.
    ///
    /// ```
    /// use endoctl_host::config::{StationConfig, TWIN_TOML};
    /// let text = TWIN_TOML.replace("[ptm]\n", "[ptm]\nunit_serial = 7\nunit_calibration = \"cal.toml\"\n");
    /// let e = StationConfig::from_toml_str_with(&text, &|_| None).unwrap_err();
    /// assert!(e.to_string().contains("cal.toml"), "{e}");
    /// ```
    pub fn from_toml_str_with(
        text: &str,
        file: &dyn Fn(&str) -> Option<String>,
    ) -> Result<Self, ConfigError> {
        build(parse(text)?, &|name| {
            file(name).ok_or_else(|| ConfigError::Io {
                path: name.into(),
                source: std::io::Error::from(std::io::ErrorKind::NotFound),
            })
        })
    }

    /// Reads, parses and validates the station file at `path` (the files it names are read
    /// relative to its folder); an unreadable file is [`ConfigError::Io`] naming the path.
    ///
    /// ```
    /// use endoctl_host::config::{ConfigError, StationConfig};
    /// let e = StationConfig::load("no-such-station.toml").unwrap_err();
    /// assert!(matches!(e, ConfigError::Io { .. }));
    /// assert!(e.to_string().contains("no-such-station.toml"));
    /// ```
    pub fn load(path: impl AsRef<Path>) -> Result<Self, ConfigError> {
        let path = path.as_ref();
        let text = read(path)?;
        // Files it names are read relative to the station file's folder.
        let folder = path.parent().unwrap_or(Path::new(""));
        build(parse(&text)?, &|name| read(&folder.join(name)))
    }
}

fn read(path: &Path) -> Result<String, ConfigError> {
    std::fs::read_to_string(path).map_err(|source| ConfigError::Io {
        path: path.to_path_buf(),
        source,
    })
}
