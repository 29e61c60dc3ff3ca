//! Delayed-response learning (issue 6, docs/DELAYED.md "Diagnosis"): the training data
//! is aligned, BPTT training is deterministic, and BPTT carries the stimulus to the
//! decision frame where one-step (Elman) training does not.

use firmware::controllers::delayed::{DelayedNet, EsrnStudy1, NetConfig};
use firmware::nets::Net;
use firmware::rng::Rng;
use host_sim::delayed::experiment::{BoardPath, NetName, NetSpec, Point, Settings};
use host_sim::delayed::study1;
use host_sim::delayed::task::{DelayedTask, Study};
use host_sim::delayed::train::Recipe;
use host_sim::delayed::train::{Phase, Sequences, TrainConfig, Training, decision_frames, train};

fn sets(delay: u32) -> [Sequences<8>; 2] {
    let tasks = DelayedTask::pair(Study::One);
    study1::training_sets(&tasks, delay, &[0.0], 0.1, 0.9).expect("study-1 sets")
}

fn net(seed: u64, gamma: f32) -> EsrnStudy1 {
    let nc = NetConfig {
        init_weight: 0.1,
        bias: false,
        gamma,
    };
    EsrnStudy1::create(&mut Rng::new(seed), &nc)
}

/// Outputs at the decision frame of each world's (single) sequence, teacher-forced.
fn decision_outputs(n: &EsrnStudy1, sets: &[Sequences<8>; 2]) -> [[f32; 2]; 2] {
    core::array::from_fn(|w| {
        let mut c = n.clone();
        c.reset_state();
        let mut y = [0.0; 2];
        for s in &sets[w][0] {
            y = c.forward(&s.x);
            if s.decision {
                break;
            }
        }
        y
    })
}

#[test]
fn decision_frame_is_the_first_turn_and_only_memory_tells_the_worlds_apart() {
    let sets = sets(3);
    let (a, b) = (&sets[0][0], &sets[1][0]);
    assert_eq!(a.len(), b.len());
    let da: Vec<usize> = (0..a.len()).filter(|&k| a[k].decision).collect();
    let db: Vec<usize> = (0..b.len()).filter(|&k| b[k].decision).collect();
    assert_eq!(
        da, db,
        "one decision frame, at the same tick in both worlds"
    );
    assert_eq!(da.len(), 1);
    let k = da[0];
    // The teacher turns 3 ticks after the loss (tick 82): right in A, left in B.
    assert_eq!(k, 85);
    assert_eq!((a[k].motor, b[k].motor), (2, 1));
    assert_ne!(a[k].t, b[k].t, "the targets differ");
    assert_eq!(
        a[k].x, b[k].x,
        "the inputs at the decision frame are the same"
    );
    assert_eq!(
        a[k].x,
        a[k - 1].x,
        "... and the same as on the frame before"
    );
    // While the stimulus is visible the inputs differ between the worlds.
    let differ = (41..82).filter(|&t| a[t].x != b[t].x).count();
    assert!(
        differ >= 38,
        "inputs differ on only {differ} of 41 visible frames"
    );
    assert_eq!(
        decision_frames(&[0, 0, 2, 2, 0]),
        [false, false, true, false, false]
    );
    assert_eq!(decision_frames(&[0, 3, 0]), [false, false, false]);
}

#[test]
fn bptt_training_is_deterministic_bit_for_bit() {
    let sets = sets(2);
    let cfg = TrainConfig {
        phase1: Phase {
            epochs: 20,
            ..TrainConfig::default().phase1
        },
        phase2: Phase {
            epochs: 20,
            ..TrainConfig::default().phase2
        },
        ..TrainConfig::bptt()
    };
    assert_eq!(cfg.training, Training::Bptt);
    let words = |n: &EsrnStudy1| {
        let mut w = Vec::new();
        n.for_each_word_ref(&mut |x| w.push(x));
        w
    };
    let run = || train(&net(7, 0.5), &sets[0], &sets[1], &cfg).expect("trains");
    let (x, y) = (run(), run());
    assert_eq!(words(&x.phase2), words(&y.phase2));
    assert_eq!(words(&x.phase1[0]), words(&y.phase1[0]));
    assert_eq!(
        x.phase2_report.end.mean_error.to_bits(),
        y.phase2_report.end.mean_error.to_bits()
    );
    // and BPTT really is a different training from one step in time
    let e = train(
        &net(7, 0.5),
        &sets[0],
        &sets[1],
        &TrainConfig {
            training: Training::Elman,
            ..cfg
        },
    )
    .expect("trains");
    assert_ne!(words(&x.phase2), words(&e.phase2));
}

/// Regression guard for the BPTT path (docs/DELAYED.md, "Diagnosis"): with
/// `TrainConfig::bptt()` (BPTT, decision weight 5) this net (seed 1, γ = 0.9, delay 3) carries
/// which side the notch was on to the decision frame — the larger turn output is the
/// right one in both worlds, by a clear margin — while the same net trained one step
/// in time with the same weighting does not. (Most other seeds do not learn it either
/// way within the default epochs; this guards the mechanism, not the success rate.)
#[test]
fn bptt_carries_the_stimulus_to_the_decision_frame_where_elman_does_not() {
    let sets = sets(3);
    let init = net(1, 0.9);
    let cfg = TrainConfig::bptt();
    assert_eq!(TrainConfig::default().training, Training::Elman);
    let t = train(&init, &sets[0], &sets[1], &cfg).expect("trains");
    let y = decision_outputs(&t.phase2, &sets);
    // A: turn right (output 1), B: turn left (output 0).
    let margin = [y[0][1] - y[0][0], y[1][0] - y[1][1]];
    assert!(
        margin.iter().all(|m| *m > 0.3),
        "BPTT: decision outputs {y:?} (margins {margin:?})"
    );
    let e = train(
        &init,
        &sets[0],
        &sets[1],
        &TrainConfig {
            training: Training::Elman,
            ..cfg
        },
    )
    .expect("trains");
    let y = decision_outputs(&e.phase2, &sets);
    let margin = [y[0][1] - y[0][0], y[1][0] - y[1][1]];
    assert!(
        margin.iter().any(|m| *m < 0.05),
        "one-step training now separates the worlds too: {y:?}"
    );
}

/// The one point of a study-1 run of `net` at γ 0.9 and delay 1, trained with `recipe`
/// on demonstrations from `train_laterals`, tested from `laterals` (direct boards).
fn delay1_point(
    net: NetName,
    recipe: Recipe,
    seeds: u32,
    laterals: &[f64],
    train_laterals: &[f64],
) -> Point {
    let s = Settings {
        nets: vec![NetSpec {
            net,
            gain: Some(0.9),
        }],
        delays: vec![1],
        seeds,
        laterals: laterals.to_vec(),
        train_laterals: train_laterals.to_vec(),
        path: BoardPath::Direct,
        progress: false,
        recipe,
        train: recipe.config(),
        ..Settings::study1()
    };
    let r = study1::run(&s).expect("study 1 runs");
    assert_eq!(r.points.len(), 1);
    r.points[0].clone()
}

/// The `memory` recipe (docs/DELAYED.md, "Recipes"), guarded: enhanced SRNs at γ = 0.9
/// trained for delay 1 and tested closed-loop from the aisle centre (6 seeds × 2
/// worlds) make the correct U-turn in nearly every test, where the same nets trained
/// with the thesis' phase-2 settings do not.
#[test]
fn memory_recipe_remembers_the_notch_at_delay_1_from_the_centre() {
    let run = |recipe: Recipe| delay1_point(NetName::Esrn, recipe, 6, &[0.0], &[0.0]);
    let memory = run(Recipe::Memory);
    assert_eq!(memory.tests, 12);
    assert!(
        memory.correct >= 10 && memory.above_chance,
        "memory recipe: {} of 12 correct (p {})",
        memory.correct,
        memory.p_value
    );
    let thesis = run(Recipe::Thesis);
    assert!(
        thesis.correct + 4 <= memory.correct,
        "thesis recipe {} vs memory recipe {} of 12",
        thesis.correct,
        memory.correct
    );
}

/// Diagnosis item 11 (docs/DELAYED.md), guarded: trained with the `memory` recipe on
/// demonstrations from every test start (−8 … 8), the 16-hidden enhanced SRN
/// (`esrn-16`) makes the correct U-turn at delay 1 from every start in both worlds in
/// nearly every test, including the starts towards the stimulus wall; the thesis'
/// 4-hidden net trained the same way stays at chance. This guards the measured effect
/// of the hidden size at two seeds, not a general success rate.
#[test]
fn sixteen_hidden_units_remember_the_notch_from_every_lateral_start_where_four_do_not() {
    let starts = [-8.0, -4.0, 0.0, 4.0, 8.0];
    let run = |net: NetName| delay1_point(net, Recipe::Memory, 2, &starts, &starts);
    let wide = run(NetName::Esrn16);
    assert_eq!(wide.tests, 20, "2 seeds × 5 starts × 2 worlds");
    let towards: u32 = wide
        .repeats
        .iter()
        .filter(|x| x.towards_stimulus)
        .map(|x| x.correct)
        .sum();
    assert!(
        wide.correct >= 18 && wide.above_chance,
        "esrn-16: {} of 20 correct (p {}), by start {:?}",
        wide.correct,
        wide.p_value,
        wide.by_lateral
    );
    assert!(
        towards >= 7,
        "esrn-16 from starts towards the stimulus wall: {towards} of 8"
    );
    let thesis = run(NetName::Esrn);
    assert!(
        thesis.correct + 6 <= wide.correct,
        "esrn (4 hidden) {} vs esrn-16 {} of 20",
        thesis.correct,
        wide.correct
    );
}
