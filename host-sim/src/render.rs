//! Pictures of a world: walls, the building (solid polygons), low obstacles (bump-only,
//! hatched outline), numbered lights (lit one highlighted, extinguished ones grey), the
//! robot with its heading and sensor beams (range beams to their hit points, light
//! rays to the lit light, bump strips red when touching), and a trajectory.
//!
//! `host-sim render --world NAME|FILE [--trace TRACE.csv] --out FILE.png|FILE.svg`.

use crate::draw::{Anchor, Canvas, Color, Pt, Style, TextLayout, Transform, layout};
use crate::world::cli::CliError;
use crate::world::lights::touches;
use crate::world::{SensorKind, Shape, Sim, Task, Trace, V2, World};

/// What to draw.
#[derive(Clone, Debug, PartialEq)]
pub struct RenderOptions {
    /// Picture width in pixels (height follows the arena's aspect).
    pub width_px: u32,
    /// Draw range beams and light rays.
    pub beams: bool,
    /// Draw the title line and legend.
    pub labels: bool,
    /// Draw the reference-optimum path (sequence worlds; computes it if needed).
    pub optimum: bool,
    /// A caption under the legend (wrapped into the width).
    pub caption: Option<String>,
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions {
            width_px: 1000,
            beams: true,
            labels: true,
            optimum: false,
            caption: None,
        }
    }
}

/// `host-sim render`.
#[derive(clap::Args, Debug, Clone)]
pub struct RenderArgs {
    /// A built-in world name or a world file.
    #[arg(long)]
    pub world: String,
    /// A trajectory (CSV `tick,x,y,heading`) to draw; the robot is drawn at its end.
    #[arg(long)]
    pub trace: Option<String>,
    /// Output file: `.png` or `.svg`.
    #[arg(long)]
    pub out: String,
    /// Width in pixels.
    #[arg(long, default_value_t = 1000)]
    pub width: u32,
    /// Leave out range beams and light rays.
    #[arg(long)]
    pub no_beams: bool,
    /// Also draw the reference-optimum path.
    #[arg(long)]
    pub optimum: bool,
}

/// Run `host-sim render`.
pub fn run_cli(args: &RenderArgs) -> Result<(), CliError> {
    let world = World::resolve(&args.world).map_err(|e| CliError(e.to_string()))?;
    let trace = match &args.trace {
        Some(t) => Some(Trace::load(t).map_err(|e| CliError(e.to_string()))?),
        None => None,
    };
    let out = std::path::Path::new(&args.out);
    let ext = out
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    if ext != "png" && ext != "svg" {
        return Err(CliError(format!(
            "--out {}: must end in .png or .svg",
            args.out
        )));
    }
    if args.width < 100 || args.width > 10_000 {
        return Err(CliError(format!(
            "--width {}: must be 100..=10000",
            args.width
        )));
    }
    let opts = RenderOptions {
        width_px: args.width,
        beams: !args.no_beams,
        labels: true,
        optimum: args.optimum,
        caption: None,
    };
    let canvas = render_world(&world, None, trace.as_ref(), &opts);
    canvas.save(out).map_err(|e| CliError(e.to_string()))?;
    println!("wrote {}", out.display());
    Ok(())
}

const FLOOR: Color = Color::rgb(250, 249, 244);
const WALL: Color = Color::rgb(40, 44, 52);
const BUILDING: Color = Color::rgb(96, 104, 118);
const LOW_FILL: Color = Color::rgb(226, 196, 140);
const LOW_EDGE: Color = Color::rgb(150, 110, 50);
const OPAQUE_EDGE: Color = Color::rgb(120, 60, 150);
const LIT: Color = Color::rgb(255, 200, 0);
const UNLIT: Color = Color::rgb(255, 255, 255);
const OUT: Color = Color::rgb(175, 175, 175);
const ROBOT: Color = Color::rgb(120, 170, 230);
const ROBOT_EDGE: Color = Color::rgb(20, 60, 130);
const BEAM: Color = Color::rgba(220, 40, 40, 200);
const RAY: Color = Color::rgba(230, 150, 0, 170);
const TRACK: Color = Color::rgba(30, 90, 200, 200);
const OPTIMUM: Color = Color::rgba(20, 150, 60, 200);

fn pt(v: V2) -> Pt {
    (v.x, v.y)
}

/// Draw a world. The robot is drawn at `sim`'s pose (with its lights), else at the end
/// of `trace` (lights replayed along it), else at the start pose.
pub fn render_world(
    world: &World,
    sim: Option<&Sim>,
    trace: Option<&Trace>,
    opts: &RenderOptions,
) -> Canvas {
    // the state to show
    let own;
    let sim = match sim {
        Some(s) => s,
        None => {
            own = sim_for_trace(world, trace);
            &own
        }
    };
    let w = opts.width_px.max(100) as f64;
    let labels = opts.labels.then(|| Labels::new(world, sim, trace, opts, w));
    let header = labels.as_ref().map_or(0.0, |l| l.header);
    let footer = labels.as_ref().map_or(0.0, |l| l.footer);
    let scale = (w - 2.0 * MARGIN) / world.size.x;
    let h = (world.size.y * scale + 2.0 * MARGIN + header + footer).ceil();
    let mut c = Canvas::new(w as u32, h as u32);
    c.set_background(Color::rgb(255, 255, 255));
    let t = Transform::fit(
        (0.0, 0.0),
        (world.size.x, world.size.y),
        (0.0, header, w, h - header - footer),
        MARGIN,
        true,
    );
    c.set_transform(t);
    draw_objects(&mut c, world);
    draw_paths(&mut c, world, trace, opts);
    draw_lights(&mut c, world, sim, w);
    draw_robot(&mut c, world, sim, opts);
    if let Some(l) = labels {
        l.draw(&mut c);
    }
    c
}

/// Blank border around the arena, pixels.
const MARGIN: f64 = 14.0;

/// Floor, objects (low ones first, then solids, then walls) and the enclosure.
fn draw_objects(c: &mut Canvas, world: &World) {
    c.rect(
        (0.0, 0.0),
        (world.size.x, world.size.y),
        &Style::fill(FLOOR),
    );
    for o in &world.objects {
        if let (Some(out), false) = (o.outline(), o.flags.range) {
            let pts: Vec<Pt> = out.iter().map(|&v| pt(v)).collect();
            let style = if o.flags.bump {
                Style::fill_stroke(LOW_FILL, LOW_EDGE, 1.5).dashed(5.0, 3.0)
            } else {
                Style::stroke(OPAQUE_EDGE, 1.5).dashed(3.0, 3.0)
            };
            c.polygon(&pts, &style);
        }
    }
    for o in &world.objects {
        match &o.shape {
            Shape::Wall { a, b } => {
                let col = if o.flags.range { WALL } else { LOW_EDGE };
                let mut st = Style::stroke(col, 3.0);
                if !o.flags.bump {
                    st = st.dashed(4.0, 3.0);
                }
                c.line(pt(*a), pt(*b), &st);
            }
            _ if o.flags.range => {
                let pts: Vec<Pt> = o
                    .outline()
                    .unwrap_or_default()
                    .iter()
                    .map(|&v| pt(v))
                    .collect();
                let fill = if o.flags.bump {
                    BUILDING
                } else {
                    Color::rgba(96, 104, 118, 80)
                };
                c.polygon(&pts, &Style::fill_stroke(fill, WALL, 2.0));
            }
            _ => {}
        }
        if o.flags.light
            && let Some(out) = o.outline()
        {
            let pts: Vec<Pt> = out.iter().map(|&v| pt(v)).collect();
            c.polygon(&pts, &Style::stroke(OPAQUE_EDGE, 2.0).dashed(2.0, 2.0));
        }
    }
    c.rect(
        (0.0, 0.0),
        (world.size.x, world.size.y),
        &Style::stroke(WALL, 4.0),
    );
}

/// The reference-optimum path (when asked for) and the trajectory.
fn draw_paths(c: &mut Canvas, world: &World, trace: Option<&Trace>, opts: &RenderOptions) {
    if opts.optimum
        && let Some(p) = world.optimal_path()
    {
        let mut s = Sim::new(world, 0);
        let mut pts = vec![pt(s.pose().pos())];
        for &m in &p.moves {
            s.step(m);
            pts.push(pt(s.pose().pos()));
        }
        c.polyline(&pts, &Style::stroke(OPTIMUM, 1.5).dashed(6.0, 4.0));
    }
    if let Some(tr) = trace
        && !tr.points.is_empty()
    {
        let pts: Vec<Pt> = tr.points.iter().map(|p| (p.pose.x, p.pose.y)).collect();
        c.polyline(&pts, &Style::stroke(TRACK, 1.5));
        c.circle_px(pts[0], 3.5, &Style::fill_stroke(Color::WHITE, TRACK, 1.5));
    }
}

/// Lights (lit, unlit, extinguished) with the order numbers of sequence worlds.
fn draw_lights(c: &mut Canvas, world: &World, sim: &Sim, w: f64) {
    let px = 1.0 / c.transform().scale(); // one pixel in world units
    let lr = world.constants.light_radius.max(2.0 * px);
    let touch = world.touch_distance();
    for (i, l) in world.lights.iter().enumerate() {
        let on = sim.light_on(i);
        let gone = world.task == Task::Sequence && i < sim.lights_extinguished();
        if on {
            c.circle(pt(l.pos), touch, &Style::fill(Color::rgba(255, 210, 0, 60)));
            c.circle(
                pt(l.pos),
                touch,
                &Style::stroke(Color::rgba(230, 160, 0, 200), 1.0).dashed(3.0, 3.0),
            );
        }
        let fill = if on {
            LIT
        } else if gone {
            OUT
        } else {
            UNLIT
        };
        c.circle(pt(l.pos), lr, &Style::fill_stroke(fill, WALL, 1.5));
        if world.task == Task::Sequence {
            let label = format!("{}", l.order);
            // up and right of the light, or towards the arena's inside near a wall
            let off = lr + 9.0 * px;
            let dx = if l.pos.x + 2.0 * off > world.size.x {
                -off
            } else {
                off
            };
            let dy = if l.pos.y + 2.0 * off > world.size.y {
                -off
            } else {
                off
            };
            c.text(
                (l.pos.x + dx, l.pos.y + dy),
                &label,
                label_size(w),
                if on { Color::rgb(170, 90, 0) } else { WALL },
                Anchor::Middle,
            );
        }
    }
}

/// Text size of a picture `w` pixels wide: the 5×7 font at scale 2 (14 px) on wide
/// pictures, scale 1 on narrow ones.
fn label_size(w: f64) -> f32 {
    if w >= 700.0 { 14.0 } else { 7.0 }
}

/// The robot: beams and rays (when asked for), body, sensors, heading.
fn draw_robot(c: &mut Canvas, world: &World, sim: &Sim, opts: &RenderOptions) {
    let pose = sim.pose();
    let p = pose.pos();
    let r = world.robot.radius;
    if opts.beams {
        for b in sim.light_rays() {
            let st = Style::stroke(RAY, 1.0).dashed(4.0, 3.0);
            c.line(pt(b.from), pt(b.to), &st);
        }
        for b in sim.range_beams() {
            c.line(pt(b.from), pt(b.to), &Style::stroke(BEAM, 1.2));
            if b.hit {
                c.circle_px(pt(b.to), 2.5, &Style::fill(BEAM));
            }
        }
    }
    c.circle(pt(p), r, &Style::fill_stroke(ROBOT, ROBOT_EDGE, 1.5));
    let readings = sim.clone().sense();
    let mut bump_i = 0;
    for (kind, q) in sim.sensor_points() {
        let (col, rad) = match kind {
            SensorKind::Bump => {
                let hit = readings.bump.get(bump_i).copied().unwrap_or(false);
                bump_i += 1;
                let col = if hit {
                    Color::rgb(230, 0, 0)
                } else {
                    Color::rgb(40, 40, 40)
                };
                (col, 2.5)
            }
            SensorKind::Range => (BEAM, 2.0),
            SensorKind::Light => (Color::rgb(240, 170, 0), 2.0),
        };
        c.circle_px(pt(q), rad, &Style::fill(col));
    }
    if world.robot.kind != crate::world::RobotKind::Absolute {
        let u = crate::world::geometry::unit_deg(pose.heading_deg);
        let st = Style::stroke(ROBOT_EDGE, 2.5);
        c.line(pt(p), pt(p + u * (r * 1.6)), &st);
    } else {
        // the absolute robot has no heading: mark north (its sensor frame) faintly
        let st = Style::stroke(ROBOT_EDGE, 1.0);
        c.line(pt(p), pt(p + V2::new(0.0, r * 0.9)), &st);
    }
}

/// The title (wrapped into the width), the legend (in rows that fit the width) and the
/// caption, laid out before the arena so the header and footer have their heights.
struct Labels {
    size: f32,
    title: TextLayout,
    legend: Vec<Vec<(Style, String)>>,
    caption: Option<TextLayout>,
    header: f64,
    footer: f64,
}

impl Labels {
    fn new(
        world: &World,
        sim: &Sim,
        trace: Option<&Trace>,
        opts: &RenderOptions,
        w: f64,
    ) -> Labels {
        let size = label_size(w);
        let room = w - 2.0 * MARGIN;
        let title = TextLayout::fit(&title_of(world, sim, trace, opts), room, size, 7.0, 3);
        let legend = legend_rows(legend_entries(world, trace, opts), size, room);
        let caption = opts
            .caption
            .as_deref()
            .map(|t| TextLayout::fit(t, room, size, 7.0, 2));
        let header =
            34.0f64.max(19.0 - layout::text_height(title.size) / 2.0 + title.height() + 8.0);
        let rows = legend.len().max(1) as f64;
        let cap_h = caption.as_ref().map_or(0.0, |c| c.height() + 6.0);
        let footer = 30.0 + (rows - 1.0) * Self::row_h(size) + cap_h;
        Labels {
            size,
            title,
            legend,
            caption,
            header,
            footer,
        }
    }

    fn swatch_h(size: f32) -> f64 {
        if size > 7.0 { 6.0 } else { 4.0 }
    }

    fn row_h(size: f32) -> f64 {
        2.0 * Self::swatch_h(size) + 8.0
    }

    fn draw(&self, c: &mut Canvas) {
        c.set_transform(Transform::identity());
        c.text_layout((MARGIN, 19.0), &self.title, WALL, Anchor::Start);
        let h = f64::from(c.height());
        let sw_h = Self::swatch_h(self.size);
        let mut y = h - self.footer + 13.0;
        for row in &self.legend {
            let mut x = MARGIN;
            for (sw, label) in row {
                c.rect((x, y - sw_h), (x + 2.5 * sw_h, y + sw_h), sw);
                c.text((x + 3.5 * sw_h, y), label, self.size, WALL, Anchor::Start);
                x += entry_width(label, self.size);
            }
            y += Self::row_h(self.size);
        }
        if let Some(cap) = &self.caption {
            let y = y - Self::row_h(self.size) + 13.0 + layout::text_height(cap.size) / 2.0;
            c.text_layout((MARGIN, y), cap, Color::BLACK, Anchor::Start);
        }
    }
}

/// The title line: world, size, robot; lights out and tick of sequence worlds.
fn title_of(world: &World, sim: &Sim, trace: Option<&Trace>, opts: &RenderOptions) -> String {
    let mut title = format!(
        "{}  {}x{}  {} robot",
        world.name,
        world.size.x,
        world.size.y,
        world.robot.kind.keyword()
    );
    if world.task == Task::Sequence {
        title.push_str(&format!(
            "  lights {}/{} out  tick {}",
            sim.lights_extinguished(),
            world.light_count(),
            trace
                .and_then(|t| t.points.last())
                .map(|p| p.tick)
                .unwrap_or(sim.tick())
        ));
        if opts.optimum
            && let Some(o) = world.optimal_ticks()
        {
            title.push_str(&format!("  optimum {o} ticks"));
        }
    }
    title
}

/// The legend's swatches and labels.
fn legend_entries(
    world: &World,
    trace: Option<&Trace>,
    opts: &RenderOptions,
) -> Vec<(Style, String)> {
    let mut out = vec![(
        Style::fill_stroke(BUILDING, WALL, 1.5),
        "building/wall: bump+range".to_string(),
    )];
    if world.objects.iter().any(|o| o.flags.bump && !o.flags.range) {
        let low = Style::fill_stroke(LOW_FILL, LOW_EDGE, 1.5);
        out.push((low, "low obstacle: bump".into()));
    }
    if !world.lights.is_empty() {
        let label = if world.task == Task::Sequence {
            "lit light"
        } else {
            "light"
        };
        out.push((Style::fill_stroke(LIT, WALL, 1.5), label.into()));
    }
    if trace.is_some() {
        out.push((Style::fill(TRACK), "trace".into()));
    }
    if opts.optimum {
        out.push((Style::fill(OPTIMUM), "optimum".into()));
    }
    out
}

/// Horizontal room a legend entry takes: swatch, gap, label, gap.
fn entry_width(label: &str, size: f32) -> f64 {
    let sw_h = Labels::swatch_h(size);
    5.0 * sw_h + Canvas::text_width(label, size) as f64 + 2.0 * sw_h
}

/// Legend entries in rows no wider than `room` (a label too wide alone is ellipsised).
fn legend_rows(entries: Vec<(Style, String)>, size: f32, room: f64) -> Vec<Vec<(Style, String)>> {
    let mut rows: Vec<Vec<(Style, String)>> = Vec::new();
    let mut x = 0.0;
    for (sw, label) in entries {
        let sw_h = Labels::swatch_h(size);
        let label = layout::ellipsise(&label, room - 3.5 * sw_h, size, false);
        // the last entry's trailing gap may hang over the edge
        let need = entry_width(&label, size) - 3.5 * sw_h;
        match rows.last_mut() {
            Some(row) if x + need <= room => row.push((sw, label.clone())),
            _ => {
                rows.push(vec![(sw, label.clone())]);
                x = 0.0;
            }
        }
        x += entry_width(&label, size);
    }
    rows
}

/// A simulator placed at the end of a trace, with the lights switched as the trace
/// passed them (sequence worlds).
fn sim_for_trace(world: &World, trace: Option<&Trace>) -> Sim {
    let mut sim = Sim::new(world, 0);
    let Some(tr) = trace else { return sim };
    let Some(last) = tr.points.last() else {
        return sim;
    };
    let mut st = sim.state();
    if world.task == Task::Sequence {
        let touch = world.touch_distance();
        let mut next = 0usize;
        for p in &tr.points {
            if let Some(l) = world.lights.get(next)
                && touches(p.pose.pos(), l.pos, touch)
            {
                next += 1;
            }
        }
        st.extinguished = next as u32;
        st.lights_on = if next < world.lights.len() {
            1u64 << next
        } else {
            0
        };
    }
    st.tick = last.tick;
    let heading = match world.robot.kind {
        crate::world::RobotKind::Relative => {
            let k = ((last.pose.heading_deg - world.robot.start.heading_deg) / 45.0).round() as i64;
            k.rem_euclid(8) as u8
        }
        _ => 0,
    };
    st.heading = heading;
    st.x_bits = last.pose.x.to_bits();
    st.y_bits = last.pose.y.to_bits();
    if sim.restore(st).is_err() {
        // the trace's last pose is not valid here (e.g. another world): show lights only
        let mut st2 = Sim::new(world, 0).state();
        st2.extinguished = st.extinguished;
        st2.lights_on = st.lights_on;
        st2.tick = st.tick;
        let _ = sim.restore(st2);
    }
    sim
}

/// Record a run as a trace (tick, pose per tick, starting with tick 0), stepping
/// `moves` from the start. Convenience for pictures and tests.
pub fn trace_of_moves(world: &World, moves: &[u8]) -> Trace {
    let mut sim = Sim::new(world, 0);
    let mut t = Trace::new();
    t.record(&sim);
    for &m in moves {
        sim.step(m);
        t.record(&sim);
    }
    t
}
