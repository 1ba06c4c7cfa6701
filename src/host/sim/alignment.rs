//! The Table V experiment (std only): the file statically inserted with 0.2 N while the patient
//! simulator runs the slanted circle, with the paper's three controllers and endoctl's (d).
//!
//! The loop is the one inside [`Controller`](crate::Controller) without the workflow (Table V is
//! not part of the surgical procedure, and its 0.2 N static push is not a workflow state): the
//! library's [`Tracker`], the identified [`GravityModel`](crate::ft::GravityModel) compensation
//! with Eq. 3, the [`Hybrid`] controller of the chosen [`Variant`] and the [`TwistMapper`]
//! (Eq. 1), against the plant of [`sim`](super): arm, patient, PTM and F/T sensors and a straight
//! training canal ([`CanalSpec::training`] without its curve).
//!
//! 1. Settle (`settle_s`, patient still): the admittance pushes the file in until the canal's
//!    wedge answers with 0.2 N.
//! 2. The reference p_ref = true ᴮT_A at the end of the settle phase (the inserted pose).
//! 3. The patient runs [`Motion::table_v`] for `duration_s` (default one full circle).
//! 4. After the first `skip_s` (2 s) of motion, every tick contributes to the means of the
//!    absolute values of the error e (the SE(3) error of [`Hybrid::pose_error`] of the true
//!    ᴮT_A against p_ref: x, y, z in mm and φ, ψ, θ in degrees, in {F}) and of the measured,
//!    compensated wrench on the file in {F} (N, N·mm).
//!
//! # The PTM ([`PtmChoice`])
//! With [`PtmSensorConfig::unit`] set ([`AlignmentConfig::realistic`]) the strings belong to a
//! built unit ([`ptm_unit`](super::ptm_unit)). [`PtmChoice::Nominal`]: the tracker solves with
//! Table I's geometry on the raw readings (the paper's PTM). [`PtmChoice::Calibrated`]: the unit
//! is first calibrated on the bench ([`ptm_bench::calibrate_unit`], streams 1–3 of the seed) and
//! the tracker solves with the calibrated geometry on the readings passed through the
//! calibration's reading model, as [`ControllerConfig::with_ptm_calibration`](crate::ControllerConfig::with_ptm_calibration)
//! makes the controller do.
//!
//! # Variant (d)
//! [`Variant::FeedForward`] gets its feed-forward as the controller forms it: the library's
//! [`FeedForward`] stepped with ᴳT_A = ᴳT_R(q_meas) ᴿT_B p_s (the measured joints' flange pose and
//! the tracker's pose) and the measured file pose ᴳT_R(q_meas) ᴿT_F; no feed-forward on a tick
//! without a pose.

use std::vec::Vec;

use nalgebra::{Isometry3, Vector3};

use super::arm::{Arm, ArmConfig};
use super::bench_params::BenchParams;
use super::canal::{Canal, CanalSpec, ContactConfig, PROTAPER};
use super::patient::Motion;
use super::ptm_bench;
use super::ptm_unit::PtmUnitErrors;
use super::sensors::{FtSensor, FtSensorConfig, PtmSensor, PtmSensorConfig};
use super::surgery::SimError;
use super::{
    CALIBRATION_POSES, GRAVITY_BASE, Q0, canal_at_start, canal_in_anchor, frames, handpiece_load,
    identify_gravity,
};
use crate::ConfigError;
use crate::control::{FeedForward, FeedForwardConfig, Hybrid, HybridConfig, HybridInput, Variant};
use crate::deflection::FileModel;
use crate::ft::Wrench;
use crate::host::rng::Noise;
use crate::meca500::{TwistMapper, TwistMapperConfig, flange_pose};
use crate::ptm::calibration::UnitCalibration;
use crate::ptm::{Geometry, Tracker, TrackerConfig};
use crate::time::Instant;

const DT: f64 = 0.002;

/// Which geometry and reading model the tracker uses (module docs; defined in
/// [`ptm_bench`], shared with the procedure).
pub use super::ptm_bench::PtmChoice;

/// Settings of one run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AlignmentConfig {
    /// Seed.
    pub seed: u64,
    /// Controller (a), (b), (c) or (d).
    pub variant: Variant,
    /// The tracker's geometry and reading model. Default [`PtmChoice::Nominal`];
    /// [`PtmChoice::Calibrated`] needs a built unit ([`PtmSensorConfig::unit`]).
    pub ptm_choice: PtmChoice,
    /// Mean patient speed, mm/s.
    pub speed_mm_s: f64,
    /// Static insertion force, N (the push on the file). Default 0.2 N.
    pub insertion_force_n: f64,
    /// Settle time before the motion, s. Default 2 s.
    pub settle_s: f64,
    /// Motion time, s. Default one full circle, 2π · 20 mm / speed.
    pub duration_s: f64,
    /// Motion time excluded from the means, s. Default 2 s.
    pub skip_s: f64,
    /// Arm.
    pub arm: ArmConfig,
    /// PTM sensor.
    pub ptm: PtmSensorConfig,
    /// F/T sensor.
    pub ft: FtSensorConfig,
    /// Contact.
    pub contact: ContactConfig,
    /// Ticks between trace samples (≥ 1). Default 25 (20 Hz).
    pub trace_every: u32,
    /// Distance of the patient simulator's rotation pivot beyond the canal entrance along the
    /// canal axis, mm (the Stewart platform's centre; [`Motion::table_v`]). Default 30 mm.
    pub pivot_mm: f64,
    /// Phases of the patient simulator's roll, pitch and yaw sinusoids, degrees
    /// ([`Motion::table_v_bench`]). Default 0, 120°, 240°.
    pub rotation_phase_deg: [f64; 3],
    /// Spin of the file during the test, rpm (> 0 forward). Default 0.
    pub spin_rpm: f64,
    /// Handpiece vibration: standard deviation of a lateral force on the file, per axis of {F}
    /// and per tick, N (the motor and gear mesh run far above the loop's Nyquist rate, so the
    /// sampled vibration is white). Default 0.
    pub vibration_n: f64,
    /// Where that force acts: distance below the origin of {F} along +z, mm. Default 0.
    pub vibration_lever_mm: f64,
    /// The feed-forward estimator of (d). Default [`FeedForwardConfig::default`] (the
    /// controller's).
    pub feedforward: FeedForwardConfig<f64>,
}

impl AlignmentConfig {
    /// The defaults above.
    ///
    /// ```
    /// use endoctl::control::Variant;
    /// let c = endoctl::host::sim::alignment::AlignmentConfig::new(1, Variant::Hybrid, 2.5);
    /// assert!((c.duration_s - 50.265).abs() < 1e-3);
    /// ```
    pub fn new(seed: u64, variant: Variant, speed_mm_s: f64) -> Self {
        Self {
            seed,
            variant,
            ptm_choice: PtmChoice::Nominal,
            speed_mm_s,
            insertion_force_n: 0.2,
            settle_s: 2.0,
            duration_s: core::f64::consts::TAU * 20.0 / speed_mm_s,
            skip_s: 2.0,
            arm: ArmConfig::default(),
            ptm: PtmSensorConfig::default(),
            ft: FtSensorConfig::default(),
            contact: ContactConfig::default(),
            trace_every: 25,
            pivot_mm: 30.0,
            rotation_phase_deg: [0.0, 120.0, 240.0],
            spin_rpm: 0.0,
            vibration_n: 0.0,
            vibration_lever_mm: 0.0,
            feedforward: FeedForwardConfig::default(),
        }
    }

    /// [`new`](Self::new) on the realistic plant: the Table V bench's identified constants
    /// ([`BenchParams::identified`], docs/table-v-bench.md), and strings that belong to a built
    /// PTM unit with the default error magnitudes ([`PtmUnitErrors::default`], drawn from the
    /// seed), tracked as `ptm_choice` says.
    ///
    /// ```
    /// use endoctl::control::Variant;
    /// use endoctl::host::sim::alignment::{AlignmentConfig, PtmChoice};
    /// let c = AlignmentConfig::realistic(1, Variant::FeedForward, 2.0, PtmChoice::Calibrated);
    /// assert!(c.ptm.unit.is_some());
    /// ```
    pub fn realistic(seed: u64, variant: Variant, speed_mm_s: f64, ptm_choice: PtmChoice) -> Self {
        let mut c = Self::new(seed, variant, speed_mm_s);
        c.apply_bench(&BenchParams::identified());
        c.ptm.unit = Some(PtmUnitErrors::default());
        c.ptm_choice = ptm_choice;
        c
    }

    /// Checks the run's own settings (the sensors', arm's and contact's are checked where they
    /// are built): speed, force and times finite and positive where they must be, the skip
    /// shorter than the motion, the pivot, phases, spin, vibration and lever finite and the last
    /// three ≥ 0. [`run`] calls it first; a bad field is [`ConfigError::Invalid`] naming it (F14).
    ///
    /// ```
    /// use endoctl::control::Variant;
    /// use endoctl::host::sim::alignment::AlignmentConfig;
    /// let mut c = AlignmentConfig::new(1, Variant::Hybrid, 2.5);
    /// assert!(c.validate().is_ok());
    /// c.skip_s = c.duration_s;
    /// assert!(c.validate().is_err());
    /// assert!(AlignmentConfig::new(1, Variant::Hybrid, 0.0).validate().is_err());
    /// let mut c = AlignmentConfig::new(1, Variant::Hybrid, 2.5);
    /// c.rotation_phase_deg[1] = f64::NAN;
    /// let e = c.validate().unwrap_err();
    /// assert!(format!("{e:?}").contains("alignment.rotation_phase_deg"), "{e:?}");
    /// ```
    pub fn validate(&self) -> Result<(), SimError> {
        let positive = |x: f64| x.is_finite() && x > 0.0;
        let non_negative = |x: f64| x.is_finite() && x >= 0.0;
        let checks: [(&'static str, bool); 11] = [
            ("alignment.speed_mm_s", positive(self.speed_mm_s)),
            (
                "alignment.insertion_force_n",
                positive(self.insertion_force_n),
            ),
            ("alignment.settle_s", non_negative(self.settle_s)),
            ("alignment.duration_s", positive(self.duration_s)),
            (
                "alignment.skip_s",
                non_negative(self.skip_s) && self.skip_s < self.duration_s,
            ),
            ("alignment.trace_every", self.trace_every >= 1),
            ("alignment.pivot_mm", self.pivot_mm.is_finite()),
            (
                "alignment.rotation_phase_deg",
                crate::num::all_finite(self.rotation_phase_deg.iter()),
            ),
            ("alignment.spin_rpm", non_negative(self.spin_rpm)),
            ("alignment.vibration_n", non_negative(self.vibration_n)),
            (
                "alignment.vibration_lever_mm",
                non_negative(self.vibration_lever_mm),
            ),
        ];
        match checks.iter().find(|(_, ok)| !ok) {
            Some(&(field, _)) => Err(SimError::Config(ConfigError::Invalid { field })),
            None => Ok(()),
        }
    }

    /// Writes the bench's plant constants ([`BenchParams`]) into this run's contact, motion
    /// pivot and phases, spin and vibration.
    ///
    /// ```
    /// use endoctl::control::Variant;
    /// use endoctl::host::sim::{alignment::AlignmentConfig, bench::BenchParams};
    /// let mut c = AlignmentConfig::new(1, Variant::Hybrid, 2.5);
    /// c.apply_bench(&BenchParams::identified());
    /// assert_eq!((c.pivot_mm, c.spin_rpm), (-12.438, 150.0));
    /// assert_eq!(c.rotation_phase_deg, [217.03, 127.38, 250.18]);
    /// c.apply_bench(&BenchParams::soft());
    /// assert_eq!(c, AlignmentConfig::new(1, Variant::Hybrid, 2.5));
    /// ```
    pub fn apply_bench(&mut self, b: &BenchParams) {
        self.contact.lateral_stiffness = b.lateral_stiffness;
        self.contact.mount_compliance_mm_per_n = b.mount_compliance_mm_per_n;
        self.contact.axial_compliance_mm_per_n = b.axial_compliance_mm_per_n;
        self.contact.runout_mm = b.runout_mm;
        self.contact.cutting_torque = b.cutting_torque;
        self.pivot_mm = b.pivot_mm;
        self.rotation_phase_deg = b.rotation_phase_deg;
        self.spin_rpm = b.spin_rpm;
        self.vibration_n = b.vibration_n;
        self.vibration_lever_mm = b.vibration_lever_mm;
    }
}

/// One trace sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AlignSample {
    /// Time since the motion started, s.
    pub t_s: f64,
    /// Error e: x, y, z (mm), φ, ψ, θ (degrees), in {F}.
    pub error: [f64; 6],
    /// Measured force on the file in {F}, N.
    pub force_n: [f64; 3],
    /// Patient displacement in {P0}, mm.
    pub patient_mm: [f64; 3],
}

/// The outcome of one run (means of absolute values after the skip).
#[derive(Clone, Debug, PartialEq)]
pub struct AlignmentResult {
    /// 'a', 'b', 'c' or 'd'.
    pub controller: char,
    /// The tracker's PTM.
    pub ptm: PtmChoice,
    /// The calibration the tracker used ([`PtmChoice::Calibrated`]).
    pub calibration: Option<UnitCalibration<f64>>,
    /// Mean patient speed, mm/s.
    pub speed_mm_s: f64,
    /// Mean |e_x|, |e_y|, |e_z|, mm.
    pub e_mm: [f64; 3],
    /// Mean |e_φ|, |e_ψ|, |e_θ|, degrees.
    pub e_deg: [f64; 3],
    /// Mean |f_x|, |f_y|, |f_z|, N.
    pub f_n: [f64; 3],
    /// Mean |τ_x|, |τ_y|, |τ_z|, mN·m.
    pub tau_mnm: [f64; 3],
    /// Largest lateral error √(e_x² + e_y²) after the skip, mm.
    pub max_lateral_mm: f64,
    /// Depth of the file tip at the end of the settle phase, mm.
    pub inserted_depth_mm: f64,
    /// Ticks in which a block refused (the command was zero); 0 in a healthy run.
    pub refused_ticks: u64,
    /// Trace.
    pub trace: Vec<AlignSample>,
}

/// Runs one Table V cell.
///
/// ```
/// use endoctl::control::Variant;
/// use endoctl::host::sim::alignment::{AlignmentConfig, run};
/// let mut c = AlignmentConfig::new(1, Variant::Hybrid, 2.5);
/// c.duration_s = 3.0;
/// c.skip_s = 1.0;
/// let r = run(&c).unwrap();
/// assert_eq!(r.controller, 'c');
/// assert!(r.e_mm[0] < 1.0);
/// ```
pub fn run(config: &AlignmentConfig) -> Result<AlignmentResult, SimError> {
    config.validate()?;
    let mut noise = Noise::new(config.seed);
    // Its own stream: a run without vibration draws exactly what it drew before.
    let mut vibration = Noise::stream(config.seed, 0x76_69_62);
    let geometry = Geometry::<f64>::posterior();
    let fr = frames();
    let mut spec = CanalSpec::training();
    spec.curve_radius_mm = f64::INFINITY;
    let mut canal = Canal::new(spec, config.contact, &mut noise);
    let mut ptm = PtmSensor::new(config.ptm, &geometry, None, &mut noise);
    let calibration =
        ptm_bench::calibration_for(config.ptm_choice, ptm.unit(), &geometry, config.seed)
            .map_err(SimError::PtmCalibration)?;
    let tracker_geometry = calibration.map_or(geometry, |c| c.geometry);
    let mut ft = FtSensor::new(config.ft, handpiece_load().map_err(SimError::Gravity)?);
    let gravity = identify_gravity(&mut ft, &CALIBRATION_POSES, 200, &mut noise)
        .map_err(SimError::Gravity)?;
    let mut tracker = Tracker::new(
        tracker_geometry,
        TrackerConfig::default(),
        tracker_geometry.nominal_pose(),
    )
    .map_err(|e| SimError::Config(crate::ConfigError::Ptm(e)))?;
    let mut params = HybridConfig::table_ii(config.variant);
    params.file_in_base = fr.file_in_base();
    params.feedforward = config.feedforward;
    let mut hybrid =
        Hybrid::new(params).map_err(|e| SimError::Config(crate::ConfigError::Control(e)))?;
    let mut feedforward = FeedForward::new(&params.feedforward, 1.0 / DT)
        .map_err(|e| SimError::Config(crate::ConfigError::Control(e)))?;
    let mapper = TwistMapper::new(&TwistMapperConfig::new(fr.file_in_flange))
        .map_err(|e| SimError::Config(crate::ConfigError::Kinematics(e)))?;
    let file_model = FileModel::<f64>::protaper_s1();
    let file = PROTAPER[0];
    let mut arm = Arm::new(config.arm, Q0);
    let motion = Motion::table_v_bench(
        config.speed_mm_s,
        config.pivot_mm,
        config.rotation_phase_deg,
    );
    let g_base = Vector3::from(GRAVITY_BASE);
    let desired = Wrench::new(
        Vector3::new(0.0, 0.0, -config.insertion_force_n),
        Vector3::zeros(),
    );

    let settle_ticks = (config.settle_s / DT).round() as u64;
    let total = settle_ticks + (config.duration_s / DT).round() as u64;
    let mut registered = None;
    let mut reference: Option<Isometry3<f64>> = None;
    let mut sums = [0.0; 12];
    let mut n = 0u64;
    let mut max_lateral: f64 = 0.0;
    let mut inserted_depth = 0.0;
    let mut refused = 0u64;
    let mut trace = Vec::new();
    let mut prev_p_f: Option<Isometry3<f64>> = None;
    for k in 0..total {
        let t_motion = (k as f64 - settle_ticks as f64) * DT;
        let offset = if t_motion > 0.0 {
            motion.offset(t_motion)
        } else {
            Isometry3::identity()
        };
        let q = arm.joints();
        let g_r = flange_pose(&q);
        let g_f = g_r * fr.file_in_flange;
        let g_p = canal_at_start() * offset;
        let p_f = g_p.inverse() * g_f;
        let twist_rpm = prev_p_f.map_or(0.0, |prev: Isometry3<f64>| {
            (prev.rotation.inverse() * p_f.rotation).scaled_axis().z / DT * 60.0
                / core::f64::consts::TAU
        });
        prev_p_f = Some(p_f);
        canal.advance_spin(config.spin_rpm, DT);
        let mut contact = canal.contact(&file, &p_f, config.spin_rpm + twist_rpm);
        if config.vibration_n != 0.0 {
            let f = Vector3::new(vibration.normal(), vibration.normal(), 0.0) * config.vibration_n;
            let r = Vector3::new(0.0, 0.0, config.vibration_lever_mm);
            contact.wrench = Wrench::new(
                contact.wrench.force + f,
                contact.wrench.torque + r.cross(&f),
            );
        }
        let r_gs = (g_f * fr.sensor_in_file).rotation;
        let raw = ft.read(
            &contact.wrench.to_frame(&fr.sensor_in_file.inverse()),
            &r_gs,
            &mut noise,
        );
        let b_a = (g_r * fr.base_in_flange).inverse() * g_p * canal_in_anchor().inverse();
        let strings = ptm.read_pose(&b_a, k as f64 * DT, &mut noise);
        let q_meas = arm.measure(&mut noise);
        // Controller blocks.
        let lengths = match &calibration {
            None => Ok(strings),
            Some(cal) => cal.reading.lengths(&strings),
        };
        let pose = lengths.ok().and_then(|l| {
            if registered.is_none() {
                tracker.register(&l).ok().map(|e| e.pose)
            } else {
                tracker.update(&l).ok().map(|e| e.pose)
            }
        });
        if registered.is_none() {
            registered = pose;
        }
        let r_gs_meas = (flange_pose(&q_meas) * fr.file_in_flange * fr.sensor_in_file).rotation;
        let wrench = gravity
            .compensate_oriented(&raw, &r_gs_meas, &g_base)
            .ok()
            .map(|w| w.to_frame(&fr.sensor_in_file));
        // (d): the feed-forward from ᴳT_A = ᴳT_R(q_meas) ᴿT_B p_s, as the controller forms it.
        let ff = match (config.variant, pose.as_ref()) {
            (Variant::FeedForward, Some(p_s)) => {
                let g_r_meas = flange_pose(&q_meas);
                let g_a = g_r_meas * fr.base_in_flange * p_s;
                let at = Instant::from_micros(k.saturating_mul(2_000));
                feedforward
                    .step(at, Some(&g_a), &(g_r_meas * fr.file_in_flange))
                    .ok()
            }
            _ => None,
        };
        let mut command = None;
        if let (Some(w), Some(p_d)) = (wrench.as_ref(), registered.as_ref()) {
            let input = HybridInput {
                pose: pose.as_ref(),
                registered: Some(p_d),
                wrench: w,
                desired: &desired,
                file: &file_model,
                feedforward: ff.as_ref(),
            };
            if let Ok(h) = hybrid.step(&input)
                && let Ok(j) = mapper.joint_velocities(&q_meas, &h.command)
            {
                command = Some(j.qd_rad_s);
            }
        }
        if command.is_none() {
            refused += 1;
        }
        arm.command(Some(command.unwrap_or([0.0; 6])));
        arm.advance(DT);
        // Metrics.
        if k + 1 == settle_ticks {
            reference = Some(b_a);
            inserted_depth = contact.tip_depth_mm;
        }
        if let Some(p_ref) = reference.as_ref()
            && t_motion >= 0.0
        {
            let e = hybrid.pose_error(&b_a, p_ref);
            let w_e = Vector3::new(e.x, e.y, e.z);
            let r_e = e.fixed_rows::<3>(3).into_owned();
            let err = [
                w_e.x,
                w_e.y,
                w_e.z,
                r_e.x.to_degrees(),
                r_e.y.to_degrees(),
                r_e.z.to_degrees(),
            ];
            let w = wrench.unwrap_or_else(Wrench::zero);
            if t_motion >= config.skip_s {
                let vals = [
                    err[0], err[1], err[2], err[3], err[4], err[5], w.force.x, w.force.y,
                    w.force.z, w.torque.x, w.torque.y, w.torque.z,
                ];
                for (s, v) in sums.iter_mut().zip(vals) {
                    *s += v.abs();
                }
                n += 1;
                max_lateral = max_lateral.max((e.x * e.x + e.y * e.y).sqrt());
            }
            if k % u64::from(config.trace_every.max(1)) == 0 {
                let p = offset.translation.vector;
                trace.push(AlignSample {
                    t_s: t_motion,
                    error: err,
                    force_n: [w.force.x, w.force.y, w.force.z],
                    patient_mm: [p.x, p.y, p.z],
                });
            }
        }
    }
    let m = |i: usize| sums.get(i).copied().unwrap_or(0.0) / (n.max(1) as f64);
    Ok(AlignmentResult {
        controller: config.variant.label(),
        ptm: config.ptm_choice,
        calibration,
        speed_mm_s: config.speed_mm_s,
        e_mm: [m(0), m(1), m(2)],
        e_deg: [m(3), m(4), m(5)],
        f_n: [m(6), m(7), m(8)],
        tau_mnm: [m(9), m(10), m(11)],
        max_lateral_mm: max_lateral,
        inserted_depth_mm: inserted_depth,
        refused_ticks: refused,
        trace,
    })
}
