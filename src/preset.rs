//! Presets for the rig endoctl models after the paper's bench (docs/system.md §1, §3; frames in
//! docs/frames-and-units.md): the fixed frames, the arm's start joints, the simulated canal's
//! working length, and a controller configuration built from them. `no_std`: the closed-loop
//! simulation, the examples, the docs and firmware all start from the same numbers. It uses
//! the controller and the blocks below it; nothing in the core depends on it.
//!
//! # The rig
//! - {F}, the file frame, is on the flange's z axis, [`TCP_MM`] = 110 mm out; the file tip is
//!   [`FILE_TIP_MM`] = 15 mm further along +z of {F}.
//! - {S}, the F/T sensor, is on the flange's z axis, [`SENSOR_MM`] = 12 mm out, flange axes.
//! - {B}, the PTM base, has its origin at the file root with +x pointing back up the file:
//!   ᴮT_F = (Rot_y(−90°), 0), so z_F = −x_B, and ᴿT_B = ᴿT_F (ᴮT_F)⁻¹.
//! - The arm starts at [`Q0`]: the file points down, the wrist is far from singular
//!   (singularity measure 0.38).
//!
//! These are endoctl's choices where the paper gives no numbers; a lab replaces them with its
//! CAD and TCP calibration. The F/T gravity model of [`gravity`] is a weightless handpiece:
//! identify the real one with [`GravityIdentification`](crate::ft::GravityIdentification).

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use crate::controller::{ControllerConfig, Frames, Inputs, Sample, WrenchSample};
use crate::ft::{GravityModel, Wrench};
use crate::meca500::DOF;
use crate::num::{Real, lit};
use crate::ptm::Geometry;
use crate::time::Instant;

/// Distance of the file frame {F} from the flange along its z axis, mm.
pub const TCP_MM: f64 = 110.0;
/// Distance of the file tip from the origin of {F} along +z, mm (ProTaper's fluted length).
pub const FILE_TIP_MM: f64 = 15.0;
/// Offset of the F/T sensor frame {S} from the flange along its z axis, mm.
pub const SENSOR_MM: f64 = 12.0;
/// The arm's start joints, rad: the file points down, singularity measure 0.38.
pub const Q0: [f64; DOF] = [0.0, 0.0, 0.3, 0.0, 1.2, 0.0];
/// The working length of the simulated ProTaper S1 canal, mm: the canal is 10.3 mm long and
/// the working length stops 0.5 mm short of its end.
pub const WORKING_LENGTH_MM: f64 = 9.8;

/// ᴮT_F: z_F = −x_B, origin shared (module docs).
///
/// ```
/// let b_f = endoctl::preset::file_in_base::<f64>();
/// let z_f_in_b = b_f.rotation * endoctl::nalgebra::Vector3::z();
/// assert!((z_f_in_b.x + 1.0).abs() < 1e-12); // the file points along −x of {B}
/// ```
pub fn file_in_base<T: Real>() -> Isometry3<T> {
    Isometry3::from_parts(
        Translation3::identity(),
        UnitQuaternion::from_axis_angle(&Vector3::y_axis(), -T::frac_pi_2()),
    )
}

/// The rig's fixed frames (module docs).
///
/// ```
/// let f = endoctl::preset::frames::<f64>();
/// assert_eq!(f.file_in_flange.translation.vector.z, endoctl::preset::TCP_MM);
/// ```
pub fn frames<T: Real>() -> Frames<T> {
    let file_in_flange = Isometry3::translation(T::zero(), T::zero(), lit(TCP_MM));
    Frames {
        base_in_flange: file_in_flange * file_in_base::<T>().inverse(),
        file_in_flange,
        sensor_in_file: Isometry3::translation(T::zero(), T::zero(), lit::<T>(SENSOR_MM - TCP_MM)),
    }
}

/// [`Q0`] in the scalar `T`.
///
/// ```
/// assert_eq!(endoctl::preset::q0::<f32>()[4], 1.2);
/// ```
pub fn q0<T: Real>() -> [T; DOF] {
    Q0.map(lit)
}

/// A weightless handpiece without sensor offsets (module docs).
///
/// ```
/// let g = endoctl::preset::gravity::<f64>();
/// assert_eq!(g.mass_kg(), 0.0);
/// ```
pub fn gravity<T: Real>() -> GravityModel<T> {
    GravityModel::zero()
}

/// The controller configuration of the rig: [`ControllerConfig::new`] with
/// [`WORKING_LENGTH_MM`], [`frames`], the Table I posterior PTM and [`gravity`].
///
/// ```
/// let c = endoctl::Controller::new(endoctl::preset::config::<f32>())?;
/// assert_eq!(c.config().workflow.working_length_mm, Some(9.8));
/// # Ok::<(), endoctl::ConfigError>(())
/// ```
pub fn config<T: Real>() -> ControllerConfig<T> {
    ControllerConfig::new(
        lit(WORKING_LENGTH_MM),
        frames(),
        Geometry::posterior(),
        gravity(),
    )
}

/// Inputs of a quiet tick sampled at `at`: the strings at the PTM's nominal pose, a zero
/// wrench, the joints at [`Q0`], no event, no e-stop, no robot fault.
///
/// ```
/// use endoctl::Instant;
/// let i = endoctl::preset::inputs_at::<f64>(Instant::from_micros(2_000));
/// assert_eq!(i.joints.map(|s| s.at), Some(Instant::from_micros(2_000)));
/// ```
pub fn inputs_at<T: Real>(at: Instant) -> Inputs<T> {
    let geometry = Geometry::<T>::posterior();
    Inputs {
        strings: Some(Sample {
            value: geometry.string_lengths(&geometry.nominal_pose()),
            at,
        }),
        wrench: Some(WrenchSample {
            raw: Wrench::zero(),
            at,
            saturated: false,
            fault: false,
        }),
        joints: Some(Sample { value: q0(), at }),
        robot_fault: false,
        event: None,
        estop: false,
    }
}
