//! The scripted teacher: drives the relative robot up the aisle and makes the correct
//! U-turn, standing in for the thesis' hand-driven demonstrations ("the robot was moved
//! manually … along the centre of the aisle in each of the two associated
//! environments").
//!
//! # Script (decided)
//! 1. From the start pose (the world's, moved `lateral` units to the right), drive
//!    straight ahead; with `recentre`, first steer back to the aisle centre
//!    ([`TeacherConfig::recentre`]).
//! 2. The [`Observer`] watches the stimulus; on the tick it is lost (`L`), the turn is
//!    scheduled: with [`Cue::Delay`] (study 1) the first turn command is at tick
//!    `L + delay`; with [`Cue::GoSignal`] (study 2) the go-signal is scheduled to flash
//!    at `L + delay` and the first turn command is on the tick the flash is sensed (the
//!    same tick). Either way the robot drives `delay` straight steps after losing the
//!    stimulus.
//! 3. The U-turn in the task's direction: two 45° turns (now crosswise), `lateral_steps`
//!    straight steps across the aisle, two more 45° turns (now facing back), then
//!    `tail` straight steps. The demonstration ends there.
//!
//! A demonstration that is blocked (a step bumps into a wall), never sees or never
//! loses the stimulus within `max_ticks` is refused with a [`TeacherError`].

use crate::world::robot::{TURN_LEFT, TURN_RIGHT};
use crate::world::{PoseError, Readings, Sim};

use super::task::{DelayedTask, Observer, TurnDir};

/// What tells the teacher when to turn.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Cue {
    /// Study 1: a fixed number of steps after the stimulus is lost.
    Delay,
    /// Study 2: the go-signal, flashed that many steps after the stimulus is lost.
    GoSignal,
}

/// The teacher's settings for one demonstration.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TeacherConfig {
    /// What cues the turn.
    pub cue: Cue,
    /// Straight steps between losing the stimulus and the first turn command
    /// (study 1: the delay; study 2: when the go-signal flashes).
    pub delay: u32,
    /// Start this far to the right of the world's start pose (negative = left).
    pub lateral: f64,
    /// Straight steps across the aisle in the middle of the U-turn.
    pub lateral_steps: u32,
    /// Straight steps after the U-turn before the demonstration ends.
    pub tail: u32,
    /// Give up (with an error) after this many ticks.
    pub max_ticks: u64,
    /// From a lateral start, first steer back to the aisle centre (a 45° turn towards
    /// it, `round(|lateral| · √2)` diagonal steps, a 45° turn back: within 0.35 units of
    /// the centre), as a driver asked to keep to the centre would; `false`: drive
    /// straight on from the start.
    #[serde(default)]
    pub recentre: bool,
}

impl Default for TeacherConfig {
    /// Study 1, delay 5, from the aisle centre, U-turn in place (thesis: "the robot
    /// was turned about its axis"), 6 tail steps, at most 400 ticks.
    fn default() -> Self {
        TeacherConfig {
            cue: Cue::Delay,
            delay: 5,
            lateral: 0.0,
            lateral_steps: 0,
            tail: 6,
            max_ticks: 400,
            recentre: false,
        }
    }
}

impl TeacherConfig {
    /// The default with `cue` and `delay`.
    pub fn with(cue: Cue, delay: u32) -> TeacherConfig {
        TeacherConfig {
            cue,
            delay,
            ..TeacherConfig::default()
        }
    }
}

/// Why a demonstration could not be made.
#[derive(Clone, Debug, PartialEq)]
pub enum TeacherError {
    /// The start pose is not clear.
    Start(PoseError),
    /// A straight step was blocked at this tick.
    Bumped {
        /// The world.
        world: String,
        /// The tick.
        tick: u64,
    },
    /// The stimulus was not seen, or not lost, within `max_ticks`.
    NoStimulus {
        /// The world.
        world: String,
        /// Whether it was seen at all.
        seen: bool,
        /// The tick budget.
        max_ticks: u64,
    },
    /// [`Cue::GoSignal`] in a world without a go-signal channel.
    NoGoSignal(String),
}

impl std::fmt::Display for TeacherError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            TeacherError::Start(e) => write!(f, "teacher start pose: {e}"),
            TeacherError::Bumped { world, tick } => {
                write!(f, "teacher in {world}: blocked by a wall at tick {tick}")
            }
            TeacherError::NoStimulus {
                world,
                seen,
                max_ticks,
            } => write!(
                f,
                "teacher in {world}: the stimulus was {} within {max_ticks} ticks",
                if *seen { "never lost" } else { "never seen" }
            ),
            TeacherError::NoGoSignal(w) => write!(f, "world {w} has no go-signal channel"),
        }
    }
}

impl std::error::Error for TeacherError {}

/// One demonstration: what the robot sensed and what the teacher commanded, tick by
/// tick, with the ticks that matter.
#[derive(Clone, Debug, PartialEq)]
pub struct Demonstration {
    /// The world's name.
    pub world: String,
    /// The settings it was made with.
    pub config: TeacherConfig,
    /// `(readings at tick t, motor command at tick t)` for `t = 0..`.
    pub frames: Vec<(Readings, u8)>,
    /// The tick the stimulus was first seen.
    pub seen_at: u64,
    /// The tick the stimulus was lost.
    pub lost_at: u64,
    /// The tick of the first turn command.
    pub turn_at: u64,
    /// The go-signal's tick (study 2).
    pub go_at: Option<u64>,
    /// The direction of the U-turn.
    pub turn: TurnDir,
}

impl Demonstration {
    /// The motor commands, in order.
    pub fn motors(&self) -> Vec<u8> {
        self.frames.iter().map(|(_, m)| *m).collect()
    }
}

/// A run set up at `lateral` with the go-signal unscheduled (study 2 worlds have a
/// default flash tick; the teacher and the tests schedule their own).
pub fn start_sim(task: &DelayedTask, lateral: f64) -> Result<Sim, PoseError> {
    let mut sim = Sim::new(&task.world, 0);
    sim.set_pose(task.start_pose(lateral))?;
    if task.world.go_signal.is_some() {
        // Cannot fail: the world has the channel.
        let _ = sim.set_go_signal_at(None);
    }
    Ok(sim)
}

/// Makes one demonstration (module docs).
///
/// # Errors
/// [`TeacherError`] if the start is blocked, a step bumps, or the stimulus is never
/// seen / lost within `cfg.max_ticks`.
pub fn demonstrate(task: &DelayedTask, cfg: &TeacherConfig) -> Result<Demonstration, TeacherError> {
    let world = task.name().to_string();
    if cfg.cue == Cue::GoSignal && task.world.go_signal.is_none() {
        return Err(TeacherError::NoGoSignal(world));
    }
    let mut sim = start_sim(task, cfg.lateral).map_err(TeacherError::Start)?;
    let mut obs = Observer::new();
    let straight = crate::world::robot::STRAIGHT;
    let turn = task.turn.motor();
    // The U-turn after its first command, as a script.
    let mut script: Vec<u8> = Vec::new();
    script.push(turn);
    script.extend(std::iter::repeat_n(straight, cfg.lateral_steps as usize));
    script.extend([turn, turn]);
    script.extend(std::iter::repeat_n(straight, cfg.tail as usize));
    // The way back to the centre line, if asked: each diagonal step moves 1/√2 across
    // the aisle, so it ends within 1/(2√2) ≈ 0.35 units of the centre.
    let mut approach: Vec<u8> = Vec::new();
    let across = (cfg.lateral.abs() * std::f64::consts::SQRT_2).round() as usize;
    if cfg.recentre && across > 0 {
        let (towards, back) = if cfg.lateral > 0.0 {
            (TURN_LEFT, TURN_RIGHT)
        } else {
            (TURN_RIGHT, TURN_LEFT)
        };
        approach.push(towards);
        approach.extend(std::iter::repeat_n(straight, across));
        approach.push(back);
    }
    let mut frames = Vec::new();
    let mut turn_at: Option<u64> = None;
    let mut go_at = None;
    let mut pos_in_script = 0usize;
    loop {
        let t = sim.tick();
        if t >= cfg.max_ticks {
            return Err(TeacherError::NoStimulus {
                world,
                seen: obs.first_seen().is_some(),
                max_ticks: cfg.max_ticks,
            });
        }
        let s = obs.observe(task, &sim);
        if s.lost_now {
            let at = t + u64::from(cfg.delay);
            turn_at = Some(at);
            if cfg.cue == Cue::GoSignal {
                // Cannot fail: checked above.
                let _ = sim.set_go_signal_at(at);
                go_at = Some(at);
            }
        }
        let readings = sim.sense();
        let motor = match turn_at {
            Some(at) if t == at => turn,
            Some(at) if t > at => match script.get(pos_in_script) {
                Some(m) => {
                    pos_in_script += 1;
                    *m
                }
                None => break,
            },
            _ => approach.get(t as usize).copied().unwrap_or(straight),
        };
        frames.push((readings, motor));
        let out = sim.step(motor);
        if out.bumped {
            return Err(TeacherError::Bumped { world, tick: t });
        }
    }
    Ok(Demonstration {
        world,
        config: *cfg,
        frames,
        // Both are set: the loop only ends after the turn, which follows the loss.
        seen_at: obs.first_seen().unwrap_or(0),
        lost_at: obs.lost_at().unwrap_or(0),
        turn_at: turn_at.unwrap_or(0),
        go_at,
        turn: task.turn,
    })
}

impl Demonstration {
    /// The demonstration as a dataset sequence (label `"teacher <cue> <delay> lateral <x>"`).
    pub fn to_sequence(&self) -> super::dataset::Sequence {
        let cue = match self.config.cue {
            Cue::Delay => "delay",
            Cue::GoSignal => "go-signal",
        };
        super::dataset::Sequence {
            label: format!(
                "teacher {cue} {} lateral {}",
                self.config.delay, self.config.lateral
            ),
            turn: Some(self.turn),
            lost_at: Some(self.lost_at),
            turn_at: Some(self.turn_at),
            go_at: self.go_at,
            frames: self
                .frames
                .iter()
                .map(|(r, m)| super::dataset::Frame {
                    readings: r.clone(),
                    motor: *m,
                })
                .collect(),
        }
    }
}

/// A dataset of one demonstration per configuration in `task`'s world.
///
/// # Errors
/// The first demonstration that fails.
pub fn teach(
    task: &DelayedTask,
    configs: &[TeacherConfig],
) -> Result<super::dataset::Dataset, TeacherError> {
    let mut ds = super::dataset::Dataset::new(&task.world);
    for c in configs {
        ds.sequences.push(demonstrate(task, c)?.to_sequence());
    }
    Ok(ds)
}
