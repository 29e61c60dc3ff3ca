//! Worst-case encoded sizes, computed at compile time from postcard's rules.

use heapless::Vec;

use crate::message::{
    Combine, ControllerConfig, ControllerKind, CriticConfig, Fault, FaultCode, GateRule, Hello,
    HelloAck, Message, ModuleTraining, MotorCommand, SensorFrame, SignalMerge, StateChunk,
    Telemetry,
};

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

const fn max(a: usize, b: usize) -> usize {
    if a > b { a } else { b }
}

/// The largest number of bytes postcard can produce for a value of this type.
///
/// Postcard's worst cases: `u8`/`i8`/`bool` 1, `f32` 4, varint `u16` 3, `u32` 5,
/// `u64` 10, `Option<T>` 1 + `T`, `heapless::Vec<T, N>` varint(N) + N × `T`,
/// enum = varint(largest variant index) + largest variant.
pub trait MaxEncodedSize {
    /// The bound, in bytes.
    const MAX_ENCODED_SIZE: usize;
}

macro_rules! prim {
    ($($t:ty => $n:expr),+ $(,)?) => {
        $(impl MaxEncodedSize for $t { const MAX_ENCODED_SIZE: usize = $n; })+
    };
}

prim! {
    bool => 1,
    u8 => 1,
    i8 => 1,
    f32 => 4,
    u16 => varint_max_len(u16::MAX as u64),
    u32 => varint_max_len(u32::MAX as u64),
    u64 => varint_max_len(u64::MAX),
}

impl<T: MaxEncodedSize> MaxEncodedSize for Option<T> {
    const MAX_ENCODED_SIZE: usize = 1 + T::MAX_ENCODED_SIZE;
}

impl<T: MaxEncodedSize, const N: usize> MaxEncodedSize for Vec<T, N> {
    const MAX_ENCODED_SIZE: usize = varint_max_len(N as u64) + N * T::MAX_ENCODED_SIZE;
}

macro_rules! unit_enum {
    ($($t:ty),+) => {
        $(impl MaxEncodedSize for $t {
            const MAX_ENCODED_SIZE: usize = varint_max_len((<$t>::ALL.len() - 1) as u64);
        })+
    };
}

unit_enum!(
    ControllerKind,
    ModuleTraining,
    GateRule,
    Combine,
    SignalMerge,
    FaultCode
);

/// Sums the bounds of the listed field types.
macro_rules! sum {
    ($($t:ty),+ $(,)?) => { 0 $(+ <$t as MaxEncodedSize>::MAX_ENCODED_SIZE)+ };
}

impl MaxEncodedSize for Hello {
    const MAX_ENCODED_SIZE: usize = sum!(u16, u32, u64, ControllerKind, ControllerConfig, u64);
}

impl MaxEncodedSize for HelloAck {
    const MAX_ENCODED_SIZE: usize = sum!(u16, u32, ControllerKind, u32, u16);
}

impl MaxEncodedSize for ControllerConfig {
    const MAX_ENCODED_SIZE: usize = sum!(
        f32,
        f32,
        f32,
        f32,
        bool,
        bool,
        ModuleTraining,
        GateRule,
        f32,
        CriticConfig
    );
}

impl MaxEncodedSize for CriticConfig {
    const MAX_ENCODED_SIZE: usize = sum!(Combine, Combine, f32, f32, SignalMerge);
}

impl MaxEncodedSize for SensorFrame {
    const MAX_ENCODED_SIZE: usize = sum!(
        u32,
        Vec<bool, { crate::MAX_BUMP }>,
        Vec<f32, { crate::MAX_RANGE }>,
        Vec<f32, { crate::MAX_LIGHT }>,
        Vec<f32, { crate::MAX_EXTRA }>,
    );
}

impl MaxEncodedSize for MotorCommand {
    const MAX_ENCODED_SIZE: usize = sum!(u32, u8, Telemetry);
}

impl MaxEncodedSize for Telemetry {
    const MAX_ENCODED_SIZE: usize = sum!(
        Vec<f32, { crate::MAX_OUTPUTS }>,
        Vec<i8, { crate::MAX_CRITICS }>,
        i8,
        Option<u8>,
        Vec<f32, { crate::MAX_GATE }>,
    );
}

impl MaxEncodedSize for StateChunk {
    const MAX_ENCODED_SIZE: usize = sum!(u16, u16, u32, Vec<u32, { crate::CHUNK_WORDS }>, u32);
}

impl MaxEncodedSize for Fault {
    const MAX_ENCODED_SIZE: usize = sum!(FaultCode, u32, u32);
}

impl Message {
    /// Worst-case encoded size of each variant, indexed by wire variant index
    /// (tag included).
    pub const MAX_VARIANT_SIZES: [usize; Message::VARIANT_COUNT as usize] = {
        let tag = varint_max_len((Message::VARIANT_COUNT - 1) as u64);
        [
            tag + sum!(Hello),
            tag + sum!(HelloAck),
            tag + sum!(SensorFrame),
            tag + sum!(MotorCommand),
            tag + sum!(u16),
            tag + sum!(StateChunk),
            tag + sum!(u16, u16),
            tag + sum!(u64),
            tag,
            tag + sum!(Fault),
        ]
    };
}

impl MaxEncodedSize for Message {
    const MAX_ENCODED_SIZE: usize = {
        let mut m = 0;
        let mut i = 0;
        while i < Message::MAX_VARIANT_SIZES.len() {
            m = max(m, Message::MAX_VARIANT_SIZES[i]);
            i += 1;
        }
        m
    };
}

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
        assert_eq!(varint_max_len(u16::MAX as u64), 3);
        assert_eq!(varint_max_len(u32::MAX as u64), 5);
        assert_eq!(varint_max_len(u64::MAX), 10);
    }

    #[test]
    fn max_frame_is_the_state_chunk_bound() {
        // tag 1 + index 3 + total 3 + words 5 + len 1 + 32 × 5 + crc 5
        assert_eq!(StateChunk::MAX_ENCODED_SIZE, 177);
        assert_eq!(Message::MAX_ENCODED_SIZE, 178);
        assert_eq!(crate::MAX_FRAME, 178);
        assert_eq!(crate::MAX_COBS_FRAME, 184);
    }
}
