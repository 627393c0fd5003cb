//! The A-buffer on the CPU: the ground truth.
//!
//! Two rasterization passes per tile, as a GPU A-buffer does: the first
//! counts the translucent fragments in front of the opaque surface per
//! pixel, a prefix sum gives each pixel its slice, the second writes one
//! `u64` key per fragment (depth bits, screen triangle index) into place.
//! Storage is therefore exactly the frame's fragment count times 8 bytes,
//! plus one offset per pixel. Each pixel is then sorted and composited
//! front to back (`composite::abuffer::resolve`), shading each fragment once.

use super::opaque::OpaqueTile;
use super::setup::Prepared;
use super::shade::{shade, ShadeParams};
use super::tiles::Tile;
use super::TileOut;
use crate::composite::{abuffer::resolve_sorted, finish};
use crate::error::{Error, Result};
use crate::frame::AbufferStages;
use crate::strategy::{Demand, Strategy};
use std::time::Instant;

/// Resolves one tile.
pub fn abuffer_tile(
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
    let t = Instant::now();
    let mut offsets = vec![0u32; n + 1];
    opaque.for_each_in_front(prep, tile, list, |i, _, _, _, _| offsets[i + 1] += 1);
    for i in 0..n {
        offsets[i + 1] += offsets[i];
    }
    stages.count_ms = ms(t);
    let total = offsets[n] as usize;
    // Checked before allocating: a tile never asks for more than its share
    // of the budget, and never drops a fragment to fit.
    let need = Strategy::ABuffer.cpu_bytes(&Demand {
        pixels: n as u64,
        tiles: 1,
        fragments: total as u64,
        max_depth: 0,
    });
    if need > budget {
        return Err(Error::OutOfMemory {
            what: format!(
                "the A-buffer tile at ({}, {}) with {total} fragments",
                tile.x0, tile.y0
            ),
            needed: need,
            budget,
        });
    }
    let t = Instant::now();
    let mut keys = vec![0u64; total];
    let mut cursor = offsets.clone();
    opaque.for_each_in_front(prep, tile, list, |i, _, _, _, k| {
        keys[cursor[i] as usize] = k;
        cursor[i] += 1;
    });
    stages.fill_ms = ms(t);
    // Sorted in a pass of its own (the same sort `resolve` does), so that
    // the sort has a time of its own.
    let t = Instant::now();
    for i in 0..n {
        keys[offsets[i] as usize..offsets[i + 1] as usize].sort_unstable();
    }
    stages.sort_ms = ms(t);
    let t = Instant::now();
    let mut pixels = Vec::with_capacity(n);
    for i in 0..n {
        let (x, y) = (
            tile.x0 + i as u32 % tile.width(),
            tile.y0 + i as u32 / tile.width(),
        );
        let slice = &keys[offsets[i] as usize..offsets[i + 1] as usize];
        let acc = resolve_sorted(slice, |k| {
            shade(prep, &prep.subs[(k & 0xffff_ffff) as usize], x, y, params)
        });
        pixels.push(finish(acc, opaque.base[i]));
    }
    stages.shade_ms = ms(t);
    Ok(TileOut {
        pixels,
        fragments: total as u64,
        bytes: need,
        layers: offsets.windows(2).map(|w| w[1] - w[0]).max().unwrap_or(0),
        left_out: 0,
        abuffer_stages: Some(stages),
        ..Default::default()
    })
}
