//! The PTM acquisition board over a serial port (a UART, e.g. `examples/firmware-stm32f4`'s
//! USART1 behind a USB–serial adapter): the same datagrams as over UDP, each COBS-framed with a
//! zero delimiter (`endoctl::board::encode_frame` / `FrameDecoder`, docs/io-board.md, "Over a
//! UART"). `poll` reads what the port holds, bounded, and judges every complete frame with the
//! same [`BoardLink`] as [`UdpBoard`](super::UdpBoard); `send` writes one framed command and
//! never waits.

use std::io::{self, Read, Write};
use std::time::Duration as StdDuration;

use endoctl::board::{BoardSample, BoardStatus, FrameDecoder, MAX_FRAME_LEN, encode_frame};
use endoctl::workflow::Handpiece;
use endoctl::{Instant, Sample};

use super::PtmSource;
use super::error::BoardLinkError;
use super::link::BoardLink;
use super::stats::BoardStats;
use super::udp::MAX_DRAIN;

/// The most bytes one `poll` reads: [`MAX_DRAIN`] frames. At 500 Hz the board sends one frame
/// per tick; the rest stays in the port's buffer for the next tick.
pub const MAX_READ_BYTES: usize = MAX_DRAIN * MAX_FRAME_LEN;

/// The default rate of the board's UART, baud (8N1): the STM32F405 firmware's.
pub const DEFAULT_BAUD: u32 = 921_600;

/// The board over a serial port.
pub struct SerialBoard {
    port: Box<dyn serialport::SerialPort>,
    rx: FrameDecoder,
    link: BoardLink,
}

impl core::fmt::Debug for SerialBoard {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("SerialBoard")
            .field("port", &self.port.name())
            .field("link", &self.link)
            .finish_non_exhaustive()
    }
}

impl SerialBoard {
    /// Opens `path` at `baud` (8N1, no flow control) with a zero timeout, so that neither
    /// `poll` nor `send` waits. Nothing is sent: the board starts streaming on the first
    /// command ([`PtmSource::send`]).
    ///
    /// ```no_run
    /// use endoctl_host::board::{DEFAULT_BAUD, SerialBoard};
    /// let board = SerialBoard::open("/dev/ttyACM0", DEFAULT_BAUD)?;
    /// # let _ = board;
    /// # Ok::<(), endoctl_host::board::BoardLinkError>(())
    /// ```
    pub fn open(path: &str, baud: u32) -> Result<Self, BoardLinkError> {
        let port = serialport::new(path, baud)
            .data_bits(serialport::DataBits::Eight)
            .parity(serialport::Parity::None)
            .stop_bits(serialport::StopBits::One)
            .flow_control(serialport::FlowControl::None)
            .timeout(StdDuration::ZERO)
            .open()
            .map_err(|e| BoardLinkError::from(io::Error::from(e)))?;
        Ok(Self::from_port(port))
    }

    /// The board on an already opened port (a pseudo-terminal in the tests). Its timeout is set
    /// to zero.
    pub fn from_port(mut port: Box<dyn serialport::SerialPort>) -> Self {
        let _ = port.set_timeout(StdDuration::ZERO);
        Self {
            port,
            rx: FrameDecoder::new(),
            link: BoardLink::new(),
        }
    }

    /// The status word of the last fresh sample, if any.
    pub fn last_status(&self) -> Option<BoardStatus> {
        self.link.last_status()
    }

    /// The last fresh sample as decoded (valid or faulted).
    pub fn last_sample(&self) -> Option<BoardSample> {
        self.link.last_sample()
    }
}

impl PtmSource for SerialBoard {
    fn poll(&mut self, now: Instant) -> Option<Sample<[f64; 6]>> {
        let waiting = match self.port.bytes_to_read() {
            Ok(n) => usize::try_from(n).unwrap_or(usize::MAX).min(MAX_READ_BYTES),
            Err(_) => {
                self.link.recv_failed();
                return None;
            }
        };
        let mut buf = [0u8; MAX_READ_BYTES];
        let bytes = match buf.get_mut(..waiting) {
            Some(b) if !b.is_empty() => b,
            _ => return None,
        };
        let n = match self.port.read(bytes) {
            Ok(n) => n,
            Err(e)
                if matches!(
                    e.kind(),
                    io::ErrorKind::TimedOut | io::ErrorKind::WouldBlock
                ) =>
            {
                0
            }
            Err(_) => {
                self.link.recv_failed();
                0
            }
        };
        let mut newest = None;
        for &b in bytes.get(..n).unwrap_or(&[]) {
            match self.rx.push(b) {
                Some(Ok(datagram)) => self.link.fold_newest(&mut newest, now, datagram),
                // A broken frame: counted as a datagram that does not decode.
                Some(Err(_)) => self.link.frame_failed(),
                None => {}
            }
        }
        newest
    }

    fn send(&mut self, now: Instant, handpiece: &Handpiece<f64>) -> Result<(), BoardLinkError> {
        let bytes = self.link.command(now, handpiece);
        let mut frame = [0u8; MAX_FRAME_LEN];
        let Ok(len) = encode_frame(&bytes, &mut frame) else {
            self.link.send_failed();
            return Err(BoardLinkError::Short {
                expected: bytes.len(),
                sent: 0,
            });
        };
        let frame = frame.get(..len).unwrap_or(&[]);
        match self.port.write(frame) {
            Ok(n) if n == frame.len() => {
                self.link.sent();
                Ok(())
            }
            Ok(sent) => {
                self.link.send_failed();
                Err(BoardLinkError::Short {
                    expected: frame.len(),
                    sent,
                })
            }
            // The port's output buffer is full: the command is dropped, not queued (the board's
            // watchdog covers it).
            Err(e) if e.kind() == io::ErrorKind::TimedOut => {
                self.link.send_failed();
                Err(BoardLinkError::WouldBlock)
            }
            Err(e) => {
                self.link.send_failed();
                Err(e.into())
            }
        }
    }

    fn stats(&self) -> BoardStats {
        self.link.stats()
    }

    fn last_status(&self) -> Option<BoardStatus> {
        SerialBoard::last_status(self)
    }
}
