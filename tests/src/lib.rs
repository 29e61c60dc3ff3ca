//! Helpers shared by the integration tests: finding (or building) the firmware runner,
//! and the runs the tests compare.
#![warn(missing_docs)]

use std::path::PathBuf;
use std::process::Command;
use std::sync::OnceLock;

use host_sim::experiments;
use host_sim::link::{RunOptions, RunSpec, ShmOptions};

/// The firmware runner binary: next to the test executable's directory (the target
/// profile dir), else built on demand with `$CARGO build -p firmware --bin firmware`.
///
/// # Panics
/// If it cannot be found or built (the test cannot run without it).
pub fn firmware_bin() -> PathBuf {
    static BIN: OnceLock<PathBuf> = OnceLock::new();
    BIN.get_or_init(|| {
        if let Ok(p) = host_sim::link::shm::find_firmware(None) {
            return p;
        }
        let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
        let status = Command::new(cargo)
            .args(["build", "-p", "firmware", "--bin", "firmware"])
            .status()
            .expect("cannot run cargo to build the firmware runner");
        assert!(status.success(), "building the firmware runner failed");
        host_sim::link::shm::find_firmware(None)
            .expect("the firmware runner is still missing after building it")
    })
    .clone()
}

/// The `host-sim` binary: next to the test executable's directory (the target
/// profile dir), else built on demand with `$CARGO build -p host-sim --bin host-sim`.
///
/// # Panics
/// If it cannot be found or built (the test cannot run without it).
pub fn host_sim_bin() -> PathBuf {
    static BIN: OnceLock<PathBuf> = OnceLock::new();
    BIN.get_or_init(|| {
        let find = || {
            let exe = std::env::current_exe().ok()?;
            let dir = exe.parent()?;
            [dir.join("host-sim"), dir.parent()?.join("host-sim")]
                .into_iter()
                .find(|p| p.is_file())
        };
        if let Some(p) = find() {
            return p;
        }
        let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
        let status = Command::new(cargo)
            .args(["build", "-p", "host-sim", "--bin", "host-sim"])
            .status()
            .expect("cannot run cargo to build host-sim");
        assert!(status.success(), "building host-sim failed");
        find().expect("host-sim is still missing after building it")
    })
    .clone()
}

/// The live child processes of `parent` whose executable name is `comm`, with their
/// command-line arguments (without argv\[0\]), read from `/proc`. A process that
/// exits while it is read (zombie, or its command line already gone) is left out.
pub fn children_named(parent: u32, comm: &str) -> Vec<(u32, Vec<String>)> {
    let mut out = Vec::new();
    let Ok(entries) = std::fs::read_dir("/proc") else {
        return out;
    };
    for e in entries.flatten() {
        let Some(pid) = e.file_name().to_str().and_then(|s| s.parse::<u32>().ok()) else {
            continue;
        };
        let Ok(stat) = std::fs::read_to_string(format!("/proc/{pid}/stat")) else {
            continue;
        };
        // "pid (comm) state ppid ...": comm may contain spaces; split at the last ')'.
        let Some((head, tail)) = stat.rsplit_once(')') else {
            continue;
        };
        let name = head.split_once('(').map(|(_, n)| n).unwrap_or("");
        let mut fields = tail.split_whitespace();
        let state = fields.next().unwrap_or("");
        let ppid = fields.next().and_then(|p| p.parse::<u32>().ok());
        if name != comm || ppid != Some(parent) || state == "Z" {
            continue;
        }
        // An empty or unreadable command line: the process exited between the two
        // reads (it is no longer live; its arguments are gone).
        let Ok(cmdline) = std::fs::read(format!("/proc/{pid}/cmdline")) else {
            continue;
        };
        if cmdline.is_empty() {
            continue;
        }
        let args = cmdline
            .split(|c| *c == 0)
            .skip(1)
            .filter(|a| !a.is_empty())
            .map(|a| String::from_utf8_lossy(a).into_owned())
            .collect();
        out.push((pid, args));
    }
    out
}

/// Whether process `pid` is gone (no `/proc` entry) or a zombie.
pub fn process_gone(pid: u32) -> bool {
    match std::fs::read_to_string(format!("/proc/{pid}/stat")) {
        Err(_) => true,
        Ok(stat) => stat
            .rsplit_once(')')
            .and_then(|(_, t)| t.split_whitespace().next())
            .is_some_and(|st| st == "Z" || st == "X"),
    }
}

/// Sends signal `sig` (`"INT"`, `"TERM"`, `"KILL"`) to `pid` with `kill(1)`.
///
/// # Panics
/// If `kill` cannot be run or fails.
pub fn signal(pid: u32, sig: &str) {
    let st = Command::new("kill")
        .args([format!("-{sig}"), pid.to_string()])
        .status()
        .expect("run kill");
    assert!(st.success(), "kill -{sig} {pid} failed");
}

/// Shared-memory options for tests: the found runner, generous deadlines for a loaded
/// 2-core machine.
pub fn shm_options() -> ShmOptions {
    ShmOptions {
        firmware: Some(firmware_bin()),
        connect_timeout: std::time::Duration::from_secs(60),
        reply_timeout: std::time::Duration::from_secs(30),
        ..ShmOptions::default()
    }
}

/// The spec of run `index` of `variant` in experiment `exp`, and options that record
/// trajectory and motor bits, with `ticks` ticks at most.
///
/// # Panics
/// On an unknown experiment or variant (a bug in the test).
pub fn spec(exp: &str, variant: &str, index: u32, ticks: u32) -> (RunSpec, RunOptions) {
    let e = experiments::experiment(exp).expect("known experiment");
    let (world, limit) = experiments::resolve_world(&e, None, None).expect("world");
    let v = e.variant(variant).expect("known variant");
    let spec = experiments::run_spec(&world, v, 1, index);
    let mut opts = experiments::run_options(&e, limit.min(ticks), None);
    opts.record_trajectory = true;
    opts.record_motor = true;
    opts.record_ticks = true;
    opts.stop_on_success = false;
    (spec, opts)
}

/// Per-tick `(x, y, heading)` bits of a run's trajectory.
pub fn trajectory_bits(r: &host_sim::link::RunResult) -> Vec<(u64, u64, u64)> {
    r.trajectory
        .as_ref()
        .expect("trajectory recorded")
        .iter()
        .map(|p| (p.x.to_bits(), p.y.to_bits(), p.heading.to_bits()))
        .collect()
}

/// Whether no resource of run `cfg` is left (after its transport was dropped).
pub fn no_resources_left(cfg: &protocol_shm::LinkConfig) -> Vec<PathBuf> {
    protocol_shm::run_resources(cfg)
}

/// Waits (up to 10 s each) until every firmware process in `seen` (`(pid, its
/// arguments)` as [`children_named`] gives them) has exited, then checks that its run
/// left no shared-memory resource.
///
/// # Panics
/// If one still runs after 10 s, its arguments do not name a run, or its run left
/// resources behind.
pub fn assert_firmwares_gone_and_clean(seen: &[(u32, Vec<String>)]) {
    for (pid, args) in seen {
        let t = std::time::Instant::now();
        while !process_gone(*pid) {
            assert!(
                t.elapsed() < std::time::Duration::from_secs(10),
                "firmware pid {pid} still runs after host-sim exited"
            );
            std::thread::sleep(std::time::Duration::from_millis(10));
        }
        let (cfg, _) =
            protocol_shm::LinkConfig::from_args(args.iter().cloned()).expect("firmware args");
        let left = protocol_shm::run_resources(&cfg);
        assert!(left.is_empty(), "run {} left {left:?}", cfg.run);
    }
}

/// The freestanding firmware image, built (or brought up to date) once per test binary
/// with `$CARGO build --profile image -p firmware-image --bins` (on its own: see
/// firmware/image/README.md). Returns its directory, `<target>/image`.
///
/// # Panics
/// If it cannot be built (the test cannot run without it).
pub fn image_dir() -> PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
        let status = Command::new(cargo)
            .args([
                "build",
                "--profile",
                "image",
                "-p",
                "firmware-image",
                "--bins",
            ])
            .status()
            .expect("cannot run cargo to build the freestanding image");
        assert!(status.success(), "building the freestanding image failed");
        let image = host_sim::link::stream::find_image()
            .expect("the freestanding image is still missing after building it");
        image.parent().expect("image has a directory").to_path_buf()
    })
    .clone()
}

/// The freestanding image with every controller kind (`firmware-image`).
pub fn image_bin() -> PathBuf {
    image_dir().join(host_sim::link::stream::IMAGE_BIN)
}

/// Byte-stream options for tests: the board `board`, stderr captured, deadlines
/// generous for a loaded 2-core machine (a late reply is re-sent, which the board
/// answers from its cache: harmless).
pub fn stream_options(board: PathBuf) -> host_sim::link::StreamOptions {
    host_sim::link::StreamOptions {
        board: Some(board),
        runner: Some(firmware_bin()),
        give_up_after: std::time::Duration::from_secs(20),
        ..host_sim::link::StreamOptions::default()
    }
}

/// Asserts that two runs of the same spec are the same run, bit for bit (ticks,
/// signals, modules, motor bits, trajectory, handshake).
///
/// # Panics
/// When they differ (the message names what).
pub fn assert_same_run(a: &host_sim::link::RunResult, b: &host_sim::link::RunResult, what: &str) {
    assert_eq!(a.ticks, b.ticks, "{what}: ticks differ");
    assert_eq!(a.success, b.success, "{what}: success differs");
    assert_eq!(a.light_ticks, b.light_ticks, "{what}: light ticks differ");
    assert_eq!(a.signals, b.signals, "{what}: signals differ");
    assert_eq!(a.verdicts, b.verdicts, "{what}: verdicts differ");
    assert_eq!(a.modules, b.modules, "{what}: modules differ");
    assert_eq!(a.motor, b.motor, "{what}: motor bits differ");
    assert_eq!(a.bumps, b.bumps, "{what}: bumps differ");
    assert_eq!(
        trajectory_bits(a),
        trajectory_bits(b),
        "{what}: trajectories differ"
    );
    assert_eq!(a.ack, b.ack, "{what}: handshakes differ");
}

/// Waits (capped at `limit`) for `child` to exit; kills it and fails if it does not.
pub fn wait_exit(
    child: &mut std::process::Child,
    limit: std::time::Duration,
    what: &str,
) -> std::process::ExitStatus {
    let start = std::time::Instant::now();
    loop {
        if let Some(st) = child.try_wait().expect("try_wait") {
            return st;
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            panic!("{what}: did not exit within {limit:?}");
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
}

/// The child's whole stderr (once it has exited or closed it).
pub fn stderr_of(child: &mut std::process::Child) -> String {
    let mut s = String::new();
    if let Some(mut e) = child.stderr.take() {
        let _ = std::io::Read::read_to_string(&mut e, &mut s);
    }
    s
}
