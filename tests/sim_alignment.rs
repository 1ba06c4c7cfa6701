//! Seeded, short runs of the Table V experiment (`endoctl::host::sim::alignment`): the hybrid
//! controller tracks the moving patient, admittance only does not.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing)]

use endoctl::control::Variant;
use endoctl::host::sim::alignment::{AlignmentConfig, AlignmentResult, run};

fn short(variant: Variant, speed: f64, seed: u64) -> AlignmentResult {
    let mut c = AlignmentConfig::new(seed, variant, speed);
    c.settle_s = 1.5;
    c.duration_s = 8.0;
    c.skip_s = 2.0;
    run(&c).unwrap()
}

fn lateral(r: &AlignmentResult) -> f64 {
    r.e_mm[0].hypot(r.e_mm[1])
}

#[test]
fn hybrid_tracks_within_1_mm_at_2_5_mm_s_and_admittance_only_is_at_least_twice_worse() {
    let c = short(Variant::Hybrid, 2.5, 11);
    let a = short(Variant::AdmittanceOnly, 2.5, 11);
    assert_eq!((c.controller, a.controller), ('c', 'a'));
    assert_eq!(c.refused_ticks + a.refused_ticks, 0);
    // The file was inserted by the 0.2 N push and held there.
    assert!(c.inserted_depth_mm > 2.0, "{}", c.inserted_depth_mm);
    assert!((c.f_n[2] - 0.2).abs() < 0.03, "{:?}", c.f_n);
    // (c): within 1 mm on every axis (and at most 1 mm lateral at any time), 1.5° in rotation.
    assert!(c.e_mm.iter().all(|e| *e <= 1.0), "{:?}", c.e_mm);
    assert!(c.max_lateral_mm <= 1.0, "{}", c.max_lateral_mm);
    assert!(c.e_deg.iter().all(|e| *e <= 1.5), "{:?}", c.e_deg);
    // (a): worse by at least 2× in the lateral error, and it does not track rotation.
    assert!(
        lateral(&a) >= 2.0 * lateral(&c),
        "{} vs {}",
        lateral(&a),
        lateral(&c)
    );
    assert!(
        a.e_deg[0] > 2.0 * c.e_deg[0],
        "{:?} vs {:?}",
        a.e_deg,
        c.e_deg
    );
    // The hybrid needs less contact force to follow.
    assert!(c.f_n[0] + c.f_n[1] < a.f_n[0] + a.f_n[1]);
}

#[test]
fn the_same_seed_gives_identical_output_and_another_seed_does_not() {
    let mut c = AlignmentConfig::new(5, Variant::AdmittanceCompensator, 2.0);
    c.settle_s = 0.5;
    c.duration_s = 1.0;
    c.skip_s = 0.2;
    let x = run(&c).unwrap();
    let y = run(&c).unwrap();
    assert_eq!(x, y);
    c.seed = 6;
    let z = run(&c).unwrap();
    assert_ne!(x.trace, z.trace);
}

// Variant (d) on the realistic plant (a built PTM unit), both PTM choices: the feed-forward
// removes the PD's lag, so the lateral error and the spin error are well below (c)'s with the
// same PTM; the calibrated PTM's tracker runs without a refusal.
#[test]
fn feedforward_beats_hybrid_on_every_axis_on_the_realistic_plant() {
    use endoctl::host::sim::alignment::PtmChoice;
    for ptm in [PtmChoice::Nominal, PtmChoice::Calibrated] {
        let cell = |variant| {
            let mut c = AlignmentConfig::realistic(3, variant, 2.5, ptm);
            c.settle_s = 1.5;
            c.duration_s = 8.0;
            c.skip_s = 2.0;
            run(&c).unwrap()
        };
        let (c, d) = (cell(Variant::Hybrid), cell(Variant::FeedForward));
        assert_eq!((c.controller, d.controller, d.ptm), ('c', 'd', ptm));
        assert_eq!(c.refused_ticks + d.refused_ticks, 0);
        assert_eq!(d.calibration.is_some(), ptm == PtmChoice::Calibrated);
        assert!(
            lateral(&d) < 0.6 * lateral(&c),
            "{ptm:?}: {:?} vs {:?}",
            d.e_mm,
            c.e_mm
        );
        assert!(
            d.e_deg[2] < 0.5 * c.e_deg[2],
            "{:?} vs {:?}",
            d.e_deg,
            c.e_deg
        );
        // The offset leak bounds the vibration's walk (x, y, φ, ψ) and the admittance
        // feed-forward settles the push before the motion (z): every axis at or below half of
        // (c)'s (issue 17's goal; docs/feedforward.md).
        for i in 0..3 {
            assert!(
                d.e_mm[i] <= 0.5 * c.e_mm[i],
                "{ptm:?}: {:?} vs {:?}",
                d.e_mm,
                c.e_mm
            );
            assert!(
                d.e_deg[i] <= 0.5 * c.e_deg[i],
                "{ptm:?}: {:?} vs {:?}",
                d.e_deg,
                c.e_deg
            );
        }
        // No more contact force to follow.
        assert!(d.f_n[0] + d.f_n[1] <= c.f_n[0] + c.f_n[1] + 1e-3);
    }
}
