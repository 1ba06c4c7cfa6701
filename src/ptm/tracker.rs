//! The per-tick PTM block: validated string lengths in, pose of {A} in {B} out.
//!
//! Each [`Tracker::update`] checks the six lengths (finite, inside the sensor range, inside the
//! stroke around the registered lengths), warm-starts the [`Solver`] from the previous estimate
//! (optionally extrapolated by the last motion), and accepts the solution only if the Jacobian is
//! well conditioned and the pose did not jump. On any error the tracker keeps its last good pose and
//! the next good sample is solved from there: no pose is ever reported from bad data (F2–F5).
//! With sample times ([`Tracker::update_at`]) a string changing faster than any plausible motion
//! is refused too (F3, [`PtmError::ImplausibleRate`]).

use nalgebra::Isometry3;

use super::{Geometry, PtmError, STRINGS, Solver};
use crate::num::Real;
use crate::num::{lit, to_f32};
use crate::time::Instant;

/// Tracker settings. Build with [`TrackerConfig::default`] (the paper's values) and adjust fields;
/// [`TrackerConfig::validate`] says what is wrong.
///
/// ```
/// use endoctl::ptm::TrackerConfig;
/// let mut c = TrackerConfig::<f64>::default();
/// c.max_jump_mm = 1.0;
/// assert!(c.validate().is_ok());
/// c.max_iterations = 0;
/// assert!(c.validate().is_err());
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub struct TrackerConfig<T: Real> {
    /// Convergence tolerance on ‖IK(p) − l‖₂, mm. Default 1e-10 mm for `f64` (the paper's) and
    /// 1e-4 mm for `f32`, whose rounding floor on 40–60 mm lengths is about 1e-5 mm.
    pub tolerance: T,
    /// Newton–Raphson iteration cap per update (bounded work). Default 30: a warm start needs 1–3,
    /// a cold start 20 mm away needs up to about 10. At most
    /// [`MAX_ITERATIONS_LIMIT`](super::MAX_ITERATIONS_LIMIT) (F14).
    pub max_iterations: u32,
    /// Largest accepted 1-norm condition number of the scaled Jacobian (see
    /// [`kinematics`](super::kinematics)); the paper: 1000.
    pub max_condition: T,
    /// Allowed change of each string from its registered length, mm (exclusive: reaching it is the
    /// stroke limit). The paper: ±19 mm of the 38 mm stroke.
    pub half_stroke_mm: T,
    /// Absolute measuring range of the potentiometers, mm, `(min, max)` inclusive; `None` checks
    /// only that lengths are positive.
    pub sensor_range_mm: Option<(T, T)>,
    /// Largest plausible distance between two consecutive accepted estimates, mm (origin of {A}).
    /// Default 2 mm.
    pub max_jump_mm: T,
    /// Largest plausible rotation between two consecutive accepted estimates, degrees. Default 2°.
    pub max_jump_deg: T,
    /// Largest plausible rate of change of any one string length between two timed samples
    /// ([`Tracker::update_at`]), mm/s (F3, [`PtmError::ImplausibleRate`]). Default 250 mm/s,
    /// i.e. 0.5 mm per 2 ms sample. Why this number: what the strings can really do is the
    /// robot's motion plus the patient's. The robot is limited by the admittance to 10 mm/s and
    /// 0.35 rad/s (at most about 30 mm/s of string length with the anchors within 50 mm of the
    /// file), and the patient's head moves at well under 100 mm/s even in a startle; 250 mm/s
    /// keeps a factor of two above their sum. A one-sample glitch is much faster: the 1.25 mm
    /// at which a glitch of the pose read as S3 speed through a 50 ms window is 625 mm/s at
    /// 500 Hz, and a glitch that passes this check (at most 0.5 mm on a string) would add at
    /// most α × 0.5 mm / 50 ms = 1 mm/s to the smoothed speed if the median let it through.
    pub max_string_rate_mm_s: T,
    /// Start each solve from the previous estimate extrapolated by the last inter-sample motion
    /// (constant velocity per sample) instead of the previous estimate itself. It only changes the
    /// starting point, never the accepted solution or the jump check. Default `true`.
    pub predict: bool,
}

impl<T: Real> Default for TrackerConfig<T> {
    fn default() -> Self {
        // f32's epsilon is 1.2e-7; f64's 2.2e-16.
        let tolerance = if T::default_epsilon() > lit(1e-10) {
            lit(1e-4)
        } else {
            lit(1e-10)
        };
        Self {
            tolerance,
            max_iterations: 30,
            max_condition: lit(1000.0),
            half_stroke_mm: lit(19.0),
            sensor_range_mm: None,
            max_jump_mm: lit(2.0),
            max_jump_deg: lit(2.0),
            max_string_rate_mm_s: lit(250.0),
            predict: true,
        }
    }
}

impl<T: Real> TrackerConfig<T> {
    /// Checks every field: finite and positive values, at least one iteration, an ordered sensor
    /// range with a positive lower end.
    pub fn validate(&self) -> Result<(), PtmError> {
        let pos = |x: T| x.is_finite() && x > T::zero();
        let bad = |field| Err(PtmError::InvalidConfig { field });
        if !pos(self.tolerance) {
            return bad("tolerance");
        }
        if self.max_iterations == 0 || self.max_iterations > super::MAX_ITERATIONS_LIMIT {
            return bad("max_iterations");
        }
        if !pos(self.max_condition) || self.max_condition < T::one() {
            return bad("max_condition");
        }
        if !pos(self.half_stroke_mm) {
            return bad("half_stroke_mm");
        }
        if let Some((lo, hi)) = self.sensor_range_mm
            && !(pos(lo) && hi.is_finite() && lo < hi)
        {
            return bad("sensor_range_mm");
        }
        if !pos(self.max_jump_mm) {
            return bad("max_jump_mm");
        }
        if !pos(self.max_jump_deg) {
            return bad("max_jump_deg");
        }
        if !pos(self.max_string_rate_mm_s) {
            return bad("max_string_rate_mm_s");
        }
        Ok(())
    }
}

/// One accepted pose estimate.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Estimate<T: Real> {
    /// Pose of the anchor frame {A} in the base frame {B} (translation in mm).
    pub pose: Isometry3<T>,
    /// Newton–Raphson iterations this estimate took.
    pub iterations: u32,
    /// ‖IK(pose) − l‖₂ of the measured lengths, mm, as the solver evaluated it (square-root-free
    /// form near the solution, equal to the exact value to a relative 1e-12 in f64 and 1e-6 in
    /// f32; see [`Solver`]).
    pub residual: T,
    /// 1-norm condition number of the scaled Jacobian at the pose (dimensionless; rotation
    /// columns divided by the geometry's lever, see [`kinematics`](super::kinematics)).
    pub condition: T,
}

/// The warm-started PTM pose tracker (module docs).
#[derive(Clone, Copy, Debug)]
pub struct Tracker<T: Real> {
    geometry: Geometry<T>,
    config: TrackerConfig<T>,
    /// cos(max_jump_deg / 2), precomputed.
    jump_cos_half: T,
    solver: Solver<T>,
    initial: Isometry3<T>,
    last: Option<Estimate<T>>,
    /// The estimate before `last`, when both came from consecutive accepted samples.
    before_last: Option<Isometry3<T>>,
    reference: Option<[T; STRINGS]>,
    registered: Option<Isometry3<T>>,
    /// The lengths of the last accepted timed sample and its time (the rate check's reference).
    last_lengths: Option<(Instant, [T; STRINGS])>,
}

impl<T: Real> Tracker<T> {
    /// A tracker for `geometry`. `initial` is only the first guess of the first solve (a pose of {A}
    /// in {B}, mm); nothing is registered yet.
    ///
    /// Refuses an invalid `config` or a non-finite `initial` (F14,
    /// [`PtmError::InvalidConfig`] naming the field).
    ///
    /// ```
    /// use endoctl::nalgebra::Isometry3;
    /// use endoctl::ptm::{Geometry, PtmError, Tracker, TrackerConfig};
    /// let g = Geometry::<f64>::posterior();
    /// let truth = Isometry3::translation(0.5, 1.0, -2.0);
    /// let mut tracker = Tracker::new(g, TrackerConfig::default(), Isometry3::identity())?;
    /// let est = tracker.update(&g.string_lengths(&truth))?;
    /// assert!((est.pose.translation.vector - truth.translation.vector).norm() < 1e-9);
    ///
    /// let mut c = TrackerConfig::<f32>::default();
    /// c.tolerance = f32::NAN;
    /// assert!(Tracker::new(Geometry::posterior(), c, Isometry3::identity()).is_err());
    /// # Ok::<(), PtmError>(())
    /// ```
    pub fn new(
        geometry: Geometry<T>,
        config: TrackerConfig<T>,
        initial: Isometry3<T>,
    ) -> Result<Self, PtmError> {
        config.validate()?;
        let finite = crate::num::all_finite(initial.translation.vector.iter())
            && crate::num::all_finite(initial.rotation.coords.iter());
        if !finite {
            return Err(PtmError::InvalidConfig { field: "initial" });
        }
        let half_rad = config.max_jump_deg * lit(core::f64::consts::PI / 360.0);
        Ok(Self {
            geometry,
            config,
            jump_cos_half: half_rad.cos(),
            solver: Solver::new(),
            initial,
            last: None,
            before_last: None,
            reference: None,
            registered: None,
            last_lengths: None,
        })
    }

    /// The geometry.
    pub fn geometry(&self) -> &Geometry<T> {
        &self.geometry
    }

    /// The configuration.
    pub fn config(&self) -> &TrackerConfig<T> {
        &self.config
    }

    /// The last accepted estimate, if any.
    pub fn last(&self) -> Option<&Estimate<T>> {
        self.last.as_ref()
    }

    /// The registered pose p_d of {A} in {B}, once [`Tracker::register`] succeeded.
    pub fn registered_pose(&self) -> Option<&Isometry3<T>> {
        self.registered.as_ref()
    }

    /// The registered string lengths (stroke reference), mm.
    pub fn registered_lengths(&self) -> Option<&[T; STRINGS]> {
        self.reference.as_ref()
    }

    /// The paper's p_d moment: solves `lengths` and, if they give a valid estimate, makes them the
    /// stroke reference and the pose the registered one. The stroke check (the lengths define it)
    /// and the jump check (a new registration follows a repositioning, e.g. after a file
    /// exchange) are skipped; everything else is checked as in [`Tracker::update`], starting from
    /// the last estimate. On error nothing changes.
    ///
    /// ```
    /// use endoctl::nalgebra::Isometry3;
    /// use endoctl::ptm::{Geometry, Tracker, TrackerConfig};
    /// let g = Geometry::<f64>::posterior();
    /// let mut t = Tracker::new(g, TrackerConfig::default(), Isometry3::identity()).unwrap();
    /// let l = g.string_lengths(&Isometry3::translation(0.0, 0.0, 1.0));
    /// t.register(&l).unwrap();
    /// assert_eq!(t.registered_lengths(), Some(&l));
    /// ```
    pub fn register(&mut self, lengths: &[T; STRINGS]) -> Result<Estimate<T>, PtmError> {
        let est = self.solve(lengths, false, None)?;
        self.reference = Some(*lengths);
        self.registered = Some(est.pose);
        Ok(est)
    }

    /// [`Tracker::register`] of a sample taken at `at`, which also becomes the reference of the
    /// next [`Tracker::update_at`]'s rate check.
    ///
    /// ```
    /// use endoctl::nalgebra::Isometry3;
    /// use endoctl::ptm::{Geometry, Tracker, TrackerConfig};
    /// use endoctl::Instant;
    /// let g = Geometry::<f64>::posterior();
    /// let mut t = Tracker::new(g, TrackerConfig::default(), Isometry3::identity()).unwrap();
    /// let l = g.string_lengths(&Isometry3::identity());
    /// t.register_at(&l, Instant::from_micros(2_000)).unwrap();
    /// assert_eq!(t.registered_lengths(), Some(&l));
    /// ```
    pub fn register_at(
        &mut self,
        lengths: &[T; STRINGS],
        at: Instant,
    ) -> Result<Estimate<T>, PtmError> {
        let est = self.solve(lengths, false, Some(at))?;
        self.reference = Some(*lengths);
        self.registered = Some(est.pose);
        Ok(est)
    }

    /// Forgets the estimate history (not the registration) and makes `guess` the next starting
    /// point: the way out after the patient really moved farther than the jump limit while
    /// samples were refused (a decision for the application, not for the tracker).
    pub fn reseed(&mut self, guess: Isometry3<T>) {
        self.initial = guess;
        self.last = None;
        self.before_last = None;
        self.last_lengths = None;
        self.solver.clear();
    }

    /// Estimates the pose from six measured string lengths (mm, string s1 first).
    ///
    /// Errors, checked in this order, each leaving the last good estimate in place: invalid
    /// configuration; [`PtmError::NonFiniteLength`] (NaN, ±inf, subnormal); [`PtmError::OutOfSensorRange`]
    /// (outside the configured range, or not positive); [`PtmError::StrokeExceeded`] (once
    /// registered, |l − l_reg| ≥ half stroke); [`PtmError::NotConverged`] / [`PtmError::Diverged`];
    /// [`PtmError::IllConditioned`]; [`PtmError::Jump`] (after the first accepted estimate);
    /// with [`Tracker::update_at`], [`PtmError::ImplausibleRate`].
    ///
    /// ```
    /// use endoctl::nalgebra::Isometry3;
    /// use endoctl::ptm::{Geometry, PtmError, Tracker, TrackerConfig};
    /// let g = Geometry::<f64>::posterior();
    /// let mut t = Tracker::new(g, TrackerConfig::default(), Isometry3::identity()).unwrap();
    /// let mut l = g.string_lengths(&Isometry3::identity());
    /// assert!(t.update(&l).is_ok());
    /// l[3] = f64::NAN;
    /// assert_eq!(t.update(&l), Err(PtmError::NonFiniteLength { string: 3 }));
    /// ```
    ///
    /// Without a sample time there is no rate check: the controller uses [`Tracker::update_at`].
    pub fn update(&mut self, lengths: &[T; STRINGS]) -> Result<Estimate<T>, PtmError> {
        self.solve(lengths, true, None)
    }

    /// [`Tracker::update`] of a sample taken at `at` (the sensor's sample time), with one more
    /// check after the jump check: no string may have changed faster than
    /// [`TrackerConfig::max_string_rate_mm_s`] since the last accepted timed sample
    /// ([`PtmError::ImplausibleRate`], F3: a one-sample glitch too small for the jump check).
    ///
    /// ```
    /// use endoctl::nalgebra::Isometry3;
    /// use endoctl::ptm::{Geometry, PtmError, Tracker, TrackerConfig};
    /// use endoctl::Instant;
    /// let g = Geometry::<f64>::posterior();
    /// let mut t = Tracker::new(g, TrackerConfig::default(), g.nominal_pose()).unwrap();
    /// let mut l = g.string_lengths(&g.nominal_pose());
    /// assert!(t.update_at(&l, Instant::from_micros(2_000)).is_ok());
    /// l[2] += 0.8; // 0.8 mm in 2 ms: 400 mm/s, within the 2 mm jump limit
    /// assert!(matches!(
    ///     t.update_at(&l, Instant::from_micros(4_000)),
    ///     Err(PtmError::ImplausibleRate { string: 2, .. })
    /// ));
    /// ```
    pub fn update_at(
        &mut self,
        lengths: &[T; STRINGS],
        at: Instant,
    ) -> Result<Estimate<T>, PtmError> {
        self.solve(lengths, true, Some(at))
    }

    fn solve(
        &mut self,
        lengths: &[T; STRINGS],
        tracking: bool,
        at: Option<Instant>,
    ) -> Result<Estimate<T>, PtmError> {
        let result = self.try_solve(lengths, tracking, at);
        match result {
            Ok(est) => {
                self.before_last = self.last.map(|e| e.pose);
                self.last = Some(est);
                self.last_lengths = at.map(|t| (t, *lengths));
            }
            // The motion history is broken: the next solve starts at the last good pose.
            Err(_) => self.before_last = None,
        }
        result
    }

    /// `tracking`: an ordinary update (stroke and jump checks on) rather than a registration.
    fn try_solve(
        &mut self,
        lengths: &[T; STRINGS],
        tracking: bool,
        at: Option<Instant>,
    ) -> Result<Estimate<T>, PtmError> {
        let cfg = &self.config;
        if !usual_lengths(lengths, cfg.sensor_range_mm) {
            check_lengths(lengths, cfg.sensor_range_mm)?;
        }
        if let (true, Some(reference)) = (tracking, &self.reference) {
            for (i, (l, r)) in lengths.iter().zip(reference).enumerate() {
                let deviation = *l - *r;
                if !(deviation.abs() < cfg.half_stroke_mm) {
                    return Err(PtmError::StrokeExceeded {
                        string: i as u8,
                        deviation_mm: to_f32(deviation),
                        limit_mm: to_f32(cfg.half_stroke_mm),
                    });
                }
            }
        }
        let guess = match (&self.last, &self.before_last) {
            (Some(last), Some(before)) if cfg.predict => predict(before, &last.pose),
            (Some(last), _) => last.pose,
            (None, _) => self.initial,
        };
        let sol = self.solver.solve(
            &self.geometry,
            lengths,
            &guess,
            cfg.tolerance,
            cfg.max_iterations,
        )?;
        if !(sol.condition <= cfg.max_condition) {
            return Err(PtmError::IllConditioned {
                condition: to_f32(sol.condition),
                limit: to_f32(cfg.max_condition),
            });
        }
        if let (true, Some(last)) = (tracking, &self.last) {
            let dt = crate::fastmath::norm(
                &(sol.pose.translation.vector - last.pose.translation.vector),
            );
            // cos(θ/2) = |q₁·q₂|: the rotation test needs no trigonometry on the accepting path.
            let cos_half = sol
                .pose
                .rotation
                .coords
                .dot(&last.pose.rotation.coords)
                .abs();
            if !(dt <= cfg.max_jump_mm && cos_half >= self.jump_cos_half) {
                let da = sol.pose.rotation.angle_to(&last.pose.rotation)
                    * lit(180.0 / core::f64::consts::PI);
                return Err(PtmError::Jump {
                    translation_mm: to_f32(dt),
                    rotation_deg: to_f32(da),
                });
            }
        }
        if let (true, Some(now), Some((then, previous))) = (tracking, at, &self.last_lengths) {
            check_rate(lengths, previous, now, *then, cfg.max_string_rate_mm_s)?;
        }
        Ok(Estimate {
            pose: sol.pose,
            iterations: sol.iterations,
            residual: sol.residual,
            condition: sol.condition,
        })
    }
}

/// The usual case of [`check_lengths`], without a branch a string: every length in [lo', hi']
/// (lo' the larger of the range's low end and the smallest normal f32, hi' the range's high end
/// or the largest finite value) is finite, not subnormal and in range, and NaN fails it. Only a
/// `false` goes on to `check_lengths`, which names the string and the error (about 100
/// instructions a tick less on the Cortex-M4F than checking each string there).
fn usual_lengths<T: Real>(lengths: &[T; STRINGS], range: Option<(T, T)>) -> bool {
    let tiny: T = lit(f64::from(f32::MIN_POSITIVE));
    let (lo, hi) = match range {
        Some((lo, hi)) => (if lo > tiny { lo } else { tiny }, hi),
        None => (tiny, T::max_value().unwrap_or_else(T::one)),
    };
    let mut usual = true;
    for l in lengths {
        usual &= (*l >= lo) & (*l <= hi);
    }
    usual
}

/// F1, F2: the first length that is not finite, subnormal (below the smallest normal f32, in
/// either scalar) or outside `range` (`None`: not positive), as its error.
fn check_lengths<T: Real>(lengths: &[T; STRINGS], range: Option<(T, T)>) -> Result<(), PtmError> {
    let tiny: T = lit(f64::from(f32::MIN_POSITIVE));
    for (i, l) in lengths.iter().enumerate() {
        let string = i as u8;
        if !l.is_finite() || (*l != T::zero() && l.abs() < tiny) {
            return Err(PtmError::NonFiniteLength { string });
        }
        let in_range = match range {
            Some((lo, hi)) => *l >= lo && *l <= hi,
            None => *l > T::zero(),
        };
        if !in_range {
            return Err(PtmError::OutOfSensorRange {
                string,
                length_mm: to_f32(*l),
            });
        }
    }
    Ok(())
}

/// F3: every string's change from `previous` (taken at `then`) to `lengths` (at `now`) within
/// `limit` mm/s. The interval is taken in either direction; a change in no time at all is an
/// infinite rate (refused unless the lengths are equal).
fn check_rate<T: Real>(
    lengths: &[T; STRINGS],
    previous: &[T; STRINGS],
    now: Instant,
    then: Instant,
    limit: T,
) -> Result<(), PtmError> {
    let dt = now
        .checked_duration_since(then)
        .or_else(|| then.checked_duration_since(now))
        .map_or(T::zero(), |d| d.as_secs_real::<T>());
    let max_step = limit * dt;
    for (i, (l, p)) in lengths.iter().zip(previous).enumerate() {
        let step = (*l - *p).abs();
        // Written so that NaN fails it (F2).
        if !(step <= max_step) {
            let rate = if dt > T::zero() {
                to_f32(step / dt)
            } else {
                f32::INFINITY
            };
            return Err(PtmError::ImplausibleRate {
                string: i as u8,
                rate_mm_s: rate,
                limit_mm_s: to_f32(limit),
            });
        }
    }
    Ok(())
}

/// Constant-velocity extrapolation of the last two estimates: t₂ = 2t₁ − t₀ and q₂ = q₁ q₀⁻¹ q₁
/// (the last rotation increment applied once more on the left).
fn predict<T: Real>(before: &Isometry3<T>, last: &Isometry3<T>) -> Isometry3<T> {
    let t0 = before.translation.vector;
    let t1 = last.translation.vector;
    let q1 = last.rotation.into_inner();
    let q = q1 * before.rotation.into_inner().conjugate() * q1;
    Isometry3::from_parts(
        nalgebra::Translation3::from(t1 + t1 - t0),
        super::solver::normalize(q),
    )
}

impl<T: Real> TrackerConfig<T> {
    /// A placeholder for a controller that is not initialised yet (`Controller::uninit`): zeros,
    /// not a valid value to compute with.
    pub(crate) const fn blank() -> Self {
        Self {
            tolerance: T::ZERO,
            max_iterations: 0,
            max_condition: T::ZERO,
            half_stroke_mm: T::ZERO,
            sensor_range_mm: None,
            max_jump_mm: T::ZERO,
            max_jump_deg: T::ZERO,
            max_string_rate_mm_s: T::ZERO,
            predict: false,
        }
    }
}

impl<T: Real> Tracker<T> {
    /// A placeholder for a controller that is not initialised yet (`Controller::uninit`): zeros,
    /// not a valid value to compute with.
    pub(crate) const fn blank() -> Self {
        Self {
            geometry: Geometry::blank(),
            config: TrackerConfig::blank(),
            jump_cos_half: T::ZERO,
            solver: Solver::blank(),
            initial: crate::num::identity_isometry(),
            last: None,
            before_last: None,
            reference: None,
            registered: None,
            last_lengths: None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// F2: the branch-free usual case accepts exactly what the string-by-string checks accept,
    /// for every edge value in every string, with and without a sensor range, in f32 and f64.
    fn usual_lengths_implies_the_checks_pass<T: Real>() {
        let tiny = f64::from(f32::MIN_POSITIVE);
        let edges = [
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::MAX,
            -f64::MAX,
            0.0,
            -0.0,
            tiny / 4.0,
            tiny,
            -tiny,
            1e-3,
            -35.0,
            10.0,
            10.0 - 1e-9,
            35.0,
            60.0,
            60.0 + 1e-9,
            1e6,
        ];
        let ranges = [None, Some((lit::<T>(10.0), lit::<T>(60.0)))];
        let mut usual = 0;
        for range in ranges {
            for (s, e) in (0..STRINGS).flat_map(|s| edges.iter().map(move |e| (s, *e))) {
                let mut l = [lit::<T>(35.0); STRINGS];
                if let Some(x) = l.get_mut(s) {
                    *x = lit(e);
                }
                let checked = check_lengths(&l, range);
                // With a low end above the smallest normal f32 (and without a range) the usual
                // case is exact: it fails exactly when a check does.
                let fast = usual_lengths(&l, range);
                assert_eq!(fast, checked.is_ok(), "string {s} = {e}, range {range:?}");
                usual += usize::from(fast);
            }
        }
        // Not vacuous: the in-range values took the usual path.
        assert!(usual >= 2 * STRINGS * 2, "{usual}");
    }

    #[test]
    fn f2_usual_lengths_implies_the_checks_pass_f32() {
        usual_lengths_implies_the_checks_pass::<f32>();
    }

    #[test]
    fn f2_usual_lengths_implies_the_checks_pass_f64() {
        usual_lengths_implies_the_checks_pass::<f64>();
    }
}
