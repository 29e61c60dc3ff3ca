//! [`Hybrid`]: the hybrid second-order input-state network of thesis §9.2.2 (fig. 22,
//! table 8) — an input-state layer feeding a *slave* MLP `I → H → O` whose
//! input→hidden weights are, at every step, the outputs of a linear *master* SLP
//! reading the slave's previous hidden layer (study 2: 12 → 4 → 2, master 4 → 48).
//!
//! # Structure (every interpretation documented)
//! With `s(t) = u(t − 1)` the input-state layer, `u(t)` the input layer and `h` the
//! slave's hidden layer:
//! - input layer, identity (table 8), eq. 9.1 exactly as in [`super::Sdm`]:
//!   `u_i(t) = α s_i(t) + Σ_j w_ij s_j(t) + x_i(t) (+ b_i)`, clamped to
//!   `±`[`super::sdm::STATE_LIMIT`]; `α` fixed (thesis: 0), `w_ij` trained;
//! - master (linear SLP, "fed forward through a linear function"): its input is the
//!   slave hidden layer at `t − 1` (the text, fig. 22; table 8's
//!   "fully with slave output layer" is read as a slip, as the master has 4 inputs =
//!   the hidden layer's size while the slave has 2 outputs). It has `H × I` outputs
//!   `m_ji(t) = Σ_k M_jik h_k(t − 1) (+ c_ji)`, which *are* the slave's weights from
//!   input `i` to hidden `j` for this step ("one-to-one with master first layer
//!   weights"); `H · I · H` master weights (192 in study 2, as the thesis counts);
//! - slave hidden: `h_j(t) = σ(Σ_i m_ji(t) u_i(t) (+ b_j))` — second order: products of
//!   previous hidden and current input;
//! - slave output: `y(t) = σ(W_y h(t) (+ b))`.
//!
//! After [`Net::reset_state`] `h(t − 1) = 0`, so without bias the first step's slave
//! weights are all 0 (hidden units at 0.5) and the master gets no gradient at that step;
//! memory builds from the second step on. That is the architecture as specified (no
//! bias, table 8), not a special case.
//!
//! # Training (thesis: "the hidden layer weight vector, adjusted by the slave net at
//! time t − 1, serves as the target vector for the master net at time t")
//! One step in time, `h(t − 1)` and `s(t)` treated as inputs:
//! 1. the slave backpropagates as an ordinary MLP: output weights `+= lr δ_y h`, and its
//!    (generated) input→hidden weights are adjusted to `m' = m + lr δ_h ⊗ u`;
//! 2. the master, a linear SLP, takes `m'` as its target and does one delta-rule step
//!    with its own rate `η_m` ([`Hybrid::master_rate`]):
//!    `M_jik += η_m (m'_ji − m_ji) h_k(t − 1) = η_m · lr · δ_h,j u_i h_k(t − 1)`
//!    (and `c_ji += η_m (m'_ji − m_ji)` with bias);
//! 3. the input-state weights get `δ_u = mᵀ δ_h` (identity units) as in [`super::Sdm`].
//!
//! The master's training pair is (its input `h(t − 1)`, the adjusted version of the
//! weights it produced from that input): the thesis' "slave at t − 1 / master at t"
//! reads as the slave adjusting at the end of one step and the master learning from
//! it before the next, which is this same pair (the alternative pairing — training the
//! master to produce at `t + 1` the weights adjusted at `t` — is not a gradient of any
//! error and has no support beyond the wording, so it is not offered). With the
//! default `η_m = 1` the whole update is exactly gradient descent on
//! `E = ½‖t − y‖²` with rate `lr`, which is what [`Net::gradient`] returns and the
//! finite-difference check verifies; with another `η_m` [`Net::gradient`] returns the
//! master entries scaled by `η_m` (so `w − lr·g` is still exactly `backward`'s step).
//! The thesis gives no master rate; `η_m = 1` (a delta-rule step that moves the master
//! output roughly onto its target for `‖h‖² ≈ 1`) is our choice.

use super::sdm::{AlphaError, alpha_ok, input_deltas, input_layer};
use super::{
    Dense, Health, Logistic, Net, Params, Update, all_finite, logistic_all, logistic_deltas,
    sanitise,
};
use crate::impl_params;
use crate::rng::Rng;

/// A master learning rate that is negative or not finite, handed back.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MasterRateError(pub f32);

impl core::fmt::Display for MasterRateError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(
            f,
            "master learning rate η_m = {} is not finite and ≥ 0",
            self.0
        )
    }
}

#[inline]
fn master_rate_ok(r: f32) -> bool {
    r.is_finite() && r >= 0.0
}

/// Parameters of a [`Hybrid`] (also its gradient / momentum type).
#[derive(Clone, Debug, PartialEq)]
pub struct HybridParams<const I: usize, const H: usize, const O: usize> {
    /// Input-state → input layer, `state.w[i][j]` from state unit `j` to input unit `i`
    /// (with the input units' biases).
    pub state: Dense<I, I>,
    /// The master: `master[j]` produces row `j` of the slave's input→hidden weights,
    /// `master[j].w[i][k]` from master input `k` (slave hidden `k` at `t − 1`) to the
    /// generated weight `m_ji`; `master[j].b[i]` is that output's bias `c_ji`.
    pub master: [Dense<H, I>; H],
    /// The slave hidden units' biases.
    pub hidden_bias: [f32; H],
    /// Slave hidden → output.
    pub output: Dense<H, O>,
}

impl_params!(HybridParams<const I, const H, const O> {
    state: Dense<I, I>,
    master: [Dense<H, I>; H],
    hidden_bias: [f32; H],
    output: Dense<H, O>,
});

/// Hybrid second-order input-state network (see the module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct Hybrid<const I: usize, const H: usize, const O: usize> {
    params: HybridParams<I, H, O>,
    s: [f32; I],
    u: [f32; I],
    h_prev: [f32; H],
    h: [f32; H],
    y: [f32; O],
    alpha: f32,
    master_rate: f32,
    flags: u32,
    health: Health,
}

impl<const I: usize, const H: usize, const O: usize> Hybrid<I, H, O> {
    /// Bytes of state (`size_of::<Self>()`).
    pub const STATE_BYTES: usize = core::mem::size_of::<Self>();
    /// Checkpoint words (`STATE_BYTES / 4`).
    pub const STATE_WORDS: usize = Self::STATE_BYTES / 4;
    /// Number of master outputs = slave input→hidden weights (`H · I`; 48 in study 2).
    pub const GENERATED_WEIGHTS: usize = H * I;
    /// The master learning rate [`Hybrid::new`] starts with (see the module docs).
    pub const DEFAULT_MASTER_RATE: f32 = 1.0;

    /// Weights uniform in `[−w, w)` drawn from `rng` in [`Params`] order, bias off,
    /// `α = 0` (thesis), `η_m = 1`, zero state.
    pub fn new(rng: &mut Rng, w: f32) -> Self {
        let mut p = HybridParams::zeroed();
        p.init_uniform(rng, w);
        Self::from_params(p)
    }

    /// Re-initialises in place to exactly what [`Self::new`]`(rng, w)` returns (the same
    /// draws in the same order), without a temporary of the net's size: every
    /// parameter is drawn afresh, every other field is set as [`Self::from_params`]
    /// sets it.
    pub fn reinit(&mut self, rng: &mut Rng, w: f32) {
        *self = Self::ZERO;
        self.master_rate = Self::DEFAULT_MASTER_RATE;
        self.params.init_uniform(rng, w);
    }

    /// Every word zero: a placeholder for building a controller in place (a constant
    /// of zero bytes is written with one `memset`), which [`Self::reinit`] turns into
    /// a net.
    /// (Unlike [`Self::from_params`] it leaves the net's defaults zero too.)
    pub const ZERO: Self = Self {
        params: <HybridParams<I, H, O> as Params>::ZERO,
        s: [0.0; I],
        u: [0.0; I],
        h_prev: [0.0; H],
        h: [0.0; H],
        y: [0.0; O],
        alpha: 0.0,
        master_rate: 0.0,
        flags: 0,
        health: Health::ZERO,
    };

    /// A net with the given parameters, bias off, `α = 0`, `η_m = 1`, zero state.
    pub fn from_params(params: HybridParams<I, H, O>) -> Self {
        const { assert!(I > 0 && H > 0 && O > 0, "Hybrid: every layer needs a unit") };
        Self {
            params,
            master_rate: Self::DEFAULT_MASTER_RATE,
            ..Self::ZERO
        }
    }

    /// Builder: bias on or off.
    pub fn with_bias(mut self, on: bool) -> Self {
        self.set_bias(on);
        self
    }

    /// Builder: input-state decay `α`; `α ∉ [0, 1]` (or NaN) is refused and handed back.
    pub fn with_alpha(mut self, alpha: f32) -> Result<Self, AlphaError> {
        self.set_alpha(alpha)?;
        Ok(self)
    }

    /// Builder: master learning rate `η_m` (finite, `≥ 0`).
    pub fn with_master_rate(mut self, rate: f32) -> Result<Self, MasterRateError> {
        self.set_master_rate(rate)?;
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

    /// The master's delta-rule rate `η_m` (relative to the slave's `lr`).
    pub fn master_rate(&self) -> f32 {
        self.master_rate
    }

    /// Sets `η_m`; a negative or non-finite rate is refused and handed back.
    pub fn set_master_rate(&mut self, rate: f32) -> Result<(), MasterRateError> {
        if master_rate_ok(rate) {
            self.master_rate = rate;
            Ok(())
        } else {
            Err(MasterRateError(rate))
        }
    }

    /// The input-state layer as the last forward pass saw it (`u(t − 1)`).
    pub fn input_state(&self) -> &[f32; I] {
        &self.s
    }

    /// Input-layer activations of the last forward pass.
    pub fn input_layer(&self) -> &[f32; I] {
        &self.u
    }

    /// The master's input at the last forward pass: the slave hidden layer at `t − 1`.
    pub fn previous_hidden(&self) -> &[f32; H] {
        &self.h_prev
    }

    /// Slave hidden activations of the last forward pass.
    pub fn hidden(&self) -> &[f32; H] {
        &self.h
    }

    /// The slave input→hidden weights the master generated for the last forward pass,
    /// `[j][i]` = input `i` → hidden `j` (recomputed from the master and `h(t − 1)`;
    /// not stored).
    pub fn generated_weights(&self) -> [[f32; I]; H] {
        let bias = self.bias();
        let mut m = [[0.0f32; I]; H];
        for (row, master) in m.iter_mut().zip(self.params.master.iter()) {
            *row = master.net(&self.h_prev, bias);
        }
        m
    }

    /// The master's error vector for an output error term: `m' − m = lr · δ_h ⊗ u`
    /// divided by `lr`, i.e. `δ_h,j u_i` (`[j][i]`), from the kept state.
    fn master_deltas(&self, dh: &[f32; H]) -> [[f32; I]; H] {
        let mut d = [[0.0f32; I]; H];
        for (row, dj) in d.iter_mut().zip(dh.iter()) {
            for (v, ui) in row.iter_mut().zip(self.u.iter()) {
                *v = self.master_rate * *dj * *ui;
            }
        }
        d
    }

    /// `(δ_h, δ_u, master error rows)` for an output error term.
    fn deltas(&self, delta_out: &[f32; O]) -> ([f32; H], [f32; I], [[f32; I]; H]) {
        let dh = logistic_deltas(&self.params.output.back(delta_out), &self.h);
        let m = self.generated_weights();
        let mut back_u = [0.0f32; I];
        for (row, dj) in m.iter().zip(dh.iter()) {
            for (b, w) in back_u.iter_mut().zip(row.iter()) {
                *b += *dj * *w;
            }
        }
        let du = input_deltas(&back_u, &self.u);
        (dh, du, self.master_deltas(&dh))
    }
}

impl<const I: usize, const H: usize, const O: usize> Net<I, O> for Hybrid<I, H, O> {
    type Params = HybridParams<I, H, O>;
    type Act = Logistic;
    const STATE_BYTES: usize = core::mem::size_of::<Self>();
    const STATE_WORDS: usize = Self::STATE_BYTES / 4;

    fn forward(&mut self, x: &[f32; I]) -> [f32; O] {
        let mut xs = [0.0f32; I];
        let bad = sanitise(x, &mut xs);
        self.health.inputs_sanitised = self.health.inputs_sanitised.saturating_add(bad);
        // Advance time: input state ← input layer, master input ← hidden.
        self.s = self.u;
        self.h_prev = self.h;
        let bias = self.bias();
        self.u = input_layer(&self.params.state, &xs, &self.s, self.alpha, bias);
        let m = self.generated_weights();
        let mut net = [0.0f32; H];
        for ((n, row), b) in net
            .iter_mut()
            .zip(m.iter())
            .zip(self.params.hidden_bias.iter())
        {
            *n = super::dot(row, &self.u) + if bias { *b } else { 0.0 };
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
        let (dh, du, dm) = self.deltas(delta_out);
        let ok = self.params.output.update_ok(delta_out, &self.h, lr, bias)
            && self.params.state.update_ok(&du, &self.s, lr, bias)
            && self
                .params
                .master
                .iter()
                .zip(dm.iter())
                .all(|(m, d)| m.update_ok(d, &self.h_prev, lr, bias))
            && (!bias
                || self
                    .params
                    .hidden_bias
                    .iter()
                    .zip(dh.iter())
                    .all(|(b, d)| (*b + lr * *d).is_finite()));
        if !ok {
            self.health.updates_skipped = self.health.updates_skipped.saturating_add(1);
            return Update::Skipped;
        }
        self.params
            .output
            .apply_update(delta_out, &self.h, lr, bias);
        self.params.state.apply_update(&du, &self.s, lr, bias);
        for (m, d) in self.params.master.iter_mut().zip(dm.iter()) {
            m.apply_update(d, &self.h_prev, lr, bias);
        }
        if bias {
            for (b, d) in self.params.hidden_bias.iter_mut().zip(dh.iter()) {
                *b += lr * *d;
            }
        }
        Update::Applied
    }

    fn gradient(&self, delta_out: &[f32; O], grad: &mut Self::Params) {
        let bias = self.bias();
        let (dh, du, dm) = self.deltas(delta_out);
        Dense::write_gradient(&mut grad.output, delta_out, &self.h, bias);
        Dense::write_gradient(&mut grad.state, &du, &self.s, bias);
        for (g, d) in grad.master.iter_mut().zip(dm.iter()) {
            Dense::write_gradient(g, d, &self.h_prev, bias);
        }
        for (g, d) in grad.hidden_bias.iter_mut().zip(dh.iter()) {
            *g = if bias { -*d } else { 0.0 };
        }
    }

    net_accessors!();

    fn reset_state(&mut self) {
        self.s = [0.0; I];
        self.u = [0.0; I];
        self.h_prev = [0.0; H];
        self.h = [0.0; H];
        self.y = [0.0; O];
    }

    state_words!(arrays: [s, u, h_prev, h, y], scalars: [alpha, master_rate]);

    /// Also `false` if a restored `α` or `η_m` is out of range.
    fn state_is_finite(&self) -> bool {
        self.params.all_finite()
            && all_finite(&self.s)
            && all_finite(&self.u)
            && all_finite(&self.h_prev)
            && all_finite(&self.h)
            && all_finite(&self.y)
            && alpha_ok(self.alpha)
            && master_rate_ok(self.master_rate)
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

    type Study2 = Hybrid<12, 4, 2>;

    #[test]
    fn state_words_match_layout() {
        assert_eq!(Study2::GENERATED_WEIGHTS, 48);
        assert_eq!(
            HybridParams::<12, 4, 2>::LEN,
            (12 * 12 + 12) + (48 * 4 + 48) + 4 + (4 * 2 + 2)
        );
        assert_eq!(
            Study2::STATE_WORDS,
            HybridParams::<12, 4, 2>::LEN + 12 + 12 + 4 + 4 + 2 + 1 + 1 + 1 + Health::WORDS
        );
        let n = Study2::new(&mut Rng::new(1), THESIS_INIT);
        let mut c = 0;
        n.for_each_word_ref(&mut |_| c += 1);
        assert_eq!(c, Study2::STATE_WORDS);
        assert_eq!(Study2::STATE_BYTES, 4 * Study2::STATE_WORDS);
        assert_eq!(Study2::STATE_BYTES, 1796);
    }

    #[test]
    fn master_writes_the_slave_weights_known_values() {
        // I = 2, H = 1, O = 1, no state weights.
        // m_0i = M_0i0 · h(t−1): M = [[2], [−1]] → slave weights (2h, −h);
        // h = σ(2h' u_0 − h' u_1), y = σ(3h).
        let mut p = HybridParams::<2, 1, 1>::zeroed();
        p.master[0].w = [[2.0], [-1.0]];
        p.output.w = [[3.0]];
        p.master[0].b = [7.0, 7.0]; // bias off: ignored
        let mut n = Hybrid::from_params(p);
        let y1 = n.forward(&[1.0, 0.5])[0];
        // h(t−1) = 0 ⇒ every generated weight is 0 ⇒ h = σ(0)
        assert_eq!(n.generated_weights(), [[0.0, 0.0]]);
        assert_eq!(n.hidden(), &[0.5]);
        assert!((y1 - logistic(1.5)).abs() < 1e-7);
        let y2 = n.forward(&[1.0, 0.5])[0];
        assert_eq!(n.previous_hidden(), &[0.5]);
        assert_eq!(n.generated_weights(), [[1.0, -0.5]]);
        let h2 = logistic(1.0 - 0.25);
        assert!((n.hidden()[0] - h2).abs() < 1e-7);
        assert!((y2 - logistic(3.0 * h2)).abs() < 1e-7);
        n.forward(&[0.0, 1.0]);
        assert!((n.hidden()[0] - logistic(-h2)).abs() < 1e-7);
    }

    #[test]
    fn master_target_is_the_adjusted_slave_weights() {
        // The master's delta-rule step moves its output for the same h(t−1) by
        // η_m ‖h(t−1)‖² (m' − m); with η_m = 1 and ‖h(t−1)‖ = 1 it lands exactly on the
        // target m' = m + lr δ_h ⊗ u, the slave's adjusted weights.
        let mut p = HybridParams::<3, 2, 1>::zeroed();
        let mut r = Rng::new(3);
        p.init_uniform(&mut r, 0.5);
        let mut n = Hybrid::from_params(p);
        n.forward(&[0.2, 0.4, 0.6]);
        n.forward(&[0.9, 0.1, 0.3]);
        // force ‖h(t−1)‖ = 1 for an exact check
        n.h_prev = [0.6, 0.8];
        let m = n.generated_weights();
        let dh = logistic_deltas(&n.params.output.back(&[0.3]), &n.h);
        let lr = 0.25;
        let target: [[f32; 3]; 2] =
            core::array::from_fn(|j| core::array::from_fn(|i| m[j][i] + lr * dh[j] * n.u[i]));
        assert_eq!(n.backward(&[0.3], lr), Update::Applied);
        let after = n.generated_weights();
        for j in 0..2 {
            for i in 0..3 {
                assert!(
                    (after[j][i] - target[j][i]).abs() < 1e-6,
                    "[{j}][{i}]: {} vs target {}",
                    after[j][i],
                    target[j][i]
                );
            }
        }
    }

    #[test]
    fn backward_equals_gradient_step_for_any_master_rate() {
        for rate in [1.0, 0.25] {
            let mut a: Hybrid<4, 3, 2> = Hybrid::new(&mut Rng::new(4), 0.5)
                .with_bias(true)
                .with_alpha(0.3)
                .unwrap()
                .with_master_rate(rate)
                .unwrap();
            a.forward(&[0.1, 0.7, 0.3, 0.9]);
            a.forward(&[0.4, 0.2, 0.8, 0.6]);
            let mut b = a.clone();
            let d = [0.2, -0.1];
            let mut g = HybridParams::zeroed();
            b.gradient(&d, &mut g);
            b.params_mut().zip_mut(&g, &mut |w, g| *w -= 0.3 * g);
            assert_eq!(a.backward(&d, 0.3), Update::Applied);
            let mut max = 0.0f32;
            let mut pa = a.params().clone();
            pa.zip_mut(b.params(), &mut |x, y| max = max.max((*x - y).abs()));
            assert!(max < 1e-7, "rate {rate}: {max}");
        }
    }

    #[test]
    fn coefficients_are_validated() {
        let mut n = Study2::new(&mut Rng::new(1), THESIS_INIT);
        assert_eq!((n.alpha(), n.master_rate()), (0.0, 1.0));
        assert_eq!(n.set_alpha(2.0), Err(AlphaError(2.0)));
        assert_eq!(n.set_master_rate(-1.0), Err(MasterRateError(-1.0)));
        assert!(n.set_master_rate(f32::INFINITY).is_err());
        assert_eq!((n.alpha(), n.master_rate()), (0.0, 1.0));
        assert!(std::format!("{}", MasterRateError(-1.0)).contains("η_m"));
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

    /// Worst error over steps `1..=delay`: at step 0 after a reset `h(t − 1) = 0`, so
    /// without bias every generated slave weight is 0 and the output cannot depend on
    /// the cue (see the module docs); the cue reaches the slave through the input state.
    fn cue_error(n: &Hybrid<3, 4, 1>, delay: usize) -> f32 {
        let mut worst = 0.0f32;
        for cue in 0..2 {
            let mut m = n.clone();
            m.reset_state();
            for (k, (x, t)) in cue_sequence(cue, delay).into_iter().enumerate() {
                let y = m.forward(&x);
                if k > 0 {
                    worst = worst.max((y[0] - t[0]).abs());
                }
            }
        }
        worst
    }

    #[test]
    fn first_step_after_reset_is_blind_without_bias() {
        let mut n: Hybrid<3, 4, 1> = Hybrid::new(&mut Rng::new(3), 0.5);
        let a = n.forward(&[1.0, 0.0, 1.0]);
        n.reset_state();
        let b = n.forward(&[0.0, 1.0, 1.0]);
        assert_eq!(a.map(f32::to_bits), b.map(f32::to_bits));
        n.set_bias(true);
        n.reset_state();
        let a = n.forward(&[1.0, 0.0, 1.0]);
        n.reset_state();
        assert_ne!(a, n.forward(&[0.0, 1.0, 1.0]));
    }

    #[test]
    fn remembers_a_cue_for_three_steps() {
        const DELAY: usize = 3;
        const EPOCH_CAP: usize = 20_000;
        let mut n: Hybrid<3, 4, 1> = Hybrid::new(&mut Rng::new(3), 0.5);
        let e0 = cue_error(&n, DELAY);
        assert!(e0 > 0.3, "the untrained net already solves it ({e0})");
        let mut m: Momentum<HybridParams<3, 4, 1>> = Momentum::new(0.5);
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
        let mut n: Study2 = Hybrid::new(&mut Rng::new(8), THESIS_INIT);
        let mut m: Momentum<HybridParams<12, 4, 2>> = Momentum::new(0.9);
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
        for _ in 0..300 {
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
            let mut n: Study2 = Hybrid::new(&mut rng, THESIS_INIT);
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
        let mut fresh: Study2 = Hybrid::new(&mut Rng::new(77), THESIS_INIT)
            .with_bias(true)
            .with_master_rate(0.5)
            .unwrap();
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
    fn non_finite_guard_and_bad_restored_rates() {
        let mut n: Hybrid<3, 2, 2> = Hybrid::new(&mut Rng::new(7), THESIS_INIT);
        n.forward(&[0.3, 0.3, 0.3]);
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
        let mut words = Vec::new();
        n.for_each_word_ref(&mut |w| words.push(w));
        let ri = HybridParams::<3, 2, 2>::LEN + 3 + 3 + 2 + 2 + 2 + 1;
        words[ri] = f32::NAN.to_bits();
        let mut it = words.iter();
        n.for_each_word(&mut |w| *w = *it.next().unwrap());
        assert!(n.master_rate().is_nan());
        assert!(!n.state_is_finite());
        assert!(n.forward(&[0.1, 0.2, 0.3]).iter().all(|v| v.is_finite()));
        let before = n.params().clone();
        assert_eq!(n.backward(&[0.1, 0.1], 0.1), Update::Skipped);
        assert_eq!(&before, n.params());
    }

    #[test]
    fn arbitrary_values_never_poison_the_net() {
        use crate::nets::esrn::test_support::exercise_arbitrary;
        let n: Study2 = Hybrid::new(&mut Rng::new(12), THESIS_INIT).with_bias(true);
        exercise_arbitrary(n, 1, 2000, |_, _| {});
        let n: Study2 = Hybrid::new(&mut Rng::new(13), 1.0)
            .with_alpha(1.0)
            .unwrap()
            .with_master_rate(100.0)
            .unwrap();
        exercise_arbitrary(n, 2, 2000, |_, _| {});
    }

    #[test]
    fn reset_state_zeroes_activations_only() {
        let mut n: Study2 = Hybrid::new(&mut Rng::new(9), THESIS_INIT);
        let p = n.params().clone();
        n.forward(&[1.0; 12]);
        n.forward(&[1.0; 12]);
        n.reset_state();
        assert_eq!(n.previous_hidden(), &[0.0; 4]);
        assert_eq!(n.hidden(), &[0.0; 4]);
        assert_eq!(n.input_state(), &[0.0; 12]);
        assert_eq!(n.input_layer(), &[0.0; 12]);
        assert_eq!(n.output(), &[0.0; 2]);
        assert_eq!(&p, n.params());
    }
}
