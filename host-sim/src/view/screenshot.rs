//! A terminal buffer as a picture: every cell of a ratatui [`Buffer`] painted with its
//! background and foreground colour, its symbol drawn by our own rasteriser — the
//! project's 5×7 bitmap font (`crate::draw::font`) for ASCII, and exact shapes for the
//! braille patterns, box drawing, block elements, Hinton glyphs and arrows the viewer
//! uses — so `docs/img/viewer.png` is produced by this code and reproducible.

use ratatui::buffer::Buffer;
use ratatui::style::{Color, Modifier};

use crate::draw::font;

/// Cell width in pixels.
pub const CELL_W: u32 = 12;
/// Cell height in pixels.
pub const CELL_H: u32 = 24;

/// Default foreground (`Color::Reset`).
const FG: [u8; 3] = [208, 208, 208];
/// Default background (`Color::Reset`).
const BG: [u8; 3] = [16, 18, 24];

/// The RGB of a terminal colour (xterm's palette for the named and indexed ones).
pub fn rgb(c: Color, fg: bool) -> [u8; 3] {
    match c {
        Color::Reset => {
            if fg {
                FG
            } else {
                BG
            }
        }
        Color::Black => [0, 0, 0],
        Color::Red => [205, 49, 49],
        Color::Green => [13, 188, 121],
        Color::Yellow => [229, 229, 16],
        Color::Blue => [36, 114, 200],
        Color::Magenta => [188, 63, 188],
        Color::Cyan => [17, 168, 205],
        Color::Gray => [200, 200, 200],
        Color::DarkGray => [102, 102, 102],
        Color::LightRed => [241, 76, 76],
        Color::LightGreen => [35, 209, 139],
        Color::LightYellow => [245, 245, 67],
        Color::LightBlue => [59, 142, 234],
        Color::LightMagenta => [214, 112, 214],
        Color::LightCyan => [41, 220, 250],
        Color::White => [240, 240, 240],
        Color::Rgb(r, g, b) => [r, g, b],
        Color::Indexed(i) => indexed(i),
    }
}

fn indexed(i: u8) -> [u8; 3] {
    const BASE: [Color; 16] = [
        Color::Black,
        Color::Red,
        Color::Green,
        Color::Yellow,
        Color::Blue,
        Color::Magenta,
        Color::Cyan,
        Color::Gray,
        Color::DarkGray,
        Color::LightRed,
        Color::LightGreen,
        Color::LightYellow,
        Color::LightBlue,
        Color::LightMagenta,
        Color::LightCyan,
        Color::White,
    ];
    match i {
        0..=15 => rgb(BASE[usize::from(i)], true),
        16..=231 => {
            let v = i - 16;
            let s = |x: u8| if x == 0 { 0 } else { 55 + 40 * x };
            [s(v / 36), s((v / 6) % 6), s(v % 6)]
        }
        _ => {
            let g = 8 + 10 * (i - 232);
            [g, g, g]
        }
    }
}

/// An RGB image being painted.
struct Img {
    w: u32,
    h: u32,
    px: Vec<u8>,
}

impl Img {
    fn rect(&mut self, x: u32, y: u32, w: u32, h: u32, c: [u8; 3]) {
        for yy in y..(y + h).min(self.h) {
            for xx in x..(x + w).min(self.w) {
                let i = ((yy * self.w + xx) * 4) as usize;
                if let Some(p) = self.px.get_mut(i..i + 4) {
                    p.copy_from_slice(&[c[0], c[1], c[2], 255]);
                }
            }
        }
    }
}

/// Renders `buf` to PNG bytes ([`CELL_W`] × [`CELL_H`] pixels per cell).
///
/// # Errors
/// The PNG encoder's message.
pub fn buffer_to_png(buf: &Buffer) -> Result<Vec<u8>, String> {
    let area = buf.area;
    let (w, h) = (
        u32::from(area.width) * CELL_W,
        u32::from(area.height) * CELL_H,
    );
    let mut img = Img {
        w,
        h,
        px: vec![0; (w * h * 4) as usize],
    };
    for cy in 0..area.height {
        for cx in 0..area.width {
            let Some(cell) = buf.cell((area.x + cx, area.y + cy)) else {
                continue;
            };
            let mut fg = rgb(cell.fg, true);
            let mut bg = rgb(cell.bg, false);
            if cell.modifier.contains(Modifier::REVERSED) {
                std::mem::swap(&mut fg, &mut bg);
            }
            if cell.modifier.contains(Modifier::DIM) {
                fg = fg.map(|v| v / 2 + bg[0] / 4);
            }
            let (x0, y0) = (u32::from(cx) * CELL_W, u32::from(cy) * CELL_H);
            img.rect(x0, y0, CELL_W, CELL_H, bg);
            let bold = cell.modifier.contains(Modifier::BOLD);
            let ch = cell.symbol().chars().next().unwrap_or(' ');
            draw_symbol(&mut img, x0, y0, ch, fg, bold);
        }
    }
    let size = tiny_skia::IntSize::from_wh(w.max(1), h.max(1)).ok_or("empty picture")?;
    let pm = tiny_skia::Pixmap::from_vec(img.px, size).ok_or("bad picture size")?;
    pm.encode_png().map_err(|e| e.to_string())
}

/// Arms of a box-drawing character: (left, right, up, down).
fn box_arms(c: char) -> Option<(bool, bool, bool, bool)> {
    Some(match c {
        '─' | '━' | '═' => (true, true, false, false),
        '│' | '┃' | '║' => (false, false, true, true),
        '┌' | '╭' | '┏' | '╔' => (false, true, false, true),
        '┐' | '╮' | '┓' | '╗' => (true, false, false, true),
        '└' | '╰' | '┗' | '╚' => (false, true, true, false),
        '┘' | '╯' | '┛' | '╝' => (true, false, true, false),
        '├' | '┣' | '╠' => (false, true, true, true),
        '┤' | '┫' | '╣' => (true, false, true, true),
        '┬' | '┳' | '╦' => (true, true, false, true),
        '┴' | '┻' | '╩' => (true, true, true, false),
        '┼' | '╋' | '╬' => (true, true, true, true),
        _ => return None,
    })
}

fn draw_symbol(img: &mut Img, x0: u32, y0: u32, ch: char, fg: [u8; 3], bold: bool) {
    if ch == ' ' {
        return;
    }
    let drawn = draw_braille(img, x0, y0, ch, fg)
        || draw_box_arms(img, x0, y0, ch, fg)
        || draw_block(img, x0, y0, ch, fg)
        || draw_arrow(img, x0, y0, ch, fg);
    if !drawn {
        draw_glyph(img, x0, y0, ch, fg, bold);
    }
}

/// Braille: dots 1-2-3-7 in the left column, 4-5-6-8 in the right one.
fn draw_braille(img: &mut Img, x0: u32, y0: u32, ch: char, fg: [u8; 3]) -> bool {
    let code = ch as u32;
    if !(0x2800..=0x28FF).contains(&code) {
        return false;
    }
    let bits = code - 0x2800;
    let dots = [
        (0, 0),
        (0, 1),
        (0, 2),
        (1, 0),
        (1, 1),
        (1, 2),
        (0, 3),
        (1, 3),
    ];
    for (b, (dx, dy)) in dots.iter().enumerate() {
        if bits & (1 << b) != 0 {
            img.rect(x0 + 2 + dx * 6, y0 + 1 + dy * 6, 4, 4, fg);
        }
    }
    true
}

/// Box-drawing lines: an arm from the centre to each side the character joins.
fn draw_box_arms(img: &mut Img, x0: u32, y0: u32, ch: char, fg: [u8; 3]) -> bool {
    let (cw, chh) = (CELL_W, CELL_H);
    let Some((l, r, u, d)) = box_arms(ch) else {
        return false;
    };
    let t = if matches!(ch, '━' | '┃' | '┏' | '┓' | '┗' | '┛') {
        3
    } else {
        2
    };
    let (mx, my) = (x0 + cw / 2 - t / 2, y0 + chh / 2 - t / 2);
    if l {
        img.rect(x0, my, cw / 2, t, fg);
    }
    if r {
        img.rect(mx, my, cw - (mx - x0), t, fg);
    }
    if u {
        img.rect(mx, y0, t, chh / 2, fg);
    }
    if d {
        img.rect(mx, my, t, chh - (my - y0), fg);
    }
    true
}

/// Blocks, squares, dots, circles and the eighth-height bars.
fn draw_block(img: &mut Img, x0: u32, y0: u32, ch: char, fg: [u8; 3]) -> bool {
    let (cw, chh) = (CELL_W, CELL_H);
    match ch {
        '█' => img.rect(x0, y0, cw, chh, fg),
        '▀' => img.rect(x0, y0, cw, chh / 2, fg),
        '▄' => img.rect(x0, y0 + chh / 2, cw, chh / 2, fg),
        '▌' => img.rect(x0, y0, cw / 2, chh, fg),
        '▐' => img.rect(x0 + cw / 2, y0, cw / 2, chh, fg),
        '■' => img.rect(x0 + 1, y0 + 7, 10, 10, fg),
        '▪' => img.rect(x0 + 3, y0 + 9, 6, 6, fg),
        '·' => img.rect(x0 + 5, y0 + 11, 2, 2, fg),
        '•' => img.rect(x0 + 4, y0 + 10, 4, 4, fg),
        '●' | '○' => draw_circle(img, x0, y0, ch == '●', fg),
        '▁' | '▂' | '▃' | '▅' | '▆' | '▇' => {
            let eighths = match ch {
                '▁' => 1,
                '▂' => 2,
                '▃' => 3,
                '▅' => 5,
                '▆' => 6,
                _ => 7,
            };
            let hh = chh * eighths / 8;
            img.rect(x0, y0 + chh - hh, cw, hh, fg);
        }
        _ => return false,
    }
    true
}

/// A filled disc or a ring of radius 5 px in the cell.
fn draw_circle(img: &mut Img, x0: u32, y0: u32, filled: bool, fg: [u8; 3]) {
    let (cx, cy, r) = (6i32, 12i32, 5i32);
    for y in -r..=r {
        for x in -r..=r {
            let d2 = x * x + y * y;
            let on = if filled {
                d2 <= r * r
            } else {
                d2 <= r * r && d2 >= (r - 2) * (r - 2)
            };
            if on {
                img.rect(
                    (x0 as i32 + cx + x) as u32,
                    (y0 as i32 + cy + y) as u32,
                    1,
                    1,
                    fg,
                );
            }
        }
    }
}

/// An arrow: a shaft from the centre back, two barbs at the tip.
fn draw_arrow(img: &mut Img, x0: u32, y0: u32, ch: char, fg: [u8; 3]) -> bool {
    let Some((dx, dy)) = arrow(ch) else {
        return false;
    };
    let (cx, cy) = (x0 as f32 + 6.0, y0 as f32 + 12.0);
    for i in -10..=10 {
        let t = i as f32 * 0.5;
        let px = cx + dx * t - 1.0;
        let py = cy - dy * t * 1.6 - 1.0;
        img.rect(px as u32, py as u32, 3, 3, fg);
    }
    let (tx, ty) = (cx + dx * 5.0, cy - dy * 8.0);
    for s in [-1.0f32, 1.0] {
        // two barbs at ±35° back from the tip
        let (bx, by) = rotate(-dx, -dy, s * 0.6);
        for i in 0..10 {
            let t = i as f32 * 0.5;
            img.rect(
                (tx + bx * t - 1.0) as u32,
                (ty - by * t * 1.6 - 1.0) as u32,
                3,
                3,
                fg,
            );
        }
    }
    true
}

/// The bitmap font, scaled 2×, bold by doubling one pixel to the right.
fn draw_glyph(img: &mut Img, x0: u32, y0: u32, ch: char, fg: [u8; 3], bold: bool) {
    let g = font::glyph(ch);
    let (ox, oy) = (x0 + 1, y0 + 5);
    for (row, bits) in g.iter().enumerate() {
        for col in 0..font::GLYPH_W {
            if bits & (1 << (font::GLYPH_W - 1 - col)) != 0 {
                let w = if bold { 3 } else { 2 };
                img.rect(ox + col as u32 * 2, oy + row as u32 * 2, w, 2, fg);
            }
        }
    }
}

fn rotate(x: f32, y: f32, a: f32) -> (f32, f32) {
    let (s, c) = a.sin_cos();
    (x * c - y * s, x * s + y * c)
}

/// Unit direction (x right, y up) of an arrow glyph.
fn arrow(ch: char) -> Option<(f32, f32)> {
    let d = std::f32::consts::FRAC_1_SQRT_2;
    Some(match ch {
        '→' => (1.0, 0.0),
        '↗' => (d, d),
        '↑' => (0.0, 1.0),
        '↖' => (-d, d),
        '←' => (-1.0, 0.0),
        '↙' => (-d, -d),
        '↓' => (0.0, -1.0),
        '↘' => (d, -d),
        _ => return None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use ratatui::layout::Rect;

    #[test]
    fn a_full_block_paints_its_whole_cell_in_the_foreground() {
        let mut buf = Buffer::empty(Rect::new(0, 0, 2, 1));
        if let Some(c) = buf.cell_mut((0, 0)) {
            c.set_char('█');
            c.set_fg(Color::Rgb(10, 200, 30));
        }
        let png = buffer_to_png(&buf).unwrap();
        let pm = tiny_skia::Pixmap::decode_png(&png).unwrap();
        assert_eq!((pm.width(), pm.height()), (2 * CELL_W, CELL_H));
        let p = pm.pixel(3, 3).unwrap();
        assert_eq!((p.red(), p.green(), p.blue()), (10, 200, 30));
        let q = pm.pixel(CELL_W + 3, 3).unwrap();
        assert_eq!((q.red(), q.green(), q.blue()), (BG[0], BG[1], BG[2]));
    }
}
