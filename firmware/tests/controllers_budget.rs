//! Every ch. 6/7 controller fits the 2,048-byte state budget (`size_of`, everything a
//! board holds in RAM for it) with its whole checkpoint, and the footprint table agrees
//! with the controllers built.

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

use firmware::controllers::{
    AnyController, BUDGET_BYTES, Controller, CrillMlp, CrillModal, CrillSlp, CrillSlpFb, CrillSrn,
    Me, Meeden, MergeV1, MergeV2,
};
use protocol::{ControllerConfig, ControllerKind};

/// Counts the checkpoint words `c` actually gives, reading them in 50-word chunks (a
/// read past the end gives none).
fn words_read(c: &impl Controller) -> u32 {
    let mut buf = [0u32; 50];
    let mut n = 0u32;
    loop {
        let got = c.read_words(n, &mut buf);
        n += got as u32;
        if got < buf.len() {
            break;
        }
    }
    assert_eq!(
        c.read_words(n, &mut buf),
        0,
        "a read past the end gives words"
    );
    n
}

#[test]
fn every_chapter_6_and_7_controller_holds_its_checkpoint_within_2048_bytes() {
    fn check<C: Controller>(name: &str, c: &C) {
        let bytes = size_of::<C>();
        let words = words_read(c);
        assert_eq!(words, c.state_words(), "{name}: words read vs state_words");
        // Every checkpoint word is a word of RAM state, and that state fits the board.
        assert!(
            4 * words as usize <= bytes,
            "{name}: {words} checkpoint words do not fit its {bytes} bytes"
        );
        assert!(
            bytes <= BUDGET_BYTES,
            "{name} holds {bytes} bytes > {BUDGET_BYTES}"
        );
        println!("{name}: {bytes} bytes, {words} checkpoint words");
    }
    let cfg = ControllerConfig::default();
    check("crill-mlp", &CrillMlp::new(&cfg, 1).expect("builds"));
    check("crill-srn", &CrillSrn::new(&cfg, 1).expect("builds"));
    check("crill-slp-fb", &CrillSlpFb::new(&cfg, 1).expect("builds"));
    check("crill-slp", &CrillSlp::new(&cfg, 1).expect("builds"));
    check("crill-modal", &CrillModal::new(&cfg, 1).expect("builds"));
    check("me", &Me::new(&cfg, 1).expect("builds"));
    check("merge-v1", &MergeV1::new(&cfg, 1).expect("builds"));
    check("merge-v2", &MergeV2::new(&cfg, 1).expect("builds"));
    // Meeden's robot is not held to the budget, but its checkpoint is its state too.
    let m = Meeden::new(&cfg, 1).expect("builds");
    assert_eq!(words_read(&m), m.state_words(), "meeden: words read");
    assert!(4 * m.state_words() as usize <= size_of::<Meeden>());
    // The enum holds the largest kind plus a tag (or none: a niche may carry it).
    let largest = AnyController::FOOTPRINT
        .iter()
        .map(|f| f.state_bytes)
        .max()
        .expect("kinds offered");
    assert!(AnyController::STATE_BYTES >= largest);
    assert!(AnyController::STATE_BYTES <= largest + 8);
}

#[test]
fn footprint_table_matches_the_types_and_budgets() {
    let cfg = ControllerConfig::default();
    for f in AnyController::FOOTPRINT {
        let c = AnyController::new(f.kind, &cfg, 7).expect("offered kind builds");
        assert_eq!(c.kind(), f.kind, "built the kind asked for");
        assert_eq!(words_read(&c), f.state_words, "{}: words read", f.kind);
        assert_eq!(c.state_bytes(), f.state_bytes, "{}", f.kind);
        assert_eq!(c.state_words(), f.state_words, "{}", f.kind);
        if CH67.contains(&f.kind) {
            assert_eq!(f.budget_bytes, Some(BUDGET_BYTES), "{}", f.kind);
        }
        if let Some(b) = f.budget_bytes {
            assert!(f.state_bytes <= b, "{} over budget", f.kind);
        }
    }
    for kind in CH67.iter().chain([ControllerKind::Meeden].iter()) {
        assert!(AnyController::is_available(*kind), "{kind} not offered");
    }
}

/// The chapter 6/7 controllers, held to the budget.
const CH67: [ControllerKind; 8] = [
    ControllerKind::CrillMlp,
    ControllerKind::CrillSrn,
    ControllerKind::CrillSlpFb,
    ControllerKind::CrillSlp,
    ControllerKind::CrillModal,
    ControllerKind::Me,
    ControllerKind::MergeV1,
    ControllerKind::MergeV2,
];
