//! CRC-32 (IEEE 802.3, as in zlib / PNG / Ethernet), table-driven, no dependency.
//!
//! Parameters: reflected polynomial `0xEDB88320`, initial value `0xFFFFFFFF`, final XOR
//! `0xFFFFFFFF`; `crc32(b"123456789") == 0xCBF43926`.

const POLY: u32 = 0xEDB8_8320;

const TABLE: [u32; 256] = {
    let mut table = [0u32; 256];
    // Entry `i` is the CRC of the byte `i`: walk the slots with their index.
    let mut slots: &mut [u32] = &mut table;
    let mut i: u32 = 0;
    while let [slot, rest @ ..] = slots {
        let mut c = i;
        let mut k = 0;
        while k < 8 {
            c = if c & 1 != 0 { POLY ^ (c >> 1) } else { c >> 1 };
            k += 1;
        }
        *slot = c;
        i += 1;
        slots = rest;
    }
    table
};

/// Streaming CRC-32 (IEEE). Feed bytes or `u32` words (as little-endian bytes), then
/// [`Crc32::finish`].
///
/// ```
/// let mut crc = protocol::Crc32::new();
/// crc.update_word(0x0403_0201);
/// crc.update(&[5, 6]);
/// assert_eq!(crc.finish(), protocol::crc32(&[1, 2, 3, 4, 5, 6]));
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Crc32 {
    state: u32,
}

impl Default for Crc32 {
    fn default() -> Self {
        Self::new()
    }
}

impl Crc32 {
    /// A CRC over no bytes yet.
    pub const fn new() -> Self {
        Crc32 { state: 0xFFFF_FFFF }
    }

    /// Feeds one byte.
    pub const fn update_byte(&mut self, byte: u8) {
        let idx = ((self.state ^ byte as u32) & 0xFF) as usize;
        // In bounds: `idx <= 0xFF` (masked just above) and `TABLE` has 256 entries.
        #[allow(clippy::indexing_slicing)]
        let entry = TABLE[idx];
        self.state = entry ^ (self.state >> 8);
    }

    /// Feeds bytes.
    pub const fn update(&mut self, bytes: &[u8]) {
        let mut rest = bytes;
        while let [byte, tail @ ..] = rest {
            self.update_byte(*byte);
            rest = tail;
        }
    }

    /// Feeds one word as its 4 little-endian bytes.
    pub const fn update_word(&mut self, word: u32) {
        let b = word.to_le_bytes();
        self.update_byte(b[0]);
        self.update_byte(b[1]);
        self.update_byte(b[2]);
        self.update_byte(b[3]);
    }

    /// Feeds words, each as its 4 little-endian bytes.
    pub const fn update_words(&mut self, words: &[u32]) {
        let mut rest = words;
        while let [word, tail @ ..] = rest {
            self.update_word(*word);
            rest = tail;
        }
    }

    /// The CRC of everything fed so far (the stream can continue).
    pub const fn finish(&self) -> u32 {
        self.state ^ 0xFFFF_FFFF
    }
}

/// CRC-32 (IEEE) of `bytes`.
pub const fn crc32(bytes: &[u8]) -> u32 {
    let mut c = Crc32::new();
    c.update(bytes);
    c.finish()
}

/// CRC-32 (IEEE) of `words`, each as its 4 little-endian bytes — the checksum of
/// [`crate::StateChunk::crc`].
pub const fn crc32_words(words: &[u32]) -> u32 {
    let mut c = Crc32::new();
    c.update_words(words);
    c.finish()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crc32_check_value_matches_ieee() {
        assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
        assert_eq!(crc32(b""), 0);
        assert_eq!(
            crc32(b"The quick brown fox jumps over the lazy dog"),
            0x414F_A339
        );
    }

    #[test]
    fn words_are_hashed_as_little_endian_bytes() {
        let words = [0x3433_3231u32, 0x3837_3635];
        assert_eq!(crc32_words(&words), crc32(b"12345678"));
        let mut s = Crc32::new();
        s.update_word(words[0]);
        s.update(b"5678");
        assert_eq!(s.finish(), crc32(b"12345678"));
    }

    #[test]
    fn crc32_words_is_const() {
        const C: u32 = crc32_words(&[1, 2, 3]);
        assert_eq!(C, crc32(&[1, 0, 0, 0, 2, 0, 0, 0, 3, 0, 0, 0]));
    }
}
