//! The inner position loop (Eqs. 20–21): ṗ_cmd = k_p ∘ p_err + k_d ∘ ṗ_err per axis.
//!
//! The error derivative is the backward difference (e[n] − e[n−1]) / T passed through a
//! first-order low-pass, ė_f[n] = γ ė_f[n−1] + (1 − γ)(e[n] − e[n−1]) / T with γ = e^{−2π f_c T}
//! (f_c = [`PdConfig::derivative_cutoff_hz`], 50 Hz by default: it keeps the 10 µm PTM noise,
//! differentiated at 500 Hz, from reaching the command). The first sample after construction or
//! [`Pd::reset`] has no derivative (no kick). Outputs are clamped per axis.
//!
//! Units: errors in mm (x, y, z) and rad (φ, ψ, θ); outputs in mm/s and rad/s.

use nalgebra::Vector6;

use super::error::{ControlError, check_axes, check_finite, check_rate, clamp_finite};
use super::params::TABLE_II;
use crate::num::Real;
use crate::num::{lit, to_f32};

/// PD gains per axis (x, y, z, φ, ψ, θ of {F}).
///
/// ```
/// use endoctl::control::PdConfig;
/// let p = PdConfig::<f64>::table_ii();
/// assert_eq!(p.k_p, [5.0, 5.0, 5.0, 1.5, 1.5, 1.5]);
/// assert!(p.validate().is_ok());
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub struct PdConfig<T: Real> {
    /// Proportional gain, 1/s (≥ 0).
    pub k_p: [T; 6],
    /// Derivative gain, dimensionless (≥ 0).
    pub k_d: [T; 6],
    /// Cut-off of the derivative's low-pass, Hz (> 0).
    pub derivative_cutoff_hz: T,
    /// Output limit per axis (> 0): mm/s on x, y, z, rad/s on φ, ψ, θ.
    pub limit: [T; 6],
}

impl<T: Real> PdConfig<T> {
    /// Table II's k_p and k_d, a 50 Hz derivative filter, and limits of 10 mm/s and 0.35 rad/s
    /// (endoctl's assumptions).
    pub fn table_ii() -> Self {
        Self {
            k_p: TABLE_II.k_p.map(lit),
            k_d: TABLE_II.k_d.map(lit),
            derivative_cutoff_hz: lit(50.0),
            limit: [10.0, 10.0, 10.0, 0.35, 0.35, 0.35].map(lit),
        }
    }

    /// Gains from explicit values (see the fields for units).
    ///
    /// ```
    /// use endoctl::control::PdConfig;
    /// let p = PdConfig::new([1.0; 6], [0.0; 6], 50.0, [5.0; 6]);
    /// assert!(p.validate().is_ok());
    /// ```
    pub fn new(k_p: [T; 6], k_d: [T; 6], derivative_cutoff_hz: T, limit: [T; 6]) -> Self {
        Self {
            k_p,
            k_d,
            derivative_cutoff_hz,
            limit,
        }
    }

    /// Checks every value: gains finite and ≥ 0, cut-off and limits finite and > 0.
    pub fn validate(&self) -> Result<(), ControlError> {
        check_axes("k_p", &self.k_p, true)?;
        check_axes("k_d", &self.k_d, true)?;
        check_axes("limit", &self.limit, false)?;
        let fc = self.derivative_cutoff_hz;
        if !(fc.is_finite() && fc > T::zero()) {
            return Err(ControlError::InvalidParameter {
                name: "derivative_cutoff_hz",
                axis: 255,
                value: to_f32(fc),
            });
        }
        Ok(())
    }
}

/// The PD position loop (module docs).
#[derive(Clone, Copy, Debug)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Pd<T: Real> {
    k_p: Vector6<T>,
    k_d: Vector6<T>,
    limit: Vector6<T>,
    gamma: T,
    inv_dt: T,
    e_prev: Option<Vector6<T>>,
    de: Vector6<T>,
}

impl<T: Real> Pd<T> {
    /// Builds the loop for `rate_hz` (the position loop rate: 500 Hz in the paper).
    ///
    /// ```
    /// use endoctl::control::{Pd, PdConfig};
    /// let mut pd = Pd::new(&PdConfig::<f64>::table_ii(), 500.0).unwrap();
    /// let v = pd.step(&[1.0, 0.0, 0.0, 0.0, 0.0, 0.0].into()).unwrap();
    /// assert_eq!(v[0], 5.0); // k_p × 1 mm, no derivative on the first sample
    /// ```
    pub fn new(params: &PdConfig<T>, rate_hz: T) -> Result<Self, ControlError> {
        params.validate()?;
        let rate_hz = check_rate("rate_hz", rate_hz)?;
        let dt = T::one() / rate_hz;
        let gamma = (-(T::two_pi() * params.derivative_cutoff_hz * dt)).exp();
        Ok(Self {
            k_p: Vector6::from(params.k_p),
            k_d: Vector6::from(params.k_d),
            limit: Vector6::from(params.limit),
            gamma,
            inv_dt: rate_hz,
            e_prev: None,
            de: Vector6::zeros(),
        })
    }

    /// Forgets the previous error and the filtered derivative.
    pub fn reset(&mut self) {
        self.e_prev = None;
        self.de = Vector6::zeros();
    }

    /// The filtered error derivative of the last step (mm/s, rad/s).
    pub fn derivative(&self) -> Vector6<T> {
        self.de
    }

    /// One sample: `error` = p_err (mm, rad) → ṗ_cmd (mm/s, rad/s), clamped. A non-finite
    /// component refuses the sample and leaves the state untouched; so does an output that
    /// overflows to a non-finite value ([`ControlError::NonFiniteOutput`], F2).
    ///
    /// ```
    /// use endoctl::control::{Pd, PdConfig};
    /// let mut pd = Pd::new(&PdConfig::<f32>::table_ii(), 500.0).unwrap();
    /// assert!(pd.step(&[0.0, f32::INFINITY, 0.0, 0.0, 0.0, 0.0].into()).is_err());
    /// ```
    pub fn step(&mut self, error: &Vector6<T>) -> Result<Vector6<T>, ControlError> {
        check_finite(error, "position error")?;
        let de = match self.e_prev {
            Some(prev) => {
                let raw = (error - prev) * self.inv_dt;
                self.de * self.gamma + raw * (T::one() - self.gamma)
            }
            None => self.de,
        };
        let u = self.k_p.component_mul(error) + self.k_d.component_mul(&de);
        // F2: an overflow (∞ − ∞ = NaN) is refused, never clamped into −limit; the state is
        // committed only for a usable output.
        // (A non-finite derivative makes u non-finite: k_d ≥ 0, and 0 × ∞ is NaN.)
        let out = clamp_finite(&u, &self.limit, "pd velocity")?;
        self.de = de;
        self.e_prev = Some(*error);
        Ok(out)
    }
}

impl<T: Real> PdConfig<T> {
    /// A placeholder for a controller that is not initialised yet (`Controller::uninit`): zeros,
    /// not a valid value to compute with.
    pub(crate) const fn blank() -> Self {
        Self {
            k_p: [T::ZERO; 6],
            k_d: [T::ZERO; 6],
            derivative_cutoff_hz: T::ZERO,
            limit: [T::ZERO; 6],
        }
    }
}

impl<T: Real> Pd<T> {
    /// A placeholder for a controller that is not initialised yet (`Controller::uninit`): zeros,
    /// not a valid value to compute with.
    pub(crate) const fn blank() -> Self {
        let z = crate::num::zeros_const();
        Self {
            k_p: z,
            k_d: z,
            limit: z,
            gamma: T::ZERO,
            inv_dt: T::ZERO,
            e_prev: None,
            de: z,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    // F2: finite errors whose difference overflows: the output is refused with an error (never
    // clamped into a full-limit velocity) and the state is kept.
    #[test]
    fn a_non_finite_output_is_refused_not_clamped() {
        let mut pd = Pd::new(&PdConfig::<f64>::table_ii(), 500.0).unwrap();
        let e = Vector6::new(f64::MAX / 10.0, 0.0, 0.0, 0.0, 0.0, 0.0);
        let first = pd.step(&e).unwrap();
        assert!(first[0] > 0.0 && first[0].is_finite());
        assert_eq!(
            pd.step(&-e),
            Err(ControlError::NonFiniteOutput {
                output: "pd velocity",
                index: 0
            })
        );
        assert_eq!(pd.derivative(), Vector6::zeros());
        // The kept state: the same error again gives the same first output (no derivative).
        assert_eq!(pd.step(&e).unwrap(), first);
        // k_p × error overflowing on its own: +∞ is refused, not clamped to +limit.
        let mut pd = Pd::new(&PdConfig::<f64>::table_ii(), 500.0).unwrap();
        let e = Vector6::new(f64::MAX, 0.0, 0.0, 0.0, 0.0, 0.0);
        assert!(matches!(
            pd.step(&e),
            Err(ControlError::NonFiniteOutput { index: 0, .. })
        ));
    }

    fn ramp_derivative<T: Real>(tol: f64) {
        let mut p = PdConfig::<T>::table_ii();
        p.limit = [lit(1e6); 6];
        let mut pd = Pd::new(&p, lit(500.0)).unwrap();
        // e(t) = 2 mm/s · t on every axis: after the filter settles, ė_f = 2 and
        // u = k_p e + k_d · 2.
        let mut u = Vector6::zeros();
        let mut e = Vector6::zeros();
        for n in 0..500 {
            e = Vector6::repeat(lit::<T>(2.0 * n as f64 / 500.0));
            u = pd.step(&e).unwrap();
        }
        for i in 0..6 {
            let expected = p.k_p[i] * e[i] + p.k_d[i] * lit(2.0);
            assert!(
                (u[i] - expected).abs() < lit(tol),
                "axis {i}: {:?} vs {:?}",
                u[i],
                expected
            );
            assert!((pd.derivative()[i] - lit(2.0)).abs() < lit(tol));
        }
    }

    #[test]
    fn ramp_gives_proportional_plus_derivative_f64() {
        ramp_derivative::<f64>(1e-9);
    }

    #[test]
    fn ramp_gives_proportional_plus_derivative_f32() {
        ramp_derivative::<f32>(1e-3);
    }

    #[test]
    fn derivative_filter_has_its_cutoff() {
        // A sinusoid at the cut-off frequency comes out of the derivative path at 1/√2 of the
        // ideal derivative amplitude (first-order low-pass), within discretization error.
        let mut p = PdConfig::<f64>::table_ii();
        p.k_p = [0.0; 6];
        p.k_d = [1.0; 6];
        p.limit = [1e9; 6];
        let rate = 5000.0;
        let mut pd = Pd::new(&p, rate).unwrap();
        let w = 2.0 * core::f64::consts::PI * 50.0;
        let mut peak: f64 = 0.0;
        for n in 0..5000 {
            let t = n as f64 / rate;
            let u = pd.step(&Vector6::repeat((w * t).sin())).unwrap();
            if n > 2500 {
                peak = peak.max(u[0].abs());
            }
        }
        let ideal = w; // |d/dt sin(wt)|
        let ratio = peak / ideal;
        assert!(
            (ratio - core::f64::consts::FRAC_1_SQRT_2).abs() < 0.02,
            "{ratio}"
        );
    }

    #[test]
    fn output_is_clamped() {
        let mut pd = Pd::new(&PdConfig::<f64>::table_ii(), 500.0).unwrap();
        let u = pd
            .step(&[100.0, -100.0, 0.0, 10.0, -10.0, 0.0].into())
            .unwrap();
        assert_eq!(u, Vector6::new(10.0, -10.0, 0.0, 0.35, -0.35, 0.0));
    }

    #[test]
    fn f2_non_finite_error_is_refused_and_state_kept() {
        // F2
        let mut pd = Pd::new(&PdConfig::<f64>::table_ii(), 500.0).unwrap();
        pd.step(&Vector6::repeat(0.1)).unwrap();
        pd.step(&Vector6::repeat(0.2)).unwrap();
        let d = pd.derivative();
        let mut bad = Vector6::repeat(0.3);
        bad[4] = f64::NAN;
        assert_eq!(
            pd.step(&bad),
            Err(ControlError::NonFiniteInput {
                input: "position error",
                index: 4
            })
        );
        assert_eq!(pd.derivative(), d);
    }

    #[test]
    fn f14_bad_parameters_are_refused() {
        // F14
        let mut p = PdConfig::<f64>::table_ii();
        p.k_p[0] = -1.0;
        assert!(Pd::new(&p, 500.0).is_err());
        let mut p = PdConfig::<f64>::table_ii();
        p.derivative_cutoff_hz = 0.0;
        assert!(Pd::new(&p, 500.0).is_err());
        assert!(Pd::new(&PdConfig::<f64>::table_ii(), -500.0).is_err());
    }
}
