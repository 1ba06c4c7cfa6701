//! The physical world around the arm (std only): the patient, the canal, the PTM strings, the
//! F/T sensor, the file in the handpiece and the handpiece motor, without the arm, the
//! controller or the dentist.
//!
//! [`Surgery`](super::surgery::Surgery) composes it with the simulated [`Arm`](super::arm::Arm),
//! the [`Controller`](crate::Controller) and the scripted [`Dentist`](super::dentist::Dentist);
//! a digital twin can drive it from any other source of joints (a protocol simulator's robot
//! model) and of motor commands (a simulated I/O board), in real time.
//!
//! # One tick
//! 1. [`Plant::truth`]`(t, q)`: the true poses for the arm's joints `q` at time `t` (the patient
//!    moved by its motion and jerks, the file in the canal ᴾT_F, the PTM pose ᴮT_A) and the
//!    canal's quasi-static contact for the file spinning at the motor's speed plus the twist of
//!    the file about its axis since the previous tick. The result ([`Truth`]) may be altered
//!    before it is read (an injected torque spike adds to its τ_z).
//! 2. [`Plant::sense`]`(truth, hand, noise)`: the sensors read that truth plus the hand's
//!    wrench on the file: the F/T sensor (contact + hand + the handpiece's gravity and offsets,
//!    noise, resolution, saturation) first, then the six strings (bias, noise, end stops,
//!    slack, quantization), in this order of random draws.
//! 3. [`Plant::advance`]`(dt, target_rpm)`: the motor follows the signed target with a 30 ms
//!    time constant, then the spinning file cuts dentin at the truth's tip depth for `dt`.
//!
//! The twist term of step 1 divides the file's rotation about its axis since the previous
//! [`truth`](Plant::truth) by the `dt` of the last [`advance`](Plant::advance) (the period
//! between two ticks; [`TICK_US`] before the first).
//!
//! # Random draws
//! [`Plant::new`] draws, in this order, the random patient path (if any), the canal's hardness
//! and the strings' biases (then the built PTM unit, if
//! [`PtmSensorConfig::unit`](super::sensors::PtmSensorConfig::unit) asks for one);
//! [`Plant::identify_gravity`] then draws the calibration readings. A
//! [`Surgery`](super::surgery::Surgery) makes exactly these draws from its seed before it builds
//! the controller, so a twin seeded alike starts from the same world.

use std::vec::Vec;

use nalgebra::{Isometry3, Vector3};

use super::canal::{Canal, CanalSpec, Contact, ContactConfig, FileSpec, PROTAPER};
use super::patient::{Jerk, Motion};
use super::ptm_unit::PtmUnit;
use super::sensors::{FtSensor, FtSensorConfig, PtmSensor, PtmSensorConfig, Slack};
use super::{
    CALIBRATION_POSES, FILE_TIP_MM, Q0, TICK_US, canal_at_start, canal_in_anchor, frames,
    handpiece_load, identify_gravity,
};
use crate::ft::{GravityError, GravityModel, Wrench};
use crate::host::rng::Noise;
use crate::meca500::{TwistMapper, TwistMapperConfig, flange_pose};
use crate::ptm::{Geometry, STRINGS};
use crate::workflow::{Direction, Handpiece};

/// Time constant of the handpiece motor's speed ramp, s.
pub const MOTOR_TIME_CONSTANT_S: f64 = 0.03;

/// Which patient motion.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum MotionKind {
    /// No motion.
    Still,
    /// Table VI: smooth random motion in a cube.
    Random {
        /// Cube edge, mm.
        cube_mm: f64,
        /// Mean speed, mm/s.
        mean_speed_mm_s: f64,
    },
    /// Table V: the slanted circle at this speed (mm/s).
    Circle(f64),
}

/// The world's settings ([`SurgeryConfig::plant`](super::surgery::SurgeryConfig::plant) takes
/// them from a procedure's).
#[derive(Clone, Debug, PartialEq)]
pub struct PlantConfig {
    /// Files in order; [`Plant::set_file`] picks one.
    pub files: Vec<FileSpec>,
    /// The canal.
    pub canal: CanalSpec,
    /// Contact parameters.
    pub contact: ContactConfig,
    /// Patient motion.
    pub motion: MotionKind,
    /// How long the random motion must last, s (a procedure's time limit).
    pub horizon_s: f64,
    /// Sudden movements.
    pub jerks: Vec<Jerk>,
    /// A string that comes loose.
    pub slack: Option<Slack>,
    /// PTM strings.
    pub ptm: PtmSensorConfig,
    /// F/T sensor.
    pub ft: FtSensorConfig,
}

/// The true state of one tick ([`Plant::truth`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Truth {
    /// Time, s.
    pub t_s: f64,
    /// The patient's motion D(t) = ᴾ⁰T_P, jerks included (translation in mm, in {P0}).
    pub patient: Isometry3<f64>,
    /// ᴳT_F: the file frame in the robot base.
    pub file_in_base: Isometry3<f64>,
    /// ᴾT_F: the file frame in the canal frame (what the dentist aligns).
    pub file_in_canal: Isometry3<f64>,
    /// ᴮT_A: the bite-block anchor in the PTM base (what the strings measure).
    pub anchor_in_ptm: Isometry3<f64>,
    /// The canal's contact on the file (wrench in {F}, tip depth, lateral force, orifice
    /// offset).
    pub contact: Contact,
}

/// The sensors' outputs for one [`Truth`] ([`Plant::sense`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Readings {
    /// String lengths, mm (s1 … s6).
    pub strings: [f64; STRINGS],
    /// The F/T reading in {S} (N, N·mm), gravity and offsets included.
    pub raw: Wrench<f64>,
    /// Whether a channel of that reading was beyond the sensor's range.
    pub saturated: bool,
    /// The truth that was read.
    pub truth: Truth,
}

/// The simulated world around the arm (module docs).
#[derive(Clone, Debug)]
pub struct Plant {
    geometry: Geometry<f64>,
    files: Vec<FileSpec>,
    file: usize,
    canal: Canal,
    motion: Motion,
    jerks: Vec<Jerk>,
    ptm: PtmSensor,
    ft: FtSensor,
    rpm: f64,
    prev_file_in_canal: Option<Isometry3<f64>>,
    last_dt_s: f64,
    tip_depth_mm: f64,
}

impl Plant {
    /// The world of `config` at t = 0 (the PTM geometry is
    /// [`Geometry::posterior`]), drawing from `noise` in the order of the module docs; the first
    /// file is in the handpiece, the motor stopped. An error only if the handpiece's load
    /// ([`handpiece_load`]) were invalid.
    ///
    /// ```
    /// use endoctl::host::{rng::Noise, sim::{plant::Plant, surgery::SurgeryConfig}};
    /// let plant = Plant::new(&SurgeryConfig::new(1).plant(), &mut Noise::new(1)).unwrap();
    /// assert_eq!(plant.file_spec().name, "S1");
    /// assert_eq!(plant.rpm(), 0.0);
    /// ```
    pub fn new(config: &PlantConfig, noise: &mut Noise) -> Result<Self, GravityError> {
        let geometry = Geometry::<f64>::posterior();
        let motion = match config.motion {
            MotionKind::Still => Motion::Still,
            MotionKind::Random {
                cube_mm,
                mean_speed_mm_s,
            } => Motion::random(cube_mm, mean_speed_mm_s, config.horizon_s, noise),
            MotionKind::Circle(v) => Motion::table_v(v),
        };
        let canal = Canal::new(config.canal, config.contact, noise);
        let ptm = PtmSensor::new(config.ptm, &geometry, config.slack, noise);
        let ft = FtSensor::new(config.ft, handpiece_load()?);
        Ok(Self {
            geometry,
            files: config.files.clone(),
            file: 0,
            canal,
            motion,
            jerks: config.jerks.clone(),
            ptm,
            ft,
            rpm: 0.0,
            prev_file_in_canal: None,
            last_dt_s: TICK_US as f64 * 1e-6,
            tip_depth_mm: 0.0,
        })
    }

    /// Identifies the handpiece's gravity and offsets from this plant's F/T sensor the way a
    /// user would before surgery ([`identify_gravity`] over [`CALIBRATION_POSES`], 200 readings
    /// each): the model a controller is given.
    pub fn identify_gravity(
        &mut self,
        noise: &mut Noise,
    ) -> Result<GravityModel<f64>, GravityError> {
        identify_gravity(&mut self.ft, &CALIBRATION_POSES, 200, noise)
    }

    /// The true state at `t_s` with the arm at joints `q_rad` (module docs, step 1).
    pub fn truth(&mut self, t_s: f64, q_rad: &[f64; 6]) -> Truth {
        let fr = frames();
        let g_r = flange_pose(q_rad);
        let g_f = g_r * fr.file_in_flange;
        let patient = self.motion.offset_with(t_s, &self.jerks);
        let g_p = canal_at_start() * patient;
        let p_f = g_p.inverse() * g_f;
        let twist_rpm = match self.prev_file_in_canal {
            Some(prev) => {
                let d = (prev.rotation.inverse() * p_f.rotation).scaled_axis();
                d.z / self.last_dt_s * 60.0 / core::f64::consts::TAU
            }
            None => 0.0,
        };
        self.prev_file_in_canal = Some(p_f);
        let file = self.file_spec();
        let contact = self.canal.contact(&file, &p_f, self.rpm + twist_rpm);
        self.tip_depth_mm = contact.tip_depth_mm;
        let b_a = (g_r * fr.base_in_flange).inverse() * g_p * canal_in_anchor().inverse();
        Truth {
            t_s,
            patient,
            file_in_base: g_f,
            file_in_canal: p_f,
            anchor_in_ptm: b_a,
            contact,
        }
    }

    /// The sensors' readings of `truth` with the hand's wrench `hand` on the file (in {F} about
    /// its origin) added to the contact's (module docs, step 2).
    pub fn sense(&mut self, truth: Truth, hand: Wrench<f64>, noise: &mut Noise) -> Readings {
        let fr = frames();
        let contact = &truth.contact;
        let on_tool_f = Wrench::new(
            contact.wrench.force + hand.force,
            contact.wrench.torque + hand.torque,
        );
        let on_tool_s = on_tool_f.to_frame(&fr.sensor_in_file.inverse());
        let r_gs = (truth.file_in_base * fr.sensor_in_file).rotation;
        let raw = self.ft.read(&on_tool_s, &r_gs, noise);
        let strings = self.ptm.read_pose(&truth.anchor_in_ptm, truth.t_s, noise);
        Readings {
            strings,
            raw,
            saturated: self.ft.saturated(),
            truth,
        }
    }

    /// Advances the motor toward `target_rpm` (signed: < 0 reversed; see [`motor_target_rpm`])
    /// with the 30 ms ramp, then the file cuts dentin for `dt_s` at the tip depth of the last
    /// [`truth`](Self::truth) (module docs, step 3).
    pub fn advance(&mut self, dt_s: f64, target_rpm: f64) {
        self.rpm += (target_rpm - self.rpm) * (dt_s / MOTOR_TIME_CONSTANT_S).min(1.0);
        if self.rpm.abs() < 0.5 && target_rpm == 0.0 {
            self.rpm = 0.0;
        }
        let file = self.file_spec();
        self.canal.cut(&file, self.tip_depth_mm, self.rpm, dt_s);
        self.last_dt_s = dt_s;
    }

    /// Puts file `index` (into [`PlantConfig::files`]) in the handpiece; past the end, the last.
    pub fn set_file(&mut self, index: usize) {
        self.file = index;
    }

    /// Index of the file in the handpiece.
    pub fn file(&self) -> usize {
        self.file
    }

    /// The file in the handpiece (the last one past the end; ProTaper S1 if there are none).
    pub fn file_spec(&self) -> FileSpec {
        self.files
            .get(self.file)
            .or(self.files.last())
            .copied()
            .unwrap_or(PROTAPER[0])
    }

    /// A sudden patient movement from now on (an injected jerk or drift).
    pub fn push_jerk(&mut self, jerk: Jerk) {
        self.jerks.push(jerk);
    }

    /// Handpiece speed now, rpm (signed).
    pub fn rpm(&self) -> f64 {
        self.rpm
    }

    /// The true tip depth of the last [`truth`](Self::truth), mm.
    pub fn tip_depth_mm(&self) -> f64 {
        self.tip_depth_mm
    }

    /// The canal.
    pub fn canal(&self) -> &Canal {
        &self.canal
    }

    /// The PTM geometry the strings are mounted on (the controller's too).
    pub fn geometry(&self) -> &Geometry<f64> {
        &self.geometry
    }

    /// The built PTM unit the strings belong to, if [`PtmSensorConfig::unit`] asked for one.
    pub fn ptm_unit(&self) -> Option<&PtmUnit> {
        self.ptm.unit()
    }
}

/// The signed motor speed a handpiece command asks for, rpm: +rpm forward, −rpm reversed, 0
/// when disabled.
///
/// ```
/// use endoctl::host::sim::plant::motor_target_rpm;
/// use endoctl::workflow::{Direction, Handpiece};
/// let h = Handpiece { rpm: 300.0, direction: Direction::Reverse, enabled: true };
/// assert_eq!(motor_target_rpm(&h), -300.0);
/// ```
pub fn motor_target_rpm(handpiece: &Handpiece<f64>) -> f64 {
    if handpiece.enabled {
        match handpiece.direction {
            Direction::Forward => handpiece.rpm,
            Direction::Reverse => -handpiece.rpm,
        }
    } else {
        0.0
    }
}

/// Joints that put the file at `offset_mm` (in {P0} axes) from the registered relation, the
/// canal frame at t = 0 ([`canal_at_start`]): twenty Newton steps on the arm's Jacobian from
/// [`Q0`] ([`Q0`] itself if the mapper fails).
///
/// ```
/// use endoctl::host::sim::{Q0, plant::joints_at_offset};
/// let q = joints_at_offset(endoctl::nalgebra::Vector3::zeros());
/// assert!(q.iter().zip(&Q0).all(|(a, b)| (a - b).abs() < 1e-9));
/// ```
pub fn joints_at_offset(offset_mm: Vector3<f64>) -> [f64; 6] {
    let fr = frames();
    let target = canal_at_start()
        * Isometry3::translation(offset_mm.x, offset_mm.y, offset_mm.z)
        * Isometry3::translation(0.0, 0.0, -FILE_TIP_MM);
    let mut q = Q0;
    for _ in 0..20 {
        let g_f = flange_pose(&q) * fr.file_in_flange;
        let e = g_f.inverse() * target;
        let twist = nalgebra::Vector6::new(
            e.translation.vector.x,
            e.translation.vector.y,
            e.translation.vector.z,
            e.rotation.scaled_axis().x,
            e.rotation.scaled_axis().y,
            e.rotation.scaled_axis().z,
        );
        let Ok(mapper) = TwistMapper::new(&TwistMapperConfig::new(fr.file_in_flange)) else {
            return Q0;
        };
        match mapper.joint_velocities(&q, &twist) {
            Ok(j) => {
                for (qi, d) in q.iter_mut().zip(j.qd_rad_s) {
                    *qi += d;
                }
            }
            Err(_) => return Q0,
        }
    }
    q
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::host::sim::surgery::SurgeryConfig;

    fn still(bias_mm: f64) -> PlantConfig {
        let mut c = SurgeryConfig::new(5).plant();
        c.motion = MotionKind::Still;
        c.ptm.bias_mm = bias_mm;
        c
    }

    #[test]
    fn at_the_registered_pose_the_strings_read_the_geometry_within_noise() {
        let c = still(0.0);
        let mut noise = Noise::new(5);
        let mut plant = Plant::new(&c, &mut noise).unwrap();
        let nominal = plant
            .geometry()
            .string_lengths(&plant.geometry().nominal_pose());
        for k in 0..50 {
            let t = f64::from(k) * 0.002;
            let truth = plant.truth(t, &Q0);
            assert!(truth.contact.tip_depth_mm.abs() < 1e-6, "{truth:?}");
            assert!(truth.contact.orifice_offset_mm < 1e-6);
            assert!(truth.contact.lateral_force_n < 1e-9);
            assert!(truth.patient.translation.vector.norm() < 1e-12);
            let r = plant.sense(truth, Wrench::zero(), &mut noise);
            // 5σ of the 3.3 µm noise, plus the quantum.
            for (s, l) in r.strings.iter().zip(&nominal) {
                assert!(
                    (s - l).abs() < 5.0 * c.ptm.noise_mm + c.ptm.quantum_mm,
                    "{s} {l}"
                );
            }
            assert!(!r.saturated);
            plant.advance(0.002, 0.0);
        }
    }

    #[test]
    fn a_built_unit_is_read_in_place_of_the_bias_model_and_drawn_after_the_biases() {
        use crate::host::sim::ptm_unit::{PtmUnit, PtmUnitErrors};
        let mut c = still(0.1);
        c.ptm.unit = Some(PtmUnitErrors::default());
        let (mut n1, mut n2) = (Noise::new(5), Noise::new(5));
        let mut plant = Plant::new(&c, &mut n1).unwrap();
        let plain = Plant::new(&still(0.1), &mut n2).unwrap();
        // The same draws up to the biases, then the unit's from the same stream.
        let unit = *plant.ptm.unit().unwrap();
        assert_eq!(
            unit,
            PtmUnit::draw(plant.geometry(), &PtmUnitErrors::default(), 0, &mut n2)
        );
        assert!(plain.ptm.unit().is_none());
        let truth = plant.truth(0.0, &Q0);
        let r = plant.sense(truth, Wrench::zero(), &mut n1);
        let model = unit.reading_of(&unit.true_lengths(&truth.anchor_in_ptm));
        for (s, m) in r.strings.iter().zip(&model) {
            // The unit's noise (5σ) and the quantum.
            assert!((s - m).abs() < 5.0 * 0.0033 + c.ptm.quantum_mm, "{s} {m}");
        }
    }

    #[test]
    fn the_f_t_sensor_reads_the_hand_on_top_of_the_handpiece_load() {
        let c = still(0.1);
        let mut noise = Noise::new(6);
        let mut plant = Plant::new(&c, &mut noise).unwrap();
        let truth = plant.truth(0.0, &Q0);
        let free = plant.sense(truth, Wrench::zero(), &mut noise).raw;
        let push = Wrench::new(Vector3::new(0.0, 0.0, 2.0), Vector3::zeros());
        let pushed = plant.sense(truth, push, &mut noise).raw;
        // {S} has the flange's axes, like {F}: +2 N along z, within the noise and resolution.
        assert!(
            (pushed.force.z - free.force.z - 2.0).abs() < 0.05,
            "{free:?} {pushed:?}"
        );
        assert!((pushed.force.x - free.force.x).abs() < 0.05);
    }

    #[test]
    fn the_motor_follows_a_higher_target_with_a_30_ms_time_constant() {
        let mut noise = Noise::new(7);
        let mut plant = Plant::new(&still(0.1), &mut noise).unwrap();
        plant.advance(0.002, 300.0);
        assert!((plant.rpm() - 20.0).abs() < 1e-9, "{}", plant.rpm());
        for _ in 1..15 {
            plant.advance(0.002, 300.0);
        }
        // After one time constant (15 ticks of 2 ms): 1 − (14/15)¹⁵ ≈ 64.5 % (1 − 1/e = 63.2 %).
        let frac = plant.rpm() / 300.0;
        assert!((0.62..0.66).contains(&frac), "{frac}");
        for _ in 0..200 {
            plant.advance(0.002, 300.0);
        }
        assert!((plant.rpm() - 300.0).abs() < 1e-3);
        for _ in 0..200 {
            plant.advance(0.002, 0.0);
        }
        assert_eq!(plant.rpm(), 0.0);
        for _ in 0..200 {
            plant.advance(0.002, -300.0);
        }
        assert!((plant.rpm() + 300.0).abs() < 1e-3);
    }

    #[test]
    fn a_jerk_moves_the_patient_and_the_file_changes_with_set_file() {
        let mut noise = Noise::new(8);
        let mut plant = Plant::new(&still(0.1), &mut noise).unwrap();
        plant.push_jerk(Jerk {
            at_s: 0.0,
            duration_s: 0.1,
            displacement_mm: Vector3::new(0.0, 2.0, 0.0),
        });
        let t = plant.truth(0.2, &Q0);
        assert!((t.patient.translation.vector.y - 2.0).abs() < 1e-12);
        // The canal moved +2 mm: the file is 2 mm off its axis, on −y of {P}.
        assert!((t.file_in_canal.translation.vector.y + 2.0).abs() < 1e-9);
        assert_eq!(plant.file_spec().name, "S1");
        plant.set_file(2);
        assert_eq!((plant.file(), plant.file_spec().name), (2, "F1"));
        plant.set_file(9);
        assert_eq!(plant.file_spec().name, "F1");
    }

    #[test]
    fn joint_6_turns_the_file_about_the_canal_axis() {
        let mut noise = Noise::new(9);
        let mut plant = Plant::new(&still(0.1), &mut noise).unwrap();
        let first = plant.truth(0.0, &Q0);
        assert_eq!(first.contact.wrench.torque.z, 0.0); // outside the canal: no contact
        plant.advance(0.002, 0.0);
        // Joint 6 turns the flange (and the file) about z by 0.01 rad in 2 ms: ≈ 47.7 rpm.
        let mut q = Q0;
        q[5] += 0.01;
        let second = plant.truth(0.002, &q);
        let d =
            (first.file_in_canal.rotation.inverse() * second.file_in_canal.rotation).scaled_axis();
        assert!((d.z.abs() - 0.01).abs() < 1e-9, "{d:?}");
    }

    #[test]
    fn a_plant_and_an_asynchronous_dentist_work_without_the_arm_or_the_controller() {
        use crate::host::sim::dentist::{Dentist, DentistConfig, Phase};
        use crate::workflow::{Event, State};
        use std::collections::VecDeque;
        let mut noise = Noise::new(10);
        let mut plant = Plant::new(&still(0.1), &mut noise).unwrap();
        let mut config = DentistConfig::new(1, 10.0);
        config.answer_timeout_s = Some(0.3);
        let mut dentist = Dentist::new(config);
        // A station that answers Start with Insertion, seen 5 ticks later.
        let mut shown: VecDeque<State> = VecDeque::from([State::Idle; 5]);
        let mut state = State::Idle;
        let mut sent = std::vec::Vec::new();
        for k in 0..400 {
            let t = f64::from(k) * 0.002;
            let truth = plant.truth(t, &Q0);
            let hand = dentist.hand(&truth.file_in_canal);
            let r = plant.sense(truth, hand, &mut noise);
            assert!(!r.saturated);
            if let Some(e) = dentist.event(t, &truth.contact, &truth.file_in_canal) {
                sent.push(e);
                if e == Event::Start {
                    state = State::Insertion;
                }
            }
            shown.push_back(state);
            let seen = shown.pop_front().unwrap_or(state);
            dentist.observe(t, seen);
            plant.advance(0.002, 0.0);
        }
        assert_eq!(sent, [Event::PtmConnected, Event::Register, Event::Start]);
        assert_eq!(dentist.phase(), Phase::Auto);
    }
}
