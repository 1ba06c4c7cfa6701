//! Gravity and bias compensation through the public API: random loads and random arm orientations
//! (property tests, both scalars) and a calibrate-then-measure-contact scenario.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing
)]

mod common;

use core::f64::consts::{FRAC_PI_2, PI};

use common::Rng;
use endoctl::Real;
use endoctl::ft::{
    DEFAULT_MIN_EXCITATION, GravityError, GravityIdentification, GravityModel, STANDARD_GRAVITY,
    Wrench,
};
use endoctl::nalgebra::{UnitQuaternion, Vector3};
use proptest::prelude::*;

/// Sensor resolution: one count, N and N·mm.
const RES_F: f64 = 0.01;
const RES_T: f64 = 0.125;

fn g_base() -> Vector3<f64> {
    Vector3::new(0.0, 0.0, -STANDARD_GRAVITY)
}

fn wide<T: Real>(x: T) -> f64 {
    x.to_subset_unchecked()
}

fn wide3<T: Real>(v: &Vector3<T>) -> Vector3<f64> {
    v.map(wide)
}

fn cast_w<T: Real>(w: &Wrench<f64>) -> Wrench<T> {
    Wrench::new(w.force.cast(), w.torque.cast())
}

/// Uniform noise in [−r, r) per component.
fn noise(rng: &mut Rng) -> Wrench<f64> {
    Wrench::new(
        Vector3::from_fn(|_, _| rng.range(-RES_F, RES_F)),
        Vector3::from_fn(|_, _| rng.range(-RES_T, RES_T)),
    )
}

fn add(a: &Wrench<f64>, b: &Wrench<f64>) -> Wrench<f64> {
    Wrench::new(a.force + b.force, a.torque + b.torque)
}

/// Worst-case error bounds for noise bounded by r per channel, given the excitation e and
/// |g_S| = g₀ (module docs of `endoctl::ft`): |δ(m g₀)| ≤ r_f √(3/(2e)),
/// |δ(g₀ m c)| ≤ r_τ √(3/e), |δf_b| ≤ √3 r_f + |δ(m g₀)|, |δτ_b| ≤ √3 r_τ + |δ(g₀ m c)|.
/// `round_f` (N) and `round_t` (N·mm) add the scalar's rounding.
struct Bounds {
    mass_kg: f64,
    com_mm: f64,
    force_bias_n: f64,
    torque_bias_nmm: f64,
    weight_n: f64,
    moment_nmm: f64,
}

fn bounds(truth: &GravityModel<f64>, e: f64, round_f: f64, round_t: f64) -> Bounds {
    let weight_n = RES_F * (3.0 / (2.0 * e)).sqrt() + round_f;
    let moment_nmm = RES_T * (3.0 / e).sqrt() + round_t;
    let mass_kg = weight_n / STANDARD_GRAVITY;
    let first_moment = moment_nmm / STANDARD_GRAVITY;
    let m = truth.mass_kg();
    Bounds {
        mass_kg,
        com_mm: (first_moment + truth.com_mm().norm() * mass_kg) / (m - mass_kg),
        force_bias_n: 3f64.sqrt() * RES_F + weight_n,
        torque_bias_nmm: 3f64.sqrt() * RES_T + moment_nmm,
        weight_n,
        moment_nmm,
    }
}

/// Identifies `truth` from readings at `orientations` (noise from `seed`), checks the estimate
/// against the bounds, then compensates a new noisy pose. Returns early (after checking the
/// refusal) when the random orientations are poorly excited.
fn recover<T: Real>(
    truth: &GravityModel<f64>,
    orientations: &[UnitQuaternion<f64>],
    probe: &UnitQuaternion<f64>,
    seed: u64,
) -> Result<(), TestCaseError> {
    let mut rng = Rng::new(seed);
    let mut id = GravityIdentification::<T>::new();
    // Largest force (N) and torque (N·mm) component read, for the rounding allowance below.
    let (mut scale_f, mut scale_t) = (0.0f64, 0.0f64);
    for r in orientations {
        let raw = add(
            &truth.predict(&r.inverse_transform_vector(&g_base())),
            &noise(&mut rng),
        );
        scale_f = scale_f.max(raw.force.amax());
        scale_t = scale_t.max(raw.torque.amax());
        id.add_pose_oriented(&r.cast(), &g_base().cast(), &cast_w(&raw))
            .unwrap();
    }
    prop_assert_eq!(id.poses() as usize, orientations.len());
    let e = wide(id.excitation());
    if e < DEFAULT_MIN_EXCITATION {
        prop_assert!(
            matches!(id.solve(), Err(GravityError::PoorlyExcited { .. })),
            "excitation {e}"
        );
        return Ok(());
    }
    // Rounding of the scalar: readings rounded to T (relative ε), amplified by the conditioning of
    // the normal equations, which grows like 1/e. Forces and torques are separate blocks.
    let eps = wide(T::default_epsilon());
    let (round_f, round_t) = (100.0 * eps * scale_f / e, 100.0 * eps * scale_t / e);
    let b = bounds(truth, e, round_f, round_t);
    let est = id.solve().unwrap();
    let dm = (wide(est.mass_kg()) - truth.mass_kg()).abs();
    let dc = (wide3(&est.com_mm()) - truth.com_mm()).norm();
    let dfb = (wide3(&est.force_bias_n()) - truth.force_bias_n()).norm();
    let dtb = (wide3(&est.torque_bias_nmm()) - truth.torque_bias_nmm()).norm();
    prop_assert!(
        dm <= b.mass_kg,
        "mass error {dm:e} > {:e} (e {e})",
        b.mass_kg
    );
    prop_assert!(dc <= b.com_mm, "com error {dc:e} > {:e} (e {e})", b.com_mm);
    prop_assert!(
        dfb <= b.force_bias_n,
        "f_b error {dfb:e} > {:e}",
        b.force_bias_n
    );
    prop_assert!(
        dtb <= b.torque_bias_nmm,
        "τ_b error {dtb:e} > {:e}",
        b.torque_bias_nmm
    );

    // A new pose: |f_ext| ≤ |n_f| + |δ(m g₀)| + |δf_b|, |τ_ext| ≤ |n_τ| + |δ(g₀ m c)| + |δτ_b|.
    let raw = add(
        &truth.predict(&probe.inverse_transform_vector(&g_base())),
        &noise(&mut rng),
    );
    let ext = est
        .compensate_oriented(&cast_w(&raw), &probe.cast(), &g_base().cast())
        .unwrap();
    let f_ext = wide(ext.force.norm());
    let t_ext = wide(ext.torque.norm());
    let f_lim = 3f64.sqrt() * RES_F + b.weight_n + b.force_bias_n + round_f;
    let t_lim = 3f64.sqrt() * RES_T + b.moment_nmm + b.torque_bias_nmm + round_t;
    prop_assert!(f_ext <= f_lim, "|f_ext| {f_ext:e} > {f_lim:e}");
    prop_assert!(t_ext <= t_lim, "|τ_ext| {t_ext:e} > {t_lim:e}");
    Ok(())
}

fn rpy() -> impl Strategy<Value = UnitQuaternion<f64>> {
    (-PI..PI, -FRAC_PI_2..FRAC_PI_2, -PI..PI)
        .prop_map(|(r, p, y)| UnitQuaternion::from_euler_angles(r, p, y))
}

fn load() -> impl Strategy<Value = GravityModel<f64>> {
    let v = |r: f64| (-r..r, -r..r, -r..r).prop_map(|(x, y, z)| Vector3::new(x, y, z));
    (0.05..2.0f64, v(50.0), v(10.0), v(500.0))
        .prop_map(|(m, c, fb, tb)| GravityModel::new(m, c, fb, tb).unwrap())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(500))]

    #[test]
    fn random_loads_recovered_f64(
        truth in load(),
        orientations in prop::collection::vec(rpy(), 6..=12),
        probe in rpy(),
        seed in any::<u64>(),
    ) {
        recover::<f64>(&truth, &orientations, &probe, seed)?;
    }

    #[test]
    fn random_loads_recovered_f32(
        truth in load(),
        orientations in prop::collection::vec(rpy(), 6..=12),
        probe in rpy(),
        seed in any::<u64>(),
    ) {
        recover::<f32>(&truth, &orientations, &probe, seed)?;
    }
}

/// Calibrate from eight tilted arm poses, then press the file against a tooth at a ninth pose:
/// the compensated wrench is the contact wrench, within the noise bounds.
fn contact_after_calibration<T: Real>() {
    let truth = GravityModel::new(
        0.25,
        Vector3::new(-0.9, -0.1, 7.1),
        Vector3::new(0.3128, -1.0857, 4.8458),
        Vector3::new(0.6, 173.2, -43.1),
    )
    .unwrap();
    let mut rng = Rng::new(0x5EED_0FF7);
    let mut id = GravityIdentification::<T>::new();
    let tilt = 60f64.to_radians();
    for k in 0..8 {
        let azimuth = f64::from(k) * PI / 4.0;
        let axis = Vector3::new(azimuth.cos(), azimuth.sin(), 0.0);
        let r = UnitQuaternion::from_scaled_axis(axis * tilt);
        let raw = add(
            &truth.predict(&r.inverse_transform_vector(&g_base())),
            &noise(&mut rng),
        );
        id.add_pose_oriented(&r.cast(), &g_base().cast(), &cast_w(&raw))
            .unwrap();
    }
    let e = wide(id.excitation());
    // A 60° cone: e = sin²(60°) / 2 = 0.375.
    assert!((e - 0.375).abs() < 1e-5, "excitation {e}");
    let est = id.solve().unwrap();

    let probe = UnitQuaternion::from_euler_angles(0.2, 0.9, -0.4);
    let contact = Wrench::new(Vector3::new(0.4, -0.2, -1.5), Vector3::new(3.0, -2.0, 8.0));
    let raw = add(
        &add(
            &truth.predict(&probe.inverse_transform_vector(&g_base())),
            &contact,
        ),
        &noise(&mut rng),
    );
    let ext = est
        .compensate_oriented(&cast_w(&raw), &probe.cast(), &g_base().cast())
        .unwrap();
    let b = bounds(&truth, e, 1e-5, 1e-4);
    let df = (wide3(&ext.force) - contact.force).norm();
    let dt = (wide3(&ext.torque) - contact.torque).norm();
    assert!(
        df <= 3f64.sqrt() * RES_F + b.weight_n + b.force_bias_n,
        "{df:e} N"
    );
    assert!(
        dt <= 3f64.sqrt() * RES_T + b.moment_nmm + b.torque_bias_nmm,
        "{dt:e} N·mm"
    );
}

#[test]
fn contact_after_calibration_f64() {
    contact_after_calibration::<f64>();
}

#[test]
fn contact_after_calibration_f32() {
    contact_after_calibration::<f32>();
}

#[test]
fn defaults_are_usable() {
    let id = GravityIdentification::<f64>::default();
    assert_eq!(id.poses(), 0);
    assert_eq!(id.config().min_excitation, DEFAULT_MIN_EXCITATION);
}
