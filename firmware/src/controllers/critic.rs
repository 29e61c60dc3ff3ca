//! The critic: the robot judges its own last move from two successive sensor frames
//! (thesis 6.2.2).
//!
//! One policy per sensor type, each with a one-step memory of the previous frame, each
//! returning punish / neutral / reward ([`Signal`]):
//!
//! - **touch** — *punish* while any bump sensor is in contact; *reward* the first
//!   contact-free tick after a contact ("moving away from a previous collision");
//!   *neutral* when there is no contact now and there was none before.
//! - **range** — the readings are combined into one (default [`Combine::Min`]: the
//!   nearest obstacle). If neither the previous nor the current combined reading is
//!   below `range_threshold`, *neutral* (nothing near). Otherwise *punish* if it fell
//!   (moved closer), *reward* if it rose (moved away), *neutral* if unchanged.
//! - **light** — the readings are combined into one (default [`Combine::Max`]: the
//!   sensor facing the light). *Reward* if it rose by more than `light_deadband`,
//!   *punish* if it fell by more than `light_deadband`, else *neutral*.
//!
//! That is [`CriticMode::Thesis`] (the default). [`CriticMode::Robust`], for noisy
//! sensors, judges range and light instead by `δ = F_t − S_{t−1}`, a fast-filtered
//! reading against a slow-filtered past one, neutral within `k` standard deviations of
//! what `δ` is under noise alone; the noise is estimated on-line as the running mean
//! absolute tick-to-tick change of the raw reading ([`RobustCritic`],
//! [`noise_variance_ratio`]; docs/CONTROLLERS.md §3a). Its filters, noise estimates and
//! sample count are part of the checkpoint. [`CriticMode::Field`] judges the light
//! policy by the change a move makes in an on-line estimate of the light field around
//! the robot (a Kalman filter over the robot's own moves: [`super::field`],
//! docs/CONTROLLERS.md §3b); the controller tells the critic each move it executes
//! ([`Critic::moved`]). Touch stays the thesis' policy; range, with `range_alpha` > 0, judges
//! the move against the nearest filtered range beam ([`super::field::RangeTrack`]).
//!
//! A type with no sensors in the frame is always neutral. On the first frame after
//! (re-)initialisation there is no memory: [`Critic::judge`] returns `None`.
//!
//! Single-signal learners (ME, MERGe, Meeden) use [`Reinforcement::merged`]:
//! [`SignalMerge::Priority`] (default) takes touch if it is non-neutral, else range,
//! else light — the priority of Crill's selector; [`SignalMerge::Sum`] takes the sign of
//! the sum of the three. A neutral signal means *no learning step*.
//!
//! The critic only sees validated [`Inputs`] (finite, in `[0, 1]`), so none of this can
//! produce NaN. Its configuration is validated once by [`Critic::new`].

use core::fmt;

use protocol::{
    Combine, CriticConfig, CriticMode, FieldCritic, NO_MOVE, RobustCritic, SignalMerge,
};

use super::field::{self, FieldTrack};
use super::inputs::Inputs;
use super::state::{Loader, Persist, Saver};
use crate::math::count_u8;

/// A reinforcement signal.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Signal {
    /// The last move was bad.
    Punish,
    /// Nothing to say: no learning step.
    #[default]
    Neutral,
    /// The last move was good.
    Reward,
}

impl Signal {
    /// −1, 0 or +1 (the telemetry encoding).
    pub const fn as_i8(self) -> i8 {
        match self {
            Signal::Punish => -1,
            Signal::Neutral => 0,
            Signal::Reward => 1,
        }
    }

    /// The sign of `x` as a signal (0 and NaN → neutral).
    pub fn from_sign(x: i32) -> Signal {
        match x.signum() {
            -1 => Signal::Punish,
            1 => Signal::Reward,
            _ => Signal::Neutral,
        }
    }

    /// Whether this is [`Signal::Punish`].
    pub const fn is_punish(self) -> bool {
        matches!(self, Signal::Punish)
    }

    /// Whether this is [`Signal::Reward`].
    pub const fn is_reward(self) -> bool {
        matches!(self, Signal::Reward)
    }
}

/// The three sensor types, in the critic's (and Crill's module) order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SensorType {
    /// Bump sensors (Crill module 1, index 0).
    Touch,
    /// Range finders (Crill module 2, index 1).
    Range,
    /// Light sensors (Crill module 3, index 2).
    Light,
}

impl SensorType {
    /// All three, in order.
    pub const ALL: [SensorType; 3] = [SensorType::Touch, SensorType::Range, SensorType::Light];

    /// 0, 1, 2.
    pub const fn index(self) -> usize {
        self.code() as usize
    }

    /// [`SensorType::index`] as a byte: 0, 1, 2.
    pub const fn code(self) -> u8 {
        match self {
            SensorType::Touch => 0,
            SensorType::Range => 1,
            SensorType::Light => 2,
        }
    }

    /// `ALL[i]`, if `i < 3`.
    pub const fn from_index(i: usize) -> Option<SensorType> {
        match i {
            0 => Some(SensorType::Touch),
            1 => Some(SensorType::Range),
            2 => Some(SensorType::Light),
            _ => None,
        }
    }
}

/// One tick's verdict of the three policies.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct Reinforcement {
    /// Touch policy.
    pub touch: Signal,
    /// Range policy.
    pub range: Signal,
    /// Light policy.
    pub light: Signal,
}

impl Reinforcement {
    /// All neutral.
    pub const NEUTRAL: Reinforcement = Reinforcement {
        touch: Signal::Neutral,
        range: Signal::Neutral,
        light: Signal::Neutral,
    };

    /// The signal of one type.
    pub const fn get(&self, t: SensorType) -> Signal {
        match t {
            SensorType::Touch => self.touch,
            SensorType::Range => self.range,
            SensorType::Light => self.light,
        }
    }

    /// `[touch, range, light]`.
    pub const fn as_array(&self) -> [Signal; 3] {
        [self.touch, self.range, self.light]
    }

    /// The policy fig. 13's selector consults after verdict `r`: touch if touch
    /// punished, else range if range punished, else light (also with no verdict).
    pub fn selected(r: Option<&Reinforcement>) -> SensorType {
        match r {
            Some(r) if r.touch.is_punish() => SensorType::Touch,
            Some(r) if r.range.is_punish() => SensorType::Range,
            _ => SensorType::Light,
        }
    }

    /// The one signal for single-signal learners (see the module docs). `judge` is
    /// the policy [`SignalMerge::Selector`] reads (the selection after the previous
    /// tick's verdict, [`Reinforcement::selected`]); the other merges ignore it.
    pub fn merged(&self, merge: SignalMerge, judge: SensorType) -> Signal {
        match merge {
            SignalMerge::Selector => self.get(judge),
            SignalMerge::Priority => {
                if self.touch != Signal::Neutral {
                    self.touch
                } else if self.range != Signal::Neutral {
                    self.range
                } else {
                    self.light
                }
            }
            SignalMerge::Sum => Signal::from_sign(
                i32::from(self.touch.as_i8())
                    + i32::from(self.range.as_i8())
                    + i32::from(self.light.as_i8()),
            ),
        }
    }
}

/// A [`CriticConfig`] value that cannot be used.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CriticConfigError {
    /// `range_threshold` must be finite and in `[0, 1]`.
    RangeThreshold(f32),
    /// `light_deadband` must be finite and in `[0, 1]`.
    LightDeadband(f32),
    /// A robust filter weight (`robust.light_fast`, `light_slow`, `range_fast`,
    /// `range_slow`, named by the `&str`) must be finite and in `(0, 1]`.
    Filter(&'static str, f32),
    /// `robust.light_k` or `robust.range_k` (named) must be finite and in
    /// `[0, MAX_NOISE_K]`.
    NoiseK(&'static str, f32),
    /// `robust.noise_rate` must be finite and in `(0, 1]`.
    NoiseRate(f32),
    /// `robust.noise_floor` must be finite and in `[0, 1]`.
    NoiseFloor(f32),
    /// A [`FieldCritic`] value (named) is out of its range: `forget` in `(0, 1)`,
    /// `gradient_prior` and `noise_rate` in `(0, 1]`, `k`, `change_k`, `raw_k`, `blind_k` in
    /// `[0, 100]`, `baseline` in `[0, 1000]`, `range_alpha`, `gain_prior` and `heading_cos`
    /// in `[0, 1]`, `range_jump` in `(0, 1]`, `explore` in `[0, 1)`.
    Field(&'static str, f32),
    /// `field.moves[index]` is above [`NO_MOVE`] (index, value).
    FieldMove(usize, u8),
}

/// [`Critic::new`]'s checks of [`FieldCritic`] (every mode checks every part of the
/// configuration: a board refuses what it could not run if asked to).
fn check_field(c: &FieldCritic) -> Result<(), CriticConfigError> {
    if let Some((i, v)) = c.moves.iter().enumerate().find(|(_, v)| **v > NO_MOVE) {
        return Err(CriticConfigError::FieldMove(i, *v));
    }
    if !(c.forget.is_finite() && c.forget > 0.0 && c.forget < 1.0) {
        return Err(CriticConfigError::Field("forget", c.forget));
    }
    for (name, v) in [
        ("gradient_prior", c.gradient_prior),
        ("noise_rate", c.noise_rate),
    ] {
        if !(v.is_finite() && v > 0.0 && v <= 1.0) {
            return Err(CriticConfigError::Field(name, v));
        }
    }
    if !(c.baseline.is_finite() && (0.0..=MAX_BASELINE).contains(&c.baseline)) {
        return Err(CriticConfigError::Field("baseline", c.baseline));
    }
    for (name, v) in [
        ("range_alpha", c.range_alpha),
        ("gain_prior", c.gain_prior),
        ("heading_cos", c.heading_cos),
    ] {
        if !(v.is_finite() && (0.0..=1.0).contains(&v)) {
            return Err(CriticConfigError::Field(name, v));
        }
    }
    if !(c.range_jump.is_finite() && c.range_jump > 0.0 && c.range_jump <= 1.0) {
        return Err(CriticConfigError::Field("range_jump", c.range_jump));
    }
    if !(c.explore.is_finite() && c.explore >= 0.0 && c.explore < 1.0) {
        return Err(CriticConfigError::Field("explore", c.explore));
    }
    for (name, v) in [
        ("k", c.k),
        ("change_k", c.change_k),
        ("raw_k", c.raw_k),
        ("blind_k", c.blind_k),
    ] {
        if !(v.is_finite() && (0.0..=MAX_NOISE_K).contains(&v)) {
            return Err(CriticConfigError::Field(name, v));
        }
    }
    Ok(())
}

/// Largest accepted `field.baseline`.
pub const MAX_BASELINE: f32 = 1000.0;

/// Largest accepted `robust.light_k` / `robust.range_k`.
pub const MAX_NOISE_K: f32 = 100.0;

impl fmt::Display for CriticConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CriticConfigError::RangeThreshold(v) => {
                write!(f, "critic range_threshold {v} is not a number in [0, 1]")
            }
            CriticConfigError::LightDeadband(v) => {
                write!(f, "critic light_deadband {v} is not a number in [0, 1]")
            }
            CriticConfigError::Filter(name, v) => {
                write!(f, "critic robust {name} {v} is not a number in (0, 1]")
            }
            CriticConfigError::NoiseK(name, v) => {
                write!(
                    f,
                    "critic robust {name} {v} is not a number in [0, {MAX_NOISE_K}]"
                )
            }
            CriticConfigError::NoiseRate(v) => {
                write!(f, "critic robust noise_rate {v} is not a number in (0, 1]")
            }
            CriticConfigError::NoiseFloor(v) => {
                write!(f, "critic robust noise_floor {v} is not a number in [0, 1]")
            }
            CriticConfigError::Field(name, v) => {
                let range = match *name {
                    "forget" => "(0, 1)",
                    "gradient_prior" | "noise_rate" => "(0, 1]",
                    "range_alpha" | "gain_prior" | "heading_cos" => "[0, 1]",
                    "explore" => "[0, 1)",
                    "range_jump" => "(0, 1]",
                    "baseline" => "[0, 1000]",
                    _ => "[0, 100]",
                };
                write!(f, "critic field {name} {v} is not a number in {range}")
            }
            CriticConfigError::FieldMove(i, v) => write!(
                f,
                "critic field moves[{i}] = {v} is no compass octant (0 to 7, or {NO_MOVE} for no move)"
            ),
        }
    }
}

impl core::error::Error for CriticConfigError {}

/// `combine` of `xs` (finite values), `None` if `xs` is empty.
pub fn combine(how: Combine, xs: &[f32]) -> Option<f32> {
    let (first, rest) = xs.split_first()?;
    let mut acc = *first;
    match how {
        Combine::Max => rest.iter().for_each(|x| acc = acc.max(*x)),
        Combine::Min => rest.iter().for_each(|x| acc = acc.min(*x)),
        Combine::Sum | Combine::Mean => rest.iter().for_each(|x| acc += *x),
    }
    if how == Combine::Mean {
        // `xs` is not empty, so the divisor is at least 1. The cast cannot panic; it is
        // exact up to 2^24 readings, and the critic's are one sensor type's (at most
        // `protocol::MAX_RANGE` = 12).
        #[allow(clippy::cast_precision_loss)]
        let n = xs.len() as f32;
        acc /= n;
    }
    Some(acc)
}

/// What the critic remembers of the previous frame.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Memory {
    /// A previous frame exists.
    valid: bool,
    /// It had a contact.
    contact: bool,
    /// Its combined range reading, if it had range sensors.
    range: Option<f32>,
    /// Its combined light reading, if it had light sensors.
    light: Option<f32>,
    /// The policy fig. 13's selector picks after the previous verdict
    /// ([`Reinforcement::selected`]): what [`SignalMerge::Selector`] reads next.
    selected: SensorType,
    /// [`CriticMode::Robust`]: the range reading's filter and noise estimate.
    range_track: Track,
    /// [`CriticMode::Robust`]: the light reading's filter and noise estimate.
    light_track: Track,
    /// [`CriticMode::Robust`]: tick-to-tick changes seen so far (saturating at
    /// [`MAX_SAMPLES`]): the noise estimate is their plain mean until `1/noise_rate`.
    samples: u16,
    /// The motor code executed since this frame ([`Critic::moved`]), if told.
    action: Option<u8>,
}

/// Where the sample count of the robust critic stops.
pub const MAX_SAMPLES: u16 = u16::MAX;

impl Memory {
    const EMPTY: Memory = Memory {
        valid: false,
        contact: false,
        range: None,
        light: None,
        selected: SensorType::Light,
        range_track: Track::ZERO,
        light_track: Track::ZERO,
        samples: 0,
        action: None,
    };
}

impl Default for Memory {
    fn default() -> Memory {
        Memory::EMPTY
    }
}

/// What [`CriticMode::Robust`] keeps of one combined reading (range or light).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Track {
    /// The reading through the fast low-pass filter (weight `fast` on the newest).
    fast: f32,
    /// The reading through the slow low-pass filter (weight `slow` on the newest).
    slow: f32,
    /// The running mean of the absolute tick-to-tick change of the raw reading: the
    /// on-line noise scale.
    noise: f32,
}

/// One policy's robust parameters, as [`Track::step`] uses them.
#[derive(Debug, Clone, Copy, PartialEq)]
struct TrackParams {
    /// Weight of the newest reading in the fast filter.
    fast: f32,
    /// Weight of the newest reading in the slow filter.
    slow: f32,
    /// `k² · (π/4) · V`: the squared deadband per squared mean absolute change (see
    /// [`noise_variance_ratio`]).
    scale: f32,
}

impl TrackParams {
    fn new(fast: f32, slow: f32, k: f32) -> TrackParams {
        TrackParams {
            fast,
            slow,
            scale: k * k * (core::f32::consts::PI / 4.0) * noise_variance_ratio(fast, slow),
        }
    }
}

/// `Var(fast_t − slow_{t−1}) / σ²` when the reading is white noise of variance `σ²`
/// (`fast`, `slow` the filters' weights on the newest reading, in `(0, 1]`): the EMA
/// of weight `a` has variance `a / (2 − a)`, and the covariance of `fast_t` with
/// `slow_{t−1}` is `f·s·(1 − f) / (1 − (1 − f)(1 − s))`. 2 for `fast = slow = 1`
/// (a raw tick-to-tick difference), → 1 for `fast = 1`, `slow → 0`.
pub fn noise_variance_ratio(fast: f32, slow: f32) -> f32 {
    let (f, s) = (fast, slow);
    // `f, s` in (0, 1]: `2 − f ≥ 1`, `2 − s ≥ 1`, and `f + s − f·s = 1 − (1−f)(1−s)`
    // ≥ max(f, s) > 0, so no divisor is zero.
    let cov = f * s * (1.0 - f) / (f + s - f * s);
    (f / (2.0 - f) + s / (2.0 - s) - 2.0 * cov).max(0.0)
}

impl Track {
    const ZERO: Track = Track {
        fast: 0.0,
        slow: 0.0,
        noise: 0.0,
    };

    /// A track starting at `reading` (no change seen yet).
    const fn start(reading: Option<f32>) -> Track {
        match reading {
            Some(x) => Track {
                fast: x,
                slow: x,
                noise: 0.0,
            },
            None => Track::ZERO,
        }
    }

    /// Takes the new raw reading `now` (the previous raw one was `before`): updates the
    /// noise estimate with rate `rate` and the filters, and judges `fast_t − slow_{t−1}`
    /// against the deadband `max(floor, k·σ̂)` (compared squared: no square root).
    /// Filtered values stay within the hull of the readings, the noise estimate within
    /// that of their differences, so everything is finite for finite readings.
    fn step(&mut self, before: f32, now: f32, rate: f32, p: &TrackParams, floor: f32) -> Signal {
        let change = (now - before).abs();
        self.noise += rate * (change - self.noise);
        let past = self.slow;
        self.fast += p.fast * (now - self.fast);
        self.slow += p.slow * (now - self.slow);
        let delta = self.fast - past;
        let deadband_sq = (p.scale * self.noise * self.noise).max(floor * floor);
        if delta * delta <= deadband_sq {
            Signal::Neutral
        } else {
            Signal::from_sign(i32::from(delta > 0.0) - i32::from(delta < 0.0))
        }
    }
}

/// [`CriticMode::Field`]'s state: the light field estimate and the filtered range beams.
#[derive(Debug, Clone, Copy, PartialEq)]
struct FieldState {
    light: FieldTrack,
    range: field::RangeTrack,
}

impl FieldState {
    const ZERO: FieldState = FieldState {
        light: FieldTrack::ZERO,
        range: field::RangeTrack::ZERO,
    };
}

/// The critic (see the module docs). Size: [`Critic::STATE_BYTES`].
#[derive(Debug, Clone, PartialEq)]
pub struct Critic {
    cfg: CriticConfig,
    /// [`CriticMode::Robust`]: the range policy's filters and deadband scale.
    range_params: TrackParams,
    /// [`CriticMode::Robust`]: the light policy's.
    light_params: TrackParams,
    memory: Memory,
    /// [`CriticMode::Field`]'s estimates, kept out of `memory` (which `judge` copies
    /// every tick) and updated in place.
    field: FieldState,
}

impl Critic {
    /// `size_of::<Critic>()`.
    pub const STATE_BYTES: usize = core::mem::size_of::<Critic>();

    /// A critic with no memory.
    ///
    /// # Errors
    /// [`CriticConfigError`] naming the first unusable value. After this succeeds,
    /// nothing the critic does can fail or panic.
    pub fn new(cfg: &CriticConfig) -> Result<Critic, CriticConfigError> {
        let t = cfg.range_threshold;
        if !(t.is_finite() && (0.0..=1.0).contains(&t)) {
            return Err(CriticConfigError::RangeThreshold(t));
        }
        let d = cfg.light_deadband;
        if !(d.is_finite() && (0.0..=1.0).contains(&d)) {
            return Err(CriticConfigError::LightDeadband(d));
        }
        let r = &cfg.robust;
        let unit_open = |x: f32| x.is_finite() && x > 0.0 && x <= 1.0;
        for (name, v) in [
            ("light_fast", r.light_fast),
            ("light_slow", r.light_slow),
            ("range_fast", r.range_fast),
            ("range_slow", r.range_slow),
        ] {
            if !unit_open(v) {
                return Err(CriticConfigError::Filter(name, v));
            }
        }
        for (name, v) in [("light_k", r.light_k), ("range_k", r.range_k)] {
            if !(v.is_finite() && (0.0..=MAX_NOISE_K).contains(&v)) {
                return Err(CriticConfigError::NoiseK(name, v));
            }
        }
        if !unit_open(r.noise_rate) {
            return Err(CriticConfigError::NoiseRate(r.noise_rate));
        }
        if !(r.noise_floor.is_finite() && (0.0..=1.0).contains(&r.noise_floor)) {
            return Err(CriticConfigError::NoiseFloor(r.noise_floor));
        }
        check_field(&cfg.field)?;
        Ok(Critic {
            cfg: *cfg,
            range_params: TrackParams::new(r.range_fast, r.range_slow, r.range_k),
            light_params: TrackParams::new(r.light_fast, r.light_slow, r.light_k),
            memory: Memory::default(),
            field: FieldState::ZERO,
        })
    }

    /// A placeholder critic, every field zero (a valid configuration, no memory), for
    /// building a controller in place: its `init` replaces it with [`Critic::new`]'s.
    pub(crate) const ZERO: Critic = Critic {
        cfg: CriticConfig {
            light_combine: Combine::Max,
            range_combine: Combine::Max,
            range_threshold: 0.0,
            light_deadband: 0.0,
            merge: SignalMerge::Priority,
            mode: CriticMode::Thesis,
            robust: RobustCritic {
                light_fast: 0.0,
                light_slow: 0.0,
                light_k: 0.0,
                range_fast: 0.0,
                range_slow: 0.0,
                range_k: 0.0,
                noise_rate: 0.0,
                noise_floor: 0.0,
            },
            field: FieldCritic {
                moves: [0; 8],
                forget: 0.0,
                gradient_prior: 0.0,
                k: 0.0,
                change_k: 0.0,
                raw_k: 0.0,
                noise_rate: 0.0,
                baseline: 0.0,
                range_alpha: 0.0,
                range_jump: 0.0,
                explore: 0.0,
                blind_k: 0.0,
                gain_prior: 0.0,
                heading_cos: 0.0,
            },
        },
        range_params: TrackParams {
            fast: 0.0,
            slow: 0.0,
            scale: 0.0,
        },
        light_params: TrackParams {
            fast: 0.0,
            slow: 0.0,
            scale: 0.0,
        },
        memory: Memory {
            selected: SensorType::Touch,
            ..Memory::EMPTY
        },
        field: FieldState::ZERO,
    };

    /// The configuration in use.
    pub const fn config(&self) -> &CriticConfig {
        &self.cfg
    }

    /// Forgets the previous frame (the next `judge` returns `None`).
    pub fn reset(&mut self) {
        self.memory = Memory::default();
        self.field = FieldState::ZERO;
    }

    /// Whether the critic has a previous frame to compare with.
    pub const fn has_memory(&self) -> bool {
        self.memory.valid
    }

    /// Judges the move that led from the remembered frame to `now`, then remembers
    /// `now`. `None` on the first frame (nothing to compare with).
    pub fn judge(&mut self, now: &Inputs) -> Option<Reinforcement> {
        let contact = now.any_contact();
        let range = combine(self.cfg.range_combine, now.range());
        let light = combine(self.cfg.light_combine, now.light());
        let prev = self.memory;
        let mut next = Memory {
            valid: true,
            contact,
            range,
            light,
            ..prev
        };
        let verdict = if !prev.valid {
            if self.cfg.mode == CriticMode::Robust {
                next.range_track = Track::start(range);
                next.light_track = Track::start(light);
            }
            if self.cfg.mode == CriticMode::Field {
                self.field = FieldState::ZERO;
                self.field
                    .light
                    .step(&self.cfg.field, None, now.light(), [false; 4]);
            }
            next.samples = 0;
            None
        } else {
            let (range_signal, light_signal) = match self.cfg.mode {
                CriticMode::Thesis => (
                    range_policy(prev.range, range, self.cfg.range_threshold),
                    light_policy(prev.light, light, self.cfg.light_deadband),
                ),
                CriticMode::Robust => self.robust_policies(&prev, &mut next),
                CriticMode::Field => {
                    // A move translates the robot by its code's unit displacement unless
                    // there is a contact now (a blocked move).
                    let delta = match prev.action {
                        Some(code) if !contact => field::displacement(&self.cfg.field.moves, code),
                        _ => None,
                    };
                    let f = &self.cfg.field;
                    let threshold = self.cfg.range_threshold;
                    let range_signal = self
                        .field
                        .range
                        .step(f, delta, now.range(), threshold)
                        .map_or_else(
                            || range_policy(prev.range, range, threshold),
                            Signal::from_sign,
                        );
                    // The light reading is the mean of the sensors (the field at the robot's
                    // centre; a maximum would jump between sensors whose gains differ).
                    let near = self.field.range.near(threshold);
                    let light_signal =
                        Signal::from_sign(self.field.light.step(f, delta, now.light(), near));
                    (range_signal, light_signal)
                }
            };
            Some(Reinforcement {
                touch: touch_policy(prev.contact, contact),
                range: range_signal,
                light: light_signal,
            })
        };
        next.selected = Reinforcement::selected(verdict.as_ref());
        next.action = None;
        self.memory = next;
        verdict
    }

    /// Tells the critic the motor code the robot executes after the frame it judged
    /// last: the move the next [`Critic::judge`] judges. [`CriticMode::Field`] needs it
    /// (its odometry); the other modes ignore it. A judge without a `moved` before it
    /// treats the move as unknown (neutral light verdict, the estimate not shifted).
    pub fn moved(&mut self, motor: u8) {
        self.memory.action = Some(motor);
    }

    /// [`CriticMode::Robust`]'s range and light verdicts on the move from `prev` to
    /// `next` (whose readings are the new ones); updates `next`'s tracks and count.
    fn robust_policies(&self, prev: &Memory, next: &mut Memory) -> (Signal, Signal) {
        let cfg = &self.cfg.robust;
        next.samples = prev.samples.saturating_add(1); // saturates at MAX_SAMPLES = u16::MAX
        // Warm-up: a plain mean of the changes seen until it is as slow as `noise_rate`.
        // `samples` ≥ 1 here, so the division is by at least 1 (and exact).
        let rate = cfg.noise_rate.max(1.0 / f32::from(next.samples));
        let floor = cfg.noise_floor;
        let range = match (prev.range, next.range) {
            (Some(b), Some(n)) => {
                let before = prev.range_track.slow;
                let verdict = next.range_track.step(b, n, rate, &self.range_params, floor);
                // The zone test on the filtered readings: noise near the threshold does
                // not switch the policy on and off.
                let threshold = self.cfg.range_threshold;
                if before >= threshold && next.range_track.fast >= threshold {
                    Signal::Neutral
                } else {
                    verdict
                }
            }
            _ => Signal::Neutral,
        };
        let light = match (prev.light, next.light) {
            (Some(b), Some(n)) => next.light_track.step(b, n, rate, &self.light_params, floor),
            _ => Signal::Neutral,
        };
        (range, light)
    }

    /// [`Critic::judge`], and the verdict merged into the one signal of the configured
    /// [`SignalMerge`] (neutral on the first frame). [`SignalMerge::Selector`] reads the
    /// policy selected after the *previous* verdict, as fig. 13 picks the module whose
    /// critic judges the next move.
    pub fn judge_signal(&mut self, now: &Inputs) -> (Option<Reinforcement>, Signal) {
        let judge = self.memory.selected;
        let verdict = self.judge(now);
        let signal = verdict.map_or(Signal::Neutral, |r| r.merged(self.cfg.merge, judge));
        (verdict, signal)
    }
}

/// Touch: punish a contact, reward the first contact-free tick after one.
pub fn touch_policy(before: bool, now: bool) -> Signal {
    match (before, now) {
        (_, true) => Signal::Punish,
        (true, false) => Signal::Reward,
        (false, false) => Signal::Neutral,
    }
}

/// Range: within the threshold (at either tick), closer punishes, further rewards.
pub fn range_policy(before: Option<f32>, now: Option<f32>, threshold: f32) -> Signal {
    let (Some(b), Some(n)) = (before, now) else {
        return Signal::Neutral;
    };
    if b >= threshold && n >= threshold {
        return Signal::Neutral;
    }
    if n < b {
        Signal::Punish
    } else if n > b {
        Signal::Reward
    } else {
        Signal::Neutral
    }
}

/// Light: a rise beyond the deadband rewards, a fall beyond it punishes.
pub fn light_policy(before: Option<f32>, now: Option<f32>, deadband: f32) -> Signal {
    let (Some(b), Some(n)) = (before, now) else {
        return Signal::Neutral;
    };
    let delta = n - b;
    if delta > deadband {
        Signal::Reward
    } else if delta < -deadband {
        Signal::Punish
    } else {
        Signal::Neutral
    }
}

/// Checkpoint: 10 words — flags (bit 0 valid, 1 contact, 2 has range, 3 has light,
/// bits 4–5 the selected policy's index 0..=2), the combined range and light readings
/// (0.0 when absent); then [`CriticMode::Robust`]'s state (all 0 under
/// [`CriticMode::Thesis`]): the range reading's fast and slow filtered values and
/// noise estimate, the light reading's, and the sample count. The configuration is not state: it comes
/// with the `Hello` of the run.
impl Persist for Critic {
    const WORDS: u32 = 10 + FIELD_WORDS;

    fn save(&self, s: &mut Saver<'_>) {
        let m = &self.memory;
        let flags = u32::from(m.valid)
            | u32::from(m.contact) << 1
            | u32::from(m.range.is_some()) << 2
            | u32::from(m.light.is_some()) << 3
            | u32::from(m.selected.code()) << 4;
        s.u32(flags);
        s.f32(m.range.unwrap_or(0.0));
        s.f32(m.light.unwrap_or(0.0));
        for t in [&m.range_track, &m.light_track] {
            s.f32(t.fast);
            s.f32(t.slow);
            s.f32(t.noise);
        }
        s.u32(u32::from(m.samples));
        save_field(s, &self.field.light, &self.field.range, m.action);
    }

    fn load(&mut self, l: &mut Loader<'_>) {
        let m = &mut self.memory;
        let mut flags = u32::from(m.valid)
            | u32::from(m.contact) << 1
            | u32::from(m.range.is_some()) << 2
            | u32::from(m.light.is_some()) << 3
            | u32::from(m.selected.code()) << 4;
        // Bits 4–5 = 3 is not a policy: refused like any other out-of-range word.
        l.u32_at_most(&mut flags, 0x2F);
        let mut range = m.range.unwrap_or(0.0);
        let mut light = m.light.unwrap_or(0.0);
        // Combined readings: `Sum` of up to MAX_RANGE values in [0, 1]. Filtered values
        // lie between readings, noise estimates between differences of readings: the
        // same bounds.
        let range_max = f32::from(const { count_u8(protocol::MAX_RANGE) });
        let light_max = f32::from(const { count_u8(protocol::MAX_LIGHT) });
        l.f32_in(&mut range, 0.0, range_max);
        l.f32_in(&mut light, 0.0, light_max);
        for (t, max) in [
            (&mut m.range_track, range_max),
            (&mut m.light_track, light_max),
        ] {
            l.f32_in(&mut t.fast, 0.0, max);
            l.f32_in(&mut t.slow, 0.0, max);
            l.f32_in(&mut t.noise, 0.0, max);
        }
        let mut samples = u32::from(m.samples);
        l.u32_at_most(&mut samples, u32::from(MAX_SAMPLES));
        m.samples = u16::try_from(samples).unwrap_or(MAX_SAMPLES);
        m.valid = flags & 1 != 0;
        m.contact = flags & 2 != 0;
        m.range = (flags & 4 != 0).then_some(range);
        m.light = (flags & 8 != 0).then_some(light);
        m.selected = SensorType::from_index((flags >> 4) as usize & 3).unwrap_or(SensorType::Light);
        load_field(
            l,
            &mut self.field.light,
            &mut self.field.range,
            &mut m.action,
        );
    }
}

/// Checkpoint words of [`CriticMode::Field`]'s state (all 0 in the other modes): the
/// estimate `a, g_east, g_north, b_east, b_north` ([`field::STATES`]), the covariance's
/// 25 words (row by row), the noise scale, the
/// previous reading, then one word: samples (bits 0–15), started (16), an action
/// known (17), the range beams started (18), the action (24–31); then the four filtered
/// range beams; then where the robot is relative to its recent place (east, north).
#[allow(clippy::cast_possible_truncation)] // 5 + 25 + 9 words
const FIELD_WORDS: u32 = (field::STATES + field::STATES * field::STATES) as u32 + 9;

/// Largest magnitude a field estimate word may have in a checkpoint: far beyond what
/// readings in `[0, 1]` produce, small enough that every product stays finite.
const FIELD_WORD_MAX: f32 = 1.0e6;

fn save_field(s: &mut Saver<'_>, t: &FieldTrack, r: &field::RangeTrack, action: Option<u8>) {
    for v in t.theta.iter().chain(t.p.iter().flatten()) {
        s.f32(*v);
    }
    s.f32(t.noise);
    s.f32(t.prev);
    let word = u32::from(t.samples)
        | u32::from(t.started) << 16
        | u32::from(action.is_some()) << 17
        | u32::from(r.started) << 18
        | u32::from(action.unwrap_or(0)) << 24;
    s.u32(word);
    for b in &r.beams {
        s.f32(*b);
    }
    for h in &t.home {
        s.f32(*h);
    }
}

fn load_field(
    l: &mut Loader<'_>,
    t: &mut FieldTrack,
    r: &mut field::RangeTrack,
    action: &mut Option<u8>,
) {
    for v in t.theta.iter_mut().chain(t.p.iter_mut().flatten()) {
        l.f32_in(v, -FIELD_WORD_MAX, FIELD_WORD_MAX);
    }
    l.f32_in(&mut t.noise, 0.0, 1.0);
    l.f32_in(&mut t.prev, 0.0, 1.0);
    let mut word = u32::from(t.samples)
        | u32::from(t.started) << 16
        | u32::from(action.is_some()) << 17
        | u32::from(r.started) << 18
        | u32::from(action.unwrap_or(0)) << 24;
    // Bits 19–23 are unused: a word with any of them set is refused.
    l.u32_within_mask(&mut word, 0xFF07_FFFF);
    t.samples = u16::try_from(word & 0xFFFF).unwrap_or(u16::MAX);
    t.started = word & (1 << 16) != 0;
    *action = (word & (1 << 17) != 0).then(|| u8::try_from(word >> 24).unwrap_or(0));
    r.started = word & (1 << 18) != 0;
    for b in &mut r.beams {
        l.f32_in(b, 0.0, 1.0);
    }
    for h in &mut t.home {
        l.f32_in(h, -FIELD_WORD_MAX, FIELD_WORD_MAX);
    }
}

#[cfg(test)]
#[allow(clippy::cast_precision_loss)] // test statistics over small counts
mod tests {
    use super::*;
    use crate::controllers::SensorShape;
    use crate::controllers::state::{read_words, write_words};

    fn frame(bump: [bool; 4], range: [f32; 4], light: [f32; 4]) -> Inputs {
        Inputs::new(SensorShape::CRILL, &bump, &range, &light, &[])
            .unwrap()
            .0
    }

    const FREE: [bool; 4] = [false; 4];
    const FAR: [f32; 4] = [1.0; 4];

    fn critic() -> Critic {
        Critic::new(&CriticConfig::default()).unwrap()
    }

    #[test]
    fn first_frame_has_no_verdict() {
        let mut c = critic();
        assert_eq!(c.judge(&frame(FREE, FAR, [0.1; 4])), None);
        assert!(c.has_memory());
        assert!(c.judge(&frame(FREE, FAR, [0.1; 4])).is_some());
        c.reset();
        assert_eq!(c.judge(&frame(FREE, FAR, [0.1; 4])), None);
    }

    #[test]
    fn touch_punishes_contact_and_rewards_the_first_free_tick() {
        let mut c = critic();
        c.judge(&frame(FREE, FAR, [0.0; 4]));
        let hit = [false, true, false, false];
        assert_eq!(
            c.judge(&frame(hit, FAR, [0.0; 4])).unwrap().touch,
            Signal::Punish
        );
        assert_eq!(
            c.judge(&frame(hit, FAR, [0.0; 4])).unwrap().touch,
            Signal::Punish
        );
        assert_eq!(
            c.judge(&frame(FREE, FAR, [0.0; 4])).unwrap().touch,
            Signal::Reward
        );
        assert_eq!(
            c.judge(&frame(FREE, FAR, [0.0; 4])).unwrap().touch,
            Signal::Neutral
        );
    }

    #[test]
    fn range_uses_the_nearest_reading_within_the_threshold() {
        let mut c = critic();
        c.judge(&frame(FREE, [0.9, 0.3, 1.0, 1.0], [0.0; 4]));
        // Nearest 0.3 → 0.28: closer but both outside 0.25 → neutral.
        assert_eq!(
            c.judge(&frame(FREE, [0.9, 0.28, 1.0, 1.0], [0.0; 4]))
                .unwrap()
                .range,
            Signal::Neutral
        );
        // 0.28 → 0.2: crosses into the threshold while closing in → punish.
        assert_eq!(
            c.judge(&frame(FREE, [0.2, 0.9, 1.0, 1.0], [0.0; 4]))
                .unwrap()
                .range,
            Signal::Punish
        );
        // 0.2 → 0.24: further → reward.
        assert_eq!(
            c.judge(&frame(FREE, [0.24, 0.9, 1.0, 1.0], [0.0; 4]))
                .unwrap()
                .range,
            Signal::Reward
        );
        // 0.24 → 0.24: unchanged → neutral.
        assert_eq!(
            c.judge(&frame(FREE, [0.9, 0.24, 1.0, 1.0], [0.0; 4]))
                .unwrap()
                .range,
            Signal::Neutral
        );
        // 0.24 → 0.5: leaving the threshold is still moving away → reward.
        assert_eq!(
            c.judge(&frame(FREE, [0.5, 0.9, 1.0, 1.0], [0.0; 4]))
                .unwrap()
                .range,
            Signal::Reward
        );
    }

    #[test]
    fn light_follows_the_brightest_sensor_with_a_deadband() {
        let cfg = CriticConfig {
            light_deadband: 0.01,
            ..CriticConfig::default()
        };
        let mut c = Critic::new(&cfg).unwrap();
        c.judge(&frame(FREE, FAR, [0.1, 0.5, 0.2, 0.0]));
        // Max 0.5 → 0.6 (another sensor) → reward.
        assert_eq!(
            c.judge(&frame(FREE, FAR, [0.6, 0.1, 0.0, 0.0]))
                .unwrap()
                .light,
            Signal::Reward
        );
        // 0.6 → 0.595: within the deadband → neutral.
        assert_eq!(
            c.judge(&frame(FREE, FAR, [0.595, 0.1, 0.0, 0.0]))
                .unwrap()
                .light,
            Signal::Neutral
        );
        // 0.595 → 0.3 → punish.
        assert_eq!(
            c.judge(&frame(FREE, FAR, [0.3, 0.1, 0.0, 0.0]))
                .unwrap()
                .light,
            Signal::Punish
        );
    }

    #[test]
    fn combine_rules() {
        let xs = [0.2, 0.8, 0.5];
        assert_eq!(combine(Combine::Max, &xs), Some(0.8));
        assert_eq!(combine(Combine::Min, &xs), Some(0.2));
        assert_eq!(combine(Combine::Sum, &xs), Some(0.2 + 0.8 + 0.5));
        assert!((combine(Combine::Mean, &xs).unwrap() - 0.5).abs() < 1e-6);
        assert_eq!(combine(Combine::Max, &[]), None);
    }

    #[test]
    fn types_without_sensors_are_neutral() {
        let shape = SensorShape {
            bump: 2,
            range: 0,
            light: 0,
            extra: 0,
        };
        let mut c = critic();
        let a = Inputs::new(shape, &[false, false], &[], &[], &[])
            .unwrap()
            .0;
        c.judge(&a);
        let r = c.judge(&a).unwrap();
        assert_eq!(r, Reinforcement::NEUTRAL);
    }

    #[test]
    fn merge_priority_and_sum() {
        use Signal::*;
        let r = Reinforcement {
            touch: Neutral,
            range: Punish,
            light: Reward,
        };
        assert_eq!(r.merged(SignalMerge::Priority, SensorType::Light), Punish);
        assert_eq!(r.merged(SignalMerge::Sum, SensorType::Light), Neutral);
        let r = Reinforcement {
            touch: Reward,
            range: Punish,
            light: Reward,
        };
        assert_eq!(r.merged(SignalMerge::Priority, SensorType::Light), Reward);
        assert_eq!(r.merged(SignalMerge::Sum, SensorType::Light), Reward);
        let r = Reinforcement {
            touch: Neutral,
            range: Neutral,
            light: Punish,
        };
        assert_eq!(r.merged(SignalMerge::Priority, SensorType::Light), Punish);
        assert_eq!(
            Reinforcement::NEUTRAL.merged(SignalMerge::Priority, SensorType::Light),
            Neutral
        );
    }

    #[test]
    fn bad_config_is_refused_with_the_value() {
        let mut cfg = CriticConfig {
            range_threshold: f32::NAN,
            ..CriticConfig::default()
        };
        assert!(matches!(
            Critic::new(&cfg),
            Err(CriticConfigError::RangeThreshold(v)) if v.is_nan()
        ));
        cfg.range_threshold = 0.25;
        cfg.light_deadband = -0.1;
        assert_eq!(
            Critic::new(&cfg),
            Err(CriticConfigError::LightDeadband(-0.1))
        );
    }

    #[test]
    fn memory_checkpoint_round_trip_continues_identically() {
        let mut a = critic();
        a.judge(&frame([true, false, false, false], [0.1; 4], [0.4; 4]));
        let mut words = [0u32; 10];
        read_words(&a, 0, &mut words);
        let mut b = critic();
        write_words(&mut b, 0, &words).unwrap();
        assert_eq!(a, b);
        let next = frame(FREE, [0.2; 4], [0.3; 4]);
        assert_eq!(a.judge(&next), b.judge(&next));
        // Bits 4–5 = 3 name no policy.
        assert_eq!(
            write_words(&mut b, 0, &[0x30, 0, 0, 0, 0, 0, 0, 0, 0, 0]),
            Err(crate::controllers::state::StateError::InvalidWord { index: 0 })
        );
    }

    #[test]
    fn selector_merge_reads_the_policy_picked_after_the_previous_verdict() {
        let cfg = CriticConfig {
            merge: SignalMerge::Selector,
            ..CriticConfig::default()
        };
        let mut c = Critic::new(&cfg).unwrap();
        let near = [0.1; 4];
        // First frame: no verdict, neutral.
        assert_eq!(
            c.judge_signal(&frame(FREE, [0.2; 4], [0.4; 4])).1,
            Signal::Neutral
        );
        // Closer to a wall and brighter: range punishes, but the move is judged by
        // light (nothing was punished before it) → reward.
        let (r, sig) = c.judge_signal(&frame(FREE, near, [0.5; 4]));
        assert_eq!(r.unwrap().range, Signal::Punish);
        assert_eq!(sig, Signal::Reward);
        // Away from the wall and darker: light punishes, but after a range punishment
        // range judges → reward.
        let (r, sig) = c.judge_signal(&frame(FREE, [0.2; 4], [0.4; 4]));
        assert_eq!(r.unwrap().light, Signal::Punish);
        assert_eq!(sig, Signal::Reward);
        // A contact is judged by light (neutral: unchanged), the next tick by touch.
        assert_eq!(
            c.judge_signal(&frame([true, false, false, false], [0.2; 4], [0.4; 4]))
                .1,
            Signal::Neutral
        );
        assert_eq!(
            c.judge_signal(&frame([true, false, false, false], [0.2; 4], [0.4; 4]))
                .1,
            Signal::Punish
        );
        // Free again, though darker: judged by touch (moving away from a collision).
        assert_eq!(
            c.judge_signal(&frame(FREE, [0.2; 4], [0.3; 4])).1,
            Signal::Reward
        );
        // The selection survives a checkpoint.
        let mut words = [0u32; 10];
        read_words(&c, 0, &mut words);
        let mut d = Critic::new(&cfg).unwrap();
        write_words(&mut d, 0, &words).unwrap();
        assert_eq!(c, d);
        // Reset forgets it.
        c.reset();
        assert_eq!(c, Critic::new(&cfg).unwrap());
    }

    /// Deterministic, roughly Gaussian noise (sum of 12 uniforms − 6), σ ≈ 1.
    struct Noise(u64);

    impl Noise {
        fn next(&mut self) -> f32 {
            let mut acc = 0.0f32;
            for _ in 0..12 {
                self.0 ^= self.0 << 13;
                self.0 ^= self.0 >> 7;
                self.0 ^= self.0 << 17;
                acc += (self.0 >> 40) as f32 / (1u64 << 24) as f32;
            }
            acc - 6.0
        }
    }

    fn robust() -> CriticConfig {
        CriticConfig {
            mode: CriticMode::Robust,
            ..CriticConfig::default()
        }
    }

    /// Light readings `level(t) + σ·noise` (clamped to [0, 1]) for `ticks` ticks, on
    /// all four light sensors: the counts of (punish, neutral, reward) light verdicts.
    fn light_verdicts(
        cfg: &CriticConfig,
        ticks: usize,
        sigma: f32,
        level: impl Fn(usize) -> f32,
    ) -> (usize, usize, usize) {
        let mut c = Critic::new(cfg).unwrap();
        let mut noise = Noise(0x9e37_79b9_7f4a_7c15);
        let mut counts = (0, 0, 0);
        for t in 0..ticks {
            let mut light = [0.0f32; 4];
            for x in light.iter_mut() {
                *x = (level(t) + sigma * noise.next()).clamp(0.0, 1.0);
            }
            match c.judge(&frame(FREE, FAR, light)).map(|r| r.light) {
                Some(Signal::Punish) => counts.0 += 1,
                Some(Signal::Neutral) => counts.1 += 1,
                Some(Signal::Reward) => counts.2 += 1,
                None => {}
            }
        }
        counts
    }

    #[test]
    fn robust_critic_is_near_neutral_on_noise_alone() {
        // Far from a light: a constant 0.04 under σ 0.02 (the case of issue 14, where
        // the thesis critic punishes about half the ticks).
        let (p, n, r) = light_verdicts(&robust(), 5000, 0.02, |_| 0.04);
        let thesis = light_verdicts(&CriticConfig::default(), 5000, 0.02, |_| 0.04);
        assert!(thesis.0 > 2000 && thesis.2 > 2000, "thesis: {thesis:?}");
        // Non-neutral at most as often as noise exceeds k = 1 standard deviation
        // (32 % for a Gaussian), with slack for the estimate; balanced.
        assert!(p + r < 5000 * 2 / 5, "{p} punish, {n} neutral, {r} reward");
        assert!(
            p.abs_diff(r) < 5000 / 20,
            "unbalanced: {p} punish, {r} reward"
        );
        // With k = 2 the noise is almost always within the deadband.
        let mut cfg = robust();
        cfg.robust.light_k = 2.0;
        let (p, n, r) = light_verdicts(&cfg, 5000, 0.02, |_| 0.04);
        assert!(p + r < 5000 / 10, "{p} punish, {n} neutral, {r} reward");
    }

    #[test]
    fn robust_critic_rewards_a_real_approach_to_a_light() {
        // Inverse-square light (K = 400) while the robot closes in one unit per tick
        // from 60 to 22 units, under σ 0.005: the change per tick (0.0037 at 60
        // units, 0.07 at 22) against a tick-to-tick noise of 0.007.
        let level = |t: usize| 400.0 / (60.0 - t as f32).powi(2);
        let (p, _, r) = light_verdicts(&robust(), 38, 0.005, level);
        assert!(r > 3 * p && r >= 15, "{p} punish, {r} reward");
        // And moving away is punished.
        let away = |t: usize| 400.0 / (22.0 + t as f32).powi(2);
        let (p, _, r) = light_verdicts(&robust(), 38, 0.005, away);
        assert!(p > 3 * r && p >= 15, "{p} punish, {r} reward");
    }

    #[test]
    fn robust_range_defaults_judge_like_the_thesis() {
        // range_fast = range_slow = 1, range_k = 0: the thesis' range policy.
        let mut a = critic();
        let mut b = Critic::new(&robust()).unwrap();
        let mut noise = Noise(7);
        for _ in 0..2000 {
            let mut range = [0.0f32; 4];
            for x in range.iter_mut() {
                *x = (0.2 + 0.05 * noise.next()).clamp(0.0, 1.0);
            }
            let f = frame(FREE, range, [0.1; 4]);
            let (ra, rb) = (a.judge(&f), b.judge(&f));
            assert_eq!(ra.map(|r| r.range), rb.map(|r| r.range));
        }
    }

    #[test]
    fn robust_state_checkpoint_round_trip_continues_identically() {
        let cfg = robust();
        let mut a = Critic::new(&cfg).unwrap();
        let mut noise = Noise(3);
        let next = |noise: &mut Noise| {
            let mut light = [0.0f32; 4];
            let mut range = [0.0f32; 4];
            for (l, r) in light.iter_mut().zip(range.iter_mut()) {
                *l = (0.3 + 0.05 * noise.next()).clamp(0.0, 1.0);
                *r = (0.2 + 0.05 * noise.next()).clamp(0.0, 1.0);
            }
            frame(FREE, range, light)
        };
        for _ in 0..300 {
            a.judge(&next(&mut noise));
        }
        assert!(a.memory.light_track.noise > 0.0 && a.memory.samples == 299);
        let mut words = [0u32; 10];
        read_words(&a, 0, &mut words);
        let mut b = Critic::new(&cfg).unwrap();
        write_words(&mut b, 0, &words).unwrap();
        assert_eq!(a, b);
        for _ in 0..300 {
            let f = next(&mut noise);
            assert_eq!(a.judge(&f), b.judge(&f));
        }
        assert_eq!(a, b);
        // A noise estimate outside what readings in [0, 1] can give is refused.
        words[9] = u32::from(MAX_SAMPLES) + 1;
        assert!(write_words(&mut b, 0, &words).is_err());
        words[9] = 0;
        words[8] = (-1.0f32).to_bits();
        assert!(write_words(&mut b, 0, &words).is_err());
    }

    #[test]
    fn robust_critic_stays_finite_on_extreme_inputs() {
        let mut cfg = robust();
        cfg.light_combine = Combine::Sum;
        cfg.range_combine = Combine::Sum;
        for (fast, slow, k) in [
            (1.0, 1.0, 100.0),
            (f32::MIN_POSITIVE, 1.0, 0.0),
            (1.0, 1e-30, 100.0),
        ] {
            cfg.robust = RobustCritic {
                light_fast: fast,
                light_slow: slow,
                light_k: k,
                range_fast: slow,
                range_slow: fast,
                range_k: k,
                noise_rate: 1.0,
                noise_floor: 1.0,
            };
            let mut c = Critic::new(&cfg).unwrap();
            for t in 0..1000 {
                let x = if t % 3 == 0 { 1.0 } else { 0.0 };
                c.judge(&frame([t % 2 == 0; 4], [x; 4], [1.0 - x; 4]));
                for tr in [c.memory.range_track, c.memory.light_track] {
                    assert!(tr.fast.is_finite() && tr.slow.is_finite() && tr.noise.is_finite());
                }
                // The state always checkpoints into words the loader accepts.
                let mut words = [0u32; 10];
                read_words(&c, 0, &mut words);
                let mut d = Critic::new(&cfg).unwrap();
                write_words(&mut d, 0, &words).unwrap();
            }
        }
        assert!(noise_variance_ratio(1.0, 1.0) == 2.0);
        assert!((noise_variance_ratio(1.0, 1e-6) - 1.0).abs() < 1e-3);
        assert!(noise_variance_ratio(f32::MIN_POSITIVE, f32::MIN_POSITIVE).is_finite());
    }

    #[test]
    fn bad_robust_config_is_refused_with_its_name() {
        let mut cfg = robust();
        cfg.robust.light_slow = 0.0;
        assert_eq!(
            Critic::new(&cfg),
            Err(CriticConfigError::Filter("light_slow", 0.0))
        );
        let mut cfg = robust();
        cfg.robust.range_fast = 1.5;
        assert_eq!(
            Critic::new(&cfg),
            Err(CriticConfigError::Filter("range_fast", 1.5))
        );
        let mut cfg = robust();
        cfg.robust.range_k = f32::INFINITY;
        assert!(matches!(
            Critic::new(&cfg),
            Err(CriticConfigError::NoiseK("range_k", _))
        ));
        let mut cfg = robust();
        cfg.robust.noise_rate = f32::NAN;
        assert!(matches!(
            Critic::new(&cfg),
            Err(CriticConfigError::NoiseRate(_))
        ));
        let mut cfg = robust();
        cfg.robust.noise_floor = -0.001;
        assert_eq!(
            Critic::new(&cfg),
            Err(CriticConfigError::NoiseFloor(-0.001))
        );
        // The thesis critic validates the robust parameters too: a Hello is refused
        // whatever its mode.
        cfg.mode = CriticMode::Thesis;
        assert!(Critic::new(&cfg).is_err());
    }
}
