//! Text layout for the drawing layer: pixel rectangles, fitting a text into a width
//! (wrapped at spaces, shrunk down to a minimum size, then ellipsised), and the checks
//! that no text of a picture leaves the canvas, overlaps another text or crosses a
//! plot frame.
//!
//! ```
//! use host_sim::draw::layout::TextLayout;
//! let t = TextLayout::fit("a rather long title for a small picture", 120.0, 14.0, 7.0, 2);
//! assert!(t.width() <= 120.0);
//! assert!(t.lines.len() <= 2);
//! ```

use super::font;

/// An axis-aligned pixel rectangle: left `x`, top `y`, width `w`, height `h`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rect {
    /// Left edge.
    pub x: f64,
    /// Top edge.
    pub y: f64,
    /// Width.
    pub w: f64,
    /// Height.
    pub h: f64,
}

impl Rect {
    /// A rectangle from its left, top, width and height.
    pub const fn new(x: f64, y: f64, w: f64, h: f64) -> Rect {
        Rect { x, y, w, h }
    }
    /// Right edge.
    pub fn right(&self) -> f64 {
        self.x + self.w
    }
    /// Bottom edge.
    pub fn bottom(&self) -> f64 {
        self.y + self.h
    }
    /// Whether `o` lies inside this rectangle (edges included, half a pixel slack).
    pub fn contains(&self, o: &Rect) -> bool {
        const E: f64 = 0.5;
        o.x >= self.x - E
            && o.y >= self.y - E
            && o.right() <= self.right() + E
            && o.bottom() <= self.bottom() + E
    }
    /// Whether the two rectangles share an area (touching edges do not count).
    pub fn overlaps(&self, o: &Rect) -> bool {
        self.x < o.right() && o.x < self.right() && self.y < o.bottom() && o.y < self.bottom()
    }
}

/// The whole font scale a text of `size_px` is drawn at in PNGs (`round(size / 7)`,
/// 1 ..= 64).
pub fn font_scale(size_px: f32) -> usize {
    let k = (size_px / font::GLYPH_H as f32).round();
    if k.is_finite() && k >= 1.0 {
        (k as usize).min(64)
    } else {
        1
    }
}

/// Ink width in pixels of `text` drawn at `size_px`.
pub fn text_width(text: &str, size_px: f32) -> f64 {
    (font::text_width_units(text) * font_scale(size_px)) as f64
}

/// Ink height in pixels of one line drawn at `size_px`.
pub fn text_height(size_px: f32) -> f64 {
    (font::GLYPH_H * font_scale(size_px)) as f64
}

/// Distance in pixels between the centres of two lines at `size_px`.
pub fn line_height(size_px: f32) -> f64 {
    ((font::GLYPH_H + 3) * font_scale(size_px)) as f64
}

/// A text fitted into a width: its lines, all at one size.
#[derive(Clone, Debug, PartialEq)]
pub struct TextLayout {
    /// The lines, top to bottom.
    pub lines: Vec<String>,
    /// Text size in pixels.
    pub size: f32,
}

impl TextLayout {
    /// One line at `size_px`, as is.
    pub fn single(text: &str, size_px: f32) -> TextLayout {
        TextLayout {
            lines: vec![text.to_string()],
            size: size_px,
        }
    }

    /// Fit `text` into `max_w` pixels: at `size_px` on one line if it fits, else
    /// wrapped at spaces into at most `max_lines` lines, else the same at the next
    /// smaller font scale down to `min_px`; at the minimum, words longer than the
    /// width are cut and the last line ends in `...` when text is left over.
    pub fn fit(text: &str, max_w: f64, size_px: f32, min_px: f32, max_lines: usize) -> TextLayout {
        if text_width(text, size_px) <= max_w {
            return TextLayout::single(text, size_px);
        }
        let max_lines = max_lines.max(1);
        let top = font_scale(size_px);
        let low = font_scale(min_px).min(top);
        for k in (low..=top).rev() {
            let size = if k == top {
                size_px
            } else {
                (k * font::GLYPH_H) as f32
            };
            let lines = wrap(text, max_w, size);
            let fits =
                lines.len() <= max_lines && lines.iter().all(|l| text_width(l, size) <= max_w);
            if fits || k == low {
                let lines = if fits {
                    lines
                } else {
                    clamp_lines(lines, max_w, size, max_lines)
                };
                return TextLayout { lines, size };
            }
        }
        TextLayout::single(text, size_px)
    }

    /// Widest line in pixels.
    pub fn width(&self) -> f64 {
        self.lines
            .iter()
            .map(|l| text_width(l, self.size))
            .fold(0.0, f64::max)
    }

    /// Height in pixels from the top of the first line's ink to the bottom of the
    /// last's.
    pub fn height(&self) -> f64 {
        if self.lines.is_empty() {
            return 0.0;
        }
        (self.lines.len() - 1) as f64 * line_height(self.size) + text_height(self.size)
    }
}

/// Greedy word wrap into lines of at most `max_w` pixels (a word wider than that
/// stays on a line of its own); the spaces between words on a line are kept as they
/// were, those at a break are dropped.
fn wrap(text: &str, max_w: f64, size: f32) -> Vec<String> {
    let mut lines: Vec<String> = Vec::new();
    let mut cur = String::new();
    let mut sep = String::new();
    for piece in text.split(' ') {
        if piece.is_empty() {
            sep.push(' ');
            continue;
        }
        let candidate = format!("{cur}{sep}{piece}");
        if cur.is_empty() || text_width(&candidate, size) <= max_w {
            cur = if cur.is_empty() {
                piece.to_string()
            } else {
                candidate
            };
        } else {
            lines.push(std::mem::replace(&mut cur, piece.to_string()));
        }
        sep = " ".to_string();
    }
    if !cur.is_empty() || lines.is_empty() {
        lines.push(cur);
    }
    lines
}

/// Cut over-wide lines, keep `max_lines`, ellipsise where text was dropped.
fn clamp_lines(lines: Vec<String>, max_w: f64, size: f32, max_lines: usize) -> Vec<String> {
    let dropped = lines.len() > max_lines;
    let mut out: Vec<String> = lines.into_iter().take(max_lines).collect();
    let n = out.len();
    for (i, l) in out.iter_mut().enumerate() {
        if text_width(l, size) > max_w || (dropped && i + 1 == n) {
            *l = ellipsise(l, max_w, size, dropped && i + 1 == n);
        }
    }
    out
}

/// The longest prefix of `s` that, followed by `...`, fits in `max_w` (just `s` when
/// it fits and `force` is false).
pub fn ellipsise(s: &str, max_w: f64, size: f32, force: bool) -> String {
    if !force && text_width(s, size) <= max_w {
        return s.to_string();
    }
    let chars: Vec<char> = s.chars().collect();
    for n in (0..=chars.len()).rev() {
        let head: String = chars[..n].iter().collect();
        let t = format!("{}...", head.trim_end());
        if text_width(&t, size) <= max_w {
            return t;
        }
    }
    String::new()
}

/// A text drawn on a canvas, as laid out in pixels.
#[derive(Clone, Debug, PartialEq)]
pub struct TextBox {
    /// The text.
    pub text: String,
    /// Its ink rectangle in the PNG rendering.
    pub rect: Rect,
}

/// What is wrong with the text of a picture: texts outside the canvas, overlapping
/// pairs, and texts crossing the border of a frame (a plot area: a text is either
/// inside it or outside it). Empty when the layout is clean.
pub fn problems(canvas: Rect, boxes: &[TextBox], frames: &[Rect]) -> Vec<String> {
    let mut out = Vec::new();
    for b in boxes {
        if !canvas.contains(&b.rect) {
            out.push(format!("{:?} at {:?} leaves the canvas", b.text, b.rect));
        }
        for f in frames {
            if f.overlaps(&b.rect) && !f.contains(&b.rect) {
                out.push(format!(
                    "{:?} at {:?} crosses the frame {f:?}",
                    b.text, b.rect
                ));
            }
        }
    }
    for (i, a) in boxes.iter().enumerate() {
        for b in &boxes[i + 1..] {
            if a.rect.overlaps(&b.rect) {
                out.push(format!(
                    "{:?} overlaps {:?} ({:?} / {:?})",
                    a.text, b.text, a.rect, b.rect
                ));
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn short_text_stays_on_one_line_at_its_size() {
        let t = TextLayout::fit("ticks", 500.0, 14.0, 7.0, 2);
        assert_eq!(t, TextLayout::single("ticks", 14.0));
    }

    #[test]
    fn long_text_wraps_then_shrinks_then_ellipsises() {
        let s = "one two three four five six seven eight nine ten";
        let two = TextLayout::fit(s, 400.0, 14.0, 7.0, 2);
        assert_eq!((two.lines.len(), two.size), (2, 14.0));
        let small = TextLayout::fit(s, 200.0, 14.0, 7.0, 2);
        assert_eq!(small.size, 7.0);
        assert!(small.width() <= 200.0);
        let cut = TextLayout::fit(s, 60.0, 14.0, 7.0, 1);
        assert_eq!(cut.lines.len(), 1);
        assert!(cut.lines[0].ends_with("..."), "{cut:?}");
        assert!(cut.width() <= 60.0);
    }

    #[test]
    fn wrapping_keeps_the_spacing_within_lines() {
        let t = TextLayout::fit("ab  cd  ef", 40.0, 7.0, 7.0, 3);
        assert_eq!(t.lines, ["ab  cd", "ef"]);
    }

    #[test]
    fn a_word_wider_than_the_box_is_cut() {
        let t = TextLayout::fit("supercalifragilistic", 50.0, 14.0, 7.0, 3);
        assert!(t.width() <= 50.0, "{t:?}");
        assert!(t.lines[0].ends_with("..."));
    }

    #[test]
    fn problems_finds_overlaps_and_frame_crossings() {
        let canvas = Rect::new(0.0, 0.0, 100.0, 100.0);
        let a = TextBox {
            text: "a".into(),
            rect: Rect::new(10.0, 10.0, 20.0, 10.0),
        };
        let b = TextBox {
            text: "b".into(),
            rect: Rect::new(25.0, 15.0, 20.0, 10.0),
        };
        let c = TextBox {
            text: "c".into(),
            rect: Rect::new(90.0, 50.0, 20.0, 10.0),
        };
        assert!(problems(canvas, std::slice::from_ref(&a), &[]).is_empty());
        assert_eq!(problems(canvas, &[a.clone(), b], &[]).len(), 1);
        assert_eq!(problems(canvas, &[c], &[]).len(), 1);
        let frame = Rect::new(20.0, 0.0, 50.0, 50.0);
        assert_eq!(problems(canvas, &[a], &[frame]).len(), 1);
    }
}
