//! Gravity and bias compensation of the F/T sensor's load (Vougioukas 2001).
//!
//! # Model
//!
//! The handpiece hangs on the tool side of the sensor. In a static pose i, expressed in the sensor
//! frame {S}, the sensor reads
//!
//! f_i = m g_i + f_b,  τ_i = (m c) × g_i + τ_b,
//!
//! with m the load's mass (kg), c its centre of mass in {S} (mm), g_i the gravity vector expressed
//! in {S} (m/s²), f_b (N) and τ_b (N·mm) the sensor's offsets. [`GravityIdentification`] estimates
//! the ten unknowns φ = [m, m c_x, m c_y, m c_z, f_b, τ_b] by linear least squares over the poses (6
//! equations each), accumulating the 10×10 normal matrix pose by pose (no allocation, no stored
//! poses). [`GravityModel::compensate`] then removes the load and the offsets from a raw reading:
//! f_ext = f − m g_S − f_b, τ_ext = τ − (m c) × g_S − τ_b.
//!
//! # Units and signs
//!
//! - g_S is the acceleration of gravity (pointing towards the Earth) expressed in {S}, in m/s²: a
//!   sensor with its +z axis up sees g_S = (0, 0, −9.81). From the arm's kinematics,
//!   g_S = R⁻¹ g_base with R the orientation of {S} in the base frame and typically
//!   g_base = (0, 0, −[`STANDARD_GRAVITY`]) ([`GravityModel::compensate_oriented`]).
//! - Forces in N, torques in N·mm (= mN·m, as in [`Wrench`]) about the origin of {S}; c in mm, so
//!   (m c) × g is kg·mm·m/s² = N·mm.
//! - The sensor reports the load's weight with the sign of gravity (f = m g + f_b, the wrench the
//!   tool side applies to the sensor). A reading of the opposite sign convention yields a negative
//!   mass, which [`GravityIdentification::solve`] refuses ([`GravityError::NegativeMass`]). After
//!   compensation the wrench is the one the environment applies to the tool, as everywhere in
//!   endoctl.
//!
//! # Numerics
//!
//! The regressor uses the scaled gravity ĝ = g / g₀ (g₀ = [`STANDARD_GRAVITY`]) and the scaled
//! unknowns [m g₀ (N), g₀ m c (N·mm), f_b, τ_b], so every regressor entry is of order one and the
//! normal matrix of a good calibration has a condition number of a few units: f32 keeps about six
//! significant digits. The force equations involve only (m, f_b) and the torque equations only
//! (m c, τ_b), so the normal matrix is block diagonal up to a permutation and the relative weight of
//! forces and torques does not change the estimate. It is solved with a static-size Cholesky
//! factorization.
//!
//! # Excitation
//!
//! Let S = Σ (ĝ_i − ĝ̄)(ĝ_i − ĝ̄)ᵀ be the scatter of the scaled gravity vectors about their mean,
//! with eigenvalues λ₁ ≥ λ₂ ≥ λ₃ ≥ 0. Eliminating the offsets, the information on m is tr S and the
//! information on m c is tr(S) I − S, whose smallest eigenvalue is λ₂ + λ₃. The centre of mass is
//! therefore observable in every direction if and only if λ₂ > 0: at least three distinct gravity
//! directions (three distinct points of a sphere are never collinear). Two directions give a rank-1
//! scatter and leave m c unobservable along their difference; one direction also leaves m
//! unobservable.
//!
//! The excitation is the dimensionless e = λ₂ / Σ |ĝ_i|² ∈ [0, ½]. The six poses with gravity along
//! ±x, ±y, ±z of {S} (the recommended default) give e = 1/3, as do three mutually orthogonal
//! directions; poses spread evenly on a cone of half-angle α give e = sin²α / 2. With noise bounded
//! by r per channel and |g_i| = g₀, the errors are bounded by |δ(m g₀)| ≤ r_f √(3 / (2e)) and
//! |δ(g₀ m c)| ≤ r_τ √(3 / e) (Cauchy–Schwarz on the centred problem). [`GravityConfig`]'s default
//! threshold, e ≥ [`DEFAULT_MIN_EXCITATION`] = 0.01, is a cone of about 8°: it refuses data that are
//! degenerate up to the kinematics' noise (two directions, each repeated with a 1 mrad error, give
//! e < 1e-6) while accepting any deliberate calibration (poses spread on a 45° cone give e = 0.25;
//! six or more random orientations typically give 0.1 to 0.4). At e = 0.01 the bound on
//! g₀ m c is 17 r_τ, about 2 N·mm for one count of the Mini40.
//!
//! # Checking a fit
//!
//! The residual of the fit at a calibration pose is the compensated reading of that pose:
//! `model.compensate(&measured, &gravity_s)` should be at the sensor's noise level for every pose
//! used; a larger value means the arm was not at rest or the tool touched something.
//!
//! ```
//! use endoctl::ft::{GravityIdentification, GravityModel, STANDARD_GRAVITY};
//! use endoctl::nalgebra::Vector3;
//! // A load of 0.25 kg, centre of mass 7 mm along +z of {S}, offsets on two channels.
//! let truth = GravityModel::new(0.25, Vector3::new(0.0, 0.0, 7.0), Vector3::new(0.3, 0.0, 0.0),
//!     Vector3::new(0.0, 170.0, 0.0))?;
//! let mut id = GravityIdentification::<f64>::new();
//! for axis in [Vector3::x(), -Vector3::x(), Vector3::y(), -Vector3::y(), Vector3::z(), -Vector3::z()] {
//!     let g = axis * STANDARD_GRAVITY;
//!     id.add_pose(&g, &truth.predict(&g))?;
//! }
//! let model = id.solve()?;
//! assert!((model.mass_kg() - 0.25).abs() < 1e-12);
//! assert!((model.com_mm() - truth.com_mm()).norm() < 1e-9);
//! # Ok::<(), endoctl::ft::GravityError>(())
//! ```

use core::fmt;

use nalgebra::linalg::{Cholesky, SymmetricEigen};
use nalgebra::{Matrix3, SMatrix, SVector, UnitQuaternion, Vector3};

use super::Wrench;
use crate::num::Real;
use crate::num::{all_finite, lit, to_f32};

/// Standard gravity g₀, m/s² (the magnitude of g_base for a level base; also the scale of the
/// regressor, module docs).
pub const STANDARD_GRAVITY: f64 = 9.80665;

/// Fewest poses [`GravityIdentification::solve`] accepts (three distinct gravity directions are
/// needed to observe the centre of mass, module docs).
pub const MIN_POSES: u32 = 3;

/// Default [`GravityConfig::min_excitation`] (dimensionless, module docs): a cone of about 8°.
pub const DEFAULT_MIN_EXCITATION: f64 = 0.01;

/// Default [`GravityConfig::max_com_mm`], mm: well beyond any handpiece mounted on the sensor, it
/// mainly refuses the near-zero mass (no tool mounted, wrong units) for which c = (m c) / m explodes.
pub const DEFAULT_MAX_COM_MM: f64 = 200.0;

/// Number of unknowns: m, m c (3), f_b (3), τ_b (3).
const UNKNOWNS: usize = 10;

/// Iteration cap of the 3×3 symmetric eigenvalue solver (bounded work; it needs a handful).
const EIGEN_MAX_ITERATIONS: usize = 100;

/// Why an identification, a model or a compensation was refused.
///
/// Numbers are carried as `f32` whatever the scalar: they are diagnostics, never control values.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub enum GravityError {
    /// An input or a result is NaN or infinite (F2). `quantity` names it: `"gravity"`,
    /// `"wrench"`, `"orientation"`, `"mass_kg"`, `"com_mm"`, `"force_bias_n"`,
    /// `"torque_bias_nmm"`, `"accumulated sums"` (a finite pose so large the sums overflow) or
    /// `"result"` (a compensation that overflowed).
    NonFinite {
        /// What was not finite.
        quantity: &'static str,
    },
    /// Fewer poses than the model needs.
    TooFewPoses {
        /// Poses accumulated.
        poses: u32,
        /// Poses required ([`MIN_POSES`]).
        required: u32,
    },
    /// The gravity directions do not observe the centre of mass in every direction: the
    /// excitation e (module docs) is below the configured minimum.
    PoorlyExcited {
        /// The excitation e = λ₂ / Σ |ĝ_i|² (dimensionless, 0 to ½).
        excitation: f32,
        /// The configured minimum ([`GravityConfig::min_excitation`]).
        min_excitation: f32,
    },
    /// The normal equations could not be factorized (not positive definite in floating point).
    Singular,
    /// The estimated (or given) mass is negative: the sensor's sign convention is flipped
    /// relative to f = m g + f_b, or gravity was given pointing up.
    NegativeMass {
        /// The mass, kg.
        mass_kg: f32,
    },
    /// The estimated centre of mass lies farther from the sensor origin than the configured limit
    /// (typically a near-zero mass: no load, or gravity in wrong units).
    ImplausibleCom {
        /// |c|, mm (infinite for a zero mass).
        distance_mm: f32,
        /// The configured limit ([`GravityConfig::max_com_mm`]), mm.
        limit_mm: f32,
    },
    /// A configuration value is out of its domain.
    InvalidConfig {
        /// The field name of [`GravityConfig`].
        field: &'static str,
    },
}

impl fmt::Display for GravityError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::NonFinite { quantity } => {
                write!(f, "gravity compensation: {quantity} not finite")
            }
            Self::TooFewPoses { poses, required } => write!(
                f,
                "gravity identification needs {required} poses, got {poses}"
            ),
            Self::PoorlyExcited {
                excitation,
                min_excitation,
            } => write!(
                f,
                "gravity directions excite the centre of mass too little ({excitation} < {min_excitation})"
            ),
            Self::Singular => write!(f, "gravity identification: singular normal equations"),
            Self::NegativeMass { mass_kg } => write!(
                f,
                "negative load mass {mass_kg} kg (sensor sign convention flipped?)"
            ),
            Self::ImplausibleCom {
                distance_mm,
                limit_mm,
            } => write!(
                f,
                "centre of mass {distance_mm} mm from the sensor origin (limit {limit_mm} mm)"
            ),
            Self::InvalidConfig { field } => {
                write!(f, "invalid gravity identification configuration: {field}")
            }
        }
    }
}

impl core::error::Error for GravityError {}

/// Acceptance limits of [`GravityIdentification::solve`]. Build with [`GravityConfig::default`]
/// and adjust fields; [`GravityConfig::validate`] says what is wrong.
///
/// ```
/// use endoctl::ft::GravityConfig;
/// let mut c = GravityConfig::<f32>::default();
/// c.max_com_mm = 50.0;
/// assert!(c.validate().is_ok());
/// c.min_excitation = 0.0;
/// assert!(c.validate().is_err());
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub struct GravityConfig<T: Real> {
    /// Smallest accepted excitation e = λ₂ / Σ |ĝ_i|² (dimensionless, in (0, ½]; module docs).
    /// Default [`DEFAULT_MIN_EXCITATION`] = 0.01.
    pub min_excitation: T,
    /// Largest accepted distance of the centre of mass from the origin of {S}, mm (> 0; +∞ turns
    /// the check off). Default [`DEFAULT_MAX_COM_MM`] = 200 mm.
    pub max_com_mm: T,
}

impl<T: Real> Default for GravityConfig<T> {
    fn default() -> Self {
        Self {
            min_excitation: lit(DEFAULT_MIN_EXCITATION),
            max_com_mm: lit(DEFAULT_MAX_COM_MM),
        }
    }
}

impl<T: Real> GravityConfig<T> {
    /// Checks every field: `min_excitation` finite in (0, ½] (above ½ no data can pass),
    /// `max_com_mm` positive (possibly +∞), neither NaN.
    pub fn validate(&self) -> Result<(), GravityError> {
        let e = self.min_excitation;
        if !(e.is_finite() && e > T::zero() && e <= lit(0.5)) {
            return Err(GravityError::InvalidConfig {
                field: "min_excitation",
            });
        }
        if !(self.max_com_mm > T::zero()) {
            return Err(GravityError::InvalidConfig {
                field: "max_com_mm",
            });
        }
        Ok(())
    }
}

/// The identified (or given) load and offsets of the sensor, validated: finite values and a
/// non-negative mass. Fields are private so that a model cannot be altered into an invalid one;
/// read them with the getters.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct GravityModel<T: Real> {
    mass_kg: T,
    com_mm: Vector3<T>,
    force_bias_n: Vector3<T>,
    torque_bias_nmm: Vector3<T>,
    /// m c, kg·mm, precomputed for the compensation.
    first_moment: Vector3<T>,
}

impl<T: Real> GravityModel<T> {
    /// A model from its parameters (for instance a stored calibration): mass in kg (≥ 0; 0 for a
    /// bias-only model), centre of mass in {S} in mm, force offset in N, torque offset in N·mm.
    ///
    /// ```
    /// use endoctl::ft::GravityModel;
    /// use endoctl::nalgebra::Vector3;
    /// let m = GravityModel::new(0.25, Vector3::new(-0.9, -0.1, 7.1), Vector3::zeros(), Vector3::zeros());
    /// assert!(m.is_ok());
    /// assert!(GravityModel::new(-0.25, Vector3::zeros(), Vector3::zeros(), Vector3::zeros()).is_err());
    /// ```
    pub fn new(
        mass_kg: T,
        com_mm: Vector3<T>,
        force_bias_n: Vector3<T>,
        torque_bias_nmm: Vector3<T>,
    ) -> Result<Self, GravityError> {
        let non_finite = |quantity| Err(GravityError::NonFinite { quantity });
        if !mass_kg.is_finite() {
            return non_finite("mass_kg");
        }
        if !all_finite(com_mm.iter()) {
            return non_finite("com_mm");
        }
        if !all_finite(force_bias_n.iter()) {
            return non_finite("force_bias_n");
        }
        if !all_finite(torque_bias_nmm.iter()) {
            return non_finite("torque_bias_nmm");
        }
        if mass_kg < T::zero() {
            return Err(GravityError::NegativeMass {
                mass_kg: to_f32(mass_kg),
            });
        }
        let first_moment = com_mm * mass_kg;
        if !all_finite(first_moment.iter()) {
            return non_finite("com_mm");
        }
        Ok(Self {
            mass_kg,
            com_mm,
            force_bias_n,
            torque_bias_nmm,
            first_moment,
        })
    }

    /// The model of no load and no offsets: compensation leaves a reading unchanged. Valid by
    /// construction.
    ///
    /// ```
    /// use endoctl::ft::GravityModel;
    /// assert_eq!(GravityModel::<f64>::zero().mass_kg(), 0.0);
    /// ```
    pub fn zero() -> Self {
        Self {
            mass_kg: T::zero(),
            com_mm: Vector3::zeros(),
            force_bias_n: Vector3::zeros(),
            torque_bias_nmm: Vector3::zeros(),
            first_moment: Vector3::zeros(),
        }
    }

    /// Mass of the load, kg (≥ 0).
    pub fn mass_kg(&self) -> T {
        self.mass_kg
    }

    /// Centre of mass of the load in {S}, mm.
    pub fn com_mm(&self) -> Vector3<T> {
        self.com_mm
    }

    /// Force offset f_b of the sensor in {S}, N (what it reads with no load, added to the load).
    pub fn force_bias_n(&self) -> Vector3<T> {
        self.force_bias_n
    }

    /// Torque offset τ_b of the sensor in {S}, N·mm (= mN·m).
    pub fn torque_bias_nmm(&self) -> Vector3<T> {
        self.torque_bias_nmm
    }

    /// First moment of mass m c in {S}, kg·mm.
    pub fn first_moment_kgmm(&self) -> Vector3<T> {
        self.first_moment
    }

    /// The reading the model predicts at rest, with no contact: f = m g_S + f_b,
    /// τ = (m c) × g_S + τ_b (N, N·mm; `gravity_s` in m/s² in {S}). Intended for simulators and
    /// tests; it does not check its input (a non-finite `gravity_s` gives a non-finite wrench).
    pub fn predict(&self, gravity_s: &Vector3<T>) -> Wrench<T> {
        Wrench::new(
            gravity_s * self.mass_kg + self.force_bias_n,
            self.first_moment.cross(gravity_s) + self.torque_bias_nmm,
        )
    }

    /// The external wrench on the tool, in {S}: f_ext = f − m g_S − f_b and
    /// τ_ext = τ − (m c) × g_S − τ_b, from the raw reading (N, N·mm) and gravity in {S} (m/s²).
    ///
    /// A non-finite input, or a result that overflowed, is refused with
    /// [`GravityError::NonFinite`] (F2) rather than returned as a wrench holding NaN: a NaN wrench
    /// handed to a force loop can be laundered into a finite command by `max`/`min`/`clamp`, while
    /// a `Result` cannot be used without handling the error. The check is nine `is_finite` calls.
    ///
    /// ```
    /// use endoctl::ft::{GravityModel, Wrench};
    /// use endoctl::nalgebra::Vector3;
    /// let model = GravityModel::new(0.25, Vector3::new(0.0, 0.0, 7.0), Vector3::zeros(), Vector3::zeros())?;
    /// let g = Vector3::new(0.0, 0.0, -9.81);
    /// let ext = model.compensate(&model.predict(&g), &g)?;
    /// assert!(ext.force.norm() < 1e-12 && ext.torque.norm() < 1e-12);
    /// assert!(model.compensate(&Wrench::zero(), &Vector3::new(f64::NAN, 0.0, 0.0)).is_err());
    /// # Ok::<(), endoctl::ft::GravityError>(())
    /// ```
    pub fn compensate(
        &self,
        raw: &Wrench<T>,
        gravity_s: &Vector3<T>,
    ) -> Result<Wrench<T>, GravityError> {
        if !raw.is_finite() {
            return Err(GravityError::NonFinite { quantity: "wrench" });
        }
        if !all_finite(gravity_s.iter()) {
            return Err(GravityError::NonFinite {
                quantity: "gravity",
            });
        }
        let load = self.predict(gravity_s);
        let ext = Wrench::new(raw.force - load.force, raw.torque - load.torque);
        if ext.is_finite() {
            Ok(ext)
        } else {
            Err(GravityError::NonFinite { quantity: "result" })
        }
    }

    /// [`GravityModel::compensate`] with gravity taken from the arm: g_S = R⁻¹ g_base, where
    /// `sensor_in_base` = R is the orientation of {S} in the base frame (v_base = R v_S) and
    /// `gravity_base` is gravity in the base frame, m/s² (typically (0, 0, −[`STANDARD_GRAVITY`])).
    /// A non-finite quaternion is refused like any other non-finite input.
    ///
    /// ```
    /// use endoctl::ft::{GravityModel, STANDARD_GRAVITY};
    /// use endoctl::nalgebra::{UnitQuaternion, Vector3};
    /// let model = GravityModel::new(0.25, Vector3::zeros(), Vector3::zeros(), Vector3::zeros())?;
    /// let r = UnitQuaternion::from_euler_angles(0.0, core::f64::consts::FRAC_PI_2, 0.0);
    /// let g_base = Vector3::new(0.0, 0.0, -STANDARD_GRAVITY);
    /// let raw = model.predict(&r.inverse_transform_vector(&g_base));
    /// assert!(model.compensate_oriented(&raw, &r, &g_base)?.force.norm() < 1e-12);
    /// # Ok::<(), endoctl::ft::GravityError>(())
    /// ```
    pub fn compensate_oriented(
        &self,
        raw: &Wrench<T>,
        sensor_in_base: &UnitQuaternion<T>,
        gravity_base: &Vector3<T>,
    ) -> Result<Wrench<T>, GravityError> {
        let gravity_s = gravity_in_sensor(sensor_in_base, gravity_base)?;
        self.compensate(raw, &gravity_s)
    }
}

/// g_S = R⁻¹ g_base, refusing non-finite inputs.
fn gravity_in_sensor<T: Real>(
    sensor_in_base: &UnitQuaternion<T>,
    gravity_base: &Vector3<T>,
) -> Result<Vector3<T>, GravityError> {
    if !all_finite(sensor_in_base.coords.iter()) {
        return Err(GravityError::NonFinite {
            quantity: "orientation",
        });
    }
    if !all_finite(gravity_base.iter()) {
        return Err(GravityError::NonFinite {
            quantity: "gravity",
        });
    }
    Ok(sensor_in_base.inverse_transform_vector(gravity_base))
}

/// The 6×10 regressor of one pose in the scaled unknowns [m g₀, g₀ m c, f_b, τ_b], with
/// `g` = g_S / g₀: rows f = (m g₀) ĝ + f_b and τ = −[ĝ]× (g₀ m c) + τ_b.
fn regressor<T: Real>(g: &Vector3<T>) -> SMatrix<T, 6, UNKNOWNS> {
    let mut a = SMatrix::<T, 6, UNKNOWNS>::zeros();
    a.fixed_view_mut::<3, 1>(0, 0).copy_from(g);
    a.fixed_view_mut::<3, 3>(0, 4).fill_with_identity();
    a.fixed_view_mut::<3, 3>(3, 1)
        .copy_from(&(-g.cross_matrix()));
    a.fixed_view_mut::<3, 3>(3, 7).fill_with_identity();
    a
}

/// Least-squares identification of a [`GravityModel`] from static poses, accumulated pose by pose
/// in fixed-size storage (the 10×10 normal matrix, its right side and the scatter of the gravity
/// directions; about 1 KiB in f64). Each [`GravityIdentification::add_pose`] is O(1); poses are
/// not stored. Counts saturate at `u32::MAX` poses.
#[derive(Clone, Copy, Debug)]
pub struct GravityIdentification<T: Real> {
    config: GravityConfig<T>,
    /// Σ AᵢᵀAᵢ in the scaled unknowns.
    normal: SMatrix<T, UNKNOWNS, UNKNOWNS>,
    /// Σ Aᵢᵀ yᵢ.
    rhs: SVector<T, UNKNOWNS>,
    poses: u32,
    /// Running mean of ĝ (Welford).
    mean_g: Vector3<T>,
    /// Σ (ĝ − ĝ̄)(ĝ − ĝ̄)ᵀ (Welford).
    scatter: Matrix3<T>,
    /// Σ |ĝ|².
    sum_sq_g: T,
}

impl<T: Real> Default for GravityIdentification<T> {
    fn default() -> Self {
        Self::new()
    }
}

impl<T: Real> GravityIdentification<T> {
    /// An empty identification with the default [`GravityConfig`].
    ///
    /// ```
    /// use endoctl::ft::{GravityError, GravityIdentification};
    /// let id = GravityIdentification::<f32>::new();
    /// assert_eq!(id.poses(), 0);
    /// assert_eq!(id.solve(), Err(GravityError::TooFewPoses { poses: 0, required: 3 }));
    /// ```
    pub fn new() -> Self {
        Self {
            config: GravityConfig::default(),
            normal: SMatrix::zeros(),
            rhs: SVector::zeros(),
            poses: 0,
            mean_g: Vector3::zeros(),
            scatter: Matrix3::zeros(),
            sum_sq_g: T::zero(),
        }
    }

    /// An empty identification with the given limits, refused if they are invalid.
    ///
    /// ```
    /// use endoctl::ft::{GravityConfig, GravityIdentification};
    /// let mut c = GravityConfig::<f64>::default();
    /// c.max_com_mm = 50.0;
    /// assert!(GravityIdentification::with_config(c).is_ok());
    /// c.max_com_mm = f64::NAN;
    /// assert!(GravityIdentification::with_config(c).is_err());
    /// ```
    pub fn with_config(config: GravityConfig<T>) -> Result<Self, GravityError> {
        config.validate()?;
        Ok(Self {
            config,
            ..Self::new()
        })
    }

    /// The limits in use.
    pub fn config(&self) -> &GravityConfig<T> {
        &self.config
    }

    /// Forgets every pose (keeps the configuration).
    pub fn reset(&mut self) {
        *self = Self {
            config: self.config,
            ..Self::new()
        };
    }

    /// Number of poses accumulated.
    pub fn poses(&self) -> u32 {
        self.poses
    }

    /// Adds one static pose: gravity expressed in {S} (m/s²) and the sensor's reading there
    /// (N, N·mm), averaged over the rest period by the caller if wanted. A non-finite input, or a
    /// pose so large that the sums would overflow, is refused with [`GravityError::NonFinite`]
    /// and leaves the accumulator unchanged (F2).
    pub fn add_pose(
        &mut self,
        gravity_s: &Vector3<T>,
        measured: &Wrench<T>,
    ) -> Result<(), GravityError> {
        if !all_finite(gravity_s.iter()) {
            return Err(GravityError::NonFinite {
                quantity: "gravity",
            });
        }
        if !measured.is_finite() {
            return Err(GravityError::NonFinite { quantity: "wrench" });
        }
        let g = gravity_s / lit::<T>(STANDARD_GRAVITY);
        let a = regressor(&g);
        let normal = self.normal + a.tr_mul(&a);
        let rhs = self.rhs + a.tr_mul(&measured.to_vector());
        // Welford's update of the mean and scatter: S += d dᵀ n / (n + 1), d = ĝ − ĝ̄ (old mean).
        let n = lit::<T>(f64::from(self.poses));
        let n1 = n + T::one();
        let d = g - self.mean_g;
        let mean_g = self.mean_g + d / n1;
        let scatter = self.scatter + d * d.transpose() * (n / n1);
        let sum_sq_g = self.sum_sq_g + g.norm_squared();
        let finite = all_finite(normal.iter())
            && all_finite(rhs.iter())
            && all_finite(mean_g.iter())
            && all_finite(scatter.iter())
            && sum_sq_g.is_finite();
        if !finite {
            return Err(GravityError::NonFinite {
                quantity: "accumulated sums",
            });
        }
        self.normal = normal;
        self.rhs = rhs;
        self.mean_g = mean_g;
        self.scatter = scatter;
        self.sum_sq_g = sum_sq_g;
        self.poses = self.poses.saturating_add(1);
        Ok(())
    }

    /// [`GravityIdentification::add_pose`] with gravity taken from the arm: g_S = R⁻¹ g_base, with
    /// `sensor_in_base` = R the orientation of {S} in the base frame and `gravity_base` in m/s².
    pub fn add_pose_oriented(
        &mut self,
        sensor_in_base: &UnitQuaternion<T>,
        gravity_base: &Vector3<T>,
        measured: &Wrench<T>,
    ) -> Result<(), GravityError> {
        let gravity_s = gravity_in_sensor(sensor_in_base, gravity_base)?;
        self.add_pose(&gravity_s, measured)
    }

    /// The excitation e = λ₂ / Σ |ĝ_i|² of the poses so far (dimensionless, 0 to ½; module docs).
    /// Zero with fewer than two distinct directions, and (conservatively) if the 3×3 eigenvalue
    /// solver does not converge within its iteration cap.
    pub fn excitation(&self) -> T {
        if !(self.sum_sq_g > T::zero()) {
            return T::zero();
        }
        let Some(eig) =
            SymmetricEigen::try_new(self.scatter, T::default_epsilon(), EIGEN_MAX_ITERATIONS)
        else {
            return T::zero();
        };
        let v = eig.eigenvalues;
        let (a, b, c) = (v.x, v.y, v.z);
        // The median of three: sum minus largest minus smallest (all finite here).
        let middle = a + b + c - a.max(b).max(c) - a.min(b).min(c);
        let e = middle / self.sum_sq_g;
        // NaN.max(0) == 0: a NaN would count as no excitation (the safe side).
        e.max(T::zero())
    }

    /// Solves the normal equations and validates the estimate.
    ///
    /// Refuses, in this order: fewer than [`MIN_POSES`] poses ([`GravityError::TooFewPoses`]);
    /// an excitation below [`GravityConfig::min_excitation`] ([`GravityError::PoorlyExcited`]);
    /// normal equations that Cholesky cannot factorize or a non-finite solution
    /// ([`GravityError::Singular`]); a negative mass ([`GravityError::NegativeMass`]); a centre of
    /// mass farther than [`GravityConfig::max_com_mm`] ([`GravityError::ImplausibleCom`]).
    pub fn solve(&self) -> Result<GravityModel<T>, GravityError> {
        if self.poses < MIN_POSES {
            return Err(GravityError::TooFewPoses {
                poses: self.poses,
                required: MIN_POSES,
            });
        }
        let excitation = self.excitation();
        if !(excitation >= self.config.min_excitation) {
            return Err(GravityError::PoorlyExcited {
                excitation: to_f32(excitation),
                min_excitation: to_f32(self.config.min_excitation),
            });
        }
        let phi = Cholesky::new(self.normal)
            .ok_or(GravityError::Singular)?
            .solve(&self.rhs);
        if !all_finite(phi.iter()) {
            return Err(GravityError::Singular);
        }
        let weight_n = phi.get(0).copied().ok_or(GravityError::Singular)?;
        let scaled_moment: Vector3<T> = phi.fixed_rows::<3>(1).into_owned();
        let force_bias_n: Vector3<T> = phi.fixed_rows::<3>(4).into_owned();
        let torque_bias_nmm: Vector3<T> = phi.fixed_rows::<3>(7).into_owned();
        let mass_kg = weight_n / lit::<T>(STANDARD_GRAVITY);
        if mass_kg < T::zero() {
            return Err(GravityError::NegativeMass {
                mass_kg: to_f32(mass_kg),
            });
        }
        // c = (g₀ m c) / (m g₀); infinite for a zero mass, caught just below.
        let com_mm = scaled_moment / weight_n;
        let distance_mm = com_mm.norm();
        if !(distance_mm <= self.config.max_com_mm) {
            return Err(GravityError::ImplausibleCom {
                distance_mm: to_f32(distance_mm),
                limit_mm: to_f32(self.config.max_com_mm),
            });
        }
        GravityModel::new(mass_kg, com_mm, force_bias_n, torque_bias_nmm)
    }
}

impl<T: Real> GravityModel<T> {
    /// A placeholder for a controller that is not initialised yet (`Controller::uninit`): zeros,
    /// not a valid value to compute with.
    pub(crate) const fn blank() -> Self {
        let z = crate::num::zero3();
        Self {
            mass_kg: T::ZERO,
            com_mm: z,
            force_bias_n: z,
            torque_bias_nmm: z,
            first_moment: z,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f64::consts::{FRAC_PI_2, PI};

    /// Sensor resolution: one count, 0.01 N and 0.125 N·mm.
    const RES_F: f64 = 0.01;
    const RES_T: f64 = 0.125;
    const G: f64 = 9.81;

    /// Uniform noise in [−r, r) from a seeded ChaCha8 stream (the crate's one random-number
    /// family): deterministic.
    struct Noise(rand_chacha::ChaCha8Rng);
    impl Noise {
        fn new(seed: u64) -> Self {
            Self(rand::SeedableRng::seed_from_u64(seed))
        }
        fn unit(&mut self) -> f64 {
            let x = rand::Rng::next_u64(&mut self.0);
            (x >> 11) as f64 / (1u64 << 53) as f64
        }
        fn vec(&mut self, r: f64) -> Vector3<f64> {
            Vector3::from_fn(|_, _| r * (2.0 * self.unit() - 1.0))
        }
        fn wrench(&mut self) -> Wrench<f64> {
            Wrench::new(self.vec(RES_F), self.vec(RES_T))
        }
    }

    /// The spec's synthetic load (τ_b given in N·m there: ×1000 to N·mm).
    fn spec_model() -> GravityModel<f64> {
        GravityModel::new(
            0.25,
            Vector3::new(-0.9, -0.1, 7.1),
            Vector3::new(0.3128, -1.0857, 4.8458),
            Vector3::new(0.0006, 0.1732, -0.0431) * 1000.0,
        )
        .unwrap()
    }

    /// The spec's roll/pitch/yaw set. Convention: R = from_euler_angles(roll, pitch, yaw) is the
    /// orientation of {S} in the base, g_base = (0, 0, −9.81), g_S = Rᵀ g_base. This gives gravity
    /// along −z, +z, +x, −x, −y, +y of {S}.
    fn spec_gravity() -> [Vector3<f64>; 6] {
        let g_base = Vector3::new(0.0, 0.0, -G);
        [
            (0.0, 0.0, 0.0),
            (PI, 0.0, 0.0),
            (0.0, FRAC_PI_2, 0.0),
            (0.0, -FRAC_PI_2, 0.0),
            (FRAC_PI_2, 0.0, 0.0),
            (-FRAC_PI_2, 0.0, 0.0),
        ]
        .map(|(r, p, y)| {
            UnitQuaternion::from_euler_angles(r, p, y).inverse_transform_vector(&g_base)
        })
    }

    fn cast_w<T: Real>(w: &Wrench<f64>) -> Wrench<T> {
        Wrench::new(w.force.cast(), w.torque.cast())
    }

    /// Identifies from `gravity` with the readings of `truth` (computed in f64, rounded to `T` like
    /// a measurement) plus `noise` if given.
    fn identify<T: Real>(
        truth: &GravityModel<f64>,
        gravity: &[Vector3<f64>],
        mut noise: Option<&mut Noise>,
    ) -> GravityIdentification<T> {
        let mut id = GravityIdentification::<T>::new();
        for g in gravity {
            let mut w = truth.predict(g);
            if let Some(n) = noise.as_deref_mut() {
                let e = n.wrench();
                w = Wrench::new(w.force + e.force, w.torque + e.torque);
            }
            id.add_pose(&g.cast(), &cast_w(&w)).unwrap();
        }
        id
    }

    fn f64_of<T: Real>(x: T) -> f64 {
        x.to_subset_unchecked()
    }

    struct Errors {
        mass_kg: f64,
        com_mm: f64,
        force_bias_n: f64,
        torque_bias_nmm: f64,
    }

    fn errors<T: Real>(est: &GravityModel<T>, truth: &GravityModel<f64>) -> Errors {
        let v = |x: Vector3<T>| Vector3::new(f64_of(x.x), f64_of(x.y), f64_of(x.z));
        Errors {
            mass_kg: (f64_of(est.mass_kg()) - truth.mass_kg()).abs(),
            com_mm: (v(est.com_mm()) - truth.com_mm()).amax(),
            force_bias_n: (v(est.force_bias_n()) - truth.force_bias_n()).amax(),
            torque_bias_nmm: (v(est.torque_bias_nmm()) - truth.torque_bias_nmm()).amax(),
        }
    }

    /// The spec's synthetic check with noise of one count per channel.
    ///
    /// Worst-case bounds for the six ±axis poses (Σĝ = 0, Σ|ĝ|² = 6|ĝ|², |ĝ| = 9.81/g₀), with
    /// every noise component |n| ≤ r:
    /// - m g₀ = Σ ĝ·f / Σ|ĝ|², each pose contributes one channel: |δm| ≤ r_f / 9.81 (1.02e-3 kg);
    /// - f_b = mean of f: |δf_b|∞ ≤ r_f;
    /// - g₀ m c = ¼ Σ ĝ × τ (the torque block is 4|ĝ|² I), four poses per component:
    ///   |δ(m c)|∞ ≤ r_τ / 9.81 (0.0127 kg·mm), so |δc|∞ ≤ (r_τ + |c|∞ r_f) / (9.81 (m − |δm|))
    ///   (0.083 mm);
    /// - τ_b = mean of τ: |δτ_b|∞ ≤ r_τ.
    ///
    /// Then a new pose with fresh noise: |f_ext| ≤ |n_f| + |δm| |g| + |δf_b| ≤ (2√3 + 1) r_f and
    /// |τ_ext| ≤ |n_τ| + |δ(m c) × g| + |δτ_b| ≤ 3√3 r_τ (componentwise bounds, then norms).
    fn synthetic<T: Real>(rounding: f64) -> Errors {
        let truth = spec_model();
        let mut noise = Noise::new(0x9E37_79B9_7F4A_7C15);
        let id = identify::<T>(&truth, &spec_gravity(), Some(&mut noise));
        assert_eq!(id.poses(), 6);
        let e = f64_of(id.excitation());
        assert!((e - 1.0 / 3.0).abs() < 1e-5, "excitation {e}");
        let est = id.solve().unwrap();
        let err = errors(&est, &truth);

        let dm = RES_F / G;
        let dc = (RES_T + 7.1 * RES_F) / (G * (0.25 - dm));
        assert!(err.mass_kg <= dm + rounding, "mass error {}", err.mass_kg);
        assert!(err.com_mm <= dc + rounding, "com error {}", err.com_mm);
        assert!(err.force_bias_n <= RES_F + rounding);
        assert!(err.torque_bias_nmm <= RES_T + rounding * 100.0);

        // A new pose, not used for the fit, with its own noise.
        let r = UnitQuaternion::from_euler_angles(0.4, -0.7, 1.2);
        let g_base = Vector3::new(0.0, 0.0, -G);
        let g_s = r.inverse_transform_vector(&g_base);
        let n = noise.wrench();
        let raw = truth.predict(&g_s);
        let raw = Wrench::new(raw.force + n.force, raw.torque + n.torque);
        let ext = est
            .compensate_oriented(&cast_w(&raw), &r.cast(), &g_base.cast())
            .unwrap();
        let f_ext = f64_of(ext.force.norm());
        let t_ext = f64_of(ext.torque.norm());
        assert!(
            f_ext <= (2.0 * 3f64.sqrt() + 1.0) * RES_F,
            "|f_ext| {f_ext}"
        );
        assert!(t_ext <= 3.0 * 3f64.sqrt() * RES_T, "|τ_ext| {t_ext}");
        // The same through `compensate` with g_S directly.
        let direct = est.compensate(&cast_w(&raw), &g_s.cast()).unwrap();
        assert!(f64_of((direct.to_vector() - ext.to_vector()).amax()) < 1e3 * rounding + 1e-9);
        println!(
            "{}: |δm| {:.3e} kg, |δc|∞ {:.3e} mm, |δf_b|∞ {:.3e} N, |δτ_b|∞ {:.3e} N·mm, \
             new pose |f_ext| {:.3e} N, |τ_ext| {:.3e} N·mm",
            core::any::type_name::<T>(),
            err.mass_kg,
            err.com_mm,
            err.force_bias_n,
            err.torque_bias_nmm,
            f_ext,
            t_ext
        );
        err
    }

    #[test]
    fn synthetic_check_f64() {
        synthetic::<f64>(1e-12);
    }

    #[test]
    fn synthetic_check_f32() {
        synthetic::<f32>(1e-5);
    }

    /// Without noise the estimate is exact up to rounding: catches a wrong sign or scale that the
    /// noise tolerance above might hide.
    fn noise_free<T: Real>(tol: f64) {
        let truth = spec_model();
        let id = identify::<T>(&truth, &spec_gravity(), None);
        let err = errors(&id.solve().unwrap(), &truth);
        println!(
            "{} noise-free: {:.1e} kg, {:.1e} mm, {:.1e} N, {:.1e} N·mm",
            core::any::type_name::<T>(),
            err.mass_kg,
            err.com_mm,
            err.force_bias_n,
            err.torque_bias_nmm
        );
        assert!(err.mass_kg < tol);
        assert!(err.com_mm < tol * 10.0);
        assert!(err.force_bias_n < tol * 10.0);
        assert!(err.torque_bias_nmm < tol * 200.0);
    }

    #[test]
    fn noise_free_is_exact_f64() {
        noise_free::<f64>(1e-13);
    }

    #[test]
    fn noise_free_is_exact_f32() {
        noise_free::<f32>(1e-6);
    }

    fn rejections<T: Real>() {
        let truth = spec_model();
        let gs = spec_gravity();
        let mut noise = Noise::new(7);

        // Two poses.
        let id = identify::<T>(&truth, &gs[..2], Some(&mut noise));
        assert_eq!(
            id.solve(),
            Err(GravityError::TooFewPoses {
                poses: 2,
                required: 3
            })
        );

        // Gravity only along ±z, six poses: c_z and m are observable, c_x, c_y are not.
        let z = [gs[0], gs[1], gs[0], gs[1], gs[0], gs[1]];
        let id = identify::<T>(&truth, &z, Some(&mut noise));
        assert!(f64_of(id.excitation()) < 1e-6);
        assert!(matches!(
            id.solve(),
            Err(GravityError::PoorlyExcited { excitation, min_excitation })
                if excitation < 1e-6 && (min_excitation - 0.01).abs() < 1e-9
        ));

        // Two distinct directions (−z and +x), with the directions perturbed by 1 mrad.
        let tilt = UnitQuaternion::from_euler_angles(1e-3, -1e-3, 0.0);
        let two = [gs[0], gs[2], tilt * gs[0], tilt * gs[2], gs[0], gs[2]];
        let id = identify::<T>(&truth, &two, Some(&mut noise));
        let e = f64_of(id.excitation());
        assert!(e < 1e-6, "excitation {e}");
        assert!(matches!(
            id.solve(),
            Err(GravityError::PoorlyExcited { .. })
        ));

        // One direction, repeated.
        let one = [gs[3]; 4];
        let id = identify::<T>(&truth, &one, None);
        assert_eq!(f64_of(id.excitation()), 0.0);
        assert!(matches!(
            id.solve(),
            Err(GravityError::PoorlyExcited { .. })
        ));

        // Sign convention flipped: the sensor reports −f (the torques are left as they are).
        let mut id = GravityIdentification::<T>::new();
        for g in &gs {
            let w = truth.predict(g);
            let flipped = Wrench::new(-w.force, w.torque);
            id.add_pose(&g.cast(), &cast_w(&flipped)).unwrap();
        }
        match id.solve() {
            Err(GravityError::NegativeMass { mass_kg }) => assert!((mass_kg + 0.25).abs() < 1e-4),
            other => panic!("expected NegativeMass, got {other:?}"),
        }
        // The whole wrench flipped: also a negative mass.
        let mut id = GravityIdentification::<T>::new();
        for g in &gs {
            let w = truth.predict(g);
            id.add_pose(&g.cast(), &cast_w(&Wrench::new(-w.force, -w.torque)))
                .unwrap();
        }
        assert!(matches!(id.solve(), Err(GravityError::NegativeMass { .. })));

        // Implausible centre of mass: a limit below |c| = 7.16 mm; and no load at all.
        let config = GravityConfig {
            max_com_mm: lit(5.0),
            ..GravityConfig::default()
        };
        let mut id = GravityIdentification::<T>::with_config(config).unwrap();
        for g in &gs {
            id.add_pose(&g.cast(), &cast_w(&truth.predict(g))).unwrap();
        }
        assert!(matches!(
            id.solve(),
            Err(GravityError::ImplausibleCom { distance_mm, limit_mm })
                if (distance_mm - 7.157).abs() < 1e-3 && limit_mm == 5.0
        ));
        let empty = GravityModel::new(
            0.0,
            Vector3::zeros(),
            truth.force_bias_n(),
            truth.torque_bias_nmm(),
        )
        .unwrap();
        let id = identify::<T>(&empty, &gs, Some(&mut noise));
        assert!(matches!(
            id.solve(),
            Err(GravityError::ImplausibleCom { .. } | GravityError::NegativeMass { .. })
        ));
    }

    #[test]
    fn rejections_f64() {
        rejections::<f64>();
    }

    #[test]
    fn rejections_f32() {
        rejections::<f32>();
    }

    // F2: a non-finite input is refused and leaves the accumulator as it was.
    fn non_finite_poses<T: Real>() {
        let truth = spec_model();
        let gs = spec_gravity();
        let clean = identify::<T>(&truth, &gs, None);
        let mut id = identify::<T>(&truth, &gs, None);
        let g: Vector3<T> = gs[0].cast();
        let w: Wrench<T> = cast_w(&truth.predict(&gs[0]));
        let nan: T = lit(f64::NAN);
        let inf = T::one() / T::zero();

        let mut bad_g = g;
        bad_g.y = nan;
        assert_eq!(
            id.add_pose(&bad_g, &w),
            Err(GravityError::NonFinite {
                quantity: "gravity"
            })
        );
        bad_g.y = -inf;
        assert!(id.add_pose(&bad_g, &w).is_err());
        let mut bad_w = w;
        bad_w.torque.z = nan;
        assert_eq!(
            id.add_pose(&g, &bad_w),
            Err(GravityError::NonFinite { quantity: "wrench" })
        );
        bad_w.torque.z = T::zero();
        bad_w.force.x = inf;
        assert!(id.add_pose(&g, &bad_w).is_err());
        // Finite but so large the sums overflow.
        let huge = Wrench::new(Vector3::repeat(T::max_value().unwrap()), Vector3::zeros());
        assert_eq!(
            id.add_pose(&g, &huge),
            Err(GravityError::NonFinite {
                quantity: "accumulated sums"
            })
        );
        let mut q = UnitQuaternion::<T>::identity();
        q.as_mut_unchecked().coords.w = nan;
        assert_eq!(
            id.add_pose_oriented(&q, &g, &w),
            Err(GravityError::NonFinite {
                quantity: "orientation"
            })
        );

        assert_eq!(id.poses(), 6);
        assert_eq!(id.solve(), clean.solve());
        assert!(id.solve().is_ok());
    }

    #[test]
    fn non_finite_poses_refused_f64() {
        non_finite_poses::<f64>();
    }

    #[test]
    fn non_finite_poses_refused_f32() {
        non_finite_poses::<f32>();
    }

    // F2: compensation never returns a wrench from non-finite data.
    fn non_finite_compensation<T: Real>() {
        let model: GravityModel<T> = {
            let t = spec_model();
            GravityModel::new(
                lit(t.mass_kg()),
                t.com_mm().cast(),
                t.force_bias_n().cast(),
                t.torque_bias_nmm().cast(),
            )
            .unwrap()
        };
        let g = Vector3::new(T::zero(), T::zero(), lit(-G));
        let w = model.predict(&g);
        let nan: T = lit(f64::NAN);
        let q = UnitQuaternion::identity();
        assert!(model.compensate(&w, &g).unwrap().is_finite());

        for i in 0..6 {
            let mut v = w.to_vector();
            v[i] = nan;
            assert_eq!(
                model.compensate(&Wrench::from_vector(&v), &g),
                Err(GravityError::NonFinite { quantity: "wrench" })
            );
            assert!(
                model
                    .compensate_oriented(&Wrench::from_vector(&v), &q, &g)
                    .is_err()
            );
        }
        for i in 0..3 {
            let mut bad = g;
            bad[i] = T::one() / T::zero();
            assert_eq!(
                model.compensate(&w, &bad),
                Err(GravityError::NonFinite {
                    quantity: "gravity"
                })
            );
            assert!(model.compensate_oriented(&w, &q, &bad).is_err());
        }
        let mut bad_q = q;
        bad_q.as_mut_unchecked().coords.x = nan;
        assert_eq!(
            model.compensate_oriented(&w, &bad_q, &g),
            Err(GravityError::NonFinite {
                quantity: "orientation"
            })
        );
        // Finite inputs whose compensation overflows.
        let max = T::max_value().unwrap();
        let big = Wrench::new(Vector3::new(-max, T::zero(), T::zero()), Vector3::zeros());
        let down = Vector3::new(max, T::zero(), T::zero());
        assert_eq!(
            model.compensate(&big, &down),
            Err(GravityError::NonFinite { quantity: "result" })
        );
    }

    #[test]
    fn non_finite_compensation_refused_f64() {
        non_finite_compensation::<f64>();
    }

    #[test]
    fn non_finite_compensation_refused_f32() {
        non_finite_compensation::<f32>();
    }

    #[test]
    fn model_validation() {
        let z = Vector3::<f64>::zeros();
        let nan = Vector3::new(0.0, f64::NAN, 0.0);
        assert_eq!(
            GravityModel::new(f64::NAN, z, z, z),
            Err(GravityError::NonFinite {
                quantity: "mass_kg"
            })
        );
        assert_eq!(
            GravityModel::new(0.1, nan, z, z),
            Err(GravityError::NonFinite { quantity: "com_mm" })
        );
        assert_eq!(
            GravityModel::new(0.1, z, nan, z),
            Err(GravityError::NonFinite {
                quantity: "force_bias_n"
            })
        );
        assert_eq!(
            GravityModel::new(0.1, z, z, nan),
            Err(GravityError::NonFinite {
                quantity: "torque_bias_nmm"
            })
        );
        assert_eq!(
            GravityModel::new(-0.1, z, z, z),
            Err(GravityError::NegativeMass { mass_kg: -0.1 })
        );
        let m = GravityModel::new(0.0, z, Vector3::x(), Vector3::y()).unwrap();
        let ext = m.compensate(&Wrench::new(Vector3::x(), Vector3::y()), &-Vector3::z());
        assert_eq!(ext, Ok(Wrench::zero()));
        let m = spec_model();
        assert!((m.first_moment_kgmm() - m.com_mm() * 0.25).norm() < 1e-15);
    }

    #[test]
    fn config_validation() {
        let ok = GravityConfig::<f64>::default();
        assert!(ok.validate().is_ok());
        for e in [0.0, -0.1, 0.6, f64::NAN, f64::INFINITY] {
            let mut c = ok;
            c.min_excitation = e;
            assert_eq!(
                c.validate(),
                Err(GravityError::InvalidConfig {
                    field: "min_excitation"
                })
            );
        }
        for l in [0.0, -1.0, f64::NAN] {
            let mut c = ok;
            c.max_com_mm = l;
            assert!(GravityIdentification::with_config(c).is_err());
        }
        let mut c = ok;
        c.max_com_mm = f64::INFINITY;
        let mut id = GravityIdentification::with_config(c).unwrap();
        assert_eq!(id.config().max_com_mm, f64::INFINITY);
        for g in spec_gravity() {
            id.add_pose(&g, &spec_model().predict(&g)).unwrap();
        }
        assert!(id.solve().is_ok());
        id.reset();
        assert_eq!(id.poses(), 0);
        assert_eq!(id.config().max_com_mm, f64::INFINITY);
        assert_eq!(id.excitation(), 0.0);
    }

    /// Excitation values stated in the module docs.
    #[test]
    fn excitation_values() {
        let ex = |gs: &[Vector3<f64>]| {
            let mut id = GravityIdentification::<f64>::new();
            for g in gs {
                id.add_pose(g, &Wrench::zero()).unwrap();
            }
            id.excitation()
        };
        let axes = spec_gravity();
        assert!((ex(&axes) - 1.0 / 3.0).abs() < 1e-4);
        let orth = [Vector3::x() * G, Vector3::y() * G, Vector3::z() * G];
        assert!((ex(&orth) - 1.0 / 3.0).abs() < 1e-12);
        let alpha = 8.13f64.to_radians();
        let cone: [Vector3<f64>; 8] = core::array::from_fn(|k| {
            let phi = k as f64 * PI / 4.0;
            Vector3::new(
                alpha.sin() * phi.cos(),
                alpha.sin() * phi.sin(),
                -alpha.cos(),
            ) * G
        });
        assert!((ex(&cone) - alpha.sin().powi(2) / 2.0).abs() < 1e-12);
        assert!((ex(&cone) - DEFAULT_MIN_EXCITATION).abs() < 2e-4);
        assert_eq!(ex(&[]), 0.0);
        assert_eq!(ex(&[Vector3::zeros(); 3]), 0.0);
    }

    #[test]
    fn display() {
        let e = GravityError::PoorlyExcited {
            excitation: 0.001,
            min_excitation: 0.01,
        };
        assert!(e.to_string().contains("0.001"));
        let e = GravityError::NegativeMass { mass_kg: -0.25 };
        assert!(e.to_string().contains("-0.25"));
        let e = GravityError::TooFewPoses {
            poses: 2,
            required: 3,
        };
        assert_eq!(e.to_string(), "gravity identification needs 3 poses, got 2");
    }
}
