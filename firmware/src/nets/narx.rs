//! [`Narx`]: NARX net of thesis table 10 — `I` inputs plus `K × O` "plan" units holding
//! the `O` motor outputs at `t−1 … t−K` (output delay lines) → `H` hidden → `O` outputs
//! (study 2: 12 + 3 × 2 → 4 → 2).
//!
//! # Structure
//! - plan units (identity): `z_k(t) = y(t − 1 − k)` for `k = 0 … K−1`, i.e. delay line
//!   `k` holds the outputs `k + 1` steps back;
//! - hidden: `h(t) = σ(W_x x(t) + Σ_k W_k z_k(t) (+ b))`, logistic;
//! - outputs: `y(t) = σ(W_y h(t) (+ b))`, logistic.
//!
//! The delay lines shift at the *start* of [`Net::forward`] (`z_{k} ← z_{k−1}`,
//! `z_0 ← y(t−1)`), so learning between two forwards sees the plan the last forward used;
//! learning is backprop one step in time with the plan units treated as inputs (as the
//! thesis trained every ch. 9 net; the NARX literature's BPTT is not used). After
//! [`Net::reset_state`] every delay line holds 0.
//!
//! # Teacher forcing (documented option)
//! Where the plan units get their values is a [`FeedbackSource`] (as for
//! [`super::SlpFeedback`]):
//! - [`FeedbackSource::Activations`] (default, closed loop): `forward` shifts the net's
//!   own previous output activations in;
//! - [`FeedbackSource::External`]: `forward` leaves the delay lines alone and the caller
//!   shifts values in with [`Narx::push_feedback`]. Supervised training with teacher
//!   forcing pushes the *targets* of each step after learning from it (forward `x_t`,
//!   backward towards `t_t`, `push_feedback(t_t)`, forward `x_{t+1}` …), so the delay
//!   lines hold the demonstrated motor outputs; a controller running the trained net
//!   can either switch back to `Activations` or push the motor values it actually sent
//!   (push the same encoding the targets used, e.g. 0.9 / 0.1).
//!
//! The thesis does not say which it used; teacher forcing is the usual way to train a
//! NARX net off-line and is what "the delay lines hold the targets during supervised
//! training" means here.

use super::{
    Dense, FeedbackSource, Health, Logistic, Net, Params, Update, all_finite, logistic_all,
    logistic_deltas, sanitise, slp_feedback::FLAG_EXTERNAL_FEEDBACK, weights_apply_update,
    weights_update_ok, weights_write_gradient,
};
use crate::impl_params;
use crate::rng::Rng;

/// Parameters of a [`Narx`] (also its gradient / momentum type).
#[derive(Clone, Debug, PartialEq)]
pub struct NarxParams<const I: usize, const K: usize, const H: usize, const O: usize> {
    /// External input → hidden (with the hidden units' biases).
    pub hidden: Dense<I, H>,
    /// `plan[k][j][o]`: weight from plan unit (output `o` at `t − 1 − k`) to hidden `j`.
    pub plan: [[[f32; O]; H]; K],
    /// Hidden → output.
    pub output: Dense<H, O>,
}

impl_params!(NarxParams<const I, const K, const H, const O> {
    hidden: Dense<I, H>,
    plan: [[[f32; O]; H]; K],
    output: Dense<H, O>,
});

/// NARX net with `K` output delay lines (see the module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct Narx<const I: usize, const K: usize, const H: usize, const O: usize> {
    params: NarxParams<I, K, H, O>,
    x: [f32; I],
    plan: [[f32; O]; K],
    h: [f32; H],
    y: [f32; O],
    flags: u32,
    health: Health,
}

/// Shifts `v` into delay line 0, everything else one line further back (the oldest
/// falls off).
#[inline]
fn shift_in<const O: usize, const K: usize>(plan: &mut [[f32; O]; K], v: &[f32; O]) {
    if K > 0 {
        plan.rotate_right(1);
    }
    if let Some(first) = plan.first_mut() {
        *first = *v;
    }
}

impl<const I: usize, const K: usize, const H: usize, const O: usize> Narx<I, K, H, O> {
    /// Bytes of state (`size_of::<Self>()`).
    pub const STATE_BYTES: usize = core::mem::size_of::<Self>();
    /// Checkpoint words (`STATE_BYTES / 4`).
    pub const STATE_WORDS: usize = Self::STATE_BYTES / 4;

    /// Weights uniform in `[−w, w)` drawn from `rng` in [`Params`] order, bias off,
    /// plan fed from the outputs, zero state.
    pub fn new(rng: &mut Rng, w: f32) -> Self {
        let mut p = NarxParams::zeroed();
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
    /// (Unlike [`Self::from_params`] it leaves the net's defaults zero too.)
    pub const ZERO: Self = Self {
        params: <NarxParams<I, K, H, O> as Params>::ZERO,
        x: [0.0; I],
        plan: [[0.0; O]; K],
        h: [0.0; H],
        y: [0.0; O],
        flags: 0,
        health: Health::ZERO,
    };

    /// A net with the given parameters, bias off, plan fed from the outputs, zero state.
    pub fn from_params(params: NarxParams<I, K, H, O>) -> Self {
        const {
            assert!(I > 0 && H > 0 && O > 0, "Narx: every layer needs a unit");
            assert!(K > 0, "Narx: at least one output delay line");
        };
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

    /// Builder: where the plan units' values come from (see the module docs).
    pub fn with_feedback_source(mut self, src: FeedbackSource) -> Self {
        self.set_feedback_source(src);
        self
    }

    /// Where the plan units' values come from.
    pub fn feedback_source(&self) -> FeedbackSource {
        if self.flags & FLAG_EXTERNAL_FEEDBACK != 0 {
            FeedbackSource::External
        } else {
            FeedbackSource::Activations
        }
    }

    /// Sets where the plan units' values come from.
    pub fn set_feedback_source(&mut self, src: FeedbackSource) {
        match src {
            FeedbackSource::Activations => self.flags &= !FLAG_EXTERNAL_FEEDBACK,
            FeedbackSource::External => self.flags |= FLAG_EXTERNAL_FEEDBACK,
        }
    }

    /// Shifts `v` into the delay lines now (line 0 ← `v`, the oldest line falls off);
    /// non-finite elements become 0.0 (counted). For [`FeedbackSource::External`]
    /// (teacher forcing): call it *after* learning from the last forward. With
    /// `Activations` the next forward shifts again, so do not mix the two.
    pub fn push_feedback(&mut self, v: &[f32; O]) {
        let mut clean = [0.0f32; O];
        let bad = sanitise(v, &mut clean);
        self.health.inputs_sanitised = self.health.inputs_sanitised.saturating_add(bad);
        shift_in(&mut self.plan, &clean);
    }

    /// The plan units as the last forward pass saw them (or as last pushed):
    /// `plan()[k]` = outputs `k + 1` steps back.
    pub fn plan(&self) -> &[[f32; O]; K] {
        &self.plan
    }

    /// Input kept from the last forward pass (after sanitising).
    pub fn input(&self) -> &[f32; I] {
        &self.x
    }

    /// Hidden activations of the last forward pass.
    pub fn hidden(&self) -> &[f32; H] {
        &self.h
    }

    /// Hidden error terms for an output error term (from the kept state).
    fn hidden_deltas(&self, delta_out: &[f32; O]) -> [f32; H] {
        logistic_deltas(&self.params.output.back(delta_out), &self.h)
    }
}

impl<const I: usize, const K: usize, const H: usize, const O: usize> Net<I, O>
    for Narx<I, K, H, O>
{
    type Params = NarxParams<I, K, H, O>;
    type Act = Logistic;
    const STATE_BYTES: usize = core::mem::size_of::<Self>();
    const STATE_WORDS: usize = Self::STATE_BYTES / 4;

    fn forward(&mut self, x: &[f32; I]) -> [f32; O] {
        let bad = sanitise(x, &mut self.x);
        self.health.inputs_sanitised = self.health.inputs_sanitised.saturating_add(bad);
        if self.feedback_source() == FeedbackSource::Activations {
            let y = self.y;
            shift_in(&mut self.plan, &y);
        }
        let bias = self.bias();
        let mut net = self.params.hidden.net(&self.x, bias);
        for (wk, zk) in self.params.plan.iter().zip(self.plan.iter()) {
            for (n, row) in net.iter_mut().zip(wk.iter()) {
                *n += super::dot(row, zk);
            }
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
            && self
                .params
                .plan
                .iter()
                .zip(self.plan.iter())
                .all(|(wk, zk)| weights_update_ok(wk, &dh, zk, lr));
        if !ok {
            self.health.updates_skipped = self.health.updates_skipped.saturating_add(1);
            return Update::Skipped;
        }
        self.params
            .output
            .apply_update(delta_out, &self.h, lr, bias);
        self.params.hidden.apply_update(&dh, &self.x, lr, bias);
        for (wk, zk) in self.params.plan.iter_mut().zip(self.plan.iter()) {
            weights_apply_update(wk, &dh, zk, lr);
        }
        Update::Applied
    }

    fn gradient(&self, delta_out: &[f32; O], grad: &mut Self::Params) {
        let bias = self.bias();
        let dh = self.hidden_deltas(delta_out);
        Dense::write_gradient(&mut grad.output, delta_out, &self.h, bias);
        Dense::write_gradient(&mut grad.hidden, &dh, &self.x, bias);
        for (gk, zk) in grad.plan.iter_mut().zip(self.plan.iter()) {
            weights_write_gradient(gk, &dh, zk);
        }
    }

    net_accessors!();

    fn reset_state(&mut self) {
        self.x = [0.0; I];
        self.plan = [[0.0; O]; K];
        self.h = [0.0; H];
        self.y = [0.0; O];
    }

    state_words!(arrays: [x, plan, h, y], scalars: []);

    fn state_is_finite(&self) -> bool {
        self.params.all_finite()
            && all_finite(&self.x)
            && all_finite(self.plan.as_flattened())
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
    use crate::learning::Momentum;
    use crate::learning::backprop::{sq_error, train_step_momentum};
    use crate::math::logistic;
    use crate::nets::{OutputActivation, THESIS_INIT};
    use std::vec::Vec;

    type Study2 = Narx<12, 3, 4, 2>;

    #[test]
    fn state_words_match_layout() {
        assert_eq!(
            NarxParams::<12, 3, 4, 2>::LEN,
            12 * 4 + 4 + 3 * 4 * 2 + 4 * 2 + 2
        );
        assert_eq!(
            Study2::STATE_WORDS,
            NarxParams::<12, 3, 4, 2>::LEN + 12 + 3 * 2 + 4 + 2 + 1 + Health::WORDS
        );
        let n = Study2::new(&mut Rng::new(1), THESIS_INIT);
        let mut c = 0;
        n.for_each_word_ref(&mut |_| c += 1);
        assert_eq!(c, Study2::STATE_WORDS);
        assert_eq!(Study2::STATE_BYTES, 4 * Study2::STATE_WORDS);
        assert_eq!(Study2::STATE_BYTES, 452);
    }

    #[test]
    fn delay_lines_hold_previous_outputs_known_values() {
        // 1 input, K = 2, 1 hidden, 1 output:
        // h = σ(1·x + 2·y(t−1) + 3·y(t−2)), y = σ(−1·h).
        let mut p = NarxParams::<1, 2, 1, 1>::zeroed();
        p.hidden.w = [[1.0]];
        p.plan = [[[2.0]], [[3.0]]];
        p.output.w = [[-1.0]];
        let mut n = Narx::from_params(p);
        let y1 = n.forward(&[0.5])[0];
        assert_eq!(n.plan(), &[[0.0], [0.0]]);
        assert!((y1 - logistic(-logistic(0.5))).abs() < 1e-7);
        let y2 = n.forward(&[0.0])[0];
        assert_eq!(n.plan()[0][0].to_bits(), y1.to_bits());
        assert_eq!(n.plan()[1][0], 0.0);
        assert!((y2 - logistic(-logistic(2.0 * y1))).abs() < 1e-7);
        let y3 = n.forward(&[0.0])[0];
        assert_eq!(n.plan(), &[[y2], [y1]]);
        assert!((y3 - logistic(-logistic(2.0 * y2 + 3.0 * y1))).abs() < 1e-6);
        n.forward(&[0.0]);
        assert_eq!(n.plan(), &[[y3], [y2]], "the oldest output falls off");
    }

    #[test]
    fn external_feedback_is_teacher_forcing() {
        let mut n: Narx<2, 3, 2, 2> =
            Narx::new(&mut Rng::new(2), 0.5).with_feedback_source(FeedbackSource::External);
        n.forward(&[0.1, 0.2]);
        assert_eq!(n.plan(), &[[0.0; 2]; 3]);
        n.push_feedback(&[0.9, 0.1]);
        n.push_feedback(&[0.1, f32::NAN]);
        n.forward(&[0.1, 0.2]);
        n.forward(&[0.1, 0.2]);
        assert_eq!(n.plan(), &[[0.1, 0.0], [0.9, 0.1], [0.0, 0.0]]);
        assert_eq!(n.health().inputs_sanitised, 1);
    }

    #[test]
    fn backward_equals_gradient_step() {
        let mut a: Narx<3, 2, 3, 2> = Narx::new(&mut Rng::new(4), 0.5).with_bias(true);
        for x in [[0.1, 0.7, 0.3], [0.9, 0.2, 0.4], [0.5, 0.5, 0.1]] {
            a.forward(&x);
        }
        let mut b = a.clone();
        let d = [0.2, -0.1];
        let mut g = NarxParams::zeroed();
        b.gradient(&d, &mut g);
        b.params_mut().zip_mut(&g, &mut |w, g| *w -= 0.3 * g);
        assert_eq!(a.backward(&d, 0.3), Update::Applied);
        let mut max = 0.0f32;
        let mut pa = a.params().clone();
        pa.zip_mut(b.params(), &mut |x, y| max = max.max((*x - y).abs()));
        assert!(max < 1e-7, "{max}");
        assert!(g.plan.as_flattened().iter().flatten().any(|v| *v != 0.0));
    }

    /// Cue at step 0 (input 0 or 1), blank afterwards (input 2 constant 1): the output
    /// must say which cue it was at every step. Memory can live in the delay lines.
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

    fn closed_loop_error(n: &Narx<3, 3, 4, 1>, delay: usize) -> f32 {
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
    fn remembers_a_cue_through_its_delay_lines_after_teacher_forced_training() {
        const DELAY: usize = 6;
        const EPOCH_CAP: usize = 20_000;
        let mut n: Narx<3, 3, 4, 1> =
            Narx::new(&mut Rng::new(3), 0.5).with_feedback_source(FeedbackSource::External);
        let e0 = closed_loop_error(&n, DELAY);
        assert!(e0 > 0.3, "the untrained net already solves it ({e0})");
        let mut m: Momentum<NarxParams<3, 3, 4, 1>> = Momentum::new(0.5);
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
    fn training_reduces_error_on_a_sequence_with_thesis_settings() {
        let mut n: Study2 = Narx::new(&mut Rng::new(8), THESIS_INIT);
        let mut m: Momentum<NarxParams<12, 3, 4, 2>> = Momentum::new(0.9);
        let seq: Vec<([f32; 12], [f32; 2])> = (0..6)
            .map(|k| {
                let x = core::array::from_fn(|i| ((i + k) % 4) as f32 / 4.0);
                let t = if k < 3 { [0.9, 0.1] } else { [0.1, 0.9] };
                (x, t)
            })
            .collect();
        let err = |n: &Study2| -> f32 {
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
            let mut n: Study2 = Narx::new(&mut rng, THESIS_INIT);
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
        let mut fresh: Study2 = Narx::new(&mut Rng::new(77), THESIS_INIT)
            .with_feedback_source(FeedbackSource::External)
            .with_bias(true);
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
    fn non_finite_guard() {
        let mut n: Narx<3, 2, 2, 2> = Narx::new(&mut Rng::new(7), THESIS_INIT);
        let y = n.forward(&[f32::NAN, f32::INFINITY, 0.5]);
        assert!(y.iter().all(|v| v.is_finite()));
        let before = n.params().clone();
        assert_eq!(n.backward(&[f32::NAN, 0.0], 0.1), Update::Skipped);
        assert_eq!(n.backward(&[f32::MAX, 0.1], f32::MAX), Update::Skipped);
        assert_eq!(&before, n.params());
        assert_eq!(
            n.health(),
            Health {
                inputs_sanitised: 2,
                updates_skipped: 2
            }
        );
        assert!(n.state_is_finite());
    }

    #[test]
    fn arbitrary_values_never_poison_the_net() {
        use crate::nets::esrn::test_support::exercise_arbitrary;
        let n: Study2 = Narx::new(&mut Rng::new(12), THESIS_INIT).with_bias(true);
        exercise_arbitrary(n, 1, 2000, |_, _| {});
        let n: Study2 = Narx::new(&mut Rng::new(13), THESIS_INIT)
            .with_feedback_source(FeedbackSource::External);
        exercise_arbitrary(n, 2, 2000, |n, d| n.push_feedback(d));
    }

    #[test]
    fn reset_state_clears_the_delay_lines() {
        let mut n: Study2 = Narx::new(&mut Rng::new(9), THESIS_INIT);
        let p = n.params().clone();
        for _ in 0..4 {
            n.forward(&[1.0; 12]);
        }
        assert!(n.plan().iter().flatten().all(|v| *v != 0.0));
        n.reset_state();
        assert_eq!(n.plan(), &[[0.0; 2]; 3]);
        assert_eq!(n.output(), &[0.0; 2]);
        assert_eq!(&p, n.params());
    }
}
