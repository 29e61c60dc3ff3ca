//! The thesis' studies as reproducible experiments: [`crill`] (table 2), [`merge`]
//! (table 6) and [`meeden`] (the 1-D validation), on the one runner
//! ([`crate::runner`], which the delayed studies use too).
//!
//! An [`Experiment`] is a list of [`Variant`]s (a controller kind plus its
//! configuration), a default world, a success [`Goal`] and the thesis' numbers to
//! compare with. [`run`] executes `runs` runs of every selected variant:
//!
//! - **Numbering.** Runs are numbered globally over the selected variants in the
//!   experiment's order: run `r` of the variant at position `v` has global index
//!   `v · runs + r` ([`crate::runner::shard_runs`]). `--shard i/n` takes the runs whose
//!   global index `% n == i`.
//! - **Seeds.** Each run's seed is derived from (`--seed`, variant name, run index)
//!   only ([`run_seed`]), so a run's result does not depend on `--jobs`, on the shard
//!   split, or on which other variants were selected; the same variant name gets the
//!   same runs in every experiment (table 6's Crill-MLP row is table 2's).
//! - **Parallelism.** [`crate::runner::par_map`] runs them on `--jobs J` threads, one
//!   run per task; each run opens its own transport; results come back in run order,
//!   so the report is the same whatever the interleaving.
//! - **Tick limit.** `--tick-limit` (default: the world's `max_ticks`, else 10,000) is
//!   the one authority: the world's own `max_ticks` is lifted so a larger limit is
//!   honoured. With `--laps N` it is the limit of each lap.
//! - **Laps.** `--laps N` (light-sequence studies; [`laps`]) runs the sequence `N`
//!   times, each lap from where the last ended, with what the controller learned;
//!   each lap's optimum is computed from its own start pose.

pub mod crill;
pub mod laps;
pub mod meeden;
pub mod merge;
pub mod noise;

use std::path::Path;

use protocol::{ControllerConfig, ControllerKind};

use crate::link::{self, DriverError, Goal, RunOptions, RunResult, RunSpec, TransportKind};
use crate::report::{Report, RunRecord, ShardInfo, VariantReport};
use crate::runner::{Progress, par_map, shard_runs};
pub use crate::runner::{Shard, default_jobs, run_seed, sim_seed};
use crate::world::World;

pub use crate::study::{Experiment, ThesisRow, Variant};

/// The experiments by name.
pub const NAMES: [&str; 3] = ["crill", "merge", "meeden"];

/// The experiment called `name` (see [`NAMES`]).
pub fn experiment(name: &str) -> Option<Experiment> {
    match name {
        "crill" => Some(crill::experiment()),
        "merge" => Some(merge::experiment()),
        "meeden" => Some(meeden::experiment()),
        _ => None,
    }
}

/// How to run an experiment.
#[derive(Clone, Debug, PartialEq)]
pub struct Settings {
    /// Runs per variant.
    pub runs: u32,
    /// Master seed.
    pub seed: u64,
    /// Tick limit (`None`: the world's `max_ticks`, else 10,000).
    pub tick_limit: Option<u32>,
    /// Worker threads (≥ 1).
    pub jobs: usize,
    /// Which runs this process does.
    pub shard: Shard,
    /// World name or file (`None`: the experiment's default).
    pub world: Option<String>,
    /// Variant subset (`None`: all).
    pub variants: Option<Vec<String>>,
    /// Transport.
    pub transport: TransportKind,
    /// Controller checkpoints every N ticks (`None`: none).
    pub checkpoint_every: Option<u32>,
    /// Configuration changes applied to every selected variant.
    pub overrides: ConfigOverrides,
    /// Show a progress bar (only drawn when stderr is a terminal).
    pub progress: bool,
    /// Laps of the light sequence per run (`--laps`; 1 = the thesis' single run).
    pub laps: u32,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            runs: 12,
            seed: 1,
            tick_limit: None,
            jobs: default_jobs(),
            shard: Shard::WHOLE,
            world: None,
            variants: None,
            transport: TransportKind::InProc,
            checkpoint_every: None,
            overrides: ConfigOverrides::default(),
            progress: true,
            laps: 1,
        }
    }
}

/// Why an experiment could not run.
#[derive(Debug)]
pub enum ExperimentError {
    /// Bad arguments (unknown variant, world, …).
    Usage(String),
    /// A run failed (not: did not succeed — failed to execute).
    Run {
        /// Variant.
        variant: String,
        /// Run index within the variant.
        run: u32,
        /// What failed.
        error: DriverError,
    },
    /// The transport could not be opened.
    Transport(link::LinkError),
    /// Writing or reading a file failed.
    Io(String),
}

impl std::fmt::Display for ExperimentError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ExperimentError::Usage(s) | ExperimentError::Io(s) => f.write_str(s),
            ExperimentError::Run {
                variant,
                run,
                error,
            } => write!(f, "{variant} run {run}: {error}"),
            ExperimentError::Transport(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for ExperimentError {}

impl From<crate::runner::PoolError> for ExperimentError {
    fn from(e: crate::runner::PoolError) -> Self {
        ExperimentError::Io(e.to_string())
    }
}

/// The world of an experiment with its `max_ticks` lifted (the tick limit governs),
/// and the tick limit to use.
///
/// # Errors
/// [`ExperimentError::Usage`] if the world cannot be had.
pub fn resolve_world(
    exp: &Experiment,
    world: Option<&str>,
    tick_limit: Option<u32>,
) -> Result<(World, u32), ExperimentError> {
    let name = world.unwrap_or(exp.default_world);
    let w = World::resolve(name).map_err(|e| ExperimentError::Usage(format!("--world: {e}")))?;
    let limit = tick_limit
        .or_else(|| w.max_ticks.and_then(|m| u32::try_from(m).ok()))
        .or(exp.default_tick_limit)
        .unwrap_or(10_000);
    if limit == 0 {
        return Err(ExperimentError::Usage(
            "--tick-limit must be at least 1".into(),
        ));
    }
    if limit > crate::limits::MAX_TICK_LIMIT {
        return Err(ExperimentError::Usage(format!(
            "tick limit {limit} (from {}) is above the bound {} (docs/EXPERIMENTS.md \"Bounds\")",
            if tick_limit.is_some() {
                "--tick-limit".to_string()
            } else {
                format!("the max_ticks of world {name}")
            },
            crate::limits::MAX_TICK_LIMIT
        )));
    }
    let mut d = w.desc().clone();
    d.max_ticks = None;
    let w = World::from_desc(d).map_err(|errs| {
        ExperimentError::Usage(format!(
            "--world {name}: {}",
            errs.iter()
                .map(|e| e.to_string())
                .collect::<Vec<_>>()
                .join("; ")
        ))
    })?;
    Ok((w, limit))
}

/// The variants selected by `--variants` (in the experiment's order).
///
/// # Errors
/// [`ExperimentError::Usage`] naming an unknown variant and the known ones.
pub fn select_variants<'a>(
    exp: &'a Experiment,
    names: Option<&[String]>,
) -> Result<Vec<&'a Variant>, ExperimentError> {
    let Some(names) = names else {
        return Ok(exp.variants.iter().collect());
    };
    for n in names {
        if exp.variant(n).is_none() {
            return Err(ExperimentError::Usage(format!(
                "--variants: `{n}` is not a variant of `{}` (variants: {})",
                exp.name,
                exp.variants
                    .iter()
                    .map(|v| v.name)
                    .collect::<Vec<_>>()
                    .join(", ")
            )));
        }
    }
    let sel: Vec<&Variant> = exp
        .variants
        .iter()
        .filter(|v| names.iter().any(|n| n == v.name))
        .collect();
    if sel.is_empty() {
        return Err(ExperimentError::Usage("--variants: none selected".into()));
    }
    Ok(sel)
}

/// The run options of an experiment.
pub fn run_options(exp: &Experiment, tick_limit: u32, checkpoint_every: Option<u32>) -> RunOptions {
    RunOptions {
        tick_limit,
        stop_on_success: exp.stop_on_success,
        record_trajectory: false,
        record_motor: false,
        record_ticks: false,
        curve_bucket: exp.curve_bucket,
        checkpoint_every,
        max_restarts: 3,
        goal: exp.goal,
    }
}

/// The spec of run `index` of `variant`.
pub fn run_spec(world: &World, variant: &Variant, seed: u64, index: u32) -> RunSpec {
    let rs = run_seed(seed, variant.name, index);
    RunSpec {
        world: world.clone(),
        controller: variant.kind,
        config: variant.config,
        controller_seed: rs,
        sim_seed: sim_seed(rs),
        run_id: rs,
    }
}

/// Runs one run on a fresh transport.
///
/// # Errors
/// The transport could not be opened, or the driver failed.
pub fn run_one(
    transport: &TransportKind,
    spec: &RunSpec,
    opts: &RunOptions,
) -> Result<RunResult, ExperimentError> {
    let mut t = transport.open().map_err(ExperimentError::Transport)?;
    link::run(&mut t, spec, opts).map_err(|error| ExperimentError::Run {
        variant: spec.controller.name().to_string(),
        run: 0,
        error,
    })
}

/// Summarises one run for the report.
pub fn record_of(index: u32, seed: u64, r: &RunResult, bucket: u32, modules: usize) -> RunRecord {
    let (reward, punish) = r.curve(bucket);
    let module_ticks = (0..modules)
        .map(|m| r.module_ticks.get(m).copied().unwrap_or(0))
        .collect();
    RunRecord {
        index,
        seed,
        success: r.success,
        ticks: r.ticks,
        ticks_run: r.ticks_run,
        furthest_light: r.furthest_light,
        light_ticks: r.light_ticks.clone(),
        bumps: r.bumps,
        module_ticks,
        punished_by: r.punished_by,
        reward_curve: reward,
        punish_curve: punish,
        restarts: u32::try_from(r.faults.len()).unwrap_or(u32::MAX),
        link: r.link,
        lap_ticks: Vec::new(),
        lap_optimal_ticks: Vec::new(),
    }
}

/// Ticks on which each critic policy (touch, range, light) punished.
pub fn punished_by(verdicts: &[[i8; 3]]) -> [u32; 3] {
    let mut n = [0u32; 3];
    for v in verdicts {
        for (c, x) in n.iter_mut().zip(v.iter()) {
            if *x < 0 {
                *c = c.saturating_add(1);
            }
        }
    }
    n
}

/// Modules / experts a controller kind reports in telemetry.
pub fn module_count(kind: ControllerKind) -> usize {
    match kind {
        ControllerKind::Meeden => 0,
        _ => 3,
    }
}

/// Runs run `r` of `variant` on a fresh transport and summarises it for the report
/// (with `optima`, its laps: [`laps::lap_fields`]); a failure names the variant and
/// the run.
fn run_record(
    exp: &Experiment,
    world: &World,
    variant: &Variant,
    s: &Settings,
    opts: &RunOptions,
    optima: Option<&laps::LapOptima>,
    r: u32,
) -> Result<RunRecord, ExperimentError> {
    let spec = run_spec(world, variant, s.seed, r);
    let res = run_one(&s.transport, &spec, opts).map_err(|e| match e {
        ExperimentError::Run { error, .. } => ExperimentError::Run {
            variant: variant.name.to_string(),
            run: r,
            error,
        },
        e => e,
    })?;
    FINISHED_RUNS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let mut rec = record_of(
        r,
        spec.controller_seed,
        &res,
        exp.curve_bucket,
        module_count(variant.kind),
    );
    if let Some(optima) = optima {
        (rec.lap_ticks, rec.lap_optimal_ticks) = laps::lap_fields(&res, optima);
    }
    Ok(rec)
}

/// Runs of this process that finished (for the message after an interrupt).
static FINISHED_RUNS: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);

/// How many runs of this process's experiments finished so far.
pub fn finished_runs() -> u64 {
    FINISHED_RUNS.load(std::sync::atomic::Ordering::Relaxed)
}

/// Runs the experiment (this process's shard of it) and returns its report.
///
/// # Errors
/// Bad settings, or a run that failed to execute (the first one, in run order).
pub fn run(exp: &Experiment, s: &Settings) -> Result<Report, ExperimentError> {
    if s.runs == 0 {
        return Err(ExperimentError::Usage("--runs must be at least 1".into()));
    }
    if s.runs > crate::limits::MAX_RUNS {
        return Err(ExperimentError::Usage(format!(
            "--runs {}: at most {} runs per variant (docs/EXPERIMENTS.md \"Bounds\")",
            s.runs,
            crate::limits::MAX_RUNS
        )));
    }
    laps::check(exp, s.laps)?;
    let (world, tick_limit) = resolve_world(exp, s.world.as_deref(), s.tick_limit)?;
    run_in_world(exp, s, &world, tick_limit)
}

/// [`run`] in a world already resolved (e.g. a copy with sensor models) with its tick
/// limit; `s.world` is not read.
///
/// # Errors
/// As [`run`].
pub fn run_in_world(
    exp: &Experiment,
    s: &Settings,
    world: &World,
    tick_limit: u32,
) -> Result<Report, ExperimentError> {
    if s.runs == 0 {
        return Err(ExperimentError::Usage("--runs must be at least 1".into()));
    }
    let variants: Vec<Variant> = select_variants(exp, s.variants.as_deref())?
        .into_iter()
        .map(|v| {
            let mut v = v.clone();
            s.overrides.apply(&mut v.config);
            link::layout::fit_odometry(world, &mut v.config)
                .map_err(|e| ExperimentError::Usage(format!("variant {}: {e}", v.name)))?;
            Ok(v)
        })
        .collect::<Result<_, ExperimentError>>()?;
    let variants: Vec<&Variant> = variants.iter().collect();
    for v in &variants {
        link::layout::check(world, v.kind, &v.config)
            .map_err(|e| ExperimentError::Usage(format!("variant {}: {e}", v.name)))?;
    }
    check_report_size(s.runs, variants.len(), tick_limit, exp.curve_bucket)?;
    // fail fast on an unavailable transport (for shm without starting a firmware)
    s.transport
        .preflight()
        .map_err(ExperimentError::Transport)?;
    let mut opts = run_options(exp, tick_limit, s.checkpoint_every);
    opts.goal = laps::goal(exp, s.laps);
    let optima = (s.laps > 1).then(|| laps::LapOptima::new(world));

    // (variant position, run index) of every run of this shard, in global order
    let jobs = shard_runs(variants.len(), s.runs, s.shard);
    let progress = Progress {
        enabled: s.progress,
        prefix: exp.name,
        unit: "runs",
    };
    let records = par_map(&jobs, s.jobs, progress, |&(v, r)| {
        run_record(exp, world, variants[v], s, &opts, optima.as_ref(), r)
    })?;
    let mut per_variant: Vec<Vec<RunRecord>> = vec![Vec::new(); variants.len()];
    for (&(v, _), rec) in jobs.iter().zip(records) {
        per_variant[v].push(rec);
    }
    let vreports = variants
        .iter()
        .zip(per_variant)
        .map(|(v, recs)| {
            let laps = crate::report::laps::VariantLaps::from_records(&recs, s.laps);
            let mut vr = VariantReport::from_runs(v, recs);
            vr.lap_results = laps;
            vr
        })
        .collect();
    Ok(Report {
        experiment: exp.name.to_string(),
        seed: s.seed,
        tick_limit,
        optimal_ticks: world.optimal_ticks(),
        world: world.name.clone(),
        world_origin: world.origin.clone(),
        world_hash: world.content_hash(),
        light_count: u32::try_from(world.light_count()).unwrap_or(u32::MAX),
        runs_per_variant: s.runs,
        transport: s.transport.name().to_string(),
        goal: goal_text(&opts.goal),
        curve_bucket: exp.curve_bucket,
        overrides: s.overrides.to_strings(),
        shard: (s.shard != Shard::WHOLE).then_some(ShardInfo {
            index: s.shard.index,
            count: s.shard.count,
        }),
        variants: vreports,
        laps: s.laps,
    })
}

/// Refuses an experiment whose report would hold more learning-curve buckets than
/// [`crate::limits::MAX_REPORT_BUCKETS`] (all shards together: `merge-results` holds
/// them all).
///
/// # Errors
/// [`ExperimentError::Usage`] with the figures and what to lower.
pub fn check_report_size(
    runs: u32,
    variants: usize,
    tick_limit: u32,
    curve_bucket: u32,
) -> Result<(), ExperimentError> {
    let per_run = u64::from(tick_limit).div_ceil(u64::from(curve_bucket.max(1)));
    let total = u64::from(runs)
        .saturating_mul(variants as u64)
        .saturating_mul(per_run);
    if total > crate::limits::MAX_REPORT_BUCKETS {
        return Err(ExperimentError::Usage(format!(
            "--runs {runs} × {variants} variants × {per_run} curve buckets per run (tick limit \
             {tick_limit} / {curve_bucket}) = {total} learning-curve buckets: more than a report \
             holds ({}; docs/EXPERIMENTS.md \"Bounds\"); lower --runs, --tick-limit or select \
             fewer --variants",
            crate::limits::MAX_REPORT_BUCKETS
        )));
    }
    Ok(())
}

/// The goal in words (the report's `goal` field).
pub fn goal_text(g: &Goal) -> String {
    match g {
        Goal::FinalLight => "final-light".to_string(),
        Goal::Laps { laps } => format!(
            "final-light, {laps} laps: the light sequence completed {laps} times, each lap from where the last ended, the tick limit per lap"
        ),
        Goal::Dwell { light, ticks } => {
            format!(
                "dwell: within touching distance of light {} for {ticks} consecutive ticks without a bump",
                light + 1
            )
        }
    }
}

/// Re-runs run `index` of `variant` exactly as the experiment did, recording its
/// trajectory (for the report's pictures). Deterministic: the result equals the
/// original run's.
///
/// # Errors
/// As [`run_one`].
pub fn rerun_with_trajectory(
    exp: &Experiment,
    world: &World,
    tick_limit: u32,
    variant: &Variant,
    overrides: &ConfigOverrides,
    seed: u64,
    index: u32,
) -> Result<RunResult, ExperimentError> {
    rerun_laps_with_trajectory(exp, world, (tick_limit, 1), variant, overrides, seed, index)
}

/// [`rerun_with_trajectory`] of a run of `--laps laps` (`limits` = (tick limit per
/// lap, laps)).
///
/// # Errors
/// As [`run_one`].
pub fn rerun_laps_with_trajectory(
    exp: &Experiment,
    world: &World,
    limits: (u32, u32),
    variant: &Variant,
    overrides: &ConfigOverrides,
    seed: u64,
    index: u32,
) -> Result<RunResult, ExperimentError> {
    let mut variant = variant.clone();
    overrides.apply(&mut variant.config);
    let spec = run_spec(world, &variant, seed, index);
    let mut opts = run_options(exp, limits.0, None);
    opts.goal = laps::goal(exp, limits.1);
    opts.record_trajectory = true;
    run_one(&TransportKind::InProc, &spec, &opts)
}

/// The trajectory of every variant's typical run (the run closest to the median,
/// [`VariantReport::typical_run`]), re-run with its trajectory recorded: deterministic,
/// so it is the run of the report. With the world the report ran on.
///
/// # Errors
/// The report's world cannot be had, its overrides do not parse, or a re-run failed.
pub fn typical_trajectories(
    exp: &Experiment,
    r: &Report,
) -> Result<(World, Vec<(String, crate::world::Trace)>), ExperimentError> {
    let origin = r
        .world_origin
        .strip_prefix("builtin:")
        .unwrap_or(&r.world_origin);
    let (world, limit) = resolve_world(exp, Some(origin), Some(r.tick_limit))?;
    if !r.world_hash.is_empty() && world.content_hash() != r.world_hash {
        return Err(ExperimentError::Usage(format!(
            "{}: the world changed since the report was written (world_hash {} then, {} now); \
             its runs cannot be drawn on it",
            r.world_origin,
            r.world_hash,
            world.content_hash()
        )));
    }
    let ov = ConfigOverrides::parse(&r.overrides).map_err(ExperimentError::Usage)?;
    let mut traces = Vec::new();
    for v in &r.variants {
        let (Some(i), Some(var)) = (v.typical_run(), exp.variant(&v.name)) else {
            continue;
        };
        let res = rerun_laps_with_trajectory(exp, &world, (limit, r.laps), var, &ov, r.seed, i)?;
        if let Some(trace) = res.trace() {
            traces.push((v.name.clone(), trace));
        }
    }
    Ok((world, traces))
}

/// Writes the `--out` directory of a report (report.md, runs.csv, report.json and the
/// pictures, with one typical trajectory per variant).
///
/// # Errors
/// As [`typical_trajectories`], or a file could not be written.
pub fn write_dir(exp: &Experiment, r: &Report, dir: &Path) -> Result<(), ExperimentError> {
    let (world, traces) = typical_trajectories(exp, r)?;
    crate::report::markdown::write_dir(exp, r, dir, &world, &traces).map_err(ExperimentError::Io)
}

/// Changes to every selected variant's configuration (`--set KEY=VALUE`), for
/// investigating why a result holds or not. Recorded in the report (`overrides`).
///
/// Keys: `profile` (`thesis` | `board`: the critic mode, learning rates, initial
/// weights and `heading_cos` of [`ControllerConfig::default`] or
/// [`ControllerConfig::noisy_board`]; keys after it override it), `eta_reward`, `eta_punish`, `init_weight` (numbers),
/// `module_training`
/// (`prose` | `figure13`), `gate_rule` (`posterior` | `share`), `range_threshold`,
/// `light_deadband` (numbers in `[0, 1]`), `light_combine`, `range_combine` (`max` |
/// `min` | `mean` | `sum`), `signal_merge` (`selector` | `priority` | `sum`), `critic`
/// (`thesis` | `robust` | `field`, docs/CONTROLLERS.md §3) and the robust critic's
/// `critic_light_fast`, `critic_light_slow`, `critic_range_fast`, `critic_range_slow`,
/// `critic_noise_rate` (numbers in `(0, 1]`), `critic_light_k`, `critic_range_k`
/// (`[0, 100]`) and `critic_noise_floor` (`[0, 1]`); `critic=field`'s
/// `critic_field_forget` (`(0, 1)`), `critic_field_prior`, `critic_field_noise_rate`
/// (`(0, 1]`), `critic_field_k`, `critic_field_change_k`, `critic_field_raw_k`
/// (`[0, 100]`; docs/CONTROLLERS.md §3b).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ConfigOverrides {
    /// `KEY=VALUE` pairs, validated, in the order given.
    pub pairs: Vec<(String, String)>,
}

impl ConfigOverrides {
    /// Parses and validates `KEY=VALUE` items.
    ///
    /// # Errors
    /// A message naming the bad item and the accepted keys or values.
    pub fn parse(items: &[String]) -> Result<ConfigOverrides, String> {
        let mut o = ConfigOverrides::default();
        for it in items {
            let (k, v) = it
                .split_once('=')
                .ok_or_else(|| format!("--set {it}: expected KEY=VALUE"))?;
            let (k, v) = (k.trim().to_string(), v.trim().to_string());
            let mut probe = ControllerConfig::default();
            apply_one(&mut probe, &k, &v)?;
            o.pairs.push((k, v));
        }
        Ok(o)
    }

    /// Applies the overrides to `cfg`.
    pub fn apply(&self, cfg: &mut ControllerConfig) {
        for (k, v) in &self.pairs {
            // validated in `parse`
            let _ = apply_one(cfg, k, v);
        }
    }

    /// `KEY=VALUE` strings (the report's `overrides`).
    pub fn to_strings(&self) -> Vec<String> {
        self.pairs.iter().map(|(k, v)| format!("{k}={v}")).collect()
    }
}

fn apply_one(cfg: &mut ControllerConfig, k: &str, v: &str) -> Result<(), String> {
    let num = || -> Result<f32, String> {
        v.parse::<f32>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| format!("--set {k}={v}: not a number"))
    };
    fn named<T: std::str::FromStr>(k: &str, v: &str, names: &[&str]) -> Result<T, String> {
        v.parse::<T>()
            .map_err(|_| format!("--set {k}={v}: expected one of {}", names.join(", ")))
    }
    match k {
        "profile" => cfg.set_profile(protocol::Profile::from_name(v).ok_or_else(|| {
            format!(
                "--set {k}={v}: expected one of {}",
                protocol::Profile::NAMES.join(", ")
            )
        })?),
        "eta_reward" => cfg.eta_reward = num()?,
        "eta_punish" => cfg.eta_punish = num()?,
        "init_weight" => cfg.init_weight = num()?,
        "module_training" => {
            cfg.module_training = named(k, v, &protocol::ModuleTraining::NAMES)?;
        }
        "gate_rule" => cfg.gate_rule = named(k, v, &protocol::GateRule::NAMES)?,
        "range_threshold" => cfg.critic.range_threshold = num()?,
        "light_deadband" => cfg.critic.light_deadband = num()?,
        "light_combine" => cfg.critic.light_combine = named(k, v, &protocol::Combine::NAMES)?,
        "range_combine" => cfg.critic.range_combine = named(k, v, &protocol::Combine::NAMES)?,
        "signal_merge" => cfg.critic.merge = named(k, v, &protocol::SignalMerge::NAMES)?,
        "critic" => cfg.critic.mode = named(k, v, &protocol::CriticMode::NAMES)?,
        "critic_light_fast" => cfg.critic.robust.light_fast = num()?,
        "critic_light_slow" => cfg.critic.robust.light_slow = num()?,
        "critic_light_k" => cfg.critic.robust.light_k = num()?,
        "critic_range_fast" => cfg.critic.robust.range_fast = num()?,
        "critic_range_slow" => cfg.critic.robust.range_slow = num()?,
        "critic_range_k" => cfg.critic.robust.range_k = num()?,
        "critic_noise_rate" => cfg.critic.robust.noise_rate = num()?,
        "critic_noise_floor" => cfg.critic.robust.noise_floor = num()?,
        "critic_field_forget" => cfg.critic.field.forget = num()?,
        "critic_field_prior" => cfg.critic.field.gradient_prior = num()?,
        "critic_field_k" => cfg.critic.field.k = num()?,
        "critic_field_change_k" => cfg.critic.field.change_k = num()?,
        "critic_field_raw_k" => cfg.critic.field.raw_k = num()?,
        "critic_field_noise_rate" => cfg.critic.field.noise_rate = num()?,
        "critic_field_range_alpha" => cfg.critic.field.range_alpha = num()?,
        "critic_field_range_jump" => cfg.critic.field.range_jump = num()?,
        "critic_field_explore" => cfg.critic.field.explore = num()?,
        "critic_field_blind_k" => cfg.critic.field.blind_k = num()?,
        "critic_field_gain_prior" => cfg.critic.field.gain_prior = num()?,
        "critic_field_heading_cos" => cfg.critic.field.heading_cos = num()?,
        _ => {
            return Err(format!(
                "--set {k}: unknown key (keys: profile, eta_reward, eta_punish, init_weight, \
                 module_training, gate_rule, range_threshold, light_deadband, light_combine, \
                 range_combine, signal_merge, critic, critic_light_fast, critic_light_slow, \
                 critic_light_k, critic_range_fast, critic_range_slow, critic_range_k, \
                 critic_noise_rate, critic_noise_floor, critic_field_forget, \
                 critic_field_prior, critic_field_k, critic_field_change_k, critic_field_raw_k, \
                 critic_field_noise_rate, critic_field_range_alpha, \
                 critic_field_range_jump, critic_field_explore, critic_field_blind_k, \
                 critic_field_gain_prior, critic_field_heading_cos)"
            ));
        }
    }
    // A value the board would refuse is refused here, with its key.
    firmware::critic::Critic::new(&cfg.critic).map_err(|e| format!("--set {k}={v}: {e}"))?;
    Ok(())
}
