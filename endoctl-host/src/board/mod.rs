//! The station's end of the PTM acquisition board (docs/io-board.md): the six string lengths come
//! in over UDP or a serial port, the handpiece command goes out.
//!
//! [`PtmSource`] is what the control loop sees; [`UdpBoard`] implements it over a socket and
//! [`SerialBoard`] over a serial port (the datagrams COBS-framed), both around the I/O-free
//! [`BoardLink`], which judges every datagram with the `endoctl::board` codec; [`Board`], either
//! of them, is the station's [`BoardPort`](crate::station::BoardPort) (strings, emergency stop,
//! handpiece).
//!
//! # Time stamps
//! A sample is stamped at receipt with the `now` of the `poll` that read it (the controller's
//! clock), not with the board's time: the two clocks are not synchronized, and an offset
//! estimator would be one more thing to fail. On a direct link the receipt lags the sampling by
//! the network latency plus at most one tick, which is what the controller's freshness check
//! (F1) bounds anyway. The board's time stays in the datagram for recordings.

mod error;
mod link;
mod port;
mod serial;
mod stats;
mod udp;

pub use error::BoardLinkError;
pub use link::{BoardLink, Received};
pub use port::Board;
pub use serial::{DEFAULT_BAUD, MAX_READ_BYTES, SerialBoard};
pub use stats::BoardStats;
pub use udp::{MAX_DRAIN, UdpBoard};

use endoctl::workflow::Handpiece;
use endoctl::{Instant, Sample};

/// A source of PTM string lengths that also takes the handpiece command: the control loop calls
/// [`poll`](PtmSource::poll) and [`send`](PtmSource::send) once per tick. Neither blocks, and
/// neither does more than a bounded amount of work.
pub trait PtmSource {
    /// The newest valid sample that arrived since the last call: the six string lengths in mm
    /// (string s1 first), stamped `now` (the controller's clock at receipt). `None` when nothing
    /// new and valid arrived: nothing queued, only repeats or older sequence numbers (stale, F1),
    /// the newest fresh sample carries a fault bit (F2), or only datagrams that fail to decode
    /// (counted in [`stats`](PtmSource::stats) and dropped).
    fn poll(&mut self, now: Instant) -> Option<Sample<[f64; 6]>>;

    /// Sends this tick's handpiece command without waiting: a socket that would block drops it
    /// and returns [`BoardLinkError::WouldBlock`] (counted). The board turns the motor off by
    /// itself when three periods pass without a valid command.
    fn send(&mut self, now: Instant, handpiece: &Handpiece<f64>) -> Result<(), BoardLinkError>;

    /// The counters so far.
    fn stats(&self) -> BoardStats;

    /// The status word of the last fresh sample, if any (its emergency-stop bit is the
    /// station's e-stop input).
    fn last_status(&self) -> Option<endoctl::board::BoardStatus>;
}
