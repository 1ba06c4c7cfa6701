//! Host-only code (the `std` feature): device drivers, the Meca500 protocol simulator, the
//! closed-loop plant simulation and the PTM design tools. Everything under `src/host/` may use
//! std and the std-only dependencies (ethercrab, futures-lite, rand, rand_chacha, rand_distr,
//! rayon, indicatif); everything outside it is the `no_std`, allocation-free core, which this
//! module uses and which never uses it.
//!
//! - [`drivers`]: the Meca500 TCP client, the EtherCAT and Net F/T UDP transports of the F/T
//!   sensor.
//! - [`meca500_sim`]: a Meca500 R3 protocol simulator server that Mecademic's client accepts.
//! - [`sim`]: the closed-loop simulation (the real controller against a simulated plant).
//! - [`ptm_design`]: the PTM design tools (anchor search, Monte Carlo, workspace, interference).
//! - [`ptm_calibration_file`]: a PTM unit's calibration file (TOML).
//! - [`rng`]: the one random-number family (seeded ChaCha8 streams).
//! - [`arm`]: the one simulated Meca500 arm (joint integration, limits and stop margin, a seizing
//!   joint) that the protocol simulator and the plant both move.

pub mod arm;
pub mod drivers;
pub mod meca500_sim;
pub mod ptm_calibration_file;
pub mod ptm_design;
pub mod record;
pub mod rng;
pub mod sim;
