//! The ProTaper S1 deflection preset against the paper's Table IV, its identification from that
//! table (including the λ sweep), and a property test of the wrench → (l_unin, δ) estimator.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing
)]

use endoctl::Real;
use endoctl::deflection::{
    DeflectionSample, FileModel, FitBounds, PROTAPER_L_ATA_MM, PROTAPER_S1_L_VTA_MM,
    PROTAPER_S1_LAMBDA_MM_PER_N, PROTAPER_S1_PHI_PER_N_MM, PROTAPER_S1_TABLE_IV_MAX_ERROR_MM,
    PROTAPER_S1_TABLE_IV_RSS_MM2, fit,
};
use endoctl::ft::Wrench;
use endoctl::nalgebra::{self, Vector2, Vector3};
use proptest::prelude::*;

/// One row of Table IV.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Row {
    canal: char,
    insertion_depth_mm: f64,
    force_n: f64,
    est_mm: f64,
    est_std_mm: f64,
    gt_mm: f64,
    gt_std_mm: f64,
}

const fn row(canal: char, depth: f64, force: f64, est: f64, es: f64, gt: f64, gs: f64) -> Row {
    Row {
        canal,
        insertion_depth_mm: depth,
        force_n: force,
        est_mm: est,
        est_std_mm: es,
        gt_mm: gt,
        gt_std_mm: gs,
    }
}

/// Table IV as printed (S1 file, four printed canals).
const TABLE_IV: [Row; 16] = [
    row('A', 2.0, 0.3, 0.43, 0.02, 0.43, 0.00),
    row('A', 2.0, 0.5, 0.88, 0.03, 0.89, 0.01),
    row('A', 2.0, 0.7, 1.24, 0.02, 1.29, 0.00),
    row('A', 2.0, 1.0, 1.91, 0.02, 2.03, 0.01),
    row('B', 3.0, 0.3, 0.51, 0.02, 0.47, 0.01),
    row('B', 3.0, 0.5, 0.76, 0.03, 0.73, 0.00),
    row('B', 3.0, 0.7, 1.03, 0.02, 1.05, 0.00),
    row('B', 3.0, 1.0, 1.45, 0.02, 1.45, 0.00),
    row('C', 4.0, 0.3, 0.23, 0.01, 0.32, 0.00),
    row('C', 4.0, 0.5, 0.47, 0.01, 0.57, 0.01),
    row('C', 4.0, 0.7, 0.78, 0.02, 0.81, 0.01),
    row('C', 4.0, 1.0, 1.17, 0.01, 1.14, 0.01),
    row('D', 5.0, 0.3, 0.15, 0.00, 0.23, 0.00),
    row('D', 5.0, 0.5, 0.32, 0.01, 0.30, 0.00),
    row('D', 5.0, 0.7, 0.51, 0.01, 0.57, 0.01),
    row('D', 5.0, 1.0, 0.74, 0.02, 0.81, 0.01),
];

/// Acceptance bound of the preset on every Table IV row, mm.
const TOLERANCE_MM: f64 = 0.15;

fn lit<T: Real>(x: f64) -> T {
    nalgebra::convert(x)
}

fn wide<T: Real>(x: T) -> f64 {
    x.to_subset_unchecked()
}

/// l_unin = l_ata − insertion depth (l_ata = 15 mm).
fn l_unin(r: &Row) -> f64 {
    PROTAPER_L_ATA_MM - r.insertion_depth_mm
}

fn samples<T: Real>() -> Vec<DeflectionSample<T>> {
    TABLE_IV
        .iter()
        .map(|r| DeflectionSample::new(lit(l_unin(r)), lit(r.force_n), lit(r.gt_mm)))
        .collect()
}

/// (RSS mm², max |error| mm) of a model on the ground-truth column, in f64.
fn score(m: &FileModel<f64>) -> (f64, f64) {
    TABLE_IV.iter().fold((0.0, 0.0), |(rss, max), r| {
        let d = m.deflection(l_unin(r), Vector2::new(r.force_n, 0.0)).x;
        let e = (d - r.gt_mm).abs();
        (rss + e * e, if e > max { e } else { max })
    })
}

#[test]
fn embedded_rows_equal_the_data_file() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("data")
        .join("deflection_table_iv.csv");
    let text = std::fs::read_to_string(&path).unwrap();
    let mut lines = text
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#'));
    assert_eq!(
        lines.next().unwrap(),
        "canal,insertion_depth_mm,force_n,est_mm,est_std_mm,gt_mm,gt_std_mm"
    );
    let parsed: Vec<Row> = lines
        .map(|l| {
            let c: Vec<&str> = l.split(',').collect();
            assert_eq!(c.len(), 7, "{l}");
            let n = |i: usize| c[i].parse::<f64>().unwrap();
            assert_eq!(c[0].chars().count(), 1, "{l}");
            row(
                c[0].chars().next().unwrap(),
                n(1),
                n(2),
                n(3),
                n(4),
                n(5),
                n(6),
            )
        })
        .collect();
    assert_eq!(parsed, TABLE_IV);
}

#[test]
fn table_iv_itself() {
    // The paper's own estimates are within 0.13 mm (docs/system.md §5); the stds are small.
    let paper_max = TABLE_IV
        .iter()
        .map(|r| (r.est_mm - r.gt_mm).abs())
        .fold(0.0, f64::max);
    assert!(paper_max <= 0.13 + 1e-12, "{paper_max}");
    assert!(
        TABLE_IV
            .iter()
            .all(|r| r.est_std_mm <= 0.03 && r.gt_std_mm <= 0.01)
    );
    assert_eq!(TABLE_IV.iter().filter(|r| r.canal == 'C').count(), 4);
}

fn preset_reproduces_table_iv<T: Real>() -> f64 {
    let s1 = FileModel::<T>::protaper_s1();
    let mut max = 0.0_f64;
    for r in &TABLE_IV {
        let d = s1.deflection(lit(l_unin(r)), Vector2::new(lit(r.force_n), T::zero()));
        assert_eq!(d.y, T::zero());
        let e = (wide(d.x) - r.gt_mm).abs();
        println!(
            "canal {} depth {} mm, {} N: model {:.3} mm, ground truth {:.2} mm, paper {:.2} mm, error {:.3} mm",
            r.canal,
            r.insertion_depth_mm,
            r.force_n,
            wide(d.x),
            r.gt_mm,
            r.est_mm,
            e
        );
        assert!(e < TOLERANCE_MM, "{r:?}: model {} mm", wide(d.x));
        max = max.max(e);
    }
    max
}

#[test]
fn preset_reproduces_table_iv_f64() {
    let max = preset_reproduces_table_iv::<f64>();
    println!("Table IV max error (f64): {max:.4} mm (bound {TOLERANCE_MM} mm)");
    let (rss, max2) = score(&FileModel::protaper_s1());
    assert_eq!(max, max2);
    // The documented figures are the ones the preset achieves.
    assert!(
        (max - PROTAPER_S1_TABLE_IV_MAX_ERROR_MM).abs() < 1e-6,
        "{max}"
    );
    assert!((rss - PROTAPER_S1_TABLE_IV_RSS_MM2).abs() < 1e-7, "{rss}");
}

#[test]
fn preset_reproduces_table_iv_f32() {
    let max = preset_reproduces_table_iv::<f32>();
    println!("Table IV max error (f32): {max:.4} mm (bound {TOLERANCE_MM} mm)");
    assert!((max - PROTAPER_S1_TABLE_IV_MAX_ERROR_MM).abs() < 1e-5);
}

/// End to end through Eq. 15: each row's force applied at the canal entrance, in several lateral
/// directions and with an axial component, read back from the wrench.
fn table_iv_through_the_wrench<T: Real>() {
    let s1 = FileModel::<T>::protaper_s1();
    for r in &TABLE_IV {
        for k in 0..8 {
            let angle = f64::from(k) * core::f64::consts::FRAC_PI_4 + 0.1;
            let f = Vector3::new(
                lit::<T>(r.force_n * angle.cos()),
                lit(r.force_n * angle.sin()),
                lit(-0.2),
            );
            let w = Wrench::new(
                f,
                Vector3::new(T::zero(), T::zero(), lit(l_unin(r))).cross(&f),
            );
            let d = s1.estimate(&w).unwrap();
            assert!((wide(d.l_unin_mm) - l_unin(r)).abs() < 1e-4);
            // Along the force, by the row's ground truth; no deflection across it.
            let along = wide(d.delta_mm.x) * angle.cos() + wide(d.delta_mm.y) * angle.sin();
            let across = -wide(d.delta_mm.x) * angle.sin() + wide(d.delta_mm.y) * angle.cos();
            assert!(
                (along - r.gt_mm).abs() < TOLERANCE_MM,
                "{r:?} at {angle}: {along}"
            );
            assert!(across.abs() < 1e-5);
        }
    }
}

#[test]
fn table_iv_through_the_wrench_f64() {
    table_iv_through_the_wrench::<f64>();
}

#[test]
fn table_iv_through_the_wrench_f32() {
    table_iv_through_the_wrench::<f32>();
}

/// The preset is what the bounded fit of Table IV returns: with λ free in [0, 0.15] mm/N the fit
/// goes to λ = 0 and to the stored φ, l_vta.
fn preset_is_the_fit_of_table_iv<T: Real>(rel_tol: f64) {
    let start = FileModel::<T>::new(lit(0.1), lit(0.01), lit(30.0), lit(15.0)).unwrap();
    let r = fit(&samples::<T>(), &FitBounds::protaper(), &start).unwrap();
    println!("Table IV fit ({}): {r:?}", core::any::type_name::<T>());
    assert!(r.converged);
    assert_eq!(wide(r.model.lambda_mm_per_n()), PROTAPER_S1_LAMBDA_MM_PER_N);
    let rel = |a: f64, b: f64| (a - b).abs() / b;
    assert!(rel(wide(r.model.phi_per_n_mm()), PROTAPER_S1_PHI_PER_N_MM) < rel_tol);
    assert!(rel(wide(r.model.l_vta_mm()), PROTAPER_S1_L_VTA_MM) < rel_tol);
    assert!(rel(wide(r.rss_mm2), PROTAPER_S1_TABLE_IV_RSS_MM2) < 1e-5);
}

#[test]
fn preset_is_the_fit_of_table_iv_f64() {
    preset_is_the_fit_of_table_iv::<f64>(1e-6);
}

#[test]
fn preset_is_the_fit_of_table_iv_f32() {
    // The valley along (φ, l_vta) is flat: f32 stops within a few 1e-4 of the f64 optimum.
    preset_is_the_fit_of_table_iv::<f32>(1e-3);
}

/// Table IV does not determine λ: fits with λ held anywhere in 0..0.15 mm/N are within a few
/// per cent of each other, while the sweep does distinguish a λ far outside that range.
#[test]
fn lambda_is_not_determined_by_table_iv() {
    let data = samples::<f64>();
    let start = FileModel::protaper_s1();
    let at = |lambda: f64| {
        let mut b = FitBounds::protaper();
        b.lambda_mm_per_n = (lambda, lambda);
        let r = fit(&data, &b, &start).unwrap();
        assert!(r.converged);
        assert_eq!(r.model.lambda_mm_per_n(), lambda);
        println!(
            "lambda {lambda:.2} mm/N: phi {:.6} 1/(N mm), l_vta {:.3} mm, RSS {:.5} mm², max error {:.4} mm, {} iterations",
            r.model.phi_per_n_mm(),
            r.model.l_vta_mm(),
            r.rss_mm2,
            r.max_residual_mm,
            r.iterations
        );
        (r.rss_mm2, r.max_residual_mm)
    };
    let (best, _) = at(0.0);
    for lambda in [0.0, 0.05, 0.10, 0.15] {
        let (rss, max) = at(lambda);
        assert!(rss >= best * (1.0 - 1e-9), "λ = 0 is the bounded optimum");
        assert!(rss < best * 1.06, "{lambda}: {rss}");
        assert!(max < TOLERANCE_MM, "{lambda}: {max}");
    }
    let (far, _) = at(0.5);
    assert!(far > best * 1.3, "{far}");
}

fn model_strategy() -> impl Strategy<Value = (f64, f64, f64, f64)> {
    // λ mm/N, φ 1/(N·mm), l_ata mm, l_vta − l_ata mm.
    (0.0..0.3_f64, 1e-3..0.1_f64, 5.0..25.0_f64, 0.5..60.0_f64)
}

/// Checks the estimator on a lateral force of magnitude `mag` (N) in direction `angle` (rad), with
/// axial component `fz` (N), applied at `frac` × l_ata from the fluted root.
fn estimate_recovers<T: Real>(
    (lambda, phi, l_ata, extra): (f64, f64, f64, f64),
    frac: f64,
    mag: f64,
    angle: f64,
    fz: f64,
    rel_tol: f64,
) -> Result<(), TestCaseError> {
    let m = FileModel::<T>::new(lit(lambda), lit(phi), lit(l_ata + extra), lit(l_ata)).unwrap();
    let l = frac * l_ata;
    let f = Vector3::new(lit::<T>(mag * angle.cos()), lit(mag * angle.sin()), lit(fz));
    let w = Wrench::new(f, Vector3::new(T::zero(), T::zero(), lit(l)).cross(&f));
    let d = m.estimate(&w);
    prop_assert!(d.is_some(), "inactive for |f_lat| = {mag}");
    let d = d.unwrap();
    let expected_l = l.min(wide(m.l_ata_mm()));
    prop_assert!(
        (wide(d.l_unin_mm) - expected_l).abs() <= rel_tol * (1.0 + l_ata),
        "l_unin {} for {}",
        wide(d.l_unin_mm),
        expected_l
    );
    prop_assert!(wide(d.l_unin_mm) <= wide(m.l_ata_mm()));
    let k = wide(m.compliance(lit(expected_l)));
    for (got, fi) in [(d.delta_mm.x, f.x), (d.delta_mm.y, f.y)] {
        let want = wide(fi) * k;
        prop_assert!(
            (wide(got) - want).abs() <= rel_tol * (want.abs() + 1e-3),
            "delta {} for {want}",
            wide(got)
        );
    }
    Ok(())
}

proptest! {
    #[test]
    fn estimate_recovers_l_and_delta_f64(
        model in model_strategy(),
        frac in 0.0..1.5_f64,
        mag in 0.05..4.0_f64,
        angle in 0.0..core::f64::consts::TAU,
        fz in -3.0..3.0_f64,
    ) {
        estimate_recovers::<f64>(model, frac, mag, angle, fz, 1e-9)?;
    }

    #[test]
    fn estimate_recovers_l_and_delta_f32(
        model in model_strategy(),
        frac in 0.0..1.5_f64,
        mag in 0.05..4.0_f64,
        angle in 0.0..core::f64::consts::TAU,
        fz in -3.0..3.0_f64,
    ) {
        estimate_recovers::<f32>(model, frac, mag, angle, fz, 2e-3)?;
    }
}
