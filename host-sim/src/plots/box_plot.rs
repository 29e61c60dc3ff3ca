//! A box plot of one value per group: box from the first to the third quartile, the
//! median as a bar, whiskers to the furthest value within 1.5 IQR (Tukey), values
//! beyond as open circles, every value as a small dot, an optional marker per group
//! (a red diamond), an optional reference line (dashed green), a label and sub-label
//! under each box and an optional note above it.

use super::axes::{Frame, Ticks};
use super::{AXIS, PAD, TEXT, color, header, one_line};
use crate::draw::{Anchor, Canvas, Color, Rect, Style, Transform};

/// One box.
#[derive(Clone, Debug, PartialEq)]
pub struct Group {
    /// Name under the box.
    pub label: String,
    /// Second line under the box.
    pub sublabel: String,
    /// The values.
    pub values: Vec<f64>,
    /// First quartile, median, third quartile of `values` (none: no box).
    pub quartiles: Option<[f64; 3]>,
    /// A marker value (red diamond).
    pub marker: Option<f64>,
    /// A note above the box (red).
    pub note: Option<String>,
}

/// A box plot.
#[derive(Clone, Debug, PartialEq)]
pub struct BoxPlot {
    /// First title line.
    pub title: String,
    /// Second title line.
    pub subtitle: String,
    /// Label of the value axis.
    pub y_label: String,
    /// The boxes, left to right.
    pub groups: Vec<Group>,
    /// A reference value drawn across (dashed green).
    pub reference: Option<f64>,
    /// Used as the top of the value axis when no value, marker or reference is above 0.
    pub fallback_max: f64,
    /// Picture size in pixels.
    pub size: (u32, u32),
}

impl BoxPlot {
    /// The default width for `n` groups: 150 px per box, at least 860.
    pub fn default_width(n: usize) -> u32 {
        (110.0 + 150.0 * n.max(1) as f64).max(860.0) as u32
    }

    fn y_max(&self) -> f64 {
        let mut m = 0.0f64;
        for g in &self.groups {
            m = g.values.iter().copied().fold(m, f64::max);
            m = m.max(g.marker.unwrap_or(0.0));
        }
        m = m.max(self.reference.unwrap_or(0.0));
        if m <= 0.0 {
            m = self.fallback_max.max(1.0);
        }
        m * 1.08
    }
}

const Y_TICKS: Ticks = Ticks::about(6);

/// Draw the box plot.
pub fn box_plot(p: &BoxPlot) -> Canvas {
    let (width, height) = (f64::from(p.size.0), f64::from(p.size.1));
    let mut c = Canvas::new(p.size.0, p.size.1);
    let n = p.groups.len().max(1);
    let title = [
        (p.title.as_str(), Color::BLACK),
        (p.subtitle.as_str(), AXIS),
    ];
    let below_title = header(&mut c, &title, Anchor::Middle, 22.0);
    let notes = p.groups.iter().any(|g| g.note.is_some());
    let notes_h = if notes { 18.0 } else { 0.0 };
    let top = 70.0f64.max(below_title + 25.0 + notes_h);
    let mut fr = Frame {
        area: Rect::new(80.0, top, width - 110.0, height - top - 110.0),
        x: (0.0, n as f64),
        y: (0.0, p.y_max()),
    };
    let left = 80.0f64.max(fr.y_label_room(Y_TICKS));
    fr.area = Rect::new(left, top, (width - left - 30.0).max(1.0), fr.area.h);
    fr.axes(
        &mut c,
        Y_TICKS,
        None,
        ("", &p.y_label),
        (40.0, 14.0 + notes_h),
    );
    c.set_transform(fr.transform());
    if let Some(o) = p.reference {
        let st = Style::stroke(Color::rgb(20, 150, 60), 1.5).dashed(6.0, 4.0);
        c.line((0.0, o), (n as f64, o), &st);
    }
    for (i, g) in p.groups.iter().enumerate() {
        draw_box(&mut c, &fr, i, g);
        draw_marker(&mut c, &fr, i, g);
        draw_labels(&mut c, &fr, i, g);
    }
    c
}

fn draw_box(c: &mut Canvas, fr: &Frame, i: usize, g: &Group) {
    c.set_transform(fr.transform());
    let col = color(i);
    let cx = i as f64 + 0.5;
    let hw = 0.22;
    let Some([q1, q2, q3]) = g.quartiles else {
        return;
    };
    let iqr = q3 - q1;
    let (lo_fence, hi_fence) = (q1 - 1.5 * iqr, q3 + 1.5 * iqr);
    let xs = &g.values;
    let lo = xs
        .iter()
        .copied()
        .filter(|&x| x >= lo_fence)
        .fold(f64::INFINITY, f64::min);
    let hi = xs
        .iter()
        .copied()
        .filter(|&x| x <= hi_fence)
        .fold(f64::NEG_INFINITY, f64::max);
    let fill = Color::rgba(col.r, col.g, col.b, 70);
    c.rect(
        (cx - hw, q1),
        (cx + hw, q3),
        &Style::fill_stroke(fill, col, 2.0),
    );
    c.line((cx - hw, q2), (cx + hw, q2), &Style::stroke(col, 3.0));
    for (end, from) in [(lo, q1), (hi, q3)] {
        if end.is_finite() {
            c.line((cx, from), (cx, end), &Style::stroke(col, 1.5));
            c.line(
                (cx - hw / 2.0, end),
                (cx + hw / 2.0, end),
                &Style::stroke(col, 1.5),
            );
        }
    }
    for (k, &x) in xs.iter().enumerate() {
        let jitter = ((k % 5) as f64 - 2.0) * 0.03;
        if x < lo_fence || x > hi_fence {
            c.circle_px((cx + jitter, x), 4.0, &Style::stroke(col, 1.5));
        } else {
            c.circle_px((cx + hw + 0.06 + jitter.abs(), x), 2.0, &Style::fill(col));
        }
    }
}

fn draw_marker(c: &mut Canvas, fr: &Frame, i: usize, g: &Group) {
    let Some(m) = g.marker else { return };
    let (px, py) = fr.px(i as f64 + 0.5, m);
    c.set_transform(Transform::identity());
    let diamond = [
        (px, py - 6.0),
        (px + 6.0, py),
        (px, py + 6.0),
        (px - 6.0, py),
    ];
    let st = Style::fill_stroke(Color::rgb(220, 30, 30), Color::rgb(120, 0, 0), 1.0);
    c.polygon(&diamond, &st);
}

/// Label and sub-label under the box, the note above the area, each fitted into the
/// box's slot.
fn draw_labels(c: &mut Canvas, fr: &Frame, i: usize, g: &Group) {
    c.set_transform(Transform::identity());
    let (px, _) = fr.px(i as f64 + 0.5, 0.0);
    let slot = (fr.area.w / fr.x.1.max(1.0) - 6.0).min(f64::from(c.width()) - 2.0 * PAD);
    let base = fr.area.bottom();
    c.text_layout(
        (px, base + 18.0),
        &one_line(&g.label, slot, TEXT),
        Color::BLACK,
        Anchor::Middle,
    );
    c.text_layout(
        (px, base + 36.0),
        &one_line(&g.sublabel, slot, TEXT),
        AXIS,
        Anchor::Middle,
    );
    if let Some(note) = &g.note {
        let t = one_line(note, slot, TEXT);
        c.text_layout(
            (px, fr.area.y - 11.0),
            &t,
            Color::rgb(200, 30, 30),
            Anchor::Middle,
        );
    }
}
