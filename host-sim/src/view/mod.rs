//! `host-sim view`: the live terminal viewer (docs/VIEWER.md) — the world from above,
//! the robot's sensors, the critic's verdicts, animated Hinton diagrams of the
//! controller's weights and a strip chart of reward and punishment rate, with the
//! controller learning at full speed between frames through the real link; the robot
//! can be driven by hand and its runs recorded in the delayed-response dataset format.
//!
//! - [`app`]: [`ViewApp`], the state and logic (no terminal, no clock);
//! - [`board`]: the link to the firmware's control loop, stepped tick by tick;
//! - [`render`]: drawing into a ratatui frame; [`hinton`]: the weight diagrams;
//! - [`ring`]: the fixed-capacity chart buffers;
//! - [`terminal`]: the crossterm shell (raw mode guard, panic hook, frame loop);
//! - [`screenshot`]: a terminal buffer as a PNG.
//!
//! Errors on the command line (unknown controller, missing world, a controller that
//! does not fit the robot, an unavailable transport) are reported before the terminal
//! is touched, with exit code 2.

pub mod app;
pub mod board;
pub mod hinton;
pub mod render;
pub mod ring;
pub mod screenshot;
pub mod terminal;
pub mod training;

pub use app::{Budget, Key, KeyResult, MemoryFootprint, Mode, ViewApp, ViewError, ViewOptions};
pub use board::WeightSource;

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use ratatui::Terminal;
use ratatui::backend::TestBackend;

use crate::link::TransportKind;

/// `host-sim view` arguments.
#[derive(clap::Args, Debug, Clone)]
pub struct ViewArgs {
    /// World: a built-in name or a world file (default: the controller's experiment's
    /// world).
    #[arg(long)]
    pub world: Option<String>,
    /// Controller: an experiment variant (crill-mlp, crill-srn, crill-slp-fb,
    /// crill-slp, crill-modal, crill-mlp-figure13, merge-v1, merge-v2, me, meeden,
    /// meeden-no-learning) or `manual` (default: crill-mlp, or the first that fits
    /// --world's robot).
    #[arg(long)]
    pub controller: Option<String>,
    /// Master seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Link to the board: `inproc`, `shm` (the firmware as its own process), `pipe` (the freestanding image), `pty` or `serial:PATH[@BAUD]`.
    #[arg(long, default_value = "inproc")]
    pub transport: TransportKind,
    /// Directory for recordings (`r`).
    #[arg(long, default_value = "recordings")]
    pub record_dir: PathBuf,
    /// Frames per second of the terminal loop.
    #[arg(long, default_value_t = 30)]
    pub fps: u32,
    /// Starting speed in ticks per second (rounded down to a step), or `max`.
    #[arg(long)]
    pub speed: Option<String>,
    /// Start paused.
    #[arg(long)]
    pub paused: bool,
    /// When a run completes, start the next one (new seeds) instead of pausing.
    #[arg(long = "loop")]
    pub auto_next: bool,
    /// No terminal: run `--frames` frames against an in-memory terminal and report
    /// frame time, ticks/s and memory.
    #[arg(long)]
    pub headless: bool,
    /// Frames of a headless run.
    #[arg(long, default_value_t = 300)]
    pub frames: u64,
    /// Write a PNG of the viewer after `--ticks` ticks, then exit.
    #[arg(long)]
    pub screenshot: Option<PathBuf>,
    /// Ticks to run before the screenshot.
    #[arg(long, default_value_t = 3000)]
    pub ticks: u32,
    /// Size of the in-memory terminal (headless, screenshot), `COLSxROWS`.
    #[arg(long, default_value = "120x40")]
    pub size: String,
}

/// The speed step for `--speed` (ticks per second, rounded down to a step; `max`).
///
/// # Errors
/// A message for anything else.
pub fn parse_speed(s: &str) -> Result<usize, String> {
    if s == "max" {
        return Ok(app::SPEEDS.len());
    }
    let v: u32 = s
        .parse()
        .map_err(|_| format!("--speed {s}: expected ticks per second or `max`"))?;
    Ok(app::SPEEDS.iter().rposition(|&x| x <= v).unwrap_or(0))
}

fn parse_size(s: &str) -> Result<(u16, u16), String> {
    let bad = || format!("--size {s}: expected COLSxROWS, e.g. 120x40");
    let (w, h) = s.split_once(['x', '×']).ok_or_else(bad)?;
    let w: u16 = w.trim().parse().map_err(|_| bad())?;
    let h: u16 = h.trim().parse().map_err(|_| bad())?;
    if w == 0 || h == 0 {
        return Err(bad());
    }
    Ok((w, h))
}

/// The options of `args`.
///
/// # Errors
/// A bad `--speed`.
pub fn options(args: &ViewArgs) -> Result<ViewOptions, String> {
    Ok(ViewOptions {
        world: args.world.clone(),
        controller: args.controller.clone(),
        seed: args.seed,
        transport: args.transport.clone(),
        record_dir: args.record_dir.clone(),
        speed: match &args.speed {
            Some(s) => parse_speed(s)?,
            None => app::DEFAULT_SPEED,
        },
        paused: args.paused,
        auto_next: args.auto_next,
        ..ViewOptions::default()
    })
}

/// Draws `app` into an in-memory terminal of `w × h` cells.
///
/// # Errors
/// Never in practice (the test backend does no I/O); the backend's error otherwise.
pub fn render_to_buffer(app: &ViewApp, w: u16, h: u16) -> Result<ratatui::buffer::Buffer, String> {
    let mut t = Terminal::new(TestBackend::new(w, h)).map_err(|e| e.to_string())?;
    t.draw(|f| app.draw(f)).map_err(|e| e.to_string())?;
    Ok(t.backend().buffer().clone())
}

/// Runs `ticks` ticks (or until the run ends) and writes a PNG of the viewer.
///
/// # Errors
/// [`ViewError::Io`].
pub fn screenshot(
    app: &mut ViewApp,
    ticks: u32,
    w: u16,
    h: u16,
    path: &std::path::Path,
) -> Result<(), ViewError> {
    let mut left = ticks;
    // in frames of 100 ticks, so weights refresh as in the live loop
    let mut guard = 0u32;
    while left > 0 && guard < 1_000_000 {
        guard += 1;
        let n = app.advance(Budget::ticks(left.min(100)));
        if n == 0 {
            break;
        }
        left -= n.min(left);
    }
    app.advance(Budget::ticks(0));
    let buf = render_to_buffer(app, w, h).map_err(ViewError::Io)?;
    let png = screenshot::buffer_to_png(&buf).map_err(ViewError::Io)?;
    if let Some(dir) = path.parent()
        && !dir.as_os_str().is_empty()
    {
        std::fs::create_dir_all(dir)
            .map_err(|e| ViewError::Io(format!("{}: {e}", dir.display())))?;
    }
    std::fs::write(path, png).map_err(|e| ViewError::Io(format!("{}: {e}", path.display())))
}

/// What a headless run measured.
#[derive(Clone, Debug, PartialEq)]
pub struct HeadlessReport {
    /// Frames run.
    pub frames: u64,
    /// Ticks run.
    pub ticks: u64,
    /// Wall time of the whole run.
    pub wall: Duration,
    /// Mean time to draw a frame.
    pub draw_mean: Duration,
    /// Slowest frame draw.
    pub draw_max: Duration,
    /// Mean time the controller ran per frame.
    pub advance_mean: Duration,
    /// Buffers after the first frame.
    pub first: MemoryFootprint,
    /// Buffers after the last frame.
    pub last: MemoryFootprint,
    /// Resident set size at the start and at the end (kB; Linux `/proc/self/statm`).
    pub rss_kb: Option<(u64, u64)>,
}

fn rss_kb() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/statm").ok()?;
    let pages: u64 = s.split_whitespace().nth(1)?.parse().ok()?;
    Some(pages * 4)
}

/// Runs `frames` frames as the terminal loop would at `fps` (the controller at the
/// app's speed, at most [`terminal::FRAME_BUDGET`] of a frame period per frame),
/// drawing each into an in-memory terminal of `w × h`, without sleeping.
///
/// # Errors
/// Never in practice (the test backend does no I/O).
pub fn headless(
    app: &mut ViewApp,
    frames: u64,
    fps: u32,
    w: u16,
    h: u16,
) -> Result<HeadlessReport, String> {
    let period = Duration::from_secs_f64(1.0 / f64::from(fps.clamp(1, 240)));
    let mut term = Terminal::new(TestBackend::new(w, h)).map_err(|e| e.to_string())?;
    let rss0 = rss_kb();
    let start = Instant::now();
    let (mut draw_total, mut draw_max, mut adv_total) =
        (Duration::ZERO, Duration::ZERO, Duration::ZERO);
    let mut ticks = 0u64;
    let mut first = app.memory_footprint();
    for i in 0..frames {
        if crate::link::shm::stop_requested() {
            break;
        }
        let t0 = Instant::now();
        let due = app.ticks_due(period);
        let deadline = t0 + period.mul_f64(terminal::FRAME_BUDGET);
        let mut out = || Instant::now() >= deadline;
        ticks += u64::from(app.advance(Budget {
            ticks: due,
            out_of_time: Some(&mut out),
        }));
        let t1 = Instant::now();
        term.draw(|f| app.draw(f)).map_err(|e| e.to_string())?;
        let t2 = Instant::now();
        adv_total += t1 - t0;
        draw_total += t2 - t1;
        draw_max = draw_max.max(t2 - t1);
        if i == 0 {
            first = app.memory_footprint();
        }
    }
    let n = u32::try_from(frames.max(1)).unwrap_or(u32::MAX);
    Ok(HeadlessReport {
        frames,
        ticks,
        wall: start.elapsed(),
        draw_mean: draw_total / n,
        draw_max,
        advance_mean: adv_total / n,
        first,
        last: app.memory_footprint(),
        rss_kb: rss0.zip(rss_kb()),
    })
}

/// `host-sim view …`: exit code 0, 2 for a usage error found before the terminal is
/// touched (unknown controller, missing world, …), 1 for a failure while running.
pub fn run_cli(args: &ViewArgs) -> ExitCode {
    let usage = |e: &dyn std::fmt::Display| {
        eprintln!("host-sim view: {e}");
        ExitCode::from(2)
    };
    let opts = match options(args) {
        Ok(o) => o,
        Err(e) => return usage(&e),
    };
    let size = match parse_size(&args.size) {
        Ok(s) => s,
        Err(e) => return usage(&e),
    };
    if args.transport.is_external() {
        crate::link::shm::install_stop_signals();
    }
    let mut app = match ViewApp::new(opts) {
        Ok(a) => a,
        Err(e) => return usage(&e),
    };
    if let Some(path) = &args.screenshot {
        return match screenshot(&mut app, args.ticks, size.0, size.1, path) {
            Ok(()) => {
                println!(
                    "wrote {} ({}×{} cells, tick {})",
                    path.display(),
                    size.0,
                    size.1,
                    app.sim().tick()
                );
                ExitCode::SUCCESS
            }
            Err(e) => {
                eprintln!("host-sim view: {e}");
                ExitCode::FAILURE
            }
        };
    }
    if args.headless {
        let res = headless(&mut app, args.frames, args.fps, size.0, size.1);
        if crate::link::shm::stop_signal().is_some() {
            return stopped(app);
        }
        return match res {
            Ok(r) => {
                print_report(&app, &r, args.fps);
                ExitCode::SUCCESS
            }
            Err(e) => {
                eprintln!("host-sim view: {e}");
                ExitCode::FAILURE
            }
        };
    }
    let res = terminal::run(&mut app, args.fps);
    if let Some(p) = app.record_path()
        && p.exists()
    {
        println!("recordings of this session: {}", p.display());
    }
    if crate::link::shm::stop_signal().is_some() {
        return stopped(app);
    }
    match res {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("host-sim view: terminal: {e}");
            ExitCode::FAILURE
        }
    }
}

/// After SIGINT/SIGTERM/SIGHUP: drops `app` (its board, a firmware process, is shut
/// down and its resources removed), says so, and gives the exit status 128 + signal.
/// Call it only when [`crate::link::shm::stop_signal`] is set.
fn stopped(app: ViewApp) -> ExitCode {
    let sig = crate::link::shm::stop_signal().unwrap_or(libc::SIGINT);
    drop(app);
    eprintln!(
        "host-sim view: stopped by {}; the board was shut down and its shared memory removed",
        crate::link::shm::signal_name(sig)
    );
    ExitCode::from(u8::try_from(128 + sig).unwrap_or(1))
}

fn print_report(app: &ViewApp, r: &HeadlessReport, fps: u32) {
    let secs = r.wall.as_secs_f64().max(1e-9);
    println!(
        "headless view: {} on {} over {}, {} frames at {} fps budget, speed {}",
        app.controller_name(),
        app.world().name,
        app.transport_name(),
        r.frames,
        fps,
        app.speed_label()
    );
    let viewing = r.frames as f64 / f64::from(fps.max(1));
    println!(
        "ticks {}: {:.0} ticks/s of viewing ({} frames = {:.1} s at {} fps); {:.2} s of work without the waits",
        r.ticks,
        r.ticks as f64 / viewing.max(1e-9),
        r.frames,
        viewing,
        fps,
        secs
    );
    println!(
        "per frame: draw mean {:.2} ms, max {:.2} ms; controller mean {:.2} ms (budget {:.1} ms)",
        r.draw_mean.as_secs_f64() * 1e3,
        r.draw_max.as_secs_f64() * 1e3,
        r.advance_mean.as_secs_f64() * 1e3,
        terminal::FRAME_BUDGET * 1e3 / f64::from(fps.max(1))
    );
    println!(
        "buffers: charts {} B ({} points), weights {} B after frame 1; charts {} B ({} points), weights {} B at the end",
        r.first.chart_bytes,
        r.first.chart_points,
        r.first.weight_bytes,
        r.last.chart_bytes,
        r.last.chart_points,
        r.last.weight_bytes
    );
    if let Some((a, b)) = r.rss_kb {
        println!("resident set: {a} kB at the start, {b} kB at the end");
    }
    println!(
        "sim tick {} (lights {}/{}), {}",
        app.sim().tick(),
        app.sim().lights_extinguished(),
        app.sim().light_count(),
        app.message()
    );
}
