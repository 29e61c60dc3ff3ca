//! Fixed-size neural nets: const-generic, no heap, logistic units.
//!
//! One file per family: [`slp`] ([`Slp`]), [`slp_feedback`] ([`SlpFeedback`]),
//! [`mlp`] ([`Mlp`], [`GateMlp`]), [`srn`] ([`Srn`], [`GateSrn`]); the delayed-response
//! nets of thesis ch. 9: [`esrn`] ([`Esrn`]), [`narx`] ([`Narx`]), [`sdm`] ([`Sdm`]),
//! [`hybrid`] ([`Hybrid`]), [`jordan`] ([`Jordan`]).
//!
//! Every net implements [`Net<I, O>`](Net): `forward` keeps the activations learning
//! needs, `backward` applies one online backprop step in place from them, `gradient`
//! writes the same step's gradient into a caller-held [`Params`] of the same shape
//! (momentum, finite-difference checks, batch training live outside the net, so a net
//! is only its parameters + its run state; see the crate README for byte figures).
//!
//! # Conventions (stable API)
//! - **Error term.** `delta_out` is `δ_k = −∂E/∂net_k`, the error w.r.t. the *net input*
//!   of output unit `k` (the activation derivative already applied). For logistic
//!   outputs and `E = ½‖t − y‖²` that is CRBP's `e_k = (t_k − y_k) y_k (1 − y_k)`;
//!   [`OutputActivation::sq_error_delta`] computes it for either output activation.
//! - **Updates.** `backward(δ, lr)` does `w += lr · δ_k · input` for every weight
//!   (gradient descent on E with step `lr`); `gradient(δ, g)` writes `g = ∂E/∂w =
//!   −δ_k · input`, so `w − lr·g` is the same step.
//! - **Bias.** Every unit has a bias weight in the parameter struct, but it is used and
//!   trained only when the net's bias flag is on ([`Net::set_bias`]; default **off**,
//!   as in the thesis). With bias off, bias weights are ignored in `forward`, their
//!   gradient is written as 0 and `backward` leaves them alone, so turning bias on later
//!   starts from the initialised values.
//! - **Recurrence.** Recurrent nets advance their context at the *start* of `forward`
//!   (context ← previous hidden / outputs), so learning between two forwards uses the
//!   context the last forward actually saw: backprop one step in time with the context
//!   treated as an input. [`Net::reset_state`] zeroes context and kept activations.
//! - **Non-finite policy.** `forward` replaces every non-finite input element with 0.0
//!   (counted in [`Health::inputs_sanitised`]). An update is all-or-nothing: `backward`
//!   first checks that every updated parameter would be finite and, if any would not
//!   (NaN/∞ error terms or learning rate, overflow), changes nothing, returns
//!   [`Update::Skipped`] and counts it in [`Health::updates_skipped`]. Nothing panics.
//! - **Checkpoint words.** [`Net::for_each_word`] visits, in order: the parameters (in
//!   [`Params`] order: layer by layer, each unit's incoming weights in input order, then
//!   the layer's biases), the kept activations, one flags word, then the two health
//!   counters. Floats are visited as their `to_bits`. `STATE_WORDS · 4 == STATE_BYTES ==
//!   size_of::<Self>()` (asserted in tests).

/// The [`Net`] accessors every net shares, for a struct with fields `params`, `flags`
/// (bit [`FLAG_BIAS`]) and `health`: `params`, `params_mut`, `bias`, `set_bias`, `health`.
macro_rules! net_accessors {
    () => {
        fn params(&self) -> &Self::Params {
            &self.params
        }

        fn params_mut(&mut self) -> &mut Self::Params {
            &mut self.params
        }

        fn bias(&self) -> bool {
            self.flags & $crate::nets::FLAG_BIAS != 0
        }

        fn set_bias(&mut self, on: bool) {
            if on {
                self.flags |= $crate::nets::FLAG_BIAS;
            } else {
                self.flags &= !$crate::nets::FLAG_BIAS;
            }
        }

        fn health(&self) -> $crate::nets::Health {
            self.health
        }
    };
}

/// Generates [`Net::for_each_word`] and [`Net::for_each_word_ref`] from one list of the
/// state fields, in the documented word order: parameters, the listed `f32` arrays (flat
/// or nested), the listed `f32` scalars, the flags word, the [`Health`] counters. One list
/// for both visitors, so the write and the read order cannot drift apart.
macro_rules! state_words {
    (arrays: [$($a:ident),* $(,)?], scalars: [$($s:ident),* $(,)?] $(,)?) => {
        fn for_each_word(&mut self, f: &mut impl FnMut(&mut u32)) {
            $crate::nets::visit_params_words(&mut self.params, f);
            $($crate::nets::visit_f32_words($crate::nets::F32Words::words_mut(&mut self.$a), f);)*
            $($crate::nets::visit_f32_words(core::slice::from_mut(&mut self.$s), f);)*
            f(&mut self.flags);
            self.health.for_each_word(f);
        }

        fn for_each_word_ref(&self, f: &mut impl FnMut(u32)) {
            $crate::nets::read_params_words(&self.params, f);
            $($crate::nets::read_f32_words($crate::nets::F32Words::words(&self.$a), f);)*
            $(f(self.$s.to_bits());)*
            f(self.flags);
            self.health.for_each_word_ref(f);
        }
    };
}

pub mod esrn;
pub mod hybrid;
pub mod jordan;
pub mod mlp;
pub mod narx;
pub mod sdm;
pub mod slp;
pub mod slp_feedback;
pub mod srn;

pub use esrn::{Esrn, EsrnParams, GammaError, PredictorTarget};
pub use hybrid::{Hybrid, HybridParams, MasterRateError};
pub use jordan::{DecayError, Jordan, JordanParams};
pub use mlp::{GateMlp, Mlp, MlpParams};
pub use narx::{Narx, NarxParams};
pub use sdm::{AlphaError, Sdm, SdmParams};
pub use slp::{Slp, SlpParams};
pub use slp_feedback::{FeedbackSource, SlpFeedback, SlpFeedbackParams};
pub use srn::{GateSrn, Srn, SrnParams};

use crate::math;
use crate::rng::Rng;
use core::fmt::Debug;

/// The thesis' initial weight range: weights uniform in `[−0.1, 0.1]`.
pub const THESIS_INIT: f32 = 0.1;

/// Flags-word bit: bias weights are used and trained.
pub const FLAG_BIAS: u32 = 1;

// ---------------------------------------------------------------------------------
// Parameter sets
// ---------------------------------------------------------------------------------

/// A plain struct of `f32` parameters with a fixed visiting order.
///
/// Nets store their weights in a `Params` type; gradients and momentum velocities are
/// values of the same type held by the caller. Implemented for `f32`, arrays of
/// `Params`, and every net's parameter struct.
pub trait Params: Clone + Debug + PartialEq {
    /// Number of `f32` parameters.
    const LEN: usize;

    /// All zeros.
    fn zeroed() -> Self;

    /// All zeros as a constant: the same value as [`Params::zeroed`]. Writing a
    /// constant of zero bytes into place compiles to one `memset` on the destination,
    /// where building `zeroed()` piece by piece may go through stack temporaries
    /// (what the in-place construction of a controller relies on).
    const ZERO: Self;

    /// Visits every parameter, in the fixed order.
    fn for_each(&self, f: &mut impl FnMut(f32));

    /// Visits every parameter mutably, in the fixed order.
    fn for_each_mut(&mut self, f: &mut impl FnMut(&mut f32));

    /// Visits `(self_i, other_i)` pairs in the fixed order.
    fn zip_mut(&mut self, other: &Self, f: &mut impl FnMut(&mut f32, f32));

    /// Sets every parameter to `v`.
    fn fill(&mut self, v: f32) {
        self.for_each_mut(&mut |p| *p = v);
    }

    /// `true` if every parameter is finite.
    fn all_finite(&self) -> bool {
        let mut ok = true;
        self.for_each(&mut |p| ok &= p.is_finite());
        ok
    }

    /// Largest absolute value (0 for an empty set; NaN is ignored).
    fn max_abs(&self) -> f32 {
        let mut m = 0.0f32;
        self.for_each(&mut |p| m = m.max(p.abs()));
        m
    }

    /// Parameter `i` in visiting order (`None` past the end).
    fn get(&self, i: usize) -> Option<f32> {
        let mut k = 0usize;
        let mut out = None;
        self.for_each(&mut |p| {
            if k == i {
                out = Some(p);
            }
            k += 1;
        });
        out
    }

    /// Sets parameter `i` in visiting order; returns `false` past the end.
    fn set(&mut self, i: usize, v: f32) -> bool {
        let mut k = 0usize;
        let mut done = false;
        self.for_each_mut(&mut |p| {
            if k == i {
                *p = v;
                done = true;
            }
            k += 1;
        });
        done
    }

    /// Fills every parameter with a uniform draw from `[−w, w)`, in visiting order
    /// (`|w|` is used; a non-finite `w` gives zeros, see [`Rng::uniform_f32`]).
    fn init_uniform(&mut self, rng: &mut Rng, w: f32) {
        let w = w.abs();
        self.for_each_mut(&mut |p| *p = rng.uniform_f32(-w, w));
    }
}

impl Params for f32 {
    const LEN: usize = 1;
    const ZERO: Self = 0.0;
    fn zeroed() -> Self {
        0.0
    }
    fn for_each(&self, f: &mut impl FnMut(f32)) {
        f(*self)
    }
    fn for_each_mut(&mut self, f: &mut impl FnMut(&mut f32)) {
        f(self)
    }
    fn zip_mut(&mut self, other: &Self, f: &mut impl FnMut(&mut f32, f32)) {
        f(self, *other)
    }
}

impl<T: Params, const N: usize> Params for [T; N] {
    const LEN: usize = N * T::LEN;
    const ZERO: Self = [const { T::ZERO }; N];
    fn zeroed() -> Self {
        core::array::from_fn(|_| T::zeroed())
    }
    fn for_each(&self, f: &mut impl FnMut(f32)) {
        self.iter().for_each(|t| t.for_each(f));
    }
    fn for_each_mut(&mut self, f: &mut impl FnMut(&mut f32)) {
        self.iter_mut().for_each(|t| t.for_each_mut(f));
    }
    fn zip_mut(&mut self, other: &Self, f: &mut impl FnMut(&mut f32, f32)) {
        self.iter_mut()
            .zip(other.iter())
            .for_each(|(a, b)| a.zip_mut(b, f));
    }
}

/// Implements [`Params`] for a struct whose fields are all `Params`, visiting them in the
/// order listed. For nets' parameter structs (also usable by other net modules).
#[macro_export]
macro_rules! impl_params {
    ($ty:ident < $(const $c:ident),* > { $($field:ident : $fty:ty),* $(,)? }) => {
        impl<$(const $c: usize),*> $crate::nets::Params for $ty<$($c),*> {
            const LEN: usize = 0 $(+ <$fty as $crate::nets::Params>::LEN)*;
            const ZERO: Self = Self { $($field: <$fty as $crate::nets::Params>::ZERO),* };
            fn zeroed() -> Self {
                Self { $($field: <$fty as $crate::nets::Params>::zeroed()),* }
            }
            fn for_each(&self, f: &mut impl FnMut(f32)) {
                $($crate::nets::Params::for_each(&self.$field, f);)*
            }
            fn for_each_mut(&mut self, f: &mut impl FnMut(&mut f32)) {
                $($crate::nets::Params::for_each_mut(&mut self.$field, f);)*
            }
            fn zip_mut(&mut self, other: &Self, f: &mut impl FnMut(&mut f32, f32)) {
                $($crate::nets::Params::zip_mut(&mut self.$field, &other.$field, f);)*
            }
        }
    };
}

/// A fully connected layer of `M` units over `N` inputs: weights `w[m][n]` and one
/// bias weight per unit (used only when the owning net's bias flag is on).
#[derive(Clone, Debug, PartialEq)]
pub struct Dense<const N: usize, const M: usize> {
    /// `w[m][n]`: weight from input `n` to unit `m`.
    pub w: [[f32; N]; M],
    /// Bias weight of each unit.
    pub b: [f32; M],
}

impl_params!(Dense<const N, const M> { w: [[f32; N]; M], b: [f32; M] });

impl<const N: usize, const M: usize> Dense<N, M> {
    /// Net inputs `w·x (+ b)`.
    #[inline]
    pub fn net(&self, x: &[f32; N], bias: bool) -> [f32; M] {
        let mut out = [0.0f32; M];
        for ((o, row), b) in out.iter_mut().zip(self.w.iter()).zip(self.b.iter()) {
            *o = dot(row, x) + if bias { *b } else { 0.0 };
        }
        out
    }

    /// `true` if `w += lr·δ⊗x` (and `b += lr·δ` with bias) keeps every value finite.
    #[inline]
    pub fn update_ok(&self, delta: &[f32; M], x: &[f32; N], lr: f32, bias: bool) -> bool {
        let mut ok = weights_update_ok(&self.w, delta, x, lr);
        if bias {
            let mut bad = 0u32;
            for (b, d) in self.b.iter().zip(delta.iter()) {
                bad |= non_finite_bit(*b + lr * *d);
            }
            ok &= bad == 0;
        }
        ok
    }

    /// Applies `w += lr·δ⊗x` (and `b += lr·δ` with bias).
    #[inline]
    pub fn apply_update(&mut self, delta: &[f32; M], x: &[f32; N], lr: f32, bias: bool) {
        weights_apply_update(&mut self.w, delta, x, lr);
        if bias {
            for (b, d) in self.b.iter_mut().zip(delta.iter()) {
                *b += lr * *d;
            }
        }
    }

    /// Writes this layer's gradient `g.w = −δ⊗x`, `g.b = −δ` (0 without bias).
    #[inline]
    pub fn write_gradient(g: &mut Self, delta: &[f32; M], x: &[f32; N], bias: bool) {
        weights_write_gradient(&mut g.w, delta, x);
        for (gb, d) in g.b.iter_mut().zip(delta.iter()) {
            *gb = if bias { -*d } else { 0.0 };
        }
    }

    /// Back-propagated error at the inputs, before the activation derivative:
    /// `Σ_m δ_m w[m][n]` for each input `n`.
    #[inline]
    pub fn back(&self, delta: &[f32; M]) -> [f32; N] {
        weights_back(&self.w, delta)
    }
}

/// Dot product.
#[inline]
pub fn dot<const N: usize>(a: &[f32; N], b: &[f32; N]) -> f32 {
    a.iter().zip(b.iter()).map(|(x, y)| x * y).sum()
}

/// `true` if `w[m][n] + lr·δ_m·x_n` is finite for every weight.
#[inline]
pub fn weights_update_ok<const N: usize, const M: usize>(
    w: &[[f32; N]; M],
    delta: &[f32; M],
    x: &[f32; N],
    lr: f32,
) -> bool {
    // Every candidate is checked (no early exit), its verdict OR-ed into one word: the
    // loop then vectorises, and the answer is the same.
    let mut bad = 0u32;
    for (row, d) in w.iter().zip(delta.iter()) {
        let k = lr * *d;
        for (wi, xi) in row.iter().zip(x.iter()) {
            bad |= non_finite_bit(*wi + k * *xi);
        }
    }
    bad == 0
}

/// `0x8000_0000` if `v` is ±∞ or NaN (its exponent bits all ones), else 0: the
/// exponent field plus one carries into bit 31 exactly then.
#[inline]
fn non_finite_bit(v: f32) -> u32 {
    (v.to_bits() & 0x7F80_0000).wrapping_add(0x0080_0000) & 0x8000_0000
}

/// `w[m][n] += lr·δ_m·x_n`.
#[inline]
pub fn weights_apply_update<const N: usize, const M: usize>(
    w: &mut [[f32; N]; M],
    delta: &[f32; M],
    x: &[f32; N],
    lr: f32,
) {
    for (row, d) in w.iter_mut().zip(delta.iter()) {
        let k = lr * *d;
        for (wi, xi) in row.iter_mut().zip(x.iter()) {
            *wi += k * *xi;
        }
    }
}

/// `g[m][n] = −δ_m·x_n`.
#[inline]
pub fn weights_write_gradient<const N: usize, const M: usize>(
    g: &mut [[f32; N]; M],
    delta: &[f32; M],
    x: &[f32; N],
) {
    for (row, d) in g.iter_mut().zip(delta.iter()) {
        for (gi, xi) in row.iter_mut().zip(x.iter()) {
            *gi = -*d * *xi;
        }
    }
}

/// `Σ_m δ_m w[m][n]` for each `n`.
#[inline]
pub fn weights_back<const N: usize, const M: usize>(
    w: &[[f32; N]; M],
    delta: &[f32; M],
) -> [f32; N] {
    let mut out = [0.0f32; N];
    for (row, d) in w.iter().zip(delta.iter()) {
        for (o, wi) in out.iter_mut().zip(row.iter()) {
            *o += *d * *wi;
        }
    }
    out
}

/// Hidden-layer error terms: `δ_h = back_h · h (1 − h)`.
#[inline]
pub fn logistic_deltas<const N: usize>(back: &[f32; N], h: &[f32; N]) -> [f32; N] {
    let mut out = [0.0f32; N];
    for ((o, b), hi) in out.iter_mut().zip(back.iter()).zip(h.iter()) {
        *o = *b * math::logistic_deriv(*hi);
    }
    out
}

/// Logistic activation of every element.
#[inline]
pub fn logistic_all<const N: usize>(net: &[f32; N]) -> [f32; N] {
    let mut out = [0.0f32; N];
    for (o, n) in out.iter_mut().zip(net.iter()) {
        *o = math::logistic(*n);
    }
    out
}

/// Copies `x` replacing non-finite elements by 0.0; returns how many were replaced.
#[inline]
pub fn sanitise<const N: usize>(x: &[f32; N], out: &mut [f32; N]) -> u32 {
    let mut bad = 0u32;
    for (o, v) in out.iter_mut().zip(x.iter()) {
        if v.is_finite() {
            *o = *v;
        } else {
            *o = 0.0;
            bad = bad.saturating_add(1);
        }
    }
    bad
}

/// Visits the words of an `f32` array (as `to_bits`, written back with `from_bits`).
#[inline]
pub fn visit_f32_words(xs: &mut [f32], f: &mut impl FnMut(&mut u32)) {
    for x in xs.iter_mut() {
        let mut w = x.to_bits();
        f(&mut w);
        *x = f32::from_bits(w);
    }
}

/// An `f32` array of a net's state, flat or nested, seen as one slice (for
/// `state_words!`).
pub trait F32Words {
    /// The elements, in memory order.
    fn words(&self) -> &[f32];
    /// The elements, in memory order, writable.
    fn words_mut(&mut self) -> &mut [f32];
}

impl<const N: usize> F32Words for [f32; N] {
    fn words(&self) -> &[f32] {
        self
    }
    fn words_mut(&mut self) -> &mut [f32] {
        self
    }
}

impl<const N: usize, const M: usize> F32Words for [[f32; N]; M] {
    fn words(&self) -> &[f32] {
        self.as_flattened()
    }
    fn words_mut(&mut self) -> &mut [f32] {
        self.as_flattened_mut()
    }
}

/// Reads the words of an `f32` array (as `to_bits`).
#[inline]
pub fn read_f32_words(xs: &[f32], f: &mut impl FnMut(u32)) {
    xs.iter().for_each(|x| f(x.to_bits()));
}

/// Reads the words of a [`Params`] value (as `to_bits`).
#[inline]
pub fn read_params_words<P: Params>(p: &P, f: &mut impl FnMut(u32)) {
    p.for_each(&mut |x| f(x.to_bits()));
}

/// `true` if every element is finite.
#[inline]
pub fn all_finite(xs: &[f32]) -> bool {
    xs.iter().all(|x| x.is_finite())
}

/// Visits the words of a [`Params`] value (as `to_bits`, written back).
#[inline]
pub fn visit_params_words<P: Params>(p: &mut P, f: &mut impl FnMut(&mut u32)) {
    p.for_each_mut(&mut |x| {
        let mut w = x.to_bits();
        f(&mut w);
        *x = f32::from_bits(w);
    });
}

// ---------------------------------------------------------------------------------
// Output activations
// ---------------------------------------------------------------------------------

/// The output layer's activation: [`Logistic`] (default) or [`Softmax`] (gates).
pub trait OutputActivation: Clone + Copy + Debug + Default + PartialEq {
    /// Short name for reports.
    const NAME: &'static str;

    /// Turns net inputs into outputs in place.
    fn activate<const O: usize>(net: &mut [f32; O]);

    /// `δ = −∂E/∂net` for `E = ½‖t − y‖²` given outputs `y`: what
    /// [`Net::backward`]/[`Net::gradient`] take for supervised squared-error training.
    fn sq_error_delta<const O: usize>(y: &[f32; O], t: &[f32; O]) -> [f32; O];
}

/// Logistic output units `y = 1 / (1 + e^−net)`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Logistic;

impl OutputActivation for Logistic {
    const NAME: &'static str = "logistic";
    #[inline]
    fn activate<const O: usize>(net: &mut [f32; O]) {
        net.iter_mut().for_each(|v| *v = math::logistic(*v));
    }
    #[inline]
    fn sq_error_delta<const O: usize>(y: &[f32; O], t: &[f32; O]) -> [f32; O] {
        let mut d = [0.0f32; O];
        for ((d, y), t) in d.iter_mut().zip(y.iter()).zip(t.iter()) {
            *d = (t - y) * math::logistic_deriv(*y);
        }
        d
    }
}

/// Softmax output layer `y_k = e^{net_k} / Σ_j e^{net_j}` (thesis eq. 7.1): the gate.
///
/// Its `delta_out` for [`Net::backward`] is w.r.t. the logits; the MoE gate rule (e.g.
/// `h_q − g_q`) is computed by the caller and passed in directly.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Softmax;

impl OutputActivation for Softmax {
    const NAME: &'static str = "softmax";
    #[inline]
    fn activate<const O: usize>(net: &mut [f32; O]) {
        math::softmax(net);
    }
    #[inline]
    fn sq_error_delta<const O: usize>(y: &[f32; O], t: &[f32; O]) -> [f32; O] {
        // δ_k = y_k [(t_k − y_k) − Σ_j (t_j − y_j) y_j]
        let s: f32 = y.iter().zip(t.iter()).map(|(y, t)| (t - y) * y).sum();
        let mut d = [0.0f32; O];
        for ((d, y), t) in d.iter_mut().zip(y.iter()).zip(t.iter()) {
            *d = y * ((t - y) - s);
        }
        d
    }
}

// ---------------------------------------------------------------------------------
// The net API
// ---------------------------------------------------------------------------------

/// Result of [`Net::backward`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Update {
    /// The parameters were updated.
    Applied,
    /// Nothing changed: some parameter would have become non-finite (counted in
    /// [`Health::updates_skipped`]).
    Skipped,
}

/// Counters of the non-finite guard (part of a net's checkpointed state).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Health {
    /// Input elements that were non-finite and replaced by 0.0 (saturating).
    pub inputs_sanitised: u32,
    /// Updates refused because a parameter would have become non-finite (saturating).
    pub updates_skipped: u32,
}

impl Health {
    /// Number of `u32` words.
    pub const WORDS: usize = 2;

    /// Nothing counted (the `Default`, usable in constants).
    pub const ZERO: Health = Health {
        inputs_sanitised: 0,
        updates_skipped: 0,
    };

    /// Visits both counters.
    pub fn for_each_word(&mut self, f: &mut impl FnMut(&mut u32)) {
        f(&mut self.inputs_sanitised);
        f(&mut self.updates_skipped);
    }

    /// Reads both counters (same order as [`Health::for_each_word`]).
    pub fn for_each_word_ref(&self, f: &mut impl FnMut(u32)) {
        f(self.inputs_sanitised);
        f(self.updates_skipped);
    }
}

/// A fixed-size net with `I` inputs and `O` outputs. See the module docs for the
/// conventions (error term, bias, recurrence, non-finite policy, word order).
pub trait Net<const I: usize, const O: usize>: Clone + Debug {
    /// The parameter struct (also the type of gradients and momentum velocities).
    type Params: Params;
    /// The output activation.
    type Act: OutputActivation;

    /// Bytes of state: `size_of::<Self>()` — parameters + run state, nothing else.
    const STATE_BYTES: usize;
    /// Number of words [`Net::for_each_word`] visits (`STATE_BYTES / 4`).
    const STATE_WORDS: usize;

    /// Forward pass on `x` (non-finite elements read as 0.0), keeping the activations
    /// learning needs; returns the outputs (also kept, see [`Net::output`]).
    fn forward(&mut self, x: &[f32; I]) -> [f32; O];

    /// Outputs of the last forward pass (the CRBP search vector); zeros after reset.
    fn output(&self) -> &[f32; O];

    /// One online backprop step in place from the kept activations:
    /// `w += lr · δ · input` for every (bias-enabled) weight. All-or-nothing under the
    /// non-finite guard.
    fn backward(&mut self, delta_out: &[f32; O], lr: f32) -> Update;

    /// Writes `∂E/∂w` for the same step into `grad` (every element is written; bias
    /// entries are 0 with bias off). Does not change the net.
    fn gradient(&self, delta_out: &[f32; O], grad: &mut Self::Params);

    /// The parameters.
    fn params(&self) -> &Self::Params;

    /// The parameters, mutably (host-side training, tests; keep them finite).
    fn params_mut(&mut self) -> &mut Self::Params;

    /// Whether bias weights are used and trained.
    fn bias(&self) -> bool;

    /// Turns bias weights on or off (see the module docs).
    fn set_bias(&mut self, on: bool);

    /// The non-finite guard's counters.
    fn health(&self) -> Health;

    /// Zeroes recurrent context and every kept activation (parameters, flags and
    /// counters untouched).
    fn reset_state(&mut self);

    /// Visits every word of state (parameters, kept activations, flags, counters) in the
    /// documented order; writing through the reference restores a checkpoint.
    fn for_each_word(&mut self, f: &mut impl FnMut(&mut u32));

    /// Read-only version of [`Net::for_each_word`] (same words, same order).
    fn for_each_word_ref(&self, f: &mut impl FnMut(u32));

    /// `true` if every parameter and kept activation is finite: check this after
    /// restoring words from outside (a corrupted checkpoint) before running.
    fn state_is_finite(&self) -> bool;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn non_finite_bit_is_not_is_finite() {
        let specials = [
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::NAN,
            -f32::NAN,
            f32::MAX,
            f32::MIN,
            f32::MIN_POSITIVE,
            0.0,
            -0.0,
        ];
        let all = (0..=u32::MAX)
            .step_by(65_521)
            .map(f32::from_bits)
            .chain(specials);
        for v in all {
            assert_eq!(non_finite_bit(v) != 0, !v.is_finite(), "{v:e}");
        }
        // every exponent, with mantissas 0, 1 and all ones
        for e in 0..=255u32 {
            for m in [0u32, 1, 0x7F_FFFF] {
                let v = f32::from_bits(e << 23 | m);
                assert_eq!(non_finite_bit(v) != 0, !v.is_finite(), "{v:e}");
            }
        }
    }

    #[test]
    fn zero_is_zeroed() {
        assert_eq!(<[[f32; 3]; 2] as Params>::ZERO, <[[f32; 3]; 2]>::zeroed());
        assert_eq!(<MlpParams<12, 4, 3> as Params>::ZERO, MlpParams::zeroed());
        assert_eq!(
            <EsrnParams<12, 16, 2, 12> as Params>::ZERO,
            EsrnParams::zeroed()
        );
        assert_eq!(
            <HybridParams<8, 4, 2> as Params>::ZERO,
            HybridParams::zeroed()
        );
    }

    #[test]
    fn reinit_is_new() {
        let mut n: Srn<12, 4, 3> = Srn::new(&mut Rng::new(1), 0.5).with_bias(true);
        n.forward(&[0.5; 12]);
        n.reinit(&mut Rng::new(2), 0.1);
        assert_eq!(n, Srn::new(&mut Rng::new(2), 0.1));
        let mut e: Esrn<8, 16, 2, 8> = Esrn::ZERO;
        e.reinit(&mut Rng::new(3), 0.1);
        assert_eq!(e, Esrn::new(&mut Rng::new(3), 0.1));
    }
}
