//! What one server-sent event carries: a status as the page reads it.

use crate::station::Status;

/// One status for the page (JSON; NaN values become `null`).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Frame {
    /// Tick index.
    pub tick: u64,
    /// Time on the controller's clock, s.
    pub t_s: f64,
    /// The tick's lateness, µs.
    pub lateness_us: u64,
    /// The workflow state's name.
    pub state: String,
    /// The active faults (`Faults` Display; `none` when none).
    pub faults: String,
    /// Insertion depth, mm.
    pub depth_mm: f64,
    /// Alignment error, mm.
    pub alignment_mm: f64,
    /// Desired f_z, N.
    pub setpoint_z_n: f64,
    /// Measured f_z, N.
    pub force_z_n: f64,
    /// Lateral force, N.
    pub lateral_force_n: f64,
    /// Axial torque τ_z, mN·m (= N·mm).
    pub torque_z_mnm: f64,
    /// Patient speed, mm/s.
    pub patient_speed_mm_s: f64,
    /// Handpiece, rpm (< 0 reverse).
    pub rpm: f64,
    /// The tick was a Hold.
    pub hold: bool,
    /// The robot link is faulted.
    pub robot_fault: bool,
    /// The six strings' strokes, mm.
    pub strokes_mm: [f64; 6],
}

impl Frame {
    /// The page's view of a status.
    ///
    /// ```
    /// # use endoctl_host::{monitor::Frame, station::Status};
    /// # let status = Status { tick: 7, t_us: 1_500_000, lateness_us: 3, state: endoctl::workflow::State::Insertion,
    /// #     reason: None, faults: endoctl::Faults::NONE, depth_mm: 2.5, alignment_mm: 0.1, setpoint_z_n: -1.0,
    /// #     force_z_n: -0.9, lateral_force_n: 0.2, torque_z_nmm: 1.0, patient_speed_mm_s: 0.3, rpm: 0.0,
    /// #     hold: false, robot_fault: false, command: None, strokes_mm: [0.0; 6] };
    /// let f = Frame::new(&status);
    /// assert_eq!((f.state.as_str(), f.t_s, f.depth_mm), ("Insertion", 1.5, 2.5));
    /// ```
    pub fn new(s: &Status) -> Self {
        Self {
            tick: s.tick,
            t_s: s.t_us as f64 * 1e-6,
            lateness_us: s.lateness_us,
            state: format!("{:?}", s.state),
            faults: s.faults.to_string(),
            depth_mm: s.depth_mm,
            alignment_mm: s.alignment_mm,
            setpoint_z_n: s.setpoint_z_n,
            force_z_n: s.force_z_n,
            lateral_force_n: s.lateral_force_n,
            torque_z_mnm: s.torque_z_nmm,
            patient_speed_mm_s: s.patient_speed_mm_s,
            rpm: s.rpm,
            hold: s.hold,
            robot_fault: s.robot_fault,
            strokes_mm: s.strokes_mm,
        }
    }
}
