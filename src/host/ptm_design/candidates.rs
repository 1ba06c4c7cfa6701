//! Candidate anchor layouts of Eq. 4 (std only).
//!
//! Anchors on a circle of radius r in the y–z plane of {A}, a_i = (0, r sin θ_i, ±r cos θ_i) for
//! i = 1..3 and θ_{4,5,6} = −θ_{1,2,3} (the mirror image in y). A candidate is a set of three
//! distinct angles from a grid, θ₁ < θ₂ < θ₃: string s1 (the lowest base point of Table I) gets the
//! smallest angle, so the strings of one side never cross. Each unordered set is one candidate.
//!
//! The sign of the cosine: docs/system.md writes Eq. 4 with +r cos θ, while Table I's anchors (the
//! layout the paper's results were computed with) follow −r cos θ. [`CosineSign::TableI`] is the
//! default so that the paper's optimum θ = (1.15, 1.23, 2.67) rad reproduces Table I's posterior
//! anchor.
//!
//! # The paper's 4,060 candidates
//! 4,060 = C(30, 3): three distinct values out of 30. The paper says "1° resolution", but 30
//! values at 1° span only 29°, far less than the spread of its own optimum (66°–153°). endoctl's
//! paper-size set ([`CandidateSpec::paper`]) therefore uses 30 values at 6° across the half circle,
//! θ = 3°, 9°, …, 177°: the count of the paper, a resolution it does not state.

use std::vec::Vec;

use nalgebra::Vector3;

use super::{DesignError, positive};
use crate::ptm::STRINGS;

/// The sign of the z coordinate of Eq. 4's anchors (module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CosineSign {
    /// a_i = (0, r sin θ, −r cos θ): Table I's rows (the default).
    TableI,
    /// a_i = (0, r sin θ, +r cos θ): Eq. 4 as printed in docs/system.md.
    Eq4,
}

/// The candidate grid: radius, angle range and resolution.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub struct CandidateSpec {
    /// Anchor circle radius r, mm (> 0). Paper: 19 mm.
    pub radius_mm: f64,
    /// Smallest angle of the grid, rad (in (0, π)).
    pub theta_min_rad: f64,
    /// Largest angle of the grid, rad (in [theta_min, π)); included when on the grid.
    pub theta_max_rad: f64,
    /// Grid resolution, rad (> 0).
    pub step_rad: f64,
    /// The sign of Eq. 4's cosine term.
    pub sign: CosineSign,
}

impl CandidateSpec {
    /// The paper-size set: r = 19 mm, θ = 3°, 9°, …, 177° (30 values), 4,060 candidates.
    ///
    /// ```
    /// use endoctl::host::ptm_design::CandidateSpec;
    /// let spec = CandidateSpec::paper();
    /// assert_eq!(spec.generate().unwrap().len(), 4060);
    /// ```
    pub fn paper() -> Self {
        Self {
            radius_mm: 19.0,
            theta_min_rad: 3f64.to_radians(),
            theta_max_rad: 177f64.to_radians(),
            step_rad: 6f64.to_radians(),
            sign: CosineSign::TableI,
        }
    }

    /// A grid of `values` angles evenly spread over [θ_min, θ_max] (at least 3 values).
    ///
    /// ```
    /// use endoctl::host::ptm_design::CandidateSpec;
    /// let spec = CandidateSpec::spread(19.0, 0.3, 2.8, 8).unwrap();
    /// assert_eq!(spec.thetas().len(), 8);
    /// assert_eq!(spec.generate().unwrap().len(), 56);
    /// ```
    pub fn spread(
        radius_mm: f64,
        theta_min_rad: f64,
        theta_max_rad: f64,
        values: usize,
    ) -> Result<Self, DesignError> {
        if values < 3 || !(theta_max_rad > theta_min_rad) {
            return Err(DesignError::InvalidParameter {
                field: "CandidateSpec::values",
            });
        }
        let spec = Self {
            radius_mm,
            theta_min_rad,
            theta_max_rad,
            step_rad: (theta_max_rad - theta_min_rad) / (values - 1) as f64,
            sign: CosineSign::TableI,
        };
        spec.validate()?;
        Ok(spec)
    }

    /// Checks the fields (module docs for the domains).
    pub fn validate(&self) -> Result<(), DesignError> {
        positive(self.radius_mm, "CandidateSpec::radius_mm")?;
        positive(self.step_rad, "CandidateSpec::step_rad")?;
        let pi = core::f64::consts::PI;
        if !(self.theta_min_rad > 0.0 && self.theta_min_rad < pi) {
            return Err(DesignError::InvalidParameter {
                field: "CandidateSpec::theta_min_rad",
            });
        }
        if !(self.theta_max_rad >= self.theta_min_rad && self.theta_max_rad < pi) {
            return Err(DesignError::InvalidParameter {
                field: "CandidateSpec::theta_max_rad",
            });
        }
        Ok(())
    }

    /// The grid angles, rad, increasing.
    pub fn thetas(&self) -> Vec<f64> {
        let n = ((self.theta_max_rad - self.theta_min_rad) / self.step_rad + 1e-9).floor() as usize;
        (0..=n)
            .map(|k| self.theta_min_rad + k as f64 * self.step_rad)
            .collect()
    }

    /// All candidates θ₁ < θ₂ < θ₃ from the grid, in lexicographic order of the angles.
    pub fn generate(&self) -> Result<Vec<Candidate>, DesignError> {
        self.validate()?;
        let th = self.thetas();
        let mut out = Vec::new();
        for (i, &a) in th.iter().enumerate() {
            for (j, &b) in th.iter().enumerate().skip(i + 1) {
                for &c in th.iter().skip(j + 1) {
                    out.push(Candidate::new(self.radius_mm, [a, b, c], self.sign));
                }
            }
        }
        Ok(out)
    }
}

/// One anchor layout of Eq. 4.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Candidate {
    /// θ₁, θ₂, θ₃, rad (θ_{4..6} = −θ_{1..3}).
    pub theta_rad: [f64; 3],
    /// Anchor circle radius, mm.
    pub radius_mm: f64,
    /// The six anchor points a_i, mm in {A}.
    pub anchors: [Vector3<f64>; STRINGS],
}

impl Candidate {
    /// The layout of Eq. 4 for radius r (mm) and θ₁..₃ (rad).
    ///
    /// ```
    /// use endoctl::host::ptm_design::{Candidate, CosineSign};
    /// let c = Candidate::new(19.0, [1.15, 1.23, 2.67], CosineSign::TableI);
    /// assert!((c.anchors[2].z - 16.93).abs() < 0.01); // Table I, posterior a_3
    /// assert!((c.anchors[5].y + 8.63).abs() < 0.01); // a_6 = mirror of a_3 (Table I: −8.62)
    /// ```
    pub fn new(radius_mm: f64, theta_rad: [f64; 3], sign: CosineSign) -> Self {
        let s = match sign {
            CosineSign::TableI => -1.0,
            CosineSign::Eq4 => 1.0,
        };
        let [t1, t2, t3] = theta_rad;
        let a = |t: f64| Vector3::new(0.0, radius_mm * t.sin(), s * radius_mm * t.cos());
        Self {
            theta_rad,
            radius_mm,
            anchors: [a(t1), a(t2), a(t3), a(-t1), a(-t2), a(-t3)],
        }
    }

    /// A candidate from arbitrary anchor points (e.g. Table I as printed); θ is recovered from
    /// a_1..a_3 with the Table I sign and the radius is the RMS anchor radius.
    ///
    /// ```
    /// use endoctl::ptm::Geometry;
    /// use endoctl::host::ptm_design::Candidate;
    /// let c = Candidate::from_anchors(*Geometry::<f64>::posterior().anchors());
    /// assert!((c.theta_rad[2] - 2.67).abs() < 0.01 && (c.radius_mm - 19.0).abs() < 0.01);
    /// ```
    pub fn from_anchors(anchors: [Vector3<f64>; STRINGS]) -> Self {
        let theta = |a: &Vector3<f64>| a.y.atan2(-a.z);
        let r2 = anchors.iter().map(|a| a.norm_squared()).sum::<f64>() / STRINGS as f64;
        let [a1, a2, a3, ..] = &anchors;
        Self {
            theta_rad: [theta(a1), theta(a2), theta(a3)],
            radius_mm: r2.sqrt(),
            anchors,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_grid_has_4060_sorted_candidates() {
        let spec = CandidateSpec::paper();
        assert_eq!(spec.thetas().len(), 30);
        let c = spec.generate().unwrap();
        assert_eq!(c.len(), 4060);
        assert!(
            c.iter()
                .all(|c| c.theta_rad[0] < c.theta_rad[1] && c.theta_rad[1] < c.theta_rad[2])
        );
        assert!((c[0].theta_rad[0] - 3f64.to_radians()).abs() < 1e-12);
        assert!((c[4059].theta_rad[2] - 177f64.to_radians()).abs() < 1e-9);
    }

    #[test]
    fn eq4_sign_mirrors_z_and_table_i_is_reproduced() {
        let t = Candidate::new(19.0, [1.15, 1.23, 2.67], CosineSign::TableI);
        let e = Candidate::new(19.0, [1.15, 1.23, 2.67], CosineSign::Eq4);
        let g = crate::ptm::Geometry::<f64>::posterior();
        for ((a, b), p) in t.anchors.iter().zip(&e.anchors).zip(g.anchors()) {
            assert!((a.z + b.z).abs() < 1e-12 && (a.y - b.y).abs() < 1e-12);
            assert!((a - p).norm() < 0.1, "{a:?} vs {p:?}");
            assert!((a.norm() - 19.0).abs() < 1e-12);
        }
        let back = Candidate::from_anchors(t.anchors);
        for (x, y) in back.theta_rad.iter().zip(&t.theta_rad) {
            assert!((x - y).abs() < 1e-12);
        }
    }

    #[test]
    fn bad_specs_are_refused() {
        let mut s = CandidateSpec::paper();
        s.step_rad = 0.0;
        assert!(s.generate().is_err());
        let mut s = CandidateSpec::paper();
        s.theta_max_rad = 4.0;
        assert!(s.validate().is_err());
        assert!(CandidateSpec::spread(19.0, 0.1, 0.1, 5).is_err());
        assert!(CandidateSpec::spread(f64::NAN, 0.1, 1.0, 5).is_err());
    }
}
