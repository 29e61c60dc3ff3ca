//! `host-sim experiment delayed-1|delayed-2`: the options beyond the shared experiment
//! options, and the command itself.
//!
//! Shared options used: `--seed`, `--jobs`, `--out`, `--json` (`-` = stdout),
//! `--quiet`, `--tick-limit` (per test), `--transport` (inproc, shm, pipe, pty, serial:PATH) and `--variants`
//! (the nets: `esrn`, `hybrid`, `sdm`, `narx`). `--runs` does not apply (use
//! `--seeds`); `--world`, `--set`, `--checkpoint-every` and `--laps` are refused. `--shard i/n`
//! runs the jobs whose global number `% n == i` and writes only `--json` (a shard's
//! JSON, [`crate::delayed::shards`]); `host-sim merge-results` joins the shards into the
//! unsharded run's report ([`run_merge`]).

use std::path::PathBuf;

use crate::delayed::experiment::{
    BoardPath, DelayedError, GAINS, NetName, NetSpec, Settings, StudyReport,
};
use crate::delayed::shards::{self, ShardReport};
use crate::delayed::train::{Phase2Start, Recipe, TrainConfig, Training};
use crate::delayed::{report, study1, study2};
use crate::runner::Shard;

use super::{ExperimentArgs, MergeArgs};

/// The experiment names this module serves.
pub const NAMES: [&str; 2] = [study1::NAME, study2::NAME];

/// Whether `name` is a delayed-response experiment.
pub fn is_delayed(name: &str) -> bool {
    NAMES.contains(&name)
}

/// Options of the delayed-response studies (ignored by the other experiments).
#[derive(clap::Args, Debug, Clone, Default, PartialEq)]
pub struct DelayedArgs {
    /// delayed-1/2: delays of study 1 or go-signal steps of study 2, e.g. `1-20` or
    /// `1,2,5,10` (default 1-20).
    #[arg(long, value_name = "LIST")]
    pub delays: Option<String>,
    /// delayed-1/2: enhanced-SRN gains γ, comma-separated (default 0.1,0.3,0.5,0.7,0.9).
    #[arg(long, value_delimiter = ',', value_name = "G,…")]
    pub gains: Option<Vec<f32>>,
    /// delayed-1/2: training seeds per point (default: study 1 3, study 2 2; 1 to
    /// 100,000).
    #[arg(long, value_name = "N",
          value_parser = clap::value_parser!(u32).range(1..=i64::from(crate::limits::MAX_RUNS)))]
    pub seeds: Option<u32>,
    /// delayed-1/2: test start offsets right of the aisle centre (default -8,-4,0,4,8;
    /// write `--laterals=-8,0,8`).
    #[arg(
        long,
        value_delimiter = ',',
        allow_hyphen_values = true,
        value_name = "X,…"
    )]
    pub laterals: Option<Vec<f64>>,
    /// delayed-1/2: demonstration start offsets (default 0, the aisle centre).
    #[arg(
        long,
        value_delimiter = ',',
        allow_hyphen_values = true,
        value_name = "X,…"
    )]
    pub train_laterals: Option<Vec<f64>>,
    /// delayed-2: go-signal step of the training set (default 5).
    #[arg(long, value_name = "STEPS")]
    pub train_delay: Option<u32>,
    /// delayed-1/2: the training settings the options below start from: thesis
    /// (default; the thesis' phase-2 lr 0.07, momentum 0.15; 2,500 epochs, sequential,
    /// decision weight 1) or memory (phase 2 fresh, lr 0.015, momentum 0.9, 8,000
    /// epochs, decision weight 10). Phase 1 is the thesis' in both.
    #[arg(long, value_name = "NAME")]
    pub recipe: Option<String>,
    /// delayed-1/2: most epochs of phase 1 (default 500).
    #[arg(long, value_name = "N")]
    pub epochs1: Option<u32>,
    /// delayed-1/2: most epochs of phase 2 (recipe thesis 2,500, memory 8,000).
    #[arg(long, value_name = "N")]
    pub epochs2: Option<u32>,
    /// delayed-1/2: how the training phases connect: sequential (recipe thesis),
    /// fresh (recipe memory) or phase1.
    #[arg(long, value_name = "FROM")]
    pub phase2_start: Option<String>,
    /// delayed-1/2: net 45° steps for a turn verdict (default 4, a U-turn).
    #[arg(long, value_name = "N")]
    pub judge_steps: Option<u32>,
    /// delayed-1/2: step the controllers in-process without the link (faster).
    #[arg(long)]
    pub direct: bool,
    /// delayed-1/2: how the error reaches the weights: elman (default, one step in
    /// time, the thesis' reading) or bptt (truncated backprop through time).
    #[arg(long, value_name = "MODE")]
    pub training: Option<String>,
    /// delayed-1/2: with --training bptt, update every N frames (0 = once per
    /// sequence; default 16).
    #[arg(long, value_name = "N")]
    pub bptt_every: Option<u32>,
    /// delayed-1/2: weight of the decision frame's error (the first turn command;
    /// recipe thesis 1 = the plain squared error, memory 10).
    #[arg(long, value_name = "W")]
    pub decision_weight: Option<f32>,
    /// delayed-1/2: phase-1 learning rate (default 0.3, the thesis').
    #[arg(long, value_name = "LR")]
    pub lr1: Option<f32>,
    /// delayed-1/2: phase-2 learning rate (recipe thesis 0.07, memory 0.015).
    #[arg(long, value_name = "LR")]
    pub lr2: Option<f32>,
    /// delayed-1/2: phase-2 momentum (recipe thesis 0.15, memory 0.9).
    #[arg(long, value_name = "MU")]
    pub momentum2: Option<f32>,
}

/// Parses `1-20`, `1,3,5` or a mix (`1-5,10,20`).
///
/// # Errors
/// A message naming the bad part.
pub fn parse_delays(s: &str) -> Result<Vec<u32>, String> {
    let mut out = Vec::new();
    for part in s.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        let bad = || format!("--delays: `{part}` is not a number or a range like 1-20");
        if let Some((a, b)) = part.split_once('-') {
            let a: u32 = a.trim().parse().map_err(|_| bad())?;
            let b: u32 = b.trim().parse().map_err(|_| bad())?;
            if a > b || b - a > 1000 {
                return Err(bad());
            }
            out.extend(a..=b);
        } else {
            out.push(part.parse().map_err(|_| bad())?);
        }
    }
    out.sort_unstable();
    out.dedup();
    if out.is_empty() {
        return Err("--delays: none given".into());
    }
    Ok(out)
}

/// The settings `args` ask for.
///
/// # Errors
/// [`DelayedError::Usage`] for options that do not apply or do not parse.
pub fn settings(args: &ExperimentArgs) -> Result<Settings, DelayedError> {
    refuse_inapplicable(args)?;
    let d = &args.delayed;
    let study2 = args.name == study2::NAME;
    let mut s = if study2 {
        Settings::study2()
    } else {
        Settings::study1()
    };
    s.seed = args.seed;
    if let Some(r) = &d.recipe {
        s.recipe = Recipe::from_name(r)
            .ok_or_else(|| usage(format!("--recipe: `{r}` (choose memory or thesis)")))?;
        s.train = s.recipe.config();
    }
    if let Some(j) = args.jobs {
        s.jobs = j.max(1);
    }
    s.progress = !args.quiet;
    if let Some(t) = args.tick_limit {
        s.tick_limit = u64::from(t);
    }
    s.path = if d.direct {
        BoardPath::Direct
    } else {
        BoardPath::Link(args.transport.clone())
    };
    if let Some(x) = &d.delays {
        s.delays = parse_delays(x).map_err(usage)?;
    }
    if let Some(n) = d.seeds {
        s.seeds = n;
    }
    if let Some(l) = &d.laterals {
        s.laterals = l.clone();
    }
    if let Some(l) = &d.train_laterals {
        s.train_laterals = l.clone();
    }
    if let Some(t) = d.train_delay {
        s.train_delay = t;
    }
    if let Some(j) = d.judge_steps {
        s.judge_steps = j.max(1);
    }
    apply_training(d, &mut s.train)?;
    s.nets = nets(args, study2)?;
    Ok(s)
}

fn usage(s: String) -> DelayedError {
    DelayedError::Usage(s)
}

/// The shared experiment options the delayed studies refuse.
fn refuse_inapplicable(args: &ExperimentArgs) -> Result<(), DelayedError> {
    if args.shard.is_some() && args.out.is_some() {
        return Err(usage(format!(
            "{}: --shard writes only --json; join the shards with `host-sim merge-results \
             … --out DIR` for the report",
            args.name
        )));
    }
    if args.world.is_some() {
        return Err(usage(format!(
            "{}: --world does not apply (the study's own worlds are used)",
            args.name
        )));
    }
    if !args.set.is_empty() || args.checkpoint_every.is_some() {
        return Err(usage(format!(
            "{}: --set / --checkpoint-every do not apply",
            args.name
        )));
    }
    if args.laps != 1 {
        return Err(usage(format!(
            "{}: --laps does not apply (laps repeat the light sequence of crill and merge)",
            args.name
        )));
    }
    Ok(())
}

/// The training options over the recipe's settings.
fn apply_training(d: &DelayedArgs, t: &mut TrainConfig) -> Result<(), DelayedError> {
    if let Some(e) = d.epochs1 {
        t.phase1.epochs = e;
    }
    if let Some(e) = d.epochs2 {
        t.phase2.epochs = e;
    }
    if let Some(p) = &d.phase2_start {
        t.phase2_start = match p.as_str() {
            "fresh" => Phase2Start::Fresh,
            "phase1" => Phase2Start::FromPhase1,
            "sequential" => Phase2Start::Sequential,
            _ => {
                return Err(usage(format!(
                    "--phase2-start: `{p}` (choose sequential, fresh or phase1)"
                )));
            }
        };
    }
    if let Some(m) = &d.training {
        t.training = Training::from_name(m)
            .ok_or_else(|| usage(format!("--training: `{m}` (choose bptt or elman)")))?;
    }
    if let Some(k) = d.bptt_every {
        t.bptt_every = k;
    }
    if let Some(w) = d.decision_weight {
        if !(w.is_finite() && w > 0.0) {
            return Err(usage(format!(
                "--decision-weight: {w} is not a positive number"
            )));
        }
        t.decision_weight = w;
    }
    for (v, name, slot) in [
        (d.lr1, "--lr1", &mut t.phase1.lr),
        (d.lr2, "--lr2", &mut t.phase2.lr),
        (d.momentum2, "--momentum2", &mut t.phase2.momentum),
    ] {
        if let Some(v) = v {
            if !(v.is_finite() && v >= 0.0) {
                return Err(usage(format!("{name}: {v} is not a non-negative number")));
            }
            *slot = v;
        }
    }
    Ok(())
}

/// The nets `--variants` selects (default: study 1 the enhanced SRN, study 2 the
/// thesis' four), the enhanced SRN once per `--gains` gain.
fn nets(args: &ExperimentArgs, study2: bool) -> Result<Vec<NetSpec>, DelayedError> {
    let gains: Vec<f32> = args.delayed.gains.clone().unwrap_or_else(|| GAINS.to_vec());
    let mut names: Vec<NetName> = Vec::new();
    match &args.variants {
        None if study2 => names = NetName::THESIS.to_vec(),
        None => names.push(NetName::Esrn),
        Some(v) => {
            for n in v {
                let net = NetName::from_name(n).ok_or_else(|| {
                    usage(format!(
                        "--variants: `{n}` is not a net (esrn, hybrid, sdm, narx, esrn-16)"
                    ))
                })?;
                if !names.contains(&net) {
                    names.push(net);
                }
            }
        }
    }
    let mut out = Vec::new();
    for n in names {
        if n.has_gain() {
            out.extend(gains.iter().map(|g| NetSpec {
                net: n,
                gain: Some(*g),
            }));
        } else {
            out.push(NetSpec { net: n, gain: None });
        }
    }
    Ok(out)
}

/// Runs the study `args.name`.
///
/// # Errors
/// Bad options, a failed run, or outputs that cannot be written.
pub fn run_experiment(args: &ExperimentArgs) -> Result<(), DelayedError> {
    let s = settings(args)?;
    crate::outputs::check(args.json.as_deref(), args.out.as_deref())
        .map_err(DelayedError::Usage)?;
    if args.transport.is_external() && !args.delayed.direct {
        // Fail fast with the transport's own message if it is not available (for shm
        // without starting a firmware: the first test's handshake checks it).
        args.transport
            .preflight()
            .map_err(|e| DelayedError::Usage(e.to_string()))?;
    }
    if let Some(shard) = args.shard {
        return run_shard_cli(args, &s, shard);
    }
    let t0 = std::time::Instant::now();
    let report = run_study(&args.name, &s)?;
    let secs = t0.elapsed().as_secs_f64();
    if let Some(j) = &args.json {
        report.write_json(j)?;
    }
    if let Some(dir) = &args.out {
        report::write_dir(&report, &s, dir, secs).map_err(|e| {
            DelayedError::Io(crate::outputs::with_fallback(
                e.to_string(),
                &report.to_json(),
                &report.experiment,
            ))
        })?;
    }
    if args.json.as_deref() != Some("-") {
        print!("{}", report::summary_table(&report));
        if let Some(dir) = &args.out {
            println!("wrote {}", PathBuf::from(dir).join("report.md").display());
        }
    }
    if !args.quiet {
        let jobs = s.nets.len()
            * s.seeds as usize
            * if report.experiment == study1::NAME {
                s.delays.len()
            } else {
                1
            };
        eprintln!(
            "{}: {jobs} nets trained and {} tests in {secs:.1} s ({} jobs, {})",
            report.experiment,
            report.points.iter().map(|p| p.tests).sum::<u32>(),
            s.jobs,
            s.path.name()
        );
    }
    Ok(())
}

/// `--shard i/n`: runs the shard's jobs, writes its JSON (`--json`) and prints the
/// table of its own points.
fn run_shard_cli(args: &ExperimentArgs, s: &Settings, shard: Shard) -> Result<(), DelayedError> {
    let t0 = std::time::Instant::now();
    let part = run_study_shard(&args.name, s, shard)?;
    let secs = t0.elapsed().as_secs_f64();
    if let Some(j) = &args.json {
        part.write_json(j)?;
    }
    if args.json.as_deref() != Some("-") {
        println!(
            "shard {shard}: {} of {} jobs (points count only these; join the shards with \
             merge-results)",
            part.jobs.len(),
            shards::job_count(&args.name, &part.report.settings)?
        );
        print!("{}", report::summary_table(&part.report));
    }
    if !args.quiet {
        eprintln!(
            "{} shard {shard}: {} nets trained and {} tests in {secs:.1} s ({} jobs, {})",
            part.report.experiment,
            part.jobs.len(),
            part.report.points.iter().map(|p| p.tests).sum::<u32>(),
            s.jobs,
            s.path.name()
        );
    }
    Ok(())
}

/// Runs shard `shard` of study `name` (`delayed-1` / `delayed-2`) with `s`.
///
/// # Errors
/// As [`study1::run_shard`] / [`study2::run_shard`].
pub fn run_study_shard(
    name: &str,
    s: &Settings,
    shard: Shard,
) -> Result<ShardReport, DelayedError> {
    match name {
        study1::NAME => study1::run_shard(s, shard),
        study2::NAME => study2::run_shard(s, shard),
        _ => Err(DelayedError::Usage(format!("unknown experiment {name}"))),
    }
}

/// `host-sim merge-results` on delayed-study shards: joins them ([`shards::merge`])
/// and writes what the unsharded run writes: `--json`, `--out` (the report's files;
/// report.md says it was joined instead of the run time) and the table on stdout.
///
/// # Errors
/// Unreadable or mismatched shards, or outputs that cannot be written.
pub fn run_merge(args: &MergeArgs) -> Result<(), DelayedError> {
    let mut parts = Vec::new();
    for f in &args.files {
        let r = ShardReport::read(f).map_err(DelayedError::Usage)?;
        parts.push((f.display().to_string(), r));
    }
    let report = shards::merge(&parts).map_err(DelayedError::Usage)?;
    if let Some(j) = &args.json {
        report.write_json(j)?;
    }
    if let Some(dir) = &args.out {
        let s = Settings::from_record(report.seed, &report.settings);
        report::write_dir_timed(&report, &s, dir, None)?;
    }
    if args.json.as_deref() != Some("-") {
        print!("{}", report::summary_table(&report));
        if let Some(dir) = &args.out {
            println!("wrote {}", dir.join("report.md").display());
        }
    }
    Ok(())
}

/// Runs study `name` (`delayed-1` / `delayed-2`) with `s`.
///
/// # Errors
/// As [`study1::run`] / [`study2::run`].
pub fn run_study(name: &str, s: &Settings) -> Result<StudyReport, DelayedError> {
    match name {
        study1::NAME => study1::run(s),
        study2::NAME => study2::run(s),
        _ => Err(DelayedError::Usage(format!("unknown experiment {name}"))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn delay_lists_parse() {
        assert_eq!(parse_delays("1-3,5").unwrap(), vec![1, 2, 3, 5]);
        assert_eq!(parse_delays("5,1,1").unwrap(), vec![1, 5]);
        assert!(parse_delays("3-1").is_err());
        assert!(parse_delays("x").unwrap_err().contains("`x`"));
        assert!(parse_delays("").is_err());
    }
}
