//! [`SlpFeedback`]: single-layer perceptron whose inputs are `I` sensors plus `O`
//! output-feedback units (Crill v4, thesis table 1: 12 + 3 → 3).
//!
//! The feedback units hold the previous step's outputs, one-to-one. Which "outputs"
//! the thesis means (the continuous activations or the binary motor outputs it
//! mentions, "feedback from the motor outputs", §6.3) is not settled by the text, so
//! both are offered ([`FeedbackSource`]):
//! - [`FeedbackSource::Activations`] (default): at the start of `forward` the feedback
//!   units take the previous forward's output activations (Jordan-style copy);
//! - [`FeedbackSource::External`]: `forward` leaves them alone and the caller sets them
//!   with [`SlpFeedback::set_feedback`] (e.g. to the sampled CRBP action `o`).
//!
//! Learning is one step in time; the feedback units are treated as inputs.

use super::{
    Dense, Health, Logistic, Net, OutputActivation, Params, Update, all_finite, sanitise,
    weights_apply_update, weights_update_ok, weights_write_gradient,
};
use crate::impl_params;
use crate::rng::Rng;
use core::marker::PhantomData;

/// Flags-word bit: feedback is set externally (see [`FeedbackSource`]).
pub const FLAG_EXTERNAL_FEEDBACK: u32 = 2;

/// Where [`SlpFeedback`]'s feedback units get their values from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum FeedbackSource {
    /// The previous forward pass's output activations (copied at the start of forward).
    #[default]
    Activations,
    /// Whatever the caller last passed to [`SlpFeedback::set_feedback`].
    External,
}

/// Parameters of an [`SlpFeedback`] (also its gradient / momentum type).
#[derive(Clone, Debug, PartialEq)]
pub struct SlpFeedbackParams<const I: usize, const O: usize> {
    /// Sensors → outputs (with the output biases).
    pub input: Dense<I, O>,
    /// `feedback[k][j]`: weight from feedback unit `j` to output `k`.
    pub feedback: [[f32; O]; O],
}

impl_params!(SlpFeedbackParams<const I, const O> {
    input: Dense<I, O>,
    feedback: [[f32; O]; O],
});

/// SLP with output feedback: `y_t = act(W x_t + V f_t (+ b))`, `f_t = y_{t−1}` (or set
/// externally).
#[derive(Clone, Debug, PartialEq)]
pub struct SlpFeedback<const I: usize, const O: usize, A: OutputActivation = Logistic> {
    params: SlpFeedbackParams<I, O>,
    x: [f32; I],
    fb: [f32; O],
    y: [f32; O],
    flags: u32,
    health: Health,
    act: PhantomData<A>,
}

impl<const I: usize, const O: usize, A: OutputActivation> SlpFeedback<I, O, A> {
    /// Bytes of state (`size_of::<Self>()`).
    pub const STATE_BYTES: usize = core::mem::size_of::<Self>();
    /// Checkpoint words (`STATE_BYTES / 4`).
    pub const STATE_WORDS: usize = Self::STATE_BYTES / 4;

    /// Weights uniform in `[−w, w)` drawn from `rng` in [`Params`] order, bias off,
    /// feedback from activations, zero state.
    pub fn new(rng: &mut Rng, w: f32) -> Self {
        let mut p = SlpFeedbackParams::zeroed();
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
        params: <SlpFeedbackParams<I, O> as Params>::ZERO,
        x: [0.0; I],
        fb: [0.0; O],
        y: [0.0; O],
        flags: 0,
        health: Health::ZERO,
        act: PhantomData,
    };

    /// A net with the given parameters, bias off, feedback from activations, zero state.
    pub fn from_params(params: SlpFeedbackParams<I, O>) -> Self {
        const { assert!(I > 0 && O > 0, "SlpFeedback: every layer needs a unit") };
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

    /// Builder: where the feedback comes from.
    pub fn with_feedback_source(mut self, src: FeedbackSource) -> Self {
        self.set_feedback_source(src);
        self
    }

    /// Where the feedback comes from.
    pub fn feedback_source(&self) -> FeedbackSource {
        if self.flags & FLAG_EXTERNAL_FEEDBACK != 0 {
            FeedbackSource::External
        } else {
            FeedbackSource::Activations
        }
    }

    /// Sets where the feedback comes from.
    pub fn set_feedback_source(&mut self, src: FeedbackSource) {
        match src {
            FeedbackSource::Activations => self.flags &= !FLAG_EXTERNAL_FEEDBACK,
            FeedbackSource::External => self.flags |= FLAG_EXTERNAL_FEEDBACK,
        }
    }

    /// Sets the feedback units for the next forward pass (non-finite values → 0.0).
    /// Only meaningful with [`FeedbackSource::External`]; with `Activations` the next
    /// forward overwrites them.
    ///
    /// Call it *after* learning from the last forward (learning uses the feedback that
    /// forward saw).
    pub fn set_feedback(&mut self, fb: &[f32; O]) {
        let bad = sanitise(fb, &mut self.fb);
        self.health.inputs_sanitised = self.health.inputs_sanitised.saturating_add(bad);
    }

    /// The feedback units as the last forward pass saw them (or as last set).
    pub fn feedback(&self) -> &[f32; O] {
        &self.fb
    }

    /// Sensor input kept from the last forward pass (after sanitising).
    pub fn input(&self) -> &[f32; I] {
        &self.x
    }
}

impl<const I: usize, const O: usize, A: OutputActivation> Net<I, O> for SlpFeedback<I, O, A> {
    type Params = SlpFeedbackParams<I, O>;
    type Act = A;
    const STATE_BYTES: usize = core::mem::size_of::<Self>();
    const STATE_WORDS: usize = Self::STATE_BYTES / 4;

    fn forward(&mut self, x: &[f32; I]) -> [f32; O] {
        let bad = sanitise(x, &mut self.x);
        self.health.inputs_sanitised = self.health.inputs_sanitised.saturating_add(bad);
        if self.feedback_source() == FeedbackSource::Activations {
            self.fb = self.y;
        }
        let mut y = self.params.input.net(&self.x, self.bias());
        for (n, row) in y.iter_mut().zip(self.params.feedback.iter()) {
            *n += super::dot(row, &self.fb);
        }
        A::activate(&mut y);
        self.y = y;
        y
    }

    fn output(&self) -> &[f32; O] {
        &self.y
    }

    fn backward(&mut self, delta_out: &[f32; O], lr: f32) -> Update {
        let bias = self.bias();
        let ok = self.params.input.update_ok(delta_out, &self.x, lr, bias)
            && weights_update_ok(&self.params.feedback, delta_out, &self.fb, lr);
        if !ok {
            self.health.updates_skipped = self.health.updates_skipped.saturating_add(1);
            return Update::Skipped;
        }
        self.params.input.apply_update(delta_out, &self.x, lr, bias);
        weights_apply_update(&mut self.params.feedback, delta_out, &self.fb, lr);
        Update::Applied
    }

    fn gradient(&self, delta_out: &[f32; O], grad: &mut Self::Params) {
        Dense::write_gradient(&mut grad.input, delta_out, &self.x, self.bias());
        weights_write_gradient(&mut grad.feedback, delta_out, &self.fb);
    }

    net_accessors!();

    fn reset_state(&mut self) {
        self.x = [0.0; I];
        self.fb = [0.0; O];
        self.y = [0.0; O];
    }

    state_words!(arrays: [x, fb, y], scalars: []);

    fn state_is_finite(&self) -> bool {
        self.params.all_finite()
            && all_finite(&self.x)
            && all_finite(&self.fb)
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
        type S = SlpFeedback<12, 3>;
        assert_eq!(
            S::STATE_WORDS,
            12 * 3 + 3 + 3 * 3 + 12 + 3 + 3 + 1 + Health::WORDS
        );
        let mut n = S::new(&mut Rng::new(1), THESIS_INIT);
        let mut count = 0;
        n.for_each_word(&mut |_| count += 1);
        assert_eq!(count, S::STATE_WORDS);
        assert_eq!(S::STATE_BYTES, 4 * S::STATE_WORDS);
    }

    #[test]
    fn feedback_is_previous_output_known_values() {
        // y_t = σ(1·x_t + 2·y_{t−1})
        let mut p = SlpFeedbackParams::<1, 1>::zeroed();
        p.input.w = [[1.0]];
        p.feedback = [[2.0]];
        let mut n: SlpFeedback<1, 1> = SlpFeedback::from_params(p);
        let y1 = n.forward(&[0.5]);
        assert!((y1[0] - logistic(0.5)).abs() < 1e-7);
        let y2 = n.forward(&[0.5]);
        assert_eq!(n.feedback()[0].to_bits(), y1[0].to_bits());
        assert!((y2[0] - logistic(0.5 + 2.0 * y1[0])).abs() < 1e-7);
    }

    #[test]
    fn external_feedback_is_kept() {
        let mut p = SlpFeedbackParams::<1, 2>::zeroed();
        p.feedback = [[1.0, 0.0], [0.0, -1.0]];
        let mut n: SlpFeedback<1, 2> =
            SlpFeedback::from_params(p).with_feedback_source(FeedbackSource::External);
        n.forward(&[0.0]);
        n.set_feedback(&[0.9, 0.1]);
        let y = n.forward(&[0.0]);
        assert_eq!(n.feedback(), &[0.9, 0.1]);
        assert!((y[0] - logistic(0.9)).abs() < 1e-7);
        assert!((y[1] - logistic(-0.1)).abs() < 1e-7);
        n.set_feedback(&[f32::NAN, 0.1]);
        assert_eq!(n.feedback(), &[0.0, 0.1]);
    }

    #[test]
    fn learns_and_is_deterministic() {
        let run = || {
            let mut rng = Rng::new(3);
            let mut n: SlpFeedback<12, 3> = SlpFeedback::new(&mut rng, THESIS_INIT);
            let t = [0.9, 0.1, 0.1];
            let mut v = Vec::new();
            let mut first = 0.0;
            let mut last = 0.0;
            for k in 0..60 {
                let y = n.forward(&[0.3; 12]);
                let e: f32 = y.iter().zip(t.iter()).map(|(y, t)| (t - y).abs()).sum();
                if k == 0 {
                    first = e;
                }
                last = e;
                let _ = n.backward(&Logistic::sq_error_delta(&y, &t), 0.5);
                v.extend(y.iter().map(|y| y.to_bits()));
            }
            (v, first, last)
        };
        let (a, first, last) = run();
        assert!(last < 0.3 * first, "{first} -> {last}");
        assert_eq!(a, run().0);
    }

    #[test]
    fn non_finite_guard() {
        let mut n: SlpFeedback<2, 2> = SlpFeedback::new(&mut Rng::new(5), THESIS_INIT);
        n.forward(&[f32::NAN, 1.0]);
        let p = n.params().clone();
        assert_eq!(n.backward(&[f32::NAN, 0.0], 0.1), Update::Skipped);
        assert_eq!(&p, n.params());
    }
}
