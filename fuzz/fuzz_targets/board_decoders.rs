//! Arbitrary bytes never panic the PTM acquisition board's decoders (the board → host sample and
//! the host → board command). Checked on the way:
//! - a datagram that decodes re-encodes to the same bytes, and a decoded sample's lengths are
//!   finite and ≥ 0 mm (both scalars); the same bytes re-signed with a valid CRC exercise the
//!   field checks behind the CRC;
//! - the input read as field values gives a valid sample and a valid command that decode to
//!   themselves, and the single bit the input picks, flipped, is refused.
#![no_main]

use endoctl::board::{
    BoardCommand, BoardSample, BoardStatus, COMMAND_LEN, MAX_RPM, SAMPLE_LEN, STATUS_DEFINED,
    board_crc,
};
use endoctl::workflow::Direction;
use libfuzzer_sys::fuzz_target;

fn check(data: &[u8]) {
    if let Ok(sample) = BoardSample::decode(data) {
        assert_eq!(&sample.encode()[..], data);
        for mm in sample.lengths_mm::<f64>() {
            assert!(mm.is_finite() && mm >= 0.0);
        }
        for mm in sample.lengths_mm::<f32>() {
            assert!(mm.is_finite() && mm >= 0.0);
        }
    }
    if let Ok(command) = BoardCommand::decode(data) {
        assert_eq!(&command.encode()[..], data);
        let hp = command.to_handpiece::<f64>();
        assert_eq!(
            BoardCommand::from_handpiece(command.sequence, &hp).enabled,
            command.enabled
        );
    }
}

/// The little-endian u32 at word `i` of `h` (64 bytes).
fn word(h: &[u8; 64], i: usize) -> u32 {
    u32::from_le_bytes([h[4 * i], h[4 * i + 1], h[4 * i + 2], h[4 * i + 3]])
}

fn structured(data: &[u8]) {
    let mut h = [0u8; 64];
    let n = data.len().min(64);
    h[..n].copy_from_slice(&data[..n]);
    let sample = BoardSample {
        sequence: word(&h, 0),
        board_time_us: u64::from(word(&h, 1)) | (u64::from(word(&h, 2)) << 32),
        lengths_nm: [3, 4, 5, 6, 7, 8].map(|i| (word(&h, i) & 0x7FFF_FFFF) as i32),
        status: BoardStatus::from_bits(word(&h, 9) & STATUS_DEFINED).unwrap(),
    };
    let command = BoardCommand {
        sequence: word(&h, 10),
        rpm: word(&h, 11) % (MAX_RPM + 1),
        direction: if h[48] & 1 == 0 {
            Direction::Forward
        } else {
            Direction::Reverse
        },
        enabled: h[48] & 2 != 0,
    };
    let s = sample.encode();
    assert_eq!(BoardSample::decode(&s), Ok(sample));
    let c = command.encode();
    assert_eq!(BoardCommand::decode(&c), Ok(command));
    let bit = usize::from(u16::from_le_bytes([h[49], h[50]]));
    let mut s_flipped = s;
    s_flipped[(bit / 8) % SAMPLE_LEN] ^= 1 << (bit % 8);
    assert!(BoardSample::decode(&s_flipped).is_err());
    let mut c_flipped = c;
    c_flipped[(bit / 8) % COMMAND_LEN] ^= 1 << (bit % 8);
    assert!(BoardCommand::decode(&c_flipped).is_err());
}

fuzz_target!(|data: &[u8]| {
    check(data);
    // The same bytes with the right CRC in place, when the length is a datagram's.
    if data.len() == SAMPLE_LEN || data.len() == COMMAND_LEN {
        let mut signed = data.to_vec();
        let body = signed.len() - 4;
        let crc = board_crc(&signed[..body]);
        signed[body..].copy_from_slice(&crc.to_le_bytes());
        check(&signed);
    }
    structured(data);
});
