//! The sensor models a real board has, per bank: Gaussian noise, ADC quantisation,
//! per-sensor gain and offset miscalibration, slow drift, ambient light, stuck and
//! dead sensors, bump false positives and misses (docs/WORLD-FORMAT.md, "Sensor
//! models").
//!
//! [`SensorModels`] is plain data: a world file's `noise`, `adc`, `gain`, `offset`,
//! `drift`, `ambient`, `stuck`, `dead`, `bump_false` and `bump_miss` lines fill it, and
//! code can make a noisy copy of any world with
//! [`World::with_sensor_models`](super::World::with_sensor_models) (e.g. with the
//! [`SensorModels::board`] preset).
//!
//! A range or light reading goes through, in this order:
//!
//! 1. the true value `v` (as the noise-free simulator computes it, in `[0, 1]`);
//! 2. light only: `v + ambient`;
//! 3. `gain_i · v + offset_i + drift_i(t)` (per sensor `i`);
//! 4. `+ σ · N(0, 1)` (the Gaussian noise, from the run's seeded noise stream);
//! 5. clamp to `[0, 1]`;
//! 6. quantise to `N` bits: `round(v · (2^N − 1)) / (2^N − 1)`;
//! 7. a stuck sensor reads its value, a dead one the neutral value (range 1, light 0),
//!    from its tick on.
//!
//! A bump reading: the true contact, then a miss (a contact read as `false`, with
//! probability `bump_miss` per sensor and tick) or a false positive (no contact read as
//! `true`, probability `bump_false`), then stuck / dead (dead = `false`).
//!
//! **Randomness.** The Gaussian noise keeps the simulator's own stream (SplitMix64 +
//! Box–Muller, one deviate per enabled noisy sensor per tick), so a world with only
//! `noise` lines gives the runs it always gave. Every other model draws from a second,
//! counter-based stream: a value is a hash of (the run's model key, what it is for,
//! the sensor, the tick), the model key being derived from the sim seed. Gain, offset
//! and drift phase are drawn once per run (tick-independent); bump errors per tick. So
//! the models draw nothing from the noise stream, a model that is off draws nothing at
//! all, and sensing the same tick twice gives the same model errors.

use super::sensors::SensorKind;

/// The models of one analogue bank (range or light).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BankModel {
    /// Gaussian noise σ on the normalised reading (0 = off).
    pub sigma: f64,
    /// ADC resolution in bits, 1..=16 (`None` = not quantised).
    pub bits: Option<u8>,
    /// Gain miscalibration: each sensor's gain is drawn once per run, uniform in
    /// `[1 − gain, 1 + gain]` (0 = off; `0 ≤ gain < 1`).
    pub gain: f64,
    /// Offset miscalibration: each sensor's offset is drawn once per run, uniform in
    /// `[−offset, offset]` (0 = off; `≤ 1`).
    pub offset: f64,
    /// Slow drift amplitude: sensor `i` adds `drift · sin(2π t / drift_period + φ_i)`,
    /// `φ_i` uniform in `[0, 2π)` drawn once per run (0 = off; `≤ 1`).
    pub drift: f64,
    /// Drift period in ticks (≥ 1; used when `drift > 0`).
    pub drift_period: f64,
}

impl BankModel {
    /// Whether any model but the Gaussian noise is on (then the reading is
    /// recomputed with steps 2–6 of the module's order).
    pub fn has_calibration(&self) -> bool {
        self.bits.is_some() || self.gain > 0.0 || self.offset > 0.0 || self.drift > 0.0
    }

    /// Whether any model (noise included) is on.
    pub fn is_active(&self) -> bool {
        self.sigma > 0.0 || self.has_calibration()
    }

    /// Short description for panels and reports, e.g. `σ 0.02, 10 bit, gain ±10%`;
    /// empty when nothing is on.
    pub fn describe(&self) -> String {
        let mut parts = Vec::new();
        if self.sigma > 0.0 {
            parts.push(format!("σ {}", self.sigma));
        }
        if let Some(b) = self.bits {
            parts.push(format!("{b} bit"));
        }
        if self.gain > 0.0 {
            parts.push(format!("gain ±{}%", pct(self.gain)));
        }
        if self.offset > 0.0 {
            parts.push(format!("offset ±{}", self.offset));
        }
        if self.drift > 0.0 {
            parts.push(format!("drift {} /{} t", self.drift, self.drift_period));
        }
        parts.join(", ")
    }
}

/// A percentage without float noise (0.1 → `10`).
fn pct(x: f64) -> String {
    let p = (x * 100.0 * 1e6).round() / 1e6;
    format!("{p}")
}

/// The models of the bump bank.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BumpModel {
    /// Probability per sensor and tick that a strip without contact reads `true`.
    pub false_positive: f64,
    /// Probability per sensor and tick that a strip in contact reads `false`.
    pub miss: f64,
}

impl BumpModel {
    /// Whether any bump model is on.
    pub fn is_active(&self) -> bool {
        self.false_positive > 0.0 || self.miss > 0.0
    }
}

/// What a faulty sensor reads.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum FaultMode {
    /// Stuck at a value (normalised; bump: 0 = not pressed, 1 = pressed).
    Stuck(f64),
    /// Dead: reads the neutral value (bump `false`, range 1, light 0).
    Dead,
}

/// A stuck or dead sensor.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Fault {
    /// Its bank.
    pub kind: SensorKind,
    /// Its index within the bank (0-based, the reading's position).
    pub index: usize,
    /// What it reads.
    pub mode: FaultMode,
    /// From this tick on (0 = the whole run).
    pub from_tick: u64,
    /// World-file line (0 if built in code).
    pub line: usize,
}

impl Fault {
    /// The reading it forces at `tick` (normalised; bump: ≥ 0.5 = pressed), if active.
    pub fn value_at(&self, tick: u64) -> Option<f64> {
        if tick < self.from_tick {
            return None;
        }
        Some(match self.mode {
            FaultMode::Stuck(v) => v,
            FaultMode::Dead => match self.kind {
                SensorKind::Range => 1.0,
                SensorKind::Bump | SensorKind::Light => 0.0,
            },
        })
    }

    /// Short description, e.g. `light 2 stuck at 0.5 from tick 300`.
    pub fn describe(&self) -> String {
        let what = match self.mode {
            FaultMode::Stuck(v) => format!("stuck at {v}"),
            FaultMode::Dead => "dead".to_string(),
        };
        let from = if self.from_tick > 0 {
            format!(" from tick {}", self.from_tick)
        } else {
            String::new()
        };
        format!("{} {} {what}{from}", self.kind.keyword(), self.index)
    }
}

/// Every sensor model of a world (all off by default: the noise-free simulator).
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SensorModels {
    /// Bump false positives and misses.
    pub bump: BumpModel,
    /// Range finders.
    pub range: BankModel,
    /// Light sensors.
    pub light: BankModel,
    /// Ambient light level added to every light reading (normalised, `[0, 1]`).
    pub ambient: f64,
    /// Stuck and dead sensors (at most one per sensor).
    pub faults: Vec<Fault>,
}

impl SensorModels {
    /// No model at all (the noise-free simulator).
    pub fn none() -> SensorModels {
        SensorModels::default()
    }

    /// A board preset: light and range noise σ, `bits`-bit ADC quantisation (`None`:
    /// none) and gain miscalibration uniform in `[1 − gain, 1 + gain]` on both banks.
    pub fn board(sigma: f64, bits: Option<u8>, gain: f64) -> SensorModels {
        let bank = BankModel {
            sigma,
            bits,
            gain,
            ..BankModel::default()
        };
        SensorModels {
            range: bank,
            light: bank,
            ..SensorModels::default()
        }
    }

    /// The analogue bank's model (`None` for bump).
    pub fn bank(&self, kind: SensorKind) -> Option<&BankModel> {
        match kind {
            SensorKind::Bump => None,
            SensorKind::Range => Some(&self.range),
            SensorKind::Light => Some(&self.light),
        }
    }

    /// The analogue bank's model, mutable (`None` for bump).
    pub fn bank_mut(&mut self, kind: SensorKind) -> Option<&mut BankModel> {
        match kind {
            SensorKind::Bump => None,
            SensorKind::Range => Some(&mut self.range),
            SensorKind::Light => Some(&mut self.light),
        }
    }

    /// Whether any model at all is on.
    pub fn is_active(&self) -> bool {
        self.bump.is_active()
            || self.range.is_active()
            || self.light.is_active()
            || self.ambient > 0.0
            || !self.faults.is_empty()
    }

    /// The fault of one sensor, if any.
    pub fn fault(&self, kind: SensorKind, index: usize) -> Option<&Fault> {
        self.faults
            .iter()
            .find(|f| f.kind == kind && f.index == index)
    }

    /// One line per bank with an active model, e.g. `light: σ 0.02, 10 bit`, then the
    /// faults (for the viewer's sensor panel and reports).
    pub fn describe(&self) -> Vec<String> {
        let mut out = Vec::new();
        let mut bump = Vec::new();
        if self.bump.false_positive > 0.0 {
            bump.push(format!("false +{}", self.bump.false_positive));
        }
        if self.bump.miss > 0.0 {
            bump.push(format!("miss {}", self.bump.miss));
        }
        if !bump.is_empty() {
            out.push(format!("bump: {}", bump.join(", ")));
        }
        if self.range.is_active() {
            out.push(format!("range: {}", self.range.describe()));
        }
        let mut light = self.light.describe();
        if self.ambient > 0.0 {
            if !light.is_empty() {
                light.push_str(", ");
            }
            light.push_str(&format!("ambient {}", self.ambient));
        }
        if !light.is_empty() {
            out.push(format!("light: {light}"));
        }
        for f in &self.faults {
            out.push(f.describe());
        }
        out
    }
}

/// Purposes of the counter-based model stream (kept apart by these tags).
const TAG_GAIN: u64 = 0x6761_696e;
const TAG_OFFSET: u64 = 0x6f66_6673;
const TAG_PHASE: u64 = 0x7068_6173;
const TAG_BUMP: u64 = 0x6275_6d70;

/// The model key of a run with sim seed `seed` (independent of the noise stream).
pub fn model_key(seed: u64) -> u64 {
    let mut s = seed ^ 0x5E45_0125_A0DE_15ED;
    splitmix(&mut s)
}

/// SplitMix64 step.
fn splitmix(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A uniform value in `[0, 1)` for (key, tag, sensor, tick).
fn unit(key: u64, tag: u64, bank: SensorKind, index: usize, tick: u64) -> f64 {
    let mut s = key
        ^ tag.wrapping_mul(0xD6E8_FEB8_6659_FD93)
        ^ ((bank.index() as u64) << 56 | index as u64).wrapping_mul(0xA076_1D64_78BD_642F)
        ^ tick.wrapping_mul(0xE703_7ED1_A0B4_28DB);
    splitmix(&mut s);
    ((splitmix(&mut s) >> 11) as f64) * (1.0 / (1u64 << 53) as f64)
}

/// Sensor `index` of an analogue bank's per-run gain and offset.
pub fn calibration(key: u64, m: &BankModel, kind: SensorKind, index: usize) -> (f64, f64) {
    let gain = if m.gain > 0.0 {
        1.0 + m.gain * (2.0 * unit(key, TAG_GAIN, kind, index, 0) - 1.0)
    } else {
        1.0
    };
    let offset = if m.offset > 0.0 {
        m.offset * (2.0 * unit(key, TAG_OFFSET, kind, index, 0) - 1.0)
    } else {
        0.0
    };
    (gain, offset)
}

/// Sensor `index`'s drift at `tick`.
pub fn drift(key: u64, m: &BankModel, kind: SensorKind, index: usize, tick: u64) -> f64 {
    if m.drift <= 0.0 {
        return 0.0;
    }
    let phase = std::f64::consts::TAU * unit(key, TAG_PHASE, kind, index, 0);
    let period = m.drift_period.max(1.0);
    m.drift * (std::f64::consts::TAU * tick as f64 / period + phase).sin()
}

/// Steps 2–3 of the order (ambient, gain, offset, drift) on a true value.
pub fn miscalibrate(
    key: u64,
    m: &BankModel,
    ambient: f64,
    kind: SensorKind,
    index: usize,
    tick: u64,
    v: f64,
) -> f64 {
    let (gain, offset) = calibration(key, m, kind, index);
    gain * (v + ambient) + offset + drift(key, m, kind, index, tick)
}

/// Step 6: `round(v · (2^bits − 1)) / (2^bits − 1)`.
pub fn quantise(v: f64, bits: u8) -> f64 {
    let levels = ((1u32 << bits.clamp(1, 16)) - 1) as f64;
    (v * levels).round() / levels
}

/// A bump reading after misses and false positives.
pub fn bump_reading(key: u64, m: &BumpModel, index: usize, tick: u64, contact: bool) -> bool {
    if !m.is_active() {
        return contact;
    }
    let u = unit(key, TAG_BUMP, SensorKind::Bump, index, tick);
    if contact {
        u >= m.miss
    } else {
        u < m.false_positive
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantise_gives_the_adc_levels() {
        assert_eq!(quantise(0.0, 10), 0.0);
        assert_eq!(quantise(1.0, 10), 1.0);
        assert_eq!(quantise(0.5, 1), 1.0);
        assert_eq!(quantise(0.49, 1), 0.0);
        let q = quantise(0.3, 10);
        assert!((q * 1023.0 - (q * 1023.0).round()).abs() < 1e-9);
        assert!((q - 0.3).abs() <= 0.5 / 1023.0);
    }

    #[test]
    fn unit_values_are_in_range_and_separate_by_purpose() {
        let k = model_key(7);
        let a = unit(k, TAG_GAIN, SensorKind::Light, 0, 0);
        let b = unit(k, TAG_OFFSET, SensorKind::Light, 0, 0);
        let c = unit(k, TAG_GAIN, SensorKind::Light, 1, 0);
        let d = unit(k, TAG_GAIN, SensorKind::Range, 0, 0);
        for x in [a, b, c, d] {
            assert!((0.0..1.0).contains(&x));
        }
        assert!(a != b && a != c && a != d);
    }
}
