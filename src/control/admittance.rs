//! Per-axis admittance filters C(s) = −k_a / (m_a s + b_a), discretized by the bilinear transform
//! (Eq. 23).
//!
//! Input: the wrench error ξ_d − ξ_s per axis (N on x, y, z; N·mm on φ, ψ, θ), wrenches being
//! those the environment applies to the file (see [`Wrench`](crate::ft::Wrench)). Output: a
//! velocity in {F} (mm/s, rad/s). With that convention the minus sign of C makes the file yield:
//! a wall pushing the file toward −x (ξ_s,x < 0, ξ_d,x = 0) gives a velocity toward −x, and a
//! desired push into the canal (ξ_d,z < 0) larger than the measured one moves the file along +z.
//!
//! Discretization at sample period T, with s = (2/T)(z − 1)/(z + 1):
//!
//! y[n] = α y[n−1] + β (x[n] + x[n−1]),  α = (2m/T − b)/(2m/T + b),  β = −k/(2m/T + b).
//!
//! The DC gain is exactly −k/b. The output is clamped to ±limit per axis and the *clamped* value
//! is what the recursion remembers, so a saturated axis does not wind up: it leaves saturation as
//! soon as the input allows. Axes with k_a = 0 (θ, the file spin, by default) output zero always.

use nalgebra::Vector6;

use super::error::{ControlError, check_axes, check_finite, check_rate, clamp_finite};
use super::params::{K_A_TO_INTERNAL, TABLE_II};
use crate::num::Real;
use crate::num::lit;

/// Admittance parameters per axis (x, y, z, φ, ψ, θ of {F}), internal units.
///
/// ```
/// use endoctl::control::AdmittanceConfig;
/// let p = AdmittanceConfig::<f64>::table_ii();
/// assert_eq!(p.k[0], 800.0); // 0.8 m/s per N as printed → 800 mm/s per N
/// assert_eq!(p.k[5], 0.0);   // no admittance on the file spin
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub struct AdmittanceConfig<T: Real> {
    /// m_a per axis (> 0): N·s²/mm-like mass term, as printed in Table II.
    pub m: [T; 6],
    /// b_a per axis (> 0): damping term, as printed in Table II.
    pub b: [T; 6],
    /// k_a per axis (≥ 0), internal units: (mm/s)·(b)/N on x, y, z and (rad/s)·(b)/(N·mm) on φ, ψ,
    /// θ, so that the DC gain k/b is mm/s per N and rad/s per N·mm.
    pub k: [T; 6],
    /// Output limit per axis (> 0): mm/s on x, y, z, rad/s on φ, ψ, θ.
    pub limit: [T; 6],
}

impl<T: Real> AdmittanceConfig<T> {
    /// Table II with the SI reading of k_a (module docs of [`params`](super::params)), and output
    /// limits of 10 mm/s and 0.35 rad/s (20°/s) — endoctl's assumption, not the paper's.
    pub fn table_ii() -> Self {
        let t = &TABLE_II;
        Self {
            m: t.m_a.map(lit),
            b: t.b_a.map(lit),
            k: core::array::from_fn(|i| {
                lit(t.k_a.get(i).copied().unwrap_or(0.0)
                    * K_A_TO_INTERNAL.get(i).copied().unwrap_or(0.0))
            }),
            limit: [10.0, 10.0, 10.0, 0.35, 0.35, 0.35].map(lit),
        }
    }

    /// Parameters from explicit per-axis values (internal units, see the fields).
    ///
    /// ```
    /// use endoctl::control::AdmittanceConfig;
    /// // Fig. 11 as the paper states it: k_a = 0.8 read as mm/s per N.
    /// let p = AdmittanceConfig::new([0.4; 6], [40.0; 6], [0.8, 0.8, 0.0, 0.0, 0.0, 0.0], [100.0; 6]);
    /// assert!(p.validate().is_ok());
    /// ```
    pub fn new(m: [T; 6], b: [T; 6], k: [T; 6], limit: [T; 6]) -> Self {
        Self { m, b, k, limit }
    }

    /// Checks every value: m, b, limit finite and > 0; k finite and ≥ 0.
    pub fn validate(&self) -> Result<(), ControlError> {
        check_axes("m", &self.m, false)?;
        check_axes("b", &self.b, false)?;
        check_axes("k", &self.k, true)?;
        check_axes("limit", &self.limit, false)
    }
}

/// Six discrete admittance filters (module docs): coefficients fixed at build time, state
/// updated by [`Admittance::step`].
#[derive(Clone, Copy, Debug)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Admittance<T: Real> {
    alpha: Vector6<T>,
    beta: Vector6<T>,
    limit: Vector6<T>,
    x_prev: Vector6<T>,
    y_prev: Vector6<T>,
    dt: T,
}

impl<T: Real> Admittance<T> {
    /// Discretizes `params` at `rate_hz` (the force loop rate: 100 Hz in the paper).
    ///
    /// ```
    /// use endoctl::control::{Admittance, AdmittanceConfig};
    /// let mut a = Admittance::new(&AdmittanceConfig::<f64>::table_ii(), 100.0).unwrap();
    /// // The wall pushes the file toward −x with 0.1 N (ξ_s,x = −0.1) and ξ_d,x = 0, so the
    /// // error is +0.1 N; the velocity settles at −20 mm/s per N × 0.1 N: the file yields to −x.
    /// let e = [0.1, 0.0, 0.0, 0.0, 0.0, 0.0].into();
    /// let mut v = a.step(&e).unwrap();
    /// for _ in 0..100 { v = a.step(&e).unwrap(); }
    /// assert!((v[0] + 2.0).abs() < 1e-9);
    /// ```
    pub fn new(params: &AdmittanceConfig<T>, rate_hz: T) -> Result<Self, ControlError> {
        params.validate()?;
        let rate_hz = check_rate("rate_hz", rate_hz)?;
        let dt = T::one() / rate_hz;
        let two_m_over_t: Vector6<T> = Vector6::from(params.m) * (lit::<T>(2.0) / dt);
        let b = Vector6::from(params.b);
        let k = Vector6::from(params.k);
        let den = two_m_over_t + b;
        let alpha = (two_m_over_t - b).component_div(&den);
        let beta = -k.component_div(&den);
        Ok(Self {
            alpha,
            beta,
            limit: Vector6::from(params.limit),
            x_prev: Vector6::zeros(),
            y_prev: Vector6::zeros(),
            dt,
        })
    }

    /// The sample period, s.
    pub fn period(&self) -> T {
        self.dt
    }

    /// The recursion coefficients (α, β) per axis (module docs), for inspection and tests.
    pub fn coefficients(&self) -> (Vector6<T>, Vector6<T>) {
        (self.alpha, self.beta)
    }

    /// The last output (mm/s, rad/s).
    pub fn output(&self) -> Vector6<T> {
        self.y_prev
    }

    /// Zeroes the state (inputs and outputs remembered).
    pub fn reset(&mut self) {
        self.x_prev = Vector6::zeros();
        self.y_prev = Vector6::zeros();
    }

    /// One sample: `error` = ξ_d − ξ_s per axis (N, N·mm) → velocity (mm/s, rad/s), clamped.
    /// A non-finite component refuses the whole sample and leaves the state untouched; so does a
    /// recursion that overflows to a non-finite value ([`ControlError::NonFiniteOutput`], F2:
    /// never clamped into a full-limit velocity).
    ///
    /// ```
    /// use endoctl::control::{Admittance, AdmittanceConfig};
    /// let mut a = Admittance::new(&AdmittanceConfig::<f32>::table_ii(), 100.0).unwrap();
    /// assert!(a.step(&[f32::NAN, 0.0, 0.0, 0.0, 0.0, 0.0].into()).is_err());
    /// assert_eq!(a.output(), endoctl::nalgebra::Vector6::zeros());
    /// ```
    pub fn step(&mut self, error: &Vector6<T>) -> Result<Vector6<T>, ControlError> {
        check_finite(error, "wrench error")?;
        let raw = self.alpha.component_mul(&self.y_prev)
            + self.beta.component_mul(&(error + self.x_prev));
        let y = clamp_finite(&raw, &self.limit, "admittance velocity")?;
        self.x_prev = *error;
        self.y_prev = y;
        Ok(y)
    }
}

impl<T: Real> AdmittanceConfig<T> {
    /// A placeholder for a controller that is not initialised yet (`Controller::uninit`): zeros,
    /// not a valid value to compute with.
    pub(crate) const fn blank() -> Self {
        Self {
            m: [T::ZERO; 6],
            b: [T::ZERO; 6],
            k: [T::ZERO; 6],
            limit: [T::ZERO; 6],
        }
    }
}

impl<T: Real> Admittance<T> {
    /// A placeholder for a controller that is not initialised yet (`Controller::uninit`): zeros,
    /// not a valid value to compute with.
    pub(crate) const fn blank() -> Self {
        let z = crate::num::zeros_const();
        Self {
            alpha: z,
            beta: z,
            limit: z,
            x_prev: z,
            y_prev: z,
            dt: T::ZERO,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Complex, ComplexField};

    fn axis_params<T: Real>(m: f64, b: f64, k: f64, limit: f64) -> AdmittanceConfig<T> {
        AdmittanceConfig::new([lit(m); 6], [lit(b); 6], [lit(k); 6], [lit(limit); 6])
    }

    fn dc_gain<T: Real>(tol: f64) {
        let p = AdmittanceConfig::<T>::table_ii();
        let mut a = Admittance::new(&p, lit(100.0)).unwrap();
        let e: Vector6<T> = Vector6::from_column_slice(&[0.1, -0.05, 0.2, 1.0, -2.0, 3.0].map(lit));
        let mut y = Vector6::zeros();
        for _ in 0..500 {
            y = a.step(&e).unwrap();
        }
        for i in 0..6 {
            let expected = -p.k[i] / p.b[i] * e[i];
            assert!(
                (y[i] - expected).abs() <= lit::<T>(tol) * (T::one() + expected.abs()),
                "axis {i}: {y:?}"
            );
        }
        assert_eq!(y[5], T::zero(), "θ has no admittance");
    }

    #[test]
    fn dc_gain_is_minus_k_over_b_f64() {
        dc_gain::<f64>(1e-12);
    }

    #[test]
    fn dc_gain_is_minus_k_over_b_f32() {
        dc_gain::<f32>(1e-5);
    }

    /// Step response against the continuous solution. The trapezoidal rule sees the sampled step
    /// as an input ramping from 0 at t = −T to 1 at t = 0, so the exact reference is the response
    /// of τẏ + y = G x (G = −k/b, τ = m/b) to that input: y(0) = G(1 − (τ/T)(1 − e^{−T/τ})), then
    /// y(t) = G + (y(0) − G) e^{−t/τ}. The bilinear error is second order in T/τ: within 5 % of |G|
    /// at τ = T (100 Hz, Table II) and 0.1 % at T = τ/10 (1 kHz).
    fn step_response<T: Real>() {
        for (rate, tol) in [(100.0, 0.05), (1000.0, 0.001)] {
            let (m, b, k) = (0.4, 40.0, 0.8);
            let mut a = Admittance::new(&axis_params::<T>(m, b, k, 1e6), lit(rate)).unwrap();
            let e = Vector6::repeat(T::one());
            let mut worst = 0.0f64;
            for n in 0..(rate as usize / 10) {
                let y = crate::num::to_f32(a.step(&e).unwrap()[0]) as f64;
                let t = n as f64 / rate;
                let (g, tau, dt) = (-k / b, m / b, 1.0 / rate);
                let y0 = g * (1.0 - tau / dt * (1.0 - (-dt / tau).exp()));
                let exact = g + (y0 - g) * (-t / tau).exp();
                worst = worst.max((y - exact).abs() / (k / b));
            }
            assert!(worst < tol, "rate {rate}: worst relative error {worst}");
        }
    }

    #[test]
    fn step_response_matches_continuous_f64() {
        step_response::<f64>();
    }

    #[test]
    fn step_response_matches_continuous_f32() {
        step_response::<f32>();
    }

    /// The defining property of the bilinear transform: H_d(e^{jωT}) = H_c(j (2/T) tan(ωT/2)),
    /// checked from the coefficients at two rates and three frequencies.
    #[test]
    fn bilinear_frequency_warping_at_two_rates() {
        let (m, b, k) = (0.4f64, 40.0, 0.8);
        for rate in [100.0, 500.0] {
            let a = Admittance::new(&axis_params::<f64>(m, b, k, 1.0), rate).unwrap();
            let (alpha, beta) = a.coefficients();
            let t = 1.0 / rate;
            for f in [1.0, 10.0, 0.4 * rate] {
                let w = 2.0 * core::f64::consts::PI * f;
                let z = ComplexField::exp(Complex::new(0.0, w * t));
                let zi = Complex::new(1.0, 0.0) / z;
                let hd = beta[0] * (Complex::new(1.0, 0.0) + zi)
                    / (Complex::new(1.0, 0.0) - zi * alpha[0]);
                let wa = 2.0 / t * (w * t / 2.0).tan();
                let hc = Complex::new(-k, 0.0) / Complex::new(b, m * wa);
                let (err, mag) = (ComplexField::modulus(hd - hc), ComplexField::modulus(hc));
                assert!(
                    err < 1e-12 * mag.max(1e-3),
                    "rate {rate} f {f}: {hd} vs {hc}"
                );
            }
        }
    }

    #[test]
    fn clamped_output_does_not_wind_up() {
        let mut a = Admittance::new(&axis_params::<f64>(0.4, 40.0, 800.0, 5.0), 100.0).unwrap();
        let push = Vector6::repeat(-1.0);
        for _ in 0..1000 {
            let y = a.step(&push).unwrap();
            assert!(y[0] <= 5.0);
        }
        assert_eq!(a.output()[0], 5.0);
        // Remove the input. The first sample still averages in the last input (trapezoid); from
        // the second on, the lag decays from the clamped 5 mm/s, not from the 20 mm/s the
        // unclamped recursion would have reached.
        let ys: Vec<f64> = (0..8)
            .map(|_| a.step(&Vector6::zeros()).unwrap()[0])
            .collect();
        assert!(ys[1] < 2.0, "{ys:?}");
        assert!(ys[7].abs() < 0.01, "{ys:?}");
    }

    #[test]
    fn f2_non_finite_input_is_refused_and_state_kept() {
        // F2
        let mut a = Admittance::new(&AdmittanceConfig::<f64>::table_ii(), 100.0).unwrap();
        let e = Vector6::repeat(0.1);
        a.step(&e).unwrap();
        let before = a.output();
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let mut x = e;
            x[3] = bad;
            assert_eq!(
                a.step(&x),
                Err(ControlError::NonFiniteInput {
                    input: "wrench error",
                    index: 3
                })
            );
            assert_eq!(a.output(), before);
        }
    }

    // F2: finite inputs whose sum overflows on the θ axis (k = 0, so β = 0 and 0 × ∞ = NaN):
    // the output is refused with an error and the state kept, never clamped to −limit.
    #[test]
    fn a_non_finite_output_is_refused_not_clamped() {
        let mut a = Admittance::new(&AdmittanceConfig::<f64>::table_ii(), 100.0).unwrap();
        let huge = Vector6::new(0.0, 0.0, 0.0, 0.0, 0.0, f64::MAX);
        assert_eq!(a.step(&huge).unwrap(), Vector6::zeros());
        let before = a.output();
        assert_eq!(
            a.step(&huge),
            Err(ControlError::NonFiniteOutput {
                output: "admittance velocity",
                index: 5
            })
        );
        assert_eq!(a.output(), before);
        // An overflow on x (k > 0, |β| > 1): −∞, also refused rather than clamped to −limit.
        let mut a = Admittance::new(&AdmittanceConfig::<f64>::table_ii(), 100.0).unwrap();
        let huge = Vector6::new(f64::MAX, 0.0, 0.0, 0.0, 0.0, 0.0);
        assert_eq!(
            a.step(&huge),
            Err(ControlError::NonFiniteOutput {
                output: "admittance velocity",
                index: 0
            })
        );
        assert_eq!(a.output(), Vector6::zeros());
    }

    #[test]
    fn f14_bad_parameters_are_refused() {
        // F14
        let good = AdmittanceConfig::<f64>::table_ii();
        let mut p = good;
        p.m[2] = 0.0;
        assert!(matches!(
            Admittance::new(&p, 100.0),
            Err(ControlError::InvalidParameter {
                name: "m",
                axis: 2,
                ..
            })
        ));
        let mut p = good;
        p.k[1] = -1.0;
        assert!(Admittance::new(&p, 100.0).is_err());
        let mut p = good;
        p.limit[0] = f64::NAN;
        assert!(Admittance::new(&p, 100.0).is_err());
        assert!(matches!(
            Admittance::new(&good, 0.0),
            Err(ControlError::InvalidRate { .. })
        ));
        assert!(Admittance::new(&good, f64::INFINITY).is_err());
    }
}
