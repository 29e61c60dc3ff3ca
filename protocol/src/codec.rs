//! `encode` / `decode` of one [`Message`] in a caller buffer.

use core::fmt;

use serde::Deserialize;

use crate::{Fault, FaultCode, MAX_FRAME, Message};

/// Why [`encode`] (or [`crate::encode_cobs`]) failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EncodeError {
    /// The output buffer is too small for this message. `needed_at_most` is a size that
    /// always suffices ([`MAX_FRAME`], or [`crate::MAX_COBS_FRAME`] for COBS), `got`
    /// the length of the buffer passed.
    BufferTooSmall {
        /// A buffer of this many bytes fits every message.
        needed_at_most: usize,
        /// The length of the buffer that was passed.
        got: usize,
    },
    /// Postcard reported an error other than a full buffer. This cannot happen with
    /// the types of this crate; it exists so that no error is lost or turned into a
    /// panic.
    Serializer,
    /// (Byte link) The bytes to frame are empty or longer than [`MAX_FRAME`]: no
    /// message of this protocol is, so no receiver would accept the frame.
    NotAMessage {
        /// Their length.
        len: usize,
    },
}

impl fmt::Display for EncodeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            EncodeError::BufferTooSmall {
                needed_at_most,
                got,
            } => write!(
                f,
                "encode buffer too small: got {got} bytes, {needed_at_most} bytes always suffice"
            ),
            EncodeError::Serializer => f.write_str("postcard serializer error"),
            EncodeError::NotAMessage { len } => write!(
                f,
                "{len} bytes are no message of this protocol (1 to {MAX_FRAME} bytes); not framed"
            ),
        }
    }
}

impl core::error::Error for EncodeError {}

/// What kind of value was invalid, in [`DecodeError::InvalidValue`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum InvalidKind {
    /// A `bool` byte other than `0x00` / `0x01`.
    Bool,
    /// An `Option` tag byte other than `0x00` / `0x01`.
    OptionTag,
    /// A nested enum's variant index out of range (e.g. `ControllerKind` 13), or a list
    /// longer than its capacity (e.g. 13 range readings). Postcard reports both alike.
    VariantOrLength,
}

impl fmt::Display for InvalidKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            InvalidKind::Bool => "a bool byte that is not 0 or 1",
            InvalidKind::OptionTag => "an Option tag that is not 0 or 1",
            InvalidKind::VariantOrLength => {
                "an enum variant index out of range or a list longer than its capacity"
            }
        })
    }
}

/// Why [`decode`], [`crate::decode_cobs`] or a [`crate::FrameReader`] refused a frame.
///
/// `offset` fields count the bytes (of the decoded, un-COBSed frame) the decoder had
/// consumed when it detected the problem: the faulty value is the one that ends there.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum DecodeError {
    /// The frame has no bytes.
    Empty,
    /// The frame is longer than [`MAX_FRAME`], so it is no message of this protocol
    /// (checked before decoding).
    TooLong {
        /// Length of the frame.
        len: usize,
        /// [`MAX_FRAME`].
        max: usize,
    },
    /// The first varint is not a [`Message`] variant index (`0..Message::VARIANT_COUNT`).
    UnknownMessage(u32),
    /// The frame ends in the middle of a message.
    Truncated {
        /// Length of the frame.
        len: usize,
    },
    /// A varint with more bytes than its type allows, or whose value overflows it.
    BadVarint {
        /// Bytes consumed when detected.
        offset: usize,
    },
    /// A value outside its type's range.
    InvalidValue {
        /// Bytes consumed when detected.
        offset: usize,
        /// What was invalid.
        kind: InvalidKind,
    },
    /// A complete message was decoded but bytes remain.
    TrailingBytes {
        /// Number of bytes after the message.
        extra: usize,
    },
    /// (COBS) The frame is not valid COBS.
    BadCobs {
        /// Length of the COBS frame (without delimiter).
        len: usize,
    },
    /// (COBS) A frame overflowed the [`crate::FrameReader`]'s buffer; its bytes are
    /// dropped up to the next `0x00` delimiter.
    FrameTooLong {
        /// The reader's capacity in bytes.
        capacity: usize,
    },
    /// (Byte link) The CRC-32 under the COBS layer does not match the frame's bytes, or
    /// the decoded frame is too short to carry one: the frame was corrupted on the way
    /// and is dropped.
    BadCrc {
        /// Length of the COBS-decoded frame (postcard bytes + CRC).
        len: usize,
    },
}

impl DecodeError {
    /// The [`FaultCode`] to report this error to the peer with: always
    /// [`FaultCode::BadFrame`].
    pub const fn fault_code(&self) -> FaultCode {
        FaultCode::BadFrame
    }

    /// A number for the kind of error, for [`Fault::detail`]: 1 `Empty`, 2 `TooLong`,
    /// 3 `UnknownMessage`, 4 `Truncated`, 5 `BadVarint`, 6 `InvalidValue`,
    /// 7 `TrailingBytes`, 8 `BadCobs`, 9 `FrameTooLong`, 10 `BadCrc`.
    pub const fn fault_detail(&self) -> u32 {
        match self {
            DecodeError::Empty => 1,
            DecodeError::TooLong { .. } => 2,
            DecodeError::UnknownMessage(_) => 3,
            DecodeError::Truncated { .. } => 4,
            DecodeError::BadVarint { .. } => 5,
            DecodeError::InvalidValue { .. } => 6,
            DecodeError::TrailingBytes { .. } => 7,
            DecodeError::BadCobs { .. } => 8,
            DecodeError::FrameTooLong { .. } => 9,
            DecodeError::BadCrc { .. } => 10,
        }
    }

    /// The [`Fault`] that reports this error; `tick` is the last tick the reporter
    /// processed.
    pub const fn fault(&self, tick: u32) -> Fault {
        Fault::new(FaultCode::BadFrame, tick, self.fault_detail())
    }
}

impl fmt::Display for DecodeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            DecodeError::Empty => f.write_str("empty frame"),
            DecodeError::TooLong { len, max } => {
                write!(f, "frame of {len} bytes is longer than the maximum {max}")
            }
            DecodeError::UnknownMessage(tag) => write!(
                f,
                "unknown message variant index {tag} (known: 0..{})",
                Message::VARIANT_COUNT
            ),
            DecodeError::Truncated { len } => {
                write!(f, "frame of {len} bytes ends in the middle of a message")
            }
            DecodeError::BadVarint { offset } => {
                write!(f, "malformed varint ending at byte {offset}")
            }
            DecodeError::InvalidValue { offset, kind } => {
                write!(f, "invalid value ending at byte {offset}: {kind}")
            }
            DecodeError::TrailingBytes { extra } => {
                write!(f, "{extra} trailing bytes after a complete message")
            }
            DecodeError::BadCobs { len } => write!(f, "COBS frame of {len} bytes is malformed"),
            DecodeError::FrameTooLong { capacity } => write!(
                f,
                "COBS frame longer than the reader's {capacity}-byte buffer; skipped to the next delimiter"
            ),
            DecodeError::BadCrc { len } => write!(
                f,
                "frame of {len} decoded bytes fails its CRC-32 (corrupted on the link); dropped"
            ),
        }
    }
}

impl core::error::Error for DecodeError {}

/// Encodes `msg` into `buf` with postcard, returning the number of bytes written
/// (at most [`MAX_FRAME`]).
///
/// # Errors
/// [`EncodeError::BufferTooSmall`] if `buf` cannot hold this message (a buffer of
/// [`MAX_FRAME`] bytes always can).
pub fn encode(msg: &Message, buf: &mut [u8]) -> Result<usize, EncodeError> {
    let got = buf.len();
    match postcard::to_slice(msg, buf) {
        Ok(used) => Ok(used.len()),
        Err(e) => Err(map_encode_error(e, MAX_FRAME, got)),
    }
}

pub(crate) fn map_encode_error(
    e: postcard::Error,
    needed_at_most: usize,
    got: usize,
) -> EncodeError {
    match e {
        postcard::Error::SerializeBufferFull => EncodeError::BufferTooSmall {
            needed_at_most,
            got,
        },
        _ => EncodeError::Serializer,
    }
}

/// Reads the LEB128 varint `u32` at the start of `bytes` with postcard's rules
/// (at most 5 bytes, the 5th at most `0x0F`).
fn leading_varint_u32(bytes: &[u8]) -> Result<u32, DecodeError> {
    let mut value: u32 = 0;
    for (i, &b) in bytes.iter().take(5).enumerate() {
        value |= u32::from(b & 0x7F) << (7 * i);
        if b & 0x80 == 0 {
            if i == 4 && b > 0x0F {
                return Err(DecodeError::BadVarint { offset: i + 1 });
            }
            return Ok(value);
        }
    }
    if bytes.len() < 5 {
        Err(DecodeError::Truncated { len: bytes.len() })
    } else {
        Err(DecodeError::BadVarint { offset: 5 })
    }
}

/// Decodes exactly one [`Message`] from `bytes` (a whole frame, no COBS).
///
/// No panic, no allocation ([panic contract](crate#panic-contract)). The whole frame
/// must be consumed.
///
/// # Errors
/// In the order checked: [`DecodeError::Empty`]; [`DecodeError::TooLong`] if
/// `bytes.len() > MAX_FRAME`; [`DecodeError::UnknownMessage`] (or `Truncated` /
/// `BadVarint` of the tag); then any error of the body: `Truncated` (every strict prefix
/// of a valid frame gives this), `BadVarint`, `InvalidValue`; finally
/// [`DecodeError::TrailingBytes`].
pub fn decode(bytes: &[u8]) -> Result<Message, DecodeError> {
    if bytes.is_empty() {
        return Err(DecodeError::Empty);
    }
    if bytes.len() > MAX_FRAME {
        return Err(DecodeError::TooLong {
            len: bytes.len(),
            max: MAX_FRAME,
        });
    }
    let tag = leading_varint_u32(bytes)?;
    if tag >= Message::VARIANT_COUNT {
        return Err(DecodeError::UnknownMessage(tag));
    }
    let mut de = postcard::Deserializer::from_bytes(bytes);
    let result = Message::deserialize(&mut de);
    let remaining = de.finalize().map_or(0, |rest| rest.len());
    let offset = bytes.len().saturating_sub(remaining);
    match result {
        Ok(msg) if remaining == 0 => Ok(msg),
        Ok(_) => Err(DecodeError::TrailingBytes { extra: remaining }),
        Err(e) => Err(match e {
            postcard::Error::DeserializeUnexpectedEnd => {
                DecodeError::Truncated { len: bytes.len() }
            }
            postcard::Error::DeserializeBadVarint => DecodeError::BadVarint { offset },
            postcard::Error::DeserializeBadBool => DecodeError::InvalidValue {
                offset,
                kind: InvalidKind::Bool,
            },
            postcard::Error::DeserializeBadOption => DecodeError::InvalidValue {
                offset,
                kind: InvalidKind::OptionTag,
            },
            _ => DecodeError::InvalidValue {
                offset,
                kind: InvalidKind::VariantOrLength,
            },
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn empty_input_is_empty_error() {
        assert_eq!(decode(&[]), Err(DecodeError::Empty));
    }

    #[test]
    fn shutdown_is_one_byte() {
        let mut buf = [0u8; 4];
        assert_eq!(encode(&Message::Shutdown, &mut buf), Ok(1));
        assert_eq!(buf[0], 8);
        assert_eq!(decode(&[8]), Ok(Message::Shutdown));
    }

    #[test]
    fn unknown_tag_is_reported_with_its_value() {
        assert_eq!(decode(&[10]), Err(DecodeError::UnknownMessage(10)));
        assert_eq!(decode(&[0x80, 0x01]), Err(DecodeError::UnknownMessage(128)));
        assert_eq!(
            decode(&[0xFF, 0xFF, 0xFF, 0xFF, 0x0F]),
            Err(DecodeError::UnknownMessage(u32::MAX))
        );
    }

    #[test]
    fn bad_tag_varint_is_reported() {
        assert_eq!(
            decode(&[0xFF, 0xFF, 0xFF, 0xFF, 0x10]),
            Err(DecodeError::BadVarint { offset: 5 })
        );
        assert_eq!(
            decode(&[0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0x00]),
            Err(DecodeError::BadVarint { offset: 5 })
        );
        assert_eq!(decode(&[0x80]), Err(DecodeError::Truncated { len: 1 }));
    }

    #[test]
    fn non_canonical_tag_is_accepted_like_postcard() {
        // 0x88 0x00 is a two-byte varint for 8 (Shutdown); postcard accepts it.
        assert_eq!(decode(&[0x88, 0x00]), Ok(Message::Shutdown));
    }

    #[test]
    fn trailing_bytes_are_an_error() {
        assert_eq!(
            decode(&[8, 0, 0]),
            Err(DecodeError::TrailingBytes { extra: 2 })
        );
    }

    #[test]
    fn too_long_input_is_refused_before_decoding() {
        let bytes = [8u8; MAX_FRAME + 1];
        assert_eq!(
            decode(&bytes),
            Err(DecodeError::TooLong {
                len: MAX_FRAME + 1,
                max: MAX_FRAME
            })
        );
    }

    #[test]
    fn nested_enum_out_of_range_is_invalid_value() {
        // Fault { code: 8 (no such FaultCode), .. }
        assert_eq!(
            decode(&[9, 8, 0, 0]),
            Err(DecodeError::InvalidValue {
                offset: 2,
                kind: InvalidKind::VariantOrLength
            })
        );
    }

    #[test]
    fn bad_bool_and_option_tag_are_named() {
        // Sensor, tick 0, bump len 1, bump[0] = 2
        assert_eq!(
            decode(&[2, 0, 1, 2, 0, 0, 0]),
            Err(DecodeError::InvalidValue {
                offset: 4,
                kind: InvalidKind::Bool
            })
        );
        // Motor, tick 0, motor 0, search [], reinf [], signal 0, module tag 2
        assert_eq!(
            decode(&[3, 0, 0, 0, 0, 0, 2, 0]),
            Err(DecodeError::InvalidValue {
                offset: 7,
                kind: InvalidKind::OptionTag
            })
        );
    }

    #[test]
    fn list_over_capacity_is_invalid_value() {
        // Sensor, tick 0, bump len 9 (capacity 8), 9 × false, then empty lists
        let mut f = [0u8; 16];
        f[0] = 2;
        f[2] = 9;
        let n = 3 + 9 + 3;
        assert_eq!(
            decode(&f[..n]),
            Err(DecodeError::InvalidValue {
                offset: 12,
                kind: InvalidKind::VariantOrLength
            })
        );
    }

    #[test]
    fn buffer_too_small_reports_sizes() {
        let msg = Message::Fault(Fault {
            code: FaultCode::BadState,
            tick: u32::MAX,
            detail: 7,
        });
        let mut buf = [0u8; 3];
        assert_eq!(
            encode(&msg, &mut buf),
            Err(EncodeError::BufferTooSmall {
                needed_at_most: MAX_FRAME,
                got: 3
            })
        );
    }

    #[test]
    fn errors_display_what_differs() {
        extern crate std;
        use std::string::ToString;
        assert_eq!(
            DecodeError::UnknownMessage(42).to_string(),
            "unknown message variant index 42 (known: 0..10)"
        );
        assert_eq!(
            EncodeError::BufferTooSmall {
                needed_at_most: 178,
                got: 3
            }
            .to_string(),
            "encode buffer too small: got 3 bytes, 178 bytes always suffice"
        );
        assert!(
            DecodeError::InvalidValue {
                offset: 3,
                kind: InvalidKind::Bool
            }
            .to_string()
            .contains("bool")
        );
    }
}
