//! The thesis' studies as reproducible experiments: [`crill`] (table 2), [`merge`]
//! (table 6) and [`meeden`] (the 1-D validation), on one shared runner.
//!
//! An [`Experiment`] is a list of [`Variant`]s (a controller kind plus its
//! configuration), a default world, a success [`Goal`] and the thesis' numbers to
//! compare with. [`run`] executes `runs` runs of every selected variant:
//!
//! - **Numbering.** Runs are numbered globally over the selected variants in the
//!   experiment's order: run `r` of the variant at position `v` has global index
//!   `v · runs + r`. `--shard i/n` takes the runs whose global index `% n == i`.
//! - **Seeds.** Each run's seed is derived from (`--seed`, variant name, run index)
//!   only ([`run_seed`]), so a run's result does not depend on `--jobs`, on the shard
//!   split, or on which other variants were selected; the same variant name gets the
//!   same runs in every experiment (table 6's Crill-MLP row is table 2's).
//! - **Parallelism.** `--jobs J` std threads take runs from a shared counter; each run
//!   opens its own transport; results are stored by index, so the report is the same
//!   whatever the interleaving.
//! - **Tick limit.** `--tick-limit` (default: the world's `max_ticks`, else 10,000) is
//!   the one authority: the world's own `max_ticks` is lifted so a larger limit is
//!   honoured.

pub mod crill;
pub mod meeden;
pub mod merge;

use std::io::IsTerminal;
use std::path::PathBuf;
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use protocol::{ControllerConfig, ControllerKind};

use crate::link::{self, DriverError, Goal, RunOptions, RunResult, RunSpec, TransportKind};
use crate::report::{Report, RunRecord, ShardInfo, VariantReport};
use crate::world::World;

/// One arm of an experiment.
#[derive(Clone, Debug, PartialEq)]
pub struct Variant {
    /// Name in reports and `--variants` (`crill-mlp`, `merge-v1`, …).
    pub name: &'static str,
    /// The controller.
    pub kind: ControllerKind,
    /// Its configuration.
    pub config: ControllerConfig,
    /// One line for the report.
    pub summary: &'static str,
}

/// A row of the thesis' table for one of our variants.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ThesisRow {
    /// Our variant's name.
    pub variant: &'static str,
    /// The thesis' label of the row.
    pub label: &'static str,
    /// Runs completed, percent.
    pub completed_pct: Option<f64>,
    /// Mean ticks of successful runs.
    pub mean: Option<f64>,
    /// Standard deviation.
    pub sd: Option<f64>,
}

/// An experiment definition.
#[derive(Clone, Debug, PartialEq)]
pub struct Experiment {
    /// `crill`, `merge`, `meeden`.
    pub name: &'static str,
    /// Title for reports.
    pub title: &'static str,
    /// Built-in world used unless `--world` says otherwise.
    pub default_world: &'static str,
    /// All variants, in report order.
    pub variants: Vec<Variant>,
    /// When a run succeeds.
    pub goal: Goal,
    /// Stop a run at success (false: run to the tick limit, for learning curves).
    pub stop_on_success: bool,
    /// Ticks per learning-curve bucket.
    pub curve_bucket: u32,
    /// Tick limit when neither `--tick-limit` nor the world's `max_ticks` gives one.
    pub default_tick_limit: Option<u32>,
    /// The thesis table compared with (`"Table 2"`), if any.
    pub thesis_table: Option<&'static str>,
    /// Its rows.
    pub thesis: Vec<ThesisRow>,
}

impl Experiment {
    /// The variant called `name`.
    pub fn variant(&self, name: &str) -> Option<&Variant> {
        self.variants.iter().find(|v| v.name == name)
    }

    /// The thesis row of variant `name`.
    pub fn thesis_row(&self, name: &str) -> Option<&ThesisRow> {
        self.thesis.iter().find(|r| r.variant == name)
    }
}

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

/// `--shard i/n`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Shard {
    /// `i`, `0..count`.
    pub index: u32,
    /// `n ≥ 1`.
    pub count: u32,
}

impl Shard {
    /// The whole experiment (`0/1`).
    pub const WHOLE: Shard = Shard { index: 0, count: 1 };

    /// Whether global run `g` belongs to this shard.
    pub fn takes(&self, g: u64) -> bool {
        g % u64::from(self.count.max(1)) == u64::from(self.index)
    }
}

impl std::str::FromStr for Shard {
    type Err = String;
    fn from_str(s: &str) -> Result<Shard, String> {
        let bad = || format!("--shard {s}: expected i/n with 0 <= i < n, e.g. 0/4");
        let (i, n) = s.split_once('/').ok_or_else(bad)?;
        let index: u32 = i.trim().parse().map_err(|_| bad())?;
        let count: u32 = n.trim().parse().map_err(|_| bad())?;
        if count == 0 || index >= count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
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
        }
    }
}

/// All cores.
pub fn default_jobs() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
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

fn splitmix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

fn fnv1a64(s: &str) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in s.bytes() {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h
}

/// The seed of run `index` of `variant` under master seed `seed` (the controller's
/// seed and the run id).
pub fn run_seed(seed: u64, variant: &str, index: u32) -> u64 {
    splitmix(splitmix(seed ^ fnv1a64(variant)).wrapping_add(u64::from(index)))
}

/// The simulator's seed of a run (sensor noise), derived from its run seed.
pub fn sim_seed(run_seed: u64) -> u64 {
    splitmix(run_seed ^ 0x5EED_0F51_u64)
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
    let mut module_ticks = vec![0u32; modules];
    for &m in &r.modules {
        if let Some(c) = module_ticks.get_mut(usize::from(m)) {
            *c += 1;
        }
    }
    RunRecord {
        index,
        seed,
        success: r.success,
        ticks: r.ticks,
        ticks_run: u32::try_from(r.signals.len()).unwrap_or(u32::MAX),
        furthest_light: r.furthest_light,
        light_ticks: r.light_ticks.clone(),
        bumps: r.bumps,
        module_ticks,
        punished_by: punished_by(&r.verdicts),
        reward_curve: reward,
        punish_curve: punish,
        restarts: u32::try_from(r.faults.len()).unwrap_or(u32::MAX),
        link: r.link,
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

/// Runs the experiment (this process's shard of it) and returns its report.
///
/// # Errors
/// Bad settings, or a run that failed to execute (the first one, in run order).
pub fn run(exp: &Experiment, s: &Settings) -> Result<Report, ExperimentError> {
    if s.runs == 0 {
        return Err(ExperimentError::Usage("--runs must be at least 1".into()));
    }
    let (world, tick_limit) = resolve_world(exp, s.world.as_deref(), s.tick_limit)?;
    let variants: Vec<Variant> = select_variants(exp, s.variants.as_deref())?
        .into_iter()
        .map(|v| {
            let mut v = v.clone();
            s.overrides.apply(&mut v.config);
            v
        })
        .collect();
    let variants: Vec<&Variant> = variants.iter().collect();
    // fail fast on an unavailable transport
    drop(s.transport.open().map_err(ExperimentError::Transport)?);
    let opts = run_options(exp, tick_limit, s.checkpoint_every);

    // (variant position, run index) of every run of this shard, in global order
    let mut jobs: Vec<(usize, u32)> = Vec::new();
    for (v, _) in variants.iter().enumerate() {
        for r in 0..s.runs {
            let g = v as u64 * u64::from(s.runs) + u64::from(r);
            if s.shard.takes(g) {
                jobs.push((v, r));
            }
        }
    }

    let bar = progress_bar(s.progress, jobs.len() as u64, exp.name);
    let next = AtomicUsize::new(0);
    let abort = AtomicBool::new(false);
    let results: Mutex<Vec<Option<Result<RunRecord, ExperimentError>>>> =
        Mutex::new((0..jobs.len()).map(|_| None).collect());
    let threads = s.jobs.clamp(1, jobs.len().max(1));
    std::thread::scope(|scope| {
        for _ in 0..threads {
            scope.spawn(|| {
                loop {
                    if abort.load(Ordering::Relaxed) {
                        break;
                    }
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    let Some(&(v, r)) = jobs.get(i) else { break };
                    let variant = variants[v];
                    let spec = run_spec(&world, variant, s.seed, r);
                    let res = run_one(&s.transport, &spec, &opts)
                        .map(|res| {
                            record_of(
                                r,
                                spec.controller_seed,
                                &res,
                                exp.curve_bucket,
                                module_count(variant.kind),
                            )
                        })
                        .map_err(|e| match e {
                            ExperimentError::Run { error, .. } => ExperimentError::Run {
                                variant: variant.name.to_string(),
                                run: r,
                                error,
                            },
                            e => e,
                        });
                    if res.is_err() {
                        abort.store(true, Ordering::Relaxed);
                    }
                    if let Ok(mut g) = results.lock()
                        && let Some(slot) = g.get_mut(i)
                    {
                        *slot = Some(res);
                    }
                    bar.inc(1);
                }
            });
        }
    });
    bar.finish_and_clear();

    let results = results
        .into_inner()
        .map_err(|_| ExperimentError::Io("a worker thread panicked".into()))?;
    let mut per_variant: Vec<Vec<RunRecord>> = vec![Vec::new(); variants.len()];
    for (i, res) in results.into_iter().enumerate() {
        match res {
            Some(Ok(rec)) => per_variant[jobs[i].0].push(rec),
            Some(Err(e)) => return Err(e),
            None => {
                return Err(ExperimentError::Io(
                    "a run was not executed (a worker stopped early)".into(),
                ));
            }
        }
    }
    let vreports = variants
        .iter()
        .zip(per_variant)
        .map(|(v, recs)| VariantReport::from_runs(v, recs))
        .collect();
    Ok(Report {
        experiment: exp.name.to_string(),
        seed: s.seed,
        tick_limit,
        optimal_ticks: world.optimal_ticks(),
        world: world.name.clone(),
        world_origin: world.origin.clone(),
        light_count: u32::try_from(world.light_count()).unwrap_or(u32::MAX),
        runs_per_variant: s.runs,
        transport: s.transport.name().to_string(),
        goal: goal_text(&exp.goal),
        curve_bucket: exp.curve_bucket,
        overrides: s.overrides.to_strings(),
        shard: (s.shard != Shard::WHOLE).then_some(ShardInfo {
            index: s.shard.index,
            count: s.shard.count,
        }),
        variants: vreports,
    })
}

/// The goal in words (the report's `goal` field).
pub fn goal_text(g: &Goal) -> String {
    match g {
        Goal::FinalLight => "final-light".to_string(),
        Goal::Dwell { light, ticks } => {
            format!(
                "dwell: within touching distance of light {} for {ticks} consecutive ticks without a bump",
                light + 1
            )
        }
    }
}

fn progress_bar(enabled: bool, len: u64, name: &str) -> indicatif::ProgressBar {
    if !enabled || !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::with_draw_target(
        Some(len),
        indicatif::ProgressDrawTarget::stderr(),
    );
    if let Ok(style) = indicatif::ProgressStyle::with_template(
        "{prefix} [{bar:40}] {pos}/{len} runs, {elapsed} elapsed, eta {eta}",
    ) {
        bar.set_style(style.progress_chars("=> "));
    }
    bar.set_prefix(name.to_string());
    bar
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
    let mut variant = variant.clone();
    overrides.apply(&mut variant.config);
    let spec = run_spec(world, &variant, seed, index);
    let mut opts = run_options(exp, tick_limit, None);
    opts.record_trajectory = true;
    run_one(&TransportKind::InProc, &spec, &opts)
}

/// Where reports go.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Outputs {
    /// `--out DIR`.
    pub out: Option<PathBuf>,
    /// `--json FILE` (`-` = stdout).
    pub json: Option<String>,
}

/// `host-sim experiment NAME [options]`.
#[derive(clap::Args, Debug, Clone)]
pub struct ExperimentArgs {
    /// Which study: crill (table 2), merge (table 6), meeden (1-D validation),
    /// delayed-1 / delayed-2 (ch. 9, see docs/DELAYED.md).
    #[arg(value_parser = clap::builder::PossibleValuesParser::new(
        NAMES.iter().chain(crate::delayed::cli::NAMES.iter()).copied()
    ))]
    pub name: String,
    /// Runs per variant.
    #[arg(long, default_value_t = 12)]
    pub runs: u32,
    /// Master seed (each run's seed derives from it, the variant name and the run index).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Ticks after which a run that has not met its goal fails (default: the world's
    /// max_ticks, else 10,000; meeden: 5,000).
    #[arg(long)]
    pub tick_limit: Option<u32>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Run only shard i of n (runs whose global index % n == i); join with merge-results.
    #[arg(long, value_name = "i/n")]
    pub shard: Option<Shard>,
    /// Write report.md, runs.csv, report.json and the pictures into DIR.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Write the JSON report to FILE (`-` = stdout; then the table is not printed).
    #[arg(long, value_name = "FILE")]
    pub json: Option<String>,
    /// World: a built-in name or a world file (default: the experiment's).
    #[arg(long)]
    pub world: Option<String>,
    /// Transport to the firmware: inproc, shm, pipe, pty or serial:PATH[@BAUD].
    #[arg(long, default_value = "inproc")]
    pub transport: TransportKind,
    /// Only these variants (comma-separated).
    #[arg(long, value_delimiter = ',')]
    pub variants: Option<Vec<String>>,
    /// Download a controller checkpoint every N ticks (fault recovery).
    #[arg(long, value_name = "N")]
    pub checkpoint_every: Option<u32>,
    /// Change every selected variant's configuration: KEY=VALUE (repeatable; keys:
    /// eta_reward, eta_punish, init_weight, module_training, gate_rule,
    /// range_threshold, light_deadband, light_combine, range_combine, signal_merge).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// Options of delayed-1 / delayed-2.
    #[command(flatten)]
    pub delayed: crate::delayed::cli::DelayedArgs,
}

/// `host-sim merge-results A.json B.json … [--out DIR] [--json FILE]`.
#[derive(clap::Args, Debug, Clone)]
pub struct MergeArgs {
    /// Shard reports (`--json` outputs of `experiment … --shard i/n`).
    #[arg(required = true)]
    pub files: Vec<PathBuf>,
    /// Write the merged report's files into DIR (as `experiment --out`).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Write the merged JSON to FILE (`-` = stdout).
    #[arg(long, value_name = "FILE")]
    pub json: Option<String>,
}

impl ExperimentArgs {
    /// The settings these arguments ask for.
    ///
    /// # Errors
    /// A bad `--set`.
    pub fn settings(&self) -> Result<Settings, ExperimentError> {
        Ok(Settings {
            runs: self.runs,
            seed: self.seed,
            tick_limit: self.tick_limit,
            jobs: self.jobs.unwrap_or_else(default_jobs).max(1),
            shard: self.shard.unwrap_or(Shard::WHOLE),
            world: self.world.clone(),
            variants: self.variants.clone(),
            transport: self.transport.clone(),
            checkpoint_every: self.checkpoint_every,
            overrides: ConfigOverrides::parse(&self.set).map_err(ExperimentError::Usage)?,
            progress: !self.quiet,
        })
    }
}

/// Writes the outputs of a report: `--json`, and with `--out` the directory (report.md,
/// runs.csv, report.json, pictures); prints the table to stdout unless the JSON goes
/// there.
///
/// # Errors
/// A file could not be written, or the world of the report cannot be had.
pub fn emit(exp: &Experiment, report: &Report, outputs: &Outputs) -> Result<(), ExperimentError> {
    if let Some(j) = &outputs.json {
        crate::report::json::write(report, j).map_err(ExperimentError::Io)?;
    }
    if let Some(dir) = &outputs.out {
        crate::report::markdown::write_dir(exp, report, dir)?;
    }
    if outputs.json.as_deref() != Some("-") {
        print!("{}", crate::report::markdown::summary_table(exp, report));
        if let Some(dir) = &outputs.out {
            println!("wrote {}", dir.join("report.md").display());
        }
    }
    Ok(())
}

/// Runs `host-sim experiment`.
///
/// # Errors
/// As [`run`] and [`emit`].
pub fn run_cli(args: &ExperimentArgs) -> Result<(), ExperimentError> {
    if crate::delayed::cli::is_delayed(&args.name) {
        return crate::delayed::cli::run_experiment(args)
            .map_err(|e| ExperimentError::Usage(e.to_string()));
    }
    let exp = experiment(&args.name)
        .ok_or_else(|| ExperimentError::Usage(format!("unknown experiment {}", args.name)))?;
    let settings = args.settings()?;
    let t0 = std::time::Instant::now();
    let report = run(&exp, &settings)?;
    let elapsed = t0.elapsed();
    emit(
        &exp,
        &report,
        &Outputs {
            out: args.out.clone(),
            json: args.json.clone(),
        },
    )?;
    if !args.quiet {
        eprintln!(
            "{}: {} runs in {:.2} s ({} jobs, transport {})",
            exp.name,
            report.variants.iter().map(|v| v.runs).sum::<u32>(),
            elapsed.as_secs_f64(),
            settings.jobs,
            settings.transport
        );
    }
    Ok(())
}

/// Runs `host-sim merge-results`.
///
/// # Errors
/// Unreadable or mismatched reports, or outputs that cannot be written.
pub fn run_merge_cli(args: &MergeArgs) -> Result<(), ExperimentError> {
    let mut parts = Vec::new();
    for f in &args.files {
        let r = crate::report::json::read(f).map_err(ExperimentError::Usage)?;
        parts.push((f.display().to_string(), r));
    }
    let merged = crate::report::merge(&parts).map_err(ExperimentError::Usage)?;
    let exp = experiment(&merged.experiment).ok_or_else(|| {
        ExperimentError::Usage(format!(
            "the reports are of an unknown experiment `{}`",
            merged.experiment
        ))
    })?;
    emit(
        &exp,
        &merged,
        &Outputs {
            out: args.out.clone(),
            json: args.json.clone(),
        },
    )
}

/// Changes to every selected variant's configuration (`--set KEY=VALUE`), for
/// investigating why a result holds or not. Recorded in the report (`overrides`).
///
/// Keys: `eta_reward`, `eta_punish`, `init_weight` (numbers), `module_training`
/// (`prose` | `figure13`), `gate_rule` (`posterior` | `share`), `range_threshold`,
/// `light_deadband` (numbers in `[0, 1]`), `light_combine`, `range_combine` (`max` |
/// `min` | `mean` | `sum`), `signal_merge` (`selector` | `priority` | `sum`).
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
        _ => {
            return Err(format!(
                "--set {k}: unknown key (keys: eta_reward, eta_punish, init_weight, \
                 module_training, gate_rule, range_threshold, light_deadband, light_combine, \
                 range_combine, signal_merge)"
            ));
        }
    }
    Ok(())
}
