//! The A-buffer on the CPU: the ground truth.
//!
//! One rasterization pass per tile writes each translucent fragment in
//! front of the opaque surface as a (pixel, key) pair into the worker's
//! scratch (`u64` key: depth bits, screen triangle id); a counting sort by
//! pixel then places the keys into the tile's A-buffer, each pixel's keys
//! in one slice (offsets from a prefix sum of the counts). Storage is the
//! tile's fragment count times 8 bytes plus one offset per pixel, the
//! budget's figure; the scratch adds 10 bytes per fragment of the tile
//! being resolved, per worker, reused from tile to tile. (The first
//! version rasterized twice, counting then filling, as a GPU A-buffer
//! does: for small triangles the second raster pass cost more than the
//! scratch.) Each pixel is then sorted and composited front to back
//! (`composite::abuffer::resolve_sorted`), shading each fragment once.

use super::opaque::OpaqueTile;
use super::setup::Prepared;
use super::shade::{constant_colour, shade, ShadeParams};
use super::tiles::Tile;
use super::TileOut;
use crate::composite::{abuffer::resolve_sorted, finish};
use crate::error::{Error, Result};
use crate::fragment::Fragment;
use crate::frame::AbufferStages;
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
    /// Per screen triangle of the tile's list, its colour and opacity
    /// where they are constant over it (`shade::constant_colour`).
    constant: Vec<Option<([f32; 3], [f32; 3])>>,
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
    opaque.for_each_in_front_at(prep, tile, list, |j, i, _, _, _, k| {
        if !over {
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
    offsets.clear();
    offsets.resize(n + 1, 0);
    for &p in pixel.iter() {
        offsets[p as usize + 1] += 1;
    }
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
    constant.extend(
        list.iter()
            .map(|&s| constant_colour(prep, &prep.subs[s as usize], params)),
    );
    let mut pixels = Vec::with_capacity(n);
    for i in 0..n {
        let (x, y) = (
            tile.x0 + i as u32 % tile.width(),
            tile.y0 + i as u32 / tile.width(),
        );
        let slice = &keys[offsets[i] as usize..offsets[i + 1] as usize];
        let acc = resolve_sorted(slice, |k| {
            let j = (k & 0xffff_ffff) as usize;
            let sub = &prep.subs[list[j] as usize];
            match constant[j] {
                Some((color, opacity)) => Fragment {
                    color,
                    opacity,
                    depth: f32::from_bits((k >> 32) as u32),
                    prim: sub.prim,
                },
                None => shade(prep, sub, x, y, params),
            }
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
