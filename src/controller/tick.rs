//! [`Controller`] and its tick: `step` is a pipeline of five named phases — clock → sense →
//! estimate → decide → act — each a method with explicit inputs and outputs, and a short
//! report that assembles the [`Tick`]. The workflow is stepped exactly once per tick (decide);
//! a control block that fails afterwards (act) reaches it through
//! [`Workflow::fault`], the same choke point. The module docs of [`controller`](super) give
//! the order and the responses; docs/faults.md the fault table.

use nalgebra::{Isometry3, Vector3, Vector6};

use super::approach::ApproachLimiter;
use super::config::{ControllerConfig, Frames};
use super::envelope::Envelope;
use super::error::ConfigError;
use super::fault::{Fault, Faults};
use super::following::FollowingMonitor;
use super::hold::{HoldCause, HoldTimer};
use super::io::{Inputs, Telemetry, Tick, WrenchSample};
use super::speed::SpeedEstimator;
use crate::control::{FeedForward, Hybrid, HybridInput, Variant, relative_pose};
use crate::deflection::Deflection;
use crate::ft::{GravityModel, Wrench};
use crate::meca500::{Chain, DOF, KinematicsError, TwistMapper};
use crate::num::{Real, lit};
use crate::ptm::{Geometry, PtmError, Tracker};
use crate::time::{Duration, Instant};
use crate::workflow::{Event, Handpiece, Mode, Observation, Output, Reason, State, Workflow};

/// The control tick (module docs).
///
/// ```
/// use endoctl::ft::{GravityModel, Wrench};
/// use endoctl::nalgebra::{Isometry3, Vector3};
/// use endoctl::ptm::Geometry;
/// use endoctl::workflow::State;
/// use endoctl::{Controller, ControllerConfig, Frames, Inputs, Instant, Sample, WrenchSample};
/// let frames = Frames {
///     base_in_flange: Isometry3::translation(0.0, 20.0, 10.0),
///     file_in_flange: Isometry3::translation(0.0, 0.0, 60.0),
///     sensor_in_file: Isometry3::translation(0.0, 0.0, -30.0),
/// };
/// let gravity = GravityModel::new(0.0, Vector3::zeros(), Vector3::zeros(), Vector3::zeros())?;
/// let geometry = Geometry::<f64>::posterior();
/// let mut c = Controller::new(ControllerConfig::new(20.0, frames, geometry, gravity)).unwrap();
/// let at = Instant::from_micros(2_000);
/// let inputs = Inputs {
///     strings: Some(Sample { value: geometry.string_lengths(&geometry.nominal_pose()), at }),
///     wrench: Some(WrenchSample { raw: Wrench::zero(), at, saturated: false, fault: false }),
///     joints: Some(Sample { value: [0.0, 0.3, -0.4, 0.2, 0.8, 0.1], at }),
///     robot_fault: false,
///     event: None,
///     estop: true,
/// };
/// let tick = c.step(at, &inputs);
/// assert_eq!(tick.state, State::Halted);
/// assert!(tick.joint_velocities_rad_s.iter().all(|x| *x == 0.0) && !tick.handpiece.enabled);
/// # Ok::<(), endoctl::ft::GravityError>(())
/// ```
#[derive(Clone, Debug)]
pub struct Controller<T: Real> {
    config: ControllerConfig<T>,
    tracker: Tracker<T>,
    /// The configured variant, driving the automated states.
    hybrid: Hybrid<T>,
    /// Admittance only with zero desired wrench: the HRC mode of Idle and Troubleshooting.
    hrc: Hybrid<T>,
    workflow: Workflow<T>,
    mapper: TwistMapper<T>,
    /// The arm's chain at this tick's measured joints, written in place by the robot sensing
    /// (valid when this tick's `Robot::chain` says so).
    chain: Chain<T>,
    /// ᶠT_S.
    file_in_sensor: Isometry3<T>,
    /// ᴮT_F and its inverse (depth, alignment, tilt).
    file_in_base: Isometry3<T>,
    base_in_file: Isometry3<T>,
    /// `overrun_factor` × period.
    overrun_limit: Duration,
    /// The time of the last tick with a valid clock.
    last_good: Option<Instant>,
    /// Timing faults in a row (F9).
    timing_faults: u32,
    hold: HoldTimer,
    /// The previous tick was a Hold.
    held: bool,
    /// PTM rejections in a row during the automated procedure.
    ptm_rejects: u32,
    /// The last observation; its fields keep their last valid values.
    last_obs: Observation<T>,
    /// The last valid compensated wrench in {F}.
    last_wrench: Wrench<T>,
    /// The last valid tilt of the file axis, rad.
    tilt: T,
    /// Patient speed from the anchor's position in {G} (F8).
    speed: SpeedEstimator<T>,
    /// Variant (d): the patient-velocity feed-forward from the same anchor pose in {G}.
    feedforward: FeedForward<T>,
    /// This tick's M = ᶠT_B p_s p_d⁻¹ ᴮT_F (depth and alignment; the hybrid's pose error), `None`
    /// without a pose and a registration this tick.
    relative: Option<Isometry3<T>>,
    /// This tick's feed-forward twist in {F} ((d) only; `None`: no feed-forward this tick).
    feedforward_twist: Option<Vector6<T>>,
    /// F11: the integral of the commands against the measured joints.
    following: FollowingMonitor<T>,
    /// The last command sent and when (F11).
    last_command: Option<(Instant, [T; DOF])>,
    /// F12: the insertion speed cap near the target depths.
    approach: ApproachLimiter<T>,
    /// The deepest depth reached before the last Reverse (mm), a target of the approach limiter
    /// until the file is back there; `None` outside the automated states.
    reentry_depth_mm: Option<T>,
    /// Whether the last [`Controller::init`] succeeded (false after [`Controller::uninit`]).
    initialized: bool,
}

/// Faults noted so far in a tick, the controller's own fault event, and why the tick holds.
#[derive(Clone, Copy, Default)]
struct Findings {
    faults: Faults,
    /// The fault event sent to the workflow; a later [`raise`](Self::raise) replaces an earlier
    /// one, [`raise_if_none`](Self::raise_if_none) never does.
    event: Option<Event>,
    cause: HoldCause,
}

impl Findings {
    fn note(&mut self, fault: Fault) {
        self.faults.insert(fault);
    }

    fn raise(&mut self, fault: Fault, event: Event) {
        self.faults.insert(fault);
        self.event = Some(event);
    }

    fn raise_if_none(&mut self, event: Event) {
        if self.event.is_none() {
            self.event = Some(event);
        }
    }
}

/// The robot's side of the tick (sense phase).
struct Robot<T: Real> {
    /// The controller's `chain` holds the arm's chain at this tick's measured joints (flange
    /// pose and Jacobian factors).
    chain: bool,
    /// ᴳT_R at the measured joints.
    flange: Option<Isometry3<T>>,
}

/// What the act phase produced.
struct Act<T: Real> {
    qd: [T; DOF],
    out: Output<T>,
    deflection: Option<Deflection<T>>,
    hold: bool,
}

/// Finite and not subnormal (F2).
fn usable<T: Real>(xs: &[T]) -> bool {
    if core::mem::size_of::<T>() == core::mem::size_of::<f32>() {
        // T is f32 (the conversion is the identity): the bits of |x| are 0 (±0) or in the normal
        // range [0x0080_0000, 0x7f80_0000) — integer operations without a branch a component,
        // where the comparisons below are three compares and branches on the Cortex-M4F.
        let mut ok = true;
        for x in xs {
            let f: f32 = x.to_subset_unchecked();
            let b = f.to_bits() & 0x7fff_ffff;
            ok &= (b == 0) | (b.wrapping_sub(0x0080_0000) < 0x7f00_0000);
        }
        return ok;
    }
    // The smallest normal number of T (f32 or f64).
    let min_normal: T = if T::default_epsilon() > lit(1e-10) {
        lit(f64::from(f32::MIN_POSITIVE))
    } else {
        lit(f64::MIN_POSITIVE)
    };
    xs.iter()
        .all(|x| x.is_finite() && (*x == T::zero() || x.abs() >= min_normal))
}

/// Some component finite and of magnitude above `limit` (F6 plausibility).
fn implausible<T: Real>(xs: &[T], limit: T) -> bool {
    // A slice, not nalgebra's strided matrix iterator: the loop unrolls (3 components).
    xs.iter().any(|x| x.is_finite() && x.abs() > limit)
}

/// A sample is fresh when it is not from the future and not older than `max_age`.
fn fresh(at: Instant, now: Instant, max_age: Duration) -> bool {
    now.checked_duration_since(at)
        .is_some_and(|age| age <= max_age)
}

impl<T: Real> Controller<T> {
    /// Validates the whole configuration (F14) and builds every block: [`Controller::uninit`]
    /// followed by [`Controller::init`], returned by value (about 9.8 KB in f32, 14 KB in f64:
    /// on a microcontroller, build it in place with those two instead).
    ///
    /// ```
    /// use endoctl::{Controller, ControllerConfig, preset};
    /// let config = ControllerConfig::<f64>::new(
    ///     preset::WORKING_LENGTH_MM,
    ///     preset::frames(),
    ///     endoctl::ptm::Geometry::posterior(),
    ///     preset::gravity(),
    /// );
    /// let c = Controller::new(config)?;
    /// assert_eq!(c.state(), endoctl::State::Idle);
    /// # Ok::<(), endoctl::ConfigError>(())
    /// ```
    pub fn new(config: ControllerConfig<T>) -> Result<Self, ConfigError> {
        let mut c = Self::uninit();
        c.init(&config)?;
        Ok(c)
    }

    /// A controller that is not initialised yet, as a constant: it can be the initialiser of a
    /// `static` (the firmware's way to keep the controller off the stack, with no `unsafe` in
    /// the library), then [`Controller::init`] or [`Controller::init_from_parts`] configures it
    /// in place. Until one of them succeeds, [`Controller::step`] commands nothing: zero joint
    /// velocity, the handpiece off, the state Idle, fault F14 (the configuration is refused
    /// until it is given), and [`Controller::try_step`] returns
    /// [`ConfigError::NotInitialized`]. It never panics.
    ///
    /// ```
    /// use endoctl::{Controller, ConfigError, Fault, Instant, State, preset};
    /// // A constant: the initialiser of a `static` (which a firmware takes once, mutably).
    /// static SLOT: Controller<f32> = Controller::uninit();
    /// assert!(!SLOT.is_initialized());
    /// let mut c = Controller::<f32>::uninit();
    /// let at = Instant::from_micros(2_000);
    /// let tick = c.step(at, &preset::inputs_at(at));
    /// assert_eq!((tick.state, tick.faults.contains(Fault::F14)), (State::Idle, true));
    /// assert!(tick.joint_velocities_rad_s.iter().all(|x| *x == 0.0) && !tick.handpiece.enabled);
    /// assert_eq!(c.try_step(at, &preset::inputs_at(at)), Err(ConfigError::NotInitialized));
    /// ```
    pub const fn uninit() -> Self {
        let mut last_obs = Observation::new(T::ZERO, T::ZERO, T::ZERO);
        last_obs.tracking_valid = false;
        Self {
            config: ControllerConfig::blank(),
            tracker: Tracker::blank(),
            hybrid: Hybrid::blank(),
            hrc: Hybrid::blank(),
            workflow: Workflow::blank(),
            mapper: TwistMapper::blank(),
            chain: Chain::blank(),
            file_in_sensor: crate::num::identity_isometry(),
            file_in_base: crate::num::identity_isometry(),
            base_in_file: crate::num::identity_isometry(),
            overrun_limit: Duration::ZERO,
            last_good: None,
            timing_faults: 0,
            hold: HoldTimer::new(),
            held: false,
            ptm_rejects: 0,
            last_obs,
            last_wrench: Wrench::zero(),
            tilt: T::ZERO,
            speed: SpeedEstimator::blank(),
            feedforward: FeedForward::blank(),
            relative: None,
            feedforward_twist: None,
            following: FollowingMonitor::blank(),
            last_command: None,
            approach: ApproachLimiter::blank(),
            reentry_depth_mm: None,
            initialized: false,
        }
    }

    /// Validates `config` (F14) and (re)builds every block in place, as [`Controller::new`] does:
    /// the configuration is copied into the controller and each block is built and stored one
    /// at a time, so the stack never holds a whole controller. Every run-time state restarts
    /// (the workflow in Idle, nothing registered). On error the controller is left not
    /// initialised (it commands nothing, see [`Controller::uninit`]) until an `init` succeeds.
    ///
    /// ```
    /// use endoctl::{Controller, ConfigError, State, preset};
    /// let mut c = Controller::<f64>::uninit();
    /// let mut config = preset::config();
    /// config.overrun_factor = 1;
    /// assert!(c.init(&config).is_err() && !c.is_initialized());
    /// config.overrun_factor = 3;
    /// c.init(&config)?;
    /// assert!(c.is_initialized() && c.state() == State::Idle);
    /// # Ok::<(), ConfigError>(())
    /// ```
    pub fn init(&mut self, config: &ControllerConfig<T>) -> Result<(), ConfigError> {
        self.initialized = false;
        self.config = *config;
        self.build()
    }

    /// [`Controller::init`] with the configuration of [`ControllerConfig::new`] made from its
    /// four parts, written into the controller's own configuration field by field
    /// ([`ControllerConfig::set_defaults`]): no configuration is built on the caller's stack.
    /// `adjust` may then change any field before the validation (pass `|_| {}` for the
    /// defaults).
    ///
    /// ```
    /// use endoctl::{Controller, ConfigError, preset};
    /// let mut c = Controller::<f32>::uninit();
    /// c.init_from_parts(
    ///     preset::WORKING_LENGTH_MM as f32,
    ///     &preset::frames(),
    ///     &endoctl::ptm::Geometry::posterior(),
    ///     &preset::gravity(),
    ///     |config| config.ptm_reject_limit = 2,
    /// )?;
    /// assert_eq!(c.config().ptm_reject_limit, 2);
    /// # Ok::<(), ConfigError>(())
    /// ```
    pub fn init_from_parts(
        &mut self,
        working_length_mm: T,
        frames: &Frames<T>,
        geometry: &Geometry<T>,
        gravity: &GravityModel<T>,
        adjust: impl FnOnce(&mut ControllerConfig<T>),
    ) -> Result<(), ConfigError> {
        self.initialized = false;
        self.config
            .set_defaults(working_length_mm, frames, geometry, gravity);
        adjust(&mut self.config);
        self.build()
    }

    #[inline(never)]
    fn build_hybrids(&mut self) -> Result<(), ConfigError> {
        let mut hybrid_params = self.config.hybrid;
        hybrid_params.file_in_base = self.config.frames.file_in_base();
        self.hybrid = Hybrid::new(hybrid_params).map_err(ConfigError::Control)?;
        hybrid_params.variant = Variant::AdmittanceOnly;
        self.hrc = Hybrid::new(hybrid_params).map_err(ConfigError::Control)?;
        Ok(())
    }

    #[inline(never)]
    fn build_mapper_and_workflow(&mut self) -> Result<(), ConfigError> {
        let mut mapper_config = self.config.mapper;
        mapper_config.flange_to_file = self.config.frames.file_in_flange;
        self.mapper = TwistMapper::new(&mapper_config).map_err(ConfigError::Kinematics)?;
        self.workflow = Workflow::new(self.config.workflow).map_err(ConfigError::Workflow)?;
        Ok(())
    }

    #[inline(never)]
    fn build_tracker(&mut self) -> Result<(), ConfigError> {
        let config = &self.config;
        self.tracker = Tracker::new(
            config.geometry,
            config.tracker,
            config.geometry.nominal_pose(),
        )
        .map_err(ConfigError::Ptm)?;
        Ok(())
    }

    /// Whether the last [`Controller::init`] (or [`Controller::new`]) succeeded.
    pub fn is_initialized(&self) -> bool {
        self.initialized
    }

    /// Validates `self.config` and builds every block from it, one field at a time; sets
    /// `initialized` only when all succeeded.
    fn build(&mut self) -> Result<(), ConfigError> {
        self.initialized = false;
        self.config.validate()?;
        // One block per out-of-line call: each one's temporaries (a `Result` of the block and
        // its parts) leave the stack before the next is built (the firmware's start-up stack).
        self.build_hybrids()?;
        self.build_mapper_and_workflow()?;
        self.build_tracker()?;
        let config = &self.config;
        self.overrun_limit = config
            .period
            .checked_mul(u64::from(config.overrun_factor))
            .ok_or(ConfigError::Invalid {
                field: "overrun_factor",
            })?;
        self.speed.configure(
            SpeedEstimator::<T>::samples_for(config.speed_window, config.period),
            config.speed_filter_alpha,
        )?;
        self.feedforward
            .configure(
                &config.hybrid.feedforward,
                lit(f64::from(config.hybrid.tick_hz)),
            )
            .map_err(ConfigError::Control)?;
        self.following = FollowingMonitor::new(config.following)?;
        self.approach = ApproachLimiter::new(config.approach)?;
        self.file_in_sensor = config.frames.sensor_in_file;
        self.file_in_base = config.frames.file_in_base();
        self.base_in_file = self.file_in_base.inverse();
        self.last_good = None;
        self.timing_faults = 0;
        self.hold = HoldTimer::new();
        self.held = false;
        self.ptm_rejects = 0;
        let mut last_obs = Observation::new(T::zero(), T::zero(), T::zero());
        last_obs.tracking_valid = false;
        self.last_obs = last_obs;
        self.last_wrench = Wrench::zero();
        self.tilt = T::zero();
        self.feedforward_twist = None;
        self.last_command = None;
        self.reentry_depth_mm = None;
        self.initialized = true;
        Ok(())
    }

    /// The configuration.
    pub fn config(&self) -> &ControllerConfig<T> {
        &self.config
    }

    /// The workflow (state, audit ring).
    pub fn workflow(&self) -> &Workflow<T> {
        &self.workflow
    }

    /// The PTM tracker (registration, last estimate).
    pub fn tracker(&self) -> &Tracker<T> {
        &self.tracker
    }

    /// The workflow state.
    pub fn state(&self) -> State {
        self.workflow.state()
    }

    /// The depth −e_z and alignment error √(e_x² + e_y²) (mm) of a PTM pose `p_s` against the
    /// registered `p_d` (module docs).
    pub fn depth_and_alignment(&self, p_s: &Isometry3<T>, p_d: &Isometry3<T>) -> (T, T) {
        let (depth, align, _) = self.depth_alignment_tilt(p_s, p_d);
        (depth, align)
    }

    /// Depth (mm), alignment error (mm) and tilt of the file axis (rad) of `p_s` against `p_d`
    /// (module docs; the tilt as [`Envelope::tilt_rad`]).
    pub fn depth_alignment_tilt(&self, p_s: &Isometry3<T>, p_d: &Isometry3<T>) -> (T, T, T) {
        self.depth_alignment_tilt_of(&relative_pose(
            &self.base_in_file,
            p_s,
            p_d,
            &self.file_in_base,
        ))
    }

    /// Depth, alignment and tilt of M = ᶠT_B p_s p_d⁻¹ ᴮT_F (its translation is the hybrid's
    /// position error).
    fn depth_alignment_tilt_of(&self, m: &Isometry3<T>) -> (T, T, T) {
        let t = m.translation.vector;
        (
            -t.z,
            crate::fastmath::sqrt(t.x * t.x + t.y * t.y),
            Envelope::tilt_rad(&m.rotation),
        )
    }

    /// One control tick (module docs). Infallible, bounded, allocation-free: the command is
    /// finite and within the joint-speed limits, and exactly zero whenever the robot may not
    /// move.
    ///
    /// `now` is the controller's clock; every sample's `at` is on the same clock.
    ///
    /// ```
    /// use endoctl::{Controller, Event, Inputs, Instant, State, preset};
    /// let mut c = Controller::<f64>::new(preset::config())?;
    /// let at = Instant::from_micros(2_000);
    /// let inputs = Inputs { event: Some(Event::PtmConnected), ..preset::inputs_at(at) };
    /// let tick = c.step(at, &inputs);
    /// assert_eq!((tick.state, tick.faults.is_empty()), (State::Idle, true));
    /// # Ok::<(), endoctl::ConfigError>(())
    /// ```
    pub fn step(&mut self, now: Instant, inputs: &Inputs<T>) -> Tick<T> {
        if !self.initialized {
            return self.not_initialized();
        }
        let before = self.workflow.state();
        let mut found = Findings::default();

        // 1. Clock (F9): the time this tick works with.
        let now = self.clock(now, &mut found);

        // 2. Sense: each input checked for age and finiteness, then conditioned (F1–F6, F10–F12).
        let robot = self.sense_robot(now, inputs, before, &mut found);
        let wrench = self.sense_wrench(now, inputs.wrench, robot.flange.as_ref(), &mut found);
        let (pose, event) = self.sense_ptm(now, inputs, before, &mut found);

        // 3. Estimate: this tick's observation (depth, alignment, tilt, patient speed; S1).
        let obs = self.estimate(
            now,
            pose.as_ref(),
            wrench.as_ref(),
            &robot,
            before,
            &mut found,
        );

        // 4. Decide: the Hold, the event priority, the one workflow step.
        let out = self.decide(now, inputs.estop, event, &obs, before, &mut found);

        // 5. Act: the hybrid controller, Eq. 1, the final check of the command.
        let act = self.act(
            now,
            out,
            &robot,
            wrench.as_ref(),
            pose.as_ref(),
            obs.depth_mm,
            &mut found,
        );

        // Report: the command, the faults (with the workflow's latched one) and telemetry.
        self.report(&obs, pose, &act, found.faults)
    }

    /// [`Controller::step`] that says whether it ran: [`ConfigError::NotInitialized`] (and no
    /// change of state) before a successful [`Controller::init`].
    ///
    /// ```
    /// use endoctl::{Controller, Instant, preset};
    /// let mut c = Controller::<f64>::new(preset::config())?;
    /// let at = Instant::from_micros(2_000);
    /// assert!(c.try_step(at, &preset::inputs_at(at)).is_ok());
    /// # Ok::<(), endoctl::ConfigError>(())
    /// ```
    pub fn try_step(&mut self, now: Instant, inputs: &Inputs<T>) -> Result<Tick<T>, ConfigError> {
        if self.initialized {
            Ok(self.step(now, inputs))
        } else {
            Err(ConfigError::NotInitialized)
        }
    }

    /// The tick of a controller that is not initialised: nothing moves, the handpiece is off,
    /// F14 (module docs of [`Controller::uninit`]).
    fn not_initialized(&self) -> Tick<T> {
        let mut faults = Faults::default();
        faults.insert(Fault::F14);
        Tick {
            joint_velocities_rad_s: [T::zero(); DOF],
            handpiece: Handpiece::off(),
            state: self.workflow.state(),
            faults,
            telemetry: Telemetry {
                pose: None,
                alignment_error_mm: T::zero(),
                depth_mm: T::zero(),
                tilt_rad: T::zero(),
                patient_speed_mm_s: T::zero(),
                force_setpoint: Wrench::zero(),
                wrench: Wrench::zero(),
                deflection: None,
                hold: true,
            },
        }
    }

    /// The tick's result: the detected faults plus the workflow's latched fault
    /// ([`Fault::of_reason`]) and the working-length answer (F12); the handpiece off unless
    /// motion is allowed; telemetry from this tick's observation.
    fn report(
        &self,
        obs: &Observation<T>,
        pose: Option<Isometry3<T>>,
        act: &Act<T>,
        mut faults: Faults,
    ) -> Tick<T> {
        if let Some(fault) = act.out.fault.and_then(Fault::of_reason) {
            faults.insert(fault);
        }
        if act.out.at_working_length {
            faults.insert(Fault::F12);
        }
        Tick {
            joint_velocities_rad_s: act.qd,
            handpiece: if act.out.allow_motion {
                act.out.handpiece
            } else {
                Handpiece::off()
            },
            state: act.out.state,
            faults,
            telemetry: Telemetry {
                pose,
                alignment_error_mm: obs.tracking_error_mm,
                depth_mm: obs.depth_mm,
                tilt_rad: self.tilt,
                patient_speed_mm_s: self.speed.speed(),
                force_setpoint: act.out.desired_wrench,
                wrench: self.last_wrench,
                deflection: act.deflection,
                hold: act.hold,
            },
        }
    }

    /// Clock (F9). dt = now − the last good time: within (0, overrun limit] is good; an overrun
    /// holds this tick but takes `now`; dt = 0 or a backwards clock holds and keeps the last
    /// good time, which it returns as the tick's time. Two timing faults in a row raise
    /// [`Event::Overrun`].
    fn clock(&mut self, now: Instant, found: &mut Findings) -> Instant {
        let mut tick_now = now;
        match self.last_good {
            None => self.last_good = Some(now),
            Some(prev) => match now.checked_duration_since(prev) {
                Some(dt) if dt.as_micros() > 0 && dt <= self.overrun_limit => {
                    self.timing_faults = 0;
                    self.last_good = Some(now);
                }
                Some(dt) if dt.as_micros() > 0 => {
                    // Overrun: the time is valid, but nothing integrates this tick.
                    found.cause.timing = true;
                    self.last_good = Some(now);
                }
                _ => {
                    found.cause.timing = true;
                    tick_now = prev;
                }
            },
        }
        if found.cause.timing {
            found.note(Fault::F9);
            self.timing_faults = self.timing_faults.saturating_add(1);
            if self.timing_faults >= 2 {
                found.raise(Fault::F9, Event::Overrun);
            }
        }
        tick_now
    }

    /// Sense, robot: the joint sample (F1, F2), the joint limits (F12), the following check
    /// (F11), the arm's chain once per tick, and the robot-fault input (F10).
    fn sense_robot(
        &mut self,
        now: Instant,
        inputs: &Inputs<T>,
        before: State,
        found: &mut Findings,
    ) -> Robot<T> {
        let joints = match inputs.joints {
            Some(s) if fresh(s.at, now, self.config.max_age_joints) => {
                if usable(&s.value) {
                    Some(s.value)
                } else {
                    found.note(Fault::F2);
                    None
                }
            }
            _ => None,
        };
        if joints.is_none() {
            found.note(Fault::F1);
            found.cause.joints = true;
        }
        if let Some(q) = joints.as_ref()
            && let Err(KinematicsError::JointLimit { .. }) = self.mapper.check_joints(q)
        {
            found.raise(Fault::F12, Event::WorkspaceExceeded);
        }
        // F11: the measured joints against the integral of what was commanded.
        match (joints.as_ref(), self.last_command) {
            (Some(q), Some((at, qd))) if before != State::Halted && !found.cause.timing => {
                let dt = now.saturating_duration_since(at).as_secs_real::<T>();
                if self.following.check(q, &qd, dt).is_err() {
                    found.raise(Fault::F11, Event::FollowingError);
                }
            }
            (Some(q), _) => {
                self.following.reanchor();
                let _ = self.following.check(q, &[T::zero(); DOF], T::zero());
            }
            (None, _) => self.following.reanchor(),
        }
        if inputs.robot_fault {
            found.raise(Fault::F10, Event::RobotFault);
        }
        match joints.as_ref() {
            Some(q) => {
                self.mapper.chain_into(q, &mut self.chain);
                Robot {
                    chain: true,
                    flange: Some(self.chain.flange_pose()),
                }
            }
            None => Robot {
                chain: false,
                flange: None,
            },
        }
    }

    /// Sense, F/T: the status and the plausibility bound (F6 → [`Event::SensorFault`]), age
    /// (F1), finiteness (F2), then
    /// gravity and bias compensation with the measured orientation and the change to {F}
    /// (Eq. 3). `None` when no usable wrench came out (the tick holds).
    fn sense_wrench(
        &self,
        now: Instant,
        sample: Option<WrenchSample<T>>,
        flange: Option<&Isometry3<T>>,
        found: &mut Findings,
    ) -> Option<Wrench<T>> {
        let mut wrench = None;
        let (max_force, max_torque) = (
            self.config.max_plausible_force_n,
            self.config.max_plausible_torque_nmm,
        );
        match sample {
            Some(w) if w.saturated || w.fault => found.raise(Fault::F6, Event::SensorFault),
            // F6: a finite reading beyond the plausibility bound is a sensor fault, whatever its
            // age and in every state (NaN and ±∞ fail `is_finite` and stay F2 below).
            Some(w)
                if implausible(w.raw.force.as_slice(), max_force)
                    || implausible(w.raw.torque.as_slice(), max_torque) =>
            {
                found.raise(Fault::F6, Event::SensorFault);
            }
            Some(w) if fresh(w.at, now, self.config.max_age_wrench) => {
                if !(usable(w.raw.force.as_slice()) && usable(w.raw.torque.as_slice())) {
                    found.note(Fault::F2);
                } else if let Some(g_r) = flange {
                    let r_gs = g_r.rotation
                        * self.config.frames.file_in_flange.rotation
                        * self.file_in_sensor.rotation;
                    match self.config.gravity.compensate_oriented(
                        &w.raw,
                        &r_gs,
                        &self.config.gravity_base,
                    ) {
                        Ok(ext) => {
                            let in_f = ext.to_frame(&self.file_in_sensor);
                            if in_f.is_finite() {
                                wrench = Some(in_f);
                            } else {
                                found.note(Fault::F2);
                            }
                        }
                        Err(_) => found.note(Fault::F2),
                    }
                }
            }
            _ => found.note(Fault::F1),
        }
        if wrench.is_none() {
            found.cause.sensor = true;
        }
        wrench
    }

    /// Sense, PTM: update the tracker with fresh strings, or register it on
    /// [`Event::Register`] in Idle (a registration that cannot happen drops the event, which is
    /// returned). A refusal is mapped by [`Fault::of_ptm`]; in the automated states a missing
    /// pose holds, and an ill-conditioned solution or too many refusals in a row raise
    /// [`Event::PtmFault`].
    fn sense_ptm(
        &mut self,
        now: Instant,
        inputs: &Inputs<T>,
        before: State,
        found: &mut Findings,
    ) -> (Option<Isometry3<T>>, Option<Event>) {
        let automated = before.is_automated();
        let registering = inputs.event == Some(Event::Register) && before == State::Idle;
        let mut event = inputs.event;
        let mut pose = None;
        let mut snagged = false;
        match inputs.strings {
            Some(s) if fresh(s.at, now, self.config.max_age_strings) => {
                // The unit's reading model first: the tracker works on geometric lengths. A
                // reading the model cannot invert is refused as the tracker would refuse it.
                let lengths = match &self.config.ptm_calibration {
                    None => Ok(s.value),
                    Some(cal) => cal.reading.lengths(&s.value),
                };
                let result = lengths.and_then(|l| {
                    if registering {
                        self.tracker.register_at(&l, s.at)
                    } else {
                        self.tracker.update_at(&l, s.at)
                    }
                });
                match result {
                    Ok(est) => {
                        pose = Some(est.pose);
                        self.ptm_rejects = 0;
                    }
                    Err(e) => {
                        if registering {
                            event = None;
                        }
                        self.ptm_rejects = self.ptm_rejects.saturating_add(1);
                        found.note(Fault::of_ptm(&e));
                        snagged = matches!(e, PtmError::IllConditioned { .. });
                    }
                }
            }
            _ => {
                if registering {
                    // No fresh strings to register: the event is dropped.
                    found.note(Fault::F1);
                    event = None;
                }
                if automated {
                    found.note(Fault::F1);
                }
            }
        }
        if automated {
            if pose.is_none() {
                found.cause.sensor = true;
            }
            if snagged || self.ptm_rejects >= self.config.ptm_reject_limit {
                found.raise_if_none(Event::PtmFault);
                self.ptm_rejects = 0;
            }
        }
        (pose, event)
    }

    /// Estimate: the observation the workflow decides on. Each field comes from this tick's
    /// sample when it is valid, else keeps its last valid value. With a pose and a registration:
    /// depth, alignment and tilt, the S1 envelope in the automated states (F12), and the
    /// patient's speed from the anchor's position in {G} (F8).
    fn estimate(
        &mut self,
        now: Instant,
        pose: Option<&Isometry3<T>>,
        wrench: Option<&Wrench<T>>,
        robot: &Robot<T>,
        before: State,
        found: &mut Findings,
    ) -> Observation<T> {
        let automated = before.is_automated();
        let mut obs = self.last_obs;
        // (d): no feed-forward unless this tick has a pose, a registration and the flange.
        self.feedforward_twist = None;
        self.relative = None;
        if let Some(w) = wrench {
            obs.force_z_n = w.force.z;
            obs.torque_z_nmm = w.torque.z;
            obs.lateral_force_n = w.lateral_force();
            obs.wrench_valid = true;
            self.last_wrench = *w;
        }
        match (pose, self.tracker.registered_pose().copied()) {
            (Some(p_s), Some(p_d)) => {
                let m = relative_pose(&self.base_in_file, p_s, &p_d, &self.file_in_base);
                self.relative = Some(m);
                let (depth, align, tilt) = self.depth_alignment_tilt_of(&m);
                obs.depth_mm = depth;
                obs.tracking_error_mm = align;
                self.tilt = tilt;
                if automated && self.config.envelope.check(depth, align, tilt).is_err() {
                    found.note(Fault::F12);
                    found.raise_if_none(Event::WorkspaceExceeded);
                }
                // The anchor (patient) position in the robot base {G}: ᴳT_R ᴿT_B p_s.
                match robot.flange.as_ref() {
                    Some(g_r) => {
                        // The translation of (ᴳT_R ᴿT_B) p_s as the isometry product forms it,
                        // without the rotation product that only (d) needs.
                        let g_b = g_r * self.config.frames.base_in_flange;
                        let p_g: Vector3<T> = g_b.translation.vector
                            + g_b.rotation.transform_vector(&p_s.translation.vector);
                        self.speed.update(now, &p_g);
                        if self.config.hybrid.variant == Variant::FeedForward {
                            // ᴳT_F from the measured flange; a refused input is no
                            // feed-forward (the safe state), never a NaN command.
                            let g_a = g_b * p_s;
                            let g_f = g_r * self.config.frames.file_in_flange;
                            self.feedforward_twist =
                                self.feedforward.step(now, Some(&g_a), &g_f).ok();
                        }
                    }
                    None => self.speed.reset(),
                }
                obs.patient_speed_mm_s = self.speed.speed();
                obs.tracking_valid = true;
            }
            // A Hold (or PtmFault) tick keeps the last tracking values: one missing sample is
            // never "tracking lost". A refused or missing sample never enters the speed window,
            // and it does not empty the window either: the next good sample is differenced
            // against the same window (over its true time span), so isolated glitches cannot
            // keep F8 blind by restarting the window's fill again and again.
            (None, _) if automated => {}
            (pose, _) => {
                obs.tracking_valid = false;
                if pose.is_none() {
                    self.speed.reset();
                }
            }
        }
        self.last_obs = obs;
        obs
    }

    /// Decide: a Hold that lasted longer than the hold time raises its cause's event; then the
    /// event priority — e-stop or the operator's Stop, the controller's fault event, the
    /// operator's event — and the one workflow step of the tick (S2, S3, working length and
    /// illegal events, F7/F8/F12/F13, are answered there).
    fn decide(
        &mut self,
        now: Instant,
        estop: bool,
        event: Option<Event>,
        obs: &Observation<T>,
        before: State,
        found: &mut Findings,
    ) -> Output<T> {
        if found.cause.any()
            && before != State::Halted
            && self.hold.hold(now, self.config.hold_time)
        {
            found.raise_if_none(found.cause.event());
        }
        let event = if estop || event == Some(Event::Stop) {
            Some(Event::Stop)
        } else {
            found.event.or(event)
        };
        let out = self.workflow.step(now, obs, event);
        if out.ignored.is_some() {
            found.note(Fault::F13);
        }
        self.on_state_change(before, out.state);
        if out.state == State::Halted && event == Some(Event::Reset) {
            self.timing_faults = 0;
        }
        out
    }

    /// Act: the hybrid controller (HRC's admittance-only one in Idle and Troubleshooting), the
    /// approach limiter in Insertion and Cleaning & Shaping (F12, [`Self::approach_remaining`], [`Hybrid::step_limited`]) and
    /// Eq. 1, unless the tick holds or the workflow forbids motion. A near-singular arm holds
    /// (F12; too long → [`Reason::WorkspaceExceeded`]); a failing block or a command that is
    /// non-finite or beyond the joint-speed limits halts ([`Reason::InvalidCommand`], F2), both
    /// through [`Workflow::fault`]. The command is zero unless the robot may move.
    #[allow(clippy::too_many_arguments)]
    fn act(
        &mut self,
        now: Instant,
        mut out: Output<T>,
        robot: &Robot<T>,
        wrench: Option<&Wrench<T>>,
        pose: Option<&Isometry3<T>>,
        depth_mm: T,
        found: &mut Findings,
    ) -> Act<T> {
        let mut hold = found.cause.any();
        // The first good tick after a Hold starts the filters afresh (module docs).
        if self.held && !hold {
            self.hybrid.reset_filters();
            self.hrc.reset_filters();
        }
        let decided = out.state;
        let mut qd = [T::zero(); DOF];
        let mut deflection = None;
        let mut failed = false;
        if out.allow_motion
            && !hold
            && robot.chain
            && let Some(w) = wrench
        {
            // F12: the approach limiter in the automated states where the file advances.
            let advancing = out.mode == Mode::Hybrid
                && matches!(out.state, State::Insertion | State::CleaningShaping);
            let remaining = if advancing {
                self.approach_remaining(depth_mm)
            } else {
                None
            };
            let zero = Wrench::zero();
            let registered = self.tracker.registered_pose().copied();
            let (block, desired) = match out.mode {
                Mode::Hybrid => (&mut self.hybrid, &out.desired_wrench),
                _ => (&mut self.hrc, &zero),
            };
            let input = HybridInput {
                pose,
                registered: registered.as_ref(),
                wrench: w,
                desired,
                file: self.config.files.get(self.workflow.file_index()),
                feedforward: self.feedforward_twist.as_ref(),
            };
            let approach = &self.approach;
            // The hybrid's ᴮT_F is the controller's (`build_hybrids`): this tick's M is its.
            let relative = self.relative.as_ref();
            let result = match remaining {
                Some(d) => block.step_relative(&input, relative, |v| approach.step(d, v)),
                None => block.step_relative(&input, relative, |v| Some(*v)),
            };
            match result {
                Ok(h) => {
                    deflection = h.deflection;
                    match h.command {
                        // A zero twist is zero joint velocity at any configuration (no
                        // singularity hold for a robot that is not asked to move).
                        c if c.iter().all(|x| *x == T::zero()) => {}
                        c => match self.mapper.joint_velocities_on(&self.chain, &c) {
                            Ok(j) => qd = j.qd_rad_s,
                            Err(KinematicsError::NearSingular { .. }) => {
                                found.note(Fault::F12);
                                hold = true;
                                if self.hold.hold(now, self.config.hold_time) {
                                    out = self.workflow.fault(now, Reason::WorkspaceExceeded);
                                }
                            }
                            Err(_) => failed = true,
                        },
                    }
                }
                Err(_) => failed = true,
            }
        }
        let limits = self.mapper.speed_limits_rad_s();
        let over = qd
            .iter()
            .zip(limits.iter())
            // NaN and ±∞ fail the comparison (a limit is finite): no separate finiteness test.
            .any(|(x, l)| !(x.abs() <= *l));
        if failed || over {
            found.note(Fault::F2);
            out = self.workflow.fault(now, Reason::InvalidCommand);
        }
        if failed || over || hold || !out.allow_motion {
            qd = [T::zero(); DOF];
        }
        self.on_state_change(decided, out.state);
        if !hold {
            self.hold.release();
        }
        self.held = hold;
        self.last_command = Some((now, qd));
        Act {
            qd,
            out,
            deflection,
            hold,
        }
    }

    /// F12, the remaining distance for the approach limiter: the smaller of working length −
    /// depth and, after a Reverse until the file is back there, the depth reached before it −
    /// depth (mm). Clears the re-entry target once reached.
    fn approach_remaining(&mut self, depth_mm: T) -> Option<T> {
        if self.reentry_depth_mm.is_some_and(|d| depth_mm >= d) {
            self.reentry_depth_mm = None;
        }
        // The file's remaining distance, and the position target's (F12: the target leads the
        // file; it may not pass the working length by more than `target_beyond_mm`).
        let target_mm = self.hybrid.offset().z;
        let beyond = self.config.approach.target_beyond_mm;
        let to_wl = self.workflow.config().working_length_mm.map(|wl| {
            let file = wl - depth_mm;
            let target = wl + beyond - target_mm;
            if target < file { target } else { file }
        });
        let to_reentry = self.reentry_depth_mm.map(|d| d - depth_mm);
        match (to_wl, to_reentry) {
            (Some(a), Some(b)) => Some(if b < a { b } else { a }),
            (a, b) => a.or(b),
        }
    }

    /// The filters restart on every state change; the admittance offset (the position target,
    /// e.g. the depth reached) is kept between automated states and cleared otherwise (module
    /// docs). Entering Reverse notes the deepest depth reached as the approach limiter's
    /// re-entry target; leaving the automated states forgets it.
    fn on_state_change(&mut self, from: State, to: State) {
        if from == to {
            return;
        }
        if to == State::Reverse {
            self.reentry_depth_mm = Some(self.workflow.max_depth_mm());
        } else if !to.is_automated() {
            self.reentry_depth_mm = None;
        }
        if from.is_automated() && to.is_automated() {
            self.hybrid.reset_filters();
        } else {
            self.hybrid.reset();
        }
        self.hrc.reset();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::controller::config::tests::{config, frames};
    use crate::ptm::Geometry;

    // F14: a controller not initialised commands nothing, whatever it is fed, and says why.
    #[test]
    fn f14_uninitialised_controller_commands_nothing() {
        use crate::preset;
        let mut c = Controller::<f64>::uninit();
        assert!(!c.is_initialized());
        for k in 1..50u64 {
            let at = Instant::from_micros(2_000 * k);
            let mut inputs = preset::inputs_at(at);
            inputs.event = Some(if k % 2 == 0 {
                Event::Start
            } else {
                Event::Register
            });
            let t = c.step(at, &inputs);
            assert_eq!(t.state, State::Idle);
            assert!(t.faults.contains(Fault::F14) && t.telemetry.hold);
            assert!(t.joint_velocities_rad_s.iter().all(|x| *x == 0.0));
            assert!(!t.handpiece.enabled);
            assert_eq!(c.try_step(at, &inputs), Err(ConfigError::NotInitialized));
        }
        // A refused configuration leaves it so; a good one starts it in Idle.
        let mut bad = preset::config::<f64>();
        bad.overrun_factor = 1;
        assert!(c.init(&bad).is_err() && !c.is_initialized());
        c.init(&preset::config()).unwrap();
        assert!(c.is_initialized());
        let at = Instant::from_micros(200_000);
        assert!(
            !c.step(at, &preset::inputs_at(at))
                .faults
                .contains(Fault::F14)
        );
    }

    // `new`, `uninit` + `init` and `init_from_parts` build the same controller: equal ticks.
    #[test]
    fn in_place_construction_equals_new() {
        use crate::preset;
        let mut a = Controller::<f32>::new(preset::config()).unwrap();
        let mut b = Controller::<f32>::uninit();
        b.init(&preset::config()).unwrap();
        let mut c = Controller::<f32>::uninit();
        c.init_from_parts(
            preset::WORKING_LENGTH_MM as f32,
            &preset::frames(),
            &Geometry::posterior(),
            &preset::gravity(),
            |_| {},
        )
        .unwrap();
        assert_eq!(a.config(), c.config());
        let events = [
            Some(Event::PtmConnected),
            Some(Event::Register),
            Some(Event::Start),
        ];
        for k in 1..40u64 {
            let at = Instant::from_micros(2_000 * k);
            let mut inputs = preset::inputs_at(at);
            inputs.event = events.get(k as usize - 1).copied().flatten();
            let (ta, tb, tc) = (
                a.step(at, &inputs),
                b.step(at, &inputs),
                c.step(at, &inputs),
            );
            assert_eq!(ta, tb, "tick {k}");
            assert_eq!(ta, tc, "tick {k}");
        }
        // Re-initialising restarts every state.
        c.init(&preset::config()).unwrap();
        assert_eq!(c.state(), State::Idle);
        assert!(c.tracker().registered_pose().is_none());
    }

    // F12: depth definition.
    #[test]
    fn depth_grows_when_the_patient_moves_toward_the_file() {
        let c = Controller::new(config()).unwrap();
        let b_f = frames().file_in_base();
        let p_d = Geometry::<f64>::posterior().nominal_pose();
        let d = 1.5;
        // The patient moves by −d along z of {F}.
        let p_s = b_f * Isometry3::translation(0.0, 0.0, -d) * b_f.inverse() * p_d;
        let (depth, align) = c.depth_and_alignment(&p_s, &p_d);
        assert!((depth - d).abs() < 1e-9, "{depth}");
        assert!(align < 1e-9);
        // Pushing the file by d along +z of {F} into a still patient: {F} moves to F·Trans(+d),
        // so ᴮT_A becomes (ᴮT_F Trans(d) ᶠT_B)⁻¹ p_d.
        let p_s = (b_f * Isometry3::translation(0.0, 0.0, d) * b_f.inverse()).inverse() * p_d;
        let (depth, _) = c.depth_and_alignment(&p_s, &p_d);
        assert!((depth - d).abs() < 1e-9, "{depth}");
        // A lateral move is an alignment error, not depth.
        let p_s = b_f * Isometry3::translation(0.3, 0.4, 0.0) * b_f.inverse() * p_d;
        let (depth, align) = c.depth_and_alignment(&p_s, &p_d);
        assert!(depth.abs() < 1e-9 && (align - 0.5).abs() < 1e-9);
    }

    /// F2: `usable`'s f32 bit test agrees with the comparisons it replaces (finite, and zero or
    /// normal) on every special value and around each boundary of the normal range.
    #[test]
    fn f2_usable_bit_test_is_the_f32_definition() {
        let reference = |x: f32| x.is_finite() && (x == 0.0 || x.abs() >= f32::MIN_POSITIVE);
        let mut xs = vec![
            0.0f32,
            -0.0,
            f32::NAN,
            -f32::NAN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::MAX,
            f32::MIN,
            1.0,
        ];
        for bits in [
            1u32,
            0x007f_ffff,
            0x0080_0000,
            0x0080_0001,
            0x7f7f_ffff,
            0x7f80_0001,
        ] {
            for b in [bits, bits | 0x8000_0000] {
                xs.push(f32::from_bits(b));
            }
        }
        for x in xs {
            assert_eq!(usable(&[x]), reference(x), "{x:e} ({:#010x})", x.to_bits());
            assert_eq!(usable(&[1.0, x, 2.0]), reference(x), "{x:e}");
            // f64 takes the comparisons: the same answer for the same value's f64 rules.
            let wide = f64::from(x);
            let wide_ref = wide.is_finite() && (wide == 0.0 || wide.abs() >= f64::MIN_POSITIVE);
            assert_eq!(usable(&[wide]), wide_ref, "{wide:e}");
        }
        assert!(!usable(&[f64::MIN_POSITIVE / 2.0]));
        assert!(usable::<f32>(&[]));
    }

    /// The tick hands both hybrid blocks the M it formed for the depth (`step_relative`), which
    /// is right only while their ᴮT_F is the controller's: their own pose error of the same
    /// poses must equal the one of that M to the bit, in f32 and f64.
    #[test]
    fn the_hybrids_pose_error_is_that_of_the_controllers_m() {
        fn check<T: Real>(c: &Controller<T>) {
            let p_d = Geometry::<T>::posterior().nominal_pose();
            let p_s = Isometry3::new(
                Vector3::new(lit(0.31), lit(-0.2), lit(1.7)),
                Vector3::new(lit(0.01), lit(-0.02), lit(0.015)),
            ) * p_d;
            let m = relative_pose(&c.base_in_file, &p_s, &p_d, &c.file_in_base);
            let t = m.translation.vector;
            let w = crate::fastmath::scaled_axis(&m.rotation);
            let expected = nalgebra::Vector6::new(t.x, t.y, t.z, w.x, w.y, w.z);
            assert_eq!(c.hybrid.pose_error(&p_s, &p_d), expected);
            assert_eq!(c.hrc.pose_error(&p_s, &p_d), expected);
        }
        check(&Controller::<f64>::new(config()).unwrap());
        check(&Controller::<f32>::new(crate::preset::config()).unwrap());
    }
}
