//! Where the tick's budget goes: the instruction cost, on this target, of the pieces the tick is
//! made of (libm's f32 sine, cosine and square root, the arm kinematics, a 6×6 LU solve, the
//! PTM string lengths and a warm-started PTM update), and of the core's f32 sine/cosine
//! (`endoctl::fastmath::sin_cos_f32`, which the arm's chain uses in f32), whose error against
//! f64 is measured here too, beside libm's.

use core::hint::black_box;

use cortex_m_semihosting::hprintln;
use endoctl::fastmath::sin_cos_f32 as sin_cos;
use endoctl::meca500::{flange_pose, flange_pose_and_jacobian, jacobian};
use endoctl::nalgebra::{ComplexField, Matrix6, RealField, Vector6};
use endoctl::ptm::{Geometry, Tracker, TrackerConfig};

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
    let Ok(mut tracker) = Tracker::new(g, TrackerConfig::default(), nominal) else {
        return;
    };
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
