//! Identifies the Table V bench's plant constants from the paper's variant (a) rows, then runs
//! (b) and (c) untouched as predictions (`endoctl::host::sim::bench`, docs/table-v-bench.md).
//!
//! ```text
//! cargo run --release --example table_v_identify [-- --json] [--iterations N] [--seconds S]
//! ```
//!
//! A bounded Nelder–Mead (argmin) on six constants, each mapped into its bounds (log scale for
//! the stiffnesses, compliances and the torque coefficient), minimizes Σ ln(sim/paper)² over the
//! 36 (a) cells. It starts from the soft plant the simulation used before. The output lists the
//! identified constants, the cost before and after, and every cell of (a), (b), (c) as
//! sim/paper with the factor, and whether it is within the issue's goal (1.5× for (a), 2× for
//! (b), (c)). `--json`: one object. `--iterations` and `--seconds` give CI a short form.

// Fixed-size arrays indexed by constant positions; a host tool, not library code.
#![allow(clippy::indexing_slicing)]

use std::error::Error;

use argmin::core::{CostFunction, Executor, State};
use argmin::solver::neldermead::NelderMead;
use clap::Parser;
use endoctl::control::Variant;
use endoctl::host::sim::bench::{BenchParams, TABLE_V_PAPER, cells, cost, run_cell};
use serde::Serialize;

mod common;
use common::round;

/// Identify the Table V bench from the (a) rows; predict (b), (c).
#[derive(Parser, Debug)]
#[command(long_about = None)]
struct Args {
    /// One JSON object instead of the table.
    #[arg(long)]
    json: bool,
    /// Nelder–Mead iterations.
    #[arg(long, default_value_t = 120)]
    iterations: u64,
    /// Seconds of motion per cell (default: one full circle).
    #[arg(long, value_name = "S")]
    seconds: Option<f64>,
    /// Seed of the simulation.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// No search: evaluate the library's `BenchParams::identified()` (the constants this
    /// example found, as the library stores them).
    #[arg(long)]
    evaluate: bool,
}

/// Names, bounds and scale of the identified constants, in the order of the search vector.
const BOUNDS: [(&str, f64, f64, bool); 8] = [
    ("lateral_stiffness", 0.5, 40.0, true),
    ("mount_compliance_mm_per_n", 0.1, 30.0, true),
    ("axial_compliance_mm_per_n", 0.05, 5.0, true),
    ("runout_mm", 0.0, 1.0, false),
    ("cutting_torque", 0.5, 10.0, true),
    ("pivot_mm", 0.0, 120.0, false),
    ("vibration_n", 0.0, 0.6, false),
    ("vibration_lever_mm", 0.0, 30.0, false),
];

/// The bench of a search vector u ∈ [0, 1]⁶ (clamped): log or linear between the bounds.
fn bench_of(u: &[f64], spin_rpm: f64) -> BenchParams {
    let v: Vec<f64> = BOUNDS
        .iter()
        .zip(u)
        .map(|(&(_, lo, hi, log), &x)| {
            let x = x.clamp(0.0, 1.0);
            if log {
                (lo.ln() + x * (hi.ln() - lo.ln())).exp()
            } else {
                lo + x * (hi - lo)
            }
        })
        .collect();
    BenchParams {
        lateral_stiffness: v[0],
        mount_compliance_mm_per_n: v[1],
        axial_compliance_mm_per_n: v[2],
        runout_mm: v[3],
        cutting_torque: v[4],
        pivot_mm: v[5],
        vibration_n: v[6],
        vibration_lever_mm: v[7],
        spin_rpm,
    }
}

/// The search vector of a bench (inverse of [`bench_of`]).
fn u_of(b: &BenchParams) -> Vec<f64> {
    let v = [
        b.lateral_stiffness,
        b.mount_compliance_mm_per_n,
        b.axial_compliance_mm_per_n,
        b.runout_mm,
        b.cutting_torque,
        b.pivot_mm,
        b.vibration_n,
        b.vibration_lever_mm,
    ];
    BOUNDS
        .iter()
        .zip(v)
        .map(|(&(_, lo, hi, log), x)| {
            if log {
                (x.ln() - lo.ln()) / (hi.ln() - lo.ln())
            } else {
                (x - lo) / (hi - lo)
            }
            .clamp(0.0, 1.0)
        })
        .collect()
}

struct Problem {
    evaluations: std::sync::atomic::AtomicU64,
    seconds: Option<f64>,
    seed: u64,
    spin_rpm: f64,
}

impl CostFunction for Problem {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, u: &Self::Param) -> Result<f64, argmin::core::Error> {
        self.evaluations
            .fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        // Outside the box: the clamped cost plus a penalty, so the simplex comes back.
        let out: f64 = u.iter().map(|x| (x - x.clamp(0.0, 1.0)).powi(2)).sum();
        Ok(cost(&bench_of(u, self.spin_rpm), self.seconds, self.seed) + 100.0 * out)
    }
}

/// The problem shared with the executor, so its evaluation count can be read afterwards.
struct Shared(std::sync::Arc<Problem>);

impl CostFunction for Shared {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, u: &Self::Param) -> Result<f64, argmin::core::Error> {
        self.0.cost(u)
    }
}

#[derive(Serialize)]
struct Cell {
    controller: char,
    speed_mm_s: f64,
    name: &'static str,
    sim: f64,
    paper: f64,
    /// max(sim/paper, paper/sim).
    factor: f64,
    goal: f64,
    within_goal: bool,
}

#[derive(Serialize)]
struct Out {
    spin_rpm: f64,
    start: BenchJson,
    identified: BenchJson,
    cost_start: f64,
    cost_identified: f64,
    evaluations: u64,
    /// Cells within the goal per controller: [(a) of 36, (b) of 36, (c) of 36].
    within_goal: [usize; 3],
    cells: Vec<Cell>,
}

#[derive(Serialize)]
struct BenchJson {
    lateral_stiffness: f64,
    mount_compliance_mm_per_n: f64,
    axial_compliance_mm_per_n: f64,
    runout_mm: f64,
    cutting_torque: f64,
    pivot_mm: f64,
    vibration_n: f64,
    vibration_lever_mm: f64,
}

impl From<&BenchParams> for BenchJson {
    fn from(b: &BenchParams) -> Self {
        Self {
            lateral_stiffness: round(b.lateral_stiffness, 4),
            mount_compliance_mm_per_n: round(b.mount_compliance_mm_per_n, 4),
            axial_compliance_mm_per_n: round(b.axial_compliance_mm_per_n, 4),
            runout_mm: round(b.runout_mm, 4),
            cutting_torque: round(b.cutting_torque, 4),
            pivot_mm: round(b.pivot_mm, 3),
            vibration_n: round(b.vibration_n, 4),
            vibration_lever_mm: round(b.vibration_lever_mm, 3),
        }
    }
}

const NAMES: [&str; 12] = [
    "e_x", "e_y", "e_z", "e_phi", "e_psi", "e_theta", "f_x", "f_y", "f_z", "tau_x", "tau_y",
    "tau_z",
];

fn main() -> Result<(), Box<dyn Error>> {
    let args = Args::parse();
    let spin_rpm = 150.0;
    let mut start = BenchParams::soft();
    start.spin_rpm = spin_rpm;
    // The soft plant has no runout: start the search a little inside the box.
    start.runout_mm = 0.05;
    start.vibration_n = 0.05;
    start.vibration_lever_mm = 5.0;
    let u0 = u_of(&start);
    let problem = Problem {
        evaluations: std::sync::atomic::AtomicU64::new(0),
        seconds: args.seconds,
        seed: args.seed,
        spin_rpm,
    };
    let cost_start = cost(&start, args.seconds, args.seed);
    // Initial simplex: the start and one step of 0.15 (of the box) along each axis.
    let mut simplex = vec![u0.clone()];
    for i in 0..u0.len() {
        let mut v = u0.clone();
        v[i] = if v[i] + 0.15 <= 1.0 {
            v[i] + 0.15
        } else {
            v[i] - 0.15
        };
        simplex.push(v);
    }
    let evaluations = std::sync::Arc::new(problem);
    let best = if args.evaluate {
        BenchParams::identified()
    } else {
        let solver = NelderMead::new(simplex).with_sd_tolerance(1e-4)?;
        let res = Executor::new(Shared(evaluations.clone()), solver)
            .configure(|s| s.max_iters(args.iterations))
            .run()?;
        let best_u = res.state().get_best_param().cloned().unwrap_or(u0);
        bench_of(&best_u, spin_rpm)
    };
    let cost_identified = cost(&best, args.seconds, args.seed);
    let evaluations = evaluations
        .evaluations
        .load(std::sync::atomic::Ordering::Relaxed);

    let mut out_cells = Vec::new();
    let mut within = [0usize; 3];
    for (label, speed, paper) in TABLE_V_PAPER {
        let variant = Variant::from_label(label).ok_or("label")?;
        let r = run_cell(&best, variant, speed, args.seconds, args.seed)?;
        let sim = cells(&r);
        let goal = if label == 'a' { 1.5 } else { 2.0 };
        for i in 0..12 {
            let factor = if sim[i] > 0.0 {
                (sim[i] / paper[i]).max(paper[i] / sim[i])
            } else {
                f64::INFINITY
            };
            let ok = factor <= goal;
            if ok {
                within[(label as u8 - b'a') as usize] += 1;
            }
            out_cells.push(Cell {
                controller: label,
                speed_mm_s: speed,
                name: NAMES[i],
                sim: round(sim[i], 4),
                paper: paper[i],
                factor: round(factor, 3),
                goal,
                within_goal: ok,
            });
        }
    }
    let out = Out {
        spin_rpm,
        start: BenchJson::from(&start),
        identified: BenchJson::from(&best),
        cost_start: round(cost_start, 4),
        cost_identified: round(cost_identified, 4),
        evaluations,
        within_goal: within,
        cells: out_cells,
    };
    if args.json {
        println!("{}", serde_json::to_string(&out)?);
        return Ok(());
    }
    println!(
        "identified from (a): k_l {:.3} N/mm/mm, c_m {:.3} mm/N, c_ax {:.3} mm/N, runout {:.3} mm, \
         mu_c {:.3}, pivot {:.1} mm, vibration {:.3} N at {:.1} mm (spin {spin_rpm} rpm assumed)",
        best.lateral_stiffness,
        best.mount_compliance_mm_per_n,
        best.axial_compliance_mm_per_n,
        best.runout_mm,
        best.cutting_torque,
        best.pivot_mm,
        best.vibration_n,
        best.vibration_lever_mm
    );
    println!(
        "cost Σ ln(sim/paper)² over the 36 (a) cells: {:.3} → {:.3} ({} evaluations)",
        out.cost_start, out.cost_identified, out.evaluations
    );
    println!("controller,speed_mm_s,{}", NAMES.join(","));
    for row in out.cells.chunks(12) {
        let first = &row[0];
        let v: Vec<String> = row
            .iter()
            .map(|c| {
                format!(
                    "{:.2}/{}{}",
                    c.sim,
                    c.paper,
                    if c.within_goal { "" } else { "!" }
                )
            })
            .collect();
        println!("{},{},{}", first.controller, first.speed_mm_s, v.join(","));
    }
    println!(
        "cells within the goal (! marks the others): (a) {}/36 within 1.5x, (b) {}/36 and (c) {}/36 within 2x",
        within[0], within[1], within[2]
    );
    Ok(())
}
