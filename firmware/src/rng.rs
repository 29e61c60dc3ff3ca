//! [`Rng`]: the crate's seeded pseudo-random number generator.
//!
//! xoshiro128++ (Blackman & Vigna): 128 bits of state in four `u32` words, period
//! 2^128 − 1, a handful of integer instructions per draw, no multiplications. Seeded from
//! a `u64` through SplitMix64, so nearby seeds give unrelated streams. Its whole state is
//! [`Rng::state`] / [`Rng::from_state`], which is what a controller checkpoint stores.
//!
//! It implements `rand_core` 0.10's [`TryRng`] with `Error = Infallible` (hence
//! [`rand_core::Rng`] too) and [`SeedableRng`] (16-byte little-endian seed; its
//! `seed_from_u64` is overridden to use the same SplitMix64 seeding as [`Rng::new`]).
//!
//! The output sequence is part of the crate's determinism contract: same seed ⇒ same
//! draws on every platform.

use core::convert::Infallible;
use rand_core::{SeedableRng, TryRng};

/// xoshiro128++ generator. Not cryptographic.
///
/// Deliberately not `Copy` (an accidental copy would replay the same numbers); `Clone`
/// is explicit.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Rng {
    s: [u32; 4],
}

/// One SplitMix64 step: advances `state`, returns the next output.
#[inline]
const fn splitmix64(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

impl Rng {
    /// Size of the generator's state in bytes (16).
    pub const STATE_BYTES: usize = core::mem::size_of::<Self>();
    /// Number of `u32` words in [`Rng::state`] (4).
    pub const STATE_WORDS: usize = 4;

    /// A generator seeded from `seed` via SplitMix64. Every seed (including 0) is valid.
    pub const fn new(seed: u64) -> Self {
        Self::from_state(splitmix_state(seed))
    }

    /// The all-zero state, which xoshiro cannot leave: a placeholder for building a
    /// controller in place (a constant of zero bytes), never drawn from: the
    /// controller's `init` replaces it before its first tick.
    pub(crate) const ZERO: Rng = Rng { s: [0; 4] };

    /// The full generator state (for checkpoints).
    pub const fn state(&self) -> [u32; 4] {
        self.s
    }

    /// Restores a generator from [`Rng::state`]. Never fails: the all-zero state (the
    /// one state xoshiro cannot leave) is replaced by the state of `Rng::new(0)`, so a
    /// corrupted checkpoint still gives a working generator.
    pub const fn from_state(s: [u32; 4]) -> Self {
        if s[0] == 0 && s[1] == 0 && s[2] == 0 && s[3] == 0 {
            return Self { s: ZERO_SEED_STATE };
        }
        Self { s }
    }

    /// Next 32 random bits.
    #[inline]
    pub fn next_u32(&mut self) -> u32 {
        let s = &mut self.s;
        let result = s[0].wrapping_add(s[3]).rotate_left(7).wrapping_add(s[0]);
        let t = s[1] << 9;
        s[2] ^= s[0];
        s[3] ^= s[1];
        s[1] ^= s[2];
        s[0] ^= s[3];
        s[2] ^= t;
        s[3] = s[3].rotate_left(11);
        result
    }

    /// Next 64 random bits (two `u32` draws, low word first).
    #[inline]
    pub fn next_u64(&mut self) -> u64 {
        let lo = u64::from(self.next_u32());
        let hi = u64::from(self.next_u32());
        lo | (hi << 32)
    }

    /// Uniform `f32` in `[0, 1)`: the top 24 bits of one draw times 2^−24 (every value is
    /// exactly representable, so the result is never 1.0).
    #[inline]
    pub fn next_f32(&mut self) -> f32 {
        // Exact: the shifted value is below 2^24, and f32 holds every integer up to 2^24.
        #[allow(clippy::cast_precision_loss)]
        let top24 = (self.next_u32() >> 8) as f32;
        top24 * (1.0 / 16_777_216.0)
    }

    /// Uniform `f32` in `[lo, hi)` (for finite `lo < hi`; rounding may give `hi` itself
    /// when `hi − lo` is far larger than `lo`'s ulp — never for the ranges used here).
    ///
    /// Never returns a non-finite value: if `lo`/`hi` are not finite, or `hi ≤ lo`, it
    /// returns `lo` when that is finite and `0.0` otherwise (one draw is still consumed,
    /// so the stream stays in step).
    #[inline]
    pub fn uniform_f32(&mut self, lo: f32, hi: f32) -> f32 {
        let u = self.next_f32();
        if !(lo.is_finite() && hi.is_finite() && hi > lo) {
            return if lo.is_finite() { lo } else { 0.0 };
        }
        let v = lo + (hi - lo) * u;
        if v.is_finite() { v } else { lo }
    }

    /// Uniform integer in `0..n` (Lemire's multiply-shift; bias ≤ n / 2^32). `n = 0`
    /// gives 0.
    #[inline]
    pub fn below(&mut self, n: u32) -> u32 {
        ((u64::from(self.next_u32()) * u64::from(n)) >> 32) as u32
    }

    /// Fills `dst` with random bytes (little-endian words).
    pub fn fill_bytes(&mut self, dst: &mut [u8]) {
        let mut chunks = dst.chunks_exact_mut(4);
        for c in &mut chunks {
            c.copy_from_slice(&self.next_u32().to_le_bytes());
        }
        let rem = chunks.into_remainder();
        if !rem.is_empty() {
            let w = self.next_u32().to_le_bytes();
            for (d, s) in rem.iter_mut().zip(w.iter()) {
                *d = *s;
            }
        }
    }
}

/// The xoshiro state SplitMix64 derives from `seed` (two outputs, low word first).
const fn splitmix_state(seed: u64) -> [u32; 4] {
    let mut st = seed;
    let a = splitmix64(&mut st);
    let b = splitmix64(&mut st);
    // Deliberate truncation: the low and the high 32 bits of each output.
    #[allow(clippy::cast_possible_truncation)]
    let state = [a as u32, (a >> 32) as u32, b as u32, (b >> 32) as u32];
    state
}

/// `Rng::new(0).state()`; used for the all-zero state in [`Rng::from_state`].
const ZERO_SEED_STATE: [u32; 4] = splitmix_state(0);

impl TryRng for Rng {
    type Error = Infallible;

    #[inline]
    fn try_next_u32(&mut self) -> Result<u32, Infallible> {
        Ok(Rng::next_u32(self))
    }

    #[inline]
    fn try_next_u64(&mut self) -> Result<u64, Infallible> {
        Ok(Rng::next_u64(self))
    }

    #[inline]
    fn try_fill_bytes(&mut self, dst: &mut [u8]) -> Result<(), Infallible> {
        Rng::fill_bytes(self, dst);
        Ok(())
    }
}

impl SeedableRng for Rng {
    type Seed = [u8; 16];

    /// The seed bytes are the four state words, little-endian (all-zero → see
    /// [`Rng::from_state`]).
    fn from_seed(seed: [u8; 16]) -> Self {
        let [
            a0,
            a1,
            a2,
            a3,
            b0,
            b1,
            b2,
            b3,
            c0,
            c1,
            c2,
            c3,
            d0,
            d1,
            d2,
            d3,
        ] = seed;
        Self::from_state([
            u32::from_le_bytes([a0, a1, a2, a3]),
            u32::from_le_bytes([b0, b1, b2, b3]),
            u32::from_le_bytes([c0, c1, c2, c3]),
            u32::from_le_bytes([d0, d1, d2, d3]),
        ])
    }

    /// Same as [`Rng::new`].
    fn seed_from_u64(state: u64) -> Self {
        Self::new(state)
    }
}

/// SplitMix64 as a tiny standalone generator, for deriving many independent seeds from
/// one (e.g. one per run or per net).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SplitMix64(pub u64);

impl SplitMix64 {
    /// The next derived `u64`.
    #[inline]
    pub fn next_u64(&mut self) -> u64 {
        splitmix64(&mut self.0)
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

    #[test]
    fn zero_seed_state_matches_new_zero() {
        let mut st = 0u64;
        let a = splitmix64(&mut st);
        let b = splitmix64(&mut st);
        let expect = [a as u32, (a >> 32) as u32, b as u32, (b >> 32) as u32];
        assert_eq!(ZERO_SEED_STATE, expect);
        assert_eq!(Rng::new(0).state(), expect);
        assert_eq!(Rng::from_state([0; 4]).state(), expect);
    }

    #[test]
    fn xoshiro128pp_reference_vector() {
        // Reference: the C implementation seeded with s = {1, 2, 3, 4}.
        let mut r = Rng::from_state([1, 2, 3, 4]);
        let got: Vec<u32> = (0..4).map(|_| r.next_u32()).collect();
        assert_eq!(got, [641, 1_573_767, 3_222_811_527, 3_517_856_514]);
    }

    #[test]
    fn state_round_trip_replays_stream() {
        let mut a = Rng::new(42);
        for _ in 0..10 {
            a.next_u32();
        }
        let mut b = Rng::from_state(a.state());
        for _ in 0..100 {
            assert_eq!(a.next_u32(), b.next_u32());
        }
    }

    #[test]
    fn same_seed_same_stream_different_seed_different_stream() {
        let xs: Vec<u32> = {
            let mut r = Rng::new(7);
            (0..16).map(|_| r.next_u32()).collect()
        };
        let ys: Vec<u32> = {
            let mut r = Rng::new(7);
            (0..16).map(|_| r.next_u32()).collect()
        };
        let zs: Vec<u32> = {
            let mut r = Rng::new(8);
            (0..16).map(|_| r.next_u32()).collect()
        };
        assert_eq!(xs, ys);
        assert_ne!(xs, zs);
    }

    #[test]
    fn next_f32_in_unit_interval_with_plausible_mean() {
        let mut r = Rng::new(3);
        let n = 100_000;
        let mut sum = 0.0f64;
        for _ in 0..n {
            let u = r.next_f32();
            assert!((0.0..1.0).contains(&u));
            sum += u as f64;
        }
        let mean = sum / n as f64;
        assert!((mean - 0.5).abs() < 0.01, "mean {mean}");
    }

    #[test]
    fn uniform_f32_range_and_bad_bounds() {
        let mut r = Rng::new(5);
        for _ in 0..10_000 {
            let v = r.uniform_f32(-0.1, 0.1);
            assert!((-0.1..0.1).contains(&v));
        }
        assert_eq!(r.uniform_f32(1.0, 1.0), 1.0);
        assert_eq!(r.uniform_f32(f32::NAN, 1.0), 0.0);
        assert_eq!(r.uniform_f32(0.5, f32::INFINITY), 0.5);
    }

    #[test]
    fn rand_core_traits_agree_with_inherent_methods() {
        let mut a = Rng::new(9);
        let mut b = Rng::seed_from_u64(9);
        assert_eq!(rand_core::Rng::next_u32(&mut a), b.next_u32());
        let mut buf = [0u8; 7];
        rand_core::Rng::fill_bytes(&mut a, &mut buf);
        let w0 = b.next_u32().to_le_bytes();
        let w1 = b.next_u32().to_le_bytes();
        assert_eq!(&buf[..4], &w0);
        assert_eq!(&buf[4..], &w1[..3]);
        let c = Rng::from_seed([1, 0, 0, 0, 2, 0, 0, 0, 3, 0, 0, 0, 4, 0, 0, 0]);
        assert_eq!(c.state(), [1, 2, 3, 4]);
    }

    #[test]
    fn below_stays_in_range() {
        let mut r = Rng::new(11);
        for _ in 0..1000 {
            assert!(r.below(5) < 5);
        }
        assert_eq!(r.below(0), 0);
    }
}
