//! The canal the page draws (`GET /geometry`): its centreline and diameter along the depth.

use endoctl::host::rng::Noise;
use endoctl::host::sim::canal::{Canal, CanalSpec, ContactConfig};

/// One point of the canal, from the orifice (0) down.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct CanalSample {
    /// Depth along the insertion axis, mm.
    pub s_mm: f64,
    /// Centreline offset in the curve's plane, mm.
    pub x_mm: f64,
    /// Canal diameter, mm.
    pub diameter_mm: f64,
}

/// The canal and the working length, for the page's two projections and its depth bar.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct CanalGeometry {
    /// What the canal is: `training canal (simulated)` or `straight (nominal)`.
    pub kind: String,
    /// The working length, mm (the depth bar's end).
    pub working_length_mm: f64,
    /// The canal's length, mm.
    pub length_mm: f64,
    /// The canal every 0.25 mm.
    pub samples: Vec<CanalSample>,
}

/// Spacing of [`CanalGeometry::samples`], mm.
pub const STEP_MM: f64 = 0.25;

fn sampled(length_mm: f64, at: impl Fn(f64) -> (f64, f64)) -> Vec<CanalSample> {
    let n = (length_mm / STEP_MM).ceil().max(1.0) as usize;
    (0..=n)
        .map(|k| {
            let s_mm = (k as f64 * STEP_MM).min(length_mm);
            let (x_mm, diameter_mm) = at(s_mm);
            CanalSample {
                s_mm,
                x_mm,
                diameter_mm,
            }
        })
        .collect()
}

impl CanalGeometry {
    /// The twin's canal, [`CanalSpec::training`]: the funnel, the taper and the curve.
    ///
    /// ```
    /// let g = endoctl_host::monitor::CanalGeometry::training(9.8);
    /// let (first, last) = (g.samples.first().unwrap(), g.samples.last().unwrap());
    /// assert_eq!((first.s_mm, last.s_mm), (0.0, 10.3));
    /// assert!(last.x_mm > 0.5 && first.x_mm == 0.0); // it curves
    /// assert!(first.diameter_mm > last.diameter_mm); // it tapers
    /// ```
    pub fn training(working_length_mm: f64) -> Self {
        let spec = CanalSpec::training();
        let canal = Canal::new(spec, ContactConfig::default(), &mut Noise::new(1));
        let proper = |s: f64| spec.apical_diameter_mm + spec.taper * (spec.length_mm - s);
        let diameter = |s: f64| {
            if s < spec.funnel_depth_mm && spec.funnel_depth_mm > 0.0 {
                let f = s / spec.funnel_depth_mm;
                spec.orifice_diameter_mm
                    + f * (proper(spec.funnel_depth_mm) - spec.orifice_diameter_mm)
            } else {
                proper(s)
            }
        };
        Self {
            kind: "training canal (simulated)".into(),
            working_length_mm,
            length_mm: spec.length_mm,
            samples: sampled(spec.length_mm, |s| (canal.centerline_x_mm(s), diameter(s))),
        }
    }

    /// A real station's canal, unknown to the host: straight to the working length, drawn with
    /// an ISO 15/.02 taper.
    ///
    /// ```
    /// let g = endoctl_host::monitor::CanalGeometry::straight(21.0);
    /// assert!(g.samples.iter().all(|s| s.x_mm == 0.0));
    /// assert_eq!(g.length_mm, 21.0);
    /// ```
    pub fn straight(working_length_mm: f64) -> Self {
        let l = if working_length_mm > 0.0 {
            working_length_mm
        } else {
            20.0
        };
        Self {
            kind: "straight (nominal)".into(),
            working_length_mm,
            length_mm: l,
            samples: sampled(l, |s| (0.0, 0.15 + 0.02 * (l - s))),
        }
    }
}
