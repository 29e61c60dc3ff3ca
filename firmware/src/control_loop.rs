//! The board's control loop: decoded requests in, replies out, no I/O of its own.
//!
//! [`ControlLoop::handle`] answers one [`Message`]; [`ControlLoop::handle_frame`] does
//! the same on bytes (decode → handle → encode); [`ControlLoop::run`] is a board's main
//! loop over a [`Link`]. Nothing here panics or allocates on any input: every frame is
//! decoded by `protocol` (structurally valid after that), every sensor frame is turned
//! into validated [`Inputs`] before a controller sees it, every state word is validated
//! before it is stored.
//!
//! # States and messages (docs/CONTROLLERS.md "Control loop" has the full table)
//! - **Awaiting `Hello`** (after start and after `Shutdown`): requests other than
//!   `Hello` and `Shutdown` get `Fault{NotReady, detail: the request's variant index}`.
//! - `Hello` (any time): version and schema are checked (refused with
//!   `Fault{VersionMismatch | SchemaMismatch, detail: our value}`), the controller of
//!   `hello.controller` is built from `hello.config` and `hello.seed` (an unavailable
//!   kind: `Fault{WrongController, detail: its index}`; an unusable value:
//!   `Fault{Unsupported, detail: field code}`, see [`ConfigError::fault`]); reply
//!   `HelloAck{state_words, state_chunks}`. Expected tick: 0.
//! - `Sensor{tick}`: `tick` must be the controller's tick counter (else
//!   `Fault{OutOfSequence, tick, detail: expected}`, counted, not processed — except a
//!   repeat of the frame of the tick just stepped, identical to the bit, which is
//!   answered with that tick's cached `Motor` reply without stepping or learning again,
//!   so a host may re-send a request whose reply was lost); its counts
//!   must match the controller's [`SensorShape`] (else `Fault{BadFrame, detail:
//!   SHAPE_FAULT | packed counts}`, see [`packed_shape`], counted); values are sanitised
//!   (counted); reply `Motor{tick}`.
//! - `StateRead{index}` → `StateChunk` with the CRC of all state words.
//! - `StateChunk` (restore, chunks in any order): shape checked, words validated and
//!   written, each accepted chunk answered with `StateAck`; when every chunk of the
//!   state has arrived the CRC is verified. A chunk repeated after its restore
//!   completed (the state's CRC is the chunk's) is acknowledged without writing. Any refusal is `Fault{BadState, detail:
//!   chunk index}`. While a restore is incomplete or failed, `Sensor` is refused with
//!   `Fault{NotReady}` — the host retries the restore (or sends `Hello` / `Reset`).
//! - `Reset{seed}` → re-initialise with the run's configuration → `HelloAck`.
//! - `Shutdown` → reply `Shutdown`, back to awaiting `Hello`; [`ControlLoop::run`]
//!   returns.
//! - `HelloAck`, `Motor`, `StateAck` (board-to-host messages) →
//!   `Fault{OutOfSequence, detail: variant index}`; a `Fault` from the host is counted
//!   and not answered.

use core::fmt;

use protocol::{
    CHUNK_WORDS, ControllerKind, Crc32, DecodeError, Fault, FaultCode, Hello, HelloAck, MAX_FRAME,
    Message, MotorCommand, PROTOCOL_VERSION, SCHEMA_ID, SensorFrame, StateChunk, decode, encode,
    state_chunks,
};

use crate::controllers::{
    AnyController, ConfigError, Controller, CrillMlp, CrillModal, CrillSlp, CrillSlpFb, CrillSrn,
    DelayedEsrn, DelayedEsrn16, DelayedHybrid, DelayedNarx, DelayedSdm, InPlace, Inputs, Me,
    Meeden, MergeV1, MergeV2, SensorShape,
};
use crate::link::Link;
use crate::math::count_u32;

/// Most checkpoint chunks a restore can track (a 128-bit map): 4,096 words.
pub const MAX_CHUNKS: usize = 128;

/// [`CHUNK_WORDS`] as a word offset.
const CHUNK_WORDS_U32: u32 = count_u32(CHUNK_WORDS);

const _: () = {
    let footprint = AnyController::FOOTPRINT;
    let mut rest: &[_] = footprint;
    while let [f, tail @ ..] = rest {
        assert!(
            f.state_words as usize <= MAX_CHUNKS * CHUNK_WORDS,
            "a controller's state needs more chunks than a restore can track"
        );
        rest = tail;
    }
};

/// A controller the control loop can build from a `Hello`.
pub trait Build: Controller + Sized {
    /// Builds the controller of `kind`.
    ///
    /// # Errors
    /// [`ConfigError::KindNotAvailable`] if this type cannot be `kind`, or the first
    /// unusable configuration value.
    fn build(
        kind: ControllerKind,
        cfg: &protocol::ControllerConfig,
        seed: u64,
    ) -> Result<Self, ConfigError>;

    /// Builds the controller of `kind` into `slot` (what a `Hello` does): the same
    /// controller as [`Build::build`]. The default moves `build`'s result in; a type
    /// that can build in the storage `slot` already has overrides it (a board's stack
    /// then never holds a second controller).
    ///
    /// # Errors
    /// As [`Build::build`]; `slot` is then unchanged.
    fn build_into(
        slot: &mut Option<Self>,
        kind: ControllerKind,
        cfg: &protocol::ControllerConfig,
        seed: u64,
    ) -> Result<(), ConfigError> {
        *slot = Some(Self::build(kind, cfg, seed)?);
        Ok(())
    }
}

impl Build for AnyController {
    fn build(
        kind: ControllerKind,
        cfg: &protocol::ControllerConfig,
        seed: u64,
    ) -> Result<Self, ConfigError> {
        AnyController::new(kind, cfg, seed)
    }

    fn build_into(
        slot: &mut Option<Self>,
        kind: ControllerKind,
        cfg: &protocol::ControllerConfig,
        seed: u64,
    ) -> Result<(), ConfigError> {
        AnyController::build_into(slot, kind, cfg, seed)
    }
}

macro_rules! build_one {
    ($($ty:ty = $kind:expr;)+) => {
        $(impl Build for $ty {
            fn build(
                kind: ControllerKind,
                cfg: &protocol::ControllerConfig,
                seed: u64,
            ) -> Result<Self, ConfigError> {
                if kind == $kind {
                    <$ty>::new(cfg, seed)
                } else {
                    Err(ConfigError::KindNotAvailable(kind))
                }
            }

            /// In place: the configuration checked first, then [`InPlace::ZERO`]
            /// written into an empty slot and re-initialised there.
            fn build_into(
                slot: &mut Option<Self>,
                kind: ControllerKind,
                cfg: &protocol::ControllerConfig,
                seed: u64,
            ) -> Result<(), ConfigError> {
                if kind != $kind {
                    return Err(ConfigError::KindNotAvailable(kind));
                }
                <$ty as InPlace>::validate(cfg)?;
                if slot.is_none() {
                    *slot = Some(<$ty as InPlace>::ZERO);
                }
                match slot {
                    Some(c) => c.reinit(cfg, seed),
                    // Cannot happen: the slot was just filled.
                    None => Err(ConfigError::KindNotAvailable(kind)),
                }
            }
        })+
    };
}

build_one! {
    CrillMlp = ControllerKind::CrillMlp;
    CrillSrn = ControllerKind::CrillSrn;
    CrillSlpFb = ControllerKind::CrillSlpFb;
    CrillSlp = ControllerKind::CrillSlp;
    CrillModal = ControllerKind::CrillModal;
    Me = ControllerKind::Me;
    MergeV1 = ControllerKind::MergeV1;
    MergeV2 = ControllerKind::MergeV2;
    Meeden = ControllerKind::Meeden;
    DelayedEsrn = ControllerKind::DelayedEsrn;
    DelayedHybrid = ControllerKind::DelayedHybrid;
    DelayedSdm = ControllerKind::DelayedSdm;
    DelayedNarx = ControllerKind::DelayedNarx;
    DelayedEsrn16 = ControllerKind::DelayedEsrn16;
}

/// What the loop has counted since it was created (saturating).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Counters {
    /// Frames handled (decoded or not).
    pub frames: u32,
    /// Frames that did not decode (answered `Fault{BadFrame}`).
    pub rejected_frames: u32,
    /// Sensor frames whose counts did not match the controller (`Fault{BadFrame}`).
    pub bad_shapes: u32,
    /// Sensor frames with the wrong tick, or messages at the wrong time.
    pub out_of_sequence: u32,
    /// Sensor values that had to be sanitised (NaN, ±∞, out of `[0, 1]`).
    pub sanitised_values: u32,
    /// Ticks stepped.
    pub ticks: u32,
    /// State chunks refused, and restores whose CRC did not match.
    pub bad_state: u32,
    /// Handshakes refused (version, schema, configuration).
    pub refused_hellos: u32,
    /// Requests refused because no controller was ready.
    pub not_ready: u32,
    /// Faults received from the host.
    pub faults_received: u32,
    /// Repeated requests for the tick just stepped, answered from the cached reply
    /// without stepping or learning again (a host's retry over a lossy link).
    pub repeats: u32,
}

fn bump(c: &mut u32) {
    *c = c.saturating_add(1);
}

/// An in-progress restore.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Restore {
    /// The CRC every chunk of this restore carries.
    crc: u32,
    /// Chunks of the state.
    total: u16,
    /// Bit `i`: chunk `i` has been written.
    received: u128,
}

/// Why [`ControlLoop::handle_frame`] could not produce a reply frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FrameError {
    /// The reply buffer is smaller than [`MAX_FRAME`].
    ReplyBufferTooSmall {
        /// Its length.
        got: usize,
        /// [`MAX_FRAME`].
        needed: usize,
    },
}

impl fmt::Display for FrameError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            FrameError::ReplyBufferTooSmall { got, needed } => write!(
                f,
                "reply buffer of {got} bytes is too small; {needed} bytes always suffice"
            ),
        }
    }
}

impl core::error::Error for FrameError {}

/// Why [`ControlLoop::run`] returned.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Exit<E> {
    /// The host sent `Shutdown` (answered).
    Shutdown,
    /// The link failed.
    Link(E),
    /// No frame arrived for the configured number of consecutive receive timeouts
    /// ([`ControlLoop::set_idle_limit`]): the host is presumed gone.
    Idle {
        /// Consecutive timeouts.
        timeouts: u32,
    },
}

impl<E: fmt::Debug> fmt::Display for Exit<E> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Exit::Shutdown => f.write_str("shut down by the host"),
            Exit::Link(e) => write!(f, "link failed: {e:?}"),
            Exit::Idle { timeouts } => write!(
                f,
                "no frame from the host for {timeouts} consecutive receive timeouts; \
                 presuming the host gone"
            ),
        }
    }
}

/// The control loop (see the module docs). Generic over the controller type; the
/// default, [`AnyController`], builds any kind the host names.
#[derive(Debug, Clone)]
pub struct ControlLoop<C: Build = AnyController> {
    ctrl: Option<C>,
    hello: Option<Hello>,
    restore: Option<Restore>,
    /// False while a restore is incomplete or failed: the state is not a run's.
    state_ok: bool,
    last_tick: u32,
    counters: Counters,
    idle_limit: Option<u32>,
    /// Set when a `Shutdown` was answered (read and cleared by `run`).
    shutdown: bool,
    /// The reply to the last tick stepped and the digest of its sensor frame: a repeat
    /// of that frame is answered with it (exactly-once stepping over lossy links).
    replay: Option<(u32, MotorCommand)>,
}

impl<C: Build> Default for ControlLoop<C> {
    fn default() -> Self {
        Self::new()
    }
}

const TAG_SENSOR: u32 = 2;
const TAG_STATE_READ: u32 = 4;
const TAG_STATE_CHUNK: u32 = 5;
const TAG_RESET: u32 = 7;

/// [`decode`], out of line: the decoder's temporaries are off the stack again before
/// the request is handled.
#[inline(never)]
fn decode_request(frame: &[u8]) -> Result<Message, DecodeError> {
    decode(frame)
}

/// [`encode`] into `buf`, out of line (its temporaries live only while it runs);
/// `None` if the message does not fit (cannot happen with `MAX_FRAME` bytes).
#[inline(never)]
fn encode_reply(m: &Message, buf: &mut [u8]) -> Option<usize> {
    encode(m, buf).ok()
}

fn fault(code: FaultCode, tick: u32, detail: u32) -> Message {
    Message::Fault(Fault::new(code, tick, detail))
}

/// CRC-32 of everything in a sensor frame (tick, counts, every value's bits): what
/// identifies a repeated request as the same frame.
fn sensor_digest(f: &SensorFrame) -> u32 {
    let mut c = Crc32::new();
    c.update_word(f.tick);
    for (n, len) in (0u8..).zip([f.bump.len(), f.range.len(), f.light.len(), f.extra.len()]) {
        // Exact: a length is at most its Vec's capacity, at most `MAX_RANGE` = 12.
        #[allow(clippy::cast_possible_truncation)]
        let len = len as u8;
        c.update(&[n, len]);
    }
    for b in &f.bump {
        c.update_byte(u8::from(*b));
    }
    for v in f.range.iter().chain(&f.light).chain(&f.extra) {
        c.update_word(v.to_bits());
    }
    c.finish()
}

/// Marker bit of a `BadFrame` detail that reports wrong sensor counts (bit 31; decode
/// errors use 1..=10).
pub const SHAPE_FAULT: u32 = 1 << 31;

/// The counts of a sensor frame, packed `bump << 24 | range << 16 | light << 8 | extra`
/// (bump masked to 7 bits, so [`SHAPE_FAULT`] stays free).
pub fn packed_shape(s: SensorShape) -> u32 {
    u32::from(s.bump & 0x7F) << 24
        | u32::from(s.range) << 16
        | u32::from(s.light) << 8
        | u32::from(s.extra)
}

impl<C: Build> ControlLoop<C> {
    /// A loop awaiting `Hello`, with no controller yet.
    pub const fn new() -> Self {
        ControlLoop {
            ctrl: None,
            hello: None,
            restore: None,
            state_ok: true,
            last_tick: 0,
            counters: Counters {
                frames: 0,
                rejected_frames: 0,
                bad_shapes: 0,
                out_of_sequence: 0,
                sanitised_values: 0,
                ticks: 0,
                bad_state: 0,
                refused_hellos: 0,
                not_ready: 0,
                faults_received: 0,
                repeats: 0,
            },
            idle_limit: None,
            shutdown: false,
            replay: None,
        }
    }

    /// After `limit` consecutive receive timeouts [`ControlLoop::run`] returns
    /// [`Exit::Idle`] (`None`, the default: wait forever).
    pub fn set_idle_limit(&mut self, limit: Option<u32>) {
        self.idle_limit = limit;
    }

    /// The counters.
    pub fn counters(&self) -> &Counters {
        &self.counters
    }

    /// The controller, once a `Hello` was accepted.
    pub fn controller(&self) -> Option<&C> {
        self.ctrl.as_ref()
    }

    /// The accepted `Hello` of the current run.
    pub fn hello(&self) -> Option<&Hello> {
        self.hello.as_ref()
    }

    /// Whether sensor frames are served (a controller exists and no restore is
    /// incomplete or failed).
    pub fn is_running(&self) -> bool {
        self.ctrl.is_some() && self.state_ok
    }

    /// The tick the next `Sensor` frame must carry, once running.
    pub fn expected_tick(&self) -> Option<u32> {
        self.ctrl.as_ref().map(|c| c.ticks())
    }

    fn ack(c: &C) -> Message {
        let words = c.state_words();
        // The const assertion above bounds every state far below u16::MAX chunks.
        let chunks = state_chunks(words).unwrap_or(u16::MAX);
        Message::HelloAck(HelloAck::new(c.kind(), words, chunks))
    }

    #[inline(never)]
    fn on_hello(&mut self, h: &Hello) -> Message {
        if h.version != PROTOCOL_VERSION {
            bump(&mut self.counters.refused_hellos);
            return fault(FaultCode::VersionMismatch, 0, u32::from(PROTOCOL_VERSION));
        }
        if h.schema != SCHEMA_ID {
            bump(&mut self.counters.refused_hellos);
            return fault(FaultCode::SchemaMismatch, 0, SCHEMA_ID);
        }
        match C::build_into(&mut self.ctrl, h.controller, &h.config, h.seed) {
            Ok(()) => {
                self.hello = Some(*h);
                self.restore = None;
                self.replay = None;
                self.state_ok = true;
                self.last_tick = 0;
                match &self.ctrl {
                    Some(c) => Self::ack(c),
                    // Cannot happen: `build_into` succeeded, so the slot holds it.
                    None => fault(FaultCode::NotReady, 0, 0),
                }
            }
            Err(e) => {
                bump(&mut self.counters.refused_hellos);
                let (code, detail) = e.fault();
                fault(code, 0, detail)
            }
        }
    }

    #[inline(never)]
    fn on_sensor(&mut self, f: &SensorFrame) -> Message {
        let Some(ctrl) = self.ctrl.as_mut() else {
            bump(&mut self.counters.not_ready);
            return fault(FaultCode::NotReady, f.tick, TAG_SENSOR);
        };
        if !self.state_ok {
            bump(&mut self.counters.not_ready);
            return fault(FaultCode::NotReady, f.tick, TAG_SENSOR);
        }
        let expected = ctrl.ticks();
        if f.tick != expected {
            if let Some((digest, reply)) = &self.replay
                && reply.tick == f.tick
                && *digest == sensor_digest(f)
            {
                bump(&mut self.counters.repeats);
                return Message::Motor(reply.clone());
            }
            bump(&mut self.counters.out_of_sequence);
            return fault(FaultCode::OutOfSequence, f.tick, expected);
        }
        // Matched by reference: the inputs are not moved (copied) out of the result.
        let shaped = Inputs::from_frame(f, ctrl.sensor_shape());
        let inputs = match &shaped {
            Ok((inputs, changed)) => {
                self.counters.sanitised_values =
                    self.counters.sanitised_values.saturating_add(*changed);
                inputs
            }
            Err(e) => {
                bump(&mut self.counters.bad_shapes);
                return fault(
                    FaultCode::BadFrame,
                    f.tick,
                    SHAPE_FAULT | packed_shape(e.got),
                );
            }
        };
        let step = ctrl.step(inputs);
        self.last_tick = f.tick;
        bump(&mut self.counters.ticks);
        // The reply is built twice from `step` (cached, and straight into the return
        // place) rather than built once and copied.
        self.replay = Some((
            sensor_digest(f),
            MotorCommand {
                tick: f.tick,
                motor: step.motor,
                telemetry: step.telemetry.clone(),
            },
        ));
        Message::Motor(MotorCommand {
            tick: f.tick,
            motor: step.motor,
            telemetry: step.telemetry,
        })
    }

    #[inline(never)]
    fn on_state_read(&mut self, index: u16) -> Message {
        let Some(ctrl) = self.ctrl.as_ref() else {
            bump(&mut self.counters.not_ready);
            return fault(FaultCode::NotReady, self.last_tick, TAG_STATE_READ);
        };
        let words = ctrl.state_words();
        let total = state_chunks(words).unwrap_or(u16::MAX);
        if index >= total {
            bump(&mut self.counters.bad_state);
            return fault(FaultCode::BadState, self.last_tick, u32::from(index));
        }
        let mut buf = [0u32; CHUNK_WORDS];
        let start = u32::from(index) * CHUNK_WORDS_U32;
        let n = ctrl.read_words(start, &mut buf);
        let mut data = heapless::Vec::new();
        for w in buf.iter().take(n) {
            // Cannot fail: n ≤ CHUNK_WORDS, the capacity.
            let _ = data.push(*w);
        }
        Message::StateChunk(StateChunk {
            index,
            total,
            words,
            data,
            crc: ctrl.state_crc(),
        })
    }

    /// Whether the state's words at `c`'s place are `c`'s words.
    fn holds(ctrl: &C, c: &StateChunk) -> bool {
        let mut cur = [0u32; CHUNK_WORDS];
        let n = ctrl.read_words(u32::from(c.index) * CHUNK_WORDS_U32, &mut cur);
        cur.get(..n) == Some(c.data.as_slice())
    }

    #[inline(never)]
    fn on_state_chunk(&mut self, c: &StateChunk) -> Message {
        let Some(ctrl) = self.ctrl.as_mut() else {
            bump(&mut self.counters.not_ready);
            return fault(FaultCode::NotReady, self.last_tick, TAG_STATE_CHUNK);
        };
        let words = ctrl.state_words();
        if c.validate_for(words).is_err() || usize::from(c.total) > MAX_CHUNKS {
            bump(&mut self.counters.bad_state);
            return fault(FaultCode::BadState, self.last_tick, u32::from(c.index));
        }
        if self.restore.is_none()
            && self.state_ok
            && ctrl.state_crc() == c.crc
            && Self::holds(ctrl, c)
        {
            // A repeat of a chunk of the restore that just completed (a retry over a
            // lossy link): the state already is that checkpoint, word for word;
            // writing the chunk again would start a new, incomplete restore.
            bump(&mut self.counters.repeats);
            return Message::StateAck {
                index: c.index,
                total: c.total,
            };
        }
        let mut r = match self.restore {
            Some(r) if r.crc == c.crc && r.total == c.total => r,
            _ => Restore {
                crc: c.crc,
                total: c.total,
                received: 0,
            },
        };
        // From here on the state is a mix until the restore completes.
        self.state_ok = false;
        self.replay = None;
        let start = u32::from(c.index) * CHUNK_WORDS_U32;
        if ctrl.write_words(start, &c.data).is_err() {
            bump(&mut self.counters.bad_state);
            self.restore = None;
            return fault(FaultCode::BadState, self.last_tick, u32::from(c.index));
        }
        r.received |= 1u128 << (u32::from(c.index) % 128);
        let all = if usize::from(r.total) >= MAX_CHUNKS {
            u128::MAX
        } else {
            (1u128 << r.total) - 1
        };
        if r.received == all {
            self.restore = None;
            if ctrl.state_crc() != r.crc {
                bump(&mut self.counters.bad_state);
                return fault(FaultCode::BadState, self.last_tick, u32::from(c.index));
            }
            self.state_ok = true;
            self.last_tick = ctrl.ticks().saturating_sub(1);
        } else {
            self.restore = Some(r);
        }
        Message::StateAck {
            index: c.index,
            total: c.total,
        }
    }

    #[inline(never)]
    fn on_reset(&mut self, seed: u64) -> Message {
        let (Some(ctrl), Some(h)) = (self.ctrl.as_mut(), self.hello.as_mut()) else {
            bump(&mut self.counters.not_ready);
            return fault(FaultCode::NotReady, self.last_tick, TAG_RESET);
        };
        match ctrl.init(&h.config, seed) {
            Ok(()) => {
                h.seed = seed;
                self.restore = None;
                self.replay = None;
                self.state_ok = true;
                self.last_tick = 0;
                Self::ack(ctrl)
            }
            // Cannot happen: the configuration was accepted at the handshake.
            Err(e) => {
                let (code, detail) = e.fault();
                fault(code, self.last_tick, detail)
            }
        }
    }

    /// Answers one request (see the module docs). `None`: no reply is due (a `Fault`
    /// from the host).
    pub fn handle(&mut self, request: &Message) -> Option<Message> {
        bump(&mut self.counters.frames);
        self.dispatch(request)
    }

    fn dispatch(&mut self, request: &Message) -> Option<Message> {
        // Each handler's reply is returned straight into the caller's `Option` (no
        // copy through a temporary).
        match request {
            Message::Hello(h) => Some(self.on_hello(h)),
            Message::Sensor(f) => Some(self.on_sensor(f)),
            Message::StateRead { index } => Some(self.on_state_read(*index)),
            Message::StateChunk(c) => Some(self.on_state_chunk(c)),
            Message::Reset { seed } => Some(self.on_reset(*seed)),
            Message::Shutdown => {
                self.ctrl = None;
                self.hello = None;
                self.restore = None;
                self.replay = None;
                self.state_ok = true;
                self.shutdown = true;
                Some(Message::Shutdown)
            }
            Message::Fault(_) => {
                bump(&mut self.counters.faults_received);
                None
            }
            Message::HelloAck(_) | Message::Motor(_) | Message::StateAck { .. } => {
                bump(&mut self.counters.out_of_sequence);
                Some(fault(
                    FaultCode::OutOfSequence,
                    self.last_tick,
                    u32::from(request.tag()),
                ))
            }
        }
    }

    /// Decodes `frame`, handles it, encodes the reply into `reply`. A frame that does
    /// not decode is counted and answered with `Fault{BadFrame, detail:
    /// DecodeError::fault_detail}`. `Ok(None)`: no reply is due.
    ///
    /// # Errors
    /// [`FrameError::ReplyBufferTooSmall`] if `reply` is shorter than [`MAX_FRAME`]
    /// (checked first; the frame is then not handled).
    pub fn handle_frame(
        &mut self,
        frame: &[u8],
        reply: &mut [u8],
    ) -> Result<Option<usize>, FrameError> {
        if reply.len() < MAX_FRAME {
            return Err(FrameError::ReplyBufferTooSmall {
                got: reply.len(),
                needed: MAX_FRAME,
            });
        }
        match self.answer_frame(frame) {
            // `reply` holds MAX_FRAME bytes, which fits every message.
            Some(m) => Ok(encode(&m, reply).ok()),
            None => Ok(None),
        }
    }

    /// Decodes `frame` and answers it: [`ControlLoop::handle_frame`] before encoding.
    fn answer_frame(&mut self, frame: &[u8]) -> Option<Message> {
        bump(&mut self.counters.frames);
        // Matched by reference: the request is not moved (copied) out of the result.
        match &decode_request(frame) {
            Ok(msg) => self.dispatch(msg),
            Err(e) => {
                bump(&mut self.counters.rejected_frames);
                Some(Message::Fault(DecodeError::fault(e, self.last_tick)))
            }
        }
    }

    /// What [`ControlLoop::run`] does with a received frame: answers the request in
    /// `buf[..n]` and encodes the reply into `buf` (the request is decoded into a
    /// `Message` first, which owns its data). `None`: no reply is due. Out of line:
    /// the request and the reply live in this frame only, not in the caller's.
    ///
    /// `n > MAX_FRAME` is a frame the link could not fit into `buf` (its bytes are
    /// gone): counted as rejected and answered `Fault{BadFrame, detail: 2}` (`TooLong`),
    /// exactly as a frame of that length handed to [`ControlLoop::handle_frame`] is.
    #[inline(never)]
    fn serve_frame(&mut self, buf: &mut [u8; MAX_FRAME], n: usize) -> Option<usize> {
        let answer = match buf.get(..n) {
            Some(frame) => self.answer_frame(frame),
            None => {
                bump(&mut self.counters.frames);
                bump(&mut self.counters.rejected_frames);
                let e = DecodeError::TooLong {
                    len: n,
                    max: MAX_FRAME,
                };
                Some(Message::Fault(e.fault(self.last_tick)))
            }
        };
        // `buf` holds MAX_FRAME bytes, which fits every message.
        match &answer {
            Some(m) => encode_reply(m, buf),
            None => None,
        }
    }

    /// A board's main loop: receive a frame, handle it, send the reply, until the host
    /// sends `Shutdown` (answered, then [`Exit::Shutdown`]), the link fails
    /// ([`Exit::Link`]) or the idle limit is reached ([`Exit::Idle`]). Receive
    /// timeouts (`Ok(None)`) are otherwise ignored.
    pub fn run<L: Link>(&mut self, link: &mut L) -> Exit<L::Error> {
        // One buffer for the request and the reply: the request is decoded into a
        // `Message` (which owns its data) before the reply is encoded.
        let mut buf = [0u8; MAX_FRAME];
        let mut idle = 0u32;
        loop {
            let n = match link.recv(&mut buf) {
                Ok(Some(n)) => n,
                Ok(None) => {
                    idle = idle.saturating_add(1);
                    if let Some(limit) = self.idle_limit
                        && idle >= limit
                    {
                        return Exit::Idle { timeouts: idle };
                    }
                    continue;
                }
                Err(e) => return Exit::Link(e),
            };
            idle = 0;
            self.shutdown = false;
            if let Some(len) = self.serve_frame(&mut buf, n)
                && let Err(e) = link.send(buf.get(..len).unwrap_or(&buf))
            {
                return Exit::Link(e);
            }
            if self.shutdown {
                self.shutdown = false;
                return Exit::Shutdown;
            }
        }
    }
}
