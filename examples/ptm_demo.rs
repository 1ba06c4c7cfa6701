//! PTM demo: track a moving patient with the six string potentiometers at 100 Hz.
//!
//! The anchor wanders through the PTM's required workspace (a cylinder 28 mm long and 13 mm
//! across, roll/pitch ±10°) at up to 2.5 mm/s. Each string reading carries Gaussian noise
//! (default σ = 0.01 mm, the potentiometers' repeatability). At t = 30 s one string snags for
//! 0.5 s (its reading jumps by 3 mm), and at t = 60 s one reading is NaN: the tracker must refuse
//! those samples, keep its last good pose and recover.
//!
//! ```text
//! cargo run --release --example ptm_demo -- [--seconds 120] [--noise-mm 0.01] [--seed 7]
//! cargo run --release --example ptm_demo -- --help
//! ```
//!
//! Prints the registration, the refused samples (the first of each run, with the reason) and the
//! position error of the accepted ones against the simulated truth.

use std::error::Error;

use clap::Parser;
use endoctl::host::rng::Noise;
use endoctl::nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use endoctl::ptm::{Geometry, PtmError, Tracker, TrackerConfig};

/// Track a moving patient with the six string potentiometers at 100 Hz.
#[derive(Parser, Debug)]
#[command(long_about = None)]
struct Args {
    /// Simulated seconds.
    #[arg(long, default_value_t = 120.0)]
    seconds: f64,
    /// Gaussian noise σ of each string reading, mm.
    #[arg(long, default_value_t = 0.01)]
    noise_mm: f64,
    /// Seed of the motion and the noise.
    #[arg(long, default_value_t = 7)]
    seed: u64,
}

fn main() -> Result<(), Box<dyn Error>> {
    let Args {
        seconds,
        noise_mm: noise,
        seed,
    } = Args::parse();
    let mut rng = Noise::new(seed);

    let g = Geometry::<f64>::posterior();
    let nominal = g.nominal_pose();
    let mut tracker = Tracker::new(g, TrackerConfig::default(), nominal)?;
    let registered = tracker.register(&g.string_lengths(&nominal))?;
    println!(
        "registered: strings {:.2?} mm, condition {:.1}",
        g.string_lengths(&nominal),
        registered.condition
    );

    // Smooth segments between random waypoints (smoothstep profile, peak speed ≤ 2.5 mm/s).
    let waypoint = |rng: &mut Noise| loop {
        let (y, z) = (rng.uniform(-6.5, 6.5), rng.uniform(-6.5, 6.5));
        if y * y + z * z <= 42.25 {
            return (
                Vector3::new(rng.uniform(-14.0, 14.0), y, z),
                [rng.uniform(-10.0, 10.0), rng.uniform(-10.0, 10.0)],
            );
        }
    };
    let (mut from, mut to) = ((Vector3::zeros(), [0.0, 0.0]), waypoint(&mut rng));
    let (mut t0, mut dur) = (0.0, 1.0);

    let (mut n, mut refused, mut max_err, mut sum_err, mut iters) = (0u64, 0u64, 0.0f64, 0.0, 0u64);
    let mut first_errors: Vec<(f64, PtmError)> = Vec::new();
    let mut prev_ok = true;
    let steps = (seconds * 100.0).round() as u64;
    for k in 0..steps {
        let t = k as f64 * 0.01;
        while t >= t0 + dur {
            t0 += dur;
            from = to;
            to = waypoint(&mut rng);
            dur = ((to.0 - from.0).norm() / (rng.uniform(0.1, 1.0) * 2.5 / 1.5)).max(0.5);
        }
        let tau = ((t - t0) / dur).clamp(0.0, 1.0);
        let s = tau * tau * (3.0 - 2.0 * tau);
        let p = from.0 + (to.0 - from.0) * s;
        let [r0, p0] = from.1;
        let [r1, p1] = to.1;
        let (roll, pitch) = (
            (r0 + (r1 - r0) * s).to_radians(),
            (p0 + (p1 - p0) * s).to_radians(),
        );
        let truth = Isometry3::from_parts(
            Translation3::from(nominal.translation.vector + p),
            UnitQuaternion::from_euler_angles(roll, pitch, 0.0) * nominal.rotation,
        );
        let mut l = g.string_lengths(&truth).map(|x| x + noise * rng.normal());
        if (30.0..30.5).contains(&t)
            && let Some(x) = l.get_mut(2)
        {
            *x += 3.0; // snagged string
        }
        if (60.0..60.01).contains(&t)
            && let Some(x) = l.get_mut(4)
        {
            *x = f64::NAN; // a corrupted sample
        }
        n += 1;
        let result = tracker.update(&l);
        let ok = result.is_ok();
        match result {
            Ok(est) => {
                let e = (est.pose.translation.vector - truth.translation.vector).norm();
                max_err = max_err.max(e);
                sum_err += e;
                iters += u64::from(est.iterations);
            }
            Err(e) => {
                refused += 1;
                // Report the first refusal of each run of refused samples.
                if prev_ok {
                    first_errors.push((t, e));
                }
            }
        }
        prev_ok = ok;
    }
    let accepted = n - refused;
    println!("samples: {n} at 100 Hz ({seconds} s), string noise σ = {noise} mm");
    println!("refused: {refused} (injected: 50 snagged + 1 NaN)");
    for (t, e) in &first_errors {
        println!("  first refused at t = {t:6.2} s: {e}");
    }
    println!(
        "accepted: {accepted}, mean {:.2} Newton iterations, position error mean {:.4} mm, max {:.4} mm",
        iters as f64 / accepted.max(1) as f64,
        sum_err / accepted.max(1) as f64,
        max_err
    );
    Ok(())
}
