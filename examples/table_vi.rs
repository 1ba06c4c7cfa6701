//! The paper's Table VI from the simulation: ten canal models — acrylic blocks A1–A5 (files S1,
//! S2, F1) and resin teeth B1–B5 (S1, S2, F1, F2, F3) — each shaped to its working length by the
//! whole simulated procedure under Table VI's patient motion (`endoctl::host::sim::table_vi`,
//! docs/table-vi.md).
//!
//! ```text
//! cargo run --release --example table_vi [-- --json] [--seed N] [--models A1,B1] [--quick]
//!     [--ptm calibrated|nominal|exact] [--variant c|d] [--csv PATH] [--check]
//! cargo run --release --example table_vi -- --help
//! ```
//!
//! - stdout: a table, each figure as `sim / paper`; with `--json` one object per canal per line
//!   (`model`, `files`, `time_s`, `volume_ratio`, `length_change_mm`, `reached_working_length`,
//!   `max_lateral_force_n`, `max_axial_torque_mnm`, `s2_violations`, more, and the paper's row
//!   under `paper`).
//! - stderr: the goals (all reach the working length, no S2 violation, length change within
//!   ±0.4 mm, volume ratio within 1.1–3.8×), each MET or MISSED.
//! - `PATH` (default `target/table_vi.csv`): the simulated values beside the paper's.
//! - `--ptm` (default `calibrated`): the PTM the procedure is measured with: a built unit
//!   calibrated on the bench (the station with the unit's calibration file), the same unit read
//!   with Table I's geometry (`nominal`, the paper's PTM), or exact strings (`exact`, the plant
//!   before the built unit).
//! - `--variant` (default `d`): the controller variant ((c) is the paper's hybrid).
//! - `--quick`: A1 and B1 only (CI). `--check`: exit status 1 if a canal run missed the working
//!   length or had an S2 violation.

use std::error::Error;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use clap::Parser;
use endoctl::control::Variant;
use endoctl::host::sim::surgery::PtmSetup;
use endoctl::host::sim::table_vi::{
    CanalResult, Goals, PaperRow, TABLE_VI_MODELS, TableViModel, model, run_model_with,
};
use rayon::prelude::*;
use serde::Serialize;

mod common;
use common::{parse_ptm, parse_variant, round};

/// Table VI of the paper from the simulation: ten canals shaped to their working length.
#[derive(Parser, Debug)]
#[command(long_about = None)]
struct Args {
    /// One JSON object per canal per line instead of the table.
    #[arg(long)]
    json: bool,
    /// Seed of the patient motion, the canal hardness and the sensor noise.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Only these models, comma-separated (e.g. `A1,B1`).
    #[arg(long, value_name = "LIST", value_delimiter = ',')]
    models: Vec<String>,
    /// The PTM: `calibrated` (a built unit with its bench calibration), `nominal` (the same
    /// unit with Table I's geometry) or `exact` (exact strings).
    #[arg(long, default_value = "calibrated", value_parser = parse_ptm)]
    ptm: PtmSetup,
    /// The controller variant: c (the paper's hybrid) or d (c + the feed-forward of
    /// docs/feedforward.md; the default); a and b run too.
    #[arg(long, value_name = "V", default_value_t = 'd', value_parser = parse_variant)]
    variant: char,
    /// A1 and B1 only (the short form CI runs).
    #[arg(long)]
    quick: bool,
    /// Where to write the CSV of simulated values beside the paper's.
    #[arg(long, value_name = "PATH", default_value = "target/table_vi.csv")]
    csv: PathBuf,
    /// Exit status 1 if a canal missed the working length or had an S2 violation.
    #[arg(long)]
    check: bool,
}

#[derive(Serialize)]
struct Paper {
    volume_before_mm3: f64,
    volume_after_mm3: f64,
    volume_ratio: f64,
    length_before_mm: f64,
    length_after_mm: f64,
    length_change_mm: f64,
    success: bool,
}

#[derive(Serialize)]
struct Line {
    model: &'static str,
    ptm: &'static str,
    variant: String,
    files: Vec<&'static str>,
    time_s: f64,
    volume_ratio: f64,
    length_change_mm: f64,
    reached_working_length: bool,
    max_lateral_force_n: f64,
    max_axial_torque_mnm: f64,
    s2_violations: u64,
    volume_before_mm3: f64,
    volume_after_mm3: f64,
    length_before_mm: f64,
    length_after_mm: f64,
    working_length_mm: f64,
    deepest_tip_mm: f64,
    deepest_tip_per_file_mm: Vec<f64>,
    reverses: u32,
    success: bool,
    final_state: String,
    fault: Option<String>,
    seed: u64,
    paper: Paper,
}

fn paper(p: &PaperRow) -> Paper {
    Paper {
        volume_before_mm3: p.volume_before_mm3,
        volume_after_mm3: p.volume_after_mm3,
        volume_ratio: p.enlarge_ratio,
        length_before_mm: p.length_before_mm,
        length_after_mm: p.length_after_mm,
        length_change_mm: round(p.length_after_mm - p.length_before_mm, 2),
        success: p.success,
    }
}

fn line(r: &CanalResult, seed: u64) -> Line {
    Line {
        model: r.model,
        ptm: r.ptm.label(),
        variant: r.variant.label().to_string(),
        files: r.files.clone(),
        time_s: round(r.time_s, 1),
        volume_ratio: round(r.volume_ratio, 2),
        length_change_mm: round(r.length_change_mm, 2),
        reached_working_length: r.reached_working_length,
        max_lateral_force_n: round(r.max_lateral_force_n, 3),
        max_axial_torque_mnm: round(r.max_axial_torque_mnm, 2),
        s2_violations: r.s2_violations,
        volume_before_mm3: round(r.volume_before_mm3, 2),
        volume_after_mm3: round(r.volume_after_mm3, 2),
        length_before_mm: round(r.length_before_mm, 2),
        length_after_mm: round(r.length_after_mm, 2),
        working_length_mm: round(r.working_length_mm, 2),
        deepest_tip_mm: round(r.deepest_tip_mm, 2),
        deepest_tip_per_file_mm: r
            .deepest_tip_per_file_mm
            .iter()
            .map(|&x| round(x, 2))
            .collect(),
        reverses: r.reverses,
        success: r.success,
        final_state: r.final_state.to_string(),
        fault: r.fault.map(|f| f.to_string()),
        seed,
        paper: paper(&r.paper),
    }
}

fn selected(args: &Args) -> Result<Vec<&'static TableViModel>, String> {
    let names: Vec<String> = if args.quick {
        vec!["A1".into(), "B1".into()]
    } else {
        args.models.clone()
    };
    if names.is_empty() {
        return Ok(TABLE_VI_MODELS.iter().collect());
    }
    names
        .iter()
        .map(|n| model(n.trim()).ok_or_else(|| format!("unknown model {n:?} (A1 … A5, B1 … B5)")))
        .collect()
}

fn table(results: &[CanalResult]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "model  files               time_s  V before mm³  V after mm³   ratio        ΔL mm         WL   max F N  max τ mN·m  S2"
    );
    for r in results {
        let p = &r.paper;
        let _ = writeln!(
            s,
            "{:<6} {:<19} {:>6.1}  {:>4.2} / {:<5.2} {:>4.2} / {:<5.2} {:>4.2} / {:<5.2} {:>+5.2} / {:<+5.2} {:<4} {:>7.3}  {:>10.2}  {}",
            r.model,
            r.files.join(" "),
            r.time_s,
            r.volume_before_mm3,
            p.volume_before_mm3,
            r.volume_after_mm3,
            p.volume_after_mm3,
            r.volume_ratio,
            p.enlarge_ratio,
            r.length_change_mm,
            p.length_after_mm - p.length_before_mm,
            if r.reached_working_length {
                "yes"
            } else {
                "NO"
            },
            r.max_lateral_force_n,
            r.max_axial_torque_mnm,
            r.s2_violations,
        );
    }
    s
}

/// The CSV's columns of one result: (header, value), the simulated value beside the paper's.
fn csv_cells(r: &CanalResult) -> Vec<(&'static str, String)> {
    let p = &r.paper;
    vec![
        ("model", r.model.to_string()),
        ("ptm", r.ptm.label().to_string()),
        ("variant", r.variant.label().to_string()),
        ("files", r.files.join(" ")),
        ("time_s", format!("{:.1}", r.time_s)),
        (
            "volume_before_sim_mm3",
            format!("{:.3}", r.volume_before_mm3),
        ),
        (
            "volume_before_paper_mm3",
            format!("{:.2}", p.volume_before_mm3),
        ),
        ("volume_after_sim_mm3", format!("{:.3}", r.volume_after_mm3)),
        (
            "volume_after_paper_mm3",
            format!("{:.2}", p.volume_after_mm3),
        ),
        ("volume_ratio_sim", format!("{:.3}", r.volume_ratio)),
        ("volume_ratio_paper", format!("{:.2}", p.enlarge_ratio)),
        ("length_before_sim_mm", format!("{:.2}", r.length_before_mm)),
        (
            "length_before_paper_mm",
            format!("{:.2}", p.length_before_mm),
        ),
        ("length_after_sim_mm", format!("{:.2}", r.length_after_mm)),
        ("length_after_paper_mm", format!("{:.2}", p.length_after_mm)),
        ("length_change_sim_mm", format!("{:.2}", r.length_change_mm)),
        (
            "length_change_paper_mm",
            format!("{:.2}", p.length_after_mm - p.length_before_mm),
        ),
        (
            "reached_working_length",
            r.reached_working_length.to_string(),
        ),
        ("success_paper", p.success.to_string()),
        (
            "max_lateral_force_n",
            format!("{:.4}", r.max_lateral_force_n),
        ),
        (
            "max_axial_torque_mnm",
            format!("{:.3}", r.max_axial_torque_mnm),
        ),
        ("s2_violations", r.s2_violations.to_string()),
    ]
}

fn csv(results: &[CanalResult]) -> String {
    let mut s = String::new();
    for (k, r) in results.iter().enumerate() {
        let cells = csv_cells(r);
        if k == 0 {
            let header: Vec<&str> = cells.iter().map(|(h, _)| *h).collect();
            let _ = writeln!(s, "{}", header.join(","));
        }
        let values: Vec<&str> = cells.iter().map(|(_, v)| v.as_str()).collect();
        let _ = writeln!(s, "{}", values.join(","));
    }
    s
}

fn verdict(met: bool) -> &'static str {
    if met { "MET" } else { "MISSED" }
}

fn write_csv(path: &Path, text: &str) -> Result<(), Box<dyn Error>> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)?;
    }
    std::fs::write(path, text)?;
    Ok(())
}

fn main() -> Result<(), Box<dyn Error>> {
    let args = Args::parse();
    let models = selected(&args)?;
    let variant = Variant::from_label(args.variant).ok_or("bad variant")?;
    let results = models
        .par_iter()
        .map(|m| {
            let mut c = m.surgery_config_with(args.seed, args.ptm);
            c.variant = variant;
            run_model_with(m, c)
        })
        .collect::<Result<Vec<_>, _>>()?;
    if args.json {
        for r in &results {
            println!("{}", serde_json::to_string(&line(r, args.seed))?);
        }
    } else {
        print!("{}", table(&results));
    }
    write_csv(&args.csv, &csv(&results))?;
    let g = Goals::of(&results);
    eprintln!(
        "goals over {} canal(s), seed {}, {} PTM, variant ({}):\n  reach the working length: {}/{} {}\n  no S2 violation: {} ticks {}\n  length change within ±0.4 mm: max |ΔL| {:.2} mm {}\n  volume ratio within 1.1–3.8×: {:.2}–{:.2}× {}\n  (csv: {})",
        results.len(),
        args.seed,
        args.ptm.label(),
        args.variant,
        g.reached.0,
        g.reached.1,
        verdict(g.all_reached()),
        g.s2_violations,
        verdict(g.s2_violations == 0),
        g.max_abs_length_change_mm,
        verdict(g.length_met()),
        g.volume_ratio_range.0,
        g.volume_ratio_range.1,
        verdict(g.volume_met()),
        args.csv.display(),
    );
    if args.check && !(g.all_reached() && g.s2_violations == 0) {
        return Err("a canal missed the working length or violated S2".into());
    }
    Ok(())
}
