//! Why a datagram to or from the PTM acquisition board could not be moved.

use std::fmt;
use std::io;

use endoctl::board::BoardError;

/// A failed socket operation of the board link (either end). `Copy`, with the numbers found.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum BoardLinkError {
    /// The socket would have blocked (send buffer full): the datagram was dropped, not queued.
    WouldBlock,
    /// The socket sent fewer bytes than the datagram holds.
    Short {
        /// Bytes of the datagram.
        expected: usize,
        /// Bytes sent.
        sent: usize,
    },
    /// Any other socket error (bind, connect, refused by the peer, …).
    Io {
        /// The error's kind.
        kind: io::ErrorKind,
    },
    /// A value that does not fit the datagram.
    Codec(BoardError),
}

impl fmt::Display for BoardLinkError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::WouldBlock => write!(f, "board link: the socket would block, datagram dropped"),
            Self::Short { expected, sent } => {
                write!(f, "board link: sent {sent} of {expected} bytes")
            }
            Self::Io { kind } => write!(f, "board link: {kind}"),
            Self::Codec(e) => write!(f, "board link: {e}"),
        }
    }
}

impl std::error::Error for BoardLinkError {}

impl From<io::Error> for BoardLinkError {
    fn from(e: io::Error) -> Self {
        match e.kind() {
            io::ErrorKind::WouldBlock => Self::WouldBlock,
            kind => Self::Io { kind },
        }
    }
}

impl From<BoardError> for BoardLinkError {
    fn from(e: BoardError) -> Self {
        Self::Codec(e)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn would_block_is_its_own_error() {
        let e: BoardLinkError = io::Error::from(io::ErrorKind::WouldBlock).into();
        assert_eq!(e, BoardLinkError::WouldBlock);
        let e: BoardLinkError = io::Error::from(io::ErrorKind::ConnectionRefused).into();
        assert_eq!(
            e,
            BoardLinkError::Io {
                kind: io::ErrorKind::ConnectionRefused
            }
        );
        assert!(e.to_string().contains("refused"), "{e}");
    }
}
