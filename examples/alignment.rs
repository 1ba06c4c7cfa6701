//! The paper's Table V from the simulation: the file statically inserted with 0.2 N while the
//! patient simulator runs the slanted circle (r = 20 mm, depth 20 mm, 5° roll/pitch/yaw), for the
//! three controllers (a) admittance only, (b) admittance + flexibility compensator, (c) hybrid
//! position/force, and endoctl's (d) = (c) + the patient-velocity feed-forward
//! (`docs/feedforward.md`), at 2.5, 2.0 and 1.5 mm/s (`endoctl::host::sim::alignment`), on the
//! realistic plant: the strings belong to a built PTM unit (`host::sim::ptm_unit`, drawn from the
//! seed).
//!
//! ```text
//! cargo run --release --example alignment [-- --json] [--seed N] [--seconds S | --quick] [--plot PATH]
//! cargo run --release --example alignment -- --help
//! ```
//!
//! Rows: (a), (b), (c), (d) with the nominal PTM (`ptm` = `nominal`: the tracker uses Table I's
//! geometry on the raw readings) and (c), (d) with the calibrated one (`calibrated`: the unit
//! calibrated on the bench first, `docs/ptm-calibration.md`), at each speed. Each cell is the
//! mean of the absolute value after the first 2 s of motion, over one full circle (or
//! `--seconds`; `--quick` is 4 s). The table prints the simulated value with the paper's mean
//! beside it (`sim / paper`; `-` where the paper has none: (d) and the calibrated PTM are not
//! the paper's), as CSV on stdout, then the goals of (d). The paper's values are the means of
//! `data/table_v.csv`, copied here as reference data. `--json`: one object per line with
//! `controller`, `ptm`, `speed_mm_s`, `e_mm`, `e_deg`, `f_n`, `tau_mnm`,
//! `max_lateral_error_mm`, `refused_ticks` and the paper's values under `paper` (`null` for (d)
//! and the calibrated rows). The plot (default `target/alignment.svg`) shows e_x and e_y over
//! time for (a) and (c) at 2.5 mm/s with the nominal PTM.

// Fixed-size arrays indexed by constant positions; a host tool, not library code.
#![allow(clippy::indexing_slicing)]

use std::error::Error;
use std::path::{Path, PathBuf};

use clap::Parser;
use endoctl::control::Variant;
use endoctl::host::sim::alignment::{AlignmentConfig, AlignmentResult, PtmChoice, run};
use endoctl::host::sim::bench::{BenchParams, TABLE_V_PAPER as PAPER};
use plotters::prelude::*;
use serde::Serialize;

mod common;
use common::plot::{self, Layout};
use common::{round, round_all};

/// Table V of the paper from the simulation: three controllers at three speeds.
#[derive(Parser, Debug)]
#[command(long_about = None)]
struct Args {
    /// One JSON object per line instead of the table.
    #[arg(long)]
    json: bool,
    /// Seed of the simulation.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Seconds of motion per cell (default: one full circle).
    #[arg(long, value_name = "S", conflicts_with = "quick")]
    seconds: Option<f64>,
    /// A short run for CI: 4 s of motion per cell.
    #[arg(long)]
    quick: bool,
    /// Where to write the plot (default `target/alignment.svg`).
    #[arg(long, value_name = "PATH")]
    plot: Option<PathBuf>,
    /// The plant's contact, pivot, spin and vibration: `bench` (identified from the paper's (a)
    /// rows, docs/table-v-bench.md) or `soft` (the simulation's first plant). The PTM is a built
    /// unit in both.
    #[arg(long, value_enum, default_value_t = Plant::Bench)]
    plant: Plant,
}

/// `--plant`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum Plant {
    Bench,
    Soft,
}

/// The four groups of a Table V row: e (mm), e (deg), f (N), τ (mN·m), each x, y, z.
#[derive(Serialize)]
struct Groups {
    e_mm: [f64; 3],
    e_deg: [f64; 3],
    f_n: [f64; 3],
    tau_mnm: [f64; 3],
}

impl Groups {
    /// The twelve values in Table V's order, rounded to 4 decimals.
    fn new(v: &[f64; 12]) -> Self {
        let group = |i: usize| round_all([v[i], v[i + 1], v[i + 2]], 4);
        Self {
            e_mm: group(0),
            e_deg: group(3),
            f_n: group(6),
            tau_mnm: group(9),
        }
    }
}

/// One line of `--json`: a cell of Table V, simulated, with the paper's values (`null` where
/// the paper has none).
#[derive(Serialize)]
struct Row {
    controller: char,
    ptm: &'static str,
    speed_mm_s: f64,
    #[serde(flatten)]
    sim: Groups,
    max_lateral_error_mm: f64,
    refused_ticks: u64,
    paper: Option<Groups>,
}

/// The rows at each speed: controller and PTM.
const ROWS: [(char, PtmChoice); 6] = [
    ('a', PtmChoice::Nominal),
    ('b', PtmChoice::Nominal),
    ('c', PtmChoice::Nominal),
    ('d', PtmChoice::Nominal),
    ('c', PtmChoice::Calibrated),
    ('d', PtmChoice::Calibrated),
];

/// How much higher a mean contact force of (d) may be than (c)'s and still count as "no
/// higher", N: a tenth of the Mini40's 0.01 N resolution.
const FORCE_TOLERANCE_N: f64 = 0.001;

/// The speeds, mm/s.
const SPEEDS: [f64; 3] = [2.5, 2.0, 1.5];

/// The paper's values of a nominal-PTM row of (a)–(c).
fn paper(controller: char, ptm: PtmChoice, speed: f64) -> Option<[f64; 12]> {
    if ptm != PtmChoice::Nominal {
        return None;
    }
    PAPER
        .iter()
        .find(|(c, s, _)| *c == controller && *s == speed)
        .map(|(_, _, v)| *v)
}

/// The goals of (d) (docs/feedforward.md) at one speed, printed after the table: per axis the
/// ratios (d)/(c) with the same PTM and calibrated (d) / nominal (c), and the forces.
fn goals(results: &[(AlignmentResult, Option<[f64; 12]>)]) -> Vec<String> {
    let find = |c: char, p: PtmChoice, s: f64| {
        results
            .iter()
            .find(|(r, _)| r.controller == c && r.ptm == p && r.speed_mm_s == s)
            .map(|(r, _)| values(r))
    };
    let mut lines = Vec::new();
    let mut all = (true, true, true);
    for speed in SPEEDS {
        let (Some(cn), Some(dn), Some(cc), Some(dc)) = (
            find('c', PtmChoice::Nominal, speed),
            find('d', PtmChoice::Nominal, speed),
            find('c', PtmChoice::Calibrated, speed),
            find('d', PtmChoice::Calibrated, speed),
        ) else {
            continue;
        };
        let ratio = |a: &[f64; 12], b: &[f64; 12]| -> Vec<f64> {
            (0..6).map(|i| a[i] / b[i].max(1e-12)).collect()
        };
        let fmt = |v: &[f64]| {
            v.iter()
                .map(|x| format!("{x:.2}"))
                .collect::<Vec<_>>()
                .join(" ")
        };
        let whole = ratio(&dc, &cn);
        let same_n = ratio(&dn, &cn);
        let same_c = ratio(&dc, &cc);
        let half = whole.iter().all(|x| *x <= 0.5);
        let below = same_n.iter().chain(&same_c).all(|x| *x < 1.0);
        let lateral = |v: &[f64; 12]| (v[6] * v[6] + v[7] * v[7]).sqrt();
        // Mean |f| per axis, within a tenth of the sensor's 0.01 N resolution (the lateral means
        // are the sensor's noise floor, about 0.004 N, in every (c) and (d) row).
        let forces = (0..3).all(|i| {
            dn[6 + i] <= cn[6 + i] + FORCE_TOLERANCE_N && dc[6 + i] <= cc[6 + i] + FORCE_TOLERANCE_N
        });
        all = (all.0 && half, all.1 && below, all.2 && forces);
        lines.push(format!(
            "{speed} mm/s: calibrated (d) / nominal (c) per axis x y z phi psi theta: {} ({}); \
             (d)/(c) nominal: {}; (d)/(c) calibrated: {} ({}); mean |f| x y z (c) -> (d) nominal \
             {:.3} {:.3} {:.3} -> {:.3} {:.3} {:.3}, calibrated {:.3} {:.3} {:.3} -> {:.3} {:.3} {:.3}, \
             lateral {:.3} -> {:.3} ({})",
            fmt(&whole),
            if half { "<= 1/2: met" } else { "<= 1/2: MISSED" },
            fmt(&same_n),
            fmt(&same_c),
            if below { "below: met" } else { "below: MISSED" },
            cn[6], cn[7], cn[8], dn[6], dn[7], dn[8], cc[6], cc[7], cc[8], dc[6], dc[7], dc[8],
            lateral(&cn),
            lateral(&dc),
            if forces { "no higher: met" } else { "no higher: MISSED" },
        ));
    }
    lines.push(format!(
        "goals of (d): whole system <= 1/2 of nominal (c) {}; (d) below (c) with the same PTM {}; forces no higher {}",
        if all.0 { "met" } else { "MISSED" },
        if all.1 { "met" } else { "MISSED" },
        if all.2 { "met" } else { "MISSED" },
    ));
    lines
}

fn values(r: &AlignmentResult) -> [f64; 12] {
    let mut v = [0.0; 12];
    for (i, x) in r
        .e_mm
        .iter()
        .chain(&r.e_deg)
        .chain(&r.f_n)
        .chain(&r.tau_mnm)
        .enumerate()
    {
        v[i] = *x;
    }
    v
}

fn plot(path: &Path, a: &AlignmentResult, c: &AlignmentResult) -> Result<(), Box<dyn Error>> {
    let t_end = a.trace.last().map_or(1.0, |s| s.t_s).max(1.0);
    let root = plot::canvas(path, (1200, 500))?;
    let mut chart = plot::chart(
        &root,
        Layout::new(18, 12, 35, 50),
        "Table V at 2.5 mm/s: lateral error e_x, e_y in {F} — (a) admittance only vs (c) hybrid",
        (0.0..t_end, "t (s)"),
        (-3.0..3.0, "error (mm)"),
    )?;
    let series = [
        (a, 0, RED, "(a) e_x"),
        (a, 1, MAGENTA, "(a) e_y"),
        (c, 0, BLUE, "(c) e_x"),
        (c, 1, GREEN, "(c) e_y"),
    ];
    for (r, i, color, name) in series {
        let points = r.trace.iter().map(|s| (s.t_s, s.error[i]));
        plot::line(&mut chart, points, color, name)?;
    }
    plot::legend(&mut chart, SeriesLabelPosition::MiddleRight, 0.85)?;
    root.present()?;
    Ok(())
}

fn main() -> Result<(), Box<dyn Error>> {
    let args = Args::parse();
    let json = args.json;
    let seed = args.seed;
    let plot_path = match args.plot {
        Some(p) => p,
        None => {
            std::fs::create_dir_all("target")?;
            PathBuf::from("target/alignment.svg")
        }
    };
    let wall = std::time::Instant::now();
    let mut results = Vec::new();
    let mut simulated = 0.0;
    let seconds = if args.quick { Some(4.0) } else { args.seconds };
    for speed in SPEEDS {
        for (label, ptm) in ROWS {
            let variant = Variant::from_label(label).ok_or("bad label")?;
            let mut config = AlignmentConfig::realistic(seed, variant, speed, ptm);
            if args.plant == Plant::Soft {
                config.apply_bench(&BenchParams::soft());
            }
            if let Some(s) = seconds {
                config.duration_s = s;
                config.skip_s = config.skip_s.min(0.5 * s);
            }
            simulated += config.settle_s + config.duration_s;
            let r = run(&config)?;
            results.push((r, paper(label, ptm, speed)));
        }
    }
    let wall_s = wall.elapsed().as_secs_f64();
    if json {
        for (r, paper) in &results {
            let row = Row {
                controller: r.controller,
                ptm: r.ptm.label(),
                speed_mm_s: r.speed_mm_s,
                sim: Groups::new(&values(r)),
                max_lateral_error_mm: round(r.max_lateral_mm, 4),
                refused_ticks: r.refused_ticks,
                paper: paper.as_ref().map(Groups::new),
            };
            println!("{}", serde_json::to_string(&row)?);
        }
    } else {
        println!(
            "Table V on the realistic plant (a built PTM unit), simulated / paper (means of |x| after \
             the first 2 s of motion; seed {seed}; '-': no paper value)"
        );
        let mut table = csv::Writer::from_writer(std::io::stdout());
        table.write_record([
            "controller",
            "ptm",
            "speed_mm_s",
            "e_x",
            "e_y",
            "e_z",
            "e_phi",
            "e_psi",
            "e_theta",
            "f_x",
            "f_y",
            "f_z",
            "tau_x",
            "tau_y",
            "tau_z",
        ])?;
        for (r, paper) in &results {
            let v = values(r);
            let cells = v.iter().enumerate().map(|(i, s)| match paper {
                Some(p) if (6..9).contains(&i) => format!("{s:.2}/{:.2}", p[i]),
                Some(p) => format!("{s:.2}/{:.1}", p[i]),
                None if (6..9).contains(&i) => format!("{s:.3}/-"),
                None => format!("{s:.3}/-"),
            });
            let mut record = vec![
                r.controller.to_string(),
                r.ptm.label().to_string(),
                r.speed_mm_s.to_string(),
            ];
            record.extend(cells);
            table.write_record(&record)?;
        }
        table.flush()?;
        println!(
            "units: e mm and degrees, f N, tau mN·m; {simulated:.0} s simulated in {wall_s:.2} s wall ({:.0}× real time)",
            simulated / wall_s
        );
        for line in goals(&results) {
            println!("{line}");
        }
    }
    let find = |c: char| {
        results
            .iter()
            .find(|(r, _)| r.controller == c && r.ptm == PtmChoice::Nominal && r.speed_mm_s == 2.5)
            .map(|(r, _)| r)
    };
    if let (Some(a), Some(c)) = (find('a'), find('c')) {
        plot(&plot_path, a, c)?;
        if !json {
            println!("plot: {}", plot_path.display());
        }
    }
    Ok(())
}
