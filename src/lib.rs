#![cfg_attr(not(test), no_std)]
#![cfg_attr(
    test,
    allow(
        clippy::unwrap_used,
        clippy::expect_used,
        clippy::panic,
        clippy::indexing_slicing
    )
)]
#![doc = include_str!("lib.md")]
#![cfg_attr(docsrs, feature(doc_cfg))]
#![forbid(unsafe_code)]
#![deny(missing_docs)]

/// The README's code blocks, compiled and run as doctests.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;

pub use nalgebra;

// Host-only parts (drivers, simulators) use std; the core stays `no_std`.
#[cfg(all(feature = "std", not(test)))]
extern crate std;

pub mod board;
pub mod control;
pub mod controller;
pub mod deflection;
pub mod fastmath;
pub mod ft;
pub mod hal;
// The core/host edge: everything under src/host/ is host-only (std), everything else is core.
#[cfg(feature = "std")]
#[cfg_attr(docsrs, doc(cfg(feature = "std")))]
pub mod host;
pub mod linalg;
pub mod meca500;
mod num;
pub mod prelude;
pub mod preset;
pub mod ptm;
pub mod time;
pub mod workflow;

pub use controller::{
    ConfigError, Controller, ControllerConfig, Fault, Faults, Frames, Inputs, Sample, Telemetry,
    Tick, WrenchSample,
};
pub use num::Real;
pub use time::{Duration, Instant};
pub use workflow::{Event, State};
