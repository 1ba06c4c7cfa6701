//! Approach limiter (docs/faults.md F12): the file slows down as it nears a target depth — the
//! working length, and after a Reverse the deepest point reached before it — so that the robot's
//! latency and the position loop's lag do not carry the tip past it.
//!
//! With d the remaining distance to the target (mm, target − depth; > 0 while short of it), the
//! insertion speed v_z (+z of {F}, into the canal) is capped at
//!
//! v_cap(d) = clamp(k · (d − margin), v_min, v_free) for d > 0, and v_cap(d) = 0 for d ≤ 0.
//!
//! Far from the target the cap is v_free, at least the position loop's own limit by default, so
//! nothing changes there. Within v_free / k + margin of it the speed falls linearly with the
//! distance (an exponential approach with time constant 1/k), and the last `margin` mm are
//! covered at v_min: the depth the workflow compares with the working length is the PTM's, and
//! the true tip may be ahead of it by the PTM's depth error, so the creep speed must already hold
//! when the measured depth is still `margin` short. v_min > 0 makes sure the target is reached
//! (the workflow disengages only at the working length). What is left to overshoot is roughly
//! v_min × (latency + 1/k_p): the command-to-motion latency of the robot plus the lag of the
//! position loop, e.g. 0.5 mm/s × (4 ms + 0.2 s) ≈ 0.1 mm. The controller applies it to the
//! velocity at which the hybrid's position target advances (ṗ_adm, an {F} twist), so the lead of
//! the target over the file stays v_cap / k_p and the patient is still followed at full speed
//! (module docs of [`controller`](super)).
//!
//! Only the insertion component is limited: a withdrawal (v_z < 0), the lateral and the
//! rotational components pass unchanged, and the limiter never raises a speed. A non-finite
//! distance or command gives no command (`None`).

use nalgebra::Vector6;

use super::error::ConfigError;
use crate::num::{Real, lit};

/// Settings of the [`ApproachLimiter`] (module docs).
///
/// ```
/// use endoctl::controller::ApproachConfig;
/// let c = ApproachConfig::<f64>::default();
/// assert!(c.validate().is_ok());
/// assert_eq!((c.gain_per_s, c.min_speed_mm_s, c.free_speed_mm_s, c.margin_mm), (5.0, 0.5, 10.0, 0.15));
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub struct ApproachConfig<T: Real> {
    /// Slope k of the cap against the remaining distance, 1/s (finite, > 0): mm/s of insertion
    /// speed allowed per mm left. Default 5/s (the position loop's k_p on z: the cap falls no
    /// faster than the loop can follow).
    pub gain_per_s: T,
    /// Creep speed v_min, mm/s, into the canal (+z of {F}; finite, > 0, ≤ `free_speed_mm_s`):
    /// the cap within `margin_mm` of the target. Default 0.5 mm/s.
    pub min_speed_mm_s: T,
    /// Cap far from the target v_free, mm/s, into the canal (finite, > 0). Default 10 mm/s, the
    /// hybrid's own z limit: no effect away from the target.
    pub free_speed_mm_s: T,
    /// Distance before the target covered at `min_speed_mm_s`, mm (finite, ≥ 0): at least the
    /// PTM's depth error against the true tip. Default 0.15 mm (the tip is registered within
    /// 0.15 mm of the entrance, the string biases are within ±0.1 mm).
    pub margin_mm: T,
    /// How far the position target itself (the hybrid's z offset, the desired depth) may go
    /// beyond the working length, mm (finite, ≥ 0). The cap above acts on the file's measured
    /// depth, but the target leads the file by v / k_p (2 mm at 10 mm/s); in a canal that does
    /// not resist, the file would follow the target past the working length. The controller
    /// therefore also limits with the target's own remaining distance, working length + this
    /// − target depth, so the target stops here and the file, following it, still reaches the
    /// working length. Default 0.05 mm (docs/table-vi.md: the overshoot it removes, and why not 0.1).
    pub target_beyond_mm: T,
}

impl<T: Real> Default for ApproachConfig<T> {
    fn default() -> Self {
        Self {
            gain_per_s: lit(5.0),
            min_speed_mm_s: lit(0.5),
            free_speed_mm_s: lit(10.0),
            margin_mm: lit(0.15),
            target_beyond_mm: lit(0.05),
        }
    }
}

impl<T: Real> ApproachConfig<T> {
    /// Checks the settings (F14); names the first bad field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let positive = |x: T| x.is_finite() && x > T::zero();
        if !positive(self.gain_per_s) {
            return Err(ConfigError::Invalid {
                field: "approach.gain_per_s",
            });
        }
        if !positive(self.free_speed_mm_s) {
            return Err(ConfigError::Invalid {
                field: "approach.free_speed_mm_s",
            });
        }
        if !(positive(self.min_speed_mm_s) && self.min_speed_mm_s <= self.free_speed_mm_s) {
            return Err(ConfigError::Invalid {
                field: "approach.min_speed_mm_s",
            });
        }
        if !(self.margin_mm.is_finite() && self.margin_mm >= T::zero()) {
            return Err(ConfigError::Invalid {
                field: "approach.margin_mm",
            });
        }
        if !(self.target_beyond_mm.is_finite() && self.target_beyond_mm >= T::zero()) {
            return Err(ConfigError::Invalid {
                field: "approach.target_beyond_mm",
            });
        }
        Ok(())
    }
}

/// Caps the insertion speed by the remaining distance to a target depth (module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct ApproachLimiter<T: Real> {
    config: ApproachConfig<T>,
}

impl<T: Real> ApproachLimiter<T> {
    /// Validates `config` (F14) and builds the limiter.
    ///
    /// ```
    /// use endoctl::controller::{ApproachConfig, ApproachLimiter};
    /// let l = ApproachLimiter::new(ApproachConfig::<f64>::default())?;
    /// assert_eq!(l.cap_mm_s(5.0), Some(10.0)); // far away: v_free
    /// assert!((l.cap_mm_s(0.35).unwrap() - 1.0).abs() < 1e-12); // 5/s × (0.35 − 0.15) mm
    /// assert_eq!(l.cap_mm_s(0.1), Some(0.5)); // within the margin: v_min
    /// assert_eq!(l.cap_mm_s(0.0), Some(0.0)); // at or past the target: no insertion
    /// let mut bad = ApproachConfig::<f64>::default();
    /// bad.min_speed_mm_s = 20.0;
    /// assert!(ApproachLimiter::new(bad).is_err());
    /// # Ok::<(), endoctl::ConfigError>(())
    /// ```
    pub fn new(config: ApproachConfig<T>) -> Result<Self, ConfigError> {
        config.validate()?;
        Ok(Self { config })
    }

    /// The settings.
    pub fn config(&self) -> &ApproachConfig<T> {
        &self.config
    }

    /// The cap v_cap(d) on the insertion speed, mm/s (≥ 0), for a remaining distance
    /// `remaining_mm` (target − depth, mm); `None` when it is not finite.
    pub fn cap_mm_s(&self, remaining_mm: T) -> Option<T> {
        if !remaining_mm.is_finite() {
            return None;
        }
        if !(remaining_mm > T::zero()) {
            return Some(T::zero());
        }
        let c = &self.config;
        let v = c.gain_per_s * (remaining_mm - c.margin_mm);
        // NaN-safe by construction: every operand is finite here.
        Some(if v > c.free_speed_mm_s {
            c.free_speed_mm_s
        } else if v < c.min_speed_mm_s {
            c.min_speed_mm_s
        } else {
            v
        })
    }

    /// The {F} twist `command` ((v_x, v_y, v_z) mm/s, (ω_x, ω_y, ω_z) rad/s; +z into the canal)
    /// with v_z lowered to [`cap_mm_s`](Self::cap_mm_s)`(remaining_mm)` when it is faster into
    /// the canal; every other component, and a v_z at or below the cap (a withdrawal included),
    /// passes unchanged. `None` (no command) when the distance or any component is not finite.
    ///
    /// ```
    /// use endoctl::controller::{ApproachConfig, ApproachLimiter};
    /// use endoctl::nalgebra::Vector6;
    /// let l = ApproachLimiter::new(ApproachConfig::<f64>::default())?;
    /// let twist = Vector6::new(0.3, -0.2, 8.0, 0.01, 0.0, 0.0);
    /// let near = l.step(0.35, &twist).unwrap();
    /// assert!((near.z - 1.0).abs() < 1e-12); // v_z down to 5/s × (0.35 − 0.15) mm = 1 mm/s
    /// assert_eq!((near.x, near.y, near.w), (0.3, -0.2, 0.01)); // nothing else touched
    /// let out = Vector6::new(0.0, 0.0, -8.0, 0.0, 0.0, 0.0);
    /// assert_eq!(l.step(0.0, &out), Some(out)); // withdrawal is never slowed
    /// assert_eq!(l.step(f64::NAN, &twist), None);
    /// # Ok::<(), endoctl::ConfigError>(())
    /// ```
    pub fn step(&self, remaining_mm: T, command: &Vector6<T>) -> Option<Vector6<T>> {
        if !crate::num::all_finite(command.iter()) {
            return None;
        }
        let cap = self.cap_mm_s(remaining_mm)?;
        let mut out = *command;
        if out.z > cap {
            out.z = cap;
        }
        Some(out)
    }
}

impl<T: Real> ApproachConfig<T> {
    /// A placeholder for a controller that is not initialised yet (`Controller::uninit`): zeros,
    /// not a valid value to compute with.
    pub(crate) const fn blank() -> Self {
        Self {
            gain_per_s: T::ZERO,
            min_speed_mm_s: T::ZERO,
            free_speed_mm_s: T::ZERO,
            margin_mm: T::ZERO,
            target_beyond_mm: T::ZERO,
        }
    }
}

impl<T: Real> ApproachLimiter<T> {
    /// A placeholder for a controller that is not initialised yet (`Controller::uninit`): zeros,
    /// not a valid value to compute with.
    pub(crate) const fn blank() -> Self {
        Self {
            config: ApproachConfig::blank(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn nan<T: Real>() -> T {
        T::zero() / T::zero()
    }

    fn limiter<T: Real>() -> ApproachLimiter<T> {
        ApproachLimiter::new(ApproachConfig::default()).unwrap()
    }

    fn twist<T: Real>(vz: f64) -> Vector6<T> {
        Vector6::new(0.4, -0.3, vz, 0.02, -0.01, 0.5).map(lit)
    }

    // F12: the cap falls with the distance and never raises a speed; only v_z into the canal.
    fn cap_law<T: Real>() {
        let l = limiter::<T>();
        let cap = |d: f64| l.cap_mm_s(lit(d)).unwrap();
        assert_eq!(cap(100.0), lit(10.0));
        assert_eq!(cap(2.15), lit(10.0));
        assert!((cap(1.15) - lit(5.0)).abs() < lit(1e-5));
        assert_eq!(cap(0.15), lit(0.5));
        assert_eq!(cap(0.001), lit(0.5));
        assert_eq!(cap(0.0), T::zero());
        assert_eq!(cap(-3.0), T::zero());
        // Monotone in the distance.
        let mut last = T::zero();
        for i in 0..400 {
            let c = cap(f64::from(i) * 0.01 - 0.5);
            assert!(c >= last);
            last = c;
        }
        for d in [-1.0, 0.0, 0.05, 0.2, 0.5, 1.0, 3.0, 50.0] {
            for vz in [-20.0, -0.5, 0.0, 0.3, 0.6, 2.0, 9.0, 30.0] {
                let cmd = twist::<T>(vz);
                let out = l.step(lit(d), &cmd).unwrap();
                // Never faster, same sign or zero, and nothing but v_z touched.
                assert!(out.z.abs() <= cmd.z.abs());
                assert!(out.z <= cap(d).max(cmd.z.min(T::zero())));
                for i in [0, 1, 3, 4, 5] {
                    assert_eq!(out[i], cmd[i]);
                }
                // F12: withdrawal is never slowed.
                if vz <= 0.0 {
                    assert_eq!(out.z, cmd.z);
                }
            }
        }
    }

    #[test]
    fn cap_law_f32() {
        cap_law::<f32>();
    }

    #[test]
    fn cap_law_f64() {
        cap_law::<f64>();
    }

    // F2/F12: nothing non-finite in, no command out.
    fn non_finite<T: Real>() {
        let l = limiter::<T>();
        let inf = T::one() / T::zero();
        for bad in [nan::<T>(), inf] {
            assert_eq!(l.cap_mm_s(bad), None);
            assert_eq!(l.step(bad, &twist(1.0)), None);
            let mut cmd = twist::<T>(1.0);
            cmd[4] = bad;
            assert_eq!(l.step(lit(5.0), &cmd), None);
            let mut cmd = twist::<T>(1.0);
            cmd.z = bad;
            assert_eq!(l.step(lit(5.0), &cmd), None);
        }
        assert_eq!(l.step(-inf, &twist(1.0)), None);
    }

    #[test]
    fn non_finite_gives_no_command_f32() {
        non_finite::<f32>();
    }

    #[test]
    fn non_finite_gives_no_command_f64() {
        non_finite::<f64>();
    }

    // F14: every field is checked and named.
    fn validation<T: Real>() {
        assert!(ApproachConfig::<T>::default().validate().is_ok());
        let field = |f: fn(&mut ApproachConfig<T>)| {
            let mut c = ApproachConfig::<T>::default();
            f(&mut c);
            match ApproachLimiter::new(c) {
                Err(ConfigError::Invalid { field }) => field,
                other => panic!("{other:?}"),
            }
        };
        assert_eq!(field(|c| c.gain_per_s = T::zero()), "approach.gain_per_s");
        assert_eq!(field(|c| c.gain_per_s = nan::<T>()), "approach.gain_per_s");
        assert_eq!(
            field(|c| c.free_speed_mm_s = -T::one()),
            "approach.free_speed_mm_s"
        );
        assert_eq!(
            field(|c| c.min_speed_mm_s = T::zero()),
            "approach.min_speed_mm_s"
        );
        assert_eq!(
            field(|c| c.min_speed_mm_s = lit(11.0)),
            "approach.min_speed_mm_s"
        );
        assert_eq!(field(|c| c.margin_mm = -T::one()), "approach.margin_mm");
        assert_eq!(field(|c| c.margin_mm = nan::<T>()), "approach.margin_mm");
        assert_eq!(
            field(|c| c.target_beyond_mm = -T::one()),
            "approach.target_beyond_mm"
        );
        assert_eq!(
            field(|c| c.target_beyond_mm = nan::<T>()),
            "approach.target_beyond_mm"
        );
    }

    #[test]
    fn validation_names_the_field_f32() {
        validation::<f32>();
    }

    #[test]
    fn validation_names_the_field_f64() {
        validation::<f64>();
    }
}
