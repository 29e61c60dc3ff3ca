//! `host-sim experiment noise` as the real binary: a small real sweep's JSON shape,
//! its clean point equal to `experiment merge`, shards that merge byte for byte into
//! the unsharded report, the `--out` directory, and bad options refused.

use std::process::Command;

fn host_sim() -> Command {
    Command::new(env!("CARGO_BIN_EXE_host-sim"))
}

const SMALL: &[&str] = &[
    "experiment",
    "noise",
    "--runs",
    "2",
    "--variants",
    "crill-mlp,merge-v1",
    "--levels",
    "0,0.02",
    "--tick-limit",
    "2500",
    "--jobs",
    "2",
    "--quiet",
];

fn run(extra: &[&str]) -> String {
    let out = host_sim().args(SMALL).args(extra).output().expect("runs");
    assert!(
        out.status.success(),
        "{extra:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).expect("utf-8")
}

#[test]
fn a_small_noise_study_gives_every_point_the_experiment_fields_and_shards_merge_equal() {
    let text = run(&["--json", "-"]);
    let v: serde_json::Value = serde_json::from_str(&text).expect("stdout is JSON only");
    assert_eq!(v["experiment"], "noise");
    assert_eq!(v["optimal_ticks"], 687);
    let levels = v["levels"].as_array().expect("levels");
    let names: Vec<&str> = levels
        .iter()
        .map(|l| l["name"].as_str().expect("name"))
        .collect();
    assert_eq!(names, ["clean", "σ=0", "σ=0.02"]);
    assert_eq!(levels[0]["clean"], true);
    assert_eq!(levels[1]["bits"], 10);
    assert_eq!(levels[2]["models"]["light"]["sigma"], 0.02);
    assert_eq!(levels[2]["models"]["range"]["gain"], 0.1);
    let critics = v["critics"].as_array().expect("critics");
    assert!(critics.iter().any(|c| c[0] == "thesis"), "{critics:?}");
    let entries = v["entries"].as_array().expect("entries");
    assert_eq!(entries.len(), critics.len() * 3 * 2);
    for e in entries {
        for k in [
            "name",
            "critic",
            "level",
            "sigma",
            "bits",
            "gain",
            "runs",
            "successes",
            "mean_ticks",
            "sd_ticks",
            "ticks",
            "furthest_light",
            "run_seeds",
            "completed_pct",
            "x_optimum",
        ] {
            assert!(e.get(k).is_some(), "entry without `{k}`: {e}");
        }
        assert_eq!(e["runs"], 2);
        let succ = e["successes"].as_u64().expect("successes");
        assert_eq!(e["completed_pct"].as_f64(), Some(50.0 * succ as f64));
    }

    // the clean point with the thesis' critic is `experiment merge`'s run
    let out = host_sim()
        .args([
            "experiment",
            "merge",
            "--runs",
            "2",
            "--variants",
            "crill-mlp,merge-v1",
            "--tick-limit",
            "2500",
            "--jobs",
            "2",
            "--quiet",
            "--json",
            "-",
        ])
        .output()
        .expect("runs");
    let m: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON");
    for mv in m["variants"].as_array().expect("variants") {
        let e = entries
            .iter()
            .find(|e| e["critic"] == "thesis" && e["level"] == "clean" && e["name"] == mv["name"])
            .expect("clean thesis entry");
        for (k, val) in mv.as_object().expect("object") {
            assert_eq!(
                &e[k], val,
                "{}: `{k}` differs from experiment merge",
                mv["name"]
            );
        }
    }

    // shards rejoin byte for byte
    let dir = tempfile::tempdir().expect("tmp");
    let mut files = Vec::new();
    for i in 0..3 {
        let f = dir.path().join(format!("s{i}.json"));
        let fs = f.display().to_string();
        let _ = run(&["--shard", &format!("{i}/3"), "--json", &fs]);
        files.push(fs);
    }
    let out = host_sim()
        .arg("merge-results")
        .args(&files)
        .args(["--json", "-"])
        .output()
        .expect("merges");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(
        String::from_utf8_lossy(&out.stdout),
        text,
        "merged shards differ"
    );
    let out = host_sim()
        .arg("merge-results")
        .args(&files[..2])
        .args(["--json", "-"])
        .output()
        .expect("runs");
    assert!(!out.status.success(), "a missing shard is refused");
    assert!(String::from_utf8_lossy(&out.stderr).contains("missing"));
}

#[test]
fn the_noise_out_directory_has_the_report_the_csv_and_both_charts() {
    let dir = tempfile::tempdir().expect("tmp");
    let d = dir.path().join("noise");
    let table = run(&["--out", &d.display().to_string(), "--critics", "thesis"]);
    assert!(table.contains("| crill-mlp | thesis | clean |"), "{table}");
    for f in [
        "report.md",
        "runs.csv",
        "report.json",
        "noise-completion.png",
        "noise-optimum.png",
    ] {
        assert!(d.join(f).is_file(), "{f} missing");
    }
    let csv = std::fs::read_to_string(d.join("runs.csv")).expect("csv");
    let mut lines = csv.lines();
    assert!(
        lines
            .next()
            .expect("header")
            .starts_with("critic,level,sigma,experiment,variant")
    );
    assert_eq!(lines.count(), 3 * 2 * 2, "one row per run");
}

#[test]
fn bad_noise_options_are_refused_with_what_is_wrong() {
    for (args, words) in [
        (vec!["--levels", "0.3,-0.1"], "σ must be ≥ 0"),
        (vec!["--critics", "oracle"], "unknown critic `oracle`"),
        (vec!["--gain", "1.5"], "--gain: must be in [0, 1)"),
        (vec!["--bits", "20"], "--bits: must be in 1..=16"),
        (vec!["--set", "critic=thesis"], "use --critics"),
        (
            vec!["--set", "profile=board"],
            "--set profile=…: the noise study sets the critic",
        ),
    ] {
        let out = host_sim().args(SMALL).args(&args).output().expect("runs");
        assert!(!out.status.success(), "{args:?} accepted");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(words), "{args:?}: {err}");
    }
    let out = host_sim()
        .args(["experiment", "merge", "--levels", "0.1"])
        .output()
        .expect("runs");
    assert!(String::from_utf8_lossy(&out.stderr).contains("belong to `experiment noise`"));
}

/// `--json` / `--out` are checked before the sweep runs (issue 15): an unwritable
/// destination fails at once, naming it, and no run is made.
#[test]
fn noise_study_outputs_are_checked_before_any_run() {
    let dir = tempfile::tempdir().expect("tmp");
    let missing = dir.path().join("no-such-dir").join("noise.json");
    for dest in ["/dev/full".to_string(), missing.display().to_string()] {
        let o = host_sim()
            .args(["experiment", "noise", "--runs", "1", "--levels", "0.02"])
            .args(["--variants", "crill-mlp", "--json", &dest])
            .output()
            .expect("host-sim");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{dest}: {err}");
        assert!(err.contains(&dest), "{dest}: {err}");
        assert!(
            !err.contains("runs in"),
            "{dest}: the study ran first: {err}"
        );
    }
}
