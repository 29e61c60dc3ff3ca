//! The lockstep driver and the transports it talks to the board through.
//!
//! A [`Transport`] carries one request to the board and brings back its reply
//! ([`Transport::exchange`]); [`InProc`] runs the firmware's real
//! [`firmware::control_loop::ControlLoop`] in this process, handing it each request as
//! a [`Message`] (its whole dispatch, minus the codec, whose round trip is the
//! identity), or with [`InProc::through_bytes`] through the real bytes (encode →
//! `handle_frame` → decode), the code path of a run over shared memory; both give the
//! same runs bit for bit.
//!
//! [`run`] is the driver (docs/ARCHITECTURE.md "One tick"): handshake
//! ([`Message::Hello`] → [`Message::HelloAck`], mismatches refused with a message
//! saying what differs), then per tick `sim.sense()` → `SensorFrame{tick}` → exchange →
//! `MotorCommand` (tick checked) → `sim.step(motor)`, until the run's [`Goal`] is met
//! or the tick limit is reached. It records per run ([`RunResult`]): ticks, success,
//! lights extinguished and when, the reinforcement signal per tick (learning curves),
//! which module drove, bumps, and optionally the trajectory and the motor bits.
//!
//! # Faults and checkpoints
//! With [`RunOptions::checkpoint_every`] `= Some(n)` the driver downloads the
//! controller's whole state every `n` ticks ([`Message::StateRead`] chunk by chunk) and
//! keeps it with a clone of the [`Sim`] and the recorder's length. When an exchange
//! fails with [`LinkError::PeerLost`] or [`LinkError::Timeout`], the driver calls
//! [`Transport::restart`] (a new board: for shm, a new firmware process), repeats the
//! handshake, writes the checkpoint back ([`Message::StateChunk`] → `StateAck`), rolls
//! the simulator and the recorder back to the checkpoint's tick and replays from
//! there; without a checkpoint it replays from tick 0. Because both sides are
//! deterministic, the completed run equals an undisturbed one bit for bit; the result
//! records every fault, restart and the ticks replayed ([`FaultEvent`]). At most
//! [`RunOptions::max_restarts`] restarts are made per run.
//!
//! Nothing here panics on anything the board sends: every reply is matched, every
//! mismatch is a [`DriverError`].

pub mod faults;
pub mod inproc;
pub mod layout;
pub mod record;
pub mod shm;
pub mod stream;
pub mod watch;

pub use inproc::InProc;
pub use shm::{ShmOptions, ShmTransport};
pub use stream::{Carrier, LinkFaults, LinkStats, StreamOptions, StreamTransport};

use std::fmt;
use std::time::Duration;

use protocol::{
    ControllerConfig, ControllerKind, Fault, FaultCode, HandshakeError, Hello, HelloAck, Message,
    MotorCommand, StateChunk,
};

use crate::world::{Pose, Sim, StepOutcome, Task, World};
use record::{RecMark, Recorder, TickRecord};

/// Why a transport could not deliver a request or bring back its reply.
#[derive(Clone, Debug, PartialEq)]
pub enum LinkError {
    /// No reply arrived within the deadline.
    Timeout {
        /// How long the transport waited.
        waited: Duration,
    },
    /// The peer is gone (process died, link closed).
    PeerLost {
        /// What was noticed.
        detail: String,
    },
    /// The request could not be encoded (a bug on the host side).
    Encode(String),
    /// The reply did not decode.
    Decode(String),
    /// The board answered nothing (e.g. the request was a `Fault`).
    NoReply {
        /// The request's variant name.
        request: &'static str,
    },
    /// The operation is not supported by this transport.
    Unsupported {
        /// Transport name.
        transport: String,
        /// What was asked.
        what: &'static str,
    },
    /// The transport cannot be opened here.
    Unavailable {
        /// Why.
        reason: String,
    },
    /// Anything else the transport reports (I/O, spawning a process, …).
    Other(String),
}

impl fmt::Display for LinkError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            LinkError::Timeout { waited } => {
                write!(
                    f,
                    "no reply from the board within {} ms",
                    waited.as_millis()
                )
            }
            LinkError::PeerLost { detail } => write!(f, "the board is gone: {detail}"),
            LinkError::Encode(e) => write!(f, "cannot encode the request: {e}"),
            LinkError::Decode(e) => write!(f, "the board's reply does not decode: {e}"),
            LinkError::NoReply { request } => {
                write!(f, "the board sent no reply to {request}")
            }
            LinkError::Unsupported { transport, what } => {
                write!(f, "the {transport} transport does not support {what}")
            }
            LinkError::Unavailable { reason } => f.write_str(reason),
            LinkError::Other(e) => f.write_str(e),
        }
    }
}

impl std::error::Error for LinkError {}

impl LinkError {
    /// Whether the driver may recover by restarting the board (peer lost or silent).
    pub fn is_recoverable(&self) -> bool {
        matches!(self, LinkError::PeerLost { .. } | LinkError::Timeout { .. })
    }
}

/// A lockstep link to a board.
pub trait Transport {
    /// Send one request to the board and wait for its reply (lockstep; every wait has a
    /// timeout).
    ///
    /// # Errors
    /// [`LinkError`] when the request cannot be delivered or no valid reply arrives.
    fn exchange(&mut self, request: &Message) -> Result<Message, LinkError>;

    /// Human-readable name (`"inproc"`, `"shm"`).
    fn name(&self) -> &str;

    /// Replace the board by a fresh one (power cycle / new firmware process), which
    /// then awaits `Hello`. The default: [`LinkError::Unsupported`].
    ///
    /// # Errors
    /// [`LinkError`] if no new board can be had.
    fn restart(&mut self) -> Result<(), LinkError> {
        Err(LinkError::Unsupported {
            transport: self.name().to_string(),
            what: "restart",
        })
    }

    /// What the link counted so far (byte-stream links: retries, CRC drops, …);
    /// `None` for links that count nothing.
    fn link_stats(&self) -> Option<LinkStats> {
        None
    }

    /// The world after a tick, for watchers of the run (the shm transport publishes it
    /// on the run's telemetry service, see [`watch`]). The default ignores it.
    fn publish_tick(&mut self, _sample: &protocol_shm::WatchSample) {}
}

impl<T: Transport + ?Sized> Transport for &mut T {
    fn exchange(&mut self, request: &Message) -> Result<Message, LinkError> {
        (**self).exchange(request)
    }
    fn name(&self) -> &str {
        (**self).name()
    }
    fn restart(&mut self) -> Result<(), LinkError> {
        (**self).restart()
    }
    fn link_stats(&self) -> Option<LinkStats> {
        (**self).link_stats()
    }
    fn publish_tick(&mut self, sample: &protocol_shm::WatchSample) {
        (**self).publish_tick(sample);
    }
}

impl<T: Transport + ?Sized> Transport for Box<T> {
    fn exchange(&mut self, request: &Message) -> Result<Message, LinkError> {
        (**self).exchange(request)
    }
    fn name(&self) -> &str {
        (**self).name()
    }
    fn restart(&mut self) -> Result<(), LinkError> {
        (**self).restart()
    }
    fn link_stats(&self) -> Option<LinkStats> {
        (**self).link_stats()
    }
    fn publish_tick(&mut self, sample: &protocol_shm::WatchSample) {
        (**self).publish_tick(sample);
    }
}

/// Which transport a command uses (`--transport`).
#[derive(Clone, Debug, PartialEq, Eq, Hash, Default)]
pub enum TransportKind {
    /// The firmware's control loop in this process ([`InProc`]).
    #[default]
    InProc,
    /// The firmware as its own process over iceoryx2 shared memory.
    Shm,
    /// A board on a byte stream ([`StreamTransport`]): `pipe`, `pty` or
    /// `serial:PATH[@BAUD]`.
    Stream(Carrier),
}

impl TransportKind {
    /// The transport's family name (`inproc`, `shm`, `pipe`, `pty`, `serial`).
    pub fn name(&self) -> &'static str {
        match self {
            TransportKind::InProc => "inproc",
            TransportKind::Shm => "shm",
            TransportKind::Stream(Carrier::Pipe) => "pipe",
            TransportKind::Stream(Carrier::Pty) => "pty",
            TransportKind::Stream(Carrier::Serial { .. }) => "serial",
        }
    }

    /// Whether the board is another process (or a real board) that Ctrl-C must shut
    /// down cleanly.
    pub fn is_external(&self) -> bool {
        !matches!(self, TransportKind::InProc)
    }

    /// Opens a transport of this kind for one run.
    ///
    /// # Errors
    /// For `shm`: [`LinkError::Unavailable`] when the firmware runner binary is
    /// missing, or the process did not start and attach (options from the
    /// environment, [`ShmOptions::from_env`]). For the byte streams: the board binary
    /// or the port cannot be had ([`StreamOptions::from_env`]).
    pub fn open(&self) -> Result<Box<dyn Transport>, LinkError> {
        match self {
            TransportKind::InProc => Ok(Box::new(InProc::new())),
            TransportKind::Shm => Ok(Box::new(ShmTransport::spawn(&ShmOptions::from_env())?)),
            TransportKind::Stream(c) => Ok(Box::new(StreamTransport::open(
                c.clone(),
                &StreamOptions::from_env(),
            )?)),
        }
    }
}

impl TransportKind {
    /// What a study checks before its first run, so that a missing board fails at once
    /// with the transport's own message. For `shm` that is only that the firmware
    /// runner exists (no process is started: the first run's own handshake then checks
    /// that it speaks this protocol version and schema, with the same message a probe
    /// would give); byte streams open their board once and close it again.
    ///
    /// # Errors
    /// As [`TransportKind::open`].
    pub fn preflight(&self) -> Result<(), LinkError> {
        match self {
            TransportKind::InProc => Ok(()),
            TransportKind::Shm => {
                shm::find_firmware(ShmOptions::from_env().firmware.as_deref()).map(drop)
            }
            TransportKind::Stream(_) => self.open().map(drop),
        }
    }
}

impl fmt::Display for TransportKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            TransportKind::Stream(c) => c.fmt(f),
            other => f.write_str(other.name()),
        }
    }
}

impl std::str::FromStr for TransportKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "inproc" => Ok(TransportKind::InProc),
            "shm" => Ok(TransportKind::Shm),
            _ => match Carrier::parse(s) {
                Some(c) => c.map(TransportKind::Stream),
                None => Err(format!(
                    "unknown transport `{s}` (choose inproc, shm, pipe, pty or serial:PATH[@BAUD])"
                )),
            },
        }
    }
}

/// When a run counts as a success.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Goal {
    /// Every light of the sequence extinguished (ch. 6–7).
    #[default]
    FinalLight,
    /// The light sequence completed `laps` times (`--laps`): when the last light goes
    /// out, light 1 comes on again and the run goes on from the robot's place with
    /// the controller as it is (no reset, no new handshake). The tick limit applies
    /// to each lap ([`RunOptions::tick_limit`]); [`RunResult::laps`] records each.
    /// `Laps { laps: 1 }` runs exactly as [`Goal::FinalLight`].
    Laps {
        /// Laps to complete (≥ 1).
        laps: u32,
    },
    /// (Open-light worlds.) The robot has been within touching distance of light
    /// `light` for `ticks` consecutive ticks without a bump (see docs/EXPERIMENTS.md,
    /// the Meeden criterion).
    Dwell {
        /// Index of the light.
        light: usize,
        /// Consecutive ticks needed.
        ticks: u32,
    },
}

/// One run: what to run where.
#[derive(Clone, Debug)]
pub struct RunSpec {
    /// The world.
    pub world: World,
    /// The controller the board runs.
    pub controller: ControllerKind,
    /// Its configuration (sent in `Hello`).
    pub config: ControllerConfig,
    /// The controller's seed (sent in `Hello`).
    pub controller_seed: u64,
    /// The simulator's seed (sensor noise).
    pub sim_seed: u64,
    /// Identifies the run (sent in `Hello`).
    pub run_id: u64,
}

impl RunSpec {
    /// The `Hello` of this run.
    pub fn hello(&self) -> Hello {
        Hello::new(
            self.run_id,
            self.controller,
            self.config,
            self.controller_seed,
        )
    }
}

/// [`RunOptions::curve_bucket`] by default.
pub const DEFAULT_CURVE_BUCKET: u32 = 250;

/// How to run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunOptions {
    /// A run that has not met its goal after this many ticks fails. With
    /// [`Goal::Laps`]: per lap (a lap that takes longer fails the run).
    pub tick_limit: u32,
    /// When the goal is met: stop (true) or go on to the tick limit (false; learning
    /// curves over the whole budget).
    pub stop_on_success: bool,
    /// Keep the trajectory (tick, x, y, heading after every step, plus the start; at
    /// most [`record::MAX_TRAJECTORY_POINTS`], thinned evenly beyond).
    pub record_trajectory: bool,
    /// Keep the motor bits of every tick.
    pub record_motor: bool,
    /// Keep the per-tick signals, modules and verdicts ([`RunResult::signals`], …);
    /// without it a run keeps only its summaries, whose size does not grow per tick.
    pub record_ticks: bool,
    /// Ticks per bucket of the learning curves ([`RunResult::reward_curve`]).
    pub curve_bucket: u32,
    /// Download a checkpoint of the controller every this many ticks (`None`: never).
    pub checkpoint_every: Option<u32>,
    /// Restarts allowed per run after a lost or silent board.
    pub max_restarts: u32,
    /// The success criterion.
    pub goal: Goal,
}

impl Default for RunOptions {
    fn default() -> Self {
        RunOptions {
            tick_limit: 10_000,
            stop_on_success: true,
            record_trajectory: false,
            record_motor: false,
            record_ticks: false,
            curve_bucket: DEFAULT_CURVE_BUCKET,
            checkpoint_every: None,
            max_restarts: 3,
            goal: Goal::FinalLight,
        }
    }
}

/// One trajectory point: the pose at the start of tick `tick` (after `tick` steps).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TrajPoint {
    /// Ticks stepped.
    pub tick: u32,
    /// Pose.
    pub x: f64,
    /// Pose.
    pub y: f64,
    /// Heading in degrees (counter-clockwise from east).
    pub heading: f64,
}

/// One lap of the light sequence ([`Goal::Laps`]; a [`Goal::FinalLight`] run has one).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Lap {
    /// Ticks stepped when the lap began (0 for the first).
    pub start_tick: u32,
    /// The robot's pose when the lap began (the world's start pose for the first).
    pub start: Pose,
    /// Ticks stepped when its last light went out (`None`: not completed).
    pub end_tick: Option<u32>,
}

impl Lap {
    /// Ticks the lap took, if completed.
    pub fn ticks(&self) -> Option<u32> {
        self.end_tick.map(|e| e.saturating_sub(self.start_tick))
    }
}

/// A fault the driver recovered from.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FaultEvent {
    /// The tick whose exchange failed.
    pub tick: u32,
    /// What the transport said.
    pub error: String,
    /// The tick the run was rolled back to (the checkpoint's, or 0).
    pub restored_to: u32,
    /// Ticks replayed (`tick − restored_to`).
    pub replayed: u32,
}

/// What one run did.
#[derive(Clone, Debug, PartialEq)]
pub struct RunResult {
    /// Ticks stepped until the goal was met (success) or the run stopped.
    pub ticks: u32,
    /// Whether the goal was met.
    pub success: bool,
    /// The tick count at which the goal was met.
    pub success_tick: Option<u32>,
    /// Lights of the sequence extinguished.
    pub furthest_light: u32,
    /// `light_ticks[i]`: ticks stepped when light `i` went out.
    pub light_ticks: Vec<u32>,
    /// Ticks stepped in all (more than `ticks` when the run went on after success).
    pub ticks_run: u32,
    /// Ticks each module / expert drove, by module index (as long as the highest
    /// index reported + 1).
    pub module_ticks: Vec<u32>,
    /// Ticks on which each critic policy (touch, range, light) punished.
    pub punished_by: [u32; 3],
    /// Ticks per bucket of the curves.
    pub curve_bucket: u32,
    /// Rewards per bucket of `curve_bucket` ticks.
    pub reward_curve: Vec<u32>,
    /// Punishments per bucket of `curve_bucket` ticks.
    pub punish_curve: Vec<u32>,
    /// The reinforcement signal the learner used on each tick (−1, 0, +1); empty
    /// unless [`RunOptions::record_ticks`].
    pub signals: Vec<i8>,
    /// The module / expert that drove each tick (`u8::MAX`: none reported); empty
    /// unless [`RunOptions::record_ticks`].
    pub modules: Vec<u8>,
    /// The critic's three verdicts (touch, range, light; −1, 0, +1) on each tick;
    /// empty unless [`RunOptions::record_ticks`].
    pub verdicts: Vec<[i8; 3]>,
    /// Steps that bumped into a solid.
    pub bumps: u32,
    /// Per-tick motor bits, if recorded.
    pub motor: Option<Vec<u8>>,
    /// Trajectory, if recorded.
    pub trajectory: Option<Vec<TrajPoint>>,
    /// Faults recovered from, one per restart (a restart whose handshake or restore
    /// failed in turn is recorded with `replayed` 0).
    pub faults: Vec<FaultEvent>,
    /// Checkpoints downloaded.
    pub checkpoints: u32,
    /// The transport's name.
    pub transport: String,
    /// The `HelloAck` of the (last) handshake.
    pub ack: HelloAck,
    /// The final `Shutdown` was answered.
    pub clean_shutdown: bool,
    /// What a byte-stream link counted during this run (retries, CRC drops, resyncs,
    /// stale replies, injected faults); `None` on links that count nothing.
    pub link: Option<LinkStats>,
    /// The laps of the light sequence begun, in order (light-sequence goals; empty
    /// for [`Goal::Dwell`]): the completed ones, then the one the run stopped in, if
    /// any.
    pub laps: Vec<Lap>,
}

impl RunResult {
    /// Reward and punishment counts per bucket of `bucket` ticks: the run's own curves
    /// (a multiple of [`RunResult::curve_bucket`] joins them), else from the per-tick
    /// signals ([`RunOptions::record_ticks`]); empty when neither can give it.
    pub fn curve(&self, bucket: u32) -> (Vec<u32>, Vec<u32>) {
        let own = self.curve_bucket.max(1);
        if self.signals.is_empty() && bucket.max(1).is_multiple_of(own) {
            let k = (bucket.max(1) / own) as usize;
            let join = |c: &[u32]| c.chunks(k).map(|x| x.iter().sum()).collect();
            return (join(&self.reward_curve), join(&self.punish_curve));
        }
        let b = bucket.max(1) as usize;
        let n = self.signals.len().div_ceil(b);
        let mut rew = vec![0u32; n];
        let mut pun = vec![0u32; n];
        for (i, s) in self.signals.iter().enumerate() {
            match s {
                1 => rew[i / b] += 1,
                -1 => pun[i / b] += 1,
                _ => {}
            }
        }
        (rew, pun)
    }

    /// The trajectory as a [`crate::world::Trace`] (for drawing).
    pub fn trace(&self) -> Option<crate::world::Trace> {
        let t = self.trajectory.as_ref()?;
        let mut tr = crate::world::Trace::new();
        for p in t {
            tr.push(
                u64::from(p.tick),
                Pose {
                    x: p.x,
                    y: p.y,
                    heading_deg: p.heading,
                },
            );
        }
        Some(tr)
    }
}

/// Why a run could not be completed.
#[derive(Clone, Debug, PartialEq)]
pub enum DriverError {
    /// The transport failed (and could not be recovered).
    Link {
        /// The tick of the failed exchange (`None`: during the handshake or shutdown).
        tick: Option<u32>,
        /// What failed.
        error: LinkError,
    },
    /// The board's `HelloAck` does not match what was asked.
    Handshake(HandshakeError),
    /// The board's checkpoint size is not that of this host's firmware build.
    StateSize {
        /// The controller.
        controller: ControllerKind,
        /// Words the board reports.
        board: u32,
        /// Words this build's firmware has for it.
        host: u32,
    },
    /// The board refused a request.
    Refused {
        /// What was asked.
        request: &'static str,
        /// The tick (if a sensor frame).
        tick: Option<u32>,
        /// The board's fault.
        fault: Fault,
    },
    /// The board answered with the wrong kind of message.
    Unexpected {
        /// What was asked.
        request: &'static str,
        /// What came back.
        got: &'static str,
    },
    /// The motor command names another tick.
    TickMismatch {
        /// The tick sent.
        sent: u32,
        /// The tick in the reply.
        got: u32,
    },
    /// A checkpoint chunk came back malformed.
    Checkpoint(String),
    /// The board was lost more often than [`RunOptions::max_restarts`] allows.
    TooManyRestarts {
        /// Restarts made.
        restarts: u32,
        /// The last error.
        last: LinkError,
        /// The phase of the run in which the board was lost the last time (`the first
        /// Hello`, `tick 812`, `the restore after a restart`, …).
        phase: String,
    },
}

/// Describes a board's `Fault` in words.
pub fn describe_fault(f: &Fault) -> String {
    let detail = match f.code {
        FaultCode::VersionMismatch => format!(
            "the board speaks protocol version {}, this host {}",
            f.detail,
            protocol::PROTOCOL_VERSION
        ),
        FaultCode::SchemaMismatch => format!(
            "the board's schema is {:#010x}, this host's {:#010x}",
            f.detail,
            protocol::SCHEMA_ID
        ),
        FaultCode::Unsupported => match f.detail {
            1 => "critic range_threshold refused".to_string(),
            2 => "critic light_deadband refused".to_string(),
            3 => "eta_reward refused".to_string(),
            4 => "eta_punish refused".to_string(),
            5 => "init_weight refused".to_string(),
            6 => "momentum refused (the board supports 0 only)".to_string(),
            7 => "gamma refused".to_string(),
            d if d >= 0x100 => {
                let k = u8::try_from(d - 0x100).ok();
                let name = k
                    .and_then(|k| ControllerKind::ALL.get(usize::from(k)))
                    .map_or("an unknown kind", |k| k.name());
                format!("the board does not offer controller {name}")
            }
            d => format!("detail {d}"),
        },
        FaultCode::OutOfSequence => format!("out of sequence (board expected {})", f.detail),
        FaultCode::BadFrame if f.detail & firmware::control_loop::SHAPE_FAULT != 0 => {
            let d = f.detail;
            format!(
                "the sensor frame carries {} bump, {} range, {} light and {} extra readings, \
                 which the controller does not read (see `host-sim world check` and \
                 docs/CONTROLLERS.md)",
                (d >> 24) & 0x7F,
                (d >> 16) & 0xFF,
                (d >> 8) & 0xFF,
                d & 0xFF
            )
        }
        _ => format!("detail {}", f.detail),
    };
    format!("{} at tick {}: {detail}", f.code.name(), f.tick)
}

impl fmt::Display for DriverError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            DriverError::Link {
                tick: Some(t),
                error,
            } => write!(f, "link failed at tick {t}: {error}"),
            DriverError::Link { tick: None, error } => write!(f, "link failed: {error}"),
            DriverError::Handshake(e) => write!(f, "handshake refused: {e}"),
            DriverError::StateSize {
                controller,
                board,
                host,
            } => write!(
                f,
                "handshake refused: the board's {controller} has {board} state words, \
                 this host's firmware build has {host} (different firmware builds)"
            ),
            DriverError::Refused {
                request,
                tick,
                fault,
            } => {
                write!(f, "the board refused {request}")?;
                if let Some(t) = tick {
                    write!(f, " of tick {t}")?;
                }
                write!(f, ": {}", describe_fault(fault))
            }
            DriverError::Unexpected { request, got } => {
                write!(f, "the board answered {request} with {got}")
            }
            DriverError::TickMismatch { sent, got } => write!(
                f,
                "the motor command answering tick {sent} names tick {got}"
            ),
            DriverError::Checkpoint(e) => write!(f, "checkpoint: {e}"),
            DriverError::TooManyRestarts {
                restarts,
                last,
                phase,
            } => write!(
                f,
                "the board was lost again after {restarts} restarts (restart limit reached; \
                 phase: {phase}): {last}"
            ),
        }
    }
}

impl std::error::Error for DriverError {}

/// Performs the handshake: `Hello` → `HelloAck`, checked against the request (version,
/// schema, controller) and against this build's firmware (state size).
///
/// # Errors
/// [`DriverError::Refused`] with the board's reason, [`DriverError::Handshake`] naming
/// what differs, [`DriverError::StateSize`], or a link error.
pub fn handshake<T: Transport + ?Sized>(t: &mut T, hello: &Hello) -> Result<HelloAck, DriverError> {
    let reply = t
        .exchange(&Message::Hello(*hello))
        .map_err(|error| DriverError::Link { tick: None, error })?;
    let ack = match reply {
        Message::HelloAck(a) => a,
        Message::Fault(fault) => {
            return Err(DriverError::Refused {
                request: "Hello",
                tick: None,
                fault,
            });
        }
        other => {
            return Err(DriverError::Unexpected {
                request: "Hello",
                got: other.name(),
            });
        }
    };
    ack.check(Some(hello.controller))
        .map_err(DriverError::Handshake)?;
    if let Some(fp) = firmware::controllers::AnyController::footprint(hello.controller)
        && fp.state_words != ack.state_words
    {
        return Err(DriverError::StateSize {
            controller: hello.controller,
            board: ack.state_words,
            host: fp.state_words,
        });
    }
    Ok(ack)
}

/// Downloads the controller's whole state, chunk by chunk.
///
/// # Errors
/// A link error, a refusal, or chunks that do not fit together.
pub fn read_state<T: Transport + ?Sized>(
    t: &mut T,
    ack: &HelloAck,
) -> Result<Vec<StateChunk>, DriverError> {
    let mut chunks = Vec::with_capacity(usize::from(ack.state_chunks));
    let mut crc = None;
    for index in 0..ack.state_chunks {
        let reply = t
            .exchange(&Message::StateRead { index })
            .map_err(|error| DriverError::Link { tick: None, error })?;
        let c = match reply {
            Message::StateChunk(c) => c,
            Message::Fault(fault) => {
                return Err(DriverError::Refused {
                    request: "StateRead",
                    tick: None,
                    fault,
                });
            }
            other => {
                return Err(DriverError::Unexpected {
                    request: "StateRead",
                    got: other.name(),
                });
            }
        };
        if c.index != index || c.words != ack.state_words || c.validate().is_err() {
            return Err(DriverError::Checkpoint(format!(
                "chunk {index} came back as chunk {} of {} words",
                c.index, c.words
            )));
        }
        if *crc.get_or_insert(c.crc) != c.crc {
            return Err(DriverError::Checkpoint(format!(
                "chunk {index} carries another CRC than chunk 0"
            )));
        }
        chunks.push(c);
    }
    Ok(chunks)
}

/// Uploads a state read with [`read_state`].
///
/// # Errors
/// A link error or a refusal.
pub fn write_state<T: Transport + ?Sized>(
    t: &mut T,
    chunks: &[StateChunk],
) -> Result<(), DriverError> {
    for c in chunks {
        let reply = t
            .exchange(&Message::StateChunk(c.clone()))
            .map_err(|error| DriverError::Link { tick: None, error })?;
        match reply {
            Message::StateAck { index, .. } if index == c.index => {}
            Message::Fault(fault) => {
                return Err(DriverError::Refused {
                    request: "StateChunk",
                    tick: None,
                    fault,
                });
            }
            other => {
                return Err(DriverError::Unexpected {
                    request: "StateChunk",
                    got: other.name(),
                });
            }
        }
    }
    Ok(())
}

/// A checkpoint: the controller's state, the simulator and the driver's own state at
/// the start of tick `tick`.
#[derive(Clone, Debug)]
struct Checkpoint {
    tick: u32,
    sim: Sim,
    chunks: Vec<StateChunk>,
    rec: RecMark,
}

fn traj_point(sim: &Sim) -> TrajPoint {
    let p = sim.pose();
    TrajPoint {
        tick: u32::try_from(sim.tick()).unwrap_or(u32::MAX),
        x: p.x,
        y: p.y,
        heading: p.heading_deg,
    }
}

/// What a watcher sees of tick `tick`, just stepped with `motor` bits under the
/// critic's `signal`.
pub fn watch_sample(
    sim: &Sim,
    tick: u32,
    (motor, signal): (u8, i8),
    bumped: bool,
) -> protocol_shm::WatchSample {
    let p = sim.pose();
    protocol_shm::WatchSample {
        tick,
        x: p.x,
        y: p.y,
        heading_deg: p.heading_deg,
        motor,
        signal,
        lights: u32::try_from(sim.lights_extinguished()).unwrap_or(u32::MAX),
        bumped,
    }
}

/// One tick's exchange: the motor command for `frame`.
fn exchange_sensor<T: Transport + ?Sized>(
    t: &mut T,
    frame: protocol::SensorFrame,
) -> Result<Result<MotorCommand, DriverError>, LinkError> {
    let tick = frame.tick;
    let reply = t.exchange(&Message::Sensor(frame))?;
    Ok(match reply {
        Message::Motor(m) if m.tick == tick => Ok(m),
        Message::Motor(m) => Err(DriverError::TickMismatch {
            sent: tick,
            got: m.tick,
        }),
        Message::Fault(fault) => Err(DriverError::Refused {
            request: "Sensor",
            tick: Some(tick),
            fault,
        }),
        other => Err(DriverError::Unexpected {
            request: "Sensor",
            got: other.name(),
        }),
    })
}

/// One tick for a driver that steps by hand (the live viewer): sends `frame` and returns
/// the motor command answering it, checked exactly as [`run`] checks it (same tick, no
/// fault, a `Motor` reply).
///
/// # Errors
/// [`DriverError::Link`] (with the frame's tick), [`DriverError::TickMismatch`],
/// [`DriverError::Refused`] or [`DriverError::Unexpected`].
pub fn exchange_tick<T: Transport + ?Sized>(
    t: &mut T,
    frame: protocol::SensorFrame,
) -> Result<MotorCommand, DriverError> {
    let tick = frame.tick;
    exchange_sensor(t, frame).map_err(|error| DriverError::Link {
        tick: Some(tick),
        error,
    })?
}

/// Runs one closed-loop run over `transport` (see the module docs).
///
/// # Errors
/// [`DriverError`]: a refused or mismatched handshake, a reply out of protocol, or a
/// link failure that restarts could not recover.
pub fn run<T: Transport + ?Sized>(
    transport: &mut T,
    spec: &RunSpec,
    opts: &RunOptions,
) -> Result<RunResult, DriverError> {
    let link_at_start = transport.link_stats();
    let mut d = Driver::start(transport, spec, opts)?;
    while d.tick.saturating_sub(d.rec.lap_start()) < opts.tick_limit && !d.sim.is_done() {
        if d.checkpoint_due() {
            match d.take_checkpoint() {
                Ok(()) => {}
                Err(DriverError::Link { error, .. }) if error.is_recoverable() => {
                    let phase = format!("the checkpoint download at tick {}", d.tick);
                    d.recover(error, phase)?;
                    continue;
                }
                Err(e) => return Err(e),
            }
        }
        let motor = match d.exchange_tick() {
            Ok(m) => m,
            Err(Step::Recover(error)) => {
                let phase = format!("tick {}", d.tick);
                d.recover(error, phase)?;
                continue;
            }
            Err(Step::Fail(e)) => return Err(e),
        };
        let out = d.step_world(&motor);
        if d.goal_met(&out) && opts.stop_on_success {
            break;
        }
    }
    Ok(d.finish(link_at_start))
}

/// The run's first handshake. A board lost before or during it (a firmware that
/// exited before attaching, or during the first `Hello`) is restarted like one lost
/// later, within [`RunOptions::max_restarts`]; nothing of the run has happened yet, so
/// there is nothing to roll back. Returns the ack, the restarts made and their faults.
fn first_handshake<T: Transport + ?Sized>(
    transport: &mut T,
    hello: &Hello,
    opts: &RunOptions,
) -> Result<(HelloAck, u32, Vec<FaultEvent>), DriverError> {
    let mut restarts = 0u32;
    let mut faults = Vec::new();
    let mut last: Option<LinkError> = None;
    loop {
        if let Some(error) = last.take() {
            if restarts >= opts.max_restarts {
                return Err(DriverError::TooManyRestarts {
                    restarts,
                    last: error,
                    phase: "the first Hello (before tick 0)".into(),
                });
            }
            restarts += 1;
            faults.push(FaultEvent {
                tick: 0,
                error: error.to_string(),
                restored_to: 0,
                replayed: 0,
            });
            match transport.restart() {
                Ok(()) => {}
                Err(e) if e.is_recoverable() => {
                    last = Some(e);
                    continue;
                }
                Err(error) => return Err(DriverError::Link { tick: None, error }),
            }
        }
        match handshake(transport, hello) {
            Ok(a) => return Ok((a, restarts, faults)),
            Err(DriverError::Link { error, .. }) if error.is_recoverable() => last = Some(error),
            Err(e) => return Err(e),
        }
    }
}

/// How one tick's exchange went wrong.
enum Step {
    /// The board was lost or went silent: restart and roll back.
    Recover(LinkError),
    /// The run cannot go on.
    Fail(DriverError),
}

/// The state of one run in [`run`]: the link, the world, the record and the last
/// checkpoint; each tick is `checkpoint_due`/`take_checkpoint`, `exchange_tick`,
/// `step_world`, `goal_met`, and `recover` after a lost board.
struct Driver<'a, T: Transport + ?Sized> {
    transport: &'a mut T,
    spec: &'a RunSpec,
    opts: &'a RunOptions,
    hello: Hello,
    ack: HelloAck,
    sim: Sim,
    rec: Recorder,
    checkpoint: Option<Checkpoint>,
    checkpoints: u32,
    faults: Vec<FaultEvent>,
    restarts: u32,
    tick: u32,
}

impl<'a, T: Transport + ?Sized> Driver<'a, T> {
    /// The handshake and a fresh world.
    fn start(
        transport: &'a mut T,
        spec: &'a RunSpec,
        opts: &'a RunOptions,
    ) -> Result<Self, DriverError> {
        let hello = spec.hello();
        let (ack, restarts, faults) = first_handshake(transport, &hello, opts)?;
        let sim = Sim::new(&spec.world, spec.sim_seed);
        let mut rec = Recorder::new(
            opts.curve_bucket,
            opts.record_ticks,
            opts.record_motor,
            opts.record_trajectory,
        );
        rec.push_point(traj_point(&sim));
        if !matches!(opts.goal, Goal::Dwell { .. }) {
            rec.laps.push(Lap {
                start_tick: 0,
                start: sim.pose(),
                end_tick: None,
            });
        }
        Ok(Driver {
            transport,
            spec,
            opts,
            hello,
            ack,
            sim,
            rec,
            checkpoint: None,
            checkpoints: 0,
            faults,
            restarts,
            tick: 0,
        })
    }

    /// Whether a checkpoint is due at the start of this tick (and not taken yet).
    fn checkpoint_due(&self) -> bool {
        self.opts.checkpoint_every.is_some_and(|n| {
            n > 0
                && self.tick > 0
                && self.tick.is_multiple_of(n)
                && self.checkpoint.as_ref().is_none_or(|c| c.tick != self.tick)
        })
    }

    /// Downloads the controller's state and keeps it with the world and the record.
    fn take_checkpoint(&mut self) -> Result<(), DriverError> {
        let chunks = read_state(self.transport, &self.ack)?;
        self.checkpoint = Some(Checkpoint {
            tick: self.tick,
            sim: self.sim.clone(),
            chunks,
            rec: self.rec.mark(),
        });
        self.checkpoints += 1;
        Ok(())
    }

    /// This tick's sensor frame out, its motor command back.
    fn exchange_tick(&mut self) -> Result<MotorCommand, Step> {
        let frame = self.sim.sense().into_frame(self.tick);
        match exchange_sensor(self.transport, frame) {
            Ok(r) => r.map_err(Step::Fail),
            Err(error) if error.is_recoverable() => Err(Step::Recover(error)),
            Err(error) => Err(Step::Fail(DriverError::Link {
                tick: Some(self.tick),
                error,
            })),
        }
    }

    /// Records what the board reported and steps the world with its motor bits.
    fn step_world(&mut self, motor: &MotorCommand) -> StepOutcome {
        let tel = &motor.telemetry;
        let rec = &mut self.rec;
        let v = |i: usize| tel.reinforcement.get(i).map_or(0, |r| (*r).clamp(-1, 1));
        let out = self.sim.step(motor.motor);
        rec.push(&TickRecord {
            signal: tel.signal.clamp(-1, 1),
            module: tel.module.unwrap_or(u8::MAX),
            verdicts: [v(0), v(1), v(2)],
            motor: motor.motor,
            bumped: out.bumped,
        });
        self.tick += 1;
        rec.push_point(traj_point(&self.sim));
        if out.extinguished.is_some() {
            rec.light_ticks.push(self.tick);
        }
        self.transport.publish_tick(&watch_sample(
            &self.sim,
            self.tick,
            (motor.motor, motor.telemetry.signal),
            out.bumped,
        ));
        out
    }

    /// Whether the run's goal is met after this step; the first time, it is recorded.
    fn goal_met(&mut self, out: &StepOutcome) -> bool {
        let sim = &self.sim;
        let sequence_done = self.spec.world.task == Task::Sequence
            && sim.lights_extinguished() >= sim.light_count()
            && sim.light_count() > 0;
        let met = match self.opts.goal {
            Goal::FinalLight => {
                if sequence_done && out.extinguished.is_some() {
                    self.end_lap();
                }
                sequence_done
            }
            Goal::Laps { laps } => sequence_done && self.lap_done(out, laps),
            Goal::Dwell { light, ticks } => {
                let touch = self.spec.world.touch_distance();
                let near = self.spec.world.lights.get(light).is_some_and(|l| {
                    let p = sim.pose();
                    let (dx, dy) = (p.x - l.pos.x, p.y - l.pos.y);
                    (dx * dx + dy * dy).sqrt() <= touch
                });
                if near && !out.bumped {
                    self.rec.dwell += 1;
                } else {
                    self.rec.dwell = 0;
                }
                self.rec.dwell >= ticks.max(1)
            }
        };
        if met && self.rec.success_tick.is_none() {
            self.rec.success_tick = Some(self.tick);
            return true;
        }
        false
    }

    /// Records the end of the lap in progress (on the step its last light went out).
    fn end_lap(&mut self) {
        let tick = self.tick;
        if let Some(l) = self.rec.laps.last_mut()
            && l.end_tick.is_none()
        {
            l.end_tick = Some(tick);
        }
    }

    /// [`Goal::Laps`], with every light out: the lap ends; whether it was the last
    /// one, else the sequence starts again from here.
    fn lap_done(&mut self, out: &StepOutcome, laps: u32) -> bool {
        if out.extinguished.is_none() {
            // the sequence was over before this step (only after the goal was met)
            return true;
        }
        self.end_lap();
        let done = self
            .rec
            .laps
            .iter()
            .filter(|l| l.end_tick.is_some())
            .count();
        if done >= laps.max(1) as usize {
            return true;
        }
        if !self.sim.relight_sequence() {
            // the world's own max_ticks ended the run with this lap: laps are missing
            return false;
        }
        self.rec.laps.push(Lap {
            start_tick: self.tick,
            start: self.sim.pose(),
            end_tick: None,
        });
        false
    }

    /// Restarts the board, restores the last checkpoint (or starts over) and rolls the
    /// world and the record back to it.
    /// `phase` names where the board was lost (for the error if no restart is left).
    fn recover(&mut self, error: LinkError, phase: String) -> Result<(), DriverError> {
        let mut last = error;
        let mut phase = phase;
        loop {
            if self.restarts >= self.opts.max_restarts {
                return Err(DriverError::TooManyRestarts {
                    restarts: self.restarts,
                    last,
                    phase,
                });
            }
            self.restarts += 1;
            match self.restart_and_restore() {
                Ok(a) => {
                    self.ack = a;
                    self.roll_back(&last);
                    return Ok(());
                }
                Err((DriverError::Link { error, .. }, step)) if error.is_recoverable() => {
                    // This restart was spent too: record it (one fault per restart).
                    let restored_to = self.checkpoint.as_ref().map_or(0, |c| c.tick);
                    self.faults.push(FaultEvent {
                        tick: self.tick,
                        error: format!("{step} after a restart: {error}"),
                        restored_to,
                        replayed: 0,
                    });
                    last = error;
                    phase = format!("{step} after a restart at tick {}", self.tick);
                }
                Err((e, _)) => return Err(e),
            }
        }
    }

    /// A new board, the handshake, and the checkpoint written back; a failure names
    /// the step that failed.
    fn restart_and_restore(&mut self) -> Result<HelloAck, (DriverError, &'static str)> {
        self.transport
            .restart()
            .map_err(|error| (DriverError::Link { tick: None, error }, "the start"))?;
        let a = handshake(self.transport, &self.hello).map_err(|e| (e, "the Hello"))?;
        if let Some(c) = &self.checkpoint {
            write_state(self.transport, &c.chunks).map_err(|e| (e, "the restore"))?;
        }
        Ok(a)
    }

    /// Rolls the world and the record back to the checkpoint (or the start) and
    /// records the fault.
    fn roll_back(&mut self, error: &LinkError) {
        let restored_to = self.checkpoint.as_ref().map_or(0, |c| c.tick);
        self.faults.push(FaultEvent {
            tick: self.tick,
            error: error.to_string(),
            restored_to,
            replayed: self.tick.saturating_sub(restored_to),
        });
        match &self.checkpoint {
            Some(c) => {
                self.sim = c.sim.clone();
                self.rec.rollback(&c.rec);
            }
            None => {
                self.sim = Sim::new(&self.spec.world, self.spec.sim_seed);
                self.rec.rollback(&RecMark::start());
            }
        }
        self.tick = restored_to;
    }

    /// `Shutdown`, and the run's result.
    fn finish(self, link_at_start: Option<LinkStats>) -> RunResult {
        let clean_shutdown = matches!(
            self.transport.exchange(&Message::Shutdown),
            Ok(Message::Shutdown)
        );
        let link = match (self.transport.link_stats(), link_at_start) {
            (Some(now), Some(then)) => Some(now.since(&then)),
            (now, _) => now,
        };
        let mut rec = self.rec;
        rec.finish_trajectory(traj_point(&self.sim));
        let per_tick = rec.per_tick.unwrap_or_default();
        RunResult {
            ticks: rec.success_tick.unwrap_or(self.tick),
            success: rec.success_tick.is_some(),
            success_tick: rec.success_tick,
            furthest_light: u32::try_from(self.sim.lights_extinguished()).unwrap_or(u32::MAX),
            light_ticks: rec.light_ticks,
            ticks_run: rec.ticks,
            module_ticks: rec.module_ticks,
            punished_by: rec.punished_by,
            curve_bucket: rec.bucket,
            reward_curve: rec.reward,
            punish_curve: rec.punish,
            bumps: rec.bumps,
            signals: per_tick.signals,
            modules: per_tick.modules,
            verdicts: per_tick.verdicts,
            motor: rec.motor,
            trajectory: rec.trajectory,
            faults: self.faults,
            checkpoints: self.checkpoints,
            transport: self.transport.name().to_string(),
            ack: self.ack,
            clean_shutdown,
            link,
            laps: rec.laps,
        }
    }
}
