//! Demonstration datasets: sequences of (sensor frame, motor bits) with the world and
//! robot they came from, as a documented JSON-lines file (`docs/DELAYED.md`
//! "Dataset format"); the [`Recorder`] the live viewer uses for hand-driven runs; the
//! loader that refuses a broken or mismatched file with the line and field at fault.
//!
//! ```text
//! {"format":"crill-delayed-dataset","version":1,"world":"delayed-mirror-left","origin":"builtin:delayed-mirror-left","robot":{"kind":"relative","motor_bits":2,"bump":[],"range":[75.0,45.0,15.0,-15.0,-45.0,-75.0],"light":[45.0,-45.0],"extra":0}}
//! {"sequence":0,"label":"teacher delay 5","frames":2,"turn":"right","lost_at":83,"turn_at":88,"go_at":null}
//! {"t":0,"range":[0.42,0.6,1.0,1.0,0.6,0.42],"light":[0.0,0.0],"motor":0}
//! {"t":1,"range":[0.42,0.6,1.0,1.0,0.6,0.42],"light":[0.0,0.0],"motor":2}
//! ```
//!
//! Line 1 is the header; each sequence is a sequence line followed by exactly
//! `frames` frame lines with `t = 0, 1, …`. Floats are written in the shortest form
//! that reads back to the same `f32`, so save → load is exact.

use std::io::Write;
use std::path::{Path, PathBuf};

use serde::Deserialize;
use serde::de::IgnoredAny;
use serde_json::{Map, Value, json};

use crate::world::{Readings, RobotKind, SensorKind, World};

use super::task::TurnDir;

/// The `format` value of the header.
pub const FORMAT: &str = "crill-delayed-dataset";
/// The format version this build reads and writes.
pub const VERSION: u64 = 1;

/// The robot's sensor and motor layout, as the dataset records it.
#[derive(Clone, Debug, PartialEq)]
pub struct Layout {
    /// Motor scheme.
    pub kind: RobotKind,
    /// Bump sensor angles (degrees), in reading order.
    pub bump: Vec<f64>,
    /// Range finder angles (degrees), in reading order.
    pub range: Vec<f64>,
    /// Light sensor angles (degrees), in reading order.
    pub light: Vec<f64>,
    /// Extra channels (1 with a go-signal).
    pub extra: usize,
}

impl Layout {
    /// The layout of `world`'s robot.
    pub fn of(world: &World) -> Layout {
        let angles = |k: SensorKind| {
            world
                .robot
                .sensors_of(k)
                .map(|s| s.angle_deg)
                .collect::<Vec<_>>()
        };
        Layout {
            kind: world.robot.kind,
            bump: angles(SensorKind::Bump),
            range: angles(SensorKind::Range),
            light: angles(SensorKind::Light),
            extra: usize::from(world.go_signal.is_some()),
        }
    }

    /// Motor bits of the scheme.
    pub fn motor_bits(&self) -> u32 {
        self.kind.motor_bits()
    }
}

/// The header line.
#[derive(Clone, Debug, PartialEq)]
pub struct Header {
    /// The world's name.
    pub world: String,
    /// Where the world came from (`builtin:NAME` or a path).
    pub origin: String,
    /// The robot.
    pub robot: Layout,
}

/// One frame: the readings at a tick and the motor command given at it.
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    /// Normalised readings.
    pub readings: Readings,
    /// Motor bits (below `2^motor_bits`).
    pub motor: u8,
}

/// One recorded sequence (a run from a start to its end).
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Sequence {
    /// Free text (`"teacher delay 5 lateral 0"`, `"hand 2026-12-12"`).
    pub label: String,
    /// The turn the demonstration makes, if known.
    pub turn: Option<TurnDir>,
    /// The tick the stimulus was lost, if known.
    pub lost_at: Option<u64>,
    /// The tick of the first turn command, if known.
    pub turn_at: Option<u64>,
    /// The go-signal's tick, if any.
    pub go_at: Option<u64>,
    /// The frames, tick 0 first.
    pub frames: Vec<Frame>,
}

/// A dataset: one world, one robot, any number of sequences.
#[derive(Clone, Debug, PartialEq)]
pub struct Dataset {
    /// The header.
    pub header: Header,
    /// The sequences.
    pub sequences: Vec<Sequence>,
}

/// Why a dataset could not be read, written or used.
#[derive(Clone, Debug, PartialEq)]
pub enum DatasetError {
    /// The file could not be read or written.
    Io {
        /// The path.
        path: PathBuf,
        /// The system's message.
        message: String,
    },
    /// The content is broken or does not fit: at `line` (1-based; 0 = the file as a
    /// whole), `field` names the offending key (`"range[3]"`, `"robot.range"`, …).
    Invalid {
        /// File path or other origin.
        origin: String,
        /// 1-based line.
        line: usize,
        /// The field.
        field: String,
        /// What is wrong.
        message: String,
    },
}

impl std::fmt::Display for DatasetError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            DatasetError::Io { path, message } => {
                write!(f, "dataset {}: {message}", path.display())
            }
            DatasetError::Invalid {
                origin,
                line,
                field,
                message,
            } => {
                if field.is_empty() {
                    write!(f, "dataset {origin}, line {line}: {message}")
                } else {
                    write!(
                        f,
                        "dataset {origin}, line {line}, field `{field}`: {message}"
                    )
                }
            }
        }
    }
}

impl std::error::Error for DatasetError {}

fn invalid(origin: &str, line: usize, field: &str, message: impl Into<String>) -> DatasetError {
    DatasetError::Invalid {
        origin: origin.to_string(),
        line,
        field: field.to_string(),
        message: message.into(),
    }
}

/// A frame that does not fit the layout (what [`Recorder::record`] and
/// [`Dataset::push_frame`] refuse).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FrameMismatch {
    /// The field: `bump`, `range`, `light`, `extra` or `motor`.
    pub field: &'static str,
    /// What the layout expects (a count, or `2^motor_bits` for `motor`).
    pub expected: usize,
    /// What the frame has.
    pub got: usize,
}

impl std::fmt::Display for FrameMismatch {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.field == "motor" {
            write!(
                f,
                "motor {} is not below {} (the robot's motor codes)",
                self.got, self.expected
            )
        } else {
            write!(
                f,
                "{} readings: the robot has {}, the frame has {}",
                self.field, self.expected, self.got
            )
        }
    }
}

impl std::error::Error for FrameMismatch {}

/// Checks a frame against a layout.
pub fn check_frame(layout: &Layout, readings: &Readings, motor: u8) -> Result<(), FrameMismatch> {
    for (field, expected, got) in [
        ("bump", layout.bump.len(), readings.bump.len()),
        ("range", layout.range.len(), readings.range.len()),
        ("light", layout.light.len(), readings.light.len()),
        ("extra", layout.extra, readings.extra.len()),
    ] {
        if expected != got {
            return Err(FrameMismatch {
                field,
                expected,
                got,
            });
        }
    }
    let codes = 1usize << layout.motor_bits();
    if usize::from(motor) >= codes {
        return Err(FrameMismatch {
            field: "motor",
            expected: codes,
            got: usize::from(motor),
        });
    }
    Ok(())
}

impl Dataset {
    /// An empty dataset for `world`'s robot.
    pub fn new(world: &World) -> Dataset {
        Dataset {
            header: Header {
                world: world.name.clone(),
                origin: world.origin.clone(),
                robot: Layout::of(world),
            },
            sequences: Vec::new(),
        }
    }

    /// Total frames over all sequences.
    pub fn frames(&self) -> usize {
        self.sequences.iter().map(|s| s.frames.len()).sum()
    }

    /// Appends a frame to the last sequence (which must exist), checking it.
    ///
    /// # Errors
    /// [`FrameMismatch`] if the frame does not fit the layout; nothing is added.
    pub fn push_frame(&mut self, readings: &Readings, motor: u8) -> Result<(), FrameMismatch> {
        check_frame(&self.header.robot, readings, motor)?;
        if self.sequences.is_empty() {
            self.sequences.push(Sequence::default());
        }
        if let Some(s) = self.sequences.last_mut() {
            s.frames.push(Frame {
                readings: readings.clone(),
                motor,
            });
        }
        Ok(())
    }

    /// Whether this dataset was recorded in `world` with its robot.
    ///
    /// # Errors
    /// [`DatasetError::Invalid`] at line 1 naming the first header field that differs
    /// (`world`, `robot.kind`, `robot.range`, …).
    pub fn check_world(&self, world: &World, origin: &str) -> Result<(), DatasetError> {
        if self.header.world != world.name {
            return Err(invalid(
                origin,
                1,
                "world",
                format!(
                    "recorded in world {:?}, expected {:?}",
                    self.header.world, world.name
                ),
            ));
        }
        self.check_layout(&Layout::of(world), origin)
    }

    /// Whether the robot layout equals `layout`.
    ///
    /// # Errors
    /// [`DatasetError::Invalid`] at line 1 naming the first field that differs.
    pub fn check_layout(&self, layout: &Layout, origin: &str) -> Result<(), DatasetError> {
        let ours = &self.header.robot;
        if ours.kind != layout.kind {
            return Err(invalid(
                origin,
                1,
                "robot.kind",
                format!(
                    "robot {} recorded, expected {}",
                    ours.kind.keyword(),
                    layout.kind.keyword()
                ),
            ));
        }
        for (name, a, b) in [
            ("robot.bump", &ours.bump, &layout.bump),
            ("robot.range", &ours.range, &layout.range),
            ("robot.light", &ours.light, &layout.light),
        ] {
            if a != b {
                return Err(invalid(
                    origin,
                    1,
                    name,
                    format!("sensor angles {a:?} recorded, expected {b:?}"),
                ));
            }
        }
        if ours.extra != layout.extra {
            return Err(invalid(
                origin,
                1,
                "robot.extra",
                format!(
                    "{} extra channels recorded, expected {}",
                    ours.extra, layout.extra
                ),
            ));
        }
        Ok(())
    }

    /// Writes the dataset in the file format.
    ///
    /// # Errors
    /// The writer's error.
    pub fn write_to(&self, mut w: impl Write) -> std::io::Result<()> {
        let r = &self.header.robot;
        let header = json!({
            "format": FORMAT,
            "version": VERSION,
            "world": self.header.world,
            "origin": self.header.origin,
            "robot": {
                "kind": r.kind.keyword(),
                "motor_bits": r.motor_bits(),
                "bump": r.bump,
                "range": r.range,
                "light": r.light,
                "extra": r.extra,
            }
        });
        writeln!(w, "{header}")?;
        for (i, s) in self.sequences.iter().enumerate() {
            let line = json!({
                "sequence": i,
                "label": s.label,
                "frames": s.frames.len(),
                "turn": s.turn.map(|t| t.name()),
                "lost_at": s.lost_at,
                "turn_at": s.turn_at,
                "go_at": s.go_at,
            });
            writeln!(w, "{line}")?;
            for (t, f) in s.frames.iter().enumerate() {
                let mut m = Map::new();
                m.insert("t".into(), json!(t));
                if !r.bump.is_empty() {
                    m.insert("bump".into(), json!(f.readings.bump.as_slice()));
                }
                m.insert("range".into(), json!(f.readings.range.as_slice()));
                m.insert("light".into(), json!(f.readings.light.as_slice()));
                if r.extra > 0 {
                    m.insert("extra".into(), json!(f.readings.extra.as_slice()));
                }
                m.insert("motor".into(), json!(f.motor));
                writeln!(w, "{}", Value::Object(m))?;
            }
        }
        Ok(())
    }

    /// The dataset as file text.
    pub fn to_text(&self) -> String {
        let mut v = Vec::new();
        // Writing to a Vec cannot fail.
        let _ = self.write_to(&mut v);
        String::from_utf8(v).unwrap_or_default()
    }

    /// Saves to `path` (written to `path.tmp` first, then renamed, so an existing file
    /// is never left half-written).
    ///
    /// # Errors
    /// [`DatasetError::Io`].
    pub fn save(&self, path: impl AsRef<Path>) -> Result<(), DatasetError> {
        let path = path.as_ref();
        let io = |e: std::io::Error| DatasetError::Io {
            path: path.to_path_buf(),
            message: e.to_string(),
        };
        let mut tmp = path.as_os_str().to_owned();
        tmp.push(".tmp");
        let tmp = PathBuf::from(tmp);
        {
            let f = std::fs::File::create(&tmp).map_err(io)?;
            let mut w = std::io::BufWriter::new(f);
            self.write_to(&mut w).map_err(io)?;
            w.flush().map_err(io)?;
        }
        std::fs::rename(&tmp, path).map_err(io)
    }

    /// Reads a dataset file.
    ///
    /// # Errors
    /// [`DatasetError::Io`] or [`DatasetError::Invalid`] (line and field).
    pub fn load(path: impl AsRef<Path>) -> Result<Dataset, DatasetError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|e| DatasetError::Io {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        Dataset::parse(&text, &path.display().to_string())
    }

    /// Parses dataset text; `origin` names it in messages.
    ///
    /// # Errors
    /// [`DatasetError::Invalid`] at the first problem, with its line and field.
    pub fn parse(text: &str, origin: &str) -> Result<Dataset, DatasetError> {
        let mut lines = text
            .lines()
            .enumerate()
            .map(|(i, l)| (i + 1, l))
            .filter(|(_, l)| !l.trim().is_empty());
        let Some((hl, htext)) = lines.next() else {
            return Err(invalid(origin, 0, "", "empty file: no header line"));
        };
        let at = |line| Place { origin, line };
        let mut ds = Dataset {
            header: parse_header(at(hl), htext)?,
            sequences: Vec::new(),
        };
        let layout = ds.header.robot.clone();
        // the open sequence's line and the frames it still lacks
        let mut open: Option<(usize, usize)> = None;
        for (line, l) in lines {
            let p = at(line);
            let kind: LineKind = p.read(l)?;
            match open {
                None | Some((_, 0)) => {
                    let (s, frames) = parse_sequence(p, l, &kind, ds.sequences.len())?;
                    open = Some((line, frames));
                    ds.sequences.push(s);
                }
                Some((seq_line, remaining)) => {
                    if kind.sequence.is_some() {
                        return Err(p.invalid(
                            "sequence",
                            format!(
                                "a new sequence while the sequence on line {seq_line} still lacks {remaining} frame(s)"
                            ),
                        ));
                    }
                    // Cannot fail: a sequence was pushed when `open` was set.
                    let Some(seq) = ds.sequences.last_mut() else {
                        return Err(p.invalid("", "frame before any sequence"));
                    };
                    seq.frames
                        .push(parse_frame(p, l, &layout, seq.frames.len())?);
                    open = Some((seq_line, remaining - 1));
                }
            }
        }
        if let Some((seq_line, remaining)) = open
            && remaining > 0
        {
            return Err(invalid(
                origin,
                seq_line,
                "frames",
                format!("the file ends {remaining} frame(s) short of this sequence (truncated?)"),
            ));
        }
        Ok(ds)
    }

    /// [`Dataset::load`] and [`Dataset::check_world`].
    ///
    /// # Errors
    /// As both.
    pub fn load_for(path: impl AsRef<Path>, world: &World) -> Result<Dataset, DatasetError> {
        let path = path.as_ref();
        let ds = Dataset::load(path)?;
        ds.check_world(world, &path.display().to_string())?;
        Ok(ds)
    }
}

/// A line of the file, for messages and for reading it.
#[derive(Clone, Copy)]
struct Place<'a> {
    origin: &'a str,
    line: usize,
}

impl Place<'_> {
    fn invalid(&self, field: &str, message: impl Into<String>) -> DatasetError {
        invalid(self.origin, self.line, field, message)
    }

    /// The line's JSON as a `T`; a failure names the field at fault by its path
    /// (`robot.range[2]`, `motor`).
    fn read<'de, T: Deserialize<'de>>(&self, text: &'de str) -> Result<T, DatasetError> {
        // every line is an object (serde would also take a struct from an array)
        if !text.trim_start().starts_with('{') {
            return Err(self.invalid("", "not a JSON object"));
        }
        let mut de = serde_json::Deserializer::from_str(text);
        let v = serde_path_to_error::deserialize(&mut de)
            .map_err(|e| self.json_error(&e.path().to_string(), e.inner()))?;
        de.end().map_err(|e| self.json_error("", &e))?;
        Ok(v)
    }

    fn json_error(&self, path: &str, e: &serde_json::Error) -> DatasetError {
        let full = e.to_string();
        let position = format!(" at line {} column {}", e.line(), e.column());
        let what = full.strip_suffix(&position).unwrap_or(&full);
        if !e.is_data() {
            return self.invalid(
                "",
                format!("not valid JSON ({what} at column {})", e.column()),
            );
        }
        let path = if path == "." { "" } else { path };
        // serde names a missing or unknown field in its message
        let named = ["missing field `", "unknown field `"]
            .iter()
            .find_map(|p| what.strip_prefix(p))
            .and_then(|rest| rest.split('`').next());
        // a missing field's path is its object's, an unknown field's its own
        let field = match named {
            Some(f) if path.is_empty() => f.to_string(),
            Some(f) if path == f || path.ends_with(&format!(".{f}")) => path.to_string(),
            Some(f) => format!("{path}.{f}"),
            None => path.to_string(),
        };
        self.invalid(&field, what)
    }
}

/// What a line is: a sequence line has `sequence`, a frame line `t`.
#[derive(Deserialize)]
struct LineKind {
    sequence: Option<IgnoredAny>,
    t: Option<IgnoredAny>,
}

/// The header's `format` and `version`, read before the rest so that a file of
/// another kind or version is named as such.
#[derive(Deserialize)]
struct FormatLine {
    format: Option<String>,
    version: Option<u64>,
}

/// The header line (besides `format` and `version`).
#[derive(Deserialize)]
struct HeaderLine {
    world: String,
    origin: Option<String>,
    robot: RobotLine,
}

/// The header's `robot`.
#[derive(Deserialize)]
struct RobotLine {
    kind: String,
    motor_bits: Option<u64>,
    #[serde(default)]
    bump: Vec<f64>,
    #[serde(default)]
    range: Vec<f64>,
    #[serde(default)]
    light: Vec<f64>,
    #[serde(default)]
    extra: usize,
}

/// A sequence line.
#[derive(Deserialize)]
struct SequenceLine {
    sequence: u64,
    frames: usize,
    label: Option<String>,
    turn: Option<TurnDir>,
    lost_at: Option<u64>,
    turn_at: Option<u64>,
    go_at: Option<u64>,
}

/// A frame line: nothing but these fields.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FrameLine {
    t: u64,
    bump: Option<Vec<bool>>,
    range: Option<Vec<f64>>,
    light: Option<Vec<f64>>,
    extra: Option<Vec<f64>>,
    motor: u64,
}

fn parse_header(p: Place<'_>, text: &str) -> Result<Header, DatasetError> {
    let f: FormatLine = p.read(text)?;
    match f.format.as_deref() {
        Some(FORMAT) => {}
        Some(x) => {
            return Err(p.invalid(
                "format",
                format!("{x:?} is not {FORMAT:?} (not a delayed-response dataset)"),
            ));
        }
        None => {
            return Err(p.invalid(
                "format",
                format!("missing: the first line must be the header with \"format\":\"{FORMAT}\""),
            ));
        }
    }
    let version = f.version.ok_or_else(|| p.invalid("version", "missing"))?;
    if version != VERSION {
        return Err(p.invalid(
            "version",
            format!("version {version}; this build reads version {VERSION}"),
        ));
    }
    let h: HeaderLine = p.read(text)?;
    Ok(Header {
        world: h.world,
        origin: h.origin.unwrap_or_default(),
        robot: parse_robot(p, h.robot)?,
    })
}

fn parse_robot(p: Place<'_>, r: RobotLine) -> Result<Layout, DatasetError> {
    let kind = RobotKind::from_keyword(&r.kind).ok_or_else(|| {
        p.invalid(
            "robot.kind",
            format!("{:?} is not track, absolute or relative", r.kind),
        )
    })?;
    if let Some(mb) = r.motor_bits
        && mb != u64::from(kind.motor_bits())
    {
        return Err(p.invalid(
            "robot.motor_bits",
            format!(
                "{mb} does not match the {} robot's {}",
                kind.keyword(),
                kind.motor_bits()
            ),
        ));
    }
    let at_most = |k: &str, n: usize, cap: usize, what: &str| {
        if n > cap {
            Err(p.invalid(&format!("robot.{k}"), format!("{n} {what}, at most {cap}")))
        } else {
            Ok(())
        }
    };
    at_most("bump", r.bump.len(), crate::world::MAX_BUMP, "sensors")?;
    at_most("range", r.range.len(), crate::world::MAX_RANGE, "sensors")?;
    at_most("light", r.light.len(), crate::world::MAX_LIGHT, "sensors")?;
    at_most("extra", r.extra, crate::world::MAX_EXTRA, "extra channels")?;
    Ok(Layout {
        kind,
        bump: r.bump,
        range: r.range,
        light: r.light,
        extra: r.extra,
    })
}

/// Sequence number `index` from its line, with the frames it announces.
fn parse_sequence(
    p: Place<'_>,
    text: &str,
    kind: &LineKind,
    index: usize,
) -> Result<(Sequence, usize), DatasetError> {
    if kind.t.is_some() && kind.sequence.is_none() {
        return Err(p.invalid(
            "t",
            "a frame line where a sequence line was expected (more frames than the sequence's `frames`)",
        ));
    }
    let s: SequenceLine = p.read(text)?;
    if s.sequence != index as u64 {
        return Err(p.invalid(
            "sequence",
            format!("sequence {}, expected {index}", s.sequence),
        ));
    }
    let seq = Sequence {
        label: s.label.unwrap_or_default(),
        turn: s.turn,
        lost_at: s.lost_at,
        turn_at: s.turn_at,
        go_at: s.go_at,
        frames: Vec::with_capacity(s.frames),
    };
    Ok((seq, s.frames))
}

/// Frame `t = index` of a sequence from its line, checked against the layout.
fn parse_frame(
    p: Place<'_>,
    text: &str,
    layout: &Layout,
    index: usize,
) -> Result<Frame, DatasetError> {
    let f: FrameLine = p.read(text)?;
    if f.t != index as u64 {
        return Err(p.invalid("t", format!("tick {}, expected {index}", f.t)));
    }
    let reading = |field: &str, x: f64| {
        if (0.0..=1.0).contains(&x) {
            Ok(x as f32)
        } else {
            Err(p.invalid(
                field,
                format!("{x} is outside [0, 1] (readings are normalised)"),
            ))
        }
    };
    let mut r = Readings::default();
    fill(p, "bump", f.bump, layout.bump.len(), &mut r.bump, |_, b| {
        Ok(b)
    })?;
    fill(
        p,
        "range",
        f.range,
        layout.range.len(),
        &mut r.range,
        reading,
    )?;
    fill(
        p,
        "light",
        f.light,
        layout.light.len(),
        &mut r.light,
        reading,
    )?;
    fill(p, "extra", f.extra, layout.extra, &mut r.extra, reading)?;
    let codes = 1u64 << layout.motor_bits();
    let motor = u8::try_from(f.motor)
        .ok()
        .filter(|&m| u64::from(m) < codes)
        .ok_or_else(|| {
            p.invalid(
                "motor",
                format!(
                    "{} is not a motor code of the {}-bit robot (0..{})",
                    f.motor,
                    layout.motor_bits(),
                    codes - 1
                ),
            )
        })?;
    Ok(Frame { readings: r, motor })
}

/// Fills `out` with the `n` values of field `k` (absent: none, which only `n = 0`
/// allows), each through `check` with its field name (`range[3]`).
fn fill<T, U, const N: usize>(
    p: Place<'_>,
    k: &str,
    values: Option<Vec<T>>,
    n: usize,
    out: &mut heapless::Vec<U, N>,
    check: impl Fn(&str, T) -> Result<U, DatasetError>,
) -> Result<(), DatasetError> {
    let values = match values {
        None if n == 0 => Vec::new(),
        None => return Err(p.invalid(k, format!("missing (the robot has {n})"))),
        Some(v) => v,
    };
    if values.len() != n {
        return Err(p.invalid(k, format!("{} values, the robot has {n}", values.len())));
    }
    if n > N {
        return Err(p.invalid(k, format!("more than {N} values")));
    }
    for (i, x) in values.into_iter().enumerate() {
        // Cannot fail: the length was checked against N.
        let _ = out.push(check(&format!("{k}[{i}]"), x)?);
    }
    Ok(())
}

/// Why [`Recorder::record`] refused a frame.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum RecordError {
    /// No sequence is open ([`Recorder::start`] first).
    NotRecording,
    /// The frame does not fit the robot.
    Mismatch(FrameMismatch),
}

impl std::fmt::Display for RecordError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RecordError::NotRecording => write!(f, "not recording (start a sequence first)"),
            RecordError::Mismatch(m) => write!(f, "frame refused: {m}"),
        }
    }
}

impl std::error::Error for RecordError {}

/// Records hand-driven (or any) runs into a [`Dataset`], one sequence per
/// start / stop. What the live viewer's `r` key drives:
///
/// ```
/// use host_sim::delayed::dataset::Recorder;
/// use host_sim::world::{Sim, World};
/// let world = World::builtin("delayed-mirror-left").unwrap();
/// let mut sim = Sim::new(&world, 0);
/// let mut rec = Recorder::new(&world);
/// rec.start("by hand");
/// for _ in 0..3 {
///     let r = sim.sense();
///     let motor = 0; // straight: the key the user pressed
///     rec.record(&r, motor).unwrap();
///     sim.step(motor);
/// }
/// assert_eq!(rec.stop(), Some(3));
/// assert_eq!(rec.dataset().sequences.len(), 1);
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct Recorder {
    dataset: Dataset,
    open: Option<Sequence>,
}

impl Recorder {
    /// A recorder for runs in `world`.
    pub fn new(world: &World) -> Recorder {
        Recorder {
            dataset: Dataset::new(world),
            open: None,
        }
    }

    /// Opens a new sequence (closing an open one first).
    pub fn start(&mut self, label: impl Into<String>) {
        self.stop();
        self.open = Some(Sequence {
            label: label.into(),
            ..Sequence::default()
        });
    }

    /// Whether a sequence is open.
    pub fn is_recording(&self) -> bool {
        self.open.is_some()
    }

    /// Frames in the open sequence.
    pub fn open_frames(&self) -> usize {
        self.open.as_ref().map_or(0, |s| s.frames.len())
    }

    /// Records one frame: the readings at a tick and the motor command given at it.
    ///
    /// # Errors
    /// [`RecordError`]; a refused frame is not recorded and nothing else changes.
    pub fn record(&mut self, readings: &Readings, motor: u8) -> Result<(), RecordError> {
        let Some(s) = self.open.as_mut() else {
            return Err(RecordError::NotRecording);
        };
        check_frame(&self.dataset.header.robot, readings, motor).map_err(RecordError::Mismatch)?;
        s.frames.push(Frame {
            readings: readings.clone(),
            motor,
        });
        Ok(())
    }

    /// Closes the open sequence; returns its frame count (`None` if none was open). An
    /// empty sequence is dropped.
    pub fn stop(&mut self) -> Option<usize> {
        let s = self.open.take()?;
        let n = s.frames.len();
        if n > 0 {
            self.dataset.sequences.push(s);
        }
        Some(n)
    }

    /// The closed sequences.
    pub fn dataset(&self) -> &Dataset {
        &self.dataset
    }

    /// Closes the open sequence and returns the dataset.
    pub fn finish(mut self) -> Dataset {
        self.stop();
        self.dataset
    }

    /// Saves the closed sequences and the open one so far (the open one stays open).
    ///
    /// # Errors
    /// [`DatasetError::Io`].
    pub fn save(&self, path: impl AsRef<Path>) -> Result<(), DatasetError> {
        let mut ds = self.dataset.clone();
        if let Some(s) = &self.open
            && !s.frames.is_empty()
        {
            ds.sequences.push(s.clone());
        }
        ds.save(path)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const HEADER: &str = r#"{"format":"crill-delayed-dataset","version":1,"world":"w","robot":{"kind":"relative","range":[10.0,-10.0],"light":[0.0]}}"#;
    const SEQ: &str = r#"{"sequence":0,"frames":1,"turn":"left"}"#;
    const FRAME: &str = r#"{"t":0,"range":[0.5,1.0],"light":[0.25],"motor":1}"#;

    /// (line, field, message) of parsing `lines`.
    fn err(lines: &[&str]) -> (usize, String, String) {
        match Dataset::parse(&lines.join("\n"), "x").unwrap_err() {
            DatasetError::Invalid {
                line,
                field,
                message,
                ..
            } => (line, field, message),
            e => panic!("{e}"),
        }
    }

    #[test]
    fn a_small_file_parses() {
        let ds = Dataset::parse(&[HEADER, SEQ, FRAME].join("\n"), "x").unwrap();
        assert_eq!(ds.header.robot.range, vec![10.0, -10.0]);
        assert_eq!(ds.header.origin, "");
        let s = &ds.sequences[0];
        assert_eq!((s.turn, s.label.as_str()), (Some(TurnDir::Left), ""));
        assert_eq!(s.frames[0].readings.range.as_slice(), &[0.5, 1.0]);
        assert_eq!(s.frames[0].motor, 1);
    }

    #[test]
    fn wrong_types_name_the_field_by_its_path() {
        let h = HEADER.replace("[10.0,-10.0]", r#"[10.0,"x"]"#);
        let (line, field, msg) = err(&[&h]);
        assert_eq!((line, field.as_str()), (1, "robot.range[1]"));
        assert!(msg.contains("expected f64"), "{msg}");
        let (line, field, _) = err(&[HEADER, &SEQ.replace("\"left\"", "\"up\"")]);
        assert_eq!((line, field.as_str()), (2, "turn"));
        let (line, field, _) = err(&[HEADER, SEQ, &FRAME.replace("\"motor\":1", "\"motor\":-1")]);
        assert_eq!((line, field.as_str()), (3, "motor"));
        let (line, field, _) = err(&[HEADER, SEQ, &FRAME.replace("[0.25]", "[true]")]);
        assert_eq!((line, field.as_str()), (3, "light[0]"));
    }

    #[test]
    fn missing_and_unknown_fields_are_named() {
        let h = HEADER.replace(r#""kind":"relative","#, "");
        let (line, field, msg) = err(&[&h]);
        assert_eq!((line, field.as_str()), (1, "robot.kind"));
        assert!(msg.contains("missing"), "{msg}");
        let h = HEADER.replace(r#""version":1,"#, "");
        assert_eq!(err(&[&h]).1, "version");
        let (line, field, _) = err(&[HEADER, r#"{"sequence":0}"#]);
        assert_eq!((line, field.as_str()), (2, "frames"));
        let f = FRAME.replace("\"motor\":1", "\"motor\":1,\"speed\":3");
        let (line, field, msg) = err(&[HEADER, SEQ, &f]);
        assert_eq!((line, field.as_str()), (3, "speed"));
        assert!(msg.contains("unknown field"), "{msg}");
    }

    #[test]
    fn lines_of_the_wrong_kind_are_refused() {
        let (line, field, _) = err(&[HEADER, FRAME]);
        assert_eq!((line, field.as_str()), (2, "t"));
        let two = SEQ.replace("\"frames\":1", "\"frames\":2");
        let (line, field, msg) = err(&[HEADER, &two, FRAME, SEQ]);
        assert_eq!((line, field.as_str()), (4, "sequence"));
        assert!(msg.contains("line 2"), "{msg}");
        let (line, _, msg) = err(&[HEADER, "[1,2]"]);
        assert_eq!(line, 2);
        assert!(msg.contains("not a JSON object"), "{msg}");
        let (_, _, msg) = err(&[HEADER, r#"{"t":0} trailing"#]);
        assert!(msg.contains("not valid JSON"), "{msg}");
        let (line, field, _) = err(&[r#"{"format":"other","version":1}"#]);
        assert_eq!((line, field.as_str()), (1, "format"));
    }
}
