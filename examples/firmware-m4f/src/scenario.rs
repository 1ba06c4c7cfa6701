//! The scripted procedure, shared word for word by the firmware (`Controller<f32>` on the
//! Cortex-M4F) and by `build.rs` (the same code on the host, in f64 and in f32, writing the
//! expected trace). `no_std`, generic over the scalar.
//!
//! A kinematic robot that integrates every joint-velocity command exactly (so F11 holds), a
//! patient fixed in the robot base at the registered PTM pose who then moves slowly (0.3 mm
//! along the file axis and 0.17° about x, below the 2.5 mm/s of S3), the six string lengths
//! from both poses going through a simulated ADS131M06 (24-bit codes, CRC) and the
//! [`StringPots`] driver, and a synthetic wrench: the push ramps to 0.5 N during Insertion, the
//! file cuts with −2 N·mm in Cleaning & Shaping, a −9 N·mm spike (beyond the −8 N·mm reverse
//! threshold) 40 ticks in sends it to Reverse for 1 s, back to Cleaning & Shaping, then the
//! e-stop halts it. Events: PtmConnected, Register, Start on ticks 2–4.

use core::convert::Infallible;

use embedded_hal::spi::{ErrorType, Operation, SpiDevice};
use endoctl::control::Variant;
use endoctl::ft::Wrench;
use endoctl::hal::ads131m06::{self as adc, command, mode, reg, status};
use endoctl::hal::{ChannelCalibration, StringPotConfig, StringPotError, StringPots};
use endoctl::meca500::flange_pose;
use endoctl::nalgebra::{self, Isometry3, Vector3};
use endoctl::ptm::Geometry;
use endoctl::workflow::{Event, State};
use endoctl::{Controller, ControllerConfig, Frames, Inputs, Instant, Real, Tick, WrenchSample};

/// The control period, µs (500 Hz, the default configuration's).
pub const TICK_US: u64 = 2_000;
/// The working length, mm: the rig preset's.
pub const WORKING_LENGTH_MM: f64 = endoctl::preset::WORKING_LENGTH_MM;
/// Ticks scripted.
pub const TICKS: u32 = 900;
/// Ticks after entering Cleaning & Shaping at which the torque spike starts, and its length.
const SPIKE_AFTER: u32 = 40;
const SPIKE_TICKS: u32 = 5;
/// Ticks after re-entering Cleaning & Shaping at which the e-stop is pressed.
const ESTOP_AFTER: u32 = 60;
/// Full scale of each string potentiometer's channel, mm (±, around the registered length).
const FULL_SCALE_MM: f64 = 20.0;

fn lit<T: Real>(x: f64) -> T {
    nalgebra::convert(x)
}

/// The robot's start joints, rad: the rig preset's ([`endoctl::preset::Q0`]).
pub fn q0<T: Real>() -> [T; 6] {
    endoctl::preset::q0()
}

/// The fixed frames (mm): the rig preset's ([`endoctl::preset::frames`]).
pub fn frames<T: Real>() -> Frames<T> {
    endoctl::preset::frames()
}

/// The rig preset's configuration ([`endoctl::preset::config`]: its frames, the posterior PTM
/// geometry, a weightless handpiece and its working length) with [`configure`]'s change.
pub fn controller<T: Real>() -> Option<Controller<T>> {
    let mut c = endoctl::preset::config();
    configure(&mut c);
    Controller::new(c).ok()
}

/// What the firmware changes in the library's defaults: the paper's hybrid (c) instead of the
/// default (d). Measured on this board (docs/firmware.md), a (d) tick averages 6,503–6,631
/// instructions per automated state against the 6,000 budget, a (c) tick 5,643–5,860.
pub fn configure<T: Real>(c: &mut ControllerConfig<T>) {
    c.hybrid.variant = Variant::Hybrid;
}

/// A simulated ADS131M06 on SPI: answers each frame with the reply to the previous command
/// (STATUS after NULL, the ID after RREG ID, the acknowledgement after WREG MODE) and the six
/// codes last set, with the output CRC. STATUS carries the RESET flag until MODE is written.
pub struct SimAdc {
    /// The codes the next frame carries.
    pub codes: [i32; 6],
    pending: u16,
    reset_flag: bool,
}

impl SimAdc {
    /// A freshly powered-up part.
    pub fn new() -> Self {
        Self {
            codes: [0; 6],
            pending: command::RESET_ACK,
            reset_flag: true,
        }
    }

    fn status(&self) -> u16 {
        let r = if self.reset_flag { status::RESET } else { 0 };
        r | status::WLENGTH_24 | status::DRDY_MASK
    }
}

impl ErrorType for SimAdc {
    type Error = Infallible;
}

impl SpiDevice for SimAdc {
    fn transaction(&mut self, ops: &mut [Operation<'_, u8>]) -> Result<(), Infallible> {
        for op in ops {
            if let Operation::Transfer(rx, tx) = op {
                let cmd = match tx.first_chunk::<2>() {
                    Some(b) => u16::from_be_bytes(*b),
                    None => command::NULL,
                };
                let frame = adc::encode(self.pending, &self.codes);
                for (r, f) in rx.iter_mut().zip(frame) {
                    *r = f;
                }
                self.pending = if cmd == adc::rreg(reg::ID, 1) {
                    0x2600
                } else if cmd == adc::wreg(reg::MODE, 1) {
                    let data = tx
                        .get(3..5)
                        .map_or(0, |b| u16::from(b[0]) << 8 | u16::from(b[1]));
                    if data & status::RESET == 0 && data == mode::RUN {
                        self.reset_flag = false;
                    }
                    adc::wreg_ack(reg::MODE, 1)
                } else {
                    self.status()
                };
            }
        }
        Ok(())
    }
}

/// What one tick gave, for the comparison with the host.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Record {
    /// Workflow state after the tick.
    pub state: State,
    /// Fault bits.
    pub faults: u16,
    /// A Hold tick.
    pub hold: bool,
    /// Handpiece on.
    pub enabled: bool,
    /// Handpiece reversed.
    pub reverse: bool,
    /// Handpiece speed, rpm.
    pub rpm: f64,
    /// Joint velocity command, rad/s.
    pub qd: [f64; 6],
    /// Insertion depth, mm.
    pub depth: f64,
}

impl Record {
    /// From a tick.
    pub fn of<T: Real>(t: &Tick<T>) -> Self {
        let f = |x: T| -> f64 { x.to_subset().unwrap_or(f64::NAN) };
        Self {
            state: t.state,
            faults: t.faults.bits(),
            hold: t.telemetry.hold,
            enabled: t.handpiece.enabled,
            reverse: t.handpiece.direction == endoctl::workflow::Direction::Reverse,
            rpm: f(t.handpiece.rpm),
            qd: t.joint_velocities_rad_s.map(f),
            depth: f(t.telemetry.depth_mm),
        }
    }
}

/// The scripted world around the controller.
pub struct Scenario<T: Real> {
    /// Ticks run.
    pub k: u32,
    q: [T; 6],
    geometry: Geometry<T>,
    anchor0: Isometry3<T>,
    file_in_base: Isometry3<T>,
    l0: [T; 6],
    scale: T,
    /// The string potentiometers on the simulated ADC.
    pub pots: StringPots<SimAdc, T>,
    entered_cleaning: Option<u32>,
    reentered_cleaning: Option<u32>,
    last_state: State,
}

impl<T: Real> Scenario<T> {
    /// The world at rest; the ADC is brought up through [`StringPots::init`].
    pub fn new() -> Result<Self, StringPotError> {
        let geometry = Geometry::<T>::posterior();
        let fr = frames::<T>();
        let q = q0::<T>();
        let anchor0 = flange_pose(&q) * fr.base_in_flange * geometry.nominal_pose();
        let l0 = geometry.string_lengths(&geometry.nominal_pose());
        let scale = lit::<T>(FULL_SCALE_MM) / lit(8_388_608.0);
        let cal = l0.map(|l| ChannelCalibration {
            offset_mm: l,
            mm_per_count: scale,
        });
        let lo = l0.iter().fold(lit(1e9), |a: T, b| a.min(*b)) - lit(19.0);
        let hi = l0.iter().fold(lit(-1e9), |a: T, b| a.max(*b)) + lit(19.0);
        let mut pots = StringPots::new(SimAdc::new(), StringPotConfig::new(cal, lo, hi))?;
        pots.init()?;
        Ok(Self {
            k: 0,
            q,
            geometry,
            anchor0,
            file_in_base: fr.file_in_base(),
            l0,
            scale,
            pots,
            entered_cleaning: None,
            reentered_cleaning: None,
            last_state: State::Idle,
        })
    }

    /// Time of tick `k`.
    pub fn now(&self) -> Instant {
        Instant::from_micros(u64::from(self.k) * TICK_US)
    }

    /// Patient displacement along z of {F} (mm) and rotation about x (rad) at tick `k`, from
    /// the Start tick on.
    fn patient(&self) -> (T, T) {
        let Some(k) = self.k.checked_sub(4) else {
            return (T::zero(), T::zero());
        };
        let w: T = lit(core::f64::consts::TAU * 0.5);
        let t = lit::<T>(f64::from(k)) * lit(TICK_US as f64 * 1e-6);
        let z = lit::<T>(-0.15) * (T::one() - (w * t).cos());
        let rx = lit::<T>(0.003) * (w * t).sin();
        (z, rx)
    }

    /// The true ᴮT_A.
    fn true_pose(&self) -> Isometry3<T> {
        let (z, rx) = self.patient();
        let b_f = self.file_in_base;
        let moved = b_f
            * Isometry3::translation(T::zero(), T::zero(), z)
            * Isometry3::rotation(Vector3::x() * rx)
            * b_f.inverse();
        let b = frames::<T>().base_in_flange;
        let anchor = self.anchor0
            * self.geometry.nominal_pose().inverse()
            * moved
            * self.geometry.nominal_pose();
        (flange_pose(&self.q) * b).inverse() * anchor
    }

    /// Advances the clock one period and builds this tick's inputs (the strings read through
    /// the simulated ADC and the driver).
    pub fn inputs(&mut self) -> Inputs<T> {
        self.k += 1;
        let at = self.now();
        let l = self.geometry.string_lengths(&self.true_pose());
        let scale = self.scale;
        let codes = core::array::from_fn(|i| {
            let c = (l[i] - self.l0[i]) / scale;
            let c: f64 = c.round().to_subset().unwrap_or(0.0);
            c as i32
        });
        self.pots.spi_mut().codes = codes;
        // A failed read leaves the last valid sample (it ages into F1).
        let _ = self.pots.read(at);
        let (fz, tz) = self.wrench();
        let event = match self.k {
            2 => Some(Event::PtmConnected),
            3 => Some(Event::Register),
            4 => Some(Event::Start),
            _ => None,
        };
        let estop = self
            .reentered_cleaning
            .is_some_and(|k0| self.k >= k0 + ESTOP_AFTER);
        Inputs {
            strings: self.pots.last(),
            wrench: Some(WrenchSample {
                raw: Wrench::new(
                    Vector3::new(T::zero(), T::zero(), fz),
                    Vector3::new(T::zero(), T::zero(), tz),
                ),
                at,
                saturated: false,
                fault: false,
            }),
            joints: Some(endoctl::Sample { value: self.q, at }),
            robot_fault: false,
            event,
            estop,
        }
    }

    /// Force z (N) and torque z (N·mm) in {S}.
    fn wrench(&self) -> (T, T) {
        match self.last_state {
            State::Insertion => {
                let k = self.k.saturating_sub(4).min(250);
                (lit(-0.5 * f64::from(k) / 250.0), T::zero())
            }
            State::CleaningShaping => {
                let spike = self.reentered_cleaning.is_none()
                    && self.entered_cleaning.is_some_and(|k0| {
                        self.k >= k0 + SPIKE_AFTER && self.k < k0 + SPIKE_AFTER + SPIKE_TICKS
                    });
                (lit(-0.5), lit(if spike { -9.0 } else { -2.0 }))
            }
            // Reversing frees the file: no push, a small positive torque.
            State::Reverse => (T::zero(), lit(1.0)),
            _ => (T::zero(), T::zero()),
        }
    }

    /// The robot executes the tick's command for one period; the script notes the state.
    pub fn apply(&mut self, t: &Tick<T>) {
        let dt: T = lit(TICK_US as f64 * 1e-6);
        for (q, v) in self.q.iter_mut().zip(t.joint_velocities_rad_s) {
            *q += v * dt;
        }
        if t.state == State::CleaningShaping && self.last_state != State::CleaningShaping {
            if self.entered_cleaning.is_none() {
                self.entered_cleaning = Some(self.k);
            } else if self.reentered_cleaning.is_none() {
                self.reentered_cleaning = Some(self.k);
            }
        }
        self.last_state = t.state;
    }
}

/// Runs the whole script, calling `each` with every tick (host side: `build.rs`; the
/// firmware runs the same loop itself, with its measurements around `step`).
#[allow(dead_code)]
pub fn run<T: Real>(mut each: impl FnMut(&Tick<T>)) -> Option<()> {
    let mut c = controller::<T>()?;
    let mut s = Scenario::<T>::new().ok()?;
    for _ in 0..TICKS {
        let i = s.inputs();
        let t = c.step(s.now(), &i);
        each(&t);
        s.apply(&t);
    }
    Some(())
}
