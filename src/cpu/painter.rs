//! The painters on the CPU: translucent screen triangles binned in the
//! painter's order (`composite::painter`) and over-blended one after the
//! other into the tile, after the opaque depth test. No per-pixel sort.
//!
//! Storage: the framebuffer's per-channel transmittance, 12 bytes per pixel.

use super::opaque::OpaqueTile;
use super::setup::Prepared;
use super::shade::ShadeParams;
use super::tiles::Tile;
use super::TileOut;
use crate::composite::operators::{finish_over, painter_start};
use crate::composite::over;
use crate::strategy::{Demand, Strategy};

/// Paints one tile; `list` is already in back-to-front order.
pub fn painter_tile(
    prep: &Prepared,
    tile: &Tile,
    list: &[u32],
    opaque: &OpaqueTile,
    params: ShadeParams,
) -> TileOut {
    let n = tile.len();
    let mut acc: Vec<_> = opaque.base.iter().map(|b| painter_start(*b)).collect();
    let mut fragments = 0u64;
    opaque.for_each_shaded_in_front(prep, tile, list, params, |i, _, f| {
        fragments += 1;
        acc[i] = over(f, acc[i]);
    });
    TileOut {
        pixels: (0..n)
            .map(|i| finish_over(acc[i], opaque.base[i][3]))
            .collect(),
        fragments,
        bytes: Strategy::PainterTriangle.cpu_bytes(&Demand {
            pixels: n as u64,
            ..Demand::default()
        }),
        layers: 0,
        left_out: 0,
        ..Default::default()
    }
}
