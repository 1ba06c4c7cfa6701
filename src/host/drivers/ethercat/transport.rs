//! The TX/RX side: ethercrab's PDU storage and `MainDevice` (leaked for `'static`), endoctl's
//! TX/RX loop over a [`FrameTransport`], and the guard that stops that thread.

use std::boxed::Box;
use std::io;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::task::{Wake, Waker};
use std::thread::{self, JoinHandle, Thread};
use std::time::Duration as StdDuration;
use std::vec::Vec;

use ethercrab::error::Error as BusError;
use ethercrab::{MainDevice, MainDeviceConfig, PduRx, PduTx, RetryBehaviour, Timeouts};

use super::config::EthercatConfig;
use super::error::EthercatError;
use super::{MAX_FRAMES, Storage};

/// Moves raw Ethernet frames for a driver built with [`EthercatFt::with_transport`](super::EthercatFt::with_transport): a test's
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
pub(super) fn run_transport(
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

pub(super) fn new_bus(
    config: &EthercatConfig,
) -> Result<(PduTx<'static>, PduRx<'static>, &'static MainDevice<'static>), EthercatError> {
    let storage: &'static Storage = Box::leak(Box::new(Storage::new()));
    let (tx, rx, pdu_loop) = storage
        .try_split()
        .map_err(|()| EthercatError::Bus(BusError::Internal))?;
    // Every field named: a wait added by a later ethercrab fails to compile here instead of
    // taking a default endoctl never chose.
    let timeouts = Timeouts {
        state_transition: config.state_timeout,
        pdu: config.pdu_timeout,
        mailbox_echo: config.sdo_timeout,
        mailbox_response: config.sdo_timeout,
        eeprom: config.eeprom_timeout,
        wait_loop_delay: StdDuration::from_micros(200),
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

/// Stops endoctl's TX/RX thread on a failed bring-up; [`StopGuard::disarm`] hands the thread on.
pub(super) struct StopGuard {
    pub(super) stop: Arc<AtomicBool>,
    pub(super) thread: Option<JoinHandle<()>>,
    pub(super) armed: bool,
}

impl StopGuard {
    pub(super) fn disarm(mut self) -> Option<JoinHandle<()>> {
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

pub(super) fn stop_thread(stop: &AtomicBool, thread: Option<JoinHandle<()>>) {
    stop.store(true, Ordering::Release);
    if let Some(t) = thread {
        t.thread().unpark();
        let _ = t.join();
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
}
