//! The figures the documents quote, checked against what the code computes: world optima,
//! sizes and the blind alley's width (docs/WORLD-FORMAT.md, README.md), controller and net
//! state sizes (docs/CONTROLLERS.md, firmware/README.md), message sizes and the golden
//! `Hello` (docs/PROTOCOL.md), and the module map of docs/ARCHITECTURE.md against the
//! source files.
//!
//! Each figure is found by a marker: the text just before it on its line (or the first
//! cell of its table row). A test fails when a doc and the code disagree, naming the doc,
//! the line and both figures; and when a marker is gone (reword the doc, then the marker
//! here).

use std::path::{Path, PathBuf};

use firmware::control_loop::ControlLoop;
use firmware::controllers::{AnyController, BUDGET_BYTES};
use firmware::learning::{Crbp, Momentum};
use firmware::nets::{
    Esrn, GateMlp, GateSrn, Hybrid, Jordan, Mlp, MlpParams, Narx, Net, Params, Sdm, Slp,
    SlpFeedback, Srn,
};
use firmware::rng::Rng;
use host_sim::world::World;
use protocol::{
    ControllerConfig, ControllerKind, CriticConfig, Hello, MAX_COBS_FRAME, MAX_FRAME, Message,
    SignalMerge,
};

/// The workspace root.
fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("tests/ has a parent")
        .to_path_buf()
}

/// A document's lines, for finding figures by marker.
struct Doc {
    name: &'static str,
    lines: Vec<String>,
}

impl Doc {
    fn load(name: &'static str) -> Doc {
        let path = root().join(name);
        let text = std::fs::read_to_string(&path)
            .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
        Doc {
            name,
            lines: text.lines().map(str::to_string).collect(),
        }
    }

    /// The first line (1-based number, text) holding `marker` and `also`.
    fn line(&self, marker: &str, also: &str) -> (usize, &str) {
        self.lines
            .iter()
            .enumerate()
            .find(|(_, l)| l.contains(marker) && l.contains(also))
            .map(|(i, l)| (i + 1, l.as_str()))
            .unwrap_or_else(|| {
                panic!(
                    "{}: no line holds `{marker}`{}: the sentence this test checks is gone",
                    self.name,
                    if also.is_empty() {
                        String::new()
                    } else {
                        format!(" with `{also}`")
                    }
                )
            })
    }

    /// The number right after `marker` on the first line holding `marker` and `also`
    /// (digits, `,` as a thousands separator allowed).
    fn number_after(&self, marker: &str, also: &str) -> (usize, u64) {
        let (n, l) = self.line(marker, also);
        let rest = &l[l.find(marker).expect("marker on its line") + marker.len()..];
        let digits: String = rest
            .chars()
            .take_while(|c| c.is_ascii_digit() || *c == ',')
            .filter(char::is_ascii_digit)
            .collect();
        let v = digits
            .parse()
            .unwrap_or_else(|_| panic!("{}:{n}: no number after `{marker}` in `{l}`", self.name));
        (n, v)
    }

    /// Checks the number after `marker` (on a line also holding `also`) against `value`.
    fn quotes(&self, marker: &str, also: &str, value: u64, what: &str) {
        let (n, quoted) = self.number_after(marker, also);
        assert_eq!(
            quoted, value,
            "{}:{n}: {what}: the doc says {quoted}, the code gives {value}",
            self.name
        );
    }

    /// Every table row (1-based line, trimmed cells) whose first cell satisfies `first`.
    fn rows(&self, first: impl Fn(&str) -> bool) -> Vec<(usize, Vec<String>)> {
        self.lines
            .iter()
            .enumerate()
            .filter(|(_, l)| l.starts_with('|'))
            .map(|(i, l)| {
                let cells: Vec<String> = l
                    .trim()
                    .trim_matches('|')
                    .split('|')
                    .map(|c| c.trim().to_string())
                    .collect();
                (i + 1, cells)
            })
            .filter(|(_, c)| c.first().is_some_and(|c| first(c)))
            .collect()
    }

    /// The table row whose first cell is exactly `first`.
    fn row(&self, first: &str) -> (usize, Vec<String>) {
        self.rows(|c| c == first)
            .into_iter()
            .next()
            .unwrap_or_else(|| panic!("{}: no table row `| {first} |`", self.name))
    }
}

/// The leading number of a table cell (`**178** = …` → 178), or `None` for `—`.
fn cell_number(doc: &Doc, line: usize, cell: &str) -> Option<u64> {
    let t = cell.trim_start_matches('*');
    if t.starts_with('—') {
        return None;
    }
    let digits: String = t
        .chars()
        .take_while(|c| c.is_ascii_digit() || *c == ',')
        .filter(char::is_ascii_digit)
        .collect();
    Some(
        digits
            .parse()
            .unwrap_or_else(|_| panic!("{}:{line}: `{cell}` is not a number", doc.name)),
    )
}

fn same(doc: &Doc, line: usize, what: &str, quoted: Option<u64>, code: Option<u64>) {
    assert_eq!(
        quoted, code,
        "{}:{line}: {what}: the doc says {quoted:?}, the code gives {code:?}",
        doc.name
    );
}

fn builtin(name: &str) -> World {
    World::builtin(name).unwrap_or_else(|| panic!("no built-in world {name}"))
}

/// Width of the corridor light `order` stands in: the gap between the nearest solid
/// edges straight above and below it (the blind alley runs east–west).
fn corridor_width_at_light(w: &World, order: u32) -> f64 {
    let light = w
        .lights
        .iter()
        .find(|l| l.order == order)
        .unwrap_or_else(|| panic!("{}: no light {order}", w.name));
    let (x, y) = (light.pos.x, light.pos.y);
    let (mut above, mut below) = (f64::INFINITY, f64::NEG_INFINITY);
    for o in w.objects.iter().filter(|o| o.flags.bump) {
        for s in o.edges() {
            let (lo, hi) = (s.a.x.min(s.b.x), s.a.x.max(s.b.x));
            if s.a.x == s.b.x || x < lo || x > hi {
                continue;
            }
            let at = s.a.y + (s.b.y - s.a.y) * (x - s.a.x) / (s.b.x - s.a.x);
            if at > y {
                above = above.min(at);
            } else {
                below = below.max(at);
            }
        }
    }
    assert!(
        above.is_finite() && below.is_finite(),
        "{}: light {order} is not between two solid edges",
        w.name
    );
    above - below
}

#[test]
fn world_format_quotes_the_builtin_worlds_as_they_are() {
    let doc = Doc::load("docs/WORLD-FORMAT.md");
    for name in [
        "crill-lights",
        "crill-lights-trap",
        "meeden-track",
        "delayed-mirror-left",
        "delayed-shapes-a",
    ] {
        let w = builtin(name);
        let (n, cells) = doc
            .rows(|c| c.starts_with(&format!("`{name}`")))
            .into_iter()
            .next()
            .unwrap_or_else(|| panic!("{}: no table row for `{name}`", doc.name));
        // | name | W × H | robot kind, r R, … | N (task) | optimum |
        let (qw, qh) = cells[1]
            .split_once(" × ")
            .unwrap_or_else(|| panic!("{}:{n}: size `{}` is not W × H", doc.name, cells[1]));
        same(&doc, n, "width", qw.parse().ok(), Some(w.size.x as u64));
        same(&doc, n, "height", qh.parse().ok(), Some(w.size.y as u64));
        let radius = cells[2]
            .split(", ")
            .find_map(|c| c.strip_prefix("r "))
            .and_then(|r| r.parse::<f64>().ok());
        assert_eq!(
            radius,
            Some(w.robot.radius),
            "{}:{n}: robot radius",
            doc.name
        );
        let lights = cell_number(&doc, n, &cells[3]);
        same(&doc, n, "lights", lights, Some(w.lights.len() as u64));
        let optimum = cell_number(&doc, n, &cells[4]);
        same(
            &doc,
            n,
            &format!("optimum of {name}"),
            optimum,
            w.optimal_ticks().map(u64::from),
        );
    }
    let crill = builtin("crill-lights");
    let optimum = u64::from(crill.optimal_ticks().expect("crill-lights has an optimum"));
    doc.quotes(
        "// Some(",
        "for crill-lights",
        optimum,
        "crill-lights optimum",
    );
    doc.quotes("Its optimum, ", "", optimum, "crill-lights optimum");
    let trap = builtin("crill-lights-trap");
    doc.quotes(
        "Optimum ",
        "",
        u64::from(trap.optimal_ticks().expect("the trap has an optimum")),
        "crill-lights-trap optimum",
    );
    // The blind alley, where light 4 stands.
    doc.quotes(
        "**narrow blind alley** (",
        "",
        corridor_width_at_light(&crill, 4) as u64,
        "crill-lights alley width",
    );
    doc.quotes(
        "), a blind alley ",
        "",
        corridor_width_at_light(&trap, 4) as u64,
        "crill-lights-trap alley width",
    );
    doc.quotes(
        "for a ",
        "alley",
        (2.0 * crill.robot.radius) as u64,
        "robot width",
    );
}

#[test]
fn readme_status_figures_are_the_codes() {
    let doc = Doc::load("README.md");
    doc.quotes("`MAX_FRAME` = ", "", MAX_FRAME as u64, "MAX_FRAME");
    doc.quotes("at most ", "bytes", MAX_COBS_FRAME as u64, "MAX_COBS_FRAME");
    doc.quotes(
        "reference optimum ",
        "",
        u64::from(builtin("crill-lights").optimal_ticks().expect("optimum")),
        "crill-lights optimum",
    );
    doc.quotes("fits the ", "budget", BUDGET_BYTES as u64, "board budget");
    let bytes = |k| AnyController::footprint(k).expect("offered").state_bytes as u64;
    doc.quotes(
        "(crill-mlp ",
        "",
        bytes(ControllerKind::CrillMlp),
        "crill-mlp state",
    );
    doc.quotes(
        "merge-v1 ",
        "see `host-sim footprint`",
        bytes(ControllerKind::MergeV1),
        "merge-v1 state",
    );
}

#[test]
fn controllers_table_and_control_loop_size_are_the_footprint() {
    let doc = Doc::load("docs/CONTROLLERS.md");
    let rows = doc.rows(|c| {
        c.strip_prefix('`')
            .and_then(|c| c.strip_suffix('`'))
            .and_then(ControllerKind::from_name)
            .is_some()
    });
    let mut seen = Vec::new();
    for (n, cells) in rows {
        let kind = ControllerKind::from_name(cells[0].trim_matches('`')).expect("kind");
        let f = AnyController::footprint(kind)
            .unwrap_or_else(|| panic!("{}:{n}: {kind} is not offered", doc.name));
        // | kind | thesis | nets | state_bytes | state words | chunks | budget |
        let num = |i: usize| cell_number(&doc, n, &cells[i]);
        same(&doc, n, "state_bytes", num(3), Some(f.state_bytes as u64));
        same(
            &doc,
            n,
            "state words",
            num(4),
            Some(u64::from(f.state_words)),
        );
        same(
            &doc,
            n,
            "chunks",
            num(5),
            protocol::state_chunks(f.state_words).map(u64::from),
        );
        same(&doc, n, "budget", num(6), f.budget_bytes.map(|b| b as u64));
        seen.push(kind);
    }
    for kind in [
        ControllerKind::CrillMlp,
        ControllerKind::CrillSrn,
        ControllerKind::CrillSlpFb,
        ControllerKind::CrillSlp,
        ControllerKind::CrillModal,
        ControllerKind::Me,
        ControllerKind::MergeV1,
        ControllerKind::MergeV2,
        ControllerKind::Meeden,
    ] {
        assert!(seen.contains(&kind), "{}: no row for {kind}", doc.name);
    }
    doc.quotes(
        "`AnyController` (the enum the control loop holds) is ",
        "",
        AnyController::STATE_BYTES as u64,
        "size_of AnyController",
    );
    doc.quotes(
        "the whole `ControlLoop<AnyController>` ",
        "",
        size_of::<ControlLoop<AnyController>>() as u64,
        "size_of ControlLoop<AnyController>",
    );
    doc.quotes(
        "the largest is `delayed-hybrid`, ",
        "",
        AnyController::footprint(ControllerKind::DelayedHybrid)
            .expect("offered")
            .state_bytes as u64,
        "delayed-hybrid state",
    );
    doc.quotes("the RNG (", "", Rng::STATE_BYTES as u64, "RNG state");
    doc.quotes(
        "(it is not a ch. 6/7 controller), ",
        "",
        AnyController::footprint(ControllerKind::Meeden)
            .expect("offered")
            .state_bytes as u64,
        "meeden state",
    );
    doc.quotes("is `MAX_FRAME` = ", "", MAX_FRAME as u64, "MAX_FRAME");
    let image = Doc::load("firmware/image/README.md");
    image.quotes(
        "control loop (",
        "the controller included",
        size_of::<ControlLoop<AnyController>>() as u64,
        "size_of ControlLoop<AnyController>",
    );
}

/// Parameter count and state bytes of a net type.
fn net<const I: usize, const O: usize, N: Net<I, O>>() -> (u64, u64) {
    (<N::Params as Params>::LEN as u64, N::STATE_BYTES as u64)
}

#[test]
fn firmware_readme_memory_figures_are_the_nets() {
    let doc = Doc::load("firmware/README.md");
    let nets: [(&str, (u64, u64)); 13] = [
        ("`Slp<12, 3>`", net::<12, 3, Slp<12, 3>>()),
        ("`SlpFeedback<12, 3>`", net::<12, 3, SlpFeedback<12, 3>>()),
        ("`Mlp<12, 4, 3>`", net::<12, 3, Mlp<12, 4, 3>>()),
        ("`GateMlp<12, 4, 3>`", net::<12, 3, GateMlp<12, 4, 3>>()),
        ("`Mlp<4, 4, 3>`", net::<4, 3, Mlp<4, 4, 3>>()),
        ("`Srn<12, 4, 3>`", net::<12, 3, Srn<12, 4, 3>>()),
        ("`GateSrn<12, 4, 3>`", net::<12, 3, GateSrn<12, 4, 3>>()),
        ("`Esrn<8, 4, 2, 8>`", net::<8, 2, Esrn<8, 4, 2, 8>>()),
        ("`Esrn<12, 4, 2, 12>`", net::<12, 2, Esrn<12, 4, 2, 12>>()),
        ("`Narx<12, 3, 4, 2>`", net::<12, 2, Narx<12, 3, 4, 2>>()),
        ("`Sdm<12, 2>`", net::<12, 2, Sdm<12, 2>>()),
        ("`Hybrid<12, 4, 2>`", net::<12, 2, Hybrid<12, 4, 2>>()),
        ("`Jordan<12, 4, 2>`", net::<12, 2, Jordan<12, 4, 2>>()),
    ];
    for (name, (params, bytes)) in nets {
        // | net(s) | params | state bytes |; a row may name two nets ("A / B"), and a
        // net a note after its name ("(study 1)").
        let (n, cells) = doc
            .rows(|c| c.split(" / ").any(|part| part.starts_with(name)))
            .into_iter()
            .next()
            .unwrap_or_else(|| panic!("{}: no table row for {name}", doc.name));
        same(
            &doc,
            n,
            &format!("{name} params"),
            cell_number(&doc, n, &cells[1]),
            Some(params),
        );
        same(
            &doc,
            n,
            &format!("{name} state bytes"),
            cell_number(&doc, n, &cells[2]),
            Some(bytes),
        );
    }
    for (name, bytes) in [
        ("`Rng`", Rng::STATE_BYTES),
        ("`Crbp` (two rates)", Crbp::STATE_BYTES),
    ] {
        let (n, cells) = doc.row(name);
        same(
            &doc,
            n,
            name,
            cell_number(&doc, n, &cells[2]),
            Some(bytes as u64),
        );
    }
    let mlp = Mlp::<12, 4, 3>::STATE_BYTES as u64;
    let merge_v1 = 3 * mlp + GateSrn::<12, 4, 3>::STATE_BYTES as u64;
    doc.quotes("3 · 356 + 436 = **", "", merge_v1, "MERGe v1 nets");
    doc.quotes("of the board's ", "", BUDGET_BYTES as u64, "board budget");
    doc.quotes(
        "Crill v2 (3 × SRN) takes ",
        "",
        3 * Srn::<12, 4, 3>::STATE_BYTES as u64,
        "Crill v2 nets",
    );
    doc.quotes(
        "ME (4 × MLP 12-4-3) ",
        "",
        3 * mlp + GateMlp::<12, 4, 3>::STATE_BYTES as u64,
        "ME nets",
    );
    doc.quotes(
        "2 · 67 · 4 + 8 = ",
        "",
        size_of::<Momentum<MlpParams<12, 4, 3>>>() as u64,
        "Momentum<MlpParams<12,4,3>>",
    );
    let hybrid = Hybrid::<12, 4, 2>::STATE_BYTES as u64;
    doc.quotes("The hybrid is the largest (", "", hybrid, "Hybrid<12,4,2>");
    doc.quotes(
        "board with ",
        "bytes to spare",
        BUDGET_BYTES as u64 - hybrid,
        "bytes to spare beside the hybrid",
    );
}

#[test]
fn protocol_sizes_and_golden_hello_are_the_codes() {
    let doc = Doc::load("docs/PROTOCOL.md");
    // | variant | max bytes | variant | max bytes |, two variants a row.
    let mut seen = 0u32;
    for tag in 0..Message::VARIANT_COUNT {
        let name = Message::name_of_tag(tag);
        let (n, cells, i) = doc
            .rows(|_| true)
            .into_iter()
            .find_map(|(n, c)| {
                let i = c.iter().step_by(2).position(|v| v == name)? * 2;
                (c.len() == 4).then_some((n, c, i))
            })
            .unwrap_or_else(|| panic!("{}: no size row for {name}", doc.name));
        same(
            &doc,
            n,
            &format!("max size of {name}"),
            cell_number(&doc, n, &cells[i + 1]),
            Some(Message::MAX_VARIANT_SIZES[tag as usize] as u64),
        );
        seen += 1;
    }
    assert_eq!(seen, Message::VARIANT_COUNT);
    doc.quotes("`MAX_FRAME = ", "", MAX_FRAME as u64, "MAX_FRAME");
    doc.quotes(
        "most 178 + 4 + 1 + 1 = **",
        "",
        MAX_COBS_FRAME as u64,
        "MAX_COBS_FRAME",
    );

    // The golden Hello: the doc's label says "the default configuration except
    // critic.merge Priority"; its bytes must be the encoding of exactly that.
    let defaults = ControllerConfig::default();
    assert_ne!(
        defaults.critic.merge,
        SignalMerge::Priority,
        "the label's `except critic.merge Priority` is no longer an exception"
    );
    let (start, label) = doc.line("**Hello** — run_id `0x0123456789ab`, MergeV1, seed 42", "");
    let label_end = (start..=doc.lines.len())
        .find(|&n| doc.lines[n - 1].contains("bytes):"))
        .expect("the label ends with `(N bytes):`");
    let label_text = doc.lines[start - 1..label_end].join(" ");
    assert!(
        label_text.contains("the default `ControllerConfig` except `critic.merge Priority`"),
        "{}:{start}: the golden Hello's label (`{label}`) no longer says which configuration it carries",
        doc.name
    );
    let cfg = ControllerConfig {
        critic: CriticConfig {
            merge: SignalMerge::Priority,
            ..defaults.critic
        },
        ..defaults
    };
    let hello = Message::Hello(Hello::new(
        0x0123_4567_89AB,
        ControllerKind::MergeV1,
        cfg,
        42,
    ));
    let mut buf = [0u8; MAX_FRAME];
    let len = protocol::encode(&hello, &mut buf).expect("encodes");
    // The hex dump: the fenced block after the label; each line's bytes come first,
    // then two or more spaces and the field's name.
    let mut dumped = Vec::new();
    let mut in_block = false;
    for l in &doc.lines[label_end..] {
        if l.starts_with("```") {
            if in_block {
                break;
            }
            in_block = true;
            continue;
        }
        let hex = l.split("  ").next().unwrap_or("");
        for b in hex.split_whitespace() {
            dumped.push(u8::from_str_radix(b, 16).unwrap_or_else(|_| {
                panic!("{}: `{b}` in the golden Hello dump is not hex", doc.name)
            }));
        }
    }
    assert_eq!(
        dumped,
        buf[..len],
        "{}:{start}: the golden Hello's bytes are not the encoding of its label",
        doc.name
    );
    let (n, quoted) = doc.number_after("`Selector`) (", "");
    same(
        &doc,
        n,
        "golden Hello length",
        Some(quoted),
        Some(len as u64),
    );
}

/// The module path of every source file of a crate's `src/` (`a/b.rs` → `a::b`,
/// `a/mod.rs` → `a`, `bin/x.rs` → bin `x`, `bin/x/y.rs` → `x::y`; `lib.rs`, `main.rs`
/// left out).
fn modules(src: &Path, dir: &Path, out: &mut Vec<String>) {
    let mut entries: Vec<_> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .flatten()
        .map(|e| e.path())
        .collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            modules(src, &p, out);
            continue;
        }
        if p.extension().is_none_or(|e| e != "rs") {
            continue;
        }
        let rel = p.strip_prefix(src).expect("under src");
        let mut parts: Vec<String> = rel
            .with_extension("")
            .iter()
            .map(|c| c.to_string_lossy().into_owned())
            .collect();
        if parts.last().is_some_and(|l| l == "mod") {
            parts.pop();
        }
        match parts.as_slice() {
            [one] if one == "lib" || one == "main" => {}
            [bin, name] if bin == "bin" => out.push(format!("bin `{name}`")),
            [bin, rest @ ..] if bin == "bin" => out.push(format!("`{}`", rest.join("::"))),
            _ => out.push(format!("`{}`", parts.join("::"))),
        }
    }
}

#[test]
fn architecture_module_map_names_every_source_file() {
    let doc = Doc::load("docs/ARCHITECTURE.md");
    let text = doc.lines.join("\n");
    assert!(
        !text.contains(concat!("THESIS", "-NOTES")),
        "{}: points at a file outside the repository",
        doc.name
    );
    let map = text
        .split_once("## Module map")
        .map(|(_, m)| m)
        .unwrap_or_else(|| panic!("{}: no `## Module map` section", doc.name));
    for (label, src, skip_bins) in [
        ("**protocol**", "protocol/src", false),
        ("**protocol-shm**", "protocol/shm/src", false),
        ("**firmware**", "firmware/src", false),
        // One bin per controller kind, named in the section's heading.
        ("**firmware-image**", "firmware/image/src", true),
        ("**host-sim**", "host-sim/src", false),
    ] {
        let section = map
            .split("\n**")
            .find(|s| format!("**{s}").starts_with(label))
            .unwrap_or_else(|| panic!("{}: no {label} section in the module map", doc.name));
        let src = root().join(src);
        let mut found = Vec::new();
        modules(&src, &src, &mut found);
        assert!(!found.is_empty(), "{}: no source files", src.display());
        for m in found {
            if skip_bins && m.starts_with("bin ") {
                continue;
            }
            assert!(
                section.contains(&m),
                "{}: the module map's {label} section does not name {m} ({})",
                doc.name,
                src.display()
            );
        }
    }
}

/// Every text file of the repository (not `target/`, not `.git/`).
fn repo_text_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let p = e.path();
        let name = e.file_name();
        if name == "target" || name == ".git" {
            continue;
        }
        if p.is_dir() {
            repo_text_files(&p, out);
        } else if std::fs::read_to_string(&p).is_ok() {
            out.push(p);
        }
    }
}

#[test]
fn no_file_points_outside_the_repository() {
    // Spelled in two parts so this file does not match itself.
    let needles = [concat!("THESIS", "-NOTES"), concat!("../", "shared/")];
    let mut files = Vec::new();
    repo_text_files(&root(), &mut files);
    assert!(
        files.len() > 100,
        "found only {} files under {}",
        files.len(),
        root().display()
    );
    let mut hits = Vec::new();
    for f in &files {
        let text = std::fs::read_to_string(f).unwrap_or_default();
        for (i, line) in text.lines().enumerate() {
            if needles.iter().any(|n| line.contains(n)) {
                hits.push(format!("  {}:{}: {}", f.display(), i + 1, line.trim()));
            }
        }
    }
    assert!(
        hits.is_empty(),
        "pointers to files outside the repository:\n{}",
        hits.join("\n")
    );
}
