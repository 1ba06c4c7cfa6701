//! Identifies the Table V bench's plant constants from the paper's variant (a) rows, then runs
//! (b) and (c) untouched as predictions (`endoctl::host::sim::bench`, docs/table-v-bench.md).
//!
//! ```text
//! cargo run --release --example table_v_identify [-- --json] [--iterations N] [--restarts R] [--seconds S]
//! ```
//!
//! A bounded Nelder–Mead (argmin) on eleven constants (eight of the plant, the three phases of
//! the platform's rotations), each mapped into its bounds (log scale for the stiffnesses,
//! compliances and the torque coefficient), minimizes Σ ln(sim/paper)² over the 36 (a) cells.
//! It starts from the soft plant the simulation used before and runs in three stages: (1) the
//! eight plant constants with the phases held at 0, 120°, 240°; (2) the roll and pitch phases
//! on a 45° grid at those constants; (3) all eleven from the grid's best. Each search is
//! restarted `--restarts` times (default 2) from a fresh simplex around its best point. The
//! output lists the identified constants, the cost before and after, and every cell of (a),
//! (b), (c) as sim/paper with the factor, and whether it is within the issue's goal (1.5× for
//! (a), 2× for (b), (c)). `--json`: one object. `--iterations`, `--restarts` and `--seconds`
//! give CI a short form.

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
    #[arg(long, default_value_t = 250)]
    iterations: u64,
    /// Restarts: after each search a new simplex is built around its best point and the search
    /// runs again (a simplex that has collapsed along a flat valley cannot leave it otherwise).
    #[arg(long, default_value_t = 2)]
    restarts: u32,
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
const BOUNDS: [(&str, f64, f64, bool); 11] = [
    ("lateral_stiffness", 0.05, 40.0, true),
    ("mount_compliance_mm_per_n", 0.1, 300.0, true),
    ("axial_compliance_mm_per_n", 0.005, 5.0, true),
    ("runout_mm", 0.0, 1.0, false),
    ("cutting_torque", 0.5, 10.0, true),
    ("pivot_mm", -60.0, 120.0, false),
    ("vibration_n", 0.0, 0.6, false),
    ("vibration_lever_mm", 0.0, 30.0, false),
    ("roll_phase_deg", 0.0, 360.0, false),
    ("pitch_phase_deg", 0.0, 360.0, false),
    ("yaw_phase_deg", 0.0, 360.0, false),
];

/// The initial simplex around `u`: `u` and one step of 0.15 (of the box) along each axis,
/// inward where a step outward would leave the box.
fn simplex_around(u: &[f64]) -> Vec<Vec<f64>> {
    let mut simplex = vec![u.to_vec()];
    for i in 0..u.len() {
        let mut v = u.to_vec();
        v[i] = if v[i] + 0.15 <= 1.0 {
            v[i] + 0.15
        } else {
            v[i] - 0.15
        };
        simplex.push(v);
    }
    simplex
}

/// The bench of a search vector u ∈ [0, 1]¹¹ (clamped): log or linear between the bounds.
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
        rotation_phase_deg: [v[8], v[9], v[10]],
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
        b.rotation_phase_deg[0],
        b.rotation_phase_deg[1],
        b.rotation_phase_deg[2],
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

/// The problem shared with the executor (so its evaluation count can be read afterwards),
/// searching only the constants `free` of the full vector, the others held at `base`.
#[derive(Clone)]
struct Shared {
    problem: std::sync::Arc<Problem>,
    free: Vec<usize>,
    base: Vec<f64>,
}

impl Shared {
    fn full(&self, u: &[f64]) -> Vec<f64> {
        let mut full = self.base.clone();
        for (&i, &x) in self.free.iter().zip(u) {
            full[i] = x;
        }
        full
    }
}

impl CostFunction for Shared {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, u: &Self::Param) -> Result<f64, argmin::core::Error> {
        self.problem.cost(&self.full(u))
    }
}

/// Nelder–Mead on the constants `free` from `u`, restarted `restarts` times from a fresh simplex
/// around its best point; returns the full vector.
fn search(
    problem: &std::sync::Arc<Problem>,
    u: Vec<f64>,
    free: Vec<usize>,
    iterations: u64,
    restarts: u32,
) -> Result<Vec<f64>, Box<dyn Error>> {
    let shared = Shared {
        problem: problem.clone(),
        free,
        base: u,
    };
    let mut best: Vec<f64> = shared.free.iter().map(|&i| shared.base[i]).collect();
    for _ in 0..=restarts {
        let solver = NelderMead::new(simplex_around(&best)).with_sd_tolerance(1e-4)?;
        let res = Executor::new(shared.clone(), solver)
            .configure(|s| s.max_iters(iterations))
            .run()?;
        if let Some(b) = res.state().get_best_param() {
            best = b.clone();
        }
    }
    Ok(shared.full(&best))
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
    rotation_phase_deg: [f64; 3],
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
            rotation_phase_deg: b.rotation_phase_deg.map(|x| round(x, 2)),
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
    let evaluations = std::sync::Arc::new(problem);
    let best = if args.evaluate {
        BenchParams::identified()
    } else {
        // 1. The eight plant constants, the platform's phases held at 0, 120°, 240°.
        let plant: Vec<usize> = (0..8).collect();
        let u1 = search(&evaluations, u0, plant, args.iterations, args.restarts)?;
        // 2. The roll and pitch phases on a 45° grid at those constants (a simplex started
        //    at one phase does not cross the ridges between the others).
        let mut u2 = u1.clone();
        let mut best_cost = f64::INFINITY;
        for roll in 0..8 {
            for pitch in 0..8 {
                let mut u = u1.clone();
                u[8] = f64::from(roll) / 8.0;
                u[9] = f64::from(pitch) / 8.0;
                let c = evaluations.cost(&u)?;
                if c < best_cost {
                    best_cost = c;
                    u2 = u;
                }
            }
        }
        // 3. All eleven from there.
        let all: Vec<usize> = (0..BOUNDS.len()).collect();
        let u3 = search(&evaluations, u2, all, args.iterations, args.restarts)?;
        bench_of(&u3, spin_rpm)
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
         mu_c {:.3}, pivot {:.1} mm, vibration {:.3} N at {:.1} mm, roll/pitch/yaw phases \
         {:.1}/{:.1}/{:.1} deg (spin {spin_rpm} rpm assumed)",
        best.lateral_stiffness,
        best.mount_compliance_mm_per_n,
        best.axial_compliance_mm_per_n,
        best.runout_mm,
        best.cutting_torque,
        best.pivot_mm,
        best.vibration_n,
        best.vibration_lever_mm,
        best.rotation_phase_deg[0],
        best.rotation_phase_deg[1],
        best.rotation_phase_deg[2]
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
