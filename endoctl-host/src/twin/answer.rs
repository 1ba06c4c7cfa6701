//! How the station answered the injected fault, read from its statuses only (what the dentist
//! sees), for the summary's `fault` object.
//!
//! The answer is the first status after the injection that is a Hold or enters Halted or
//! Troubleshooting; `state` is the workflow state of that status, `reason` the reason of the
//! first transition into Halted or Troubleshooting after the injection (none for a fault that
//! only holds).

use endoctl::workflow::{Reason, State};

use super::fault::FaultSpec;
use crate::station::Status;

/// The answer so far.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FaultAnswer {
    /// The fault.
    pub spec: FaultSpec,
    /// When it was injected, s (the station's clock).
    pub injected_at_s: f64,
    /// The first answering status, s.
    pub answered_at_s: Option<f64>,
    /// The state of that status.
    pub state: Option<State>,
    /// The first transition into Halted or Troubleshooting after the injection.
    pub reason: Option<Reason>,
    /// When that transition happened, s.
    pub halted_at_s: Option<f64>,
    /// Hold ticks after the injection.
    pub holds: u64,
    /// Runs of consecutive Hold ticks after the injection.
    pub hold_episodes: u32,
    /// Ticks of the first of those runs.
    pub first_hold_ticks: u32,
    /// The first status with `robot_fault` after the injection, s.
    pub robot_fault_at_s: Option<f64>,
    /// From the entry into Halted or Troubleshooting until the end or the Reset, every status
    /// commanded the handpiece off (`None` before that entry).
    pub rotation_off: Option<bool>,
    /// The state seen when the operator's Reset was sent (the twin's epilogue after a robot
    /// fault).
    pub state_at_reset: Option<State>,
    /// When the Reset was sent, s.
    pub reset_sent_at_s: Option<f64>,
    /// The first Idle after the Reset, s.
    pub idle_after_reset_s: Option<f64>,
    last_hold: bool,
}

impl FaultAnswer {
    /// Nothing answered yet for `spec` injected at `injected_at_s`.
    ///
    /// ```
    /// use endoctl_host::twin::{answer::FaultAnswer, fault::FaultSpec};
    /// let a = FaultAnswer::new("ptm-loss@3".parse::<FaultSpec>().unwrap(), 3.0);
    /// assert_eq!(a.answered_at_s, None);
    /// ```
    pub fn new(spec: FaultSpec, injected_at_s: f64) -> Self {
        Self {
            spec,
            injected_at_s,
            answered_at_s: None,
            state: None,
            reason: None,
            halted_at_s: None,
            holds: 0,
            hold_episodes: 0,
            first_hold_ticks: 0,
            robot_fault_at_s: None,
            rotation_off: None,
            state_at_reset: None,
            reset_sent_at_s: None,
            idle_after_reset_s: None,
            last_hold: false,
        }
    }

    /// Takes one status of time `t_s` (the station's clock, s); statuses before the injection
    /// are ignored.
    pub fn observe(&mut self, status: &Status, t_s: f64) {
        if t_s < self.injected_at_s {
            return;
        }
        let safe_entry = status.reason.is_some()
            && matches!(status.state, State::Halted | State::Troubleshooting);
        if status.hold {
            self.holds += 1;
            if !self.last_hold {
                self.hold_episodes += 1;
            }
            if self.hold_episodes == 1 {
                self.first_hold_ticks += 1;
            }
        }
        self.last_hold = status.hold;
        if status.robot_fault && self.robot_fault_at_s.is_none() {
            self.robot_fault_at_s = Some(t_s);
        }
        if self.answered_at_s.is_none() && (status.hold || safe_entry) {
            self.answered_at_s = Some(t_s);
            self.state = Some(status.state);
        }
        if safe_entry && self.reason.is_none() {
            self.reason = status.reason;
            self.halted_at_s = Some(t_s);
        }
        if self.halted_at_s.is_some() && self.reset_sent_at_s.is_none() {
            let off = status.rpm == 0.0;
            self.rotation_off = Some(self.rotation_off.unwrap_or(true) && off);
        }
        if self.reset_sent_at_s.is_some()
            && self.idle_after_reset_s.is_none()
            && status.state == State::Idle
        {
            self.idle_after_reset_s = Some(t_s);
        }
    }

    /// The twin sent the operator's Reset at `t_s`, the state on the screen being `state`.
    pub fn reset_sent(&mut self, t_s: f64, state: State) {
        self.reset_sent_at_s = Some(t_s);
        self.state_at_reset = Some(state);
    }
}
