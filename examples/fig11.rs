//! The paper's Fig. 11 with endoctl's own blocks: the misalignment δ between the file and the
//! canal after a 3 mm initial offset, for insertion depths 2–14 mm, without (k_f = 0.02) and with
//! (k_f = 2) the file-flexibility compensator.
//!
//! The loop runs at the force-loop rate (100 Hz): the S1 file model turns the robot's lateral
//! offset δ into the contact force on the file, f_x = −δ / k_defl(l_unin), applied at the canal
//! entrance (τ = (0, 0, l_unin) × f); the library's [`Admittance`] (m_a 0.4, b_a 40, k_a 0.8) and
//! [`FileModel::estimate`] turn that wrench into a velocity, ṗ = C(s)(0 − f) + k_f δ̂, which the
//! robot executes for one period. This is Eqs. 26–28 in discrete time.
//!
//! Two conventions follow the paper's analysis rather than the controller's defaults, on purpose:
//! k_a = 0.8 is read as mm/s per N (the only reading under which Eq. 29 holds; the controller's
//! default reads Table II in SI, see `control::params`), and the compensator's 0.03 N activation
//! threshold is disabled (Eq. 28 is linear; with the threshold the last 0.06 mm at shallow depths
//! would be left to the admittance alone).
//!
//! ```text
//! cargo run --release --example fig11 [-- --json] [--plot PATH]
//! cargo run --release --example fig11 -- --help
//! ```
//!
//! Prints the settling time (to 2 % of δ(0)) and the overshoot of each run as a table, or with
//! `--json` one object per line (`k_f`, `insertion_mm`, `settling_s`, `overshoot_mm`); the plot
//! (default `target/fig11.svg`) shows δ(t) of the first 10 s for both gains.

use std::error::Error;
use std::path::{Path, PathBuf};

use clap::Parser;
use endoctl::control::{Admittance, AdmittanceConfig};
use endoctl::deflection::FileModel;
use endoctl::ft::Wrench;
use endoctl::nalgebra::Vector3;
use plotters::prelude::*;
use serde::Serialize;

mod common;
use common::plot::{self, Layout};
use common::round;

/// The paper's Fig. 11: misalignment after a 3 mm offset, without and with the compensator.
#[derive(Parser, Debug)]
#[command(long_about = None)]
struct Args {
    /// One JSON object per line instead of the table.
    #[arg(long)]
    json: bool,
    /// Where to write the plot (default `target/fig11.svg`).
    #[arg(long, value_name = "PATH")]
    plot: Option<PathBuf>,
}

/// One line of `--json`.
#[derive(Serialize)]
struct RunReport {
    k_f: f64,
    insertion_mm: f64,
    /// `null` if δ did not settle within the horizon.
    settling_s: Option<f64>,
    overshoot_mm: f64,
}

const RATE_HZ: f64 = 100.0;
const HORIZON_S: f64 = 400.0;
const DELTA0_MM: f64 = 3.0;
const DEPTHS_MM: [f64; 5] = [2.0, 5.0, 8.0, 11.0, 14.0];
const GAINS: [f64; 2] = [0.02, 2.0];

struct Run {
    k_f: f64,
    insertion_mm: f64,
    trace: Vec<(f64, f64)>,
    settling_s: Option<f64>,
    overshoot_mm: f64,
}

fn simulate(file: &FileModel<f64>, k_f: f64, insertion_mm: f64) -> Result<Run, Box<dyn Error>> {
    let params = AdmittanceConfig::new(
        [0.4; 6],
        [40.0; 6],
        [0.8, 0.8, 0.0, 0.0, 0.0, 0.0],
        [1e6; 6],
    );
    let mut admittance = Admittance::new(&params, RATE_HZ)?;
    let l_unin = file.l_ata_mm() - insertion_mm;
    let compliance = file.compliance(l_unin);
    let dt = 1.0 / RATE_HZ;
    let steps = (HORIZON_S * RATE_HZ) as usize;
    let mut delta = DELTA0_MM;
    let mut trace = Vec::with_capacity(steps + 1);
    let mut last_outside = None;
    let mut overshoot: f64 = 0.0;
    for n in 0..=steps {
        let t = n as f64 * dt;
        trace.push((t, delta));
        if delta.abs() > 0.02 * DELTA0_MM {
            last_outside = Some(t);
        }
        overshoot = overshoot.max(-delta);
        let force = Vector3::new(-delta / compliance, 0.0, 0.0);
        let wrench = Wrench::new(force, Vector3::new(0.0, 0.0, l_unin).cross(&force));
        let v_adm = admittance.step(&(-wrench.to_vector()))?;
        let v_f = file.estimate(&wrench).map_or(0.0, |d| k_f * d.delta_mm.x);
        delta += (v_adm.x + v_f) * dt;
    }
    let settling_s = match last_outside {
        Some(t) if t + dt < HORIZON_S => Some(t + dt),
        Some(_) => None,
        None => Some(0.0),
    };
    Ok(Run {
        k_f,
        insertion_mm,
        trace,
        settling_s,
        overshoot_mm: overshoot,
    })
}

fn plot(runs: &[Run], path: &Path) -> Result<(), Box<dyn Error>> {
    let root = plot::canvas(path, (1100, 440))?;
    let panels = root.split_evenly((1, 2));
    let colors = [RED, BLUE, GREEN, MAGENTA, BLACK];
    for (panel, k_f) in panels.iter().zip(GAINS) {
        let mut chart = plot::chart(
            panel,
            Layout::new(20, 12, 36, 48),
            format!("k_f = {k_f}"),
            (0.0..10.0, "t (s)"),
            (-0.5..3.2, "misalignment δ (mm)"),
        )?;
        for (run, color) in runs.iter().filter(|r| r.k_f == k_f).zip(colors) {
            let points = run.trace.iter().copied().take_while(|(t, _)| *t <= 10.0);
            let label = format!("insertion {} mm", run.insertion_mm);
            plot::line(&mut chart, points, color, label)?;
        }
        plot::legend(&mut chart, SeriesLabelPosition::MiddleRight, 0.8)?;
    }
    root.present()?;
    Ok(())
}

fn main() -> Result<(), Box<dyn Error>> {
    let args = Args::parse();
    let json = args.json;
    let plot_path = match args.plot {
        Some(p) => p,
        None => {
            std::fs::create_dir_all("target")?;
            PathBuf::from("target/fig11.svg")
        }
    };
    // The paper's analysis is linear: no activation threshold (module docs).
    let file = FileModel::<f64>::protaper_s1().with_threshold(1e-9)?;
    let mut runs = Vec::new();
    for k_f in GAINS {
        for depth in DEPTHS_MM {
            runs.push(simulate(&file, k_f, depth)?);
        }
    }
    if json {
        for r in &runs {
            let report = RunReport {
                k_f: r.k_f,
                insertion_mm: r.insertion_mm,
                settling_s: r.settling_s.map(|s| round(s, 2)),
                overshoot_mm: round(r.overshoot_mm, 3),
            };
            println!("{}", serde_json::to_string(&report)?);
        }
    } else {
        println!("Fig. 11: δ(0) = {DELTA0_MM} mm, m_a 0.4, b_a 40, k_a 0.8, S1 file, {RATE_HZ} Hz");
        println!(
            "{:>6} {:>14} {:>10} {:>14} {:>14}",
            "k_f", "insertion_mm", "l_unin_mm", "settling_s", "overshoot_mm"
        );
        for r in &runs {
            let settling = r
                .settling_s
                .map_or(format!("> {HORIZON_S}"), |s| format!("{s:.2}"));
            println!(
                "{:>6} {:>14} {:>10} {:>14} {:>14.3}",
                r.k_f,
                r.insertion_mm,
                file.l_ata_mm() - r.insertion_mm,
                settling,
                r.overshoot_mm
            );
        }
        for k_f in GAINS {
            let s: Vec<f64> = runs
                .iter()
                .filter(|r| r.k_f == k_f)
                .filter_map(|r| r.settling_s)
                .collect();
            let (lo, hi) = s
                .iter()
                .fold((f64::MAX, 0.0f64), |(a, b), x| (a.min(*x), b.max(*x)));
            println!(
                "k_f = {k_f}: settling from {lo:.2} s to {hi:.2} s (ratio {:.1})",
                hi / lo.max(1e-9)
            );
        }
    }
    plot(&runs, &plot_path)?;
    if !json {
        println!("plot: {}", plot_path.display());
    }
    Ok(())
}
