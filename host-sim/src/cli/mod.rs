//! The command line: one subcommand per job. Each handler lives in the module it belongs
//! to; this module only parses arguments and dispatches. The study commands' own
//! arguments and outputs are in [`experiment`] and [`delayed`].

pub mod delayed;
pub mod experiment;
pub mod noise;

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
        None => headline().map_err(Into::into),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("host-sim: {e}");
            ExitCode::FAILURE
        }
    }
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
    pub shard: Option<crate::runner::Shard>,
    /// Write report.md, runs.csv, report.json and the pictures into DIR.
    #[arg(long, value_name = "DIR")]
    pub out: Option<std::path::PathBuf>,
    /// Write the JSON report to FILE (`-` = stdout; then the table is not printed).
    #[arg(long, value_name = "FILE")]
    pub json: Option<String>,
    /// World: a built-in name or a world file (default: the experiment's).
    #[arg(long)]
    pub world: Option<String>,
    /// Transport to the firmware: inproc, shm, pipe, pty or serial:PATH[@BAUD].
    #[arg(long, default_value = "inproc")]
    pub transport: crate::link::TransportKind,
    /// Only these variants (comma-separated).
    #[arg(long, value_delimiter = ',')]
    pub variants: Option<Vec<String>>,
    /// Download a controller checkpoint every N ticks (fault recovery).
    #[arg(long, value_name = "N")]
    pub checkpoint_every: Option<u32>,
    /// Change every selected variant's configuration: KEY=VALUE (repeatable; keys:
    /// eta_reward, eta_punish, init_weight, module_training, gate_rule,
    /// range_threshold, light_deadband, light_combine, range_combine, signal_merge,
    /// critic = thesis|robust, and the robust critic's critic_light_fast,
    /// critic_light_slow, critic_light_k, critic_range_fast, critic_range_slow,
    /// critic_range_k, critic_noise_rate, critic_noise_floor; docs/CONTROLLERS.md §3).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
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
    /// Shard reports (`--json` outputs of `experiment … --shard i/n`).
    #[arg(required = true)]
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

/// Ctrl-C while firmware processes run: stop every shared-memory transport (runs end,
/// transports drop, firmware processes are reaped and their resources removed); a
/// second Ctrl-C exits at once.
fn install_ctrlc() {
    let _ = ctrlc::set_handler(|| {
        if crate::link::shm::stop_requested() {
            std::process::exit(130);
        }
        eprintln!("host-sim: interrupted; shutting the firmware processes down");
        crate::link::shm::request_stop();
    });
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
