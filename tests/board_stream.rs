//! The board on a byte stream: the freestanding image over a pipe, the runner over a
//! pseudo-terminal pair, a board on a "serial port" (a pty slave); lossless and lossy
//! links give the in-process run bit for bit; a bad peer never stops the board; a board
//! process that crashes or hangs is restarted from its checkpoint.

use std::time::Duration;

use firmware::control_loop::ControlLoop;
use firmware::controllers::AnyController;
use firmware::link::StreamLink;
use host_sim::footprint::{image_sizes, parse_stack_report};
use host_sim::link::{
    self, Carrier, InProc, LinkError, LinkFaults, LinkStats, RunResult, StreamTransport, Transport,
};
use integration_tests::{assert_same_run, firmware_bin, image_bin, signal, spec, stream_options};
use protocol::Message;

fn inproc(variant: &str, ticks: u32, every: Option<u32>) -> RunResult {
    let (spec, mut opts) = spec("merge", variant, 0, ticks);
    opts.checkpoint_every = every;
    link::run(&mut InProc::new(), &spec, &opts).expect("inproc run")
}

fn over(t: &mut dyn Transport, variant: &str, ticks: u32, every: Option<u32>) -> RunResult {
    let (spec, mut opts) = spec("merge", variant, 0, ticks);
    opts.checkpoint_every = every;
    link::run(t, &spec, &opts).expect("run over the byte stream")
}

/// The counter `name` of a board's exit report (`… repeats 3 crc_drops 1 …`).
fn counter(report: &str, name: &str) -> Option<u64> {
    let mut words = report.split_whitespace();
    while let Some(w) = words.next() {
        if w == name {
            return words.next()?.parse().ok();
        }
    }
    None
}

#[test]
fn the_image_is_a_static_executable_without_libc() {
    let s = image_sizes(&image_bin()).expect("the image is an ELF file");
    assert!(s.executable, "not an executable (PIE or shared object)");
    assert!(
        !s.dynamic,
        "the image has a dynamic section or an interpreter"
    );
    assert!(
        s.undefined.is_empty(),
        "undefined symbols: {:?}",
        s.undefined
    );
    assert!(s.code_bytes > 0 && s.writable_bytes > 0, "{s:?}");
}

#[test]
fn pipe_to_the_image_equals_inproc_bit_for_bit() {
    for variant in ["merge-v1", "crill-mlp"] {
        let a = inproc(variant, 1500, None);
        let mut t = StreamTransport::open(Carrier::Pipe, &stream_options(image_bin()))
            .expect("the image starts");
        let b = over(&mut t, variant, 1500, None);
        assert_eq!(b.transport, "pipe");
        assert!(b.clean_shutdown, "{variant}: no Shutdown answer");
        assert_same_run(&a, &b, variant);
        // (A late reply on a loaded machine may be re-sent: harmless, not checked.)
        let link = b.link.expect("a byte stream counts");
        assert_eq!(link.crc_drops + link.bad_frames, 0, "{variant}: {link:?}");
        let report = t.close().expect("the image reports at exit");
        let (used, size) = parse_stack_report(&report).expect("a stack report");
        assert!(used > 0 && used < size, "{report}");
    }
}

#[test]
fn pty_to_the_runner_equals_inproc_bit_for_bit() {
    let a = inproc("merge-v1", 800, None);
    let mut t = StreamTransport::open(Carrier::Pty, &stream_options(firmware_bin()))
        .expect("the runner starts on a pty");
    let b = over(&mut t, "merge-v1", 800, None);
    assert_eq!(b.transport, "pty");
    assert_same_run(&a, &b, "merge-v1 over a pty");
}

/// The error model of the acceptance test: bit error rate 1e-4, dropped bytes and
/// duplicated frames, both ways.
#[test]
fn a_lossy_pipe_gives_the_lossless_run_bit_for_bit() {
    let a = inproc("merge-v1", 2000, Some(500));
    let mut o = stream_options(image_bin());
    o.faults = Some(LinkFaults {
        seed: 11,
        ..LinkFaults::LOSSY
    });
    let mut t = StreamTransport::open(Carrier::Pipe, &o).expect("the image starts");
    let b = over(&mut t, "merge-v1", 2000, Some(500));
    assert_same_run(&a, &b, "merge-v1 over a lossy pipe");
    assert!(b.faults.is_empty(), "no restart is needed: {:?}", b.faults);
    let l: LinkStats = b.link.expect("a byte stream counts");
    assert!(
        l.flipped_bits > 0 && l.dropped_bytes > 0 && l.duplicated_frames > 0,
        "{l:?}"
    );
    assert!(
        l.retries > 0 && l.crc_drops > 0 && l.stale_replies > 0,
        "{l:?}"
    );
    let report = t.close().expect("the image reports at exit");
    // Requests re-sent after a lost reply were answered from the cache, not stepped
    // again: the board stepped exactly the run's ticks.
    assert!(
        counter(&report, "repeats").is_some_and(|r| r > 0),
        "{report}"
    );
    assert_eq!(
        counter(&report, "ticks"),
        Some(u64::from(b.ticks)),
        "{report}"
    );
    assert!(
        counter(&report, "crc_drops").is_some_and(|r| r > 0),
        "{report}"
    );
}

#[test]
fn a_lossy_pty_at_an_emulated_megabaud_gives_the_lossless_run() {
    let a = inproc("crill-mlp", 300, None);
    let mut o = stream_options(firmware_bin());
    o.baud = Some(1_000_000);
    o.faults = Some(LinkFaults {
        ber: 1e-3,
        seed: 5,
        ..LinkFaults::LOSSY
    });
    let mut t = StreamTransport::open(Carrier::Pty, &o).expect("the runner starts on a pty");
    assert_eq!(t.name(), "pty@1000000");
    let b = over(&mut t, "crill-mlp", 300, None);
    assert_same_run(&a, &b, "crill-mlp over a lossy 1 Mbaud pty");
    assert!(b.link.is_some_and(|l| l.retries > 0), "{:?}", b.link);
}

/// Kills (or stops) the board process at the `at`-th exchange.
struct FaultAt {
    inner: StreamTransport,
    at: u64,
    n: u64,
    sig: &'static str,
    done: bool,
}

impl Transport for FaultAt {
    fn exchange(&mut self, request: &Message) -> Result<Message, LinkError> {
        self.n += 1;
        if self.n == self.at
            && !self.done
            && let Some(pid) = self.inner.board_pid()
        {
            self.done = true;
            signal(pid, self.sig);
        }
        self.inner.exchange(request)
    }
    fn name(&self) -> &str {
        self.inner.name()
    }
    fn restart(&mut self) -> Result<(), LinkError> {
        self.inner.restart()
    }
    fn link_stats(&self) -> Option<LinkStats> {
        self.inner.link_stats()
    }
}

#[test]
fn a_board_that_crashes_or_hangs_is_restarted_from_its_checkpoint() {
    let a = inproc("merge-v1", 1500, Some(200));
    for sig in ["KILL", "STOP"] {
        let mut o = stream_options(image_bin());
        o.give_up_after = Duration::from_millis(1500);
        let mut t = FaultAt {
            inner: StreamTransport::open(Carrier::Pipe, &o).expect("the image starts"),
            at: 700,
            n: 0,
            sig,
            done: false,
        };
        let b = over(&mut t, "merge-v1", 1500, Some(200));
        assert_same_run(&a, &b, &format!("merge-v1, board SIG{sig} mid-run"));
        assert_eq!(b.faults.len(), 1, "SIG{sig}: one restart: {:?}", b.faults);
        let f = &b.faults[0];
        assert!(
            f.restored_to > 0 && f.restored_to.is_multiple_of(200),
            "{f:?}"
        );
        assert_eq!(t.inner.restarts(), 1);
    }
}

#[test]
fn a_bad_peer_never_stops_the_board() {
    for board in [image_bin(), firmware_bin()] {
        let mut t = StreamTransport::open(Carrier::Pipe, &stream_options(board.clone()))
            .expect("the board starts");
        let mut garbage = Vec::new();
        let mut x = 0x1234_5678_u32;
        for _ in 0..100_000 {
            x ^= x << 13;
            x ^= x >> 17;
            x ^= x << 5;
            garbage.push((x >> 24) as u8);
        }
        // A flood of random bytes, frames over the limit, truncated and bad-CRC frames.
        t.send_raw(&garbage).expect("the board reads garbage");
        t.send_raw(&[0x55; 5000]).expect("over the limit");
        t.send_raw(&[0]).expect("delimiter");
        let mut frame = [0u8; protocol::MAX_COBS_FRAME];
        let n = protocol::encode_cobs(&Message::Shutdown, &mut frame).expect("encode");
        let mut bad = frame[..n].to_vec();
        bad[1] ^= 0x40;
        t.send_raw(&bad).expect("bad CRC");
        t.send_raw(&frame[..n - 2]).expect("truncated");
        t.send_raw(&[0]).expect("delimiter");
        // The board still serves a whole run after all that.
        let a = inproc("crill-mlp", 300, None);
        let b = over(&mut t, "crill-mlp", 300, None);
        assert_same_run(&a, &b, &format!("{} after garbage", board.display()));
        let report = t.close().expect("the board reports at exit");
        let drops: u64 = ["crc_drops", "cobs_drops", "overlong_drops"]
            .iter()
            .filter_map(|c| counter(&report, c))
            .sum();
        assert!(drops >= 3, "{}: {report}", board.display());
        assert!(
            counter(&report, "overlong_drops").is_some_and(|d| d >= 1),
            "{report}"
        );
    }
}

/// A std serial port as an `embedded-io` UART for the in-test board.
struct Port(serialport::TTYPort);

impl embedded_io::ErrorType for Port {
    type Error = std::io::Error;
}

impl embedded_io::Read for Port {
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, std::io::Error> {
        use std::io::Read;
        loop {
            match self.0.read(buf) {
                Err(e) if e.kind() == std::io::ErrorKind::TimedOut => {}
                // EIO: no one has the slave end open (yet): wait for the host.
                Err(e) if e.raw_os_error() == Some(5) => {
                    std::thread::sleep(Duration::from_millis(1));
                }
                other => return other,
            }
        }
    }
}

impl embedded_io::Write for Port {
    fn write(&mut self, buf: &[u8]) -> Result<usize, std::io::Error> {
        std::io::Write::write(&mut self.0, buf)
    }
    fn flush(&mut self) -> Result<(), std::io::Error> {
        std::io::Write::flush(&mut self.0)
    }
}

#[test]
fn the_serial_carrier_drives_a_board_on_a_serial_port() {
    use serialport::SerialPort as _;
    // The "board": the no_std control loop over the master end of a pty pair, on a
    // thread of this test; host-sim opens the slave end as its serial port.
    let (master, slave) = serialport::TTYPort::pair().expect("a pseudo-terminal pair");
    let path = slave.name().expect("slave name");
    let board = std::thread::spawn(move || {
        let mut link = StreamLink::new(Port(master));
        let mut cl: Box<ControlLoop<AnyController>> = Box::new(ControlLoop::new());
        let _ = cl.run(&mut link);
        cl.counters().ticks
    });
    let a = inproc("merge-v1", 400, None);
    let carrier = Carrier::Serial {
        path: path.into(),
        baud: 115_200,
    };
    let mut t = StreamTransport::open(carrier, &stream_options(firmware_bin()))
        .expect("the serial port opens");
    let b = over(&mut t, "merge-v1", 400, None);
    assert!(b.transport.starts_with("serial:"), "{}", b.transport);
    assert_same_run(&a, &b, "merge-v1 over a serial port");
    drop(t);
    drop(slave);
    let ticks = board.join().expect("the board thread ends");
    assert_eq!(ticks, b.ticks, "the board stepped every tick once");
}

/// `host-sim experiment merge` over a pipe to the image, over a pty pair, and over a
/// lossy pipe: the report's figures are those of `--transport inproc`, bit for bit.
#[test]
fn experiment_merge_over_byte_streams_equals_inproc() {
    let run = |extra: &[&str]| -> serde_json::Value {
        let out = std::process::Command::new(integration_tests::host_sim_bin())
            .args([
                "experiment",
                "merge",
                "--runs",
                "2",
                "--variants",
                "merge-v1,crill-mlp",
            ])
            .args([
                "--tick-limit",
                "2500",
                "--jobs",
                "2",
                "--quiet",
                "--json",
                "-",
            ])
            .arg("--board")
            .arg(image_bin())
            .arg("--firmware")
            .arg(firmware_bin())
            .args(extra)
            .output()
            .expect("host-sim runs");
        assert!(
            out.status.success(),
            "{extra:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        serde_json::from_slice(&out.stdout).expect("JSON report")
    };
    let strip = |mut v: serde_json::Value| {
        for variant in v["variants"].as_array_mut().expect("variants") {
            variant.as_object_mut().expect("object").remove("link");
        }
        v["variants"].clone()
    };
    let base = run(&["--transport", "inproc"]);
    assert!(
        base["variants"][0].get("link").is_none(),
        "no link stats in-process"
    );
    for extra in [
        &["--transport", "pipe"][..],
        &["--transport", "pty"],
        &["--transport", "pipe", "--link-faults", "lossy"],
    ] {
        let got = run(extra);
        let links = got["variants"][0]["link"]
            .as_array()
            .cloned()
            .unwrap_or_default();
        assert_eq!(links.len(), 2, "{extra:?}: per-run link stats in the JSON");
        if extra.contains(&"lossy") {
            assert!(
                links.iter().all(|l| l["retries"].as_u64() > Some(0)),
                "{extra:?}: {links:?}"
            );
        }
        assert_eq!(
            strip(got),
            strip(base.clone()),
            "{extra:?} differs from inproc"
        );
    }
}

/// `host-sim footprint`'s board figures for merge-v1, measured on its own image over a
/// full run: within the board budget (8 KiB of RAM, 64 KiB of code), and the stack
/// holds at least the controller (main owns it).
#[test]
fn merge_v1_fits_the_board_budget_on_its_image() {
    use host_sim::footprint::{self, MERGE_V1_CODE_BUDGET, MERGE_V1_RAM_BUDGET};
    let dir = integration_tests::image_dir();
    let kind = protocol::ControllerKind::MergeV1;
    let image = footprint::image_for(&dir, kind).expect("an image for merge-v1");
    assert!(
        image.ends_with("firmware-image-merge-v1"),
        "its own image: {}",
        image.display()
    );
    let sizes = image_sizes(&image).expect("ELF sizes");
    let m = footprint::measure_board(kind, &image, 3000).expect("a measured session");
    assert!(m.ticks > 1000, "a full run: {m:?}");
    let stat = sizes.writable_bytes - m.stack_reserved;
    let ram = stat + m.stack_bytes;
    let state = firmware::controllers::MergeV1::STATE_BYTES as u64;
    assert!(
        m.stack_bytes > state,
        "{m:?}: the controller lives on main's stack"
    );
    assert!(
        ram <= MERGE_V1_RAM_BUDGET,
        "RAM {ram} bytes (static {stat}, stack {m:?})"
    );
    assert!(
        sizes.code_bytes <= MERGE_V1_CODE_BUDGET,
        "code {} bytes",
        sizes.code_bytes
    );
    // The CLI reports the same figures, with every key the JSON promises.
    let out = std::process::Command::new(integration_tests::host_sim_bin())
        .args(["footprint", "--json", "-", "--images"])
        .arg(&dir)
        .output()
        .expect("host-sim footprint runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON");
    let c = v["controllers"]
        .as_array()
        .and_then(|a| a.iter().find(|c| c["name"] == "merge-v1"))
        .expect("merge-v1 listed");
    for k in [
        "state_bytes",
        "stack_bytes",
        "static_bytes",
        "code_bytes",
        "ram_bytes",
    ] {
        assert!(c[k].as_u64().is_some(), "{k} missing: {c}");
    }
    assert_eq!(c["ram_bytes"].as_u64(), Some(ram), "{c}");
    assert_eq!(c["code_bytes"].as_u64(), Some(sizes.code_bytes), "{c}");
}
