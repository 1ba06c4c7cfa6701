//! The names almost every user of [`Controller`] needs, in one `use`:
//!
//! ```
//! use endoctl::prelude::*;
//! let mut c = Controller::<f64>::new(endoctl::preset::config())?;
//! let at = Instant::from_micros(2_000);
//! let tick: Tick<f64> = c.step(at, &endoctl::preset::inputs_at(at));
//! assert_eq!(tick.state, State::Idle);
//! # Ok::<(), ConfigError>(())
//! ```
//!
//! It re-exports; it defines nothing.

pub use crate::controller::{
    ConfigError, Controller, ControllerConfig, Fault, Faults, Frames, Inputs, Sample, Telemetry,
    Tick, WrenchSample,
};
pub use crate::ft::{GravityModel, Wrench};
pub use crate::num::Real;
pub use crate::ptm::Geometry;
pub use crate::time::{Duration, Instant};
pub use crate::workflow::{Event, Handpiece, Reason, State};
