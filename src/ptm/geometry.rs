//! PTM geometry: where the six strings attach, the Table I presets, and the string lengths of a
//! pose (Eq. 5).

use nalgebra::{Isometry3, Vector3, Vector6};

use super::PtmError;
use super::error::PointSet;
use crate::num::Real;
use crate::num::lit;

/// Number of strings of the PTM ("1-1-1-1-1-1" layout: each string has its own anchor hole and its
/// own potentiometer).
pub const STRINGS: usize = 6;

/// Smallest distance, mm, that two points of one set may have, and the smallest spread off a line
/// that a point set must have, for [`Geometry::new`] to accept it. Real anchor holes and string
/// exits are millimetres apart; 0.1 mm is well below any buildable layout and well above rounding.
pub const MIN_POINT_SEPARATION_MM: f64 = 0.1;

/// Posterior anchor of Table I, mm in {A}. The rows follow a_i = (0, r sin θ_i, −r cos θ_i) with
/// r = 19 mm and θ = 1.15, 1.23, 2.67 rad, θ_{4..6} = −θ_{1..3}, rounded to 0.01 mm by the paper.
/// (docs/system.md writes Eq. 4 with +r cos θ; the table's z has the opposite sign, and the table is what
/// the paper's results were computed with, so the table is kept as printed.)
const POSTERIOR_ANCHORS: [[f64; 3]; STRINGS] = [
    [0.00, 17.37, -7.70],
    [0.00, 17.90, -6.37],
    [0.00, 8.62, 16.93],
    [0.00, -17.37, -7.70],
    [0.00, -17.90, -6.37],
    [0.00, -8.62, 16.93],
];

/// Anterior anchor of Table I, mm in {A}.
const ANTERIOR_ANCHORS: [[f64; 3]; STRINGS] = [
    [0.00, 5.87, -18.07],
    [0.00, 18.79, 2.81],
    [0.00, 18.17, 5.56],
    [0.00, -5.87, -18.07],
    [0.00, -18.79, 2.81],
    [0.00, -18.17, 5.56],
];

/// String exit points of Table I, mm in {B} (from CAD; shared by both anchors).
const BASES: [[f64; 3]; STRINGS] = [
    [29.73, 34.78, 12.41],
    [29.73, 44.78, 31.41],
    [29.73, 35.22, 45.59],
    [29.73, -35.22, 12.41],
    [29.73, -45.22, 31.41],
    [29.73, -34.78, 45.59],
];

/// Where the six strings attach: anchor points a_i in the anchor frame {A} (bite block on the
/// teeth) and base points b_i in the base frame {B} (on the robot flange), mm. Row i is string
/// s_(i+1).
///
/// A pose is always {A} expressed in {B}: a point p_A of the anchor is at `pose * p_A` in {B}.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Geometry<T: Real> {
    anchors: [Vector3<T>; STRINGS],
    bases: [Vector3<T>; STRINGS],
    /// RMS distance of the anchors from the origin of {A}, mm: the length that turns a rotation
    /// (rad) into a displacement (mm) when the Jacobian's conditioning is measured.
    lever: T,
    /// The same points by coordinate (a_x, a_y, a_z, b_x, b_y, b_z over the six strings), so that
    /// the solver's hot loop runs on contiguous vectors the compiler can vectorize.
    soa: [Vector6<T>; 6],
}

impl<T: Real> Geometry<T> {
    /// Validates and builds a geometry from anchor points (mm in {A}) and base points (mm in {B}).
    ///
    /// Refused: a non-finite coordinate, two points of one set closer than
    /// [`MIN_POINT_SEPARATION_MM`], or a set whose points all lie on one line (the pose would not be
    /// observable).
    ///
    /// ```
    /// use endoctl::nalgebra::Vector3;
    /// use endoctl::ptm::Geometry;
    /// let p = Geometry::<f64>::posterior();
    /// let g = Geometry::new(*p.anchors(), *p.bases()).unwrap();
    /// assert_eq!(g, p);
    /// assert!(Geometry::new([Vector3::<f64>::zeros(); 6], *p.bases()).is_err());
    /// ```
    pub fn new(
        anchors: [Vector3<T>; STRINGS],
        bases: [Vector3<T>; STRINGS],
    ) -> Result<Self, PtmError> {
        check_set(&anchors, PointSet::Anchors)?;
        check_set(&bases, PointSet::Bases)?;
        Ok(Self::from_parts(anchors, bases))
    }

    fn from_parts(anchors: [Vector3<T>; STRINGS], bases: [Vector3<T>; STRINGS]) -> Self {
        let mut sum = T::zero();
        for a in &anchors {
            sum += a.norm_squared();
        }
        let rms = (sum / lit(STRINGS as f64)).sqrt();
        // A geometry whose anchors all sit at the origin is collinear and refused by `new`; the
        // presets have 19 mm. Guard anyway so the scaling is never zero.
        let lever = if rms > T::default_epsilon() {
            rms
        } else {
            T::one()
        };
        let coord = |pts: &[Vector3<T>; STRINGS], c: usize| {
            let mut v = Vector6::zeros();
            for (vi, p) in v.iter_mut().zip(pts) {
                *vi = p.get(c).copied().unwrap_or_else(T::zero);
            }
            v
        };
        let soa = [
            coord(&anchors, 0),
            coord(&anchors, 1),
            coord(&anchors, 2),
            coord(&bases, 0),
            coord(&bases, 1),
            coord(&bases, 2),
        ];
        Self {
            anchors,
            bases,
            lever,
            soa,
        }
    }

    fn from_table(anchors: &[[f64; 3]; STRINGS]) -> Self {
        let conv = |rows: &[[f64; 3]; STRINGS]| {
            rows.map(|[x, y, z]| Vector3::new(lit::<T>(x), lit(y), lit(z)))
        };
        Self::from_parts(conv(anchors), conv(&BASES))
    }

    /// The posterior anchor of Table I with the CAD base points (the paper's optimised layout,
    /// r = 19 mm, θ = 1.15, 1.23, 2.67 rad).
    ///
    /// ```
    /// let g = endoctl::ptm::Geometry::<f32>::posterior();
    /// assert_eq!(g.anchors()[2].z, 16.93);
    /// ```
    pub fn posterior() -> Self {
        Self::from_table(&POSTERIOR_ANCHORS)
    }

    /// The anterior anchor of Table I with the same base points.
    ///
    /// ```
    /// let g = endoctl::ptm::Geometry::<f64>::anterior();
    /// assert_eq!(g.anchors()[0].y, 5.87);
    /// ```
    pub fn anterior() -> Self {
        Self::from_table(&ANTERIOR_ANCHORS)
    }

    /// endoctl's nominal pose of {A} in {B} for the Table I layouts: axes parallel, the origin of {A}
    /// at (−10, 0, 0) mm, so the anchor plane lies 39.73 mm in front of the base plane.
    ///
    /// The paper does not give the registered pose; endoctl's tests, benches and simulation use this
    /// one, with the PTM's required workspace (S1: a cylinder 28 mm long, 13 mm across, roll/pitch
    /// ±10°) centred on it with its axis along x of {B}. There the strings are 30–79 mm long (48–61 mm
    /// at the nominal pose), stay within about ±18.5 mm of their nominal lengths, the 2-norm condition
    /// number stays below 16, and the mirror solution of the planar layout (behind
    /// the base plane) is about 80 mm away. Closer to the base plane, wrong-branch convergence from
    /// cold starts becomes common (measured while building the solver).
    ///
    /// ```
    /// let g = endoctl::ptm::Geometry::<f64>::posterior();
    /// let l = g.string_lengths(&g.nominal_pose());
    /// assert!(l.iter().all(|&x| x > 47.0 && x < 62.0));
    /// ```
    pub fn nominal_pose(&self) -> Isometry3<T> {
        Isometry3::translation(lit(-10.0), T::zero(), T::zero())
    }

    /// Anchor points a_i, mm in {A}.
    pub fn anchors(&self) -> &[Vector3<T>; STRINGS] {
        &self.anchors
    }

    /// Base points b_i, mm in {B}.
    pub fn bases(&self) -> &[Vector3<T>; STRINGS] {
        &self.bases
    }

    /// RMS distance of the anchors from the origin of {A}, mm (19 mm for Table I). Used to express
    /// rotations as arc lengths when the Jacobian's condition number is measured.
    pub fn lever(&self) -> T {
        self.lever
    }

    /// The string vectors v_i = ᴮR_A a_i + ᴮt_A − b_i, mm in {B}, from each base point to its anchor.
    pub fn string_vectors(&self, pose: &Isometry3<T>) -> [Vector3<T>; STRINGS] {
        let r = pose.rotation.to_rotation_matrix();
        let t = pose.translation.vector;
        let mut v = [Vector3::zeros(); STRINGS];
        for ((vi, a), b) in v.iter_mut().zip(&self.anchors).zip(&self.bases) {
            *vi = r * a + t - b;
        }
        v
    }

    /// Squared string lengths ‖v_i‖² of a pose, mm², computed coordinate-wise over the six strings
    /// (the solver's inner loop).
    pub fn squared_lengths(&self, pose: &Isometry3<T>) -> Vector6<T> {
        let r = pose.rotation.to_rotation_matrix();
        let m = r.matrix();
        let t = pose.translation.vector;
        let [ax, ay, az, bx, by, bz] = &self.soa;
        let (m00, m01, m02) = (m.m11, m.m12, m.m13);
        let (m10, m11, m12) = (m.m21, m.m22, m.m23);
        let (m20, m21, m22) = (m.m31, m.m32, m.m33);
        let vx = ax * m00 + ay * m01 + az * m02 - bx.add_scalar(-t.x);
        let vy = ax * m10 + ay * m11 + az * m12 - by.add_scalar(-t.y);
        let vz = ax * m20 + ay * m21 + az * m22 - bz.add_scalar(-t.z);
        vx.component_mul(&vx) + vy.component_mul(&vy) + vz.component_mul(&vz)
    }

    /// String lengths of a pose, mm (Eq. 5): l_i = ‖ᴮR_A a_i + ᴮt_A − b_i‖, with `pose` = {A}
    /// expressed in {B}.
    ///
    /// ```
    /// use endoctl::nalgebra::Isometry3;
    /// let g = endoctl::ptm::Geometry::<f64>::posterior();
    /// let l = g.string_lengths(&Isometry3::identity());
    /// assert!((l[0] - (29.73f64.powi(2) + 17.41f64.powi(2) + 20.11f64.powi(2)).sqrt()).abs() < 1e-12);
    /// ```
    pub fn string_lengths(&self, pose: &Isometry3<T>) -> [T; STRINGS] {
        self.string_vectors(pose).map(|v| v.norm())
    }
}

fn check_set<T: Real>(points: &[Vector3<T>; STRINGS], set: PointSet) -> Result<(), PtmError> {
    let min_sep: T = lit(MIN_POINT_SEPARATION_MM);
    for (i, p) in points.iter().enumerate() {
        if !crate::num::all_finite(p.iter()) {
            return Err(PtmError::NonFiniteGeometry {
                set,
                index: i as u8,
            });
        }
    }
    // Farthest pair: the line through them is the best candidate for collinearity.
    let mut far = (0usize, 0usize, T::zero());
    for (i, p) in points.iter().enumerate() {
        for (j, q) in points.iter().enumerate().skip(i + 1) {
            let d = (p - q).norm();
            if d < min_sep {
                return Err(PtmError::CoincidentPoints {
                    set,
                    first: i as u8,
                    second: j as u8,
                    distance_mm: crate::num::to_f32(d),
                });
            }
            if d > far.2 {
                far = (i, j, d);
            }
        }
    }
    let (Some(p0), Some(p1)) = (points.get(far.0), points.get(far.1)) else {
        return Ok(());
    };
    let axis = (p1 - p0) / far.2;
    let mut spread = T::zero();
    for p in points {
        let off = (p - p0).cross(&axis).norm();
        if off > spread {
            spread = off;
        }
    }
    if spread < min_sep {
        return Err(PtmError::Collinear {
            set,
            spread_mm: crate::num::to_f32(spread),
        });
    }
    Ok(())
}

impl<T: Real> Geometry<T> {
    /// A placeholder for a controller that is not initialised yet (`Controller::uninit`): zeros,
    /// not a valid value to compute with.
    pub(crate) const fn blank() -> Self {
        Self {
            anchors: [crate::num::zero3(); STRINGS],
            bases: [crate::num::zero3(); STRINGS],
            lever: T::ZERO,
            soa: [crate::num::zeros_const(); 6],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_pass_validation() {
        for g in [Geometry::<f64>::posterior(), Geometry::anterior()] {
            let rebuilt = Geometry::new(*g.anchors(), *g.bases());
            assert_eq!(rebuilt, Ok(g));
        }
        let g = Geometry::<f32>::posterior();
        assert_eq!(Geometry::new(*g.anchors(), *g.bases()), Ok(g));
    }

    #[test]
    fn posterior_rows_follow_eq4_with_negative_cosine() {
        let g = Geometry::<f64>::posterior();
        let theta = [1.15f64, 1.23, 2.67, -1.15, -1.23, -2.67];
        for (a, th) in g.anchors().iter().zip(theta) {
            // The paper printed 0.01 mm but its rows deviate from Eq. 4 by up to 0.06 mm.
            assert!((a.y - 19.0 * th.sin()).abs() < 0.1, "{a:?}");
            assert!((a.z + 19.0 * th.cos()).abs() < 0.1, "{a:?}");
        }
        assert!((g.lever() - 19.0).abs() < 0.01);
    }

    #[test]
    fn degenerate_geometries_are_refused() {
        let g = Geometry::<f64>::posterior();
        let mut a = *g.anchors();
        a[3] = a[1];
        assert!(matches!(
            Geometry::new(a, *g.bases()),
            Err(PtmError::CoincidentPoints {
                set: PointSet::Anchors,
                first: 1,
                second: 3,
                ..
            })
        ));
        let line: [Vector3<f64>; 6] = core::array::from_fn(|i| Vector3::new(0.0, i as f64, 0.0));
        assert!(matches!(
            Geometry::new(line, *g.bases()),
            Err(PtmError::Collinear {
                set: PointSet::Anchors,
                ..
            })
        ));
        assert!(matches!(
            Geometry::new(*g.anchors(), line),
            Err(PtmError::Collinear {
                set: PointSet::Bases,
                ..
            })
        ));
        let mut b = *g.bases();
        b[5].z = f64::NAN;
        assert_eq!(
            Geometry::new(*g.anchors(), b),
            Err(PtmError::NonFiniteGeometry {
                set: PointSet::Bases,
                index: 5
            })
        );
        b[5].z = f64::INFINITY;
        assert!(Geometry::new(*g.anchors(), b).is_err());
    }
}
