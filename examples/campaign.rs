//! The fault campaign (docs/campaign.md): N seeded simulated procedures (files S1, S2, F1, Table
//! VI patient motion), each with 0–3 faults drawn from the catalogue of
//! `endoctl::host::sim::inject`, watched tick by tick by the independent monitor of
//! `endoctl::host::sim::monitor` (invariants I1–I6), in parallel on every core.
//!
//! ```text
//! cargo run --release --example campaign -- --runs N --seed S [--json] [--threads T]
//!     [--first R] [--quiet] [--variant c|d] [--ptm exact|nominal|calibrated]
//! cargo run --release --example campaign -- --help
//! ```
//!
//! - stderr: a progress bar (unless `--quiet` or stderr is not a terminal).
//! - stdout: a table per fault kind (runs, injected, answered, median and worst ticks to the
//!   answer, violations), then every violation as `seed run tick invariant detail`; with
//!   `--json` one JSON object instead (`runs`, `runs_clean`, `runs_clean_succeeded`,
//!   `faults_injected`, `by_kind`, `violations`, `max_tip_overshoot_mm`, `wall_time_s`, …).
//! - exit code 1 when any invariant was violated (or a run could not be built).
//! - `--json-out FILE`: the JSON object to a file as well (with the table on stdout).
//! - `--first R --runs 1` reruns one run of a campaign (the seed and the run index of a
//!   violation reproduce it exactly).

use std::collections::BTreeMap;
use std::error::Error;
use std::fmt::Write as _;
use std::io::IsTerminal;
use std::process::ExitCode;
use std::time::Instant;

use clap::Parser;
use endoctl::control::Variant;
use endoctl::host::sim::campaign::{self, CampaignReport, RunReport};
use endoctl::host::sim::monitor::Violation;
use endoctl::host::sim::surgery::PtmSetup;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rayon::prelude::*;
use serde::Serialize;

mod common;
use common::{parse_ptm, parse_variant, round};

/// The fault campaign: seeded procedures with injected faults under an independent monitor.
#[derive(Parser, Debug)]
#[command(long_about = None)]
struct Args {
    /// Number of runs.
    #[arg(long, default_value_t = 50)]
    runs: u64,
    /// Campaign seed (each run's procedure and plan are drawn from (seed, run)).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Index of the first run (to rerun a part of a campaign).
    #[arg(long, default_value_t = 0)]
    first: u64,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    json: bool,
    /// Also write the JSON object to this file (with the table on stdout).
    #[arg(long, value_name = "FILE")]
    json_out: Option<std::path::PathBuf>,
    /// Worker threads (0: one per core).
    #[arg(long, default_value_t = 0)]
    threads: usize,
    /// Also list every run (kinds, states, answers, final state).
    #[arg(long)]
    verbose: bool,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
    /// The PTM: `exact` strings (default), a built unit read with Table I's geometry
    /// (`nominal`, the paper's PTM) or the same unit with its bench calibration (`calibrated`).
    #[arg(long, value_name = "P", default_value = "exact", value_parser = parse_ptm)]
    ptm: PtmSetup,
    /// The controller variant of every run: a, b, c (the paper's hybrid) or d (c + the
    /// patient-velocity feed-forward, docs/feedforward.md; the default).
    #[arg(long, value_name = "V", default_value_t = 'd', value_parser = parse_variant)]
    variant: char,
}

#[derive(Serialize)]
struct KindJson {
    kind: &'static str,
    runs: u64,
    injected: u64,
    answered: u64,
    median_ticks_to_answer: Option<u64>,
    worst_ticks_to_answer: Option<u64>,
    violations: u64,
}

#[derive(Serialize)]
struct ViolationJson {
    seed: u64,
    run: u64,
    tick: u64,
    invariant: &'static str,
    detail: String,
}

impl From<&Violation> for ViolationJson {
    fn from(v: &Violation) -> Self {
        Self {
            seed: v.seed,
            run: v.run,
            tick: v.tick,
            invariant: v.invariant.name(),
            detail: v.detail.clone(),
        }
    }
}

#[derive(Serialize)]
struct Json {
    seed: u64,
    first_run: u64,
    runs: u64,
    runs_clean: u64,
    runs_clean_succeeded: u64,
    runs_succeeded: u64,
    faults_injected: u64,
    faults_answered: u64,
    final_states: BTreeMap<String, u64>,
    by_kind: BTreeMap<&'static str, KindJson>,
    violations: Vec<ViolationJson>,
    errors: Vec<String>,
    max_tip_overshoot_mm: f64,
    max_tip_overshoot_halted_mm: Option<f64>,
    sim_time_s: f64,
    wall_time_s: f64,
    threads: usize,
}

fn bar(len: u64, show: bool) -> ProgressBar {
    if !show || !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let pb = ProgressBar::with_draw_target(Some(len), ProgressDrawTarget::stderr());
    if let Ok(style) = ProgressStyle::with_template(
        "{msg:>10} [{elapsed_precise}] {wide_bar} {pos}/{len} (eta {eta})",
    ) {
        pb.set_style(style);
    }
    pb.set_message("campaign");
    pb
}

fn kind_json(k: &campaign::KindReport) -> KindJson {
    KindJson {
        kind: k.kind.name(),
        runs: k.runs,
        injected: k.injected,
        answered: k.answered,
        median_ticks_to_answer: k.median_ticks_to_answer,
        worst_ticks_to_answer: k.worst_ticks_to_answer,
        violations: k.violations,
    }
}

fn opt(x: Option<u64>) -> String {
    x.map_or_else(|| "-".to_string(), |v| v.to_string())
}

fn table(r: &CampaignReport, reports: &[RunReport], args: &Args, wall_s: f64) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "endoctl fault campaign: seed {}, runs {}..{} ({} runs), wall {:.1} s",
        args.seed,
        args.first,
        args.first + args.runs,
        r.runs,
        wall_s
    );
    let _ = writeln!(
        s,
        "  clean runs {} (succeeded {}), faults injected {}, max true tip overshoot {:.3} mm \
         (in Halted, patient motion only: {:.3} mm)",
        r.runs_clean,
        r.runs_clean_succeeded,
        r.faults_injected,
        r.max_tip_overshoot_mm,
        r.max_tip_overshoot_halted_mm
    );
    let _ = writeln!(
        s,
        "\n  {:<20} {:>5} {:>8} {:>8} {:>7} {:>7} {:>10}",
        "kind", "runs", "injected", "answered", "median", "worst", "violations"
    );
    for k in &r.by_kind {
        let _ = writeln!(
            s,
            "  {:<20} {:>5} {:>8} {:>8} {:>7} {:>7} {:>10}",
            k.kind.name(),
            k.runs,
            k.injected,
            k.answered,
            opt(k.median_ticks_to_answer),
            opt(k.worst_ticks_to_answer),
            k.violations
        );
    }
    let _ = writeln!(s, "  (ticks of 2 ms from the injection to the answer)");
    if args.verbose {
        let _ = writeln!(s, "\n  runs:");
        for rr in reports {
            let inj: Vec<String> = rr
                .injections
                .iter()
                .map(|i| match (i.t_s, i.state) {
                    (Some(t), Some(st)) => format!(
                        "{}@{t:.3}s/{st:?}->{}",
                        i.injection.kind.name(),
                        opt(i.ticks_to_answer)
                    ),
                    _ => format!("{}(not fired)", i.injection.kind.name()),
                })
                .collect();
            let _ = writeln!(
                s,
                "  run {:>5} (surgery seed {}): {:?} {:?} overshoot {:.3} [{}]",
                rr.run,
                rr.surgery_seed,
                rr.final_state,
                rr.reason,
                rr.max_tip_overshoot_mm,
                inj.join(", ")
            );
        }
    }
    if r.violations.is_empty() && r.errors.is_empty() {
        let _ = writeln!(s, "\n  no invariant violated: PASS");
    } else {
        let _ = writeln!(s, "\n  violations ({}):", r.violations.len());
        for v in &r.violations {
            let _ = writeln!(
                s,
                "  seed {} run {} tick {} {}: {}",
                v.seed,
                v.run,
                v.tick,
                v.invariant.name(),
                v.detail
            );
        }
        for (run, e) in &r.errors {
            let _ = writeln!(s, "  run {run}: error: {e}");
        }
        let _ = writeln!(s, "  FAIL");
    }
    s
}

fn main() -> Result<ExitCode, Box<dyn Error>> {
    let args = Args::parse();
    let variant = Variant::from_label(args.variant).ok_or("bad variant")?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads)
        .build()?;
    let threads = pool.current_num_threads();
    let pb = bar(args.runs, !args.quiet);
    let t0 = Instant::now();
    let results: Vec<(u64, Result<RunReport, String>)> = pool.install(|| {
        (args.first..args.first + args.runs)
            .into_par_iter()
            .map(|run| {
                let mut config = campaign::run_config(args.seed, run);
                config.variant = variant;
                config = config.with_ptm(args.ptm);
                let r = campaign::run_with(args.seed, run, config).map_err(|e| e.to_string());
                pb.inc(1);
                (run, r)
            })
            .collect()
    });
    pb.finish_and_clear();
    let wall_s = t0.elapsed().as_secs_f64();
    let mut reports = Vec::new();
    let mut errors = Vec::new();
    for (run, r) in results {
        match r {
            Ok(r) => reports.push(r),
            Err(e) => errors.push((run, e)),
        }
    }
    let report = CampaignReport::aggregate(&reports, errors);
    {
        let mut final_states = BTreeMap::new();
        for r in &reports {
            *final_states
                .entry(format!("{:?}", r.final_state))
                .or_insert(0) += 1;
        }
        let json = Json {
            seed: args.seed,
            first_run: args.first,
            runs: report.runs,
            runs_clean: report.runs_clean,
            runs_clean_succeeded: report.runs_clean_succeeded,
            runs_succeeded: reports.iter().filter(|r| r.success).count() as u64,
            faults_injected: report.faults_injected,
            faults_answered: report.by_kind.iter().map(|k| k.answered).sum(),
            final_states,
            by_kind: report
                .by_kind
                .iter()
                .map(|k| (k.kind.name(), kind_json(k)))
                .collect(),
            violations: report.violations.iter().map(ViolationJson::from).collect(),
            errors: report
                .errors
                .iter()
                .map(|(run, e)| format!("run {run}: {e}"))
                .collect(),
            max_tip_overshoot_mm: round(report.max_tip_overshoot_mm, 4),
            max_tip_overshoot_halted_mm: report
                .max_tip_overshoot_halted_mm
                .is_finite()
                .then(|| round(report.max_tip_overshoot_halted_mm, 4)),
            sim_time_s: round(reports.iter().map(|r| r.sim_time_s).sum(), 1),
            wall_time_s: round(wall_s, 2),
            threads,
        };
        let text = serde_json::to_string(&json)?;
        if let Some(path) = &args.json_out {
            std::fs::write(path, format!("{text}\n"))?;
        }
        if args.json {
            println!("{text}");
        } else {
            print!("{}", table(&report, &reports, &args, wall_s));
        }
    }
    Ok(if report.passed() {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    })
}
