//! Error against run time: every strategy and its cost knob, on every back
//! end, timed and measured against the ground truth (`oit sweep`).
//!
//! [`run_sweep`] renders the CPU A-buffer with exact opacity as the
//! reference, then each run of [`sweep_strategies`] with both opacity models
//! on each back end: one untimed warm-up render (whose frame is the one
//! compared with the reference; every back end is deterministic) and
//! `repeat` timed renders. [`Sweep::write`] writes `sweep.json`, `sweep.csv`,
//! `sweep.svg` and `sweep.png`.
//!
//! Rules:
//!
//! 1. **The knob.** Depth peeling's layer limit runs through [`peel_knobs`]
//!    of the scene's depth complexity (from [`analyze`]): 1, 2, 3, then
//!    powers of two and their halfway points (4, 6, 8, 12, 16, 24, ...), and
//!    the depth complexity itself, so the list grows with its logarithm
//!    while the cost of each `peel:K` grows with K.
//! 2. **Time.** `time_ms` is the median of the timed renders'
//!    `timing.wall_ms` (the mean of the two middle ones for an even count),
//!    with their minimum and maximum beside it; `gpu_time_ms` is the median
//!    of `timing.gpu_ms` over the renders that have one. The CPU back end
//!    reuses one [`CpuRenderer`], so no time goes to building thread pools.
//! 3. **Skipped, not failed.** A run whose back end answers
//!    [`Error::Unsupported`] or [`Error::GpuUnavailable`] is listed in
//!    [`Sweep::skipped`] with the reason; after `GpuUnavailable` the rest of
//!    that back end is skipped without asking again. Runs skipped for the
//!    same reason on the same back end share one entry. Any other error ends
//!    the sweep.
//! 4. **Pareto front.** A run is on the front ([`SweepRun::pareto`]) when no
//!    other run of the sweep, whatever its back end, is at least as fast and
//!    at least as accurate (by RMSE) and strictly better in one of the two;
//!    see [`pareto_front`].

use super::metrics::compare;
use super::report::{ReferenceInfo, RunMeasures};
use crate::cpu::CpuRenderer;
use crate::error::{Error, Result};
use crate::frame::Frame;
use crate::options::{Backend, RenderOptions, Strategy};
use crate::pipeline::analysis::analyze;
use crate::scene::Scene;
use crate::shading::opacity::OpacityModel;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Where a sweep (or a scaling study) is: `done` of `total` steps finished,
/// and what is happening now.
#[derive(Clone, Copy, Debug)]
pub struct Step<'a> {
    /// Steps finished.
    pub done: usize,
    /// Steps in all.
    pub total: usize,
    /// What the next step does, or what the last one found.
    pub message: &'a str,
}

/// One timed run of a sweep: the measures a `report.json` run has (see
/// [`super::report`]), with `time_ms` the median, then the sweep's
/// additions.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SweepRun {
    /// What ran, its median time and its errors.
    #[serde(flatten)]
    pub measures: RunMeasures,
    /// Fastest timed render, milliseconds.
    pub time_ms_min: f64,
    /// Slowest timed render, milliseconds.
    pub time_ms_max: f64,
    /// Timed renders (the warm-up not counted).
    pub repeat: usize,
    /// For `auto`: the strategy it ran.
    pub auto_chosen: Option<String>,
    /// On the error-against-time Pareto front of the sweep.
    pub pareto: bool,
}

/// Runs of a back end that could not be run, and why.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Skipped {
    /// Back end name.
    pub backend: String,
    /// Labels of the runs skipped for this reason.
    pub labels: Vec<String>,
    /// What the back end said.
    pub reason: String,
}

/// A whole sweep: what `sweep.json` holds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sweep {
    /// The scene as the user named it.
    pub scene: String,
    /// Frame width in pixels.
    pub width: u32,
    /// Frame height in pixels.
    pub height: u32,
    /// Largest depth complexity of the translucent fragments in view.
    pub depth_complexity: u32,
    /// Timed renders per run.
    pub repeat: usize,
    /// How the reference was rendered (CPU, A-buffer, exact).
    pub reference: ReferenceInfo,
    /// The runs, in the order run.
    pub runs: Vec<SweepRun>,
    /// Runs that could not be run.
    pub skipped: Vec<Skipped>,
}

/// The layer limits a sweep gives depth peeling for a scene of depth
/// complexity `max` (see rule 1 of the module docs).
///
/// ```
/// use oit::compare::sweep::peel_knobs;
/// assert_eq!(peel_knobs(20), [1, 2, 3, 4, 6, 8, 12, 16, 20]);
/// assert_eq!(peel_knobs(3), [1, 2, 3]);
/// assert!(peel_knobs(0).is_empty());
/// ```
pub fn peel_knobs(max: u32) -> Vec<u32> {
    let mut k: Vec<u32> = vec![1, 2, 3];
    let mut p = 4u64;
    while p <= u64::from(max) {
        k.push(p as u32);
        k.push((p + p / 2).min(u64::from(u32::MAX)) as u32);
        p *= 2;
    }
    k.retain(|&v| v <= max);
    if max > 0 && k.last() != Some(&max) {
        k.push(max);
    }
    k
}

/// The strategies of a sweep, for a scene of depth complexity `max`:
/// `abuffer`, `auto`, both painters, `peel`, then `peel:K` for every K of
/// [`peel_knobs`].
pub fn sweep_strategies(max: u32) -> Vec<Strategy> {
    let mut s = vec![
        Strategy::ABuffer,
        Strategy::Auto,
        Strategy::PainterObject,
        Strategy::PainterTriangle,
        Strategy::Peel { max_layers: None },
    ];
    s.extend(peel_knobs(max).into_iter().map(|k| Strategy::Peel {
        max_layers: Some(k),
    }));
    s
}

/// Which of the points `(time, error)` are on their Pareto front, where
/// smaller is better in both: a point is on it when no other point is at
/// least as good in both coordinates and strictly better in one. Equal
/// points are all on it (none dominates another); a point with a NaN
/// coordinate is never on it and dominates nothing.
///
/// ```
/// use oit::compare::sweep::pareto_front;
/// let p = [(1.0, 0.5), (2.0, 0.1), (2.0, 0.6), (3.0, 0.0)];
/// assert_eq!(pareto_front(&p), [true, true, false, true]);
/// ```
pub fn pareto_front(points: &[(f64, f64)]) -> Vec<bool> {
    let ok = |p: &(f64, f64)| !p.0.is_nan() && !p.1.is_nan();
    points
        .iter()
        .map(|p| {
            ok(p)
                && !points
                    .iter()
                    .any(|q| ok(q) && q.0 <= p.0 && q.1 <= p.1 && (q.0 < p.0 || q.1 < p.1))
        })
        .collect()
}

/// Median of non-empty `v` (the mean of the middle two for an even count).
pub(crate) fn median(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let n = s.len();
    if n % 2 == 1 {
        s[n / 2]
    } else {
        (s[n / 2 - 1] + s[n / 2]) / 2.0
    }
}

/// Renders on the back end `opts` names, reusing `cpu` for the CPU.
pub(crate) fn render_on(cpu: &CpuRenderer, scene: &Scene, opts: &RenderOptions) -> Result<Frame> {
    match opts.backend {
        Backend::Cpu => cpu.render(scene, opts),
        _ => crate::render(scene, opts),
    }
}

/// The warm-up frame and the timed frames' `(wall_ms, gpu_ms)` of one run.
pub(crate) struct Timed {
    /// The warm-up frame.
    pub frame: Frame,
    /// Wall-clock times of the timed renders.
    pub wall_ms: Vec<f64>,
    /// GPU times of the timed renders that have one.
    pub gpu_ms: Vec<f64>,
}

/// One warm-up render and `repeat` timed ones.
pub(crate) fn timed(
    cpu: &CpuRenderer,
    scene: &Scene,
    opts: &RenderOptions,
    repeat: usize,
) -> Result<Timed> {
    let frame = render_on(cpu, scene, opts)?;
    let mut t = Timed {
        frame,
        wall_ms: Vec::with_capacity(repeat),
        gpu_ms: Vec::new(),
    };
    for _ in 0..repeat {
        let f = render_on(cpu, scene, opts)?;
        t.wall_ms.push(f.timing.wall_ms);
        t.gpu_ms.extend(f.timing.gpu_ms);
    }
    Ok(t)
}

/// Whether `e` means "this back end cannot run this", which a sweep skips.
pub(crate) fn is_skip(e: &Error) -> bool {
    matches!(e, Error::Unsupported { .. } | Error::GpuUnavailable(_))
}

/// Adds a skipped run to `skipped`, merged into the entry of the same back
/// end and reason when there is one.
pub(crate) fn push_skip(skipped: &mut Vec<Skipped>, backend: Backend, label: &str, reason: String) {
    match skipped
        .iter_mut()
        .find(|s| s.backend == backend.name() && s.reason == reason)
    {
        Some(s) => s.labels.push(label.to_string()),
        None => skipped.push(Skipped {
            backend: backend.name().into(),
            labels: vec![label.to_string()],
            reason,
        }),
    }
}

/// Sweeps every strategy and knob (see the module docs) with both opacity
/// models on each of `backends`, `repeat` timed renders each, with the other
/// options of `base` (size, background, threads...). `scene_name` is what the
/// sweep calls the scene; `progress` hears of every step.
///
/// Errors when `repeat` is 0 or `backends` is empty, and on any render error
/// other than those of rule 3.
pub fn run_sweep(
    scene: &Scene,
    scene_name: &str,
    base: &RenderOptions,
    backends: &[Backend],
    repeat: usize,
    mut progress: impl FnMut(Step<'_>),
) -> Result<Sweep> {
    if repeat == 0 {
        return Err(Error::option("repeat", "needs at least one timed render"));
    }
    if backends.is_empty() {
        return Err(Error::option("backends", "needs at least one back end"));
    }
    let analysis = analyze(scene, base)?;
    let dc = analysis.depth_complexity.max;
    let runs: Vec<(Backend, Strategy, OpacityModel)> = backends
        .iter()
        .flat_map(|&b| {
            sweep_strategies(dc)
                .into_iter()
                .flat_map(move |s| OpacityModel::ALL.map(|m| (b, s, m)))
        })
        .collect();
    let total = runs.len() + 1;
    let cpu = CpuRenderer::new(base.threads)?;

    progress(Step {
        done: 0,
        total,
        message: "reference (cpu abuffer exact)",
    });
    let reference = cpu.render(
        scene,
        &RenderOptions {
            backend: Backend::Cpu,
            strategy: Strategy::ABuffer,
            opacity: OpacityModel::Exact,
            ..base.clone()
        },
    )?;

    let mut sweep = Sweep {
        scene: scene_name.into(),
        width: base.width,
        height: base.height,
        depth_complexity: dc,
        repeat,
        reference: ReferenceInfo {
            backend: Backend::Cpu.name().into(),
            strategy: Strategy::ABuffer.label(),
            opacity: OpacityModel::Exact.name().into(),
        },
        runs: Vec::with_capacity(runs.len()),
        skipped: Vec::new(),
    };
    let mut unavailable: Vec<(Backend, String)> = Vec::new();
    for (i, &(backend, strategy, opacity)) in runs.iter().enumerate() {
        let label = format!("{}-{}", strategy.label(), opacity.name());
        let message = format!("{} {label}", backend.name());
        progress(Step {
            done: i + 1,
            total,
            message: &message,
        });
        if let Some((_, reason)) = unavailable.iter().find(|u| u.0 == backend) {
            push_skip(&mut sweep.skipped, backend, &label, reason.clone());
            continue;
        }
        let opts = RenderOptions {
            backend,
            strategy,
            opacity,
            ..base.clone()
        };
        let t = match timed(&cpu, scene, &opts, repeat) {
            Ok(t) => t,
            Err(e) if is_skip(&e) => {
                if matches!(e, Error::GpuUnavailable(_)) {
                    unavailable.push((backend, e.to_string()));
                }
                push_skip(&mut sweep.skipped, backend, &label, e.to_string());
                continue;
            }
            Err(e) => return Err(e),
        };
        let stats = compare(&t.frame, &reference)?;
        let f = &t.frame;
        sweep.runs.push(SweepRun {
            measures: RunMeasures::new(
                backend,
                strategy,
                opacity,
                median(&t.wall_ms),
                (!t.gpu_ms.is_empty()).then(|| median(&t.gpu_ms)),
                &stats,
                &f.stats,
            ),
            time_ms_min: t.wall_ms.iter().copied().fold(f64::INFINITY, f64::min),
            time_ms_max: t.wall_ms.iter().copied().fold(0.0, f64::max),
            repeat,
            auto_chosen: f.auto.as_ref().map(|a| a.chosen.label()),
            pareto: false,
        });
    }
    sweep.mark_pareto();
    progress(Step {
        done: total,
        total,
        message: "done",
    });
    Ok(sweep)
}

/// The columns of `sweep.csv`, in order.
pub const CSV_COLUMNS: [&str; 21] = [
    "label",
    "backend",
    "strategy",
    "opacity",
    "time_ms",
    "time_ms_min",
    "time_ms_max",
    "gpu_time_ms",
    "rmse",
    "max_abs",
    "psnr_db",
    "bad_pixels",
    "flip",
    "mean_abs",
    "non_finite",
    "fragments",
    "peak_bytes",
    "layers",
    "left_out",
    "auto_chosen",
    "pareto",
];

/// A CSV cell: quoted when it holds a comma, quote or line break.
pub(crate) fn csv_cell(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// Writes `contents` to `path`, the error naming the file.
pub(crate) fn write_file(path: &Path, contents: impl AsRef<[u8]>) -> Result<()> {
    std::fs::write(path, contents).map_err(|source| Error::Io {
        path: path.to_owned(),
        source,
    })
}

/// `value` as pretty JSON with a final newline, written to `path`.
/// Writes a study's four files, `STEM.json` (`value`), `STEM.csv`,
/// `STEM.svg` and `STEM.png`, into `out_dir` (created if missing) and
/// returns their paths.
pub(crate) fn write_study(
    out_dir: &Path,
    stem: &str,
    value: &impl Serialize,
    csv: String,
    svg: String,
    png: &image::RgbImage,
) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(out_dir).map_err(|source| Error::Io {
        path: out_dir.to_owned(),
        source,
    })?;
    let paths: Vec<PathBuf> = ["json", "csv", "svg", "png"]
        .iter()
        .map(|ext| out_dir.join(format!("{stem}.{ext}")))
        .collect();
    write_json(&paths[0], value)?;
    write_file(&paths[1], csv)?;
    write_file(&paths[2], svg)?;
    super::plot::save_png(png, &paths[3])?;
    Ok(paths)
}

pub(crate) fn write_json(path: &Path, value: &impl Serialize) -> Result<()> {
    let json = serde_json::to_string_pretty(value).map_err(|e| Error::Io {
        path: path.to_owned(),
        source: std::io::Error::other(e),
    })?;
    write_file(path, json + "\n")
}

impl Sweep {
    /// Sets every run's `pareto` flag from its median time and RMSE.
    pub fn mark_pareto(&mut self) {
        let points: Vec<(f64, f64)> = self
            .runs
            .iter()
            .map(|r| (r.measures.time_ms, r.measures.rmse))
            .collect();
        for (r, on) in self.runs.iter_mut().zip(pareto_front(&points)) {
            r.pareto = on;
        }
    }

    /// `sweep.csv`: a header line of [`CSV_COLUMNS`], then one line per run;
    /// an absent value (`psnr_db` of an exact run, `gpu_time_ms` on the CPU)
    /// is an empty cell.
    pub fn to_csv(&self) -> String {
        let opt = |v: Option<f64>| v.map_or(String::new(), |v| v.to_string());
        let mut out = CSV_COLUMNS.join(",");
        out.push('\n');
        for r in &self.runs {
            let cells = [
                csv_cell(&r.measures.label),
                csv_cell(&r.measures.backend),
                csv_cell(&r.measures.strategy),
                csv_cell(&r.measures.opacity),
                r.measures.time_ms.to_string(),
                r.time_ms_min.to_string(),
                r.time_ms_max.to_string(),
                opt(r.measures.gpu_time_ms),
                r.measures.rmse.to_string(),
                r.measures.max_abs.to_string(),
                opt(r.measures.psnr_db),
                r.measures.bad_pixels.to_string(),
                r.measures.flip.to_string(),
                r.measures.mean_abs.to_string(),
                r.measures.non_finite.to_string(),
                r.measures.fragments.to_string(),
                r.measures.peak_bytes.to_string(),
                r.measures.layers.to_string(),
                r.measures.left_out.to_string(),
                csv_cell(r.auto_chosen.as_deref().unwrap_or("")),
                r.pareto.to_string(),
            ];
            out.push_str(&cells.join(","));
            out.push('\n');
        }
        out
    }

    /// Writes `sweep.json`, `sweep.csv`, `sweep.svg` and `sweep.png` into
    /// `out_dir` (created if missing) and returns their paths.
    pub fn write(&self, out_dir: &Path) -> Result<Vec<PathBuf>> {
        write_study(
            out_dir,
            "sweep",
            self,
            self.to_csv(),
            super::plot::sweep_svg(self)?,
            &super::plot::sweep_png(self)?,
        )
    }
}

/// The runs as an aligned text table: label, back end, median, min and max
/// time, RMSE, largest error, fragments, compositing storage in KiB, and `*`
/// for the Pareto front; then one line per skipped entry.
pub fn format_sweep_table(sweep: &Sweep) -> String {
    let header = [
        "label",
        "backend",
        "median ms",
        "min ms",
        "max ms",
        "rmse",
        "max abs",
        "fragments",
        "KiB",
        "pareto",
    ];
    let rows: Vec<Vec<String>> = sweep
        .runs
        .iter()
        .map(|r| {
            let label = match &r.auto_chosen {
                Some(c) => format!("{} ({c})", r.measures.label),
                None => r.measures.label.clone(),
            };
            vec![
                label,
                r.measures.backend.clone(),
                format!("{:.2}", r.measures.time_ms),
                format!("{:.2}", r.time_ms_min),
                format!("{:.2}", r.time_ms_max),
                format!("{:.3e}", r.measures.rmse),
                format!("{:.3e}", r.measures.max_abs),
                r.measures.fragments.to_string(),
                format!("{:.0}", r.measures.peak_bytes as f64 / 1024.0),
                if r.pareto { "*".into() } else { String::new() },
            ]
        })
        .collect();
    let mut out = super::report::aligned(&header, &rows);
    for s in &sweep.skipped {
        let which = if s.labels.len() > 4 {
            format!("{} runs", s.labels.len())
        } else {
            s.labels.join(", ")
        };
        out.push_str(&format!(
            "skipped on {}: {} ({which})\n",
            s.backend, s.reason
        ));
    }
    out
}
