//! [`Mlp`]: multi-layer perceptron `I → H → O`, logistic hidden units; [`GateMlp`]: the
//! same with a softmax output layer (the ME gate).

use super::{
    Dense, Health, Logistic, Net, OutputActivation, Params, Softmax, Update, all_finite,
    logistic_all, logistic_deltas, sanitise,
};
use crate::impl_params;
use crate::rng::Rng;
use core::marker::PhantomData;

/// Parameters of an [`Mlp`] (also its gradient / momentum type).
#[derive(Clone, Debug, PartialEq)]
pub struct MlpParams<const I: usize, const H: usize, const O: usize> {
    /// Input → hidden.
    pub hidden: Dense<I, H>,
    /// Hidden → output.
    pub output: Dense<H, O>,
}

impl_params!(MlpParams<const I, const H, const O> { hidden: Dense<I, H>, output: Dense<H, O> });

/// Multi-layer perceptron with one hidden layer of logistic units.
///
/// State: parameters, the kept input / hidden / output activations, a flags word and
/// the [`Health`] counters — no gradient or momentum buffers.
#[derive(Clone, Debug, PartialEq)]
pub struct Mlp<const I: usize, const H: usize, const O: usize, A: OutputActivation = Logistic> {
    params: MlpParams<I, H, O>,
    x: [f32; I],
    h: [f32; H],
    y: [f32; O],
    flags: u32,
    health: Health,
    act: PhantomData<A>,
}

/// An [`Mlp`] with a softmax output layer (the gate of ME).
pub type GateMlp<const I: usize, const H: usize, const O: usize> = Mlp<I, H, O, Softmax>;

impl<const I: usize, const H: usize, const O: usize, A: OutputActivation> Mlp<I, H, O, A> {
    /// Bytes of state (`size_of::<Self>()`).
    pub const STATE_BYTES: usize = core::mem::size_of::<Self>();
    /// Checkpoint words (`STATE_BYTES / 4`).
    pub const STATE_WORDS: usize = Self::STATE_BYTES / 4;

    /// Weights uniform in `[−w, w)` drawn from `rng` in [`Params`] order, bias off,
    /// zero state.
    pub fn new(rng: &mut Rng, w: f32) -> Self {
        let mut p = MlpParams::zeroed();
        p.init_uniform(rng, w);
        Self::from_params(p)
    }

    /// Re-initialises in place to exactly what [`Self::new`]`(rng, w)` returns (the same
    /// draws in the same order), without a temporary of the net's size: every
    /// parameter is drawn afresh, every other field is set as [`Self::from_params`]
    /// sets it.
    pub fn reinit(&mut self, rng: &mut Rng, w: f32) {
        *self = Self::ZERO;
        self.params.init_uniform(rng, w);
    }

    /// Every word zero: a placeholder for building a controller in place (a constant
    /// of zero bytes is written with one `memset`), which [`Self::reinit`] turns into
    /// a net.
    pub const ZERO: Self = Self {
        params: <MlpParams<I, H, O> as Params>::ZERO,
        x: [0.0; I],
        h: [0.0; H],
        y: [0.0; O],
        flags: 0,
        health: Health::ZERO,
        act: PhantomData,
    };

    /// A net with the given parameters, bias off, zero state.
    pub fn from_params(params: MlpParams<I, H, O>) -> Self {
        const { assert!(I > 0 && H > 0 && O > 0, "Mlp: every layer needs a unit") };
        Self {
            params,
            ..Self::ZERO
        }
    }

    /// Builder: bias on or off.
    pub fn with_bias(mut self, on: bool) -> Self {
        self.set_bias(on);
        self
    }

    /// Input kept from the last forward pass (after sanitising).
    pub fn input(&self) -> &[f32; I] {
        &self.x
    }

    /// Hidden activations of the last forward pass.
    pub fn hidden(&self) -> &[f32; H] {
        &self.h
    }

    /// Hidden error terms `δ_h` for a given output error term (from the kept state).
    fn hidden_deltas(&self, delta_out: &[f32; O]) -> [f32; H] {
        logistic_deltas(&self.params.output.back(delta_out), &self.h)
    }
}

impl<const I: usize, const H: usize, const O: usize, A: OutputActivation> Net<I, O>
    for Mlp<I, H, O, A>
{
    type Params = MlpParams<I, H, O>;
    type Act = A;
    const STATE_BYTES: usize = core::mem::size_of::<Self>();
    const STATE_WORDS: usize = Self::STATE_BYTES / 4;

    fn forward(&mut self, x: &[f32; I]) -> [f32; O] {
        let bad = sanitise(x, &mut self.x);
        self.health.inputs_sanitised = self.health.inputs_sanitised.saturating_add(bad);
        let bias = self.bias();
        self.h = logistic_all(&self.params.hidden.net(&self.x, bias));
        let mut y = self.params.output.net(&self.h, bias);
        A::activate(&mut y);
        self.y = y;
        y
    }

    fn output(&self) -> &[f32; O] {
        &self.y
    }

    fn backward(&mut self, delta_out: &[f32; O], lr: f32) -> Update {
        let bias = self.bias();
        let dh = self.hidden_deltas(delta_out);
        let ok = self.params.output.update_ok(delta_out, &self.h, lr, bias)
            && self.params.hidden.update_ok(&dh, &self.x, lr, bias);
        if !ok {
            self.health.updates_skipped = self.health.updates_skipped.saturating_add(1);
            return Update::Skipped;
        }
        self.params
            .output
            .apply_update(delta_out, &self.h, lr, bias);
        self.params.hidden.apply_update(&dh, &self.x, lr, bias);
        Update::Applied
    }

    fn gradient(&self, delta_out: &[f32; O], grad: &mut Self::Params) {
        let bias = self.bias();
        let dh = self.hidden_deltas(delta_out);
        Dense::write_gradient(&mut grad.output, delta_out, &self.h, bias);
        Dense::write_gradient(&mut grad.hidden, &dh, &self.x, bias);
    }

    net_accessors!();

    fn reset_state(&mut self) {
        self.x = [0.0; I];
        self.h = [0.0; H];
        self.y = [0.0; O];
    }

    state_words!(arrays: [x, h, y], scalars: []);

    fn state_is_finite(&self) -> bool {
        self.params.all_finite()
            && all_finite(&self.x)
            && all_finite(&self.h)
            && all_finite(&self.y)
    }
}

#[cfg(test)]
// Test data: small loop indices and seeds made into floats and words.
#[allow(
    clippy::cast_precision_loss,
    clippy::cast_possible_truncation,
    clippy::cast_lossless
)]
mod tests {
    extern crate std;
    use super::*;
    use crate::math::logistic;
    use crate::nets::THESIS_INIT;
    use std::vec::Vec;

    fn sq_err<const O: usize>(y: &[f32; O], t: &[f32; O]) -> f32 {
        y.iter()
            .zip(t.iter())
            .map(|(y, t)| 0.5 * (t - y) * (t - y))
            .sum()
    }

    #[test]
    fn state_words_match_layout() {
        type M = Mlp<12, 4, 3>;
        assert_eq!(
            <M as Net<12, 3>>::STATE_WORDS,
            MlpParams::<12, 4, 3>::LEN + 12 + 4 + 3 + 1 + Health::WORDS
        );
        assert_eq!(M::STATE_BYTES, 4 * M::STATE_WORDS);
        let mut n = M::new(&mut Rng::new(1), THESIS_INIT);
        let mut count = 0;
        n.for_each_word(&mut |_| count += 1);
        assert_eq!(count, M::STATE_WORDS);
        assert_eq!(MlpParams::<12, 4, 3>::LEN, 12 * 4 + 4 + 4 * 3 + 3);
    }

    #[test]
    fn forward_known_values_hand_set_weights() {
        // 2-2-1, hand-set: h0 = σ(1·x0 + 0·x1), h1 = σ(0·x0 − 1·x1), y = σ(2·h0 − 1·h1).
        let mut p = MlpParams::<2, 2, 1>::zeroed();
        p.hidden.w = [[1.0, 0.0], [0.0, -1.0]];
        p.output.w = [[2.0, -1.0]];
        p.hidden.b = [100.0, 100.0]; // ignored: bias off
        let mut n: Mlp<2, 2, 1> = Mlp::from_params(p.clone());
        let y = n.forward(&[1.0, 2.0]);
        let h0 = logistic(1.0);
        let h1 = logistic(-2.0);
        let want = logistic(2.0 * h0 - h1);
        assert!((y[0] - want).abs() < 1e-6, "{} vs {want}", y[0]);
        assert!((n.hidden()[0] - h0).abs() < 1e-7);
        // with bias on, the bias weights count
        let mut nb: Mlp<2, 2, 1> = Mlp::from_params(p).with_bias(true);
        let yb = nb.forward(&[1.0, 2.0]);
        let want_b = logistic(2.0 * logistic(101.0) - logistic(98.0));
        assert!((yb[0] - want_b).abs() < 1e-6);
    }

    #[test]
    fn backward_reduces_error() {
        let mut n: Mlp<12, 4, 3> = Mlp::new(&mut Rng::new(2), THESIS_INIT);
        let x: [f32; 12] = core::array::from_fn(|i| (i as f32) / 12.0);
        let t = [0.9, 0.1, 0.9];
        let e0 = sq_err(&n.forward(&x), &t);
        for _ in 0..50 {
            let y = n.forward(&x);
            let d = Logistic::sq_error_delta(&y, &t);
            assert_eq!(n.backward(&d, 0.5), Update::Applied);
        }
        let e1 = sq_err(&n.forward(&x), &t);
        assert!(e1 < 0.5 * e0, "error {e0} -> {e1}");
    }

    #[test]
    fn bias_off_leaves_bias_weights_alone() {
        let mut n: Mlp<3, 2, 2> = Mlp::new(&mut Rng::new(3), THESIS_INIT);
        let b_before = (n.params().hidden.b, n.params().output.b);
        n.forward(&[0.5, 0.2, 0.1]);
        n.backward(&[0.3, -0.2], 1.0);
        assert_eq!(b_before, (n.params().hidden.b, n.params().output.b));
        let mut g = MlpParams::zeroed();
        g.fill(7.0);
        n.gradient(&[0.3, -0.2], &mut g);
        assert!(
            g.hidden
                .b
                .iter()
                .chain(g.output.b.iter())
                .all(|b| *b == 0.0)
        );
        n.set_bias(true);
        n.backward(&[0.3, -0.2], 1.0);
        assert_ne!(b_before.1, n.params().output.b);
    }

    #[test]
    fn backward_equals_gradient_step() {
        let mut a: Mlp<4, 3, 2> = Mlp::new(&mut Rng::new(4), THESIS_INIT).with_bias(true);
        a.forward(&[0.1, 0.7, 0.3, 0.9]);
        let mut b = a.clone();
        let d = [0.2, -0.1];
        let mut g = MlpParams::zeroed();
        b.gradient(&d, &mut g);
        b.params_mut().zip_mut(&g, &mut |w, g| *w -= 0.3 * g);
        a.backward(&d, 0.3);
        let mut max = 0.0f32;
        let mut pa = a.params().clone();
        pa.zip_mut(b.params(), &mut |x, y| max = max.max((*x - y).abs()));
        assert!(max < 1e-7, "{max}");
    }

    #[test]
    fn determinism_bit_for_bit() {
        let run = || {
            let mut rng = Rng::new(99);
            let mut n: Mlp<12, 4, 3> = Mlp::new(&mut rng, THESIS_INIT);
            let mut out = Vec::new();
            for k in 0..20 {
                let x: [f32; 12] = core::array::from_fn(|i| rng.next_f32() * (i + k) as f32);
                let y = n.forward(&x);
                n.backward(&Logistic::sq_error_delta(&y, &[0.9, 0.1, 0.5]), 0.3);
                out.extend(y.iter().map(|v| v.to_bits()));
            }
            n.for_each_word_ref(&mut |w| out.push(w));
            out
        };
        assert_eq!(run(), run());
    }

    #[test]
    fn word_round_trip_restores_state() {
        let mut a: Mlp<5, 3, 2> = Mlp::new(&mut Rng::new(5), THESIS_INIT).with_bias(true);
        a.forward(&[0.1, 0.2, f32::NAN, 0.4, 0.5]);
        let mut words = Vec::new();
        a.for_each_word_ref(&mut |w| words.push(w));
        let mut mut_words = Vec::new();
        a.clone().for_each_word(&mut |w| mut_words.push(*w));
        assert_eq!(words, mut_words);
        let mut b: Mlp<5, 3, 2> = Mlp::new(&mut Rng::new(6), THESIS_INIT);
        let mut it = words.iter();
        b.for_each_word(&mut |w| *w = *it.next().unwrap());
        assert_eq!(a, b);
        assert!(b.bias());
        assert_eq!(b.health().inputs_sanitised, 1);
    }

    #[test]
    fn non_finite_inputs_and_errors_do_not_poison_weights() {
        let mut n: Mlp<3, 2, 2> = Mlp::new(&mut Rng::new(7), THESIS_INIT);
        let y = n.forward(&[f32::NAN, f32::INFINITY, 0.5]);
        assert!(y.iter().all(|v| v.is_finite()));
        assert_eq!(n.input(), &[0.0, 0.0, 0.5]);
        assert_eq!(n.health().inputs_sanitised, 2);
        let before = n.params().clone();
        assert_eq!(n.backward(&[f32::NAN, 0.1], 0.3), Update::Skipped);
        assert_eq!(n.backward(&[0.1, 0.1], f32::INFINITY), Update::Skipped);
        assert_eq!(n.backward(&[f32::MAX, 0.1], f32::MAX), Update::Skipped);
        assert_eq!(&before, n.params());
        assert_eq!(n.health().updates_skipped, 3);
        assert!(n.state_is_finite());
    }

    #[test]
    fn gate_mlp_outputs_are_a_distribution() {
        let mut g: GateMlp<12, 4, 3> = Mlp::new(&mut Rng::new(8), 1.0);
        let y = g.forward(&[0.3; 12]);
        let s: f32 = y.iter().sum();
        assert!((s - 1.0).abs() < 1e-5);
        assert!(y.iter().all(|v| *v > 0.0));
    }

    #[test]
    fn reset_state_zeroes_activations_only() {
        let mut n: Mlp<3, 2, 2> = Mlp::new(&mut Rng::new(9), THESIS_INIT);
        let p = n.params().clone();
        n.forward(&[1.0, 1.0, 1.0]);
        n.reset_state();
        assert_eq!(n.output(), &[0.0, 0.0]);
        assert_eq!(n.hidden(), &[0.0, 0.0]);
        assert_eq!(&p, n.params());
    }
}
