//! Recordings (`--record`) and bit-exact replay: a short twin run recorded and replayed
//! identically; a changed configuration value found at the tick and field where it first acts;
//! a tampered output found exactly; a full record queue drops and counts without blocking.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use std::path::PathBuf;
use std::sync::OnceLock;

use endoctl::ft::Wrench;
use endoctl::host::record::{Recording, read};
use endoctl::workflow::Handpiece;
use endoctl::{Controller, Instant, Sample, WrenchSample};
use endoctl_host::config::{StationConfig, TWIN_TOML};
use endoctl_host::operator::CommandChannel;
use endoctl_host::record::RecordTo;
use endoctl_host::replay::{Difference, controller_config, replay, replay_with};
use endoctl_host::robot::RobotInput;
use endoctl_host::runtime::queue::bounded;
use endoctl_host::station::{BoardPort, RobotPort, Station, WrenchPort};
use endoctl_host::twin::{TwinOptions, TwinSummary, run};

fn path(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("endoctl-record-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// One 6 s twin run, recorded, shared by the tests (the twin runs in real time).
fn twin_recording() -> &'static (TwinSummary, Recording, u64) {
    static REC: OnceLock<(TwinSummary, Recording, u64)> = OnceLock::new();
    REC.get_or_init(|| {
        let file = path("twin.mcap");
        let options = TwinOptions {
            max_time_s: 6.0,
            record: Some(RecordTo::new(&file, TWIN_TOML)),
            ..TwinOptions::new().unwrap()
        };
        let summary = run(&options).unwrap();
        let bytes = std::fs::read(&file).unwrap();
        std::fs::remove_file(&file).unwrap();
        let rec = read(&bytes).unwrap();
        (summary, rec, bytes.len() as u64)
    })
}

#[test]
fn a_twin_run_is_recorded_and_replays_identically() {
    let (summary, rec, bytes) = twin_recording();
    let report = summary.recording.clone().unwrap();
    assert_eq!(report.error, None);
    assert_eq!(report.dropped, 0, "the recorder kept up");
    assert_eq!(summary.counters.station.record_dropped, 0);
    assert_eq!(report.ticks, summary.counters.station.ticks);
    assert_eq!(rec.ticks.len() as u64, summary.counters.station.ticks);
    assert!(rec.ticks.len() > 2_000, "{} ticks in 6 s", rec.ticks.len());
    assert_eq!(report.bytes, *bytes);
    assert_eq!(rec.config.text, TWIN_TOML);
    assert_eq!(rec.config.format, "station-toml");
    assert_eq!(rec.version, env!("CARGO_PKG_VERSION"));
    // The run reached the procedure: something else than Idle was recorded.
    assert!(
        rec.ticks.iter().any(|t| t.inputs.event.is_some()),
        "operator events were recorded"
    );
    let r = replay(rec).unwrap();
    assert_eq!(r.ticks, rec.ticks.len() as u64);
    assert_eq!(r.first_difference, None);
    assert!(r.identical);
    eprintln!(
        "6 s twin recording: {} ticks, {} bytes, {:.0} bytes/tick",
        rec.ticks.len(),
        bytes,
        *bytes as f64 / rec.ticks.len() as f64
    );
}

#[test]
fn a_changed_handpiece_mass_is_found_at_the_first_tick_it_changes() {
    let (_, rec, _) = twin_recording();
    // Through the station file, as a user would change it.
    let text = rec.config.text.replace("mass_kg = 0.22", "mass_kg = 0.23");
    assert_ne!(text, rec.config.text);
    let changed = StationConfig::from_toml_str(&text).unwrap().controller;
    let r = replay_with(rec, changed).unwrap();
    assert!(!r.identical);
    // Independently: the two controllers side by side on the recorded inputs, their ticks
    // compared whole (Debug prints every f64 distinctly, and NaN as NaN).
    let mut a = Controller::new(controller_config(rec).unwrap()).unwrap();
    let mut b = Controller::new(changed).unwrap();
    let first = rec
        .ticks
        .iter()
        .position(|t| {
            let now = Instant::from_micros(t.t_us);
            format!("{:?}", a.step(now, &t.inputs)) != format!("{:?}", b.step(now, &t.inputs))
        })
        .unwrap() as u64;
    let d = r.first_difference.unwrap();
    assert_eq!(d.tick, first, "{d:?}");
    // A mass acts on forces and what they command, not on the workflow's state or faults.
    assert!(
        d.field.starts_with("joint_velocities_rad_s[") || d.field.starts_with("telemetry."),
        "{d:?}"
    );
    eprintln!("handpiece mass 0.22 → 0.23 kg: first difference {d:?}");
    // The recorded config itself replays identically (the difference is the change).
    let same = replay_with(rec, controller_config(rec).unwrap()).unwrap();
    assert!(same.identical);
}

#[test]
fn a_tampered_output_is_found_at_its_tick_and_field() {
    let (_, rec, _) = twin_recording();
    let mut rec = rec.clone();
    let k = rec.ticks.len() / 2;
    let v = &mut rec.ticks[k].tick["joint_velocities_rad_s"][3];
    let x = endoctl::host::record::float::decode(v).unwrap();
    *v = endoctl::host::record::float::encode(f64::from_bits(x.to_bits() ^ 1));
    assert_eq!(
        replay(&rec).unwrap().first_difference,
        Some(Difference {
            tick: k as u64,
            field: "joint_velocities_rad_s[3]".into()
        })
    );
}

struct Robot;
struct Ft;
struct Board;

impl RobotPort for Robot {
    fn poll(&mut self, now: Instant) -> RobotInput {
        RobotInput {
            joints: Some(Sample {
                value: endoctl::preset::q0(),
                at: now,
            }),
            robot_fault: false,
        }
    }
    fn command(&mut self, _: Instant, _: &[f64; 6]) {}
    fn reset(&mut self) -> bool {
        true
    }
}

impl WrenchPort for Ft {
    fn read(&mut self, at: Instant) -> Option<WrenchSample<f64>> {
        Some(WrenchSample {
            raw: Wrench::zero(),
            at,
            saturated: false,
            fault: false,
        })
    }
}

impl BoardPort for Board {
    fn strings(&mut self, _: Instant) -> Option<Sample<[f64; 6]>> {
        Some(Sample {
            value: [f64::NAN; 6],
            at: Instant::from_micros(0),
        })
    }
    fn estop(&self) -> bool {
        false
    }
    fn handpiece(&mut self, _: Instant, _: &Handpiece<f64>) {}
}

#[test]
fn a_full_record_queue_drops_and_counts_without_blocking() {
    let (commands, _operator) = CommandChannel::new();
    let controller = Controller::new(endoctl::preset::config()).unwrap();
    let (station, _statuses) = Station::new(controller, Robot, Ft, Board, commands, 4).unwrap();
    let (tx, mut rx) = bounded(8).unwrap();
    let mut station = station.with_recorder(tx);
    let n = 20_000_u64;
    // Nobody drains `rx`: a push that waited for room would never return, so finishing the
    // loop is the proof that a full queue does not block (no timing is asserted).
    for i in 0..n {
        station.tick(Instant::from_micros(2_000 * (i + 1)), 0);
    }
    // Nobody drained: the first 8 are queued, the rest were dropped and counted.
    assert_eq!(station.stats().ticks, n);
    assert_eq!(station.stats().record_dropped, n - 8);
    assert_eq!(rx.dropped(), n - 8);
    assert_eq!(rx.len(), 8);
    assert_eq!(rx.pop().unwrap().t_us, 2_000);
    // NaN string lengths were recorded as given.
    assert!(rx.pop().unwrap().inputs.strings.unwrap().value[0].is_nan());
}

#[test]
fn a_recorded_tick_allocates_nothing_on_the_control_thread() {
    let (commands, _operator) = CommandChannel::new();
    let controller = Controller::new(endoctl::preset::config()).unwrap();
    let (station, _statuses) = Station::new(controller, Robot, Ft, Board, commands, 4).unwrap();
    let (tx, mut rx) = bounded(64).unwrap();
    let mut station = station.with_recorder(tx);
    station.tick(Instant::from_micros(2_000), 0);
    // The instrument sees an allocation.
    assert!(
        allocation_counter::measure(|| drop(std::hint::black_box(vec![1_u8; 16]))).count_total > 0
    );
    let mut i = 1_u64;
    let info = allocation_counter::measure(|| {
        // Queued and, past 64, dropped: both paths.
        for _ in 0..200 {
            i += 1;
            station.tick(Instant::from_micros(2_000 * i), 0);
        }
    });
    assert_eq!(info.count_total, 0);
    assert_eq!(rx.len(), 64);
    assert!(station.stats().record_dropped > 0);
    assert!(rx.pop().is_some());
}

#[test]
fn a_disk_that_cannot_be_written_fails_the_start_not_a_tick() {
    // /dev/full takes the open and refuses every write: the recorder refuses to start (the
    // twin and `run` then fail before the station moves), instead of failing inside the loop.
    let full = std::path::Path::new("/dev/full");
    if !full.exists() {
        return;
    }
    let e = RecordTo::new(full, TWIN_TOML).start().err().unwrap();
    assert_eq!(
        e,
        endoctl::host::record::RecordError::Io {
            kind: std::io::ErrorKind::StorageFull
        },
        "{e}"
    );
}

#[test]
fn the_surgery_simulation_records_in_the_same_format_and_replays_identically() {
    use endoctl::host::record::{RecordConfig, RecordWriter, TickRecord};
    use endoctl::host::sim::surgery::{Surgery, SurgeryConfig};
    let file = path("surgery.mcap");
    let mut w = RecordWriter::create(
        &file,
        &RecordConfig::new("surgery", r#"{"seed": 3, "files": 3}"#),
    )
    .unwrap();
    let mut sim = Surgery::new(SurgeryConfig::new(3)).unwrap();
    for _ in 0..4_000 {
        sim.step();
        let v = sim.view().unwrap();
        let r = TickRecord::new(v.now_us, 0, v.inputs, v.out.unwrap()).with_transition(v.reason);
        w.write(&r, 0).unwrap();
    }
    assert_eq!(w.finish(0).unwrap(), 4_000);
    let rec = read(&std::fs::read(&file).unwrap()).unwrap();
    std::fs::remove_file(&file).unwrap();
    assert_eq!(rec.ticks.len(), 4_000);
    let r = replay(&rec).unwrap();
    assert!(r.identical, "{r:?}");
    // Another seed is another plant, so another gravity model: the replay differs.
    let mut other = rec.clone();
    other.config.text = r#"{"seed": 4, "files": 3}"#.into();
    assert!(!replay(&other).unwrap().identical);
}

#[test]
fn a_queue_of_no_slots_is_refused_with_the_number() {
    let file = path("zero.mcap");
    let e = RecordTo::new(&file, TWIN_TOML)
        .start_with_capacity(0)
        .err()
        .unwrap();
    assert_eq!(
        e,
        endoctl::host::record::RecordError::Capacity { requested: 0 }
    );
}
