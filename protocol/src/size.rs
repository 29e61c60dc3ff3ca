//! Worst-case encoded sizes, computed at compile time by postcard's own
//! [`MaxSize`] (derived on every message type in `message.rs`, so each struct's field
//! list is written once, in its definition).
//!
//! Postcard's worst cases: `u8`/`i8`/`bool` 1, `f32` 4, varint `u16` 3, `u32` 5,
//! `u64` 10, `Option<T>` 1 + `T`, `heapless::Vec<T, N>` varint(N) + N × `T`,
//! enum = varint(number of variants) + largest variant (the same as varint(largest
//! variant index) for fewer than 128 variants, which every enum here has).
//! `tests/max_frame.rs` encodes the largest instance of every variant and checks that it
//! meets its bound exactly, and `tests/schema.rs` recomputes the bounds from the
//! serde-derived schema, so neither a type change nor a postcard release can move a bound
//! unnoticed.

pub use postcard::experimental::max_size::MaxSize;

use crate::message::{Fault, Hello, HelloAck, Message, MotorCommand, SensorFrame, StateChunk};

/// Number of bytes of the LEB128 varint of `value` (1 for `0..=127`, +1 per 7 bits).
pub const fn varint_max_len(value: u64) -> usize {
    let mut len = 1;
    let mut rest = value >> 7;
    while rest != 0 {
        len += 1;
        rest >>= 7;
    }
    len
}

/// `T`'s postcard bound (shorthand for the table below).
const fn size<T: MaxSize>() -> usize {
    T::POSTCARD_MAX_SIZE
}

impl Message {
    /// Worst-case encoded size of each variant, indexed by wire variant index
    /// (tag included). The tuple variants take their payload's derived [`MaxSize`]; the
    /// three inline struct variants (`StateRead`, `StateAck`, `Reset`) list their field
    /// types here, checked against the definition by `tests/schema.rs`.
    pub const MAX_VARIANT_SIZES: [usize; Message::VARIANT_COUNT as usize] = {
        let tag = varint_max_len((Message::VARIANT_COUNT - 1) as u64);
        [
            tag + size::<Hello>(),
            tag + size::<HelloAck>(),
            tag + size::<SensorFrame>(),
            tag + size::<MotorCommand>(),
            tag + size::<u16>(),
            tag + size::<StateChunk>(),
            tag + size::<u16>() + size::<u16>(),
            tag + size::<u64>(),
            tag,
            tag + size::<Fault>(),
        ]
    };
}

/// The largest per-variant bound is the derived bound of the whole enum.
const _: () = {
    let mut largest = 0;
    let mut rest: &[usize] = &Message::MAX_VARIANT_SIZES;
    while let [n, tail @ ..] = rest {
        if *n > largest {
            largest = *n;
        }
        rest = tail;
    }
    assert!(largest == Message::POSTCARD_MAX_SIZE);
};

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn varint_lengths_follow_leb128() {
        assert_eq!(varint_max_len(0), 1);
        assert_eq!(varint_max_len(127), 1);
        assert_eq!(varint_max_len(128), 2);
        assert_eq!(varint_max_len(16_383), 2);
        assert_eq!(varint_max_len(16_384), 3);
        assert_eq!(varint_max_len(u64::from(u16::MAX)), 3);
        assert_eq!(varint_max_len(u64::from(u32::MAX)), 5);
        assert_eq!(varint_max_len(u64::MAX), 10);
    }

    #[test]
    fn max_frame_is_the_state_chunk_bound() {
        // tag 1 + index 3 + total 3 + words 5 + len 1 + 32 × 5 + crc 5
        assert_eq!(StateChunk::POSTCARD_MAX_SIZE, 177);
        assert_eq!(Message::POSTCARD_MAX_SIZE, 178);
        assert_eq!(crate::MAX_FRAME, 178);
        assert_eq!(crate::MAX_COBS_FRAME, 184);
    }
}
