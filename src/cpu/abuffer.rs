//! The A-buffer on the CPU: the ground truth.
//!
//! One rasterization pass per tile writes each translucent fragment in
//! front of the opaque surface as a (pixel, key) pair into the worker's
//! scratch (`u64` key: depth bits, screen triangle id); a counting sort by
//! pixel then places the keys into the tile's A-buffer, each pixel's keys
//! in one slice (offsets from a prefix sum of the counts). Storage is the
//! tile's fragment count times 8 bytes plus one offset per pixel, the
//! budget's figure; the scratch adds 10 bytes per fragment of the tile
//! being resolved, per worker, reused from tile to tile, and 40 more where
//! a fragment's colour varies over its triangle (Phong, textures, vertex
//! colours: its shaded fragment and its place in a batch). (The first
//! version rasterized twice, counting then filling, as a GPU A-buffer
//! does: for small triangles the second raster pass cost more than the
//! scratch.) Each pixel is then sorted and composited front to back
//! (`composite::abuffer::resolve_sorted`), shading each fragment once:
//! a triangle of constant colour once per tile, the others eight fragments
//! of one triangle at a time before the pixels are composited.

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
    /// Tile-local pixel of each rasterized fragment, in raster order.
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
    /// Per list position, the first entry of `varying` (n + 1 entries).
    starts: Vec<u32>,
    /// The fragments whose colour varies (index into `keys`, tile-local
    /// pixel), grouped by list position: a batch of them is one surface.
    varying: Vec<(u32, u16)>,
    /// Their shaded fragments, by index into `keys`.
    shaded: Vec<Fragment>,
}

thread_local! {
    static SCRATCH: std::cell::RefCell<Scratch> = std::cell::RefCell::new(Scratch::default());
}

// Tile-local pixel indices fit the scratch's u16.
const _: () = assert!(super::raster::TILE * super::raster::TILE <= 1 << 16);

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
    let ms = |t: Instant| t.elapsed().as_secs_f64() * 1e3;
    let mut stages = AbufferStages::default();
    let Scratch {
        pixel,
        key,
        offsets,
        keys,
        constant,
        starts,
        varying,
        shaded,
    } = scratch;
    let t = Instant::now();
    pixel.clear();
    key.clear();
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
    // Keys carry the screen triangle's position in the tile's list, not its
    // id: the list is in id order, so the order of keys is the same, and
    // the position indexes what the tile knows of each triangle.
    debug_assert!(
        list.windows(2).all(|w| w[0] < w[1]),
        "the A-buffer's list is in id order"
    );
    // Each pixel's fragments are counted as they come (the counting sort's
    // first pass, `offsets[p + 1]`).
    offsets.clear();
    offsets.resize(n + 1, 0);
    opaque.for_each_in_front_at(prep, tile, list, |j, i, _, _, _, k| {
        if !over {
            offsets[i + 1] += 1;
            pixel.push(i as u16);
            key.push(k & !0xffff_ffff | j as u64);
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
        let o = &mut offsets[p as usize];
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
    // The others are shaded up to `LANES` at a time, a batch being
    // fragments of one screen triangle (`shade::shade_lanes`): grouped by
    // list position with a counting sort, then written back by key index.
    let position = |k: u64| (k & 0xffff_ffff) as usize;
    // (A tile of constant colours only, as in an unlit scene, skips the
    // two passes over its keys: every run is empty.)
    let any_varying = constant.iter().any(Option::is_none);
    starts.clear();
    starts.resize(list.len() + 1, 0);
    if any_varying {
        for &k in keys.iter() {
            if constant[position(k)].is_none() {
                starts[position(k) + 1] += 1;
            }
        }
        for j in 0..list.len() {
            starts[j + 1] += starts[j];
        }
    }
    varying.clear();
    varying.resize(starts[list.len()] as usize, (0, 0));
    shaded.clear();
    shaded.resize(
        if varying.is_empty() { 0 } else { total },
        Fragment::default(),
    );
    for i in (0..n).filter(|_| any_varying) {
        for idx in offsets[i]..offsets[i + 1] {
            let j = position(keys[idx as usize]);
            if constant[j].is_none() {
                varying[starts[j] as usize] = (idx, i as u16);
                starts[j] += 1;
            }
        }
    }
    // `starts[j]` now ends position j's run (the next one's start).
    let mut begin = 0;
    for (j, &end) in starts[..list.len()].iter().enumerate() {
        let sub = &prep.subs[list[j] as usize];
        for batch in varying[begin as usize..end as usize].chunks(LANES) {
            let mut at = [(0u32, 0u32); LANES];
            for (a, &(_, i)) in at.iter_mut().zip(batch) {
                *a = (
                    tile.x0 + i as u32 % tile.width(),
                    tile.y0 + i as u32 / tile.width(),
                );
            }
            let mut out = [Fragment::default(); LANES];
            shade_lanes(
                prep,
                sub,
                &at[..batch.len()],
                params,
                &mut out[..batch.len()],
            );
            for (f, &(idx, _)) in out.iter().zip(batch) {
                shaded[idx as usize] = *f;
            }
        }
        begin = end;
    }
    let mut pixels = Vec::with_capacity(n);
    for i in 0..n {
        let (start, end) = (offsets[i] as usize, offsets[i + 1] as usize);
        // `resolve_sorted` takes the keys in order, so the index of the
        // key it asks for is `start` plus the calls so far.
        let mut idx = start;
        let acc = resolve_sorted(&keys[start..end], |k| {
            let j = position(k);
            let f = match constant[j] {
                Some(f) => Fragment {
                    depth: f32::from_bits((k >> 32) as u32),
                    ..f
                },
                None => shaded[idx],
            };
            idx += 1;
            f
        });
        pixels.push(finish(acc, opaque.base[i]));
    }
    stages.shade_ms = ms(t);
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
