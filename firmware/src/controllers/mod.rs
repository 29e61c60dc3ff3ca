//! The thesis' controllers: Crill (ch. 6), ME and MERGe (ch. 7), Meeden's 1-D CRBP
//! robot (ch. 5.3.3). All implement [`Controller`]; [`AnyController`] is the enum over
//! every kind the firmware offers (what the control loop holds).
//!
//! Every controller is a fixed-size value: no heap (the crate has no `alloc` at all),
//! bounded work per tick, and under the [panic contract](protocol#panic-contract). Its
//! size is `size_of` of the type and is reported by [`Controller::state_bytes`] and by
//! `host-sim footprint`; the ch. 6/7 controllers are held to a budget of
//! [`BUDGET_BYTES`] by a compile-time assertion and a test.
//!
//! # One tick (docs/ARCHITECTURE.md "One tick")
//! [`Controller::step`] with the frame `x_t`: (1) the critic judges `a_{t−1}` from
//! `x_{t−1}` and `x_t`; (2) CRBP learning on the activations kept from the forward pass
//! of `t−1` (targets from `a_{t−1}` and the reinforcement); recurrent nets then advance
//! their context; (3) forward `x_t`, sample the stochastic binary action `a_t`;
//! (4) return `a_t` with telemetry. No learning on the first tick after `init`.
//!
//! # Checkpoints
//! [`Controller::read_words`] / [`Controller::write_words`] expose the whole run state
//! (configuration fingerprint, tick counter, previous action, driving module, RNG, critic
//! memory, every net's weights, kept activations, context and counters) as
//! [`Controller::state_words`] `u32` words. Writing validates every word (see
//! [`state`]); restoring all words and replaying the same frames reproduces the run bit
//! for bit. The configuration itself is not state: it comes with the run's `Hello`;
//! word 0 is a fingerprint of kind + configuration, and a checkpoint of another kind or
//! configuration is refused.

pub mod any;
pub mod crill;
pub mod critic;
pub mod delayed;
pub mod field;
pub mod inputs;
pub mod meeden;
pub mod mixture;
mod module;
pub mod state;

use core::fmt;

pub use any::AnyController;
pub use crill::{Crill, CrillMlp, CrillModal, CrillSlp, CrillSlpFb, CrillSrn};
pub use delayed::{DelayedEsrn, DelayedEsrn16, DelayedHybrid, DelayedNarx, DelayedSdm};
pub use inputs::{Inputs, SensorShape, ShapeError};
pub use meeden::Meeden;
pub use mixture::{Me, MergeV1, MergeV2, Mixture};
pub use module::{LayerVisitor, ModuleNet};
pub use state::StateError;

use protocol::{ControllerConfig, ControllerKind, FaultCode, ModuleTraining, Telemetry};

use crate::learning::crbp;
use critic::{Critic, CriticConfigError, Signal};

/// State budget of every ch. 6/7 controller (all Crill variants, ME, MERGe v1/v2):
/// `size_of` of the controller, i.e. everything a board holds in RAM for it.
pub const BUDGET_BYTES: usize = 2048;

/// State budget of the wide enhanced SRN (`delayed-esrn-16`, an extension beyond the
/// thesis' nets): its 16 hidden and context units need 3,084 bytes. A board that
/// offers it holds an [`AnyController`] of that size (without it, 1,824).
pub const WIDE_BUDGET_BYTES: usize = 4096;

/// What one tick returns.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Step {
    /// The binary motor outputs, bit `i` (LSB = 0) = output `i`.
    pub motor: u8,
    /// What the controller computed on the way.
    pub telemetry: Telemetry,
}

/// One weight matrix, for a viewer's Hinton diagram: `values[r * cols + c]` is the
/// weight from input `c` to unit `r`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WeightBlock<'a> {
    /// Which net: `"touch module"`, `"expert 2"`, `"gate"`, `"net"`, ….
    pub net: &'static str,
    /// Which layer: `"input→hidden"`, `"context→hidden"`, `"hidden→output"`,
    /// `"input→output"`, `"feedback→output"`, or a `"… bias"` row when bias is on.
    pub layer: &'static str,
    /// Units (rows).
    pub rows: usize,
    /// Inputs (columns).
    pub cols: usize,
    /// Row-major values, `rows * cols` of them.
    pub values: &'a [f32],
}

/// A [`ControllerConfig`] (or kind) the firmware cannot run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ConfigError {
    /// The critic's configuration is unusable.
    Critic(CriticConfigError),
    /// `eta_reward` must be finite and in `[0, MAX_ETA]`.
    EtaReward(f32),
    /// `eta_punish` must be finite and in `[0, MAX_ETA]`.
    EtaPunish(f32),
    /// `init_weight` must be finite and in `[0, MAX_INIT_WEIGHT]`.
    InitWeight(f32),
    /// Momentum other than 0 is not supported on the board: it needs a velocity buffer
    /// as large as all the weights, which breaks the 2,048-byte budget.
    Momentum(f32),
    /// `gamma` must be finite and in `[0, 1]` (delayed-response nets).
    Gamma(f32),
    /// This firmware does not offer this controller kind (yet).
    KindNotAvailable(ControllerKind),
}

/// Largest accepted learning rate.
pub const MAX_ETA: f32 = 100.0;
/// Largest accepted initial weight range.
pub const MAX_INIT_WEIGHT: f32 = 10.0;

impl ConfigError {
    /// How a refused `Hello` reports this (table in docs/CONTROLLERS.md): an
    /// unavailable kind is [`FaultCode::WrongController`] with the refused kind's wire
    /// index; an unusable value is [`FaultCode::Unsupported`] with a detail naming the
    /// field: 1 critic range_threshold, 2 critic light_deadband, 3 eta_reward,
    /// 4 eta_punish, 5 init_weight, 6 momentum, 7 gamma; critic robust: 8 light_fast,
    /// 9 light_slow, 10 light_k, 11 range_fast, 12 range_slow, 13 range_k,
    /// 14 noise_rate, 15 noise_floor; critic field: 16 moves, 17 forget,
    /// 18 gradient_prior, 19 k, 20 change_k, 21 raw_k, 22 noise_rate, 23 baseline,
    /// 24 range_alpha, 25 range_jump, 26 explore, 27 blind_k, 28 gain_prior,
    /// 29 heading_cos.
    pub fn fault(&self) -> (FaultCode, u32) {
        let detail = match self {
            ConfigError::Critic(CriticConfigError::RangeThreshold(_)) => 1,
            ConfigError::Critic(CriticConfigError::LightDeadband(_)) => 2,
            ConfigError::Critic(CriticConfigError::Filter(name, _)) => match *name {
                "light_fast" => 8,
                "light_slow" => 9,
                "range_fast" => 11,
                _ => 12,
            },
            ConfigError::Critic(CriticConfigError::NoiseK(name, _)) => {
                if *name == "light_k" {
                    10
                } else {
                    13
                }
            }
            ConfigError::Critic(CriticConfigError::NoiseRate(_)) => 14,
            ConfigError::Critic(CriticConfigError::NoiseFloor(_)) => 15,
            ConfigError::Critic(CriticConfigError::FieldMove(..)) => 16,
            ConfigError::Critic(CriticConfigError::Field(name, _)) => match *name {
                "forget" => 17,
                "gradient_prior" => 18,
                "k" => 19,
                "change_k" => 20,
                "raw_k" => 21,
                "noise_rate" => 22,
                "baseline" => 23,
                "range_alpha" => 24,
                "range_jump" => 25,
                "explore" => 26,
                "gain_prior" => 28,
                "heading_cos" => 29,
                _ => 27,
            },
            ConfigError::EtaReward(_) => 3,
            ConfigError::EtaPunish(_) => 4,
            ConfigError::InitWeight(_) => 5,
            ConfigError::Momentum(_) => 6,
            ConfigError::Gamma(_) => 7,
            ConfigError::KindNotAvailable(k) => {
                return (FaultCode::WrongController, u32::from(k.index()));
            }
        };
        (FaultCode::Unsupported, detail)
    }
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ConfigError::Critic(e) => e.fmt(f),
            ConfigError::EtaReward(v) => {
                write!(f, "eta_reward {v} is not a number in [0, {MAX_ETA}]")
            }
            ConfigError::EtaPunish(v) => {
                write!(f, "eta_punish {v} is not a number in [0, {MAX_ETA}]")
            }
            ConfigError::InitWeight(v) => {
                write!(
                    f,
                    "init_weight {v} is not a number in [0, {MAX_INIT_WEIGHT}]"
                )
            }
            ConfigError::Momentum(v) => write!(
                f,
                "momentum {v} is not supported on the board (only 0: a velocity buffer \
                 would not fit the 2048-byte state budget)"
            ),
            ConfigError::Gamma(v) => write!(f, "gamma {v} is not a number in [0, 1]"),
            ConfigError::KindNotAvailable(k) => {
                write!(f, "controller {k} is not available in this firmware")
            }
        }
    }
}

impl From<CriticConfigError> for ConfigError {
    fn from(e: CriticConfigError) -> Self {
        ConfigError::Critic(e)
    }
}

impl core::error::Error for ConfigError {}

/// The learning parameters every CRBP controller uses, validated.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Learning {
    /// η on reward.
    pub eta_reward: f32,
    /// η on punishment.
    pub eta_punish: f32,
    /// Initial weight range.
    pub init_weight: f32,
    /// Bias units on.
    pub bias: bool,
    /// Learning on.
    pub learning: bool,
    /// Crill's reading of fig. 13.
    pub module_training: ModuleTraining,
}

impl Learning {
    /// Validates the fields of `cfg` every CRBP controller uses (not the critic's).
    ///
    /// # Errors
    /// The first unusable value.
    pub fn from_config(cfg: &ControllerConfig) -> Result<Learning, ConfigError> {
        let eta_ok = |v: f32| v.is_finite() && (0.0..=MAX_ETA).contains(&v);
        if !eta_ok(cfg.eta_reward) {
            return Err(ConfigError::EtaReward(cfg.eta_reward));
        }
        if !eta_ok(cfg.eta_punish) {
            return Err(ConfigError::EtaPunish(cfg.eta_punish));
        }
        let w = cfg.init_weight;
        if !(w.is_finite() && (0.0..=MAX_INIT_WEIGHT).contains(&w)) {
            return Err(ConfigError::InitWeight(w));
        }
        if cfg.momentum != 0.0 {
            return Err(ConfigError::Momentum(cfg.momentum));
        }
        Ok(Learning {
            eta_reward: cfg.eta_reward,
            eta_punish: cfg.eta_punish,
            init_weight: w,
            bias: cfg.bias,
            learning: cfg.learning,
            module_training: cfg.module_training,
        })
    }

    /// A placeholder, every field zero (learning off), for building a controller in
    /// place: its `init` replaces it with [`Learning::from_config`]'s.
    pub(crate) const ZERO: Learning = Learning {
        eta_reward: 0.0,
        eta_punish: 0.0,
        init_weight: 0.0,
        bias: false,
        learning: false,
        module_training: ModuleTraining::Figure13,
    };

    /// η for a non-neutral signal (η_r on reward, η_p on punishment, 0 on neutral).
    pub fn eta(&self, r: Signal) -> f32 {
        match r {
            Signal::Reward => self.eta_reward,
            Signal::Punish => self.eta_punish,
            Signal::Neutral => 0.0,
        }
    }
}

/// The validated learning parameters and critic of a CRBP controller (Crill, ME,
/// MERGe, Meeden), checked in the order every constructor checks them: the learning
/// fields first, then the critic's.
///
/// # Errors
/// The first unusable value.
pub(crate) fn crbp_parts(cfg: &ControllerConfig) -> Result<(Learning, Critic), ConfigError> {
    let learn = Learning::from_config(cfg)?;
    let critic = Critic::new(&cfg.critic)?;
    Ok((learn, critic))
}

/// In-place construction: what lets [`AnyController::build_into`] make a controller in
/// the storage a board already holds, with no temporary of the controller's size (on a
/// board the stack is RAM).
///
/// [`Controller::init`] of every controller works in place (it validates first, then
/// overwrites every field, drawing the weights in the same order as `new`); changing
/// the kind needs a value of the new type first, which [`InPlace::ZERO`] is.
pub trait InPlace: Controller + Sized {
    /// A placeholder of this type: every field zero (padding aside), so writing it
    /// compiles to one `memset` on the destination, not a copy through the stack. Not
    /// a controller of any run until [`InPlace::reinit`] succeeds on it.
    const ZERO: Self;

    /// Checks `cfg` as [`Controller::init`] and `new` do: `Ok` exactly when they
    /// succeed, else the same first error. Changes nothing.
    ///
    /// # Errors
    /// The first unusable configuration value.
    fn validate(cfg: &ControllerConfig) -> Result<(), ConfigError>;

    /// [`Controller::init`], after setting what only names the type (its kind), which
    /// [`InPlace::ZERO`] leaves zero: on [`InPlace::ZERO`] or on any value of this
    /// type, the state `new(cfg, seed)` returns.
    ///
    /// # Errors
    /// As [`Controller::init`].
    fn reinit(&mut self, cfg: &ControllerConfig, seed: u64) -> Result<(), ConfigError> {
        self.init(cfg, seed)
    }
}

/// A controller the control loop can run (see the module docs for the tick order and
/// the checkpoint contract).
pub trait Controller {
    /// The kind this controller is.
    fn kind(&self) -> ControllerKind;

    /// The sensor counts every frame must have.
    fn sensor_shape(&self) -> SensorShape;

    /// Number of binary motor outputs.
    fn outputs(&self) -> u8;

    /// Re-initialises in place from `cfg` and `seed` (fresh weights, no memory, tick 0).
    ///
    /// # Errors
    /// [`ConfigError`] if `cfg` is unusable; the controller is then left unchanged.
    fn init(&mut self, cfg: &ControllerConfig, seed: u64) -> Result<(), ConfigError>;

    /// One control tick (see the module docs). Must not panic ([panic
    /// contract](protocol#panic-contract)); `inputs` should have
    /// [`Controller::sensor_shape`] (missing values read as 0).
    fn step(&mut self, inputs: &Inputs) -> Step;

    /// Ticks stepped since `init` (= the tick number the next frame must carry).
    fn ticks(&self) -> u32;

    /// Number of checkpoint words.
    fn state_words(&self) -> u32;

    /// Reads words `start..start + out.len()` into `out`; returns how many were read
    /// (fewer at the end of the state).
    fn read_words(&self, start: u32, out: &mut [u32]) -> usize;

    /// Writes `data` to words `start..`, validating each word.
    ///
    /// # Errors
    /// [`StateError`]; words refused are not stored.
    fn write_words(&mut self, start: u32, data: &[u32]) -> Result<(), StateError>;

    /// Word `i` of the state.
    fn read_word(&self, i: u32) -> Option<u32> {
        let mut w = [0u32; 1];
        (self.read_words(i, &mut w) == 1).then_some(w[0])
    }

    /// Sets word `i`; `false` if `i` is out of range or `w` is invalid for its field.
    fn write_word(&mut self, i: u32, w: u32) -> bool {
        self.write_words(i, &[w]).is_ok()
    }

    /// CRC-32 of all state words ([`protocol::crc32_words`] convention).
    fn state_crc(&self) -> u32 {
        let mut crc = protocol::Crc32::new();
        let mut buf = [0u32; 32];
        let mut start = 0u32;
        let total = self.state_words();
        while start < total {
            let n = self.read_words(start, &mut buf);
            if n == 0 {
                break;
            }
            for w in buf.iter().take(n) {
                crc.update_word(*w);
            }
            start = start.saturating_add(u32::try_from(n).unwrap_or(u32::MAX));
        }
        crc.finish()
    }

    /// Visits every weight matrix (for Hinton diagrams).
    fn weights(&self, f: &mut dyn FnMut(WeightBlock<'_>));

    /// `size_of` the controller: everything it holds in RAM.
    fn state_bytes(&self) -> usize;

    /// Whether every weight and kept activation is finite (always true unless memory
    /// was corrupted behind the API's back; a test checks it under adversarial input).
    fn state_is_finite(&self) -> bool;
}

/// Fingerprint of kind + configuration (word 0 of every checkpoint): CRC-32 of the kind
/// index and every configuration field's bits.
pub fn fingerprint(kind: ControllerKind, cfg: &ControllerConfig) -> u32 {
    let mut c = protocol::Crc32::new();
    c.update_byte(kind.index());
    for x in [
        cfg.eta_reward,
        cfg.eta_punish,
        cfg.momentum,
        cfg.init_weight,
        cfg.gamma,
        cfg.critic.range_threshold,
        cfg.critic.light_deadband,
        cfg.critic.robust.light_fast,
        cfg.critic.robust.light_slow,
        cfg.critic.robust.light_k,
        cfg.critic.robust.range_fast,
        cfg.critic.robust.range_slow,
        cfg.critic.robust.range_k,
        cfg.critic.robust.noise_rate,
        cfg.critic.robust.noise_floor,
    ] {
        c.update_word(x.to_bits());
    }
    c.update(&[
        u8::from(cfg.bias),
        u8::from(cfg.learning),
        cfg.module_training.index(),
        cfg.gate_rule.index(),
        cfg.critic.light_combine.index(),
        cfg.critic.range_combine.index(),
        cfg.critic.merge.index(),
        cfg.critic.mode.index(),
    ]);
    c.finish()
}

/// ME/MERGe's expert error (thesis eq. 7.3 as read in docs/CONTROLLERS.md): CRBP's
/// `e_k = (t_k − s_k) s_k (1 − s_k)` ([`crbp::delta`]) scaled by the expert's share
/// `g_q`.
pub fn weighted_delta<const O: usize>(t: &[f32; O], s: &[f32; O], share: f32) -> [f32; O] {
    let mut e = crbp::delta(t, s);
    e.iter_mut().for_each(|e| *e *= share);
    e
}

/// Copies `xs` into a heapless vector (as many as fit).
pub(crate) fn hvec<T: Copy, const N: usize>(xs: &[T]) -> heapless::Vec<T, N> {
    let mut v = heapless::Vec::new();
    for x in xs.iter().take(N) {
        // Cannot fail: `take(N)` bounds the count by the capacity.
        let _ = v.push(*x);
    }
    v
}

/// Telemetry's reinforcement vector `[touch, range, light]` as −1/0/+1.
pub(crate) fn reinforcement_vec(
    r: &critic::Reinforcement,
) -> heapless::Vec<i8, { protocol::MAX_CRITICS }> {
    let a = r.as_array();
    hvec(&[a[0].as_i8(), a[1].as_i8(), a[2].as_i8()])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weighted_delta_scales_crbp_step_6() {
        let e = weighted_delta(&[0.9], &[0.5], 1.0);
        assert!((e[0] - 0.1).abs() < 1e-6);
        let e = weighted_delta(&[0.9], &[0.5], 0.5);
        assert!((e[0] - 0.05).abs() < 1e-6);
    }

    #[test]
    fn config_validation_names_the_field() {
        let mut cfg = ControllerConfig::default();
        assert!(Learning::from_config(&cfg).is_ok());
        cfg.momentum = 0.9;
        assert_eq!(Learning::from_config(&cfg), Err(ConfigError::Momentum(0.9)));
        assert_eq!(
            ConfigError::Momentum(0.9).fault(),
            (FaultCode::Unsupported, 6)
        );
        cfg.momentum = 0.0;
        cfg.eta_reward = f32::INFINITY;
        assert_eq!(
            Learning::from_config(&cfg),
            Err(ConfigError::EtaReward(f32::INFINITY))
        );
        cfg.eta_reward = 0.3;
        cfg.init_weight = -1.0;
        assert_eq!(
            Learning::from_config(&cfg),
            Err(ConfigError::InitWeight(-1.0))
        );
    }

    #[test]
    fn fingerprint_changes_with_every_field() {
        let base = ControllerConfig::default();
        let f0 = fingerprint(ControllerKind::CrillMlp, &base);
        assert_eq!(f0, fingerprint(ControllerKind::CrillMlp, &base));
        assert_ne!(f0, fingerprint(ControllerKind::CrillSrn, &base));
        let mut c = base;
        c.eta_reward = 0.31;
        assert_ne!(f0, fingerprint(ControllerKind::CrillMlp, &c));
        let mut c = base;
        c.module_training = ModuleTraining::Figure13;
        assert_ne!(f0, fingerprint(ControllerKind::CrillMlp, &c));
        let mut c = base;
        c.critic.merge = protocol::SignalMerge::Sum;
        assert_ne!(f0, fingerprint(ControllerKind::CrillMlp, &c));
        let mut c = base;
        c.critic.mode = protocol::CriticMode::Robust;
        assert_ne!(f0, fingerprint(ControllerKind::CrillMlp, &c));
        let mut c = base;
        c.critic.robust.light_k = 2.0;
        assert_ne!(f0, fingerprint(ControllerKind::CrillMlp, &c));
    }
}
