//! The Table VI canal models (`endoctl::host::sim::table_vi`) and the per-file deflection
//! models of the controller: the presets are valid and start at the paper's volume, the
//! controller switches to the next file's model on each exchange, and one acrylic and one resin
//! canal are shaped to the working length without an S2 violation.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing)]

use endoctl::control::Variant;
use endoctl::deflection::FileModel;
use endoctl::host::rng::Noise;
use endoctl::host::sim::canal::{Canal, ContactConfig, PROTAPER};
use endoctl::host::sim::surgery::PtmSetup;
use endoctl::host::sim::surgery::Surgery;
use endoctl::host::sim::table_vi::{
    Goals, Material, TABLE_VI_MODELS, model, run_model, run_model_with,
};
use endoctl::workflow::State;

#[test]
fn every_model_is_a_valid_canal_with_its_material_s_files() {
    assert_eq!(TABLE_VI_MODELS.len(), 10);
    for m in &TABLE_VI_MODELS {
        let c = m.canal;
        for (name, v) in [
            ("length", c.length_mm),
            ("orifice", c.orifice_diameter_mm),
            ("funnel", c.funnel_depth_mm),
            ("apical", c.apical_diameter_mm),
            ("taper", c.taper),
            ("curve start", c.curve_start_mm),
            ("curve radius", c.curve_radius_mm),
            ("hardness", c.hardness),
        ] {
            assert!(v.is_finite() && v > 0.0, "{} {name} {v}", m.name);
        }
        assert!(c.curve_start_mm < c.length_mm && c.funnel_depth_mm < c.curve_start_mm);
        // The curve stays a curve (no more than a quarter turn) and the funnel narrows.
        assert!(c.length_mm - c.curve_start_mm < c.curve_radius_mm);
        let proper_top = c.apical_diameter_mm + c.taper * (c.length_mm - c.funnel_depth_mm);
        assert!(c.orifice_diameter_mm > proper_top, "{}", m.name);
        assert!((0.0..1.0).contains(&c.hardness_spread));
        assert_eq!(m.canal.length_mm, m.paper.length_before_mm);
        assert!(m.working_length_mm() < c.length_mm);
        let names: Vec<&str> = m.file_specs().iter().map(|f| f.name).collect();
        match m.material {
            Material::Acrylic => assert_eq!(names, ["S1", "S2", "F1"], "{}", m.name),
            Material::Resin => assert_eq!(names, ["S1", "S2", "F1", "F2", "F3"], "{}", m.name),
        }
        // The initial volume is the paper's volume before (the orifice is solved for it).
        let canal = Canal::new(c, ContactConfig::default(), &mut Noise::new(1));
        let v = canal.initial_volume_mm3();
        assert!(
            (v / m.paper.volume_before_mm3 - 1.0).abs() < 0.01,
            "{}: {v} mm³ vs {} mm³",
            m.name,
            m.paper.volume_before_mm3
        );
        // Every file of the model has a controller model, stiffer as the file grows.
        let models: Vec<FileModel<f64>> = m
            .file_specs()
            .iter()
            .map(|f| f.deflection_model().unwrap())
            .collect();
        assert_eq!(models[0], FileModel::protaper_s1());
        for w in models.windows(2) {
            assert!(w[1].compliance(12.0) < w[0].compliance(12.0), "{}", m.name);
        }
    }
    assert_eq!(model("a3").unwrap().name, "A3");
}

/// The controller of a procedure holds one model per file and uses the one of the workflow's
/// file index, which the dentist's FileExchange advances.
#[test]
fn the_controller_switches_to_the_next_file_s_model_on_each_exchange() {
    let m = model("A1").unwrap();
    let mut sim = Surgery::new(m.surgery_config(2)).unwrap();
    let files = sim.controller().config().files;
    assert_eq!(files.len(), 3);
    for (k, f) in PROTAPER.iter().take(3).enumerate() {
        assert_eq!(files.get(k), &f.deflection_model().unwrap());
    }
    assert_eq!(sim.controller().workflow().file_index(), 0);
    // Step until the second file is in and started.
    while !sim.done() && sim.plant().file() < 1 {
        sim.step();
    }
    assert_eq!(sim.plant().file(), 1, "{:#?}", sim.summary());
    while !sim.done() && sim.controller().workflow().file_index() < 1 {
        sim.step();
    }
    assert_eq!(sim.controller().workflow().file_index(), 1);
    assert_eq!(sim.plant().file_spec().name, "S2");
    assert_ne!(files.get(1), files.get(0));
}

#[test]
fn an_acrylic_and_a_resin_canal_reach_the_working_length_without_an_s2_violation() {
    // On the harder plant: a built PTM unit with its bench calibration.
    let results: Vec<_> = ["A1", "B1"]
        .iter()
        .map(|n| run_model(model(n).unwrap(), 1, PtmSetup::Calibrated).unwrap())
        .collect();
    for r in &results {
        assert_eq!(r.ptm, PtmSetup::Calibrated);
        assert!(r.reached_working_length, "{r:#?}");
        assert_eq!(r.s2_violations, 0, "{r:#?}");
        assert_eq!(r.final_state, State::Idle, "{r:#?}");
        assert!(r.success, "{r:#?}");
        assert!(r.volume_ratio > 1.1, "{r:#?}");
        // Not through the apex.
        assert!(r.deepest_tip_mm < r.length_before_mm, "{r:#?}");
        // F12 (I4): the true tip stays within 0.1 mm of the working length, even in B1, whose
        // first files meet no resistance (before the approach limiter bounded the position
        // target, B1's S2 reached 8.29 mm for a 7.95 mm working length).
        assert!(
            r.deepest_tip_mm <= r.working_length_mm + 0.1,
            "{} {} {}",
            r.model,
            r.deepest_tip_mm,
            r.working_length_mm
        );
    }
    let g = Goals::of(&results);
    assert!(
        g.all_reached() && g.s2_violations == 0 && g.length_met(),
        "{g:?}"
    );
}

/// `run_model` runs the default (d); `run_model_with` runs the variant of its configuration, and
/// the paper's (c) also shapes A1 to the working length on the calibrated unit.
#[test]
fn a_canal_runs_the_variant_of_its_configuration() {
    let m = model("A1").unwrap();
    let d = run_model(m, 1, PtmSetup::Calibrated).unwrap();
    assert_eq!(d.variant, Variant::FeedForward);
    let mut config = m.surgery_config_with(1, PtmSetup::Calibrated);
    assert_eq!(config.variant, Variant::FeedForward);
    config.variant = Variant::Hybrid;
    let c = run_model_with(m, config).unwrap();
    assert_eq!(c.variant, Variant::Hybrid);
    assert_eq!(c.ptm, PtmSetup::Calibrated);
    assert!(
        c.reached_working_length && c.s2_violations == 0 && c.success,
        "{c:#?}"
    );
    // Not the same run: (c) and (d) command the robot differently.
    assert_ne!(c.max_lateral_force_n, d.max_lateral_force_n);
}

/// The procedure on a built PTM unit: calibrated, the controller holds the unit's calibration
/// (serial checked, F14); nominal, it holds none; a calibration without a built unit is refused.
#[test]
fn a_calibrated_procedure_gives_the_controller_the_unit_s_calibration() {
    let m = model("A2").unwrap();
    let cal = Surgery::new(m.surgery_config_with(2, PtmSetup::Calibrated)).unwrap();
    let cfg = cal.controller().config();
    let unit = cal.plant().ptm_unit().unwrap();
    let c = cfg.ptm_calibration.unwrap();
    assert_eq!(
        (cfg.ptm_unit_serial, c.serial),
        (Some(unit.serial()), unit.serial())
    );
    assert_eq!(cfg.geometry, c.geometry);
    assert!(c.residual_mm < 0.05, "{}", c.residual_mm);
    let nominal = Surgery::new(m.surgery_config_with(2, PtmSetup::Nominal)).unwrap();
    assert!(nominal.controller().config().ptm_calibration.is_none());
    assert!(nominal.plant().ptm_unit().is_some());
    let mut bad = m.surgery_config(2);
    bad.ptm_choice = endoctl::host::sim::ptm_bench::PtmChoice::Calibrated;
    assert!(matches!(
        Surgery::new(bad),
        Err(endoctl::host::sim::surgery::SimError::PtmCalibration(_))
    ));
}

/// F8 on the uncalibrated unit (docs/table-vi.md): A2, seed 2, read with Table I's geometry,
/// halts on patient speed 0.27 s into Insertion while the true patient moves at most 2.24 mm/s;
/// with the unit's calibration the same procedure passes that moment.
#[test]
fn f8_the_uncalibrated_unit_halts_falsely_on_patient_speed_and_the_calibrated_one_does_not() {
    let m = model("A2").unwrap();
    let run = |ptm| {
        let mut sim = Surgery::new(m.surgery_config_with(2, ptm)).unwrap();
        while !sim.done() && sim.time_s() < 2.0 {
            sim.step();
        }
        (sim.state(), sim.audit().last().map(|a| a.reason))
    };
    let (state, reason) = run(PtmSetup::Nominal);
    assert_eq!(state, State::Halted);
    assert_eq!(reason, Some(endoctl::workflow::Reason::PatientSpeed));
    let (state, _) = run(PtmSetup::Calibrated);
    assert!(state.is_automated(), "{state:?}");
}
