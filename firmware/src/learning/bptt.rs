//! Truncated backpropagation through time (BPTT) for the recurrent nets, with a
//! fixed-size history: no heap (and the [panic contract](protocol#panic-contract)).
//!
//! [`super::backprop`] trains recurrent nets one step in time (Elman's scheme: the
//! context is treated as an input, no error reaches earlier steps). That cannot assign
//! credit for an output at tick `t` to what the net saw at tick `t − d`, which a delayed
//! response needs (thesis ch. 9; docs/DELAYED.md has the measurements). This module
//! adds the standard remedy, truncated BPTT after Williams & Peng (1990), "BPTT(h; h′)":
//!
//! - after every forward pass the net's per-step activations are recorded
//!   ([`Unroll::record`]) into a ring buffer of the newest `T` steps ([`Bptt`]), with
//!   the step's output error term `δ = −∂E/∂net` if it has a target;
//! - every so often (the caller decides: every `h′` steps and at the end of a
//!   sequence) [`Bptt::gradient`] runs backwards from the newest recorded step through
//!   at most `T` steps (`h = T`), injecting the error terms that have not been injected
//!   yet and carrying the error on the recurrent state from each step to the one
//!   before ([`Unroll::backward_step`]); it returns `∂E/∂w` summed over those steps,
//!   which the caller applies (e.g. [`Bptt::apply`] with [`super::Momentum`]).
//!
//! With `T` ≥ the sequence length and one gradient at the end of the sequence this is
//! exact BPTT of `E = Σ_t ½‖t_t − y_t‖² (+ the net's own auxiliary error)` over the
//! sequence (gradient-checked against finite differences in [`check_sequence`]).
//! Between two gradients the weights are not changed, so the recorded activations are
//! those of the current weights; across updates they are the weights of their time
//! (the usual approximation of online BPTT).
//!
//! # What each net's `Unroll` differentiates (the same error its `Net::backward` does)
//! - [`Srn`]: context `c(t+1) = h(t)`;
//! - [`Esrn`]: context `c(t+1) = (1 − γ) h(t) + γ c(t)` (eq. 9.3) and, at steps with a
//!   target, the auto-associative predictor error `½ Σ_p (x_p(t) − ŷ_p(t))²` when the
//!   net trains its predictors ([`crate::nets::PredictorTarget::Input`]);
//! - [`Narx`]: with [`FeedbackSource::Activations`] the delay lines hold the net's own
//!   previous outputs, so error flows through them (`z_0(t+1) = y(t)`,
//!   `z_k(t+1) = z_{k−1}(t)`); with [`FeedbackSource::External`] they are inputs and no
//!   error flows back;
//! - [`Sdm`]: input state `s(t+1) = u(t)` through the identity input layer
//!   `u = clamp(x + α s + W s)` (derivative 0 where it clamps).
//!
//! The hybrid second-order net ([`crate::nets::Hybrid`]) has no `Unroll`: its
//! master/slave weight dynamics are trained one step in time only.
//!
//! # Non-finite policy
//! Recording and the backward pass only read the net; gradients are plain sums and may
//! be non-finite if the net's state is (e.g. restored from a corrupt checkpoint).
//! [`Bptt::apply`] goes through [`super::Momentum::apply`], which refuses a
//! non-finite update as a whole ([`Update::Skipped`]). Nothing here indexes outside
//! its fixed-size arrays or panics on any value.

use super::momentum::Momentum;
use crate::nets::sdm::input_deltas;
use crate::nets::{
    Dense, Esrn, FeedbackSource, Logistic, Narx, Net, OutputActivation, Params, PredictorTarget,
    Sdm, Srn, Update, logistic_deltas,
};

/// A recurrent net whose forward steps can be recorded and back-propagated through
/// time (see the module docs).
pub trait Unroll<const I: usize, const O: usize>: Net<I, O> {
    /// What one step's backward pass needs, recorded right after its forward pass.
    type Step: Copy + core::fmt::Debug;
    /// The error carried from a step to the step before it: `−∂E/∂(recurrent state the
    /// step handed to the next step)`.
    type Carry: Copy + core::fmt::Debug;

    /// An all-zero step (fills the history before anything is recorded).
    fn blank_step() -> Self::Step;

    /// The zero carry (the newest step: no later step has used its state yet).
    fn zero_carry() -> Self::Carry;

    /// The activations of the last forward pass.
    fn record(&self) -> Self::Step;

    /// Backward through one recorded step with the net's current weights:
    /// `delta_out` is the step's injected output error term (`None`: none injected),
    /// `carry` the error on the state this step handed on (from the later step). Adds
    /// this step's share of `∂E/∂w` into `grad` and returns the carry for the step
    /// before.
    fn backward_step(
        &self,
        step: &Self::Step,
        delta_out: Option<&[f32; O]>,
        carry: &Self::Carry,
        grad: &mut Self::Params,
    ) -> Self::Carry;
}

/// The history of the newest `T` steps of one sequence and the gradient scratch
/// (see the module docs). `T ≥ 1` is checked at compile time.
#[derive(Clone, Debug)]
pub struct Bptt<N: Unroll<I, O>, const I: usize, const O: usize, const T: usize> {
    steps: [N::Step; T],
    deltas: [[f32; O]; T],
    pending: [bool; T],
    /// Slot the next step goes into.
    head: usize,
    /// Recorded steps (≤ T).
    len: usize,
    grad: N::Params,
}

impl<N: Unroll<I, O>, const I: usize, const O: usize, const T: usize> Default for Bptt<N, I, O, T> {
    fn default() -> Self {
        Self::new()
    }
}

impl<N: Unroll<I, O>, const I: usize, const O: usize, const T: usize> Bptt<N, I, O, T> {
    /// The history length `h` (steps an error can travel back, counting its own).
    pub const WINDOW: usize = T;

    /// An empty history.
    pub fn new() -> Self {
        const { assert!(T > 0, "Bptt: the history needs at least one step") };
        Self {
            steps: [N::blank_step(); T],
            deltas: [[0.0; O]; T],
            pending: [false; T],
            head: 0,
            len: 0,
            grad: N::Params::zeroed(),
        }
    }

    /// Forgets every recorded step (call with `Net::reset_state` at a sequence start).
    pub fn clear(&mut self) {
        self.head = 0;
        self.len = 0;
        self.pending = [false; T];
    }

    /// Recorded steps (at most `T`).
    pub fn len(&self) -> usize {
        self.len
    }

    /// `true` if nothing is recorded.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Recorded steps whose error term has not been injected yet (a step pushed out of
    /// the history before a gradient was taken is lost, so take one at least every `T`
    /// steps).
    pub fn pending(&self) -> usize {
        self.pending.iter().filter(|p| **p).count()
    }

    /// Records the net's last forward pass with its output error term (`None`: the
    /// step has no target). The oldest step falls out when the history is full.
    pub fn push(&mut self, net: &N, delta_out: Option<[f32; O]>) {
        let i = self.head % T;
        if let (Some(s), Some(d), Some(p)) = (
            self.steps.get_mut(i),
            self.deltas.as_mut_slice().get_mut(i),
            self.pending.get_mut(i),
        ) {
            *s = net.record();
            *d = delta_out.unwrap_or([0.0; O]);
            *p = delta_out.is_some();
        }
        self.head = (i + 1) % T;
        self.len = (self.len + 1).min(T);
    }

    /// Forward pass of `x` and [`Bptt::push`] with the squared-error term towards
    /// `target` (`None`: no target at this step). Returns the outputs.
    pub fn forward(&mut self, net: &mut N, x: &[f32; I], target: Option<&[f32; O]>) -> [f32; O] {
        let y = net.forward(x);
        let d = target.map(|t| <N::Act as OutputActivation>::sq_error_delta(&y, t));
        self.push(net, d);
        y
    }

    /// `∂E/∂w` back through the whole history with the net's current weights,
    /// injecting every pending error term (they are then no longer pending). Steps
    /// stay recorded, so later errors still travel back through them.
    pub fn gradient(&mut self, net: &N) -> &N::Params {
        self.grad.fill(0.0);
        let mut carry = N::zero_carry();
        for k in 0..self.len {
            // Newest first: slot head − 1 − k (mod T).
            let i = (self.head + T - 1 - k) % T; // k < len ≤ T
            let (Some(step), Some(delta), Some(pending)) = (
                self.steps.get(i),
                self.deltas.as_slice().get(i),
                self.pending.get_mut(i),
            ) else {
                break;
            };
            let d = if *pending { Some(delta) } else { None };
            *pending = false;
            carry = net.backward_step(step, d, &carry, &mut self.grad);
        }
        &self.grad
    }

    /// [`Bptt::gradient`] applied to the net's weights through `m`:
    /// `Δw = −lr·∂E/∂w + μ·Δw_prev`, all-or-nothing under the non-finite guard.
    pub fn apply(&mut self, net: &mut N, m: &mut Momentum<N::Params>, lr: f32) -> Update {
        self.gradient(net);
        m.apply(net.params_mut(), &self.grad, lr)
    }
}

// ---------------------------------------------------------------------------------
// Gradient accumulation helpers (g ← g + ∂E/∂w for w += lr·δ⊗x)
// ---------------------------------------------------------------------------------

/// `g.w −= δ⊗x`, `g.b −= δ` (with bias).
#[inline]
fn acc_dense<const N: usize, const M: usize>(
    g: &mut Dense<N, M>,
    delta: &[f32; M],
    x: &[f32; N],
    bias: bool,
) {
    acc_weights(&mut g.w, delta, x);
    if bias {
        for (b, d) in g.b.iter_mut().zip(delta.iter()) {
            *b -= *d;
        }
    }
}

/// `g[m][n] −= δ_m x_n`.
#[inline]
fn acc_weights<const N: usize, const M: usize>(
    g: &mut [[f32; N]; M],
    delta: &[f32; M],
    x: &[f32; N],
) {
    for (row, d) in g.iter_mut().zip(delta.iter()) {
        if *d != 0.0 {
            for (gi, xi) in row.iter_mut().zip(x.iter()) {
                *gi -= *d * *xi;
            }
        }
    }
}

/// `Σ_m δ_m w[m][n]` for each `n` (the error a layer sends back to its inputs).
#[inline]
fn back<const N: usize, const M: usize>(w: &[[f32; N]; M], delta: &[f32; M]) -> [f32; N] {
    crate::nets::weights_back(w, delta)
}

/// Adds the error a later step sends back (`carry`) to `v`.
#[inline]
fn add_carry<const N: usize>(v: &mut [f32; N], carry: &[f32; N]) {
    for (x, c) in v.iter_mut().zip(carry.iter()) {
        *x += *c;
    }
}

// ---------------------------------------------------------------------------------
// Srn
// ---------------------------------------------------------------------------------

/// One recorded step of an [`Srn`] / [`Esrn`]: input, the context it used, hidden.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SrnStep<const I: usize, const H: usize> {
    /// Sanitised input.
    pub x: [f32; I],
    /// Context the step used.
    pub ctx: [f32; H],
    /// Hidden activations.
    pub h: [f32; H],
}

impl<const I: usize, const H: usize, const O: usize, A: OutputActivation> Unroll<I, O>
    for Srn<I, H, O, A>
{
    type Step = SrnStep<I, H>;
    /// `−∂E/∂c(t+1)`.
    type Carry = [f32; H];

    fn blank_step() -> Self::Step {
        SrnStep {
            x: [0.0; I],
            ctx: [0.0; H],
            h: [0.0; H],
        }
    }

    fn zero_carry() -> Self::Carry {
        [0.0; H]
    }

    fn record(&self) -> Self::Step {
        SrnStep {
            x: *self.input(),
            ctx: *self.context(),
            h: *self.hidden(),
        }
    }

    fn backward_step(
        &self,
        step: &Self::Step,
        delta_out: Option<&[f32; O]>,
        carry: &Self::Carry,
        grad: &mut Self::Params,
    ) -> Self::Carry {
        let p = self.params();
        let bias = self.bias();
        let dy = delta_out.copied().unwrap_or([0.0; O]);
        // c(t+1) = h(t): the carry adds to the hidden layer's back-propagated error.
        let mut bh = p.output.back(&dy);
        add_carry(&mut bh, carry);
        let dh = logistic_deltas(&bh, &step.h);
        acc_dense(&mut grad.output, &dy, &step.h, bias);
        acc_dense(&mut grad.hidden, &dh, &step.x, bias);
        acc_weights(&mut grad.context, &dh, &step.ctx);
        back(&p.context, &dh)
    }
}

// ---------------------------------------------------------------------------------
// Esrn
// ---------------------------------------------------------------------------------

/// One recorded step of an [`Esrn`]: the SRN part and the predictor outputs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EsrnStep<const I: usize, const H: usize, const P: usize> {
    /// Input, context used, hidden.
    pub srn: SrnStep<I, H>,
    /// Predictor outputs `ŷ`.
    pub yp: [f32; P],
}

impl<const I: usize, const H: usize, const O: usize, const P: usize> Unroll<I, O>
    for Esrn<I, H, O, P>
{
    type Step = EsrnStep<I, H, P>;
    /// `−∂E/∂c(t+1)`.
    type Carry = [f32; H];

    fn blank_step() -> Self::Step {
        EsrnStep {
            srn: SrnStep {
                x: [0.0; I],
                ctx: [0.0; H],
                h: [0.0; H],
            },
            yp: [0.0; P],
        }
    }

    fn zero_carry() -> Self::Carry {
        [0.0; H]
    }

    fn record(&self) -> Self::Step {
        EsrnStep {
            srn: SrnStep {
                x: *self.input(),
                ctx: *self.context(),
                h: *self.hidden(),
            },
            yp: *self.predictions(),
        }
    }

    fn backward_step(
        &self,
        step: &Self::Step,
        delta_out: Option<&[f32; O]>,
        carry: &Self::Carry,
        grad: &mut Self::Params,
    ) -> Self::Carry {
        let p = self.params();
        let bias = self.bias();
        let g = self.gamma();
        let s = &step.srn;
        let (dy, dp) = match delta_out {
            Some(d) => {
                let dp = match self.predictor_target() {
                    PredictorTarget::Input => {
                        let t: [f32; P] =
                            core::array::from_fn(|k| s.x.as_slice().get(k).copied().unwrap_or(0.0));
                        Logistic::sq_error_delta(&step.yp, &t)
                    }
                    PredictorTarget::Off => [0.0; P],
                };
                (*d, dp)
            }
            None => ([0.0; O], [0.0; P]),
        };
        // c(t+1) = (1 − γ) h(t) + γ c(t) (eq. 9.3).
        let mut bh = p.output.back(&dy);
        let bp = p.predictor.back(&dp);
        for ((b, q), c) in bh.iter_mut().zip(bp.iter()).zip(carry.iter()) {
            *b += *q + (1.0 - g) * *c;
        }
        let dh = logistic_deltas(&bh, &s.h);
        acc_dense(&mut grad.output, &dy, &s.h, bias);
        acc_dense(&mut grad.predictor, &dp, &s.h, bias);
        acc_dense(&mut grad.hidden, &dh, &s.x, bias);
        acc_weights(&mut grad.context, &dh, &s.ctx);
        let mut out = back(&p.context, &dh);
        for (o, c) in out.iter_mut().zip(carry.iter()) {
            *o += g * *c;
        }
        out
    }
}

// ---------------------------------------------------------------------------------
// Narx
// ---------------------------------------------------------------------------------

/// One recorded step of a [`Narx`] net: input, the plan (delay lines) it used, hidden,
/// outputs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NarxStep<const I: usize, const K: usize, const H: usize, const O: usize> {
    /// Sanitised input.
    pub x: [f32; I],
    /// Delay lines the step used.
    pub plan: [[f32; O]; K],
    /// Hidden activations.
    pub h: [f32; H],
    /// Outputs.
    pub y: [f32; O],
}

impl<const I: usize, const K: usize, const H: usize, const O: usize> Unroll<I, O>
    for Narx<I, K, H, O>
{
    type Step = NarxStep<I, K, H, O>;
    /// `−∂E/∂z(t+1)`, per delay line.
    type Carry = [[f32; O]; K];

    fn blank_step() -> Self::Step {
        NarxStep {
            x: [0.0; I],
            plan: [[0.0; O]; K],
            h: [0.0; H],
            y: [0.0; O],
        }
    }

    fn zero_carry() -> Self::Carry {
        [[0.0; O]; K]
    }

    fn record(&self) -> Self::Step {
        NarxStep {
            x: *self.input(),
            plan: *self.plan(),
            h: *self.hidden(),
            y: *self.output(),
        }
    }

    fn backward_step(
        &self,
        step: &Self::Step,
        delta_out: Option<&[f32; O]>,
        carry: &Self::Carry,
        grad: &mut Self::Params,
    ) -> Self::Carry {
        let p = self.params();
        let bias = self.bias();
        let own = self.feedback_source() == FeedbackSource::Activations;
        let mut dy = delta_out.copied().unwrap_or([0.0; O]);
        if own && let Some(c0) = carry.first() {
            // z_0(t+1) = y(t): its error reaches y's net input through σ'.
            for ((d, c), y) in dy.iter_mut().zip(c0.iter()).zip(step.y.iter()) {
                *d += *c * crate::math::logistic_deriv(*y);
            }
        }
        let dh = logistic_deltas(&p.output.back(&dy), &step.h);
        acc_dense(&mut grad.output, &dy, &step.h, bias);
        acc_dense(&mut grad.hidden, &dh, &step.x, bias);
        for (gk, zk) in grad.plan.iter_mut().zip(step.plan.iter()) {
            acc_weights(gk, &dh, zk);
        }
        let mut out = [[0.0f32; O]; K];
        if own {
            for (k, (o, wk)) in out.iter_mut().zip(p.plan.iter()).enumerate() {
                *o = back(wk, &dh);
                // z_k(t) = z_{k+1}(t+1).
                if let Some(next) = carry.as_slice().get(k + 1) {
                    for (v, c) in o.iter_mut().zip(next.iter()) {
                        *v += *c;
                    }
                }
            }
        }
        out
    }
}

// ---------------------------------------------------------------------------------
// Sdm
// ---------------------------------------------------------------------------------

/// One recorded step of an [`Sdm`]: the input state it used and its input layer.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SdmStep<const I: usize> {
    /// Input state `s(t)`.
    pub s: [f32; I],
    /// Input layer `u(t)`.
    pub u: [f32; I],
}

impl<const I: usize, const O: usize> Unroll<I, O> for Sdm<I, O> {
    type Step = SdmStep<I>;
    /// `−∂E/∂s(t+1)`.
    type Carry = [f32; I];

    fn blank_step() -> Self::Step {
        SdmStep {
            s: [0.0; I],
            u: [0.0; I],
        }
    }

    fn zero_carry() -> Self::Carry {
        [0.0; I]
    }

    fn record(&self) -> Self::Step {
        SdmStep {
            s: *self.input_state(),
            u: *self.input_layer(),
        }
    }

    fn backward_step(
        &self,
        step: &Self::Step,
        delta_out: Option<&[f32; O]>,
        carry: &Self::Carry,
        grad: &mut Self::Params,
    ) -> Self::Carry {
        let p = self.params();
        let bias = self.bias();
        let a = self.alpha();
        let dy = delta_out.copied().unwrap_or([0.0; O]);
        // s(t+1) = u(t).
        let mut bu = p.output.back(&dy);
        add_carry(&mut bu, carry);
        let du = input_deltas(&bu, &step.u);
        acc_dense(&mut grad.output, &dy, &step.u, bias);
        acc_dense(&mut grad.state, &du, &step.s, bias);
        // u(t) = clamp(x + α s(t) + W s(t)).
        let mut out = back(&p.state.w, &du);
        for (o, d) in out.iter_mut().zip(du.iter()) {
            *o += a * *d;
        }
        out
    }
}

// ---------------------------------------------------------------------------------
// Gradient checks
// ---------------------------------------------------------------------------------

/// Finite-difference check of exact BPTT over one sequence of `L` steps from a reset
/// state, targets at every step: the max relative error (as
/// [`super::gradcheck::rel_error`], five-point stencil with
/// [`super::gradcheck::EPSILON`]) between [`Bptt::gradient`] (history `T ≥ L`, one
/// gradient at the end) and the numeric derivative of
/// `E = Σ_t ½‖t_t − y_t‖² + aux(net after step t)` (`aux`: the net's own extra error,
/// e.g. the enhanced SRN's predictor error; `|_| 0.0` for none).
pub fn check_sequence<N: Unroll<I, O>, const I: usize, const O: usize, const L: usize>(
    net: &N,
    xs: &[[f32; I]; L],
    ts: &[[f32; O]; L],
    aux: &impl Fn(&N) -> f64,
) -> f32 {
    use super::gradcheck::{EPSILON, rel_error};
    let seq_error = |n: &N| -> f64 {
        let mut c = n.clone();
        c.reset_state();
        let mut e = 0.0f64;
        for (x, t) in xs.iter().zip(ts.iter()) {
            let y = c.forward(x);
            e += y
                .iter()
                .zip(t.iter())
                .map(|(y, t)| {
                    let d = f64::from(*t) - f64::from(*y);
                    0.5 * d * d
                })
                .sum::<f64>()
                + aux(&c);
        }
        e
    };
    let mut probe = net.clone();
    probe.reset_state();
    let mut b: Bptt<N, I, O, L> = Bptt::new();
    for (x, t) in xs.iter().zip(ts.iter()) {
        b.forward(&mut probe, x, Some(t));
    }
    let g = b.gradient(&probe).clone();
    let mut worst = 0.0f32;
    let mut k = 0usize;
    while let Some(w0) = net.params().get(k) {
        let e_at = |w: f32| -> f64 {
            let mut c = net.clone();
            c.params_mut().set(k, w);
            seq_error(&c)
        };
        let (wp, wm) = (w0 + EPSILON, w0 - EPSILON);
        let (wpp, wmm) = (w0 + 2.0 * EPSILON, w0 - 2.0 * EPSILON);
        let h = (f64::from(wpp) - f64::from(wmm)) / 4.0;
        // Deliberate rounding: the f64 reference derivative, compared in f32.
        #[allow(clippy::cast_possible_truncation)]
        let numeric =
            ((-e_at(wpp) + 8.0 * e_at(wp) - 8.0 * e_at(wm) + e_at(wmm)) / (12.0 * h)) as f32;
        worst = worst.max(rel_error(g.get(k).unwrap_or(f32::NAN), numeric));
        k += 1;
    }
    worst
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use crate::learning::backprop::output_delta;
    use crate::learning::gradcheck::{CHECK_INIT, CHECK_SEED, SDM_STATE_INIT, TOLERANCE};
    use crate::rng::Rng;

    const L: usize = 7;

    fn sequence<const I: usize, const O: usize>(rng: &mut Rng) -> ([[f32; I]; L], [[f32; O]; L]) {
        let xs = core::array::from_fn(|_| core::array::from_fn(|_| rng.next_f32()));
        let ts = core::array::from_fn(|_| core::array::from_fn(|_| rng.uniform_f32(0.1, 0.9)));
        (xs, ts)
    }

    fn esrn_aux<const I: usize, const H: usize, const O: usize, const P: usize>(
        n: &Esrn<I, H, O, P>,
    ) -> f64 {
        f64::from(n.predictor_error())
    }

    #[test]
    fn bptt_gradient_matches_finite_differences_srn() {
        let mut rng = Rng::new(CHECK_SEED);
        let net = Srn::<6, 4, 2>::new(&mut rng, CHECK_INIT).with_bias(true);
        let (xs, ts) = sequence::<6, 2>(&mut rng);
        let e = check_sequence(&net, &xs, &ts, &|_| 0.0);
        std::eprintln!("bptt srn: {e:.2e}");
        assert!(e < TOLERANCE, "srn bptt max relative error {e}");
    }

    #[test]
    fn bptt_gradient_matches_finite_differences_esrn() {
        for (gamma, bias) in [(0.0, true), (0.3, true), (0.7, false), (0.9, true)] {
            let mut rng = Rng::new(CHECK_SEED);
            let net = Esrn::<8, 4, 2, 8>::new(&mut rng, CHECK_INIT)
                .with_bias(bias)
                .with_gamma(gamma)
                .unwrap();
            let (xs, ts) = sequence::<8, 2>(&mut rng);
            let e = check_sequence(&net, &xs, &ts, &esrn_aux);
            std::eprintln!("bptt esrn gamma {gamma}: {e:.2e}");
            assert!(e < TOLERANCE, "esrn γ {gamma} bptt max relative error {e}");
            // Predictors off: the motor error alone.
            let off = net.with_predictor_target(PredictorTarget::Off);
            let e = check_sequence(&off, &xs, &ts, &|_| 0.0);
            assert!(e < TOLERANCE, "esrn γ {gamma} predictors off: {e}");
        }
    }

    #[test]
    fn bptt_gradient_matches_finite_differences_narx() {
        let mut rng = Rng::new(CHECK_SEED);
        let net = Narx::<12, 3, 4, 2>::new(&mut rng, CHECK_INIT).with_bias(true);
        let (xs, ts) = sequence::<12, 2>(&mut rng);
        let e = check_sequence(&net, &xs, &ts, &|_| 0.0);
        std::eprintln!("bptt narx: {e:.2e}");
        assert!(e < TOLERANCE, "narx bptt max relative error {e}");
    }

    #[test]
    fn bptt_gradient_matches_finite_differences_sdm() {
        for alpha in [0.0, 0.5] {
            let mut rng = Rng::new(CHECK_SEED);
            let mut net = Sdm::<12, 2>::new(&mut rng, CHECK_INIT);
            net.params_mut()
                .state
                .for_each_mut(&mut |w| *w *= SDM_STATE_INIT / CHECK_INIT);
            let net = net.with_bias(true).with_alpha(alpha).unwrap();
            let (xs, ts) = sequence::<12, 2>(&mut rng);
            let e = check_sequence(&net, &xs, &ts, &|_| 0.0);
            std::eprintln!("bptt sdm alpha {alpha}: {e:.2e}");
            assert!(e < TOLERANCE, "sdm α {alpha} bptt max relative error {e}");
        }
    }

    /// The checker must see a wrong carry: the same ESRN with the recurrent error
    /// dropped (one-step backprop) is not the sequence gradient.
    #[cfg(not(feature = "micromath"))]
    #[test]
    fn one_step_backprop_is_not_the_sequence_gradient() {
        let mut rng = Rng::new(CHECK_SEED);
        let net = Esrn::<8, 4, 2, 8>::new(&mut rng, CHECK_INIT)
            .with_bias(true)
            .with_gamma(0.3)
            .unwrap();
        let (xs, ts) = sequence::<8, 2>(&mut rng);
        // One-step gradient summed over the sequence, as Net::gradient gives it.
        let mut c = net.clone();
        c.reset_state();
        let mut sum = <Esrn<8, 4, 2, 8> as Net<8, 2>>::Params::zeroed();
        let mut g = sum.clone();
        for (x, t) in xs.iter().zip(ts.iter()) {
            let y = c.forward(x);
            c.gradient(&output_delta::<8, 2, Esrn<8, 4, 2, 8>>(&y, t), &mut g);
            sum.zip_mut(&g, &mut |a, b| *a += b);
        }
        let mut probe = net.clone();
        probe.reset_state();
        let mut b: Bptt<Esrn<8, 4, 2, 8>, 8, 2, L> = Bptt::new();
        for (x, t) in xs.iter().zip(ts.iter()) {
            b.forward(&mut probe, x, Some(t));
        }
        let full = b.gradient(&probe).clone();
        let mut worst = 0.0f32;
        let mut i = 0;
        while let (Some(a), Some(f)) = (sum.get(i), full.get(i)) {
            worst = worst.max(crate::learning::gradcheck::rel_error(a, f));
            i += 1;
        }
        assert!(worst > 10.0 * TOLERANCE, "one-step = BPTT? {worst}");
        // ... but the output layer's gradient is the same (no recurrence above it).
        assert!(
            (sum.output.w[0][0] - full.output.w[0][0]).abs() < 1e-6,
            "output layer differs"
        );
    }

    /// Gradients taken in pieces (every 3 steps) over an unchanged net add up to the
    /// gradient taken once at the end: nothing is injected twice or lost.
    #[test]
    fn gradients_in_pieces_add_up_to_the_whole() {
        let mut rng = Rng::new(3);
        let net = Esrn::<8, 4, 2, 8>::new(&mut rng, 0.5)
            .with_gamma(0.5)
            .unwrap();
        let (xs, ts) = sequence::<8, 2>(&mut rng);
        let mut whole: Bptt<Esrn<8, 4, 2, 8>, 8, 2, 16> = Bptt::new();
        let mut parts = whole.clone();
        let (mut a, mut b) = (net.clone(), net.clone());
        let mut sum = <Esrn<8, 4, 2, 8> as Net<8, 2>>::Params::zeroed();
        for (k, (x, t)) in xs.iter().zip(ts.iter()).enumerate() {
            whole.forward(&mut a, x, Some(t));
            parts.forward(&mut b, x, Some(t));
            if k % 3 == 2 || k + 1 == L {
                assert!(parts.pending() > 0);
                let g = parts.gradient(&b);
                sum.zip_mut(g, &mut |s, v| *s += v);
                assert_eq!(parts.pending(), 0);
            }
        }
        let g = whole.gradient(&a).clone();
        let mut worst = 0.0f32;
        let mut i = 0;
        while let (Some(x), Some(y)) = (sum.get(i), g.get(i)) {
            worst = worst.max((x - y).abs());
            i += 1;
        }
        assert!(worst < 1e-6, "pieces differ from the whole by {worst}");
    }

    /// A window shorter than the sequence: errors travel back at most `T` steps, the
    /// oldest steps fall out, and nothing panics.
    #[test]
    fn truncation_window_limits_how_far_errors_travel() {
        let mut rng = Rng::new(4);
        let net = Srn::<3, 2, 1>::new(&mut rng, 0.5);
        let mut b: Bptt<Srn<3, 2, 1>, 3, 1, 2> = Bptt::new();
        let mut n = net.clone();
        // An error only at the first step, then two steps without targets: the first
        // step falls out of the 2-step history before a gradient is taken.
        b.forward(&mut n, &[1.0, 0.0, 0.0], Some(&[0.9]));
        b.forward(&mut n, &[0.0, 1.0, 0.0], None);
        b.forward(&mut n, &[0.0, 0.0, 1.0], None);
        assert_eq!(b.len(), 2);
        assert_eq!(b.pending(), 0);
        assert_eq!(b.gradient(&n).max_abs(), 0.0);
        b.clear();
        assert!(b.is_empty());
        assert_eq!(b.gradient(&n).max_abs(), 0.0);
    }

    #[test]
    fn non_finite_state_gives_a_skipped_update_not_poisoned_weights() {
        let mut rng = Rng::new(5);
        let mut n = Esrn::<3, 2, 2, 3>::new(&mut rng, 0.5);
        let mut b: Bptt<Esrn<3, 2, 2, 3>, 3, 2, 4> = Bptt::new();
        let mut m = Momentum::new(0.9);
        b.forward(&mut n, &[0.1, f32::NAN, 0.3], Some(&[0.9, 0.1]));
        b.push(&n, Some([f32::NAN, 0.0]));
        let before = n.params().clone();
        assert_eq!(b.apply(&mut n, &mut m, 0.1), Update::Skipped);
        assert_eq!(&before, n.params());
        b.forward(&mut n, &[0.1, 0.2, 0.3], Some(&[0.9, 0.1]));
        assert_eq!(b.apply(&mut n, &mut m, f32::INFINITY), Update::Skipped);
        assert_eq!(b.apply(&mut n, &mut m, 0.1), Update::Applied);
        assert!(n.params().all_finite());
    }

    #[test]
    fn bptt_learns_to_time_a_response_after_a_cue() {
        // A cue on input 0 at step 0 (one of two), then 4 blank steps; the target is
        // "rest" (0.1, 0.1) until step 4, where output 0 or 1 (by cue) must go to 0.9.
        // Input 2 is a constant 1 (no bias); the outputs must be timed from the context.
        const D: usize = 4;
        let seq = |cue: usize| -> ([[f32; 3]; D + 1], [[f32; 2]; D + 1]) {
            let xs = core::array::from_fn(|k| {
                let mut x = [0.0, 0.0, 1.0];
                if k == 0 {
                    x[cue] = 1.0;
                }
                x
            });
            let ts = core::array::from_fn(|k| {
                if k == D {
                    if cue == 0 { [0.9, 0.1] } else { [0.1, 0.9] }
                } else {
                    [0.1, 0.1]
                }
            });
            (xs, ts)
        };
        let worst = |n: &Srn<3, 6, 2>| -> f32 {
            let mut w = 0.0f32;
            for cue in 0..2 {
                let (xs, ts) = seq(cue);
                let mut c = n.clone();
                c.reset_state();
                for (x, t) in xs.iter().zip(ts.iter()) {
                    let y = c.forward(x);
                    w = w.max((y[0] - t[0]).abs()).max((y[1] - t[1]).abs());
                }
            }
            w
        };
        let mut n: Srn<3, 6, 2> = Srn::new(&mut Rng::new(9), 0.5);
        let mut m = Momentum::new(0.9);
        let mut b: Bptt<Srn<3, 6, 2>, 3, 2, 8> = Bptt::new();
        const CAP: usize = 5000;
        let mut solved = None;
        for epoch in 0..CAP {
            for cue in [epoch % 2, (epoch + 1) % 2] {
                let (xs, ts) = seq(cue);
                n.reset_state();
                b.clear();
                for (x, t) in xs.iter().zip(ts.iter()) {
                    b.forward(&mut n, x, Some(t));
                }
                assert_eq!(b.apply(&mut n, &mut m, 0.3), Update::Applied);
            }
            if worst(&n) < 0.35 {
                solved = Some(epoch);
                break;
            }
        }
        assert!(
            solved.is_some(),
            "timed cue not learned in {CAP} epochs (worst error {})",
            worst(&n)
        );
    }
}
