//! Error against run time: every strategy and its cost knob, on every back
//! end, timed and measured against the ground truth (`oit sweep`).
//!
//! [`run_sweep`] renders the CPU A-buffer with exact opacity as the
//! reference, then each run of [`sweep_strategies`] with both opacity models
//! on each back end: one untimed warm-up render (whose frame is the one
//! compared with the reference; every back end is deterministic) and
//! `repeat` timed renders. [`Sweep::write`] writes `sweep.json`, `sweep.csv`,
//! and with the `plots` feature `sweep.svg` and `sweep.png` (drawn from
//! [`Sweep::plot`]).
//!
//! Rules:
//!
//! 1. **The knob.** A strategy's knob (depth peeling's layer limit) runs through [`peel_knobs`]
//!    of the scene's depth complexity (from [`analyze`]): 1, 2, 3, then
//!    powers of two and their halfway points (4, 6, 8, 12, 16, 24, ...), and
//!    the depth complexity itself, so the list grows with its logarithm
//!    while the cost of each `peel:K` grows with K.
//! 2. **Time.** `time_ms` is the median of the timed renders, with their
//!    minimum and maximum beside it; `gpu_time_ms` the median GPU time (rule
//!    2 of [`super::study`]).
//! 3. **Skipped, not failed**, as rule 3 of [`super::study`] says: the runs
//!    a back end cannot do are listed in [`Sweep::skipped`] with the reason.
//! 4. **Pareto front.** A run is on the front ([`SweepRun::pareto`]) when no
//!    other run of the sweep, whatever its back end, is at least as fast and
//!    at least as accurate (by RMSE) and strictly better in one of the two;
//!    see [`pareto_front`].

use super::metrics::compare;
use super::report::{ReferenceInfo, RunMeasures};
use super::series::{palette, Corner, HeaderLine, Marker, Plot, Point, Series, Tone};
use super::study::{self, csv_cell, csv_opt, Skipped, Skips, Step};
use crate::error::Result;
use crate::options::{Backend, RenderOptions, Strategy};
use crate::pipeline::analysis::analyze;
use crate::scene::Scene;
use crate::shading::opacity::OpacityModel;
use crate::strategy::knob_values;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Where an RMSE of 0 is drawn on the plot's log axis.
pub const RMSE_FLOOR: f64 = 1e-8;

/// Size of the sweep plot, pixels.
pub const PLOT_SIZE: (u32, u32) = (1400, 900);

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

/// The values a sweep gives a knob (`peel:K`) for a scene of depth
/// complexity `max` (see rule 1 of the module docs; the strategy table's
/// [`knob_values`]).
///
/// ```
/// use oit::compare::sweep::peel_knobs;
/// assert_eq!(peel_knobs(20), [1, 2, 3, 4, 6, 8, 12, 16, 20]);
/// assert_eq!(peel_knobs(3), [1, 2, 3]);
/// assert!(peel_knobs(0).is_empty());
/// ```
pub fn peel_knobs(max: u32) -> Vec<u32> {
    knob_values(max)
}

/// The strategies of a sweep, for a scene of depth complexity `max`: the
/// strategy table's sweep lists and every knob turned through
/// [`peel_knobs`] (`Strategy::sweep_set`).
pub fn sweep_strategies(max: u32) -> Vec<Strategy> {
    Strategy::sweep_set(max)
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
    study::check_plan(repeat, backends)?;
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

    progress(Step {
        done: 0,
        total,
        message: "reference (cpu abuffer exact)",
    });
    let reference = study::reference(scene, base)?;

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
    let mut skips = Skips::default();
    for (i, &(backend, strategy, opacity)) in runs.iter().enumerate() {
        let label = format!("{}-{}", strategy.label(), opacity.name());
        let message = format!("{} {label}", backend.name());
        progress(Step {
            done: i + 1,
            total,
            message: &message,
        });
        let opts = RenderOptions {
            backend,
            strategy,
            opacity,
            ..base.clone()
        };
        let Some(t) = skips.timed(scene, &opts, &label, repeat)? else {
            continue;
        };
        let stats = compare(&t.frame, &reference)?;
        let f = &t.frame;
        sweep.runs.push(SweepRun {
            measures: RunMeasures::new(
                backend,
                strategy,
                opacity,
                t.median_ms(),
                t.gpu_median_ms(),
                &stats,
                &f.stats,
            ),
            time_ms_min: t.min_ms(),
            time_ms_max: t.max_ms(),
            repeat,
            auto_chosen: f.auto.as_ref().map(|a| a.chosen.label()),
            pareto: false,
        });
    }
    sweep.skipped = skips.skipped;
    sweep.mark_pareto();
    progress(Step {
        done: total,
        total,
        message: "done",
    });
    Ok(sweep)
}

/// The columns of `sweep.csv`, in order.
pub const CSV_COLUMNS: [&str; 28] = [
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
    "flip_p99",
    "mean_abs",
    "non_finite",
    "fragments",
    "peak_bytes",
    "layers",
    "left_out",
    "passes",
    "overflow",
    "overflow_pixels",
    "saturated_pixels",
    "underflow_pixels",
    "guarded_pixels",
    "auto_chosen",
    "pareto",
];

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
        let opt = csv_opt;
        study::csv(
            &CSV_COLUMNS,
            self.runs.iter().map(|r| {
                vec![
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
                    opt(r.measures.flip),
                    opt(r.measures.flip_p99),
                    r.measures.mean_abs.to_string(),
                    r.measures.non_finite.to_string(),
                    r.measures.fragments.to_string(),
                    r.measures.peak_bytes.to_string(),
                    r.measures.layers.to_string(),
                    r.measures.left_out.to_string(),
                    r.measures.passes.to_string(),
                    r.measures.overflow.to_string(),
                    r.measures.overflow_pixels.to_string(),
                    r.measures.saturated_pixels.to_string(),
                    r.measures.underflow_pixels.to_string(),
                    r.measures.guarded_pixels.to_string(),
                    csv_cell(r.auto_chosen.as_deref().unwrap_or("")),
                    r.pareto.to_string(),
                ]
            }),
        )
    }

    /// Writes `sweep.json`, `sweep.csv` and (with the `plots` feature)
    /// `sweep.svg` and `sweep.png` into `out_dir` (created if missing) and
    /// returns the paths written.
    pub fn write(&self, out_dir: &Path) -> Result<Vec<PathBuf>> {
        study::write_study(out_dir, "sweep", self, self.to_csv(), &self.plot())
    }

    /// The error-against-time plot: one series per strategy family (the
    /// strategy table's entry: one colour each, so that wboit's ten weight
    /// variants or peel's knob read as one family), back end (marker) and
    /// opacity model (filled for exact), with a legend entry each; each
    /// point labelled with its strategy, the Pareto front as a staircase,
    /// an RMSE of 0 drawn at [`RMSE_FLOOR`]. The legend names the back end
    /// and opacity only when the sweep has more than one of them.
    pub fn plot(&self) -> Plot {
        let y = |r: &SweepRun| r.measures.rmse.max(RMSE_FLOOR);
        let family = |r: &SweepRun| -> String {
            r.measures
                .strategy
                .split(':')
                .next()
                .unwrap_or_default()
                .to_string()
        };
        let families: Vec<String> = {
            let mut v: Vec<String> = Vec::new();
            for r in &self.runs {
                let f = family(r);
                if !v.contains(&f) {
                    v.push(f);
                }
            }
            v
        };
        let kinds = |f: fn(&SweepRun) -> &str| {
            let mut v: Vec<&str> = self.runs.iter().map(f).collect();
            v.sort_unstable();
            v.dedup();
            v.len()
        };
        let several_backends = kinds(|r| r.measures.backend.as_str()) > 1;
        let several_models = kinds(|r| r.measures.opacity.as_str()) > 1;
        let mut series: Vec<Series> = Vec::new();
        for r in &self.runs {
            let exact = r.measures.opacity == "exact";
            let backend = &r.measures.backend;
            let fam = family(r);
            let mut qualifiers = Vec::new();
            if several_backends {
                qualifiers.push(backend.clone());
            }
            if several_models {
                qualifiers.push(format!("{} opacity", r.measures.opacity));
            }
            let label = if qualifiers.is_empty() {
                fam.clone()
            } else {
                format!("{fam} ({})", qualifiers.join(", "))
            };
            let i = match series.iter().position(|s| s.label == label) {
                Some(i) => i,
                None => {
                    series.push(Series {
                        label,
                        marker: Marker::for_backend(backend),
                        colour: palette(families.iter().position(|f| *f == fam).unwrap_or(0)),
                        filled: exact,
                        joined: false,
                        points: Vec::new(),
                    });
                    series.len() - 1
                }
            };
            series[i].points.push(Point {
                x: r.measures.time_ms,
                y: y(r),
                text: Some(match &r.auto_chosen {
                    Some(c) => format!("{} ({c})", r.measures.strategy),
                    None => r.measures.strategy.clone(),
                }),
                first: r.pareto,
            });
        }
        let mut header = vec![
            HeaderLine {
                text: format!(
                    "Error against time: {} at {}x{}, median of {}",
                    self.scene,
                    self.width,
                    self.height,
                    study::renders(self.repeat)
                ),
                top: 10,
                size: 24,
                tone: Tone::Title,
            },
            HeaderLine {
                text: format!(
                    "RMSE against the CPU A-buffer with exact opacity. RMSE 0 (exact) is drawn at {RMSE_FLOOR:e}. \
                     Colour: strategy family. Circle: CPU, triangle: GPU. Filled: exact opacity, hollow: linearised."
                ),
                top: 42,
                size: 15,
                tone: Tone::Caption,
            },
        ];
        let skipped: Vec<String> = self
            .skipped
            .iter()
            .map(|s| format!("{} ({} runs: {})", s.backend, s.labels.len(), s.reason))
            .collect();
        if !skipped.is_empty() {
            header.push(HeaderLine {
                text: format!("Skipped: {}", skipped.join("; ")),
                top: 64,
                size: 15,
                tone: Tone::Warning,
            });
        }
        Plot {
            size: PLOT_SIZE,
            header,
            header_height: 88,
            x_desc: "median wall-clock time per frame (ms, log scale)".into(),
            y_desc: "RMSE (log scale)".into(),
            x_pad: 1.5,
            y_pad: 3.0,
            y_also: Some(RMSE_FLOOR),
            marker_radius: 5,
            front: Some(
                self.runs
                    .iter()
                    .filter(|r| r.pareto)
                    .map(|r| (r.measures.time_ms, y(r)))
                    .collect(),
            ),
            proportional_guide: None,
            series,
            // Lower left is fast and accurate: empty by the nature of the front.
            legend: Corner::LowerLeft,
        }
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
