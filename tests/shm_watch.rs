//! Runs a watcher can find, with real processes: `host-sim runs` lists a live shm
//! experiment (name, pid, controller, a rising tick) and forgets it when it ends;
//! `--wait-for-watcher` holds a run before its first tick until `host-sim watch` (or
//! the Python watcher, examples/watch.py, when python3 with iceoryx2 is available)
//! subscribes, and the run's results do not change; the samples a watcher decodes are
//! the run's own trajectory, bit for bit; an shm experiment starts no probe firmware;
//! nothing of a run is left behind.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

use host_sim::link::watch::{RunEntry, live_runs};
use host_sim::link::{self, InProc};
use integration_tests::{firmware_bin, host_sim_bin, spec};
use integration_tests::{stderr_of, wait_exit};
use protocol_shm::LinkConfig;

/// `host-sim --firmware F experiment merge --runs 1 --variants V --transport shm …`.
fn experiment(variant: &str, ticks: u32, extra: &[&str], json: &Path) -> Child {
    Command::new(host_sim_bin())
        .arg("--firmware")
        .arg(firmware_bin())
        .args([
            "experiment",
            "merge",
            "--runs",
            "1",
            "--jobs",
            "1",
            "--variants",
        ])
        .arg(variant)
        .args(["--transport", "shm", "--quiet", "--tick-limit"])
        .arg(ticks.to_string())
        .args(extra)
        .arg("--json")
        .arg(json)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start host-sim experiment")
}

/// The live run of host process `pid` satisfying `ok`, waiting for it up to `limit`.
fn run_of(pid: u32, limit: Duration, what: &str, ok: impl Fn(&RunEntry) -> bool) -> RunEntry {
    let start = Instant::now();
    loop {
        if let Some(e) = live_runs().into_iter().find(|e| e.pid == pid && ok(e)) {
            return e;
        }
        assert!(
            start.elapsed() < limit,
            "{what}: no such live run of pid {pid} within {limit:?}; live: {:?}",
            live_runs()
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Nothing of run `e`'s telemetry domain is left: no registry, no root, no segment.
fn assert_gone(e: &RunEntry) {
    assert!(
        live_runs().iter().all(|r| r.run != e.run),
        "run {} still listed after its host exited",
        e.run
    );
    let left = protocol_shm::run_resources(&LinkConfig::new(e.run.clone()));
    assert!(left.is_empty(), "run {} left {left:?}", e.run);
    assert!(!Path::new(&e.root).exists(), "root {} left", e.root);
}

/// Reference per-tick poses of run 0 of `variant` (in-process, the same run).
fn poses(variant: &str, ticks: u32) -> Vec<(u32, f64, f64, f64)> {
    let (spec, opts) = spec("merge", variant, 0, ticks);
    let r = link::run(&mut InProc::new(), &spec, &opts).expect("in-process run");
    r.trajectory
        .expect("trajectory")
        .iter()
        .map(|p| (p.tick, p.x, p.y, p.heading))
        .collect()
}

/// Checks decoded JSON samples (`{"tick", "x", "y", "heading_deg", …}` per line)
/// against the run's own trajectory, bit for bit; returns how many were checked.
fn assert_samples_are_the_run(lines: &str, variant: &str, ticks: u32, from_tick_1: bool) -> usize {
    let want = poses(variant, ticks);
    let mut n = 0;
    let mut last = 0;
    for line in lines.lines().filter(|l| l.starts_with('{')) {
        let v: serde_json::Value = serde_json::from_str(line).expect("a JSON sample");
        let tick = u32::try_from(v["tick"].as_u64().expect("tick")).expect("u32 tick");
        // A held run publishes tick 1 only once the watcher is connected, but the run
        // never waits for a slow watcher: one that reads later than WATCH_BUFFER samples
        // loses the oldest (docs/SHM.md). On a loaded machine that happens (seen: the
        // first sample read was tick 94), so the first tick is reported, not asserted;
        // the hold itself is asserted by the caller (tick 0 while waiting).
        if n == 0 && from_tick_1 && tick != 1 {
            eprintln!("the watcher fell behind: its first sample is tick {tick}");
        }
        assert!(tick > last, "ticks out of order: {tick} after {last}");
        last = tick;
        let (t, x, y, h) = want[tick as usize];
        assert_eq!(t, tick);
        let got = |k: &str| v[k].as_f64().expect(k).to_bits();
        assert_eq!(
            (got("x"), got("y"), got("heading_deg")),
            (x.to_bits(), y.to_bits(), h.to_bits()),
            "tick {tick}: the watcher's pose is not the run's"
        );
        n += 1;
    }
    n
}

/// The report of a run without anything attached, for comparison.
fn reference_report(variant: &str, ticks: u32, dir: &Path) -> Vec<u8> {
    let json = dir.join("reference.json");
    let mut c = experiment(variant, ticks, &[], &json);
    let st = wait_exit(&mut c, Duration::from_secs(120), "reference run");
    assert!(st.success(), "reference run failed: {}", stderr_of(&mut c));
    std::fs::read(json).expect("reference report")
}

#[test]
fn runs_lists_a_live_shm_experiment_with_its_controller_and_a_rising_tick_then_forgets_it() {
    let tmp = tempfile::tempdir().expect("tmp");
    // No learning: the run goes on to its tick limit (several seconds).
    let mut host = experiment(
        "merge-v2",
        300_000,
        &["--set", "eta_reward=0", "--set", "eta_punish=0"],
        &tmp.path().join("r.json"),
    );
    let pid = host.id();
    let first = run_of(pid, Duration::from_secs(60), "ticking", |e| e.tick > 0);
    assert_eq!(first.controller.as_deref(), Some("merge-v2"));
    assert_eq!(first.state, "running");
    assert!(first.firmware_pid.is_some(), "{first:?}");
    assert_eq!(first.telemetry_service, format!("{}/telemetry", first.run));
    assert_eq!(first.attach, format!("host-sim watch {}", first.run));
    let later = run_of(pid, Duration::from_secs(60), "tick rises", |e| {
        e.tick > first.tick
    });
    assert_eq!(later.run, first.run);
    // The CLI lists it too, as a table and as JSON.
    let out = Command::new(host_sim_bin())
        .arg("runs")
        .output()
        .expect("host-sim runs");
    let table = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success());
    let row = table
        .lines()
        .find(|l| l.starts_with(&first.run))
        .unwrap_or_else(|| panic!("{} not in the table:\n{table}", first.run));
    assert!(
        row.contains("merge-v2") && row.contains(&pid.to_string()),
        "{row}"
    );
    assert!(
        table.contains(&format!("host-sim watch {}", first.run)),
        "{table}"
    );
    assert!(table.contains(&first.prefix), "{table}");
    let out = Command::new(host_sim_bin())
        .args(["runs", "--json"])
        .output()
        .expect("host-sim runs --json");
    let listed: Vec<RunEntry> = serde_json::from_slice(&out.stdout).expect("runs --json");
    let mine = listed.iter().find(|e| e.run == first.run).expect("listed");
    assert!(mine.tick >= later.tick, "{} < {}", mine.tick, later.tick);
    let st = wait_exit(&mut host, Duration::from_secs(300), "the experiment");
    assert!(st.success(), "{}", stderr_of(&mut host));
    assert_gone(&first);
}

#[test]
fn a_sigkilled_hosts_run_is_not_listed() {
    let tmp = tempfile::tempdir().expect("tmp");
    let mut host = experiment(
        "me",
        300_000,
        &["--set", "eta_reward=0", "--set", "eta_punish=0"],
        &tmp.path().join("r.json"),
    );
    let pid = host.id();
    let e = run_of(pid, Duration::from_secs(60), "ticking", |e| e.tick > 0);
    host.kill().expect("SIGKILL");
    let _ = host.wait();
    assert!(
        Path::new(&e.root).join("crill-run.json").exists(),
        "the registry of a killed host is still there (nothing removed it)"
    );
    assert!(
        live_runs().iter().all(|r| r.run != e.run),
        "a dead host's run is listed"
    );
    // Tidy up what the killed host left (its firmware exits once it sees the host gone).
    let fw = e.firmware_pid.expect("firmware pid");
    let t = Instant::now();
    while !integration_tests::process_gone(fw) {
        assert!(
            t.elapsed() < Duration::from_secs(20),
            "firmware {fw} lives on"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    for cfg in [
        LinkConfig::new(e.run.clone()),
        LinkConfig::new(e.link_run.clone()),
    ] {
        let _ = std::fs::remove_file(cfg.iceoryx2_root().join("crill-run.json"));
        let _ = protocol_shm::cleanup_stale(&cfg);
    }
}

#[test]
fn wait_for_watcher_holds_the_run_until_host_sim_watch_subscribes_and_changes_nothing() {
    let tmp = tempfile::tempdir().expect("tmp");
    let reference = reference_report("crill-mlp", 1500, tmp.path());
    let json = tmp.path().join("held.json");
    let mut host = experiment("crill-mlp", 1500, &["--wait-for-watcher"], &json);
    let pid = host.id();
    let e = run_of(pid, Duration::from_secs(60), "waiting", |e| {
        e.state == "waiting-for-watcher"
    });
    assert_eq!(
        e.controller.as_deref(),
        Some("crill-mlp"),
        "held after Hello"
    );
    std::thread::sleep(Duration::from_millis(800));
    let still = run_of(pid, Duration::from_secs(5), "still waiting", |_| true);
    assert_eq!(
        (still.state.as_str(), still.tick),
        ("waiting-for-watcher", 0),
        "the run did not hold"
    );
    assert!(host.try_wait().expect("try_wait").is_none(), "host exited");
    let watch: Output = Command::new(host_sim_bin())
        .args(["watch", &e.run, "--samples", "40", "--json"])
        .output()
        .expect("host-sim watch");
    assert!(
        watch.status.success(),
        "{}",
        String::from_utf8_lossy(&watch.stderr)
    );
    let st = wait_exit(&mut host, Duration::from_secs(120), "the held run");
    let err = stderr_of(&mut host);
    assert!(st.success(), "{err}");
    assert!(
        err.contains(&format!("run {} ", e.run))
            && err.contains(&format!("host-sim watch {}", e.run)),
        "the wait does not say what to attach to: {err}"
    );
    assert!(err.contains("a watcher attached"), "{err}");
    let n = assert_samples_are_the_run(
        &String::from_utf8_lossy(&watch.stdout),
        "crill-mlp",
        1500,
        true,
    );
    assert_eq!(n, 40);
    assert_eq!(
        std::fs::read(&json).expect("held report"),
        reference,
        "holding for a watcher changed the results"
    );
    assert_gone(&e);
}

#[test]
fn wait_for_watcher_with_a_timeout_runs_on_without_one_in_the_viewer() {
    let tmp = tempfile::tempdir().expect("tmp");
    let png = tmp.path().join("v.png");
    let t = Instant::now();
    let out = Command::new(host_sim_bin())
        .arg("--firmware")
        .arg(firmware_bin())
        .args(["view", "--transport", "shm", "--wait-for-watcher"])
        .args(["--watcher-timeout", "0.5", "--ticks", "50", "--screenshot"])
        .arg(&png)
        .output()
        .expect("host-sim view");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(
        err.contains("waits for a watcher (for up to 0.5 s)"),
        "{err}"
    );
    assert!(
        err.contains("no watcher attached; running without one"),
        "{err}"
    );
    assert!(t.elapsed() >= Duration::from_millis(500), "did not wait");
    assert!(png.is_file());
}

#[test]
fn wait_for_watcher_is_refused_without_the_shm_transport() {
    let out = Command::new(host_sim_bin())
        .args(["experiment", "merge", "--runs", "1", "--wait-for-watcher"])
        .output()
        .expect("host-sim");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("--wait-for-watcher needs --transport shm"),
        "{err}"
    );
    let out = Command::new(host_sim_bin())
        .args(["watch", "no-such-run", "--wait", "0"])
        .output()
        .expect("host-sim watch");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(err.contains("no live run named no-such-run"), "{err}");
}

/// A python3 that imports iceoryx2: `$CRILL_PYTHON`, else `python3`; `Err` says why not.
fn python_with_iceoryx2() -> Result<PathBuf, String> {
    let py =
        std::env::var_os("CRILL_PYTHON").map_or_else(|| PathBuf::from("python3"), PathBuf::from);
    match Command::new(&py)
        .args(["-c", "import iceoryx2"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
    {
        Ok(s) if s.success() => Ok(py),
        Ok(_) => Err(format!(
            "{} cannot import iceoryx2 (pip install iceoryx2==0.10.0, or set CRILL_PYTHON)",
            py.display()
        )),
        Err(e) => Err(format!("no {} ({e})", py.display())),
    }
}

#[test]
fn python_watcher_decodes_a_held_runs_telemetry_as_the_runs_own_poses() {
    let py = match python_with_iceoryx2() {
        Ok(p) => p,
        Err(why) => {
            eprintln!("SKIPPED python_watcher_decodes_a_held_runs_telemetry: {why}");
            return;
        }
    };
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/watch.py");
    let tmp = tempfile::tempdir().expect("tmp");
    let mut host = experiment(
        "merge-v2",
        1200,
        &["--wait-for-watcher"],
        &tmp.path().join("held.json"),
    );
    let e = run_of(host.id(), Duration::from_secs(60), "waiting", |e| {
        e.state == "waiting-for-watcher"
    });
    let out = Command::new(&py)
        .arg(&script)
        .args([&e.run, "--samples", "60", "--json", "--wait", "30"])
        .output()
        .expect("run examples/watch.py");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "watch.py failed: {err}");
    let st = wait_exit(&mut host, Duration::from_secs(120), "the held run");
    assert!(st.success(), "{}", stderr_of(&mut host));
    let n = assert_samples_are_the_run(
        &String::from_utf8_lossy(&out.stdout),
        "merge-v2",
        1200,
        true,
    );
    assert_eq!(n, 60, "{err}");
    assert_gone(&e);
}

#[test]
fn an_shm_experiment_of_two_runs_starts_exactly_two_firmware_processes() {
    let tmp = tempfile::tempdir().expect("tmp");
    let log = tmp.path().join("starts.log");
    let wrapper = tmp.path().join("firmware-logged");
    std::fs::write(
        &wrapper,
        format!(
            "#!/bin/sh\necho started >> '{}'\nexec '{}' \"$@\"\n",
            log.display(),
            firmware_bin().display()
        ),
    )
    .expect("write wrapper");
    let mut perm = std::fs::metadata(&wrapper).expect("wrapper").permissions();
    std::os::unix::fs::PermissionsExt::set_mode(&mut perm, 0o755);
    std::fs::set_permissions(&wrapper, perm).expect("chmod wrapper");
    let out = Command::new(host_sim_bin())
        .arg("--firmware")
        .arg(&wrapper)
        .args([
            "experiment",
            "merge",
            "--runs",
            "2",
            "--variants",
            "crill-mlp",
        ])
        .args([
            "--tick-limit",
            "200",
            "--transport",
            "shm",
            "--quiet",
            "--json",
            "-",
        ])
        .output()
        .expect("host-sim experiment");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let starts = std::fs::read_to_string(&log).expect("start log");
    assert_eq!(
        starts.lines().count(),
        2,
        "a 2-run shm experiment started {} firmware processes (a start-up probe?)",
        starts.lines().count()
    );
}

#[test]
fn an_shm_experiment_of_one_run_costs_no_more_than_its_run_and_firmware_start() {
    firmware_bin();
    let v = host_sim::bench::one_run_figures().expect("one-run figures");
    let overhead = v["overhead_s"].as_f64().expect("overhead_s");
    // The start-up probe this guards against cost 0.5–0.65 s (it was killed after a
    // 0.5 s grace); a loaded 2-core machine adds noise.
    assert!(
        overhead < 0.4,
        "an shm experiment of one run costs {overhead:.3} s more than its parts: {v}"
    );
}

#[test]
fn a_missing_firmware_fails_the_shm_experiment_at_once_with_the_runners_message() {
    let t = Instant::now();
    let out = Command::new(host_sim_bin())
        .args(["--firmware", "/nonexistent/firmware"])
        .args([
            "experiment",
            "merge",
            "--runs",
            "3",
            "--transport",
            "shm",
            "--quiet",
        ])
        .output()
        .expect("host-sim");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("the firmware runner /nonexistent/firmware does not exist"),
        "{err}"
    );
    assert!(
        t.elapsed() < Duration::from_secs(10),
        "took {:?}",
        t.elapsed()
    );
}
