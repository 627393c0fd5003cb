//! Text from the bundled font (DejaVu Sans 2.37, `assets/fonts/`, licence
//! beside it), drawn through `ab_glyph` into RGBA images: the error-map
//! legend's labels. The plots register the same bytes with plotters
//! ([`super::plot`]), so every image of the crate is lettered alike and no
//! system font is ever looked up.
//!
//! Layout is one line, left to right: each glyph advances the pen by its
//! advance width plus the kerning with the one before it; the line's top is
//! the font's ascent above the baseline, its height ascent minus descent
//! (the [`PxScale`] height). Coverage is blended over what is there, so
//! grey text on a grey background stays grey.

use crate::error::{Error, Result};
use ab_glyph::{point, Font, FontRef, PxScale, ScaleFont};
use image::{Rgba, RgbaImage};

/// The bundled font's bytes.
pub static FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

fn font() -> Result<FontRef<'static>> {
    FontRef::try_from_slice(FONT).map_err(|e| {
        Error::Plot(format!(
            "the bundled font assets/fonts/DejaVuSans.ttf does not parse: {e}"
        ))
    })
}

/// The pen positions of `text`'s glyphs at `px` pixels line height, and the
/// pen position after the last one.
fn layout(font: &FontRef<'static>, text: &str, px: f32) -> (Vec<(ab_glyph::GlyphId, f32)>, f32) {
    let f = font.as_scaled(PxScale::from(px));
    let mut pen = 0.0f32;
    let mut prev = None;
    let mut out = Vec::with_capacity(text.len());
    for c in text.chars() {
        let id = f.glyph_id(c);
        if let Some(p) = prev {
            pen += f.kern(p, id);
        }
        out.push((id, pen));
        pen += f.h_advance(id);
        prev = Some(id);
    }
    (out, pen)
}

/// Width in pixels of `text` drawn at `px` pixels line height (the pen's
/// travel, rounded up).
pub fn text_width(text: &str, px: f32) -> Result<u32> {
    let (_, end) = layout(&font()?, text, px);
    Ok(end.ceil() as u32)
}

/// Draws `text` with the top left of its line at (`x`, `y`), `px` pixels
/// line height, in `colour`. Whatever falls outside `img` is clipped.
pub fn draw_text(
    img: &mut RgbaImage,
    x: i64,
    y: i64,
    text: &str,
    px: f32,
    colour: Rgba<u8>,
) -> Result<()> {
    let font = font()?;
    let scale = PxScale::from(px);
    let ascent = font.as_scaled(scale).ascent();
    let (glyphs, _) = layout(&font, text, px);
    for (id, pen) in glyphs {
        let glyph = id.with_scale_and_position(scale, point(x as f32 + pen, y as f32 + ascent));
        let Some(outline) = font.outline_glyph(glyph) else {
            continue; // a space: nothing to draw
        };
        let b = outline.px_bounds();
        outline.draw(|gx, gy, coverage| {
            let px = b.min.x as i64 + i64::from(gx);
            let py = b.min.y as i64 + i64::from(gy);
            if px < 0 || py < 0 || px >= i64::from(img.width()) || py >= i64::from(img.height()) {
                return;
            }
            let p = img.get_pixel_mut(px as u32, py as u32);
            let a = coverage.clamp(0.0, 1.0);
            for c in 0..3 {
                let v = f32::from(p.0[c]) * (1.0 - a) + f32::from(colour.0[c]) * a;
                p.0[c] = v.round() as u8;
            }
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    const BG: Rgba<u8> = Rgba([0, 0, 0, 255]);
    const INK: Rgba<u8> = Rgba([255, 255, 255, 255]);

    /// The columns and rows holding ink.
    fn inked(img: &RgbaImage) -> Option<(u32, u32, u32, u32)> {
        let lit: Vec<(u32, u32)> = img
            .enumerate_pixels()
            .filter(|(_, _, p)| p.0[0] > 0)
            .map(|(x, y, _)| (x, y))
            .collect();
        Some((
            lit.iter().map(|p| p.0).min()?,
            lit.iter().map(|p| p.1).min()?,
            lit.iter().map(|p| p.0).max()?,
            lit.iter().map(|p| p.1).max()?,
        ))
    }

    #[test]
    fn labels_land_where_placed_within_their_width_and_line() {
        for (text, px) in [("0", 11.0), ("3.1e-2", 11.0), ("8.8e-8", 22.0)] {
            let mut img = RgbaImage::from_pixel(120, 40, BG);
            draw_text(&mut img, 10, 5, text, px, INK).unwrap();
            let (x0, y0, x1, y1) = inked(&img).expect("something is drawn");
            let w = text_width(text, px).unwrap();
            // Glyph outlines sit inside their advance (side bearings >= 0 in
            // DejaVu Sans for these characters); one pixel of antialiasing.
            assert!(x0 >= 10 && x1 <= 10 + w, "{text}: x {x0}..{x1}, width {w}");
            assert!(y0 >= 5 && y1 <= 5 + px as u32, "{text}: y {y0}..{y1}");
            // Digits are at least half the line tall: the size is honoured.
            assert!(y1 - y0 >= px as u32 / 2, "{text}: {} rows", y1 - y0);
        }
        assert!(text_width("3.1e-2", 11.0).unwrap() > text_width("0", 11.0).unwrap());
        assert_eq!(text_width("", 11.0).unwrap(), 0);
    }

    #[test]
    fn different_labels_draw_differently_and_clip_quietly() {
        let draw = |t: &str| {
            let mut img = RgbaImage::from_pixel(60, 16, BG);
            draw_text(&mut img, 2, 2, t, 11.0, INK).unwrap();
            img
        };
        assert_ne!(draw("1.6e-2"), draw("1.9e-2"));
        let mut img = RgbaImage::from_pixel(8, 8, BG);
        draw_text(&mut img, -7, 4, "88", 30.0, INK).unwrap();
    }
}
