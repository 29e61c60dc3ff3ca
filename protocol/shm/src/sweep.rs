//! [`sweep_dead_runs`]: removes what dead processes of *earlier* runs left behind, whatever
//! their run names: every run root under `<temp dir>/crill-iox2/` and every `/dev/shm`
//! segment with a run prefix (`cr<12 hex digits>_`).
//!
//! Each run has a new name, so [`crate::cleanup_stale`] (which needs the name) cannot
//! reach the leftovers of a run whose processes all died (a host killed with its
//! firmware, a crash while a node was being created). The sweep, per run root:
//!
//! 1. lists the run's iceoryx2 nodes; a root with an **alive** node is a live run and is
//!    left alone;
//! 2. removes the stale resources of every **dead** node (iceoryx2's
//!    `DeadNodeView::blocking_remove_stale_resources`: ports, services it owned, its
//!    segments), then the node counter segment and the empty directories;
//! 3. if something is still there (a partial node, an orphaned service) and nothing in
//!    the root changed for [`SWEEP_GRACE`] and no process maps or holds open one of the
//!    run's `/dev/shm` segments: removes the root and those segments.
//!
//! Then every `/dev/shm/cr<hash>_…` entry whose root no longer exists, which no process
//! maps or holds open and which is older than the grace period, is removed. The grace
//! period keeps a run that is being created (root made, node not yet) safe; the
//! "mapped or open" test (read from `/proc/*/maps` and `/proc/*/fd`) keeps the segments
//! of a live run with an explicit [`crate::LinkConfig::root`] safe, whose root this
//! sweep cannot see. Nothing outside the project's prefixes is touched; entries of
//! other users are skipped (permission denied), never an error.

use std::collections::HashSet;
use std::path::{Path, PathBuf};
use std::time::{Duration, SystemTime};

use iceoryx2::prelude::*;

use crate::config::{DEFAULT_ROOT_DIR, iceoryx2_config_for};
use crate::link::remove_empty_root;
use crate::service::Pooled;

/// How long a run root (or segment) must have been left unchanged before the sweep
/// removes what iceoryx2 itself cannot identify (partial nodes, orphaned segments).
pub const SWEEP_GRACE: Duration = Duration::from_secs(10);

/// The file a host keeps in a run root for watchers (`host-sim runs`); removed by the
/// sweep with the run's dead nodes.
pub const REGISTRY_FILE: &str = "crill-run.json";

/// What one sweep found and removed.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct SweepReport {
    /// Run roots looked at.
    pub roots: usize,
    /// Roots left alone because a node in them is alive.
    pub live: usize,
    /// Dead nodes whose stale resources were removed.
    pub dead_nodes: usize,
    /// Roots removed (empty after the dead nodes went, or stale past the grace period).
    pub roots_removed: usize,
    /// `/dev/shm` segments removed directly (orphans, and those of stale roots).
    pub segments_removed: usize,
    /// What could not be removed, and why (the sweep goes on after each).
    pub problems: Vec<String>,
}

impl SweepReport {
    /// Whether the sweep removed anything.
    pub fn removed_anything(&self) -> bool {
        self.dead_nodes + self.roots_removed + self.segments_removed > 0
    }
}

/// Sweeps the default locations: run roots under `<temp dir>/crill-iox2/`, segments
/// in `/dev/shm`, with [`SWEEP_GRACE`] (see the module docs).
pub fn sweep_dead_runs() -> SweepReport {
    sweep_dead_runs_in(
        &std::env::temp_dir().join(DEFAULT_ROOT_DIR),
        Path::new("/dev/shm"),
        SWEEP_GRACE,
    )
}

/// [`sweep_dead_runs`] over run roots under `base` and segments in `shm_dir`, removing
/// unidentified leftovers older than `grace`.
pub fn sweep_dead_runs_in(base: &Path, shm_dir: &Path, grace: Duration) -> SweepReport {
    let mut report = SweepReport::default();
    let in_use = segments_in_use();
    if let Ok(entries) = std::fs::read_dir(base) {
        for e in entries.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            if is_run_hash(&name) && e.path().is_dir() {
                report.roots += 1;
                sweep_root(&e.path(), &name, shm_dir, grace, &in_use, &mut report);
            }
        }
    }
    if let Ok(entries) = std::fs::read_dir(shm_dir) {
        for e in entries.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            let Some(hash) = segment_hash(&name) else {
                continue;
            };
            // Its root may live under another temp dir (another TMPDIR): the standard one
            // is checked too; any other is protected by the in-use test and the grace.
            let elsewhere = Path::new("/tmp").join(DEFAULT_ROOT_DIR).join(hash);
            if base.join(hash).exists()
                || elsewhere.exists()
                || in_use.contains(&name)
                || !older_than(&e.path(), grace)
            {
                continue;
            }
            match std::fs::remove_file(e.path()) {
                Ok(()) => report.segments_removed += 1,
                Err(err) => report
                    .problems
                    .push(format!("{}: {err}", e.path().display())),
            }
        }
    }
    report
}

/// One run root (module docs, steps 1–3).
fn sweep_root(
    root: &Path,
    hash: &str,
    shm_dir: &Path,
    grace: Duration,
    in_use: &HashSet<String>,
    report: &mut SweepReport,
) {
    let root_str = format!("{}/", root.display());
    let prefix = format!("cr{hash}_");
    let config = match iceoryx2_config_for(&root_str, &prefix) {
        Ok(c) => c,
        Err(e) => {
            report.problems.push(format!("{root_str}: {e}"));
            return;
        }
    };
    let mut alive = 0usize;
    let mut dead = Vec::new();
    let listed = Node::<Pooled>::list(&config, |state| {
        match state {
            NodeState::Alive(_) => alive += 1,
            NodeState::Dead(view) => dead.push(view),
            _ => {}
        }
        CallbackProgression::Continue
    });
    if let Err(e) = listed {
        report
            .problems
            .push(format!("{root_str}: listing nodes: {e:?}"));
    }
    if alive > 0 {
        report.live += 1;
        return;
    }
    for view in dead {
        match view.blocking_remove_stale_resources(Duration::from_millis(500)) {
            Ok(()) => report.dead_nodes += 1,
            Err(e) => report
                .problems
                .push(format!("{root_str}: removing a dead node: {e:?}")),
        }
    }
    // A run's registry file (host-sim's `crill-run.json`, for `host-sim runs`) means
    // nothing once no node of the run is alive: it goes with the run.
    for f in [REGISTRY_FILE, "crill-run.json.tmp"] {
        let _ = std::fs::remove_file(root.join(f));
    }
    remove_empty_root(&config, root, true);
    if !root.exists() {
        report.roots_removed += 1;
        return;
    }
    // Something iceoryx2 does not list as a node is left (module docs, step 3).
    let segments: Vec<PathBuf> = std::fs::read_dir(shm_dir)
        .map(|it| {
            it.flatten()
                .filter(|e| e.file_name().to_string_lossy().starts_with(&prefix))
                .map(|e| e.path())
                .collect()
        })
        .unwrap_or_default();
    let busy = segments.iter().any(|p| {
        p.file_name()
            .is_some_and(|n| in_use.contains(&*n.to_string_lossy()))
    });
    if busy || !older_than(root, grace) {
        return;
    }
    match std::fs::remove_dir_all(root) {
        Ok(()) => report.roots_removed += 1,
        Err(e) => report.problems.push(format!("{root_str}: {e}")),
    }
    for p in segments {
        match std::fs::remove_file(&p) {
            Ok(()) => report.segments_removed += 1,
            Err(e) => report.problems.push(format!("{}: {e}", p.display())),
        }
    }
}

/// Whether `name` is a run hash as [`crate::LinkConfig`] writes it: 12 lowercase hex digits.
fn is_run_hash(name: &str) -> bool {
    name.len() == 12
        && name
            .bytes()
            .all(|b| b.is_ascii_digit() || (b'a'..=b'f').contains(&b))
}

/// The run hash of a `/dev/shm` entry named `cr<hash>_…`.
fn segment_hash(name: &str) -> Option<&str> {
    let rest = name.strip_prefix("cr")?;
    let hash = rest.get(..12)?;
    (is_run_hash(hash) && rest.get(12..13) == Some("_")).then_some(hash)
}

/// Whether nothing at or under `path` was modified within `grace`.
fn older_than(path: &Path, grace: Duration) -> bool {
    fn newest(path: &Path, depth: u32) -> Option<SystemTime> {
        let meta = std::fs::symlink_metadata(path).ok()?;
        let mut t = meta.modified().ok()?;
        if meta.is_dir() && depth < 8 {
            for e in std::fs::read_dir(path).ok()?.flatten() {
                if let Some(c) = newest(&e.path(), depth + 1) {
                    t = t.max(c);
                }
            }
        }
        Some(t)
    }
    newest(path, 0)
        .and_then(|t| t.elapsed().ok())
        .is_some_and(|age| age >= grace)
}

/// Names of the `/dev/shm` entries with a run prefix that some process maps or holds
/// open (from `/proc/*/maps` and `/proc/*/fd`; processes we may not inspect are skipped).
fn segments_in_use() -> HashSet<String> {
    let mut used = HashSet::new();
    let mut note = |target: &str| {
        if let Some(name) = target.trim().strip_prefix("/dev/shm/") {
            let name = name.trim_end_matches(" (deleted)");
            if segment_hash(name).is_some() {
                used.insert(name.to_string());
            }
        }
    };
    let Ok(procs) = std::fs::read_dir("/proc") else {
        return used;
    };
    for p in procs.flatten() {
        if !p
            .file_name()
            .to_string_lossy()
            .bytes()
            .all(|b| b.is_ascii_digit())
        {
            continue;
        }
        if let Ok(maps) = std::fs::read_to_string(p.path().join("maps")) {
            for line in maps.lines() {
                if let Some(i) = line.find("/dev/shm/") {
                    note(line.get(i..).unwrap_or_default());
                }
            }
        }
        if let Ok(fds) = std::fs::read_dir(p.path().join("fd")) {
            for fd in fds.flatten() {
                if let Ok(t) = std::fs::read_link(fd.path()) {
                    note(&t.to_string_lossy());
                }
            }
        }
    }
    used
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn run_hashes_and_segment_names_are_recognised_exactly() {
        assert!(is_run_hash("0123456789ab"));
        assert!(!is_run_hash("0123456789aB"));
        assert!(!is_run_hash("0123456789a"));
        assert_eq!(
            segment_hash("cr0123456789ab_node.0_10_0.global_mgmt"),
            Some("0123456789ab")
        );
        assert_eq!(segment_hash("cr0123456789abx"), None);
        assert_eq!(segment_hash("iox2_0123456789ab_x"), None);
    }

    #[test]
    fn sweep_removes_an_orphan_segment_and_a_stale_root_but_not_fresh_ones() {
        let base = tempfile_dir("sweep-base");
        let shm = tempfile_dir("sweep-shm");
        // a stale root without nodes but with a leftover service file
        let stale = base.join("00000000000a");
        std::fs::create_dir_all(stale.join("services")).unwrap();
        std::fs::write(stale.join("services").join("x.service"), b"x").unwrap();
        std::fs::write(shm.join("cr00000000000a_data"), b"x").unwrap();
        // an orphan segment whose root is gone
        std::fs::write(shm.join("cr00000000000b_node.global_mgmt"), b"x").unwrap();
        // not ours
        std::fs::write(shm.join("iox2_other"), b"x").unwrap();
        let fresh = sweep_dead_runs_in(&base, &shm, Duration::from_secs(3600));
        assert!(!fresh.removed_anything(), "{fresh:?}");
        assert!(stale.exists());
        let r = sweep_dead_runs_in(&base, &shm, Duration::ZERO);
        assert_eq!(r.roots, 1, "{r:?}");
        assert_eq!(r.roots_removed, 1, "{r:?}");
        assert_eq!(r.segments_removed, 2, "{r:?}");
        assert!(!stale.exists());
        let left: Vec<_> = std::fs::read_dir(&shm)
            .unwrap()
            .flatten()
            .map(|e| e.file_name())
            .collect();
        assert_eq!(left, vec![std::ffi::OsString::from("iox2_other")]);
        let _ = std::fs::remove_dir_all(&base);
        let _ = std::fs::remove_dir_all(&shm);
    }

    fn tempfile_dir(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }
}
