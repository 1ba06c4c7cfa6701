//! One tick as everything slow sees it (telemetry, the log, the twin's dentist, the monitor
//! page): a small `Copy` record the control thread pushes into a bounded queue and forgets.

use endoctl::Faults;
use endoctl::workflow::{Reason, State};

/// One tick's status.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Status {
    /// Tick index since the loop started.
    pub tick: u64,
    /// The tick's `now` on the controller's clock, µs.
    pub t_us: u64,
    /// How late the tick started after its deadline, µs.
    pub lateness_us: u64,
    /// The workflow state after the tick.
    pub state: State,
    /// The reason of the state change in this tick, if the state changed.
    pub reason: Option<Reason>,
    /// The active faults.
    pub faults: Faults,
    /// Insertion depth (PTM), mm.
    pub depth_mm: f64,
    /// Alignment error (PTM), mm.
    pub alignment_mm: f64,
    /// Desired f_z on the file, N (< 0 pushes in).
    pub setpoint_z_n: f64,
    /// Measured f_z on the file, N.
    pub force_z_n: f64,
    /// Measured lateral force on the file, N.
    pub lateral_force_n: f64,
    /// Measured τ_z on the file, N·mm.
    pub torque_z_nmm: f64,
    /// Patient speed estimate, mm/s.
    pub patient_speed_mm_s: f64,
    /// Handpiece command, rpm (signed: < 0 reverse; 0 when off).
    pub rpm: f64,
    /// The tick was a Hold.
    pub hold: bool,
    /// The robot link reported a fault (F10) this tick.
    pub robot_fault: bool,
    /// The operator command that reached the controller this tick.
    pub command: Option<crate::operator::Command>,
    /// Each PTM string's stroke, mm: its length minus its registered length once the tracker
    /// is registered, else its length; NaN when the board delivered nothing this tick.
    pub strokes_mm: [f64; 6],
}
