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

use protocol::{Combine, CriticConfig, SignalMerge};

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
}

impl fmt::Display for CriticConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CriticConfigError::RangeThreshold(v) => {
                write!(f, "critic range_threshold {v} is not a number in [0, 1]")
            }
            CriticConfigError::LightDeadband(v) => {
                write!(f, "critic light_deadband {v} is not a number in [0, 1]")
            }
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
}

impl Default for Memory {
    fn default() -> Memory {
        Memory {
            valid: false,
            contact: false,
            range: None,
            light: None,
            selected: SensorType::Light,
        }
    }
}

/// The critic (see the module docs). Size: [`Critic::STATE_BYTES`].
#[derive(Debug, Clone, PartialEq)]
pub struct Critic {
    cfg: CriticConfig,
    memory: Memory,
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
        Ok(Critic {
            cfg: *cfg,
            memory: Memory::default(),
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
        },
        memory: Memory {
            valid: false,
            contact: false,
            range: None,
            light: None,
            selected: SensorType::Touch,
        },
    };

    /// The configuration in use.
    pub const fn config(&self) -> &CriticConfig {
        &self.cfg
    }

    /// Forgets the previous frame (the next `judge` returns `None`).
    pub fn reset(&mut self) {
        self.memory = Memory::default();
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
        let verdict = prev.valid.then(|| Reinforcement {
            touch: touch_policy(prev.contact, contact),
            range: range_policy(prev.range, range, self.cfg.range_threshold),
            light: light_policy(prev.light, light, self.cfg.light_deadband),
        });
        self.memory = Memory {
            valid: true,
            contact,
            range,
            light,
            selected: Reinforcement::selected(verdict.as_ref()),
        };
        verdict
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

/// Checkpoint: 3 words — flags (bit 0 valid, 1 contact, 2 has range, 3 has light,
/// bits 4–5 the selected policy's index 0..=2), the combined range and light readings
/// (0.0 when absent). The configuration is not
/// state: it comes with the `Hello` of the run.
impl Persist for Critic {
    const WORDS: u32 = 3;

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
        // Combined readings: `Sum` of up to MAX_RANGE values in [0, 1].
        l.f32_in(
            &mut range,
            0.0,
            f32::from(const { count_u8(protocol::MAX_RANGE) }),
        );
        l.f32_in(
            &mut light,
            0.0,
            f32::from(const { count_u8(protocol::MAX_LIGHT) }),
        );
        m.valid = flags & 1 != 0;
        m.contact = flags & 2 != 0;
        m.range = (flags & 4 != 0).then_some(range);
        m.light = (flags & 8 != 0).then_some(light);
        m.selected = SensorType::from_index((flags >> 4) as usize & 3).unwrap_or(SensorType::Light);
    }
}

#[cfg(test)]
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
        let mut words = [0u32; 3];
        read_words(&a, 0, &mut words);
        let mut b = critic();
        write_words(&mut b, 0, &words).unwrap();
        assert_eq!(a, b);
        let next = frame(FREE, [0.2; 4], [0.3; 4]);
        assert_eq!(a.judge(&next), b.judge(&next));
        // Bits 4–5 = 3 name no policy.
        assert_eq!(
            write_words(&mut b, 0, &[0x30, 0, 0]),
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
        let mut words = [0u32; 3];
        read_words(&c, 0, &mut words);
        let mut d = Critic::new(&cfg).unwrap();
        write_words(&mut d, 0, &words).unwrap();
        assert_eq!(c, d);
        // Reset forgets it.
        c.reset();
        assert_eq!(c, Critic::new(&cfg).unwrap());
    }
}
