//! Error maps: a heat map of the per-pixel error of a test frame against the
//! reference, with a legend strip that gives its scale.
//!
//! 1. **What is mapped.** Each pixel's largest channel error
//!    ([`pixel_error`]), divided by the scale and clamped to [0, 1], through
//!    the [`viridis`] colour map (perceptually uniform, ordered in lightness,
//!    readable by colour-blind viewers and in grey scale).
//! 2. **Scale.** Given, or the largest error of the frame's finite pixels.
//!    A frame without error maps uniformly to the bottom colour, and the
//!    legend says 0.
//! 3. **Non-finite pixels** (a NaN or infinity in either frame) are painted
//!    [`NON_FINITE_COLOUR`], outside the colour map, and do not set the
//!    scale: one NaN would otherwise wash the rest of the map out.
//! 4. **Layout.** The map keeps the frame's pixels one to one at the top
//!    left; a legend strip of [`legend_height`] rows sits below it: a
//!    gradient bar, ticks at 0, half and full scale, and their labels in the
//!    bundled font (DejaVu Sans, drawn through `ab_glyph`, [`super::text`]).
//!    The image is widened (with the legend background) when the frame is
//!    too narrow for the labels; see [`error_map_size`]. Text and strip grow
//!    with wide frames so that they stay readable.
//! 5. **Overflow maps** ([`overflow_map`]) use the same layout for a
//!    count per pixel (fragments merged, tailed or dropped by a strategy
//!    with bounded layers): viridis from 1 to the largest count, pixels
//!    with none painted [`NO_OVERFLOW_COLOUR`], integer labels.
//! 6. **Without the `plots` feature** (no font in the build) the labels are
//!    left out; bar and ticks stay, and the full-scale tick is the run's
//!    `max_abs` in `report.json` (unless a scale was given).

use super::metrics::{check_same_size, pixel_error};
#[cfg(feature = "plots")]
use super::text;
use crate::error::{Error, Result};
use crate::frame::Frame;
use image::{Rgba, RgbaImage};

/// Background of the legend strip (and of any widening of the image).
pub const LEGEND_BACKGROUND: Rgba<u8> = Rgba([24, 24, 24, 255]);
/// Colour of ticks and labels.
pub const LEGEND_TEXT: Rgba<u8> = Rgba([235, 235, 235, 255]);
/// Colour of pixels whose error is not finite.
pub const NON_FINITE_COLOUR: Rgba<u8> = Rgba([255, 0, 255, 255]);
/// Colour of an overflow map's pixels where nothing overflowed.
pub const NO_OVERFLOW_COLOUR: Rgba<u8> = Rgba([0, 0, 0, 255]);

/// Viridis (van der Walt and Smith, matplotlib's default colour map), ten
/// sRGB control points at equal spacing from 0 to 1, interpolated linearly.
const VIRIDIS: [[u8; 3]; 10] = [
    [0x44, 0x01, 0x54],
    [0x48, 0x28, 0x78],
    [0x3E, 0x4A, 0x89],
    [0x31, 0x68, 0x8E],
    [0x26, 0x82, 0x8E],
    [0x1F, 0x9E, 0x89],
    [0x35, 0xB7, 0x79],
    [0x6D, 0xCD, 0x59],
    [0xB4, 0xDE, 0x2C],
    [0xFD, 0xE7, 0x25],
];

/// Frame widths per step of the legend's text scale (1 up to 255 pixels, 2 up to 511...).
const WIDTH_PER_TEXT_SCALE: u32 = 256;
/// Largest text scale.
const MAX_TEXT_SCALE: u32 = 4;
/// Narrowest legend, in pixels at text scale 1: room for "0", a middle and a
/// full-scale label such as "1.6e-2" and "3.1e-2", with margins.
const MIN_LEGEND_WIDTH: u32 = 128;
/// Legend geometry at text scale 1, in pixels.
const MARGIN: u32 = 4;
const BAR_HEIGHT: u32 = 10;
const TICK_LENGTH: u32 = 2;
const LABEL_GAP: u32 = 2;
/// Line height of the labels at text scale 1, pixels.
const LABEL_HEIGHT: u32 = 11;
/// Least gap between two labels at text scale 1, pixels.
const LABEL_SPACING: i64 = 6;

/// The viridis colour of `t` in [0, 1] (clamped; NaN gives the bottom colour).
pub fn viridis(t: f32) -> [u8; 3] {
    let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
    let pos = t * (VIRIDIS.len() - 1) as f32;
    let i = (pos.floor() as usize).min(VIRIDIS.len() - 2);
    let f = pos - i as f32;
    let (a, b) = (VIRIDIS[i], VIRIDIS[i + 1]);
    std::array::from_fn(|c| {
        (f32::from(a[c]) + (f32::from(b[c]) - f32::from(a[c])) * f).round() as u8
    })
}

/// Label of a tick value: `0`, or two significant digits in scientific
/// notation (`3.1e-2`).
pub fn format_tick(v: f64) -> String {
    if v == 0.0 {
        "0".into()
    } else {
        format!("{v:.1e}")
    }
}

fn text_scale(width: u32) -> u32 {
    (width / WIDTH_PER_TEXT_SCALE).clamp(1, MAX_TEXT_SCALE)
}

/// Rows of the legend strip below a map of a frame `width` pixels wide.
pub fn legend_height(width: u32) -> u32 {
    (2 * MARGIN + BAR_HEIGHT + TICK_LENGTH + LABEL_GAP + LABEL_HEIGHT) * text_scale(width)
}

/// Size of the error map of a `width` x `height` frame: at least the frame's
/// width (more when the legend needs it), and the frame's height plus
/// [`legend_height`].
pub fn error_map_size(width: u32, height: u32) -> (u32, u32) {
    (
        width.max(MIN_LEGEND_WIDTH * text_scale(width)),
        height + legend_height(width),
    )
}

/// The error map of `test` against `reference` (see the module docs).
///
/// `scale`: the error shown as the top colour; `None` takes the largest
/// finite error of the frame. Errors when the frames differ in size or the
/// scale is not a positive finite number.
pub fn error_map(test: &Frame, reference: &Frame, scale: Option<f32>) -> Result<RgbaImage> {
    check_same_size(test, reference)?;
    if let Some(s) = scale {
        if !(s.is_finite() && s > 0.0) {
            return Err(Error::InvalidOption {
                option: "error scale",
                message: format!("{s} is not a positive finite number"),
            });
        }
    }
    let errors: Vec<Option<f64>> = test
        .pixels
        .iter()
        .zip(&reference.pixels)
        .map(|(t, r)| {
            let finite = t.iter().chain(r).all(|v| v.is_finite());
            finite.then(|| pixel_error(*t, *r))
        })
        .collect();
    heat_map(&errors, test.width, test.height, scale.map(f64::from))
}

/// The error map of per-pixel errors (row-major, `width` x `height`;
/// `None` for a non-finite pixel) with the top colour at `scale`, or at the
/// largest error when `None`: [`error_map`] from errors already measured
/// (an orbit's animation maps every frame at one scale). Errors when the
/// count does not match the size.
pub fn heat_map(
    errors: &[Option<f64>],
    width: u32,
    height: u32,
    scale: Option<f64>,
) -> Result<RgbaImage> {
    one_per_pixel(errors.len(), width, height, "error map", "errors")?;
    let max = scale.unwrap_or_else(|| errors.iter().flatten().copied().fold(0.0, f64::max));
    let (w, h) = (width, height);
    let (out_w, out_h) = error_map_size(w, h);
    let mut img = RgbaImage::from_pixel(out_w, out_h, LEGEND_BACKGROUND);
    for (i, e) in errors.iter().enumerate() {
        let colour = match e {
            Some(e) => {
                let t = if max > 0.0 { (e / max).min(1.0) } else { 0.0 };
                let [r, g, b] = viridis(t as f32);
                Rgba([r, g, b, 255])
            }
            None => NON_FINITE_COLOUR,
        };
        img.put_pixel(i as u32 % w, i as u32 / w, colour);
    }
    draw_legend(&mut img, h, text_scale(w), max, format_tick)?;
    Ok(img)
}

/// Checks that `len` values (`what`, for the error of `option`) are one
/// per pixel of a `width` x `height` frame.
fn one_per_pixel(
    len: usize,
    width: u32,
    height: u32,
    option: &'static str,
    what: &str,
) -> Result<()> {
    let pixels = width as usize * height as usize;
    if len != pixels {
        return Err(Error::option(
            option,
            format!("{len} {what} for a {width}x{height} frame ({pixels} pixels)"),
        ));
    }
    Ok(())
}

/// The overflow map of a `width` x `height` frame from its per-pixel counts
/// (`Frame::overflow_map`): rule 5 of the module docs. Errors when the
/// counts do not have one entry per pixel.
pub fn overflow_map(counts: &[u32], width: u32, height: u32) -> Result<RgbaImage> {
    one_per_pixel(counts.len(), width, height, "overflow map", "counts")?;
    let max = counts.iter().copied().max().unwrap_or(0);
    let (out_w, out_h) = error_map_size(width, height);
    let mut img = RgbaImage::from_pixel(out_w, out_h, LEGEND_BACKGROUND);
    for (i, &n) in counts.iter().enumerate() {
        let colour = if n == 0 {
            NO_OVERFLOW_COLOUR
        } else {
            // 1 at the bottom of the map, the largest count at the top.
            let t = if max > 1 {
                (n - 1) as f32 / (max - 1) as f32
            } else {
                1.0
            };
            let [r, g, b] = viridis(t);
            Rgba([r, g, b, 255])
        };
        img.put_pixel(i as u32 % width, i as u32 / width, colour);
    }
    draw_legend(&mut img, height, text_scale(width), f64::from(max), |v| {
        format!("{}", v.round() as u64)
    })?;
    Ok(img)
}

/// Draws the legend strip, whose top row is `top`, for a scale of `max`,
/// tick values written by `fmt`.
fn draw_legend(
    img: &mut RgbaImage,
    top: u32,
    s: u32,
    max: f64,
    fmt: fn(f64) -> String,
) -> Result<()> {
    let (m, s64) = (i64::from(MARGIN * s), i64::from(s));
    let x0 = m;
    let x1 = i64::from(img.width()) - m;
    let bar_top = i64::from(top) + m;
    let bar_h = i64::from(BAR_HEIGHT * s);
    let span = (x1 - x0 - 1).max(1);
    for x in x0..x1 {
        let [r, g, b] = viridis((x - x0) as f32 / span as f32);
        fill_rect(img, x, bar_top, 1, bar_h, Rgba([r, g, b, 255]));
    }

    let tick_top = bar_top + bar_h;
    let label_top = tick_top + i64::from((TICK_LENGTH + LABEL_GAP) * s);
    let tick_x = |f: f64| x0 + (f * span as f64).round() as i64;
    let mut ticks = vec![(0.0, fmt(0.0))];
    if max > 0.0 {
        ticks.push((1.0, fmt(max)));
        ticks.push((0.5, fmt(max * 0.5)));
    }
    // Labels are placed left to right without overlap: the first at the
    // bar's left end, the full-scale one ending at its right end, the middle
    // one centred when it fits between them.
    let mut placed: Vec<(i64, i64)> = Vec::new();
    for (f, label) in ticks {
        let x = tick_x(f);
        let tw = i64::from(label_width(&label, s)?);
        let lx = (x - tw / 2).clamp(x0, (x1 - tw).max(x0));
        let gap = LABEL_SPACING * s64;
        if placed
            .iter()
            .any(|&(a, b)| lx < b + gap && a < lx + tw + gap)
        {
            continue;
        }
        placed.push((lx, lx + tw));
        fill_rect(
            img,
            (x - s64 / 2).clamp(x0, (x1 - s64).max(x0)),
            tick_top,
            s64,
            i64::from(TICK_LENGTH * s),
            LEGEND_TEXT,
        );
        draw_label(img, lx, label_top, &label, s)?;
    }
    Ok(())
}

/// Width of a label at text scale `s`.
#[cfg(feature = "plots")]
fn label_width(label: &str, s: u32) -> Result<u32> {
    text::text_width(label, (LABEL_HEIGHT * s) as f32)
}

/// Draws a label with its top left at (`x`, `y`) at text scale `s`.
#[cfg(feature = "plots")]
fn draw_label(img: &mut RgbaImage, x: i64, y: i64, label: &str, s: u32) -> Result<()> {
    text::draw_text(img, x, y, label, (LABEL_HEIGHT * s) as f32, LEGEND_TEXT)
}

/// Without a font, labels take no room (rule 5).
#[cfg(not(feature = "plots"))]
fn label_width(_label: &str, _s: u32) -> Result<u32> {
    Ok(0)
}

/// Without a font, labels are left out (rule 5).
#[cfg(not(feature = "plots"))]
fn draw_label(_img: &mut RgbaImage, _x: i64, _y: i64, _label: &str, _s: u32) -> Result<()> {
    Ok(())
}

/// Fills the `w` x `h` rectangle at (`x`, `y`), clipped to `img`.
fn fill_rect(img: &mut RgbaImage, x: i64, y: i64, w: i64, h: i64, colour: Rgba<u8>) {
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
