//! The strategy table: every compositing strategy, in one place.
//!
//! A [`Strategy`] is a value the user names (`peel:4`); its [`Entry`] in
//! [`TABLE`] says everything that is not drawing: its name and parameter
//! syntax, how to parse and label it, whether it is exact, which back ends
//! have it natively, emulated or not at all ([`Support`], after vello's
//! `CpuShaderType::{Present, Skipped, Missing}`), the variants each study
//! runs, the knob a sweep turns, and its storage formula per back end.
//! The render driver (`pipeline`) and every study read this table; nothing
//! else keeps a list of strategies.
//!
//! Adding a strategy: a variant of [`Strategy`], its arm in
//! [`Strategy::entry_index`], one [`Entry`] in [`TABLE`], and each back
//! end's draw code (`cpu/mod.rs` and `gpu/mod.rs` match on the variant).

use crate::composite::abuffer::BYTES_PER_FRAGMENT;
use crate::error::{Error, Result};

/// A compositing strategy with its parameters.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum Strategy {
    /// Per-pixel fragment lists, sorted and composited exactly: the ground truth.
    ABuffer,
    /// Meshes sorted back to front by the view depth of their bounds' centre,
    /// triangles in submission order, over-blended.
    PainterObject,
    /// Every translucent triangle sorted back to front by its centroid's view depth.
    PainterTriangle,
    /// Depth peeling, until no fragment is left (`None`) or at most K layers.
    Peel {
        /// Layer limit; `None` peels until done.
        max_layers: Option<u32>,
    },
    /// The opaque z-buffer pass alone, no compositing storage at all. Only
    /// for views with nothing translucent: otherwise an error, never a
    /// silent drop of the translucent fragments.
    ZBuffer,
    /// Look at the scene and view first, then run the cheapest strategy that
    /// is exact for it (see `pipeline::analysis`); the frame says which and why.
    Auto,
    /// Weighted blended OIT (McGuire & Bavoil, JCGT 2(2), 2013): one pass of
    /// weighted sums and the revealage product, resolved by a weighted average.
    Wboit {
        /// The depth weight function.
        weight: WboitWeight,
        /// Accumulate in IEEE half precision, as an `Rgba16Float` target.
        fp16: bool,
    },
    /// Moment-based OIT (Münstermann, Krumpen, Klein, Peters, I3D 2018): the
    /// transmittance along each pixel reconstructed from moments of the
    /// absorbance over warped depth.
    Mboit {
        /// The moments kept per pixel.
        moments: MomentSet,
    },
    /// Dual depth peeling (Bavoil & Myers 2008): the nearest and the farthest
    /// remaining layer per pass, until nothing is left.
    DualPeel,
    /// Hybrid transparency (Maule et al., I3D 2013): the K nearest fragments
    /// exactly, the rest by a weighted average behind them.
    Hybrid {
        /// Layers kept exactly.
        k: u32,
    },
    /// Multi-layer alpha blending (Salvi & Vaidyanathan, I3D 2014): K
    /// depth-sorted layers per pixel filled in submission order, the two
    /// farthest merged on overflow.
    Mlab {
        /// Layers per pixel.
        k: u32,
    },
    /// A fixed array of L fragments per pixel filled in arrival order (as
    /// Bevy's OIT layers); what does not fit is dropped or tail-blended.
    Fixed {
        /// Slots per pixel.
        l: u32,
        /// What happens to fragments past the L-th.
        overflow: FixedOverflow,
    },
}

/// WBOIT's depth weight functions (McGuire & Bavoil 2013, equations 7-10,
/// and the constant weight of Bavoil & Myers 2008).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum WboitWeight {
    /// Equation 7 (the default).
    Eq7,
    /// Equation 8.
    Eq8,
    /// Equation 9.
    Eq9,
    /// Equation 10 (window depth).
    Eq10,
    /// `w = a`: the weighted average.
    Const,
}

impl WboitWeight {
    /// Every weight, in the order sweeps list them.
    pub const ALL: [WboitWeight; 5] = [
        WboitWeight::Eq7,
        WboitWeight::Eq8,
        WboitWeight::Eq9,
        WboitWeight::Eq10,
        WboitWeight::Const,
    ];

    /// Name as the CLI writes it.
    pub fn name(self) -> &'static str {
        match self {
            WboitWeight::Eq7 => "eq7",
            WboitWeight::Eq8 => "eq8",
            WboitWeight::Eq9 => "eq9",
            WboitWeight::Eq10 => "eq10",
            WboitWeight::Const => "const",
        }
    }
}

/// MBOIT's moment sets (Münstermann et al. 2018).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum MomentSet {
    /// Four power moments.
    Power4,
    /// Six power moments (the default).
    Power6,
    /// Eight power moments.
    Power8,
    /// Two trigonometric moments.
    Trig2,
    /// Three trigonometric moments.
    Trig3,
    /// Four trigonometric moments.
    Trig4,
}

impl MomentSet {
    /// Every set, in the order sweeps list them.
    pub const ALL: [MomentSet; 6] = [
        MomentSet::Power4,
        MomentSet::Power6,
        MomentSet::Power8,
        MomentSet::Trig2,
        MomentSet::Trig3,
        MomentSet::Trig4,
    ];

    /// Name as the CLI writes it.
    pub fn name(self) -> &'static str {
        match self {
            MomentSet::Power4 => "power4",
            MomentSet::Power6 => "power6",
            MomentSet::Power8 => "power8",
            MomentSet::Trig2 => "trig2",
            MomentSet::Trig3 => "trig3",
            MomentSet::Trig4 => "trig4",
        }
    }
}

/// What a fixed per-pixel array does with fragments past its L slots.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum FixedOverflow {
    /// Dropped (Bevy's behaviour), counted in `left_out`.
    Drop,
    /// Blended into a per-pixel tail behind the array (nvpro's).
    Tail,
}

/// Whether a back end has a strategy.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Support {
    /// Drawn by the back end's own passes.
    Native,
    /// Run through another mechanism that gives the same image (the frame
    /// and `report.json` mark such runs); `how` says which.
    Emulated {
        /// The mechanism, in a phrase.
        how: &'static str,
    },
    /// Not available: rendering it is `Err(Unsupported)`, never a fallback.
    Missing {
        /// Why, in a phrase.
        why: &'static str,
    },
}

/// When a strategy equals the ground truth (up to the rounding of its
/// compositing order).
#[derive(Clone, Copy, Debug)]
pub enum ExactWhen {
    /// For every view.
    Always,
    /// When its layer budget (`None`: unlimited) covers the view's depth
    /// complexity (`peel:K`, K at least the deepest pixel's fragment count).
    WithinBudget(fn(&Strategy) -> Option<u32>),
    /// When its draw order happens to be the per-pixel depth order at
    /// every pixel (painters; `pipeline::analysis` checks each order).
    WhenOrdered(DrawOrder),
    /// Only for views with nothing translucent (`zbuffer`).
    NothingTranslucent,
    /// An approximation: exact (up to rounding) only where no pixel has
    /// more than one translucent fragment (`wboit`, `mboit`).
    SingleLayer,
}

/// A painter's draw order, as the analysis checks it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DrawOrder {
    /// Meshes back to front by their bounds' centre.
    Object,
    /// Triangles back to front by their centroid.
    Triangle,
}

/// What a view asks of a strategy, for the storage formulas and cost models.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Demand {
    /// Pixels in the frame (or tile).
    pub pixels: u64,
    /// Screen tiles of the CPU back end covering them.
    pub tiles: u64,
    /// Translucent fragments in front of the opaque surfaces.
    pub fragments: u64,
    /// The deepest pixel's fragment count.
    pub max_depth: u32,
}

/// Storage formulas per back end, bytes of per-frame compositing storage.
#[derive(Clone, Copy)]
pub struct Storage {
    /// The CPU back end's (what `RenderStats::peak_bytes` reports).
    pub cpu: fn(&Strategy, &Demand) -> u64,
    /// The GPU back end's, untiled.
    pub gpu: fn(&Strategy, &Demand) -> u64,
}

/// Everything about a strategy but its drawing.
pub struct Entry {
    /// Name as the CLI writes it, before any `:` parameters.
    pub name: &'static str,
    /// The name with its parameters, for help and errors (`peel[:K]`).
    pub syntax: &'static str,
    /// One line saying what it does.
    pub summary: &'static str,
    /// When it is exact.
    pub exact: ExactWhen,
    /// On the CPU back end.
    pub cpu: Support,
    /// On the GPU back end.
    pub gpu: Support,
    /// Parses what follows `name:` (`None`: the bare name).
    pub parse: fn(Option<&str>) -> Result<Strategy>,
    /// The parameters as the CLI writes them after `name:` (`None`: none).
    pub params: fn(&Strategy) -> Option<String>,
    /// Variants `oit compare` runs by default.
    pub compare: &'static [Strategy],
    /// Variants a check that every strategy works runs (fuzz target, its
    /// regressions, the GPU agreement tests).
    pub checks: &'static [Strategy],
    /// Variants `oit sweep` runs besides its knob's.
    pub sweep: &'static [Strategy],
    /// The knob a sweep turns (K to the variant), for K from
    /// `knob_values(depth complexity)`.
    pub knob: Option<fn(u32) -> Strategy>,
    /// Variants the scaling study times.
    pub scale: &'static [Strategy],
    /// Variants the stability suite runs.
    pub stability: &'static [Strategy],
    /// Compositing storage.
    pub storage: Storage,
    /// Rasterization passes over the translucent geometry.
    pub passes: fn(&Strategy, &Demand) -> u32,
    /// Whether `auto` may choose it where it is exact for the view.
    pub auto: bool,
}

impl Entry {
    /// The strategy without parameters (`peel`, `abuffer`).
    pub fn bare(&self) -> Strategy {
        (self.parse)(None).expect("every entry parses its bare name (tested)")
    }

    /// The variant exact for a view whose deepest pixel has `max_depth`
    /// fragments where a knob exists (`peel:K`, K = `max_depth`, at least
    /// 1), else the bare strategy.
    pub fn for_view(&self, max_depth: u32) -> Strategy {
        match self.knob {
            Some(knob) => knob(max_depth.max(1)),
            None => self.bare(),
        }
    }
}

const NO_PARAMS: fn(&Strategy) -> Option<String> = |_| None;

fn bare(s: Strategy) -> impl Fn(Option<&str>) -> Result<Strategy> {
    move |p| match p {
        None => Ok(s),
        Some(p) => Err(Error::option(
            "strategy",
            format!("{s} takes no parameters (got ':{p}')"),
        )),
    }
}

fn per_pixel(bytes: u64) -> impl Fn(&Demand) -> u64 {
    move |d| d.pixels * bytes
}

/// The table, in the order studies and reports list strategies.
pub static TABLE: [Entry; 12] = [
    Entry {
        name: "abuffer",
        syntax: "abuffer",
        summary: "per-pixel fragment lists sorted by (depth, primitive id): the ground truth",
        exact: ExactWhen::Always,
        cpu: Support::Native,
        gpu: Support::Native,
        parse: |p| bare(Strategy::ABuffer)(p),
        params: NO_PARAMS,
        compare: &[Strategy::ABuffer],
        checks: &[Strategy::ABuffer],
        sweep: &[Strategy::ABuffer],
        knob: None,
        scale: &[Strategy::ABuffer],
        stability: &[Strategy::ABuffer],
        storage: Storage {
            // 8-byte keys, one offset per pixel and one end offset per tile
            // (`cpu/abuffer.rs` allocates exactly this).
            cpu: |_, d| d.fragments * BYTES_PER_FRAGMENT + (d.pixels + d.tiles) * 4,
            // Keys, and per pixel the 56 bytes of `gpu::abuffer::BYTES_PER_PIXEL`
            // (count, offset, cursor, colour, transmittance, key, flag).
            gpu: |_, d| d.fragments * BYTES_PER_FRAGMENT + d.pixels * 56,
        },
        passes: |_, _| 2,
        auto: true,
    },
    Entry {
        name: "painter-object",
        syntax: "painter-object",
        summary: "meshes sorted back to front by their bounds' centre, over-blended",
        exact: ExactWhen::WhenOrdered(DrawOrder::Object),
        cpu: Support::Native,
        gpu: Support::Native,
        parse: |p| bare(Strategy::PainterObject)(p),
        params: NO_PARAMS,
        compare: &[Strategy::PainterObject],
        checks: &[Strategy::PainterObject],
        sweep: &[Strategy::PainterObject],
        knob: None,
        scale: &[],
        stability: &[Strategy::PainterObject],
        storage: PAINTER_STORAGE,
        passes: |_, _| 1,
        auto: true,
    },
    Entry {
        name: "painter-triangle",
        syntax: "painter-triangle",
        summary: "every translucent triangle sorted back to front by its centroid, over-blended",
        exact: ExactWhen::WhenOrdered(DrawOrder::Triangle),
        cpu: Support::Native,
        gpu: Support::Native,
        parse: |p| bare(Strategy::PainterTriangle)(p),
        params: NO_PARAMS,
        compare: &[Strategy::PainterTriangle],
        checks: &[Strategy::PainterTriangle],
        sweep: &[Strategy::PainterTriangle],
        knob: None,
        scale: &[Strategy::PainterTriangle],
        stability: &[Strategy::PainterTriangle],
        storage: PAINTER_STORAGE,
        passes: |_, _| 1,
        auto: true,
    },
    Entry {
        name: "peel",
        syntax: "peel[:K]",
        summary: "depth peeling, one layer per pass, until done or K layers",
        exact: ExactWhen::WithinBudget(|s| match s {
            Strategy::Peel { max_layers } => *max_layers,
            _ => None,
        }),
        cpu: Support::Native,
        gpu: Support::Native,
        parse: |p| match p {
            None => Ok(Strategy::Peel { max_layers: None }),
            Some(k) => Ok(Strategy::Peel {
                max_layers: Some(positive("peel:K", k)?),
            }),
        },
        params: |s| match s {
            Strategy::Peel {
                max_layers: Some(k),
            } => Some(k.to_string()),
            _ => None,
        },
        compare: &[
            Strategy::Peel { max_layers: None },
            Strategy::Peel {
                max_layers: Some(1),
            },
            Strategy::Peel {
                max_layers: Some(2),
            },
            Strategy::Peel {
                max_layers: Some(4),
            },
        ],
        checks: &[
            Strategy::Peel { max_layers: None },
            Strategy::Peel {
                max_layers: Some(2),
            },
        ],
        sweep: &[Strategy::Peel { max_layers: None }],
        knob: Some(|k| Strategy::Peel {
            max_layers: Some(k),
        }),
        scale: &[Strategy::Peel { max_layers: None }],
        stability: &[Strategy::Peel { max_layers: None }],
        storage: Storage {
            // Per pixel: the previous layer's key, the pass's nearest
            // candidates and the last of them in use (`cpu/peel.rs`).
            cpu: |_, d| per_pixel(crate::cpu::peel::CPU_BYTES_PER_PIXEL)(d),
            // Bound and nearest keys (16) and the f32 accumulator with its
            // transmittance (32) (`gpu/peel.rs`).
            gpu: |_, d| per_pixel(48)(d),
        },
        passes: |s, d| match s {
            Strategy::Peel {
                max_layers: Some(k),
            } => (*k).min(d.max_depth) + 1,
            _ => d.max_depth + 1,
        },
        auto: true,
    },
    Entry {
        name: "dualpeel",
        syntax: "dualpeel",
        summary: "dual depth peeling: the nearest and the farthest remaining layer per pass",
        exact: ExactWhen::Always,
        cpu: Support::Native,
        gpu: Support::Native,
        parse: |p| bare(Strategy::DualPeel)(p),
        params: NO_PARAMS,
        compare: &[Strategy::DualPeel],
        checks: &[Strategy::DualPeel],
        sweep: &[Strategy::DualPeel],
        knob: None,
        scale: &[Strategy::DualPeel],
        stability: &[Strategy::DualPeel],
        storage: Storage {
            // Per pixel: front and back bounds, the pass's nearest and
            // farthest slots, the counts, the back accumulator (24) and the
            // layer count (4); the front accumulator is the frame's, as
            // peeling's (`cpu/dualpeel.rs`).
            cpu: |_, d| per_pixel(crate::cpu::dualpeel::CPU_BYTES_PER_PIXEL)(d),
            // Bounds and nearest/farthest keys (32), the front and back f32
            // accumulators with their transmittance (64) and the per-pixel
            // layer count (4) (`gpu/dualpeel.rs`).
            gpu: |_, d| per_pixel(32 + 64 + 4)(d),
        },
        // What it runs: one pass per two layers, until the pass that takes
        // the last ones (one pass that finds nothing for an empty view).
        passes: |_, d| d.max_depth.div_ceil(2).max(1),
        auto: true,
    },
    Entry {
        name: "hybrid",
        syntax: "hybrid[:K]",
        summary: "the K nearest fragments exactly, the rest by a weighted average behind them",
        exact: ExactWhen::WithinBudget(|s| match s {
            Strategy::Hybrid { k } => Some(*k),
            _ => None,
        }),
        cpu: Support::Native,
        gpu: Support::Native,
        parse: |p| {
            Ok(Strategy::Hybrid {
                k: layers("hybrid:K", p, 4)?,
            })
        },
        params: |s| match s {
            Strategy::Hybrid { k } => Some(k.to_string()),
            _ => None,
        },
        compare: &[Strategy::Hybrid { k: 2 }, Strategy::Hybrid { k: 4 }],
        checks: &[Strategy::Hybrid { k: 2 }],
        sweep: &[],
        knob: Some(|k| Strategy::Hybrid { k }),
        scale: &[],
        stability: &[Strategy::Hybrid { k: 4 }],
        storage: Storage {
            // Peeling's bytes per pixel, and the tail's sums of colour and
            // opacity (24) and its count (4), which is the overflow map
            // (`cpu/hybrid.rs`).
            cpu: |_, d| per_pixel(crate::cpu::peel::CPU_BYTES_PER_PIXEL + 24 + 4)(d),
            // Peeling's 48, two RGBA32F tail targets (colour sum and count,
            // opacity sum: 32) and the u32 overflow map (4) (`gpu/hybrid.rs`).
            gpu: |_, d| per_pixel(48 + 32 + 4)(d),
        },
        // What it runs: peeling's passes up to K (one that finds nothing
        // for an empty view), and the tail pass where something is behind
        // the K-th layer.
        passes: |s, d| match s {
            Strategy::Hybrid { k } => (*k).min(d.max_depth).max(1) + u32::from(d.max_depth > *k),
            _ => 0,
        },
        auto: true,
    },
    Entry {
        name: "mlab",
        syntax: "mlab[:K]",
        summary: "K depth-sorted layers per pixel in submission order, the farthest two merged on overflow",
        exact: ExactWhen::WithinBudget(|s| match s {
            Strategy::Mlab { k } => Some(*k),
            _ => None,
        }),
        cpu: Support::Native,
        // WebGPU has no fragment-shader interlock (rasterizer-ordered views).
        gpu: Support::Emulated {
            how: "the A-buffer's lists replayed in primitive order in the resolve",
        },
        parse: |p| {
            Ok(Strategy::Mlab {
                k: layers("mlab:K", p, 4)?,
            })
        },
        params: |s| match s {
            Strategy::Mlab { k } => Some(k.to_string()),
            _ => None,
        },
        compare: &[Strategy::Mlab { k: 4 }],
        checks: &[Strategy::Mlab { k: 2 }],
        sweep: &[],
        knob: Some(|k| Strategy::Mlab { k }),
        scale: &[Strategy::Mlab { k: 4 }],
        stability: &[Strategy::Mlab { k: 4 }],
        storage: Storage {
            // Per pixel K layers (key, colour, transmittance: 32 bytes) and
            // a layer count (`cpu/mlab.rs`).
            cpu: |s, d| d.pixels * (mlab_k(s) * MLAB_LAYER_BYTES + 4),
            // The A-buffer it replays (`gpu/abuffer.rs`, unchunked), and per
            // pixel the resolve's K layers (colour and transmittance as two
            // vec4, the key as two u32: 40 bytes) and the u32 overflow map
            // (`gpu/mlab.rs`).
            gpu: |s, d| d.fragments * BYTES_PER_FRAGMENT + d.pixels * (56 + mlab_k(s) * 40 + 4),
        },
        // One pass in the method; the GPU's emulation runs the A-buffer's two.
        passes: |_, _| 1,
        auto: false,
    },
    Entry {
        name: "fixed",
        syntax: "fixed[:L][:drop|:tail]",
        summary: "a fixed array of L fragments per pixel in arrival order; the rest dropped or tail-blended",
        exact: ExactWhen::WithinBudget(|s| match s {
            Strategy::Fixed { l, .. } => Some(*l),
            _ => None,
        }),
        cpu: Support::Native,
        gpu: Support::Native,
        parse: parse_fixed,
        params: |s| match s {
            Strategy::Fixed { l, overflow } => Some(match overflow {
                FixedOverflow::Drop => l.to_string(),
                FixedOverflow::Tail => format!("{l}:tail"),
            }),
            _ => None,
        },
        compare: &[
            Strategy::Fixed {
                l: 4,
                overflow: FixedOverflow::Drop,
            },
            Strategy::Fixed {
                l: 4,
                overflow: FixedOverflow::Tail,
            },
        ],
        checks: &[Strategy::Fixed {
            l: 2,
            overflow: FixedOverflow::Drop,
        }],
        sweep: &[
            Strategy::Fixed {
                l: 1,
                overflow: FixedOverflow::Tail,
            },
            Strategy::Fixed {
                l: 2,
                overflow: FixedOverflow::Tail,
            },
            Strategy::Fixed {
                l: 4,
                overflow: FixedOverflow::Tail,
            },
            Strategy::Fixed {
                l: 8,
                overflow: FixedOverflow::Tail,
            },
        ],
        knob: Some(|l| Strategy::Fixed {
            l,
            overflow: FixedOverflow::Drop,
        }),
        scale: &[Strategy::Fixed {
            l: 4,
            overflow: FixedOverflow::Drop,
        }],
        stability: &[
            Strategy::Fixed {
                l: 4,
                overflow: FixedOverflow::Drop,
            },
            Strategy::Fixed {
                l: 4,
                overflow: FixedOverflow::Tail,
            },
        ],
        storage: Storage {
            // Per pixel the counter (4 bytes), L 8-byte key slots and, with
            // `tail`, the tail's colour and transmittance (24) (`cpu/fixed.rs`).
            cpu: |s, d| {
                let (l, tail) = fixed_l(s);
                d.pixels * (4 + l * 8 + if tail { 24 } else { 0 })
            },
            // Per pixel the counter, L key slots, the output pixel (16) and,
            // with `tail`, two RGBA32F tail targets (32) (`gpu/fixed.rs`;
            // for L > 256 its chunked resolve adds 32 of accumulators, which
            // its `peak_bytes` counts, as the A-buffer's formula leaves out
            // its chunked resolve's).
            gpu: |s, d| {
                let (l, tail) = fixed_l(s);
                d.pixels * (4 + l * 8 + 16 + if tail { 32 } else { 0 })
            },
        },
        // The store pass; `tail` adds the tail's colour and transmittance passes.
        passes: |s, _| if fixed_l(s).1 { 3 } else { 1 },
        auto: false,
    },
    Entry {
        name: "wboit",
        syntax: "wboit[:eq7|:eq8|:eq9|:eq10|:const][:fp16]",
        summary: "weighted blended OIT: one pass of depth-weighted sums and the revealage product",
        exact: ExactWhen::SingleLayer,
        cpu: Support::Native,
        gpu: Support::Native,
        parse: parse_wboit,
        params: |s| match s {
            Strategy::Wboit { weight, fp16 } => {
                let mut p: Vec<&str> = Vec::new();
                if *weight != WboitWeight::Eq7 {
                    p.push(weight.name());
                }
                if *fp16 {
                    p.push("fp16");
                }
                (!p.is_empty()).then(|| p.join(":"))
            }
            _ => None,
        },
        compare: &[wboit(WboitWeight::Eq7, false), wboit(WboitWeight::Eq7, true)],
        checks: &[wboit(WboitWeight::Eq7, false), wboit(WboitWeight::Eq7, true)],
        sweep: &[
            wboit(WboitWeight::Eq7, false),
            wboit(WboitWeight::Eq8, false),
            wboit(WboitWeight::Eq9, false),
            wboit(WboitWeight::Eq10, false),
            wboit(WboitWeight::Const, false),
            wboit(WboitWeight::Eq7, true),
            wboit(WboitWeight::Eq8, true),
            wboit(WboitWeight::Eq9, true),
            wboit(WboitWeight::Eq10, true),
            wboit(WboitWeight::Const, true),
        ],
        knob: None,
        scale: &[wboit(WboitWeight::Eq7, false)],
        stability: &[wboit(WboitWeight::Eq7, false), wboit(WboitWeight::Eq7, true)],
        storage: Storage {
            // One `composite::wboit::WboitAccum` per pixel of each tile
            // (`cpu/wboit.rs`), f32 for both precisions.
            cpu: |_, d| per_pixel(WBOIT_CPU_BYTES_PER_PIXEL)(d),
            // Three RGBA targets (`gpu/wboit.rs`): Rgba32Float, 48 bytes,
            // or Rgba16Float for `:fp16`, 24.
            gpu: |s, d| match s {
                Strategy::Wboit { fp16: true, .. } => per_pixel(24)(d),
                _ => per_pixel(48)(d),
            },
        },
        // One accumulation pass.
        passes: |_, _| 1,
        auto: false,
    },
    Entry {
        name: "mboit",
        syntax: "mboit[:power4|:power6|:power8|:trig2|:trig3|:trig4]",
        summary: "moment-based OIT: transmittance reconstructed from moments of absorbance over depth",
        exact: ExactWhen::SingleLayer,
        cpu: Support::Native,
        gpu: Support::Native,
        parse: |p| match p {
            None => Ok(Strategy::Mboit {
                moments: MomentSet::Power6,
            }),
            Some(name) => MomentSet::ALL
                .into_iter()
                .find(|m| m.name() == name)
                .map(|moments| Strategy::Mboit { moments })
                .ok_or_else(|| {
                    Error::option(
                        "strategy",
                        format!(
                            "mboit: unknown moment set '{name}' (power4, power6, power8, trig2, trig3, trig4)"
                        ),
                    )
                }),
        },
        params: |s| match s {
            Strategy::Mboit { moments } if *moments != MomentSet::Power6 => {
                Some(moments.name().to_string())
            }
            _ => None,
        },
        compare: &[
            Strategy::Mboit {
                moments: MomentSet::Power6,
            },
            Strategy::Mboit {
                moments: MomentSet::Trig3,
            },
        ],
        checks: &[Strategy::Mboit {
            moments: MomentSet::Power6,
        }],
        sweep: &MBOIT_ALL,
        knob: None,
        scale: &[Strategy::Mboit {
            moments: MomentSet::Power6,
        }],
        stability: &MBOIT_ALL,
        storage: Storage {
            // Per pixel, `cpu/mboit.rs`: b0 and the set's moments, then the
            // two weighted sums and the guard count (f32 each).
            cpu: |s, d| d.pixels * mboit_bytes(s, false),
            // Per pixel, `gpu/mboit.rs`: the Rgba32Float moment targets
            // (b0 and 2k moments, 4 floats each) and the two Rgba32Float
            // weighted-sum targets.
            gpu: |s, d| d.pixels * mboit_bytes(s, true),
        },
        passes: |_, _| 2,
        auto: false,
    },
    Entry {
        name: "zbuffer",
        syntax: "zbuffer",
        summary: "the opaque pass alone; refused when anything translucent is in view",
        exact: ExactWhen::NothingTranslucent,
        cpu: Support::Native,
        gpu: Support::Native,
        parse: |p| bare(Strategy::ZBuffer)(p),
        params: NO_PARAMS,
        compare: &[],
        checks: &[Strategy::ZBuffer],
        sweep: &[],
        knob: None,
        scale: &[],
        stability: &[],
        storage: Storage {
            cpu: |_, _| 0,
            gpu: |_, _| 0,
        },
        passes: |_, _| 0,
        auto: true,
    },
    Entry {
        name: "auto",
        syntax: "auto",
        summary: "the cheapest strategy exact for the view, by the back end's cost model",
        exact: ExactWhen::Always,
        cpu: Support::Native,
        gpu: Support::Native,
        parse: |p| bare(Strategy::Auto)(p),
        params: NO_PARAMS,
        compare: &[],
        checks: &[Strategy::Auto],
        sweep: &[Strategy::Auto],
        knob: None,
        scale: &[Strategy::Auto],
        stability: &[Strategy::Auto],
        // What it runs decides; the analysis reports the chosen strategy's.
        storage: Storage {
            cpu: |_, _| 0,
            gpu: |_, _| 0,
        },
        passes: |_, _| 0,
        auto: true,
    },
];

/// Every moment set of `mboit`, in `MomentSet::ALL` order.
const MBOIT_ALL: [Strategy; 6] = [
    Strategy::Mboit {
        moments: MomentSet::Power4,
    },
    Strategy::Mboit {
        moments: MomentSet::Power6,
    },
    Strategy::Mboit {
        moments: MomentSet::Power8,
    },
    Strategy::Mboit {
        moments: MomentSet::Trig2,
    },
    Strategy::Mboit {
        moments: MomentSet::Trig3,
    },
    Strategy::Mboit {
        moments: MomentSet::Trig4,
    },
];

/// `mboit`'s bytes per pixel on either back end
/// (`composite::mboit::{cpu,gpu}_bytes_per_pixel`).
fn mboit_bytes(s: &Strategy, gpu: bool) -> u64 {
    let set = match s {
        Strategy::Mboit { moments } => *moments,
        _ => MomentSet::Power6,
    };
    if gpu {
        crate::composite::mboit::gpu_bytes_per_pixel(set)
    } else {
        crate::composite::mboit::cpu_bytes_per_pixel(set)
    }
}

/// Bytes of one MLAB layer on the CPU (`composite::mlab::BYTES_PER_LAYER`).
const MLAB_LAYER_BYTES: u64 = 32;

fn mlab_k(s: &Strategy) -> u64 {
    match s {
        Strategy::Mlab { k } => u64::from(*k),
        _ => 0,
    }
}

/// `fixed:L`'s slots and whether it keeps a tail.
fn fixed_l(s: &Strategy) -> (u64, bool) {
    match s {
        Strategy::Fixed { l, overflow } => (u64::from(*l), *overflow == FixedOverflow::Tail),
        _ => (0, false),
    }
}

/// `hybrid:K`, `mlab:K`: K layers, `default` for the bare name.
fn layers(what: &str, p: Option<&str>, default: u32) -> Result<u32> {
    match p {
        None => Ok(default),
        Some(k) => positive(what, k),
    }
}

/// `fixed[:L][:drop|:tail]`: L slots (default 8, Bevy's `layer_count`), drop by default.
fn parse_fixed(p: Option<&str>) -> Result<Strategy> {
    let mut l = 8;
    let mut overflow = FixedOverflow::Drop;
    for (i, part) in p.into_iter().flat_map(|p| p.split(':')).enumerate() {
        match part {
            "drop" => overflow = FixedOverflow::Drop,
            "tail" => overflow = FixedOverflow::Tail,
            n if i == 0 => l = positive("fixed:L", n)?,
            other => {
                return Err(Error::option(
                    "strategy",
                    format!("fixed: '{other}' is neither drop nor tail (fixed[:L][:drop|:tail])"),
                ))
            }
        }
    }
    Ok(Strategy::Fixed { l, overflow })
}

/// `wboit:WEIGHT[:fp16]` as a constant.
const fn wboit(weight: WboitWeight, fp16: bool) -> Strategy {
    Strategy::Wboit { weight, fp16 }
}

/// Bytes per pixel of WBOIT's CPU accumulators.
const WBOIT_CPU_BYTES_PER_PIXEL: u64 =
    std::mem::size_of::<crate::composite::wboit::WboitAccum>() as u64;

/// `wboit[:WEIGHT][:fp16]`.
fn parse_wboit(p: Option<&str>) -> Result<Strategy> {
    let mut weight = WboitWeight::Eq7;
    let mut fp16 = false;
    for part in p.into_iter().flat_map(|p| p.split(':')) {
        if part == "fp16" {
            fp16 = true;
        } else if let Some(w) = WboitWeight::ALL.into_iter().find(|w| w.name() == part) {
            weight = w;
        } else {
            return Err(Error::option(
                "strategy",
                format!(
                    "wboit: '{part}' is neither a weight (eq7, eq8, eq9, eq10, const) nor fp16"
                ),
            ));
        }
    }
    Ok(Strategy::Wboit { weight, fp16 })
}

/// Both painters keep per-channel transmittance beside the colour target:
/// 12 bytes per pixel on the CPU (`cpu/painter.rs`); on the GPU an RGBA32F
/// colour and an RGBA32F transmittance target, 32.
const PAINTER_STORAGE: Storage = Storage {
    cpu: |_, d| d.pixels * 12,
    gpu: |_, d| d.pixels * 32,
};

fn positive(what: &str, s: &str) -> Result<u32> {
    match s.parse::<u32>() {
        Ok(0) => Err(Error::option("strategy", format!("{what} needs K >= 1"))),
        Ok(k) => Ok(k),
        Err(_) => Err(Error::option(
            "strategy",
            format!("{what}: '{s}' is not a whole number"),
        )),
    }
}

/// The lists of an entry that are flattened into arrays at compile time.
#[derive(Clone, Copy)]
enum List {
    Compare,
    Checks,
}

const fn list(e: &Entry, which: List) -> &'static [Strategy] {
    match which {
        List::Compare => e.compare,
        List::Checks => e.checks,
    }
}

/// Sums the lengths of one list of every entry (a const fn, so that the
/// flattened lists below are arrays).
const fn total(which: List) -> usize {
    let mut n = 0;
    let mut i = 0;
    while i < TABLE.len() {
        n += list(&TABLE[i], which).len();
        i += 1;
    }
    n
}

const fn flatten<const N: usize>(which: List) -> [Strategy; N] {
    let mut out = [Strategy::ABuffer; N];
    let (mut i, mut n) = (0, 0);
    while i < TABLE.len() {
        let l = list(&TABLE[i], which);
        let mut j = 0;
        while j < l.len() {
            out[n] = l[j];
            n += 1;
            j += 1;
        }
        i += 1;
    }
    out
}

const COMPARE_LEN: usize = total(List::Compare);
const CHECKS_LEN: usize = total(List::Checks);

impl Strategy {
    /// The strategies and knobs `oit compare` runs by default (every
    /// entry's `compare` list, in table order).
    pub const DEFAULT_SET: [Strategy; COMPARE_LEN] = flatten(List::Compare);

    /// One strategy of each kind, with capped variants where a knob exists
    /// (`peel:2`): what a check that every strategy works runs (the fuzz
    /// target, its regressions, the GPU agreement tests).
    pub const EVERY_KIND: [Strategy; CHECKS_LEN] = flatten(List::Checks);

    /// The index of this strategy's entry in [`TABLE`].
    pub const fn entry_index(&self) -> usize {
        match self {
            Strategy::ABuffer => 0,
            Strategy::PainterObject => 1,
            Strategy::PainterTriangle => 2,
            Strategy::Peel { .. } => 3,
            Strategy::DualPeel => 4,
            Strategy::Hybrid { .. } => 5,
            Strategy::Mlab { .. } => 6,
            Strategy::Fixed { .. } => 7,
            Strategy::Wboit { .. } => 8,
            Strategy::Mboit { .. } => 9,
            Strategy::ZBuffer => 10,
            Strategy::Auto => 11,
        }
    }

    /// This strategy's entry in the table.
    pub fn entry(&self) -> &'static Entry {
        &TABLE[self.entry_index()]
    }

    /// Name as the CLI writes it (`peel:4`).
    pub fn label(&self) -> String {
        let e = self.entry();
        match (e.params)(self) {
            Some(p) => format!("{}:{p}", e.name),
            None => e.name.to_string(),
        }
    }

    /// Whether it is exact for a view whose deepest pixel has `max_depth`
    /// translucent fragments and whose painter's orders are exact as given
    /// (`pipeline::analysis` checks them per pixel).
    pub fn exact_for(
        &self,
        max_depth: u32,
        object_order_exact: bool,
        triangle_order_exact: bool,
    ) -> bool {
        match self.entry().exact {
            ExactWhen::Always => true,
            ExactWhen::WithinBudget(budget) => budget(self).is_none_or(|k| k >= max_depth),
            ExactWhen::WhenOrdered(DrawOrder::Object) => object_order_exact,
            ExactWhen::WhenOrdered(DrawOrder::Triangle) => triangle_order_exact,
            ExactWhen::NothingTranslucent => max_depth == 0,
            ExactWhen::SingleLayer => max_depth <= 1,
        }
    }

    /// The strategies of a sweep for a view of depth complexity `max`:
    /// every entry's `sweep` list, then its knob at every value of
    /// [`knob_values`], in table order.
    pub fn sweep_set(max: u32) -> Vec<Strategy> {
        let knobs = knob_values(max);
        TABLE
            .iter()
            .flat_map(|e| {
                let turned = e
                    .knob
                    .map(|f| knobs.iter().map(|&k| f(k)).collect::<Vec<_>>());
                e.sweep.iter().copied().chain(turned.unwrap_or_default())
            })
            .collect()
    }

    /// The strategies the scaling study times.
    pub fn scale_set() -> Vec<Strategy> {
        TABLE.iter().flat_map(|e| e.scale.iter().copied()).collect()
    }

    /// The strategies the stability suite runs.
    pub fn stability_set() -> Vec<Strategy> {
        TABLE
            .iter()
            .flat_map(|e| e.stability.iter().copied())
            .collect()
    }

    /// Compositing storage on the CPU for `demand`, bytes.
    pub fn cpu_bytes(&self, demand: &Demand) -> u64 {
        (self.entry().storage.cpu)(self, demand)
    }

    /// Compositing storage on the GPU for `demand` (untiled), bytes.
    pub fn gpu_bytes(&self, demand: &Demand) -> u64 {
        (self.entry().storage.gpu)(self, demand)
    }

    /// Rasterization passes over the translucent geometry for `demand`.
    pub fn passes(&self, demand: &Demand) -> u32 {
        (self.entry().passes)(self, demand)
    }
}

/// The values a sweep gives a knob for a view of depth complexity `max`:
/// 1, 2, 3, then 4, 6, 8, 12, ... (powers of two and the midpoints between
/// them), up to and always including `max`.
pub fn knob_values(max: u32) -> Vec<u32> {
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

/// Every name with its parameters, comma separated (for errors and help).
pub fn known_names() -> String {
    TABLE
        .iter()
        .map(|e| e.syntax)
        .collect::<Vec<_>>()
        .join(", ")
}

impl std::fmt::Display for Strategy {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.label())
    }
}

impl serde::Serialize for Strategy {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        s.serialize_str(&self.label())
    }
}

impl std::str::FromStr for Strategy {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        let (name, params) = match s.split_once(':') {
            Some((n, p)) => (n, Some(p)),
            None => (s, None),
        };
        let entry = TABLE
            .iter()
            .find(|e| e.name == name)
            .ok_or_else(|| Error::UnknownName {
                kind: "strategy",
                name: s.into(),
                known: known_names(),
            })?;
        (entry.parse)(params)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn every_listed() -> Vec<Strategy> {
        TABLE
            .iter()
            .flat_map(|e| {
                [e.compare, e.checks, e.sweep, e.scale, e.stability]
                    .into_iter()
                    .flatten()
                    .copied()
                    .chain(e.knob.map(|f| f(7)))
            })
            .collect()
    }

    #[test]
    fn every_listed_variant_belongs_to_its_entry_and_round_trips_through_its_label() {
        for (i, e) in TABLE.iter().enumerate() {
            let lists = [e.compare, e.checks, e.sweep, e.scale, e.stability];
            for s in lists
                .into_iter()
                .flatten()
                .chain(e.knob.map(|f| f(7)).as_ref())
            {
                assert_eq!(s.entry_index(), i, "{s} is listed under {}", e.name);
                assert_eq!(s.label().split(':').next(), Some(e.name));
            }
        }
        for s in every_listed() {
            assert_eq!(s.label().parse::<Strategy>().unwrap(), s, "{s}");
        }
    }

    #[test]
    fn names_are_unique_and_parse_to_their_entry() {
        for (i, e) in TABLE.iter().enumerate() {
            assert_eq!(TABLE.iter().filter(|o| o.name == e.name).count(), 1);
            assert!(e.syntax.starts_with(e.name));
            assert_eq!(e.name.parse::<Strategy>().unwrap().entry_index(), i);
            assert_eq!(e.bare().entry_index(), i);
        }
    }

    #[test]
    fn the_default_and_every_kind_sets_are_the_tables_lists_in_order() {
        let labels = |v: &[Strategy]| v.iter().map(|s| s.label()).collect::<Vec<_>>().join(" ");
        // The pre-table hand-kept lists, kept as the expected value.
        assert_eq!(
            labels(&Strategy::DEFAULT_SET),
            "abuffer painter-object painter-triangle peel peel:1 peel:2 peel:4 dualpeel hybrid:2 hybrid:4 \
             mlab:4 fixed:4 fixed:4:tail wboit wboit:fp16 mboit mboit:trig3"
        );
        assert_eq!(
            labels(&Strategy::EVERY_KIND),
            "abuffer painter-object painter-triangle peel peel:2 dualpeel hybrid:2 mlab:2 fixed:2 wboit wboit:fp16 mboit zbuffer auto"
        );
        assert_eq!(
            labels(&Strategy::sweep_set(6)),
            "abuffer painter-object painter-triangle peel peel:1 peel:2 peel:3 peel:4 peel:6 \
             dualpeel hybrid:1 hybrid:2 hybrid:3 hybrid:4 hybrid:6 mlab:1 mlab:2 mlab:3 mlab:4 mlab:6 \
             fixed:1:tail fixed:2:tail fixed:4:tail fixed:8:tail fixed:1 fixed:2 fixed:3 fixed:4 fixed:6 \
             wboit wboit:eq8 wboit:eq9 wboit:eq10 wboit:const \
             wboit:fp16 wboit:eq8:fp16 wboit:eq9:fp16 wboit:eq10:fp16 wboit:const:fp16 \
             mboit:power4 mboit mboit:power8 mboit:trig2 mboit:trig3 mboit:trig4 auto"
        );
    }

    #[test]
    fn bad_names_and_parameters_are_errors_naming_them() {
        let err = |s: &str| s.parse::<Strategy>().unwrap_err().to_string();
        assert!(err("nosuch").contains("peel[:K]"), "{}", err("nosuch"));
        assert!(err("wboit:eq11").contains("'eq11'"));
        assert!(err("mboit:power5").contains("'power5'"));
        assert!(err("fixed:4:keep").contains("'keep'"));
        assert!(err("hybrid:0").contains("K >= 1"));
        assert!(err("peel:0").contains("K >= 1"));
        assert!(err("peel:x").contains("'x'"));
        assert!(err("peel:").contains("''"));
        assert!(err("abuffer:2").contains("takes no parameters"));
    }

    #[test]
    fn parameters_parse_to_their_variants_and_labels_are_canonical() {
        let parse = |s: &str| s.parse::<Strategy>().unwrap();
        assert_eq!(
            parse("wboit"),
            Strategy::Wboit {
                weight: WboitWeight::Eq7,
                fp16: false
            }
        );
        assert_eq!(parse("wboit:eq7").label(), "wboit");
        assert_eq!(parse("wboit:fp16:eq9").label(), "wboit:eq9:fp16");
        assert_eq!(parse("mboit").label(), "mboit");
        assert_eq!(parse("mboit:trig3").label(), "mboit:trig3");
        assert_eq!(parse("hybrid").label(), "hybrid:4");
        assert_eq!(parse("fixed").label(), "fixed:8");
        assert_eq!(parse("fixed:tail").label(), "fixed:8:tail");
        assert_eq!(parse("fixed:3:drop").label(), "fixed:3");
        assert_eq!(parse("fixed:2:tail").label(), "fixed:2:tail");
    }

    #[test]
    fn knob_values_reach_the_depth_complexity() {
        assert_eq!(knob_values(0), Vec::<u32>::new());
        assert_eq!(knob_values(1), [1]);
        assert_eq!(knob_values(5), [1, 2, 3, 4, 5]);
        assert_eq!(knob_values(20), [1, 2, 3, 4, 6, 8, 12, 16, 20]);
    }

    #[test]
    fn storage_formulas_scale_with_what_they_store() {
        let d = Demand {
            pixels: 100,
            tiles: 2,
            fragments: 1000,
            max_depth: 10,
        };
        assert_eq!(Strategy::ABuffer.cpu_bytes(&d), 1000 * 8 + 102 * 4);
        assert_eq!(
            Strategy::Peel {
                max_layers: Some(3)
            }
            .passes(&d),
            4
        );
        assert_eq!(Strategy::Peel { max_layers: None }.passes(&d), 11);
        assert_eq!(Strategy::PainterObject.cpu_bytes(&d), 1200);
        assert_eq!(Strategy::ZBuffer.cpu_bytes(&d), 0);
        // Dual peeling: two layers a pass; hybrid: K layers and the tail.
        assert_eq!(Strategy::DualPeel.passes(&d), 5);
        // Bounds (16), 4 nearest and 4 farthest slots and the last of each
        // (80), the counts (8), the back accumulator (24), the layers (4).
        assert_eq!(Strategy::DualPeel.cpu_bytes(&d), 100 * 132);
        // The bound and 8 slots, and the last slot in use.
        assert_eq!(Strategy::Peel { max_layers: None }.cpu_bytes(&d), 100 * 80);
        assert_eq!(Strategy::Hybrid { k: 4 }.passes(&d), 5);
        assert_eq!(Strategy::Hybrid { k: 10 }.passes(&d), 10);
        assert_eq!(Strategy::Hybrid { k: 2 }.gpu_bytes(&d), 8400);
        let wb = |fp16| Strategy::Wboit {
            weight: WboitWeight::Eq9,
            fp16,
        };
        assert_eq!(wb(false).cpu_bytes(&d), 100 * 40);
        assert_eq!(wb(true).cpu_bytes(&d), 100 * 40);
        assert_eq!(wb(false).gpu_bytes(&d), 100 * 48);
        assert_eq!(wb(true).gpu_bytes(&d), 100 * 24);
        assert_eq!(wb(true).passes(&d), 1);
        // K layers of 32 bytes and a count; L slots of 8, a counter, a tail.
        assert_eq!(Strategy::Mlab { k: 3 }.cpu_bytes(&d), 100 * (3 * 32 + 4));
        let fixed = |overflow| Strategy::Fixed { l: 3, overflow };
        assert_eq!(fixed(FixedOverflow::Drop).cpu_bytes(&d), 100 * (4 + 24));
        assert_eq!(
            fixed(FixedOverflow::Tail).cpu_bytes(&d),
            100 * (4 + 24 + 24)
        );
        assert_eq!(fixed(FixedOverflow::Tail).passes(&d), 3);
        let mboit = |m| Strategy::Mboit { moments: m };
        // b0 (3) + 2k moments + 7 sums, f32; GPU: Rgba32Float targets.
        assert_eq!(mboit(MomentSet::Power4).cpu_bytes(&d), 100 * 4 * 14);
        assert_eq!(mboit(MomentSet::Trig4).cpu_bytes(&d), 100 * 4 * 18);
        assert_eq!(mboit(MomentSet::Power4).gpu_bytes(&d), 100 * 16 * 4);
        assert_eq!(mboit(MomentSet::Power6).gpu_bytes(&d), 100 * 16 * 5);
        assert_eq!(mboit(MomentSet::Trig3).passes(&d), 2);
    }

    #[test]
    fn exactness_follows_the_budget() {
        let peel = |k| Strategy::Peel { max_layers: k };
        assert!(peel(None).exact_for(1000, false, false));
        assert!(peel(Some(4)).exact_for(4, false, false));
        assert!(!peel(Some(4)).exact_for(5, false, false));
        assert!(Strategy::PainterObject.exact_for(9, true, false));
        assert!(!Strategy::PainterTriangle.exact_for(9, true, false));
        assert!(!Strategy::ZBuffer.exact_for(1, true, true));
    }
}
