//! What a back end implements: drawing and a cost model ([`BackEnd`]).
//! Everything else a render does (validation, placeability, planning
//! `auto`, refusals, the frame's timing) is the driver's, `pipeline`.
//!
//! (Not to be confused with `options::Backend`, the user's choice of back
//! end; this trait is what the CPU and GPU renderers are.)

use crate::error::Result;
use crate::frame::RenderStats;
use crate::options::{Backend, RenderOptions};
use crate::scene::Scene;
use crate::strategy::{Demand, Strategy, Support};

/// What a back end's draw returns.
pub struct Drawn {
    /// Final premultiplied RGBA, row-major.
    pub pixels: Vec<[f32; 4]>,
    /// Work counters.
    pub stats: RenderStats,
    /// GPU time from timestamp queries, where the back end has them.
    pub gpu_ms: Option<f64>,
    /// Per pixel, fragments merged, tailed or dropped (`Frame::overflow_map`).
    pub overflow_map: Option<Vec<u32>>,
    /// Where the time went, for back ends that measure it (`Timing::stages`).
    pub stages: Option<crate::frame::Stages>,
}

/// A back end: drawing and a cost model, nothing else.
pub trait BackEnd {
    /// Which back end this is.
    fn kind(&self) -> Backend;

    /// Whether it has `strategy` (default: the strategy table's column).
    fn support(&self, strategy: &Strategy) -> Support {
        let e = strategy.entry();
        match self.kind() {
            Backend::Gpu => e.gpu,
            _ => e.cpu,
        }
    }

    /// `Err` for what this back end cannot render at all with `opts`
    /// (device limits, missing device features), before anything is drawn.
    fn check(&self, _scene: &Scene, _opts: &RenderOptions) -> Result<()> {
        Ok(())
    }

    /// One-time work for drawing `scene` with `strategy` (never `Auto`),
    /// kept out of the frame's wall time.
    fn prepare(&self, _scene: &Scene, _strategy: &Strategy) -> Result<()> {
        Ok(())
    }

    /// The relative cost of `strategy` for a view's `demand`, in units of
    /// one rasterization pass over the translucent geometry: what `auto`
    /// compares among the exact strategies.
    fn cost(&self, strategy: &Strategy, demand: &Demand) -> f64;

    /// Draws `opts.strategy`, never `Auto` (the driver resolves it first).
    fn draw(&self, scene: &Scene, opts: &RenderOptions) -> Result<Drawn>;
}

/// The cost model both back ends share the form of: a strategy costs its
/// rasterization passes, except the A-buffer, which costs
/// `peel_max_layers + 1` (two passes plus its sort and resolve), so that
/// peeling wins up to `peel_max_layers` layers.
pub fn pass_cost(strategy: &Strategy, demand: &Demand, peel_max_layers: u32) -> f64 {
    match strategy {
        Strategy::ABuffer => f64::from(peel_max_layers + 1),
        s => f64::from(s.passes(demand)),
    }
}
