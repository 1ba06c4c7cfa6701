//! The control laws of Fig. 10: per-axis admittance (outer force loop), the PD position loop, and
//! their hybrid composition with the file-flexibility compensator.
//!
//! Every block follows params → validate → build → (coefficients, state) → step: all
//! rate-dependent maths happens in the constructor, and `step` is O(1) and allocation-free.
//! Units and the mapping of Table II are in [`params`].

mod admittance;
mod error;
mod hybrid;
pub mod params;
mod pd;

pub use admittance::{Admittance, AdmittanceParams};
pub use error::ControlError;
pub use hybrid::{Hybrid, HybridInput, HybridOutput, HybridParams, LimitCheck, Variant};
pub use pd::{Pd, PdParams};
