//! [`ViewApp`]: the viewer's state and logic, with no terminal I/O and no clock.
//!
//! The terminal shell ([`super::terminal`]) feeds it keys ([`ViewApp::handle_key`]),
//! asks how many ticks the elapsed wall time is worth at the chosen speed
//! ([`ViewApp::ticks_due`]), lets it run the controller for that many ticks or until
//! the caller's time budget says stop ([`ViewApp::advance`]), and draws it
//! ([`ViewApp::draw`], in `render.rs`). Tests do the same with synthetic keys, fixed
//! budgets and ratatui's `TestBackend`.
//!
//! # Validation
//! [`ViewApp::new`] resolves the world and the controller, checks that the controller
//! fits the world's robot (sensor counts, motor bits), opens the transport and performs
//! the handshake; everything that can be wrong with the command line is reported
//! there, as a [`ViewError`]. After it nothing panics: a link failure while running is
//! shown in the status bar and pauses the run.

use std::path::{Path, PathBuf};
use std::time::Duration;

use firmware::controllers::{AnyController, Controller, Inputs, SensorShape};
use firmware::critic::{Critic, Reinforcement, Signal};
use protocol::{ControllerConfig, ControllerKind, Hello, Telemetry};

use crate::delayed::dataset::{Dataset, Recorder};
use crate::experiments::{self, Variant};
use crate::link::TransportKind;
use crate::world::robot::{self, absolute_direction_deg};
use crate::world::{Readings, RobotKind, SensorKind, Sim, StepOutcome, World};

use super::board::{Board, OpenError, WeightSource};
use super::hinton::Weights;
use super::ring::Charts;

/// The `--controller` value that runs no controller: the robot moves only by hand.
pub const MANUAL: &str = "manual";

/// Ticks per second of the speed steps (`+` / `-`); the step after the last is "max"
/// (as fast as the frame's time budget allows).
pub const SPEEDS: [u32; 15] = [
    1, 2, 5, 10, 20, 50, 100, 200, 500, 1_000, 2_000, 5_000, 10_000, 20_000, 50_000,
];
/// The speed step at start (200 ticks/s).
pub const DEFAULT_SPEED: usize = 7;
/// Most frames one recording session keeps (all sequences together); at the cap the
/// open sequence is closed and saved.
pub const MAX_RECORD_FRAMES: usize = 100_000;
/// The ticks a single `ticks_due` call may owe at most (a stalled frame does not make
/// the robot jump ahead by more than this).
pub const MAX_DUE_SECONDS: f64 = 0.25;

/// How to start the viewer.
#[derive(Clone, Debug, PartialEq)]
pub struct ViewOptions {
    /// A built-in world name or a world file (`None`: the controller's experiment's
    /// default world, `crill-lights` for manual driving).
    pub world: Option<String>,
    /// An experiment variant (`crill-mlp`, `merge-v1`, `me`, `meeden`, …) or
    /// [`MANUAL`] (`None`: `crill-mlp`, or with `--world` the first variant that fits
    /// the world's robot, else manual).
    pub controller: Option<String>,
    /// Master seed (the run's seeds derive from it as in the experiments).
    pub seed: u64,
    /// The link to the board.
    pub transport: TransportKind,
    /// Where recordings are written.
    pub record_dir: PathBuf,
    /// Where the weights come from.
    pub weights: WeightSource,
    /// Frames between two weight reads (0: every frame in-process, every 10 frames
    /// otherwise).
    pub weights_every: u32,
    /// The starting speed step (index into [`SPEEDS`], `SPEEDS.len()` = max).
    pub speed: usize,
    /// Start paused.
    pub paused: bool,
    /// When a run completes — or reaches the world file's own `max_ticks`, the
    /// experiments' limit (10,000 for crill-lights) — start the next one (new seeds)
    /// instead of pausing. Without it the viewer ignores `max_ticks`.
    pub auto_next: bool,
}

impl Default for ViewOptions {
    fn default() -> Self {
        ViewOptions {
            world: None,
            controller: None,
            seed: 1,
            transport: TransportKind::InProc,
            record_dir: PathBuf::from("recordings"),
            weights: WeightSource::Direct,
            weights_every: 0,
            speed: DEFAULT_SPEED,
            paused: false,
            auto_next: false,
        }
    }
}

/// What can stop the viewer from starting.
#[derive(Debug)]
pub enum ViewError {
    /// `--controller` names nothing known.
    UnknownController {
        /// What was asked.
        name: String,
        /// The known names.
        known: Vec<&'static str>,
    },
    /// The world cannot be had (missing file, invalid file).
    World(String),
    /// The controller does not fit the world's robot.
    Mismatch {
        /// The controller.
        controller: String,
        /// The world.
        world: String,
        /// What differs.
        detail: String,
    },
    /// The transport could not be opened or the handshake failed.
    Board(OpenError),
    /// A file could not be written (screenshot, recording).
    Io(String),
}

impl std::fmt::Display for ViewError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ViewError::UnknownController { name, known } => write!(
                f,
                "unknown controller `{name}` (controllers: {})",
                known.join(", ")
            ),
            ViewError::World(e) => write!(f, "--world: {e}"),
            ViewError::Mismatch {
                controller,
                world,
                detail,
            } => write!(
                f,
                "controller {controller} does not fit the robot of world {world}: {detail} \
                 (choose another --controller, or --controller manual)"
            ),
            ViewError::Board(e) => write!(f, "{e}"),
            ViewError::Io(e) => f.write_str(e),
        }
    }
}

impl std::error::Error for ViewError {}

/// A key, as the app understands it (the terminal shell maps crossterm's events to
/// these; Ctrl-C arrives as [`Key::CtrlC`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Key {
    /// A printable character (space included).
    Char(char),
    /// Cursor up.
    Up,
    /// Cursor down.
    Down,
    /// Cursor left.
    Left,
    /// Cursor right.
    Right,
    /// Home (absolute robot: north-west).
    Home,
    /// End (absolute robot: south-west).
    End,
    /// Page up (absolute robot: north-east).
    PageUp,
    /// Page down (absolute robot: south-east).
    PageDown,
    /// Escape (quit).
    Esc,
    /// Ctrl-C (quit).
    CtrlC,
}

/// Who drives the robot.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// The controller, over the link, at the chosen speed.
    Controller,
    /// The user, one tick per arrow key; the controller is not stepped.
    Manual,
}

/// How much [`ViewApp::advance`] may do.
pub struct Budget<'a> {
    /// Most ticks to run.
    pub ticks: u32,
    /// Asked every few ticks; `true` stops the run for this frame (the caller's clock).
    pub out_of_time: Option<&'a mut dyn FnMut() -> bool>,
}

impl Budget<'_> {
    /// Exactly `n` ticks (unless paused, manual or finished), no time limit.
    pub fn ticks(n: u32) -> Budget<'static> {
        Budget {
            ticks: n,
            out_of_time: None,
        }
    }
}

/// What the app did with a key.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum KeyResult {
    /// Keep going.
    Continue,
    /// The user asked to quit.
    Quit,
}

/// Sizes of every buffer the app holds (evidence that nothing grows per frame).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MemoryFootprint {
    /// Strip-chart rings (constant).
    pub chart_bytes: usize,
    /// Chart points held (≤ capacity).
    pub chart_points: usize,
    /// Weight copies (constant for a controller).
    pub weight_bytes: usize,
    /// Frames held by the recorder (≤ [`MAX_RECORD_FRAMES`]).
    pub recorded_frames: usize,
}

/// The manual-driving motor code of `key` for a robot of `kind` (see docs/VIEWER.md):
/// absolute — arrows N/S/W/E, Home NW, PgUp NE, End SW, PgDn SE; relative — up straight,
/// down reverse, left/right turn 45°; track — up/right forward, down/left backward.
pub fn manual_code(kind: RobotKind, key: Key) -> Option<u8> {
    match kind {
        RobotKind::Absolute => match key {
            Key::Up => Some(robot::NORTH),
            Key::Down => Some(robot::SOUTH),
            Key::Left => Some(robot::WEST),
            Key::Right => Some(robot::EAST),
            Key::Home => Some(robot::NORTH_WEST),
            Key::PageUp => Some(robot::NORTH_EAST),
            Key::End => Some(robot::SOUTH_WEST),
            Key::PageDown => Some(robot::SOUTH_EAST),
            _ => None,
        },
        RobotKind::Relative => match key {
            Key::Up => Some(robot::STRAIGHT),
            Key::Down => Some(robot::REVERSE),
            Key::Left => Some(robot::TURN_LEFT),
            Key::Right => Some(robot::TURN_RIGHT),
            _ => None,
        },
        RobotKind::Track => match key {
            Key::Up | Key::Right => Some(robot::FORWARD),
            Key::Down | Key::Left => Some(robot::BACKWARD),
            _ => None,
        },
    }
}

fn is_drive_key(key: Key) -> bool {
    matches!(
        key,
        Key::Up
            | Key::Down
            | Key::Left
            | Key::Right
            | Key::Home
            | Key::End
            | Key::PageUp
            | Key::PageDown
    )
}

/// Every `--controller` name: the variants of the crill, merge and meeden experiments
/// (each once), then [`MANUAL`].
pub fn controller_names() -> Vec<&'static str> {
    let mut names: Vec<&'static str> = Vec::new();
    for e in experiments::NAMES {
        if let Some(exp) = experiments::experiment(e) {
            for v in exp.variants {
                if !names.contains(&v.name) {
                    names.push(v.name);
                }
            }
        }
    }
    names.push(MANUAL);
    names
}

/// The variant called `name` and its experiment's default world.
pub fn find_variant(name: &str) -> Option<(Variant, &'static str)> {
    experiments::NAMES.iter().find_map(|e| {
        let exp = experiments::experiment(e)?;
        let w = exp.default_world;
        exp.variant(name).cloned().map(|v| (v, w))
    })
}

/// Loads `name` (built-in or file) with its `max_ticks` lifted: the viewer runs until
/// the task is done or the user stops.
///
/// # Errors
/// [`ViewError::World`] with the loader's message.
pub fn load_world(name: &str) -> Result<World, ViewError> {
    let w = World::resolve(name).map_err(|e| ViewError::World(e.to_string()))?;
    let mut d = w.desc().clone();
    d.max_ticks = None;
    World::from_desc(d).map_err(|errs| {
        ViewError::World(
            errs.iter()
                .map(|e| e.to_string())
                .collect::<Vec<_>>()
                .join("; "),
        )
    })
}

/// The sensor counts of `world`'s robot, as the firmware counts them.
pub fn world_shape(world: &World) -> SensorShape {
    let n = |k: SensorKind| u8::try_from(world.robot.count(k)).unwrap_or(u8::MAX);
    SensorShape {
        bump: n(SensorKind::Bump),
        range: n(SensorKind::Range),
        light: n(SensorKind::Light),
        extra: u8::from(world.go_signal.is_some()),
    }
}

/// Whether a controller of `kind` fits `world`'s robot; the difference in words if not.
pub fn fits(world: &World, kind: ControllerKind, cfg: &ControllerConfig) -> Result<(), String> {
    let c = AnyController::new(kind, cfg, 0).map_err(|e| e.to_string())?;
    if let Some(d) = crate::link::layout::differences(c.sensor_shape(), world_shape(world)) {
        return Err(d);
    }
    let bits = world.robot.kind.motor_bits();
    if u32::from(c.outputs()) != bits {
        return Err(format!(
            "it has {} motor outputs; the {} robot takes {bits}",
            c.outputs(),
            world.robot.kind.keyword()
        ));
    }
    Ok(())
}

/// The live viewer (see the module docs).
pub struct ViewApp {
    pub(crate) opts: ViewOptions,
    pub(crate) world: World,
    /// The world file's own `max_ticks` (lifted; with `auto_next` a run ends there).
    limit: Option<u64>,
    pub(crate) controller_name: String,
    pub(crate) variant: Option<Variant>,
    pub(crate) run_index: u32,
    pub(crate) board: Option<Board>,
    pub(crate) sim: Sim,
    pub(crate) shape: SensorShape,
    pub(crate) mode: Mode,
    pub(crate) paused: bool,
    pub(crate) speed: usize,
    acc: f64,
    pub(crate) readings: Readings,
    /// What a perfect board would have read on the tick of `readings` (the world's
    /// sensor models off), for the sensor panel.
    pub(crate) truth: Readings,
    pub(crate) last_motor: Option<u8>,
    pub(crate) last_driver: Mode,
    pub(crate) telemetry: Telemetry,
    critic: Critic,
    pub(crate) manual_reinf: Option<Reinforcement>,
    /// The merged signal of the last manual step (the critic's configured merge).
    pub(crate) manual_signal: Signal,
    pub(crate) move_dir: Option<f64>,
    pub(crate) bumps: u64,
    pub(crate) charts: Charts,
    pub(crate) weights: Weights,
    pub(crate) hinton_per_block: bool,
    weights_stale: bool,
    frames_since_weights: u32,
    recorder: Option<Recorder>,
    pub(crate) record_path: Option<PathBuf>,
    trainer: Option<super::training::Trainer>,
    pub(crate) message: String,
    pub(crate) error: Option<String>,
    quit: bool,
    pub(crate) frames: u64,
    pub(crate) ticks_run: u64,
}

impl std::fmt::Debug for ViewApp {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ViewApp")
            .field("world", &self.world.name)
            .field("controller", &self.controller_name)
            .field("tick", &self.sim.tick())
            .field("mode", &self.mode)
            .finish_non_exhaustive()
    }
}

impl ViewApp {
    /// Resolves the world and the controller, opens the link and performs the
    /// handshake (see the module docs).
    ///
    /// # Errors
    /// [`ViewError`]: unknown controller, missing or invalid world, a controller that
    /// does not fit the robot, a transport that cannot be opened or a refused
    /// handshake.
    pub fn new(opts: ViewOptions) -> Result<ViewApp, ViewError> {
        let asked = opts.controller.as_deref();
        let variant = match asked {
            Some(MANUAL) => None,
            Some(n) => Some(find_variant(n).ok_or_else(|| ViewError::UnknownController {
                name: n.to_string(),
                known: controller_names(),
            })?),
            None if opts.world.is_none() => find_variant("crill-mlp"),
            None => None,
        };
        let world_name = opts
            .world
            .clone()
            .or_else(|| variant.as_ref().map(|(_, w)| (*w).to_string()))
            .unwrap_or_else(|| "crill-lights".to_string());
        let limit = World::resolve(&world_name).ok().and_then(|w| w.max_ticks);
        let world = load_world(&world_name)?;
        let variant = match (asked, variant) {
            (Some(_), Some((v, _))) => {
                fits(&world, v.kind, &v.config).map_err(|detail| ViewError::Mismatch {
                    controller: v.name.to_string(),
                    world: world.name.clone(),
                    detail,
                })?;
                Some(v)
            }
            (Some(_), None) => None,
            (None, Some((v, _))) if fits(&world, v.kind, &v.config).is_ok() => Some(v),
            (None, _) => controller_names().into_iter().find_map(|n| {
                let (v, _) = find_variant(n)?;
                fits(&world, v.kind, &v.config).is_ok().then_some(v)
            }),
        };
        let controller_name = variant.as_ref().map_or(MANUAL, |v| v.name).to_string();
        let critic_cfg = variant
            .as_ref()
            .map_or(ControllerConfig::default().critic, |v| v.config.critic);
        let critic = Critic::new(&critic_cfg).map_err(|e| ViewError::Mismatch {
            controller: controller_name.clone(),
            world: world.name.clone(),
            detail: format!("its critic configuration is unusable: {e:?}"),
        })?;
        let (hello, sim_seed) = Self::seeds(&world, variant.as_ref(), opts.seed, 0);
        let board = match (&variant, hello) {
            (Some(_), Some(h)) => Some(
                Board::open(opts.transport.clone(), h, opts.weights).map_err(ViewError::Board)?,
            ),
            _ => None,
        };
        let sim = Sim::new(&world, sim_seed);
        let mode = if board.is_some() {
            Mode::Controller
        } else {
            Mode::Manual
        };
        let mut app = ViewApp {
            shape: world_shape(&world),
            speed: opts.speed.min(SPEEDS.len()),
            paused: opts.paused,
            opts,
            world,
            limit,
            controller_name,
            variant,
            run_index: 0,
            board,
            sim,
            mode,
            acc: 0.0,
            readings: Readings::default(),
            truth: Readings::default(),
            last_motor: None,
            last_driver: mode,
            telemetry: Telemetry::default(),
            critic,
            manual_reinf: None,
            manual_signal: Signal::Neutral,
            move_dir: None,
            bumps: 0,
            charts: Charts::new(),
            weights: Weights::new(),
            hinton_per_block: true,
            weights_stale: true,
            frames_since_weights: 0,
            recorder: None,
            record_path: None,
            trainer: None,
            message: String::new(),
            error: None,
            quit: false,
            frames: 0,
            ticks_run: 0,
        };
        app.truth = app.sim.true_readings();
        app.readings = app.sim.clone().sense();
        app.refresh_weights();
        app.message = if app.board.is_some() {
            format!(
                "{} on {} over {}",
                app.controller_name,
                app.world.name,
                app.transport_name()
            )
        } else {
            format!(
                "manual driving on {} (no controller fits or none chosen)",
                app.world.name
            )
        };
        Ok(app)
    }

    /// The `Hello` (if a controller runs) and the simulator's seed of run `index`.
    fn seeds(
        world: &World,
        variant: Option<&Variant>,
        seed: u64,
        index: u32,
    ) -> (Option<Hello>, u64) {
        match variant {
            Some(v) => {
                let spec = experiments::run_spec(world, v, seed, index);
                (Some(spec.hello()), spec.sim_seed)
            }
            None => (
                None,
                experiments::sim_seed(experiments::run_seed(seed, MANUAL, index)),
            ),
        }
    }

    // ----- accessors -------------------------------------------------------------------

    /// The simulator (pose, tick, lights).
    pub fn sim(&self) -> &Sim {
        &self.sim
    }

    /// The world.
    pub fn world(&self) -> &World {
        &self.world
    }

    /// The controller's name (`crill-mlp`, …, or `manual`).
    pub fn controller_name(&self) -> &str {
        &self.controller_name
    }

    /// The run's index (0 at start; `n` and `--loop` count up, `0` keeps it).
    pub fn run_index(&self) -> u32 {
        self.run_index
    }

    /// Who drives.
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// Whether the controller is paused.
    pub fn paused(&self) -> bool {
        self.paused
    }

    /// Ticks per second of the current speed (`None` = max).
    pub fn speed(&self) -> Option<u32> {
        SPEEDS.get(self.speed).copied()
    }

    /// Whether each Hinton diagram has its own scale (`w` toggles).
    pub fn hinton_per_block(&self) -> bool {
        self.hinton_per_block
    }

    /// The copied weights.
    pub fn weights(&self) -> &Weights {
        &self.weights
    }

    /// The strip-chart data.
    pub fn charts(&self) -> &Charts {
        &self.charts
    }

    /// The last motor command executed.
    pub fn last_motor(&self) -> Option<u8> {
        self.last_motor
    }

    /// The telemetry of the controller's last tick.
    pub fn telemetry(&self) -> &Telemetry {
        &self.telemetry
    }

    /// The status message (what happened last).
    pub fn message(&self) -> &str {
        &self.message
    }

    /// The last link error, if the run stopped on one.
    pub fn error(&self) -> Option<&str> {
        self.error.as_deref()
    }

    /// Whether a recording is open.
    pub fn recording(&self) -> bool {
        self.recorder.as_ref().is_some_and(Recorder::is_recording)
    }

    /// The file recordings of this session are saved to (once chosen).
    pub fn record_path(&self) -> Option<&Path> {
        self.record_path.as_deref()
    }

    /// Whether the user asked to quit.
    pub fn quit_requested(&self) -> bool {
        self.quit
    }

    /// Frames drawn / advanced so far.
    pub fn frames(&self) -> u64 {
        self.frames
    }

    /// Ticks run by the controller or by hand so far (all runs).
    pub fn ticks_run(&self) -> u64 {
        self.ticks_run
    }

    /// The transport's name (`inproc`, `shm`, or `none`).
    pub fn transport_name(&self) -> &str {
        self.board.as_ref().map_or("none", |b| b.name())
    }

    /// Sizes of every buffer held.
    pub fn memory_footprint(&self) -> MemoryFootprint {
        MemoryFootprint {
            chart_bytes: self.charts.bytes(),
            chart_points: self.charts.reward.len()
                + self.charts.punish.len()
                + self.charts.error.len(),
            weight_bytes: self.weights.bytes(),
            recorded_frames: self.recorded_frames(),
        }
    }

    fn recorded_frames(&self) -> usize {
        self.recorder
            .as_ref()
            .map_or(0, |r| r.dataset().frames() + r.open_frames())
    }

    // ----- keys ------------------------------------------------------------------------

    /// Handles one key (see docs/VIEWER.md for the table).
    pub fn handle_key(&mut self, key: Key) -> KeyResult {
        match key {
            Key::Char('q') | Key::Esc | Key::CtrlC => {
                self.quit();
                return KeyResult::Quit;
            }
            Key::Char(' ') => self.toggle_pause(),
            Key::Char('.') | Key::Char('s') => self.single_step(),
            Key::Char('+') | Key::Char('=') => self.faster(),
            Key::Char('-') | Key::Char('_') => self.slower(),
            Key::Char('0') => self.reset(self.run_index),
            Key::Char('n') => self.reset(self.run_index.wrapping_add(1)),
            Key::Char('m') => self.toggle_mode(),
            Key::Char('r') => self.toggle_recording(),
            Key::Char('t') => self.toggle_training(),
            Key::Char('w') => {
                self.hinton_per_block = !self.hinton_per_block;
                self.message = if self.hinton_per_block {
                    "Hinton diagrams: each scaled to its own largest |w|".into()
                } else {
                    "Hinton diagrams: one scale, the largest |w| of all".into()
                };
            }
            k if is_drive_key(k) => self.drive(k),
            _ => {}
        }
        KeyResult::Continue
    }

    fn quit(&mut self) {
        if self.recording() {
            self.stop_recording();
        }
        self.quit = true;
    }

    fn toggle_pause(&mut self) {
        if self.mode == Mode::Manual {
            self.message = "manual driving: the controller is not running (m: hand back)".into();
            return;
        }
        self.paused = !self.paused;
        self.acc = 0.0;
        self.message = if self.paused { "paused" } else { "running" }.into();
    }

    fn single_step(&mut self) {
        self.paused = true;
        if self.mode == Mode::Manual {
            self.message = "manual driving: steer with the arrows (m: hand back)".into();
            return;
        }
        if self.board.is_some() && self.error.is_none() && !self.sim.is_done() {
            self.controller_tick();
            self.message = format!("stepped to tick {}", self.sim.tick());
        }
    }

    fn faster(&mut self) {
        self.speed = (self.speed + 1).min(SPEEDS.len());
        self.message = format!("speed {}", self.speed_label());
    }

    fn slower(&mut self) {
        self.speed = self.speed.saturating_sub(1);
        self.message = format!("speed {}", self.speed_label());
    }

    /// `"200 t/s"` or `"max"`.
    pub fn speed_label(&self) -> String {
        match self.speed() {
            Some(s) => format!("{s} t/s"),
            None => "max".into(),
        }
    }

    fn toggle_mode(&mut self) {
        match self.mode {
            Mode::Controller => {
                self.mode = Mode::Manual;
                self.critic.reset();
                self.message = "manual driving: arrows steer, m hands back".into();
            }
            Mode::Manual if self.board.is_some() => {
                self.mode = Mode::Controller;
                self.acc = 0.0;
                self.message = format!("{} drives", self.controller_name);
            }
            Mode::Manual => {
                self.message = "no controller runs (started with --controller manual)".into();
            }
        }
    }

    fn drive(&mut self, key: Key) {
        let Some(code) = manual_code(self.world.robot.kind, key) else {
            self.message = format!(
                "that key does not steer the {} robot",
                self.world.robot.kind.keyword()
            );
            return;
        };
        if self.mode != Mode::Manual {
            self.mode = Mode::Manual;
            self.critic.reset();
        }
        self.manual_step(code);
    }

    /// Starts the run over with run index `index` (same index: the same seeds, the
    /// same run again).
    fn reset(&mut self, index: u32) {
        if self.recording() {
            self.stop_recording();
        }
        self.run_index = index;
        let (hello, sim_seed) = Self::seeds(
            &self.world,
            self.variant.as_ref(),
            self.opts.seed,
            self.run_index,
        );
        self.sim = Sim::new(&self.world, sim_seed);
        self.error = None;
        if let (Some(b), Some(h)) = (self.board.as_mut(), hello)
            && let Err(e) = b.restart(h)
        {
            self.error = Some(e.to_string());
        }
        self.truth = self.sim.true_readings();
        self.readings = self.sim.clone().sense();
        self.last_motor = None;
        self.telemetry = Telemetry::default();
        self.manual_reinf = None;
        self.manual_signal = Signal::Neutral;
        self.critic.reset();
        self.move_dir = None;
        self.bumps = 0;
        self.charts.clear_rates();
        self.acc = 0.0;
        self.weights_stale = true;
        self.refresh_weights();
        self.message = format!("run {} from the start", self.run_index);
    }

    // ----- recording -------------------------------------------------------------------

    /// `t`: start (or stop) training the delayed-response net on this session's saved
    /// recording, one epoch per frame ([`super::training`]).
    fn toggle_training(&mut self) {
        if let Some(t) = self.trainer.take() {
            self.message = format!("training stopped after {} epochs", t.epochs());
            return;
        }
        if self.recording() {
            self.stop_recording();
        }
        let Some(path) = self.record_path.clone().filter(|p| p.exists()) else {
            self.message = "nothing to train on: record with r first".into();
            return;
        };
        match super::training::Trainer::start(&path, &self.world, self.opts.seed) {
            Ok(t) => {
                self.message = format!(
                    "training {} on {} frames of {} (t stops)",
                    t.describe(),
                    t.frames(),
                    path.display()
                );
                self.charts.error.clear();
                self.trainer = Some(t);
            }
            Err(e) => self.message = format!("cannot train: {e}"),
        }
    }

    /// The training session, if one is running.
    pub fn trainer(&self) -> Option<&super::training::Trainer> {
        self.trainer.as_ref()
    }

    fn toggle_recording(&mut self) {
        if self.recording() {
            self.stop_recording();
        } else {
            self.start_recording();
        }
    }

    fn start_recording(&mut self) {
        if self.recorded_frames() >= MAX_RECORD_FRAMES {
            self.message = format!(
                "recording full ({MAX_RECORD_FRAMES} frames this session); restart the viewer"
            );
            return;
        }
        let rec = self
            .recorder
            .get_or_insert_with(|| Recorder::new(&self.world));
        let who = match self.mode {
            Mode::Manual => "hand".to_string(),
            Mode::Controller => format!("controller {}", self.controller_name),
        };
        rec.start(format!(
            "{} run {} from tick {} (driven by {who} at the start)",
            self.world.name,
            self.run_index,
            self.sim.tick()
        ));
        if self.record_path.is_none() {
            self.record_path = Some(next_free_path(&self.opts.record_dir, &self.world.name));
        }
        self.message = "recording (r stops and saves)".into();
    }

    fn stop_recording(&mut self) {
        let Some(rec) = self.recorder.as_mut() else {
            return;
        };
        let frames = rec.stop().unwrap_or(0);
        let seqs = rec.dataset().sequences.len();
        let Some(path) = self.record_path.clone() else {
            return;
        };
        if seqs == 0 {
            self.message = "nothing recorded (no tick while recording)".into();
            return;
        }
        let saved = std::fs::create_dir_all(&self.opts.record_dir)
            .map_err(|e| e.to_string())
            .and_then(|()| rec.save(&path).map_err(|e| e.to_string()));
        self.message = match saved {
            Ok(()) => format!(
                "saved {frames} frames to {} ({seqs} sequence{})",
                path.display(),
                if seqs == 1 { "" } else { "s" }
            ),
            Err(e) => format!("could not save the recording: {e}"),
        };
    }

    /// The recorded dataset so far (closed sequences), if anything was recorded.
    pub fn recorded(&self) -> Option<&Dataset> {
        self.recorder.as_ref().map(Recorder::dataset)
    }

    fn record(&mut self, readings: &Readings, motor: u8) {
        let full = self.recorded_frames() >= MAX_RECORD_FRAMES;
        let Some(rec) = self.recorder.as_mut() else {
            return;
        };
        if !rec.is_recording() {
            return;
        }
        if full {
            self.stop_recording();
            self.message = format!("recording cap reached; {}", self.message);
            return;
        }
        if let Err(e) = rec.record(readings, motor) {
            self.message = format!("frame not recorded: {e}");
        }
    }

    // ----- running ---------------------------------------------------------------------

    /// The ticks `elapsed` wall time is worth at the current speed (a fraction is
    /// carried to the next call); 0 when paused, manual or finished; `u32::MAX` at
    /// max speed (the time budget of [`ViewApp::advance`] limits it then).
    pub fn ticks_due(&mut self, elapsed: Duration) -> u32 {
        if !self.running() {
            self.acc = 0.0;
            return 0;
        }
        let Some(speed) = self.speed() else {
            return u32::MAX;
        };
        let s = f64::from(speed);
        self.acc += s * elapsed.as_secs_f64().min(MAX_DUE_SECONDS);
        let n = self.acc.floor();
        self.acc -= n;
        n as u32
    }

    fn running(&self) -> bool {
        self.mode == Mode::Controller
            && !self.paused
            && self.board.is_some()
            && self.error.is_none()
            && !self.sim.is_done()
    }

    /// One frame's work: runs the controller for up to `budget.ticks` ticks (fewer if
    /// the budget's clock says stop, the run ends, or the link fails), then refreshes
    /// the weights when due. Returns the ticks run.
    pub fn advance(&mut self, mut budget: Budget<'_>) -> u32 {
        self.frames += 1;
        let mut n = 0u32;
        while n < budget.ticks && self.running() {
            if n % 32 == 31
                && let Some(f) = budget.out_of_time.as_mut()
                && f()
            {
                break;
            }
            self.controller_tick();
            n += 1;
        }
        if n > 0 {
            self.weights_stale = true;
        }
        self.train_one_epoch();
        self.frames_since_weights = self.frames_since_weights.saturating_add(1);
        let every = match self.opts.weights_every {
            0 if self.transport_name() == "inproc" && self.opts.weights == WeightSource::Direct => {
                1
            }
            0 => 10,
            e => e,
        };
        if self.weights_stale && self.frames_since_weights >= every {
            self.refresh_weights();
        }
        n
    }

    /// One epoch of the running training session, its error into the strip chart.
    fn train_one_epoch(&mut self) {
        let Some(t) = self.trainer.as_mut() else {
            return;
        };
        match t.epoch() {
            Some(st) => self.charts.push_error(t.epochs(), st.mean_error),
            None => {
                let last = t.last().map_or(f32::NAN, |s| s.mean_error);
                self.message =
                    format!("training done: {} epochs, mean error {last:.4}", t.epochs());
                self.trainer = None;
            }
        }
    }

    fn refresh_weights(&mut self) {
        self.frames_since_weights = 0;
        self.weights_stale = false;
        let Some(b) = self.board.as_mut() else {
            self.weights.clear();
            return;
        };
        if let Err(e) = b.read_weights(&mut self.weights) {
            self.error = Some(format!("reading the weights: {e}"));
        }
    }

    fn controller_tick(&mut self) {
        let Some(board) = self.board.as_mut() else {
            return;
        };
        self.truth = self.sim.true_readings();
        let readings = self.sim.sense();
        let reply = match board.step(readings.clone().into_frame(0)) {
            Ok(m) => m,
            Err(e) => {
                self.error = Some(e.to_string());
                self.paused = true;
                self.message = "the link failed; 0 restarts the run".into();
                return;
            }
        };
        let motor = reply.motor & mask(self.world.robot.kind);
        self.telemetry = reply.telemetry;
        self.charts
            .push_signal(self.sim.tick() + 1, self.telemetry.signal);
        self.record(&readings, motor);
        self.readings = readings;
        self.last_driver = Mode::Controller;
        let out = self.sim.step(motor);
        if let Some(b) = self.board.as_mut() {
            let tick = u32::try_from(self.sim.tick()).unwrap_or(u32::MAX);
            let bits = (motor, self.telemetry.signal);
            b.publish_tick(&crate::link::watch_sample(
                &self.sim, tick, bits, out.bumped,
            ));
        }
        self.after_step(out, motor);
    }

    fn manual_step(&mut self, code: u8) {
        if self.sim.is_done() {
            self.message = "the run is complete: 0 starts it again, n a new one".into();
            return;
        }
        self.truth = self.sim.true_readings();
        let readings = self.sim.sense();
        let frame = readings.clone().into_frame(0);
        let (reinf, signal) = match Inputs::from_frame(&frame, self.shape) {
            Ok((inputs, _)) => self.critic.judge_signal(&inputs),
            Err(_) => (None, Signal::Neutral),
        };
        self.manual_reinf = reinf;
        self.manual_signal = signal;
        let signal = signal.as_i8();
        self.charts.push_signal(self.sim.tick() + 1, signal);
        let motor = code & mask(self.world.robot.kind);
        self.record(&readings, motor);
        self.readings = readings;
        self.last_driver = Mode::Manual;
        let out = self.sim.step(motor);
        self.after_step(out, motor);
        self.weights_stale = true;
    }

    fn after_step(&mut self, out: StepOutcome, motor: u8) {
        self.ticks_run += 1;
        self.last_motor = Some(motor);
        self.move_dir = match self.world.robot.kind {
            RobotKind::Absolute => Some(absolute_direction_deg(motor)),
            _ => None,
        };
        if out.bumped {
            self.bumps += 1;
        }
        if let Some(i) = out.extinguished {
            self.message = format!("light {} out at tick {}", i + 1, self.sim.tick());
        }
        let at_limit = self.opts.auto_next && self.limit.is_some_and(|l| self.sim.tick() >= l);
        if out.done || at_limit {
            let done = format!(
                "run {} {} at tick {}: {} of {} lights",
                self.run_index,
                if out.done {
                    "complete"
                } else {
                    "stopped at the world's max_ticks"
                },
                self.sim.tick(),
                self.sim.lights_extinguished(),
                self.sim.light_count()
            );
            if self.recording() {
                self.stop_recording();
            }
            if self.opts.auto_next && self.last_driver == Mode::Controller {
                self.reset(self.run_index.wrapping_add(1));
                self.message = format!("{done}; run {} started", self.run_index);
            } else {
                self.paused = true;
                self.message = format!("{done} (0 again, n new run)");
            }
        }
    }
}

fn mask(kind: RobotKind) -> u8 {
    kind.motor_codes().wrapping_sub(1)
}

/// `dir/<world>-NNN.jsonl` with the first `NNN` (from 001) not yet taken.
pub fn next_free_path(dir: &Path, world: &str) -> PathBuf {
    let safe: String = world
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect();
    (1u32..100_000)
        .map(|i| dir.join(format!("{safe}-{i:03}.jsonl")))
        .find(|p| !p.exists())
        .unwrap_or_else(|| dir.join(format!("{safe}.jsonl")))
}
