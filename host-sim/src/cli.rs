//! The command line: one subcommand per job. Each handler lives in the module it belongs
//! to; this file only parses arguments and dispatches.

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
    /// Run a study: `experiment crill|merge|meeden [--runs N --seed S --jobs J --shard i/n --out DIR --json FILE …]`.
    Experiment(Box<crate::experiments::ExperimentArgs>),
    /// Join shard reports of one experiment into one report.
    MergeResults(crate::experiments::MergeArgs),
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
            crate::experiments::run_cli(&args).map_err(Into::into)
        }
        Some(Command::MergeResults(args)) => {
            crate::experiments::run_merge_cli(&args).map_err(Into::into)
        }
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
    args: crate::experiments::ExperimentArgs,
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
    crate::experiments::run_cli(&h.args)
}
