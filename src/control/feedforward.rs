//! The patient-velocity feed-forward of variant (d) ([`Variant::FeedForward`](super::Variant)):
//! the twist the file must have to stay put relative to the tooth, estimated from the anchor's
//! pose in the robot base.
//!
//! # The signal
//! The anchor {A} (the patient's teeth) in the robot base {G} is ᴳT_A = ᴳT_R(q) · ᴿT_B · p_s:
//! the measured flange pose composed with the PTM pose, so the robot's own motion cancels and
//! what is left is the patient's (the same signal the F8 speed estimator differences,
//! `controller::SpeedEstimator`). The block keeps a ring of (time, ᴳT_A) and differences it over
//! a window of n samples:
//!
//! - ω = log(R_k R_{k−n}ᵀ) / Δt, the patient's angular velocity in {G} (rad/s);
//! - v_A = (t_k − t_{k−n}) / Δt, the velocity of the anchor's origin in {G} (mm/s);
//!
//! with Δt the true time between the two samples. Both go through a first-order low-pass
//! y ← y + β (x − y), β = 1 − e^{−2π f_c T}. The output is the velocity of the point of the
//! patient that is now at the file origin, and the patient's angular velocity, both in the axes
//! of {F} (ᴳT_F = ᴳT_R ᴿT_F, the measured file pose):
//! v_F = ᴳR_Fᵀ (v_A + ω × (p_F − t_k)), ω_F = ᴳR_Fᵀ ω — the same twist convention as the
//! hybrid's command ṗ_cmd (mm/s, rad/s of {F} in {F}). Moving the file with that twist keeps
//! ᴬT_F constant to first order.
//!
//! # Noise and lag (why a window and a filter)
//! A difference of consecutive 2 ms samples turns the PTM's 3.3 µm string noise (a few µm of
//! position noise of {A}) into about √2 × 5 µm / 2 ms ≈ 3.5 mm/s of velocity noise per axis: as
//! a command that would shake the file by more than the S3 speed. Differencing over n samples
//! divides it by n (25 samples, 50 ms: ≈ 0.14 mm/s), and the low-pass (5 Hz by default) by
//! about √(n T / 2τ) more. The price is lag: the window's difference is the mean velocity over
//! the window, i.e. the velocity of n T / 2 ago (25 ms), and the filter adds τ = 1 / (2π f_c)
//! (32 ms): about 57 ms in all. For the patient motions of the paper (Table V: 2.5 mm/s on a
//! 20 mm circle, 0.125 rad/s; Table VI: slower) a 57 ms lag leaves a velocity error below 1 % of
//! the speed, which the PD loop takes up as before.
//!
//! # Bounds and the safe state
//! Each output component is clamped to [`FeedForwardConfig::limit`] (mm/s on x, y, z, rad/s on
//! φ, ψ, θ; validated finite and > 0). A missing anchor pose (no PTM sample, a refused one, no
//! flange pose) gives a zero feed-forward for that tick and leaves the window as it is: the next
//! good sample is differenced over its true time span, unless that span exceeds twice the
//! window, when the window restarts (and the output is zero until it has filled again). A
//! non-finite input is refused with a typed error and changes nothing; the output is never NaN.

use nalgebra::{Isometry3, Vector3, Vector6};

use super::error::{ControlError, check_axes, check_rate, clamp_finite};
use crate::num::{Real, all_finite, lit};
use crate::time::Instant;

/// Largest window, in samples (the ring holds one more).
pub const FEEDFORWARD_WINDOW_CAPACITY: usize = 63;

/// Parameters of the feed-forward estimator (module docs).
///
/// ```
/// use endoctl::control::FeedForwardConfig;
/// let mut p = FeedForwardConfig::<f64>::default();
/// assert!(p.validate().is_ok());
/// p.limit[4] = 0.0;
/// assert!(p.validate().is_err());
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub struct FeedForwardConfig<T: Real> {
    /// The difference's window, in samples (1 ≤ n ≤ [`FEEDFORWARD_WINDOW_CAPACITY`]). Default
    /// 25 (50 ms at 500 Hz).
    pub window_samples: u32,
    /// Cut-off of the low-pass after the difference, Hz (finite, > 0). Default 5 Hz.
    pub cutoff_hz: T,
    /// Bound on each output component (finite, > 0): mm/s on x, y, z, rad/s on φ, ψ, θ of {F}.
    /// Default 4 mm/s (the S3 limit of 2.5 mm/s plus the motion a 5° swing about a pivot 30 mm
    /// away adds at the file) and 0.05 rad/s (2.9°/s, four times Table V's swing rate).
    pub limit: [T; 6],
    /// Leak of the admittance offset p_adm in (d), 1/s per axis (finite, 0 ≤ λ ≤ the tick
    /// rate): each tick p_adm ← (1 − λ T) p_adm + ṗ_adm T. In (c) p_adm is the pure integral
    /// of the force error, so a zero-mean force the sensor sees (handpiece vibration, sensor
    /// noise) walks it, and the PD moves the file with it; with a leak it is a low-pass of the
    /// force instead — a steady wall force f still moves the file by (k_a/b_a) f / λ (2 mm per N
    /// at λ = 10 /s on x, y), but the walk is bounded (its spread falls as 1/√λ). Default 10 /s
    /// on x, y, φ, ψ (the smallest of 2, 5, 10, 20 /s that keeps the Table V bench's walk below
    /// half of (c)'s on every seed measured; docs/feedforward.md has the sweep and its price) and
    /// 0 on z (the insertion push needs the integral) and θ (k_a = 0 there).
    pub offset_leak_per_s: [T; 6],
    /// Share of the admittance velocity ṗ_adm that (d) adds to its command, per axis
    /// (dimensionless, finite, 0 ≤ g ≤ 1): ṗ_cmd = sat(PD + ṗ_ff + g ∘ ṗ_adm). In (c) the file
    /// follows the admittance's target p_adm only through the PD, a lag of 1 / k_p inside the
    /// force loop; on the insertion axis that lag and the canal's axial stiffness make the push
    /// an under-damped loop (it overshoots its depth and rings for about 2 s). With g = 1 the
    /// file moves with the target and the PD only corrects what it misses. Default 1 on z (the
    /// push), 0 elsewhere. docs/feedforward.md.
    pub admittance_feedforward: [T; 6],
}

impl<T: Real> Default for FeedForwardConfig<T> {
    fn default() -> Self {
        Self {
            window_samples: 25,
            cutoff_hz: lit(5.0),
            limit: [4.0, 4.0, 4.0, 0.05, 0.05, 0.05].map(lit),
            offset_leak_per_s: [10.0, 10.0, 0.0, 10.0, 10.0, 0.0].map(lit),
            admittance_feedforward: [0.0, 0.0, 1.0, 0.0, 0.0, 0.0].map(lit),
        }
    }
}

impl<T: Real> FeedForwardConfig<T> {
    /// The window in range, the cut-off finite and positive, every limit finite and positive.
    pub fn validate(&self) -> Result<(), ControlError> {
        let n = self.window_samples as usize;
        if !(1..=FEEDFORWARD_WINDOW_CAPACITY).contains(&n) {
            return Err(ControlError::InvalidParameter {
                name: "feedforward.window_samples",
                axis: 255,
                value: self.window_samples as f32,
            });
        }
        let fc = self.cutoff_hz;
        if !(fc.is_finite() && fc > T::zero()) {
            return Err(ControlError::InvalidParameter {
                name: "feedforward.cutoff_hz",
                axis: 255,
                value: crate::num::to_f32(fc),
            });
        }
        check_axes("feedforward.limit", &self.limit, false)?;
        check_axes(
            "feedforward.offset_leak_per_s",
            &self.offset_leak_per_s,
            true,
        )?;
        check_axes(
            "feedforward.admittance_feedforward",
            &self.admittance_feedforward,
            true,
        )?;
        for (i, g) in self.admittance_feedforward.iter().enumerate() {
            if *g > T::one() {
                return Err(ControlError::InvalidParameter {
                    name: "feedforward.admittance_feedforward",
                    axis: i as u8,
                    value: crate::num::to_f32(*g),
                });
            }
        }
        Ok(())
    }
}

/// The feed-forward estimator (module docs).
#[derive(Clone, Copy, Debug)]
pub struct FeedForward<T: Real> {
    window: usize,
    beta: T,
    /// Twice the window's nominal span, s: a longer span restarts the window.
    max_span_s: T,
    limit: Vector6<T>,
    ring: [(Instant, Isometry3<T>); FEEDFORWARD_WINDOW_CAPACITY + 1],
    head: usize,
    count: usize,
    /// The filtered (ω, v_A) in {G}, rad/s and mm/s; `None` until the first window difference.
    filtered: Option<(Vector3<T>, Vector3<T>)>,
    /// The newest anchor origin in {G}, mm.
    anchor: Vector3<T>,
}

fn pose_finite<T: Real>(p: &Isometry3<T>) -> bool {
    all_finite(p.translation.vector.iter()) && all_finite(p.rotation.coords.iter())
}

impl<T: Real> FeedForward<T> {
    /// Validates `params` and builds the estimator for samples at `rate_hz` (the tick rate).
    ///
    /// ```
    /// use endoctl::control::{FeedForward, FeedForwardConfig};
    /// let ff = FeedForward::new(&FeedForwardConfig::<f64>::default(), 500.0).unwrap();
    /// assert_eq!(ff.window(), 25);
    /// assert!(FeedForward::new(&FeedForwardConfig::<f64>::default(), 0.0).is_err());
    /// ```
    pub fn new(params: &FeedForwardConfig<T>, rate_hz: T) -> Result<Self, ControlError> {
        let mut f = Self::blank();
        f.configure(params, rate_hz)?;
        Ok(f)
    }

    /// [`FeedForward::new`] in place (the controller's `init`): validates, sets the
    /// coefficients and empties the window without building a new ring (its 27 slots are
    /// only read below the count, which restarts at zero). On error nothing changes.
    pub(crate) fn configure(
        &mut self,
        params: &FeedForwardConfig<T>,
        rate_hz: T,
    ) -> Result<(), ControlError> {
        params.validate()?;
        let rate_hz = check_rate("rate_hz", rate_hz)?;
        let dt = T::one() / rate_hz;
        self.beta = T::one() - (-(T::two_pi() * params.cutoff_hz * dt)).exp();
        self.max_span_s = lit::<T>(2.0 * f64::from(params.window_samples)) * dt;
        self.window = params.window_samples as usize;
        self.limit = Vector6::from(params.limit);
        self.head = 0;
        self.count = 0;
        self.filtered = None;
        self.anchor = Vector3::zeros();
        Ok(())
    }

    /// The window, in samples.
    pub fn window(&self) -> usize {
        self.window
    }

    /// Forgets every sample and the filter (the output is zero until the window fills again).
    pub fn reset(&mut self) {
        self.count = 0;
        self.head = 0;
        self.filtered = None;
    }

    /// The filtered patient velocity in {G}: (ω rad/s, velocity of the anchor origin mm/s),
    /// `None` before the first window has filled.
    pub fn velocity_in_base(&self) -> Option<(Vector3<T>, Vector3<T>)> {
        self.filtered
    }

    /// One tick. `anchor` is ᴳT_A sampled at `at` (mm), `None` when this tick has none (then
    /// the output is zero and the window is kept); `file` is the measured file pose ᴳT_F (mm).
    /// Returns the feed-forward twist in {F} (mm/s, rad/s), clamped per axis; zero until the
    /// window has filled. A non-finite pose is [`ControlError::NonFiniteInput`] and changes
    /// nothing.
    ///
    /// ```
    /// use endoctl::control::{FeedForward, FeedForwardConfig};
    /// use endoctl::nalgebra::{Isometry3, Vector6};
    /// use endoctl::Instant;
    /// let mut ff = FeedForward::new(&FeedForwardConfig::<f64>::default(), 500.0).unwrap();
    /// let file = Isometry3::identity();
    /// let mut v = Vector6::zeros();
    /// for k in 0..500u64 {
    ///     // The patient moves at 2 mm/s along x of {G}.
    ///     let anchor = Isometry3::translation(0.004 * k as f64, 0.0, 0.0);
    ///     v = ff.step(Instant::from_micros(2_000 * k), Some(&anchor), &file).unwrap();
    /// }
    /// assert!((v[0] - 2.0).abs() < 1e-9 && v[1].abs() < 1e-12);
    /// // No sample this tick: no feed-forward.
    /// assert_eq!(ff.step(Instant::from_micros(1_000_000), None, &file).unwrap(), Vector6::zeros());
    /// ```
    pub fn step(
        &mut self,
        at: Instant,
        anchor: Option<&Isometry3<T>>,
        file: &Isometry3<T>,
    ) -> Result<Vector6<T>, ControlError> {
        if !pose_finite(file) {
            return Err(ControlError::NonFiniteInput {
                input: "file pose",
                index: 0,
            });
        }
        let Some(anchor) = anchor else {
            return Ok(Vector6::zeros());
        };
        if !pose_finite(anchor) {
            return Err(ControlError::NonFiniteInput {
                input: "anchor pose",
                index: 0,
            });
        }
        let cap = FEEDFORWARD_WINDOW_CAPACITY + 1;
        // A sample from the past of the newest one (a clock step back) restarts the window.
        let newest_prev = (self.head + cap - 1).checked_rem(cap).unwrap_or(0);
        if self.count > 0
            && self.ring.get(newest_prev).is_some_and(|(t, _)| {
                at.checked_duration_since(*t)
                    .is_none_or(|d| d.as_micros() == 0)
            })
        {
            self.count = 0;
            self.filtered = None;
        }
        if let Some(slot) = self.ring.get_mut(self.head) {
            *slot = (at, *anchor);
        }
        let newest = self.head;
        self.head = (self.head + 1).checked_rem(cap).unwrap_or(0);
        self.count = (self.count + 1).min(self.window + 1);
        self.anchor = anchor.translation.vector;
        if self.count > self.window {
            let oldest = (newest + cap - self.window).checked_rem(cap).unwrap_or(0);
            if let Some((t0, p0)) = self.ring.get(oldest).copied()
                && let Some(span) = at.checked_duration_since(t0)
            {
                if span.as_secs_real::<T>() > self.max_span_s {
                    // Too long a gap: no velocity across it; keep only this sample.
                    self.count = 1;
                    self.filtered = None;
                } else if span.as_micros() > 0 {
                    let dt = span.as_secs_real::<T>();
                    let w = (anchor.rotation * p0.rotation.inverse()).scaled_axis() / dt;
                    let v = (anchor.translation.vector - p0.translation.vector) / dt;
                    if all_finite(w.iter()) && all_finite(v.iter()) {
                        self.filtered = Some(match self.filtered {
                            None => (w * self.beta, v * self.beta),
                            Some((fw, fv)) => {
                                (fw + (w - fw) * self.beta, fv + (v - fv) * self.beta)
                            }
                        });
                    }
                }
            }
        }
        self.output(file)
    }

    /// The feed-forward twist in {F} for the file pose `file` from the current filtered
    /// velocity (module docs), clamped; zero before the first window difference.
    fn output(&self, file: &Isometry3<T>) -> Result<Vector6<T>, ControlError> {
        let Some((w, v_a)) = self.filtered else {
            return Ok(Vector6::zeros());
        };
        let lever = file.translation.vector - self.anchor;
        let v_f = file.rotation.inverse() * (v_a + w.cross(&lever));
        let w_f = file.rotation.inverse() * w;
        let twist = Vector6::new(v_f.x, v_f.y, v_f.z, w_f.x, w_f.y, w_f.z);
        clamp_finite(&twist, &self.limit, "feedforward")
    }
}

impl<T: Real> FeedForwardConfig<T> {
    /// A placeholder for a controller that is not initialised yet (`Controller::uninit`): zeros,
    /// not a valid value to compute with.
    pub(crate) const fn blank() -> Self {
        Self {
            window_samples: 0,
            cutoff_hz: T::ZERO,
            limit: [T::ZERO; 6],
            offset_leak_per_s: [T::ZERO; 6],
            admittance_feedforward: [T::ZERO; 6],
        }
    }
}

impl<T: Real> FeedForward<T> {
    /// A placeholder for a controller that is not initialised yet (`Controller::uninit`): zeros,
    /// not a valid value to compute with.
    pub(crate) const fn blank() -> Self {
        Self {
            window: 0,
            beta: T::ZERO,
            max_span_s: T::ZERO,
            limit: crate::num::zeros_const(),
            ring: [(Instant::ZERO, crate::num::identity_isometry());
                FEEDFORWARD_WINDOW_CAPACITY + 1],
            head: 0,
            count: 0,
            filtered: None,
            anchor: crate::num::zero3(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion};

    fn t(k: u64) -> Instant {
        Instant::from_micros(2_000 * k)
    }

    fn ff<T: Real>() -> FeedForward<T> {
        FeedForward::new(&FeedForwardConfig::default(), lit(500.0)).unwrap()
    }

    // A constant patient twist is recovered in {F}, including the lever arm of the rotation and
    // the file frame's own orientation.
    fn constant_twist_is_recovered<T: Real>(tol: f64) {
        let mut f = ff::<T>();
        let v: Vector3<T> = Vector3::new(1.5, -0.7, 0.4).map(lit);
        let w: Vector3<T> = Vector3::new(0.01, -0.02, 0.015).map(lit);
        let a0 = Isometry3::from_parts(
            Translation3::new(lit(250.0), lit(10.0), lit(150.0)),
            UnitQuaternion::from_euler_angles(lit(0.1), lit(-0.2), lit(0.3)),
        );
        let file = Isometry3::from_parts(
            Translation3::new(lit(240.0), lit(20.0), lit(170.0)),
            UnitQuaternion::from_euler_angles(lit(2.0), lit(0.4), lit(-1.0)),
        );
        let mut out = Vector6::zeros();
        let mut anchor = a0;
        for k in 0..1000u64 {
            let s: T = lit(0.002 * k as f64);
            // A screw motion: rotation about the anchor's start origin at w, translation at v.
            let rot = UnitQuaternion::from_scaled_axis(w * s);
            anchor = Isometry3::from_parts(
                Translation3::from(a0.translation.vector + v * s),
                rot * a0.rotation,
            );
            out = f.step(t(k), Some(&anchor), &file).unwrap();
        }
        // Expected: the velocity of the patient point at the file origin, in {F}.
        let lever = file.translation.vector - anchor.translation.vector;
        let want_v = file.rotation.inverse() * (v + w.cross(&lever));
        let want_w = file.rotation.inverse() * w;
        for i in 0..3 {
            assert!(
                f64::from(crate::num::to_f32((out[i] - want_v[i]).abs())) < tol,
                "v[{i}]: {:?} vs {:?}",
                out[i],
                want_v[i]
            );
            assert!(
                f64::from(crate::num::to_f32((out[i + 3] - want_w[i]).abs())) < tol * 0.01,
                "w[{i}]"
            );
        }
    }

    #[test]
    fn a_constant_twist_is_recovered_f64() {
        constant_twist_is_recovered::<f64>(1e-6);
    }

    #[test]
    fn a_constant_twist_is_recovered_f32() {
        constant_twist_is_recovered::<f32>(0.05);
    }

    // The robot's own motion is not patient motion: the anchor in {G} is still, whatever the
    // file does.
    #[test]
    fn a_still_patient_gives_zero_while_the_file_moves() {
        let mut f = ff::<f64>();
        let anchor = Isometry3::translation(250.0, 0.0, 150.0);
        for k in 0..200u64 {
            let file = Isometry3::translation(240.0 + 0.01 * k as f64, 0.0, 170.0);
            let out = f.step(t(k), Some(&anchor), &file).unwrap();
            assert_eq!(out, Vector6::zeros());
        }
    }

    #[test]
    fn the_output_is_bounded_and_zero_without_a_sample() {
        let mut f = ff::<f64>();
        let file = Isometry3::identity();
        let mut out = Vector6::zeros();
        for k in 0..200u64 {
            // 50 mm/s along y and 1 rad/s about z: far beyond the limits.
            let anchor = Isometry3::from_parts(
                Translation3::new(0.0, 0.1 * k as f64, 0.0),
                UnitQuaternion::from_euler_angles(0.0, 0.0, 0.002 * k as f64),
            );
            out = f.step(t(k), Some(&anchor), &file).unwrap();
        }
        assert_eq!(out[1], 4.0);
        assert_eq!(out[5], 0.05);
        assert_eq!(f.step(t(200), None, &file).unwrap(), Vector6::zeros());
    }

    #[test]
    fn a_non_finite_pose_is_refused_and_changes_nothing() {
        let mut f = ff::<f64>();
        let file = Isometry3::identity();
        for k in 0..100u64 {
            let anchor = Isometry3::translation(0.002 * k as f64, 0.0, 0.0);
            f.step(t(k), Some(&anchor), &file).unwrap();
        }
        let before = f.velocity_in_base();
        let mut bad = Isometry3::translation(0.2, 0.0, 0.0);
        bad.translation.vector.y = f64::NAN;
        assert_eq!(
            f.step(t(100), Some(&bad), &file),
            Err(ControlError::NonFiniteInput {
                input: "anchor pose",
                index: 0
            })
        );
        let mut bad_file = file;
        bad_file.rotation =
            UnitQuaternion::new_unchecked(nalgebra::Quaternion::new(f64::INFINITY, 0.0, 0.0, 0.0));
        let good = Isometry3::translation(0.2, 0.0, 0.0);
        assert!(f.step(t(100), Some(&good), &bad_file).is_err());
        assert_eq!(f.velocity_in_base(), before);
        // The refused ticks changed nothing: the next good sample gives what an estimator that
        // never saw them gives.
        let mut twin = ff::<f64>();
        for k in 0..100u64 {
            let anchor = Isometry3::translation(0.002 * k as f64, 0.0, 0.0);
            twin.step(t(k), Some(&anchor), &file).unwrap();
        }
        let out = f.step(t(100), Some(&good), &file).unwrap();
        assert_eq!(out, twin.step(t(100), Some(&good), &file).unwrap());
        assert!((out[0] - 1.0).abs() < 0.02, "{out:?}");
    }

    // A gap longer than twice the window is never differenced across: the output drops to zero
    // and comes back once the window has filled again.
    #[test]
    fn a_long_gap_restarts_the_window() {
        let mut f = ff::<f64>();
        let file = Isometry3::identity();
        for k in 0..100u64 {
            let anchor = Isometry3::translation(0.002 * k as f64, 0.0, 0.0);
            f.step(t(k), Some(&anchor), &file).unwrap();
        }
        // 200 ms later the patient is 100 mm away (a jump): not a velocity.
        let far = Isometry3::translation(100.0, 0.0, 0.0);
        assert_eq!(f.step(t(200), Some(&far), &file).unwrap(), Vector6::zeros());
        for k in 201..226u64 {
            assert_eq!(f.step(t(k), Some(&far), &file).unwrap(), Vector6::zeros());
        }
        // A short gap (one missing sample) is differenced over its true span.
        let mut f = ff::<f64>();
        let mut out = Vector6::zeros();
        for k in (0..300u64).filter(|k| k % 7 != 3) {
            let anchor = Isometry3::translation(0.002 * k as f64, 0.0, 0.0);
            out = f.step(t(k), Some(&anchor), &file).unwrap();
        }
        assert!((out[0] - 1.0).abs() < 1e-5, "{out:?}");
    }

    // The PTM's noise (3.3 µm per string, a few µm of anchor position) does not become command
    // noise: with 5 µm per coordinate and 0.2 mrad per axis, the feed-forward of a still
    // patient stays below 0.1 mm/s and 5 mrad/s (0.3°/s).
    #[test]
    fn noise_is_not_feedforward() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        // Sum of 12 uniforms − 6: unit variance.
        let mut g = || -> f64 { (0..12).map(|_| rng.random::<f64>()).sum::<f64>() - 6.0 };
        let mut f = ff::<f64>();
        let file = Isometry3::identity();
        let (mut max_v, mut max_w) = (0.0f64, 0.0f64);
        for k in 0..5_000u64 {
            let anchor = Isometry3::from_parts(
                Translation3::new(0.005 * g(), 0.005 * g(), 0.005 * g()),
                UnitQuaternion::from_scaled_axis(Vector3::new(g(), g(), g()) * 2e-4),
            );
            let out = f.step(t(k), Some(&anchor), &file).unwrap();
            max_v = max_v.max(out.fixed_rows::<3>(0).amax());
            max_w = max_w.max(out.fixed_rows::<3>(3).amax());
        }
        assert!(max_v < 0.1, "{max_v}");
        assert!(max_w < 5e-3, "{max_w}");
    }

    #[test]
    fn bad_parameters_are_refused() {
        let mut p = FeedForwardConfig::<f64> {
            window_samples: 0,
            ..FeedForwardConfig::default()
        };
        assert!(FeedForward::new(&p, 500.0).is_err());
        p.window_samples = FEEDFORWARD_WINDOW_CAPACITY as u32 + 1;
        assert!(FeedForward::new(&p, 500.0).is_err());
        p.window_samples = FEEDFORWARD_WINDOW_CAPACITY as u32;
        assert!(FeedForward::new(&p, 500.0).is_ok());
        let p = FeedForwardConfig::<f64> {
            cutoff_hz: f64::NAN,
            ..FeedForwardConfig::default()
        };
        assert!(p.validate().is_err());
        let mut p = FeedForwardConfig::<f64>::default();
        p.limit[0] = f64::INFINITY;
        assert!(p.validate().is_err());
    }
}
