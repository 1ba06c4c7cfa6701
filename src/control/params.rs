//! Table II of the paper and the unit system endoctl uses for it.
//!
//! # Internal units
//! Translations in mm, rotations in rad, forces in N, torques in N·mm (= mN·m); velocities in
//! mm/s and rad/s. The six axes are those of the file frame {F}: x, y lateral, z along the file
//! toward the tip, φ, ψ rotations about x and y, θ about the file axis.
//!
//! # How Table II maps into them (a documented decision)
//! The paper never states Table II's units, and its two uses of k_a disagree (docs/system.md §6):
//!
//! - **Controller defaults (Table V behaviour).** Read k_a as SI — m/s per N on the translational
//!   axes and rad/s per N·m on the rotary ones — with m_a, b_a as printed. Then the steady
//!   admittance gain k_a/b_a is 0.02 m/s per N = 20 mm/s per N, so following a patient at
//!   2.5 mm/s takes 0.125 N, the size of Table V's contact forces (0.2–0.45 N). In internal units
//!   that is k_a × 1000 on x, y, z (mm/s per N) and k_a / 1000 on φ, ψ, θ (rad/s per N·mm).
//!   [`TABLE_II`] holds the printed numbers; [`AdmittanceConfig::table_ii`](super::AdmittanceConfig::table_ii)
//!   applies this mapping.
//! - **Fig. 11 (the paper's stability analysis).** Eq. 29, k_f b_a ≫ k_a / k_defl, only holds with
//!   k_a = 0.8 and δ, k_defl in mm, i.e. k_a read as mm/s per N. The `fig11` example reproduces the
//!   figure as the paper states it, with that value, and says so.
//!
//! The PD gains need no mapping: k_p (1/s) and k_d (dimensionless) act on errors and velocities
//! in the same unit on each axis. k_f (1/s) multiplies a deflection in mm into mm/s.

/// One row of Table II per axis (x, y, z, φ, ψ, θ), numbers as printed in the paper.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TableII {
    /// Inner-loop proportional gain, 1/s.
    pub k_p: [f64; 6],
    /// Inner-loop derivative gain, dimensionless (s · 1/s).
    pub k_d: [f64; 6],
    /// Admittance mass term m_a (units as printed; see module docs).
    pub m_a: [f64; 6],
    /// Admittance damping term b_a (units as printed).
    pub b_a: [f64; 6],
    /// Admittance gain k_a as printed (SI, see module docs).
    pub k_a: [f64; 6],
    /// Flexibility compensator gain k_f, 1/s (x, y only).
    pub k_f: [f64; 6],
    /// Inner position loop rate, Hz.
    pub position_loop_hz: u32,
    /// Outer force loop rate, Hz.
    pub force_loop_hz: u32,
}

/// Table II as printed (`data/control_params.toml`, checked by `tests/control_params.rs`).
pub const TABLE_II: TableII = TableII {
    k_p: [5.0, 5.0, 5.0, 1.5, 1.5, 1.5],
    k_d: [0.0015, 0.0015, 0.0015, 0.0005, 0.0005, 0.0005],
    m_a: [0.4, 0.4, 0.4, 0.001157, 0.001633, 0.001208],
    b_a: [40.0, 40.0, 40.0, 0.1157, 0.1633, 0.1208],
    k_a: [0.8, 0.8, 1.6, 1.6, 1.6, 0.0],
    k_f: [2.0, 2.0, 0.0, 0.0, 0.0, 0.0],
    position_loop_hz: 500,
    force_loop_hz: 100,
};

/// Factor from Table II's k_a (SI) to endoctl's internal units, per axis: ×1000 (m → mm) on the
/// translational axes, ÷1000 (per N·m → per N·mm) on the rotary ones.
pub const K_A_TO_INTERNAL: [f64; 6] = [1000.0, 1000.0, 1000.0, 1.0e-3, 1.0e-3, 1.0e-3];

/// Names of the axes, for diagnostics.
pub const AXES: [&str; 6] = ["x", "y", "z", "phi", "psi", "theta"];
