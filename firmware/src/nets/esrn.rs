//! [`Esrn`]: the enhanced simple recurrent network of thesis §9.2.1 (table 7):
//! an Elman SRN `I + H context → H → O motor + P predictors` whose context units are a
//! leaky copy of the hidden layer with gain `γ`, and whose extra *predictor* output
//! units are trained auto-associatively to reproduce the inputs.
//!
//! # Structure (thesis table 7; study 1: 8 + 4 → 4 → 2 + 8, study 2: 12 + 4 → 4 → 2 + 12)
//! - hidden: `h(t) = σ(W_x x(t) + W_c c(t) (+ b))`, logistic;
//! - motor outputs: `y(t) = σ(W_y h(t) (+ b))`, the `O` units that drive the robot and
//!   the [`Net`] trait's outputs;
//! - predictor outputs: `ŷ(t) = σ(W_p h(t) (+ b))`, `P ≤ I` logistic units, unit `p`
//!   reproducing input `p` (the thesis has `P = I`);
//! - context (eq. 9.3): `c(t + 1) = (1 − γ) h(t) + γ c(t)`, `γ ∈ [0, 1]` a runtime
//!   parameter ([`Esrn::set_gamma`]). `γ = 0` is Elman's SRN (context = copy of hidden);
//!   larger `γ` gives a deeper, lower-definition memory. As in [`super::Srn`] the
//!   context advances at the *start* of [`Net::forward`], so learning between two
//!   forwards sees the context that forward used.
//!
//! # Training (documented interpretation)
//! The thesis: "in training, the inputs were to be used as the target vector for the
//! additional outputs". The predictor target is therefore the **current** input `x(t)`
//! (not the next one), and [`Net::backward`] / [`Net::gradient`] descend
//!
//! `E = ½‖t − y‖² + ½ Σ_{p<P} (x_p(t) − ŷ_p(t))²`
//!
//! with the caller supplying only the motor error term `δ_y` (as for every net) and the
//! net adding the predictor error term `δ_p = (x_p − ŷ_p) ŷ_p (1 − ŷ_p)` itself from the
//! input it kept ([`PredictorTarget::Input`], the default). So the generic training
//! helpers (`learning::backprop::train_step_momentum`, CRBP) train the predictors too.
//! [`PredictorTarget::Off`] leaves the predictors untrained (δ_p = 0, plain motor error).
//! Other predictor targets (e.g. the *next* input, which the net cannot know at learning
//! time) go through [`Esrn::backward_full`] / [`Esrn::gradient_full`] with
//! [`Esrn::predictor_delta_for`]. Backprop is one step in time: the context is treated
//! as an input. Hidden error terms sum both output groups' back-propagated errors.

use super::{
    Dense, Health, Logistic, Net, OutputActivation, Params, Update, all_finite, logistic_all,
    logistic_deltas, sanitise, weights_apply_update, weights_update_ok, weights_write_gradient,
};
use crate::impl_params;
use crate::math;
use crate::rng::Rng;

/// Flags-word bit: predictors are not trained ([`PredictorTarget::Off`]).
pub const FLAG_PREDICTORS_OFF: u32 = 4;

/// What [`Net::backward`] / [`Net::gradient`] of an [`Esrn`] train the predictor units
/// towards.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum PredictorTarget {
    /// The current (sanitised) input `x_p(t)`: the thesis' auto-association.
    #[default]
    Input,
    /// Predictors are not trained (`δ_p = 0`): only the motor error counts.
    Off,
}

/// A context gain outside `[0, 1]` (or NaN), handed back.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GammaError(pub f32);

impl core::fmt::Display for GammaError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "context gain γ = {} is not in [0, 1]", self.0)
    }
}

/// `true` if `g ∈ [0, 1]` (NaN is not).
#[inline]
fn gamma_ok(g: f32) -> bool {
    (0.0..=1.0).contains(&g)
}

/// Parameters of an [`Esrn`] (also its gradient / momentum type).
#[derive(Clone, Debug, PartialEq)]
pub struct EsrnParams<const I: usize, const H: usize, const O: usize, const P: usize> {
    /// External input → hidden (with the hidden units' biases).
    pub hidden: Dense<I, H>,
    /// `context[j][k]`: weight from context unit `k` to hidden unit `j`.
    pub context: [[f32; H]; H],
    /// Hidden → motor outputs.
    pub output: Dense<H, O>,
    /// Hidden → predictor outputs.
    pub predictor: Dense<H, P>,
}

impl_params!(EsrnParams<const I, const H, const O, const P> {
    hidden: Dense<I, H>,
    context: [[f32; H]; H],
    output: Dense<H, O>,
    predictor: Dense<H, P>,
});

/// Enhanced SRN: `I` inputs, `H` hidden + `H` context units, `O` motor outputs and `P`
/// auto-associative predictor outputs (see the module docs). Logistic units throughout.
#[derive(Clone, Debug, PartialEq)]
pub struct Esrn<const I: usize, const H: usize, const O: usize, const P: usize> {
    params: EsrnParams<I, H, O, P>,
    x: [f32; I],
    ctx: [f32; H],
    h: [f32; H],
    y: [f32; O],
    yp: [f32; P],
    gamma: f32,
    flags: u32,
    health: Health,
}

impl<const I: usize, const H: usize, const O: usize, const P: usize> Esrn<I, H, O, P> {
    /// Bytes of state (`size_of::<Self>()`).
    pub const STATE_BYTES: usize = core::mem::size_of::<Self>();
    /// Checkpoint words (`STATE_BYTES / 4`).
    pub const STATE_WORDS: usize = Self::STATE_BYTES / 4;
    /// The gain [`Esrn::new`] starts with: 0.3, the thesis' best setting in study 2 and
    /// the protocol's `ControllerConfig::gamma` default.
    pub const DEFAULT_GAMMA: f32 = 0.3;

    /// Weights uniform in `[−w, w)` drawn from `rng` in [`Params`] order, bias off,
    /// `γ =` [`Esrn::DEFAULT_GAMMA`], predictors trained on the input, zero state.
    pub fn new(rng: &mut Rng, w: f32) -> Self {
        let mut p = EsrnParams::zeroed();
        p.init_uniform(rng, w);
        Self::from_params(p)
    }

    /// Re-initialises in place to exactly what [`Self::new`]`(rng, w)` returns (the same
    /// draws in the same order), without a temporary of the net's size: every
    /// parameter is drawn afresh, every other field is set as [`Self::from_params`]
    /// sets it.
    pub fn reinit(&mut self, rng: &mut Rng, w: f32) {
        *self = Self::ZERO;
        self.gamma = Self::DEFAULT_GAMMA;
        self.params.init_uniform(rng, w);
    }

    /// Every word zero: a placeholder for building a controller in place (a constant
    /// of zero bytes is written with one `memset`), which [`Self::reinit`] turns into
    /// a net.
    /// (Unlike [`Self::from_params`] it leaves the net's defaults zero too.)
    pub const ZERO: Self = Self {
        params: <EsrnParams<I, H, O, P> as Params>::ZERO,
        x: [0.0; I],
        ctx: [0.0; H],
        h: [0.0; H],
        y: [0.0; O],
        yp: [0.0; P],
        gamma: 0.0,
        flags: 0,
        health: Health::ZERO,
    };

    /// A net with the given parameters, bias off, `γ =` [`Esrn::DEFAULT_GAMMA`],
    /// predictors trained on the input, zero state.
    pub fn from_params(params: EsrnParams<I, H, O, P>) -> Self {
        const {
            assert!(I > 0 && H > 0 && O > 0, "Esrn: every layer needs a unit");
            assert!(P <= I, "Esrn: predictor p reproduces input p, so P <= I");
        };
        Self {
            params,
            gamma: Self::DEFAULT_GAMMA,
            ..Self::ZERO
        }
    }

    /// Builder: bias on or off.
    pub fn with_bias(mut self, on: bool) -> Self {
        self.set_bias(on);
        self
    }

    /// Builder: context gain `γ`; `γ ∉ [0, 1]` (or NaN) is refused and handed back in
    /// [`GammaError`].
    pub fn with_gamma(mut self, gamma: f32) -> Result<Self, GammaError> {
        self.set_gamma(gamma)?;
        Ok(self)
    }

    /// Builder: what the predictors are trained towards.
    pub fn with_predictor_target(mut self, t: PredictorTarget) -> Self {
        self.set_predictor_target(t);
        self
    }

    /// The context gain `γ` of eq. 9.3.
    pub fn gamma(&self) -> f32 {
        self.gamma
    }

    /// Sets the context gain; `γ ∉ [0, 1]` (or NaN) is refused and handed back.
    pub fn set_gamma(&mut self, gamma: f32) -> Result<(), GammaError> {
        if gamma_ok(gamma) {
            self.gamma = gamma;
            Ok(())
        } else {
            Err(GammaError(gamma))
        }
    }

    /// What the predictors are trained towards.
    pub fn predictor_target(&self) -> PredictorTarget {
        if self.flags & FLAG_PREDICTORS_OFF != 0 {
            PredictorTarget::Off
        } else {
            PredictorTarget::Input
        }
    }

    /// Sets what the predictors are trained towards.
    pub fn set_predictor_target(&mut self, t: PredictorTarget) {
        match t {
            PredictorTarget::Input => self.flags &= !FLAG_PREDICTORS_OFF,
            PredictorTarget::Off => self.flags |= FLAG_PREDICTORS_OFF,
        }
    }

    /// Input kept from the last forward pass (after sanitising).
    pub fn input(&self) -> &[f32; I] {
        &self.x
    }

    /// The context the last forward pass used.
    pub fn context(&self) -> &[f32; H] {
        &self.ctx
    }

    /// Hidden activations of the last forward pass.
    pub fn hidden(&self) -> &[f32; H] {
        &self.h
    }

    /// Predictor outputs `ŷ` of the last forward pass (zeros after reset).
    pub fn predictions(&self) -> &[f32; P] {
        &self.yp
    }

    /// The predictor targets [`Net::backward`] uses: the first `P` kept inputs.
    pub fn predictor_targets(&self) -> [f32; P] {
        core::array::from_fn(|p| self.x.as_slice().get(p).copied().unwrap_or(0.0))
    }

    /// Predictor error term `δ_p = (t_p − ŷ_p) ŷ_p (1 − ŷ_p)` for explicit targets `t`
    /// (e.g. the next input); pass it to [`Esrn::backward_full`].
    pub fn predictor_delta_for(&self, target: &[f32; P]) -> [f32; P] {
        Logistic::sq_error_delta(&self.yp, target)
    }

    /// The predictor error term [`Net::backward`] adds: against the kept input with
    /// [`PredictorTarget::Input`], zeros with [`PredictorTarget::Off`].
    pub fn predictor_delta(&self) -> [f32; P] {
        match self.predictor_target() {
            PredictorTarget::Input => self.predictor_delta_for(&self.predictor_targets()),
            PredictorTarget::Off => [0.0; P],
        }
    }

    /// `½ Σ_p (t_p − ŷ_p)²` against the targets [`Net::backward`] uses (0 with
    /// [`PredictorTarget::Off`]): the auto-associative part of the error.
    pub fn predictor_error(&self) -> f32 {
        match self.predictor_target() {
            PredictorTarget::Input => {
                let t = self.predictor_targets();
                t.iter()
                    .zip(self.yp.iter())
                    .map(|(t, y)| 0.5 * (t - y) * (t - y))
                    .sum()
            }
            PredictorTarget::Off => 0.0,
        }
    }

    /// Hidden error terms for both output groups' error terms.
    fn hidden_deltas(&self, dm: &[f32; O], dp: &[f32; P]) -> [f32; H] {
        let mut back = self.params.output.back(dm);
        let bp = self.params.predictor.back(dp);
        for (b, p) in back.iter_mut().zip(bp.iter()) {
            *b += *p;
        }
        logistic_deltas(&back, &self.h)
    }

    /// One backprop step with explicit motor (`dm`) and predictor (`dp`) error terms
    /// (`w += lr · δ · input`); all-or-nothing under the non-finite guard.
    pub fn backward_full(&mut self, dm: &[f32; O], dp: &[f32; P], lr: f32) -> Update {
        let bias = self.bias();
        let dh = self.hidden_deltas(dm, dp);
        let ok = self.params.output.update_ok(dm, &self.h, lr, bias)
            && self.params.predictor.update_ok(dp, &self.h, lr, bias)
            && self.params.hidden.update_ok(&dh, &self.x, lr, bias)
            && weights_update_ok(&self.params.context, &dh, &self.ctx, lr);
        if !ok {
            self.health.updates_skipped = self.health.updates_skipped.saturating_add(1);
            return Update::Skipped;
        }
        self.params.output.apply_update(dm, &self.h, lr, bias);
        self.params.predictor.apply_update(dp, &self.h, lr, bias);
        self.params.hidden.apply_update(&dh, &self.x, lr, bias);
        weights_apply_update(&mut self.params.context, &dh, &self.ctx, lr);
        Update::Applied
    }

    /// Writes `∂E/∂w` for explicit motor and predictor error terms into `grad`.
    pub fn gradient_full(&self, dm: &[f32; O], dp: &[f32; P], grad: &mut EsrnParams<I, H, O, P>) {
        let bias = self.bias();
        let dh = self.hidden_deltas(dm, dp);
        Dense::write_gradient(&mut grad.output, dm, &self.h, bias);
        Dense::write_gradient(&mut grad.predictor, dp, &self.h, bias);
        Dense::write_gradient(&mut grad.hidden, &dh, &self.x, bias);
        weights_write_gradient(&mut grad.context, &dh, &self.ctx);
    }
}

impl<const I: usize, const H: usize, const O: usize, const P: usize> Net<I, O>
    for Esrn<I, H, O, P>
{
    type Params = EsrnParams<I, H, O, P>;
    type Act = Logistic;
    const STATE_BYTES: usize = core::mem::size_of::<Self>();
    const STATE_WORDS: usize = Self::STATE_BYTES / 4;

    fn forward(&mut self, x: &[f32; I]) -> [f32; O] {
        let bad = sanitise(x, &mut self.x);
        self.health.inputs_sanitised = self.health.inputs_sanitised.saturating_add(bad);
        // Advance time, eq. 9.3: c ← (1 − γ) h + γ c.
        let g = self.gamma;
        for (c, h) in self.ctx.iter_mut().zip(self.h.iter()) {
            *c = (1.0 - g) * *h + g * *c;
        }
        let bias = self.bias();
        let mut net = self.params.hidden.net(&self.x, bias);
        for (n, row) in net.iter_mut().zip(self.params.context.iter()) {
            *n += super::dot(row, &self.ctx);
        }
        for (h, n) in self.h.iter_mut().zip(net.iter()) {
            *h = math::logistic(*n);
        }
        self.y = logistic_all(&self.params.output.net(&self.h, bias));
        self.yp = logistic_all(&self.params.predictor.net(&self.h, bias));
        self.y
    }

    fn output(&self) -> &[f32; O] {
        &self.y
    }

    fn backward(&mut self, delta_out: &[f32; O], lr: f32) -> Update {
        let dp = self.predictor_delta();
        self.backward_full(delta_out, &dp, lr)
    }

    fn gradient(&self, delta_out: &[f32; O], grad: &mut Self::Params) {
        let dp = self.predictor_delta();
        self.gradient_full(delta_out, &dp, grad);
    }

    net_accessors!();

    fn reset_state(&mut self) {
        self.x = [0.0; I];
        self.ctx = [0.0; H];
        self.h = [0.0; H];
        self.y = [0.0; O];
        self.yp = [0.0; P];
    }

    state_words!(arrays: [x, ctx, h, y, yp], scalars: [gamma]);

    /// Also `false` if a restored `γ` is outside `[0, 1]`.
    fn state_is_finite(&self) -> bool {
        self.params.all_finite()
            && all_finite(&self.x)
            && all_finite(&self.ctx)
            && all_finite(&self.h)
            && all_finite(&self.y)
            && all_finite(&self.yp)
            && gamma_ok(self.gamma)
    }
}

/// Test support shared by the delayed-response nets' unit tests.
#[cfg(test)]
pub(crate) mod test_support {
    use crate::nets::{Net, Params};
    use crate::rng::Rng;

    /// A value from arbitrary bits half the time (NaN, ±∞, subnormals, huge values),
    /// else an ordinary value in `[−2, 2)`.
    fn wild(rng: &mut Rng) -> f32 {
        if rng.next_u32() & 1 == 0 {
            f32::from_bits(rng.next_u32())
        } else {
            rng.uniform_f32(-2.0, 2.0)
        }
    }

    /// Drives `net` through `cases` forward/backward steps with wild inputs, error
    /// terms and learning rates (and `between` after each, e.g. a feedback push):
    /// outputs must stay finite and learning must never make a parameter non-finite.
    pub(crate) fn exercise_arbitrary<const I: usize, const O: usize, N: Net<I, O>>(
        mut net: N,
        seed: u64,
        cases: usize,
        mut between: impl FnMut(&mut N, &[f32; O]),
    ) {
        let mut rng = Rng::new(seed);
        for case in 0..cases {
            let x: [f32; I] = core::array::from_fn(|_| wild(&mut rng));
            let d: [f32; O] = core::array::from_fn(|_| wild(&mut rng));
            let lr = wild(&mut rng);
            let y = net.forward(&x);
            assert!(
                y.iter().all(|v| v.is_finite()),
                "case {case}: non-finite output"
            );
            let _ = net.backward(&d, lr);
            assert!(
                net.params().all_finite(),
                "case {case}: learning poisoned the weights"
            );
            assert!(net.state_is_finite(), "case {case}: state not finite");
            between(&mut net, &d);
            if rng.below(16) == 0 {
                net.reset_state();
            }
        }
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
    use crate::nets::{Srn, SrnParams, THESIS_INIT};
    use std::vec::Vec;

    type Study1 = Esrn<8, 4, 2, 8>;
    type Study2 = Esrn<12, 4, 2, 12>;

    #[test]
    fn state_words_match_layout() {
        assert_eq!(
            EsrnParams::<8, 4, 2, 8>::LEN,
            8 * 4 + 4 + 4 * 4 + 4 * 2 + 2 + 4 * 8 + 8
        );
        assert_eq!(
            Study1::STATE_WORDS,
            EsrnParams::<8, 4, 2, 8>::LEN + 8 + 4 + 4 + 2 + 8 + 1 + 1 + Health::WORDS
        );
        assert_eq!(
            count_words(&Study1::new(&mut Rng::new(1), 0.1)),
            Study1::STATE_WORDS
        );
        assert_eq!(
            count_words(&Study2::new(&mut Rng::new(1), 0.1)),
            Study2::STATE_WORDS
        );
        assert_eq!(Study1::STATE_BYTES, 4 * Study1::STATE_WORDS);
        assert_eq!(Study1::STATE_BYTES, 528);
        assert_eq!(Study2::STATE_BYTES, 704);
    }

    fn count_words<const I: usize, const O: usize, N: Net<I, O>>(n: &N) -> usize {
        let mut c = 0;
        n.for_each_word_ref(&mut |_| c += 1);
        c
    }

    #[test]
    fn forward_known_values_with_gain() {
        // 1 input, 1 hidden, 1 motor, 1 predictor; γ = 0.25.
        // h_t = σ(2 x_t + 3 c_t), c_t = 0.75 h_{t−1} + 0.25 c_{t−1}, y = σ(−h), ŷ = σ(4h).
        let mut p = EsrnParams::<1, 1, 1, 1>::zeroed();
        p.hidden.w = [[2.0]];
        p.context = [[3.0]];
        p.output.w = [[-1.0]];
        p.predictor.w = [[4.0]];
        p.output.b = [50.0]; // ignored with bias off
        let mut n = Esrn::from_params(p).with_gamma(0.25).unwrap();
        let y1 = n.forward(&[1.0]);
        let h1 = logistic(2.0);
        assert_eq!(n.context(), &[0.0]);
        assert!((y1[0] - logistic(-h1)).abs() < 1e-7);
        assert!((n.predictions()[0] - logistic(4.0 * h1)).abs() < 1e-7);
        n.forward(&[0.0]);
        let c2 = 0.75 * h1;
        assert!((n.context()[0] - c2).abs() < 1e-7);
        let h2 = logistic(3.0 * c2);
        assert!((n.hidden()[0] - h2).abs() < 1e-7);
        n.forward(&[0.5]);
        let c3 = 0.75 * h2 + 0.25 * c2;
        assert!((n.context()[0] - c3).abs() < 1e-6);
        assert!((n.hidden()[0] - logistic(1.0 + 3.0 * c3)).abs() < 1e-6);
        assert_eq!(n.predictor_targets(), [0.5]);
    }

    #[test]
    fn gamma_zero_motor_path_equals_elman_srn_bit_for_bit() {
        let mut rng = Rng::new(11);
        let e: Esrn<5, 3, 2, 5> = Esrn::new(&mut rng, 0.5).with_gamma(0.0).unwrap();
        let sp = SrnParams::<5, 3, 2> {
            hidden: e.params().hidden.clone(),
            context: e.params().context,
            output: e.params().output.clone(),
        };
        let mut s: Srn<5, 3, 2> = Srn::from_params(sp);
        let mut e = e.with_predictor_target(PredictorTarget::Off);
        for k in 0..10 {
            let x: [f32; 5] = core::array::from_fn(|i| ((i + k) % 3) as f32 * 0.4);
            let ye = e.forward(&x);
            let ys = s.forward(&x);
            assert_eq!(ye.map(f32::to_bits), ys.map(f32::to_bits), "step {k}");
            let d = [0.05, -0.03];
            e.backward(&d, 0.3);
            s.backward(&d, 0.3);
        }
        assert_eq!(e.params().context, s.params().context);
    }

    #[test]
    fn gamma_is_validated() {
        let mut n = Study1::new(&mut Rng::new(1), THESIS_INIT);
        assert_eq!(n.gamma(), 0.3);
        assert_eq!(n.set_gamma(1.5), Err(GammaError(1.5)));
        assert!(n.set_gamma(f32::NAN).is_err());
        assert!(n.set_gamma(-0.01).is_err());
        assert_eq!(n.gamma(), 0.3);
        assert_eq!(n.set_gamma(1.0), Ok(()));
        assert_eq!(n.set_gamma(0.0), Ok(()));
        assert!(
            std::format!("{}", GammaError(2.0)).contains("not in [0, 1]"),
            "display"
        );
    }

    #[test]
    fn backward_trains_predictors_towards_the_input() {
        let mut n: Esrn<4, 3, 1, 4> = Esrn::new(&mut Rng::new(3), THESIS_INIT);
        let x = [0.9, 0.1, 0.9, 0.1];
        n.forward(&x);
        let e0 = n.predictor_error();
        for _ in 0..200 {
            n.reset_state();
            n.forward(&x);
            assert_eq!(n.backward(&[0.0], 0.5), Update::Applied);
        }
        n.reset_state();
        n.forward(&x);
        let e1 = n.predictor_error();
        assert!(e1 < 0.2 * e0, "predictor error {e0} -> {e1}");
        // Off: predictor weights do not move.
        let mut off = n.clone().with_predictor_target(PredictorTarget::Off);
        let before = off.params().predictor.clone();
        off.forward(&[0.0; 4]);
        off.backward(&[0.1], 0.5);
        assert_eq!(before, off.params().predictor);
        assert_eq!(off.predictor_error(), 0.0);
    }

    #[test]
    fn backward_equals_gradient_step_and_full_api_agrees() {
        let mut a: Esrn<4, 3, 2, 3> = Esrn::new(&mut Rng::new(4), 0.5).with_bias(true);
        a.forward(&[0.1, 0.7, 0.3, 0.9]);
        a.forward(&[0.4, 0.2, 0.8, 0.6]);
        let mut b = a.clone();
        let d = [0.2, -0.1];
        let mut g = EsrnParams::zeroed();
        b.gradient(&d, &mut g);
        b.params_mut().zip_mut(&g, &mut |w, g| *w -= 0.3 * g);
        let mut c = a.clone();
        let dp = c.predictor_delta_for(&c.predictor_targets());
        c.backward_full(&d, &dp, 0.3);
        a.backward(&d, 0.3);
        assert_eq!(a, c);
        let mut max = 0.0f32;
        let mut pa = a.params().clone();
        pa.zip_mut(b.params(), &mut |x, y| max = max.max((*x - y).abs()));
        assert!(max < 1e-7, "{max}");
    }

    /// The study-1 task in miniature: a cue on one of two inputs at the first step,
    /// then blank steps; the motor output must say which cue it was at every step.
    fn cue_error(n: &Study1, delay: usize) -> f32 {
        let mut worst = 0.0f32;
        for cue in 0..2 {
            let mut m = n.clone();
            m.reset_state();
            for (x, t) in cue_sequence(cue, delay) {
                let y = m.forward(&x);
                worst = worst.max((t[0] - y[0]).abs());
            }
        }
        worst
    }

    fn cue_sequence(cue: usize, delay: usize) -> Vec<([f32; 8], [f32; 2])> {
        let t = if cue == 0 { [0.9, 0.1] } else { [0.1, 0.9] };
        (0..=delay)
            .map(|k| {
                let mut x = [0.0f32; 8];
                x[7] = 1.0; // a constant "light" input: the thesis nets have no bias
                if k == 0 {
                    x[cue] = 1.0;
                }
                (x, t)
            })
            .collect()
    }

    #[test]
    fn remembers_a_cue_for_three_steps() {
        const DELAY: usize = 3;
        const EPOCH_CAP: usize = 20_000;
        let mut n: Study1 = Esrn::new(&mut Rng::new(21), 0.5).with_gamma(0.1).unwrap();
        let mut m: Momentum<EsrnParams<8, 4, 2, 8>> = Momentum::new(0.5);
        let e0 = cue_error(&n, DELAY);
        assert!(e0 > 0.3, "the untrained net already solves it ({e0})");
        let mut done = None;
        for epoch in 0..EPOCH_CAP {
            for cue in 0..2 {
                n.reset_state();
                for (x, t) in cue_sequence((cue + epoch) % 2, DELAY) {
                    train_step_momentum(&mut n, &mut m, &x, &t, 0.3);
                }
            }
            if cue_error(&n, DELAY) < 0.3 {
                done = Some(epoch);
                break;
            }
        }
        assert!(
            done.is_some(),
            "cue not held for {DELAY} steps in {EPOCH_CAP} epochs (start {e0}, now {})",
            cue_error(&n, DELAY)
        );
    }

    #[test]
    fn training_reduces_error_on_a_sequence_with_thesis_settings() {
        let mut n: Study1 = Esrn::new(&mut Rng::new(8), THESIS_INIT);
        let mut m: Momentum<EsrnParams<8, 4, 2, 8>> = Momentum::new(0.9);
        let err = |n: &Study1| -> f32 {
            let mut total = 0.0;
            for cue in 0..2 {
                let mut c = n.clone();
                c.reset_state();
                for (x, t) in cue_sequence(cue, 2) {
                    let y = c.forward(&x);
                    total += sq_error(&y, &t) + c.predictor_error();
                }
            }
            total
        };
        let e0 = err(&n);
        for _ in 0..100 {
            for cue in 0..2 {
                n.reset_state();
                for (x, t) in cue_sequence(cue, 2) {
                    train_step_momentum(&mut n, &mut m, &x, &t, 0.3);
                }
            }
        }
        let e1 = err(&n);
        assert!(e1 < 0.5 * e0, "{e0} -> {e1}");
    }

    #[test]
    fn determinism_and_word_round_trip() {
        let run = || {
            let mut rng = Rng::new(5);
            let mut n: Study2 = Esrn::new(&mut rng, THESIS_INIT);
            let mut out = Vec::new();
            for _ in 0..15 {
                let x: [f32; 12] = core::array::from_fn(|_| rng.next_f32());
                let y = n.forward(&x);
                let _ = n.backward(&[0.1, -0.05], 0.3);
                out.extend(y.iter().chain(n.predictions().iter()).map(|v| v.to_bits()));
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
        let mut wm = Vec::new();
        na.clone().for_each_word(&mut |w| wm.push(*w));
        assert_eq!(wa, wm);
        let mut fresh: Study2 = Esrn::new(&mut Rng::new(77), THESIS_INIT)
            .with_gamma(0.9)
            .unwrap()
            .with_predictor_target(PredictorTarget::Off);
        let mut it = wa.iter();
        fresh.for_each_word(&mut |w| *w = *it.next().unwrap());
        assert_eq!(fresh, na);
        // and the restored net continues identically
        let (mut c1, mut c2) = (na.clone(), fresh);
        let x = [0.3f32; 12];
        assert_eq!(
            c1.forward(&x).map(f32::to_bits),
            c2.forward(&x).map(f32::to_bits)
        );
    }

    #[test]
    fn non_finite_guard_and_bad_restored_gamma() {
        let mut n: Esrn<3, 2, 2, 3> = Esrn::new(&mut Rng::new(7), THESIS_INIT);
        let y = n.forward(&[f32::NAN, f32::NEG_INFINITY, 0.5]);
        assert!(y.iter().all(|v| v.is_finite()));
        assert_eq!(n.predictor_targets(), [0.0, 0.0, 0.5]);
        let before = n.params().clone();
        assert_eq!(n.backward(&[f32::NAN, 0.0], 0.1), Update::Skipped);
        assert_eq!(n.backward(&[0.1, 0.0], f32::INFINITY), Update::Skipped);
        assert_eq!(
            n.backward_full(&[0.0, 0.0], &[0.0, f32::NAN, 0.0], 0.1),
            Update::Skipped
        );
        assert_eq!(&before, n.params());
        assert_eq!(
            n.health(),
            Health {
                inputs_sanitised: 2,
                updates_skipped: 3
            }
        );
        assert!(n.state_is_finite());
        // A checkpoint with γ = NaN: detected, and nothing panics or goes non-finite out.
        let mut words = Vec::new();
        n.for_each_word_ref(&mut |w| words.push(w));
        let gi = EsrnParams::<3, 2, 2, 3>::LEN + 3 + 2 + 2 + 2 + 3;
        words[gi] = f32::NAN.to_bits();
        let mut it = words.iter();
        n.for_each_word(&mut |w| *w = *it.next().unwrap());
        assert!(n.gamma().is_nan());
        assert!(!n.state_is_finite());
        for _ in 0..3 {
            assert!(n.forward(&[0.1, 0.2, 0.3]).iter().all(|v| v.is_finite()));
        }
    }

    #[test]
    fn arbitrary_values_never_poison_the_net() {
        let n: Study2 = Esrn::new(&mut Rng::new(12), THESIS_INIT).with_bias(true);
        super::test_support::exercise_arbitrary(n, 1, 2000, |_, _| {});
        let n: Study1 = Esrn::new(&mut Rng::new(13), THESIS_INIT);
        super::test_support::exercise_arbitrary(n, 2, 2000, |n, d| {
            let dp = [d[0]; 8];
            let _ = n.backward_full(d, &dp, 0.3);
        });
    }

    #[test]
    fn reset_state_zeroes_activations_only() {
        let mut n: Study1 = Esrn::new(&mut Rng::new(9), THESIS_INIT)
            .with_gamma(0.7)
            .unwrap();
        let p = n.params().clone();
        n.forward(&[1.0; 8]);
        n.forward(&[1.0; 8]);
        n.reset_state();
        assert_eq!(n.context(), &[0.0; 4]);
        assert_eq!(n.hidden(), &[0.0; 4]);
        assert_eq!(n.predictions(), &[0.0; 8]);
        assert_eq!(n.output(), &[0.0; 2]);
        assert_eq!(n.gamma(), 0.7);
        assert_eq!(&p, n.params());
    }
}
