//! Every controller kind driven through the control loop's byte interface for 100,000
//! ticks of random and adversarial frames: plausible readings, NaN, ±∞, huge and
//! negative values, sensors stuck for hundreds of ticks, wrong counts, random bytes,
//! truncated frames, wrong ticks. Every reply must decode and be well formed, the
//! weights must stay finite, nothing may panic.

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

use controllers_common::{Stream, weight_bits};
use firmware::control_loop::ControlLoop;
use firmware::controllers::{AnyController, Controller};
use firmware::rng::Rng;
use protocol::{
    ControllerConfig, ControllerKind, FaultCode, Hello, MAX_FRAME, Message, SensorFrame, decode,
    encode,
};

const TICKS: u32 = 100_000;
/// Frames sent at most per kind (valid ticks are ~75 % of frames).
const MAX_FRAMES: u32 = 200_000;

const NASTY: [f32; 9] = [
    f32::NAN,
    f32::INFINITY,
    f32::NEG_INFINITY,
    f32::MAX,
    -f32::MAX,
    1e30,
    -1.0,
    2.0,
    f32::MIN_POSITIVE,
];

fn nasty(rng: &mut Rng) -> f32 {
    NASTY[rng.below(NASTY.len() as u32) as usize]
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Kind {
    Plain,
    Nasty,
    Stuck,
    WrongCount,
    RandomBytes,
    Truncated,
    WrongTick,
}

fn pick(rng: &mut Rng) -> Kind {
    match rng.below(100) {
        0..=64 => Kind::Plain,
        65..=76 => Kind::Nasty,
        77..=84 => Kind::Stuck,
        85..=88 => Kind::WrongCount,
        89..=92 => Kind::RandomBytes,
        93..=96 => Kind::Truncated,
        _ => Kind::WrongTick,
    }
}

fn check_motor(m: &protocol::MotorCommand, tick: u32, outputs: u8, kind: ControllerKind) {
    assert_eq!(m.tick, tick, "{kind}");
    assert!(
        u32::from(m.motor) < 1 << outputs,
        "{kind}: motor {:#b}",
        m.motor
    );
    let t = &m.telemetry;
    assert_eq!(t.search.len(), outputs as usize, "{kind}");
    assert!(
        t.search.iter().all(|v| (0.0..=1.0).contains(v)),
        "{kind}: {:?}",
        t.search
    );
    // CRBP controllers report the three critics; frozen (supervised) nets may not.
    assert!(matches!(t.reinforcement.len(), 0 | 3), "{kind}");
    assert!(
        t.reinforcement.iter().all(|r| (-1..=1).contains(r)),
        "{kind}"
    );
    assert!((-1..=1).contains(&t.signal), "{kind}");
    if !t.gate.is_empty() {
        let s: f32 = t.gate.iter().sum();
        assert!(t.gate.iter().all(|g| g.is_finite() && *g >= 0.0), "{kind}");
        assert!((s - 1.0).abs() < 1e-3, "{kind}: gate sums to {s}");
    }
    if let Some(m) = t.module {
        assert!(m < 3, "{kind}: module {m}");
    }
}

fn drive(kind: ControllerKind) {
    let mut cl = ControlLoop::<AnyController>::new();
    let mut rx = [0u8; MAX_FRAME];
    let mut tx = [0u8; MAX_FRAME];
    let h = Message::Hello(Hello::new(1, kind, ControllerConfig::default(), 17));
    let n = encode(&h, &mut tx).unwrap();
    let r = cl.handle_frame(&tx[..n], &mut rx).unwrap().unwrap();
    assert!(
        matches!(decode(&rx[..r]), Ok(Message::HelloAck(_))),
        "{kind}"
    );
    let ctrl = cl.controller().unwrap();
    let (shape, outputs) = (ctrl.sensor_shape(), ctrl.outputs());
    let mut stream = Stream::new(shape, 99);
    let mut rng = Rng::new(kind.index() as u64);
    let mut tick = 0u32;
    let mut stuck: Option<(SensorFrame, u32)> = None;
    let mut frames = 0u32;
    while tick < TICKS {
        frames += 1;
        assert!(
            frames <= MAX_FRAMES,
            "{kind}: {frames} frames for {tick} ticks"
        );
        let what = pick(&mut rng);
        let mut f = stream.next_frame(tick);
        match what {
            Kind::Nasty => {
                for v in f.range.iter_mut().chain(f.light.iter_mut()) {
                    if rng.below(2) == 0 {
                        *v = nasty(&mut rng);
                    }
                }
            }
            Kind::Stuck => {
                // Hold one frame's readings for a stretch of up to 500 ticks.
                let (held, left) = stuck.get_or_insert_with(|| (f.clone(), rng.below(500)));
                let mut g = held.clone();
                g.tick = tick;
                f = g;
                if *left == 0 {
                    stuck = None;
                } else {
                    *left -= 1;
                }
            }
            Kind::WrongCount => match rng.below(3) {
                0 => {
                    if f.bump.pop().is_none() {
                        let _ = f.bump.push(true);
                    }
                }
                1 => {
                    if f.range.push(0.5).is_err() {
                        f.range.pop();
                    }
                }
                _ => {
                    if f.extra.push(1.0).is_err() {
                        f.extra.pop();
                    }
                }
            },
            Kind::WrongTick => f.tick = tick.wrapping_add(1 + rng.below(1000)),
            _ => {}
        }
        let msg = Message::Sensor(f);
        let mut len = encode(&msg, &mut tx).unwrap();
        match what {
            Kind::RandomBytes => {
                len = rng.below(MAX_FRAME as u32 + 1) as usize;
                rng.fill_bytes(&mut tx[..len]);
            }
            Kind::Truncated => len = rng.below(len as u32) as usize,
            _ => {}
        }
        let r = cl
            .handle_frame(&tx[..len], &mut rx)
            .unwrap()
            .expect("every sensor frame gets a reply");
        let reply =
            decode(&rx[..r]).unwrap_or_else(|e| panic!("{kind}: reply does not decode: {e}"));
        match reply {
            Message::Motor(m) => {
                assert!(
                    matches!(
                        what,
                        Kind::Plain | Kind::Nasty | Kind::Stuck | Kind::RandomBytes
                    ),
                    "{kind}: {what:?} was answered with a motor command"
                );
                check_motor(&m, tick, outputs, kind);
                tick += 1;
            }
            Message::Fault(fl) => {
                let ok = match what {
                    Kind::WrongCount => fl.code == FaultCode::BadFrame,
                    Kind::WrongTick => fl.code == FaultCode::OutOfSequence,
                    // Random bytes or a truncated frame may decode as another message.
                    Kind::RandomBytes | Kind::Truncated => true,
                    _ => false,
                };
                assert!(ok, "{kind}: {what:?} answered with {fl:?}");
            }
            // Random bytes may happen to be a valid request of another kind.
            other => assert!(
                matches!(what, Kind::RandomBytes | Kind::Truncated),
                "{kind}: {what:?} answered with {other:?}"
            ),
        }
        if !cl.is_running() {
            // A random frame was a Shutdown, a Reset, a Hello or a state chunk:
            // start the run again (the expected tick follows the controller).
            let n = encode(&h, &mut tx).unwrap();
            cl.handle_frame(&tx[..n], &mut rx).unwrap();
        }
        if let Some(t) = cl.expected_tick() {
            tick = t;
        }
        if frames.is_multiple_of(10_000) {
            let c = cl.controller().unwrap();
            assert!(c.state_is_finite(), "{kind}");
        }
    }
    let c = cl.controller().unwrap();
    assert!(c.state_is_finite(), "{kind}");
    assert!(
        weight_bits(c)
            .iter()
            .all(|b| f32::from_bits(*b).is_finite()),
        "{kind}: non-finite weight"
    );
    let counters = cl.counters();
    assert!(
        counters.rejected_frames > 0 && counters.bad_shapes > 0,
        "{kind}"
    );
    assert!(
        counters.out_of_sequence > 0 && counters.sanitised_values > 0,
        "{kind}"
    );
}

macro_rules! per_kind {
    ($($name:ident => $kind:expr;)+) => {
        $(#[test]
        fn $name() {
            drive($kind);
        })+
    };
}

per_kind! {
    crill_mlp_survives_100k_adversarial_ticks => ControllerKind::CrillMlp;
    crill_srn_survives_100k_adversarial_ticks => ControllerKind::CrillSrn;
    crill_slp_fb_survives_100k_adversarial_ticks => ControllerKind::CrillSlpFb;
    crill_slp_survives_100k_adversarial_ticks => ControllerKind::CrillSlp;
    crill_modal_survives_100k_adversarial_ticks => ControllerKind::CrillModal;
    me_survives_100k_adversarial_ticks => ControllerKind::Me;
    merge_v1_survives_100k_adversarial_ticks => ControllerKind::MergeV1;
    merge_v2_survives_100k_adversarial_ticks => ControllerKind::MergeV2;
    meeden_survives_100k_adversarial_ticks => ControllerKind::Meeden;
}

/// The kinds with a test of their own above.
const COVERED: [ControllerKind; 9] = [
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

#[test]
fn every_other_offered_kind_survives_100k_adversarial_ticks() {
    for f in AnyController::FOOTPRINT {
        if !COVERED.contains(&f.kind) {
            drive(f.kind);
        }
    }
}
