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
    /// Phases of the patient simulator's roll, pitch and yaw sinusoids relative to the circle,
    /// degrees ([`Motion::table_v_bench`](super::patient::Motion::table_v_bench)).
    pub rotation_phase_deg: [f64; 3],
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
            rotation_phase_deg: [0.0, 120.0, 240.0],
            vibration_n: 0.0,
            vibration_lever_mm: 0.0,
            spin_rpm: 0.0,
        }
    }

    /// The constants identified from Table V's (a) rows by `examples/table_v_identify.rs`
    /// (seed 1; three stages, 2,122 evaluations; Σ ln(sim/paper)² over the 36 (a) cells
    /// 55.5 → 1.97), rounded as that example prints them. None sits on a bound of the search;
    /// docs/table-v-bench.md says what they mean and what they do not.
    ///
    /// ```
    /// use endoctl::host::sim::bench::BenchParams;
    /// let b = BenchParams::identified();
    /// assert!(b.vibration_n > 0.3 && b.mount_compliance_mm_per_n > 10.0);
    /// assert_eq!(b.rotation_phase_deg, [217.03, 127.38, 250.18]);
    /// ```
    pub fn identified() -> Self {
        Self {
            lateral_stiffness: 0.0797,
            mount_compliance_mm_per_n: 58.999,
            axial_compliance_mm_per_n: 0.0256,
            runout_mm: 0.3642,
            cutting_torque: 7.1274,
            pivot_mm: -12.438,
            rotation_phase_deg: [217.03, 127.38, 250.18],
            vibration_n: 0.3704,
            vibration_lever_mm: 8.575,
            spin_rpm: 150.0,
        }
    }
}
