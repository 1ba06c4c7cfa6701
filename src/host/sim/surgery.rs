//! The whole autonomous procedure on a host (std only): the real [`Controller`] against the
//! simulated [`Arm`] and the [`Plant`] (patient, sensors, canal), with the scripted
//! [`Dentist`]. [`Surgery`] is the composition: each tick it fires the [`Injector`]'s faults,
//! asks the plant for the truth at the arm's joints, the dentist for the hand and the event, the
//! plant for the readings, steps the controller, commands the arm, advances arm and plant, and
//! reports (telemetry [`Record`]s, the [`AuditEntry`] log, per-file [`FileResult`]s from the
//! audit, the extremes of the [`Summary`], the monitor's [`TickView`]); the dentist then sees
//! the new state. The random draws are those of the plant's docs (setup) and, each tick, the F/T
//! sensor, the strings and the encoders, in this order.
//!
//! # Script (docs/system.md §7; the state machine is [`dentist`](super::dentist))
//! 1. Setup: the handpiece's gravity and the sensor offsets are identified from four static poses
//!    ([`Plant::identify_gravity`]); the controller gets that model, not the plant's.
//! 2. Idle (HRC): the dentist's hand pulls the handpiece toward the canal entrance with a spring
//!    (1.5 N/mm, 100 N·mm/rad) on the handpiece, which the F/T sensor measures, so the
//!    controller's admittance moves the arm; when the file tip has been within 0.1 mm of the
//!    entrance (0.15 mm) and 1° of the canal axis for 0.3 s, the dentist sends PtmConnected, Register and
//!    Start on three consecutive ticks and lets go.
//! 3. The controller runs Insertion → Cleaning & Shaping (force steps, Reverse) → working length
//!    → Disengage → Idle by itself, with the deflection model of the file in the handpiece
//!    ([`FileSpec::deflection_model`] of each file, selected by the workflow's file index).
//! 4. File exchange: in Idle the dentist holds the handpiece 3 mm out of the canal for
//!    `exchange_s`, sends FileExchange { resume: true }, the plant's file becomes the next one,
//!    and step 2 repeats.
//! 5. The run ends after the last file, at Troubleshooting or Halted (plus one second to show the
//!    stop), or at `max_time_s`.
//!
//! # Sensor noise and the F8 speed check
//! The controller first estimated the patient speed from single 2 ms PTM differences, smoothed as
//! v ← v + α(|Δp|/dt − v); the mean of a norm does not average noise out. Measured with this
//! simulator, patient still: white string noise of 3.3 µm (the pots' 10 µm repeatability as a
//! ±3σ band) read about 10 mm/s and S3 halted at once; 1 µm read about 3 mm/s. The controller
//! now differences over an 80 ms window ([`SpeedEstimator`](crate::controller::SpeedEstimator)),
//! and the default string noise here is the realistic 3.3 µm ([`PtmSensorConfig`]): seeds run
//! the whole procedure with it (`--ptm-noise-um 8` still halts on S3, at 11.2 s; 5 µm did with
//! the 50 ms window and no longer does with 80 ms).

use std::vec::Vec;

use nalgebra::{Isometry3, Vector3};

use super::arm::{Arm, ArmConfig};
use super::canal::{Canal, CanalSpec, ContactConfig, FileSpec, PROTAPER};
use super::dentist::{Dentist, DentistConfig, Phase};
use super::frames;
use super::inject::{Fired, Injection, Injector, KindSet};
use super::patient::Jerk;
use super::plant::{Plant, PlantConfig, joints_at_offset, motor_target_rpm};
use super::ptm_bench::{self, PtmChoice};
use super::ptm_unit::PtmUnitErrors;
use super::sensors::{FtSensorConfig, PtmSensorConfig, Slack};
use crate::control::Variant;
use crate::ft::GravityError;
use crate::host::rng::Noise;
use crate::time::Instant;
use crate::workflow::{Event, Reason, State};
use crate::{ConfigError, Controller, ControllerConfig, Inputs, Sample, Tick, WrenchSample};

/// Controller period, µs (re-exported from [`sim`](super)).
pub use super::TICK_US;
/// Which patient motion (re-exported from [`plant`](super::plant)).
pub use super::plant::MotionKind;
const DT: f64 = TICK_US as f64 * 1e-6;

/// Settings of a procedure.
#[derive(Clone, Debug, PartialEq)]
pub struct SurgeryConfig {
    /// Seed of every random draw.
    pub seed: u64,
    /// Files in order. Default S1, S2, F1 (Table VI's acrylic canals).
    pub files: Vec<FileSpec>,
    /// The canal. Default [`CanalSpec::training`].
    pub canal: CanalSpec,
    /// Contact parameters.
    pub contact: ContactConfig,
    /// Working length, mm from the entrance. Default canal length − 0.5 mm.
    pub working_length_mm: f64,
    /// Patient motion. Default Table VI: 20 mm cube, 1.8 mm/s.
    pub motion: MotionKind,
    /// Sudden movements.
    pub jerks: Vec<Jerk>,
    /// A string that comes loose.
    pub slack: Option<Slack>,
    /// Arm.
    pub arm: ArmConfig,
    /// PTM strings. Default exact strings (no built unit); [`SurgeryConfig::with_built_ptm`]
    /// mounts a built unit.
    pub ptm: PtmSensorConfig,
    /// The geometry and reading model the controller's tracker uses. Default
    /// [`PtmChoice::Nominal`]. [`PtmChoice::Calibrated`] calibrates the built unit on the bench
    /// first ([`ptm_bench::calibration_for`]) and gives the controller that calibration
    /// ([`ControllerConfig::with_ptm_calibration`]), as a station with the unit's calibration
    /// file does; it needs [`PtmSensorConfig::unit`].
    pub ptm_choice: PtmChoice,
    /// F/T sensor.
    pub ft: FtSensorConfig,
    /// Controller variant. Default (d) feed-forward ([`Variant::FeedForward`]; docs/feedforward.md).
    pub variant: Variant,
    /// Time the dentist takes for a file exchange, s. Default 10 s.
    pub exchange_s: f64,
    /// Simulated time limit, s. Default 1200 s (the paper: each canal < 20 min).
    pub max_time_s: f64,
    /// Ticks between two telemetry records (≥ 1). Default 10 (50 Hz).
    pub record_every: u32,
    /// Initial misalignment the dentist corrects in Idle (in {P0}), mm. Default (1.0, −0.8, −2.0).
    pub initial_offset_mm: Vector3<f64>,
    /// Faults to inject ([`inject`](super::inject)). Default none: the run is then exactly the
    /// fault-free procedure.
    pub injections: Vec<Injection>,
}

impl SurgeryConfig {
    /// The defaults above with `seed`.
    ///
    /// ```
    /// let c = endoctl::host::sim::surgery::SurgeryConfig::new(1);
    /// assert_eq!(c.files.len(), 3);
    /// ```
    pub fn new(seed: u64) -> Self {
        let canal = CanalSpec::training();
        Self {
            seed,
            files: PROTAPER.iter().take(3).copied().collect(),
            working_length_mm: canal.length_mm - 0.5,
            canal,
            contact: ContactConfig::default(),
            motion: MotionKind::Random {
                cube_mm: 20.0,
                mean_speed_mm_s: 1.8,
            },
            jerks: Vec::new(),
            slack: None,
            arm: ArmConfig::default(),
            ptm: PtmSensorConfig::default(),
            ptm_choice: PtmChoice::Nominal,
            ft: FtSensorConfig::default(),
            variant: Variant::FeedForward,
            exchange_s: 10.0,
            max_time_s: 1200.0,
            record_every: 10,
            initial_offset_mm: Vector3::new(1.0, -0.8, -2.0),
            injections: Vec::new(),
        }
    }

    /// This procedure on a built PTM unit ([`PtmUnitErrors::default`], drawn from the seed) whose
    /// tracker uses `choice`: the harder plant of docs/ptm-accuracy.md.
    ///
    /// ```
    /// use endoctl::host::sim::{ptm_bench::PtmChoice, surgery::SurgeryConfig};
    /// let c = SurgeryConfig::new(1).with_built_ptm(PtmChoice::Calibrated);
    /// assert!(c.ptm.unit.is_some());
    /// assert_eq!(c.ptm_choice, PtmChoice::Calibrated);
    /// ```
    pub fn with_built_ptm(mut self, choice: PtmChoice) -> Self {
        self.ptm.unit = Some(PtmUnitErrors::default());
        self.ptm_choice = choice;
        self
    }

    /// This procedure measured with `ptm`: unchanged for [`PtmSetup::Exact`], else on a built
    /// unit ([`with_built_ptm`](Self::with_built_ptm)) read nominally or with its calibration.
    ///
    /// ```
    /// use endoctl::host::sim::surgery::{PtmSetup, SurgeryConfig};
    /// assert_eq!(SurgeryConfig::new(1).with_ptm(PtmSetup::Exact), SurgeryConfig::new(1));
    /// assert!(SurgeryConfig::new(1).with_ptm(PtmSetup::Nominal).ptm.unit.is_some());
    /// ```
    pub fn with_ptm(self, ptm: PtmSetup) -> Self {
        match ptm {
            PtmSetup::Exact => self,
            PtmSetup::Nominal => self.with_built_ptm(PtmChoice::Nominal),
            PtmSetup::Calibrated => self.with_built_ptm(PtmChoice::Calibrated),
        }
    }

    /// The PTM this procedure is measured with, as [`with_ptm`](Self::with_ptm) set it:
    /// [`PtmSetup::Exact`] without a built unit, else the unit read nominally or with its
    /// calibration (`ptm_choice`). (A `Calibrated` choice without a unit is refused by
    /// [`Surgery::new`].)
    ///
    /// ```
    /// use endoctl::host::sim::surgery::{PtmSetup, SurgeryConfig};
    /// for p in [PtmSetup::Exact, PtmSetup::Nominal, PtmSetup::Calibrated] {
    ///     assert_eq!(SurgeryConfig::new(1).with_ptm(p).ptm_setup(), p);
    /// }
    /// ```
    pub fn ptm_setup(&self) -> PtmSetup {
        match (self.ptm.unit.is_some(), self.ptm_choice) {
            (false, _) => PtmSetup::Exact,
            (true, PtmChoice::Nominal) => PtmSetup::Nominal,
            (true, PtmChoice::Calibrated) => PtmSetup::Calibrated,
        }
    }

    /// The world of this procedure ([`Plant`]): its files, canal, contact, motion (lasting
    /// `max_time_s`), jerks, slack and sensors.
    pub fn plant(&self) -> PlantConfig {
        PlantConfig {
            files: self.files.clone(),
            canal: self.canal,
            contact: self.contact,
            motion: self.motion,
            horizon_s: self.max_time_s,
            jerks: self.jerks.clone(),
            slack: self.slack,
            ptm: self.ptm,
            ft: self.ft,
        }
    }

    /// The scripted dentist of this procedure (synchronous: [`Surgery`] observes the state of
    /// the same tick).
    pub fn dentist(&self) -> DentistConfig {
        DentistConfig::new(self.files.len(), self.exchange_s)
    }

    /// The joints the arm starts at ([`initial_joints`]).
    pub fn initial_joints(&self) -> [f64; 6] {
        initial_joints(self)
    }
}

/// The PTM a procedure is measured with ([`SurgeryConfig::with_ptm`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PtmSetup {
    /// Exact strings: the tracker's Table I geometry is the truth (noise and quantisation only;
    /// [`SurgeryConfig::new`]'s plant).
    Exact,
    /// A built unit ([`PtmUnitErrors::default`](super::ptm_unit::PtmUnitErrors::default)) read
    /// with Table I's geometry: the paper's uncalibrated PTM.
    Nominal,
    /// The same unit calibrated on the bench first ([`PtmChoice::Calibrated`]): the station with
    /// the unit's calibration file.
    Calibrated,
}

impl PtmSetup {
    /// `"exact"`, `"nominal"` or `"calibrated"` (the examples' `ptm` key and `--ptm` values).
    ///
    /// ```
    /// use endoctl::host::sim::surgery::PtmSetup;
    /// assert_eq!(PtmSetup::Calibrated.label(), "calibrated");
    /// assert_eq!(PtmSetup::parse("nominal"), Some(PtmSetup::Nominal));
    /// ```
    pub fn label(self) -> &'static str {
        match self {
            Self::Exact => "exact",
            Self::Nominal => "nominal",
            Self::Calibrated => "calibrated",
        }
    }

    /// The choice labelled `label` ([`label`](Self::label)), if any.
    pub fn parse(label: &str) -> Option<Self> {
        [Self::Exact, Self::Nominal, Self::Calibrated]
            .into_iter()
            .find(|p| p.label() == label)
    }
}

/// The joints the arm starts a procedure at: the setup has moved it so that the file is
/// `initial_offset_mm` (in {P0} axes) from the registered relation with the canal entrance
/// ([`joints_at_offset`]); the dentist corrects that offset in Idle.
///
/// ```
/// use endoctl::host::sim::surgery::{SurgeryConfig, initial_joints};
/// let q = initial_joints(&SurgeryConfig::new(1));
/// assert!(q.iter().zip(&endoctl::host::sim::Q0).any(|(a, b)| (a - b).abs() > 1e-4));
/// ```
pub fn initial_joints(config: &SurgeryConfig) -> [f64; 6] {
    joints_at_offset(config.initial_offset_mm)
}

/// Why a simulation could not be built.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SimError {
    /// The controller refused its configuration.
    Config(ConfigError),
    /// The gravity identification failed.
    Gravity(GravityError),
    /// The bench calibration of the simulated PTM unit failed (or there was no unit to
    /// calibrate).
    PtmCalibration(crate::ptm::calibration::CalibrationError),
}

impl core::fmt::Display for SimError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::Config(e) => write!(f, "simulation: {e}"),
            Self::Gravity(e) => write!(f, "simulation: gravity identification: {e}"),
            Self::PtmCalibration(e) => write!(f, "simulation: PTM unit calibration: {e}"),
        }
    }
}

impl core::error::Error for SimError {}

/// One telemetry record.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Record {
    /// Time, s.
    pub t_s: f64,
    /// Workflow state after the tick.
    pub state: State,
    /// Index of the file in use.
    pub file: usize,
    /// Controller's insertion depth (PTM), mm.
    pub depth_mm: f64,
    /// True depth of the file tip, mm.
    pub tip_depth_mm: f64,
    /// Desired f_z on the file, N (< 0 pushes in).
    pub setpoint_z_n: f64,
    /// Measured (compensated) f_z on the file in {F}, N.
    pub force_z_n: f64,
    /// Measured lateral force magnitude, N.
    pub lateral_force_n: f64,
    /// Measured τ_z on the file, N·mm.
    pub torque_z_nmm: f64,
    /// True lateral contact force, N.
    pub true_lateral_force_n: f64,
    /// True τ_z of the contact, N·mm.
    pub true_torque_z_nmm: f64,
    /// True alignment error √(e_x² + e_y²) against the registered pose, mm.
    pub alignment_mm: f64,
    /// The controller's alignment error (PTM), mm.
    pub alignment_measured_mm: f64,
    /// Patient displacement from its start (origin of {P} in {P0} axes), mm.
    pub patient_mm: [f64; 3],
    /// Controller's patient speed estimate, mm/s.
    pub patient_speed_mm_s: f64,
    /// Handpiece speed, rpm (signed: < 0 reversed).
    pub rpm: f64,
    /// Debris in the flutes (dimensionless).
    pub debris: f64,
}

/// A state change of the workflow, from its audit ring.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AuditEntry {
    /// Time, s.
    pub t_s: f64,
    /// From.
    pub from: State,
    /// To.
    pub to: State,
    /// Why.
    pub reason: Reason,
    /// File index at the time.
    pub file: usize,
}

/// What happened with one file.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FileResult {
    /// File name.
    pub file: &'static str,
    /// Whether the workflow reached the working length with it.
    pub reached_working_length: bool,
    /// Number of Reverse episodes.
    pub reverses: u32,
    /// From Start to the file being withdrawn (or the end), s.
    pub duration_s: f64,
    /// Deepest true tip depth, mm.
    pub max_tip_depth_mm: f64,
}

/// The end-of-run summary.
#[derive(Clone, Debug, PartialEq)]
pub struct Summary {
    /// All files reached the working length, the run ended in Idle without a halt or
    /// troubleshooting, and the true wrench never exceeded S2.
    pub success: bool,
    /// Per file (only the files that were started).
    pub files: Vec<FileResult>,
    /// Largest true lateral force during the automated states, N.
    pub max_lateral_force_n: f64,
    /// Largest true |τ_z| during the automated states, mN·m.
    pub max_axial_torque_mnm: f64,
    /// Largest lateral force the controller measured, N.
    pub max_lateral_force_measured_n: f64,
    /// Largest |τ_z| the controller measured, mN·m.
    pub max_axial_torque_measured_mnm: f64,
    /// Largest true alignment error during the automated states, mm.
    pub max_alignment_error_mm: f64,
    /// Mean true alignment error during the automated states, mm.
    pub mean_alignment_error_mm: f64,
    /// Canal volume before, mm³.
    pub volume_before_mm3: f64,
    /// Canal volume after, mm³.
    pub volume_after_mm3: f64,
    /// Canal length before, mm.
    pub length_before_mm: f64,
    /// Canal length after, mm.
    pub length_after_mm: f64,
    /// Simulated time, s.
    pub sim_time_s: f64,
    /// Final workflow state.
    pub final_state: State,
    /// The latched fault, if the run ended in Halted or Troubleshooting.
    pub fault: Option<Reason>,
    /// Control ticks run.
    pub ticks: u64,
}

/// Progress, for a display.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Progress {
    /// Time, s.
    pub t_s: f64,
    /// State.
    pub state: State,
    /// File name.
    pub file: &'static str,
    /// True tip depth, mm.
    pub tip_depth_mm: f64,
    /// Working length, mm.
    pub working_length_mm: f64,
    /// Measured lateral force, N.
    pub lateral_force_n: f64,
    /// Measured τ_z, N·mm.
    pub torque_z_nmm: f64,
}

/// What one tick did, for an independent monitor ([`monitor`](super::monitor)): the
/// controller's [`Tick`] and the plant's truth around it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TickView {
    /// Tick index in the run (0-based).
    pub tick: u64,
    /// Simulated (true) time of the tick, s.
    pub t_s: f64,
    /// The workflow state before the tick.
    pub before: State,
    /// The `now` the controller was (or would have been) stepped at, µs.
    pub now_us: u64,
    /// What the controller was given this tick (recordings: `host::record`).
    pub inputs: Inputs<f64>,
    /// The controller's output, or `None` when the controller was not stepped this tick (an
    /// injected overrun: no command reached the arm).
    pub out: Option<Tick<f64>>,
    /// The reason of the last state change in this tick, if the state changed.
    pub reason: Option<Reason>,
    /// True lateral contact force on the file, N (what the F/T sensor measured this tick).
    pub true_lateral_force_n: f64,
    /// True τ_z of the contact on the file, N·mm.
    pub true_torque_z_nmm: f64,
    /// True depth of the file tip below the orifice, mm.
    pub tip_depth_mm: f64,
    /// The working length, mm.
    pub working_length_mm: f64,
    /// The injected fault kinds active this tick.
    pub active: KindSet,
}

/// A procedure being simulated: the [`Plant`], the simulated [`Arm`], the [`Controller`], the
/// scripted [`Dentist`] and the [`Injector`], with the reporting (records, audit, file results,
/// extremes).
#[derive(Clone, Debug)]
pub struct Surgery {
    config: SurgeryConfig,
    controller: Controller<f64>,
    plant: Plant,
    arm: Arm,
    dentist: Dentist,
    noise: Noise,
    ticks: u64,
    timed_out: bool,
    state: State,
    registered_true: Option<Isometry3<f64>>,
    records: Vec<Record>,
    audit: Vec<AuditEntry>,
    audit_seen: u32,
    files: Vec<FileResult>,
    file_started_s: f64,
    max_lat: f64,
    max_tau: f64,
    max_lat_meas: f64,
    max_tau_meas: f64,
    max_align: f64,
    sum_align: f64,
    n_align: u64,
    volume_before: f64,
    injector: Injector,
    /// When the workflow entered its current state, s.
    entered_s: f64,
    last_tick: Option<Tick<f64>>,
    view: Option<TickView>,
    fired: Vec<Fired>,
}

impl Surgery {
    /// Builds the plant, identifies the gravity model and builds the controller.
    ///
    /// ```
    /// use endoctl::host::sim::surgery::{Surgery, SurgeryConfig};
    /// let mut s = Surgery::new(SurgeryConfig::new(1)).unwrap();
    /// for _ in 0..100 { s.step(); }
    /// assert_eq!(s.state(), endoctl::workflow::State::Idle);
    /// ```
    pub fn new(config: SurgeryConfig) -> Result<Self, SimError> {
        let mut noise = Noise::new(config.seed);
        let mut plant = Plant::new(&config.plant(), &mut noise).map_err(SimError::Gravity)?;
        let gravity = plant
            .identify_gravity(&mut noise)
            .map_err(SimError::Gravity)?;
        let mut cc = ControllerConfig::new(
            config.working_length_mm,
            frames(),
            *plant.geometry(),
            gravity,
        );
        cc.hybrid.variant = config.variant;
        // One deflection model per file, each from the file's own compliance (the plant's).
        if !config.files.is_empty() {
            let bad = SimError::Config(ConfigError::Invalid { field: "files" });
            let models = config
                .files
                .iter()
                .map(FileSpec::deflection_model)
                .collect::<Result<Vec<_>, _>>()
                .map_err(|_| bad)?;
            cc.with_files(&models).map_err(SimError::Config)?;
        }
        if let Some(cal) = ptm_bench::calibration_for(
            config.ptm_choice,
            plant.ptm_unit(),
            plant.geometry(),
            config.seed,
        )
        .map_err(SimError::PtmCalibration)?
        {
            cc.with_ptm_calibration(cal.serial, cal)
                .map_err(SimError::Config)?;
        }
        let controller = Controller::new(cc).map_err(SimError::Config)?;
        // The dentist starts from a misaligned handpiece: the arm is moved (setup) so that the
        // file is offset from the entrance.
        let q = initial_joints(&config);
        let volume_before = plant.canal().initial_volume_mm3();
        Ok(Self {
            arm: Arm::new(config.arm, q),
            controller,
            plant,
            dentist: Dentist::new(config.dentist()),
            noise,
            ticks: 0,
            timed_out: false,
            state: State::Idle,
            registered_true: None,
            records: Vec::new(),
            audit: Vec::new(),
            audit_seen: 0,
            files: Vec::new(),
            file_started_s: 0.0,
            max_lat: 0.0,
            max_tau: 0.0,
            max_lat_meas: 0.0,
            max_tau_meas: 0.0,
            max_align: 0.0,
            sum_align: 0.0,
            n_align: 0,
            volume_before,
            injector: Injector::new(config.injections.clone()),
            entered_s: 0.0,
            last_tick: None,
            view: None,
            fired: Vec::new(),
            config,
        })
    }

    /// Simulated time, s.
    pub fn time_s(&self) -> f64 {
        self.ticks as f64 * DT
    }

    /// Workflow state.
    pub fn state(&self) -> State {
        self.state
    }

    /// The controller (configuration, workflow, tracker).
    pub fn controller(&self) -> &Controller<f64> {
        &self.controller
    }

    /// The arm.
    pub fn arm(&self) -> &Arm {
        &self.arm
    }

    /// The world around the arm.
    pub fn plant(&self) -> &Plant {
        &self.plant
    }

    /// The scripted dentist.
    pub fn dentist(&self) -> &Dentist {
        &self.dentist
    }

    /// The canal.
    pub fn canal(&self) -> &Canal {
        self.plant.canal()
    }

    /// Handpiece speed now, rpm (signed).
    pub fn rpm(&self) -> f64 {
        self.plant.rpm()
    }

    /// Telemetry records so far.
    pub fn records(&self) -> &[Record] {
        &self.records
    }

    /// Audit log so far.
    pub fn audit(&self) -> &[AuditEntry] {
        &self.audit
    }

    /// The last tick, for a monitor (`None` before the first).
    pub fn view(&self) -> Option<&TickView> {
        self.view.as_ref()
    }

    /// The injections that fired so far, in order.
    pub fn fired(&self) -> &[Fired] {
        &self.fired
    }

    /// The working length, mm.
    pub fn working_length_mm(&self) -> f64 {
        self.config.working_length_mm
    }

    /// Whether the run is over (the dentist is done, or `max_time_s` has passed).
    pub fn done(&self) -> bool {
        self.timed_out || self.dentist.done()
    }

    /// Progress now.
    pub fn progress(&self) -> Progress {
        let last = self.records.last();
        Progress {
            t_s: self.time_s(),
            state: self.state,
            file: self.plant.file_spec().name,
            tip_depth_mm: self.plant.tip_depth_mm(),
            working_length_mm: self.config.working_length_mm,
            lateral_force_n: last.map_or(0.0, |r| r.lateral_force_n),
            torque_z_nmm: last.map_or(0.0, |r| r.torque_z_nmm),
        }
    }

    /// Runs to the end, calling `progress` every `every_s` simulated seconds; returns the summary.
    pub fn run(&mut self, every_s: f64, mut progress: impl FnMut(&Progress)) -> Summary {
        let every = ((every_s / DT).round() as u64).max(1);
        while !self.done() {
            self.step();
            if self.ticks.is_multiple_of(every) {
                progress(&self.progress());
            }
        }
        self.summary()
    }

    /// One control tick (module docs of [`sim`](super)): the injections that fire, the plant's
    /// truth for the arm's joints, the dentist's hand and event, the sensors, the controller,
    /// the arm and the plant advanced, then the bookkeeping and the dentist's observation.
    pub fn step(&mut self) {
        if self.done() {
            return;
        }
        let t = self.time_s();
        let tick_no = self.ticks;
        let before = self.state;
        if !self.injector.is_empty() {
            let fired = self.injector.fire(tick_no, t, before, self.entered_s);
            for f in &fired {
                for j in self.injector.jerks(f.tick, t) {
                    self.plant.push_jerk(j);
                }
                if let Some(j) = self.injector.seize(f.tick) {
                    self.arm.seize(j);
                }
            }
            self.fired.extend(fired);
        }
        let now = Instant::from_micros(self.injector.clock_us(self.ticks * TICK_US));
        let mut truth = self.plant.truth(t, &self.arm.joints());
        if !self.injector.is_empty() {
            let tau = truth.contact.wrench.torque.z;
            truth.contact.wrench.torque.z += self.injector.torque_spike(tick_no, tau);
        }
        let hand = self.dentist.hand(&truth.file_in_canal);
        let readings = self.plant.sense(truth, hand, &mut self.noise);
        let q_meas = self.arm.measure(&mut self.noise);
        let scripted = self.dentist.event(t, &truth.contact, &truth.file_in_canal);
        let mut strings = readings.strings;
        let mut wrench = WrenchSample {
            raw: readings.raw,
            at: now,
            saturated: readings.saturated,
            fault: false,
        };
        let mut joints = Some(Sample {
            value: q_meas,
            at: now,
        });
        let mut event = scripted;
        let mut robot_fault = false;
        let mut run_controller = true;
        if !self.injector.is_empty() {
            self.injector.strings(tick_no, &mut strings);
            self.injector.wrench(tick_no, &mut wrench);
            joints = self.injector.joints(tick_no, joints);
            robot_fault = self.injector.robot_fault(tick_no);
            event = self.injector.event(tick_no, before, scripted);
            run_controller = self.last_tick.is_none() || !self.injector.skip_controller(tick_no);
            if !run_controller && let Some(e) = scripted {
                // The late loop misses the dentist's event: the dentist sends it again.
                self.dentist.resend(e);
            }
        }
        let inputs = Inputs {
            strings: Some(Sample {
                value: strings,
                at: now,
            }),
            wrench: Some(wrench),
            joints,
            robot_fault,
            event,
            estop: false,
        };
        let stepped = if run_controller {
            Some(self.controller.step(now, &inputs))
        } else {
            None
        };
        let Some(tick) = stepped.or(self.last_tick) else {
            return;
        };
        self.last_tick = Some(tick);
        if stepped.is_some()
            && event == Some(Event::Register)
            && self.controller.tracker().registered_pose().is_some()
        {
            self.registered_true = Some(truth.anchor_in_ptm);
        }
        // Plant.
        if stepped.is_none() || !self.injector.link_up(tick_no) {
            self.arm.command(None);
        } else {
            let gain = self.injector.arm_gain(tick_no);
            if gain == 1.0 {
                self.arm.command(Some(tick.joint_velocities_rad_s));
            } else {
                self.arm
                    .command(Some(tick.joint_velocities_rad_s.map(|x| x * gain)));
            }
        }
        self.plant.advance(DT, motor_target_rpm(&tick.handpiece));
        self.arm.advance(DT);
        self.state = tick.state;
        self.report(t, tick_no, before, stepped, &tick, &truth);
        if let Some(v) = self.view.as_mut() {
            v.now_us = now.as_micros();
            v.inputs = inputs;
        }
        if self.time_s() >= self.config.max_time_s {
            self.timed_out = true;
        }
    }

    /// The bookkeeping after a tick: audit, monitor view, extremes, file results, the dentist's
    /// observation (which may put the next file in), the telemetry record.
    fn report(
        &mut self,
        t: f64,
        tick_no: u64,
        before: State,
        stepped: Option<Tick<f64>>,
        tick: &Tick<f64>,
        truth: &super::plant::Truth,
    ) {
        let contact = &truth.contact;
        if self.state != before {
            self.entered_s = t;
        }
        let audit_before = self.audit.len();
        self.collect_audit();
        self.view = Some(TickView {
            tick: tick_no,
            t_s: t,
            before,
            // Set by `step` right after this report.
            now_us: 0,
            inputs: Inputs {
                strings: None,
                wrench: None,
                joints: None,
                robot_fault: false,
                event: None,
                estop: false,
            },
            out: stepped,
            reason: if self.audit.len() > audit_before {
                self.audit.last().map(|a| a.reason)
            } else {
                None
            },
            true_lateral_force_n: contact.lateral_force_n,
            true_torque_z_nmm: contact.wrench.torque.z,
            tip_depth_mm: contact.tip_depth_mm,
            working_length_mm: self.config.working_length_mm,
            active: self.injector.active(tick_no),
        });
        let alignment = match self.registered_true {
            Some(p_d) => {
                self.controller
                    .depth_and_alignment(&truth.anchor_in_ptm, &p_d)
                    .1
            }
            None => 0.0,
        };
        if self.state.is_automated() {
            let w = &tick.telemetry.wrench;
            self.max_lat = self.max_lat.max(contact.lateral_force_n);
            self.max_tau = self.max_tau.max(contact.wrench.torque.z.abs());
            self.max_lat_meas = self.max_lat_meas.max(w.lateral_force());
            self.max_tau_meas = self.max_tau_meas.max(w.torque.z.abs());
            self.max_align = self.max_align.max(alignment);
            self.sum_align += alignment;
            self.n_align += 1;
        }
        let current = self.plant.file() + 1 == self.files.len();
        if let Some(f) = self.files.last_mut()
            && current
        {
            f.max_tip_depth_mm = f.max_tip_depth_mm.max(contact.tip_depth_mm);
            if self.dentist.phase() == Phase::Auto {
                f.duration_s = t + DT - self.file_started_s;
            }
        }
        let seen = self.dentist.observe(t, self.state);
        if seen.started {
            self.file_started_s = t;
            self.files.push(FileResult {
                file: self.plant.file_spec().name,
                reached_working_length: false,
                reverses: 0,
                duration_s: 0.0,
                max_tip_depth_mm: 0.0,
            });
        }
        if let Some(i) = seen.next_file {
            self.plant.set_file(i);
            self.registered_true = None;
        }
        if self
            .ticks
            .is_multiple_of(u64::from(self.config.record_every.max(1)))
        {
            let w = &tick.telemetry.wrench;
            let p = truth.patient.translation.vector;
            self.records.push(Record {
                t_s: t,
                state: self.state,
                file: self.plant.file(),
                depth_mm: tick.telemetry.depth_mm,
                tip_depth_mm: contact.tip_depth_mm,
                setpoint_z_n: tick.telemetry.force_setpoint.force.z,
                force_z_n: w.force.z,
                lateral_force_n: w.lateral_force(),
                torque_z_nmm: w.torque.z,
                true_lateral_force_n: contact.lateral_force_n,
                true_torque_z_nmm: contact.wrench.torque.z,
                alignment_mm: alignment,
                alignment_measured_mm: tick.telemetry.alignment_error_mm,
                patient_mm: [p.x, p.y, p.z],
                patient_speed_mm_s: tick.telemetry.patient_speed_mm_s,
                rpm: self.plant.rpm(),
                debris: self.plant.canal().debris(),
            });
        }
        self.ticks += 1;
    }

    fn collect_audit(&mut self) {
        let wf = self.controller.workflow();
        let count = wf.transition_count();
        let new = count.wrapping_sub(self.audit_seen) as usize;
        if new == 0 {
            return;
        }
        let all: Vec<_> = wf.audit().copied().collect();
        let skip = all.len().saturating_sub(new);
        let file = self.plant.file();
        for tr in all.iter().skip(skip) {
            self.audit.push(AuditEntry {
                t_s: tr.at.as_micros() as f64 * 1e-6,
                from: tr.from,
                to: tr.to,
                reason: tr.reason,
                file,
            });
            if tr.to == State::Reverse
                && let Some(f) = self.files.get_mut(file)
            {
                f.reverses += 1;
            }
            if tr.reason == Reason::WorkingLength
                && let Some(f) = self.files.get_mut(file)
            {
                f.reached_working_length = true;
            }
        }
        self.audit_seen = count;
    }

    /// The summary so far.
    pub fn summary(&self) -> Summary {
        let fault = match self.state {
            State::Halted | State::Troubleshooting => self.audit.last().map(|a| a.reason),
            _ => None,
        };
        let all_files = self.files.len() == self.config.files.len()
            && self.files.iter().all(|f| f.reached_working_length);
        Summary {
            success: all_files
                && self.state == State::Idle
                && !self
                    .audit
                    .iter()
                    .any(|a| matches!(a.to, State::Halted | State::Troubleshooting))
                && self.max_lat <= 3.9
                && self.max_tau <= 12.0,
            files: self.files.clone(),
            max_lateral_force_n: self.max_lat,
            max_axial_torque_mnm: self.max_tau,
            max_lateral_force_measured_n: self.max_lat_meas,
            max_axial_torque_measured_mnm: self.max_tau_meas,
            max_alignment_error_mm: self.max_align,
            mean_alignment_error_mm: if self.n_align > 0 {
                self.sum_align / self.n_align as f64
            } else {
                0.0
            },
            volume_before_mm3: self.volume_before,
            volume_after_mm3: self.plant.canal().volume_mm3(),
            length_before_mm: self.config.canal.length_mm,
            length_after_mm: self.plant.canal().length_mm(),
            sim_time_s: self.time_s(),
            final_state: self.state,
            fault,
            ticks: self.ticks,
        }
    }
}
