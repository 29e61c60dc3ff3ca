//! Studies 1 and 2 end to end on tiny settings: the JSON has the documented shape,
//! the same seed gives the same JSON whatever `--jobs`, the report and charts are
//! written, and the CLI refuses what does not apply.

use host_sim::delayed::closed_loop::TestOutcome;
use host_sim::delayed::experiment::{
    BoardPath, NetName, NetSpec, PointAcc, Settings, binomial_p, score,
};
use host_sim::delayed::task::{DelayedTask, Study, TurnDir};
use host_sim::delayed::{report, study1, study2};
use host_sim::link::TransportKind;

mod common;

fn tiny1() -> Settings {
    common::tiny1(1)
}

fn tiny2() -> Settings {
    common::tiny2(1)
}

#[test]
fn study1_json_has_the_documented_shape_and_is_deterministic() {
    let s = tiny1();
    let a = study1::run(&s).unwrap();
    let v: serde_json::Value = serde_json::from_str(&a.to_json()).unwrap();
    assert_eq!(v["experiment"], "delayed-1");
    let pts = v["points"].as_array().unwrap();
    assert_eq!(pts.len(), 2);
    for p in pts {
        for k in ["net", "gain", "delay", "tests", "correct", "score"] {
            assert!(p.get(k).is_some(), "missing {k}");
        }
        assert_eq!(p["net"], "esrn");
        assert_eq!(p["gain"].as_f64().unwrap() as f32, 0.5);
        let (t, c) = (p["tests"].as_u64().unwrap(), p["correct"].as_u64().unwrap());
        assert_eq!(t, 4, "1 seed x 2 laterals x 2 worlds");
        let sc = p["score"].as_f64().unwrap();
        assert!((sc - (2.0 * c as f64 / t as f64 - 1.0)).abs() < 1e-12);
    }
    assert_eq!(a.depth.len(), 1);
    // same seed, other job count: the same JSON
    let mut s2 = tiny1();
    s2.jobs = 2;
    assert_eq!(study1::run(&s2).unwrap().to_json(), a.to_json());
    // in-process without the link: the same behaviour
    let mut s3 = tiny1();
    s3.path = BoardPath::Direct;
    let c = study1::run(&s3).unwrap();
    assert_eq!(c.points, a.points);
    assert_eq!(a.settings.path, TransportKind::InProc.name());
}

#[test]
fn study2_has_null_gain_for_nets_without_one_and_writes_its_report() {
    let s = tiny2();
    let r = study2::run(&s).unwrap();
    let v: serde_json::Value = serde_json::from_str(&r.to_json()).unwrap();
    assert_eq!(v["experiment"], "delayed-2");
    let pts = v["points"].as_array().unwrap();
    assert_eq!(pts.len(), 4);
    let narx: Vec<&serde_json::Value> = pts.iter().filter(|p| p["net"] == "narx").collect();
    assert!(narx.iter().all(|p| p["gain"].is_null()));
    assert_eq!(
        pts.iter()
            .map(|p| p["delay"].as_u64().unwrap())
            .collect::<Vec<_>>(),
        vec![2, 5, 2, 5]
    );
    let tmp = tempfile::tempdir().expect("tmp dir");
    let dir = tmp.path();
    report::write_dir(&r, &s, dir, 1.0).unwrap();
    for f in [
        "report.md",
        "report.json",
        "points.csv",
        "study2-chart.png",
        "study2-choice.png",
        "example-a.png",
        "example-b.png",
    ] {
        let m = std::fs::metadata(dir.join(f)).unwrap_or_else(|_| panic!("{f} missing"));
        assert!(m.len() > 0, "{f} empty");
    }
    let md = std::fs::read_to_string(dir.join("report.md")).unwrap();
    assert!(md.contains("beside ours") && md.contains("NARX"), "{md}");
}

#[test]
fn scores_and_binomial_tail() {
    assert_eq!(score(15, 30), 0.0);
    assert_eq!(score(30, 30), 1.0);
    assert_eq!(score(0, 30), -1.0);
    // P(X >= 20 | n = 30, 1/2) = 0.0494
    assert!(
        (binomial_p(20, 30) - 0.049_369).abs() < 1e-4,
        "{}",
        binomial_p(20, 30)
    );
    assert!((binomial_p(15, 30) - 0.572_232).abs() < 1e-4);
    assert_eq!(binomial_p(0, 30), 1.0);
}

#[test]
fn cli_runs_a_tiny_study_and_refuses_what_does_not_apply() {
    let bin = env!("CARGO_BIN_EXE_host-sim");
    let out = std::process::Command::new(bin)
        .args([
            "experiment",
            "delayed-2",
            "--variants",
            "sdm",
            "--delays",
            "5",
            "--seeds",
            "1",
            "--laterals=0",
            "--epochs1",
            "5",
            "--epochs2",
            "5",
            "--tick-limit",
            "150",
            "--quiet",
            "--json",
            "-",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["experiment"], "delayed-2");
    assert_eq!(v["points"][0]["net"], "sdm");
    assert!(v["points"][0]["gain"].is_null());
    for bad in [
        // a shard writes only its JSON: --out is refused (before anything runs)
        vec!["experiment", "delayed-1", "--shard", "0/2", "--out", "x"],
        vec!["experiment", "delayed-1", "--world", "arena"],
        vec!["experiment", "delayed-1", "--variants", "lstm"],
        vec!["experiment", "delayed-1", "--delays", "x"],
    ] {
        let o = std::process::Command::new(bin).args(&bad).output().unwrap();
        assert!(!o.status.success(), "{bad:?} should fail");
        assert!(!o.stderr.is_empty());
    }
}

/// A synthetic outcome: the test in `task` from `lateral` turned `verdict`.
fn outcome(task: &DelayedTask, lateral: f64, verdict: Option<TurnDir>) -> TestOutcome {
    TestOutcome {
        world: task.name().to_string(),
        lateral,
        expected: task.turn,
        verdict,
        verdict_tick: verdict.map(|_| 90),
        first_turn: verdict.map(|_| 86),
        choice: None,
        seen_at: Some(40),
        lost_at: Some(82),
        go_at: None,
        ticks: 100,
        bumps: 0,
        trace: None,
    }
}

#[test]
fn repeats_count_only_successes_from_the_centre_and_split_by_the_stimulus_wall() {
    let tasks = DelayedTask::pair(Study::One);
    let (a, b) = (&tasks[0], &tasks[1]); // a: notch left, turn right; b: the mirror
    let r = Some(TurnDir::Right);
    let l = Some(TurnDir::Left);
    let mut acc = PointAcc::default();
    // Seed 0: correct from the centre in both worlds; from -4 (towards a's notch, away
    // from b's) it turns right in both.
    acc.tests
        .push((0, 0.0, [outcome(a, 0.0, r), outcome(b, 0.0, l)]));
    acc.tests
        .push((0, -4.0, [outcome(a, -4.0, r), outcome(b, -4.0, r)]));
    // Seed 1: wrong from the centre in world a, no turn in b: nothing to repeat.
    acc.tests
        .push((1, 0.0, [outcome(a, 0.0, l), outcome(b, 0.0, None)]));
    acc.tests
        .push((1, -4.0, [outcome(a, -4.0, r), outcome(b, -4.0, l)]));
    // Seed 2: right from the centre in both worlds (no memory): nothing to repeat.
    acc.tests
        .push((2, 0.0, [outcome(a, 0.0, r), outcome(b, 0.0, r)]));
    acc.tests
        .push((2, -4.0, [outcome(a, -4.0, r), outcome(b, -4.0, r)]));
    let spec = NetSpec {
        net: NetName::Esrn,
        gain: Some(0.9),
    };
    let p = acc.point(&spec, 1, &tasks);
    let got: Vec<(f64, bool, u32, u32)> = p
        .repeats
        .iter()
        .map(|x| (x.lateral, x.towards_stimulus, x.tests, x.correct))
        .collect();
    // World a from -4 is towards its notch and correct; world b from -4 is away from
    // its notch and wrong (it turned right). Seeds 1 and 2 add nothing.
    assert_eq!(got, vec![(-4.0, false, 1, 0), (-4.0, true, 1, 1)]);
    assert_eq!((p.tests, p.correct, p.centre_successes), (12, 7, 1));
    // Reports written before `repeats` existed still read.
    let mut v: serde_json::Value = serde_json::to_value(&p).unwrap();
    v.as_object_mut().unwrap().remove("repeats");
    v.as_object_mut().unwrap().remove("centre_successes");
    let old: host_sim::delayed::experiment::Point = serde_json::from_value(v).unwrap();
    assert!(old.repeats.is_empty() && old.centre_successes == 0);
}

#[test]
fn study1_report_gives_the_centre_alone_beside_the_full_design_and_the_repeat_verdict() {
    use host_sim::delayed::experiment::{StudyReport, depths};
    let tasks = DelayedTask::pair(Study::One);
    let (a, b) = (&tasks[0], &tasks[1]);
    let (r, l) = (Some(TurnDir::Right), Some(TurnDir::Left));
    let spec = NetSpec {
        net: NetName::Esrn,
        gain: Some(0.9),
    };
    // Six seeds, each correct from the centre in both worlds; from -4 each turns right
    // in both worlds (correct only in a), from 4 it makes no U-turn: the full design
    // is at chance, the centre alone is not.
    let mut acc = PointAcc::default();
    for seed in 0..6 {
        acc.tests
            .push((seed, 0.0, [outcome(a, 0.0, r), outcome(b, 0.0, l)]));
        acc.tests
            .push((seed, -4.0, [outcome(a, -4.0, r), outcome(b, -4.0, r)]));
        acc.tests
            .push((seed, 4.0, [outcome(a, 4.0, None), outcome(b, 4.0, None)]));
    }
    let p = acc.point(&spec, 2, &tasks);
    assert_eq!((p.tests, p.correct), (36, 18));
    assert!(!p.above_chance, "18 of 36: p = {}", p.p_value);
    let mut s = Settings::study1();
    s.nets = vec![spec];
    s.delays = vec![2];
    s.seeds = 6;
    s.laterals = vec![-4.0, 0.0, 4.0];
    let points = vec![p];
    let report = StudyReport {
        experiment: study1::NAME.to_string(),
        seed: 1,
        settings: s.record(false),
        depth: depths(&points),
        points,
    };
    let md = report::report_md(&report, &s, 1.0);
    let f1 = md
        .lines()
        .find(|x| x.starts_with("1. "))
        .expect("finding 1");
    assert!(
        f1.contains("0 of 1 (gain, delay) points score above chance"),
        "{f1}"
    );
    assert!(
        f1.contains("From the aisle centre alone") && f1.contains("1 of 1 points above chance"),
        "{f1}"
    );
    assert!(
        f1.contains("12 of 12 U-turns correct at delays ≤ 3"),
        "{f1}"
    );
    // Finding 6: world a's -4 is towards its notch (6 of 6), world b's -4 away (0 of
    // 6); from 4 nothing turns: the away side fails, so the verdict is neither.
    let f6 = md
        .lines()
        .find(|x| x.starts_with("6. "))
        .expect("finding 6");
    assert!(f6.contains("of the 6 nets"), "{f6}");
    assert!(
        f6.contains("*away from* the stimulus wall turned the right way again at 4 units: 0 of 12"),
        "{f6}"
    );
    assert!(f6.contains("*towards* it at 4 units: 6 of 12"), "{f6}");
    assert!(!f6.contains("**holds**") && !f6.contains("partly"), "{f6}");
}
