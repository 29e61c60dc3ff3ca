//! [`Slp`]: single-layer perceptron `I → O` (Crill v3: 12 → 3).

use super::{Dense, Health, Logistic, Net, OutputActivation, Params, Update, all_finite, sanitise};
use crate::rng::Rng;
use core::marker::PhantomData;

/// Parameters of an [`Slp`]: one dense layer (also its gradient / momentum type).
pub type SlpParams<const I: usize, const O: usize> = Dense<I, O>;

/// Single-layer perceptron: `y = act(W x (+ b))`.
#[derive(Clone, Debug, PartialEq)]
pub struct Slp<const I: usize, const O: usize, A: OutputActivation = Logistic> {
    params: SlpParams<I, O>,
    x: [f32; I],
    y: [f32; O],
    flags: u32,
    health: Health,
    act: PhantomData<A>,
}

impl<const I: usize, const O: usize, A: OutputActivation> Slp<I, O, A> {
    /// Bytes of state (`size_of::<Self>()`).
    pub const STATE_BYTES: usize = core::mem::size_of::<Self>();
    /// Checkpoint words (`STATE_BYTES / 4`).
    pub const STATE_WORDS: usize = Self::STATE_BYTES / 4;

    /// Weights uniform in `[−w, w)` drawn from `rng` in [`Params`] order, bias off.
    pub fn new(rng: &mut Rng, w: f32) -> Self {
        let mut p = SlpParams::zeroed();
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
        params: <SlpParams<I, O> as Params>::ZERO,
        x: [0.0; I],
        y: [0.0; O],
        flags: 0,
        health: Health::ZERO,
        act: PhantomData,
    };

    /// A net with the given parameters, bias off, zero state.
    pub fn from_params(params: SlpParams<I, O>) -> Self {
        const { assert!(I > 0 && O > 0, "Slp: every layer needs a unit") };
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
}

impl<const I: usize, const O: usize, A: OutputActivation> Net<I, O> for Slp<I, O, A> {
    type Params = SlpParams<I, O>;
    type Act = A;
    const STATE_BYTES: usize = core::mem::size_of::<Self>();
    const STATE_WORDS: usize = Self::STATE_BYTES / 4;

    fn forward(&mut self, x: &[f32; I]) -> [f32; O] {
        let bad = sanitise(x, &mut self.x);
        self.health.inputs_sanitised = self.health.inputs_sanitised.saturating_add(bad);
        let mut y = self.params.net(&self.x, self.bias());
        A::activate(&mut y);
        self.y = y;
        y
    }

    fn output(&self) -> &[f32; O] {
        &self.y
    }

    fn backward(&mut self, delta_out: &[f32; O], lr: f32) -> Update {
        let bias = self.bias();
        if !self.params.update_ok(delta_out, &self.x, lr, bias) {
            self.health.updates_skipped = self.health.updates_skipped.saturating_add(1);
            return Update::Skipped;
        }
        self.params.apply_update(delta_out, &self.x, lr, bias);
        Update::Applied
    }

    fn gradient(&self, delta_out: &[f32; O], grad: &mut Self::Params) {
        Dense::write_gradient(grad, delta_out, &self.x, self.bias());
    }

    net_accessors!();

    fn reset_state(&mut self) {
        self.x = [0.0; I];
        self.y = [0.0; O];
    }

    state_words!(arrays: [x, y], scalars: []);

    fn state_is_finite(&self) -> bool {
        self.params.all_finite() && all_finite(&self.x) && all_finite(&self.y)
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
        type S = Slp<12, 3>;
        assert_eq!(S::STATE_WORDS, 12 * 3 + 3 + 12 + 3 + 1 + Health::WORDS);
        let mut n = S::new(&mut Rng::new(1), THESIS_INIT);
        let mut count = 0;
        n.for_each_word(&mut |_| count += 1);
        assert_eq!(count, S::STATE_WORDS);
        assert_eq!(S::STATE_BYTES, 4 * S::STATE_WORDS);
    }

    #[test]
    fn forward_known_values() {
        let mut p = SlpParams::<2, 2>::zeroed();
        p.w = [[1.0, -1.0], [0.5, 0.5]];
        p.b = [1.0, -1.0];
        let mut n: Slp<2, 2> = Slp::from_params(p);
        let y = n.forward(&[2.0, 1.0]);
        assert!((y[0] - logistic(1.0)).abs() < 1e-7);
        assert!((y[1] - logistic(1.5)).abs() < 1e-7);
        n.set_bias(true);
        let y = n.forward(&[2.0, 1.0]);
        assert!((y[0] - logistic(2.0)).abs() < 1e-7);
        assert!((y[1] - logistic(0.5)).abs() < 1e-7);
    }

    #[test]
    fn learns_a_single_pattern() {
        let mut n: Slp<12, 3> = Slp::new(&mut Rng::new(3), THESIS_INIT);
        let x = [0.4f32; 12];
        let t = [0.9, 0.1, 0.9];
        let err =
            |y: &[f32; 3]| -> f32 { y.iter().zip(t.iter()).map(|(y, t)| (t - y).abs()).sum() };
        let e0 = err(&n.forward(&x));
        for _ in 0..40 {
            let y = n.forward(&x);
            assert_eq!(
                n.backward(&Logistic::sq_error_delta(&y, &t), 0.5),
                Update::Applied
            );
        }
        let e1 = err(&n.forward(&x));
        assert!(e1 < 0.25 * e0, "{e0} -> {e1}");
    }

    #[test]
    fn determinism_bit_for_bit() {
        let run = || {
            let mut rng = Rng::new(4);
            let mut n: Slp<12, 3> = Slp::new(&mut rng, THESIS_INIT);
            let mut v = Vec::new();
            for _ in 0..10 {
                let x: [f32; 12] = core::array::from_fn(|_| rng.next_f32());
                let y = n.forward(&x);
                let _ = n.backward(&[0.1, 0.2, -0.3], 0.3);
                v.extend(y.iter().map(|y| y.to_bits()));
            }
            n.for_each_word_ref(&mut |w| v.push(w));
            v
        };
        assert_eq!(run(), run());
    }

    #[test]
    fn non_finite_guard() {
        let mut n: Slp<2, 1> = Slp::new(&mut Rng::new(5), THESIS_INIT);
        n.forward(&[f32::NAN, 1.0]);
        let p = n.params().clone();
        assert_eq!(n.backward(&[f32::INFINITY], 0.1), Update::Skipped);
        assert_eq!(&p, n.params());
        assert_eq!(
            n.health(),
            Health {
                inputs_sanitised: 1,
                updates_skipped: 1
            }
        );
    }
}
