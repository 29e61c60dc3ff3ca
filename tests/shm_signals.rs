//! Ctrl-C and SIGTERM with real processes: `host-sim experiment … --transport shm`
//! interrupted mid-run exits promptly with a message, its firmware processes exit too,
//! and no shared-memory resource of their runs is left; the firmware runner on SIGINT
//! or SIGTERM closes its end (the host sees `PeerGone`), exits 0 with a message and
//! leaves nothing behind.

use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use integration_tests::{
    assert_firmwares_gone_and_clean, children_named, firmware_bin, host_sim_bin, signal,
};
use integration_tests::{stderr_of, wait_exit};
use protocol::{ControllerConfig, ControllerKind, Hello, MAX_FRAME, Message};
use protocol_shm::{FRAME_CAPACITY, LinkConfig, Role, ShmError, ShmLink, WaitStrategy};

#[test]
fn ctrl_c_stops_host_sim_and_its_firmware_and_leaves_no_shm_resources() {
    let tmp = tempfile::tempdir().expect("tmp dir");
    let out = tmp.path().join("report");
    let mut host = Command::new(host_sim_bin())
        .args(["--firmware"])
        .arg(firmware_bin())
        .args([
            "experiment",
            "merge",
            "--runs",
            "4",
            "--jobs",
            "2",
            "--transport",
            "shm",
            "--quiet",
            "--out",
        ])
        .arg(&out)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn host-sim");
    // Wait until firmware processes run, then let them tick a little.
    let start = Instant::now();
    let firmwares = loop {
        let f = children_named(host.id(), "firmware");
        if !f.is_empty() {
            break f;
        }
        if let Some(st) = host.try_wait().expect("try_wait") {
            panic!(
                "host-sim exited ({st}) before starting a firmware: {}",
                stderr_of(&mut host)
            );
        }
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "no firmware process within 60 s"
        );
        std::thread::sleep(Duration::from_millis(20));
    };
    std::thread::sleep(Duration::from_millis(300));
    // Every firmware seen now or just before the signal (runs may have moved on).
    let mut seen = firmwares;
    for f in children_named(host.id(), "firmware") {
        if !seen.iter().any(|(p, _)| *p == f.0) {
            seen.push(f);
        }
    }
    signal(host.id(), "INT");
    let status = wait_exit(&mut host, Duration::from_secs(30), "host-sim after Ctrl-C");
    let err = stderr_of(&mut host);
    assert!(
        err.contains("interrupted"),
        "host-sim said nothing about the interrupt: {err}"
    );
    assert!(
        status.code().is_some(),
        "host-sim died by a signal: {status}"
    );
    assert_firmwares_gone_and_clean(&seen);
}

/// A host end with the firmware attached and a completed handshake.
fn attached_firmware(wait: WaitStrategy) -> (ShmLink, Child, LinkConfig) {
    let cfg = LinkConfig::unique("sig").with_wait(wait);
    let mut link = ShmLink::open(Role::Host, &cfg).expect("open");
    let fw = Command::new(firmware_bin())
        .args(cfg.to_args())
        .args(["--connect-timeout", "60000"])
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn firmware");
    link.wait_for_peer(Duration::from_secs(60)).expect("attach");
    let hello = Hello::new(1, ControllerKind::CrillMlp, ControllerConfig::default(), 3);
    let mut tx = [0u8; MAX_FRAME];
    let n = protocol::encode(&Message::Hello(hello), &mut tx).expect("encode");
    link.send(&tx[..n]).expect("send Hello");
    let mut rx = [0u8; FRAME_CAPACITY];
    let n = link
        .recv(&mut rx, Duration::from_secs(30))
        .expect("HelloAck");
    assert!(
        matches!(protocol::decode(&rx[..n]), Ok(Message::HelloAck(_))),
        "no HelloAck"
    );
    (link, fw, cfg)
}

fn signal_firmware(sig: &str, wait: WaitStrategy) {
    let (mut link, mut fw, cfg) = attached_firmware(wait);
    // The firmware now waits for the next frame.
    std::thread::sleep(Duration::from_millis(100));
    signal(fw.id(), sig);
    let status = wait_exit(&mut fw, Duration::from_secs(10), "firmware after a signal");
    let err = stderr_of(&mut fw);
    assert!(
        status.success(),
        "SIG{sig} ({wait}): exit {status}, stderr: {err}"
    );
    assert!(err.contains("stopped by a signal"), "SIG{sig}: {err}");
    // The host notices the closed end without waiting for a long deadline.
    let mut rx = [0u8; FRAME_CAPACITY];
    let t = Instant::now();
    let e = link.recv(&mut rx, Duration::from_secs(10)).unwrap_err();
    assert!(matches!(e, ShmError::PeerGone { .. }), "SIG{sig}: {e}");
    assert!(
        t.elapsed() < Duration::from_secs(5),
        "SIG{sig}: noticed late"
    );
    drop(link);
    let left = protocol_shm::run_resources(&cfg);
    assert!(left.is_empty(), "SIG{sig}: left {left:?}");
}

#[test]
fn sigint_and_sigterm_make_the_firmware_close_its_end_and_exit_cleanly() {
    for wait in [WaitStrategy::Blocking, WaitStrategy::default()] {
        signal_firmware("INT", wait);
        signal_firmware("TERM", wait);
    }
}
