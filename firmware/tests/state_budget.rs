//! Memory budgets of the controller-sized nets. These tests fail if a net's state grows
//! past its stated budget (e.g. someone adds a gradient or momentum buffer to a net).
//!
//! The budgets are the figures quoted in `firmware/README.md`; change both together,
//! and only on purpose.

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

use core::mem::size_of;
use firmware::learning::Crbp;
use firmware::nets::{
    Esrn, GateMlp, GateSrn, Hybrid, Jordan, Mlp, Narx, Net, Sdm, Slp, SlpFeedback, Srn,
};
use firmware::rng::Rng;

/// Total state the on-board controllers may use.
const BOARD_STATE_BUDGET: usize = 2048;
/// What the nets of the largest controller (MERGe v1: 3 × MLP 12-4-3 + SRN gate
/// 12+4→4→3) may take; the rest (512 bytes) is for critic memory, RNG, kept actions and
/// counters.
const NETS_BUDGET: usize = 1536;

// Per-net budgets in bytes (= current exact figures: parameters + kept activations +
// flags word + 2 health counters, all 4-byte words).
const MLP_12_4_3: usize = 356; // 67 params + 12 + 4 + 3 activations + 3
const SRN_12_4_3: usize = 436; // 83 params + 12 + 4 ctx + 4 + 3 activations + 3
const SLP_12_3: usize = 228; // 39 params + 12 + 3 activations + 3
const SLP_FB_12_3: usize = 276; // 48 params + 12 + 3 fb + 3 activations + 3
const MLP_4_4_3: usize = 196; // MERGe v2 experts: 35 params + 4 + 4 + 3 activations + 3
// Delayed-response nets (thesis ch. 9) at the study sizes, each on its own board.
const ESRN_8_4_2_8: usize = 528; // study 1: 102 params + 8 x + 4 ctx + 4 h + 2 y + 8 ŷ + γ + 3
const ESRN_12_4_2_12: usize = 704; // study 2: 138 params + 12 + 4 + 4 + 2 + 12 + γ + 3
const NARX_12_3_4_2: usize = 452; // 86 params + 12 x + 3×2 plan + 4 h + 2 y + 3
const SDM_12_2: usize = 848; // 182 params + 12 state + 12 input + 2 y + α + 3
const HYBRID_12_4_2: usize = 1796; // 410 params + 12 + 12 + 4 h(t−1) + 4 h + 2 y + α + η_m + 3
const JORDAN_12_4_2: usize = 376; // 70 params + 12 x + 2 state + 4 h + 2 y + μ + 3
const RNG: usize = 16;
const CRBP: usize = 8;

/// Fails (with the figures) if `bytes` exceeds `budget`.
fn within(what: &str, bytes: usize, budget: usize) {
    assert!(
        bytes <= budget,
        "{what}: {bytes} bytes of state > budget {budget}"
    );
}

#[test]
fn mlp_12_4_3_within_budget() {
    assert_eq!(Mlp::<12, 4, 3>::STATE_BYTES, size_of::<Mlp<12, 4, 3>>());
    within("Mlp<12,4,3>", Mlp::<12, 4, 3>::STATE_BYTES, MLP_12_4_3);
    within(
        "GateMlp<12,4,3>",
        GateMlp::<12, 4, 3>::STATE_BYTES,
        MLP_12_4_3,
    );
    within("Mlp<4,4,3>", Mlp::<4, 4, 3>::STATE_BYTES, MLP_4_4_3);
}

#[test]
fn srn_12_4_3_within_budget() {
    assert_eq!(Srn::<12, 4, 3>::STATE_BYTES, size_of::<Srn<12, 4, 3>>());
    within("Srn<12,4,3>", Srn::<12, 4, 3>::STATE_BYTES, SRN_12_4_3);
    within(
        "GateSrn<12,4,3>",
        GateSrn::<12, 4, 3>::STATE_BYTES,
        SRN_12_4_3,
    );
}

#[test]
fn slps_within_budget() {
    within("Slp<12,3>", Slp::<12, 3>::STATE_BYTES, SLP_12_3);
    within(
        "SlpFeedback<12,3>",
        SlpFeedback::<12, 3>::STATE_BYTES,
        SLP_FB_12_3,
    );
}

#[test]
fn delayed_response_nets_within_budget() {
    within(
        "Esrn<8,4,2,8>",
        Esrn::<8, 4, 2, 8>::STATE_BYTES,
        ESRN_8_4_2_8,
    );
    within(
        "Esrn<12,4,2,12>",
        Esrn::<12, 4, 2, 12>::STATE_BYTES,
        ESRN_12_4_2_12,
    );
    within(
        "Narx<12,3,4,2>",
        Narx::<12, 3, 4, 2>::STATE_BYTES,
        NARX_12_3_4_2,
    );
    within("Sdm<12,2>", Sdm::<12, 2>::STATE_BYTES, SDM_12_2);
    within(
        "Hybrid<12,4,2>",
        Hybrid::<12, 4, 2>::STATE_BYTES,
        HYBRID_12_4_2,
    );
    within(
        "Jordan<12,4,2>",
        Jordan::<12, 4, 2>::STATE_BYTES,
        JORDAN_12_4_2,
    );
    // Each fits the board with its RNG; the hybrid is the tightest (1796 of 2048).
    for bytes in [
        ESRN_12_4_2_12,
        NARX_12_3_4_2,
        SDM_12_2,
        HYBRID_12_4_2,
        JORDAN_12_4_2,
    ] {
        assert!(bytes + RNG <= BOARD_STATE_BUDGET);
    }
}

#[test]
fn learner_and_rng_within_budget() {
    within("Rng", Rng::STATE_BYTES, RNG);
    within("Crbp", Crbp::STATE_BYTES, CRBP);
}

#[test]
fn largest_controller_nets_fit_the_board() {
    // MERGe v1: 3 experts MLP 12-4-3 + gate SRN 12+4 -> 4 -> 3 (softmax).
    let merge_v1 = 3 * Mlp::<12, 4, 3>::STATE_BYTES + GateSrn::<12, 4, 3>::STATE_BYTES;
    // Crill v2: 3 SRN modules.
    let crill_v2 = 3 * Srn::<12, 4, 3>::STATE_BYTES;
    // ME: 3 experts + gate MLP 12-4-3.
    let me = 4 * Mlp::<12, 4, 3>::STATE_BYTES;
    for (name, bytes) in [("merge v1", merge_v1), ("crill v2", crill_v2), ("me", me)] {
        assert!(
            bytes <= NETS_BUDGET,
            "{name}: {bytes} bytes of nets > {NETS_BUDGET}"
        );
        assert!(bytes + RNG + CRBP <= BOARD_STATE_BUDGET);
    }
}

#[test]
fn checkpoint_words_cover_the_whole_state() {
    fn words<const I: usize, const O: usize, N: Net<I, O>>(n: &N) -> usize {
        let mut c = 0;
        n.for_each_word_ref(&mut |_| c += 1);
        assert_eq!(c, N::STATE_WORDS);
        // The read-only and the writing visitor are written separately in every net:
        // they must visit the same words in the same order, or a restore scrambles state.
        // Two forward passes first, so activations and context are not all zero.
        let mut n = n.clone();
        n.forward(&core::array::from_fn(|i| 0.1 + 0.05 * i as f32));
        n.forward(&core::array::from_fn(|i| 0.9 - 0.05 * i as f32));
        let mut read = Vec::new();
        n.for_each_word_ref(&mut |w| read.push(w));
        let mut written = Vec::new();
        n.for_each_word(&mut |w| written.push(*w));
        assert_eq!(
            read, written,
            "for_each_word and for_each_word_ref disagree"
        );
        assert_eq!(4 * N::STATE_WORDS, N::STATE_BYTES);
        c
    }
    let mut r = Rng::new(1);
    words(&Mlp::<12, 4, 3>::new(&mut r, 0.1));
    words(&Srn::<12, 4, 3>::new(&mut r, 0.1));
    words(&GateSrn::<12, 4, 3>::new(&mut r, 0.1));
    words(&GateMlp::<12, 4, 3>::new(&mut r, 0.1));
    words(&Slp::<12, 3>::new(&mut r, 0.1));
    words(&SlpFeedback::<12, 3>::new(&mut r, 0.1));
    words(&Esrn::<8, 4, 2, 8>::new(&mut r, 0.1));
    words(&Esrn::<12, 4, 2, 12>::new(&mut r, 0.1));
    words(&Narx::<12, 3, 4, 2>::new(&mut r, 0.1));
    words(&Sdm::<12, 2>::new(&mut r, 0.1));
    words(&Hybrid::<12, 4, 2>::new(&mut r, 0.1));
    words(&Jordan::<12, 4, 2>::new(&mut r, 0.1));
}
