//! Faults at every phase of an experiment over shared memory, with the real `host-sim`
//! and `firmware` binaries. The firmware's fault schedule (`CRILL_FIRMWARE_FAULT`, each
//! entry fired once across the experiment through `CRILL_FIRMWARE_FAULT_DIR`; see
//! docs/SHM.md "Faults at every phase") puts the fault at an exact phase: before the
//! firmware attaches, in the first `Hello`, mid-run, in a restore, in `Shutdown`,
//! between runs; SIGKILL, SIGHUP, SIGTERM, SIGSTOP (continued or not). Survivable faults
//! end with exit 0 and a report equal to the unfaulted one (restart counts aside);
//! the restart limit ends with an error naming the phase. The host itself gets
//! SIGTERM/SIGHUP (clean shutdown, a message saying what was lost, exit 128 + signal) or
//! SIGKILL (the next run removes what it left) while its firmware is held at a phase.
//! After every test nothing of its runs is left in `/dev/shm` or the run directories:
//! each test runs host-sim with its own `TMPDIR`, so the run roots live under it and
//! the run hashes seen there name the `/dev/shm` segments to look for.

use std::collections::BTreeSet;
use std::io::Read;
use std::ops::RangeInclusive;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

use integration_tests::{children_named, firmware_bin, host_sim_bin, signal};

/// What one host-sim run did.
struct Outcome {
    status: ExitStatus,
    stderr: String,
    json: Option<serde_json::Value>,
    /// Run hashes (root directory names) seen while it ran.
    hashes: BTreeSet<String>,
}

/// A host-sim experiment (2 runs of `me`, ≤ 500 ticks, checkpoints every 100) over
/// shared memory, in its own temp dir.
struct Exp {
    tmp: PathBuf,
    schedule: Option<String>,
    once: bool,
    env: Vec<(String, String)>,
}

impl Exp {
    fn new(tmp: &Path, schedule: Option<&str>) -> Exp {
        Exp {
            tmp: tmp.to_path_buf(),
            schedule: schedule.map(str::to_string),
            once: true,
            env: Vec::new(),
        }
    }

    fn spawn(&self) -> Child {
        let claims = self.tmp.join("claims");
        std::fs::create_dir_all(&claims).expect("claims dir");
        let mut c = Command::new(host_sim_bin());
        c.arg("--firmware")
            .arg(firmware_bin())
            .args([
                "experiment",
                "merge",
                "--runs",
                "2",
                "--jobs",
                "1",
                "--variants",
                "me",
                "--tick-limit",
                "500",
                "--checkpoint-every",
                "100",
                "--transport",
                "shm",
                "--quiet",
                "--json",
            ])
            .arg(self.tmp.join("out.json"))
            .env("TMPDIR", &self.tmp)
            .env_remove("CRILL_FIRMWARE_FAULT")
            .env_remove("CRILL_FIRMWARE_FAULT_DIR")
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::piped());
        if let Some(s) = &self.schedule {
            c.env("CRILL_FIRMWARE_FAULT", s);
            if self.once {
                c.env("CRILL_FIRMWARE_FAULT_DIR", &claims);
            }
        }
        for (k, v) in &self.env {
            c.env(k, v);
        }
        c.spawn().expect("spawn host-sim")
    }

    /// Runs to the end (capped), collecting the run hashes seen.
    fn run(&self) -> Outcome {
        let mut child = self.spawn();
        let mut hashes = BTreeSet::new();
        let status = watch(&mut child, &self.tmp, &mut hashes, |_| {});
        finish(child, status, &self.tmp, hashes)
    }
}

/// Polls `child` until it exits (cap 240 s), noting run hashes every 2 ms and calling
/// `tick` with its pid on each poll.
fn watch(
    child: &mut Child,
    tmp: &Path,
    hashes: &mut BTreeSet<String>,
    mut tick: impl FnMut(u32),
) -> ExitStatus {
    let start = Instant::now();
    loop {
        note_hashes(tmp, hashes);
        if let Some(st) = child.try_wait().expect("try_wait") {
            return st;
        }
        tick(child.id());
        if start.elapsed() > Duration::from_secs(240) {
            let _ = child.kill();
            let _ = child.wait();
            panic!("host-sim did not finish within 240 s");
        }
        std::thread::sleep(Duration::from_millis(2));
    }
}

fn finish(mut child: Child, status: ExitStatus, tmp: &Path, hashes: BTreeSet<String>) -> Outcome {
    let mut stderr = String::new();
    if let Some(mut e) = child.stderr.take() {
        let _ = e.read_to_string(&mut stderr);
    }
    let json = std::fs::read_to_string(tmp.join("out.json"))
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok());
    Outcome {
        status,
        stderr,
        json,
        hashes,
    }
}

fn roots_dir(tmp: &Path) -> PathBuf {
    tmp.join("crill-iox2")
}

fn note_hashes(tmp: &Path, hashes: &mut BTreeSet<String>) {
    if let Ok(it) = std::fs::read_dir(roots_dir(tmp)) {
        for e in it.flatten() {
            hashes.insert(e.file_name().to_string_lossy().into_owned());
        }
    }
}

/// What of runs `hashes` is left: run roots under `tmp`, segments in `/dev/shm`.
fn leftovers(tmp: &Path, hashes: &BTreeSet<String>) -> Vec<String> {
    let mut left = Vec::new();
    if let Ok(it) = std::fs::read_dir(roots_dir(tmp)) {
        for e in it.flatten() {
            left.push(e.path().display().to_string());
        }
    }
    if let Ok(it) = std::fs::read_dir("/dev/shm") {
        for e in it.flatten() {
            let n = e.file_name().to_string_lossy().into_owned();
            if hashes.iter().any(|h| n.starts_with(&format!("cr{h}_"))) {
                left.push(format!("/dev/shm/{n}"));
            }
        }
    }
    left
}

fn assert_clean(tmp: &Path, o: &Outcome, what: &str) {
    assert!(!o.hashes.is_empty(), "{what}: no run root was ever seen");
    let left = leftovers(tmp, &o.hashes);
    assert!(left.is_empty(), "{what}: left behind {left:?}");
}

/// The report without what a fault may change (restart counts, link counters).
fn normalized(v: &serde_json::Value) -> serde_json::Value {
    let mut v = v.clone();
    if let Some(vs) = v.get_mut("variants").and_then(|x| x.as_array_mut()) {
        for x in vs {
            if let Some(o) = x.as_object_mut() {
                o.remove("restarts");
                o.remove("link");
            }
        }
    }
    v
}

fn restarts(v: &serde_json::Value) -> Vec<u64> {
    v["variants"][0]["restarts"]
        .as_array()
        .expect("restarts")
        .iter()
        .map(|r| r.as_u64().expect("count"))
        .collect()
}

/// The unfaulted experiment's report (computed once per test binary).
fn clean_report() -> &'static serde_json::Value {
    static CLEAN: OnceLock<serde_json::Value> = OnceLock::new();
    CLEAN.get_or_init(|| {
        let tmp = tempfile::tempdir().expect("tmp");
        let o = Exp::new(tmp.path(), None).run();
        assert!(o.status.success(), "clean run failed: {}", o.stderr);
        assert_clean(tmp.path(), &o, "clean run");
        o.json.expect("clean report")
    })
}

/// Runs the experiment with `schedule` and checks: exit 0, the clean report, `faults`
/// restarts in all (a range where the experiment's start-up probe firmware, which
/// never gets a `Hello`, may take an `attach` entry), nothing left.
fn survives(schedule: &str, faults: RangeInclusive<u64>, env: &[(&str, &str)]) -> Outcome {
    let clean = clean_report();
    let tmp = tempfile::tempdir().expect("tmp");
    let mut e = Exp::new(tmp.path(), Some(schedule));
    e.env = env
        .iter()
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect();
    let o = e.run();
    assert!(
        o.status.success(),
        "{schedule}: exit {} stderr: {}",
        o.status,
        o.stderr
    );
    assert!(
        o.stderr.contains("fault schedule"),
        "{schedule}: the fault never fired: {}",
        o.stderr
    );
    let json = o.json.as_ref().expect("report");
    assert_eq!(
        normalized(json),
        normalized(clean),
        "{schedule}: the report differs from the unfaulted one"
    );
    assert!(
        faults.contains(&restarts(json).iter().sum::<u64>()),
        "{schedule}: restarts {:?}, expected {faults:?}; stderr: {}",
        restarts(json),
        o.stderr
    );
    assert_clean(tmp.path(), &o, schedule);
    o
}

#[test]
fn firmware_killed_before_it_attaches_is_restarted_and_the_report_is_unchanged() {
    // Two entries: the start-up probe firmware (if any) takes the first.
    survives("attach:kill,attach:kill", 1..=2, &[]);
}

#[test]
fn firmware_killed_during_the_first_hello_is_restarted_and_the_report_is_unchanged() {
    survives("hello:kill", 1..=1, &[]);
}

#[test]
fn firmware_hung_up_during_the_first_hello_is_restarted_and_the_report_is_unchanged() {
    survives("hello:hup", 1..=1, &[]);
}

#[test]
fn firmware_killed_mid_run_is_restored_from_its_checkpoint() {
    survives("tick:250:kill", 1..=1, &[]);
}

#[test]
fn firmware_terminated_mid_run_is_restored_from_its_checkpoint() {
    survives("tick:250:term", 1..=1, &[]);
}

#[test]
fn firmware_killed_during_a_restore_is_restarted_again() {
    survives("tick:250:kill,restore:kill", 2..=2, &[]);
}

#[test]
fn firmware_killed_during_shutdown_loses_nothing() {
    survives("shutdown:kill", 0..=0, &[]);
}

#[test]
fn firmware_killed_between_runs_loses_nothing() {
    survives("exit:kill", 0..=0, &[]);
}

#[test]
fn firmware_stopped_and_never_continued_times_out_and_is_restarted() {
    let o = survives("tick:250:stop", 1..=1, &[("CRILL_SHM_REPLY_MS", "1500")]);
    assert!(
        o.stderr.contains("lost; starting a new firmware process"),
        "{}",
        o.stderr
    );
}

/// The pid of a stopped (`T`) firmware child of `host`, if any.
fn stopped_firmware(host: u32) -> Option<u32> {
    children_named(host, "firmware")
        .into_iter()
        .map(|(p, _)| p)
        .find(|p| {
            std::fs::read_to_string(format!("/proc/{p}/stat"))
                .ok()
                .and_then(|s| {
                    s.rsplit_once(')')
                        .map(|(_, t)| t.trim_start().starts_with('T'))
                })
                .unwrap_or(false)
        })
}

#[test]
fn firmware_stopped_and_continued_in_time_goes_on_without_a_restart() {
    let clean = clean_report();
    let tmp = tempfile::tempdir().expect("tmp");
    let e = Exp::new(tmp.path(), Some("tick:250:stop"));
    let mut child = e.spawn();
    let mut hashes = BTreeSet::new();
    let mut continued = false;
    let status = watch(&mut child, tmp.path(), &mut hashes, |host| {
        if !continued && let Some(fw) = stopped_firmware(host) {
            std::thread::sleep(Duration::from_millis(300));
            signal(fw, "CONT");
            continued = true;
        }
    });
    let o = finish(child, status, tmp.path(), hashes);
    assert!(continued, "the firmware never stopped: {}", o.stderr);
    assert!(o.status.success(), "exit {}: {}", o.status, o.stderr);
    let json = o.json.as_ref().expect("report");
    assert_eq!(normalized(json), normalized(clean));
    assert_eq!(restarts(json), vec![0, 0], "{}", o.stderr);
    assert_clean(tmp.path(), &o, "stop/cont");
}

#[test]
fn restart_limit_reached_is_an_error_naming_the_phase() {
    for (schedule, phase) in [
        ("hello:kill", "the first Hello"),
        ("tick:250:kill", "tick 250"),
    ] {
        let tmp = tempfile::tempdir().expect("tmp");
        let mut e = Exp::new(tmp.path(), Some(schedule));
        e.once = false; // every firmware process faults: the limit (3) is reached
        let o = e.run();
        assert_eq!(o.status.code(), Some(1), "{schedule}: {}", o.stderr);
        assert!(
            o.stderr.contains("restart limit reached") && o.stderr.contains(phase),
            "{schedule}: the error does not name the phase {phase:?}: {}",
            o.stderr
        );
        assert!(o.json.is_none(), "{schedule}: a report was written");
        assert_clean(tmp.path(), &o, schedule);
    }
}

/// Holds the firmware at `schedule` (a `stop` entry), then sends `sig` to host-sim.
fn signal_host_at(schedule: &str, sig: &str) -> (Outcome, tempfile::TempDir) {
    let tmp = tempfile::tempdir().expect("tmp");
    let e = Exp::new(tmp.path(), Some(schedule));
    let mut child = e.spawn();
    let mut hashes = BTreeSet::new();
    let mut sent = false;
    let status = watch(&mut child, tmp.path(), &mut hashes, |host| {
        if !sent && stopped_firmware(host).is_some() {
            signal(host, sig);
            sent = true;
        }
    });
    let o = finish(child, status, tmp.path(), hashes);
    assert!(sent, "{schedule}: the firmware never stopped: {}", o.stderr);
    (o, tmp)
}

#[test]
fn sigterm_and_sighup_to_host_sim_shut_everything_down_and_say_what_was_lost() {
    for (schedule, sig, code, name) in [
        ("tick:250:stop", "TERM", 143, "SIGTERM"),
        ("tick:250:stop", "HUP", 129, "SIGHUP"),
        ("hello:stop", "TERM", 143, "SIGTERM"),
        ("shutdown:stop", "HUP", 129, "SIGHUP"),
    ] {
        let (o, tmp) = signal_host_at(schedule, sig);
        assert_eq!(
            o.status.code(),
            Some(code),
            "{schedule} SIG{sig}: {}",
            o.stderr
        );
        assert!(
            o.stderr.contains(&format!("stopped by {name}"))
                && o.stderr.contains("runs had finished")
                && o.stderr.contains("no report was written"),
            "{schedule} SIG{sig}: {}",
            o.stderr
        );
        assert_clean(tmp.path(), &o, &format!("{schedule} SIG{sig}"));
    }
}

#[test]
fn a_new_run_removes_what_a_killed_host_and_firmware_left_behind() {
    let tmp = tempfile::tempdir().expect("tmp");
    // Plant: host-sim and its firmware both SIGKILLed mid-run (nothing cleans up).
    let e = Exp::new(tmp.path(), Some("tick:250:stop"));
    let mut child = e.spawn();
    let mut hashes = BTreeSet::new();
    let mut killed = false;
    let status = watch(&mut child, tmp.path(), &mut hashes, |host| {
        if !killed && let Some(fw) = stopped_firmware(host) {
            signal(host, "KILL");
            signal(fw, "KILL");
            killed = true;
        }
    });
    assert!(killed, "the firmware never stopped");
    assert!(!status.success());
    std::thread::sleep(Duration::from_millis(200));
    let planted = leftovers(tmp.path(), &hashes);
    assert!(
        planted.iter().any(|p| p.starts_with("/dev/shm/")) && !planted.is_empty(),
        "nothing was left to clean up: {planted:?}"
    );
    // A new run (another run name) in the same place removes them.
    let o = Exp::new(tmp.path(), None).run();
    assert!(o.status.success(), "{}", o.stderr);
    assert!(
        o.stderr
            .contains("removed the leftovers of dead earlier runs"),
        "{}",
        o.stderr
    );
    let mut all = hashes;
    all.extend(o.hashes.iter().cloned());
    let left = leftovers(tmp.path(), &all);
    assert!(
        left.is_empty(),
        "still there: {left:?} (planted {planted:?})"
    );
}

#[test]
fn sigterm_and_sighup_to_the_shm_viewer_shut_its_firmware_down_and_leave_nothing() {
    for (sig, code, name) in [("HUP", 129, "SIGHUP"), ("TERM", 143, "SIGTERM")] {
        let tmp = tempfile::tempdir().expect("tmp");
        let mut child = Command::new(host_sim_bin())
            .arg("--firmware")
            .arg(firmware_bin())
            .args([
                "view",
                "--transport",
                "shm",
                "--controller",
                "me",
                "--headless",
                "--frames",
                "100000000",
                "--record-dir",
            ])
            .arg(tmp.path().join("rec"))
            .env("TMPDIR", tmp.path())
            .env_remove("CRILL_FIRMWARE_FAULT")
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .expect("spawn host-sim view");
        let mut hashes = BTreeSet::new();
        let mut seen: Option<Instant> = None;
        let mut sent = false;
        let status = watch(&mut child, tmp.path(), &mut hashes, |host| {
            if seen.is_none() && !children_named(host, "firmware").is_empty() {
                seen = Some(Instant::now());
            }
            if !sent && seen.is_some_and(|t| t.elapsed() > Duration::from_millis(500)) {
                signal(host, sig);
                sent = true;
            }
        });
        let o = finish(child, status, tmp.path(), hashes);
        assert!(
            sent,
            "SIG{sig}: the viewer never started its firmware: {}",
            o.stderr
        );
        assert_eq!(o.status.code(), Some(code), "SIG{sig}: {}", o.stderr);
        assert!(
            o.stderr.contains(&format!("stopped by {name}")),
            "SIG{sig}: {}",
            o.stderr
        );
        assert_clean(tmp.path(), &o, &format!("view SIG{sig}"));
    }
}
