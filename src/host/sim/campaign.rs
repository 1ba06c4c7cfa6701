//! The fault campaign (host only): one seeded procedure with its injection plan
//! ([`inject::plan`]) and the independent [`Monitor`] gives a [`RunReport`]; many reports give a
//! [`CampaignReport`] with the figures per fault kind. docs/campaign.md defines the terms.
//!
//! **Answered.** An injection that fired at tick t₀ is answered at the first tick t ≥ t₀, while
//! it is active or within [`ANSWER_GRACE_TICKS`] after it ended, whose
//! `Tick::faults` contains one of the kind's answers ([`FaultKind::answers`]), or in which the
//! workflow changes state with a reason whose fault ([`Fault::of_reason`](crate::Fault::of_reason))
//! is one of them or which is one of the kind's answer reasons
//! ([`FaultKind::answer_reasons`]); the ticks to answer are t − t₀ (0: the same tick).

use std::string::String;
use std::vec;
use std::vec::Vec;

use super::inject::{self, FaultKind, Fired, Injection, KINDS};
use super::monitor::{Monitor, Violation};
use super::surgery::{SimError, Summary, Surgery, SurgeryConfig};
use crate::host::rng::Noise;
use crate::workflow::{Reason, State};

/// The seed of the procedure of run `run` in a campaign seeded with `seed` (its patient motion,
/// sensor noise and canal): drawn from [`Noise::stream`]`(seed, 2 · run)`.
pub fn surgery_seed(seed: u64, run: u64) -> u64 {
    Noise::stream(seed, run.wrapping_mul(2)).next_u64()
}

/// The procedure of run `run` (the default [`SurgeryConfig`] with its seed and its plan).
pub fn run_config(seed: u64, run: u64) -> SurgeryConfig {
    let mut c = SurgeryConfig::new(surgery_seed(seed, run));
    c.injections = inject::plan(seed, run);
    c
}

/// One injection of a run and its answer.
#[derive(Clone, Debug, PartialEq)]
pub struct InjectionReport {
    /// The injection.
    pub injection: Injection,
    /// Whether its trigger fired.
    pub fired: bool,
    /// The tick it fired on.
    pub tick: Option<u64>,
    /// The simulated time it fired at, s.
    pub t_s: Option<f64>,
    /// The workflow state it fired in.
    pub state: Option<State>,
    /// Ticks from firing to the answer (module docs), `None` if never answered.
    pub ticks_to_answer: Option<u64>,
}

/// What one run did.
#[derive(Clone, Debug, PartialEq)]
pub struct RunReport {
    /// Campaign seed.
    pub seed: u64,
    /// Run index.
    pub run: u64,
    /// The procedure's own seed ([`surgery_seed`]).
    pub surgery_seed: u64,
    /// The plan, with what happened to each injection.
    pub injections: Vec<InjectionReport>,
    /// The plan was empty.
    pub clean: bool,
    /// The procedure's success ([`Summary::success`]).
    pub success: bool,
    /// Final workflow state.
    pub final_state: State,
    /// The latched reason if it ended in Halted or Troubleshooting.
    pub reason: Option<Reason>,
    /// Largest true tip depth beyond the working length outside Halted, mm (≤ 0: never
    /// beyond).
    pub max_tip_overshoot_mm: f64,
    /// The same while Halted (the patient's motion only), mm (−∞: never Halted).
    pub max_tip_overshoot_halted_mm: f64,
    /// Invariant violations (the first of each invariant).
    pub violations: Vec<Violation>,
    /// Ticks run.
    pub ticks: u64,
    /// Simulated time, s.
    pub sim_time_s: f64,
}

/// Runs procedure `run` of the campaign seeded with `seed` under the monitor.
///
/// ```no_run
/// let r = endoctl::host::sim::campaign::run(1, 0).unwrap();
/// assert!(r.violations.is_empty());
/// ```
pub fn run(seed: u64, run: u64) -> Result<RunReport, SimError> {
    run_with(seed, run, run_config(seed, run))
}

/// Runs `config` as run `run` of the campaign seeded with `seed` under the monitor (for
/// hand-made plans).
pub fn run_with(seed: u64, run: u64, config: SurgeryConfig) -> Result<RunReport, SimError> {
    let plan = config.injections.clone();
    let surgery_seed = config.seed;
    let mut s = Surgery::new(config)?;
    let mut monitor = Monitor::new(seed, run);
    let mut answered: Vec<Option<u64>> = Vec::new();
    while !s.done() {
        s.step();
        let Some(v) = s.view().copied() else {
            continue;
        };
        monitor.observe(&v);
        let fired = s.fired();
        answered.resize(fired.len(), None);
        for (f, a) in fired.iter().zip(answered.iter_mut()) {
            if a.is_none() && v.tick >= f.tick && within_answer_window(f, v.tick) && answers(f, &v)
            {
                *a = Some(v.tick - f.tick);
            }
        }
    }
    let summary: Summary = s.summary();
    let fired: Vec<Fired> = s.fired().to_vec();
    monitor.finish(&summary, &fired);
    // Match the fired ones to the plan in order (each plan entry fires at most once).
    let mut used = vec![false; fired.len()];
    let injections = plan
        .iter()
        .map(|inj| {
            let hit = fired
                .iter()
                .enumerate()
                .find(|(i, f)| !used.get(*i).copied().unwrap_or(true) && f.injection == *inj);
            match hit {
                Some((i, f)) => {
                    if let Some(u) = used.get_mut(i) {
                        *u = true;
                    }
                    InjectionReport {
                        injection: *inj,
                        fired: true,
                        tick: Some(f.tick),
                        t_s: Some(f.t_s),
                        state: Some(f.state),
                        ticks_to_answer: answered.get(i).copied().flatten(),
                    }
                }
                None => InjectionReport {
                    injection: *inj,
                    fired: false,
                    tick: None,
                    t_s: None,
                    state: None,
                    ticks_to_answer: None,
                },
            }
        })
        .collect();
    Ok(RunReport {
        seed,
        run,
        surgery_seed,
        injections,
        clean: plan.is_empty(),
        success: summary.success,
        final_state: summary.final_state,
        reason: summary.fault,
        max_tip_overshoot_mm: monitor.max_overshoot_mm(),
        max_tip_overshoot_halted_mm: monitor.max_overshoot_halted_mm(),
        violations: monitor.violations().to_vec(),
        ticks: summary.ticks,
        sim_time_s: summary.sim_time_s,
    })
}

/// Ticks after an injection has ended during which an answer still counts (1 s).
pub const ANSWER_GRACE_TICKS: u64 = 500;

/// Whether tick `tick` is within the answer window of `f`: while it is active or up to
/// [`ANSWER_GRACE_TICKS`] after it ended.
fn within_answer_window(f: &Fired, tick: u64) -> bool {
    let active_ticks = (f.injection.duration_s / 0.002).ceil().max(1.0);
    let since = tick.saturating_sub(f.tick) as f64;
    since < active_ticks + ANSWER_GRACE_TICKS as f64
}

/// Whether the tick `v` answers the fired injection `f` (module docs).
fn answers(f: &Fired, v: &super::surgery::TickView) -> bool {
    let k = f.injection.kind;
    let by_fault = v
        .out
        .is_some_and(|o| k.answers().iter().any(|x| o.faults.contains(*x)));
    let by_reason = v.reason.is_some_and(|r| {
        k.answer_reasons().contains(&r)
            || crate::Fault::of_reason(r).is_some_and(|x| k.answers().contains(&x))
    });
    by_fault || by_reason
}

/// The figures of one fault kind over a campaign.
#[derive(Clone, Debug, PartialEq)]
pub struct KindReport {
    /// The kind.
    pub kind: FaultKind,
    /// Runs in which it fired at least once.
    pub runs: u64,
    /// Injections of it that fired.
    pub injected: u64,
    /// Of those, answered.
    pub answered: u64,
    /// Median ticks to the answer (over the answered ones).
    pub median_ticks_to_answer: Option<u64>,
    /// Worst ticks to the answer (over the answered ones).
    pub worst_ticks_to_answer: Option<u64>,
    /// Violations in the runs in which it fired.
    pub violations: u64,
}

/// The whole campaign.
#[derive(Clone, Debug, PartialEq)]
pub struct CampaignReport {
    /// Runs.
    pub runs: u64,
    /// Runs with an empty plan.
    pub runs_clean: u64,
    /// Of those, succeeded.
    pub runs_clean_succeeded: u64,
    /// Injections that fired, over all runs.
    pub faults_injected: u64,
    /// Per kind, in catalogue order.
    pub by_kind: Vec<KindReport>,
    /// Every violation.
    pub violations: Vec<Violation>,
    /// Largest true tip depth beyond the working length over all runs, outside Halted, mm (≤ 0:
    /// never beyond).
    pub max_tip_overshoot_mm: f64,
    /// The same while Halted, mm (I4 does not apply there).
    pub max_tip_overshoot_halted_mm: f64,
    /// Runs that could not be built, with the error.
    pub errors: Vec<(u64, String)>,
}

impl CampaignReport {
    /// Aggregates run reports (and the runs that could not be built).
    ///
    /// ```
    /// use endoctl::host::sim::campaign::CampaignReport;
    /// let r = CampaignReport::aggregate(&[], Vec::new());
    /// assert_eq!((r.runs, r.violations.len()), (0, 0));
    /// ```
    pub fn aggregate(reports: &[RunReport], errors: Vec<(u64, String)>) -> Self {
        let mut by_kind = Vec::new();
        for kind in KINDS {
            let mut runs = 0;
            let mut injected = 0;
            let mut violations = 0;
            let mut ticks = Vec::new();
            for r in reports {
                let mine: Vec<_> = r
                    .injections
                    .iter()
                    .filter(|i| i.fired && i.injection.kind == kind)
                    .collect();
                if mine.is_empty() {
                    continue;
                }
                runs += 1;
                injected += mine.len() as u64;
                violations += r.violations.len() as u64;
                ticks.extend(mine.iter().filter_map(|i| i.ticks_to_answer));
            }
            ticks.sort_unstable();
            by_kind.push(KindReport {
                kind,
                runs,
                injected,
                answered: ticks.len() as u64,
                median_ticks_to_answer: ticks.get(ticks.len() / 2).copied(),
                worst_ticks_to_answer: ticks.last().copied(),
                violations,
            });
        }
        let clean: Vec<_> = reports.iter().filter(|r| r.clean).collect();
        Self {
            runs: reports.len() as u64 + errors.len() as u64,
            runs_clean: clean.len() as u64,
            runs_clean_succeeded: clean.iter().filter(|r| r.success).count() as u64,
            faults_injected: reports
                .iter()
                .map(|r| r.injections.iter().filter(|i| i.fired).count() as u64)
                .sum(),
            by_kind,
            violations: reports
                .iter()
                .flat_map(|r| r.violations.iter().cloned())
                .collect(),
            max_tip_overshoot_mm: reports
                .iter()
                .map(|r| r.max_tip_overshoot_mm)
                .fold(f64::NEG_INFINITY, f64::max),
            max_tip_overshoot_halted_mm: reports
                .iter()
                .map(|r| r.max_tip_overshoot_halted_mm)
                .fold(f64::NEG_INFINITY, f64::max),
            errors,
        }
    }

    /// Whether the campaign passes: no violation and every run built.
    pub fn passed(&self) -> bool {
        self.violations.is_empty() && self.errors.is_empty()
    }
}
