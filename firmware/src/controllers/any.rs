//! [`AnyController`]: one enum over every controller kind this firmware offers, so the
//! control loop can build whichever the host's `Hello` names without a heap.
//!
//! Adding a kind: write the controller (implementing [`Controller`], with a
//! `new(&ControllerConfig, u64) -> Result<Self, ConfigError>`), then add one line
//! `Variant(Type) = ControllerKind::Variant, budget` to the `any_controller!`
//! invocation below. Everything else (construction, dispatch, footprint) follows.

use protocol::{ControllerConfig, ControllerKind};

use crate::controllers::{
    BUDGET_BYTES, ConfigError, Controller, CrillMlp, CrillModal, CrillSlp, CrillSlpFb, CrillSrn,
    DelayedEsrn, DelayedEsrn16, DelayedHybrid, DelayedNarx, DelayedSdm, InPlace, Inputs, Me,
    Meeden, MergeV1, MergeV2, SensorShape, StateError, Step, WIDE_BUDGET_BYTES, WeightBlock,
};

/// One entry of [`AnyController::FOOTPRINT`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Footprint {
    /// The kind.
    pub kind: ControllerKind,
    /// `size_of` the controller type.
    pub state_bytes: usize,
    /// Checkpoint words.
    pub state_words: u32,
    /// The budget it is held to (`Some(2048)` for every ch. 6/7 controller and the
    /// thesis' delayed nets, `Some(4096)` for the wide enhanced SRN).
    pub budget_bytes: Option<usize>,
}

macro_rules! any_controller {
    ($( $(#[$doc:meta])* $variant:ident($ty:ty) = $kind:expr, $budget:expr; )+) => {
        /// Every controller kind this firmware offers (see the module docs).
        ///
        /// Held by value (no heap): its size is that of the largest controller plus a
        /// tag — the wide enhanced SRN's (an extension, [`WIDE_BUDGET_BYTES`]); of the
        /// thesis' controllers the largest is the hybrid net, within the ch. 6/7
        /// budget.
        #[derive(Debug, Clone, PartialEq)]
        #[allow(clippy::large_enum_variant)] // No heap on the board: the largest variant is the point.
        pub enum AnyController {
            $( $(#[$doc])* $variant($ty), )+
        }

        impl AnyController {
            /// Every kind this firmware can build, with its size and budget.
            pub const FOOTPRINT: &'static [Footprint] = &[
                $( Footprint {
                    kind: $kind,
                    state_bytes: <$ty>::STATE_BYTES,
                    state_words: <$ty>::STATE_WORDS,
                    budget_bytes: $budget,
                }, )+
            ];

            /// Builds the controller of `kind`.
            ///
            /// # Errors
            /// [`ConfigError::KindNotAvailable`] for a kind this firmware does not offer,
            /// or the first unusable configuration value.
            pub fn new(
                kind: ControllerKind,
                cfg: &ControllerConfig,
                seed: u64,
            ) -> Result<AnyController, ConfigError> {
                $( if kind == $kind {
                    return <$ty>::new(cfg, seed).map(AnyController::$variant);
                } )+
                Err(ConfigError::KindNotAvailable(kind))
            }

            /// Builds the controller of `kind` into `slot`, in the storage it already
            /// has: the same controller as [`AnyController::new`] returns, with no
            /// temporary of the controller's size on the stack (`new` returns ~3 KB by
            /// value, and moving it into place copies it). The configuration is checked
            /// first ([`InPlace::validate`]); if `slot` does not hold this kind it gets
            /// the kind's [`InPlace::ZERO`] (a `memset` in place); then
            /// [`InPlace::reinit`] initialises that in place.
            ///
            /// # Errors
            /// As [`AnyController::new`]; `slot` is then unchanged.
            pub fn build_into(
                slot: &mut Option<AnyController>,
                kind: ControllerKind,
                cfg: &ControllerConfig,
                seed: u64,
            ) -> Result<(), ConfigError> {
                $( if kind == $kind {
                    /// Gives `slot` this kind's zero value, written in place. Out
                    /// of line: its code only runs when this kind is built.
                    #[inline(never)]
                    fn blank_into(slot: &mut Option<AnyController>) {
                        *slot = Some(AnyController::$variant(<$ty as InPlace>::ZERO));
                    }
                    <$ty as InPlace>::validate(cfg)?;
                    if !matches!(slot, Some(AnyController::$variant(_))) {
                        blank_into(slot);
                    }
                    return match slot {
                        Some(AnyController::$variant(c)) => c.reinit(cfg, seed),
                        // Cannot happen: the slot was just given this kind.
                        _ => Err(ConfigError::KindNotAvailable(kind)),
                    };
                } )+
                Err(ConfigError::KindNotAvailable(kind))
            }
        }

        macro_rules! dispatch {
            ($this:expr, $c:ident => $e:expr) => {
                match $this {
                    $( AnyController::$variant($c) => $e, )+
                }
            };
        }
    };
}

any_controller! {
    /// Crill v1 (MLP modules).
    CrillMlp(CrillMlp) = ControllerKind::CrillMlp, Some(BUDGET_BYTES);
    /// Crill v2 (SRN modules).
    CrillSrn(CrillSrn) = ControllerKind::CrillSrn, Some(BUDGET_BYTES);
    /// Crill v4 (SLP modules with output feedback).
    CrillSlpFb(CrillSlpFb) = ControllerKind::CrillSlpFb, Some(BUDGET_BYTES);
    /// Crill v3 (plain SLP modules).
    CrillSlp(CrillSlp) = ControllerKind::CrillSlp, Some(BUDGET_BYTES);
    /// Crill with modality-limited modules.
    CrillModal(CrillModal) = ControllerKind::CrillModal, Some(BUDGET_BYTES);
    /// ME (feed-forward gate).
    Me(Me) = ControllerKind::Me, Some(BUDGET_BYTES);
    /// MERGe v1.
    MergeV1(MergeV1) = ControllerKind::MergeV1, Some(BUDGET_BYTES);
    /// MERGe v2.
    MergeV2(MergeV2) = ControllerKind::MergeV2, Some(BUDGET_BYTES);
    /// Meeden's 1-D track robot.
    Meeden(Meeden) = ControllerKind::Meeden, None;
    /// Delayed response: enhanced SRN, frozen weights (ch. 9).
    DelayedEsrn(DelayedEsrn) = ControllerKind::DelayedEsrn, Some(BUDGET_BYTES);
    /// Delayed response: simple dynamic memory, frozen weights (ch. 9).
    DelayedSdm(DelayedSdm) = ControllerKind::DelayedSdm, Some(BUDGET_BYTES);
    /// Delayed response: NARX, frozen weights (ch. 9).
    DelayedNarx(DelayedNarx) = ControllerKind::DelayedNarx, Some(BUDGET_BYTES);
    /// Delayed response: hybrid second-order input-state net, frozen weights (ch. 9).
    DelayedHybrid(DelayedHybrid) = ControllerKind::DelayedHybrid, Some(BUDGET_BYTES);
    /// Delayed response: enhanced SRN with 16 hidden units, frozen weights (an extension).
    DelayedEsrn16(DelayedEsrn16) = ControllerKind::DelayedEsrn16, Some(WIDE_BUDGET_BYTES);
}

impl AnyController {
    /// `size_of::<AnyController>()`.
    pub const STATE_BYTES: usize = core::mem::size_of::<AnyController>();

    /// Whether this firmware offers `kind`.
    pub fn is_available(kind: ControllerKind) -> bool {
        Self::FOOTPRINT.iter().any(|f| f.kind == kind)
    }

    /// The footprint entry of `kind`, if offered.
    pub fn footprint(kind: ControllerKind) -> Option<Footprint> {
        Self::FOOTPRINT.iter().copied().find(|f| f.kind == kind)
    }
}

impl Controller for AnyController {
    fn kind(&self) -> ControllerKind {
        dispatch!(self, c => c.kind())
    }

    fn sensor_shape(&self) -> SensorShape {
        dispatch!(self, c => c.sensor_shape())
    }

    fn outputs(&self) -> u8 {
        dispatch!(self, c => c.outputs())
    }

    /// Re-initialises the same kind in place (use [`AnyController::new`] or
    /// [`AnyController::build_into`] to change kind).
    fn init(&mut self, cfg: &ControllerConfig, seed: u64) -> Result<(), ConfigError> {
        dispatch!(self, c => c.init(cfg, seed))
    }

    fn step(&mut self, inputs: &Inputs) -> Step {
        dispatch!(self, c => c.step(inputs))
    }

    fn ticks(&self) -> u32 {
        dispatch!(self, c => c.ticks())
    }

    fn state_words(&self) -> u32 {
        dispatch!(self, c => c.state_words())
    }

    fn read_words(&self, start: u32, out: &mut [u32]) -> usize {
        dispatch!(self, c => c.read_words(start, out))
    }

    fn write_words(&mut self, start: u32, data: &[u32]) -> Result<(), StateError> {
        dispatch!(self, c => c.write_words(start, data))
    }

    fn weights(&self, f: &mut dyn FnMut(WeightBlock<'_>)) {
        dispatch!(self, c => c.weights(f))
    }

    fn state_bytes(&self) -> usize {
        dispatch!(self, c => c.state_bytes())
    }

    fn state_is_finite(&self) -> bool {
        dispatch!(self, c => c.state_is_finite())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_offered_kind_builds_and_reports_its_own_kind() {
        for f in AnyController::FOOTPRINT {
            let c = AnyController::new(f.kind, &ControllerConfig::default(), 1).unwrap();
            assert_eq!(c.kind(), f.kind);
            assert_eq!(c.state_bytes(), f.state_bytes);
            assert_eq!(c.state_words(), f.state_words);
        }
        // Every kind of the protocol is offered.
        for k in ControllerKind::ALL {
            assert!(AnyController::is_available(k), "{k} not offered");
        }
    }

    /// Steps `c` a few ticks on frames of its own shape (so it has memory, learnt
    /// weights, a moved RNG).
    fn run_a_little(c: &mut AnyController) {
        let s = c.sensor_shape();
        for t in 0..7u8 {
            let v = f32::from(t) / 7.0;
            let bump = [t % 2 == 0; 8];
            let (inputs, _) = Inputs::new(
                s,
                &bump[..usize::from(s.bump)],
                &[v; 12][..usize::from(s.range)],
                &[1.0 - v; 4][..usize::from(s.light)],
                &[v; 4][..usize::from(s.extra)],
            )
            .unwrap();
            c.step(&inputs);
        }
    }

    #[test]
    fn build_into_builds_what_new_builds_whatever_the_slot_held() {
        let cfg = ControllerConfig {
            bias: true,
            ..ControllerConfig::default()
        };
        for f in AnyController::FOOTPRINT {
            let want = AnyController::new(f.kind, &cfg, 7).unwrap();
            let mut slot = None;
            AnyController::build_into(&mut slot, f.kind, &cfg, 7).unwrap();
            assert_eq!(slot.as_ref(), Some(&want), "{} into an empty slot", f.kind);
            // Over every kind (the same one too), after it ran a little.
            for g in AnyController::FOOTPRINT {
                let mut old = AnyController::new(g.kind, &ControllerConfig::default(), 3).unwrap();
                run_a_little(&mut old);
                let mut slot = Some(old);
                AnyController::build_into(&mut slot, f.kind, &cfg, 7).unwrap();
                assert_eq!(slot.as_ref(), Some(&want), "{} over {}", f.kind, g.kind);
            }
        }
    }

    #[test]
    fn a_refused_build_into_leaves_the_slot_alone() {
        let bad = ControllerConfig {
            eta_reward: -1.0,
            ..ControllerConfig::default()
        };
        let mut old =
            AnyController::new(ControllerKind::MergeV1, &ControllerConfig::default(), 3).unwrap();
        run_a_little(&mut old);
        for f in AnyController::FOOTPRINT {
            let want = AnyController::new(f.kind, &bad, 7).unwrap_err();
            let mut slot = None;
            assert_eq!(
                AnyController::build_into(&mut slot, f.kind, &bad, 7),
                Err(want)
            );
            assert_eq!(slot, None);
            let mut slot = Some(old.clone());
            assert_eq!(
                AnyController::build_into(&mut slot, f.kind, &bad, 7),
                Err(want)
            );
            assert_eq!(slot.as_ref(), Some(&old));
        }
    }
}
