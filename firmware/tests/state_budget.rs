//! Memory layout and budgets of the controller-sized nets.
//!
//! Each net's state size is checked against a figure computed here, independently of the
//! net's code, from its architecture: the weight counts of its layers (`(n + 1) · m` for a
//! dense layer with bias, `n · m` for a recurrent or feedback matrix) plus the activations
//! it keeps plus the flags word and two health counters, all 4-byte words. A net that
//! grows (say, a gradient or momentum buffer) or gains padding fails here with both
//! figures. The sums of the real sizes are then held to the board budget.
//!
//! `tests/docs_figures.rs` (package `integration-tests`) checks the table in
//! `firmware/README.md` against the same constants.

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

use firmware::controllers::BUDGET_BYTES;
use firmware::learning::Crbp;
use firmware::nets::{
    Esrn, GateMlp, GateSrn, Hybrid, Jordan, Mlp, Narx, Net, Params, Sdm, Slp, SlpFeedback, Srn,
};
use firmware::rng::Rng;

/// What the nets of the largest controller (MERGe v1: 3 × MLP 12-4-3 + SRN gate
/// 12+4→4→3) may take of the board's [`BUDGET_BYTES`]; the rest (512 bytes) is for
/// critic memory, RNG, kept actions and counters (a design figure, firmware/README.md).
const NETS_BUDGET: usize = 1536;

/// Flags word + the two [`firmware::nets::Health`] counters, in every net.
const OVERHEAD_WORDS: usize = 3;

/// Weights of a dense layer `n → m` with bias.
const fn dense(n: usize, m: usize) -> usize {
    (n + 1) * m
}

/// Checks net `n`'s layout: `params` parameters (its `Params::LEN` and the count its
/// visitor gives), `kept` words of kept activations and scalars, and a state of exactly
/// `4 · (params + kept + 3)` bytes visited word by word in the same order by both
/// visitors. Returns the state bytes.
fn layout<const I: usize, const O: usize, N: Net<I, O>>(
    what: &str,
    n: &N,
    params: usize,
    kept: usize,
) -> usize {
    assert_eq!(
        <N::Params as Params>::LEN,
        params,
        "{what}: parameter count"
    );
    let mut counted = 0;
    n.params().for_each(&mut |_| counted += 1);
    assert_eq!(counted, params, "{what}: parameters visited");
    let words = params + kept + OVERHEAD_WORDS;
    assert_eq!(N::STATE_WORDS, words, "{what}: state words");
    assert_eq!(N::STATE_BYTES, 4 * words, "{what}: state bytes (padding?)");
    let mut c = 0;
    n.for_each_word_ref(&mut |_| c += 1);
    assert_eq!(c, words, "{what}: words visited");
    // The read-only and the writing visitor are written separately in every net: they
    // must visit the same words in the same order, or a restore scrambles state. Two
    // forward passes first, so activations and context are not all zero.
    let mut n = n.clone();
    n.forward(&core::array::from_fn(|i| 0.1 + 0.05 * i as f32));
    n.forward(&core::array::from_fn(|i| 0.9 - 0.05 * i as f32));
    let mut read = Vec::new();
    n.for_each_word_ref(&mut |w| read.push(w));
    let mut written = Vec::new();
    n.for_each_word(&mut |w| written.push(*w));
    assert_eq!(read, written, "{what}: the two visitors disagree");
    assert!(
        read.iter().skip(params).any(|w| *w != 0),
        "{what}: kept activations all zero after two forward passes"
    );
    N::STATE_BYTES
}

/// `Mlp<I, H, O>`: layers `I → H → O`; keeps `x`, `h`, `y`.
const fn mlp(i: usize, h: usize, o: usize) -> (usize, usize) {
    (dense(i, h) + dense(h, o), i + h + o)
}

/// `Srn<I, H, O>`: an MLP plus the `H × H` context weights; also keeps the context.
const fn srn(i: usize, h: usize, o: usize) -> (usize, usize) {
    (dense(i, h) + h * h + dense(h, o), i + h + h + o)
}

#[test]
fn feedforward_and_simple_recurrent_nets_have_the_layout_of_their_architecture() {
    let mut r = Rng::new(1);
    let (p, k) = mlp(12, 4, 3);
    let mlp_12_4_3 = layout("Mlp<12,4,3>", &Mlp::<12, 4, 3>::new(&mut r, 0.1), p, k);
    let gate_mlp = layout(
        "GateMlp<12,4,3>",
        &GateMlp::<12, 4, 3>::new(&mut r, 0.1),
        p,
        k,
    );
    assert_eq!(mlp_12_4_3, gate_mlp, "the softmax gate adds no state");
    let (p, k) = mlp(4, 4, 3);
    layout("Mlp<4,4,3>", &Mlp::<4, 4, 3>::new(&mut r, 0.1), p, k);
    let (p, k) = srn(12, 4, 3);
    layout("Srn<12,4,3>", &Srn::<12, 4, 3>::new(&mut r, 0.1), p, k);
    layout(
        "GateSrn<12,4,3>",
        &GateSrn::<12, 4, 3>::new(&mut r, 0.1),
        p,
        k,
    );
    // SLP 12 → 3 keeps x and y; the feedback SLP adds 3 × 3 feedback weights and keeps
    // the fed-back vector.
    layout(
        "Slp<12,3>",
        &Slp::<12, 3>::new(&mut r, 0.1),
        dense(12, 3),
        12 + 3,
    );
    layout(
        "SlpFeedback<12,3>",
        &SlpFeedback::<12, 3>::new(&mut r, 0.1),
        dense(12, 3) + 3 * 3,
        12 + 3 + 3,
    );
}

#[test]
fn delayed_response_nets_have_the_layout_of_their_architecture() {
    let mut r = Rng::new(2);
    // Esrn<I, H, O, P>: hidden I → H, context H × H, motor H → O, predictor H → P;
    // keeps x, context, h, y, ŷ and γ.
    let esrn = |i: usize, h: usize, o: usize, p: usize| {
        (
            dense(i, h) + h * h + dense(h, o) + dense(h, p),
            i + h + h + o + p + 1,
        )
    };
    let (p, k) = esrn(8, 4, 2, 8);
    layout("Esrn<8,4,2,8>", &Esrn::<8, 4, 2, 8>::new(&mut r, 0.1), p, k);
    let (p, k) = esrn(12, 4, 2, 12);
    layout(
        "Esrn<12,4,2,12>",
        &Esrn::<12, 4, 2, 12>::new(&mut r, 0.1),
        p,
        k,
    );
    // Narx<I, K, H, O>: hidden I → H, K × H × O plan weights, output H → O; keeps x,
    // the K fed-back outputs, h, y.
    layout(
        "Narx<12,3,4,2>",
        &Narx::<12, 3, 4, 2>::new(&mut r, 0.1),
        dense(12, 4) + 3 * 4 * 2 + dense(4, 2),
        12 + 3 * 2 + 4 + 2,
    );
    // Sdm<I, O>: input-state layer I → I, output I → O; keeps state, input, y and α.
    layout(
        "Sdm<12,2>",
        &Sdm::<12, 2>::new(&mut r, 0.1),
        dense(12, 12) + dense(12, 2),
        12 + 12 + 2 + 1,
    );
    // Hybrid<I, H, O>: input-state layer I → I, H master layers H → I (each with bias),
    // H hidden biases, output H → O; keeps state, input, h(t−1), h, y, α and η_m.
    layout(
        "Hybrid<12,4,2>",
        &Hybrid::<12, 4, 2>::new(&mut r, 0.1),
        dense(12, 12) + 4 * dense(4, 12) + 4 + dense(4, 2),
        12 + 12 + 4 + 4 + 2 + 2,
    );
    // Jordan<I, H, O>: hidden I → H, H × O state weights, output H → O; keeps x, the
    // state (O), h, y and μ.
    layout(
        "Jordan<12,4,2>",
        &Jordan::<12, 4, 2>::new(&mut r, 0.1),
        dense(12, 4) + 4 * 2 + dense(4, 2),
        12 + 2 + 4 + 2 + 1,
    );
}

#[test]
fn rng_and_learner_are_their_words() {
    // The RNG holds its readable state and nothing else; CRBP holds two f32 rates.
    let state = Rng::new(9).state();
    assert_eq!(Rng::STATE_BYTES, size_of_val(&state));
    assert_eq!(Rng::STATE_WORDS, state.len());
    assert_eq!(Crbp::STATE_BYTES, 2 * size_of::<f32>());
}

#[test]
fn each_delayed_response_net_fits_the_board_with_its_rng() {
    for (name, bytes) in [
        ("Esrn<8,4,2,8>", Esrn::<8, 4, 2, 8>::STATE_BYTES),
        ("Esrn<12,4,2,12>", Esrn::<12, 4, 2, 12>::STATE_BYTES),
        ("Narx<12,3,4,2>", Narx::<12, 3, 4, 2>::STATE_BYTES),
        ("Sdm<12,2>", Sdm::<12, 2>::STATE_BYTES),
        ("Hybrid<12,4,2>", Hybrid::<12, 4, 2>::STATE_BYTES),
        ("Jordan<12,4,2>", Jordan::<12, 4, 2>::STATE_BYTES),
    ] {
        assert!(
            bytes + Rng::STATE_BYTES <= BUDGET_BYTES,
            "{name}: {bytes} bytes + RNG {} > board {BUDGET_BYTES}",
            Rng::STATE_BYTES
        );
    }
}

#[test]
fn largest_controller_nets_fit_the_board() {
    // MERGe v1: 3 experts MLP 12-4-3 + gate SRN 12+4 -> 4 -> 3 (softmax).
    let merge_v1 = 3 * Mlp::<12, 4, 3>::STATE_BYTES + GateSrn::<12, 4, 3>::STATE_BYTES;
    // Crill v2: 3 SRN modules.
    let crill_v2 = 3 * Srn::<12, 4, 3>::STATE_BYTES;
    // ME: 3 experts + gate MLP 12-4-3.
    let me = 3 * Mlp::<12, 4, 3>::STATE_BYTES + GateMlp::<12, 4, 3>::STATE_BYTES;
    for (name, bytes) in [("merge v1", merge_v1), ("crill v2", crill_v2), ("me", me)] {
        assert!(
            bytes <= NETS_BUDGET,
            "{name}: {bytes} bytes of nets > {NETS_BUDGET}"
        );
        let with_rng_and_learner = bytes + Rng::STATE_BYTES + Crbp::STATE_BYTES;
        assert!(
            with_rng_and_learner <= BUDGET_BYTES,
            "{name}: {with_rng_and_learner} bytes > board {BUDGET_BYTES}"
        );
    }
}
