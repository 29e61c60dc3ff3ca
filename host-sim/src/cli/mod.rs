//! The command line: one subcommand per job. Each handler lives in the module it belongs
//! to; this module only parses arguments and dispatches. The study commands' own
//! arguments and outputs are in [`experiment`] and [`delayed`].

pub mod delayed;
pub mod experiment;
pub mod noise;
pub mod runs;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// The thesis' simulator, experiments and tools.
#[derive(Parser, Debug)]
#[command(name = "host-sim", version, about)]
pub struct Cli {
    /// What to do; with none, run the headline experiment.
    #[command(subcommand)]
    pub command: Option<Command>,
    /// The firmware runner binary for `--transport shm` (default: `$CRILL_FIRMWARE`,
    /// else `firmware` next to this executable).
    #[arg(long, global = true, value_name = "PATH")]
    pub firmware: Option<std::path::PathBuf>,
    /// The board binary for `--transport pipe` (default: `$CRILL_BOARD`, else the
    /// freestanding image `target/image/firmware-image`, else the `firmware` runner in
    /// `--stdio` mode). A pty runs the `--firmware` runner.
    #[arg(long, global = true, value_name = "PATH")]
    pub board: Option<std::path::PathBuf>,
    /// Emulated UART rate on `pipe` and `pty` links: every frame takes its wire time
    /// (10 bits a byte) each way.
    #[arg(long, global = true, value_name = "N", value_parser = clap::value_parser!(u32).range(300..=100_000_000))]
    pub baud: Option<u32>,
    /// Damage the bytes of a byte-stream link, both ways: `lossy` (bit error rate 1e-4,
    /// 1e-4 of bytes lost, 1 % of frames duplicated) or `ber=P,drop=P,dup=P,seed=N`.
    #[arg(long, global = true, value_name = "SPEC")]
    pub link_faults: Option<crate::link::LinkFaults>,
    /// `experiment` / `view` with `--transport shm`: hold every run after its handshake,
    /// before its first tick, until a watcher subscribes to its telemetry (`host-sim
    /// watch NAME`, examples/watch.py); the run's name and how to attach are printed.
    #[arg(long, global = true)]
    pub wait_for_watcher: bool,
    /// With `--wait-for-watcher`: give up after SECS and run without a watcher.
    #[arg(
        long,
        global = true,
        value_name = "SECS",
        requires = "wait_for_watcher"
    )]
    pub watcher_timeout: Option<f64>,
}

/// Subcommands.
#[derive(Subcommand, Debug)]
pub enum Command {
    /// Validate the learning core on the thesis' reference problems.
    Validate(crate::validate::ValidateArgs),
    /// List the built-in worlds.
    Worlds,
    /// World files: `world check FILE|NAME`, `world show NAME`.
    World(crate::world::cli::WorldArgs),
    /// Draw a world (and a trajectory) to a PNG or SVG file.
    Render(crate::render::RenderArgs),
    /// What every firmware controller holds in RAM (`--json -` for JSON).
    Footprint(crate::footprint::FootprintArgs),
    /// Run a study: `experiment crill|merge|meeden|noise|delayed-1|delayed-2 [--runs N --seed S --jobs J --shard i/n --out DIR --json FILE …]`.
    Experiment(Box<ExperimentArgs>),
    /// Join shard reports of one experiment (crill, merge, meeden, delayed-1/2) into one
    /// report.
    MergeResults(MergeArgs),
    /// Closed loop in-process vs over shared memory, per wait strategy, vs raw iceoryx2
    /// (`bench --json -`).
    Bench(crate::bench::BenchArgs),
    /// Live terminal viewer: watch the robot learn, drive it by hand, record runs
    /// (`view [--world W] [--controller NAME] [--seed S] [--transport inproc|shm|pipe|pty|serial:PATH]`).
    View(Box<crate::view::ViewArgs>),
    /// List the live runs over shared memory on this machine: name, pid, controller,
    /// tick, and how to attach a watcher (`runs --json` for JSON).
    Runs(runs::RunsArgs),
    /// Watch a live run: subscribe to its telemetry and print tick, pose, motor bits
    /// (`watch [RUN] [--samples N] [--json]`).
    Watch(runs::WatchArgs),
}

/// Parse the command line and run it.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    if let Some(path) = cli.firmware.clone() {
        crate::link::shm::set_default_firmware(path);
    }
    let mut stream = crate::link::StreamOptions::from_env();
    stream.board = cli.board.clone().or(stream.board);
    stream.baud = cli.baud;
    stream.faults = cli.link_faults;
    crate::link::stream::set_stream_defaults(stream);
    if let Err(e) = watcher_wait(&cli) {
        eprintln!("host-sim: {e}");
        return ExitCode::from(2);
    }
    let result = match cli.command {
        Some(Command::Validate(args)) => crate::validate::run_cli(&args),
        Some(Command::Worlds) => crate::world::cli::run_worlds().map_err(Into::into),
        Some(Command::World(args)) => crate::world::cli::run_cli(&args).map_err(Into::into),
        Some(Command::Render(args)) => crate::render::run_cli(&args).map_err(Into::into),
        Some(Command::Footprint(args)) => crate::footprint::run_cli(&args),
        Some(Command::Experiment(args)) => {
            if args.transport.is_external() {
                install_ctrlc();
            }
            run_experiment(&args).map_err(Into::into)
        }
        Some(Command::MergeResults(args)) => experiment::run_merge_cli(&args).map_err(Into::into),
        Some(Command::Bench(args)) => crate::bench::run_cli(&args).map_err(Into::into),
        Some(Command::View(args)) => return crate::view::run_cli(&args),
        Some(Command::Runs(args)) => runs::run_runs(&args).map_err(Into::into),
        Some(Command::Watch(args)) => runs::run_watch(&args).map_err(Into::into),
        None => headline().map_err(Into::into),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("host-sim: {e}");
            if let Some(sig) = crate::link::shm::stop_signal() {
                return stopped_by(sig);
            }
            ExitCode::FAILURE
        }
    }
}

/// After SIGINT/SIGTERM/SIGHUP ended an experiment: what was lost, and the exit status
/// 128 + signal. An interrupted experiment writes no report (its statistics would be
/// those of a different, partial experiment); runs that had finished are counted so the
/// message says exactly what was lost.
fn stopped_by(sig: i32) -> ExitCode {
    eprintln!(
        "host-sim: stopped by {}: {} runs had finished, the others were cut short; no report \
         was written (rerun the experiment, or split long ones with --shard i/n and \
         merge-results); every firmware process was shut down and its shared memory removed",
        crate::link::shm::signal_name(sig),
        crate::experiments::finished_runs()
    );
    ExitCode::from(u8::try_from(128 + sig).unwrap_or(1))
}

/// Applies `--wait-for-watcher` / `--watcher-timeout`.
///
/// # Errors
/// A bad timeout, or the flag on a command or transport that has no watchers.
fn watcher_wait(cli: &Cli) -> Result<(), String> {
    if !cli.wait_for_watcher {
        return Ok(());
    }
    let transport = match &cli.command {
        Some(Command::Experiment(a)) => &a.transport,
        Some(Command::View(a)) => &a.transport,
        _ => return Err("--wait-for-watcher applies to `experiment` and `view` only".into()),
    };
    if *transport != crate::link::TransportKind::Shm {
        return Err(format!(
            "--wait-for-watcher needs --transport shm (watchers subscribe to a run's iceoryx2 \
             telemetry), not --transport {transport}"
        ));
    }
    let timeout = match cli.watcher_timeout {
        None => None,
        Some(s) if (0.0..=1e9).contains(&s) => Some(std::time::Duration::from_secs_f64(s)),
        Some(s) => {
            return Err(format!(
                "--watcher-timeout {s}: expected seconds from 0 to 1e9"
            ));
        }
    };
    crate::link::shm::set_default_watcher_wait(crate::link::shm::WatcherWait { timeout });
    Ok(())
}

/// `host-sim experiment NAME [options]`.
#[derive(clap::Args, Debug, Clone)]
pub struct ExperimentArgs {
    /// Which study: crill (table 2), merge (table 6), meeden (1-D validation), noise
    /// (the sensor-model sweep, docs/EXPERIMENTS.md),
    /// delayed-1 / delayed-2 (ch. 9, see docs/DELAYED.md).
    #[arg(value_parser = clap::builder::PossibleValuesParser::new(
        crate::experiments::NAMES
            .iter()
            .chain(delayed::NAMES.iter())
            .chain(std::iter::once(&crate::experiments::noise::NAME))
            .copied()
    ))]
    pub name: String,
    /// Runs per variant (1 to 100,000; every bound: docs/EXPERIMENTS.md "Bounds").
    #[arg(long, default_value_t = 12,
          value_parser = clap::value_parser!(u32).range(1..=i64::from(crate::limits::MAX_RUNS)))]
    pub runs: u32,
    /// Master seed (each run's seed derives from it, the variant name and the run index).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Ticks after which a run that has not met its goal fails (default: the world's
    /// max_ticks, else 10,000; meeden: 5,000; 1 to 1,000,000,000).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=i64::from(crate::limits::MAX_TICK_LIMIT)))]
    pub tick_limit: Option<u32>,
    /// Worker threads (default: all cores; 1 to 256).
    #[arg(long, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..=crate::limits::MAX_JOBS))]
    pub jobs: Option<usize>,
    /// Run only shard i of n (runs whose global index % n == i); join with merge-results.
    #[arg(long, value_name = "i/n")]
    pub shard: Option<crate::runner::Shard>,
    /// Write report.md, runs.csv, report.json and the pictures into DIR (created;
    /// checked writable before the runs start).
    #[arg(long, value_name = "DIR")]
    pub out: Option<std::path::PathBuf>,
    /// Write the JSON report to FILE (`-` = stdout; then the table is not printed);
    /// checked writable before the runs start.
    #[arg(long, value_name = "FILE")]
    pub json: Option<String>,
    /// World: a built-in name or a world file (default: the experiment's; a file of
    /// at most 8 MiB).
    #[arg(long)]
    pub world: Option<String>,
    /// Transport to the firmware: inproc, shm, pipe, pty or serial:PATH[@BAUD].
    #[arg(long, default_value = "inproc")]
    pub transport: crate::link::TransportKind,
    /// Only these variants (comma-separated).
    #[arg(long, value_delimiter = ',')]
    pub variants: Option<Vec<String>>,
    /// Download a controller checkpoint every N ticks (fault recovery; 1 to
    /// 1,000,000,000).
    #[arg(long, value_name = "N",
          value_parser = clap::value_parser!(u32).range(1..=i64::from(crate::limits::MAX_CHECKPOINT_EVERY)))]
    pub checkpoint_every: Option<u32>,
    /// Change every selected variant's configuration: KEY=VALUE (repeatable; keys:
    /// profile = thesis|board (critic mode, learning rates, initial weights, heading_cos;
    /// board = the field critic with eta_reward 1, eta_punish 0.2, init_weight 0.5,
    /// critic_field_heading_cos 0.71), eta_reward,
    /// eta_punish, init_weight, module_training, gate_rule, range_threshold,
    /// light_deadband, light_combine, range_combine, signal_merge,
    /// critic = thesis|robust|field, the robust critic's critic_light_fast,
    /// critic_light_slow, critic_light_k, critic_range_fast, critic_range_slow,
    /// critic_range_k, critic_noise_rate, critic_noise_floor, and the field critic's
    /// critic_field_forget, critic_field_prior, critic_field_k, critic_field_change_k,
    /// critic_field_raw_k, critic_field_noise_rate, critic_field_range_alpha,
    /// critic_field_range_jump, critic_field_explore, critic_field_blind_k,
    /// critic_field_gain_prior, critic_field_heading_cos; docs/CONTROLLERS.md §3).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// crill / merge: run the light sequence N times per run, each lap from where the
    /// last ended with what the controller learned (the tick limit is per lap); the
    /// report adds ticks and × optimum per lap and Welch's test of lap 1 against lap N.
    #[arg(long, value_name = "N", default_value_t = 1)]
    pub laps: u32,
    /// Options of delayed-1 / delayed-2.
    #[command(flatten)]
    pub delayed: delayed::DelayedArgs,
    /// Options of noise.
    #[command(flatten)]
    pub noise: noise::NoiseArgs,
}

/// `host-sim merge-results A.json B.json … [--out DIR] [--json FILE]`.
#[derive(clap::Args, Debug, Clone)]
pub struct MergeArgs {
    /// Shard reports (`--json` outputs of `experiment … --shard i/n`; at most 1 GiB
    /// each, at most 10,000 files).
    #[arg(required = true, num_args = 1..=10_000)]
    pub files: Vec<std::path::PathBuf>,
    /// Write the merged report's files into DIR (as `experiment --out`).
    #[arg(long, value_name = "DIR")]
    pub out: Option<std::path::PathBuf>,
    /// Write the merged JSON to FILE (`-` = stdout).
    #[arg(long, value_name = "FILE")]
    pub json: Option<String>,
}

/// Runs `host-sim experiment`: a delayed-response study or one of the thesis' others.
fn run_experiment(args: &ExperimentArgs) -> Result<(), crate::experiments::ExperimentError> {
    if args.name == crate::experiments::noise::NAME {
        return noise::run_cli(args);
    }
    if args.noise.any() {
        return Err(crate::experiments::ExperimentError::Usage(format!(
            "--levels, --bits, --gain and --critics belong to `experiment noise`, not `{}`",
            args.name
        )));
    }
    if delayed::is_delayed(&args.name) {
        return delayed::run_experiment(args)
            .map_err(|e| crate::experiments::ExperimentError::Usage(e.to_string()));
    }
    experiment::run_cli(args)
}

/// Ctrl-C, SIGTERM or SIGHUP while firmware processes run: stop every shared-memory
/// transport (runs end, transports drop, firmware processes are reaped and their
/// resources removed); a second signal exits at once
/// ([`crate::link::shm::install_stop_signals`]).
fn install_ctrlc() {
    crate::link::shm::install_stop_signals();
}

/// The `experiment merge` arguments of the headline, parsed like the command line.
#[derive(Parser, Debug)]
struct Headline {
    #[command(flatten)]
    args: ExperimentArgs,
}

/// `host-sim` with no arguments: the table 6 experiment (crill-mlp, merge-v1, merge-v2,
/// me; 12 runs each) with the firmware as its own process over shared memory, one
/// firmware process per concurrent run, on all cores; prints the table beside the
/// thesis' and writes the report to `out/headline/`.
fn headline() -> Result<(), crate::experiments::ExperimentError> {
    let h = Headline::parse_from([
        "host-sim",
        "merge",
        "--runs",
        "12",
        "--transport",
        "shm",
        "--out",
        "out/headline",
    ]);
    install_ctrlc();
    eprintln!(
        "host-sim: the headline: table 6 (merge experiment, 12 runs per variant), firmware \
         as its own process over iceoryx2 shared memory (`host-sim --help` for everything else)"
    );
    run_experiment(&h.args)
}
