//! The message types. Field order is wire order: do not reorder fields or variants
//! without changing [`crate::SCHEMA`] (a test derives the schema from these types and
//! compares).

use heapless::Vec;
use postcard::experimental::max_size::MaxSize;
use serde::{Deserialize, Serialize};

use crate::{
    CHUNK_WORDS, MAX_BUMP, MAX_CRITICS, MAX_EXTRA, MAX_GATE, MAX_LIGHT, MAX_OUTPUTS, MAX_RANGE,
    PROTOCOL_VERSION, SCHEMA_ID,
};

/// A name given to `from_name` / `FromStr` that names no variant.
///
/// `kind` is the type that was parsed, `names` every accepted name.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct UnknownName {
    /// The type being parsed, e.g. `"ControllerKind"`.
    pub kind: &'static str,
    /// Every accepted name, in wire order.
    pub names: &'static [&'static str],
}

impl core::fmt::Display for UnknownName {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "unknown {} name; expected one of: ", self.kind)?;
        for (i, name) in self.names.iter().enumerate() {
            if i > 0 {
                f.write_str(", ")?;
            }
            f.write_str(name)?;
        }
        Ok(())
    }
}

impl core::error::Error for UnknownName {}

/// Defines a field-less enum whose variants have kebab-case names, with `ALL`, `NAMES`,
/// `name`, `from_name`, `index`, `Display` and `FromStr`.
macro_rules! named_enum {
    (
        $(#[$meta:meta])*
        pub enum $name:ident {
            $( $(#[$vmeta:meta])* $variant:ident => $text:literal ),+ $(,)?
        }
    ) => {
        $(#[$meta])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize, MaxSize)]
        pub enum $name {
            $( $(#[$vmeta])* $variant ),+
        }

        impl $name {
            /// Every variant, in wire order (position = wire variant index).
            pub const ALL: [Self; [$(stringify!($variant)),+].len()] = [$(Self::$variant),+];
            /// The kebab-case name of every variant, in wire order.
            pub const NAMES: [&'static str; [$(stringify!($variant)),+].len()] = [$($text),+];

            /// The kebab-case name of this variant.
            pub const fn name(self) -> &'static str {
                match self {
                    $(Self::$variant => $text),+
                }
            }

            /// The variant with this kebab-case name (exact, case-sensitive match).
            pub fn from_name(name: &str) -> Option<Self> {
                match name {
                    $($text => Some(Self::$variant),)+
                    _ => None,
                }
            }

            /// The wire variant index of this variant.
            pub const fn index(self) -> u8 {
                self as u8
            }
        }

        impl core::fmt::Display for $name {
            fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
                f.write_str(self.name())
            }
        }

        impl core::str::FromStr for $name {
            type Err = UnknownName;
            fn from_str(s: &str) -> Result<Self, UnknownName> {
                Self::from_name(s).ok_or(UnknownName {
                    kind: stringify!($name),
                    names: &Self::NAMES,
                })
            }
        }
    };
}

/// One frame of the link. Postcard encodes the variant index as a varint, then the
/// variant's fields in order (see `docs/PROTOCOL.md`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, MaxSize)]
pub enum Message {
    /// Host → board, the first message of a run (index 0).
    Hello(Hello),
    /// Board → host, the answer to [`Message::Hello`] and [`Message::Reset`] (index 1).
    HelloAck(HelloAck),
    /// Host → board, one per tick (index 2).
    Sensor(SensorFrame),
    /// Board → host, the reply to the [`Message::Sensor`] of the same tick (index 3).
    Motor(MotorCommand),
    /// Host → board: "send me checkpoint chunk `index`" (index 4).
    StateRead {
        /// The chunk wanted, `0..HelloAck::state_chunks`.
        index: u16,
    },
    /// Board → host (reply to [`Message::StateRead`]) or host → board (restore) (index 5).
    StateChunk(StateChunk),
    /// Board → host after accepting a written chunk (index 6).
    StateAck {
        /// The chunk accepted.
        index: u16,
        /// Number of chunks of the whole state.
        total: u16,
    },
    /// Host → board: re-initialise the controller with this seed; the board replies
    /// [`Message::HelloAck`] (index 7).
    Reset {
        /// The new seed of the controller's random number generator.
        seed: u64,
    },
    /// Either way: the other side acknowledges with `Shutdown` and exits (index 8).
    Shutdown,
    /// Board → host (or host → board): something was refused (index 9).
    Fault(Fault),
}

impl Message {
    /// Number of variants; a first varint `>= VARIANT_COUNT` is
    /// [`crate::DecodeError::UnknownMessage`].
    pub const VARIANT_COUNT: u32 = 10;

    /// The wire variant index (the first byte of every encoded message).
    pub const fn tag(&self) -> u8 {
        match self {
            Message::Hello(_) => 0,
            Message::HelloAck(_) => 1,
            Message::Sensor(_) => 2,
            Message::Motor(_) => 3,
            Message::StateRead { .. } => 4,
            Message::StateChunk(_) => 5,
            Message::StateAck { .. } => 6,
            Message::Reset { .. } => 7,
            Message::Shutdown => 8,
            Message::Fault(_) => 9,
        }
    }

    /// The variant's name, for logs (`"Hello"`, `"Sensor"`, …).
    pub const fn name(&self) -> &'static str {
        Self::name_of_tag(self.tag() as u32)
    }

    /// The name of the variant with wire index `tag`, or `"unknown"`.
    pub const fn name_of_tag(tag: u32) -> &'static str {
        match tag {
            0 => "Hello",
            1 => "HelloAck",
            2 => "Sensor",
            3 => "Motor",
            4 => "StateRead",
            5 => "StateChunk",
            6 => "StateAck",
            7 => "Reset",
            8 => "Shutdown",
            9 => "Fault",
            _ => "unknown",
        }
    }
}

/// The host's opening of a run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, MaxSize)]
pub struct Hello {
    /// [`PROTOCOL_VERSION`] of the sender.
    pub version: u16,
    /// [`SCHEMA_ID`] of the sender.
    pub schema: u32,
    /// Identifies the run in logs and checkpoints; opaque to the board.
    pub run_id: u64,
    /// The controller the board must run.
    pub controller: ControllerKind,
    /// Its learning parameters.
    pub config: ControllerConfig,
    /// Seed of the controller's random number generator (weights init, action sampling).
    pub seed: u64,
}

impl Hello {
    /// A `Hello` carrying this build's [`PROTOCOL_VERSION`] and [`SCHEMA_ID`].
    pub const fn new(
        run_id: u64,
        controller: ControllerKind,
        config: ControllerConfig,
        seed: u64,
    ) -> Self {
        Hello {
            version: PROTOCOL_VERSION,
            schema: SCHEMA_ID,
            run_id,
            controller,
            config,
            seed,
        }
    }
}

/// The board's answer to [`Hello`] and [`Message::Reset`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, MaxSize)]
pub struct HelloAck {
    /// [`PROTOCOL_VERSION`] of the board.
    pub version: u16,
    /// [`SCHEMA_ID`] of the board.
    pub schema: u32,
    /// The controller the board now runs.
    pub controller: ControllerKind,
    /// Number of `u32` words of the controller's checkpointable state.
    pub state_words: u32,
    /// Number of [`StateChunk`]s of that state: `ceil(state_words / CHUNK_WORDS)`.
    pub state_chunks: u16,
}

impl HelloAck {
    /// A `HelloAck` carrying this build's [`PROTOCOL_VERSION`] and [`SCHEMA_ID`].
    pub const fn new(controller: ControllerKind, state_words: u32, state_chunks: u16) -> Self {
        HelloAck {
            version: PROTOCOL_VERSION,
            schema: SCHEMA_ID,
            controller,
            state_words,
            state_chunks,
        }
    }
}

named_enum! {
    /// Which controller the board runs (the thesis' architectures).
    pub enum ControllerKind {
        /// Crill, three MLP 12-4-3 modules (table 1 v1).
        CrillMlp => "crill-mlp",
        /// Crill, three SRN modules (table 1 v2).
        CrillSrn => "crill-srn",
        /// Crill, three SLP modules with output feedback (table 1 v4).
        CrillSlpFb => "crill-slp-fb",
        /// Crill, three plain SLP modules (table 1 v3).
        CrillSlp => "crill-slp",
        /// Crill with each module limited to its own modality's inputs.
        CrillModal => "crill-modal",
        /// Mixture of experts with a feed-forward gate (ch. 7).
        Me => "me",
        /// MERGe v1: 3 experts on all 12 inputs, SRN gate.
        MergeV1 => "merge-v1",
        /// MERGe v2: 3 experts on their own modality's 4 inputs, SRN gate.
        MergeV2 => "merge-v2",
        /// Meeden (1993) style single CRBP net.
        Meeden => "meeden",
        /// Delayed response: enhanced SRN (ch. 9.2.1).
        DelayedEsrn => "delayed-esrn",
        /// Delayed response: hybrid second-order input-state net (ch. 9.2.2).
        DelayedHybrid => "delayed-hybrid",
        /// Delayed response: simple dynamic memory.
        DelayedSdm => "delayed-sdm",
        /// Delayed response: NARX net.
        DelayedNarx => "delayed-narx",
        /// Delayed response: enhanced SRN with 16 hidden units instead of the thesis' 4
        /// (an extension: docs/DELAYED.md, "Diagnosis" item 11).
        DelayedEsrn16 => "delayed-esrn-16",
    }
}

/// Learning parameters of a controller, sent in [`Hello`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, MaxSize)]
pub struct ControllerConfig {
    /// Learning rate on reward, η_r (thesis 0.3).
    pub eta_reward: f32,
    /// Learning rate on punishment, η_p (thesis 0.1).
    pub eta_punish: f32,
    /// Momentum (thesis 0.0).
    pub momentum: f32,
    /// Initial weights are uniform in `[-init_weight, init_weight]` (thesis 0.1).
    pub init_weight: f32,
    /// Bias units present (thesis: false).
    pub bias: bool,
    /// On-line learning enabled (false = frozen weights, for closed-loop tests of
    /// trained nets).
    pub learning: bool,
    /// Crill: which modules learn after a punishment.
    pub module_training: ModuleTraining,
    /// ME / MERGe: the gate's gradient rule.
    pub gate_rule: GateRule,
    /// Enhanced-SRN context gain γ (default 0.3).
    pub gamma: f32,
    /// How the critic turns sensor readings into reinforcement.
    pub critic: CriticConfig,
}

impl Default for ControllerConfig {
    /// The thesis values: η_r 0.3, η_p 0.1, no momentum, weights ±0.1, no bias,
    /// learning on, [`ModuleTraining::Prose`], [`GateRule::Posterior`], γ 0.3,
    /// [`CriticConfig::default`].
    fn default() -> Self {
        ControllerConfig {
            eta_reward: 0.3,
            eta_punish: 0.1,
            momentum: 0.0,
            init_weight: 0.1,
            bias: false,
            learning: true,
            module_training: ModuleTraining::Prose,
            gate_rule: GateRule::Posterior,
            gamma: 0.3,
            critic: CriticConfig::default(),
        }
    }
}

/// A named set of the settings that depend on the board's sensors (host `--set
/// profile=…`): the critic mode, both learning rates, the initial weights and
/// `critic.field.heading_cos`. [`ControllerConfig::set_profile`] is the one place that
/// says what each profile sets.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Profile {
    /// The thesis' settings: those of [`ControllerConfig::default`].
    Thesis,
    /// A board with noisy or miscalibrated sensors ([`ControllerConfig::noisy_board`]).
    Board,
}

impl Profile {
    /// Every profile's name, in the order of [`Profile::from_name`]'s variants.
    pub const NAMES: [&'static str; 2] = ["thesis", "board"];

    /// The profile with this name (exact match).
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "thesis" => Some(Profile::Thesis),
            "board" => Some(Profile::Board),
            _ => None,
        }
    }
}

impl ControllerConfig {
    /// For a board whose sensors are noisy or miscalibrated: [`CriticMode::Field`]
    /// with η_r 1, η_p 0.2 and initial weights ±0.5, everything else as in
    /// [`ControllerConfig::default`] (the thesis'). The field critic judges moves the
    /// thesis' critic cannot see through noise; with it these learner settings complete
    /// more runs than the thesis' 0.3 / 0.1 / ±0.1 on every world measured, every leg of
    /// the light sequence is faster (docs/CONTROLLERS.md §3b, "The learner's settings");
    /// and `field.heading_cos` 0.71 (45°): only moves that head for the light are
    /// rewarded, and a light behind a near obstacle sends the robot along it, away from
    /// where it has been (§3b, "Moves that head for the light").
    pub fn noisy_board() -> Self {
        let mut c = ControllerConfig::default();
        c.set_profile(Profile::Board);
        c
    }

    /// Sets what profile `p` sets (see [`Profile`]) and nothing else: a variant's own
    /// settings (its gate rule, module training, …) stay.
    pub fn set_profile(&mut self, p: Profile) {
        let (mode, eta_reward, eta_punish, init_weight, heading_cos) = match p {
            Profile::Thesis => {
                let d = ControllerConfig::default();
                let field = d.critic.field.heading_cos;
                (
                    d.critic.mode,
                    d.eta_reward,
                    d.eta_punish,
                    d.init_weight,
                    field,
                )
            }
            Profile::Board => (CriticMode::Field, 1.0, 0.2, 0.5, 0.71),
        };
        self.critic.mode = mode;
        self.eta_reward = eta_reward;
        self.eta_punish = eta_punish;
        self.init_weight = init_weight;
        self.critic.field.heading_cos = heading_cos;
    }
}

named_enum! {
    /// Crill: the two readings of which modules are trained.
    /// Default: [`ModuleTraining::Prose`].
    #[derive(Default)]
    pub enum ModuleTraining {
        /// Fig. 13's pseudo-code: on punishment all modules learn, otherwise only the
        /// module that drove.
        Figure13 => "figure13",
        /// The prose: on punishment only the module that drove learns, otherwise all.
        #[default]
        Prose => "prose",
    }
}

named_enum! {
    /// ME / MERGe: how the gate's error is computed. Default: [`GateRule::Posterior`].
    #[derive(Default)]
    pub enum GateRule {
        /// Jacobs et al. (1991): gate logit gradient = posterior − prior.
        #[default]
        Posterior => "posterior",
        /// Gate trained towards each expert's share of the reinforced output.
        Share => "share",
    }
}

/// How the critic reduces the readings of one sensor type and merges the three signals.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, MaxSize)]
pub struct CriticConfig {
    /// How several light readings become one.
    pub light_combine: Combine,
    /// How several range readings become one.
    pub range_combine: Combine,
    /// Range critic acts only when the (combined, normalised) range reading is below
    /// this threshold, in `[0, 1]`.
    pub range_threshold: f32,
    /// Light changes whose magnitude is at most this are neutral.
    pub light_deadband: f32,
    /// How the three signals become one for single-signal learners (ME, MERGe, …).
    pub merge: SignalMerge,
    /// How the range and light policies judge a move: the thesis' tick-to-tick
    /// comparison or the noise-robust one.
    pub mode: CriticMode,
    /// The parameters of [`CriticMode::Robust`] (ignored by the other modes).
    pub robust: RobustCritic,
    /// The parameters of [`CriticMode::Field`] (ignored by the other modes).
    pub field: FieldCritic,
}

impl Default for CriticConfig {
    /// `{ Max, Min, 0.25, 0.0, Selector, Thesis, RobustCritic::default(),
    /// FieldCritic::default() }`.
    fn default() -> Self {
        CriticConfig {
            light_combine: Combine::Max,
            range_combine: Combine::Min,
            range_threshold: 0.25,
            light_deadband: 0.0,
            merge: SignalMerge::Selector,
            mode: CriticMode::Thesis,
            robust: RobustCritic::default(),
            field: FieldCritic::default(),
        }
    }
}

named_enum! {
    /// How the range and light policies judge a move. Default: [`CriticMode::Thesis`].
    #[derive(Default)]
    pub enum CriticMode {
        /// Thesis 6.2.2: the sign of the change of the combined reading from the
        /// previous tick to this one (`light_deadband` for light).
        #[default]
        Thesis => "thesis",
        /// A filtered reading against a more slowly filtered past one, neutral within
        /// a deadband of `k` times the noise of that difference, estimated on-line
        /// (see [`RobustCritic`]).
        Robust => "robust",
        /// The light policy judges a move by the change it makes in an on-line
        /// estimate of the light field around the robot (a Kalman filter of the mean
        /// light reading and its gradient over the robot's own moves, see
        /// [`FieldCritic`]); touch is the thesis' policy, range judges the move against the
        /// nearest filtered range beam (`range_alpha`).
        Field => "field",
    }
}

/// Compass octant of a move in [`FieldCritic::moves`] that does not translate the
/// robot (a turn in place, a stop).
pub const NO_MOVE: u8 = 8;

/// The parameters of [`CriticMode::Field`] (docs/CONTROLLERS.md §3b). The critic keeps
/// a Kalman estimate of the mean light reading at the robot and of its gradient, moves
/// it with each executed motor code's displacement ([`FieldCritic::moves`]: the board's
/// odometry), corrects it with each new reading, and judges a move by the change the
/// estimated gradient predicts for it: neutral within `k` standard deviations.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, MaxSize)]
pub struct FieldCritic {
    /// For each motor code (index), the compass octant of the unit move it makes:
    /// 0 = east, 1 = north-east, … counter-clockwise to 7 = south-east, or
    /// [`NO_MOVE`]. Each entry at most [`NO_MOVE`].
    pub moves: [u8; 8],
    /// Forgetting rate of the estimate per tick, in `(0, 1)` (about `1/forget` ticks
    /// of memory).
    pub forget: f32,
    /// Prior variance of each gradient component (per unit of travel), and the most
    /// forgetting lets it grow to; in `(0, 1]`.
    pub gradient_prior: f32,
    /// A move whose predicted change is within `k` of its standard deviations is
    /// neutral; in `[0, 100]`.
    pub k: f32,
    /// A reading further than `change_k` standard deviations from the prediction
    /// means the field changed (a light went out, another came on): the estimate
    /// restarts from that reading. 0 = never; in `[0, 100]`.
    pub change_k: f32,
    /// A raw tick-to-tick change larger than `raw_k` noise standard deviations of a
    /// difference decides by its own sign (near a light one move is visible above
    /// the noise). 0 = never; in `[0, 100]`.
    pub raw_k: f32,
    /// Rate of the on-line noise estimate (a running mean of the absolute
    /// tick-to-tick change of the reading), in `(0, 1]`; the plain mean of the changes
    /// until there are `1/noise_rate` of them.
    pub noise_rate: f32,
    /// Distance between opposite light sensors (light sensors 0–3 facing north, east,
    /// south, west): their differences measure the gradient directly. 0 = use the mean
    /// reading only; in `[0, 1000]`.
    pub baseline: f32,
    /// Range: weight of the newest reading in each range finder's filter (range
    /// finders 0–3 facing north, east, south, west); the move is judged against the
    /// nearest filtered beam's direction. 0 = the thesis' range policy; in `[0, 1]`.
    pub range_alpha: f32,
    /// Range: a change of a beam's reading larger than this restarts its filter (the
    /// beam now hits another object); in `(0, 1]`.
    pub range_jump: f32,
    /// Exploration while the light is out of sight: the rate at which the robot's
    /// recent place (an odometry anchor) follows it. While the gradient is not known
    /// (see `blind_k`) and no light sensor is saturated, a move the light part would
    /// call neutral is judged by whether it takes the robot away from that place
    /// (reward) or back towards it (punish). 0 = off; in `[0, 1)`.
    pub explore: f32,
    /// The gradient counts as not known while its estimate is within `blind_k`
    /// standard deviations of zero (squared Mahalanobis distance below `blind_k²`);
    /// in `[0, 100]`.
    pub blind_k: f32,
    /// Miscalibrated light sensors: the prior variance of each opposite pair's gain
    /// mismatch (the offset of the pair's difference per unit of mean reading: two
    /// more estimated states, kept across light changes, since a gain is the
    /// sensor's). 0 = the pairs are taken as calibrated; in `[0, 1]`.
    pub gain_prior: f32,
    /// Moves that head for the light: a direction heads for it when the cosine of its
    /// angle with the gradient estimate exceeds `heading_cos`. Only such a move is
    /// rewarded by the light part, and while a near range beam (one of the four
    /// filtered beams within `range_threshold`) heads for it — the light is behind an
    /// obstacle — a move the light part calls neutral is judged by leaving the recent
    /// place, as while the light is out of sight (`explore`). 0 = off (any move that
    /// gains is rewarded); in `[0, 1]`.
    pub heading_cos: f32,
}

impl Default for FieldCritic {
    /// The absolute compass robot of ch. 6/7 (codes 000 SW, 001 NW, 010 S, 011 W,
    /// 100 E, 101 N, 110 SE, 111 NE), `forget` 1/50, `gradient_prior` 10⁻³, `k` 0.5,
    /// `change_k` 6, `raw_k` 2, `noise_rate` 1/64, `baseline` 12 (the ch. 6/7 robot: radius
    /// 6), `range_alpha` 0.3, `range_jump` 0.1, `explore` 1/50, `blind_k` 3,
    /// `gain_prior` 0, `heading_cos` 0 (docs/CONTROLLERS.md §3b gives the measurements;
    /// [`ControllerConfig::noisy_board`] sets `heading_cos`).
    fn default() -> Self {
        FieldCritic {
            moves: [5, 3, 6, 4, 0, 2, 7, 1],
            forget: 0.02,
            gradient_prior: 0.001,
            k: 0.5,
            change_k: 6.0,
            raw_k: 2.0,
            noise_rate: 0.015_625,
            baseline: 12.0,
            range_alpha: 0.3,
            range_jump: 0.1,
            explore: 0.02,
            blind_k: 3.0,
            gain_prior: 0.0,
            heading_cos: 0.0,
        }
    }
}

/// The parameters of [`CriticMode::Robust`] (docs/CONTROLLERS.md §3). Each of the
/// range and light policies keeps two exponential low-pass filters of its combined
/// reading — a fast one ("now") and a slow one ("the past") — and judges a move by
/// `fast_t − slow_{t−1}`: neutral within `k` standard deviations of what that difference
/// is under noise alone, estimated on-line from the readings themselves.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, MaxSize)]
pub struct RobustCritic {
    /// Light: weight α of the newest reading in the fast filter, in `(0, 1]`
    /// (1 = the raw reading).
    pub light_fast: f32,
    /// Light: weight α of the newest reading in the slow filter, in `(0, 1]`
    /// (1 = the previous raw reading: with `light_fast` 1 the thesis' difference).
    pub light_slow: f32,
    /// Light: a difference within `light_k` noise standard deviations is neutral;
    /// in `[0, 100]`.
    pub light_k: f32,
    /// Range: as `light_fast`.
    pub range_fast: f32,
    /// Range: as `light_slow`.
    pub range_slow: f32,
    /// Range: as `light_k`.
    pub range_k: f32,
    /// Rate β of the on-line noise estimate (a running mean of the absolute
    /// tick-to-tick change of the raw reading), in `(0, 1]`; it is the plain mean of
    /// the changes seen until there are `1/β` of them.
    pub noise_rate: f32,
    /// The deadband is never below this (e.g. one ADC step), in `[0, 1]`.
    pub noise_floor: f32,
}

impl Default for RobustCritic {
    /// `{ light 1.0 / 0.25 / 1.0, range 1.0 / 1.0 / 0.0, noise_rate 1/64, floor 0 }`
    /// (docs/CONTROLLERS.md §3 gives the measurements).
    fn default() -> Self {
        RobustCritic {
            light_fast: 1.0,
            light_slow: 0.25,
            light_k: 1.0,
            range_fast: 1.0,
            range_slow: 1.0,
            range_k: 0.0,
            noise_rate: 0.015_625,
            noise_floor: 0.0,
        }
    }
}

named_enum! {
    /// Reduction of several readings of one sensor type to one.
    pub enum Combine {
        /// The largest reading.
        Max => "max",
        /// The smallest reading.
        Min => "min",
        /// The arithmetic mean.
        Mean => "mean",
        /// The sum.
        Sum => "sum",
    }
}

named_enum! {
    /// Merge of the per-type reinforcement signals into one.
    pub enum SignalMerge {
        /// The first non-neutral signal in the order touch, range, light.
        Priority => "priority",
        /// The sign of the sum of the three signals.
        Sum => "sum",
        /// Crill's reinforcement without Crill's modules: the verdict of the one policy
        /// fig. 13's selector would consult — touch if touch punished on the previous
        /// tick, else range if range punished then, else light. Stateful: the pick is
        /// part of the critic's memory (2 bits of its checkpoint flags word).
        Selector => "selector",
    }
}

/// The sensor readings of one tick, as normalised network inputs.
///
/// Values are untrusted on the receiving side: they may be NaN, infinite or out of
/// range; the firmware validates them.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, MaxSize)]
pub struct SensorFrame {
    /// Tick number, starting at 0 after the handshake, +1 per frame.
    pub tick: u32,
    /// Bump / tactile sensors: true while touching.
    pub bump: Vec<bool, MAX_BUMP>,
    /// Range finders: `distance / max_range` in `[0, 1]`, 1 = nothing within range.
    pub range: Vec<f32, MAX_RANGE>,
    /// Light sensors: clamped inverse-square intensity in `[0, 1]`.
    pub light: Vec<f32, MAX_LIGHT>,
    /// Extra channels; channel 0 = go-signal (1.0 on the tick it flashes, else 0.0).
    pub extra: Vec<f32, MAX_EXTRA>,
}

/// The board's action for one tick, with what it learned from.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, MaxSize)]
pub struct MotorCommand {
    /// The tick of the [`SensorFrame`] this answers.
    pub tick: u32,
    /// The binary motor outputs: bit `i` (LSB = 0) is output `i`.
    pub motor: u8,
    /// What the controller computed on the way.
    pub telemetry: Telemetry,
}

/// Per-tick insight into the controller.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, MaxSize)]
pub struct Telemetry {
    /// The search vector (continuous outputs in `(0, 1)` the action was sampled from).
    pub search: Vec<f32, MAX_OUTPUTS>,
    /// Reinforcement per critic in order touch, range, light: -1 punish, 0 neutral,
    /// +1 reward.
    pub reinforcement: Vec<i8, MAX_CRITICS>,
    /// The signal the learner used (-1, 0, +1).
    pub signal: i8,
    /// The module (Crill) or expert (ME / MERGe) that drove this tick, if the
    /// controller has modules.
    pub module: Option<u8>,
    /// Gate outputs (ME / MERGe), empty otherwise.
    pub gate: Vec<f32, MAX_GATE>,
}

/// One chunk of a controller checkpoint.
///
/// Chunk `index` holds state words `[CHUNK_WORDS * index, CHUNK_WORDS * index + data.len())`;
/// every chunk but the last is full. See [`StateChunk::validate`].
#[derive(Debug, Clone, PartialEq, Eq, Hash, Default, Serialize, Deserialize, MaxSize)]
pub struct StateChunk {
    /// This chunk's number, `0..total`.
    pub index: u16,
    /// Number of chunks of the whole state, `ceil(words / CHUNK_WORDS)`.
    pub total: u16,
    /// Total number of state words of the controller.
    pub words: u32,
    /// The words of this chunk.
    pub data: Vec<u32, CHUNK_WORDS>,
    /// CRC-32 (IEEE) of ALL state words as little-endian bytes (same in every chunk), so
    /// the receiver can verify the whole state when the last chunk arrives
    /// ([`crate::crc32_words`]). Added to the decided design.
    pub crc: u32,
}

/// A refusal.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, MaxSize)]
pub struct Fault {
    /// What went wrong.
    pub code: FaultCode,
    /// The tick at which it happened (the last tick seen if none applies).
    pub tick: u32,
    /// Code-specific detail (e.g. the expected tick, the peer's version); 0 if none.
    pub detail: u32,
}

impl Fault {
    /// A fault (see `docs/PROTOCOL.md` for what `tick` and `detail` carry per code).
    pub const fn new(code: FaultCode, tick: u32, detail: u32) -> Self {
        Fault { code, tick, detail }
    }
}

named_enum! {
    /// What a [`Fault`] reports.
    pub enum FaultCode {
        /// A frame did not decode.
        BadFrame => "bad-frame",
        /// A message came at the wrong time (wrong tick, sensor before handshake, …).
        OutOfSequence => "out-of-sequence",
        /// The peer speaks another [`PROTOCOL_VERSION`].
        VersionMismatch => "version-mismatch",
        /// The peer was built from another [`crate::SCHEMA`].
        SchemaMismatch => "schema-mismatch",
        /// The peer runs / asked for another controller.
        WrongController => "wrong-controller",
        /// A state chunk was refused (shape, index, checksum).
        BadState => "bad-state",
        /// The receiver is not ready (e.g. no controller yet).
        NotReady => "not-ready",
        /// The request is not supported by this side.
        Unsupported => "unsupported",
    }
}
