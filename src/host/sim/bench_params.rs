//! The constants of the Table V bench's plant, as data: the soft plant the simulation used first
//! and the constants identified from the paper's (a) rows ([`super::bench`] has the
//! identification, docs/table-v-bench.md the reasoning and the figures).

/// The bench's plant constants (module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BenchParams {
    /// Lateral wall stiffness k_l, N/mm per mm of canal.
    pub lateral_stiffness: f64,
    /// Lateral mount compliance c_m, mm/N.
    pub mount_compliance_mm_per_n: f64,
    /// Axial compliance of chuck and file c_ax, mm/N.
    pub axial_compliance_mm_per_n: f64,
    /// Runout of the spinning file at its tip, mm.
    pub runout_mm: f64,
    /// Cutting-torque coefficient μ_c.
    pub cutting_torque: f64,
    /// Rotation pivot of the patient simulator beyond the canal entrance, mm.
    pub pivot_mm: f64,
    /// Handpiece vibration σ per lateral axis, N ([`AlignmentConfig::vibration_n`](super::alignment::AlignmentConfig::vibration_n)).
    pub vibration_n: f64,
    /// Where the vibration acts below the origin of {F}, mm.
    pub vibration_lever_mm: f64,
    /// Spin of the file, rpm (assumed, not identified).
    pub spin_rpm: f64,
}

impl BenchParams {
    /// The constants the simulation used before the identification (the soft plant):
    /// [`ContactConfig::default`](super::canal::ContactConfig::default), pivot 30 mm, no spin.
    ///
    /// ```
    /// use endoctl::host::sim::bench::BenchParams;
    /// assert_eq!(BenchParams::soft().runout_mm, 0.0);
    /// ```
    pub fn soft() -> Self {
        let c = super::canal::ContactConfig::default();
        Self {
            lateral_stiffness: c.lateral_stiffness,
            mount_compliance_mm_per_n: c.mount_compliance_mm_per_n,
            axial_compliance_mm_per_n: c.axial_compliance_mm_per_n,
            runout_mm: c.runout_mm,
            cutting_torque: c.cutting_torque,
            pivot_mm: 30.0,
            vibration_n: 0.0,
            vibration_lever_mm: 0.0,
            spin_rpm: 0.0,
        }
    }

    /// The constants identified from Table V's (a) rows by `examples/table_v_identify.rs`
    /// (seed 1, 250 Nelder–Mead iterations, 465 evaluations; Σ ln(sim/paper)² over the 36 (a)
    /// cells 55.5 → 7.33), rounded as that example prints them. Three sit on a bound of the search
    /// (k_l at 0.5, c_m at 30 mm/N, the pivot at 0 mm: docs/table-v-bench.md says what that
    /// means); the runout is 3 µm, i.e. the fit does not want it.
    ///
    /// ```
    /// use endoctl::host::sim::bench::BenchParams;
    /// let b = BenchParams::identified();
    /// assert!(b.vibration_n > 0.4 && b.mount_compliance_mm_per_n > 10.0);
    /// ```
    pub fn identified() -> Self {
        Self {
            lateral_stiffness: 0.5,
            mount_compliance_mm_per_n: 30.0,
            axial_compliance_mm_per_n: 0.052,
            runout_mm: 0.003,
            cutting_torque: 6.986,
            pivot_mm: 0.0,
            vibration_n: 0.496,
            vibration_lever_mm: 7.0,
            spin_rpm: 150.0,
        }
    }
}
