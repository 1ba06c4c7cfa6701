//! The anchor search of Eqs. 7–11 (std only): validity rules with early rejection, the loss, and
//! a parallel search over candidates.
//!
//! loss = w₁ F₁ + w₂ F₂ + w₃ F₃ (paper: w = 0.4, 1, 1) over the pose set, with
//! - F₁ = mean cond(J_s) (1-norm, rotations scaled by L = 19 mm: [module docs](super)),
//! - F₂ = −min over poses and over the 24 pairs of the string/string and string/edge distances, mm,
//! - F₃ = max over poses of ‖l − l₀‖∞, mm (l₀: lengths at the registered pose).
//!
//! A candidate is invalid ([`Rule`]) when its anchors do not form a valid geometry, a string's
//! displacement exceeds the half stroke (19 mm), a string touches the handpiece, or cond(J_s)
//! exceeds 1000, at any pose. Invalid candidates get no loss.
//!
//! # Cost and early exits
//! Per pose: six lengths (one square root each) and the stroke test; the Jacobian and the
//! specialized LU for the 1-norm condition; the distances with pruning. Pruning is exact: within
//! one tilt consecutive poses differ by a translation of length δ, every point of a string moves
//! by at most δ (its base is fixed), so a distance known at one pose is at least d − δ at the next
//! (also for two strings: their points move by s δt and u δt with s, u ∈ [0, 1], so they get at
//! most |s − u| δ ≤ δ closer). A pair is recomputed only when that lower bound falls to the running
//! minimum (or the contact distance); a string/edge triple is skipped while the string is farther
//! than the running minimum plus the circumradius from the prism axis. Candidates are screened
//! first on the extremes of the pose set ([`PoseSet`]), where violations happen; an invalid
//! candidate stops at the first violating pose. The result does not depend on the order.

use std::time::{Duration, Instant};
use std::vec::Vec;

use nalgebra::Vector3;
use rayon::prelude::*;

use super::evaluate::{Bounds, MinDistance};
use super::{
    Candidate, ConditionMeasure, DesignError, DesignModel, Handpiece, Pair, PoseSet, non_negative,
    positive,
};
use crate::ptm::{Geometry, STRINGS};

/// The validity limits.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub struct Limits {
    /// Largest allowed condition number (paper: 1000).
    pub condition_max: f64,
    /// Largest allowed |l − l₀| of a string, mm (paper: 19 mm, half the 38 mm stroke).
    pub half_stroke_mm: f64,
    /// A string closer than this to a handpiece edge of its side touches it, mm (≥ 0; default 0:
    /// strings and edges as lines; a string's radius is a sensible value).
    pub contact_mm: f64,
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            condition_max: 1000.0,
            half_stroke_mm: 19.0,
            contact_mm: 0.0,
        }
    }
}

/// The loss weights of Eq. 7.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub struct LossWeights {
    /// Weight of F₁ (mean condition number, dimensionless). Paper: 0.4.
    pub condition: f64,
    /// Weight of F₂ (−min distance, mm). Paper: 1.
    pub distance: f64,
    /// Weight of F₃ (max string displacement, mm). Paper: 1.
    pub displacement: f64,
}

impl Default for LossWeights {
    fn default() -> Self {
        Self {
            condition: 0.4,
            distance: 1.0,
            displacement: 1.0,
        }
    }
}

/// Everything a search needs besides the candidates and the poses.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub struct SearchConfig {
    /// Base points b_i, mm in {B} (Table I by default).
    pub bases: [Vector3<f64>; STRINGS],
    /// The handpiece prism.
    pub handpiece: Handpiece,
    /// Validity limits.
    pub limits: Limits,
    /// Loss weights.
    pub weights: LossWeights,
    /// Condition measure of F₁ and of the validity rule.
    pub measure: ConditionMeasure,
    /// Worker threads (0: rayon's default, one per core).
    pub threads: usize,
    /// Draw a progress bar on stderr (only when stderr is a terminal).
    pub progress: bool,
}

impl Default for SearchConfig {
    fn default() -> Self {
        Self {
            bases: *Geometry::<f64>::posterior().bases(),
            handpiece: Handpiece::table_i_default(),
            limits: Limits::default(),
            weights: LossWeights::default(),
            measure: ConditionMeasure::OneNorm,
            threads: 0,
            progress: false,
        }
    }
}

impl SearchConfig {
    /// Checks the fields.
    pub fn validate(&self) -> Result<(), DesignError> {
        self.handpiece.validate()?;
        positive(self.limits.condition_max, "Limits::condition_max")?;
        positive(self.limits.half_stroke_mm, "Limits::half_stroke_mm")?;
        non_negative(self.limits.contact_mm, "Limits::contact_mm")?;
        let w = &self.weights;
        for (x, f) in [
            (w.condition, "LossWeights::condition"),
            (w.distance, "LossWeights::distance"),
            (w.displacement, "LossWeights::displacement"),
        ] {
            if !x.is_finite() {
                return Err(DesignError::InvalidParameter { field: f });
            }
        }
        Ok(())
    }
}

/// The validity rule a candidate broke.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Rule {
    /// The anchors do not form a valid geometry (coincident or collinear points).
    Geometry,
    /// A string moved more than the half stroke; `value` is |l − l₀| in mm.
    Stroke,
    /// A string touches the handpiece.
    Collision,
    /// cond(J_s) above the limit (or singular); `value` is the condition number.
    Condition,
}

/// Outcome of one candidate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CandidateOutcome {
    /// Valid over the whole pose set.
    Valid {
        /// loss = w₁F₁ + w₂F₂ + w₃F₃.
        loss: f64,
        /// F₁: mean condition number.
        mean_condition: f64,
        /// Largest condition number over the poses.
        max_condition: f64,
        /// −F₂: smallest distance over poses and pairs, mm.
        min_distance_mm: f64,
        /// The pair attaining it.
        min_pair: Pair,
        /// F₃: largest |l − l₀|, mm.
        max_displacement_mm: f64,
    },
    /// Rejected at the first violation found.
    Invalid {
        /// The rule.
        rule: Rule,
        /// The offending value (see [`Rule`]; NaN for geometry and collision).
        value: f64,
        /// Pose index as tilt × positions + position (`usize::MAX` for [`Rule::Geometry`]).
        pose: usize,
    },
}

/// One candidate and its outcome.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CandidateResult {
    /// The candidate.
    pub candidate: Candidate,
    /// Its outcome.
    pub outcome: CandidateOutcome,
    /// Pose evaluations spent on it.
    pub evaluations: u64,
}

impl CandidateResult {
    /// The loss, if valid.
    pub fn loss(&self) -> Option<f64> {
        match self.outcome {
            CandidateOutcome::Valid { loss, .. } => Some(loss),
            CandidateOutcome::Invalid { .. } => None,
        }
    }
}

/// A finished search.
#[derive(Clone, Debug, PartialEq)]
pub struct SearchReport {
    /// One result per candidate, in the candidates' order.
    pub results: Vec<CandidateResult>,
    /// Index of the valid candidate with the smallest loss.
    pub best: Option<usize>,
    /// Pose evaluations performed in total.
    pub evaluations: u64,
    /// Wall-clock time of the search.
    pub elapsed: Duration,
    /// Worker threads used.
    pub threads: usize,
}

impl SearchReport {
    /// Pose evaluations per second per worker thread (wall clock).
    pub fn evals_per_s_per_core(&self) -> f64 {
        self.evaluations as f64 / (self.elapsed.as_secs_f64() * self.threads.max(1) as f64)
    }

    /// The best result.
    pub fn best_result(&self) -> Option<&CandidateResult> {
        self.results.get(self.best?)
    }

    /// Number of valid candidates.
    pub fn valid_count(&self) -> usize {
        self.results.iter().filter(|r| r.loss().is_some()).count()
    }
}

struct Acc {
    cond_sum: f64,
    cond_max: f64,
    disp_max: f64,
    min: MinDistance,
    evaluations: u64,
}

enum Verdict {
    Ok,
    Bad(Rule, f64),
}

/// Evaluates one candidate over `poses` (screening pass, then the full pass).
///
/// ```
/// use endoctl::host::ptm_design::*;
/// let poses = PoseSet::new(PoseSetSpec::s1(4.0, 5.0), Placement::table_i()).unwrap();
/// let c = Candidate::new(19.0, [1.15, 1.23, 2.67], CosineSign::TableI);
/// let r = evaluate_candidate(&c, &poses, &SearchConfig::default()).unwrap();
/// assert!(r.loss().is_some());
/// ```
pub fn evaluate_candidate(
    candidate: &Candidate,
    poses: &PoseSet,
    config: &SearchConfig,
) -> Result<CandidateResult, DesignError> {
    config.validate()?;
    Ok(evaluate_checked(candidate, poses, config))
}

fn evaluate_checked(
    candidate: &Candidate,
    poses: &PoseSet,
    config: &SearchConfig,
) -> CandidateResult {
    let invalid = |rule, value, pose, evaluations| CandidateResult {
        candidate: *candidate,
        outcome: CandidateOutcome::Invalid { rule, value, pose },
        evaluations,
    };
    let Ok(geometry) = Geometry::new(candidate.anchors, config.bases) else {
        return invalid(Rule::Geometry, f64::NAN, usize::MAX, 0);
    };
    let Ok(model) = DesignModel::new(&geometry, &config.handpiece, &poses.registered_pose()) else {
        return invalid(Rule::Geometry, f64::NAN, usize::MAX, 0);
    };
    let lim = &config.limits;
    let np = poses.positions().len();
    let mut acc = Acc {
        cond_sum: 0.0,
        cond_max: 0.0,
        disp_max: 0.0,
        min: MinDistance {
            mm: f64::INFINITY,
            pair: Pair::Strings(0, 1),
        },
        evaluations: 0,
    };
    let eval = |ra: &[Vector3<f64>; STRINGS],
                t: &Vector3<f64>,
                step: f64,
                b: &mut Bounds,
                acc: &mut Acc| {
        acc.evaluations += 1;
        let (p, l, disp) = model.strings(ra, t);
        if !(disp <= lim.half_stroke_mm) {
            return Verdict::Bad(Rule::Stroke, disp);
        }
        if disp > acc.disp_max {
            acc.disp_max = disp;
        }
        if model.update_distances(&p, step, b, &mut acc.min, lim.contact_mm) {
            return Verdict::Bad(Rule::Collision, f64::NAN);
        }
        let j = model.jacobian(ra, &p, &l);
        let c = model.condition(&j, config.measure);
        if !(c <= lim.condition_max) {
            return Verdict::Bad(Rule::Condition, c);
        }
        acc.cond_sum += c;
        if c > acc.cond_max {
            acc.cond_max = c;
        }
        Verdict::Ok
    };
    // Screening: the extremes first; each pose on its own (bounds reset).
    let mut screen_acc = Acc { ..acc };
    for &(ti, pi) in &poses.screen {
        let (Some(block), Some(x)) = (poses.blocks.get(ti), poses.positions().get(pi)) else {
            continue;
        };
        let ra = model.rotate(&block.rotation);
        let mut b = Bounds::reset();
        if let Verdict::Bad(rule, v) = eval(
            &ra,
            &block.translation(x),
            f64::INFINITY,
            &mut b,
            &mut screen_acc,
        ) {
            return invalid(rule, v, ti * np + pi, screen_acc.evaluations);
        }
    }
    acc.evaluations = screen_acc.evaluations;
    // Seeding the running minimum with the screening's is exact: those poses belong to the set.
    acc.min = screen_acc.min;
    for (ti, block) in poses.blocks.iter().enumerate() {
        let ra = model.rotate(&block.rotation);
        let mut b = Bounds::reset();
        let mut prev: Option<Vector3<f64>> = None;
        for (pi, x) in poses.positions().iter().enumerate() {
            let t = block.translation(x);
            let step = prev.map_or(f64::INFINITY, |q| (t - q).norm());
            prev = Some(t);
            if let Verdict::Bad(rule, v) = eval(&ra, &t, step, &mut b, &mut acc) {
                return invalid(rule, v, ti * np + pi, acc.evaluations);
            }
        }
    }
    let n = poses.len().max(1) as f64;
    let mean_condition = acc.cond_sum / n;
    let w = &config.weights;
    let loss =
        w.condition * mean_condition - w.distance * acc.min.mm + w.displacement * acc.disp_max;
    CandidateResult {
        candidate: *candidate,
        outcome: CandidateOutcome::Valid {
            loss,
            mean_condition,
            max_condition: acc.cond_max,
            min_distance_mm: acc.min.mm,
            min_pair: acc.min.pair,
            max_displacement_mm: acc.disp_max,
        },
        evaluations: acc.evaluations,
    }
}

/// Evaluates every candidate over `poses` in parallel and picks the smallest loss.
///
/// ```
/// use endoctl::host::ptm_design::*;
/// let poses = PoseSet::new(PoseSetSpec::s1(4.0, 5.0), Placement::table_i()).unwrap();
/// let candidates = CandidateSpec::spread(19.0, 0.5, 2.9, 6).unwrap().generate().unwrap();
/// let report = search(&candidates, &poses, &SearchConfig::default()).unwrap();
/// assert_eq!(report.results.len(), 20);
/// ```
pub fn search(
    candidates: &[Candidate],
    poses: &PoseSet,
    config: &SearchConfig,
) -> Result<SearchReport, DesignError> {
    config.validate()?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(config.threads)
        .build()
        .map_err(|_| DesignError::InvalidParameter {
            field: "SearchConfig::threads",
        })?;
    let threads = pool.current_num_threads();
    let bar = super::progress::bar(candidates.len() as u64, "candidates", config.progress);
    let start = Instant::now();
    let results: Vec<CandidateResult> = pool.install(|| {
        candidates
            .par_iter()
            .with_max_len(1)
            .map(|c| {
                let r = evaluate_checked(c, poses, config);
                bar.inc(1);
                r
            })
            .collect()
    });
    let elapsed = start.elapsed();
    bar.finish_and_clear();
    let mut best: Option<(usize, f64)> = None;
    for (i, r) in results.iter().enumerate() {
        if let Some(l) = r.loss()
            && best.is_none_or(|(_, b)| l < b)
        {
            best = Some((i, l));
        }
    }
    let evaluations = results.iter().map(|r| r.evaluations).sum();
    Ok(SearchReport {
        results,
        best: best.map(|(i, _)| i),
        evaluations,
        elapsed,
        threads,
    })
}
