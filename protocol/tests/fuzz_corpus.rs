//! Runs the fuzz target's oracle (`fuzz/check.rs`) on stable over the committed seed
//! corpus, over every prefix and single-byte mutation of each seed, and over the
//! concatenated COBS seeds, so the fuzz logic is exercised in every `cargo test`.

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

#[path = "../fuzz/check.rs"]
mod check;

use std::path::PathBuf;

fn corpus() -> Vec<(String, Vec<u8>)> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("fuzz/corpus/decode");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.expect("corpus entry").path())
        .collect();
    files.sort();
    files
        .into_iter()
        .map(|p| {
            let name = p
                .file_name()
                .expect("file name")
                .to_string_lossy()
                .into_owned();
            (name, std::fs::read(&p).expect("read corpus file"))
        })
        .collect()
}

#[test]
fn fuzz_oracle_passes_on_every_seed() {
    let seeds = corpus();
    assert_eq!(seeds.len(), 20, "10 plain + 10 COBS golden frames");
    for (name, bytes) in &seeds {
        check::check(bytes);
        if name.ends_with(".bin") {
            assert!(protocol::decode(bytes).is_ok(), "{name} is a valid frame");
        } else {
            let mut copy = bytes.clone();
            assert!(
                protocol::decode_cobs(&mut copy).is_ok(),
                "{name} is a valid COBS frame"
            );
        }
    }
}

/// Also: no strict prefix of a COBS seed without its last body byte, and no change of
/// one of its bytes, is accepted by `decode_cobs` (the CRC under the COBS layer).
#[test]
fn fuzz_oracle_passes_on_prefixes_and_mutations_of_seeds() {
    for (name, bytes) in corpus() {
        let cobs = name.ends_with(".cobs");
        for cut in 0..bytes.len() {
            check::check(&bytes[..cut]);
            // `bytes[..len - 1]` is the whole body: a frame without its delimiter.
            if cobs && cut + 1 < bytes.len() {
                let mut copy = bytes[..cut].to_vec();
                assert!(
                    protocol::decode_cobs(&mut copy).is_err(),
                    "{name} cut {cut}"
                );
            }
        }
        for i in 0..bytes.len() {
            for v in [0x00, 0x01, 0x7f, 0x80, 0xff, bytes[i] ^ 0x01] {
                let mut m = bytes.clone();
                m[i] = v;
                check::check(&m);
                if cobs && v != bytes[i] {
                    assert!(
                        protocol::decode_cobs(&mut m).is_err(),
                        "{name}: byte {i} = {v:#04x} accepted"
                    );
                }
            }
        }
    }
}

#[test]
fn fuzz_oracle_passes_on_the_concatenated_cobs_stream() {
    let stream: Vec<u8> = corpus()
        .into_iter()
        .filter(|(n, _)| n.ends_with(".cobs"))
        .flat_map(|(_, b)| b)
        .collect();
    check::check(&stream);
}
