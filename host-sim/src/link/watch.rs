//! Runs a watcher can find: every [`super::ShmTransport`] publishes its run's telemetry
//! ([`protocol_shm::TelemetryPublisher`], one [`WatchSample`] per tick on
//! `<run>/telemetry`) and keeps a small registry file, [`REGISTRY_FILE`], in the run's
//! iceoryx2 root: who runs it (pid and the pid's start time, so a reused pid is not
//! taken for the run), the controller, the current tick (rewritten at most every
//! [`TICK_WRITE_EVERY`]), and the root, prefix and service names a watcher needs.
//! The file is removed when the transport is dropped; [`live_runs`] ignores files whose
//! process is gone (a SIGKILLed host), so only live runs are ever listed.
//!
//! `host-sim runs` lists them, `host-sim watch NAME` and `examples/watch.py NAME`
//! subscribe; `--wait-for-watcher` holds a run before its first tick until one does
//! ([`Watch::hold`]).

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use protocol::Hello;
use protocol_shm::{DEFAULT_ROOT_DIR, LinkConfig, TelemetryPublisher, WatchSample};
use serde::{Deserialize, Serialize};

/// Name of the registry file in a run's iceoryx2 root.
pub const REGISTRY_FILE: &str = protocol_shm::REGISTRY_FILE;
/// How often the registry's `tick` is rewritten while a run ticks.
pub const TICK_WRITE_EVERY: Duration = Duration::from_millis(200);

/// What the registry file of a live run says (also `host-sim runs --json`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunEntry {
    /// The run's name: its telemetry service is `<run>/telemetry`.
    pub run: String,
    /// The host process (host-sim) running it.
    pub pid: u32,
    /// The host's start time in clock ticks since boot (`/proc/<pid>/stat` field 22):
    /// a different process that later gets the same pid does not match.
    pub pid_start: u64,
    /// The controller (kebab name) once the run said `Hello`, else `null`.
    pub controller: Option<String>,
    /// The run's `Hello` run id and controller seed.
    pub run_id: Option<u64>,
    /// The controller's seed.
    pub seed: Option<u64>,
    /// Ticks stepped (updated every 0.2 s while the run ticks).
    pub tick: u32,
    /// `starting`, `waiting-for-watcher` or `running`.
    pub state: String,
    /// Watchers connected when the file was last written.
    pub watchers: usize,
    /// The host's command line.
    pub command: String,
    /// When the run started (seconds since the Unix epoch).
    pub started_unix: u64,
    /// The iceoryx2 root of the run's telemetry (`global.root-path`).
    pub root: String,
    /// The iceoryx2 prefix of the run's telemetry (`global.prefix`).
    pub prefix: String,
    /// The telemetry service: `<run>/telemetry`.
    pub telemetry_service: String,
    /// The lockstep link's current run name (a restarted firmware gets a new one).
    pub link_run: String,
    /// The link's iceoryx2 root.
    pub link_root: String,
    /// The link's iceoryx2 prefix.
    pub link_prefix: String,
    /// The current firmware process.
    pub firmware_pid: Option<u32>,
    /// The command that attaches a watcher.
    pub attach: String,
}

/// The directory holding every run's default iceoryx2 root.
pub fn runs_dir() -> PathBuf {
    std::env::temp_dir().join(DEFAULT_ROOT_DIR)
}

/// `/proc/<pid>/stat` field 22 (start time), if the process exists.
pub fn process_start(pid: u32) -> Option<u64> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // The command name (field 2) is in parentheses and may hold spaces: count from
    // the last `)`.
    let rest = stat.get(stat.rfind(')')? + 1..)?;
    rest.split_whitespace().nth(19)?.parse().ok()
}

/// Whether the registry `e` belongs to a process that is still running.
fn is_live(e: &RunEntry) -> bool {
    process_start(e.pid) == Some(e.pid_start)
}

/// Reads one registry file.
///
/// # Errors
/// A message naming the file when it cannot be read or parsed.
pub fn read_entry(path: &Path) -> Result<RunEntry, String> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    serde_json::from_str(&text)
        .map_err(|e| format!("{} is not a run registry: {e}", path.display()))
}

/// Every live run on this machine, oldest first (registry files of dead processes and
/// unreadable ones are skipped).
pub fn live_runs() -> Vec<RunEntry> {
    let mut out: Vec<RunEntry> = std::fs::read_dir(runs_dir())
        .into_iter()
        .flatten()
        .flatten()
        .filter_map(|d| read_entry(&d.path().join(REGISTRY_FILE)).ok())
        .filter(is_live)
        .collect();
    out.sort_by(|a, b| (a.started_unix, &a.run).cmp(&(b.started_unix, &b.run)));
    out
}

/// The live run named `name`.
///
/// # Errors
/// A message listing the live runs when there is none of that name.
pub fn find_run(name: &str) -> Result<RunEntry, String> {
    let runs = live_runs();
    if let Some(e) = runs.iter().find(|e| e.run == name) {
        return Ok(e.clone());
    }
    let names: Vec<&str> = runs.iter().map(|e| e.run.as_str()).collect();
    Err(if names.is_empty() {
        format!("no live run named {name}: no run is live (`host-sim runs` lists them)")
    } else {
        format!("no live run named {name}; live runs: {}", names.join(", "))
    })
}

fn path_text(p: &Path) -> String {
    p.display().to_string()
}

/// A run's telemetry and registry, owned by its transport.
pub(crate) struct Watch {
    path: PathBuf,
    entry: RunEntry,
    last_write: Instant,
    // Dropped after `Drop::drop` removed the registry file: the node, then the domain.
    publisher: TelemetryPublisher,
}

impl Watch {
    /// Opens run `cfg`'s telemetry and writes its registry.
    ///
    /// # Errors
    /// The telemetry service or the registry file could not be created.
    pub(crate) fn open(cfg: &LinkConfig) -> Result<Watch, String> {
        let publisher = TelemetryPublisher::open(cfg).map_err(|e| e.to_string())?;
        let pid = std::process::id();
        let root = cfg.iceoryx2_root();
        let entry = RunEntry {
            run: cfg.run.clone(),
            pid,
            pid_start: process_start(pid).unwrap_or(0),
            controller: None,
            run_id: None,
            seed: None,
            tick: 0,
            state: "starting".into(),
            watchers: 0,
            command: std::env::args().collect::<Vec<_>>().join(" "),
            started_unix: SystemTime::now()
                .duration_since(UNIX_EPOCH)
                .map_or(0, |d| d.as_secs()),
            root: path_text(&root),
            prefix: cfg.iceoryx2_prefix(),
            telemetry_service: publisher.service_name().to_string(),
            link_run: String::new(),
            link_root: String::new(),
            link_prefix: String::new(),
            firmware_pid: None,
            attach: format!("host-sim watch {}", cfg.run),
        };
        let mut w = Watch {
            path: root.join(REGISTRY_FILE),
            entry,
            last_write: Instant::now(),
            publisher,
        };
        w.write()?;
        Ok(w)
    }

    /// The run's name.
    pub(crate) fn run(&self) -> &str {
        &self.entry.run
    }

    /// Rewrites the registry file (write a temporary file, then rename: a reader never
    /// sees half a file).
    fn write(&mut self) -> Result<(), String> {
        self.entry.watchers = self.publisher.watchers();
        let text = serde_json::to_string_pretty(&self.entry).map_err(|e| e.to_string())?;
        let tmp = self.path.with_extension("json.tmp");
        std::fs::write(&tmp, text)
            .and_then(|()| std::fs::rename(&tmp, &self.path))
            .map_err(|e| format!("cannot write {}: {e}", self.path.display()))?;
        self.last_write = Instant::now();
        Ok(())
    }

    /// The link moved to `cfg` with firmware process `pid` (start or restart).
    pub(crate) fn set_link(&mut self, cfg: &LinkConfig, pid: Option<u32>) {
        self.entry.link_run = cfg.run.clone();
        self.entry.link_root = path_text(&cfg.iceoryx2_root());
        self.entry.link_prefix = cfg.iceoryx2_prefix();
        self.entry.firmware_pid = pid;
        let _ = self.write();
    }

    /// The run said `Hello`.
    pub(crate) fn set_hello(&mut self, hello: &Hello) {
        self.entry.controller = Some(hello.controller.name().to_string());
        self.entry.run_id = Some(hello.run_id);
        self.entry.seed = Some(hello.seed);
        if self.entry.state == "starting" {
            self.entry.state = "running".into();
        }
        let _ = self.write();
    }

    /// Publishes one tick to the watchers; the registry's tick every
    /// [`TICK_WRITE_EVERY`].
    pub(crate) fn publish(&mut self, s: &WatchSample) {
        let _ = self.publisher.publish(s);
        self.entry.tick = s.tick;
        if self.last_write.elapsed() >= TICK_WRITE_EVERY {
            let _ = self.write();
        }
    }

    /// Holds until a watcher subscribes (or `timeout` passes, or `stop()`), saying on
    /// stderr what is awaited and how to attach. Returns whether a watcher came.
    pub(crate) fn hold(&mut self, timeout: Option<Duration>, stop: impl Fn() -> bool) -> bool {
        self.entry.state = "waiting-for-watcher".into();
        let _ = self.write();
        let limit = timeout.map_or("no time limit".to_string(), |t| {
            format!("for up to {:.1} s", t.as_secs_f64())
        });
        eprintln!(
            "host-sim: run {} ({}, pid {}) waits for a watcher ({limit}): attach with \
             `host-sim watch {}` or `python3 examples/watch.py {}` (iceoryx2 root {}, prefix \
             {}, service {})",
            self.entry.run,
            self.entry.controller.as_deref().unwrap_or("?"),
            self.entry.pid,
            self.entry.run,
            self.entry.run,
            self.entry.root,
            self.entry.prefix,
            self.entry.telemetry_service
        );
        let came = self.publisher.wait_for_watcher(timeout, stop);
        if came {
            eprintln!(
                "host-sim: run {}: a watcher attached; running",
                self.entry.run
            );
        } else {
            eprintln!(
                "host-sim: run {}: no watcher attached; running without one",
                self.entry.run
            );
        }
        self.entry.state = "running".into();
        let _ = self.write();
        came
    }
}

impl Drop for Watch {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
        let _ = std::fs::remove_file(self.path.with_extension("json.tmp"));
    }
}
