//! What a shard of a delayed study records: every job's raw outcomes ([`JobRecord`])
//! and the shard's report ([`ShardReport`]); [`super::shards`] joins shards into the
//! unsharded report. Below `study1` / `study2` (which write these) and `shards` (which
//! reads them), so neither depends on the other's way round.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::report::ShardInfo;
use crate::runner::Shard;

use super::closed_loop::TestOutcome;
use super::experiment::{DelayedError, JobOutput, StudyReport, json_text, write_text};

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
        json_text(self)
    }

    /// Writes the JSON to `dest` (`-` = stdout).
    ///
    /// # Errors
    /// A message naming the file.
    pub fn write_json(&self, dest: &str) -> Result<(), DelayedError> {
        write_text(&self.to_json(), dest)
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
        let text = crate::limits::read_result_file(path)?;
        Self::parse(&text).map_err(|e| format!("{}: {e}", path.display()))
    }
}
