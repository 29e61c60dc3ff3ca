//! [`StreamTransport`]: a board on a byte stream — the freestanding firmware image (or
//! the `firmware` runner in `--stdio` mode) over a pipe, the runner over a
//! pseudo-terminal pair, or a real board on a serial port.
//!
//! Every frame is `COBS(postcard ‖ crc32) ‖ 0x00` (docs/PROTOCOL.md §7), so a frame
//! damaged on the way fails its CRC and is dropped by whichever side receives it.
//!
//! # Exactly-once lockstep over a lossy link
//! [`Transport::exchange`] sends the request and waits for *its* reply: a reply that
//! answers another request (a duplicate, or the late answer to a request re-sent) is
//! counted as stale and skipped ([`answers`] says which reply answers which request).
//! When no reply has come by the deadline ([`StreamOptions::first_deadline`] plus the
//! frames' wire time at the emulated baud rate, doubling per attempt up to
//! [`StreamOptions::max_deadline`]) the same bytes are sent again. The board answers a
//! repeated `Sensor` of the tick it has just stepped from its cached reply without
//! stepping or learning twice, a repeated `StateChunk` of a completed restore without
//! writing, and every other request is idempotent, so the run is the lossless run, bit
//! for bit, whatever was lost, flipped or duplicated. After
//! [`StreamOptions::give_up_after`] without the reply the board counts as hung
//! ([`LinkError::Timeout`]); a board process that exits is [`LinkError::PeerLost`].
//! Both let the driver restart it ([`Transport::restart`]) and restore its last
//! checkpoint, as on shared memory.
//!
//! # Emulated UART timing
//! With [`StreamOptions::baud`] every frame takes its wire time (10 bit times per byte:
//! 8N1) before the other side sees it, in both directions, so hardware-in-the-loop timing
//! on a PC matches a real UART at that rate. A real serial port
//! ([`Carrier::Serial`]) runs at its own rate and is not paced.
//!
//! # Fault injection
//! [`StreamOptions::faults`] ([`LinkFaults`]) damages the bytes on the host side, both
//! ways, with a seeded generator: bit flips at a bit error rate, dropped bytes and
//! duplicated frames. [`LinkStats`] counts what was injected and what the transport
//! did about it (retries, CRC drops, resyncs, stale replies); the run's JSON carries
//! them.

use std::collections::VecDeque;
use std::fmt;
use std::io::{Read, Write};
use std::os::fd::{AsRawFd, RawFd};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

use protocol::{DecodeError, DefaultFrameReader, FaultCode, MAX_COBS_FRAME, Message};
use serde::{Deserialize, Serialize};
use serialport::{SerialPort, TTYPort};

use super::faults::SplitMix;
use super::shm::stop_requested;
use super::{LinkError, Transport};

/// File name of the freestanding image (`cargo build --profile image -p firmware-image`).
pub const IMAGE_BIN: &str = "firmware-image";
/// Environment variable naming the board binary of `--transport pipe` (overrides the
/// search).
pub const BOARD_ENV: &str = "CRILL_BOARD";
/// The default baud rate of `serial:PATH` without `@BAUD`.
pub const DEFAULT_SERIAL_BAUD: u32 = 115_200;

/// What carries the bytes.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum Carrier {
    /// A board process spawned with its stdin and stdout as the UART: the freestanding
    /// image, else the `firmware` runner in `--stdio` mode ([`find_board`]).
    Pipe,
    /// The `firmware` runner in `--serial` mode on the slave end of a pseudo-terminal
    /// pair whose master end is ours.
    Pty,
    /// A real board on a serial port.
    Serial {
        /// The port (`/dev/ttyUSB0`, `/dev/ttyACM0`, …).
        path: PathBuf,
        /// Its baud rate.
        baud: u32,
    },
}

impl fmt::Display for Carrier {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Carrier::Pipe => f.write_str("pipe"),
            Carrier::Pty => f.write_str("pty"),
            Carrier::Serial { path, baud } => write!(f, "serial:{}@{baud}", path.display()),
        }
    }
}

impl Carrier {
    /// Parses `pipe`, `pty`, `serial:PATH` or `serial:PATH@BAUD`; `None` for anything
    /// else, `Some(Err)` for a malformed serial spec.
    pub fn parse(s: &str) -> Option<Result<Carrier, String>> {
        match s {
            "pipe" => Some(Ok(Carrier::Pipe)),
            "pty" => Some(Ok(Carrier::Pty)),
            _ => {
                let spec = s.strip_prefix("serial:")?;
                let (path, baud) = match spec.rsplit_once('@') {
                    Some((p, b)) => match b.parse::<u32>() {
                        Ok(b) if b > 0 => (p, b),
                        _ => {
                            return Some(Err(format!(
                                "`{s}`: the baud rate after `@` must be a positive whole number"
                            )));
                        }
                    },
                    None => (spec, DEFAULT_SERIAL_BAUD),
                };
                if path.is_empty() {
                    return Some(Err(format!(
                        "`{s}`: name the port, e.g. serial:/dev/ttyUSB0"
                    )));
                }
                Some(Ok(Carrier::Serial {
                    path: PathBuf::from(path),
                    baud,
                }))
            }
        }
    }
}

/// A lossy link: what [`StreamOptions::faults`] does to the bytes, both ways.
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize, Deserialize)]
pub struct LinkFaults {
    /// Bit error rate: each bit of each byte is flipped with this probability.
    pub ber: f64,
    /// Each byte is lost with this probability.
    pub drop: f64,
    /// Each frame is delivered twice with this probability.
    pub dup: f64,
    /// Seed of the fault generator.
    pub seed: u64,
}

impl LinkFaults {
    /// The error model the issue tracker's acceptance test names: bit error rate 1e-4,
    /// one byte in 10⁴ lost, one frame in 100 duplicated.
    pub const LOSSY: LinkFaults = LinkFaults {
        ber: 1e-4,
        drop: 1e-4,
        dup: 0.01,
        seed: 1,
    };
}

impl std::str::FromStr for LinkFaults {
    type Err = String;

    /// `lossy` ([`LinkFaults::LOSSY`]) or `key=value` pairs separated by commas:
    /// `ber=1e-4,drop=1e-4,dup=0.01,seed=7` (missing keys are 0, seed 1).
    fn from_str(s: &str) -> Result<Self, String> {
        if s == "lossy" {
            return Ok(LinkFaults::LOSSY);
        }
        let mut f = LinkFaults {
            seed: 1,
            ..LinkFaults::default()
        };
        for part in s.split(',').filter(|p| !p.is_empty()) {
            let (k, v) = part
                .split_once('=')
                .ok_or_else(|| format!("link faults: `{part}` is not key=value"))?;
            let prob = |v: &str| -> Result<f64, String> {
                match v.parse::<f64>() {
                    Ok(p) if (0.0..=1.0).contains(&p) => Ok(p),
                    _ => Err(format!(
                        "link faults: {k}={v} must be a probability in [0, 1]"
                    )),
                }
            };
            match k {
                "ber" => f.ber = prob(v)?,
                "drop" => f.drop = prob(v)?,
                "dup" => f.dup = prob(v)?,
                "seed" => {
                    f.seed = v
                        .parse()
                        .map_err(|_| format!("link faults: seed={v} must be a whole number"))?;
                }
                _ => {
                    return Err(format!(
                        "link faults: unknown key `{k}` (known: ber, drop, dup, seed; or `lossy`)"
                    ));
                }
            }
        }
        Ok(f)
    }
}

/// What a [`StreamTransport`] counted (cumulative over its life; a run's share is
/// [`LinkStats::since`] its start).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct LinkStats {
    /// Requests exchanged.
    pub requests: u64,
    /// Requests sent again after their reply deadline passed.
    pub retries: u64,
    /// Frames from the board dropped for a CRC mismatch.
    pub crc_drops: u64,
    /// Frames from the board dropped as malformed COBS, or whose verified bytes were no
    /// message.
    pub bad_frames: u64,
    /// Over-long frames from the board skipped to the next delimiter (resynchronised).
    pub resyncs: u64,
    /// Replies that answered an earlier request (duplicates, late answers), skipped.
    pub stale_replies: u64,
    /// Bytes written to the board (after injection).
    pub bytes_out: u64,
    /// Bytes read from the board (before injection).
    pub bytes_in: u64,
    /// Injected: bits flipped.
    pub flipped_bits: u64,
    /// Injected: bytes dropped.
    pub dropped_bytes: u64,
    /// Injected: frames duplicated.
    pub duplicated_frames: u64,
    /// Frames on the board's reply service from another publisher than the board (a
    /// second process publishing there), dropped by the shared-memory link.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub foreign_frames: u64,
    /// The process id of the last such publisher, when known.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub foreign_pid: Option<u32>,
    /// Frames from the board itself that answered no request (undecodable, or a
    /// request kind such as `Sensor` or `Hello`), skipped while waiting for the reply.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub stray_frames: u64,
}

fn is_zero(n: &u64) -> bool {
    *n == 0
}

impl LinkStats {
    /// What was counted after `earlier` (a snapshot of the same transport).
    pub fn since(&self, earlier: &LinkStats) -> LinkStats {
        LinkStats {
            requests: self.requests.saturating_sub(earlier.requests),
            retries: self.retries.saturating_sub(earlier.retries),
            crc_drops: self.crc_drops.saturating_sub(earlier.crc_drops),
            bad_frames: self.bad_frames.saturating_sub(earlier.bad_frames),
            resyncs: self.resyncs.saturating_sub(earlier.resyncs),
            stale_replies: self.stale_replies.saturating_sub(earlier.stale_replies),
            bytes_out: self.bytes_out.saturating_sub(earlier.bytes_out),
            bytes_in: self.bytes_in.saturating_sub(earlier.bytes_in),
            flipped_bits: self.flipped_bits.saturating_sub(earlier.flipped_bits),
            dropped_bytes: self.dropped_bytes.saturating_sub(earlier.dropped_bytes),
            duplicated_frames: self
                .duplicated_frames
                .saturating_sub(earlier.duplicated_frames),
            foreign_frames: self.foreign_frames.saturating_sub(earlier.foreign_frames),
            foreign_pid: self.foreign_pid,
            stray_frames: self.stray_frames.saturating_sub(earlier.stray_frames),
        }
    }

    /// Adds `other` (runs of several transports).
    pub fn add(&mut self, other: &LinkStats) {
        self.requests += other.requests;
        self.retries += other.retries;
        self.crc_drops += other.crc_drops;
        self.bad_frames += other.bad_frames;
        self.resyncs += other.resyncs;
        self.stale_replies += other.stale_replies;
        self.bytes_out += other.bytes_out;
        self.bytes_in += other.bytes_in;
        self.flipped_bits += other.flipped_bits;
        self.dropped_bytes += other.dropped_bytes;
        self.duplicated_frames += other.duplicated_frames;
        self.foreign_frames += other.foreign_frames;
        self.foreign_pid = other.foreign_pid.or(self.foreign_pid);
        self.stray_frames += other.stray_frames;
    }

    /// Who misbehaved on this link, in words (`None`: nobody): frames injected by
    /// another publisher, and frames of the board that answered no request.
    pub fn misbehaviour(&self) -> Option<String> {
        let mut parts = Vec::new();
        if self.foreign_frames > 0 {
            let pid = self
                .foreign_pid
                .map_or_else(String::new, |p| format!(" (pid {p})"));
            parts.push(format!(
                "{} frames injected by another publisher{pid} were skipped",
                self.foreign_frames
            ));
        }
        if self.stray_frames > 0 {
            parts.push(format!(
                "the board sent {} frames that answered no request (skipped)",
                self.stray_frames
            ));
        }
        (!parts.is_empty()).then(|| parts.join("; "))
    }
}

/// How a [`StreamTransport`] runs.
#[derive(Clone, Debug, PartialEq)]
pub struct StreamOptions {
    /// The board binary of a pipe (`None`: [`find_board`]).
    pub board: Option<PathBuf>,
    /// The `firmware` runner a pty starts in `--serial` mode (`None`:
    /// [`super::shm::find_firmware`], i.e. `--firmware` / `$CRILL_FIRMWARE` / next to
    /// this executable).
    pub runner: Option<PathBuf>,
    /// Emulated UART rate in baud on pipe and pty links (`None`: as fast as the pipe).
    pub baud: Option<u32>,
    /// Damage done to the bytes (`None`: a clean link).
    pub faults: Option<LinkFaults>,
    /// The first reply deadline (plus the frames' wire time at [`Self::baud`]).
    pub first_deadline: Duration,
    /// The longest reply deadline (the deadline doubles per attempt up to this).
    pub max_deadline: Duration,
    /// How long one request may go unanswered, retries included, before the board
    /// counts as hung ([`LinkError::Timeout`]).
    pub give_up_after: Duration,
    /// Where the board's stderr goes: inherited (true), or captured (false, the
    /// default): kept as [`StreamTransport::board_reports`] and printed only when the
    /// board did not exit cleanly.
    pub inherit_stderr: bool,
    /// When set: the board's stderr is appended to this file instead.
    pub stderr_to: Option<PathBuf>,
}

impl Default for StreamOptions {
    fn default() -> Self {
        StreamOptions {
            board: None,
            runner: None,
            baud: None,
            faults: None,
            first_deadline: Duration::from_millis(5),
            max_deadline: Duration::from_millis(500),
            give_up_after: Duration::from_secs(5),
            inherit_stderr: false,
            stderr_to: None,
        }
    }
}

static DEFAULTS: OnceLock<StreamOptions> = OnceLock::new();

/// Makes `opts` the options of every [`StreamOptions::from_env`] in this process (the
/// CLI's `--board`, `--baud`, `--link-faults`). Only the first call counts; returns
/// whether this call set them.
pub fn set_stream_defaults(opts: StreamOptions) -> bool {
    DEFAULTS.set(opts).is_ok()
}

impl StreamOptions {
    /// The options set by [`set_stream_defaults`], else the defaults with the board
    /// from `$CRILL_BOARD`.
    pub fn from_env() -> StreamOptions {
        if let Some(o) = DEFAULTS.get() {
            return o.clone();
        }
        StreamOptions {
            board: std::env::var_os(BOARD_ENV).map(PathBuf::from),
            ..StreamOptions::default()
        }
    }

    /// Wire time of `bytes` bytes at the emulated rate (10 bit times a byte).
    fn wire_time(&self, bytes: usize) -> Duration {
        match self.baud {
            Some(b) if b > 0 => Duration::from_secs_f64(bytes as f64 * 10.0 / f64::from(b)),
            _ => Duration::ZERO,
        }
    }
}

/// Finds the board binary of a pipe: `explicit`, else `$CRILL_BOARD`, else the
/// freestanding image (`target/image/firmware-image`, found from the current
/// executable's directory: `target/release`, `target/debug` or `target/debug/deps`),
/// else the `firmware` runner next to the executable (spoken to with `--stdio`).
///
/// # Errors
/// [`LinkError::Unavailable`] saying how to build one.
pub fn find_board(explicit: Option<&Path>) -> Result<PathBuf, LinkError> {
    let missing = |what: String| LinkError::Unavailable {
        reason: format!(
            "{what}; build the image with `cargo build --profile image -p firmware-image` \
             (or the runner with `cargo build --release --workspace`), or pass --board PATH / \
             set {BOARD_ENV}"
        ),
    };
    if let Some(p) = explicit {
        return if p.is_file() {
            Ok(p.to_path_buf())
        } else {
            Err(missing(format!(
                "the board binary {} does not exist",
                p.display()
            )))
        };
    }
    if let Some(p) = std::env::var_os(BOARD_ENV) {
        let p = PathBuf::from(p);
        return if p.is_file() {
            Ok(p)
        } else {
            Err(missing(format!(
                "{BOARD_ENV}={} does not exist",
                p.display()
            )))
        };
    }
    if let Some(p) = find_image() {
        return Ok(p);
    }
    super::shm::find_firmware(None).map_err(|_| {
        missing("neither the freestanding image nor the firmware runner is built".into())
    })
}

/// The freestanding image under the target directory of the current executable, if
/// built.
pub fn find_image() -> Option<PathBuf> {
    let exe = std::env::current_exe().ok()?;
    exe.ancestors()
        .skip(1)
        .take(3)
        .map(|d| d.join("image").join(IMAGE_BIN))
        .find(|p| p.is_file())
}

/// Which request a reply answers (exactly-once matching; see the module docs).
pub fn answers(request: &Message, reply: &Message) -> bool {
    use Message as M;
    match (request, reply) {
        (M::Sensor(f), M::Motor(m)) => m.tick == f.tick,
        // A `BadFrame` fault answers a sensor frame only when it reports the frame's
        // counts (it carries the frame's tick); one reporting an undecodable frame
        // carries the board's last tick and answers some damaged bytes, not us.
        (M::Sensor(f), M::Fault(x)) => {
            x.tick == f.tick
                && (x.code != FaultCode::BadFrame
                    || x.detail & firmware::control_loop::SHAPE_FAULT != 0)
        }
        (M::Hello(_) | M::Reset { .. }, M::HelloAck(_)) => true,
        (M::Hello(_) | M::Reset { .. }, M::Fault(x)) => matches!(
            x.code,
            FaultCode::VersionMismatch
                | FaultCode::SchemaMismatch
                | FaultCode::WrongController
                | FaultCode::Unsupported
                | FaultCode::NotReady
        ),
        (M::StateRead { index }, M::StateChunk(c)) => c.index == *index,
        (M::StateChunk(c), M::StateAck { index, .. }) => *index == c.index,
        (M::StateRead { .. } | M::StateChunk(_), M::Fault(x)) => {
            matches!(x.code, FaultCode::BadState | FaultCode::NotReady)
        }
        (M::Shutdown, M::Shutdown) => true,
        _ => false,
    }
}

/// A readable end we can wait on with `poll`.
trait ReadFd: Read + AsRawFd + Send {}
impl<T: Read + AsRawFd + Send> ReadFd for T {}

/// Waits up to `timeout` for `fd` to be readable (or closed). `Ok(false)`: timed out.
fn wait_readable(fd: RawFd, timeout: Duration) -> std::io::Result<bool> {
    let ms = i32::try_from(timeout.as_millis().min(60_000)).unwrap_or(60_000);
    let ms = if ms == 0 && !timeout.is_zero() { 1 } else { ms };
    let mut p = libc::pollfd {
        fd,
        events: libc::POLLIN,
        revents: 0,
    };
    loop {
        // SAFETY: one valid pollfd for the duration of the call.
        let r = unsafe { libc::poll(&mut p, 1, ms) };
        if r >= 0 {
            return Ok(r > 0);
        }
        let e = std::io::Error::last_os_error();
        if e.kind() != std::io::ErrorKind::Interrupted {
            return Err(e);
        }
    }
}

/// One open link to one board.
struct Conn {
    // Field order = drop order: the write end closes first (the board sees the end of
    // its input), then the read end, then the pty slave we held.
    tx: Box<dyn Write + Send>,
    rx: Box<dyn ReadFd>,
    slave: Option<TTYPort>,
    child: Option<Child>,
}

impl Conn {
    fn board_pid(&self) -> Option<u32> {
        self.child.as_ref().map(Child::id)
    }

    fn exited(&mut self) -> bool {
        self.child
            .as_mut()
            .is_some_and(|c| matches!(c.try_wait(), Ok(Some(_))))
    }
}

/// A board on a byte stream (see the module docs).
pub struct StreamTransport {
    carrier: Carrier,
    opts: StreamOptions,
    conn: Option<Conn>,
    reader: DefaultFrameReader,
    /// Bytes read but not yet fed to the reader.
    pending: VecDeque<u8>,
    inject: Option<(LinkFaults, SplitMix)>,
    /// Incoming bytes of the current frame (for injected duplicates).
    in_frame: Vec<u8>,
    stats: LinkStats,
    restarts: u32,
    name: String,
    reports: Vec<String>,
}

impl fmt::Debug for StreamTransport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("StreamTransport")
            .field("carrier", &self.carrier)
            .field("pid", &self.board_pid())
            .field("restarts", &self.restarts)
            .finish()
    }
}

fn other(what: &str, e: impl fmt::Display) -> LinkError {
    LinkError::Unavailable {
        reason: format!("{what}: {e}"),
    }
}

impl StreamTransport {
    /// Opens the link: spawns the board process (pipe, pty) or opens the port (serial).
    ///
    /// # Errors
    /// [`LinkError::Unavailable`] when the board binary or port cannot be had.
    pub fn open(carrier: Carrier, opts: &StreamOptions) -> Result<StreamTransport, LinkError> {
        let name = match (&carrier, opts.baud) {
            (Carrier::Serial { .. }, _) | (_, None) => carrier.to_string(),
            (c, Some(b)) => format!("{c}@{b}"),
        };
        let mut t = StreamTransport {
            carrier,
            opts: opts.clone(),
            conn: None,
            reader: DefaultFrameReader::new(),
            pending: VecDeque::new(),
            inject: opts.faults.map(|f| (f, SplitMix(f.seed))),
            in_frame: Vec::new(),
            stats: LinkStats::default(),
            restarts: 0,
            name,
            reports: Vec::new(),
        };
        t.connect()?;
        Ok(t)
    }

    /// The board process's pid (pipe, pty).
    pub fn board_pid(&self) -> Option<u32> {
        self.conn.as_ref().and_then(Conn::board_pid)
    }

    /// What the link counted so far.
    pub fn stats(&self) -> LinkStats {
        self.stats
    }

    /// Restarts so far.
    pub fn restarts(&self) -> u32 {
        self.restarts
    }

    /// Writes raw bytes to the board (for bad-peer tests), unframed and undamaged.
    ///
    /// # Errors
    /// [`LinkError::PeerLost`] when the board's input is closed.
    pub fn send_raw(&mut self, bytes: &[u8]) -> Result<(), LinkError> {
        let conn = self.conn_mut()?;
        let r = conn.tx.write_all(bytes).and_then(|()| conn.tx.flush());
        r.map_err(|e| LinkError::PeerLost {
            detail: format!("writing to the board failed: {e}"),
        })
    }

    fn conn_mut(&mut self) -> Result<&mut Conn, LinkError> {
        self.conn.as_mut().ok_or_else(|| LinkError::PeerLost {
            detail: "no board connected".into(),
        })
    }

    fn board_stderr(&self) -> Result<Stdio, LinkError> {
        super::shm::child_stderr(
            self.opts.stderr_to.as_deref(),
            self.opts.inherit_stderr,
            Stdio::piped,
        )
    }

    /// What each board process of this transport wrote on stderr (its exit report:
    /// the image's `stack … of … bytes, exit …` line), one entry per process that has
    /// ended, oldest first. Only when stderr is captured.
    pub fn board_reports(&self) -> &[String] {
        &self.reports
    }

    /// Ends the board process (closing its input) and returns its exit report.
    pub fn close(&mut self) -> Option<String> {
        self.disconnect(Duration::from_secs(2));
        self.reports.last().cloned()
    }

    fn connect(&mut self) -> Result<(), LinkError> {
        self.reader.clear();
        self.pending.clear();
        self.in_frame.clear();
        let conn = match &self.carrier {
            Carrier::Pipe => {
                let bin = find_board(self.opts.board.as_deref())?;
                let mut child = Command::new(&bin)
                    .arg("--stdio")
                    .stdin(Stdio::piped())
                    .stdout(Stdio::piped())
                    .stderr(self.board_stderr()?)
                    .spawn()
                    .map_err(|e| other(&format!("cannot start the board {}", bin.display()), e))?;
                let (Some(tx), Some(rx)) = (child.stdin.take(), child.stdout.take()) else {
                    let _ = child.kill();
                    let _ = child.wait();
                    return Err(LinkError::Other(
                        "the board's pipes were not created".into(),
                    ));
                };
                Conn {
                    tx: Box::new(tx) as Box<dyn Write + Send>,
                    rx: Box::new(rx),
                    slave: None,
                    child: Some(child),
                }
            }
            Carrier::Pty => {
                let bin = super::shm::find_firmware(self.opts.runner.as_deref())?;
                let (master, mut slave) =
                    TTYPort::pair().map_err(|e| other("cannot open a pseudo-terminal pair", e))?;
                // The runner opens the slave by name; we keep our handle until it has
                // answered, so the master never reads "no slave" in between.
                let _ = slave.set_exclusive(false);
                let path = slave
                    .name()
                    .ok_or_else(|| LinkError::Other("the pseudo-terminal has no name".into()))?;
                let child = Command::new(&bin)
                    .arg("--serial")
                    .arg(&path)
                    .stdin(Stdio::null())
                    .stdout(Stdio::null())
                    .stderr(self.board_stderr()?)
                    .spawn()
                    .map_err(|e| other(&format!("cannot start the board {}", bin.display()), e))?;
                let tx = master
                    .try_clone_native()
                    .map_err(|e| other("cannot clone the pseudo-terminal", e))?;
                Conn {
                    tx: Box::new(tx),
                    rx: Box::new(master),
                    slave: Some(slave),
                    child: Some(child),
                }
            }
            Carrier::Serial { path, baud } => {
                let port = serialport::new(path.to_string_lossy(), *baud)
                    .timeout(Duration::from_millis(50))
                    .open_native()
                    .map_err(|e| {
                        other(
                            &format!("cannot open the serial port {}", path.display()),
                            e,
                        )
                    })?;
                let _ = port.clear(serialport::ClearBuffer::All);
                let tx = port
                    .try_clone_native()
                    .map_err(|e| other("cannot clone the serial port", e))?;
                Conn {
                    tx: Box::new(tx),
                    rx: Box::new(port),
                    slave: None,
                    child: None,
                }
            }
        };
        self.conn = Some(conn);
        // Flush the board's receiver of any partial frame (a 0x00 is an empty frame).
        self.write_bytes(&[0])
    }

    /// Closes the link: ends the board's input, gives the process `grace` to exit,
    /// then kills and reaps it.
    fn disconnect(&mut self, grace: Duration) {
        if let Some(Conn {
            tx,
            rx,
            slave,
            child,
        }) = self.conn.take()
        {
            // The board's input ends first; its output stays open while it exits, so a
            // last reply does not kill it with SIGPIPE before it has reported.
            drop(tx);
            drop(slave);
            if let Some(mut child) = child {
                let start = Instant::now();
                let status = loop {
                    match child.try_wait() {
                        Ok(Some(st)) => break Some(st),
                        Ok(None) if start.elapsed() < grace => {
                            std::thread::sleep(Duration::from_millis(1));
                        }
                        _ => {
                            let _ = child.kill();
                            break child.wait().ok();
                        }
                    }
                };
                if let Some(mut err) = child.stderr.take() {
                    let mut text = String::new();
                    let _ = err.read_to_string(&mut text);
                    let text = text.trim_end().to_string();
                    if !status.is_some_and(|s| s.success()) && !text.is_empty() {
                        eprintln!("{text}");
                    }
                    self.reports.push(text);
                }
            }
            drop(rx);
        }
    }

    fn write_bytes(&mut self, bytes: &[u8]) -> Result<(), LinkError> {
        let conn = self.conn_mut()?;
        let pid = conn.board_pid();
        let r = conn.tx.write_all(bytes).and_then(|()| conn.tx.flush());
        if let Err(e) = r {
            return Err(LinkError::PeerLost {
                detail: match pid {
                    Some(pid) => format!("board pid {pid} closed its input ({e})"),
                    None => format!("writing to the board failed: {e}"),
                },
            });
        }
        self.stats.bytes_out += bytes.len() as u64;
        Ok(())
    }

    /// Appends `bytes` to `out`, damaged per the fault model (bytes dropped, bits
    /// flipped).
    fn damage(&mut self, bytes: &[u8], out: &mut Vec<u8>) {
        let Some((f, rng)) = self.inject.as_mut() else {
            out.extend_from_slice(bytes);
            return;
        };
        for &b in bytes {
            if rng.chance(f.drop) {
                self.stats.dropped_bytes += 1;
                continue;
            }
            let mut b = b;
            if f.ber > 0.0 {
                for bit in 0..8 {
                    if rng.chance(f.ber) {
                        b ^= 1 << bit;
                        self.stats.flipped_bits += 1;
                    }
                }
            }
            out.push(b);
        }
    }

    fn send_frame(&mut self, frame: &[u8]) -> Result<(), LinkError> {
        if self.inject.is_none() {
            // A clean link: the frame as it is, no copy (the per-tick path).
            pace(self.opts.wire_time(frame.len()));
            return self.write_bytes(frame);
        }
        let mut out = Vec::with_capacity(frame.len() * 2);
        self.damage(frame, &mut out);
        if let Some((f, rng)) = self.inject.as_mut()
            && rng.chance(f.dup)
        {
            self.stats.duplicated_frames += 1;
            self.damage(frame, &mut out);
        }
        pace(self.opts.wire_time(out.len()));
        self.write_bytes(&out)
    }

    /// Damages incoming bytes and queues them for the reader.
    fn receive_bytes(&mut self, bytes: &[u8]) {
        self.stats.bytes_in += bytes.len() as u64;
        pace(self.opts.wire_time(bytes.len()));
        if self.inject.is_none() {
            self.pending.extend(bytes);
            return;
        }
        let mut out = Vec::with_capacity(bytes.len());
        self.damage(bytes, &mut out);
        for b in out {
            self.pending.push_back(b);
            self.in_frame.push(b);
            if b == 0 {
                if let Some((f, rng)) = self.inject.as_mut()
                    && rng.chance(f.dup)
                {
                    self.stats.duplicated_frames += 1;
                    self.pending.extend(self.in_frame.iter());
                }
                self.in_frame.clear();
            }
        }
    }

    /// Feeds pending bytes to the reader until a reply that answers `request` is
    /// complete; counts everything else.
    fn take_reply(&mut self, request: &Message) -> Option<Message> {
        while !self.pending.is_empty() {
            let (a, _) = self.pending.as_slices();
            let mut input = a;
            let before = input.len();
            let got = self
                .reader
                .next_payload(&mut input)
                .map(|r| r.map(protocol::decode));
            let used = before - input.len();
            self.pending.drain(..used);
            match got {
                None => {}
                Some(Ok(Ok(msg))) if answers(request, &msg) => return Some(msg),
                Some(Ok(Ok(_))) => self.stats.stale_replies += 1,
                Some(Ok(Err(_))) | Some(Err(DecodeError::BadCobs { .. })) => {
                    self.stats.bad_frames += 1;
                }
                Some(Err(DecodeError::FrameTooLong { .. })) => self.stats.resyncs += 1,
                Some(Err(_)) => self.stats.crc_drops += 1,
            }
        }
        None
    }

    /// Waits until `until` for the reply to `request`. `Ok(None)`: the deadline passed.
    fn await_reply(
        &mut self,
        request: &Message,
        until: Instant,
    ) -> Result<Option<Message>, LinkError> {
        let mut buf = [0u8; 4096];
        loop {
            if let Some(m) = self.take_reply(request) {
                if let Some(c) = self.conn.as_mut() {
                    // The board has its end open: our hold on the slave may go, so that
                    // its death reads as the end of the stream.
                    c.slave = None;
                }
                return Ok(Some(m));
            }
            let now = Instant::now();
            if now >= until {
                return Ok(None);
            }
            let conn = self.conn_mut()?;
            let fd = conn.rx.as_raw_fd();
            let ready = wait_readable(fd, (until - now).min(Duration::from_millis(100)))
                .map_err(|e| LinkError::Other(format!("waiting for the board: {e}")))?;
            if stop_requested() {
                return Err(LinkError::Other("interrupted (Ctrl-C)".into()));
            }
            if !ready {
                if conn.exited() {
                    return Err(self.lost("exited"));
                }
                continue;
            }
            match conn.rx.read(&mut buf) {
                Ok(0) => return Err(self.lost("closed its output")),
                Ok(n) => {
                    self.receive_bytes(buf.get(..n).unwrap_or(&[]));
                }
                Err(e)
                    if matches!(
                        e.kind(),
                        std::io::ErrorKind::Interrupted
                            | std::io::ErrorKind::WouldBlock
                            | std::io::ErrorKind::TimedOut
                    ) => {}
                // EIO: the pty slave was closed by its last holder.
                Err(e) => return Err(self.lost(&format!("read failed: {e}"))),
            }
        }
    }

    fn lost(&mut self, what: &str) -> LinkError {
        let who = match self.board_pid() {
            Some(pid) => format!("board pid {pid} ({})", self.carrier),
            None => format!("the board on {}", self.carrier),
        };
        LinkError::PeerLost {
            detail: format!("{who} {what}"),
        }
    }
}

/// Sleeps `d` (the emulated wire time; nothing for a zero duration).
fn pace(d: Duration) {
    if !d.is_zero() {
        std::thread::sleep(d);
    }
}

impl Transport for StreamTransport {
    fn exchange(&mut self, request: &Message) -> Result<Message, LinkError> {
        self.stats.requests += 1;
        let mut frame = [0u8; MAX_COBS_FRAME];
        let n = protocol::encode_cobs(request, &mut frame)
            .map_err(|e| LinkError::Encode(e.to_string()))?;
        let frame = frame.get(..n).unwrap_or(&frame);
        if matches!(request, Message::Fault(_)) {
            self.send_frame(frame)?;
            return Err(LinkError::NoReply {
                request: request.name(),
            });
        }
        let started = Instant::now();
        let wire = self.opts.wire_time(n + MAX_COBS_FRAME);
        let mut deadline = self.opts.first_deadline + wire;
        loop {
            if stop_requested() {
                return Err(LinkError::Other("interrupted (Ctrl-C)".into()));
            }
            self.send_frame(frame)?;
            if let Some(reply) = self.await_reply(request, Instant::now() + deadline)? {
                return Ok(reply);
            }
            if started.elapsed() >= self.opts.give_up_after {
                return Err(LinkError::Timeout {
                    waited: started.elapsed(),
                });
            }
            self.stats.retries += 1;
            deadline = (deadline * 2).min(self.opts.max_deadline + wire);
        }
    }

    fn name(&self) -> &str {
        &self.name
    }

    fn restart(&mut self) -> Result<(), LinkError> {
        if stop_requested() {
            self.disconnect(Duration::ZERO);
            return Err(LinkError::Other("interrupted (Ctrl-C)".into()));
        }
        if let Some(pid) = self.board_pid() {
            eprintln!(
                "host-sim: board pid {pid} ({}) lost; starting a new board process",
                self.carrier
            );
        }
        self.disconnect(Duration::ZERO);
        self.restarts += 1;
        self.connect()
    }

    fn link_stats(&self) -> Option<LinkStats> {
        Some(self.stats)
    }
}

impl Drop for StreamTransport {
    fn drop(&mut self) {
        // After the driver's Shutdown the board exits at the end of its input.
        self.disconnect(Duration::from_millis(500));
    }
}
