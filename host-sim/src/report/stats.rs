//! Descriptive statistics and Welch's unequal-variance t-test.
//!
//! - [`mean`], [`sd`] (sample standard deviation, `n − 1` in the denominator);
//! - [`welch`]: Welch's t statistic, the Welch–Satterthwaite degrees of freedom and the
//!   two-sided p-value from the Student-t distribution ([`student_t_two_sided_p`]);
//! - [`binomial_at_least`]: the one-sided binomial test.
//!
//! The distribution functions are [`statrs`]' (its regularized incomplete beta
//! function); this module only checks the domains and turns NaNs into `None`. Against
//! exact values, statrs' binomial tails (`n ≤ 80`, `p = ½`) are within a relative
//! 5e-13 (median 2e-14) and its two-sided t p-values within 4e-14: far below the
//! digits any report prints; full-precision JSON fields may differ from the former
//! hand-written code in the 14th significant digit.
//!
//! Everything is plain `f64` arithmetic with no randomness: same input ⇒ same output,
//! bit for bit. Functions return `None` where a statistic is undefined (too few
//! samples, zero variance in both groups, non-finite input) instead of a NaN.

use statrs::distribution::{Binomial, ContinuousCDF, DiscreteCDF, StudentsT};

/// Arithmetic mean; `None` for an empty slice or a non-finite result.
pub fn mean(xs: &[f64]) -> Option<f64> {
    if xs.is_empty() {
        return None;
    }
    let m = xs.iter().sum::<f64>() / xs.len() as f64;
    m.is_finite().then_some(m)
}

/// Sample variance (`n − 1` denominator); `None` for fewer than two values.
pub fn variance(xs: &[f64]) -> Option<f64> {
    if xs.len() < 2 {
        return None;
    }
    let m = mean(xs)?;
    let ss: f64 = xs.iter().map(|x| (x - m) * (x - m)).sum();
    let v = ss / (xs.len() - 1) as f64;
    v.is_finite().then_some(v)
}

/// Sample standard deviation (`n − 1` denominator); `None` for fewer than two values.
pub fn sd(xs: &[f64]) -> Option<f64> {
    variance(xs).map(f64::sqrt)
}

/// The median (mean of the two middle values for an even count); `None` if empty or
/// any value is NaN.
pub fn median(xs: &[f64]) -> Option<f64> {
    if xs.is_empty() || xs.iter().any(|x| x.is_nan()) {
        return None;
    }
    let mut v = xs.to_vec();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    Some(if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    })
}

/// Quantile `q` in `[0, 1]` by linear interpolation between order statistics (type 7,
/// the default of R and NumPy); `None` if empty, `q` outside `[0, 1]` or a NaN value.
pub fn quantile(xs: &[f64], q: f64) -> Option<f64> {
    if xs.is_empty() || !(0.0..=1.0).contains(&q) || xs.iter().any(|x| x.is_nan()) {
        return None;
    }
    let mut v = xs.to_vec();
    v.sort_by(f64::total_cmp);
    let h = (v.len() - 1) as f64 * q;
    let lo = h.floor() as usize;
    let hi = h.ceil() as usize;
    Some(v[lo] + (h - lo as f64) * (v[hi] - v[lo]))
}

/// The result of [`welch`].
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Welch {
    /// `t = (mean_a − mean_b) / sqrt(var_a/n_a + var_b/n_b)`.
    pub t: f64,
    /// Welch–Satterthwaite degrees of freedom.
    pub df: f64,
    /// Two-sided p-value, `P(|T_df| ≥ |t|)`.
    pub p: f64,
}

/// Welch's t-test of two independent samples with possibly unequal variances.
///
/// `None` when either sample has fewer than two values, when both variances are zero
/// (the statistic is undefined), or on non-finite input.
pub fn welch(a: &[f64], b: &[f64]) -> Option<Welch> {
    let (ma, mb) = (mean(a)?, mean(b)?);
    let (va, vb) = (variance(a)?, variance(b)?);
    let (na, nb) = (a.len() as f64, b.len() as f64);
    let (sa, sb) = (va / na, vb / nb);
    let se2 = sa + sb;
    if se2 <= 0.0 || !se2.is_finite() {
        return None;
    }
    let t = (ma - mb) / se2.sqrt();
    let df = se2 * se2 / (sa * sa / (na - 1.0) + sb * sb / (nb - 1.0));
    let p = student_t_two_sided_p(t, df)?;
    (t.is_finite() && df.is_finite()).then_some(Welch { t, df, p })
}

/// Two-sided p-value `P(|T| ≥ |t|)` of Student's t with `df > 0` degrees of freedom
/// (`df` need not be an integer), from [`statrs`]' Student-t distribution.
pub fn student_t_two_sided_p(t: f64, df: f64) -> Option<f64> {
    if df.is_nan() || df <= 0.0 || t.is_nan() || !df.is_finite() {
        return None;
    }
    if t.is_infinite() {
        return Some(0.0);
    }
    let dist = StudentsT::new(0.0, 1.0, df).ok()?;
    let p = 2.0 * dist.sf(t.abs());
    p.is_finite().then(|| p.clamp(0.0, 1.0))
}

/// The cumulative distribution function of Student's t with `df > 0` degrees of
/// freedom at `t`.
pub fn student_t_cdf(t: f64, df: f64) -> Option<f64> {
    let p = student_t_two_sided_p(t, df)?;
    Some(if t >= 0.0 { 1.0 - 0.5 * p } else { 0.5 * p })
}

/// One-sided binomial test: `P(X ≥ k)` for `X ~ Binomial(n, p)`, from [`statrs`]'
/// binomial distribution. `None` for `p` outside `[0, 1]`.
pub fn binomial_at_least(k: u32, n: u32, p: f64) -> Option<f64> {
    let dist = Binomial::new(p, u64::from(n)).ok()?;
    Some(match k {
        0 => 1.0,
        k if k > n => 0.0,
        // P(X ≥ k) = P(X > k − 1)
        k => dist.sf(u64::from(k - 1)).clamp(0.0, 1.0),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol
    }

    #[test]
    fn mean_sd_median_of_known_samples() {
        let xs = [2.0, 4.0, 4.0, 4.0, 5.0, 5.0, 7.0, 9.0];
        assert_eq!(mean(&xs), Some(5.0));
        // sample variance: 32 / 7
        assert!(close(variance(&xs).unwrap(), 32.0 / 7.0, 1e-12));
        assert!(close(sd(&xs).unwrap(), (32.0f64 / 7.0).sqrt(), 1e-12));
        assert_eq!(median(&xs), Some(4.5));
        assert_eq!(median(&[3.0, 1.0, 2.0]), Some(2.0));
        assert_eq!(quantile(&[1.0, 2.0, 3.0, 4.0, 5.0], 0.25), Some(2.0));
        assert_eq!(quantile(&[1.0, 2.0], 0.5), Some(1.5));
        assert_eq!(mean(&[]), None);
        assert_eq!(sd(&[1.0]), None);
        assert_eq!(quantile(&[1.0], 1.5), None);
    }

    #[test]
    fn binomial_tail_of_known_counts() {
        // P(X ≥ 8), X ~ B(10, ½) = (45 + 10 + 1) / 1024
        assert!(close(
            binomial_at_least(8, 10, 0.5).unwrap(),
            56.0 / 1024.0,
            1e-14
        ));
        // P(X ≥ 1), X ~ B(5, ½) = 1 − 1/32
        assert!(close(
            binomial_at_least(1, 5, 0.5).unwrap(),
            31.0 / 32.0,
            1e-14
        ));
        // P(X ≥ 3), X ~ B(4, 0.3) = 4·0.3³·0.7 + 0.3⁴
        let want = 4.0 * 0.3f64.powi(3) * 0.7 + 0.3f64.powi(4);
        assert!(close(binomial_at_least(3, 4, 0.3).unwrap(), want, 1e-14));
        assert_eq!(binomial_at_least(0, 7, 0.5), Some(1.0));
        assert_eq!(binomial_at_least(8, 7, 0.5), Some(0.0));
        assert!(close(
            binomial_at_least(7, 7, 0.5).unwrap(),
            1.0 / 128.0,
            1e-14
        ));
        assert_eq!(binomial_at_least(1, 7, 1.5), None);
    }

    #[test]
    fn student_t_cdf_closed_forms_df1_df2() {
        for &t in &[-30.0f64, -2.0, -0.5, 0.0, 0.3, 1.0, 4.0, 100.0] {
            let cauchy = 0.5 + t.atan() / std::f64::consts::PI;
            assert!(
                close(student_t_cdf(t, 1.0).unwrap(), cauchy, 1e-12),
                "df1 {t}"
            );
            let df2 = 0.5 + t / (2.0 * (2.0 + t * t).sqrt());
            assert!(close(student_t_cdf(t, 2.0).unwrap(), df2, 1e-12), "df2 {t}");
        }
    }

    #[test]
    fn student_t_critical_values_from_tables() {
        // two-sided 5 % critical values
        for &(df, t) in &[
            (1.0, 12.706_204_736),
            (5.0, 2.570_581_836),
            (10.0, 2.228_138_852),
            (30.0, 2.042_272_456),
            (120.0, 1.979_930_405),
        ] {
            let p = student_t_two_sided_p(t, df).unwrap();
            assert!(close(p, 0.05, 1e-8), "df {df}: p {p}");
        }
        // two-sided 1 % at df 30
        assert!(close(
            student_t_two_sided_p(2.749_995_654, 30.0).unwrap(),
            0.01,
            1e-8
        ));
        assert_eq!(student_t_two_sided_p(0.0, 7.0), Some(1.0));
        assert_eq!(student_t_two_sided_p(1.0, 0.0), None);
        assert_eq!(student_t_two_sided_p(f64::INFINITY, 3.0), Some(0.0));
    }

    #[test]
    fn welch_matches_the_textbook_example() {
        // Welch's t-test, Wikipedia example 1 (t ≈ −2.46, ν ≈ 25.0, p ≈ 0.021). The
        // reference df and p below were computed independently (Python, `statistics`
        // and a numerical integration of the Student-t density, no incomplete beta).
        let a = [
            27.5, 21.0, 19.0, 23.6, 17.0, 17.9, 16.9, 20.1, 21.9, 22.6, 23.1, 19.6, 19.0, 21.7,
            21.4,
        ];
        let b = [
            27.1, 22.0, 20.8, 23.4, 23.4, 23.5, 25.8, 22.0, 24.8, 20.2, 21.9, 22.1, 22.9, 20.5,
            24.4,
        ];
        let w = welch(&a, &b).unwrap();
        assert!(close(w.t, -2.455_356_398_286, 1e-9), "t {}", w.t);
        assert!(close(w.df, 24.988_529_290_231, 1e-9), "df {}", w.df);
        assert!(close(w.p, 0.021_378_001_46, 1e-8), "p {}", w.p);
        // symmetric in the sign of t
        let v = welch(&b, &a).unwrap();
        assert_eq!(v.t, -w.t);
        assert_eq!(v.p.to_bits(), w.p.to_bits());
    }

    #[test]
    fn welch_df_reduces_to_pooled_for_equal_sizes_and_variances() {
        // equal n and equal variance: df = 2n − 2; t = −10/√(5/6); p by numerical
        // integration of the t density with 6 df: 3.4364028e-5
        let a = [1.0, 2.0, 3.0, 4.0];
        let b = [11.0, 12.0, 13.0, 14.0];
        let w = welch(&a, &b).unwrap();
        assert!(close(w.df, 6.0, 1e-12));
        assert!(close(w.t, -10.954_451_150_103, 1e-9), "t {}", w.t);
        assert!(close(w.p, 3.436_402_8e-5, 1e-11), "p {}", w.p);
    }

    #[test]
    fn welch_undefined_cases_are_none() {
        assert_eq!(welch(&[1.0], &[1.0, 2.0]), None);
        assert_eq!(welch(&[3.0, 3.0], &[3.0, 3.0]), None);
        // one group constant is fine
        assert!(welch(&[3.0, 3.0, 3.0], &[1.0, 2.0, 3.0]).is_some());
    }
}
