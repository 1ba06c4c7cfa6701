//! Little-endian words out of a datagram's bytes, shared by both decoders.

/// A little-endian u32 from the first 4 bytes of `bytes` (0 where missing).
pub(super) fn le_u32(bytes: &[u8]) -> u32 {
    let mut le = [0u8; 4];
    for (b, &x) in le.iter_mut().zip(bytes) {
        *b = x;
    }
    u32::from_le_bytes(le)
}

/// `N` little-endian u32 words from `bytes` (0 where missing).
pub(super) fn le_words<const N: usize>(bytes: &[u8]) -> [u32; N] {
    let mut words = [0u32; N];
    for (word, chunk) in words.iter_mut().zip(bytes.chunks(4)) {
        *word = le_u32(chunk);
    }
    words
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn words_are_little_endian_and_zero_filled() {
        assert_eq!(le_u32(&[1, 2, 3, 4, 5]), 0x0403_0201);
        assert_eq!(le_u32(&[0xff]), 0xff);
        assert_eq!(le_words::<3>(&[1, 0, 0, 0, 2, 0, 0, 0]), [1, 2, 0]);
    }
}
