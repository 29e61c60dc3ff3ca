//! Issue 15's bounds, as the real binary: host memory flat in the tick count, every
//! input bounded with a clear error, output paths checked before any run, shards
//! merged by world content, and a controller that does not fit the world's robot
//! refused before the run.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn host_sim() -> Command {
    Command::new(env!("CARGO_BIN_EXE_host-sim"))
}

fn tmp(name: &str) -> tempfile::TempDir {
    tempfile::Builder::new()
        .prefix(&format!("bounds-{name}-"))
        .tempdir()
        .expect("tmp dir")
}

/// Runs `args`, which must fail within `within` with a message containing every one
/// of `want`; returns stderr.
fn fails_fast(args: &[&str], within: Duration, want: &[&str]) -> String {
    let t = Instant::now();
    let out = host_sim().args(args).output().expect("runs");
    let took = t.elapsed();
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(!out.status.success(), "{args:?} succeeded: {err}");
    assert!(took < within, "{args:?} took {took:?} to fail: {err}");
    for w in want {
        assert!(err.contains(w), "{args:?}: `{w}` not in: {err}");
    }
    err
}

fn succeeds(args: &[&str]) -> Output {
    let out = host_sim().args(args).output().expect("runs");
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// The built-in `crill-lights` world text with `edit` applied to it.
fn crill_lights_with(edit: impl Fn(&str) -> Option<String>) -> String {
    let out = succeeds(&["world", "show", "crill-lights"]);
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .filter_map(edit)
        .map(|l| l + "\n")
        .collect()
}

/// crill-lights as an open-lights world: a crill experiment's goal (the last light
/// of the sequence) can never be met there, so every run goes to its tick limit.
fn write_open_world(dir: &Path) -> PathBuf {
    let text = crill_lights_with(|l| match l {
        "task sequence" => Some("task open".into()),
        l if l.starts_with("max_ticks") => None,
        l => Some(l.to_string()),
    });
    let p = dir.join("open.world");
    std::fs::write(&p, text).expect("write world");
    p
}

/// Peak resident set (KiB) of a child run to completion: its `VmHWM`, read from
/// `/proc/PID/status` every 20 ms until it exits. (Not `wait4`'s `ru_maxrss`: that
/// counts the process from the fork on, when it is still a copy of this test
/// binary, whose size depends on the tests running beside it.)
fn peak_rss_kib(args: &[&str]) -> u64 {
    let mut child = host_sim()
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::inherit())
        .spawn()
        .expect("spawn");
    let status_file = format!("/proc/{}/status", child.id());
    let mut peak = 0u64;
    let t = Instant::now();
    loop {
        if let Ok(text) = std::fs::read_to_string(&status_file)
            && let Some(kib) = text
                .lines()
                .find_map(|l| l.strip_prefix("VmHWM:"))
                .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<u64>().ok())
        {
            peak = peak.max(kib);
        }
        if let Some(st) = child.try_wait().expect("try_wait") {
            assert!(st.success(), "{args:?}: {st}");
            break;
        }
        assert!(
            t.elapsed() < Duration::from_secs(300),
            "{args:?} still running after 300 s"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    assert!(peak > 0, "no VmHWM read for {args:?}");
    peak
}

/// Before the fix the driver kept ~7 bytes per tick (2.2 M ticks more: ~15 MB more);
/// now a run keeps only summaries (its learning curve grows by 8 bytes per 250 ticks).
#[test]
fn host_memory_is_flat_in_the_tick_count() {
    let d = tmp("memory");
    let world = write_open_world(d.path());
    let w = world.to_str().expect("utf-8 path");
    let rss = |ticks: &str| {
        peak_rss_kib(&[
            "experiment",
            "crill",
            "--world",
            w,
            "--variants",
            "crill-mlp",
            "--runs",
            "1",
            "--jobs",
            "1",
            "--quiet",
            "--tick-limit",
            ticks,
            "--json",
            "/dev/null",
        ])
    };
    let short = rss("300000");
    let long = rss("2500000");
    eprintln!("peak RSS: 300,000 ticks {short} KiB, 2,500,000 ticks {long} KiB");
    assert!(
        long.saturating_sub(short) < 4 * 1024,
        "peak RSS grew by {} KiB over 2.2 M more ticks ({short} → {long} KiB)",
        long.saturating_sub(short)
    );
}

#[test]
fn every_numeric_option_has_a_bound() {
    let s = Duration::from_secs(5);
    fails_fast(
        &["experiment", "crill", "--runs", "100000000"],
        s,
        &["--runs", "100000000", "1..=100000"],
    );
    fails_fast(&["experiment", "crill", "--runs", "0"], s, &["--runs"]);
    fails_fast(
        &["experiment", "crill", "--tick-limit", "2000000000"],
        s,
        &["--tick-limit", "1..=1000000000"],
    );
    fails_fast(
        &["experiment", "crill", "--jobs", "100000"],
        s,
        &["--jobs", "1..=256"],
    );
    fails_fast(
        &["experiment", "crill", "--checkpoint-every", "0"],
        s,
        &["--checkpoint-every"],
    );
    fails_fast(
        &["experiment", "delayed-1", "--seeds", "4000000000"],
        s,
        &["--seeds"],
    );
}

#[test]
fn a_report_too_large_to_hold_is_refused_before_the_runs() {
    fails_fast(
        &[
            "experiment",
            "merge",
            "--runs",
            "100000",
            "--tick-limit",
            "1000000000",
        ],
        Duration::from_secs(5),
        &["learning-curve buckets", "20000000", "--tick-limit"],
    );
}

#[test]
fn world_files_are_read_with_a_cap() {
    for args in [
        &["world", "check", "/dev/zero"][..],
        &["experiment", "crill", "--world", "/dev/zero"][..],
    ] {
        fails_fast(
            args,
            Duration::from_secs(5),
            &["/dev/zero", "larger than 8 MiB", "world file"],
        );
    }
}

#[test]
fn objects_and_vertices_per_world_are_bounded() {
    let d = tmp("vertices");
    let head = "size 1000 1000\nrobot absolute\nradius 6\nstart 20 20\nsensor bump 0\n\
                light 980 980 1\n";
    let circle = |n: usize| {
        let pts: Vec<String> = (0..n)
            .map(|k| {
                let a = k as f64 / n as f64 * std::f64::consts::TAU;
                format!(
                    "{:.4} {:.4}",
                    500.0 + 300.0 * a.cos(),
                    500.0 + 300.0 * a.sin()
                )
            })
            .collect();
        format!("polygon br {}\n", pts.join(" "))
    };
    // 200,000 vertices: refused at once (quadratic before: 460 s)
    let big = d.path().join("big.world");
    std::fs::write(&big, format!("{head}{}", circle(200_000))).unwrap();
    fails_fast(
        &["world", "check", "--no-optimum", big.to_str().unwrap()],
        Duration::from_secs(10),
        &["a polygon of 200000 vertices (at most 10000)"],
    );
    // at the bound: accepted, and quickly (grid check)
    let ok = d.path().join("ok.world");
    std::fs::write(&ok, format!("{head}{}", circle(10_000))).unwrap();
    let t = Instant::now();
    succeeds(&["world", "check", "--no-optimum", ok.to_str().unwrap()]);
    assert!(t.elapsed() < Duration::from_secs(10), "{:?}", t.elapsed());
    // too many objects
    let many = d.path().join("many.world");
    let walls: String = (0..10_001)
        .map(|i| format!("wall {} 100 {} 110 b\n", 100 + i % 800, 100 + i % 800))
        .collect();
    std::fs::write(&many, format!("{head}{walls}")).unwrap();
    fails_fast(
        &["world", "check", "--no-optimum", many.to_str().unwrap()],
        Duration::from_secs(10),
        &["too many objects: 10001 (at most 10000 per world)"],
    );
}

#[test]
fn merge_results_refuses_what_is_not_a_report_at_once() {
    fails_fast(
        &["merge-results", "/dev/zero"],
        Duration::from_secs(5),
        &["/dev/zero", "not an experiment report"],
    );
}

#[test]
fn output_paths_are_checked_before_the_runs() {
    let d = tmp("outputs");
    let world = write_open_world(d.path());
    // a run that would take minutes: a check after it would not fail fast
    let long = |extra: &[&str]| -> Vec<String> {
        let mut a: Vec<String> = [
            "experiment",
            "crill",
            "--world",
            world.to_str().unwrap(),
            "--runs",
            "1",
            "--variants",
            "crill-mlp",
            "--tick-limit",
            "100000000",
            "--quiet",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        a.extend(extra.iter().map(|s| s.to_string()));
        a
    };
    let quick = Duration::from_secs(10);
    let run = |extra: &[&str], want: &[&str]| {
        let a = long(extra);
        let a: Vec<&str> = a.iter().map(String::as_str).collect();
        fails_fast(&a, quick, want)
    };
    run(
        &["--json", "/dev/full"],
        &["--json /dev/full", "takes no data"],
    );
    let missing = d.path().join("no/such/dir/r.json");
    run(
        &["--json", missing.to_str().unwrap()],
        &["--json", "No such file or directory"],
    );
    let file = d.path().join("a-file");
    std::fs::write(&file, "x").unwrap();
    run(
        &["--out", file.to_str().unwrap()],
        &["--out", "not a directory"],
    );
    let under_file = file.join("sub");
    run(
        &["--out", under_file.to_str().unwrap()],
        &["--out", "cannot create the directory"],
    );
    // a directory that takes no files: mode bits for a user; as root (whom mode bits
    // do not stop) /proc, where no one can create files
    let ro = d.path().join("read-only");
    std::fs::create_dir(&ro).unwrap();
    std::fs::set_permissions(&ro, std::os::unix::fs::PermissionsExt::from_mode(0o555)).unwrap();
    // SAFETY: geteuid has no preconditions.
    let root = unsafe { libc::geteuid() } == 0;
    let target = if root {
        eprintln!("running as root: mode 0555 does not stop root; checking /proc instead");
        PathBuf::from("/proc/host-sim-bounds-test")
    } else {
        ro.join("out")
    };
    run(&["--out", target.to_str().unwrap()], &["--out"]);
    run(
        &["--json", target.join("r.json").to_str().unwrap()],
        &["--json"],
    );
    // a missing --out directory (and its parents) is created, and used
    let fresh = d.path().join("new/out");
    succeeds(&[
        "experiment",
        "crill",
        "--runs",
        "1",
        "--variants",
        "crill-mlp",
        "--tick-limit",
        "200",
        "--quiet",
        "--out",
        fresh.to_str().unwrap(),
    ]);
    assert!(fresh.join("report.json").is_file());
}

#[test]
fn shards_merge_by_world_content_not_path() {
    let d = tmp("merge");
    let world_text = crill_lights_with(|l| Some(l.to_string()));
    let wf = d.path().join("w.world");
    std::fs::write(&wf, &world_text).unwrap();
    let shard = |i: &str, world: &str, dir: &Path, json: &str| {
        let out = host_sim()
            .current_dir(dir)
            .args([
                "experiment",
                "crill",
                "--variants",
                "crill-mlp",
                "--runs",
                "2",
                "--tick-limit",
                "300",
                "--quiet",
                "--shard",
                i,
                "--world",
                world,
                "--json",
                json,
            ])
            .output()
            .expect("runs");
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    };
    let abs = wf.to_str().unwrap();
    shard("0/2", abs, d.path(), "s0.json");
    shard("1/2", "w.world", d.path(), "s1.json");
    let s0 = d.path().join("s0.json");
    let s1 = d.path().join("s1.json");
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&s0).unwrap()).unwrap();
    let hash = v["world_hash"].as_str().expect("world_hash").to_string();
    assert!(hash.starts_with("fnv1a128:"), "{hash}");
    let merged = succeeds(&[
        "merge-results",
        s0.to_str().unwrap(),
        s1.to_str().unwrap(),
        "--json",
        "-",
    ]);
    let m: serde_json::Value = serde_json::from_slice(&merged.stdout).unwrap();
    assert_eq!(m["variants"][0]["runs"], 2);
    assert_eq!(m["world_hash"], hash.as_str());
    // the world file changes between the shards: refused, naming both hashes
    std::fs::write(
        &wf,
        world_text.replace("light 300 200  5", "light 301 200  5"),
    )
    .unwrap();
    shard("1/2", "w.world", d.path(), "s1c.json");
    let s1c = d.path().join("s1c.json");
    let c: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&s1c).unwrap()).unwrap();
    let other = c["world_hash"].as_str().unwrap().to_string();
    assert_ne!(other, hash, "the edit changes the hash");
    fails_fast(
        &["merge-results", s0.to_str().unwrap(), s1c.to_str().unwrap()],
        Duration::from_secs(10),
        &["world differs", &hash, &other],
    );
}

#[test]
fn a_controller_that_does_not_fit_the_robot_is_refused_before_the_run() {
    let d = tmp("layout");
    let two_lights = d.path().join("two-lights.world");
    std::fs::write(
        &two_lights,
        crill_lights_with(|l| {
            (!l.starts_with("sensor light") || l.ends_with(" 0") || l.ends_with("-90"))
                .then(|| l.to_string())
        }),
    )
    .unwrap();
    let no_range = d.path().join("no-range.world");
    std::fs::write(
        &no_range,
        crill_lights_with(|l| (!l.starts_with("sensor range")).then(|| l.to_string())),
    )
    .unwrap();
    let s = Duration::from_secs(10);
    let tl = two_lights.to_str().unwrap();
    let err = fails_fast(
        &[
            "experiment",
            "crill",
            "--world",
            tl,
            "--runs",
            "1",
            "--quiet",
        ],
        s,
        &["light sensors: expected 4, found 2", "crill-mlp"],
    );
    assert!(!err.contains("bad-frame"), "{err}");
    fails_fast(
        &[
            "experiment",
            "merge",
            "--world",
            no_range.to_str().unwrap(),
            "--runs",
            "1",
            "--quiet",
        ],
        s,
        &["range finders: expected 4, found 0"],
    );
    fails_fast(
        &[
            "view",
            "--world",
            tl,
            "--controller",
            "crill-mlp",
            "--headless",
            "--frames",
            "1",
        ],
        s,
        &["light sensors: expected 4, found 2"],
    );
}

/// `1000000` as `1,000,000`.
fn grouped(n: u64) -> String {
    let s = n.to_string();
    let mut out = String::new();
    for (i, c) in s.chars().enumerate() {
        if i > 0 && (s.len() - i).is_multiple_of(3) {
            out.push(',');
        }
        out.push(c);
    }
    out
}

#[test]
fn the_bounds_tables_quote_the_code() {
    use host_sim::limits::*;
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let exp = std::fs::read_to_string(root.join("docs/EXPERIMENTS.md")).unwrap();
    let world = std::fs::read_to_string(root.join("docs/WORLD-FORMAT.md")).unwrap();
    let row = |doc: &str, start: &str| -> String {
        doc.lines()
            .find(|l| l.starts_with(start))
            .unwrap_or_else(|| panic!("no row starting {start}"))
            .to_string()
    };
    for (start, n) in [
        ("| `--runs`", u64::from(MAX_RUNS)),
        ("| `--tick-limit`", u64::from(MAX_TICK_LIMIT)),
        ("| `--jobs`", MAX_JOBS),
        ("| `--checkpoint-every`", u64::from(MAX_CHECKPOINT_EVERY)),
        ("| `--seeds`", u64::from(MAX_RUNS)),
        ("| learning-curve buckets", MAX_REPORT_BUCKETS),
        ("| objects per world", MAX_OBJECTS as u64),
        ("| vertices of one polygon", MAX_POLYGON_VERTICES as u64),
        ("| vertices per world", MAX_WORLD_VERTICES as u64),
    ] {
        let r = row(&exp, start);
        assert!(
            r.contains(&grouped(n)),
            "docs/EXPERIMENTS.md: {r} (code: {n})"
        );
    }
    for (start, bytes) in [
        ("| world file", MAX_WORLD_FILE_BYTES),
        ("| result file given", MAX_REPORT_FILE_BYTES),
        ("| trace file", MAX_TRACE_FILE_BYTES),
    ] {
        let r = row(&exp, start);
        assert!(r.contains(&bytes_text(bytes)), "docs/EXPERIMENTS.md: {r}");
    }
    for (start, text) in [
        ("| world file", bytes_text(MAX_WORLD_FILE_BYTES)),
        ("| objects", grouped(MAX_OBJECTS as u64)),
        (
            "| vertices of one polygon",
            grouped(MAX_POLYGON_VERTICES as u64),
        ),
        (
            "| vertices of all objects",
            grouped(MAX_WORLD_VERTICES as u64),
        ),
    ] {
        let r = row(&world, start);
        assert!(r.contains(&text), "docs/WORLD-FORMAT.md: {r}");
    }
}
