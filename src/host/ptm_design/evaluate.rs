//! The per-pose kernel of the design tools (std only): string lengths and the scaled Jacobian
//! (by [`ptm::kinematics`](crate::ptm::kinematics)), its 1-norm condition number (by
//! [`linalg::Lu6`](crate::linalg::Lu6)), and the 24 string/string and string/handpiece-edge
//! distances of Eq. 10.
//!
//! # Condition number
//! J_s (rows: strings; columns: translation, rotation / L) is factored once, P J_s = L U, with
//! partial pivoting ([`Lu6`]). Since J_s⁻¹ = U⁻¹ L⁻¹ P and a column permutation does not change
//! a 1-norm, ‖J_s⁻¹‖₁ = ‖U⁻¹ L⁻¹‖₁ exactly ([`Lu6::inverse_one_norm`]): six forward and six back
//! substitutions, no estimate. A pivot at or below [`PIVOT_MIN`] times the largest |entry| of
//! J_s reports an infinite condition (singular). [`ConditionMeasure::TwoNormSvd`] is the
//! baseline: nalgebra's SVD of the same matrix.
//!
//! # Distances
//! A string is the segment from its base point b_i to its anchor point ᴮR_A a_i + ᴮt_A. The
//! handpiece is a hexagonal prism ([`Handpiece`]) with side edges h1..h6. The 24 pairs of Eq. 10
//! are the six pairs of strings on one side (s1–s2, s1–s3, s2–s3, s4–s5, s4–s6, s5–s6) and the
//! 18 pairs s1..s3 × h1..h3 and s4..s6 × h4..h6 ([`PAIRS`]). A string *touches* the handpiece
//! when it comes within the contact distance of one of its side's edges or passes through the
//! prism (a segment/convex-polyhedron clip against the six faces and two caps); both are checked.

use std::vec::Vec;

use nalgebra::{Isometry3, Matrix6, Vector3};

use super::{DesignError, positive};
use crate::linalg::Lu6;
use crate::ptm::{Geometry, STRINGS, kinematics};

/// Relative pivot tolerance of the LU: a pivot at or below this times the largest |entry| of
/// J_s is singular (the entries of J_s are O(1): unit vectors and arms / L).
pub const PIVOT_MIN: f64 = 1e-12;

/// Which condition number the loss and the validity rule use.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum ConditionMeasure {
    /// ‖J_s‖₁‖J_s⁻¹‖₁ by the specialized LU (the tracker's measure; the default).
    #[default]
    OneNorm,
    /// σ_max / σ_min of J_s by nalgebra's SVD (the baseline; about 10× slower).
    TwoNormSvd,
}

/// One of the 24 distance pairs of Eq. 10 (0-based string and edge indices: `string: 0` is s1,
/// `edge: 0` is h1).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Pair {
    /// Two strings of one side.
    Strings(u8, u8),
    /// A string and a side edge of the handpiece prism on its side.
    Edge {
        /// String index, 0..=5.
        string: u8,
        /// Edge index, 0..=5.
        edge: u8,
    },
}

impl core::fmt::Display for Pair {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::Strings(a, b) => write!(f, "s{}-s{}", a + 1, b + 1),
            Self::Edge { string, edge } => write!(f, "s{}-h{}", string + 1, edge + 1),
        }
    }
}

const SS: [(usize, usize); 6] = [(0, 1), (0, 2), (1, 2), (3, 4), (3, 5), (4, 5)];

/// The 24 pairs, in the order of [`PoseEval::pair_distances_mm`].
pub const PAIRS: [Pair; 24] = [
    Pair::Strings(0, 1),
    Pair::Strings(0, 2),
    Pair::Strings(1, 2),
    Pair::Strings(3, 4),
    Pair::Strings(3, 5),
    Pair::Strings(4, 5),
    Pair::Edge { string: 0, edge: 0 },
    Pair::Edge { string: 0, edge: 1 },
    Pair::Edge { string: 0, edge: 2 },
    Pair::Edge { string: 1, edge: 0 },
    Pair::Edge { string: 1, edge: 1 },
    Pair::Edge { string: 1, edge: 2 },
    Pair::Edge { string: 2, edge: 0 },
    Pair::Edge { string: 2, edge: 1 },
    Pair::Edge { string: 2, edge: 2 },
    Pair::Edge { string: 3, edge: 3 },
    Pair::Edge { string: 3, edge: 4 },
    Pair::Edge { string: 3, edge: 5 },
    Pair::Edge { string: 4, edge: 3 },
    Pair::Edge { string: 4, edge: 4 },
    Pair::Edge { string: 4, edge: 5 },
    Pair::Edge { string: 5, edge: 3 },
    Pair::Edge { string: 5, edge: 4 },
    Pair::Edge { string: 5, edge: 5 },
];

/// The handpiece as a hexagonal prism fixed in {B}, dimensions as parameters (the paper gives
/// none).
///
/// The axis runs from `axis_start_mm` to `axis_end_mm` (mm in {B}). The cross-section is a regular
/// hexagon of circumradius `circumradius_mm`. Angles in the cross-section are measured from u
/// (the component of z of {B} normal to the axis; y of {B} if the axis is along z) toward
/// w = u × axis direction; the vertices (side edges) are h1..h6 at 150°, 90°, 30°, −150°, −90°,
/// −30° plus `rotation_rad`. For an axis along +x of {B}, w = +y: h1..h3 are on the side of
/// s1..s3 (+y, from low to high z) and h4..h6 mirror them.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub struct Handpiece {
    /// One end of the prism axis (the head, near the tooth), mm in {B}.
    pub axis_start_mm: Vector3<f64>,
    /// The other end, mm in {B}.
    pub axis_end_mm: Vector3<f64>,
    /// Circumradius of the hexagon (centre to side edge), mm (> 0).
    pub circumradius_mm: f64,
    /// Rotation of the hexagon about its axis, rad.
    pub rotation_rad: f64,
}

impl Handpiece {
    /// endoctl's illustrative default for the Table I base with [`Placement::table_i`]: a prism
    /// of 10 mm circumradius along the file axis (y = z = 0 of {B}) from 20 mm above the file
    /// tip (x = 10 mm, the head) to x = 40 mm, past the base plane (x = 29.73 mm). Not from the
    /// paper, which gives no dimensions.
    ///
    /// [`Placement::table_i`]: super::Placement::table_i
    ///
    /// ```
    /// use endoctl::host::ptm_design::Handpiece;
    /// let h = Handpiece::table_i_default();
    /// assert!(h.validate().is_ok());
    /// let e = h.edges();
    /// assert!(e[1].0.y > 9.99 && e[4].0.y < -9.99); // h2 on +y, h5 on −y
    /// ```
    pub fn table_i_default() -> Self {
        Self::new(
            Vector3::new(10.0, 0.0, 0.0),
            Vector3::new(40.0, 0.0, 0.0),
            10.0,
            0.0,
        )
    }

    /// A prism from its axis ends (mm in {B}), circumradius (mm) and rotation (rad).
    ///
    /// ```
    /// use endoctl::nalgebra::Vector3;
    /// use endoctl::host::ptm_design::Handpiece;
    /// let h = Handpiece::new(Vector3::zeros(), Vector3::new(30.0, 0.0, 0.0), 8.0, 0.0);
    /// assert!(h.edges().iter().all(|(a, _)| (a.norm() - 8.0).abs() < 1e-12));
    /// ```
    pub fn new(
        axis_start_mm: Vector3<f64>,
        axis_end_mm: Vector3<f64>,
        circumradius_mm: f64,
        rotation_rad: f64,
    ) -> Self {
        Self {
            axis_start_mm,
            axis_end_mm,
            circumradius_mm,
            rotation_rad,
        }
    }

    /// Checks the fields: finite, axis longer than 1e-6 mm, circumradius > 0.
    pub fn validate(&self) -> Result<(), DesignError> {
        positive(self.circumradius_mm, "Handpiece::circumradius_mm")?;
        let finite = self
            .axis_start_mm
            .iter()
            .chain(self.axis_end_mm.iter())
            .all(|x| x.is_finite())
            && self.rotation_rad.is_finite();
        if !finite || (self.axis_end_mm - self.axis_start_mm).norm() < 1e-6 {
            return Err(DesignError::InvalidParameter {
                field: "Handpiece::axis_end_mm",
            });
        }
        Ok(())
    }

    fn frame(&self) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
        let e = (self.axis_end_mm - self.axis_start_mm).normalize();
        let mut u = Vector3::z() - e * e.z;
        if u.norm() < 1e-6 {
            u = Vector3::y() - e * e.y;
        }
        let u = u.normalize();
        let w = u.cross(&e);
        (e, u, w)
    }

    fn direction(&self, angle: f64) -> Vector3<f64> {
        let (_, u, w) = self.frame();
        u * angle.cos() + w * angle.sin()
    }

    /// The six side edges h1..h6 as (start, end), mm in {B}.
    pub fn edges(&self) -> [(Vector3<f64>, Vector3<f64>); 6] {
        [150.0f64, 90.0, 30.0, -150.0, -90.0, -30.0].map(|deg| {
            let off = self.direction(deg.to_radians() + self.rotation_rad) * self.circumradius_mm;
            (self.axis_start_mm + off, self.axis_end_mm + off)
        })
    }

    /// The eight bounding planes (outward normal n, offset h: inside is n·x ≤ h).
    fn planes(&self) -> [(Vector3<f64>, f64); 8] {
        let (e, _, _) = self.frame();
        let apothem = self.circumradius_mm * (core::f64::consts::PI / 6.0).cos();
        let mut out = [(Vector3::zeros(), 0.0); 8];
        for (k, slot) in out.iter_mut().enumerate().take(6) {
            let n = self.direction((60.0 * k as f64).to_radians() + self.rotation_rad);
            *slot = (n, n.dot(&self.axis_start_mm) + apothem);
        }
        let [.., a, b] = &mut out;
        *a = (-e, -e.dot(&self.axis_start_mm));
        *b = (e, e.dot(&self.axis_end_mm));
        out
    }
}

/// Everything one pose tells about a candidate (the unpruned evaluation, for analysis, tests and
/// the bench).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PoseEval {
    /// String lengths, mm.
    pub lengths_mm: [f64; STRINGS],
    /// max_i |l_i − l₀_i|, mm.
    pub max_displacement_mm: f64,
    /// Condition number of J_s in the requested measure (∞ when singular).
    pub condition: f64,
    /// Distances of the 24 pairs, mm, in the order of [`PAIRS`].
    pub pair_distances_mm: [f64; 24],
    /// Whether a string passes through the prism.
    pub penetrates: bool,
}

impl PoseEval {
    /// The smallest of the 24 distances and its pair.
    pub fn min_distance(&self) -> (f64, Pair) {
        let mut best = (f64::INFINITY, Pair::Strings(0, 1));
        for (d, p) in self.pair_distances_mm.iter().zip(PAIRS) {
            if !(*d >= best.0) {
                best = (*d, p);
            }
        }
        best
    }
}

/// A candidate prepared for fast evaluation: its points, lever, registered lengths and the
/// handpiece.
#[derive(Clone, Debug, PartialEq)]
pub struct DesignModel {
    anchors: [Vector3<f64>; STRINGS],
    bases: [Vector3<f64>; STRINGS],
    inv_lever: f64,
    l0: [f64; STRINGS],
    edges: [(Vector3<f64>, Vector3<f64>, f64); 6],
    axis: (Vector3<f64>, Vector3<f64>, f64),
    radius: f64,
    planes: [(Vector3<f64>, f64); 8],
}

/// State of the pruned distance search over a sequence of poses.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Bounds {
    string_pairs: [f64; 6],
    axis: [f64; STRINGS],
}

impl Bounds {
    pub(crate) fn reset() -> Self {
        Self {
            string_pairs: [f64::NEG_INFINITY; 6],
            axis: [f64::NEG_INFINITY; STRINGS],
        }
    }
}

/// Running minimum of the distances over poses.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct MinDistance {
    pub(crate) mm: f64,
    pub(crate) pair: Pair,
}

impl DesignModel {
    /// Prepares `geometry` with the handpiece; l₀ are the string lengths at `registered`.
    ///
    /// ```
    /// use endoctl::ptm::Geometry;
    /// use endoctl::host::ptm_design::{ConditionMeasure, DesignModel, Handpiece};
    /// let g = Geometry::<f64>::posterior();
    /// let m = DesignModel::new(&g, &Handpiece::table_i_default(), &g.nominal_pose()).unwrap();
    /// let e = m.evaluate_pose(&g.nominal_pose(), ConditionMeasure::OneNorm);
    /// assert!(e.max_displacement_mm < 1e-12 && e.condition > 1.0 && e.condition < 1000.0);
    /// ```
    pub fn new(
        geometry: &Geometry<f64>,
        handpiece: &Handpiece,
        registered: &Isometry3<f64>,
    ) -> Result<Self, DesignError> {
        handpiece.validate()?;
        let l0 = geometry.string_lengths(registered);
        let edges = handpiece.edges().map(|(a, b)| {
            let d = b - a;
            (a, d, d.norm_squared())
        });
        let d = handpiece.axis_end_mm - handpiece.axis_start_mm;
        Ok(Self {
            anchors: *geometry.anchors(),
            bases: *geometry.bases(),
            inv_lever: 1.0 / geometry.lever(),
            l0,
            edges,
            axis: (handpiece.axis_start_mm, d, d.norm_squared()),
            radius: handpiece.circumradius_mm,
            planes: handpiece.planes(),
        })
    }

    /// Anchor points a_i, mm in {A}.
    pub fn anchors(&self) -> &[Vector3<f64>; STRINGS] {
        &self.anchors
    }

    /// Registered lengths l₀, mm.
    pub fn registered_lengths(&self) -> &[f64; STRINGS] {
        &self.l0
    }

    /// Rotated anchors ᴮR_A a_i for one orientation.
    pub(crate) fn rotate(&self, r: &nalgebra::Matrix3<f64>) -> [Vector3<f64>; STRINGS] {
        self.anchors.map(|a| r * a)
    }

    /// Anchor points in {B}, string lengths and the largest |l − l₀| for the rotated anchors `ra`
    /// and translation `t`.
    #[inline(always)]
    pub(crate) fn strings(
        &self,
        ra: &[Vector3<f64>; STRINGS],
        t: &Vector3<f64>,
    ) -> ([Vector3<f64>; STRINGS], [f64; STRINGS], f64) {
        let (p, l) = kinematics::points_and_lengths(ra, t, &self.bases);
        let mut disp: f64 = 0.0;
        for (li, l0) in l.iter().zip(&self.l0) {
            let d = (li - l0).abs();
            if !(d <= disp) {
                disp = d;
            }
        }
        (p, l, disp)
    }

    /// The scaled Jacobian J_s by rows from the rotated anchors, anchor points and lengths
    /// ([`kinematics::jacobian_rows`] with the rotation columns times 1/L).
    #[inline(always)]
    pub(crate) fn jacobian(
        &self,
        ra: &[Vector3<f64>; STRINGS],
        p: &[Vector3<f64>; STRINGS],
        l: &[f64; STRINGS],
    ) -> Mat6 {
        kinematics::jacobian_rows(ra, p, &self.bases, l, self.inv_lever)
    }

    /// Condition number of J_s in the requested measure.
    #[inline(always)]
    pub(crate) fn condition(&self, j: &Mat6, measure: ConditionMeasure) -> f64 {
        match measure {
            ConditionMeasure::OneNorm => condition_1(j),
            ConditionMeasure::TwoNormSvd => condition_2_svd(j),
        }
    }

    /// Everything at one pose, without pruning (analysis, tests, bench).
    pub fn evaluate_pose(&self, pose: &Isometry3<f64>, measure: ConditionMeasure) -> PoseEval {
        let r = pose.rotation.to_rotation_matrix().into_inner();
        let ra = self.rotate(&r);
        let (p, l, disp) = self.strings(&ra, &pose.translation.vector);
        let j = self.jacobian(&ra, &p, &l);
        let condition = self.condition(&j, measure);
        let mut d = [0.0; 24];
        let mut penetrates = false;
        for (slot, pair) in d.iter_mut().zip(PAIRS) {
            *slot = match pair {
                Pair::Strings(a, b) => self.string_string(&p, a as usize, b as usize),
                Pair::Edge { string, edge } => self.string_edge(&p, string as usize, edge as usize),
            };
        }
        for (pi, b) in p.iter().zip(&self.bases) {
            penetrates |= self.penetrates(b, pi);
        }
        PoseEval {
            lengths_mm: l,
            max_displacement_mm: disp,
            condition,
            pair_distances_mm: d,
            penetrates,
        }
    }

    fn string_string(&self, p: &[Vector3<f64>; STRINGS], i: usize, j: usize) -> f64 {
        match (p.get(i), p.get(j), self.bases.get(i), self.bases.get(j)) {
            (Some(pi), Some(pj), Some(bi), Some(bj)) => {
                let (d1, d2) = (pi - bi, pj - bj);
                segment_distance(bi, &d1, d1.norm_squared(), bj, &d2, d2.norm_squared())
            }
            _ => f64::NAN,
        }
    }

    fn string_edge(&self, p: &[Vector3<f64>; STRINGS], i: usize, e: usize) -> f64 {
        match (p.get(i), self.bases.get(i), self.edges.get(e)) {
            (Some(pi), Some(bi), Some((s, d, dd))) => {
                let d1 = pi - bi;
                segment_distance(bi, &d1, d1.norm_squared(), s, d, *dd)
            }
            _ => f64::NAN,
        }
    }

    fn string_axis(&self, b: &Vector3<f64>, p: &Vector3<f64>) -> f64 {
        let d1 = p - b;
        let (s, d, dd) = &self.axis;
        segment_distance(b, &d1, d1.norm_squared(), s, d, *dd)
    }

    /// Whether the segment b → p passes through the prism (Cyrus–Beck clip).
    fn penetrates(&self, b: &Vector3<f64>, p: &Vector3<f64>) -> bool {
        let d = p - b;
        let (mut lo, mut hi) = (0.0f64, 1.0f64);
        for (n, h) in &self.planes {
            let num = h - n.dot(b);
            let den = n.dot(&d);
            if den.abs() < 1e-15 {
                if num < 0.0 {
                    return false;
                }
            } else if den > 0.0 {
                hi = hi.min(num / den);
            } else {
                lo = lo.max(num / den);
            }
            if lo > hi {
                return false;
            }
        }
        true
    }

    /// Updates the running minimum distance with pruning (module docs of
    /// [`search`](super::search)): `step` is the length of the common translation of all anchor
    /// points since the last call, with the rotation unchanged (mm; ∞ resets). Returns `true` when a string touches the handpiece (within
    /// `contact_mm` of an edge of its side, or through the prism).
    #[inline(always)]
    pub(crate) fn update_distances(
        &self,
        p: &[Vector3<f64>; STRINGS],
        step: f64,
        bounds: &mut Bounds,
        min: &mut MinDistance,
        contact_mm: f64,
    ) -> bool {
        // Both anchor ends move by the same δt: P(s) + s δt and Q(u) + u δt with s, u ∈ [0, 1]
        // stay at least d − |s − u| |δt| ≥ d − |δt| apart.
        for (lb, &(i, j)) in bounds.string_pairs.iter_mut().zip(&SS) {
            *lb -= step;
            if *lb > min.mm {
                continue;
            }
            let d = self.string_string(p, i, j);
            *lb = d;
            if d < min.mm {
                *min = MinDistance {
                    mm: d,
                    pair: Pair::Strings(i as u8, j as u8),
                };
            }
        }
        for (i, ((lb, pi), b)) in bounds.axis.iter_mut().zip(p).zip(&self.bases).enumerate() {
            *lb -= step;
            let threshold = if min.mm > contact_mm {
                min.mm
            } else {
                contact_mm
            };
            if *lb - self.radius > threshold {
                continue;
            }
            let d_axis = self.string_axis(b, pi);
            *lb = d_axis;
            if d_axis - self.radius > threshold {
                continue;
            }
            if d_axis < self.radius && self.penetrates(b, pi) {
                return true;
            }
            let first = if i < 3 { 0 } else { 3 };
            for e in first..first + 3 {
                let d = self.string_edge(p, i, e);
                if !(d > contact_mm) {
                    return true;
                }
                if d < min.mm {
                    *min = MinDistance {
                        mm: d,
                        pair: Pair::Edge {
                            string: i as u8,
                            edge: e as u8,
                        },
                    };
                }
            }
        }
        false
    }

    /// Distances of all 24 pairs and the penetration flag at anchor points `p` (the interference
    /// analysis).
    pub(crate) fn all_distances(&self, p: &[Vector3<f64>; STRINGS]) -> ([f64; 24], bool) {
        let mut d = [0.0; 24];
        for (slot, pair) in d.iter_mut().zip(PAIRS) {
            *slot = match pair {
                Pair::Strings(a, b) => self.string_string(p, a as usize, b as usize),
                Pair::Edge { string, edge } => self.string_edge(p, string as usize, edge as usize),
            };
        }
        let pen = p
            .iter()
            .zip(&self.bases)
            .any(|(pi, b)| self.penetrates(b, pi));
        (d, pen)
    }
}

/// The 1-norm condition number ‖A‖₁‖A⁻¹‖₁ (∞ when singular).
#[inline(always)]
pub(crate) fn condition_1(a: &Mat6) -> f64 {
    Lu6::from_rows(a, PIVOT_MIN)
        .and_then(|lu| lu.condition_number_1())
        .unwrap_or(f64::INFINITY)
}

/// The 2-norm condition number by nalgebra's SVD (the baseline).
pub(crate) fn condition_2_svd(a: &Mat6) -> f64 {
    let s = from_rows(a).singular_values();
    let (max, min) = (s.max(), s.min());
    if min > 0.0 && max.is_finite() {
        max / min
    } else {
        f64::INFINITY
    }
}

/// Distance between the segments p1 + s d1 and p2 + t d2 (s, t ∈ [0, 1]), with a = |d1|² and
/// e = |d2|² given (closest points by clamping, after Ericson, Real-Time Collision Detection
/// §5.1.9). Degenerate segments are treated as points.
#[inline(always)]
pub(crate) fn segment_distance(
    p1: &Vector3<f64>,
    d1: &Vector3<f64>,
    a: f64,
    p2: &Vector3<f64>,
    d2: &Vector3<f64>,
    e: f64,
) -> f64 {
    let r = p1 - p2;
    let f = d2.dot(&r);
    const TINY: f64 = 1e-18;
    let (s, t) = if a <= TINY && e <= TINY {
        (0.0, 0.0)
    } else if a <= TINY {
        (0.0, (f / e).clamp(0.0, 1.0))
    } else {
        let c = d1.dot(&r);
        if e <= TINY {
            ((-c / a).clamp(0.0, 1.0), 0.0)
        } else {
            let b = d1.dot(d2);
            let denom = a * e - b * b;
            let mut s = if denom > 1e-12 * a * e {
                ((b * f - c * e) / denom).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let mut t = (b * s + f) / e;
            if t < 0.0 {
                t = 0.0;
                s = (-c / a).clamp(0.0, 1.0);
            } else if t > 1.0 {
                t = 1.0;
                s = ((b - c) / a).clamp(0.0, 1.0);
            }
            (s, t)
        }
    };
    (r + d1 * s - d2 * t).norm()
}

/// Distance between the segments p1–q1 and p2–q2, mm (exposed for tests).
///
/// ```
/// use endoctl::nalgebra::Vector3;
/// use endoctl::host::ptm_design::evaluate::segment_distance_mm;
/// let d = segment_distance_mm(&Vector3::zeros(), &Vector3::x(), &Vector3::new(0.5, 2.0, 0.0), &Vector3::new(0.5, 3.0, 0.0));
/// assert!((d - 2.0).abs() < 1e-12);
/// ```
pub fn segment_distance_mm(
    p1: &Vector3<f64>,
    q1: &Vector3<f64>,
    p2: &Vector3<f64>,
    q2: &Vector3<f64>,
) -> f64 {
    let (d1, d2) = (q1 - p1, q2 - p2);
    segment_distance(p1, &d1, d1.norm_squared(), p2, &d2, d2.norm_squared())
}

/// A 6 × 6 matrix stored by rows.
pub(crate) type Mat6 = [[f64; 6]; 6];

/// The matrix of rows `a`.
fn from_rows(a: &Mat6) -> Matrix6<f64> {
    // nalgebra stores by columns: the matrix whose columns are a's rows is aᵀ.
    Matrix6::from_data(nalgebra::ArrayStorage(*a)).transpose()
}

/// Row-major copy of a nalgebra matrix (tests and the bench compare against nalgebra).
pub fn to_rows(m: &Matrix6<f64>) -> Mat6 {
    m.transpose().data.0
}

/// The 1-norm condition number ‖A‖₁‖A⁻¹‖₁ of a 6 × 6 matrix given by rows, as the design tools
/// compute it ([`Lu6`] with the relative pivot tolerance [`PIVOT_MIN`]; ∞ when singular),
/// exposed for tests and the bench.
///
/// ```
/// use endoctl::host::ptm_design::evaluate::condition_number_1;
/// let mut a = [[0.0; 6]; 6];
/// for (i, row) in a.iter_mut().enumerate() { row[i] = (i + 1) as f64; }
/// assert!((condition_number_1(&a) - 6.0).abs() < 1e-12);
/// ```
pub fn condition_number_1(a: &[[f64; 6]; 6]) -> f64 {
    condition_1(a)
}

/// The 2-norm condition number of a 6 × 6 matrix given by rows, by nalgebra's SVD (baseline).
pub fn condition_number_2_svd(a: &[[f64; 6]; 6]) -> f64 {
    condition_2_svd(a)
}

/// The 24 pair labels in the order of [`PAIRS`] ("s1-s2", …, "s6-h6"), for reports.
pub fn pair_labels() -> Vec<std::string::String> {
    PAIRS.iter().map(|p| std::format!("{p}")).collect()
}
