//! The viewer's drawing, through ratatui's `TestBackend`: the crill-lights world is
//! recognisable (walls, numbered lights with the lit one highlighted, the robot at its
//! position), every controller of the crill, merge and meeden experiments gets a weight
//! panel with Hinton cells, a too-small terminal gets a message, and bad command lines
//! fail before any terminal is touched.

use host_sim::experiments;
use host_sim::view::app::{controller_names, manual_code};
use host_sim::view::hinton::glyph;
use host_sim::view::render::{
    HELP, LIT, MIN_HEIGHT, MIN_WIDTH, Panels, ROBOT, WorldView, robot_glyph, too_small_message,
};
use host_sim::view::{Budget, Key, ViewApp, ViewError, ViewOptions, render_to_buffer};
use host_sim::world::RobotKind;
use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::style::Color;

fn app(controller: Option<&str>, world: Option<&str>) -> ViewApp {
    ViewApp::new(ViewOptions {
        controller: controller.map(str::to_string),
        world: world.map(str::to_string),
        paused: true,
        ..ViewOptions::default()
    })
    .expect("viewer starts")
}

fn text_of(buf: &Buffer, area: Rect) -> String {
    let mut s = String::new();
    for y in area.top()..area.bottom() {
        for x in area.left()..area.right() {
            s.push_str(buf.cell((x, y)).map_or(" ", |c| c.symbol()));
        }
        s.push('\n');
    }
    s
}

fn is_braille(sym: &str) -> bool {
    sym.chars()
        .next()
        .is_some_and(|c| ('\u{2801}'..='\u{28FF}').contains(&c))
}

/// Whether a braille (non-blank) cell is at `(x, y)` or one cell beside it.
fn braille_near(buf: &Buffer, (x, y): (u16, u16)) -> bool {
    (x.saturating_sub(1)..=x + 1)
        .flat_map(|xx| (y.saturating_sub(1)..=y + 1).map(move |yy| (xx, yy)))
        .any(|p| buf.cell(p).is_some_and(|c| is_braille(c.symbol())))
}

#[test]
fn crill_lights_draws_walls_lights_and_robot_recognisably() {
    let a = app(Some("crill-mlp"), None);
    let (w, h) = (120, 40);
    let buf = render_to_buffer(&a, w, h).unwrap();
    let panels = Panels::new(Rect::new(0, 0, w, h));
    let world = a.world();
    let view = WorldView::new(world, panels.world);

    // the enclosure: braille dots along all four walls, sampled every 10 units
    let (ww, wh) = (world.size.x, world.size.y);
    let mut samples = 0;
    let mut hits = 0;
    let mut t = 0.0;
    while t <= 1.0 {
        for p in [(0.0, t * wh), (ww, t * wh), (t * ww, 0.0), (t * ww, wh)] {
            let cell = view.label_cell(p.0, p.1).expect("wall inside the view");
            samples += 1;
            if braille_near(&buf, cell) {
                hits += 1;
            }
        }
        t += 0.05;
    }
    assert!(
        hits * 10 >= samples * 9,
        "walls: only {hits} of {samples} wall samples have braille dots\n{}",
        text_of(&buf, panels.world)
    );
    // the building's west face (x = 190, y 70..175) is drawn too
    for y in [80.0, 110.0, 140.0, 170.0] {
        let c = view.label_cell(190.0, y).unwrap();
        assert!(braille_near(&buf, c), "building face at y {y} missing");
    }

    // the lights: their numbers at their positions, light 1 (lit) highlighted
    assert_eq!(world.lights.len(), 5);
    for l in &world.lights {
        let (x, y) = view.label_cell(l.pos.x, l.pos.y).unwrap();
        let cell = buf.cell((x, y)).unwrap();
        assert_eq!(
            cell.symbol(),
            l.order.to_string(),
            "light {} not numbered at ({x}, {y})",
            l.order
        );
        if l.order == 1 {
            assert_eq!(cell.bg, LIT, "the lit light is not highlighted");
        } else {
            assert_ne!(cell.bg, LIT, "light {} highlighted but not lit", l.order);
        }
    }

    // the robot: its glyph at its position (before moving: ●)
    let pose = a.sim().pose();
    let (x, y) = view.label_cell(pose.x, pose.y).unwrap();
    let cell = buf.cell((x, y)).unwrap();
    assert_eq!(cell.symbol(), "●", "robot glyph at ({x}, {y})");
    assert_eq!(cell.fg, ROBOT);

    // the panel titles and the help line
    let all = text_of(&buf, Rect::new(0, 0, w, h));
    assert!(all.contains("crill-lights · lights 0/5 · tick 0"), "{all}");
    assert!(all.contains("sensors"), "{all}");
    assert!(all.contains(HELP), "help line missing:\n{all}");
}

#[test]
fn robot_glyph_follows_the_robot_and_its_last_move() {
    let mut a = app(Some("crill-mlp"), None);
    for _ in 0..5 {
        a.handle_key(Key::Right);
    }
    let buf = render_to_buffer(&a, 120, 40).unwrap();
    let view = WorldView::new(a.world(), Panels::new(Rect::new(0, 0, 120, 40)).world);
    let pose = a.sim().pose();
    assert_eq!(pose.x, a.world().robot.start.x + 5.0, "five steps east");
    let (x, y) = view.label_cell(pose.x, pose.y).unwrap();
    assert_eq!(buf.cell((x, y)).unwrap().symbol(), "→");
    assert_eq!(robot_glyph(Some(90.0)), '↑');
    assert_eq!(robot_glyph(Some(225.0)), '↙');
}

fn hinton_cells(buf: &Buffer, area: Rect) -> usize {
    let glyphs: Vec<String> = [0.1f32, 0.3, 0.5, 1.0]
        .iter()
        .map(|&f| glyph(f).to_string())
        .collect();
    let mut n = 0;
    for y in area.top()..area.bottom() {
        for x in area.left()..area.right() {
            if let Some(c) = buf.cell((x, y))
                && glyphs.iter().any(|g| g == c.symbol())
                && (c.fg == Color::Green || c.fg == Color::Red)
            {
                n += 1;
            }
        }
    }
    n
}

#[test]
fn a_weight_panel_appears_for_every_controller_of_the_crill_merge_and_meeden_experiments() {
    let mut seen = 0;
    for e in experiments::NAMES {
        let exp = experiments::experiment(e).unwrap();
        for v in &exp.variants {
            let mut a = app(Some(v.name), None);
            // learn a little so the weights are not all at their initial values
            a.handle_key(Key::Char(' '));
            a.advance(Budget::ticks(200));
            let (w, h) = (120, 40);
            let buf = render_to_buffer(&a, w, h).unwrap();
            let p = Panels::new(Rect::new(0, 0, w, h));
            let title = text_of(
                &buf,
                Rect::new(p.weights.x, p.weights.y, p.weights.width, 1),
            );
            let blocks = a.weights().blocks().len();
            assert!(blocks > 0, "{}: no weight blocks", v.name);
            assert!(
                title.contains(&format!("weights · {blocks} blocks")),
                "{}: weight panel title: {title}",
                v.name
            );
            let cells = hinton_cells(&buf, p.weights);
            let values = a.weights().values();
            assert!(
                cells * 2 >= values.min(200),
                "{}: only {cells} Hinton cells for {values} weights\n{}",
                v.name,
                text_of(&buf, p.weights)
            );
            // the first block's label is drawn
            let label = a.weights().blocks()[0].label();
            assert!(
                text_of(&buf, p.weights).contains(&label),
                "{}: label {label} missing",
                v.name
            );
            seen += 1;
        }
    }
    assert!(seen >= 12, "only {seen} variants checked");
}

#[test]
fn the_weights_shown_are_the_controllers_and_change_as_it_learns() {
    let mut a = app(Some("crill-mlp"), None);
    let before: Vec<u32> = a.weights().blocks()[0]
        .values
        .iter()
        .map(|v| v.to_bits())
        .collect();
    a.handle_key(Key::Char(' '));
    a.advance(Budget::ticks(500));
    let after: Vec<u32> = a.weights().blocks()[0]
        .values
        .iter()
        .map(|v| v.to_bits())
        .collect();
    assert_ne!(before, after, "the diagram did not update while learning");
}

#[test]
fn a_terminal_smaller_than_100x30_gets_a_message_not_a_crash() {
    let a = app(Some("crill-mlp"), None);
    for (w, h) in [(80, 24), (99, 30), (100, 29), (20, 3), (1, 1)] {
        let buf = render_to_buffer(&a, w, h).unwrap();
        let text = text_of(&buf, Rect::new(0, 0, w, h));
        if w >= 40 {
            assert!(
                text.contains(&too_small_message(w, h)),
                "{w}×{h}: no message:\n{text}"
            );
        }
        assert!(!text.contains("weights"), "{w}×{h}: panels drawn anyway");
    }
    assert_eq!(
        too_small_message(80, 24),
        "terminal too small: 80×24, need 100×30"
    );
    let buf = render_to_buffer(&a, MIN_WIDTH, MIN_HEIGHT).unwrap();
    let text = text_of(&buf, Rect::new(0, 0, MIN_WIDTH, MIN_HEIGHT));
    assert!(text.contains(HELP), "help line at 100×30:\n{text}");
    assert!(!text.contains("too small"));
}

#[test]
fn an_unknown_controller_is_refused_naming_the_known_ones() {
    let e = ViewApp::new(ViewOptions {
        controller: Some("crill-xyz".into()),
        ..ViewOptions::default()
    })
    .unwrap_err();
    assert!(matches!(e, ViewError::UnknownController { .. }), "{e:?}");
    let msg = e.to_string();
    assert!(msg.contains("unknown controller `crill-xyz`"), "{msg}");
    for n in controller_names() {
        assert!(msg.contains(n), "{msg} does not list {n}");
    }
}

#[test]
fn a_missing_world_file_is_refused_with_its_path() {
    let e = ViewApp::new(ViewOptions {
        world: Some("/nonexistent/dir/arena.world".into()),
        ..ViewOptions::default()
    })
    .unwrap_err();
    assert!(matches!(e, ViewError::World(_)), "{e:?}");
    assert!(
        e.to_string().contains("/nonexistent/dir/arena.world"),
        "{e}"
    );
}

#[test]
fn a_controller_that_does_not_fit_the_robot_is_refused() {
    let e = ViewApp::new(ViewOptions {
        world: Some("delayed-mirror-left".into()),
        controller: Some("crill-mlp".into()),
        ..ViewOptions::default()
    })
    .unwrap_err();
    assert!(matches!(e, ViewError::Mismatch { .. }), "{e:?}");
    assert!(
        e.to_string().contains("range finders: expected 4, found 6"),
        "{e}"
    );
}

#[test]
fn a_world_without_a_fitting_controller_starts_in_manual_driving() {
    let a = app(None, Some("delayed-mirror-left"));
    assert_eq!(a.controller_name(), "manual");
    assert_eq!(a.world().robot.kind, RobotKind::Relative);
    let buf = render_to_buffer(&a, 120, 40).unwrap();
    let text = text_of(&buf, Rect::new(0, 0, 120, 40));
    assert!(text.contains("MANUAL"), "{text}");
    assert!(text.contains("weights: none"), "{text}");
    // and meeden-track picks the meeden controller
    let m = app(None, Some("meeden-track"));
    assert_eq!(m.controller_name(), "meeden");
    assert_eq!(manual_code(RobotKind::Track, Key::Up), Some(1));
}

/// Whether a bordered panel's title runs into its top-right corner (ratatui cuts
/// titles at the border): every `┐` must have a border cell `─` left of it.
fn clipped_titles(buf: &Buffer) -> Vec<String> {
    let a = buf.area;
    let mut out = Vec::new();
    for y in a.y..a.y + a.height {
        for x in a.x + 1..a.x + a.width {
            let sym = |x| {
                buf.cell((x, y))
                    .map(|c| c.symbol().to_string())
                    .unwrap_or_default()
            };
            if sym(x) == "┐" && sym(x - 1) != "─" {
                let row: String = (a.x..a.x + a.width).map(sym).collect();
                out.push(format!("row {y}: {row}"));
            }
        }
    }
    out
}

#[test]
fn panel_titles_are_not_clipped_at_the_default_and_the_minimum_size() {
    for (w, h) in [(120, 40), (MIN_WIDTH, MIN_HEIGHT)] {
        for controller in ["crill-mlp", "merge-v2", "meeden"] {
            let mut a = app(Some(controller), None);
            a.advance(Budget::ticks(50));
            let buf = render_to_buffer(&a, w, h).expect("draw");
            let bad = clipped_titles(&buf);
            assert!(
                bad.is_empty(),
                "{controller} at {w}x{h}:\n{}",
                bad.join("\n")
            );
        }
    }
}

#[test]
fn panel_titles_leave_out_what_does_not_fit() {
    use host_sim::view::render::panel_title;
    assert_eq!(
        panel_title(&["weights", "6 blocks", "per block"], 40),
        " weights · 6 blocks · per block "
    );
    assert_eq!(
        panel_title(&["weights", "6 blocks", "per block"], 25),
        " weights · 6 blocks "
    );
    let t = panel_title(&["a-very-long-world-name-from-a-file", "tick 3"], 20);
    assert!(t.chars().count() <= 17 && t.ends_with("... "), "{t:?}");
}

#[test]
fn the_sensor_panel_shows_the_world_sensor_models_and_the_true_readings() {
    let dir = std::env::temp_dir().join(format!("view-models-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let path = dir.join("noisy.world");
    let mut text = host_sim::world::builtin::text("crill-lights")
        .unwrap_or("")
        .to_string();
    text.push_str("noise light 0.02\nadc light 10\ngain light 0.1\ndead range 1\n");
    std::fs::write(&path, text).expect("write world");
    let a = app(Some("crill-mlp"), Some(&path.display().to_string()));
    let (w, h) = (140, 44);
    let buf = render_to_buffer(&a, w, h).unwrap();
    let panels = Panels::with_sensor_lines(Rect::new(0, 0, w, h), 3);
    let shown = text_of(&buf, panels.sensors);
    for want in [
        "light: σ 0.02, 10 bit, gain ±10%",
        "range 1 dead",
        "true",
        "critic",
    ] {
        assert!(
            shown.contains(want),
            "`{want}` not in the sensor panel:\n{shown}"
        );
    }
    // a world without models keeps the panel as it was
    let plain = app(Some("crill-mlp"), None);
    let buf = render_to_buffer(&plain, w, h).unwrap();
    let shown = text_of(&buf, Panels::new(Rect::new(0, 0, w, h)).sensors);
    assert!(
        !shown.contains("model") && !shown.contains("true"),
        "{shown}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
