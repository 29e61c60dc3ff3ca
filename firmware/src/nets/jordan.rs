//! [`Jordan`]: Jordan (1986) network — `I` inputs plus `O` *state* units holding the
//! previous outputs (with optional self-decay) → `H` hidden → `O` outputs (thesis
//! fig. 7; §4 discusses it, no study uses it).
//!
//! # Structure
//! - state units (identity, one per output): `s(t) = μ s(t − 1) + y(t − 1)`, the
//!   self-connection `μ ∈ [0, 1)` "set by hand initially and then fixed rather than
//!   learned" (fig. 7 caption); `μ = 0` (the default) makes the state a plain copy of
//!   the previous outputs. `μ < 1` keeps the state bounded (`|s| ≤ 1 / (1 − μ)` for
//!   outputs in `[0, 1]`). Fig. 7's optional inter-connections between state units are
//!   not modelled;
//! - hidden: `h(t) = σ(W_x x(t) + W_s s(t) (+ b))`, logistic;
//! - outputs: `y(t) = σ(W_y h(t) (+ b))`, logistic.
//!
//! The state advances at the *start* of [`Net::forward`]; learning is backprop one step
//! in time with the state treated as an input. As for [`super::Narx`], the state's
//! source is a [`FeedbackSource`]: the net's own outputs (default) or, for teacher
//! forcing (Jordan's own training scheme), values the caller feeds in with
//! [`Jordan::push_feedback`] after learning from each step (usually that step's target).

use super::{
    Dense, FeedbackSource, Health, Logistic, Net, Params, Update, all_finite, logistic_all,
    logistic_deltas, sanitise, slp_feedback::FLAG_EXTERNAL_FEEDBACK, weights_apply_update,
    weights_update_ok, weights_write_gradient,
};
use crate::impl_params;
use crate::rng::Rng;

/// A state self-decay `μ` outside `[0, 1)` (or NaN), handed back.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DecayError(pub f32);

impl core::fmt::Display for DecayError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "state self-decay μ = {} is not in [0, 1)", self.0)
    }
}

#[inline]
fn decay_ok(mu: f32) -> bool {
    (0.0..1.0).contains(&mu)
}

/// Parameters of a [`Jordan`] net (also its gradient / momentum type).
#[derive(Clone, Debug, PartialEq)]
pub struct JordanParams<const I: usize, const H: usize, const O: usize> {
    /// External input → hidden (with the hidden units' biases).
    pub hidden: Dense<I, H>,
    /// `state[j][k]`: weight from state unit `k` to hidden unit `j`.
    pub state: [[f32; O]; H],
    /// Hidden → output.
    pub output: Dense<H, O>,
}

impl_params!(JordanParams<const I, const H, const O> {
    hidden: Dense<I, H>,
    state: [[f32; O]; H],
    output: Dense<H, O>,
});

/// Jordan network with output-state units (see the module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct Jordan<const I: usize, const H: usize, const O: usize> {
    params: JordanParams<I, H, O>,
    x: [f32; I],
    s: [f32; O],
    h: [f32; H],
    y: [f32; O],
    decay: f32,
    flags: u32,
    health: Health,
}

impl<const I: usize, const H: usize, const O: usize> Jordan<I, H, O> {
    /// Bytes of state (`size_of::<Self>()`).
    pub const STATE_BYTES: usize = core::mem::size_of::<Self>();
    /// Checkpoint words (`STATE_BYTES / 4`).
    pub const STATE_WORDS: usize = Self::STATE_BYTES / 4;

    /// Weights uniform in `[−w, w)` drawn from `rng` in [`Params`] order, bias off,
    /// `μ = 0`, state from the outputs, zero state.
    pub fn new(rng: &mut Rng, w: f32) -> Self {
        let mut p = JordanParams::zeroed();
        p.init_uniform(rng, w);
        Self::from_params(p)
    }

    /// A net with the given parameters, bias off, `μ = 0`, state from the outputs,
    /// zero state.
    pub fn from_params(params: JordanParams<I, H, O>) -> Self {
        const { assert!(I > 0 && H > 0 && O > 0, "Jordan: every layer needs a unit") };
        Self {
            params,
            x: [0.0; I],
            s: [0.0; O],
            h: [0.0; H],
            y: [0.0; O],
            decay: 0.0,
            flags: 0,
            health: Health::default(),
        }
    }

    /// Builder: bias on or off.
    pub fn with_bias(mut self, on: bool) -> Self {
        self.set_bias(on);
        self
    }

    /// Builder: state self-decay `μ`; `μ ∉ [0, 1)` (or NaN) is refused and handed back.
    pub fn with_decay(mut self, mu: f32) -> Result<Self, DecayError> {
        self.set_decay(mu)?;
        Ok(self)
    }

    /// Builder: where the state units' values come from.
    pub fn with_feedback_source(mut self, src: FeedbackSource) -> Self {
        self.set_feedback_source(src);
        self
    }

    /// The state units' self-decay `μ`.
    pub fn decay(&self) -> f32 {
        self.decay
    }

    /// Sets `μ` (fixed, not learned); `μ ∉ [0, 1)` (or NaN) is refused.
    pub fn set_decay(&mut self, mu: f32) -> Result<(), DecayError> {
        if decay_ok(mu) {
            self.decay = mu;
            Ok(())
        } else {
            Err(DecayError(mu))
        }
    }

    /// Where the state units' values come from.
    pub fn feedback_source(&self) -> FeedbackSource {
        if self.flags & FLAG_EXTERNAL_FEEDBACK != 0 {
            FeedbackSource::External
        } else {
            FeedbackSource::Activations
        }
    }

    /// Sets where the state units' values come from.
    pub fn set_feedback_source(&mut self, src: FeedbackSource) {
        match src {
            FeedbackSource::Activations => self.flags &= !FLAG_EXTERNAL_FEEDBACK,
            FeedbackSource::External => self.flags |= FLAG_EXTERNAL_FEEDBACK,
        }
    }

    /// Feeds `v` into the state now: `s ← μ s + v` (non-finite elements become 0.0,
    /// counted). For [`FeedbackSource::External`] (teacher forcing); call it *after*
    /// learning from the last forward.
    pub fn push_feedback(&mut self, v: &[f32; O]) {
        let mut clean = [0.0f32; O];
        let bad = sanitise(v, &mut clean);
        self.health.inputs_sanitised = self.health.inputs_sanitised.saturating_add(bad);
        self.advance(&clean);
    }

    /// `s ← μ s + v`.
    fn advance(&mut self, v: &[f32; O]) {
        let mu = self.decay;
        for (s, v) in self.s.iter_mut().zip(v.iter()) {
            *s = mu * *s + *v;
        }
    }

    /// The state units as the last forward pass saw them (or as last fed).
    pub fn state(&self) -> &[f32; O] {
        &self.s
    }

    /// Input kept from the last forward pass (after sanitising).
    pub fn input(&self) -> &[f32; I] {
        &self.x
    }

    /// Hidden activations of the last forward pass.
    pub fn hidden(&self) -> &[f32; H] {
        &self.h
    }

    fn hidden_deltas(&self, delta_out: &[f32; O]) -> [f32; H] {
        logistic_deltas(&self.params.output.back(delta_out), &self.h)
    }
}

impl<const I: usize, const H: usize, const O: usize> Net<I, O> for Jordan<I, H, O> {
    type Params = JordanParams<I, H, O>;
    type Act = Logistic;
    const STATE_BYTES: usize = core::mem::size_of::<Self>();
    const STATE_WORDS: usize = Self::STATE_BYTES / 4;

    fn forward(&mut self, x: &[f32; I]) -> [f32; O] {
        let bad = sanitise(x, &mut self.x);
        self.health.inputs_sanitised = self.health.inputs_sanitised.saturating_add(bad);
        if self.feedback_source() == FeedbackSource::Activations {
            let y = self.y;
            self.advance(&y);
        }
        let bias = self.bias();
        let mut net = self.params.hidden.net(&self.x, bias);
        for (n, row) in net.iter_mut().zip(self.params.state.iter()) {
            *n += super::dot(row, &self.s);
        }
        self.h = logistic_all(&net);
        self.y = logistic_all(&self.params.output.net(&self.h, bias));
        self.y
    }

    fn output(&self) -> &[f32; O] {
        &self.y
    }

    fn backward(&mut self, delta_out: &[f32; O], lr: f32) -> Update {
        let bias = self.bias();
        let dh = self.hidden_deltas(delta_out);
        let ok = self.params.output.update_ok(delta_out, &self.h, lr, bias)
            && self.params.hidden.update_ok(&dh, &self.x, lr, bias)
            && weights_update_ok(&self.params.state, &dh, &self.s, lr);
        if !ok {
            self.health.updates_skipped = self.health.updates_skipped.saturating_add(1);
            return Update::Skipped;
        }
        self.params
            .output
            .apply_update(delta_out, &self.h, lr, bias);
        self.params.hidden.apply_update(&dh, &self.x, lr, bias);
        weights_apply_update(&mut self.params.state, &dh, &self.s, lr);
        Update::Applied
    }

    fn gradient(&self, delta_out: &[f32; O], grad: &mut Self::Params) {
        let bias = self.bias();
        let dh = self.hidden_deltas(delta_out);
        Dense::write_gradient(&mut grad.output, delta_out, &self.h, bias);
        Dense::write_gradient(&mut grad.hidden, &dh, &self.x, bias);
        weights_write_gradient(&mut grad.state, &dh, &self.s);
    }

    net_accessors!();

    fn reset_state(&mut self) {
        self.x = [0.0; I];
        self.s = [0.0; O];
        self.h = [0.0; H];
        self.y = [0.0; O];
    }

    state_words!(arrays: [x, s, h, y], scalars: [decay]);

    /// Also `false` if a restored `μ` is outside `[0, 1)`.
    fn state_is_finite(&self) -> bool {
        self.params.all_finite()
            && all_finite(&self.x)
            && all_finite(&self.s)
            && all_finite(&self.h)
            && all_finite(&self.y)
            && decay_ok(self.decay)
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
    use crate::learning::Momentum;
    use crate::learning::backprop::{sq_error, train_step_momentum};
    use crate::math::logistic;
    use crate::nets::{OutputActivation, THESIS_INIT};
    use std::vec::Vec;

    type J12 = Jordan<12, 4, 2>;

    #[test]
    fn state_words_match_layout() {
        assert_eq!(
            JordanParams::<12, 4, 2>::LEN,
            12 * 4 + 4 + 4 * 2 + 4 * 2 + 2
        );
        assert_eq!(
            J12::STATE_WORDS,
            JordanParams::<12, 4, 2>::LEN + 12 + 2 + 4 + 2 + 1 + 1 + Health::WORDS
        );
        let n = J12::new(&mut Rng::new(1), THESIS_INIT);
        let mut c = 0;
        n.for_each_word_ref(&mut |_| c += 1);
        assert_eq!(c, J12::STATE_WORDS);
        assert_eq!(J12::STATE_BYTES, 4 * J12::STATE_WORDS);
        assert_eq!(J12::STATE_BYTES, 376);
    }

    #[test]
    fn state_is_decayed_previous_output_known_values() {
        // h = σ(x + 2 s), y = σ(−h), s(t) = 0.5 s(t−1) + y(t−1).
        let mut p = JordanParams::<1, 1, 1>::zeroed();
        p.hidden.w = [[1.0]];
        p.state = [[2.0]];
        p.output.w = [[-1.0]];
        let mut n = Jordan::from_params(p).with_decay(0.5).unwrap();
        let y1 = n.forward(&[1.0])[0];
        assert_eq!(n.state(), &[0.0]);
        assert!((y1 - logistic(-logistic(1.0))).abs() < 1e-7);
        let y2 = n.forward(&[0.0])[0];
        assert_eq!(n.state()[0].to_bits(), y1.to_bits());
        assert!((y2 - logistic(-logistic(2.0 * y1))).abs() < 1e-7);
        n.forward(&[0.0]);
        assert!((n.state()[0] - (0.5 * y1 + y2)).abs() < 1e-7);
    }

    #[test]
    fn decay_is_validated_and_external_feedback_works() {
        let mut n: Jordan<2, 2, 2> = Jordan::new(&mut Rng::new(2), 0.5);
        assert_eq!(n.set_decay(1.0), Err(DecayError(1.0)));
        assert!(n.set_decay(f32::NAN).is_err());
        assert_eq!(n.decay(), 0.0);
        assert!(std::format!("{}", DecayError(1.0)).contains("[0, 1)"));
        let mut n = n
            .with_decay(0.5)
            .unwrap()
            .with_feedback_source(FeedbackSource::External);
        n.forward(&[0.1, 0.2]);
        assert_eq!(n.state(), &[0.0, 0.0]);
        n.push_feedback(&[1.0, f32::NAN]);
        n.push_feedback(&[0.0, 0.5]);
        n.forward(&[0.1, 0.2]);
        assert_eq!(n.state(), &[0.5, 0.5]);
        assert_eq!(n.health().inputs_sanitised, 1);
    }

    #[test]
    fn backward_equals_gradient_step() {
        let mut a: Jordan<3, 3, 2> = Jordan::new(&mut Rng::new(4), 0.5)
            .with_bias(true)
            .with_decay(0.4)
            .unwrap();
        for x in [[0.1, 0.7, 0.3], [0.9, 0.2, 0.4]] {
            a.forward(&x);
        }
        let mut b = a.clone();
        let d = [0.2, -0.1];
        let mut g = JordanParams::zeroed();
        b.gradient(&d, &mut g);
        b.params_mut().zip_mut(&g, &mut |w, g| *w -= 0.3 * g);
        assert_eq!(a.backward(&d, 0.3), Update::Applied);
        let mut max = 0.0f32;
        let mut pa = a.params().clone();
        pa.zip_mut(b.params(), &mut |x, y| max = max.max((*x - y).abs()));
        assert!(max < 1e-7, "{max}");
    }

    fn cue_sequence(cue: usize, delay: usize) -> Vec<([f32; 3], [f32; 1])> {
        let t = [if cue == 0 { 0.9 } else { 0.1 }];
        (0..=delay)
            .map(|k| {
                let mut x = [0.0, 0.0, 1.0];
                if k == 0 {
                    x[cue] = 1.0;
                }
                (x, t)
            })
            .collect()
    }

    fn closed_loop_error(n: &Jordan<3, 4, 1>, delay: usize) -> f32 {
        let mut worst = 0.0f32;
        for cue in 0..2 {
            let mut m = n.clone().with_feedback_source(FeedbackSource::Activations);
            m.reset_state();
            for (x, t) in cue_sequence(cue, delay) {
                worst = worst.max((m.forward(&x)[0] - t[0]).abs());
            }
        }
        worst
    }

    #[test]
    fn remembers_a_cue_through_its_output_state() {
        const DELAY: usize = 5;
        const EPOCH_CAP: usize = 20_000;
        let mut n: Jordan<3, 4, 1> =
            Jordan::new(&mut Rng::new(3), 0.5).with_feedback_source(FeedbackSource::External);
        let e0 = closed_loop_error(&n, DELAY);
        assert!(e0 > 0.3, "the untrained net already solves it ({e0})");
        let mut m: Momentum<JordanParams<3, 4, 1>> = Momentum::new(0.5);
        let mut done = None;
        for epoch in 0..EPOCH_CAP {
            for cue in 0..2 {
                n.reset_state();
                for (x, t) in cue_sequence((cue + epoch) % 2, DELAY) {
                    train_step_momentum(&mut n, &mut m, &x, &t, 0.3);
                    n.push_feedback(&t);
                }
            }
            if closed_loop_error(&n, DELAY) < 0.3 {
                done = Some(epoch);
                break;
            }
        }
        assert!(
            done.is_some(),
            "closed-loop cue memory over {DELAY} steps not reached in {EPOCH_CAP} epochs \
             (error {})",
            closed_loop_error(&n, DELAY)
        );
    }

    #[test]
    fn training_reduces_error_on_a_sequence() {
        let mut n: J12 = Jordan::new(&mut Rng::new(8), THESIS_INIT);
        let mut m: Momentum<JordanParams<12, 4, 2>> = Momentum::new(0.9);
        let seq: Vec<([f32; 12], [f32; 2])> = (0..6)
            .map(|k| {
                let x = core::array::from_fn(|i| ((i + k) % 4) as f32 / 4.0);
                let t = if k < 3 { [0.9, 0.1] } else { [0.1, 0.9] };
                (x, t)
            })
            .collect();
        let err = |n: &J12| -> f32 {
            let mut c = n.clone();
            c.reset_state();
            seq.iter().map(|(x, t)| sq_error(&c.forward(x), t)).sum()
        };
        let e0 = err(&n);
        for _ in 0..200 {
            n.reset_state();
            for (x, t) in &seq {
                train_step_momentum(&mut n, &mut m, x, t, 0.3);
            }
        }
        let e1 = err(&n);
        assert!(e1 < 0.3 * e0, "{e0} -> {e1}");
    }

    #[test]
    fn determinism_and_word_round_trip() {
        let run = || {
            let mut rng = Rng::new(5);
            let mut n: J12 = Jordan::new(&mut rng, THESIS_INIT).with_decay(0.3).unwrap();
            let mut out = Vec::new();
            for _ in 0..15 {
                let x: [f32; 12] = core::array::from_fn(|_| rng.next_f32());
                let y = n.forward(&x);
                let d = Logistic::sq_error_delta(&y, &[0.9, 0.1]);
                let _ = n.backward(&d, 0.3);
                out.extend(y.iter().map(|v| v.to_bits()));
            }
            (out, n)
        };
        let (a, na) = run();
        let (b, _) = run();
        assert_eq!(a, b);
        let mut wa = Vec::new();
        na.for_each_word_ref(&mut |w| wa.push(w));
        let mut wm = Vec::new();
        na.clone().for_each_word(&mut |w| wm.push(*w));
        assert_eq!(wa, wm);
        let mut fresh: J12 = Jordan::new(&mut Rng::new(77), THESIS_INIT)
            .with_feedback_source(FeedbackSource::External);
        let mut it = wa.iter();
        fresh.for_each_word(&mut |w| *w = *it.next().unwrap());
        assert_eq!(fresh, na);
        let x = [0.4f32; 12];
        let (mut c1, mut c2) = (na.clone(), fresh);
        assert_eq!(
            c1.forward(&x).map(f32::to_bits),
            c2.forward(&x).map(f32::to_bits)
        );
    }

    #[test]
    fn non_finite_guard_and_bad_restored_decay() {
        let mut n: Jordan<3, 2, 2> = Jordan::new(&mut Rng::new(7), THESIS_INIT);
        let y = n.forward(&[f32::NAN, f32::INFINITY, 0.5]);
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
        let mut words = Vec::new();
        n.for_each_word_ref(&mut |w| words.push(w));
        let di = JordanParams::<3, 2, 2>::LEN + 3 + 2 + 2 + 2;
        words[di] = 2.0f32.to_bits();
        let mut it = words.iter();
        n.for_each_word(&mut |w| *w = *it.next().unwrap());
        assert_eq!(n.decay(), 2.0);
        assert!(!n.state_is_finite());
    }

    #[test]
    fn arbitrary_values_never_poison_the_net() {
        use crate::nets::esrn::test_support::exercise_arbitrary;
        let n: J12 = Jordan::new(&mut Rng::new(12), THESIS_INIT)
            .with_bias(true)
            .with_decay(0.9)
            .unwrap();
        exercise_arbitrary(n, 1, 2000, |_, _| {});
        let n: J12 = Jordan::new(&mut Rng::new(13), THESIS_INIT)
            .with_feedback_source(FeedbackSource::External);
        exercise_arbitrary(n, 2, 2000, |n, d| n.push_feedback(d));
    }

    #[test]
    fn reset_state_zeroes_activations_only() {
        let mut n: J12 = Jordan::new(&mut Rng::new(9), THESIS_INIT);
        let p = n.params().clone();
        n.forward(&[1.0; 12]);
        n.forward(&[1.0; 12]);
        n.reset_state();
        assert_eq!(n.state(), &[0.0; 2]);
        assert_eq!(n.output(), &[0.0; 2]);
        assert_eq!(&p, n.params());
    }
}
