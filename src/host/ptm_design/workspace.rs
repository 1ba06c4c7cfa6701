//! Workspace and dexterity (Fig. 7a; std only).
//!
//! A cube of tip positions (mm in the canal frame {P}), centred on the middle of the required
//! cylinder, is sampled on a grid. A point belongs to the PTM workspace when, for every tilt of
//! the dexterity grid (roll and pitch each over [−d, d] in `dexterity_steps` values, a box, not
//! a cone), no string leaves its stroke: |l_i − l₀_i| ≤ half stroke, with l₀ the lengths at the
//! registered pose (tip at the middle of the cylinder, no tilt). The required cylinder is inside
//! when every grid point of the cylinder is a workspace point.

use std::vec::Vec;

use nalgebra::Vector3;
use rayon::prelude::*;

use super::{DesignError, DesignModel, Handpiece, Placement, PoseSetSpec, positive};
use crate::ptm::Geometry;

/// Workspace parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub struct WorkspaceSpec {
    /// Edge of the cube, mm. Paper: 40 mm.
    pub cube_mm: f64,
    /// Grid step, mm. Paper: 0.5 mm.
    pub step_mm: f64,
    /// Dexterity half-range of roll and pitch, deg. Paper: 5°.
    pub dexterity_deg: f64,
    /// Values of roll (and of pitch) tested over [−d, d] (≥ 1; 1 tests no tilt only).
    pub dexterity_steps: usize,
    /// Half stroke, mm. Paper: 19 mm.
    pub half_stroke_mm: f64,
    /// The required cylinder (only radius and depths are used).
    pub cylinder: PoseSetSpec,
    /// Worker threads (0: rayon's default).
    pub threads: usize,
}

impl WorkspaceSpec {
    /// The paper's analysis: 40 mm cube, 0.5 mm grid (81³ = 531,441 points), ±5° in 5 steps
    /// (−5, −2.5, 0, 2.5, 5°: 25 tilts per point), 19 mm half stroke, the S1 cylinder.
    ///
    /// ```
    /// let s = endoctl::host::ptm_design::WorkspaceSpec::paper();
    /// assert_eq!(s.points_per_axis(), 81);
    /// ```
    pub fn paper() -> Self {
        Self {
            cube_mm: 40.0,
            step_mm: 0.5,
            dexterity_deg: 5.0,
            dexterity_steps: 5,
            half_stroke_mm: 19.0,
            cylinder: PoseSetSpec::paper(),
            threads: 0,
        }
    }

    /// Grid points along one edge of the cube.
    pub fn points_per_axis(&self) -> usize {
        (self.cube_mm / self.step_mm + 1e-9).floor() as usize + 1
    }

    /// Checks the fields.
    pub fn validate(&self) -> Result<(), DesignError> {
        positive(self.cube_mm, "WorkspaceSpec::cube_mm")?;
        positive(self.step_mm, "WorkspaceSpec::step_mm")?;
        positive(self.half_stroke_mm, "WorkspaceSpec::half_stroke_mm")?;
        super::non_negative(self.dexterity_deg, "WorkspaceSpec::dexterity_deg")?;
        if self.dexterity_steps == 0 {
            return Err(DesignError::InvalidParameter {
                field: "WorkspaceSpec::dexterity_steps",
            });
        }
        self.cylinder.validate()
    }
}

/// A finished workspace map.
#[derive(Clone, Debug, PartialEq)]
pub struct WorkspaceReport {
    /// Points per axis n; point (i, j, k) is at centre + (i, j, k)·step − cube/2 (x, y, z of
    /// {P}), stored at index (i·n + j)·n + k.
    pub n: usize,
    /// Grid step, mm.
    pub step_mm: f64,
    /// Centre of the cube, mm in {P}.
    pub centre_mm: Vector3<f64>,
    /// Whether each point is in the workspace.
    pub inside: Vec<bool>,
    /// Fraction of the cube in the workspace.
    pub fraction: f64,
    /// Grid points of the required cylinder.
    pub cylinder_points: usize,
    /// Of those, points outside the workspace.
    pub cylinder_points_outside: usize,
}

impl WorkspaceReport {
    /// Whether the required cylinder lies wholly inside the workspace.
    pub fn contains_cylinder(&self) -> bool {
        self.cylinder_points > 0 && self.cylinder_points_outside == 0
    }

    /// The point of grid index (i, j, k), mm in {P}.
    pub fn point(&self, i: usize, j: usize, k: usize) -> Vector3<f64> {
        let h = self.step_mm;
        let half = 0.5 * (self.n.saturating_sub(1)) as f64 * h;
        self.centre_mm
            + Vector3::new(
                i as f64 * h - half,
                j as f64 * h - half,
                k as f64 * h - half,
            )
    }

    /// Whether grid point (i, j, k) is in the workspace (false outside the grid).
    pub fn is_inside(&self, i: usize, j: usize, k: usize) -> bool {
        let n = self.n;
        i < n
            && j < n
            && k < n
            && self
                .inside
                .get((i * n + j) * n + k)
                .copied()
                .unwrap_or(false)
    }
}

/// Maps the workspace of `geometry` with the file placed by `placement`.
///
/// ```
/// use endoctl::ptm::Geometry;
/// use endoctl::host::ptm_design::{workspace, Placement, WorkspaceSpec};
/// let mut spec = WorkspaceSpec::paper();
/// spec.step_mm = 4.0;
/// let r = workspace(&Geometry::<f64>::posterior(), &Placement::table_i(), &spec).unwrap();
/// assert_eq!(r.inside.len(), 11 * 11 * 11);
/// ```
pub fn workspace(
    geometry: &Geometry<f64>,
    placement: &Placement,
    spec: &WorkspaceSpec,
) -> Result<WorkspaceReport, DesignError> {
    spec.validate()?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(spec.threads)
        .build()
        .map_err(|_| DesignError::InvalidParameter {
            field: "WorkspaceSpec::threads",
        })?;
    let centre = spec.cylinder.centre();
    let registered = placement.anchor_pose(&centre, 0.0, 0.0);
    // The handpiece does not matter here; the model only serves lengths.
    let model = DesignModel::new(geometry, &Handpiece::table_i_default(), &registered)?;
    let m = spec.dexterity_steps;
    let d = spec.dexterity_deg.to_radians();
    let value = |k: usize| {
        if m == 1 {
            0.0
        } else {
            -d + 2.0 * d * k as f64 / (m - 1) as f64
        }
    };
    let blocks: Vec<_> = (0..m)
        .flat_map(|a| (0..m).map(move |b| (a, b)))
        .map(|(a, b)| {
            let blk = placement.affine(&Placement::tilt(value(a), value(b)));
            (model.rotate(&blk.rotation), blk)
        })
        .collect();
    let n = spec.points_per_axis();
    let mut report = WorkspaceReport {
        n,
        step_mm: spec.step_mm,
        centre_mm: centre,
        inside: Vec::new(),
        fraction: 0.0,
        cylinder_points: 0,
        cylinder_points_outside: 0,
    };
    let limit = spec.half_stroke_mm;
    let inside: Vec<bool> = pool.install(|| {
        (0..n * n * n)
            .into_par_iter()
            .with_min_len(1024)
            .map(|idx| {
                let (i, j, k) = (idx / (n * n), (idx / n) % n, idx % n);
                let x = report.point(i, j, k);
                blocks.iter().all(|(ra, blk)| {
                    let (_, _, disp) = model.strings(ra, &blk.translation(&x));
                    disp <= limit
                })
            })
            .collect()
    });
    report.fraction = inside.iter().filter(|b| **b).count() as f64 / inside.len().max(1) as f64;
    report.inside = inside;
    let c = &spec.cylinder;
    let r2 = c.radius_mm * c.radius_mm * (1.0 + 1e-12);
    let tol = 1e-9;
    for i in 0..n {
        for j in 0..n {
            for k in 0..n {
                let x = report.point(i, j, k);
                if x.x * x.x + x.y * x.y <= r2
                    && x.z >= c.depth_min_mm - tol
                    && x.z <= c.depth_max_mm + tol
                {
                    report.cylinder_points += 1;
                    if !report.is_inside(i, j, k) {
                        report.cylinder_points_outside += 1;
                    }
                }
            }
        }
    }
    Ok(report)
}
