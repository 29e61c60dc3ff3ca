//! Complementary reinforcement backpropagation (CRBP), exactly as thesis fig. 12
//! (adapted from Ackley & Littman 1990):
//!
//! 1. forward the sensor vector → search vector `s` (logistic outputs, in (0, 1));
//! 2. [`sample`]: for each output `j` draw `ξ` uniform in (0.1, 0.9) and set
//!    `o_j = 0.9` if `ξ ≤ s_j`, else `0.1` (the thesis' "approximation to a Bernoulli
//!    trial": `P(o_j = 0.9) = clamp((s_j − 0.1) / 0.8, 0, 1)`, so `s_j ≤ 0.1` never fires
//!    and `s_j ≥ 0.9` always does; see [`p_high`]);
//! 3. the critic judges the action: reward (`r > 0`) or punishment;
//! 4. [`targets`]: `t_j = o_j` on reward, `1 − o_j` on punishment (complement);
//! 5. [`delta`]: `e_j = (t_j − s_j) s_j (1 − s_j)`;
//! 6. backpropagate with `η = η_r` on reward, `η_p` on punishment ([`Crbp::learn`]).
//!
//! Action bits: `o_j = 0.9` ⇒ bit `j` set ([`motor_bits`], LSB = output 0, the wire's
//! `MotorCommand::motor`). Thesis ch. 6/7 settings: [`Crbp::THESIS`] (η_r 0.3, η_p 0.1),
//! no momentum, no bias.
//!
//! `ξ` comes from [`Rng::uniform_f32`]`(0.1, 0.9)`, i.e. `[0.1, 0.9)`: the closed lower
//! end has probability 2^−24 and only matters for `s_j` exactly 0.1. A non-finite `s_j`
//! gives `o_j = 0.1` (the comparison is false).

use crate::nets::{Net, Update};
use crate::rng::Rng;
use core::fmt;

/// The "on" value of a binary output.
pub const HIGH: f32 = 0.9;
/// The "off" value of a binary output.
pub const LOW: f32 = 0.1;
/// Lower end of `ξ`'s range.
pub const XI_LO: f32 = 0.1;
/// Upper end of `ξ`'s range.
pub const XI_HI: f32 = 0.9;

/// Step 2: the stochastic binary output vector for search vector `search`, one `ξ` per
/// output drawn in output order.
#[inline]
pub fn sample<const O: usize>(search: &[f32; O], rng: &mut Rng) -> [f32; O] {
    let mut o = [LOW; O];
    for (o, s) in o.iter_mut().zip(search.iter()) {
        let xi = rng.uniform_f32(XI_LO, XI_HI);
        if xi <= *s {
            *o = HIGH;
        }
    }
    o
}

/// The probability that [`sample`] sets an output with search value `s` to
/// [`HIGH`]: `clamp((s − 0.1) / 0.8, 0, 1)` (0 for NaN).
#[inline]
pub fn p_high(s: f32) -> f32 {
    if s.is_nan() {
        return 0.0;
    }
    ((s - XI_LO) / (XI_HI - XI_LO)).clamp(0.0, 1.0)
}

/// The greedy (deterministic) action: `o_j = 0.9` if `s_j > 0.5`, else `0.1`.
#[inline]
pub fn greedy<const O: usize>(search: &[f32; O]) -> [f32; O] {
    let mut o = [LOW; O];
    for (o, s) in o.iter_mut().zip(search.iter()) {
        if *s > 0.5 {
            *o = HIGH;
        }
    }
    o
}

/// Step 4: targets from the action `o` — `o` itself on reward, its complement `1 − o`
/// on punishment.
#[inline]
pub fn targets<const O: usize>(o: &[f32; O], reward: bool) -> [f32; O] {
    let mut t = *o;
    if !reward {
        t.iter_mut().for_each(|t| *t = 1.0 - *t);
    }
    t
}

/// Step 5: output error terms `e_j = (t_j − s_j) s_j (1 − s_j)`.
#[inline]
pub fn delta<const O: usize>(t: &[f32; O], s: &[f32; O]) -> [f32; O] {
    let mut e = [0.0f32; O];
    for ((e, t), s) in e.iter_mut().zip(t.iter()).zip(s.iter()) {
        *e = (t - s) * s * (1.0 - s);
    }
    e
}

/// Motor bits from binary (or any) outputs: bit `j` is set iff `o_j > 0.5`
/// (`o_j = 0.9` ⇒ 1). `O ≤ 8` is checked at compile time.
#[inline]
pub fn motor_bits<const O: usize>(o: &[f32; O]) -> u8 {
    const { assert!(O <= 8, "motor_bits: at most 8 outputs fit a u8") };
    let mut bits = 0u8;
    for (j, v) in o.iter().enumerate() {
        if *v > 0.5 {
            bits |= 1 << j;
        }
    }
    bits
}

/// The binary output vector (`0.9` / `0.1`) for motor bits; bits `≥ O` are ignored.
#[inline]
pub fn from_motor_bits<const O: usize>(bits: u8) -> [f32; O] {
    const { assert!(O <= 8, "from_motor_bits: at most 8 outputs fit a u8") };
    let mut o = [LOW; O];
    for (j, v) in o.iter_mut().enumerate() {
        if bits & (1 << j) != 0 {
            *v = HIGH;
        }
    }
    o
}

/// Forward `x` and [`sample`] the action: CRBP steps 1–2. Returns the binary action
/// `o`; the search vector stays in the net ([`Net::output`]).
#[inline]
pub fn act<const I: usize, const O: usize, N: Net<I, O>>(
    net: &mut N,
    x: &[f32; I],
    rng: &mut Rng,
) -> [f32; O] {
    let s = net.forward(x);
    sample(&s, rng)
}

/// Why a [`Crbp`] configuration was refused.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CrbpError {
    /// A learning rate is NaN, infinite or negative; the two values passed are handed
    /// back.
    BadRate {
        /// `η_r` as passed.
        eta_reward: f32,
        /// `η_p` as passed.
        eta_punish: f32,
    },
}

impl fmt::Display for CrbpError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CrbpError::BadRate {
                eta_reward,
                eta_punish,
            } => write!(
                f,
                "CRBP learning rates must be finite and >= 0 (got eta_reward {eta_reward}, eta_punish {eta_punish})"
            ),
        }
    }
}

impl core::error::Error for CrbpError {}

/// The CRBP learner: two learning rates. Holds no per-net state (8 bytes).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Crbp {
    /// `η_r`, used after a reward.
    pub eta_reward: f32,
    /// `η_p`, used after a punishment.
    pub eta_punish: f32,
}

impl Default for Crbp {
    fn default() -> Self {
        Self::THESIS
    }
}

impl Crbp {
    /// Thesis ch. 6/7: `η_r = 0.3`, `η_p = 0.1`.
    pub const THESIS: Crbp = Crbp {
        eta_reward: 0.3,
        eta_punish: 0.1,
    };

    /// Bytes of state.
    pub const STATE_BYTES: usize = core::mem::size_of::<Self>();

    /// A learner with validated rates (finite, `≥ 0`; the thesis' `η_r > η_p` is advice,
    /// not enforced, so experiments can explore it).
    pub fn new(eta_reward: f32, eta_punish: f32) -> Result<Self, CrbpError> {
        let ok = |v: f32| v.is_finite() && v >= 0.0;
        if ok(eta_reward) && ok(eta_punish) {
            Ok(Self {
                eta_reward,
                eta_punish,
            })
        } else {
            Err(CrbpError::BadRate {
                eta_reward,
                eta_punish,
            })
        }
    }

    /// Step 6's learning rate.
    #[inline]
    pub fn eta(&self, reward: bool) -> f32 {
        if reward {
            self.eta_reward
        } else {
            self.eta_punish
        }
    }

    /// CRBP steps 4–6 for `net`, whose kept output ([`Net::output`]) is the search vector
    /// of the forward pass that chose `action`: targets from `action` and `reward`,
    /// `e = (t − s) s (1 − s)`, backprop in place with `η(reward)`.
    #[inline]
    pub fn learn<const I: usize, const O: usize, N: Net<I, O>>(
        &self,
        net: &mut N,
        action: &[f32; O],
        reward: bool,
    ) -> Update {
        let e = self.error(net.output(), action, reward);
        net.backward(&e, self.eta(reward))
    }

    /// Steps 4–5 only: the error terms for search vector `search` (for architectures
    /// that weight or route them, e.g. mixtures of experts).
    #[inline]
    pub fn error<const O: usize>(
        &self,
        search: &[f32; O],
        action: &[f32; O],
        reward: bool,
    ) -> [f32; O] {
        delta(&targets(action, reward), search)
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
    use super::*;
    use crate::nets::{Mlp, THESIS_INIT};

    #[test]
    fn targets_and_delta() {
        let o = [HIGH, LOW, HIGH];
        assert_eq!(targets(&o, true), o);
        let c = targets(&o, false);
        assert!((c[0] - 0.1).abs() < 1e-7 && (c[1] - 0.9).abs() < 1e-7);
        let e = delta(&[0.9], &[0.5]);
        assert!((e[0] - 0.4 * 0.25).abs() < 1e-7);
    }

    #[test]
    fn bits_round_trip() {
        let o = [HIGH, LOW, HIGH];
        assert_eq!(motor_bits(&o), 0b101);
        assert_eq!(from_motor_bits::<3>(0b101), o);
        assert_eq!(from_motor_bits::<2>(0xff), [HIGH, HIGH]);
        assert_eq!(motor_bits(&[f32::NAN, 0.6]), 0b10);
    }

    #[test]
    fn sample_extremes_and_nan() {
        let mut rng = Rng::new(1);
        for _ in 0..1000 {
            assert_eq!(sample(&[0.95, 0.05, f32::NAN], &mut rng), [HIGH, LOW, LOW]);
        }
    }

    #[test]
    fn sampling_frequency_matches_p_high() {
        // 20 000 draws per value: the standard error of a frequency is ≤ 0.0036, so
        // 0.015 is > 4 s.e.
        let mut rng = Rng::new(2);
        for s in [0.1f32, 0.2, 0.3, 0.5, 0.62, 0.8, 0.9] {
            let n = 20_000;
            let mut hits = 0u32;
            for _ in 0..n {
                if sample(&[s], &mut rng)[0] == HIGH {
                    hits += 1;
                }
            }
            let f = hits as f32 / n as f32;
            assert!(
                (f - p_high(s)).abs() < 0.015,
                "s {s}: freq {f} vs {}",
                p_high(s)
            );
        }
        assert!((p_high(0.5) - 0.5).abs() < 1e-6);
        assert_eq!(p_high(0.0), 0.0);
        assert_eq!(p_high(1.0), 1.0);
    }

    #[test]
    fn reward_moves_search_towards_action_punish_away() {
        let mut rng = Rng::new(3);
        let net0: Mlp<4, 3, 2> = Mlp::new(&mut rng, THESIS_INIT);
        let x = [0.2, 0.4, 0.6, 0.8];
        let action = [HIGH, LOW];
        for (reward, sign) in [(true, 1.0f32), (false, -1.0)] {
            let mut net = net0.clone();
            let s0 = net.forward(&x);
            assert_eq!(
                Crbp::THESIS.learn(&mut net, &action, reward),
                Update::Applied
            );
            let s1 = net.clone().forward(&x);
            assert!(
                sign * (s1[0] - s0[0]) > 0.0,
                "reward {reward}: {s0:?} -> {s1:?}"
            );
            assert!(
                sign * (s1[1] - s0[1]) < 0.0,
                "reward {reward}: {s0:?} -> {s1:?}"
            );
        }
    }

    #[test]
    fn config_validation() {
        assert!(Crbp::new(0.3, 0.1).is_ok());
        let e = Crbp::new(f32::NAN, 0.1).unwrap_err();
        assert!(matches!(e, CrbpError::BadRate { eta_punish, .. } if eta_punish == 0.1));
        assert!(Crbp::new(0.3, -1.0).is_err());
    }
}
