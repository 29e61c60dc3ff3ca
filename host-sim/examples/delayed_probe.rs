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
use host_sim::delayed::closed_loop::TestOutcome;
use host_sim::delayed::study1;
use host_sim::delayed::task::{DelayedTask, Study};
use host_sim::delayed::teacher::{Cue, TeacherConfig, teach};
use host_sim::delayed::train::{Phase, Phase2Start, TrainConfig, Trained, Training, train};
use host_sim::delayed::train::{Sequences, samples};

/// The `key=value` arguments.
struct Args(std::collections::HashMap<String, String>);

impl Args {
    fn from_env() -> Args {
        let mut kv = std::collections::HashMap::new();
        for a in std::env::args().skip(1) {
            let (k, v) = a.split_once('=').expect("arguments are key=value");
            kv.insert(k.to_string(), v.to_string());
        }
        Args(kv)
    }

    /// The value of `k`, else `d`.
    fn get(&self, k: &str, d: &str) -> String {
        self.0.get(k).cloned().unwrap_or(d.to_string())
    }

    /// The value of `k` parsed, else `d` parsed.
    fn num<T: std::str::FromStr>(&self, k: &str, d: &str) -> T
    where
        T::Err: std::fmt::Debug,
    {
        self.get(k, d).parse().expect("a number")
    }

    /// Whether `k=1`.
    fn on(&self, k: &str) -> bool {
        self.get(k, "0") == "1"
    }

    /// The training settings (this probe's defaults, see the module docs).
    fn train_config(&self) -> TrainConfig {
        TrainConfig {
            training: if self.get("training", "elman") == "bptt" {
                Training::Bptt
            } else {
                Training::Elman
            },
            decision_weight: self.num("dw", "5"),
            phase1: Phase {
                lr: self.num("lr1", "0.3"),
                momentum: self.num("m1", "0.9"),
                epochs: self.num("e1", "500"),
            },
            phase2: Phase {
                lr: self.num("lr2", "0.07"),
                momentum: self.num("m2", "0.9"),
                epochs: self.num("e2", "2500"),
            },
            phase2_start: match self.get("start", "sequential").as_str() {
                "fresh" => Phase2Start::Fresh,
                "phase1" => Phase2Start::FromPhase1,
                _ => Phase2Start::Sequential,
            },
            init_weight: self.num("w", "0.1"),
            ..TrainConfig::default()
        }
    }
}

/// Nets and tests so far.
#[derive(Default)]
struct Tally {
    committed: usize,
    direction: usize,
    total: usize,
    closed_correct: usize,
    closed_total: usize,
}

/// One probe: a delay, a seed, the net trained from it.
struct Probe<'a> {
    args: &'a Args,
    tasks: &'a [DelayedTask; 2],
    sets: &'a [Sequences<STUDY1_INPUTS>; 2],
    cfg: &'a TrainConfig,
    gamma: f32,
    delay: u32,
    seed: u64,
    /// The seed of the initial weights.
    rs: u64,
    trained: Trained<EsrnStudy1>,
}

fn main() {
    let args = Args::from_env();
    let delays: Vec<u32> = args
        .get("delays", "3")
        .split(',')
        .map(|s| s.parse().expect("a delay"))
        .collect();
    let gamma: f32 = args.num("gamma", "0.9");
    let seeds: u64 = args.num("seeds", "6");
    let first: u64 = args.num("first", "1");
    let cfg = args.train_config();
    let tasks = DelayedTask::pair(Study::One);
    let mut tally = Tally::default();
    let t0 = std::time::Instant::now();
    for &delay in &delays {
        let sets = training_sets(&args, &tasks, delay);
        for seed in first..first + seeds {
            let rs = initial_seed(&args, gamma, delay, seed);
            let nc = NetConfig {
                init_weight: cfg.init_weight,
                bias: false,
                gamma,
            };
            let init = EsrnStudy1::create(&mut Rng::new(rs), &nc);
            let trained = train(&init, &sets[0], &sets[1], &cfg).expect("trains");
            let p = Probe {
                args: &args,
                tasks: &tasks,
                sets: &sets,
                cfg: &cfg,
                gamma,
                delay,
                seed,
                rs,
                trained,
            };
            p.examine(&mut tally);
        }
    }
    println!(
        "{:?}: committed {}/{}, direction {}/{}, closed-loop correct {}/{} ({:.1}s)",
        std::env::args().skip(1).collect::<Vec<_>>(),
        tally.committed,
        tally.total,
        tally.direction,
        tally.total,
        tally.closed_correct,
        tally.closed_total,
        t0.elapsed().as_secs_f32()
    );
}

/// Study 1's training sets at `delay`, with `approach=… cut=…`: also the first `cut`
/// frames (before the notch comes into view) of demonstrations from those lateral
/// starts (`recentre=1`: which first steer back to the aisle centre).
fn training_sets(
    args: &Args,
    tasks: &[DelayedTask; 2],
    delay: u32,
) -> [Sequences<STUDY1_INPUTS>; 2] {
    let mut sets = study1::training_sets(tasks, delay, &[0.0], 0.1, 0.9).expect("sets");
    let cut: usize = args.num("cut", "36");
    let recentre = args.on("recentre");
    for l in numbers(&args.get("approach", "")) {
        for (w, task) in tasks.iter().enumerate() {
            let cfg = TeacherConfig {
                lateral: l,
                recentre,
                ..TeacherConfig::with(Cue::Delay, delay)
            };
            let ds = teach(task, &[cfg]).expect("demonstrates");
            let mut seq = samples::<STUDY1_INPUTS>(&ds, 0.1, 0.9)
                .expect("samples")
                .remove(0);
            seq.truncate(cut);
            sets[w].push(seq);
        }
    }
    sets
}

/// The initial weights' seed: `seed`, or with `cli=1` the one `host-sim experiment
/// delayed-1 --seed 1` gives seed index `seed - 1` of this point.
fn initial_seed(args: &Args, gamma: f32, delay: u32, seed: u64) -> u64 {
    if !args.on("cli") {
        return seed;
    }
    use host_sim::delayed::experiment::{NetName, NetSpec, job_seed};
    let spec = NetSpec {
        net: NetName::Esrn,
        gain: Some(gamma),
    };
    job_seed(1, "delayed-1", &spec, delay, (seed - 1) as u32)
}

impl Probe<'_> {
    /// Everything the arguments ask for about this net, counted into `tally`.
    fn examine(&self, tally: &mut Tally) {
        let ys = self.decision_outputs();
        if self.args.on("job") {
            self.run_job();
        }
        for l in numbers(&self.args.get("lats", "")) {
            for task in self.tasks.iter() {
                let o = self.closed_test(task, l);
                if self.args.on("v2") {
                    println!(
                        "  d{} s{} {} lat {l}: verdict {:?} first {:?} seen {:?} lost {:?} bumps {} ticks {}",
                        self.delay,
                        self.seed,
                        task.name(),
                        o.verdict,
                        o.first_turn,
                        o.seen_at,
                        o.lost_at,
                        o.bumps,
                        o.ticks
                    );
                }
                tally.closed_total += 1;
                tally.closed_correct += usize::from(o.correct());
            }
        }
        if self.args.on("closed") {
            self.print_closed_loop();
        }
        // A: right = output 1; B: left = output 0.
        let dir = ys[0][1] > ys[0][0] && ys[1][0] > ys[1][1];
        let com = ys[0][1] > 0.5 && ys[0][0] < 0.5 && ys[1][0] > 0.5 && ys[1][1] < 0.5;
        tally.total += 1;
        tally.direction += usize::from(dir);
        tally.committed += usize::from(com);
        if self.args.on("v") {
            self.print_trace(ys);
        }
    }

    /// The phase-2 net's outputs at the decision frame of each world, teacher-forced.
    fn decision_outputs(&self) -> [[f32; 2]; 2] {
        let mut ys = [[0.0f32; 2]; 2];
        for (w, y) in ys.iter_mut().enumerate() {
            let mut n = self.trained.phase2.clone();
            n.reset_state();
            for s in self.sets[w][0].iter() {
                let out = n.forward(&s.x);
                if s.decision {
                    *y = out;
                    break;
                }
            }
        }
        ys
    }

    /// `job=1`: the study's own job on these sets and seed.
    fn run_job(&self) {
        use host_sim::delayed::closed_loop::TestSpec;
        use host_sim::delayed::experiment::{BoardPath, JobInput, NetName, NetSpec};
        let spec = NetSpec {
            net: NetName::Esrn,
            gain: Some(self.gamma),
        };
        let ts = [TestSpec {
            decision: Some(self.delay),
            ..TestSpec::default()
        }];
        let input = JobInput {
            tasks: self.tasks,
            sets: [&self.sets[0], &self.sets[1]],
            config: spec.config(self.cfg.init_weight),
            seed: self.rs,
            train: self.cfg,
            tests: &ts,
            phase1_test: ts[0],
            path: &BoardPath::Direct,
        };
        let out = study1::dispatch(NetName::Esrn, &input).expect("the job runs");
        println!(
            "  job: wrong {} choice {:?} {:?} verdict {:?} {:?}",
            out.phase2_report.end.wrong_frames,
            out.tests[0][0].choice,
            out.tests[0][1].choice,
            out.tests[0][0].verdict,
            out.tests[0][1].verdict
        );
    }

    /// One closed-loop test of the phase-2 net in `task` from `lateral`.
    fn closed_test(&self, task: &DelayedTask, lateral: f64) -> TestOutcome {
        use firmware::controllers::delayed::DelayedEsrn;
        use host_sim::delayed::closed_loop::{DirectBoard, TestSpec, run_test};
        let cc = protocol::ControllerConfig {
            learning: false,
            gamma: self.gamma,
            ..protocol::ControllerConfig::default()
        };
        let c = DelayedEsrn::with_study1(&cc, self.trained.phase2.clone()).expect("controller");
        let spec = TestSpec {
            decision: Some(self.delay),
            lateral,
            ..TestSpec::default()
        };
        run_test(task, &mut DirectBoard(c), &spec).expect("the test runs")
    }

    /// `closed=1`: a closed-loop test in both worlds from `lat=X`.
    fn print_closed_loop(&self) {
        let lateral: f64 = self.args.num("lat", "0");
        let mut line = format!("  closed loop delay {} seed {}:", self.delay, self.seed);
        for (w, task) in self.tasks.iter().enumerate() {
            let o = self.closed_test(task, lateral);
            line += &format!(
                " w{w} lost {:?} choice {:?} verdict {:?} first {:?};",
                o.lost_at, o.choice, o.verdict, o.first_turn
            );
        }
        println!("{line}");
    }

    /// `v=1`: |Δh|, |Δc| between the worlds over time, hidden states and inputs at
    /// ticks 50 and 70, and the decision outputs `ys`.
    fn print_trace(&self, ys: [[f32; 2]; 2]) {
        let t = &self.trained;
        let mut na = t.phase2.clone();
        let mut nb = t.phase2.clone();
        na.reset_state();
        nb.reset_state();
        let k = self.sets[0][0]
            .iter()
            .position(|s| s.decision)
            .expect("a decision frame");
        let mut line = String::new();
        for (i, (sa, sb)) in self.sets[0][0]
            .iter()
            .zip(self.sets[1][0].iter())
            .enumerate()
        {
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
            "delay {} seed {}: A {:.2?} B {:.2?} err {:.4} wrong {}/{} phase 1 {:?}",
            self.delay,
            self.seed,
            ys[0],
            ys[1],
            t.phase2_report.end.mean_error,
            t.phase2_report.end.wrong_frames,
            t.phase2_report.end.frames,
            t.phase1_report.map(|r| (r.epochs, r.end.wrong_frames)),
        );
    }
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
