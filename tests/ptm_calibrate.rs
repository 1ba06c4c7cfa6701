//! The bench calibration of simulated PTM units (`examples/ptm_calibrate`): after calibration the
//! Table III combined error is at most 0.05 mm and at least 10 times smaller than before, and
//! the unit's calibration file reads back to the same calibration.
#![cfg(feature = "std")]
#![allow(clippy::unwrap_used, clippy::indexing_slicing)]

#[path = "../examples/ptm_calibrate/bench.rs"]
mod bench;

use endoctl::host::ptm_calibration_file::{from_toml, to_toml};
use endoctl::host::sim::ptm_accuracy::{TestProtocol, TrajectoryConfig};
use endoctl::ptm::calibration::CalibrationDate;

/// A shorter bench trajectory (20 s at 50 Hz, 1000 samples) for debug builds.
fn short() -> TrajectoryConfig {
    TrajectoryConfig {
        duration_s: 20.0,
        rate_hz: 50.0,
        ..TrajectoryConfig::default()
    }
}

/// A run of unit `serial` from `seed` on the short trajectory, 64 poses, the held test at every
/// 10th pose for 100 readings.
fn short_run(seed: u64, serial: u32) -> bench::Run {
    bench::Run {
        seed,
        serial,
        poses: bench::DEFAULT_POSES,
        date: CalibrationDate::new(2026, 12, 18).unwrap(),
        trajectory: short(),
        held: TestProtocol::held(10, 100),
    }
}

/// Seeds 1, 3 and 5. Not every unit meets the 10× part of the goal on this test: its after figure
/// has a floor of about 0.02–0.03 mm (single readings: the strings' noise, plus the unmodelled
/// cyclic term), so a unit that is already good before calibration (seed 10: 0.19 mm on the
/// default trajectory) improves 7× only (docs/ptm-calibration.md); see the held test below.
#[test]
fn calibration_meets_the_goal_for_three_units() {
    for seed in [1, 3, 5] {
        let o = bench::run(&short_run(seed, 1000 + seed as u32)).unwrap();
        let (b, a) = (o.before.figures, o.after.figures);
        assert!(o.calibration.converged, "seed {seed}");
        assert_eq!((o.after.refused, o.not_invertible), (0, 0), "seed {seed}");
        assert!(a.combined_mm <= 0.05, "seed {seed}: {a:?}");
        assert!(
            b.combined_mm >= 10.0 * a.combined_mm,
            "seed {seed}: before {b:?} after {a:?}"
        );
        // The residual is the potentiometers' noise (3.3 µm) plus the unmodelled cyclic term.
        assert!(o.calibration.residual_mm < 0.005, "seed {seed}");
        let back = from_toml(&to_toml(&o.unit)).unwrap();
        assert_eq!(back, o.unit);
        assert_eq!(back.serial, 1000 + seed as u32);
    }
}

/// Seed 10, the unit the single-reading test shows only 7× better: held at every 10th pose for
/// 100 averaged readings, the test sees below the strings' noise and the same calibration is
/// ≥ 10× better, and better than the single-reading figure says.
#[test]
fn the_held_test_shows_the_calibration_below_the_noise_floor() {
    let o = bench::run(&short_run(10, 1042)).unwrap();
    let (a, held) = (o.after.figures, o.after_held.figures);
    assert_eq!(o.after_held.samples, 100);
    assert!(held.combined_mm < 0.8 * a.combined_mm, "{held:?} {a:?}");
    assert!(o.held_improvement() >= 10.0, "{:?} {held:?}", o.before_held);
}

#[test]
fn civil_from_days_matches_known_dates() {
    assert_eq!(bench::civil_from_days(0), (1970, 1, 1));
    assert_eq!(bench::civil_from_days(11_016), (2000, 2, 29));
    assert_eq!(bench::civil_from_days(20_805), (2026, 12, 18));
    assert_eq!(bench::civil_from_days(-1), (1969, 12, 31));
}
