//! Line charts of score against delay, one line per series (γ or net), like the
//! thesis' figs. 27 and 29: score from −1 to 1, chance (0) as a dashed line, an
//! optional vertical marker.

use super::axes::{Frame, Ticks};
use super::{AXIS, NARROW, PAD, color, header, legend, one_line};
use crate::draw::{Anchor, Canvas, Color, Rect, Style, Transform};

/// One line of a chart.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    /// Legend text.
    pub label: String,
    /// `(x, y)` points, in x order.
    pub points: Vec<(f64, f64)>,
    /// Draw it thicker (the highlighted series).
    pub bold: bool,
}

/// The default picture size.
pub const SIZE: (u32, u32) = (900, 560);

/// A score chart at the default [`SIZE`] ([`score_chart_sized`]).
pub fn score_chart(
    title: &str,
    x_label: &str,
    series: &[Series],
    mark_x: Option<(f64, &str)>,
) -> Canvas {
    score_chart_sized(SIZE, title, x_label, series, mark_x)
}

/// A score chart of `size` pixels: `title`, x axis `x_label` over the points' x range,
/// y from −1 to 1, a dashed line at chance (0), an optional vertical marker at
/// `mark_x` (e.g. the training delay of study 2) with its label, the legend right of
/// the plot (under it on narrow pictures).
pub fn score_chart_sized(
    size: (u32, u32),
    title: &str,
    x_label: &str,
    series: &[Series],
    mark_x: Option<(f64, &str)>,
) -> Canvas {
    let (w, h) = (f64::from(size.0), f64::from(size.1));
    let mut c = Canvas::new(size.0, size.1);
    let below_title = header(&mut c, &[(title, AXIS)], Anchor::Middle, 24.0);
    let narrow = w < NARROW;
    let right = if narrow { PAD + 16.0 } else { 200.0 };
    let bottom = 70.0
        + if narrow {
            18.0 * series.len() as f64
        } else {
            0.0
        };
    let top = 60.0f64.max(below_title + 25.0);
    let y_ticks = Ticks::about(6);
    let mut fr = Frame {
        area: Rect::new(70.0, top, w - 70.0 - right, (h - top - bottom).max(1.0)),
        x: x_range(series),
        y: (-1.05, 1.05),
    };
    let left = 70.0f64.max(fr.y_label_room(y_ticks));
    fr.area.x = left;
    fr.area.w = (w - left - right).max(1.0);
    let x_ticks = Ticks {
        n: 10,
        min_step: 1.0,
    };
    fr.keep_x_labels_inside(x_ticks, w);
    let labels = (x_label, "score = 2 x fraction correct - 1");
    fr.axes(&mut c, y_ticks, Some(x_ticks), labels, (40.0, 14.0));
    chance_and_mark(&mut c, &fr, mark_x);
    c.set_transform(fr.transform());
    let width = |s: &Series| if s.bold { 3.5 } else { 2.0 };
    for (i, s) in series.iter().enumerate() {
        c.polyline(&s.points, &Style::stroke(color(i), width(s)));
        for p in &s.points {
            c.circle_px(*p, 3.5, &Style::fill(color(i)));
        }
    }
    let entries: Vec<(&str, Color, f32)> = series
        .iter()
        .enumerate()
        .map(|(i, s)| (s.label.as_str(), color(i), width(s)))
        .collect();
    let at = if narrow {
        (PAD + 4.0, fr.area.bottom() + 62.0)
    } else {
        (fr.area.right() + 20.0, top + 10.0)
    };
    legend(&mut c, &entries, at, if narrow { 18.0 } else { 24.0 });
    c
}

/// The x range of the points (at least 1 wide; 0..1 without points).
fn x_range(series: &[Series]) -> (f64, f64) {
    let xs = series.iter().flat_map(|s| s.points.iter().map(|p| p.0));
    let (mut x0, mut x1) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
        (a.min(x), b.max(x))
    });
    if !x0.is_finite() || !x1.is_finite() {
        (x0, x1) = (0.0, 1.0);
    }
    if x1 - x0 < 1.0 {
        x0 -= 0.5;
        x1 += 0.5;
    }
    (x0, x1)
}

/// The dashed chance line with its label inside the area's right end, and the marker
/// line with its label (inside the area, on whichever side of the line has room).
fn chance_and_mark(c: &mut Canvas, fr: &Frame, mark_x: Option<(f64, &str)>) {
    c.set_transform(Transform::identity());
    let a = fr.area;
    let (l, p0) = fr.px(fr.x.0, 0.0);
    let (r, _) = fr.px(fr.x.1, 0.0);
    let st = Style::stroke(Color::rgb(120, 120, 120), 1.5).dashed(6.0, 4.0);
    c.line((l, p0), (r, p0), &st);
    let t = one_line("chance", a.w - 8.0, 12.0);
    c.text_layout((r - 4.0, p0 - 10.0), &t, AXIS, Anchor::End);
    if let Some((mx, label)) = mark_x {
        let red = Color::rgb(200, 60, 60);
        let (mxp, top_p) = fr.px(mx, fr.y.1);
        let (_, bot_p) = fr.px(mx, fr.y.0);
        c.line(
            (mxp, top_p),
            (mxp, bot_p),
            &Style::stroke(red, 1.0).dashed(3.0, 3.0),
        );
        let room_right = a.right() - mxp - 6.0;
        let room_left = mxp - a.x - 6.0;
        let (x, anchor, room) = if room_right >= room_left {
            (mxp + 4.0, Anchor::Start, room_right)
        } else {
            (mxp - 4.0, Anchor::End, room_left)
        };
        c.text_layout((x, top_p + 14.0), &one_line(label, room, 12.0), red, anchor);
    }
}
