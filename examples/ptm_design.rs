//! The paper's PTM design analyses (§4) for the Table I posterior layout, with endoctl's design
//! tools: the anchor search (Eqs. 7–11, Fig. 5), the Monte Carlo error analysis (Fig. 6), the
//! workspace and dexterity map (Fig. 7a) and the string interference along a random trajectory
//! (Fig. 7b), each printed beside the paper's figures, with SVG plots.
//!
//! ```text
//! cargo run --release --example ptm_design [-- --quick] [--json] [--out DIR] [--threads N]
//!                                          [--search-sample K] [--skip-search]
//! ```
//! - `--quick`: a small search (120 candidates over 27,195 poses at 2 mm / 2.5°) and a 500 s
//!   trajectory, for CI; the Monte Carlo (50,000 draws) and the workspace (81³ points) keep the
//!   paper's sizes.
//! - default (full): the paper's sizes everywhere: 4,060 candidates × 1,259,441 poses, 50,000
//!   draws, 40 mm cube at 0.5 mm, 5000 s at 100 Hz.
//! - `--search-sample K`: search only every K-th candidate of the set and extrapolate the time.
//! - `--json`: one summary object on stdout (no progress bars, no table).
//! - Plots go to `DIR` (default `target/ptm_design`): `loss.svg`, `mc_errors.svg`,
//!   `workspace.svg`, `interference.svg`.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing)]

use std::error::Error;
use std::fmt::Write as _;
use std::time::Instant;

use endoctl::host::ptm_design::*;
use endoctl::ptm::Geometry;
use plotters::prelude::*;

const PAPER_THETA: [f64; 3] = [1.15, 1.23, 2.67];

struct Args {
    quick: bool,
    json: bool,
    out: String,
    threads: usize,
    sample: usize,
    skip_search: bool,
}

fn args() -> Result<Args, Box<dyn Error>> {
    let v: Vec<String> = std::env::args().skip(1).collect();
    let value = |flag: &str| -> Result<Option<String>, Box<dyn Error>> {
        match v.iter().position(|a| a == flag) {
            Some(i) => Ok(Some(
                v.get(i + 1)
                    .cloned()
                    .ok_or(format!("{flag} needs a value"))?,
            )),
            None => Ok(None),
        }
    };
    for a in &v {
        if a.starts_with("--")
            && ![
                "--quick",
                "--json",
                "--out",
                "--threads",
                "--search-sample",
                "--skip-search",
            ]
            .contains(&a.as_str())
        {
            return Err(format!("unknown flag {a}").into());
        }
    }
    Ok(Args {
        quick: v.iter().any(|a| a == "--quick"),
        json: v.iter().any(|a| a == "--json"),
        out: value("--out")?.unwrap_or_else(|| "target/ptm_design".into()),
        threads: value("--threads")?
            .map(|s| s.parse())
            .transpose()?
            .unwrap_or(0),
        sample: value("--search-sample")?
            .map(|s| s.parse())
            .transpose()?
            .unwrap_or(1)
            .max(1),
        skip_search: v.iter().any(|a| a == "--skip-search"),
    })
}

fn main() -> Result<(), Box<dyn Error>> {
    let a = args()?;
    std::fs::create_dir_all(&a.out)?;
    let say = |s: String| {
        if !a.json {
            println!("{s}");
        }
    };
    let placement = Placement::table_i();
    let geometry = Geometry::<f64>::posterior();
    let mut json = String::from("{");
    let mut put = |k: &str, v: String| {
        if json.len() > 1 {
            json.push(',');
        }
        let _ = write!(json, "\"{k}\":{v}");
    };
    put(
        "mode",
        format!("\"{}\"", if a.quick { "quick" } else { "full" }),
    );

    // ---- 1. Anchor search (Eqs. 7–11, Fig. 5) ----
    let (cand_spec, pose_spec) = if a.quick {
        (
            CandidateSpec::spread(19.0, 3f64.to_radians(), 177f64.to_radians(), 10)?,
            PoseSetSpec::s1(2.0, 2.5),
        )
    } else {
        (CandidateSpec::paper(), PoseSetSpec::paper())
    };
    let poses = PoseSet::new(pose_spec, placement)?;
    let mut cfg = SearchConfig::default();
    cfg.threads = a.threads;
    cfg.progress = !a.json;
    let paper_layout = Candidate::from_anchors(*geometry.anchors());
    let paper = evaluate_candidate(&paper_layout, &poses, &cfg)?;
    if !a.skip_search {
        let all = cand_spec.generate()?;
        let cands: Vec<Candidate> = all.iter().copied().step_by(a.sample).collect();
        say(format!(
            "== anchor search: {} of {} candidates × {} poses ({} positions × {} tilts), {} thread(s)",
            cands.len(),
            all.len(),
            poses.len(),
            poses.positions().len(),
            poses.tilts().len(),
            if a.threads == 0 {
                rayon_threads()
            } else {
                a.threads
            }
        ));
        let report = search(&cands, &poses, &cfg)?;
        let secs = report.elapsed.as_secs_f64();
        let rate = report.evals_per_s_per_core();
        say(format!(
            "   {:.1} s, {} pose evaluations, {:.2} M evaluations/s/core; {} valid",
            secs,
            report.evaluations,
            rate / 1e6,
            report.valid_count()
        ));
        if a.sample > 1 {
            say(format!(
                "   sample of 1 in {}: full search extrapolated to {:.0} s (not run)",
                a.sample,
                secs * all.len() as f64 / cands.len() as f64
            ));
        }
        let mut rules = [0usize; 4];
        for r in &report.results {
            if let CandidateOutcome::Invalid { rule, .. } = r.outcome {
                rules[rule as usize] += 1;
            }
        }
        say(format!(
            "   invalid: geometry {}, stroke {}, collision {}, condition {}",
            rules[0], rules[1], rules[2], rules[3]
        ));
        put("candidates", report.results.len().to_string());
        put("candidates_in_set", all.len().to_string());
        put("poses", poses.len().to_string());
        put("valid_candidates", report.valid_count().to_string());
        put("search_s", format!("{secs:.3}"));
        put("search_threads", report.threads.to_string());
        put("evaluations", report.evaluations.to_string());
        put("evals_per_s_per_core", format!("{rate:.0}"));
        put(
            "invalid_by_rule",
            format!(
                "{{\"geometry\":{},\"stroke\":{},\"collision\":{},\"condition\":{}}}",
                rules[0], rules[1], rules[2], rules[3]
            ),
        );
        if let Some(best) = report.best_result() {
            print_outcome(&say, "optimum found", best);
            put("best_theta_rad", fmt3(&best.candidate.theta_rad));
            put_outcome(&mut put, "best", best);
        }
        say(format!(
            "   paper's optimum θ = {:?} rad; nearest candidate in this set: {}",
            PAPER_THETA,
            nearest(&report, &PAPER_THETA)
                .map(|(r, rank)| if rank == 0 {
                    format!("θ = {} (invalid)", fmt3(&r.candidate.theta_rad))
                } else {
                    format!(
                        "θ = {} (loss rank {rank} of {})",
                        fmt3(&r.candidate.theta_rad),
                        report.valid_count()
                    )
                })
                .unwrap_or_else(|| "none".into())
        ));
        plot_loss(&report, &paper, &format!("{}/loss.svg", a.out))?;
    }
    if a.skip_search {
        put("evals_per_s_per_core", "null".into());
    }
    print_outcome(&say, "Table I layout", &paper);
    put_outcome(&mut put, "table_i", &paper);
    put("paper_theta_rad", fmt3(&PAPER_THETA));

    // ---- 2. Monte Carlo (Fig. 6) ----
    let truth = poses.registered_pose();
    let mc_spec = MonteCarloSpec::paper(truth, placement.tip_in_base_mm());
    let mut mc_spec = mc_spec;
    mc_spec.threads = a.threads;
    let t = Instant::now();
    let mc = monte_carlo(&geometry, &mc_spec)?;
    let s = mc.subset(0.2, 1.0);
    say(format!(
        "== Monte Carlo: {} draws at the registered pose, errors U[0, 0.4) mm, guess 20 mm away ({:.2} s, {} solver failures)",
        mc.draws.len(),
        t.elapsed().as_secs_f64(),
        mc.failures
    ));
    say(format!("   {:<44} {:>10} {:>10}", "", "endoctl", "paper"));
    say(format!(
        "   {:<44} {:>10} {:>10}",
        "draws with largest string error < 0.2 mm", s.count, 774
    ));
    say(format!(
        "   {:<44} {:>10} {:>10}",
        "  of those, {A}-origin error > 1 mm", s.origin_above, 30
    ));
    say(format!(
        "   {:<44} {:>10.3} {:>10}",
        "  of those, max {A}-origin error (mm)", s.origin_max_mm, 1.38
    ));
    say(format!(
        "   {:<44} {:>10} {:>10}",
        "  of those, file-tip error > 1 mm", s.tip_above, "-"
    ));
    say(format!(
        "   {:<44} {:>10.3} {:>10}",
        "  of those, max file-tip error (mm)", s.tip_max_mm, "-"
    ));
    say(format!(
        "   {:<44} {:>10.3} {:>10}",
        "  of those, max orientation error (deg)", s.orientation_max_deg, "-"
    ));
    let all = mc.subset(1.0, 1.0);
    say(format!(
        "   all draws: {{A}}-origin error max {:.3} mm, {} above 1 mm; file tip max {:.3} mm",
        all.origin_max_mm, all.origin_above, all.tip_max_mm
    ));
    put("mc_draws", mc.draws.len().to_string());
    put("mc_failures", mc.failures.to_string());
    put("mc_point", "\"anchor_origin\"".into());
    put("mc_below_0_2mm", s.count.to_string());
    put("mc_above_1mm_of_those", s.origin_above.to_string());
    put(
        "mc_max_error_mm_of_those",
        format!("{:.4}", s.origin_max_mm),
    );
    put("mc_tip_above_1mm_of_those", s.tip_above.to_string());
    put(
        "mc_tip_max_error_mm_of_those",
        format!("{:.4}", s.tip_max_mm),
    );
    put(
        "mc_max_orientation_error_deg_of_those",
        format!("{:.4}", s.orientation_max_deg),
    );
    put("mc_all_max_error_mm", format!("{:.4}", all.origin_max_mm));
    // The same at ᴮT_A = identity, in case the paper's "origin" is the origin of {B}.
    let mc_id = monte_carlo(&geometry, &{
        let mut s = mc_spec;
        s.truth = endoctl::nalgebra::Isometry3::identity();
        s
    })?;
    let si = mc_id.subset(0.2, 1.0);
    say(format!(
        "   at ᴮT_A = identity instead: {} below 0.2 mm; {{A}} origin: {} above 1 mm, max {:.3} mm; file tip: {} above 1 mm, max {:.3} mm; {} solver failures",
        si.count, si.origin_above, si.origin_max_mm, si.tip_above, si.tip_max_mm, mc_id.failures
    ));
    put("mc_identity_below_0_2mm", si.count.to_string());
    put(
        "mc_identity_above_1mm_of_those",
        si.origin_above.to_string(),
    );
    put(
        "mc_identity_max_error_mm_of_those",
        format!("{:.4}", si.origin_max_mm),
    );
    put(
        "mc_identity_tip_above_1mm_of_those",
        si.tip_above.to_string(),
    );
    put(
        "mc_identity_tip_max_error_mm_of_those",
        format!("{:.4}", si.tip_max_mm),
    );
    put("mc_identity_failures", mc_id.failures.to_string());
    // Sensitivity: the same draws' magnitudes with random signs (not the paper's stated model).
    let mc_sign = monte_carlo(&geometry, &{
        let mut s = mc_spec;
        s.random_sign = true;
        s
    })?;
    let ss = mc_sign.subset(0.2, 1.0);
    say(format!(
        "   with random signs (errors in ±[0, 0.4) mm, not the paper's model): {} below 0.2 mm; {{A}} origin: {} above 1 mm, max {:.3} mm; {} solver failures",
        ss.count, ss.origin_above, ss.origin_max_mm, mc_sign.failures
    ));
    put("mc_signed_below_0_2mm", ss.count.to_string());
    put("mc_signed_above_1mm_of_those", ss.origin_above.to_string());
    put(
        "mc_signed_max_error_mm_of_those",
        format!("{:.4}", ss.origin_max_mm),
    );
    plot_mc(&mc, &format!("{}/mc_errors.svg", a.out))?;

    // ---- 3. Workspace (Fig. 7a) ----
    let mut ws_spec = WorkspaceSpec::paper();
    ws_spec.threads = a.threads;
    let t = Instant::now();
    let ws = workspace(&geometry, &placement, &ws_spec)?;
    say(format!(
        "== workspace: {}³ points at {} mm, ±{}° dexterity ({}×{} tilts), stroke ±{} mm ({:.2} s)",
        ws.n,
        ws_spec.step_mm,
        ws_spec.dexterity_deg,
        ws_spec.dexterity_steps,
        ws_spec.dexterity_steps,
        ws_spec.half_stroke_mm,
        t.elapsed().as_secs_f64()
    ));
    say(format!(
        "   {:.1} % of the 40 mm cube is workspace; required cylinder inside: {} ({} of {} cylinder points outside) — paper: wholly inside",
        100.0 * ws.fraction,
        ws.contains_cylinder(),
        ws.cylinder_points_outside,
        ws.cylinder_points
    ));
    put("workspace_points", (ws.n * ws.n * ws.n).to_string());
    put("workspace_fraction", format!("{:.4}", ws.fraction));
    put(
        "workspace_contains_cylinder",
        ws.contains_cylinder().to_string(),
    );
    put(
        "workspace_cylinder_points_outside",
        ws.cylinder_points_outside.to_string(),
    );
    plot_workspace(&ws, &ws_spec, &format!("{}/workspace.svg", a.out))?;

    // ---- 4. Interference (Fig. 7b) and the trajectory test ----
    let mut tr = TrajectorySpec::paper();
    if a.quick {
        tr.duration_s = 500.0;
    }
    let t = Instant::now();
    let it = interference(&geometry, &placement, &cfg.handpiece, &tr)?;
    say(format!(
        "== interference: {} s at {} Hz ({} samples, {:.2} s), tip ≤ {} mm/s, tilt ≤ {}°",
        tr.duration_s,
        1.0 / tr.dt_s,
        it.samples,
        t.elapsed().as_secs_f64(),
        tr.max_speed_mm_s,
        tr.region.tilt_max_deg
    ));
    say(format!(
        "   min string–handpiece distance {:.3} mm ({}); paper 1.1 mm (s4–h5) with its own, unpublished prism",
        it.min_string_handpiece.0, it.min_string_handpiece.1
    ));
    say(format!(
        "   min string–string distance {:.3} mm ({}); prism pierced at {} samples",
        it.min_string_string.0, it.min_string_string.1, it.penetrations
    ));
    say(format!(
        "   warm-started FK along it: max error {:.2e} mm / {:.2e}°, {} failures, {:.2} iterations/sample (paper 3.32e-13 mm / 2.70e-13°)",
        it.fk_max_error_mm, it.fk_max_error_deg, it.fk_failures, it.fk_mean_iterations
    ));
    put("interference_samples", it.samples.to_string());
    put(
        "min_string_handpiece_mm",
        format!("{:.4}", it.min_string_handpiece.0),
    );
    put(
        "min_string_handpiece_pair",
        format!("\"{}\"", it.min_string_handpiece.1),
    );
    put(
        "min_string_string_mm",
        format!("{:.4}", it.min_string_string.0),
    );
    put(
        "min_string_string_pair",
        format!("\"{}\"", it.min_string_string.1),
    );
    put("penetrations", it.penetrations.to_string());
    put("fk_max_error_mm", format!("{:.3e}", it.fk_max_error_mm));
    put("fk_max_error_deg", format!("{:.3e}", it.fk_max_error_deg));
    put("fk_failures", it.fk_failures.to_string());
    plot_interference(&it, &format!("{}/interference.svg", a.out))?;
    say(format!(
        "plots: {}/{{loss,mc_errors,workspace,interference}}.svg",
        a.out
    ));
    json.push('}');
    if a.json {
        println!("{json}");
    }
    Ok(())
}

fn rayon_threads() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

fn fmt3(t: &[f64; 3]) -> String {
    format!("[{:.4},{:.4},{:.4}]", t[0], t[1], t[2])
}

fn print_outcome(say: &dyn Fn(String), what: &str, r: &CandidateResult) {
    match r.outcome {
        CandidateOutcome::Valid {
            loss,
            mean_condition,
            max_condition,
            min_distance_mm,
            min_pair,
            max_displacement_mm,
        } => say(format!(
            "   {what}: θ = {} rad: loss {loss:.3} = 0.4 × mean cond {mean_condition:.2} (max {max_condition:.1}) − min distance {min_distance_mm:.3} mm ({min_pair}) + max displacement {max_displacement_mm:.2} mm",
            fmt3(&r.candidate.theta_rad)
        )),
        CandidateOutcome::Invalid { rule, value, .. } => say(format!(
            "   {what}: θ = {} rad: invalid ({rule:?}, {value:.3})",
            fmt3(&r.candidate.theta_rad)
        )),
    }
}

fn put_outcome(put: &mut dyn FnMut(&str, String), prefix: &str, r: &CandidateResult) {
    match r.outcome {
        CandidateOutcome::Valid {
            loss,
            mean_condition,
            max_condition,
            min_distance_mm,
            min_pair,
            max_displacement_mm,
        } => {
            put(&format!("{prefix}_loss"), format!("{loss:.4}"));
            put(
                &format!("{prefix}_mean_condition"),
                format!("{mean_condition:.4}"),
            );
            put(
                &format!("{prefix}_max_condition"),
                format!("{max_condition:.3}"),
            );
            put(
                &format!("{prefix}_min_distance_mm"),
                format!("{min_distance_mm:.4}"),
            );
            put(&format!("{prefix}_min_pair"), format!("\"{min_pair}\""));
            put(
                &format!("{prefix}_max_displacement_mm"),
                format!("{max_displacement_mm:.4}"),
            );
        }
        CandidateOutcome::Invalid { rule, .. } => {
            put(&format!("{prefix}_invalid"), format!("\"{rule:?}\""))
        }
    }
}

/// The candidate of the report closest to θ (max-norm over the three angles) and its loss rank.
fn nearest<'a>(report: &'a SearchReport, theta: &[f64; 3]) -> Option<(&'a CandidateResult, usize)> {
    let dist = |r: &CandidateResult| {
        r.candidate
            .theta_rad
            .iter()
            .zip(theta)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max)
    };
    let best = report
        .results
        .iter()
        .min_by(|a, b| dist(a).total_cmp(&dist(b)))?;
    let rank = match best.loss() {
        Some(l) => {
            1 + report
                .results
                .iter()
                .filter_map(|r| r.loss())
                .filter(|x| *x < l)
                .count()
        }
        None => 0,
    };
    Some((best, rank))
}

fn plot_loss(
    report: &SearchReport,
    paper: &CandidateResult,
    path: &str,
) -> Result<(), Box<dyn Error>> {
    let pts: Vec<(f64, f64)> = report
        .results
        .iter()
        .enumerate()
        .filter_map(|(i, r)| r.loss().map(|l| (i as f64, l)))
        .collect();
    let (lo, hi) = pts
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p.1), b.max(p.1))
        });
    let (lo, hi) = if lo.is_finite() {
        (lo.min(paper.loss().unwrap_or(lo)) - 1.0, hi + 1.0)
    } else {
        (0.0, 1.0)
    };
    let root = SVGBackend::new(path, (900, 480)).into_drawing_area();
    root.fill(&WHITE)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            "Loss over valid candidates (cf. Fig. 5)",
            ("sans-serif", 20),
        )
        .margin(10)
        .x_label_area_size(36)
        .y_label_area_size(56)
        .build_cartesian_2d(0f64..report.results.len().max(1) as f64, lo..hi)?;
    chart
        .configure_mesh()
        .x_desc("candidate index")
        .y_desc("loss")
        .draw()?;
    chart.draw_series(
        pts.iter()
            .map(|&(x, y)| Circle::new((x, y), 2, BLUE.filled())),
    )?;
    if let Some(i) = report.best
        && let Some(l) = report.results[i].loss()
    {
        {
            chart
                .draw_series(std::iter::once(Circle::new(
                    (i as f64, l),
                    6,
                    RED.stroke_width(2),
                )))?
                .label(format!(
                    "optimum θ = {}",
                    fmt3(&report.results[i].candidate.theta_rad)
                ))
                .legend(|(x, y)| Circle::new((x, y), 5, RED.stroke_width(2)));
        }
    }
    if let Some(l) = paper.loss() {
        chart
            .draw_series(LineSeries::new(
                [(0.0, l), (report.results.len() as f64, l)],
                BLACK.stroke_width(1),
            ))?
            .label(format!("Table I layout: {l:.2}"))
            .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], BLACK));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()?;
    root.present()?;
    Ok(())
}

fn plot_mc(mc: &MonteCarloReport, path: &str) -> Result<(), Box<dyn Error>> {
    let root = SVGBackend::new(path, (900, 480)).into_drawing_area();
    root.fill(&WHITE)?;
    let top = mc
        .bins
        .iter()
        .map(|b| b.tip_max_mm.max(b.origin_max_mm))
        .fold(0.0, f64::max)
        .max(0.1)
        * 1.1;
    let hi = mc.bins.last().map_or(0.4, |b| b.hi_mm);
    let mut chart = ChartBuilder::on(&root)
        .caption(
            "Position error vs largest string error (cf. Fig. 6)",
            ("sans-serif", 20),
        )
        .margin(10)
        .x_label_area_size(36)
        .y_label_area_size(56)
        .build_cartesian_2d(0f64..hi, 0f64..top)?;
    chart
        .configure_mesh()
        .x_desc("largest string error (mm)")
        .y_desc("position error (mm)")
        .draw()?;
    let w = mc.bins.first().map_or(0.02, |b| b.hi_mm - b.lo_mm);
    chart
        .draw_series(mc.bins.iter().filter(|b| b.count > 0).map(|b| {
            Rectangle::new(
                [
                    (b.lo_mm + 0.1 * w, 0.0),
                    (b.lo_mm + 0.5 * w, b.origin_max_mm),
                ],
                BLUE.mix(0.6).filled(),
            )
        }))?
        .label("{A} origin: max per bin")
        .legend(|(x, y)| Rectangle::new([(x, y - 4), (x + 12, y + 4)], BLUE.mix(0.6).filled()));
    chart
        .draw_series(mc.bins.iter().filter(|b| b.count > 0).map(|b| {
            Rectangle::new(
                [(b.lo_mm + 0.5 * w, 0.0), (b.lo_mm + 0.9 * w, b.tip_max_mm)],
                RED.mix(0.5).filled(),
            )
        }))?
        .label("file tip: max per bin")
        .legend(|(x, y)| Rectangle::new([(x, y - 4), (x + 12, y + 4)], RED.mix(0.5).filled()));
    chart
        .draw_series(LineSeries::new(
            mc.bins
                .iter()
                .filter(|b| b.count > 0)
                .map(|b| (0.5 * (b.lo_mm + b.hi_mm), b.origin_mean_mm)),
            BLACK.stroke_width(2),
        ))?
        .label("{A} origin: mean per bin")
        .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], BLACK));
    chart
        .draw_series(LineSeries::new(
            [(0.2, 0.0), (0.2, top)],
            GREEN.stroke_width(1),
        ))?
        .label("0.2 mm")
        .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], GREEN));
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()?;
    root.present()?;
    Ok(())
}

fn plot_workspace(
    ws: &WorkspaceReport,
    spec: &WorkspaceSpec,
    path: &str,
) -> Result<(), Box<dyn Error>> {
    // The plane x = 0 of {P} through the canal axis: lateral y against depth z.
    let n = ws.n;
    let i = n / 2;
    let h = ws.step_mm;
    let p0 = ws.point(0, 0, 0);
    let p1 = ws.point(n - 1, n - 1, n - 1);
    let root = SVGBackend::new(path, (640, 640)).into_drawing_area();
    root.fill(&WHITE)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            "Workspace slice x = 0 of {P} (cf. Fig. 7a)",
            ("sans-serif", 20),
        )
        .margin(10)
        .x_label_area_size(36)
        .y_label_area_size(48)
        .build_cartesian_2d(p0.y - h..p1.y + h, p0.z - h..p1.z + h)?;
    chart
        .configure_mesh()
        .x_desc("y of {P} (mm)")
        .y_desc("depth z of {P} (mm)")
        .draw()?;
    chart
        .draw_series(
            (0..n)
                .flat_map(|j| (0..n).map(move |k| (j, k)))
                .filter(|&(j, k)| ws.is_inside(i, j, k))
                .map(|(j, k)| {
                    let p = ws.point(i, j, k);
                    Rectangle::new(
                        [
                            (p.y - 0.5 * h, p.z - 0.5 * h),
                            (p.y + 0.5 * h, p.z + 0.5 * h),
                        ],
                        BLUE.mix(0.35).filled(),
                    )
                }),
        )?
        .label("workspace (stroke, ±5° dexterity)")
        .legend(|(x, y)| Rectangle::new([(x, y - 4), (x + 12, y + 4)], BLUE.mix(0.35).filled()));
    let c = &spec.cylinder;
    chart
        .draw_series(LineSeries::new(
            [
                (-c.radius_mm, c.depth_min_mm),
                (c.radius_mm, c.depth_min_mm),
                (c.radius_mm, c.depth_max_mm),
                (-c.radius_mm, c.depth_max_mm),
                (-c.radius_mm, c.depth_min_mm),
            ],
            RED.stroke_width(2),
        ))?
        .label("required cylinder")
        .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], RED));
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()?;
    root.present()?;
    Ok(())
}

fn plot_interference(it: &InterferenceReport, path: &str) -> Result<(), Box<dyn Error>> {
    let root = SVGBackend::new(path, (900, 420)).into_drawing_area();
    root.fill(&WHITE)?;
    let t1 = it.series.last().map_or(1.0, |s| s.0).max(1.0);
    let top = it
        .series
        .iter()
        .map(|s| s.1.max(s.2))
        .fold(0.0, f64::max)
        .max(1.0)
        * 1.1;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            "Smallest distances along the trajectory (cf. Fig. 7b)",
            ("sans-serif", 20),
        )
        .margin(10)
        .x_label_area_size(36)
        .y_label_area_size(48)
        .build_cartesian_2d(0.0..t1, 0.0..top)?;
    chart
        .configure_mesh()
        .x_desc("time (s)")
        .y_desc("distance (mm)")
        .draw()?;
    chart
        .draw_series(LineSeries::new(it.series.iter().map(|s| (s.0, s.1)), BLUE))?
        .label("string–handpiece edge")
        .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], BLUE));
    chart
        .draw_series(LineSeries::new(it.series.iter().map(|s| (s.0, s.2)), RED))?
        .label("string–string")
        .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], RED));
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()?;
    root.present()?;
    Ok(())
}
