//! The Table V bench (`endoctl::host::sim::bench`): its constants reach the plant, the runout and
//! the vibration load the F/T sensor the way the module docs say, and the identified bench is
//! closer to the paper's (a) rows than the soft plant.
#![cfg(feature = "std")]
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing)]

use endoctl::control::Variant;
use endoctl::host::rng::Noise;
use endoctl::host::sim::FILE_TIP_MM;
use endoctl::host::sim::bench::{BenchParams, TABLE_V_PAPER, cells, cost, paper_cells, run_cell};
use endoctl::host::sim::canal::{Canal, CanalSpec, ContactConfig, PROTAPER};
use endoctl::nalgebra::Isometry3;

#[test]
fn the_paper_table_is_data_table_v() {
    let text = include_str!("../data/table_v.csv");
    let mut rows = 0;
    for line in text
        .lines()
        .filter(|l| !l.starts_with('#') && !l.starts_with("controller"))
    {
        let mut it = line.split(',');
        let label = it.next().and_then(|c| c.chars().next()).unwrap();
        let speed: f64 = it.next().unwrap().parse().unwrap();
        let means: Vec<f64> = it
            .map(|c| c.split('±').next().unwrap().parse().unwrap())
            .collect();
        assert_eq!(paper_cells(label, speed).unwrap().to_vec(), means, "{line}");
        rows += 1;
    }
    assert_eq!(rows, TABLE_V_PAPER.len());
}

#[test]
fn runout_turns_the_lateral_force_with_the_spin() {
    let config = ContactConfig {
        runout_mm: 0.2,
        ..ContactConfig::default()
    };
    let mut straight = CanalSpec::training();
    straight.curve_radius_mm = f64::INFINITY;
    let mut canal = Canal::new(straight, config, &mut Noise::new(3));
    let pose = Isometry3::translation(0.0, 0.0, 7.0 - FILE_TIP_MM);
    let s1 = PROTAPER[0];
    let a = canal.contact(&s1, &pose, 150.0).wrench.force;
    canal.advance_spin(150.0, 0.1); // a quarter turn
    let b = canal.contact(&s1, &pose, 150.0).wrench.force;
    assert!(a.xy().norm() > 0.01, "{a:?}");
    // The runout points along +x of {F} at phase 0: the wall pushes the file back along −x.
    assert!(a.x < 0.0 && a.y.abs() < 1e-9, "{a:?}");
    // A quarter turn later the lateral force points a quarter turn on, with the same size.
    assert!(
        a.xy().dot(&b.xy()).abs() < 0.05 * a.xy().norm_squared(),
        "{a:?} {b:?}"
    );
    assert!((a.xy().norm() - b.xy().norm()).abs() < 0.05 * a.xy().norm());
    // Without runout a centred file has no lateral force at any phase.
    let mut true_file = Canal::new(straight, ContactConfig::default(), &mut Noise::new(3));
    true_file.advance_spin(150.0, 0.1);
    let centred = true_file.contact(&s1, &pose, 150.0).wrench.force;
    assert!(centred.xy().norm() < 1e-9, "{centred:?}");
}

#[test]
fn the_bench_constants_reach_the_plant() {
    let soft = BenchParams::soft();
    let mut vibrating = soft;
    vibrating.vibration_n = 0.2;
    vibrating.vibration_lever_mm = 10.0;
    let quiet = cells(&run_cell(&soft, Variant::Hybrid, 2.5, Some(3.0), 1).unwrap());
    let loud = cells(&run_cell(&vibrating, Variant::Hybrid, 2.5, Some(3.0), 1).unwrap());
    // f_x and τ_y grow with a 0.2 N vibration 10 mm below {F}: E|N(0, σ)| = 0.8 σ.
    assert!(loud[6] > quiet[6] + 0.1, "{quiet:?} {loud:?}");
    assert!(loud[10] > quiet[10] + 1.0, "{quiet:?} {loud:?}");
    // The axial force is the 0.2 N push in both.
    assert!((loud[8] - 0.2).abs() < 0.03 && (quiet[8] - 0.2).abs() < 0.03);
}

#[test]
fn the_identified_bench_is_closer_to_the_a_rows_than_the_soft_plant() {
    let seconds = Some(20.0);
    let soft = cost(&BenchParams::soft(), seconds, 1);
    let identified = cost(&BenchParams::identified(), seconds, 1);
    assert!(identified.is_finite() && soft.is_finite());
    assert!(
        identified < 0.6 * soft,
        "identified {identified}, soft {soft}"
    );
}

#[test]
fn each_platform_rotation_is_its_sinusoid_at_its_phase() {
    use endoctl::host::sim::patient::Motion;
    let phases = [97.0, 300.0, 15.0];
    // Pivot at the entrance: the rotation is the platform's roll, pitch, yaw exactly.
    let m = Motion::table_v_bench(2.5, 0.0, phases);
    let w = 2.5 / 20.0; // rad/s on the 20 mm circle
    let a = 5.0_f64.to_radians();
    for k in 0..50 {
        let t = 1.3 * f64::from(k);
        let (roll, pitch, yaw) = m.offset(t).rotation.euler_angles();
        for (got, phase) in [roll, pitch, yaw].into_iter().zip(phases) {
            let alpha = phase.to_radians();
            let want = a * ((w * t + alpha).sin() - alpha.sin());
            assert!((got - want).abs() < 1e-12, "t {t}: {got} vs {want}");
        }
    }
    // The paper-agnostic default is 0, 120°, 240°.
    assert_eq!(
        Motion::table_v_bench(2.5, 30.0, [0.0, 120.0, 240.0]),
        Motion::table_v(2.5)
    );
}

#[test]
fn the_platform_phases_set_how_much_the_file_rolls_in_a() {
    // In (a) the file turns with the torque of the wall force that makes it follow the circle;
    // the identified phases and the first identification's (0, 120°, 240°) give different e_φ.
    let identified = BenchParams::identified();
    let mut first = identified;
    first.rotation_phase_deg = [0.0, 120.0, 240.0];
    let e_phi = |b: &BenchParams| {
        cells(&run_cell(b, Variant::AdmittanceOnly, 2.5, Some(20.0), 1).unwrap())[3]
    };
    let (a, b) = (e_phi(&identified), e_phi(&first));
    assert!(a.is_finite() && b.is_finite());
    assert!((a - b).abs() > 0.2 * a.min(b), "identified {a}, first {b}");
}
