//! The control loop's protocol: handshake refusals say what differs, out-of-sequence
//! and malformed frames are rejected and counted, state download / upload round trips
//! (and a bad checkpoint is refused), reset, shutdown, and `run` over a link.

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

use std::collections::VecDeque;

use controllers_common::Stream;
use firmware::control_loop::{ControlLoop, Exit, FrameError, SHAPE_FAULT, packed_shape};
use firmware::controllers::{AnyController, Controller, CrillMlp, SensorShape};
use firmware::link::Link;
use protocol::{
    CHUNK_WORDS, ControllerConfig, ControllerKind, FaultCode, Hello, MAX_FRAME, Message,
    PROTOCOL_VERSION, SCHEMA_ID, SensorFrame, StateChunk, decode, encode,
};

fn hello(kind: ControllerKind, seed: u64) -> Message {
    Message::Hello(Hello::new(7, kind, ControllerConfig::default(), seed))
}

fn fault_of(m: Option<Message>) -> (FaultCode, u32, u32) {
    match m {
        Some(Message::Fault(f)) => (f.code, f.tick, f.detail),
        other => panic!("expected a fault, got {other:?}"),
    }
}

fn started(kind: ControllerKind, seed: u64) -> ControlLoop {
    let mut cl = ControlLoop::<AnyController>::new();
    match cl.handle(&hello(kind, seed)) {
        Some(Message::HelloAck(a)) => {
            assert_eq!(a.controller, kind);
            assert_eq!(a.version, PROTOCOL_VERSION);
            assert_eq!(a.schema, SCHEMA_ID);
            assert_eq!(
                a.state_chunks as u32,
                a.state_words.div_ceil(CHUNK_WORDS as u32)
            );
        }
        other => panic!("expected HelloAck, got {other:?}"),
    }
    cl
}

fn motor(m: Option<Message>, tick: u32) -> protocol::MotorCommand {
    match m {
        Some(Message::Motor(c)) => {
            assert_eq!(c.tick, tick);
            c
        }
        other => panic!("expected Motor for tick {tick}, got {other:?}"),
    }
}

#[test]
fn version_mismatch_is_refused_with_our_version() {
    let mut cl = ControlLoop::<AnyController>::new();
    let mut h = Hello::new(1, ControllerKind::CrillMlp, ControllerConfig::default(), 1);
    h.version = PROTOCOL_VERSION + 1;
    let (code, _, detail) = fault_of(cl.handle(&Message::Hello(h)));
    assert_eq!(
        (code, detail),
        (FaultCode::VersionMismatch, u32::from(PROTOCOL_VERSION))
    );
    assert!(!cl.is_running());
    assert_eq!(cl.counters().refused_hellos, 1);
}

#[test]
fn schema_mismatch_is_refused_with_our_schema() {
    let mut cl = ControlLoop::<AnyController>::new();
    let mut h = Hello::new(1, ControllerKind::CrillMlp, ControllerConfig::default(), 1);
    h.schema ^= 1;
    let (code, _, detail) = fault_of(cl.handle(&Message::Hello(h)));
    assert_eq!((code, detail), (FaultCode::SchemaMismatch, SCHEMA_ID));
}

#[test]
fn unusable_config_and_unknown_kind_are_refused_naming_the_field() {
    let mut cl = ControlLoop::<AnyController>::new();
    let mut cfg = ControllerConfig {
        momentum: 0.9,
        ..ControllerConfig::default()
    };
    let h = Hello::new(1, ControllerKind::MergeV1, cfg, 1);
    assert_eq!(
        fault_of(cl.handle(&Message::Hello(h))).0,
        FaultCode::Unsupported
    );
    assert_eq!(fault_of(cl.handle(&Message::Hello(h))).2, 6);
    cfg.momentum = 0.0;
    cfg.critic.range_threshold = 2.0;
    let h = Hello::new(1, ControllerKind::MergeV1, cfg, 1);
    assert_eq!(fault_of(cl.handle(&Message::Hello(h))).2, 1);
    // A kind this build does not offer is refused naming it (every kind may be offered).
    for kind in ControllerKind::ALL {
        if !AnyController::is_available(kind) {
            let (code, _, detail) = fault_of(cl.handle(&hello(kind, 1)));
            assert_eq!(code, FaultCode::WrongController);
            assert_eq!(detail, u32::from(kind.index()));
        }
    }
    // A loop generic over one controller type refuses the others.
    let mut one = ControlLoop::<CrillMlp>::new();
    assert_eq!(
        fault_of(one.handle(&hello(ControllerKind::Me, 1))),
        (
            FaultCode::WrongController,
            0,
            u32::from(ControllerKind::Me.index())
        )
    );
    assert!(matches!(
        one.handle(&hello(ControllerKind::CrillMlp, 1)),
        Some(Message::HelloAck(_))
    ));
}

#[test]
fn sensor_before_hello_is_not_ready() {
    let mut cl = ControlLoop::<AnyController>::new();
    let (code, _, detail) = fault_of(cl.handle(&Message::Sensor(SensorFrame::default())));
    assert_eq!(
        (code, detail),
        (FaultCode::NotReady, 2),
        "detail: the request's index"
    );
    assert_eq!(cl.counters().not_ready, 1);
}

#[test]
fn out_of_sequence_ticks_are_rejected_counted_and_not_processed() {
    let mut cl = started(ControllerKind::CrillMlp, 3);
    let mut s = Stream::new(SensorShape::CRILL, 1);
    motor(cl.handle(&Message::Sensor(s.next_frame(0))), 0);
    for bad in [0, 2, 7, u32::MAX] {
        let (code, tick, detail) = fault_of(cl.handle(&Message::Sensor(s.next_frame(bad))));
        assert_eq!((code, tick, detail), (FaultCode::OutOfSequence, bad, 1));
    }
    assert_eq!(cl.counters().out_of_sequence, 4);
    assert_eq!(cl.expected_tick(), Some(1));
    motor(cl.handle(&Message::Sensor(s.next_frame(1))), 1);
    assert_eq!(cl.counters().ticks, 2);
}

#[test]
fn wrong_sensor_counts_are_bad_frames_naming_the_counts() {
    let mut cl = started(ControllerKind::MergeV2, 3);
    let mut f = Stream::new(SensorShape::CRILL, 1).next_frame(0);
    f.range.pop();
    let got = SensorShape {
        bump: 4,
        range: 3,
        light: 4,
        extra: 0,
    };
    let (code, _, detail) = fault_of(cl.handle(&Message::Sensor(f)));
    assert_eq!(
        (code, detail),
        (FaultCode::BadFrame, SHAPE_FAULT | 0x0403_0400)
    );
    assert_eq!(packed_shape(got), 0x0403_0400);
    assert_eq!(cl.counters().bad_shapes, 1);
    assert_eq!(cl.expected_tick(), Some(0));
}

#[test]
fn bad_values_are_sanitised_and_counted() {
    let mut cl = started(ControllerKind::CrillSrn, 3);
    let mut f = Stream::new(SensorShape::CRILL, 1).next_frame(0);
    f.range[0] = f32::NAN;
    f.range[1] = f32::INFINITY;
    f.light[2] = -5.0;
    let m = motor(cl.handle(&Message::Sensor(f)), 0);
    assert!(m.telemetry.search.iter().all(|v| v.is_finite()));
    assert_eq!(cl.counters().sanitised_values, 3);
}

/// Downloads the whole state of `cl` as chunks.
fn download(cl: &mut ControlLoop) -> Vec<StateChunk> {
    let total = match cl.handle(&Message::StateRead { index: 0 }) {
        Some(Message::StateChunk(c)) => c.total,
        other => panic!("{other:?}"),
    };
    (0..total)
        .map(|i| match cl.handle(&Message::StateRead { index: i }) {
            Some(Message::StateChunk(c)) => {
                c.validate().unwrap();
                c
            }
            other => panic!("{other:?}"),
        })
        .collect()
}

fn upload(cl: &mut ControlLoop, chunks: &[StateChunk]) -> Vec<Message> {
    chunks
        .iter()
        .map(|c| cl.handle(&Message::StateChunk(c.clone())).unwrap())
        .collect()
}

#[test]
fn state_download_upload_round_trip_continues_bit_for_bit() {
    for f in AnyController::FOOTPRINT {
        let kind = f.kind;
        let mut a = started(kind, 11);
        let shape = a.controller().unwrap().sensor_shape();
        let mut s = Stream::new(shape, 5);
        for t in 0..300 {
            motor(a.handle(&Message::Sensor(s.next_frame(t))), t);
        }
        let chunks = download(&mut a);
        assert_eq!(
            chunks.len(),
            (f.state_words as usize).div_ceil(CHUNK_WORDS),
            "{kind}"
        );
        assert!(chunks.iter().all(|c| c.crc == chunks[0].crc));
        // A new board process: Hello with the same run, then the restore (out of order).
        let mut b = started(kind, 11);
        let mut order: Vec<usize> = (0..chunks.len()).rev().collect();
        order.rotate_left(1);
        for (k, i) in order.iter().enumerate() {
            let reply = b.handle(&Message::StateChunk(chunks[*i].clone()));
            assert_eq!(
                reply,
                Some(Message::StateAck {
                    index: chunks[*i].index,
                    total: chunks[*i].total
                }),
                "{kind} chunk {i}"
            );
            assert_eq!(b.is_running(), k + 1 == order.len(), "{kind}");
        }
        assert_eq!(b.expected_tick(), Some(300), "{kind}");
        for t in 300..600 {
            let f = s.next_frame(t);
            let ma = motor(a.handle(&Message::Sensor(f.clone())), t);
            let mb = motor(b.handle(&Message::Sensor(f)), t);
            assert_eq!(ma, mb, "{kind} tick {t}");
        }
        assert_eq!(download(&mut a), download(&mut b), "{kind}");
    }
}

#[test]
fn a_checkpoint_with_a_wrong_crc_is_refused_and_can_be_retried() {
    let mut a = started(ControllerKind::MergeV1, 2);
    let mut s = Stream::new(SensorShape::CRILL, 5);
    for t in 0..50 {
        motor(a.handle(&Message::Sensor(s.next_frame(t))), t);
    }
    let good = download(&mut a);
    let mut bad = good.clone();
    for c in &mut bad {
        c.crc ^= 0xDEAD;
    }
    let mut b = started(ControllerKind::MergeV1, 2);
    let replies = upload(&mut b, &bad);
    let (code, _, detail) = fault_of(replies.last().cloned());
    assert_eq!(code, FaultCode::BadState);
    assert_eq!(
        detail,
        u32::from(bad.last().unwrap().index),
        "the detail is the chunk"
    );
    assert!(
        replies[..replies.len() - 1]
            .iter()
            .all(|r| matches!(r, Message::StateAck { .. }))
    );
    assert!(!b.is_running());
    let (code, ..) = fault_of(b.handle(&Message::Sensor(s.next_frame(50))));
    assert_eq!(code, FaultCode::NotReady);
    // The host retries with the right checkpoint.
    let replies = upload(&mut b, &good);
    assert!(
        replies
            .iter()
            .all(|r| matches!(r, Message::StateAck { .. }))
    );
    assert!(b.is_running());
    motor(b.handle(&Message::Sensor(s.next_frame(50))), 50);
}

#[test]
fn a_chunk_with_a_non_finite_weight_is_refused_naming_the_word() {
    let mut a = started(ControllerKind::CrillMlp, 2);
    let mut chunks = download(&mut a);
    // Word 52 (chunk 1, word 20) is a weight of module 1 (after the 12 header words).
    chunks[1].data[20] = f32::NAN.to_bits();
    let mut b = started(ControllerKind::CrillMlp, 2);
    let (code, _, detail) = fault_of(b.handle(&Message::StateChunk(chunks[1].clone())));
    assert_eq!((code, detail), (FaultCode::BadState, 1));
    assert!(b.controller().unwrap().state_is_finite());
    // A malformed chunk (wrong total) is refused too.
    let mut c = chunks[2].clone();
    c.total += 1;
    assert_eq!(
        fault_of(b.handle(&Message::StateChunk(c))).0,
        FaultCode::BadState
    );
    assert!(b.counters().bad_state >= 2);
}

#[test]
fn reset_reinitialises_like_a_fresh_hello() {
    let mut a = started(ControllerKind::MergeV2, 1);
    let mut s = Stream::new(SensorShape::CRILL, 5);
    for t in 0..20 {
        motor(a.handle(&Message::Sensor(s.next_frame(t))), t);
    }
    assert!(matches!(
        a.handle(&Message::Reset { seed: 99 }),
        Some(Message::HelloAck(_))
    ));
    assert_eq!(a.expected_tick(), Some(0));
    let mut b = started(ControllerKind::MergeV2, 99);
    let mut s = Stream::new(SensorShape::CRILL, 6);
    for t in 0..20 {
        let f = s.next_frame(t);
        assert_eq!(
            motor(a.handle(&Message::Sensor(f.clone())), t),
            motor(b.handle(&Message::Sensor(f)), t)
        );
    }
}

#[test]
fn shutdown_is_answered_and_ends_the_run() {
    let mut cl = started(ControllerKind::Meeden, 1);
    assert_eq!(cl.handle(&Message::Shutdown), Some(Message::Shutdown));
    assert!(!cl.is_running());
    assert_eq!(
        fault_of(cl.handle(&Message::Sensor(SensorFrame::default()))).0,
        FaultCode::NotReady
    );
}

#[test]
fn board_side_messages_from_the_host_are_out_of_sequence_and_faults_are_not_answered() {
    let mut cl = started(ControllerKind::CrillSlp, 1);
    let (code, _, detail) = fault_of(cl.handle(&Message::StateAck { index: 0, total: 1 }));
    assert_eq!((code, detail), (FaultCode::OutOfSequence, 6));
    let f = protocol::Fault::new(FaultCode::BadFrame, 0, 0);
    assert_eq!(cl.handle(&Message::Fault(f)), None);
    assert_eq!(cl.counters().faults_received, 1);
}

#[test]
fn garbage_and_truncated_frames_are_answered_with_bad_frame() {
    let mut cl = started(ControllerKind::CrillMlp, 1);
    let mut reply = [0u8; MAX_FRAME];
    for garbage in [
        &[][..],
        &[0xFF, 0xFF, 0xFF][..],
        &[2, 0, 9][..],
        &[200; 40][..],
    ] {
        let n = cl.handle_frame(garbage, &mut reply).unwrap().unwrap();
        let (code, ..) = fault_of(Some(decode(&reply[..n]).unwrap()));
        assert_eq!(code, FaultCode::BadFrame, "{garbage:?}");
    }
    let mut buf = [0u8; MAX_FRAME];
    let frame = Stream::new(SensorShape::CRILL, 1).next_frame(0);
    let len = encode(&Message::Sensor(frame), &mut buf).unwrap();
    let n = cl
        .handle_frame(&buf[..len - 1], &mut reply)
        .unwrap()
        .unwrap();
    assert_eq!(
        fault_of(Some(decode(&reply[..n]).unwrap())).0,
        FaultCode::BadFrame
    );
    assert_eq!(cl.counters().rejected_frames, 5);
    // The whole frame still works afterwards.
    let n = cl.handle_frame(&buf[..len], &mut reply).unwrap().unwrap();
    motor(Some(decode(&reply[..n]).unwrap()), 0);
    assert_eq!(
        cl.handle_frame(&buf[..len], &mut [0u8; 4]),
        Err(FrameError::ReplyBufferTooSmall {
            got: 4,
            needed: MAX_FRAME
        })
    );
}

/// A link that plays back frames and records what was sent.
struct Script {
    incoming: VecDeque<Option<Vec<u8>>>,
    sent: Vec<Vec<u8>>,
}

impl Link for Script {
    type Error = &'static str;
    fn send(&mut self, frame: &[u8]) -> Result<(), Self::Error> {
        self.sent.push(frame.to_vec());
        Ok(())
    }
    fn recv(&mut self, buf: &mut [u8]) -> Result<Option<usize>, Self::Error> {
        match self.incoming.pop_front() {
            Some(Some(f)) => {
                buf[..f.len()].copy_from_slice(&f);
                Ok(Some(f.len()))
            }
            Some(None) => Ok(None),
            None => Err("script ended"),
        }
    }
}

fn enc(m: &Message) -> Vec<u8> {
    let mut buf = [0u8; MAX_FRAME];
    let n = encode(m, &mut buf).unwrap();
    buf[..n].to_vec()
}

#[test]
fn run_serves_a_link_until_shutdown() {
    let mut s = Stream::new(SensorShape::CRILL, 1);
    let mut incoming = VecDeque::new();
    incoming.push_back(Some(enc(&hello(ControllerKind::MergeV1, 4))));
    for t in 0..10 {
        incoming.push_back(Some(enc(&Message::Sensor(s.next_frame(t)))));
        incoming.push_back(None); // a receive timeout between ticks
    }
    incoming.push_back(Some(vec![0xFF, 0x00]));
    incoming.push_back(Some(enc(&Message::Shutdown)));
    incoming.push_back(Some(enc(&Message::Sensor(s.next_frame(10)))));
    let mut link = Script {
        incoming,
        sent: Vec::new(),
    };
    let mut cl = ControlLoop::<AnyController>::new();
    assert_eq!(cl.run(&mut link), Exit::Shutdown);
    assert_eq!(link.sent.len(), 1 + 10 + 1 + 1);
    let replies: Vec<Message> = link.sent.iter().map(|f| decode(f).unwrap()).collect();
    assert!(matches!(replies[0], Message::HelloAck(_)));
    for (t, r) in replies[1..11].iter().enumerate() {
        assert!(
            matches!(r, Message::Motor(m) if m.tick == t as u32),
            "{r:?}"
        );
    }
    assert!(matches!(replies[11], Message::Fault(f) if f.code == FaultCode::BadFrame));
    assert_eq!(replies[12], Message::Shutdown);
    assert_eq!(link.incoming.len(), 1, "run stopped at the shutdown");
}

#[test]
fn run_gives_up_after_the_idle_limit_and_reports_link_errors() {
    let mut link = Script {
        incoming: VecDeque::from(vec![None, None, None, None]),
        sent: Vec::new(),
    };
    let mut cl = ControlLoop::<AnyController>::new();
    cl.set_idle_limit(Some(3));
    assert_eq!(cl.run(&mut link), Exit::Idle { timeouts: 3 });
    cl.set_idle_limit(None);
    assert_eq!(cl.run(&mut link), Exit::Link("script ended"));
}

#[test]
fn a_repeated_sensor_frame_of_the_tick_just_stepped_gets_the_cached_reply() {
    let mut cl = started(ControllerKind::MergeV1, 3);
    let mut s = Stream::new(SensorShape::CRILL, 2);
    let frames: Vec<SensorFrame> = (0..4).map(|t| s.next_frame(t)).collect();
    let mut last = None;
    for (t, f) in frames.iter().enumerate().take(3) {
        last = Some(motor(cl.handle(&Message::Sensor(f.clone())), t as u32));
    }
    let before = controllers_common::state_words(cl.controller().unwrap());
    // The host re-sends tick 2 twice (its replies were lost): the same reply each time.
    for _ in 0..2 {
        let again = motor(cl.handle(&Message::Sensor(frames[2].clone())), 2);
        assert_eq!(Some(again), last);
    }
    assert_eq!(cl.counters().repeats, 2);
    assert_eq!(cl.counters().ticks, 3, "not stepped again");
    assert_eq!(cl.counters().out_of_sequence, 0);
    assert_eq!(cl.expected_tick(), Some(3));
    assert_eq!(
        controllers_common::state_words(cl.controller().unwrap()),
        before,
        "not learned again"
    );
    // Only the tick just stepped: an identical repeat of an older tick is refused.
    let (code, tick, detail) = fault_of(cl.handle(&Message::Sensor(frames[1].clone())));
    assert_eq!((code, tick, detail), (FaultCode::OutOfSequence, 1, 3));
    motor(cl.handle(&Message::Sensor(frames[3].clone())), 3);
    assert_eq!(cl.counters().ticks, 4);
}

#[test]
fn a_repeated_sensor_tick_with_other_values_is_out_of_sequence() {
    let mut cl = started(ControllerKind::CrillMlp, 3);
    let mut s = Stream::new(SensorShape::CRILL, 2);
    let mut f = s.next_frame(0);
    f.range[0] = 0.0;
    f.light[1] = f32::NAN;
    let m0 = motor(cl.handle(&Message::Sensor(f.clone())), 0);
    // Another value for the same tick: refused, naming the expected tick.
    let mut other = f.clone();
    other.range[1] = if other.range[1] > 0.5 { 0.25 } else { 0.75 };
    let (code, tick, detail) = fault_of(cl.handle(&Message::Sensor(other)));
    assert_eq!((code, tick, detail), (FaultCode::OutOfSequence, 0, 1));
    // Identical to the bit means the bits: -0.0 == 0.0 but is another frame.
    let mut negzero = f.clone();
    negzero.range[0] = -0.0;
    assert_eq!(
        fault_of(cl.handle(&Message::Sensor(negzero))).0,
        FaultCode::OutOfSequence
    );
    // Another bump or one channel fewer: refused as well.
    let mut bump = f.clone();
    bump.bump[0] = !bump.bump[0];
    assert_eq!(
        fault_of(cl.handle(&Message::Sensor(bump))).0,
        FaultCode::OutOfSequence
    );
    let mut fewer = f.clone();
    fewer.light.pop();
    assert_eq!(
        fault_of(cl.handle(&Message::Sensor(fewer))).0,
        FaultCode::OutOfSequence
    );
    assert_eq!(cl.counters().out_of_sequence, 4);
    assert_eq!(cl.counters().repeats, 0);
    // The same bits (the NaN included) are the repeat.
    assert_eq!(motor(cl.handle(&Message::Sensor(f)), 0), m0);
    assert_eq!(cl.counters().repeats, 1);
    assert_eq!(cl.counters().ticks, 1);
}

#[test]
fn the_reply_cache_is_cleared_by_reset_hello_and_restore() {
    let mut s = Stream::new(SensorShape::CRILL, 2);
    let f0 = s.next_frame(0);
    let f1 = s.next_frame(1);
    for reset in [
        Message::Reset { seed: 3 },
        hello(ControllerKind::MergeV2, 3),
    ] {
        let mut cl = started(ControllerKind::MergeV2, 3);
        motor(cl.handle(&Message::Sensor(f0.clone())), 0);
        motor(cl.handle(&Message::Sensor(f1.clone())), 1);
        assert!(matches!(cl.handle(&reset), Some(Message::HelloAck(_))));
        let (code, tick, detail) = fault_of(cl.handle(&Message::Sensor(f1.clone())));
        assert_eq!((code, tick, detail), (FaultCode::OutOfSequence, 1, 0));
        assert_eq!(cl.counters().repeats, 0);
    }
    // After a restore the checkpoint's next tick is served, not the old cached one.
    let mut a = started(ControllerKind::MergeV2, 3);
    motor(a.handle(&Message::Sensor(f0.clone())), 0);
    let chunks = download(&mut a);
    let mut b = started(ControllerKind::MergeV2, 3);
    motor(b.handle(&Message::Sensor(f0.clone())), 0);
    motor(b.handle(&Message::Sensor(f1.clone())), 1);
    upload(&mut b, &chunks);
    assert!(b.is_running());
    assert_eq!(b.expected_tick(), Some(1));
    assert_eq!(
        motor(b.handle(&Message::Sensor(f1.clone())), 1),
        motor(a.handle(&Message::Sensor(f1)), 1)
    );
    assert_eq!(b.counters().repeats, 0);
}

#[test]
fn a_repeated_state_chunk_of_a_completed_restore_is_acked_without_writing() {
    let mut a = started(ControllerKind::MergeV1, 2);
    let mut s = Stream::new(SensorShape::CRILL, 5);
    for t in 0..30 {
        motor(a.handle(&Message::Sensor(s.next_frame(t))), t);
    }
    let chunks = download(&mut a);
    assert!(chunks.len() >= 2);
    let mut b = started(ControllerKind::MergeV1, 2);
    let replies = upload(&mut b, &chunks);
    assert!(
        replies
            .iter()
            .all(|r| matches!(r, Message::StateAck { .. }))
    );
    assert!(b.is_running());
    let restored = controllers_common::state_words(b.controller().unwrap());
    // The host's retry of the last chunk (its ack was lost), then of an earlier one.
    let last = chunks.last().unwrap();
    for c in [last, &chunks[0]] {
        assert_eq!(
            b.handle(&Message::StateChunk(c.clone())),
            Some(Message::StateAck {
                index: c.index,
                total: c.total
            })
        );
        assert!(b.is_running(), "no new, incomplete restore was started");
    }
    assert_eq!(b.counters().repeats, 2);
    assert_eq!(b.counters().bad_state, 0);
    assert_eq!(
        controllers_common::state_words(b.controller().unwrap()),
        restored
    );
    // The next Sensor is served (not NotReady), as on the board that was downloaded.
    assert_eq!(b.expected_tick(), Some(30));
    let f = s.next_frame(30);
    assert_eq!(
        motor(b.handle(&Message::Sensor(f.clone())), 30),
        motor(a.handle(&Message::Sensor(f)), 30)
    );
    assert_eq!(b.counters().not_ready, 0);
}
