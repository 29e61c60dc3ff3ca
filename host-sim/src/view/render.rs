//! Drawing a [`ViewApp`] into a ratatui [`Frame`]: the world from above (braille
//! canvas), the sensor / motor / critic panel, the Hinton diagrams, the strip chart, a
//! status line and a help line. Below [`MIN_WIDTH`] × [`MIN_HEIGHT`] cells only a
//! "terminal too small" message is drawn.

use ratatui::Frame;
use ratatui::layout::{Alignment, Constraint, Layout, Rect};
use ratatui::style::{Color, Modifier, Style};
use ratatui::symbols::Marker;
use ratatui::text::{Line, Span};
use ratatui::widgets::canvas::{Canvas, Circle, Context, Line as CLine};
use ratatui::widgets::{Axis, Block, Chart, Dataset, GraphType, Paragraph, Sparkline, Wrap};

use crate::world::{Pose, RobotKind, Shape, Task, V2, World};

use super::app::{Mode, ViewApp};
use super::hinton::HintonPanel;

/// Smallest terminal the viewer draws in (columns).
pub const MIN_WIDTH: u16 = 100;
/// Smallest terminal the viewer draws in (rows).
pub const MIN_HEIGHT: u16 = 30;

/// The help line (always drawn at the bottom).
pub const HELP: &str = "space pause  . step  +/- speed  0 reset  n new run  m manual  \
                        arrows drive  r rec  t train  q quit";

/// Walls and the building (bump + range).
pub const WALL: Color = Color::White;
/// Low obstacles (bump only).
pub const LOW: Color = Color::Rgb(200, 150, 60);
/// The lit light.
pub const LIT: Color = Color::Yellow;
/// The robot.
pub const ROBOT: Color = Color::LightCyan;

/// The glyph drawn at the robot's centre: an arrow along its heading (for the absolute
/// robot, along its last move), `●` before it has moved.
pub fn robot_glyph(heading_deg: Option<f64>) -> char {
    let Some(h) = heading_deg else { return '●' };
    let k = ((h.rem_euclid(360.0) + 22.5) / 45.0) as usize % 8;
    ['→', '↗', '↑', '↖', '←', '↙', '↓', '↘'][k]
}

/// How the world maps onto the canvas cells of a panel: the canvas' inner area and
/// the world bounds shown (widened on one axis so one world unit is as wide as it is
/// tall on a terminal whose cells are twice as tall as wide).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WorldView {
    /// The canvas cells (inside the panel's border).
    pub inner: Rect,
    /// World x shown at the left / right edge.
    pub x_bounds: [f64; 2],
    /// World y shown at the bottom / top edge.
    pub y_bounds: [f64; 2],
}

impl WorldView {
    /// The view of `world` in the panel `area` (border included).
    pub fn new(world: &World, area: Rect) -> WorldView {
        let inner = Block::bordered().inner(area);
        let (w, h) = (world.size.x.max(1.0), world.size.y.max(1.0));
        let (cw, ch) = (
            f64::from(inner.width.max(1)),
            f64::from(inner.height.max(1)),
        );
        // units per column and per row, with a row twice as tall as a column is wide
        let per_col = (w / cw).max(h / (2.0 * ch));
        let (vw, vh) = (per_col * cw, 2.0 * per_col * ch);
        let (x0, y0) = ((w - vw) / 2.0, (h - vh) / 2.0);
        WorldView {
            inner,
            x_bounds: [x0, x0 + vw],
            y_bounds: [y0, y0 + vh],
        }
    }

    /// The cell a canvas label at world point `(x, y)` is printed in (ratatui's rule).
    pub fn label_cell(&self, x: f64, y: f64) -> Option<(u16, u16)> {
        let [l, r] = self.x_bounds;
        let [b, t] = self.y_bounds;
        if x < l || x > r || y < b || y > t {
            return None;
        }
        let rx = f64::from(self.inner.width.saturating_sub(1));
        let ry = f64::from(self.inner.height.saturating_sub(1));
        let cx = ((x - l) * rx / (r - l)) as u16 + self.inner.x;
        let cy = ((t - y) * ry / (t - b)) as u16 + self.inner.y;
        Some((cx, cy))
    }
}

/// The panels' areas for a frame of `area` (at least the minimum size).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Panels {
    /// World canvas.
    pub world: Rect,
    /// Strip chart.
    pub chart: Rect,
    /// Sensors, motor, critic.
    pub sensors: Rect,
    /// Hinton diagrams.
    pub weights: Rect,
    /// Status line.
    pub status: Rect,
    /// Help line.
    pub help: Rect,
}

impl Panels {
    /// The layout.
    pub fn new(area: Rect) -> Panels {
        Panels::with_sensor_lines(area, 0)
    }

    /// The layout with `extra` more lines in the sensor panel (the sensor models'
    /// lines of a world that has any).
    pub fn with_sensor_lines(area: Rect, extra: u16) -> Panels {
        let [main, status, help] = Layout::vertical([
            Constraint::Min(0),
            Constraint::Length(1),
            Constraint::Length(1),
        ])
        .areas(area);
        let [left, right] =
            Layout::horizontal([Constraint::Percentage(58), Constraint::Percentage(42)])
                .areas(main);
        let [world, chart] =
            Layout::vertical([Constraint::Min(10), Constraint::Length(9)]).areas(left);
        let [sensors, weights] =
            Layout::vertical([Constraint::Length(12 + extra), Constraint::Min(6)]).areas(right);
        Panels {
            world,
            chart,
            sensors,
            weights,
            status,
            help,
        }
    }
}

impl ViewApp {
    /// Draws the whole viewer (or the "terminal too small" screen) into `frame`.
    pub fn draw(&self, frame: &mut Frame<'_>) {
        let area = frame.area();
        if area.width < MIN_WIDTH || area.height < MIN_HEIGHT {
            draw_too_small(frame, area);
            return;
        }
        let extra = u16::try_from(self.model_lines().len()).unwrap_or(u16::MAX);
        let room = area.height.saturating_sub(MIN_HEIGHT);
        let p = Panels::with_sensor_lines(area, extra.min(room));
        self.draw_world(frame, p.world);
        self.draw_chart(frame, p.chart);
        self.draw_sensors(frame, p.sensors);
        self.draw_weights(frame, p.weights);
        self.draw_status(frame, p.status);
        frame.render_widget(
            Paragraph::new(HELP).style(Style::default().fg(Color::Black).bg(Color::Gray)),
            p.help,
        );
    }

    fn heading_hint(&self) -> Option<f64> {
        match self.world.robot.kind {
            RobotKind::Absolute => self.move_dir,
            _ => Some(self.sim.pose().heading_deg),
        }
    }

    fn draw_world(&self, frame: &mut Frame<'_>, area: Rect) {
        let world = &self.world;
        let view = WorldView::new(world, area);
        let sim = &self.sim;
        let pose: Pose = sim.pose();
        let beams = sim.range_beams();
        let rays = sim.light_rays();
        let lit = sim.current_light();
        let open = world.task == Task::Open;
        let glyph = robot_glyph(self.heading_hint());
        let lights = format!("lights {}/{}", sim.lights_extinguished(), sim.light_count());
        let tick = format!("tick {}", sim.tick());
        let title = panel_title(&[&world.name, &lights, &tick], area.width);
        let canvas = Canvas::default()
            .block(Block::bordered().title(title))
            .marker(Marker::Braille)
            .x_bounds(view.x_bounds)
            .y_bounds(view.y_bounds)
            .paint(|ctx: &mut Context<'_>| {
                // light rays and range beams under everything else
                for r in &rays {
                    let c = if r.hit {
                        Color::Rgb(130, 120, 40)
                    } else {
                        Color::Rgb(90, 40, 40)
                    };
                    line(ctx, r.from, r.to, c);
                }
                for b in &beams {
                    let c = if b.hit {
                        Color::Cyan
                    } else {
                        Color::Rgb(40, 90, 100)
                    };
                    line(ctx, b.from, b.to, c);
                }
                ctx.layer();
                for s in world.enclosure() {
                    line(ctx, s.a, s.b, WALL);
                }
                for o in &world.objects {
                    let c = if o.flags.range {
                        WALL
                    } else if o.flags.bump {
                        LOW
                    } else {
                        Color::DarkGray
                    };
                    match &o.shape {
                        Shape::Wall { a, b } => line(ctx, *a, *b, c),
                        _ => {
                            for e in o.edges() {
                                line(ctx, e.a, e.b, c);
                            }
                        }
                    }
                }
                ctx.layer();
                for (i, l) in world.lights.iter().enumerate() {
                    let on = sim.light_on(i);
                    let c = if on && (open || lit == Some(i)) {
                        LIT
                    } else if i < sim.lights_extinguished() && !open {
                        Color::DarkGray
                    } else {
                        Color::Gray
                    };
                    ctx.draw(&Circle {
                        x: l.pos.x,
                        y: l.pos.y,
                        radius: world.constants.light_radius,
                        color: c,
                    });
                }
                ctx.draw(&Circle {
                    x: pose.x,
                    y: pose.y,
                    radius: world.robot.radius,
                    color: ROBOT,
                });
                for (i, l) in world.lights.iter().enumerate() {
                    let on = sim.light_on(i);
                    let style = if on && (open || lit == Some(i)) {
                        Style::default()
                            .fg(Color::Black)
                            .bg(LIT)
                            .add_modifier(Modifier::BOLD)
                    } else if i < sim.lights_extinguished() && !open {
                        Style::default().fg(Color::DarkGray)
                    } else {
                        Style::default().fg(Color::Gray)
                    };
                    ctx.print(
                        l.pos.x,
                        l.pos.y,
                        Span::styled(format!("{}", l.order), style),
                    );
                }
                ctx.print(
                    pose.x,
                    pose.y,
                    Span::styled(
                        glyph.to_string(),
                        Style::default().fg(ROBOT).add_modifier(Modifier::BOLD),
                    ),
                );
            });
        frame.render_widget(canvas, area);
    }

    fn draw_chart(&self, frame: &mut Frame<'_>, area: Rect) {
        let c = &self.charts;
        let reward: Vec<(f64, f64)> = c
            .reward
            .iter()
            .map(|(t, r)| (t as f64, f64::from(r)))
            .collect();
        let punish: Vec<(f64, f64)> = c
            .punish
            .iter()
            .map(|(t, r)| (t as f64, f64::from(r)))
            .collect();
        let rates = format!(
            "reward {:.2}  punish {:.2}",
            c.window.reward_rate(),
            c.window.punish_rate()
        );
        let window = format!("(rate, last {} ticks)", c.window.len());
        let title = panel_title_sep(&[&rates, &window], "  ", area.width);
        let block = Block::bordered().title(title);
        let (rates_area, error_area) = if c.error.is_empty() {
            (area, None)
        } else {
            let [a, b] = Layout::vertical([Constraint::Min(4), Constraint::Length(3)]).areas(area);
            (a, Some(b))
        };
        let x0 = reward.first().map_or(0.0, |p| p.0);
        let x1 = reward.last().map_or(1.0, |p| p.0).max(x0 + 1.0);
        let chart = Chart::new(vec![
            Dataset::default()
                .name("reward")
                .marker(Marker::Braille)
                .graph_type(GraphType::Line)
                .style(Style::default().fg(Color::Green))
                .data(&reward),
            Dataset::default()
                .name("punish")
                .marker(Marker::Braille)
                .graph_type(GraphType::Line)
                .style(Style::default().fg(Color::Red))
                .data(&punish),
        ])
        .block(block)
        .x_axis(
            Axis::default()
                .bounds([x0, x1])
                .labels([format!("{x0:.0}"), format!("{x1:.0}")])
                .style(Style::default().fg(Color::DarkGray)),
        )
        .y_axis(
            Axis::default()
                .bounds([0.0, 1.0])
                .labels(["0", "1"])
                .style(Style::default().fg(Color::DarkGray)),
        )
        .legend_position(Some(ratatui::widgets::LegendPosition::TopLeft));
        frame.render_widget(chart, rates_area);
        if let Some(a) = error_area {
            let last = c.error.last().map_or(0.0, |p| p.1);
            let max = c.error.iter().fold(0.0f32, |m, p| m.max(p.1)).max(1e-9);
            let data: Vec<u64> = c
                .error
                .iter()
                .map(|(_, e)| (f64::from(e / max) * 100.0) as u64)
                .collect();
            frame.render_widget(
                Sparkline::default()
                    .block(Block::bordered().title(panel_title(
                        &[&format!("training error {last:.4}")],
                        a.width,
                    )))
                    .style(Style::default().fg(Color::LightBlue))
                    .data(&data),
                a,
            );
        }
    }

    fn draw_sensors(&self, frame: &mut Frame<'_>, area: Rect) {
        let r = &self.readings;
        let dim = Style::default().fg(Color::DarkGray);
        let label = |s: &'static str| Span::styled(format!("{s:<7}"), dim);
        let mut lines: Vec<Line<'_>> = Vec::with_capacity(12);
        let inner_w = usize::from(Block::bordered().inner(area).width);
        lines.push(Line::from(vec![
            label("tick"),
            Span::raw(format!(
                "{}  run {}  bumps {}",
                self.sim.tick(),
                self.run_index,
                self.bumps
            )),
        ]));
        let mut bump = vec![label("bump")];
        for &b in &r.bump {
            bump.push(if b {
                Span::styled("● ", Style::default().fg(Color::Red))
            } else {
                Span::styled("○ ", dim)
            });
        }
        lines.push(Line::from(bump));
        value_lines(&mut lines, "range", &r.range, inner_w, Color::Cyan);
        value_lines(&mut lines, "light", &r.light, inner_w, LIT);
        if !r.extra.is_empty() {
            value_lines(&mut lines, "extra", &r.extra, inner_w, Color::Magenta);
        }
        lines.extend(self.model_lines());
        let kind = self.world.robot.kind;
        let motor = match self.last_motor {
            Some(m) => format!(
                "{:0w$b} {}",
                m,
                motor_name(kind, m),
                w = kind.motor_bits() as usize
            ),
            None => "–".into(),
        };
        let by = match self.last_driver {
            Mode::Manual => "by hand".to_string(),
            Mode::Controller => format!("by {}", self.controller_name),
        };
        lines.push(Line::from(vec![
            label("motor"),
            Span::styled(motor, Style::default().add_modifier(Modifier::BOLD)),
            Span::styled(format!("  {by}"), dim),
        ]));
        let (reinf, signal): ([i8; 3], Option<i8>) = match self.last_driver {
            Mode::Manual => match self.manual_reinf {
                Some(x) => {
                    let a = x.as_array();
                    (
                        [a[0].as_i8(), a[1].as_i8(), a[2].as_i8()],
                        Some(self.manual_signal.as_i8()),
                    )
                }
                None => ([0; 3], None),
            },
            Mode::Controller => {
                let t = &self.telemetry;
                let g = |i: usize| t.reinforcement.get(i).copied().unwrap_or(0);
                ([g(0), g(1), g(2)], Some(t.signal))
            }
        };
        let mut crit = vec![label("critic")];
        for (name, v) in ["touch", "range", "light"].iter().zip(reinf) {
            crit.push(Span::styled(format!("{name} "), dim));
            crit.push(signal_span(v));
            crit.push(Span::raw(" "));
        }
        if let Some(s) = signal {
            crit.push(Span::styled("→ ", dim));
            crit.push(signal_span(s));
        }
        lines.push(Line::from(crit));
        let t = &self.telemetry;
        if self.board.is_some() {
            let module = match t.module {
                Some(m) if self.controller_name.starts_with("crill") => {
                    let names = ["touch", "range", "light"];
                    format!(
                        "{} ({})",
                        names.get(usize::from(m)).copied().unwrap_or("?"),
                        m + 1
                    )
                }
                Some(m) => format!("expert {}", u16::from(m) + 1),
                None => "–".into(),
            };
            let mut l = vec![label("module"), Span::raw(module)];
            if !t.gate.is_empty() {
                l.push(Span::styled("  gate ", dim));
                for g in &t.gate {
                    l.push(Span::styled(
                        format!("{g:.2} "),
                        Style::default().fg(Color::Magenta),
                    ));
                }
            }
            lines.push(Line::from(l));
            let mut s = vec![label("search")];
            for v in &t.search {
                s.push(Span::raw(format!("{v:.2} ")));
            }
            lines.push(Line::from(s));
        }
        let mode = match self.mode {
            Mode::Controller => "controller",
            Mode::Manual => "MANUAL",
        };
        let title = panel_title(&["sensors", mode], area.width);
        frame.render_widget(
            Paragraph::new(lines).block(Block::bordered().title(title)),
            area,
        );
    }

    /// The sensor panel's lines for the world's sensor models (none without models):
    /// one per bank with a model (and per faulty sensor), then what a perfect board
    /// would read (`true`) beside the measured readings above it.
    fn model_lines(&self) -> Vec<Line<'static>> {
        let m = self.world.sensor_models();
        if !m.is_active() {
            return Vec::new();
        }
        let dim = Style::default().fg(Color::DarkGray);
        let mut lines: Vec<Line<'static>> = m
            .describe()
            .into_iter()
            .map(|d| {
                Line::from(vec![
                    Span::styled(format!("{:<7}", "model"), dim),
                    Span::styled(d, Style::default().fg(Color::Yellow)),
                ])
            })
            .collect();
        let t = &self.truth;
        let mut truth = vec![Span::styled(format!("{:<7}", "true"), dim)];
        for (name, vals) in [("R", &t.range[..]), ("L", &t.light[..])] {
            if vals.is_empty() {
                continue;
            }
            truth.push(Span::styled(format!("{name} "), dim));
            for v in vals {
                truth.push(Span::styled(format!("{v:4.2} "), dim));
            }
        }
        lines.push(Line::from(truth));
        lines
    }

    fn draw_weights(&self, frame: &mut Frame<'_>, area: Rect) {
        let w = &self.weights;
        let title = if self.board.is_none() {
            panel_title(&["weights: none (manual driving)"], area.width)
        } else {
            let blocks = format!("{} blocks", w.blocks().len());
            let max = format!("max|w| {:.2}", w.max_abs());
            let scale = if self.hinton_per_block {
                "per block"
            } else {
                "one scale"
            };
            panel_title(&["weights", &blocks, &max, scale], area.width)
        };
        let block = Block::bordered().title(title);
        let inner = block.inner(area);
        frame.render_widget(block, area);
        frame.render_widget(
            HintonPanel {
                weights: w,
                per_block: self.hinton_per_block,
            },
            inner,
        );
    }

    fn draw_status(&self, frame: &mut Frame<'_>, area: Rect) {
        let state = match (self.mode, self.paused, self.sim.is_done()) {
            (_, _, true) => {
                Span::styled(" DONE ", Style::default().fg(Color::Black).bg(Color::Green))
            }
            (Mode::Manual, _, _) => Span::styled(
                " MANUAL ",
                Style::default().fg(Color::Black).bg(Color::Cyan),
            ),
            (_, true, _) => Span::styled(
                " PAUSED ",
                Style::default().fg(Color::Black).bg(Color::Yellow),
            ),
            _ => Span::styled(" RUN ", Style::default().fg(Color::Black).bg(Color::Green)),
        };
        let mut spans = vec![
            state,
            Span::raw(format!(
                " {} │ {} over {} │ seed {} │ ",
                self.speed_label(),
                self.controller_name,
                self.transport_name(),
                self.opts.seed
            )),
        ];
        if self.recording() {
            spans.push(Span::styled(
                format!(" ● REC {} ", self.memory_footprint().recorded_frames),
                Style::default().fg(Color::White).bg(Color::Red),
            ));
            spans.push(Span::raw(" "));
        }
        let used: usize = spans.iter().map(|s| s.content.chars().count()).sum();
        let room = usize::from(area.width).saturating_sub(used);
        if let Some(e) = &self.error {
            spans.push(Span::styled(
                cut_to(&format!("error: {e}"), room),
                Style::default().fg(Color::Red).add_modifier(Modifier::BOLD),
            ));
        } else {
            spans.push(Span::raw(cut_to(&self.message, room)));
        }
        frame.render_widget(Paragraph::new(Line::from(spans)), area);
    }
}

fn line(ctx: &mut Context<'_>, a: V2, b: V2, color: Color) {
    ctx.draw(&CLine {
        x1: a.x,
        y1: a.y,
        x2: b.x,
        y2: b.y,
        color,
    });
}

fn signal_span(v: i8) -> Span<'static> {
    match v.signum() {
        1 => Span::styled("+1", Style::default().fg(Color::Green)),
        -1 => Span::styled("−1", Style::default().fg(Color::Red)),
        _ => Span::styled(" 0", Style::default().fg(Color::DarkGray)),
    }
}

fn value_lines(
    lines: &mut Vec<Line<'_>>,
    name: &'static str,
    vals: &[f32],
    width: usize,
    c: Color,
) {
    let per_line = (width.saturating_sub(7) / 5).max(1);
    let mut first = true;
    for chunk in vals.chunks(per_line) {
        let head = if first { name } else { "" };
        first = false;
        let mut spans = vec![Span::styled(
            format!("{head:<7}"),
            Style::default().fg(Color::DarkGray),
        )];
        for v in chunk {
            let style = if *v > 0.0 && (*v < 1.0 || name == "light") {
                Style::default().fg(c)
            } else {
                Style::default().fg(Color::Gray)
            };
            spans.push(Span::styled(format!("{v:4.2} "), style));
        }
        lines.push(Line::from(spans));
    }
    if vals.is_empty() {
        lines.push(Line::from(vec![
            Span::styled(format!("{name:<7}"), Style::default().fg(Color::DarkGray)),
            Span::styled("–", Style::default().fg(Color::DarkGray)),
        ]));
    }
}

/// The name of motor code `m` for a robot of `kind` (`N`, `straight`, `fwd`, …).
pub fn motor_name(kind: RobotKind, m: u8) -> &'static str {
    use crate::world::robot as r;
    match kind {
        RobotKind::Absolute => match m & 7 {
            r::NORTH => "N",
            r::SOUTH => "S",
            r::EAST => "E",
            r::WEST => "W",
            r::NORTH_EAST => "NE",
            r::SOUTH_WEST => "SW",
            r::SOUTH_EAST => "SE",
            _ => "NW",
        },
        RobotKind::Relative => match m & 3 {
            r::STRAIGHT => "straight",
            r::REVERSE => "reverse",
            r::TURN_LEFT => "turn left",
            _ => "turn right",
        },
        RobotKind::Track => {
            if m & 1 == r::FORWARD {
                "forward"
            } else {
                "backward"
            }
        }
    }
}

/// `s` cut to `room` cells, ending in `...` when cut.
fn cut_to(s: &str, room: usize) -> String {
    if s.chars().count() <= room {
        return s.to_string();
    }
    let head: String = s.chars().take(room.saturating_sub(3)).collect();
    format!("{head}...").chars().take(room).collect()
}

/// A panel title: `parts` joined by ` · `, padded by a space each side, fitted to a
/// bordered panel `width` cells wide with at least one border cell left before the
/// corner: trailing parts that do not fit are left out, then the first part is cut
/// and ends in `...`.
pub fn panel_title(parts: &[&str], width: u16) -> String {
    panel_title_sep(parts, " · ", width)
}

/// [`panel_title`] with the parts joined by `sep`.
pub fn panel_title_sep(parts: &[&str], sep: &str, width: u16) -> String {
    let room = usize::from(width).saturating_sub(3);
    let wrap = |n: usize| format!(" {} ", parts[..n].join(sep));
    for n in (1..=parts.len()).rev() {
        let t = wrap(n);
        if t.chars().count() <= room {
            return t;
        }
    }
    let Some(first) = parts.first() else {
        return String::new();
    };
    if room < 5 {
        return String::new();
    }
    let head: String = first.chars().take(room - 5).collect();
    format!(" {head}... ")
}

fn draw_too_small(frame: &mut Frame<'_>, area: Rect) {
    let msg = too_small_message(area.width, area.height);
    let lines = vec![
        Line::from(Span::styled(
            msg,
            Style::default()
                .fg(Color::Yellow)
                .add_modifier(Modifier::BOLD),
        )),
        Line::from("enlarge the window, or press q to quit"),
    ];
    let y = area.height / 2;
    let a = Rect::new(
        area.x,
        area.y + y.saturating_sub(1),
        area.width,
        2.min(area.height),
    );
    frame.render_widget(
        Paragraph::new(lines)
            .alignment(Alignment::Center)
            .wrap(Wrap { trim: true }),
        a,
    );
}

/// `"terminal too small: 80×24, need 100×30"`.
pub fn too_small_message(w: u16, h: u16) -> String {
    format!("terminal too small: {w}×{h}, need {MIN_WIDTH}×{MIN_HEIGHT}")
}
