//! What studies 1 and 2 share: the nets, the settings, one job (teach → train → test),
//! the aggregation into points and the JSON. The jobs run on the experiments' runner
//! ([`crate::runner`]).
//!
//! # Jobs and seeds
//! A job trains one net (one net kind, gain, training delay and seed index) and runs all
//! of its closed-loop tests. Its initial weights come from the seed
//! `runner::run_seed(--seed, "<experiment>/<net>/<gain>/<delay>", seed index)`,
//! so a job's result depends on nothing else (not on `--jobs`, not on the other points
//! selected). Jobs run with [`crate::runner::par_map`] on `--jobs` threads; results come
//! back in job order, so the report is identical whatever the interleaving.
//!
//! Jobs are numbered globally in a fixed order (study 1: net, delay, seed index; study
//! 2: net, seed index), so `--shard i/n` takes the jobs whose number `% n == i`
//! ([`crate::runner::shard_runs`]); [`super::shards`] joins the shards again.

use firmware::controllers::delayed::{Delayed, DelayedKind, NetConfig};
use firmware::controllers::{ConfigError, Controller};
use firmware::rng::Rng;
use protocol::{ControllerConfig, ControllerKind};
use serde::{Deserialize, Serialize};

use crate::link::TransportKind;
use crate::report::stats;
use crate::runner::{PoolError, Progress};

use super::closed_loop::{
    Board, DirectBoard, LinkBoard, TestError, TestOutcome, TestSpec, run_test,
};
use super::task::DelayedTask;
use super::teacher::TeacherError;
use super::train::{self, PhaseReport, Recipe, Sequences, TrainConfig, TrainError};

/// The four net kinds of ch. 9.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum NetName {
    /// Enhanced SRN (9.2.1).
    Esrn,
    /// Hybrid second-order input-state net (9.2.2, table 8).
    Hybrid,
    /// Simple dynamic memory (table 9).
    Sdm,
    /// NARX with 3 output delay lines (table 10).
    Narx,
    /// Enhanced SRN with 16 hidden units instead of 4 (an extension, not the thesis';
    /// docs/DELAYED.md, "Diagnosis" item 11).
    #[serde(rename = "esrn-16")]
    Esrn16,
}

impl NetName {
    /// The thesis' four nets, in report order (study 2's default).
    pub const THESIS: [NetName; 4] = [NetName::Esrn, NetName::Hybrid, NetName::Sdm, NetName::Narx];

    /// Every net, in report order: the thesis' four, then the extension.
    pub const ALL: [NetName; 5] = [
        NetName::Esrn,
        NetName::Hybrid,
        NetName::Sdm,
        NetName::Narx,
        NetName::Esrn16,
    ];

    /// `esrn`, `hybrid`, `sdm`, `narx`, `esrn-16`.
    pub fn name(&self) -> &'static str {
        match self {
            NetName::Esrn => "esrn",
            NetName::Hybrid => "hybrid",
            NetName::Sdm => "sdm",
            NetName::Narx => "narx",
            NetName::Esrn16 => "esrn-16",
        }
    }

    /// Whether it is one of the thesis' nets (not an extension).
    pub fn is_thesis(self) -> bool {
        NetName::THESIS.contains(&self)
    }

    /// The net called `s`.
    pub fn from_name(s: &str) -> Option<NetName> {
        NetName::ALL.into_iter().find(|n| n.name() == s)
    }

    /// Its firmware controller kind.
    pub fn kind(self) -> ControllerKind {
        match self {
            NetName::Esrn => ControllerKind::DelayedEsrn,
            NetName::Hybrid => ControllerKind::DelayedHybrid,
            NetName::Sdm => ControllerKind::DelayedSdm,
            NetName::Narx => ControllerKind::DelayedNarx,
            NetName::Esrn16 => ControllerKind::DelayedEsrn16,
        }
    }

    /// Whether the net has a context gain γ.
    pub fn has_gain(self) -> bool {
        matches!(self, NetName::Esrn | NetName::Esrn16)
    }

    /// Whether this build's firmware offers the net.
    pub fn available(self) -> bool {
        firmware::controllers::AnyController::is_available(self.kind())
    }
}

impl std::fmt::Display for NetName {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A net with its gain (`None` for nets without one).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct NetSpec {
    /// The net.
    pub net: NetName,
    /// γ for the enhanced SRN.
    pub gain: Option<f32>,
}

impl NetSpec {
    /// `esrn g=0.3`, `narx`.
    pub fn label(&self) -> String {
        match self.gain {
            Some(g) => format!("{} g={g}", self.net),
            None => self.net.name().to_string(),
        }
    }

    /// The controller configuration of this net: thesis defaults, learning off (frozen
    /// weights), γ = the gain (0.3, the protocol default, for nets without one).
    pub fn config(&self, init_weight: f32) -> ControllerConfig {
        ControllerConfig {
            learning: false,
            init_weight,
            gamma: self.gain.unwrap_or(ControllerConfig::default().gamma),
            ..ControllerConfig::default()
        }
    }
}

/// How the tests reach the controller.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum BoardPath {
    /// The controller value stepped in-process, no framing (fastest).
    Direct,
    /// The firmware's control loop over a transport, weights restored as a checkpoint.
    Link(TransportKind),
}

impl BoardPath {
    /// `direct`, `inproc`, `shm`.
    pub fn name(&self) -> &'static str {
        match self {
            BoardPath::Direct => "direct",
            BoardPath::Link(t) => t.name(),
        }
    }
}

/// Everything that can stop a study.
#[derive(Debug)]
pub enum DelayedError {
    /// Bad settings.
    Usage(String),
    /// The teacher could not demonstrate.
    Teacher(TeacherError),
    /// A dataset does not fit a net.
    Train(TrainError),
    /// A controller configuration was refused.
    Config(ConfigError),
    /// A test could not run.
    Test(TestError),
    /// A file could not be written.
    Io(String),
}

impl std::fmt::Display for DelayedError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            DelayedError::Usage(s) | DelayedError::Io(s) => f.write_str(s),
            DelayedError::Teacher(e) => e.fmt(f),
            DelayedError::Train(e) => e.fmt(f),
            DelayedError::Config(e) => write!(f, "controller configuration: {e}"),
            DelayedError::Test(e) => e.fmt(f),
        }
    }
}

impl std::error::Error for DelayedError {}

impl From<PoolError> for DelayedError {
    fn from(e: PoolError) -> Self {
        DelayedError::Io(e.to_string())
    }
}

impl From<TeacherError> for DelayedError {
    fn from(e: TeacherError) -> Self {
        DelayedError::Teacher(e)
    }
}
impl From<TrainError> for DelayedError {
    fn from(e: TrainError) -> Self {
        DelayedError::Train(e)
    }
}
impl From<ConfigError> for DelayedError {
    fn from(e: ConfigError) -> Self {
        DelayedError::Config(e)
    }
}
impl From<TestError> for DelayedError {
    fn from(e: TestError) -> Self {
        DelayedError::Test(e)
    }
}

/// One job's inputs.
#[derive(Clone, Copy, Debug)]
pub struct JobInput<'a, const I: usize> {
    /// The two worlds (A, B).
    pub tasks: &'a [DelayedTask; 2],
    /// Their training sets.
    pub sets: [&'a Sequences<I>; 2],
    /// The controller configuration.
    pub config: ControllerConfig,
    /// Seed of the initial weights.
    pub seed: u64,
    /// Training settings.
    pub train: &'a TrainConfig,
    /// Tests run in both worlds with the phase-2 net.
    pub tests: &'a [TestSpec],
    /// The phase-1 check: run in each world with that world's phase-1 net.
    pub phase1_test: TestSpec,
    /// How tests reach the controller.
    pub path: &'a BoardPath,
}

/// One job's results.
#[derive(Clone, Debug)]
pub struct JobOutput {
    /// `tests[i][w]`: test spec `i` in world `w` (phase-2 net).
    pub tests: Vec<[TestOutcome; 2]>,
    /// The phase-1 check in worlds A and B.
    pub phase1: [TestOutcome; 2],
    /// Phase-1 training per world.
    pub phase1_report: [PhaseReport; 2],
    /// Phase-2 training.
    pub phase2_report: PhaseReport,
}

/// The board of one job's tests: the controller itself ([`BoardPath::Direct`]), or one
/// link — over shared memory one firmware process per job, not per test — loaded anew
/// for every test ([`LinkBoard::load`]).
enum JobBoard<K: DelayedKind> {
    /// The current test's controller.
    Direct(Option<DirectBoard<Delayed<K>>>),
    /// The transport, and the link once the first test opened it.
    Link(TransportKind, Option<LinkBoard>),
}

impl<K: DelayedKind + 'static> JobBoard<K> {
    fn new(path: BoardPath) -> Self {
        match path {
            BoardPath::Direct => JobBoard::Direct(None),
            BoardPath::Link(t) => JobBoard::Link(t, None),
        }
    }

    /// The board, running `ctl` (configured with `config`) from tick 0.
    fn load(
        &mut self,
        ctl: Delayed<K>,
        config: ControllerConfig,
        run_id: u64,
    ) -> Result<&mut dyn Board, TestError> {
        match self {
            JobBoard::Direct(slot) => Ok(slot.insert(DirectBoard(ctl))),
            JobBoard::Link(t, slot) => {
                let link = match slot.take() {
                    Some(mut l) => {
                        l.load(K::KIND, config, &ctl, run_id)?;
                        l
                    }
                    None => LinkBoard::open(t.clone(), K::KIND, config, &ctl, run_id)?,
                };
                Ok(slot.insert(link))
            }
        }
    }
}

/// Trains one net and runs its tests (see the module docs). `build` puts a trained net
/// into a controller ([`Delayed::with_study1`] / [`Delayed::with_study2`]).
///
/// # Errors
/// A refused configuration, an unusable set or a test that could not run.
pub fn run_job<K: DelayedKind + 'static, const I: usize, N: train::Trainable<I>>(
    input: &JobInput<'_, I>,
    build: fn(&ControllerConfig, N) -> Result<Delayed<K>, ConfigError>,
) -> Result<JobOutput, DelayedError> {
    let nc = NetConfig::from_config(&input.config)?;
    let init = N::create(&mut Rng::new(input.seed), &nc);
    let probe = build(&input.config, init.clone())?;
    for task in input.tasks {
        crate::link::layout::check_shape(&task.world, K::KIND, probe.sensor_shape())
            .map_err(DelayedError::Usage)?;
    }
    let t = train::train(&init, input.sets[0], input.sets[1], input.train)?;
    let cfg = input.config;
    let mut board = JobBoard::<K>::new(input.path.clone());
    let mut tests = Vec::with_capacity(input.tests.len());
    for (i, spec) in input.tests.iter().enumerate() {
        let mut pair = Vec::with_capacity(2);
        for (w, task) in input.tasks.iter().enumerate() {
            let ctl = build(&cfg, t.phase2.clone())?;
            let run_id = input.seed ^ ((i as u64) << 8) ^ w as u64;
            pair.push(run_test(task, board.load(ctl, cfg, run_id)?, spec)?);
        }
        let b = pair.pop();
        let a = pair.pop();
        if let (Some(a), Some(b)) = (a, b) {
            tests.push([a, b]);
        }
    }
    let mut p1 = Vec::with_capacity(2);
    for (w, task) in input.tasks.iter().enumerate() {
        let ctl = build(&cfg, t.phase1[w].clone())?;
        let b = board.load(ctl, cfg, input.seed ^ 0xA0 ^ w as u64)?;
        p1.push(run_test(task, b, &input.phase1_test)?);
    }
    let b = p1
        .pop()
        .ok_or_else(|| DelayedError::Usage("phase-1 test missing".into()))?;
    let a = p1
        .pop()
        .ok_or_else(|| DelayedError::Usage("phase-1 test missing".into()))?;
    Ok(JobOutput {
        tests,
        phase1: [a, b],
        phase1_report: t.phase1_report,
        phase2_report: t.phase2_report,
    })
}

/// The progress bar of a study's jobs ([`crate::runner::par_map`]).
pub fn progress(s: &Settings, study: &'static str) -> Progress<'static> {
    Progress {
        enabled: s.progress,
        prefix: study,
        unit: "nets trained and tested",
    }
}

/// One-sided binomial p-value `P(X ≥ correct)` for `X ~ Binomial(tests, ½)`: the chance
/// of doing at least this well by turning at random.
pub fn binomial_p(correct: u32, tests: u32) -> f64 {
    if correct == 0 || tests == 0 {
        return 1.0;
    }
    if correct > tests {
        return 0.0;
    }
    stats::binomial_at_least(correct, tests, 0.5).unwrap_or(1.0)
}

/// Significance level of "above chance".
pub const ALPHA: f64 = 0.05;

/// One lateral start's share of a point.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LateralScore {
    /// Start offset (right of the aisle centre).
    pub lateral: f64,
    /// Tests from it.
    pub tests: u32,
    /// Correct ones.
    pub correct: u32,
}

/// How often a success from the demonstrated start (the aisle centre) was repeated
/// from one lateral start: the thesis' check ("successful test runs were repeated
/// using different lateral starting points … with the exception of starting points
/// very close to the wall containing the stimulus object, the successful behaviour
/// was repeated").
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RepeatScore {
    /// Start offset (right of the aisle centre).
    pub lateral: f64,
    /// Whether the start lies towards the wall with the stimulus
    /// ([`DelayedTask::towards_stimulus`]).
    pub towards_stimulus: bool,
    /// Tests from this start (in either world) by a net whose tests from the centre
    /// were correct in both worlds.
    pub tests: u32,
    /// Those that were correct too.
    pub correct: u32,
}

impl RepeatScore {
    /// Adds `tests` / `correct` to the row of (`lateral`, `towards_stimulus`) in `rows`,
    /// starting it if missing.
    pub fn add_to(
        rows: &mut Vec<RepeatScore>,
        lateral: f64,
        towards_stimulus: bool,
        tests: u32,
        correct: u32,
    ) {
        match rows
            .iter_mut()
            .find(|r| r.lateral == lateral && r.towards_stimulus == towards_stimulus)
        {
            Some(r) => {
                r.tests += tests;
                r.correct += correct;
            }
            None => rows.push(RepeatScore {
                lateral,
                towards_stimulus,
                tests,
                correct,
            }),
        }
    }

    /// "Repeated": more often correct than turning at random would be (p < [`ALPHA`]).
    pub fn repeated(&self) -> bool {
        binomial_p(self.correct, self.tests) < ALPHA
    }
}

/// One point of a chart: a net (and gain) at one delay.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Point {
    /// `esrn`, `hybrid`, `sdm`, `narx`.
    pub net: String,
    /// γ (enhanced SRN), `null` otherwise.
    pub gain: Option<f32>,
    /// Study 1: the training (and test) delay; study 2: the go-signal step of the test.
    pub delay: u32,
    /// Closed-loop tests.
    pub tests: u32,
    /// Tests whose U-turn went the right way.
    pub correct: u32,
    /// `2 · correct / tests − 1` (chance = 0).
    pub score: f64,
    /// Tests with no U-turn within the tick limit (counted as not correct).
    pub no_turn: u32,
    /// Tests whose first turn command came before the stimulus was lost.
    pub early: u32,
    /// One-sided binomial p-value against turning at random.
    pub p_value: f64,
    /// `p_value < 0.05`.
    pub above_chance: bool,
    /// (seed, lateral) pairs tested in both worlds.
    pub pairs: u32,
    /// Pairs that turned the same way in both worlds.
    pub same_both: u32,
    /// Per lateral start.
    pub by_lateral: Vec<LateralScore>,
    /// Per lateral start and side, the successes from the centre repeated from it
    /// ([`RepeatScore`]; empty when the centre was not tested). Absent in reports
    /// written before it existed.
    #[serde(default)]
    pub repeats: Vec<RepeatScore>,
    /// Nets (seeds) whose tests from the centre turned the right way in both worlds:
    /// the successes [`Point::repeats`] repeats. Absent in older reports.
    #[serde(default)]
    pub centre_successes: u32,
    /// Mean over seeds of the phase-2 net's teacher-forced wrong frames / frames.
    pub train_wrong: f64,
    /// Phase-1 checks (each world's own net from the centre).
    pub phase1_tests: u32,
    /// Phase-1 checks that turned the right way.
    pub phase1_correct: u32,
    /// Mean first-turn tick minus stimulus-lost tick over tests that turned (the
    /// realised delay), `null` if none turned.
    pub mean_turn_delay: Option<f64>,
    /// Forced choice at the decision tick (the tick the teacher turned / the
    /// go-signal flashed): tests whose larger turn output was the right direction.
    pub choice_correct: u32,
    /// `2 · choice_correct / tests − 1`.
    pub choice_score: f64,
}

/// The outcomes that make up one point.
#[derive(Clone, Debug, Default)]
pub struct PointAcc {
    /// `(seed index, lateral, [world A, world B])`.
    pub tests: Vec<(u32, f64, [TestOutcome; 2])>,
    /// Phase-1 checks.
    pub phase1: Vec<TestOutcome>,
    /// Phase-2 wrong-frame fraction per seed.
    pub train_wrong: Vec<f64>,
}

impl PointAcc {
    /// The point; `tasks` are the two worlds in the order of each test pair.
    pub fn point(&self, spec: &NetSpec, delay: u32, tasks: &[DelayedTask; 2]) -> Point {
        let mut tests = 0u32;
        let mut correct = 0u32;
        let mut no_turn = 0u32;
        let mut early = 0u32;
        let mut same = 0u32;
        let mut lat: Vec<LateralScore> = Vec::new();
        let mut delays = Vec::new();
        let mut choice = 0u32;
        for (_, l, pair) in &self.tests {
            for o in pair {
                tests += 1;
                let ok = o.correct();
                correct += u32::from(ok);
                no_turn += u32::from(o.verdict.is_none());
                choice += u32::from(o.choice_correct());
                early += u32::from(o.early());
                if let (Some(f), Some(lost)) = (o.first_turn, o.lost_at) {
                    delays.push(f as f64 - lost as f64);
                }
                match lat.iter_mut().find(|s| s.lateral == *l) {
                    Some(s) => {
                        s.tests += 1;
                        s.correct += u32::from(ok);
                    }
                    None => lat.push(LateralScore {
                        lateral: *l,
                        tests: 1,
                        correct: u32::from(ok),
                    }),
                }
            }
            if pair[0].verdict.is_some() && pair[0].verdict == pair[1].verdict {
                same += 1;
            }
        }
        lat.sort_by(|a, b| a.lateral.total_cmp(&b.lateral));
        let successes = self.centre_successes();
        let repeats = self.repeats(tasks, &successes);
        let centre_successes = successes.len() as u32;
        let p = binomial_p(correct, tests);
        Point {
            net: spec.net.name().to_string(),
            gain: spec.gain,
            delay,
            tests,
            correct,
            score: score(correct, tests),
            no_turn,
            early,
            p_value: p,
            above_chance: p < ALPHA,
            pairs: self.tests.len() as u32,
            same_both: same,
            by_lateral: lat,
            repeats,
            centre_successes,
            train_wrong: stats::mean(&self.train_wrong).unwrap_or(0.0),
            phase1_tests: self.phase1.len() as u32,
            phase1_correct: self.phase1.iter().filter(|o| o.correct()).count() as u32,
            mean_turn_delay: stats::mean(&delays),
            choice_correct: choice,
            choice_score: score(choice, tests),
        }
    }

    /// The seeds whose tests from the centre turned the right way in both worlds (a
    /// net that turns the same way in both has no memory to repeat).
    fn centre_successes(&self) -> Vec<u32> {
        self.tests
            .iter()
            .filter(|(_, l, pair)| *l == 0.0 && pair.iter().all(TestOutcome::correct))
            .map(|(seed, _, _)| *seed)
            .collect()
    }

    /// [`Point::repeats`]: for every seed of `successes`, its tests from the other
    /// starts, by start and world.
    fn repeats(&self, tasks: &[DelayedTask; 2], successes: &[u32]) -> Vec<RepeatScore> {
        let mut out: Vec<RepeatScore> = Vec::new();
        for (seed, l, pair) in &self.tests {
            if *l == 0.0 || !successes.contains(seed) {
                continue;
            }
            for (task, o) in tasks.iter().zip(pair) {
                let towards = task.towards_stimulus(*l);
                RepeatScore::add_to(&mut out, *l, towards, 1, u32::from(o.correct()));
            }
        }
        out.sort_by(|a, b| {
            a.lateral
                .total_cmp(&b.lateral)
                .then(a.towards_stimulus.cmp(&b.towards_stimulus))
        });
        out
    }
}

/// `2 · correct / tests − 1` (0 for no tests).
pub fn score(correct: u32, tests: u32) -> f64 {
    if tests == 0 {
        0.0
    } else {
        2.0 * f64::from(correct) / f64::from(tests) - 1.0
    }
}

/// The depth of memory of one net (study 1).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Depth {
    /// The net.
    pub net: String,
    /// Its gain.
    pub gain: Option<f32>,
    /// The largest delay `d` such that every tested delay up to `d` scores above
    /// chance (`p < 0.05`); 0 if the shortest delay does not.
    pub depth: u32,
    /// The first tested delay that does not score above chance (where the score
    /// falls to chance), `null` if every one does.
    pub falls_to_chance_at: Option<u32>,
    /// The best score over the delays, and at which delay (the first best).
    pub best_score: f64,
    /// Delay of the best score.
    pub best_delay: u32,
}

/// Depths of memory from a study's points (one per net and gain).
pub fn depths(points: &[Point]) -> Vec<Depth> {
    let mut out: Vec<Depth> = Vec::new();
    let mut keys: Vec<(String, Option<f32>)> = Vec::new();
    for p in points {
        if !keys.iter().any(|k| k.0 == p.net && k.1 == p.gain) {
            keys.push((p.net.clone(), p.gain));
        }
    }
    for (net, gain) in keys {
        let mut ps: Vec<&Point> = points
            .iter()
            .filter(|p| p.net == net && p.gain == gain)
            .collect();
        ps.sort_by_key(|p| p.delay);
        let mut depth = 0;
        let mut falls = None;
        for p in &ps {
            if p.above_chance {
                depth = p.delay;
            } else {
                falls = Some(p.delay);
                break;
            }
        }
        let (mut best, mut best_d) = (f64::NEG_INFINITY, 0);
        for p in &ps {
            if p.score > best {
                best = p.score;
                best_d = p.delay;
            }
        }
        out.push(Depth {
            net,
            gain,
            depth,
            falls_to_chance_at: falls,
            best_score: if best.is_finite() { best } else { 0.0 },
            best_delay: best_d,
        });
    }
    out
}

/// The settings as recorded in the JSON report.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SettingsRecord {
    /// Training seeds per point.
    pub seeds: u32,
    /// Nets and gains.
    pub nets: Vec<NetSpec>,
    /// Delays (study 1) or go-signal steps (study 2).
    pub delays: Vec<u32>,
    /// Test start offsets.
    pub laterals: Vec<f64>,
    /// Demonstration start offsets.
    pub train_laterals: Vec<f64>,
    /// Study 2: the go-signal step of the training set.
    pub train_delay: Option<u32>,
    /// The recipe `train` started from (options may have changed it since).
    #[serde(default = "default_recipe")]
    pub recipe: Recipe,
    /// Training.
    pub train: TrainConfig,
    /// Test tick limit.
    pub tick_limit: u64,
    /// Net 45° steps for a verdict.
    pub judge_steps: u32,
    /// `direct`, or the transport's name (`inproc`, `shm`, `pipe`, `pty`, `serial`).
    pub path: String,
}

/// A study's report (the JSON).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StudyReport {
    /// `delayed-1` or `delayed-2`.
    pub experiment: String,
    /// Master seed.
    pub seed: u64,
    /// What was run.
    pub settings: SettingsRecord,
    /// Every point.
    pub points: Vec<Point>,
    /// Depth of memory per net and gain (study 1; empty for study 2).
    pub depth: Vec<Depth>,
}

/// `v` as pretty JSON with a trailing newline (deterministic).
pub(crate) fn json_text<T: Serialize>(v: &T) -> String {
    // Serialising plain data cannot fail.
    let mut s = serde_json::to_string_pretty(v).unwrap_or_default();
    s.push('\n');
    s
}

/// Writes `text` to `dest` (`-` = stdout).
///
/// # Errors
/// A message naming the file.
pub(crate) fn write_text(text: &str, dest: &str) -> Result<(), DelayedError> {
    crate::outputs::write_text(text, dest, "delayed").map_err(DelayedError::Io)
}

impl StudyReport {
    /// The JSON text (pretty, trailing newline; deterministic).
    pub fn to_json(&self) -> String {
        json_text(self)
    }

    /// Writes the JSON to `dest` (`-` = stdout).
    ///
    /// # Errors
    /// A message naming the file.
    pub fn write_json(&self, dest: &str) -> Result<(), DelayedError> {
        write_text(&self.to_json(), dest)
    }

    /// The points of one net and gain, by delay.
    pub fn series(&self, net: &str, gain: Option<f32>) -> Vec<&Point> {
        let mut v: Vec<&Point> = self
            .points
            .iter()
            .filter(|p| p.net == net && p.gain == gain)
            .collect();
        v.sort_by_key(|p| p.delay);
        v
    }
}

/// A job's seed (module docs).
pub fn job_seed(master: u64, experiment: &str, spec: &NetSpec, delay: u32, index: u32) -> u64 {
    let g = spec
        .gain
        .map_or_else(|| "-".to_string(), |g| format!("{g}"));
    crate::runner::run_seed(
        master,
        &format!("{experiment}/{}/{g}/{delay}", spec.net),
        index,
    )
}

/// Checks that a controller of `kind` exists in this firmware.
///
/// # Errors
/// [`DelayedError::Usage`] naming the net.
pub fn require_available(net: NetName) -> Result<(), DelayedError> {
    if net.available() {
        Ok(())
    } else {
        Err(DelayedError::Usage(format!(
            "the {net} controller is not in this firmware build"
        )))
    }
}

/// How to run a study (both studies; each has its own defaults).
#[derive(Clone, Debug, PartialEq)]
pub struct Settings {
    /// Master seed.
    pub seed: u64,
    /// Worker threads.
    pub jobs: usize,
    /// Show a progress bar (only on a terminal).
    pub progress: bool,
    /// Training seeds per point (study 1) or per net (study 2).
    pub seeds: u32,
    /// Nets and gains.
    pub nets: Vec<NetSpec>,
    /// Study 1: training delays; study 2: go-signal steps of the tests.
    pub delays: Vec<u32>,
    /// Test start offsets (right of the aisle centre).
    pub laterals: Vec<f64>,
    /// Demonstration start offsets.
    pub train_laterals: Vec<f64>,
    /// Study 2: the go-signal step of the training set (thesis: 5).
    pub train_delay: u32,
    /// The training recipe `train` started from.
    pub recipe: Recipe,
    /// Training.
    pub train: TrainConfig,
    /// Test tick limit.
    pub tick_limit: u64,
    /// Net 45° steps for a verdict (4 = a U-turn).
    pub judge_steps: u32,
    /// How tests reach the controller.
    pub path: BoardPath,
}

fn default_recipe() -> Recipe {
    Recipe::Thesis
}

/// The thesis' gains.
pub const GAINS: [f32; 5] = [0.1, 0.3, 0.5, 0.7, 0.9];

impl Settings {
    /// Study 1 defaults: enhanced SRN at the five gains, delays 1..20, 3 seeds,
    /// laterals −8, −4, 0, 4, 8 (30 tests per point), demonstrations from the centre.
    pub fn study1() -> Settings {
        Settings {
            seed: 1,
            jobs: crate::runner::default_jobs(),
            progress: true,
            seeds: 3,
            nets: GAINS
                .iter()
                .map(|g| NetSpec {
                    net: NetName::Esrn,
                    gain: Some(*g),
                })
                .collect(),
            delays: (1..=20).collect(),
            laterals: vec![-8.0, -4.0, 0.0, 4.0, 8.0],
            train_laterals: vec![0.0],
            train_delay: 5,
            recipe: Recipe::Thesis,
            train: TrainConfig::default(),
            tick_limit: 300,
            judge_steps: 4,
            path: BoardPath::Link(TransportKind::InProc),
        }
    }

    /// Study 2 defaults: enhanced SRN at the five gains (γ = 0.3 is the thesis'
    /// comparison), hybrid, simple dynamic memory, NARX; trained with the go-signal 5
    /// steps after the stimulus, tested at 1..20; 2 seeds × 5 laterals × 2 worlds = 20
    /// tests per net and step.
    pub fn study2() -> Settings {
        let mut nets: Vec<NetSpec> = GAINS
            .iter()
            .map(|g| NetSpec {
                net: NetName::Esrn,
                gain: Some(*g),
            })
            .collect();
        for n in [NetName::Hybrid, NetName::Sdm, NetName::Narx] {
            nets.push(NetSpec { net: n, gain: None });
        }
        Settings {
            seeds: 2,
            nets,
            ..Settings::study1()
        }
    }

    /// The record for the report.
    pub fn record(&self, study2: bool) -> SettingsRecord {
        SettingsRecord {
            seeds: self.seeds,
            nets: self.nets.clone(),
            delays: self.delays.clone(),
            laterals: self.laterals.clone(),
            train_laterals: self.train_laterals.clone(),
            train_delay: study2.then_some(self.train_delay),
            recipe: self.recipe,
            train: self.train,
            tick_limit: self.tick_limit,
            judge_steps: self.judge_steps,
            path: self.path.name().to_string(),
        }
    }

    /// The settings a report's record stands for (to write a merged report's files):
    /// one worker, no progress bar; `path` from its name (an unknown name reads as
    /// `inproc`; the report's example runs are in-process anyway).
    pub fn from_record(seed: u64, r: &SettingsRecord) -> Settings {
        Settings {
            seed,
            jobs: 1,
            progress: false,
            seeds: r.seeds,
            nets: r.nets.clone(),
            delays: r.delays.clone(),
            laterals: r.laterals.clone(),
            train_laterals: r.train_laterals.clone(),
            train_delay: r.train_delay.unwrap_or(Settings::study1().train_delay),
            recipe: r.recipe,
            train: r.train,
            tick_limit: r.tick_limit,
            judge_steps: r.judge_steps,
            path: if r.path == "direct" {
                BoardPath::Direct
            } else {
                BoardPath::Link(r.path.parse().unwrap_or(TransportKind::InProc))
            },
        }
    }

    /// Checks the settings.
    ///
    /// # Errors
    /// [`DelayedError::Usage`] naming the first unusable one.
    pub fn check(&self) -> Result<(), DelayedError> {
        let u = |s: &str| Err(DelayedError::Usage(s.to_string()));
        if self.seeds == 0 {
            return u("--seeds must be at least 1");
        }
        if self.nets.is_empty() {
            return u("no nets selected");
        }
        if self.delays.is_empty() {
            return u("--delays: none given");
        }
        if self.laterals.is_empty() || self.train_laterals.is_empty() {
            return u("--laterals / --train-laterals: none given");
        }
        if self
            .laterals
            .iter()
            .chain(&self.train_laterals)
            .any(|l| !l.is_finite())
        {
            return u("--laterals: not a number");
        }
        for n in &self.nets {
            require_available(n.net)?;
            if let Some(g) = n.gain
                && !(0.0..=1.0).contains(&g)
            {
                return Err(DelayedError::Usage(format!(
                    "--gains: {g} is not in [0, 1]"
                )));
            }
        }
        if self.tick_limit == 0 {
            return u("--tick-limit must be at least 1");
        }
        Ok(())
    }
}
