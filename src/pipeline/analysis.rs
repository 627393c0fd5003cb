//! View analysis: what a scene and view need before anything is rendered,
//! and the plan `--strategy auto` runs.
//!
//! Counts of opaque, masked and blended primitives; the shading modes and
//! illumination models in use; the depth complexity of the translucent
//! fragments (from a shading-free census on the CPU rasterizer,
//! `cpu/analysis.rs`); whether each painter's order is exact for this view,
//! with the pair and pixel that break it when it is not; and the storage
//! each strategy would need (the strategy table's formulas).
//!
//! [`choose`] turns an analysis into the strategy `auto` runs, with its
//! reason. Rules, in order:
//! 1. Nothing translucent in view: the z-buffer pass alone, no compositing
//!    storage.
//! 2. Otherwise the cheapest strategy exact for the view by the back end's
//!    cost model (`BackEnd::cost`, in rasterization passes), ties to the
//!    one with a budget over the unconditionally exact A-buffer, then to
//!    table order. A painter is exact when its order equals the per-pixel
//!    (depth, primitive id) order at every pixel: checked, not assumed, so
//!    `auto` is as exact as the A-buffer (up to the rounding of over
//!    against under). Peeling is exact with exactly the needed number of
//!    layers. On the CPU, where peeling takes 8 layers per rasterization,
//!    the A-buffer measured cheaper than peeling at every depth and
//!    peeling cheaper than dual peeling (`cpu::peel_cost`), so `auto`
//!    runs the A-buffer unless a painter is exact; on the GPU, where a
//!    pass is a cheap draw but the A-buffer needs atomics and a sorting
//!    resolve, peeling wins up to `gpu::PEEL_MAX_LAYERS`. Each back end
//!    keeps its model
//!    (`BackEnd::cost`).

use crate::backend::BackEnd;
use crate::cpu::analysis::{census, Violation};
use crate::cpu::setup::Prepared;
use crate::error::Result;
pub use crate::frame::AutoChoice;
use crate::options::RenderOptions;
use crate::scene::{AlphaMode, Scene};
use crate::strategy::{Demand, ExactWhen, Strategy, TABLE};
use std::collections::BTreeSet;

/// Primitive counts by alpha mode.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct PrimitiveCounts {
    /// Opaque triangles.
    pub opaque: u64,
    /// Alpha-tested triangles.
    pub masked: u64,
    /// Blended (translucent) triangles.
    pub blended: u64,
}

/// Depth complexity of the translucent fragments in view.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct DepthComplexity {
    /// Largest count at a pixel.
    pub max: u32,
    /// Mean over pixels with at least one fragment.
    pub mean: f64,
    /// 99th percentile over pixels with at least one fragment.
    pub p99: u32,
    /// `histogram[k]`: pixels with exactly k fragments.
    pub histogram: Vec<u64>,
}

/// Whether a painter's order is exact for this view.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
pub struct Exactness {
    /// Exact at every pixel.
    pub exact: bool,
    /// Why, or which pair breaks it and where.
    pub reason: String,
}

/// Storage and passes a strategy would need.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
pub struct Cost {
    /// Strategy label.
    pub strategy: String,
    /// Bytes of compositing storage on the CPU.
    pub cpu_bytes: u64,
    /// Bytes of compositing storage on the GPU (untiled).
    pub gpu_bytes: u64,
    /// Rasterization passes over the translucent geometry.
    pub passes: u32,
}

/// Everything `oit analyze` reports.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Analysis {
    /// Scene name.
    pub scene: String,
    /// View width.
    pub width: u32,
    /// View height.
    pub height: u32,
    /// Primitives by alpha mode.
    pub primitives: PrimitiveCounts,
    /// Translucent fragments in front of the opaque surfaces.
    pub fragments: u64,
    /// Their depth complexity.
    pub depth_complexity: DepthComplexity,
    /// Shading modes in use (after the options' override).
    pub shading_modes: Vec<String>,
    /// Illumination models in use by lit materials.
    pub illumination_models: Vec<String>,
    /// Whether any material is unlit.
    pub unlit: bool,
    /// Whether tangent frames are needed (an anisotropic model is in use).
    pub needs_tangents: bool,
    /// Object-order painter.
    pub painter_object: Exactness,
    /// Triangle-order painter.
    pub painter_triangle: Exactness,
    /// What each strategy would need.
    pub costs: Vec<Cost>,
    /// The view's demand, for the storage formulas and cost models.
    #[serde(skip)]
    pub demand: Demand,
}

fn describe(v: Option<Violation>, scene: &Scene, prep: &Prepared, what: &str) -> Exactness {
    match v {
        None => Exactness {
            exact: true,
            reason: format!("the {what} order is the per-pixel depth order at every pixel"),
        },
        Some(v) => {
            let name = |prim: u32| {
                let t = prep.tris[prim as usize]
                    .as_ref()
                    .map(|t| t.mesh as usize)
                    .unwrap_or(0);
                format!("triangle {prim} of '{}'", scene.meshes[t].name)
            };
            Exactness {
                exact: false,
                reason: format!(
                    "at pixel ({}, {}) {} is in front of {} but the {what} order draws it first",
                    v.x,
                    v.y,
                    name(v.front),
                    name(v.behind)
                ),
            }
        }
    }
}

/// Analyses `scene` for the view and size in `opts`, on the CPU's pool of
/// `opts.threads` workers.
pub fn analyze(scene: &Scene, opts: &RenderOptions) -> Result<Analysis> {
    opts.validate()?;
    scene.validate()?;
    crate::cpu::shared_pool(opts.threads)?.install(|| analyze_here(scene, opts))
}

fn analyze_here(scene: &Scene, opts: &RenderOptions) -> Result<Analysis> {
    let mut primitives = PrimitiveCounts::default();
    let mut modes = BTreeSet::new();
    let mut models = BTreeSet::new();
    let mut unlit = false;
    let mut needs_tangents = false;
    for m in &scene.meshes {
        let mat = &scene.materials[m.material];
        let n = m.indices.len() as u64;
        match mat.alpha_mode {
            AlphaMode::Opaque => primitives.opaque += n,
            AlphaMode::Mask { .. } => primitives.masked += n,
            AlphaMode::Blend => primitives.blended += n,
        }
        if n == 0 {
            continue;
        }
        if mat.unlit {
            unlit = true;
        } else {
            modes.insert(opts.shading.unwrap_or(mat.shading).name().to_string());
            models.insert(mat.illumination.name().to_string());
            needs_tangents |= mat.illumination.is_anisotropic();
        }
    }
    let prep = Prepared::new(scene, opts.width, opts.height, opts.shading);
    prep.check_placeable()?;
    let c = census(&prep);
    let covered: u64 = c.histogram.iter().skip(1).sum();
    let max = c.histogram.len().saturating_sub(1) as u32;
    let p99 = {
        let target = (covered as f64 * 0.99).ceil() as u64;
        let mut acc = 0;
        let mut p = 0;
        for (k, v) in c.histogram.iter().enumerate().skip(1) {
            acc += v;
            if acc >= target {
                p = k as u32;
                break;
            }
        }
        p
    };
    let demand = Demand {
        pixels: opts.width as u64 * opts.height as u64,
        tiles: crate::cpu::tiles::count(opts.width, opts.height),
        fragments: c.fragments,
        max_depth: max,
    };
    let costs = TABLE
        .iter()
        .filter_map(|e| {
            // The variant exact for this view where a knob exists (`peel:K`
            // with K the depth complexity), else the bare strategy; `auto`
            // has no cost of its own.
            let s = e.for_view(max);
            (s != Strategy::Auto).then(|| Cost {
                strategy: s.label(),
                cpu_bytes: s.cpu_bytes(&demand),
                gpu_bytes: s.gpu_bytes(&demand),
                passes: s.passes(&demand),
            })
        })
        .collect();
    Ok(Analysis {
        scene: scene.name.clone(),
        width: opts.width,
        height: opts.height,
        primitives,
        fragments: c.fragments,
        depth_complexity: DepthComplexity {
            max,
            mean: if covered > 0 {
                c.fragments as f64 / covered as f64
            } else {
                0.0
            },
            p99,
            histogram: c.histogram.clone(),
        },
        shading_modes: modes.into_iter().collect(),
        illumination_models: models.into_iter().collect(),
        unlit,
        needs_tangents,
        painter_object: describe(c.object, scene, &prep, "object"),
        painter_triangle: describe(c.triangle, scene, &prep, "triangle"),
        costs,
        demand,
    })
}

/// Whether the scene has any translucent triangle at all (no census needed).
pub fn has_translucent(scene: &Scene) -> bool {
    scene.meshes.iter().any(|m| {
        !m.indices.is_empty()
            && scene
                .materials
                .get(m.material)
                .is_some_and(|mat| mat.is_translucent())
    })
}

/// The plan of an `auto` render: the analysis (on the CPU rasterizer: it
/// shades nothing) and the choice by `backend`'s cost model.
pub fn plan(scene: &Scene, opts: &RenderOptions, backend: &dyn BackEnd) -> Result<AutoChoice> {
    if !has_translucent(scene) {
        return Ok(AutoChoice {
            chosen: Strategy::ZBuffer,
            explain: "the scene has no translucent primitive: a plain z-buffer pass, no compositing storage".into(),
        });
    }
    Ok(choose(&analyze(scene, opts)?, backend))
}

/// The strategy `auto` runs for an analysed view on `backend`, and why.
pub fn choose(a: &Analysis, backend: &dyn BackEnd) -> AutoChoice {
    if a.fragments == 0 {
        let why = if a.primitives.blended == 0 {
            "the scene has no translucent primitive"
        } else {
            "no translucent fragment is in view in front of the opaque surfaces"
        };
        return AutoChoice {
            chosen: Strategy::ZBuffer,
            explain: format!("{why}: a plain z-buffer pass, no compositing storage"),
        };
    }
    let k = a.depth_complexity.max;
    let d = &a.demand;
    let mut exact: Vec<(Strategy, f64)> = TABLE
        .iter()
        .filter_map(|e| {
            let s = e.for_view(k);
            let ok = s != Strategy::Auto
                && e.auto
                && !matches!(
                    backend.support(&s),
                    crate::strategy::Support::Missing { .. }
                )
                && s.exact_for(k, a.painter_object.exact, a.painter_triangle.exact);
            ok.then(|| (s, backend.cost(&s, d)))
        })
        .collect();
    // Cheapest first; on a tie a strategy with a budget before the
    // unconditional one (peeling exactly k layers before the A-buffer).
    exact.sort_by(|x, y| {
        x.1.total_cmp(&y.1)
            .then(is_fallback(&x.0).cmp(&is_fallback(&y.0)))
    });
    let Some(&(chosen, cost)) = exact.first() else {
        return AutoChoice {
            chosen: Strategy::ABuffer,
            explain: "no strategy is exact here by the table: the A-buffer".into(),
        };
    };
    let on = backend.kind().name();
    let explain = match chosen {
        Strategy::PainterObject => format!(
            "painter's object order is exact here ({})",
            a.painter_object.reason
        ),
        Strategy::PainterTriangle => format!(
            "painter's triangle order is exact here ({}); object order is not: {}",
            a.painter_triangle.reason, a.painter_object.reason
        ),
        _ => {
            let others: Vec<String> = exact[1..]
                .iter()
                .map(|(s, c)| format!("{s} {c:.2}"))
                .collect();
            format!(
                "no painter's order is exact ({}); depth complexity {k}: {chosen} costs {cost:.2} passes on {on}, the least of the exact strategies (others: {})",
                a.painter_triangle.reason,
                others.join(", ")
            )
        }
    };
    AutoChoice { chosen, explain }
}

/// Whether `s` is exact without condition (the A-buffer): the fallback a
/// strategy exact for this view beats on a tie.
fn is_fallback(s: &Strategy) -> bool {
    matches!(s.entry().exact, ExactWhen::Always)
}
