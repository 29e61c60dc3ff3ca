//! `host-sim experiment noise`: learning under real sensors. Sweeps the sensor-model
//! strength (light and range σ, each level with `--bits`-bit quantisation and ±`--gain`
//! gain miscalibration, [`SensorModels::board`]) on `crill-lights` for every
//! light-sequence variant (table 6's and table 2's), with each critic preset side by
//! side (docs/EXPERIMENTS.md, "Noise").
//!
//! - **Points.** One point per critic × level; the first level is always the clean
//!   world (no sensor model), then one board level per `--levels` σ (σ = 0 is the
//!   board with quantisation and miscalibration but no noise).
//! - **Critics** are named presets of configuration overrides applied through
//!   `--set` ([`super::ConfigOverrides`]): `thesis` (none: the thesis' critic) and
//!   `robust` (`critic=robust`), `field` (`critic=field`) and `board` (`profile=board`:
//!   the field critic with the learning rates and initial weights of
//!   [`protocol::ControllerConfig::noisy_board`]), offered when this build's
//!   configuration knows the key. Further `--set` items apply to every point after the
//!   preset.
//! - **Runs and seeds** are those of the other experiments: run `r` of variant `v` has
//!   the same seeds at every point (common random numbers: a level differs from the
//!   next only by its sensor models), `--shard i/n` shards each point's runs as
//!   [`super::run`] does, and `merge-results` rejoins the shards byte for byte.

use std::fmt::Write as _;
use std::path::Path;

use serde::{Deserialize, Serialize};

use super::{ConfigOverrides, Experiment, ExperimentError, Settings, Variant};
use crate::link::Goal;
use crate::report::{Report, ShardInfo, VariantReport};
use crate::world::SensorModels;

/// The experiment's name.
pub const NAME: &str = "noise";

/// Default σ levels.
pub const DEFAULT_LEVELS: [f64; 5] = [0.0, 0.005, 0.01, 0.02, 0.05];

/// Default ADC resolution of the board levels.
pub const DEFAULT_BITS: u8 = 10;

/// Default gain miscalibration of the board levels (±10 %).
pub const DEFAULT_GAIN: f64 = 0.1;

/// A critic preset: a name and the `--set` items it stands for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CriticPreset {
    /// Name in reports and `--critics`.
    pub name: &'static str,
    /// The configuration overrides (`KEY=VALUE`).
    pub set: &'static [&'static str],
}

/// Every critic preset, in report order.
pub const CRITICS: [CriticPreset; 4] = [
    CriticPreset {
        name: "thesis",
        set: &[],
    },
    CriticPreset {
        name: "robust",
        set: &["critic=robust"],
    },
    CriticPreset {
        name: "field",
        set: &["critic=field"],
    },
    CriticPreset {
        name: "board",
        set: &["profile=board"],
    },
];

impl CriticPreset {
    /// Its overrides, or why this build cannot apply them.
    ///
    /// # Errors
    /// The configuration does not know the preset's key or value.
    pub fn overrides(&self) -> Result<ConfigOverrides, String> {
        let items: Vec<String> = self.set.iter().map(|s| s.to_string()).collect();
        ConfigOverrides::parse(&items)
    }

    /// Whether this build can apply it.
    pub fn available(&self) -> bool {
        self.overrides().is_ok()
    }
}

/// The presets `--critics` names (default: every available one).
///
/// # Errors
/// An unknown or unavailable preset.
pub fn select_critics(names: Option<&[String]>) -> Result<Vec<CriticPreset>, ExperimentError> {
    let Some(names) = names else {
        return Ok(CRITICS.iter().copied().filter(|c| c.available()).collect());
    };
    let mut out = Vec::new();
    for n in names {
        let Some(c) = CRITICS.iter().find(|c| c.name == n) else {
            return Err(ExperimentError::Usage(format!(
                "--critics: unknown critic `{n}` (critics: {})",
                CRITICS.map(|c| c.name).join(", ")
            )));
        };
        if let Err(e) = c.overrides() {
            return Err(ExperimentError::Usage(format!(
                "--critics: `{n}` is not available in this build ({e})"
            )));
        }
        if !out.contains(c) {
            out.push(*c);
        }
    }
    Ok(out)
}

/// One sensor-model level of the sweep.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Level {
    /// Name in reports: `clean`, or `σ=0.02`.
    pub name: String,
    /// Whether it is the clean world (no sensor model at all).
    pub clean: bool,
    /// Light and range Gaussian σ.
    pub sigma: f64,
    /// ADC bits (`None`: not quantised).
    pub bits: Option<u8>,
    /// Gain miscalibration (uniform in `[1 − gain, 1 + gain]`).
    pub gain: f64,
    /// The sensor models the world gets.
    pub models: SensorModels,
}

impl Level {
    /// The clean world.
    pub fn clean() -> Level {
        Level {
            name: "clean".into(),
            clean: true,
            sigma: 0.0,
            bits: None,
            gain: 0.0,
            models: SensorModels::none(),
        }
    }

    /// A board level: σ on light and range, `bits`-bit quantisation, ±`gain`.
    pub fn board(sigma: f64, bits: Option<u8>, gain: f64) -> Level {
        Level {
            name: format!("σ={sigma}"),
            clean: false,
            sigma,
            bits,
            gain,
            models: SensorModels::board(sigma, bits, gain),
        }
    }
}

/// The levels of a sweep: the clean world, then one board level per σ.
///
/// # Errors
/// A σ that is negative or not finite, a σ given twice, bits outside 1..=16, a gain
/// outside `[0, 1)`.
pub fn levels(sigmas: &[f64], bits: Option<u8>, gain: f64) -> Result<Vec<Level>, ExperimentError> {
    let bad = |m: String| Err(ExperimentError::Usage(m));
    if bits.is_some_and(|b| !(1..=16).contains(&b)) {
        return bad("--bits: must be in 1..=16 (0 = no quantisation)".into());
    }
    if !(gain.is_finite() && (0.0..1.0).contains(&gain)) {
        return bad(format!("--gain: must be in [0, 1), got {gain}"));
    }
    let mut out = vec![Level::clean()];
    for (i, &s) in sigmas.iter().enumerate() {
        if !(s.is_finite() && s >= 0.0) {
            return bad(format!("--levels: σ must be ≥ 0, got {s}"));
        }
        if sigmas[..i].contains(&s) {
            return bad(format!("--levels: σ {s} given twice"));
        }
        out.push(Level::board(s, bits, gain));
    }
    Ok(out)
}

/// The experiment: every light-sequence variant of `merge` and `crill` (each once).
pub fn experiment() -> Experiment {
    let mut variants: Vec<Variant> = super::merge::variants();
    for v in super::crill::variants() {
        if !variants.iter().any(|w| w.name == v.name) {
            variants.push(v);
        }
    }
    Experiment {
        name: NAME,
        title: "Learning under real sensors: completion and ticks against sensor-model strength",
        default_world: "crill-lights",
        variants,
        goal: Goal::FinalLight,
        stop_on_success: true,
        curve_bucket: 250,
        default_tick_limit: None,
        thesis_table: None,
        thesis: Vec::new(),
    }
}

/// How to run the study.
#[derive(Clone, Debug, PartialEq)]
pub struct NoiseSettings {
    /// The settings every point runs with (runs, seed, jobs, shard, world, variants,
    /// transport, `--set`, …).
    pub base: Settings,
    /// σ of the board levels.
    pub sigmas: Vec<f64>,
    /// ADC bits of the board levels (`None`: none).
    pub bits: Option<u8>,
    /// Gain miscalibration of the board levels.
    pub gain: f64,
    /// Critic presets (`None`: every available one).
    pub critics: Option<Vec<String>>,
}

impl Default for NoiseSettings {
    fn default() -> Self {
        NoiseSettings {
            base: Settings::default(),
            sigmas: DEFAULT_LEVELS.to_vec(),
            bits: Some(DEFAULT_BITS),
            gain: DEFAULT_GAIN,
            critics: None,
        }
    }
}

/// One variant at one critic and level: the experiment JSON's variant entry plus the
/// point.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Entry {
    /// Critic preset.
    pub critic: String,
    /// Level name.
    pub level: String,
    /// The level's σ (light and range).
    pub sigma: f64,
    /// The level's ADC bits.
    pub bits: Option<u8>,
    /// The level's gain miscalibration.
    pub gain: f64,
    /// Whether the level is the clean world.
    pub clean: bool,
    /// Percentage of runs completed.
    pub completed_pct: Option<f64>,
    /// Mean ticks of successful runs / the world's optimum.
    pub x_optimum: Option<f64>,
    /// The variant's results, as in every experiment report.
    #[serde(flatten)]
    pub result: VariantReport,
}

/// The noise study's report.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct NoiseReport {
    /// `noise`.
    pub experiment: String,
    /// Master seed.
    pub seed: u64,
    /// Tick limit.
    pub tick_limit: u32,
    /// The world's reference optimum.
    pub optimal_ticks: Option<u32>,
    /// World name.
    pub world: String,
    /// Where the world came from.
    pub world_origin: String,
    /// The clean world's content hash (`World::content_hash`): what `merge-results`
    /// compares, whatever path named the world.
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub world_hash: String,
    /// Lights in the world.
    pub light_count: u32,
    /// Runs per variant and point.
    pub runs_per_variant: u32,
    /// Transport.
    pub transport: String,
    /// Success criterion.
    pub goal: String,
    /// Learning-curve bucket.
    pub curve_bucket: u32,
    /// `--set` items applied after each critic preset.
    pub overrides: Vec<String>,
    /// The shard this report holds (`null`: all runs).
    pub shard: Option<ShardInfo>,
    /// The critic presets, in order, with their overrides.
    pub critics: Vec<(String, Vec<String>)>,
    /// The levels, in order.
    pub levels: Vec<Level>,
    /// Variants in order.
    pub variants: Vec<String>,
    /// Per critic (outer), level, variant (inner).
    pub entries: Vec<Entry>,
}

impl NoiseReport {
    /// The entry of one variant at one point.
    pub fn entry(&self, critic: &str, level: &str, variant: &str) -> Option<&Entry> {
        self.entries
            .iter()
            .find(|e| e.critic == critic && e.level == level && e.result.name == variant)
    }

    /// The experiment report of one point (what [`super::run`] gives for it).
    pub fn point_report(&self, critic: &str, level: &str) -> Report {
        let mut overrides: Vec<String> = self
            .critics
            .iter()
            .find(|(c, _)| c == critic)
            .map(|(_, o)| o.clone())
            .unwrap_or_default();
        overrides.extend(self.overrides.iter().cloned());
        Report {
            experiment: self.experiment.clone(),
            seed: self.seed,
            tick_limit: self.tick_limit,
            optimal_ticks: self.optimal_ticks,
            world: self.world.clone(),
            world_origin: self.world_origin.clone(),
            world_hash: self.world_hash.clone(),
            laps: 1,
            light_count: self.light_count,
            runs_per_variant: self.runs_per_variant,
            transport: self.transport.clone(),
            goal: self.goal.clone(),
            curve_bucket: self.curve_bucket,
            overrides,
            shard: self.shard,
            variants: self
                .entries
                .iter()
                .filter(|e| e.critic == critic && e.level == level)
                .map(|e| e.result.clone())
                .collect(),
        }
    }

    /// Assembles the report from each point's experiment report.
    fn assemble(
        first: &Report,
        user: &ConfigOverrides,
        critics: &[(String, Vec<String>)],
        levels: Vec<Level>,
        points: Vec<(String, String, Report)>,
    ) -> NoiseReport {
        let variants = first.variants.iter().map(|v| v.name.clone()).collect();
        let mut entries = Vec::new();
        for (critic, level, r) in points {
            let Some(l) = levels.iter().find(|l| l.name == level) else {
                continue;
            };
            for v in r.variants {
                entries.push(entry(&critic, l, r.optimal_ticks, v));
            }
        }
        NoiseReport {
            experiment: NAME.to_string(),
            seed: first.seed,
            tick_limit: first.tick_limit,
            optimal_ticks: first.optimal_ticks,
            world: first.world.clone(),
            world_origin: first.world_origin.clone(),
            world_hash: first.world_hash.clone(),
            light_count: first.light_count,
            runs_per_variant: first.runs_per_variant,
            transport: first.transport.clone(),
            goal: first.goal.clone(),
            curve_bucket: first.curve_bucket,
            overrides: user.to_strings(),
            shard: first.shard,
            critics: critics.to_vec(),
            levels,
            variants,
            entries,
        }
    }
}

fn entry(critic: &str, l: &Level, optimum: Option<u32>, v: VariantReport) -> Entry {
    let completed_pct = (v.runs > 0).then(|| 100.0 * f64::from(v.successes) / f64::from(v.runs));
    let x_optimum = match (v.mean_ticks, optimum) {
        (Some(m), Some(o)) if o > 0 => Some(m / f64::from(o)),
        _ => None,
    };
    Entry {
        critic: critic.to_string(),
        level: l.name.clone(),
        sigma: l.sigma,
        bits: l.bits,
        gain: l.gain,
        clean: l.clean,
        completed_pct,
        x_optimum,
        result: v,
    }
}

/// Runs the study (this process's shard of it).
///
/// # Errors
/// Bad settings, or a run that failed to execute.
pub fn run(s: &NoiseSettings) -> Result<NoiseReport, ExperimentError> {
    let exp = experiment();
    let critics = select_critics(s.critics.as_deref())?;
    let levels = levels(&s.sigmas, s.bits, s.gain)?;
    if let Some((k, _)) = s
        .base
        .overrides
        .pairs
        .iter()
        .find(|(k, _)| k == "critic" || k == "profile")
    {
        return Err(ExperimentError::Usage(format!(
            "--set {k}=…: the noise study sets the critic itself; use --critics"
        )));
    }
    let (world, tick_limit) =
        super::resolve_world(&exp, s.base.world.as_deref(), s.base.tick_limit)?;
    let mut points = Vec::new();
    let mut critic_info = Vec::new();
    for c in &critics {
        let preset = c.overrides().map_err(ExperimentError::Usage)?;
        critic_info.push((c.name.to_string(), preset.to_strings()));
        let mut settings = s.base.clone();
        settings.overrides.pairs = preset.pairs.clone();
        settings
            .overrides
            .pairs
            .extend(s.base.overrides.pairs.iter().cloned());
        for l in &levels {
            let w = world
                .with_sensor_models(l.models.clone())
                .map_err(|e| ExperimentError::Usage(format!("level {}: {e:?}", l.name)))?;
            let r = super::run_in_world(&exp, &settings, &w, tick_limit)?;
            points.push((c.name.to_string(), l.name.clone(), r));
        }
    }
    let Some(first) = points.first().map(|p| p.2.clone()) else {
        return Err(ExperimentError::Usage("--critics: none selected".into()));
    };
    Ok(NoiseReport::assemble(
        &first,
        &s.base.overrides,
        &critic_info,
        levels,
        points,
    ))
}

/// Joins shard reports of one noise study (as [`crate::report::merge`] does for each
/// point); all shards merged equal the unsharded report.
///
/// # Errors
/// The reports are not shards of one study, or some are missing.
pub fn merge(parts: &[(String, NoiseReport)]) -> Result<NoiseReport, String> {
    let Some((first_name, first)) = parts.first() else {
        return Err("merge-results: no reports given".into());
    };
    for (name, r) in parts {
        if r.critics != first.critics || r.levels != first.levels || r.variants != first.variants {
            return Err(format!(
                "{name} and {first_name} are not shards of one noise study: critics, levels or variants differ"
            ));
        }
    }
    let mut points = Vec::new();
    for (c, _) in &first.critics {
        for l in &first.levels {
            let reps: Vec<(String, Report)> = parts
                .iter()
                .map(|(n, r)| (n.clone(), r.point_report(c, &l.name)))
                .collect();
            let merged = crate::report::merge(&reps)
                .map_err(|e| format!("critic {c}, level {}: {e}", l.name))?;
            points.push((c.clone(), l.name.clone(), merged));
        }
    }
    let base = points
        .first()
        .map(|p| p.2.clone())
        .ok_or("merge-results: the reports have no points")?;
    let user = ConfigOverrides::parse(&first.overrides)?;
    Ok(NoiseReport::assemble(
        &base,
        &user,
        &first.critics,
        first.levels.clone(),
        points,
    ))
}

/// The report as JSON text (pretty, one trailing newline).
pub fn json(r: &NoiseReport) -> String {
    let mut s = serde_json::to_string_pretty(r).unwrap_or_default();
    s.push('\n');
    s
}

/// Parses a report written by [`json`].
///
/// # Errors
/// serde_json's message.
pub fn parse(text: &str) -> Result<NoiseReport, String> {
    serde_json::from_str(text).map_err(|e| format!("not a noise study report: {e}"))
}

/// Whether a JSON report file is a noise study's.
pub fn is_noise_report(path: &Path) -> bool {
    crate::limits::read_result_file(path)
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .is_some_and(|v| v.get("experiment").and_then(|e| e.as_str()) == Some(NAME))
}

fn cell(x: Option<f64>, digits: usize) -> String {
    x.map_or_else(|| "—".to_string(), |v| format!("{v:.digits$}"))
}

/// The results table (Markdown; also printed to stdout).
pub fn table(r: &NoiseReport) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "| variant | critic | level | σ | bits | gain | completed | mean ticks | s.d. | × optimum |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|");
    for v in &r.variants {
        for (c, _) in &r.critics {
            for l in &r.levels {
                let Some(e) = r.entry(c, &l.name, v) else {
                    continue;
                };
                let _ = writeln!(
                    s,
                    "| {v} | {c} | {} | {} | {} | {} | {}/{} | {} | {} | {} |",
                    l.name,
                    l.sigma,
                    l.bits.map_or_else(|| "—".to_string(), |b| b.to_string()),
                    if l.gain > 0.0 {
                        format!("±{}", l.gain)
                    } else {
                        "—".into()
                    },
                    e.result.successes,
                    e.result.runs,
                    cell(e.result.mean_ticks, 1),
                    cell(e.result.sd_ticks, 1),
                    cell(e.x_optimum, 2),
                );
            }
        }
    }
    s
}

/// `report.md`.
pub fn report_md(r: &NoiseReport) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# {}\n", experiment().title);
    let _ = writeln!(
        s,
        "World `{}` ({}), seed {}, {} runs per variant and point, tick limit {}, reference optimum {} ticks, transport {}{}.\n",
        r.world,
        r.world_origin,
        r.seed,
        r.runs_per_variant,
        r.tick_limit,
        r.optimal_ticks
            .map_or_else(|| "n/a".into(), |o| o.to_string()),
        r.transport,
        if r.overrides.is_empty() {
            String::new()
        } else {
            format!(", --set {}", r.overrides.join(" "))
        }
    );
    if let Some(sh) = r.shard {
        let _ = writeln!(s, "**Shard {}/{} only.**\n", sh.index, sh.count);
    }
    let _ = writeln!(s, "Levels:\n");
    for l in &r.levels {
        let what = if l.clean {
            "the clean world: no sensor model".to_string()
        } else {
            format!(
                "light and range σ {}, {}, gain uniform in [{}, {}] per sensor and run",
                l.sigma,
                l.bits
                    .map_or_else(|| "no quantisation".to_string(), |b| format!("{b}-bit ADC")),
                1.0 - l.gain,
                1.0 + l.gain
            )
        };
        let _ = writeln!(s, "- `{}`: {what}", l.name);
    }
    let _ = writeln!(s, "\nCritics:\n");
    for (c, o) in &r.critics {
        let set = if o.is_empty() {
            "no override (the thesis' critic)".to_string()
        } else {
            format!("`--set {}`", o.join(" "))
        };
        let _ = writeln!(s, "- `{c}`: {set}");
    }
    let _ = writeln!(
        s,
        "\nEvery point runs the same seeds (run r of a variant has the same controller and \
         sim seed at every level), so a level differs from the next only by its sensor \
         models. `completed` counts runs that put out the last light within the tick \
         limit; `mean ticks` and `× optimum` are over completed runs only.\n"
    );
    s.push_str(&table(r));
    let _ = writeln!(
        s,
        "\n![completion against σ](noise-completion.png)\n\n![× optimum against σ](noise-optimum.png)"
    );
    s
}

/// `runs.csv`: the experiment CSV of every point, with `critic,level,sigma` first.
pub fn csv(r: &NoiseReport) -> String {
    let mut out = String::new();
    let mut header = false;
    for (c, _) in &r.critics {
        for l in &r.levels {
            let text = crate::report::csv::to_string(&r.point_report(c, &l.name));
            let mut lines = text.lines();
            if let Some(h) = lines.next()
                && !header
            {
                let _ = writeln!(out, "critic,level,sigma,{h}");
                header = true;
            }
            for row in lines {
                let _ = writeln!(out, "{c},{},{},{row}", l.name, l.sigma);
            }
        }
    }
    out
}

/// The chart of one figure (`completion`: percent completed; else × optimum) against
/// σ: one line per variant × critic over the board levels, a dashed segment from the
/// clean world (at σ = 0) to the first board level.
pub fn chart_data(r: &NoiseReport, completion: bool) -> crate::plots::curves::Curves {
    let value = |e: &Entry| {
        if completion {
            e.completed_pct
        } else {
            e.x_optimum
        }
    };
    let mut curves = Vec::new();
    let mut ymax: f64 = if completion { 100.0 } else { 1.0 };
    for v in &r.variants {
        for (c, _) in &r.critics {
            let pts = |clean: bool| -> Vec<(f64, f64)> {
                r.levels
                    .iter()
                    .filter(|l| l.clean == clean)
                    .filter_map(|l| r.entry(c, &l.name, v))
                    .filter_map(|e| value(e).map(|y| (e.sigma, y)))
                    .collect()
            };
            let solid = pts(false);
            let mut dashed = pts(true);
            if let (Some(&first), false) = (solid.first(), dashed.is_empty()) {
                dashed.push(first);
            }
            ymax = solid
                .iter()
                .chain(&dashed)
                .map(|p| p.1)
                .fold(ymax, f64::max);
            curves.push(crate::plots::curves::Curve {
                label: format!("{v} / {c}"),
                solid,
                dashed,
            });
        }
    }
    let xmax = r.levels.iter().map(|l| l.sigma).fold(0.0, f64::max);
    let (title, y_label) = if completion {
        ("runs completed against sensor noise sigma", "completed (%)")
    } else {
        (
            "mean ticks / optimum against sensor noise sigma",
            "x optimum",
        )
    };
    crate::plots::curves::Curves {
        title: format!("{}: {title}", r.world),
        subtitle: format!(
            "seed {}, {} runs per point; dashed = from the clean world (no sensor model)",
            r.seed, r.runs_per_variant
        ),
        x_label: "sigma (light and range)".into(),
        y_label: y_label.into(),
        x: (0.0, if xmax > 0.0 { xmax } else { 1.0 }),
        y: (0.0, if completion { 100.0 } else { ymax * 1.05 }),
        curves,
        size: (1100, 620),
    }
}

/// Writes `--out DIR`: report.md, runs.csv, report.json, noise-completion.png,
/// noise-optimum.png.
///
/// # Errors
/// A file could not be written.
pub fn write_dir(r: &NoiseReport, dir: &Path) -> Result<(), String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    let write = |name: &str, text: String| {
        std::fs::write(dir.join(name), text)
            .map_err(|e| format!("cannot write {}: {e}", dir.join(name).display()))
    };
    write("report.md", report_md(r))?;
    write("runs.csv", csv(r))?;
    write("report.json", json(r))?;
    for (name, completion) in [("noise-completion.png", true), ("noise-optimum.png", false)] {
        let c = crate::plots::curves::curves(&chart_data(r, completion));
        let path = dir.join(name);
        c.save(&path)
            .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    }
    Ok(())
}
