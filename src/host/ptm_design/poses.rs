//! Pose sets of the required workspace (std only): the S1 cylinder of file-tip positions in the
//! canal times the roll/pitch tilts of the file, mapped to poses ᴮT_A of the anchor in the base
//! through a documented [`Placement`] (see the [module docs](super)).

use std::vec::Vec;

use nalgebra::{Isometry3, Matrix3, Translation3, UnitQuaternion, Vector3};

use super::{DesignError, non_negative, positive};

/// Where the file tip sits in {B} and the canal in {A} (module docs of [`design`](super)).
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub struct Placement {
    /// ᴮT_T: the tool-tip frame in {B} (origin at the file tip, +z toward the tip; mm).
    pub tip_in_base: Isometry3<f64>,
    /// ᴬT_P: the canal frame in {A} (origin at the canal entrance, +z into the canal; mm).
    pub canal_in_anchor: Isometry3<f64>,
}

impl Placement {
    /// The placement used with Table I: tip at (−10, 0, 0) mm in {B}, file along −x of {B};
    /// canal entrance at (14, 0, 0) mm in {A}, canal along −x of {A}. With the tip 14 mm deep and
    /// no tilt, ᴮT_A is the nominal pose Trans(−10, 0, 0).
    ///
    /// ```
    /// use endoctl::nalgebra::Vector3;
    /// use endoctl::ptm::Geometry;
    /// use endoctl::host::ptm_design::Placement;
    /// let p = Placement::table_i();
    /// let pose = p.anchor_pose(&Vector3::new(0.0, 0.0, 14.0), 0.0, 0.0);
    /// let nominal = Geometry::<f64>::posterior().nominal_pose();
    /// assert!((pose.translation.vector - nominal.translation.vector).norm() < 1e-12);
    /// ```
    pub fn table_i() -> Self {
        // R_y(−90°): z → −x, x → +z, y → y.
        let r = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), -core::f64::consts::FRAC_PI_2);
        Self {
            tip_in_base: Isometry3::from_parts(Translation3::new(-10.0, 0.0, 0.0), r),
            canal_in_anchor: Isometry3::from_parts(Translation3::new(14.0, 0.0, 0.0), r),
        }
    }

    /// A placement from ᴮT_T and ᴬT_P.
    ///
    /// ```
    /// use endoctl::nalgebra::Isometry3;
    /// use endoctl::host::ptm_design::Placement;
    /// let p = Placement::new(Isometry3::identity(), Isometry3::identity());
    /// assert_eq!(p.anchor_pose(&Default::default(), 0.0, 0.0), Isometry3::identity());
    /// ```
    pub fn new(tip_in_base: Isometry3<f64>, canal_in_anchor: Isometry3<f64>) -> Self {
        Self {
            tip_in_base,
            canal_in_anchor,
        }
    }

    /// The rotation ᴾR_T of a tilted file: R_y(pitch) R_x(roll), rad.
    pub fn tilt(roll_rad: f64, pitch_rad: f64) -> UnitQuaternion<f64> {
        UnitQuaternion::from_euler_angles(roll_rad, pitch_rad, 0.0)
    }

    /// ᴮT_A for the file tip at `tip_in_canal` (mm in {P}) with the given roll and pitch (rad):
    /// ᴮT_T · (ᴾT_T)⁻¹ · (ᴬT_P)⁻¹.
    pub fn anchor_pose(
        &self,
        tip_in_canal: &Vector3<f64>,
        roll_rad: f64,
        pitch_rad: f64,
    ) -> Isometry3<f64> {
        let p_t = Isometry3::from_parts(
            Translation3::from(*tip_in_canal),
            Self::tilt(roll_rad, pitch_rad),
        );
        self.tip_in_base * p_t.inverse() * self.canal_in_anchor.inverse()
    }

    /// The file tip, mm in {B} (fixed: the file is on the robot).
    pub fn tip_in_base_mm(&self) -> Vector3<f64> {
        self.tip_in_base.translation.vector
    }

    /// For one tilt: the rotation ᴮR_A and the affine map t = c − M p from the tip position p
    /// (mm in {P}) to the translation of ᴮT_A (the search's inner loop runs on it).
    pub(crate) fn affine(&self, tilt: &UnitQuaternion<f64>) -> OrientationBlock {
        let r_bt = self.tip_in_base.rotation.to_rotation_matrix().into_inner();
        let r_o = tilt.to_rotation_matrix().into_inner();
        let r_ap = self
            .canal_in_anchor
            .rotation
            .to_rotation_matrix()
            .into_inner();
        let m = r_bt * r_o.transpose();
        let q = r_ap.transpose() * self.canal_in_anchor.translation.vector;
        let c = self.tip_in_base.translation.vector - m * q;
        OrientationBlock {
            rotation: m * r_ap.transpose(),
            m,
            c,
        }
    }
}

impl Default for Placement {
    fn default() -> Self {
        Self::table_i()
    }
}

/// One tilt of the pose set: ᴮR_A and the map t = c − M p.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct OrientationBlock {
    pub(crate) rotation: Matrix3<f64>,
    pub(crate) m: Matrix3<f64>,
    pub(crate) c: Vector3<f64>,
}

impl OrientationBlock {
    pub(crate) fn translation(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.c - self.m * p
    }
}

/// The sampled required workspace: tip positions in a cylinder about the canal axis and tilts
/// within a cone.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub struct PoseSetSpec {
    /// Cylinder radius, mm (> 0). S1: 6.5 mm (13 mm diameter).
    pub radius_mm: f64,
    /// Shallowest tip depth, mm along +z of {P}. S1: 0 (the entrance).
    pub depth_min_mm: f64,
    /// Deepest tip depth, mm (≥ depth_min). S1: 28 mm.
    pub depth_max_mm: f64,
    /// Largest tilt, deg (≥ 0): (roll, pitch) on the grid with roll² + pitch² ≤ tilt². S1: 10°.
    pub tilt_max_deg: f64,
    /// Position grid step, mm (> 0). Paper: 1 mm.
    pub position_step_mm: f64,
    /// Roll/pitch grid step, deg (> 0). Paper: 1°.
    pub angle_step_deg: f64,
}

impl PoseSetSpec {
    /// The paper's resolution: 1 mm and 1° over the S1 cylinder (13 × 28 mm, tilt ≤ 10°):
    /// 29 depths × 137 lateral points × 317 tilts = 1,259,441 poses (the paper: "1.2 million").
    ///
    /// ```
    /// use endoctl::host::ptm_design::PoseSetSpec;
    /// let s = PoseSetSpec::paper();
    /// assert_eq!(s.position_count(), 29 * 137);
    /// assert_eq!(s.tilt_count(), 317);
    /// ```
    pub fn paper() -> Self {
        Self::s1(1.0, 1.0)
    }

    /// The S1 cylinder at the given resolution (mm, deg).
    ///
    /// ```
    /// use endoctl::host::ptm_design::PoseSetSpec;
    /// assert_eq!(PoseSetSpec::s1(4.0, 5.0).tilt_count(), 13);
    /// ```
    pub fn s1(position_step_mm: f64, angle_step_deg: f64) -> Self {
        Self {
            radius_mm: 6.5,
            depth_min_mm: 0.0,
            depth_max_mm: 28.0,
            tilt_max_deg: 10.0,
            position_step_mm,
            angle_step_deg,
        }
    }

    /// Checks the fields.
    pub fn validate(&self) -> Result<(), DesignError> {
        positive(self.radius_mm, "PoseSetSpec::radius_mm")?;
        positive(self.position_step_mm, "PoseSetSpec::position_step_mm")?;
        positive(self.angle_step_deg, "PoseSetSpec::angle_step_deg")?;
        non_negative(self.tilt_max_deg, "PoseSetSpec::tilt_max_deg")?;
        if !(self.depth_min_mm.is_finite() && self.depth_max_mm >= self.depth_min_mm) {
            return Err(DesignError::InvalidParameter {
                field: "PoseSetSpec::depth_max_mm",
            });
        }
        Ok(())
    }

    /// The middle of the cylinder (mm in {P}): the registered pose of the design tools.
    pub fn centre(&self) -> Vector3<f64> {
        Vector3::new(0.0, 0.0, 0.5 * (self.depth_min_mm + self.depth_max_mm))
    }

    /// Tip positions, mm in {P}, in a serpentine order (consecutive points one step apart
    /// within a depth layer, which keeps the search's distance bounds tight).
    pub fn positions(&self) -> Vec<Vector3<f64>> {
        let h = self.position_step_mm;
        let nd = ((self.depth_max_mm - self.depth_min_mm) / h + 1e-9).floor() as i64;
        let nl = (self.radius_mm / h + 1e-9).floor() as i64;
        let r2 = self.radius_mm * self.radius_mm * (1.0 + 1e-12);
        let mut out = Vec::new();
        let mut row = 0i64;
        for d in 0..=nd {
            let z = self.depth_min_mm + d as f64 * h;
            let ys: Vec<i64> = if d % 2 == 0 {
                (-nl..=nl).collect()
            } else {
                (-nl..=nl).rev().collect()
            };
            for iy in ys {
                let y = iy as f64 * h;
                let mut xs: Vec<f64> = (-nl..=nl)
                    .map(|ix| ix as f64 * h)
                    .filter(|x| x * x + y * y <= r2)
                    .collect();
                if xs.is_empty() {
                    continue;
                }
                if row % 2 == 1 {
                    xs.reverse();
                }
                row += 1;
                out.extend(xs.into_iter().map(|x| Vector3::new(x, y, z)));
            }
        }
        out
    }

    /// Tilts (roll, pitch), rad, on the angle grid within the cone.
    pub fn tilts(&self) -> Vec<(f64, f64)> {
        let h = self.angle_step_deg;
        let n = (self.tilt_max_deg / h + 1e-9).floor() as i64;
        let lim = self.tilt_max_deg * self.tilt_max_deg * (1.0 + 1e-12);
        let mut out = Vec::new();
        for i in -n..=n {
            for j in -n..=n {
                let (r, p) = (i as f64 * h, j as f64 * h);
                if r * r + p * p <= lim {
                    out.push((r.to_radians(), p.to_radians()));
                }
            }
        }
        out
    }

    /// Number of tip positions.
    pub fn position_count(&self) -> usize {
        self.positions().len()
    }

    /// Number of tilts.
    pub fn tilt_count(&self) -> usize {
        self.tilts().len()
    }
}

/// A pose set ready for evaluation: positions, tilts and their per-tilt maps.
#[derive(Clone, Debug, PartialEq)]
pub struct PoseSet {
    spec: PoseSetSpec,
    placement: Placement,
    positions: Vec<Vector3<f64>>,
    tilts: Vec<(f64, f64)>,
    pub(crate) blocks: Vec<OrientationBlock>,
    /// Indices (tilt, position) of the screening poses: the extremes of the set, checked first.
    pub(crate) screen: Vec<(usize, usize)>,
}

impl PoseSet {
    /// Samples `spec` through `placement`.
    ///
    /// ```
    /// use endoctl::host::ptm_design::{Placement, PoseSet, PoseSetSpec};
    /// let set = PoseSet::new(PoseSetSpec::s1(2.0, 5.0), Placement::table_i()).unwrap();
    /// assert_eq!(set.len(), set.positions().len() * set.tilts().len());
    /// ```
    pub fn new(spec: PoseSetSpec, placement: Placement) -> Result<Self, DesignError> {
        spec.validate()?;
        let positions = spec.positions();
        let tilts = spec.tilts();
        let blocks = tilts
            .iter()
            .map(|&(r, p)| placement.affine(&Placement::tilt(r, p)))
            .collect();
        let screen = screening(&positions, &tilts, &spec);
        Ok(Self {
            spec,
            placement,
            positions,
            tilts,
            blocks,
            screen,
        })
    }

    /// The specification.
    pub fn spec(&self) -> &PoseSetSpec {
        &self.spec
    }

    /// The placement.
    pub fn placement(&self) -> &Placement {
        &self.placement
    }

    /// Tip positions, mm in {P}.
    pub fn positions(&self) -> &[Vector3<f64>] {
        &self.positions
    }

    /// Tilts (roll, pitch), rad.
    pub fn tilts(&self) -> &[(f64, f64)] {
        &self.tilts
    }

    /// Number of poses (positions × tilts).
    pub fn len(&self) -> usize {
        self.positions.len() * self.tilts.len()
    }

    /// Whether the set is empty.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The registered pose ᴮT_A: tip at the middle of the cylinder, no tilt.
    pub fn registered_pose(&self) -> Isometry3<f64> {
        self.placement.anchor_pose(&self.spec.centre(), 0.0, 0.0)
    }

    /// Pose `(tilt, position)` as ᴮT_A, if both indices exist.
    pub fn pose(&self, tilt: usize, position: usize) -> Option<Isometry3<f64>> {
        let (r, p) = self.tilts.get(tilt)?;
        let x = self.positions.get(position)?;
        Some(self.placement.anchor_pose(x, *r, *p))
    }
}

/// The extremes of the set: positions on the cylinder's end rims and the deepest/shallowest
/// axis points, crossed with the tilts on the cone's rim and no tilt. Validity failures are most
/// likely there, so a failing candidate is usually rejected after a few hundred poses.
fn screening(
    positions: &[Vector3<f64>],
    tilts: &[(f64, f64)],
    spec: &PoseSetSpec,
) -> Vec<(usize, usize)> {
    let h = spec.position_step_mm;
    let rim = (spec.radius_mm - h).max(0.0);
    let ends = |p: &Vector3<f64>| {
        (p.z - spec.depth_min_mm).abs() < 0.5 * h || (spec.depth_max_mm - p.z).abs() < 0.5 * h
    };
    let pos: Vec<usize> = positions
        .iter()
        .enumerate()
        .filter(|(_, p)| ends(p) && (p.xy().norm() >= rim || p.xy().norm() < 1e-9))
        .map(|(i, _)| i)
        .collect();
    let tmax = spec.tilt_max_deg.to_radians();
    let tilt_rim = (tmax - spec.angle_step_deg.to_radians()).max(0.0);
    let til: Vec<usize> = tilts
        .iter()
        .enumerate()
        .filter(|(_, (r, p))| {
            let t = (r * r + p * p).sqrt();
            t < 1e-12
                || (t >= tilt_rim
                    && (r.abs() < 1e-12 || p.abs() < 1e-12 || (r.abs() - p.abs()).abs() < 1e-12))
        })
        .map(|(i, _)| i)
        .collect();
    let mut out = Vec::with_capacity(pos.len() * til.len());
    for &t in &til {
        for &p in &pos {
            out.push((t, p));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_set_has_1_26_million_poses() {
        let s = PoseSetSpec::paper();
        assert_eq!(s.position_count(), 3973);
        assert_eq!(s.tilt_count(), 317);
        assert_eq!(s.position_count() * s.tilt_count(), 1_259_441);
    }

    #[test]
    fn serpentine_positions_are_inside_and_mostly_adjacent() {
        let s = PoseSetSpec::s1(1.0, 1.0);
        let p = s.positions();
        assert!(
            p.iter()
                .all(|x| x.xy().norm() <= 6.5 + 1e-9 && x.z >= 0.0 && x.z <= 28.0)
        );
        let steps: Vec<f64> = p.windows(2).map(|w| (w[1] - w[0]).norm()).collect();
        let unit = steps.iter().filter(|d| (**d - 1.0).abs() < 1e-9).count();
        assert!(
            unit as f64 > 0.85 * steps.len() as f64,
            "{unit} of {}",
            steps.len()
        );
    }

    #[test]
    fn affine_map_equals_pose_composition() {
        let set = PoseSet::new(PoseSetSpec::s1(3.0, 4.0), Placement::table_i()).unwrap();
        for (ti, b) in set.blocks.iter().enumerate() {
            for (pi, x) in set.positions().iter().enumerate().step_by(7) {
                let pose = set.pose(ti, pi).unwrap();
                assert!((b.translation(x) - pose.translation.vector).norm() < 1e-12);
                let r = pose.rotation.to_rotation_matrix().into_inner();
                assert!((b.rotation - r).norm() < 1e-12);
            }
        }
        let reg = set.registered_pose();
        assert!((reg.translation.vector - Vector3::new(-10.0, 0.0, 0.0)).norm() < 1e-12);
        assert!(reg.rotation.angle() < 1e-12);
        // Deeper tip: the anchor comes toward the base (+x of {B}), mm for mm.
        let deep = set
            .placement()
            .anchor_pose(&Vector3::new(0.0, 0.0, 28.0), 0.0, 0.0);
        assert!((deep.translation.vector - Vector3::new(4.0, 0.0, 0.0)).norm() < 1e-12);
        // A tilt about the tip keeps the tip where it is, in {A} and in {B}.
        let tilted = set
            .placement()
            .anchor_pose(&Vector3::new(1.0, 2.0, 9.0), 0.1, -0.15);
        let tip_in_a = set.placement().canal_in_anchor * nalgebra::Point3::new(1.0, 2.0, 9.0);
        let tip_b = tilted * tip_in_a;
        assert!((tip_b.coords - set.placement().tip_in_base_mm()).norm() < 1e-12);
    }

    #[test]
    fn screening_poses_are_extremes() {
        let set = PoseSet::new(PoseSetSpec::s1(1.0, 1.0), Placement::table_i()).unwrap();
        assert!(
            !set.screen.is_empty() && set.screen.len() < 2000,
            "{}",
            set.screen.len()
        );
    }

    #[test]
    fn bad_specs_are_refused() {
        let mut s = PoseSetSpec::paper();
        s.position_step_mm = 0.0;
        assert!(PoseSet::new(s, Placement::table_i()).is_err());
        let mut s = PoseSetSpec::paper();
        s.depth_max_mm = -1.0;
        assert!(s.validate().is_err());
    }
}
