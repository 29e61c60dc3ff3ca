//! [`Sdm`]: the simple dynamic memory of thesis table 9 (after Port, Cummins & McAuley
//! 1995) — an input layer of `I` identity units fed by the sensors one-to-one and by an
//! *input-state* layer (a copy of the input layer's previous activations), then `O`
//! logistic outputs (study 2: 12 → 2).
//!
//! # Structure (eq. 9.1 with the tables' identity activation)
//! With `s(t) = u(t − 1)` the input-state layer and `u(t)` the input layer:
//!
//! `u_i(t) = α s_i(t) + Σ_j w_ij s_j(t) + x_i(t) (+ b_i)`  (eq. 9.1, squash = identity)
//!
//! `y(t) = σ(W_y u(t) (+ b))`.
//!
//! Table 9's input state column reads "one-to-one with input units (feedback)", the
//! input column "fully with input state layer": the one-to-one feedback is the copy
//! `s(t) = u(t − 1)` (decay `α` on the diagonal, eq. 9.1's `α y_i(t)`), the full
//! connections are the trainable weights `w_ij`. Table 9 gives the input-state
//! activation as *identity* while eq. 9.1 writes "squash"; the tables are followed.
//! As a safety net (identity units with recurrent weights can diverge) every input unit
//! is clamped to `±`[`STATE_LIMIT`]; where it clamps its derivative is 0. The limit is
//! far beyond anything the thesis settings reach (inputs in `[0, 1]`, weights ±0.1).
//!
//! # Training (documented interpretation)
//! - `α` is a fixed runtime parameter, not learned ([`Sdm::set_alpha`], `α ∈ [0, 1]`);
//!   the thesis sets it to **0** "in both training and testing" (§9.3.5), the default.
//! - The input-state weights `w_ij` (and the output weights) are trained by backprop one
//!   step in time, as all ch. 9 nets: the input state `s(t)` is treated as an input, so
//!   `Δw_ij = lr · δ_{u,i} · s_j` with `δ_u = W_yᵀ δ_y` (identity derivative). With
//!   `α = 0` these weights are the net's only memory.
//! - The state advances at the *start* of [`Net::forward`] (`s ← u`), so learning
//!   between two forwards uses the state that forward saw. [`Net::reset_state`] zeroes it.

use super::{Dense, Health, Logistic, Net, Params, Update, all_finite, logistic_all, sanitise};
use crate::impl_params;
use crate::rng::Rng;

/// Input units are clamped to `[−STATE_LIMIT, STATE_LIMIT]` (see the module docs).
pub const STATE_LIMIT: f32 = 1.0e3;

/// A decay rate `α` outside `[0, 1]` (or NaN), handed back.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AlphaError(pub f32);

impl core::fmt::Display for AlphaError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "input-state decay α = {} is not in [0, 1]", self.0)
    }
}

/// `true` if `a ∈ [0, 1]` (NaN is not).
#[inline]
pub(crate) fn alpha_ok(a: f32) -> bool {
    (0.0..=1.0).contains(&a)
}

/// Input layer of eq. 9.1: `u = clamp(x + α s + W s (+ b))`.
#[inline]
pub(crate) fn input_layer<const I: usize>(
    w: &Dense<I, I>,
    x: &[f32; I],
    s: &[f32; I],
    alpha: f32,
    bias: bool,
) -> [f32; I] {
    let mut u = w.net(s, bias);
    for ((u, x), s) in u.iter_mut().zip(x.iter()).zip(s.iter()) {
        let v = *u + *x + alpha * *s;
        // NaN (only from non-finite restored weights) reads as 0, like the math policy.
        *u = if v.is_nan() {
            0.0
        } else {
            v.clamp(-STATE_LIMIT, STATE_LIMIT)
        };
    }
    u
}

/// Input-layer error terms `δ_u = back ⊙ clamp'(u)` (identity: 1 inside the limit).
#[inline]
pub(crate) fn input_deltas<const I: usize>(back: &[f32; I], u: &[f32; I]) -> [f32; I] {
    let mut d = [0.0f32; I];
    for ((d, b), u) in d.iter_mut().zip(back.iter()).zip(u.iter()) {
        *d = if u.abs() < STATE_LIMIT { *b } else { 0.0 };
    }
    d
}

/// Parameters of an [`Sdm`] (also its gradient / momentum type).
#[derive(Clone, Debug, PartialEq)]
pub struct SdmParams<const I: usize, const O: usize> {
    /// `state.w[i][j]`: weight from input-state unit `j` to input unit `i` (with the
    /// input units' biases, eq. 9.1's optional bias).
    pub state: Dense<I, I>,
    /// Input layer → outputs.
    pub output: Dense<I, O>,
}

impl_params!(SdmParams<const I, const O> { state: Dense<I, I>, output: Dense<I, O> });

/// Simple dynamic memory: input-state layer (decay `α`, trainable full connections) →
/// `I` identity input units → `O` logistic outputs (see the module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct Sdm<const I: usize, const O: usize> {
    params: SdmParams<I, O>,
    s: [f32; I],
    u: [f32; I],
    y: [f32; O],
    alpha: f32,
    flags: u32,
    health: Health,
}

impl<const I: usize, const O: usize> Sdm<I, O> {
    /// Bytes of state (`size_of::<Self>()`).
    pub const STATE_BYTES: usize = core::mem::size_of::<Self>();
    /// Checkpoint words (`STATE_BYTES / 4`).
    pub const STATE_WORDS: usize = Self::STATE_BYTES / 4;

    /// Weights uniform in `[−w, w)` drawn from `rng` in [`Params`] order, bias off,
    /// `α = 0` (thesis), zero state.
    pub fn new(rng: &mut Rng, w: f32) -> Self {
        let mut p = SdmParams::zeroed();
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
        params: <SdmParams<I, O> as Params>::ZERO,
        s: [0.0; I],
        u: [0.0; I],
        y: [0.0; O],
        alpha: 0.0,
        flags: 0,
        health: Health::ZERO,
    };

    /// A net with the given parameters, bias off, `α = 0`, zero state.
    pub fn from_params(params: SdmParams<I, O>) -> Self {
        const { assert!(I > 0 && O > 0, "Sdm: every layer needs a unit") };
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

    /// Builder: decay `α`; `α ∉ [0, 1]` (or NaN) is refused and handed back.
    pub fn with_alpha(mut self, alpha: f32) -> Result<Self, AlphaError> {
        self.set_alpha(alpha)?;
        Ok(self)
    }

    /// The input-state decay `α` (eq. 9.1).
    pub fn alpha(&self) -> f32 {
        self.alpha
    }

    /// Sets `α` (fixed during learning); `α ∉ [0, 1]` (or NaN) is refused.
    pub fn set_alpha(&mut self, alpha: f32) -> Result<(), AlphaError> {
        if alpha_ok(alpha) {
            self.alpha = alpha;
            Ok(())
        } else {
            Err(AlphaError(alpha))
        }
    }

    /// The input-state layer as the last forward pass saw it (`u(t − 1)`).
    pub fn input_state(&self) -> &[f32; I] {
        &self.s
    }

    /// Input-layer activations of the last forward pass (`u(t)`, the next state).
    pub fn input_layer(&self) -> &[f32; I] {
        &self.u
    }
}

impl<const I: usize, const O: usize> Net<I, O> for Sdm<I, O> {
    type Params = SdmParams<I, O>;
    type Act = Logistic;
    const STATE_BYTES: usize = core::mem::size_of::<Self>();
    const STATE_WORDS: usize = Self::STATE_BYTES / 4;

    fn forward(&mut self, x: &[f32; I]) -> [f32; O] {
        let mut xs = [0.0f32; I];
        let bad = sanitise(x, &mut xs);
        self.health.inputs_sanitised = self.health.inputs_sanitised.saturating_add(bad);
        self.s = self.u;
        let bias = self.bias();
        self.u = input_layer(&self.params.state, &xs, &self.s, self.alpha, bias);
        self.y = logistic_all(&self.params.output.net(&self.u, bias));
        self.y
    }

    fn output(&self) -> &[f32; O] {
        &self.y
    }

    fn backward(&mut self, delta_out: &[f32; O], lr: f32) -> Update {
        let bias = self.bias();
        let du = input_deltas(&self.params.output.back(delta_out), &self.u);
        let ok = self.params.output.update_ok(delta_out, &self.u, lr, bias)
            && self.params.state.update_ok(&du, &self.s, lr, bias);
        if !ok {
            self.health.updates_skipped = self.health.updates_skipped.saturating_add(1);
            return Update::Skipped;
        }
        self.params
            .output
            .apply_update(delta_out, &self.u, lr, bias);
        self.params.state.apply_update(&du, &self.s, lr, bias);
        Update::Applied
    }

    fn gradient(&self, delta_out: &[f32; O], grad: &mut Self::Params) {
        let bias = self.bias();
        let du = input_deltas(&self.params.output.back(delta_out), &self.u);
        Dense::write_gradient(&mut grad.output, delta_out, &self.u, bias);
        Dense::write_gradient(&mut grad.state, &du, &self.s, bias);
    }

    net_accessors!();

    fn reset_state(&mut self) {
        self.s = [0.0; I];
        self.u = [0.0; I];
        self.y = [0.0; O];
    }

    state_words!(arrays: [s, u, y], scalars: [alpha]);

    /// Also `false` if a restored `α` is outside `[0, 1]`.
    fn state_is_finite(&self) -> bool {
        self.params.all_finite()
            && all_finite(&self.s)
            && all_finite(&self.u)
            && all_finite(&self.y)
            && alpha_ok(self.alpha)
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

    type Study2 = Sdm<12, 2>;

    #[test]
    fn state_words_match_layout() {
        assert_eq!(SdmParams::<12, 2>::LEN, 12 * 12 + 12 + 12 * 2 + 2);
        assert_eq!(
            Study2::STATE_WORDS,
            SdmParams::<12, 2>::LEN + 12 + 12 + 2 + 1 + 1 + Health::WORDS
        );
        let n = Study2::new(&mut Rng::new(1), THESIS_INIT);
        let mut c = 0;
        n.for_each_word_ref(&mut |_| c += 1);
        assert_eq!(c, Study2::STATE_WORDS);
        assert_eq!(Study2::STATE_BYTES, 4 * Study2::STATE_WORDS);
        assert_eq!(Study2::STATE_BYTES, 848);
    }

    #[test]
    fn eq_9_1_known_values() {
        // 2 inputs, 1 output, α = 0.5:
        // u_0 = x_0 + 0.5 s_0 + 1·s_0 + 2·s_1, u_1 = x_1 + 0.5 s_1 − 1·s_0; y = σ(u_0 − u_1).
        let mut p = SdmParams::<2, 1>::zeroed();
        p.state.w = [[1.0, 2.0], [-1.0, 0.0]];
        p.output.w = [[1.0, -1.0]];
        p.state.b = [9.0, 9.0]; // bias off: ignored
        let mut n = Sdm::from_params(p).with_alpha(0.5).unwrap();
        let y1 = n.forward(&[1.0, 0.0])[0];
        assert_eq!(n.input_layer(), &[1.0, 0.0]);
        assert!((y1 - logistic(1.0)).abs() < 1e-7);
        let y2 = n.forward(&[0.0, 0.25])[0];
        assert_eq!(n.input_state(), &[1.0, 0.0]);
        let (u0, u1) = (1.5, 0.25 - 1.0);
        assert_eq!(n.input_layer(), &[u0, u1]);
        assert!((y2 - logistic(u0 - u1)).abs() < 1e-7);
        n.forward(&[0.0, 0.0]);
        let (v0, v1) = (1.5 * u0 + 2.0 * u1, 0.5 * u1 - u0);
        assert_eq!(n.input_layer(), &[v0, v1]);
    }

    #[test]
    fn alpha_gives_a_decaying_trace_without_learning() {
        // Zero weights: the input layer is a leaky integrator u(t) = x(t) + α u(t − 1).
        let p = SdmParams::<1, 1>::zeroed();
        let mut n = Sdm::from_params(p).with_alpha(0.5).unwrap();
        n.forward(&[1.0]);
        n.forward(&[0.0]);
        n.forward(&[0.0]);
        assert_eq!(n.input_layer(), &[0.25]);
        assert_eq!(n.set_alpha(1.01), Err(AlphaError(1.01)));
        assert!(n.set_alpha(f32::NAN).is_err());
        assert_eq!(n.alpha(), 0.5);
        assert!(std::format!("{}", AlphaError(-1.0)).contains("not in [0, 1]"));
    }

    #[test]
    fn runaway_state_is_clamped_and_stays_finite() {
        let mut p = SdmParams::<2, 1>::zeroed();
        p.state.w = [[3.0, 3.0], [3.0, 3.0]];
        p.output.w = [[1.0, 1.0]];
        let mut n = Sdm::from_params(p).with_alpha(1.0).unwrap();
        for _ in 0..100 {
            let y = n.forward(&[1.0, 1.0]);
            assert!(y[0].is_finite());
        }
        assert_eq!(n.input_layer(), &[STATE_LIMIT, STATE_LIMIT]);
        // clamped units pass no error back: the state weights do not move
        let before = n.params().state.clone();
        assert_eq!(n.backward(&[-0.1], 0.1), Update::Applied);
        assert_eq!(before, n.params().state);
        assert!(n.state_is_finite());
    }

    #[test]
    fn backward_equals_gradient_step() {
        let mut a: Sdm<4, 2> = Sdm::new(&mut Rng::new(4), 0.5)
            .with_bias(true)
            .with_alpha(0.3)
            .unwrap();
        a.forward(&[0.1, 0.7, 0.3, 0.9]);
        a.forward(&[0.4, 0.2, 0.8, 0.6]);
        let mut b = a.clone();
        let d = [0.2, -0.1];
        let mut g = SdmParams::zeroed();
        b.gradient(&d, &mut g);
        b.params_mut().zip_mut(&g, &mut |w, g| *w -= 0.3 * g);
        assert_eq!(a.backward(&d, 0.3), Update::Applied);
        let mut max = 0.0f32;
        let mut pa = a.params().clone();
        pa.zip_mut(b.params(), &mut |x, y| max = max.max((*x - y).abs()));
        assert!(max < 1e-7, "{max}");
    }

    /// Cue on input 0 or 1 at step 0, then blank steps (input 2 constant 1); the output
    /// must say which cue it was at every step.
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

    fn cue_error(n: &Sdm<3, 1>, delay: usize) -> f32 {
        let mut worst = 0.0f32;
        for cue in 0..2 {
            let mut m = n.clone();
            m.reset_state();
            for (x, t) in cue_sequence(cue, delay) {
                worst = worst.max((m.forward(&x)[0] - t[0]).abs());
            }
        }
        worst
    }

    #[test]
    fn remembers_a_cue_with_alpha_zero_through_learned_state_weights() {
        const DELAY: usize = 4;
        const EPOCH_CAP: usize = 20_000;
        let mut n: Sdm<3, 1> = Sdm::new(&mut Rng::new(3), 0.5);
        assert_eq!(n.alpha(), 0.0);
        let e0 = cue_error(&n, DELAY);
        assert!(e0 > 0.3, "the untrained net already solves it ({e0})");
        let mut m: Momentum<SdmParams<3, 1>> = Momentum::new(0.5);
        let mut done = None;
        for epoch in 0..EPOCH_CAP {
            for cue in 0..2 {
                n.reset_state();
                for (x, t) in cue_sequence((cue + epoch) % 2, DELAY) {
                    train_step_momentum(&mut n, &mut m, &x, &t, 0.1);
                }
            }
            if cue_error(&n, DELAY) < 0.3 {
                done = Some(epoch);
                break;
            }
        }
        assert!(
            done.is_some(),
            "cue not held for {DELAY} steps in {EPOCH_CAP} epochs (error {})",
            cue_error(&n, DELAY)
        );
    }

    #[test]
    fn training_reduces_error_on_a_sequence_with_thesis_settings() {
        let mut n: Study2 = Sdm::new(&mut Rng::new(8), THESIS_INIT);
        let mut m: Momentum<SdmParams<12, 2>> = Momentum::new(0.9);
        let seq: Vec<([f32; 12], [f32; 2])> = (0..6)
            .map(|k| {
                let x = core::array::from_fn(|i| ((i + k) % 4) as f32 / 4.0);
                let t = if k % 2 == 0 { [0.9, 0.1] } else { [0.1, 0.9] };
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
                train_step_momentum(&mut n, &mut m, x, t, 0.07);
            }
        }
        let e1 = err(&n);
        assert!(e1 < 0.3 * e0, "{e0} -> {e1}");
    }

    #[test]
    fn determinism_and_word_round_trip() {
        let run = || {
            let mut rng = Rng::new(5);
            let mut n: Study2 = Sdm::new(&mut rng, THESIS_INIT).with_alpha(0.2).unwrap();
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
        let mut fresh: Study2 = Sdm::new(&mut Rng::new(77), THESIS_INIT).with_bias(true);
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
    fn non_finite_guard_and_bad_restored_alpha() {
        let mut n: Sdm<3, 2> = Sdm::new(&mut Rng::new(7), THESIS_INIT);
        let y = n.forward(&[f32::NAN, f32::INFINITY, 0.5]);
        assert!(y.iter().all(|v| v.is_finite()));
        assert_eq!(n.input_layer()[0], 0.0);
        let before = n.params().clone();
        assert_eq!(n.backward(&[f32::NAN, 0.0], 0.1), Update::Skipped);
        assert_eq!(n.backward(&[0.1, 0.0], f32::NEG_INFINITY), Update::Skipped);
        assert_eq!(&before, n.params());
        assert_eq!(
            n.health(),
            Health {
                inputs_sanitised: 2,
                updates_skipped: 2
            }
        );
        let mut words = Vec::new();
        n.for_each_word_ref(&mut |w| words.push(w));
        let ai = SdmParams::<3, 2>::LEN + 3 + 3 + 2;
        words[ai] = f32::INFINITY.to_bits();
        let mut it = words.iter();
        n.for_each_word(&mut |w| *w = *it.next().unwrap());
        assert!(!n.state_is_finite());
        for _ in 0..3 {
            assert!(n.forward(&[0.1, 0.2, 0.3]).iter().all(|v| v.is_finite()));
            assert!(n.input_layer().iter().all(|v| v.is_finite()));
        }
    }

    #[test]
    fn arbitrary_values_never_poison_the_net() {
        use crate::nets::esrn::test_support::exercise_arbitrary;
        let n: Study2 = Sdm::new(&mut Rng::new(12), THESIS_INIT).with_bias(true);
        exercise_arbitrary(n, 1, 2000, |_, _| {});
        let n: Study2 = Sdm::new(&mut Rng::new(13), 1.0).with_alpha(1.0).unwrap();
        exercise_arbitrary(n, 2, 2000, |_, _| {});
    }

    #[test]
    fn reset_state_zeroes_the_input_state_only() {
        let mut n: Study2 = Sdm::new(&mut Rng::new(9), THESIS_INIT);
        let p = n.params().clone();
        n.forward(&[1.0; 12]);
        n.forward(&[1.0; 12]);
        n.reset_state();
        assert_eq!(n.input_state(), &[0.0; 12]);
        assert_eq!(n.input_layer(), &[0.0; 12]);
        assert_eq!(n.output(), &[0.0; 2]);
        assert_eq!(&p, n.params());
    }
}
