//! Scene analysis: what a scene and view need before anything is rendered.
//!
//! Counts of opaque, masked and blended primitives; the shading modes and
//! illumination models in use; the depth complexity of the translucent
//! fragments (from a shading-free census on the CPU rasterizer); whether
//! each painter's order is exact for this view, with the pair and pixel
//! that break it when it is not; and the storage each strategy would need.
//!
//! `choose` turns an analysis into the strategy `--strategy auto` runs, with
//! its reason. Rules, in order:
//! 1. Nothing translucent in view: the z-buffer pass alone, no compositing
//!    storage.
//! 2. A painter's order equals the per-pixel (depth, primitive id) order at
//!    every pixel: that painter (object order first, it sorts fewer items).
//!    This is checked, not assumed, so `auto` is as exact as the A-buffer
//!    (up to the rounding of over against under).
//! 3. Otherwise peeling with exactly the needed number of layers, or the
//!    A-buffer, whichever the back end's cost model says is cheaper: on the
//!    CPU a peel pass costs one rasterization of the translucent geometry
//!    and the A-buffer costs two plus a sort, so peeling wins only up to
//!    [`CPU_PEEL_MAX_LAYERS`] layers; on the GPU, where a pass is a cheap
//!    draw but the A-buffer needs atomics and a sorting resolve, up to
//!    [`GPU_PEEL_MAX_LAYERS`].

use crate::composite::abuffer::BYTES_PER_FRAGMENT;
use crate::cpu::analysis::{census, Violation};
use crate::cpu::setup::Prepared;
use crate::error::Result;
use crate::options::{Backend, RenderOptions, Strategy};
use crate::scene::{AlphaMode, Scene};
use std::collections::BTreeSet;

/// Peeling is chosen over the A-buffer on the CPU up to this many layers.
pub const CPU_PEEL_MAX_LAYERS: u32 = 2;
/// Peeling is chosen over the A-buffer on the GPU up to this many layers.
pub const GPU_PEEL_MAX_LAYERS: u32 = 4;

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
}

/// The strategy `auto` picked and why.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
pub struct AutoChoice {
    /// The strategy run.
    pub chosen: Strategy,
    /// The reason, in a sentence.
    pub explain: String,
}

impl serde::Serialize for Strategy {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        s.serialize_str(&self.label())
    }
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

/// Analyses `scene` for the view and size in `opts`.
pub fn analyze(scene: &Scene, opts: &RenderOptions) -> Result<Analysis> {
    opts.validate()?;
    scene.validate()?;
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
    let pixels = opts.width as u64 * opts.height as u64;
    let tiles = (opts.width.div_ceil(crate::cpu::raster::TILE)
        * opts.height.div_ceil(crate::cpu::raster::TILE)) as u64;
    let costs = vec![
        Cost {
            strategy: "abuffer".into(),
            cpu_bytes: c.fragments * BYTES_PER_FRAGMENT + (pixels + tiles) * 4,
            passes: 2,
        },
        Cost {
            strategy: format!("peel:{max}"),
            cpu_bytes: pixels * 16,
            passes: max + 1,
        },
        Cost {
            strategy: "painter-object".into(),
            cpu_bytes: pixels * 12,
            passes: 1,
        },
        Cost {
            strategy: "painter-triangle".into(),
            cpu_bytes: pixels * 12,
            passes: 1,
        },
        Cost {
            strategy: "zbuffer".into(),
            cpu_bytes: 0,
            passes: 0,
        },
    ];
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

/// The strategy `auto` runs for an analysed view on `backend`, and why.
pub fn choose(a: &Analysis, backend: Backend) -> AutoChoice {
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
    if a.painter_object.exact {
        return AutoChoice {
            chosen: Strategy::PainterObject,
            explain: format!(
                "painter's object order is exact here ({})",
                a.painter_object.reason
            ),
        };
    }
    if a.painter_triangle.exact {
        return AutoChoice {
            chosen: Strategy::PainterTriangle,
            explain: format!(
                "painter's triangle order is exact here ({}); object order is not: {}",
                a.painter_triangle.reason, a.painter_object.reason
            ),
        };
    }
    let k = a.depth_complexity.max;
    let limit = if backend == Backend::Gpu {
        GPU_PEEL_MAX_LAYERS
    } else {
        CPU_PEEL_MAX_LAYERS
    };
    if k <= limit {
        AutoChoice {
            chosen: Strategy::Peel { max_layers: Some(k) },
            explain: format!("no painter's order is exact ({}); depth complexity {k} <= {limit}: {k} peeling passes cost less than the A-buffer on {}", a.painter_triangle.reason, backend.name()),
        }
    } else {
        AutoChoice {
            chosen: Strategy::ABuffer,
            explain: format!("no painter's order is exact ({}); depth complexity {k} > {limit}: the A-buffer costs less than {k} peeling passes on {}", a.painter_triangle.reason, backend.name()),
        }
    }
}
