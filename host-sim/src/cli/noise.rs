//! `host-sim experiment noise` (the sensor-model sweep, [`crate::experiments::noise`]):
//! its own options, running it and its outputs; and `merge-results` of its shards.

use crate::experiments::ExperimentError;
use crate::experiments::noise::{self, NoiseReport, NoiseSettings};

use super::{ExperimentArgs, MergeArgs};

/// Options of `experiment noise`.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct NoiseArgs {
    /// noise: light and range σ of the board levels (comma-separated; the clean world
    /// is always a point too) [default: 0,0.005,0.01,0.02,0.05].
    #[arg(long, value_delimiter = ',', value_name = "SIGMAS")]
    pub levels: Option<Vec<f64>>,
    /// noise: ADC bits of the board levels (0 = no quantisation) [default: 10].
    #[arg(long, value_name = "N")]
    pub bits: Option<u8>,
    /// noise: gain miscalibration of the board levels, gain uniform in
    /// [1 − G, 1 + G] per sensor and run [default: 0.1].
    #[arg(long, value_name = "G")]
    pub gain: Option<f64>,
    /// noise: critic presets, comma-separated: thesis, robust [default: every one this
    /// build has].
    #[arg(long, value_delimiter = ',', value_name = "NAMES")]
    pub critics: Option<Vec<String>>,
}

impl NoiseArgs {
    /// Whether any option was given (they belong to `experiment noise` only).
    pub fn any(&self) -> bool {
        self.levels.is_some()
            || self.bits.is_some()
            || self.gain.is_some()
            || self.critics.is_some()
    }
}

/// The study's settings from the command line.
///
/// # Errors
/// A bad `--set`.
pub fn settings(args: &ExperimentArgs) -> Result<NoiseSettings, ExperimentError> {
    if args
        .set
        .iter()
        .any(|kv| kv.trim_start().starts_with("critic="))
    {
        return Err(ExperimentError::Usage(
            "--set critic=…: the noise study sets the critic itself; use --critics".into(),
        ));
    }
    let n = &args.noise;
    let d = NoiseSettings::default();
    Ok(NoiseSettings {
        base: args.settings()?,
        sigmas: n.levels.clone().unwrap_or(d.sigmas),
        bits: match n.bits {
            Some(0) => None,
            Some(b) => Some(b),
            None => d.bits,
        },
        gain: n.gain.unwrap_or(d.gain),
        critics: n.critics.clone(),
    })
}

/// Writes `--json` and `--out`; prints the table unless the JSON goes to stdout.
///
/// # Errors
/// A file could not be written.
pub fn emit(
    r: &NoiseReport,
    json: Option<&str>,
    out: Option<&std::path::Path>,
) -> Result<(), ExperimentError> {
    let text = noise::json(r);
    if let Some(dest) = json {
        crate::outputs::write_text(&text, dest, noise::NAME).map_err(ExperimentError::Io)?;
    }
    if let Some(dir) = out {
        noise::write_dir(r, dir).map_err(|e| {
            ExperimentError::Io(crate::outputs::with_fallback(e, &text, noise::NAME))
        })?;
    }
    if json != Some("-") {
        print!("{}", noise::table(r));
        if let Some(dir) = out {
            println!("wrote {}", dir.join("report.md").display());
        }
    }
    Ok(())
}

/// Runs `host-sim experiment noise`.
///
/// # Errors
/// Bad settings, a failed run, or outputs that cannot be written.
pub fn run_cli(args: &ExperimentArgs) -> Result<(), ExperimentError> {
    let s = settings(args)?;
    // outputs checked before any run (crate::outputs)
    crate::outputs::check(args.json.as_deref(), args.out.as_deref())
        .map_err(ExperimentError::Usage)?;
    let t0 = std::time::Instant::now();
    let r = noise::run(&s)?;
    emit(&r, args.json.as_deref(), args.out.as_deref())?;
    if !args.quiet {
        eprintln!(
            "noise: {} runs in {:.2} s ({} jobs)",
            r.entries.iter().map(|e| e.result.runs).sum::<u32>(),
            t0.elapsed().as_secs_f64(),
            s.base.jobs
        );
    }
    Ok(())
}

/// `merge-results` of noise-study shards.
///
/// # Errors
/// Unreadable or mismatched reports, or outputs that cannot be written.
pub fn run_merge(args: &MergeArgs) -> Result<(), ExperimentError> {
    let mut parts = Vec::new();
    for f in &args.files {
        let text = crate::limits::read_result_file(f).map_err(ExperimentError::Usage)?;
        let r = noise::parse(&text)
            .map_err(|e| ExperimentError::Usage(format!("{}: {e}", f.display())))?;
        parts.push((f.display().to_string(), r));
    }
    crate::outputs::check(args.json.as_deref(), args.out.as_deref())
        .map_err(ExperimentError::Usage)?;
    let merged = noise::merge(&parts).map_err(ExperimentError::Usage)?;
    emit(&merged, args.json.as_deref(), args.out.as_deref())
}
