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
//! A rasterization stands for up to [`DUAL_PASSES_PER_RASTER`] dual
//! passes: each pixel keeps its nearest candidates in ascending slots and
//! its farthest in descending ones, and its count of candidates left (from
//! the first pass, which visits every triangle), and the passes are
//! composited one after the other as the one-pass-per-rasterization
//! algorithm would peel them. The result and the counts (`passes` are
//! dual passes) are that algorithm's bit for bit (the unit test below, on
//! every tile of six crowded scenes).
//!
//! Storage per pixel ([`CPU_BYTES_PER_PIXEL`]): the front and back bounds
//! (16 bytes), the pass's nearest and farthest slots and the last of each
//! (8 each), the candidates left and their count at the pass's start (8),
//! the back accumulator (colour and transmittance, 24) and the layers
//! peeled (4); the front accumulator is peeling's, not counted there
//! either (it becomes the frame).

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

/// Dual passes one rasterization of a tile stands for (8 layers, as
/// `peel::LAYERS_PER_PASS`): a GPU runs one per rasterization.
pub const DUAL_PASSES_PER_RASTER: usize = 4;

/// [`dualpeel_tile`]'s storage per pixel, bytes (see the module's text).
pub const CPU_BYTES_PER_PIXEL: u64 = 16 + 8 * (2 * DUAL_PASSES_PER_RASTER as u64 + 2) + 8 + 24 + 4;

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
    match cull {
        Cull::Proven => {
            dualpeel_slots::<DUAL_PASSES_PER_RASTER>(prep, tile, list, opaque, params, true)
        }
        // The plain algorithm: one dual pass per rasterization.
        Cull::Nothing => dualpeel_slots::<1>(prep, tile, list, opaque, params, false),
    }
}

/// Dual peeling with `K` dual passes per rasterization (a constant, so
/// that the slots' insertion chains unroll), culling where `culls`.
fn dualpeel_slots<const K: usize>(
    prep: &Prepared,
    tile: &Tile,
    list: &[u32],
    opaque: &OpaqueTile,
    params: ShadeParams,
    culls: bool,
) -> TileOut {
    let n = tile.len();
    let mut front = vec![FIRST_FRONT; n];
    let mut back = vec![FIRST_BACK; n];
    // Per pixel, `K` slots each: the pass's nearest candidates so far in
    // ascending order (`u64::MAX` where fewer) and its farthest in
    // descending order (0 where fewer; which slots hold a key is known
    // from `remaining`, as a key may be 0).
    let mut nearest = vec![[u64::MAX; K]; n];
    let mut farthest = vec![[0u64; K]; n];
    // Per pixel, the last slot of each (for `Blocks::maxima`/`minima`).
    let (mut near_last, mut far_last) = (vec![u64::MAX; n], vec![0u64; n]);
    // Per pixel, its candidates not peeled yet: all of them counted in the
    // first pass (which visits every triangle with one), then less what
    // each pass peels.
    let mut remaining = vec![0u32; n];
    let mut left_before = vec![0u32; n];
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
    // A pixel is done once it has no candidate left (its range no longer
    // changes).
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
    // Inserts `k` into ascending slots (the largest falls out) and into
    // descending ones (the smallest falls out): chains of min and max,
    // without a branch.
    let insert_near = |slots: &mut [u64; K], k: u64| {
        let mut v = k;
        for s in slots.iter_mut() {
            let lo = (*s).min(v);
            v = (*s).max(v);
            *s = lo;
        }
    };
    let insert_far = |slots: &mut [u64; K], k: u64| {
        let mut v = k;
        for s in slots.iter_mut() {
            let hi = (*s).max(v);
            v = (*s).min(v);
            *s = hi;
        }
    };
    // As peeling's: the first pass counts every candidate, a later pass's
    // are the ones not peeled yet.
    let mut total = 0u64;
    while !list.is_empty() {
        nearest.fill([u64::MAX; K]);
        farthest.fill([0; K]);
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
        // last nearest and last farthest slot so far, in the blocks it
        // meets, changes neither list this pass (the maxima and minima are
        // refreshed now and then: stale, they bound the true ones from the
        // safe side). Its candidates are not counted then, which is why
        // the counts per pixel come from the first pass alone.
        live.retain(|&s| {
            let sub = &prep.subs[s as usize];
            if culls && !first {
                visited += 1;
                if visited % NEAR_REFRESH == 0 {
                    for i in 0..n {
                        near_last[i] = nearest[i][K - 1];
                        far_last[i] = farthest[i][K - 1];
                    }
                    blocks.maxima(tile, &near_last, &mut near_max);
                    blocks.minima(tile, &far_last, &mut far_min);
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
                            if first {
                                remaining[i] += 1;
                            }
                            insert_near(&mut nearest[i], k);
                            insert_far(&mut farthest[i], k);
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
                let out = nearest[r.clone()]
                    .iter_mut()
                    .zip(&mut farthest[r.clone()])
                    .zip(&mut remaining[r]);
                for ((&depth, ((near, far), left)), ((&front, &back), &opaque)) in
                    depths.iter().zip(out).zip(pixels)
                {
                    // Without a branch: a key that is not a candidate
                    // leaves the slots as they are.
                    let k = sort_key(depth, s);
                    let c = is_candidate(k, front, back, opaque);
                    candidates += u64::from(c);
                    *left += u32::from(c && first);
                    insert_near(near, if c { k } else { u64::MAX });
                    insert_far(far, if c { k } else { 0 });
                }
            });
            candidates > before || !culls
        });
        if first {
            total = candidates;
        }
        let candidates = if culls { total - fragments } else { candidates };
        // Each pixel's slots stand for up to `per` dual passes: pass `r`
        // takes the r-th nearest, and the r-th farthest where at least two
        // candidates are left then (one left is both). They are composited
        // pass by pass, each pass's fragments shaded by triangle.
        let mut peeled = 0u64;
        let mut rounds = 0usize;
        for i in 0..n {
            let left = remaining[i] as usize;
            left_before[i] = remaining[i];
            let r = left.div_ceil(2).min(K);
            rounds = rounds.max(r);
            if r == 0 {
                done[i] = true;
                continue;
            }
            let taken = (2 * r).min(left);
            front[i] = next_bound(nearest[i][r - 1]);
            if taken > r {
                back[i] = farthest[i][taken - r - 1];
            }
            remaining[i] -= taken as u32;
            depth[i] += taken as u32;
            peeled += taken as u64;
            done[i] = remaining[i] == 0;
        }
        for round in 0..rounds {
            for i in 0..n {
                // Candidates left at pass `round` of those this one stands
                // for.
                let left = (left_before[i] as usize).saturating_sub(2 * round);
                if left == 0 {
                    continue;
                }
                near_todo.push((id(nearest[i][round]), i as u32));
                if left >= 2 {
                    far_todo.push((id(farthest[i][round]), i as u32));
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
        }
        if peeled == 0 {
            break;
        }
        // The dual passes this one stands for.
        passes += rounds as u32 - 1;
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
    use crate::cpu::peel::tests::{candidates_sorted, each_tile, fragment_of, CROWDED};

    /// Dual peeling is the sorted candidates split in two: the nearer half
    /// (the middle one with it) composited front to back under the front
    /// accumulator, the farther half back to front over the back one.
    /// Against that brute force (not against the plain path, which shares
    /// the pass loop), every tile of six crowded scenes.
    #[test]
    fn dual_peeling_is_the_sorted_candidates_from_both_ends() {
        let deep = dual_against_sorted(&CROWDED, 96, 80);
        // Not vacuous: tiles deeper than one rasterization's passes (9 of
        // the 24 tiles of 64x64 pixels when written).
        assert!(deep > 4, "{deep}");
    }

    /// As above, on scenes whose triangles cross in depth (hair's strands,
    /// a thousand smoke particles) in tiles with hundreds of them, and on
    /// small triangles over deep pixels: a
    /// triangle's least key then says little of its key at a given pixel,
    /// so pixels' nearest and farthest slots fill in no particular order
    /// and the `between` cull, refreshed every `NEAR_REFRESH` triangles,
    /// must test against the last slot in use.
    #[test]
    fn dual_peeling_of_crossing_geometry_is_the_sorted_candidates() {
        let deep = dual_against_sorted(&["hair", "smoke:particles=1000"], 128, 96);
        // 7 of 8 tiles when written.
        assert!(deep > 4, "{deep}");
        // Small triangles (under `spans::WIDE` columns: the per-pixel
        // path) over pixels deeper than one rasterization's 8 layers: a
        // 6x6x6 grid of spheres, 12 layers deep (`deep` counts the tiles
        // with such pixels).
        let deep = dual_against_sorted(&["spheres:count=216,segments=16"], 160, 128);
        assert!(deep > 2, "{deep}");
    }

    /// Checks every tile of each preset at `w x h` against the sorted
    /// candidates, split in halves; returns the tiles deeper than one
    /// rasterization's passes.
    fn dual_against_sorted(presets: &[&str], w: u32, h: u32) -> usize {
        let mut deep = 0;
        for &preset in presets {
            each_tile(preset, w, h, |prep, tile, list, o, params| {
                if list.is_empty() {
                    return;
                }
                let keys = candidates_sorted(prep, tile, list, o);
                let t = dualpeel_tile(prep, tile, list, o, params);
                let (mut fragments, mut layers, mut passes) = (0u64, 0u32, 1u32);
                for (i, k) in keys.iter().enumerate() {
                    let h = k.len().div_ceil(2);
                    let f = |key: u64| fragment_of(prep, tile, i, key, params);
                    let front = k[..h]
                        .iter()
                        .fold(Accum::CLEAR, |a, &key| under(a, &f(key)));
                    let back = k[h..]
                        .iter()
                        .rev()
                        .fold(Accum::CLEAR, |a, &key| over(&f(key), a));
                    let want = finish(join(front, back), o.base[i]);
                    assert_eq!(
                        t.pixels[i].map(f32::to_bits),
                        want.map(f32::to_bits),
                        "{preset} tile {} pixel {i}: {} candidates",
                        tile.index,
                        k.len()
                    );
                    fragments += k.len() as u64;
                    layers = layers.max(k.len() as u32);
                    passes = passes.max(h as u32);
                }
                deep += usize::from(layers > 2 * DUAL_PASSES_PER_RASTER as u32);
                assert_eq!(
                    (t.fragments, t.layers, t.passes),
                    (fragments, layers, passes),
                    "{preset} tile {}",
                    tile.index
                );
            });
        }
        deep
    }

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
