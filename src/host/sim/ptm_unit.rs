//! One built PTM (std only): the six string potentiometers and the printed anchor and base as a
//! real unit has them, drawn per unit from a seeded [`Noise`].
//!
//! The nominal PTM ([`Geometry::posterior`], Table I) is what the drawings say. A built unit
//! differs from it: its string exit holes and anchor holes are where the printer and the
//! assembly put them, and each potentiometer has its own zero, gain and linearity. The tracker
//! still solves with the nominal geometry (or with a calibrated one): this module is the truth
//! against which a calibration is tested and the reason the bench figures of Table III are not
//! zero (see `docs/ptm-accuracy.md` and [`ptm_accuracy`](super::ptm_accuracy)).
//!
//! # The reading model (the contract with the calibration solver)
//! For string i at the pose ᴮT_A = (ᴮR_A, ᴮt_A):
//!
//! ```text
//! raw_i = o_i + g_i · l_i + c_i · (l_i − m_i)² + u_i(l_i) + σ · n,
//! l_i   = ‖ᴮR_A a_i^true + ᴮt_A − b_i^true‖
//! ```
//!
//! - a_i^true (mm in {A}) and b_i^true (mm in {B}): the nominal points plus an independent
//!   Gaussian error per coordinate ([`PtmUnitErrors::anchor_sigma_mm`],
//!   [`PtmUnitErrors::base_sigma_mm`]).
//! - m_i (mm): the NOMINAL geometry's string length at the nominal pose
//!   (`nominal.string_lengths(&nominal.nominal_pose())`), where the strings are mid-stroke.
//! - o_i (mm): the potentiometer's zero, Gaussian ([`PtmUnitErrors::offset_sigma_mm`]).
//! - g_i (1): 1 + the gain error (Gaussian, [`PtmUnitErrors::gain_sigma`]) − the string's
//!   elastic strain under its spring tension (uniform in
//!   [`PtmUnitErrors::stretch_min`]‥[`PtmUnitErrors::stretch_max`]). A stretched string lies
//!   between its exit and its anchor with the drum having paid out only l/(1 + ε) of it, so the
//!   potentiometer reads l (1 − ε) to first order: the stretch is a length-proportional term
//!   and acts as a gain below 1.
//! - c_i (1/mm): the potentiometer's nonlinearity as a bow about mid-stroke, Gaussian
//!   ([`PtmUnitErrors::quadratic_sigma_per_mm`]).
//! - u_i (mm), NOT in the calibration model: a smooth once-per-drum-revolution term
//!   A sin(2π (l − m_i) / P + φ_i) (drum eccentricity; amplitude A =
//!   [`PtmUnitErrors::cyclic_mm`], period P = [`PtmUnitErrors::cyclic_period_mm`], phase φ_i
//!   uniform). A calibration with the model above leaves it as its floor.
//! - σ n: white Gaussian noise, σ = [`PtmUnitErrors::noise_mm`], drawn anew at every
//!   [`PtmUnit::read`] (the only draws of a read: six normals, s1 first).
//!
//! [`PtmUnit::read`] returns these raw readings; the end stops (the nominal length ± 19 mm),
//! the anti-aliasing filter and the 20-bit quantisation are the sensor's
//! ([`PtmSensor`](super::sensors::PtmSensor) applies them after the read, and so does the
//! bench of [`ptm_accuracy`](super::ptm_accuracy)).
//!
//! # The magnitudes ([`PtmUnitErrors::default`]) and where they come from
//! | error | default | source |
//! |---|---|---|
//! | anchor holes, per coordinate | σ 0.1 mm | assumed: an SLA-printed bite block (hole positions ±0.05–0.1 mm) plus where in the hole the string bears |
//! | string exits, per coordinate | σ 0.2 mm | assumed: the printed base, each potentiometer's seat in it and its exit eyelet (three parts in the chain) |
//! | zero o_i | σ 0.05 mm | assumed: each string's zero set at assembly against a length gauge (caliper class, ±0.05 mm) |
//! | gain error | σ 0.1 % | assumed: the potentiometer's gain tolerance left after the board's ratiometric reading |
//! | stretch ε | 0.01 %‥0.05 % | assumed: a coated steel or aramid string under 1–3 N of spring tension (ε = F / (E A)) |
//! | bow c_i | σ 4·10⁻⁴ /mm | `data/ptm_geometry.toml`'s typical error up to 0.2 mm read as the linearity over the stroke (0.5 % of 38 mm): 0.14 mm at the end stops at 1σ, ±0.1 mm off the best straight line |
//! | cyclic u_i | 3 µm, period 25 mm | assumed: drum eccentricity, below the 10 µm repeatability |
//! | noise | σ 3.3 µm | `data/ptm_geometry.toml`: 10 µm repeatability taken as ±3σ (as [`PtmSensorConfig`](super::sensors::PtmSensorConfig)) |
//!
//! These defaults are chosen so that the bench test of [`ptm_accuracy`](super::ptm_accuracy)
//! gives figures of the order of Table III; `docs/ptm-accuracy.md` gives the figures.
//!
//! # Random draws of [`PtmUnit::draw`]
//! In this order: the anchors (s1 … s6, x y z each), the bases (likewise), then per string
//! s1 … s6 the zero, the gain error, the stretch, the bow and the cyclic phase. Every draw is
//! made whatever the magnitudes (a magnitude of 0 scales its draw to 0), so that two error
//! settings drawn from one seed differ only in scale.

use nalgebra::{Isometry3, Vector3};

use crate::host::rng::Noise;
use crate::ptm::{Geometry, STRINGS};

/// The magnitudes of a built unit's errors (module docs; units on every field).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PtmUnitErrors {
    /// Standard deviation of each coordinate of each anchor point a_i (in {A}), mm.
    pub anchor_sigma_mm: f64,
    /// Standard deviation of each coordinate of each base point b_i (in {B}), mm.
    pub base_sigma_mm: f64,
    /// Standard deviation of the zero o_i, mm.
    pub offset_sigma_mm: f64,
    /// Standard deviation of the gain error (dimensionless: 0.001 is 0.1 %).
    pub gain_sigma: f64,
    /// Smallest elastic strain of a string under its spring tension (dimensionless).
    pub stretch_min: f64,
    /// Largest elastic strain of a string under its spring tension (dimensionless).
    pub stretch_max: f64,
    /// Standard deviation of the bow coefficient c_i, 1/mm.
    pub quadratic_sigma_per_mm: f64,
    /// Amplitude of the unmodelled once-per-revolution term, mm.
    pub cyclic_mm: f64,
    /// Period of that term in string length (the drum's circumference), mm. Must be > 0.
    pub cyclic_period_mm: f64,
    /// Standard deviation of the white noise of each reading, mm.
    pub noise_mm: f64,
}

impl Default for PtmUnitErrors {
    /// The realistic bench unit of the module docs' table.
    ///
    /// ```
    /// use endoctl::host::sim::ptm_unit::PtmUnitErrors;
    /// let e = PtmUnitErrors::default();
    /// assert_eq!(e.offset_sigma_mm, 0.05);
    /// assert!(e.stretch_min <= e.stretch_max);
    /// ```
    fn default() -> Self {
        Self {
            anchor_sigma_mm: 0.1,
            base_sigma_mm: 0.2,
            offset_sigma_mm: 0.05,
            gain_sigma: 0.001,
            stretch_min: 1e-4,
            stretch_max: 5e-4,
            quadratic_sigma_per_mm: 4e-4,
            cyclic_mm: 0.003,
            cyclic_period_mm: 25.0,
            noise_mm: 0.0033,
        }
    }
}

impl PtmUnitErrors {
    /// An exact unit: every error 0, noise 0 (the readings are the exact lengths).
    ///
    /// ```
    /// use endoctl::host::sim::ptm_unit::PtmUnitErrors;
    /// let e = PtmUnitErrors::none();
    /// assert_eq!(e.anchor_sigma_mm, 0.0);
    /// assert_eq!(e.noise_mm, 0.0);
    /// ```
    pub fn none() -> Self {
        Self {
            anchor_sigma_mm: 0.0,
            base_sigma_mm: 0.0,
            offset_sigma_mm: 0.0,
            gain_sigma: 0.0,
            stretch_min: 0.0,
            stretch_max: 0.0,
            quadratic_sigma_per_mm: 0.0,
            cyclic_mm: 0.0,
            cyclic_period_mm: 25.0,
            noise_mm: 0.0,
        }
    }

    /// The same magnitudes with the white noise set to `noise_mm` (mm).
    ///
    /// ```
    /// use endoctl::host::sim::ptm_unit::PtmUnitErrors;
    /// assert_eq!(PtmUnitErrors::none().with_noise(0.0033).noise_mm, 0.0033);
    /// ```
    pub fn with_noise(self, noise_mm: f64) -> Self {
        Self { noise_mm, ..self }
    }
}

/// One built PTM: its true geometry and its six potentiometers (module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PtmUnit {
    serial: u32,
    geometry: Geometry<f64>,
    offset_mm: [f64; STRINGS],
    gain: [f64; STRINGS],
    quadratic_per_mm: [f64; STRINGS],
    reference_mm: [f64; STRINGS],
    cyclic_phase_rad: [f64; STRINGS],
    cyclic_mm: f64,
    cyclic_period_mm: f64,
    noise_mm: f64,
}

impl PtmUnit {
    /// Draws unit `serial` (a label) of the design `nominal` with the magnitudes `errors`, from
    /// `noise` in the order of the module docs. If the drawn points were refused by
    /// [`Geometry::new`] (two holes within 0.1 mm, or collinear: not for errors below several
    /// millimetres, the Table I points being ≥ 10 mm apart) the unit keeps the nominal points.
    ///
    /// ```
    /// use endoctl::host::{rng::Noise, sim::ptm_unit::{PtmUnit, PtmUnitErrors}};
    /// use endoctl::ptm::Geometry;
    /// let g = Geometry::<f64>::posterior();
    /// let a = PtmUnit::draw(&g, &PtmUnitErrors::default(), 7, &mut Noise::new(1));
    /// let b = PtmUnit::draw(&g, &PtmUnitErrors::default(), 7, &mut Noise::new(1));
    /// assert_eq!(a, b);
    /// assert_eq!(a.serial(), 7);
    /// assert!(a.true_geometry() != g);
    /// ```
    pub fn draw(
        nominal: &Geometry<f64>,
        errors: &PtmUnitErrors,
        serial: u32,
        noise: &mut Noise,
    ) -> PtmUnit {
        let mut jitter = |points: &[Vector3<f64>; STRINGS], sigma: f64| {
            points.map(|p| {
                let dx = noise.normal();
                let dy = noise.normal();
                let dz = noise.normal();
                p + sigma * Vector3::new(dx, dy, dz)
            })
        };
        let anchors = jitter(nominal.anchors(), errors.anchor_sigma_mm);
        let bases = jitter(nominal.bases(), errors.base_sigma_mm);
        let geometry = Geometry::new(anchors, bases).unwrap_or(*nominal);
        let mut offset_mm = [0.0; STRINGS];
        let mut gain = [1.0; STRINGS];
        let mut quadratic_per_mm = [0.0; STRINGS];
        let mut cyclic_phase_rad = [0.0; STRINGS];
        for (((o, g), c), phi) in offset_mm
            .iter_mut()
            .zip(gain.iter_mut())
            .zip(quadratic_per_mm.iter_mut())
            .zip(cyclic_phase_rad.iter_mut())
        {
            *o = errors.offset_sigma_mm * noise.normal();
            let gain_error = errors.gain_sigma * noise.normal();
            let stretch = noise.uniform(errors.stretch_min, errors.stretch_max);
            *g = 1.0 + gain_error - stretch;
            *c = errors.quadratic_sigma_per_mm * noise.normal();
            *phi = noise.uniform(0.0, core::f64::consts::TAU);
        }
        PtmUnit {
            serial,
            geometry,
            offset_mm,
            gain,
            quadratic_per_mm,
            reference_mm: nominal.string_lengths(&nominal.nominal_pose()),
            cyclic_phase_rad,
            cyclic_mm: errors.cyclic_mm,
            cyclic_period_mm: errors.cyclic_period_mm,
            noise_mm: errors.noise_mm,
        }
    }

    /// The unit's label.
    pub fn serial(&self) -> u32 {
        self.serial
    }

    /// Where this unit's holes really are: a_i^true (mm in {A}) and b_i^true (mm in {B}).
    pub fn true_geometry(&self) -> Geometry<f64> {
        self.geometry
    }

    /// The zeros o_i, mm.
    pub fn offset_mm(&self) -> [f64; STRINGS] {
        self.offset_mm
    }

    /// The gains g_i (gain error and stretch combined), dimensionless.
    pub fn gain(&self) -> [f64; STRINGS] {
        self.gain
    }

    /// The bow coefficients c_i, 1/mm.
    pub fn quadratic_per_mm(&self) -> [f64; STRINGS] {
        self.quadratic_per_mm
    }

    /// The bow's centres m_i: the nominal geometry's lengths at its nominal pose, mm.
    pub fn reference_mm(&self) -> [f64; STRINGS] {
        self.reference_mm
    }

    /// The true string lengths l_i at `b_t_a` (ᴮT_A, mm), without any sensor error.
    pub fn true_lengths(&self, b_t_a: &Isometry3<f64>) -> [f64; STRINGS] {
        self.geometry.string_lengths(b_t_a)
    }

    /// The reading of true lengths `lengths` (mm) without noise: the model's deterministic part
    /// o + g l + c (l − m)² + u(l), mm.
    pub fn reading_of(&self, lengths: &[f64; STRINGS]) -> [f64; STRINGS] {
        let mut out = [0.0; STRINGS];
        for (i, (r, l)) in out.iter_mut().zip(lengths).enumerate() {
            let o = self.offset_mm.get(i).copied().unwrap_or(0.0);
            let g = self.gain.get(i).copied().unwrap_or(1.0);
            let c = self.quadratic_per_mm.get(i).copied().unwrap_or(0.0);
            let m = self.reference_mm.get(i).copied().unwrap_or(*l);
            let phi = self.cyclic_phase_rad.get(i).copied().unwrap_or(0.0);
            let d = l - m;
            let u = if self.cyclic_mm != 0.0 && self.cyclic_period_mm > 0.0 {
                self.cyclic_mm * (core::f64::consts::TAU * d / self.cyclic_period_mm + phi).sin()
            } else {
                0.0
            };
            *r = o + g * l + c * d * d + u;
        }
        out
    }

    /// The six raw readings at `b_t_a` (ᴮT_A, mm), mm: the model of the module docs with fresh
    /// noise (six normals from `noise`, s1 first), before the sensor's end stops, filter and
    /// quantisation.
    ///
    /// ```
    /// use endoctl::host::{rng::Noise, sim::ptm_unit::{PtmUnit, PtmUnitErrors}};
    /// use endoctl::ptm::Geometry;
    /// let g = Geometry::<f64>::posterior();
    /// let mut n = Noise::new(2);
    /// let exact = PtmUnit::draw(&g, &PtmUnitErrors::none(), 1, &mut n);
    /// let pose = g.nominal_pose();
    /// let r = exact.read(&pose, &mut n);
    /// assert!(r.iter().zip(g.string_lengths(&pose)).all(|(a, b)| (a - b).abs() < 1e-12));
    /// let built = PtmUnit::draw(&g, &PtmUnitErrors::default(), 2, &mut n);
    /// let r = built.read(&pose, &mut n);
    /// assert!(r.iter().zip(g.string_lengths(&pose)).all(|(a, b)| (a - b).abs() < 2.0));
    /// ```
    pub fn read(&self, b_t_a: &Isometry3<f64>, noise: &mut Noise) -> [f64; STRINGS] {
        let mut out = self.reading_of(&self.true_lengths(b_t_a));
        for r in out.iter_mut() {
            *r += self.noise_mm * noise.normal();
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion};

    fn nominal() -> Geometry<f64> {
        Geometry::posterior()
    }

    #[test]
    fn draws_are_deterministic_per_seed_and_differ_between_seeds() {
        let g = nominal();
        let e = PtmUnitErrors::default();
        let a = PtmUnit::draw(&g, &e, 1, &mut Noise::new(11));
        let b = PtmUnit::draw(&g, &e, 1, &mut Noise::new(11));
        let c = PtmUnit::draw(&g, &e, 1, &mut Noise::new(12));
        assert_eq!(a, b);
        assert_ne!(a, c);
        let pose = g.nominal_pose();
        let (mut n1, mut n2) = (Noise::new(3), Noise::new(3));
        assert_eq!(a.read(&pose, &mut n1), b.read(&pose, &mut n2));
    }

    #[test]
    fn an_exact_unit_reads_the_exact_lengths_within_noise() {
        let g = nominal();
        let mut n = Noise::new(4);
        let e = PtmUnitErrors::none().with_noise(0.0033);
        let u = PtmUnit::draw(&g, &e, 0, &mut n);
        assert_eq!(u.true_geometry(), g);
        assert_eq!(u.gain(), [1.0; STRINGS]);
        let pose = Isometry3::from_parts(
            Translation3::new(-4.0, 3.0, -2.0),
            UnitQuaternion::from_euler_angles(0.05, -0.03, 0.02),
        );
        let l = g.string_lengths(&pose);
        for _ in 0..100 {
            let r = u.read(&pose, &mut n);
            for (a, b) in r.iter().zip(&l) {
                assert!((a - b).abs() < 5.0 * 0.0033, "{a} {b}");
            }
        }
    }

    #[test]
    fn the_drawn_magnitudes_follow_the_config() {
        let g = nominal();
        let e = PtmUnitErrors::default();
        let mut n = Noise::new(5);
        let units: Vec<PtmUnit> = (0..400).map(|k| PtmUnit::draw(&g, &e, k, &mut n)).collect();
        let rms = |xs: &[f64]| (xs.iter().map(|x| x * x).sum::<f64>() / xs.len() as f64).sqrt();
        let mut da = Vec::new();
        let mut db = Vec::new();
        let mut o = Vec::new();
        let mut ge = Vec::new();
        let mut c = Vec::new();
        for u in &units {
            let t = u.true_geometry();
            for (x, y) in t.anchors().iter().zip(g.anchors()) {
                da.extend((x - y).iter().copied());
            }
            for (x, y) in t.bases().iter().zip(g.bases()) {
                db.extend((x - y).iter().copied());
            }
            o.extend(u.offset_mm());
            // Gain error plus the mean stretch (the stretch is uniform in [1e-4, 5e-4]).
            ge.extend(u.gain().iter().map(|x| x - 1.0 + 3e-4));
            c.extend(u.quadratic_per_mm());
            assert!(u.gain().iter().all(|x| (x - 1.0).abs() < 0.05));
            assert_eq!(u.reference_mm(), g.string_lengths(&g.nominal_pose()));
        }
        // 2400 (or 7200) draws: the sample σ is within a few % of the config.
        let close = |s: f64, want: f64| (s / want - 1.0).abs() < 0.06;
        assert!(close(rms(&da), e.anchor_sigma_mm), "{}", rms(&da));
        assert!(close(rms(&db), e.base_sigma_mm), "{}", rms(&db));
        assert!(close(rms(&o), e.offset_sigma_mm), "{}", rms(&o));
        assert!(close(rms(&ge), e.gain_sigma), "{}", rms(&ge));
        assert!(close(rms(&c), e.quadratic_sigma_per_mm), "{}", rms(&c));
        let mean_o = o.iter().sum::<f64>() / o.len() as f64;
        assert!(mean_o.abs() < 0.02, "{mean_o}");
    }

    #[test]
    fn no_reading_is_nan_anywhere_inside_the_stroke() {
        let g = nominal();
        let mut n = Noise::new(6);
        let u = PtmUnit::draw(&g, &PtmUnitErrors::default(), 3, &mut n);
        let m = u.reference_mm();
        let mut inside = 0;
        for k in 0..2000 {
            let pose = Isometry3::from_parts(
                Translation3::new(
                    -10.0 + n.uniform(-14.0, 14.0),
                    n.uniform(-8.0, 8.0),
                    n.uniform(-8.0, 8.0),
                ),
                UnitQuaternion::from_euler_angles(
                    n.uniform(-0.17, 0.17),
                    n.uniform(-0.17, 0.17),
                    n.uniform(-0.17, 0.17),
                ),
            );
            let l = g.string_lengths(&pose);
            if l.iter().zip(&m).any(|(a, b)| (a - b).abs() >= 19.0) {
                continue;
            }
            inside += 1;
            let r = u.read(&pose, &mut n);
            assert!(r.iter().all(|x| x.is_finite()), "{k}: {r:?}");
            // Within the model's reach of the nominal lengths: holes, zero, gain, bow.
            assert!(r.iter().zip(&l).all(|(a, b)| (a - b).abs() < 3.0), "{r:?}");
        }
        assert!(inside > 500, "{inside}");
    }

    #[test]
    fn the_reading_is_the_stated_polynomial_plus_the_cyclic_term() {
        let g = nominal();
        let e = PtmUnitErrors::default().with_noise(0.0);
        let u = PtmUnit::draw(&g, &e, 9, &mut Noise::new(7));
        let pose = Isometry3::translation(-6.0, 2.0, 1.0);
        let l = u.true_geometry().string_lengths(&pose);
        let r = u.read(&pose, &mut Noise::new(8));
        for i in 0..STRINGS {
            let (o, gi, c, m) = (
                u.offset_mm()[i],
                u.gain()[i],
                u.quadratic_per_mm()[i],
                u.reference_mm()[i],
            );
            let model = o + gi * l[i] + c * (l[i] - m).powi(2);
            // The unmodelled part is the 3 µm cyclic term only.
            assert!((r[i] - model).abs() <= e.cyclic_mm + 1e-12, "{i}");
        }
    }
}
