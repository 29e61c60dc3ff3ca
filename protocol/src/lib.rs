#![no_std]
#![forbid(unsafe_code)]
#![warn(missing_docs)]
#![doc = include_str!("../README.md")]

mod codec;
mod crc;
mod framing;
mod handshake;
mod message;
mod schema;
mod size;
mod state;

pub use codec::{DecodeError, EncodeError, InvalidKind, decode, encode};
pub use crc::{Crc32, crc32, crc32_words};
pub use framing::{
    CRC_LEN, DefaultFrameReader, FrameReader, Frames, decode_cobs, encode_cobs, encode_payload,
};
pub use handshake::HandshakeError;
pub use message::{
    Combine, ControllerConfig, ControllerKind, CriticConfig, CriticMode, Fault, FaultCode,
    FieldCritic, GateRule, Hello, HelloAck, Message, ModuleTraining, MotorCommand, NO_MOVE,
    Profile, RobustCritic, SensorFrame, SignalMerge, StateChunk, Telemetry, UnknownName,
};
pub use schema::{SCHEMA, SCHEMA_ID, fnv1a32};
pub use size::{MaxSize, varint_max_len};
pub use state::{ChunkError, chunk_len, state_chunks};

/// Version of the wire protocol. Both sides send it in the handshake and refuse a peer
/// with a different one ([`Hello::check`], [`HelloAck::check`]).
pub const PROTOCOL_VERSION: u16 = 1;

/// Capacity of [`SensorFrame::bump`] (bump / tactile sensors).
pub const MAX_BUMP: usize = 8;
/// Capacity of [`SensorFrame::range`] (range finders).
pub const MAX_RANGE: usize = 12;
/// Capacity of [`SensorFrame::light`] (light sensors).
pub const MAX_LIGHT: usize = 4;
/// Capacity of [`SensorFrame::extra`] (extra input channels; channel 0 = go-signal).
pub const MAX_EXTRA: usize = 4;
/// Capacity of [`Telemetry::search`] (binary motor outputs / search vector length).
pub const MAX_OUTPUTS: usize = 4;
/// Capacity of [`Telemetry::reinforcement`] (one per critic: touch, range, light).
pub const MAX_CRITICS: usize = 3;
/// Capacity of [`Telemetry::gate`] (gating-network outputs of ME / MERGe).
pub const MAX_GATE: usize = 4;
/// Words of controller state carried by one [`StateChunk`].
pub const CHUNK_WORDS: usize = 32;

/// Proven upper bound, in bytes, of any postcard-encoded [`Message`].
///
/// It is computed at compile time by postcard's own [`MaxSize`], derived on every message
/// type; a test encodes the largest possible instance of every variant
/// and checks that it is exactly the per-variant bound, and that none exceeds this.
/// A buffer of `MAX_FRAME` bytes always suffices for [`encode`].
pub const MAX_FRAME: usize = <Message as MaxSize>::POSTCARD_MAX_SIZE;

/// Upper bound, in bytes, of a byte-link frame of a [`Message`] (COBS of the postcard
/// bytes and their [`CRC_LEN`]-byte CRC, plus the `0x00` delimiter):
/// `n + ceil(n / 254) + 1` with `n = MAX_FRAME + CRC_LEN`. A buffer of this size always
/// suffices for [`encode_cobs`], and a [`FrameReader`] needs at least this capacity.
pub const MAX_COBS_FRAME: usize = (MAX_FRAME + CRC_LEN) + (MAX_FRAME + CRC_LEN).div_ceil(254) + 1;
