//! Study 2 (thesis 9.3, fig. 29): temporal generalisation with a go-signal.
//!
//! Shape-differentiated worlds (`delayed-shapes-a`: rectangular concavity → turn right;
//! `-b`: V-shaped → turn left; both on the left wall), the 10-range + 2-light robot,
//! the four nets (enhanced SRN 12 + 4 ctx → 4 → 2 + 12 predictors, hybrid, simple
//! dynamic memory, NARX). One training set per world with the go-signal flashed
//! `train_delay` (5) steps after the stimulus is lost; every net is then tested with the
//! go-signal at each step of `delays` (1..20) from every lateral start in both worlds.

use super::closed_loop::TestSpec;
use super::experiment::{
    BoardPath, DelayedError, JobInput, JobOutput, NetName, NetSpec, PointAcc, Settings,
    SettingsRecord, StudyReport, job_seed, progress, run_job,
};
use super::job::{JobRecord, ShardReport};
use super::task::{DelayedTask, Study};
use super::teacher::{Cue, TeacherConfig, teach};
use super::train::{Sequences, samples};
use crate::runner::{Shard, shard_runs};
use firmware::controllers::delayed::{
    DelayedEsrn, DelayedEsrn16, DelayedHybrid, DelayedNarx, DelayedSdm, STUDY2_INPUTS,
};

/// The experiment's name.
pub const NAME: &str = "delayed-2";

/// Training sets of both worlds (go-signal at `train_delay`).
///
/// # Errors
/// The teacher failed, or the robot does not give 12 inputs.
pub fn training_sets(
    tasks: &[DelayedTask; 2],
    train_delay: u32,
    laterals: &[f64],
    lo: f32,
    hi: f32,
) -> Result<[Sequences<STUDY2_INPUTS>; 2], DelayedError> {
    let mut out = Vec::with_capacity(2);
    for t in tasks {
        let cfgs: Vec<TeacherConfig> = laterals
            .iter()
            .map(|l| TeacherConfig {
                lateral: *l,
                ..TeacherConfig::with(Cue::GoSignal, train_delay)
            })
            .collect();
        let ds = teach(t, &cfgs)?;
        out.push(samples::<STUDY2_INPUTS>(&ds, lo, hi)?);
    }
    let b = out.pop().unwrap_or_default();
    let a = out.pop().unwrap_or_default();
    Ok([a, b])
}

/// Trains and tests one study-2 net.
///
/// # Errors
/// As [`run_job`].
pub fn dispatch(
    net: NetName,
    input: &JobInput<'_, STUDY2_INPUTS>,
) -> Result<JobOutput, DelayedError> {
    match net {
        NetName::Esrn => run_job(input, DelayedEsrn::with_study2),
        NetName::Sdm => run_job(input, DelayedSdm::with_study2),
        NetName::Narx => run_job(input, DelayedNarx::with_study2),
        NetName::Esrn16 => run_job(input, DelayedEsrn16::with_study2),
        NetName::Hybrid => run_job(input, DelayedHybrid::with_study2),
    }
}

/// The tests of one net: every go-signal step × every lateral start.
pub fn test_specs(s: &Settings) -> Vec<TestSpec> {
    let mut v = Vec::new();
    for &g in &s.delays {
        for &l in &s.laterals {
            v.push(TestSpec {
                lateral: l,
                go_delay: Some(g),
                tick_limit: s.tick_limit,
                judge_steps: s.judge_steps,
                decision: Some(g),
                trace: false,
            });
        }
    }
    v
}

/// The phase-1 check: from the centre, go-signal at the training step.
pub fn phase1_spec(s: &Settings) -> TestSpec {
    TestSpec {
        lateral: 0.0,
        go_delay: Some(s.train_delay),
        tick_limit: s.tick_limit,
        judge_steps: s.judge_steps,
        decision: Some(s.train_delay),
        trace: false,
    }
}

/// Runs study 2.
///
/// # Errors
/// Bad settings, a failed demonstration or a test that could not run.
pub fn run(s: &Settings) -> Result<StudyReport, DelayedError> {
    let jobs = run_jobs(s, Shard::WHOLE)?;
    aggregate(s.seed, &s.record(true), &jobs)
}

/// Runs shard `shard` of study 2: its jobs only ([`super::shards`]).
///
/// # Errors
/// As [`run`].
pub fn run_shard(s: &Settings, shard: Shard) -> Result<ShardReport, DelayedError> {
    let jobs = run_jobs(s, shard)?;
    let report = aggregate(s.seed, &s.record(true), &jobs)?;
    Ok(ShardReport::new(report, shard, jobs))
}

/// Runs the jobs of `shard`, by number: job `(net, seed index)` is number
/// `net · seeds + seed index`.
///
/// # Errors
/// As [`run`].
pub fn run_jobs(s: &Settings, shard: Shard) -> Result<Vec<JobRecord>, DelayedError> {
    s.check()?;
    let tasks = DelayedTask::pair(Study::Two);
    let sets = training_sets(
        &tasks,
        s.train_delay,
        &s.train_laterals,
        s.train.lo,
        s.train.hi,
    )?;
    let tests = test_specs(s);
    let p1 = phase1_spec(s);
    // (net, seed index)
    let jobs = shard_runs(s.nets.len(), s.seeds, shard);
    let outs = crate::runner::par_map(&jobs, s.jobs, progress(s, NAME), |&(si, k)| {
        let spec = &s.nets[si];
        let input = JobInput {
            tasks: &tasks,
            sets: [&sets[0], &sets[1]],
            config: spec.config(s.train.init_weight),
            seed: job_seed(s.seed, NAME, spec, s.train_delay, k),
            train: &s.train,
            tests: &tests,
            phase1_test: p1,
            path: &s.path,
        };
        dispatch(spec.net, &input)
    })?;
    Ok(jobs
        .iter()
        .zip(outs)
        .map(|(&(si, k), out)| JobRecord::new(si as u64 * u64::from(s.seeds) + u64::from(k), out))
        .collect())
}

/// The report of study 2 from the jobs `jobs` (in number order) under seed `seed` and
/// settings `rec`: every point counts the jobs given (all of them: the study's report).
///
/// # Errors
/// [`DelayedError::Usage`] for a job that does not fit the settings.
pub fn aggregate(
    seed: u64,
    rec: &SettingsRecord,
    jobs: &[JobRecord],
) -> Result<StudyReport, DelayedError> {
    let tasks = DelayedTask::pair(Study::Two);
    let nd = rec.delays.len();
    let nl = rec.laterals.len();
    let seeds = u64::from(rec.seeds.max(1));
    let mut accs: Vec<PointAcc> = vec![PointAcc::default(); rec.nets.len() * nd];
    for j in jobs {
        let k = (j.job % seeds) as u32;
        let si = usize::try_from(j.job / seeds)
            .ok()
            .filter(|si| *si < rec.nets.len())
            .ok_or_else(|| {
                DelayedError::Usage(format!("job {} is not a job of these settings", j.job))
            })?;
        if j.tests.len() != nd * nl {
            return Err(DelayedError::Usage(format!(
                "job {}: {} tests, expected {} (go steps x laterals)",
                j.job,
                j.tests.len(),
                nd * nl
            )));
        }
        for (i, pair) in j.tests.iter().enumerate() {
            let di = i / nl.max(1);
            let lateral = rec.laterals.get(i % nl.max(1)).copied().unwrap_or(0.0);
            if let Some(acc) = accs.get_mut(si * nd + di) {
                acc.tests.push((k, lateral, pair.clone()));
            }
        }
        for di in 0..nd {
            let acc = &mut accs[si * nd + di];
            acc.phase1.extend(j.phase1.iter().cloned());
            acc.train_wrong.push(j.train_wrong());
        }
    }
    let mut points = Vec::new();
    for (si, spec) in rec.nets.iter().enumerate() {
        for (di, &d) in rec.delays.iter().enumerate() {
            points.push(accs[si * nd + di].point(spec, d, &tasks));
        }
    }
    Ok(StudyReport {
        experiment: NAME.to_string(),
        seed,
        settings: rec.clone(),
        points,
        depth: Vec::new(),
    })
}

/// Re-runs one net with trajectories recorded: `spec`, seed index 0, from the centre,
/// go-signal at `go` (for the report's pictures).
///
/// # Errors
/// As [`run`].
pub fn example(s: &Settings, spec: &NetSpec, go: u32) -> Result<JobOutput, DelayedError> {
    let tasks = DelayedTask::pair(Study::Two);
    let sets = training_sets(
        &tasks,
        s.train_delay,
        &s.train_laterals,
        s.train.lo,
        s.train.hi,
    )?;
    let tests = [TestSpec {
        trace: true,
        go_delay: Some(go),
        decision: Some(go),
        ..phase1_spec(s)
    }];
    let input = JobInput {
        tasks: &tasks,
        sets: [&sets[0], &sets[1]],
        config: spec.config(s.train.init_weight),
        seed: job_seed(s.seed, NAME, spec, s.train_delay, 0),
        train: &s.train,
        tests: &tests,
        phase1_test: phase1_spec(s),
        path: &BoardPath::Direct,
    };
    dispatch(spec.net, &input)
}
