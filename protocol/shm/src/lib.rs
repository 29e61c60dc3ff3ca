#![doc = include_str!("../README.md")]
#![warn(missing_docs)]

mod config;
mod echo;
mod error;
mod link;
pub mod service;
mod stats;
mod sweep;
mod watch;

pub use config::{
    DEFAULT_ROOT_DIR, DEFAULT_SPIN, DEFAULT_TIMEOUT, LinkConfig, MAX_RUN_LEN, Role, WaitStrategy,
};
pub use echo::{
    ECHO_BIN, ECHO_BIN_ENV, EchoEnd, EchoOptions, EchoReport, PingPongOptions, find_echo_binary,
    ping_pong, ping_pong_with, run_echo, spawn_echo,
};
pub use error::ShmError;
pub use link::{
    EVENT_DATA, EVENT_DEAD, EVENT_GOODBYE, EVENT_ID_MAX, ForeignFrames, IpcShmLink, MAX_PUBLISHERS,
    MAX_SUBSCRIBERS, OtherNodes, SUBSCRIBER_BUFFER, ShmLink, ShmLinkOf,
};
pub use service::ServiceKind;
pub use stats::RttStats;
pub use sweep::{REGISTRY_FILE, SWEEP_GRACE, SweepReport, sweep_dead_runs, sweep_dead_runs_in};
pub use watch::{
    MAX_WATCHERS, TELEMETRY_NODE, TELEMETRY_SUFFIX, TelemetryPublisher, TelemetrySubscriber,
    WATCH_BUFFER, WATCH_FORMAT, WATCH_SAMPLE_MAX, WATCHER_NODE, WatchSample,
    telemetry_service_name,
};

/// Largest frame (bytes) the link carries. Every encoded `protocol::Message` fits:
/// [`protocol::MAX_FRAME`] is checked against it at compile time.
pub const FRAME_CAPACITY: usize = 512;

const _: () = assert!(
    protocol::MAX_FRAME <= FRAME_CAPACITY,
    "protocol::MAX_FRAME outgrew protocol_shm::FRAME_CAPACITY"
);

/// Removes the resources of dead nodes (e.g. of a SIGKILLed process) in `cfg`'s run
/// root and prefix; returns how many dead nodes were removed. Call it before opening a
/// run whose previous process may have crashed, and after a peer died. When nothing is
/// left in the root afterwards, its empty directories are removed too.
pub fn cleanup_stale(cfg: &LinkConfig) -> Result<usize, ShmError> {
    let config = cfg.iceoryx2_config()?;
    let root = cfg.iceoryx2_root();
    let removed = link::cleanup_dead(&config, &root)?;
    link::remove_empty_root(&config, &root, cfg.root.is_none());
    Ok(removed)
}

/// The nodes of run `cfg` right now, by state, without opening anything (an absent
/// root has none). A board started after its host died sees the host's dead node here
/// before its own node is created (iceoryx2 may remove dead nodes when one is created).
pub fn run_nodes(cfg: &LinkConfig) -> Result<OtherNodes, ShmError> {
    if !cfg.iceoryx2_root().exists() {
        return Ok(OtherNodes::default());
    }
    Ok(link::count_nodes::<service::Pooled>(
        &cfg.iceoryx2_config()?,
        None,
    ))
}

/// Files iceoryx2 holds for run `cfg` right now: everything under its root directory and
/// every `/dev/shm` entry with its prefix. Empty after a clean shutdown of both ends;
/// used by the tests and handy when debugging leftovers.
pub fn run_resources(cfg: &LinkConfig) -> Vec<std::path::PathBuf> {
    fn walk(dir: &std::path::Path, out: &mut Vec<std::path::PathBuf>) {
        if let Ok(entries) = std::fs::read_dir(dir) {
            for e in entries.flatten() {
                let p = e.path();
                if p.is_dir() {
                    walk(&p, out);
                }
                out.push(p);
            }
        }
    }
    let mut out = Vec::new();
    walk(&cfg.iceoryx2_root(), &mut out);
    let prefix = cfg.iceoryx2_prefix();
    if let Ok(entries) = std::fs::read_dir("/dev/shm") {
        for e in entries.flatten() {
            if e.file_name().to_string_lossy().starts_with(&prefix) {
                out.push(e.path());
            }
        }
    }
    out.sort();
    out
}
