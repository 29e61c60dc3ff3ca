//! A small drawing layer for pictures and plots: record shapes on a [`Canvas`] in your
//! own coordinates (mapped to pixels by a [`Transform`]), then write a PNG (tiny-skia
//! raster, labels in a built-in bitmap font) or an SVG (vector, monospace text).
//!
//! ```
//! use host_sim::draw::{Canvas, Color, Style, Transform, Anchor};
//! let mut c = Canvas::new(200, 100);
//! // world box [0,10]×[0,5] into the whole canvas, y up, 10 px margin
//! c.set_transform(Transform::fit((0.0, 0.0), (10.0, 5.0), (0.0, 0.0, 200.0, 100.0), 10.0, true));
//! c.line((0.0, 0.0), (10.0, 5.0), &Style::stroke(Color::BLACK, 2.0));
//! c.circle((5.0, 2.5), 1.0, &Style::fill(Color::rgb(200, 40, 40)));
//! c.text((5.0, 4.0), "hello 42", 14.0, Color::BLACK, Anchor::Middle);
//! let png = c.to_png().unwrap();
//! assert_eq!(&png[1..4], b"PNG");
//! assert!(c.to_svg().starts_with("<svg"));
//! ```
//!
//! Stroke widths, point radii given with `_px` methods and text sizes are in pixels;
//! everything else is in user coordinates. Changing the transform affects only shapes
//! recorded afterwards, so a plot can draw data in data coordinates and its frame in
//! pixels ([`Transform::identity`]).

pub mod font;
pub mod layout;

pub use layout::{Rect, TextBox, TextLayout};

use std::fmt::Write as _;
use std::path::Path;

/// A point in user coordinates.
pub type Pt = (f64, f64);

/// An RGBA colour.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Color {
    /// Red.
    pub r: u8,
    /// Green.
    pub g: u8,
    /// Blue.
    pub b: u8,
    /// Alpha (255 = opaque).
    pub a: u8,
}

impl Color {
    /// Opaque black.
    pub const BLACK: Color = Color::rgb(0, 0, 0);
    /// Opaque white.
    pub const WHITE: Color = Color::rgb(255, 255, 255);
    /// An opaque colour.
    pub const fn rgb(r: u8, g: u8, b: u8) -> Color {
        Color { r, g, b, a: 255 }
    }
    /// A colour with alpha.
    pub const fn rgba(r: u8, g: u8, b: u8, a: u8) -> Color {
        Color { r, g, b, a }
    }
    fn svg(self) -> String {
        format!("#{:02x}{:02x}{:02x}", self.r, self.g, self.b)
    }
    fn svg_opacity(self) -> f32 {
        self.a as f32 / 255.0
    }
}

/// How a shape is painted.
#[derive(Clone, Debug, PartialEq)]
pub struct Style {
    /// Outline colour (none = no outline).
    pub stroke: Option<Color>,
    /// Outline width in pixels.
    pub width: f32,
    /// Fill colour (none = not filled; lines are never filled).
    pub fill: Option<Color>,
    /// Dash pattern in pixels (on, off).
    pub dash: Option<(f32, f32)>,
}

impl Style {
    /// Outline only.
    pub fn stroke(c: Color, width: f32) -> Style {
        Style {
            stroke: Some(c),
            width,
            fill: None,
            dash: None,
        }
    }
    /// Fill only.
    pub fn fill(c: Color) -> Style {
        Style {
            stroke: None,
            width: 0.0,
            fill: Some(c),
            dash: None,
        }
    }
    /// Fill and outline.
    pub fn fill_stroke(fill: Color, stroke: Color, width: f32) -> Style {
        Style {
            stroke: Some(stroke),
            width,
            fill: Some(fill),
            dash: None,
        }
    }
    /// The same style, dashed.
    pub fn dashed(mut self, on: f32, off: f32) -> Style {
        self.dash = Some((on, off));
        self
    }
}

/// Horizontal text anchor.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Anchor {
    /// The point is the left end of the text.
    Start,
    /// The point is the middle.
    Middle,
    /// The point is the right end.
    End,
}

/// User → pixel mapping: `px = x·sx + tx`, `py = y·sy + ty`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transform {
    /// x scale.
    pub sx: f64,
    /// y scale (negative flips y up).
    pub sy: f64,
    /// x offset (pixels).
    pub tx: f64,
    /// y offset (pixels).
    pub ty: f64,
}

impl Transform {
    /// Pixels in, pixels out.
    pub const fn identity() -> Transform {
        Transform {
            sx: 1.0,
            sy: 1.0,
            tx: 0.0,
            ty: 0.0,
        }
    }

    /// Map the user box `min..max` into the pixel rectangle `(x, y, w, h)` less
    /// `margin` pixels on each side, keeping the aspect ratio (centred), with y up when
    /// `flip_y`.
    pub fn fit(min: Pt, max: Pt, px: (f64, f64, f64, f64), margin: f64, flip_y: bool) -> Transform {
        let (x, y, w, h) = px;
        let uw = (max.0 - min.0).abs().max(1e-12);
        let uh = (max.1 - min.1).abs().max(1e-12);
        let aw = (w - 2.0 * margin).max(1.0);
        let ah = (h - 2.0 * margin).max(1.0);
        let s = (aw / uw).min(ah / uh);
        let ox = x + margin + (aw - uw * s) / 2.0;
        let oy = y + margin + (ah - uh * s) / 2.0;
        if flip_y {
            Transform {
                sx: s,
                sy: -s,
                tx: ox - min.0 * s,
                ty: oy + max.1 * s,
            }
        } else {
            Transform {
                sx: s,
                sy: s,
                tx: ox - min.0 * s,
                ty: oy - min.1 * s,
            }
        }
    }

    /// Map the user box into the pixel rectangle, each axis scaled independently (for
    /// plots), y up when `flip_y`.
    pub fn stretch(min: Pt, max: Pt, px: (f64, f64, f64, f64), flip_y: bool) -> Transform {
        let (x, y, w, h) = px;
        let sx = w / (max.0 - min.0).max(1e-300);
        let syy = h / (max.1 - min.1).max(1e-300);
        if flip_y {
            Transform {
                sx,
                sy: -syy,
                tx: x - min.0 * sx,
                ty: y + h + min.1 * syy,
            }
        } else {
            Transform {
                sx,
                sy: syy,
                tx: x - min.0 * sx,
                ty: y - min.1 * syy,
            }
        }
    }

    /// Apply to a point.
    pub fn apply(&self, p: Pt) -> (f32, f32) {
        (
            (p.0 * self.sx + self.tx) as f32,
            (p.1 * self.sy + self.ty) as f32,
        )
    }

    /// Pixels per user unit (x axis).
    pub fn scale(&self) -> f64 {
        self.sx.abs()
    }
}

#[derive(Clone, Debug)]
enum Op {
    Poly {
        pts: Vec<(f32, f32)>,
        closed: bool,
        style: Style,
    },
    Circle {
        c: (f32, f32),
        r: f32,
        style: Style,
    },
    Text {
        at: (f32, f32),
        text: String,
        size: f32,
        color: Color,
        anchor: Anchor,
    },
}

/// Writing a picture failed.
#[derive(Debug)]
pub enum DrawError {
    /// The canvas is empty (zero size) or too large for the rasteriser.
    Size(u32, u32),
    /// PNG encoding failed.
    Png(String),
    /// The file could not be written.
    Io(std::path::PathBuf, std::io::Error),
    /// The file name ends neither in `.png` nor `.svg`.
    Format(std::path::PathBuf),
}

impl std::fmt::Display for DrawError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            DrawError::Size(w, h) => write!(f, "cannot rasterise a {w} × {h} canvas"),
            DrawError::Png(e) => write!(f, "PNG encoding failed: {e}"),
            DrawError::Io(p, e) => write!(f, "cannot write {}: {e}", p.display()),
            DrawError::Format(p) => write!(f, "{}: output must end in .png or .svg", p.display()),
        }
    }
}

impl std::error::Error for DrawError {}

/// A picture being recorded.
#[derive(Clone, Debug)]
pub struct Canvas {
    width: u32,
    height: u32,
    background: Color,
    transform: Transform,
    ops: Vec<Op>,
    frames: Vec<Rect>,
}

impl Canvas {
    /// A white canvas of `width × height` pixels with the identity transform.
    pub fn new(width: u32, height: u32) -> Canvas {
        Canvas {
            width,
            height,
            background: Color::WHITE,
            transform: Transform::identity(),
            ops: Vec::new(),
            frames: Vec::new(),
        }
    }

    /// Width in pixels.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height in pixels.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// Set the background colour.
    pub fn set_background(&mut self, c: Color) {
        self.background = c;
    }

    /// Set the user → pixel transform for shapes recorded from now on.
    pub fn set_transform(&mut self, t: Transform) {
        self.transform = t;
    }

    /// The current transform.
    pub fn transform(&self) -> Transform {
        self.transform
    }

    /// A line segment.
    pub fn line(&mut self, a: Pt, b: Pt, style: &Style) {
        self.polyline(&[a, b], style);
    }

    /// An open polyline.
    pub fn polyline(&mut self, pts: &[Pt], style: &Style) {
        let pts: Vec<(f32, f32)> = pts.iter().map(|&p| self.transform.apply(p)).collect();
        if pts.len() >= 2 {
            let mut style = style.clone();
            style.fill = None;
            self.ops.push(Op::Poly {
                pts,
                closed: false,
                style,
            });
        }
    }

    /// A closed polygon.
    pub fn polygon(&mut self, pts: &[Pt], style: &Style) {
        let pts: Vec<(f32, f32)> = pts.iter().map(|&p| self.transform.apply(p)).collect();
        if pts.len() >= 2 {
            self.ops.push(Op::Poly {
                pts,
                closed: true,
                style: style.clone(),
            });
        }
    }

    /// An axis-aligned rectangle between two corners.
    pub fn rect(&mut self, a: Pt, b: Pt, style: &Style) {
        self.polygon(&[a, (b.0, a.1), b, (a.0, b.1)], style);
    }

    /// A circle of radius `r` in user units.
    pub fn circle(&mut self, c: Pt, r: f64, style: &Style) {
        let r = (r * self.transform.scale()) as f32;
        self.circle_px(c, r, style);
    }

    /// A circle of radius `r_px` pixels (a marker).
    pub fn circle_px(&mut self, c: Pt, r_px: f32, style: &Style) {
        let c = self.transform.apply(c);
        self.ops.push(Op::Circle {
            c,
            r: r_px,
            style: style.clone(),
        });
    }

    /// Text of height `size_px` whose baseline-centre / start / end (by `anchor`) is
    /// at `at`. In PNGs it is drawn with the built-in 5×7 font scaled by a whole factor
    /// (`round(size_px / 7)`, at least 1), the point being the text's vertical centre.
    pub fn text(&mut self, at: Pt, text: &str, size_px: f32, color: Color, anchor: Anchor) {
        let at = self.transform.apply(at);
        self.ops.push(Op::Text {
            at,
            text: text.to_string(),
            size: size_px,
            color,
            anchor,
        });
    }

    /// Lines of a [`TextLayout`], the first line's vertical centre at `at` (user
    /// coordinates), each further line [`layout::line_height`] pixels lower. Returns
    /// the pixel y of the bottom of the last line's ink.
    pub fn text_layout(&mut self, at: Pt, t: &TextLayout, color: Color, anchor: Anchor) -> f64 {
        let (x, y) = self.transform.apply(at);
        let step = layout::line_height(t.size) as f32;
        let saved = std::mem::replace(&mut self.transform, Transform::identity());
        for (i, line) in t.lines.iter().enumerate() {
            let y = y + step * i as f32;
            self.text((f64::from(x), f64::from(y)), line, t.size, color, anchor);
        }
        self.transform = saved;
        f64::from(y) - layout::text_height(t.size) / 2.0 + t.height()
    }

    /// Width in pixels a text of `size_px` takes in the PNG rendering.
    pub fn text_width(text: &str, size_px: f32) -> f32 {
        layout::text_width(text, size_px) as f32
    }

    /// Declare a frame (a plot area, in pixels): texts must lie either inside it or
    /// outside it ([`Canvas::layout_problems`]). Draws nothing.
    pub fn add_frame(&mut self, r: Rect) {
        self.frames.push(r);
    }

    /// The frames declared so far.
    pub fn frames(&self) -> &[Rect] {
        &self.frames
    }

    /// The ink rectangle (pixels, PNG rendering) of every non-empty text drawn.
    pub fn text_boxes(&self) -> Vec<TextBox> {
        self.ops
            .iter()
            .filter_map(|op| match op {
                Op::Text {
                    at,
                    text,
                    size,
                    anchor,
                    ..
                } if !text.is_empty() => {
                    let (x0, y0) = text_origin(*at, text, *size, *anchor);
                    Some(TextBox {
                        text: text.clone(),
                        rect: Rect::new(
                            f64::from(x0),
                            f64::from(y0),
                            layout::text_width(text, *size),
                            layout::text_height(*size),
                        ),
                    })
                }
                _ => None,
            })
            .collect()
    }

    /// Texts outside the canvas, overlapping each other or crossing a frame
    /// ([`layout::problems`]); empty when the picture's text layout is clean.
    pub fn layout_problems(&self) -> Vec<String> {
        let page = Rect::new(0.0, 0.0, f64::from(self.width), f64::from(self.height));
        layout::problems(page, &self.text_boxes(), &self.frames)
    }

    /// Render to PNG bytes.
    pub fn to_png(&self) -> Result<Vec<u8>, DrawError> {
        let pm = self.raster()?;
        pm.encode_png().map_err(|e| DrawError::Png(e.to_string()))
    }

    /// Render to an RGBA pixel buffer (`width × height × 4`, not premultiplied).
    pub fn to_rgba(&self) -> Result<Vec<u8>, DrawError> {
        let pm = self.raster()?;
        let mut out = Vec::with_capacity(pm.data().len());
        for p in pm.pixels() {
            let c = p.demultiply();
            out.extend_from_slice(&[c.red(), c.green(), c.blue(), c.alpha()]);
        }
        Ok(out)
    }

    fn raster(&self) -> Result<tiny_skia::Pixmap, DrawError> {
        use tiny_skia::{
            FillRule, Paint, PathBuilder, Pixmap, Rect, Stroke, StrokeDash, Transform as T,
        };
        let mut pm =
            Pixmap::new(self.width, self.height).ok_or(DrawError::Size(self.width, self.height))?;
        let bg = self.background;
        pm.fill(tiny_skia::Color::from_rgba8(bg.r, bg.g, bg.b, bg.a));
        let paint_of = |c: Color| {
            let mut p = Paint::default();
            p.set_color_rgba8(c.r, c.g, c.b, c.a);
            p.anti_alias = true;
            p
        };
        let stroke_of = |s: &Style| {
            let mut st = Stroke {
                width: s.width.max(0.0),
                ..Stroke::default()
            };
            st.line_cap = tiny_skia::LineCap::Round;
            st.line_join = tiny_skia::LineJoin::Round;
            if let Some((on, off)) = s.dash {
                st.dash = StrokeDash::new(vec![on.max(0.1), off.max(0.1)], 0.0);
            }
            st
        };
        let finite = |p: &(f32, f32)| p.0.is_finite() && p.1.is_finite();
        for op in &self.ops {
            match op {
                Op::Poly { pts, closed, style } => {
                    if !pts.iter().all(finite) {
                        continue;
                    }
                    let mut pb = PathBuilder::new();
                    pb.move_to(pts[0].0, pts[0].1);
                    for p in &pts[1..] {
                        pb.line_to(p.0, p.1);
                    }
                    if *closed {
                        pb.close();
                    }
                    let Some(path) = pb.finish() else { continue };
                    if let (Some(f), true) = (style.fill, *closed) {
                        pm.fill_path(&path, &paint_of(f), FillRule::EvenOdd, T::identity(), None);
                    }
                    if let Some(s) = style.stroke {
                        pm.stroke_path(&path, &paint_of(s), &stroke_of(style), T::identity(), None);
                    }
                }
                Op::Circle { c, r, style } => {
                    if !finite(c) || !r.is_finite() || *r <= 0.0 {
                        continue;
                    }
                    let Some(path) = PathBuilder::from_circle(c.0, c.1, *r) else {
                        continue;
                    };
                    if let Some(f) = style.fill {
                        pm.fill_path(&path, &paint_of(f), FillRule::Winding, T::identity(), None);
                    }
                    if let Some(s) = style.stroke {
                        pm.stroke_path(&path, &paint_of(s), &stroke_of(style), T::identity(), None);
                    }
                }
                Op::Text {
                    at,
                    text,
                    size,
                    color,
                    anchor,
                } => {
                    if !finite(at) {
                        continue;
                    }
                    let k = font_scale(*size) as f32;
                    let (x0, y0) = text_origin(*at, text, *size, *anchor);
                    let mut paint = paint_of(*color);
                    paint.anti_alias = false;
                    for (ci, ch) in text.chars().enumerate() {
                        let rows = font::glyph(ch);
                        let cx = x0 + (ci * font::ADVANCE) as f32 * k;
                        for (ry, row) in rows.iter().enumerate() {
                            for bx in 0..font::GLYPH_W {
                                if row & (1 << (font::GLYPH_W - 1 - bx)) != 0
                                    && let Some(r) = Rect::from_xywh(
                                        cx + bx as f32 * k,
                                        y0 + ry as f32 * k,
                                        k,
                                        k,
                                    )
                                {
                                    pm.fill_rect(r, &paint, T::identity(), None);
                                }
                            }
                        }
                    }
                }
            }
        }
        Ok(pm)
    }

    /// Render to SVG text.
    pub fn to_svg(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(
            s,
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}">"#,
            w = self.width,
            h = self.height
        );
        let bg = self.background;
        let _ = writeln!(
            s,
            r#"<rect x="0" y="0" width="{}" height="{}" fill="{}" fill-opacity="{}"/>"#,
            self.width,
            self.height,
            bg.svg(),
            bg.svg_opacity()
        );
        let paint = |st: &Style, closed: bool| {
            let mut a = String::new();
            match (st.fill, closed) {
                (Some(f), true) => {
                    let _ = write!(
                        a,
                        r#" fill="{}" fill-opacity="{}""#,
                        f.svg(),
                        f.svg_opacity()
                    );
                }
                _ => a.push_str(r#" fill="none""#),
            }
            if let Some(c) = st.stroke {
                let _ = write!(
                    a,
                    r#" stroke="{}" stroke-opacity="{}" stroke-width="{}" stroke-linecap="round" stroke-linejoin="round""#,
                    c.svg(),
                    c.svg_opacity(),
                    st.width
                );
                if let Some((on, off)) = st.dash {
                    let _ = write!(a, r#" stroke-dasharray="{on} {off}""#);
                }
            }
            a
        };
        for op in &self.ops {
            match op {
                Op::Poly { pts, closed, style } => {
                    let tag = if *closed { "polygon" } else { "polyline" };
                    let mut p = String::new();
                    for (x, y) in pts {
                        let _ = write!(p, "{x:.2},{y:.2} ");
                    }
                    let _ = writeln!(
                        s,
                        r#"<{tag} points="{}"{}/>"#,
                        p.trim_end(),
                        paint(style, *closed)
                    );
                }
                Op::Circle { c, r, style } => {
                    let _ = writeln!(
                        s,
                        r#"<circle cx="{:.2}" cy="{:.2}" r="{:.2}"{}/>"#,
                        c.0,
                        c.1,
                        r,
                        paint(style, true)
                    );
                }
                Op::Text {
                    at,
                    text,
                    size,
                    color,
                    anchor,
                } => {
                    let a = match anchor {
                        Anchor::Start => "start",
                        Anchor::Middle => "middle",
                        Anchor::End => "end",
                    };
                    let _ = writeln!(
                        s,
                        r#"<text x="{:.2}" y="{:.2}" font-family="monospace" font-size="{}" text-anchor="{a}" dominant-baseline="central" fill="{}">{}</text>"#,
                        at.0,
                        at.1,
                        size,
                        color.svg(),
                        xml_escape(text)
                    );
                }
            }
        }
        s.push_str("</svg>\n");
        s
    }

    /// Write a `.png` or `.svg` file (by extension).
    pub fn save(&self, path: impl AsRef<Path>) -> Result<(), DrawError> {
        let path = path.as_ref();
        let ext = path
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase())
            .unwrap_or_default();
        let bytes = match ext.as_str() {
            "png" => self.to_png()?,
            "svg" => self.to_svg().into_bytes(),
            _ => return Err(DrawError::Format(path.to_path_buf())),
        };
        std::fs::write(path, bytes).map_err(|e| DrawError::Io(path.to_path_buf(), e))
    }
}

use layout::font_scale;

/// Top-left pixel of a text's ink in the PNG rendering.
fn text_origin(at: (f32, f32), text: &str, size: f32, anchor: Anchor) -> (f32, f32) {
    let k = font_scale(size) as f32;
    let w = Canvas::text_width(text, size);
    let x0 = match anchor {
        Anchor::Start => at.0,
        Anchor::Middle => at.0 - w / 2.0,
        Anchor::End => at.0 - w,
    }
    .round();
    let y0 = (at.1 - font::GLYPH_H as f32 * k / 2.0).round();
    (x0, y0)
}

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fit_maps_corners_with_y_up() {
        let t = Transform::fit((0.0, 0.0), (10.0, 5.0), (0.0, 0.0, 120.0, 70.0), 10.0, true);
        assert_eq!(t.apply((0.0, 0.0)), (10.0, 60.0));
        assert_eq!(t.apply((10.0, 5.0)), (110.0, 10.0));
    }

    #[test]
    fn text_pixels_land_on_the_canvas() {
        let mut c = Canvas::new(40, 20);
        c.text((20.0, 10.0), "8", 7.0, Color::BLACK, Anchor::Middle);
        let px = c.to_rgba().unwrap();
        let dark = px.chunks(4).filter(|p| p[0] < 128).count();
        // '8' has 3 + 2·2 + 3 + 2·2 + 3 … = 17 ink pixels at scale 1
        let ink: u32 = font::glyph('8').iter().map(|r| r.count_ones()).sum();
        assert_eq!(dark as u32, ink);
    }

    #[test]
    fn svg_escapes_text() {
        let mut c = Canvas::new(10, 10);
        c.text((1.0, 1.0), "a<b&c", 8.0, Color::BLACK, Anchor::Start);
        assert!(c.to_svg().contains("a&lt;b&amp;c"));
    }

    #[test]
    fn save_refuses_unknown_extension() {
        let c = Canvas::new(4, 4);
        assert!(matches!(c.save("/tmp/x.jpg"), Err(DrawError::Format(_))));
    }
}
