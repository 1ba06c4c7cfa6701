//! Arbitrary bytes on the board link's UART never panic the framing or the board's end
//! (`FrameDecoder`, `BoardEnd`). Checked on the way:
//! - a frame that decodes carries at most `MAX_DATAGRAM_LEN` bytes, and re-frames to the very
//!   bytes it came from (the COBS encoding is canonical);
//! - the board's motor command after every frame is off or a command it took, within
//!   `MAX_RPM`, and off while the e-stop (the input's first byte, bit 0) is pressed;
//! - every sample the board then builds decodes to itself.
#![no_main]

use endoctl::board::{
    BoardEnd, BoardSample, BoardStatus, FrameDecoder, MAX_DATAGRAM_LEN, MAX_FRAME_LEN, MAX_RPM,
    encode_frame,
};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Some((&flags, stream)) = data.split_first() else {
        return;
    };
    let estop = flags & 1 != 0;
    let mut rx = FrameDecoder::new();
    let mut board = BoardEnd::new();
    let mut start = 0usize;
    for (i, &b) in stream.iter().enumerate() {
        let Some(frame) = rx.push(b) else {
            continue;
        };
        let raw = &stream[start..=i];
        start = i + 1;
        match frame {
            Ok(datagram) => {
                assert!(datagram.len() <= MAX_DATAGRAM_LEN);
                let mut again = [0u8; MAX_FRAME_LEN];
                let n = encode_frame(datagram, &mut again).expect("a decoded datagram re-frames");
                assert_eq!(&again[..n], raw);
                let _ = board.on_command(datagram);
            }
            Err(_) => board.frame_dropped(),
        }
        let motor = board.end_period(estop);
        assert!(motor.rpm <= MAX_RPM);
        if estop || !board.commanded() {
            assert!(!motor.enabled && motor.rpm == 0);
        }
        if motor.enabled {
            assert_eq!(Some(motor), board.last_command());
        }
        if let Some(s) = board.sample(i as u64, &[100.0f32; 6], BoardStatus::OK) {
            assert_eq!(BoardSample::decode(&s.encode()), Ok(s));
            assert_eq!(s.status.estop(), estop);
        }
    }
});
