//! Diagnostic probe for study 1 (docs/DELAYED.md, "Diagnosis"): trains enhanced SRNs
//! on the study-1 sets exactly as `host-sim experiment delayed-1` does (the same
//! `train` and firmware nets; initial weights from `Rng::new(seed)`, seeds 1..=N) and
//! reports, teacher-forced, the outputs at the decision frame of each world.
//!
//! ```text
//! cargo run --release -p host-sim --example delayed_probe -- [key=value …]
//!   delays=1,2,3  gamma=0.9  seeds=6  first=1 (first seed)  training=elman|bptt  dw=5 (decision weight)
//!   lr1=0.3 m1=0.9 e1=500  lr2=0.07 m2=0.9 e2=2500  start=sequential|fresh|phase1
//!   w=0.1 (initial weights)  closed=1 (also test closed-loop, from lat=X)  job=1
//!   cli=1 (the initial weights of `experiment delayed-1 --seed 1`)
//!   lats=-8,0,8 (closed-loop correct U-turns from these starts, both worlds)
//!   approach=-8,8 cut=36 (also train on the first 36 frames of demonstrations from
//!   these starts: the aisle before the notch; cut=1000 for whole demonstrations)
//!   recentre=1 (those demonstrations first steer back to the aisle centre)
//!   v2=1 (each closed-loop test's verdict, first turn, sighting, bumps)  v=1 (per net: |Δh|, |Δc| between the worlds over time,
//!   hidden states and inputs at ticks 50 and 70, decision outputs)
//! ```
//!
//! "direction": the larger turn output is the right one in both worlds; "committed":
//! in both worlds the right turn output is above 0.5 and the other below (the
//! controller would start the correct U-turn on that tick). Note the defaults here
//! differ from the study's in `dw` and `m2` (the settings the diagnosis explores).
use firmware::controllers::delayed::STUDY1_INPUTS;
use firmware::controllers::delayed::{DelayedNet, EsrnStudy1, NetConfig};
use firmware::nets::Net;
use firmware::rng::Rng;
use host_sim::delayed::study1;
use host_sim::delayed::task::{DelayedTask, Study};
use host_sim::delayed::teacher::{Cue, TeacherConfig, teach};
use host_sim::delayed::train::samples;
use host_sim::delayed::train::{Phase, Phase2Start, TrainConfig, Training, train};

fn main() {
    let mut kv = std::collections::HashMap::new();
    for a in std::env::args().skip(1) {
        let (k, v) = a.split_once('=').unwrap();
        kv.insert(k.to_string(), v.to_string());
    }
    let g = |k: &str, d: &str| kv.get(k).cloned().unwrap_or(d.to_string());
    let delays: Vec<u32> = g("delays", "3")
        .split(',')
        .map(|s| s.parse().unwrap())
        .collect();
    let gamma: f32 = g("gamma", "0.9").parse().unwrap();
    let seeds: u64 = g("seeds", "6").parse().unwrap();
    let first: u64 = g("first", "1").parse().unwrap();
    let d = TrainConfig::default();
    let cfg = TrainConfig {
        training: if g("training", "elman") == "bptt" {
            Training::Bptt
        } else {
            Training::Elman
        },
        decision_weight: g("dw", "5").parse().unwrap(),
        phase1: Phase {
            lr: g("lr1", "0.3").parse().unwrap(),
            momentum: g("m1", "0.9").parse().unwrap(),
            epochs: g("e1", "500").parse().unwrap(),
        },
        phase2: Phase {
            lr: g("lr2", "0.07").parse().unwrap(),
            momentum: g("m2", "0.9").parse().unwrap(),
            epochs: g("e2", "2500").parse().unwrap(),
        },
        phase2_start: match g("start", "sequential").as_str() {
            "fresh" => Phase2Start::Fresh,
            "phase1" => Phase2Start::FromPhase1,
            _ => Phase2Start::Sequential,
        },
        init_weight: g("w", "0.1").parse().unwrap(),
        ..d
    };
    let verbose = g("v", "0") == "1";
    let tasks = DelayedTask::pair(Study::One);
    let (mut committed, mut direction, mut total) = (0, 0, 0);
    let (mut closed_correct, mut closed_total) = (0usize, 0usize);
    let t0 = std::time::Instant::now();
    for &delay in &delays {
        let mut sets = study1::training_sets(&tasks, delay, &[0.0], 0.1, 0.9).unwrap();
        // approach=-8,8 cut=36: also train on the first `cut` frames (before the notch
        // comes into view) of demonstrations from those lateral starts.
        let approach: Vec<f64> = numbers(&g("approach", ""));
        let cut: usize = g("cut", "36").parse().unwrap();
        // recentre=1: those demonstrations first steer back to the aisle centre.
        let recentre = g("recentre", "0") == "1";
        for l in &approach {
            for (w, task) in tasks.iter().enumerate() {
                let cfg = TeacherConfig {
                    lateral: *l,
                    recentre,
                    ..TeacherConfig::with(Cue::Delay, delay)
                };
                let ds = teach(task, &[cfg]).unwrap();
                let mut seq = samples::<STUDY1_INPUTS>(&ds, 0.1, 0.9).unwrap().remove(0);
                seq.truncate(cut);
                sets[w].push(seq);
            }
        }
        let lats: Vec<f64> = numbers(&g("lats", ""));
        for seed in first..first + seeds {
            let nc = NetConfig {
                init_weight: cfg.init_weight,
                bias: false,
                gamma,
            };
            // cli=1: the initial weights `host-sim experiment delayed-1 --seed 1` gives
            // seed index `seed - 1` of this point.
            let rs = if g("cli", "0") == "1" {
                use host_sim::delayed::experiment::{NetName, NetSpec, job_seed};
                let spec = NetSpec {
                    net: NetName::Esrn,
                    gain: Some(gamma),
                };
                job_seed(1, "delayed-1", &spec, delay, (seed - 1) as u32)
            } else {
                seed
            };
            let init = EsrnStudy1::create(&mut Rng::new(rs), &nc);
            let t = train(&init, &sets[0], &sets[1], &cfg).unwrap();
            let mut ys = [[0.0f32; 2]; 2];
            for w in 0..2 {
                let mut n = t.phase2.clone();
                n.reset_state();
                for s in sets[w][0].iter() {
                    let y = n.forward(&s.x);
                    if s.decision {
                        ys[w] = y;
                        break;
                    }
                }
            }
            if g("job", "0") == "1" {
                use host_sim::delayed::closed_loop::TestSpec;
                use host_sim::delayed::experiment::{BoardPath, JobInput, NetName, NetSpec};
                let spec = NetSpec {
                    net: NetName::Esrn,
                    gain: Some(gamma),
                };
                let ts = [TestSpec {
                    decision: Some(delay),
                    ..TestSpec::default()
                }];
                let input = JobInput {
                    tasks: &tasks,
                    sets: [&sets[0], &sets[1]],
                    config: spec.config(cfg.init_weight),
                    seed: rs,
                    train: &cfg,
                    tests: &ts,
                    phase1_test: ts[0],
                    path: &BoardPath::Direct,
                };
                let out = study1::dispatch(NetName::Esrn, &input).unwrap();
                println!(
                    "  job: wrong {} choice {:?} {:?} verdict {:?} {:?}",
                    out.phase2_report.end.wrong_frames,
                    out.tests[0][0].choice,
                    out.tests[0][1].choice,
                    out.tests[0][0].verdict,
                    out.tests[0][1].verdict
                );
            }
            // One closed-loop test of the phase-2 net in `task` from `lateral`.
            let closed_test = |task: &DelayedTask, lateral: f64| {
                use firmware::controllers::delayed::DelayedEsrn;
                use host_sim::delayed::closed_loop::{DirectBoard, TestSpec, run_test};
                let cc = protocol::ControllerConfig {
                    learning: false,
                    gamma,
                    ..protocol::ControllerConfig::default()
                };
                let c = DelayedEsrn::with_study1(&cc, t.phase2.clone()).unwrap();
                let spec = TestSpec {
                    decision: Some(delay),
                    lateral,
                    ..TestSpec::default()
                };
                run_test(task, &mut DirectBoard(c), &spec).unwrap()
            };
            for l in &lats {
                for task in tasks.iter() {
                    let o = closed_test(task, *l);
                    if g("v2", "0") == "1" {
                        println!(
                            "  d{delay} s{seed} {} lat {l}: verdict {:?} first {:?} seen {:?} lost {:?} bumps {} ticks {}",
                            task.name(),
                            o.verdict,
                            o.first_turn,
                            o.seen_at,
                            o.lost_at,
                            o.bumps,
                            o.ticks
                        );
                    }
                    closed_total += 1;
                    closed_correct += usize::from(o.correct());
                }
            }
            if g("closed", "0") == "1" {
                let lateral: f64 = g("lat", "0").parse().unwrap();
                let mut line = format!("  closed loop delay {delay} seed {seed}:");
                for (w, task) in tasks.iter().enumerate() {
                    let o = closed_test(task, lateral);
                    line += &format!(
                        " w{w} lost {:?} choice {:?} verdict {:?} first {:?};",
                        o.lost_at, o.choice, o.verdict, o.first_turn
                    );
                }
                println!("{line}");
            }
            // A: right = output 1; B: left = output 0.
            let dir = ys[0][1] > ys[0][0] && ys[1][0] > ys[1][1];
            let com = ys[0][1] > 0.5 && ys[0][0] < 0.5 && ys[1][0] > 0.5 && ys[1][1] < 0.5;
            total += 1;
            direction += usize::from(dir);
            committed += usize::from(com);
            if verbose {
                let mut na = t.phase2.clone();
                let mut nb = t.phase2.clone();
                na.reset_state();
                nb.reset_state();
                let k = sets[0][0].iter().position(|s| s.decision).unwrap();
                let mut line = String::new();
                for (i, (sa, sb)) in sets[0][0].iter().zip(sets[1][0].iter()).enumerate() {
                    na.forward(&sa.x);
                    nb.forward(&sb.x);
                    let dh = max_abs_diff(na.hidden(), nb.hidden());
                    let dc = max_abs_diff(na.context(), nb.context());
                    if i % 10 == 0 || i + 5 >= k && i <= k {
                        line += &format!(" {i}:h{dh:.2}/c{dc:.2}");
                    }
                    if i == 70 || i == 50 {
                        line += &format!(
                            " [hA {:.2?} hB {:.2?} xA {:.2?} xB {:.2?}]",
                            na.hidden(),
                            nb.hidden(),
                            sa.x,
                            sb.x
                        );
                    }
                    if i == k {
                        break;
                    }
                }
                println!("{line}");
                println!(
                    "delay {delay} seed {seed}: A {:.2?} B {:.2?} err {:.4} wrong {}/{} phase 1 {:?}",
                    ys[0],
                    ys[1],
                    t.phase2_report.end.mean_error,
                    t.phase2_report.end.wrong_frames,
                    t.phase2_report.end.frames,
                    t.phase1_report.map(|r| (r.epochs, r.end.wrong_frames)),
                );
            }
        }
    }
    println!(
        "{:?}: committed {committed}/{total}, direction {direction}/{total}, closed-loop correct {closed_correct}/{closed_total} ({:.1}s)",
        std::env::args().skip(1).collect::<Vec<_>>(),
        t0.elapsed().as_secs_f32()
    );
}

/// A comma-separated list of numbers (empty: none).
fn numbers(s: &str) -> Vec<f64> {
    s.split(',')
        .filter(|x| !x.is_empty())
        .map(|x| x.parse().expect("a list of numbers"))
        .collect()
}

/// The largest |a_k − b_k|.
fn max_abs_diff(a: &[f32], b: &[f32]) -> f32 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0f32, f32::max)
}
