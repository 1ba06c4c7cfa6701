//! The main job: the whole autonomous root-canal procedure of docs/system.md §7 on a host — the real
//! `endoctl::Controller` closed around the simulated Meca500, patient, PTM, F/T sensor and canal
//! (`endoctl::host::sim`), under Table VI's random patient motion, with files S1, S2 and F1.
//!
//! ```text
//! cargo run --release --example surgery [-- --seed N] [--out DIR] [--json] [--files N]
//!     [--jerk] [--slack] [--ptm-noise-um X] [--variant a|b|c|d]
//!     [--ptm exact|nominal|calibrated] [--quiet]
//! cargo run --release --example surgery -- --help
//! ```
//!
//! - stderr: a progress line every 10 simulated seconds (unless `--quiet`).
//! - stdout: the summary (time per file, reverses, max force/torque vs S2, alignment error,
//!   canal volume/length before/after, success); with `--json` one JSON object instead (CI reads
//!   `"success":true` from it).
//! - `DIR` (default `target/surgery`): `telemetry.csv` (50 Hz), `audit.log` (every state change
//!   with its reason), `summary.json`, `force_torque.svg` (like the paper's Fig. 20: axial force
//!   and its setpoint, lateral force, axial torque with the thresholds, state changes marked) and
//!   `motion.svg` (like Fig. 18: patient motion and alignment error).
//! - `--jerk`: a sudden 5 mm patient movement at 12 mm/s peak, 20 s in (the controller must halt);
//!   `--slack`: string s3 comes loose 20 s in (Troubleshooting); `--ptm-noise-um`: the white
//!   string noise (default 3.3 µm; see `endoctl::host::sim::surgery` on the F8 speed estimate);
//!   `--ptm`: exact strings (default), or a built PTM unit read with Table I's geometry
//!   (`nominal`) or with its bench calibration (`calibrated`; docs/ptm-accuracy.md).

// Fixed-size arrays indexed by constant positions; a host tool, not library code.
#![allow(clippy::indexing_slicing)]

use std::error::Error;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::Parser;
use endoctl::control::Variant;
use endoctl::host::record::{RecordConfig, RecordWriter, TickRecord};
use endoctl::host::sim::canal::PROTAPER;
use endoctl::host::sim::patient::Jerk;
use endoctl::host::sim::sensors::Slack;
use endoctl::host::sim::surgery::{AuditEntry, PtmSetup, Record, Summary, Surgery, SurgeryConfig};
use endoctl::nalgebra::Vector3;
use endoctl::workflow::State;
use plotters::prelude::*;
use serde::Serialize;

mod common;
use common::plot::{self, Layout};
use common::{parse_ptm, parse_variant, round};

/// The simulated autonomous root-canal procedure (docs/system.md §7) with files S1, S2 and F1.
#[derive(Parser, Debug)]
#[command(long_about = None)]
struct Args {
    /// Seed of the patient motion and the sensor noise.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Folder for telemetry.csv, audit.log, summary.json and the plots.
    #[arg(long, value_name = "DIR", default_value = "target/surgery")]
    out: PathBuf,
    /// Print the summary as one JSON object instead of the table.
    #[arg(long)]
    json: bool,
    /// Use only the first N files of S1, S2, F1 (clamped to 1..=3).
    #[arg(long, value_name = "N")]
    files: Option<usize>,
    /// A sudden 5 mm patient movement at 12 mm/s peak, 20 s in (the controller must halt).
    #[arg(long)]
    jerk: bool,
    /// String s3 comes loose 20 s in (Troubleshooting).
    #[arg(long)]
    slack: bool,
    /// White string noise of the PTM, µm (default: the simulator's 3.3 µm).
    #[arg(long, value_name = "X")]
    ptm_noise_um: Option<f64>,
    /// The PTM: `exact` strings (default), a built unit read with Table I's geometry
    /// (`nominal`, the paper's PTM) or the same unit with its bench calibration (`calibrated`).
    #[arg(long, value_name = "P", default_value = "exact", value_parser = parse_ptm)]
    ptm: PtmSetup,
    /// The controller variant: a, b, c (the paper's hybrid) or d (c + the patient-velocity
    /// feed-forward, docs/feedforward.md; the default).
    #[arg(long, value_name = "V", default_value_t = 'd', value_parser = parse_variant)]
    variant: char,
    /// No progress lines on stderr.
    #[arg(long)]
    quiet: bool,
    /// Record every tick to an MCAP file (docs/recording.md; replay it with `endoctl-host
    /// replay`). Needs the default seed-only plant: not with --jerk, --slack or --ptm-noise-um.
    #[arg(long, value_name = "FILE.mcap")]
    record: Option<PathBuf>,
}

/// CPU time of this thread, s (Linux `schedstat`; `None` elsewhere).
fn cpu_time_s() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: f64 = s.split_whitespace().next()?.parse().ok()?;
    Some(ns * 1e-9)
}

fn state_name(s: State) -> &'static str {
    match s {
        State::Idle => "Idle",
        State::Insertion => "Insertion",
        State::CleaningShaping => "Cleaning&Shaping",
        State::Reverse => "Reverse",
        State::Disengage => "Disengage",
        State::Troubleshooting => "Troubleshooting",
        State::Halted => "Halted",
    }
}

/// One file of the JSON summary.
#[derive(Serialize)]
struct FileReport {
    file: &'static str,
    reached_working_length: bool,
    reverses: u32,
    duration_s: f64,
    max_tip_depth_mm: f64,
}

/// The JSON summary (`summary.json`, and stdout with `--json`).
#[derive(Serialize)]
struct Report {
    success: bool,
    seed: u64,
    files: Vec<FileReport>,
    max_lateral_force_n: f64,
    max_axial_torque_mnm: f64,
    max_lateral_force_measured_n: f64,
    max_axial_torque_measured_mnm: f64,
    s2_lateral_force_n: f64,
    s2_axial_torque_mnm: f64,
    max_alignment_error_mm: f64,
    mean_alignment_error_mm: f64,
    working_length_mm: f64,
    volume_before_mm3: f64,
    volume_after_mm3: f64,
    enlarge_ratio: f64,
    length_before_mm: f64,
    length_after_mm: f64,
    final_state: &'static str,
    fault: Option<String>,
    sim_time_s: f64,
    wall_time_s: f64,
    realtime_factor: f64,
    cpu_time_s: Option<f64>,
    realtime_factor_cpu: Option<f64>,
    ticks: u64,
}

impl Report {
    fn new(
        summary: &Summary,
        config: &SurgeryConfig,
        realtime: f64,
        wall_s: f64,
        cpu_s: Option<f64>,
    ) -> Self {
        Self {
            success: summary.success,
            seed: config.seed,
            files: summary
                .files
                .iter()
                .map(|f| FileReport {
                    file: f.file,
                    reached_working_length: f.reached_working_length,
                    reverses: f.reverses,
                    duration_s: round(f.duration_s, 3),
                    max_tip_depth_mm: round(f.max_tip_depth_mm, 3),
                })
                .collect(),
            max_lateral_force_n: round(summary.max_lateral_force_n, 4),
            max_axial_torque_mnm: round(summary.max_axial_torque_mnm, 4),
            max_lateral_force_measured_n: round(summary.max_lateral_force_measured_n, 4),
            max_axial_torque_measured_mnm: round(summary.max_axial_torque_measured_mnm, 4),
            s2_lateral_force_n: 3.9,
            s2_axial_torque_mnm: 12.0,
            max_alignment_error_mm: round(summary.max_alignment_error_mm, 4),
            mean_alignment_error_mm: round(summary.mean_alignment_error_mm, 4),
            working_length_mm: round(config.working_length_mm, 2),
            volume_before_mm3: round(summary.volume_before_mm3, 3),
            volume_after_mm3: round(summary.volume_after_mm3, 3),
            enlarge_ratio: round(summary.volume_after_mm3 / summary.volume_before_mm3, 3),
            length_before_mm: round(summary.length_before_mm, 2),
            length_after_mm: round(summary.length_after_mm, 2),
            final_state: state_name(summary.final_state),
            fault: summary.fault.map(|r| format!("{r:?}")),
            sim_time_s: round(summary.sim_time_s, 3),
            wall_time_s: round(wall_s, 4),
            realtime_factor: round(realtime, 1),
            cpu_time_s: cpu_s.map(|c| round(c, 4)),
            realtime_factor_cpu: cpu_s.map(|c| round(summary.sim_time_s / c, 1)),
            ticks: summary.ticks,
        }
    }
}

fn human(summary: &Summary, config: &SurgeryConfig, realtime: f64, wall_s: f64) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "endoctl surgery (seed {}): {}",
        config.seed,
        if summary.success {
            "SUCCESS"
        } else {
            "NOT COMPLETED"
        }
    );
    let _ = writeln!(
        s,
        "  working length {:.2} mm; final state {}{}",
        config.working_length_mm,
        state_name(summary.final_state),
        summary.fault.map_or(String::new(), |r| format!(" ({r:?})"))
    );
    let _ = writeln!(
        s,
        "  file  reached WL  reverses  time (s)  deepest tip (mm)"
    );
    for f in &summary.files {
        let _ = writeln!(
            s,
            "  {:<4}  {:<10}  {:>8}  {:>8.1}  {:>16.2}",
            f.file,
            if f.reached_working_length {
                "yes"
            } else {
                "no"
            },
            f.reverses,
            f.duration_s,
            f.max_tip_depth_mm
        );
    }
    let _ = writeln!(
        s,
        "  max lateral force {:.2} N (measured {:.2} N; S2 limit 3.9 N)",
        summary.max_lateral_force_n, summary.max_lateral_force_measured_n
    );
    let _ = writeln!(
        s,
        "  max axial torque  {:.2} mN·m (measured {:.2} mN·m; reverse threshold 8, S2 limit 12 mN·m)",
        summary.max_axial_torque_mnm, summary.max_axial_torque_measured_mnm
    );
    let _ = writeln!(
        s,
        "  alignment error   max {:.2} mm, mean {:.2} mm (S3 limit 1.5 mm)",
        summary.max_alignment_error_mm, summary.mean_alignment_error_mm
    );
    let _ = writeln!(
        s,
        "  canal volume      {:.2} → {:.2} mm³ (×{:.2}); length {:.2} → {:.2} mm",
        summary.volume_before_mm3,
        summary.volume_after_mm3,
        summary.volume_after_mm3 / summary.volume_before_mm3,
        summary.length_before_mm,
        summary.length_after_mm
    );
    let _ = writeln!(
        s,
        "  simulated {:.1} s in {:.3} s wall: {:.0}× real time ({} ticks)",
        summary.sim_time_s, wall_s, realtime, summary.ticks
    );
    s
}

/// One row of `telemetry.csv`; the field names are the column headers.
#[derive(Serialize)]
struct TelemetryRow {
    t_s: f64,
    state: &'static str,
    file: &'static str,
    depth_mm: f64,
    tip_depth_mm: f64,
    setpoint_fz_n: f64,
    fz_n: f64,
    lateral_n: f64,
    torque_z_nmm: f64,
    true_lateral_n: f64,
    true_torque_z_nmm: f64,
    alignment_mm: f64,
    alignment_measured_mm: f64,
    patient_x_mm: f64,
    patient_y_mm: f64,
    patient_z_mm: f64,
    patient_speed_mm_s: f64,
    rpm: f64,
    debris: f64,
}

impl From<&Record> for TelemetryRow {
    fn from(r: &Record) -> Self {
        Self {
            t_s: round(r.t_s, 3),
            state: state_name(r.state),
            file: PROTAPER.get(r.file).map_or("?", |f| f.name),
            depth_mm: round(r.depth_mm, 4),
            tip_depth_mm: round(r.tip_depth_mm, 4),
            setpoint_fz_n: round(r.setpoint_z_n, 3),
            fz_n: round(r.force_z_n, 4),
            lateral_n: round(r.lateral_force_n, 4),
            torque_z_nmm: round(r.torque_z_nmm, 4),
            true_lateral_n: round(r.true_lateral_force_n, 4),
            true_torque_z_nmm: round(r.true_torque_z_nmm, 4),
            alignment_mm: round(r.alignment_mm, 4),
            alignment_measured_mm: round(r.alignment_measured_mm, 4),
            patient_x_mm: round(r.patient_mm[0], 4),
            patient_y_mm: round(r.patient_mm[1], 4),
            patient_z_mm: round(r.patient_mm[2], 4),
            patient_speed_mm_s: round(r.patient_speed_mm_s, 4),
            rpm: round(r.rpm, 1),
            debris: round(r.debris, 4),
        }
    }
}

/// `telemetry.csv`: one row per record (50 Hz).
fn write_telemetry(path: &Path, records: &[Record]) -> Result<(), Box<dyn Error>> {
    let mut w = csv::Writer::from_path(path)?;
    for r in records {
        w.serialize(TelemetryRow::from(r))?;
    }
    w.flush()?;
    Ok(())
}

fn audit_log(audit: &[AuditEntry], config: &SurgeryConfig) -> String {
    let mut s = format!(
        "# endoctl surgery audit log, seed {}\n# t_s file from -> to (reason)\n",
        config.seed
    );
    for a in audit {
        let _ = writeln!(
            s,
            "{:9.3} {:<3} {} -> {} ({:?})",
            a.t_s,
            config.files.get(a.file).map_or("?", |f| f.name),
            state_name(a.from),
            state_name(a.to),
            a.reason
        );
    }
    s
}

fn state_color(s: State) -> RGBColor {
    match s {
        State::Idle => RGBColor(150, 150, 150),
        State::Insertion => RGBColor(0, 150, 0),
        State::CleaningShaping => RGBColor(0, 90, 200),
        State::Reverse => RGBColor(230, 120, 0),
        State::Disengage => RGBColor(140, 0, 160),
        State::Troubleshooting => RGBColor(200, 170, 0),
        State::Halted => RGBColor(220, 0, 0),
    }
}

/// The charts of both figures: 1400 × 820 px, two panels.
const LAYOUT: Layout = Layout::new(18, 10, 30, 55);

/// Vertical lines at the state changes, in the colour of the state entered.
fn mark_states(chart: &mut plot::Chart<'_, '_>, audit: &[AuditEntry], y: f64) -> plot::PlotResult {
    for a in audit {
        plot::segment(chart, (a.t_s, -y), (a.t_s, y), state_color(a.to).mix(0.5))?;
    }
    Ok(())
}

fn plot_force_torque(
    path: &Path,
    records: &[Record],
    audit: &[AuditEntry],
) -> Result<(), Box<dyn Error>> {
    let t_end = records.last().map_or(1.0, |r| r.t_s).max(1.0);
    let root = plot::canvas(path, (1400, 820))?;
    let panels = root.split_evenly((2, 1));
    let (top, bottom) = (&panels[0], &panels[1]);
    let mut chart = plot::chart(
        top,
        LAYOUT,
        "Force on the file (in {F}; f_z < 0 pushes into the canal) — state changes marked",
        (0.0..t_end, "t (s)"),
        (-1.3..1.3, "force (N)"),
    )?;
    mark_states(&mut chart, audit, 1.3)?;
    let series = |f: fn(&Record) -> f64| records.iter().map(move |r| (r.t_s, f(r)));
    plot::line(&mut chart, series(|r| r.force_z_n), BLUE, "measured f_z")?;
    plot::line(&mut chart, series(|r| r.setpoint_z_n), BLACK, "desired f_z")?;
    plot::line(
        &mut chart,
        series(|r| r.lateral_force_n),
        RED,
        "lateral |f_xy|",
    )?;
    plot::legend(&mut chart, SeriesLabelPosition::MiddleRight, 0.85)?;
    let mut chart = plot::chart(
        bottom,
        Layout { font: 15, ..LAYOUT },
        "Axial torque τ_z (reverse threshold ±8, S2 limit ±12 mN·m); vertical lines: grey Idle, green Insertion, blue C&S, orange Reverse, purple Disengage, red Halted",
        (0.0..t_end, "t (s)"),
        (-13.0..13.0, "τ_z (mN·m)"),
    )?;
    mark_states(&mut chart, audit, 13.0)?;
    for (y, c) in [
        (8.0, RGBColor(230, 120, 0)),
        (-8.0, RGBColor(230, 120, 0)),
        (12.0, RED),
        (-12.0, RED),
    ] {
        plot::segment(&mut chart, (0.0, y), (t_end, y), c.stroke_width(1))?;
    }
    chart.draw_series(LineSeries::new(series(|r| r.torque_z_nmm), BLUE))?;
    root.present()?;
    Ok(())
}

fn plot_motion(path: &Path, records: &[Record]) -> Result<(), Box<dyn Error>> {
    let t_end = records.last().map_or(1.0, |r| r.t_s).max(1.0);
    let root = plot::canvas(path, (1400, 820))?;
    let panels = root.split_evenly((2, 1));
    let mut chart = plot::chart(
        &panels[0],
        LAYOUT,
        "Patient motion (canal entrance, axes of {P0})",
        (0.0..t_end, "t (s)"),
        (-12.0..12.0, "displacement (mm)"),
    )?;
    for (i, (name, color)) in [("x", RED), ("y", GREEN), ("z", BLUE)]
        .into_iter()
        .enumerate()
    {
        let points = records.iter().map(move |r| (r.t_s, r.patient_mm[i]));
        plot::line(&mut chart, points, color, name)?;
    }
    plot::legend(&mut chart, SeriesLabelPosition::MiddleRight, 0.85)?;
    let mut chart = plot::chart(
        &panels[1],
        LAYOUT,
        "Alignment error √(e_x² + e_y²) during the automated states (S3 limit 1.5 mm)",
        (0.0..t_end, "t (s)"),
        (0.0..1.6, "error (mm)"),
    )?;
    let auto: Vec<&Record> = records.iter().filter(|r| r.state.is_automated()).collect();
    chart
        .draw_series(
            auto.iter()
                .map(|r| Circle::new((r.t_s, r.alignment_mm), 1, BLUE.filled())),
        )?
        .label("true")
        .legend(|(x, y)| Circle::new((x + 10, y), 3, BLUE.filled()));
    chart
        .draw_series(
            auto.iter()
                .map(|r| Circle::new((r.t_s, r.alignment_measured_mm), 1, RED.filled())),
        )?
        .label("controller (PTM)")
        .legend(|(x, y)| Circle::new((x + 10, y), 3, RED.filled()));
    plot::segment(&mut chart, (0.0, 1.5), (t_end, 1.5), RED)?;
    plot::legend(&mut chart, SeriesLabelPosition::MiddleRight, 0.85)?;
    root.present()?;
    Ok(())
}

fn main() -> Result<(), Box<dyn Error>> {
    let args = Args::parse();
    let mut config = SurgeryConfig::new(args.seed);
    config.variant = Variant::from_label(args.variant).ok_or("bad variant")?;
    config = config.with_ptm(args.ptm);
    if let Some(n) = args.files {
        config.files = PROTAPER
            .iter()
            .take(n.clamp(1, PROTAPER.len()))
            .copied()
            .collect();
    }
    if let Some(x) = args.ptm_noise_um {
        config.ptm.noise_mm = x * 1e-3;
    }
    if args.jerk {
        config.jerks.push(Jerk {
            at_s: 20.0,
            duration_s: 0.65,
            displacement_mm: Vector3::new(3.0, 4.0, 0.0),
        });
    }
    if args.slack {
        config.slack = Some(Slack {
            string: 2,
            at_s: 20.0,
        });
    }
    let out = &args.out;
    std::fs::create_dir_all(out)?;

    let wall = Instant::now();
    let cpu0 = cpu_time_s();
    let mut sim = Surgery::new(config.clone())?;
    // The recording's config is the options that build the same simulation's controller (the
    // seed: the plant's geometry and the gravity model identified from it; the files), format
    // `surgery`; `endoctl-host replay` rebuilds it with `SurgeryConfig::new(seed)`.
    let mut recorder = match &args.record {
        Some(_)
            if args.jerk
                || args.slack
                || args.ptm_noise_um.is_some()
                || args.variant != SurgeryConfig::new(args.seed).variant.label()
                || args.ptm != PtmSetup::Exact =>
        {
            return Err("--record goes with --seed and --files only".into());
        }
        Some(path) => Some(RecordWriter::create(
            path,
            &RecordConfig::new(
                "surgery",
                &format!(
                    "{{\"seed\": {}, \"files\": {}}}",
                    args.seed,
                    config.files.len()
                ),
            ),
        )?),
        None => None,
    };
    let every = 5_000_u64; // 10 s of 2 ms ticks
    let progress = |p: &endoctl::host::sim::surgery::Progress| {
        if !args.quiet {
            eprintln!(
                "[{:7.1} s] {:<16} file {:<3} tip {:5.2}/{:.2} mm  lateral {:4.2} N  τ_z {:6.2} mN·m",
                p.t_s,
                state_name(p.state),
                p.file,
                p.tip_depth_mm,
                p.working_length_mm,
                p.lateral_force_n,
                p.torque_z_nmm
            );
        }
    };
    let mut ticks = 0_u64;
    while !sim.done() {
        sim.step();
        ticks += 1;
        if let (Some(w), Some(v)) = (recorder.as_mut(), sim.view())
            && let Some(out) = v.out
        {
            w.write(
                &TickRecord::new(v.now_us, 0, v.inputs, out).with_transition(v.reason),
                0,
            )?;
        }
        if ticks.is_multiple_of(every) {
            progress(&sim.progress());
        }
    }
    let summary = sim.summary();
    if let Some(w) = recorder {
        let n = w.finish(0)?;
        if !args.quiet {
            eprintln!("recorded {n} ticks");
        }
    }
    let wall_s = wall.elapsed().as_secs_f64();
    let cpu_s = cpu_time_s().zip(cpu0).map(|(b, a)| b - a);
    let realtime = summary.sim_time_s / wall_s;

    let j = serde_json::to_string(&Report::new(&summary, &config, realtime, wall_s, cpu_s))?;
    std::fs::write(out.join("summary.json"), format!("{j}\n"))?;
    write_telemetry(&out.join("telemetry.csv"), sim.records())?;
    std::fs::write(out.join("audit.log"), audit_log(sim.audit(), &config))?;
    plot_force_torque(&out.join("force_torque.svg"), sim.records(), sim.audit())?;
    plot_motion(&out.join("motion.svg"), sim.records())?;
    if args.json {
        println!("{j}");
    } else {
        print!("{}", human(&summary, &config, realtime, wall_s));
        if let Some(c) = cpu_s {
            println!(
                "  simulation CPU time {c:.3} s: {:.0}× real time per CPU second",
                summary.sim_time_s / c
            );
        }
        println!("  audit log:");
        for line in audit_log(sim.audit(), &config).lines().skip(2) {
            println!("    {line}");
        }
        println!(
            "  wrote {}/{{telemetry.csv, audit.log, summary.json, force_torque.svg, motion.svg}}",
            out.display()
        );
    }
    Ok(())
}
