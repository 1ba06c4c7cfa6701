//! The main job: the whole autonomous root-canal procedure of docs/system.md §7 on a host — the real
//! `endoctl::Controller` closed around the simulated Meca500, patient, PTM, F/T sensor and canal
//! (`endoctl::host::sim`), under Table VI's random patient motion, with files S1, S2 and F1.
//!
//! ```text
//! cargo run --release --example surgery [-- --seed N] [--out DIR] [--json] [--files N]
//!     [--jerk] [--slack] [--ptm-noise-um X] [--quiet]
//! ```
//!
//! - stderr: a progress line every 10 simulated seconds (unless `--quiet`).
//! - stdout: the summary (time per file, reverses, max force/torque vs S2, alignment error,
//!   canal volume/length before/after, success); with `--json` one JSON object instead.
//! - `DIR` (default `target/surgery`): `telemetry.csv` (50 Hz), `audit.log` (every state change
//!   with its reason), `summary.json`, `force_torque.svg` (like the paper's Fig. 20: axial force
//!   and its setpoint, lateral force, axial torque with the thresholds, state changes marked) and
//!   `motion.svg` (like Fig. 18: patient motion and alignment error).
//! - `--jerk`: a sudden 5 mm patient movement at 12 mm/s peak, 20 s in (the controller must halt);
//!   `--slack`: string s3 comes loose 20 s in (Troubleshooting); `--ptm-noise-um`: the white
//!   string noise (default 3.3 µm; see `endoctl::host::sim::surgery` on the F8 speed estimate).

// Fixed-size arrays indexed by constant positions; a host tool, not library code.
#![allow(clippy::indexing_slicing)]

use std::error::Error;
use std::fmt::Write as _;
use std::path::PathBuf;
use std::time::Instant;

use endoctl::host::sim::canal::PROTAPER;
use endoctl::host::sim::patient::Jerk;
use endoctl::host::sim::sensors::Slack;
use endoctl::host::sim::surgery::{AuditEntry, Record, Summary, Surgery, SurgeryConfig};
use endoctl::nalgebra::Vector3;
use endoctl::workflow::State;
use plotters::prelude::*;

/// CPU time of this thread, s (Linux `schedstat`; `None` elsewhere).
fn cpu_time_s() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: f64 = s.split_whitespace().next()?.parse().ok()?;
    Some(ns * 1e-9)
}

fn arg<'a>(args: &'a [String], name: &str) -> Option<&'a str> {
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1))
        .map(String::as_str)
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

fn json(
    summary: &Summary,
    config: &SurgeryConfig,
    realtime: f64,
    wall_s: f64,
    cpu_s: Option<f64>,
) -> String {
    let mut s = String::new();
    let files: Vec<String> = summary
        .files
        .iter()
        .map(|f| {
            format!(
                "{{\"file\":\"{}\",\"reached_working_length\":{},\"reverses\":{},\"duration_s\":{:.3},\"max_tip_depth_mm\":{:.3}}}",
                f.file, f.reached_working_length, f.reverses, f.duration_s, f.max_tip_depth_mm
            )
        })
        .collect();
    let fault = summary
        .fault
        .map_or("null".to_string(), |r| format!("\"{r:?}\""));
    let _ = write!(
        s,
        "{{\"success\":{},\"seed\":{},\"files\":[{}],\"max_lateral_force_n\":{:.4},\"max_axial_torque_mnm\":{:.4},\
\"max_lateral_force_measured_n\":{:.4},\"max_axial_torque_measured_mnm\":{:.4},\"s2_lateral_force_n\":3.9,\"s2_axial_torque_mnm\":12.0,\
\"max_alignment_error_mm\":{:.4},\"mean_alignment_error_mm\":{:.4},\"working_length_mm\":{:.2},\
\"volume_before_mm3\":{:.3},\"volume_after_mm3\":{:.3},\"enlarge_ratio\":{:.3},\"length_before_mm\":{:.2},\"length_after_mm\":{:.2},\
\"final_state\":\"{}\",\"fault\":{},\"sim_time_s\":{:.3},\"wall_time_s\":{:.4},\"realtime_factor\":{:.1},\"cpu_time_s\":{},\"realtime_factor_cpu\":{},\"ticks\":{}}}",
        summary.success,
        config.seed,
        files.join(","),
        summary.max_lateral_force_n,
        summary.max_axial_torque_mnm,
        summary.max_lateral_force_measured_n,
        summary.max_axial_torque_measured_mnm,
        summary.max_alignment_error_mm,
        summary.mean_alignment_error_mm,
        config.working_length_mm,
        summary.volume_before_mm3,
        summary.volume_after_mm3,
        summary.volume_after_mm3 / summary.volume_before_mm3,
        summary.length_before_mm,
        summary.length_after_mm,
        state_name(summary.final_state),
        fault,
        summary.sim_time_s,
        wall_s,
        realtime,
        cpu_s.map_or("null".to_string(), |c| format!("{c:.4}")),
        cpu_s.map_or("null".to_string(), |c| format!(
            "{:.1}",
            summary.sim_time_s / c
        )),
        summary.ticks,
    );
    s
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

fn csv(records: &[Record]) -> String {
    let mut s = String::from(
        "t_s,state,file,depth_mm,tip_depth_mm,setpoint_fz_n,fz_n,lateral_n,torque_z_nmm,true_lateral_n,true_torque_z_nmm,alignment_mm,alignment_measured_mm,patient_x_mm,patient_y_mm,patient_z_mm,patient_speed_mm_s,rpm,debris\n",
    );
    for r in records {
        let _ = writeln!(
            s,
            "{:.3},{},{},{:.4},{:.4},{:.3},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.1},{:.4}",
            r.t_s,
            state_name(r.state),
            PROTAPER.get(r.file).map_or("?", |f| f.name),
            r.depth_mm,
            r.tip_depth_mm,
            r.setpoint_z_n,
            r.force_z_n,
            r.lateral_force_n,
            r.torque_z_nmm,
            r.true_lateral_force_n,
            r.true_torque_z_nmm,
            r.alignment_mm,
            r.alignment_measured_mm,
            r.patient_mm[0],
            r.patient_mm[1],
            r.patient_mm[2],
            r.patient_speed_mm_s,
            r.rpm,
            r.debris
        );
    }
    s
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

fn plot_force_torque(
    path: &PathBuf,
    records: &[Record],
    audit: &[AuditEntry],
) -> Result<(), Box<dyn Error>> {
    let t_end = records.last().map_or(1.0, |r| r.t_s).max(1.0);
    let root = SVGBackend::new(path, (1400, 820)).into_drawing_area();
    root.fill(&WHITE)?;
    let panels = root.split_evenly((2, 1));
    let (top, bottom) = (&panels[0], &panels[1]);
    let mut chart = ChartBuilder::on(top)
        .caption(
            "Force on the file (in {F}; f_z < 0 pushes into the canal) — state changes marked",
            ("sans-serif", 18),
        )
        .margin(10)
        .x_label_area_size(30)
        .y_label_area_size(55)
        .build_cartesian_2d(0.0..t_end, -1.3..1.3f64)?;
    chart
        .configure_mesh()
        .x_desc("t (s)")
        .y_desc("force (N)")
        .draw()?;
    for a in audit {
        let c = state_color(a.to);
        chart.draw_series(std::iter::once(PathElement::new(
            vec![(a.t_s, -1.3), (a.t_s, 1.3)],
            c.mix(0.5),
        )))?;
    }
    chart
        .draw_series(LineSeries::new(
            records.iter().map(|r| (r.t_s, r.force_z_n)),
            BLUE,
        ))?
        .label("measured f_z")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLUE));
    chart
        .draw_series(LineSeries::new(
            records.iter().map(|r| (r.t_s, r.setpoint_z_n)),
            BLACK,
        ))?
        .label("desired f_z")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK));
    chart
        .draw_series(LineSeries::new(
            records.iter().map(|r| (r.t_s, r.lateral_force_n)),
            RED,
        ))?
        .label("lateral |f_xy|")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED));
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()?;
    let mut chart = ChartBuilder::on(bottom)
        .caption(
            "Axial torque τ_z (reverse threshold ±8, S2 limit ±12 mN·m); vertical lines: grey Idle, green Insertion, blue C&S, orange Reverse, purple Disengage, red Halted",
            ("sans-serif", 15),
        )
        .margin(10)
        .x_label_area_size(30)
        .y_label_area_size(55)
        .build_cartesian_2d(0.0..t_end, -13.0..13.0f64)?;
    chart
        .configure_mesh()
        .x_desc("t (s)")
        .y_desc("τ_z (mN·m)")
        .draw()?;
    for a in audit {
        let c = state_color(a.to);
        chart.draw_series(std::iter::once(PathElement::new(
            vec![(a.t_s, -13.0), (a.t_s, 13.0)],
            c.mix(0.5),
        )))?;
    }
    for (y, c) in [
        (8.0, RGBColor(230, 120, 0)),
        (-8.0, RGBColor(230, 120, 0)),
        (12.0, RED),
        (-12.0, RED),
    ] {
        chart.draw_series(std::iter::once(PathElement::new(
            vec![(0.0, y), (t_end, y)],
            c.stroke_width(1),
        )))?;
    }
    chart.draw_series(LineSeries::new(
        records.iter().map(|r| (r.t_s, r.torque_z_nmm)),
        BLUE,
    ))?;
    root.present()?;
    Ok(())
}

fn plot_motion(path: &PathBuf, records: &[Record]) -> Result<(), Box<dyn Error>> {
    let t_end = records.last().map_or(1.0, |r| r.t_s).max(1.0);
    let root = SVGBackend::new(path, (1400, 820)).into_drawing_area();
    root.fill(&WHITE)?;
    let panels = root.split_evenly((2, 1));
    let mut chart = ChartBuilder::on(&panels[0])
        .caption(
            "Patient motion (canal entrance, axes of {P0})",
            ("sans-serif", 18),
        )
        .margin(10)
        .x_label_area_size(30)
        .y_label_area_size(55)
        .build_cartesian_2d(0.0..t_end, -12.0..12.0f64)?;
    chart
        .configure_mesh()
        .x_desc("t (s)")
        .y_desc("displacement (mm)")
        .draw()?;
    for (i, (name, color)) in [("x", RED), ("y", GREEN), ("z", BLUE)]
        .into_iter()
        .enumerate()
    {
        chart
            .draw_series(LineSeries::new(
                records.iter().map(move |r| (r.t_s, r.patient_mm[i])),
                color,
            ))?
            .label(name)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()?;
    let mut chart = ChartBuilder::on(&panels[1])
        .caption(
            "Alignment error √(e_x² + e_y²) during the automated states (S3 limit 1.5 mm)",
            ("sans-serif", 18),
        )
        .margin(10)
        .x_label_area_size(30)
        .y_label_area_size(55)
        .build_cartesian_2d(0.0..t_end, 0.0..1.6f64)?;
    chart
        .configure_mesh()
        .x_desc("t (s)")
        .y_desc("error (mm)")
        .draw()?;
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
    chart.draw_series(std::iter::once(PathElement::new(
        vec![(0.0, 1.5), (t_end, 1.5)],
        RED,
    )))?;
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()?;
    root.present()?;
    Ok(())
}

fn main() -> Result<(), Box<dyn Error>> {
    let args: Vec<String> = std::env::args().collect();
    let as_json = args.iter().any(|a| a == "--json");
    let quiet = args.iter().any(|a| a == "--quiet");
    let seed: u64 = arg(&args, "--seed").map_or(Ok(1), str::parse)?;
    let out = PathBuf::from(arg(&args, "--out").unwrap_or("target/surgery"));
    let mut config = SurgeryConfig::new(seed);
    if let Some(n) = arg(&args, "--files") {
        let n: usize = n.parse()?;
        config.files = PROTAPER
            .iter()
            .take(n.clamp(1, PROTAPER.len()))
            .copied()
            .collect();
    }
    if let Some(x) = arg(&args, "--ptm-noise-um") {
        config.ptm.noise_mm = x.parse::<f64>()? * 1e-3;
    }
    if args.iter().any(|a| a == "--jerk") {
        config.jerks.push(Jerk {
            at_s: 20.0,
            duration_s: 0.65,
            displacement_mm: Vector3::new(3.0, 4.0, 0.0),
        });
    }
    if args.iter().any(|a| a == "--slack") {
        config.slack = Some(Slack {
            string: 2,
            at_s: 20.0,
        });
    }
    std::fs::create_dir_all(&out)?;

    let wall = Instant::now();
    let cpu0 = cpu_time_s();
    let mut sim = Surgery::new(config.clone())?;
    let summary = sim.run(10.0, |p| {
        if !quiet {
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
    });
    let wall_s = wall.elapsed().as_secs_f64();
    let cpu_s = cpu_time_s().zip(cpu0).map(|(b, a)| b - a);
    let realtime = summary.sim_time_s / wall_s;

    let j = json(&summary, &config, realtime, wall_s, cpu_s);
    std::fs::write(out.join("summary.json"), format!("{j}\n"))?;
    std::fs::write(out.join("telemetry.csv"), csv(sim.records()))?;
    std::fs::write(out.join("audit.log"), audit_log(sim.audit(), &config))?;
    plot_force_torque(&out.join("force_torque.svg"), sim.records(), sim.audit())?;
    plot_motion(&out.join("motion.svg"), sim.records())?;
    if as_json {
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
