//! The CPU back end: our own rasterizer, parallel over screen tiles with a
//! rayon pool (one per thread count and process), and the CPU driver of
//! each strategy.
//!
//! Per frame: vertex stage and triangle setup ([`setup`]), binning
//! ([`tiles`]), then per tile the opaque pass ([`opaque`]) followed by the
//! strategy ([`abuffer`], [`peel`], [`painter`]). Tiles are independent, so
//! the frame is bit-identical whatever the thread count.

pub mod abuffer;
pub mod analysis;
pub mod dualpeel;
pub mod fixed;
pub mod hybrid;
pub mod mboit;
pub mod memory;
pub mod mlab;
pub mod opaque;
pub mod painter;
pub mod peel;
pub mod raster;
pub mod setup;
pub mod shade;
pub mod spans;
pub mod tiles;
pub mod wboit;

use crate::backend::{pass_cost, BackEnd, Drawn};
use crate::composite::painter::{object_order, triangle_order};
use crate::error::{Error, Result};
use crate::frame::{Frame, RenderStats, Stages};
use crate::options::{Backend, RenderOptions, Strategy};
use crate::scene::Scene;
use crate::strategy::Demand;
use raster::TILE;
use rayon::prelude::*;
use setup::Prepared;
use shade::ShadeParams;
use std::sync::{Arc, Mutex};
use std::time::Instant;
use tiles::Tile;

/// The deepest view in which `auto` on the CPU peels rather than builds an
/// A-buffer: a peel pass costs one rasterization of the translucent
/// geometry, the A-buffer two plus its sort.
pub const PEEL_MAX_LAYERS: u32 = 2;

/// What a strategy returns for one tile.
#[derive(Default)]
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
    /// Per pixel (tile-local), fragments merged, tailed or dropped; empty
    /// for strategies without bounded layers.
    pub overflow_map: Vec<u32>,
    /// Pixels whose accumulators saturated, lost all weight, or took a
    /// guarded branch (`RenderStats::{saturated,underflow,guarded}_pixels`).
    pub saturated_pixels: u64,
    /// See `saturated_pixels`.
    pub underflow_pixels: u64,
    /// See `saturated_pixels`.
    pub guarded_pixels: u64,
    /// Rasterization passes over the tile's translucent geometry (0 where
    /// a strategy does not count them); the frame's is the largest.
    pub passes: u32,
    /// The A-buffer's passes, timed (`Stages::abuffer`).
    pub abuffer_stages: Option<crate::frame::AbufferStages>,
}

/// The CPU renderer: the thread pool it renders on.
pub struct CpuRenderer {
    pool: Arc<rayon::ThreadPool>,
}

/// The process's pool of `threads` workers (`None`: one per core), built
/// on first use and kept, so a renderer per frame (`crate::render`) spawns
/// no threads after the first.
pub(crate) fn shared_pool(threads: Option<usize>) -> Result<Arc<rayon::ThreadPool>> {
    static POOLS: Mutex<Vec<(Option<usize>, Arc<rayon::ThreadPool>)>> = Mutex::new(Vec::new());
    let mut pools = POOLS.lock().unwrap_or_else(|e| e.into_inner());
    if let Some((_, p)) = pools.iter().find(|(n, _)| *n == threads) {
        return Ok(p.clone());
    }
    let mut b = rayon::ThreadPoolBuilder::new();
    if let Some(n) = threads {
        b = b.num_threads(n);
    }
    let pool = Arc::new(
        b.build()
            .map_err(|e| Error::option("threads", e.to_string()))?,
    );
    pools.push((threads, pool.clone()));
    Ok(pool)
}

impl CpuRenderer {
    /// A renderer with `threads` workers (`None`: one per core). Renderers
    /// with the same count share one pool per process.
    pub fn new(threads: Option<usize>) -> Result<CpuRenderer> {
        Ok(CpuRenderer {
            pool: shared_pool(threads)?,
        })
    }
}

impl BackEnd for CpuRenderer {
    fn kind(&self) -> Backend {
        Backend::Cpu
    }

    /// A peel pass costs one rasterization of the translucent geometry; the
    /// A-buffer two plus its sort ([`PEEL_MAX_LAYERS`]).
    fn cost(&self, strategy: &Strategy, demand: &Demand) -> f64 {
        match strategy {
            // A dual pass keeps two keys per candidate and shades up to two
            // fragments a pixel: measured at 512x512 (`oit compare`, this
            // 2-core machine, loaded), dualpeel took 0.76x (spheres:count=64,
            // 1.89 s vs 2.49 s) and 0.74x (count=512, 13.4 s vs 18.1 s) of
            // peel's time in about half its passes: 1.5 peel passes each.
            // (Measured when peeling rasterized once per layer; since it
            // takes `peel::LAYERS_PER_PASS` layers at a time, a layer costs
            // less than this model says. Not re-measured.)
            Strategy::DualPeel => 1.5 * f64::from(strategy.passes(demand)),
            _ => pass_cost(strategy, demand, PEEL_MAX_LAYERS),
        }
    }

    fn draw(&self, scene: &Scene, opts: &RenderOptions) -> Result<Drawn> {
        let frame = self.pool.install(|| render_frame(scene, opts))?;
        Ok(Drawn {
            pixels: frame.pixels,
            stats: frame.stats,
            gpu_ms: None,
            overflow_map: frame.overflow_map,
            stages: frame.timing.stages,
        })
    }
}

fn render_frame(scene: &Scene, opts: &RenderOptions) -> Result<Frame> {
    let (w, h) = (opts.width, opts.height);
    let ms = |t: Instant| t.elapsed().as_secs_f64() * 1e3;
    let mut stages = Stages::default();
    let t = Instant::now();
    let prep = Prepared::new(scene, w, h, opts.shading);
    prep.check_placeable()?;
    stages.vertex_ms = ms(t);
    let t = Instant::now();
    let params = ShadeParams {
        opacity: opts.opacity,
        grazing: opts.grazing,
    };
    let (tiles_x, tiles) = tiles::grid(w, h);
    let [opaque_lists, in_id_order] = tiles::bin_opaque_translucent(&prep, tiles_x, tiles.len());
    let painted = |prims: Vec<u32>| -> Vec<u32> {
        prims
            .into_iter()
            .flat_map(|p| {
                let (a, b) = prep.sub_range[p as usize];
                a..b
            })
            .collect()
    };
    let translucent_lists = match opts.strategy {
        Strategy::PainterObject => tiles::bin(
            &prep,
            tiles_x,
            tiles.len(),
            &painted(object_order(scene, prep.view)),
        ),
        Strategy::PainterTriangle => tiles::bin(
            &prep,
            tiles_x,
            tiles.len(),
            &painted(triangle_order(scene, prep.view)),
        ),
        _ => in_id_order,
    };
    stages.binning_ms = ms(t);
    // Storage lives per tile, and a tile's lists are freed when it is done:
    // the CPU never holds the whole frame's fragments at once. `peak_bytes`
    // reports the frame's total (what a whole-frame implementation needs).
    // Tiles run concurrently: each gets an equal share of the memory budget.
    let tile_budget = opts.max_memory / rayon::current_num_threads().max(1) as u64;
    let tiles_start = Instant::now();
    let outs: Vec<(TileOut, u64, f64, f64)> = tiles
        .par_iter()
        .map(|t| -> Result<(TileOut, u64, f64, f64)> {
            let opaque_start = Instant::now();
            let o = opaque::opaque_tile(&prep, t, &opaque_lists[t.index], params, opts.background);
            let opaque_ms = ms(opaque_start);
            let translucent_start = Instant::now();
            let list = &translucent_lists[t.index];
            let out = match opts.strategy {
                Strategy::ABuffer => {
                    abuffer::abuffer_tile(&prep, t, list, &o, params, tile_budget)?
                }
                Strategy::Peel { max_layers } => {
                    peel::peel_tile(&prep, t, list, &o, params, max_layers)
                }
                Strategy::PainterObject | Strategy::PainterTriangle => {
                    painter::painter_tile(&prep, t, list, &o, params)
                }
                Strategy::ZBuffer => zbuffer_tile(&prep, t, list, &o),
                Strategy::DualPeel => dualpeel::dualpeel_tile(&prep, t, list, &o, params),
                Strategy::Hybrid { k } => hybrid::hybrid_tile(&prep, t, list, &o, params, k),
                Strategy::Mlab { k } => mlab::mlab_tile(&prep, t, list, &o, params, k),
                Strategy::Fixed { l, overflow } => {
                    fixed::fixed_tile(&prep, t, list, &o, params, l, overflow)
                }
                Strategy::Wboit { weight, fp16 } => {
                    wboit::wboit_tile(&prep, t, list, &o, params, weight, fp16)
                }
                Strategy::Mboit { moments } => {
                    let cam = scene.camera_or_framing();
                    let warp = crate::composite::mboit::DepthWarp::new(cam.znear, cam.zfar);
                    mboit::mboit_tile(&prep, t, list, &o, params, moments, warp)
                }
                Strategy::Auto => {
                    return Err(Error::option(
                        "strategy",
                        "auto reached the CPU's draw unresolved (the driver plans it first)",
                    ))
                }
            };
            Ok((out, o.fragments, opaque_ms, ms(translucent_start)))
        })
        .collect::<Result<_>>()?;
    stages.tiles_ms = ms(tiles_start);
    let gather_start = Instant::now();
    // Every pixel lies in one tile, so the frame starts zeroed (pages the
    // copy below touches first) rather than filled, and each band of tile
    // rows is copied row by row from its tiles, the bands in parallel.
    let mut frame = Frame::filled(w, h, [0.0; 4]);
    memory::advise_huge_pages_init(&mut frame.pixels);
    let tx = tiles_x as usize;
    if tx > 0 {
        frame
            .pixels
            .par_chunks_mut(w as usize * TILE as usize)
            .zip(outs.par_chunks(tx))
            .zip(tiles.par_chunks(tx))
            .for_each(|((band, outs), tiles)| {
                for (t, (out, ..)) in tiles.iter().zip(outs) {
                    copy_tile_rows(t, w, &out.pixels, band);
                }
            });
    }
    let mut stats = RenderStats::default();
    let mut overflow_map = outs
        .iter()
        .any(|(o, ..)| !o.overflow_map.is_empty())
        .then(|| vec![0u32; w as usize * h as usize]);
    for (t, (out, opaque_frags, opaque_ms, translucent_ms)) in tiles.iter().zip(outs) {
        stages.opaque_ms += opaque_ms;
        stages.translucent_ms += translucent_ms;
        if let Some(a) = &out.abuffer_stages {
            stages.abuffer.get_or_insert_with(Default::default).add(a);
        }
        if let Some(map) = overflow_map.as_mut() {
            if !out.overflow_map.is_empty() {
                let band = (t.y0 * w) as usize;
                copy_tile_rows(t, w, &out.overflow_map, &mut map[band..]);
                for &n in &out.overflow_map {
                    stats.overflow += u64::from(n);
                    stats.overflow_pixels += u64::from(n > 0);
                }
            }
        }
        stats.fragments += out.fragments;
        stats.opaque_fragments += opaque_frags;
        stats.peak_bytes += out.bytes;
        stats.layers = stats.layers.max(out.layers);
        stats.left_out += out.left_out;
        stats.saturated_pixels += out.saturated_pixels;
        stats.underflow_pixels += out.underflow_pixels;
        stats.guarded_pixels += out.guarded_pixels;
        stats.passes = stats.passes.max(out.passes);
    }
    frame.stats = stats;
    frame.overflow_map = overflow_map;
    stages.gather_ms = ms(gather_start);
    frame.timing.stages = Some(stages);
    Ok(frame)
}

/// Copies tile `t`'s row-major `values` into `band`, the frame rows (of
/// width `w`) from the tile's first row on.
fn copy_tile_rows<T: Copy>(t: &Tile, w: u32, values: &[T], band: &mut [T]) {
    let tw = t.width() as usize;
    for (r, row) in values.chunks_exact(tw).enumerate() {
        let start = r * w as usize + t.x0 as usize;
        band[start..start + tw].copy_from_slice(row);
    }
}

/// The z-buffer strategy: the opaque pass alone. Translucent fragments in
/// front of it are counted (never shaded) so that the caller can refuse the
/// frame rather than drop them.
fn zbuffer_tile(
    prep: &Prepared,
    tile: &tiles::Tile,
    list: &[u32],
    o: &opaque::OpaqueTile,
) -> TileOut {
    let mut fragments = 0;
    for &s in list {
        let sub = &prep.subs[s as usize];
        if !spans::wide(sub, tile.x0, tile.x1) {
            sub.tri
                .raster(tile.x0, tile.y0, tile.x1, tile.y1, |x, y, e| {
                    let k = crate::fragment::sort_key(shade::depth_at(sub, e), s);
                    fragments += u64::from(k < o.keys[tile.local(x, y)]);
                });
            continue;
        }
        spans::for_each_span(sub, tile.x0, tile.y0, tile.x1, tile.y1, |x0, y, depths| {
            let start = tile.local(x0, y);
            for (&depth, &opaque) in depths.iter().zip(&o.keys[start..]) {
                fragments += u64::from(crate::fragment::sort_key(depth, s) < opaque);
            }
        });
    }
    TileOut {
        pixels: o.base.clone(),
        fragments,
        bytes: 0,
        layers: 0,
        left_out: 0,
        ..Default::default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One pool per requested worker count, built once and shared: a
    /// renderer asking for 1 or 3 workers gets that many, whatever pools
    /// exist already (the frame's pixels are the same for any count, so no
    /// rendering test sees the count).
    #[test]
    fn pools_are_shared_per_worker_count() {
        let one = shared_pool(Some(1)).unwrap();
        let three = shared_pool(Some(3)).unwrap();
        assert_eq!(one.current_num_threads(), 1);
        assert_eq!(three.current_num_threads(), 3);
        assert!(Arc::ptr_eq(&one, &shared_pool(Some(1)).unwrap()));
        assert!(Arc::ptr_eq(&three, &shared_pool(Some(3)).unwrap()));
        assert!(!Arc::ptr_eq(&one, &three));
    }

    /// The CPU's cost model for `auto`: a dual-peeling pass costs 1.5 peel
    /// passes (measured, see `cost`), every other strategy its
    /// `pass_cost`; so for a view of depth 8 dual peeling, in about half
    /// peeling's passes, is planned the cheaper.
    #[test]
    fn dual_peeling_costs_one_and_a_half_peel_passes() {
        let r = CpuRenderer::new(Some(1)).unwrap();
        let demand = Demand {
            pixels: 64,
            tiles: 1,
            fragments: 200,
            max_depth: 8,
        };
        let dual = Strategy::DualPeel;
        assert_eq!(
            r.cost(&dual, &demand),
            1.5 * f64::from(dual.passes(&demand))
        );
        let peel = Strategy::Peel { max_layers: None };
        assert_eq!(
            r.cost(&peel, &demand),
            pass_cost(&peel, &demand, PEEL_MAX_LAYERS)
        );
        assert!(r.cost(&dual, &demand) < r.cost(&peel, &demand));
    }
}
