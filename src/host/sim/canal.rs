//! Simulated root canal and NiTi file (std only): a tapered, curved canal, quasi-static contact
//! and dentin removal.
//!
//! # Geometry (canal frame {P}: origin at the orifice, +z into the tooth)
//! - The canal is a surface of revolution of radius R(s) about a centreline that is straight down
//!   to `curve_start_mm` and then bends in the x–z plane of {P} with radius `curve_radius_mm`:
//!   c(s) = (ρ − √(ρ² − (s − s_c)²), 0, s). R(s) is stored on a 0.2 mm grid: a funnel from the
//!   orifice diameter down to the canal proper over `funnel_depth_mm`, then an ISO taper
//!   D(s) = D_apex + taper · (L − s), closed (R = 0) beyond the length L.
//! - A file ([`FileSpec`]) is a body of revolution along z of {F} whose diameter at distance u
//!   from the tip is D_tip + a u + b u² (capped), the shape of the ProTaper files' variable
//!   tapers; its tip is [`FILE_TIP_MM`] from the origin of {F}.
//!
//! # Contact (solved every tick from the true pose ᴾT_F, no dynamics)
//! - **Axial (wedge).** Where the file is wider than the canal, the interference
//!   i(s) = r_file(s) − R(s) > 0 loads the wall with p(s) = k_w i(s) (N per mm of canal). The
//!   axial reaction is f = β ∫ p ds (wedge angle plus friction), along −z of the file. The chuck
//!   and the file are axially compliant (c_ax, mm/N), so the file tip sits c_ax f behind where
//!   the rigid robot would put it: f = f_w(d_robot − c_ax f) is solved by safeguarded Newton.
//! - **Torque.** While the file spins, the cutting edges resist with
//!   τ = (1 + D) μ_c ∫ h(s) p(s) r_file(s) ds + μ_l Σ F_lat r_file, opposite to the rotation,
//!   where h(s) is the dentin hardness (seeded, per 0.5 mm segment) and D the debris packed in
//!   the flutes. D grows with the volume cut and is cleared slowly while cutting forward and
//!   quickly while reversing: torque rises while the file binds and falls after a Reverse.
//! - **Lateral.** At points every 1 mm down the inserted part and at the tip, the file axis'
//!   offset e from the centreline beyond the clearance R − r_file pushes the file back toward the
//!   centreline with a wall spring (k_l per mm of canal) in series with the file's own bending
//!   compliance at that point ([`FileSpec::compliance_mm_per_n`], the library's Eq. 25 model of
//!   the file), and the whole lateral network in series with the handpiece/holder/tooth mount
//!   compliance c_m. The forces act on the file axis, so their moment about the origin of {F}
//!   is what Eq. 15 reads as the uninserted length.
//! - **Dentin removal.** A spinning file removes wall where it interferes:
//!   dR/dt = κ (rpm / 150) k_w i / h (reversed rotation cuts at 30 %), never beyond the file's
//!   own radius. Volume and length before/after are reported like Table VI.
//!
//! The numbers ([`ContactConfig::default`]) are this simulator's assumptions, chosen to give
//! Table V–VI-sized forces and torques and a contact stiffness the 100 Hz admittance can stay
//! stable against (a rigid wall is not); they are not measured.

use std::vec::Vec;

use nalgebra::{Isometry3, Vector3};

use super::FILE_TIP_MM;
use crate::deflection::FileModel;
use crate::ft::Wrench;
use crate::host::rng::Noise;

/// A file: name and shape (module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FileSpec {
    /// Name (ProTaper Universal).
    pub name: &'static str,
    /// Tip diameter, mm.
    pub tip_diameter_mm: f64,
    /// Linear taper a, mm of diameter per mm.
    pub taper: f64,
    /// Taper change b, mm of diameter per mm².
    pub taper_change: f64,
    /// Largest diameter, mm.
    pub max_diameter_mm: f64,
}

/// The ProTaper Universal sequence used by the procedure: S1, S2, F1, F2, F3 (shapes
/// approximated from the published tip diameters and tapers: S1 0.17 mm rising to 1.2 mm at D14,
/// S2 0.20 mm to 1.2 mm, F1/F2/F3 0.20/0.25/0.30 mm with 7/8/9 % apical tapers decreasing
/// coronally).
pub const PROTAPER: [FileSpec; 5] = [
    FileSpec {
        name: "S1",
        tip_diameter_mm: 0.17,
        taper: 0.02,
        taper_change: 0.0037,
        max_diameter_mm: 1.2,
    },
    FileSpec {
        name: "S2",
        tip_diameter_mm: 0.20,
        taper: 0.04,
        taper_change: 0.0022,
        max_diameter_mm: 1.2,
    },
    FileSpec {
        name: "F1",
        tip_diameter_mm: 0.20,
        taper: 0.07,
        taper_change: -0.0015,
        max_diameter_mm: 1.2,
    },
    FileSpec {
        name: "F2",
        tip_diameter_mm: 0.25,
        taper: 0.08,
        taper_change: -0.0020,
        max_diameter_mm: 1.2,
    },
    FileSpec {
        name: "F3",
        tip_diameter_mm: 0.30,
        taper: 0.09,
        taper_change: -0.0025,
        max_diameter_mm: 1.2,
    },
];

impl FileSpec {
    /// Diameter at `u_mm` from the tip, mm (0 beyond the tip, constant past 16 mm).
    ///
    /// ```
    /// let s1 = endoctl::host::sim::canal::PROTAPER[0];
    /// assert!((s1.diameter_mm(0.0) - 0.17).abs() < 1e-12);
    /// assert!(s1.diameter_mm(14.0) > 1.1);
    /// ```
    pub fn diameter_mm(&self, u_mm: f64) -> f64 {
        if !(u_mm >= 0.0) {
            return 0.0;
        }
        let u = u_mm.min(16.0);
        (self.tip_diameter_mm + self.taper * u + self.taper_change * u * u)
            .min(self.max_diameter_mm)
    }

    /// d(diameter)/du at `u_mm` from the tip, mm/mm (0 where the diameter is capped).
    pub fn slope(&self, u_mm: f64) -> f64 {
        if !(u_mm >= 0.0) || u_mm > 16.0 || self.diameter_mm(u_mm) >= self.max_diameter_mm {
            return 0.0;
        }
        self.taper + 2.0 * self.taper_change * u_mm
    }

    /// Bending compliance at `l_mm` from the root of the fluted part, mm/N: the library's ProTaper
    /// S1 model ([`FileModel::protaper_s1`]) scaled by (D_S1 / D_file)⁴ at mid-length (bending
    /// stiffness grows with the fourth power of the diameter).
    pub fn compliance_mm_per_n(&self, l_mm: f64) -> f64 {
        let s1 = FileModel::<f64>::protaper_s1();
        s1.compliance(l_mm) * self.stiffness_ratio()
    }

    /// The controller's deflection model of this file: the library's S1 model scaled by
    /// [`FileSpec::stiffness_ratio`] ([`FileModel::scaled`]), the compliance
    /// [`FileSpec::compliance_mm_per_n`] gives the plant. For S1 it is exactly
    /// [`FileModel::protaper_s1`]. An error only for a spec whose ratio is not finite and
    /// positive (a zero or NaN diameter).
    ///
    /// ```
    /// use endoctl::deflection::FileModel;
    /// use endoctl::host::sim::canal::PROTAPER;
    /// assert_eq!(PROTAPER[0].deflection_model().unwrap(), FileModel::protaper_s1());
    /// let f1 = PROTAPER[2].deflection_model().unwrap();
    /// assert!((f1.compliance(12.0) - PROTAPER[2].compliance_mm_per_n(12.0)).abs() < 1e-12);
    /// ```
    pub fn deflection_model(&self) -> Result<FileModel<f64>, crate::deflection::DeflectionError> {
        FileModel::<f64>::protaper_s1().scaled(self.stiffness_ratio())
    }

    /// (D_S1 / D_file)⁴ at mid-length (see [`FileSpec::compliance_mm_per_n`]).
    pub fn stiffness_ratio(&self) -> f64 {
        let mid = FILE_TIP_MM / 2.0;
        let r = PROTAPER[0].diameter_mm(mid) / self.diameter_mm(mid);
        r * r * r * r
    }
}

/// A canal (module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CanalSpec {
    /// Length L from the orifice to the apex along z of {P}, mm.
    pub length_mm: f64,
    /// Orifice diameter, mm.
    pub orifice_diameter_mm: f64,
    /// Depth of the funnel from the orifice to the canal proper, mm.
    pub funnel_depth_mm: f64,
    /// Apical diameter, mm (ISO size / 100).
    pub apical_diameter_mm: f64,
    /// ISO taper of the canal proper, mm of diameter per mm.
    pub taper: f64,
    /// Depth where the curve starts, mm.
    pub curve_start_mm: f64,
    /// Radius of the curve, mm (`f64::INFINITY`: straight).
    pub curve_radius_mm: f64,
    /// Mean wall hardness relative to the training canal's (1 = the simulator's calibrated
    /// dentin-like wall; cutting is slower and torque higher in proportion).
    pub hardness: f64,
    /// Spread of the dentin hardness: h = hardness · (1 ± spread) (uniform, per 0.5 mm).
    pub hardness_spread: f64,
}

impl CanalSpec {
    /// A training canal like Table VI's acrylic blocks: 10.3 mm long, 1.5 mm orifice funnel over
    /// 1 mm, ISO 15/.02, curving from 4 mm with a 30 mm radius, hardness 1 ± 0.3 (the ten
    /// Table VI models: [`table_vi`](super::table_vi)).
    pub fn training() -> Self {
        Self {
            length_mm: 10.3,
            orifice_diameter_mm: 1.5,
            funnel_depth_mm: 1.0,
            apical_diameter_mm: 0.15,
            taper: 0.02,
            curve_start_mm: 4.0,
            curve_radius_mm: 30.0,
            hardness: 1.0,
            hardness_spread: 0.3,
        }
    }
}

/// Contact parameters (module docs); every value is an assumption of the simulator.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactConfig {
    /// Radial wall stiffness k_w, N per mm of canal per mm of interference. Default 20.
    pub wall_stiffness: f64,
    /// Axial reaction per unit wall load β (wedge and friction). Default 0.15.
    pub axial_ratio: f64,
    /// Axial compliance of chuck and file c_ax, mm/N. Default 0.2.
    pub axial_compliance_mm_per_n: f64,
    /// Lateral wall stiffness k_l, N/mm per mm of canal. Default 4.
    pub lateral_stiffness: f64,
    /// Lateral mount compliance c_m (handpiece, holder, tooth), mm/N. Default 0.8.
    pub mount_compliance_mm_per_n: f64,
    /// Cutting-torque coefficient μ_c. Default 2.
    pub cutting_torque: f64,
    /// Friction of lateral contacts μ_l. Default 0.3.
    pub lateral_friction: f64,
    /// Cutting rate κ at 150 rpm, mm/s per N/mm of wall load. Default 0.003.
    pub cutting_rate: f64,
    /// Debris per mm³ cut. Default 25.
    pub debris_per_mm3: f64,
    /// Debris clearing time while cutting forward (s). Default 8.
    pub debris_clear_s: f64,
    /// Debris clearing time while reversing (s). Default 0.25.
    pub debris_clear_reverse_s: f64,
    /// Runout of the spinning file, mm: the file axis turns about the chuck's axis with an
    /// eccentricity growing linearly from 0 at the origin of {F} to this value at the tip (a
    /// slightly bent file or an off-centre chuck). Its phase follows the spin
    /// ([`Canal::advance_spin`]). Default 0 (a true file).
    pub runout_mm: f64,
}

impl Default for ContactConfig {
    fn default() -> Self {
        Self {
            wall_stiffness: 20.0,
            axial_ratio: 0.15,
            axial_compliance_mm_per_n: 0.2,
            lateral_stiffness: 4.0,
            mount_compliance_mm_per_n: 0.8,
            cutting_torque: 2.0,
            lateral_friction: 0.3,
            cutting_rate: 0.003,
            debris_per_mm3: 25.0,
            debris_clear_s: 8.0,
            debris_clear_reverse_s: 0.25,
            runout_mm: 0.0,
        }
    }
}

/// The contact of one tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Contact {
    /// Wrench the canal applies to the file, in {F} about its origin (N, N·mm).
    pub wrench: Wrench<f64>,
    /// True depth of the file tip below the orifice along z of {P}, mm (after the axial
    /// compliance; negative outside).
    pub tip_depth_mm: f64,
    /// Axial reaction magnitude, N (≥ 0).
    pub axial_force_n: f64,
    /// Lateral force magnitude on the file, N (≥ 0).
    pub lateral_force_n: f64,
    /// Lateral offset of the file axis from the canal centreline at the orifice, mm.
    pub orifice_offset_mm: f64,
}

/// Grid step of the canal, mm.
pub const CELL_MM: f64 = 0.2;
const LATERAL_STEP_MM: f64 = 1.0;
const HARDNESS_STEP_MM: f64 = 0.5;

/// A canal being shaped.
#[derive(Clone, Debug)]
pub struct Canal {
    spec: CanalSpec,
    params: ContactConfig,
    radius0: Vec<f64>,
    radius: Vec<f64>,
    hardness: Vec<f64>,
    debris: f64,
    deepest_tip_mm: f64,
    last_axial_n: f64,
    /// Spin angle of the file, rad (the runout's phase).
    spin_rad: f64,
}

impl Canal {
    /// A canal from its spec, hardness drawn from `noise`.
    ///
    /// ```
    /// use endoctl::host::{rng::Noise, sim::canal::{Canal, CanalSpec, ContactConfig}};
    /// let c = Canal::new(CanalSpec::training(), ContactConfig::default(), &mut Noise::new(1));
    /// assert!(c.volume_mm3() > 0.8 && c.volume_mm3() < 2.0);
    /// ```
    pub fn new(spec: CanalSpec, params: ContactConfig, noise: &mut Noise) -> Self {
        let n = ((spec.length_mm + 3.0) / CELL_MM).ceil() as usize;
        let per_segment = (HARDNESS_STEP_MM / CELL_MM).round().max(1.0) as usize;
        let mut radius0 = Vec::with_capacity(n);
        let mut hardness = Vec::with_capacity(n);
        let mut h = 1.0;
        for k in 0..n {
            let s = (k as f64 + 0.5) * CELL_MM;
            radius0.push(spec_radius(&spec, s));
            if k % per_segment == 0 {
                h = spec.hardness * (1.0 + spec.hardness_spread * noise.uniform(-1.0, 1.0));
            }
            hardness.push(if s > spec.length_mm { 3.0 } else { h });
        }
        Self {
            spec,
            params,
            radius: radius0.clone(),
            radius0,
            hardness,
            debris: 0.0,
            deepest_tip_mm: 0.0,
            last_axial_n: 0.0,
            spin_rad: 0.0,
        }
    }

    /// The canal as left by `file` shaped to `depth_mm` (for the Table V experiment): the wall
    /// follows the file's shape down to that depth.
    pub fn preshape(&mut self, file: &FileSpec, depth_mm: f64) {
        for (k, r) in self.radius.iter_mut().enumerate() {
            let s = (k as f64 + 0.5) * CELL_MM;
            if s < depth_mm {
                *r = r.max(0.5 * file.diameter_mm(depth_mm - s));
            }
        }
        self.radius0.clone_from(&self.radius);
    }

    /// The spec.
    pub fn spec(&self) -> &CanalSpec {
        &self.spec
    }

    /// Debris packed in the flutes (dimensionless).
    pub fn debris(&self) -> f64 {
        self.debris
    }

    /// Centreline offset along x of {P} at depth `s_mm`, mm.
    pub fn centerline_x_mm(&self, s_mm: f64) -> f64 {
        let rho = self.spec.curve_radius_mm;
        let a = s_mm - self.spec.curve_start_mm;
        if !(a > 0.0) || !rho.is_finite() {
            0.0
        } else if a < rho {
            rho - (rho * rho - a * a).sqrt()
        } else {
            rho
        }
    }

    fn radius_at(&self, s_mm: f64) -> f64 {
        let k = (s_mm / CELL_MM).floor();
        if !(k >= 0.0) {
            return 0.5 * self.spec.orifice_diameter_mm;
        }
        self.radius.get(k as usize).copied().unwrap_or(0.0)
    }

    /// Wall load L(d) = ∫ k_w i ds at tip depth `d` (N), its derivative dL/dd (N/mm) and the
    /// hardness-weighted torque integral ∫ h k_w i r_file ds (N·mm).
    fn wall_load(&self, file: &FileSpec, d: f64) -> (f64, f64, f64) {
        let (mut load, mut slope, mut torque) = (0.0, 0.0, 0.0);
        for (k, (r, h)) in self.radius.iter().zip(&self.hardness).enumerate() {
            let s = (k as f64 + 0.5) * CELL_MM;
            if s >= d {
                break;
            }
            let u = d - s;
            let r_file = 0.5 * file.diameter_mm(u);
            let i = r_file - r;
            if i > 0.0 {
                load += i;
                slope += 0.5 * file.slope(u);
                torque += h * i * r_file;
            }
        }
        let k = self.params.wall_stiffness * CELL_MM;
        (load * k, slope * k, torque * k)
    }

    /// Turns the file by `rpm` (rev/min, + clockwise seen from the handpiece) for `dt_s`
    /// seconds: the phase of the runout ([`ContactConfig::runout_mm`]).
    ///
    /// ```
    /// use endoctl::host::{rng::Noise, sim::canal::{Canal, CanalSpec, ContactConfig}};
    /// let mut c = Canal::new(CanalSpec::training(), ContactConfig::default(), &mut Noise::new(1));
    /// c.advance_spin(150.0, 0.2); // half a turn
    /// assert!((c.spin_rad() - core::f64::consts::PI).abs() < 1e-12);
    /// ```
    pub fn advance_spin(&mut self, rpm: f64, dt_s: f64) {
        if rpm.is_finite() && dt_s.is_finite() {
            self.spin_rad = (self.spin_rad + rpm / 60.0 * core::f64::consts::TAU * dt_s)
                % core::f64::consts::TAU;
        }
    }

    /// Spin angle of the file, rad in (−2π, 2π).
    pub fn spin_rad(&self) -> f64 {
        self.spin_rad
    }

    /// The contact for the file pose `file_in_canal` = ᴾT_F and its spin relative to the canal
    /// `rpm` (signed: > 0 forward, < 0 reversed; the handpiece's speed plus the patient's twist
    /// about the file axis).
    ///
    /// ```
    /// use endoctl::nalgebra::Isometry3;
    /// use endoctl::host::{rng::Noise, sim::{FILE_TIP_MM, canal::{Canal, CanalSpec, ContactConfig, PROTAPER}}};
    /// let mut canal = Canal::new(CanalSpec::training(), ContactConfig::default(), &mut Noise::new(1));
    /// let s1 = PROTAPER[0];
    /// // Tip 9 mm down the canal axis: the file is wedged, the canal pushes it back (f_z < 0).
    /// let pose = Isometry3::translation(0.0, 0.0, 9.0 - FILE_TIP_MM);
    /// let c = canal.contact(&s1, &pose, 150.0);
    /// assert!(c.wrench.force.z < 0.0 && c.tip_depth_mm < 9.0);
    /// assert!(c.wrench.torque.z < 0.0); // forward spin: the wall resists
    /// canal.cut(&s1, c.tip_depth_mm, 150.0, 1.0);
    /// assert!(canal.volume_mm3() > canal.initial_volume_mm3());
    /// ```
    pub fn contact(
        &mut self,
        file: &FileSpec,
        file_in_canal: &Isometry3<f64>,
        rpm: f64,
    ) -> Contact {
        let p = &self.params;
        let root = file_in_canal.translation.vector;
        let axis = file_in_canal.rotation * Vector3::z();
        let orifice_offset = if axis.z > 1e-3 {
            let l = -root.z / axis.z;
            let q = root + axis * l;
            (q.x * q.x + q.y * q.y).sqrt()
        } else {
            f64::INFINITY
        };
        let mut out = Contact {
            wrench: Wrench::zero(),
            tip_depth_mm: root.z + axis.z * FILE_TIP_MM,
            axial_force_n: 0.0,
            lateral_force_n: 0.0,
            orifice_offset_mm: orifice_offset,
        };
        if !(axis.z > 0.5) || !(out.tip_depth_mm > 0.0) {
            return out;
        }
        // Axial: f = β L(d_r − c f), bisection on f.
        let d_robot = out.tip_depth_mm;
        let (beta, c) = (p.axial_ratio, p.axial_compliance_mm_per_n);
        // g(f) = β L(d_r − c f) − f is decreasing in f, g(0) ≥ 0: safeguarded Newton,
        // warm-started from the previous tick's force (one or two passes in steady contact).
        let mut f = self.last_axial_n.max(0.0);
        let (mut lo, mut hi) = (0.0, f64::INFINITY);
        let mut torque_integral = 0.0;
        for _ in 0..8 {
            let (l, dl, ti) = self.wall_load(file, d_robot - c * f);
            torque_integral = ti;
            let g = beta * l - f;
            if g.abs() < 1e-5 {
                break;
            }
            if g > 0.0 {
                lo = f;
            } else {
                hi = f;
            }
            let next = f + g / (1.0 + beta * c * dl);
            f = if next > lo && next < hi {
                next
            } else if hi.is_finite() {
                0.5 * (lo + hi)
            } else {
                lo + g.abs()
            };
        }
        let d = d_robot - c * f;
        self.last_axial_n = f;
        out.tip_depth_mm = d;
        out.axial_force_n = f;
        // Lateral network.
        let mut force_p = Vector3::zeros();
        let mut torque_p = Vector3::zeros();
        let mut stiffness = 0.0;
        let mut friction = 0.0;
        let mut s = 0.5 * LATERAL_STEP_MM;
        let mut last = false;
        let s1 = FileModel::<f64>::protaper_s1();
        let ratio = file.stiffness_ratio();
        loop {
            if s >= d - 0.05 {
                s = d - 0.05;
                last = true;
            }
            if s > 0.0 {
                let l = (s - root.z) / axis.z;
                let mut q = root + axis * l;
                if p.runout_mm != 0.0 {
                    let r = p.runout_mm * (l / FILE_TIP_MM).clamp(0.0, 1.0);
                    let (sin, cos) = self.spin_rad.sin_cos();
                    q += file_in_canal.rotation * Vector3::new(r * cos, r * sin, 0.0);
                }
                let ex = q.x - self.centerline_x_mm(s);
                let ey = q.y;
                let e = (ex * ex + ey * ey).sqrt();
                let r_file = 0.5 * file.diameter_mm(d - s);
                let clearance = self.radius_at(s) - r_file;
                if e > clearance.max(0.0) && e > 1e-12 {
                    let w = p.lateral_stiffness * LATERAL_STEP_MM;
                    let k = w / (1.0 + w * s1.compliance(l) * ratio);
                    let mag = k * (e - clearance.max(0.0));
                    let fp = Vector3::new(-ex / e * mag, -ey / e * mag, 0.0);
                    force_p += fp;
                    torque_p += (q - root).cross(&fp);
                    stiffness += k;
                    friction += mag * r_file;
                }
            }
            if last {
                break;
            }
            s += LATERAL_STEP_MM;
        }
        let series = 1.0 / (1.0 + stiffness * p.mount_compliance_mm_per_n);
        let inv = file_in_canal.rotation.inverse();
        let force_f = inv * (force_p * series);
        let torque_f = inv * (torque_p * series);
        out.lateral_force_n = Wrench::new(force_f, torque_f).lateral_force();
        // Torque about the file axis, opposite to the spin.
        let mut tau = 0.0;
        if rpm != 0.0 {
            let cut = torque_integral;
            // Regularized Coulomb friction: full torque from 0.2 rpm of relative spin up.
            let spin = (rpm.abs() / 0.05).tanh();
            tau = spin
                * ((1.0 + self.debris) * p.cutting_torque * cut
                    + p.lateral_friction * friction * series);
            if rpm > 0.0 {
                tau = -tau;
            }
        }
        out.wrench = Wrench::new(
            force_f + Vector3::new(0.0, 0.0, -f),
            torque_f + Vector3::new(0.0, 0.0, tau),
        );
        out
    }

    /// Advances dentin removal and debris by `dt_s` with the file at tip depth `tip_depth_mm`
    /// spinning at `rpm` (signed).
    pub fn cut(&mut self, file: &FileSpec, tip_depth_mm: f64, rpm: f64, dt_s: f64) {
        let p = self.params;
        self.deepest_tip_mm = self.deepest_tip_mm.max(tip_depth_mm);
        let mut volume = 0.0;
        if rpm != 0.0 && tip_depth_mm > 0.0 {
            let factor = (rpm.abs() / 150.0) * if rpm > 0.0 { 1.0 } else { 0.3 };
            for (k, (r, h)) in self.radius.iter_mut().zip(&self.hardness).enumerate() {
                let s = (k as f64 + 0.5) * CELL_MM;
                if s >= tip_depth_mm {
                    break;
                }
                let i = 0.5 * file.diameter_mm(tip_depth_mm - s) - *r;
                if i > 0.0 {
                    let dr = (p.cutting_rate * factor * p.wall_stiffness * i / h * dt_s).min(i);
                    volume += core::f64::consts::TAU * *r * dr * CELL_MM;
                    *r += dr;
                }
            }
        }
        self.debris += p.debris_per_mm3 * volume;
        let clear = if rpm < 0.0 {
            p.debris_clear_reverse_s
        } else {
            p.debris_clear_s
        };
        self.debris *= (-dt_s / clear).exp();
    }

    /// Canal volume between the orifice and the apex, mm³ (now).
    pub fn volume_mm3(&self) -> f64 {
        volume(&self.radius, self.spec.length_mm)
    }

    /// Canal volume before shaping, mm³.
    pub fn initial_volume_mm3(&self) -> f64 {
        volume(&self.radius0, self.spec.length_mm)
    }

    /// Canal length now, mm: the original length, or the deepest point the file tip reached if
    /// it went beyond the apex.
    pub fn length_mm(&self) -> f64 {
        self.spec.length_mm.max(self.deepest_tip_mm)
    }

    /// Deepest true tip depth so far, mm.
    pub fn deepest_tip_mm(&self) -> f64 {
        self.deepest_tip_mm
    }
}

fn volume(radius: &[f64], length: f64) -> f64 {
    radius
        .iter()
        .enumerate()
        .take_while(|(k, _)| (*k as f64 + 0.5) * CELL_MM < length)
        .map(|(_, r)| core::f64::consts::PI * r * r * CELL_MM)
        .sum()
}

fn spec_radius(spec: &CanalSpec, s: f64) -> f64 {
    if s > spec.length_mm {
        return 0.0;
    }
    let proper = |s: f64| spec.apical_diameter_mm + spec.taper * (spec.length_mm - s);
    let d = if s < spec.funnel_depth_mm {
        let top = spec.orifice_diameter_mm;
        let bottom = proper(spec.funnel_depth_mm);
        top + (bottom - top) * s / spec.funnel_depth_mm
    } else {
        proper(s)
    };
    0.5 * d
}
