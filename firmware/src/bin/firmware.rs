//! `firmware`: the board on a PC. Owns one controller (built from the host's `Hello`),
//! talks to the world only through protocol frames over iceoryx2 shared memory
//! (`protocol_shm::ShmLink`, board end), and contains no world or simulator code: the
//! control loop is the no_std [`firmware::control_loop::ControlLoop`] behind the small
//! [`firmware::link::Link`] trait, implemented here for `ShmLink` by [`BoardLink`].
//!
//! ```text
//! firmware --run NAME [--root PATH] [--wait busy-poll|blocking|adaptive[:<n>us]]
//!          [--timeout-ms MS] [--host-timeout MS] [--connect-timeout MS]
//!          [--host-pid PID] [--warmup-ticks K] [--count-allocs]
//! firmware --stdio                  # byte stream on stdin/stdout (COBS + CRC frames)
//! firmware --serial PATH[@BAUD]     # byte stream on a serial port or pseudo-terminal
//! ```
//! The two byte-stream modes run the same [`firmware::link::StreamLink`] as the
//! freestanding image and a board's UART (module `stream`): they answer every frame,
//! keep serving after `Shutdown` (a board awaits the next `Hello`) and exit 0 when the
//! host closes the stream, 1 on a link error, 0 on SIGINT/SIGTERM, printing one summary
//! line on stderr.
//! - `--timeout-ms`: the link's own deadline (send backpressure); default 2000.
//! - `--connect-timeout`: how long to wait for the host to attach; default 10000.
//! - `--host-timeout`: after this long without a frame the host is looked up (iceoryx2's
//!   node state, 0.2–0.5 ms a look, repeated every receive slice of 50 ms while the
//!   silence lasts); if its node is dead or absent the runner exits 3 with a message
//!   saying so. Default 500.
//! - `--host-pid PID`: the host's process (host-sim passes its own). Checked after
//!   every receive slice (50 ms) and every attach slice, in every state, connected or
//!   not: once that process is gone (or a zombie, or this runner, started as its
//!   child, was re-parented away from it) the runner closes its end and exits 3 within
//!   one slice. Cheap (`getppid`/`kill(pid, 0)`: no allocation, no file system).
//!   Without it, a host that dies before it attached is noticed by its dead node (a
//!   look every attach slice); one that never started is only noticed at
//!   `--connect-timeout`.
//! - A 179–512-byte frame (larger than any message; `protocol::MAX_FRAME` is 178) is
//!   answered `Fault{BadFrame, detail: 2}` (too long) and counted as rejected, like
//!   any undecodable frame; frames of another publisher than the host's on the
//!   run's service are dropped by the link and counted (exit line).
//! - Fault schedule (test hook): `CRILL_FIRMWARE_FAULT` / `CRILL_FIRMWARE_FAULT_DIR`,
//!   module `faults`.
//! - `--warmup-ticks K`: ticks after which the steady state starts for the heap report
//!   below; default [`WARMUP_TICKS`].
//! - `--count-allocs`: print the heap report line below at exit (counting is always on;
//!   the line is opt-in so that runs spawned by experiments keep stderr quiet).
//!
//! **Stack.** The link and the controller live on one thread with a fixed
//! [`CONTROL_STACK`]-byte (64 KiB) stack (`ShmLink` is not `Send`: it must be opened on
//! the thread that uses it; the control loop's own 3 KiB are boxed once at start-up so
//! they do not take from that stack); the main thread only parses arguments, starts that thread
//! and prints the outcome. Every frame — receive, the control loop's handling, the
//! reply — runs on those 64 KiB. Four rare calls into iceoryx2 need far more (opening
//! the node, services and ports overflows 64 KiB: iceoryx2 keeps its config and paths
//! on the stack): opening the link, waiting for the host, the host look-up after
//! `--host-timeout` of silence, and closing the link; also connecting to a publisher
//! that joined the incoming service (a second process injecting frames: the link
//! checks before every look for a sample, one shared-memory read, and connects through
//! the runner set with `ShmLink::set_connect_runner`, even in the middle of a receive
//! wait; iceoryx2 would otherwise connect inside `receive`). Those run on a separate
//! [`DEEP_STACK`]-byte stack segment mapped for the call on the same thread
//! (`stacker::grow`), never per tick. A stack overflow aborts the process (guard page),
//! so a run that completes shows the per-frame path fits in 64 KiB.
//!
//! **Heap report.** A counting global allocator (always on: one relaxed atomic add per
//! allocation, counting every thread of the process) lets the runner say on stderr at
//! exit, as one line (with `--count-allocs`):
//!
//! ```text
//! firmware: heap: start-up A allocations (until tick K), steady state S allocations in T ticks (F frames, I idle waits)
//! ```
//! *start-up* is everything from process start until the reply to the `K`-th tick has
//! been sent (arguments, the link, the handshake, the first `K` ticks); *steady state*
//! is everything after that until the reply to `Shutdown` has been sent (or the run
//! ended otherwise), and `T` the ticks stepped in it. With the project's service type
//! (`protocol_shm::service::Pooled`) `S` is 0: no allocation per tick, per checkpoint
//! frame or per idle receive. The line is printed only if a steady state began.
//!
//! Exit status: 0 after the host's `Shutdown`, or on SIGINT/SIGTERM (handled here;
//! iceoryx2's own signal handling is disabled by the link, every resource of this end is
//! removed on the way out); 1 on a link error; 2 on a usage error; 3 when the host is
//! gone (died or closed its end without `Shutdown`), did not attach, or the control
//! thread could not start.

use std::alloc::{GlobalAlloc, Layout, System};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

use firmware::control_loop::{ControlLoop, Counters, Exit};
use firmware::controllers::AnyController;
use firmware::link::Link;
use protocol::Message;
use protocol_shm::{LinkConfig, Role, ShmError, ShmLink};

#[path = "firmware/faults.rs"]
mod faults;
#[path = "firmware/stream.rs"]
mod stream;

use faults::{Phase, Schedule};

/// Ticks before the steady state of the heap report begins (the first ticks may
/// connect ports and map segments lazily).
const WARMUP_TICKS: u64 = 16;
/// Longest single receive wait, so signals and a dead host are noticed promptly.
const SLICE: Duration = Duration::from_millis(50);
/// Stack of the control thread (link, handshake, every tick).
const CONTROL_STACK: usize = 64 * 1024;
/// Stack segment for the rare deep iceoryx2 calls (module docs, "Stack").
const DEEP_STACK: usize = 2 * 1024 * 1024;

/// Runs `f` on a [`DEEP_STACK`] segment of this thread's (module docs, "Stack").
fn deep<R>(f: impl FnOnce() -> R) -> R {
    stacker::grow(DEEP_STACK, f)
}

static STOP: AtomicBool = AtomicBool::new(false);
/// Allocations (alloc, alloc_zeroed, realloc) of every thread since the process began.
static ALLOCS: AtomicU64 = AtomicU64::new(0);

/// The system allocator, counting every allocation.
struct Counting;

// The std runner's only unsafe code, allowed here and in the two signal functions below
// (the package denies `unsafe_code`; the library forbids it): a `GlobalAlloc` impl and
// libc's signal calls cannot be written without it.
// SAFETY: forwards every call to `System` unchanged; only adds a relaxed counter.
#[allow(unsafe_code)]
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

extern "C" fn on_signal(_sig: libc::c_int) {
    STOP.store(true, Ordering::Relaxed);
}

/// SIGINT/SIGTERM set [`STOP`]; no SA_RESTART, so a blocking wait returns early.
#[allow(unsafe_code)] // libc's sigaction (see `Counting`)
fn install_signal_flag() {
    for sig in [libc::SIGINT, libc::SIGTERM] {
        // SAFETY: a zeroed sigaction whose handler only stores to an atomic is
        // async-signal-safe; the pointers passed are valid for the call.
        unsafe {
            let mut action: libc::sigaction = core::mem::zeroed();
            action.sa_sigaction = on_signal as *const () as usize;
            libc::sigemptyset(&mut action.sa_mask);
            libc::sigaction(sig, &action, core::ptr::null_mut());
        }
    }
}

/// Blocks SIGINT/SIGTERM on the calling thread (the main thread, after the control
/// thread started with them unblocked), so the kernel delivers them to the control
/// thread and interrupts its blocking wait at once.
#[allow(unsafe_code)] // libc's pthread_sigmask (see `Counting`)
fn block_signals_here() {
    // SAFETY: a sigset built by sigemptyset/sigaddset; pthread_sigmask gets valid
    // pointers (the old set is not wanted).
    unsafe {
        let mut set: libc::sigset_t = core::mem::zeroed();
        libc::sigemptyset(&mut set);
        libc::sigaddset(&mut set, libc::SIGINT);
        libc::sigaddset(&mut set, libc::SIGTERM);
        libc::pthread_sigmask(libc::SIG_BLOCK, &set, core::ptr::null_mut());
    }
}

/// Why the board link gave up.
#[derive(Debug)]
enum BoardError {
    /// SIGINT/SIGTERM.
    Stopped,
    /// No frame for `silent` and the host's node is dead or absent.
    HostDead { silent: Duration },
    /// The host closed its end without `Shutdown`.
    HostClosed,
    /// The host's process (`--host-pid`) is gone.
    HostExited { pid: u32, silent: Duration },
    /// Anything else on the link.
    Link(ShmError),
}

/// The heap counts of one run (module docs, "Heap report").
#[derive(Debug, Default, Clone, Copy)]
struct HeapReport {
    /// Allocations until the steady state began (`None`: it never began).
    startup: Option<u64>,
    /// The tick after which it began.
    warmup: u64,
    /// Allocations in the steady state.
    steady: u64,
    /// Ticks stepped in the steady state.
    ticks: u64,
    /// Frames received in the steady state.
    frames: u64,
    /// Receive slices that ended without a frame in the steady state.
    idle: u64,
}

/// First byte of an encoded message of each kind we watch for: postcard writes the
/// variant index as a varint, and every index is below 128 (checked in `main`).
#[derive(Clone, Copy)]
struct Tags {
    motor: u8,
    shutdown: u8,
}

impl Tags {
    fn new() -> Option<Tags> {
        let mut buf = [0u8; protocol::MAX_FRAME];
        let mut first = |m: &Message| {
            let n = protocol::encode(m, &mut buf).ok()?;
            buf.get(..n)?.first().copied().filter(|b| *b < 0x80)
        };
        Some(Tags {
            motor: first(&Message::Motor(protocol::MotorCommand::default()))?,
            shutdown: first(&Message::Shutdown)?,
        })
    }
}

/// [`Link`] for the board end of a [`ShmLink`]: receives in [`SLICE`]s, checks the
/// stop flag and, after `host_timeout` of silence, whether the host is still alive.
/// Watches the replies it sends to count ticks for the heap report.
struct BoardLink {
    link: ShmLink,
    host_timeout: Duration,
    host: HostWatch,
    /// The fault schedule (test hook), if one is set.
    faults: Option<Schedule>,
    /// Frames larger than the control loop's buffer, answered as too long.
    oversize: u64,
    last_frame: Instant,
    tags: Tags,
    warmup_ticks: u64,
    /// Ticks answered (Motor replies sent).
    ticks: u64,
    frames: u64,
    idle: u64,
    /// `(ALLOCS, ticks, frames, idle)` when the steady state began.
    steady_from: Option<(u64, u64, u64, u64)>,
    /// The report, fixed when the Shutdown reply went out (or at the end).
    report: Option<HeapReport>,
}

impl BoardLink {
    /// Fixes the heap report now (first call wins).
    fn close_report(&mut self) {
        let now = ALLOCS.load(Ordering::Relaxed);
        if self.report.is_none() {
            self.report = Some(match self.steady_from {
                Some((allocs, ticks, frames, idle)) => HeapReport {
                    startup: Some(allocs),
                    warmup: self.warmup_ticks,
                    steady: now.saturating_sub(allocs),
                    ticks: self.ticks - ticks,
                    frames: self.frames - frames,
                    idle: self.idle - idle,
                },
                None => HeapReport::default(),
            });
        }
    }
}

impl Link for BoardLink {
    type Error = BoardError;

    fn send(&mut self, frame: &[u8]) -> Result<(), BoardError> {
        match self.link.send(frame) {
            Ok(()) => {}
            Err(ShmError::PeerGone { .. }) => return Err(BoardError::HostClosed),
            Err(e) => return Err(BoardError::Link(e)),
        }
        match frame.first() {
            Some(&t) if t == self.tags.motor => {
                self.ticks += 1;
                if self.steady_from.is_none() && self.ticks >= self.warmup_ticks {
                    let allocs = ALLOCS.load(Ordering::Relaxed);
                    self.steady_from = Some((allocs, self.ticks, self.frames, self.idle));
                }
            }
            Some(&t) if t == self.tags.shutdown => self.close_report(),
            _ => {}
        }
        Ok(())
    }

    fn recv(&mut self, buf: &mut [u8]) -> Result<Option<usize>, BoardError> {
        if STOP.load(Ordering::Relaxed) {
            return Err(BoardError::Stopped);
        }
        // A publisher that joined (or left) the incoming service is connected on the
        // deep stack by the link itself, inside the receive (`set_connect_runner`).
        let received = self.link.recv(buf, SLICE);
        let got = match received {
            Ok(n) => Ok(n),
            // Larger than any message: drop it in place; the control loop answers it
            // as too long (`n > buf.len()`, see `firmware::link::Link::recv`).
            Err(ShmError::BufferTooSmall { len, .. }) => {
                self.oversize += 1;
                self.link
                    .recv_with(Duration::ZERO, |f| f.len())
                    .map(|n| n.max(len))
            }
            Err(e) => Err(e),
        };
        match got {
            Ok(n) => {
                self.frames += 1;
                self.last_frame = Instant::now();
                if let (Some(f), Some(frame)) = (self.faults.as_mut(), buf.get(..n)) {
                    f.at_request(frame);
                }
                Ok(Some(n))
            }
            Err(ShmError::Timeout { .. }) | Err(ShmError::Interrupted { .. }) => {
                self.idle += 1;
                if STOP.load(Ordering::Relaxed) {
                    return Err(BoardError::Stopped);
                }
                let silent = self.last_frame.elapsed();
                if let Some(pid) = self.host.gone() {
                    return Err(BoardError::HostExited { pid, silent });
                }
                if silent >= self.host_timeout && !deep(|| self.link.peer_alive()) {
                    return Err(BoardError::HostDead { silent });
                }
                Ok(None)
            }
            Err(ShmError::PeerGone { .. }) => Err(BoardError::HostClosed),
            Err(e) => Err(BoardError::Link(e)),
        }
    }
}

/// Watches the host's process (`--host-pid`), without allocating.
#[derive(Clone, Copy, Debug)]
struct HostWatch {
    /// The host's pid, if given.
    pid: Option<u32>,
    /// Whether this process was started as the host's child (then re-parenting is
    /// the exact, immediate sign of its death; pid reuse cannot fool it).
    child: bool,
}

impl HostWatch {
    #[allow(unsafe_code)] // libc's getppid (see `Counting`)
    fn new(pid: Option<u32>) -> HostWatch {
        // SAFETY: getppid has no preconditions.
        let parent = unsafe { libc::getppid() };
        HostWatch {
            pid,
            child: pid.is_some_and(|p| i64::from(parent) == i64::from(p)),
        }
    }

    /// The host's pid once its process is gone.
    #[allow(unsafe_code)] // libc's getppid and kill (see `Counting`)
    fn gone(&self) -> Option<u32> {
        let pid = self.pid?;
        let raw = libc::pid_t::try_from(pid).ok()?;
        let gone = if self.child {
            // SAFETY: getppid has no preconditions.
            unsafe { libc::getppid() != raw }
        } else {
            // SAFETY: kill with signal 0 only checks that the process exists.
            let missing = unsafe { libc::kill(raw, 0) } != 0
                && std::io::Error::last_os_error().raw_os_error() == Some(libc::ESRCH);
            missing || is_zombie(pid)
        };
        gone.then_some(pid)
    }
}

/// Whether `/proc/<pid>/stat` says the process is a zombie (dead, not yet reaped).
fn is_zombie(pid: u32) -> bool {
    let mut path = [0u8; 32];
    let mut w = path.as_mut_slice();
    if std::io::Write::write_fmt(&mut w, format_args!("/proc/{pid}/stat")).is_err() {
        return false;
    }
    let len = 32 - w.len();
    let Some(p) = path.get(..len).and_then(|b| std::str::from_utf8(b).ok()) else {
        return false;
    };
    let mut buf = [0u8; 512];
    let Ok(n) = std::fs::File::open(p).and_then(|mut f| std::io::Read::read(&mut f, &mut buf))
    else {
        return false;
    };
    let stat = buf.get(..n).unwrap_or_default();
    // "pid (comm) S ...": the state follows the last ')'.
    stat.iter()
        .rposition(|b| *b == b')')
        .and_then(|i| stat.get(i + 2))
        .is_some_and(|s| *s == b'Z')
}

/// Settings from the command line.
struct Args {
    cfg: LinkConfig,
    host_timeout: Duration,
    connect_timeout: Duration,
    host_pid: Option<u32>,
    warmup_ticks: u64,
    /// `--count-allocs`: print the heap report at exit.
    report_heap: bool,
    /// The fault schedule from the environment (test hook, module `faults`).
    faults: Option<Schedule>,
}

/// What the control thread hands back to `main`.
enum Outcome {
    /// The link could not be opened or the host did not attach.
    NoLink { code: u8, message: String },
    /// The control loop ran.
    Ran {
        exit: Exit<BoardError>,
        counters: Counters,
        heap: HeapReport,
        /// Frames of another publisher than the host's, dropped by the link.
        foreign: u64,
        /// Frames too large for the control loop's buffer (answered as too long).
        oversize: u64,
    },
}

/// The control thread: opens the board end, runs the no_std control loop until it
/// exits, closes the link (removing this end's resources). Runs on [`CONTROL_STACK`].
fn control(args: Args, tags: Tags) -> Outcome {
    let run = args.cfg.run.clone();
    // A host that opened its end and died before this process started left a dead node
    // (looked at before opening: creating our node may clean it away).
    if let Ok(n) = deep(|| protocol_shm::run_nodes(&args.cfg))
        && n.dead > 0
        && n.alive == 0
    {
        let _ = deep(|| protocol_shm::cleanup_stale(&args.cfg));
        return Outcome::NoLink {
            code: 3,
            message: format!(
                "firmware ({run}): the host is gone before it attached (its node is dead); \
                 exiting"
            ),
        };
    }
    let mut link = match deep(|| ShmLink::open(Role::Board, &args.cfg)) {
        Ok(l) => l,
        Err(e) => {
            return Outcome::NoLink {
                code: 1,
                message: format!("firmware ({run}): cannot open the link: {e}"),
            };
        }
    };
    // Connections to a publisher that joined the incoming service (a second process
    // injecting frames) are made on the deep stack, even inside a receive wait.
    link.set_connect_runner(|f| deep(f));
    let host = HostWatch::new(args.host_pid);
    let mut faults = args.faults;
    if let Some(f) = faults.as_mut() {
        f.at(Phase::Attach);
    }
    if let Err(message) = attach(&mut link, args.connect_timeout, host) {
        deep(|| drop(link));
        return Outcome::NoLink {
            code: 3,
            message: format!("firmware ({run}): {message}"),
        };
    }
    let mut board = BoardLink {
        link,
        host_timeout: args.host_timeout,
        host,
        faults,
        oversize: 0,
        last_frame: Instant::now(),
        tags,
        warmup_ticks: args.warmup_ticks.max(1),
        ticks: 0,
        frames: 0,
        idle: 0,
        steady_from: None,
        report: None,
    };
    // Boxed once at start-up: the control loop's 3 KiB (AnyController, the size of its
    // largest kind) stay off the 64 KiB stack that iceoryx2's deepest per-frame path
    // (a send that connects a new subscriber) also needs.
    let mut control: Box<ControlLoop<AnyController>> = Box::new(ControlLoop::new());
    let exit = control.run(&mut board);
    if let (Exit::Shutdown, Some(f)) = (&exit, board.faults.as_mut()) {
        f.at(Phase::Exit);
    }
    board.close_report();
    let foreign = deep(|| board.link.foreign().frames);
    let oversize = board.oversize;
    let heap = board.report.unwrap_or_default();
    // Dropping the link removes this end's resources.
    deep(|| drop(board));
    Outcome::Ran {
        exit,
        counters: *control.counters(),
        heap,
        foreign,
        oversize,
    }
}

/// Waits for the host in [`SLICE`]s up to `--connect-timeout`; between slices: a
/// signal, the host's process gone (`--host-pid`), or a dead node and no alive one in
/// the run (the host died before this end found it) end the wait at once.
fn attach(link: &mut ShmLink, connect_timeout: Duration, host: HostWatch) -> Result<(), String> {
    let start = Instant::now();
    loop {
        let left = connect_timeout.saturating_sub(start.elapsed());
        match deep(|| link.wait_for_peer(left.min(SLICE))) {
            Ok(()) => return Ok(()),
            Err(e) if left <= SLICE => return Err(format!("the host did not attach: {e}")),
            Err(_) => {}
        }
        if STOP.load(Ordering::Relaxed) {
            return Err("stopped by a signal before the host attached; link closed".into());
        }
        if let Some(pid) = host.gone() {
            return Err(format!(
                "the host (pid {pid}) is gone before it attached; exiting after {} ms",
                start.elapsed().as_millis()
            ));
        }
        let nodes = deep(|| link.other_nodes());
        if nodes.dead > 0 && nodes.alive == 0 {
            return Err(format!(
                "the host is gone before it attached (its node is dead); exiting after {} ms",
                start.elapsed().as_millis()
            ));
        }
    }
}

fn usage(msg: &str) -> ExitCode {
    eprintln!("firmware: {msg}");
    eprintln!(
        "usage: firmware --run NAME [--root PATH] [--wait busy-poll|blocking|adaptive[:<n>us]] \
         [--timeout-ms MS] [--host-timeout MS] [--connect-timeout MS] [--host-pid PID] \
         [--warmup-ticks K] [--count-allocs]"
    );
    ExitCode::from(2)
}

fn millis(v: Option<String>, flag: &str) -> Result<Duration, String> {
    v.and_then(|s| s.parse::<u64>().ok())
        .map(Duration::from_millis)
        .ok_or_else(|| format!("{flag} needs a whole number of milliseconds"))
}

fn parse() -> Result<Args, String> {
    let (cfg, rest) = LinkConfig::from_args(std::env::args().skip(1)).map_err(|e| e.to_string())?;
    let mut args = Args {
        cfg,
        host_timeout: Duration::from_millis(500),
        connect_timeout: Duration::from_secs(10),
        host_pid: None,
        faults: Schedule::from_env()?,
        warmup_ticks: WARMUP_TICKS,
        report_heap: false,
    };
    let mut it = rest.into_iter();
    while let Some(arg) = it.next() {
        match arg.as_str() {
            "--host-timeout" => args.host_timeout = millis(it.next(), "--host-timeout")?,
            "--host-pid" => {
                args.host_pid = Some(
                    it.next()
                        .and_then(|s| s.parse().ok())
                        .filter(|p| *p > 0)
                        .ok_or("--host-pid needs a process id")?,
                );
            }
            "--connect-timeout" => {
                args.connect_timeout = millis(it.next(), "--connect-timeout")?;
            }
            "--warmup-ticks" => {
                args.warmup_ticks = it
                    .next()
                    .and_then(|s| s.parse().ok())
                    .ok_or("--warmup-ticks needs a whole number")?;
            }
            "--count-allocs" => args.report_heap = true,
            other => return Err(format!("unknown argument {other:?}")),
        }
    }
    Ok(args)
}

fn main() -> ExitCode {
    let mut argv = std::env::args().skip(1).peekable();
    if let Some(mode) = argv.peek().filter(|a| *a == "--stdio" || *a == "--serial") {
        let serial = mode == "--serial";
        argv.next();
        install_signal_flag();
        return if serial {
            match argv.next() {
                Some(spec) => stream::serve_serial(&spec),
                None => usage("--serial needs a port: --serial PATH[@BAUD]"),
            }
        } else {
            stream::serve_stdio()
        };
    }
    let args = match parse() {
        Ok(a) => a,
        Err(e) => return usage(&e),
    };
    let Some(tags) = Tags::new() else {
        eprintln!("firmware: a message tag does not fit one byte (protocol changed)");
        return ExitCode::FAILURE;
    };
    let run = args.cfg.run.clone();
    let report_heap = args.report_heap;
    install_signal_flag();
    let thread = std::thread::Builder::new()
        .name("control".into())
        .stack_size(CONTROL_STACK)
        .spawn(move || control(args, tags));
    block_signals_here();
    let outcome = match thread.map(|h| h.join()) {
        Ok(Ok(o)) => o,
        Ok(Err(_)) => {
            eprintln!("firmware ({run}): the control thread panicked");
            return ExitCode::FAILURE;
        }
        Err(e) => {
            eprintln!("firmware ({run}): cannot start the control thread: {e}");
            return ExitCode::from(3);
        }
    };
    let (exit, c, heap, foreign, oversize) = match outcome {
        Outcome::NoLink { code, message } => {
            eprintln!("{message}");
            return ExitCode::from(code);
        }
        Outcome::Ran {
            exit,
            counters,
            heap,
            foreign,
            oversize,
        } => (exit, counters, heap, foreign, oversize),
    };
    if let Some(startup) = heap.startup.filter(|_| report_heap) {
        eprintln!(
            "firmware: heap: start-up {startup} allocations (until tick {}), steady state {} \
             allocations in {} ticks ({} frames, {} idle waits)",
            heap.warmup, heap.steady, heap.ticks, heap.frames, heap.idle
        );
    }
    let code = match exit {
        Exit::Shutdown => ExitCode::SUCCESS,
        Exit::Idle { timeouts } => {
            eprintln!("firmware ({run}): idle for {timeouts} receive timeouts");
            ExitCode::from(3)
        }
        Exit::Link(BoardError::Stopped) => {
            eprintln!("firmware ({run}): stopped by a signal; link closed");
            ExitCode::SUCCESS
        }
        Exit::Link(BoardError::HostDead { silent }) => {
            eprintln!(
                "firmware ({run}): the host is gone (no frame for {} ms and its node is \
                 dead or absent); exiting",
                silent.as_millis()
            );
            ExitCode::from(3)
        }
        Exit::Link(BoardError::HostExited { pid, silent }) => {
            eprintln!(
                "firmware ({run}): the host (pid {pid}) is gone (last frame {} ms ago); exiting",
                silent.as_millis()
            );
            ExitCode::from(3)
        }
        Exit::Link(BoardError::HostClosed) => {
            eprintln!("firmware ({run}): the host closed the link without Shutdown; exiting");
            ExitCode::from(3)
        }
        Exit::Link(BoardError::Link(e)) => {
            eprintln!("firmware ({run}): link failed: {e}");
            ExitCode::FAILURE
        }
    };
    if c.rejected_frames > 0 || c.out_of_sequence > 0 || c.bad_shapes > 0 {
        eprintln!(
            "firmware ({run}): rejected {} undecodable ({oversize} too long), {} \
             out-of-sequence, {} misshapen frames",
            c.rejected_frames, c.out_of_sequence, c.bad_shapes
        );
    }
    if foreign > 0 {
        eprintln!(
            "firmware ({run}): dropped {foreign} frames of another publisher than the host's"
        );
    }
    code
}
