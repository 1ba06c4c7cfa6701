//! Simulated sensors (std only): the PTM string potentiometers and the F/T sensor.
//!
//! # PTM strings ([`PtmSensor`])
//! Reading = quantize(low-pass(clamp(true length + bias + noise, end stops))). The end stops are
//! mechanical: the nominal length ± 19 mm (the strings are mid-stroke at the registered pose).
//! The bias is fixed per string (uniform in ±`bias_mm`, seeded; `data/ptm_geometry.toml` gives a
//! typical measuring error of 0.2 mm, the default ±0.1 mm stays within it). The noise is white
//! Gaussian with standard deviation `noise_mm`, default 3.3 µm (the pots' 10 µm repeatability
//! taken as a ±3σ band; see the module docs of [`surgery`](super::surgery) on the F8 speed
//! estimate). The quantization is a 20-bit converter over the
//! 38 mm stroke (0.036 µm). An optional low-pass (two first-order stages at `filter_hz`, default
//! off) models an anti-aliasing filter; it makes F8 worse, not better, because the lagging
//! strings and the unfiltered joints disagree while the robot accelerates. A slack string
//! ([`Slack`]) retracts to its lower end stop at 2 m/s from the given time (its spring pulls it
//! home).
//!
//! A built unit ([`PtmSensorConfig::unit`], default `None`): the sensor draws a
//! [`PtmUnit`] (true holes, zeros, gains, bow, stretch; [`ptm_unit`](super::ptm_unit)) from the
//! same [`Noise`] right after the biases, and [`PtmSensor::read_pose`] reads its raw model in
//! place of `true length + bias + noise` (the unit carries its own noise; `bias_mm` and
//! `noise_mm` are then not used); the end stops, slack, filter and quantization follow as
//! without it. With `None` nothing changes: the same draws, the same readings.
//!
//! # F/T ([`FtSensor`])
//! Reading in {S} = the handpiece's gravity and the sensor offsets
//! ([`GravityModel::predict`]) + the contact wrench moved from {F} to {S} + Gaussian noise,
//! rounded to the ATI Mini40's resolution (0.01 N, 0.125 N·mm). Every reading increments a
//! sample counter; a channel beyond the Mini40 SI-20-1 range (±20 N lateral, ±60 N axial,
//! ±1000 N·mm) sets the saturation flag.

use nalgebra::{Isometry3, UnitQuaternion, Vector3};

use super::GRAVITY_BASE;
use super::ptm_unit::{PtmUnit, PtmUnitErrors};
use crate::ft::{GravityModel, Wrench};
use crate::host::rng::Noise;
use crate::ptm::{Geometry, STRINGS};

/// PTM sensor settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PtmSensorConfig {
    /// Half-width of the uniform per-string bias, mm. Default 0.1 mm.
    pub bias_mm: f64,
    /// Standard deviation of the white noise, mm. Default 0.0033 mm.
    pub noise_mm: f64,
    /// Corner frequency of each of the two anti-aliasing low-pass stages, Hz (0: no filter).
    /// Default 0 (off).
    pub filter_hz: f64,
    /// Quantization step, mm. Default 38 mm / 2²⁰.
    pub quantum_mm: f64,
    /// Half stroke around the nominal length (end stops), mm. Default 19 mm.
    pub half_stroke_mm: f64,
    /// A built unit with these error magnitudes instead of the exact geometry plus a bias
    /// (module docs). Default `None` (today's sensor, byte for byte).
    pub unit: Option<PtmUnitErrors>,
}

impl Default for PtmSensorConfig {
    fn default() -> Self {
        Self {
            bias_mm: 0.1,
            noise_mm: 0.0033,
            filter_hz: 0.0,
            quantum_mm: 38.0 / 1_048_576.0,
            half_stroke_mm: 19.0,
            unit: None,
        }
    }
}

/// A string that comes loose at a given time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Slack {
    /// Which string (0 = s1).
    pub string: usize,
    /// When it comes loose, s.
    pub at_s: f64,
}

/// The six string potentiometers.
#[derive(Clone, Debug)]
pub struct PtmSensor {
    config: PtmSensorConfig,
    geometry: Geometry<f64>,
    unit: Option<PtmUnit>,
    bias: [f64; STRINGS],
    mid: [f64; STRINGS],
    slack: Option<Slack>,
    /// Two low-pass stages per string (None before the first reading).
    stages: Option<[[f64; 2]; STRINGS]>,
    last_t_s: f64,
}

impl PtmSensor {
    /// Sensors mounted for `geometry`, mid-stroke at its nominal pose, biases drawn from `noise`
    /// (then the built unit, if [`PtmSensorConfig::unit`] asks for one, serial 0).
    ///
    /// ```
    /// use endoctl::ptm::Geometry;
    /// use endoctl::host::{rng::Noise, sim::sensors::{PtmSensor, PtmSensorConfig}};
    /// let g = Geometry::<f64>::posterior();
    /// let mut n = Noise::new(3);
    /// let mut s = PtmSensor::new(PtmSensorConfig::default(), &g, None, &mut n);
    /// let l = g.string_lengths(&g.nominal_pose());
    /// let r = s.read(&l, 0.0, &mut n);
    /// assert!(r.iter().zip(&l).all(|(a, b)| (a - b).abs() < 0.12));
    /// ```
    pub fn new(
        config: PtmSensorConfig,
        geometry: &Geometry<f64>,
        slack: Option<Slack>,
        noise: &mut Noise,
    ) -> Self {
        let mut bias = [0.0; STRINGS];
        for b in bias.iter_mut() {
            *b = noise.uniform(-config.bias_mm, config.bias_mm);
        }
        let unit = config
            .unit
            .map(|errors| PtmUnit::draw(geometry, &errors, 0, noise));
        Self {
            config,
            geometry: *geometry,
            unit,
            bias,
            mid: geometry.string_lengths(&geometry.nominal_pose()),
            slack,
            stages: None,
            last_t_s: 0.0,
        }
    }

    /// The built unit the strings belong to, if [`PtmSensorConfig::unit`] asked for one.
    pub fn unit(&self) -> Option<&PtmUnit> {
        self.unit.as_ref()
    }

    /// The readings at the true pose `anchor_in_ptm` (ᴮT_A, mm) at time `t_s`: the built
    /// unit's raw readings if there is one, else the mounted geometry's lengths with the bias
    /// and noise ([`read`](Self::read)); then end stops, slack, filter and quantization.
    ///
    /// ```
    /// use endoctl::ptm::Geometry;
    /// use endoctl::host::{rng::Noise, sim::{ptm_unit::PtmUnitErrors, sensors::{PtmSensor, PtmSensorConfig}}};
    /// let g = Geometry::<f64>::posterior();
    /// let mut n = Noise::new(3);
    /// let mut c = PtmSensorConfig::default();
    /// c.unit = Some(PtmUnitErrors::default());
    /// let mut s = PtmSensor::new(c, &g, None, &mut n);
    /// let r = s.read_pose(&g.nominal_pose(), 0.0, &mut n);
    /// let l = g.string_lengths(&g.nominal_pose());
    /// assert!(r.iter().zip(&l).all(|(a, b)| (a - b).abs() < 2.0));
    /// assert!(s.unit().is_some());
    /// ```
    pub fn read_pose(
        &mut self,
        anchor_in_ptm: &Isometry3<f64>,
        t_s: f64,
        noise: &mut Noise,
    ) -> [f64; STRINGS] {
        match self.unit {
            Some(unit) => {
                let raw = unit.read(anchor_in_ptm, noise);
                self.condition(&raw, t_s, noise, false)
            }
            None => {
                let lengths = self.geometry.string_lengths(anchor_in_ptm);
                self.condition(&lengths, t_s, noise, true)
            }
        }
    }

    /// The readings for the true lengths `lengths` (mm) at time `t_s`, with the bias and noise of
    /// [`PtmSensorConfig`]. A built unit ([`PtmSensorConfig::unit`]) needs the pose, not the
    /// lengths: it is read by [`read_pose`](Self::read_pose) only, never here.
    pub fn read(
        &mut self,
        lengths: &[f64; STRINGS],
        t_s: f64,
        noise: &mut Noise,
    ) -> [f64; STRINGS] {
        self.condition(lengths, t_s, noise, true)
    }

    /// End stops, slack, filter and quantization of `input` (mm); with `bias_and_noise` the
    /// bias and the white noise of the config are added first.
    fn condition(
        &mut self,
        input: &[f64; STRINGS],
        t_s: f64,
        noise: &mut Noise,
        bias_and_noise: bool,
    ) -> [f64; STRINGS] {
        let c = self.config;
        let dt = (t_s - self.last_t_s).max(0.0);
        self.last_t_s = t_s;
        let alpha = if c.filter_hz > 0.0 {
            1.0 - (-core::f64::consts::TAU * c.filter_hz * dt).exp()
        } else {
            1.0
        };
        let first = self.stages.is_none();
        let stages = self.stages.get_or_insert([[0.0; 2]; STRINGS]);
        let mut out = [0.0; STRINGS];
        for (i, ((((o, l), b), m), st)) in out
            .iter_mut()
            .zip(input)
            .zip(&self.bias)
            .zip(&self.mid)
            .zip(stages.iter_mut())
            .enumerate()
        {
            let (lo, hi) = (m - c.half_stroke_mm, m + c.half_stroke_mm);
            let mut x = if bias_and_noise {
                l + b + c.noise_mm * noise.normal()
            } else {
                *l
            };
            if let Some(s) = self.slack
                && s.string == i
                && t_s >= s.at_s
            {
                x -= 2000.0 * (t_s - s.at_s);
            }
            x = x.clamp(lo, hi);
            let [s1, s2] = st;
            if first {
                *s1 = x;
                *s2 = x;
            } else {
                *s1 += alpha * (x - *s1);
                *s2 += alpha * (*s1 - *s2);
            }
            x = *s2;
            *o = if c.quantum_mm > 0.0 {
                (x / c.quantum_mm).round() * c.quantum_mm
            } else {
                x
            };
        }
        out
    }
}

/// F/T sensor settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FtSensorConfig {
    /// Force noise (standard deviation per axis), N. Default 0.004 N.
    pub force_noise_n: f64,
    /// Torque noise (standard deviation per axis), N·mm. Default 0.05 N·mm.
    pub torque_noise_nmm: f64,
    /// Force resolution, N. Default 0.01 N (Mini40).
    pub force_resolution_n: f64,
    /// Torque resolution, N·mm. Default 0.125 N·mm (Mini40).
    pub torque_resolution_nmm: f64,
}

impl Default for FtSensorConfig {
    fn default() -> Self {
        Self {
            force_noise_n: 0.004,
            torque_noise_nmm: 0.05,
            force_resolution_n: 0.01,
            torque_resolution_nmm: 0.125,
        }
    }
}

/// The F/T sensor between the flange and the handpiece.
#[derive(Clone, Debug)]
pub struct FtSensor {
    config: FtSensorConfig,
    load: GravityModel<f64>,
    counter: u32,
    saturated: bool,
}

impl FtSensor {
    /// A sensor carrying `load` (the true handpiece gravity and offsets).
    ///
    /// ```
    /// use endoctl::ft::Wrench;
    /// use endoctl::nalgebra::UnitQuaternion;
    /// use endoctl::host::{rng::Noise, sim::{handpiece_load, sensors::{FtSensor, FtSensorConfig}}};
    /// let mut s = FtSensor::new(FtSensorConfig::default(), handpiece_load().unwrap());
    /// let w = s.read(&Wrench::zero(), &UnitQuaternion::identity(), &mut Noise::new(1));
    /// assert!((w.force.z + 0.22 * 9.80665 - 0.30).abs() < 0.03); // gravity along −z of {S}
    /// assert_eq!(s.counter(), 1);
    /// ```
    pub fn new(config: FtSensorConfig, load: GravityModel<f64>) -> Self {
        Self {
            config,
            load,
            counter: 0,
            saturated: false,
        }
    }

    /// One reading in {S} (N, N·mm) for the wrench `on_file_s` applied to the tool, expressed in
    /// {S} about its origin, with the sensor at orientation `sensor_in_base` (v_G = R v_S).
    pub fn read(
        &mut self,
        on_tool_s: &Wrench<f64>,
        sensor_in_base: &UnitQuaternion<f64>,
        noise: &mut Noise,
    ) -> Wrench<f64> {
        let c = self.config;
        let g_s = sensor_in_base.inverse_transform_vector(&Vector3::from(GRAVITY_BASE));
        let load = self.load.predict(&g_s);
        let q = |x: f64, r: f64| if r > 0.0 { (x / r).round() * r } else { x };
        let f = (load.force + on_tool_s.force)
            .map(|x| q(x + c.force_noise_n * noise.normal(), c.force_resolution_n));
        let t = (load.torque + on_tool_s.torque).map(|x| {
            q(
                x + c.torque_noise_nmm * noise.normal(),
                c.torque_resolution_nmm,
            )
        });
        self.counter = self.counter.wrapping_add(1);
        self.saturated =
            f.x.abs() > 20.0 || f.y.abs() > 20.0 || f.z.abs() > 60.0 || t.amax() > 1000.0;
        Wrench::new(f, t)
    }

    /// Number of readings so far (wraps).
    pub fn counter(&self) -> u32 {
        self.counter
    }

    /// Whether the last reading had a channel beyond the sensor's range.
    pub fn saturated(&self) -> bool {
        self.saturated
    }
}
