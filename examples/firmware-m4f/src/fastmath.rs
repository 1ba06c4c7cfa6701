//! Where the tick's budget goes: the instruction cost, on this target, of the pieces the tick is
//! made of (libm's f32 sine, cosine and square root, the arm kinematics, a 6×6 LU solve, the
//! PTM string lengths and a warm-started PTM update), and of a candidate replacement for libm's
//! `sinf`/`cosf`: [`sin_cos`], f32-only with a Cody–Waite range reduction and Cephes-style
//! minimax polynomials, whose error against f64 is measured here too. It is not used by the
//! controller (the core calls `ComplexField::sin`, i.e. libm); the profile line reports what it
//! would save.

use core::f32::consts::FRAC_2_PI;
use core::hint::black_box;

use cortex_m_semihosting::hprintln;
use endoctl::meca500::{flange_pose, flange_pose_and_jacobian, jacobian};
use endoctl::nalgebra::{ComplexField, Matrix6, RealField, Vector6};
use endoctl::ptm::{Geometry, Tracker, TrackerConfig};

// π/2 split so that k × each part is exact for |k| < 2^8 (Cody–Waite).
const PIO2_1: f32 = 1.570_312_5;
const PIO2_2: f32 = 4.837_513e-4;
const PIO2_3: f32 = 7.549_79e-8;

/// sin x and cos x in f32 for |x| ≲ 400 (joint angles): x = k π/2 + r, |r| ≤ π/4, then odd and
/// even polynomials in r and the quadrant swap.
#[inline]
pub fn sin_cos(x: f32) -> (f32, f32) {
    let half = if x >= 0.0 { 0.5 } else { -0.5 };
    let k = (x * FRAC_2_PI + half) as i32;
    let kf = k as f32;
    let r = ((x - kf * PIO2_1) - kf * PIO2_2) - kf * PIO2_3;
    let z = r * r;
    let s = r + r * z * (-1.666_665_5e-1 + z * (8.332_161e-3 + z * -1.951_529_6e-4));
    let c = 1.0 - 0.5 * z + z * z * (4.166_664_6e-2 + z * (-1.388_731_6e-3 + z * 2.443_315_7e-5));
    match k & 3 {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

/// Prints one `endoctl-firmware-profile:` line; `time` runs a closure and returns the
/// instructions it took.
#[inline(never)]
pub fn profile(time: &dyn Fn(&mut dyn FnMut()) -> u64) {
    const N: u32 = 200;
    let per = |total: u64| total / u64::from(N);
    let q: [f32; 6] = [0.0, 0.3, -0.4, 0.2, 0.8, 0.1];

    let empty = per(time(&mut || {
        for i in 0..N {
            black_box(i);
        }
    }));
    let sinf = per(time(&mut || {
        for i in 0..N {
            black_box(ComplexField::sin(black_box(0.1 + i as f32 * 0.01)));
        }
    }))
    .saturating_sub(empty);
    let cosf = per(time(&mut || {
        for i in 0..N {
            black_box(ComplexField::cos(black_box(0.1 + i as f32 * 0.01)));
        }
    }))
    .saturating_sub(empty);
    let sqrtf = per(time(&mut || {
        for i in 0..N {
            black_box(ComplexField::sqrt(black_box(1.0 + i as f32)));
        }
    }))
    .saturating_sub(empty);
    let atan2f = per(time(&mut || {
        for i in 0..N {
            black_box(RealField::atan2(
                black_box(0.01 + i as f32 * 0.001),
                black_box(0.99f32),
            ));
        }
    }))
    .saturating_sub(empty);
    let fast = per(time(&mut || {
        for i in 0..N {
            black_box(sin_cos(black_box(0.1 + i as f32 * 0.01)));
        }
    }))
    .saturating_sub(empty);
    // The trigonometry of one pass along the arm's chain: sin_cos of the six joint angles.
    let sincos6 = per(time(&mut || {
        for _ in 0..N {
            for qi in black_box(&q) {
                black_box(ComplexField::sin_cos(*qi));
            }
        }
    }));
    let pose = per(time(&mut || {
        for _ in 0..N {
            black_box(flange_pose(black_box(&q)));
        }
    }));
    let pose_jac = per(time(&mut || {
        for _ in 0..N {
            black_box(flange_pose_and_jacobian(black_box(&q)));
        }
    }));
    let jac = per(time(&mut || {
        for _ in 0..N {
            black_box(jacobian(black_box(&q)));
        }
    }));
    let m = jacobian(&q);
    let b = Vector6::new(1.0f32, 2.0, 3.0, 4.0, 5.0, 6.0);
    let lu = per(time(&mut || {
        for _ in 0..N {
            let m: Matrix6<f32> = *black_box(&m);
            black_box(m.lu().solve(black_box(&b)));
        }
    }));
    let g = Geometry::<f32>::posterior();
    let nominal = g.nominal_pose();
    let lengths = per(time(&mut || {
        for _ in 0..N {
            black_box(g.string_lengths(black_box(&nominal)));
        }
    }));
    let l = g.string_lengths(&nominal);
    let mut tracker = Tracker::new(g, TrackerConfig::default(), nominal);
    let _ = tracker.register(&l);
    let update = per(time(&mut || {
        for _ in 0..N {
            let _ = black_box(tracker.update(black_box(&l)));
        }
    }));

    // Errors against f64 (libm's sin/cos in double precision) over [-2π, 2π].
    let (mut fast_err, mut libm_err) = (0.0f64, 0.0f64);
    let samples = 4_000;
    for i in 0..=samples {
        let x = -2.0 * core::f32::consts::TAU * 0.5
            + core::f32::consts::TAU * 2.0 * i as f32 / samples as f32;
        let xd = f64::from(x);
        let (s, c) = sin_cos(x);
        let (sd, cd) = (ComplexField::sin(xd), ComplexField::cos(xd));
        fast_err = fast_err
            .max((f64::from(s) - sd).abs())
            .max((f64::from(c) - cd).abs());
        let (ls, lc) = (ComplexField::sin(x), ComplexField::cos(x));
        libm_err = libm_err
            .max((f64::from(ls) - sd).abs())
            .max((f64::from(lc) - cd).abs());
    }
    hprintln!(
        "endoctl-firmware-profile: sinf={} cosf={} sqrtf={} atan2f={} fast_sin_cos={} libm_sin_cos_of_6_joints={} flange_pose={} flange_pose_and_jacobian={} jacobian={} lu6_solve={} string_lengths={} tracker_update_warm={} fast_sin_cos_max_err={} libm_sinf_cosf_max_err={}",
        sinf,
        cosf,
        sqrtf,
        atan2f,
        fast,
        sincos6,
        pose,
        pose_jac,
        jac,
        lu,
        lengths,
        update,
        crate::Sci(fast_err),
        crate::Sci(libm_err)
    );
}
