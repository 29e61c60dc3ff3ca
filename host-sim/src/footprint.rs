//! `host-sim footprint`: what every firmware controller needs on a board.
//!
//! `state_bytes` is `size_of` the controller type — weights, kept activations,
//! recurrent context, learning scratch, RNG, critic memory, counters: everything a
//! board holds for it (the firmware has no heap). `budget_bytes` is the budget the type
//! is held to (2,048 for every ch. 6/7 controller; a compile-time assertion and a test
//! in the firmware enforce it). `max_frame_bytes` is the largest protocol frame
//! (`protocol::MAX_FRAME`), the size of the control loop's frame buffer (request, then reply).
//!
//! # The board's figures, measured on the freestanding image
//! Where the freestanding image of a controller is built (`firmware-image-<kind>`, one
//! per controller kind, or else `firmware-image` with every kind; see
//! firmware/image/README.md), each controller also gets what a board needs for it:
//! - `code_bytes`: flash — every allocated, non-writable section of the ELF file
//!   (`.text`, `.rodata`, unwind tables) and the relocated read-only data (`.data.rel.ro`,
//!   `.got`: constant in a static image), with `.data`'s initial values, which a board
//!   keeps in flash, added (it has none today). x86-64 code: an upper bound for a
//!   Cortex-M's Thumb-2, which is denser.
//! - `static_bytes`: static RAM — the allocated, writable sections (`.data`, `.bss`)
//!   less the image's painted stack reservation. The linker's `.relro_padding` (page
//!   alignment) is not counted: a board's linker script has none.
//! - `stack_bytes`: the stack's high-water mark, measured by painting: the image fills
//!   its static stack with a pattern at start and, when the host closes the link, counts
//!   the bytes no longer holding it. The session measured ([`measure_board`]) is a full
//!   run of the controller on its world over a pipe (Hello, every tick, a checkpoint
//!   download every 500 ticks, `Shutdown`), then a second handshake, a checkpoint
//!   download and restore of every chunk, `Reset` and `Shutdown`. Controllers with no
//!   world of the light-sequence kind (the delayed-response nets) are driven with
//!   seeded random sensor frames of their shape for the same number of ticks.
//! - `ram_bytes` = `static_bytes` + `stack_bytes`: everything the board's RAM holds
//!   (the controller itself is on `main`'s stack, as a board's `main` would own it).
//!
//! Budgets checked (`ram_budget_bytes`, `code_budget_bytes`): `merge-v1` within
//! 8 KiB of RAM and 64 KiB of code.

use std::io::Write;
use std::path::{Path, PathBuf};

use firmware::control_loop::ControlLoop;
use firmware::controllers::{AnyController, Controller};
use protocol::{ControllerConfig, ControllerKind, Message, SensorFrame};
use serde::Serialize;

use crate::link::{self, Carrier, RunOptions, RunSpec, StreamOptions, StreamTransport, Transport};

/// Arguments of `host-sim footprint`.
#[derive(clap::Args, Debug, Default, Clone)]
pub struct FootprintArgs {
    /// Write JSON to FILE (`-` = stdout) instead of the table.
    #[arg(long, value_name = "FILE")]
    pub json: Option<String>,
    /// Where the freestanding images are (default: `target/image`, found from this
    /// executable).
    #[arg(long, value_name = "DIR")]
    pub images: Option<PathBuf>,
    /// Only the state sizes: do not run the images.
    #[arg(long)]
    pub state_only: bool,
    /// Ticks of each measured session (default 3,000).
    #[arg(long, default_value_t = MEASURE_TICKS)]
    pub ticks: u32,
}

/// Ticks of a measured session by default.
pub const MEASURE_TICKS: u32 = 3_000;
/// RAM budget of `merge-v1` on a board (static + stack).
pub const MERGE_V1_RAM_BUDGET: u64 = 8 * 1024;
/// Code budget of `merge-v1` on a board (x86-64 code; an upper bound for Thumb-2).
pub const MERGE_V1_CODE_BUDGET: u64 = 64 * 1024;

/// The sizes of an image's ELF file.
#[derive(Serialize, Debug, Clone, PartialEq, Eq)]
pub struct ImageSizes {
    /// Allocated, non-writable sections plus `.data`'s initial values (flash).
    pub code_bytes: u64,
    /// Allocated, writable sections (`.data`, `.bss`, …), the stack reservation included.
    pub writable_bytes: u64,
    /// Whether the file has a dynamic section or a program interpreter (a static
    /// image has neither).
    pub dynamic: bool,
    /// Undefined symbols (a freestanding image has none).
    pub undefined: Vec<String>,
    /// Whether it is an executable (not a shared object / PIE).
    pub executable: bool,
}

/// Reads the sizes of the ELF file at `path`.
///
/// # Errors
/// It cannot be read or is no ELF file.
pub fn image_sizes(path: &Path) -> Result<ImageSizes, String> {
    use object::{Object, ObjectSection, ObjectSymbol, SectionFlags};
    let data = std::fs::read(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    let file = object::File::parse(&*data)
        .map_err(|e| format!("{} is not an object file: {e}", path.display()))?;
    let (mut code, mut writable) = (0u64, 0u64);
    let mut dynamic = false;
    for sec in file.sections() {
        let name = sec.name().unwrap_or("");
        if name == ".dynamic" || name == ".interp" {
            dynamic = true;
        }
        let SectionFlags::Elf { sh_flags } = sec.flags() else {
            continue;
        };
        const ALLOC: u64 = 0x2;
        const WRITE: u64 = 0x1;
        if sh_flags & ALLOC == 0 || name == ".relro_padding" {
            // Not loaded, or the linker's page padding after RELRO (no board has it).
            continue;
        }
        // Relocated read-only data (RELRO: `.data.rel.ro`, `.got`) is writable only
        // while a loader relocates it; in a static image it is constant: flash.
        let relro = name.starts_with(".data.rel.ro") || name.starts_with(".got");
        if sh_flags & WRITE == 0 || relro {
            code += sec.size();
        } else {
            writable += sec.size();
            if !name.starts_with(".bss") && !name.starts_with(".tbss") {
                // Initial values of writable data are kept in flash on a board.
                code += sec.size();
            }
        }
    }
    let undefined = file
        .symbols()
        .filter(|s| s.is_undefined())
        .filter_map(|s| s.name().ok().filter(|n| !n.is_empty()).map(str::to_string))
        .collect();
    Ok(ImageSizes {
        code_bytes: code,
        writable_bytes: writable,
        dynamic,
        undefined,
        executable: file.kind() == object::ObjectKind::Executable,
    })
}

/// What one measured session on an image found.
#[derive(Serialize, Debug, Clone, PartialEq, Eq)]
pub struct BoardMeasure {
    /// The image's file name.
    pub image: String,
    /// The stack's high-water mark.
    pub stack_bytes: u64,
    /// The painted stack's size.
    pub stack_reserved: u64,
    /// Ticks stepped in the session.
    pub ticks: u32,
}

/// Parses the image's exit report: `… stack <USED> of <SIZE> bytes, …`.
pub fn parse_stack_report(line: &str) -> Option<(u64, u64)> {
    let rest = line.split("stack ").nth(1)?;
    let mut words = rest.split_whitespace();
    let used = words.next()?.parse().ok()?;
    (words.next()? == "of").then_some(())?;
    let size = words.next()?.parse().ok()?;
    Some((used, size))
}

/// Runs the measured session of `kind` (module docs) on the image at `image` over a
/// pipe and returns its stack high-water mark.
///
/// # Errors
/// The image cannot be run, the run fails, or the image printed no report.
pub fn measure_board(
    kind: ControllerKind,
    image: &Path,
    ticks: u32,
) -> Result<BoardMeasure, String> {
    let opts = StreamOptions {
        board: Some(image.to_path_buf()),
        ..StreamOptions::default()
    };
    let mut t = StreamTransport::open(Carrier::Pipe, &opts).map_err(|e| e.to_string())?;
    let cfg = ControllerConfig::default();
    let seed = 7;
    let hello = protocol::Hello::new(1, kind, cfg, seed);
    let world = match kind {
        ControllerKind::Meeden => crate::world::World::builtin("meeden-track"),
        k if k.name().starts_with("delayed-") => None,
        _ => crate::world::World::builtin("crill-lights"),
    };
    let ran = match world {
        Some(world) => {
            let spec = RunSpec {
                world,
                controller: kind,
                config: cfg,
                controller_seed: seed,
                sim_seed: seed,
                run_id: 1,
            };
            let opts = RunOptions {
                tick_limit: ticks,
                checkpoint_every: Some(500),
                max_restarts: 0,
                ..RunOptions::default()
            };
            link::run(&mut t, &spec, &opts)
                .map_err(|e| e.to_string())?
                .ticks
        }
        None => synthetic_session(&mut t, &hello, ticks)?,
    };
    // The restore path: a second handshake, a checkpoint down and back up, Reset.
    let ack = link::handshake(&mut t, &hello).map_err(|e| e.to_string())?;
    let chunks = link::read_state(&mut t, &ack).map_err(|e| e.to_string())?;
    link::write_state(&mut t, &chunks).map_err(|e| e.to_string())?;
    for m in [Message::Reset { seed: seed + 1 }, Message::Shutdown] {
        t.exchange(&m).map_err(|e| e.to_string())?;
    }
    let report = t.close().unwrap_or_default();
    let (stack_bytes, stack_reserved) = parse_stack_report(&report).ok_or_else(|| {
        format!(
            "{} printed no stack report (got {report:?}); is it the freestanding image?",
            image.display()
        )
    })?;
    Ok(BoardMeasure {
        image: image
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default(),
        stack_bytes,
        stack_reserved,
        ticks: ran,
    })
}

/// Hello, `ticks` seeded random sensor frames of the controller's shape, a checkpoint
/// download halfway, Shutdown. Returns the ticks stepped.
fn synthetic_session(
    t: &mut StreamTransport,
    hello: &protocol::Hello,
    ticks: u32,
) -> Result<u32, String> {
    let ctrl = AnyController::new(hello.controller, &hello.config, hello.seed)
        .map_err(|e| format!("{}: {e:?}", hello.controller.name()))?;
    let shape = ctrl.sensor_shape();
    let ack = link::handshake(t, hello).map_err(|e| e.to_string())?;
    let mut rng = crate::link::faults::SplitMix(hello.seed);
    let mut unit = || (rng.next() >> 40) as f32 / (1u64 << 24) as f32;
    for tick in 0..ticks {
        let mut f = SensorFrame {
            tick,
            ..SensorFrame::default()
        };
        for _ in 0..shape.bump {
            let _ = f.bump.push(unit() < 0.1);
        }
        for _ in 0..shape.range {
            let _ = f.range.push(unit());
        }
        for _ in 0..shape.light {
            let _ = f.light.push(unit());
        }
        for i in 0..shape.extra {
            let _ = f
                .extra
                .push(if i == 0 && tick % 50 == 0 { 1.0 } else { 0.0 });
        }
        link::exchange_tick(t, f).map_err(|e| e.to_string())?;
        if tick == ticks / 2 {
            link::read_state(t, &ack).map_err(|e| e.to_string())?;
        }
    }
    t.exchange(&Message::Shutdown).map_err(|e| e.to_string())?;
    Ok(ticks)
}

/// The image for `kind` in `dir`: `firmware-image-<kind>`, else `firmware-image`.
pub fn image_for(dir: &Path, kind: ControllerKind) -> Option<PathBuf> {
    [
        dir.join(format!("{}-{}", link::stream::IMAGE_BIN, kind.name())),
        dir.join(link::stream::IMAGE_BIN),
    ]
    .into_iter()
    .find(|p| p.is_file())
}

/// The directory of the freestanding images, found from this executable.
pub fn default_image_dir() -> Option<PathBuf> {
    link::stream::find_image().and_then(|p| p.parent().map(Path::to_path_buf))
}

/// One controller's footprint.
#[derive(Serialize, Debug, Clone, PartialEq)]
pub struct ControllerFootprint {
    /// The controller kind's wire name (`crill-mlp`, …).
    pub name: String,
    /// `size_of` the controller type, in bytes.
    pub state_bytes: usize,
    /// Checkpoint words (`u32`) of its run state.
    pub state_words: u32,
    /// Checkpoint chunks (`ceil(state_words / CHUNK_WORDS)`).
    pub state_chunks: u16,
    /// The budget it is held to, if any (2,048 for ch. 6/7 controllers).
    pub budget_bytes: Option<usize>,
    /// `state_bytes <= budget_bytes` (true when there is no budget).
    pub within_budget: bool,
    /// The freestanding image measured (`null`: none built, or `--state-only`).
    pub image: Option<String>,
    /// Flash: code and read-only data of its image.
    pub code_bytes: Option<u64>,
    /// Static RAM of its image (`.data` + `.bss`, less the stack reservation).
    pub static_bytes: Option<u64>,
    /// Stack high-water mark over the measured session.
    pub stack_bytes: Option<u64>,
    /// `static_bytes + stack_bytes`.
    pub ram_bytes: Option<u64>,
    /// Ticks of the measured session.
    pub measured_ticks: Option<u32>,
    /// RAM budget on a board, if any.
    pub ram_budget_bytes: Option<u64>,
    /// Code budget on a board, if any.
    pub code_budget_bytes: Option<u64>,
    /// What went wrong measuring it, if anything.
    pub board_error: Option<String>,
}

impl ControllerFootprint {
    /// Within every budget it has (state, RAM, code; a budget not measured counts as
    /// missed).
    pub fn within_all_budgets(&self) -> bool {
        let ram = self
            .ram_budget_bytes
            .is_none_or(|b| self.ram_bytes.is_some_and(|r| r <= b));
        let code = self
            .code_budget_bytes
            .is_none_or(|b| self.code_bytes.is_some_and(|c| c <= b));
        self.within_budget && ram && code
    }

    /// Fills in the board's figures by running `image`.
    fn measure(&mut self, kind: ControllerKind, image: &Path, ticks: u32) {
        self.image = image.file_name().map(|n| n.to_string_lossy().into_owned());
        let sizes = match image_sizes(image) {
            Ok(s) => s,
            Err(e) => {
                self.board_error = Some(e);
                return;
            }
        };
        match measure_board(kind, image, ticks) {
            Ok(m) => {
                let stat = sizes.writable_bytes.saturating_sub(m.stack_reserved);
                self.code_bytes = Some(sizes.code_bytes);
                self.static_bytes = Some(stat);
                self.stack_bytes = Some(m.stack_bytes);
                self.ram_bytes = Some(stat + m.stack_bytes);
                self.measured_ticks = Some(m.ticks);
            }
            Err(e) => self.board_error = Some(e),
        }
    }
}

/// The whole report.
#[derive(Serialize, Debug, Clone, PartialEq)]
pub struct Footprint {
    /// Every controller the firmware offers.
    pub controllers: Vec<ControllerFootprint>,
    /// The largest protocol frame, `protocol::MAX_FRAME`.
    pub max_frame_bytes: usize,
    /// The largest COBS-framed frame (byte links), `protocol::MAX_COBS_FRAME`.
    pub max_cobs_frame_bytes: usize,
    /// `size_of` the enum over all controllers (what the control loop holds).
    pub any_controller_bytes: usize,
    /// `size_of` the whole control loop (controller, handshake, restore map, counters).
    pub control_loop_bytes: usize,
}

/// The footprint of this build's firmware: state sizes only.
pub fn footprint() -> Footprint {
    Footprint {
        controllers: AnyController::FOOTPRINT
            .iter()
            .map(|f| {
                let merge = f.kind == ControllerKind::MergeV1;
                ControllerFootprint {
                    name: f.kind.name().to_string(),
                    state_bytes: f.state_bytes,
                    state_words: f.state_words,
                    state_chunks: protocol::state_chunks(f.state_words).unwrap_or(u16::MAX),
                    budget_bytes: f.budget_bytes,
                    within_budget: f.budget_bytes.is_none_or(|b| f.state_bytes <= b),
                    image: None,
                    code_bytes: None,
                    static_bytes: None,
                    stack_bytes: None,
                    ram_bytes: None,
                    measured_ticks: None,
                    ram_budget_bytes: merge.then_some(MERGE_V1_RAM_BUDGET),
                    code_budget_bytes: merge.then_some(MERGE_V1_CODE_BUDGET),
                    board_error: None,
                }
            })
            .collect(),
        max_frame_bytes: protocol::MAX_FRAME,
        max_cobs_frame_bytes: protocol::MAX_COBS_FRAME,
        any_controller_bytes: AnyController::STATE_BYTES,
        control_loop_bytes: size_of::<ControlLoop<AnyController>>(),
    }
}

/// The footprint with every controller's board figures measured on the images in
/// `dir` (module docs); controllers without an image keep `null` figures.
pub fn footprint_on_board(dir: &Path, ticks: u32) -> Footprint {
    let mut f = footprint();
    for (c, fp) in f.controllers.iter_mut().zip(AnyController::FOOTPRINT) {
        match image_for(dir, fp.kind) {
            Some(image) => c.measure(fp.kind, &image, ticks),
            None => {
                c.board_error = Some(format!("no freestanding image in {}", dir.display()));
            }
        }
    }
    f
}

/// The report as a table.
pub fn table(f: &Footprint) -> String {
    let mut s = format!(
        "{:<16} {:>6} {:>6} {:>6} {:>9} {:>7} {:>7} {:>7} {:>7}  {}\n",
        "controller",
        "state",
        "words",
        "chunks",
        "budget",
        "code",
        "static",
        "stack",
        "ram",
        "board budget"
    );
    let opt = |v: Option<u64>| v.map_or("-".to_string(), |v| v.to_string());
    for c in &f.controllers {
        let budget = match c.budget_bytes {
            Some(b) if c.within_budget => format!("{b} ok"),
            Some(b) => format!("{b} OVER"),
            None => "-".to_string(),
        };
        let board = match (c.ram_budget_bytes, c.code_budget_bytes) {
            (None, None) => String::new(),
            (r, k) => format!(
                "ram ≤ {} code ≤ {}: {}",
                opt(r),
                opt(k),
                if c.within_all_budgets() { "ok" } else { "OVER" }
            ),
        };
        s.push_str(&format!(
            "{:<16} {:>6} {:>6} {:>6} {:>9} {:>7} {:>7} {:>7} {:>7}  {}\n",
            c.name,
            c.state_bytes,
            c.state_words,
            c.state_chunks,
            budget,
            opt(c.code_bytes),
            opt(c.static_bytes),
            opt(c.stack_bytes),
            opt(c.ram_bytes),
            board
        ));
    }
    s.push_str(&format!(
        "largest frame: {} bytes ({} COBS-framed); AnyController {} bytes; control loop {} bytes\n",
        f.max_frame_bytes, f.max_cobs_frame_bytes, f.any_controller_bytes, f.control_loop_bytes
    ));
    for c in f.controllers.iter().filter(|c| c.board_error.is_some()) {
        if let Some(e) = &c.board_error {
            s.push_str(&format!("{}: not measured: {e}\n", c.name));
        }
    }
    s
}

/// The `footprint` subcommand. Fails if a controller is over its budget.
pub fn run_cli(args: &FootprintArgs) -> Result<(), Box<dyn std::error::Error>> {
    let dir = args.images.clone().or_else(default_image_dir);
    let f = match (&dir, args.state_only) {
        (Some(dir), false) => footprint_on_board(dir, args.ticks),
        (None, false) => {
            eprintln!(
                "host-sim footprint: no freestanding image built (`cargo build --profile image \
                 -p firmware-image`), so only state sizes are given"
            );
            footprint()
        }
        (_, true) => footprint(),
    };
    match args.json.as_deref() {
        None => print!("{}", table(&f)),
        Some("-") => {
            let mut out = std::io::stdout().lock();
            serde_json::to_writer_pretty(&mut out, &f)?;
            writeln!(out)?;
        }
        Some(path) => {
            let json = serde_json::to_string_pretty(&f)?;
            std::fs::write(path, json + "\n")
                .map_err(|e| format!("cannot write the footprint to {path:?}: {e}"))?;
        }
    }
    let over: Vec<&str> = f
        .controllers
        .iter()
        .filter(|c| !c.within_all_budgets())
        .map(|c| c.name.as_str())
        .collect();
    if over.is_empty() {
        Ok(())
    } else {
        Err(format!("over budget: {}", over.join(", ")).into())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_chapter_6_and_7_controller_is_listed_within_budget() {
        let f = footprint();
        for name in [
            "crill-mlp",
            "crill-srn",
            "crill-slp-fb",
            "crill-slp",
            "crill-modal",
            "me",
            "merge-v1",
            "merge-v2",
        ] {
            let c = f
                .controllers
                .iter()
                .find(|c| c.name == name)
                .unwrap_or_else(|| panic!("{name} missing"));
            assert_eq!(c.budget_bytes, Some(2048), "{name}");
            assert!(
                c.within_budget && c.state_bytes <= 2048,
                "{name}: {}",
                c.state_bytes
            );
        }
        assert!(f.controllers.iter().any(|c| c.name == "meeden"));
        assert_eq!(f.max_frame_bytes, protocol::MAX_FRAME);
    }

    #[test]
    fn json_has_the_documented_keys() {
        let v = serde_json::to_value(footprint()).unwrap();
        assert!(v["controllers"].is_array());
        assert!(v["max_frame_bytes"].as_u64().unwrap() > 0);
        let c = &v["controllers"][0];
        for k in ["name", "state_bytes", "budget_bytes"] {
            assert!(!c[k].is_null(), "{k}");
        }
    }
}
