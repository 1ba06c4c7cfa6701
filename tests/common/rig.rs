//! The scripted controller rig shared by the controller tests: a kinematic robot, a patient
//! fixed in the robot base, strings and a synthetic wrench.
#![allow(
    dead_code,
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing
)]

use endoctl::control::Variant;
use endoctl::ft::{GravityModel, Wrench};
use endoctl::meca500::{JOINT_SPEED_LIMITS_RAD_S, flange_pose};
use endoctl::nalgebra::{Isometry3, Vector3};
use endoctl::ptm::Geometry;
use endoctl::workflow::{Event, State};
use endoctl::{Controller, ControllerConfig, Frames, Inputs, Instant, Sample, Tick, WrenchSample};

pub const Q0: [f64; 6] = [0.0, 0.3, -0.4, 0.2, 0.8, 0.1];
pub const TICK_US: u64 = 2_000;

pub fn frames() -> Frames<f64> {
    Frames {
        base_in_flange: Isometry3::translation(0.0, 20.0, 10.0),
        file_in_flange: Isometry3::translation(0.0, 0.0, 60.0),
        sensor_in_file: Isometry3::translation(0.0, 0.0, -30.0),
    }
}

pub fn config(working_length_mm: f64) -> ControllerConfig<f64> {
    let g = GravityModel::new(0.0, Vector3::zeros(), Vector3::zeros(), Vector3::zeros()).unwrap();
    ControllerConfig::new(working_length_mm, frames(), Geometry::posterior(), g)
}

/// A scripted rig: a kinematic robot starting at `Q0` that integrates every joint-velocity
/// command exactly (so it follows, F11), a patient at the nominal PTM pose (or moved along the
/// file axis) fixed in the robot base, the strings computed from both, and a synthetic wrench in
/// {S} (= {F} axes here, zero-mass gravity model).
pub struct Rig {
    pub c: Controller<f64>,
    pub t: u64,
    pub geometry: Geometry<f64>,
    /// Patient displacement along z of {F}, mm (negative: toward the file).
    pub patient_z: f64,
    /// Patient rotation about x of {F} (through the {F} origin), rad.
    pub patient_rx: f64,
    pub force: Vector3<f64>,
    pub torque_z: f64,
    pub q: [f64; 6],
}

impl Rig {
    /// The rig with the library's default variant, (d).
    pub fn new(working_length_mm: f64) -> Self {
        Self::with_variant(working_length_mm, Variant::FeedForward)
    }

    /// The rig with the controller running `variant`.
    pub fn with_variant(working_length_mm: f64, variant: Variant) -> Self {
        let mut config = config(working_length_mm);
        config.hybrid.variant = variant;
        Self {
            c: Controller::new(config).unwrap(),
            t: 0,
            geometry: Geometry::posterior(),
            patient_z: 0.0,
            patient_rx: 0.0,
            force: Vector3::zeros(),
            torque_z: 0.0,
            q: Q0,
        }
    }

    pub fn now(&self) -> Instant {
        Instant::from_micros(self.t)
    }

    pub fn lengths(&self) -> [f64; 6] {
        self.geometry.string_lengths(&self.true_pose())
    }

    /// The true ᴮT_A.
    pub fn true_pose(&self) -> Isometry3<f64> {
        let b_f = frames().file_in_base();
        let b = frames().base_in_flange;
        // The anchor in {G}: at the nominal pose seen from the robot at Q0, moved by the patient.
        let anchor = flange_pose(&Q0)
            * b
            * b_f
            * Isometry3::translation(0.0, 0.0, self.patient_z)
            * Isometry3::rotation(Vector3::x() * self.patient_rx)
            * b_f.inverse()
            * self.geometry.nominal_pose();
        (flange_pose(&self.q) * b).inverse() * anchor
    }

    /// The robot executes `tick`'s command for `dt_us`.
    pub fn apply(&mut self, tick: &Tick<f64>, dt_us: u64) {
        let dt = dt_us as f64 * 1e-6;
        for (q, v) in self.q.iter_mut().zip(tick.joint_velocities_rad_s) {
            *q += v * dt;
        }
    }

    pub fn inputs(&self) -> Inputs<f64> {
        let at = self.now();
        Inputs {
            strings: Some(Sample {
                value: self.lengths(),
                at,
            }),
            wrench: Some(WrenchSample {
                raw: Wrench::new(self.force, Vector3::new(0.0, 0.0, self.torque_z)),
                at,
                saturated: false,
                fault: false,
            }),
            joints: Some(Sample { value: self.q, at }),
            robot_fault: false,
            event: None,
            estop: false,
        }
    }

    /// Advances the clock by one period and steps with `inputs`.
    pub fn step_with(&mut self, f: impl FnOnce(&mut Inputs<f64>, Instant)) -> Tick<f64> {
        self.t += TICK_US;
        let mut i = self.inputs();
        f(&mut i, self.now());
        let tick = self.c.step(self.now(), &i);
        check_command(&tick);
        self.apply(&tick, TICK_US);
        tick
    }

    pub fn step(&mut self) -> Tick<f64> {
        self.step_with(|_, _| {})
    }

    pub fn event(&mut self, e: Event) -> Tick<f64> {
        self.step_with(|i, _| i.event = Some(e))
    }

    /// PtmConnected, Register, Start → Insertion.
    pub fn start(&mut self) {
        self.step();
        assert_eq!(self.event(Event::PtmConnected).state, State::Idle);
        assert_eq!(self.event(Event::Register).state, State::Idle);
        assert!(self.c.tracker().registered_pose().is_some());
        let t = self.event(Event::Start);
        assert_eq!(t.state, State::Insertion, "{:?}", t.faults);
    }

    /// Insertion with a push ramping to 0.5 N → CleaningShaping; returns the tick count.
    pub fn drive_to_cleaning(&mut self) -> usize {
        self.start();
        for k in 0..400 {
            self.force.z = -0.5 * (f64::from(k) / 250.0).min(1.0);
            let t = self.step();
            if t.state == State::CleaningShaping {
                return k as usize;
            }
            assert_eq!(t.state, State::Insertion);
        }
        panic!("never reached CleaningShaping");
    }
}

pub fn zero(t: &Tick<f64>) -> bool {
    t.joint_velocities_rad_s.iter().all(|x| *x == 0.0)
}

/// Every command: finite and within the R3 joint-speed limits.
pub fn check_command(t: &Tick<f64>) {
    for (x, l) in t
        .joint_velocities_rad_s
        .iter()
        .zip(JOINT_SPEED_LIMITS_RAD_S)
    {
        assert!(x.is_finite() && x.abs() <= l, "{x} > {l}");
    }
    assert!(t.handpiece.rpm.is_finite());
    if t.state == State::Halted {
        assert!(zero(t) && !t.handpiece.enabled);
    }
}
