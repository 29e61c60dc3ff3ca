//! Study 1 (thesis 9.3, fig. 27): memory depth of the enhanced SRN.
//!
//! Mirror-image worlds (`delayed-mirror-left` / `-right`: a notch on the left → turn
//! right, on the right → turn left), the 6-range + 2-light robot, the enhanced SRN
//! 8 + 4 ctx → 4 → 2 + 8 predictors. For every delay `d` (1..20) the teacher makes a
//! training set in each world (the U-turn `d` steps after the stimulus is lost); for
//! every gain γ and seed a net is trained on it (phase 1 per world, phase 2 on both)
//! and tested closed-loop from every lateral start in both worlds. Score per point
//! = 2 × fraction correct − 1. The depth of memory is where the score stops being
//! above chance ([`super::experiment::depths`]).

use super::closed_loop::TestSpec;
use super::experiment::{
    BoardPath, DelayedError, JobInput, JobOutput, NetName, NetSpec, PointAcc, Settings,
    SettingsRecord, StudyReport, depths, job_seed, progress, run_job,
};
use super::job::{JobRecord, ShardReport};
use super::task::{DelayedTask, Study};
use super::teacher::{Cue, TeacherConfig, teach};
use super::train::{Sequences, samples};
use crate::runner::{Shard, shard_runs};
use firmware::controllers::delayed::{
    DelayedEsrn, DelayedEsrn16, DelayedHybrid, DelayedNarx, DelayedSdm, STUDY1_INPUTS,
};

/// The experiment's name.
pub const NAME: &str = "delayed-1";

/// Training sets of both worlds for one delay.
///
/// # Errors
/// The teacher failed, or the robot does not give 8 inputs.
pub fn training_sets(
    tasks: &[DelayedTask; 2],
    delay: u32,
    laterals: &[f64],
    lo: f32,
    hi: f32,
) -> Result<[Sequences<STUDY1_INPUTS>; 2], DelayedError> {
    let mut out = Vec::with_capacity(2);
    for t in tasks {
        let cfgs: Vec<TeacherConfig> = laterals
            .iter()
            .map(|l| TeacherConfig {
                lateral: *l,
                ..TeacherConfig::with(Cue::Delay, delay)
            })
            .collect();
        let ds = teach(t, &cfgs)?;
        out.push(samples::<STUDY1_INPUTS>(&ds, lo, hi)?);
    }
    let b = out.pop().unwrap_or_default();
    let a = out.pop().unwrap_or_default();
    Ok([a, b])
}

/// Trains and tests one study-1 net.
///
/// # Errors
/// As [`run_job`]; [`DelayedError::Usage`] for a net this build does not offer.
pub fn dispatch(
    net: NetName,
    input: &JobInput<'_, STUDY1_INPUTS>,
) -> Result<JobOutput, DelayedError> {
    match net {
        NetName::Esrn => run_job(input, DelayedEsrn::with_study1),
        NetName::Sdm => run_job(input, DelayedSdm::with_study1),
        NetName::Narx => run_job(input, DelayedNarx::with_study1),
        NetName::Esrn16 => run_job(input, DelayedEsrn16::with_study1),
        NetName::Hybrid => run_job(input, DelayedHybrid::with_study1),
    }
}

/// The test specs of a point at `delay`: one per lateral start; the forced choice is
/// read `delay` ticks after the stimulus is lost (when the teacher turned).
pub fn test_specs(s: &Settings, delay: u32) -> Vec<TestSpec> {
    s.laterals
        .iter()
        .map(|l| TestSpec {
            lateral: *l,
            decision: Some(delay),
            ..phase1_spec(s, delay)
        })
        .collect()
}

/// The phase-1 check at `delay`: from the centre.
pub fn phase1_spec(s: &Settings, delay: u32) -> TestSpec {
    TestSpec {
        lateral: 0.0,
        go_delay: None,
        tick_limit: s.tick_limit,
        judge_steps: s.judge_steps,
        decision: Some(delay),
        trace: false,
    }
}

/// Runs study 1.
///
/// # Errors
/// Bad settings, a failed demonstration or a test that could not run.
pub fn run(s: &Settings) -> Result<StudyReport, DelayedError> {
    let jobs = run_jobs(s, Shard::WHOLE)?;
    aggregate(s.seed, &s.record(false), &jobs)
}

/// Runs shard `shard` of study 1: its jobs only ([`super::shards`]).
///
/// # Errors
/// As [`run`].
pub fn run_shard(s: &Settings, shard: Shard) -> Result<ShardReport, DelayedError> {
    let jobs = run_jobs(s, shard)?;
    let report = aggregate(s.seed, &s.record(false), &jobs)?;
    Ok(ShardReport::new(report, shard, jobs))
}

/// Runs the jobs of `shard`, by number: job `(net, delay, seed index)` is number
/// `(net · delays + delay) · seeds + seed index`.
///
/// # Errors
/// As [`run`].
pub fn run_jobs(s: &Settings, shard: Shard) -> Result<Vec<JobRecord>, DelayedError> {
    s.check()?;
    let tasks = DelayedTask::pair(Study::One);
    let nd = s.delays.len();
    // (net · delays + delay, seed index)
    let jobs = shard_runs(s.nets.len() * nd, s.seeds, shard);
    // The training sets of the delays this shard's jobs train on.
    let mut sets = Vec::with_capacity(nd);
    for (di, &d) in s.delays.iter().enumerate() {
        sets.push(if jobs.iter().any(|(g, _)| g % nd == di) {
            Some(training_sets(
                &tasks,
                d,
                &s.train_laterals,
                s.train.lo,
                s.train.hi,
            )?)
        } else {
            None
        });
    }
    let tests: Vec<Vec<TestSpec>> = s.delays.iter().map(|d| test_specs(s, *d)).collect();
    let outs = crate::runner::par_map(&jobs, s.jobs, progress(s, NAME), |&(g, k)| {
        let (si, di) = (g / nd, g % nd);
        let spec = &s.nets[si];
        let set = sets[di]
            .as_ref()
            .ok_or_else(|| DelayedError::Usage("training set missing".into()))?;
        let input = JobInput {
            tasks: &tasks,
            sets: [&set[0], &set[1]],
            config: spec.config(s.train.init_weight),
            seed: job_seed(s.seed, NAME, spec, s.delays[di], k),
            train: &s.train,
            tests: &tests[di],
            phase1_test: phase1_spec(s, s.delays[di]),
            path: &s.path,
        };
        dispatch(spec.net, &input)
    })?;
    Ok(jobs
        .iter()
        .zip(outs)
        .map(|(&(g, k), out)| JobRecord::new(g as u64 * u64::from(s.seeds) + u64::from(k), out))
        .collect())
}

/// The report of study 1 from the jobs `jobs` (in number order) under seed `seed` and
/// settings `rec`: every point counts the jobs given (all of them: the study's report).
///
/// # Errors
/// [`DelayedError::Usage`] for a job that does not fit the settings.
pub fn aggregate(
    seed: u64,
    rec: &SettingsRecord,
    jobs: &[JobRecord],
) -> Result<StudyReport, DelayedError> {
    let tasks = DelayedTask::pair(Study::One);
    let nd = rec.delays.len();
    let seeds = u64::from(rec.seeds.max(1));
    let mut accs: Vec<PointAcc> = vec![PointAcc::default(); rec.nets.len() * nd];
    for j in jobs {
        let k = (j.job % seeds) as u32;
        let acc = usize::try_from(j.job / seeds)
            .ok()
            .and_then(|g| accs.get_mut(g))
            .ok_or_else(|| {
                DelayedError::Usage(format!("job {} is not a job of these settings", j.job))
            })?;
        if j.tests.len() != rec.laterals.len() {
            return Err(DelayedError::Usage(format!(
                "job {}: {} tests, expected {} (one per lateral)",
                j.job,
                j.tests.len(),
                rec.laterals.len()
            )));
        }
        for (l, pair) in rec.laterals.iter().zip(&j.tests) {
            acc.tests.push((k, *l, pair.clone()));
        }
        acc.phase1.extend(j.phase1.iter().cloned());
        acc.train_wrong.push(j.train_wrong());
    }
    let mut points = Vec::new();
    for (si, spec) in rec.nets.iter().enumerate() {
        for (di, &d) in rec.delays.iter().enumerate() {
            points.push(accs[si * nd + di].point(spec, d, &tasks));
        }
    }
    let depth = depths(&points);
    Ok(StudyReport {
        experiment: NAME.to_string(),
        seed,
        settings: rec.clone(),
        points,
        depth,
    })
}

/// Re-runs one job with trajectories recorded (for the report's pictures): the net
/// `spec` at `delay`, seed index 0, from the centre, in both worlds. Deterministic:
/// the same net as the study's.
///
/// # Errors
/// As [`run`].
pub fn example(s: &Settings, spec: &NetSpec, delay: u32) -> Result<JobOutput, DelayedError> {
    let tasks = DelayedTask::pair(Study::One);
    let set = training_sets(&tasks, delay, &s.train_laterals, s.train.lo, s.train.hi)?;
    let tests = [TestSpec {
        trace: true,
        ..phase1_spec(s, delay)
    }];
    let input = JobInput {
        tasks: &tasks,
        sets: [&set[0], &set[1]],
        config: spec.config(s.train.init_weight),
        seed: job_seed(s.seed, NAME, spec, delay, 0),
        train: &s.train,
        tests: &tests,
        phase1_test: phase1_spec(s, delay),
        path: &BoardPath::Direct,
    };
    dispatch(spec.net, &input)
}
