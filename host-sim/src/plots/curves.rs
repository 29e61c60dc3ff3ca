//! Line charts: one colour per series, each with a solid and an optional dashed line,
//! a legend right of the plot (below it on narrow pictures).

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

/// Draw the chart.
pub fn curves(p: &Curves) -> Canvas {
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
    fr.keep_x_labels_inside(Ticks::about(8), width);
    fr.axes(
        &mut c,
        y_ticks,
        Some(Ticks::about(8)),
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
