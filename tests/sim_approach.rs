//! The approach limiter against the closed-loop simulation (docs/faults.md F12): after a
//! Reverse, the file used to re-enter the shaped canal at the admittance limit and its true tip
//! went up to 0.32 mm past the working length (seeds 1–20, file S2). Debug builds are slow, so
//! this runs two files (S1, then S2 with its Reverse) for two seeds; `docs/measurements.md`
//! has all 20 seeds in release.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing)]

use endoctl::host::sim::canal::PROTAPER;
use endoctl::host::sim::surgery::{Surgery, SurgeryConfig};
use endoctl::workflow::Reason;

fn s1_then_s2(seed: u64) -> SurgeryConfig {
    let mut c = SurgeryConfig::new(seed);
    c.files = vec![PROTAPER[0], PROTAPER[1]];
    c.max_time_s = 90.0;
    c.record_every = 1_000;
    c
}

#[test]
fn the_true_tip_stays_within_0_1_mm_of_the_working_length_after_a_reverse() {
    // Seeds whose S2 reverses (seed 2 stopped reversing once the approach limiter also bounded
    // the position target: its S2 now approaches more slowly).
    for seed in [1, 3] {
        let c = s1_then_s2(seed);
        let wl = c.working_length_mm;
        let mut sim = Surgery::new(c).unwrap();
        let s = sim.run(1e9, |_| {});
        assert!(s.success, "seed {seed}: {s:#?}");
        assert_eq!(s.files.len(), 2, "seed {seed}");
        let s2 = &s.files[1];
        // The scenario that overshot: S2 reverses, then re-enters the canal.
        assert!(s2.reverses >= 1, "seed {seed}: {s2:?}");
        assert!(
            sim.audit()
                .iter()
                .any(|a| a.file == 1 && a.reason == Reason::ReverseDone)
        );
        for f in &s.files {
            assert!(f.reached_working_length, "seed {seed}: {f:?}");
            // F12
            assert!(
                f.max_tip_depth_mm <= wl + 0.1,
                "seed {seed}: {} reached {} mm for a {wl} mm working length",
                f.file,
                f.max_tip_depth_mm
            );
        }
    }
}
