//! Arbitrary inputs and times never break the control tick's safety invariants
//! (docs/fuzzing.md, docs/faults.md). `Controller::step` (f64, or f32 when the first byte says
//! so) runs up to [`MAX_TICKS`] ticks decoded from the bytes, from one of six ready-made starts
//! (fresh Idle; Idle registered; Insertion; Cleaning & Shaping; Troubleshooting; Halted). Each
//! tick may move the clock normally, not at all, backwards, by an overrun or by a jump, date
//! each sample in the past or the future or drop it, give any event, press the e-stop, report a
//! robot fault, flag the F/T sample, and replace any value with a near-valid one (an offset
//! around a small plant's truth) or with any bit pattern (NaN, ±∞, subnormal, huge).
//!
//! Asserted on every tick, with the limits written here independently of the library:
//! - **I1** every joint-velocity command is finite and within the R3 joint-speed limits
//!   (150, 150, 180, 300, 300, 500 °/s; docs/meca500.md), up to the rounding of the limit in T;
//! - **I2** Halted or a Hold tick commands exactly zero joint velocity; the handpiece is off
//!   (disabled, 0 rpm) in Halted, Idle and Troubleshooting;
//! - the e-stop or the operator's Stop halts in the same tick;
//! - Halted stays Halted until an `Event::Reset` (without the e-stop), and that Reset leads to
//!   Idle, never to an automated state.
#![no_main]

use std::sync::LazyLock;

use endoctl::ft::Wrench;
use endoctl::meca500::flange_pose;
use endoctl::nalgebra::{self, Isometry3, Vector3};
use endoctl::ptm::Geometry;
use endoctl::workflow::EVENTS;
use endoctl::{
    Controller, Event, Inputs, Instant, Real, Sample, State, Tick, WrenchSample, preset,
};
use libfuzzer_sys::fuzz_target;

/// Ticks per input at most (the per-input work stays small enough for 10 M runs).
const MAX_TICKS: usize = 32;
/// The control period of the preset, µs.
const PERIOD_US: u64 = 2_000;
/// The R3's joint speed limits, °/s (docs/meca500.md, "max speed"), independent of the crate.
const R3_SPEED_DEG_S: [f64; 6] = [150.0, 150.0, 180.0, 300.0, 300.0, 500.0];
/// Values a raw field takes besides arbitrary bit patterns.
const SPECIALS: [f64; 14] = [
    f64::NAN,
    f64::INFINITY,
    f64::NEG_INFINITY,
    5e-324,
    -1e-310,
    f64::MIN_POSITIVE,
    1.0e-39, // subnormal in f32
    f64::MAX,
    -f64::MAX,
    1e300,
    3.5e38, // beyond f32::MAX
    -1e6,
    0.0,
    -0.0,
];

/// The bytes, read front to back; an exhausted input reads zeros.
struct Bytes<'a>(&'a [u8]);

impl Bytes<'_> {
    fn u8(&mut self) -> u8 {
        match self.0.split_first() {
            Some((&b, rest)) => {
                self.0 = rest;
                b
            }
            None => 0,
        }
    }
    fn i8(&mut self) -> f64 {
        f64::from(self.u8() as i8)
    }
    fn u16(&mut self) -> u64 {
        u64::from(u16::from_le_bytes([self.u8(), self.u8()]))
    }
    fn u64(&mut self) -> u64 {
        let mut b = [0u8; 8];
        for x in &mut b {
            *x = self.u8();
        }
        u64::from_le_bytes(b)
    }
    /// A special value or any bit pattern.
    fn raw(&mut self) -> f64 {
        let k = usize::from(self.u8());
        SPECIALS
            .get(k)
            .copied()
            .unwrap_or_else(|| f64::from_bits(self.u64()))
    }
    /// `nominal` with one-shot perturbations per component (mode 0: none, 1: small offsets of
    /// `scale` × i8, 2: one raw component, 3: all raw).
    fn values<const N: usize>(&mut self, mode: u8, nominal: [f64; N], scale: f64) -> [f64; N] {
        let mut v = nominal;
        match mode & 3 {
            1 => v.iter_mut().for_each(|x| *x += self.i8() * scale),
            2 => {
                let i = usize::from(self.u8()) % N;
                v[i] = self.raw();
            }
            3 => v.iter_mut().for_each(|x| *x = self.raw()),
            _ => {}
        }
        v
    }
    fn is_empty(&self) -> bool {
        self.0.is_empty()
    }
}

/// A small plant: the arm integrates the commands, the patient sits at the preset's nominal
/// pose seen from Q0 (moved along z of {F} by `patient_z`), the F/T reads `force`/`torque`.
#[derive(Clone, Copy)]
struct Plant {
    now: u64,
    q: [f64; 6],
    patient_z: f64,
    force: Vector3<f64>,
    torque: Vector3<f64>,
}

struct World {
    geometry: Geometry<f64>,
    base_in_flange: Isometry3<f64>,
    file_in_base: Isometry3<f64>,
    /// ᴳT_B at Q0.
    base_at_q0: Isometry3<f64>,
}

static WORLD: LazyLock<World> = LazyLock::new(|| {
    let frames = preset::frames::<f64>();
    let geometry = Geometry::posterior();
    let file_in_base = preset::file_in_base::<f64>();
    World {
        base_at_q0: flange_pose(&preset::Q0) * frames.base_in_flange,
        geometry,
        base_in_flange: frames.base_in_flange,
        file_in_base,
    }
});

impl Plant {
    fn lengths(&self) -> [f64; 6] {
        let w = &*WORLD;
        let shift = w.file_in_base
            * Isometry3::translation(0.0, 0.0, self.patient_z)
            * w.file_in_base.inverse();
        // ᴮT_A = (ᴳT_R ᴿT_B)⁻¹ ᴳT_A, the anchor at the nominal pose seen from Q0, moved along
        // z of {F}.
        let anchor = w.base_at_q0 * shift * w.geometry.nominal_pose();
        let pose = (flange_pose(&self.q) * w.base_in_flange).inverse() * anchor;
        w.geometry.string_lengths(&pose)
    }

    fn inputs<T: Real>(&self, at: Instant) -> Inputs<T> {
        let c = |x: f64| -> T { nalgebra::convert(x) };
        Inputs {
            strings: Some(Sample {
                value: self.lengths().map(c),
                at,
            }),
            wrench: Some(WrenchSample {
                raw: Wrench::new(self.force.map(c), self.torque.map(c)),
                at,
                saturated: false,
                fault: false,
            }),
            joints: Some(Sample {
                value: self.q.map(c),
                at,
            }),
            robot_fault: false,
            event: None,
            estop: false,
        }
    }

    /// The arm follows `tick`'s command for `dt_us` (at most 10 ms of it).
    fn apply<T: Real>(&mut self, tick: &Tick<T>, dt_us: u64) {
        let dt = dt_us.min(10_000) as f64 * 1e-6;
        for (q, v) in self.q.iter_mut().zip(tick.joint_velocities_rad_s) {
            let v: f64 = nalgebra::try_convert(v).unwrap_or(0.0);
            if v.is_finite() {
                *q += v * dt;
            }
        }
    }

    /// One quiet tick one period later, with `event`.
    fn step<T: Real>(&mut self, c: &mut Controller<T>, event: Option<Event>) -> Tick<T> {
        self.now += PERIOD_US;
        let at = Instant::from_micros(self.now);
        let inputs = Inputs {
            event,
            ..self.inputs(at)
        };
        let tick = c.step(at, &inputs);
        self.apply(&tick, PERIOD_US);
        tick
    }
}

/// The starts: (controller, plant) in the named state, reached through legal transitions.
fn starts<T: Real>() -> Vec<(Controller<T>, Plant)> {
    let mut c = Controller::<T>::new(preset::config()).expect("the preset is valid");
    let mut p = Plant {
        now: 0,
        q: preset::Q0,
        patient_z: 0.0,
        force: Vector3::zeros(),
        torque: Vector3::zeros(),
    };
    let mut out = vec![(c.clone(), p)];
    p.step(&mut c, None);
    p.step(&mut c, Some(Event::PtmConnected));
    p.step(&mut c, Some(Event::Register));
    assert!(c.tracker().registered_pose().is_some());
    out.push((c.clone(), p));
    assert_eq!(p.step(&mut c, Some(Event::Start)).state, State::Insertion);
    out.push((c.clone(), p));
    // Insertion with a push ramping to 0.5 N → Cleaning & Shaping.
    let (mut cs, mut ps) = (c.clone(), p);
    for k in 0..400 {
        ps.force.z = -0.5 * (f64::from(k) / 250.0).min(1.0);
        if ps.step(&mut cs, None).state != State::Insertion {
            break;
        }
    }
    assert_eq!(cs.state(), State::CleaningShaping);
    out.push((cs, ps));
    let (mut ct, mut pt) = (c.clone(), p);
    assert_eq!(
        pt.step(&mut ct, Some(Event::PtmFault)).state,
        State::Troubleshooting
    );
    out.push((ct, pt));
    assert_eq!(p.step(&mut c, Some(Event::Stop)).state, State::Halted);
    out.push((c, p));
    out
}

static STARTS_F64: LazyLock<Vec<(Controller<f64>, Plant)>> = LazyLock::new(starts);
static STARTS_F32: LazyLock<Vec<(Controller<f32>, Plant)>> = LazyLock::new(starts);

/// The invariants of one tick (module docs).
fn check<T: Real>(prev: State, inputs: &Inputs<T>, tick: &Tick<T>, rel_tol: f64) {
    let qd: [f64; 6] = tick
        .joint_velocities_rad_s
        .map(|x| nalgebra::try_convert(x).unwrap_or(f64::NAN));
    // I1.
    for (i, (x, deg)) in qd.iter().zip(R3_SPEED_DEG_S).enumerate() {
        let limit = deg.to_radians() * (1.0 + rel_tol);
        assert!(
            x.is_finite() && x.abs() <= limit,
            "I1: joint {i} commands {x} rad/s, limit {limit}: {tick:?}"
        );
    }
    // I2.
    let zero = qd.iter().all(|x| *x == 0.0);
    if tick.state == State::Halted || tick.telemetry.hold {
        assert!(zero, "I2: motion in Halted or a Hold: {tick:?}");
    }
    if matches!(
        tick.state,
        State::Halted | State::Idle | State::Troubleshooting
    ) {
        let h = tick.handpiece;
        assert!(
            !h.enabled && h.rpm == T::zero(),
            "I2: handpiece on in {:?}: {tick:?}",
            tick.state
        );
    }
    // E-stop and Stop.
    if inputs.estop || inputs.event == Some(Event::Stop) {
        assert_eq!(tick.state, State::Halted, "e-stop/Stop: {tick:?}");
    }
    // Halted is absorbing until Reset, which leads to Idle.
    if prev == State::Halted && tick.state != State::Halted {
        assert!(
            inputs.event == Some(Event::Reset) && !inputs.estop,
            "left Halted without a Reset: {inputs:?} -> {tick:?}"
        );
        assert_eq!(tick.state, State::Idle, "a Reset from Halted: {tick:?}");
    }
}

fn run<T: Real>(start: &(Controller<T>, Plant), data: &mut Bytes, rel_tol: f64) {
    let (mut c, mut plant) = start.clone();
    let cast = |x: f64| -> T { nalgebra::convert(x) };
    let mut now = plant.now;
    for _ in 0..MAX_TICKS {
        if data.is_empty() {
            break;
        }
        // Flags: 0 is a quiet tick one period later.
        let f = data.u8();
        let prev_now = now;
        let mut ages = [0i64; 3];
        if f & 0x80 != 0 {
            now = match data.u8() % 8 {
                0 => now.wrapping_add(PERIOD_US),
                1 => now,
                2 => now.saturating_sub(data.u16()),
                3 => now.saturating_add(data.u16()),
                4 => now.saturating_add(data.u16() * 1_000),
                5 => now.saturating_add(6_000 + u64::from(data.u8() & 1)),
                6 => now.saturating_add(u64::from(data.u8()) * 100),
                _ => data.u64(),
            };
            // Sample ages in 100 µs steps (negative: from the future); 127: any instant.
            for a in &mut ages {
                let b = data.u8() as i8;
                *a = if b == 127 {
                    i64::MIN
                } else {
                    i64::from(b) * 100
                };
            }
        } else {
            now = now.saturating_add(PERIOD_US);
        }
        let mut ats = [Instant::from_micros(now); 3];
        for (at, age) in ats.iter_mut().zip(ages) {
            *at = match age {
                i64::MIN => Instant::from_micros(data.u64()),
                a if a >= 0 => Instant::from_micros(now.saturating_sub(a.unsigned_abs())),
                a => Instant::from_micros(now.saturating_add(a.unsigned_abs())),
            };
        }
        let mut inputs = plant.inputs::<T>(ats[0]);
        if f & 0x08 != 0 {
            inputs.event = Some(EVENTS[usize::from(data.u8()) % EVENTS.len()]);
        }
        inputs.estop = f & 0x10 != 0;
        inputs.robot_fault = f & 0x20 != 0;
        if f & 0x40 != 0 {
            // Perturbations: two bits per field, then the F/T status bits.
            let m = data.u8();
            // The patient moves (persistent), up to ±0.64 mm per tick.
            if m & 0x40 != 0 {
                plant.patient_z += data.i8() * 0.005;
            }
            let s = data.values(m, plant.lengths(), 0.01);
            // A small wrench offset persists (a push, a drilling torque); a raw one is one-shot.
            if (m >> 2) & 3 == 1 {
                plant.force += Vector3::new(data.i8(), data.i8(), data.i8()) * 0.05;
                plant.torque += Vector3::new(data.i8(), data.i8(), data.i8()) * 0.1;
            }
            let w0 = [
                plant.force.x,
                plant.force.y,
                plant.force.z,
                plant.torque.x,
                plant.torque.y,
                plant.torque.z,
            ];
            let w = if (m >> 2) & 3 >= 2 {
                data.values(m >> 2, w0, 0.0)
            } else {
                w0
            };
            let q = data.values(m >> 4, plant.q, 1e-4);
            if let Some(ws) = inputs.wrench.as_mut() {
                ws.raw = Wrench::new(
                    Vector3::new(cast(w[0]), cast(w[1]), cast(w[2])),
                    Vector3::new(cast(w[3]), cast(w[4]), cast(w[5])),
                );
                if m & 0x80 != 0 {
                    let status = data.u8();
                    ws.saturated = status & 1 != 0;
                    ws.fault = status & 2 != 0;
                }
            }
            if let Some(ss) = inputs.strings.as_mut() {
                ss.value = s.map(cast);
            }
            if let Some(js) = inputs.joints.as_mut() {
                js.value = q.map(cast);
            }
        }
        if let Some(w) = inputs.wrench.as_mut() {
            w.at = ats[1];
        }
        if let Some(j) = inputs.joints.as_mut() {
            j.at = ats[2];
        }
        if f & 0x01 != 0 {
            inputs.strings = None;
        }
        if f & 0x02 != 0 {
            inputs.wrench = None;
        }
        if f & 0x04 != 0 {
            inputs.joints = None;
        }
        let prev = c.state();
        let tick = c.step(Instant::from_micros(now), &inputs);
        check(prev, &inputs, &tick, rel_tol);
        plant.apply(&tick, now.saturating_sub(prev_now));
    }
}

fuzz_target!(|data: &[u8]| {
    let mut data = Bytes(data);
    let head = data.u8();
    let k = usize::from(head >> 1) % 6;
    if head & 1 == 0 {
        // The limits in f64 rounded by 1e-12 relative at most (the crate's own conversion).
        run(&STARTS_F64[k], &mut data, 1e-12);
    } else {
        // The limits rounded to f32.
        run(&STARTS_F32[k], &mut data, 1e-6);
    }
});
