//! Sharded delayed studies: `--shard i/n` runs the jobs whose global number `% n == i`,
//! and the shards' JSON merged equals the unsharded run's byte for byte (study 1 and
//! study 2, 2 and 3 shards; the report files too, on the command line); shards of
//! other settings, seeds or shard counts, a shard given twice and a missing shard are
//! refused with a message.

use host_sim::delayed::experiment::{Settings, StudyReport};
use host_sim::delayed::shards::{self, ShardReport};
use host_sim::delayed::{study1, study2};
use host_sim::runner::Shard;

mod common;

/// The smallest study 1 (tests/common), with 2 seeds: 4 jobs.
fn tiny1() -> Settings {
    common::tiny1(2)
}

/// The smallest study 2 (tests/common), with 2 seeds: 4 jobs.
fn tiny2() -> Settings {
    common::tiny2(2)
}

type RunShard =
    fn(&Settings, Shard) -> Result<ShardReport, host_sim::delayed::experiment::DelayedError>;

/// The `n` shards of `s` as their JSON read back, named `shard{i}.json`.
fn shards_of(s: &Settings, run: RunShard, n: u32) -> Vec<(String, ShardReport)> {
    (0..n)
        .map(|i| {
            let shard = Shard { index: i, count: n };
            let part = run(s, shard).unwrap();
            assert!(
                part.jobs
                    .iter()
                    .all(|j| j.job % u64::from(n) == u64::from(i)),
                "shard {shard} holds only its jobs"
            );
            let back = ShardReport::parse(&part.to_json()).unwrap();
            assert_eq!(back, part, "a shard's JSON reads back unchanged");
            (format!("shard{i}.json"), back)
        })
        .collect()
}

fn check_merges(whole: &StudyReport, s: &Settings, run: RunShard) {
    for n in [2, 3] {
        let parts = shards_of(s, run, n);
        assert_eq!(
            parts.iter().map(|(_, p)| p.jobs.len()).sum::<usize>(),
            4,
            "{n} shards hold the 4 jobs"
        );
        let merged = shards::merge(&parts).unwrap();
        assert_eq!(merged.to_json(), whole.to_json(), "{n} shards merged");
        // the order the shards are given in does not matter
        let mut rev = parts.clone();
        rev.reverse();
        assert_eq!(shards::merge(&rev).unwrap().to_json(), whole.to_json());
    }
}

#[test]
fn study1_two_and_three_shards_merged_equal_the_unsharded_run() {
    let s = tiny1();
    let whole = study1::run(&s).unwrap();
    assert!(
        !whole.to_json().contains("\"shard\""),
        "unsharded JSON unchanged"
    );
    check_merges(&whole, &s, study1::run_shard);
}

#[test]
fn study2_shards_merge_and_mismatches_are_refused() {
    let s = tiny2();
    let whole = study2::run(&s).unwrap();
    check_merges(&whole, &s, study2::run_shard);

    let parts = shards_of(&s, study2::run_shard, 2);
    let err = |parts: &[(String, ShardReport)]| shards::merge(parts).unwrap_err();
    // a missing shard
    let e = err(&parts[..1]);
    assert!(e.contains("missing") && e.contains("1/2"), "{e}");
    // a shard given twice
    let e = err(&[parts[0].clone(), parts[0].clone(), parts[1].clone()]);
    assert!(e.contains("given twice"), "{e}");
    // other settings
    let mut other = parts[1].clone();
    other.1.report.settings.tick_limit = 170;
    let e = err(&[parts[0].clone(), other]);
    assert!(
        e.contains("not shards of one run") && e.contains("tick_limit"),
        "{e}"
    );
    let mut other = parts[1].clone();
    other.1.report.settings.laterals = vec![0.0, 4.0];
    let e = err(&[parts[0].clone(), other]);
    assert!(e.contains("laterals"), "{e}");
    // another seed
    let mut other = parts[1].clone();
    other.1.report.seed = 2;
    let e = err(&[parts[0].clone(), other]);
    assert!(e.contains("seed"), "{e}");
    // another shard count
    let three = shards_of(&s, study2::run_shard, 3);
    let e = err(&[parts[0].clone(), three[1].clone()]);
    assert!(e.contains("shard count"), "{e}");
    // another study
    let one = shards_of(&tiny1(), study1::run_shard, 2);
    let e = err(&[parts[0].clone(), one[1].clone()]);
    assert!(e.contains("experiment"), "{e}");
    // an unsharded report
    let plain = ShardReport::parse(&whole.to_json()).unwrap();
    let e = err(&[("whole.json".to_string(), plain)]);
    assert!(e.contains("not a shard"), "{e}");
    // a job lost from a shard
    let mut short = parts[1].clone();
    short.1.jobs.pop();
    let e = err(&[parts[0].clone(), short]);
    assert!(e.contains("3 of 4 jobs"), "{e}");
}

fn host_sim() -> std::process::Command {
    std::process::Command::new(env!("CARGO_BIN_EXE_host-sim"))
}

/// A tiny delayed-2 on the command line: one net, one go step, 2 seeds (2 jobs).
const CLI: [&str; 15] = [
    "experiment",
    "delayed-2",
    "--variants",
    "sdm",
    "--delays",
    "5",
    "--seeds",
    "2",
    "--laterals=0",
    "--epochs1",
    "5",
    "--epochs2",
    "5",
    "--tick-limit",
    "150",
];

fn run_ok(c: &mut std::process::Command) -> std::process::Output {
    let out = c.output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

#[test]
fn cli_shards_merge_into_the_unsharded_json_and_report_files() {
    let d = std::env::temp_dir().join(format!("delayed-shards-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    let whole = d.join("whole.json");
    run_ok(
        host_sim()
            .args(CLI)
            .args(["--quiet", "--json"])
            .arg(&whole)
            .arg("--out")
            .arg(d.join("whole")),
    );
    let mut parts = Vec::new();
    for i in 0..2 {
        let p = d.join(format!("s{i}.json"));
        run_ok(
            host_sim()
                .args(CLI)
                .args(["--quiet", "--shard", &format!("{i}/2"), "--json"])
                .arg(&p),
        );
        parts.push(p);
    }
    let merged = d.join("merged.json");
    let out = run_ok(
        host_sim()
            .arg("merge-results")
            .args(&parts)
            .arg("--json")
            .arg(&merged)
            .arg("--out")
            .arg(d.join("merged")),
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("delayed-2"));
    let read = |p: std::path::PathBuf| std::fs::read(&p).unwrap_or_else(|e| panic!("{p:?}: {e}"));
    assert_eq!(read(merged.clone()), read(whole.clone()), "merged JSON");
    for f in [
        "report.json",
        "points.csv",
        "study2-chart.png",
        "study2-choice.png",
        "example-a.png",
        "example-b.png",
    ] {
        assert_eq!(
            read(d.join("merged").join(f)),
            read(d.join("whole").join(f)),
            "{f}"
        );
    }
    // report.md: the same but for its run-time line
    let md = |dir: &str| {
        let t = String::from_utf8(read(d.join(dir).join("report.md"))).unwrap();
        t.lines()
            .filter(|l| !l.starts_with("Run time ") && !l.starts_with("Joined from shards"))
            .collect::<Vec<_>>()
            .join("\n")
    };
    assert_eq!(md("merged"), md("whole"), "report.md");
    // a lone shard, or one given twice, is refused with a message
    for files in [vec![&parts[0]], vec![&parts[0], &parts[0]]] {
        let o = host_sim()
            .arg("merge-results")
            .args(files)
            .output()
            .unwrap();
        assert!(!o.status.success());
        let e = String::from_utf8_lossy(&o.stderr);
        assert!(e.contains("missing") || e.contains("twice"), "{e}");
    }
    // shards of other settings are refused
    let other = d.join("other.json");
    let mut cli = CLI.to_vec();
    cli[14] = "140";
    run_ok(
        host_sim()
            .args(&cli)
            .args(["--quiet", "--shard", "1/2", "--json"])
            .arg(&other),
    );
    let o = host_sim()
        .arg("merge-results")
        .arg(&parts[0])
        .arg(&other)
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("tick_limit"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let _ = std::fs::remove_dir_all(&d);
}
