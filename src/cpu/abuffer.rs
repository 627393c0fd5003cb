//! The A-buffer on the CPU: the ground truth.
//!
//! One rasterization pass per tile writes each translucent fragment in
//! front of the opaque surface as a (pixel, key) pair into the worker's
//! scratch (`u64` key: depth bits, screen triangle id); a counting sort by
//! pixel then places the keys into the tile's A-buffer, each pixel's keys
//! in one slice (offsets from a prefix sum of the counts). Storage is the
//! tile's fragment count times 8 bytes plus one offset per pixel, the
//! budget's figure; the scratch adds 10 bytes per fragment of the tile
//! being resolved (its coordinates and raster-order key), per worker,
//! reused from tile to tile, and 32 more per fragment of a tile where some
//! triangle's colour varies over it (Phong, textures, vertex colours):
//! every fragment of that tile shaded, in raster order. (The first
//! version rasterized twice, counting then filling, as a GPU A-buffer
//! does: for small triangles the second raster pass cost more than the
//! scratch.) Each pixel is then sorted and composited front to back
//! (`composite::abuffer::resolve_sorted`), shading each fragment once:
//! a triangle of constant colour once per tile, the others eight fragments
//! of one triangle at a time, in raster order (where a triangle's
//! fragments in the tile are consecutive), before the pixels are
//! composited.

use super::opaque::OpaqueTile;
use super::setup::Prepared;
use super::shade::{shade_lanes, ConstantColours, ShadeParams};
use super::tiles::Tile;
use super::TileOut;
use crate::composite::{abuffer::resolve_sorted, finish};
use crate::error::{Error, Result};
use crate::fragment::Fragment;
use crate::frame::AbufferStages;
use crate::shading::lanes::LANES;
use crate::strategy::{Demand, Strategy};
use std::time::Instant;

/// A worker's reusable buffers: kept from tile to tile and frame to frame
/// (their size is the largest tile's), so a tile allocates nothing.
#[derive(Default)]
struct Scratch {
    /// Tile-local coordinates of each rasterized fragment (`y << 8 | x`),
    /// in raster order.
    pixel: Vec<u16>,
    /// Its key, in raster order.
    key: Vec<u64>,
    /// Per pixel, the first index of its keys (n + 1 entries).
    offsets: Vec<u32>,
    /// The keys placed per pixel.
    keys: Vec<u64>,
    /// Per screen triangle of the tile's list, its fragment but for the
    /// depth where its colour and opacity are constant over it
    /// (`shade::constant_colour`).
    constant: Vec<Option<Fragment>>,
    /// Per list position that has fragments, in list order: the position
    /// and the raster index of its first fragment.
    runs: Vec<(u32, u32)>,
    /// Where a triangle of the tile varies in colour: every fragment,
    /// shaded, in raster order.
    shaded: Vec<Fragment>,
}

thread_local! {
    static SCRATCH: std::cell::RefCell<Scratch> = std::cell::RefCell::new(Scratch::default());
}

// Tile-local coordinates fit the scratch's u16, a byte each.
const _: () = assert!(super::raster::TILE <= 1 << 8);

/// Resolves one tile.
pub fn abuffer_tile(
    prep: &Prepared,
    tile: &Tile,
    list: &[u32],
    opaque: &OpaqueTile,
    params: ShadeParams,
    budget: u64,
) -> Result<TileOut> {
    SCRATCH.with(|s| {
        resolve_tile(
            &mut s.borrow_mut(),
            prep,
            tile,
            list,
            opaque,
            params,
            budget,
        )
    })
}

/// Resolves one tile: the raster pass, the counting sort by pixel, each
/// pixel's sort, the shading in raster order, the compositing.
fn resolve_tile(
    scratch: &mut Scratch,
    prep: &Prepared,
    tile: &Tile,
    list: &[u32],
    opaque: &OpaqueTile,
    params: ShadeParams,
    budget: u64,
) -> Result<TileOut> {
    let n = tile.len();
    let w = tile.width();
    let ms = |t: Instant| t.elapsed().as_secs_f64() * 1e3;
    let mut stages = AbufferStages::default();
    let Scratch {
        pixel,
        key,
        offsets,
        keys,
        constant,
        runs,
        shaded,
    } = scratch;
    let t = Instant::now();
    // A triangle whose colour is constant is shaded once per tile, not
    // once per fragment (the same values: `shade` takes the same path).
    constant.clear();
    let mut colours = ConstantColours::default();
    constant.extend(list.iter().map(|&s| {
        let sub = &prep.subs[s as usize];
        colours
            .get(prep, sub, params)
            .map(|(color, opacity)| Fragment {
                color,
                opacity,
                depth: 0.0,
                prim: sub.prim,
            })
    }));
    // Where every triangle of the tile is of constant colour (an unlit
    // scene), a fragment is its list position's constant and the depth
    // of its key: keys carry the position. Otherwise every fragment is
    // shaded into `shaded` in raster order and keys carry that index.
    // Either way the order of keys is the same: the list is in id order
    // and raster order takes it position by position, so within a pixel
    // both grow with the id (a pixel has at most one fragment per screen
    // triangle), and ties in depth break alike.
    let any_varying = constant.iter().any(Option::is_none);
    pixel.clear();
    key.clear();
    runs.clear();
    // What the tile's A-buffer and this scratch need for `frags` fragments.
    let need = |frags: usize| {
        Strategy::ABuffer.cpu_bytes(&Demand {
            pixels: n as u64,
            tiles: 1,
            fragments: frags as u64,
            max_depth: 0,
        })
    };
    // The budget is checked as the scratch grows: a tile never holds more
    // than its share, and never drops a fragment to fit (it fails).
    let mut over = false;
    debug_assert!(
        list.windows(2).all(|w| w[0] < w[1]),
        "the A-buffer's list is in id order"
    );
    // Each pixel's fragments are counted as they come (the counting sort's
    // first pass, `offsets[p + 1]`); `pixel` keeps the tile-local
    // coordinates packed (`y << 8 | x`), `runs` where each list position's
    // fragments start in raster order.
    offsets.clear();
    offsets.resize(n + 1, 0);
    opaque.for_each_in_front_at(prep, tile, list, |j, i, x, y, _, k| {
        if !over {
            offsets[i + 1] += 1;
            let r = key.len();
            if runs.last().is_none_or(|&(rj, _)| rj != j as u32) {
                runs.push((j as u32, r as u32));
            }
            pixel.push(((y - tile.y0) << 8 | (x - tile.x0)) as u16);
            let low = if any_varying { r } else { j };
            key.push(k & !0xffff_ffff | low as u64);
            over = key.len() % 4096 == 0 && need(key.len()) > budget;
        }
    });
    let total = key.len();
    stages.raster_ms = ms(t);
    if over || need(total) > budget {
        let counted = if over {
            // Count what was not kept, for the message.
            let mut c = 0usize;
            opaque.for_each_in_front(prep, tile, list, |_, _, _, _, _| c += 1);
            c
        } else {
            total
        };
        return Err(Error::OutOfMemory {
            what: format!(
                "the A-buffer tile at ({}, {}) with {counted} fragments",
                tile.x0, tile.y0
            ),
            needed: need(counted),
            budget,
        });
    }
    let t = Instant::now();
    // Counting sort by pixel; within a pixel, raster order.
    for i in 0..n {
        offsets[i + 1] += offsets[i];
    }
    keys.clear();
    keys.resize(total, 0);
    // `offsets[p]` walks pixel p's slice and ends at its end (the next
    // pixel's start), so the offsets are shifted back afterwards.
    for (&p, &k) in pixel.iter().zip(key.iter()) {
        let i = (p >> 8) as usize * w as usize + (p & 0xff) as usize;
        let o = &mut offsets[i];
        keys[*o as usize] = k;
        *o += 1;
    }
    offsets.copy_within(0..n, 1);
    offsets[0] = 0;
    stages.place_ms = ms(t);
    let t = Instant::now();
    for i in 0..n {
        keys[offsets[i] as usize..offsets[i + 1] as usize].sort_unstable();
    }
    stages.sort_ms = ms(t);
    let t = Instant::now();
    // The fragments in raster order: a run of one list position is one
    // surface, shaded up to `LANES` at a time (`shade::shade_lanes`), or
    // its constant with each key's depth.
    let low = |k: u64| (k & 0xffff_ffff) as usize;
    shaded.clear();
    if any_varying {
        shaded.resize(total, Fragment::default());
        for (q, &(j, start)) in runs.iter().enumerate() {
            let end = runs.get(q + 1).map_or(total, |r| r.1 as usize);
            let start = start as usize;
            if let Some(c) = constant[j as usize] {
                for (f, &k) in shaded[start..end].iter_mut().zip(&key[start..end]) {
                    *f = Fragment {
                        depth: f32::from_bits((k >> 32) as u32),
                        ..c
                    };
                }
                continue;
            }
            let sub = &prep.subs[list[j as usize] as usize];
            for b in (start..end).step_by(LANES) {
                let e = (b + LANES).min(end);
                let mut at = [(0u32, 0u32); LANES];
                for (a, &p) in at.iter_mut().zip(&pixel[b..e]) {
                    *a = (tile.x0 + (p & 0xff) as u32, tile.y0 + (p >> 8) as u32);
                }
                shade_lanes(prep, sub, &at[..e - b], params, &mut shaded[b..e]);
            }
        }
    }
    stages.shade_ms = ms(t);
    let t = Instant::now();
    let mut pixels = Vec::with_capacity(n);
    for i in 0..n {
        let (start, end) = (offsets[i] as usize, offsets[i + 1] as usize);
        // `finish` in each arm: where the arms met, the accumulator was
        // spilled by pieces and read back whole, a store-forwarding stall
        // per pixel (`perf`: a tenth of the tile's time on lit `spheres`).
        let base = opaque.base[i];
        pixels.push(if any_varying {
            finish(resolve_sorted(&keys[start..end], |k| shaded[low(k)]), base)
        } else {
            finish(
                resolve_sorted(&keys[start..end], |k| {
                    let c = constant[low(k)].expect("every triangle of the tile is constant");
                    Fragment {
                        depth: f32::from_bits((k >> 32) as u32),
                        ..c
                    }
                }),
                base,
            )
        });
    }
    stages.composite_ms = ms(t);
    Ok(TileOut {
        pixels,
        fragments: total as u64,
        bytes: need(total),
        layers: offsets.windows(2).map(|w| w[1] - w[0]).max().unwrap_or(0),
        left_out: 0,
        abuffer_stages: Some(stages),
        ..Default::default()
    })
}
