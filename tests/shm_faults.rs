//! Faults with two real processes: the firmware killed mid-run (recovered from the last
//! checkpoint, bit-identical to the undisturbed run), the host killed (the firmware
//! exits with a clear message), a peer speaking another protocol version (refused
//! with a clear error on both sides), garbage frames (counted and rejected).

use std::io::{BufRead, BufReader, Read};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use host_sim::link::faults::{FaultConfig, FaultInjector};
use host_sim::link::{self, DriverError, InProc, LinkError, ShmTransport, Transport};
use integration_tests::{firmware_bin, shm_options, spec, trajectory_bits};
use protocol::{
    ControllerConfig, ControllerKind, FaultCode, Hello, MAX_FRAME, Message, PROTOCOL_VERSION,
};
use protocol_shm::{LinkConfig, Role, ShmLink};

/// Kills the firmware process (SIGKILL, by pid) before exchange number `at`.
struct KillAt {
    inner: ShmTransport,
    at: u64,
    n: u64,
    killed: Vec<u32>,
}

fn kill9(pid: u32) {
    let st = Command::new("kill")
        .args(["-9", &pid.to_string()])
        .status()
        .expect("run kill");
    assert!(st.success(), "kill -9 {pid} failed");
}

impl Transport for KillAt {
    fn exchange(&mut self, request: &Message) -> Result<Message, LinkError> {
        self.n += 1;
        if self.n == self.at
            && let Some(pid) = self.inner.firmware_pid()
        {
            kill9(pid);
            self.killed.push(pid);
        }
        self.inner.exchange(request)
    }
    fn name(&self) -> &str {
        self.inner.name()
    }
    fn restart(&mut self) -> Result<(), LinkError> {
        self.inner.restart()
    }
}

#[test]
fn killed_firmware_recovers_from_checkpoint_bit_identically() {
    let (spec, mut opts) = spec("merge", "merge-v2", 0, 1200);
    opts.checkpoint_every = Some(250);
    let clean = link::run(&mut InProc::new(), &spec, &opts).expect("inproc run");
    let mut t = KillAt {
        inner: ShmTransport::spawn(&shm_options()).expect("firmware process"),
        at: 700,
        n: 0,
        killed: Vec::new(),
    };
    let r = link::run(&mut t, &spec, &opts).expect("the run completes despite the kill");
    assert_eq!(t.killed.len(), 1, "the firmware was killed once");
    assert_eq!(t.inner.restarts(), 1);
    assert_eq!(r.faults.len(), 1, "one fault recorded: {:?}", r.faults);
    let f = &r.faults[0];
    assert!(f.restored_to > 0 && f.restored_to % 250 == 0, "{f:?}");
    assert_eq!(f.replayed, f.tick - f.restored_to);
    assert!(
        f.replayed <= 250 + 1,
        "lost more than one checkpoint interval: {f:?}"
    );
    assert!(
        f.error.contains("died") || f.error.contains("gone"),
        "{}",
        f.error
    );
    assert_eq!(r.ticks, clean.ticks);
    assert_eq!(r.signals, clean.signals, "learning differs after recovery");
    assert_eq!(r.motor, clean.motor);
    assert_eq!(trajectory_bits(&r), trajectory_bits(&clean));
    let cfg = t.inner.link_config().clone();
    drop(t);
    assert!(protocol_shm::run_resources(&cfg).is_empty());
}

#[test]
fn killed_host_makes_firmware_exit_with_a_clear_message() {
    let cfg = LinkConfig::unique("hostdeath");
    let mut host = Command::new(env!("CARGO_BIN_EXE_test-host"))
        .args(cfg.to_args())
        .stdout(Stdio::piped())
        .spawn()
        .expect("spawn test host");
    let mut fw = Command::new(firmware_bin())
        .args(cfg.to_args())
        .args(["--host-timeout", "300", "--connect-timeout", "60000"])
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn firmware");
    let mut line = String::new();
    BufReader::new(host.stdout.take().expect("stdout"))
        .read_line(&mut line)
        .expect("read host");
    assert_eq!(line.trim(), "ready", "the handshake completed");
    kill9(host.id());
    let _ = host.wait();
    let start = Instant::now();
    let status = loop {
        if let Some(s) = fw.try_wait().expect("try_wait") {
            break s;
        }
        if start.elapsed() > Duration::from_secs(60) {
            let _ = fw.kill();
            panic!("the firmware did not exit within 60 s of the host's death");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let mut err = String::new();
    fw.stderr
        .take()
        .expect("stderr")
        .read_to_string(&mut err)
        .expect("read stderr");
    assert_eq!(status.code(), Some(3), "stderr: {err}");
    assert!(err.contains("the host is gone"), "stderr: {err}");
    // The dead host's resources are removed at the next start (here: explicitly).
    protocol_shm::cleanup_stale(&cfg).expect("cleanup");
    let left = protocol_shm::run_resources(&cfg);
    assert!(left.is_empty(), "left behind: {left:?}");
}

#[test]
fn wrong_protocol_version_is_refused_by_the_firmware() {
    let cfg = LinkConfig::unique("version");
    let mut link = ShmLink::open(Role::Host, &cfg).expect("open");
    let mut fw = Command::new(firmware_bin())
        .args(cfg.to_args())
        .args(["--connect-timeout", "60000"])
        .spawn()
        .expect("spawn firmware");
    link.wait_for_peer(Duration::from_secs(60)).expect("attach");
    let mut hello = Hello::new(1, ControllerKind::CrillMlp, ControllerConfig::default(), 1);
    hello.version = PROTOCOL_VERSION.wrapping_add(1);
    let mut tx = [0u8; MAX_FRAME];
    let n = protocol::encode(&Message::Hello(hello), &mut tx).expect("encode");
    link.send(&tx[..n]).expect("send");
    let mut rx = [0u8; protocol_shm::FRAME_CAPACITY];
    let n = link.recv(&mut rx, Duration::from_secs(30)).expect("reply");
    match protocol::decode(&rx[..n]).expect("decode") {
        Message::Fault(f) => {
            assert_eq!(f.code, FaultCode::VersionMismatch);
            assert_eq!(f.detail, u32::from(PROTOCOL_VERSION));
            let text = link::describe_fault(&f);
            assert!(text.contains("version"), "{text}");
        }
        other => panic!("expected a Fault, got {other:?}"),
    }
    // Garbage and truncated frames are answered with BadFrame, never crash the board.
    for junk in [&[0xffu8, 0xff, 0xff][..], &tx[..n.saturating_sub(3).max(1)]] {
        link.send(junk).expect("send junk");
        let m = link.recv(&mut rx, Duration::from_secs(30)).expect("reply");
        match protocol::decode(&rx[..m]).expect("decode") {
            Message::Fault(f) => assert_eq!(f.code, FaultCode::BadFrame),
            other => panic!("expected BadFrame, got {other:?}"),
        }
    }
    let n = protocol::encode(&Message::Shutdown, &mut tx).expect("encode");
    link.send(&tx[..n]).expect("send");
    let _ = link.recv(&mut rx, Duration::from_secs(30));
    let st = fw.wait().expect("wait");
    assert!(st.success(), "firmware exit {st:?}");
    drop(link);
    assert!(protocol_shm::run_resources(&cfg).is_empty());
}

/// Hands back the real board's `HelloAck` with another version.
struct WrongAck(ShmTransport);

impl Transport for WrongAck {
    fn exchange(&mut self, request: &Message) -> Result<Message, LinkError> {
        match self.0.exchange(request)? {
            Message::HelloAck(mut a) => {
                a.version = a.version.wrapping_add(1);
                Ok(Message::HelloAck(a))
            }
            m => Ok(m),
        }
    }
    fn name(&self) -> &str {
        "wrong-ack"
    }
}

#[test]
fn host_refuses_a_hello_ack_of_another_version() {
    let (spec, opts) = spec("merge", "me", 0, 10);
    let mut t = WrongAck(ShmTransport::spawn(&shm_options()).expect("firmware"));
    let err = link::run(&mut t, &spec, &opts).expect_err("refused");
    assert!(matches!(err, DriverError::Handshake(_)), "{err:?}");
    let text = err.to_string();
    assert!(text.contains("version"), "{text}");
}

#[test]
fn dropped_frames_over_shm_are_recovered_by_a_new_firmware_bit_identically() {
    let (spec, mut opts) = spec("merge", "me", 0, 900);
    opts.checkpoint_every = Some(200);
    let clean = link::run(&mut InProc::new(), &spec, &opts).expect("inproc run");
    let cfg = FaultConfig {
        seed: 3,
        after: 1,
        limit: Some(2),
        drop: 4,
        ..FaultConfig::default()
    };
    let mut t = FaultInjector::new(ShmTransport::spawn(&shm_options()).expect("firmware"), cfg);
    let r = link::run(&mut t, &spec, &opts).expect("the run completes");
    assert_eq!(t.stats().dropped, 2, "{:?}", t.stats());
    assert_eq!(r.faults.len(), 2, "{:?}", r.faults);
    assert_eq!(
        t.inner().restarts(),
        2,
        "a new firmware process per dropped frame"
    );
    assert_eq!(r.signals, clean.signals);
    assert_eq!(r.motor, clean.motor);
    assert_eq!(trajectory_bits(&r), trajectory_bits(&clean));
    let cfg = t.inner().link_config().clone();
    drop(t);
    assert!(protocol_shm::run_resources(&cfg).is_empty());
}

#[test]
fn garbage_truncated_and_reordered_frames_over_shm_are_counted_and_never_crash_the_firmware() {
    let (spec, opts) = spec("merge", "crill-mlp", 0, 400);
    let mut total_truncated = 0;
    let mut checked = 0;
    for seed in 0..6u64 {
        let dir = tempfile::tempdir().expect("tmp dir");
        let log = dir.path().join(format!("faults-{seed}.log"));
        let mut o = shm_options();
        o.stderr_to = Some(log.clone());
        let cfg = FaultConfig {
            seed,
            after: 1,
            truncate: 6,
            garbage: 4,
            duplicate: 4,
            corrupt: 4,
            corrupt_reply: 4,
            ..FaultConfig::default()
        };
        let mut t = FaultInjector::new(ShmTransport::spawn(&o).expect("firmware"), cfg);
        let r = link::run(&mut t, &spec, &opts);
        let s = t.stats();
        total_truncated += s.truncated;
        match &r {
            Ok(res) => assert_eq!(res.ticks, 400, "seed {seed}"),
            Err(e) => {
                assert!(s.injected() > 0, "seed {seed}: error without a fault: {e}");
                assert!(!e.to_string().is_empty());
            }
        }
        // The firmware survived all of it: it still answers a clean Shutdown (unless a
        // damaged frame happened to be a valid Shutdown and it already left).
        let pid = t.inner().firmware_pid();
        let bye = t.inner_mut().exchange(&Message::Shutdown);
        let cfg_link = t.inner().link_config().clone();
        drop(t);
        let text = std::fs::read_to_string(&log).unwrap_or_default();
        assert!(
            !text.contains("panicked") && !text.contains("overflow"),
            "seed {seed}: the firmware crashed: {text}"
        );
        if matches!(bye, Ok(Message::Shutdown)) && s.truncated > 0 {
            checked += 1;
            let rejected: u64 = text
                .lines()
                .find_map(|l| l.split("rejected ").nth(1))
                .and_then(|rest| rest.split_whitespace().next())
                .and_then(|n| n.parse().ok())
                .unwrap_or(0);
            assert!(
                rejected >= s.truncated,
                "seed {seed} (pid {pid:?}): the firmware counted {rejected} undecodable \
                 frames, {} were truncated: {text}",
                s.truncated
            );
        }
        let left = protocol_shm::run_resources(&cfg_link);
        assert!(left.is_empty(), "seed {seed}: left {left:?}");
    }
    assert!(total_truncated > 0, "no seed truncated a frame");
    assert!(checked > 0, "no seed let the firmware report its counts");
}
