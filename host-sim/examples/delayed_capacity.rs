//! Probe (docs/DELAYED.md, "Diagnosis" item 11): is the enhanced SRN's hidden size the
//! binding constraint of study 1 from lateral starts? Trains the firmware's `Esrn` with
//! `H` hidden units (the thesis': 4) on the study-1 sets with the `memory` recipe
//! (optionally BPTT, optionally demonstrations from other starts) and tests it
//! closed-loop from every start in both worlds, the net stepped directly (for `H` = 4
//! the same outcomes as the study's controller; checked on every test).
//!
//! ```text
//! cargo run --release -p host-sim --example delayed_capacity -- [key=value …]
//!   hidden=4|8|16  delays=1,2,3  gamma=0.9  seeds=3  training=elman|bptt  e2=8000
//!   lats=-8,-4,0,4,8 (test starts)  train=0 (demonstration starts)  recentre=0|1
//! ```
use firmware::controllers::Inputs;
use firmware::controllers::delayed::{
    DelayedEsrn, DelayedNet, EsrnStudy1, MOTOR, NetConfig, STUDY1_INPUTS, motor_bits,
};
use firmware::controllers::inputs::SensorShape;
use firmware::nets::{Esrn, Net};
use firmware::rng::Rng;
use host_sim::delayed::closed_loop::{
    Board, DirectBoard, Reply, TestError, TestOutcome, TestSpec, run_test,
};
use host_sim::delayed::task::{DelayedTask, Study};
use host_sim::delayed::teacher::{Cue, TeacherConfig, teach};
use host_sim::delayed::train::{Sequences, TrainConfig, Trainable, Training, samples, train};
use host_sim::world::Readings;

const I: usize = STUDY1_INPUTS;

/// A bare net as the board: the controller's input mapping and motor bits.
struct NetBoard<N>(N);

impl<N: Net<I, MOTOR>> Board for NetBoard<N> {
    fn step(&mut self, _tick: u32, r: &Readings) -> Result<Reply, TestError> {
        let shape = SensorShape {
            bump: 0,
            range: r.range.len() as u8,
            light: r.light.len() as u8,
            extra: r.extra.len() as u8,
        };
        let (inputs, _) = Inputs::new(shape, &r.bump, &r.range, &r.light, &r.extra)
            .map_err(|e| TestError::Board(e.to_string()))?;
        let y = self.0.forward(&inputs.net_inputs::<I>());
        Ok(Reply {
            motor: motor_bits(&y),
            outputs: Some(y),
        })
    }
}

struct Args {
    delays: Vec<u32>,
    gamma: f32,
    seeds: u64,
    lats: Vec<f64>,
    train_lats: Vec<f64>,
    recentre: bool,
    cfg: TrainConfig,
}

fn sets(tasks: &[DelayedTask; 2], delay: u32, a: &Args) -> [Sequences<I>; 2] {
    let mut out: [Sequences<I>; 2] = [Vec::new(), Vec::new()];
    for (w, task) in tasks.iter().enumerate() {
        let cfgs: Vec<TeacherConfig> = a
            .train_lats
            .iter()
            .map(|l| TeacherConfig {
                lateral: *l,
                recentre: a.recentre,
                ..TeacherConfig::with(Cue::Delay, delay)
            })
            .collect();
        let ds = teach(task, &cfgs).expect("demonstrations");
        out[w] = samples::<I>(&ds, 0.1, 0.9).expect("samples");
    }
    out
}

/// What `run` checks each test against, if anything.
type Check<'a, const H: usize> =
    Option<&'a dyn Fn(&Esrn<I, H, MOTOR, I>, &DelayedTask, &TestSpec, &TestOutcome)>;

/// Correct U-turns per test start and world over every delay and seed.
fn run<const H: usize>(a: &Args, check: Check<'_, H>) -> Vec<(f64, [u32; 2], u32)>
where
    Esrn<I, H, MOTOR, I>: DelayedNet<I> + Trainable<I>,
{
    let tasks = DelayedTask::pair(Study::One);
    let mut tally: Vec<(f64, [u32; 2], u32)> = a.lats.iter().map(|l| (*l, [0, 0], 0)).collect();
    for &delay in &a.delays {
        let s = sets(&tasks, delay, a);
        for seed in 1..=a.seeds {
            let nc = NetConfig {
                init_weight: a.cfg.init_weight,
                bias: false,
                gamma: a.gamma,
            };
            let init = <Esrn<I, H, MOTOR, I> as DelayedNet<I>>::create(&mut Rng::new(seed), &nc);
            let t = train(&init, &s[0], &s[1], &a.cfg).expect("training");
            for (l, row) in a.lats.iter().zip(tally.iter_mut()) {
                for (w, task) in tasks.iter().enumerate() {
                    let spec = TestSpec {
                        decision: Some(delay),
                        lateral: *l,
                        ..TestSpec::default()
                    };
                    let mut net = t.phase2.clone();
                    net.reset_state();
                    let o = run_test(task, &mut NetBoard(net), &spec).expect("test");
                    if let Some(f) = check {
                        f(&t.phase2, task, &spec, &o);
                    }
                    row.1[w] += u32::from(o.correct());
                    row.2 += 1;
                }
            }
        }
    }
    tally
}

/// The study's own controller around the same (4-hidden) net gives the same test.
fn same_as_the_controller(
    n: &EsrnStudy1,
    gamma: f32,
    task: &DelayedTask,
    spec: &TestSpec,
    o: &TestOutcome,
) {
    let cc = protocol::ControllerConfig {
        learning: false,
        gamma,
        ..protocol::ControllerConfig::default()
    };
    let c = DelayedEsrn::with_study1(&cc, n.clone()).expect("controller");
    let d = run_test(task, &mut DirectBoard(c), spec).expect("test");
    assert_eq!(
        (d.verdict, d.first_turn, d.ticks),
        (o.verdict, o.first_turn, o.ticks),
        "the probe's board differs from the study's controller"
    );
}

fn list<T: std::str::FromStr>(s: &str) -> Vec<T> {
    s.split(',')
        .filter(|x| !x.is_empty())
        .map(|x| x.parse().ok().expect("a list of numbers"))
        .collect()
}

fn main() {
    let mut kv = std::collections::HashMap::new();
    for a in std::env::args().skip(1) {
        let (k, v) = a.split_once('=').expect("key=value");
        kv.insert(k.to_string(), v.to_string());
    }
    let g = |k: &str, d: &str| kv.get(k).cloned().unwrap_or(d.to_string());
    let mut cfg = TrainConfig::memory();
    cfg.training = if g("training", "elman") == "bptt" {
        Training::Bptt
    } else {
        Training::Elman
    };
    cfg.phase2.epochs = g("e2", "8000").parse().expect("e2");
    let a = Args {
        delays: list(&g("delays", "1,2,3")),
        gamma: g("gamma", "0.9").parse().expect("gamma"),
        seeds: g("seeds", "3").parse().expect("seeds"),
        lats: list(&g("lats", "-8,-4,0,4,8")),
        train_lats: list(&g("train", "0")),
        recentre: g("recentre", "0") == "1",
        cfg,
    };
    let t0 = std::time::Instant::now();
    let hidden = g("hidden", "4");
    let tally = match hidden.as_str() {
        "4" => run::<4>(
            &a,
            Some(
                &|n: &EsrnStudy1, task: &DelayedTask, spec: &TestSpec, o: &TestOutcome| {
                    same_as_the_controller(n, a.gamma, task, spec, o)
                },
            ),
        ),
        "8" => run::<8>(&a, None),
        "16" => run::<16>(&a, None),
        h => panic!("hidden={h}: 4, 8 or 16"),
    };
    let (mut c, mut n) = (0, 0);
    let mut line = String::new();
    for (l, w, t) in &tally {
        line += &format!(" {l}: {}+{} of {t};", w[0], w[1]);
        c += w[0] + w[1];
        n += t;
    }
    println!(
        "hidden {hidden} {:?}: correct {c} of {n} —{line} ({:.0} s)",
        std::env::args().skip(1).collect::<Vec<_>>(),
        t0.elapsed().as_secs_f32()
    );
}
