//! The Table V bench (std only): the plant constants of the alignment experiment that the
//! simulation does not know from a data sheet, identified from the paper's variant (a) rows.
//!
//! # What is identified, and why from (a) only
//! Variant (a) (admittance only, no PTM) is the one whose errors and forces are set by the plant
//! alone: the file goes where the canal pushes it. Its twelve cells at three speeds (36 numbers,
//! [`TABLE_V_PAPER`]) are the data; (b) and (c) are then run untouched as predictions. The
//! controllers' own parameters (Table II) are never changed.
//!
//! | constant | symbol | what it is | bounds |
//! |---|---|---|---|
//! | [`BenchParams::lateral_stiffness`] | k_l | wall spring per mm of canal, N/mm per mm | 0.05–40 |
//! | [`BenchParams::mount_compliance_mm_per_n`] | c_m | handpiece, holder and tooth mount, mm/N | 0.1–300 |
//! | [`BenchParams::axial_compliance_mm_per_n`] | c_ax | chuck and file along the axis, mm/N | 0.005–5 |
//! | [`BenchParams::runout_mm`] | r | eccentricity of the spinning file at its tip, mm | 0–1 |
//! | [`BenchParams::cutting_torque`] | μ_c | torque per unit wall load while spinning | 0.5–10 |
//! | [`BenchParams::pivot_mm`] | — | the Stewart platform's rotation centre beyond the entrance, mm | −60–120 |
//! | [`BenchParams::vibration_n`] | σ_v | handpiece vibration on the file, per lateral axis and tick, N | 0–0.6 |
//! | [`BenchParams::vibration_lever_mm`] | l_v | where it acts below the origin of {F}, mm | 0–30 |
//! | [`BenchParams::rotation_phase_deg`] | α_φ, α_ψ, α_θ | phases of the platform's roll, pitch and yaw sinusoids against its circle, degrees | 0–360 each |
//!
//! The pivot and the phases are the patient simulator's, not the contact's: the paper gives the
//! circle, the 5° amplitude and the mean speeds, but neither the platform's centre of rotation
//! nor when in the circle each rotation peaks. They matter: in (a) the file turns with the
//! torque of the wall force that makes it follow the circle, and whether that turn adds to the
//! patient's own roll and pitch or takes from it is set by the phases (with the first
//! identification's phases, 0, 120°, 240°, e_φ was 8.4–8.9° against the paper's 3.8–4.7°).
//!
//! Assumed, not identified: the file spins at the workflow's cleaning speed, 150 rpm
//! ([`BenchParams::spin_rpm`]; the paper says the file was "statically inserted" and does not say
//! whether it turned), and the robot's command latency stays at one tick (2 ms): 1 and 15 ticks
//! gave (a) cells within 2 % of each other, so the data cannot identify it.
//!
//! # What the data say before any fit
//! In (a) the file moves only at the admittance's velocity, ṗ = (k_a/b_a)(ξ_d − ξ_s) = 20 mm/s
//! per N laterally. Following a patient at v therefore takes a mean lateral force of about
//! v/(20 mm/s per N) ≈ 0.08 N at 2.5 mm/s, whatever the canal is made of: no wall or mount
//! constant moves the following force. The paper's 0.45 N at 2.5 mm/s, and its 0.23–0.27 N in
//! (c), where the PD and not the force does the following, say that its F/T sensor saw a load
//! that is not the following force. Two such loads are modelled, and the fit chooses:
//! - the **runout** of a spinning file (a lateral force turning at the spin rate, 2.5 Hz at
//!   150 rpm): inside the admittance's bandwidth, so in (a) the file yields to it and the sensor
//!   sees little; through the identified soft mount it hardly loads the wall, and the cost
//!   barely depends on it;
//! - **handpiece vibration** (the motor and the contra-angle's gears run at hundreds of hertz,
//!   far above the 500 Hz loop's Nyquist rate, so the sampled force is white): it loads every
//!   variant alike, as the paper's (c) rows show, and, integrated by the admittance, makes the
//!   file wander in (a) and the admittance offset wander in (c).
//!
//! The cost is the sum over the 36 cells of ln(sim/paper)², each cell the mean absolute value of
//! the seeded run ([`super::alignment::run`]).

pub use super::bench_params::BenchParams;

use super::alignment::{AlignmentConfig, AlignmentResult, run};
use super::surgery::SimError;
use crate::control::Variant;

/// Paper Table V means (`data/table_v.csv`): controller, speed (mm/s), then e_x, e_y, e_z (mm),
/// e_φ, e_ψ, e_θ (deg), f_x, f_y, f_z (N), τ_x, τ_y, τ_z (mN·m).
pub const TABLE_V_PAPER: [(char, f64, [f64; 12]); 9] = [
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

/// The paper's mean cells of `controller` at `speed_mm_s`, if Table V has that row.
///
/// ```
/// use endoctl::host::sim::bench::paper_cells;
/// assert_eq!(paper_cells('c', 2.0).map(|c| c[0]), Some(0.6));
/// assert!(paper_cells('d', 2.0).is_none());
/// ```
pub fn paper_cells(controller: char, speed_mm_s: f64) -> Option<[f64; 12]> {
    TABLE_V_PAPER
        .iter()
        .find(|(c, s, _)| *c == controller && (s - speed_mm_s).abs() < 1e-9)
        .map(|(_, _, v)| *v)
}

/// A run's twelve cells in Table V's order.
pub fn cells(r: &AlignmentResult) -> [f64; 12] {
    let [a, b, c] = r.e_mm;
    let [d, e, f] = r.e_deg;
    let [g, h, i] = r.f_n;
    let [j, k, l] = r.tau_mnm;
    [a, b, c, d, e, f, g, h, i, j, k, l]
}

/// One Table V cell of `variant` at `speed_mm_s` on the plant `bench`, `seconds` of motion (None:
/// one full circle), seed `seed`.
pub fn run_cell(
    bench: &BenchParams,
    variant: Variant,
    speed_mm_s: f64,
    seconds: Option<f64>,
    seed: u64,
) -> Result<AlignmentResult, SimError> {
    let mut c = AlignmentConfig::new(seed, variant, speed_mm_s);
    c.apply_bench(bench);
    if let Some(s) = seconds {
        c.duration_s = s;
    }
    run(&c)
}

/// The identification cost of `bench`: Σ ln(sim/paper)² over the (a) cells at 1.5, 2.0 and
/// 2.5 mm/s (module docs). A cell of 0 or a failed run counts as a factor of e⁵.
pub fn cost(bench: &BenchParams, seconds: Option<f64>, seed: u64) -> f64 {
    let mut sum = 0.0;
    for (label, speed, paper) in TABLE_V_PAPER.iter().filter(|(c, _, _)| *c == 'a') {
        let Some(variant) = Variant::from_label(*label) else {
            continue;
        };
        let sim = run_cell(bench, variant, *speed, seconds, seed).map(|r| cells(&r));
        for (i, p) in paper.iter().enumerate() {
            let term = match &sim {
                Ok(s) => match s.get(i) {
                    Some(v) if *v > 0.0 && v.is_finite() => (v / p).ln().powi(2),
                    _ => 25.0,
                },
                Err(_) => 25.0,
            };
            sum += term;
        }
    }
    sum
}
