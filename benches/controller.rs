//! Cost of one full `Controller::step` (PTM update, F/T compensation, workflow, hybrid, Eq. 1)
//! during Cleaning & Shaping, in f64 and f32, with the paper's hybrid controller (c) and with
//! endoctl's variant (d) (c + the feed-forward estimator and its terms, docs/feedforward.md),
//! measured in the same run so that the ratio (d)/(c) is the estimator's cost.
//!
//! Run: `cargo bench --bench controller`. Groups `controller/step_f64`, `controller/step_f32`,
//! `controller/step_f64_d`, `controller/step_f32_d`.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing
)]

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use endoctl::control::Variant;
use endoctl::ft::{GravityModel, Wrench};
use endoctl::nalgebra::{self, Isometry3, Vector3};
use endoctl::ptm::Geometry;
use endoctl::workflow::{Event, State};
use endoctl::{Controller, ControllerConfig, Frames, Inputs, Instant, Real, Sample, WrenchSample};

fn lit<T: Real>(x: f64) -> T {
    nalgebra::convert(x)
}

struct Rig<T: Real> {
    c: Controller<T>,
    t: u64,
    /// A patient breathing ±0.01 mm along x of {B} (0.5 mm/s peak), one period per 64 ticks, so
    /// every PTM solve has new lengths.
    lengths: Vec<[T; 6]>,
    k: usize,
    q: [T; 6],
}

impl<T: Real> Rig<T> {
    fn new(variant: Variant) -> Self {
        let frames = Frames {
            base_in_flange: Isometry3::translation(T::zero(), lit(20.0), lit(10.0)),
            file_in_flange: Isometry3::translation(T::zero(), T::zero(), lit(60.0)),
            sensor_in_file: Isometry3::translation(T::zero(), T::zero(), lit(-30.0)),
        };
        // Bias only (the compensation costs the same with a mass; a massless model keeps the
        // scripted wrench independent of the arm's orientation).
        let g = GravityModel::new(
            T::zero(),
            Vector3::zeros(),
            Vector3::new(lit(0.02), T::zero(), lit(0.1)),
            Vector3::zeros(),
        )
        .unwrap();
        let geometry = Geometry::<T>::posterior();
        let mut config = ControllerConfig::new(lit(20.0), frames, geometry, g);
        // The bench's robot does not move (a consistent plant inside the timed loop would cost
        // more than the tick). The F11 check runs every tick at the same cost whatever its
        // tolerance; opening it keeps the scenario in Cleaning & Shaping instead of halting.
        config.following.tolerance_rad = lit(1.0e3);
        config.hybrid.variant = variant;
        Self {
            c: Controller::new(config).unwrap(),
            t: 0,
            lengths: (0..64)
                .map(|k| {
                    let x = 0.01 * (f64::from(k) * core::f64::consts::TAU / 64.0).sin();
                    let p = Isometry3::translation(lit(x), T::zero(), T::zero())
                        * geometry.nominal_pose();
                    geometry.string_lengths(&p)
                })
                .collect(),
            k: 0,
            q: [0.0, 0.3, -0.4, 0.2, 0.8, 0.1].map(lit),
        }
    }

    fn inputs(&self, fz: T, event: Option<Event>) -> Inputs<T> {
        let at = Instant::from_micros(self.t);
        Inputs {
            strings: Some(Sample {
                value: self.lengths[self.k % self.lengths.len()],
                at,
            }),
            wrench: Some(WrenchSample {
                // Raw reading: the gravity model's load is included, so compensation matters.
                raw: Wrench::new(
                    Vector3::new(lit(0.05), lit(-0.03), fz),
                    Vector3::new(T::zero(), T::zero(), lit(1.0)),
                ),
                at,
                saturated: false,
                fault: false,
            }),
            joints: Some(Sample { value: self.q, at }),
            robot_fault: false,
            event,
            estop: false,
        }
    }

    fn tick(&mut self, fz: T, event: Option<Event>) -> State {
        self.t += 2_000;
        self.k += 1;
        let i = self.inputs(fz, event);
        self.c.step(Instant::from_micros(self.t), &i).state
    }

    fn drive_to_cleaning(mut self) -> Self {
        self.tick(T::zero(), None);
        self.tick(T::zero(), Some(Event::PtmConnected));
        self.tick(T::zero(), Some(Event::Register));
        assert_eq!(self.tick(T::zero(), Some(Event::Start)), State::Insertion);
        for _ in 0..50 {
            if self.tick(lit(-0.4), None) == State::CleaningShaping {
                return self;
            }
        }
        panic!("no CleaningShaping");
    }
}

fn bench_step<T: Real>(c: &mut Criterion, name: &str, variant: Variant) {
    let mut rig = Rig::<T>::new(variant).drive_to_cleaning();
    // A push below the desired one: every tick runs the whole chain down to Eq. 1 (a zero twist
    // would skip the mapper).
    rig.t += 2_000;
    rig.k += 1;
    let i = rig.inputs(lit(-0.3), None);
    let tick = rig.c.step(Instant::from_micros(rig.t), &i);
    assert_eq!(tick.state, State::CleaningShaping);
    assert!(tick.faults.is_empty(), "{:?}", tick.faults);
    assert!(tick.joint_velocities_rad_s.iter().any(|x| *x != T::zero()));
    // The real check of the timed ticks, outside the timed closure (a `debug_assert!` inside it
    // is compiled out in the bench profile): the workflow's audit ring records every state
    // change with its time, so an unchanged last entry means that no timed tick left Cleaning &
    // Shaping, not even for one tick.
    let audit_before = rig.c.workflow().audit().last().copied();
    c.bench_function(name, |b| {
        b.iter(|| {
            rig.t += 2_000;
            rig.k += 1;
            let i = rig.inputs(lit(-0.3), None);
            let tick = rig
                .c
                .step(black_box(Instant::from_micros(rig.t)), black_box(&i));
            black_box(tick)
        })
    });
    assert_eq!(rig.c.workflow().audit().last().copied(), audit_before);
    assert_eq!(rig.c.state(), State::CleaningShaping);
    // And the chain still runs to Eq. 1 after the timed ticks: a moving, fault-free command.
    rig.t += 2_000;
    rig.k += 1;
    let i = rig.inputs(lit(-0.3), None);
    let tick = rig.c.step(Instant::from_micros(rig.t), &i);
    assert_eq!(tick.state, State::CleaningShaping);
    assert!(tick.faults.is_empty(), "{:?}", tick.faults);
    assert!(tick.joint_velocities_rad_s.iter().any(|x| *x != T::zero()));
}

fn benches(c: &mut Criterion) {
    bench_step::<f64>(c, "controller/step_f64", Variant::Hybrid);
    bench_step::<f32>(c, "controller/step_f32", Variant::Hybrid);
    bench_step::<f64>(c, "controller/step_f64_d", Variant::FeedForward);
    bench_step::<f32>(c, "controller/step_f32_d", Variant::FeedForward);
}

criterion_group!(controller, benches);
criterion_main!(controller);
