//! Experiment reports: the data ([`Report`], one [`VariantReport`] per variant), its
//! JSON form ([`json`]), the per-run CSV ([`csv`]), the Markdown report beside the
//! thesis' tables ([`markdown`]), statistics ([`stats`]) and pictures ([`plots`]).
//!
//! The JSON shape (docs/EXPERIMENTS.md has the schema): top-level `experiment`,
//! `seed`, `tick_limit`, `optimal_ticks`, then extras (`world`, `light_count`,
//! `runs_per_variant`, `transport`, `goal`, `curve_bucket`, `shard`), then
//! `variants`, each `{name, runs, successes, mean_ticks, sd_ticks, ticks,
//! furthest_light, …per-run extras}`; with `--laps N > 1` also `laps` and, per
//! variant, `lap_results` ([`laps`]). Per-run arrays are in run-index order. Nothing in
//! it depends on timing, `--jobs` or the shard split: [`merge`] of all shards equals
//! the unsharded report exactly.

pub mod csv;
pub mod json;
pub mod laps;
pub mod markdown;
pub mod plots;
pub mod stats;

use serde::{Deserialize, Serialize};

use crate::study::Variant;

/// Which shard a report holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct ShardInfo {
    /// `i` of `--shard i/n`.
    pub index: u32,
    /// `n`.
    pub count: u32,
}

/// One run, as summarised for reports.
#[derive(Clone, Debug, PartialEq)]
pub struct RunRecord {
    /// Run index within its variant.
    pub index: u32,
    /// Its seed ([`crate::runner::run_seed`]).
    pub seed: u64,
    /// Goal met.
    pub success: bool,
    /// Ticks to the goal (success) or ticks stepped (failure).
    pub ticks: u32,
    /// Ticks stepped in all (more than `ticks` when the run went on after success).
    pub ticks_run: u32,
    /// Lights extinguished.
    pub furthest_light: u32,
    /// Tick at which each light went out.
    pub light_ticks: Vec<u32>,
    /// Bumping steps.
    pub bumps: u32,
    /// Ticks each module / expert drove.
    pub module_ticks: Vec<u32>,
    /// Ticks each critic policy (touch, range, light) punished.
    pub punished_by: [u32; 3],
    /// Rewards per curve bucket.
    pub reward_curve: Vec<u32>,
    /// Punishments per curve bucket.
    pub punish_curve: Vec<u32>,
    /// Board restarts after faults.
    pub restarts: u32,
    /// What a byte-stream link counted in this run (`None` on other links).
    pub link: Option<crate::link::LinkStats>,
    /// `--laps`: ticks of each completed lap (empty for a one-lap run).
    pub lap_ticks: Vec<u32>,
    /// `--laps`: each completed lap's reference optimum from its start pose.
    pub lap_optimal_ticks: Vec<Option<u32>>,
}

/// One variant's results (JSON object of `variants`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct VariantReport {
    /// Variant name.
    pub name: String,
    /// Runs in this report.
    pub runs: u32,
    /// Successful runs.
    pub successes: u32,
    /// Mean ticks over successful runs (`null` if none).
    pub mean_ticks: Option<f64>,
    /// Sample s.d. of ticks over successful runs (`null` if fewer than two).
    pub sd_ticks: Option<f64>,
    /// Per run: ticks to success, `null` for a failure.
    pub ticks: Vec<Option<u32>>,
    /// Per run: lights extinguished.
    pub furthest_light: Vec<u32>,
    /// The controller kind.
    pub controller: String,
    /// Crill's fig. 13 reading.
    pub module_training: String,
    /// ME / MERGe gate rule.
    pub gate_rule: String,
    /// Per run: run index within the variant.
    pub run_index: Vec<u32>,
    /// Per run: seed.
    pub run_seeds: Vec<u64>,
    /// Per run: ticks stepped in all.
    pub ticks_run: Vec<u32>,
    /// Per run: the tick each light went out.
    pub light_ticks: Vec<Vec<u32>>,
    /// Per run: bumping steps.
    pub bumps: Vec<u32>,
    /// Per run: ticks each module / expert drove.
    pub module_ticks: Vec<Vec<u32>>,
    /// Per run: ticks each critic policy (touch, range, light) punished.
    #[serde(default)]
    pub punished_by: Vec<[u32; 3]>,
    /// Per run: rewards per curve bucket.
    pub reward_curve: Vec<Vec<u32>>,
    /// Per run: punishments per curve bucket.
    pub punish_curve: Vec<Vec<u32>>,
    /// Per run: board restarts after faults.
    pub restarts: Vec<u32>,
    /// Per run: what a byte-stream link counted (retries, CRC drops, resyncs, stale
    /// replies, injected faults); absent for other links.
    #[serde(default, skip_serializing_if = "no_link_stats")]
    pub link: Vec<Option<crate::link::LinkStats>>,
    /// `--laps N > 1`: per-run laps and per-lap summaries; absent for one lap.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lap_results: Option<laps::VariantLaps>,
}

fn no_link_stats(v: &[Option<crate::link::LinkStats>]) -> bool {
    v.iter().all(Option::is_none)
}

impl VariantReport {
    /// Builds the report of `variant` from its runs (sorted by run index here).
    pub fn from_runs(variant: &Variant, runs: Vec<RunRecord>) -> VariantReport {
        Self::build(
            variant.name.to_string(),
            variant.kind.name().to_string(),
            variant.config.module_training.name().to_string(),
            variant.config.gate_rule.name().to_string(),
            runs,
        )
    }

    fn build(
        name: String,
        controller: String,
        module_training: String,
        gate_rule: String,
        mut runs: Vec<RunRecord>,
    ) -> VariantReport {
        runs.sort_by_key(|r| r.index);
        let ok: Vec<f64> = runs
            .iter()
            .filter(|r| r.success)
            .map(|r| f64::from(r.ticks))
            .collect();
        VariantReport {
            name,
            runs: u32::try_from(runs.len()).unwrap_or(u32::MAX),
            successes: u32::try_from(ok.len()).unwrap_or(u32::MAX),
            mean_ticks: stats::mean(&ok),
            sd_ticks: stats::sd(&ok),
            ticks: runs.iter().map(|r| r.success.then_some(r.ticks)).collect(),
            furthest_light: runs.iter().map(|r| r.furthest_light).collect(),
            controller,
            module_training,
            gate_rule,
            run_index: runs.iter().map(|r| r.index).collect(),
            run_seeds: runs.iter().map(|r| r.seed).collect(),
            ticks_run: runs.iter().map(|r| r.ticks_run).collect(),
            light_ticks: runs.iter().map(|r| r.light_ticks.clone()).collect(),
            bumps: runs.iter().map(|r| r.bumps).collect(),
            module_ticks: runs.iter().map(|r| r.module_ticks.clone()).collect(),
            punished_by: runs.iter().map(|r| r.punished_by).collect(),
            reward_curve: runs.iter().map(|r| r.reward_curve.clone()).collect(),
            punish_curve: runs.iter().map(|r| r.punish_curve.clone()).collect(),
            restarts: runs.iter().map(|r| r.restarts).collect(),
            link: runs.iter().map(|r| r.link).collect(),
            lap_results: None,
        }
    }

    /// The runs back as records (for merging).
    ///
    /// # Errors
    /// When the per-run arrays have different lengths (a hand-edited file).
    pub fn records(&self) -> Result<Vec<RunRecord>, String> {
        let n = self.run_index.len();
        let lens = [
            self.ticks.len(),
            self.furthest_light.len(),
            self.run_seeds.len(),
            self.ticks_run.len(),
            self.light_ticks.len(),
            self.bumps.len(),
            self.module_ticks.len(),
            // Reports written before `punished_by` existed have none (read as zeros).
            if self.punished_by.is_empty() {
                n
            } else {
                self.punished_by.len()
            },
            self.reward_curve.len(),
            self.punish_curve.len(),
            self.restarts.len(),
        ];
        let lap_lens_ok = self
            .lap_results
            .as_ref()
            .is_none_or(|l| l.ticks.len() == n && l.optimal_ticks.len() == n);
        if lens.iter().any(|&l| l != n) || self.runs as usize != n || !lap_lens_ok {
            return Err(format!(
                "variant {}: per-run arrays of different lengths",
                self.name
            ));
        }
        Ok((0..n)
            .map(|i| RunRecord {
                index: self.run_index[i],
                seed: self.run_seeds[i],
                success: self.ticks[i].is_some(),
                ticks: self.ticks[i].unwrap_or(self.ticks_run[i]),
                ticks_run: self.ticks_run[i],
                furthest_light: self.furthest_light[i],
                light_ticks: self.light_ticks[i].clone(),
                bumps: self.bumps[i],
                module_ticks: self.module_ticks[i].clone(),
                punished_by: self.punished_by.get(i).copied().unwrap_or_default(),
                reward_curve: self.reward_curve[i].clone(),
                punish_curve: self.punish_curve[i].clone(),
                restarts: self.restarts[i],
                link: self.link.get(i).copied().flatten(),
                lap_ticks: self
                    .lap_results
                    .as_ref()
                    .and_then(|l| l.ticks.get(i).cloned())
                    .unwrap_or_default(),
                lap_optimal_ticks: self
                    .lap_results
                    .as_ref()
                    .and_then(|l| l.optimal_ticks.get(i).cloned())
                    .unwrap_or_default(),
            })
            .collect())
    }

    /// Ticks of the successful runs.
    pub fn success_ticks(&self) -> Vec<f64> {
        self.ticks.iter().flatten().map(|&t| f64::from(t)).collect()
    }

    /// Success rate in `[0, 1]` (0 with no runs).
    pub fn success_rate(&self) -> f64 {
        if self.runs == 0 {
            0.0
        } else {
            f64::from(self.successes) / f64::from(self.runs)
        }
    }

    /// The run closest to the median ticks (successful runs if any, else all runs by
    /// ticks stepped); ties go to the lower run index. `None` with no runs.
    pub fn typical_run(&self) -> Option<u32> {
        let recs = self.records().ok()?;
        let pool: Vec<&RunRecord> = if recs.iter().any(|r| r.success) {
            recs.iter().filter(|r| r.success).collect()
        } else {
            recs.iter().collect()
        };
        let xs: Vec<f64> = pool.iter().map(|r| f64::from(r.ticks)).collect();
        let med = stats::median(&xs)?;
        pool.iter()
            .min_by(|a, b| {
                let da = (f64::from(a.ticks) - med).abs();
                let db = (f64::from(b.ticks) - med).abs();
                da.total_cmp(&db).then(a.index.cmp(&b.index))
            })
            .map(|r| r.index)
    }
}

/// A whole experiment's report (the JSON document).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Report {
    /// `crill`, `merge`, `meeden`.
    pub experiment: String,
    /// Master seed.
    pub seed: u64,
    /// Tick limit.
    pub tick_limit: u32,
    /// The world's reference optimum (ticks), if it has one.
    pub optimal_ticks: Option<u32>,
    /// World name.
    pub world: String,
    /// Where the world came from: `builtin:NAME` or the world file's path.
    pub world_origin: String,
    /// What the world is ([`crate::world::World::content_hash`]): shards merge when
    /// their hashes agree, whatever path named the world (absent in reports written
    /// before it existed: then `world_origin` is compared).
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub world_hash: String,
    /// Lights in the world.
    pub light_count: u32,
    /// Runs per variant of the whole experiment (all shards).
    pub runs_per_variant: u32,
    /// Transport used.
    pub transport: String,
    /// The success criterion.
    pub goal: String,
    /// Ticks per learning-curve bucket.
    pub curve_bucket: u32,
    /// Configuration changes applied to every variant (`--set KEY=VALUE`).
    pub overrides: Vec<String>,
    /// The shard this report holds (`null`: all runs).
    pub shard: Option<ShardInfo>,
    /// One entry per variant, in the experiment's order.
    pub variants: Vec<VariantReport>,
    /// Laps of the light sequence per run (`--laps`; absent = 1).
    #[serde(default = "one_lap", skip_serializing_if = "is_one_lap")]
    pub laps: u32,
}

fn one_lap() -> u32 {
    1
}

fn is_one_lap(n: &u32) -> bool {
    *n == 1
}

impl Report {
    /// The variant called `name`.
    pub fn variant(&self, name: &str) -> Option<&VariantReport> {
        self.variants.iter().find(|v| v.name == name)
    }
}

/// Joins shard reports into one. Refuses reports of different experiments, seeds,
/// tick limits, worlds, run counts, transports, goals, variants or shard counts, a
/// shard given twice, and a set that misses runs; the result of merging all shards
/// equals the unsharded run's report.
///
/// # Errors
/// A message saying what differs or what is missing.
pub fn merge(parts: &[(String, Report)]) -> Result<Report, String> {
    let Some((first_name, first)) = parts.first() else {
        return Err("merge-results: no reports given".into());
    };
    let mut seen = Vec::new();
    for (name, r) in parts {
        same_experiment(first_name, first, name, r)?;
        let s = r.shard.unwrap_or(ShardInfo { index: 0, count: 1 });
        if seen.contains(&s.index) {
            return Err(format!("{name}: shard {}/{} given twice", s.index, s.count));
        }
        seen.push(s.index);
    }
    let count = first.shard.map_or(1, |s| s.count);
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
    let variants = (0..first.variants.len())
        .map(|vi| merge_variant(parts, vi, first.laps))
        .collect::<Result<Vec<_>, _>>()?;
    Ok(Report {
        shard: None,
        variants,
        ..first.clone()
    })
}

/// Whether report `r` (file `name`) is a shard of the same experiment as `first`:
/// the same settings, variants and shard count.
fn same_experiment(first_name: &str, first: &Report, name: &str, r: &Report) -> Result<(), String> {
    let differs = |what: &str, a: String, b: String| {
        Err(format!(
            "{name} and {first_name} are not shards of one experiment: {what} differs ({b} vs {a})"
        ))
    };
    let names = |r: &Report| {
        r.variants
            .iter()
            .map(|v| v.name.clone())
            .collect::<Vec<_>>()
    };
    let s = r.shard.unwrap_or(ShardInfo { index: 0, count: 1 });
    let f = first.shard.unwrap_or(ShardInfo { index: 0, count: 1 });
    // (what, same, first's, this one's)
    let checks = [
        (
            "experiment",
            r.experiment == first.experiment,
            first.experiment.clone(),
            r.experiment.clone(),
        ),
        (
            "seed",
            r.seed == first.seed,
            first.seed.to_string(),
            r.seed.to_string(),
        ),
        (
            "tick_limit",
            r.tick_limit == first.tick_limit,
            first.tick_limit.to_string(),
            r.tick_limit.to_string(),
        ),
        (
            "world",
            same_world(first, r),
            world_text(first),
            world_text(r),
        ),
        (
            "runs_per_variant",
            r.runs_per_variant == first.runs_per_variant,
            first.runs_per_variant.to_string(),
            r.runs_per_variant.to_string(),
        ),
        (
            "transport",
            r.transport == first.transport,
            first.transport.clone(),
            r.transport.clone(),
        ),
        (
            "goal",
            r.goal == first.goal,
            first.goal.clone(),
            r.goal.clone(),
        ),
        (
            "overrides",
            r.overrides == first.overrides,
            first.overrides.join(" "),
            r.overrides.join(" "),
        ),
        (
            "laps",
            r.laps == first.laps,
            first.laps.to_string(),
            r.laps.to_string(),
        ),
        (
            "curve_bucket",
            r.curve_bucket == first.curve_bucket,
            first.curve_bucket.to_string(),
            r.curve_bucket.to_string(),
        ),
        (
            "variants",
            names(r) == names(first),
            names(first).join(","),
            names(r).join(","),
        ),
        (
            "shard count",
            s.count == f.count,
            format!("/{}", f.count),
            format!("/{}", s.count),
        ),
    ];
    for (what, same, a, b) in checks {
        if !same {
            return differs(what, a, b);
        }
    }
    Ok(())
}

/// Whether two reports ran on one world: by content when both have a hash, else by
/// name and origin.
fn same_world(a: &Report, b: &Report) -> bool {
    if a.world_hash.is_empty() || b.world_hash.is_empty() {
        a.world == b.world && a.world_origin == b.world_origin
    } else {
        a.world_hash == b.world_hash
    }
}

/// The world in a message: its origin and hash.
fn world_text(r: &Report) -> String {
    if r.world_hash.is_empty() {
        r.world_origin.clone()
    } else {
        format!("{} with world_hash {}", r.world_origin, r.world_hash)
    }
}

/// Variant `vi` joined over all shards, its runs in index order.
fn merge_variant(
    parts: &[(String, Report)],
    vi: usize,
    laps: u32,
) -> Result<VariantReport, String> {
    let (first_name, first) = &parts[0];
    let v0 = &first.variants[vi];
    let mut recs = Vec::new();
    for (name, r) in parts {
        let v = &r.variants[vi];
        if v.controller != v0.controller
            || v.module_training != v0.module_training
            || v.gate_rule != v0.gate_rule
        {
            return Err(format!(
                "{name}: variant {} has another configuration than in {first_name}",
                v.name
            ));
        }
        recs.extend(v.records().map_err(|e| format!("{name}: {e}"))?);
    }
    let mut idx: Vec<u32> = recs.iter().map(|r| r.index).collect();
    idx.sort_unstable();
    idx.dedup();
    if idx.len() != recs.len() {
        return Err(format!(
            "variant {}: a run appears in more than one shard",
            v0.name
        ));
    }
    if recs.len() != first.runs_per_variant as usize {
        return Err(format!(
            "variant {}: {} of {} runs present after merging",
            v0.name,
            recs.len(),
            first.runs_per_variant
        ));
    }
    let lap_results = laps::VariantLaps::from_records(&recs, laps);
    let mut v = VariantReport::build(
        v0.name.clone(),
        v0.controller.clone(),
        v0.module_training.clone(),
        v0.gate_rule.clone(),
        recs,
    );
    v.lap_results = lap_results;
    Ok(v)
}
