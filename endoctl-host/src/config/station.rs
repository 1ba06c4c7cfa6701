//! [`StationConfig`]: one validated station — the controller's configuration, the device
//! settings, the files of the procedure. Plain data; its entry points
//! ([`StationConfig::from_toml_str`], [`StationConfig::load`]) are in `load.rs`.

use std::net::SocketAddr;
use std::time::Duration as StdDuration;

use endoctl::hal::StringPotConfig;
use endoctl::host::drivers::ethercat::EthercatConfig;
use endoctl::host::drivers::meca500::DriverConfig;
use endoctl::host::sim::canal::{FileSpec, PROTAPER};
use endoctl::{ControllerConfig, Duration};

/// A station, validated: every value in range, [`endoctl::Controller::new`] accepts
/// `controller`, the robot's tick budget is shorter than the period.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub struct StationConfig {
    /// `[station]`.
    pub station: StationParams,
    /// The controller's configuration (`[ptm]`, `[frames]`, `[ft]`, `[controller]`,
    /// `[workflow]`, `[station]` period).
    pub controller: ControllerConfig<f64>,
    /// `[ptm.calibration]`: counts → mm of the six string potentiometers, when the station
    /// reads raw ADC codes; `None` when the acquisition board reports calibrated lengths.
    pub strings: Option<StringPotConfig<f64>>,
    /// `[ptm] unit_calibration`: the mounted PTM unit's calibration file as the station file
    /// names it and its text (its content is in `controller`: the unit's serial, the calibrated
    /// geometry and reading model; the text is kept for recordings). `None` without one.
    pub ptm_unit_calibration: Option<CalibrationText>,
    /// `[ptm] nominal_geometry`: the station file accepts tracking the PTM on the geometry it
    /// writes (the preset or its points) without the unit's calibration. A station with neither
    /// this nor `unit_calibration` is refused by [`crate::launch::run_station_with`]
    /// ([`StationConfig::ptm_geometry_refusal`]). Default `false`; `true` together with a
    /// `unit_calibration` is a configuration error.
    pub ptm_nominal_geometry: bool,
    /// `[workflow] files`: the files of the procedure, in order (at least one).
    pub files: Vec<StationFile>,
    /// `[devices.robot]`.
    pub robot: RobotDevice,
    /// `[devices.ft]`.
    pub ft: FtDevice,
    /// `[devices.board]`.
    pub board: BoardDevice,
}

/// Why a station on real devices refuses its PTM geometry, said by
/// [`StationConfig::ptm_geometry_refusal`].
pub const PTM_UNCALIBRATED: &str = "the PTM unit has no calibration: give [ptm] unit_serial and \
     unit_calibration (the unit's bench calibration, docs/ptm-calibration.md), or \
     nominal_geometry = true to track it on the station file's geometry";

/// What running an uncalibrated built unit cost in simulation, said with every warning about
/// it (docs/table-vi.md, docs/campaign.md), with the controller (c) such a station runs by
/// default.
pub const PTM_UNCALIBRATED_COST: &str = "in simulation an uncalibrated built unit halted 12 of \
     50 Table VI procedures falsely on patient speed (F8) and let the true file tip go up to \
     0.25 mm past the working length in a 1,000-run campaign, with the paper's controller (c), \
     which such a station runs unless [controller] variant names another (docs/table-vi.md)";

impl StationConfig {
    /// `Some(why)` when this station may not run on real devices: it has neither the mounted
    /// PTM unit's calibration (`[ptm] unit_calibration`) nor `[ptm] nominal_geometry = true`
    /// accepting the written geometry. A built unit differs from its drawing by up to a few
    /// tenths of a millimetre, and the tracker's pose error then depends on the pose
    /// (docs/ptm-accuracy.md), so running without a calibration must be chosen in the station
    /// file, where recordings keep it. [`crate::launch::run_station_with`] refuses such a
    /// station before it opens a device.
    ///
    /// ```
    /// use endoctl_host::config::{StationConfig, TWIN_TOML};
    /// // The twin's strings are exact Table I strings: it accepts the nominal geometry.
    /// assert_eq!(StationConfig::twin()?.ptm_geometry_refusal(), None);
    /// let text = TWIN_TOML.replace("nominal_geometry = true", "");
    /// let lab = StationConfig::from_toml_str(&text)?;
    /// assert!(lab.ptm_geometry_refusal().unwrap().contains("unit_calibration"));
    /// # Ok::<(), endoctl_host::config::ConfigError>(())
    /// ```
    pub fn ptm_geometry_refusal(&self) -> Option<&'static str> {
        (self.ptm_unit_calibration.is_none() && !self.ptm_nominal_geometry)
            .then_some(PTM_UNCALIBRATED)
    }
}

/// A file the station file names, with its text.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct CalibrationText {
    /// The path as written in the station file (relative to the station file's folder).
    pub path: String,
    /// The file's text.
    pub text: String,
}

/// `[station]`: the loop's own settings.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct StationParams {
    /// The station's name (logs, telemetry).
    pub name: String,
    /// The control period (the controller's [`ControllerConfig::period`]); 2 ms = 500 Hz.
    pub period: Duration,
    /// Request real-time scheduling (SCHED_FIFO) and locked memory (mlockall) for the loop.
    pub realtime: bool,
    /// Capacity of the telemetry queue between the loop and its consumers, ticks (≥ 1).
    pub telemetry_capacity: usize,
}

/// One file of the procedure: a ProTaper preset by name or a `[[workflow.file_spec]]`.
/// Lengths in mm, tapers in mm of diameter per mm (and per mm²).
#[derive(Clone, Debug, PartialEq)]
pub struct StationFile {
    /// Name (`"S1"`, or the spec's name).
    pub name: String,
    /// Tip diameter, mm.
    pub tip_diameter_mm: f64,
    /// Linear taper, mm of diameter per mm.
    pub taper: f64,
    /// Taper change, mm of diameter per mm².
    pub taper_change: f64,
    /// Largest diameter, mm.
    pub max_diameter_mm: f64,
}

impl StationFile {
    /// The ProTaper preset of this name, if it is one (unchanged: the shape is the preset's).
    ///
    /// ```
    /// let twin = endoctl_host::config::StationConfig::from_toml_str(include_str!("../../twin.toml"))?;
    /// assert_eq!(twin.files[0].protaper().map(|f| f.name), Some("S1"));
    /// # Ok::<(), endoctl_host::config::ConfigError>(())
    /// ```
    pub fn protaper(&self) -> Option<FileSpec> {
        PROTAPER
            .iter()
            .find(|f| f.name == self.name && self.shape_of(f))
            .copied()
    }

    fn shape_of(&self, f: &FileSpec) -> bool {
        (
            f.tip_diameter_mm,
            f.taper,
            f.taper_change,
            f.max_diameter_mm,
        ) == (
            self.tip_diameter_mm,
            self.taper,
            self.taper_change,
            self.max_diameter_mm,
        )
    }
}

/// `[devices.robot]`: the Meca500.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RobotDevice {
    /// Control port, `ip:port` (the Meca500's is 10000; port 0: assigned by the twin).
    pub addr: SocketAddr,
    /// The driver's timeouts and bring-up settings.
    pub driver: DriverConfig,
}

/// `[devices.ft]`: the F/T sensor, by transport. Exhaustive on purpose: a new kind must be
/// handled by every station that matches on it.
#[derive(Clone, Debug, PartialEq)]
pub enum FtDevice {
    /// `kind = "netft"`: an ATI Net F/T streaming over UDP.
    NetFt {
        /// The sensor's address, `ip:port` (normally port 49152; port 0: assigned by the twin).
        addr: SocketAddr,
        /// Counts per force and torque unit, and the units.
        scaling: endoctl::ft::AtiScaling<f64>,
        /// Full scale per axis Fx … Tz, counts (> 0), or no full-scale check.
        max_counts: Option<[i32; 6]>,
        /// Longest wait for a record in one read (shorter than the period).
        read_timeout: StdDuration,
    },
    /// `kind = "ethercat"`: an ATI EtherCAT F/T on a raw network interface.
    Ethercat {
        /// The network interface (`eth0`).
        interface: String,
        /// The driver's settings.
        config: EthercatConfig,
    },
}

/// `[devices.board]`: the PTM acquisition board, over UDP (`addr`) or a serial port (`serial`,
/// `baud`; docs/io-board.md, "Over a UART").
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum BoardDevice {
    /// Over UDP.
    Udp {
        /// The board's address, `ip:port` (port 0: assigned by the twin).
        addr: SocketAddr,
    },
    /// Over a serial port: each datagram COBS-framed.
    Serial {
        /// The port's path (e.g. `/dev/ttyACM0`).
        path: String,
        /// Its rate, baud (8N1). Default [`DEFAULT_BAUD`](crate::board::DEFAULT_BAUD).
        baud: u32,
    },
}

impl BoardDevice {
    /// The board's UDP address, `None` on a serial port.
    ///
    /// ```
    /// use endoctl_host::config::BoardDevice;
    /// let udp = BoardDevice::Udp { addr: "127.0.0.1:49153".parse().unwrap() };
    /// assert_eq!(udp.addr().map(|a| a.port()), Some(49153));
    /// assert_eq!(BoardDevice::Serial { path: "/dev/ttyACM0".into(), baud: 921_600 }.addr(), None);
    /// ```
    pub fn addr(&self) -> Option<SocketAddr> {
        match self {
            Self::Udp { addr } => Some(*addr),
            Self::Serial { .. } => None,
        }
    }
}

impl core::fmt::Display for BoardDevice {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::Udp { addr } => write!(f, "{addr}"),
            Self::Serial { path, baud } => write!(f, "{path} at {baud} baud"),
        }
    }
}
