//! The lockstep driver over the in-process transport: handshake refusals, tick
//! checks, bit-for-bit determinism, and recovery from a lost board through
//! checkpoints (the hooks the shared-memory transport uses).

use host_sim::link::{self, DriverError, Goal, InProc, LinkError, RunOptions, RunSpec, Transport};
use host_sim::world::World;
use protocol::{ControllerConfig, ControllerKind, HelloAck, Message};

#[path = "common/flaky.rs"]
mod flaky;
use flaky::Flaky;

fn spec(kind: ControllerKind, seed: u64) -> RunSpec {
    RunSpec {
        world: World::builtin("crill-lights").expect("built-in world"),
        controller: kind,
        config: ControllerConfig::default(),
        controller_seed: seed,
        sim_seed: seed ^ 7,
        run_id: seed,
    }
}

fn opts(ticks: u32) -> RunOptions {
    RunOptions {
        tick_limit: ticks,
        record_trajectory: true,
        record_motor: true,
        record_ticks: true,
        ..RunOptions::default()
    }
}

/// Wraps a transport and rewrites or drops replies.
struct Tamper<F: FnMut(&Message, Message) -> Result<Message, LinkError>> {
    inner: InProc,
    f: F,
}

impl<F: FnMut(&Message, Message) -> Result<Message, LinkError>> Transport for Tamper<F> {
    fn exchange(&mut self, request: &Message) -> Result<Message, LinkError> {
        let reply = self.inner.exchange(request)?;
        (self.f)(request, reply)
    }
    fn name(&self) -> &str {
        "tamper"
    }
}

#[test]
fn same_seed_same_run_bit_for_bit() {
    let s = spec(ControllerKind::CrillMlp, 42);
    let a = link::run(&mut InProc::new(), &s, &opts(800)).expect("run a");
    let b = link::run(&mut InProc::new(), &s, &opts(800)).expect("run b");
    assert_eq!(a.motor, b.motor);
    assert_eq!(a.signals, b.signals);
    let bits = |r: &link::RunResult| -> Vec<(u64, u64)> {
        r.trajectory
            .as_ref()
            .expect("recorded")
            .iter()
            .map(|p| (p.x.to_bits(), p.y.to_bits()))
            .collect()
    };
    assert_eq!(bits(&a), bits(&b));
    assert_eq!(a.ticks, 800.min(a.ticks));
    assert_eq!(a.motor.as_ref().map(Vec::len), Some(a.signals.len()));
    assert_eq!(
        a.trajectory.as_ref().map(Vec::len),
        Some(a.signals.len() + 1),
        "start pose plus one point per tick"
    );
    assert!(a.clean_shutdown);
    let c = link::run(
        &mut InProc::new(),
        &spec(ControllerKind::CrillMlp, 43),
        &opts(800),
    )
    .expect("run c");
    assert_ne!(a.motor, c.motor, "another seed gives another run");
}

#[test]
fn a_run_stops_at_the_tick_limit_as_a_failure() {
    let r = link::run(&mut InProc::new(), &spec(ControllerKind::Me, 1), &opts(50)).expect("run");
    assert!(!r.success);
    assert_eq!(r.ticks, 50);
    assert_eq!(r.signals.len(), 50);
    assert_eq!(r.ack.controller, ControllerKind::Me);
}

#[test]
fn handshake_refuses_a_board_running_another_controller() {
    let mut t = Tamper {
        inner: InProc::new(),
        f: |_req: &Message, reply: Message| {
            Ok(match reply {
                Message::HelloAck(a) => Message::HelloAck(HelloAck::new(
                    ControllerKind::MergeV2,
                    a.state_words,
                    a.state_chunks,
                )),
                m => m,
            })
        },
    };
    let e = link::run(&mut t, &spec(ControllerKind::CrillSrn, 1), &opts(10)).unwrap_err();
    assert!(matches!(e, DriverError::Handshake(_)), "{e:?}");
    let msg = e.to_string();
    assert!(
        msg.contains("crill-srn") && msg.contains("merge-v2"),
        "{msg}"
    );
}

#[test]
fn handshake_refuses_another_protocol_version_saying_both() {
    let mut t = Tamper {
        inner: InProc::new(),
        f: |_req: &Message, reply: Message| {
            Ok(match reply {
                Message::HelloAck(mut a) => {
                    a.version = protocol::PROTOCOL_VERSION + 1;
                    Message::HelloAck(a)
                }
                m => m,
            })
        },
    };
    let e = link::run(&mut t, &spec(ControllerKind::CrillMlp, 1), &opts(10)).unwrap_err();
    let msg = e.to_string();
    assert!(msg.contains("version"), "{msg}");
    assert!(
        msg.contains(&protocol::PROTOCOL_VERSION.to_string())
            && msg.contains(&(protocol::PROTOCOL_VERSION + 1).to_string()),
        "{msg}"
    );
}

#[test]
fn handshake_refusal_by_the_board_names_the_field() {
    let mut s = spec(ControllerKind::CrillMlp, 1);
    s.config.momentum = 0.9;
    let e = link::run(&mut InProc::new(), &s, &opts(10)).unwrap_err();
    assert!(
        matches!(
            e,
            DriverError::Refused {
                request: "Hello",
                ..
            }
        ),
        "{e:?}"
    );
    assert!(e.to_string().contains("momentum"), "{e}");
}

#[test]
fn a_motor_command_for_another_tick_is_an_error() {
    let mut t = Tamper {
        inner: InProc::new(),
        f: |_req: &Message, reply: Message| {
            Ok(match reply {
                Message::Motor(mut m) if m.tick == 5 => {
                    m.tick = 6;
                    Message::Motor(m)
                }
                m => m,
            })
        },
    };
    let e = link::run(&mut t, &spec(ControllerKind::CrillMlp, 1), &opts(20)).unwrap_err();
    assert_eq!(e, DriverError::TickMismatch { sent: 5, got: 6 });
}

#[test]
fn garbage_bytes_get_a_bad_frame_fault_not_a_crash() {
    let mut t = InProc::new();
    let reply = t.exchange_bytes(&[0xff, 0xff, 0xff]).expect("a reply");
    match protocol::decode(&reply).expect("decodes") {
        Message::Fault(f) => assert_eq!(f.code, protocol::FaultCode::BadFrame),
        m => panic!("expected a fault, got {m:?}"),
    }
    assert_eq!(t.board().counters().rejected_frames, 1);
}

#[test]
fn lost_board_is_recovered_from_the_last_checkpoint_with_the_same_result() {
    let s = spec(ControllerKind::CrillMlp, 9);
    let clean = link::run(&mut InProc::new(), &s, &opts(600)).expect("clean run");
    let mut o = opts(600);
    o.checkpoint_every = Some(100);
    // exchanges: 1 Hello, then per tick one Sensor, plus StateRead chunks at each
    // checkpoint; fail somewhere past the second checkpoint and once more later
    let mut t = Flaky {
        inner: InProc::new(),
        exchanges: 0,
        fail_at: vec![260, 555],
    };
    let r = link::run(&mut t, &s, &o).expect("recovered run");
    assert_eq!(r.faults.len(), 2, "{:?}", r.faults);
    for f in &r.faults {
        assert!(f.restored_to % 100 == 0 && f.restored_to > 0, "{f:?}");
        assert!(
            f.replayed < 100,
            "replayed at most a checkpoint interval: {f:?}"
        );
        assert!(f.error.contains("injected"), "{f:?}");
    }
    assert!(r.checkpoints >= 5, "{}", r.checkpoints);
    assert_eq!(
        r.motor, clean.motor,
        "same motor bits as the undisturbed run"
    );
    assert_eq!(r.signals, clean.signals);
    assert_eq!(r.trajectory, clean.trajectory);
    assert_eq!(r.ticks, clean.ticks);
    assert_eq!(t.inner.restarts(), 2);
}

#[test]
fn lost_board_without_checkpoints_replays_from_the_start() {
    let s = spec(ControllerKind::MergeV1, 3);
    let clean = link::run(&mut InProc::new(), &s, &opts(300)).expect("clean run");
    let mut t = Flaky {
        inner: InProc::new(),
        exchanges: 0,
        fail_at: vec![150],
    };
    let r = link::run(&mut t, &s, &opts(300)).expect("recovered run");
    assert_eq!(r.faults.len(), 1);
    assert_eq!(r.faults[0].restored_to, 0);
    assert_eq!(r.faults[0].replayed, r.faults[0].tick);
    assert_eq!(r.motor, clean.motor);
    assert_eq!(r.trajectory, clean.trajectory);
}

#[test]
fn a_board_that_keeps_dying_ends_the_run_with_a_clear_error() {
    let s = spec(ControllerKind::CrillMlp, 3);
    let mut t = Flaky {
        inner: InProc::new(),
        exchanges: 0,
        fail_at: (10..10_000).collect(),
    };
    let mut o = opts(300);
    o.max_restarts = 2;
    let e = link::run(&mut t, &s, &o).unwrap_err();
    assert!(
        matches!(e, DriverError::TooManyRestarts { restarts: 2, .. }),
        "{e:?}"
    );
    assert!(e.to_string().contains("restarts"), "{e}");
}

#[test]
fn a_transport_without_restart_reports_the_lost_board() {
    struct Dies(InProc, u32);
    impl Transport for Dies {
        fn exchange(&mut self, m: &Message) -> Result<Message, LinkError> {
            self.1 += 1;
            if self.1 > 20 {
                return Err(LinkError::Timeout {
                    waited: std::time::Duration::from_millis(250),
                });
            }
            self.0.exchange(m)
        }
        fn name(&self) -> &str {
            "dies"
        }
    }
    let e = link::run(
        &mut Dies(InProc::new(), 0),
        &spec(ControllerKind::CrillMlp, 1),
        &opts(100),
    )
    .unwrap_err();
    let msg = e.to_string();
    assert!(msg.contains("does not support restart"), "{msg}");
}

#[test]
fn dwell_goal_on_the_track_counts_consecutive_ticks_near_the_light() {
    let s = RunSpec {
        world: World::builtin("meeden-track").expect("world"),
        controller: ControllerKind::Meeden,
        config: ControllerConfig::default(),
        controller_seed: 5,
        sim_seed: 5,
        run_id: 5,
    };
    let o = RunOptions {
        tick_limit: 3000,
        stop_on_success: false,
        record_trajectory: true,
        record_ticks: true,
        goal: Goal::Dwell {
            light: 0,
            ticks: 10,
        },
        ..RunOptions::default()
    };
    let r = link::run(&mut InProc::new(), &s, &o).expect("run");
    assert_eq!(r.signals.len(), 3000, "runs on past success");
    if let Some(t) = r.success_tick {
        // the 10 poses before the success tick are all within touching distance
        let w = &s.world;
        let l = w.lights[0].pos;
        let traj = r.trajectory.as_ref().expect("trajectory");
        for p in &traj[(t as usize - 9)..=(t as usize)] {
            let d = ((p.x - l.x).powi(2) + (p.y - l.y).powi(2)).sqrt();
            assert!(d <= w.touch_distance(), "tick {}: {d}", p.tick);
        }
    }
}
