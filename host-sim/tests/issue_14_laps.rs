//! Issue 14, item 4: `--laps N` on the light-sequence studies, run for real. Guards:
//! the per-lap entries of the JSON, that `--laps 1` is today's output byte for byte and
//! lap 1 of a lap run is today's run, that shards of a lap run merge into the unsharded
//! report, that the Welch verdict of lap 1 against lap N is in the JSON, the report and
//! on stdout, the refusals, a lost board in lap 2 recovered bit for bit, the optimum
//! from a pose, and the measured claims of docs/EXPERIMENTS.md ("Laps").

use std::process::Command;

use host_sim::experiments::{self, Settings, Shard};
use host_sim::link::{self, Goal, InProc, LinkError, RunOptions, RunSpec, Transport};
use host_sim::report::{self, Report, json};
use host_sim::world::World;
use protocol::{ControllerConfig, ControllerKind, Message};

#[path = "common/flaky.rs"]
mod flaky;
use flaky::Flaky;

fn host_sim() -> Command {
    Command::new(env!("CARGO_BIN_EXE_host-sim"))
}

fn settings(variants: &[&str], runs: u32, laps: u32) -> Settings {
    Settings {
        runs,
        laps,
        jobs: 2,
        variants: Some(variants.iter().map(|v| v.to_string()).collect()),
        progress: false,
        ..Settings::default()
    }
}

fn run(name: &str, s: &Settings) -> Report {
    let exp = experiments::experiment(name).expect("experiment");
    experiments::run(&exp, s).expect("runs")
}

#[test]
fn laps_5_gives_5_per_lap_entries_per_completed_run_and_lap_1_is_todays_run() {
    let r = run("merge", &settings(&["crill-mlp"], 3, 5));
    let one = run("merge", &settings(&["crill-mlp"], 3, 1));
    assert_eq!(r.laps, 5);
    let v = &r.variants[0];
    let l = v.lap_results.as_ref().expect("lap_results with --laps 5");
    assert_eq!(l.laps, 5);
    assert_eq!(l.per_lap.len(), 5);
    assert_eq!(l.ticks.len(), 3);
    for i in 0..3 {
        let laps = &l.ticks[i];
        assert_eq!(l.optimal_ticks[i].len(), laps.len());
        assert_eq!(l.x_optimum[i].len(), laps.len());
        assert_eq!(l.completed[i] as usize, laps.len());
        match v.ticks[i] {
            // a completed run: 5 laps whose ticks add up to the run's
            Some(total) => {
                assert_eq!(laps.len(), 5, "run {i}: {laps:?}");
                assert_eq!(laps.iter().sum::<u32>(), total, "run {i}");
            }
            None => assert!(laps.len() < 5, "run {i}: {laps:?}"),
        }
        // lap 1 starts at the world's start: its optimum is the world's, and the lap
        // is the one-lap run exactly (same seeds, nothing differs before it ends)
        assert_eq!(l.optimal_ticks[i][0], r.optimal_ticks, "run {i}");
        assert_eq!(Some(laps[0]), one.variants[0].ticks[i], "run {i}");
        // later laps start touching light 5, not at the start: another optimum
        for k in 1..laps.len() {
            let o = l.optimal_ticks[i][k].expect("a path from the lap's start");
            assert_ne!(Some(o), r.optimal_ticks, "run {i} lap {}", k + 1);
        }
    }
    assert_eq!(l.per_lap[0].completed, 3);
    let text = json::to_string(&r);
    let parsed = json::parse(&text).expect("reads back");
    assert_eq!(json::to_string(&parsed), text, "the JSON round-trips");
}

#[test]
fn laps_1_output_equals_the_output_without_the_option() {
    let args = [
        "experiment",
        "crill",
        "--variants",
        "crill-mlp,crill-slp",
        "--runs",
        "2",
        "--json",
        "-",
        "--quiet",
    ];
    let plain = host_sim().args(args).output().expect("runs");
    let one = host_sim()
        .args(args)
        .args(["--laps", "1"])
        .output()
        .expect("runs");
    assert!(plain.status.success() && one.status.success());
    assert_eq!(plain.stdout, one.stdout, "--laps 1 is byte-identical");
    let text = String::from_utf8(one.stdout).expect("utf-8");
    assert!(!text.contains("\"laps\"") && !text.contains("lap_results"));
    assert!(text.contains("\"goal\": \"final-light\""));
}

#[test]
fn lap_shards_merge_into_the_unsharded_report_byte_for_byte() {
    // a short per-lap limit so that some runs fail a lap (the failure path too)
    let mut s = settings(&["crill-mlp", "crill-slp-fb"], 3, 3);
    s.tick_limit = Some(3_500);
    let whole = run("crill", &s);
    let fails = whole
        .variants
        .iter()
        .flat_map(|v| &v.ticks)
        .filter(|t| t.is_none())
        .count();
    assert!(fails > 0, "the limit should fail some lap");
    let parts: Vec<(String, Report)> = (0..2)
        .map(|i| {
            let mut sh = s.clone();
            sh.shard = Shard { index: i, count: 2 };
            (format!("s{i}"), run("crill", &sh))
        })
        .collect();
    let merged = report::merge(&parts).expect("merges");
    assert_eq!(json::to_string(&merged), json::to_string(&whole));
    // shards of another lap count are refused, naming the field
    let mut other = s.clone();
    other.laps = 2;
    other.shard = Shard { index: 1, count: 2 };
    let mixed = vec![parts[0].clone(), ("o".to_string(), run("crill", &other))];
    let e = report::merge(&mixed).expect_err("refused");
    assert!(e.contains("laps") || e.contains("goal"), "{e}");
}

#[test]
fn the_welch_verdict_of_lap_1_against_lap_n_is_reported() {
    let dir = tempfile::tempdir().expect("tmp");
    let out = host_sim()
        .args([
            "experiment",
            "merge",
            "--variants",
            "crill-mlp",
            "--runs",
            "3",
            "--laps",
            "3",
            "--quiet",
            "--out",
        ])
        .arg(dir.path())
        .output()
        .expect("runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    let r = json::read(&dir.path().join("report.json")).expect("report.json");
    let t = &r.variants[0]
        .lap_results
        .as_ref()
        .expect("lap results")
        .first_vs_last;
    assert_eq!((t.first, t.last), (1, 3));
    let sentence = if t.x_optimum.is_some() {
        if t.significantly_faster {
            "lap 3 is significantly faster than lap 1 (p = "
        } else {
            "lap 3 is not significantly faster than lap 1"
        }
    } else {
        "lap 3 against lap 1: no test"
    };
    assert!(t.verdict.starts_with(sentence), "{}", t.verdict);
    let md = std::fs::read_to_string(dir.path().join("report.md")).expect("report.md");
    assert!(md.contains("## Laps: learning over 3 laps"), "{md}");
    assert!(md.contains(&t.verdict));
    assert!(md.contains("--laps 3"), "the Reproduce line names the laps");
    assert!(stdout.contains(&t.verdict), "{stdout}");
    assert!(dir.path().join("laps-curve.png").exists());
    let csv = std::fs::read_to_string(dir.path().join("laps.csv")).expect("laps.csv");
    let v = &r.variants[0];
    let l = v.lap_results.as_ref().expect("laps");
    let rows: usize = (0..3)
        .map(|i| l.ticks[i].len() + usize::from(v.ticks[i].is_none()))
        .sum();
    assert_eq!(csv.lines().count(), 1 + rows, "{csv}");
    assert!(csv.starts_with("experiment,variant,controller,run,seed,lap,completed,"));
}

#[test]
fn laps_are_refused_where_there_is_no_light_sequence_to_repeat() {
    for (name, laps, want) in [
        ("meeden", "2", "no light sequence"),
        ("crill", "0", "expected 1 to"),
        ("delayed-1", "2", "--laps does not apply"),
    ] {
        let out = host_sim()
            .args(["experiment", name, "--laps", laps, "--quiet", "--json", "-"])
            .output()
            .expect("runs");
        assert!(!out.status.success(), "{name} --laps {laps}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(want), "{name} --laps {laps}: {err}");
    }
}

#[test]
fn a_board_lost_in_lap_2_is_recovered_with_the_same_laps() {
    let spec = RunSpec {
        world: World::builtin("crill-lights").expect("world"),
        controller: ControllerKind::CrillMlp,
        config: ControllerConfig::default(),
        controller_seed: 9,
        sim_seed: 9 ^ 7,
        run_id: 9,
    };
    let opts = RunOptions {
        goal: Goal::Laps { laps: 2 },
        record_motor: true,
        ..RunOptions::default()
    };
    let clean = link::run(&mut InProc::new(), &spec, &opts).expect("clean run");
    assert!(clean.success, "{:?}", clean.laps);
    assert_eq!(clean.laps.len(), 2);
    let end1 = clean.laps[0].end_tick.expect("lap 1 done");
    assert_eq!(clean.laps[1].start_tick, end1);
    // one checkpoint 50 ticks before lap 1 ends, the next one long after the fault
    let every = end1 - 50;
    assert!(every > 200, "lap 1 took {end1} ticks");
    let mut o = opts;
    o.checkpoint_every = Some(every);
    // exchanges: Hello, one per tick, 9 StateRead chunks per checkpoint (crill-mlp):
    // the board is lost about 100 ticks into lap 2 and rolled back into lap 1
    let mut t = Flaky {
        inner: InProc::new(),
        exchanges: 0,
        fail_at: vec![1 + 9 + u64::from(end1) + 100],
    };
    let r = link::run(&mut t, &spec, &o).expect("recovered");
    assert_eq!(r.faults.len(), 1, "{:?}", r.faults);
    assert_eq!(r.faults[0].restored_to, every, "{:?}", r.faults[0]);
    assert!(r.faults[0].tick > end1, "{:?}", r.faults[0]);
    assert_eq!(r.laps, clean.laps);
    assert_eq!(r.motor, clean.motor);
    assert_eq!(r.ticks, clean.ticks);
}

#[test]
fn the_optimum_from_the_start_pose_is_the_worlds() {
    let w = World::builtin("crill-lights").expect("world");
    let from = w.optimum_from(w.robot.start).expect("path");
    assert_eq!(Some(from.ticks), w.optimal_ticks());
}

/// Passes everything through to an in-process board and keeps, per tick, the
/// probability that CRBP's sampled action differs from the greedy one
/// (`1 − Π max(p, 1 − p)`, `p` = `crbp::p_high` of each search output).
struct Explore {
    inner: InProc,
    per_tick: Vec<f64>,
}

impl Transport for Explore {
    fn exchange(&mut self, request: &Message) -> Result<Message, LinkError> {
        let reply = self.inner.exchange(request)?;
        if let Message::Motor(m) = &reply {
            let same: f64 = m
                .telemetry
                .search
                .iter()
                .map(|&s| {
                    let p = f64::from(firmware::learning::crbp::p_high(s));
                    p.max(1.0 - p)
                })
                .product();
            self.per_tick.push(1.0 - same);
        }
        Ok(reply)
    }
    fn name(&self) -> &str {
        "explore"
    }
}

/// Per completed lap of run `index` of `variant` (the experiment's own seeds): the
/// mean exploration probability and the shares of ticks punished and rewarded.
fn lap_diagnostics(exp: &str, variant: &str, index: u32, laps: u32) -> Vec<[f64; 3]> {
    let e = experiments::experiment(exp).expect("experiment");
    let (world, limit) = experiments::resolve_world(&e, None, None).expect("world");
    let v = e.variant(variant).expect("variant");
    let spec = experiments::run_spec(&world, v, 1, index);
    let mut opts = experiments::run_options(&e, limit, None);
    opts.goal = Goal::Laps { laps };
    opts.record_ticks = true; // r.signals below
    let mut t = Explore {
        inner: InProc::new(),
        per_tick: Vec::new(),
    };
    let r = link::run(&mut t, &spec, &opts).expect("run");
    let mean = |xs: &[f64]| xs.iter().sum::<f64>() / xs.len().max(1) as f64;
    r.laps
        .iter()
        .filter_map(|l| {
            let range = l.start_tick as usize..l.end_tick? as usize;
            let explore = mean(t.per_tick.get(range.clone())?);
            let sig = r.signals.get(range)?;
            let share = |want: i8| {
                let xs: Vec<f64> = sig
                    .iter()
                    .map(|&s| f64::from(u8::from(s == want)))
                    .collect();
                mean(&xs)
            };
            Some([explore, share(-1), share(1)])
        })
        .collect()
}

/// docs/EXPERIMENTS.md "Laps", measured at seed 1 (12 runs, 5 laps, crill-mlp): the
/// target (lap 5 ≤ 3 × optimum) is missed — lap 5 is 4.73 × on the 3 runs that finish
/// it, not significantly faster than lap 1 (5.35 ×, p = 0.13), and only 3 of 12 runs
/// finish all five laps; and a fresh controller started where lap 2 starts (touching
/// light 5) is faster there (4.81 ×) than the trained ones in their lap 2 (5.83 ×):
/// the geometry from that pose is not what holds the laps back.
#[test]
fn crill_mlp_misses_the_3x_target_at_lap_5_and_a_fresh_net_does_lap_2_faster() {
    let r = run("merge", &settings(&["crill-mlp"], 12, 5));
    let v = &r.variants[0];
    let l = v.lap_results.as_ref().expect("laps");
    let lap1 = &l.per_lap[0];
    let lap2 = &l.per_lap[1];
    let lap5 = &l.per_lap[4];
    assert_eq!(lap1.completed, 12);
    assert!(lap5.completed <= 8, "{lap5:?}");
    let x5 = lap5.mean_x_optimum.expect("some run finished lap 5");
    assert!(x5 > 3.5, "lap 5 at {x5:.2} × optimum: the target is met");
    assert!(
        !l.first_vs_last.significantly_faster,
        "{:?}",
        l.first_vs_last
    );
    let x2 = lap2.mean_x_optimum.expect("lap 2");
    assert!(x2 > 5.0, "lap 2 at {x2:.2} ×");

    // the same controller, fresh, from a pose touching light 5 (where lap 2 starts)
    let shown = host_sim()
        .args(["world", "show", "crill-lights"])
        .output()
        .expect("world show");
    let text = String::from_utf8(shown.stdout).expect("utf-8");
    assert!(text.contains("\nstart 25 25"), "the start line moved");
    let text = text.replace("\nstart 25 25", "\nstart 291 196");
    let dir = tempfile::tempdir().expect("tmp");
    let path = dir.path().join("from-light-5.world");
    std::fs::write(&path, text).expect("write world");
    let mut s = settings(&["crill-mlp"], 12, 1);
    s.world = Some(path.display().to_string());
    let fresh = run("merge", &s);
    let f = &fresh.variants[0];
    let opt = f64::from(fresh.optimal_ticks.expect("optimum"));
    let xf = f.mean_ticks.expect("successes") / opt;
    assert!(f.successes >= 10, "{} of 12", f.successes);
    assert!(
        xf < x2 - 0.5,
        "fresh from light 5: {xf:.2} ×, trained in lap 2: {x2:.2} ×"
    );
}

/// Exploration never stops: CRBP samples each motor bit with probability
/// `(s − 0.1) / 0.8`, and in every lap of the runs of crill-mlp that finish five laps
/// (seed 1: runs 0, 8, 11) the sampled action differs from the greedy one on about
/// 70 % of ticks (measured 0.68–0.79), in lap 5 as in lap 1: the outputs do not
/// saturate.
#[test]
fn crill_mlp_keeps_exploring_in_every_lap() {
    for i in [0, 8, 11] {
        let d = lap_diagnostics("merge", "crill-mlp", i, 5);
        assert_eq!(d.len(), 5, "run {i} finishes 5 laps");
        for (k, x) in d.iter().enumerate() {
            assert!(x[0] > 0.6, "run {i} lap {}: explores on {:.3}", k + 1, x[0]);
        }
    }
}

/// Prints the per-lap figures docs/EXPERIMENTS.md quotes (exploration / punished /
/// rewarded share of ticks, crill-mlp, seed 1); a diagnostic, not a guard:
/// `cargo test -p host-sim --test issue_14_laps print_exploration -- --ignored --nocapture`.
#[test]
#[ignore]
fn print_exploration() {
    for i in 0..12 {
        let e = lap_diagnostics("merge", "crill-mlp", i, 5);
        println!(
            "run {i}: {:?}",
            e.iter()
                .map(|x| format!("{:.3}/{:.3}/{:.3}", x[0], x[1], x[2]))
                .collect::<Vec<_>>()
        );
    }
}

#[test]
fn relighting_the_sequence_keeps_the_pose_and_tick_and_lights_light_1() {
    let w = World::builtin("crill-lights").expect("world");
    let path = w.optimal_path().expect("optimum").clone();
    let mut sim = host_sim::world::Sim::new(&w, 1);
    assert!(!sim.relight_sequence(), "refused while light 1 is lit");
    for &m in &path.moves {
        sim.step(m);
    }
    assert!(sim.is_done() && sim.lights_extinguished() == 5);
    let (pose, tick) = (sim.pose(), sim.tick());
    assert!(sim.relight_sequence());
    assert!(!sim.is_done());
    assert_eq!(sim.lights_extinguished(), 0);
    assert_eq!(sim.current_light(), Some(0));
    assert!(sim.light_on(0) && !sim.light_on(4));
    assert_eq!((sim.pose(), sim.tick()), (pose, tick));
    // the optimum of the next lap is searched from here, and is a real path: replayed
    // from this pose it puts the five lights out again on its last tick
    let next = w.optimum_from(pose).expect("path from the lap's start");
    for (i, &m) in next.moves.iter().enumerate() {
        let out = sim.step(m);
        assert_eq!(out.done, i + 1 == next.moves.len(), "tick {}", i + 1);
    }
    assert_eq!(sim.lights_extinguished(), 5);
}
