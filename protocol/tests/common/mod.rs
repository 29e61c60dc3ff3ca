//! Instances and proptest strategies shared by the integration tests.
#![allow(dead_code)]

use proptest::collection::vec as pvec;
use proptest::prelude::*;
use protocol::*;

/// A heapless Vec from an iterator that the caller sized to fit.
pub fn hv<T, const N: usize>(items: impl IntoIterator<Item = T>) -> heapless::Vec<T, N> {
    let mut v = heapless::Vec::new();
    for x in items {
        assert!(v.push(x).is_ok(), "test instance exceeds capacity {N}");
    }
    v
}

/// Encodes with a MAX_FRAME buffer (the bound every message must fit).
pub fn enc(msg: &Message) -> Vec<u8> {
    let mut buf = [0u8; MAX_FRAME];
    let n = encode(msg, &mut buf).expect("every message fits MAX_FRAME");
    buf[..n].to_vec()
}

/// Encodes as a COBS frame with a MAX_COBS_FRAME buffer.
pub fn enc_cobs(msg: &Message) -> Vec<u8> {
    let mut buf = [0u8; MAX_COBS_FRAME];
    let n = encode_cobs(msg, &mut buf).expect("every COBS frame fits MAX_COBS_FRAME");
    buf[..n].to_vec()
}

/// The state the golden StateChunk is taken from: words 0..40.
pub fn golden_state() -> [u32; 40] {
    core::array::from_fn(|i| i as u32)
}

/// The golden Hello's configuration, spelled out so that the pinned bytes do not
/// move when a default does (the thesis' ch. 6/7 training settings; critic Max / Min /
/// 0.25 / 0.0 / Priority).
pub fn golden_config() -> ControllerConfig {
    ControllerConfig {
        eta_reward: 0.3,
        eta_punish: 0.1,
        momentum: 0.0,
        init_weight: 0.1,
        bias: false,
        learning: true,
        module_training: ModuleTraining::Prose,
        gate_rule: GateRule::Posterior,
        gamma: 0.3,
        critic: CriticConfig {
            light_combine: Combine::Max,
            range_combine: Combine::Min,
            range_threshold: 0.25,
            light_deadband: 0.0,
            merge: SignalMerge::Priority,
            mode: CriticMode::Thesis,
            robust: RobustCritic {
                light_fast: 1.0,
                light_slow: 0.25,
                light_k: 1.0,
                range_fast: 1.0,
                range_slow: 1.0,
                range_k: 0.0,
                noise_rate: 0.015_625,
                noise_floor: 0.0,
            },
            field: FieldCritic {
                moves: [5, 3, 6, 4, 0, 2, 7, 1],
                forget: 0.02,
                gradient_prior: 0.001,
                k: 0.5,
                change_k: 6.0,
                raw_k: 2.0,
                noise_rate: 0.015_625,
                baseline: 12.0,
                range_alpha: 0.3,
                range_jump: 0.1,
                explore: 0.02,
                blind_k: 3.0,
                gain_prior: 0.0,
                heading_cos: 0.0,
            },
        },
    }
}

/// One instance of every variant, in wire order, with a file-name-friendly label.
/// `tests/golden.rs` pins their bytes; the fuzz corpus holds them.
pub fn golden_messages() -> Vec<(&'static str, Message)> {
    let state = golden_state();
    vec![
        (
            "hello",
            Message::Hello(Hello::new(
                0x0123_4567_89AB,
                ControllerKind::MergeV1,
                golden_config(),
                42,
            )),
        ),
        (
            "hello_ack",
            Message::HelloAck(HelloAck::new(ControllerKind::CrillSrn, 300, 10)),
        ),
        (
            "sensor",
            Message::Sensor(SensorFrame {
                tick: 1000,
                bump: hv([true, false, false, true]),
                range: hv([1.0, 0.5, 0.25, 0.125]),
                light: hv([0.0, 0.75]),
                extra: hv([1.0]),
            }),
        ),
        (
            "motor",
            Message::Motor(MotorCommand {
                tick: 1000,
                motor: 0b101,
                telemetry: Telemetry {
                    search: hv([0.9, 0.1, 0.5]),
                    reinforcement: hv([-1, 0, 1]),
                    signal: -1,
                    module: Some(2),
                    gate: hv([0.25, 0.75]),
                },
            }),
        ),
        ("state_read", Message::StateRead { index: 3 }),
        (
            "state_chunk",
            Message::StateChunk(
                StateChunk::from_state(&state, 1, crc32_words(&state)).expect("chunk 1 of 40"),
            ),
        ),
        ("state_ack", Message::StateAck { index: 1, total: 2 }),
        ("reset", Message::Reset { seed: 0xDEAD_BEEF }),
        ("shutdown", Message::Shutdown),
        (
            "fault",
            Message::Fault(Fault {
                code: FaultCode::OutOfSequence,
                tick: 1001,
                detail: 1000,
            }),
        ),
    ]
}

/// The largest possible instance of every variant, in wire order: every varint at its
/// type's maximum, every list full, every Option `Some`.
pub fn largest_messages() -> Vec<Message> {
    let big_config = ControllerConfig {
        module_training: ModuleTraining::Prose,
        gate_rule: GateRule::Share,
        critic: CriticConfig {
            light_combine: Combine::Sum,
            range_combine: Combine::Sum,
            range_threshold: f32::MAX,
            light_deadband: f32::MIN,
            merge: SignalMerge::Sum,
            mode: CriticMode::Robust,
            robust: RobustCritic {
                light_fast: f32::MAX,
                light_slow: f32::MAX,
                light_k: f32::MAX,
                range_fast: f32::MAX,
                range_slow: f32::MAX,
                range_k: f32::MAX,
                noise_rate: f32::MAX,
                noise_floor: f32::MAX,
            },
            field: FieldCritic {
                moves: [u8::MAX; 8],
                forget: f32::MAX,
                gradient_prior: f32::MAX,
                k: f32::MAX,
                change_k: f32::MAX,
                raw_k: f32::MAX,
                noise_rate: f32::MAX,
                baseline: f32::MAX,
                range_alpha: f32::MAX,
                range_jump: f32::MAX,
                explore: f32::MAX,
                blind_k: f32::MAX,
                gain_prior: f32::MAX,
                heading_cos: f32::MAX,
            },
        },
        ..ControllerConfig::default()
    };
    vec![
        Message::Hello(Hello {
            version: u16::MAX,
            schema: u32::MAX,
            run_id: u64::MAX,
            controller: ControllerKind::DelayedNarx,
            config: big_config,
            seed: u64::MAX,
        }),
        Message::HelloAck(HelloAck {
            version: u16::MAX,
            schema: u32::MAX,
            controller: ControllerKind::DelayedNarx,
            state_words: u32::MAX,
            state_chunks: u16::MAX,
        }),
        Message::Sensor(SensorFrame {
            tick: u32::MAX,
            bump: hv([true; MAX_BUMP]),
            range: hv([1.0; MAX_RANGE]),
            light: hv([1.0; MAX_LIGHT]),
            extra: hv([1.0; MAX_EXTRA]),
        }),
        Message::Motor(MotorCommand {
            tick: u32::MAX,
            motor: u8::MAX,
            telemetry: Telemetry {
                search: hv([0.5; MAX_OUTPUTS]),
                reinforcement: hv([-1; MAX_CRITICS]),
                signal: -1,
                module: Some(u8::MAX),
                gate: hv([0.5; MAX_GATE]),
            },
        }),
        Message::StateRead { index: u16::MAX },
        Message::StateChunk(StateChunk {
            index: u16::MAX,
            total: u16::MAX,
            words: u32::MAX,
            data: hv([u32::MAX; CHUNK_WORDS]),
            crc: u32::MAX,
        }),
        Message::StateAck {
            index: u16::MAX,
            total: u16::MAX,
        },
        Message::Reset { seed: u64::MAX },
        Message::Shutdown,
        Message::Fault(Fault {
            code: FaultCode::Unsupported,
            tick: u32::MAX,
            detail: u32::MAX,
        }),
    ]
}

// ---------------------------------------------------------------------------------
// proptest strategies

/// Finite floats, including edge cases (±0, subnormals, extremes).
pub fn finite_f32() -> BoxedStrategy<f32> {
    prop_oneof![
        4 => -1.0e3f32..1.0e3f32,
        2 => 0.0f32..=1.0f32,
        1 => Just(0.0f32),
        1 => Just(-0.0f32),
        1 => Just(f32::MIN_POSITIVE / 2.0),
        1 => Just(f32::MAX),
        1 => Just(f32::MIN),
        2 => any::<u32>()
            .prop_map(f32::from_bits)
            .prop_filter("finite", |f| f.is_finite()),
    ]
    .boxed()
}

/// Any bit pattern: NaNs with payloads and ±inf included.
pub fn any_bits_f32() -> BoxedStrategy<f32> {
    prop_oneof![
        any::<u32>().prop_map(f32::from_bits),
        Just(f32::NAN),
        Just(f32::INFINITY),
        Just(f32::NEG_INFINITY),
        Just(f32::from_bits(0x7FC0_0001)),
        Just(f32::from_bits(0xFF80_0001)),
    ]
    .boxed()
}

fn hvec<T: core::fmt::Debug + Clone + 'static, const N: usize>(
    elem: impl Strategy<Value = T> + 'static,
) -> BoxedStrategy<heapless::Vec<T, N>> {
    pvec(elem, 0..=N).prop_map(hv).boxed()
}

fn pick<T: Copy + core::fmt::Debug + 'static>(all: &'static [T]) -> BoxedStrategy<T> {
    proptest::sample::select(all).boxed()
}

pub fn arb_config(f: BoxedStrategy<f32>) -> BoxedStrategy<ControllerConfig> {
    let critic = (
        pick(&Combine::ALL),
        pick(&Combine::ALL),
        f.clone(),
        f.clone(),
        pick(&SignalMerge::ALL),
        pick(&CriticMode::ALL),
        (f.clone(), f.clone(), f.clone(), f.clone()),
        (f.clone(), f.clone(), f.clone(), f.clone()),
        (
            any::<[u8; 8]>(),
            (f.clone(), f.clone(), f.clone()),
            (f.clone(), f.clone(), f.clone()),
            (f.clone(), f.clone(), f.clone()),
            (f.clone(), f.clone(), f.clone(), f.clone()),
        ),
    )
        .prop_map(
            |(
                lc,
                rc,
                rt,
                ld,
                m,
                mode,
                (lf, ls, lk, rf),
                (rs, rk, nr, nf),
                (moves, (fo, gp, k), (ck, rawk, fnr), (bl, ra, rj), (ex, bk, gpr, wc)),
            )| CriticConfig {
                light_combine: lc,
                range_combine: rc,
                range_threshold: rt,
                light_deadband: ld,
                merge: m,
                mode,
                robust: RobustCritic {
                    light_fast: lf,
                    light_slow: ls,
                    light_k: lk,
                    range_fast: rf,
                    range_slow: rs,
                    range_k: rk,
                    noise_rate: nr,
                    noise_floor: nf,
                },
                field: FieldCritic {
                    moves,
                    forget: fo,
                    gradient_prior: gp,
                    k,
                    change_k: ck,
                    raw_k: rawk,
                    noise_rate: fnr,
                    baseline: bl,
                    range_alpha: ra,
                    range_jump: rj,
                    explore: ex,
                    blind_k: bk,
                    gain_prior: gpr,
                    heading_cos: wc,
                },
            },
        );
    (
        (f.clone(), f.clone(), f.clone(), f.clone()),
        (any::<bool>(), any::<bool>()),
        pick(&ModuleTraining::ALL),
        pick(&GateRule::ALL),
        f,
        critic,
    )
        .prop_map(
            |((er, ep, mo, iw), (bias, learning), mt, gr, gamma, critic)| ControllerConfig {
                eta_reward: er,
                eta_punish: ep,
                momentum: mo,
                init_weight: iw,
                bias,
                learning,
                module_training: mt,
                gate_rule: gr,
                gamma,
                critic,
            },
        )
        .boxed()
}

pub fn arb_message(f: BoxedStrategy<f32>) -> BoxedStrategy<Message> {
    let hello = (
        any::<u16>(),
        any::<u32>(),
        any::<u64>(),
        pick(&ControllerKind::ALL),
        arb_config(f.clone()),
        any::<u64>(),
    )
        .prop_map(|(version, schema, run_id, controller, config, seed)| {
            Message::Hello(Hello {
                version,
                schema,
                run_id,
                controller,
                config,
                seed,
            })
        });
    let ack = (
        any::<u16>(),
        any::<u32>(),
        pick(&ControllerKind::ALL),
        any::<u32>(),
        any::<u16>(),
    )
        .prop_map(|(version, schema, controller, state_words, state_chunks)| {
            Message::HelloAck(HelloAck {
                version,
                schema,
                controller,
                state_words,
                state_chunks,
            })
        });
    let sensor = (
        any::<u32>(),
        hvec::<bool, MAX_BUMP>(any::<bool>()),
        hvec::<f32, MAX_RANGE>(f.clone()),
        hvec::<f32, MAX_LIGHT>(f.clone()),
        hvec::<f32, MAX_EXTRA>(f.clone()),
    )
        .prop_map(|(tick, bump, range, light, extra)| {
            Message::Sensor(SensorFrame {
                tick,
                bump,
                range,
                light,
                extra,
            })
        });
    let motor = (
        any::<u32>(),
        any::<u8>(),
        hvec::<f32, MAX_OUTPUTS>(f.clone()),
        hvec::<i8, MAX_CRITICS>(any::<i8>()),
        any::<i8>(),
        proptest::option::of(any::<u8>()),
        hvec::<f32, MAX_GATE>(f),
    )
        .prop_map(
            |(tick, motor, search, reinforcement, signal, module, gate)| {
                Message::Motor(MotorCommand {
                    tick,
                    motor,
                    telemetry: Telemetry {
                        search,
                        reinforcement,
                        signal,
                        module,
                        gate,
                    },
                })
            },
        );
    let chunk = (
        any::<u16>(),
        any::<u16>(),
        any::<u32>(),
        hvec::<u32, CHUNK_WORDS>(any::<u32>()),
        any::<u32>(),
    )
        .prop_map(|(index, total, words, data, crc)| {
            Message::StateChunk(StateChunk {
                index,
                total,
                words,
                data,
                crc,
            })
        });
    let fault = (pick(&FaultCode::ALL), any::<u32>(), any::<u32>())
        .prop_map(|(code, tick, detail)| Message::Fault(Fault { code, tick, detail }));
    prop_oneof![
        hello,
        ack,
        sensor,
        motor,
        any::<u16>().prop_map(|index| Message::StateRead { index }),
        chunk,
        (any::<u16>(), any::<u16>()).prop_map(|(index, total)| Message::StateAck { index, total }),
        any::<u64>().prop_map(|seed| Message::Reset { seed }),
        Just(Message::Shutdown),
        fault,
    ]
    .boxed()
}
