//! Golden bytes: the exact wire encoding of one instance of every variant, the schema id
//! and the size bounds. If one of these tests fails, the wire format changed: bump
//! `PROTOCOL_VERSION` or `SCHEMA` deliberately, update `docs/PROTOCOL.md`, then these
//! literals, then regenerate the fuzz corpus with
//! `PROTOCOL_WRITE_CORPUS=1 cargo test -p protocol --test golden`.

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

use std::path::PathBuf;

use common::*;
use protocol::*;

/// Hex of the postcard encoding of `common::golden_messages()`, in the same order.
const GOLDEN: [(&str, &str); 10] = [
    (
        "hello",
        "00 01 89 8d ca ae 0c ab 93 9e ab b4 24 06 9a 99 99 3e cd cc cc 3d 00 00 00 00 \
         cd cc cc 3d 00 01 01 00 9a 99 99 3e 00 01 00 00 80 3e 00 00 00 00 00 00 00 00 \
         80 3f 00 00 80 3e 00 00 80 3f 00 00 80 3f 00 00 80 3f 00 00 00 00 00 00 80 3c \
         00 00 00 00 05 03 06 04 00 02 07 01 0a d7 a3 3c 6f 12 83 3a 00 00 00 3f 00 00 \
         c0 40 00 00 00 40 00 00 80 3c 00 00 40 41 9a 99 99 3e cd cc cc 3d 0a d7 a3 3c \
         00 00 40 40 00 00 00 00 00 00 00 00 2a",
    ),
    ("hello_ack", "01 01 89 8d ca ae 0c 01 ac 02 0a"),
    (
        "sensor",
        "02 e8 07 04 01 00 00 01 04 00 00 80 3f 00 00 00 3f 00 00 80 3e 00 00 00 3e \
         02 00 00 00 00 00 00 40 3f 01 00 00 80 3f",
    ),
    (
        "motor",
        "03 e8 07 05 03 66 66 66 3f cd cc cc 3d 00 00 00 3f 03 ff 00 01 ff 01 02 02 \
         00 00 80 3e 00 00 40 3f",
    ),
    ("state_read", "04 03"),
    (
        "state_chunk",
        "05 01 02 28 08 20 21 22 23 24 25 26 27 c9 d8 ba 25",
    ),
    ("state_ack", "06 01 02"),
    ("reset", "07 ef fd b6 f5 0d"),
    ("shutdown", "08"),
    ("fault", "09 01 e9 07 e8 07"),
];

/// Byte-link frames (`COBS(postcard ‖ crc32 LE) ‖ 00`, delimiter included) of three of
/// them, as printed in docs/PROTOCOL.md §7. Cross-checked outside Rust (Python's
/// `zlib.crc32` and a hand-written COBS encoder over the `GOLDEN` bytes above).
const GOLDEN_COBS: [(&str, &str); 3] = [
    (
        "hello",
        "01 16 01 89 8d ca ae 0c ab 93 9e ab b4 24 06 9a 99 99 3e cd cc cc 3d 01 01 01 \
         05 cd cc cc 3d 03 01 01 05 9a 99 99 3e 02 01 01 03 80 3e 01 01 01 01 01 01 01 \
         03 80 3f 01 03 80 3e 01 03 80 3f 01 03 80 3f 01 03 80 3f 01 01 01 01 01 03 80 \
         3c 01 01 01 05 05 03 06 04 0c 02 07 01 0a d7 a3 3c 6f 12 83 3a 01 01 02 3f 01 \
         03 c0 40 01 01 02 40 01 03 80 3c 01 0f 40 41 9a 99 99 3e cd cc cc 3d 0a d7 a3 \
         3c 01 03 40 40 01 01 01 01 01 01 01 06 2a ad d0 be 65 00",
    ),
    (
        "sensor",
        "06 02 e8 07 04 01 01 03 01 04 01 03 80 3f 01 01 02 3f 01 03 80 3e 01 01 03 3e \
         02 01 01 01 01 01 04 40 3f 01 01 07 80 3f 8c be 45 53 00",
    ),
    ("shutdown", "06 08 bf 67 d9 dc 00"),
];

/// The CRC-32 of the postcard bytes of the `GOLDEN_COBS` messages (zlib's `crc32`).
const GOLDEN_CRC: [(&str, u32); 3] = [
    ("hello", 0x65be_d0ad),
    ("sensor", 0x5345_be8c),
    ("shutdown", 0xdcd9_67bf),
];

fn unhex(s: &str) -> Vec<u8> {
    s.split_whitespace()
        .map(|h| u8::from_str_radix(h, 16).expect("golden literal is hex"))
        .collect()
}

fn golden_message(name: &str) -> Message {
    golden_messages()
        .into_iter()
        .find(|(n, _)| *n == name)
        .map(|(_, m)| m)
        .expect("named golden message exists")
}

#[test]
fn golden_constants_are_pinned() {
    assert_eq!(PROTOCOL_VERSION, 1);
    assert_eq!(SCHEMA_ID, 0xc5d2_8689, "SCHEMA text changed");
    assert_eq!(MAX_FRAME, 178);
    assert_eq!(MAX_COBS_FRAME, 184);
    assert_eq!(CRC_LEN, 4);
    assert_eq!(
        (MAX_BUMP, MAX_RANGE, MAX_LIGHT, MAX_EXTRA),
        (8, 12, 4, 4),
        "sensor capacities"
    );
    assert_eq!(
        (MAX_OUTPUTS, MAX_CRITICS, MAX_GATE, CHUNK_WORDS),
        (4, 3, 4, 32),
        "telemetry and chunk capacities"
    );
}

#[test]
fn golden_list_covers_every_variant_in_wire_order() {
    let msgs = golden_messages();
    assert_eq!(msgs.len(), Message::VARIANT_COUNT as usize);
    for (i, ((name, msg), (gname, _))) in msgs.iter().zip(GOLDEN.iter()).enumerate() {
        assert_eq!(msg.tag() as usize, i, "{name} out of order");
        assert_eq!(name, gname);
    }
}

#[test]
fn golden_bytes_of_every_variant_are_pinned() {
    for ((name, msg), (_, hex)) in golden_messages().iter().zip(GOLDEN.iter()) {
        let want = unhex(hex);
        assert_eq!(enc(msg), want, "encoding of {name} changed");
        assert_eq!(
            decode(&want).as_ref(),
            Ok(msg),
            "decoding of {name} changed"
        );
    }
}

#[test]
fn golden_cobs_frames_are_pinned() {
    for (name, hex) in GOLDEN_COBS {
        let want = unhex(hex);
        let msg = golden_message(name);
        assert_eq!(enc_cobs(&msg), want, "COBS framing of {name} changed");
        let mut reader = DefaultFrameReader::new();
        let got: Vec<_> = reader.feed(&want).collect();
        assert_eq!(got, [Ok(msg)]);
    }
}

/// COBS decoding written out naively (code byte, run, implied zero), independent of the
/// crate's `cobs` dependency.
fn naive_uncobs(frame: &[u8]) -> Vec<u8> {
    let body = frame
        .strip_suffix(&[0])
        .expect("frame ends with its delimiter");
    assert!(!body.contains(&0), "no zero inside a frame");
    let mut out = Vec::new();
    let mut i = 0;
    while i < body.len() {
        let code = usize::from(body[i]);
        out.extend(&body[i + 1..i + code]);
        i += code;
        if code != 0xff && i < body.len() {
            out.push(0);
        }
    }
    out
}

#[test]
fn golden_cobs_frames_are_postcard_and_its_crc() {
    for ((name, hex), (cname, crc)) in GOLDEN_COBS.iter().zip(GOLDEN_CRC) {
        assert_eq!(*name, cname);
        let body = naive_uncobs(&unhex(hex));
        let postcard = enc(&golden_message(name));
        assert_eq!(body.len(), postcard.len() + CRC_LEN, "{name}");
        assert_eq!(&body[..postcard.len()], &postcard[..], "{name}");
        assert_eq!(&body[postcard.len()..], crc.to_le_bytes(), "{name}");
        assert_eq!(crc32(&postcard), crc, "{name}");
        // A frame of fewer than 254 bytes is always 2 bytes longer than its body.
        assert_eq!(unhex(hex).len(), body.len() + 2, "{name}");
    }
}

#[test]
fn golden_cobs_payload_is_the_postcard_bytes() {
    for (name, hex) in GOLDEN_COBS {
        let frame = unhex(hex);
        let mut reader = DefaultFrameReader::new();
        let mut input = &frame[..];
        let got = reader
            .next_payload(&mut input)
            .map(|r| r.map(<[u8]>::to_vec));
        assert_eq!(got, Some(Ok(enc(&golden_message(name)))), "{name}");
        assert!(input.is_empty());
    }
}

#[test]
fn golden_state_chunk_crc_covers_the_whole_state() {
    let Message::StateChunk(chunk) = golden_message("state_chunk") else {
        panic!("state_chunk golden is a StateChunk");
    };
    assert_eq!(chunk.crc, crc32_words(&golden_state()));
    assert_eq!(chunk.validate_for(40), Ok(()));
    assert_eq!(chunk.data.as_slice(), &golden_state()[32..40]);
}

fn corpus_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("fuzz/corpus/decode")
}

/// The committed fuzz seed corpus holds exactly the golden frames (plain `.bin` and
/// COBS `.cobs`). With `PROTOCOL_WRITE_CORPUS=1` the files are (re)written instead.
#[test]
fn fuzz_corpus_holds_the_golden_frames() {
    let dir = corpus_dir();
    let write = std::env::var_os("PROTOCOL_WRITE_CORPUS").is_some();
    if write {
        std::fs::create_dir_all(&dir).expect("create corpus dir");
    }
    for (name, msg) in golden_messages() {
        for (ext, bytes) in [("bin", enc(&msg)), ("cobs", enc_cobs(&msg))] {
            let path = dir.join(format!("{name}.{ext}"));
            if write {
                std::fs::write(&path, &bytes).expect("write corpus file");
            } else {
                let on_disk = std::fs::read(&path).unwrap_or_else(|e| {
                    panic!(
                        "{}: {e}; regenerate with PROTOCOL_WRITE_CORPUS=1",
                        path.display()
                    )
                });
                assert_eq!(on_disk, bytes, "{} is stale", path.display());
            }
        }
    }
}
