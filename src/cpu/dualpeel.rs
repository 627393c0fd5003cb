//! Dual depth peeling on the CPU (Bavoil & Myers 2008; the per-pixel step
//! is `composite::dualpeel`). Each pass re-rasterizes the tile's
//! translucent triangles once and keeps, per pixel, both the nearest and
//! the farthest remaining (depth, primitive id) key. The nearest is shaded
//! and composited under the front accumulator, the farthest over the back
//! accumulator (once, under the front, when they are the same fragment).
//! A tile stops when a pass leaves nothing: about half the passes of
//! `peel`, for the same shading work (every fragment is shaded once).
//! The final pixel is the front accumulator, then the back one, then the
//! base; it differs from peeling's only by the rounding of compositing the
//! back half over rather than under (see tests/dualhybrid.rs for the bound).
//!
//! Storage per pixel: the front and back bounds and the pass's nearest and
//! farthest keys (32 bytes), the back accumulator (colour and
//! transmittance, 24) and the layers peeled (4); the front accumulator is
//! peeling's, not counted there either (it becomes the frame).

use super::opaque::OpaqueTile;
use super::peel::{min_key, Blocks, Cull, NEAR_REFRESH};
use super::setup::Prepared;
use super::shade::{depth_at, shade_each_pixel_once, ShadeParams};
use super::spans::{for_each_span, wide};
use super::tiles::Tile;
use super::TileOut;
use crate::composite::dualpeel::{is_candidate, join, FIRST_BACK, FIRST_FRONT};
use crate::composite::peel::next_bound;
use crate::composite::{finish, over, under, Accum};
use crate::fragment::sort_key;
use crate::strategy::{Demand, Strategy};

/// Dual-peels one tile.
pub fn dualpeel_tile(
    prep: &Prepared,
    tile: &Tile,
    list: &[u32],
    opaque: &OpaqueTile,
    params: ShadeParams,
) -> TileOut {
    dualpeel_with(prep, tile, list, opaque, params, Cull::Proven)
}

/// [`dualpeel_tile`], culling as `cull` says.
pub(crate) fn dualpeel_with(
    prep: &Prepared,
    tile: &Tile,
    list: &[u32],
    opaque: &OpaqueTile,
    params: ShadeParams,
    cull: Cull,
) -> TileOut {
    let culls = cull == Cull::Proven;
    let n = tile.len();
    let mut front = vec![FIRST_FRONT; n];
    let mut back = vec![FIRST_BACK; n];
    let mut nearest = vec![u64::MAX; n];
    let mut farthest = vec![0u64; n];
    let mut front_acc = vec![Accum::CLEAR; n];
    let mut back_acc = vec![Accum::CLEAR; n];
    // Layers composited per pixel (the deepest is the frame's `layers`,
    // as peeling's and the A-buffer's).
    let mut depth = vec![0u32; n];
    let (mut fragments, mut passes) = (0u64, 0u32);
    // A pass's nearest and farthest fragments, one of each per pixel,
    // shaded (`shade_each_pixel_once`) into their accumulators.
    let mut near_todo: Vec<(u32, u32)> = Vec::new();
    let mut far_todo: Vec<(u32, u32)> = Vec::new();
    let id = |k: u64| (k & 0xffff_ffff) as u32;
    // A pixel is done once a pass finds no candidate there (its range no
    // longer changes).
    let mut done = vec![false; n];
    let mut blocks = Blocks::new(tile);
    let (mut near_max, mut far_min) = (blocks.empty_keys(), blocks.empty_keys());
    // The triangles from both ends of the order of least keys inwards: the
    // nearest and the farthest keys of a pass settle first, so that the
    // triangles in between can be passed over (`Blocks::between`).
    let mut live = list.to_vec();
    live.sort_by_cached_key(|&s| min_key(&prep.subs[s as usize]));
    let live_len = live.len();
    let mut live: Vec<u32> = (0..live_len)
        .map(|j| {
            if j % 2 == 0 {
                live[j / 2]
            } else {
                live[live_len - 1 - j / 2]
            }
        })
        .collect();
    // As peeling's: the first pass counts every candidate, a later pass's
    // are the ones not peeled yet.
    let mut total = 0u64;
    while !list.is_empty() {
        nearest.fill(u64::MAX);
        farthest.fill(0);
        near_max.fill(u64::MAX);
        far_min.fill(0);
        passes += 1;
        let first = passes == 1;
        let mut candidates = 0u64;
        let mut visited = 0u32;
        // Depth-bounds cull per block, as peeling's (`Blocks`): a pixel's
        // candidates lie in [front, min(back, opaque)), a range that only
        // shrinks, so a triangle outside it in every block it meets leaves
        // the list for good.
        if culls {
            blocks.refresh(tile, |i| {
                (!done[i]).then(|| (front[i], back[i].min(opaque.keys[i])))
            });
            live.retain(|&s| !blocks.culls(tile, &prep.subs[s as usize]));
        }
        // A triangle without a candidate in this pass has none later (the
        // range only shrinks); one whose keys all lie between every pixel's
        // nearest and farthest so far, in the blocks it meets, changes
        // neither this pass (the maxima and minima are refreshed now and
        // then: stale, they bound the true ones from the safe side).
        live.retain(|&s| {
            let sub = &prep.subs[s as usize];
            if culls && !first {
                visited += 1;
                if visited % NEAR_REFRESH == 0 {
                    blocks.maxima(tile, &nearest, &mut near_max);
                    blocks.minima(tile, &farthest, &mut far_min);
                }
                if blocks.between(tile, sub, &near_max, &far_min) {
                    return true;
                }
            }
            let before = candidates;
            if !wide(sub, tile.x0, tile.x1) {
                sub.tri
                    .raster(tile.x0, tile.y0, tile.x1, tile.y1, |x, y, e| {
                        let i = tile.local(x, y);
                        let k = sort_key(depth_at(sub, e), s);
                        if is_candidate(k, front[i], back[i], opaque.keys[i]) {
                            candidates += 1;
                            nearest[i] = nearest[i].min(k);
                            farthest[i] = farthest[i].max(k);
                        }
                    });
                return candidates > before || !culls;
            }
            for_each_span(sub, tile.x0, tile.y0, tile.x1, tile.y1, |x0, y, depths| {
                let r = tile.local(x0, y)..tile.local(x0, y) + depths.len();
                let pixels = front[r.clone()]
                    .iter()
                    .zip(&back[r.clone()])
                    .zip(&opaque.keys[r.clone()]);
                let out = nearest[r.clone()].iter_mut().zip(&mut farthest[r]);
                for ((&depth, (near, far)), ((&front, &back), &opaque)) in
                    depths.iter().zip(out).zip(pixels)
                {
                    // Without a branch (so that it vectorises): a key that
                    // is not a candidate leaves `nearest` and `farthest`
                    // as they are.
                    let k = sort_key(depth, s);
                    let c = is_candidate(k, front, back, opaque);
                    candidates += u64::from(c);
                    *near = (*near).min(if c { k } else { u64::MAX });
                    *far = (*far).max(if c { k } else { 0 });
                }
            });
            candidates > before || !culls
        });
        if first {
            total = candidates;
        }
        let candidates = if culls { total - fragments } else { candidates };
        let mut peeled = 0u64;
        for i in 0..n {
            let (near, far) = (nearest[i], farthest[i]);
            if near == u64::MAX {
                done[i] = true;
                continue;
            }
            peeled += 1;
            depth[i] += 1;
            front[i] = next_bound(near);
            near_todo.push((id(near), i as u32));
            if far != near {
                peeled += 1;
                depth[i] += 1;
                back[i] = far;
                far_todo.push((id(far), i as u32));
            }
        }
        shade_each_pixel_once(prep, tile, &mut near_todo, params, |_, i, f| {
            front_acc[i] = under(front_acc[i], f)
        });
        shade_each_pixel_once(prep, tile, &mut far_todo, params, |_, i, f| {
            back_acc[i] = over(f, back_acc[i])
        });
        near_todo.clear();
        far_todo.clear();
        if peeled == 0 {
            break;
        }
        fragments += peeled;
        // Every candidate is peeled in some pass: the loop ends when this
        // pass took the last ones (no pass is cut short, nothing is left out).
        if candidates == peeled {
            break;
        }
    }
    TileOut {
        pixels: (0..n)
            .map(|i| finish(join(front_acc[i], back_acc[i]), opaque.base[i]))
            .collect(),
        fragments,
        bytes: Strategy::DualPeel.cpu_bytes(&Demand {
            pixels: n as u64,
            ..Demand::default()
        }),
        layers: depth.iter().copied().max().unwrap_or(0),
        passes,
        left_out: 0,
        ..Default::default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cpu::peel::tests::{each_tile, CROWDED};

    #[test]
    fn the_culls_change_nothing_dual_peeling_gives() {
        for preset in CROWDED {
            each_tile(preset, 96, 80, |prep, tile, list, o, params| {
                let a = dualpeel_with(prep, tile, list, o, params, Cull::Proven);
                let b = dualpeel_with(prep, tile, list, o, params, Cull::Nothing);
                let bits = |t: &TileOut| -> Vec<[u32; 4]> {
                    t.pixels.iter().map(|p| p.map(f32::to_bits)).collect()
                };
                let what = format!("{preset} tile {}", tile.index);
                assert!(bits(&a) == bits(&b), "{what}: pixels");
                assert_eq!(
                    (a.fragments, a.layers, a.passes),
                    (b.fragments, b.layers, b.passes),
                    "{what}"
                );
            });
        }
    }
}
