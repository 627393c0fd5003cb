//! Suites: one comparison per case over many scenes, sizes and views, a
//! leaderboard over all of them, and the work split into shards that any
//! scheduler (Slurm, GNU parallel, a shell loop) can run apart and merge.
//!
//! # The suite file (TOML or JSON, by its extension)
//!
//! ```toml
//! name = "small"
//! sizes = ["128x128"]            # WxH; every scene, unless it says otherwise
//! backends = ["cpu", "gpu"]
//! strategies = "all"             # "all" (= "default"), or a list: ["abuffer", "peel:4", "wboit:fp16"]
//! opacity = ["exact"]            # any of "exact", "linear"
//! views = [0]                    # camera variants: degrees turned about the camera's up axis
//! gpu_budget_s = 8               # optional (default DEFAULT_GPU_BUDGET_S)
//! html = true                    # each case's report.html (default true)
//!
//! [[scenes]]
//! scene = "spheres:count=64"     # a preset spec or a .gltf/.glb file (relative to the suite file)
//! views = [0, 30]                # optional overrides of the suite's
//! [[scenes]]
//! scene = "../../scenes/Duck.glb"
//! force_alpha = 0.5
//! ```
//!
//! Unknown keys are errors (a misspelt `size` must not silently run the
//! default). Per scene, `sizes`, `views`, `backends`, `strategies` and
//! `opacity` override the suite's.
//!
//! # Rules
//!
//! 1. **Cases.** A case is one scene at one size from one view: one
//!    comparison ([`super::run_comparison`]) against the CPU A-buffer with
//!    exact opacity, whose runs are every (back end, strategy, opacity
//!    model) of the scene, labelled `<strategy>-<opacity>@<backend>`. Cases
//!    come in file order (scene, then size, then view) and are named
//!    `NNN-<scene>-<W>x<H>-v<degrees>` ([`file_stem`](super::file_stem) of
//!    the scene spec, file names without their folder).
//! 2. **Planning** ([`Suite::plan`]) loads every scene and analyses each
//!    case's view ([`analysis`](crate::pipeline::analysis)): its
//!    translucent triangles, fragments and depth complexity give each run's
//!    estimated cost ([`estimate_ms`]) and decide the GPU runs left out: one
//!    estimated over `gpu_budget_s` seconds (the estimate is lavapipe's:
//!    GPU depth peeling of `spheres` at 256x256, 19 passes, takes 40 s
//!    there; on a hardware GPU raise the budget) is skipped, said before
//!    anything runs and recorded with the reason. The plan is
//!    the same on every machine that runs the same binary on the same file
//!    and scenes; its digest ([`Plan::digest`]) ties shards to it. A suite
//!    with GPU runs on a machine without an adapter is refused here, once,
//!    rather than failing in every case.
//! 3. **Shards** ([`assign`]): `--shard I/N` runs the cases that longest-
//!    processing-time-first assignment of the estimated costs gives shard
//!    `I` (largest case first, each to the shard with the least estimated
//!    work, ties to the lower index): deterministic, every case in exactly
//!    one shard, and no shard more than 4/3 of the best possible balance
//!    of the estimates (Graham's bound for LPT).
//! 4. **Files.** A shard writes `shard.json` ([`run::ShardRecord`]) before
//!    its first case and again after every case, `"status": "running"`
//!    until its last case is done; each case's comparison goes to
//!    `cases/<id>/` (`job.json`: what it runs, then `report.json`, images,
//!    `report.html`). A case whose
//!    comparison fails is recorded as failed with the error, and the shard
//!    goes on. An unsharded run (shard 1/1) then writes the suite's files
//!    into the same folder; shards are combined by [`board::merge_dirs`]
//!    (`oit suite merge`), which writes the same files: `suite.json`
//!    ([`board::SuiteResult`]), `suite.csv` (the leaderboard), `runs.csv`
//!    (every run of every case) and `suite.html`.
//! 5. **Nothing silently missing.** Merging names every shard not given,
//!    every shard that stopped before its end, and every case they leave
//!    without a result (status `missing`), and the result says
//!    `"complete": false`; the CLI then exits with an error after writing
//!    the files.

pub mod board;
pub mod run;

use super::report::RunSpec;
use super::study::Skipped;
use crate::error::{Error, Result};
use crate::options::{parse_size, Backend, RenderOptions, Strategy};
use crate::pipeline::analysis;
use crate::scene::Scene;
use crate::shading::opacity::OpacityModel;
use crate::strategy::Demand;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The built-in default suite (`oit suite --default`), the text of
/// `examples/suites/default.toml`.
pub const DEFAULT_SUITE: &str = include_str!("../../../examples/suites/default.toml");

/// The folder the default suite's relative paths start from: its own, in
/// the source tree this crate was built from.
pub const DEFAULT_SUITE_DIR: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/suites");

/// Estimated seconds ([`estimate_ms`]) above which a GPU run is skipped
/// when the suite does not set `gpu_budget_s`.
pub const DEFAULT_GPU_BUDGET_S: f64 = 15.0;

/// A suite file as written (see the module docs).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SuiteFile {
    /// The suite's name.
    pub name: String,
    /// Frame sizes, `WxH`.
    #[serde(default = "default_sizes")]
    pub sizes: Vec<String>,
    /// Back ends: `cpu`, `gpu`.
    #[serde(default = "default_backends")]
    pub backends: Vec<String>,
    /// `"all"`/`"default"`, or strategy specs.
    #[serde(default)]
    pub strategies: StrategyList,
    /// Opacity models: `exact`, `linear`.
    #[serde(default = "default_opacity")]
    pub opacity: Vec<String>,
    /// Camera variants: degrees turned about the camera's up axis.
    #[serde(default = "default_views")]
    pub views: Vec<f32>,
    /// GPU runs estimated over this many seconds are skipped.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gpu_budget_s: Option<f64>,
    /// Whether each case writes its `report.html`.
    #[serde(default = "default_html")]
    pub html: bool,
    /// The scenes, in order.
    pub scenes: Vec<SceneEntry>,
}

/// One scene of a suite file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneEntry {
    /// A preset spec or a glTF file (relative to the suite file's folder).
    pub scene: String,
    /// Make every material translucent with this opacity.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub force_alpha: Option<f32>,
    /// Overrides the suite's `sizes`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sizes: Option<Vec<String>>,
    /// Overrides the suite's `views`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub views: Option<Vec<f32>>,
    /// Overrides the suite's `backends`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub backends: Option<Vec<String>>,
    /// Overrides the suite's `strategies`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub strategies: Option<StrategyList>,
    /// Overrides the suite's `opacity`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub opacity: Option<Vec<String>>,
}

/// The strategies of a suite or scene.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum StrategyList {
    /// `"all"` or `"default"`: [`Strategy::DEFAULT_SET`], every entry's
    /// `compare` list of the strategy table.
    Named(String),
    /// Strategy specs, as `oit strategies` writes them.
    List(Vec<String>),
}

impl Default for StrategyList {
    fn default() -> Self {
        StrategyList::Named("all".into())
    }
}

fn default_sizes() -> Vec<String> {
    vec!["256x256".into()]
}
fn default_backends() -> Vec<String> {
    vec!["cpu".into()]
}
fn default_opacity() -> Vec<String> {
    vec!["exact".into()]
}
fn default_views() -> Vec<f32> {
    vec![0.0]
}
fn default_html() -> bool {
    true
}

/// A suite: its file, where it came from, and the folder its relative
/// scene paths start from.
#[derive(Clone, Debug, PartialEq)]
pub struct Suite {
    /// What the file says (after any overrides).
    pub file: SuiteFile,
    /// Where it came from: the file's path, or `built-in default`.
    pub source: String,
    /// The folder relative glTF paths are resolved against.
    pub dir: PathBuf,
}

impl Suite {
    /// Reads a suite file: `.toml` or `.json` by extension. Errors name the
    /// file and what was wrong in it.
    pub fn load(path: &Path) -> Result<Suite> {
        let text = std::fs::read_to_string(path).map_err(|source| Error::Io {
            path: path.to_owned(),
            source,
        })?;
        let source = path.display().to_string();
        let dir = path
            .parent()
            .map(Path::to_path_buf)
            .unwrap_or_else(|| PathBuf::from("."));
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        match ext.as_deref() {
            Some("toml") => Suite::from_toml(&text, &source, &dir),
            Some("json") => Suite::from_json(&text, &source, &dir),
            _ => Err(suite_error(
                &source,
                "a suite file ends in .toml or .json".to_string(),
            )),
        }
    }

    /// Parses a suite from JSON text; `source` names it in errors.
    pub fn from_json(text: &str, source: &str, dir: &Path) -> Result<Suite> {
        let file: SuiteFile =
            serde_json::from_str(text).map_err(|e| suite_error(source, e.to_string()))?;
        Suite::new(file, source, dir)
    }

    /// Parses a suite from TOML text; `source` names it in errors.
    #[cfg(feature = "toml")]
    pub fn from_toml(text: &str, source: &str, dir: &Path) -> Result<Suite> {
        let file: SuiteFile =
            toml::from_str(text).map_err(|e| suite_error(source, e.to_string()))?;
        Suite::new(file, source, dir)
    }

    /// Without the `toml` feature a TOML suite is refused, saying so.
    #[cfg(not(feature = "toml"))]
    pub fn from_toml(_text: &str, source: &str, _dir: &Path) -> Result<Suite> {
        Err(suite_error(
            source,
            "this build has no TOML parser (the `toml` feature): write the suite as JSON".into(),
        ))
    }

    /// The built-in default suite ([`DEFAULT_SUITE`]).
    pub fn builtin_default() -> Result<Suite> {
        let file: SuiteFile = toml_or_json_default()?;
        Suite::new(file, "built-in default", Path::new(DEFAULT_SUITE_DIR))
    }

    fn new(file: SuiteFile, source: &str, dir: &Path) -> Result<Suite> {
        let suite = Suite {
            file,
            source: source.into(),
            dir: dir.to_owned(),
        };
        suite.check()?;
        Ok(suite)
    }

    /// Replaces every size of the suite and its scenes with `sizes`.
    pub fn set_sizes(&mut self, sizes: Vec<String>) -> Result<()> {
        self.file.sizes = sizes;
        for s in &mut self.file.scenes {
            s.sizes = None;
        }
        self.check()
    }

    /// Replaces every back end of the suite and its scenes with `backends`.
    pub fn set_backends(&mut self, backends: Vec<String>) -> Result<()> {
        self.file.backends = backends;
        for s in &mut self.file.scenes {
            s.backends = None;
        }
        self.check()
    }

    /// Checks what can be checked without loading scenes: names, sizes,
    /// views, an empty list.
    fn check(&self) -> Result<()> {
        let f = &self.file;
        let err = |m: String| Err(suite_error(&self.source, m));
        if f.scenes.is_empty() {
            return err("no scenes: add at least one [[scenes]] entry".into());
        }
        for (i, s) in f.scenes.iter().enumerate() {
            let at = format!("scenes[{i}] ('{}')", s.scene);
            let r = self.resolved(s, &at)?;
            if r.sizes.is_empty() || r.views.is_empty() || r.runs.is_empty() {
                return err(format!(
                    "{at}: no cases (an empty list of sizes, views, back ends, strategies or opacity models)"
                ));
            }
            if let Some(a) = s.force_alpha {
                if !(0.0..=1.0).contains(&a) {
                    return err(format!("{at}: force_alpha {a} is not in [0, 1]"));
                }
            }
        }
        Ok(())
    }

    /// A scene entry with the suite's values filled in, parsed.
    fn resolved(&self, s: &SceneEntry, at: &str) -> Result<Resolved> {
        let f = &self.file;
        let err = |m: String| suite_error(&self.source, format!("{at}: {m}"));
        let sizes = s
            .sizes
            .as_ref()
            .unwrap_or(&f.sizes)
            .iter()
            .map(|t| parse_size(t).map_err(|e| err(format!("size '{t}': {e}"))))
            .collect::<Result<Vec<_>>>()?;
        let views = s.views.clone().unwrap_or_else(|| f.views.clone());
        if let Some(v) = views.iter().find(|v| !(v.is_finite() && v.abs() <= 360.0)) {
            return Err(err(format!(
                "view {v} is not a turn in [-360, 360] degrees"
            )));
        }
        let backends = s
            .backends
            .as_ref()
            .unwrap_or(&f.backends)
            .iter()
            .map(|t| match t.parse::<Backend>() {
                Ok(Backend::Auto) => Err(err(
                    "back end 'auto' picks per frame: name cpu or gpu".into()
                )),
                Ok(b) => Ok(b),
                Err(e) => Err(err(e.to_string())),
            })
            .collect::<Result<Vec<_>>>()?;
        let strategies = match s.strategies.as_ref().unwrap_or(&f.strategies) {
            StrategyList::Named(n) if n == "all" || n == "default" => {
                Strategy::DEFAULT_SET.to_vec()
            }
            StrategyList::Named(n) => {
                return Err(err(format!(
                    "strategies '{n}': say \"all\" or give a list, e.g. [\"abuffer\", \"peel:4\"]"
                )))
            }
            StrategyList::List(v) => v
                .iter()
                .map(|t| {
                    t.parse::<Strategy>()
                        .map_err(|e| err(format!("strategy '{t}': {e}")))
                })
                .collect::<Result<Vec<_>>>()?,
        };
        let models = s
            .opacity
            .as_ref()
            .unwrap_or(&f.opacity)
            .iter()
            .map(|t| {
                t.parse::<OpacityModel>()
                    .map_err(|e| err(format!("opacity '{t}': {e}")))
            })
            .collect::<Result<Vec<_>>>()?;
        let mut runs = Vec::new();
        for &b in &backends {
            for &st in &strategies {
                for &m in &models {
                    let mut spec = RunSpec::new(b, st, m);
                    spec.label = format!("{}@{}", spec.label, b.name());
                    if runs.iter().any(|r: &RunSpec| r.label == spec.label) {
                        return Err(err(format!("run '{}' is listed twice", spec.label)));
                    }
                    runs.push(spec);
                }
            }
        }
        Ok(Resolved { sizes, views, runs })
    }

    /// Where a scene spec is loaded from: a glTF path relative to the
    /// suite's folder, or the preset spec itself.
    pub fn scene_source(&self, spec: &str) -> String {
        if is_gltf(spec) && Path::new(spec).is_relative() {
            self.dir.join(spec).display().to_string()
        } else {
            spec.to_string()
        }
    }

    /// Loads a scene of the suite (module docs, rule 2), `force_alpha`
    /// applied.
    pub fn load_scene(&self, spec: &str, force_alpha: Option<f32>) -> Result<Scene> {
        crate::scene::load_with_alpha(&self.scene_source(spec), force_alpha)
    }

    /// Plans the suite (module docs, rule 2): every case with its runs, its
    /// skipped runs and its estimated cost. `progress` hears a line per
    /// scene loaded.
    pub fn plan(&self, mut progress: impl FnMut(&str)) -> Result<Plan> {
        let budget_s = self.file.gpu_budget_s.unwrap_or(DEFAULT_GPU_BUDGET_S);
        let mut cases = Vec::new();
        for (i, entry) in self.file.scenes.iter().enumerate() {
            let at = format!("scenes[{i}] ('{}')", entry.scene);
            let r = self.resolved(entry, &at)?;
            progress(&format!("planning {}", entry.scene));
            let scene = self
                .load_scene(&entry.scene, entry.force_alpha)
                .map_err(|e| suite_error(&self.source, format!("{at}: {e}")))?;
            let base = scene.camera_or_framing();
            for &(width, height) in &r.sizes {
                for &degrees in &r.views {
                    let mut view = scene.clone();
                    view.camera = Some(super::orbit::turned(&base, degrees));
                    let opts = RenderOptions {
                        width,
                        height,
                        ..RenderOptions::default()
                    };
                    let a = analysis::analyze(&view, &opts)
                        .map_err(|e| suite_error(&self.source, format!("{at}: {e}")))?;
                    let id = format!(
                        "{:03}-{}-{width}x{height}-v{}",
                        cases.len(),
                        scene_stem(&entry.scene),
                        view_name(degrees)
                    );
                    let triangles = a.primitives.blended;
                    let work = Work {
                        triangles,
                        meshes: translucent_meshes(&view),
                    };
                    let mut runs = Vec::new();
                    let mut skipped: Vec<Skipped> = Vec::new();
                    let mut cost = estimate_ms(Backend::Cpu, Strategy::ABuffer, &a.demand, work);
                    for spec in &r.runs {
                        let est = estimate_ms(spec.backend, spec.strategy, &a.demand, work);
                        if spec.backend == Backend::Gpu && est > budget_s * 1e3 {
                            let reason = format!(
                                "{}: estimated {:.0} s on lavapipe ({} passes, {triangles} translucent triangles, {} fragments), over the suite's gpu_budget_s of {budget_s}; raise gpu_budget_s to run it",
                                spec.strategy.label(),
                                est / 1e3,
                                spec.strategy.passes(&a.demand),
                                a.fragments
                            );
                            skipped.push(Skipped {
                                backend: spec.backend.name().into(),
                                labels: vec![spec.label.clone()],
                                reason,
                            });
                            continue;
                        }
                        cost += est;
                        runs.push(spec.clone());
                    }
                    cases.push(Case {
                        id,
                        scene: entry.scene.clone(),
                        force_alpha: entry.force_alpha,
                        width,
                        height,
                        view_degrees: degrees,
                        runs,
                        skipped,
                        cost_ms: cost,
                        translucent_triangles: triangles,
                        fragments: a.fragments,
                        depth_max: a.depth_complexity.max,
                    });
                }
            }
        }
        if cases
            .iter()
            .any(|c| c.runs.iter().any(|r| r.backend == Backend::Gpu))
            && !crate::gpu_available()
        {
            // Every case would fail on its first GPU run: say it once, now.
            return Err(suite_error(
                &self.source,
                "the suite runs on the GPU back end, and no GPU adapter is available here (Vulkan: on a machine without one, Mesa's lavapipe, apt-get install mesa-vulkan-drivers); or run its CPU half with --backends cpu".into(),
            ));
        }
        let digest = digest(&self.file, &cases);
        Ok(Plan {
            name: self.file.name.clone(),
            cases,
            digest,
        })
    }
}

/// A scene entry's parsed lists.
struct Resolved {
    sizes: Vec<(u32, u32)>,
    views: Vec<f32>,
    runs: Vec<RunSpec>,
}

fn toml_or_json_default() -> Result<SuiteFile> {
    #[cfg(feature = "toml")]
    {
        toml::from_str(DEFAULT_SUITE).map_err(|e| suite_error("built-in default", e.to_string()))
    }
    #[cfg(not(feature = "toml"))]
    {
        Err(suite_error(
            "built-in default",
            "this build has no TOML parser (the `toml` feature), and the default suite is TOML"
                .into(),
        ))
    }
}

/// Meshes of `scene` with blended triangles.
fn translucent_meshes(scene: &Scene) -> u64 {
    scene
        .meshes
        .iter()
        .filter(|m| {
            !m.indices.is_empty()
                && scene
                    .materials
                    .get(m.material)
                    .is_some_and(|mat| mat.alpha_mode == crate::scene::AlphaMode::Blend)
        })
        .count() as u64
}

fn suite_error(source: &str, message: String) -> Error {
    Error::Suite {
        source_name: source.to_string(),
        message,
    }
}

fn is_gltf(spec: &str) -> bool {
    Path::new(spec)
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("gltf") || e.eq_ignore_ascii_case("glb"))
}

/// The part of a case id that names its scene: a glTF file's name without
/// its folder, or the preset spec, made file-safe.
fn scene_stem(spec: &str) -> String {
    let name = if is_gltf(spec) {
        Path::new(spec)
            .file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or(spec)
    } else {
        spec
    };
    super::file_stem(name)
}

/// A view's degrees in a case id: `30`, `-15`, `7.5`.
fn view_name(degrees: f32) -> String {
    format!("{degrees}")
}

/// One case: a scene at a size from a view, and its runs.
#[derive(Clone, Debug, PartialEq)]
pub struct Case {
    /// `NNN-<scene>-<W>x<H>-v<degrees>`.
    pub id: String,
    /// The scene spec as the suite file writes it.
    pub scene: String,
    /// The suite's `force_alpha` for it.
    pub force_alpha: Option<f32>,
    /// Frame width.
    pub width: u32,
    /// Frame height.
    pub height: u32,
    /// Degrees the camera is turned about its up axis.
    pub view_degrees: f32,
    /// The runs it renders.
    pub runs: Vec<RunSpec>,
    /// Runs planned but left out, and why (rule 2).
    pub skipped: Vec<Skipped>,
    /// Estimated time of the case, ms ([`estimate_ms`] over its runs and
    /// its reference).
    pub cost_ms: f64,
    /// Translucent (blended) triangles of the scene.
    pub translucent_triangles: u64,
    /// Translucent fragments of the view.
    pub fragments: u64,
    /// Its depth complexity.
    pub depth_max: u32,
}

impl Case {
    /// What the files record of the case's plan.
    pub fn info(&self) -> CaseInfo {
        CaseInfo {
            id: self.id.clone(),
            scene: self.scene.clone(),
            force_alpha: self.force_alpha,
            width: self.width,
            height: self.height,
            view_degrees: self.view_degrees,
            runs: self
                .runs
                .iter()
                .map(|r| PlannedRun {
                    label: r.label.clone(),
                    backend: r.backend.name().into(),
                    strategy: r.strategy.label(),
                    opacity: r.opacity.name().into(),
                })
                .collect(),
            skipped: self.skipped.clone(),
            cost_ms: self.cost_ms,
            translucent_triangles: self.translucent_triangles,
            fragments: self.fragments,
            depth_max: self.depth_max,
        }
    }
}

/// A case's plan as the files record it ([`Case`] with names for types).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CaseInfo {
    /// See [`Case::id`].
    pub id: String,
    /// See [`Case::scene`].
    pub scene: String,
    /// See [`Case::force_alpha`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub force_alpha: Option<f32>,
    /// Frame width.
    pub width: u32,
    /// Frame height.
    pub height: u32,
    /// See [`Case::view_degrees`].
    pub view_degrees: f32,
    /// The runs planned.
    pub runs: Vec<PlannedRun>,
    /// Runs left out by the plan, and why.
    pub skipped: Vec<Skipped>,
    /// See [`Case::cost_ms`].
    pub cost_ms: f64,
    /// See [`Case::translucent_triangles`].
    pub translucent_triangles: u64,
    /// See [`Case::fragments`].
    pub fragments: u64,
    /// See [`Case::depth_max`].
    pub depth_max: u32,
}

/// A planned run, by name.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct PlannedRun {
    /// `<strategy>-<opacity>@<backend>`.
    pub label: String,
    /// Back end name.
    pub backend: String,
    /// Strategy label.
    pub strategy: String,
    /// Opacity model name.
    pub opacity: String,
}

/// The planned suite.
#[derive(Clone, Debug, PartialEq)]
pub struct Plan {
    /// The suite's name.
    pub name: String,
    /// Every case, in order.
    pub cases: Vec<Case>,
    /// FNV-1a (64 bits, hex) of the suite file as planned, every case's
    /// plan and this crate's version: shards of one plan share it.
    pub digest: String,
}

impl Plan {
    /// The shard (1-based) of each case for `count` shards ([`assign`]).
    pub fn assignment(&self, count: u32) -> Vec<u32> {
        let costs: Vec<f64> = self.cases.iter().map(|c| c.cost_ms).collect();
        assign(&costs, count as usize)
            .into_iter()
            .map(|s| s as u32 + 1)
            .collect()
    }
}

/// `--shard I/N`: the `index`-th (1-based) of `count` shards.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// 1 to `count`.
    pub index: u32,
    /// Shards in all.
    pub count: u32,
}

impl Shard {
    /// The whole suite as one shard.
    pub const WHOLE: Shard = Shard { index: 1, count: 1 };
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl std::str::FromStr for Shard {
    type Err = Error;
    fn from_str(s: &str) -> Result<Shard> {
        let bad = |why: &str| Error::option("shard", format!("'{s}': {why}"));
        let (i, n) = s
            .split_once('/')
            .ok_or_else(|| bad("write I/N, e.g. 2/4"))?;
        let index: u32 = i
            .trim()
            .parse()
            .map_err(|_| bad("I is not a whole number"))?;
        let count: u32 = n
            .trim()
            .parse()
            .map_err(|_| bad("N is not a whole number"))?;
        if count == 0 || index == 0 || index > count {
            return Err(bad("needs 1 <= I <= N"));
        }
        Ok(Shard { index, count })
    }
}

/// Longest processing time first (rule 3): the shard (0-based) of each
/// cost for `n` shards. Costs are ordered largest first (ties: lower
/// index first) and each goes to the shard with the least total so far
/// (ties: the lower shard). A non-finite or negative cost counts as 0.
pub fn assign(costs: &[f64], n: usize) -> Vec<usize> {
    let n = n.max(1);
    let cost = |i: usize| {
        let c = costs[i];
        if c.is_finite() && c > 0.0 {
            c
        } else {
            0.0
        }
    };
    let mut order: Vec<usize> = (0..costs.len()).collect();
    order.sort_by(|&a, &b| cost(b).total_cmp(&cost(a)).then(a.cmp(&b)));
    let mut load = vec![0.0f64; n];
    let mut out = vec![0; costs.len()];
    for i in order {
        let mut best = 0;
        for s in 1..n {
            if load[s] < load[best] {
                best = s;
            }
        }
        load[best] += cost(i);
        out[i] = best;
    }
    out
}

/// Estimated milliseconds of one run on this machine kind (2 cores;
/// lavapipe for the GPU), for balancing shards and the GPU budget only: a
/// linear model in the passes and the view's translucent triangles, meshes
/// (draw calls), pixels and fragments. Its constants are read off
/// `oit render` and `oit compare` at 256x256. Summed over a case, it came
/// within 2x of the measured time for every case of the default suite
/// (spheres 84 s estimated, 44 s measured; deep 83 s, 93 s); a single run
/// can be further off (the GPU A-buffer of `spheres`: 3.9 s estimated,
/// 1.4 s measured). CPU: a pass over hair's 164k triangles ~35 ms, a
/// fragment ~0.3 µs. Lavapipe, per pass: a triangle ~14 µs (`spheres`,
/// 141k triangles: wboit 1.8 s, peel's 19 passes 40 s), a draw call ~0.4
/// ms (`hair`, 8,000 ribbons: 4 s a pass), a fragment ~1.5 µs (`smoke`:
/// 1.4M fragments, 1,000 quads: wboit 1.9 s; `deep` at 16x16: 1M
/// fragments in 4,096 draws, wboit 5.5 s).
pub fn estimate_ms(backend: Backend, strategy: Strategy, d: &Demand, w: Work) -> f64 {
    let passes = f64::from(strategy.passes(d).max(1));
    let (t, m, px, fr) = (
        w.triangles as f64,
        w.meshes as f64,
        d.pixels as f64,
        d.fragments as f64,
    );
    match backend {
        Backend::Gpu => 30.0 + passes * (t * 14e-3 + m * 0.4 + fr * 1.5e-3 + px * 5e-4),
        _ => 1.0 + t * 2e-3 + passes * (t * 2e-4 + px * 1e-4) + fr * 3e-4,
    }
}

/// The geometry of a view that [`estimate_ms`] counts besides the
/// [`Demand`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Work {
    /// Translucent (blended) triangles.
    pub triangles: u64,
    /// Meshes with translucent triangles: draw calls per pass.
    pub meshes: u64,
}

/// FNV-1a, 64 bits, of the suite file, every case's plan and this crate's
/// version, as 16 hex digits.
fn digest(file: &SuiteFile, cases: &[Case]) -> String {
    let infos: Vec<CaseInfo> = cases.iter().map(Case::info).collect();
    let text = serde_json::to_string(&(env!("CARGO_PKG_VERSION"), file, infos)).unwrap_or_default();
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in text.bytes() {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("{h:016x}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_parse_and_refuse_nonsense() {
        assert_eq!(
            "2/4".parse::<Shard>().unwrap(),
            Shard { index: 2, count: 4 }
        );
        for bad in ["0/4", "5/4", "1/0", "1", "a/2", "1/b", ""] {
            assert!(bad.parse::<Shard>().is_err(), "{bad}");
        }
    }

    #[test]
    fn lpt_puts_every_case_in_one_shard_and_balances() {
        let costs = [7.0, 3.0, 5.0, 1.0, 9.0, 2.0, 2.0, f64::NAN];
        let a = assign(&costs, 3);
        assert_eq!(a.len(), costs.len());
        let mut load = [0.0; 3];
        for (c, s) in costs.iter().zip(&a) {
            load[*s] += if c.is_nan() { 0.0 } else { *c };
        }
        // Largest first: 9 -> shard 0; 7 -> 1; 5 -> 2; 3 -> 2 (5 the
        // least: 8); 2 -> 1 (9); 2 -> 2 (10); 1 -> 0 (9, tied with shard 1:
        // the lower); NaN counts 0 -> 1: loads 10, 9, 10.
        assert_eq!(load, [10.0, 9.0, 10.0], "{a:?}");
        // Deterministic, and one shard takes everything.
        assert_eq!(assign(&costs, 3), a);
        assert!(assign(&costs, 1).iter().all(|&s| s == 0));
        // More shards than cases: each case alone.
        let solo = assign(&[1.0, 2.0], 4);
        assert_ne!(solo[0], solo[1]);
    }

    #[test]
    fn unknown_keys_and_bad_values_are_named() {
        let dir = Path::new(".");
        let e = Suite::from_json(
            r#"{"name":"x","size":["8x8"],"scenes":[{"scene":"stack"}]}"#,
            "t.json",
            dir,
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("t.json") && e.contains("size"), "{e}");
        let e = Suite::from_json(
            r#"{"name":"x","sizes":["8by8"],"scenes":[{"scene":"stack"}]}"#,
            "t.json",
            dir,
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("scenes[0]") && e.contains("8by8"), "{e}");
        let e = Suite::from_json(
            r#"{"name":"x","scenes":[{"scene":"stack","strategies":["peel:x"]}]}"#,
            "t.json",
            dir,
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("peel:x"), "{e}");
        let e = Suite::from_json(r#"{"name":"x","scenes":[]}"#, "t.json", dir)
            .unwrap_err()
            .to_string();
        assert!(e.contains("no scenes"), "{e}");
        let e = Suite::from_json(
            r#"{"name":"x","backends":["cpu","cpu"],"scenes":[{"scene":"stack"}]}"#,
            "t.json",
            dir,
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("twice"), "{e}");
    }

    #[test]
    fn the_default_suite_parses() {
        let s = Suite::builtin_default().unwrap();
        assert!(s.file.scenes.len() >= crate::scene::presets::PRESETS.len());
    }
}
