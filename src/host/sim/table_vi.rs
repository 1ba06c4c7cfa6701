//! The paper's Table VI in simulation (std only): ten canal models — five acrylic training
//! blocks A1–A5 shaped with S1, S2, F1 and five printed resin teeth B1–B5 shaped with S1, S2,
//! F1, F2, F3 — each run to its working length by the whole procedure ([`Surgery`]) under
//! Table VI's patient motion, and reported beside the paper's row (docs/table-vi.md).
//!
//! # The models: what is the paper's, what is assumed
//!
//! The paper (Table VI, `data/table_vi.csv`) gives per canal the length and the volume before and
//! after, the enlargement ratio and whether the treatment succeeded; it states the file sequence
//! per material (docs/system.md §8). It prints no curvature, diameter or taper per canal. So:
//!
//! | model | length L mm | orifice mm | funnel mm | apical mm | taper | curve from mm | radius mm | hardness | files | V₀ sim mm³ | V₀ paper mm³ |
//! |---|---|---|---|---|---|---|---|---|---|---|---|
//! | A1 | **10.29** | 1.43 | 1.0 | 0.15 | .02 | 4.0 | 30 | 1.0 ± 0.3 | **S1 S2 F1** | 1.14 | **1.14** |
//! | A2 | **10.01** | 1.22 | 1.0 | 0.15 | .02 | 4.0 | 25 | 1.0 ± 0.3 | **S1 S2 F1** | 0.95 | **0.95** |
//! | A3 | **10.32** | 1.22 | 1.0 | 0.15 | .02 | 5.0 | 30 | 1.0 ± 0.3 | **S1 S2 F1** | 0.98 | **0.98** |
//! | A4 | **10.34** | 1.10 | 1.0 | 0.15 | .02 | 4.5 | 35 | 1.0 ± 0.3 | **S1 S2 F1** | 0.90 | **0.90** |
//! | A5 | **9.88** | 1.17 | 1.0 | 0.15 | .02 | 3.5 | 40 | 1.0 ± 0.3 | **S1 S2 F1** | 0.90 | **0.90** |
//! | B1 | **8.45** | 2.05 | 1.5 | 0.25 | .04 | 5.0 | 20 | 1.2 ± 0.3 | **S1 S2 F1 F2 F3** | 3.04 | **3.04** |
//! | B2 | **9.96** | 2.29 | 1.5 | 0.25 | .04 | 6.0 | 20 | 1.2 ± 0.3 | **S1 S2 F1 F2 F3** | 3.95 | **3.94** |
//! | B3 | **7.75** | 1.57 | 1.5 | 0.25 | .04 | 4.5 | 15 | 1.2 ± 0.3 | **S1 S2 F1 F2 F3** | 2.09 | **2.09** |
//! | B4 | **14.34** | 1.49 | 1.5 | 0.25 | .04 | 9.0 | 25 | 1.2 ± 0.3 | **S1 S2 F1 F2 F3** | 4.36 | **4.36** |
//! | B5 | **13.94** | 1.98 | 1.5 | 0.25 | .04 | 8.0 | 20 | 1.2 ± 0.3 | **S1 S2 F1 F2 F3** | 4.97 | **4.96** |
//!
//! Bold: the paper's numbers. Everything else is assumed:
//! - **Canal proper.** Acrylic blocks: ISO 15/.02, the usual training-block canal (and the
//!   simulator's [`CanalSpec::training`]). Resin teeth: ISO 25/.04, a wider, natural-like canal;
//!   the paper's resin volumes (2.1–5.0 mm³ for 7.8–14.3 mm) cannot come from a 15/.02 canal.
//! - **Orifice diameter** (the funnel from the access cavity to the canal proper, 1 mm deep in
//!   the blocks, 1.5 mm in the teeth): solved, to 0.01 mm, so that the simulated initial volume
//!   is the paper's volume before (within 0.3 %): this is the one number fitted to the paper, and
//!   it is fitted to the *before* column only.
//! - **Curvature.** A single curve in the x–z plane from the stated depth with the stated radius
//!   (10–17° in total), chosen within moderate curvatures; not the paper's.
//! - **Hardness.** Acrylic 1.0 ± 0.3 (the simulator's calibrated wall); resin 1.2 ± 0.3 (a
//!   harder, more abrasive photopolymer: an assumption, no measurement).
//! - **Working length**: L − 0.5 mm, the convention of [`SurgeryConfig::new`].
//!
//! # The run
//! [`run_model`] builds [`TableViModel::surgery_config_with`] (the default procedure of
//! [`SurgeryConfig::new`] — Table VI's random motion in a 20 mm cube at 1.8 mm/s mean, 10 s file
//! exchanges, 1200 s limit — with the model's canal, files and working length; the controller
//! gets each file's own deflection model; the PTM as [`PtmSetup`] asks) and steps it to the end,
//! counting the ticks of the automated states whose true wrench exceeds S2 (3.9 N lateral,
//! 12 mN·m axial).
//!
//! **The PTM.** The example measures on the harder plant by default: a built PTM unit
//! ([`PtmSetup::Calibrated`]: drawn from the seed, calibrated on the bench, the controller given
//! that calibration, as a station with the unit's calibration file). [`PtmSetup::Nominal`] reads
//! the same unit with Table I's geometry (the paper's PTM; docs/table-vi.md reports its false F8
//! halts), [`PtmSetup::Exact`] gives exact strings.
//!
//! **Length change.** The paper measures the canal length before and after. The simulated canal
//! keeps its centreline (cutting widens the wall, it does not move or straighten the canal), so
//! its length after is the original length unless the file tip went beyond the apex
//! ([`Canal::length_mm`](super::canal::Canal::length_mm)): `length_change_mm` = after − before
//! measures over-instrumentation only, never the straightening the paper's shorter canals show.

use std::vec::Vec;

use super::canal::{CanalSpec, FileSpec, PROTAPER};
use super::surgery::{PtmSetup, SimError, Surgery, SurgeryConfig};
use crate::control::Variant;
use crate::workflow::{Reason, State};

/// S2's lateral-force limit, N (docs/system.md §2).
pub const S2_LATERAL_FORCE_N: f64 = 3.9;
/// S2's axial-torque limit, mN·m (N·mm).
pub const S2_AXIAL_TORQUE_MNM: f64 = 12.0;

/// The material of a Table VI canal.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Material {
    /// An acrylic training block (files S1, S2, F1).
    Acrylic,
    /// A printed resin tooth (files S1, S2, F1, F2, F3).
    Resin,
}

/// One row of the paper's Table VI (`data/table_vi.csv`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PaperRow {
    /// Canal volume before, mm³.
    pub volume_before_mm3: f64,
    /// Canal volume after, mm³.
    pub volume_after_mm3: f64,
    /// Enlargement ratio (after / before).
    pub enlarge_ratio: f64,
    /// Canal length before, mm.
    pub length_before_mm: f64,
    /// Canal length after, mm.
    pub length_after_mm: f64,
    /// The treatment succeeded.
    pub success: bool,
}

/// One Table VI canal model (module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TableViModel {
    /// The paper's name (A1 … B5).
    pub name: &'static str,
    /// The material.
    pub material: Material,
    /// The simulated canal.
    pub canal: CanalSpec,
    /// The files, as indices into [`PROTAPER`], in order.
    pub files: &'static [usize],
    /// The paper's row.
    pub paper: PaperRow,
}

const ACRYLIC_FILES: &[usize] = &[0, 1, 2];
const RESIN_FILES: &[usize] = &[0, 1, 2, 3, 4];

/// The assumed constants of each material (module docs): funnel depth, apical diameter and
/// taper of the canal proper, wall hardness and its spread, and the files.
struct MaterialSpec {
    funnel_depth_mm: f64,
    apical_diameter_mm: f64,
    taper: f64,
    hardness: f64,
    files: &'static [usize],
}

const fn material_spec(material: Material) -> MaterialSpec {
    match material {
        Material::Acrylic => MaterialSpec {
            funnel_depth_mm: 1.0,
            apical_diameter_mm: 0.15,
            taper: 0.02,
            hardness: 1.0,
            files: ACRYLIC_FILES,
        },
        Material::Resin => MaterialSpec {
            funnel_depth_mm: 1.5,
            apical_diameter_mm: 0.25,
            taper: 0.04,
            hardness: 1.2,
            files: RESIN_FILES,
        },
    }
}

/// A model of `material`: the paper's `length_mm` and row, the solved orifice and the assumed
/// curve (start, radius; mm).
const fn canal_model(
    name: &'static str,
    material: Material,
    length_mm: f64,
    orifice_diameter_mm: f64,
    curve: (f64, f64),
    paper: PaperRow,
) -> TableViModel {
    let m = material_spec(material);
    TableViModel {
        name,
        material,
        canal: CanalSpec {
            length_mm,
            orifice_diameter_mm,
            funnel_depth_mm: m.funnel_depth_mm,
            apical_diameter_mm: m.apical_diameter_mm,
            taper: m.taper,
            curve_start_mm: curve.0,
            curve_radius_mm: curve.1,
            hardness: m.hardness,
            hardness_spread: 0.3,
        },
        files: m.files,
        paper,
    }
}

const fn row(v0: f64, v1: f64, ratio: f64, l0: f64, l1: f64) -> PaperRow {
    PaperRow {
        volume_before_mm3: v0,
        volume_after_mm3: v1,
        enlarge_ratio: ratio,
        length_before_mm: l0,
        length_after_mm: l1,
        success: true,
    }
}

/// The ten models of Table VI (module docs), in the paper's order.
pub const TABLE_VI_MODELS: [TableViModel; 10] = [
    canal_model(
        "A1",
        Material::Acrylic,
        10.29,
        1.43,
        (4.0, 30.0),
        row(1.14, 2.71, 2.38, 10.29, 9.94),
    ),
    canal_model(
        "A2",
        Material::Acrylic,
        10.01,
        1.22,
        (4.0, 25.0),
        row(0.95, 3.65, 3.84, 10.01, 10.13),
    ),
    canal_model(
        "A3",
        Material::Acrylic,
        10.32,
        1.22,
        (5.0, 30.0),
        row(0.98, 3.52, 3.59, 10.32, 10.18),
    ),
    canal_model(
        "A4",
        Material::Acrylic,
        10.34,
        1.10,
        (4.5, 35.0),
        row(0.90, 2.47, 2.74, 10.34, 10.21),
    ),
    canal_model(
        "A5",
        Material::Acrylic,
        9.88,
        1.17,
        (3.5, 40.0),
        row(0.90, 2.47, 2.74, 9.88, 9.97),
    ),
    canal_model(
        "B1",
        Material::Resin,
        8.45,
        2.05,
        (5.0, 20.0),
        row(3.04, 3.47, 1.14, 8.45, 8.41),
    ),
    canal_model(
        "B2",
        Material::Resin,
        9.96,
        2.29,
        (6.0, 20.0),
        row(3.94, 4.58, 1.16, 9.96, 10.00),
    ),
    canal_model(
        "B3",
        Material::Resin,
        7.75,
        1.57,
        (4.5, 15.0),
        row(2.09, 2.52, 1.21, 7.75, 7.56),
    ),
    canal_model(
        "B4",
        Material::Resin,
        14.34,
        1.49,
        (9.0, 25.0),
        row(4.36, 7.36, 1.69, 14.34, 13.91),
    ),
    canal_model(
        "B5",
        Material::Resin,
        13.94,
        1.98,
        (8.0, 20.0),
        row(4.96, 7.58, 1.53, 13.94, 13.87),
    ),
];

/// The model named `name` (A1 … B5, case-insensitive).
///
/// ```
/// use endoctl::host::sim::table_vi::{Material, model};
/// let b4 = model("b4").unwrap();
/// assert_eq!((b4.material, b4.files.len(), b4.canal.length_mm), (Material::Resin, 5, 14.34));
/// assert!(model("C1").is_none());
/// ```
pub fn model(name: &str) -> Option<&'static TableViModel> {
    TABLE_VI_MODELS
        .iter()
        .find(|m| m.name.eq_ignore_ascii_case(name))
}

impl TableViModel {
    /// The model's files.
    pub fn file_specs(&self) -> Vec<FileSpec> {
        self.files
            .iter()
            .filter_map(|&i| PROTAPER.get(i).copied())
            .collect()
    }

    /// The working length, mm: the canal length − 0.5 mm.
    pub fn working_length_mm(&self) -> f64 {
        self.canal.length_mm - 0.5
    }

    /// The procedure of this canal with `seed` (module docs, "The run") on exact strings
    /// ([`PtmSetup::Exact`]).
    pub fn surgery_config(&self, seed: u64) -> SurgeryConfig {
        let mut c = SurgeryConfig::new(seed);
        c.canal = self.canal;
        c.files = self.file_specs();
        c.working_length_mm = self.working_length_mm();
        c
    }

    /// The procedure of this canal with `seed` measured with `ptm`.
    ///
    /// ```
    /// use endoctl::host::sim::{ptm_bench::PtmChoice, surgery::PtmSetup, table_vi::model};
    /// let c = model("B1").unwrap().surgery_config_with(3, PtmSetup::Calibrated);
    /// assert_eq!((c.ptm.unit.is_some(), c.ptm_choice), (true, PtmChoice::Calibrated));
    /// ```
    pub fn surgery_config_with(&self, seed: u64, ptm: PtmSetup) -> SurgeryConfig {
        self.surgery_config(seed).with_ptm(ptm)
    }
}

/// What one canal's run gave, beside the paper's row.
#[derive(Clone, Debug, PartialEq)]
pub struct CanalResult {
    /// The model's name.
    pub model: &'static str,
    /// The PTM the run was measured with.
    pub ptm: PtmSetup,
    /// The controller variant of the run.
    pub variant: Variant,
    /// The files used, in order.
    pub files: Vec<&'static str>,
    /// Simulated time of the whole run (guiding, shaping and the exchanges), s.
    pub time_s: f64,
    /// Canal volume before, mm³.
    pub volume_before_mm3: f64,
    /// Canal volume after, mm³.
    pub volume_after_mm3: f64,
    /// Volume after / before.
    pub volume_ratio: f64,
    /// Canal length before, mm.
    pub length_before_mm: f64,
    /// Canal length after, mm (module docs: over-instrumentation only).
    pub length_after_mm: f64,
    /// Length after − before, mm.
    pub length_change_mm: f64,
    /// Every file reached the working length.
    pub reached_working_length: bool,
    /// The working length, mm.
    pub working_length_mm: f64,
    /// Deepest true tip depth over all files, mm.
    pub deepest_tip_mm: f64,
    /// Deepest true tip depth per file started, mm.
    pub deepest_tip_per_file_mm: Vec<f64>,
    /// Largest true lateral force in the automated states, N.
    pub max_lateral_force_n: f64,
    /// Largest true |τ_z| in the automated states, mN·m.
    pub max_axial_torque_mnm: f64,
    /// Ticks of the automated states whose true wrench exceeded S2.
    pub s2_violations: u64,
    /// Reverse episodes over all files.
    pub reverses: u32,
    /// The procedure's own success ([`Summary::success`](super::surgery::Summary::success)).
    pub success: bool,
    /// The final workflow state.
    pub final_state: State,
    /// The latched reason if the run ended in Halted or Troubleshooting.
    pub fault: Option<Reason>,
    /// The paper's row.
    pub paper: PaperRow,
}

/// Runs `model` with `seed`, measured with `ptm`, to the end (module docs), with the default
/// controller variant ((d), [`Variant::FeedForward`]).
pub fn run_model(model: &TableViModel, seed: u64, ptm: PtmSetup) -> Result<CanalResult, SimError> {
    run_model_with(model, model.surgery_config_with(seed, ptm))
}

/// Runs `model` with the procedure `config` (from [`TableViModel::surgery_config_with`], e.g.
/// with another `variant`) to the end; the result's `ptm` is the configuration's
/// ([`SurgeryConfig::ptm_setup`]).
///
/// A canal takes a few seconds of a release build, so this example is compiled, not run.
///
/// ```no_run
/// use endoctl::control::Variant;
/// use endoctl::host::sim::{surgery::PtmSetup, table_vi::{model, run_model_with}};
/// let m = model("A1").unwrap();
/// let mut c = m.surgery_config_with(1, PtmSetup::Calibrated);
/// c.variant = Variant::Hybrid; // the paper's (c)
/// let r = run_model_with(m, c).unwrap();
/// assert_eq!((r.variant, r.ptm), (Variant::Hybrid, PtmSetup::Calibrated));
/// ```
pub fn run_model_with(
    model: &TableViModel,
    config: SurgeryConfig,
) -> Result<CanalResult, SimError> {
    let variant = config.variant;
    let ptm = config.ptm_setup();
    let mut sim = Surgery::new(config)?;
    let mut s2_violations = 0u64;
    while !sim.done() {
        sim.step();
        if sim.state().is_automated()
            && let Some(v) = sim.view()
            && (v.true_lateral_force_n > S2_LATERAL_FORCE_N
                || v.true_torque_z_nmm.abs() > S2_AXIAL_TORQUE_MNM)
        {
            s2_violations += 1;
        }
    }
    let s = sim.summary();
    let files: Vec<&'static str> = model.file_specs().iter().map(|f| f.name).collect();
    let reached = s.files.len() == files.len() && s.files.iter().all(|f| f.reached_working_length);
    Ok(CanalResult {
        model: model.name,
        ptm,
        variant,
        files,
        time_s: s.sim_time_s,
        volume_before_mm3: s.volume_before_mm3,
        volume_after_mm3: s.volume_after_mm3,
        volume_ratio: s.volume_after_mm3 / s.volume_before_mm3,
        length_before_mm: s.length_before_mm,
        length_after_mm: s.length_after_mm,
        length_change_mm: s.length_after_mm - s.length_before_mm,
        reached_working_length: reached,
        working_length_mm: model.working_length_mm(),
        deepest_tip_mm: s
            .files
            .iter()
            .map(|f| f.max_tip_depth_mm)
            .fold(0.0, f64::max),
        deepest_tip_per_file_mm: s.files.iter().map(|f| f.max_tip_depth_mm).collect(),
        max_lateral_force_n: s.max_lateral_force_n,
        max_axial_torque_mnm: s.max_axial_torque_mnm,
        s2_violations,
        reverses: s.files.iter().map(|f| f.reverses).sum(),
        success: s.success,
        final_state: s.final_state,
        fault: s.fault,
        paper: model.paper,
    })
}

/// The issue's goals over a set of runs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Goals {
    /// Canals that reached the working length / canals run.
    pub reached: (usize, usize),
    /// S2 violations (ticks) over all canals.
    pub s2_violations: u64,
    /// Largest |length change|, mm (goal: ≤ 0.4 mm).
    pub max_abs_length_change_mm: f64,
    /// Smallest and largest volume ratio (goal: within the paper's 1.1–3.8×).
    pub volume_ratio_range: (f64, f64),
}

impl Goals {
    /// The goals of `results`.
    pub fn of(results: &[CanalResult]) -> Self {
        let ratios = results.iter().map(|r| r.volume_ratio);
        Self {
            reached: (
                results.iter().filter(|r| r.reached_working_length).count(),
                results.len(),
            ),
            s2_violations: results.iter().map(|r| r.s2_violations).sum(),
            max_abs_length_change_mm: results
                .iter()
                .map(|r| r.length_change_mm.abs())
                .fold(0.0, f64::max),
            volume_ratio_range: (
                ratios.clone().fold(f64::INFINITY, f64::min),
                ratios.fold(f64::NEG_INFINITY, f64::max),
            ),
        }
    }

    /// Every canal reached the working length.
    pub fn all_reached(&self) -> bool {
        self.reached.0 == self.reached.1
    }

    /// |length change| ≤ 0.4 mm everywhere.
    pub fn length_met(&self) -> bool {
        self.max_abs_length_change_mm <= 0.4
    }

    /// Every volume ratio within 1.1–3.8×.
    pub fn volume_met(&self) -> bool {
        self.volume_ratio_range.0 >= 1.1 && self.volume_ratio_range.1 <= 3.8
    }

    /// All four goals.
    pub fn all_met(&self) -> bool {
        self.all_reached() && self.s2_violations == 0 && self.length_met() && self.volume_met()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::host::rng::Noise;
    use crate::host::sim::canal::{Canal, ContactConfig};

    #[test]
    fn the_paper_rows_are_those_of_the_csv() {
        let csv = include_str!("../../../data/table_vi.csv");
        let rows: Vec<Vec<&str>> = csv
            .lines()
            .filter(|l| !l.starts_with('#') && !l.starts_with("model"))
            .map(|l| l.split(',').collect())
            .collect();
        assert_eq!(rows.len(), TABLE_VI_MODELS.len());
        for (m, r) in TABLE_VI_MODELS.iter().zip(&rows) {
            let n = |i: usize| r[i].parse::<f64>().unwrap();
            let p = m.paper;
            assert_eq!(m.name, r[0]);
            assert_eq!(
                [
                    p.volume_before_mm3,
                    p.volume_after_mm3,
                    p.enlarge_ratio,
                    p.length_before_mm,
                    p.length_after_mm
                ],
                [n(1), n(2), n(3), n(4), n(5)],
                "{}",
                m.name
            );
            assert_eq!(p.success, r[6] == "Y");
            assert_eq!(m.canal.length_mm, p.length_before_mm);
        }
    }

    #[test]
    fn each_preset_starts_at_the_paper_volume() {
        for m in &TABLE_VI_MODELS {
            let c = Canal::new(m.canal, ContactConfig::default(), &mut Noise::new(1));
            let v = c.initial_volume_mm3();
            let want = m.paper.volume_before_mm3;
            assert!((v / want - 1.0).abs() < 0.01, "{}: {v} vs {want}", m.name);
        }
    }
}
