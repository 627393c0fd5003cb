//! A tiny built-in 5x7 bitmap font for the labels of error-map legends, so
//! that text renders without system fonts or a font crate.
//!
//! Each glyph is seven rows of five bits, the most significant of the five
//! being the leftmost column. The set covers what tick labels need (digits,
//! `.`, `e`, `-`, `+`) and a few lower-case letters for short captions
//! (`max abs err`, `nan`, `inf`). A character outside the set draws as a
//! hollow box, so that a missing glyph is visible rather than silently blank.

use image::{Rgba, RgbaImage};

/// Glyph width in font pixels.
pub const GLYPH_WIDTH: u32 = 5;
/// Glyph height in font pixels.
pub const GLYPH_HEIGHT: u32 = 7;
/// Horizontal distance from one glyph to the next, in font pixels (one column of space).
pub const ADVANCE: u32 = GLYPH_WIDTH + 1;

/// Drawn for characters that have no glyph.
const MISSING: [u8; 7] = [0x1F, 0x11, 0x11, 0x11, 0x11, 0x11, 0x1F];

/// The rows of `c`'s glyph, or `None` when the font lacks it.
pub fn glyph(c: char) -> Option<[u8; 7]> {
    let rows = match c {
        '0' => [0x0E, 0x11, 0x13, 0x15, 0x19, 0x11, 0x0E],
        '1' => [0x04, 0x0C, 0x04, 0x04, 0x04, 0x04, 0x0E],
        '2' => [0x0E, 0x11, 0x01, 0x02, 0x04, 0x08, 0x1F],
        '3' => [0x1F, 0x02, 0x04, 0x02, 0x01, 0x11, 0x0E],
        '4' => [0x02, 0x06, 0x0A, 0x12, 0x1F, 0x02, 0x02],
        '5' => [0x1F, 0x10, 0x1E, 0x01, 0x01, 0x11, 0x0E],
        '6' => [0x06, 0x08, 0x10, 0x1E, 0x11, 0x11, 0x0E],
        '7' => [0x1F, 0x01, 0x02, 0x04, 0x08, 0x08, 0x08],
        '8' => [0x0E, 0x11, 0x11, 0x0E, 0x11, 0x11, 0x0E],
        '9' => [0x0E, 0x11, 0x11, 0x0F, 0x01, 0x02, 0x0C],
        '.' => [0x00, 0x00, 0x00, 0x00, 0x00, 0x0C, 0x0C],
        '-' => [0x00, 0x00, 0x00, 0x0E, 0x00, 0x00, 0x00],
        '+' => [0x00, 0x04, 0x04, 0x1F, 0x04, 0x04, 0x00],
        ':' => [0x00, 0x0C, 0x0C, 0x00, 0x0C, 0x0C, 0x00],
        ' ' => [0x00; 7],
        'a' => [0x00, 0x00, 0x0E, 0x01, 0x0F, 0x11, 0x0F],
        'b' => [0x10, 0x10, 0x16, 0x19, 0x11, 0x11, 0x1E],
        'd' => [0x01, 0x01, 0x0D, 0x13, 0x11, 0x11, 0x0F],
        'e' => [0x00, 0x00, 0x0E, 0x11, 0x1F, 0x10, 0x0E],
        'f' => [0x06, 0x09, 0x08, 0x1C, 0x08, 0x08, 0x08],
        'i' => [0x04, 0x00, 0x0C, 0x04, 0x04, 0x04, 0x0E],
        'l' => [0x0C, 0x04, 0x04, 0x04, 0x04, 0x04, 0x0E],
        'm' => [0x00, 0x00, 0x1A, 0x15, 0x15, 0x11, 0x11],
        'n' => [0x00, 0x00, 0x16, 0x19, 0x11, 0x11, 0x11],
        'o' => [0x00, 0x00, 0x0E, 0x11, 0x11, 0x11, 0x0E],
        'r' => [0x00, 0x00, 0x16, 0x19, 0x10, 0x10, 0x10],
        's' => [0x00, 0x00, 0x0E, 0x10, 0x0E, 0x01, 0x1E],
        't' => [0x08, 0x08, 0x1C, 0x08, 0x08, 0x09, 0x06],
        'x' => [0x00, 0x00, 0x11, 0x0A, 0x04, 0x0A, 0x11],
        _ => return None,
    };
    Some(rows)
}

/// Width in image pixels of `text` drawn at integer `scale` (no trailing space).
pub fn text_width(text: &str, scale: u32) -> u32 {
    let n = text.chars().count() as u32;
    if n == 0 {
        0
    } else {
        (n * ADVANCE - 1) * scale
    }
}

/// Height in image pixels of a line drawn at integer `scale`.
pub fn text_height(scale: u32) -> u32 {
    GLYPH_HEIGHT * scale
}

/// Draws `text` with its top-left corner at (`x`, `y`), each font pixel a
/// `scale` x `scale` square of `colour`. Whatever falls outside `img` is clipped.
pub fn draw_text(img: &mut RgbaImage, x: i64, y: i64, text: &str, scale: u32, colour: Rgba<u8>) {
    let s = i64::from(scale.max(1));
    for (i, c) in text.chars().enumerate() {
        let rows = glyph(c).unwrap_or(MISSING);
        let gx = x + i as i64 * i64::from(ADVANCE) * s;
        for (row, bits) in rows.iter().enumerate() {
            for col in 0..GLYPH_WIDTH {
                if bits & (1 << (GLYPH_WIDTH - 1 - col)) == 0 {
                    continue;
                }
                let px = gx + i64::from(col) * s;
                let py = y + row as i64 * s;
                fill_rect(img, px, py, s, s, colour);
            }
        }
    }
}

/// Fills the `w` x `h` rectangle at (`x`, `y`), clipped to `img`.
pub fn fill_rect(img: &mut RgbaImage, x: i64, y: i64, w: i64, h: i64, colour: Rgba<u8>) {
    let x0 = x.max(0);
    let y0 = y.max(0);
    let x1 = (x + w).min(i64::from(img.width()));
    let y1 = (y + h).min(i64::from(img.height()));
    for py in y0..y1 {
        for px in x0..x1 {
            img.put_pixel(px as u32, py as u32, colour);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const ALL: &str = "0123456789.-+: abdefilmnorstx";

    #[test]
    fn glyphs_fit_five_columns_and_are_distinct() {
        let mut seen = Vec::new();
        for c in ALL.chars() {
            let g = glyph(c).expect("in the set");
            assert!(
                g.iter().all(|r| *r < 1 << GLYPH_WIDTH),
                "{c:?} is wider than 5"
            );
            assert!(!seen.contains(&g), "{c:?} looks like another glyph");
            seen.push(g);
        }
        assert!(glyph('Q').is_none());
    }

    #[test]
    fn draws_scaled_and_clipped() {
        let white = Rgba([255, 255, 255, 255]);
        let mut img = RgbaImage::new(20, 20);
        draw_text(&mut img, 1, 1, "1", 2, white);
        let lit = img.pixels().filter(|p| p.0 == white.0).count();
        let bits: u32 = glyph('1').unwrap().iter().map(|r| r.count_ones()).sum();
        assert_eq!(lit as u32, bits * 4);
        // Mostly outside: must not panic.
        draw_text(&mut img, -7, 15, "88", 3, white);
        assert_eq!(text_width("3.1e-2", 1), 35);
        assert_eq!(text_width("", 2), 0);
    }
}
