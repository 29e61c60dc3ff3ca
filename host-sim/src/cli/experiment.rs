//! `host-sim experiment` and `host-sim merge-results`: the arguments, the settings
//! they ask for, and the outputs (`--json`, `--out`, the table on stdout).

use std::path::PathBuf;

use crate::experiments::{
    self, ConfigOverrides, Experiment, ExperimentError, Settings, Shard, default_jobs,
};
use crate::report::Report;

use super::{ExperimentArgs, MergeArgs};

/// Where reports go.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Outputs {
    /// `--out DIR`.
    pub out: Option<PathBuf>,
    /// `--json FILE` (`-` = stdout).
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
            jobs: self
                .jobs
                .unwrap_or_else(|| default_jobs().min(crate::limits::MAX_JOBS as usize))
                .max(1),
            shard: self.shard.unwrap_or(Shard::WHOLE),
            world: self.world.clone(),
            variants: self.variants.clone(),
            transport: self.transport.clone(),
            checkpoint_every: self.checkpoint_every,
            overrides: ConfigOverrides::parse(&self.set).map_err(ExperimentError::Usage)?,
            progress: !self.quiet,
            laps: self.laps,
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
        experiments::write_dir(exp, report, dir).map_err(|e| {
            let text = crate::report::json::to_string(report);
            ExperimentError::Io(crate::outputs::with_fallback(
                e.to_string(),
                &text,
                &report.experiment,
            ))
        })?;
    }
    if outputs.json.as_deref() != Some("-") {
        print!("{}", crate::report::markdown::summary_table(exp, report));
        if let Some(dir) = &outputs.out {
            println!("wrote {}", dir.join("report.md").display());
        }
    }
    Ok(())
}

impl Outputs {
    /// Checks `--json` and `--out` (creating the directory) before any work
    /// ([`crate::outputs`]).
    ///
    /// # Errors
    /// [`ExperimentError::Usage`] naming the option, the path and what is wrong.
    pub fn check(&self) -> Result<(), ExperimentError> {
        crate::outputs::check(self.json.as_deref(), self.out.as_deref())
            .map_err(ExperimentError::Usage)
    }
}

/// Runs `host-sim experiment` for the thesis' studies (not the delayed ones).
///
/// # Errors
/// As [`run`] and [`emit`].
pub fn run_cli(args: &ExperimentArgs) -> Result<(), ExperimentError> {
    let exp = experiments::experiment(&args.name)
        .ok_or_else(|| ExperimentError::Usage(format!("unknown experiment {}", args.name)))?;
    let settings = args.settings()?;
    let outputs = Outputs {
        out: args.out.clone(),
        json: args.json.clone(),
    };
    outputs.check()?;
    let t0 = std::time::Instant::now();
    let report = experiments::run(&exp, &settings)?;
    let elapsed = t0.elapsed();
    emit(&exp, &report, &outputs)?;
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

/// Runs `host-sim merge-results` (shards of a delayed study go to
/// [`super::delayed::run_merge`]).
///
/// # Errors
/// Unreadable or mismatched reports, or outputs that cannot be written.
pub fn run_merge_cli(args: &MergeArgs) -> Result<(), ExperimentError> {
    if args
        .files
        .first()
        .is_some_and(|f| crate::experiments::noise::is_noise_report(f))
    {
        return super::noise::run_merge(args);
    }
    let outputs = Outputs {
        out: args.out.clone(),
        json: args.json.clone(),
    };
    outputs.check()?;
    // Shards of a delayed study (detected from the first file's `experiment`).
    if args
        .files
        .first()
        .is_some_and(|f| crate::delayed::shards::is_delayed_report(f))
    {
        return super::delayed::run_merge(args).map_err(|e| ExperimentError::Usage(e.to_string()));
    }
    let mut parts = Vec::new();
    for f in &args.files {
        let r = crate::report::json::read(f).map_err(ExperimentError::Usage)?;
        parts.push((f.display().to_string(), r));
    }
    let merged = crate::report::merge(&parts).map_err(ExperimentError::Usage)?;
    let exp = experiments::experiment(&merged.experiment).ok_or_else(|| {
        ExperimentError::Usage(format!(
            "the reports are of an unknown experiment `{}`",
            merged.experiment
        ))
    })?;
    emit(&exp, &merged, &outputs)
}
