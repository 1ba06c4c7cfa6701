//! The paper's PTM accuracy test on the bench (Table III) in simulation: built PTM units
//! (`endoctl::host::sim::ptm_unit`, default error magnitudes) tracked with the NOMINAL Table I
//! geometry while the robot moves the PTM base through the workspace; the PTM-derived robot
//! pose is compared with the encoders' (`endoctl::host::sim::ptm_accuracy`, docs/ptm-accuracy.md).
//!
//! ```text
//! cargo run --release --example ptm_accuracy [-- --json] [--seed S] [--units N]
//! cargo run --release --example ptm_accuracy -- --help
//! ```
//!
//! Unit k (0-based) is drawn from stream 2k of the seed and read with the noise of stream
//! 2k + 1. With several units the figures are their mean, with the smallest and largest unit
//! beside them. `--json`: ONE object with `e_mm` [x, y, z], `combined_mm`, `e_deg` [x, y, z],
//! `combined_deg`, `max_mm`, `max_deg`, the paper's values under `paper`, `ratio` (sim /
//! paper, null where the paper gives no value), `seed`, `units`, `errors` (the magnitudes),
//! `spread` (`min` and `max` over the units), `per_unit`, `samples`, `refused`,
//! `max_excursion_mm` (the largest change of a nominal string from its start length). `--set
//! name=value` (repeatable) overrides one magnitude of `PtmUnitErrors::default()`.

// Fixed-size arrays indexed by constant positions; a host tool, not library code.
#![allow(clippy::indexing_slicing)]

use std::error::Error;

use clap::Parser;
use endoctl::host::rng::Noise;
use endoctl::host::sim::ptm_accuracy::{
    AccuracyReport, Figures, TABLE_III, TrajectoryConfig, accuracy, bench_trajectory,
};
use endoctl::host::sim::ptm_unit::{PtmUnit, PtmUnitErrors};
use endoctl::ptm::Geometry;
use serde_json::{Value, json};

mod common;
use common::round;

/// The paper's Table III (PTM accuracy on the bench) from simulated built units.
#[derive(Parser, Debug)]
#[command(long_about = None)]
struct Args {
    /// One JSON object instead of the table.
    #[arg(long)]
    json: bool,
    /// Seed of the units and of the noise.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Number of units drawn (their mean is reported).
    #[arg(long, default_value_t = 10)]
    units: u32,
    /// Override a magnitude of the default units, `name=value` with a field name of
    /// `PtmUnitErrors` (e.g. `anchor_sigma_mm=0.1`); repeatable.
    #[arg(long = "set", value_name = "NAME=VALUE")]
    set: Vec<String>,
}

/// `errors` with the `name=value` overrides applied.
fn apply(mut errors: PtmUnitErrors, set: &[String]) -> Result<PtmUnitErrors, Box<dyn Error>> {
    for s in set {
        let (name, value) = s
            .split_once('=')
            .ok_or_else(|| format!("not name=value: {s}"))?;
        let v: f64 = value.parse()?;
        let field = match name {
            "anchor_sigma_mm" => &mut errors.anchor_sigma_mm,
            "base_sigma_mm" => &mut errors.base_sigma_mm,
            "offset_sigma_mm" => &mut errors.offset_sigma_mm,
            "gain_sigma" => &mut errors.gain_sigma,
            "stretch_min" => &mut errors.stretch_min,
            "stretch_max" => &mut errors.stretch_max,
            "quadratic_sigma_per_mm" => &mut errors.quadratic_sigma_per_mm,
            "cyclic_mm" => &mut errors.cyclic_mm,
            "cyclic_period_mm" => &mut errors.cyclic_period_mm,
            "noise_mm" => &mut errors.noise_mm,
            _ => return Err(format!("no such magnitude: {name}").into()),
        };
        *field = v;
    }
    Ok(errors)
}

/// The figures in a fixed key order, with a value per key.
fn keyed(f: &Figures) -> [(&'static str, Vec<f64>); 6] {
    [
        ("e_mm", f.e_mm.to_vec()),
        ("combined_mm", vec![f.combined_mm]),
        ("max_mm", vec![f.max_mm]),
        ("e_deg", f.e_deg.to_vec()),
        ("combined_deg", vec![f.combined_deg]),
        ("max_deg", vec![f.max_deg]),
    ]
}

fn to_json(f: &Figures) -> Value {
    let mut m = serde_json::Map::new();
    for (k, v) in keyed(f) {
        let v: Vec<Value> = v
            .iter()
            .map(|x| {
                if x.is_finite() {
                    json!(round(*x, 4))
                } else {
                    Value::Null
                }
            })
            .collect();
        m.insert(
            k.into(),
            if v.len() == 1 {
                v[0].clone()
            } else {
                Value::Array(v)
            },
        );
    }
    Value::Object(m)
}

fn ratio(sim: &Figures, paper: &Figures) -> Figures {
    let r = |a: f64, b: f64| a / b;
    Figures {
        e_mm: [0, 1, 2].map(|i| r(sim.e_mm[i], paper.e_mm[i])),
        combined_mm: r(sim.combined_mm, paper.combined_mm),
        max_mm: r(sim.max_mm, paper.max_mm),
        e_deg: [0, 1, 2].map(|i| r(sim.e_deg[i], paper.e_deg[i])),
        combined_deg: r(sim.combined_deg, paper.combined_deg),
        max_deg: r(sim.max_deg, paper.max_deg),
    }
}

fn extreme(runs: &[Figures], pick: fn(f64, f64) -> f64) -> Figures {
    let mut out = runs.first().copied().unwrap_or(TABLE_III);
    for f in runs.iter().skip(1) {
        for i in 0..3 {
            out.e_mm[i] = pick(out.e_mm[i], f.e_mm[i]);
            out.e_deg[i] = pick(out.e_deg[i], f.e_deg[i]);
        }
        out.combined_mm = pick(out.combined_mm, f.combined_mm);
        out.max_mm = pick(out.max_mm, f.max_mm);
        out.combined_deg = pick(out.combined_deg, f.combined_deg);
        out.max_deg = pick(out.max_deg, f.max_deg);
    }
    out
}

fn main() -> Result<(), Box<dyn Error>> {
    let args = Args::parse();
    let g = Geometry::<f64>::posterior();
    let errors = apply(PtmUnitErrors::default(), &args.set)?;
    let trajectory = bench_trajectory(&TrajectoryConfig::default(), &g)
        .map_err(|e| format!("the trajectory leaves the stroke: {e:?}"))?;
    let mut reports: Vec<AccuracyReport> = Vec::new();
    for k in 0..args.units.max(1) {
        let mut draw = Noise::stream(args.seed, 2 * u64::from(k));
        let mut read = Noise::stream(args.seed, 2 * u64::from(k) + 1);
        let unit = PtmUnit::draw(&g, &errors, k, &mut draw);
        reports.push(accuracy(&unit, &g, |x| *x, &trajectory, &mut read)?);
    }
    let runs: Vec<Figures> = reports.iter().map(|r| r.figures).collect();
    let mean = Figures::mean(&runs);
    let (lo, hi) = (extreme(&runs, f64::min), extreme(&runs, f64::max));
    let samples: usize = reports.iter().map(|r| r.samples).sum();
    let refused: usize = reports.iter().map(|r| r.refused).sum();

    if args.json {
        let mut out = match to_json(&mean) {
            Value::Object(m) => m,
            _ => serde_json::Map::new(),
        };
        out.insert("paper".into(), to_json(&TABLE_III));
        out.insert("ratio".into(), to_json(&ratio(&mean, &TABLE_III)));
        out.insert("seed".into(), json!(args.seed));
        out.insert("units".into(), json!(args.units.max(1)));
        out.insert(
            "errors".into(),
            json!({
                "anchor_sigma_mm": errors.anchor_sigma_mm,
                "base_sigma_mm": errors.base_sigma_mm,
                "offset_sigma_mm": errors.offset_sigma_mm,
                "gain_sigma": errors.gain_sigma,
                "stretch_min": errors.stretch_min,
                "stretch_max": errors.stretch_max,
                "quadratic_sigma_per_mm": errors.quadratic_sigma_per_mm,
                "cyclic_mm": errors.cyclic_mm,
                "cyclic_period_mm": errors.cyclic_period_mm,
                "noise_mm": errors.noise_mm,
            }),
        );
        out.insert(
            "spread".into(),
            json!({ "min": to_json(&lo), "max": to_json(&hi) }),
        );
        out.insert(
            "per_unit".into(),
            Value::Array(runs.iter().map(to_json).collect()),
        );
        out.insert("samples".into(), json!(samples));
        out.insert("refused".into(), json!(refused));
        out.insert(
            "max_excursion_mm".into(),
            json!(round(trajectory.max_excursion_mm(&g), 3)),
        );
        println!("{}", Value::Object(out));
        return Ok(());
    }

    println!(
        "PTM accuracy on the bench (Table III): {} unit(s), seed {}, {} samples compared, {} refused, \
         strings within ±{:.2} mm of their start lengths",
        args.units.max(1),
        args.seed,
        samples,
        refused,
        trajectory.max_excursion_mm(&g)
    );
    println!(
        "{:<14} {:>9} {:>9} {:>7} {:>9} {:>9}",
        "figure", "sim", "paper", "ratio", "min", "max"
    );
    let paper = keyed(&TABLE_III);
    let (klo, khi) = (keyed(&lo), keyed(&hi));
    for (j, (name, v)) in keyed(&mean).iter().enumerate() {
        for (i, x) in v.iter().enumerate() {
            let label = if v.len() == 3 {
                format!("{name}[{}]", ["x", "y", "z"][i])
            } else {
                (*name).to_string()
            };
            let p = paper[j].1[i];
            let ratio = if p.is_finite() {
                format!("{:.2}", x / p)
            } else {
                "-".into()
            };
            let p = if p.is_finite() {
                format!("{p:.3}")
            } else {
                "-".into()
            };
            println!(
                "{label:<14} {x:>9.3} {p:>9} {ratio:>7} {:>9.3} {:>9.3}",
                klo[j].1[i], khi[j].1[i]
            );
        }
    }
    Ok(())
}
