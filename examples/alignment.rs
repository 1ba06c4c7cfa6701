//! The paper's Table V from the simulation: the file statically inserted with 0.2 N while the
//! patient simulator runs the slanted circle (r = 20 mm, depth 20 mm, 5° roll/pitch/yaw), for the
//! three controllers (a) admittance only, (b) admittance + flexibility compensator, (c) hybrid
//! position/force, at 2.5, 2.0 and 1.5 mm/s (`endoctl::host::sim::alignment`).
//!
//! ```text
//! cargo run --release --example alignment [-- --json] [--seed N] [--seconds S] [--plot PATH]
//! ```
//!
//! Each cell is the mean of the absolute value after the first 2 s of motion, over one full circle
//! (or `--seconds`). The table prints the simulated value with the paper's mean beside it
//! (`sim / paper`). The paper's values are the means of `shared/data/table_v.csv`, copied here as
//! reference data. `--json`: one object per line with `controller`, `speed_mm_s`, `e_mm`,
//! `e_deg`, `f_n`, `tau_mnm` (and the paper's values under `paper`). The plot (default
//! `target/alignment.svg`) shows e_x and e_y over time for (a) and (c) at 2.5 mm/s.

// Fixed-size arrays indexed by constant positions; a host tool, not library code.
#![allow(clippy::indexing_slicing)]

use std::error::Error;

use endoctl::control::Variant;
use endoctl::host::sim::alignment::{AlignmentConfig, AlignmentResult, run};
use plotters::prelude::*;

/// Paper Table V means: controller, speed, e_x, e_y, e_z (mm), e_φ, e_ψ, e_θ (deg), f_x, f_y, f_z
/// (N), τ_x, τ_y, τ_z (mN·m).
const PAPER: [(char, f64, [f64; 12]); 9] = [
    (
        'a',
        2.5,
        [
            2.3, 3.1, 0.8, 4.7, 3.5, 3.9, 0.45, 0.33, 0.22, 3.4, 2.9, 1.9,
        ],
    ),
    (
        'a',
        2.0,
        [
            2.5, 2.8, 0.7, 4.4, 4.0, 3.9, 0.34, 0.23, 0.23, 2.7, 2.0, 2.2,
        ],
    ),
    (
        'a',
        1.5,
        [
            2.3, 2.5, 0.6, 3.8, 4.5, 3.9, 0.28, 0.19, 0.22, 2.3, 2.4, 1.1,
        ],
    ),
    (
        'b',
        2.5,
        [
            2.6, 2.5, 0.6, 3.8, 2.9, 4.1, 0.36, 0.23, 0.22, 1.8, 1.5, 2.7,
        ],
    ),
    (
        'b',
        2.0,
        [
            2.7, 2.8, 0.6, 4.4, 3.1, 4.2, 0.28, 0.18, 0.22, 2.3, 1.5, 1.6,
        ],
    ),
    (
        'b',
        1.5,
        [
            2.5, 2.9, 0.6, 4.2, 3.4, 4.3, 0.23, 0.15, 0.22, 2.1, 2.0, 1.3,
        ],
    ),
    (
        'c',
        2.5,
        [
            0.6, 0.8, 0.5, 1.0, 1.2, 1.0, 0.27, 0.13, 0.21, 2.4, 2.5, 1.4,
        ],
    ),
    (
        'c',
        2.0,
        [
            0.6, 0.5, 0.4, 0.7, 1.2, 0.8, 0.23, 0.13, 0.21, 2.2, 3.1, 1.0,
        ],
    ),
    (
        'c',
        1.5,
        [
            0.5, 0.6, 0.3, 0.8, 0.7, 0.8, 0.23, 0.13, 0.21, 3.0, 1.8, 3.3,
        ],
    ),
];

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

fn list(xs: &[f64]) -> String {
    let s: Vec<String> = xs.iter().map(|x| format!("{x:.4}")).collect();
    format!("[{}]", s.join(","))
}

fn plot(path: &str, a: &AlignmentResult, c: &AlignmentResult) -> Result<(), Box<dyn Error>> {
    let t_end = a.trace.last().map_or(1.0, |s| s.t_s).max(1.0);
    let root = SVGBackend::new(path, (1200, 500)).into_drawing_area();
    root.fill(&WHITE)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            "Table V at 2.5 mm/s: lateral error e_x, e_y in {F} — (a) admittance only vs (c) hybrid",
            ("sans-serif", 18),
        )
        .margin(12)
        .x_label_area_size(35)
        .y_label_area_size(50)
        .build_cartesian_2d(0.0..t_end, -3.0..3.0f64)?;
    chart
        .configure_mesh()
        .x_desc("t (s)")
        .y_desc("error (mm)")
        .draw()?;
    let series = [
        (a, 0, RED, "(a) e_x"),
        (a, 1, MAGENTA, "(a) e_y"),
        (c, 0, BLUE, "(c) e_x"),
        (c, 1, GREEN, "(c) e_y"),
    ];
    for (r, i, color, name) in series {
        chart
            .draw_series(LineSeries::new(
                r.trace.iter().map(|s| (s.t_s, s.error[i])),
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
    root.present()?;
    Ok(())
}

fn main() -> Result<(), Box<dyn Error>> {
    let args: Vec<String> = std::env::args().collect();
    let get = |name: &str| {
        args.iter()
            .position(|a| a == name)
            .and_then(|i| args.get(i + 1))
            .cloned()
    };
    let json = args.iter().any(|a| a == "--json");
    let seed: u64 = get("--seed").map_or(Ok(1), |s| s.parse())?;
    let seconds: Option<f64> = get("--seconds").map(|s| s.parse()).transpose()?;
    let plot_path = match get("--plot") {
        Some(p) => p,
        None => {
            std::fs::create_dir_all("target")?;
            "target/alignment.svg".to_string()
        }
    };
    let wall = std::time::Instant::now();
    let mut results = Vec::new();
    let mut simulated = 0.0;
    for (label, speed, paper) in PAPER {
        let variant = Variant::from_label(label).ok_or("bad label")?;
        let mut config = AlignmentConfig::new(seed, variant, speed);
        if let Some(s) = seconds {
            config.duration_s = s;
        }
        simulated += config.settle_s + config.duration_s;
        let r = run(&config)?;
        results.push((r, paper));
    }
    let wall_s = wall.elapsed().as_secs_f64();
    if json {
        for (r, paper) in &results {
            let v = values(r);
            println!(
                "{{\"controller\":\"{}\",\"speed_mm_s\":{},\"e_mm\":{},\"e_deg\":{},\"f_n\":{},\"tau_mnm\":{},\"max_lateral_error_mm\":{:.4},\"paper\":{{\"e_mm\":{},\"e_deg\":{},\"f_n\":{},\"tau_mnm\":{}}}}}",
                r.controller,
                r.speed_mm_s,
                list(&v[0..3]),
                list(&v[3..6]),
                list(&v[6..9]),
                list(&v[9..12]),
                r.max_lateral_mm,
                list(&paper[0..3]),
                list(&paper[3..6]),
                list(&paper[6..9]),
                list(&paper[9..12]),
            );
        }
    } else {
        println!(
            "Table V, simulated / paper (means of |x| after the first 2 s of motion; seed {seed})"
        );
        println!(
            "controller,speed_mm_s,e_x,e_y,e_z,e_phi,e_psi,e_theta,f_x,f_y,f_z,tau_x,tau_y,tau_z"
        );
        for (r, paper) in &results {
            let v = values(r);
            let cells: Vec<String> = v
                .iter()
                .zip(paper)
                .enumerate()
                .map(|(i, (s, p))| {
                    if (6..9).contains(&i) {
                        format!("{s:.2}/{p:.2}")
                    } else {
                        format!("{s:.2}/{p:.1}")
                    }
                })
                .collect();
            println!("{},{},{}", r.controller, r.speed_mm_s, cells.join(","));
        }
        println!(
            "units: e mm and degrees, f N, tau mN·m; {simulated:.0} s simulated in {wall_s:.2} s wall ({:.0}× real time)",
            simulated / wall_s
        );
    }
    let find = |c: char| {
        results
            .iter()
            .find(|(r, _)| r.controller == c && r.speed_mm_s == 2.5)
            .map(|(r, _)| r)
    };
    if let (Some(a), Some(c)) = (find('a'), find('c')) {
        plot(&plot_path, a, c)?;
        if !json {
            println!("plot: {plot_path}");
        }
    }
    Ok(())
}
