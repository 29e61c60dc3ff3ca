//! `host-sim experiment …` and `host-sim merge-results …` as the real binary: the
//! JSON shape, the `--out` directory, the transport switch.

use std::process::Command;

fn host_sim() -> Command {
    Command::new(env!("CARGO_BIN_EXE_host-sim"))
}

/// A fresh temporary directory, removed when dropped.
fn tmp(name: &str) -> tempfile::TempDir {
    tempfile::Builder::new()
        .prefix(&format!("exp-cli-{name}-"))
        .tempdir()
        .expect("tmp dir")
}

fn json_of(args: &[&str]) -> serde_json::Value {
    let out = host_sim().args(args).output().expect("runs");
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("stdout is JSON only")
}

fn check_shape(v: &serde_json::Value, experiment: &str, names: &[&str], runs: usize) {
    assert_eq!(v["experiment"], experiment);
    assert!(v["seed"].is_u64());
    assert!(v["tick_limit"].is_u64());
    assert!(
        v["optimal_ticks"].is_u64(),
        "crill-lights has an optimum: {}",
        v["optimal_ticks"]
    );
    let vs = v["variants"].as_array().expect("variants");
    let got: Vec<&str> = vs
        .iter()
        .map(|x| x["name"].as_str().expect("name"))
        .collect();
    assert_eq!(got, names);
    for x in vs {
        assert_eq!(x["runs"].as_u64(), Some(runs as u64));
        let succ = x["successes"].as_u64().expect("successes") as usize;
        let ticks = x["ticks"].as_array().expect("ticks");
        assert_eq!(ticks.len(), runs);
        assert_eq!(ticks.iter().filter(|t| !t.is_null()).count(), succ);
        assert_eq!(
            x["furthest_light"].as_array().expect("furthest").len(),
            runs
        );
        if succ == 0 {
            assert!(x["mean_ticks"].is_null() && x["sd_ticks"].is_null());
        } else {
            assert!(x["mean_ticks"].is_f64());
        }
    }
}

#[test]
fn experiment_crill_json_to_stdout_has_the_shape() {
    let v = json_of(&[
        "experiment",
        "crill",
        "--runs",
        "1",
        "--tick-limit",
        "300",
        "--json",
        "-",
        "--quiet",
    ]);
    check_shape(
        &v,
        "crill",
        &[
            "crill-mlp",
            "crill-srn",
            "crill-slp-fb",
            "crill-slp",
            "crill-modal",
            "crill-mlp-figure13",
        ],
        1,
    );
    assert_eq!(v["tick_limit"], 300);
}

#[test]
fn experiment_merge_json_to_stdout_has_the_shape() {
    let v = json_of(&[
        "experiment",
        "merge",
        "--runs",
        "2",
        "--tick-limit",
        "200",
        "--json",
        "-",
        "--jobs",
        "2",
    ]);
    check_shape(&v, "merge", &["crill-mlp", "merge-v1", "merge-v2", "me"], 2);
    assert_eq!(v["transport"], "inproc");
}

#[test]
fn an_unknown_transport_is_refused_naming_the_choices() {
    let out = host_sim()
        .args(["experiment", "merge", "--transport", "carrier-pigeon"])
        .output()
        .expect("runs");
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("carrier-pigeon") && err.contains("inproc") && err.contains("shm"),
        "{err}"
    );
}

#[test]
fn out_dir_has_report_csv_json_and_pictures_and_shards_merge_on_the_command_line() {
    let dir = tmp("out");
    let d = dir.path();
    let whole = d.join("whole.json");
    let out = host_sim()
        .args([
            "experiment",
            "merge",
            "--runs",
            "2",
            "--tick-limit",
            "250",
            "--quiet",
            "--out",
        ])
        .arg(d.join("report"))
        .arg("--json")
        .arg(&whole)
        .output()
        .expect("runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let table = String::from_utf8_lossy(&out.stdout);
    assert!(
        table.contains("merge-v1") && table.contains("1835.4"),
        "{table}"
    );
    let r = d.join("report");
    for f in [
        "report.md",
        "report.json",
        "runs.csv",
        "ticks-boxplot.png",
        "learning-curves.png",
        "trajectory-crill-mlp.png",
        "trajectory-me.png",
    ] {
        let p = r.join(f);
        assert!(p.exists(), "{} written", p.display());
    }
    let png = std::fs::read(r.join("ticks-boxplot.png")).expect("png");
    assert_eq!(&png[1..4], b"PNG");
    let md = std::fs::read_to_string(r.join("report.md")).expect("md");
    for needle in [
        "Table 6",
        "Welch",
        "Reproduction, honestly",
        "MERGe v1",
        "stuck",
    ] {
        assert!(md.contains(needle), "report.md mentions {needle}");
    }
    let csv = std::fs::read_to_string(r.join("runs.csv")).expect("csv");
    assert_eq!(csv.lines().count(), 1 + 4 * 2, "header + one row per run");

    let mut shards = Vec::new();
    for i in 0..2 {
        let p = d.join(format!("s{i}.json"));
        let out = host_sim()
            .args([
                "experiment",
                "merge",
                "--runs",
                "2",
                "--tick-limit",
                "250",
                "--quiet",
            ])
            .args(["--shard", &format!("{i}/2"), "--json"])
            .arg(&p)
            .output()
            .expect("runs");
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        shards.push(p);
    }
    let merged = d.join("merged.json");
    let out = host_sim()
        .arg("merge-results")
        .args(&shards)
        .arg("--json")
        .arg(&merged)
        .output()
        .expect("runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(
        std::fs::read_to_string(&merged).expect("merged"),
        std::fs::read_to_string(&whole).expect("whole"),
        "merged shards equal the unsharded run"
    );
    // a lone shard is refused
    let out = host_sim()
        .arg("merge-results")
        .arg(&shards[0])
        .output()
        .expect("runs");
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("missing"));
}

#[test]
fn experiment_meeden_reports_learning_curves() {
    let dir = tmp("meeden");
    let d = dir.path();
    let out = host_sim()
        .args([
            "experiment",
            "meeden",
            "--runs",
            "2",
            "--tick-limit",
            "600",
            "--quiet",
            "--out",
        ])
        .arg(d)
        .args(["--json", "-"])
        .output()
        .expect("runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert_eq!(v["experiment"], "meeden");
    assert!(
        v["optimal_ticks"].is_null(),
        "an open-light world has no optimum"
    );
    let vs = v["variants"].as_array().expect("variants");
    assert_eq!(vs[0]["name"], "meeden");
    assert_eq!(vs[0]["reward_curve"][0].as_array().map(Vec::len), Some(6));
    assert!(d.join("learning-curves.png").exists());
    assert!(d.join("report.md").exists());
}
