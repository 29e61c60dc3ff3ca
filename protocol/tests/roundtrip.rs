//! Property tests: round trips, arbitrary input never panics, truncation is always an
//! error, COBS streams survive arbitrary splitting and corruption, and the CRC under the
//! COBS layer keeps any bit flip or truncation from being decoded as a message.

// Test code may panic and cast freely: the panic contract (`[workspace.lints]`,
// protocol/README.md "Panic contract") is for library code.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing,
    clippy::cast_possible_truncation,
    clippy::cast_sign_loss,
    clippy::cast_possible_wrap,
    clippy::cast_precision_loss,
    clippy::cast_lossless
)]

mod common;

use common::*;
use proptest::prelude::*;
use protocol::*;

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    /// With finite floats, decode(encode(m)) == m for every variant.
    #[test]
    fn every_message_round_trips(msg in arb_message(finite_f32())) {
        let bytes = enc(&msg);
        prop_assert_eq!(decode(&bytes), Ok(msg));
    }

    /// With any float bits (NaN payloads, ±inf), decoding preserves every bit: the
    /// re-encoding is byte-identical, and every float matches by `to_bits`.
    #[test]
    fn any_float_bits_survive_round_trip(msg in arb_message(any_bits_f32())) {
        let bytes = enc(&msg);
        let back = decode(&bytes).expect("encoded message decodes");
        prop_assert_eq!(enc(&back), bytes);
        if let (Message::Sensor(a), Message::Sensor(b)) = (&msg, &back) {
            let bits = |v: &[f32]| v.iter().map(|f| f.to_bits()).collect::<Vec<_>>();
            prop_assert_eq!(bits(&a.range), bits(&b.range));
            prop_assert_eq!(bits(&a.light), bits(&b.light));
            prop_assert_eq!(bits(&a.extra), bits(&b.extra));
        }
    }

    /// Every encoded message is within its variant's proven bound.
    #[test]
    fn encoded_size_is_within_variant_bound(msg in arb_message(any_bits_f32())) {
        let bytes = enc(&msg);
        prop_assert!(bytes.len() <= Message::MAX_VARIANT_SIZES[msg.tag() as usize]);
        prop_assert!(bytes.len() <= MAX_FRAME);
        prop_assert_eq!(bytes[0], msg.tag());
        prop_assert!(enc_cobs(&msg).len() <= MAX_COBS_FRAME);
    }

    /// Every strict prefix of a valid frame is an error, never a (wrong) message:
    /// `Empty` for length 0, `Truncated` for the others. This is guaranteed, not
    /// probable: postcard reads sequentially, so decoding a prefix follows the full
    /// decode until it needs a byte past the end, and since the full decode consumes
    /// every byte (trailing bytes are refused) that byte is always needed.
    #[test]
    fn every_truncation_is_an_error(msg in arb_message(any_bits_f32())) {
        let bytes = enc(&msg);
        prop_assert_eq!(decode(&bytes[..0]), Err(DecodeError::Empty));
        for cut in 1..bytes.len() {
            prop_assert_eq!(
                decode(&bytes[..cut]),
                Err(DecodeError::Truncated { len: cut }),
                "prefix of {} of {} bytes", cut, bytes.len()
            );
        }
    }

    /// Appending any bytes to a valid frame is `TrailingBytes` with the exact count.
    #[test]
    fn appended_bytes_are_trailing_bytes(
        msg in arb_message(finite_f32()),
        extra in proptest::collection::vec(any::<u8>(), 1..8),
    ) {
        let mut bytes = enc(&msg);
        bytes.extend(&extra);
        let got = decode(&bytes);
        if bytes.len() > MAX_FRAME {
            prop_assert_eq!(got, Err(DecodeError::TooLong { len: bytes.len(), max: MAX_FRAME }));
        } else {
            prop_assert_eq!(got, Err(DecodeError::TrailingBytes { extra: extra.len() }));
        }
    }

    /// Random bytes never panic `decode`; whatever decodes re-encodes canonically
    /// (never longer than the input, identical when the same length).
    #[test]
    fn random_bytes_never_panic_decode(bytes in proptest::collection::vec(any::<u8>(), 0..256)) {
        if let Ok(msg) = decode(&bytes) {
            let again = enc(&msg);
            prop_assert!(again.len() <= bytes.len());
            if again.len() == bytes.len() {
                prop_assert_eq!(&again, &bytes);
            }
            prop_assert_eq!(enc(&decode(&again).expect("canonical decodes")), again);
        }
    }

    /// Random bytes that start with a valid tag (to get past the first check more
    /// often) never panic either.
    #[test]
    fn random_bodies_never_panic_decode(
        tag in 0u8..10,
        body in proptest::collection::vec(any::<u8>(), 0..200),
    ) {
        let mut bytes = vec![tag];
        bytes.extend(body);
        let _ = decode(&bytes);
    }

    /// Random bytes fed in random pieces never panic the COBS reader, and it never
    /// buffers more than its capacity.
    #[test]
    fn random_bytes_never_panic_frame_reader(
        bytes in proptest::collection::vec(any::<u8>(), 0..1024),
        cuts in proptest::collection::vec(1usize..300, 1..8),
    ) {
        let mut reader = DefaultFrameReader::new();
        let mut rest = &bytes[..];
        let mut i = 0;
        while !rest.is_empty() {
            let n = cuts[i % cuts.len()].min(rest.len());
            let (piece, tail) = rest.split_at(n);
            for msg in reader.feed(piece).flatten() {
                // Anything accepted is a real message: it re-encodes and decodes.
                prop_assert_eq!(decode(&enc(&msg)).map(|m| enc(&m)), Ok(enc(&msg)));
            }
            prop_assert!(reader.pending() <= MAX_COBS_FRAME);
            rest = tail;
            i += 1;
        }
        let mut copy = bytes.clone();
        let _ = decode_cobs(&mut copy);
    }

    /// A stream of COBS frames split at arbitrary points yields exactly the messages.
    #[test]
    fn cobs_stream_survives_any_split(
        msgs in proptest::collection::vec(arb_message(finite_f32()), 1..12),
        cuts in proptest::collection::vec(1usize..64, 1..8),
    ) {
        let stream: Vec<u8> = msgs.iter().flat_map(enc_cobs).collect();
        let mut reader = DefaultFrameReader::new();
        let mut got = Vec::new();
        let mut rest = &stream[..];
        let mut i = 0;
        while !rest.is_empty() {
            let n = cuts[i % cuts.len()].min(rest.len());
            let (piece, tail) = rest.split_at(n);
            got.extend(reader.feed(piece));
            rest = tail;
            i += 1;
        }
        let want: Vec<_> = msgs.into_iter().map(Ok).collect();
        prop_assert_eq!(got, want);
        prop_assert_eq!(reader.pending(), 0);
    }

    /// Corrupting one byte of the first frame in a stream loses at most that frame and
    /// the next one (if the delimiter was hit, the two merge); every later frame arrives
    /// intact.
    #[test]
    fn cobs_reader_resyncs_after_corruption(
        msgs in proptest::collection::vec(arb_message(finite_f32()), 3..8),
        pos in any::<prop::sample::Index>(),
        value in any::<u8>(),
    ) {
        let frames: Vec<Vec<u8>> = msgs.iter().map(enc_cobs).collect();
        let mut stream: Vec<u8> = frames.concat();
        // Corrupt a byte inside the first frame only.
        let p = pos.index(frames[0].len());
        stream[p] = value;
        let mut reader = DefaultFrameReader::new();
        let got: Vec<_> = reader.feed(&stream).collect();
        // Frames 2.. are never touched by a corruption in frame 0.
        let tail: Vec<_> = msgs[2..].iter().cloned().map(Ok).collect();
        prop_assert!(got.len() >= tail.len());
        prop_assert_eq!(&got[got.len() - tail.len()..], &tail[..]);
    }

    /// Random bit flips anywhere in a stream of frames (delimiters included): the reader
    /// yields exactly the messages of the frames no flip touched (a frame is also lost
    /// when the delimiter in front of it was flipped, as it merged with the one before),
    /// in order, and an error for everything else; never a message that was not sent.
    #[test]
    fn bit_flips_never_yield_a_message_that_was_not_sent(
        msgs in proptest::collection::vec(arb_message(any_bits_f32()), 1..8),
        flips in proptest::collection::vec((any::<prop::sample::Index>(), 0u8..8), 1..6),
        cuts in proptest::collection::vec(1usize..64, 1..6),
    ) {
        let frames: Vec<Vec<u8>> = msgs.iter().map(enc_cobs).collect();
        let clean: Vec<u8> = frames.concat();
        let mut stream = clean.clone();
        for (pos, bit) in &flips {
            stream[pos.index(clean.len())] ^= 1 << bit;
        }
        // A closing delimiter, in case the last one was flipped.
        stream.push(0);
        let touched = |range: core::ops::Range<usize>| range.into_iter().any(|i| stream[i] != clean[i]);
        let mut start = 0;
        let mut intact = Vec::new();
        for (i, f) in frames.iter().enumerate() {
            let end = start + f.len();
            let front = if start == 0 { 0 } else { start - 1 };
            if !touched(front..end) {
                intact.push(msgs[i].clone());
            }
            start = end;
        }
        let mut reader = DefaultFrameReader::new();
        let mut got = Vec::new();
        let mut rest = &stream[..];
        let mut i = 0;
        while !rest.is_empty() {
            let n = cuts[i % cuts.len()].min(rest.len());
            let (piece, tail) = rest.split_at(n);
            got.extend(reader.feed(piece));
            rest = tail;
            i += 1;
        }
        let delivered: Vec<Message> = got.iter().filter_map(|r| r.clone().ok()).collect();
        // Compare encodings: NaN payloads make `Message: PartialEq` unusable here.
        let bytes = |ms: &[Message]| ms.iter().map(enc).collect::<Vec<_>>();
        prop_assert_eq!(bytes(&delivered), bytes(&intact));
        for r in &got {
            if let Err(e) = r {
                prop_assert!(
                    matches!(
                        e,
                        DecodeError::BadCrc { .. }
                            | DecodeError::BadCobs { .. }
                            | DecodeError::FrameTooLong { .. }
                    ),
                    "{:?}", e
                );
            }
        }
        prop_assert_eq!(reader.pending(), 0);
    }

    /// Any strict prefix of a frame, closed by a delimiter, is never a message.
    #[test]
    fn truncated_cobs_frames_are_never_messages(msg in arb_message(any_bits_f32())) {
        let frame = enc_cobs(&msg);
        for cut in 0..frame.len() - 1 {
            let mut f = frame[..cut].to_vec();
            f.push(0);
            let got: Vec<_> = DefaultFrameReader::new().feed(&f).collect();
            prop_assert!(got.iter().all(Result::is_err), "prefix of {}: {:?}", cut, got);
            prop_assert!(decode_cobs(&mut f).is_err());
        }
    }
}

#[test]
fn golden_messages_round_trip_through_cobs_reader() {
    let stream: Vec<u8> = golden_messages()
        .iter()
        .flat_map(|(_, m)| enc_cobs(m))
        .collect();
    let mut reader = DefaultFrameReader::new();
    let got: Vec<_> = reader.feed(&stream).collect();
    let want: Vec<_> = golden_messages().into_iter().map(|(_, m)| Ok(m)).collect();
    assert_eq!(got, want);
}

/// The frames of every golden message, with their names.
fn golden_frames() -> Vec<(&'static str, Vec<u8>)> {
    golden_messages()
        .into_iter()
        .map(|(n, m)| (n, enc_cobs(&m)))
        .collect()
}

/// Feeds `bytes` and a closing delimiter to a fresh reader; returns every result.
fn read_all(bytes: &[u8]) -> Vec<Result<Message, DecodeError>> {
    let mut reader = DefaultFrameReader::new();
    let mut got: Vec<_> = reader.feed(bytes).collect();
    got.extend(reader.feed(&[0]));
    got
}

/// Exhaustive: every single bit flip anywhere in every golden frame (delimiter
/// included) is refused. A flip that makes a zero splits the frame in two, a flip of the
/// delimiter merges it with the closing `0x00` fed after it; either way every piece is
/// `BadCrc` or `BadCobs`, never a message.
#[test]
fn every_single_bit_flip_of_every_golden_frame_is_refused() {
    let (mut crc, mut cobs, mut split) = (0, 0, 0);
    for (name, frame) in golden_frames() {
        for i in 0..frame.len() {
            for bit in 0..8 {
                let mut f = frame.clone();
                f[i] ^= 1 << bit;
                let got = read_all(&f);
                assert!(
                    !got.is_empty(),
                    "{name} byte {i} bit {bit}: nothing reported"
                );
                if f[..f.len() - 1].contains(&0) {
                    split += 1;
                }
                for r in &got {
                    match r {
                        Err(DecodeError::BadCrc { .. }) => crc += 1,
                        Err(DecodeError::BadCobs { .. }) => cobs += 1,
                        other => panic!("{name} byte {i} bit {bit}: {other:?}"),
                    }
                }
                let mut copy = f.clone();
                assert!(
                    decode_cobs(&mut copy).is_err(),
                    "{name} byte {i} bit {bit}: decode_cobs accepted it"
                );
            }
        }
    }
    // Every kind of outcome occurs (the test is not vacuous).
    assert!(crc > 0 && cobs > 0 && split > 0, "{crc} {cobs} {split}");
}

/// Exhaustive: every strict prefix of every golden frame, closed by a delimiter, is
/// refused (the empty prefix is a flush: nothing at all).
#[test]
fn every_truncation_of_every_golden_frame_is_refused() {
    for (name, frame) in golden_frames() {
        let body = &frame[..frame.len() - 1];
        assert_eq!(
            read_all(body).len(),
            1,
            "{name}: the whole body is one frame"
        );
        assert!(read_all(&body[..0]).is_empty());
        for cut in 1..body.len() {
            let got = read_all(&body[..cut]);
            assert_eq!(got.len(), 1, "{name} cut {cut}");
            assert!(
                matches!(
                    got[0],
                    Err(DecodeError::BadCrc { .. } | DecodeError::BadCobs { .. })
                ),
                "{name} cut {cut}: {:?}",
                got[0]
            );
        }
    }
}

/// A frame cut short and followed by the next frame (its delimiter lost): the merged
/// frame is refused, the frame after it arrives.
#[test]
fn a_frame_that_lost_its_delimiter_takes_only_the_next_frame_with_it() {
    let frames = golden_frames();
    for w in frames.windows(3) {
        let mut stream = w[0].1[..w[0].1.len() - 1].to_vec();
        stream.extend(&w[1].1);
        stream.extend(&w[2].1);
        let got = read_all(&stream);
        assert_eq!(got.len(), 2, "{} + {}", w[0].0, w[1].0);
        assert!(got[0].is_err());
        assert_eq!(got[1], Ok(golden_message_named(w[2].0)));
    }
}

fn golden_message_named(name: &str) -> Message {
    golden_messages()
        .into_iter()
        .find(|(n, _)| *n == name)
        .map(|(_, m)| m)
        .expect("named golden message")
}
