//! Each controller kind: the same seed gives the same motor bits, telemetry and weights
//! (compared with `f32::to_bits`) over 10,000 ticks; a checkpoint taken mid-run and
//! restored into a fresh controller continues bit for bit.

// Test code may panic and cast freely: the panic contract (`[workspace.lints]`,
// protocol/README.md "Panic contract") is for library code.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::indexing_slicing,
    clippy::cast_possible_truncation,
    clippy::cast_sign_loss,
    clippy::cast_possible_wrap,
    clippy::cast_precision_loss,
    clippy::cast_lossless
)]

mod controllers_common;

use controllers_common::{Stream, state_words, weight_bits};
use firmware::controllers::{AnyController, Controller};
use protocol::{ControllerConfig, ControllerKind, GateRule, ModuleTraining};

const TICKS: u32 = 10_000;

/// Every kind the firmware offers.
fn kinds() -> impl Iterator<Item = ControllerKind> {
    AnyController::FOOTPRINT.iter().map(|f| f.kind)
}

/// The kinds that learn on the board (CRBP): ch. 6/7 and Meeden.
const CRBP_KINDS: [ControllerKind; 9] = [
    ControllerKind::CrillMlp,
    ControllerKind::CrillSrn,
    ControllerKind::CrillSlpFb,
    ControllerKind::CrillSlp,
    ControllerKind::CrillModal,
    ControllerKind::Me,
    ControllerKind::MergeV1,
    ControllerKind::MergeV2,
    ControllerKind::Meeden,
];

/// Runs `ticks` ticks of `stream` and returns motor bits + telemetry bits per tick.
fn run(c: &mut AnyController, stream: &mut Stream, ticks: u32) -> Vec<u32> {
    let mut trace = Vec::with_capacity(ticks as usize * 6);
    for _ in 0..ticks {
        let step = c.step(&stream.next_inputs());
        trace.push(u32::from(step.motor));
        trace.extend(step.telemetry.search.iter().map(|v| v.to_bits()));
        trace.extend(step.telemetry.gate.iter().map(|v| v.to_bits()));
        trace.extend(step.telemetry.reinforcement.iter().map(|r| *r as u32));
        trace.push(step.telemetry.signal as u32);
        trace.push(step.telemetry.module.map_or(u32::MAX, u32::from));
    }
    trace
}

fn run_fresh(kind: ControllerKind, cfg: &ControllerConfig, seed: u64) -> (Vec<u32>, Vec<u32>) {
    let mut c = AnyController::new(kind, cfg, seed).unwrap();
    let shape = c.sensor_shape();
    let mut stream = Stream::new(shape, 1000 + seed);
    let trace = run(&mut c, &mut stream, TICKS);
    assert!(c.state_is_finite(), "{kind}");
    (trace, weight_bits(&c))
}

#[test]
fn same_seed_same_run_bit_for_bit() {
    let cfg = ControllerConfig::default();
    for kind in kinds() {
        let a = run_fresh(kind, &cfg, 42);
        let b = run_fresh(kind, &cfg, 42);
        assert_eq!(a.0, b.0, "{kind}: traces differ");
        assert_eq!(a.1, b.1, "{kind}: weights differ");
        let c = run_fresh(kind, &cfg, 43);
        assert_ne!(a.1, c.1, "{kind}: another seed gave the same weights");
    }
}

#[test]
fn learning_changes_weights_and_frozen_weights_stay() {
    for kind in CRBP_KINDS {
        let cfg = ControllerConfig::default();
        let fresh = weight_bits(&AnyController::new(kind, &cfg, 5).unwrap());
        let learnt = run_fresh(kind, &cfg, 5).1;
        assert_ne!(
            fresh, learnt,
            "{kind}: nothing was learned in {TICKS} ticks"
        );
        let frozen = ControllerConfig {
            learning: false,
            ..cfg
        };
        let fresh = weight_bits(&AnyController::new(kind, &frozen, 5).unwrap());
        assert_eq!(
            fresh,
            run_fresh(kind, &frozen, 5).1,
            "{kind}: frozen weights moved"
        );
    }
}

fn checkpoint_continues(kind: ControllerKind, cfg: &ControllerConfig) {
    let mut a = AnyController::new(kind, cfg, 9).unwrap();
    let mut stream = Stream::new(a.sensor_shape(), 77);
    run(&mut a, &mut stream, TICKS / 2);
    let words = state_words(&a);
    // A fresh controller of another seed, then the checkpoint written over it.
    let mut b = AnyController::new(kind, cfg, 12345).unwrap();
    b.write_words(0, &words)
        .expect("a checkpoint of the same kind and config restores");
    assert_eq!(state_words(&b), words, "{kind}");
    assert_eq!(b.ticks(), TICKS / 2);
    // Both continue on the same frames.
    let mut stream_b = Stream::new(a.sensor_shape(), 4242);
    let mut stream_a = Stream::new(a.sensor_shape(), 4242);
    let ta = run(&mut a, &mut stream_a, TICKS / 2);
    let tb = run(&mut b, &mut stream_b, TICKS / 2);
    assert_eq!(ta, tb, "{kind}: continuation differs");
    assert_eq!(
        state_words(&a),
        state_words(&b),
        "{kind}: final state differs"
    );
}

#[test]
fn checkpoint_mid_run_then_replay_is_bit_identical() {
    for kind in kinds() {
        checkpoint_continues(kind, &ControllerConfig::default());
    }
}

#[test]
fn checkpoint_replay_holds_for_the_other_options() {
    let mut cfg = ControllerConfig {
        module_training: ModuleTraining::Figure13,
        gate_rule: GateRule::Share,
        bias: true,
        ..ControllerConfig::default()
    };
    cfg.critic.merge = protocol::SignalMerge::Sum;
    for kind in kinds() {
        checkpoint_continues(kind, &cfg);
    }
}

#[test]
fn checkpoint_of_another_kind_or_config_is_refused() {
    let cfg = ControllerConfig::default();
    let a = AnyController::new(ControllerKind::CrillMlp, &cfg, 1).unwrap();
    let words = state_words(&a);
    let other_cfg = ControllerConfig {
        eta_reward: 0.5,
        ..cfg
    };
    let mut b = AnyController::new(ControllerKind::CrillMlp, &other_cfg, 1).unwrap();
    assert!(b.write_words(0, &words).is_err());
    let mut c = AnyController::new(ControllerKind::MergeV1, &cfg, 1).unwrap();
    assert!(c.write_words(0, &words[..8]).is_err());
}

#[test]
fn non_finite_state_words_are_never_stored() {
    for kind in kinds() {
        let cfg = ControllerConfig::default();
        let mut c = AnyController::new(kind, &cfg, 3).unwrap();
        let before = state_words(&c);
        let n = c.state_words();
        // Try NaN and +inf in every word: whatever is accepted must keep the state finite.
        for i in 0..n {
            for bad in [f32::NAN.to_bits(), f32::INFINITY.to_bits()] {
                let _ = c.write_word(i, bad);
            }
        }
        assert!(c.state_is_finite(), "{kind}");
        // Raw words (counters, ticks, RNG) may have changed; weights must not hold NaN.
        let w = weight_bits(&c);
        assert!(w.iter().all(|b| f32::from_bits(*b).is_finite()), "{kind}");
        assert_eq!(before.len(), state_words(&c).len());
    }
}
