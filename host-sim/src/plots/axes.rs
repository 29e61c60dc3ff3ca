//! A plot's frame: the data → pixel mapping of its area, grid, ticks fitted to the room
//! their labels need, axis lines and axis labels.

use super::{AXIS, GRID, PAD, TEXT, fmt_tick, nice_step, one_line};
use crate::draw::layout::{text_height, text_width};
use crate::draw::{Anchor, Canvas, Rect, Style, Transform};

/// Ticks wanted on an axis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ticks {
    /// About this many ticks (fewer when their labels would not fit).
    pub n: usize,
    /// The step is at least this (e.g. 1 for whole delays).
    pub min_step: f64,
}

impl Ticks {
    /// About `n` ticks, any step.
    pub const fn about(n: usize) -> Ticks {
        Ticks { n, min_step: 0.0 }
    }
}

/// Plot frame: area in pixels and the data ranges it shows.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frame {
    /// The plot area in pixels.
    pub area: Rect,
    /// Data x range shown.
    pub x: (f64, f64),
    /// Data y range shown.
    pub y: (f64, f64),
}

impl Frame {
    /// Data → pixel transform (y up).
    pub fn transform(&self) -> Transform {
        let a = self.area;
        Transform::stretch(
            (self.x.0, self.y.0),
            (self.x.1, self.y.1),
            (a.x, a.y, a.w, a.h),
            true,
        )
    }

    /// A data point in pixels.
    pub fn px(&self, x: f64, y: f64) -> (f64, f64) {
        let (a, b) = self.transform().apply((x, y));
        (f64::from(a), f64::from(b))
    }

    /// The y ticks `(value, label)` that fit the area's height.
    pub fn y_ticks(&self, t: Ticks) -> Vec<(f64, String)> {
        let fit = (self.area.h / (text_height(TEXT) + 6.0)).floor().max(2.0) as usize;
        ticks(self.y, t.n.min(fit), t.min_step)
    }

    /// The x ticks `(value, label)` whose labels fit side by side in the area's width.
    pub fn x_ticks(&self, t: Ticks) -> Vec<(f64, String)> {
        let mut n = t.n.max(1);
        loop {
            let ts = ticks(self.x, n, t.min_step);
            let widest = ts
                .iter()
                .map(|(_, l)| text_width(l, TEXT))
                .fold(0.0, f64::max);
            let per = self.area.w / (self.x.1 - self.x.0).max(1e-300);
            let gap = ts
                .windows(2)
                .map(|w| (w[1].0 - w[0].0) * per)
                .fold(f64::INFINITY, f64::min);
            if n == 1 || gap >= widest + 8.0 {
                return ts;
            }
            n -= 1;
        }
    }

    /// Narrow the area until the x tick labels' ends stay [`PAD`] inside a canvas
    /// `width` pixels wide.
    pub fn keep_x_labels_inside(&mut self, t: Ticks, width: f64) {
        for _ in 0..3 {
            let over = self
                .x_ticks(t)
                .iter()
                .map(|(v, l)| self.px(*v, self.y.0).0 + text_width(l, TEXT) / 2.0)
                .fold(0.0, f64::max)
                - (width - PAD);
            if over <= 0.0 {
                return;
            }
            self.area.w = (self.area.w - over.ceil()).max(1.0);
        }
    }

    /// Room the y tick labels need left of the area (label width and a gap).
    pub fn y_label_room(&self, t: Ticks) -> f64 {
        let w = self
            .y_ticks(t)
            .iter()
            .map(|(_, l)| text_width(l, TEXT))
            .fold(0.0, f64::max);
        w + 6.0 + PAD
    }

    /// Grid, y ticks with labels, axis lines, x ticks when given, the x label centred
    /// below (`x_label_dy` pixels under the area) and the y label above the area's
    /// top-left corner (`y_label_dy` pixels above it). Declares the area as a frame.
    pub fn axes(
        &self,
        c: &mut Canvas,
        y: Ticks,
        x: Option<Ticks>,
        labels: (&str, &str),
        dy: (f64, f64),
    ) {
        let (x_label, y_label) = labels;
        let a = self.area;
        c.set_transform(Transform::identity());
        c.add_frame(a);
        for (v, label) in self.y_ticks(y) {
            let (_, py) = self.px(self.x.0, v);
            c.line((a.x, py), (a.right(), py), &Style::stroke(GRID, 1.0));
            c.text((a.x - 6.0, py), &label, TEXT, AXIS, Anchor::End);
        }
        if let Some(xt) = x {
            for (v, label) in self.x_ticks(xt) {
                let (px, _) = self.px(v, self.y.0);
                let b = a.bottom();
                c.line((px, b), (px, b + 5.0), &Style::stroke(AXIS, 1.0));
                c.text((px, b + 16.0), &label, TEXT, AXIS, Anchor::Middle);
            }
        }
        c.polyline(
            &[(a.x, a.y), (a.x, a.bottom()), (a.right(), a.bottom())],
            &Style::stroke(AXIS, 1.5),
        );
        let width = f64::from(c.width());
        if !x_label.is_empty() {
            let t = one_line(x_label, width - 2.0 * PAD, TEXT);
            let half = t.width() / 2.0;
            let cx = (a.x + a.w / 2.0).clamp(PAD + half, width - PAD - half);
            c.text_layout((cx, a.bottom() + dy.0), &t, AXIS, Anchor::Middle);
        }
        if !y_label.is_empty() {
            let t = one_line(y_label, width - a.x - PAD, TEXT);
            c.text_layout((a.x, a.y - dy.1), &t, AXIS, Anchor::Start);
        }
    }
}

/// Ticks over `range` at a nice step for about `n` ticks (at least `min_step`).
fn ticks(range: (f64, f64), n: usize, min_step: f64) -> Vec<(f64, String)> {
    let step = nice_step(range.1 - range.0, n).max(min_step);
    let mut out = Vec::new();
    let mut v = (range.0 / step).ceil() * step;
    while v <= range.1 + 1e-9 {
        out.push((v, fmt_tick(v, step)));
        v += step;
    }
    out
}
