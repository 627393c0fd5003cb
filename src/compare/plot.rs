//! Draws a [`Plot`] (plain data series on log-log axes, see
//! [`super::series`]) with `plotters` into SVG text ([`svg`]) or an RGB
//! bitmap ([`png`]). It knows nothing of the studies that fill the plots in
//! (`oit sweep`: error against time; `--scale`: time against fragments).
//!
//! Design rules:
//!
//! 1. **No system fonts.** Text is drawn by plotters' `ab_glyph` back end
//!    from DejaVu Sans, bundled in `assets/fonts/` (licence beside it) and
//!    registered as `sans-serif` on first use. The rejected alternative,
//!    plotters' `ttf` feature, looks fonts up through font-kit and
//!    fontconfig, which a bare machine or CI image does not have. The font
//!    table is plotters' own process-wide one: registering the same
//!    bundled bytes again is harmless, so no state of ours is global. SVG
//!    names the family `sans-serif` and leaves drawing to the viewer.
//! 2. **Log axes need positive values.** A study moves a value of 0 to a
//!    floor of its own and says so in its header (the sweep's RMSE of an
//!    exact strategy); non-positive values do not set the ranges.
//! 3. **Encoding.** The bitmap is drawn into a buffer and encoded as PNG
//!    by our own `image` crate (plotters' encoder would pull in a second,
//!    older `image`).
//! 4. **Labels do not overlap** where that can be helped: each marker's
//!    label takes the first of a list of places around it that covers no
//!    marker or label already drawn, points marked `first` (the sweep's
//!    Pareto front) choosing first; a label placed away from its marker gets
//!    a leader line.

use super::series::{Colour, Corner, Marker, Plot, Tone};
use super::text::FONT;
use crate::error::{Error, Result};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::Path;

/// Registers the bundled font as plotters' `sans-serif` (idempotent).
fn register_font() -> Result<()> {
    static ONCE: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    let ok = *ONCE.get_or_init(|| {
        plotters::style::register_font("sans-serif", FontStyle::Normal, FONT).is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err(Error::Plot(
            "the bundled font assets/fonts/DejaVuSans.ttf does not parse".into(),
        ))
    }
}

fn plot_err(e: impl std::fmt::Display) -> Error {
    Error::Plot(e.to_string())
}

fn rgb(c: Colour) -> RGBColor {
    RGBColor(c[0], c[1], c[2])
}

/// A tick label of a log axis: only at mantissas 1, 2 and 5, so that the
/// light lines between stay unlabelled.
#[allow(clippy::neg_cmp_op_on_partial_ord)] // NaN must take the first branch
fn log_tick(v: f64) -> String {
    if !(v > 0.0) {
        return String::new();
    }
    let e = v.log10().floor();
    let m = v / 10f64.powf(e);
    let m_round = m.round();
    if (m - m_round).abs() > 1e-6 * m || ![1.0, 2.0, 5.0].contains(&m_round) {
        return String::new();
    }
    if (0.01..1e5).contains(&v) {
        // Enough digits for 0.01, 0.02, 0.05 and no more.
        let s = format!("{v:.2}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        format!("{}e{}", m_round, e as i32)
    }
}

/// A log range covering `values` (positive) with a margin of `pad` times,
/// starting at a power of ten (plotters labels a log axis from the first
/// power of ten in range, so a range starting above one has no low labels).
fn log_range(values: impl Iterator<Item = f64>, pad: f64) -> std::ops::Range<f64> {
    let (lo, hi) = values
        .filter(|v| *v > 0.0 && v.is_finite())
        .fold((f64::INFINITY, 0.0f64), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    if !lo.is_finite() {
        return 0.1..10.0;
    }
    // Just below the power of ten: plotters finds its first key point with
    // `ceil(ln(start) / ln(10))`, which rounding can push one decade up.
    let lo = 10f64.powf((lo / pad).log10().floor()) * 0.999;
    lo..(hi * pad).max(lo * 10.0)
}

/// A marker of `shape` and `colour` at `at`, filled or hollow.
fn marker<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    at: (i32, i32),
    shape: Marker,
    colour: Colour,
    filled: bool,
    r: i32,
) -> std::result::Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let c = rgb(colour);
    let style = if filled {
        c.filled()
    } else {
        c.stroke_width(2)
    };
    match shape {
        Marker::Circle => area.draw(&Circle::new(at, r, style)),
        // plotters' `TriangleMarker` always fills: a hollow one is its outline.
        Marker::Triangle if filled => area.draw(&TriangleMarker::new(at, r + 2, style)),
        Marker::Triangle => {
            let corner = |deg: f64| {
                let (s, c) = deg.to_radians().sin_cos();
                let size = f64::from(r + 2);
                (
                    (c * size + f64::from(at.0)).ceil() as i32,
                    (s * size + f64::from(at.1)).ceil() as i32,
                )
            };
            let (a, b, c) = (corner(-90.0), corner(-210.0), corner(-330.0));
            area.draw(&PathElement::new(vec![a, b, c, a], style))
        }
        Marker::Square => area.draw(&Rectangle::new(
            [(at.0 - r, at.1 - r), (at.0 + r, at.1 + r)],
            style,
        )),
    }
}

/// The outline of a marker shape of radius `r` around (0, 0), for legends:
/// a 16-gon for a circle, a triangle, a square; empty for `r = 0`.
fn shape_outline(shape: Marker, r: i32) -> Vec<(i32, i32)> {
    if r == 0 {
        return Vec::new();
    }
    let rf = f64::from(r);
    let poly = |n: usize, phase: f64, scale: f64| -> Vec<(i32, i32)> {
        (0..n)
            .map(|i| {
                let a = phase + std::f64::consts::TAU * i as f64 / n as f64;
                (
                    (rf * scale * a.cos()).round() as i32,
                    (rf * scale * a.sin()).round() as i32,
                )
            })
            .collect()
    };
    match shape {
        Marker::Circle => poly(16, 0.0, 1.0),
        Marker::Triangle => poly(3, -std::f64::consts::FRAC_PI_2, 1.3),
        Marker::Square => vec![(-r, -r), (r, -r), (r, r), (-r, r)],
    }
}

type Box2 = (i32, i32, i32, i32);

fn overlaps(a: Box2, b: Box2) -> bool {
    a.0 < b.2 && b.0 < a.2 && a.1 < b.3 && b.1 < a.3
}

fn overlap_area(a: Box2, b: Box2) -> i64 {
    let w = (a.2.min(b.2) - a.0.max(b.0)).max(0) as i64;
    let h = (a.3.min(b.3) - a.1.max(b.1)).max(0) as i64;
    w * h
}

/// The chart: log-log axes over `xr` x `yr` with the house grid, tick
/// labels and axis descriptions.
#[allow(clippy::type_complexity)]
fn log_log_chart<'a, DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    xr: std::ops::Range<f64>,
    yr: std::ops::Range<f64>,
    x_desc: &str,
    y_desc: &str,
) -> std::result::Result<
    ChartContext<'a, DB, Cartesian2d<LogCoord<f64>, LogCoord<f64>>>,
    DrawingAreaErrorKind<DB::ErrorType>,
> {
    let mut chart = ChartBuilder::on(area)
        .margin(20)
        .margin_right(40)
        .x_label_area_size(55)
        .y_label_area_size(80)
        .build_cartesian_2d(xr.log_scale(), yr.log_scale())?;
    chart
        .configure_mesh()
        .x_labels(30)
        .y_labels(30)
        .x_label_formatter(&|v| log_tick(*v))
        .y_label_formatter(&|v| log_tick(*v))
        .x_desc(x_desc)
        .y_desc(y_desc)
        .label_style(("sans-serif", 15))
        .axis_desc_style(("sans-serif", 17))
        .light_line_style(WHITE)
        .bold_line_style(RGBColor(225, 225, 225))
        .draw()?;
    Ok(chart)
}

/// Places and draws the texts of the points at pixels `px` (rule 4):
/// `first` points choose first.
fn draw_labels<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    plot_box: Box2,
    points: &[(&super::series::Point, (i32, i32))],
    r: i32,
) -> std::result::Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let mut taken: Vec<Box2> = points
        .iter()
        .map(|&(_, (x, y))| (x - r - 1, y - r - 1, x + r + 2, y + r + 2))
        .collect();
    let font = ("sans-serif", 13)
        .into_font()
        .color(&RGBColor(30, 30, 30))
        .pos(Pos::new(HPos::Left, VPos::Top));
    let mut order: Vec<usize> = (0..points.len()).collect();
    order.sort_by_key(|&i| !points[i].0.first);
    for i in order {
        let (p, (x, y)) = points[i];
        let Some(text) = &p.text else { continue };
        let (w, h) = root.estimate_text_size(text, &font)?;
        let (w, h) = (w as i32, h as i32);
        let g = r + 3;
        let mut candidates = Vec::new();
        for d in [0, 1, 2, 3] {
            let s = d * (h + 2);
            candidates.extend([
                (x + g, y - h / 2 - s),
                (x + g, y - h / 2 + s),
                (x - g - w, y - h / 2 - s),
                (x - g - w, y - h / 2 + s),
                (x - w / 2, y - g - h - s),
                (x - w / 2, y + g + s),
            ]);
        }
        let boxed = |(cx, cy): (i32, i32)| (cx - 1, cy - 1, cx + w + 1, cy + h + 1);
        let inside = |b: Box2| {
            b.0 >= plot_box.0 && b.1 >= plot_box.1 && b.2 <= plot_box.2 && b.3 <= plot_box.3
        };
        let cost = |c: (i32, i32)| -> i64 {
            let b = boxed(c);
            let out = if inside(b) { 0 } else { 1 << 40 };
            out + taken.iter().map(|t| overlap_area(*t, b)).sum::<i64>()
        };
        let best = candidates
            .iter()
            .copied()
            .find(|&c| inside(boxed(c)) && !taken.iter().any(|t| overlaps(*t, boxed(c))))
            .unwrap_or_else(|| {
                candidates
                    .iter()
                    .copied()
                    .min_by_key(|&c| cost(c))
                    .expect("candidates are not empty")
            });
        let b = boxed(best);
        let near = (best.1 - (y - h / 2)).abs() <= 1 || b.3 == y - g + 1 || b.1 == y + g - 1;
        if !near {
            // Leader line from the marker to the label's nearest edge.
            let lx = x.clamp(b.0, b.2);
            let ly = y.clamp(b.1, b.3);
            root.draw(&PathElement::new(
                vec![(x, y), (lx, ly)],
                RGBColor(160, 160, 160).stroke_width(1),
            ))?;
        }
        root.draw(&Text::new(text.clone(), best, font.clone()))?;
        taken.push(b);
    }
    Ok(())
}

/// Draws `plot` on `root`.
fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    plot: &Plot,
) -> std::result::Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    root.fill(&WHITE)?;
    let (title, sub) = root.split_vertically(plot.header_height);
    for line in &plot.header {
        let colour = match line.tone {
            Tone::Title => BLACK,
            Tone::Caption => RGBColor(60, 60, 60),
            Tone::Warning => RGBColor(160, 40, 40),
        };
        title.draw(&Text::new(
            line.text.clone(),
            (20, line.top),
            ("sans-serif", line.size).into_font().color(&colour),
        ))?;
    }

    let all = || plot.series.iter().flat_map(|s| s.points.iter());
    let xr = log_range(all().map(|p| p.x), plot.x_pad);
    let yr = log_range(all().map(|p| p.y).chain(plot.y_also), plot.y_pad);
    let mut chart = log_log_chart(&sub, xr.clone(), yr, &plot.x_desc, &plot.y_desc)?;

    if let Some((x0, y0)) = plot.proportional_guide {
        let guide = [xr.start, xr.end].map(|x| (x, y0 * x / x0));
        chart.draw_series(DashedLineSeries::new(
            guide,
            6,
            4,
            RGBColor(150, 150, 150).stroke_width(1),
        ))?;
    }
    if let Some(front) = &plot.front {
        // A staircase, fastest first.
        let mut front = front.clone();
        front.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut stairs = Vec::new();
        for (i, p) in front.iter().enumerate() {
            if i > 0 {
                stairs.push((p.0, front[i - 1].1));
            }
            stairs.push(*p);
        }
        let front_style = RGBColor(90, 90, 90).stroke_width(2);
        chart
            .draw_series(std::iter::once(PathElement::new(stairs, front_style)))?
            .label("Pareto front")
            .legend(move |(x, y)| PathElement::new(vec![(x - 10, y), (x + 10, y)], front_style));
    }

    let r = plot.marker_radius;
    for s in &plot.series {
        let c = rgb(s.colour);
        let (shape, filled, joined) = (s.marker, s.filled, s.joined);
        let line = c.stroke_width(2);
        let pts: Vec<(f64, f64)> = if joined {
            s.points.iter().map(|p| (p.x, p.y)).collect()
        } else {
            Vec::new()
        };
        chart
            .draw_series(LineSeries::new(pts, line))?
            .label(s.label.clone())
            .legend(move |(x, y)| {
                let stroke = if joined {
                    vec![(-12, 0), (12, 0)]
                } else {
                    Vec::new()
                };
                // Hollow: a white shape inside the coloured one.
                let inner = if filled { 0 } else { 3 };
                EmptyElement::at((x, y))
                    + PathElement::new(stroke, line)
                    + Polygon::new(shape_outline(shape, r + 1), c.filled())
                    + Polygon::new(shape_outline(shape, inner), WHITE.filled())
            });
    }

    // Markers, then their texts placed around them.
    let points: Vec<(&super::series::Point, (i32, i32))> = plot
        .series
        .iter()
        .flat_map(|s| s.points.iter())
        .map(|p| (p, chart.backend_coord(&(p.x, p.y))))
        .collect();
    for s in &plot.series {
        for p in &s.points {
            let at = chart.backend_coord(&(p.x, p.y));
            marker(root, at, s.marker, s.colour, s.filled, r)?;
        }
    }
    let plot_box = {
        let (xs, ys) = chart.plotting_area().get_pixel_range();
        (xs.start, ys.start, xs.end, ys.end)
    };
    draw_labels(root, plot_box, &points, r)?;

    chart
        .configure_series_labels()
        .position(match plot.legend {
            Corner::UpperLeft => SeriesLabelPosition::UpperLeft,
            Corner::LowerLeft => SeriesLabelPosition::LowerLeft,
        })
        .label_font(("sans-serif", 15))
        .background_style(WHITE.mix(0.9))
        .border_style(RGBColor(150, 150, 150))
        .draw()?;
    root.present()
}

/// `plot` as SVG text.
pub fn svg(plot: &Plot) -> Result<String> {
    register_font()?;
    let mut s = String::new();
    {
        let root = SVGBackend::with_string(&mut s, plot.size).into_drawing_area();
        draw(&root, plot).map_err(plot_err)?;
    }
    Ok(s)
}

/// `plot` as an RGB bitmap of `plot.size`.
pub fn png(plot: &Plot) -> Result<image::RgbImage> {
    register_font()?;
    let (w, h) = plot.size;
    let mut buf = vec![255u8; w as usize * h as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut buf, plot.size).into_drawing_area();
        draw(&root, plot).map_err(plot_err)?;
    }
    Ok(image::RgbImage::from_raw(w, h, buf).expect("the buffer has the image's size"))
}

/// Saves `img` as PNG at `path`.
pub fn save_png(img: &image::RgbImage, path: &Path) -> Result<()> {
    img.save(path).map_err(|e| Error::Image {
        path: path.to_owned(),
        message: e.to_string(),
    })
}
