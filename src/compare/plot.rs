//! The plots of `oit sweep`, drawn with `plotters` into SVG text and RGB
//! bitmaps: error against time ([`sweep_svg`], [`sweep_png`]) and time
//! against fragments ([`scale_svg`], [`scale_png`]).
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
//! 2. **Log axes need positive values.** An RMSE of exactly 0 (an exact
//!    strategy) is drawn at [`RMSE_FLOOR`], which the caption states.
//! 3. **Encoding.** The bitmap is drawn into a buffer and encoded as PNG
//!    by our own `image` crate (plotters' encoder would pull in a second,
//!    older `image`).
//! 4. **Labels do not overlap** where that can be helped: each marker's
//!    label takes the first of a list of places around it that covers no
//!    marker or label already drawn, runs on the Pareto front choosing
//!    first; a label placed away from its marker gets a leader line.

use super::scale::Scale;
use super::sweep::{Sweep, SweepRun};
use crate::error::{Error, Result};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::Path;

/// Where an RMSE of 0 is drawn on the log axis.
pub const RMSE_FLOOR: f64 = 1e-8;

/// Size of the sweep plot, pixels.
pub const SWEEP_SIZE: (u32, u32) = (1400, 900);

/// Size of the scaling plot, pixels.
pub const SCALE_SIZE: (u32, u32) = (1100, 750);

/// The bundled font (DejaVu Sans 2.37, see `assets/fonts/LICENSE`).
static FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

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

/// Colour of a back end's markers.
fn backend_colour(backend: &str) -> RGBColor {
    match backend {
        "cpu" => RGBColor(31, 119, 180),
        "gpu" => RGBColor(214, 39, 40),
        _ => RGBColor(44, 160, 44),
    }
}

/// Colour of a strategy's line in the scaling plot.
fn strategy_colour(i: usize) -> RGBColor {
    const C: [RGBColor; 6] = [
        RGBColor(31, 119, 180),
        RGBColor(255, 127, 14),
        RGBColor(44, 160, 44),
        RGBColor(148, 103, 189),
        RGBColor(140, 86, 75),
        RGBColor(227, 119, 194),
    ];
    C[i % C.len()]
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

/// "N timed render(s)".
fn renders(n: usize) -> String {
    format!("{n} timed render{}", if n == 1 { "" } else { "s" })
}

/// The RMSE at which a run is drawn.
fn plotted_rmse(r: &SweepRun) -> f64 {
    r.measures.rmse.max(RMSE_FLOOR)
}

/// A marker of the back end's shape: circle for the CPU, triangle for the
/// GPU, square otherwise; filled for exact opacity, hollow for linear.
fn marker<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    at: (i32, i32),
    backend: &str,
    filled: bool,
    r: i32,
) -> std::result::Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let c = backend_colour(backend);
    let style = if filled {
        c.filled()
    } else {
        c.stroke_width(2)
    };
    match backend {
        "cpu" => area.draw(&Circle::new(at, r, style)),
        // plotters' `TriangleMarker` always fills: a hollow one is its outline.
        "gpu" if filled => area.draw(&TriangleMarker::new(at, r + 2, style)),
        "gpu" => {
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
        _ => area.draw(&Rectangle::new(
            [(at.0 - r, at.1 - r), (at.0 + r, at.1 + r)],
            style,
        )),
    }
}

/// The outline of a back end's marker shape of radius `r` around (0, 0),
/// for legends: a 16-gon for the CPU, a triangle for the GPU, a square
/// otherwise; empty for `r = 0`.
fn shape_outline(backend: &str, r: i32) -> Vec<(i32, i32)> {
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
    match backend {
        "cpu" => poly(16, 0.0, 1.0),
        "gpu" => poly(3, -std::f64::consts::FRAC_PI_2, 1.3),
        _ => vec![(-r, -r), (r, -r), (r, r), (-r, r)],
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

/// Draws the error-against-time plot of `sweep` on `root`.
/// Both plots' chart: log-log axes over `xr` x `yr` with the house grid,
/// tick labels and axis descriptions.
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

fn draw_sweep<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    sweep: &Sweep,
) -> std::result::Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    root.fill(&WHITE)?;
    let (title, sub) = root.split_vertically(88);
    title.draw(&Text::new(
        format!(
            "Error against time: {} at {}x{}, median of {}",
            sweep.scene,
            sweep.width,
            sweep.height,
            renders(sweep.repeat)
        ),
        (20, 10),
        ("sans-serif", 24).into_font().color(&BLACK),
    ))?;
    title.draw(&Text::new(
        format!(
            "RMSE against the CPU A-buffer with exact opacity. RMSE 0 (exact) is drawn at {RMSE_FLOOR:e}. \
             Filled: exact opacity, hollow: linearised. Labels name the strategy."
        ),
        (20, 42),
        ("sans-serif", 15).into_font().color(&RGBColor(60, 60, 60)),
    ))?;
    let skipped: Vec<String> = sweep
        .skipped
        .iter()
        .map(|s| format!("{} ({} runs: {})", s.backend, s.labels.len(), s.reason))
        .collect();
    if !skipped.is_empty() {
        title.draw(&Text::new(
            format!("Skipped: {}", skipped.join("; ")),
            (20, 64),
            ("sans-serif", 15).into_font().color(&RGBColor(160, 40, 40)),
        ))?;
    }

    let xr = log_range(sweep.runs.iter().map(|r| r.measures.time_ms), 1.5);
    let yr = log_range(sweep.runs.iter().map(plotted_rmse).chain([RMSE_FLOOR]), 3.0);
    let mut chart = log_log_chart(
        &sub,
        xr,
        yr,
        "median wall-clock time per frame (ms, log scale)",
        "RMSE (log scale)",
    )?;

    // Pareto front as a staircase, fastest first.
    let mut front: Vec<&SweepRun> = sweep.runs.iter().filter(|r| r.pareto).collect();
    front.sort_by(|a, b| a.measures.time_ms.total_cmp(&b.measures.time_ms));
    let mut stairs = Vec::new();
    for (i, r) in front.iter().enumerate() {
        if i > 0 {
            stairs.push((r.measures.time_ms, plotted_rmse(front[i - 1])));
        }
        stairs.push((r.measures.time_ms, plotted_rmse(r)));
    }
    let front_style = RGBColor(90, 90, 90).stroke_width(2);
    chart
        .draw_series(std::iter::once(PathElement::new(stairs, front_style)))?
        .label("Pareto front")
        .legend(move |(x, y)| PathElement::new(vec![(x - 10, y), (x + 10, y)], front_style));

    // Legend entries: one per back end and opacity model present.
    let mut keys: Vec<(String, bool)> = Vec::new();
    for r in &sweep.runs {
        let k = (r.measures.backend.clone(), r.measures.opacity == "exact");
        if !keys.contains(&k) {
            keys.push(k);
        }
    }
    for (backend, exact) in keys {
        let c = backend_colour(&backend);
        let shape = backend.clone();
        chart
            .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())?
            .label(format!(
                "{backend}, {} opacity",
                if exact { "exact" } else { "linear" }
            ))
            .legend(move |(x, y)| {
                // Hollow: a white shape inside the coloured one.
                let inner = if exact { 0 } else { 3 };
                EmptyElement::at((x, y))
                    + Polygon::new(shape_outline(&shape, 6), c.filled())
                    + Polygon::new(shape_outline(&shape, inner), WHITE.filled())
            });
    }

    // Markers, then labels placed around them.
    const R: i32 = 5;
    let px: Vec<(i32, i32)> = sweep
        .runs
        .iter()
        .map(|r| chart.backend_coord(&(r.measures.time_ms, plotted_rmse(r))))
        .collect();
    for (r, &p) in sweep.runs.iter().zip(&px) {
        marker(
            root,
            p,
            &r.measures.backend,
            r.measures.opacity == "exact",
            R,
        )?;
    }
    let plot_box = {
        let (xs, ys) = chart.plotting_area().get_pixel_range();
        (xs.start, ys.start, xs.end, ys.end)
    };
    let mut taken: Vec<Box2> = px
        .iter()
        .map(|&(x, y)| (x - R - 1, y - R - 1, x + R + 2, y + R + 2))
        .collect();
    let font = ("sans-serif", 13)
        .into_font()
        .color(&RGBColor(30, 30, 30))
        .pos(Pos::new(HPos::Left, VPos::Top));
    let mut order: Vec<usize> = (0..sweep.runs.len()).collect();
    order.sort_by_key(|&i| !sweep.runs[i].pareto);
    for i in order {
        let r = &sweep.runs[i];
        let text = match &r.auto_chosen {
            Some(c) => format!("{} ({c})", r.measures.strategy),
            None => r.measures.strategy.clone(),
        };
        let (w, h) = root.estimate_text_size(&text, &font)?;
        let (w, h) = (w as i32, h as i32);
        let (x, y) = px[i];
        let g = R + 3;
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
            let lx = (x).clamp(b.0, b.2);
            let ly = (y).clamp(b.1, b.3);
            root.draw(&PathElement::new(
                vec![(x, y), (lx, ly)],
                RGBColor(160, 160, 160).stroke_width(1),
            ))?;
        }
        root.draw(&Text::new(text, best, font.clone()))?;
        taken.push(b);
    }

    chart
        .configure_series_labels()
        // Lower left is fast and accurate: empty by the nature of the front.
        .position(SeriesLabelPosition::LowerLeft)
        .label_font(("sans-serif", 15))
        .background_style(WHITE.mix(0.9))
        .border_style(RGBColor(150, 150, 150))
        .draw()?;
    root.present()
}

/// Draws the time-against-fragments plot of `study` on `root`.
fn draw_scale<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    study: &Scale,
) -> std::result::Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    root.fill(&WHITE)?;
    let (title, sub) = root.split_vertically(70);
    title.draw(&Text::new(
        format!(
            "Time against fragments: {} scaled by {} ({})",
            study.scene,
            study.param,
            study
                .points
                .iter()
                .map(|p| p.value.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
        (20, 10),
        ("sans-serif", 22).into_font().color(&BLACK),
    ))?;
    title.draw(&Text::new(
        format!(
            "Median of {}, exact opacity. Dashed grey: a cost proportional to the fragments, through the first A-buffer point.",
            renders(study.repeat)
        ),
        (20, 40),
        ("sans-serif", 14).into_font().color(&RGBColor(60, 60, 60)),
    ))?;

    let x_of = |f: u64| (f as f64).max(1.0);
    let xr = log_range(study.points.iter().map(|p| x_of(p.fragments)), 1.3);
    let yr = log_range(
        study
            .points
            .iter()
            .flat_map(|p| p.runs.iter().map(|r| r.time_ms)),
        1.5,
    );
    let mut chart = log_log_chart(
        &sub,
        xr.clone(),
        yr.clone(),
        "translucent fragments in view (log scale)",
        "median wall-clock time per frame (ms, log scale)",
    )?;

    let mut series: Vec<(String, String)> = Vec::new();
    for p in &study.points {
        for r in &p.runs {
            let k = (r.backend.clone(), r.strategy.clone());
            if !series.contains(&k) {
                series.push(k);
            }
        }
    }
    // Slope-1 guide through the first A-buffer point.
    if let Some((f0, t0)) = study.points.iter().find_map(|p| {
        p.runs
            .iter()
            .find(|r| r.strategy == "abuffer")
            .map(|r| (x_of(p.fragments), r.time_ms))
    }) {
        let guide = [xr.start, xr.end].map(|x| (x, t0 * x / f0));
        chart.draw_series(DashedLineSeries::new(
            guide,
            6,
            4,
            RGBColor(150, 150, 150).stroke_width(1),
        ))?;
    }
    let strategies: Vec<String> = {
        let mut v: Vec<String> = Vec::new();
        for (_, s) in &series {
            if !v.contains(s) {
                v.push(s.clone());
            }
        }
        v
    };
    for (backend, strategy) in &series {
        let si = strategies.iter().position(|s| s == strategy).unwrap_or(0);
        let c = strategy_colour(si);
        let pts: Vec<(f64, f64)> = study
            .points
            .iter()
            .filter_map(|p| {
                p.runs
                    .iter()
                    .find(|r| &r.backend == backend && &r.strategy == strategy)
                    .map(|r| (x_of(p.fragments), r.time_ms))
            })
            .collect();
        let style = c.stroke_width(2);
        let b = backend.clone();
        chart
            .draw_series(LineSeries::new(pts.clone(), style))?
            .label(format!("{strategy} ({backend})"))
            .legend(move |(x, y)| {
                EmptyElement::at((x, y))
                    + PathElement::new(vec![(-12, 0), (12, 0)], style)
                    + Polygon::new(shape_outline(&b, 5), c.filled())
            });
        for p in pts {
            let at = chart.backend_coord(&p);
            match backend.as_str() {
                "cpu" => root.draw(&Circle::new(at, 4, c.filled()))?,
                _ => root.draw(&TriangleMarker::new(at, 6, c.filled()))?,
            }
        }
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .label_font(("sans-serif", 15))
        .background_style(WHITE.mix(0.9))
        .border_style(RGBColor(150, 150, 150))
        .draw()?;
    root.present()
}

fn svg(
    size: (u32, u32),
    draw: impl FnOnce(
        &DrawingArea<SVGBackend, Shift>,
    ) -> std::result::Result<(), DrawingAreaErrorKind<std::io::Error>>,
) -> Result<String> {
    register_font()?;
    let mut s = String::new();
    {
        let root = SVGBackend::with_string(&mut s, size).into_drawing_area();
        draw(&root).map_err(plot_err)?;
    }
    Ok(s)
}

fn png(
    size: (u32, u32),
    draw: impl FnOnce(
        &DrawingArea<BitMapBackend, Shift>,
    ) -> std::result::Result<
        (),
        DrawingAreaErrorKind<<BitMapBackend<'static> as DrawingBackend>::ErrorType>,
    >,
) -> Result<image::RgbImage> {
    register_font()?;
    let mut buf = vec![255u8; size.0 as usize * size.1 as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut buf, size).into_drawing_area();
        draw(&root).map_err(plot_err)?;
    }
    Ok(image::RgbImage::from_raw(size.0, size.1, buf).expect("the buffer has the image's size"))
}

/// The error-against-time plot of `sweep` as SVG text.
pub fn sweep_svg(sweep: &Sweep) -> Result<String> {
    svg(SWEEP_SIZE, |root| draw_sweep(root, sweep))
}

/// The error-against-time plot of `sweep` as an RGB bitmap of [`SWEEP_SIZE`].
pub fn sweep_png(sweep: &Sweep) -> Result<image::RgbImage> {
    png(SWEEP_SIZE, |root| draw_sweep(root, sweep))
}

/// The time-against-fragments plot of `study` as SVG text.
pub fn scale_svg(study: &Scale) -> Result<String> {
    svg(SCALE_SIZE, |root| draw_scale(root, study))
}

/// The time-against-fragments plot of `study` as an RGB bitmap of [`SCALE_SIZE`].
pub fn scale_png(study: &Scale) -> Result<image::RgbImage> {
    png(SCALE_SIZE, |root| draw_scale(root, study))
}

/// Saves `img` as PNG at `path`.
pub fn save_png(img: &image::RgbImage, path: &Path) -> Result<()> {
    img.save(path).map_err(|e| Error::Image {
        path: path.to_owned(),
        message: e.to_string(),
    })
}
