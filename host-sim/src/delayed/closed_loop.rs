//! Closed-loop tests of a trained controller in a delayed world.
//!
//! A test starts the robot at a lateral offset, runs sense → controller → step until the
//! [`TurnJudge`] reaches a verdict or the tick limit, and records what happened. The
//! [`Observer`] watches the stimulus as in the teacher; in study 2 it schedules the
//! go-signal `go_delay` ticks after the stimulus is lost (the experimenter's flash).
//!
//! The controller is reached through a [`Board`]:
//! - [`LinkBoard`] (the default of the studies): the firmware's control loop behind a
//!   [`Transport`] (in-process through the real bytes, or shared memory), set up with a
//!   `Hello` and the trained controller's checkpoint words written as `StateChunk`s —
//!   "the trained weights are loaded into the controller over the link";
//! - [`DirectBoard`]: the controller value itself, stepped in-process (no framing).

use firmware::controllers::{Controller, Inputs};
use protocol::{ControllerConfig, ControllerKind, Hello, Message, StateChunk};

use crate::link::{self, DriverError, Transport, TransportKind};
use crate::world::{Readings, Trace};

use super::task::{DelayedTask, Observer, TurnDir, TurnJudge};
use super::teacher::start_sim;

/// Why a test could not run (not: did not turn correctly).
#[derive(Debug)]
pub enum TestError {
    /// The start pose is not clear.
    Start(crate::world::PoseError),
    /// The controller refused a frame, or the link failed.
    Board(String),
}

impl std::fmt::Display for TestError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            TestError::Start(e) => write!(f, "test start pose: {e}"),
            TestError::Board(s) => write!(f, "controller: {s}"),
        }
    }
}

impl std::error::Error for TestError {}

/// What a board answered for one tick.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Reply {
    /// Motor bits.
    pub motor: u8,
    /// The motor outputs the bits were read from (`[left unit, right unit]`: bit 0 =
    /// turn left, bit 1 = turn right), if the controller reports them.
    pub outputs: Option<[f32; 2]>,
}

/// Something that turns one tick's readings into motor bits.
pub trait Board {
    /// The reply for the readings of tick `tick`.
    ///
    /// # Errors
    /// [`TestError::Board`] if the controller or the link refuses.
    fn step(&mut self, tick: u32, readings: &Readings) -> Result<Reply, TestError>;
}

fn outputs_of(search: &[f32]) -> Option<[f32; 2]> {
    match search {
        [a, b, ..] => Some([*a, *b]),
        _ => None,
    }
}

/// A controller stepped in-process, without framing.
#[derive(Debug, Clone)]
pub struct DirectBoard<C>(pub C);

impl<C: Controller> Board for DirectBoard<C> {
    fn step(&mut self, _tick: u32, r: &Readings) -> Result<Reply, TestError> {
        let (inputs, _) = Inputs::new(self.0.sensor_shape(), &r.bump, &r.range, &r.light, &r.extra)
            .map_err(|e| TestError::Board(e.to_string()))?;
        let s = self.0.step(&inputs);
        Ok(Reply {
            motor: s.motor,
            outputs: outputs_of(&s.telemetry.search),
        })
    }
}

/// The firmware's control loop behind a transport.
pub struct LinkBoard {
    transport: Box<dyn Transport>,
}

impl std::fmt::Debug for LinkBoard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LinkBoard")
            .field("transport", &self.transport.name())
            .finish()
    }
}

/// The checkpoint of a controller as the chunks a restore writes.
pub fn chunks_of<C: Controller>(c: &C) -> Vec<StateChunk> {
    let n = c.state_words() as usize;
    let mut words = vec![0u32; n];
    let got = c.read_words(0, &mut words);
    words.truncate(got);
    let crc = protocol::crc32_words(&words);
    let total = protocol::state_chunks(words.len() as u32).unwrap_or(0);
    (0..total)
        .filter_map(|i| StateChunk::from_state(&words, i, crc).ok())
        .collect()
}

impl LinkBoard {
    /// Opens `transport`, says `Hello` for `kind` with `config`, and restores the
    /// state of `trained` (a controller of that kind and configuration, e.g. built
    /// in-process around a trained net) into the board.
    ///
    /// # Errors
    /// [`TestError::Board`] naming the refusal or link failure.
    pub fn open<C: Controller>(
        transport: TransportKind,
        kind: ControllerKind,
        config: ControllerConfig,
        trained: &C,
        run_id: u64,
    ) -> Result<LinkBoard, TestError> {
        let t = transport
            .open()
            .map_err(|e| TestError::Board(e.to_string()))?;
        let mut board = LinkBoard { transport: t };
        board.load(kind, config, trained, run_id)?;
        Ok(board)
    }

    /// Starts the next test on the same link — the same firmware process, as one board
    /// would: a new `Hello` (the firmware builds a fresh controller and starts again at
    /// tick 0) and `trained`'s state restored. What it runs from then on is what a
    /// freshly opened board would run.
    ///
    /// # Errors
    /// [`TestError::Board`] naming the refusal or link failure.
    pub fn load<C: Controller>(
        &mut self,
        kind: ControllerKind,
        config: ControllerConfig,
        trained: &C,
        run_id: u64,
    ) -> Result<(), TestError> {
        let hello = Hello::new(run_id, kind, config, run_id);
        let err = |e: DriverError| TestError::Board(e.to_string());
        link::handshake(&mut self.transport, &hello).map_err(err)?;
        link::write_state(&mut self.transport, &chunks_of(trained)).map_err(err)?;
        Ok(())
    }
}

impl Board for LinkBoard {
    fn step(&mut self, tick: u32, r: &Readings) -> Result<Reply, TestError> {
        let frame = r.clone().into_frame(tick);
        match self.transport.exchange(&Message::Sensor(frame)) {
            Ok(Message::Motor(m)) if m.tick == tick => Ok(Reply {
                motor: m.motor,
                outputs: outputs_of(&m.telemetry.search),
            }),
            Ok(Message::Fault(f)) => Err(TestError::Board(link::describe_fault(&f))),
            Ok(other) => Err(TestError::Board(format!(
                "unexpected {} in reply to tick {tick}",
                other.name()
            ))),
            Err(e) => Err(TestError::Board(e.to_string())),
        }
    }
}

/// How to run one test.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TestSpec {
    /// Start offset to the right of the world's start (negative = left).
    pub lateral: f64,
    /// Study 2: flash the go-signal this many ticks after the stimulus is lost
    /// (`None`: no flash).
    pub go_delay: Option<u32>,
    /// Stop after this many ticks without a verdict.
    pub tick_limit: u64,
    /// Net 45° steps for a verdict ([`TurnJudge`]).
    pub judge_steps: u32,
    /// Read the net's forced choice this many ticks after the stimulus is lost (the
    /// tick the teacher turned on / the go-signal flashes); `None`: not read.
    pub decision: Option<u32>,
    /// Keep the trajectory.
    pub trace: bool,
}

impl Default for TestSpec {
    /// Centre start, no go-signal, 300 ticks, U-turn verdict, no forced choice, no
    /// trace.
    fn default() -> Self {
        TestSpec {
            lateral: 0.0,
            go_delay: None,
            tick_limit: 300,
            judge_steps: 4,
            decision: None,
            trace: false,
        }
    }
}

/// What one test did. A shard's JSON carries it (without the trajectory) so that
/// `merge-results` can re-aggregate ([`super::shards`]).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TestOutcome {
    /// The world.
    pub world: String,
    /// The start offset.
    pub lateral: f64,
    /// The turn the task asks for.
    pub expected: TurnDir,
    /// The turn made (`None`: no U-turn within the limit).
    pub verdict: Option<TurnDir>,
    /// When the verdict was reached.
    pub verdict_tick: Option<u64>,
    /// The first turn command's tick.
    pub first_turn: Option<u64>,
    /// The forced choice at the decision tick: the turn whose output unit was the
    /// larger (`None`: not read, not reached, equal, or no outputs reported).
    pub choice: Option<TurnDir>,
    /// When the stimulus was first seen.
    pub seen_at: Option<u64>,
    /// When it was lost.
    pub lost_at: Option<u64>,
    /// When the go-signal flashed.
    pub go_at: Option<u64>,
    /// Ticks run.
    pub ticks: u64,
    /// Blocked moves.
    pub bumps: u32,
    /// The trajectory, if asked for (not serialised).
    #[serde(skip)]
    pub trace: Option<Trace>,
}

impl TestOutcome {
    /// The U-turn was made in the task's direction.
    pub fn correct(&self) -> bool {
        self.verdict == Some(self.expected)
    }

    /// The forced choice was the task's direction.
    pub fn choice_correct(&self) -> bool {
        self.choice == Some(self.expected)
    }

    /// The first turn command came before the stimulus was lost (or it never was).
    pub fn early(&self) -> bool {
        match (self.first_turn, self.lost_at) {
            (Some(t), Some(l)) => t < l,
            (Some(_), None) => true,
            _ => false,
        }
    }
}

/// Runs one closed-loop test of `board` in `task`.
///
/// # Errors
/// [`TestError`] if the start is blocked or the board fails.
pub fn run_test(
    task: &DelayedTask,
    board: &mut dyn Board,
    spec: &TestSpec,
) -> Result<TestOutcome, TestError> {
    let mut sim = start_sim(task, spec.lateral).map_err(TestError::Start)?;
    let mut obs = Observer::new();
    let mut judge = TurnJudge::new(spec.judge_steps);
    let mut trace = spec.trace.then(Trace::new);
    let mut go_at = None;
    let mut decide_at: Option<u64> = None;
    let mut choice = None;
    let mut bumps = 0u32;
    if let Some(t) = trace.as_mut() {
        t.record(&sim);
    }
    while sim.tick() < spec.tick_limit {
        let t = sim.tick();
        let s = obs.observe(task, &sim);
        if s.lost_now {
            if let Some(g) = spec.go_delay
                && task.world.go_signal.is_some()
            {
                let at = t + u64::from(g);
                // Cannot fail: the world has the channel.
                let _ = sim.set_go_signal_at(at);
                go_at = Some(at);
            }
            decide_at = spec.decision.map(|d| t + u64::from(d));
        }
        let r = sim.sense();
        let tick = u32::try_from(t).unwrap_or(u32::MAX);
        let reply = board.step(tick, &r)?;
        let motor = reply.motor;
        if decide_at == Some(t)
            && let Some([l, rt]) = reply.outputs
        {
            choice = if rt > l {
                Some(TurnDir::Right)
            } else if l > rt {
                Some(TurnDir::Left)
            } else {
                None
            };
        }
        let out = sim.step(motor);
        if out.bumped {
            bumps += 1;
        }
        if let Some(tr) = trace.as_mut() {
            tr.record(&sim);
        }
        if judge.record(t, motor).is_some() {
            break;
        }
    }
    let v = judge.verdict();
    Ok(TestOutcome {
        world: task.name().to_string(),
        lateral: spec.lateral,
        expected: task.turn,
        verdict: v.map(|v| v.0),
        verdict_tick: v.map(|v| v.1),
        first_turn: judge.first_turn(),
        choice,
        seen_at: obs.first_seen(),
        lost_at: obs.lost_at(),
        go_at,
        ticks: sim.tick(),
        bumps,
        trace,
    })
}

/// Replays recorded motor commands open-loop (no controller): the teacher check.
///
/// # Errors
/// [`TestError::Start`] if the start is blocked.
pub fn replay(
    task: &DelayedTask,
    motors: &[u8],
    spec: &TestSpec,
) -> Result<TestOutcome, TestError> {
    struct Tape<'a>(std::slice::Iter<'a, u8>);
    impl Board for Tape<'_> {
        fn step(&mut self, _tick: u32, _r: &Readings) -> Result<Reply, TestError> {
            Ok(Reply {
                motor: self
                    .0
                    .next()
                    .copied()
                    .unwrap_or(crate::world::robot::STRAIGHT),
                outputs: None,
            })
        }
    }
    let mut spec = *spec;
    spec.tick_limit = spec.tick_limit.min(motors.len() as u64);
    run_test(task, &mut Tape(motors.iter()), &spec)
}
