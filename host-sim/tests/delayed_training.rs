//! Supervised training on the firmware's own nets: it learns, it is deterministic, and
//! the trained weights drive the controller the same way in-process and over the link.

use firmware::controllers::delayed::{
    DelayedEsrn, DelayedEsrn16, DelayedHybrid, DelayedNarx, DelayedNet, DelayedSdm, EsrnStudy1,
    NetConfig,
};
use firmware::controllers::{AnyController, Controller};
use firmware::nets::Net;
use firmware::rng::Rng;
use host_sim::delayed::closed_loop::{DirectBoard, LinkBoard, TestSpec, run_test};
use host_sim::delayed::experiment::NetName;
use host_sim::delayed::experiment::NetSpec;
use host_sim::delayed::task::{DelayedTask, Study};
use host_sim::delayed::train::{Phase, TrainConfig, evaluate, run_phase, samples, train};
use host_sim::delayed::{study1, study2};
use host_sim::link::TransportKind;
use protocol::ControllerConfig;

fn small() -> TrainConfig {
    TrainConfig {
        phase1: Phase {
            epochs: 150,
            ..TrainConfig::default().phase1
        },
        phase2: Phase {
            epochs: 100,
            ..TrainConfig::default().phase2
        },
        ..TrainConfig::default()
    }
}

fn words<N: Net<8, 2>>(n: &N) -> Vec<u32> {
    let mut w = Vec::new();
    n.for_each_word_ref(&mut |x| w.push(x));
    w
}

#[test]
fn phase_one_learns_the_single_world_sub_task() {
    // The thesis: first-phase training "proved to be a relatively trivial problem".
    let tasks = DelayedTask::pair(Study::One);
    let sets = study1::training_sets(&tasks, 2, &[0.0], 0.1, 0.9).unwrap();
    let nc = NetConfig {
        init_weight: 0.1,
        bias: false,
        gamma: 0.5,
    };
    let mut net = EsrnStudy1::create(&mut Rng::new(3), &nc);
    let set: Vec<&[_]> = sets[0].iter().map(Vec::as_slice).collect();
    let before = evaluate(&mut net.clone(), &set);
    let rep = run_phase(&mut net, &set, &small().phase1, &small());
    assert!(
        rep.end.mean_error < 0.5 * before.mean_error,
        "error {} -> {}",
        before.mean_error,
        rep.end.mean_error
    );
    assert_eq!(rep.skipped, 0);
    // teacher-forced, every frame but the timed first turn is reproduced
    assert!(rep.end.wrong_frames <= 2, "{:?}", rep.end);
}

#[test]
fn training_is_deterministic_bit_for_bit() {
    let tasks = DelayedTask::pair(Study::One);
    let sets = study1::training_sets(&tasks, 3, &[0.0], 0.1, 0.9).unwrap();
    let nc = NetConfig {
        init_weight: 0.1,
        bias: false,
        gamma: 0.3,
    };
    let init = EsrnStudy1::create(&mut Rng::new(11), &nc);
    let a = train(&init, &sets[0], &sets[1], &small()).unwrap();
    let b = train(&init, &sets[0], &sets[1], &small()).unwrap();
    assert_eq!(words(&a.phase2), words(&b.phase2));
    assert_eq!(words(&a.phase1[0]), words(&b.phase1[0]));
    assert_ne!(
        words(&a.phase2),
        words(&init),
        "phase 2 changed the weights"
    );
}

#[test]
fn samples_use_the_firmware_input_order_and_refuse_the_wrong_net() {
    let tasks = DelayedTask::pair(Study::Two);
    let ds = host_sim::delayed::teacher::teach(
        &tasks[0],
        &[host_sim::delayed::teacher::TeacherConfig::with(
            host_sim::delayed::teacher::Cue::GoSignal,
            5,
        )],
    )
    .unwrap();
    let s = samples::<12>(&ds, 0.1, 0.9).unwrap();
    let f = &ds.sequences[0].frames[0].readings;
    // [light 0, light 1, range 0..10]
    assert_eq!(s[0][0].x[0], f.light[0]);
    assert_eq!(s[0][0].x[2], f.range[0]);
    assert_eq!(s[0][0].x[11], f.range[9]);
    assert!(samples::<8>(&ds, 0.1, 0.9).is_err());
}

fn outcome_bits(
    o: &host_sim::delayed::closed_loop::TestOutcome,
) -> (Option<u64>, Option<u64>, u64) {
    (o.verdict_tick, o.first_turn, o.ticks)
}

#[test]
fn trained_weights_drive_the_same_in_process_and_over_the_link() {
    let tasks = DelayedTask::pair(Study::One);
    let sets = study1::training_sets(&tasks, 1, &[0.0], 0.1, 0.9).unwrap();
    let spec = NetSpec {
        net: NetName::Esrn,
        gain: Some(0.5),
    };
    let cfg = spec.config(0.1);
    let nc = NetConfig::from_config(&cfg).unwrap();
    let init = EsrnStudy1::create(&mut Rng::new(5), &nc);
    let t = train(&init, &sets[0], &sets[1], &small()).unwrap();
    for (w, task) in tasks.iter().enumerate() {
        let net = t.phase1[w].clone();
        let test = TestSpec {
            decision: Some(1),
            trace: true,
            ..TestSpec::default()
        };
        let ctl = DelayedEsrn::with_study1(&cfg, net.clone()).unwrap();
        let direct = run_test(task, &mut DirectBoard(ctl.clone()), &test).unwrap();
        let mut link =
            LinkBoard::open(TransportKind::InProc, spec.net.kind(), cfg, &ctl, 7).unwrap();
        let linked = run_test(task, &mut link, &test).unwrap();
        assert_eq!(outcome_bits(&direct), outcome_bits(&linked));
        assert_eq!(direct.verdict, linked.verdict);
        assert_eq!(direct.choice, linked.choice);
        assert_eq!(direct.trace, linked.trace);
        // and through the AnyController enum the firmware's control loop holds
        let mut any = AnyController::new(spec.net.kind(), &cfg, 99).unwrap();
        let mut buf = vec![0u32; ctl.state_words() as usize];
        ctl.read_words(0, &mut buf);
        any.write_words(0, &buf).unwrap();
        let via_any = run_test(task, &mut DirectBoard(any), &test).unwrap();
        assert_eq!(via_any.trace, direct.trace);
    }
}

#[test]
fn a_link_board_reloaded_for_each_test_runs_it_as_a_fresh_board_would() {
    // The studies keep one link (one firmware process over shm) per job and send a new
    // Hello and the trained state before each test: nothing of the previous test may
    // leak into the next.
    let tasks = DelayedTask::pair(Study::One);
    let sets = study1::training_sets(&tasks, 2, &[0.0], 0.1, 0.9).unwrap();
    let spec = NetSpec {
        net: NetName::Esrn,
        gain: Some(0.7),
    };
    let cfg = spec.config(0.1);
    let nc = NetConfig::from_config(&cfg).unwrap();
    let init = EsrnStudy1::create(&mut Rng::new(9), &nc);
    let t = train(&init, &sets[0], &sets[1], &small()).unwrap();
    let nets = [t.phase1[0].clone(), t.phase1[1].clone(), t.phase2.clone()];
    let kind = spec.net.kind();
    let first = DelayedEsrn::with_study1(&cfg, nets[0].clone()).unwrap();
    let mut link = LinkBoard::open(TransportKind::InProc, kind, cfg, &first, 1).unwrap();
    let mut fresh_runs = 0;
    // Each net in each world, twice over, from two starts, on the one link.
    for round in 0..2u64 {
        for (k, net) in nets.iter().enumerate() {
            for (w, task) in tasks.iter().enumerate() {
                let test = TestSpec {
                    decision: Some(2),
                    lateral: if round == 0 { 0.0 } else { -4.0 },
                    trace: true,
                    ..TestSpec::default()
                };
                let ctl = DelayedEsrn::with_study1(&cfg, net.clone()).unwrap();
                if fresh_runs > 0 {
                    link.load(kind, cfg, &ctl, round * 16 + (k * 2 + w) as u64)
                        .unwrap();
                }
                fresh_runs += 1;
                let linked = run_test(task, &mut link, &test).unwrap();
                let direct = run_test(task, &mut DirectBoard(ctl), &test).unwrap();
                let at = format!("round {round} net {k} world {w}");
                assert_eq!(outcome_bits(&direct), outcome_bits(&linked), "{at}");
                assert_eq!(direct.verdict, linked.verdict, "{at}");
                assert_eq!(direct.trace, linked.trace, "{at}");
            }
        }
    }
    assert_eq!(fresh_runs, 12);
}

#[test]
fn every_net_kind_trains_and_runs_from_the_firmware_types() {
    // Study 2 layout for all four; a couple of epochs each, then one closed-loop test.
    let tasks = DelayedTask::pair(Study::Two);
    let sets = study2::training_sets(&tasks, 5, &[0.0], 0.1, 0.9).unwrap();
    let cfg = ControllerConfig {
        learning: false,
        ..ControllerConfig::default()
    };
    let nc = NetConfig::from_config(&cfg).unwrap();
    let tc = TrainConfig {
        phase1: Phase {
            epochs: 3,
            ..TrainConfig::default().phase1
        },
        phase2: Phase {
            epochs: 3,
            ..TrainConfig::default().phase2
        },
        ..TrainConfig::default()
    };
    let spec = TestSpec {
        go_delay: Some(5),
        tick_limit: 150,
        ..TestSpec::default()
    };
    macro_rules! check {
        ($ctl:ty, $name:literal) => {{
            type N = <$ctl as HasNet>::N;
            let init = N::create(&mut Rng::new(1), &nc);
            let t = train(&init, &sets[0], &sets[1], &tc).unwrap();
            assert_eq!(t.phase2_report.skipped, 0, $name);
            let ctl = <$ctl>::with_study2(&cfg, t.phase2).unwrap();
            assert_eq!(ctl.state_bytes(), <$ctl>::STATE_BYTES);
            let budget = AnyController::footprint(ctl.kind()).and_then(|f| f.budget_bytes);
            assert!(budget.is_some_and(|b| <$ctl>::STATE_BYTES <= b), $name);
            let o = run_test(&tasks[0], &mut DirectBoard(ctl), &spec).unwrap();
            assert!(o.ticks > 0 && o.ticks <= 150, $name);
        }};
    }
    trait HasNet {
        type N: DelayedNet<12>;
    }
    impl HasNet for DelayedEsrn {
        type N = firmware::controllers::delayed::EsrnStudy2;
    }
    impl HasNet for DelayedSdm {
        type N = firmware::nets::Sdm<12, 2>;
    }
    impl HasNet for DelayedNarx {
        type N = firmware::nets::Narx<12, 3, 4, 2>;
    }
    impl HasNet for DelayedHybrid {
        type N = firmware::nets::Hybrid<12, 4, 2>;
    }
    impl HasNet for DelayedEsrn16 {
        type N = firmware::nets::Esrn<12, 16, 2, 12>;
    }
    check!(DelayedEsrn, "esrn");
    check!(DelayedEsrn16, "esrn-16");
    check!(DelayedSdm, "sdm");
    check!(DelayedNarx, "narx");
    check!(DelayedHybrid, "hybrid");
}
