//! The fuzz oracle, shared by the cargo-fuzz target (`fuzz_targets/decode.rs`) and the
//! stable test over the seed corpus (`protocol/tests/fuzz_corpus.rs`).
//!
//! For any input it asserts (a panic is a finding):
//! - `decode` returns; if it accepts, the message re-encodes within `MAX_FRAME`, the
//!   re-encoding is never longer than the input (postcard accepts over-long varints but
//!   never emits them) and identical to it when of the same length, and re-decoding
//!   gives the same bytes again;
//! - `decode_cobs` and a `FrameReader` fed the input in pieces return; every message
//!   they accept passes the same re-encoding check, and its COBS frame reads back;
//! - the reader never holds more than its capacity;
//! - every payload `FrameReader::next_payload` accepts (its CRC matched) is non-empty,
//!   and, if it is no longer than `MAX_FRAME`, `encode_payload` frames it again into a
//!   frame that reads back as the same bytes.

use protocol::{
    DefaultFrameReader, MAX_COBS_FRAME, MAX_FRAME, Message, decode, decode_cobs, encode,
    encode_cobs, encode_payload,
};

fn reencode(msg: &Message, buf: &mut [u8; MAX_FRAME]) -> usize {
    encode(msg, buf).expect("a decoded message re-encodes within MAX_FRAME")
}

fn check_accepted(msg: &Message) {
    let mut a = [0u8; MAX_FRAME];
    let n = reencode(msg, &mut a);
    let again = decode(&a[..n]).expect("a canonical encoding decodes");
    let mut b = [0u8; MAX_FRAME];
    let m = reencode(&again, &mut b);
    assert_eq!(a[..n], b[..m], "encode(decode(encode(m))) == encode(m)");

    let mut c = [0u8; MAX_COBS_FRAME];
    let k = encode_cobs(msg, &mut c).expect("COBS frame fits MAX_COBS_FRAME");
    let mut reader = DefaultFrameReader::new();
    let mut frames = reader.feed(&c[..k]);
    let back = frames
        .next()
        .expect("one frame")
        .expect("own COBS frame reads back");
    assert!(frames.next().is_none(), "exactly one frame");
    let mut d = [0u8; MAX_FRAME];
    let j = reencode(&back, &mut d);
    assert_eq!(a[..n], d[..j], "COBS round trip preserves the message");
}

/// Runs every check on `data`.
pub fn check(data: &[u8]) {
    if let Ok(msg) = decode(data) {
        let mut a = [0u8; MAX_FRAME];
        let n = reencode(&msg, &mut a);
        assert!(n <= data.len(), "canonical re-encoding is never longer");
        if n == data.len() {
            assert_eq!(&a[..n], data, "same length means same bytes");
        }
        check_accepted(&msg);
    }

    let mut copy = [0u8; 512];
    let len = data.len().min(copy.len());
    copy[..len].copy_from_slice(&data[..len]);
    if let Ok(msg) = decode_cobs(&mut copy[..len]) {
        check_accepted(&msg);
    }

    // Feed the reader in pieces whose sizes come from the data itself.
    let mut reader = DefaultFrameReader::new();
    let mut rest = data;
    let mut step = 0usize;
    while !rest.is_empty() {
        let size = 1 + (rest[0] as usize + step) % 64;
        let (piece, tail) = rest.split_at(size.min(rest.len()));
        for msg in reader.feed(piece).flatten() {
            check_accepted(&msg);
        }
        assert!(reader.pending() <= MAX_COBS_FRAME);
        rest = tail;
        step += 7;
    }

    // The same bytes through `next_payload` in one piece.
    let mut reader = DefaultFrameReader::new();
    let mut input = data;
    while let Some(got) = reader.next_payload(&mut input) {
        let Ok(payload) = got else { continue };
        assert!(!payload.is_empty(), "an accepted payload has bytes");
        if payload.len() <= MAX_FRAME {
            let mut f = [0u8; MAX_COBS_FRAME];
            let n = encode_payload(payload, &mut f).expect("a MAX_FRAME payload frames");
            let mut again = DefaultFrameReader::new();
            let back = again.next_payload(&mut &f[..n]);
            assert_eq!(back, Some(Ok(payload)), "payload re-frames to itself");
        }
    }
}
