//! The paper's PTM design analyses (§4) for the Table I posterior layout, with endoctl's design
//! tools: the anchor search (Eqs. 7–11, Fig. 5), the Monte Carlo error analysis (Fig. 6), the
//! workspace and dexterity map (Fig. 7a) and the string interference along a random trajectory
//! (Fig. 7b), each printed beside the paper's figures, with SVG plots.
//!
//! ```text
//! cargo run --release --example ptm_design [-- --quick] [--json] [--out DIR] [--threads N]
//!                                          [--search-sample K] [--skip-search]
//! cargo run --release --example ptm_design -- --help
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

// Fixed-size arrays indexed by constant positions; a host tool, not library code.
#![allow(clippy::indexing_slicing)]

use std::error::Error;
use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::Parser;
use endoctl::host::ptm_design::*;
use endoctl::ptm::Geometry;
use plotters::prelude::*;
use serde_json::{Map, Value, json};

mod common;
use common::plot::{self, Layout};
use common::{round, round_all, round_e};

const PAPER_THETA: [f64; 3] = [1.15, 1.23, 2.67];

/// The paper's PTM design analyses (§4) for the Table I layout, with SVG plots.
#[derive(Parser, Debug)]
#[command(long_about = None)]
struct Args {
    /// A small search and a 500 s trajectory (for CI); the rest at the paper's sizes.
    #[arg(long)]
    quick: bool,
    /// One summary object on stdout (no progress bars, no table).
    #[arg(long)]
    json: bool,
    /// Folder for the plots.
    #[arg(long, value_name = "DIR", default_value = "target/ptm_design")]
    out: PathBuf,
    /// Worker threads (0 = one per core).
    #[arg(long, value_name = "N", default_value_t = 0)]
    threads: usize,
    /// Search only every K-th candidate of the set and extrapolate the time.
    #[arg(long = "search-sample", value_name = "K", default_value_t = 1)]
    sample: usize,
    /// Skip the anchor search.
    #[arg(long)]
    skip_search: bool,
}

fn main() -> Result<(), Box<dyn Error>> {
    let mut a = Args::parse();
    a.sample = a.sample.max(1);
    std::fs::create_dir_all(&a.out)?;
    let say = |s: String| {
        if !a.json {
            println!("{s}");
        }
    };
    let placement = Placement::table_i();
    let geometry = Geometry::<f64>::posterior();
    // The summary, its keys in the order they are put (serde_json's `preserve_order`).
    let mut json = Map::new();
    let mut put = |k: &str, v: Value| {
        json.insert(k.to_owned(), v);
    };
    put("mode", json!(if a.quick { "quick" } else { "full" }));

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
        put("candidates", json!(report.results.len()));
        put("candidates_in_set", json!(all.len()));
        put("poses", json!(poses.len()));
        put("valid_candidates", json!(report.valid_count()));
        put("search_s", json!(round(secs, 3)));
        put("search_threads", json!(report.threads));
        put("evaluations", json!(report.evaluations));
        put("evals_per_s_per_core", json!(round(rate, 0)));
        put(
            "invalid_by_rule",
            json!({"geometry": rules[0], "stroke": rules[1], "collision": rules[2], "condition": rules[3]}),
        );
        if let Some(best) = report.best_result() {
            print_outcome(&say, "optimum found", best);
            put(
                "best_theta_rad",
                json!(round_all(best.candidate.theta_rad, 4)),
            );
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
        plot_loss(&report, &paper, &a.out.join("loss.svg"))?;
    }
    if a.skip_search {
        put("evals_per_s_per_core", Value::Null);
    }
    print_outcome(&say, "Table I layout", &paper);
    put_outcome(&mut put, "table_i", &paper);
    put("paper_theta_rad", json!(round_all(PAPER_THETA, 4)));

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
    put("mc_draws", json!(mc.draws.len()));
    put("mc_failures", json!(mc.failures));
    put("mc_point", json!("anchor_origin"));
    put("mc_below_0_2mm", json!(s.count));
    put("mc_above_1mm_of_those", json!(s.origin_above));
    put("mc_max_error_mm_of_those", json!(round(s.origin_max_mm, 4)));
    put("mc_tip_above_1mm_of_those", json!(s.tip_above));
    put(
        "mc_tip_max_error_mm_of_those",
        json!(round(s.tip_max_mm, 4)),
    );
    put(
        "mc_max_orientation_error_deg_of_those",
        json!(round(s.orientation_max_deg, 4)),
    );
    put("mc_all_max_error_mm", json!(round(all.origin_max_mm, 4)));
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
    put("mc_identity_below_0_2mm", json!(si.count));
    put("mc_identity_above_1mm_of_those", json!(si.origin_above));
    put(
        "mc_identity_max_error_mm_of_those",
        json!(round(si.origin_max_mm, 4)),
    );
    put("mc_identity_tip_above_1mm_of_those", json!(si.tip_above));
    put(
        "mc_identity_tip_max_error_mm_of_those",
        json!(round(si.tip_max_mm, 4)),
    );
    put("mc_identity_failures", json!(mc_id.failures));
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
    put("mc_signed_below_0_2mm", json!(ss.count));
    put("mc_signed_above_1mm_of_those", json!(ss.origin_above));
    put(
        "mc_signed_max_error_mm_of_those",
        json!(round(ss.origin_max_mm, 4)),
    );
    plot_mc(&mc, &a.out.join("mc_errors.svg"))?;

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
    put("workspace_points", json!(ws.n * ws.n * ws.n));
    put("workspace_fraction", json!(round(ws.fraction, 4)));
    put("workspace_contains_cylinder", json!(ws.contains_cylinder()));
    put(
        "workspace_cylinder_points_outside",
        json!(ws.cylinder_points_outside),
    );
    plot_workspace(&ws, &ws_spec, &a.out.join("workspace.svg"))?;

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
    put("interference_samples", json!(it.samples));
    put(
        "min_string_handpiece_mm",
        json!(round(it.min_string_handpiece.0, 4)),
    );
    put(
        "min_string_handpiece_pair",
        json!(it.min_string_handpiece.1.to_string()),
    );
    put(
        "min_string_string_mm",
        json!(round(it.min_string_string.0, 4)),
    );
    put(
        "min_string_string_pair",
        json!(it.min_string_string.1.to_string()),
    );
    put("penetrations", json!(it.penetrations));
    put("fk_max_error_mm", json!(round_e(it.fk_max_error_mm, 3)));
    put("fk_max_error_deg", json!(round_e(it.fk_max_error_deg, 3)));
    put("fk_failures", json!(it.fk_failures));
    plot_interference(&it, &a.out.join("interference.svg"))?;
    say(format!(
        "plots: {}/{{loss,mc_errors,workspace,interference}}.svg",
        a.out.display()
    ));
    if a.json {
        println!("{}", Value::Object(json));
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

fn put_outcome(put: &mut dyn FnMut(&str, Value), prefix: &str, r: &CandidateResult) {
    match r.outcome {
        CandidateOutcome::Valid {
            loss,
            mean_condition,
            max_condition,
            min_distance_mm,
            min_pair,
            max_displacement_mm,
        } => {
            put(&format!("{prefix}_loss"), json!(round(loss, 4)));
            put(
                &format!("{prefix}_mean_condition"),
                json!(round(mean_condition, 4)),
            );
            put(
                &format!("{prefix}_max_condition"),
                json!(round(max_condition, 3)),
            );
            put(
                &format!("{prefix}_min_distance_mm"),
                json!(round(min_distance_mm, 4)),
            );
            put(&format!("{prefix}_min_pair"), json!(min_pair.to_string()));
            put(
                &format!("{prefix}_max_displacement_mm"),
                json!(round(max_displacement_mm, 4)),
            );
        }
        CandidateOutcome::Invalid { rule, .. } => {
            put(&format!("{prefix}_invalid"), json!(format!("{rule:?}")))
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
    path: &Path,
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
    let root = plot::canvas(path, (900, 480))?;
    let mut chart = plot::chart(
        &root,
        Layout::new(20, 10, 36, 56),
        "Loss over valid candidates (cf. Fig. 5)",
        (0f64..report.results.len().max(1) as f64, "candidate index"),
        (lo..hi, "loss"),
    )?;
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
        plot::line(
            &mut chart,
            [(0.0, l), (report.results.len() as f64, l)],
            BLACK.stroke_width(1),
            format!("Table I layout: {l:.2}"),
        )?;
    }
    plot::legend(&mut chart, SeriesLabelPosition::UpperLeft, 0.8)?;
    root.present()?;
    Ok(())
}

fn plot_mc(mc: &MonteCarloReport, path: &Path) -> Result<(), Box<dyn Error>> {
    let root = plot::canvas(path, (900, 480))?;
    let top = mc
        .bins
        .iter()
        .map(|b| b.tip_max_mm.max(b.origin_max_mm))
        .fold(0.0, f64::max)
        .max(0.1)
        * 1.1;
    let hi = mc.bins.last().map_or(0.4, |b| b.hi_mm);
    let mut chart = plot::chart(
        &root,
        Layout::new(20, 10, 36, 56),
        "Position error vs largest string error (cf. Fig. 6)",
        (0f64..hi, "largest string error (mm)"),
        (0f64..top, "position error (mm)"),
    )?;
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
    plot::line(
        &mut chart,
        mc.bins
            .iter()
            .filter(|b| b.count > 0)
            .map(|b| (0.5 * (b.lo_mm + b.hi_mm), b.origin_mean_mm)),
        BLACK.stroke_width(2),
        "{A} origin: mean per bin",
    )?;
    plot::line(
        &mut chart,
        [(0.2, 0.0), (0.2, top)],
        GREEN.stroke_width(1),
        "0.2 mm",
    )?;
    plot::legend(&mut chart, SeriesLabelPosition::UpperLeft, 0.8)?;
    root.present()?;
    Ok(())
}

fn plot_workspace(
    ws: &WorkspaceReport,
    spec: &WorkspaceSpec,
    path: &Path,
) -> Result<(), Box<dyn Error>> {
    // The plane x = 0 of {P} through the canal axis: lateral y against depth z.
    let n = ws.n;
    let i = n / 2;
    let h = ws.step_mm;
    let p0 = ws.point(0, 0, 0);
    let p1 = ws.point(n - 1, n - 1, n - 1);
    let root = plot::canvas(path, (640, 640))?;
    let mut chart = plot::chart(
        &root,
        Layout::new(20, 10, 36, 48),
        "Workspace slice x = 0 of {P} (cf. Fig. 7a)",
        (p0.y - h..p1.y + h, "y of {P} (mm)"),
        (p0.z - h..p1.z + h, "depth z of {P} (mm)"),
    )?;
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
    plot::line(
        &mut chart,
        [
            (-c.radius_mm, c.depth_min_mm),
            (c.radius_mm, c.depth_min_mm),
            (c.radius_mm, c.depth_max_mm),
            (-c.radius_mm, c.depth_max_mm),
            (-c.radius_mm, c.depth_min_mm),
        ],
        RED.stroke_width(2),
        "required cylinder",
    )?;
    plot::legend(&mut chart, SeriesLabelPosition::MiddleRight, 0.8)?;
    root.present()?;
    Ok(())
}

fn plot_interference(it: &InterferenceReport, path: &Path) -> Result<(), Box<dyn Error>> {
    let root = plot::canvas(path, (900, 420))?;
    let t1 = it.series.last().map_or(1.0, |s| s.0).max(1.0);
    let top = it
        .series
        .iter()
        .map(|s| s.1.max(s.2))
        .fold(0.0, f64::max)
        .max(1.0)
        * 1.1;
    let mut chart = plot::chart(
        &root,
        Layout::new(20, 10, 36, 48),
        "Smallest distances along the trajectory (cf. Fig. 7b)",
        (0.0..t1, "time (s)"),
        (0.0..top, "distance (mm)"),
    )?;
    plot::line(
        &mut chart,
        it.series.iter().map(|s| (s.0, s.1)),
        BLUE,
        "string–handpiece edge",
    )?;
    plot::line(
        &mut chart,
        it.series.iter().map(|s| (s.0, s.2)),
        RED,
        "string–string",
    )?;
    plot::legend(&mut chart, SeriesLabelPosition::MiddleRight, 0.8)?;
    root.present()?;
    Ok(())
}
