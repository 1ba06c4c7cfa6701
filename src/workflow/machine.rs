//! The tick-driven workflow state machine and its audit ring.

use nalgebra::Vector3;

use super::{
    Direction, Event, Handpiece, Observation, Output, Reason, State, Transition, WorkflowConfig,
    WorkflowError,
};
use crate::ft::Wrench;
use crate::num::Real;
use crate::time::Instant;

/// Default capacity of the audit ring.
pub const AUDIT_CAPACITY: usize = 64;

/// The audit ring: the newest `N` transitions, overwriting the oldest.
///
/// Hand-written rather than heapless' `HistoryBuf`: its `write` indexes its buffer with a bounds
/// check the optimizer cannot remove, and that check was a panic path in every tick that changes
/// the state (F15, the firmware's `panic-link-check`). Here no access can panic: the write
/// position is kept below `N` by construction and every access goes through `get_mut` /
/// `split_at_checked`, whose failure (only possible for `N == 0`) drops the entry.
#[derive(Clone, Debug)]
struct AuditRing<const N: usize> {
    /// Slots; only the first `next` are written until the ring is `full`.
    slots: [Transition; N],
    /// Where the next transition goes: always `< N` (0 when `N == 0`).
    next: usize,
    /// Whether every slot holds a transition (then the oldest is at `next`).
    full: bool,
}

impl<const N: usize> AuditRing<N> {
    /// An empty ring (the slots' placeholder is never returned).
    const fn new() -> Self {
        const EMPTY: Transition = Transition {
            at: Instant::ZERO,
            from: State::Idle,
            to: State::Idle,
            reason: Reason::Start,
        };
        Self {
            slots: [EMPTY; N],
            next: 0,
            full: false,
        }
    }

    /// Records `t`, overwriting the oldest entry when full.
    fn push(&mut self, t: Transition) {
        if let Some(slot) = self.slots.get_mut(self.next) {
            *slot = t;
        }
        let next = self.next.wrapping_add(1);
        if next >= N {
            self.next = 0;
            self.full = true;
        } else {
            self.next = next;
        }
    }

    /// The recorded transitions, oldest first.
    fn oldest_first(&self) -> impl DoubleEndedIterator<Item = &Transition> + Clone {
        let (newer, older) = self.slots.split_at_checked(self.next).unwrap_or_default();
        let older = if self.full { older } else { &[] };
        older.iter().chain(newer)
    }
}

/// The surgical workflow of Fig. 12 (see the [module docs](super) for the state table and the
/// decisions). `N` is the audit ring's capacity (the newest `N` transitions are kept).
#[derive(Clone, Debug)]
pub struct Workflow<T: Real, const N: usize = AUDIT_CAPACITY> {
    config: WorkflowConfig<T>,
    /// Cached from the validated config.
    working_length_mm: T,
    state: State,
    entered_at: Instant,
    last_now: Option<Instant>,
    ptm_connected: bool,
    registered: bool,
    /// Deepest valid depth seen during the automated procedure, mm.
    max_depth_mm: T,
    /// Insertion also ends at this depth (set by `FileExchange { resume: true }`).
    resume_depth_mm: Option<T>,
    /// Index into the cleaning force steps.
    force_step: usize,
    /// Files exchanged so far: the index of the file in the handpiece (0 for the first).
    file_index: usize,
    /// Since when |τ_z| has stayed within the reverse threshold in Cleaning & Shaping.
    within_since: Instant,
    consecutive_reverses: u8,
    /// Consecutive automated observations above the sustained lateral-force tier.
    over_lateral: u32,
    /// Consecutive automated observations above the sustained axial-torque tier.
    over_torque: u32,
    fault: Option<Reason>,
    audit: AuditRing<N>,
    transitions: u32,
}

impl<T: Real, const N: usize> Workflow<T, N> {
    /// Validates the configuration (F14) and starts in Idle.
    ///
    /// ```
    /// use endoctl::workflow::{State, Workflow, WorkflowConfig};
    /// let wf = Workflow::<f64>::new(WorkflowConfig::with_working_length(20.0)).unwrap();
    /// assert_eq!(wf.state(), State::Idle);
    /// assert!(Workflow::<f64>::new(WorkflowConfig::default()).is_err()); // no working length
    /// ```
    pub fn new(config: WorkflowConfig<T>) -> Result<Self, WorkflowError> {
        config.validate()?;
        let working_length_mm = config
            .working_length_mm
            .ok_or(WorkflowError::MissingWorkingLength)?;
        Ok(Self {
            config,
            working_length_mm,
            state: State::Idle,
            entered_at: Instant::ZERO,
            last_now: None,
            ptm_connected: false,
            registered: false,
            max_depth_mm: T::zero(),
            resume_depth_mm: None,
            force_step: 0,
            file_index: 0,
            within_since: Instant::ZERO,
            consecutive_reverses: 0,
            over_lateral: 0,
            over_torque: 0,
            fault: None,
            audit: AuditRing::new(),
            transitions: 0,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &WorkflowConfig<T> {
        &self.config
    }

    /// The current state.
    pub fn state(&self) -> State {
        self.state
    }

    /// The newest transitions, oldest first (at most `N`).
    pub fn audit(&self) -> impl Iterator<Item = &Transition> {
        self.audit.oldest_first()
    }

    /// Number of transitions since construction (saturating); more than `N` means the ring
    /// dropped the oldest ones.
    pub fn transition_count(&self) -> u32 {
        self.transitions
    }

    /// Index (0-based) of the current cleaning force step.
    pub fn force_step(&self) -> usize {
        self.force_step
    }

    /// Index (0-based) of the file in the handpiece: the number of `FileExchange` events
    /// accepted so far (in Idle, with or without `resume`; saturating). The controller picks
    /// the file's deflection model by it ([`ControllerConfig::files`](crate::ControllerConfig::files)).
    pub fn file_index(&self) -> usize {
        self.file_index
    }

    /// Consecutive reverses since the torque was last cleared.
    pub fn consecutive_reverses(&self) -> u8 {
        self.consecutive_reverses
    }

    /// The deepest depth reached so far, mm.
    pub fn max_depth_mm(&self) -> T {
        self.max_depth_mm
    }

    /// The depth at which the next Insertion also ends, if resuming after a file exchange.
    pub fn resume_depth_mm(&self) -> Option<T> {
        self.resume_depth_mm
    }

    /// Whether the PTM is connected and p_d registered (Start is accepted in Idle).
    pub fn ready(&self) -> bool {
        self.ptm_connected && self.registered
    }

    /// The one choke point for state changes (architecture principle 6): records
    /// (time, from, to, reason) in the audit ring and resets the state's timers.
    fn set_state(&mut self, now: Instant, to: State, reason: Reason) {
        let from = self.state;
        if from == to {
            return;
        }
        self.audit.push(Transition {
            at: now,
            from,
            to,
            reason,
        });
        self.transitions = self.transitions.saturating_add(1);
        self.state = to;
        self.entered_at = now;
        match to {
            State::Idle => {
                // p_d is registered when leaving Idle: every Start needs a fresh Register.
                self.registered = false;
                self.fault = None;
            }
            State::Insertion => {
                self.force_step = 0;
                self.consecutive_reverses = 0;
            }
            State::CleaningShaping => self.within_since = now,
            State::Troubleshooting | State::Halted => self.fault = Some(reason),
            State::Reverse | State::Disengage => {}
        }
    }

    fn halt(&mut self, now: Instant, reason: Reason) {
        self.set_state(now, State::Halted, reason);
    }

    /// Handles the tick's event; returns whether it was ignored (F13). Every (state, event) pair
    /// is listed: no wildcard on the state side.
    fn on_event(&mut self, now: Instant, obs: &Observation<T>, event: Event) -> bool {
        use Event as E;
        use State as S;
        // Fault events that always halt (F13), whatever the state (Halted stays Halted).
        if let Some(reason) = event.halt_reason() {
            match self.state {
                S::Idle
                | S::Insertion
                | S::CleaningShaping
                | S::Reverse
                | S::Disengage
                | S::Troubleshooting => self.halt(now, reason),
                S::Halted => {}
            }
            return false;
        }
        match (self.state, event) {
            // Idle: preparation.
            (S::Idle, E::PtmConnected) | (S::Troubleshooting, E::PtmConnected) => {
                self.ptm_connected = true;
                false
            }
            (S::Idle, E::Register) => {
                if self.ptm_connected {
                    self.registered = true;
                    false
                } else {
                    true
                }
            }
            (S::Idle, E::Start) => {
                if self.ready() && obs.tracking_valid && obs.wrench_valid {
                    self.set_state(now, S::Insertion, Reason::Start);
                    false
                } else {
                    true
                }
            }
            (S::Idle, E::FileExchange { resume }) => {
                self.file_index = self.file_index.saturating_add(1);
                self.ptm_connected = false;
                self.registered = false;
                self.resume_depth_mm = if resume && self.max_depth_mm > T::zero() {
                    Some(self.max_depth_mm)
                } else {
                    self.max_depth_mm = T::zero();
                    None
                };
                false
            }
            (S::Idle, E::PtmFault) | (S::Troubleshooting, E::PtmFault) => {
                self.ptm_connected = false;
                self.registered = false;
                false
            }
            (S::Idle, E::FlushRequest) | (S::Idle, E::Reset) => true,

            // The automated procedure.
            (S::Insertion, E::FlushRequest)
            | (S::CleaningShaping, E::FlushRequest)
            | (S::Reverse, E::FlushRequest) => {
                self.set_state(now, S::Disengage, Reason::Flush);
                false
            }
            (S::Insertion, E::PtmFault)
            | (S::CleaningShaping, E::PtmFault)
            | (S::Reverse, E::PtmFault)
            | (S::Disengage, E::PtmFault) => {
                self.ptm_connected = false;
                self.registered = false;
                self.set_state(now, S::Troubleshooting, Reason::PtmFault);
                false
            }
            (S::Insertion, E::PtmConnected | E::Register | E::Start | E::Reset)
            | (S::CleaningShaping, E::PtmConnected | E::Register | E::Start | E::Reset)
            | (S::Reverse, E::PtmConnected | E::Register | E::Start | E::Reset)
            | (
                S::Disengage,
                E::PtmConnected | E::Register | E::Start | E::Reset | E::FlushRequest,
            ) => true,
            (S::Insertion, E::FileExchange { .. })
            | (S::CleaningShaping, E::FileExchange { .. })
            | (S::Reverse, E::FileExchange { .. })
            | (S::Disengage, E::FileExchange { .. }) => true,

            // Troubleshooting: waiting for the dentist's acknowledgement.
            (S::Troubleshooting, E::Reset) | (S::Halted, E::Reset) => {
                self.set_state(now, S::Idle, Reason::OperatorReset);
                false
            }
            (S::Troubleshooting, E::Register | E::Start | E::FlushRequest)
            | (S::Troubleshooting, E::FileExchange { .. }) => true,

            // Stop halts from every state but Halted.
            (S::Idle, E::Stop)
            | (S::Insertion, E::Stop)
            | (S::CleaningShaping, E::Stop)
            | (S::Reverse, E::Stop)
            | (S::Disengage, E::Stop)
            | (S::Troubleshooting, E::Stop) => {
                self.halt(now, Reason::OperatorStop);
                false
            }

            // Halted: absorbing except for Reset.
            (
                S::Halted,
                E::PtmConnected
                | E::Register
                | E::Start
                | E::FlushRequest
                | E::Stop
                | E::FileExchange { .. }
                | E::PtmFault,
            ) => true,

            // Handled above by `halt_reason`.
            (
                S::Idle
                | S::Insertion
                | S::CleaningShaping
                | S::Reverse
                | S::Disengage
                | S::Troubleshooting
                | S::Halted,
                E::SensorFault
                | E::RobotFault
                | E::Overrun
                | E::FollowingError
                | E::WorkspaceExceeded,
            ) => false,
        }
    }

    /// Observation faults: F2 and F6 in every state but Halted; S2, S3 and F4 during the
    /// automated procedure only (in HRC the sensor reads the dentist's hand and the PTM loop is
    /// off).
    fn check_observation(&mut self, now: Instant, obs: &Observation<T>) {
        if self.state == State::Halted {
            return;
        }
        if !obs.is_finite() {
            self.halt(now, Reason::NonFiniteObservation);
            return;
        }
        if !obs.wrench_valid {
            self.halt(now, Reason::InvalidWrench);
            return;
        }
        if !self.state.is_automated() {
            self.over_lateral = 0;
            self.over_torque = 0;
            return;
        }
        let c = &self.config;
        let torque = obs.torque_z_nmm.abs();
        // Sustained tier: consecutive observations above it (the counts survive the automated
        // state changes, e.g. Cleaning & Shaping → Reverse, on purpose).
        let count = |n: u32, over: bool| if over { n.saturating_add(1) } else { 0 };
        self.over_lateral = count(
            self.over_lateral,
            obs.lateral_force_n > c.sustained_lateral_force_n,
        );
        self.over_torque = count(self.over_torque, torque > c.sustained_axial_torque_nmm);
        if obs.lateral_force_n > c.lateral_force_limit_n {
            self.halt(now, Reason::LateralForceLimit);
        } else if torque > c.axial_torque_limit_nmm {
            self.halt(now, Reason::AxialTorqueLimit);
        } else if self.over_lateral >= c.sustained_samples {
            self.halt(now, Reason::SustainedLateralForce);
        } else if self.over_torque >= c.sustained_samples {
            self.halt(now, Reason::SustainedAxialTorque);
        } else if !obs.tracking_valid {
            self.set_state(now, State::Troubleshooting, Reason::TrackingLost);
        } else if obs.patient_speed_mm_s > c.patient_speed_limit_mm_s {
            self.halt(now, Reason::PatientSpeed);
        } else if obs.tracking_error_mm > c.tracking_error_limit_mm {
            self.halt(now, Reason::TrackingError);
        } else if obs.depth_mm > self.max_depth_mm {
            self.max_depth_mm = obs.depth_mm;
        }
    }

    /// The state's own progress (one transition at most). Only reached with a finite, valid
    /// observation in an automated state.
    fn progress(&mut self, now: Instant, obs: &Observation<T>) {
        let c = self.config;
        let torque = obs.torque_z_nmm.abs();
        match self.state {
            State::Insertion => {
                if obs.depth_mm >= self.working_length_mm {
                    self.set_state(now, State::Disengage, Reason::WorkingLength);
                } else if -obs.force_z_n >= c.insertion_force_n {
                    self.resume_depth_mm = None;
                    self.set_state(now, State::CleaningShaping, Reason::InsertionForceReached);
                } else if self.resume_depth_mm.is_some_and(|d| obs.depth_mm >= d) {
                    self.resume_depth_mm = None;
                    self.set_state(now, State::CleaningShaping, Reason::PreviousDepthMatched);
                }
            }
            State::CleaningShaping => {
                if obs.depth_mm >= self.working_length_mm {
                    self.set_state(now, State::Disengage, Reason::WorkingLength);
                } else if torque > c.reverse_torque_threshold_nmm {
                    if self.consecutive_reverses >= c.max_consecutive_reverses {
                        self.set_state(now, State::Troubleshooting, Reason::TorqueDespiteReverse);
                    } else {
                        self.consecutive_reverses = self.consecutive_reverses.saturating_add(1);
                        self.set_state(now, State::Reverse, Reason::TorqueThreshold);
                    }
                } else {
                    let within = now.saturating_duration_since(self.within_since);
                    if within >= c.reverse_clear_time {
                        self.consecutive_reverses = 0;
                    }
                    if within >= c.force_step_period && self.force_step + 1 < super::FORCE_STEPS {
                        self.force_step += 1;
                        self.within_since = now;
                    }
                }
            }
            State::Reverse => {
                if now.saturating_duration_since(self.entered_at) >= c.reverse_duration {
                    if obs.depth_mm >= self.working_length_mm {
                        self.set_state(now, State::Disengage, Reason::WorkingLength);
                    } else {
                        self.set_state(now, State::CleaningShaping, Reason::ReverseDone);
                    }
                }
            }
            State::Disengage => {
                if obs.depth_mm <= T::zero() {
                    self.set_state(now, State::Idle, Reason::Withdrawn);
                }
            }
            State::Idle | State::Troubleshooting | State::Halted => {}
        }
    }

    /// One tick: the event (if any), then the observation's fault checks, then the state's own
    /// progress; at most three transitions, all through the audit ring. Infallible and O(1).
    ///
    /// `now` must not go backwards (F9 → Halt).
    ///
    /// ```
    /// use endoctl::time::Instant;
    /// use endoctl::workflow::{Event, Observation, State, Workflow, WorkflowConfig};
    /// let mut wf = Workflow::<f64>::new(WorkflowConfig::with_working_length(20.0)).unwrap();
    /// let obs = Observation::new(0.0, 0.0, 0.0);
    /// let t = Instant::from_micros;
    /// wf.step(t(0), &obs, Some(Event::PtmConnected));
    /// wf.step(t(10_000), &obs, Some(Event::Register));
    /// let out = wf.step(t(20_000), &obs, Some(Event::Start));
    /// assert_eq!(out.state, State::Insertion);
    /// assert_eq!(out.desired_wrench.force.z, -0.4); // pushing into the canal
    /// assert!(!out.handpiece.enabled);
    /// ```
    pub fn step(&mut self, now: Instant, obs: &Observation<T>, event: Option<Event>) -> Output<T> {
        let clock_ok = self.last_now.is_none_or(|last| now >= last);
        self.last_now = Some(match self.last_now {
            Some(last) if last > now => last,
            _ => now,
        });
        let mut ignored = None;
        if let Some(e) = event {
            let before = self.state;
            if self.on_event(now, obs, e) {
                ignored = Some((before, e));
            }
        }
        if !clock_ok {
            self.halt(now, Reason::ClockFault);
        }
        self.check_observation(now, obs);
        if self.state.is_automated() {
            self.progress(now, obs);
        }
        let at_working_length =
            self.state == State::Disengage && obs.depth_mm >= self.working_length_mm;
        self.output(ignored, at_working_length)
    }

    /// A fault found outside the workflow after this tick's [`step`](Self::step) — a control
    /// block that failed, or a Hold that timed out while the command was computed — enters
    /// here: Halt with `reason` through the same choke point (the audit ring records `reason`),
    /// unless already Halted. `now` is the tick's time, as given to `step`.
    ///
    /// ```
    /// use endoctl::time::Instant;
    /// use endoctl::workflow::{Reason, State, Workflow, WorkflowConfig};
    /// let mut wf = Workflow::<f64>::new(WorkflowConfig::with_working_length(20.0)).unwrap();
    /// let out = wf.fault(Instant::from_micros(2_000), Reason::InvalidCommand);
    /// assert_eq!(out.state, State::Halted);
    /// assert_eq!(wf.audit().last().map(|t| t.reason), Some(Reason::InvalidCommand));
    /// ```
    pub fn fault(&mut self, now: Instant, reason: Reason) -> Output<T> {
        self.halt(now, reason);
        self.output(None, false)
    }

    fn output(&self, ignored: Option<(State, Event)>, at_working_length: bool) -> Output<T> {
        let c = &self.config;
        let z = |fz: T| Wrench::new(Vector3::new(T::zero(), T::zero(), fz), Vector3::zeros());
        let forward = Handpiece {
            rpm: c.cleaning_rpm,
            direction: Direction::Forward,
            enabled: true,
        };
        let reverse = Handpiece {
            rpm: c.reverse_rpm,
            direction: Direction::Reverse,
            enabled: true,
        };
        let (desired_wrench, handpiece) = match self.state {
            State::Idle | State::Troubleshooting | State::Halted => {
                (Wrench::zero(), Handpiece::off())
            }
            State::Insertion => (z(-c.insertion_force_n), Handpiece::off()),
            State::CleaningShaping => {
                let f = c
                    .cleaning_force_steps_n
                    .get(self.force_step)
                    .copied()
                    .unwrap_or(c.insertion_force_n);
                (z(-f), forward)
            }
            State::Reverse => (Wrench::zero(), reverse),
            State::Disengage => (z(c.disengage_force_n), reverse),
        };
        Output {
            state: self.state,
            mode: self.state.mode(),
            desired_wrench,
            handpiece,
            allow_motion: self.state != State::Halted,
            ignored,
            fault: self.fault,
            at_working_length,
        }
    }
}

impl<T: Real, const N: usize> Workflow<T, N> {
    /// A placeholder for a controller that is not initialised yet (`Controller::uninit`): zeros,
    /// not a valid value to compute with.
    pub(crate) const fn blank() -> Self {
        Self {
            config: WorkflowConfig::blank(),
            working_length_mm: T::ZERO,
            state: State::Idle,
            entered_at: Instant::ZERO,
            last_now: None,
            ptm_connected: false,
            registered: false,
            max_depth_mm: T::ZERO,
            resume_depth_mm: None,
            force_step: 0,
            file_index: 0,
            within_since: Instant::ZERO,
            consecutive_reverses: 0,
            over_lateral: 0,
            over_torque: 0,
            fault: None,
            audit: AuditRing::new(),
            transitions: 0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::workflow::{EVENTS, Mode, STATES};

    const WL: f64 = 20.0;
    type Wf = Workflow<f64>;

    fn t(us: u64) -> Instant {
        Instant::from_micros(us)
    }

    /// An observation that changes nothing in any state: inside the canal, a light push below
    /// the insertion force, no torque.
    fn quiet() -> Observation<f64> {
        Observation::new(1.0, -0.1, 0.0)
    }

    fn ready() -> (Wf, u64) {
        let mut wf = Wf::new(WorkflowConfig::with_working_length(WL)).unwrap();
        let o = Observation::new(0.0, 0.0, 0.0);
        wf.step(t(0), &o, Some(Event::PtmConnected));
        wf.step(t(1_000), &o, Some(Event::Register));
        (wf, 2_000)
    }

    /// Builds `state` through legal transitions; returns the workflow and the next free time.
    fn reach(state: State) -> (Wf, u64) {
        let (mut wf, mut now) = ready();
        let mut go = |wf: &mut Wf, obs: Observation<f64>, e: Option<Event>| {
            let out = wf.step(t(now), &obs, e);
            now += 1_000;
            out
        };
        match state {
            State::Idle => {}
            State::Halted => {
                go(&mut wf, quiet(), Some(Event::Stop));
            }
            State::Insertion
            | State::CleaningShaping
            | State::Reverse
            | State::Disengage
            | State::Troubleshooting => {
                assert_eq!(
                    go(&mut wf, quiet(), Some(Event::Start)).state,
                    State::Insertion
                );
                match state {
                    State::Troubleshooting => {
                        go(&mut wf, quiet(), Some(Event::PtmFault));
                    }
                    State::CleaningShaping | State::Reverse | State::Disengage => {
                        go(&mut wf, Observation::new(1.0, -0.4, 0.0), None);
                        match state {
                            State::Reverse => {
                                go(&mut wf, Observation::new(1.0, -0.4, 9.0), None);
                            }
                            State::Disengage => {
                                go(&mut wf, quiet(), Some(Event::FlushRequest));
                            }
                            _ => {}
                        }
                    }
                    _ => {}
                }
            }
        }
        assert_eq!(wf.state(), state);
        (wf, now)
    }

    /// (state, event) → (state after, ignored), for the `quiet` observation.
    fn expected(s: State, e: Event) -> (State, bool) {
        use Event as E;
        use State as S;
        if e.halt_reason().is_some() {
            return (S::Halted, false);
        }
        match (s, e) {
            (S::Idle, E::PtmConnected | E::Register | E::FileExchange { .. } | E::PtmFault) => {
                (S::Idle, false)
            }
            (S::Idle, E::Start) => (S::Insertion, false),
            (S::Idle, E::FlushRequest | E::Reset) => (S::Idle, true),
            (S::Insertion | S::CleaningShaping | S::Reverse, E::FlushRequest) => {
                (S::Disengage, false)
            }
            (S::Halted, E::Reset) | (S::Troubleshooting, E::Reset) => (S::Idle, false),
            (S::Halted, _) => (S::Halted, true),
            (_, E::Stop) => (S::Halted, false),
            (S::Troubleshooting, E::PtmConnected | E::PtmFault) => (S::Troubleshooting, false),
            (S::Troubleshooting, _) => (S::Troubleshooting, true),
            (_, E::PtmFault) => (S::Troubleshooting, false),
            (other, _) => (other, true),
        }
    }

    // F13: every (state, event) pair.
    #[test]
    fn every_state_event_pair() {
        let mut checked = 0;
        for s in STATES {
            for e in EVENTS {
                let (mut wf, now) = reach(s);
                let before = wf.transition_count();
                let out = wf.step(t(now), &quiet(), Some(e));
                let (to, ignored) = expected(s, e);
                assert_eq!(out.state, to, "{s:?} + {e:?}");
                assert_eq!(out.ignored.is_some(), ignored, "{s:?} + {e:?}");
                if ignored {
                    assert_eq!(out.ignored, Some((s, e)));
                }
                // A change is audited, with the tick's time.
                if to != s {
                    let last = wf.audit().last().copied().unwrap();
                    assert_eq!((last.from, last.to, last.at), (s, to, t(now)));
                    assert_eq!(wf.transition_count(), before + 1);
                } else {
                    assert_eq!(wf.transition_count(), before);
                }
                checked += 1;
            }
        }
        assert_eq!(checked, STATES.len() * EVENTS.len());
    }

    // F13
    #[test]
    fn start_needs_ptm_and_registration() {
        let mut wf = Wf::new(WorkflowConfig::with_working_length(WL)).unwrap();
        let o = Observation::new(0.0, 0.0, 0.0);
        let out = wf.step(t(0), &o, Some(Event::Start));
        assert_eq!(out.ignored, Some((State::Idle, Event::Start)));
        let out = wf.step(t(1), &o, Some(Event::Register));
        assert_eq!(out.ignored, Some((State::Idle, Event::Register)));
        wf.step(t(2), &o, Some(Event::PtmConnected));
        assert_eq!(wf.step(t(3), &o, Some(Event::Start)).state, State::Idle);
        wf.step(t(4), &o, Some(Event::Register));
        // Tracking lost at the moment of Start: refused.
        let mut lost = o;
        lost.tracking_valid = false;
        assert!(wf.step(t(5), &lost, Some(Event::Start)).ignored.is_some());
        assert_eq!(
            wf.step(t(6), &o, Some(Event::Start)).state,
            State::Insertion
        );
        // Back in Idle the registration is gone: Start needs a new Register.
        wf.step(t(7), &o, Some(Event::FlushRequest));
        assert_eq!(wf.step(t(8), &o, None).state, State::Idle);
        assert!(wf.step(t(9), &o, Some(Event::Start)).ignored.is_some());
    }

    // F7: S2 instant limits just below and just above, halting in the same tick.
    #[test]
    fn s2_limits_just_below_and_above() {
        for s in [
            State::Insertion,
            State::CleaningShaping,
            State::Reverse,
            State::Disengage,
        ] {
            for (lateral, torque, halts) in [
                (3.89, 0.0, false),
                (3.9, 0.0, false),
                (3.91, 0.0, true),
                (0.0, 11.99, false),
                (0.0, -11.99, false),
                (0.0, 12.01, true),
                (0.0, -12.01, true),
            ] {
                let (mut wf, now) = reach(s);
                let mut o = quiet();
                o.lateral_force_n = lateral;
                o.torque_z_nmm = torque;
                let out = wf.step(t(now), &o, None);
                if halts {
                    assert_eq!(out.state, State::Halted, "{s:?} {lateral} {torque}");
                    assert!(!out.allow_motion && !out.handpiece.enabled);
                    assert_eq!(out.handpiece.rpm, 0.0);
                    assert_eq!(out.desired_wrench, Wrench::zero());
                    let want = if lateral > 0.0 {
                        Reason::LateralForceLimit
                    } else {
                        Reason::AxialTorqueLimit
                    };
                    assert_eq!(out.fault, Some(want));
                } else {
                    assert_ne!(out.state, State::Halted, "{s:?} {lateral} {torque}");
                }
            }
        }
        // In HRC the sensor reads the dentist's hand: no S2 halt.
        let (mut wf, now) = reach(State::Idle);
        let mut o = quiet();
        o.lateral_force_n = 10.0;
        assert_eq!(wf.step(t(now), &o, None).state, State::Idle);
    }

    // F7: the sustained tier trips at exactly N observations in a row, not at N − 1, and a
    // sample back below the tier restarts the count.
    #[test]
    fn s2_sustained_tier_at_n_minus_1_and_n_samples() {
        let n = WorkflowConfig::<f64>::with_working_length(WL).sustained_samples;
        assert_eq!(n, 50);
        for (state, lateral, torque, reason) in [
            (State::Insertion, 3.2, 0.0, Reason::SustainedLateralForce),
            (State::Disengage, 3.2, 0.0, Reason::SustainedLateralForce),
            // In Reverse the reversing torque is expected, but not above the tier for 100 ms.
            (State::Reverse, 0.0, -10.5, Reason::SustainedAxialTorque),
        ] {
            let (mut wf, mut now) = reach(state);
            let mut o = quiet();
            o.lateral_force_n = lateral;
            o.torque_z_nmm = torque;
            // N − 1 over the tier, one below it, N − 1 again: no halt.
            for k in 0..(2 * n - 1) {
                let mut obs = o;
                if k == n - 1 {
                    obs = quiet();
                }
                let out = wf.step(t(now), &obs, None);
                now += 1_000;
                assert_eq!(out.state, state, "{state:?} sample {k}");
            }
            // The N-th in a row halts, in that tick.
            let out = wf.step(t(now), &o, None);
            assert_eq!(out.state, State::Halted, "{state:?}");
            assert_eq!(out.fault, Some(reason));
            assert!(!out.allow_motion && !out.handpiece.enabled);
        }
        // A torque above the tier in Cleaning & Shaping reverses first (one sample).
        let (mut wf, now) = reach(State::CleaningShaping);
        let out = wf.step(t(now), &Observation::new(1.0, -0.4, 10.5), None);
        assert_eq!(out.state, State::Reverse);
        // In HRC there is no count.
        let (mut wf, mut now) = reach(State::Idle);
        let mut o = quiet();
        o.lateral_force_n = 3.5;
        for _ in 0..(2 * n) {
            assert_eq!(wf.step(t(now), &o, None).state, State::Idle);
            now += 1_000;
        }
    }

    // F8: S3 halts.
    #[test]
    fn s3_limits_halt() {
        for (speed, err, reason) in [
            (2.51, 0.0, Some(Reason::PatientSpeed)),
            (2.5, 0.0, None),
            (0.0, 1.51, Some(Reason::TrackingError)),
            (0.0, 1.5, None),
        ] {
            let (mut wf, now) = reach(State::CleaningShaping);
            let mut o = quiet();
            o.patient_speed_mm_s = speed;
            o.tracking_error_mm = err;
            let out = wf.step(t(now), &o, None);
            assert_eq!(out.fault, reason);
            assert_eq!(out.state == State::Halted, reason.is_some());
        }
    }

    // F2, F6, F4, F9
    #[test]
    fn bad_observations() {
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            for field in 0..6 {
                for s in [State::Idle, State::CleaningShaping, State::Troubleshooting] {
                    let (mut wf, now) = reach(s);
                    let mut o = quiet();
                    match field {
                        0 => o.depth_mm = bad,
                        1 => o.force_z_n = bad,
                        2 => o.torque_z_nmm = bad,
                        3 => o.lateral_force_n = bad,
                        4 => o.tracking_error_mm = bad,
                        _ => o.patient_speed_mm_s = bad,
                    }
                    let out = wf.step(t(now), &o, None);
                    assert_eq!(out.state, State::Halted);
                    assert_eq!(out.fault, Some(Reason::NonFiniteObservation));
                    assert!(out.desired_wrench.is_finite() && out.handpiece.rpm == 0.0);
                }
            }
        }
        // F6: invalid wrench.
        let (mut wf, now) = reach(State::Insertion);
        let mut o = quiet();
        o.wrench_valid = false;
        assert_eq!(wf.step(t(now), &o, None).fault, Some(Reason::InvalidWrench));
        // F4: no PTM pose during the procedure → HRC.
        let (mut wf, now) = reach(State::CleaningShaping);
        let mut o = quiet();
        o.tracking_valid = false;
        let out = wf.step(t(now), &o, None);
        assert_eq!((out.state, out.mode), (State::Troubleshooting, Mode::Hrc));
        assert_eq!(out.fault, Some(Reason::TrackingLost));
        assert!(!out.handpiece.enabled);
        // F9: the clock goes backwards.
        let (mut wf, now) = reach(State::CleaningShaping);
        let out = wf.step(t(now - 2_000), &quiet(), None);
        assert_eq!(out.fault, Some(Reason::ClockFault));
    }

    // F7: torque → Reverse → back; again right after → Troubleshooting.
    #[test]
    fn reverse_then_troubleshooting() {
        let (mut wf, mut now) = reach(State::Reverse);
        let spike = Observation::new(1.0, -0.4, -9.0);
        let out = wf.step(t(now), &spike, None);
        assert_eq!(out.state, State::Reverse);
        assert_eq!(
            (out.handpiece.rpm, out.handpiece.direction),
            (250.0, Direction::Reverse)
        );
        // Entered at now - 1000; 1 s later back to cleaning.
        now += 1_000_000 - 2_000;
        assert_eq!(wf.step(t(now), &quiet(), None).state, State::Reverse);
        now += 1_000;
        let out = wf.step(t(now), &quiet(), None);
        assert_eq!(out.state, State::CleaningShaping);
        assert_eq!(
            (out.handpiece.rpm, out.handpiece.direction),
            (150.0, Direction::Forward)
        );
        now += 10_000;
        let out = wf.step(t(now), &spike, None);
        assert_eq!(out.state, State::Troubleshooting);
        assert_eq!(out.fault, Some(Reason::TorqueDespiteReverse));
        // After 1 s within the threshold the chain is cleared instead.
        let (mut wf, mut now) = reach(State::Reverse);
        now += 1_000_000;
        assert_eq!(
            wf.step(t(now), &quiet(), None).state,
            State::CleaningShaping
        );
        now += 1_000_000;
        wf.step(t(now), &quiet(), None);
        assert_eq!(wf.consecutive_reverses(), 0);
        assert_eq!(wf.step(t(now + 1), &spike, None).state, State::Reverse);
    }

    // F12
    #[test]
    fn working_length_disengages() {
        for s in [State::Insertion, State::CleaningShaping] {
            let (mut wf, now) = reach(s);
            let out = wf.step(t(now), &Observation::new(WL, -0.1, 0.0), None);
            assert_eq!(out.state, State::Disengage);
            assert_eq!(out.desired_wrench.force.z, 0.8);
            assert_eq!(wf.audit().last().unwrap().reason, Reason::WorkingLength);
        }
        let (mut wf, now) = reach(State::CleaningShaping);
        let out = wf.step(t(now), &Observation::new(WL - 1e-9, -0.1, 0.0), None);
        assert_eq!(out.state, State::CleaningShaping);
        // At the end of a reverse past the working length: Disengage, not Cleaning.
        let (mut wf, now) = reach(State::Reverse);
        let out = wf.step(
            t(now + 1_000_000),
            &Observation::new(WL + 0.1, 0.0, 0.0),
            None,
        );
        assert_eq!(out.state, State::Disengage);
    }

    #[test]
    fn desired_wrench_signs_and_handpiece() {
        let z = |s: State| {
            let (mut wf, now) = reach(s);
            let out = wf.step(t(now), &quiet(), None);
            assert_eq!(out.state, s);
            assert_eq!(out.desired_wrench.torque, Vector3::zeros());
            assert_eq!(
                (out.desired_wrench.force.x, out.desired_wrench.force.y),
                (0.0, 0.0)
            );
            (
                out.desired_wrench.force.z,
                out.handpiece,
                out.mode,
                out.allow_motion,
            )
        };
        let off = Handpiece::off();
        assert_eq!(z(State::Idle), (0.0, off, Mode::Hrc, true));
        assert_eq!(z(State::Insertion), (-0.4, off, Mode::Hybrid, true));
        let (fz, hp, ..) = z(State::CleaningShaping);
        assert_eq!(
            (fz, hp.rpm, hp.direction, hp.enabled),
            (-0.4, 150.0, Direction::Forward, true)
        );
        let (fz, hp, ..) = z(State::Reverse);
        assert_eq!(
            (fz, hp.rpm, hp.direction, hp.enabled),
            (0.0, 250.0, Direction::Reverse, true)
        );
        let (fz, hp, ..) = z(State::Disengage);
        assert_eq!(
            (fz, hp.rpm, hp.direction, hp.enabled),
            (0.8, 250.0, Direction::Reverse, true)
        );
        assert_eq!(z(State::Troubleshooting), (0.0, off, Mode::Hrc, true));
        assert_eq!(z(State::Halted), (0.0, off, Mode::Stopped, false));
    }

    #[test]
    fn file_exchange_resumes_at_previous_depth() {
        let (mut wf, mut now) = reach(State::CleaningShaping);
        let mut tick = |wf: &mut Wf, o: Observation<f64>, e: Option<Event>| {
            now += 1_000;
            wf.step(t(now), &o, e)
        };
        tick(&mut wf, Observation::new(7.5, -0.3, 0.0), None);
        tick(&mut wf, quiet(), Some(Event::FlushRequest));
        assert_eq!(
            tick(&mut wf, Observation::new(0.0, 0.0, 0.0), None).state,
            State::Idle
        );
        assert_eq!(wf.max_depth_mm(), 7.5);
        let o = Observation::new(0.0, 0.0, 0.0);
        assert_eq!(wf.file_index(), 0);
        tick(&mut wf, o, Some(Event::FileExchange { resume: true }));
        assert_eq!(wf.resume_depth_mm(), Some(7.5));
        assert_eq!(wf.file_index(), 1);
        assert!(!wf.ready());
        tick(&mut wf, o, Some(Event::PtmConnected));
        tick(&mut wf, o, Some(Event::Register));
        assert_eq!(tick(&mut wf, o, Some(Event::Start)).state, State::Insertion);
        // Free insertion (no push) until the previous depth is matched.
        assert_eq!(
            tick(&mut wf, Observation::new(7.4, -0.1, 0.0), None).state,
            State::Insertion
        );
        assert_eq!(
            tick(&mut wf, Observation::new(7.5, -0.1, 0.0), None).state,
            State::CleaningShaping
        );
        assert_eq!(
            wf.audit().last().unwrap().reason,
            Reason::PreviousDepthMatched
        );
        assert_eq!(wf.resume_depth_mm(), None);
        // Without resume the depth is forgotten.
        tick(&mut wf, quiet(), Some(Event::FlushRequest));
        tick(&mut wf, Observation::new(0.0, 0.0, 0.0), None);
        tick(&mut wf, o, Some(Event::FileExchange { resume: false }));
        assert_eq!((wf.resume_depth_mm(), wf.max_depth_mm()), (None, 0.0));
        assert_eq!(wf.file_index(), 2);
    }

    // F2, F12: a fault found after the tick's step halts from every state through the choke
    // point, with its own reason in the audit ring; Halted stays Halted with its first reason.
    #[test]
    fn fault_halts_from_every_state_with_its_reason() {
        for s in STATES {
            let (mut wf, now) = reach(s);
            let before = wf.transition_count();
            let out = wf.fault(t(now), Reason::InvalidCommand);
            assert_eq!(out.state, State::Halted, "{s:?}");
            assert!(!out.allow_motion && !out.handpiece.enabled, "{s:?}");
            let last = wf.audit().last().copied().unwrap();
            if s == State::Halted {
                assert_eq!(wf.transition_count(), before, "{s:?}");
                assert_eq!(last.reason, Reason::OperatorStop);
                assert_eq!(out.fault, Some(Reason::OperatorStop));
            } else {
                assert_eq!(wf.transition_count(), before + 1, "{s:?}");
                assert_eq!(
                    (last.from, last.to, last.reason),
                    (s, State::Halted, Reason::InvalidCommand)
                );
                assert_eq!(out.fault, Some(Reason::InvalidCommand));
            }
        }
    }

    #[test]
    fn audit_ring_keeps_the_newest() {
        let (mut wf, mut now) = ready();
        let mut small = Workflow::<f64, 4>::new(*wf.config()).unwrap();
        for _ in 0..5 {
            for w in [Event::Stop, Event::Reset] {
                now += 1;
                wf.step(t(now), &quiet(), Some(w));
                small.step(t(now), &quiet(), Some(w));
            }
        }
        assert_eq!(small.transition_count(), 10);
        assert_eq!(small.audit().count(), 4);
        let all: heapless::Vec<Transition, 16> = wf.audit().copied().collect();
        let newest: heapless::Vec<Transition, 4> = small.audit().copied().collect();
        assert_eq!(&all[6..], &newest[..]);
        assert_eq!(newest[3].reason, Reason::OperatorReset);
    }

    // F15: the hand-written ring at its edges (capacity 0 and 1, before and after wrapping).
    #[test]
    fn audit_ring_edges() {
        let tr = |k: u64| Transition {
            at: t(k),
            from: State::Idle,
            to: State::Halted,
            reason: Reason::OperatorStop,
        };
        let mut zero = AuditRing::<0>::new();
        zero.push(tr(1));
        assert_eq!(zero.oldest_first().count(), 0);
        let mut one = AuditRing::<1>::new();
        assert_eq!(one.oldest_first().count(), 0);
        for k in 1..=3 {
            one.push(tr(k));
            let got: heapless::Vec<Transition, 2> = one.oldest_first().copied().collect();
            assert_eq!(&got[..], &[tr(k)]);
        }
        let mut three = AuditRing::<3>::new();
        for k in 1..=7 {
            three.push(tr(k));
            let got: heapless::Vec<u64, 3> =
                three.oldest_first().map(|x| x.at.as_micros()).collect();
            let want: heapless::Vec<u64, 3> = (k.saturating_sub(2).max(1)..=k).collect();
            assert_eq!(got, want);
            assert_eq!(three.oldest_first().next_back().map(|x| x.at), Some(t(k)));
        }
    }
}
