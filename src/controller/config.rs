//! The controller's configuration: the fixed frames of the chain, every threshold and period of
//! the tick, the blocks' own configurations, and their validation (F14, docs/faults.md). This
//! file owns [`Frames`] and [`ControllerConfig`]; it uses the blocks below the
//! controller (ptm, ft, deflection, meca500, control, workflow) and nothing above.

use nalgebra::{Isometry3, Vector3};

use super::approach::ApproachConfig;
use super::envelope::Envelope;
use super::error::ConfigError;
use super::following::FollowingConfig;
use super::speed::{SPEED_WINDOW_CAPACITY, SpeedEstimator};
use crate::control::{HybridConfig, Variant};
use crate::deflection::{FileModel, FileSequence};
use crate::ft::{GravityModel, STANDARD_GRAVITY};
use crate::meca500::TwistMapperConfig;
use crate::num::{Real, all_finite, lit};
use crate::ptm::calibration::UnitCalibration;
use crate::ptm::{Geometry, TrackerConfig};
use crate::time::Duration;
use crate::workflow::WorkflowConfig;

/// The fixed frames of the chain (module docs), translations in mm.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Frames<T: Real> {
    /// ᴿT_B: the PTM base {B} in the flange {R}.
    pub base_in_flange: Isometry3<T>,
    /// ᴿT_F: the file frame {F} (TCP) in the flange {R}.
    pub file_in_flange: Isometry3<T>,
    /// ᶠT_S: the F/T sensor frame {S} in {F}.
    pub sensor_in_file: Isometry3<T>,
}

impl<T: Real> Frames<T> {
    /// ᴮT_F = (ᴿT_B)⁻¹ ᴿT_F.
    pub fn file_in_base(&self) -> Isometry3<T> {
        self.base_in_flange.inverse() * self.file_in_flange
    }
}

/// Configuration of a [`Controller`](super::Controller). Build with [`ControllerConfig::new`], adjust the public
/// fields, then [`Controller::new`](super::Controller::new) validates everything (F14).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub struct ControllerConfig<T: Real> {
    /// Tick period; must equal 1 / [`HybridConfig::tick_hz`]. Default 2 ms (500 Hz).
    pub period: Duration,
    /// Max age of a string-length sample. Default 2 ms.
    pub max_age_strings: Duration,
    /// Max age of an F/T sample. Default 2 ms.
    pub max_age_wrench: Duration,
    /// Max age of a joint sample. Default 4 ms.
    pub max_age_joints: Duration,
    /// Longest Hold before Halt (≥ period). Default 20 ms.
    pub hold_time: Duration,
    /// dt > `overrun_factor` × period is an overrun (F9); ≥ 2. Default 3.
    pub overrun_factor: u32,
    /// Consecutive PTM rejections in the automated procedure that send [`Event::PtmFault`](crate::workflow::Event::PtmFault)
    /// (≥ 1, and reached within `hold_time`: `ptm_reject_limit` × period ≤ `hold_time`, so
    /// that refused strings always end in HRC, never in the Hold's Halt; docs/faults.md F2–F5).
    /// Default 3.
    pub ptm_reject_limit: u32,
    /// Smoothing factor α ∈ (0, 1] of the patient-speed filter v ← v + α (v_window − v).
    /// Default 0.1.
    pub speed_filter_alpha: T,
    /// Window of the patient-speed difference (F8): at least one period, at most
    /// [`SPEED_WINDOW_CAPACITY`] − 1 periods. Default 80 ms (why not 50 ms: the module docs of
    /// [`SpeedEstimator`](super::SpeedEstimator)).
    pub speed_window: Duration,
    /// Plausibility bound on each raw force component of the F/T sensor, N (F6): a finite
    /// reading above it in magnitude is a sensor fault in every state. Default 240 N, four times
    /// the largest full scale of the Mini40 SI-20-1 (Fz ±60 N; Fx, Fy ±20 N, docs/ati-ft.md).
    /// A real load beyond full scale sets the sensor's saturation bit long before this, so a
    /// reading several times the full scale with a healthy status cannot be a force: it is a
    /// corrupted record, a wrong scaling or a broken gauge.
    pub max_plausible_force_n: T,
    /// Plausibility bound on each raw torque component, N·mm (F6), as
    /// `max_plausible_force_n`. Default 4000 N·mm, four times the ±1 N·m full scale.
    pub max_plausible_torque_nmm: T,
    /// Gravity in the robot base {G}, m/s². Default (0, 0, −g₀).
    pub gravity_base: Vector3<T>,
    /// The fixed frames.
    pub frames: Frames<T>,
    /// The F/T gravity and bias model (in {S}).
    pub gravity: GravityModel<T>,
    /// PTM geometry: the nominal one, or the unit's calibrated one (then equal to
    /// `ptm_calibration`'s geometry; [`ControllerConfig::with_ptm_calibration`] sets both).
    pub geometry: Geometry<T>,
    /// The serial number of the PTM unit mounted on this station (its label), if stated.
    /// Default `None`.
    pub ptm_unit_serial: Option<u32>,
    /// The mounted unit's calibration: its reading model turns every raw string reading into a
    /// geometric length before the tracker sees it, and its geometry is `geometry`. It must have
    /// been made for `ptm_unit_serial` (F14, [`ConfigError::PtmCalibrationUnit`]). Default `None`:
    /// the raw readings are taken as the lengths.
    pub ptm_calibration: Option<UnitCalibration<T>>,
    /// PTM tracker configuration.
    pub tracker: TrackerConfig<T>,
    /// Hybrid controller parameters (variant per configuration; default (d),
    /// [`Variant::FeedForward`]); `file_in_base` is overwritten from `frames`.
    pub hybrid: HybridConfig<T>,
    /// The deflection model of each file of the procedure, in order: the tick uses the model of
    /// the workflow's [`file_index`](crate::workflow::Workflow::file_index) (the number of
    /// accepted file exchanges; past the last file, the last model). Default one file, the
    /// ProTaper S1 preset ([`FileSequence::single`]); [`ControllerConfig::with_files`] sets a
    /// sequence.
    pub files: FileSequence<T>,
    /// Workflow configuration (holds the working length).
    pub workflow: WorkflowConfig<T>,
    /// Twist mapper configuration; `flange_to_file` is overwritten from `frames`.
    pub mapper: TwistMapperConfig<T>,
    /// The S1 envelope checked in the automated states (F12). Default [`Envelope::s1`].
    pub envelope: Envelope<T>,
    /// The following-error limits (F11). Default [`FollowingConfig::default`].
    pub following: FollowingConfig<T>,
    /// The approach limiter (F12): the insertion speed cap near the working length and, after a
    /// Reverse, near the deepest point reached before it, in Insertion and Cleaning & Shaping.
    /// Default [`ApproachConfig::default`] (5/s, 0.5 mm/s within 0.15 mm, 10 mm/s far away).
    pub approach: ApproachConfig<T>,
}

impl<T: Real> ControllerConfig<T> {
    /// The defaults above, Table II's gains with endoctl's variant (d) (the paper's hybrid (c)
    /// plus the feed-forward of docs/feedforward.md; set `hybrid.variant` for (c)), the ProTaper
    /// S1 file, the paper's workflow, with what has no default: the working length (mm), the
    /// frames, the PTM geometry and the F/T gravity model.
    pub fn new(
        working_length_mm: T,
        frames: Frames<T>,
        geometry: Geometry<T>,
        gravity: GravityModel<T>,
    ) -> Self {
        let mut c = Self::blank();
        c.set_defaults(working_length_mm, &frames, &geometry, &gravity);
        c
    }

    /// [`ControllerConfig::new`] in place: writes the same defaults and the four given parts
    /// into `self`, field by field, so that a configuration that lives in a `static` or inside
    /// a [`Controller`](super::Controller) ([`Controller::init_from_parts`](super::Controller::init_from_parts))
    /// is never built as a whole on the stack (1.6 KB in f32).
    ///
    /// ```
    /// use endoctl::{ControllerConfig, preset};
    /// let mut c = preset::config::<f32>();
    /// c.overrun_factor = 7;
    /// c.set_defaults(preset::WORKING_LENGTH_MM as f32, &preset::frames(),
    ///     &endoctl::ptm::Geometry::posterior(), &preset::gravity());
    /// assert_eq!(c, preset::config());
    /// ```
    pub fn set_defaults(
        &mut self,
        working_length_mm: T,
        frames: &Frames<T>,
        geometry: &Geometry<T>,
        gravity: &GravityModel<T>,
    ) {
        self.period = Duration::from_millis(2);
        self.max_age_strings = Duration::from_millis(2);
        self.max_age_wrench = Duration::from_millis(2);
        self.max_age_joints = Duration::from_millis(4);
        self.hold_time = Duration::from_millis(20);
        self.overrun_factor = 3;
        self.ptm_reject_limit = 3;
        self.speed_filter_alpha = lit(0.1);
        self.speed_window = Duration::from_millis(80);
        self.max_plausible_force_n = lit(240.0);
        self.max_plausible_torque_nmm = lit(4000.0);
        self.gravity_base = Vector3::new(T::zero(), T::zero(), -lit::<T>(STANDARD_GRAVITY));
        self.frames = *frames;
        self.gravity = *gravity;
        self.geometry = *geometry;
        self.ptm_unit_serial = None;
        self.ptm_calibration = None;
        self.tracker = TrackerConfig::default();
        self.hybrid = HybridConfig::table_ii(Variant::FeedForward);
        self.files = FileSequence::single(FileModel::protaper_s1());
        self.workflow = WorkflowConfig::with_working_length(working_length_mm);
        self.mapper = TwistMapperConfig::new(frames.file_in_flange);
        self.envelope = Envelope::s1();
        self.following = FollowingConfig::default();
        self.approach = ApproachConfig::default();
    }

    /// The mounted unit `serial` with its calibration: checks that `calibration` was made for
    /// that unit (else [`ConfigError::PtmCalibrationUnit`], nothing changed), then sets
    /// `ptm_unit_serial`, `ptm_calibration` and `geometry` (the calibration's).
    ///
    /// ```
    /// use endoctl::ptm::{Geometry, calibration::{CalibrationDate, ReadingModel, UnitCalibration}};
    /// use endoctl::ConfigError;
    /// let mut c = endoctl::preset::config();
    /// let cal = UnitCalibration { serial: 1042, date: CalibrationDate::new(2026, 12, 18).unwrap(),
    ///     geometry: Geometry::posterior(), reading: ReadingModel::identity(),
    ///     residual_mm: 0.003, poses: 48 };
    /// assert_eq!(c.with_ptm_calibration(1043, cal),
    ///     Err(ConfigError::PtmCalibrationUnit { unit: Some(1043), calibration: 1042 }));
    /// c.with_ptm_calibration(1042, cal).unwrap();
    /// assert!(endoctl::Controller::new(c).is_ok());
    /// ```
    pub fn with_ptm_calibration(
        &mut self,
        serial: u32,
        calibration: UnitCalibration<T>,
    ) -> Result<(), ConfigError> {
        if calibration.serial != serial {
            return Err(ConfigError::PtmCalibrationUnit {
                unit: Some(serial),
                calibration: calibration.serial,
            });
        }
        self.ptm_unit_serial = Some(serial);
        self.ptm_calibration = Some(calibration);
        self.geometry = calibration.geometry;
        Ok(())
    }

    /// One deflection model per file of the procedure, in the order the files are used (see
    /// [`ControllerConfig::files`]). Refused (F14, [`ConfigError::Invalid`] with field `files`,
    /// nothing changed): no model, or more than [`MAX_FILES`](crate::deflection::MAX_FILES).
    ///
    /// ```
    /// use endoctl::deflection::FileModel;
    /// let mut c = endoctl::preset::config();
    /// let s1 = FileModel::<f64>::protaper_s1();
    /// c.with_files(&[s1, s1.scaled(0.6).unwrap()]).unwrap();
    /// assert_eq!(c.files.len(), 2);
    /// assert_eq!(c.with_files(&[]), Err(endoctl::ConfigError::Invalid { field: "files" }));
    /// ```
    pub fn with_files(&mut self, models: &[FileModel<T>]) -> Result<(), ConfigError> {
        self.files =
            FileSequence::new(models).map_err(|_| ConfigError::Invalid { field: "files" })?;
        Ok(())
    }

    /// Checks the controller's own fields (periods, ages, factors, frames, gravity, the rate
    /// match with the hybrid, the PTM calibration's unit); [`Controller::new`](super::Controller::new) also validates every block's configuration.
    pub fn validate(&self) -> Result<(), ConfigError> {
        if let Some(cal) = &self.ptm_calibration {
            if self.ptm_unit_serial != Some(cal.serial) {
                return Err(ConfigError::PtmCalibrationUnit {
                    unit: self.ptm_unit_serial,
                    calibration: cal.serial,
                });
            }
            if cal.validate().is_err() {
                return Err(ConfigError::Invalid {
                    field: "ptm_calibration",
                });
            }
            if cal.geometry != self.geometry {
                return Err(ConfigError::Invalid { field: "geometry" });
            }
        }
        for (field, d) in [
            ("period", self.period),
            ("max_age_strings", self.max_age_strings),
            ("max_age_wrench", self.max_age_wrench),
            ("max_age_joints", self.max_age_joints),
        ] {
            if d.as_micros() == 0 {
                return Err(ConfigError::ZeroPeriod { field });
            }
        }
        if self.hold_time < self.period {
            return Err(ConfigError::Invalid { field: "hold_time" });
        }
        if self.overrun_factor < 2 {
            return Err(ConfigError::Invalid {
                field: "overrun_factor",
            });
        }
        if self
            .period
            .checked_mul(u64::from(self.overrun_factor))
            .is_none()
        {
            return Err(ConfigError::Invalid {
                field: "overrun_factor",
            });
        }
        let rejects_within_hold = self
            .period
            .checked_mul(u64::from(self.ptm_reject_limit))
            .is_some_and(|d| d <= self.hold_time);
        if self.ptm_reject_limit == 0 || !rejects_within_hold {
            return Err(ConfigError::Invalid {
                field: "ptm_reject_limit",
            });
        }
        for (field, bound) in [
            ("max_plausible_force_n", self.max_plausible_force_n),
            ("max_plausible_torque_nmm", self.max_plausible_torque_nmm),
        ] {
            if !(bound.is_finite() && bound > T::zero()) {
                return Err(ConfigError::Invalid { field });
            }
        }
        let n = SpeedEstimator::<T>::samples_for(self.speed_window, self.period);
        if self.speed_window < self.period || n >= SPEED_WINDOW_CAPACITY {
            return Err(ConfigError::Invalid {
                field: "speed_window",
            });
        }
        let a = self.speed_filter_alpha;
        if !(a > T::zero() && a <= T::one()) {
            return Err(ConfigError::Invalid {
                field: "speed_filter_alpha",
            });
        }
        if !all_finite(self.gravity_base.iter()) {
            return Err(ConfigError::Invalid {
                field: "gravity_base",
            });
        }
        for (field, p) in [
            ("frames.base_in_flange", &self.frames.base_in_flange),
            ("frames.file_in_flange", &self.frames.file_in_flange),
            ("frames.sensor_in_file", &self.frames.sensor_in_file),
        ] {
            if !pose_finite(p) {
                return Err(ConfigError::Invalid { field });
            }
        }
        self.envelope.validate()?;
        if self
            .workflow
            .working_length_mm
            .is_some_and(|wl| !(wl <= self.envelope.depth_max_mm))
        {
            return Err(ConfigError::Invalid {
                field: "envelope.depth_max_mm (below the working length)",
            });
        }
        self.following.validate()?;
        self.approach.validate()?;
        if u64::from(self.hybrid.tick_hz).checked_mul(self.period.as_micros()) != Some(1_000_000) {
            return Err(ConfigError::Invalid {
                field: "hybrid.tick_hz (must be 1 / period)",
            });
        }
        Ok(())
    }
}

fn pose_finite<T: Real>(p: &Isometry3<T>) -> bool {
    all_finite(p.translation.vector.iter()) && all_finite(p.rotation.coords.iter())
}

impl<T: Real> Frames<T> {
    /// A placeholder for a controller that is not initialised yet (`Controller::uninit`): zeros,
    /// not a valid value to compute with.
    pub(crate) const fn blank() -> Self {
        let i = crate::num::identity_isometry();
        Self {
            base_in_flange: i,
            file_in_flange: i,
            sensor_in_file: i,
        }
    }
}

impl<T: Real> ControllerConfig<T> {
    /// A placeholder for a controller that is not initialised yet (`Controller::uninit`): zeros,
    /// not a valid value to compute with.
    pub(crate) const fn blank() -> Self {
        Self {
            period: Duration::ZERO,
            max_age_strings: Duration::ZERO,
            max_age_wrench: Duration::ZERO,
            max_age_joints: Duration::ZERO,
            hold_time: Duration::ZERO,
            overrun_factor: 0,
            ptm_reject_limit: 0,
            speed_filter_alpha: T::ZERO,
            speed_window: Duration::ZERO,
            max_plausible_force_n: T::ZERO,
            max_plausible_torque_nmm: T::ZERO,
            gravity_base: crate::num::zero3(),
            frames: Frames::blank(),
            gravity: GravityModel::blank(),
            geometry: Geometry::blank(),
            ptm_unit_serial: None,
            ptm_calibration: None,
            tracker: TrackerConfig::blank(),
            hybrid: HybridConfig::blank(),
            files: FileSequence::blank(),
            workflow: WorkflowConfig::blank(),
            mapper: TwistMapperConfig::blank(),
            envelope: Envelope::blank(),
            following: FollowingConfig::blank(),
            approach: ApproachConfig::blank(),
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::controller::Controller;

    /// A test rig's frames (mm), also used by the tick's unit tests.
    pub(crate) fn frames() -> Frames<f64> {
        Frames {
            base_in_flange: Isometry3::translation(0.0, 20.0, 10.0),
            file_in_flange: Isometry3::translation(0.0, 0.0, 60.0),
            sensor_in_file: Isometry3::translation(0.0, 0.0, -30.0),
        }
    }

    /// A valid configuration with a 20 mm working length.
    pub(crate) fn config() -> ControllerConfig<f64> {
        let g =
            GravityModel::new(0.0, Vector3::zeros(), Vector3::zeros(), Vector3::zeros()).unwrap();
        ControllerConfig::new(20.0, frames(), Geometry::posterior(), g)
    }

    // F14
    #[test]
    fn config_validation_refuses_bad_values() {
        assert!(Controller::new(config()).is_ok());
        let mut c = config();
        c.period = Duration::ZERO;
        assert!(matches!(
            Controller::new(c),
            Err(ConfigError::ZeroPeriod { .. })
        ));
        let mut c = config();
        c.hold_time = Duration::from_micros(100);
        assert!(Controller::new(c).is_err());
        let mut c = config();
        c.overrun_factor = 1;
        assert!(Controller::new(c).is_err());
        let mut c = config();
        c.frames.file_in_flange.translation.vector.x = f64::NAN;
        assert!(Controller::new(c).is_err());
        let mut c = config();
        c.period = Duration::from_millis(1); // 1 kHz but the hybrid runs at 500 Hz
        assert!(Controller::new(c).is_err());
        let mut c = config();
        c.workflow.working_length_mm = None;
        assert!(matches!(Controller::new(c), Err(ConfigError::Workflow(_))));
        let mut c = config();
        c.tracker.tolerance = f64::NAN;
        assert!(matches!(Controller::new(c), Err(ConfigError::Ptm(_))));
        let mut c = config();
        c.speed_filter_alpha = 0.0;
        assert!(Controller::new(c).is_err());
        let mut c = config();
        c.envelope.tilt_max_rad = 0.0;
        assert_eq!(
            Controller::new(c).err(),
            Some(ConfigError::Invalid {
                field: "envelope.tilt_max_rad"
            })
        );
        let mut c = config();
        c.envelope.depth_max_mm = 19.0; // the working length is 20 mm
        assert!(Controller::new(c).is_err());
        let mut c = config();
        c.following.tolerance_rad = -1.0;
        assert_eq!(
            Controller::new(c).err(),
            Some(ConfigError::Invalid {
                field: "following.tolerance_rad"
            })
        );
        // F14
        let mut c = config();
        c.approach.min_speed_mm_s = f64::NAN;
        assert_eq!(
            Controller::new(c).err(),
            Some(ConfigError::Invalid {
                field: "approach.min_speed_mm_s"
            })
        );
        // F14, F2–F5: refused strings must reach HRC within the hold time.
        let mut c = config();
        c.ptm_reject_limit = 11; // 22 ms > 20 ms
        assert_eq!(
            Controller::new(c).err(),
            Some(ConfigError::Invalid {
                field: "ptm_reject_limit"
            })
        );
        c.ptm_reject_limit = 10;
        assert!(Controller::new(c).is_ok());
        // F14, F6
        for bound in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            let mut c = config();
            c.max_plausible_force_n = bound;
            assert_eq!(
                Controller::new(c).err(),
                Some(ConfigError::Invalid {
                    field: "max_plausible_force_n"
                })
            );
            let mut c = config();
            c.max_plausible_torque_nmm = bound;
            assert_eq!(
                Controller::new(c).err(),
                Some(ConfigError::Invalid {
                    field: "max_plausible_torque_nmm"
                })
            );
        }
        // F14, F3
        let mut c = config();
        c.tracker.max_string_rate_mm_s = 0.0;
        assert!(matches!(Controller::new(c), Err(ConfigError::Ptm(_))));
        let mut c = config();
        c.workflow.sustained_samples = 0;
        assert!(matches!(Controller::new(c), Err(ConfigError::Workflow(_))));
        let mut c = config();
        c.mapper.speed_fraction = f64::NAN;
        assert!(matches!(
            Controller::new(c),
            Err(ConfigError::Kinematics(_))
        ));
    }

    // F14: every loop bound of the configuration has an upper limit, checked here through
    // `Controller::new`: the limit + 1 refused, the limit accepted.
    #[test]
    fn loop_bounds_have_upper_limits() {
        use crate::ptm::{MAX_ITERATIONS_LIMIT, PtmError};
        // The PTM's Newton loop (every tick).
        let mut c = config();
        c.tracker.max_iterations = MAX_ITERATIONS_LIMIT;
        assert!(Controller::new(c).is_ok());
        c.tracker.max_iterations = MAX_ITERATIONS_LIMIT + 1;
        assert_eq!(
            Controller::new(c).err(),
            Some(ConfigError::Ptm(PtmError::InvalidConfig {
                field: "max_iterations"
            }))
        );
        // The F8 speed window (a fixed ring: the window is at most SPEED_WINDOW_CAPACITY − 1
        // samples, i.e. shorter than SPEED_WINDOW_CAPACITY periods).
        let mut c = config();
        let longest = c.period.as_micros() * SPEED_WINDOW_CAPACITY as u64 - 1;
        c.speed_window = Duration::from_micros(longest);
        assert!(Controller::new(c).is_ok());
        c.speed_window = Duration::from_micros(longest + 1);
        assert_eq!(
            Controller::new(c).err(),
            Some(ConfigError::Invalid {
                field: "speed_window"
            })
        );
    }
}
