//! std only: the ATI EtherCAT F/T driver on [ethercrab](https://docs.rs/ethercrab) with a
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
//! while a [`BiasSequencer`] pulse runs), exchanges the process data once (one LRW frame, which
//! also carries the AL status check), checks the working counter (3 for the sensor alone: 1 for
//! its read + 2 for its write) and that the sensor is still in OP, then decodes the 32 input
//! bytes with [`AtiDecoder`]. Every failure comes back as an [`FtSample`] with a fault and no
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

use std::borrow::ToOwned;
use std::boxed::Box;
use std::fmt;
use std::io;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::task::{Wake, Waker};
use std::thread::{self, JoinHandle, Thread};
use std::time::Duration as StdDuration;
use std::vec::Vec;

use ethercrab::error::{Error as BusError, MailboxError, TimeoutError};
use ethercrab::subdevice_group::Op;
use ethercrab::{
    DefaultLock, EtherCrabWireReadSized, MainDevice, MainDeviceConfig, PduRx, PduStorage, PduTx,
    RetryBehaviour, SubDevice, SubDeviceGroup, SubDeviceRef, SubDeviceState, Timeouts,
};
use futures_lite::future::block_on;

use super::{
    AtiDecoder, AtiOutputs, AtiScaling, BiasCyclesError, BiasSequencer, CalibrationLayout,
    DEFAULT_BIAS_CYCLES, FtFault, FtSample, INPUT_LEN, MaxCountsError, OUTPUT_LEN, PdoError,
    ScalingError,
};
use crate::num::Real;
use crate::time::Instant;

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

/// Why the driver could not bring the sensor up or exchange a cycle.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EthercatError {
    /// Opening the raw socket was refused: the process lacks `CAP_NET_RAW`.
    RawSocketPermission,
    /// The network interface could not be opened for another reason (e.g. it does not exist).
    Interface {
        /// The operating system's error kind.
        kind: io::ErrorKind,
        /// The operating system's error number, if any (e.g. 19, no such device).
        os_error: Option<i32>,
    },
    /// The bus answered with no sub-device.
    NoSubDevices,
    /// No sub-device has vendor 0x732 and product 0x26483052.
    NotFound {
        /// Sub-devices on the bus.
        subdevices: usize,
    },
    /// An SDO upload was aborted by the sensor.
    SdoAbort {
        /// Object index.
        index: u16,
        /// Sub-index.
        sub_index: u8,
        /// CoE abort code (0x0602_0000: object does not exist).
        code: u32,
    },
    /// An SDO upload got no answer in time.
    SdoTimeout {
        /// Object index.
        index: u16,
        /// Sub-index.
        sub_index: u8,
    },
    /// An SDO upload failed in another way.
    Sdo {
        /// Object index.
        index: u16,
        /// Sub-index.
        sub_index: u8,
        /// ethercrab's error.
        error: BusError,
    },
    /// An integer object came back with a length other than 1, 2 or 4 bytes.
    SdoSize {
        /// Object index.
        index: u16,
        /// Sub-index.
        sub_index: u8,
        /// Bytes received.
        len: usize,
    },
    /// An integer object holds a value out of range for what it means (e.g. a unit code > 255).
    SdoValue {
        /// Object index.
        index: u16,
        /// Sub-index.
        sub_index: u8,
        /// The value read.
        value: i64,
    },
    /// The calibration values read cannot be used.
    Scaling(ScalingError),
    /// The max counts read cannot be used.
    MaxCounts(MaxCountsError),
    /// The calibration select or bias configuration is invalid.
    Config(ConfigFault),
    /// The mapped process images are not 32 input / 8 output bytes.
    ProcessImage {
        /// Input bytes mapped.
        inputs: usize,
        /// Output bytes mapped.
        outputs: usize,
    },
    /// The cyclic frame came back with an unexpected working counter (F1).
    WorkingCounter {
        /// Expected (1 per reading sub-device + 2 per writing one).
        expected: u16,
        /// Received.
        received: u16,
    },
    /// The sensor is no longer in OP.
    NotOperational {
        /// AL state reported (1 INIT, 2 PRE-OP, 4 SAFE-OP, 8 OP).
        al_state: u8,
    },
    /// No reply before a timeout (PDU, state transition, EEPROM).
    Timeout,
    /// The TX/RX thread could not be started.
    Thread,
    /// Another ethercrab error.
    Bus(BusError),
}

/// An invalid driver configuration.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ConfigFault {
    /// The calibration select is above 15.
    Calibration(PdoError),
    /// The bias pulse has zero cycles.
    BiasCycles(BiasCyclesError),
}

impl fmt::Display for EthercatError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::RawSocketPermission => f.write_str(
                "opening the EtherCAT raw socket was refused: the process needs CAP_NET_RAW \
                 (run as root, or `setcap cap_net_raw,cap_net_admin=eip` on the binary)",
            ),
            Self::Interface {
                os_error: Some(code),
                ..
            } => write!(
                f,
                "cannot open the network interface: {}",
                io::Error::from_raw_os_error(*code)
            ),
            Self::Interface { kind, .. } => {
                write!(f, "cannot open the network interface: {kind}")
            }
            Self::NoSubDevices => f.write_str("no EtherCAT sub-device answered"),
            Self::NotFound { subdevices } => write!(
                f,
                "none of the {subdevices} sub-devices is an ATI F/T sensor \
                 (vendor {ATI_VENDOR_ID:#010x}, product {ATI_PRODUCT_CODE:#010x})"
            ),
            Self::SdoAbort {
                index,
                sub_index,
                code,
            } => write!(
                f,
                "SDO upload {index:#06x}:{sub_index:#04x} aborted with {code:#010x}"
            ),
            Self::SdoTimeout { index, sub_index } => {
                write!(f, "SDO upload {index:#06x}:{sub_index:#04x} timed out")
            }
            Self::Sdo {
                index,
                sub_index,
                error,
            } => write!(
                f,
                "SDO upload {index:#06x}:{sub_index:#04x} failed: {error}"
            ),
            Self::SdoSize {
                index,
                sub_index,
                len,
            } => write!(
                f,
                "SDO upload {index:#06x}:{sub_index:#04x} returned {len} bytes, expected 1, 2 or 4"
            ),
            Self::SdoValue {
                index,
                sub_index,
                value,
            } => write!(
                f,
                "SDO upload {index:#06x}:{sub_index:#04x}: value {value} out of range"
            ),
            Self::Scaling(e) => write!(f, "F/T calibration: {e}"),
            Self::MaxCounts(e) => write!(f, "F/T calibration: {e}"),
            Self::Config(ConfigFault::Calibration(e)) => write!(f, "F/T driver config: {e}"),
            Self::Config(ConfigFault::BiasCycles(e)) => write!(f, "F/T driver config: {e}"),
            Self::ProcessImage { inputs, outputs } => write!(
                f,
                "F/T process image is {inputs} input / {outputs} output bytes, expected \
                 {INPUT_LEN} / {OUTPUT_LEN}"
            ),
            Self::WorkingCounter { expected, received } => write!(
                f,
                "EtherCAT working counter {received}, expected {expected}"
            ),
            Self::NotOperational { al_state } => {
                write!(f, "F/T sensor left OP (AL state {al_state:#04x})")
            }
            Self::Timeout => f.write_str("EtherCAT timeout"),
            Self::Thread => f.write_str("cannot start the EtherCAT TX/RX thread"),
            Self::Bus(e) => write!(f, "EtherCAT: {e}"),
        }
    }
}

impl std::error::Error for EthercatError {}

impl EthercatError {
    /// Opening the raw socket failed: EPERM/EACCES means the capability is missing.
    fn from_open(e: &io::Error) -> Self {
        match e.kind() {
            io::ErrorKind::PermissionDenied => Self::RawSocketPermission,
            kind => Self::Interface {
                kind,
                os_error: e.raw_os_error(),
            },
        }
    }

    fn from_bus(e: BusError) -> Self {
        match e {
            BusError::WorkingCounter { expected, received } => {
                Self::WorkingCounter { expected, received }
            }
            BusError::Timeout(_) => Self::Timeout,
            other => Self::Bus(other),
        }
    }

    fn sdo(index: u16, sub_index: u8, e: BusError) -> Self {
        match e {
            BusError::Mailbox(MailboxError::Aborted { code, .. }) => Self::SdoAbort {
                index,
                sub_index,
                code: u32::from(code),
            },
            BusError::Timeout(
                TimeoutError::MailboxEcho | TimeoutError::MailboxResponse | TimeoutError::Pdu,
            ) => Self::SdoTimeout { index, sub_index },
            error => Self::Sdo {
                index,
                sub_index,
                error,
            },
        }
    }

    /// The fault carried by the invalid sample reporting this error.
    pub fn to_fault(&self) -> FtFault {
        match *self {
            Self::WorkingCounter { expected, received } => {
                FtFault::WorkingCounter { expected, received }
            }
            Self::NotOperational { al_state } => FtFault::NotOperational { al_state },
            Self::Timeout => FtFault::Timeout,
            _ => FtFault::Link,
        }
    }
}

/// Driver settings.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub struct EthercatConfig {
    /// Calibration select sent in Control 1 bits 8–11 every cycle (0–15).
    pub calibration: u8,
    /// Cycles the bias bit is held after [`EthercatFt::request_bias`].
    pub bias_cycles: u16,
    /// How long a frame may take to come back (each cycle, and each PDU during bring-up).
    pub pdu_timeout: StdDuration,
    /// How long a state transition (INIT → PRE-OP → SAFE-OP → OP) may take.
    pub state_timeout: StdDuration,
    /// How long the sensor may take to answer one SDO upload.
    pub sdo_timeout: StdDuration,
    /// Flag a channel at or beyond its max counts (read from the calibration) as full scale (F6).
    pub check_full_scale: bool,
}

impl Default for EthercatConfig {
    fn default() -> Self {
        Self {
            calibration: 0,
            bias_cycles: DEFAULT_BIAS_CYCLES,
            pdu_timeout: StdDuration::from_micros(1_500),
            state_timeout: StdDuration::from_secs(5),
            sdo_timeout: StdDuration::from_secs(1),
            check_full_scale: true,
        }
    }
}

impl EthercatConfig {
    /// The defaults: calibration 0, a 10-cycle bias pulse, 1.5 ms PDU timeout, 5 s state
    /// transitions, 1 s per SDO, full-scale check on.
    ///
    /// ```
    /// use endoctl::ft::ethercat::EthercatConfig;
    /// let mut config = EthercatConfig::new();
    /// config.calibration = 1;
    /// assert_eq!(config.bias_cycles, 10);
    /// ```
    pub fn new() -> Self {
        Self::default()
    }
}

/// The serial string of the calibration object, as bytes (up to 32).
pub type SerialString = heapless::Vec<u8, 32>;

/// What the bring-up read from the sensor.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub struct SensorInfo {
    /// Vendor ID from the SII EEPROM.
    pub vendor_id: u32,
    /// Product code.
    pub product_code: u32,
    /// Revision.
    pub revision: u32,
    /// SII serial number.
    pub serial: u32,
    /// Which calibration object the sensor has.
    pub layout: CalibrationLayout,
    /// Raw force unit code as read.
    pub force_unit_code: u8,
    /// Raw torque unit code as read.
    pub torque_unit_code: u8,
    /// Counts per force unit.
    pub counts_per_force: i32,
    /// Counts per torque unit.
    pub counts_per_torque: i32,
    /// Max counts per axis (Fx … Tz).
    pub max_counts: [i32; 6],
    /// 0x2040:01, the sensor's serial string as bytes, NUL padding removed (`None` on the
    /// 0x2021 layout or if not served).
    pub serial_string: Option<SerialString>,
    /// Position of the sensor among the sub-devices.
    pub position: usize,
}

/// Moves raw Ethernet frames for a driver built with [`EthercatFt::with_transport`]: a test's
/// fake sub-device, or any link other than ethercrab's raw socket. Called from the driver's TX/RX
/// thread only.
pub trait FrameTransport: Send + 'static {
    /// Sends one Ethernet frame (EtherType 0x88A4).
    fn send(&mut self, frame: &[u8]) -> io::Result<()>;
    /// One received frame, or `None` if none is waiting; must not block for long.
    fn recv(&mut self) -> io::Result<Option<Vec<u8>>>;
}

struct Unpark(Thread);

impl Wake for Unpark {
    fn wake(self: Arc<Self>) {
        self.0.unpark();
    }

    fn wake_by_ref(self: &Arc<Self>) {
        self.0.unpark();
    }
}

/// endoctl's TX/RX loop over a [`FrameTransport`]: sends every frame ethercrab has ready, hands
/// every reply back, and parks for at most 1 ms when idle (ethercrab's waker unparks it as soon
/// as a frame is ready). Ends when `stop` is set.
fn run_transport(
    mut tx: PduTx<'static>,
    mut rx: PduRx<'static>,
    mut transport: impl FrameTransport,
    stop: &AtomicBool,
) {
    let waker = Waker::from(Arc::new(Unpark(thread::current())));
    while !stop.load(Ordering::Acquire) {
        tx.replace_waker(&waker);
        let mut busy = false;
        while let Some(frame) = tx.next_sendable_frame() {
            busy = true;
            let sent = frame.send_blocking(|bytes| {
                transport
                    .send(bytes)
                    .map(|()| bytes.len())
                    .map_err(|_| BusError::SendFrame)
            });
            if sent.is_err() {
                break;
            }
        }
        // Bounded, so that a flooding link cannot keep the loop from seeing `stop`.
        for _ in 0..4 * MAX_FRAMES {
            let Ok(Some(reply)) = transport.recv() else {
                break;
            };
            busy = true;
            // A frame ethercrab does not recognize (e.g. a reply after its timeout) is ignored.
            let _ = rx.receive_frame(&reply);
        }
        if !busy {
            thread::park_timeout(StdDuration::from_millis(1));
        }
    }
}

/// The ATI EtherCAT F/T sensor, in OP, exchanging process data once per [`EthercatFt::cycle`].
pub struct EthercatFt<T: Real> {
    maindevice: &'static MainDevice<'static>,
    group: OpGroup,
    position: usize,
    expected_wkc: u16,
    decoder: AtiDecoder<T>,
    bias: BiasSequencer,
    outputs: AtiOutputs,
    info: SensorInfo,
    last_error: Option<EthercatError>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl<T: Real> fmt::Debug for EthercatFt<T> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("EthercatFt")
            .field("info", &self.info)
            .field("expected_wkc", &self.expected_wkc)
            .field("last_error", &self.last_error)
            .finish_non_exhaustive()
    }
}

fn new_bus(
    config: &EthercatConfig,
) -> Result<(PduTx<'static>, PduRx<'static>, &'static MainDevice<'static>), EthercatError> {
    let storage: &'static Storage = Box::leak(Box::new(Storage::new()));
    let (tx, rx, pdu_loop) = storage
        .try_split()
        .map_err(|()| EthercatError::Bus(BusError::Internal))?;
    let timeouts = Timeouts {
        state_transition: config.state_timeout,
        pdu: config.pdu_timeout,
        mailbox_echo: config.sdo_timeout,
        mailbox_response: config.sdo_timeout,
        wait_loop_delay: StdDuration::from_micros(200),
        ..Timeouts::default()
    };
    let maindevice = MainDevice::new(
        pdu_loop,
        timeouts,
        MainDeviceConfig {
            // The driver does not use distributed clocks.
            dc_static_sync_iterations: 0,
            retry_behaviour: RetryBehaviour::None,
        },
    );
    Ok((tx, rx, Box::leak(Box::new(maindevice))))
}

async fn sdo<V: EtherCrabWireReadSized>(
    sd: &PreOpRef<'_>,
    index: u16,
    sub_index: u8,
) -> Result<V, EthercatError> {
    sd.sdo_read::<V>(index, sub_index)
        .await
        .map_err(|e| EthercatError::sdo(index, sub_index, e))
}

/// Reads an integer object of whatever width the sensor declares it with (1, 2 or 4 bytes, as
/// the SDO upload says): 1- and 2-byte values are taken as unsigned, 4-byte values as i32. Every
/// quantity read this way (unit codes, counts per unit, max counts) is positive on a working
/// sensor, so a narrower signed object reads the same, and a negative 4-byte value is refused
/// later by the scaling.
async fn sdo_int(sd: &PreOpRef<'_>, index: u16, sub_index: u8) -> Result<i64, EthercatError> {
    let raw: heapless08::Vec<u8, 4> = sdo(sd, index, sub_index).await?;
    match *raw.as_slice() {
        [a] => Ok(i64::from(a)),
        [a, b] => Ok(i64::from(u16::from_le_bytes([a, b]))),
        [a, b, c, d] => Ok(i64::from(i32::from_le_bytes([a, b, c, d]))),
        _ => Err(EthercatError::SdoSize {
            index,
            sub_index,
            len: raw.len(),
        }),
    }
}

async fn sdo_u8(sd: &PreOpRef<'_>, index: u16, sub_index: u8) -> Result<u8, EthercatError> {
    let value = sdo_int(sd, index, sub_index).await?;
    u8::try_from(value).map_err(|_| EthercatError::SdoValue {
        index,
        sub_index,
        value,
    })
}

async fn sdo_i32(sd: &PreOpRef<'_>, index: u16, sub_index: u8) -> Result<i32, EthercatError> {
    let value = sdo_int(sd, index, sub_index).await?;
    i32::try_from(value).map_err(|_| EthercatError::SdoValue {
        index,
        sub_index,
        value,
    })
}

async fn read_calibration(sd: &PreOpRef<'_>) -> Result<SensorInfoPart, EthercatError> {
    let mut layout = CalibrationLayout::Ati2040;
    let force_unit_code = match sdo_u8(sd, layout.index(), layout.force_unit_sub()).await {
        Ok(code) => code,
        Err(EthercatError::SdoAbort {
            code: ABORT_OBJECT_DOES_NOT_EXIST,
            ..
        }) => {
            layout = CalibrationLayout::Axia2021;
            sdo_u8(sd, layout.index(), layout.force_unit_sub()).await?
        }
        Err(e) => return Err(e),
    };
    let index = layout.index();
    let torque_unit_code = sdo_u8(sd, index, layout.torque_unit_sub()).await?;
    let counts_per_force = sdo_i32(sd, index, layout.counts_per_force_sub()).await?;
    let counts_per_torque = sdo_i32(sd, index, layout.counts_per_torque_sub()).await?;
    let mut max_counts = [0i32; 6];
    for (sub, slot) in (layout.max_counts_sub()..).zip(max_counts.iter_mut()) {
        *slot = sdo_i32(sd, index, sub).await?;
    }
    let serial_string = match layout {
        // Informational only (a sensor that does not serve it still works); up to 32 bytes,
        // NUL padding dropped.
        CalibrationLayout::Ati2040 => sdo::<heapless08::Vec<u8, 32>>(sd, index, 0x01)
            .await
            .ok()
            .map(|raw| {
                let mut s = SerialString::default();
                for &b in raw.iter().filter(|b| **b != 0) {
                    let _ = s.push(b);
                }
                s
            }),
        CalibrationLayout::Axia2021 => None,
    };
    Ok(SensorInfoPart {
        layout,
        force_unit_code,
        torque_unit_code,
        counts_per_force,
        counts_per_torque,
        max_counts,
        serial_string,
    })
}

struct SensorInfoPart {
    layout: CalibrationLayout,
    force_unit_code: u8,
    torque_unit_code: u8,
    counts_per_force: i32,
    counts_per_torque: i32,
    max_counts: [i32; 6],
    serial_string: Option<SerialString>,
}

fn is_ati(sd: &PreOpRef<'_>) -> bool {
    let id = sd.identity();
    id.vendor_id == ATI_VENDOR_ID && id.product_id == ATI_PRODUCT_CODE
}

impl<T: Real> EthercatFt<T> {
    /// Opens the raw socket on `interface` (e.g. `"eth0"`), starts ethercrab's TX/RX task on its
    /// own thread and brings the sensor up (see the module docs). Unix only.
    ///
    /// ```no_run
    /// use endoctl::ft::ethercat::{EthercatConfig, EthercatFt};
    /// let mut ft = EthercatFt::<f64>::open("eth0", EthercatConfig::new())?;
    /// let sample = ft.cycle(endoctl::Instant::from_micros(0));
    /// println!("{:?}", sample.valid_wrench());
    /// # Ok::<(), endoctl::ft::ethercat::EthercatError>(())
    /// ```
    #[cfg(unix)]
    pub fn open(interface: &str, config: EthercatConfig) -> Result<Self, EthercatError> {
        Self::check_config(&config)?;
        let (tx, rx, maindevice) = new_bus(&config)?;
        let (ready_tx, ready_rx) = std::sync::mpsc::sync_channel(1);
        let name = interface.to_owned();
        thread::Builder::new()
            .name("endoctl-ethercat-txrx".into())
            .spawn(move || match ethercrab::std::tx_rx_task(&name, tx, rx) {
                Ok(task) => {
                    let _ = ready_tx.send(Ok(()));
                    let _ = block_on(task);
                }
                Err(e) => {
                    let _ = ready_tx.send(Err(e));
                }
            })
            .map_err(|_| EthercatError::Thread)?;
        match ready_rx.recv() {
            Ok(Ok(())) => {}
            Ok(Err(e)) => return Err(EthercatError::from_open(&e)),
            Err(_) => return Err(EthercatError::Thread),
        }
        Self::bring_up(maindevice, config, Arc::new(AtomicBool::new(false)), None)
    }

    /// Brings the sensor up over `transport`, with endoctl's TX/RX loop on its own thread (stopped
    /// and joined when the driver is dropped). This is how the tests put a fake sub-device on the
    /// wire.
    ///
    /// ```no_run
    /// # use endoctl::ft::ethercat::{EthercatConfig, EthercatFt, FrameTransport};
    /// # fn demo(link: impl FrameTransport) -> Result<(), endoctl::ft::ethercat::EthercatError> {
    /// let mut ft = EthercatFt::<f64>::with_transport(link, EthercatConfig::new())?;
    /// assert!(ft.cycle(endoctl::Instant::ZERO).is_valid());
    /// # Ok(()) }
    /// ```
    pub fn with_transport(
        transport: impl FrameTransport,
        config: EthercatConfig,
    ) -> Result<Self, EthercatError> {
        Self::check_config(&config)?;
        let (tx, rx, maindevice) = new_bus(&config)?;
        let stop = Arc::new(AtomicBool::new(false));
        let flag = Arc::clone(&stop);
        let thread = thread::Builder::new()
            .name("endoctl-ethercat-txrx".into())
            .spawn(move || run_transport(tx, rx, transport, &flag))
            .map_err(|_| EthercatError::Thread)?;
        Self::bring_up(maindevice, config, stop, Some(thread))
    }

    fn check_config(config: &EthercatConfig) -> Result<(), EthercatError> {
        AtiOutputs::new(config.calibration)
            .map_err(|e| EthercatError::Config(ConfigFault::Calibration(e)))?;
        BiasSequencer::new(config.bias_cycles)
            .map_err(|e| EthercatError::Config(ConfigFault::BiasCycles(e)))?;
        Ok(())
    }

    fn bring_up(
        maindevice: &'static MainDevice<'static>,
        config: EthercatConfig,
        stop: Arc<AtomicBool>,
        thread: Option<JoinHandle<()>>,
    ) -> Result<Self, EthercatError> {
        // Whatever happens below, a failed bring-up stops endoctl's TX/RX thread.
        let guard = StopGuard {
            stop: Arc::clone(&stop),
            thread,
            armed: true,
        };
        let outputs = AtiOutputs::new(config.calibration)
            .map_err(|e| EthercatError::Config(ConfigFault::Calibration(e)))?;
        let bias = BiasSequencer::new(config.bias_cycles)
            .map_err(|e| EthercatError::Config(ConfigFault::BiasCycles(e)))?;
        let (group, info) = block_on(async {
            let group = maindevice
                .init_single_group::<MAX_SUBDEVICES, MAX_PDI>(ethercrab::std::ethercat_now)
                .await
                .map_err(EthercatError::from_bus)?;
            if group.is_empty() {
                return Err(EthercatError::NoSubDevices);
            }
            let position = group.iter(maindevice).position(|sd| is_ati(&sd)).ok_or(
                EthercatError::NotFound {
                    subdevices: group.len(),
                },
            )?;
            let sd = group
                .subdevice(maindevice, position)
                .map_err(EthercatError::from_bus)?;
            let part = read_calibration(&sd).await?;
            let id = sd.identity();
            let info = SensorInfo {
                vendor_id: id.vendor_id,
                product_code: id.product_id,
                revision: id.revision,
                serial: id.serial,
                layout: part.layout,
                force_unit_code: part.force_unit_code,
                torque_unit_code: part.torque_unit_code,
                counts_per_force: part.counts_per_force,
                counts_per_torque: part.counts_per_torque,
                max_counts: part.max_counts,
                serial_string: part.serial_string,
                position,
            };
            let group = group
                .into_op(maindevice)
                .await
                .map_err(EthercatError::from_bus)?;
            Ok((group, info))
        })?;
        let scaling = AtiScaling::from_codes(
            info.layout,
            info.force_unit_code,
            info.torque_unit_code,
            info.counts_per_force,
            info.counts_per_torque,
        )
        .map_err(EthercatError::Scaling)?;
        let decoder = AtiDecoder::new(scaling);
        let decoder = if config.check_full_scale {
            decoder
                .with_max_counts(info.max_counts)
                .map_err(EthercatError::MaxCounts)?
        } else {
            decoder
        };
        let mut expected_wkc = 0u16;
        for (i, sd) in group.iter(maindevice).enumerate() {
            let (inputs, outputs) = (sd.inputs_raw().len(), sd.outputs_raw().len());
            if i == info.position && (inputs != INPUT_LEN || outputs != OUTPUT_LEN) {
                return Err(EthercatError::ProcessImage { inputs, outputs });
            }
            expected_wkc = expected_wkc
                .saturating_add(u16::from(inputs > 0))
                .saturating_add(2 * u16::from(outputs > 0));
        }
        let thread = guard.disarm();
        Ok(Self {
            maindevice,
            group,
            position: info.position,
            expected_wkc,
            decoder,
            bias,
            outputs,
            info,
            last_error: None,
            stop,
            thread,
        })
    }

    /// One process-data cycle at `now` (the host's clock): outputs out, inputs in, decoded.
    /// Blocks for at most about the PDU timeout. Call once per control tick.
    ///
    /// ```no_run
    /// # use endoctl::ft::ethercat::EthercatFt;
    /// # fn tick(ft: &mut EthercatFt<f64>, now: endoctl::Instant) {
    /// let sample = ft.cycle(now);
    /// let input = sample.to_controller_input(); // `Inputs::wrench`; None = F1
    /// # let _ = input; }
    /// ```
    pub fn cycle(&mut self, now: Instant) -> FtSample<T> {
        match self.exchange() {
            Ok(()) => {
                self.last_error = None;
                match self.group.subdevice(self.maindevice, self.position) {
                    Ok(sd) => self.decoder.decode(now, &sd.inputs_raw()),
                    Err(e) => self.fail(now, EthercatError::from_bus(e)),
                }
            }
            Err(e) => self.fail(now, e),
        }
    }

    fn fail(&mut self, now: Instant, e: EthercatError) -> FtSample<T> {
        self.last_error = Some(e);
        FtSample::link_fault(now, e.to_fault())
    }

    fn exchange(&mut self) -> Result<(), EthercatError> {
        let image = self.outputs.with_bias(self.bias.step()).encode();
        {
            let sd = self
                .group
                .subdevice(self.maindevice, self.position)
                .map_err(EthercatError::from_bus)?;
            let mut outputs = sd.outputs_raw_mut();
            for (dst, src) in outputs.iter_mut().zip(image) {
                *dst = src;
            }
        }
        let response =
            block_on(self.group.tx_rx(self.maindevice)).map_err(EthercatError::from_bus)?;
        // The state first: a sensor out of OP also shortens the working counter, and the state
        // is the more useful diagnosis.
        match response.subdevice_states.get(self.position) {
            Some(SubDeviceState::Op) => {}
            Some(state) => {
                return Err(EthercatError::NotOperational {
                    al_state: u8::from(*state),
                });
            }
            None => return Err(EthercatError::NotOperational { al_state: 0 }),
        }
        if response.working_counter != self.expected_wkc {
            return Err(EthercatError::WorkingCounter {
                expected: self.expected_wkc,
                received: response.working_counter,
            });
        }
        Ok(())
    }

    /// Starts a bias (tare) pulse: the bias bit is set for [`EthercatConfig::bias_cycles`]
    /// cycles from the next [`EthercatFt::cycle`] on (a cycle whose frame is lost still counts).
    pub fn request_bias(&mut self) {
        self.bias.request();
    }

    /// A bias pulse is under way.
    pub fn bias_active(&self) -> bool {
        self.bias.is_active()
    }

    /// What the bring-up read from the sensor.
    pub fn info(&self) -> &SensorInfo {
        &self.info
    }

    /// The scaling in use.
    pub fn scaling(&self) -> &AtiScaling<T> {
        self.decoder.scaling()
    }

    /// The typed cause of the last cycle's failure; `None` after a successful exchange.
    pub fn last_error(&self) -> Option<EthercatError> {
        self.last_error
    }

    /// The working counter a good cycle returns.
    pub fn expected_working_counter(&self) -> u16 {
        self.expected_wkc
    }
}

/// Stops endoctl's TX/RX thread on a failed bring-up; [`StopGuard::disarm`] hands the thread on.
struct StopGuard {
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
    armed: bool,
}

impl StopGuard {
    fn disarm(mut self) -> Option<JoinHandle<()>> {
        self.armed = false;
        self.thread.take()
    }
}

impl Drop for StopGuard {
    fn drop(&mut self) {
        if self.armed {
            stop_thread(&self.stop, self.thread.take());
        }
    }
}

fn stop_thread(stop: &AtomicBool, thread: Option<JoinHandle<()>>) {
    stop.store(true, Ordering::Release);
    if let Some(t) = thread {
        t.thread().unpark();
        let _ = t.join();
    }
}

impl<T: Real> Drop for EthercatFt<T> {
    fn drop(&mut self) {
        stop_thread(&self.stop, self.thread.take());
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The module docs promise what a driver leaks: its PDU storage and `MainDevice`.
    #[test]
    fn leaked_memory_is_bounded() {
        let leaked = core::mem::size_of::<Storage>() + core::mem::size_of::<MainDevice<'static>>();
        println!("leaked per driver: {leaked} bytes");
        assert!(leaked <= 20 * 1024, "{leaked}");
    }

    #[test]
    fn the_driver_can_move_to_the_control_thread() {
        fn send<S: Send>() {}
        send::<EthercatFt<f64>>();
        send::<EthercatError>();
    }

    #[test]
    fn errors_map_to_sample_faults() {
        let wkc = EthercatError::from_bus(BusError::WorkingCounter {
            expected: 3,
            received: 1,
        });
        assert_eq!(
            wkc.to_fault(),
            FtFault::WorkingCounter {
                expected: 3,
                received: 1
            }
        );
        assert_eq!(
            EthercatError::from_bus(BusError::Timeout(TimeoutError::Pdu)).to_fault(),
            FtFault::Timeout
        );
        assert_eq!(EthercatError::RawSocketPermission.to_fault(), FtFault::Link);
        // EPERM from socket(AF_PACKET, ...) without CAP_NET_RAW.
        assert_eq!(
            EthercatError::from_open(&io::Error::from_raw_os_error(1)),
            EthercatError::RawSocketPermission
        );
        assert_eq!(
            EthercatError::from_open(&io::Error::from_raw_os_error(19)),
            EthercatError::Interface {
                kind: io::Error::from_raw_os_error(19).kind(),
                os_error: Some(19)
            }
        );
        assert!(
            EthercatError::RawSocketPermission
                .to_string()
                .contains("CAP_NET_RAW")
        );
    }
}
