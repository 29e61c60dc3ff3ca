//! The board and the host against a dead or misbehaving peer, with real processes:
//! a firmware whose host is gone exits within 1 s in every state (connected or not,
//! with or without `--host-pid`); a 179–512-byte frame is answered `Fault BadFrame`
//! (too long) and the board goes on; frames injected by a second publisher (garbage, a
//! stray `Sensor`, a stray `Hello`, an oversize frame) on both services are dropped
//! and counted, and the run equals the undisturbed one.
//!
//! Timing: the host is killed, then the firmware's exit is polled every 5 ms; the
//! figure includes the reaping and the polling (≤ 5 ms) and is printed. The bound
//! asserted is 1 s; the runner's own detection is one 50 ms slice with `--host-pid`
//! and `--host-timeout` (500 ms) + one slice without it, so the margin absorbs a
//! loaded 2-core machine's scheduling delays.

use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use host_sim::link::{self, InProc, ShmTransport};
use integration_tests::{assert_same_run, firmware_bin, shm_options, signal, spec};
use protocol::{
    ControllerConfig, ControllerKind, FaultCode, Hello, MAX_FRAME, Message, SensorFrame,
};
use protocol_shm::{FRAME_CAPACITY, LinkConfig, Role, ShmLink};

/// Starts `test-host --mode MODE` for `cfg` (not waiting for it).
fn spawn_host(cfg: &LinkConfig, mode: &str) -> Child {
    Command::new(env!("CARGO_BIN_EXE_test-host"))
        .args(cfg.to_args())
        .args(["--mode", mode])
        .stdout(Stdio::piped())
        .spawn()
        .expect("spawn test host")
}

/// Waits for the test host's `ready` line.
fn ready(h: &mut Child, what: &str) {
    let mut line = String::new();
    BufReader::new(h.stdout.take().expect("stdout"))
        .read_line(&mut line)
        .expect("read host");
    assert_eq!(
        line.trim(),
        "ready",
        "{what}: the test host did not get ready"
    );
}

fn firmware(cfg: &LinkConfig, host_pid: Option<u32>) -> Child {
    let mut c = Command::new(firmware_bin());
    c.args(cfg.to_args())
        .args(["--connect-timeout", "60000"])
        .stderr(Stdio::piped());
    if let Some(p) = host_pid {
        c.args(["--host-pid", &p.to_string()]);
    }
    c.spawn().expect("spawn firmware")
}

/// Kills `host` (SIGKILL, reaped), then measures until `fw` exits (cap 30 s).
fn exit_after_host_death(mut host: Child, fw: &mut Child) -> (Duration, Option<i32>, String) {
    signal(host.id(), "KILL");
    let t = Instant::now();
    let _ = host.wait();
    let status = loop {
        if let Some(s) = fw.try_wait().expect("try_wait") {
            break s;
        }
        if t.elapsed() > Duration::from_secs(30) {
            let _ = fw.kill();
            let _ = fw.wait();
            panic!("the firmware did not exit within 30 s of its host's death");
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    let took = t.elapsed();
    let mut err = String::new();
    if let Some(mut e) = fw.stderr.take() {
        let _ = std::io::Read::read_to_string(&mut e, &mut err);
    }
    (took, status.code(), err)
}

fn check_fast(what: &str, took: Duration, code: Option<i32>, err: &str, cfg: &LinkConfig) {
    eprintln!(
        "{what}: the firmware exited {} ms after its host's death",
        took.as_millis()
    );
    assert_eq!(code, Some(3), "{what}: {err}");
    assert!(err.contains("is gone"), "{what}: {err}");
    assert!(
        took < Duration::from_secs(1),
        "{what}: the firmware took {took:?} to notice its dead host: {err}"
    );
    protocol_shm::cleanup_stale(cfg).expect("cleanup");
    let left = protocol_shm::run_resources(cfg);
    assert!(left.is_empty(), "{what}: left {left:?}");
}

#[test]
fn board_exits_within_1s_of_its_host_death_after_the_handshake() {
    for with_pid in [true, false] {
        let what = format!("connected, --host-pid {with_pid}");
        let cfg = LinkConfig::unique("gone-conn");
        let mut h = spawn_host(&cfg, "handshake");
        let mut fw = firmware(&cfg, with_pid.then(|| h.id()));
        ready(&mut h, &what);
        std::thread::sleep(Duration::from_millis(200));
        let (took, code, err) = exit_after_host_death(h, &mut fw);
        check_fast(&what, took, code, &err, &cfg);
    }
}

#[test]
fn board_exits_within_1s_of_its_host_death_before_the_host_attached() {
    // The host never opened its end: only --host-pid can tell.
    let cfg = LinkConfig::unique("gone-none");
    let mut h = spawn_host(&cfg, "none");
    ready(&mut h, "never attached");
    let mut fw = firmware(&cfg, Some(h.id()));
    std::thread::sleep(Duration::from_millis(300));
    assert!(fw.try_wait().expect("try_wait").is_none(), "exited early");
    let (took, code, err) = exit_after_host_death(h, &mut fw);
    check_fast("never attached, --host-pid", took, code, &err, &cfg);
}

#[test]
fn board_started_after_its_host_died_exits_within_1s_without_host_pid() {
    // The host opened its end and died before the firmware started: its dead node.
    let cfg = LinkConfig::unique("gone-dead");
    let mut h = spawn_host(&cfg, "open");
    ready(&mut h, "dead node");
    signal(h.id(), "KILL");
    let _ = h.wait();
    let t = Instant::now();
    let mut fw = firmware(&cfg, None);
    let status = loop {
        if let Some(s) = fw.try_wait().expect("try_wait") {
            break s;
        }
        assert!(
            t.elapsed() < Duration::from_secs(30),
            "the firmware waits for a host that is dead"
        );
        std::thread::sleep(Duration::from_millis(5));
    };
    let took = t.elapsed();
    let mut err = String::new();
    if let Some(mut e) = fw.stderr.take() {
        let _ = std::io::Read::read_to_string(&mut e, &mut err);
    }
    // Includes the firmware's own start-up (opening the link), measured from its spawn.
    check_fast("dead node, started late", took, status.code(), &err, &cfg);
}

/// A host end with the firmware attached.
fn attached() -> (ShmLink, Child, LinkConfig) {
    let cfg = LinkConfig::unique("oversize");
    let mut link = ShmLink::open(Role::Host, &cfg).expect("open");
    let fw = firmware(&cfg, None);
    link.wait_for_peer(Duration::from_secs(60)).expect("attach");
    (link, fw, cfg)
}

fn ask(link: &mut ShmLink, frame: &[u8]) -> Message {
    link.send(frame).expect("send");
    let mut rx = [0u8; FRAME_CAPACITY];
    let n = link.recv(&mut rx, Duration::from_secs(30)).expect("reply");
    protocol::decode(&rx[..n]).expect("decode reply")
}

#[test]
fn oversize_frames_are_answered_too_long_and_the_board_goes_on() {
    let (mut link, mut fw, cfg) = attached();
    for len in [MAX_FRAME + 1, 300, FRAME_CAPACITY] {
        match ask(&mut link, &vec![0x02u8; len]) {
            Message::Fault(f) => {
                assert_eq!(f.code, FaultCode::BadFrame, "{len} bytes");
                assert_eq!(f.detail, 2, "{len} bytes: detail is not TooLong");
            }
            other => panic!("{len} bytes: expected Fault, got {other:?}"),
        }
    }
    // Still serving: a handshake and a clean Shutdown.
    let hello = Hello::new(1, ControllerKind::CrillMlp, ControllerConfig::default(), 3);
    let mut tx = [0u8; MAX_FRAME];
    let n = protocol::encode(&Message::Hello(hello), &mut tx).expect("encode");
    assert!(matches!(ask(&mut link, &tx[..n]), Message::HelloAck(_)));
    let n = protocol::encode(&Message::Shutdown, &mut tx).expect("encode");
    assert!(matches!(ask(&mut link, &tx[..n]), Message::Shutdown));
    let st = fw.wait().expect("wait");
    let mut err = String::new();
    if let Some(mut e) = fw.stderr.take() {
        let _ = std::io::Read::read_to_string(&mut e, &mut err);
    }
    assert!(st.success(), "firmware exit {st}: {err}");
    assert!(err.contains("rejected 3 undecodable (3 too long)"), "{err}");
    drop(link);
    assert!(protocol_shm::run_resources(&cfg).is_empty());
}

/// Publishes junk on the services of `cfg`'s run that `roles` publish on, from its own
/// node, until `stop`.
fn injector(
    cfg: LinkConfig,
    roles: Vec<Role>,
    stop: Arc<AtomicBool>,
) -> std::thread::JoinHandle<u64> {
    std::thread::spawn(move || {
        use iceoryx2::prelude::*;
        let mut iox = iceoryx2::config::Config::default();
        let root = cfg.iceoryx2_root();
        iox.global.set_root_path(
            &iceoryx2::prelude::Path::new(root.to_str().expect("utf-8").as_bytes()).expect("root"),
        );
        iox.global.prefix = FileName::new(cfg.iceoryx2_prefix().as_bytes()).expect("prefix");
        let node = NodeBuilder::new()
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .config(&iox)
            .create::<ipc::Service>()
            .expect("injector node");
        let publisher = |role: Role| {
            let name = ServiceName::new(&cfg.service_name(role)).expect("name");
            node.service_builder(&name)
                .publish_subscribe::<[u8]>()
                .open()
                .expect("open service")
                .publisher_builder()
                .initial_max_slice_len(FRAME_CAPACITY)
                .backpressure_strategy(BackpressureStrategy::DiscardData)
                .create()
                .expect("second publisher")
        };
        let publishers: Vec<_> = roles.iter().map(|r| publisher(*r)).collect();
        let mut frames: Vec<Vec<u8>> = vec![vec![0xff, 0xfe, 0x00], vec![0x02; 300]];
        let mut buf = [0u8; MAX_FRAME];
        for m in [
            Message::Sensor(SensorFrame::default()),
            Message::Hello(Hello::new(
                9,
                ControllerKind::Me,
                ControllerConfig::default(),
                9,
            )),
            Message::Shutdown,
        ] {
            let n = protocol::encode(&m, &mut buf).expect("encode");
            frames.push(buf[..n].to_vec());
        }
        let mut sent = 0u64;
        while !stop.load(Ordering::Relaxed) {
            for f in &frames {
                for p in &publishers {
                    if let Ok(s) = p.loan_slice_uninit(f.len()) {
                        let _ = s.write_from_slice(f).send();
                        sent += 1;
                    }
                }
            }
            std::thread::sleep(Duration::from_millis(2));
        }
        sent
    })
}

#[test]
fn frames_injected_by_a_second_publisher_into_the_host_are_skipped_and_counted() {
    injected(&[Role::Board]);
}

#[test]
fn frames_injected_by_a_second_publisher_into_the_board_are_skipped_and_counted() {
    injected(&[Role::Board, Role::Host]);
}

fn injected(roles: &[Role]) {
    let (spec, opts) = spec("merge", "me", 0, 600);
    let clean = link::run(&mut InProc::new(), &spec, &opts).expect("inproc run");
    let dir = tempfile::tempdir().expect("tmp");
    let log = dir.path().join("firmware.log");
    let mut o = shm_options();
    o.stderr_to = Some(log.clone());
    let mut t = ShmTransport::spawn(&o).expect("firmware");
    let stop = Arc::new(AtomicBool::new(false));
    let inj = injector(t.link_config().clone(), roles.to_vec(), Arc::clone(&stop));
    // Let the injector attach before the run starts.
    std::thread::sleep(Duration::from_millis(300));
    let r = link::run(&mut t, &spec, &opts);
    stop.store(true, Ordering::Relaxed);
    let sent = inj.join().expect("injector");
    let fw_log = || std::fs::read_to_string(&log).unwrap_or_default();
    let r = r.unwrap_or_else(|e| panic!("the run failed: {e}; firmware: {}", fw_log()));
    assert!(sent > 0, "nothing was injected");
    assert!(
        r.faults.is_empty(),
        "{:?}; firmware: {}",
        r.faults,
        fw_log()
    );
    assert_same_run(&clean, &r, "injected");
    let stats = r.link.expect("the link counted the injected frames");
    assert!(stats.foreign_frames > 0, "{stats:?}");
    assert_eq!(stats.foreign_pid, Some(std::process::id()), "{stats:?}");
    let text = stats.misbehaviour().expect("a misbehaviour line");
    assert!(text.contains("another publisher"), "{text}");
    let cfg = t.link_config().clone();
    drop(t);
    let fw = std::fs::read_to_string(&log).unwrap_or_default();
    assert!(
        !roles.contains(&Role::Host) || fw.contains("frames of another publisher than the host's"),
        "the board did not count them: {fw}"
    );
    assert!(protocol_shm::run_resources(&cfg).is_empty());
}
