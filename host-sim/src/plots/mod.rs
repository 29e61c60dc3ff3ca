//! Plots from plain data — series, labels, titles — drawn with [`crate::draw`]. The one
//! home of plot layout: axes and their ticks ([`axes`]), the box plot ([`box_plot`]),
//! line charts with a legend ([`curves`]) and the score-by-delay chart ([`score`]).
//! Reports and studies build the data and call these; nothing here knows about them.
//!
//! Every text goes through [`crate::draw::TextLayout`]: titles and labels are wrapped
//! or shrunk (then ellipsised) into the room they have, and the room for titles and
//! axis labels is reserved before the plot area is laid out, so no text leaves the
//! picture or overlaps another ([`crate::draw::Canvas::layout_problems`]).

pub mod axes;
pub mod box_plot;
pub mod curves;
pub mod score;

use crate::draw::{Anchor, Canvas, Color, Pt, Style, TextLayout, Transform};

const PALETTE: [Color; 8] = [
    Color::rgb(31, 119, 180),
    Color::rgb(255, 127, 14),
    Color::rgb(44, 160, 44),
    Color::rgb(214, 39, 40),
    Color::rgb(148, 103, 189),
    Color::rgb(140, 86, 75),
    Color::rgb(227, 119, 194),
    Color::rgb(127, 127, 127),
];

/// Colour of axes, tick labels and secondary text.
pub const AXIS: Color = Color::rgb(60, 60, 60);
/// Colour of grid lines.
pub const GRID: Color = Color::rgb(225, 225, 225);
/// Size of plot text in pixels (the 5×7 font at scale 2).
pub const TEXT: f32 = 14.0;
/// The smallest size text is shrunk to before it is ellipsised (scale 1).
pub const MIN_TEXT: f32 = 7.0;
/// Pictures narrower than this (pixels) get their legend under the plot.
pub const NARROW: f64 = 640.0;
/// Blank border of a picture kept free of text, pixels.
pub const PAD: f64 = 8.0;

/// Colour of series `i`.
pub fn color(i: usize) -> Color {
    PALETTE[i % PALETTE.len()]
}

/// A "nice" tick step (1, 2 or 5 × 10^k) giving about `n` ticks over `span`.
pub fn nice_step(span: f64, n: usize) -> f64 {
    if span.is_nan() || span <= 0.0 || !span.is_finite() {
        return 1.0;
    }
    let raw = span / n.max(1) as f64;
    let mag = 10f64.powf(raw.log10().floor());
    let f = raw / mag;
    let m = if f <= 1.0 {
        1.0
    } else if f <= 2.0 {
        2.0
    } else if f <= 5.0 {
        5.0
    } else {
        10.0
    };
    m * mag
}

/// A tick value written with as many decimals as the step needs.
pub fn fmt_tick(v: f64, step: f64) -> String {
    if step >= 1.0 {
        format!("{}", v.round() as i64)
    } else {
        let digits = (-step.log10().floor()) as usize;
        format!("{v:.digits$}")
    }
}

/// Title lines at the top of a plot: each `(text, colour)` fitted to the canvas width
/// less [`PAD`] each side (wrapped to two lines, shrunk, ellipsised), the first line's
/// centre at `first_y`, anchored at `x` (`Start`: left edge; `Middle`: centre of the
/// canvas). Returns the pixel y below the last line's ink.
pub fn header(c: &mut Canvas, lines: &[(&str, Color)], anchor: Anchor, first_y: f64) -> f64 {
    let width = f64::from(c.width());
    let room = width - 2.0 * PAD;
    let x = match anchor {
        Anchor::Start => 12.0,
        Anchor::Middle => width / 2.0,
        Anchor::End => width - PAD,
    };
    let room = if anchor == Anchor::Start {
        width - x - PAD
    } else {
        room
    };
    let mut y = first_y;
    let mut bottom = first_y;
    for (text, col) in lines {
        if text.is_empty() {
            continue;
        }
        let t = TextLayout::fit(text, room, TEXT, MIN_TEXT, 2);
        bottom = c.text_layout((x, y), &t, *col, anchor);
        y = bottom + 13.0;
    }
    bottom
}

/// `text` fitted on one line into `room` pixels (shrunk, then ellipsised).
pub fn one_line(text: &str, room: f64, size: f32) -> TextLayout {
    TextLayout::fit(text, room, size, MIN_TEXT, 1)
}

/// Legend entries `(label, colour, line width)`: a line swatch and the label fitted
/// into the room left of the canvas' right edge, one per `row` pixels from `at` (the
/// swatch's left end and the first row's centre).
pub fn legend(c: &mut Canvas, entries: &[(&str, Color, f32)], at: Pt, row: f64) {
    c.set_transform(Transform::identity());
    let room = f64::from(c.width()) - at.0 - 30.0 - PAD;
    // one size for all labels: the smallest any of them needs
    let size = entries
        .iter()
        .map(|(label, _, _)| one_line(label, room, TEXT).size)
        .fold(TEXT, f32::min);
    for (i, (label, col, w)) in entries.iter().enumerate() {
        let y = at.1 + row * i as f64;
        c.line((at.0, y), (at.0 + 24.0, y), &Style::stroke(*col, *w));
        let t = one_line(label, room, size);
        c.text_layout((at.0 + 30.0, y), &t, Color::BLACK, Anchor::Start);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nice_steps() {
        assert_eq!(nice_step(10_000.0, 5), 2000.0);
        assert_eq!(nice_step(1.0, 5), 0.2);
        assert_eq!(nice_step(7.0, 7), 1.0);
        assert_eq!(nice_step(0.0, 5), 1.0);
        assert_eq!(fmt_tick(0.4, 0.2), "0.4");
        assert_eq!(fmt_tick(2000.0, 2000.0), "2000");
    }
}
