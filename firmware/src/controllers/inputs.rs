//! [`Inputs`]: one tick's sensor readings after validation at the boundary.
//!
//! The control loop turns every [`protocol::SensorFrame`] into an [`Inputs`] with
//! [`Inputs::from_frame`] before any controller sees it. After that, every value a
//! controller reads is finite and in `[0, 1]`, and every count is the one the controller
//! declared in its [`SensorShape`]; nothing downstream re-checks or can panic on them.

use core::fmt;

use protocol::{MAX_BUMP, MAX_EXTRA, MAX_LIGHT, MAX_RANGE, SensorFrame};

/// How many readings of each type a controller expects in every frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct SensorShape {
    /// Bump / tactile sensors.
    pub bump: u8,
    /// Range finders.
    pub range: u8,
    /// Light sensors.
    pub light: u8,
    /// Extra channels (go-signal, …).
    pub extra: u8,
}

impl SensorShape {
    /// The ch. 6/7 robot: 4 bump, 4 range, 4 light, no extra channel.
    pub const CRILL: SensorShape = SensorShape {
        bump: 4,
        range: 4,
        light: 4,
        extra: 0,
    };

    /// Whether every count fits the protocol's capacities.
    pub const fn fits_protocol(&self) -> bool {
        self.bump as usize <= MAX_BUMP
            && self.range as usize <= MAX_RANGE
            && self.light as usize <= MAX_LIGHT
            && self.extra as usize <= MAX_EXTRA
    }

    /// Number of network inputs of this shape: `light + range + bump + extra`.
    pub const fn net_inputs(&self) -> usize {
        self.light as usize + self.range as usize + self.bump as usize + self.extra as usize
    }
}

impl fmt::Display for SensorShape {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} bump, {} range, {} light, {} extra",
            self.bump, self.range, self.light, self.extra
        )
    }
}

/// A frame whose sensor counts differ from what the controller expects.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct ShapeError {
    /// What the controller expects.
    pub expected: SensorShape,
    /// What the frame carried (counts saturate at 255).
    pub got: SensorShape,
}

impl fmt::Display for ShapeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "sensor frame has {}, the controller expects {}",
            self.got, self.expected
        )
    }
}

impl core::error::Error for ShapeError {}

/// Validated sensor readings of one tick (see the module docs).
///
/// Invariants (established by the constructors, relied on everywhere else): every
/// float is finite and in `[0, 1]`; the `n_*` counts are at most the arrays' lengths.
#[derive(Debug, Clone, PartialEq)]
pub struct Inputs {
    bump: [bool; MAX_BUMP],
    range: [f32; MAX_RANGE],
    light: [f32; MAX_LIGHT],
    extra: [f32; MAX_EXTRA],
    n_bump: u8,
    n_range: u8,
    n_light: u8,
    n_extra: u8,
}

/// `x` forced into `[0, 1]`: NaN → 0, `±∞` and out-of-range values clamped. The flag
/// says whether the value had to be changed.
#[inline]
pub fn sanitize_unit(x: f32) -> (f32, bool) {
    if x.is_nan() || x < 0.0 {
        (0.0, true)
    } else if x > 1.0 {
        (1.0, true)
    } else {
        (x, false)
    }
}

/// Writes `src` to the front of `*out` as far as it reaches and advances `*out` past what
/// was written; returns the number written.
#[inline]
fn copy_into(out: &mut &mut [f32], src: impl Iterator<Item = f32>) -> usize {
    let mut n = 0;
    for (d, v) in out.iter_mut().zip(src) {
        *d = v;
        n += 1;
    }
    let taken = core::mem::take(out);
    *out = taken.get_mut(n..).unwrap_or_default();
    n
}

fn count(n: usize) -> u8 {
    u8::try_from(n).unwrap_or(u8::MAX)
}

#[inline]
fn fill(dst: &mut [f32], src: &[f32], changed: &mut u32) {
    for (d, s) in dst.iter_mut().zip(src.iter()) {
        let (v, c) = sanitize_unit(*s);
        *d = v;
        *changed += u32::from(c);
    }
}

impl Inputs {
    /// No readings at all (the shape `0, 0, 0, 0`).
    pub const EMPTY: Inputs = Inputs {
        bump: [false; MAX_BUMP],
        range: [0.0; MAX_RANGE],
        light: [0.0; MAX_LIGHT],
        extra: [0.0; MAX_EXTRA],
        n_bump: 0,
        n_range: 0,
        n_light: 0,
        n_extra: 0,
    };

    /// Validates raw readings against `shape`: the counts must equal the shape's (else
    /// [`ShapeError`], nothing is read), every float is then forced into `[0, 1]`
    /// ([`sanitize_unit`]). Returns the inputs and the number of values that had to be
    /// changed.
    ///
    /// # Errors
    /// [`ShapeError`] if any count differs from `shape` (or exceeds the protocol's
    /// capacities).
    pub fn new(
        shape: SensorShape,
        bump: &[bool],
        range: &[f32],
        light: &[f32],
        extra: &[f32],
    ) -> Result<(Inputs, u32), ShapeError> {
        let got = SensorShape {
            bump: count(bump.len()),
            range: count(range.len()),
            light: count(light.len()),
            extra: count(extra.len()),
        };
        if got != shape
            || !shape.fits_protocol()
            || bump.len() > MAX_BUMP
            || range.len() > MAX_RANGE
            || light.len() > MAX_LIGHT
            || extra.len() > MAX_EXTRA
        {
            return Err(ShapeError {
                expected: shape,
                got,
            });
        }
        let mut out = Inputs::EMPTY;
        let mut changed = 0u32;
        for (d, s) in out.bump.iter_mut().zip(bump.iter()) {
            *d = *s;
        }
        fill(&mut out.range, range, &mut changed);
        fill(&mut out.light, light, &mut changed);
        fill(&mut out.extra, extra, &mut changed);
        out.n_bump = got.bump;
        out.n_range = got.range;
        out.n_light = got.light;
        out.n_extra = got.extra;
        Ok((out, changed))
    }

    /// [`Inputs::new`] on the readings of a decoded frame.
    ///
    /// # Errors
    /// [`ShapeError`] if the frame's counts differ from `shape`.
    #[inline]
    pub fn from_frame(
        frame: &SensorFrame,
        shape: SensorShape,
    ) -> Result<(Inputs, u32), ShapeError> {
        Inputs::new(shape, &frame.bump, &frame.range, &frame.light, &frame.extra)
    }

    /// The shape of these inputs.
    pub const fn shape(&self) -> SensorShape {
        SensorShape {
            bump: self.n_bump,
            range: self.n_range,
            light: self.n_light,
            extra: self.n_extra,
        }
    }

    /// Bump readings (true = touching).
    pub fn bump(&self) -> &[bool] {
        self.bump.get(..self.n_bump as usize).unwrap_or(&[])
    }

    /// Range readings, normalised distance in `[0, 1]` (1 = nothing within range).
    pub fn range(&self) -> &[f32] {
        self.range.get(..self.n_range as usize).unwrap_or(&[])
    }

    /// Light readings in `[0, 1]`.
    pub fn light(&self) -> &[f32] {
        self.light.get(..self.n_light as usize).unwrap_or(&[])
    }

    /// Extra channels in `[0, 1]`.
    pub fn extra(&self) -> &[f32] {
        self.extra.get(..self.n_extra as usize).unwrap_or(&[])
    }

    /// Whether any bump sensor is touching.
    pub fn any_contact(&self) -> bool {
        self.bump().iter().any(|b| *b)
    }

    /// Writes the network input vector `[light.., range.., bump.., extra..]` (bump as
    /// 0.0 / 1.0) into `out`, as far as `out` reaches; returns the number written. The
    /// order is the project's decided 12-input layout `[light 0..4, range 0..4,
    /// bump 0..4]`.
    pub fn write_net_inputs(&self, out: &mut [f32]) -> usize {
        // One plain loop per kind (a chain of four iterators does not optimise well,
        // and this runs for every module on every tick).
        let mut rest = out;
        let mut n = 0;
        for src in [self.light(), self.range()] {
            n += copy_into(&mut rest, src.iter().copied());
        }
        n += copy_into(
            &mut rest,
            self.bump().iter().map(|b| if *b { 1.0 } else { 0.0 }),
        );
        n += copy_into(&mut rest, self.extra().iter().copied());
        n
    }

    /// The network input vector as an array of `N` (unused tail zero; see
    /// [`Inputs::write_net_inputs`]).
    pub fn net_inputs<const N: usize>(&self) -> [f32; N] {
        let mut out = [0.0; N];
        self.write_net_inputs(&mut out);
        out
    }
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;

    #[test]
    fn sanitises_every_bad_float_and_counts_it() {
        let shape = SensorShape::CRILL;
        let (inp, changed) = Inputs::new(
            shape,
            &[true, false, false, true],
            &[f32::NAN, 0.5, -3.0, f32::INFINITY],
            &[f32::NEG_INFINITY, 1.5, 0.25, 1.0],
            &[],
        )
        .unwrap();
        assert_eq!(changed, 5);
        assert_eq!(inp.range(), &[0.0, 0.5, 0.0, 1.0]);
        assert_eq!(inp.light(), &[0.0, 1.0, 0.25, 1.0]);
        let v: [f32; 12] = inp.net_inputs();
        assert_eq!(
            v,
            [0.0, 1.0, 0.25, 1.0, 0.0, 0.5, 0.0, 1.0, 1.0, 0.0, 0.0, 1.0]
        );
        assert!(inp.any_contact());
    }

    #[test]
    fn wrong_counts_are_refused_with_both_shapes() {
        let e =
            Inputs::new(SensorShape::CRILL, &[false; 4], &[0.5; 3], &[0.5; 4], &[]).unwrap_err();
        assert_eq!(e.got.range, 3);
        assert_eq!(e.expected, SensorShape::CRILL);
        let text = std::format!("{e}");
        assert!(
            text.contains("3 range") && text.contains("4 range"),
            "{text}"
        );
    }
}
