//! The skeleton every timed study shares ([`super::sweep`], [`super::scale`]):
//! the reference render, one warm-up and `repeat` timed renders per run,
//! medians, runs skipped (and why), and writing the study's files (JSON, CSV
//! and, with the `plots` feature, the SVG and PNG plot).
//!
//! Rules:
//!
//! 1. **Dispatch.** Every render goes through [`crate::render`]; the CPU's
//!    thread pools are shared per thread count, so no time goes to building
//!    them between renders.
//! 2. **Time.** A run's time is the median of its timed renders'
//!    `timing.wall_ms` (the mean of the two middle ones for an even count),
//!    with their minimum and maximum beside it; its GPU time is the median of
//!    `timing.gpu_ms` over the renders that have one. The warm-up render is
//!    not timed; its frame is the one measured (every back end is
//!    deterministic).
//! 3. **Skipped, not failed.** A run whose back end answers
//!    [`Error::Unsupported`] or [`Error::GpuUnavailable`] is recorded in
//!    [`Skips::skipped`] with the reason; after `GpuUnavailable` the rest of
//!    that back end is skipped without asking again. Runs skipped for the
//!    same reason on the same back end share one entry. Any other error ends
//!    the study.
//! 4. **Files.** A study writes `STEM.json` and `STEM.csv`, and with the
//!    `plots` feature `STEM.svg` and `STEM.png` drawn from its
//!    [`Plot`]; without it the plot files are not
//!    written and [`write_study`] returns only the paths it wrote.

use super::series::Plot;
use crate::error::{Error, Result};
use crate::frame::Frame;
use crate::options::{Backend, RenderOptions, Strategy};
use crate::scene::Scene;
use crate::shading::opacity::OpacityModel;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Where a study is: `done` of `total` steps finished, and what is
/// happening now.
#[derive(Clone, Copy, Debug)]
pub struct Step<'a> {
    /// Steps finished.
    pub done: usize,
    /// Steps in all.
    pub total: usize,
    /// What the next step does, or what the last one found.
    pub message: &'a str,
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

/// Median of non-empty `v` (the mean of the middle two for an even count).
pub fn median(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let n = s.len();
    if n % 2 == 1 {
        s[n / 2]
    } else {
        (s[n / 2 - 1] + s[n / 2]) / 2.0
    }
}

/// The reference of every study: `base` rendered on the CPU with the
/// A-buffer and exact opacity.
pub fn reference(scene: &Scene, base: &RenderOptions) -> Result<Frame> {
    crate::render(
        scene,
        &RenderOptions {
            backend: Backend::Cpu,
            strategy: Strategy::ABuffer,
            opacity: OpacityModel::Exact,
            ..base.clone()
        },
    )
}

/// The warm-up frame and the timed renders' times of one run.
#[derive(Clone, Debug)]
pub struct Timed {
    /// The warm-up frame.
    pub frame: Frame,
    /// Wall-clock times of the timed renders, milliseconds.
    pub wall_ms: Vec<f64>,
    /// GPU times of the timed renders that have one, milliseconds.
    pub gpu_ms: Vec<f64>,
}

impl Timed {
    /// One warm-up render and `repeat` timed ones of `scene` with `opts`.
    pub fn run(scene: &Scene, opts: &RenderOptions, repeat: usize) -> Result<Timed> {
        let frame = crate::render(scene, opts)?;
        let mut t = Timed {
            frame,
            wall_ms: Vec::with_capacity(repeat),
            gpu_ms: Vec::new(),
        };
        for _ in 0..repeat {
            let f = crate::render(scene, opts)?;
            t.wall_ms.push(f.timing.wall_ms);
            t.gpu_ms.extend(f.timing.gpu_ms);
        }
        Ok(t)
    }

    /// Median wall-clock time (rule 2).
    pub fn median_ms(&self) -> f64 {
        median(&self.wall_ms)
    }

    /// Fastest timed render.
    pub fn min_ms(&self) -> f64 {
        self.wall_ms.iter().copied().fold(f64::INFINITY, f64::min)
    }

    /// Slowest timed render.
    pub fn max_ms(&self) -> f64 {
        self.wall_ms.iter().copied().fold(0.0, f64::max)
    }

    /// Median GPU time, where any timed render measured one.
    pub fn gpu_median_ms(&self) -> Option<f64> {
        (!self.gpu_ms.is_empty()).then(|| median(&self.gpu_ms))
    }
}

/// The runs a study skipped (rule 3), and the back ends found unavailable.
#[derive(Clone, Debug, Default)]
pub struct Skips {
    /// What was skipped, merged by back end and reason.
    pub skipped: Vec<Skipped>,
    unavailable: Vec<(Backend, String)>,
}

impl Skips {
    /// Times the run `label` ([`Timed::run`]), or records it as skipped and
    /// answers `None` (rule 3). Errors on any other render error.
    pub fn timed(
        &mut self,
        scene: &Scene,
        opts: &RenderOptions,
        label: &str,
        repeat: usize,
    ) -> Result<Option<Timed>> {
        if let Some((_, reason)) = self.unavailable.iter().find(|u| u.0 == opts.backend) {
            let reason = reason.clone();
            self.push(opts.backend, label, reason);
            return Ok(None);
        }
        match Timed::run(scene, opts, repeat) {
            Ok(t) => Ok(Some(t)),
            Err(e @ (Error::Unsupported { .. } | Error::GpuUnavailable(_))) => {
                if matches!(e, Error::GpuUnavailable(_)) {
                    self.unavailable.push((opts.backend, e.to_string()));
                }
                self.push(opts.backend, label, e.to_string());
                Ok(None)
            }
            Err(e) => Err(e),
        }
    }

    /// Adds a skipped run, merged into the entry of the same back end and
    /// reason when there is one.
    fn push(&mut self, backend: Backend, label: &str, reason: String) {
        match self
            .skipped
            .iter_mut()
            .find(|s| s.backend == backend.name() && s.reason == reason)
        {
            Some(s) => s.labels.push(label.to_string()),
            None => self.skipped.push(Skipped {
                backend: backend.name().into(),
                labels: vec![label.to_string()],
                reason,
            }),
        }
    }
}

/// Checks what every study needs: at least one timed render and one back end.
pub fn check_plan(repeat: usize, backends: &[Backend]) -> Result<()> {
    if repeat == 0 {
        return Err(Error::option("repeat", "needs at least one timed render"));
    }
    if backends.is_empty() {
        return Err(Error::option("backends", "needs at least one back end"));
    }
    Ok(())
}

/// "N timed render(s)", for headers.
pub fn renders(n: usize) -> String {
    format!("{n} timed render{}", if n == 1 { "" } else { "s" })
}

/// A CSV cell: quoted when it holds a comma, quote or line break.
pub fn csv_cell(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// An optional number as a CSV cell: empty when absent.
pub fn csv_opt(v: Option<f64>) -> String {
    v.map_or(String::new(), |v| v.to_string())
}

/// A header line of `columns`, then one line per row of cells.
pub fn csv(columns: &[&str], rows: impl Iterator<Item = Vec<String>>) -> String {
    let mut out = columns.join(",");
    out.push('\n');
    for cells in rows {
        out.push_str(&cells.join(","));
        out.push('\n');
    }
    out
}

/// Writes `contents` to `path`, the error naming the file.
pub fn write_file(path: &Path, contents: impl AsRef<[u8]>) -> Result<()> {
    std::fs::write(path, contents).map_err(|source| Error::Io {
        path: path.to_owned(),
        source,
    })
}

/// `value` as pretty JSON with a final newline, written to `path`.
pub fn write_json(path: &Path, value: &impl Serialize) -> Result<()> {
    let json = serde_json::to_string_pretty(value).map_err(|e| Error::Io {
        path: path.to_owned(),
        source: std::io::Error::other(e),
    })?;
    write_file(path, json + "\n")
}

/// Writes a study's files (rule 4), `STEM.json` (`value`), `STEM.csv`
/// (`csv`) and, with the `plots` feature, `STEM.svg` and `STEM.png` (`plot`),
/// into `out_dir` (created if missing), and returns the paths written.
pub fn write_study(
    out_dir: &Path,
    stem: &str,
    value: &impl Serialize,
    csv: String,
    plot: &Plot,
) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(out_dir).map_err(|source| Error::Io {
        path: out_dir.to_owned(),
        source,
    })?;
    let path = |ext: &str| out_dir.join(format!("{stem}.{ext}"));
    let (json_path, csv_path) = (path("json"), path("csv"));
    write_json(&json_path, value)?;
    write_file(&csv_path, csv)?;
    #[cfg(feature = "plots")]
    {
        let (svg, png) = (path("svg"), path("png"));
        write_file(&svg, super::plot::svg(plot)?)?;
        super::plot::save_png(&super::plot::png(plot)?, &png)?;
        Ok(vec![json_path, csv_path, svg, png])
    }
    #[cfg(not(feature = "plots"))]
    {
        let _ = plot; // drawn only with the `plots` feature
        Ok(vec![json_path, csv_path])
    }
}

/// Whether this build draws plots (the `plots` feature): when not, studies
/// write no `.svg` or `.png`.
pub const DRAWS_PLOTS: bool = cfg!(feature = "plots");
