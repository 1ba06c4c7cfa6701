//! The host end's counters of the board link.

/// What the host end of the board link has seen since it was built. Every field counts events
/// (wrapping is out of reach: 2⁶⁴ datagrams at 500 Hz is 10⁹ years).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct BoardStats {
    /// Datagrams read from the socket, valid or not.
    pub received: u64,
    /// Fresh samples with healthy lengths (returned by `poll`, or superseded by a newer one).
    pub samples: u64,
    /// Valid samples dropped because a newer one arrived in the same `poll`.
    pub superseded: u64,
    /// Datagrams whose CRC did not match (dropped).
    pub crc_errors: u64,
    /// Datagrams refused for their length, magic, version or a field value (dropped).
    pub format_errors: u64,
    /// Samples the board took but the host never received: the sum of the sequence advances
    /// beyond 1.
    pub sequence_gaps: u64,
    /// Valid datagrams whose sequence did not advance (repeated or older), dropped (F1).
    pub stale: u64,
    /// Fresh samples whose status invalidates the lengths, given as no sample (F2).
    pub faults: u64,
    /// Socket errors while receiving, other than "nothing queued".
    pub recv_errors: u64,
    /// Commands handed to the socket.
    pub commands_sent: u64,
    /// Commands the socket refused (would block, short, error): dropped, never retried.
    pub send_errors: u64,
}
