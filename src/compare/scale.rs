//! Scaling study: how each strategy's cost grows with the work
//! (`oit sweep --scale PARAM=V1,V2,...`).
//!
//! [`run_scale`] varies one parameter of a preset (`count` of `spheres`,
//! `layers` of `stack`...) or the frame size (`size`: square frames of
//! V x V pixels), renders every point with each of [`scale_strategies`]
//! (exact opacity) on each back end, one warm-up and `repeat` timed renders
//! as every study does ([`super::study`]), and records the median time
//! against the number of translucent fragments in view. [`Scale::write`]
//! writes `scale.json`, `scale.csv`, and with the `plots` feature
//! `scale.svg` and `scale.png` (drawn from [`Scale::plot`]).
//!
//! What to expect: the A-buffer's cost is about linear in the fragments
//! (each is shaded, stored and sorted once per pixel; the sort is
//! `n log n` in the depth complexity); peeling rasterizes the geometry once
//! per layer, so its cost is about layers x geometry; the triangle painter
//! pays a sort of the triangles plus one blend per fragment.
//!
//! Rules: the x of a point is the fragment count of its A-buffer render
//! (every strategy at that point sees the same fragments; peeling's
//! `fragments` counts them once each, not once per pass). Runs a back end
//! cannot do are skipped (rule 3 of [`super::study`]).

use super::metrics::compare;
use super::series::{palette, Corner, HeaderLine, Marker, Plot, Point, Series, Tone};
use super::study::{self, csv_cell, csv_opt, Skipped, Skips, Step};
use crate::error::{Error, Result};
use crate::options::{Backend, RenderOptions, Strategy, MAX_DIMENSION};
use crate::pipeline::analysis::analyze;
use crate::scene::Scene;
use crate::shading::opacity::OpacityModel;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The strategies a scaling study times.
/// (The strategy table's `scale` lists, in table order.)
pub fn scale_strategies() -> Vec<Strategy> {
    Strategy::scale_set()
}

/// Size of the scaling plot, pixels.
pub const PLOT_SIZE: (u32, u32) = (1100, 750);

/// The parameter name that scales the frame size instead of the scene.
pub const SIZE_PARAM: &str = "size";

/// One strategy at one point of the study.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ScaleRun {
    /// Back end name.
    pub backend: String,
    /// Strategy label.
    pub strategy: String,
    /// Median wall-clock time, milliseconds.
    pub time_ms: f64,
    /// Fastest timed render, milliseconds.
    pub time_ms_min: f64,
    /// Slowest timed render, milliseconds.
    pub time_ms_max: f64,
    /// Median GPU time, milliseconds, where measured.
    pub gpu_time_ms: Option<f64>,
    /// Translucent fragments the render reported.
    pub fragments: u64,
    /// Layers composited.
    pub layers: u32,
    /// Peak bytes of compositing storage.
    pub peak_bytes: u64,
    /// RMSE against the CPU A-buffer (exact) at this point.
    pub rmse: f64,
    /// For `auto`: the strategy it ran.
    pub auto_chosen: Option<String>,
}

/// One value of the scaled parameter.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ScalePoint {
    /// The parameter's value.
    pub value: f64,
    /// The scene spec rendered.
    pub scene: String,
    /// Frame width in pixels.
    pub width: u32,
    /// Frame height in pixels.
    pub height: u32,
    /// Translucent fragments in view (the A-buffer's count): the x axis.
    pub fragments: u64,
    /// Translucent (blended) triangles in the scene.
    pub triangles: u64,
    /// Largest depth complexity in view.
    pub depth_complexity: u32,
    /// The runs at this point.
    pub runs: Vec<ScaleRun>,
}

/// A whole study: what `scale.json` holds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Scale {
    /// The scene as the user named it, before scaling.
    pub scene: String,
    /// The parameter varied (`count`, `layers`, `size`...).
    pub param: String,
    /// Timed renders per run.
    pub repeat: usize,
    /// One entry per value, in the order given.
    pub points: Vec<ScalePoint>,
    /// Runs that could not be run.
    pub skipped: Vec<Skipped>,
}

/// Parses `PARAM=V1,V2,...` into the name and values.
///
/// ```
/// use oit::compare::scale::parse_scale;
/// assert_eq!(parse_scale("count=8,27").unwrap(), ("count".to_string(), vec![8.0, 27.0]));
/// assert!(parse_scale("count").is_err());
/// assert!(parse_scale("count=8,x").is_err());
/// ```
pub fn parse_scale(s: &str) -> Result<(String, Vec<f64>)> {
    let bad = |why: &str| Error::option("scale", format!("'{s}' is not PARAM=V1,V2,...: {why}"));
    let (k, vs) = s.split_once('=').ok_or_else(|| bad("no '='"))?;
    let k = k.trim();
    if k.is_empty() {
        return Err(bad("no parameter name"));
    }
    let values = vs
        .split(',')
        .map(|v| {
            let x: f64 = v
                .trim()
                .parse()
                .map_err(|_| bad("a value is not a number"))?;
            if x.is_finite() && x >= 0.0 {
                Ok(x)
            } else {
                Err(bad("values must be finite and non-negative"))
            }
        })
        .collect::<Result<Vec<f64>>>()?;
    Ok((k.to_string(), values))
}

/// The scene spec and frame size of the point `param = value` of `scene`,
/// from the frame size `base_size`: the size itself for [`SIZE_PARAM`]
/// (`value` x `value`), else `scene` with `param=value` appended to its
/// parameters (a later value overrides an earlier one).
///
/// ```
/// use oit::compare::scale::point_spec;
/// assert_eq!(point_spec("spheres", "count", 8.0, (64, 64)).unwrap(), ("spheres:count=8".to_string(), (64, 64)));
/// assert_eq!(point_spec("stack:alpha=0.3", "layers", 4.0, (64, 64)).unwrap().0, "stack:alpha=0.3,layers=4");
/// assert_eq!(point_spec("stack", "size", 128.0, (64, 64)).unwrap(), ("stack".to_string(), (128, 128)));
/// ```
pub fn point_spec(
    scene: &str,
    param: &str,
    value: f64,
    base_size: (u32, u32),
) -> Result<(String, (u32, u32))> {
    if param == SIZE_PARAM {
        if value.fract() != 0.0 || !(1.0..=f64::from(MAX_DIMENSION)).contains(&value) {
            return Err(Error::option(
                "scale",
                format!("size={value} must be an integer in [1, {MAX_DIMENSION}]"),
            ));
        }
        return Ok((scene.to_string(), (value as u32, value as u32)));
    }
    let sep = if scene.contains(':') { ',' } else { ':' };
    Ok((format!("{scene}{sep}{param}={value}"), base_size))
}

/// Runs the study of `param` over `values` for the scene `scene_spec`:
/// `load` builds the scene of each point's spec (a preset, or for `size` any
/// scene the caller can load), with the other options of `base`. Errors when
/// `repeat` is 0 or a list is empty, on a bad value or spec, and on render
/// errors other than the skipped kinds.
#[allow(clippy::too_many_arguments)]
pub fn run_scale(
    scene_spec: &str,
    param: &str,
    values: &[f64],
    base: &RenderOptions,
    backends: &[Backend],
    repeat: usize,
    mut load: impl FnMut(&str) -> Result<Scene>,
    mut progress: impl FnMut(Step<'_>),
) -> Result<Scale> {
    study::check_plan(repeat, backends)?;
    if values.is_empty() {
        return Err(Error::option("scale", "needs at least one value"));
    }
    let per_point = backends.len() * scale_strategies().len() + 1;
    let total = values.len() * per_point;
    let mut study = Scale {
        scene: scene_spec.into(),
        param: param.into(),
        repeat,
        points: Vec::with_capacity(values.len()),
        skipped: Vec::new(),
    };
    let mut skips = Skips::default();
    for (p, &value) in values.iter().enumerate() {
        let (spec, (width, height)) =
            point_spec(scene_spec, param, value, (base.width, base.height))?;
        let step = |k: usize| p * per_point + k;
        progress(Step {
            done: step(0),
            total,
            message: &format!("{param}={value}: reference"),
        });
        let scene = load(&spec)?;
        let opts = RenderOptions {
            width,
            height,
            ..base.clone()
        };
        let analysis = analyze(&scene, &opts)?;
        let reference = study::reference(&scene, &opts)?;
        let mut point = ScalePoint {
            value,
            scene: spec,
            width,
            height,
            fragments: reference.stats.fragments,
            triangles: analysis.primitives.blended,
            depth_complexity: analysis.depth_complexity.max,
            runs: Vec::new(),
        };
        let mut k = 1;
        for &backend in backends {
            for strategy in scale_strategies() {
                let label = format!("{param}={value} {}", strategy.label());
                progress(Step {
                    done: step(k),
                    total,
                    message: &format!("{} {label}", backend.name()),
                });
                k += 1;
                let ropts = RenderOptions {
                    backend,
                    strategy,
                    opacity: OpacityModel::Exact,
                    ..opts.clone()
                };
                let Some(t) = skips.timed(&scene, &ropts, &label, repeat)? else {
                    continue;
                };
                let f = &t.frame;
                point.runs.push(ScaleRun {
                    backend: backend.name().into(),
                    strategy: strategy.label(),
                    time_ms: t.median_ms(),
                    time_ms_min: t.min_ms(),
                    time_ms_max: t.max_ms(),
                    gpu_time_ms: t.gpu_median_ms(),
                    fragments: f.stats.fragments,
                    layers: f.stats.layers,
                    peak_bytes: f.stats.peak_bytes,
                    rmse: compare(f, &reference)?.rmse,
                    auto_chosen: f.auto.as_ref().map(|a| a.chosen.label()),
                });
            }
        }
        study.points.push(point);
    }
    study.skipped = skips.skipped;
    progress(Step {
        done: total,
        total,
        message: "done",
    });
    Ok(study)
}

/// The columns of `scale.csv`, in order.
pub const CSV_COLUMNS: [&str; 17] = [
    "param",
    "value",
    "scene",
    "width",
    "height",
    "point_fragments",
    "triangles",
    "depth_complexity",
    "backend",
    "strategy",
    "time_ms",
    "time_ms_min",
    "time_ms_max",
    "gpu_time_ms",
    "layers",
    "peak_bytes",
    "rmse",
];

impl Scale {
    /// `scale.csv`: a header line of [`CSV_COLUMNS`], then one line per run
    /// (point by point); an absent GPU time is an empty cell.
    pub fn to_csv(&self) -> String {
        let rows = self.points.iter().flat_map(|p| {
            p.runs.iter().map(move |r| {
                vec![
                    csv_cell(&self.param),
                    p.value.to_string(),
                    csv_cell(&p.scene),
                    p.width.to_string(),
                    p.height.to_string(),
                    p.fragments.to_string(),
                    p.triangles.to_string(),
                    p.depth_complexity.to_string(),
                    csv_cell(&r.backend),
                    csv_cell(&r.strategy),
                    r.time_ms.to_string(),
                    r.time_ms_min.to_string(),
                    r.time_ms_max.to_string(),
                    csv_opt(r.gpu_time_ms),
                    r.layers.to_string(),
                    r.peak_bytes.to_string(),
                    r.rmse.to_string(),
                ]
            })
        });
        study::csv(&CSV_COLUMNS, rows)
    }

    /// Writes `scale.json`, `scale.csv` and (with the `plots` feature)
    /// `scale.svg` and `scale.png` into `out_dir` (created if missing) and
    /// returns the paths written.
    pub fn write(&self, out_dir: &Path) -> Result<Vec<PathBuf>> {
        study::write_study(out_dir, "scale", self, self.to_csv(), &self.plot())
    }

    /// The (back end, strategy) pairs that ran, in the order first run.
    fn columns(&self) -> Vec<(String, String)> {
        let mut columns: Vec<(String, String)> = Vec::new();
        for r in self.points.iter().flat_map(|p| &p.runs) {
            let c = (r.backend.clone(), r.strategy.clone());
            if !columns.contains(&c) {
                columns.push(c);
            }
        }
        columns
    }

    /// The time-against-fragments plot: one joined series per back end and
    /// strategy (colour by strategy, marker by back end), x the point's
    /// fragments (at least 1, for the log axis), and a dashed line
    /// proportional to the fragments through the first A-buffer point.
    pub fn plot(&self) -> Plot {
        let x_of = |f: u64| (f as f64).max(1.0);
        let columns = self.columns();
        let mut strategies: Vec<&str> = Vec::new();
        for (_, s) in &columns {
            if !strategies.contains(&s.as_str()) {
                strategies.push(s);
            }
        }
        let series = columns
            .iter()
            .map(|(backend, strategy)| Series {
                label: format!("{strategy} ({backend})"),
                marker: match backend.as_str() {
                    "cpu" => Marker::Circle,
                    _ => Marker::Triangle,
                },
                colour: palette(strategies.iter().position(|s| s == strategy).unwrap_or(0)),
                filled: true,
                joined: true,
                points: self
                    .points
                    .iter()
                    .filter_map(|p| {
                        p.runs
                            .iter()
                            .find(|r| &r.backend == backend && &r.strategy == strategy)
                            .map(|r| Point::at(x_of(p.fragments), r.time_ms))
                    })
                    .collect(),
            })
            .collect();
        let values: Vec<String> = self.points.iter().map(|p| p.value.to_string()).collect();
        Plot {
            size: PLOT_SIZE,
            header: vec![
                HeaderLine {
                    text: format!(
                        "Time against fragments: {} scaled by {} ({})",
                        self.scene,
                        self.param,
                        values.join(", ")
                    ),
                    top: 10,
                    size: 22,
                    tone: Tone::Title,
                },
                HeaderLine {
                    text: format!(
                        "Median of {}, exact opacity. Dashed grey: a cost proportional to the fragments, through the first A-buffer point.",
                        study::renders(self.repeat)
                    ),
                    top: 40,
                    size: 14,
                    tone: Tone::Caption,
                },
            ],
            header_height: 70,
            x_desc: "translucent fragments in view (log scale)".into(),
            y_desc: "median wall-clock time per frame (ms, log scale)".into(),
            x_pad: 1.3,
            y_pad: 1.5,
            y_also: None,
            marker_radius: 4,
            front: None,
            proportional_guide: self.points.iter().find_map(|p| {
                p.runs
                    .iter()
                    .find(|r| r.strategy == "abuffer")
                    .map(|r| (x_of(p.fragments), r.time_ms))
            }),
            series,
            legend: Corner::UpperLeft,
        }
    }
}

/// The study as a text table: one row per point, the fragment count, depth
/// complexity, and each strategy's median time in ms (per back end).
pub fn format_scale_table(study: &Scale) -> String {
    let columns = study.columns();
    let mut header: Vec<String> = vec![study.param.clone(), "fragments".into(), "depth".into()];
    header.extend(columns.iter().map(|(b, s)| format!("{s} {b} ms")));
    let rows: Vec<Vec<String>> = study
        .points
        .iter()
        .map(|p| {
            let mut row = vec![
                p.value.to_string(),
                p.fragments.to_string(),
                p.depth_complexity.to_string(),
            ];
            for (b, s) in &columns {
                row.push(
                    p.runs
                        .iter()
                        .find(|r| &r.backend == b && &r.strategy == s)
                        .map_or("-".into(), |r| format!("{:.2}", r.time_ms)),
                );
            }
            row
        })
        .collect();
    let header: Vec<&str> = header.iter().map(String::as_str).collect();
    let mut out = super::report::aligned(&header, &rows);
    for s in &study.skipped {
        out.push_str(&format!(
            "skipped on {}: {} ({} runs)\n",
            s.backend,
            s.reason,
            s.labels.len()
        ));
    }
    out
}
