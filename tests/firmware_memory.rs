//! Memory bounds of the board: the control loop performs no heap allocation per tick
//! after start-up (a counting global allocator that counts only on the board's thread
//! while it handles a frame), and it runs on a small fixed stack (a 64 KiB thread
//! drives 10,000 closed-loop ticks of every controller kind of the crill, merge and
//! meeden experiments).
//!
//! And the real thing: the `firmware` runner **process** (its control loop on its
//! 64 KiB control thread, its link over iceoryx2 shared memory) counts every allocation
//! of every one of its threads and reports them at exit; over thousands of ticks with
//! checkpoints after its warm-up that count is 0, in every wait strategy.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc;

use firmware::control_loop::ControlLoop;
use firmware::controllers::AnyController;
use host_sim::experiments;
use host_sim::link::{self, LinkError, ShmTransport, Transport};
use integration_tests::{firmware_bin, shm_options, spec};
use protocol::{MAX_FRAME, Message};
use protocol_shm::WaitStrategy;

thread_local! {
    static COUNT_HERE: Cell<bool> = const { Cell::new(false) };
}
static ALLOCS: AtomicU64 = AtomicU64::new(0);

struct Counting;

// SAFETY: forwards to `System`; only counts.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        if COUNT_HERE.with(Cell::get) {
            ALLOCS.fetch_add(1, Ordering::Relaxed);
        }
        // SAFETY: caller's contract.
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        // SAFETY: caller's contract.
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        if COUNT_HERE.with(Cell::get) {
            ALLOCS.fetch_add(1, Ordering::Relaxed);
        }
        // SAFETY: caller's contract.
        unsafe { System.realloc(p, l, n) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Frames handled before counting starts (handshake and the first ticks).
const WARMUP: u32 = 16;

/// A board on its own thread with a `stack`-byte stack, reached through channels of
/// encoded frames. Returns the allocations counted while it handled frames after the
/// warm-up.
struct Chan {
    tx: mpsc::Sender<Vec<u8>>,
    rx: mpsc::Receiver<Vec<u8>>,
}

impl Transport for Chan {
    fn exchange(&mut self, request: &Message) -> Result<Message, LinkError> {
        let mut buf = [0u8; MAX_FRAME];
        let n =
            protocol::encode(request, &mut buf).map_err(|e| LinkError::Encode(e.to_string()))?;
        self.tx
            .send(buf[..n].to_vec())
            .map_err(|_| LinkError::PeerLost {
                detail: "board thread gone".into(),
            })?;
        let reply = self.rx.recv().map_err(|_| LinkError::PeerLost {
            detail: "board thread gone".into(),
        })?;
        protocol::decode(&reply).map_err(|e| LinkError::Decode(e.to_string()))
    }
    fn name(&self) -> &str {
        "thread"
    }
}

fn board_thread(stack: usize) -> (Chan, std::thread::JoinHandle<u64>) {
    let (to_board, board_rx) = mpsc::channel::<Vec<u8>>();
    let (board_tx, from_board) = mpsc::channel::<Vec<u8>>();
    let h = std::thread::Builder::new()
        .stack_size(stack)
        .spawn(move || {
            // The control loop lives on this thread's small stack.
            let mut board: ControlLoop<AnyController> = ControlLoop::new();
            let mut reply = [0u8; MAX_FRAME];
            let mut frames = 0u32;
            let mut counted = 0u64;
            while let Ok(frame) = board_rx.recv() {
                frames += 1;
                let before = ALLOCS.load(Ordering::Relaxed);
                COUNT_HERE.with(|c| c.set(frames > WARMUP));
                let r = board.handle_frame(&frame, &mut reply);
                COUNT_HERE.with(|c| c.set(false));
                counted += ALLOCS.load(Ordering::Relaxed) - before;
                let n = match r {
                    Ok(Some(n)) => n,
                    _ => 0,
                };
                if board_tx.send(reply[..n].to_vec()).is_err() {
                    break;
                }
            }
            counted
        })
        .expect("spawn board thread");
    (
        Chan {
            tx: to_board,
            rx: from_board,
        },
        h,
    )
}

#[test]
fn control_loop_runs_10000_ticks_of_every_controller_on_a_64k_stack_without_allocating() {
    let mut kinds = 0;
    for name in ["crill", "merge", "meeden"] {
        let e = experiments::experiment(name).expect("experiment");
        let (world, _) = experiments::resolve_world(&e, None, None).expect("world");
        for v in &e.variants {
            let mut opts = experiments::run_options(&e, 10_000, Some(2_500));
            opts.stop_on_success = false;
            let (mut chan, h) = board_thread(64 * 1024);
            // A run ends when the task is done; new runs (new Hello, same board) until
            // 10,000 ticks were stepped.
            let mut ticks = 0usize;
            let mut index = 0u32;
            while ticks < 10_000 {
                assert!(
                    index < 100,
                    "{}: 100 runs did not reach 10,000 ticks",
                    v.name
                );
                let spec = experiments::run_spec(&world, v, 3, index);
                let r = link::run(&mut chan, &spec, &opts)
                    .unwrap_or_else(|err| panic!("{}: {err}", v.name));
                assert!(r.clean_shutdown, "{}: no Shutdown answer", v.name);
                ticks += r.ticks_run as usize;
                index += 1;
            }
            drop(chan);
            let allocs = h
                .join()
                .expect("the board thread overflowed its stack or panicked");
            assert_eq!(
                allocs, 0,
                "{}: the board allocated while handling frames",
                v.name
            );
            kinds += 1;
        }
    }
    assert!(kinds >= 6, "only {kinds} controller variants exercised");
}

/// The runner's heap report line (see the `firmware` binary's docs):
/// `(start-up allocations, warm-up ticks, steady allocations, steady ticks, frames)`.
fn heap_line(stderr: &str) -> Option<(u64, u64, u64, u64, u64)> {
    let line = stderr.lines().find(|l| l.starts_with("firmware: heap: "))?;
    let nums: Vec<u64> = line
        .split(|c: char| !c.is_ascii_digit())
        .filter(|w| !w.is_empty())
        .filter_map(|w| w.parse().ok())
        .collect();
    match nums[..] {
        [startup, warm, steady, ticks, frames, _idle] => {
            Some((startup, warm, steady, ticks, frames))
        }
        _ => None,
    }
}

#[test]
fn heap_line_parser_reads_the_runners_format() {
    let l = "firmware: heap: start-up 812 allocations (until tick 16), steady state 0 \
             allocations in 2984 ticks (3001 frames, 0 idle waits)";
    assert_eq!(heap_line(l), Some((812, 16, 0, 2984, 3001)));
    assert_eq!(heap_line("firmware: something else"), None);
}

fn runner_heap(wait: WaitStrategy, ticks: u32) -> (u64, u64, u64, u64, u64) {
    let dir = tempfile::tempdir().expect("tmp dir");
    let log = dir.path().join(format!("heap-{}-{ticks}.log", wait.name()));
    let mut o = shm_options().with_wait(wait);
    o.stderr_to = Some(log.clone());
    o.extra_args.push("--count-allocs".into());
    let (spec, mut opts) = spec("merge", "merge-v2", 0, ticks);
    opts.checkpoint_every = Some(500);
    let mut t = ShmTransport::spawn(&o).expect("firmware process");
    let r = link::run(&mut t, &spec, &opts).expect("shm run");
    assert!(r.clean_shutdown, "{wait}: no Shutdown answer");
    assert_eq!(r.ticks, ticks, "{wait}: the run stopped early");
    assert!(r.faults.is_empty(), "{wait}: {:?}", r.faults);
    // Dropping the transport waits for the runner to exit (it prints at exit).
    drop(t);
    let text = std::fs::read_to_string(&log).expect("runner stderr log");
    eprintln!("{wait}: {}", text.trim());
    heap_line(&text).unwrap_or_else(|| {
        panic!(
            "{wait}: no heap line in {text:?} (a stale runner at {}? `cargo test --workspace` \
             rebuilds it; alone, run `cargo build -p firmware` first)",
            firmware_bin().display()
        )
    })
}

#[test]
fn firmware_runner_process_allocates_nothing_per_tick_after_start_up() {
    for (wait, ticks) in [
        (WaitStrategy::default(), 3000),
        (WaitStrategy::Blocking, 3000),
        // Busy-poll can need milliseconds per tick when the machine is loaded.
        (WaitStrategy::BusyPoll, 600),
    ] {
        let (startup, warm, steady, steady_ticks, frames) = runner_heap(wait, ticks);
        assert!(startup > 0, "{wait}: the counter counts nothing?");
        assert_eq!(warm, 16, "{wait}");
        assert_eq!(
            u64::from(ticks) - steady_ticks,
            warm,
            "{wait}: ticks of the steady state"
        );
        // Checkpoint downloads and the Shutdown are frames too.
        assert!(frames > steady_ticks, "{wait}: {frames} frames");
        assert_eq!(
            steady, 0,
            "{wait}: the runner allocated {steady} times in {steady_ticks} ticks after start-up"
        );
    }
}

type Ipc = iceoryx2::prelude::ipc::Service;
/// A watcher: its node and its subscriber.
type Watcher = (
    iceoryx2::node::Node<Ipc>,
    iceoryx2::port::subscriber::Subscriber<Ipc, [u8], ()>,
);

/// Attaches a watcher (a plain `ipc::Service` node subscribing to the firmware's
/// replies, as a Python client would) before exchange `at`.
struct WatchAt {
    inner: ShmTransport,
    at: u64,
    n: u64,
    watcher: Option<Watcher>,
}

impl WatchAt {
    fn attach(&mut self) {
        use iceoryx2::prelude::*;
        let cfg = self.inner.link_config().clone();
        let mut iox = iceoryx2::config::Config::default();
        let root = cfg.iceoryx2_root();
        iox.global.set_root_path(
            &iceoryx2::prelude::Path::new(root.to_str().expect("utf-8 root").as_bytes())
                .expect("root path"),
        );
        iox.global.prefix = FileName::new(cfg.iceoryx2_prefix().as_bytes()).expect("prefix");
        let node = NodeBuilder::new()
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .config(&iox)
            .create::<ipc::Service>()
            .expect("watcher node");
        let name = ServiceName::new(&cfg.service_name(protocol_shm::Role::Board)).expect("name");
        let svc = node
            .service_builder(&name)
            .publish_subscribe::<[u8]>()
            .open()
            .expect("open board-to-host");
        let sub = svc
            .subscriber_builder()
            .buffer_size(4)
            .create()
            .expect("sub");
        self.watcher = Some((node, sub));
    }
}

impl Transport for WatchAt {
    fn exchange(&mut self, request: &Message) -> Result<Message, LinkError> {
        self.n += 1;
        if self.n == self.at {
            self.attach();
        }
        self.inner.exchange(request)
    }
    fn name(&self) -> &str {
        self.inner.name()
    }
}

#[test]
fn a_watcher_attaching_mid_run_fits_the_runners_64k_stack_and_costs_no_ticks() {
    // The firmware's next send opens a connection to the new subscriber: iceoryx2's
    // deepest per-frame path, on the runner's 64 KiB control stack.
    let (spec, opts) = spec("merge", "crill-mlp", 0, 800);
    let clean = link::run(&mut link::InProc::new(), &spec, &opts).expect("inproc");
    let mut t = WatchAt {
        inner: ShmTransport::spawn(&shm_options()).expect("firmware process"),
        at: 300,
        n: 0,
        watcher: None,
    };
    let r = link::run(&mut t, &spec, &opts).expect("the run completes with a watcher");
    assert!(r.faults.is_empty(), "the firmware crashed: {:?}", r.faults);
    assert!(r.clean_shutdown);
    assert_eq!(r.motor, clean.motor);
    let (_node, sub) = t.watcher.take().expect("watcher attached");
    let first = sub
        .receive()
        .expect("receive")
        .expect("the watcher saw replies");
    assert!(
        protocol::decode(first.payload()).is_ok(),
        "a watcher frame decodes"
    );
    drop(first);
    drop(sub);
    // The watcher leaves first (the link's ends clean up iceoryx2's shared counter
    // segment when they are the last nodes of the run).
    drop(_node);
    let cfg = t.inner.link_config().clone();
    drop(t);
    let left = integration_tests::no_resources_left(&cfg);
    assert!(left.is_empty(), "left {left:?}");
}

/// Regression: with host and firmware started together on one core, the firmware's
/// first frames used to open iceoryx2's connections lazily inside `send`/`recv` and
/// overflowed the 64 KiB control stack (now `wait_for_peer` connects eagerly, on the
/// deep stack). Failed 5 times in 6 before the fix.
#[test]
fn firmware_started_together_with_its_host_connects_within_its_64k_stack() {
    use std::io::{BufRead, BufReader};
    use std::process::{Command, Stdio};
    for round in 0..8 {
        let cfg = protocol_shm::LinkConfig::unique("together");
        let mut host = Command::new("taskset")
            .args(["-c", "0", env!("CARGO_BIN_EXE_test-host")])
            .args(cfg.to_args())
            .stdout(Stdio::piped())
            .spawn()
            .expect("spawn test host");
        let mut fw = Command::new("taskset")
            .args(["-c", "0"])
            .arg(integration_tests::firmware_bin())
            .args(cfg.to_args())
            .args(["--host-timeout", "200", "--connect-timeout", "60000"])
            .stderr(Stdio::piped())
            .spawn()
            .expect("spawn firmware");
        let mut line = String::new();
        BufReader::new(host.stdout.take().expect("stdout"))
            .read_line(&mut line)
            .expect("read host");
        let _ = host.kill();
        let _ = host.wait();
        let status = fw.wait().expect("wait firmware");
        let mut err = String::new();
        let _ = std::io::Read::read_to_string(&mut fw.stderr.take().expect("stderr"), &mut err);
        assert_eq!(
            line.trim(),
            "ready",
            "round {round}: no handshake; firmware: {err}"
        );
        assert!(!err.contains("overflowed"), "round {round}: {err}");
        assert_eq!(status.code(), Some(3), "round {round}: {err}");
        let _ = protocol_shm::cleanup_stale(&cfg);
        let left = protocol_shm::run_resources(&cfg);
        assert!(left.is_empty(), "round {round}: left {left:?}");
    }
}
