//! Hybrid transparency on the CPU (Maule et al., I3D 2013; the tail's
//! per-pixel logic is `composite::hybrid`). K exact layers by depth
//! peeling (`cpu::peel`'s passes, unchanged), then one more pass over the
//! fragments behind each pixel's K-th layer: each is shaded and summed
//! into the pixel's tail. Resolve: the peeled layers, then the tail as one
//! averaged layer, then the base. A tile whose peeling took every fragment
//! runs no tail pass. Each pixel's tailed fragments are counted in the
//! overflow map (`RenderStats::overflow`).
//!
//! Storage per pixel: peeling's (bound and nearest key, 16 bytes) and the
//! tail's sums of colour and opacity and its count (12 + 12 + 4); the count
//! is the overflow map.

use super::opaque::OpaqueTile;
use super::peel::peel_layers;
use super::setup::Prepared;
use super::shade::{depth_at, shade_by_triangle, ShadeParams};
use super::tiles::Tile;
use super::TileOut;
use crate::composite::hybrid::Tail;
use crate::composite::peel::is_candidate;
use crate::composite::{finish, under};
use crate::fragment::sort_key;
use crate::strategy::{Demand, Strategy};

/// Tail fragments gathered before they are shaded (8 bytes each).
const TAIL_BATCH: usize = 1 << 16;

/// Renders one tile with K exact layers and the tail behind them.
pub fn hybrid_tile(
    prep: &Prepared,
    tile: &Tile,
    list: &[u32],
    opaque: &OpaqueTile,
    params: ShadeParams,
    k: u32,
) -> TileOut {
    let n = tile.len();
    let mut p = peel_layers(prep, tile, list, opaque, params, Some(k));
    let mut tails = vec![Tail::default(); n];
    // Peeling tries one pass even with nothing to peel; an empty list runs none.
    let mut passes = if list.is_empty() { 0 } else { p.passes };
    if p.left_out > 0 {
        passes += 1;
        // The tail's fragments, gathered in raster order over the list and
        // shaded by triangle (`shade_by_triangle`), in runs of whole
        // triangles: each pixel's still reach its sums in list order, the
        // order the sums' rounding depends on.
        let mut todo: Vec<(u32, u32)> = Vec::new();
        let mut flush = |todo: &mut Vec<(u32, u32)>| {
            shade_by_triangle(prep, tile, todo, params, |_, i, f| tails[i].add(f));
            todo.clear();
        };
        // Only the triangles peeling's block cull kept (`Peeled::live`, in
        // list order) can have a fragment behind a pixel's K-th layer.
        for &s in &p.live {
            let sub = &prep.subs[s as usize];
            sub.tri
                .raster(tile.x0, tile.y0, tile.x1, tile.y1, |x, y, e| {
                    let i = tile.local(x, y);
                    let key = sort_key(depth_at(sub, e), s);
                    if is_candidate(key, p.bound[i], opaque.keys[i]) {
                        todo.push((s, i as u32));
                    }
                });
            if todo.len() >= TAIL_BATCH {
                flush(&mut todo);
            }
        }
        flush(&mut todo);
    }
    for (acc, tail) in p.acc.iter_mut().zip(&tails) {
        if let Some(f) = tail.fragment() {
            *acc = under(*acc, &f);
        }
    }
    let overflow_map: Vec<u32> = tails.iter().map(|t| t.count).collect();
    let tailed: u64 = overflow_map.iter().map(|&c| u64::from(c)).sum();
    debug_assert_eq!(
        tailed, p.left_out,
        "every fragment left by peeling is tailed"
    );
    TileOut {
        pixels: (0..n).map(|i| finish(p.acc[i], opaque.base[i])).collect(),
        fragments: p.fragments + tailed,
        bytes: Strategy::Hybrid { k }.cpu_bytes(&Demand {
            pixels: n as u64,
            ..Demand::default()
        }),
        layers: p.layers,
        passes,
        // Tailed, not dropped: every fragment reaches the image.
        left_out: 0,
        overflow_map,
        ..Default::default()
    }
}
