//! Multi-layer alpha blending on the CPU (`composite::mlab`): the tile's
//! translucent screen triangles in primitive order (a rasterizer-ordered
//! view's order: the tile list is in primitive order, and a triangle gives
//! a pixel at most one fragment), each fragment in front of the opaque
//! surface shaded as it arrives and inserted into its pixel's K sorted
//! layers; an insertion that makes K + 1 layers merges the farthest two,
//! counted per pixel in the overflow map.
//!
//! Storage: K layers of [`BYTES_PER_LAYER`] and a layer count (4 bytes)
//! per pixel.

use super::opaque::OpaqueTile;
use super::setup::Prepared;
use super::shade::ShadeParams;
use super::tiles::Tile;
use super::TileOut;
use crate::composite::finish;
use crate::composite::mlab::{insert, resolve, Layer};
use crate::strategy::{Demand, Strategy};

/// Blends one tile with `k` layers per pixel.
pub fn mlab_tile(
    prep: &Prepared,
    tile: &Tile,
    list: &[u32],
    opaque: &OpaqueTile,
    params: ShadeParams,
    k: u32,
) -> TileOut {
    let n = tile.len();
    let k = k.max(1) as usize;
    let mut layers = vec![Layer::EMPTY; n * k];
    let mut len = vec![0u32; n];
    let mut merges = vec![0u32; n];
    let mut count = vec![0u32; n];
    let mut fragments = 0u64;
    opaque.for_each_shaded_in_front(prep, tile, list, params, |i, key, f| {
        fragments += 1;
        count[i] += 1;
        let mut l = len[i] as usize;
        if insert(&mut layers[i * k..(i + 1) * k], &mut l, Layer::of(key, f)) {
            merges[i] += 1;
        }
        len[i] = l as u32;
    });
    let pixels = (0..n)
        .map(|i| {
            let acc = resolve(&layers[i * k..i * k + len[i] as usize]);
            finish(acc, opaque.base[i])
        })
        .collect();
    TileOut {
        pixels,
        fragments,
        bytes: Strategy::Mlab { k: k as u32 }.cpu_bytes(&Demand {
            pixels: n as u64,
            tiles: 1,
            ..Demand::default()
        }),
        layers: count.iter().copied().max().unwrap_or(0).min(k as u32),
        left_out: 0,
        overflow_map: merges,
        passes: 1,
        ..Default::default()
    }
}
