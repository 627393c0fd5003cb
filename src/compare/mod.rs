//! Comparison of strategies against the ground truth: renders the reference
//! (CPU A-buffer, exact opacity) and each requested run, measures each run's
//! error ([`metrics`]), draws its error map ([`errormap`]), and writes the
//! images and `report.json` ([`report`]).
//!
//! Files written into the output folder:
//!
//! - `reference.png`: the reference render;
//! - `<label>-overflow.png` for every run of a strategy with bounded layers
//!   (its `Frame::overflow_map`: fragments merged, tailed or dropped per
//!   pixel; [`errormap::overflow_map`]);
//! - `<label>.png` and `<label>-error.png` for every run, where the label's
//!   characters other than ASCII letters, digits, `.`, `_` and `-` become
//!   `_` in the file name only (`peel:4-exact` gives `peel_4-exact.png`);
//!   the JSON keeps the label as it is;
//! - `report.json`.
//!
//! Rules:
//!
//! 1. A run that asks for the reference's own configuration (CPU, A-buffer,
//!    exact) reuses the reference frame instead of rendering it again: its
//!    errors are then 0 by construction and its time is the reference's.
//! 2. A run whose back end lacks its strategy ([`Error::Unsupported`]) is
//!    skipped, said through `progress`, left out of the report's runs and
//!    named in its `skipped`; any other error ends the comparison.
//! 3. Labels must give distinct file names, none of them `reference`.
//!
//! The studies: error against run time, every strategy and knob timed:
//! [`sweep`]; how each strategy's cost grows with the work: [`scale`]; the
//! extreme suite against closed forms: [`stability`]. Sweep and scale fill
//! in one skeleton, [`study`] (timing, medians, skips, CSV, files), and
//! describe their plots as plain data series ([`series`]), which `plot`
//! draws (`plots` feature). Imports run one way: `sweep`, `scale` ->
//! `study`, `series` -> nothing of the studies; `plot` -> `series`, `text`.

pub mod errormap;
pub mod html;
pub mod metrics;
pub mod orbit;
#[cfg(feature = "plots")]
pub mod plot;
pub mod report;
pub mod scale;
pub mod series;
pub mod stability;
pub mod study;
pub mod suite;
pub mod sweep;
#[cfg(feature = "plots")]
pub mod text;
pub mod throughput;

use crate::error::{Error, Result};
use crate::options::{Backend, RenderOptions, Strategy};
use crate::scene::Scene;
use crate::shading::opacity::OpacityModel;
pub use report::RunSpec;
use report::{ReferenceInfo, Report, RunReport};
use std::path::Path;

pub use errormap::error_map;
use metrics::ErrorAccum;
pub use metrics::{compare, ErrorStats};
pub use report::format_table;

/// File stem of the reference render.
pub const REFERENCE_STEM: &str = "reference";

/// Which opacity models a run set covers.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OpacityChoice {
    /// Exact only.
    Exact,
    /// Linearised only.
    Linear,
    /// Both, every strategy twice.
    Both,
}

impl std::str::FromStr for OpacityChoice {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "exact" => Ok(OpacityChoice::Exact),
            "linear" => Ok(OpacityChoice::Linear),
            "both" => Ok(OpacityChoice::Both),
            _ => Err(Error::UnknownName {
                kind: "opacity choice",
                name: s.into(),
                known: "exact, linear, both".into(),
            }),
        }
    }
}

/// The runs of a comparison on `backend`.
///
/// `strategies`: `None` for [`Strategy::DEFAULT_SET`]. `opacity`: `None`
/// means exact, plus the A-buffer with linear opacity when no strategies were
/// given (the default set, which shows the cost of the linearisation alone);
/// otherwise each strategy with the chosen model or models, exact first.
pub fn run_set(
    backend: Backend,
    strategies: Option<&[Strategy]>,
    opacity: Option<OpacityChoice>,
) -> Vec<RunSpec> {
    let list = strategies.unwrap_or(&Strategy::DEFAULT_SET);
    let models: &[OpacityModel] = match opacity {
        None | Some(OpacityChoice::Exact) => &[OpacityModel::Exact],
        Some(OpacityChoice::Linear) => &[OpacityModel::Linear],
        Some(OpacityChoice::Both) => &OpacityModel::ALL,
    };
    let mut runs: Vec<RunSpec> = list
        .iter()
        .flat_map(|&s| models.iter().map(move |&m| RunSpec::new(backend, s, m)))
        .collect();
    if strategies.is_none() && opacity.is_none() {
        runs.push(RunSpec::new(
            backend,
            Strategy::ABuffer,
            OpacityModel::Linear,
        ));
    }
    runs
}

/// A label made safe for a file name: characters other than ASCII letters,
/// digits, `.`, `_` and `-` become `_`.
pub fn file_stem(label: &str) -> String {
    label
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '-') {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// Renders the reference and every run of `runs` of `scene` with the other
/// options of `base` (size, background, shading, threads...), writes the
/// images and `report.json` into `out_dir` (created if missing), and returns
/// the report. `scene_name` is what the report calls the scene; `progress`
/// hears one line per step. See the module docs for the files and rules.
pub fn run_comparison(
    scene: &Scene,
    scene_name: &str,
    base: &RenderOptions,
    runs: &[RunSpec],
    out_dir: &Path,
    progress: impl FnMut(&str),
) -> Result<Report> {
    comparison(scene, scene_name, base, runs, None, out_dir, progress)
}

/// [`run_comparison`] along a camera orbit ([`orbit`]): every run and the
/// reference rendered at each of the orbit's views. The report's errors are
/// pooled over the frames ([`metrics::ErrorAccum`]), `time_ms` is the mean
/// over the frames, the other counters and the still images (render, error
/// map, overflow map) are the first frame's; each run also gets `orbit`:
/// its per-frame RMSE, temporal score and pop pixels, and the file names of
/// its animations `<stem>.gif` and `<stem>-error.gif` (every frame's error
/// map at one scale, the run's largest error over the orbit); the
/// reference's animation is `reference.gif`.
pub fn run_orbit_comparison(
    scene: &Scene,
    scene_name: &str,
    base: &RenderOptions,
    runs: &[RunSpec],
    orbit: orbit::Orbit,
    out_dir: &Path,
    progress: impl FnMut(&str),
) -> Result<Report> {
    orbit.validate()?;
    comparison(
        scene,
        scene_name,
        base,
        runs,
        Some(orbit),
        out_dir,
        progress,
    )
}

/// What a comparison keeps of a run between the frames of an orbit.
struct RunState {
    report: RunReport,
    errors: ErrorAccum,
    temporal: orbit::Temporal,
    time_ms: f64,
    frame_rmse: Vec<f64>,
    animation: Option<orbit::GifWriter>,
    /// Per frame, per pixel errors (NaN for a non-finite pixel), for the
    /// error animation at one scale.
    pixel_errors: Vec<Vec<f32>>,
}

fn comparison(
    scene: &Scene,
    scene_name: &str,
    base: &RenderOptions,
    runs: &[RunSpec],
    orbit: Option<orbit::Orbit>,
    out_dir: &Path,
    mut progress: impl FnMut(&str),
) -> Result<Report> {
    let mut stems = vec![REFERENCE_STEM.to_string()];
    for r in runs {
        let stem = file_stem(&r.label);
        if r.label.is_empty() || stems.contains(&stem) {
            return Err(Error::option(
                "runs",
                format!("label '{}' is empty, repeated or gives the same file name as another ('{stem}')", r.label),
            ));
        }
        stems.push(stem);
    }
    std::fs::create_dir_all(out_dir).map_err(|source| Error::Io {
        path: out_dir.to_owned(),
        source,
    })?;
    let image_error = |path: &Path, e: image::ImageError| Error::Image {
        path: path.to_owned(),
        message: e.to_string(),
    };

    let ref_opts = RenderOptions {
        backend: Backend::Cpu,
        strategy: Strategy::ABuffer,
        opacity: OpacityModel::Exact,
        ..base.clone()
    };
    let cameras = match orbit {
        Some(o) => o.cameras(&scene.camera_or_framing()),
        None => vec![scene.camera_or_framing()],
    };
    let mut view = scene.clone();
    let mut skipped = Vec::new();
    let mut states: Vec<Option<RunState>> = Vec::with_capacity(runs.len());
    let mut reference_animation = match orbit {
        Some(_) => Some(orbit::GifWriter::create(
            &out_dir.join(format!("{REFERENCE_STEM}.gif")),
        )?),
        None => None,
    };
    for (f, cam) in cameras.iter().enumerate() {
        // A scene without a camera is framed once, by the first view, so
        // that the orbit turns about one target.
        view.camera = Some(*cam);
        let at = match orbit {
            Some(o) => format!("frame {}/{}: ", f + 1, o.frames),
            None => String::new(),
        };
        progress(&format!(
            "{at}rendering the reference (cpu, abuffer, exact)"
        ));
        let reference = crate::render(&view, &ref_opts)?;
        if f == 0 {
            reference.save(&out_dir.join(format!("{REFERENCE_STEM}.png")))?;
        }
        if let Some(a) = &mut reference_animation {
            a.add(orbit::over_black(&reference))?;
        }
        for (i, (spec, stem)) in runs.iter().zip(&stems[1..]).enumerate() {
            if f > 0 && states[i].is_none() {
                continue; // skipped at the first frame
            }
            let opts = RenderOptions {
                backend: spec.backend,
                strategy: spec.strategy,
                opacity: spec.opacity,
                ..base.clone()
            };
            let rendered;
            let frame = if (opts.backend, opts.strategy, opts.opacity)
                == (ref_opts.backend, ref_opts.strategy, ref_opts.opacity)
            {
                progress(&format!(
                    "{at}[{}/{}] {}: the reference itself",
                    i + 1,
                    runs.len(),
                    spec.label
                ));
                &reference
            } else {
                progress(&format!(
                    "{at}[{}/{}] rendering {} on {}",
                    i + 1,
                    runs.len(),
                    spec.label,
                    spec.backend.name()
                ));
                match crate::render(&view, &opts) {
                    Ok(fr) => rendered = fr,
                    Err(e @ Error::Unsupported { .. }) if f == 0 => {
                        progress(&format!("skipped {}: {e}", spec.label));
                        skipped.push(study::Skipped {
                            backend: spec.backend.name().into(),
                            labels: vec![spec.label.clone()],
                            reason: e.to_string(),
                        });
                        states.push(None);
                        continue;
                    }
                    Err(e) => return Err(e),
                }
                &rendered
            };
            if f == 0 {
                let stats = compare(frame, &reference)?;
                let image = format!("{stem}.png");
                let error_image = format!("{stem}-error.png");
                frame.save(&out_dir.join(&image))?;
                let map_path = out_dir.join(&error_image);
                error_map(frame, &reference, None)?
                    .save(&map_path)
                    .map_err(|e| image_error(&map_path, e))?;
                let mut run = RunReport::new(spec, frame, &stats, image, error_image);
                if let Some(counts) = &frame.overflow_map {
                    let name = format!("{stem}-overflow.png");
                    let path = out_dir.join(&name);
                    errormap::overflow_map(counts, frame.width, frame.height)?
                        .save(&path)
                        .map_err(|e| image_error(&path, e))?;
                    run.overflow_image = Some(name);
                }
                let animation = match orbit {
                    Some(_) => Some(orbit::GifWriter::create(
                        &out_dir.join(format!("{stem}.gif")),
                    )?),
                    None => None,
                };
                states.push(Some(RunState {
                    report: run,
                    errors: ErrorAccum::default(),
                    temporal: orbit::Temporal::default(),
                    time_ms: 0.0,
                    frame_rmse: Vec::new(),
                    animation,
                    pixel_errors: Vec::new(),
                }));
            }
            let Some(state) = states[i].as_mut() else {
                continue;
            };
            if orbit.is_none() {
                continue; // one frame: the report is complete
            }
            state.frame_rmse.push(state.errors.add(frame, &reference)?);
            state.temporal.add(frame, &reference);
            state.time_ms += frame.timing.wall_ms;
            if let Some(a) = &mut state.animation {
                a.add(orbit::over_black(frame))?;
            }
            state.pixel_errors.push(
                frame
                    .pixels
                    .iter()
                    .zip(&reference.pixels)
                    .map(|(t, r)| {
                        if t.iter().chain(r).all(|v| v.is_finite()) {
                            metrics::pixel_error(*t, *r) as f32
                        } else {
                            f32::NAN
                        }
                    })
                    .collect(),
            );
        }
    }

    let mut report = Report {
        scene: scene_name.into(),
        width: base.width,
        height: base.height,
        reference: ReferenceInfo {
            backend: Backend::Cpu.name().into(),
            strategy: Strategy::ABuffer.label(),
            opacity: OpacityModel::Exact.name().into(),
        },
        orbit,
        runs: Vec::with_capacity(runs.len()),
        skipped,
    };
    for (state, stem) in states.into_iter().zip(&stems[1..]) {
        let Some(state) = state else { continue };
        let mut run = state.report;
        if let Some(o) = orbit {
            progress(&format!("writing the animations of {}", run.measures.label));
            run.measures.set_errors(&state.errors.finish());
            run.measures.time_ms = state.time_ms / f64::from(o.frames);
            let scale = state
                .pixel_errors
                .iter()
                .flatten()
                .filter(|e| e.is_finite())
                .fold(0.0f32, |a, &e| a.max(e));
            let error_animation = format!("{stem}-error.gif");
            let mut gif = orbit::GifWriter::create(&out_dir.join(&error_animation))?;
            for errors in &state.pixel_errors {
                let errors: Vec<Option<f64>> = errors
                    .iter()
                    .map(|&e| e.is_finite().then_some(f64::from(e)))
                    .collect();
                gif.add(errormap::heat_map(
                    &errors,
                    base.width,
                    base.height,
                    Some(f64::from(scale)),
                )?)?;
            }
            let (pop_pixels, pop_pixels_max) = state.temporal.pops();
            run.orbit = Some(orbit::OrbitMeasures {
                frame_rmse: state.frame_rmse,
                temporal: state.temporal.score(),
                pop_pixels,
                pop_pixels_max,
                animation: format!("{stem}.gif"),
                error_animation,
            });
        }
        report.runs.push(run);
    }

    let path = out_dir.join("report.json");
    let json = serde_json::to_string_pretty(&report).map_err(|e| Error::Io {
        path: path.clone(),
        source: std::io::Error::other(e),
    })?;
    std::fs::write(&path, json + "\n").map_err(|source| Error::Io {
        path: path.clone(),
        source,
    })?;
    progress(&format!("wrote {}", path.display()));
    Ok(report)
}
