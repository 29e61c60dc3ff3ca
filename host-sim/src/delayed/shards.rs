//! Sharded delayed studies: `host-sim experiment delayed-1|delayed-2 --shard i/n` and
//! `host-sim merge-results` on their JSON.
//!
//! A study's jobs are numbered globally in a fixed order that does not depend on
//! `--jobs` or the shard split (study 1: net, delay, seed index; study 2: net, seed
//! index; [`crate::runner::shard_runs`]); shard `i/n` runs the jobs whose number
//! `% n == i`. Its JSON ([`ShardReport`]) is the study report of its own jobs (the
//! points count only them) plus two fields: `shard` (`{index, count}`) and `jobs`, every
//! job's raw outcomes ([`JobRecord`]: its number, the closed-loop tests in both worlds,
//! the phase-1 checks and the phase-2 training figures). [`merge`] checks that the
//! shards are of one run (the same experiment, seed, settings record and shard count,
//! every shard once), joins their jobs and aggregates them exactly as the unsharded run
//! does ([`aggregate`]): the merged JSON equals the unsharded run's byte for byte.

use std::path::Path;

use crate::runner::Shard;

use super::experiment::{DelayedError, SettingsRecord, StudyReport};
pub use super::job::{JobRecord, ShardReport};
use super::{study1, study2};

/// Whether the JSON file at `path` is a delayed study's report (its `experiment` is
/// `delayed-1` or `delayed-2`); `false` when it cannot be read.
pub fn is_delayed_report(path: &Path) -> bool {
    crate::limits::read_result_file(path)
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .and_then(|v| {
            v.get("experiment")
                .and_then(|e| e.as_str())
                .map(str::to_owned)
        })
        .is_some_and(|e| e == study1::NAME || e == study2::NAME)
}

/// The number of jobs of `experiment` under the settings `rec`.
///
/// # Errors
/// An unknown experiment.
pub fn job_count(experiment: &str, rec: &SettingsRecord) -> Result<u64, DelayedError> {
    let per_net = match experiment {
        study1::NAME => rec.delays.len() as u64,
        study2::NAME => 1,
        _ => {
            return Err(DelayedError::Usage(format!(
                "`{experiment}` is not a delayed study"
            )));
        }
    };
    Ok(rec.nets.len() as u64 * per_net * u64::from(rec.seeds))
}

/// The report of `experiment` (`delayed-1` / `delayed-2`) from jobs `jobs` (by
/// number) under seed `seed` and settings `rec`.
///
/// # Errors
/// An unknown experiment, or a job that does not fit the settings.
pub fn aggregate(
    experiment: &str,
    seed: u64,
    rec: &SettingsRecord,
    jobs: &[JobRecord],
) -> Result<StudyReport, DelayedError> {
    match experiment {
        study1::NAME => study1::aggregate(seed, rec, jobs),
        study2::NAME => study2::aggregate(seed, rec, jobs),
        _ => Err(DelayedError::Usage(format!(
            "`{experiment}` is not a delayed study"
        ))),
    }
}

/// The first setting in which `a` and `b` differ, as `name: b vs a`.
fn settings_difference(a: &SettingsRecord, b: &SettingsRecord) -> Option<String> {
    if a == b {
        return None;
    }
    if let (Ok(serde_json::Value::Object(ma)), Ok(serde_json::Value::Object(mb))) =
        (serde_json::to_value(a), serde_json::to_value(b))
    {
        for (k, va) in &ma {
            let vb = mb.get(k).unwrap_or(&serde_json::Value::Null);
            if vb != va {
                return Some(format!("{k}: {vb} vs {va}"));
            }
        }
    }
    Some("settings".to_string())
}

/// Joins the shards `parts` (file name, report) of one delayed study into the report
/// of the unsharded run (see the module docs).
///
/// # Errors
/// A message saying what differs (experiment, seed, a setting, the shard count), which
/// shard is given twice or missing, or which job is duplicated or missing.
pub fn merge(parts: &[(String, ShardReport)]) -> Result<StudyReport, String> {
    let Some((first_name, first)) = parts.first() else {
        return Err("merge-results: no reports given".into());
    };
    let f = &first.report;
    let shard_of = |name: &str, p: &ShardReport| {
        p.shard.ok_or_else(|| {
            format!(
                "{name}: not a shard (no `shard` and per-job outcomes; run the study with \
                 --shard i/n to merge it)"
            )
        })
    };
    let count = shard_of(first_name, first)?.count;
    let mut seen: Vec<u32> = Vec::new();
    for (name, p) in parts {
        let s = shard_of(name, p)?;
        let r = &p.report;
        let differs = |what: String| {
            Err(format!(
                "{name} and {first_name} are not shards of one run: {what} differs"
            ))
        };
        if r.experiment != f.experiment {
            return differs(format!("experiment ({} vs {})", r.experiment, f.experiment));
        }
        if r.seed != f.seed {
            return differs(format!("seed ({} vs {})", r.seed, f.seed));
        }
        if let Some(d) = settings_difference(&f.settings, &r.settings) {
            return differs(format!("the settings ({d})"));
        }
        if s.count != count {
            return differs(format!("shard count (/{} vs /{count})", s.count));
        }
        if s.index >= s.count {
            return Err(format!(
                "{name}: shard {}/{} does not exist",
                s.index, s.count
            ));
        }
        if seen.contains(&s.index) {
            return Err(format!("{name}: shard {}/{} given twice", s.index, s.count));
        }
        seen.push(s.index);
        let shard = Shard {
            index: s.index,
            count: s.count,
        };
        if let Some(j) = p.jobs.iter().find(|j| !shard.takes(j.job)) {
            return Err(format!(
                "{name}: job {} does not belong to shard {shard}",
                j.job
            ));
        }
    }
    let missing: Vec<String> = (0..count)
        .filter(|i| !seen.contains(i))
        .map(|i| format!("{i}/{count}"))
        .collect();
    if !missing.is_empty() {
        return Err(format!(
            "merge-results: shards {} are missing",
            missing.join(", ")
        ));
    }
    let mut jobs: Vec<JobRecord> = parts.iter().flat_map(|(_, p)| p.jobs.clone()).collect();
    jobs.sort_by_key(|j| j.job);
    if let Some(w) = jobs.windows(2).find(|w| w[0].job == w[1].job) {
        return Err(format!(
            "merge-results: job {} appears more than once",
            w[0].job
        ));
    }
    let total = job_count(&f.experiment, &f.settings).map_err(|e| e.to_string())?;
    if jobs.len() as u64 != total || jobs.iter().any(|j| j.job >= total) {
        return Err(format!(
            "merge-results: {} of {total} jobs present after merging",
            jobs.len()
        ));
    }
    aggregate(&f.experiment, f.seed, &f.settings, &jobs).map_err(|e| e.to_string())
}
