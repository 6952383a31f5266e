//! Text without font files: the public-domain 8×8 bitmap glyphs of the font8x8 crate (ASCII,
//! Latin-1 for ° · ×, Greek for θ ρ), scaled by whole pixels. Used for the sheet's and the
//! heat map's labels, and — through [`TextBitmap`], a plotters backend that draws its text this
//! way — for the PNG lobe plots, so that nothing depends on the fonts a machine has.

use plotters::prelude::*;
use plotters_backend::{BackendColor, BackendCoord, BackendStyle, BackendTextStyle, DrawingErrorKind};

/// Glyph cell, pixels at scale 1.
pub const CELL: u32 = 8;

/// The 8 rows of a glyph (bit 0 = leftmost pixel); unknown characters draw as '?'.
pub fn glyph(c: char) -> [u8; 8] {
    use font8x8::legacy::{BASIC_LEGACY, GREEK_LEGACY, LATIN_LEGACY};
    let u = c as usize;
    match u {
        0x20..=0x7e => BASIC_LEGACY[u],
        0xa0..=0xff => LATIN_LEGACY[u - 0xa0],
        0x390..=0x3c9 => GREEK_LEGACY[u - 0x390],
        _ => BASIC_LEGACY['?' as usize],
    }
}

/// (width, height) in pixels of `text` at `scale`.
pub fn text_size(text: &str, scale: u32) -> (u32, u32) {
    (text.chars().count() as u32 * CELL * scale, CELL * scale)
}

/// Draws `text` with its top-left corner at (x, y) into an RGB8 buffer of size (w, h), clipped.
pub fn draw_text(buf: &mut [u8], (w, h): (u32, u32), (x, y): (i32, i32), text: &str, scale: u32, rgb: [u8; 3]) {
    for_each_pixel(text, scale, |dx, dy| {
        let (px, py) = (x + dx, y + dy);
        if px >= 0 && py >= 0 && (px as u32) < w && (py as u32) < h {
            let i = (py as usize * w as usize + px as usize) * 3;
            buf[i..i + 3].copy_from_slice(&rgb);
        }
    });
}

/// Calls `f(dx, dy)` for every lit pixel of `text` at `scale`, relative to its top-left corner.
pub fn for_each_pixel(text: &str, scale: u32, mut f: impl FnMut(i32, i32)) {
    let s = scale.max(1) as i32;
    for (k, c) in text.chars().enumerate() {
        let g = glyph(c);
        for (row, bits) in g.iter().enumerate() {
            for col in 0..8 {
                if bits >> col & 1 == 1 {
                    for sy in 0..s {
                        for sx in 0..s {
                            f((k as i32 * 8 + col) * s + sx, row as i32 * s + sy);
                        }
                    }
                }
            }
        }
    }
}

/// The glyph scale for a plotters font size (pixels). plotters lays text out with its own
/// estimate of 0.455·size per character (its "naive" font metrics, which the SVG output uses
/// too); 8·scale px per glyph matches that best at scale = size/17.6.
fn scale_for(size: f64) -> u32 {
    ((size / 17.6).round() as u32).max(1)
}

/// plotters' bitmap backend with its text drawn in the bitmap font (plotters would need a TTF).
pub struct TextBitmap<'a>(pub BitMapBackend<'a>);

impl DrawingBackend for TextBitmap<'_> {
    type ErrorType = <BitMapBackend<'static> as DrawingBackend>::ErrorType;

    fn get_size(&self) -> (u32, u32) {
        self.0.get_size()
    }
    fn ensure_prepared(&mut self) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.ensure_prepared()
    }
    fn present(&mut self) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.present()
    }
    fn draw_pixel(&mut self, p: BackendCoord, c: BackendColor) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.draw_pixel(p, c)
    }
    fn draw_line<S: BackendStyle>(
        &mut self,
        a: BackendCoord,
        b: BackendCoord,
        s: &S,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.draw_line(a, b, s)
    }
    fn draw_rect<S: BackendStyle>(
        &mut self,
        a: BackendCoord,
        b: BackendCoord,
        s: &S,
        fill: bool,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.draw_rect(a, b, s, fill)
    }
    fn draw_path<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        path: I,
        s: &S,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.draw_path(path, s)
    }
    fn draw_circle<S: BackendStyle>(
        &mut self,
        c: BackendCoord,
        r: u32,
        s: &S,
        fill: bool,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.draw_circle(c, r, s, fill)
    }
    fn fill_polygon<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        v: I,
        s: &S,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.fill_polygon(v, s)
    }
    fn draw_text<T: BackendTextStyle>(
        &mut self,
        text: &str,
        style: &T,
        pos: BackendCoord,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        use plotters_backend::text_anchor::{HPos, VPos};
        let scale = scale_for(style.size());
        let (w, h) = text_size(text, scale);
        let dx = match style.anchor().h_pos {
            HPos::Left => 0,
            HPos::Right => -(w as i32),
            HPos::Center => -(w as i32) / 2,
        };
        let dy = match style.anchor().v_pos {
            VPos::Top => 0,
            VPos::Center => -(h as i32) / 2,
            VPos::Bottom => -(h as i32),
        };
        let color = style.color();
        let (bw, bh) = self.get_size();
        let mut result = Ok(());
        for_each_pixel(text, scale, |x, y| {
            let (px, py) = (pos.0 + dx + x, pos.1 + dy + y);
            if result.is_ok() && px >= 0 && py >= 0 && (px as u32) < bw && (py as u32) < bh {
                result = self.0.draw_pixel((px, py), color);
            }
        });
        result
    }
    fn estimate_text_size<T: BackendTextStyle>(
        &self,
        text: &str,
        style: &T,
    ) -> Result<(u32, u32), DrawingErrorKind<Self::ErrorType>> {
        Ok(text_size(text, scale_for(style.size())))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_is_eight_pixels_per_glyph_times_scale_and_draws_ink() {
        assert_eq!(text_size("n = 32", 2), (96, 16));
        let (w, h) = (40u32, 10u32);
        let mut buf = vec![0u8; (w * h * 3) as usize];
        draw_text(&mut buf, (w, h), (0, 0), "θ°", 1, [255, 255, 255]);
        let ink = buf.chunks(3).filter(|p| p[0] == 255).count();
        assert!(ink > 10, "{ink} pixels lit");
        // Nothing beyond the two glyph cells.
        assert!(buf.chunks(3).enumerate().all(|(i, p)| p[0] == 0 || (i as u32 % w) < 16));
    }
}
