//! End to end without hardware: the fake ATI sub-device → the EtherCAT driver → `FtSample` →
//! `Inputs::wrench` → `Controller::step`. A valid reading passes, a saturated one halts (F6), a
//! frozen counter and a lost reply hold with the F1 fault.
#![cfg(feature = "std")]
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing
)]

#[path = "common/fake_ati/mod.rs"]
mod fake_ati;

use std::time::Duration;

use endoctl::ft::GravityModel;
use endoctl::host::drivers::ethercat::{EthercatConfig, EthercatFt};
use endoctl::nalgebra::{Isometry3, Vector3};
use endoctl::ptm::Geometry;
use endoctl::workflow::{Event, State};
use endoctl::{Controller, ControllerConfig, Fault, Frames, Inputs, Instant, Sample};
use fake_ati::{FakeAti, FakeConfig, FakeLink};

const Q0: [f64; 6] = [0.0, 0.3, -0.4, 0.2, 0.8, 0.1];

fn controller() -> (Controller<f64>, Geometry<f64>) {
    let frames = Frames {
        base_in_flange: Isometry3::translation(0.0, 20.0, 10.0),
        file_in_flange: Isometry3::translation(0.0, 0.0, 60.0),
        sensor_in_file: Isometry3::translation(0.0, 0.0, -30.0),
    };
    let g = GravityModel::new(0.0, Vector3::zeros(), Vector3::zeros(), Vector3::zeros()).unwrap();
    let geometry = Geometry::posterior();
    (
        Controller::new(ControllerConfig::new(20.0, frames, geometry, g)).unwrap(),
        geometry,
    )
}

#[test]
fn driver_samples_drive_the_controller_fault_responses() {
    // Generous on a loaded machine: only the one lost reply waits the PDU timeout out.
    let mut config = EthercatConfig::new();
    config.pdu_timeout = Duration::from_millis(200);
    config.eeprom_timeout = Duration::from_millis(300);
    let (link, fake) = FakeLink::new(FakeAti::new(FakeConfig::mini40()));
    let mut ft = EthercatFt::<f64>::with_transport(link, config).unwrap();
    let (mut c, geometry) = controller();
    let lengths = geometry.string_lengths(&geometry.nominal_pose());
    let mut t = 0u64;
    let mut tick = |c: &mut Controller<f64>, ft: &mut EthercatFt<f64>, event: Option<Event>| {
        t += 2_000;
        let at = Instant::from_micros(t);
        let inputs = Inputs {
            strings: Some(Sample { value: lengths, at }),
            wrench: ft.cycle(at).to_controller_input(),
            joints: Some(Sample { value: Q0, at }),
            robot_fault: false,
            event,
            estop: false,
        };
        c.step(at, &inputs)
    };
    fake.lock().unwrap().force = [0.0, 0.0, -0.2];
    let first = tick(&mut c, &mut ft, None);
    assert!(!first.faults.contains(Fault::F1) && !first.faults.contains(Fault::F6));
    assert_eq!(
        tick(&mut c, &mut ft, Some(Event::PtmConnected)).state,
        State::Idle
    );
    assert_eq!(
        tick(&mut c, &mut ft, Some(Event::Register)).state,
        State::Idle
    );
    // The measured wrench reached the controller, moved from {S} to {F} (Eq. 3), in N.
    let ok = tick(&mut c, &mut ft, None);
    assert!(
        (ok.telemetry.wrench.force.z - -0.2).abs() < 1e-4,
        "{:?}",
        ok.telemetry.wrench
    );

    // F1: the counter freezes → no wrench input → the F1 fault and zero velocity.
    fake.lock().unwrap().frozen = true;
    let stale = tick(&mut c, &mut ft, None);
    assert!(stale.faults.contains(Fault::F1));
    assert!(stale.joint_velocities_rad_s.iter().all(|v| *v == 0.0));
    fake.lock().unwrap().frozen = false;
    assert!(!tick(&mut c, &mut ft, None).faults.contains(Fault::F1));

    // F1: a lost reply.
    fake.lock().unwrap().drop_cyclic_replies = 1;
    assert!(tick(&mut c, &mut ft, None).faults.contains(Fault::F1));

    // F6: saturation halts, whatever the state.
    fake.lock().unwrap().status = 1 << 30;
    let halted = tick(&mut c, &mut ft, None);
    assert!(halted.faults.contains(Fault::F6));
    assert_eq!(halted.state, State::Halted);
    assert!(!halted.handpiece.enabled);
}
