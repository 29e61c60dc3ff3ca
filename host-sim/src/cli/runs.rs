//! `host-sim runs` (the live runs on this machine, from their registry files) and
//! `host-sim watch` (a watcher: subscribes to a run's telemetry and prints it).

use std::time::{Duration, Instant};

use protocol_shm::{LinkConfig, TelemetrySubscriber, WatchSample};

use crate::link::watch::{self, RunEntry};

/// `host-sim runs [--json FILE|-]`.
#[derive(clap::Args, Debug, Clone)]
pub struct RunsArgs {
    /// Print the runs as JSON (an array of registry entries) instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// `host-sim watch [RUN] [--samples N] [--wait SECS] [--json]`.
#[derive(clap::Args, Debug, Clone)]
pub struct WatchArgs {
    /// The run (a name `host-sim runs` lists); default: the newest live run.
    pub run: Option<String>,
    /// Exit after this many samples (default: when the run ends).
    #[arg(long, value_name = "N")]
    pub samples: Option<u64>,
    /// How long to wait for the run (or, without RUN, for any run) to appear.
    #[arg(long, value_name = "SECS", default_value_t = 10.0)]
    pub wait: f64,
    /// Print every sample received as one JSON object per line (default: a line of
    /// text at most 10 times a second).
    #[arg(long)]
    pub json: bool,
}

/// The table of `host-sim runs`.
pub fn runs_table(runs: &[RunEntry]) -> String {
    use std::fmt::Write;
    if runs.is_empty() {
        return "no live runs (runs over --transport shm appear here while they run)\n".into();
    }
    let mut s = format!(
        "{:<34} {:>8} {:<16} {:>9} {:<20} {:>8}\n",
        "RUN", "PID", "CONTROLLER", "TICK", "STATE", "WATCHERS"
    );
    for e in runs {
        let _ = writeln!(
            s,
            "{:<34} {:>8} {:<16} {:>9} {:<20} {:>8}",
            e.run,
            e.pid,
            e.controller.as_deref().unwrap_or("-"),
            e.tick,
            e.state,
            e.watchers
        );
        let _ = writeln!(
            s,
            "    attach: {}   (or: python3 examples/watch.py {})",
            e.attach, e.run
        );
        let _ = writeln!(
            s,
            "    iceoryx2: root {}  prefix {}  service {}",
            e.root, e.prefix, e.telemetry_service
        );
    }
    s
}

/// Runs `host-sim runs`.
///
/// # Errors
/// Never in practice (JSON of plain data).
pub fn run_runs(args: &RunsArgs) -> Result<(), String> {
    let runs = watch::live_runs();
    if args.json {
        let text = serde_json::to_string_pretty(&runs).map_err(|e| e.to_string())?;
        println!("{text}");
    } else {
        print!("{}", runs_table(&runs));
    }
    Ok(())
}

/// The run to watch: `name`, or the newest live run; waits up to `wait` for it.
fn pick_run(name: Option<&str>, wait: Duration) -> Result<RunEntry, String> {
    let start = Instant::now();
    loop {
        let found = match name {
            Some(n) => watch::find_run(n),
            None => watch::live_runs()
                .pop()
                .ok_or_else(|| "no run is live (`host-sim runs` lists them)".to_string()),
        };
        match found {
            Ok(e) => return Ok(e),
            Err(e) if start.elapsed() >= wait => {
                return Err(format!("{e} (waited {:.1} s)", wait.as_secs_f64()));
            }
            Err(_) => std::thread::sleep(Duration::from_millis(50)),
        }
    }
}

/// One sample as a line of text.
pub fn sample_line(s: &WatchSample) -> String {
    format!(
        "tick {:>8}  x {:>9.4}  y {:>9.4}  heading {:>8.2}  motor {:>2}  signal {:>2}  lights {}{}",
        s.tick,
        s.x,
        s.y,
        s.heading_deg,
        s.motor,
        s.signal,
        s.lights,
        if s.bumped { "  bump" } else { "" }
    )
}

/// One sample as JSON.
pub fn sample_json(run: &str, s: &WatchSample) -> serde_json::Value {
    serde_json::json!({
        "run": run, "tick": s.tick, "x": s.x, "y": s.y, "heading_deg": s.heading_deg,
        "motor": s.motor, "signal": s.signal, "lights": s.lights, "bumped": s.bumped,
    })
}

/// Runs `host-sim watch`.
///
/// # Errors
/// No such run, or its telemetry cannot be subscribed to or decoded.
pub fn run_watch(args: &WatchArgs) -> Result<(), String> {
    if !args.wait.is_finite() || args.wait < 0.0 {
        return Err(format!("--wait {}: expected seconds ≥ 0", args.wait));
    }
    let entry = pick_run(args.run.as_deref(), Duration::from_secs_f64(args.wait))?;
    let cfg = LinkConfig::new(entry.run.clone());
    let sub = TelemetrySubscriber::open(&cfg).map_err(|e| format!("run {}: {e}", entry.run))?;
    eprintln!(
        "host-sim watch: watching run {} ({}, pid {}): service {}",
        entry.run,
        entry.controller.as_deref().unwrap_or("?"),
        entry.pid,
        entry.telemetry_service
    );
    let mut got = 0u64;
    let mut last: Option<WatchSample> = None;
    let mut printed = Instant::now() - Duration::from_secs(1);
    loop {
        if args.samples.is_some_and(|n| got >= n) {
            break;
        }
        match sub
            .recv(Duration::from_millis(100))
            .map_err(|e| e.to_string())?
        {
            Some(s) => {
                got += 1;
                if args.json {
                    println!("{}", sample_json(&entry.run, &s));
                } else if printed.elapsed() >= Duration::from_millis(100) {
                    println!("{}", sample_line(&s));
                    printed = Instant::now();
                }
                last = Some(s);
            }
            None if !sub.publisher_alive() => {
                eprintln!(
                    "host-sim watch: run {} ended (last tick seen {}, {got} samples)",
                    entry.run,
                    last.map_or("none".to_string(), |s| s.tick.to_string())
                );
                return Ok(());
            }
            None => {}
        }
    }
    eprintln!("host-sim watch: {got} samples of run {}", entry.run);
    Ok(())
}
