//! MAX_FRAME is a proven bound: the largest possible instance of every variant encodes
//! to exactly its computed per-variant bound, and none exceeds MAX_FRAME.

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
use protocol::*;

#[test]
fn largest_instance_of_every_variant_meets_its_bound_exactly() {
    let msgs = largest_messages();
    assert_eq!(msgs.len(), Message::VARIANT_COUNT as usize);
    for (i, msg) in msgs.iter().enumerate() {
        assert_eq!(msg.tag() as usize, i, "largest_messages out of wire order");
        let n = enc(msg).len();
        assert_eq!(
            n,
            Message::MAX_VARIANT_SIZES[i],
            "{}: the bound is not tight (or not safe)",
            msg.name()
        );
        assert!(n <= MAX_FRAME, "{} exceeds MAX_FRAME", msg.name());
        // Under 254 bytes COBS adds exactly one byte: postcard + CRC + code + delimiter.
        assert_eq!(enc_cobs(msg).len(), n + CRC_LEN + 2, "{}", msg.name());
        assert!(enc_cobs(msg).len() <= MAX_COBS_FRAME);
        assert_eq!(decode(&enc(msg)).as_ref(), Ok(msg));
    }
    let largest = msgs.iter().map(|m| enc(m).len()).max();
    assert_eq!(
        largest,
        Some(MAX_FRAME),
        "MAX_FRAME is reached by some variant"
    );
    let largest_cobs = msgs.iter().map(|m| enc_cobs(m).len()).max();
    assert_eq!(
        largest_cobs,
        Some(MAX_COBS_FRAME),
        "MAX_COBS_FRAME is reached by some variant"
    );
}

#[test]
fn max_cobs_frame_is_max_frame_with_crc_cobs_and_delimiter() {
    assert_eq!(MAX_COBS_FRAME, MAX_FRAME + CRC_LEN + 1 + 1);
    assert_eq!(MAX_COBS_FRAME, 184);
}

#[test]
fn encode_payload_refuses_a_payload_over_max_frame() {
    let mut buf = [0u8; 1024];
    for len in [MAX_FRAME + 1, MAX_FRAME + 100, 300, 1000] {
        let payload = vec![0x55u8; len];
        assert!(
            matches!(
                encode_payload(&payload, &mut buf),
                Err(EncodeError::NotAMessage { .. })
            ),
            "{len}-byte payload"
        );
    }
    // The largest message's postcard bytes fit exactly MAX_COBS_FRAME.
    let chunk = enc(&largest_messages()[5]);
    assert_eq!(chunk.len(), MAX_FRAME);
    let mut exact = [0u8; MAX_COBS_FRAME];
    assert_eq!(encode_payload(&chunk, &mut exact), Ok(MAX_COBS_FRAME));
    assert_eq!(exact.to_vec(), enc_cobs(&largest_messages()[5]));
    assert!(encode_payload(&chunk, &mut exact[..MAX_COBS_FRAME - 1]).is_err());
}

#[test]
fn per_variant_bounds_are_as_documented() {
    // docs/PROTOCOL.md lists these; keep them in sync.
    assert_eq!(
        Message::MAX_VARIANT_SIZES,
        [158, 18, 98, 48, 4, 178, 7, 11, 1, 12]
    );
}

#[test]
fn buffer_of_max_frame_minus_one_is_too_small_for_the_largest() {
    let chunk = &largest_messages()[5];
    let mut buf = [0u8; MAX_FRAME - 1];
    assert_eq!(
        encode(chunk, &mut buf),
        Err(EncodeError::BufferTooSmall {
            needed_at_most: MAX_FRAME,
            got: MAX_FRAME - 1
        })
    );
    let mut cbuf = [0u8; MAX_COBS_FRAME - 1];
    assert_eq!(
        encode_cobs(chunk, &mut cbuf),
        Err(EncodeError::BufferTooSmall {
            needed_at_most: MAX_COBS_FRAME,
            got: MAX_COBS_FRAME - 1
        })
    );
}
