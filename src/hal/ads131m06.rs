//! Register-level facts of the TI ADS131M06 (6 channels, 24 bit, simultaneous-sampling
//! delta-sigma ADC) used by [`StringPots`](super::StringPots): SPI framing, command words,
//! register addresses, STATUS bits and the frame CRC. No other file knows them.
//!
//! # Framing (data sheet, "SPI communication frames")
//! Every transaction is one frame of [`FRAME_WORDS`] words. With the reset-default word length
//! of 24 bit (MODE.WLENGTH = 01) a word is 3 bytes, MSB first; 16-bit quantities (commands,
//! responses, register values, CRC) sit in the upper two bytes and the third byte is zero.
//! - Host → ADC (DIN): the command word, then its data words (WREG), zero words, and an input
//!   CRC word that the device checks only when MODE.RX_CRC_EN = 1 (off by default; the driver
//!   leaves it off and sends zeros).
//! - ADC → host (DOUT): the response word (the answer to the command of the *previous* frame;
//!   after NULL it is the STATUS register), six 24-bit two's-complement channel words, and the
//!   output CRC word: CRC-16-CCITT (polynomial 0x1021, seed 0xFFFF, MSB first, the default
//!   MODE.CRC_TYPE = 0) over every byte of the frame before it.

/// Channels of the ADS131M06.
pub const CHANNELS: usize = 6;
/// Bytes per word at the 24-bit word length.
pub const WORD_BYTES: usize = 3;
/// Words per frame: response/command, six channels, CRC.
pub const FRAME_WORDS: usize = CHANNELS + 2;
/// Bytes per frame (24).
pub const FRAME_BYTES: usize = FRAME_WORDS * WORD_BYTES;
/// The largest positive 24-bit code (positive full scale).
pub const CODE_MAX: i32 = 0x7F_FFFF;
/// The most negative 24-bit code (negative full scale).
pub const CODE_MIN: i32 = -0x80_0000;

/// Command words.
pub mod command {
    /// No operation; the response is the STATUS register.
    pub const NULL: u16 = 0x0000;
    /// Software reset.
    pub const RESET: u16 = 0x0011;
    /// Enter standby.
    pub const STANDBY: u16 = 0x0022;
    /// Leave standby.
    pub const WAKEUP: u16 = 0x0033;
    /// Lock the interface (only NULL, UNLOCK and RREG accepted).
    pub const LOCK: u16 = 0x0555;
    /// Unlock the interface.
    pub const UNLOCK: u16 = 0x0655;
    /// The reply to RESET in the next frame: 0xFF20 | channel count.
    pub const RESET_ACK: u16 = 0xFF20 | super::CHANNELS as u16;
}

/// Register addresses.
pub mod reg {
    /// ID: bits 11:8 hold the channel count.
    pub const ID: u8 = 0x00;
    /// STATUS (bits in [`status`](super::status)).
    pub const STATUS: u8 = 0x01;
    /// MODE: word length, CRC options, RESET flag, DRDY format.
    pub const MODE: u8 = 0x02;
    /// CLOCK: channel enables, oversampling ratio, power mode.
    pub const CLOCK: u8 = 0x03;
    /// GAIN1: PGA gains of channels 0–3.
    pub const GAIN1: u8 = 0x04;
    /// GAIN2: PGA gains of channels 4–5.
    pub const GAIN2: u8 = 0x05;
    /// CFG: global chop, current detect.
    pub const CFG: u8 = 0x06;
}

/// STATUS register bits.
pub mod status {
    /// The interface is locked.
    pub const LOCK: u16 = 1 << 15;
    /// The ADC resynchronised.
    pub const F_RESYNC: u16 = 1 << 14;
    /// The register-map CRC changed.
    pub const REG_MAP: u16 = 1 << 13;
    /// The input CRC of the previous frame was wrong.
    pub const CRC_ERR: u16 = 1 << 12;
    /// CRC type (0 = CCITT).
    pub const CRC_TYPE: u16 = 1 << 11;
    /// A reset happened and MODE.RESET has not been cleared since.
    pub const RESET: u16 = 1 << 10;
    /// Word length field.
    pub const WLENGTH_MASK: u16 = 0b11 << 8;
    /// Word length 24 bit.
    pub const WLENGTH_24: u16 = 0b01 << 8;
    /// Data-ready flags, bit i = channel i.
    pub const DRDY_MASK: u16 = 0x3F;
}

/// MODE register values.
pub mod mode {
    /// The reset value: RESET flag set, 24-bit words, SPI timeout on, CRC off, CCITT.
    pub const RESET_VALUE: u16 = 0x0510;
    /// The value the driver writes: the reset value with the RESET flag cleared.
    pub const RUN: u16 = RESET_VALUE & !super::status::RESET;
}

/// The ID register's channel count (bits 11:8).
pub const fn id_channel_count(id: u16) -> u8 {
    ((id >> 8) & 0x0F) as u8
}

/// RREG: read `count` (1–64) registers from `addr`: `101a aaaa annn nnnn`, n = count − 1.
pub const fn rreg(addr: u8, count: u8) -> u16 {
    0xA000 | ((addr as u16 & 0x3F) << 7) | (count.saturating_sub(1) as u16 & 0x7F)
}

/// WREG: write `count` (1–64) registers from `addr`: `011a aaaa annn nnnn`.
pub const fn wreg(addr: u8, count: u8) -> u16 {
    0x6000 | ((addr as u16 & 0x3F) << 7) | (count.saturating_sub(1) as u16 & 0x7F)
}

/// The reply to a WREG in the next frame: `010a aaaa ammm mmmm`, m = registers written − 1.
pub const fn wreg_ack(addr: u8, count: u8) -> u16 {
    0x4000 | ((addr as u16 & 0x3F) << 7) | (count.saturating_sub(1) as u16 & 0x7F)
}

/// CRC-16-CCITT: polynomial 0x1021, seed 0xFFFF, MSB first, no final XOR.
pub fn crc16_ccitt(bytes: &[u8]) -> u16 {
    let mut crc: u16 = 0xFFFF;
    for b in bytes {
        crc ^= u16::from(*b) << 8;
        for _ in 0..8 {
            crc = if crc & 0x8000 != 0 {
                (crc << 1) ^ 0x1021
            } else {
                crc << 1
            };
        }
    }
    crc
}

/// A host → ADC frame: `cmd` in the first word, then `data` words (WREG), zeros elsewhere
/// (input CRC off). Data beyond the frame's six data slots is ignored.
pub fn command_frame(cmd: u16, data: &[u16]) -> [u8; FRAME_BYTES] {
    let mut out = [0u8; FRAME_BYTES];
    let words = core::iter::once(&cmd).chain(data.iter().take(CHANNELS));
    for (chunk, w) in out.chunks_exact_mut(WORD_BYTES).zip(words) {
        chunk.copy_from_slice(&word16(*w));
    }
    out
}

/// A decoded ADC → host frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Frame {
    /// The response word (after NULL: the STATUS register).
    pub response: u16,
    /// The six conversion results, sign-extended 24-bit codes.
    pub codes: [i32; CHANNELS],
}

/// The output CRC of a frame does not match its content.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct CrcMismatch {
    /// CRC computed over the received bytes.
    pub computed: u16,
    /// CRC word the ADC sent.
    pub received: u16,
}

/// Checks the output CRC and splits an ADC → host frame.
pub fn decode(bytes: &[u8; FRAME_BYTES]) -> Result<Frame, CrcMismatch> {
    let (body, crc_word) = bytes.split_at(FRAME_BYTES - WORD_BYTES);
    let received = crc_word
        .first_chunk::<2>()
        .map_or(0, |b| u16::from_be_bytes(*b));
    let computed = crc16_ccitt(body);
    if computed != received {
        return Err(CrcMismatch { computed, received });
    }
    let mut words = body.chunks_exact(WORD_BYTES);
    let response = words
        .next()
        .and_then(|w| w.first_chunk::<2>())
        .map_or(0, |b| u16::from_be_bytes(*b));
    let mut codes = [0i32; CHANNELS];
    for (code, w) in codes.iter_mut().zip(words) {
        if let Some(b) = w.first_chunk::<3>() {
            *code = sign_extend_24(*b);
        }
    }
    Ok(Frame { response, codes })
}

/// Builds an ADC → host frame (what the part would send): the response word, the six codes
/// (each truncated to 24 bit) and the output CRC. For tests and simulated ADCs.
pub fn encode(response: u16, codes: &[i32; CHANNELS]) -> [u8; FRAME_BYTES] {
    let mut out = [0u8; FRAME_BYTES];
    {
        let mut chunks = out.chunks_exact_mut(WORD_BYTES);
        if let Some(c) = chunks.next() {
            c.copy_from_slice(&word16(response));
        }
        for (c, code) in chunks.zip(codes) {
            let [_, b2, b1, b0] = code.to_be_bytes();
            c.copy_from_slice(&[b2, b1, b0]);
        }
    }
    let (body, crc_word) = out.split_at_mut(FRAME_BYTES - WORD_BYTES);
    crc_word.copy_from_slice(&word16(crc16_ccitt(body)));
    out
}

/// A 16-bit quantity in a 24-bit word (upper two bytes, zero pad).
fn word16(w: u16) -> [u8; WORD_BYTES] {
    let [hi, lo] = w.to_be_bytes();
    [hi, lo, 0]
}

fn sign_extend_24(b: [u8; 3]) -> i32 {
    let [b2, b1, b0] = b;
    // Put the 24 bits at the top of an i32, then shift back arithmetically.
    i32::from_be_bytes([b2, b1, b0, 0]) >> 8
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crc_ccitt_check_value() {
        // The CRC-16/CCITT-FALSE check value of "123456789".
        assert_eq!(crc16_ccitt(b"123456789"), 0x29B1);
    }

    #[test]
    fn command_words() {
        assert_eq!(rreg(reg::ID, 1), 0xA000);
        assert_eq!(rreg(reg::MODE, 1), 0xA100);
        assert_eq!(wreg(reg::MODE, 1), 0x6100);
        assert_eq!(wreg(reg::GAIN1, 2), 0x6201);
        assert_eq!(wreg_ack(reg::MODE, 1), 0x4100);
        assert_eq!(mode::RUN, 0x0110);
        assert_eq!(id_channel_count(0x2600), 6);
    }

    #[test]
    fn encode_decode_round_trip_with_sign() {
        let codes = [0, 1, -1, CODE_MAX, CODE_MIN, 123_456];
        let f = encode(0x053F, &codes);
        assert_eq!(f.len(), 24);
        // -1 → FF FF FF in channel word 2 (bytes 9..12).
        assert_eq!(&f[9..12], &[0xFF, 0xFF, 0xFF]);
        let d = decode(&f).unwrap();
        assert_eq!(d.response, 0x053F);
        assert_eq!(d.codes, codes);
        let mut bad = f;
        bad[5] ^= 0x01;
        assert!(matches!(decode(&bad), Err(CrcMismatch { .. })));
    }

    #[test]
    fn command_frame_layout() {
        let f = command_frame(wreg(reg::MODE, 1), &[mode::RUN]);
        assert_eq!(&f[..6], &[0x61, 0x00, 0x00, 0x01, 0x10, 0x00]);
        assert!(f[6..].iter().all(|b| *b == 0));
    }
}
