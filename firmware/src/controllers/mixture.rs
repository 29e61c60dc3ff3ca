//! Mixture of experts under CRBP: ME and MERGe (thesis ch. 7, fig. 19).
//!
//! Three expert nets `E_q` (logistic MLPs) and a gating net `G` with softmax outputs
//! `g` (eq. 7.1). Per tick `t` with frame `x_t`:
//! 1. the critic gives `r_t`, merged into one signal ([`protocol::SignalMerge`]);
//! 2. learning (if the signal is not neutral): targets `t` from the executed action
//!    `O_{t−1}` (reward: `t = O`, punishment: `t = 1 − O`); every expert learns
//!    `e_qk = g_q (t_k − s_qk) s_qk (1 − s_qk)` (CRBP's error of its *own* proposal
//!    `s_q`, weighted by its share `g_q`: eq. 7.3 as read in docs/CONTROLLERS.md); the
//!    gate learns at its logits `δ_q` from the [`GateRule`]:
//!    - `Posterior` (default, Jacobs et al. 1991): `δ_q = h_q − g_q`,
//!      `h_q = g_q exp(−½‖t − s_q‖²) / Σ_p g_p exp(−½‖t − s_p‖²)`;
//!    - `Share`: gradient descent on the mixture's own squared error
//!      `E = ½‖t − S‖²` through the softmax, `δ_q = g_q Σ_k (t_k − S_k)(s_qk − S_k)`;
//!
//!    all with η_r / η_p; all from the activations kept from `t−1`. An SRN gate then
//!    copies its hidden layer to its context (at the start of its next forward);
//! 3. forward every expert and the gate on `x_t`; `S_k = Σ_q g_q s_qk`; sample `O_t`
//!    from `S` (CRBP). Telemetry: `search = S`, `gate = g`, `module = argmax g`.
//!
//! Variants: [`Me`] (experts MLP 12-4-3, gate MLP 12-4-3 softmax), [`MergeV1`]
//! (experts MLP 12-4-3, gate SRN 12+4 → 4 → 3), [`MergeV2`] (experts MLP 4-4-3 each on
//! its own modality — expert 1 bump, 2 range, 3 light — gate SRN on all 12).

use protocol::{ControllerConfig, ControllerKind, GateRule, Telemetry};

use super::critic::{Critic, Reinforcement, SensorType, Signal};
use crate::controllers::module::ModuleNet;
use crate::controllers::state::{self, Loader, Persist, Saver, StateError};
use crate::controllers::{
    BUDGET_BYTES, ConfigError, Controller, InPlace, Inputs, Learning, SensorShape, Step,
    WeightBlock, crbp_parts, fingerprint, hvec, reinforcement_vec, weighted_delta,
};
use crate::learning::crbp;
use crate::math::{self, count_u8, count_u32};
use crate::nets::{GateMlp, GateSrn, Mlp};
use crate::rng::Rng;

/// Number of experts.
pub const EXPERTS: usize = 3;
/// Motor outputs.
pub const OUTPUTS: usize = 3;
/// Network inputs of the gate (all sensors).
pub const GATE_INPUTS: usize = 12;

/// Names of the experts for viewers.
pub const EXPERT_NAMES: [&str; EXPERTS] = ["expert 1", "expert 2", "expert 3"];

/// A mixture of 3 experts `E` of `EI` inputs under a softmax gate `G` on all 12 inputs.
#[derive(Debug, Clone, PartialEq)]
pub struct Mixture<E, G, const EI: usize> {
    experts: [E; EXPERTS],
    gate: G,
    critic: Critic,
    rng: Rng,
    learn: Learning,
    gate_rule: GateRule,
    kind: ControllerKind,
    modal: bool,
    fingerprint: u32,
    ticks: u32,
    have_prev: bool,
    /// `O_{t−1}` as motor bits.
    action: u8,
}

/// ME: experts MLP 12-4-3, feed-forward softmax gate MLP 12-4-3.
pub type Me = Mixture<Mlp<12, 4, OUTPUTS>, GateMlp<GATE_INPUTS, 4, EXPERTS>, 12>;
/// MERGe v1: experts MLP 12-4-3, SRN gate 12+4 → 4 → 3.
pub type MergeV1 = Mixture<Mlp<12, 4, OUTPUTS>, GateSrn<GATE_INPUTS, 4, EXPERTS>, 12>;
/// MERGe v2: experts MLP 4-4-3 on their own modality, SRN gate 12+4 → 4 → 3 on all 12.
pub type MergeV2 = Mixture<Mlp<4, 4, OUTPUTS>, GateSrn<GATE_INPUTS, 4, EXPERTS>, 4>;

/// Expert `q`'s input: all 12 inputs, or (modal) its own modality's readings.
fn expert_input<const I: usize>(inputs: &Inputs, modal: bool, q: usize) -> [f32; I] {
    let mut x = [0.0; I];
    if !modal {
        inputs.write_net_inputs(&mut x);
        return x;
    }
    match SensorType::from_index(q) {
        Some(SensorType::Touch) => {
            for (d, b) in x.iter_mut().zip(inputs.bump().iter()) {
                *d = if *b { 1.0 } else { 0.0 };
            }
        }
        Some(SensorType::Range) => {
            for (d, v) in x.iter_mut().zip(inputs.range().iter()) {
                *d = *v;
            }
        }
        Some(SensorType::Light) | None => {
            for (d, v) in x.iter_mut().zip(inputs.light().iter()) {
                *d = *v;
            }
        }
    }
    x
}

/// The system search vector `S_k = Σ_q g_q s_qk`.
pub fn combine(g: &[f32; EXPERTS], s: &[[f32; OUTPUTS]; EXPERTS]) -> [f32; OUTPUTS] {
    let mut out = [0.0; OUTPUTS];
    for (gq, sq) in g.iter().zip(s.iter()) {
        for (o, v) in out.iter_mut().zip(sq.iter()) {
            *o += gq * v;
        }
    }
    out
}

/// The gate's logit error terms for targets `t` (see the module docs).
pub fn gate_delta(
    rule: GateRule,
    t: &[f32; OUTPUTS],
    g: &[f32; EXPERTS],
    s: &[[f32; OUTPUTS]; EXPERTS],
) -> [f32; EXPERTS] {
    let mut d = [0.0; EXPERTS];
    match rule {
        GateRule::Posterior => {
            // h_q ∝ g_q exp(−½‖t − s_q‖²); ‖t − s_q‖² ≤ OUTPUTS, so exp never
            // underflows to a zero sum unless every g_q is 0 (guarded).
            let mut h = [0.0; EXPERTS];
            for ((h, gq), sq) in h.iter_mut().zip(g.iter()).zip(s.iter()) {
                let d2: f32 = t
                    .iter()
                    .zip(sq.iter())
                    .map(|(t, s)| (t - s) * (t - s))
                    .sum();
                *h = gq * math::exp(-0.5 * d2);
            }
            let sum: f32 = h.iter().sum();
            if sum.is_finite() && sum > 0.0 {
                for ((d, h), gq) in d.iter_mut().zip(h.iter()).zip(g.iter()) {
                    *d = h / sum - gq;
                }
            }
        }
        GateRule::Share => {
            let big_s = combine(g, s);
            for ((d, gq), sq) in d.iter_mut().zip(g.iter()).zip(s.iter()) {
                let dot: f32 = t
                    .iter()
                    .zip(big_s.iter())
                    .zip(sq.iter())
                    .map(|((t, sk), sqk)| (t - sk) * (sqk - sk))
                    .sum();
                *d = gq * dot;
            }
        }
    }
    d
}

fn argmax(g: &[f32; EXPERTS]) -> usize {
    let mut best = 0;
    for (q, v) in g.iter().enumerate() {
        if let Some(b) = g.get(best)
            && *v > *b
        {
            best = q;
        }
    }
    best
}

impl<E, G, const EI: usize> Mixture<E, G, EI>
where
    E: ModuleNet<EI, OUTPUTS>,
    G: ModuleNet<GATE_INPUTS, EXPERTS>,
{
    /// `size_of::<Self>()`: everything this controller holds.
    pub const STATE_BYTES: usize = core::mem::size_of::<Self>();
    /// Checkpoint words.
    pub const STATE_WORDS: u32 = <Self as Persist>::WORDS;

    fn build(
        kind: ControllerKind,
        modal: bool,
        cfg: &ControllerConfig,
        seed: u64,
    ) -> Result<Self, ConfigError> {
        const {
            assert!(
                core::mem::size_of::<Self>() <= BUDGET_BYTES,
                "an ME/MERGe variant outgrew the 2048-byte state budget"
            )
        };
        let learn = Learning::from_config(cfg)?;
        let critic = Critic::new(&cfg.critic)?;
        let mut rng = Rng::new(seed);
        let experts = core::array::from_fn(|_| E::create(&mut rng, learn.init_weight, learn.bias));
        let gate = G::create(&mut rng, learn.init_weight, learn.bias);
        Ok(Mixture {
            experts,
            gate,
            critic,
            rng,
            learn,
            gate_rule: cfg.gate_rule,
            kind,
            modal,
            fingerprint: fingerprint(kind, cfg),
            ticks: 0,
            have_prev: false,
            action: 0,
        })
    }

    /// Every field zero: [`InPlace::ZERO`] (kind and `modal` too, which
    /// [`InPlace::reinit`] sets).
    const ZERO: Self = Mixture {
        experts: [E::ZERO, E::ZERO, E::ZERO],
        gate: G::ZERO,
        critic: Critic::ZERO,
        rng: Rng::ZERO,
        learn: Learning::ZERO,
        gate_rule: GateRule::Posterior,
        kind: ControllerKind::CrillMlp,
        modal: false,
        fingerprint: 0,
        ticks: 0,
        have_prev: false,
        action: 0,
    };

    /// The experts.
    pub fn experts(&self) -> &[E; EXPERTS] {
        &self.experts
    }

    /// The gate.
    pub fn gate(&self) -> &G {
        &self.gate
    }

    fn kept_outputs(&self) -> [[f32; OUTPUTS]; EXPERTS] {
        core::array::from_fn(|q| self.experts.get(q).map(|e| *e.output()).unwrap_or_default())
    }

    fn learn_from(&mut self, sig: Signal) {
        if !self.learn.learning || !self.have_prev || sig == Signal::Neutral {
            return;
        }
        let o: [f32; OUTPUTS] = crbp::from_motor_bits(self.action);
        let t = crbp::targets(&o, sig.is_reward());
        let eta = self.learn.eta(sig);
        let g = *self.gate.output();
        let s = self.kept_outputs();
        let dg = gate_delta(self.gate_rule, &t, &g, &s);
        for ((e, gq), sq) in self.experts.iter_mut().zip(g.iter()).zip(s.iter()) {
            // Skipped (non-finite) updates are counted by the net and change nothing.
            let _ = e.backward(&weighted_delta(&t, sq, *gq), eta);
        }
        let _ = self.gate.backward(&dg, eta);
    }
}

macro_rules! mixture_new {
    ($ty:ty, $kind:expr, $modal:expr, $doc:literal) => {
        impl $ty {
            #[doc = $doc]
            ///
            /// # Errors
            /// [`ConfigError`] naming the first unusable configuration value.
            pub fn new(cfg: &ControllerConfig, seed: u64) -> Result<Self, ConfigError> {
                Self::build($kind, $modal, cfg, seed)
            }
        }

        impl InPlace for $ty {
            const ZERO: Self = Mixture::ZERO;

            fn validate(cfg: &ControllerConfig) -> Result<(), ConfigError> {
                crbp_parts(cfg).map(|_| ())
            }

            fn reinit(&mut self, cfg: &ControllerConfig, seed: u64) -> Result<(), ConfigError> {
                self.kind = $kind;
                self.modal = $modal;
                self.init(cfg, seed)
            }
        }
    };
}

mixture_new!(Me, ControllerKind::Me, false, "ME (feed-forward gate).");
mixture_new!(
    MergeV1,
    ControllerKind::MergeV1,
    false,
    "MERGe v1 (3 × 12 inputs)."
);
mixture_new!(
    MergeV2,
    ControllerKind::MergeV2,
    true,
    "MERGe v2 (3 × 4 inputs)."
);

/// Checkpoint layout: fingerprint, ticks, have_prev, action, RNG (4), critic (3), the
/// three experts' words, the gate's words.
impl<E, G, const EI: usize> Persist for Mixture<E, G, EI>
where
    E: ModuleNet<EI, OUTPUTS>,
    G: ModuleNet<GATE_INPUTS, EXPERTS>,
{
    const WORDS: u32 =
        4 + 4 + Critic::WORDS + count_u32(EXPERTS * E::STATE_WORDS) + count_u32(G::STATE_WORDS);

    fn save(&self, s: &mut Saver<'_>) {
        s.u32(self.fingerprint);
        s.u32(self.ticks);
        s.bool(self.have_prev);
        s.u32(u32::from(self.action));
        s.rng(&self.rng);
        self.critic.save(s);
        for e in &self.experts {
            e.save_words(s);
        }
        self.gate.save_words(s);
    }

    fn load(&mut self, l: &mut Loader<'_>) {
        l.expect(self.fingerprint);
        l.u32(&mut self.ticks);
        l.bool(&mut self.have_prev);
        l.u8_below(&mut self.action, 1 << OUTPUTS);
        l.rng(&mut self.rng);
        self.critic.load(l);
        for e in &mut self.experts {
            e.load_words(l);
        }
        self.gate.load_words(l);
    }
}

impl<E, G, const EI: usize> Controller for Mixture<E, G, EI>
where
    E: ModuleNet<EI, OUTPUTS>,
    G: ModuleNet<GATE_INPUTS, EXPERTS>,
{
    fn kind(&self) -> ControllerKind {
        self.kind
    }

    fn sensor_shape(&self) -> SensorShape {
        SensorShape::CRILL
    }

    fn outputs(&self) -> u8 {
        const { count_u8(OUTPUTS) }
    }

    /// In place: the same state as `build` (same checks first, same draws in the same
    /// order: the experts, then the gate), with no temporary of the controller's size.
    fn init(&mut self, cfg: &ControllerConfig, seed: u64) -> Result<(), ConfigError> {
        let (learn, critic) = crbp_parts(cfg)?;
        let mut rng = Rng::new(seed);
        for e in &mut self.experts {
            e.recreate(&mut rng, learn.init_weight, learn.bias);
        }
        self.gate.recreate(&mut rng, learn.init_weight, learn.bias);
        self.critic = critic;
        self.rng = rng;
        self.learn = learn;
        self.gate_rule = cfg.gate_rule;
        self.fingerprint = fingerprint(self.kind, cfg);
        self.ticks = 0;
        self.have_prev = false;
        self.action = 0;
        Ok(())
    }

    // Out of line: `AnyController::step` is then a dispatch, and a tick's stack is
    // this kind's frame, not the largest of every kind's inlined into one.
    #[inline(never)]
    fn step(&mut self, inputs: &Inputs) -> Step {
        let (verdict, signal) = self.critic.judge_signal(inputs);
        self.learn_from(signal);
        for (q, e) in self.experts.iter_mut().enumerate() {
            e.forward(&expert_input::<EI>(inputs, self.modal, q));
        }
        let g = self.gate.forward(&inputs.net_inputs::<GATE_INPUTS>());
        let search = combine(&g, &self.kept_outputs());
        let o = crbp::sample(&search, &mut self.rng);
        let motor = crbp::motor_bits(&o);
        self.critic.moved(motor);
        self.action = motor;
        self.have_prev = true;
        self.ticks = self.ticks.wrapping_add(1);
        Step {
            motor,
            telemetry: Telemetry {
                search: hvec(&search),
                reinforcement: reinforcement_vec(&verdict.unwrap_or(Reinforcement::NEUTRAL)),
                signal: signal.as_i8(),
                module: u8::try_from(argmax(&g)).ok(),
                gate: hvec(&g),
            },
        }
    }

    fn ticks(&self) -> u32 {
        self.ticks
    }

    fn state_words(&self) -> u32 {
        Self::STATE_WORDS
    }

    fn read_words(&self, start: u32, out: &mut [u32]) -> usize {
        state::read_words(self, start, out)
    }

    fn write_words(&mut self, start: u32, data: &[u32]) -> Result<(), StateError> {
        state::write_words(self, start, data)
    }

    fn weights(&self, f: &mut dyn FnMut(WeightBlock<'_>)) {
        for (net, e) in EXPERT_NAMES.iter().zip(self.experts.iter()) {
            e.layers(&mut |layer, rows, cols, values| {
                f(WeightBlock {
                    net,
                    layer,
                    rows,
                    cols,
                    values,
                })
            });
        }
        self.gate.layers(&mut |layer, rows, cols, values| {
            f(WeightBlock {
                net: "gate",
                layer,
                rows,
                cols,
                values,
            })
        });
    }

    fn state_bytes(&self) -> usize {
        Self::STATE_BYTES
    }

    fn state_is_finite(&self) -> bool {
        self.experts.iter().all(|e| e.state_is_finite()) && self.gate.state_is_finite()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nets::Net;

    const S: [[f32; 3]; 3] = [[0.9, 0.1, 0.9], [0.1, 0.9, 0.1], [0.5, 0.5, 0.5]];

    #[test]
    fn mixture_is_the_gated_sum() {
        let s = combine(&[1.0, 0.0, 0.0], &S);
        assert_eq!(s, S[0]);
        let s = combine(&[0.5, 0.5, 0.0], &S);
        assert!(s.iter().all(|v| (v - 0.5).abs() < 1e-6));
    }

    #[test]
    fn posterior_rule_moves_the_gate_to_the_expert_nearest_the_target() {
        let g = [1.0 / 3.0; 3];
        let t = [0.9, 0.1, 0.9];
        let d = gate_delta(GateRule::Posterior, &t, &g, &S);
        assert!(d[0] > 0.0 && d[1] < 0.0, "{d:?}");
        assert!(d[0] > d[2] && d[2] > d[1]);
        let sum: f32 = d.iter().sum();
        assert!(sum.abs() < 1e-6, "posterior − prior sums to 0: {sum}");
    }

    #[test]
    fn share_rule_is_the_mixture_error_gradient() {
        let g = [0.2, 0.5, 0.3];
        let t = [0.9, 0.1, 0.9];
        let d = gate_delta(GateRule::Share, &t, &g, &S);
        // Finite-difference check of −∂E/∂z for E = ½‖t − S(softmax(z))‖².
        let z = [libm_ln(0.2), libm_ln(0.5), libm_ln(0.3)];
        let err = |z: [f32; 3]| {
            let mut g = z;
            math::softmax(&mut g);
            let s = combine(&g, &S);
            0.5 * t
                .iter()
                .zip(s.iter())
                .map(|(t, s)| (t - s) * (t - s))
                .sum::<f32>()
        };
        for q in 0..3 {
            let h = 1e-2;
            let mut zp = z;
            zp[q] += h;
            let mut zm = z;
            zm[q] -= h;
            let fd = -(err(zp) - err(zm)) / (2.0 * h);
            assert!((fd - d[q]).abs() < 1e-3, "q {q}: fd {fd} vs {}", d[q]);
        }
    }

    fn libm_ln(x: f32) -> f32 {
        libm::logf(x)
    }

    #[test]
    fn neutral_signal_changes_no_weight() {
        let mut m = MergeV1::new(&ControllerConfig::default(), 5).unwrap();
        let inp = Inputs::new(SensorShape::CRILL, &[false; 4], &[1.0; 4], &[0.3; 4], &[])
            .unwrap()
            .0;
        m.step(&inp);
        let before = m.clone();
        // Identical frame: every critic neutral → no learning.
        let s = m.step(&inp);
        assert_eq!(s.telemetry.signal, 0);
        assert_eq!(before.experts()[0].params(), m.experts()[0].params());
        assert_eq!(before.gate().params(), m.gate().params());
        assert_eq!(s.telemetry.gate.len(), 3);
        let gsum: f32 = s.telemetry.gate.iter().sum();
        assert!((gsum - 1.0).abs() < 1e-5);
    }
}
