//! The delayed-response controllers of thesis ch. 9: a trained recurrent net driving
//! the relative robot (2 motor bits) with **frozen weights**.
//!
//! The nets are trained on the host by supervised backprop on demonstrations (using
//! these very types, `host-sim`'s `delayed::train`); the trained weights are then put
//! into a controller either in-process ([`Delayed::with_study1`],
//! [`Delayed::with_study2`]) or over the link, by writing the controller's checkpoint
//! words (`StateChunk`s) — the same path as any checkpoint restore. The controller
//! never learns on the board: `ControllerConfig::learning` is ignored (there is no
//! teacher signal on the board), as are the learning rates.
//!
//! # Layouts
//! One controller kind serves both studies, the net's input size is chosen by the
//! layout:
//!
//! | layout | sensors ([`SensorShape`]) | net inputs |
//! |---|---|---|
//! | [`Layout::Study1`] | 6 range, 2 light, no extra ([`STUDY1_SHAPE`]) | 8 |
//! | [`Layout::Study2`] (default) | 10 range, 2 light, 1 extra = the go-signal ([`STUDY2_SHAPE`]) | 12 |
//!
//! The net input is the firmware's standard order, [`Inputs::net_inputs`]: light
//! sensors, then range finders (the go-signal channel is not an input: the
//! photoreceptors see the flash). A fresh controller (from `Hello`) has the study-2
//! layout and random weights (`±init_weight` from the seed); the layout is word 1 of
//! the checkpoint, so restoring a trained study-1 controller's words switches the
//! layout too (chunk 0, which holds word 1, must then arrive first — the host's driver
//! sends chunks in order).
//!
//! # One tick
//! Forward the net on the frame's inputs; motor bit `k` = `y_k > 0.5` (deterministic:
//! a supervised net's outputs are read, not sampled); reply with the outputs as the
//! telemetry's search vector. Recurrent state carries from tick to tick; `Reset`
//! re-initialises the controller.
//!
//! # Checkpoint words
//! `fingerprint` (kind + configuration, must match), `layout` (0 / 1), `ticks`, last
//! motor bits (< 4), then the net's words ([`crate::nets::Net::for_each_word`] order),
//! then zero padding up to the larger layout's size (padding must be 0). Net words are
//! validated: floats must be finite; configuration words (the net's flags, the ESRN's
//! `γ`) must equal the controller's own, which come from the run's configuration; the
//! two health counters may be anything.

use protocol::{ControllerConfig, ControllerKind, Telemetry};

use crate::controllers::state::{self, Loader, Persist, Saver, StateError};
use crate::controllers::{
    ConfigError, Controller, InPlace, Inputs, LayerVisitor, Learning, SensorShape, Step,
    WeightBlock, fingerprint, hvec,
};
use crate::math::{count_u8, count_u32};
use crate::nets::{Dense, Esrn, FeedbackSource, Hybrid, Narx, Net, Params, Sdm};
use crate::rng::Rng;

/// Sensors of study 1: 6 range finders, 2 light sensors, no go-signal channel.
pub const STUDY1_SHAPE: SensorShape = SensorShape {
    bump: 0,
    range: 6,
    light: 2,
    extra: 0,
};

/// Sensors of study 2: 10 range finders, 2 light sensors, the go-signal channel.
pub const STUDY2_SHAPE: SensorShape = SensorShape {
    bump: 0,
    range: 10,
    light: 2,
    extra: 1,
};

/// Net inputs of study 1 (2 light + 6 range).
pub const STUDY1_INPUTS: usize = 8;
/// Net inputs of study 2 (2 light + 10 range).
pub const STUDY2_INPUTS: usize = 12;
/// Motor outputs (the relative robot's 2 bits).
pub const MOTOR: usize = 2;
/// Hidden units of every delayed net that has them (thesis tables 7–10).
pub const HIDDEN: usize = 4;

/// Which study's robot the controller drives.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Layout {
    /// 8 inputs ([`STUDY1_SHAPE`]).
    Study1,
    /// 12 inputs ([`STUDY2_SHAPE`]); the default.
    #[default]
    Study2,
}

impl Layout {
    /// Its checkpoint word.
    pub const fn word(self) -> u32 {
        match self {
            Layout::Study1 => 0,
            Layout::Study2 => 1,
        }
    }

    /// The sensors it expects.
    pub const fn shape(self) -> SensorShape {
        match self {
            Layout::Study1 => STUDY1_SHAPE,
            Layout::Study2 => STUDY2_SHAPE,
        }
    }
}

/// The configuration a delayed net takes from `ControllerConfig`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NetConfig {
    /// Initial weight range of a fresh net.
    pub init_weight: f32,
    /// Bias units.
    pub bias: bool,
    /// Context gain γ (enhanced SRN), validated in `[0, 1]`.
    pub gamma: f32,
}

impl NetConfig {
    /// Validates the fields of `cfg` a delayed controller uses.
    ///
    /// # Errors
    /// The first unusable value.
    pub fn from_config(cfg: &ControllerConfig) -> Result<NetConfig, ConfigError> {
        let l = Learning::from_config(cfg)?;
        if !(0.0..=1.0).contains(&cfg.gamma) {
            return Err(ConfigError::Gamma(cfg.gamma));
        }
        Ok(NetConfig {
            init_weight: l.init_weight,
            bias: l.bias,
            gamma: cfg.gamma,
        })
    }
}

/// What a delayed controller needs of its net, beyond [`Net`].
pub trait DelayedNet<const I: usize>: Net<I, MOTOR> + PartialEq {
    /// Short name (`"esrn"`).
    const NAME: &'static str;

    /// Every word zero (the net's defaults too): a placeholder that
    /// [`DelayedNet::recreate`] turns into a fresh net (a constant of zero bytes:
    /// written in place with one `memset`).
    const ZERO: Self;

    /// A net with all parameters and state zero, not configured (bias off, the net's
    /// defaults): what [`DelayedNet::blank`] configures.
    fn placeholder() -> Self;

    /// A net with all parameters zero, configured by `cfg`.
    fn blank(cfg: &NetConfig) -> Self {
        let mut n = Self::placeholder();
        n.configure(cfg);
        n
    }

    /// A fresh net: parameters uniform in `±cfg.init_weight` from `rng`, configured.
    fn create(rng: &mut Rng, cfg: &NetConfig) -> Self {
        let mut n = Self::blank(cfg);
        n.params_mut().init_uniform(rng, cfg.init_weight);
        n
    }

    /// Re-initialises in place to exactly what [`DelayedNet::create`] returns (the same
    /// draws), without a temporary of the net's size. (`create` is `blank` — zero
    /// parameters, configured — with the parameters drawn; the nets' `reinit` draws
    /// them and resets every other field as `from_params` does, then `configure`,
    /// which touches no parameter.)
    fn recreate(&mut self, rng: &mut Rng, cfg: &NetConfig);

    /// Applies the run's configuration (bias; the ESRN's γ, already validated).
    fn configure(&mut self, cfg: &NetConfig);

    /// Whether checkpoint word `k` of the net is configuration (must equal the
    /// controller's own on restore). Default: the flags word (third from last).
    fn is_config_word(k: usize) -> bool {
        k + 3 == Self::STATE_WORDS
    }

    /// Visits the weight matrices: `(layer, rows, cols, row-major values)`.
    fn layers(&self, f: &mut LayerVisitor<'_>);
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

/// The enhanced SRN of each study: 8 + 4 ctx → 4 → 2 + 8 predictors (table 7) and
/// 12 + 4 ctx → 4 → 2 + 12 predictors (study 2). Any hidden size `H` trains the same
/// way: the thesis' controller uses [`HIDDEN`], [`Esrn16Kind`] [`WIDE_HIDDEN`], and
/// `host-sim/examples/delayed_capacity.rs` tries others.
impl<const I: usize, const H: usize, const P: usize> DelayedNet<I> for Esrn<I, H, MOTOR, P> {
    const NAME: &'static str = "esrn";
    const ZERO: Self = Esrn::ZERO;

    fn placeholder() -> Self {
        Esrn::from_params(Params::ZERO)
    }

    fn recreate(&mut self, rng: &mut Rng, cfg: &NetConfig) {
        self.reinit(rng, cfg.init_weight);
        self.configure(cfg);
    }

    fn configure(&mut self, cfg: &NetConfig) {
        self.set_bias(cfg.bias);
        // γ was validated by NetConfig::from_config; a refused value leaves the net's.
        let _ = self.set_gamma(cfg.gamma);
    }

    /// `γ` (fourth from last) and the flags word (third from last).
    fn is_config_word(k: usize) -> bool {
        k + 4 == Self::STATE_WORDS || k + 3 == Self::STATE_WORDS
    }

    fn layers(&self, f: &mut LayerVisitor<'_>) {
        let p = self.params();
        let bias = self.bias();
        dense_layers(&p.hidden, "input→hidden", "hidden bias", bias, f);
        f("context→hidden", H, H, p.context.as_flattened());
        dense_layers(&p.output, "hidden→motor", "motor bias", bias, f);
        dense_layers(&p.predictor, "hidden→predictor", "predictor bias", bias, f);
    }
}

/// The NARX net of each study: inputs + 3 × 2 plan units (the motor outputs at t−1,
/// t−2, t−3) → 4 → 2 (table 10). The delay lines hold the net's own output
/// *activations* ([`FeedbackSource::Activations`]) in training and in running alike
/// (decided: with teacher forcing — the demonstrated bits — the plan would hold
/// "straight" all the way past the stimulus in both worlds and so could carry no
/// memory of it; the thesis found NARX "surprisingly reasonable", which needs some).
impl<const I: usize> DelayedNet<I> for Narx<I, NARX_DELAYS, HIDDEN, MOTOR> {
    const NAME: &'static str = "narx";
    const ZERO: Self = Narx::ZERO;

    fn placeholder() -> Self {
        Narx::from_params(Params::ZERO)
    }

    fn recreate(&mut self, rng: &mut Rng, cfg: &NetConfig) {
        self.reinit(rng, cfg.init_weight);
        self.configure(cfg);
    }

    fn configure(&mut self, cfg: &NetConfig) {
        self.set_bias(cfg.bias);
        self.set_feedback_source(FeedbackSource::Activations);
    }

    fn layers(&self, f: &mut LayerVisitor<'_>) {
        let p = self.params();
        let bias = self.bias();
        dense_layers(&p.hidden, "input→hidden", "hidden bias", bias, f);
        const NAMES: [&str; 3] = ["plan t−1→hidden", "plan t−2→hidden", "plan t−3→hidden"];
        for (k, w) in p.plan.iter().enumerate() {
            f(
                NAMES.get(k).copied().unwrap_or("plan→hidden"),
                HIDDEN,
                MOTOR,
                w.as_flattened(),
            );
        }
        dense_layers(&p.output, "hidden→motor", "motor bias", bias, f);
    }
}

/// The simple dynamic memory of each study: input state → inputs → 2 (table 9), with
/// the thesis' decay `α = 0`.
impl<const I: usize> DelayedNet<I> for Sdm<I, MOTOR> {
    const NAME: &'static str = "sdm";
    const ZERO: Self = Sdm::ZERO;

    fn placeholder() -> Self {
        Sdm::from_params(Params::ZERO)
    }

    fn recreate(&mut self, rng: &mut Rng, cfg: &NetConfig) {
        self.reinit(rng, cfg.init_weight);
        self.configure(cfg);
    }

    fn configure(&mut self, cfg: &NetConfig) {
        self.set_bias(cfg.bias);
        // α = 0 (thesis 9.3.5) is always in range.
        let _ = self.set_alpha(SDM_ALPHA);
    }

    /// `α` (fourth from last) and the flags word (third from last).
    fn is_config_word(k: usize) -> bool {
        k + 4 == Self::STATE_WORDS || k + 3 == Self::STATE_WORDS
    }

    fn layers(&self, f: &mut LayerVisitor<'_>) {
        let p = self.params();
        let bias = self.bias();
        dense_layers(&p.state, "input state→input", "input bias", bias, f);
        dense_layers(&p.output, "input→motor", "motor bias", bias, f);
    }
}

/// The hybrid second-order input-state net of each study (9.2.2, table 8): input state
/// → inputs → slave MLP inputs → 4 → 2 whose input→hidden weights are generated by a
/// linear master SLP from the slave's previous hidden layer; `α = 0`, the net's
/// default master rate.
impl<const I: usize> DelayedNet<I> for Hybrid<I, HIDDEN, MOTOR> {
    const NAME: &'static str = "hybrid";
    const ZERO: Self = Hybrid::ZERO;

    fn placeholder() -> Self {
        Hybrid::from_params(Params::ZERO)
    }

    fn recreate(&mut self, rng: &mut Rng, cfg: &NetConfig) {
        self.reinit(rng, cfg.init_weight);
        self.configure(cfg);
    }

    fn configure(&mut self, cfg: &NetConfig) {
        self.set_bias(cfg.bias);
        // Both constants are in range.
        let _ = self.set_alpha(SDM_ALPHA);
        let _ = self.set_master_rate(Self::DEFAULT_MASTER_RATE);
    }

    /// `α`, the master rate and the flags word (fifth, fourth and third from last).
    fn is_config_word(k: usize) -> bool {
        (3..=5).any(|b| k + b == Self::STATE_WORDS)
    }

    fn layers(&self, f: &mut LayerVisitor<'_>) {
        let p = self.params();
        let bias = self.bias();
        dense_layers(&p.state, "input state→input", "input bias", bias, f);
        const NAMES: [&str; HIDDEN] = [
            "master→slave hidden 1",
            "master→slave hidden 2",
            "master→slave hidden 3",
            "master→slave hidden 4",
        ];
        for (j, m) in p.master.iter().enumerate() {
            f(
                NAMES.get(j).copied().unwrap_or("master"),
                I,
                HIDDEN,
                m.w.as_flattened(),
            );
        }
        if bias {
            f("slave hidden bias", 1, HIDDEN, &p.hidden_bias);
        }
        dense_layers(&p.output, "hidden→motor", "motor bias", bias, f);
    }
}

/// NARX output delay lines (thesis table 10: t−1, t−2, t−3).
pub const NARX_DELAYS: usize = 3;
/// The simple dynamic memory's decay rate α (thesis 9.3.5: 0 in training and testing).
pub const SDM_ALPHA: f32 = 0.0;

/// The nets one delayed controller kind uses in each layout.
pub trait DelayedKind {
    /// The controller kind.
    const KIND: ControllerKind;
    /// The study-1 net (8 inputs).
    type Study1: DelayedNet<STUDY1_INPUTS>;
    /// The study-2 net (12 inputs).
    type Study2: DelayedNet<STUDY2_INPUTS>;
}

/// [`DelayedKind`] of the enhanced SRN (thesis 9.2.1, table 7).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EsrnKind;

impl DelayedKind for EsrnKind {
    const KIND: ControllerKind = ControllerKind::DelayedEsrn;
    type Study1 = Esrn<STUDY1_INPUTS, HIDDEN, MOTOR, STUDY1_INPUTS>;
    type Study2 = Esrn<STUDY2_INPUTS, HIDDEN, MOTOR, STUDY2_INPUTS>;
}

/// Hidden units of the wide enhanced SRN ([`Esrn16Kind`]).
pub const WIDE_HIDDEN: usize = 16;

/// [`DelayedKind`] of the enhanced SRN with [`WIDE_HIDDEN`] hidden (and context) units
/// instead of the thesis' [`HIDDEN`]: 8 + 16 ctx → 16 → 2 + 8 predictors (study 1),
/// 12 + 16 ctx → 16 → 2 + 12 (study 2). Not the thesis' net: an extension for the
/// lateral-start question (docs/DELAYED.md, "Diagnosis" item 11).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Esrn16Kind;

impl DelayedKind for Esrn16Kind {
    const KIND: ControllerKind = ControllerKind::DelayedEsrn16;
    type Study1 = Esrn<STUDY1_INPUTS, WIDE_HIDDEN, MOTOR, STUDY1_INPUTS>;
    type Study2 = Esrn<STUDY2_INPUTS, WIDE_HIDDEN, MOTOR, STUDY2_INPUTS>;
}

/// [`DelayedKind`] of the NARX net (table 10).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct NarxKind;

impl DelayedKind for NarxKind {
    const KIND: ControllerKind = ControllerKind::DelayedNarx;
    type Study1 = Narx<STUDY1_INPUTS, NARX_DELAYS, HIDDEN, MOTOR>;
    type Study2 = Narx<STUDY2_INPUTS, NARX_DELAYS, HIDDEN, MOTOR>;
}

/// [`DelayedKind`] of the hybrid second-order input-state net (table 8).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct HybridKind;

impl DelayedKind for HybridKind {
    const KIND: ControllerKind = ControllerKind::DelayedHybrid;
    type Study1 = Hybrid<STUDY1_INPUTS, HIDDEN, MOTOR>;
    type Study2 = Hybrid<STUDY2_INPUTS, HIDDEN, MOTOR>;
}

/// [`DelayedKind`] of the simple dynamic memory (table 9).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SdmKind;

impl DelayedKind for SdmKind {
    const KIND: ControllerKind = ControllerKind::DelayedSdm;
    type Study1 = Sdm<STUDY1_INPUTS, MOTOR>;
    type Study2 = Sdm<STUDY2_INPUTS, MOTOR>;
}

/// The study-1 enhanced SRN: 8 + 4 ctx → 4 → 2 motor + 8 predictors.
pub type EsrnStudy1 = <EsrnKind as DelayedKind>::Study1;
/// The study-2 enhanced SRN: 12 + 4 ctx → 4 → 2 motor + 12 predictors.
pub type EsrnStudy2 = <EsrnKind as DelayedKind>::Study2;

/// The net of the active layout. Study 2 (the default) first: its tag is then 0, and
/// a zero controller ([`InPlace::ZERO`]) has that layout.
#[derive(Debug, Clone, PartialEq)]
enum Body<A, B> {
    Study2(B),
    Study1(A),
}

/// A frozen-weight delayed-response controller over the nets of kind `K` (module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct Delayed<K: DelayedKind> {
    body: Body<K::Study1, K::Study2>,
    cfg: NetConfig,
    fingerprint: u32,
    ticks: u32,
    motor: u8,
}

/// The enhanced-SRN controller (`delayed-esrn`).
pub type DelayedEsrn = Delayed<EsrnKind>;
/// The wide enhanced-SRN controller (`delayed-esrn-16`, [`Esrn16Kind`]).
pub type DelayedEsrn16 = Delayed<Esrn16Kind>;
/// The NARX controller (`delayed-narx`).
pub type DelayedNarx = Delayed<NarxKind>;
/// The simple-dynamic-memory controller (`delayed-sdm`).
pub type DelayedSdm = Delayed<SdmKind>;
/// The hybrid second-order controller (`delayed-hybrid`).
pub type DelayedHybrid = Delayed<HybridKind>;

// Every delayed controller of the thesis fits the board's state budget; the wide
// enhanced SRN (an extension) its own.
const _: () = {
    use crate::controllers::{BUDGET_BYTES, WIDE_BUDGET_BYTES};
    assert!(DelayedEsrn::STATE_BYTES <= BUDGET_BYTES);
    assert!(DelayedNarx::STATE_BYTES <= BUDGET_BYTES);
    assert!(DelayedSdm::STATE_BYTES <= BUDGET_BYTES);
    assert!(DelayedHybrid::STATE_BYTES <= BUDGET_BYTES);
    assert!(DelayedEsrn16::STATE_BYTES <= WIDE_BUDGET_BYTES);
};

const fn max(a: usize, b: usize) -> usize {
    if a > b { a } else { b }
}

/// Words before the net: fingerprint, layout, ticks, motor.
const HEAD_WORDS: u32 = 4;

/// Emits a net's words.
fn save_net<const I: usize, N: DelayedNet<I>>(n: &N, s: &mut Saver<'_>) {
    n.for_each_word_ref(&mut |w| s.u32(w));
}

/// Takes a net's words back (module docs: validation).
fn load_net<const I: usize, N: DelayedNet<I>>(n: &mut N, l: &mut Loader<'_>) {
    let words = N::STATE_WORDS;
    // The net's own configuration words, in order (at most a handful).
    let mut own = [0u32; 8];
    let mut k = 0usize;
    let mut j = 0usize;
    n.for_each_word_ref(&mut |w| {
        if N::is_config_word(k)
            && let Some(slot) = own.get_mut(j)
        {
            *slot = w;
            j += 1;
        }
        k += 1;
    });
    k = 0;
    j = 0;
    n.for_each_word(&mut |w| {
        if N::is_config_word(k) {
            l.expect(own.get(j).copied().unwrap_or(0));
            j += 1;
        } else if k + 2 >= words {
            l.u32(w);
        } else {
            l.f32_bits(w);
        }
        k += 1;
    });
}

impl<K: DelayedKind> Delayed<K> {
    /// Checkpoint words of the net part (the larger layout's).
    const NET_WORDS: usize = max(
        <K::Study1 as Net<STUDY1_INPUTS, MOTOR>>::STATE_WORDS,
        <K::Study2 as Net<STUDY2_INPUTS, MOTOR>>::STATE_WORDS,
    );
    /// `size_of::<Self>()`.
    pub const STATE_BYTES: usize = core::mem::size_of::<Self>();
    /// Checkpoint words.
    pub const STATE_WORDS: u32 = <Self as Persist>::WORDS;

    /// A fresh controller: study-2 layout, weights uniform in `±init_weight` from
    /// `seed`.
    ///
    /// # Errors
    /// [`ConfigError`] naming the first unusable configuration value.
    pub fn new(cfg: &ControllerConfig, seed: u64) -> Result<Self, ConfigError> {
        let nc = NetConfig::from_config(cfg)?;
        let mut rng = Rng::new(seed);
        Ok(Delayed {
            body: Body::Study2(K::Study2::create(&mut rng, &nc)),
            cfg: nc,
            fingerprint: fingerprint(K::KIND, cfg),
            ticks: 0,
            motor: 0,
        })
    }

    fn with_body(
        cfg: &ControllerConfig,
        body: Body<K::Study1, K::Study2>,
    ) -> Result<Self, ConfigError> {
        let nc = NetConfig::from_config(cfg)?;
        let mut c = Delayed {
            body,
            cfg: nc,
            fingerprint: fingerprint(K::KIND, cfg),
            ticks: 0,
            motor: 0,
        };
        match &mut c.body {
            Body::Study1(n) => {
                <K::Study1 as DelayedNet<STUDY1_INPUTS>>::configure(n, &nc);
                <K::Study1 as Net<STUDY1_INPUTS, MOTOR>>::reset_state(n);
            }
            Body::Study2(n) => {
                <K::Study2 as DelayedNet<STUDY2_INPUTS>>::configure(n, &nc);
                <K::Study2 as Net<STUDY2_INPUTS, MOTOR>>::reset_state(n);
            }
        }
        Ok(c)
    }

    /// A controller running a trained study-1 net (the configuration's γ and bias are
    /// applied to it; its recurrent state is reset).
    ///
    /// # Errors
    /// [`ConfigError`] naming the first unusable configuration value.
    pub fn with_study1(cfg: &ControllerConfig, net: K::Study1) -> Result<Self, ConfigError> {
        Self::with_body(cfg, Body::Study1(net))
    }

    /// A controller running a trained study-2 net (see [`Delayed::with_study1`]).
    ///
    /// # Errors
    /// [`ConfigError`] naming the first unusable configuration value.
    pub fn with_study2(cfg: &ControllerConfig, net: K::Study2) -> Result<Self, ConfigError> {
        Self::with_body(cfg, Body::Study2(net))
    }

    /// The active layout.
    pub fn layout(&self) -> Layout {
        match self.body {
            Body::Study1(_) => Layout::Study1,
            Body::Study2(_) => Layout::Study2,
        }
    }

    /// Switches to `layout` with a blank net (all weights zero) if it is not active.
    pub fn set_layout(&mut self, layout: Layout) {
        if layout != self.layout() {
            self.switch_layout(layout);
        }
    }

    /// The rare half of [`Delayed::set_layout`] (a restore of the other study's
    /// checkpoint), out of line. `blank(cfg)` in place: the zero placeholder (a
    /// `memset` on `self.body`, no net on the stack), then configured.
    #[inline(never)]
    fn switch_layout(&mut self, layout: Layout) {
        let cfg = self.cfg;
        match layout {
            Layout::Study1 => {
                self.body = Body::Study1(K::Study1::placeholder());
                if let Body::Study1(n) = &mut self.body {
                    n.configure(&cfg);
                }
            }
            Layout::Study2 => {
                self.body = Body::Study2(K::Study2::placeholder());
                if let Body::Study2(n) = &mut self.body {
                    n.configure(&cfg);
                }
            }
        }
    }

    /// The study-1 net, if that layout is active.
    pub fn study1_net(&self) -> Option<&K::Study1> {
        match &self.body {
            Body::Study1(n) => Some(n),
            Body::Study2(_) => None,
        }
    }

    /// The study-2 net, if that layout is active.
    pub fn study2_net(&self) -> Option<&K::Study2> {
        match &self.body {
            Body::Study2(n) => Some(n),
            Body::Study1(_) => None,
        }
    }

    /// The motor outputs of the last tick (zeros before the first).
    pub fn outputs_now(&self) -> [f32; MOTOR] {
        match &self.body {
            Body::Study1(n) => *n.output(),
            Body::Study2(n) => *n.output(),
        }
    }
}

/// Motor bits of outputs `y`: bit `k` = `y_k > 0.5`.
#[inline]
pub fn motor_bits(y: &[f32; MOTOR]) -> u8 {
    u8::from(y[0] > 0.5) | (u8::from(y[1] > 0.5) << 1)
}

impl<K: DelayedKind> Persist for Delayed<K> {
    const WORDS: u32 = HEAD_WORDS + count_u32(Self::NET_WORDS);

    fn save(&self, s: &mut Saver<'_>) {
        s.u32(self.fingerprint);
        s.u32(self.layout().word());
        s.u32(self.ticks);
        s.u32(u32::from(self.motor));
        let used = match &self.body {
            Body::Study1(n) => {
                save_net(n, s);
                <K::Study1 as Net<STUDY1_INPUTS, MOTOR>>::STATE_WORDS
            }
            Body::Study2(n) => {
                save_net(n, s);
                <K::Study2 as Net<STUDY2_INPUTS, MOTOR>>::STATE_WORDS
            }
        };
        for _ in used..Self::NET_WORDS {
            s.u32(0);
        }
    }

    fn load(&mut self, l: &mut Loader<'_>) {
        l.expect(self.fingerprint);
        let mut layout = self.layout().word();
        l.u32_at_most(&mut layout, 1);
        self.set_layout(if layout == 0 {
            Layout::Study1
        } else {
            Layout::Study2
        });
        l.u32(&mut self.ticks);
        let mut motor = self.motor;
        l.u8_below(&mut motor, 1 << MOTOR);
        self.motor = motor;
        let used = match &mut self.body {
            Body::Study1(n) => {
                load_net(n, l);
                <K::Study1 as Net<STUDY1_INPUTS, MOTOR>>::STATE_WORDS
            }
            Body::Study2(n) => {
                load_net(n, l);
                <K::Study2 as Net<STUDY2_INPUTS, MOTOR>>::STATE_WORDS
            }
        };
        for _ in used..Self::NET_WORDS {
            l.expect(0);
        }
    }
}

impl<K: DelayedKind> InPlace for Delayed<K> {
    const ZERO: Self = Delayed {
        body: Body::Study2(<K::Study2 as DelayedNet<STUDY2_INPUTS>>::ZERO),
        cfg: NetConfig {
            init_weight: 0.0,
            bias: false,
            gamma: 0.0,
        },
        fingerprint: 0,
        ticks: 0,
        motor: 0,
    };

    fn validate(cfg: &ControllerConfig) -> Result<(), ConfigError> {
        NetConfig::from_config(cfg).map(|_| ())
    }
}

impl<K: DelayedKind> Controller for Delayed<K> {
    fn kind(&self) -> ControllerKind {
        K::KIND
    }

    fn sensor_shape(&self) -> SensorShape {
        self.layout().shape()
    }

    fn outputs(&self) -> u8 {
        const { count_u8(MOTOR) }
    }

    /// In place: the same state as [`Delayed::new`] (same checks first, same draws), with
    /// no temporary of the controller's size (after a restore switched the layout to
    /// study 1, the study-2 net is first put back as [`Delayed::set_layout`] does).
    fn init(&mut self, cfg: &ControllerConfig, seed: u64) -> Result<(), ConfigError> {
        let nc = NetConfig::from_config(cfg)?;
        let mut rng = Rng::new(seed);
        self.set_layout(Layout::Study2);
        if let Body::Study2(n) = &mut self.body {
            n.recreate(&mut rng, &nc);
        }
        self.cfg = nc;
        self.fingerprint = fingerprint(K::KIND, cfg);
        self.ticks = 0;
        self.motor = 0;
        Ok(())
    }

    // Out of line: `AnyController::step` is then a dispatch, and a tick's stack is
    // this kind's frame, not the largest of every kind's inlined into one.
    #[inline(never)]
    fn step(&mut self, inputs: &Inputs) -> Step {
        let y = match &mut self.body {
            Body::Study1(n) => n.forward(&inputs.net_inputs::<STUDY1_INPUTS>()),
            Body::Study2(n) => n.forward(&inputs.net_inputs::<STUDY2_INPUTS>()),
        };
        let motor = motor_bits(&y);
        self.motor = motor;
        self.ticks = self.ticks.wrapping_add(1);
        Step {
            motor,
            telemetry: Telemetry {
                search: hvec(&y),
                reinforcement: heapless::Vec::new(),
                signal: 0,
                module: None,
                gate: heapless::Vec::new(),
            },
        }
    }

    fn ticks(&self) -> u32 {
        self.ticks
    }

    fn state_words(&self) -> u32 {
        Self::STATE_WORDS
    }

    fn read_words(&self, start: u32, out: &mut [u32]) -> usize {
        state::read_words(self, start, out)
    }

    fn write_words(&mut self, start: u32, data: &[u32]) -> Result<(), StateError> {
        state::write_words(self, start, data)
    }

    fn weights(&self, f: &mut dyn FnMut(WeightBlock<'_>)) {
        let mut g = |layer, rows, cols, values: &[f32]| {
            f(WeightBlock {
                net: "net",
                layer,
                rows,
                cols,
                values,
            })
        };
        match &self.body {
            Body::Study1(n) => n.layers(&mut g),
            Body::Study2(n) => n.layers(&mut g),
        }
    }

    fn state_bytes(&self) -> usize {
        Self::STATE_BYTES
    }

    fn state_is_finite(&self) -> bool {
        match &self.body {
            Body::Study1(n) => n.state_is_finite(),
            Body::Study2(n) => n.state_is_finite(),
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
    use std::vec::Vec;

    fn cfg() -> ControllerConfig {
        ControllerConfig {
            learning: false,
            gamma: 0.5,
            ..ControllerConfig::default()
        }
    }

    fn frame(shape: SensorShape, v: f32) -> Inputs {
        let range = [v; 12];
        let light = [0.0; 4];
        let extra = [0.0; 4];
        Inputs::new(
            shape,
            &[],
            &range[..usize::from(shape.range)],
            &light[..usize::from(shape.light)],
            &extra[..usize::from(shape.extra)],
        )
        .unwrap()
        .0
    }

    fn words<C: Controller>(c: &C) -> Vec<u32> {
        let mut w = std::vec![0u32; c.state_words() as usize];
        assert_eq!(c.read_words(0, &mut w), w.len());
        w
    }

    #[test]
    fn state_size_and_words_agree() {
        let c = DelayedEsrn::new(&cfg(), 1).unwrap();
        assert_eq!(c.state_words(), DelayedEsrn::STATE_WORDS);
        assert_eq!(
            DelayedEsrn::STATE_WORDS as usize,
            4 + EsrnStudy2::STATE_WORDS
        );
        const { assert!(DelayedEsrn::STATE_BYTES <= crate::controllers::BUDGET_BYTES) };
        assert_eq!(c.layout(), Layout::Study2);
        assert_eq!(c.sensor_shape(), STUDY2_SHAPE);
    }

    #[test]
    fn trained_net_loaded_in_process_and_by_words_drives_identically() {
        let mut rng = Rng::new(9);
        let nc = NetConfig::from_config(&cfg()).unwrap();
        let net = EsrnStudy1::create(
            &mut rng,
            &NetConfig {
                init_weight: 2.0,
                ..nc
            },
        );
        let mut a = DelayedEsrn::with_study1(&cfg(), net).unwrap();
        assert_eq!(a.sensor_shape(), STUDY1_SHAPE);
        // A fresh study-2 controller of the same configuration takes a's words.
        let mut b = DelayedEsrn::new(&cfg(), 77).unwrap();
        let wa = words(&a);
        for (i, chunk) in wa.chunks(32).enumerate() {
            b.write_words((i * 32) as u32, chunk).unwrap();
        }
        assert_eq!(b.layout(), Layout::Study1);
        assert_eq!(words(&b), wa);
        assert_eq!(a.state_crc(), b.state_crc());
        for k in 0..50 {
            let x = frame(STUDY1_SHAPE, (k % 7) as f32 / 7.0);
            let (sa, sb) = (a.step(&x), b.step(&x));
            assert_eq!(sa.motor, sb.motor);
            assert_eq!(
                sa.telemetry
                    .search
                    .iter()
                    .map(|v| v.to_bits())
                    .collect::<Vec<_>>(),
                sb.telemetry
                    .search
                    .iter()
                    .map(|v| v.to_bits())
                    .collect::<Vec<_>>()
            );
        }
        assert_eq!(words(&a), words(&b));
    }

    #[test]
    fn foreign_configuration_and_bad_words_are_refused() {
        let a = DelayedEsrn::new(&cfg(), 3).unwrap();
        let wa = words(&a);
        // another γ: another fingerprint
        let mut other = DelayedEsrn::new(
            &ControllerConfig {
                gamma: 0.7,
                ..cfg()
            },
            3,
        )
        .unwrap();
        assert_eq!(
            other.write_words(0, &wa[..1]),
            Err(StateError::InvalidWord { index: 0 })
        );
        let mut b = DelayedEsrn::new(&cfg(), 4).unwrap();
        // layout 2 does not exist
        assert_eq!(
            b.write_words(1, &[2]),
            Err(StateError::InvalidWord { index: 1 })
        );
        // a NaN weight
        assert_eq!(
            b.write_words(4, &[f32::NAN.to_bits()]),
            Err(StateError::InvalidWord { index: 4 })
        );
        // the γ word must equal the configuration's
        let gi = 4 + EsrnStudy2::STATE_WORDS as u32 - 4;
        assert_eq!(
            b.write_words(gi, &[0.9f32.to_bits()]),
            Err(StateError::InvalidWord { index: gi })
        );
        assert_eq!(b.write_words(gi, &[0.5f32.to_bits()]), Ok(()));
        assert!(b.state_is_finite());
    }

    #[test]
    fn init_after_a_study1_restore_is_a_fresh_controller() {
        let nc = NetConfig::from_config(&cfg()).unwrap();
        let mut c = DelayedEsrn16::new(&cfg(), 5).unwrap();
        c.set_layout(Layout::Study1);
        assert_eq!(
            c.study1_net(),
            Some(&<Esrn16Kind as DelayedKind>::Study1::blank(&nc))
        );
        c.step(&frame(STUDY1_SHAPE, 0.5));
        c.init(&cfg(), 6).unwrap();
        assert_eq!(c, DelayedEsrn16::new(&cfg(), 6).unwrap());
    }

    #[test]
    fn bad_gamma_is_refused_at_construction() {
        let c = ControllerConfig {
            gamma: 1.5,
            ..cfg()
        };
        assert_eq!(DelayedEsrn::new(&c, 1), Err(ConfigError::Gamma(1.5)));
    }

    #[test]
    fn outputs_are_thresholded() {
        assert_eq!(motor_bits(&[0.2, 0.8]), 0b10);
        assert_eq!(motor_bits(&[0.7, 0.1]), 0b01);
        assert_eq!(motor_bits(&[0.5, 0.5]), 0);
    }
}
