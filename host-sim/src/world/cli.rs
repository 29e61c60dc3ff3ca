//! Command-line handlers of the world: `worlds`, `world check FILE|NAME`,
//! `world show NAME`.

use super::format::located;
use super::{World, WorldFileError, builtin_description, builtin_names};

/// A command failed; the message is for the user.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct CliError(pub String);

impl std::fmt::Display for CliError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for CliError {}

/// `host-sim world …`.
#[derive(clap::Args, Debug, Clone)]
pub struct WorldArgs {
    /// What to do with a world.
    #[command(subcommand)]
    pub command: WorldCommand,
}

/// `host-sim world` subcommands.
#[derive(clap::Subcommand, Debug, Clone)]
pub enum WorldCommand {
    /// Validate a world file (or built-in name): report every problem with its line and
    /// field; exit non-zero if there is any. Also computes the reference optimum.
    /// Bounds: 8 MiB per file, 10,000 objects, 10,000 vertices per polygon, 100,000
    /// per world (docs/WORLD-FORMAT.md "Bounds").
    Check {
        /// A world file path or a built-in name.
        file: String,
        /// Skip the reference-optimum search (and its reachability check).
        #[arg(long)]
        no_optimum: bool,
    },
    /// Print a built-in world's file (a starting point for your own).
    Show {
        /// A built-in name.
        name: String,
    },
}

/// `host-sim worlds`: list the built-in worlds.
pub fn run_worlds() -> Result<(), CliError> {
    let w = builtin_names().iter().map(|n| n.len()).max().unwrap_or(0);
    for name in builtin_names() {
        println!(
            "{name:<w$}  {}",
            builtin_description(name).unwrap_or(""),
            w = w
        );
    }
    Ok(())
}

/// Check one world; returns the report lines (problems, or a summary) and whether it
/// passed.
pub fn check_report(file: &str, optimum: bool) -> (Vec<String>, bool) {
    match World::resolve(file) {
        Err(WorldFileError::Io { path, message }) => {
            (vec![format!("{}: {message}", path.display())], false)
        }
        Err(WorldFileError::Invalid { origin, errors }) => {
            let mut lines: Vec<String> = errors.iter().map(|e| located(&origin, e)).collect();
            lines.push(format!("{origin}: {} problem(s)", errors.len()));
            (lines, false)
        }
        Ok(world) => {
            let mut lines = vec![summary(&world)];
            let models = world.sensor_models().describe();
            if !models.is_empty() {
                lines.push(format!("sensor models: {}", models.join("; ")));
            }
            let mut ok = true;
            if optimum && world.task == super::Task::Sequence {
                match world.optimum() {
                    Ok(p) => lines.push(format!(
                        "reference optimum: {} ticks (lights out at ticks {:?}; straight-line bound {:.1})",
                        p.ticks,
                        p.light_ticks,
                        world.straight_line_bound()
                    )),
                    Err(e) => {
                        let line = match e {
                            super::NoPath::Unreachable { index } => {
                                world.lights.get(index).map(|l| l.line).unwrap_or(0)
                            }
                            _ => 0,
                        };
                        lines.push(format!("{}:{line}: light: {e}", world.origin));
                        ok = false;
                    }
                }
            }
            (lines, ok)
        }
    }
}

fn summary(w: &World) -> String {
    use super::SensorKind::*;
    format!(
        "ok: {} ({}): {} × {}, {} objects, {} lights ({}), {} robot r={} with {} bump / {} range / {} light sensors{}",
        w.name,
        w.origin,
        w.size.x,
        w.size.y,
        w.objects.len(),
        w.lights.len(),
        w.task.keyword(),
        w.robot.kind.keyword(),
        w.robot.radius,
        w.robot.count(Bump),
        w.robot.count(Range),
        w.robot.count(Light),
        if w.go_signal.is_some() {
            ", go-signal"
        } else {
            ""
        }
    )
}

/// `host-sim world …`.
pub fn run_cli(args: &WorldArgs) -> Result<(), CliError> {
    match &args.command {
        WorldCommand::Check { file, no_optimum } => {
            let (lines, ok) = check_report(file, !no_optimum);
            if ok {
                for l in &lines {
                    println!("{l}");
                }
                Ok(())
            } else {
                for l in &lines {
                    eprintln!("{l}");
                }
                Err(CliError(format!("world check failed: {file}")))
            }
        }
        WorldCommand::Show { name } => match super::builtin::text(name) {
            Some(t) => {
                print!("{t}");
                Ok(())
            }
            None => Err(CliError(format!(
                "no built-in world `{name}` (built-ins: {})",
                builtin_names().join(", ")
            ))),
        },
    }
}
