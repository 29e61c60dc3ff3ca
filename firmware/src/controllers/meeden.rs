//! Meeden (1993)'s 1-D track robot under CRBP (thesis 5.3.3, the simulator's
//! validation).
//!
//! The robot moves forward or backward along a track (1 motor bit: 1 = forward,
//! 0 = backward). Sensors (decided in docs/CONTROLLERS.md, matched to host-sim's
//! `meeden-track` world): 2 bump sensors (front, back) and 2 light sensors (front,
//! back), no range finders — [`SHAPE`]. One monolithic CRBP net, an MLP
//! 4-4-1 on the inputs `[light front, light back, bump front, bump back]` (the
//! project's input order: light, range, bump).
//!
//! Per tick: the critic's three policies are merged into one signal
//! ([`protocol::SignalMerge`], default priority touch > range > light; range is always
//! neutral here — no range sensors); learning is CRBP on the executed action; then
//! forward and sample, as for every controller.

use protocol::{ControllerConfig, ControllerKind, Telemetry};

use super::critic::{Critic, Reinforcement, Signal};
use crate::controllers::module::ModuleNet;
use crate::controllers::state::{self, Loader, Persist, Saver, StateError};
use crate::controllers::{
    ConfigError, Controller, InPlace, Inputs, Learning, SensorShape, Step, WeightBlock, crbp_parts,
    fingerprint, hvec, reinforcement_vec,
};
use crate::learning::crbp;
use crate::math::{count_u8, count_u32};
use crate::nets::{Mlp, Net};
use crate::rng::Rng;

/// Sensors of the track robot: 2 bump (front, back), 0 range, 2 light (front, back).
pub const SHAPE: SensorShape = SensorShape {
    bump: 2,
    range: 0,
    light: 2,
    extra: 0,
};
/// Network inputs.
pub const INPUTS: usize = 4;
/// Hidden units.
pub const HIDDEN: usize = 4;
/// Motor outputs (1 bit: forward / backward).
pub const OUTPUTS: usize = 1;

/// The net of [`Meeden`].
pub type MeedenNet = Mlp<INPUTS, HIDDEN, OUTPUTS>;

/// A single CRBP net driving the 1-D track robot.
#[derive(Debug, Clone, PartialEq)]
pub struct Meeden {
    net: MeedenNet,
    critic: Critic,
    rng: Rng,
    learn: Learning,
    fingerprint: u32,
    ticks: u32,
    have_prev: bool,
    action: u8,
}

impl Meeden {
    /// `size_of::<Self>()`.
    pub const STATE_BYTES: usize = core::mem::size_of::<Self>();
    /// Checkpoint words.
    pub const STATE_WORDS: u32 = <Self as Persist>::WORDS;

    /// A fresh controller.
    ///
    /// # Errors
    /// [`ConfigError`] naming the first unusable configuration value.
    pub fn new(cfg: &ControllerConfig, seed: u64) -> Result<Self, ConfigError> {
        let learn = Learning::from_config(cfg)?;
        let critic = Critic::new(&cfg.critic)?;
        let mut rng = Rng::new(seed);
        let net = MeedenNet::create(&mut rng, learn.init_weight, learn.bias);
        Ok(Meeden {
            net,
            critic,
            rng,
            learn,
            fingerprint: fingerprint(ControllerKind::Meeden, cfg),
            ticks: 0,
            have_prev: false,
            action: 0,
        })
    }

    /// The net.
    pub fn net(&self) -> &MeedenNet {
        &self.net
    }
}

impl InPlace for Meeden {
    const ZERO: Self = Meeden {
        net: MeedenNet::ZERO,
        critic: Critic::ZERO,
        rng: Rng::ZERO,
        learn: Learning::ZERO,
        fingerprint: 0,
        ticks: 0,
        have_prev: false,
        action: 0,
    };

    fn validate(cfg: &ControllerConfig) -> Result<(), ConfigError> {
        crbp_parts(cfg).map(|_| ())
    }
}

/// Checkpoint layout: fingerprint, ticks, have_prev, action, RNG (4), critic (3), net.
impl Persist for Meeden {
    const WORDS: u32 = 4 + 4 + Critic::WORDS + count_u32(MeedenNet::STATE_WORDS);

    fn save(&self, s: &mut Saver<'_>) {
        s.u32(self.fingerprint);
        s.u32(self.ticks);
        s.bool(self.have_prev);
        s.u32(u32::from(self.action));
        s.rng(&self.rng);
        self.critic.save(s);
        self.net.save_words(s);
    }

    fn load(&mut self, l: &mut Loader<'_>) {
        l.expect(self.fingerprint);
        l.u32(&mut self.ticks);
        l.bool(&mut self.have_prev);
        l.u8_below(&mut self.action, 1 << OUTPUTS);
        l.rng(&mut self.rng);
        self.critic.load(l);
        self.net.load_words(l);
    }
}

impl Controller for Meeden {
    fn kind(&self) -> ControllerKind {
        ControllerKind::Meeden
    }

    fn sensor_shape(&self) -> SensorShape {
        SHAPE
    }

    fn outputs(&self) -> u8 {
        const { count_u8(OUTPUTS) }
    }

    /// In place: the same state as [`Meeden::new`] (same checks first, same draws), with
    /// no temporary of the controller's size.
    fn init(&mut self, cfg: &ControllerConfig, seed: u64) -> Result<(), ConfigError> {
        let (learn, critic) = crbp_parts(cfg)?;
        let mut rng = Rng::new(seed);
        self.net.recreate(&mut rng, learn.init_weight, learn.bias);
        self.critic = critic;
        self.rng = rng;
        self.learn = learn;
        self.fingerprint = fingerprint(ControllerKind::Meeden, cfg);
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
        if self.learn.learning && self.have_prev && signal != Signal::Neutral {
            let o: [f32; OUTPUTS] = crbp::from_motor_bits(self.action);
            let t = crbp::targets(&o, signal.is_reward());
            let e = crbp::delta(&t, self.net.output());
            // A skipped (non-finite) update is counted by the net and changes nothing.
            let _ = self.net.backward(&e, self.learn.eta(signal));
        }
        let search = self.net.forward(&inputs.net_inputs::<INPUTS>());
        let o = crbp::sample(&search, &mut self.rng);
        let motor = crbp::motor_bits(&o);
        self.action = motor;
        self.have_prev = true;
        self.ticks = self.ticks.wrapping_add(1);
        Step {
            motor,
            telemetry: Telemetry {
                search: hvec(&search),
                reinforcement: reinforcement_vec(&verdict.unwrap_or(Reinforcement::NEUTRAL)),
                signal: signal.as_i8(),
                module: None,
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
        self.net.layers(&mut |layer, rows, cols, values| {
            f(WeightBlock {
                net: "net",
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
        self.net.state_is_finite()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bumping_the_front_end_punishes_and_is_learned_from() {
        let mut m = Meeden::new(&ControllerConfig::default(), 2).unwrap();
        let free = Inputs::new(SHAPE, &[false, false], &[], &[0.2, 0.1], &[])
            .unwrap()
            .0;
        let hit = Inputs::new(SHAPE, &[true, false], &[], &[0.2, 0.1], &[])
            .unwrap()
            .0;
        m.step(&free);
        // Default merge `Selector`: the move into the end is judged by light (unchanged:
        // neutral, no learning); the next move, still in contact, by touch.
        let before = m.net().clone();
        let s = m.step(&hit);
        assert_eq!(s.telemetry.reinforcement[0], -1);
        assert_eq!(s.telemetry.signal, 0);
        assert_eq!(before.params(), m.net().params());
        let s = m.step(&hit);
        assert_eq!(s.telemetry.signal, -1);
        assert_ne!(before.params(), m.net().params());
        assert!(s.motor <= 1);
        // `Priority` punishes the move into the end itself.
        let mut cfg = ControllerConfig::default();
        cfg.critic.merge = protocol::SignalMerge::Priority;
        let mut m = Meeden::new(&cfg, 2).unwrap();
        m.step(&free);
        assert_eq!(m.step(&hit).telemetry.signal, -1);
    }
}
