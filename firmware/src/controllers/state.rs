//! Checkpointable state as a fixed sequence of `u32` words.
//!
//! Every part of a controller that the run depends on implements [`Persist`]: `save`
//! emits its words in a fixed order through a [`Saver`], `load` takes them back in the
//! same order through a [`Loader`]. One pass of `save`/`load` serves single words,
//! chunks and the whole state: the saver keeps only the words of the window it was
//! asked for, the loader changes only the words of the window it was given and leaves
//! every other field as it is.
//!
//! Loading validates every word before it is stored: a float must be finite, a flag
//! 0 or 1, an index below its bound. An invalid word is not stored and the load
//! reports failure, so a controller never holds a NaN weight or an impossible module
//! id, whatever the host sends.

use crate::math::count_u32;
use crate::rng::Rng;

/// A part of a controller's checkpointable state.
pub trait Persist {
    /// Number of words `save` emits (and `load` consumes).
    const WORDS: u32;

    /// Emits the state's words in order.
    fn save(&self, s: &mut Saver<'_>);

    /// Takes the state's words back in the same order (see [`Loader`]).
    fn load(&mut self, l: &mut Loader<'_>);
}

/// Collects the words of a window `[start, start + out.len())` of a state being saved.
#[derive(Debug)]
pub struct Saver<'a> {
    start: u32,
    out: &'a mut [u32],
    pos: u32,
    written: usize,
}

impl<'a> Saver<'a> {
    /// A saver keeping words `start..start + out.len()` in `out`.
    pub fn new(start: u32, out: &'a mut [u32]) -> Self {
        Saver {
            start,
            out,
            pos: 0,
            written: 0,
        }
    }

    /// Number of words emitted so far (the state's length after a full `save`).
    pub fn position(&self) -> u32 {
        self.pos
    }

    /// Number of words stored in `out`.
    pub fn written(&self) -> usize {
        self.written
    }

    /// Emits one raw word.
    #[inline]
    pub fn u32(&mut self, w: u32) {
        if let Some(off) = self.pos.checked_sub(self.start)
            && let Some(slot) = self.out.get_mut(off as usize)
        {
            *slot = w;
            self.written += 1;
        }
        self.pos = self.pos.wrapping_add(1);
    }

    /// Emits a float as its bits.
    #[inline]
    pub fn f32(&mut self, x: f32) {
        self.u32(x.to_bits());
    }

    /// Emits floats as their bits.
    pub fn f32s(&mut self, xs: &[f32]) {
        for x in xs {
            self.f32(*x);
        }
    }

    /// Emits a flag as 0 / 1.
    #[inline]
    pub fn bool(&mut self, b: bool) {
        self.u32(u32::from(b));
    }

    /// Emits a generator's 4 state words.
    pub fn rng(&mut self, r: &Rng) {
        for w in r.state() {
            self.u32(w);
        }
    }
}

/// Applies the words of a window `[start, start + data.len())` to a state being loaded.
#[derive(Debug)]
pub struct Loader<'a> {
    start: u32,
    data: &'a [u32],
    pos: u32,
    applied: usize,
    rejected: Option<u32>,
}

impl<'a> Loader<'a> {
    /// A loader writing `data` to words `start..start + data.len()`.
    pub fn new(start: u32, data: &'a [u32]) -> Self {
        Loader {
            start,
            data,
            pos: 0,
            applied: 0,
            rejected: None,
        }
    }

    /// The word for the current position, if it is in the window; advances.
    #[inline]
    fn next(&mut self) -> Option<u32> {
        let w = self
            .pos
            .checked_sub(self.start)
            .and_then(|off| self.data.get(off as usize).copied());
        self.pos = self.pos.wrapping_add(1);
        w
    }

    fn reject(&mut self) {
        if self.rejected.is_none() {
            self.rejected = Some(self.pos.wrapping_sub(1));
        }
    }

    fn accept(&mut self) {
        self.applied += 1;
    }

    /// Number of words consumed so far (the state's length after a full `load`).
    pub fn position(&self) -> u32 {
        self.pos
    }

    /// Number of words of the window stored.
    pub fn applied(&self) -> usize {
        self.applied
    }

    /// The index of the first word refused (invalid for its field), if any.
    pub fn rejected(&self) -> Option<u32> {
        self.rejected
    }

    /// A raw word (any value is valid).
    #[inline]
    pub fn u32(&mut self, v: &mut u32) {
        if let Some(w) = self.next() {
            *v = w;
            self.accept();
        }
    }

    /// A raw word that must be at most `max`.
    #[inline]
    pub fn u32_at_most(&mut self, v: &mut u32, max: u32) {
        if let Some(w) = self.next() {
            if w <= max {
                *v = w;
                self.accept();
            } else {
                self.reject();
            }
        }
    }

    /// A raw word with no bit outside `allowed` set (a word of flags and small fields).
    #[inline]
    pub fn u32_within_mask(&mut self, v: &mut u32, allowed: u32) {
        if let Some(w) = self.next() {
            if w & !allowed == 0 {
                *v = w;
                self.accept();
            } else {
                self.reject();
            }
        }
    }

    /// A word that must equal `expected` (a fingerprint); nothing is stored.
    #[inline]
    pub fn expect(&mut self, expected: u32) {
        if let Some(w) = self.next() {
            if w == expected {
                self.accept();
            } else {
                self.reject();
            }
        }
    }

    /// A raw word holding a float's bits: it must be a finite float.
    #[inline]
    pub fn f32_bits(&mut self, v: &mut u32) {
        if let Some(w) = self.next() {
            if f32::from_bits(w).is_finite() {
                *v = w;
                self.accept();
            } else {
                self.reject();
            }
        }
    }

    /// A float that must be finite.
    #[inline]
    pub fn f32(&mut self, x: &mut f32) {
        if let Some(w) = self.next() {
            let v = f32::from_bits(w);
            if v.is_finite() {
                *x = v;
                self.accept();
            } else {
                self.reject();
            }
        }
    }

    /// A float that must lie in `[lo, hi]`.
    #[inline]
    pub fn f32_in(&mut self, x: &mut f32, lo: f32, hi: f32) {
        if let Some(w) = self.next() {
            let v = f32::from_bits(w);
            if v >= lo && v <= hi {
                *x = v;
                self.accept();
            } else {
                self.reject();
            }
        }
    }

    /// Finite floats.
    pub fn f32s(&mut self, xs: &mut [f32]) {
        for x in xs {
            self.f32(x);
        }
    }

    /// Floats in `[lo, hi]`.
    pub fn f32s_in(&mut self, xs: &mut [f32], lo: f32, hi: f32) {
        for x in xs {
            self.f32_in(x, lo, hi);
        }
    }

    /// A flag: the word must be 0 or 1.
    #[inline]
    pub fn bool(&mut self, b: &mut bool) {
        if let Some(w) = self.next() {
            match w {
                0 => {
                    *b = false;
                    self.accept();
                }
                1 => {
                    *b = true;
                    self.accept();
                }
                _ => self.reject(),
            }
        }
    }

    /// A small index: the word must be below `bound`.
    #[inline]
    pub fn u8_below(&mut self, v: &mut u8, bound: u8) {
        if let Some(w) = self.next() {
            match u8::try_from(w) {
                Ok(w) if w < bound => {
                    *v = w;
                    self.accept();
                }
                _ => self.reject(),
            }
        }
    }

    /// A generator's 4 state words (any value: the all-zero state is mapped to a
    /// working one by [`Rng::from_state`]). Words outside the window keep their value.
    pub fn rng(&mut self, r: &mut Rng) {
        let mut s = r.state();
        for w in s.iter_mut() {
            self.u32(w);
        }
        *r = Rng::from_state(s);
    }
}

/// Why a state write was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum StateError {
    /// The window reaches past the end of the state.
    OutOfRange {
        /// First word of the window.
        start: u32,
        /// Its length.
        len: u32,
        /// Number of words of the state.
        words: u32,
    },
    /// A word is not a valid value for its field (non-finite float, flag not 0/1,
    /// index out of bounds, another controller's fingerprint); it was not stored.
    InvalidWord {
        /// Index of the first refused word.
        index: u32,
    },
}

impl core::fmt::Display for StateError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            StateError::OutOfRange { start, len, words } => write!(
                f,
                "state window {start}..{} is outside the state's {words} words",
                u64::from(*start) + u64::from(*len)
            ),
            StateError::InvalidWord { index } => {
                write!(f, "state word {index} is not a valid value for its field")
            }
        }
    }
}

impl core::error::Error for StateError {}

/// Reads words `start..start + out.len()` of `p`'s state into `out`; returns the number
/// read (fewer when the window reaches past the end).
pub fn read_words<P: Persist + ?Sized>(p: &P, start: u32, out: &mut [u32]) -> usize {
    let mut s = Saver::new(start, out);
    p.save(&mut s);
    s.written()
}

/// Writes `data` to words `start..` of `p`'s state, validating every word.
///
/// # Errors
/// [`StateError::OutOfRange`] (nothing written) if the window reaches past the end;
/// [`StateError::InvalidWord`] if a word is invalid for its field (that word is not
/// stored; the valid words of the window are).
pub fn write_words<P: Persist + ?Sized>(
    p: &mut P,
    start: u32,
    data: &[u32],
) -> Result<(), StateError> {
    let len = u32::try_from(data.len()).unwrap_or(u32::MAX);
    if u64::from(start) + u64::from(len) > u64::from(P::WORDS) {
        return Err(StateError::OutOfRange {
            start,
            len,
            words: P::WORDS,
        });
    }
    let mut l = Loader::new(start, data);
    p.load(&mut l);
    match l.rejected() {
        Some(index) => Err(StateError::InvalidWord { index }),
        None => Ok(()),
    }
}

/// CRC-32 ([`protocol::crc32_words`] convention: words as little-endian bytes) of `p`'s
/// whole state, in one pass.
pub fn state_crc<P: Persist + ?Sized>(p: &P) -> u32 {
    let mut crc = protocol::Crc32::new();
    let mut buf = [0u32; 32];
    let mut start = 0u32;
    while start < P::WORDS {
        let n = read_words(p, start, &mut buf);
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

impl Persist for Rng {
    const WORDS: u32 = 4;
    fn save(&self, s: &mut Saver<'_>) {
        s.rng(self);
    }
    fn load(&mut self, l: &mut Loader<'_>) {
        l.rng(self);
    }
}

impl<const N: usize> Persist for [f32; N] {
    const WORDS: u32 = count_u32(N);
    fn save(&self, s: &mut Saver<'_>) {
        s.f32s(self);
    }
    fn load(&mut self, l: &mut Loader<'_>) {
        l.f32s(self);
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

    struct Toy {
        a: f32,
        flag: bool,
        idx: u8,
        w: [f32; 3],
        rng: Rng,
    }

    impl Persist for Toy {
        const WORDS: u32 = 1 + 1 + 1 + 3 + 4;
        fn save(&self, s: &mut Saver<'_>) {
            s.f32(self.a);
            s.bool(self.flag);
            s.u32(u32::from(self.idx));
            s.f32s(&self.w);
            s.rng(&self.rng);
        }
        fn load(&mut self, l: &mut Loader<'_>) {
            l.f32(&mut self.a);
            l.bool(&mut self.flag);
            l.u8_below(&mut self.idx, 3);
            l.f32s(&mut self.w);
            l.rng(&mut self.rng);
        }
    }

    fn toy(seed: u64) -> Toy {
        Toy {
            a: seed as f32,
            flag: seed % 2 == 1,
            idx: (seed % 3) as u8,
            w: [0.1, -0.2, seed as f32],
            rng: Rng::new(seed),
        }
    }

    #[test]
    fn save_length_matches_declared_words() {
        let t = toy(1);
        let mut s = Saver::new(0, &mut []);
        t.save(&mut s);
        assert_eq!(s.position(), Toy::WORDS);
    }

    #[test]
    fn whole_and_windowed_round_trips_agree() {
        let a = toy(5);
        let mut all = [0u32; Toy::WORDS as usize];
        assert_eq!(read_words(&a, 0, &mut all), Toy::WORDS as usize);
        let mut b = toy(2);
        // Write in two windows of odd sizes.
        write_words(&mut b, 0, &all[..4]).unwrap();
        write_words(&mut b, 4, &all[4..]).unwrap();
        let mut back = [0u32; Toy::WORDS as usize];
        read_words(&b, 0, &mut back);
        assert_eq!(all, back);
        assert_eq!(state_crc(&a), protocol::crc32_words(&all));
        assert_eq!(state_crc(&b), state_crc(&a));
    }

    #[test]
    fn invalid_words_are_refused_and_not_stored() {
        let mut t = toy(4);
        assert_eq!(
            write_words(&mut t, 0, &[f32::NAN.to_bits()]),
            Err(StateError::InvalidWord { index: 0 })
        );
        assert_eq!(t.a, 4.0);
        assert_eq!(
            write_words(&mut t, 1, &[2, 7]),
            Err(StateError::InvalidWord { index: 1 })
        );
        assert_eq!(
            write_words(&mut t, 2, &[3]),
            Err(StateError::InvalidWord { index: 2 })
        );
        assert_eq!(
            write_words(&mut t, 9, &[0, 0]),
            Err(StateError::OutOfRange {
                start: 9,
                len: 2,
                words: Toy::WORDS
            })
        );
        assert_eq!(write_words(&mut t, 2, &[2]), Ok(()));
        assert_eq!(t.idx, 2);
    }
}
