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
    StudyReport, depths, job_seed, progress, run_job,
};
use super::task::{DelayedTask, Study};
use super::teacher::{Cue, TeacherConfig, teach};
use super::train::{Sequences, samples};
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
    s.check()?;
    let tasks = DelayedTask::pair(Study::One);
    let mut sets = Vec::with_capacity(s.delays.len());
    for &d in &s.delays {
        sets.push(training_sets(
            &tasks,
            d,
            &s.train_laterals,
            s.train.lo,
            s.train.hi,
        )?);
    }
    let tests: Vec<Vec<TestSpec>> = s.delays.iter().map(|d| test_specs(s, *d)).collect();
    // (net spec, delay index, seed index)
    let mut jobs = Vec::new();
    for si in 0..s.nets.len() {
        for di in 0..s.delays.len() {
            for k in 0..s.seeds {
                jobs.push((si, di, k));
            }
        }
    }
    let outs = crate::runner::par_map(&jobs, s.jobs, progress(s, NAME), |&(si, di, k)| {
        let spec = &s.nets[si];
        let input = JobInput {
            tasks: &tasks,
            sets: [&sets[di][0], &sets[di][1]],
            config: spec.config(s.train.init_weight),
            seed: job_seed(s.seed, NAME, spec, s.delays[di], k),
            train: &s.train,
            tests: &tests[di],
            phase1_test: phase1_spec(s, s.delays[di]),
            path: &s.path,
        };
        dispatch(spec.net, &input)
    })?;
    let mut accs: Vec<PointAcc> = vec![PointAcc::default(); s.nets.len() * s.delays.len()];
    for (&(si, di, k), out) in jobs.iter().zip(outs) {
        let acc = &mut accs[si * s.delays.len() + di];
        for (spec, pair) in tests[di].iter().zip(out.tests) {
            acc.tests.push((k, spec.lateral, pair));
        }
        acc.phase1.extend(out.phase1);
        let e = out.phase2_report.end;
        acc.train_wrong
            .push(e.wrong_frames as f64 / e.frames.max(1) as f64);
    }
    let mut points = Vec::new();
    for (si, spec) in s.nets.iter().enumerate() {
        for (di, &d) in s.delays.iter().enumerate() {
            points.push(accs[si * s.delays.len() + di].point(spec, d, &tasks));
        }
    }
    let depth = depths(&points);
    Ok(StudyReport {
        experiment: NAME.to_string(),
        seed: s.seed,
        settings: s.record(false),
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
