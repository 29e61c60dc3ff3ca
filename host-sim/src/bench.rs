//! `host-sim bench`: the closed loop in-process and over shared memory (each wait
//! strategy), against a raw iceoryx2 ping-pong of a same-sized payload, in one run on
//! this machine.
//!
//! The in-process figure (`inproc_ticks_per_s`, `inproc_tick_us`) is crill-mlp of the
//! merge experiment on crill-lights, run after run on one board, on one core: the
//! median of 5 batches of at least max(`--ticks`, 30,000) ticks each (`ticks`: the
//! median batch's; `inproc_batches_ticks_per_s`: every batch, slowest first). The
//! other transports run it once, up to `--ticks`.
//!
//! Keys of `--json`: `ticks`, `inproc_ticks_per_s`, `inproc_tick_us`,
//! `shm_ticks_per_s` / `shm_rtt_us` / `baseline_rtt_us` / `meets_target` per strategy
//! (`busy-poll`, `blocking`, `adaptive`), each RTT as `{p50, p99, max}` in µs, and
//! `payload_bytes` (the encoded sensor frame's length, the baseline's payload).
//! Target per strategy: shm p50 round trip ≤ 2 × (baseline p50 + in-process tick time).
//!
//! `transports`: the same run over every transport — `inproc`, `shm` (adaptive wait),
//! `pipe` (the freestanding image, else the runner in `--stdio` mode; `pipe_board`
//! names it), `pty@115200` and `pty@1000000` (the runner on a pseudo-terminal pair at
//! an emulated UART rate; `--slow-ticks` ticks, default 300) — each with `ticks`,
//! `ticks_per_s` and `rtt_us {p50, p99, max}` of the sensor exchange. `pipe_baseline_rtt_us`
//! is a raw ping-pong of the same bytes (the COBS frame of a sensor frame, `cobs_bytes`)
//! through `cat` over two pipes; `pipe_rtt_ratio` = pipe p50 / baseline p50 (goal ≤ 2,
//! `pipe_meets_target`).
//!
//! `shm_one_run`: what a whole shm experiment of one short run costs
//! ([`ONE_RUN_TICKS`] ticks of crill-mlp, `experiment merge --runs 1 --jobs 1`), against
//! its parts measured on their own: `firmware_start_s` (spawning the firmware runner
//! until it attached), `shm_run_s` (the run over it, handshake to `Shutdown`, and
//! reaping the process), `inproc_one_run_s` (the same experiment in-process: what an
//! experiment costs besides its runs — world, its optimum, worker pool, report — plus a
//! 300-tick run that takes milliseconds) and `shm_one_run_s` (the experiment over shm).
//! Each is the median of [`ONE_RUN_REPS`] interleaved repetitions; `overhead_s` =
//! `shm_one_run_s` − (`inproc_one_run_s` + `firmware_start_s` + `shm_run_s`);
//! `meets_target` when that is at most [`ONE_RUN_SLACK_S`] (no start-up probe: no
//! firmware is started but the run's own).

use std::time::{Duration, Instant};

use protocol::Message;
use protocol_shm::{LinkConfig, RttStats, WaitStrategy};

use crate::experiments;
use crate::link::{
    self, Carrier, InProc, LinkError, RunOptions, RunSpec, ShmOptions, ShmTransport, StreamOptions,
    StreamTransport, Transport,
};

/// `host-sim bench [--ticks N] [--json FILE|-]`.
#[derive(clap::Args, Debug, Clone)]
pub struct BenchArgs {
    /// Closed-loop ticks per measurement.
    #[arg(long, default_value_t = 5_000)]
    pub ticks: u32,
    /// Baseline ping-pong round trips per strategy.
    #[arg(long, default_value_t = 5_000)]
    pub iterations: usize,
    /// Write the JSON to FILE (`-`: stdout).
    #[arg(long, value_name = "FILE")]
    pub json: Option<String>,
    /// Closed-loop ticks over the emulated slow UARTs (pty at 115,200 / 1,000,000 baud).
    #[arg(long, default_value_t = 300)]
    pub slow_ticks: u32,
}

/// Ticks of the run of `shm_one_run`.
pub const ONE_RUN_TICKS: u32 = 300;
/// Repetitions of each `shm_one_run` figure (the median is reported).
pub const ONE_RUN_REPS: usize = 5;
/// What `shm_one_run_s` may exceed its parts by (noise of a shared machine).
pub const ONE_RUN_SLACK_S: f64 = 0.05;

/// Batches of the in-process figure (the median is reported).
const INPROC_BATCHES: usize = 5;
/// The fewest ticks of one in-process batch (about 20 ms on one core).
const INPROC_MIN_BATCH: usize = 30_000;

/// Times every `Sensor` exchange of a run (when `timing`; else it only measures the
/// encoded frame's length).
struct Timed<T> {
    inner: T,
    rtts: Vec<Duration>,
    frame_len: usize,
    timing: bool,
}

impl<T: Transport> Transport for Timed<T> {
    fn exchange(&mut self, request: &Message) -> Result<Message, LinkError> {
        if !matches!(request, Message::Sensor(_)) {
            return self.inner.exchange(request);
        }
        if self.frame_len == 0 {
            let mut b = [0u8; protocol::MAX_FRAME];
            self.frame_len = protocol::encode(request, &mut b).unwrap_or(0);
        }
        if !self.timing {
            return self.inner.exchange(request);
        }
        let t = Instant::now();
        let r = self.inner.exchange(request);
        self.rtts.push(t.elapsed());
        r
    }
    fn name(&self) -> &str {
        self.inner.name()
    }
    fn link_stats(&self) -> Option<link::LinkStats> {
        self.inner.link_stats()
    }
}

fn us(d: Duration) -> f64 {
    d.as_secs_f64() * 1e6
}

fn rtt_json(s: Option<RttStats>) -> serde_json::Value {
    match s {
        Some(s) => serde_json::json!({"p50": us(s.p50), "p99": us(s.p99), "max": us(s.max)}),
        None => serde_json::Value::Null,
    }
}

/// Runs the bench.
///
/// # Errors
/// A run or the baseline failed (message says which).
pub fn run(args: &BenchArgs) -> Result<serde_json::Value, String> {
    let e = experiments::experiment("merge").ok_or("no merge experiment")?;
    let (world, _) = experiments::resolve_world(&e, None, None).map_err(|e| e.to_string())?;
    let v = e.variant("crill-mlp").ok_or("no crill-mlp")?;
    let spec = experiments::run_spec(&world, v, 1, 0);
    let mut opts = experiments::run_options(&e, args.ticks, None);
    opts.stop_on_success = false;

    // Not timed per exchange: the in-process figure is the loop's throughput, without
    // two clock reads per tick (the `transports.inproc` entry has the RTTs).
    let mut inproc = Timed {
        inner: InProc::new(),
        rtts: Vec::new(),
        frame_len: 0,
        timing: false,
    };
    // A run ends when the last light is out (about 3,000 ticks here), so the
    // in-process figure runs the same run again on the same board (a new handshake
    // each time) until a batch of at least `--ticks` (and `INPROC_MIN_BATCH`) ticks is
    // done, `INPROC_BATCHES` times; the figure is the median batch (a shared machine
    // slows some batches, never speeds one up).
    let batch_ticks = (args.ticks as usize).max(INPROC_MIN_BATCH);
    let mut batches = Vec::with_capacity(INPROC_BATCHES);
    for _ in 0..INPROC_BATCHES {
        let t = Instant::now();
        let mut done = 0usize;
        while done < batch_ticks {
            let r = link::run(&mut inproc, &spec, &opts).map_err(|e| format!("inproc: {e}"))?;
            done += (r.ticks_run as usize).max(1);
        }
        batches.push((done as f64, t.elapsed().as_secs_f64()));
    }
    batches.sort_by(|a, b| (a.0 / a.1).total_cmp(&(b.0 / b.1)));
    let (ticks, dt) = batches[INPROC_BATCHES / 2];
    let batch_rates: Vec<f64> = batches.iter().map(|(n, t)| n / t).collect();
    let inproc_tick_us = dt * 1e6 / ticks.max(1.0);
    let payload = inproc.frame_len.max(1);

    let mut per = serde_json::Map::new();
    let mut shm_tps = serde_json::Map::new();
    let mut shm_rtt = serde_json::Map::new();
    let mut base_rtt = serde_json::Map::new();
    let mut meets = serde_json::Map::new();
    for wait in WaitStrategy::ALL {
        let name = match wait {
            WaitStrategy::BusyPoll => "busy-poll",
            WaitStrategy::Blocking => "blocking",
            WaitStrategy::Adaptive { .. } => "adaptive",
        };
        let mut t = Timed {
            inner: ShmTransport::spawn(&ShmOptions::from_env().with_wait(wait))
                .map_err(|e| format!("shm {name}: {e}"))?,
            rtts: Vec::new(),
            frame_len: 0,
            timing: true,
        };
        let t0 = Instant::now();
        let r = link::run(&mut t, &spec, &opts).map_err(|e| format!("shm {name}: {e}"))?;
        let tps = f64::from(r.ticks_run) / t0.elapsed().as_secs_f64();
        drop(t.inner);
        let s = RttStats::from_samples(&t.rtts);
        let cfg = LinkConfig::unique("bench-base").with_wait(wait);
        let base = protocol_shm::ping_pong(&cfg, payload, args.iterations).map_err(|e| {
            format!("baseline {name}: {e} (build shm-echo: cargo build --release --workspace)")
        })?;
        let b = RttStats::from_samples(&base);
        let ok = match (s, b) {
            (Some(s), Some(b)) => us(s.p50) <= 2.0 * (us(b.p50) + inproc_tick_us),
            _ => false,
        };
        shm_tps.insert(name.into(), tps.into());
        shm_rtt.insert(name.into(), rtt_json(s));
        base_rtt.insert(name.into(), rtt_json(b));
        meets.insert(name.into(), ok.into());
        per.insert(
            name.into(),
            serde_json::json!({
                "shm_ticks_per_s": tps,
                "shm_rtt_us": rtt_json(s),
                "baseline_rtt_us": rtt_json(b),
                "meets_target": ok,
            }),
        );
    }
    let transports = transports(args, &spec, &opts)?;
    let one_run = one_run_figures()?;
    let mut frame = [0u8; protocol::MAX_COBS_FRAME];
    let sensor = Message::Sensor(
        crate::world::Sim::new(&spec.world, spec.sim_seed)
            .sense()
            .into_frame(0),
    );
    let cobs = protocol::encode_cobs(&sensor, &mut frame).map_err(|e| e.to_string())?;
    let base = pipe_ping_pong(frame.get(..cobs).unwrap_or(&frame), args.iterations)?;
    let base = RttStats::from_samples(&base);
    let pipe_p50 = transports["pipe"]["rtt_us"]["p50"].as_f64();
    let ratio = match (pipe_p50, base) {
        (Some(p), Some(b)) if b.p50 > Duration::ZERO => Some(p / us(b.p50)),
        _ => None,
    };
    Ok(serde_json::json!({
        "transports": transports,
        "pipe_board": pipe_board_name(),
        "cobs_bytes": cobs,
        "pipe_baseline_rtt_us": rtt_json(base),
        "pipe_rtt_ratio": ratio,
        "pipe_meets_target": ratio.is_some_and(|r| r <= 2.0),
        "ticks": ticks,
        "payload_bytes": payload,
        "inproc_ticks_per_s": ticks / dt,
        "inproc_batches_ticks_per_s": batch_rates,
        "inproc_tick_us": inproc_tick_us,
        "shm_ticks_per_s": shm_tps,
        "shm_rtt_us": shm_rtt,
        "baseline_rtt_us": base_rtt,
        "meets_target": meets,
        "strategies": per,
        "shm_one_run": one_run,
    }))
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
}

/// The `shm_one_run` figures (module docs).
///
/// # Errors
/// A run failed (the message says which).
pub fn one_run_figures() -> Result<serde_json::Value, String> {
    let e = experiments::experiment("merge").ok_or("no merge experiment")?;
    let (world, _) = experiments::resolve_world(&e, None, None).map_err(|e| e.to_string())?;
    let v = e.variant("crill-mlp").ok_or("no crill-mlp")?;
    let spec = experiments::run_spec(&world, v, 1, 0);
    let opts = experiments::run_options(&e, ONE_RUN_TICKS, None);
    let settings = experiments::Settings {
        runs: 1,
        tick_limit: Some(ONE_RUN_TICKS),
        jobs: 1,
        variants: Some(vec!["crill-mlp".into()]),
        transport: link::TransportKind::Shm,
        progress: false,
        ..experiments::Settings::default()
    };
    let inproc = experiments::Settings {
        transport: link::TransportKind::InProc,
        ..settings.clone()
    };
    let (mut start, mut run, mut whole) = (Vec::new(), Vec::new(), Vec::new());
    let mut fixed = Vec::new();
    for _ in 0..ONE_RUN_REPS {
        let t = Instant::now();
        experiments::run(&e, &inproc).map_err(|e| format!("inproc one-run experiment: {e}"))?;
        fixed.push(t.elapsed().as_secs_f64());
        let t = Instant::now();
        let mut shm = ShmTransport::spawn(&ShmOptions::from_env())
            .map_err(|e| format!("shm one run: {e}"))?;
        start.push(t.elapsed().as_secs_f64());
        let t = Instant::now();
        link::run(&mut shm, &spec, &opts).map_err(|e| format!("shm one run: {e}"))?;
        drop(shm);
        run.push(t.elapsed().as_secs_f64());
        let t = Instant::now();
        experiments::run(&e, &settings).map_err(|e| format!("shm one-run experiment: {e}"))?;
        whole.push(t.elapsed().as_secs_f64());
    }
    let (start, run, whole, fixed) = (median(start), median(run), median(whole), median(fixed));
    let overhead = whole - (fixed + start + run);
    Ok(serde_json::json!({
        "ticks": ONE_RUN_TICKS,
        "reps": ONE_RUN_REPS,
        "firmware_start_s": start,
        "shm_run_s": run,
        "inproc_one_run_s": fixed,
        "shm_one_run_s": whole,
        "overhead_s": overhead,
        "slack_s": ONE_RUN_SLACK_S,
        "meets_target": overhead <= ONE_RUN_SLACK_S,
    }))
}

/// One closed-loop run over `t`, timed.
fn timed_run<T: Transport>(
    name: &str,
    t: T,
    spec: &RunSpec,
    opts: &RunOptions,
) -> Result<serde_json::Value, String> {
    let mut t = Timed {
        inner: t,
        rtts: Vec::new(),
        frame_len: 0,
        timing: true,
    };
    let t0 = Instant::now();
    let r = link::run(&mut t, spec, opts).map_err(|e| format!("{name}: {e}"))?;
    let secs = t0.elapsed().as_secs_f64();
    let ticks = f64::from(r.ticks_run);
    Ok(serde_json::json!({
        "ticks": ticks,
        "ticks_per_s": ticks / secs.max(1e-9),
        "rtt_us": rtt_json(RttStats::from_samples(&t.rtts)),
        "link": r.link,
    }))
}

/// The run over every transport (module docs, `transports`).
fn transports(
    args: &BenchArgs,
    spec: &RunSpec,
    opts: &RunOptions,
) -> Result<serde_json::Map<String, serde_json::Value>, String> {
    let mut out = serde_json::Map::new();
    out.insert(
        "inproc".into(),
        timed_run("inproc", InProc::new(), spec, opts)?,
    );
    let shm = ShmTransport::spawn(&ShmOptions::from_env()).map_err(|e| format!("shm: {e}"))?;
    out.insert("shm".into(), timed_run("shm", shm, spec, opts)?);
    let base = StreamOptions::from_env();
    let pipe = StreamTransport::open(Carrier::Pipe, &base).map_err(|e| format!("pipe: {e}"))?;
    out.insert("pipe".into(), timed_run("pipe", pipe, spec, opts)?);
    let slow = RunOptions {
        tick_limit: args.slow_ticks,
        ..*opts
    };
    for baud in [115_200u32, 1_000_000] {
        let name = format!("pty@{baud}");
        let o = StreamOptions {
            baud: Some(baud),
            ..base.clone()
        };
        let t = StreamTransport::open(Carrier::Pty, &o).map_err(|e| format!("{name}: {e}"))?;
        out.insert(name.clone(), timed_run(&name, t, spec, &slow)?);
    }
    Ok(out)
}

/// Which board binary a pipe runs here.
fn pipe_board_name() -> Option<String> {
    link::stream::find_board(StreamOptions::from_env().board.as_deref())
        .ok()
        .and_then(|p| p.file_name().map(|n| n.to_string_lossy().into_owned()))
}

/// A raw ping-pong of `payload` through `cat` over two pipes: write it, read the same
/// number of bytes back; one round trip per iteration.
fn pipe_ping_pong(payload: &[u8], iterations: usize) -> Result<Vec<Duration>, String> {
    use std::io::{Read, Write};
    let mut child = std::process::Command::new("cat")
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .spawn()
        .map_err(|e| format!("pipe baseline: cannot start `cat`: {e}"))?;
    let (Some(mut tx), Some(mut rx)) = (child.stdin.take(), child.stdout.take()) else {
        return Err("pipe baseline: no pipes".into());
    };
    let mut back = vec![0u8; payload.len()];
    let mut rtts = Vec::with_capacity(iterations);
    for _ in 0..iterations {
        let t = Instant::now();
        tx.write_all(payload)
            .map_err(|e| format!("pipe baseline: {e}"))?;
        rx.read_exact(&mut back)
            .map_err(|e| format!("pipe baseline: {e}"))?;
        rtts.push(t.elapsed());
    }
    drop(tx);
    let _ = child.wait();
    Ok(rtts)
}

/// Runs `host-sim bench`.
///
/// # Errors
/// As [`run`], or the JSON could not be written.
pub fn run_cli(args: &BenchArgs) -> Result<(), String> {
    let v = run(args)?;
    let text = serde_json::to_string_pretty(&v).map_err(|e| e.to_string())?;
    match args.json.as_deref() {
        Some("-") | None => println!("{text}"),
        Some(f) => std::fs::write(f, text + "\n").map_err(|e| format!("{f}: {e}"))?,
    }
    Ok(())
}
