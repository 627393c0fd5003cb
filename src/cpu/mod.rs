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

/// The A-buffer's cost in `auto`'s model on the CPU (`BackEnd::cost`'s
/// units, rasterization passes: its raster pass, the placing and sorting of
/// keys, the compositing). The exact alternatives are priced against it by
/// measurement, [`peel_cost`].
pub const ABUFFER_COST: f64 = 3.0;

/// The cost of peeling `layers` layers on the CPU, against
/// [`ABUFFER_COST`]: `ABUFFER_COST * (1.05 + 0.02 * layers)`. Fitted to
/// callgrind's instruction counts of `render_frame` (one thread) on `stack`
/// views of depth 1, 2, 4 (1024x1024) and 16, 64 (512x512): peeling took
/// 1.057, 1.065, 1.085, 1.29 and 2.36 times the A-buffer's instructions
/// (the formula: 1.07, 1.09, 1.13, 1.37, 2.33). Warm frames at 1024x1024
/// (median of 5, three rounds, this noisy 2-core machine) agree: peeling
/// 1.0-1.2x the A-buffer's time at depth 2-12, 0.75-1.0x at depth 1.
/// Since peeling takes `peel::LAYERS_PER_PASS` layers per rasterization
/// and the A-buffer one pass, the A-buffer is the cheaper exact strategy
/// at every depth measured; `auto` peels on the CPU only where a strategy
/// ties (it never does by this formula) or the A-buffer is missing.
pub fn peel_cost(layers: u32) -> f64 {
    ABUFFER_COST * (1.05 + 0.02 * f64::from(layers))
}

/// Dual peeling against peeling the same depth on the CPU: measured as
/// above, dual peeling took 1.31, 1.28, 1.23, 1.16 and 1.19 times
/// peeling's instructions at depth 1, 2, 4, 16 and 64.
pub const DUAL_OVER_PEEL: f64 = 1.25;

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

    /// Measured against the A-buffer ([`ABUFFER_COST`], [`peel_cost`],
    /// [`DUAL_OVER_PEEL`]); hybrid:K, exact only where it peels every
    /// layer, as peeling them (measured 1.14x and 1.32x the A-buffer at
    /// depth 2 and 16, within 7% of peeling); the painters one pass.
    fn cost(&self, strategy: &Strategy, demand: &Demand) -> f64 {
        let depth = demand.max_depth;
        match strategy {
            Strategy::ABuffer => ABUFFER_COST,
            Strategy::Peel { max_layers } => peel_cost(max_layers.map_or(depth, |k| k.min(depth))),
            Strategy::Hybrid { k } => peel_cost((*k).min(depth)),
            Strategy::DualPeel => DUAL_OVER_PEEL * peel_cost(depth),
            _ => pass_cost(strategy, demand, 2),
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
    // Every pixel lies in one tile, so the frame starts zeroed (pages a
    // band's copy touches first) rather than filled. Tiles run band by band
    // of tile rows, the bands and their tiles in parallel: a band copies
    // its tiles' pixels into its frame rows and frees them, so the pixels
    // of only the bands in hand are held apart from the frame (a first
    // frame faulted in every tile's pixels before, 16 MB at 1024x1024).
    let tiles_start = Instant::now();
    // The frame's pixels are written once each, by the band copies below,
    // into memory neither zeroed nor touched before: huge pages are advised
    // before the first write (a zeroed `vec!` was cleared by `calloc`, or
    // faulted in 4 KiB at a time where the heap had been trimmed, then
    // written again by the copies).
    let n = w as usize * h as usize;
    let mut pixels: Vec<[f32; 4]> = Vec::with_capacity(n);
    memory::advise_huge_pages(pixels.spare_capacity_mut());
    let run_tile = |t: &Tile| -> Result<(TileOut, u64, f64, f64)> {
        let opaque_start = Instant::now();
        let o = opaque::opaque_tile(&prep, t, &opaque_lists[t.index], params, opts.background);
        let opaque_ms = ms(opaque_start);
        let translucent_start = Instant::now();
        let list = &translucent_lists[t.index];
        let out = match opts.strategy {
            Strategy::ABuffer => abuffer::abuffer_tile(&prep, t, list, &o, params, tile_budget)?,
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
    };
    let tx = tiles_x as usize;
    let outs: Vec<(TileOut, u64, f64, f64)> = if tx == 0 {
        Vec::new()
    } else {
        let band_len = w as usize * TILE as usize;
        assert_eq!(
            n.div_ceil(band_len) * tx,
            tiles.len(),
            "a row of tiles per band"
        );
        let bands = pixels.spare_capacity_mut()[..n]
            .par_chunks_mut(band_len)
            .zip(tiles.par_chunks(tx))
            .map(|(band, row)| -> Result<Vec<(TileOut, u64, f64, f64)>> {
                let mut outs: Vec<_> = row.par_iter().map(run_tile).collect::<Result<_>>()?;
                assert!(
                    band_is_covered(row, w, band.len()),
                    "the tiles of a band cover its pixels once"
                );
                for (t, (out, ..)) in row.iter().zip(&mut outs) {
                    write_tile_rows(t, w, &out.pixels, band);
                    out.pixels = Vec::new();
                }
                Ok(outs)
            })
            .collect::<Result<Vec<_>>>()?;
        bands.into_iter().flatten().collect()
    };
    // SAFETY: the first `n` slots of the spare capacity were split into
    // bands of `w * TILE` pixels (the last one shorter), zipped with the
    // rows of `tiles::grid` (as many, asserted), and every band ran to its
    // end (an error returned above, before this line, with the vector
    // still empty): `band_is_covered` checked that its row's tiles lie side
    // by side from x = 0 to `w - 1` over all of its pixel rows, and
    // `write_tile_rows` wrote every pixel of each tile. So each of the `n`
    // pixels was written. (`tx == 0` only where `w == 0`, so `n == 0`.)
    unsafe { pixels.set_len(n) };
    let mut frame = Frame::filled(0, 0, [0.0; 4]);
    (frame.width, frame.height, frame.pixels) = (w, h, pixels);
    stages.tiles_ms = ms(tiles_start);
    let gather_start = Instant::now();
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

/// Whether the tiles of `row` lie side by side from x = 0 to `w - 1` and
/// span the same rows, `band_len / w` of them: then every pixel of the band
/// is in exactly one of them.
fn band_is_covered(row: &[Tile], w: u32, band_len: usize) -> bool {
    let Some(first) = row.first() else {
        return band_len == 0;
    };
    let rows = (first.y1 - first.y0 + 1) as usize;
    let mut next_x = 0;
    for t in row {
        if t.x0 != next_x || t.x1 < t.x0 || (t.y0, t.y1) != (first.y0, first.y1) {
            return false;
        }
        next_x = t.x1 + 1;
    }
    next_x == w && rows * w as usize == band_len
}

/// Tile `t`'s row-major `values` row by row, with where each row starts
/// in the frame rows (of width `w`) from the tile's first row on.
fn tile_rows<'v, T>(t: &Tile, w: u32, values: &'v [T]) -> impl Iterator<Item = (usize, &'v [T])> {
    let (tw, x0) = (t.width() as usize, t.x0 as usize);
    values
        .chunks_exact(tw)
        .enumerate()
        .map(move |(r, row)| (r * w as usize + x0, row))
}

/// Writes tile `t`'s row-major `values` (`t.len()` of them) into `band`,
/// the frame rows (of width `w`) from the tile's first row on: every pixel
/// of the tile.
fn write_tile_rows(
    t: &Tile,
    w: u32,
    values: &[[f32; 4]],
    band: &mut [std::mem::MaybeUninit<[f32; 4]>],
) {
    assert_eq!(values.len(), t.len(), "a tile's pixels");
    for (start, row) in tile_rows(t, w, values) {
        for (d, &v) in band[start..start + row.len()].iter_mut().zip(row) {
            d.write(v);
        }
    }
}

/// Copies tile `t`'s row-major `values` into `band`, the frame rows (of
/// width `w`) from the tile's first row on.
fn copy_tile_rows<T: Copy>(t: &Tile, w: u32, values: &[T], band: &mut [T]) {
    for (start, row) in tile_rows(t, w, values) {
        band[start..start + row.len()].copy_from_slice(row);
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

    /// The frame's pixels are written only through the band copies, so the
    /// check that a band's tiles cover it must hold for the grid at every
    /// shape (sizes below, at and past a tile, one pixel wide or high) and
    /// fail for a row with a gap, an overlap or a missing tile.
    #[test]
    fn a_band_is_covered_by_its_row_of_tiles() {
        for (w, h) in [
            (1, 1),
            (1, 97),
            (97, 1),
            (31, 33),
            (32, 32),
            (64, 65),
            (301, 173),
        ] {
            let (tx, tiles) = tiles::grid(w, h);
            let band_len = w as usize * TILE as usize;
            let n = w as usize * h as usize;
            let rows: Vec<_> = tiles.chunks(tx as usize).collect();
            assert_eq!(rows.len(), n.div_ceil(band_len), "{w}x{h}");
            for (b, row) in rows.iter().enumerate() {
                let len = band_len.min(n - b * band_len);
                assert!(band_is_covered(row, w, len), "{w}x{h} band {b}");
                assert!(
                    !band_is_covered(row, w, len + w as usize),
                    "{w}x{h} band {b}"
                );
                if row.len() > 1 {
                    assert!(
                        !band_is_covered(&row[1..], w, len),
                        "{w}x{h}: first tile missing"
                    );
                    assert!(
                        !band_is_covered(&row[..row.len() - 1], w, len),
                        "{w}x{h}: last missing"
                    );
                    let mut gap = row.to_vec();
                    gap[1].x0 += 1;
                    assert!(!band_is_covered(&gap, w, len), "{w}x{h}: a gap");
                    let mut overlap = row.to_vec();
                    overlap[1].x0 -= 1;
                    assert!(!band_is_covered(&overlap, w, len), "{w}x{h}: an overlap");
                    let mut short = row.to_vec();
                    short[1].y1 -= u32::from(short[1].y1 > short[1].y0);
                    if short[1].y1 != row[1].y1 {
                        assert!(!band_is_covered(&short, w, len), "{w}x{h}: a short tile");
                    }
                }
            }
        }
    }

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

    /// The CPU's cost model for `auto`, as measured (see `peel_cost`): the
    /// A-buffer below peeling at every depth, peeling below dual peeling,
    /// a painter below all; peeling's cost grows with its layers.
    #[test]
    fn the_cost_model_orders_the_exact_strategies_as_measured() {
        let r = CpuRenderer::new(Some(1)).unwrap();
        let cost = |s: Strategy, depth: u32| {
            r.cost(
                &s,
                &Demand {
                    pixels: 64,
                    tiles: 1,
                    fragments: 200,
                    max_depth: depth,
                },
            )
        };
        for depth in [1, 2, 3, 8, 64] {
            let peel = cost(Strategy::Peel { max_layers: None }, depth);
            let abuffer = cost(Strategy::ABuffer, depth);
            assert_eq!(abuffer, ABUFFER_COST);
            assert_eq!(peel, peel_cost(depth));
            assert_eq!(
                cost(
                    Strategy::Peel {
                        max_layers: Some(depth)
                    },
                    depth
                ),
                peel
            );
            assert_eq!(cost(Strategy::Hybrid { k: depth }, depth), peel);
            assert!(abuffer < peel, "depth {depth}");
            assert!(peel < cost(Strategy::DualPeel, depth), "depth {depth}");
            assert!(cost(Strategy::PainterObject, depth) < abuffer);
        }
        assert!(peel_cost(2) < peel_cost(8));
        // The fit's points (see `peel_cost`): depth 64 at 2.33x.
        assert!((peel_cost(64) / ABUFFER_COST - 2.33).abs() < 1e-9);
    }
}
