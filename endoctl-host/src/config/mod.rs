//! The station file: one TOML file describing one station — the PTM, the fixed frames, the F/T
//! gravity model, the controller's parameters, the procedure's files and the devices' addresses
//! and timeouts — read with serde and validated into the library's configurations
//! ([`StationConfig`]). Every refusal names its key and carries the number
//! (`[controller] hold_time_ms: must be > 0 (got -5)`); a key that is absent takes the library's
//! default; an unknown key is an error. docs/station-config.md lists every key.
//!
//! ```
//! use endoctl_host::config::StationConfig;
//! let twin = StationConfig::from_toml_str(include_str!("../../twin.toml"))?;
//! assert_eq!(twin.controller.workflow.working_length_mm, Some(9.8));
//! assert!(endoctl::Controller::new(twin.controller).is_ok());
//! # Ok::<(), endoctl_host::config::ConfigError>(())
//! ```
//!
//! One idea per file: `file.rs` the serde structs mirroring the TOML, `parse.rs` text → those
//! structs with the key path of a schema error, `validate.rs` the checks of single values,
//! `library.rs` the library's own configuration errors → keys, `build.rs` the structs → the
//! controller's configuration, `files.rs` the procedure's files, `devices.rs` the devices,
//! `station.rs` the validated [`StationConfig`] and its entry points, `error.rs`
//! [`ConfigError`].

mod build;
mod devices;
mod error;
mod file;
mod files;
mod library;
mod load;
mod parse;
mod station;
mod validate;

pub use build::DEFAULT_TELEMETRY_CAPACITY;
pub use devices::{DEFAULT_NETFT_READ_TIMEOUT_US, STATION_MONITORING_INTERVAL_S};
pub use error::{ConfigError, Key, Problem};
pub use load::TWIN_TOML;
pub use station::{
    BoardDevice, FtDevice, PTM_UNCALIBRATED, PTM_UNCALIBRATED_COST, RobotDevice, StationConfig,
    StationFile, StationParams,
};
