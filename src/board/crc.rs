//! The datagrams' CRC: CRC-32/ISO-HDLC (the Ethernet / zlib CRC: polynomial 0x04C11DB7,
//! reflected in and out, initial value and final XOR 0xFFFFFFFF, check value 0xCBF43926 for
//! "123456789").
//!
//! Why this one: the UDP checksum is 16-bit ones' complement (it misses reordered 16-bit words and
//! may be switched off), so the datagram carries its own. A 32-bit CRC over at most 44 bytes
//! (352 bits) detects every error of up to 4 flipped bits (Hamming distance ≥ 5 at this length),
//! every odd number of flipped bits and every burst up to 32 bits, and lets about one random
//! corruption in 4 × 10⁹ through; a 16-bit CRC-16/CCITT has Hamming distance 4 and lets one in
//! 65,536 through. It is
//! the most widely implemented CRC (MCU CRC units, zlib, every language's library), so the
//! firmware side can use its hardware unit or a table and be checked against this crate.

use crc::{CRC_32_ISO_HDLC, Crc};

/// The CRC engine of both datagrams (CRC-32/ISO-HDLC, a 1 KiB table in flash).
pub const BOARD_CRC: Crc<u32> = Crc::<u32>::new(&CRC_32_ISO_HDLC);

/// The CRC-32/ISO-HDLC of `bytes` (what a datagram's last 4 bytes carry, little-endian, over all
/// the bytes before them).
///
/// ```
/// assert_eq!(endoctl::board::board_crc(b"123456789"), 0xCBF4_3926);
/// ```
pub fn board_crc(bytes: &[u8]) -> u32 {
    BOARD_CRC.checksum(bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn check_value_and_empty() {
        assert_eq!(board_crc(b"123456789"), 0xCBF4_3926);
        assert_eq!(board_crc(&[]), 0);
    }
}
