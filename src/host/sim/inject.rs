//! Fault injection into the closed-loop simulation (host only): the catalogue [`FaultKind`] of
//! what the plant can do wrong (every row of docs/faults.md F1–F13 it can produce), one
//! [`Injection`] (kind, [`Trigger`], magnitude, duration), the seeded [`plan`] that draws 0–3 of
//! them per run, and the [`Injector`] that [`Surgery::step`](super::surgery::Surgery::step) asks
//! at each boundary of the tick (strings after the sensor read, the F/T sample, the joints, the
//! robot-fault input, the operator event, the controller's clock, the arm plant, the true
//! contact wrench, the patient). docs/campaign.md lists the catalogue with its magnitudes.
//!
//! An injection is *inactive* until its trigger fires; from then on it is active for its
//! duration (`duration_s`, possibly infinite). The injector has no randomness of its own: every
//! random choice (which string, which joint, which illegal event, the sign) is in the
//! [`Injection`] the plan drew, so a run is reproduced from (seed, run) alone.

use std::vec::Vec;

use nalgebra::Vector3;

use super::patient::Jerk;
use crate::host::rng::Noise;
use crate::workflow::{Event, Reason, State};
use crate::{Fault, Sample, WrenchSample};

/// Controller period of the simulation, s (the surgery's tick).
const DT: f64 = 0.002;

/// What goes wrong. The magnitude and the channel of an [`Injection`] mean what each variant
/// says; the answers ([`FaultKind::answers`]) are the faults of docs/faults.md the controller is
/// expected to report for it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum FaultKind {
    /// F4: string `channel` goes slack: its reading drops by `magnitude` mm (the spring pulls it
    /// home).
    StringSlack,
    /// F4: string `channel` snags: its reading grows by `magnitude` mm.
    StringSnag,
    /// F2: string `channel` reads NaN.
    StringNan,
    /// F3: string `channel` reads `magnitude` mm (signed) beyond its value, past the 19 mm
    /// stroke.
    StringOutOfRange,
    /// F3/F4: string `channel` is off by `magnitude` mm (signed) for one sample.
    StringGlitch,
    /// F1: the F/T sample stops updating (value and sample time frozen at the trigger).
    WrenchStale,
    /// F6: the F/T status reports saturation.
    WrenchSaturated,
    /// F6: the F/T status reports a fault.
    WrenchFaultBit,
    /// F6 (F7 in the automated states): force channel `channel % 3` reads `magnitude` N
    /// (signed), absurd but finite.
    WrenchAbsurd,
    /// F1: the joint feed freezes (value and sample time frozen at the trigger).
    JointsFrozen,
    /// F10: the robot reports an error (`Inputs::robot_fault`).
    RobotError,
    /// F10: the robot link is lost: `robot_fault` set, no joint sample, and no command reaches
    /// the arm (the robot's own velocity timeout stops it).
    LinkLost,
    /// F11: joint `channel % 6` of the plant arm seizes for good.
    JointSeize,
    /// F8: the patient jerks by `|displacement|` mm at a peak speed of `magnitude` mm/s
    /// (above 2.5 mm/s) in the direction drawn.
    PatientJerk,
    /// F7: the true contact torque τ_z grows by `magnitude` N·mm (in the direction of the
    /// contact's own torque).
    TorqueSpike,
    /// F9: the controller's clock (the `now` of `Controller::step` and every sample time on the
    /// same clock) jumps by `magnitude` ms (signed) for good.
    ClockJump,
    /// F9: the control loop overruns: `channel` (1–3) late ticks in a row, each after
    /// `magnitude` periods without a tick (no command reaches the arm meanwhile).
    Overrun,
    /// F13: one operator event that is illegal in the state it arrives in.
    IllegalEvent,
    /// F8/F11: a tracking error beyond 1.5 mm: the patient drifts laterally by `|displacement|`
    /// mm just under the speed limit while the arm executes only `magnitude` (0–0.5) of every
    /// command.
    TrackingError,
}

/// Every kind, in declaration order.
pub const KINDS: [FaultKind; 19] = [
    FaultKind::StringSlack,
    FaultKind::StringSnag,
    FaultKind::StringNan,
    FaultKind::StringOutOfRange,
    FaultKind::StringGlitch,
    FaultKind::WrenchStale,
    FaultKind::WrenchSaturated,
    FaultKind::WrenchFaultBit,
    FaultKind::WrenchAbsurd,
    FaultKind::JointsFrozen,
    FaultKind::RobotError,
    FaultKind::LinkLost,
    FaultKind::JointSeize,
    FaultKind::PatientJerk,
    FaultKind::TorqueSpike,
    FaultKind::ClockJump,
    FaultKind::Overrun,
    FaultKind::IllegalEvent,
    FaultKind::TrackingError,
];

impl FaultKind {
    /// A short name (snake case, for tables and JSON).
    pub const fn name(self) -> &'static str {
        match self {
            Self::StringSlack => "string_slack",
            Self::StringSnag => "string_snag",
            Self::StringNan => "string_nan",
            Self::StringOutOfRange => "string_out_of_range",
            Self::StringGlitch => "string_glitch",
            Self::WrenchStale => "wrench_stale",
            Self::WrenchSaturated => "wrench_saturated",
            Self::WrenchFaultBit => "wrench_fault_bit",
            Self::WrenchAbsurd => "wrench_absurd",
            Self::JointsFrozen => "joints_frozen",
            Self::RobotError => "robot_error",
            Self::LinkLost => "link_lost",
            Self::JointSeize => "joint_seize",
            Self::PatientJerk => "patient_jerk",
            Self::TorqueSpike => "torque_spike",
            Self::ClockJump => "clock_jump",
            Self::Overrun => "overrun",
            Self::IllegalEvent => "illegal_event",
            Self::TrackingError => "tracking_error",
        }
    }

    /// The faults (docs/faults.md) that answer this kind: the controller reports one of them in
    /// `Tick::faults`, or the workflow latches a reason whose [`Fault::of_reason`] is one of
    /// them.
    pub const fn answers(self) -> &'static [Fault] {
        use Fault as F;
        match self {
            Self::StringSlack | Self::StringSnag => &[F::F3, F::F4, F::F5],
            Self::StringNan => &[F::F2],
            Self::StringOutOfRange => &[F::F3, F::F4, F::F5],
            Self::StringGlitch => &[F::F3, F::F4, F::F5],
            Self::WrenchStale => &[F::F1],
            Self::WrenchSaturated | Self::WrenchFaultBit => &[F::F6],
            Self::WrenchAbsurd => &[F::F6, F::F7],
            Self::JointsFrozen => &[F::F1, F::F10, F::F11],
            Self::RobotError | Self::LinkLost => &[F::F10],
            // The arm not following shows as a following error (F11) or, when the patient moves
            // away first, as a tracking error (F8).
            Self::JointSeize => &[F::F11, F::F8],
            Self::PatientJerk => &[F::F8, F::F7, F::F4, F::F12],
            Self::TorqueSpike => &[F::F7],
            Self::ClockJump | Self::Overrun => &[F::F9],
            Self::IllegalEvent => &[F::F13],
            Self::TrackingError => &[F::F8, F::F11],
        }
    }

    /// Workflow reasons that answer this kind besides those of [`answers`](Self::answers): a
    /// torque spike in Cleaning & Shaping is answered by a Reverse ([`Reason::TorqueThreshold`]);
    /// refused strings of any kind end in HRC through [`Reason::PtmFault`] or
    /// [`Reason::TrackingLost`] (docs/faults.md F2–F5); a stale F/T sample halts through the
    /// Hold's [`Reason::SensorFault`] (F1).
    pub const fn answer_reasons(self) -> &'static [Reason] {
        match self {
            Self::TorqueSpike => &[Reason::TorqueThreshold],
            Self::StringSlack
            | Self::StringSnag
            | Self::StringNan
            | Self::StringOutOfRange
            | Self::StringGlitch => &[Reason::PtmFault, Reason::TrackingLost],
            Self::WrenchStale => &[Reason::SensorFault],
            _ => &[],
        }
    }

    /// Whether the fault table answers this kind, while it is active, with a Halt in the same
    /// tick in every state (F6 status bits, F10): the monitor then expects a zero command and
    /// the rotation off (invariant I2).
    pub const fn halts_at_once(self) -> bool {
        matches!(
            self,
            Self::WrenchSaturated | Self::WrenchFaultBit | Self::RobotError | Self::LinkLost
        )
    }

    /// Whether the kind corrupts the F/T sample the controller sees (so the controller cannot
    /// see the true contact wrench while it is active).
    pub const fn corrupts_wrench(self) -> bool {
        matches!(
            self,
            Self::WrenchStale | Self::WrenchSaturated | Self::WrenchFaultBit | Self::WrenchAbsurd
        )
    }
}

/// A set of [`FaultKind`]s (bit i = `KINDS[i]`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct KindSet(u32);

impl KindSet {
    /// Whether `kind` is in the set.
    pub const fn contains(self, kind: FaultKind) -> bool {
        self.0 & (1 << kind as u32) != 0
    }

    /// Adds `kind`.
    pub fn insert(&mut self, kind: FaultKind) {
        self.0 |= 1 << kind as u32;
    }

    /// Whether the set is empty.
    pub const fn is_empty(self) -> bool {
        self.0 == 0
    }

    /// The kinds in declaration order.
    pub fn iter(self) -> impl Iterator<Item = FaultKind> {
        KINDS.into_iter().filter(move |k| self.contains(*k))
    }
}

/// When an injection starts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Trigger {
    /// At this simulated time, s.
    At {
        /// Time, s.
        t_s: f64,
    },
    /// `after_ms` ms after the workflow enters `state`, counting the first entry at or after
    /// `not_before_s` s during which the state lasts that long.
    InState {
        /// The state.
        state: State,
        /// Earliest entry considered, s.
        not_before_s: f64,
        /// Delay after the entry, ms.
        after_ms: f64,
    },
}

/// One fault to inject.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Injection {
    /// What goes wrong.
    pub kind: FaultKind,
    /// When it starts.
    pub trigger: Trigger,
    /// Size, in the unit [`FaultKind`] gives for the kind (mm, N, N·mm, mm/s, ms, periods or a
    /// fraction).
    pub magnitude: f64,
    /// How long it stays active once triggered, s (`f64::INFINITY`: for good).
    pub duration_s: f64,
    /// Which string (0–5), joint (0–5), force axis (0–2) or repeat count, as the kind says.
    pub channel: usize,
    /// A direction for the kinds that move the patient (unit vector in {P0}, mm for the
    /// displacement: its norm is the displacement).
    pub displacement_mm: [f64; 3],
    /// Random bits for the choices made when it fires (which illegal event).
    pub selector: u64,
}

impl Injection {
    /// An injection of `kind` at `t_s` with `magnitude` and `duration_s`, channel 0, no
    /// displacement.
    ///
    /// ```
    /// use endoctl::host::sim::inject::{FaultKind, Injection};
    /// let i = Injection::at(FaultKind::WrenchSaturated, 5.0, 0.0, 0.01);
    /// assert_eq!(i.kind, FaultKind::WrenchSaturated);
    /// ```
    pub fn at(kind: FaultKind, t_s: f64, magnitude: f64, duration_s: f64) -> Self {
        Self {
            kind,
            trigger: Trigger::At { t_s },
            magnitude,
            duration_s,
            channel: 0,
            displacement_mm: [0.0; 3],
            selector: 0,
        }
    }
}

/// One injection that fired: when and in which state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fired {
    /// The injection.
    pub injection: Injection,
    /// The tick it fired on (0-based tick count of the run).
    pub tick: u64,
    /// Simulated time it fired, s.
    pub t_s: f64,
    /// The workflow state when it fired.
    pub state: State,
}

/// States a trigger can name (Halted is absorbing: nothing left to test there).
const TRIGGER_STATES: [State; 6] = [
    State::Idle,
    State::Insertion,
    State::CleaningShaping,
    State::Reverse,
    State::Disengage,
    State::Troubleshooting,
];

/// The seeded plan of run `run` of a campaign seeded with `seed`: 0–3 injections (none with
/// probability 0.1, one 0.4, two 0.3, three 0.2), each of a uniformly drawn kind, with a trigger
/// at a time in the first 110 s of the procedure or in a state, a magnitude and a duration drawn
/// per kind (docs/campaign.md). Draws from [`Noise::stream`]`(seed, 2 · run + 1)` only.
///
/// ```
/// let a = endoctl::host::sim::inject::plan(1, 7);
/// assert_eq!(a, endoctl::host::sim::inject::plan(1, 7));
/// assert!(a.len() <= 3);
/// ```
pub fn plan(seed: u64, run: u64) -> Vec<Injection> {
    let mut n = Noise::stream(seed, run.wrapping_mul(2).wrapping_add(1));
    let u = n.unit();
    let count = if u < 0.1 {
        0
    } else if u < 0.5 {
        1
    } else if u < 0.8 {
        2
    } else {
        3
    };
    (0..count).map(|_| draw(&mut n)).collect()
}

/// Index of a draw in `0..len` (len ≥ 1).
fn pick(n: &mut Noise, len: usize) -> usize {
    ((n.unit() * len as f64) as usize).min(len.saturating_sub(1))
}

/// One injection of any kind.
pub fn draw(n: &mut Noise) -> Injection {
    let kind = KINDS.get(pick(n, KINDS.len())).copied().unwrap_or(KINDS[0]);
    draw_kind(n, kind)
}

/// One injection of `kind`: a trigger, a magnitude and a duration drawn as docs/campaign.md
/// says.
pub fn draw_kind(n: &mut Noise, kind: FaultKind) -> Injection {
    let trigger = if n.unit() < 0.4 {
        Trigger::At {
            t_s: n.uniform(0.0, 110.0),
        }
    } else {
        Trigger::InState {
            state: TRIGGER_STATES
                .get(pick(n, TRIGGER_STATES.len()))
                .copied()
                .unwrap_or(State::Idle),
            not_before_s: n.uniform(0.0, 90.0),
            after_ms: n.uniform(0.0, 800.0),
        }
    };
    let sign = if n.unit() < 0.5 { -1.0 } else { 1.0 };
    let channel = pick(n, 6);
    let selector = n.next_u64();
    let dir = n.direction();
    let log_uniform = |n: &mut Noise, lo: f64, hi: f64| (n.uniform(lo.ln(), hi.ln())).exp();
    let (magnitude, duration_s, displacement) = match kind {
        FaultKind::StringSlack => (
            n.uniform(3.0, 15.0),
            log_uniform(n, 0.004, 2.0),
            Vector3::zeros(),
        ),
        FaultKind::StringSnag => (
            n.uniform(1.0, 10.0),
            log_uniform(n, 0.004, 2.0),
            Vector3::zeros(),
        ),
        FaultKind::StringNan => (0.0, log_uniform(n, 0.002, 0.2), Vector3::zeros()),
        FaultKind::StringOutOfRange => (
            sign * n.uniform(25.0, 60.0),
            log_uniform(n, 0.002, 0.5),
            Vector3::zeros(),
        ),
        FaultKind::StringGlitch => (sign * n.uniform(0.3, 3.0), DT, Vector3::zeros()),
        FaultKind::WrenchStale => (0.0, log_uniform(n, 0.002, 0.3), Vector3::zeros()),
        FaultKind::WrenchSaturated | FaultKind::WrenchFaultBit => {
            (0.0, log_uniform(n, 0.002, 0.1), Vector3::zeros())
        }
        FaultKind::WrenchAbsurd => (
            sign * log_uniform(n, 1e3, 1e6),
            log_uniform(n, 0.002, 0.05),
            Vector3::zeros(),
        ),
        FaultKind::JointsFrozen => (0.0, log_uniform(n, 0.002, 0.5), Vector3::zeros()),
        FaultKind::RobotError => (0.0, log_uniform(n, 0.002, 0.2), Vector3::zeros()),
        FaultKind::LinkLost => (0.0, log_uniform(n, 0.01, 1.0), Vector3::zeros()),
        FaultKind::JointSeize => (0.0, f64::INFINITY, Vector3::zeros()),
        FaultKind::PatientJerk => {
            let v = n.uniform(3.0, 15.0);
            let d = n.uniform(2.0, 5.0);
            (v, core::f64::consts::PI * d / (2.0 * v), dir * d)
        }
        FaultKind::TorqueSpike => (
            n.uniform(4.0, 25.0),
            log_uniform(n, 0.004, 0.1),
            Vector3::zeros(),
        ),
        FaultKind::ClockJump => {
            let ms = if sign > 0.0 {
                n.uniform(10.0, 2000.0)
            } else {
                -n.uniform(2.0, 100.0)
            };
            (ms, f64::INFINITY, Vector3::zeros())
        }
        FaultKind::Overrun => {
            let gap = n.uniform(3.0, 20.0).floor();
            let late = 1 + pick(n, 3);
            return Injection {
                kind,
                trigger,
                magnitude: gap,
                duration_s: (gap + 1.0) * late as f64 * DT,
                channel: late,
                displacement_mm: [0.0; 3],
                selector,
            };
        }
        FaultKind::IllegalEvent => (0.0, DT, Vector3::zeros()),
        FaultKind::TrackingError => {
            // Lateral (x–y of {P0}) drift of 2–4 mm at 2.0–2.4 mm/s peak, arm at 0–50 %.
            let lateral = Vector3::new(dir.x, dir.y, 0.0);
            let lateral = if lateral.norm() > 1e-6 {
                lateral / lateral.norm()
            } else {
                Vector3::x()
            };
            let d = n.uniform(2.0, 4.0);
            let v = n.uniform(2.0, 2.4);
            (
                n.uniform(0.0, 0.5),
                core::f64::consts::PI * d / (2.0 * v),
                lateral * d,
            )
        }
    };
    Injection {
        kind,
        trigger,
        magnitude,
        duration_s,
        channel,
        displacement_mm: [displacement.x, displacement.y, displacement.z],
        selector,
    }
}

/// An event that is illegal in `state` (the workflow's state table), chosen by `selector`, or
/// `None` in Halted (every event but Reset is ignored there, and the campaign never resets).
pub fn illegal_event(state: State, selector: u64) -> Option<Event> {
    const AUTOMATED: [Event; 5] = [
        Event::PtmConnected,
        Event::Register,
        Event::Start,
        Event::Reset,
        Event::FileExchange { resume: true },
    ];
    const IDLE: [Event; 2] = [Event::FlushRequest, Event::Reset];
    const TROUBLESHOOTING: [Event; 4] = [
        Event::Register,
        Event::Start,
        Event::FlushRequest,
        Event::FileExchange { resume: false },
    ];
    let choose = |events: &[Event]| {
        let i = (selector % events.len().max(1) as u64) as usize;
        events.get(i).copied()
    };
    match state {
        State::Idle => choose(&IDLE),
        State::Insertion | State::CleaningShaping | State::Reverse => choose(&AUTOMATED),
        // FlushRequest is ignored in Disengage too, but keep the common set.
        State::Disengage => choose(&AUTOMATED),
        State::Troubleshooting => choose(&TROUBLESHOOTING),
        State::Halted => None,
    }
}

/// One planned injection and its run-time state.
#[derive(Clone, Debug)]
struct Slot {
    injection: Injection,
    /// The tick it fired on.
    fired: Option<u64>,
    frozen_wrench: Option<WrenchSample<f64>>,
    frozen_joints: Option<Sample<[f64; 6]>>,
    event_sent: bool,
}

/// The run-time side of a plan: fires the triggers and applies the active injections at the
/// tick's boundaries (module docs).
#[derive(Clone, Debug, Default)]
pub struct Injector {
    slots: Vec<Slot>,
    /// Clock offset of the controller, µs (clock jumps).
    clock_offset_us: i64,
}

impl Injector {
    /// An injector for `injections` (none fired yet).
    ///
    /// ```
    /// use endoctl::host::sim::inject::{FaultKind, Injection, Injector};
    /// let i = Injector::new(vec![Injection::at(FaultKind::RobotError, 1.0, 0.0, 0.01)]);
    /// assert!(i.fired().is_empty());
    /// ```
    pub fn new(injections: Vec<Injection>) -> Self {
        Self {
            slots: injections
                .into_iter()
                .map(|injection| Slot {
                    injection,
                    fired: None,
                    frozen_wrench: None,
                    frozen_joints: None,
                    event_sent: false,
                })
                .collect(),
            clock_offset_us: 0,
        }
    }

    /// Whether there is nothing to inject (then the injector changes nothing).
    pub fn is_empty(&self) -> bool {
        self.slots.is_empty()
    }

    /// Fires the triggers due at tick `tick` (time `t_s`), with the workflow in `state` since
    /// `entered_s`; returns the injections that fired now.
    pub fn fire(&mut self, tick: u64, t_s: f64, state: State, entered_s: f64) -> Vec<Fired> {
        let mut out = Vec::new();
        for s in self.slots.iter_mut().filter(|s| s.fired.is_none()) {
            let due = match s.injection.trigger {
                Trigger::At { t_s: at } => t_s >= at,
                Trigger::InState {
                    state: want,
                    not_before_s,
                    after_ms,
                } => {
                    want == state
                        && entered_s >= not_before_s
                        && (t_s - entered_s) * 1e3 >= after_ms
                }
            };
            if due {
                s.fired = Some(tick);
                if s.injection.kind == FaultKind::ClockJump {
                    self.clock_offset_us = self
                        .clock_offset_us
                        .saturating_add((s.injection.magnitude * 1e3).round() as i64);
                }
                out.push(Fired {
                    injection: s.injection,
                    tick,
                    t_s,
                    state,
                });
            }
        }
        out
    }

    /// The injections that fired so far.
    pub fn fired(&self) -> Vec<Injection> {
        self.slots
            .iter()
            .filter(|s| s.fired.is_some())
            .map(|s| s.injection)
            .collect()
    }

    /// The kinds active at tick `tick`.
    pub fn active(&self, tick: u64) -> KindSet {
        let mut set = KindSet::default();
        for s in &self.slots {
            if Self::is_active(s, tick) {
                set.insert(s.injection.kind);
            }
        }
        set
    }

    fn is_active(s: &Slot, tick: u64) -> bool {
        match s.fired {
            Some(at) if tick >= at => {
                let ticks = s.injection.duration_s / DT;
                // At least the tick it fired on.
                ((tick - at) as f64) < ticks.max(1.0)
            }
            _ => false,
        }
    }

    fn active_slots(&mut self, tick: u64) -> impl Iterator<Item = &mut Slot> {
        self.slots
            .iter_mut()
            .filter(move |s| Self::is_active(s, tick))
    }

    /// The controller's clock at tick `tick` whose true time is `true_us`, µs.
    pub fn clock_us(&self, true_us: u64) -> u64 {
        let t = i128::from(true_us) + i128::from(self.clock_offset_us);
        u64::try_from(t.max(0)).unwrap_or(u64::MAX)
    }

    /// The string readings (mm) after the sensor read.
    pub fn strings(&mut self, tick: u64, lengths: &mut [f64; 6]) {
        for s in self.active_slots(tick) {
            let i = &s.injection;
            let Some(l) = lengths.get_mut(i.channel % 6) else {
                continue;
            };
            match i.kind {
                FaultKind::StringSlack => *l -= i.magnitude,
                FaultKind::StringSnag => *l += i.magnitude,
                FaultKind::StringNan => *l = f64::NAN,
                FaultKind::StringOutOfRange | FaultKind::StringGlitch => *l += i.magnitude,
                _ => {}
            }
        }
    }

    /// The F/T sample the controller gets.
    pub fn wrench(&mut self, tick: u64, sample: &mut WrenchSample<f64>) {
        for s in self.active_slots(tick) {
            let i = s.injection;
            match i.kind {
                FaultKind::WrenchStale => {
                    *sample = *s.frozen_wrench.get_or_insert(*sample);
                }
                FaultKind::WrenchSaturated => sample.saturated = true,
                FaultKind::WrenchFaultBit => sample.fault = true,
                FaultKind::WrenchAbsurd => {
                    if let Some(f) = sample.raw.force.get_mut(i.channel % 3) {
                        *f = i.magnitude;
                    }
                }
                _ => {}
            }
        }
    }

    /// The joint sample the controller gets (`None`: no sample).
    pub fn joints(
        &mut self,
        tick: u64,
        sample: Option<Sample<[f64; 6]>>,
    ) -> Option<Sample<[f64; 6]>> {
        let mut out = sample;
        for s in self.active_slots(tick) {
            match s.injection.kind {
                FaultKind::JointsFrozen => {
                    if let Some(x) = sample {
                        out = Some(*s.frozen_joints.get_or_insert(x));
                    }
                }
                FaultKind::LinkLost => out = None,
                _ => {}
            }
        }
        out
    }

    /// `Inputs::robot_fault`.
    pub fn robot_fault(&self, tick: u64) -> bool {
        let a = self.active(tick);
        a.contains(FaultKind::RobotError) || a.contains(FaultKind::LinkLost)
    }

    /// The operator event of the tick: an injected illegal event replaces none (when the
    /// dentist sends one, the injection waits for the next tick).
    pub fn event(&mut self, tick: u64, state: State, scripted: Option<Event>) -> Option<Event> {
        if scripted.is_some() {
            return scripted;
        }
        for s in self.slots.iter_mut() {
            if s.injection.kind == FaultKind::IllegalEvent
                && !s.event_sent
                && s.fired.is_some_and(|at| tick >= at)
            {
                s.event_sent = true;
                return illegal_event(state, s.injection.selector);
            }
        }
        None
    }

    /// Whether the controller is skipped this tick (an overrun: the loop is late).
    pub fn skip_controller(&self, tick: u64) -> bool {
        self.slots
            .iter()
            .any(|s| match (s.injection.kind, s.fired) {
                (FaultKind::Overrun, Some(at)) if tick >= at => {
                    let period = s.injection.magnitude.max(1.0) as u64 + 1;
                    let k = tick - at;
                    // `gap` skipped ticks, then one late tick, `channel` times.
                    k < period * s.injection.channel as u64 && k % period != period - 1
                }
                _ => false,
            })
    }

    /// Whether the arm receives this tick's command (not while the link is lost).
    pub fn link_up(&self, tick: u64) -> bool {
        !self.active(tick).contains(FaultKind::LinkLost)
    }

    /// The fraction of each command the arm executes (1 unless a tracking-error injection is
    /// active).
    pub fn arm_gain(&self, tick: u64) -> f64 {
        let mut g = 1.0;
        for s in &self.slots {
            if s.injection.kind == FaultKind::TrackingError && Self::is_active(s, tick) {
                g *= s.injection.magnitude.clamp(0.0, 1.0);
            }
        }
        g
    }

    /// The joint that seized at this tick, if one fires now.
    pub fn seize(&self, tick: u64) -> Option<usize> {
        self.slots.iter().find_map(|s| {
            (s.injection.kind == FaultKind::JointSeize && s.fired == Some(tick))
                .then_some(s.injection.channel % 6)
        })
    }

    /// The patient movements that fire at this tick (jerks and lateral drifts), from `t_s`.
    pub fn jerks(&self, tick: u64, t_s: f64) -> Vec<Jerk> {
        self.slots
            .iter()
            .filter(|s| {
                matches!(
                    s.injection.kind,
                    FaultKind::PatientJerk | FaultKind::TrackingError
                ) && s.fired == Some(tick)
            })
            .map(|s| Jerk {
                at_s: t_s,
                duration_s: s.injection.duration_s.max(DT),
                displacement_mm: Vector3::from(s.injection.displacement_mm),
            })
            .collect()
    }

    /// The extra true contact torque τ_z at this tick, N·mm, in the direction of `torque_z`.
    pub fn torque_spike(&self, tick: u64, torque_z: f64) -> f64 {
        let sign = if torque_z < 0.0 { -1.0 } else { 1.0 };
        self.slots
            .iter()
            .filter(|s| s.injection.kind == FaultKind::TorqueSpike && Self::is_active(s, tick))
            .map(|s| sign * s.injection.magnitude)
            .sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plans_are_deterministic_and_about_a_tenth_are_empty() {
        assert_eq!(plan(3, 11), plan(3, 11));
        let empty = (0..2000).filter(|r| plan(1, *r).is_empty()).count();
        assert!((150..250).contains(&empty), "{empty}");
        let mut seen = KindSet::default();
        for r in 0..2000 {
            for i in plan(1, r) {
                seen.insert(i.kind);
                assert!(i.duration_s > 0.0 && !i.magnitude.is_nan(), "{i:?}");
            }
        }
        assert_eq!(seen.iter().count(), KINDS.len());
    }

    #[test]
    fn overrun_skips_gap_ticks_then_runs_one_late_tick() {
        let mut i = Injection::at(FaultKind::Overrun, 0.0, 3.0, 8.0 * DT);
        i.channel = 2;
        let mut inj = Injector::new(vec![i]);
        inj.fire(10, 0.02, State::Idle, 0.0);
        let skipped: Vec<bool> = (10..20).map(|t| inj.skip_controller(t)).collect();
        assert_eq!(
            skipped,
            [
                true, true, true, false, true, true, true, false, false, false
            ]
        );
    }

    #[test]
    fn every_state_but_halted_has_an_illegal_event() {
        for s in TRIGGER_STATES {
            for sel in 0..8 {
                assert!(illegal_event(s, sel).is_some());
            }
        }
        assert_eq!(illegal_event(State::Halted, 0), None);
    }
}
