//! Crill (thesis ch. 6, figs. 11 and 13): three CRBP modules — touch, range, light —
//! and the algorithmic selector.
//!
//! Per tick `t` with frame `x_t` (docs/CONTROLLERS.md has the full rationale):
//! 1. the critic gives `r_t = (touch, range, light)` for the move `a_{t−1}`;
//! 2. learning: `last` is the module that drove `a_{t−1}`; its critic's signal
//!    `r_t[last]` is the reinforcement. Neutral → no learning step. Otherwise every
//!    trained module learns CRBP targets from the *executed* action `a_{t−1}` (reward:
//!    `t = a`, punishment: `t = 1 − a`) against its *own* search vector of `t−1`, with
//!    η_r / η_p. Which modules are trained ([`ModuleTraining`]):
//!    - `Prose` (default): punishment → only `last`; otherwise all three;
//!    - `Figure13`: punishment → all three; otherwise only `last`;
//! 3. the selector: touch punished in `r_t` → module 1 (touch) drives; else range
//!    punished → module 2 (range); else module 3 (light, the default/top-level module,
//!    also on the first tick);
//! 4. every module forwards `x_t` (so each keeps the activations it will learn from;
//!    SRN modules advance their context here), the driving module's search vector is
//!    sampled (CRBP) into `a_t`.
//!
//! Module nets: [`CrillMlp`] (MLP 12-4-3), [`CrillSrn`] (SRN 12+4 → 4 → 3),
//! [`CrillSlpFb`] (SLP 12+3 feedback → 3), [`CrillSlp`] (SLP 12 → 3), [`CrillModal`]
//! (MLP 4-4-3, each module seeing only its own modality's 4 inputs).

use protocol::{ControllerConfig, ControllerKind, ModuleTraining, Telemetry};

use super::critic::{Critic, Reinforcement, SensorType, Signal};
use crate::controllers::module::ModuleNet;
use crate::controllers::state::{self, Loader, Persist, Saver, StateError};
use crate::controllers::{
    BUDGET_BYTES, ConfigError, Controller, InPlace, Inputs, Learning, SensorShape, Step,
    WeightBlock, crbp_parts, fingerprint, hvec, reinforcement_vec,
};
use crate::learning::crbp;
use crate::math::{count_u8, count_u32};
use crate::nets::{Mlp, Slp, SlpFeedback, Srn};
use crate::rng::Rng;

/// Number of modules.
pub const MODULES: usize = 3;
/// Motor outputs (8 compass directions on 3 bits).
pub const OUTPUTS: usize = 3;

/// Names of the modules for viewers, in module order.
pub const MODULE_NAMES: [&str; MODULES] = ["touch module", "range module", "light module"];

/// Crill with module nets `M` of `I` inputs (12, or 4 for the modality-limited variant).
#[derive(Debug, Clone, PartialEq)]
pub struct Crill<M, const I: usize> {
    modules: [M; MODULES],
    critic: Critic,
    rng: Rng,
    learn: Learning,
    kind: ControllerKind,
    modal: bool,
    fingerprint: u32,
    ticks: u32,
    /// A previous action exists (false on the first tick after init).
    have_prev: bool,
    /// The module that drove `a_{t−1}` (fig. 13's `last_action`), 0..3.
    last: u8,
    /// `a_{t−1}` as motor bits.
    action: u8,
}

/// Crill v1: three MLP 12-4-3 modules.
pub type CrillMlp = Crill<Mlp<12, 4, OUTPUTS>, 12>;
/// Crill v2: three SRN 12+4 → 4 → 3 modules.
pub type CrillSrn = Crill<Srn<12, 4, OUTPUTS>, 12>;
/// Crill v4: three SLP modules with output feedback, 12+3 → 3.
pub type CrillSlpFb = Crill<SlpFeedback<12, OUTPUTS>, 12>;
/// Crill v3: three plain SLP 12 → 3 modules.
pub type CrillSlp = Crill<Slp<12, OUTPUTS>, 12>;
/// Crill with MLP 4-4-3 modules, each limited to its own modality's inputs.
pub type CrillModal = Crill<Mlp<4, 4, OUTPUTS>, 4>;

/// The input vector of module `m`: all 12 network inputs, or (modal) the 4 readings of
/// the module's own sensor type (bump as 0/1).
fn module_input<const I: usize>(inputs: &Inputs, modal: bool, m: usize) -> [f32; I] {
    let mut x = [0.0; I];
    if !modal {
        inputs.write_net_inputs(&mut x);
        return x;
    }
    match SensorType::from_index(m) {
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

/// Fig. 13's selector: the module that drives after verdict `r`.
pub fn select(r: Option<&Reinforcement>) -> usize {
    Reinforcement::selected(r).index()
}

/// Which modules learn from a non-neutral signal `sig` of the module `last` that drove.
pub fn trained_modules(training: ModuleTraining, sig: Signal, last: usize) -> [bool; MODULES] {
    let only_last = core::array::from_fn(|i| i == last);
    let all = [true; MODULES];
    match (training, sig) {
        (_, Signal::Neutral) => [false; MODULES],
        (ModuleTraining::Prose, Signal::Punish) => only_last,
        (ModuleTraining::Prose, Signal::Reward) => all,
        (ModuleTraining::Figure13, Signal::Punish) => all,
        (ModuleTraining::Figure13, Signal::Reward) => only_last,
    }
}

impl<M: ModuleNet<I, OUTPUTS>, const I: usize> Crill<M, I> {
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
                "a Crill variant outgrew the 2048-byte state budget"
            )
        };
        let learn = Learning::from_config(cfg)?;
        let critic = Critic::new(&cfg.critic)?;
        let mut rng = Rng::new(seed);
        let modules = core::array::from_fn(|_| M::create(&mut rng, learn.init_weight, learn.bias));
        Ok(Crill {
            modules,
            critic,
            rng,
            learn,
            kind,
            modal,
            fingerprint: fingerprint(kind, cfg),
            ticks: 0,
            have_prev: false,
            last: 2,
            action: 0,
        })
    }

    /// Every field zero: [`InPlace::ZERO`] (kind and `modal` too, which
    /// [`InPlace::reinit`] sets).
    const ZERO: Self = Crill {
        modules: [M::ZERO, M::ZERO, M::ZERO],
        critic: Critic::ZERO,
        rng: Rng::ZERO,
        learn: Learning::ZERO,
        kind: ControllerKind::CrillMlp,
        modal: false,
        fingerprint: 0,
        ticks: 0,
        have_prev: false,
        last: 0,
        action: 0,
    };

    /// The modules, in order touch, range, light.
    pub fn modules(&self) -> &[M; MODULES] {
        &self.modules
    }

    /// The critic.
    pub fn critic(&self) -> &Critic {
        &self.critic
    }

    /// The learning step of tick `t` (step 2 of the module docs). Returns the signal
    /// used.
    fn learn_from(&mut self, r: &Reinforcement) -> Signal {
        let last = usize::from(self.last).min(MODULES - 1);
        let Some(t) = SensorType::from_index(last) else {
            return Signal::Neutral;
        };
        let sig = r.get(t);
        if !self.learn.learning || !self.have_prev || sig == Signal::Neutral {
            return sig;
        }
        let o: [f32; OUTPUTS] = crbp::from_motor_bits(self.action);
        let targets = crbp::targets(&o, sig.is_reward());
        let eta = self.learn.eta(sig);
        let which = trained_modules(self.learn.module_training, sig, last);
        for (m, train) in self.modules.iter_mut().zip(which) {
            if train {
                let e = crbp::delta(&targets, m.output());
                // A skipped (non-finite) update is counted by the net and changes nothing.
                let _ = m.backward(&e, eta);
            }
        }
        sig
    }
}

macro_rules! crill_new {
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
            const ZERO: Self = Crill::ZERO;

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

crill_new!(
    CrillMlp,
    ControllerKind::CrillMlp,
    false,
    "Crill v1 (MLP modules)."
);
crill_new!(
    CrillSrn,
    ControllerKind::CrillSrn,
    false,
    "Crill v2 (SRN modules)."
);
crill_new!(
    CrillSlpFb,
    ControllerKind::CrillSlpFb,
    false,
    "Crill v4 (SLP modules with output feedback)."
);
crill_new!(
    CrillSlp,
    ControllerKind::CrillSlp,
    false,
    "Crill v3 (plain SLP modules)."
);
crill_new!(
    CrillModal,
    ControllerKind::CrillModal,
    true,
    "Crill with modality-limited MLP 4-4-3 modules."
);

/// Checkpoint layout: fingerprint, ticks, have_prev, last, action, RNG (4), critic (3),
/// then the three modules' words.
impl<M: ModuleNet<I, OUTPUTS>, const I: usize> Persist for Crill<M, I> {
    const WORDS: u32 = 5 + 4 + Critic::WORDS + count_u32(MODULES * M::STATE_WORDS);

    fn save(&self, s: &mut Saver<'_>) {
        s.u32(self.fingerprint);
        s.u32(self.ticks);
        s.bool(self.have_prev);
        s.u32(u32::from(self.last));
        s.u32(u32::from(self.action));
        s.rng(&self.rng);
        self.critic.save(s);
        for m in &self.modules {
            m.save_words(s);
        }
    }

    fn load(&mut self, l: &mut Loader<'_>) {
        l.expect(self.fingerprint);
        l.u32(&mut self.ticks);
        l.bool(&mut self.have_prev);
        l.u8_below(&mut self.last, const { count_u8(MODULES) });
        l.u8_below(&mut self.action, 1 << OUTPUTS);
        l.rng(&mut self.rng);
        self.critic.load(l);
        for m in &mut self.modules {
            m.load_words(l);
        }
    }
}

impl<M: ModuleNet<I, OUTPUTS>, const I: usize> Controller for Crill<M, I> {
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
    /// order), with no temporary of the controller's size.
    fn init(&mut self, cfg: &ControllerConfig, seed: u64) -> Result<(), ConfigError> {
        let (learn, critic) = crbp_parts(cfg)?;
        let mut rng = Rng::new(seed);
        for m in &mut self.modules {
            m.recreate(&mut rng, learn.init_weight, learn.bias);
        }
        self.critic = critic;
        self.rng = rng;
        self.learn = learn;
        self.fingerprint = fingerprint(self.kind, cfg);
        self.ticks = 0;
        self.have_prev = false;
        self.last = 2;
        self.action = 0;
        Ok(())
    }

    // Out of line: `AnyController::step` is then a dispatch, and a tick's stack is
    // this kind's frame, not the largest of every kind's inlined into one.
    #[inline(never)]
    fn step(&mut self, inputs: &Inputs) -> Step {
        // 1. critic
        let verdict = self.critic.judge(inputs);
        // 2. learn from a_{t−1}
        let signal = match &verdict {
            Some(r) => self.learn_from(r),
            None => Signal::Neutral,
        };
        // 3. select, forward every module, sample the driver's action
        let driver = Reinforcement::selected(verdict.as_ref());
        // Every module of the full-input variants sees the same vector: built once.
        let mut x = [0.0; I];
        if !self.modal {
            inputs.write_net_inputs(&mut x);
        }
        for (m, net) in self.modules.iter_mut().enumerate() {
            if self.modal {
                x = module_input::<I>(inputs, true, m);
            }
            net.forward(&x);
        }
        // The driver's module (`select`: module `i` is `SensorType::ALL[i]`).
        let [touch, range, light] = &self.modules;
        let net = match driver {
            SensorType::Touch => touch,
            SensorType::Range => range,
            SensorType::Light => light,
        };
        let search = *net.output();
        let o = crbp::sample(&search, &mut self.rng);
        let motor = crbp::motor_bits(&o);
        self.critic.moved(motor);
        self.last = driver.code();
        self.action = motor;
        self.have_prev = true;
        self.ticks = self.ticks.wrapping_add(1);
        Step {
            motor,
            telemetry: Telemetry {
                search: hvec(&search),
                reinforcement: reinforcement_vec(&verdict.unwrap_or(Reinforcement::NEUTRAL)),
                signal: signal.as_i8(),
                module: Some(driver.code()),
                gate: heapless::Vec::new(),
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
        for (net, m) in MODULE_NAMES.iter().zip(self.modules.iter()) {
            m.layers(&mut |layer, rows, cols, values| {
                f(WeightBlock {
                    net,
                    layer,
                    rows,
                    cols,
                    values,
                })
            });
        }
    }

    fn state_bytes(&self) -> usize {
        Self::STATE_BYTES
    }

    fn state_is_finite(&self) -> bool {
        self.modules.iter().all(|m| m.state_is_finite())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nets::Net;

    fn frame(bump: [bool; 4], range: [f32; 4], light: [f32; 4]) -> Inputs {
        Inputs::new(SensorShape::CRILL, &bump, &range, &light, &[])
            .unwrap()
            .0
    }

    #[test]
    fn selector_follows_figure_13_priority() {
        use Signal::*;
        let r = |touch, range, light| Reinforcement {
            touch,
            range,
            light,
        };
        assert_eq!(select(None), 2);
        assert_eq!(select(Some(&r(Punish, Punish, Punish))), 0);
        assert_eq!(select(Some(&r(Reward, Punish, Punish))), 1);
        assert_eq!(select(Some(&r(Neutral, Reward, Punish))), 2);
        assert_eq!(select(Some(&r(Neutral, Neutral, Reward))), 2);
    }

    #[test]
    fn the_two_readings_of_figure_13_are_opposites() {
        use ModuleTraining::*;
        assert_eq!(
            trained_modules(Prose, Signal::Punish, 1),
            [false, true, false]
        );
        assert_eq!(
            trained_modules(Prose, Signal::Reward, 1),
            [true, true, true]
        );
        assert_eq!(
            trained_modules(Figure13, Signal::Punish, 1),
            [true, true, true]
        );
        assert_eq!(
            trained_modules(Figure13, Signal::Reward, 1),
            [false, true, false]
        );
        assert_eq!(trained_modules(Prose, Signal::Neutral, 1), [false; 3]);
    }

    #[test]
    fn modal_modules_see_only_their_modality() {
        let inp = frame(
            [true, false, true, false],
            [0.1, 0.2, 0.3, 0.4],
            [0.5, 0.6, 0.7, 0.8],
        );
        assert_eq!(module_input::<4>(&inp, true, 0), [1.0, 0.0, 1.0, 0.0]);
        assert_eq!(module_input::<4>(&inp, true, 1), [0.1, 0.2, 0.3, 0.4]);
        assert_eq!(module_input::<4>(&inp, true, 2), [0.5, 0.6, 0.7, 0.8]);
        let all = module_input::<12>(&inp, false, 0);
        assert_eq!(all[0], 0.5);
        assert_eq!(all[4], 0.1);
        assert_eq!(all[8], 1.0);
    }

    #[test]
    fn a_contact_hands_control_to_the_touch_module() {
        let mut c = CrillMlp::new(&ControllerConfig::default(), 1).unwrap();
        let free = frame([false; 4], [1.0; 4], [0.2; 4]);
        let s = c.step(&free);
        assert_eq!(s.telemetry.module, Some(2));
        let hit = frame([true, false, false, false], [1.0; 4], [0.2; 4]);
        let s = c.step(&hit);
        assert_eq!(s.telemetry.module, Some(0));
        assert_eq!(s.telemetry.reinforcement[0], -1);
        assert_eq!(c.ticks(), 2);
    }

    #[test]
    fn punishment_of_the_driver_trains_only_it_under_prose() {
        let mut c = CrillMlp::new(&ControllerConfig::default(), 3).unwrap();
        c.step(&frame([false; 4], [1.0; 4], [0.5; 4]));
        let before = c.modules().clone();
        // The light module drove; the light falls → punished → only module 3 learns.
        let s = c.step(&frame([false; 4], [1.0; 4], [0.4; 4]));
        assert_eq!(s.telemetry.signal, -1);
        assert_eq!(before[0].params(), c.modules()[0].params());
        assert_eq!(before[1].params(), c.modules()[1].params());
        assert_ne!(before[2].params(), c.modules()[2].params());
        // Rewarded → all three learn.
        let before = c.modules().clone();
        let s = c.step(&frame([false; 4], [1.0; 4], [0.6; 4]));
        assert_eq!(s.telemetry.signal, 1);
        for (b, m) in before.iter().zip(c.modules()) {
            assert_ne!(b.params(), m.params());
        }
    }
}
