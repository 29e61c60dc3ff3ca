//! World files: the built-ins pass `world check`; broken files fail with messages that
//! name the line; parsing never panics.

use host_sim::world::cli::check_report;
use host_sim::world::{World, WorldError, builtin_names};
use proptest::prelude::*;

#[test]
fn every_builtin_world_passes_check() {
    assert_eq!(builtin_names().len(), 7);
    for name in builtin_names() {
        let (lines, ok) = check_report(name, true);
        assert!(ok, "{name}: {lines:?}");
        assert!(World::builtin(name).is_some());
        assert!(host_sim::world::builtin_description(name).is_some_and(|d| !d.is_empty()));
    }
}

#[test]
fn builtin_world_files_on_disk_match_the_embedded_ones() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/worlds");
    for name in builtin_names() {
        let path = format!("{dir}/{name}.world");
        let w = World::load(&path).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(&w.name, name);
        assert_eq!(
            std::fs::read_to_string(&path).expect("readable"),
            host_sim::world::builtin::text(name).unwrap_or("")
        );
    }
}

#[test]
fn the_documented_example_is_valid() {
    let doc = include_str!("../../docs/WORLD-FORMAT.md");
    let start = doc.find("```text\n").expect("an example block") + "```text\n".len();
    let end = start + doc[start..].find("```").expect("closed block");
    let w = World::parse(&doc[start..end], "WORLD-FORMAT.md").unwrap_or_else(|e| panic!("{e:?}"));
    assert_eq!(w.lights.len(), 2);
    assert!(
        w.optimal_ticks().is_some(),
        "the example's lights are reachable"
    );
}

const GOOD: &str = "size 100 100\nrobot absolute\nstart 20 20\nlight 80 80\n";

fn errors(text: &str) -> Vec<WorldError> {
    match World::parse(text, "broken") {
        Ok(_) => panic!("accepted a broken world:\n{text}"),
        Err(e) => e,
    }
}

/// (description, file text, line the error must name, words the message must contain)
fn broken_cases() -> Vec<(&'static str, String, usize, &'static str)> {
    vec![
        (
            "unknown keyword",
            format!("{GOOD}teleport 3 4\n"),
            5,
            "unknown keyword",
        ),
        (
            "wrong arity",
            format!("{GOOD}wall 1 2 3\n"),
            5,
            "expects 4 to 5 arguments",
        ),
        (
            "non-numeric",
            format!("{GOOD}wall 1 2 x 4\n"),
            5,
            "not a number",
        ),
        (
            "non-finite",
            format!("{GOOD}box 1 2 inf 4\n"),
            5,
            "not a finite number",
        ),
        (
            "negative size",
            "size -100 100\nrobot absolute\nstart 20 20\nlight 80 80\n".into(),
            1,
            "must be > 0",
        ),
        (
            "bad flags",
            format!("{GOOD}wall 50 10 50 40 bx\n"),
            5,
            "unknown flag",
        ),
        (
            "light inside a solid",
            format!("{GOOD}box 40 40 20 20\nlight 50 50 2\n")
                .replace("light 80 80\n", "light 80 80 1\n"),
            6,
            "inside the solid box on line 5",
        ),
        (
            "start overlapping an obstacle",
            "size 100 100\nrobot absolute\nradius 5\nstart 20 20\nlight 80 80\nbox 22 10 10 10\n"
                .into(),
            4,
            "overlaps the box on line 6",
        ),
        (
            "start overlapping the enclosure",
            "size 100 100\nrobot absolute\nradius 5\nstart 3 50\nlight 80 80\n".into(),
            4,
            "overlaps the arena",
        ),
        (
            "too many light sensors",
            format!(
                "{GOOD}sensor light 0\nsensor light 90\nsensor light 180\nsensor light 270\nsensor light 45\n"
            ),
            9,
            "too many light sensors",
        ),
        (
            "too many range sensors",
            format!("{GOOD}{}", "sensor range 0\n".repeat(13)),
            17,
            "at most 12",
        ),
        (
            "too many bump sensors",
            format!("{GOOD}{}", "sensor bump 0\n".repeat(9)),
            13,
            "at most 8",
        ),
        (
            "no lights in a sequence world",
            "size 100 100\nrobot absolute\nstart 20 20\ntask sequence\n".into(),
            4,
            "needs at least one light",
        ),
        (
            "duplicate light order",
            "size 100 100\nrobot absolute\nstart 20 20\nlight 50 50 1\nlight 80 80 1\n".into(),
            5,
            "duplicate light order 1 (also on line 4)",
        ),
        (
            "gap in light orders",
            "size 100 100\nrobot absolute\nstart 20 20\nlight 50 50 1\nlight 80 80 3\n".into(),
            5,
            "2 is missing",
        ),
        (
            "mixed explicit and implicit orders",
            "size 100 100\nrobot absolute\nstart 20 20\nlight 50 50 1\nlight 80 80\n".into(),
            5,
            "every light gives its ORDER",
        ),
        (
            "repeated size",
            format!("{GOOD}size 50 50\n"),
            5,
            "repeated (first given on line 1)",
        ),
        (
            "unknown robot kind",
            "size 100 100\nrobot hovercraft\nstart 20 20\nlight 80 80\n".into(),
            2,
            "unknown robot kind",
        ),
        (
            "heading for the absolute robot",
            "size 100 100\nrobot absolute\nstart 20 20 90\nlight 80 80\n".into(),
            3,
            "has no heading",
        ),
        (
            "self-intersecting polygon",
            format!("{GOOD}polygon br 40 40 60 60 60 40 40 60\n"),
            5,
            "cross",
        ),
        (
            "odd polygon coordinates",
            format!("{GOOD}polygon br 40 40 60 60 60 40 40\n"),
            5,
            "odd number of coordinates",
        ),
        (
            "object outside the arena",
            format!("{GOOD}wall 50 50 150 50\n"),
            5,
            "outside the arena",
        ),
        (
            "light outside the arena",
            "size 100 100\nrobot absolute\nstart 20 20\nlight 180 80\n".into(),
            4,
            "outside the arena",
        ),
        (
            "start touching light 1",
            "size 100 100\nrobot absolute\nstart 20 20\nlight 25 25\n".into(),
            3,
            "already touches light 1",
        ),
        (
            "bad sensor kind",
            format!("{GOOD}sensor sonar 0\n"),
            5,
            "unknown sensor kind",
        ),
        (
            "width on a range sensor",
            format!("{GOOD}sensor range 0 30\n"),
            5,
            "only bump sensors take a width",
        ),
        (
            "bump width out of range",
            format!("{GOOD}sensor bump 0 200\n"),
            5,
            "(0, 180]",
        ),
        (
            "negative noise",
            format!("{GOOD}noise range -0.1\n"),
            5,
            "must be ≥ 0",
        ),
        (
            "noise on bump",
            format!("{GOOD}noise bump 0.1\n"),
            5,
            "noise applies to",
        ),
        ("zero radius", format!("{GOOD}radius 0\n"), 5, "must be > 0"),
        (
            "contact not below radius",
            format!("{GOOD}radius 2\ncontact 3\n"),
            6,
            "smaller than the robot radius",
        ),
        (
            "bad task",
            format!("{GOOD}task race\n"),
            5,
            "expected `sequence` or `open`",
        ),
        (
            "bad diagonal",
            format!("{GOOD}diagonal long\n"),
            5,
            "expected `unit` or `pixel`",
        ),
        (
            "zero max_ticks",
            format!("{GOOD}max_ticks 0\n"),
            5,
            "must be > 0",
        ),
        (
            "bad go-signal tick",
            format!("{GOOD}go_signal soon\n"),
            5,
            "not a whole number",
        ),
        (
            "zero-length wall",
            format!("{GOOD}wall 50 50 50 50\n"),
            5,
            "zero length",
        ),
    ]
}

#[test]
fn each_broken_world_fails_with_a_message_naming_the_line() {
    for (what, text, line, words) in broken_cases() {
        let errs = errors(&text);
        let hit = errs
            .iter()
            .any(|e| e.line == line && e.message.contains(words));
        assert!(
            hit,
            "{what}: want line {line} with `{words}`, got {errs:#?}"
        );
        for e in &errs {
            let shown = e.to_string();
            if e.line > 0 {
                assert!(
                    shown.contains(&format!("line {}", e.line)),
                    "{what}: `{shown}`"
                );
            }
            assert!(!e.field.is_empty(), "{what}: empty field");
        }
    }
}

#[test]
fn unknown_keyword_lists_every_directive_in_documented_order() {
    // the list is built from the parser's directive table: it must stay the documented one
    let errs = errors(&format!("{GOOD}teleport 3 4\n"));
    assert_eq!(errs.len(), 1, "{errs:?}");
    assert_eq!(
        errs[0].to_string(),
        "line 5: keyword: unknown keyword `teleport` (expected one of: name, description, \
         size, wall, polygon, box, light, robot, radius, start, sensor, range_max, light_k, \
         light_clamp, light_radius, contact, noise, adc, gain, offset, drift, ambient, stuck, \
         dead, bump_false, bump_miss, diagonal, task, go_signal, max_ticks)"
    );
}

#[test]
fn missing_required_keywords_are_reported() {
    let errs = errors("# nothing here\n");
    let fields: Vec<&str> = errs.iter().map(|e| e.field.as_str()).collect();
    for f in ["size", "robot", "start"] {
        assert!(fields.contains(&f), "missing {f}: {errs:?}");
    }
}

#[test]
fn every_problem_is_reported_not_just_the_first() {
    let text = "size 100 100\nrobot absolute\nstart 20 20\nlight 80 80\nwall 1 2 3\nbox a 1 2 3\nfrobnicate\nsensor light 0 x\n";
    let errs = errors(text);
    let mut lines: Vec<usize> = errs.iter().map(|e| e.line).collect();
    lines.dedup();
    assert_eq!(lines, vec![5, 6, 7, 8], "{errs:#?}");
}

#[test]
fn syntax_and_consistency_problems_are_reported_together() {
    // line 5: syntax (arity); line 7: a light inside the box of line 6 (consistency)
    let text = "size 100 100\nrobot absolute\nstart 20 20\nlight 80 80 1\nwall 1 2 3\nbox 40 40 20 20\nlight 50 50 2\n";
    let errs = errors(text);
    assert!(
        errs.iter()
            .any(|e| e.line == 5 && e.message.contains("expects")),
        "{errs:#?}"
    );
    assert!(
        errs.iter()
            .any(|e| e.line == 7 && e.message.contains("inside the solid box")),
        "{errs:#?}"
    );
    let lines: Vec<usize> = errs.iter().map(|e| e.line).collect();
    let mut s = lines.clone();
    s.sort();
    assert_eq!(lines, s, "sorted by line");
}

#[test]
fn load_reports_missing_files_and_located_errors() {
    let e = World::load("/definitely/not/here.world").expect_err("missing file");
    assert!(e.to_string().contains("/definitely/not/here.world"));
    let tmp = tempfile::tempdir().expect("tmp dir");
    let dir = tmp.path();
    let p = dir.join("bad.world");
    std::fs::write(&p, format!("{GOOD}wall 1 2 3\n")).expect("write");
    let e = World::load(&p).expect_err("broken");
    let msg = e.to_string();
    assert!(msg.contains(&format!("{}:5: wall:", p.display())), "{msg}");
}

#[test]
fn resolve_takes_a_builtin_name_or_a_path() {
    assert_eq!(
        World::resolve("crill-lights").expect("builtin").name,
        "crill-lights"
    );
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/worlds/meeden-track.world");
    assert_eq!(World::resolve(path).expect("path").name, "meeden-track");
    let e = World::resolve("no-such-world").expect_err("neither");
    assert!(e.to_string().contains("not a built-in world"));
}

#[test]
fn check_report_fails_on_an_unreachable_light() {
    let tmp = tempfile::tempdir().expect("tmp dir");
    let dir = tmp.path();
    let p = dir.join("walled.world");
    // light 1 sealed inside four walls
    std::fs::write(
        &p,
        "size 100 100\nrobot absolute\nstart 20 20\nlight 70 70\nwall 60 60 80 60\nwall 80 60 80 80\nwall 80 80 60 80\nwall 60 80 60 60\n",
    )
    .expect("write");
    let (lines, ok) = check_report(&p.display().to_string(), true);
    assert!(!ok, "{lines:?}");
    assert!(
        lines
            .iter()
            .any(|l| l.contains(":4:") && l.contains("cannot be reached")),
        "{lines:?}"
    );
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    /// Random lines built from the format's own vocabulary never make the parser panic.
    #[test]
    fn parsing_never_panics_on_keyword_soup(lines in proptest::collection::vec(
        (prop::sample::select(vec!["size", "wall", "polygon", "box", "light", "robot", "radius", "start", "sensor", "range_max", "light_k", "light_clamp", "light_radius", "contact", "noise", "adc", "gain", "offset", "drift", "ambient", "stuck", "dead", "bump_false", "bump_miss", "diagonal", "task", "go_signal", "max_ticks", "name", "description", "#", "x"]),
         proptest::collection::vec(prop::sample::select(vec!["0", "1", "-1", "5", "50", "99.5", "1e300", "nan", "inf", "-0", "b", "br", "brl", "q", "absolute", "relative", "track", "range", "light", "bump", "off", "on", "open", "sequence", "unit", "pixel", "photo", "nophoto", "from", "0.5", "16", "17", "#", "18446744073709551616"]), 0..9)),
        0..25)) {
        let mut text = String::new();
        for (kw, args) in &lines {
            text.push_str(kw);
            for a in args {
                text.push(' ');
                text.push_str(a);
            }
            text.push('\n');
        }
        let _ = World::parse(&text, "soup");
    }

    /// Arbitrary text never makes the parser panic.
    #[test]
    fn parsing_never_panics_on_arbitrary_text(text in "\\PC{0,400}") {
        let _ = World::parse(&text, "arbitrary");
    }
}
