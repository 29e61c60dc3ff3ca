//! Finite-difference gradient checks: does [`Net::gradient`] (and so [`Net::backward`])
//! compute `∂E/∂w` of `E = ½‖t − y‖²` for the net's current state?
//!
//! # Method (f32 nets, documented choices)
//! For every parameter `w_k` in [`Params`] order, on a clone of the net as it stood
//! *before* the forward pass (so a recurrent net sees the same context each time):
//! - backprop gradient `g_k` from one forward pass + [`Net::gradient`] with
//!   `δ = OutputActivation::sq_error_delta(y, t)`;
//! - numeric derivative by the five-point stencil
//!   `n_k = (−E(w+2ε) + 8E(w+ε) − 8E(w−ε) + E(w−2ε)) / (12h)`, `h = (w⁺² − w⁻²) / 4` from
//!   the perturbed values as actually stored in f32, `E` summed in f64 from the f32
//!   outputs;
//! - relative error `|g_k − n_k| / max(|g_k|, |n_k|, FLOOR)`.
//!
//! Why these numbers: the forward pass is f32, so every `E` carries rounding noise of
//! ~1e-8–1e-7; a difference quotient turns that into an absolute error `~noise / ε`,
//! which calls for a *large* `ε`. The five-point stencil's truncation error is O(ε⁴),
//! so `ε =` [`EPSILON`] `= 5e-2` keeps both terms near 1e-6 (measured: the plain
//! central difference bottoms out at ~4e-4 max relative error at ε = 1e-2, the
//! five-point stencil at 5e-2 gives ≤ 1e-4). `FLOOR =` [`DENOM_FLOOR`] `= 1e-2`:
//! gradients smaller than that are judged on their absolute error (≤ 1e-5 needed to pass
//! [`TOLERANCE`]), so tiny gradients cannot blow the ratio up while ordinary ones
//! (0.01–1 with the `±1` weights the checks use) are judged relatively.
//!
//! The checks run at several random points and for recurrent nets after a few steps,
//! with bias **on** (so bias gradients are checked too) and weights `±1` (so hidden
//! gradients are not vanishingly small). [`CHECKS`] lists one check per net type; add
//! a net by adding one line there.

use crate::nets::{
    Esrn, GateMlp, GateSrn, Hybrid, Jordan, Mlp, Narx, Net, OutputActivation, Params, Sdm, Slp,
    SlpFeedback, Srn,
};
use crate::rng::Rng;

/// Finite-difference step (see the module docs).
pub const EPSILON: f32 = 5e-2;
/// Floor of the relative error's denominator.
pub const DENOM_FLOOR: f32 = 1e-2;
/// What every net must achieve: max relative error below this — `1e-3` with the
/// default libm backend. With the `micromath` feature the forward pass uses an
/// approximate `exp` (≤ 2.4e-3 relative error, logistic ≤ 5.3e-4 absolute, measured)
/// whose local slope is not the `s (1 − s)` backprop uses, so finite differences
/// disagree by 1–28 % (measured; the most for the enhanced SRN, whose 14 logistic
/// outputs give the mismatch the most places to show); the tolerance there is `0.5`,
/// which only catches gross errors. The libm build is the one that verifies backprop.
pub const TOLERANCE: f32 = if cfg!(feature = "micromath") {
    0.5
} else {
    1e-3
};
/// Random points (input/target pairs, consecutive time steps) per check.
pub const POINTS: usize = 6;
/// Initial weight range of the checked nets.
pub const CHECK_INIT: f32 = 1.0;

/// `½‖t − y‖²` in f64.
fn sq_error_f64<const O: usize>(y: &[f32; O], t: &[f32; O]) -> f64 {
    y.iter()
        .zip(t.iter())
        .map(|(y, t)| {
            let d = f64::from(*t) - f64::from(*y);
            0.5 * d * d
        })
        .sum()
}

/// Relative error as documented in the module docs.
#[inline]
pub fn rel_error(backprop: f32, numeric: f32) -> f32 {
    let den = backprop.abs().max(numeric.abs()).max(DENOM_FLOOR);
    let r = (backprop - numeric).abs() / den;
    if r.is_nan() { f32::INFINITY } else { r }
}

/// Max relative error over all parameters of `net` at its current state for one
/// input `x` and target `t` (`net` itself is not changed).
pub fn check_point<const I: usize, const O: usize, N: Net<I, O>>(
    net: &N,
    x: &[f32; I],
    t: &[f32; O],
) -> f32 {
    check_point_aux(net, x, t, &|_| 0.0)
}

/// [`check_point`] for a net whose `backward` descends `½‖t − y‖² + aux`, where
/// `aux(net)` is an extra error term the net computes itself from its state after the
/// forward pass (e.g. the enhanced SRN's auto-associative predictor error).
pub fn check_point_aux<const I: usize, const O: usize, N: Net<I, O>>(
    net: &N,
    x: &[f32; I],
    t: &[f32; O],
    aux: &impl Fn(&N) -> f64,
) -> f32 {
    let mut probe = net.clone();
    let y = probe.forward(x);
    let d = <N::Act as OutputActivation>::sq_error_delta(&y, t);
    let mut g = <N::Params as Params>::zeroed();
    probe.gradient(&d, &mut g);

    let mut worst = 0.0f32;
    let mut k = 0usize;
    while let Some(w0) = net.params().get(k) {
        let e_at = |w: f32| -> f64 {
            let mut c = net.clone();
            c.params_mut().set(k, w);
            let y = c.forward(x);
            sq_error_f64(&y, t) + aux(&c)
        };
        // Five-point stencil on the f32 grid actually stored.
        let (wp, wm) = (w0 + EPSILON, w0 - EPSILON);
        let (wpp, wmm) = (w0 + 2.0 * EPSILON, w0 - 2.0 * EPSILON);
        let h = (f64::from(wpp) - f64::from(wmm)) / 4.0;
        // Deliberate rounding: the f64 reference derivative, compared in f32.
        #[allow(clippy::cast_possible_truncation)]
        let numeric =
            ((-e_at(wpp) + 8.0 * e_at(wp) - 8.0 * e_at(wm) + e_at(wmm)) / (12.0 * h)) as f32;
        let backprop = g.get(k).unwrap_or(f32::NAN);
        worst = worst.max(rel_error(backprop, numeric));
        k += 1;
    }
    worst
}

/// Max relative error of `net` over [`POINTS`] random input/target pairs drawn from
/// `rng` (inputs in [0, 1), targets in [0.1, 0.9)); between points the net is
/// forwarded (advancing recurrent context) and trained a little (moving the weights).
pub fn check_net<const I: usize, const O: usize, N: Net<I, O>>(net: N, rng: &mut Rng) -> f32 {
    check_net_aux(net, rng, &|_| 0.0)
}

/// [`check_net`] with an extra error term (see [`check_point_aux`]).
pub fn check_net_aux<const I: usize, const O: usize, N: Net<I, O>>(
    mut net: N,
    rng: &mut Rng,
    aux: &impl Fn(&N) -> f64,
) -> f32 {
    let mut worst = 0.0f32;
    for _ in 0..POINTS {
        let x: [f32; I] = core::array::from_fn(|_| rng.next_f32());
        let mut t: [f32; O] = core::array::from_fn(|_| rng.uniform_f32(0.1, 0.9));
        if <N::Act as OutputActivation>::NAME == "softmax" {
            let s: f32 = t.iter().sum();
            t.iter_mut().for_each(|v| *v /= s);
        }
        worst = worst.max(check_point_aux(&net, &x, &t, aux));
        let y = net.forward(&x);
        let d = <N::Act as OutputActivation>::sq_error_delta(&y, &t);
        let _ = net.backward(&d, 0.1);
    }
    worst
}

/// Seed of every built-in check (fixed: the checks are deterministic).
pub const CHECK_SEED: u64 = 0x6772_6164;

fn check_with<const I: usize, const O: usize, N: Net<I, O>>(
    make: impl FnOnce(&mut Rng) -> N,
) -> f32 {
    let mut rng = Rng::new(CHECK_SEED);
    let mut net = make(&mut rng);
    net.set_bias(true);
    check_net(net, &mut rng)
}

/// `Slp<12, 3>`.
pub fn gradient_check_slp() -> f32 {
    check_with(|r| Slp::<12, 3>::new(r, CHECK_INIT))
}

/// `SlpFeedback<12, 3>` (feedback from activations).
pub fn gradient_check_slp_feedback() -> f32 {
    check_with(|r| SlpFeedback::<12, 3>::new(r, CHECK_INIT))
}

/// `Mlp<12, 4, 3>`.
pub fn gradient_check_mlp() -> f32 {
    check_with(|r| Mlp::<12, 4, 3>::new(r, CHECK_INIT))
}

/// `Srn<12, 4, 3>`.
pub fn gradient_check_srn() -> f32 {
    check_with(|r| Srn::<12, 4, 3>::new(r, CHECK_INIT))
}

/// `GateMlp<12, 4, 3>` (softmax outputs).
pub fn gradient_check_gate_mlp() -> f32 {
    check_with(|r| GateMlp::<12, 4, 3>::new(r, CHECK_INIT))
}

/// `GateSrn<12, 4, 3>` (softmax outputs).
pub fn gradient_check_gate_srn() -> f32 {
    check_with(|r| GateSrn::<12, 4, 3>::new(r, CHECK_INIT))
}

/// `Esrn<12, 4, 2, 12>` (study 2 size, γ = 0.3): the error includes the
/// auto-associative predictor term its `backward` descends.
pub fn gradient_check_esrn() -> f32 {
    let mut rng = Rng::new(CHECK_SEED);
    let net = Esrn::<12, 4, 2, 12>::new(&mut rng, CHECK_INIT).with_bias(true);
    check_net_aux(net, &mut rng, &esrn_predictor_error)
}

/// `Esrn<8, 4, 2, 8>` (study 1 size) with γ = 0.7.
pub fn gradient_check_esrn_study1() -> f32 {
    let mut rng = Rng::new(CHECK_SEED);
    let Ok(net) = Esrn::<8, 4, 2, 8>::new(&mut rng, CHECK_INIT)
        .with_bias(true)
        .with_gamma(0.7)
    else {
        return f32::INFINITY;
    };
    check_net_aux(net, &mut rng, &esrn_predictor_error)
}

/// `½ Σ_p (x_p − ŷ_p)²` in f64 from the net's kept input and predictions.
fn esrn_predictor_error<const I: usize, const H: usize, const O: usize, const P: usize>(
    n: &Esrn<I, H, O, P>,
) -> f64 {
    n.predictor_targets()
        .iter()
        .zip(n.predictions().iter())
        .map(|(t, y)| {
            let d = f64::from(*t) - f64::from(*y);
            0.5 * d * d
        })
        .sum()
}

/// `Narx<12, 3, 4, 2>` (table 10: 12 + 3 × 2 → 4 → 2), plan from the outputs.
pub fn gradient_check_narx() -> f32 {
    check_with(|r| Narx::<12, 3, 4, 2>::new(r, CHECK_INIT))
}

/// `Sdm<12, 2>` (table 9) with `α = 0.5` (so the decay path is exercised too).
///
/// The input-state weights are scaled to `±`[`SDM_STATE_INIT`]: with `±1` recurrent
/// weights on 12 identity units the state grows about twofold per step (spectral
/// radius ≈ 2), the outputs saturate, and the finite differences measure f32 noise
/// rather than the gradient (measured 3.4e-3 at `±1`).
pub fn gradient_check_sdm() -> f32 {
    check_with(|r| {
        let mut n = Sdm::<12, 2>::new(r, CHECK_INIT);
        n.params_mut()
            .state
            .for_each_mut(&mut |w| *w *= SDM_STATE_INIT / CHECK_INIT);
        n.clone().with_alpha(0.5).unwrap_or(n)
    })
}

/// `Hybrid<12, 4, 2>` (table 8: input state 12, slave 12 → 4 → 2, master 4 → 48) with
/// `α = 0.5` and `η_m = 1` (where `backward` is exact gradient descent); input-state
/// weights scaled as for [`gradient_check_sdm`].
pub fn gradient_check_hybrid() -> f32 {
    check_with(|r| {
        let mut n = Hybrid::<12, 4, 2>::new(r, CHECK_INIT);
        n.params_mut()
            .state
            .for_each_mut(&mut |w| *w *= SDM_STATE_INIT / CHECK_INIT);
        n.clone().with_alpha(0.5).unwrap_or(n)
    })
}

/// `Jordan<12, 4, 2>` with state self-decay `μ = 0.5`, state from the outputs.
pub fn gradient_check_jordan() -> f32 {
    check_with(|r| {
        let n = Jordan::<12, 4, 2>::new(r, CHECK_INIT);
        n.clone().with_decay(0.5).unwrap_or(n)
    })
}

/// Weight range of the identity input-state layers' recurrent weights in the checks
/// ([`gradient_check_sdm`], [`gradient_check_hybrid`]).
pub const SDM_STATE_INIT: f32 = 0.1;

/// One named gradient check.
#[derive(Clone, Copy, Debug)]
pub struct GradCheck {
    /// Net type and size, for reports.
    pub net: &'static str,
    /// Runs the check; returns the max relative error.
    pub run: fn() -> f32,
}

/// Every net type's check (host-sim's `validate` runs them all). One line per net.
pub const CHECKS: &[GradCheck] = &[
    GradCheck {
        net: "slp 12-3",
        run: gradient_check_slp,
    },
    GradCheck {
        net: "slp-feedback 12+3-3",
        run: gradient_check_slp_feedback,
    },
    GradCheck {
        net: "mlp 12-4-3",
        run: gradient_check_mlp,
    },
    GradCheck {
        net: "srn 12+4-4-3",
        run: gradient_check_srn,
    },
    GradCheck {
        net: "gate-mlp 12-4-3 softmax",
        run: gradient_check_gate_mlp,
    },
    GradCheck {
        net: "gate-srn 12+4-4-3 softmax",
        run: gradient_check_gate_srn,
    },
    GradCheck {
        net: "esrn 12+4-4-2+12 gamma 0.3",
        run: gradient_check_esrn,
    },
    GradCheck {
        net: "esrn 8+4-4-2+8 gamma 0.7",
        run: gradient_check_esrn_study1,
    },
    GradCheck {
        net: "narx 12+3x2-4-2",
        run: gradient_check_narx,
    },
    GradCheck {
        net: "sdm 12-2 alpha 0.5",
        run: gradient_check_sdm,
    },
    GradCheck {
        net: "hybrid 12-4-2 master 4-48 alpha 0.5",
        run: gradient_check_hybrid,
    },
    GradCheck {
        net: "jordan 12+2-4-2 decay 0.5",
        run: gradient_check_jordan,
    },
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_net_passes_its_gradient_check() {
        extern crate std;
        for c in CHECKS {
            let e = (c.run)();
            std::eprintln!("gradcheck {}: {e:.2e}", c.net);
            assert!(e < TOLERANCE, "{}: max relative error {e}", c.net);
        }
    }

    #[test]
    fn rel_error_formula() {
        assert!(rel_error(1.0, 1.05) > 1e-3);
        assert!((rel_error(1.0, 1.05) - 0.05 / 1.05).abs() < 1e-6);
        assert!(rel_error(0.02, 0.021) > 1e-3);
        // below the floor: judged on absolute error / FLOOR
        assert!((rel_error(1e-6, 2e-6) - 1e-6 / DENOM_FLOOR).abs() < 1e-9);
        assert_eq!(rel_error(f32::NAN, 1.0), f32::INFINITY);
    }

    #[test]
    fn bias_off_checks_pass_too() {
        let mut rng = Rng::new(CHECK_SEED);
        let net = Mlp::<12, 4, 3>::new(&mut rng, CHECK_INIT);
        assert!(check_net(net, &mut rng) < TOLERANCE);
        let net = Srn::<12, 4, 3>::new(&mut rng, CHECK_INIT);
        assert!(check_net(net, &mut rng) < TOLERANCE);
    }

    /// Checks of the checker; only meaningful with exact math (see [`TOLERANCE`]).
    #[cfg(not(feature = "micromath"))]
    mod checker {
        use super::*;

        /// An MLP whose `gradient` is wrong by 1 % in the hidden layer: the checker must
        /// notice (regression guard for the checker itself).
        #[derive(Clone, Debug)]
        struct BuggyMlp(Mlp<4, 3, 2>);

        impl Net<4, 2> for BuggyMlp {
            type Params = crate::nets::MlpParams<4, 3, 2>;
            type Act = crate::nets::Logistic;
            const STATE_BYTES: usize = 0;
            const STATE_WORDS: usize = 0;
            fn forward(&mut self, x: &[f32; 4]) -> [f32; 2] {
                self.0.forward(x)
            }
            fn output(&self) -> &[f32; 2] {
                self.0.output()
            }
            fn backward(&mut self, d: &[f32; 2], lr: f32) -> crate::nets::Update {
                self.0.backward(d, lr)
            }
            fn gradient(&self, d: &[f32; 2], g: &mut Self::Params) {
                self.0.gradient(d, g);
                g.hidden.w[1][2] *= 1.01;
            }
            fn params(&self) -> &Self::Params {
                self.0.params()
            }
            fn params_mut(&mut self) -> &mut Self::Params {
                self.0.params_mut()
            }
            fn bias(&self) -> bool {
                self.0.bias()
            }
            fn set_bias(&mut self, on: bool) {
                self.0.set_bias(on)
            }
            fn health(&self) -> crate::nets::Health {
                self.0.health()
            }
            fn reset_state(&mut self) {
                self.0.reset_state()
            }
            fn for_each_word(&mut self, f: &mut impl FnMut(&mut u32)) {
                self.0.for_each_word(f)
            }
            fn for_each_word_ref(&self, f: &mut impl FnMut(u32)) {
                self.0.for_each_word_ref(f)
            }
            fn state_is_finite(&self) -> bool {
                self.0.state_is_finite()
            }
        }

        /// The enhanced SRN's `gradient` includes its predictor term: checked against
        /// the motor error alone it must fail, and with predictors off it must pass.
        #[test]
        fn esrn_check_needs_the_predictor_term() {
            use crate::nets::PredictorTarget;
            let mut rng = Rng::new(CHECK_SEED);
            let net = Esrn::<8, 4, 2, 8>::new(&mut rng, CHECK_INIT).with_bias(true);
            let e = check_net(net.clone(), &mut Rng::new(3));
            assert!(e > 5.0 * TOLERANCE, "motor-only check gave {e}");
            let off = net.with_predictor_target(PredictorTarget::Off);
            assert!(check_net(off, &mut Rng::new(3)) < TOLERANCE);
        }

        /// With `η_m ≠ 1` the hybrid's `gradient` is a scaled step, not `∂E/∂w`: the
        /// checker must see the difference (guards the η_m = 1 choice in [`CHECKS`]).
        #[test]
        fn hybrid_master_rate_other_than_one_is_not_the_gradient() {
            let mut rng = Rng::new(CHECK_SEED);
            let mut net = Hybrid::<6, 3, 2>::new(&mut rng, CHECK_INIT).with_bias(true);
            net.params_mut()
                .state
                .for_each_mut(&mut |w| *w *= SDM_STATE_INIT / CHECK_INIT);
            assert!(check_net(net.clone(), &mut Rng::new(4)) < TOLERANCE);
            let Ok(scaled) = net.with_master_rate(0.5) else {
                panic!("0.5 is a valid master rate");
            };
            let e = check_net(scaled, &mut Rng::new(4));
            assert!(e > 5.0 * TOLERANCE, "scaled master step gave {e}");
        }

        #[test]
        fn a_one_percent_gradient_bug_is_caught() {
            let mut rng = Rng::new(1);
            let good = Mlp::<4, 3, 2>::new(&mut rng, CHECK_INIT).with_bias(true);
            let bad = BuggyMlp(good.clone());
            assert!(check_net(good, &mut Rng::new(2)) < TOLERANCE);
            let e = check_net(bad, &mut Rng::new(2));
            assert!(e > 5.0 * TOLERANCE, "buggy gradient only gave {e}");
        }
    }
}
