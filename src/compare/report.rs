//! The comparison report: what `report.json` holds, and the terminal table.
//!
//! # `report.json`
//!
//! One JSON object, written pretty-printed:
//!
//! | key | type | meaning |
//! |---|---|---|
//! | `scene` | string | the scene as the user named it (preset spec or file) |
//! | `width`, `height` | integer | frame size in pixels |
//! | `reference` | object | how the ground truth was rendered: `backend`, `strategy`, `opacity` (strings; always `cpu`, `abuffer`, `exact`) |
//! | `runs` | array | one object per compared render, in the order run |
//!
//! Each run, in this order (these ten fields are the contract: never removed
//! or renamed; consumers must ignore fields they do not know):
//!
//! | key | type | meaning |
//! |---|---|---|
//! | `label` | string | `<strategy>-<opacity>`, e.g. `peel:4-exact` |
//! | `backend` | string | `cpu` or `gpu` |
//! | `strategy` | string | as the CLI writes it: `abuffer`, `painter-object`, `painter-triangle`, `peel`, `peel:K` |
//! | `opacity` | string | `exact` or `linear` |
//! | `time_ms` | float | wall-clock time of the render, milliseconds |
//! | `rmse` | float | root mean square error over all RGBA channel values (linear, premultiplied) |
//! | `max_abs` | float | largest absolute channel error |
//! | `psnr_db` | float or null | PSNR in dB with peak 1; null when identical to the reference |
//! | `bad_pixels` | integer | pixels whose largest channel error exceeds 1/255 |
//! | `fragments` | integer | translucent fragments that reached the compositor |
//!
//! Then these additions:
//!
//! | key | type | meaning |
//! |---|---|---|
//! | `flip` | float, absent without the `flip` feature | mean FLIP error in [0, 1] (see [`metrics`](super::metrics)) |
//! | `flip_p99` | float, absent without the `flip` feature | 99th percentile of the FLIP error map |
//! | `mean_abs` | float | mean absolute channel error |
//! | `non_finite` | integer | NaN or infinite channel values in the render (each counted as error 1) |
//! | `peak_bytes` | integer | peak bytes of per-frame compositing storage |
//! | `layers` | integer | layers composited (peeling passes that produced a fragment) |
//! | `left_out` | integer | translucent fragments the strategy left out (`peel:K`) |
//! | `gpu_time_ms` | float or null | GPU time from timestamp queries; null where there is none |
//! | `image` | string | file name of the render, in the report's folder |
//! | `error_image` | string | file name of its error map, in the report's folder |
//! | `chosen` | string, only for `auto` | the strategy `auto` ran |
//! | `explain` | string, only for `auto` | why it chose it |
//! | `emulated` | string, only for emulated runs | how the back end ran the strategy (its time and storage are that mechanism's) |
//! | `passes` | integer | rasterization passes over the translucent geometry (0 where the strategy does not count them) |
//! | `overflow` | integer | fragments not kept as layers of their own: merged (`mlab:K`), tail-blended (`hybrid:K`, `fixed:L:tail`) or dropped (`fixed:L:drop`, also in `left_out`) |
//! | `overflow_pixels` | integer | pixels with at least one such fragment |
//! | `saturated_pixels` | integer | pixels whose accumulators reached infinity or NaN (`wboit:fp16`'s half-precision overflow) |
//! | `underflow_pixels` | integer | pixels whose accumulated weight rounded to zero (`wboit:fp16`'s underflow) |
//! | `guarded_pixels` | integer | pixels where a reconstruction took its guarded branch (`mboit`'s singular moment systems) |
//! | `overflow_image` | string, only for strategies with bounded layers | file name of its overflow map (per pixel: fragments merged, tailed or dropped) |
//! | `orbit` | object, only along an orbit | `frame_rmse` (array, per frame), `temporal` (the temporal score), `pop_pixels`, `pop_pixels_max`, `animation` and `error_animation` (GIF file names): see [`orbit`](super::orbit) |
//!
//! A run its back end does not support is left out of `runs` and named in
//! `skipped` (absent when none): an array of `backend`, `labels` (array)
//! and `reason` (what the back end said).
//!
//! Along an orbit (`oit compare --orbit DEGREES --frames N`) the report also
//! has `orbit` (`degrees`, `frames`) beside `reference`, and each run's
//! error measures (`rmse` to `non_finite`) are pooled over every frame,
//! `time_ms` is the mean per frame, and the rest is the first frame's.

use super::metrics::ErrorStats;
use crate::frame::{Frame, RenderStats};
use crate::options::{Backend, Strategy};
use crate::shading::opacity::OpacityModel;
use serde::{Deserialize, Serialize};

/// One render to compare with the reference.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RunSpec {
    /// Name in the report and (made file-safe) in file names.
    pub label: String,
    /// Back end.
    pub backend: Backend,
    /// Compositing strategy.
    pub strategy: Strategy,
    /// Opacity model.
    pub opacity: OpacityModel,
}

impl RunSpec {
    /// A run labelled `<strategy>-<opacity>`, e.g. `peel:4-exact`.
    pub fn new(backend: Backend, strategy: Strategy, opacity: OpacityModel) -> RunSpec {
        RunSpec {
            label: format!("{}-{}", strategy.label(), opacity.name()),
            backend,
            strategy,
            opacity,
        }
    }
}

/// The whole report (see the module docs for the JSON form).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Report {
    /// The scene as named by the user.
    pub scene: String,
    /// Frame width in pixels.
    pub width: u32,
    /// Frame height in pixels.
    pub height: u32,
    /// How the reference was rendered.
    pub reference: ReferenceInfo,
    /// The camera orbit, for a comparison along one (`--orbit`).
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub orbit: Option<super::orbit::Orbit>,
    /// The compared renders, in order.
    pub runs: Vec<RunReport>,
    /// Runs the back end could not run ([`Error::Unsupported`](crate::Error::Unsupported)),
    /// left out of `runs`, with what it said: absent from the JSON when none.
    #[serde(skip_serializing_if = "Vec::is_empty", default)]
    pub skipped: Vec<super::study::Skipped>,
}

/// How the reference was rendered.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct ReferenceInfo {
    /// Back end name.
    pub backend: String,
    /// Strategy label.
    pub strategy: String,
    /// Opacity model name.
    pub opacity: String,
}

/// What `report.json` and `sweep.json` both record of a run: what ran, how
/// long it took and how wrong it was (every key of a run in the module
/// docs' tables but the file names, `chosen`, `explain` and `emulated`).
/// Flattened into [`RunReport`] and
/// [`SweepRun`](super::sweep::SweepRun), so the two files name and mean
/// these alike.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunMeasures {
    /// `<strategy>-<opacity>`.
    pub label: String,
    /// Back end name.
    pub backend: String,
    /// Strategy label (`peel:4`).
    pub strategy: String,
    /// Opacity model name.
    pub opacity: String,
    /// Wall-clock render time, milliseconds (a sweep: the median).
    pub time_ms: f64,
    /// See [`ErrorStats::rmse`].
    pub rmse: f64,
    /// See [`ErrorStats::max_abs`].
    pub max_abs: f64,
    /// See [`ErrorStats::psnr_db`].
    pub psnr_db: Option<f64>,
    /// See [`ErrorStats::bad_pixels`].
    pub bad_pixels: u64,
    /// Translucent fragments that reached the compositor.
    pub fragments: u64,
    /// See [`ErrorStats::flip`]: absent from the JSON when not measured.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub flip: Option<f64>,
    /// See [`ErrorStats::flip_p99`]: absent from the JSON when not measured.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub flip_p99: Option<f64>,
    /// See [`ErrorStats::mean_abs`].
    pub mean_abs: f64,
    /// See [`ErrorStats::non_finite`].
    pub non_finite: u64,
    /// Peak bytes of per-frame compositing storage.
    pub peak_bytes: u64,
    /// Layers composited.
    pub layers: u32,
    /// Fragments the strategy left out (`peel:K`).
    pub left_out: u64,
    /// GPU time, milliseconds, where measured (a sweep: the median over
    /// the renders that measured one).
    pub gpu_time_ms: Option<f64>,
    /// See [`RenderStats::passes`].
    #[serde(default)]
    pub passes: u32,
    /// See [`RenderStats::overflow`].
    #[serde(default)]
    pub overflow: u64,
    /// See [`RenderStats::overflow_pixels`].
    #[serde(default)]
    pub overflow_pixels: u64,
    /// See [`RenderStats::saturated_pixels`].
    #[serde(default)]
    pub saturated_pixels: u64,
    /// See [`RenderStats::underflow_pixels`].
    #[serde(default)]
    pub underflow_pixels: u64,
    /// See [`RenderStats::guarded_pixels`].
    #[serde(default)]
    pub guarded_pixels: u64,
}

impl RunMeasures {
    /// The measures of a render of `strategy` with `opacity` on `backend`
    /// taking `time_ms` (and `gpu_time_ms`), with errors `errors` and the
    /// frame's `stats`.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        backend: Backend,
        strategy: Strategy,
        opacity: OpacityModel,
        time_ms: f64,
        gpu_time_ms: Option<f64>,
        errors: &ErrorStats,
        stats: &RenderStats,
    ) -> RunMeasures {
        RunMeasures {
            label: format!("{}-{}", strategy.label(), opacity.name()),
            backend: backend.name().into(),
            strategy: strategy.label(),
            opacity: opacity.name().into(),
            time_ms,
            rmse: errors.rmse,
            max_abs: errors.max_abs,
            psnr_db: errors.psnr_db,
            bad_pixels: errors.bad_pixels,
            fragments: stats.fragments,
            flip: errors.flip,
            flip_p99: errors.flip_p99,
            mean_abs: errors.mean_abs,
            non_finite: errors.non_finite,
            peak_bytes: stats.peak_bytes,
            layers: stats.layers,
            left_out: stats.left_out,
            gpu_time_ms,
            passes: stats.passes,
            overflow: stats.overflow,
            overflow_pixels: stats.overflow_pixels,
            saturated_pixels: stats.saturated_pixels,
            underflow_pixels: stats.underflow_pixels,
            guarded_pixels: stats.guarded_pixels,
        }
    }
}

impl RunMeasures {
    /// Replaces the error measures with `errors` (an orbit's pooled ones).
    pub fn set_errors(&mut self, errors: &ErrorStats) {
        self.rmse = errors.rmse;
        self.max_abs = errors.max_abs;
        self.psnr_db = errors.psnr_db;
        self.bad_pixels = errors.bad_pixels;
        self.flip = errors.flip;
        self.flip_p99 = errors.flip_p99;
        self.mean_abs = errors.mean_abs;
        self.non_finite = errors.non_finite;
    }
}

/// One compared render.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunReport {
    /// What ran, its time and errors.
    #[serde(flatten)]
    pub measures: RunMeasures,
    /// File name of the render.
    pub image: String,
    /// File name of the error map.
    pub error_image: String,
    /// For `auto`: the strategy it ran.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub chosen: Option<String>,
    /// For `auto`: why.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub explain: Option<String>,
    /// Where the back end ran the strategy through another mechanism with
    /// the same image (`strategy::Support::Emulated`): how. Its time and
    /// storage are that mechanism's.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub emulated: Option<String>,
    /// File name of the overflow map, for strategies with bounded layers.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub overflow_image: Option<String>,
    /// Along an orbit: the per-frame errors, temporal score, pop pixels
    /// and animations.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub orbit: Option<super::orbit::OrbitMeasures>,
}

impl RunReport {
    /// The entry of the run `spec` from its frame, its errors and the file
    /// names of its images.
    pub fn new(
        spec: &RunSpec,
        frame: &Frame,
        stats: &ErrorStats,
        image: String,
        error_image: String,
    ) -> RunReport {
        let mut measures = RunMeasures::new(
            spec.backend,
            spec.strategy,
            spec.opacity,
            frame.timing.wall_ms,
            frame.timing.gpu_ms,
            stats,
            &frame.stats,
        );
        measures.label = spec.label.clone();
        RunReport {
            measures,
            image,
            error_image,
            chosen: frame.auto.as_ref().map(|c| c.chosen.label()),
            explain: frame.auto.as_ref().map(|c| c.explain.clone()),
            emulated: frame.emulated.map(str::to_string),
            overflow_image: None,
            orbit: None,
        }
    }
}

/// What a run lost or flagged, for the table's last column: the nonzero
/// counters among left out, overflow, saturated, underflow and guarded
/// pixels, `;`-separated (empty when none).
pub fn notes(m: &RunMeasures) -> String {
    let mut v = Vec::new();
    if m.left_out > 0 {
        v.push(format!("left out {}", m.left_out));
    }
    if m.overflow > 0 {
        v.push(format!(
            "overflow {} in {} px",
            m.overflow, m.overflow_pixels
        ));
    }
    if m.saturated_pixels > 0 {
        v.push(format!("saturated {} px", m.saturated_pixels));
    }
    if m.underflow_pixels > 0 {
        v.push(format!("underflow {} px", m.underflow_pixels));
    }
    if m.guarded_pixels > 0 {
        v.push(format!("guarded {} px", m.guarded_pixels));
    }
    v.join("; ")
}

/// The runs as an aligned text table, one header row, a rule, and one row
/// per run: label, time ms, rmse, max abs, psnr dB (`inf` when identical),
/// bad px, fragments, flip and its 99th percentile (`-` when not
/// measured), bytes of compositing
/// storage, along an orbit the temporal score and pop pixels, and notes
/// (what it left out, overflowed or flagged, [`notes`]).
/// Every line has the same width.
pub fn format_table(report: &Report) -> String {
    const HEADER: [&str; 11] = [
        "label",
        "time ms",
        "rmse",
        "max abs",
        "psnr dB",
        "bad px",
        "fragments",
        "flip",
        "flip p99",
        "bytes",
        "notes",
    ];
    let rows: Vec<[String; 11]> = report
        .runs
        .iter()
        .map(|r| {
            [
                // An emulated run is marked where its time is given: the
                // time is the emulating mechanism's.
                match &r.emulated {
                    Some(_) => format!("{} (emulated)", r.measures.label),
                    None => r.measures.label.clone(),
                },
                format!("{:.2}", r.measures.time_ms),
                format!("{:.3e}", r.measures.rmse),
                format!("{:.3e}", r.measures.max_abs),
                r.measures
                    .psnr_db
                    .map_or_else(|| "inf".into(), |p| format!("{p:.2}")),
                r.measures.bad_pixels.to_string(),
                r.measures.fragments.to_string(),
                r.measures
                    .flip
                    .map_or_else(|| "-".into(), |f| format!("{f:.4}")),
                r.measures
                    .flip_p99
                    .map_or_else(|| "-".into(), |f| format!("{f:.4}")),
                r.measures.peak_bytes.to_string(),
                notes(&r.measures),
            ]
        })
        .collect();
    let mut rows: Vec<Vec<String>> = rows.into_iter().map(Vec::from).collect();
    if report.orbit.is_none() {
        return aligned(&HEADER, &rows);
    }
    // Along an orbit: the temporal score and the pop pixels, before the notes.
    let mut header = HEADER.to_vec();
    header.insert(HEADER.len() - 1, "temporal");
    header.insert(HEADER.len(), "pop px");
    for (row, r) in rows.iter_mut().zip(&report.runs) {
        let (t, p) = r.orbit.as_ref().map_or(("-".into(), "-".into()), |o| {
            (format!("{:.3e}", o.temporal), o.pop_pixels.to_string())
        });
        row.insert(HEADER.len() - 1, t);
        row.insert(HEADER.len(), p);
    }
    aligned(&header, &rows)
}

/// An aligned text table: the header row, a rule, and the rows; the first
/// column left-aligned, the others right-aligned, two spaces between
/// columns, every line of the same width. A row shorter than the header
/// leaves its last cells empty.
pub fn aligned(header: &[&str], rows: &[Vec<String>]) -> String {
    let mut widths: Vec<usize> = header.iter().map(|h| h.chars().count()).collect();
    for row in rows {
        for (w, cell) in widths.iter_mut().zip(row) {
            *w = (*w).max(cell.chars().count());
        }
    }
    let line = |cells: &mut dyn Iterator<Item = &str>| {
        let mut s = String::new();
        for (i, w) in widths.iter().enumerate() {
            let cell = cells.next().unwrap_or("");
            if i == 0 {
                s.push_str(&format!("{cell:<w$}"));
            } else {
                s.push_str(&format!("  {cell:>w$}"));
            }
        }
        s
    };
    let mut out = line(&mut header.iter().copied());
    out.push('\n');
    out.push_str(&"-".repeat(widths.iter().sum::<usize>() + 2 * (widths.len() - 1)));
    out.push('\n');
    for row in rows {
        out.push_str(&line(&mut row.iter().map(String::as_str)));
        out.push('\n');
    }
    out
}
