//! [`ModuleNet`]: what a controller needs of a net beyond [`Net`] — construction from
//! the run's configuration, its weight matrices for a viewer, and its checkpoint words
//! with validation.

use crate::controllers::state::{Loader, Saver};
use crate::nets::{Dense, Mlp, Net, OutputActivation, Slp, SlpFeedback, Srn};
use crate::rng::Rng;

/// What [`ModuleNet::layers`] calls per weight matrix: `(layer, rows, cols,
/// row-major values)`.
pub type LayerVisitor<'a> = dyn FnMut(&'static str, usize, usize, &[f32]) + 'a;

/// A net usable as a Crill module, an ME/MERGe expert or gate, or Meeden's net.
pub trait ModuleNet<const I: usize, const O: usize>: Net<I, O> {
    /// Short description for reports, e.g. `"mlp"`.
    const NAME: &'static str;

    /// A fresh net: weights uniform in `[−w, w)` from `rng`, bias on or off.
    fn create(rng: &mut Rng, init_weight: f32, bias: bool) -> Self;

    /// Re-initialises in place to exactly what [`ModuleNet::create`] returns (the same
    /// draws), without a temporary of the net's size.
    fn recreate(&mut self, rng: &mut Rng, init_weight: f32, bias: bool);

    /// Every word zero, bias off: a placeholder that [`ModuleNet::recreate`] turns into
    /// a fresh net (a constant of zero bytes: written in place with one `memset`).
    const ZERO: Self;

    /// Visits the weight matrices: `(layer, rows, cols, row-major values)`.
    fn layers(&self, f: &mut LayerVisitor<'_>);

    /// Emits the net's checkpoint words ([`Net::for_each_word_ref`]).
    fn save_words(&self, s: &mut Saver<'_>) {
        self.for_each_word_ref(&mut |w| s.u32(w));
    }

    /// Takes the net's checkpoint words back, validating them: every float word
    /// (parameters and kept activations: all but the last 3 words) must be a finite
    /// float, the flags word must equal the net's own (bias and feedback source come
    /// from the run's configuration, not from the checkpoint); the two counters may be
    /// anything.
    fn load_words(&mut self, l: &mut Loader<'_>) {
        let floats = Self::STATE_WORDS.saturating_sub(3);
        let mut own_flags = 0u32;
        let mut k = 0usize;
        self.for_each_word_ref(&mut |w| {
            if k == floats {
                own_flags = w;
            }
            k += 1;
        });
        k = 0;
        self.for_each_word(&mut |w| {
            if k < floats {
                l.f32_bits(w);
            } else if k == floats {
                l.expect(own_flags);
            } else {
                l.u32(w);
            }
            k += 1;
        });
    }
}

fn dense_layers<const N: usize, const M: usize>(
    d: &Dense<N, M>,
    name: &'static str,
    bias_name: &'static str,
    bias: bool,
    f: &mut LayerVisitor<'_>,
) {
    f(name, M, N, d.w.as_flattened());
    if bias {
        f(bias_name, 1, M, &d.b);
    }
}

impl<const I: usize, const H: usize, const O: usize, A: OutputActivation> ModuleNet<I, O>
    for Mlp<I, H, O, A>
{
    const NAME: &'static str = "mlp";
    const ZERO: Self = Mlp::ZERO;

    fn create(rng: &mut Rng, init_weight: f32, bias: bool) -> Self {
        Mlp::new(rng, init_weight).with_bias(bias)
    }

    fn recreate(&mut self, rng: &mut Rng, init_weight: f32, bias: bool) {
        self.reinit(rng, init_weight);
        self.set_bias(bias);
    }

    fn layers(&self, f: &mut LayerVisitor<'_>) {
        let p = self.params();
        let bias = self.bias();
        dense_layers(&p.hidden, "input→hidden", "hidden bias", bias, f);
        dense_layers(&p.output, "hidden→output", "output bias", bias, f);
    }
}

impl<const I: usize, const H: usize, const O: usize, A: OutputActivation> ModuleNet<I, O>
    for Srn<I, H, O, A>
{
    const NAME: &'static str = "srn";
    const ZERO: Self = Srn::ZERO;

    fn create(rng: &mut Rng, init_weight: f32, bias: bool) -> Self {
        Srn::new(rng, init_weight).with_bias(bias)
    }

    fn recreate(&mut self, rng: &mut Rng, init_weight: f32, bias: bool) {
        self.reinit(rng, init_weight);
        self.set_bias(bias);
    }

    fn layers(&self, f: &mut LayerVisitor<'_>) {
        let p = self.params();
        let bias = self.bias();
        dense_layers(&p.hidden, "input→hidden", "hidden bias", bias, f);
        f("context→hidden", H, H, p.context.as_flattened());
        dense_layers(&p.output, "hidden→output", "output bias", bias, f);
    }
}

impl<const I: usize, const O: usize, A: OutputActivation> ModuleNet<I, O> for Slp<I, O, A> {
    const NAME: &'static str = "slp";
    const ZERO: Self = Slp::ZERO;

    fn create(rng: &mut Rng, init_weight: f32, bias: bool) -> Self {
        Slp::new(rng, init_weight).with_bias(bias)
    }

    fn recreate(&mut self, rng: &mut Rng, init_weight: f32, bias: bool) {
        self.reinit(rng, init_weight);
        self.set_bias(bias);
    }

    fn layers(&self, f: &mut LayerVisitor<'_>) {
        dense_layers(self.params(), "input→output", "output bias", self.bias(), f);
    }
}

/// Feedback from the module's own previous output activations
/// ([`crate::nets::FeedbackSource::Activations`], the nets' default): "one-to-one
/// connections from the motor output units" (thesis 6.2.2). Decided in
/// docs/CONTROLLERS.md.
impl<const I: usize, const O: usize, A: OutputActivation> ModuleNet<I, O> for SlpFeedback<I, O, A> {
    const NAME: &'static str = "slp-feedback";
    const ZERO: Self = SlpFeedback::ZERO;

    fn create(rng: &mut Rng, init_weight: f32, bias: bool) -> Self {
        SlpFeedback::new(rng, init_weight).with_bias(bias)
    }

    fn recreate(&mut self, rng: &mut Rng, init_weight: f32, bias: bool) {
        self.reinit(rng, init_weight);
        self.set_bias(bias);
    }

    fn layers(&self, f: &mut LayerVisitor<'_>) {
        let p = self.params();
        dense_layers(&p.input, "input→output", "output bias", self.bias(), f);
        f("feedback→output", O, O, p.feedback.as_flattened());
    }
}
