//! Newton–Raphson forward kinematics of the PTM: string lengths → pose of {A} in {B}.
//!
//! Algorithm 1 of the paper iterates p ← p + J_l(p)⁻¹ (l − IK(p)) with a finite-difference Jacobian
//! over Euler angles. This solver keeps the iteration and changes three things:
//!
//! 1. **Analytic Jacobian on the group.** Rotations are updated by a left increment
//!    R ← exp(\[ω\]×) R ([`kinematics`](super::kinematics)), never through Euler angles, so there is no
//!    gimbal singularity anywhere in the workspace. The increment is applied to the unit quaternion
//!    with the retraction q ← normalize((1, ω/2) ⊗ q), which equals exp(ω) ⊗ q up to O(|ω|³)
//!    (rotation angle 2·atan(|ω|/2) instead of |ω|) and needs no sine or cosine: the Newton
//!    iteration keeps its convergence because only the first-order term matters.
//! 2. **A reused linearization (chord steps with automatic refresh).** The inverse of the scaled
//!    Jacobian J_s (rotation columns divided by the lever, so that its 1-norm condition number is
//!    the F4 figure) is computed at some pose and kept; while the iterate stays within
//!    [`REUSE_RADIUS_MM`] of it, each iteration costs one evaluation of the six lengths and a
//!    6 × 6 matrix–vector product. When an iteration contracts the residual by less than
//!    [`CONTRACTION`], or the guess is outside the reuse radius, the linearization is recomputed
//!    at once at the current iterate (a true Newton step), so convergence is never slower than
//!    Newton's. The linearization survives between calls, which is what makes a warm-started
//!    tracker cheap: the pose moves ~25 µm per 10 ms tick at 2.5 mm/s, far inside the reuse
//!    radius.
//! 3. **A refresh spread over solves (F4).** Besides those immediate re-linearizations, every
//!    solve runs one stage of a background refresh: the first stage takes the solve's solution,
//!    the next ones compute J_s's rows there (2 stages), its LU factorization with
//!    `linalg::Lu6` (3 stages: the input scan with elimination 0, eliminations 1–2, 3–5) and
//!    the inverse's columns with the exact ‖J_s⁻¹‖₁ (3 stages of two unit-vector solves), and
//!    the last one makes it the active linearization by switching the two slots of a double
//!    buffer (nothing is copied). [`REFRESH_STAGES`] = 8 solves per refresh, and the next starts
//!    in the next solve. A re-linearization of the whole matrix in one tick cost about 3,000
//!    instructions on the Cortex-M4F, the worst stage costs a few hundred (docs/firmware.md).
//!    **F4 bound:** the condition every solve reports ([`Solution::condition`], which the tracker
//!    compares with its limit) belongs to a linearization computed at a pose within
//!    [`REUSE_RADIUS_MM`] of the solution and reached at most [`CONDITION_CHECK_SOLVES`] = 15
//!    solves earlier, and the conditioning of any pose the solver reaches is checked at the
//!    latest 15 solves after it (one solve per tick: 30 ms at 500 Hz; at the S3 limit of
//!    2.5 mm/s the patient moves 75 µm in that time). An immediate re-linearization (a cold
//!    start, a large motion) checks its pose in the same solve. A factorization the refresh
//!    refuses drops the linearization, so the next solve re-linearizes at once and refuses a
//!    singular pose there (F4 in one solve). Tests: `f4_linearization_age_never_exceeds_the_bound`,
//!    `f4_ill_conditioning_is_refused_within_condition_check_solves`.
//! 4. **Bounded, guarded work.** At most `max_iterations` iterations; a step is scaled down to
//!    [`MAX_STEP_MM`] / [`MAX_STEP_RAD`] (cold starts far from the solution); a non-finite iterate,
//!    a residual that grows past [`DIVERGENCE_FACTOR`] times its start or stops decreasing for
//!    [`STALL_LIMIT`] fresh Newton steps is reported as divergence.
//!
//! The convergence test is Algorithm 1's: the Euclidean norm of the length residual
//! ‖IK(p) − l‖₂ (mm) below the tolerance. Near the solution (residual below
//! [`SQUARED_FORM_BELOW_MM`]) each residual is computed without a square root as
//! (‖v_i‖² − l_i²)/(2 l_i), which differs from ‖v_i‖ − l_i by the relative factor
//! (‖v_i‖ − l_i)/(2 l_i): 1e-12 at the f64 tolerance, 1e-6 at the f32 one.

use nalgebra::{Isometry3, Matrix6, Quaternion, Translation3, UnitQuaternion, Vector3, Vector6};

use super::{Geometry, PtmError, STRINGS};
use crate::fastmath::{norm, sqrt};
use crate::linalg::Lu6;
use crate::num::Real;
use crate::num::{lit, to_f32};

/// A linearization is reused while the iterate is within this distance of the pose it was
/// computed at, measured as ‖δt‖ + L·angle (mm, L the geometry's lever).
pub const REUSE_RADIUS_MM: f64 = 1.0;
/// An iteration that shrinks the residual by less than this factor triggers a fresh Jacobian.
pub const CONTRACTION: f64 = 0.05;
/// Largest translation of one step, mm (the whole step is scaled, keeping its direction).
pub const MAX_STEP_MM: f64 = 10.0;
/// Largest rotation of one step, rad.
pub const MAX_STEP_RAD: f64 = 0.35;
/// Divergence: the residual exceeded this multiple of max(initial residual, 1 mm).
pub const DIVERGENCE_FACTOR: f64 = 1.0e3;
/// Below this residual norm (mm) the iteration uses the square-root-free residual form
/// (‖v_i‖² − l_i²)/(2 l_i); above it, the exact ‖v_i‖ − l_i.
pub const SQUARED_FORM_BELOW_MM: f64 = 0.01;
/// Divergence: this many consecutive fresh Newton steps did not decrease the residual.
pub const STALL_LIMIT: u32 = 4;
/// Solves a refresh of the linearization takes, one stage per solve (module docs): the scaled
/// Jacobian's rows (2 stages), its LU factorization (3), the inverse's columns with the exact
/// ‖J_s⁻¹‖₁ (3).
pub const REFRESH_STAGES: u32 = 8;
/// F4's bound, in solves (one per tracker update, i.e. per tick): the conditioning of a pose the
/// solver reaches is checked — reported in [`Solution::condition`], which the tracker compares
/// with its limit — at the latest this many solves later, and the condition every solve reports
/// belongs to a pose reached at most this many solves before (and within [`REUSE_RADIUS_MM`] of
/// the solution). 2 × [`REFRESH_STAGES`] − 1 = 15 (30 ms at 500 Hz). A refresh captures the
/// solution of its first stage and commits at its last, and the next one starts in the next
/// solve: a pose reached just after a capture is captured at most `REFRESH_STAGES` − 1 solves
/// later and checked `REFRESH_STAGES` solves after that.
pub const CONDITION_CHECK_SOLVES: u32 = 2 * REFRESH_STAGES - 1;

/// Upper limit of [`TrackerConfig::max_iterations`](super::TrackerConfig::max_iterations),
/// checked by its `validate` (F14): the bound of the Newton loop in every tick.
///
/// Why 32: the worst iteration is a fresh Newton step, one evaluation of the lengths (about 600
/// instructions on the Cortex-M4F), a 6 × 6 matrix–vector product and a re-linearization (the
/// Jacobian, `linalg::Lu6`'s factor and inverse, 2,495, and the condition number: the scenario's
/// re-linearizing ticks cost about 3,000 more than the others), about 4,500 instructions in all
/// (`docs/firmware.md`). 32 such iterations and one more re-linearization at the solution, about
/// 150,000 instructions, plus the rest of the tick (under 8,000) stay under half of the
/// 336,000-cycle period of a 168 MHz M4F at 500 Hz, leaving the other half for the memory wait
/// states and the interrupts. The default (30) is below it; a warm start needs 1–3 iterations, a
/// cold start 20 mm away about 10. Not enforced by [`Solver::solve`] itself, whose callers off
/// the tick (the design tools) may spend more.
pub const MAX_ITERATIONS_LIMIT: u32 = 32;

/// A solved pose.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Solution<T: Real> {
    /// Pose of {A} in {B} (translation mm).
    pub pose: Isometry3<T>,
    /// Newton iterations performed (0: the guess already met the tolerance).
    pub iterations: u32,
    /// ‖IK(pose) − l‖₂ at the returned pose, mm.
    pub residual: T,
    /// 1-norm condition number of the scaled Jacobian near the solution
    /// ([`kinematics::condition_number_1`](crate::ptm::kinematics::condition_number_1)).
    pub condition: T,
}

/// Linearization kept between iterations and between calls: the inverse of the scaled Jacobian
/// J_s (rotation columns divided by the lever, [`kinematics`](super::kinematics)) at `pose`, and
/// its exact 1-norm condition number ‖J_s‖₁‖J_s⁻¹‖₁. `valid` is false until one was computed.
#[derive(Clone, Copy, Debug)]
struct Linearization<T: Real> {
    valid: bool,
    pose: Isometry3<T>,
    inverse: Matrix6<T>,
    condition: T,
}

impl<T: Real> Linearization<T> {
    const fn blank() -> Self {
        Self {
            valid: false,
            pose: crate::num::identity_isometry(),
            inverse: crate::num::zeros_const(),
            condition: T::ZERO,
        }
    }
}

/// The linearization being rebuilt in stages (module docs): stage `stage` runs next; the rows of
/// J_s are written into the factorization's storage and factored there, and the inverse's
/// columns into the spare slot of [`Solver`]'s double buffer.
#[derive(Clone, Copy, Debug)]
struct Refresh<T: Real> {
    stage: u32,
    lu: Lu6<T>,
    threshold: T,
    sums: [T; 6],
}

impl<T: Real> Refresh<T> {
    const fn blank() -> Self {
        Self {
            stage: 0,
            lu: Lu6::blank(),
            threshold: T::ZERO,
            sums: [T::ZERO; 6],
        }
    }
}

/// Newton–Raphson forward kinematics with a reusable linearization (module docs). The state is
/// only a cache: any call may start from any guess.
#[derive(Clone, Copy, Debug)]
pub struct Solver<T: Real> {
    /// The active linearization (`lins[active]`) and the one a refresh is writing: a refresh
    /// commits by switching `active`, nothing is copied.
    lins: [Linearization<T>; 2],
    active: usize,
    refresh: Refresh<T>,
    /// Solves since the active linearization's pose was the solution (F4's bound,
    /// [`CONDITION_CHECK_SOLVES`]).
    age: u32,
}

impl<T: Real> Default for Solver<T> {
    fn default() -> Self {
        Self::new()
    }
}

impl<T: Real> Solver<T> {
    /// A solver with an empty cache.
    ///
    /// ```
    /// use endoctl::nalgebra::Isometry3;
    /// use endoctl::ptm::{Geometry, Solver};
    /// let g = Geometry::<f64>::posterior();
    /// let truth = Isometry3::translation(2.0, -1.0, 4.0);
    /// let mut solver = Solver::new();
    /// let s = solver.solve(&g, &g.string_lengths(&truth), &Isometry3::identity(), 1e-10, 30).unwrap();
    /// assert!((s.pose.translation.vector - truth.translation.vector).norm() < 1e-9);
    /// ```
    pub const fn new() -> Self {
        Self {
            lins: [Linearization::blank(), Linearization::blank()],
            active: 0,
            refresh: Refresh::blank(),
            age: 0,
        }
    }

    /// Forgets the cached linearization (and the refresh in progress).
    pub fn clear(&mut self) {
        for l in &mut self.lins {
            l.valid = false;
        }
        self.refresh.stage = 0;
        self.age = 0;
    }

    /// The active linearization, if any.
    fn active(&self) -> Option<&Linearization<T>> {
        self.lins.get(self.active).filter(|l| l.valid)
    }

    /// The active slot (valid or not) and the refresh's LU workspace, borrowed together for an
    /// immediate re-linearization.
    fn active_mut_and_workspace(
        &mut self,
    ) -> Result<(&mut Linearization<T>, &mut Lu6<T>), PtmError> {
        let Self {
            lins,
            active,
            refresh,
            ..
        } = self;
        let lin = lins.get_mut(*active).ok_or(SINGULAR)?;
        Ok((lin, &mut refresh.lu))
    }

    /// Solves for the pose whose string lengths are `lengths` (mm), starting at `guess`, until the
    /// residual norm is at most `tolerance` (mm) or `max_iterations` iterations were spent. Each
    /// iteration is one evaluation of the six lengths, one 6 × 6 matrix–vector product and at most
    /// one Jacobian inversion.
    ///
    /// Which of the (up to 40) solutions is found depends on the guess: warm starts and cold starts
    /// up to 20 mm away with the orientation of the PTM's nominal pose land on the physical one
    /// throughout the workspace (tests); a guess tilted 20° towards a neighbouring branch may not.
    ///
    /// The inputs are assumed finite (the [`Tracker`](super::Tracker) checks them); a non-finite
    /// input shows up as [`PtmError::Diverged`], never as a pose.
    pub fn solve(
        &mut self,
        geometry: &Geometry<T>,
        lengths: &[T; STRINGS],
        guess: &Isometry3<T>,
        tolerance: T,
        max_iterations: u32,
    ) -> Result<Solution<T>, PtmError> {
        let mut relinearized = false;
        let newton = self.newton(
            geometry,
            lengths,
            guess,
            tolerance,
            max_iterations,
            &mut relinearized,
        );
        if relinearized {
            self.restart_refresh();
        }
        let (pose, iterations, residual) = newton?;
        // The condition reported must belong to the solution's neighbourhood.
        let reuse: T = lit(REUSE_RADIUS_MM);
        let condition = match self.active() {
            Some(l) if within(&l.pose, &pose, geometry.lever(), reuse) => l.condition,
            _ => {
                self.restart_refresh();
                let (lin, workspace) = self.active_mut_and_workspace()?;
                linearize(geometry, &pose, lin, workspace)?;
                lin.condition
            }
        };
        // One stage of the refresh (module docs), from this solution.
        self.advance_refresh(geometry, &pose);
        self.age = self.age.saturating_add(1);
        Ok(Solution {
            pose,
            iterations,
            residual,
            condition,
        })
    }

    /// A linearization computed at once (at this solve's pose): the refresh starts over.
    fn restart_refresh(&mut self) {
        self.refresh.stage = 0;
        self.age = 0;
    }

    /// Runs the refresh's next stage: 0 captures `solution` and computes rows 0–2 of J_s there,
    /// 1 rows 3–5, 2 the input scan and elimination 0, 3 eliminations 1–2, 4 eliminations 3–5,
    /// 5–7 two columns each of J_s⁻¹ (and of ‖J_s⁻¹‖₁); stage 7 then makes it the active
    /// linearization (its pose is `REFRESH_STAGES` − 1 solves old). A matrix the factorization
    /// refuses, or a non-finite condition, drops the active linearization instead: the next
    /// solve linearizes at once (and refuses the pose, F4, if it is singular there too).
    fn advance_refresh(&mut self, geometry: &Geometry<T>, solution: &Isometry3<T>) {
        let spare = 1 - self.active.min(1);
        let Self {
            lins, refresh: r, ..
        } = self;
        let Some(next) = lins.get_mut(spare) else {
            return;
        };
        let mut failed = false;
        match r.stage {
            0 => {
                next.valid = false;
                next.pose = *solution;
                scaled_rows(geometry, &next.pose, 0, r.lu.rows_mut());
            }
            1 => scaled_rows(geometry, &next.pose, 3, r.lu.rows_mut()),
            2 => match r.lu.restart_in_place(Lu6::default_pivot_tolerance()) {
                Ok(threshold) => {
                    r.threshold = threshold;
                    failed = r.lu.eliminate_column(0, threshold).is_err();
                }
                Err(_) => failed = true,
            },
            3 | 4 => {
                let columns = if r.stage == 3 { 1..=2 } else { 3..=5 };
                let threshold = r.threshold;
                failed = columns
                    .into_iter()
                    .any(|c| r.lu.eliminate_column(c, threshold).is_err());
            }
            _ => {
                let first = 2 * (r.stage as usize).saturating_sub(5);
                let perm = r.lu.permutation();
                let cols = &mut next.inverse.data.0;
                for (k, s) in r.sums.iter_mut().enumerate().skip(first).take(2) {
                    let y = r.lu.inverse_column(k);
                    *s = y.iter().fold(-T::zero(), |acc, v| acc + v.abs());
                    // Column perm[k] of A⁻¹ is column k of U⁻¹ L⁻¹ (nalgebra stores by columns).
                    if let Some(c) = perm.get(k).and_then(|p| cols.get_mut(usize::from(*p))) {
                        *c = y;
                    }
                }
                if r.stage + 1 >= REFRESH_STAGES {
                    let norm = r.lu.one_norm();
                    r.stage = 0;
                    match Lu6::<T>::one_norm_of_sums(&r.sums) {
                        // Finite column sums: every entry of the inverse is finite.
                        Ok(inv) if (norm * inv).is_finite() => {
                            next.condition = norm * inv;
                            next.valid = true;
                            self.active = spare;
                            self.age = REFRESH_STAGES - 1;
                        }
                        _ => self.clear(),
                    }
                    return;
                }
            }
        }
        if failed {
            self.clear();
        } else {
            r.stage += 1;
        }
    }

    /// Newton–Raphson with a reused linearization towards `lengths` from `guess`; returns the pose,
    /// the iterations used and the residual norm there (mm). `relinearized` is set when it
    /// computed a linearization.
    fn newton(
        &mut self,
        geometry: &Geometry<T>,
        lengths: &[T; STRINGS],
        guess: &Isometry3<T>,
        tolerance: T,
        max_iterations: u32,
        relinearized: &mut bool,
    ) -> Result<(Isometry3<T>, u32, T), PtmError> {
        let reuse: T = lit(REUSE_RADIUS_MM);
        let contraction: T = lit(CONTRACTION);
        let max_step_mm: T = lit(MAX_STEP_MM);
        let max_step_rad: T = lit(MAX_STEP_RAD);
        let lever = geometry.lever();

        let exact_above: T = lit(SQUARED_FORM_BELOW_MM);
        // From the array, not `from_column_slice`: that one checks the slice's length at run time.
        let measured = Vector6::from(*lengths);
        let squared = measured.component_mul(&measured);
        let half_inv = measured.map(|l| T::one() / (l + l));
        let mut pose = *guess;
        // `fresh`: whether the linearization was computed at the iterate the last step started
        // from (then a slow step was a full Newton step, and refreshing cannot help).
        let mut fresh = false;
        let (lin, workspace) = self.active_mut_and_workspace()?;
        if !(lin.valid && within(&lin.pose, &pose, lever, reuse)) {
            fresh = true;
            *relinearized = true;
            linearize(geometry, &pose, lin, workspace)?;
        }
        let mut prev = T::zero();
        let mut growth_ref = T::zero();
        let mut stalls = 0u32;
        let mut k = 0u32;
        loop {
            let mut r = (geometry.squared_lengths(&pose) - squared).component_mul(&half_inv);
            let mut rn = norm(&r);
            // The square-root-free form r_i = (‖v_i‖² − l_i²)/(2 l_i) equals ‖v_i‖ − l_i times
            // (1 + (‖v_i‖ − l_i)/(2 l_i)); far from the solution, use the exact form.
            if !(rn <= exact_above) {
                r = residual(geometry, &pose, lengths);
                rn = norm(&r);
            }
            let diverged = PtmError::Diverged {
                iteration: k,
                residual_mm: to_f32(rn),
            };
            if !rn.is_finite() {
                return Err(diverged);
            }
            if rn <= tolerance {
                return Ok((pose, k, rn));
            }
            if k >= max_iterations {
                return Err(PtmError::NotConverged {
                    iterations: k,
                    residual_mm: to_f32(rn),
                });
            }
            if k == 0 {
                growth_ref = if rn > T::one() { rn } else { T::one() };
            } else {
                if rn > growth_ref * lit(DIVERGENCE_FACTOR) {
                    return Err(diverged);
                }
                if rn > prev * contraction {
                    if fresh {
                        // A full Newton step that did not contract: count stalls (non-decrease).
                        if rn >= prev {
                            stalls += 1;
                            if stalls >= STALL_LIMIT {
                                return Err(diverged);
                            }
                        } else {
                            stalls = 0;
                        }
                    }
                    linearize(geometry, &pose, lin, workspace)?;
                    *relinearized = true;
                    fresh = true;
                } else {
                    fresh = false;
                    stalls = 0;
                }
            }
            // J δ = −r with J = J_s · diag(1, 1, 1, 1/L, 1/L, 1/L): δ = (y_t, y_ω / L) for
            // y = −J_s⁻¹ r.
            let y = lin.inverse * r;
            let step = Vector6::new(-y.x, -y.y, -y.z, -y.w / lever, -y.a / lever, -y.b / lever);
            pose = retract(&pose, &step, max_step_mm, max_step_rad);
            prev = rn;
            k += 1;
        }
    }
}

/// IK(pose) − l, mm.
fn residual<T: Real>(g: &Geometry<T>, pose: &Isometry3<T>, lengths: &[T; STRINGS]) -> Vector6<T> {
    let v = g.string_vectors(pose);
    let mut r = Vector6::zeros();
    for ((ri, vi), l) in r.iter_mut().zip(&v).zip(lengths) {
        *ri = norm(vi) - *l;
    }
    r
}

/// Rows `from`..`from` + 3 of the scaled Jacobian J_s at `pose` (the formulas of
/// [`kinematics::jacobian_rows`](super::kinematics::jacobian_rows) with the rotation columns divided by the lever; a zero-length
/// string's row is zero).
fn scaled_rows<T: Real>(
    g: &Geometry<T>,
    pose: &Isometry3<T>,
    from: usize,
    rows: &mut [[T; 6]; STRINGS],
) {
    let r = pose.rotation.to_rotation_matrix();
    let t = pose.translation.vector;
    let scale = T::one() / g.lever();
    let strings = rows.iter_mut().zip(g.anchors()).zip(g.bases());
    for ((row, a), b) in strings.skip(from).take(3) {
        let ra = r * a;
        let v = ra + t - b;
        let l = norm(&v);
        *row = if l > T::zero() {
            let u = v * (T::one() / l);
            let w = ra.cross(&u) * scale;
            [u.x, u.y, u.z, w.x, w.y, w.z]
        } else {
            [T::zero(); 6]
        };
    }
}

/// A singular or non-finite linearization (F4).
const SINGULAR: PtmError = PtmError::IllConditioned {
    condition: f32::INFINITY,
    limit: f32::INFINITY,
};

/// The whole linearization at once, written into `lin` (a cold start, a slow contraction, a
/// pose outside the reuse radius): the same rows, factorization (in `workspace`), inverse and
/// condition number as the staged refresh. On error `lin` is left invalid.
fn linearize<T: Real>(
    g: &Geometry<T>,
    pose: &Isometry3<T>,
    lin: &mut Linearization<T>,
    workspace: &mut Lu6<T>,
) -> Result<(), PtmError> {
    lin.valid = false;
    lin.pose = *pose;
    scaled_rows(g, pose, 0, workspace.rows_mut());
    scaled_rows(g, pose, 3, workspace.rows_mut());
    let threshold = workspace
        .restart_in_place(Lu6::default_pivot_tolerance())
        .map_err(|_| SINGULAR)?;
    for c in 0..6 {
        workspace
            .eliminate_column(c, threshold)
            .map_err(|_| SINGULAR)?;
    }
    let perm = workspace.permutation();
    let mut sums = [T::zero(); 6];
    let cols = &mut lin.inverse.data.0;
    for (k, s) in sums.iter_mut().enumerate() {
        let y = workspace.inverse_column(k);
        *s = y.iter().fold(-T::zero(), |acc, v| acc + v.abs());
        if let Some(c) = perm.get(k).and_then(|p| cols.get_mut(usize::from(*p))) {
            *c = y;
        }
    }
    let inv = Lu6::<T>::one_norm_of_sums(&sums).map_err(|_| SINGULAR)?;
    let condition = workspace.one_norm() * inv;
    // Finite column sums (`inv`): every entry of the inverse is finite.
    if !condition.is_finite() {
        return Err(SINGULAR);
    }
    lin.condition = condition;
    lin.valid = true;
    Ok(())
}

/// Whether ‖δt‖ + L·angle between two poses is at most `radius` (mm). The angle θ is taken from
/// |q_a·q_b| = cos(θ/2) as θ ≈ √(8 (1 − |q_a·q_b|)), which needs no trigonometry and is within
/// 1 % of θ below 0.5 rad: this is a cache-reuse heuristic, not a measurement.
///
/// One square root: ‖δt‖ ≤ s with s = radius − L·θ is tested as s ≥ 0 and ‖δt‖² ≤ s². A NaN
/// anywhere fails it.
fn within<T: Real>(a: &Isometry3<T>, b: &Isometry3<T>, lever: T, radius: T) -> bool {
    let dt2 = (a.translation.vector - b.translation.vector).norm_squared();
    let cos_half = a.rotation.coords.dot(&b.rotation.coords).abs();
    let one_minus = T::one() - cos_half;
    let angle = if one_minus > T::zero() {
        sqrt(one_minus * lit(8.0))
    } else {
        T::zero()
    };
    let slack = radius - lever * angle;
    slack >= T::zero() && dt2 <= slack * slack
}

/// q / ‖q‖ (as `UnitQuaternion::new_normalize`, with the crate's [`sqrt`]).
#[inline]
pub(super) fn normalize<T: Real>(q: Quaternion<T>) -> UnitQuaternion<T> {
    let n = norm(&q.coords);
    UnitQuaternion::new_unchecked(Quaternion::from(q.coords.unscale(n)))
}

/// Applies a step (δt, ω) with the left rotation increment, scaled to the step bounds.
fn retract<T: Real>(pose: &Isometry3<T>, step: &Vector6<T>, max_mm: T, max_rad: T) -> Isometry3<T> {
    // By component, not `fixed_rows`: no run-time view check (F15).
    let dt = Vector3::new(step.x, step.y, step.z);
    let w = Vector3::new(step.w, step.a, step.b);
    // Compare squared norms: the square roots are needed only when a bound is hit.
    let mut s = T::one();
    let nt2 = dt.norm_squared();
    if nt2 > max_mm * max_mm {
        s = max_mm / sqrt(nt2);
    }
    let nw2 = w.norm_squared();
    if nw2 * s * s > max_rad * max_rad {
        s = max_rad / sqrt(nw2);
    }
    // q ← normalize((1, ω/2) ⊗ q): agrees with exp(ω) ⊗ q to second order in |ω| and needs no
    // trigonometry; Newton's convergence rate depends only on first-order agreement.
    let half: T = lit(0.5);
    let dq = Quaternion::from_parts(T::one(), w * (s * half));
    let rotation = normalize(dq * pose.rotation.into_inner());
    Isometry3::from_parts(
        Translation3::from(pose.translation.vector + dt * s),
        rotation,
    )
}

impl<T: Real> Solver<T> {
    /// A placeholder for a controller that is not initialised yet (`Controller::uninit`): zeros,
    /// not a valid value to compute with.
    pub(crate) const fn blank() -> Self {
        Self::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ptm::TrackerConfig;

    /// The pose `s` mm along x (and a little rotation) from the nominal one.
    fn along(g: &Geometry<f64>, s: f64) -> Isometry3<f64> {
        Isometry3::new(
            Vector3::new(s, 0.3 * s, -0.2 * s),
            Vector3::new(0.002 * s, 0.0, 0.001 * s),
        ) * g.nominal_pose()
    }

    /// The condition number of the scaled Jacobian at `pose`, computed directly.
    fn condition_at(g: &Geometry<f64>, pose: &Isometry3<f64>) -> f64 {
        let j = crate::ptm::kinematics::jacobian(g, pose);
        let inv = j.try_inverse().unwrap();
        crate::ptm::kinematics::condition_number_1(g, &j, &inv)
    }

    /// `within` with one square root decides as ‖δt‖ + L·θ ≤ radius with two does, except
    /// within rounding of the boundary, over pairs of poses spread across it.
    #[test]
    fn within_with_one_square_root_is_the_two_root_test() {
        let g = Geometry::<f64>::posterior();
        let lever = g.lever();
        let radius = REUSE_RADIUS_MM;
        let two_roots = |a: &Isometry3<f64>, b: &Isometry3<f64>| {
            let dt = (a.translation.vector - b.translation.vector).norm();
            let c = a.rotation.coords.dot(&b.rotation.coords).abs();
            let angle = if 1.0 - c > 0.0 {
                (8.0 * (1.0 - c)).sqrt()
            } else {
                0.0
            };
            (dt + lever * angle, dt + lever * angle <= radius)
        };
        let (mut inside, mut outside) = (0, 0);
        let a = g.nominal_pose();
        for k in 0..2000 {
            let x = f64::from(k);
            let scale = 2.0 * radius * (0.37 * x).sin().abs();
            let b = Isometry3::new(
                Vector3::new((0.7 * x).sin(), (1.3 * x).cos(), (2.1 * x).sin()) * scale * 0.6,
                Vector3::new((0.5 * x).cos(), (1.9 * x).sin(), (0.9 * x).cos()) * scale * 0.4
                    / lever,
            ) * a;
            let (distance, expected) = two_roots(&a, &b);
            if (distance - radius).abs() > 1e-9 * radius {
                assert_eq!(within(&a, &b, lever, radius), expected, "k {k}: {distance}");
                if expected { inside += 1 } else { outside += 1 }
            }
            assert!(!within(&a, &b, lever, f64::NAN));
        }
        assert!(
            inside > 100 && outside > 100,
            "{inside} inside, {outside} outside"
        );
    }

    // F4: the staged refresh keeps the reported condition young: after every solve of a slow
    // trajectory (no immediate re-linearization), the active linearization's pose is at most
    // CONDITION_CHECK_SOLVES solves old and within the reuse radius, and a refresh commits
    // every REFRESH_STAGES solves.
    #[test]
    fn f4_linearization_age_never_exceeds_the_bound() {
        let g = Geometry::<f64>::posterior();
        let mut solver = Solver::new();
        let mut commits = 0;
        let mut last_pose = None;
        for k in 0..400 {
            let truth = along(&g, 0.001 * f64::from(k));
            let guess = last_pose.unwrap_or(truth);
            let slot = solver.active;
            let sol = solver
                .solve(&g, &g.string_lengths(&truth), &guess, 1e-10, 30)
                .unwrap();
            assert!(
                solver.age <= CONDITION_CHECK_SOLVES,
                "solve {k}: age {}",
                solver.age
            );
            let lin = solver.active().unwrap();
            assert!(within(
                &lin.pose,
                &sol.pose,
                g.lever(),
                lit(REUSE_RADIUS_MM)
            ));
            assert!(sol.condition.is_finite() && sol.condition >= 1.0);
            if solver.active != slot {
                commits += 1;
            }
            last_pose = Some(sol.pose);
        }
        assert!(commits >= 400 / REFRESH_STAGES - 2, "{commits} refreshes");
    }

    // F4: a tracker moving slowly (inside the reuse radius, so nothing re-linearizes at once)
    // into poses whose conditioning exceeds the limit refuses them (IllConditioned) at the
    // latest CONDITION_CHECK_SOLVES updates after the first such pose, and never before it.
    #[test]
    fn f4_ill_conditioning_is_refused_within_condition_check_solves() {
        let g = Geometry::<f64>::posterior();
        let c0 = condition_at(&g, &along(&g, 0.0));
        // The direction along which the conditioning worsens.
        let dir = if condition_at(&g, &along(&g, 0.8)) > c0 {
            1.0
        } else {
            -1.0
        };
        let c1 = condition_at(&g, &along(&g, 0.8 * dir));
        assert!(
            c1 > c0 * 1.001,
            "the path must worsen the conditioning: {c0} → {c1}"
        );
        let limit = 0.5 * (c0 + c1);
        let config = TrackerConfig {
            max_condition: limit,
            ..TrackerConfig::default()
        };
        let mut tracker = crate::ptm::Tracker::new(g, config, along(&g, 0.0)).unwrap();
        let mut first_above = None;
        let mut first_refused = None;
        for k in 0..800 {
            let truth = along(&g, 0.001 * dir * f64::from(k));
            let result = tracker.update(&g.string_lengths(&truth));
            if first_above.is_none() && condition_at(&g, &truth) > limit {
                first_above = Some(k);
            }
            match result {
                Ok(_) => {}
                Err(PtmError::IllConditioned { .. }) => {
                    first_refused = Some(k);
                    break;
                }
                Err(e) => panic!("update {k}: {e:?}"),
            }
        }
        let (above, refused) = (first_above.unwrap(), first_refused.unwrap());
        assert!(
            refused >= above,
            "refused at {refused}, conditioning crossed at {above}"
        );
        assert!(
            refused - above <= CONDITION_CHECK_SOLVES,
            "refused {} updates after the crossing (bound {CONDITION_CHECK_SOLVES})",
            refused - above
        );
    }

    // F14: the Newton loop's bound, the tick's one configured loop bound: the limit + 1
    // refused, the limit accepted.
    #[test]
    fn max_iterations_has_an_upper_limit() {
        let mut c = TrackerConfig::<f64>::default();
        assert!(c.max_iterations <= MAX_ITERATIONS_LIMIT);
        c.max_iterations = MAX_ITERATIONS_LIMIT;
        assert_eq!(c.validate(), Ok(()));
        c.max_iterations = MAX_ITERATIONS_LIMIT + 1;
        assert_eq!(
            c.validate(),
            Err(PtmError::InvalidConfig {
                field: "max_iterations"
            })
        );
        c.max_iterations = u32::MAX;
        assert!(c.validate().is_err());
        let c = TrackerConfig::<f32> {
            max_iterations: MAX_ITERATIONS_LIMIT + 1,
            ..Default::default()
        };
        assert!(c.validate().is_err());
    }
}
