//! Closed-loop plant simulation (host only): the real [`Controller`](crate::Controller) against a
//! simulated Meca500, patient, PTM, F/T sensor and root canal, seeded and deterministic. It owns
//! the plant (the arm's latency and watchdog around the shared
//! [`ArmModel`](crate::host::arm::ArmModel), the patient, the sensors, the canal), the frame set
//! and the scripted procedures ([`surgery`], [`alignment`]); it uses the core, std, and the one
//! random-number family ([`Noise`]). The fault campaign (docs/campaign.md) adds faults at the
//! plant's boundaries ([`inject`]), watches each tick with invariants that do not call the
//! controller's own checks ([`monitor`]) and runs seeded procedures under both ([`campaign`]).
//!
//! # Rooms
//! - The world without the arm: [`plant`] ([`Plant`](plant::Plant): patient motion and jerks,
//!   canal contact and cutting, the PTM strings, the F/T sensor, the file in the handpiece, the
//!   motor's 30 ms ramp, the twist of the file) built from [`patient`], [`canal`] and
//!   [`sensors`].
//! - The arm: [`arm`] (latency pipe and velocity watchdog around the shared arm model).
//! - The person: [`dentist`] (the scripted [`Dentist`](dentist::Dentist): hand wrench, buttons,
//!   file exchanges), which sees only the time, the workflow state and the file's pose.
//! - The composition: [`surgery`] (plant + arm + controller + dentist + [`inject`] +
//!   reporting), [`alignment`] (Table V), [`table_vi`] (Table VI: ten canal models, each run
//!   to its working length), [`campaign`] with [`monitor`].
//! - The PTM as built: [`ptm_unit`] (a drawn unit's true holes and potentiometer errors, used by
//!   [`sensors`] when asked), [`ptm_accuracy`] (the Table III bench test of such a unit) and
//!   [`ptm_bench`] (its bench calibration, docs/ptm-calibration.md).
//!
//! The plant and the dentist need neither the controller nor the sim's arm, so a digital twin can
//! drive them in real time from another source of joints (a protocol simulator's robot model,
//! see [`surgery::initial_joints`] for where it starts) and of motor commands, with the dentist's
//! events travelling through a channel ([`DentistConfig::answer_timeout_s`](dentist::DentistConfig::answer_timeout_s)).
//!
//! # Frames (all translations in mm)
//! - {G}: robot base, gravity (0, 0, −g₀). {R}: flange, ᴳT_R = [`flange_pose`]`(q)`.
//! - {F}: file frame, origin at the top of the fluted part, +z along the file toward the tip.
//!   ᴿT_F = Trans(0, 0, [`TCP_MM`]): the file axis is the flange's z axis, 110 mm out.
//! - {B}: PTM base. It is placed so that its origin is the file root and its +x axis points
//!   back up the file: ᴮT_F = (Rot_y(−90°), 0), i.e. z_F = −x_B. Hence
//!   ᴿT_B = ᴿT_F · (ᴮT_F)⁻¹.
//! - {S}: F/T sensor on the flange, 12 mm out, flange axes: ᶠT_S = Trans(0, 0, 12 − 110).
//! - {A}: bite-block anchor. At registration ᴮT_A is the PTM geometry's
//!   [`nominal_pose`](crate::ptm::Geometry::nominal_pose) (axes parallel to {B}, origin at
//!   x = −10 mm), where every string is at mid-stroke of its sensor (the simulated sensor's
//!   range is the nominal length ± 19 mm).
//! - {P}: canal frame, fixed to {A}: origin at the canal entrance (orifice), +z into the tooth
//!   along the canal's coronal axis: ᴬT_P = (Rot_y(−90°), (−5, 0, 0)). At the registered pose
//!   {P} and {F} share their z axis and the file tip (z = [`FILE_TIP_MM`] in {F}) is exactly at
//!   the canal entrance: ᴾT_F = Trans(0, 0, −15).
//!
//! The arm starts at [`Q0`] (file pointing down, wrist far from singular); the patient's
//! canal frame at t = 0 is ᴳT_P0 = ᴳT_R(Q0) ᴿT_F Trans(0, 0, 15) (the registered relation).
//! Patient motion is applied to {P} in the axes of {P0}, about a pivot ([`patient`]).
//!
//! # Tick
//! Every 2 ms ([`TICK_US`]): the patient moves and the canal contact is solved quasi-statically
//! for the arm's true joints ([`Plant::truth`](plant::Plant::truth)), the sensors sample that
//! state with the dentist's hand added (F/T with handpiece gravity, bias, noise and resolution,
//! then strings with bias, noise and quantization: [`Plant::sense`](plant::Plant::sense); then
//! joints with encoder noise), [`Controller::step`](crate::Controller::step) computes the
//! command, the arm applies it after the configured latency (clipped to the joint-speed limits,
//! stopped by the velocity timeout), the motor ramps to the commanded speed and the rotating
//! file cuts dentin ([`Plant::advance`](plant::Plant::advance)).

pub mod alignment;
pub mod arm;
pub mod bench;
pub mod bench_params;
pub mod campaign;
pub mod canal;
pub mod dentist;
pub mod inject;
pub mod monitor;
pub mod patient;
pub mod plant;
pub mod ptm_accuracy;
pub mod ptm_bench;
pub mod ptm_unit;
pub mod sensors;
pub mod surgery;
pub mod table_vi;

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use crate::Frames;
use crate::ft::{GravityIdentification, GravityModel, STANDARD_GRAVITY, Wrench};
use crate::host::rng::Noise;
use crate::meca500::flange_pose;

/// The rig's constants: the simulation is the rig of [`preset`](crate::preset).
pub use crate::preset::{FILE_TIP_MM, Q0, SENSOR_MM, TCP_MM};
/// Controller period of the closed loop, µs (2 ms: the rate of the PTM and F/T samples and
/// of the joint-velocity commands).
pub const TICK_US: u64 = 2_000;
/// Gravity in the robot base {G}, m/s².
pub const GRAVITY_BASE: [f64; 3] = [0.0, 0.0, -STANDARD_GRAVITY];

/// ᴮT_F: z_F = −x_B, origin shared ([`preset::file_in_base`](crate::preset::file_in_base)).
pub fn file_in_base() -> Isometry3<f64> {
    crate::preset::file_in_base()
}

/// The frames of the module docs ([`preset::frames`](crate::preset::frames)).
///
/// ```
/// let f = endoctl::host::sim::frames();
/// let b_f = f.file_in_base();
/// let z_f_in_b = b_f.rotation * endoctl::nalgebra::Vector3::z();
/// assert!((z_f_in_b.x + 1.0).abs() < 1e-12); // the file points along −x of {B}
/// ```
pub fn frames() -> Frames<f64> {
    crate::preset::frames()
}

/// ᴬT_P: the canal frame in the anchor frame (module docs).
pub fn canal_in_anchor() -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(-5.0, 0.0, 0.0),
        UnitQuaternion::from_axis_angle(&Vector3::y_axis(), -core::f64::consts::FRAC_PI_2),
    )
}

/// ᴳT_P0: the canal frame at t = 0 with the arm at [`Q0`] (the registered relation).
pub fn canal_at_start() -> Isometry3<f64> {
    flange_pose(&Q0) * frames().file_in_flange * Isometry3::translation(0.0, 0.0, FILE_TIP_MM)
}

/// The handpiece's true load on the F/T sensor (what the plant adds to every reading): mass
/// 0.22 kg, centre of mass (8, 0, 45) mm in {S}, sensor offsets (0.15, −0.08, 0.30) N and
/// (2.0, −1.5, 0.8) N·mm.
///
/// ```
/// assert!((endoctl::host::sim::handpiece_load().unwrap().mass_kg() - 0.22).abs() < 1e-12);
/// ```
pub fn handpiece_load() -> Result<GravityModel<f64>, crate::ft::GravityError> {
    GravityModel::new(
        0.22,
        Vector3::new(8.0, 0.0, 45.0),
        Vector3::new(0.15, -0.08, 0.30),
        Vector3::new(2.0, -1.5, 0.8),
    )
}

/// Identifies the handpiece's gravity and bias model the way a user would before surgery: the
/// arm holds `poses` static orientations (joint sets, rad), the sensor is averaged over
/// `samples` readings at each, and [`GravityIdentification`] solves the least squares. Returns
/// the identified model (an error if the poses do not excite it).
pub fn identify_gravity(
    sensor: &mut sensors::FtSensor,
    poses: &[[f64; 6]],
    samples: u32,
    noise: &mut Noise,
) -> Result<GravityModel<f64>, crate::ft::GravityError> {
    let mut id = GravityIdentification::new();
    let g_base = Vector3::from(GRAVITY_BASE);
    let fr = frames();
    for q in poses {
        let r_gs = (flange_pose(q) * fr.file_in_flange * fr.sensor_in_file).rotation;
        let mut sum = Wrench::zero();
        for _ in 0..samples.max(1) {
            let w = sensor.read(&Wrench::zero(), &r_gs, noise);
            sum = Wrench::new(sum.force + w.force, sum.torque + w.torque);
        }
        let n = f64::from(samples.max(1));
        let mean = Wrench::new(sum.force / n, sum.torque / n);
        id.add_pose_oriented(&r_gs, &g_base, &mean)?;
    }
    id.solve()
}

/// Four static calibration poses around [`Q0`] with distinct gravity directions in {S}.
pub const CALIBRATION_POSES: [[f64; 6]; 4] = [
    [0.0, 0.0, 0.3, 0.0, 1.2, 0.0],
    [0.0, 0.0, 0.3, 1.2, 0.9, 0.0],
    [0.0, 0.0, 0.3, -1.2, 0.9, 1.0],
    [0.0, -0.2, 0.2, 0.0, 0.3, 1.5],
];

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ptm::Geometry;

    #[test]
    fn at_the_registered_pose_the_tip_is_at_the_entrance_and_the_strings_mid_stroke() {
        let fr = frames();
        let g_f = flange_pose(&Q0) * fr.file_in_flange;
        let g_p = canal_at_start();
        let tip = g_f * nalgebra::Point3::new(0.0, 0.0, FILE_TIP_MM);
        assert!((tip.coords - g_p.translation.vector).norm() < 1e-9);
        let p_f = g_p.inverse() * g_f;
        assert!((p_f.rotation * Vector3::z() - Vector3::z()).norm() < 1e-12);
        // ᴮT_A = (ᴳT_R ᴿT_B)⁻¹ ᴳT_P (ᴬT_P)⁻¹ is the geometry's nominal pose.
        let b_a =
            (flange_pose(&Q0) * fr.base_in_flange).inverse() * g_p * canal_in_anchor().inverse();
        let g = Geometry::<f64>::posterior();
        let nominal = g.nominal_pose();
        assert!((b_a.translation.vector - nominal.translation.vector).norm() < 1e-9);
        assert!(b_a.rotation.angle_to(&nominal.rotation) < 1e-9);
    }

    #[test]
    fn the_identified_gravity_model_matches_the_handpiece() {
        let truth = handpiece_load().unwrap();
        let mut ft = sensors::FtSensor::new(sensors::FtSensorConfig::default(), truth);
        let mut noise = Noise::new(2);
        let m = identify_gravity(&mut ft, &CALIBRATION_POSES, 200, &mut noise).unwrap();
        assert!(
            (m.mass_kg() - truth.mass_kg()).abs() < 0.002,
            "{}",
            m.mass_kg()
        );
        assert!(
            (m.com_mm() - truth.com_mm()).norm() < 1.0,
            "{:?}",
            m.com_mm()
        );
        assert!((m.force_bias_n() - truth.force_bias_n()).norm() < 0.01);
    }
}
