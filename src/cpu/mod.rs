//! The CPU back end: our own rasterizer, parallel over screen tiles with a
//! rayon pool the renderer owns, and the CPU driver of each strategy.
//!
//! Per frame: vertex stage and triangle setup ([`setup`]), binning
//! ([`tiles`]), then per tile the opaque pass ([`opaque`]) followed by the
//! strategy ([`abuffer`], [`peel`], [`painter`]). Tiles are independent, so
//! the frame is bit-identical whatever the thread count.

pub mod abuffer;
pub mod opaque;
pub mod painter;
pub mod peel;
pub mod raster;
pub mod setup;
pub mod shade;
pub mod tiles;

use crate::composite::painter::{object_order, triangle_order};
use crate::error::{Error, Result};
use crate::frame::{Frame, RenderStats, Timing};
use crate::options::{RenderOptions, Strategy};
use crate::scene::Scene;
use rayon::prelude::*;
use setup::Prepared;
use shade::ShadeParams;
use std::time::Instant;

/// What a strategy returns for one tile.
pub struct TileOut {
    /// Final premultiplied RGBA, tile-local row-major.
    pub pixels: Vec<[f32; 4]>,
    /// Translucent fragments in the tile (in front of the opaque surface).
    pub fragments: u64,
    /// Compositing storage the tile used, bytes.
    pub bytes: u64,
    /// Layers (peel passes that peeled, or the A-buffer's deepest pixel).
    pub layers: u32,
    /// Fragments left out.
    pub left_out: u64,
}

/// The CPU renderer. Owns its thread pool.
pub struct CpuRenderer {
    pool: rayon::ThreadPool,
}

impl CpuRenderer {
    /// A renderer with `threads` workers (`None`: one per core).
    pub fn new(threads: Option<usize>) -> Result<CpuRenderer> {
        let mut b = rayon::ThreadPoolBuilder::new();
        if let Some(n) = threads {
            b = b.num_threads(n);
        }
        let pool = b
            .build()
            .map_err(|e| Error::option("threads", e.to_string()))?;
        Ok(CpuRenderer { pool })
    }

    /// Renders `scene` with `opts` (the back end field is not consulted).
    pub fn render(&self, scene: &Scene, opts: &RenderOptions) -> Result<Frame> {
        opts.validate()?;
        scene.validate()?;
        let start = Instant::now();
        let frame = self.pool.install(|| render_frame(scene, opts))?;
        Ok(Frame {
            timing: Timing {
                wall_ms: start.elapsed().as_secs_f64() * 1e3,
                gpu_ms: None,
            },
            ..frame
        })
    }
}

fn render_frame(scene: &Scene, opts: &RenderOptions) -> Result<Frame> {
    let (w, h) = (opts.width, opts.height);
    let prep = Prepared::new(scene, w, h, opts.shading);
    let params = ShadeParams {
        opacity: opts.opacity,
        grazing: opts.grazing,
    };
    let (tiles_x, tiles) = tiles::grid(w, h);
    let translucent = |s: &u32| prep.is_translucent(&prep.subs[*s as usize]);
    let all = 0..prep.subs.len() as u32;
    let opaque_lists = tiles::bin(
        &prep,
        tiles_x,
        tiles.len(),
        all.clone().filter(|s| !translucent(s)),
    );
    let subs_of = |prims: Vec<u32>| {
        let prep = &prep;
        prims.into_iter().flat_map(move |p| {
            let (a, b) = prep.sub_range[p as usize];
            a..b
        })
    };
    let translucent_lists = match opts.strategy {
        Strategy::PainterObject => tiles::bin(
            &prep,
            tiles_x,
            tiles.len(),
            subs_of(object_order(scene, prep.view)),
        ),
        Strategy::PainterTriangle => tiles::bin(
            &prep,
            tiles_x,
            tiles.len(),
            subs_of(triangle_order(scene, prep.view)),
        ),
        _ => tiles::bin(&prep, tiles_x, tiles.len(), all.filter(translucent)),
    };
    // Memory budget: the A-buffer's storage is known only after counting, so
    // check the bound every strategy has (the per-pixel targets) up front.
    let outs: Vec<(TileOut, u64)> = tiles
        .par_iter()
        .map(|t| {
            let o = opaque::opaque_tile(&prep, t, &opaque_lists[t.index], params, opts.background);
            let list = &translucent_lists[t.index];
            let out = match opts.strategy {
                Strategy::ABuffer => abuffer::abuffer_tile(&prep, t, list, &o, params),
                Strategy::Peel { max_layers } => {
                    peel::peel_tile(&prep, t, list, &o, params, max_layers)
                }
                Strategy::PainterObject | Strategy::PainterTriangle => {
                    painter::painter_tile(&prep, t, list, &o, params)
                }
            };
            (out, o.fragments)
        })
        .collect();
    let mut frame = Frame::filled(w, h, opts.background);
    let mut stats = RenderStats::default();
    for (t, (out, opaque_frags)) in tiles.iter().zip(outs) {
        for (i, p) in out.pixels.iter().enumerate() {
            let (x, y) = (t.x0 + i as u32 % t.width(), t.y0 + i as u32 / t.width());
            frame.pixels[(y * w + x) as usize] = *p;
        }
        stats.fragments += out.fragments;
        stats.opaque_fragments += opaque_frags;
        stats.peak_bytes += out.bytes;
        stats.layers = stats.layers.max(out.layers);
        stats.left_out += out.left_out;
    }
    if stats.peak_bytes > opts.max_memory {
        return Err(Error::OutOfMemory {
            what: format!("{} storage", opts.strategy),
            needed: stats.peak_bytes,
            budget: opts.max_memory,
        });
    }
    frame.stats = stats;
    Ok(frame)
}
