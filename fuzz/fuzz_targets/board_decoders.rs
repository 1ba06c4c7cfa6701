//! Arbitrary bytes never panic the PTM acquisition board's decoders (the board → host sample and
//! the host → board command). A datagram that decodes re-encodes to the same bytes, and a decoded
//! sample's lengths are finite and non-negative in mm (both scalars). The same bytes re-signed
//! with a valid CRC exercise the field checks behind the CRC.
#![no_main]

use endoctl::board::{BoardCommand, BoardSample, COMMAND_LEN, SAMPLE_LEN, board_crc};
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
        assert_eq!(BoardCommand::from_handpiece(command.sequence, &hp).enabled, command.enabled);
    }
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
});
