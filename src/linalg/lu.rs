//! The 6 × 6 LU factorization with partial pivoting.
//!
//! Shape of the code: the matrix is kept by rows (a row swap is one swap of two arrays) and each
//! elimination step and each unit-vector solve is a function of a const column index, called
//! once per column. Every loop then has constant bounds and every `get` a constant index, so the
//! optimizer lays the factorization out as straight-line code without index checks (measured on
//! the Cortex-M4F: a loop form with run-time bounds cost twice as many instructions).

use nalgebra::{ArrayStorage, Matrix6, Vector6};

use super::LinalgError;
use crate::num::{Real, lit};

/// The dimension: every matrix of this module is `N × N`.
pub const N: usize = 6;

/// A 6 × 6 matrix by rows: `a[i]` is row i.
type Rows<T> = [[T; N]; N];

/// The LU factorization P A = L U of a 6 × 6 matrix with partial pivoting (at each column, the
/// row with the first largest |entry| on or below the diagonal; ties keep the upper row).
///
/// L is unit lower triangular and stored below the diagonal, U on and above it, in one matrix;
/// P is kept as the permutation of row indices. The reciprocals of U's diagonal are kept, so a
/// solve does no division. Factoring costs 6 reciprocals and 55 multiply-subtracts, a solve 36
/// multiply-adds, the inverse or the exact 1-norm of the inverse 6 solves for unit vectors
/// (skipping their leading zeros: 125 multiply-adds).
///
/// The elimination is the textbook right-looking order (l_ik = a_ik · (1/a_kk), then
/// a_ij −= l_ik · a_kj), and the substitutions sum their products left to right.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lu6<T: Real> {
    /// L below the diagonal, U on and above, by rows.
    lu: Rows<T>,
    /// 1 / u_kk.
    inv_diag: [T; N],
    /// Row k of P A is row `perm[k]` of A.
    perm: [u8; N],
    /// ‖A‖₁ of the factored matrix.
    norm: T,
}

/// Swaps `s[k]` and `s[p]` for `k < p` without an index check that could panic.
#[inline(always)]
fn swap_entries<X>(s: &mut [X; N], k: usize, p: usize) {
    if let Some((lo, hi)) = s.split_at_mut_checked(p)
        && let (Some(a), Some(b)) = (lo.get_mut(k), hi.first_mut())
    {
        core::mem::swap(a, b);
    }
}

/// The largest entry, NaN-sticky: a NaN is kept, never replaced by a later number.
#[inline(always)]
fn max_sticky<T: Real>(xs: &[T; N]) -> T {
    let mut best = T::zero();
    for s in xs {
        if !(*s <= best) && best >= T::zero() {
            best = *s;
        }
    }
    best
}

/// Entry (i, j) of a row-major matrix (zero if out of range, which the constant loops exclude).
#[inline(always)]
fn at<T: Real>(a: &Rows<T>, i: usize, j: usize) -> T {
    a.get(i)
        .and_then(|row| row.get(j))
        .copied()
        .unwrap_or_else(T::zero)
}

impl<T: Real> Lu6<T> {
    /// The default relative pivot tolerance: N·ε of the scalar (1.3e-15 for f64, 7.2e-7 for
    /// f32). A pivot at or below this times ‖A‖₁ is rounding noise.
    pub fn default_pivot_tolerance() -> T {
        T::default_epsilon() * lit(N as f64)
    }

    /// Factors `m` with the [default pivot tolerance](Self::default_pivot_tolerance).
    ///
    /// Refuses a matrix with a non-finite entry ([`LinalgError::NonFinite`]) and one whose pivot
    /// in some column is too small ([`LinalgError::Singular`]).
    ///
    /// ```
    /// use endoctl::linalg::{LinalgError, Lu6};
    /// use endoctl::nalgebra::Matrix6;
    /// // A cyclic permutation: every diagonal entry is zero, so pivoting is needed.
    /// let p = Matrix6::<f32>::from_fn(|i, j| if j == (i + 1) % 6 { 2.0 } else { 0.0 });
    /// let inv = Lu6::new(&p).unwrap().inverse().unwrap();
    /// assert_eq!(p * inv, Matrix6::identity());
    ///
    /// let mut s = Matrix6::<f32>::identity();
    /// s[(3, 3)] = 0.0;
    /// assert_eq!(Lu6::new(&s), Err(LinalgError::Singular { column: 3 }));
    /// s[(3, 3)] = f32::NAN;
    /// assert_eq!(Lu6::new(&s), Err(LinalgError::NonFinite));
    /// ```
    #[inline]
    pub fn new(m: &Matrix6<T>) -> Result<Self, LinalgError> {
        Self::with_pivot_tolerance(m, Self::default_pivot_tolerance())
    }

    /// Factors `m`, refusing a pivot |u_kk| ≤ `tolerance` · ‖m‖₁ (a relative tolerance; a zero
    /// matrix is always refused). `tolerance` is expected in [0, 1); a NaN tolerance refuses
    /// every matrix. An entry so large that its column's absolute sum overflows counts as
    /// non-finite.
    ///
    /// ```
    /// use endoctl::linalg::{LinalgError, Lu6};
    /// use endoctl::nalgebra::Matrix6;
    /// let mut m = Matrix6::<f64>::identity();
    /// m[(5, 5)] = 1e-13;
    /// assert!(Lu6::new(&m).is_ok());
    /// assert_eq!(Lu6::with_pivot_tolerance(&m, 1e-12), Err(LinalgError::Singular { column: 5 }));
    /// ```
    #[inline]
    pub fn with_pivot_tolerance(m: &Matrix6<T>, tolerance: T) -> Result<Self, LinalgError> {
        // nalgebra stores by columns: the columns of mᵀ are the rows of m.
        Self::from_rows(&m.transpose().data.0, tolerance)
    }

    /// Factors the matrix whose row i is `rows[i]`, like [`with_pivot_tolerance`](Self::with_pivot_tolerance)
    /// (for callers that build a matrix by rows).
    ///
    /// ```
    /// use endoctl::linalg::Lu6;
    /// let rows = [[2.0, 0.0, 0.0, 0.0, 0.0, 1.0], [0.0, 1.0, 0.0, 0.0, 0.0, 0.0],
    ///     [0.0, 0.0, 1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0, 0.0, 0.0],
    ///     [0.0, 0.0, 0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 0.0, 0.0, 1.0]];
    /// let inv = Lu6::from_rows(&rows, 1e-12).unwrap().inverse().unwrap();
    /// assert_eq!(inv[(0, 5)], -0.5);
    /// ```
    #[inline]
    pub fn from_rows(rows: &[[T; N]; N], tolerance: T) -> Result<Self, LinalgError> {
        let (mut f, threshold) = Self::begin(rows, tolerance)?;
        f.eliminate::<0>(threshold)?;
        f.eliminate::<1>(threshold)?;
        f.eliminate::<2>(threshold)?;
        f.eliminate::<3>(threshold)?;
        f.eliminate::<4>(threshold)?;
        f.eliminate::<5>(threshold)?;
        Ok(f)
    }

    /// A placeholder (the identity's factors without its norm) for a factorization to be
    /// written in place with [`restart`](Self::restart).
    pub(crate) const fn blank() -> Self {
        Self {
            lu: [[T::ZERO; N]; N],
            inv_diag: [T::ZERO; N],
            perm: [0, 1, 2, 3, 4, 5],
            norm: T::ZERO,
        }
    }

    /// The matrix storage by rows, for a caller that writes the matrix to factor in place and
    /// then calls [`restart_in_place`](Self::restart_in_place) (the factors are invalid until the
    /// six eliminations ran).
    pub(crate) fn rows_mut(&mut self) -> &mut [[T; N]; N] {
        &mut self.lu
    }

    /// The staged form of [`from_rows`](Self::from_rows), in place, for a caller that spreads
    /// the factorization over several calls (the PTM solver's refresh, one stage per tick): the
    /// input scan (‖A‖₁ and the finiteness check) of the matrix written through
    /// [`rows_mut`](Self::rows_mut); returns the absolute pivot threshold to pass to
    /// [`eliminate_column`](Self::eliminate_column) for columns 0 to 5 in order. The result is
    /// the same as `from_rows`', operation for operation.
    #[inline]
    pub(crate) fn restart_in_place(&mut self, tolerance: T) -> Result<T, LinalgError> {
        let (norm, threshold) = Self::scan(&self.lu, tolerance)?;
        self.inv_diag = [T::zero(); N];
        self.perm = [0, 1, 2, 3, 4, 5];
        self.norm = norm;
        Ok(threshold)
    }

    /// Column `k` (0–5; others give zeros) of U⁻¹ L⁻¹: column `permutation()[k]` of A⁻¹.
    #[inline]
    pub(crate) fn inverse_column(&self, k: usize) -> [T; N] {
        match k {
            0 => self.unit_solution::<0>(),
            1 => self.unit_solution::<1>(),
            2 => self.unit_solution::<2>(),
            3 => self.unit_solution::<3>(),
            4 => self.unit_solution::<4>(),
            5 => self.unit_solution::<5>(),
            _ => [T::zero(); N],
        }
    }

    /// The start of [`from_rows`](Self::from_rows): the factorization not yet eliminated and
    /// the absolute pivot threshold.
    #[inline]
    fn begin(rows: &[[T; N]; N], tolerance: T) -> Result<(Self, T), LinalgError> {
        let (norm, threshold) = Self::scan(rows, tolerance)?;
        let f = Self {
            lu: *rows,
            inv_diag: [T::zero(); N],
            perm: [0, 1, 2, 3, 4, 5],
            norm,
        };
        Ok((f, threshold))
    }

    /// ‖A‖₁ and the absolute pivot threshold, or [`LinalgError::NonFinite`].
    #[inline]
    fn scan(rows: &[[T; N]; N], tolerance: T) -> Result<(T, T), LinalgError> {
        // One pass over the entries: the absolute column sums give ‖A‖₁, the scale of the pivot
        // tolerance, and a NaN or ±∞ entry makes its column sum non-finite.
        let mut sums = [-T::zero(); N];
        for row in rows {
            for (s, x) in sums.iter_mut().zip(row) {
                *s += x.abs();
            }
        }
        let norm = max_sticky(&sums);
        if !norm.is_finite() {
            return Err(LinalgError::NonFinite);
        }
        Ok((norm, norm * tolerance))
    }

    /// Elimination step `column` (0–5, in order after [`begin`](Self::begin); other values do
    /// nothing) of the staged factorization.
    #[inline]
    pub(crate) fn eliminate_column(
        &mut self,
        column: usize,
        threshold: T,
    ) -> Result<(), LinalgError> {
        match column {
            0 => self.eliminate::<0>(threshold),
            1 => self.eliminate::<1>(threshold),
            2 => self.eliminate::<2>(threshold),
            3 => self.eliminate::<3>(threshold),
            4 => self.eliminate::<4>(threshold),
            5 => self.eliminate::<5>(threshold),
            _ => Ok(()),
        }
    }

    /// ‖A⁻¹‖₁ from the absolute sums of the six columns of [`inverse_column`](Self::inverse_column),
    /// as [`inverse_one_norm`](Self::inverse_one_norm) takes them.
    #[inline]
    pub(crate) fn one_norm_of_sums(sums: &[T; N]) -> Result<T, LinalgError> {
        let best = max_sticky(sums);
        if best.is_finite() {
            Ok(best)
        } else {
            Err(LinalgError::NonFinite)
        }
    }

    /// Elimination step K: pivot search in column K, row swap, multipliers, update of the
    /// trailing rows.
    #[inline(always)]
    fn eliminate<const K: usize>(&mut self, threshold: T) -> Result<(), LinalgError> {
        let singular = LinalgError::Singular { column: K as u8 };
        // Pivot: the first largest |a_iK|, i ≥ K.
        let mut p = K;
        let mut best = at(&self.lu, K, K).abs();
        for i in K + 1..N {
            let v = at(&self.lu, i, K).abs();
            if v > best {
                best = v;
                p = i;
            }
        }
        if !(best > threshold && best.is_finite()) {
            return Err(singular);
        }
        if p != K {
            // Whole rows, L part included (LAPACK's convention).
            swap_entries(&mut self.lu, K, p);
            swap_entries(&mut self.perm, K, p);
        }
        let Some((top, rest)) = self.lu.split_at_mut_checked(K + 1) else {
            return Err(singular);
        };
        let (Some(pivot_row), Some(slot)) = (top.last(), self.inv_diag.get_mut(K)) else {
            return Err(singular);
        };
        let d = T::one() / pivot_row.get(K).copied().unwrap_or_else(T::one);
        *slot = d;
        for row in rest.iter_mut() {
            // l_iK = a_iK · (1/a_KK), stored in place; then a_ij −= l_iK · a_Kj for j > K.
            let Some(x) = row.get_mut(K) else {
                continue;
            };
            let l = *x * d;
            *x = l;
            for j in K + 1..N {
                if let (Some(x), Some(u)) = (row.get_mut(j), pivot_row.get(j)) {
                    *x -= l * *u;
                }
            }
        }
        Ok(())
    }

    /// The row permutation: row k of P A is row `permutation()[k]` of A.
    pub fn permutation(&self) -> [u8; N] {
        self.perm
    }

    /// Solves L U y = x, where `x[i] = 0` for `i < FIRST` (those products are skipped).
    #[inline(always)]
    fn substitute<const FIRST: usize>(&self, mut x: [T; N]) -> [T; N] {
        // Forward: y_i = x_i − Σ_{FIRST ≤ j < i} l_ij y_j (L has a unit diagonal). Constant
        // bounds with a guard instead of `FIRST..i`, so both loops unroll.
        // Sums start at −0, the exact additive identity (x + (−0) = x for every x, +0 included),
        // which the optimizer drops: the first product is the first term, as written by hand.
        for i in FIRST + 1..N {
            let mut s = -T::zero();
            for j in FIRST..N {
                if j < i {
                    s += at(&self.lu, i, j) * x.get(j).copied().unwrap_or_else(T::zero);
                }
            }
            if let Some(xi) = x.get_mut(i) {
                *xi -= s;
            }
        }
        // Back: y_i = (x_i − Σ_{j > i} u_ij y_j) / u_ii.
        for i in (0..N).rev() {
            let mut s = -T::zero();
            for j in 1..N {
                if j > i {
                    s += at(&self.lu, i, j) * x.get(j).copied().unwrap_or_else(T::zero);
                }
            }
            let d = self.inv_diag.get(i).copied().unwrap_or_else(T::zero);
            if let Some(xi) = x.get_mut(i) {
                // The last row has no sum (x − (−0) is not folded away: it turns −0 into +0).
                *xi = if i + 1 < N { *xi - s } else { *xi } * d;
            }
        }
        x
    }

    /// Column K of U⁻¹ L⁻¹ (the solution of L U y = e_K).
    #[inline(always)]
    fn unit_solution<const K: usize>(&self) -> [T; N] {
        let mut e = [T::zero(); N];
        if let Some(one) = e.get_mut(K) {
            *one = T::one();
        }
        self.substitute::<K>(e)
    }

    /// The six columns of U⁻¹ L⁻¹.
    #[inline(always)]
    fn unit_solutions(&self) -> [[T; N]; N] {
        [
            self.unit_solution::<0>(),
            self.unit_solution::<1>(),
            self.unit_solution::<2>(),
            self.unit_solution::<3>(),
            self.unit_solution::<4>(),
            self.unit_solution::<5>(),
        ]
    }

    /// The solution x of A x = `b`, or [`LinalgError::NonFinite`] if it overflowed (or `b` is not
    /// finite).
    ///
    /// ```
    /// use endoctl::linalg::Lu6;
    /// use endoctl::nalgebra::{Matrix6, Vector6};
    /// let a = Matrix6::<f64>::from_fn(|i, j| 1.0 / (1.0 + i as f64 + j as f64) + if i == j { 1.0 } else { 0.0 });
    /// let b = Vector6::new(1.0, -2.0, 3.0, 0.5, 0.0, 7.0);
    /// let x = Lu6::new(&a).unwrap().solve(&b).unwrap();
    /// assert!((a * x - b).amax() < 1e-14);
    /// ```
    #[inline]
    pub fn solve(&self, b: &Vector6<T>) -> Result<Vector6<T>, LinalgError> {
        let mut x = [T::zero(); N];
        for (xk, pk) in x.iter_mut().zip(self.perm) {
            *xk = b.get(usize::from(pk)).copied().unwrap_or_else(T::zero);
        }
        let y = self.substitute::<0>(x);
        if y.iter().all(|v| v.is_finite()) {
            Ok(Vector6::from(y))
        } else {
            Err(LinalgError::NonFinite)
        }
    }

    /// The inverse A⁻¹ = U⁻¹ L⁻¹ P, or [`LinalgError::NonFinite`] if an entry overflowed.
    ///
    /// ```
    /// use endoctl::linalg::Lu6;
    /// use endoctl::nalgebra::Matrix6;
    /// let a = Matrix6::<f64>::from_fn(|i, j| ((i * 7 + j * 3) % 5) as f64 + if i == j { 5.0 } else { 0.0 });
    /// let inv = Lu6::new(&a).unwrap().inverse().unwrap();
    /// assert!((a * inv - Matrix6::identity()).amax() < 1e-14);
    /// ```
    #[inline]
    pub fn inverse(&self) -> Result<Matrix6<T>, LinalgError> {
        let y = self.unit_solutions();
        let mut out = [[T::zero(); N]; N];
        let mut finite = true;
        // Column k of U⁻¹ L⁻¹ is column perm[k] of U⁻¹ L⁻¹ P (nalgebra stores by columns).
        for (yk, pk) in y.iter().zip(self.perm) {
            finite &= yk.iter().all(|v| v.is_finite());
            if let Some(col) = out.get_mut(usize::from(pk)) {
                *col = *yk;
            }
        }
        if finite {
            Ok(Matrix6::from_data(ArrayStorage(out)))
        } else {
            Err(LinalgError::NonFinite)
        }
    }

    /// The exact 1-norm ‖A⁻¹‖₁ (largest absolute column sum of the inverse), from six unit-vector
    /// solves without forming the inverse: A⁻¹ = U⁻¹ L⁻¹ P and a column permutation does not
    /// change a 1-norm, so ‖A⁻¹‖₁ = ‖U⁻¹ L⁻¹‖₁. [`LinalgError::NonFinite`] if it overflowed.
    ///
    /// ```
    /// use endoctl::linalg::{Lu6, one_norm};
    /// use endoctl::nalgebra::Matrix6;
    /// let a = Matrix6::<f64>::from_diagonal(&[1.0, 2.0, 4.0, 8.0, 0.5, 1.0].into());
    /// let lu = Lu6::new(&a).unwrap();
    /// assert_eq!(lu.inverse_one_norm(), Ok(2.0));
    /// assert_eq!(one_norm(&a) * lu.inverse_one_norm().unwrap(), 16.0); // cond₁ = 8 / 0.5
    /// ```
    #[inline]
    pub fn inverse_one_norm(&self) -> Result<T, LinalgError> {
        let mut sums = [T::zero(); N];
        for (s, col) in sums.iter_mut().zip(self.unit_solutions()) {
            *s = col.iter().fold(-T::zero(), |acc, v| acc + v.abs());
        }
        Self::one_norm_of_sums(&sums)
    }

    /// ‖A‖₁ of the factored matrix (largest absolute column sum), kept from the factorization's
    /// input scan: equal to [`one_norm`](super::one_norm) of A, without a second pass.
    ///
    /// ```
    /// use endoctl::linalg::{Lu6, one_norm};
    /// use endoctl::nalgebra::Matrix6;
    /// let a = Matrix6::<f64>::from_fn(|i, j| (i as f64 - j as f64) + if i == j { 9.0 } else { 0.0 });
    /// assert_eq!(Lu6::new(&a).unwrap().one_norm(), one_norm(&a));
    /// ```
    pub fn one_norm(&self) -> T {
        self.norm
    }

    /// The 1-norm condition number ‖A‖₁‖A⁻¹‖₁ (exact, [`inverse_one_norm`](Self::inverse_one_norm)).
    ///
    /// ```
    /// use endoctl::linalg::Lu6;
    /// use endoctl::nalgebra::Matrix6;
    /// let a = Matrix6::<f32>::from_diagonal(&[4.0, 2.0, 1.0, 0.5, 1.0, 1.0].into());
    /// assert_eq!(Lu6::new(&a).unwrap().condition_number_1(), Ok(8.0));
    /// ```
    #[inline]
    pub fn condition_number_1(&self) -> Result<T, LinalgError> {
        Ok(self.norm * self.inverse_one_norm()?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linalg::one_norm;
    use crate::num::to_f32;
    use proptest::prelude::*;

    /// A small deterministic generator (xorshift64*), so the unit tests need no RNG crate.
    struct Rng(u64);

    impl Rng {
        fn next_f64(&mut self) -> f64 {
            self.0 ^= self.0 >> 12;
            self.0 ^= self.0 << 25;
            self.0 ^= self.0 >> 27;
            let x = self.0.wrapping_mul(0x2545_F491_4F6C_DD1D);
            (x >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        }
    }

    fn amax<T: Real>(m: &Matrix6<T>) -> f64 {
        f64::from(to_f32(m.amax()))
    }

    /// A random matrix whose 1-norm condition number (by nalgebra) is below `max_cond`.
    fn well_conditioned<T: Real>(rng: &mut Rng, max_cond: f64) -> (Matrix6<T>, f64) {
        loop {
            let m = Matrix6::<f64>::from_fn(|_, _| rng.next_f64() * 10.0);
            let inv = m.try_inverse().unwrap();
            let cond = one_norm(&m) * one_norm(&inv);
            if cond < max_cond {
                return (m.map(lit), cond);
            }
        }
    }

    /// Against nalgebra's `lu()` (solve) and `try_inverse` (inverse, its 1-norm).
    fn matches_nalgebra<T: Real>(eps: f64) {
        let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
        for _ in 0..200 {
            let (m, cond) = well_conditioned::<T>(&mut rng, 1e3);
            let tol = eps * cond * 10.0;
            let lu = Lu6::new(&m).unwrap();
            let reference = m.lu();
            let b = Vector6::<T>::from_fn(|i, _| lit(rng.next_f64() + i as f64));
            let x = lu.solve(&b).unwrap();
            let x_ref = reference.solve(&b).unwrap();
            let xs = f64::from(to_f32(x_ref.amax()));
            assert!(f64::from(to_f32((x - x_ref).amax())) <= tol * xs);
            let inv = lu.inverse().unwrap();
            let inv_ref = m.try_inverse().unwrap();
            assert!(amax(&(inv - inv_ref)) <= tol * amax(&inv_ref));
            assert!(amax(&(m * inv - Matrix6::identity())) <= tol);
            let n1 = f64::from(to_f32(lu.inverse_one_norm().unwrap()));
            let n1_ref = f64::from(to_f32(one_norm(&inv_ref)));
            assert!((n1 - n1_ref).abs() <= tol * n1_ref);
            // The 1-norm from the solves is that of the formed inverse, to rounding.
            let n1_formed = f64::from(to_f32(one_norm(&inv)));
            assert!((n1 - n1_formed).abs() <= 8.0 * eps * n1_formed);
        }
    }

    #[test]
    fn matches_nalgebra_f64() {
        matches_nalgebra::<f64>(f64::EPSILON);
    }

    #[test]
    fn matches_nalgebra_f32() {
        matches_nalgebra::<f32>(f64::from(f32::EPSILON));
    }

    #[test]
    fn factors_reproduce_the_pivoted_matrix() {
        let mut rng = Rng(7);
        let (m, _) = well_conditioned::<f64>(&mut rng, 1e4);
        let lu = Lu6::new(&m).unwrap();
        let full = Matrix6::from_fn(|i, j| lu.lu[i][j]);
        let l = Matrix6::from_fn(|i, j| match i.cmp(&j) {
            core::cmp::Ordering::Greater => full[(i, j)],
            core::cmp::Ordering::Equal => 1.0,
            core::cmp::Ordering::Less => 0.0,
        });
        let u = full.upper_triangle();
        let pa = Matrix6::from_fn(|i, j| m[(usize::from(lu.perm[i]), j)]);
        assert!((l * u - pa).amax() <= 1e-13 * m.amax());
        for (k, d) in lu.inv_diag.iter().enumerate() {
            assert_eq!(*d, 1.0 / u[(k, k)]);
        }
        // Partial pivoting: |l_ij| ≤ 1.
        assert!(l.amax() <= 1.0);
    }

    #[test]
    fn needs_pivoting() {
        // The intent of the solver's former Gauss–Jordan test: a zero diagonal.
        let mut m = Matrix6::<f64>::zeros();
        for i in 0..6 {
            m[(i, (i + 1) % 6)] = f64::from(i as u8 + 1);
        }
        let lu = Lu6::new(&m).unwrap();
        let inv = lu.inverse().unwrap();
        assert!((m * inv - Matrix6::identity()).amax() < 1e-15);
        assert_eq!(lu.permutation(), [5, 0, 1, 2, 3, 4]);
    }

    #[test]
    fn singular_matrices_are_refused() {
        let mut m = Matrix6::<f64>::identity();
        m[(3, 3)] = 0.0;
        assert_eq!(Lu6::new(&m), Err(LinalgError::Singular { column: 3 }));
        // Two equal rows.
        let mut rng = Rng(3);
        let (mut m, _) = well_conditioned::<f64>(&mut rng, 1e3);
        let r = m.row(1).clone_owned();
        m.set_row(4, &r);
        assert!(matches!(Lu6::new(&m), Err(LinalgError::Singular { .. })));
        // Rank 1.
        let v = Vector6::new(1.0, 2.0, 3.0, 4.0, 5.0, 6.0);
        assert_eq!(
            Lu6::new(&(v * v.transpose())),
            Err(LinalgError::Singular { column: 1 })
        );
        assert_eq!(
            Lu6::new(&Matrix6::<f64>::zeros()),
            Err(LinalgError::Singular { column: 0 })
        );
        assert_eq!(
            Lu6::new(&Matrix6::<f32>::zeros()),
            Err(LinalgError::Singular { column: 0 })
        );
    }

    #[test]
    fn ill_conditioned_matrices_are_refused() {
        // The 6 × 6 Hilbert matrix has cond₁ ≈ 2.9e7: fine in f64, beyond f32's pivot tolerance.
        let h = Matrix6::<f64>::from_fn(|i, j| 1.0 / (1.0 + i as f64 + j as f64));
        assert!(Lu6::new(&h).is_ok());
        assert!(matches!(
            Lu6::new(&h.map(|x| x as f32)),
            Err(LinalgError::Singular { .. })
        ));
        // Rows equal to rounding in f64.
        let mut m = Matrix6::<f64>::identity();
        m.set_row(2, &(m.row(1) * (1.0 + 1e-17)));
        m[(2, 2)] = 1e-17;
        assert!(matches!(
            Lu6::new(&m),
            Err(LinalgError::Singular { column: 2 })
        ));
        // A graded matrix whose last pivot is rounding noise relative to the largest entry.
        let m = Matrix6::<f64>::from_diagonal(&[1e10, 1.0, 1.0, 1.0, 1.0, 1e-6].into());
        assert_eq!(Lu6::new(&m), Err(LinalgError::Singular { column: 5 }));
    }

    #[test]
    fn non_finite_input_is_refused() {
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            for (i, j) in [(0, 0), (1, 1), (0, 5), (5, 0), (3, 4)] {
                let mut m = Matrix6::<f64>::identity();
                m[(i, j)] = bad;
                assert_eq!(Lu6::new(&m), Err(LinalgError::NonFinite));
                let mut m = Matrix6::<f32>::identity();
                m[(i, j)] = bad as f32;
                assert_eq!(Lu6::new(&m), Err(LinalgError::NonFinite));
            }
        }
        let lu = Lu6::new(&Matrix6::<f64>::identity()).unwrap();
        assert_eq!(
            lu.solve(&Vector6::repeat(f64::NAN)),
            Err(LinalgError::NonFinite)
        );
    }

    #[test]
    fn overflow_is_refused() {
        // Finite input whose inverse overflows.
        let m = Matrix6::<f64>::from_diagonal(&[1e300, 1e300, 1e300, 1e300, 1e300, 1e-10].into());
        let lu = Lu6::with_pivot_tolerance(&m, 0.0).unwrap();
        assert_eq!(lu.inverse().map(|_| ()), Ok(()));
        let lu_b = lu.solve(&Vector6::repeat(1e300));
        assert_eq!(lu_b, Err(LinalgError::NonFinite));
        assert_eq!(
            Lu6::with_pivot_tolerance(&m, f64::NAN),
            Err(LinalgError::Singular { column: 0 })
        );
    }

    fn matrix<T: Real>(entries: std::vec::Vec<f64>) -> Matrix6<T> {
        Matrix6::from_iterator(entries.into_iter().map(lit))
    }

    /// The property for one scalar: a well-conditioned matrix is factored, its inverse and solve
    /// are accurate and equal nalgebra's; any other matrix gives a typed error or finite values,
    /// never a NaN.
    fn property<T: Real>(
        entries: std::vec::Vec<f64>,
        b: [f64; 6],
        eps: f64,
    ) -> Result<(), TestCaseError> {
        let m: Matrix6<T> = matrix(entries);
        let b = Vector6::<T>::from_iterator(b.into_iter().map(lit));
        let reference = m.try_inverse();
        match Lu6::new(&m) {
            Ok(lu) => {
                match lu.inverse() {
                    Ok(inv) => prop_assert!(inv.iter().all(|x| x.is_finite())),
                    Err(e) => prop_assert_eq!(e, LinalgError::NonFinite),
                }
                if let Ok(x) = lu.solve(&b) {
                    prop_assert!(x.iter().all(|v| v.is_finite()));
                }
                if let Ok(n) = lu.inverse_one_norm() {
                    prop_assert!(n.is_finite() && n > T::zero());
                }
                if let Some(inv_ref) = reference {
                    let cond = f64::from(to_f32(one_norm(&m) * one_norm(&inv_ref)));
                    if cond < 1e3 {
                        let tol = eps * cond * 20.0;
                        let inv = lu.inverse().unwrap();
                        prop_assert!(amax(&(inv - inv_ref)) <= tol * amax(&inv_ref));
                        let x = lu.solve(&b).unwrap();
                        let r = f64::from(to_f32((m * x - b).amax()));
                        let scale = amax(&m) * f64::from(to_f32(x.amax())) + 1.0;
                        prop_assert!(r <= tol * scale);
                    }
                }
            }
            Err(LinalgError::Singular { column }) => prop_assert!(column < 6),
            Err(LinalgError::NonFinite) => prop_assert!(false, "finite input refused as such"),
        }
        Ok(())
    }

    /// A matrix with one row a multiple of another is singular; after rounding the LU either
    /// refuses it or, when rounding left a pivot above the tolerance, reports a finite inverse
    /// whose condition number is at rounding level (≥ 1 / (2000 ε)), never a NaN.
    fn rank_deficient<T: Real>(
        entries: std::vec::Vec<f64>,
        src: usize,
        dst: usize,
        factor: f64,
    ) -> Result<(), TestCaseError> {
        let mut m: Matrix6<T> = matrix(entries);
        let r = m.row(src) * lit::<T>(factor);
        m.set_row(dst, &r);
        match Lu6::new(&m) {
            Err(LinalgError::Singular { column }) => prop_assert!(column < 6),
            Ok(lu) => {
                let n = lu.inverse_one_norm();
                prop_assert!(n.is_ok(), "{n:?}");
                let cond = f64::from(to_f32(one_norm(&m) * n.unwrap()));
                let eps = f64::from(to_f32(T::default_epsilon()));
                prop_assert!(cond >= 1.0 / (2000.0 * eps), "{cond}");
                let inv = lu.inverse();
                prop_assert!(inv.is_ok_and(|inv| inv.iter().all(|x| x.is_finite())));
            }
            Err(e) => prop_assert!(false, "{e:?}"),
        }
        Ok(())
    }

    proptest! {
        #[test]
        fn prop_lu_f64(
            entries in proptest::collection::vec(-100.0f64..100.0, 36),
            b in proptest::array::uniform6(-100.0f64..100.0),
        ) {
            property::<f64>(entries, b, f64::EPSILON)?;
        }

        #[test]
        fn prop_lu_f32(
            entries in proptest::collection::vec(-100.0f64..100.0, 36),
            b in proptest::array::uniform6(-100.0f64..100.0),
        ) {
            property::<f32>(entries, b, f64::from(f32::EPSILON))?;
        }

        #[test]
        fn prop_rank_deficient_is_refused_f64(
            entries in proptest::collection::vec(-100.0f64..100.0, 36),
            (src, dst) in (0usize..6, 0usize..6).prop_filter("distinct", |(a, b)| a != b),
            factor in -3.0f64..3.0,
        ) {
            rank_deficient::<f64>(entries, src, dst, factor)?;
        }

        #[test]
        fn prop_rank_deficient_is_refused_f32(
            entries in proptest::collection::vec(-100.0f64..100.0, 36),
            (src, dst) in (0usize..6, 0usize..6).prop_filter("distinct", |(a, b)| a != b),
            factor in -3.0f64..3.0,
        ) {
            rank_deficient::<f32>(entries, src, dst, factor)?;
        }
    }
}
