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

use serde::{Deserialize, Serialize};

use crate::report::ShardInfo;
use crate::runner::Shard;

use super::closed_loop::TestOutcome;
use super::experiment::{DelayedError, JobOutput, SettingsRecord, StudyReport};
use super::{study1, study2};

/// One job's raw outcomes, as a shard's JSON carries them.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct JobRecord {
    /// The job's global number (module docs).
    pub job: u64,
    /// `tests[i]`: test spec `i` in worlds A and B (phase-2 net), in the study's test
    /// order (study 1: by lateral; study 2: by go step, then lateral).
    pub tests: Vec<[TestOutcome; 2]>,
    /// The phase-1 checks in worlds A and B.
    pub phase1: [TestOutcome; 2],
    /// Phase-2 training at the end: frames of the training sets.
    pub train_frames: usize,
    /// Of them, frames whose thresholded motor bits were wrong.
    pub train_wrong_frames: usize,
}

impl JobRecord {
    /// The record of job `job`'s output.
    pub fn new(job: u64, out: JobOutput) -> JobRecord {
        let end = out.phase2_report.end;
        JobRecord {
            job,
            tests: out.tests,
            phase1: out.phase1,
            train_frames: end.frames,
            train_wrong_frames: end.wrong_frames,
        }
    }

    /// The phase-2 net's teacher-forced wrong frames / frames.
    pub fn train_wrong(&self) -> f64 {
        self.train_wrong_frames as f64 / self.train_frames.max(1) as f64
    }
}

/// A shard's JSON: the study report of its jobs, the shard and the jobs' outcomes. A
/// report without `shard` is an unsharded run's (it cannot be merged).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ShardReport {
    /// The report of this shard's jobs only.
    #[serde(flatten)]
    pub report: StudyReport,
    /// Which shard.
    #[serde(default)]
    pub shard: Option<ShardInfo>,
    /// Its jobs, by number.
    #[serde(default)]
    pub jobs: Vec<JobRecord>,
}

impl ShardReport {
    /// A shard `shard` of `report`'s study with `jobs`.
    pub fn new(report: StudyReport, shard: Shard, jobs: Vec<JobRecord>) -> ShardReport {
        ShardReport {
            report,
            shard: Some(ShardInfo {
                index: shard.index,
                count: shard.count,
            }),
            jobs,
        }
    }

    /// The JSON text (pretty, trailing newline; deterministic).
    pub fn to_json(&self) -> String {
        // Serialising plain data cannot fail.
        let mut s = serde_json::to_string_pretty(self).unwrap_or_default();
        s.push('\n');
        s
    }

    /// Writes the JSON to `dest` (`-` = stdout).
    ///
    /// # Errors
    /// A message naming the file.
    pub fn write_json(&self, dest: &str) -> Result<(), DelayedError> {
        let text = self.to_json();
        if dest == "-" {
            use std::io::Write;
            let mut out = std::io::stdout().lock();
            out.write_all(text.as_bytes())
                .and_then(|()| out.flush())
                .map_err(|e| DelayedError::Io(format!("cannot write JSON to stdout: {e}")))
        } else {
            std::fs::write(dest, text)
                .map_err(|e| DelayedError::Io(format!("cannot write {dest}: {e}")))
        }
    }

    /// Parses a shard's (or a study's) JSON.
    ///
    /// # Errors
    /// serde_json's message.
    pub fn parse(text: &str) -> Result<ShardReport, String> {
        serde_json::from_str(text).map_err(|e| format!("not a delayed-study report: {e}"))
    }

    /// Reads a shard's JSON file.
    ///
    /// # Errors
    /// The file cannot be read or parsed (the message names it).
    pub fn read(path: &Path) -> Result<ShardReport, String> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
        Self::parse(&text).map_err(|e| format!("{}: {e}", path.display()))
    }
}

/// Whether the JSON file at `path` is a delayed study's report (its `experiment` is
/// `delayed-1` or `delayed-2`); `false` when it cannot be read.
pub fn is_delayed_report(path: &Path) -> bool {
    std::fs::read_to_string(path)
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
