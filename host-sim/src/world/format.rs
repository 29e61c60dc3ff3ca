//! The world file format (documented in `docs/WORLD-FORMAT.md`): one statement per
//! line, `#` starts a comment, tokens separated by white space.
//!
//! Parsing never panics and reports every problem it finds, each with its line (1-based;
//! 0 = the file as a whole, e.g. a missing `size`) and the field concerned.

use super::geometry::{Seg, V2, polygon_area, polygon_self_intersection};
use super::lights::touches;
use super::models::{Fault, FaultMode, SensorModels};
use super::robot::{Diagonal, RobotKind};
use super::sensors::{SensorKind, SensorSpec};
use super::{
    Constants, Flags, GoSignal, Light, MAX_LIGHTS, Object, Pose, RobotSpec, Shape, Task, WorldDesc,
};
use std::collections::HashMap;
use std::path::PathBuf;

/// One problem in a world description.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct WorldError {
    /// 1-based line; 0 = the file as a whole.
    pub line: usize,
    /// The field (keyword or argument name) concerned.
    pub field: String,
    /// What is wrong.
    pub message: String,
}

impl std::fmt::Display for WorldError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.line == 0 {
            write!(f, "{}: {}", self.field, self.message)
        } else {
            write!(f, "line {}: {}: {}", self.line, self.field, self.message)
        }
    }
}

impl std::error::Error for WorldError {}

/// Loading a world file failed.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum WorldFileError {
    /// It could not be read.
    Io {
        /// The path given.
        path: PathBuf,
        /// Why.
        message: String,
    },
    /// It was read but is not a valid world.
    Invalid {
        /// File path or `builtin:NAME`.
        origin: String,
        /// Every problem found.
        errors: Vec<WorldError>,
    },
}

impl std::fmt::Display for WorldFileError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            WorldFileError::Io { path, message } => {
                write!(f, "cannot read world file {}: {message}", path.display())
            }
            WorldFileError::Invalid { origin, errors } => {
                write!(f, "{origin}: invalid world ({} problems)", errors.len())?;
                for e in errors {
                    write!(f, "\n  {}", located(origin, e))?;
                }
                Ok(())
            }
        }
    }
}

impl std::error::Error for WorldFileError {}

/// `origin:line: field: message` (compiler style).
pub fn located(origin: &str, e: &WorldError) -> String {
    if e.line == 0 {
        format!("{origin}: {}: {}", e.field, e.message)
    } else {
        format!("{origin}:{}: {}: {}", e.line, e.field, e.message)
    }
}

struct Parser {
    errors: Vec<WorldError>,
    seen: HashMap<&'static str, usize>,
}

impl Parser {
    fn err(&mut self, line: usize, field: impl Into<String>, message: impl Into<String>) {
        self.errors.push(WorldError {
            line,
            field: field.into(),
            message: message.into(),
        });
    }

    /// Check a singleton keyword is not repeated.
    fn once(&mut self, line: usize, kw: &'static str) -> bool {
        if let Some(&first) = self.seen.get(kw) {
            self.err(line, kw, format!("repeated (first given on line {first})"));
            false
        } else {
            self.seen.insert(kw, line);
            true
        }
    }

    fn arity(
        &mut self,
        line: usize,
        kw: &str,
        args: &[&str],
        min: usize,
        max: usize,
        usage: &str,
    ) -> bool {
        if args.len() < min || args.len() > max {
            let want = if min == max {
                format!("{min}")
            } else if max == usize::MAX {
                format!("at least {min}")
            } else {
                format!("{min} to {max}")
            };
            self.err(
                line,
                kw,
                format!(
                    "expects {want} arguments, got {} (usage: {usage})",
                    args.len()
                ),
            );
            false
        } else {
            true
        }
    }

    fn num(&mut self, line: usize, field: &str, tok: &str) -> Option<f64> {
        match tok.parse::<f64>() {
            Ok(v) if v.is_finite() => Some(v),
            Ok(_) => {
                self.err(line, field, format!("`{tok}` is not a finite number"));
                None
            }
            Err(_) => {
                self.err(line, field, format!("`{tok}` is not a number"));
                None
            }
        }
    }

    fn positive(&mut self, line: usize, field: &str, tok: &str) -> Option<f64> {
        let v = self.num(line, field, tok)?;
        if v > 0.0 {
            Some(v)
        } else {
            self.err(line, field, format!("must be > 0, got {v}"));
            None
        }
    }

    fn non_negative(&mut self, line: usize, field: &str, tok: &str) -> Option<f64> {
        let v = self.num(line, field, tok)?;
        if v >= 0.0 {
            Some(v)
        } else {
            self.err(line, field, format!("must be ≥ 0, got {v}"));
            None
        }
    }

    fn uint(&mut self, line: usize, field: &str, tok: &str) -> Option<u64> {
        match tok.parse::<u64>() {
            Ok(v) => Some(v),
            Err(_) => {
                self.err(line, field, format!("`{tok}` is not a whole number ≥ 0"));
                None
            }
        }
    }

    fn flags(&mut self, line: usize, tok: &str) -> Option<Flags> {
        let mut f = Flags::default();
        let mut ok = true;
        for c in tok.chars() {
            let slot = match c {
                'b' => &mut f.bump,
                'r' => &mut f.range,
                'l' => &mut f.light,
                _ => {
                    self.err(
                        line,
                        "flags",
                        format!("`{tok}`: unknown flag `{c}` (flags are letters b = bump, r = range, l = light)"),
                    );
                    ok = false;
                    break;
                }
            };
            if *slot {
                self.err(line, "flags", format!("`{tok}`: flag `{c}` given twice"));
                ok = false;
                break;
            }
            *slot = true;
        }
        if ok && tok.is_empty() {
            ok = false;
        }
        ok.then_some(f)
    }

    fn point(&mut self, line: usize, fx: &str, fy: &str, tx: &str, ty: &str) -> Option<V2> {
        let x = self.num(line, fx, tx);
        let y = self.num(line, fy, ty);
        Some(V2::new(x?, y?))
    }
}

/// Parse a world file's text into a description (syntax and per-line checks only;
/// [`validate`] does the whole-world checks).
pub fn parse_desc(text: &str, origin: &str) -> Result<WorldDesc, Vec<WorldError>> {
    match parse_partial(text, origin) {
        (Some(d), e) if e.is_empty() => Ok(d),
        (_, e) => Err(e),
    }
}

/// Parse and check a world file's text: every syntax problem, plus the whole-world
/// checks of [`validate`] on what did parse (when size, robot and start did), sorted by
/// line (whole-file problems last).
pub fn parse_and_validate(text: &str, origin: &str) -> Result<WorldDesc, Vec<WorldError>> {
    let (desc, mut errors) = parse_partial(text, origin);
    let Some(mut desc) = desc else {
        return Err(sorted(errors));
    };
    normalise(&mut desc);
    errors.extend(validate(&desc));
    if errors.is_empty() {
        Ok(desc)
    } else {
        Err(sorted(errors))
    }
}

fn sorted(mut e: Vec<WorldError>) -> Vec<WorldError> {
    e.sort_by_key(|e| if e.line == 0 { usize::MAX } else { e.line });
    e
}

/// What the lines parsed so far say (before the whole-file requirements).
#[derive(Default)]
struct Draft {
    name: Option<String>,
    description: String,
    size: Option<V2>,
    objects: Vec<Object>,
    /// (light, explicit order)
    lights: Vec<(Light, bool)>,
    kind: Option<RobotKind>,
    radius: Option<f64>,
    /// (pose, heading given)
    start: Option<(Pose, bool)>,
    /// (spec, width given)
    sensors: Vec<(SensorSpec, bool)>,
    constants: Constants,
    /// (task, line)
    task: Option<(Task, usize)>,
    go_signal: Option<GoSignal>,
    max_ticks: Option<u64>,
    models: SensorModels,
}

/// One statement: a line's keyword and arguments (comment stripped).
struct Statement<'a> {
    /// 1-based line.
    line: usize,
    /// The keyword (first token), as spelt in [`DIRECTIVES`].
    kw: &'static str,
    /// The tokens after it.
    args: &'a [&'a str],
    /// The line without its comment.
    content: &'a str,
}

/// Parses one directive's statement into the draft, reporting its problems.
type Directive = fn(&mut Parser, &mut Draft, &Statement<'_>);

/// Every keyword of the format with its handler, in the order the docs list them.
const DIRECTIVES: &[(&str, Directive)] = &[
    ("name", name),
    ("description", description),
    ("size", size),
    ("wall", wall),
    ("polygon", polygon),
    ("box", rect),
    ("light", light),
    ("robot", robot),
    ("radius", radius),
    ("start", start),
    ("sensor", sensor),
    ("range_max", range_max),
    ("light_k", light_k),
    ("light_clamp", light_clamp),
    ("light_radius", light_radius),
    ("contact", contact),
    ("noise", noise),
    ("adc", adc),
    ("gain", gain),
    ("offset", offset),
    ("drift", drift),
    ("ambient", ambient),
    ("stuck", stuck),
    ("dead", dead),
    ("bump_false", bump_false),
    ("bump_miss", bump_miss),
    ("diagonal", diagonal),
    ("task", task),
    ("go_signal", go_signal),
    ("max_ticks", max_ticks),
];

/// The description built from the lines that parsed (if size, robot and start did),
/// and every syntax problem.
fn parse_partial(text: &str, origin: &str) -> (Option<WorldDesc>, Vec<WorldError>) {
    let mut p = Parser {
        errors: Vec::new(),
        seen: HashMap::new(),
    };
    let mut draft = Draft::default();
    for (i, raw) in text.lines().enumerate() {
        let content = raw.split('#').next().unwrap_or("");
        let toks: Vec<&str> = content.split_whitespace().collect();
        let Some((&word, args)) = toks.split_first() else {
            continue;
        };
        let line = i + 1;
        match DIRECTIVES.iter().find(|(k, _)| *k == word) {
            Some(&(kw, directive)) => {
                let st = Statement {
                    line,
                    kw,
                    args,
                    content,
                };
                directive(&mut p, &mut draft, &st);
            }
            None => unknown_keyword(&mut p, line, word),
        }
    }
    require_whole_file(&mut p, &draft);
    let desc = finish(&p, draft, origin);
    (desc, p.errors)
}

fn unknown_keyword(p: &mut Parser, line: usize, word: &str) {
    let known: Vec<&str> = DIRECTIVES.iter().map(|(k, _)| *k).collect();
    p.err(
        line,
        "keyword",
        format!(
            "unknown keyword `{word}` (expected one of: {})",
            known.join(", ")
        ),
    );
}

impl Parser {
    /// A singleton keyword with exactly one argument: not repeated, arity 1.
    fn single_arg(&mut self, st: &Statement<'_>, usage: &str) -> bool {
        self.once(st.line, st.kw) && self.arity(st.line, st.kw, st.args, 1, 1, usage)
    }

    /// A singleton constant `KW VALUE`, its value checked by `check`.
    fn constant(
        &mut self,
        st: &Statement<'_>,
        usage: &str,
        check: fn(&mut Parser, usize, &str, &str) -> Option<f64>,
    ) -> Option<f64> {
        if self.single_arg(st, usage) {
            check(self, st.line, st.kw, st.args[0])
        } else {
            None
        }
    }

    /// Optional FLAGS argument, `default` when absent.
    fn flags_or(&mut self, line: usize, tok: Option<&&str>, default: Flags) -> Option<Flags> {
        match tok {
            Some(t) => self.flags(line, t),
            None => Some(default),
        }
    }
}

fn name(p: &mut Parser, d: &mut Draft, st: &Statement<'_>) {
    if p.single_arg(st, "name NAME") {
        d.name = Some(st.args[0].to_string());
    }
}

fn description(p: &mut Parser, d: &mut Draft, st: &Statement<'_>) {
    if p.once(st.line, "description") {
        d.description = st
            .content
            .trim_start()
            .strip_prefix("description")
            .unwrap_or("")
            .trim()
            .to_string();
    }
}

fn size(p: &mut Parser, d: &mut Draft, st: &Statement<'_>) {
    let (line, args) = (st.line, st.args);
    if !(p.once(line, "size") && p.arity(line, st.kw, args, 2, 2, "size W H")) {
        return;
    }
    let w = p.positive(line, "width", args[0]);
    let h = p.positive(line, "height", args[1]);
    if let (Some(w), Some(h)) = (w, h) {
        if w > 100_000.0 || h > 100_000.0 {
            p.err(line, "size", "at most 100000 units a side");
        } else {
            d.size = Some(V2::new(w, h));
        }
    }
}

fn wall(p: &mut Parser, d: &mut Draft, st: &Statement<'_>) {
    let (line, args) = (st.line, st.args);
    if !p.arity(line, st.kw, args, 4, 5, "wall X1 Y1 X2 Y2 [FLAGS]") {
        return;
    }
    let a = p.point(line, "x1", "y1", args[0], args[1]);
    let b = p.point(line, "x2", "y2", args[2], args[3]);
    let flags = p.flags_or(line, args.get(4), Flags::WALL);
    if let (Some(a), Some(b), Some(flags)) = (a, b, flags) {
        d.objects.push(Object {
            shape: Shape::Wall { a, b },
            flags,
            line,
        });
    }
}

fn polygon(p: &mut Parser, d: &mut Draft, st: &Statement<'_>) {
    let (line, args) = (st.line, st.args);
    let usage = "polygon FLAGS X1 Y1 X2 Y2 X3 Y3 ...";
    if !p.arity(line, st.kw, args, 7, usize::MAX, usage) {
        return;
    }
    let flags = p.flags(line, args[0]);
    if let (Some(pts), Some(flags)) = (vertices(p, line, &args[1..]), flags) {
        d.objects.push(Object {
            shape: Shape::Polygon(pts),
            flags,
            line,
        });
    }
}

/// A polygon's `X Y` pairs (every bad coordinate reported).
fn vertices(p: &mut Parser, line: usize, coords: &[&str]) -> Option<Vec<V2>> {
    if !coords.len().is_multiple_of(2) {
        p.err(
            line,
            "vertices",
            format!(
                "odd number of coordinates ({}): each vertex is X Y",
                coords.len()
            ),
        );
        return None;
    }
    let mut pts = Vec::new();
    let mut ok = true;
    for (k, xy) in coords.chunks(2).enumerate() {
        let (fx, fy) = (format!("x{}", k + 1), format!("y{}", k + 1));
        match p.point(line, &fx, &fy, xy[0], xy[1]) {
            Some(v) => pts.push(v),
            None => ok = false,
        }
    }
    ok.then_some(pts)
}

fn rect(p: &mut Parser, d: &mut Draft, st: &Statement<'_>) {
    let (line, args) = (st.line, st.args);
    if !p.arity(line, st.kw, args, 4, 5, "box X Y W H [FLAGS]") {
        return;
    }
    let at = p.point(line, "x", "y", args[0], args[1]);
    let w = p.positive(line, "w", args[2]);
    let h = p.positive(line, "h", args[3]);
    let flags = p.flags_or(line, args.get(4), Flags::LOW);
    if let (Some(at), Some(w), Some(h), Some(flags)) = (at, w, h, flags) {
        d.objects.push(Object {
            shape: Shape::Rect {
                min: at,
                max: at + V2::new(w, h),
            },
            flags,
            line,
        });
    }
}

fn light(p: &mut Parser, d: &mut Draft, st: &Statement<'_>) {
    let (line, args) = (st.line, st.args);
    if !p.arity(line, st.kw, args, 2, 3, "light X Y [ORDER]") {
        return;
    }
    let pos = p.point(line, "x", "y", args[0], args[1]);
    let order = match args.get(2) {
        Some(t) => light_order(p, line, t).map(|o| (o, true)),
        None => Some((d.lights.len() as u32 + 1, false)),
    };
    if let (Some(pos), Some((order, explicit))) = (pos, order) {
        d.lights.push((Light { pos, order, line }, explicit));
    }
}

/// An explicit light ORDER: 1 to [`MAX_LIGHTS`].
fn light_order(p: &mut Parser, line: usize, tok: &str) -> Option<u32> {
    match p.uint(line, "order", tok) {
        Some(0) => {
            p.err(line, "order", "orders start at 1");
            None
        }
        Some(o) if o > MAX_LIGHTS as u64 => {
            p.err(line, "order", format!("at most {MAX_LIGHTS}"));
            None
        }
        o => o.map(|o| o as u32),
    }
}

fn robot(p: &mut Parser, d: &mut Draft, st: &Statement<'_>) {
    if !p.single_arg(st, "robot track|absolute|relative") {
        return;
    }
    match RobotKind::from_keyword(st.args[0]) {
        Some(k) => d.kind = Some(k),
        None => p.err(
            st.line,
            "kind",
            format!(
                "unknown robot kind `{}` (track, absolute or relative)",
                st.args[0]
            ),
        ),
    }
}

fn radius(p: &mut Parser, d: &mut Draft, st: &Statement<'_>) {
    if p.single_arg(st, "radius R") {
        d.radius = p.positive(st.line, "radius", st.args[0]);
    }
}

fn start(p: &mut Parser, d: &mut Draft, st: &Statement<'_>) {
    let (line, args) = (st.line, st.args);
    if !(p.once(line, "start") && p.arity(line, st.kw, args, 2, 3, "start X Y [HEADING_DEG]")) {
        return;
    }
    let pos = p.point(line, "x", "y", args[0], args[1]);
    let heading = match args.get(2) {
        Some(t) => p.num(line, "heading", t).map(Some),
        None => Some(None),
    };
    if let (Some(pos), Some(h)) = (pos, heading) {
        let pose = Pose {
            x: pos.x,
            y: pos.y,
            heading_deg: h.unwrap_or(0.0),
        };
        d.start = Some((pose, h.is_some()));
        if h.is_some() {
            p.seen.insert("start-heading", line);
        }
    }
}

fn sensor(p: &mut Parser, d: &mut Draft, st: &Statement<'_>) {
    let (line, args) = (st.line, st.args);
    let usage = "sensor bump|range|light ANGLE_DEG [HALF_WIDTH_DEG] [off]";
    if !p.arity(line, st.kw, args, 2, 4, usage) {
        return;
    }
    let sk = SensorKind::from_keyword(args[0]);
    if sk.is_none() {
        p.err(
            line,
            "kind",
            format!("unknown sensor kind `{}` (bump, range or light)", args[0]),
        );
    }
    let angle = p.num(line, "angle", args[1]);
    let (rest, enabled) = strip_on_off(&args[2..]);
    let width = sensor_width(p, line, sk, rest);
    if let (Some(kind), Some(angle), Some(width)) = (sk, angle, width) {
        let spec = SensorSpec {
            kind,
            angle_deg: angle,
            half_width_deg: width.unwrap_or(0.0),
            enabled,
            line,
        };
        d.sensors.push((spec, width.is_some()));
    }
}

/// A trailing `on`/`off` word: the arguments before it and whether the sensor is on.
fn strip_on_off<'a>(rest: &'a [&'a str]) -> (&'a [&'a str], bool) {
    match rest.split_last() {
        Some((&"off", before)) => (before, false),
        Some((&"on", before)) => (before, true),
        _ => (rest, true),
    }
}

/// The optional HALF_WIDTH_DEG (bump sensors only): `Some(None)` when absent, `None`
/// when wrong (reported).
fn sensor_width(
    p: &mut Parser,
    line: usize,
    sk: Option<SensorKind>,
    rest: &[&str],
) -> Option<Option<f64>> {
    match rest {
        [] => Some(None),
        [w] if sk == Some(SensorKind::Bump) => match p.num(line, "half_width", w) {
            Some(v) if v > 0.0 && v <= 180.0 => Some(Some(v)),
            Some(v) => {
                p.err(line, "half_width", format!("must be in (0, 180], got {v}"));
                None
            }
            None => None,
        },
        [w] => {
            p.err(
                line,
                "half_width",
                format!("`{w}`: only bump sensors take a width (or the last word may be on/off)"),
            );
            None
        }
        _ => {
            p.err(line, "sensor", "too many arguments");
            None
        }
    }
}

fn range_max(p: &mut Parser, d: &mut Draft, st: &Statement<'_>) {
    if let Some(v) = p.constant(st, "range_max M", Parser::positive) {
        d.constants.range_max = v;
    }
}

fn light_k(p: &mut Parser, d: &mut Draft, st: &Statement<'_>) {
    if let Some(v) = p.constant(st, "light_k K", Parser::positive) {
        d.constants.light_k = v;
    }
}

fn light_clamp(p: &mut Parser, d: &mut Draft, st: &Statement<'_>) {
    if let Some(v) = p.constant(st, "light_clamp C", Parser::positive) {
        d.constants.light_clamp = v;
    }
}

fn light_radius(p: &mut Parser, d: &mut Draft, st: &Statement<'_>) {
    if let Some(v) = p.constant(st, "light_radius R", Parser::non_negative) {
        d.constants.light_radius = v;
    }
}

fn contact(p: &mut Parser, d: &mut Draft, st: &Statement<'_>) {
    if let Some(v) = p.constant(st, "contact D", Parser::non_negative) {
        d.constants.contact = v;
    }
}

/// The single-use key of a per-bank model line (`noise light`, `adc range`, …).
fn bank_key(kw: &str, kind: SensorKind) -> &'static str {
    let light = kind == SensorKind::Light;
    match kw {
        "noise" if light => "noise light",
        "noise" => "noise range",
        "adc" if light => "adc light",
        "adc" => "adc range",
        "gain" if light => "gain light",
        "gain" => "gain range",
        "offset" if light => "offset light",
        "offset" => "offset range",
        "drift" if light => "drift light",
        _ => "drift range",
    }
}

/// `KW range|light ARGS…` (a per-bank model, once per bank): the bank and its
/// numeric arguments (each checked by [`model_problem`] under its field name).
fn bank_line(
    p: &mut Parser,
    st: &Statement<'_>,
    usage: &str,
    fields: &[&str],
) -> Option<(SensorKind, Vec<f64>)> {
    let (line, args) = (st.line, st.args);
    let n = fields.len() + 1;
    if !p.arity(line, st.kw, args, n, n, usage) {
        return None;
    }
    let kind = match SensorKind::from_keyword(args[0]) {
        Some(k @ (SensorKind::Range | SensorKind::Light)) => k,
        _ => {
            let msg = format!("{} applies to `range` or `light`, not `{}`", st.kw, args[0]);
            p.err(line, "kind", msg);
            return None;
        }
    };
    if !p.once(line, bank_key(st.kw, kind)) {
        return None;
    }
    let mut vals = Vec::new();
    for (field, tok) in fields.iter().zip(&args[1..]) {
        let v = p.num(line, field, tok)?;
        if let Some(msg) = model_problem(field, v) {
            p.err(line, *field, msg);
            return None;
        }
        vals.push(v);
    }
    Some((kind, vals))
}

/// What is wrong with a sensor-model value (`None`: it is in range). One table for the
/// parser and for [`validate`] (models built in code).
pub fn model_problem(field: &str, v: f64) -> Option<String> {
    let (ok, range) = match field {
        "sigma" => (v >= 0.0, "≥ 0"),
        "bits" => (
            (1.0..=16.0).contains(&v) && v.fract() == 0.0,
            "a whole number in 1..=16",
        ),
        "gain" => ((0.0..1.0).contains(&v), "in [0, 1)"),
        "period" => (v >= 1.0, "≥ 1 tick"),
        // offset, amplitude, ambient, value, probability
        _ => ((0.0..=1.0).contains(&v), "in [0, 1]"),
    };
    (!(v.is_finite() && ok)).then(|| format!("must be {range}, got {v}"))
}

fn noise(p: &mut Parser, d: &mut Draft, st: &Statement<'_>) {
    if let Some((kind, v)) = bank_line(p, st, "noise range|light SIGMA", &["sigma"])
        && let Some(m) = d.models.bank_mut(kind)
    {
        m.sigma = v[0];
    }
}

fn adc(p: &mut Parser, d: &mut Draft, st: &Statement<'_>) {
    if let Some((kind, v)) = bank_line(p, st, "adc range|light BITS", &["bits"])
        && let Some(m) = d.models.bank_mut(kind)
    {
        m.bits = Some(v[0] as u8);
    }
}

fn gain(p: &mut Parser, d: &mut Draft, st: &Statement<'_>) {
    if let Some((kind, v)) = bank_line(p, st, "gain range|light FRACTION", &["gain"])
        && let Some(m) = d.models.bank_mut(kind)
    {
        m.gain = v[0];
    }
}

fn offset(p: &mut Parser, d: &mut Draft, st: &Statement<'_>) {
    if let Some((kind, v)) = bank_line(p, st, "offset range|light MAX", &["offset"])
        && let Some(m) = d.models.bank_mut(kind)
    {
        m.offset = v[0];
    }
}

fn drift(p: &mut Parser, d: &mut Draft, st: &Statement<'_>) {
    let usage = "drift range|light AMPLITUDE PERIOD_TICKS";
    if let Some((kind, v)) = bank_line(p, st, usage, &["amplitude", "period"])
        && let Some(m) = d.models.bank_mut(kind)
    {
        m.drift = v[0];
        m.drift_period = v[1];
    }
}

/// A singleton `KW VALUE` model line with its value in `[0, 1]`.
fn unit_constant(p: &mut Parser, st: &Statement<'_>, usage: &str, field: &str) -> Option<f64> {
    if !p.single_arg(st, usage) {
        return None;
    }
    let v = p.num(st.line, field, st.args[0])?;
    match model_problem(field, v) {
        Some(msg) => {
            p.err(st.line, field, msg);
            None
        }
        None => Some(v),
    }
}

fn ambient(p: &mut Parser, d: &mut Draft, st: &Statement<'_>) {
    if let Some(v) = unit_constant(p, st, "ambient LEVEL", "ambient") {
        d.models.ambient = v;
    }
}

fn bump_false(p: &mut Parser, d: &mut Draft, st: &Statement<'_>) {
    if let Some(v) = unit_constant(p, st, "bump_false PROBABILITY", "probability") {
        d.models.bump.false_positive = v;
    }
}

fn bump_miss(p: &mut Parser, d: &mut Draft, st: &Statement<'_>) {
    if let Some(v) = unit_constant(p, st, "bump_miss PROBABILITY", "probability") {
        d.models.bump.miss = v;
    }
}

fn stuck(p: &mut Parser, d: &mut Draft, st: &Statement<'_>) {
    let usage = "stuck bump|range|light INDEX VALUE [from TICK]";
    if !p.arity(st.line, st.kw, st.args, 3, 5, usage) {
        return;
    }
    let value = p.num(st.line, "value", st.args[2]);
    let value = value.filter(|&v| match model_problem("value", v) {
        Some(msg) => {
            p.err(st.line, "value", msg);
            false
        }
        None => true,
    });
    let from = fault_from(p, st.line, &st.args[3..]);
    if let (Some(v), Some(from)) = (value, from) {
        fault(p, d, st, FaultMode::Stuck(v), from);
    }
}

fn dead(p: &mut Parser, d: &mut Draft, st: &Statement<'_>) {
    let usage = "dead bump|range|light INDEX [from TICK]";
    if !p.arity(st.line, st.kw, st.args, 2, 4, usage) {
        return;
    }
    if let Some(from) = fault_from(p, st.line, &st.args[2..]) {
        fault(p, d, st, FaultMode::Dead, from);
    }
}

/// The optional `from TICK` of a fault (`Some(0)` when absent).
fn fault_from(p: &mut Parser, line: usize, rest: &[&str]) -> Option<u64> {
    match rest {
        [] => Some(0),
        ["from", t] => p.uint(line, "from", t),
        _ => {
            let msg = format!("`{}`: expected `from TICK`", rest.join(" "));
            p.err(line, "from", msg);
            None
        }
    }
}

/// The bank and index of a `stuck` / `dead` line (the index's range is checked by
/// [`validate`], which knows the robot).
fn fault(p: &mut Parser, d: &mut Draft, st: &Statement<'_>, mode: FaultMode, from: u64) {
    let line = st.line;
    let kind = SensorKind::from_keyword(st.args[0]);
    if kind.is_none() {
        let msg = format!(
            "unknown sensor kind `{}` (bump, range or light)",
            st.args[0]
        );
        p.err(line, "kind", msg);
    }
    let index = p.uint(line, "index", st.args[1]);
    if let (Some(kind), Some(index)) = (kind, index) {
        d.models.faults.push(Fault {
            kind,
            index: usize::try_from(index).unwrap_or(usize::MAX),
            mode,
            from_tick: from,
            line,
        });
    }
}

fn diagonal(p: &mut Parser, d: &mut Draft, st: &Statement<'_>) {
    if !p.single_arg(st, "diagonal unit|pixel") {
        return;
    }
    match st.args[0] {
        "unit" => d.constants.diagonal = Diagonal::Unit,
        "pixel" => d.constants.diagonal = Diagonal::Pixel,
        o => p.err(
            st.line,
            "diagonal",
            format!("`{o}`: expected `unit` or `pixel`"),
        ),
    }
}

fn task(p: &mut Parser, d: &mut Draft, st: &Statement<'_>) {
    if !p.single_arg(st, "task sequence|open") {
        return;
    }
    match st.args[0] {
        "sequence" => d.task = Some((Task::Sequence, st.line)),
        "open" => d.task = Some((Task::Open, st.line)),
        o => p.err(
            st.line,
            "task",
            format!("`{o}`: expected `sequence` or `open`"),
        ),
    }
}

fn go_signal(p: &mut Parser, d: &mut Draft, st: &Statement<'_>) {
    let (line, args) = (st.line, st.args);
    let usage = "go_signal [TICK] [photo|nophoto]";
    if !(p.once(line, "go_signal") && p.arity(line, st.kw, args, 0, 2, usage)) {
        return;
    }
    let mut tick = None;
    let mut photo = true;
    let mut ok = true;
    for (k, a) in args.iter().enumerate() {
        match *a {
            "photo" => photo = true,
            "nophoto" => photo = false,
            t if k == 0 => match p.uint(line, "tick", t) {
                Some(v) => tick = Some(v),
                None => ok = false,
            },
            t => {
                let msg = format!("`{t}`: expected `photo` or `nophoto`");
                p.err(line, "go_signal", msg);
                ok = false;
            }
        }
    }
    if ok {
        d.go_signal = Some(GoSignal { tick, photo, line });
    }
}

fn max_ticks(p: &mut Parser, d: &mut Draft, st: &Statement<'_>) {
    if !p.single_arg(st, "max_ticks N") {
        return;
    }
    match p.uint(st.line, "max_ticks", st.args[0]) {
        Some(0) => p.err(st.line, "max_ticks", "must be > 0"),
        Some(v) => d.max_ticks = Some(v),
        None => {}
    }
}

/// The checks that need the whole file: the required keywords, light orders given by
/// all or none, no heading for the absolute robot.
fn require_whole_file(p: &mut Parser, d: &Draft) {
    if d.size.is_none() && !p.seen.contains_key("size") {
        p.err(0, "size", "missing: every world needs `size W H`");
    }
    if d.kind.is_none() && !p.seen.contains_key("robot") {
        p.err(
            0,
            "robot",
            "missing: every world needs `robot track|absolute|relative`",
        );
    }
    if d.start.is_none() && !p.seen.contains_key("start") {
        p.err(
            0,
            "start",
            "missing: every world needs `start X Y [HEADING_DEG]`",
        );
    }
    let explicit = d.lights.iter().filter(|(_, e)| *e).count();
    if explicit != 0 && explicit != d.lights.len() {
        let l = d
            .lights
            .iter()
            .find(|(_, e)| !*e)
            .map(|(l, _)| l.line)
            .unwrap_or(0);
        p.err(
            l,
            "order",
            "either every light gives its ORDER or none does (then file order is used)",
        );
    }
    if let (Some(RobotKind::Absolute), Some(&l)) = (d.kind, p.seen.get("start-heading")) {
        p.err(
            l,
            "heading",
            "the absolute robot has no heading (its sensor angles are relative to north); remove it",
        );
    }
}

/// The description, when size, robot and start parsed (and `radius`, if given).
fn finish(p: &Parser, d: Draft, origin: &str) -> Option<WorldDesc> {
    let (Some(size), Some(kind), Some((start, _))) = (d.size, d.kind, d.start) else {
        // missing or broken pieces were reported
        return None;
    };
    // a broken `radius` line falls back to the default for the consistency checks
    if d.radius.is_none() && p.seen.contains_key("radius") {
        return None;
    }
    let keyword_lines = p
        .seen
        .iter()
        .filter(|(k, _)| **k != "start-heading")
        .map(|(k, v)| (k.to_string(), *v))
        .collect();
    let mut lights: Vec<Light> = d.lights.into_iter().map(|(l, _)| l).collect();
    lights.sort_by_key(|l| (l.order, l.line));
    Some(WorldDesc {
        name: d.name.unwrap_or_else(|| default_name(origin)),
        description: d.description,
        origin: origin.to_string(),
        size,
        objects: d.objects,
        lights,
        robot: RobotSpec {
            kind,
            radius: d.radius.unwrap_or(5.0),
            start,
            sensors: with_bump_widths(d.sensors),
        },
        constants: d.constants,
        task: d.task.map(|(t, _)| t).unwrap_or(Task::Sequence),
        go_signal: d.go_signal,
        max_ticks: d.max_ticks,
        sensor_models: d.models,
        keyword_lines,
    })
}

/// The name a world without `name` gets: its file stem.
fn default_name(origin: &str) -> String {
    std::path::Path::new(origin.trim_start_matches("builtin:"))
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| origin.to_string())
}

/// Default bump strip width where none was given: the strips tile the periphery.
fn with_bump_widths(sensors: Vec<(SensorSpec, bool)>) -> Vec<SensorSpec> {
    let nb = sensors
        .iter()
        .filter(|(s, _)| s.kind == SensorKind::Bump)
        .count()
        .max(1);
    sensors
        .into_iter()
        .map(|(mut s, given)| {
            if s.kind == SensorKind::Bump && !given {
                s.half_width_deg = 180.0 / nb as f64;
            }
            s
        })
        .collect()
}

/// Canonicalise a description: the absolute robot's frame is north (heading 90°),
/// lights are sorted by order.
pub fn normalise(d: &mut WorldDesc) {
    if d.robot.kind == RobotKind::Absolute {
        d.robot.start.heading_deg = 90.0;
    }
    d.lights.sort_by_key(|l| (l.order, l.line));
}

/// Whole-world consistency checks (every problem reported).
pub fn validate(d: &WorldDesc) -> Vec<WorldError> {
    let mut e = Problems::default();
    if !check_size(&mut e, d) {
        return e.0;
    }
    check_constants(&mut e, d);
    if !check_radius(&mut e, d) || !check_counts(&mut e, d) {
        return e.0;
    }
    for o in &d.objects {
        check_object(&mut e, d, o);
    }
    check_lights(&mut e, d);
    check_sensors(&mut e, d);
    check_models(&mut e, d);
    check_start(&mut e, d);
    e.0
}

/// The problems [`validate`] found, in the order found.
#[derive(Default)]
struct Problems(Vec<WorldError>);

impl Problems {
    fn err(&mut self, line: usize, field: &str, msg: String) {
        self.0.push(WorldError {
            line,
            field: field.to_string(),
            message: msg,
        })
    }
}

/// The line of a single-use keyword (0 if not from a file).
fn line_of(d: &WorldDesc, k: &str) -> usize {
    d.keyword_lines.get(k).copied().unwrap_or(0)
}

/// Whether `p` lies in the (closed) arena.
fn inside(d: &WorldDesc, p: V2) -> bool {
    p.x >= 0.0 && p.y >= 0.0 && p.x <= d.size.x && p.y <= d.size.y
}

/// The keyword an object is written with.
fn keyword(o: &Object) -> &'static str {
    match o.shape {
        Shape::Wall { .. } => "wall",
        Shape::Polygon(_) => "polygon",
        Shape::Rect { .. } => "box",
    }
}

/// A positive, finite arena (false: nothing else can be checked).
fn check_size(e: &mut Problems, d: &WorldDesc) -> bool {
    let (w, h) = (d.size.x, d.size.y);
    let ok = w.is_finite() && h.is_finite() && w > 0.0 && h > 0.0;
    if !ok {
        e.err(
            line_of(d, "size"),
            "size",
            format!("must be positive, got {w} × {h}"),
        );
    }
    ok
}

/// Objects and vertices within their bounds ([`crate::limits`]; false: the objects
/// are not checked further, so a huge world is refused at once).
fn check_counts(e: &mut Problems, d: &WorldDesc) -> bool {
    use crate::limits::{MAX_OBJECTS, MAX_POLYGON_VERTICES, MAX_WORLD_VERTICES};
    let before = e.0.len();
    if let Some(o) = d.objects.get(MAX_OBJECTS) {
        e.err(
            o.line,
            keyword(o),
            format!(
                "too many objects: {} (at most {MAX_OBJECTS} per world)",
                d.objects.len()
            ),
        );
    }
    let mut total = 0usize;
    for o in &d.objects {
        let n = match &o.shape {
            Shape::Wall { .. } => 2,
            Shape::Polygon(p) => p.len(),
            Shape::Rect { .. } => 4,
        };
        if n > MAX_POLYGON_VERTICES {
            e.err(
                o.line,
                "vertices",
                format!("a polygon of {n} vertices (at most {MAX_POLYGON_VERTICES})"),
            );
        }
        total = total.saturating_add(n);
        if total > MAX_WORLD_VERTICES {
            e.err(
                o.line,
                "vertices",
                format!(
                    "the objects up to this one have {total} vertices (at most \
                     {MAX_WORLD_VERTICES} per world)"
                ),
            );
            break;
        }
    }
    e.0.len() == before
}

/// Every constant finite and in its range.
fn check_constants(e: &mut Problems, d: &WorldDesc) {
    let c = &d.constants;
    for (field, v, min_ok) in [
        ("range_max", c.range_max, c.range_max > 0.0),
        ("light_k", c.light_k, c.light_k > 0.0),
        ("light_clamp", c.light_clamp, c.light_clamp > 0.0),
        ("light_radius", c.light_radius, c.light_radius >= 0.0),
        ("contact", c.contact, c.contact >= 0.0),
    ] {
        if !(v.is_finite() && min_ok) {
            e.err(line_of(d, field), field, format!("invalid value {v}"));
        }
    }
}

/// A positive robot radius (false: nothing else can be checked), larger than the
/// contact distance, that fits in the arena.
fn check_radius(e: &mut Problems, d: &WorldDesc) -> bool {
    let (w, h) = (d.size.x, d.size.y);
    let r = d.robot.radius;
    if !(r.is_finite() && r > 0.0) {
        e.err(
            line_of(d, "radius"),
            "radius",
            format!("must be > 0, got {r}"),
        );
        return false;
    }
    let contact = d.constants.contact;
    if contact >= r {
        e.err(
            line_of(d, "contact"),
            "contact",
            format!("must be smaller than the robot radius {r}, got {contact}"),
        );
    }
    if 2.0 * r >= w.min(h) {
        e.err(
            line_of(d, "radius"),
            "radius",
            format!("robot (radius {r}) does not fit in a {w} × {h} arena"),
        );
    }
    true
}

/// An object has flags, a proper shape, and lies in the arena.
fn check_object(e: &mut Problems, d: &WorldDesc, o: &Object) {
    let k = keyword(o);
    if !(o.flags.bump || o.flags.range || o.flags.light) {
        e.err(
            o.line,
            "flags",
            format!("{k} has no flags: it would affect nothing"),
        );
    }
    let pts: Vec<V2> = match &o.shape {
        Shape::Wall { a, b } => {
            if (*b - *a).len2() == 0.0 {
                e.err(o.line, "wall", "zero length".into());
            }
            vec![*a, *b]
        }
        Shape::Polygon(pts) => {
            check_polygon(e, o.line, pts);
            pts.clone()
        }
        Shape::Rect { min, max } => {
            if !(max.x > min.x && max.y > min.y) {
                e.err(o.line, "box", "width and height must be > 0".into());
            }
            vec![*min, *max]
        }
    };
    if let Some(p) = pts.iter().find(|p| !p.is_finite() || !inside(d, **p)) {
        let (w, h) = (d.size.x, d.size.y);
        e.err(
            o.line,
            k,
            format!(
                "point ({}, {}) lies outside the arena [0, {w}] × [0, {h}]",
                p.x, p.y
            ),
        );
    }
}

/// A polygon is simple, with at least 3 vertices and an area.
fn check_polygon(e: &mut Problems, line: usize, pts: &[V2]) {
    if pts.len() < 3 {
        e.err(
            line,
            "vertices",
            format!("a polygon needs at least 3 vertices, got {}", pts.len()),
        );
    } else if let Some((i, j)) = polygon_self_intersection(pts) {
        e.err(
            line,
            "vertices",
            format!(
                "edges {} and {} cross: the polygon must be simple",
                i + 1,
                j + 1
            ),
        );
    } else if polygon_area(pts).abs() < 1e-9 {
        e.err(line, "vertices", "the polygon has zero area".into());
    }
}

/// The lights: not too many, one at least for a sequence, distinct orders, in the
/// open, and (for a sequence) orders without gaps.
fn check_lights(e: &mut Problems, d: &WorldDesc) {
    if d.lights.len() > MAX_LIGHTS {
        e.err(
            d.lights.get(MAX_LIGHTS).map(|l| l.line).unwrap_or(0),
            "light",
            format!("at most {MAX_LIGHTS} lights"),
        );
    }
    if d.task == Task::Sequence && d.lights.is_empty() {
        e.err(
            line_of(d, "task"),
            "light",
            "a light-sequence world (`task sequence`, the default) needs at least one light; use `task open` for a world without a sequence".into(),
        );
    }
    let mut by_order: HashMap<u32, usize> = HashMap::new();
    for l in &d.lights {
        if let Some(&first) = by_order.get(&l.order) {
            e.err(
                l.line,
                "order",
                format!("duplicate light order {} (also on line {first})", l.order),
            );
        } else {
            by_order.insert(l.order, l.line);
        }
        check_light_place(e, d, l);
    }
    if d.task == Task::Sequence {
        check_light_sequence(e, d, &by_order);
    }
}

/// A light lies in the arena, not inside a solid object.
fn check_light_place(e: &mut Problems, d: &WorldDesc, l: &Light) {
    if !l.pos.is_finite() || !inside(d, l.pos) {
        e.err(
            l.line,
            "light",
            format!("({}, {}) lies outside the arena", l.pos.x, l.pos.y),
        );
    }
    if let Some(o) = d.inside_solid(l.pos) {
        e.err(
            l.line,
            "light",
            format!(
                "light {} lies inside the solid {} on line {}",
                l.order,
                keyword(o),
                o.line
            ),
        );
    }
}

/// The sequence's orders run 1, 2, … without gaps (the first gap reported).
fn check_light_sequence(e: &mut Problems, d: &WorldDesc, by_order: &HashMap<u32, usize>) {
    for (i, l) in d.lights.iter().enumerate() {
        let want = i as u32 + 1;
        if l.order != want && !by_order.contains_key(&want) {
            e.err(
                l.line,
                "order",
                format!(
                    "light orders must run 1, 2, …, {} without gaps: {want} is missing",
                    d.lights.len()
                ),
            );
            break;
        }
    }
}

/// The sensors: within the protocol's capacity per kind, finite angles, bump widths
/// in (0, 180].
fn check_sensors(e: &mut Problems, d: &WorldDesc) {
    for kind in [SensorKind::Bump, SensorKind::Range, SensorKind::Light] {
        let cap = kind.capacity();
        if let Some(s) = d.robot.sensors_of(kind).nth(cap) {
            e.err(
                s.line,
                "sensor",
                format!(
                    "too many {} sensors: at most {cap} (protocol capacity), this is number {}",
                    kind.keyword(),
                    d.robot.count(kind)
                ),
            );
        }
    }
    for s in &d.robot.sensors {
        if !s.angle_deg.is_finite() {
            e.err(s.line, "angle", "not finite".into());
        }
        if s.kind == SensorKind::Bump && !(s.half_width_deg > 0.0 && s.half_width_deg <= 180.0) {
            e.err(
                s.line,
                "half_width",
                format!("must be in (0, 180], got {}", s.half_width_deg),
            );
        }
    }
}

/// The sensor models: every value in its range (for models built in code; a file's
/// lines are checked as they are parsed), every fault on a sensor the robot has, at
/// most one fault per sensor, a stuck bump at 0 or 1.
fn check_models(e: &mut Problems, d: &WorldDesc) {
    let m = &d.sensor_models;
    for kind in [SensorKind::Range, SensorKind::Light] {
        let Some(b) = m.bank(kind) else { continue };
        let bits = b.bits.map_or(1.0, f64::from);
        let period = if b.drift > 0.0 { b.drift_period } else { 1.0 };
        for (kw, field, v) in [
            ("noise", "sigma", b.sigma),
            ("adc", "bits", bits),
            ("gain", "gain", b.gain),
            ("offset", "offset", b.offset),
            ("drift", "amplitude", b.drift),
            ("drift", "period", period),
        ] {
            if let Some(msg) = model_problem(field, v) {
                let key = bank_key(kw, kind);
                e.err(line_of(d, key), key, format!("{field} {msg}"));
            }
        }
    }
    for (kw, field, v) in [
        ("ambient", "ambient", m.ambient),
        ("bump_false", "probability", m.bump.false_positive),
        ("bump_miss", "probability", m.bump.miss),
    ] {
        if let Some(msg) = model_problem(field, v) {
            e.err(line_of(d, kw), kw, format!("{field} {msg}"));
        }
    }
    for (i, f) in m.faults.iter().enumerate() {
        check_fault(e, d, f, &m.faults[..i]);
    }
}

/// One `stuck` / `dead` fault against the robot and the faults before it.
fn check_fault(e: &mut Problems, d: &WorldDesc, f: &Fault, before: &[Fault]) {
    let kw = match f.mode {
        FaultMode::Stuck(_) => "stuck",
        FaultMode::Dead => "dead",
    };
    let n = d.robot.count(f.kind);
    if f.index >= n {
        let k = f.kind.keyword();
        let msg = if n == 0 {
            format!("the robot has no {k} sensors")
        } else {
            format!(
                "the robot has {n} {k} sensors (indices 0 to {}), not index {}",
                n - 1,
                f.index
            )
        };
        e.err(f.line, "index", msg);
    }
    if let FaultMode::Stuck(v) = f.mode {
        if let Some(msg) = model_problem("value", v) {
            e.err(f.line, "value", msg);
        } else if f.kind == SensorKind::Bump && v != 0.0 && v != 1.0 {
            e.err(
                f.line,
                "value",
                format!("a stuck bump sensor reads 0 (not pressed) or 1 (pressed), got {v}"),
            );
        }
    }
    if let Some(g) = before
        .iter()
        .find(|g| g.kind == f.kind && g.index == f.index)
    {
        e.err(
            f.line,
            kw,
            format!(
                "{} sensor {} already has a fault (line {})",
                f.kind.keyword(),
                f.index,
                g.line
            ),
        );
    }
}

/// The start pose: finite, clear of the enclosure and of every bump object, not
/// already touching the first light of a sequence.
fn check_start(e: &mut Problems, d: &WorldDesc) {
    let st = d.robot.start;
    let sp = st.pos();
    let start_line = line_of(d, "start");
    if !sp.is_finite() || !st.heading_deg.is_finite() {
        e.err(start_line, "start", "not finite".into());
        return;
    }
    let (w, h) = (d.size.x, d.size.y);
    let r = d.robot.radius;
    if sp.x < r || sp.y < r || sp.x > w - r || sp.y > h - r {
        e.err(
            start_line,
            "start",
            format!(
                "the robot (radius {r}) at ({}, {}) overlaps the arena's enclosure",
                sp.x, sp.y
            ),
        );
    }
    for o in d.objects.iter().filter(|o| o.flags.bump) {
        let near = o.edges().iter().any(|s: &Seg| s.dist2(sp) < r * r);
        if near || o.contains(sp) {
            e.err(
                start_line,
                "start",
                format!(
                    "the robot (radius {r}) at ({}, {}) overlaps the {} on line {}",
                    sp.x,
                    sp.y,
                    keyword(o),
                    o.line
                ),
            );
        }
    }
    if d.task == Task::Sequence
        && let Some(l) = d.lights.first()
        && touches(sp, l.pos, d.touch_distance())
    {
        e.err(
            start_line,
            "start",
            format!(
                "the robot already touches light {} (line {}) at the start",
                l.order, l.line
            ),
        );
    }
}
