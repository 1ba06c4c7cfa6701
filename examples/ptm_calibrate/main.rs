//! The bench calibration of one simulated PTM unit (docs/ptm-calibration.md): a unit drawn with
//! the realistic errors of `endoctl::host::sim::ptm_unit`, calibrated from greedily chosen base
//! poses (`endoctl::ptm::calibration`), then the paper's Table III bench test of the same unit
//! before (nominal geometry, raw readings) and after (calibrated geometry, corrected readings).
//!
//! ```text
//! cargo run --release --example ptm_calibrate -- --seed S [--json] [--poses N] [--serial 1042]
//!     [--date YYYY-MM-DD] [--out FILE.toml]
//! ```
//!
//! `--json`: ONE object with `poses`, `seed`, `serial`, `before_mm`, `after_mm` (combined: the
//! mean 3-D error, mm), `before_deg`, `after_deg`, `improvement` (before_mm / after_mm),
//! `residual_mm`, `before_e_mm`, `after_e_mm`, `before_e_deg`, `after_e_deg` ([x, y, z]),
//! `observability`, `converged`, `refused` (samples the tracker refused after calibration),
//! `not_invertible`, `goal`, and `held` (the same test with every 100th pose held for 100
//! averaged readings, which the strings' noise does not floor: `before_mm`, `after_mm`,
//! `improvement`, `before_deg`, `after_deg`, `poses`). `--out` writes the calibration file.

// Fixed-size arrays indexed by constant positions; a host tool, not library code.
#![allow(clippy::indexing_slicing)]

use std::error::Error;

use clap::Parser;
use endoctl::host::ptm_calibration_file::to_toml;
use endoctl::host::sim::ptm_accuracy::TrajectoryConfig;
use endoctl::ptm::calibration::CalibrationDate;
use serde_json::json;

mod bench;
#[path = "../common/mod.rs"]
mod common;
use common::round;

/// The goal of the calibration: combined error after, mm, at most ...
const AFTER_MM_MAX: f64 = 0.05;
/// ... and at least this many times better than before.
const IMPROVEMENT_MIN: f64 = 10.0;

/// Calibrates one simulated PTM unit on the bench and runs the Table III test before and after.
#[derive(Parser, Debug)]
#[command(long_about = None)]
struct Args {
    /// Seed of the unit, the poses and the noise.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// One JSON object instead of the summary.
    #[arg(long)]
    json: bool,
    /// Calibration poses (greedily chosen from 1000 candidates).
    #[arg(long, default_value_t = bench::DEFAULT_POSES)]
    poses: usize,
    /// The unit's serial number.
    #[arg(long, default_value_t = 1042)]
    serial: u32,
    /// The calibration's date, YYYY-MM-DD (default: today, UTC).
    #[arg(long)]
    date: Option<String>,
    /// Write the calibration file (TOML) here.
    #[arg(long)]
    out: Option<std::path::PathBuf>,
}

fn parse_date(s: &str) -> Option<CalibrationDate> {
    let mut it = s.split('-');
    let (y, m, d) = (it.next()?, it.next()?, it.next()?);
    if it.next().is_some() || y.len() != 4 || m.len() != 2 || d.len() != 2 {
        return None;
    }
    CalibrationDate::new(y.parse().ok()?, m.parse().ok()?, d.parse().ok()?)
}

fn r3(v: [f64; 3]) -> [f64; 3] {
    v.map(|x| round(x, 4))
}

fn main() -> Result<(), Box<dyn Error>> {
    let args = Args::parse();
    let date = match &args.date {
        Some(s) => parse_date(s).ok_or_else(|| format!("not a date YYYY-MM-DD: {s}"))?,
        None => bench::today().ok_or("the system clock gives no date")?,
    };
    let run = bench::Run {
        seed: args.seed,
        serial: args.serial,
        poses: args.poses,
        date,
        trajectory: TrajectoryConfig::default(),
        held: bench::HELD,
    };
    let o = bench::run(&run)?;
    if let Some(path) = &args.out {
        std::fs::write(path, to_toml(&o.unit))?;
    }
    let (b, a) = (o.before.figures, o.after.figures);
    let improvement = o.improvement();
    let met = a.combined_mm <= AFTER_MM_MAX && improvement >= IMPROVEMENT_MIN;
    if args.json {
        let v = json!({
            "poses": o.unit.poses,
            "seed": args.seed,
            "serial": args.serial,
            "before_mm": round(b.combined_mm, 4),
            "after_mm": round(a.combined_mm, 4),
            "before_deg": round(b.combined_deg, 4),
            "after_deg": round(a.combined_deg, 4),
            "improvement": round(improvement, 2),
            "residual_mm": round(o.calibration.residual_mm, 5),
            "before_e_mm": r3(b.e_mm),
            "after_e_mm": r3(a.e_mm),
            "before_e_deg": r3(b.e_deg),
            "after_e_deg": r3(a.e_deg),
            "observability": o.observability,
            "converged": o.calibration.converged,
            "refused": o.after.refused,
            "not_invertible": o.not_invertible,
            "goal": {"after_mm_max": AFTER_MM_MAX, "improvement_min": IMPROVEMENT_MIN, "met": met},
            "held": {
                "pose_every": bench::HELD.pose_every,
                "readings_per_pose": bench::HELD.readings_per_pose,
                "poses": o.after_held.samples,
                "before_mm": round(o.before_held.figures.combined_mm, 4),
                "after_mm": round(o.after_held.figures.combined_mm, 4),
                "before_deg": round(o.before_held.figures.combined_deg, 4),
                "after_deg": round(o.after_held.figures.combined_deg, 4),
                "improvement": round(o.held_improvement(), 2),
            },
        });
        println!("{v}");
        return Ok(());
    }
    println!(
        "PTM unit {} (seed {}) calibrated {} from {} poses: residual {:.4} mm, criterion {:.2e}, {}",
        args.serial,
        args.seed,
        date,
        o.unit.poses,
        o.calibration.residual_mm,
        o.observability,
        if o.calibration.converged {
            "converged"
        } else {
            "NOT converged"
        }
    );
    println!("{:<14} {:>9} {:>9}", "Table III", "before", "after");
    for (name, x, y) in [
        ("e_mm[x]", b.e_mm[0], a.e_mm[0]),
        ("e_mm[y]", b.e_mm[1], a.e_mm[1]),
        ("e_mm[z]", b.e_mm[2], a.e_mm[2]),
        ("combined_mm", b.combined_mm, a.combined_mm),
        ("max_mm", b.max_mm, a.max_mm),
        ("e_deg[x]", b.e_deg[0], a.e_deg[0]),
        ("e_deg[y]", b.e_deg[1], a.e_deg[1]),
        ("e_deg[z]", b.e_deg[2], a.e_deg[2]),
        ("combined_deg", b.combined_deg, a.combined_deg),
        ("max_deg", b.max_deg, a.max_deg),
    ] {
        println!("{name:<14} {x:>9.4} {y:>9.4}");
    }
    println!(
        "improvement {improvement:.1}x; goal (after <= {AFTER_MM_MAX} mm, >= {IMPROVEMENT_MIN}x) {}; \
         {} samples refused after calibration ({} not invertible)",
        if met { "met" } else { "NOT met" },
        o.after.refused,
        o.not_invertible
    );
    println!(
        "held test (every {}th pose, {} readings averaged): before {:.4} mm, after {:.4} mm, \
         {:.1}x; {:.4}° -> {:.4}°",
        bench::HELD.pose_every,
        bench::HELD.readings_per_pose,
        o.before_held.figures.combined_mm,
        o.after_held.figures.combined_mm,
        o.held_improvement(),
        o.before_held.figures.combined_deg,
        o.after_held.figures.combined_deg
    );
    Ok(())
}
