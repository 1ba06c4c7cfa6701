//! The hybrid position/force controller of Fig. 10, with the paper's three variants.
//!
//! # Frames, chain and signs
//! - {B}: PTM base, fixed to the flange. {A}: anchor on the teeth. {F}: file frame (origin at the
//!   top of the fluted part, +z along the file toward the tip), fixed to the flange; its pose in
//!   {B} is [`HybridConfig::file_in_base`] (CAD + TCP calibration).
//! - The PTM measures p_s = ᴮT_A; registration stored p_d (the value of ᴮT_A when leaving Idle).
//! - **Pose error.** The rigid motion M of {F}, expressed in {F}, that brings the relative pose
//!   back to p_d while the patient stays put: with ᶠT_B = (ᴮT_F)⁻¹,
//!   M = ᶠT_B · p_s · p_d⁻¹ · ᴮT_F. Moving the file by M (F ← F·M) makes ᴮT_A equal p_d again
//!   exactly (tested). The error vector is e = (t_M, log R_M): the translation of M in mm and its
//!   rotation vector in rad, both in {F} — computed on SE(3), never by subtracting Euler angles.
//!   A patient moving +1 mm along x of {F} gives e_x = +1 mm: the file follows.
//! - **Wrenches** are those the environment applies to the file, in {F}, at its origin, after
//!   gravity/bias compensation ([`Wrench`]). Pushing into the canal reads f_z < 0; the desired
//!   insertion wrench is therefore ξ_d,z < 0.
//! - **Admittance** (Eq. 22): ṗ_adm = C(s)(ξ_d − ξ_s) + ṗ_f per axis with C(s) = −k_a/(m_a s + b_a)
//!   ([`Admittance`]), θ (file spin) has k_a = 0: reactive drilling torque never steers the robot.
//! - **Compensator** (Eq. 24): ṗ_f = (k_f δ_x, k_f δ_y, 0, 0, 0, 0), δ from the file model
//!   ([`FileModel::estimate`]): the file bends the way the wall pushes it, and the robot moves the
//!   same way to straighten it.
//! - **Position loop** (Eqs. 20–21): p_err = e + p_adm, with p_adm = ∫ ṗ_adm dt, and
//!   ṗ_cmd = k_p ∘ p_err + k_d ∘ ṗ_err ([`Pd`]).
//!
//! # Multi-rate
//! [`Hybrid::step`] is called at the tick rate ([`HybridConfig::tick_hz`], 500 Hz: the position
//! loop rate). The force loop (admittance and compensator) runs on ticks 0, d, 2d, … with the
//! divider d = tick_hz / force_hz (5 for 500/100 Hz; the constructor refuses a non-integer
//! ratio); between its runs ṗ_adm is held. p_adm integrates the held ṗ_adm every tick
//! (dt = 1/tick_hz) and is clamped to ±[`HybridConfig::max_offset`] (no wind-up).
//!
//! # Variants (Table V)
//! - (a) [`Variant::AdmittanceOnly`]: ṗ_cmd = C(s)(ξ_d − ξ_s); no PTM, no compensator.
//! - (b) [`Variant::AdmittanceCompensator`]: ṗ_cmd = C(s)(ξ_d − ξ_s) + ṗ_f; no PTM.
//! - (c) [`Variant::Hybrid`]: the full Fig. 10 loop above.
//! - (d) [`Variant::FeedForward`], endoctl's, beyond the paper: (c) plus a feed-forward of the
//!   patient's velocity, ṗ_cmd = sat(k_p ∘ p_err + k_d ∘ ṗ_err + ṗ_ff + g ∘ ṗ_adm), where ṗ_ff
//!   ([`HybridInput::feedforward`], from [`FeedForward`](super::FeedForward)) is the twist the
//!   file must have to stay put relative to the tooth and sat the PD's limits. The PD then only
//!   corrects what the feed-forward misses instead of carrying the patient's whole velocity as a
//!   lag of v / k_p (0.5 mm at 2.5 mm/s) — or, in the canal, as a contact force the admittance
//!   turns into an offset. (d) also leaks the lateral and tilt admittance offset
//!   ([`FeedForwardConfig::offset_leak_per_s`]), so that a zero-mean force the sensor sees
//!   (handpiece vibration) cannot walk it, and adds the share g
//!   ([`FeedForwardConfig::admittance_feedforward`], 1 on z by default) of the admittance
//!   velocity ṗ_adm, so that the file moves with the admittance's target instead of lagging it
//!   through the PD (the push along z does not ring). Without a feed-forward (`None`) (d) is (c)
//!   apart from the leak and g (docs/feedforward.md). (d) is the controller's default variant.
//!
//! For (a) and (b) the command is clamped to the admittance limits. (c) ignores
//! [`HybridInput::feedforward`]: its output is bit for bit the same with or without one.

use nalgebra::{Isometry3, Vector6};

use super::error::{ControlError, check_finite, clamp_finite};
use super::params::TABLE_II;
use super::{Admittance, AdmittanceConfig, FeedForwardConfig, Pd, PdConfig};
use crate::deflection::{Deflection, FileModel};
use crate::ft::Wrench;
use crate::num::Real;
use crate::num::{lit, to_f32};

/// Which of the paper's controllers runs (Table V).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Variant {
    /// (a) admittance only.
    AdmittanceOnly,
    /// (b) admittance and the file-flexibility compensator, no PTM.
    AdmittanceCompensator,
    /// (c) hybrid position/force control with the PTM inner loop.
    Hybrid,
    /// (d) endoctl's: (c) plus the feed-forward of the patient's velocity
    /// ([`HybridInput::feedforward`]; module docs). Not in the paper. The variant of
    /// [`ControllerConfig::new`](crate::ControllerConfig::new) (docs/feedforward.md says where
    /// it wins and where (c) is kept).
    FeedForward,
}

impl Variant {
    /// The label: the paper's `'a'`, `'b'` or `'c'`, and `'d'` for endoctl's feed-forward.
    pub fn label(self) -> char {
        match self {
            Self::AdmittanceOnly => 'a',
            Self::AdmittanceCompensator => 'b',
            Self::Hybrid => 'c',
            Self::FeedForward => 'd',
        }
    }

    /// The variant of a label `'a'`, `'b'`, `'c'`, `'d'`.
    ///
    /// ```
    /// use endoctl::control::Variant;
    /// assert_eq!(Variant::from_label('c'), Some(Variant::Hybrid));
    /// assert_eq!(Variant::from_label('d'), Some(Variant::FeedForward));
    /// assert_eq!(Variant::from_label('e'), None);
    /// ```
    pub fn from_label(label: char) -> Option<Self> {
        match label {
            'a' => Some(Self::AdmittanceOnly),
            'b' => Some(Self::AdmittanceCompensator),
            'c' => Some(Self::Hybrid),
            'd' => Some(Self::FeedForward),
            _ => None,
        }
    }

    /// Whether the variant runs the PTM position loop ((c) and (d)).
    pub fn uses_ptm(self) -> bool {
        matches!(self, Self::Hybrid | Self::FeedForward)
    }

    fn uses_compensator(self) -> bool {
        !matches!(self, Self::AdmittanceOnly)
    }
}

/// Parameters of the hybrid controller. Start from [`HybridConfig::table_ii`] and adjust fields.
///
/// ```
/// use endoctl::control::{HybridConfig, Variant};
/// let mut p = HybridConfig::<f64>::table_ii(Variant::Hybrid);
/// p.force_hz = 125; // 500 / 125 = 4: accepted
/// assert!(p.validate().is_ok());
/// p.force_hz = 300; // not a divisor of 500
/// assert!(p.validate().is_err());
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub struct HybridConfig<T: Real> {
    /// Which controller.
    pub variant: Variant,
    /// Rate at which [`Hybrid::step`] is called (the position loop), Hz. Paper: 500.
    pub tick_hz: u32,
    /// Force loop rate, Hz; must divide `tick_hz`. Paper: 100.
    pub force_hz: u32,
    /// Outer-loop admittance per axis.
    pub admittance: AdmittanceConfig<T>,
    /// Inner-loop PD per axis.
    pub pd: PdConfig<T>,
    /// Compensator gain k_f on x and y, 1/s (Table II: 2).
    pub k_f: [T; 2],
    /// Pose of the file frame {F} in the PTM base {B} (translation mm).
    pub file_in_base: Isometry3<T>,
    /// Bound on the integrated admittance offset p_adm per axis: mm on x, y, z, rad on φ, ψ, θ.
    /// z must allow the whole insertion depth. Default 5, 5, 40 mm and 0.2 rad.
    pub max_offset: [T; 6],
    /// S2 lateral force limit on the file, N: ‖(f_x, f_y)‖ above it is reported. 3.9 N.
    pub lateral_force_limit_n: T,
    /// S2 axial torque limit, N·mm (= mN·m): |τ_z| above it is reported. 12 mN·m.
    pub axial_torque_limit_nmm: T,
    /// The feed-forward estimator of (d) ([`FeedForward`](super::FeedForward)); validated
    /// whatever the variant, used by the caller that forms [`HybridInput::feedforward`].
    pub feedforward: FeedForwardConfig<T>,
}

impl<T: Real> HybridConfig<T> {
    /// Table II gains and rates (with the unit mapping of [`params`](super::params)), the file
    /// frame coinciding with {B}, and the S2 limits.
    pub fn table_ii(variant: Variant) -> Self {
        Self {
            variant,
            tick_hz: TABLE_II.position_loop_hz,
            force_hz: TABLE_II.force_loop_hz,
            admittance: AdmittanceConfig::table_ii(),
            pd: PdConfig::table_ii(),
            k_f: [lit(TABLE_II.k_f[0]), lit(TABLE_II.k_f[1])],
            file_in_base: Isometry3::identity(),
            max_offset: [5.0, 5.0, 40.0, 0.2, 0.2, 0.2].map(lit),
            lateral_force_limit_n: lit(3.9),
            axial_torque_limit_nmm: lit(12.0),
            feedforward: FeedForwardConfig::default(),
        }
    }

    /// Checks every value (F14): rates positive with an integer ratio, the blocks' parameters,
    /// finite non-negative k_f, a finite file pose, positive offsets and limits.
    pub fn validate(&self) -> Result<(), ControlError> {
        if self.tick_hz == 0 {
            return Err(ControlError::InvalidRate {
                name: "tick_hz",
                hz: 0.0,
            });
        }
        if self.force_hz == 0
            || self.force_hz > self.tick_hz
            || !self.tick_hz.is_multiple_of(self.force_hz)
        {
            return Err(ControlError::InvalidRate {
                name: "force_hz",
                hz: self.force_hz as f32,
            });
        }
        self.admittance.validate()?;
        self.pd.validate()?;
        let bad = |name, axis: usize, value: T| ControlError::InvalidParameter {
            name,
            axis: axis as u8,
            value: to_f32(value),
        };
        for (i, k) in self.k_f.iter().enumerate() {
            if !(k.is_finite() && *k >= T::zero()) {
                return Err(bad("k_f", i, *k));
            }
        }
        super::error::check_axes("max_offset", &self.max_offset, false)?;
        let pose = &self.file_in_base;
        if !(crate::num::all_finite(pose.translation.vector.iter())
            && crate::num::all_finite(pose.rotation.coords.iter()))
        {
            return Err(bad("file_in_base", 255, lit(f64::NAN)));
        }
        for (name, v) in [
            ("lateral_force_limit_n", self.lateral_force_limit_n),
            ("axial_torque_limit_nmm", self.axial_torque_limit_nmm),
        ] {
            if !(v.is_finite() && v > T::zero()) {
                return Err(bad(name, 255, v));
            }
        }
        self.feedforward.validate()
    }
}

/// The inputs of one tick.
#[derive(Clone, Copy, Debug)]
pub struct HybridInput<'a, T: Real> {
    /// Measured PTM pose p_s = ᴮT_A (mm). Needed by [`Variant::Hybrid`] and
    /// [`Variant::FeedForward`]; ignored by (a) and (b).
    pub pose: Option<&'a Isometry3<T>>,
    /// Registered pose p_d = ᴮT_A at registration (mm). Needed by (c) and (d).
    pub registered: Option<&'a Isometry3<T>>,
    /// Measured wrench ξ_s on the file, in {F} (N, N·mm), gravity/bias compensated.
    pub wrench: &'a Wrench<T>,
    /// Desired wrench ξ_d on the file, in {F} (N, N·mm). Insertion: f_z < 0.
    pub desired: &'a Wrench<T>,
    /// The file in use.
    pub file: &'a FileModel<T>,
    /// The feed-forward ṗ_ff of (d): the twist of {F} in {F} (mm/s, rad/s) that keeps the file
    /// still relative to the tooth ([`FeedForward::step`](super::FeedForward::step)). Used by
    /// [`Variant::FeedForward`] only; `None` is no feed-forward (the safe state of a missing or
    /// refused PTM sample).
    pub feedforward: Option<&'a Vector6<T>>,
}

/// S2 limit check of one tick's measured wrench.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct LimitCheck<T: Real> {
    /// ‖(f_x, f_y)‖ on the file, N.
    pub lateral_force_n: T,
    /// |τ_z| about the file axis, N·mm (= mN·m).
    pub axial_torque_nmm: T,
    /// `lateral_force_n` is above the S2 limit.
    pub lateral_exceeded: bool,
    /// `axial_torque_nmm` is above the S2 limit.
    pub torque_exceeded: bool,
}

impl<T: Real> LimitCheck<T> {
    /// Whether any S2 limit is exceeded (F7: the workflow halts).
    pub fn violated(&self) -> bool {
        self.lateral_exceeded || self.torque_exceeded
    }
}

/// The outputs of one tick.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct HybridOutput<T: Real> {
    /// Velocity command ṗ_cmd in {F}: (v_x, v_y, v_z) mm/s, (ω_x, ω_y, ω_z) rad/s.
    pub command: Vector6<T>,
    /// SE(3) pose error e in {F} (mm, rad; module docs); zero for (a) and (b).
    pub pose_error: Vector6<T>,
    /// The held outer-loop velocity ṗ_adm (admittance + compensator), mm/s and rad/s.
    pub admittance_velocity: Vector6<T>,
    /// The integrated admittance offset p_adm (mm, rad); zero for (a) and (b).
    pub offset: Vector6<T>,
    /// The file deflection estimate of the last force-loop run, if the estimator was active.
    pub deflection: Option<Deflection<T>>,
    /// Whether the force loop ran on this tick.
    pub force_loop_ran: bool,
    /// The S2 limit check of this tick's wrench.
    pub limits: LimitCheck<T>,
}

/// The hybrid controller (module docs).
#[derive(Clone, Copy, Debug)]
pub struct Hybrid<T: Real> {
    params: HybridConfig<T>,
    base_in_file: Isometry3<T>,
    admittance: Admittance<T>,
    pd: Pd<T>,
    divider: u32,
    tick: u32,
    dt: T,
    held: Vector6<T>,
    offset: Vector6<T>,
    /// Per-axis factor on p_adm each tick: 1 − λ T in (d), 1 otherwise.
    offset_keep: Vector6<T>,
    /// Per-axis share g of the target's velocity (the offset's change per tick, i.e. ṗ_adm
    /// unless the leak or the bound acts) added to the command in (d); 0 otherwise.
    offset_velocity_share: Vector6<T>,
    deflection: Option<Deflection<T>>,
}

impl<T: Real> Hybrid<T> {
    /// Validates `params` and builds the blocks at their rates.
    ///
    /// ```
    /// use endoctl::control::{Hybrid, HybridConfig, Variant};
    /// let h = Hybrid::new(HybridConfig::<f64>::table_ii(Variant::Hybrid)).unwrap();
    /// assert_eq!(h.divider(), 5);
    /// ```
    pub fn new(params: HybridConfig<T>) -> Result<Self, ControlError> {
        params.validate()?;
        let tick_hz: T = lit(f64::from(params.tick_hz));
        let force_hz: T = lit(f64::from(params.force_hz));
        let mut offset_keep = Vector6::repeat(T::one());
        let mut offset_velocity_share = Vector6::zeros();
        if params.variant == Variant::FeedForward {
            offset_velocity_share = Vector6::from(params.feedforward.admittance_feedforward);
            for (i, (k, leak)) in offset_keep
                .iter_mut()
                .zip(params.feedforward.offset_leak_per_s)
                .enumerate()
            {
                // F14: a leak beyond the tick rate would flip the offset's sign every tick.
                if leak > tick_hz {
                    return Err(ControlError::InvalidParameter {
                        name: "feedforward.offset_leak_per_s",
                        axis: i as u8,
                        value: to_f32(leak),
                    });
                }
                *k = T::one() - leak / tick_hz;
            }
        }
        // validate() refused a zero force rate; the checked division keeps the firmware free of
        // a division-by-zero panic path that the optimizer cannot see past (F15).
        let divider =
            params
                .tick_hz
                .checked_div(params.force_hz)
                .ok_or(ControlError::InvalidRate {
                    name: "force_hz",
                    hz: 0.0,
                })?;
        Ok(Self {
            offset_keep,
            offset_velocity_share,
            admittance: Admittance::new(&params.admittance, force_hz)?,
            pd: Pd::new(&params.pd, tick_hz)?,
            divider,
            tick: 0,
            dt: T::one() / tick_hz,
            base_in_file: params.file_in_base.inverse(),
            held: Vector6::zeros(),
            offset: Vector6::zeros(),
            deflection: None,
            params,
        })
    }

    /// The parameters.
    pub fn params(&self) -> &HybridConfig<T> {
        &self.params
    }

    /// Ticks per force-loop run.
    pub fn divider(&self) -> u32 {
        self.divider
    }

    /// Clears every state: filters, the held velocity, the offset, the tick phase. Call it when
    /// a new registration p_d starts a procedure (the offset is relative to p_d).
    pub fn reset(&mut self) {
        self.reset_filters();
        self.offset = Vector6::zeros();
    }

    /// Clears the dynamic state (admittance filters, the PD's derivative memory, the held
    /// velocity, the tick phase, the deflection estimate) but **keeps the offset** p_adm: the
    /// setpoint the admittance has reached (e.g. the insertion depth). Call it when the desired
    /// wrench changes between automated states, or after a Hold: resetting the offset there would
    /// move the position target back to the registered pose and pull the file out of the canal
    /// at k_p × depth.
    ///
    /// ```
    /// use endoctl::control::{Hybrid, HybridConfig, Variant};
    /// let mut h = Hybrid::<f64>::new(HybridConfig::table_ii(Variant::Hybrid)).unwrap();
    /// h.reset_filters();
    /// h.reset();
    /// ```
    pub fn reset_filters(&mut self) {
        self.admittance.reset();
        self.pd.reset();
        self.tick = 0;
        self.held = Vector6::zeros();
        self.deflection = None;
    }

    /// The integrated admittance offset p_adm, i.e. the position target relative to p_d (mm on
    /// x, y, z; rad on φ, ψ, θ); on z the desired depth.
    pub fn offset(&self) -> &Vector6<T> {
        &self.offset
    }

    /// The SE(3) pose error e in {F} (module docs) of a measured pose `p_s` against the
    /// registered `p_d` (both ᴮT_A, mm): (translation mm, rotation vector rad).
    ///
    /// ```
    /// use endoctl::control::{Hybrid, HybridConfig, Variant};
    /// use endoctl::nalgebra::Isometry3;
    /// let h = Hybrid::new(HybridConfig::<f64>::table_ii(Variant::Hybrid)).unwrap();
    /// let p_d = Isometry3::translation(-10.0, 0.0, 0.0);
    /// let p_s = Isometry3::translation(-9.5, 0.0, 0.0); // the patient moved +0.5 mm along x
    /// let e = h.pose_error(&p_s, &p_d);
    /// assert!((e[0] - 0.5).abs() < 1e-12); // {F} = {B} here: the file follows along +x
    /// ```
    pub fn pose_error(&self, p_s: &Isometry3<T>, p_d: &Isometry3<T>) -> Vector6<T> {
        error_of(&relative_pose(
            &self.base_in_file,
            p_s,
            p_d,
            &self.params.file_in_base,
        ))
    }

    /// The S2 check of a wrench on the file (N, N·mm) against the configured limits.
    pub fn check_limits(&self, wrench: &Wrench<T>) -> LimitCheck<T> {
        let lateral = wrench.lateral_force();
        let axial = wrench.torque.z.abs();
        LimitCheck {
            lateral_force_n: lateral,
            axial_torque_nmm: axial,
            lateral_exceeded: !(lateral <= self.params.lateral_force_limit_n),
            torque_exceeded: !(axial <= self.params.axial_torque_limit_nmm),
        }
    }

    /// One tick (module docs). Every input is checked first: a non-finite wrench, desired
    /// wrench or pose, or a missing pose for [`Variant::Hybrid`], returns an error, produces no
    /// command and leaves every state untouched (the caller holds or halts).
    ///
    /// ```
    /// use endoctl::control::{Hybrid, HybridInput, HybridConfig, Variant};
    /// use endoctl::deflection::FileModel;
    /// use endoctl::ft::Wrench;
    /// use endoctl::nalgebra::Isometry3;
    /// let mut h = Hybrid::new(HybridConfig::<f64>::table_ii(Variant::Hybrid)).unwrap();
    /// let (p_d, file) = (Isometry3::translation(-10.0, 0.0, 0.0), FileModel::protaper_s1());
    /// let p_s = Isometry3::translation(-9.9, 0.0, 0.0);
    /// let (w, zero) = (Wrench::zero(), Wrench::zero());
    /// let input = HybridInput { pose: Some(&p_s), registered: Some(&p_d), wrench: &w, desired: &zero, file: &file, feedforward: None };
    /// let out = h.step(&input).unwrap();
    /// assert!((out.command[0] - 0.5).abs() < 1e-9); // k_p 5/s × 0.1 mm
    /// ```
    pub fn step(&mut self, input: &HybridInput<'_, T>) -> Result<HybridOutput<T>, ControlError> {
        self.step_limited(input, |v| Some(*v))
    }

    /// [`step`](Self::step) with a limit on the insertion of the position target: `limit` maps
    /// the held outer-loop velocity ṗ_adm ({F}: mm/s, rad/s) to the velocity actually
    /// integrated into the offset p_adm this tick ((c)), or to the command itself ((a), (b),
    /// where the admittance velocity is the command); the held velocity and the filters are not
    /// changed by it, so the limit winds nothing up. The PD on the pose error e (following the
    /// patient) is not limited. `None` or a non-finite value from `limit` is an error
    /// ([`ControlError::NonFiniteInput`] `"limited velocity"`); the force loop has run by then,
    /// the offset is untouched (the caller holds or halts).
    ///
    /// ```
    /// use endoctl::control::{Hybrid, HybridInput, HybridConfig, Variant};
    /// use endoctl::deflection::FileModel;
    /// use endoctl::ft::Wrench;
    /// use endoctl::nalgebra::{Isometry3, Vector3};
    /// let mut h = Hybrid::new(HybridConfig::<f64>::table_ii(Variant::Hybrid)).unwrap();
    /// let (p_d, file) = (Isometry3::translation(-10.0, 0.0, 0.0), FileModel::protaper_s1());
    /// let w = Wrench::zero();
    /// let push = Wrench::new(Vector3::new(0.0, 0.0, -0.4), Vector3::zeros());
    /// let input = HybridInput { pose: Some(&p_d), registered: Some(&p_d), wrench: &w, desired: &push, file: &file, feedforward: None };
    /// for _ in 0..50 {
    ///     // The target may advance into the canal (+z of {F}) at 1 mm/s at most.
    ///     h.step_limited(&input, |v| Some(v.map(|x| x.min(1.0)))).unwrap();
    /// }
    /// assert!(h.offset().z > 0.0 && h.offset().z <= 50.0 * 0.002 * 1.0 + 1e-12);
    /// ```
    pub fn step_limited(
        &mut self,
        input: &HybridInput<'_, T>,
        limit: impl FnOnce(&Vector6<T>) -> Option<Vector6<T>>,
    ) -> Result<HybridOutput<T>, ControlError> {
        self.step_relative(input, None, limit)
    }

    /// [`step_limited`](Self::step_limited) given M = ᶠT_B p_s p_d⁻¹ ᴮT_F of this tick's poses
    /// (`relative`, computed by the caller with [`relative_pose`] and this block's ᴮT_F), which
    /// it then does not compute again; `None` computes it. The controller forms M for the depth
    /// and alignment anyway: computing it once saves about 200 instructions a tick on the
    /// Cortex-M4F (`docs/firmware.md`).
    pub(crate) fn step_relative(
        &mut self,
        input: &HybridInput<'_, T>,
        relative: Option<&Isometry3<T>>,
        limit: impl FnOnce(&Vector6<T>) -> Option<Vector6<T>>,
    ) -> Result<HybridOutput<T>, ControlError> {
        // 1. Validate everything before touching any state.
        let wrench = input.wrench.to_vector();
        check_finite(&wrench, "wrench")?;
        let desired = input.desired.to_vector();
        check_finite(&desired, "desired wrench")?;
        let variant = self.params.variant;
        let feedforward = match (variant, input.feedforward) {
            (Variant::FeedForward, Some(ff)) => {
                check_finite(ff, "feedforward")?;
                Some(*ff)
            }
            _ => None,
        };
        let poses = match (variant.uses_ptm(), input.pose, input.registered) {
            (true, Some(p_s), Some(p_d)) => {
                for (name, p) in [("pose", p_s), ("registered pose", p_d)] {
                    let v = Vector6::new(
                        p.translation.vector.x,
                        p.translation.vector.y,
                        p.translation.vector.z,
                        p.rotation.coords.x,
                        p.rotation.coords.y,
                        p.rotation.coords.z,
                    );
                    check_finite(&v, name)?;
                    if !p.rotation.coords.w.is_finite() {
                        return Err(ControlError::NonFiniteInput {
                            input: name,
                            index: 6,
                        });
                    }
                }
                Some((p_s, p_d))
            }
            (true, None, _) => {
                return Err(ControlError::MissingInput { input: "pose" });
            }
            (true, _, None) => {
                return Err(ControlError::MissingInput {
                    input: "registered pose",
                });
            }
            _ => None,
        };

        // 2. Outer force loop on its ticks.
        let force_loop = self.tick.is_multiple_of(self.divider);
        if force_loop {
            let mut v = self.admittance.step(&(desired - wrench))?;
            self.deflection = if variant.uses_compensator() {
                input.file.estimate(input.wrench)
            } else {
                None
            };
            if let Some(d) = &self.deflection {
                let [kx, ky] = self.params.k_f;
                v.x += kx * d.delta_mm.x;
                v.y += ky * d.delta_mm.y;
            }
            self.held = v;
        }
        // `checked_rem`: the constructor guarantees divider ≥ 1, but the compiler cannot see it,
        // and a `%` would leave a panic path in the tick (F15).
        self.tick = self
            .tick
            .wrapping_add(1)
            .checked_rem(self.divider)
            .unwrap_or(0);

        // 3. Inner loop or pass-through.
        let limited = limit(&self.held).ok_or(ControlError::NonFiniteInput {
            input: "limited velocity",
            index: 0,
        })?;
        check_finite(&limited, "limited velocity")?;
        let (command, pose_error) = match poses {
            Some((p_s, p_d)) => {
                let max = &self.params.max_offset;
                let mut offset = self.offset.component_mul(&self.offset_keep) + limited * self.dt;
                for (o, m) in offset.iter_mut().zip(max) {
                    *o = if *o > *m {
                        *m
                    } else if *o < -*m {
                        -*m
                    } else {
                        *o
                    };
                }
                // (d)'s terms beyond the PD, formed before p_adm is overwritten: the patient's
                // velocity and the share g of the target's own velocity this tick (ṗ_adm where
                // the offset is free, less where the leak pulls it back or its bound holds it: no
                // feed-forward of a velocity the target does not have; `dt` > 0 by validation).
                // `None` in (a)–(c), which pay only the branch (13–23 instructions a tick on the
                // Cortex-M4F, whose budget is measured with (c); docs/firmware.md).
                let extra = if variant == Variant::FeedForward {
                    let moved = (offset - self.offset) / self.dt;
                    let mut x = self.offset_velocity_share.component_mul(&moved);
                    if let Some(ff) = feedforward {
                        x += ff;
                    }
                    Some(x)
                } else {
                    None
                };
                self.offset = offset;
                let e = match relative {
                    Some(m) => error_of(m),
                    None => self.pose_error(p_s, p_d),
                };
                let pd = self.pd.step(&(e + offset))?;
                match extra {
                    // (d): the PD's correction plus those terms, within the PD's limits (F2: a
                    // non-finite sum is refused, never clamped).
                    Some(x) => {
                        let lim = Vector6::from(self.params.pd.limit);
                        (clamp_finite(&(pd + x), &lim, "feedforward command")?, e)
                    }
                    None => (pd, e),
                }
            }
            None => {
                let lim = &self.params.admittance.limit;
                let mut c = limited;
                for (x, l) in c.iter_mut().zip(lim) {
                    *x = if *x > *l {
                        *l
                    } else if *x < -*l {
                        -*l
                    } else {
                        *x
                    };
                }
                (c, Vector6::zeros())
            }
        };
        Ok(HybridOutput {
            command,
            pose_error,
            admittance_velocity: self.held,
            offset: self.offset,
            deflection: self.deflection,
            force_loop_ran: force_loop,
            limits: self.check_limits(input.wrench),
        })
    }
}

impl<T: Real> HybridConfig<T> {
    /// A placeholder for a controller that is not initialised yet (`Controller::uninit`): zeros,
    /// not a valid value to compute with.
    pub(crate) const fn blank() -> Self {
        Self {
            variant: Variant::Hybrid,
            tick_hz: 0,
            force_hz: 0,
            admittance: AdmittanceConfig::blank(),
            pd: PdConfig::blank(),
            k_f: [T::ZERO; 2],
            file_in_base: crate::num::identity_isometry(),
            max_offset: [T::ZERO; 6],
            lateral_force_limit_n: T::ZERO,
            axial_torque_limit_nmm: T::ZERO,
            feedforward: FeedForwardConfig::blank(),
        }
    }
}

impl<T: Real> Hybrid<T> {
    /// A placeholder for a controller that is not initialised yet (`Controller::uninit`): zeros,
    /// not a valid value to compute with.
    pub(crate) const fn blank() -> Self {
        let z = crate::num::zeros_const();
        Self {
            params: HybridConfig::blank(),
            base_in_file: crate::num::identity_isometry(),
            admittance: Admittance::blank(),
            pd: Pd::blank(),
            divider: 0,
            tick: 0,
            dt: T::ZERO,
            held: z,
            offset: z,
            offset_keep: z,
            offset_velocity_share: z,
            deflection: None,
        }
    }
}
/// M = ᶠT_B p_s p_d⁻¹ ᴮT_F (mm): the measured PTM pose against the registered one, seen from the
/// file ({F}); its translation is the hybrid's position error and the controller's depth and
/// alignment. One function, so that both compute it the same way (to the last bit).
#[inline]
pub(crate) fn relative_pose<T: Real>(
    base_in_file: &Isometry3<T>,
    p_s: &Isometry3<T>,
    p_d: &Isometry3<T>,
    file_in_base: &Isometry3<T>,
) -> Isometry3<T> {
    base_in_file * p_s * p_d.inverse() * file_in_base
}

/// The pose error e = (t, θ·axis) of M (mm, rad).
#[inline]
fn error_of<T: Real>(m: &Isometry3<T>) -> Vector6<T> {
    let t = m.translation.vector;
    let w = crate::fastmath::scaled_axis(&m.rotation);
    Vector6::new(t.x, t.y, t.z, w.x, w.y, w.z)
}
