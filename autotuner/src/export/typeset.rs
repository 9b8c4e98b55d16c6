//! Text for the PNG plots: the embedded font (a DejaVu Sans subset, `assets/README.md`) and a
//! bitmap backend that sets text with it through `ab_glyph`.
//!
//! `plotters`' own `ab_glyph` renderer draws each glyph at the pen position without its left
//! side bearing, which spaces letters unevenly ("al titude"); [`Typeset`] places glyphs at
//! their outline bounds and puts the baseline where the SVG backend puts it (0.76 em below a
//! top anchor, 0.5 ex below a centred one, 0.5 ex above a bottom one), so a PNG and the SVG of
//! the same figure agree. Sizes follow `plotters`: a text of size s \[px\] has an em of s / 1.24.
//! The font is also registered with `plotters` (under the family the plots use), whose text
//! measurement the SVG backend's layout relies on.

use ab_glyph::{Font, FontRef, Glyph, PxScale, ScaleFont};
use plotters::prelude::{BitMapBackend, DrawingBackend};
use plotters_backend::text_anchor::{HPos, VPos};
use plotters_backend::{BackendColor, BackendCoord, BackendStyle, BackendTextStyle, DrawingErrorKind, FontStyle};
use std::sync::OnceLock;

/// The font file (DejaVu Sans 2.37, subset).
pub(super) static FONT: &[u8] = include_bytes!("../../assets/DejaVuSans-subset.ttf");

/// The em of a `plotters` text size s \[px\]: s / 1.24 (as both of its backends use it).
const EM_PER_SIZE: f32 = 1.0 / 1.24;
/// Baseline below a top anchor [em] (the SVG backend's `dy="0.76em"`).
const TOP_BASELINE: f32 = 0.76;
/// DejaVu Sans's x-height [em] (1120 of 2048 units): the SVG backend's `0.5ex` shifts.
const X_HEIGHT: f32 = 1120.0 / 2048.0;

/// The parsed font, or why it does not parse (it is checked in; a test parses it).
fn font() -> Result<&'static FontRef<'static>, String> {
    static PARSED: OnceLock<Result<FontRef<'static>, String>> = OnceLock::new();
    PARSED
        .get_or_init(|| FontRef::try_from_slice(FONT).map_err(|e| format!("the embedded font: {e}")))
        .as_ref()
        .map_err(Clone::clone)
}

/// Registers the font with `plotters` as `family` (once per process; later calls only report).
pub(super) fn register(family: &str) -> Result<(), String> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| plotters::style::register_font(family, FontStyle::Normal, FONT).is_ok());
    if ok {
        Ok(())
    } else {
        Err("the embedded font does not register".into())
    }
}

/// A [`BitMapBackend`] whose text is set with the embedded font (every other drawing call goes
/// to the bitmap unchanged).
pub(super) struct Typeset<'a> {
    inner: BitMapBackend<'a>,
    font: &'static FontRef<'static>,
}

type DrawResult<'a> = Result<(), DrawingErrorKind<<BitMapBackend<'a> as DrawingBackend>::ErrorType>>;

impl<'a> Typeset<'a> {
    /// Text on `inner`.
    pub(super) fn new(inner: BitMapBackend<'a>) -> Result<Self, String> {
        Ok(Typeset { inner, font: font()? })
    }

    /// The em \[px\] of `style`, its glyphs laid out from the pen at x = 0 on the baseline y = 0,
    /// and their advance width \[px\].
    fn layout<S: BackendTextStyle>(&self, text: &str, style: &S) -> (f32, Vec<Glyph>, f32) {
        let em = style.size() as f32 * EM_PER_SIZE;
        // ab_glyph's scale is the height ascent - descent [px], not the em.
        let units_per_em = self.font.units_per_em().unwrap_or(2048.0);
        let scale = PxScale::from(em * self.font.height_unscaled() / units_per_em);
        let scaled = self.font.as_scaled(scale);
        let mut glyphs = Vec::with_capacity(text.len());
        let mut pen = 0.0;
        let mut previous = None;
        for c in text.chars() {
            let id = scaled.glyph_id(c);
            if let Some(p) = previous {
                pen += scaled.kern(p, id);
            }
            glyphs.push(id.with_scale_and_position(scale, ab_glyph::point(pen, 0.0)));
            pen += scaled.h_advance(id);
            previous = Some(id);
        }
        (em, glyphs, pen)
    }
}

impl<'a> DrawingBackend for Typeset<'a> {
    type ErrorType = <BitMapBackend<'a> as DrawingBackend>::ErrorType;

    fn get_size(&self) -> (u32, u32) {
        self.inner.get_size()
    }

    fn ensure_prepared(&mut self) -> DrawResult<'a> {
        self.inner.ensure_prepared()
    }

    fn present(&mut self) -> DrawResult<'a> {
        self.inner.present()
    }

    fn draw_pixel(&mut self, point: BackendCoord, color: BackendColor) -> DrawResult<'a> {
        self.inner.draw_pixel(point, color)
    }

    fn draw_line<S: BackendStyle>(&mut self, from: BackendCoord, to: BackendCoord, style: &S) -> DrawResult<'a> {
        self.inner.draw_line(from, to, style)
    }

    fn draw_rect<S: BackendStyle>(
        &mut self,
        upper_left: BackendCoord,
        bottom_right: BackendCoord,
        style: &S,
        fill: bool,
    ) -> DrawResult<'a> {
        self.inner.draw_rect(upper_left, bottom_right, style, fill)
    }

    fn draw_path<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        path: I,
        style: &S,
    ) -> DrawResult<'a> {
        self.inner.draw_path(path, style)
    }

    fn draw_circle<S: BackendStyle>(
        &mut self,
        center: BackendCoord,
        radius: u32,
        style: &S,
        fill: bool,
    ) -> DrawResult<'a> {
        self.inner.draw_circle(center, radius, style, fill)
    }

    fn fill_polygon<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        vert: I,
        style: &S,
    ) -> DrawResult<'a> {
        self.inner.fill_polygon(vert, style)
    }

    fn blit_bitmap(&mut self, pos: BackendCoord, size: (u32, u32), src: &[u8]) -> DrawResult<'a> {
        self.inner.blit_bitmap(pos, size, src)
    }

    fn estimate_text_size<S: BackendTextStyle>(
        &self,
        text: &str,
        style: &S,
    ) -> Result<(u32, u32), DrawingErrorKind<Self::ErrorType>> {
        let (em, _, width) = self.layout(text, style);
        Ok((width.ceil() as u32, em.ceil() as u32))
    }

    fn draw_text<S: BackendTextStyle>(&mut self, text: &str, style: &S, pos: BackendCoord) -> DrawResult<'a> {
        let color = style.color();
        if color.alpha == 0.0 {
            return Ok(());
        }
        let (em, glyphs, width) = self.layout(text, style);
        let dx = match style.anchor().h_pos {
            HPos::Left => 0.0,
            HPos::Center => -0.5 * width,
            HPos::Right => -width,
        };
        let baseline = em
            * match style.anchor().v_pos {
                VPos::Top => TOP_BASELINE,
                VPos::Center => 0.5 * X_HEIGHT,
                VPos::Bottom => -0.5 * X_HEIGHT,
            };
        let transform = style.transform();
        let (w, h) = self.get_size();
        let mut result = Ok(());
        for glyph in glyphs {
            let Some(outline) = self.font.outline_glyph(glyph) else {
                continue;
            };
            let bounds = outline.px_bounds();
            let (ox, oy) = (
                (bounds.min.x + dx).round() as i32,
                (bounds.min.y + baseline).round() as i32,
            );
            outline.draw(|x, y, coverage| {
                let (tx, ty) = transform.transform(ox + x as i32, oy + y as i32);
                let (px, py) = (pos.0 + tx, pos.1 + ty);
                if result.is_ok() && px >= 0 && py >= 0 && (px as u32) < w && (py as u32) < h {
                    let ink = BackendColor {
                        alpha: color.alpha * f64::from(coverage.clamp(0.0, 1.0)),
                        rgb: color.rgb,
                    };
                    result = self.inner.draw_pixel((px, py), ink);
                }
            });
            if result.is_err() {
                break;
            }
        }
        result
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_embedded_font_covers_the_plots_characters() {
        let f = font().expect("parses");
        for c in (' '..='~').chain("°µ²×–—−≤≥≈".chars()) {
            assert_ne!(f.glyph_id(c).0, 0, "no glyph for {c:?}");
        }
        assert!(register("sans-serif").is_ok());
    }
}
