//! The control laws of Fig. 10, layer 3 (docs/system.md §6): this module owns Table II and its
//! unit mapping ([`params`]), the per-axis admittance of the outer force loop, the PD position
//! loop and their hybrid composition with the file-flexibility compensator in the paper's three
//! variants, and endoctl's fourth, (d), with the patient-velocity [`FeedForward`]. It uses layer 1 (`num`), nalgebra, and from layer 2 the [`Wrench`](crate::ft::Wrench)
//! and the file model of [`deflection`](crate::deflection); it knows nothing of the workflow or
//! the robot.
//!
//! Every block follows params → validate → build → (coefficients, state) → step: all
//! rate-dependent maths happens in the constructor, and `step` is O(1) and allocation-free.
//! Units and the mapping of Table II are in [`params`].

mod admittance;
mod error;
mod feedforward;
mod hybrid;
pub mod params;
mod pd;

pub use admittance::{Admittance, AdmittanceConfig};
pub use error::ControlError;
pub use feedforward::{FEEDFORWARD_WINDOW_CAPACITY, FeedForward, FeedForwardConfig};
pub(crate) use hybrid::relative_pose;
pub use hybrid::{Hybrid, HybridConfig, HybridInput, HybridOutput, LimitCheck, Variant};
pub use pd::{Pd, PdConfig};
