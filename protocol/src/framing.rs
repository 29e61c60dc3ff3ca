//! COBS framing with a CRC for byte links (UART, USB-CDC, SPI, pipes, pseudo-terminals).
//!
//! A frame on a byte link is the COBS encoding of one postcard-encoded [`Message`]
//! followed by the CRC-32 of those postcard bytes (little-endian, [`crate::crc32`]),
//! then one `0x00` delimiter:
//!
//! ```text
//! COBS( postcard(msg) ‖ crc32(postcard(msg)).to_le_bytes() ) ‖ 0x00
//! ```
//!
//! COBS removes every zero byte from the payload, so the delimiter marks frame ends
//! unambiguously and a receiver resynchronises after noise at the next `0x00`; the CRC
//! under the COBS layer means a frame whose bytes were flipped, dropped or inserted is
//! refused ([`DecodeError::BadCrc`]) instead of being decoded as some other valid
//! message. docs/PROTOCOL.md §7 gives the exact bytes with golden examples.
//!
//! After [`FrameReader::next_payload`] (or [`decode_cobs`]) has returned `Ok`, the bytes
//! are exactly what the sender encoded (up to the CRC's 2⁻³² miss rate); nothing here
//! panics on any input.

use crate::{Crc32, DecodeError, EncodeError, MAX_COBS_FRAME, MAX_FRAME, Message, decode, encode};

/// Bytes of the CRC carried under the COBS layer of every byte-link frame.
pub const CRC_LEN: usize = 4;

/// Encodes the postcard bytes `payload` as a byte-link frame into `buf`: COBS of
/// `payload ‖ crc32(payload)` (little-endian), then the `0x00` delimiter. Returns the
/// number of bytes written, delimiter included. A board's link layer uses this on the
/// bytes the control loop produced; [`encode_cobs`] does the same from a [`Message`].
///
/// # Errors
/// [`EncodeError::NotAMessage`] if `payload` is empty or over [`MAX_FRAME`] bytes (no
/// message of this protocol is); [`EncodeError::BufferTooSmall`] if `buf` cannot hold
/// the frame (`needed_at_most` = [`MAX_COBS_FRAME`], which always suffices).
pub fn encode_payload(payload: &[u8], buf: &mut [u8]) -> Result<usize, EncodeError> {
    if payload.is_empty() || payload.len() > MAX_FRAME {
        return Err(EncodeError::NotAMessage { len: payload.len() });
    }
    let needed = cobs_len(payload.len() + CRC_LEN) + 1;
    if buf.len() < needed {
        return Err(EncodeError::BufferTooSmall {
            needed_at_most: MAX_COBS_FRAME,
            got: buf.len(),
        });
    }
    let crc = crate::crc32(payload).to_le_bytes();
    let Some((body, _)) = buf.split_at_mut_checked(needed - 1) else {
        return Err(EncodeError::BufferTooSmall {
            needed_at_most: MAX_COBS_FRAME,
            got: buf.len(),
        });
    };
    let mut enc = cobs::CobsEncoder::new(body);
    let pushed = enc.push(payload).and_then(|()| enc.push(&crc));
    if pushed.is_err() {
        return Err(EncodeError::BufferTooSmall {
            needed_at_most: MAX_COBS_FRAME,
            got: buf.len(),
        });
    }
    let n = enc.finalize();
    match buf.get_mut(n) {
        Some(d) => *d = 0,
        None => {
            return Err(EncodeError::BufferTooSmall {
                needed_at_most: MAX_COBS_FRAME,
                got: buf.len(),
            });
        }
    }
    Ok(n + 1)
}

/// Worst-case COBS length of `n` bytes (one code byte per started 254-byte block).
const fn cobs_len(n: usize) -> usize {
    n + n.div_ceil(254) + if n == 0 { 1 } else { 0 }
}

/// Encodes `msg` as a byte-link frame into `buf` (see the module docs). Returns the
/// number of bytes written, delimiter included (at most [`MAX_COBS_FRAME`]).
///
/// # Errors
/// [`EncodeError::BufferTooSmall`] (with `needed_at_most` = [`MAX_COBS_FRAME`]).
pub fn encode_cobs(msg: &Message, buf: &mut [u8]) -> Result<usize, EncodeError> {
    let got = buf.len();
    let mut raw = [0u8; MAX_FRAME];
    let n = encode(msg, &mut raw)?;
    let payload = raw.get(..n).unwrap_or(&raw);
    encode_payload(payload, buf).map_err(|_| EncodeError::BufferTooSmall {
        needed_at_most: MAX_COBS_FRAME,
        got,
    })
}

/// Checks a COBS-decoded body: at least one byte before the CRC, and the CRC matches.
/// Returns the postcard bytes.
fn check_crc(body: &[u8]) -> Result<&[u8], DecodeError> {
    let Some(split) = body.len().checked_sub(CRC_LEN) else {
        return Err(DecodeError::BadCrc { len: body.len() });
    };
    let (payload, crc) = body.split_at(split);
    let mut want = [0u8; CRC_LEN];
    want.copy_from_slice(crc);
    let mut c = Crc32::new();
    c.update(payload);
    if payload.is_empty() || c.finish() != u32::from_le_bytes(want) {
        return Err(DecodeError::BadCrc { len: body.len() });
    }
    Ok(payload)
}

/// Decodes one complete byte-link frame in place (the buffer is overwritten with the
/// decoded bytes). A trailing `0x00` delimiter may be present; bytes after the first
/// `0x00` are ignored.
///
/// # Errors
/// [`DecodeError::Empty`] if there is nothing before the delimiter,
/// [`DecodeError::BadCobs`] if the bytes are not valid COBS, [`DecodeError::BadCrc`] if
/// the CRC does not match, otherwise any error of [`decode`] for the decoded bytes.
pub fn decode_cobs(frame: &mut [u8]) -> Result<Message, DecodeError> {
    let body_len = frame.iter().position(|&b| b == 0).unwrap_or(frame.len());
    let body = frame.get_mut(..body_len).unwrap_or(&mut []);
    if body.is_empty() {
        return Err(DecodeError::Empty);
    }
    let len = cobs::decode_in_place(body).map_err(|_| DecodeError::BadCobs { len: body_len })?;
    decode(check_crc(body.get(..len).unwrap_or(&[]))?)
}

/// Reassembles COBS frames from a byte stream fed in arbitrary pieces, without
/// allocation, into a buffer of `N` bytes (`N >= MAX_COBS_FRAME`, checked at compile
/// time).
///
/// Each complete frame yields one `Result<Message, DecodeError>`. Errors are not fatal:
/// after any error the reader continues with the next frame. A frame that overflows
/// the buffer is reported once as [`DecodeError::FrameTooLong`] and its remaining bytes
/// are dropped up to the next `0x00` (postcard's `CobsAccumulator` instead restarts in
/// the middle of the long frame, which can surface its tail as a bogus message; that is
/// why this reader is our own). Empty frames (a `0x00` right after a delimiter) are
/// skipped silently, so a sender may send `0x00` to flush a receiver.
///
/// ```
/// use protocol::{DefaultFrameReader, Message, encode_cobs, MAX_COBS_FRAME};
/// let mut wire = [0u8; MAX_COBS_FRAME];
/// let n = encode_cobs(&Message::Shutdown, &mut wire).unwrap();
/// let mut reader = DefaultFrameReader::new();
/// let (a, b) = wire[..n].split_at(1);
/// assert_eq!(reader.feed(a).count(), 0);
/// let got: Vec<_> = reader.feed(b).collect();
/// assert_eq!(got, [Ok(Message::Shutdown)]);
/// ```
#[derive(Debug, Clone)]
pub struct FrameReader<const N: usize> {
    buf: [u8; N],
    len: usize,
    skipping: bool,
}

/// A [`FrameReader`] of exactly [`MAX_COBS_FRAME`] bytes.
pub type DefaultFrameReader = FrameReader<MAX_COBS_FRAME>;

impl<const N: usize> Default for FrameReader<N> {
    fn default() -> Self {
        Self::new()
    }
}

impl<const N: usize> FrameReader<N> {
    /// An empty reader.
    pub const fn new() -> Self {
        const {
            assert!(
                N >= MAX_COBS_FRAME,
                "FrameReader<N> needs N >= MAX_COBS_FRAME to hold every frame"
            )
        };
        FrameReader {
            buf: [0; N],
            len: 0,
            skipping: false,
        }
    }

    /// Bytes of an incomplete frame held so far.
    pub const fn pending(&self) -> usize {
        self.len
    }

    /// Whether the reader is dropping the rest of an over-long frame.
    pub const fn is_skipping(&self) -> bool {
        self.skipping
    }

    /// Forgets any partial frame (e.g. after the link was re-opened).
    pub fn clear(&mut self) {
        self.len = 0;
        self.skipping = false;
    }

    /// Consumes bytes from the front of `input` up to and including the next complete
    /// frame and returns its result; returns `None` once `input` is used up (its
    /// remaining bytes are kept as the start of the next frame). `input` is advanced
    /// past everything consumed.
    pub fn next_frame(&mut self, input: &mut &[u8]) -> Option<Result<Message, DecodeError>> {
        self.next_payload(input).map(|r| r.and_then(decode))
    }

    /// As [`FrameReader::next_frame`], but returns the frame's verified postcard bytes
    /// (COBS decoded, CRC checked and removed) instead of decoding them: what a board's
    /// link layer hands to its control loop. The slice borrows the reader's buffer.
    ///
    /// # Errors
    /// (inside the `Some`) [`DecodeError::BadCobs`], [`DecodeError::BadCrc`] or
    /// [`DecodeError::FrameTooLong`]; the reader continues with the next frame.
    pub fn next_payload(&mut self, input: &mut &[u8]) -> Option<Result<&[u8], DecodeError>> {
        loop {
            if input.is_empty() {
                return None;
            }
            let zero = input.iter().position(|&b| b == 0);
            if self.skipping {
                match zero {
                    Some(p) => {
                        *input = input.get(p + 1..).unwrap_or(&[]);
                        self.skipping = false;
                        continue;
                    }
                    None => {
                        *input = &[];
                        return None;
                    }
                }
            }
            let (body, rest) = match zero {
                Some(p) => (input.get(..p).unwrap_or(&[]), input.get(p + 1..)),
                None => (*input, None),
            };
            let end = self.len + body.len();
            let Some(dst) = self.buf.get_mut(self.len..end) else {
                // Over-long frame: report once, drop the rest up to the delimiter.
                self.len = 0;
                match rest {
                    Some(rest) => *input = rest,
                    None => {
                        *input = &[];
                        self.skipping = true;
                    }
                }
                return Some(Err(DecodeError::FrameTooLong { capacity: N }));
            };
            dst.copy_from_slice(body);
            match rest {
                None => {
                    self.len = end;
                    *input = &[];
                    return None;
                }
                Some(rest) => {
                    *input = rest;
                    self.len = 0;
                    if end == 0 {
                        continue; // empty frame: a flush, not an error
                    }
                    let body = self.buf.get_mut(..end).unwrap_or(&mut []);
                    let Ok(len) = cobs::decode_in_place(body) else {
                        return Some(Err(DecodeError::BadCobs { len: end }));
                    };
                    return Some(check_crc(body.get(..len).unwrap_or(&[])));
                }
            }
        }
    }

    /// Feeds `input` and returns an iterator over the results of the frames it
    /// completes. Drain the iterator: bytes it has not reached when dropped are lost.
    pub fn feed<'r, 'a>(&'r mut self, input: &'a [u8]) -> Frames<'r, 'a, N> {
        Frames {
            reader: self,
            input,
        }
    }
}

/// Iterator returned by [`FrameReader::feed`].
#[derive(Debug)]
pub struct Frames<'r, 'a, const N: usize> {
    reader: &'r mut FrameReader<N>,
    input: &'a [u8],
}

impl<const N: usize> Frames<'_, '_, N> {
    /// Input bytes not consumed yet.
    pub fn remaining(&self) -> usize {
        self.input.len()
    }
}

impl<const N: usize> Iterator for Frames<'_, '_, N> {
    type Item = Result<Message, DecodeError>;

    fn next(&mut self) -> Option<Self::Item> {
        self.reader.next_frame(&mut self.input)
    }
}

#[cfg(test)]
mod tests {
    extern crate std;
    use std::vec::Vec;

    use super::*;
    use crate::{Fault, FaultCode};

    fn fault(detail: u32) -> Message {
        Message::Fault(Fault {
            code: FaultCode::NotReady,
            tick: 0,
            detail,
        })
    }

    fn cobs_of(msg: &Message) -> Vec<u8> {
        let mut buf = [0u8; MAX_COBS_FRAME];
        let n = encode_cobs(msg, &mut buf).unwrap();
        buf[..n].to_vec()
    }

    #[test]
    fn cobs_frame_has_no_inner_zero_and_ends_with_one() {
        let f = cobs_of(&fault(0));
        assert_eq!(f.last(), Some(&0));
        assert!(!f[..f.len() - 1].contains(&0));
    }

    #[test]
    fn byte_by_byte_feeding_yields_every_frame() {
        let mut stream = Vec::new();
        for d in 0..5 {
            stream.extend(cobs_of(&fault(d)));
        }
        let mut reader = DefaultFrameReader::new();
        let mut got = Vec::new();
        for b in &stream {
            got.extend(reader.feed(core::slice::from_ref(b)));
        }
        let want: Vec<_> = (0..5).map(|d| Ok(fault(d))).collect();
        assert_eq!(got, want);
        assert_eq!(reader.pending(), 0);
    }

    #[test]
    fn empty_frames_are_skipped_silently() {
        let mut stream = std::vec![0u8, 0, 0];
        stream.extend(cobs_of(&Message::Shutdown));
        stream.push(0);
        let mut reader = DefaultFrameReader::new();
        let got: Vec<_> = reader.feed(&stream).collect();
        assert_eq!(got, [Ok(Message::Shutdown)]);
    }

    #[test]
    fn oversized_frame_is_reported_once_and_skipped() {
        let mut stream = cobs_of(&fault(1));
        // 400 non-zero bytes (a long garbage "frame"), fed in 3 pieces below.
        stream.extend(core::iter::repeat_n(0x55u8, 400));
        stream.push(0);
        stream.extend(cobs_of(&fault(2)));
        let mut reader = DefaultFrameReader::new();
        let mut got = Vec::new();
        for piece in stream.chunks(150) {
            got.extend(reader.feed(piece));
        }
        assert_eq!(
            got,
            [
                Ok(fault(1)),
                Err(DecodeError::FrameTooLong {
                    capacity: MAX_COBS_FRAME
                }),
                Ok(fault(2))
            ]
        );
    }

    #[test]
    fn oversized_frame_completed_in_one_piece_is_reported() {
        let mut stream = std::vec![0x55u8; MAX_COBS_FRAME + 1];
        stream.push(0);
        stream.extend(cobs_of(&Message::Shutdown));
        let mut reader = DefaultFrameReader::new();
        let got: Vec<_> = reader.feed(&stream).collect();
        assert_eq!(
            got,
            [
                Err(DecodeError::FrameTooLong {
                    capacity: MAX_COBS_FRAME
                }),
                Ok(Message::Shutdown)
            ]
        );
        assert!(!reader.is_skipping());
    }

    /// Why `FrameReader` is not postcard's `CobsAccumulator`: when a long frame
    /// overflows the accumulator in a piece without a delimiter, the accumulator keeps
    /// the rest of that piece as a new frame, so the tail of a garbage frame can come
    /// out as a message. The CRC does not help against that when the tail is a
    /// complete frame (a frame that lost its delimiter, or noise in front of a
    /// frame): our reader drops everything up to the next delimiter instead.
    #[test]
    fn long_frame_tail_is_not_surfaced_as_a_message() {
        use postcard::accumulator::{CobsAccumulator, FeedResult};
        // The tail: a whole valid frame of ours without its delimiter,
        // COBS(08 ‖ crc32(08)) = 06 08 bf 67 d9 dc.
        let frame = cobs_of(&Message::Shutdown);
        assert_eq!(frame, [0x06, 0x08, 0xbf, 0x67, 0xd9, 0xdc, 0x00]);
        let tail = &frame[..frame.len() - 1];
        let mut fresh = DefaultFrameReader::new();
        let alone: Vec<_> = fresh.feed(&frame).collect();
        assert_eq!(alone, [Ok(Message::Shutdown)], "the tail alone is a frame");

        // A garbage frame whose last bytes happen to be that tail, overflowing a
        // 16-byte accumulator in its first piece (postcard ignores the CRC bytes
        // after the message, so they make no difference to it).
        let mut garbage = std::vec![0x55u8; 16];
        garbage.extend(tail);
        let (first, second) = garbage.split_at(17);
        let mut acc = CobsAccumulator::<16>::new();
        let mut surfaced = Vec::new();
        for piece in [first, second, &[0u8][..]] {
            let mut window = piece;
            while !window.is_empty() {
                window = match acc.feed::<Message>(window) {
                    FeedResult::Consumed => break,
                    FeedResult::OverFull(rest) | FeedResult::DeserError(rest) => rest,
                    FeedResult::Success { data, remaining } => {
                        surfaced.push(data);
                        remaining
                    }
                };
            }
        }
        assert_eq!(surfaced, [Message::Shutdown], "postcard's accumulator flaw");

        // The same shape against our reader: the first piece overflows it, the tail
        // (a valid frame, CRC and all) is dropped with the rest of the long frame.
        let mut long = std::vec![0x55u8; MAX_COBS_FRAME];
        long.extend(tail);
        let (first, second) = long.split_at(MAX_COBS_FRAME + 1);
        let mut reader = DefaultFrameReader::new();
        let mut got: Vec<_> = reader.feed(first).collect();
        assert!(reader.is_skipping());
        got.extend(reader.feed(second));
        got.extend(reader.feed(&[0]));
        assert_eq!(
            got,
            [Err(DecodeError::FrameTooLong {
                capacity: MAX_COBS_FRAME
            })]
        );
        assert!(!reader.is_skipping());
        // And the next frame arrives.
        let next: Vec<_> = reader.feed(&frame).collect();
        assert_eq!(next, [Ok(Message::Shutdown)]);
    }

    #[test]
    fn a_corrupted_crc_or_payload_is_bad_crc() {
        // 09 06 00 07 ‖ crc: a zero inside, so two COBS code bytes.
        let good = cobs_of(&fault(7));
        let body = good.len() - 1;
        let mut codes = Vec::new();
        let mut p = 0;
        while p < body {
            codes.push(p);
            p += usize::from(good[p]);
        }
        assert_eq!(codes.len(), 2);
        for i in 0..body {
            let mut f = good.clone();
            // Flip the top bit: never makes a zero of a non-zero byte; a code byte of
            // this short frame then points past its end (BadCobs), a data byte differs
            // in one bit (BadCrc).
            f[i] ^= 0x80;
            let want = if codes.contains(&i) {
                DecodeError::BadCobs { len: body }
            } else {
                DecodeError::BadCrc { len: body - 1 }
            };
            let got: Vec<_> = DefaultFrameReader::new().feed(&f).collect();
            assert_eq!(got, [Err(want)], "byte {i}");
            assert_eq!(decode_cobs(&mut f), Err(want), "byte {i}");
        }
        // Shutdown with its CRC's lowest bit flipped: valid COBS, 5 decoded bytes.
        let mut f = std::vec![0x06u8, 0x08, 0xbe, 0x67, 0xd9, 0xdc, 0x00];
        assert_eq!(decode_cobs(&mut f), Err(DecodeError::BadCrc { len: 5 }));
    }

    #[test]
    fn a_frame_too_short_for_a_crc_or_without_payload_is_bad_crc() {
        // COBS of 1..=4 bytes: no room for a payload byte and a CRC.
        for body in [&[0x02u8, 0x08][..], &[0x05, 0x08, 0x01, 0x02, 0x03]] {
            let mut f = body.to_vec();
            f.push(0);
            let n = body.len() - 1;
            assert_eq!(
                DefaultFrameReader::new().feed(&f).collect::<Vec<_>>(),
                [Err(DecodeError::BadCrc { len: n })],
                "{body:02x?}"
            );
            assert_eq!(decode_cobs(&mut f), Err(DecodeError::BadCrc { len: n }));
        }
        // An empty payload with its (correct) CRC 00 00 00 00: refused all the same,
        // and never framed by us.
        let mut buf = [0x01u8, 0x01, 0x01, 0x01, 0x01, 0x00];
        assert_eq!(decode_cobs(&mut buf), Err(DecodeError::BadCrc { len: 4 }));
        assert_eq!(
            encode_payload(&[], &mut [0u8; 16]),
            Err(EncodeError::NotAMessage { len: 0 })
        );
    }

    #[test]
    fn next_payload_returns_exactly_the_postcard_bytes() {
        let msgs = [fault(3), Message::Shutdown, fault(u32::MAX)];
        let mut stream = Vec::new();
        for m in &msgs {
            stream.extend(cobs_of(m));
        }
        let mut reader = DefaultFrameReader::new();
        let mut input = &stream[..];
        for m in &msgs {
            let mut raw = [0u8; MAX_FRAME];
            let n = encode(m, &mut raw).unwrap();
            let got = reader.next_payload(&mut input);
            assert_eq!(got, Some(Ok(&raw[..n])));
        }
        assert!(input.is_empty());
        assert_eq!(reader.next_payload(&mut input), None);
        // encode_payload and encode_cobs agree.
        let mut raw = [0u8; MAX_FRAME];
        let n = encode(&fault(3), &mut raw).unwrap();
        let mut a = [0u8; MAX_COBS_FRAME];
        let k = encode_payload(&raw[..n], &mut a).unwrap();
        assert_eq!(a[..k], cobs_of(&fault(3)));
    }

    #[test]
    fn encode_payload_refuses_over_max_frame_and_small_buffers() {
        let mut big = [0u8; 4 * MAX_COBS_FRAME];
        assert_eq!(
            encode_payload(&[0x55; MAX_FRAME + 1], &mut big),
            Err(EncodeError::NotAMessage { len: MAX_FRAME + 1 })
        );
        // MAX_FRAME bytes fit MAX_COBS_FRAME exactly, one byte less does not.
        assert_eq!(
            encode_payload(&[0x55; MAX_FRAME], &mut big),
            Ok(MAX_COBS_FRAME)
        );
        let mut exact = [0u8; MAX_COBS_FRAME];
        assert_eq!(
            encode_payload(&[0x55; MAX_FRAME], &mut exact),
            Ok(MAX_COBS_FRAME)
        );
        assert_eq!(
            encode_payload(&[0x55; MAX_FRAME], &mut exact[..MAX_COBS_FRAME - 1]),
            Err(EncodeError::BufferTooSmall {
                needed_at_most: MAX_COBS_FRAME,
                got: MAX_COBS_FRAME - 1
            })
        );
        // The frame of a MAX_FRAME payload reads back through a reader of exactly
        // MAX_COBS_FRAME bytes.
        let got = DefaultFrameReader::new()
            .next_payload(&mut &exact[..])
            .map(|r| r.map(<[u8]>::to_vec));
        assert_eq!(got, Some(Ok(std::vec![0x55u8; MAX_FRAME])));
    }

    #[test]
    fn bad_cobs_is_reported_and_reader_recovers() {
        // Code byte 0x05 promises 4 more bytes, only 1 follows before the delimiter.
        let mut stream = std::vec![0x05u8, 0x01, 0x00];
        stream.extend(cobs_of(&Message::Shutdown));
        let mut reader = DefaultFrameReader::new();
        let got: Vec<_> = reader.feed(&stream).collect();
        assert_eq!(
            got,
            [Err(DecodeError::BadCobs { len: 2 }), Ok(Message::Shutdown)]
        );
    }

    #[test]
    fn decode_cobs_accepts_frame_with_or_without_delimiter() {
        let mut f = cobs_of(&fault(9));
        assert_eq!(decode_cobs(&mut f.clone()), Ok(fault(9)));
        f.pop();
        assert_eq!(decode_cobs(&mut f), Ok(fault(9)));
        assert_eq!(decode_cobs(&mut [0u8]), Err(DecodeError::Empty));
        assert_eq!(decode_cobs(&mut []), Err(DecodeError::Empty));
    }

    #[test]
    fn encode_cobs_reports_cobs_bound() {
        let mut buf = [0u8; 2];
        assert_eq!(
            encode_cobs(&fault(u32::MAX), &mut buf),
            Err(crate::EncodeError::BufferTooSmall {
                needed_at_most: MAX_COBS_FRAME,
                got: 2
            })
        );
    }
}
