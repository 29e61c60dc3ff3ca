//! Line charts: one colour per series, each with a solid and an optional dashed line,
//! a legend right of the plot (below it on narrow pictures); [`curves_with_bars`] adds
//! a vertical bar (a spread: s.d., a range) at points of each series.

use super::axes::{Frame, Ticks};
use super::{AXIS, NARROW, PAD, color, header, legend};
use crate::draw::{Anchor, Canvas, Color, Pt, Rect, Style, Transform};

/// One series: a legend label, a solid line and a dashed line (either may be empty).
#[derive(Clone, Debug, PartialEq)]
pub struct Curve {
    /// Legend text.
    pub label: String,
    /// Points of the solid line, in x order.
    pub solid: Vec<Pt>,
    /// Points of the dashed line, in x order.
    pub dashed: Vec<Pt>,
}

/// A line chart.
#[derive(Clone, Debug, PartialEq)]
pub struct Curves {
    /// First title line.
    pub title: String,
    /// Second title line.
    pub subtitle: String,
    /// Label of the x axis.
    pub x_label: String,
    /// Label of the y axis.
    pub y_label: String,
    /// Data x range shown.
    pub x: (f64, f64),
    /// Data y range shown.
    pub y: (f64, f64),
    /// The series.
    pub curves: Vec<Curve>,
    /// Picture size in pixels.
    pub size: (u32, u32),
}

/// Legend rows start this far below the area's top.
const LEGEND_ROW: f64 = 24.0;

/// Vertical bars of one series: `(x, low, high)` in data units, drawn in its colour
/// with short caps.
pub type Bars = Vec<(f64, f64, f64)>;

/// Draw the chart.
pub fn curves(p: &Curves) -> Canvas {
    draw(p, &[], Ticks::about(8))
}

/// Draw the chart with `bars[i]` on series `i` (series without bars: none), the x
/// axis ticked in steps of at least `x_min_step` (1 for whole laps).
pub fn curves_with_bars(p: &Curves, bars: &[Bars], x_min_step: f64) -> Canvas {
    let x_ticks = Ticks {
        n: 8,
        min_step: x_min_step,
    };
    draw(p, bars, x_ticks)
}

fn draw(p: &Curves, bars: &[Bars], x_ticks: Ticks) -> Canvas {
    let (width, height) = (f64::from(p.size.0), f64::from(p.size.1));
    let mut c = Canvas::new(p.size.0, p.size.1);
    let title = [
        (p.title.as_str(), Color::BLACK),
        (p.subtitle.as_str(), AXIS),
    ];
    let below_title = header(&mut c, &title, Anchor::Start, 22.0);
    let top = 70.0f64.max(below_title + 25.0);
    let narrow = width < NARROW;
    let right = if narrow { PAD + 16.0 } else { 260.0 };
    let legend_h = if narrow {
        18.0 * p.curves.len() as f64
    } else {
        0.0
    };
    let bottom = 90.0 + legend_h;
    let mut fr = Frame {
        area: Rect::new(
            70.0,
            top,
            width - 70.0 - right,
            (height - top - bottom).max(1.0),
        ),
        x: p.x,
        y: p.y,
    };
    let y_ticks = Ticks::about(6);
    let left = 70.0f64.max(fr.y_label_room(y_ticks));
    fr.area.x = left;
    fr.area.w = (width - left - right).max(1.0);
    fr.keep_x_labels_inside(x_ticks, width);
    fr.axes(
        &mut c,
        y_ticks,
        Some(x_ticks),
        (&p.x_label, &p.y_label),
        (40.0, 14.0),
    );
    c.set_transform(fr.transform());
    for (i, cv) in p.curves.iter().enumerate() {
        let col = color(i);
        c.polyline(&cv.solid, &Style::stroke(col, 2.5));
        c.polyline(&cv.dashed, &Style::stroke(col, 2.0).dashed(6.0, 4.0));
        if cv.solid.len() == 1 {
            c.circle_px(cv.solid[0], 3.0, &Style::fill(col));
        }
        let cap = 0.01 * (p.x.1 - p.x.0).abs();
        for &(x, lo, hi) in bars.get(i).map_or(&[][..], Vec::as_slice) {
            let st = Style::stroke(col, 1.5);
            c.line((x, lo), (x, hi), &st);
            c.line((x - cap, lo), (x + cap, lo), &st);
            c.line((x - cap, hi), (x + cap, hi), &st);
        }
    }
    c.set_transform(Transform::identity());
    let (x, y0, row) = if narrow {
        (PAD + 4.0, fr.area.bottom() + 62.0, 18.0)
    } else {
        (width - right + 16.0, top + 10.0, LEGEND_ROW)
    };
    let entries: Vec<(&str, Color, f32)> = p
        .curves
        .iter()
        .enumerate()
        .map(|(i, cv)| (cv.label.as_str(), color(i), 3.0))
        .collect();
    legend(&mut c, &entries, (x, y0), row);
    c
}
