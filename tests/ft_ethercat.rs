//! The EtherCAT F/T driver against an in-process fake ATI sub-device (no hardware, no root):
//! bring-up, scaling from SDO values, a scripted wrench arriving in SI units, bias, calibration
//! select, saturation and fault bits (F6), a frozen sample counter, a lost reply, a short
//! working counter and a sub-device leaving OP (F1), the 0x2021 fallback, refused identities,
//! unit codes and SDO timeouts.
#![cfg(feature = "std")]
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing
)]

#[path = "common/fake_ati/mod.rs"]
mod fake_ati;

use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant as StdInstant};

use endoctl::Instant;
use endoctl::ft::{CalibrationLayout, ForceUnit, FtFault, FtSample, SequenceError, TorqueUnit};
use endoctl::host::drivers::ethercat::{
    ABORT_OBJECT_DOES_NOT_EXIST, EthercatConfig, EthercatError, EthercatFt, TimeoutError,
};
use fake_ati::{FakeAti, FakeConfig, FakeLink, esc};

const LBF: f64 = 4.448_221_615_260_5;

fn config() -> EthercatConfig {
    let mut c = EthercatConfig::new();
    // Generous on a shared CI machine; the dropped-reply test measures the timeout it sets.
    c.pdu_timeout = Duration::from_millis(200);
    c.sdo_timeout = Duration::from_millis(300);
    c.state_timeout = Duration::from_secs(3);
    c.eeprom_timeout = Duration::from_millis(300);
    c
}

fn start(fake: FakeConfig, config: EthercatConfig) -> (EthercatFt<f64>, Arc<Mutex<FakeAti>>) {
    let (link, fake) = FakeLink::new(FakeAti::new(fake));
    let ft = EthercatFt::<f64>::with_transport(link, config).expect("bring-up");
    (ft, fake)
}

fn try_start(fake: FakeConfig, config: EthercatConfig) -> Result<EthercatFt<f64>, EthercatError> {
    let (link, _fake) = FakeLink::new(FakeAti::new(fake));
    EthercatFt::<f64>::with_transport(link, config)
}

struct Clock(u64);

impl Clock {
    fn tick(&mut self) -> Instant {
        self.0 += 2_000;
        Instant::from_micros(self.0)
    }
}

fn set_load(fake: &Arc<Mutex<FakeAti>>, force: [f64; 3], torque: [f64; 3]) {
    let mut f = fake.lock().unwrap();
    f.force = force;
    f.torque = torque;
}

/// One count of the Mini40 fake: 1 lbf / 453 592 in N, 1 N·mm / 1000 in N·mm.
const COUNT_N: f64 = LBF / 453_592.0;
const COUNT_NMM: f64 = 0.001;

fn assert_wrench(sample: &FtSample<f64>, force: [f64; 3], torque_nm: [f64; 3]) {
    let w = sample
        .valid_wrench()
        .unwrap_or_else(|| panic!("invalid: {sample:?}"));
    for i in 0..3 {
        assert!(
            (w.force[i] - force[i]).abs() <= COUNT_N,
            "f[{i}] = {}",
            w.force[i]
        );
        let nmm = torque_nm[i] * 1_000.0;
        assert!(
            (w.torque[i] - nmm).abs() <= COUNT_NMM,
            "t[{i}] = {}",
            w.torque[i]
        );
    }
}

#[test]
fn bring_up_reads_identity_and_calibration_by_sdo() {
    let (ft, fake) = start(FakeConfig::mini40(), config());
    let info = ft.info().clone();
    assert_eq!((info.vendor_id, info.product_code), (0x732, 0x2648_3052));
    assert_eq!(info.revision, 0x0001_0111);
    assert_eq!(info.layout, CalibrationLayout::Ati2040);
    assert_eq!((info.force_unit_code, info.torque_unit_code), (1, 4));
    assert_eq!(
        (info.counts_per_force, info.counts_per_torque),
        (453_592, 1_000)
    );
    assert_eq!(info.max_counts, FakeConfig::mini40().max_counts);
    // A normal (non-expedited) upload, NUL padding removed.
    assert_eq!(info.serial_string.as_deref(), Some(&b"FT24077"[..]));
    assert_eq!(ft.scaling().force_unit(), ForceUnit::PoundForce);
    assert_eq!(ft.scaling().torque_unit(), TorqueUnit::NewtonMillimetre);
    // The sensor alone: LRW read (+1) and write (+2).
    assert_eq!(ft.expected_working_counter(), 3);
    let f = fake.lock().unwrap();
    assert_eq!(f.esc.al_state(), esc::OP);
    assert!(f.sdo_log.iter().any(|r| r.index == 0x2040 && r.sub == 0x31));
    assert!(f.sdo_log.iter().all(|r| r.index != 0x2021));
    // ethercrab read the PDO assignment by SDO too.
    assert!(f.sdo_log.iter().any(|r| r.index == 0x1C13));
    // Every addressing mode the bring-up uses reached the fake.
    for cmd in [0x02, 0x04, 0x05, 0x07, 0x08] {
        assert!(
            f.esc.commands_seen[cmd] > 0,
            "command {cmd:#04x} never seen"
        );
    }
}

#[test]
fn scripted_wrench_arrives_in_si_units() {
    let (mut ft, fake) = start(FakeConfig::mini40(), config());
    let mut clock = Clock(0);
    let script = [
        ([0.0, 0.0, 0.0], [0.0, 0.0, 0.0]),
        ([0.25, -0.1, -1.5], [0.002, 0.0, -0.0005]),
        ([-3.9, 2.0, 12.0], [-0.012, 0.3, 0.1]),
        ([19.0, -19.0, -59.0], [0.9, -0.9, 0.5]),
    ];
    for (force, torque) in script {
        set_load(&fake, force, torque);
        let now = clock.tick();
        let sample = ft.cycle(now);
        assert_eq!(sample.at, now);
        assert_wrench(&sample, force, torque);
        let input = sample.to_controller_input().unwrap();
        assert!(!input.saturated && !input.fault);
        assert_eq!(input.at, now);
    }
    assert_eq!(ft.last_error(), None);
}

#[test]
fn bias_pulse_reaches_the_sensor_and_tares_it() {
    let mut c = config();
    c.calibration = 3;
    let (mut ft, fake) = start(FakeConfig::mini40(), c);
    let mut clock = Clock(0);
    // The handpiece's weight and the sensor's offset: 1.2 N on z, 4 N·mm about x.
    set_load(&fake, [0.0, 0.0, -1.2], [0.004, 0.0, 0.0]);
    assert_wrench(&ft.cycle(clock.tick()), [0.0, 0.0, -1.2], [0.004, 0.0, 0.0]);
    ft.request_bias();
    assert!(ft.bias_active());
    for _ in 0..15 {
        assert!(ft.cycle(clock.tick()).is_valid());
    }
    assert!(!ft.bias_active());
    let seen = fake.lock().unwrap().control_seen.clone();
    assert_eq!(seen.len(), 16);
    let high: Vec<bool> = seen.iter().map(|c| c & 1 != 0).collect();
    assert_eq!(high.iter().filter(|b| **b).count(), 10);
    assert!(!high[0] && high[1..11].iter().all(|b| *b) && !high[11]);
    // The calibration select rides along every cycle.
    assert!(seen.iter().all(|c| (c >> 8) & 0x0f == 3));
    // Tared: the load reads zero; a contact adds on top of it.
    assert_wrench(&ft.cycle(clock.tick()), [0.0; 3], [0.0; 3]);
    set_load(&fake, [0.3, 0.0, -1.6], [0.004, 0.0, 0.0]);
    assert_wrench(&ft.cycle(clock.tick()), [0.3, 0.0, -0.4], [0.0; 3]);
}

// F6
#[test]
fn saturation_and_fault_bits_give_invalid_samples_never_clipped() {
    let (mut ft, fake) = start(FakeConfig::mini40(), config());
    let mut clock = Clock(0);
    set_load(&fake, [0.0, 0.0, -30.0], [0.0; 3]);
    fake.lock().unwrap().status = 1 << 30;
    let s = ft.cycle(clock.tick());
    assert_eq!(s.fault, Some(FtFault::Saturated { status: 1 << 30 }));
    assert!((s.wrench.unwrap().force.z - -30.0).abs() <= COUNT_N); // as read, not a "max force"
    assert!(s.valid_wrench().is_none());
    let input = s.to_controller_input().unwrap();
    assert!(input.saturated && !input.fault);

    fake.lock().unwrap().status = (1 << 31) | 0x02; // fault + supply out of range
    let s = ft.cycle(clock.tick());
    assert_eq!(
        s.fault,
        Some(FtFault::SensorFault {
            status: (1 << 31) | 2
        })
    );
    assert_eq!(s.status.unwrap().product_bits(), 2);
    assert!(s.to_controller_input().unwrap().fault);

    fake.lock().unwrap().status = 1 << 29; // calibration checksum
    assert!(ft.cycle(clock.tick()).to_controller_input().unwrap().fault);

    // A channel at its max counts without the status bit: still full scale.
    fake.lock().unwrap().status = 0;
    set_load(&fake, [0.0, 0.0, -61.0], [0.0; 3]);
    let s = ft.cycle(clock.tick());
    assert!(
        matches!(s.fault, Some(FtFault::FullScale { axis: 2, .. })),
        "{s:?}"
    );
    assert!(s.to_controller_input().unwrap().saturated);

    set_load(&fake, [0.0, 0.0, -1.0], [0.0; 3]);
    assert_wrench(&ft.cycle(clock.tick()), [0.0, 0.0, -1.0], [0.0; 3]);
}

// F1
#[test]
fn frozen_sample_counter_is_stale() {
    let (mut ft, fake) = start(FakeConfig::mini40(), config());
    let mut clock = Clock(0);
    assert!(ft.cycle(clock.tick()).is_valid());
    fake.lock().unwrap().frozen = true;
    let counter = fake.lock().unwrap().counter;
    for _ in 0..3 {
        let s = ft.cycle(clock.tick());
        assert_eq!(
            s.fault,
            Some(FtFault::Stale(SequenceError::Stuck { counter }))
        );
        assert_eq!(s.to_controller_input(), None);
    }
    fake.lock().unwrap().frozen = false;
    assert!(ft.cycle(clock.tick()).is_valid());
}

// F1
#[test]
fn lost_reply_times_out_and_the_next_cycle_recovers() {
    let c = config();
    let (mut ft, fake) = start(FakeConfig::mini40(), c);
    let mut clock = Clock(0);
    assert!(ft.cycle(clock.tick()).is_valid());
    fake.lock().unwrap().drop_cyclic_replies = 1;
    let t0 = StdInstant::now();
    let s = ft.cycle(clock.tick());
    let waited = t0.elapsed();
    assert_eq!(s.fault, Some(FtFault::Timeout));
    assert_eq!(s.wrench, None);
    assert_eq!(
        ft.last_error(),
        Some(EthercatError::Timeout(TimeoutError::Pdu))
    );
    // The driver waited its own PDU timeout, not less (a lower bound: load cannot break it).
    assert!(waited >= c.pdu_timeout, "{waited:?}");
    set_load(&fake, [1.0, 0.0, 0.0], [0.0; 3]);
    assert_wrench(&ft.cycle(clock.tick()), [1.0, 0.0, 0.0], [0.0; 3]);
    assert_eq!(ft.last_error(), None);
}

// F1
#[test]
fn short_working_counter_is_reported_not_decoded() {
    let (mut ft, fake) = start(FakeConfig::mini40(), config());
    let mut clock = Clock(0);
    assert!(ft.cycle(clock.tick()).is_valid());
    fake.lock().unwrap().skip_cyclic = 2;
    for _ in 0..2 {
        let s = ft.cycle(clock.tick());
        assert_eq!(s.fault, Some(FtFault::Link));
        assert_eq!(
            ft.last_error(),
            Some(EthercatError::WorkingCounter {
                expected: 3,
                received: 0
            })
        );
        assert_eq!(s.wrench, None);
        assert_eq!(s.to_controller_input(), None);
    }
    assert!(ft.cycle(clock.tick()).is_valid());
}

// F1, F10: a lost link is reported every cycle and never repaired behind the caller's back.
#[test]
fn sensor_leaving_op_is_reported() {
    let (mut ft, fake) = start(FakeConfig::mini40(), config());
    let mut clock = Clock(0);
    assert!(ft.cycle(clock.tick()).is_valid());
    // The sensor's sync manager watchdog drops it to SAFE-OP with an error.
    fake.lock()
        .unwrap()
        .esc
        .force_state(esc::SAFE_OP, Some(0x001B));
    for _ in 0..3 {
        let s = ft.cycle(clock.tick());
        assert_eq!(s.fault, Some(FtFault::Link));
        assert_eq!(
            ft.last_error(),
            Some(EthercatError::NotOperational { al_state: 4 })
        );
        assert_eq!(s.to_controller_input(), None);
    }
    assert_eq!(
        ft.last_error(),
        Some(EthercatError::NotOperational { al_state: 4 })
    );
    // The driver did not request OP again: the sensor is still where its watchdog left it.
    assert_eq!(fake.lock().unwrap().esc.al_state(), esc::SAFE_OP);
}

#[test]
fn axia_layout_is_read_after_0x2040_does_not_exist() {
    let (mut ft, fake) = start(FakeConfig::axia(), config());
    let info = ft.info().clone();
    assert_eq!(info.layout, CalibrationLayout::Axia2021);
    assert_eq!((info.force_unit_code, info.torque_unit_code), (1, 2));
    assert_eq!(ft.scaling().force_unit(), ForceUnit::Newton);
    assert_eq!(ft.scaling().torque_unit(), TorqueUnit::NewtonMetre);
    assert_eq!(info.serial_string, None);
    {
        let f = fake.lock().unwrap();
        let cal: Vec<_> = f
            .sdo_log
            .iter()
            .filter(|r| r.index == 0x2040 || r.index == 0x2021)
            .collect();
        assert_eq!((cal[0].index, cal[0].sub), (0x2040, 0x29));
        assert_eq!((cal[1].index, cal[1].sub), (0x2021, 0x2F));
        assert_eq!(cal.iter().filter(|r| r.index == 0x2040).count(), 1);
    }
    set_load(&fake, [0.5, -2.0, 40.0], [0.25, -1.5, 0.0]);
    let s = ft.cycle(Instant::from_micros(2_000));
    let w = s.valid_wrench().unwrap();
    assert!((w.force.z - 40.0).abs() < 1e-6);
    assert!((w.torque.y - -1_500.0).abs() < 1e-3); // N·m → N·mm
}

#[test]
fn integer_objects_of_any_declared_width_are_read() {
    // Max counts served as 16-bit objects (an UNVERIFIED detail of the real sensor).
    let mut narrow = FakeConfig::mini40();
    narrow.max_counts = [20_000, 20_000, 60_000, 1_000, 1_000, 1_000];
    narrow.max_counts_width = 2;
    let (ft, _fake) = start(narrow, config());
    assert_eq!(
        ft.info().max_counts,
        [20_000, 20_000, 60_000, 1_000, 1_000, 1_000]
    );
    // A 3-byte integer is no integer type: refused with its length.
    let mut odd = FakeConfig::mini40();
    odd.max_counts_width = 3;
    assert_eq!(
        try_start(odd, config()).unwrap_err(),
        EthercatError::SdoSize {
            index: 0x2040,
            sub_index: 0x2B,
            len: 3
        }
    );
}

#[test]
fn a_sub_device_that_is_not_the_ati_sensor_is_refused() {
    let mut other = FakeConfig::mini40();
    other.vendor = 0x0000_0002; // Beckhoff's demo slave reuses ATI's product code
    assert_eq!(
        try_start(other, config()).unwrap_err(),
        EthercatError::NotFound { subdevices: 1 }
    );
}

#[test]
fn unknown_unit_codes_are_refused() {
    let mut bad = FakeConfig::mini40();
    bad.force_code = 9;
    let err = try_start(bad, config()).unwrap_err();
    assert!(
        matches!(
            err,
            EthercatError::Scaling(endoctl::ft::ScalingError::UnknownForceUnit { code: 9, .. })
        ),
        "{err:?}"
    );
    let mut bad = FakeConfig::mini40();
    bad.counts_per_torque = 0;
    assert!(matches!(
        try_start(bad, config()).unwrap_err(),
        EthercatError::Scaling(endoctl::ft::ScalingError::CountsPerTorque { value: 0 })
    ));
}

#[test]
fn sdo_abort_and_timeout_are_typed() {
    // An object the sensor does not have: abort code, index and sub-index are kept.
    let (link, fake) = FakeLink::new(FakeAti::new(FakeConfig::mini40()));
    {
        let mut f = fake.lock().unwrap();
        f.dict.remove_object(0x2040);
        f.dict.remove_object(0x2021);
    }
    assert_eq!(
        EthercatFt::<f64>::with_transport(link, config()).unwrap_err(),
        EthercatError::SdoAbort {
            index: 0x2021,
            sub_index: 0x2F,
            code: ABORT_OBJECT_DOES_NOT_EXIST
        }
    );
    // A sensor that never answers the calibration upload.
    let (link, fake) = FakeLink::new(FakeAti::new(FakeConfig::mini40()));
    fake.lock().unwrap().silent_index = Some(0x2040);
    let err = EthercatFt::<f64>::with_transport(link, config()).unwrap_err();
    assert_eq!(
        err,
        EthercatError::SdoTimeout {
            index: 0x2040,
            sub_index: 0x29
        }
    );
}

#[test]
fn a_dead_eeprom_fails_the_bring_up_with_the_eeprom_timeout() {
    let (link, fake) = FakeLink::new(FakeAti::new(FakeConfig::mini40()));
    fake.lock().unwrap().esc.eeprom_stuck_busy = true;
    let mut c = config();
    c.eeprom_timeout = Duration::from_millis(20);
    let err = EthercatFt::<f64>::with_transport(link, c).unwrap_err();
    assert_eq!(err, EthercatError::Timeout(TimeoutError::Eeprom));
    assert_eq!(err.to_string(), "EtherCAT EEPROM timeout");
    // The sensor never got past INIT.
    assert_eq!(fake.lock().unwrap().esc.al_state(), esc::INIT);
}

#[test]
fn invalid_driver_config_is_refused_before_touching_the_bus() {
    let mut c = config();
    c.calibration = 16;
    assert!(matches!(
        try_start(FakeConfig::mini40(), c).unwrap_err(),
        EthercatError::Config(_)
    ));
    let mut c = config();
    c.bias_cycles = 0;
    assert!(matches!(
        try_start(FakeConfig::mini40(), c).unwrap_err(),
        EthercatError::Config(_)
    ));
}

#[cfg(unix)]
#[test]
fn opening_a_missing_interface_fails_with_a_typed_error() {
    let err = EthercatFt::<f64>::open("endoctl-none0", config()).unwrap_err();
    // Without CAP_NET_RAW the socket is refused first; with it, the interface does not exist.
    assert!(
        matches!(
            err,
            EthercatError::RawSocketPermission | EthercatError::Interface { .. }
        ),
        "{err:?}"
    );
    assert!(!err.to_string().is_empty());
}

/// The fake itself: working counters and addressing as an ESC counts them, checked datagram by
/// datagram on the register image the bring-up configured (so a test passing against the fake
/// means something).
#[test]
fn fake_esc_counts_working_counters_like_an_esc() {
    let (ft, fake) = start(FakeConfig::mini40(), config());
    let mut f = fake.lock().unwrap();
    let e = &mut f.esc;
    let station = e.get16(esc::REG_STATION);
    let mut buf = [0u8; 2];
    // APRD: addressed at position 0 only; every sub-device increments the position.
    let mut adp = 0u16;
    assert_eq!(
        e.datagram(0x01, &mut adp, esc::REG_AL_STATUS, &mut buf, 0),
        1
    );
    assert_eq!((adp, buf[0] & 0x0f), (1, esc::OP));
    let mut adp = 0xFFFF; // position 1: not this sub-device
    assert_eq!(
        e.datagram(0x01, &mut adp, esc::REG_AL_STATUS, &mut buf, 0),
        0
    );
    assert_eq!(adp, 0);
    // FPRD / FPWR: configured address only.
    let mut adp = station;
    assert_eq!(e.datagram(0x04, &mut adp, 0x0012, &mut buf, 0), 1);
    let mut adp = station.wrapping_add(1);
    assert_eq!(e.datagram(0x05, &mut adp, 0x0F80, &mut [1, 2], 0), 0);
    let mut adp = station;
    assert_eq!(e.datagram(0x05, &mut adp, 0x0F80, &mut [1, 2], 0), 1);
    assert_eq!(e.get16(0x0F80), 0x0201);
    // FPRW: +1 read +2 write, the old value comes back.
    let mut rw = [7u8, 0];
    assert_eq!(e.datagram(0x06, &mut adp, 0x0F80, &mut rw, 0), 3);
    assert_eq!((rw, e.get16(0x0F80)), ([1, 2], 7));
    // Broadcast read/write; the DC registers do not exist on this ESC and never count.
    let mut adp = 0;
    assert_eq!(e.datagram(0x07, &mut adp, 0x0000, &mut buf, 0), 1);
    let mut adp = 0;
    assert_eq!(e.datagram(0x08, &mut adp, 0x0900, &mut [0; 4], 0), 0);
    let mut adp = 0;
    assert_eq!(e.datagram(0x09, &mut adp, 0x0F82, &mut [0; 2], 5), 5 + 3);
    // Logical addressing through the FMMUs ethercrab configured: inputs first, then outputs.
    let fmmu = |e: &esc::Esc, n: u16| {
        let base = (esc::REG_FMMU + 16 * n) as usize;
        (
            u32::from_le_bytes(e.mem[base..base + 4].try_into().unwrap()),
            u16::from_le_bytes([e.mem[base + 4], e.mem[base + 5]]),
        )
    };
    let (in_log, in_len) = fmmu(e, 1);
    let (out_log, out_len) = fmmu(e, 0);
    assert_eq!((in_log, in_len, out_log, out_len), (0, 32, 32, 8));
    let split = |l: u32| ((l & 0xFFFF) as u16, (l >> 16) as u16);
    let (mut adp, ado) = split(in_log);
    let mut inputs = [0u8; 32];
    assert_eq!(e.datagram(0x0A, &mut adp, ado, &mut inputs, 0), 1); // LRD
    assert_eq!(inputs[..], e.mem[0x1C00..0x1C20]);
    let (mut adp, ado) = split(out_log);
    assert_eq!(
        e.datagram(0x0B, &mut adp, ado, &mut [0x01, 0, 0, 0, 0, 0, 0, 0], 0),
        1
    ); // LWR
    assert_eq!(e.mem[0x1800], 0x01);
    let (mut adp, ado) = split(in_log);
    let mut all = [0u8; 40];
    assert_eq!(e.datagram(0x0C, &mut adp, ado, &mut all, 0), 3); // LRW: read + write
    // An LRW outside every FMMU touches nothing.
    let mut adp = 0x1000;
    assert_eq!(e.datagram(0x0C, &mut adp, 0, &mut [0; 8], 0), 0);
    // In SAFE-OP the outputs are not taken: the LRW counts only its read.
    e.force_state(esc::SAFE_OP, None);
    let (mut adp, ado) = split(in_log);
    assert_eq!(e.datagram(0x0C, &mut adp, ado, &mut all, 0), 1);
    drop(f);
    drop(ft);
}

/// 3000 cycles with a random load and random one-cycle faults (saturation, fault bit, frozen
/// counter, skipped datagram, a few lost replies): every sample is either valid and equal to the
/// load, or invalid with exactly the injected cause; the driver never reports an old value.
#[test]
fn soak_random_loads_and_faults() {
    // The PDU timeout of `config()`: a shorter one lets a loaded machine's scheduling pass for
    // a lost reply; the five lost replies wait 1 s in all.
    let (mut ft, fake) = start(FakeConfig::mini40(), config());
    let mut clock = Clock(0);
    let mut state = 0x9E37_79B9_7F4A_7C15u64;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    };
    let (mut lost, mut counts) = (0, [0usize; 7]);
    for _ in 0..3000 {
        let r = next();
        let unit = |k: u64| ((r >> k) & 0xFFFF) as f64 / 65_535.0 - 0.5;
        // Up to ±25 N on x, y (range ±20 N), ±75 N on z (±60 N), ±1.25 N·m (±1 N·m).
        let force = [50.0 * unit(0), 50.0 * unit(16), 150.0 * unit(32)];
        let torque = [2.5 * unit(8), 2.5 * unit(24), 2.5 * unit(40)];
        let kind = (r >> 56) % 20;
        let beyond;
        {
            let mut f = fake.lock().unwrap();
            f.force = force;
            f.torque = torque;
            let max = f.config.max_counts;
            beyond = f
                .raw_counts()
                .iter()
                .zip(max)
                .any(|(c, m)| c.unsigned_abs() >= u64::from(m.unsigned_abs()));
            f.status = 0;
            f.frozen = false;
            match kind {
                0 => f.status = 1 << 30,
                1 => f.status = 1 << 31,
                2 => f.frozen = true,
                3 => f.skip_cyclic = 1,
                4 if lost < 5 => {
                    f.drop_cyclic_replies = 1;
                    lost += 1;
                }
                _ => {}
            }
        }
        let s = ft.cycle(clock.tick());
        match (kind, s.fault) {
            (0, Some(FtFault::Saturated { .. })) => counts[0] += 1,
            (1, Some(FtFault::SensorFault { .. })) => counts[1] += 1,
            (2, Some(FtFault::Stale(_))) => counts[2] += 1,
            (3, Some(FtFault::Link)) => counts[3] += 1,
            (4, Some(FtFault::Timeout)) => counts[4] += 1,
            (_, Some(FtFault::FullScale { .. })) => {
                assert!(beyond, "{force:?}");
                counts[6] += 1;
            }
            (_, None) => {
                assert!(!beyond);
                assert_wrench(&s, force, torque);
                counts[5] += 1;
            }
            other => panic!("kind {kind}: {other:?}"),
        }
    }
    // Every kind happened; most cycles were valid.
    assert!(counts.iter().all(|n| *n > 0), "{counts:?}");
    assert!(counts[5] > 500, "{counts:?}");
}
