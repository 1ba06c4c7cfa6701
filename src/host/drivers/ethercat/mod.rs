//! Host only (std): the ATI EtherCAT F/T driver on [ethercrab](https://docs.rs/ethercrab) with a
//! blocking per-cycle API for a host control loop.
//!
//! # Bring-up
//! [`EthercatFt::open`] (a real network interface) or [`EthercatFt::with_transport`] (any
//! [`FrameTransport`], e.g. a test's in-process fake sub-device):
//! 1. ethercrab discovers the sub-devices, reads their SII EEPROM, configures the mailboxes and
//!    brings them to PRE-OP;
//! 2. the first sub-device with vendor [`ATI_VENDOR_ID`] **and** product [`ATI_PRODUCT_CODE`] is
//!    the sensor (Beckhoff's demo slave reuses the product code, so both are checked);
//! 3. the calibration is read by SDO, one sub-index at a time, in PRE-OP: object 0x2040
//!    (EtherCAT F/T), or 0x2021 (Axia) when 0x2040 aborts with 0x0602_0000 "object does not
//!    exist": unit codes, counts per force and torque, max counts per axis (integers at whatever
//!    width the sensor declares them: 1, 2 or 4 bytes), and (0x2040 only) the serial string
//!    0x2040:01;
//! 4. the group goes to SAFE-OP and OP; the process images must be 32 input and 8 output bytes.
//!
//! # Every cycle
//! [`EthercatFt::cycle`] writes the 8 output bytes (calibration select every cycle, the bias bit
//! while a [`BiasSequencer`](crate::ft::BiasSequencer) pulse runs), exchanges the process data once (one LRW frame, which
//! also carries the AL status check), checks the working counter (3 for the sensor alone: 1 for
//! its read + 2 for its write) and that the sensor is still in OP, then decodes the 32 input
//! bytes with [`AtiDecoder`](crate::ft::AtiDecoder). Every failure comes back as an
//! [`FtSample`](crate::ft::FtSample) with a fault and no
//! wrench — never invented data — and the typed cause stays available in
//! [`EthercatFt::last_error`]. Nothing is retried or re-initialized behind the caller's back: a
//! sensor that left OP stays invalid until the application opens the driver again.
//!
//! # Threads, timing, resources
//! ethercrab's TX/RX loop runs on its own thread; [`EthercatFt::cycle`] blocks the caller until
//! the reply arrived or the PDU timeout expired ([`EthercatConfig::pdu_timeout`], default
//! 1.5 ms, so a 500 Hz loop keeps its period even when a frame is lost). With
//! [`EthercatFt::with_transport`] the TX/RX thread is endoctl's and stops when the driver is
//! dropped. With [`EthercatFt::open`] it is ethercrab's raw-socket task, which ethercrab lets stop
//! only through an `unsafe` call that endoctl does not make: it runs until the process exits.
//! ethercrab needs its PDU storage and `MainDevice` for `'static`; each driver leaks one of each
//! (19,168 bytes with ethercrab 0.7.1 on x86-64), so open a driver once per process, not per
//! cycle.
//!
//! # Permissions
//! A raw socket needs `CAP_NET_RAW` (root, or `setcap cap_net_raw,cap_net_admin=eip` on the
//! binary); without it [`EthercatFt::open`] fails with [`EthercatError::RawSocketPermission`].
//!
//! # Files
//! One idea per file: `error.rs` holds the driver's typed errors ([`EthercatError`]) and their
//! mapping to the transport-neutral [`FtFault`](crate::ft::FtFault); `sdo.rs` reads the
//! calibration objects in PRE-OP; `transport.rs` runs the TX/RX thread and owns ethercrab's PDU
//! storage; `driver.rs` is the bring-up and the per-cycle exchange ([`EthercatFt`]).

mod config;
mod driver;
mod error;
mod sdo;
mod transport;

pub use config::EthercatConfig;
pub use driver::{EthercatFt, SensorInfo};
pub use error::{ConfigFault, EthercatError};
/// Which timeout expired, carried by [`EthercatError::Timeout`] (ethercrab's type).
pub use ethercrab::error::TimeoutError;
pub use sdo::SerialString;
pub use transport::FrameTransport;

use ethercrab::subdevice_group::Op;
use ethercrab::{DefaultLock, PduStorage, SubDevice, SubDeviceGroup, SubDeviceRef};

/// ATI's EtherCAT vendor ID.
pub const ATI_VENDOR_ID: u32 = 0x0000_0732;
/// The product code of ATI's EtherCAT F/T sensor.
pub const ATI_PRODUCT_CODE: u32 = 0x2648_3052;
/// The CoE abort code "object does not exist in the object dictionary".
pub const ABORT_OBJECT_DOES_NOT_EXIST: u32 = 0x0602_0000;

const MAX_SUBDEVICES: usize = 8;
const MAX_PDI: usize = 256;
const MAX_FRAMES: usize = 16;
const MAX_PDU_DATA: usize = PduStorage::element_size(1100);

type Storage = PduStorage<MAX_FRAMES, MAX_PDU_DATA>;
type OpGroup = SubDeviceGroup<MAX_SUBDEVICES, MAX_PDI, DefaultLock, Op>;
type PreOpRef<'a> = SubDeviceRef<'a, &'a SubDevice>;
