//! `TABLE_II` against the data file it was copied from (`data/control_params.toml`), and the f32 controller against the f64
//! one on the same inputs.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing
)]

use endoctl::control::params::TABLE_II;
use endoctl::control::{Hybrid, HybridConfig, HybridInput, Variant};
use endoctl::deflection::FileModel;
use endoctl::ft::Wrench;
use endoctl::nalgebra::{self, Isometry3, UnitQuaternion, Vector3};

fn toml_array(text: &str, key: &str) -> Vec<f64> {
    let line = text
        .lines()
        .find(|l| l.trim_start().starts_with(&format!("{key} =")))
        .unwrap_or_else(|| panic!("{key} missing"));
    let inner = line.split('[').nth(1).unwrap().split(']').next().unwrap();
    inner
        .split(',')
        .map(|x| x.trim().parse().unwrap())
        .collect()
}

#[test]
fn table_ii_matches_the_data_file() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/data/control_params.toml");
    let text = std::fs::read_to_string(path).unwrap();
    assert_eq!(toml_array(&text, "k_p"), TABLE_II.k_p);
    assert_eq!(toml_array(&text, "k_d"), TABLE_II.k_d);
    assert_eq!(toml_array(&text, "m_a"), TABLE_II.m_a);
    assert_eq!(toml_array(&text, "b_a"), TABLE_II.b_a);
    assert_eq!(toml_array(&text, "k_a"), TABLE_II.k_a);
    assert_eq!(toml_array(&text, "k_f"), TABLE_II.k_f);
}

#[test]
fn f32_controller_tracks_the_f64_one() {
    let file64 = FileModel::<f64>::protaper_s1();
    let file32 = FileModel::<f32>::protaper_s1();
    let mut h64 = Hybrid::new(HybridConfig::<f64>::table_ii(Variant::Hybrid)).unwrap();
    let mut h32 = Hybrid::new(HybridConfig::<f32>::table_ii(Variant::Hybrid)).unwrap();
    let p_d = Isometry3::translation(-10.0, 0.0, 0.0);
    let desired = Wrench::new(Vector3::new(0.0, 0.0, -0.2), Vector3::zeros());
    let mut worst: f64 = 0.0;
    for k in 0..1000 {
        let t = k as f64 / 500.0;
        let p_s = Isometry3::from_parts(
            (p_d.translation.vector
                + Vector3::new(0.5 * t.sin(), 0.3 * (0.7 * t).cos() - 0.3, 0.1 * t))
            .into(),
            UnitQuaternion::from_euler_angles(0.01 * t.sin(), -0.02 * t, 0.0),
        );
        let f = Vector3::new(-0.3 * (2.0 * t).sin(), 0.2, -0.15);
        let w = Wrench::new(f, Vector3::new(0.0, 0.0, 9.0).cross(&f));
        let o64 = h64
            .step(&HybridInput {
                pose: Some(&p_s),
                registered: Some(&p_d),
                wrench: &w,
                desired: &desired,
                file: &file64,
                feedforward: None,
            })
            .unwrap();
        let (p_s32, p_d32): (Isometry3<f32>, Isometry3<f32>) =
            (nalgebra::convert(p_s), nalgebra::convert(p_d));
        let (w32, d32): (Wrench<f32>, Wrench<f32>) = (
            Wrench::new(w.force.cast(), w.torque.cast()),
            Wrench::new(desired.force.cast(), desired.torque.cast()),
        );
        let o32 = h32
            .step(&HybridInput {
                pose: Some(&p_s32),
                registered: Some(&p_d32),
                wrench: &w32,
                desired: &d32,
                file: &file32,
                feedforward: None,
            })
            .unwrap();
        let diff = (o64.command - o32.command.cast::<f64>()).abs().max();
        worst = worst.max(diff);
    }
    // The pose error of poses ~10 mm from {B}'s origin carries f32 rounding of ~1e-6 mm.
    assert!(worst < 1e-3, "f32 and f64 commands differ by {worst}");
}
