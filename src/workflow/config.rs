//! The workflow's configuration: Fig. 12's numbers and the S2/S3 limits, validated (F14).

use super::WorkflowError;
use crate::num::Real;
use crate::num::{lit, to_f32};
use crate::time::Duration;

/// Number of desired-force steps in Cleaning & Shaping (0.4 → 0.6 → 0.8 → 1.0 N).
pub const FORCE_STEPS: usize = 4;

/// Workflow settings. [`WorkflowConfig::default`] holds the paper's values (docs/system.md §7, §2 and
/// `control_params.toml` `[workflow]`, `[limits]`) but **no working length**, which comes from
/// the patient's CBCT: set it (or use [`WorkflowConfig::with_working_length`]) or the workflow
/// refuses to build.
///
/// All forces are magnitudes in N, torques magnitudes in N·mm (= mN·m), lengths in mm, speeds in
/// mm/s, rotation speeds in rpm. The signs of the *desired* wrench are fixed by the workflow
/// (see the [module docs](super)), not by these values.
///
/// ```
/// use endoctl::workflow::{WorkflowConfig, WorkflowError};
/// let mut c = WorkflowConfig::<f64>::default();
/// assert_eq!(c.validate(), Err(WorkflowError::MissingWorkingLength));
/// c.working_length_mm = Some(21.0);
/// assert!(c.validate().is_ok());
/// c.reverse_torque_threshold_nmm = 13.0; // above the 12 N·mm S2 limit
/// assert!(c.validate().is_err());
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub struct WorkflowConfig<T: Real> {
    /// Desired push of the file into the canal during Insertion, N (> 0). Insertion ends when the
    /// measured push reaches it. Default 0.4 N.
    pub insertion_force_n: T,
    /// Desired push during Cleaning & Shaping, N, one value per step, positive and non-decreasing.
    /// Default [0.4, 0.6, 0.8, 1.0] N.
    pub cleaning_force_steps_n: [T; FORCE_STEPS],
    /// Time the axial torque must stay within the threshold before the next force step.
    /// Default 15 s.
    pub force_step_period: Duration,
    /// Axial drilling-torque threshold on |τ_z|, N·mm (> 0, below
    /// [`axial_torque_limit_nmm`](Self::axial_torque_limit_nmm)); beyond it → Reverse. The paper
    /// writes −8 mN·m (forward drilling); endoctl compares the magnitude. Default 8 N·mm.
    pub reverse_torque_threshold_nmm: T,
    /// Handpiece speed while cleaning (forward), rpm (> 0). Default 150 rpm.
    pub cleaning_rpm: T,
    /// Handpiece speed in Reverse and Disengage (reversed), rpm (> 0). Default 250 rpm.
    pub reverse_rpm: T,
    /// Time spent in Reverse before returning to Cleaning & Shaping. Default 1 s.
    pub reverse_duration: Duration,
    /// Number of consecutive reverses allowed before the next torque excess goes to
    /// Troubleshooting (≥ 1). Default 1: torque beyond the threshold again after one reverse,
    /// before it has been cleared, is "excessive torque despite reversal" (F7).
    pub max_consecutive_reverses: u8,
    /// Time the torque must stay within the threshold in Cleaning & Shaping after a reverse for
    /// the reverse chain to count as cleared (the consecutive count resets). Default 1 s.
    pub reverse_clear_time: Duration,
    /// Withdrawal pull during Disengage, N (> 0). Default 0.8 N.
    pub disengage_force_n: T,
    /// Working length from the CBCT, mm along the file axis from the registered canal entrance
    /// (> 0). Required: no default. Depth ≥ working length → Disengage (F12).
    pub working_length_mm: Option<T>,
    /// S2 instant limit on the lateral force magnitude, N (> 0). Default 3.9 N.
    pub lateral_force_limit_n: T,
    /// S2 instant limit on |τ_z|, N·mm (> 0). Default 12 N·mm.
    pub axial_torque_limit_nmm: T,
    /// S2 sustained tier on the lateral force magnitude, N (> 0, below
    /// [`lateral_force_limit_n`](Self::lateral_force_limit_n)): above it for
    /// [`sustained_samples`](Self::sustained_samples) observations in a row → Halt. Default 3.0 N.
    pub sustained_lateral_force_n: T,
    /// S2 sustained tier on |τ_z|, N·mm (> 0, below
    /// [`axial_torque_limit_nmm`](Self::axial_torque_limit_nmm)): above it for
    /// [`sustained_samples`](Self::sustained_samples) observations in a row → Halt. Default
    /// 10 N·mm (between the 8 N·mm reverse threshold and the 12 N·mm instant limit: a reverse that
    /// does not release the file within the window is stopped before the instant limit).
    pub sustained_axial_torque_nmm: T,
    /// Consecutive over-tier observations that trip a sustained limit (≥ 1). Counted per
    /// workflow step with a valid wrench in the automated states; at 500 Hz the default 50 is
    /// 100 ms.
    pub sustained_samples: u32,
    /// S3 limit on the alignment (tracking) error, mm (> 0). Default 1.5 mm.
    pub tracking_error_limit_mm: T,
    /// S3 limit on the (filtered) patient speed, mm/s (> 0). Default 2.5 mm/s.
    pub patient_speed_limit_mm_s: T,
}

impl<T: Real> Default for WorkflowConfig<T> {
    fn default() -> Self {
        Self {
            insertion_force_n: lit(0.4),
            cleaning_force_steps_n: [lit(0.4), lit(0.6), lit(0.8), lit(1.0)],
            force_step_period: Duration::from_secs(15),
            reverse_torque_threshold_nmm: lit(8.0),
            cleaning_rpm: lit(150.0),
            reverse_rpm: lit(250.0),
            reverse_duration: Duration::from_secs(1),
            max_consecutive_reverses: 1,
            reverse_clear_time: Duration::from_secs(1),
            disengage_force_n: lit(0.8),
            working_length_mm: None,
            lateral_force_limit_n: lit(3.9),
            axial_torque_limit_nmm: lit(12.0),
            sustained_lateral_force_n: lit(3.0),
            sustained_axial_torque_nmm: lit(10.0),
            sustained_samples: 50,
            tracking_error_limit_mm: lit(1.5),
            patient_speed_limit_mm_s: lit(2.5),
        }
    }
}

fn positive<T: Real>(field: &'static str, x: T) -> Result<(), WorkflowError> {
    if x.is_finite() && x > T::zero() {
        Ok(())
    } else {
        Err(WorkflowError::InvalidParameter {
            field,
            value: to_f32(x),
        })
    }
}

fn period(field: &'static str, d: Duration) -> Result<(), WorkflowError> {
    if d.as_micros() > 0 {
        Ok(())
    } else {
        Err(WorkflowError::ZeroPeriod { field })
    }
}

impl<T: Real> WorkflowConfig<T> {
    /// The paper's values with the given working length, mm.
    ///
    /// ```
    /// use endoctl::workflow::WorkflowConfig;
    /// let c = WorkflowConfig::<f32>::with_working_length(19.5);
    /// assert_eq!(c.working_length_mm, Some(19.5));
    /// assert!(c.validate().is_ok());
    /// ```
    pub fn with_working_length(working_length_mm: T) -> Self {
        Self {
            working_length_mm: Some(working_length_mm),
            ..Self::default()
        }
    }

    /// The largest desired force magnitude the workflow can command, N.
    pub fn max_desired_force_n(&self) -> T {
        let mut m = self.insertion_force_n.max(self.disengage_force_n);
        for f in self.cleaning_force_steps_n.iter() {
            m = m.max(*f);
        }
        m
    }

    /// Checks every field (F14): finite and positive values, non-zero periods and counts,
    /// non-decreasing force steps, reverse threshold below the S2 torque limit, a working length.
    pub fn validate(&self) -> Result<(), WorkflowError> {
        positive("insertion_force_n", self.insertion_force_n)?;
        let mut previous = T::zero();
        for (i, f) in self.cleaning_force_steps_n.iter().enumerate() {
            positive("cleaning_force_steps_n", *f)?;
            if *f < previous {
                return Err(WorkflowError::NotOrdered {
                    field: "cleaning_force_steps_n",
                    index: i as u8,
                    value: to_f32(*f),
                });
            }
            previous = *f;
        }
        period("force_step_period", self.force_step_period)?;
        positive(
            "reverse_torque_threshold_nmm",
            self.reverse_torque_threshold_nmm,
        )?;
        positive("cleaning_rpm", self.cleaning_rpm)?;
        positive("reverse_rpm", self.reverse_rpm)?;
        period("reverse_duration", self.reverse_duration)?;
        if self.max_consecutive_reverses == 0 {
            return Err(WorkflowError::ZeroCount {
                field: "max_consecutive_reverses",
            });
        }
        period("reverse_clear_time", self.reverse_clear_time)?;
        positive("disengage_force_n", self.disengage_force_n)?;
        match self.working_length_mm {
            None => return Err(WorkflowError::MissingWorkingLength),
            Some(wl) => positive("working_length_mm", wl)?,
        }
        positive("lateral_force_limit_n", self.lateral_force_limit_n)?;
        positive("axial_torque_limit_nmm", self.axial_torque_limit_nmm)?;
        if !(self.reverse_torque_threshold_nmm < self.axial_torque_limit_nmm) {
            return Err(WorkflowError::NotOrdered {
                field: "reverse_torque_threshold_nmm",
                index: 0,
                value: to_f32(self.reverse_torque_threshold_nmm),
            });
        }
        positive("sustained_lateral_force_n", self.sustained_lateral_force_n)?;
        positive(
            "sustained_axial_torque_nmm",
            self.sustained_axial_torque_nmm,
        )?;
        for (field, tier, limit) in [
            (
                "sustained_lateral_force_n",
                self.sustained_lateral_force_n,
                self.lateral_force_limit_n,
            ),
            (
                "sustained_axial_torque_nmm",
                self.sustained_axial_torque_nmm,
                self.axial_torque_limit_nmm,
            ),
        ] {
            if !(tier < limit) {
                return Err(WorkflowError::NotOrdered {
                    field,
                    index: 0,
                    value: to_f32(tier),
                });
            }
        }
        if self.sustained_samples == 0 {
            return Err(WorkflowError::ZeroCount {
                field: "sustained_samples",
            });
        }
        positive("tracking_error_limit_mm", self.tracking_error_limit_mm)?;
        positive("patient_speed_limit_mm_s", self.patient_speed_limit_mm_s)?;
        Ok(())
    }
}

impl<T: Real> WorkflowConfig<T> {
    /// A placeholder for a controller that is not initialised yet (`Controller::uninit`): zeros,
    /// not a valid value to compute with.
    pub(crate) const fn blank() -> Self {
        let z = T::ZERO;
        Self {
            insertion_force_n: z,
            cleaning_force_steps_n: [z; FORCE_STEPS],
            force_step_period: Duration::ZERO,
            reverse_torque_threshold_nmm: z,
            cleaning_rpm: z,
            reverse_rpm: z,
            reverse_duration: Duration::ZERO,
            max_consecutive_reverses: 0,
            reverse_clear_time: Duration::ZERO,
            disengage_force_n: z,
            working_length_mm: None,
            lateral_force_limit_n: z,
            axial_torque_limit_nmm: z,
            sustained_lateral_force_n: z,
            sustained_axial_torque_nmm: z,
            sustained_samples: 0,
            tracking_error_limit_mm: z,
            patient_speed_limit_mm_s: z,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ok() -> WorkflowConfig<f64> {
        WorkflowConfig::with_working_length(20.0)
    }

    fn field_of(e: WorkflowError) -> &'static str {
        match e {
            WorkflowError::InvalidParameter { field, .. }
            | WorkflowError::ZeroPeriod { field }
            | WorkflowError::NotOrdered { field, .. }
            | WorkflowError::ZeroCount { field } => field,
            WorkflowError::MissingWorkingLength => "working_length_mm",
        }
    }

    // F14
    #[test]
    fn defaults_are_the_papers() {
        let c = ok();
        assert_eq!(c.insertion_force_n, 0.4);
        assert_eq!(c.cleaning_force_steps_n, [0.4, 0.6, 0.8, 1.0]);
        assert_eq!(c.force_step_period, Duration::from_secs(15));
        assert_eq!(c.reverse_torque_threshold_nmm, 8.0);
        assert_eq!((c.cleaning_rpm, c.reverse_rpm), (150.0, 250.0));
        assert_eq!(c.reverse_duration, Duration::from_secs(1));
        assert_eq!(c.disengage_force_n, 0.8);
        assert_eq!(
            (c.lateral_force_limit_n, c.axial_torque_limit_nmm),
            (3.9, 12.0)
        );
        assert_eq!(
            (c.tracking_error_limit_mm, c.patient_speed_limit_mm_s),
            (1.5, 2.5)
        );
        assert_eq!(c.max_desired_force_n(), 1.0);
        assert!(c.validate().is_ok());
        assert_eq!(
            WorkflowConfig::<f64>::default().validate(),
            Err(WorkflowError::MissingWorkingLength)
        );
    }

    // F14: every real-valued field refuses NaN, ±inf, zero and a negative value.
    #[test]
    fn every_scalar_field_is_checked() {
        type Set = fn(&mut WorkflowConfig<f64>, f64);
        let fields: [(&str, Set); 15] = [
            ("insertion_force_n", |c, v| c.insertion_force_n = v),
            ("cleaning_force_steps_n", |c, v| {
                c.cleaning_force_steps_n[0] = v
            }),
            ("cleaning_force_steps_n", |c, v| {
                c.cleaning_force_steps_n[3] = v
            }),
            ("reverse_torque_threshold_nmm", |c, v| {
                c.reverse_torque_threshold_nmm = v
            }),
            ("cleaning_rpm", |c, v| c.cleaning_rpm = v),
            ("reverse_rpm", |c, v| c.reverse_rpm = v),
            ("disengage_force_n", |c, v| c.disengage_force_n = v),
            ("working_length_mm", |c, v| c.working_length_mm = Some(v)),
            ("lateral_force_limit_n", |c, v| c.lateral_force_limit_n = v),
            ("axial_torque_limit_nmm", |c, v| {
                c.axial_torque_limit_nmm = v
            }),
            ("sustained_lateral_force_n", |c, v| {
                c.sustained_lateral_force_n = v
            }),
            ("sustained_axial_torque_nmm", |c, v| {
                c.sustained_axial_torque_nmm = v
            }),
            ("tracking_error_limit_mm", |c, v| {
                c.tracking_error_limit_mm = v
            }),
            ("patient_speed_limit_mm_s", |c, v| {
                c.patient_speed_limit_mm_s = v
            }),
            ("insertion_force_n", |c, v| c.insertion_force_n = v),
        ];
        for (name, set) in fields {
            for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 0.0, -1.0] {
                let mut c = ok();
                set(&mut c, bad);
                let e = c.validate().expect_err(name);
                assert_eq!(field_of(e), name, "{name} = {bad}: {e}");
            }
        }
    }

    // F14
    #[test]
    fn periods_counts_and_order_are_checked() {
        let mut c = ok();
        c.force_step_period = Duration::ZERO;
        assert_eq!(
            c.validate(),
            Err(WorkflowError::ZeroPeriod {
                field: "force_step_period"
            })
        );
        let mut c = ok();
        c.reverse_duration = Duration::ZERO;
        assert_eq!(field_of(c.validate().unwrap_err()), "reverse_duration");
        let mut c = ok();
        c.reverse_clear_time = Duration::ZERO;
        assert_eq!(field_of(c.validate().unwrap_err()), "reverse_clear_time");
        let mut c = ok();
        c.max_consecutive_reverses = 0;
        assert_eq!(
            field_of(c.validate().unwrap_err()),
            "max_consecutive_reverses"
        );
        let mut c = ok();
        c.cleaning_force_steps_n = [0.4, 0.8, 0.6, 1.0];
        assert_eq!(
            c.validate(),
            Err(WorkflowError::NotOrdered {
                field: "cleaning_force_steps_n",
                index: 2,
                value: 0.6
            })
        );
        // Equal steps are allowed (a constant force).
        c.cleaning_force_steps_n = [0.5; FORCE_STEPS];
        assert!(c.validate().is_ok());
        let mut c = ok();
        c.reverse_torque_threshold_nmm = 12.0;
        assert_eq!(
            field_of(c.validate().unwrap_err()),
            "reverse_torque_threshold_nmm"
        );
        c.reverse_torque_threshold_nmm = 11.9;
        assert!(c.validate().is_ok());
        // The sustained tiers sit below the instant limits.
        let mut c = ok();
        c.sustained_lateral_force_n = 3.9;
        assert_eq!(
            field_of(c.validate().unwrap_err()),
            "sustained_lateral_force_n"
        );
        let mut c = ok();
        c.sustained_axial_torque_nmm = 12.5;
        assert_eq!(
            field_of(c.validate().unwrap_err()),
            "sustained_axial_torque_nmm"
        );
        let mut c = ok();
        c.sustained_samples = 0;
        assert_eq!(field_of(c.validate().unwrap_err()), "sustained_samples");
    }

    #[test]
    fn errors_display() {
        extern crate std;
        use std::string::ToString;
        let e = WorkflowError::InvalidParameter {
            field: "cleaning_rpm",
            value: -1.0,
        };
        assert_eq!(
            e.to_string(),
            "invalid workflow parameter cleaning_rpm = -1"
        );
        assert!(!WorkflowError::MissingWorkingLength.to_string().is_empty());
    }
}
