//! Property tests of the non-finite policy and determinism over arbitrary inputs:
//! whatever the inputs, error terms and learning rates, nets never panic, outputs stay
//! finite and learning never makes a weight non-finite.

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

use firmware::learning::{Crbp, crbp};
use firmware::nets::{GateSrn, Mlp, Net, Params, Slp, SlpFeedback, Srn, THESIS_INIT};
use firmware::rng::Rng;
use proptest::prelude::*;

/// Any f32 bit pattern: NaNs, infinities, subnormals, huge values.
fn any_f32() -> impl Strategy<Value = f32> {
    any::<u32>().prop_map(f32::from_bits)
}

fn exercise<const I: usize, const O: usize, N: Net<I, O>>(
    mut net: N,
    xs: &[f32],
    ds: &[f32],
    lr: f32,
) {
    for k in 0..4 {
        let x: [f32; I] = core::array::from_fn(|i| xs[(i + k * I) % xs.len()]);
        let d: [f32; O] = core::array::from_fn(|j| ds[(j + k * O) % ds.len()]);
        let y = net.forward(&x);
        assert!(y.iter().all(|v| v.is_finite()), "non-finite output {y:?}");
        let _ = net.backward(&d, lr);
        assert!(net.params().all_finite(), "learning poisoned the weights");
        assert!(net.state_is_finite());
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn arbitrary_values_never_poison_any_net(
        xs in proptest::collection::vec(any_f32(), 1..40),
        ds in proptest::collection::vec(any_f32(), 1..12),
        lr in any_f32(),
        seed in any::<u64>(),
    ) {
        let mut r = Rng::new(seed);
        exercise(Slp::<12, 3>::new(&mut r, THESIS_INIT), &xs, &ds, lr);
        exercise(SlpFeedback::<12, 3>::new(&mut r, THESIS_INIT), &xs, &ds, lr);
        exercise(Mlp::<12, 4, 3>::new(&mut r, THESIS_INIT).with_bias(true), &xs, &ds, lr);
        exercise(Srn::<12, 4, 3>::new(&mut r, THESIS_INIT), &xs, &ds, lr);
        exercise(GateSrn::<12, 4, 3>::new(&mut r, THESIS_INIT), &xs, &ds, lr);
    }

    #[test]
    fn crbp_with_arbitrary_sensors_keeps_weights_finite_and_is_deterministic(
        xs in proptest::collection::vec(any_f32(), 12..60),
        rewards in proptest::collection::vec(any::<bool>(), 1..30),
        seed in any::<u64>(),
    ) {
        let run = || {
            let mut r = Rng::new(seed);
            let mut net: Mlp<12, 4, 3> = Mlp::new(&mut r, THESIS_INIT);
            let mut bits = Vec::new();
            for (k, reward) in rewards.iter().enumerate() {
                let x: [f32; 12] = core::array::from_fn(|i| xs[(i + k) % xs.len()]);
                let o = crbp::act(&mut net, &x, &mut r);
                bits.push(crbp::motor_bits(&o));
                Crbp::THESIS.learn(&mut net, &o, *reward);
                assert!(net.params().all_finite());
            }
            let mut words = Vec::new();
            net.for_each_word_ref(&mut |w| words.push(w));
            (bits, words, r.state())
        };
        prop_assert_eq!(run(), run());
    }
}
