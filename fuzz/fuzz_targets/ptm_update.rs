//! Arbitrary string lengths and initial guesses never panic the PTM tracker, and an `Ok` estimate
//! is a finite pose whose inverse kinematics matches the input within the tolerance.
#![no_main]

use endoctl::Real;
use endoctl::nalgebra::{self, Isometry3, Translation3, UnitQuaternion, Vector3};
use endoctl::ptm::{Geometry, Tracker, TrackerConfig};
use libfuzzer_sys::fuzz_target;

/// Reads f64 values either raw (any bit pattern: NaN, inf, subnormal, huge) or as small offsets
/// (i16 / 256 mm) around a plausible value, so both garbage and near-valid inputs are explored.
struct Reader<'a> {
    data: &'a [u8],
    raw: bool,
}

impl Reader<'_> {
    fn value(&mut self, around: f64, scale: f64) -> f64 {
        if self.raw {
            let (head, rest) = self.data.split_at(self.data.len().min(8));
            self.data = rest;
            let mut b = [0u8; 8];
            b[..head.len()].copy_from_slice(head);
            f64::from_le_bytes(b)
        } else {
            let (head, rest) = self.data.split_at(self.data.len().min(2));
            self.data = rest;
            let mut b = [0u8; 2];
            b[..head.len()].copy_from_slice(head);
            around + f64::from(i16::from_le_bytes(b)) / 256.0 * scale
        }
    }
}

fn check<T: Real>(lengths: [f64; 6], guess: Isometry3<f64>, second: Option<[f64; 6]>) {
    let g64 = Geometry::<f64>::posterior();
    let g = Geometry::<T>::new(
        g64.anchors().map(|a| a.cast()),
        g64.bases().map(|b| b.cast()),
    )
    .expect("preset is valid");
    let cfg = TrackerConfig::<T>::default();
    let guess_t: Isometry3<T> = nalgebra::convert(guess);
    let finite = guess_t
        .translation
        .vector
        .iter()
        .chain(guess_t.rotation.coords.iter())
        .all(|x| x.is_finite());
    // The constructor refuses exactly the guesses that are not finite in T (F14).
    let tracker = Tracker::new(g, cfg, guess_t);
    assert_eq!(tracker.is_ok(), finite, "{:?}", tracker.err());
    let Ok(mut tracker) = tracker else { return };
    let inputs = [Some(lengths), second];
    for l in inputs.iter().flatten() {
        let l: [T; 6] = l.map(nalgebra::convert);
        if let Ok(est) = tracker.update(&l) {
            let p = est.pose;
            assert!(p.translation.vector.iter().all(|x| x.is_finite()));
            assert!(p.rotation.coords.iter().all(|x| x.is_finite()));
            assert!(est.residual <= cfg.tolerance);
            let ik = g.string_lengths(&p);
            let mut sq = T::zero();
            for (a, b) in ik.iter().zip(&l) {
                sq += (*a - *b) * (*a - *b);
            }
            // The solver evaluates the residual in another form and order (square-root-free,
            // coordinate-wise); the two evaluations differ by rounding, a few ulps of each length
            // (≈ 1e-5 mm in f32, 1e-14 mm in f64) and by a relative 1e-6 for the form: allow both.
            let lmax = l.iter().fold(T::zero(), |m, x| if *x > m { *x } else { m });
            let rounding = T::default_epsilon() * lmax * nalgebra::convert(16.0 * 2.45);
            let tol = cfg.tolerance * nalgebra::convert(1.01) + rounding;
            assert!(sq.sqrt() <= tol, "IK mismatch {:?} > {:?}", sq.sqrt(), tol);
        }
    }
}

fuzz_target!(|data: &[u8]| {
    let Some((&mode, rest)) = data.split_first() else {
        return;
    };
    let mut r = Reader {
        data: rest,
        raw: mode & 1 == 1,
    };
    let nominal = [47.8, 61.1, 55.7, 48.0, 61.3, 55.5];
    let lengths = nominal.map(|l| r.value(l, 2.0));
    let t = Vector3::new(r.value(-10.0, 4.0), r.value(0.0, 4.0), r.value(0.0, 4.0));
    let w = Vector3::new(r.value(0.0, 0.05), r.value(0.0, 0.05), r.value(0.0, 0.05));
    let guess = Isometry3::from_parts(Translation3::from(t), UnitQuaternion::from_scaled_axis(w));
    if !(guess
        .translation
        .vector
        .iter()
        .chain(guess.rotation.coords.iter()))
    .all(|x| x.is_finite())
    {
        // A non-finite guess must be refused, not solved from: the constructor refuses it.
        let tr = Tracker::new(
            Geometry::<f64>::posterior(),
            TrackerConfig::default(),
            guess,
        );
        assert!(tr.is_err());
        return;
    }
    let second = (mode & 2 == 2).then(|| nominal.map(|l| r.value(l, 0.5)));
    check::<f64>(lengths, guess, second);
    check::<f32>(lengths, guess, second);
});
