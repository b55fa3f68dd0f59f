//! Text in the PNG figures, set on the font's own baseline. plotters' rasteriser rounds each
//! glyph's offset toward zero, which lifts a '.' above the digits ("0·5"); this backend draws
//! text itself, with the SVG's metrics (em = size / 1.24, the same anchors), and leaves every
//! other primitive to the bitmap backend it wraps.

use std::sync::OnceLock;

use ab_glyph::{Font, FontRef, Glyph, PxScale, ScaleFont};
use plotters::prelude::BitMapBackend;
use plotters_backend::text_anchor::{HPos, VPos};
use plotters_backend::{BackendColor, BackendCoord, BackendStyle, BackendTextStyle, DrawingBackend, DrawingErrorKind};

/// The bundled DejaVu Sans (Bitstream Vera licence, assets/fonts/LICENSE-DejaVu).
pub(crate) const FONT_BYTES: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

fn font() -> &'static FontRef<'static> {
    static FONT: OnceLock<FontRef<'static>> = OnceLock::new();
    FONT.get_or_init(|| FontRef::try_from_slice(FONT_BYTES).expect("the bundled font is valid"))
}

/// The pixel scale whose em is `size / 1.24`, as plotters' SVG writes `font-size`.
fn scale(size: f64) -> PxScale {
    let f = font();
    let em = size as f32 / 1.24;
    let height = f.ascent_unscaled() - f.descent_unscaled();
    PxScale::from(em * height / f.units_per_em().unwrap_or(2048.0))
}

/// Glyphs of `text` laid out on a baseline at y = 0 from x = 0 (kerned), and the advance width.
fn layout(text: &str, size: f64) -> (Vec<Glyph>, f32) {
    let scaled = font().as_scaled(scale(size));
    let mut caret = 0.0f32;
    let mut prev = None;
    let mut glyphs = Vec::with_capacity(text.len());
    for c in text.chars() {
        let id = scaled.glyph_id(c);
        if let Some(p) = prev {
            caret += scaled.kern(p, id);
        }
        glyphs.push(id.with_scale_and_position(scale(size), ab_glyph::point(caret, 0.0)));
        caret += scaled.h_advance(id);
        prev = Some(id);
    }
    (glyphs, caret)
}

/// The advance width of `text` in pixels at plotters' font `size`: what the label areas of a
/// chart must hold.
pub(crate) fn text_width(text: &str, size: f64) -> f64 {
    f64::from(layout(text, size).1)
}

/// A bitmap backend whose text is set glyph by glyph on the font's baseline, anchored as the SVG anchors it.
pub(crate) struct Raster<'a>(pub BitMapBackend<'a>);

impl DrawingBackend for Raster<'_> {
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
    fn draw_pixel(
        &mut self,
        point: BackendCoord,
        color: BackendColor,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.draw_pixel(point, color)
    }
    fn draw_line<S: BackendStyle>(
        &mut self,
        from: BackendCoord,
        to: BackendCoord,
        style: &S,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.draw_line(from, to, style)
    }
    fn draw_rect<S: BackendStyle>(
        &mut self,
        upper_left: BackendCoord,
        bottom_right: BackendCoord,
        style: &S,
        fill: bool,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.draw_rect(upper_left, bottom_right, style, fill)
    }
    fn draw_path<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        path: I,
        style: &S,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.draw_path(path, style)
    }
    fn draw_circle<S: BackendStyle>(
        &mut self,
        center: BackendCoord,
        radius: u32,
        style: &S,
        fill: bool,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.draw_circle(center, radius, style, fill)
    }
    fn fill_polygon<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        vert: I,
        style: &S,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.fill_polygon(vert, style)
    }
    fn blit_bitmap(
        &mut self,
        pos: BackendCoord,
        size: (u32, u32),
        src: &[u8],
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.blit_bitmap(pos, size, src)
    }

    fn draw_text<T: BackendTextStyle>(
        &mut self,
        text: &str,
        style: &T,
        pos: BackendCoord,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        let color = style.color();
        if color.alpha == 0.0 {
            return Ok(());
        }
        let size = style.size();
        let (glyphs, width) = layout(text, size);
        let em = size as f32 / 1.24;
        // The SVG's anchors: text-anchor start/middle/end; dy 0.76em, 0.5ex, −0.5ex.
        let ex = em * 1120.0 / 2048.0;
        let dx = match style.anchor().h_pos {
            HPos::Left => 0.0,
            HPos::Center => -width / 2.0,
            HPos::Right => -width,
        };
        let dy = match style.anchor().v_pos {
            VPos::Top => 0.76 * em,
            VPos::Center => 0.5 * ex,
            VPos::Bottom => -0.5 * ex,
        };
        let transform = style.transform();
        let mut failed = None;
        for glyph in glyphs {
            let mut glyph = glyph;
            glyph.position.x += dx;
            glyph.position.y += dy;
            let Some(outline) = font().outline_glyph(glyph) else { continue };
            let bounds = outline.px_bounds();
            outline.draw(|x, y, coverage| {
                if failed.is_some() || coverage <= 0.0 {
                    return;
                }
                let (lx, ly) = (bounds.min.x as i32 + x as i32, bounds.min.y as i32 + y as i32);
                let (tx, ty) = transform.transform(lx, ly);
                let c = BackendColor { alpha: color.alpha * f64::from(coverage.min(1.0)), rgb: color.rgb };
                if let Err(e) = self.0.draw_pixel((pos.0 + tx, pos.1 + ty), c) {
                    failed = Some(e);
                }
            });
        }
        failed.map_or(Ok(()), Err)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The ink-weighted mean row of columns `x0..x1` in an RGB buffer `w` wide, and the lowest
    /// row with at least half ink.
    fn ink_rows(buf: &[u8], w: usize, x0: usize, x1: usize) -> (f64, usize) {
        let (mut sum, mut total, mut lowest) = (0.0, 0.0, 0);
        for y in 0..buf.len() / (3 * w) {
            for x in x0..x1 {
                let ink = f64::from(255 - buf[3 * (y * w + x)]);
                sum += ink * y as f64;
                total += ink;
                if ink >= 128.0 {
                    lowest = lowest.max(y);
                }
            }
        }
        assert!(total > 0.0, "no ink in columns {x0}..{x1}");
        (sum / total, lowest)
    }

    #[test]
    fn a_decimal_point_sits_on_the_baseline_of_its_digits() {
        use plotters::prelude::*;
        for size in [10.0, 13.0, 16.0, 22.0] {
            let (w, h) = (120usize, 40usize);
            let mut buf = vec![255u8; 3 * w * h];
            {
                let root = Raster(BitMapBackend::with_buffer(&mut buf, (w as u32, h as u32))).into_drawing_area();
                let style = TextStyle::from(("sans-serif", size).into_font()).color(&BLACK);
                root.draw_text("0.5", &style, (4, 8)).unwrap();
                root.present().unwrap();
            }
            let zero = text_width("0", size) as usize;
            let dot = text_width("0.", size) as usize;
            // The '0' ends where its advance ends; the '.' lies between the two advances.
            let (_, bottom_zero) = ink_rows(&buf, w, 4, 4 + zero - 1);
            let (dot_row, _) = ink_rows(&buf, w, 4 + zero, 4 + dot + 1);
            // DejaVu's period is 0.107 em tall and sits on the baseline: its middle is 0.054 em
            // (half a pixel at 10 px) above the digits' lowest row.
            let above = bottom_zero as f64 - dot_row;
            assert!(
                above < 0.054 * size / 1.24 + 0.75,
                "size {size}: the '.' is centred {above:.2} px above the digits' foot"
            );
        }
    }

    #[test]
    fn widths_add_up_and_grow_with_size() {
        assert!(text_width("", 13.0) == 0.0);
        let (a, b) = (text_width("ATT", 13.0), text_width("ATT", 26.0));
        assert!((b / a - 2.0).abs() < 1e-6, "{a} {b}");
        assert!(text_width("ATT.tfs.x", 13.0) > text_width("ATTtfsx", 13.0));
    }
}
