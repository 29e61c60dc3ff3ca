//! [`Srn`]: Elman simple recurrent net `I + H context → H → O`; [`GateSrn`]: the same
//! with a softmax output layer (the MERGe gate, thesis fig. 18: 12 + 4 → 4 → 3).
//!
//! The `H` context units hold a copy of the previous step's hidden activations and feed
//! the hidden layer through their own weight matrix. The copy happens at the start of
//! [`Net::forward`], so a learning step between two forwards ("after the update copy
//! the hidden layer to the context", thesis fig. 19) sees the context that forward
//! used. Learning is backprop one step in time: the context is treated as an input
//! (no gradient flows into earlier steps). After [`Net::reset_state`] the context is 0.

use super::{
    Dense, Health, Logistic, Net, OutputActivation, Params, Softmax, Update, all_finite, sanitise,
    weights_apply_update, weights_update_ok, weights_write_gradient,
};
use crate::impl_params;
use crate::math;
use crate::rng::Rng;
use core::marker::PhantomData;

/// Parameters of an [`Srn`] (also its gradient / momentum type).
#[derive(Clone, Debug, PartialEq)]
pub struct SrnParams<const I: usize, const H: usize, const O: usize> {
    /// External input → hidden (with the hidden units' biases).
    pub hidden: Dense<I, H>,
    /// `context[j][k]`: weight from context unit `k` to hidden unit `j`.
    pub context: [[f32; H]; H],
    /// Hidden → output.
    pub output: Dense<H, O>,
}

impl_params!(SrnParams<const I, const H, const O> {
    hidden: Dense<I, H>,
    context: [[f32; H]; H],
    output: Dense<H, O>,
});

/// Elman simple recurrent network with logistic hidden units.
#[derive(Clone, Debug, PartialEq)]
pub struct Srn<const I: usize, const H: usize, const O: usize, A: OutputActivation = Logistic> {
    params: SrnParams<I, H, O>,
    x: [f32; I],
    ctx: [f32; H],
    h: [f32; H],
    y: [f32; O],
    flags: u32,
    health: Health,
    act: PhantomData<A>,
}

/// An [`Srn`] with a softmax output layer (the MERGe gate).
pub type GateSrn<const I: usize, const H: usize, const O: usize> = Srn<I, H, O, Softmax>;

impl<const I: usize, const H: usize, const O: usize, A: OutputActivation> Srn<I, H, O, A> {
    /// Bytes of state (`size_of::<Self>()`).
    pub const STATE_BYTES: usize = core::mem::size_of::<Self>();
    /// Checkpoint words (`STATE_BYTES / 4`).
    pub const STATE_WORDS: usize = Self::STATE_BYTES / 4;

    /// Weights uniform in `[−w, w)` drawn from `rng` in [`Params`] order, bias off,
    /// zero context and state.
    pub fn new(rng: &mut Rng, w: f32) -> Self {
        let mut p = SrnParams::zeroed();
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
        params: <SrnParams<I, H, O> as Params>::ZERO,
        x: [0.0; I],
        ctx: [0.0; H],
        h: [0.0; H],
        y: [0.0; O],
        flags: 0,
        health: Health::ZERO,
        act: PhantomData,
    };

    /// A net with the given parameters, bias off, zero context and state.
    pub fn from_params(params: SrnParams<I, H, O>) -> Self {
        const { assert!(I > 0 && H > 0 && O > 0, "Srn: every layer needs a unit") };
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

    /// The context the last forward pass used (= hidden of the forward before it).
    pub fn context(&self) -> &[f32; H] {
        &self.ctx
    }

    /// Hidden activations of the last forward pass (the next forward's context).
    pub fn hidden(&self) -> &[f32; H] {
        &self.h
    }

    /// Hidden error terms `δ_h` for a given output error term (from the kept state).
    fn hidden_deltas(&self, delta_out: &[f32; O]) -> [f32; H] {
        super::logistic_deltas(&self.params.output.back(delta_out), &self.h)
    }
}

impl<const I: usize, const H: usize, const O: usize, A: OutputActivation> Net<I, O>
    for Srn<I, H, O, A>
{
    type Params = SrnParams<I, H, O>;
    type Act = A;
    const STATE_BYTES: usize = core::mem::size_of::<Self>();
    const STATE_WORDS: usize = Self::STATE_BYTES / 4;

    fn forward(&mut self, x: &[f32; I]) -> [f32; O] {
        let bad = sanitise(x, &mut self.x);
        self.health.inputs_sanitised = self.health.inputs_sanitised.saturating_add(bad);
        // Advance time: context ← previous hidden.
        self.ctx = self.h;
        let bias = self.bias();
        let mut net = self.params.hidden.net(&self.x, bias);
        for (n, row) in net.iter_mut().zip(self.params.context.iter()) {
            *n += super::dot(row, &self.ctx);
        }
        for (h, n) in self.h.iter_mut().zip(net.iter()) {
            *h = math::logistic(*n);
        }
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
            && self.params.hidden.update_ok(&dh, &self.x, lr, bias)
            && weights_update_ok(&self.params.context, &dh, &self.ctx, lr);
        if !ok {
            self.health.updates_skipped = self.health.updates_skipped.saturating_add(1);
            return Update::Skipped;
        }
        self.params
            .output
            .apply_update(delta_out, &self.h, lr, bias);
        self.params.hidden.apply_update(&dh, &self.x, lr, bias);
        weights_apply_update(&mut self.params.context, &dh, &self.ctx, lr);
        Update::Applied
    }

    fn gradient(&self, delta_out: &[f32; O], grad: &mut Self::Params) {
        let bias = self.bias();
        let dh = self.hidden_deltas(delta_out);
        Dense::write_gradient(&mut grad.output, delta_out, &self.h, bias);
        Dense::write_gradient(&mut grad.hidden, &dh, &self.x, bias);
        weights_write_gradient(&mut grad.context, &dh, &self.ctx);
    }

    net_accessors!();

    fn reset_state(&mut self) {
        self.x = [0.0; I];
        self.ctx = [0.0; H];
        self.h = [0.0; H];
        self.y = [0.0; O];
    }

    state_words!(arrays: [x, ctx, h, y], scalars: []);

    fn state_is_finite(&self) -> bool {
        self.params.all_finite()
            && all_finite(&self.x)
            && all_finite(&self.ctx)
            && all_finite(&self.h)
            && all_finite(&self.y)
    }
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use crate::math::logistic;
    use crate::nets::THESIS_INIT;
    use std::vec::Vec;

    #[test]
    fn state_words_match_layout() {
        type S = Srn<12, 4, 3>;
        assert_eq!(
            S::STATE_WORDS,
            SrnParams::<12, 4, 3>::LEN + 12 + 4 + 4 + 3 + 1 + Health::WORDS
        );
        assert_eq!(SrnParams::<12, 4, 3>::LEN, 12 * 4 + 4 + 4 * 4 + 4 * 3 + 3);
        let mut n = S::new(&mut Rng::new(1), THESIS_INIT);
        let mut count = 0;
        n.for_each_word(&mut |_| count += 1);
        assert_eq!(count, S::STATE_WORDS);
        assert_eq!(S::STATE_BYTES, 4 * S::STATE_WORDS);
    }

    #[test]
    fn context_is_previous_hidden_known_values() {
        // 1 input, 1 hidden, 1 output: h_t = σ(2·x_t + 3·h_{t−1}), y = σ(−1·h_t).
        let mut p = SrnParams::<1, 1, 1>::zeroed();
        p.hidden.w = [[2.0]];
        p.context = [[3.0]];
        p.output.w = [[-1.0]];
        let mut n: Srn<1, 1, 1> = Srn::from_params(p);
        let y1 = n.forward(&[1.0]);
        let h1 = logistic(2.0);
        assert!((n.hidden()[0] - h1).abs() < 1e-7);
        assert_eq!(n.context(), &[0.0]);
        assert!((y1[0] - logistic(-h1)).abs() < 1e-7);
        let y2 = n.forward(&[0.0]);
        let h2 = logistic(3.0 * h1);
        assert_eq!(n.context()[0].to_bits(), h1.to_bits());
        assert!((n.hidden()[0] - h2).abs() < 1e-7);
        assert!((y2[0] - logistic(-h2)).abs() < 1e-7);
        n.reset_state();
        assert_eq!(n.hidden(), &[0.0]);
        let y3 = n.forward(&[1.0]);
        assert_eq!(y3[0].to_bits(), y1[0].to_bits());
    }

    #[test]
    fn backward_reduces_error_at_the_step() {
        // `base` holds a non-zero hidden state (the next context); every trial forwards
        // a clone of it, so each step sees the same context and only the weights move.
        let mut base: Srn<12, 4, 3> = Srn::new(&mut Rng::new(2), THESIS_INIT);
        base.forward(&[0.2; 12]);
        let x = [0.5f32; 12];
        let t = [0.1, 0.9, 0.1];
        let err = |net: &Srn<12, 4, 3>| -> f32 {
            let mut m = net.clone();
            let y = m.forward(&x);
            y.iter().zip(t.iter()).map(|(y, t)| (t - y) * (t - y)).sum()
        };
        let e0 = err(&base);
        for _ in 0..30 {
            let mut m = base.clone();
            let y = m.forward(&x);
            assert_eq!(
                m.backward(&Logistic::sq_error_delta(&y, &t), 0.5),
                Update::Applied
            );
            *base.params_mut() = m.params().clone();
        }
        let e1 = err(&base);
        assert!(e1 < 0.5 * e0, "{e0} -> {e1}");
    }

    #[test]
    fn determinism_and_word_round_trip() {
        let run = || {
            let mut rng = Rng::new(5);
            let mut n: GateSrn<12, 4, 3> = Srn::new(&mut rng, THESIS_INIT);
            let mut out = Vec::new();
            for _ in 0..15 {
                let x: [f32; 12] = core::array::from_fn(|_| rng.next_f32());
                let y = n.forward(&x);
                let _ = n.backward(&[0.1, -0.05, -0.05], 0.3);
                out.extend(y.iter().map(|v| v.to_bits()));
            }
            (out, n)
        };
        let (a, na) = run();
        let (b, nb) = run();
        assert_eq!(a, b);
        let mut wa = Vec::new();
        na.for_each_word_ref(&mut |w| wa.push(w));
        let mut wb = Vec::new();
        nb.for_each_word_ref(&mut |w| wb.push(w));
        assert_eq!(wa, wb);
        let mut fresh: GateSrn<12, 4, 3> = Srn::new(&mut Rng::new(77), THESIS_INIT);
        let mut it = wa.iter();
        fresh.for_each_word(&mut |w| *w = *it.next().unwrap());
        assert_eq!(fresh, na);
    }

    #[test]
    fn non_finite_guard() {
        let mut n: Srn<3, 2, 2> = Srn::new(&mut Rng::new(7), THESIS_INIT);
        let y = n.forward(&[f32::NAN, f32::NEG_INFINITY, 0.5]);
        assert!(y.iter().all(|v| v.is_finite()));
        let before = n.params().clone();
        assert_eq!(n.backward(&[f32::NAN, 0.0], 0.1), Update::Skipped);
        assert_eq!(&before, n.params());
        assert_eq!(
            n.health(),
            Health {
                inputs_sanitised: 2,
                updates_skipped: 1
            }
        );
    }
}
