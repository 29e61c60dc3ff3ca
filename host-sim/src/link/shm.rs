//! [`ShmTransport`]: the firmware as its own process (the `firmware` binary), reached
//! over iceoryx2 shared memory through [`protocol_shm::ShmLink`] (host end).
//!
//! Each transport spawns one firmware process with a run name unique on the machine
//! ([`LinkConfig::unique`]: pid + counter + time), so concurrent runs and parallel
//! tests never share a service. Every wait has a deadline: attaching
//! ([`ShmOptions::connect_timeout`]) and every reply ([`ShmOptions::reply_timeout`]).
//! A reply deadline that passes with the firmware process exited (or its node dead) is
//! [`LinkError::PeerLost`]; with it alive, [`LinkError::Timeout`]. Either lets the
//! driver recover ([`Transport::restart`]: kill and reap the old process, remove its
//! stale resources, spawn a new one under a fresh run name).
//!
//! A firmware that exits (or never attaches) before the link is up does not fail
//! [`ShmTransport::spawn`]: the transport starts without a board, and the first
//! exchange reports [`LinkError::PeerLost`] naming the phase ("before attaching"), so
//! the driver restarts it like any other lost board, within its restart limit.
//!
//! Every firmware process gets `--host-pid <this process>`: it exits within one 50 ms
//! receive slice once this process is gone, in every state, connected or not.
//!
//! Frames that reach the host from another publisher than the board (a second
//! process publishing on the run's reply service) are dropped by the link and
//! counted; frames of the board that answer no request (undecodable, or a request
//! kind) are skipped and counted while the reply deadline runs. Both appear in
//! [`Transport::link_stats`] (only when non-zero, so clean runs report as before).
//!
//! The first transport of a process sweeps the leftovers of dead runs of earlier
//! processes ([`protocol_shm::sweep_dead_runs`]).
//!
//! At drop the process is given a moment to exit after the driver's `Shutdown`, then
//! killed and reaped, and the run's resources are removed: nothing is left in
//! `/dev/shm` or the run's root.
//!
//! Every transport also publishes its run's telemetry and registry for watchers
//! ([`super::watch`]): `host-sim runs` finds it, and with
//! [`ShmOptions::wait_for_watcher`] it holds after the handshake, before the first
//! tick, until a watcher subscribes.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicBool, AtomicI32, Ordering};
use std::time::{Duration, Instant};

use protocol::Message;
use protocol_shm::{LinkConfig, Role, ShmError, ShmLink, WaitStrategy};

use super::watch::Watch;
use super::{LinkError, LinkStats, Transport};

/// File name of the runner binary.
pub const FIRMWARE_BIN: &str = "firmware";
/// Environment variable naming the runner binary (overrides the search).
pub const FIRMWARE_ENV: &str = "CRILL_FIRMWARE";
/// Environment variable with the default wait strategy of both ends
/// (`busy-poll`, `blocking`, `adaptive[:<n>us]`).
pub const WAIT_ENV: &str = "CRILL_SHM_WAIT";
/// Environment variable with the reply deadline in milliseconds
/// ([`ShmOptions::reply_timeout`], default 10,000): a stopped or hung firmware is
/// restarted after this long.
pub const REPLY_TIMEOUT_ENV: &str = "CRILL_SHM_REPLY_MS";

/// Set by the host's Ctrl-C handler ([`request_stop`]); every exchange then fails.
static STOP: AtomicBool = AtomicBool::new(false);
/// The signal that asked to stop (0: none, or [`request_stop`] called directly).
static STOP_SIGNAL: AtomicI32 = AtomicI32::new(0);

extern "C" fn on_stop_signal(sig: libc::c_int) {
    if STOP.swap(true, Ordering::Relaxed) {
        // A second signal: leave at once (the conventional 128 + signal).
        // SAFETY: _exit is async-signal-safe.
        #[allow(unsafe_code)]
        unsafe {
            libc::_exit(128 + sig)
        };
    }
    STOP_SIGNAL.store(sig, Ordering::Relaxed);
    let msg: &[u8] = match sig {
        libc::SIGTERM => b"host-sim: interrupted by SIGTERM; shutting the firmware processes down\n",
        libc::SIGHUP => b"host-sim: interrupted by SIGHUP (terminal closed); shutting the firmware processes down\n",
        _ => b"host-sim: interrupted by SIGINT (Ctrl-C); shutting the firmware processes down\n",
    };
    // SAFETY: write(2) on stderr with a static buffer is async-signal-safe.
    #[allow(unsafe_code)]
    unsafe {
        libc::write(2, msg.as_ptr().cast(), msg.len())
    };
}

/// Installs handlers for SIGINT, SIGTERM and SIGHUP that [`request_stop`] (and say so
/// on stderr): every transport's next exchange fails, runs end, transports drop, firmware
/// processes are reaped and their resources removed. A second signal exits at once
/// with status 128 + signal. [`stop_signal`] tells which signal it was.
pub fn install_stop_signals() {
    for sig in [libc::SIGINT, libc::SIGTERM, libc::SIGHUP] {
        // SAFETY: a zeroed sigaction whose handler only touches atomics and calls
        // async-signal-safe functions; the pointers are valid for the call.
        #[allow(unsafe_code)]
        unsafe {
            let mut action: libc::sigaction = std::mem::zeroed();
            action.sa_sigaction = on_stop_signal as *const () as usize;
            libc::sigemptyset(&mut action.sa_mask);
            libc::sigaction(sig, &action, std::ptr::null_mut());
        }
    }
}

/// The signal that stopped this process's transports (`SIGINT`, `SIGTERM`, `SIGHUP`
/// as their numbers), if one did.
pub fn stop_signal() -> Option<i32> {
    Some(STOP_SIGNAL.load(Ordering::Relaxed)).filter(|s| *s != 0)
}

/// The name of signal `sig` as [`stop_signal`] gives it.
pub fn signal_name(sig: i32) -> &'static str {
    match sig {
        libc::SIGTERM => "SIGTERM",
        libc::SIGHUP => "SIGHUP",
        libc::SIGINT => "SIGINT",
        _ => "a signal",
    }
}

/// Sweeps the leftovers of dead runs once per process (module docs).
fn sweep_once() {
    static SWEPT: std::sync::Once = std::sync::Once::new();
    SWEPT.call_once(|| {
        let r = protocol_shm::sweep_dead_runs();
        if r.removed_anything() {
            eprintln!(
                "host-sim: removed the leftovers of dead earlier runs: {} dead nodes, {} run \
                 directories, {} shared-memory segments",
                r.dead_nodes, r.roots_removed, r.segments_removed
            );
        }
        for p in r.problems.iter().take(3) {
            eprintln!("host-sim: could not remove a leftover: {p}");
        }
    });
}

/// Asks every shared-memory transport of this process to stop: the next exchange fails
/// with [`LinkError::Other`], runs end, transports drop (killing their firmware and
/// removing their resources).
pub fn request_stop() {
    STOP.store(true, Ordering::Relaxed);
}

/// The runner set by [`set_default_firmware`].
static DEFAULT_FIRMWARE: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();

/// Makes `path` the runner of every [`ShmOptions::from_env`] in this process (the
/// CLI's `--firmware PATH`; it wins over `$CRILL_FIRMWARE`). Only the first call counts;
/// returns whether this call set it.
pub fn set_default_firmware(path: PathBuf) -> bool {
    DEFAULT_FIRMWARE.set(path).is_ok()
}

fn default_firmware() -> Option<PathBuf> {
    DEFAULT_FIRMWARE.get().cloned()
}

/// The watcher wait set by [`set_default_watcher_wait`].
static DEFAULT_WATCHER_WAIT: std::sync::OnceLock<WatcherWait> = std::sync::OnceLock::new();

/// Makes every [`ShmOptions::from_env`] of this process hold its run for a watcher
/// (the CLI's `--wait-for-watcher`). Only the first call counts; returns whether this
/// call set it.
pub fn set_default_watcher_wait(wait: WatcherWait) -> bool {
    DEFAULT_WATCHER_WAIT.set(wait).is_ok()
}

/// How a run waits for a watcher ([`ShmOptions::wait_for_watcher`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct WatcherWait {
    /// Give up after this long and run without a watcher (`None`: wait until one comes
    /// or Ctrl-C).
    pub timeout: Option<Duration>,
}

/// Whether [`request_stop`] was called.
pub fn stop_requested() -> bool {
    STOP.load(Ordering::Relaxed)
}

/// How a [`ShmTransport`] runs.
#[derive(Clone, Debug, PartialEq)]
pub struct ShmOptions {
    /// The runner binary; `None`: [`find_firmware`].
    pub firmware: Option<PathBuf>,
    /// How the host waits for replies.
    pub wait: WaitStrategy,
    /// How the firmware waits for requests.
    pub board_wait: WaitStrategy,
    /// Deadline for the firmware to start and attach.
    pub connect_timeout: Duration,
    /// Deadline for each reply.
    pub reply_timeout: Duration,
    /// The firmware's `--host-timeout`: silence after which it looks whether the host
    /// is alive and exits if not.
    pub host_timeout: Duration,
    /// Prefix of the run names.
    pub prefix: String,
    /// Extra arguments for the runner (e.g. `--count-allocs`).
    pub extra_args: Vec<String>,
    /// Where the runner's stderr goes: inherited (true) or discarded.
    pub inherit_stderr: bool,
    /// When set: the runner's stderr is appended to this file instead (every process
    /// of the transport, restarts included), whatever `inherit_stderr` says. The
    /// runner's heap report line ends up there (see the `firmware` binary's docs).
    pub stderr_to: Option<PathBuf>,
    /// Hold the run after its handshake, before its first tick, until a watcher
    /// subscribes to its telemetry (`None`: never wait).
    pub wait_for_watcher: Option<WatcherWait>,
}

impl Default for ShmOptions {
    fn default() -> Self {
        ShmOptions {
            firmware: None,
            wait: WaitStrategy::default(),
            board_wait: WaitStrategy::default(),
            connect_timeout: Duration::from_secs(20),
            reply_timeout: Duration::from_secs(10),
            host_timeout: Duration::from_secs(2),
            prefix: "crill".to_string(),
            extra_args: Vec::new(),
            inherit_stderr: true,
            stderr_to: None,
            wait_for_watcher: None,
        }
    }
}

impl ShmOptions {
    /// The defaults, with the runner from [`set_default_firmware`] (the CLI's
    /// `--firmware PATH`) or else `$CRILL_FIRMWARE`, `$CRILL_SHM_WAIT` and
    /// `$CRILL_SHM_REPLY_MS` applied.
    pub fn from_env() -> ShmOptions {
        let mut o = ShmOptions {
            firmware: default_firmware()
                .or_else(|| std::env::var_os(FIRMWARE_ENV).map(PathBuf::from)),
            wait_for_watcher: DEFAULT_WATCHER_WAIT.get().copied(),
            ..ShmOptions::default()
        };
        if let Some(w) = std::env::var(WAIT_ENV).ok().and_then(|s| s.parse().ok()) {
            o.wait = w;
            o.board_wait = w;
        }
        if let Some(ms) = std::env::var(REPLY_TIMEOUT_ENV)
            .ok()
            .and_then(|s| s.parse::<u64>().ok())
            .filter(|ms| *ms > 0)
        {
            o.reply_timeout = Duration::from_millis(ms);
        }
        o
    }

    /// These options with both ends waiting per `wait`.
    pub fn with_wait(mut self, wait: WaitStrategy) -> ShmOptions {
        self.wait = wait;
        self.board_wait = wait;
        self
    }
}

/// Finds the runner: `explicit`, else `$CRILL_FIRMWARE`, else `firmware` next to the
/// current executable or one directory up (test executables live in `deps/`).
///
/// # Errors
/// [`LinkError::Unavailable`] saying how to build it.
pub fn find_firmware(explicit: Option<&Path>) -> Result<PathBuf, LinkError> {
    let missing = |p: &Path| LinkError::Unavailable {
        reason: format!(
            "the firmware runner {} does not exist; build it with \
             `cargo build --release --workspace` (or pass --firmware PATH / set {FIRMWARE_ENV})",
            p.display()
        ),
    };
    if let Some(p) = explicit {
        return if p.is_file() {
            Ok(p.to_path_buf())
        } else {
            Err(missing(p))
        };
    }
    if let Some(p) = std::env::var_os(FIRMWARE_ENV) {
        let p = PathBuf::from(p);
        return if p.is_file() { Ok(p) } else { Err(missing(&p)) };
    }
    let exe = std::env::current_exe().map_err(|e| LinkError::Unavailable {
        reason: format!("cannot locate the current executable: {e}"),
    })?;
    let dir = exe.parent().unwrap_or(Path::new("."));
    let mut candidates = vec![dir.join(FIRMWARE_BIN)];
    if let Some(up) = dir.parent() {
        candidates.push(up.join(FIRMWARE_BIN));
    }
    candidates
        .iter()
        .find(|p| p.is_file())
        .cloned()
        .ok_or_else(|| missing(&candidates[0]))
}

/// Where a board process's stderr goes: appended to `to` if set, else inherited, else
/// `otherwise()` (discarded, or captured by the caller).
///
/// # Errors
/// [`LinkError::Unavailable`] when `to` cannot be opened.
pub(crate) fn child_stderr(
    to: Option<&Path>,
    inherit: bool,
    otherwise: fn() -> Stdio,
) -> Result<Stdio, LinkError> {
    if let Some(path) = to {
        let f = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(path)
            .map_err(|e| LinkError::Unavailable {
                reason: format!("cannot open {} for the board's stderr: {e}", path.display()),
            })?;
        return Ok(Stdio::from(f));
    }
    Ok(if inherit {
        Stdio::inherit()
    } else {
        otherwise()
    })
}

/// One firmware process and the host end of its link.
struct Board {
    // Field order = drop order: the link first, then the process is reaped by Drop.
    link: ShmLink,
    child: Child,
}

/// The firmware as its own process over shared memory (see the module docs).
pub struct ShmTransport {
    board: Option<Board>,
    cfg: LinkConfig,
    opts: ShmOptions,
    bin: PathBuf,
    tx: Vec<u8>,
    rx: Vec<u8>,
    restarts: u32,
    exchanges: u64,
    /// Why the last start left no board (the firmware exited or did not attach).
    lost: Option<String>,
    /// Frames of the board that answered no request, skipped.
    stray: u64,
    /// Foreign frames counted by the links of earlier boards of this transport.
    foreign_before: protocol_shm::ForeignFrames,
    /// The run's telemetry and registry (`None` if they could not be created).
    watch: Option<Watch>,
    /// [`ShmOptions::wait_for_watcher`] not yet done (the first handshake holds).
    hold: Option<WatcherWait>,
}

impl std::fmt::Debug for ShmTransport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ShmTransport")
            .field("run", &self.cfg.run)
            .field("pid", &self.firmware_pid())
            .field("restarts", &self.restarts)
            .finish()
    }
}

fn shm(e: ShmError) -> LinkError {
    LinkError::Other(e.to_string())
}

impl ShmTransport {
    /// Spawns a firmware process and waits until it has attached. A firmware that
    /// exits or does not attach in time leaves the transport without a board: the
    /// first exchange then fails with [`LinkError::PeerLost`] (recoverable by a restart).
    ///
    /// # Errors
    /// [`LinkError::Unavailable`] (no runner binary, it cannot be started), or the host
    /// end of the link cannot be opened.
    pub fn spawn(opts: &ShmOptions) -> Result<ShmTransport, LinkError> {
        let bin = find_firmware(opts.firmware.as_deref())?;
        sweep_once();
        let watch = match Watch::open(&LinkConfig::unique(&opts.prefix)) {
            Ok(w) => Some(w),
            Err(e) if opts.wait_for_watcher.is_some() => {
                return Err(LinkError::Unavailable {
                    reason: format!("cannot publish the run's telemetry for a watcher: {e}"),
                });
            }
            Err(e) => {
                eprintln!("host-sim: warning: no telemetry for watchers on this run: {e}");
                None
            }
        };
        let mut t = ShmTransport {
            board: None,
            cfg: LinkConfig::unique(&opts.prefix),
            opts: opts.clone(),
            bin,
            tx: vec![0; protocol_shm::FRAME_CAPACITY],
            rx: vec![0; protocol_shm::FRAME_CAPACITY],
            restarts: 0,
            exchanges: 0,
            lost: None,
            stray: 0,
            foreign_before: protocol_shm::ForeignFrames::default(),
            watch,
            hold: opts.wait_for_watcher,
        };
        match t.start() {
            Ok(()) => {}
            Err(LinkError::PeerLost { detail }) => t.lost = Some(detail),
            Err(e) => return Err(e),
        }
        Ok(t)
    }

    /// What the current and earlier boards' links dropped as foreign frames.
    fn foreign(&self) -> protocol_shm::ForeignFrames {
        let now = self
            .board
            .as_ref()
            .map(|b| b.link.foreign())
            .unwrap_or_default();
        protocol_shm::ForeignFrames {
            frames: self.foreign_before.frames + now.frames,
            publishers: self.foreign_before.publishers + now.publishers,
            last_pid: now.last_pid.or(self.foreign_before.last_pid),
        }
    }

    /// The firmware process's pid (for fault-injection tests).
    pub fn firmware_pid(&self) -> Option<u32> {
        self.board.as_ref().map(|b| b.child.id())
    }

    /// The link config of the current firmware process (run name, root).
    pub fn link_config(&self) -> &LinkConfig {
        &self.cfg
    }

    /// The run's name for watchers (its telemetry is `<name>/telemetry`; `host-sim
    /// runs` lists it); `None` when the telemetry could not be created.
    pub fn watch_name(&self) -> Option<&str> {
        self.watch.as_ref().map(Watch::run)
    }

    /// Restarts made so far.
    pub fn restarts(&self) -> u32 {
        self.restarts
    }

    /// Requests exchanged so far.
    pub fn exchanges(&self) -> u64 {
        self.exchanges
    }

    /// Sends raw bytes (for garbage-frame tests) and returns the raw reply.
    ///
    /// # Errors
    /// As [`Transport::exchange`].
    pub fn exchange_bytes(&mut self, frame: &[u8]) -> Result<Vec<u8>, LinkError> {
        let Some(dst) = self.tx.get_mut(..frame.len()) else {
            return Err(LinkError::Encode(format!(
                "a {}-byte frame is larger than the link carries",
                frame.len()
            )));
        };
        dst.copy_from_slice(frame);
        let n = self.roundtrip(frame.len())?;
        Ok(self.rx.get(..n).map(<[u8]>::to_vec).unwrap_or_default())
    }

    fn start(&mut self) -> Result<(), LinkError> {
        let cfg = self
            .cfg
            .clone()
            .with_wait(self.opts.wait)
            .with_timeout(self.opts.reply_timeout);
        // A previous process of this name may have died: remove what it left.
        let _ = protocol_shm::cleanup_stale(&cfg);
        let link = ShmLink::open(Role::Host, &cfg).map_err(shm)?;
        let board_cfg = cfg.clone().with_wait(self.opts.board_wait);
        let child = Command::new(&self.bin)
            .args(board_cfg.to_args())
            .arg("--host-timeout")
            .arg(self.opts.host_timeout.as_millis().to_string())
            .arg("--connect-timeout")
            .arg(self.opts.connect_timeout.as_millis().to_string())
            .arg("--host-pid")
            .arg(std::process::id().to_string())
            .args(&self.opts.extra_args)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(self.runner_stderr()?)
            .spawn()
            .map_err(|e| LinkError::Unavailable {
                reason: format!("cannot start the firmware {}: {e}", self.bin.display()),
            })?;
        let mut board = Board { link, child };
        self.lost = None;
        // Wait in slices: a runner that exits (or Ctrl-C) ends the wait early.
        let started = Instant::now();
        let attached = loop {
            let left = self.opts.connect_timeout.saturating_sub(started.elapsed());
            match board
                .link
                .wait_for_peer(left.min(Duration::from_millis(200)))
            {
                Ok(()) => break Ok(()),
                Err(e) if left <= Duration::from_millis(200) => break Err(e.to_string()),
                Err(_) if stop_requested() => break Err("interrupted (Ctrl-C)".into()),
                Err(_) => {
                    if let Ok(Some(st)) = board.child.try_wait() {
                        break Err(format!("the firmware exited ({st}) before attaching"));
                    }
                }
            }
        };
        if let Err(e) = attached {
            let _ = board.child.kill();
            let _ = board.child.wait();
            drop(board);
            let _ = protocol_shm::cleanup_stale(&self.cfg);
            return Err(LinkError::PeerLost {
                detail: format!("the firmware did not attach (phase: attach): {e}"),
            });
        }
        if let Some(w) = self.watch.as_mut() {
            w.set_link(&self.cfg, Some(board.child.id()));
        }
        self.board = Some(board);
        Ok(())
    }

    /// After a handshake: tells the registry, and holds for a watcher the first time
    /// when asked to.
    fn after_hello(&mut self, hello: &protocol::Hello) {
        let Some(w) = self.watch.as_mut() else {
            return;
        };
        w.set_hello(hello);
        if let Some(wait) = self.hold.take() {
            w.hold(wait.timeout, stop_requested);
        }
    }

    /// Where the runner's stderr goes (see [`ShmOptions::stderr_to`]).
    fn runner_stderr(&self) -> Result<Stdio, LinkError> {
        child_stderr(
            self.opts.stderr_to.as_deref(),
            self.opts.inherit_stderr,
            Stdio::null,
        )
    }

    /// Kills and reaps the process, drops the link, removes the run's resources.
    fn stop_board(&mut self, grace: Duration) {
        if let Some(Board { link, mut child }) = self.board.take() {
            let f = link.foreign();
            self.foreign_before.frames += f.frames;
            self.foreign_before.publishers += f.publishers;
            self.foreign_before.last_pid = f.last_pid.or(self.foreign_before.last_pid);
            let start = Instant::now();
            loop {
                match child.try_wait() {
                    Ok(Some(_)) => break,
                    Ok(None) if start.elapsed() < grace => {
                        std::thread::sleep(Duration::from_millis(2));
                    }
                    _ => {
                        let _ = child.kill();
                        let _ = child.wait();
                        break;
                    }
                }
            }
            drop(link);
            let _ = protocol_shm::cleanup_stale(&self.cfg);
            remove_orphan_segments(&self.cfg);
        }
    }

    /// Sends `frame` and waits for one reply into `self.rx`.
    fn roundtrip(&mut self, len: usize) -> Result<usize, LinkError> {
        self.send_request(len)?;
        self.await_reply(Instant::now())
    }

    /// Sends the request in `self.tx[..len]`.
    fn send_request(&mut self, len: usize) -> Result<(), LinkError> {
        let frame = self.tx.get(..len).unwrap_or(&self.tx);
        if stop_requested() {
            return Err(interrupted());
        }
        let Some(board) = self.board.as_mut() else {
            return Err(LinkError::PeerLost {
                detail: self
                    .lost
                    .clone()
                    .unwrap_or_else(|| "no firmware process".into()),
            });
        };
        match board.link.send(frame) {
            Ok(()) => {}
            Err(ShmError::PeerGone { .. }) => {
                return Err(LinkError::PeerLost {
                    detail: format!("firmware pid {} closed its end", board.child.id()),
                });
            }
            Err(ShmError::PeerStalled { after, .. }) => {
                return Err(LinkError::Timeout { waited: after });
            }
            Err(e) => return Err(shm(e)),
        }
        Ok(())
    }

    /// Waits for one frame of the board into `self.rx`, until `start` + the reply
    /// deadline.
    fn await_reply(&mut self, start: Instant) -> Result<usize, LinkError> {
        let timeout = self.opts.reply_timeout;
        let Some(board) = self.board.as_mut() else {
            return Err(LinkError::PeerLost {
                detail: "no firmware process".into(),
            });
        };
        let exited = |b: &mut Board| matches!(b.child.try_wait(), Ok(Some(_)));
        // Receive in slices so a dead process is noticed before the full deadline.
        let slice = Duration::from_millis(100).min(timeout);
        loop {
            match board.link.recv(&mut self.rx, slice) {
                Ok(n) => return Ok(n),
                Err(ShmError::Timeout { .. }) | Err(ShmError::Interrupted { .. }) => {
                    if stop_requested() {
                        return Err(interrupted());
                    }
                    if exited(board) || !board.link.peer_alive() {
                        return Err(LinkError::PeerLost {
                            detail: format!(
                                "firmware pid {} died (no reply after {} ms)",
                                board.child.id(),
                                start.elapsed().as_millis()
                            ),
                        });
                    }
                    if start.elapsed() >= timeout {
                        return Err(LinkError::Timeout {
                            waited: start.elapsed(),
                        });
                    }
                }
                Err(ShmError::PeerGone { .. }) => {
                    return Err(LinkError::PeerLost {
                        detail: format!("firmware pid {} closed its end", board.child.id()),
                    });
                }
                Err(e) => return Err(shm(e)),
            }
        }
    }
}

/// The error every exchange returns once a stop was requested.
fn interrupted() -> LinkError {
    LinkError::Other(match stop_signal() {
        Some(sig) => format!("interrupted ({})", signal_name(sig)),
        None => "interrupted (Ctrl-C)".into(),
    })
}

/// Whether `m` can answer a request (the board never sends a request kind).
fn is_reply(m: &Message) -> bool {
    !matches!(
        m,
        Message::Hello(_) | Message::Sensor(_) | Message::StateRead { .. } | Message::Reset { .. }
    )
}

impl Transport for ShmTransport {
    fn exchange(&mut self, request: &Message) -> Result<Message, LinkError> {
        self.exchanges += 1;
        let n = protocol::encode(request, &mut self.tx)
            .map_err(|e| LinkError::Encode(e.to_string()))?;
        self.send_request(n)?;
        let start = Instant::now();
        // Frames of the board that answer no request are counted and skipped while the
        // deadline runs (frames of other publishers never get here: the link drops them).
        loop {
            let len = self.await_reply(start)?;
            let bytes = self.rx.get(..len).unwrap_or(&self.rx);
            match protocol::decode(bytes) {
                Ok(m) if is_reply(&m) => {
                    if let (Message::Hello(h), Message::HelloAck(_)) = (request, &m) {
                        self.after_hello(h);
                    }
                    return Ok(m);
                }
                _ => self.stray += 1,
            }
        }
    }

    fn link_stats(&self) -> Option<LinkStats> {
        let f = self.foreign();
        (f.frames > 0 || self.stray > 0).then(|| LinkStats {
            foreign_frames: f.frames,
            foreign_pid: f.last_pid,
            stray_frames: self.stray,
            ..LinkStats::default()
        })
    }

    fn publish_tick(&mut self, sample: &protocol_shm::WatchSample) {
        if let Some(w) = self.watch.as_mut() {
            w.publish(sample);
        }
    }

    fn name(&self) -> &str {
        "shm"
    }

    fn restart(&mut self) -> Result<(), LinkError> {
        if stop_requested() {
            self.stop_board(Duration::ZERO);
            return Err(interrupted());
        }
        match (self.firmware_pid(), &self.lost) {
            (Some(pid), _) => eprintln!(
                "host-sim: firmware pid {pid} (run {}) lost; starting a new firmware process",
                self.cfg.run
            ),
            (None, Some(why)) => eprintln!(
                "host-sim: the firmware of run {} was lost ({why}); starting a new firmware \
                 process",
                self.cfg.run
            ),
            (None, None) => {}
        }
        // A firmware that closed its end (it was terminated, or it faulted) is usually
        // still removing its node: killing it now can leave half a node that no cleanup
        // recognises as dead, and so the run's root behind. Give it the grace a shut-down
        // firmware gets; a hung or stopped one is killed after it.
        self.stop_board(EXIT_GRACE);
        self.restarts += 1;
        self.cfg = LinkConfig::unique(&self.opts.prefix);
        self.start()
    }
}

/// After both ends of run `cfg` are gone (the firmware reaped, the host's link dropped,
/// the root removed by `cleanup_stale`): removes any `/dev/shm` segment of the run that
/// is still there (a segment a terminated process was creating when it was signalled;
/// nothing of the run is alive to use it).
fn remove_orphan_segments(cfg: &LinkConfig) {
    if cfg.root.is_some() || cfg.iceoryx2_root().exists() {
        return;
    }
    for p in protocol_shm::run_resources(cfg) {
        if p.starts_with("/dev/shm/") {
            let _ = std::fs::remove_file(&p);
        }
    }
}

impl Drop for ShmTransport {
    fn drop(&mut self) {
        // After the driver's Shutdown the process exits by itself; give it a moment.
        self.stop_board(EXIT_GRACE);
    }
}

/// How long a firmware that is on its way out (after the driver's Shutdown, or after it
/// closed its end) is given to exit and remove its node before it is killed.
const EXIT_GRACE: Duration = Duration::from_millis(500);
