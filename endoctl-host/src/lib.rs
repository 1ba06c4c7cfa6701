//! # endoctl-host: the station
//!
//! The procedure on real devices: the Meca500 client, the F/T sensor and the PTM acquisition
//! board composed into one 500 Hz control loop around [`endoctl::Controller`], with one station
//! configuration file, the operator's commands, and a digital twin that serves the same
//! protocols on loopback so that the very same loop can run without hardware.
//!
//! The `endoctl` library stays `no_std` at its core; everything here is std.
#![cfg_attr(
    test,
    allow(
        clippy::unwrap_used,
        clippy::expect_used,
        clippy::indexing_slicing,
        clippy::panic
    )
)]

pub mod board;
pub mod config;
pub mod ft;
pub mod launch;
pub mod monitor;
pub mod operator;
pub mod record;
pub mod replay;
pub mod robot;
pub mod runtime;
pub mod station;
pub mod telemetry;
pub mod twin;
