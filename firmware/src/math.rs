//! Scalar math for the nets: [`logistic`], [`exp`], [`tanh`] and [`softmax`].
//!
//! # Backends
//! The transcendental functions come from one place, the private `backend` module:
//! [`libm`] (exact to within an ulp or so, the default) or, with the cargo feature
//! `micromath`, the `micromath` crate's fast approximations (a few 1e-4 relative error,
//! no tables, smaller code). Everything else in the crate calls the functions here, so
//! switching the feature switches the whole crate.
//!
//! # Non-finite inputs (documented policy)
//! None of these functions ever returns NaN or ±∞, whatever the input:
//! - a NaN argument is read as `0.0` (so `logistic(NaN) = 0.5`, `exp(NaN) = 1.0`,
//!   `tanh(NaN) = 0.0`, and a NaN logit counts as a logit of 0 in [`softmax`]);
//! - `±∞` and huge arguments saturate (`logistic(+∞) = 1`, `logistic(−∞) = 0`,
//!   `exp(x)` for `x ≥ 88.72…` is `f32::MAX`, `exp(−∞) = 0`).

/// `n` as a `u8`, for counts and capacities known at build time. Call it only in a
/// const context (a `const` item or `const { … }`): a value over 255 then fails the
/// build at the assert instead of truncating.
#[allow(clippy::cast_possible_truncation)] // exact: `n <= u8::MAX`, asserted just before
pub(crate) const fn count_u8(n: usize) -> u8 {
    assert!(n <= u8::MAX as usize, "count does not fit in a u8");
    n as u8
}

/// `n` as a `u32`, for word counts known at build time. Const contexts only, like
/// [`count_u8`].
#[allow(clippy::cast_possible_truncation)] // exact: `n <= u32::MAX`, asserted just before
pub(crate) const fn count_u32(n: usize) -> u32 {
    assert!(n <= u32::MAX as usize, "count does not fit in a u32");
    n as u32
}

#[cfg(not(feature = "micromath"))]
mod backend {
    #[inline]
    pub(super) fn expf(x: f32) -> f32 {
        libm::expf(x)
    }
    #[inline]
    pub(super) fn tanhf(x: f32) -> f32 {
        libm::tanhf(x)
    }
}

#[cfg(feature = "micromath")]
mod backend {
    use micromath::F32Ext;
    #[inline]
    pub(super) fn expf(x: f32) -> f32 {
        // Explicit trait call: with std linked (tests) `x.exp()` would pick std's exact
        // inherent method instead.
        F32Ext::exp(x)
    }
    #[inline]
    pub(super) fn tanhf(x: f32) -> f32 {
        // micromath has no tanh: tanh(x) = 2·σ(2x) − 1.
        2.0 * super::logistic(2.0 * x) - 1.0
    }
}

/// Name of the math backend compiled in: `"libm"` or `"micromath"`.
pub const BACKEND: &str = if cfg!(feature = "micromath") {
    "micromath"
} else {
    "libm"
};

/// Largest argument whose `e^x` is still a finite `f32` (≈ 88.72).
pub const EXP_MAX_ARG: f32 = 88.722_83;

/// NaN → 0, everything else unchanged.
#[inline]
fn nan_to_zero(x: f32) -> f32 {
    if x.is_nan() { 0.0 } else { x }
}

/// `e^x`, always finite and `≥ 0`: NaN is read as 0 (→ 1.0), arguments above
/// [`EXP_MAX_ARG`] give `f32::MAX`, `−∞` gives 0.
#[inline]
pub fn exp(x: f32) -> f32 {
    let x = nan_to_zero(x);
    if x >= EXP_MAX_ARG {
        return f32::MAX;
    }
    if x < -104.0 {
        return 0.0;
    }
    let y = backend::expf(x);
    if y.is_finite() { y.max(0.0) } else { f32::MAX }
}

/// The logistic (sigmoid) function `1 / (1 + e^−x)`, in `[0, 1]`.
///
/// Computed in the numerically stable form (`e^x / (1 + e^x)` for `x < 0`), so no
/// intermediate overflows. `logistic(NaN) = 0.5`, `logistic(±∞) = 1 / 0`.
#[inline]
pub fn logistic(x: f32) -> f32 {
    let x = nan_to_zero(x);
    let y = if x >= 0.0 {
        1.0 / (1.0 + exp_nonpositive(-x))
    } else {
        let e = exp_nonpositive(x);
        e / (1.0 + e)
    };
    // Guards the approximate backend, whose exp may be off by a little near the ends.
    // With the exact backend `y` is in `[0, 1]` already (`e` is in `[0, 1]`), so the
    // clamp would change nothing.
    if cfg!(feature = "micromath") {
        y.clamp(0.0, 1.0)
    } else {
        y
    }
}

/// [`exp`]`(t)` for `t ≤ 0` (not NaN), the same value: the checks that cannot fire on
/// that range are left out (with the exact backend, `expf` is finite and in `[0, 1]`
/// for every such `t`; `logistic_matches_the_checked_formula` compares). The hot
/// path of [`logistic`].
#[inline]
fn exp_nonpositive(t: f32) -> f32 {
    if cfg!(feature = "micromath") {
        return exp(t);
    }
    if t < -104.0 { 0.0 } else { backend::expf(t) }
}

/// Derivative of the logistic expressed through its output: `s (1 − s)`.
#[inline]
pub fn logistic_deriv(s: f32) -> f32 {
    s * (1.0 - s)
}

/// Hyperbolic tangent, in `[−1, 1]`; `tanh(NaN) = 0`.
#[inline]
pub fn tanh(x: f32) -> f32 {
    let x = nan_to_zero(x);
    if x > 20.0 {
        return 1.0;
    }
    if x < -20.0 {
        return -1.0;
    }
    backend::tanhf(x).clamp(-1.0, 1.0)
}

/// In-place softmax `y_k = e^{x_k} / Σ_j e^{x_j}`, numerically stable (the maximum is
/// subtracted first). The result is finite, non-negative and sums to 1 (to rounding).
///
/// NaN logits are read as 0 and `±∞` as `±f32::MAX` before the maximum is taken, so a
/// `+∞` logit takes (a share of) all the mass. An empty slice is left alone.
pub fn softmax(xs: &mut [f32]) {
    if xs.is_empty() {
        return;
    }
    let mut max = -f32::MAX;
    for x in xs.iter_mut() {
        *x = nan_to_zero(*x).clamp(-f32::MAX, f32::MAX);
        if *x > max {
            max = *x;
        }
    }
    let mut sum = 0.0f32;
    for x in xs.iter_mut() {
        // x − max ≤ 0 (may be −∞ when the spread is huge: exp gives 0).
        *x = exp(*x - max);
        sum += *x;
    }
    // The maximum contributes exp(0) = 1, so sum ≥ 1 (the approximate backend gives
    // ≈ 1); the guard keeps the division safe regardless.
    if !(sum.is_finite() && sum > 0.0) {
        // Cannot panic; exact up to 2^24 elements, and the nets' softmax lengths are
        // output and gate counts (at most `protocol::MAX_OUTPUTS`/`MAX_GATE` = 4).
        #[allow(clippy::cast_precision_loss)]
        let u = 1.0 / xs.len() as f32;
        xs.iter_mut().for_each(|x| *x = u);
        return;
    }
    let inv = 1.0 / sum;
    xs.iter_mut().for_each(|x| *x *= inv);
}

#[cfg(test)]
mod tests {
    use super::*;

    /// [`logistic`] as first written: every check of [`exp`], then the clamp.
    fn logistic_reference(x: f32) -> f32 {
        let x = nan_to_zero(x);
        let y = if x >= 0.0 {
            1.0 / (1.0 + exp(-x))
        } else {
            let e = exp(x);
            e / (1.0 + e)
        };
        y.clamp(0.0, 1.0)
    }

    /// Bit patterns `0, step, 2·step, …` and every pattern of the ranges where the
    /// checks sit (around 0, ±88.7, ±104).
    fn logistic_same_on(step: usize) {
        let edges = [0.0f32, 88.72, -88.72, 104.0, -104.0, 87.3, -87.3];
        let near = edges.iter().flat_map(|e| {
            let b = e.to_bits();
            b.saturating_sub(1 << 16)..b.saturating_add(1 << 16)
        });
        for bits in (0..=u32::MAX).step_by(step).chain(near) {
            let x = f32::from_bits(bits);
            assert_eq!(
                logistic(x).to_bits(),
                logistic_reference(x).to_bits(),
                "logistic({x:e}) (bits {bits:#010x})"
            );
        }
    }

    #[test]
    fn logistic_matches_the_checked_formula() {
        logistic_same_on(4099);
    }

    /// Every one of the 2^32 inputs (a minute or two in release:
    /// `cargo test --release -p firmware --lib logistic_every_input -- --ignored`).
    #[test]
    #[ignore = "exhaustive: run in release"]
    fn logistic_every_input_matches_the_checked_formula() {
        logistic_same_on(1);
    }

    #[test]
    fn logistic_known_values() {
        assert_eq!(logistic(0.0), 0.5);
        assert!((logistic(1.0) - 0.731_058_6).abs() < 1e-3);
        assert!((logistic(-1.0) - 0.268_941_4).abs() < 1e-3);
        assert_eq!(logistic(f32::INFINITY), 1.0);
        assert_eq!(logistic(f32::NEG_INFINITY), 0.0);
        assert_eq!(logistic(f32::NAN), 0.5);
        assert!((logistic(2.0) + logistic(-2.0) - 1.0).abs() < 1e-3);
    }

    #[test]
    fn exp_is_always_finite() {
        for x in [
            f32::NAN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            1e30,
            -1e30,
            88.8,
            0.0,
        ] {
            let y = exp(x);
            assert!(y.is_finite() && y >= 0.0, "exp({x}) = {y}");
        }
        assert_eq!(exp(f32::NAN), 1.0);
        assert!((exp(1.0) - core::f32::consts::E).abs() < 2e-3);
    }

    #[test]
    fn tanh_bounds() {
        assert_eq!(tanh(f32::NAN), 0.0);
        assert_eq!(tanh(f32::INFINITY), 1.0);
        assert_eq!(tanh(f32::NEG_INFINITY), -1.0);
        assert!((tanh(0.5) - 0.462_117_16).abs() < 1e-3);
    }

    #[test]
    fn softmax_sums_to_one_and_is_shift_invariant() {
        let mut a = [1.0f32, 2.0, 3.0];
        let mut b = [1001.0f32, 1002.0, 1003.0];
        softmax(&mut a);
        softmax(&mut b);
        let s: f32 = a.iter().sum();
        assert!((s - 1.0).abs() < 1e-5);
        for (x, y) in a.iter().zip(b.iter()) {
            assert!((x - y).abs() < 1e-5);
        }
        assert!(a[2] > a[1] && a[1] > a[0]);
    }

    #[test]
    fn softmax_non_finite_logits() {
        let mut a = [f32::NAN, f32::INFINITY, f32::NEG_INFINITY, 0.0];
        softmax(&mut a);
        assert!(a.iter().all(|x| x.is_finite() && *x >= 0.0));
        assert!((a[1] - 1.0).abs() < 1e-6);
        let mut all_nan = [f32::NAN; 4];
        softmax(&mut all_nan);
        assert!(all_nan.iter().all(|x| (*x - 0.25).abs() < 1e-6));
        let mut empty: [f32; 0] = [];
        softmax(&mut empty);
    }
}
