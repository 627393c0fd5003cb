//! Depth peeling on the CPU. Each pass re-rasterizes the tile's translucent
//! triangles and keeps, per pixel, the nearest fragment at or above the
//! pixel's bound (`composite::peel`): a (depth, primitive id) key, so
//! coplanar layers are peeled one by one. The peeled fragment is shaded and
//! composited front to back with the under operator. A tile stops when a
//! pass peels nothing, or after `max_layers` passes; what is left then is
//! counted in `left_out`.
//!
//! A rasterization takes up to [`LAYERS_PER_PASS`] layers at once: each
//! pixel keeps its nearest candidates above the bound in ascending order,
//! and they are composited one layer after the other, as the one-layer
//! passes of the algorithm would peel them. The result is that algorithm's
//! bit for bit, and so are the counts (`passes` are its passes, one layer
//! each): a unit test holds the two to each other on every tile of six
//! crowded scenes, with and without a layer limit.
//!
//! Storage per pixel ([`CPU_BYTES_PER_PIXEL`]): the bound, the pass's
//! nearest keys and the last of them in use (8 bytes each).

use super::opaque::OpaqueTile;
use super::setup::{Prepared, SubTri};
use super::shade::{depth_at, shade_each_pixel_once, ShadeParams};
use super::spans::{for_each_span, wide};
use super::tiles::Tile;
use super::TileOut;
use crate::composite::peel::{is_candidate, next_bound, FIRST_BOUND};
use crate::composite::{finish, under, Accum};
use crate::fragment::sort_key;
use crate::strategy::{Demand, Strategy};

/// Layers one rasterization of a tile takes. A GPU peels one per pass
/// (its fragment stage has one nearest key per pixel); the CPU keeps this
/// many per pixel and rasterizes the tile's live triangles an eighth as
/// often (`spheres64.gltf`, depth complexity 18: 3 rasterizations for 18
/// passes). Against 4, 8 measured 1.01x to 1.19x faster on
/// `spheres64.gltf` and lit `spheres`, 1.1x on `stack` (6 layers, one
/// rasterization instead of two).
pub const LAYERS_PER_PASS: usize = 8;

/// [`peel_tile`]'s storage per pixel, bytes: the bound, the pass's
/// [`LAYERS_PER_PASS`] nearest keys and the last of them in use.
pub const CPU_BYTES_PER_PIXEL: u64 = 8 * (LAYERS_PER_PASS as u64 + 2);

/// Peels one tile.
pub fn peel_tile(
    prep: &Prepared,
    tile: &Tile,
    list: &[u32],
    opaque: &OpaqueTile,
    params: ShadeParams,
    max_layers: Option<u32>,
) -> TileOut {
    let n = tile.len();
    let p = peel_layers(prep, tile, list, opaque, params, max_layers);
    TileOut {
        pixels: (0..n).map(|i| finish(p.acc[i], opaque.base[i])).collect(),
        fragments: p.fragments + p.left_out,
        bytes: Strategy::Peel { max_layers: None }.cpu_bytes(&Demand {
            pixels: n as u64,
            ..Demand::default()
        }),
        layers: p.layers,
        left_out: p.left_out,
        passes: if list.is_empty() { 0 } else { p.passes },
        ..Default::default()
    }
}

/// A tile after its peeling passes (what `hybrid:K` continues from).
pub struct Peeled {
    /// Per pixel, the bound past the last peeled key.
    pub bound: Vec<u64>,
    /// Per pixel, the peeled layers composited front to back.
    pub acc: Vec<Accum>,
    /// Fragments peeled.
    pub fragments: u64,
    /// Passes that peeled something.
    pub layers: u32,
    /// Candidates left after the last pass.
    pub left_out: u64,
    /// Passes of one-layer peeling, as a GPU runs them (a last pass that
    /// peels nothing included): the CPU rasterizes `LAYERS_PER_PASS`
    /// layers at a time, fewer times.
    pub passes: u32,
    /// The triangles of the tile's list that can still give a pixel a
    /// candidate, in list order (the rest culled by `Blocks`).
    pub live: Vec<u32>,
}

/// Peels up to `max_layers` layers of one tile (until done with `None`).
///
/// Each pass visits fewer triangles than the last, exactly (every cull
/// below is proven, so each pass finds the nearest candidates, and counts
/// the candidates, that a pass over the whole list would): a triangle leaves
/// the tile's list once it can give no pixel a candidate again (`Blocks`,
/// and a pass in which it had none), and within a pass, visited in order of
/// their least key, a triangle behind every pixel's nearest candidate so
/// far in the blocks it meets is passed over (`behind`).
pub fn peel_layers(
    prep: &Prepared,
    tile: &Tile,
    list: &[u32],
    opaque: &OpaqueTile,
    params: ShadeParams,
    max_layers: Option<u32>,
) -> Peeled {
    peel_passes(prep, tile, list, opaque, params, max_layers, Cull::Proven)
}

/// Whether peeling passes skip what they prove irrelevant and take
/// [`LAYERS_PER_PASS`] layers per rasterization, or rasterize the whole
/// list for every layer (the plain algorithm: what the tests hold the
/// culls and the layers at once to, bit for bit).
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub(crate) enum Cull {
    /// Every cull of `peel_layers` and `dualpeel_tile` (and, for
    /// peeling, `LAYERS_PER_PASS` layers per rasterization).
    Proven,
    /// None.
    #[cfg_attr(not(test), allow(dead_code))]
    Nothing,
}

/// [`peel_layers`], culling as `cull` says.
pub(crate) fn peel_passes(
    prep: &Prepared,
    tile: &Tile,
    list: &[u32],
    opaque: &OpaqueTile,
    params: ShadeParams,
    max_layers: Option<u32>,
    cull: Cull,
) -> Peeled {
    match cull {
        Cull::Proven => {
            peel_slots::<LAYERS_PER_PASS>(prep, tile, list, opaque, params, max_layers, true)
        }
        // The plain algorithm: one layer per rasterization.
        Cull::Nothing => peel_slots::<1>(prep, tile, list, opaque, params, max_layers, false),
    }
}

/// Peeling with `K` slots per pixel (a constant, so that the insertion
/// chain unrolls), culling where `culls`. Every candidate goes into the
/// `K` slots; a pass limited by `max_layers` to `take < K` layers peels
/// the first `take` (the nearest) and tests the cull against slot
/// `take - 1`.
fn peel_slots<const K: usize>(
    prep: &Prepared,
    tile: &Tile,
    list: &[u32],
    opaque: &OpaqueTile,
    params: ShadeParams,
    max_layers: Option<u32>,
    culls: bool,
) -> Peeled {
    let n = tile.len();
    let mut passes = 0u32;
    let mut bound = vec![FIRST_BOUND; n];
    // Per pixel, `K` slots: the pass's nearest candidates so far in
    // ascending order, `u64::MAX` where there are fewer.
    let mut nearest = vec![[u64::MAX; K]; n];
    // Per pixel, its last slot in use this pass (for `Blocks::maxima`).
    let mut last = vec![u64::MAX; n];
    let mut acc = vec![Accum::CLEAR; n];
    // A pixel is done once a pass finds fewer candidates there than it
    // could take: its bound then passes its last candidate, so no later
    // pass can find one.
    let mut done = vec![false; n];
    let mut blocks = Blocks::new(tile);
    let mut near_max = blocks.empty_keys();
    // Positions in `list`, in order of the triangles' least keys.
    let mut live: Vec<u32> = (0..list.len() as u32).collect();
    live.sort_by_cached_key(|&p| min_key(&prep.subs[list[p as usize] as usize]));
    let mut todo: Vec<(u32, u32)> = Vec::new();
    let mut fragments = 0u64;
    let mut layers = 0u32;
    let mut left_out = 0u64;
    // The first pass's candidates: every fragment in front of the opaque
    // surface. Those of a later pass are the ones not peeled yet (a pixel's
    // peeled keys are exactly its candidates below its bound), so only the
    // first pass must visit every triangle to count them.
    let mut total = 0u64;
    loop {
        // Depth-bounds cull (as GPUs' hierarchical z), per block of the
        // tile: a triangle entirely in front of every live pixel's bound, or
        // at or behind every live pixel's opaque key, in each block its
        // bounding box meets has no candidate in this pass nor in any later
        // one (bounds only rise), and leaves the list.
        if culls {
            blocks.refresh(tile, |i| (!done[i]).then(|| (bound[i], opaque.keys[i])));
            live.retain(|&p| !blocks.culls(tile, &prep.subs[list[p as usize] as usize]));
        }
        // The layers this pass may take: at most what `max_layers` leaves.
        let take = match max_layers {
            Some(k) if layers >= k => break,
            Some(k) => K.min((k - layers) as usize),
            None => K,
        };
        nearest.fill([u64::MAX; K]);
        near_max.fill(u64::MAX);
        passes += 1;
        let first = passes == 1;
        let mut candidates = 0u64;
        let mut visited = 0u32;
        // Inserts candidate `k` into pixel `i`'s ascending slots, the last
        // falling out: a chain of min and max, without a branch (with `per`
        // = 1, the minimum).
        let insert = |slots: &mut [u64; K], k: u64| {
            let mut v = k;
            for s in slots.iter_mut() {
                let lo = (*s).min(v);
                v = (*s).max(v);
                *s = lo;
            }
        };
        // A triangle without a candidate in this pass has none in a later
        // one either (a key below a pixel's bound stays below it, one at or
        // behind the opaque key stays there): it leaves the list too.
        live.retain(|&p| {
            let s = list[p as usize];
            let sub = &prep.subs[s as usize];
            if culls && !first {
                // `near_max` is refreshed now and then: between refreshes
                // it is stale, an upper bound of the last slots in use (they
                // only fall), which keeps the test sound: a triangle behind
                // it can displace no slot.
                visited += 1;
                if visited % NEAR_REFRESH == 0 {
                    for (l, slots) in last.iter_mut().zip(&nearest) {
                        *l = slots[take - 1];
                    }
                    blocks.maxima(tile, &last, &mut near_max);
                }
                if blocks.behind(tile, sub, &near_max) {
                    return true;
                }
            }
            let before = candidates;
            if !wide(sub, tile.x0, tile.x1) {
                sub.tri
                    .raster(tile.x0, tile.y0, tile.x1, tile.y1, |x, y, e| {
                        let i = tile.local(x, y);
                        let k = sort_key(depth_at(sub, e), s);
                        if is_candidate(k, bound[i], opaque.keys[i]) {
                            candidates += 1;
                            insert(&mut nearest[i], k);
                        }
                    });
                return candidates > before || !culls;
            }
            for_each_span(sub, tile.x0, tile.y0, tile.x1, tile.y1, |x0, y, depths| {
                let start = tile.local(x0, y);
                let end = start + depths.len();
                let near = &mut nearest[start..end];
                let pixels = bound[start..end].iter().zip(&opaque.keys[start..end]);
                for ((&depth, slots), (&bound, &opaque)) in depths.iter().zip(near).zip(pixels) {
                    // Without a branch (so that it vectorises): a key that
                    // is not a candidate leaves the slots as they are.
                    let k = sort_key(depth, s);
                    let c = is_candidate(k, bound, opaque);
                    candidates += u64::from(c);
                    insert(slots, if c { k } else { u64::MAX });
                }
            });
            candidates > before || !culls
        });
        if first {
            total = candidates;
        }
        // (Without culls every triangle was visited: count them as counted.)
        let candidates = if culls { total - fragments } else { candidates };
        // Each pixel's slots in use, in order: the layers one-layer passes
        // would peel there one after the other, composited in that order
        // (one round a layer, each round's fragments shaded by triangle).
        let mut peeled = 0u64;
        let mut deepest = 0usize;
        for i in 0..n {
            let slots = &nearest[i][..take];
            let c = slots.iter().take_while(|&&k| k != u64::MAX).count();
            if c < take {
                done[i] = true;
            }
            if c > 0 {
                bound[i] = next_bound(slots[c - 1]);
            }
            peeled += c as u64;
            deepest = deepest.max(c);
        }
        for round in 0..deepest {
            for (i, slots) in nearest.iter().enumerate() {
                let k = slots[round];
                if k != u64::MAX && !acc[i].is_opaque() {
                    todo.push(((k & 0xffff_ffff) as u32, i as u32));
                }
            }
            shade_each_pixel_once(prep, tile, &mut todo, params, |_, i, f| {
                acc[i] = under(acc[i], f)
            });
            todo.clear();
        }
        if peeled == 0 {
            break;
        }
        // The one-layer passes this one stands for (the last of them peels
        // at every pixel that still had a candidate).
        passes += deepest as u32 - 1;
        fragments += peeled;
        layers += deepest as u32;
        left_out = candidates - peeled;
        if left_out == 0 {
            break;
        }
    }
    live.sort_unstable();
    Peeled {
        bound,
        acc,
        fragments,
        layers,
        left_out,
        passes,
        live: live.iter().map(|&p| list[p as usize]).collect(),
    }
}

/// Triangles a pass visits between refreshes of its per-block nearest
/// maxima (`Blocks::maxima`, a scan of the tile).
pub(crate) const NEAR_REFRESH: u32 = 128;

/// Side of the square blocks [`Blocks`] keeps depth bounds for, in pixels.
const BLOCK: u32 = 8;

/// Per block of a tile, the range of keys that can still be a candidate
/// somewhere in it: `lo`, the least front bound of its live pixels, and
/// `hi`, the greatest back limit (the opaque key, or for dual peeling the
/// back bound when nearer). A block without a live pixel has the empty
/// range `lo = u64::MAX`, `hi = 0`.
pub(crate) struct Blocks {
    cols: u32,
    lo: Vec<u64>,
    hi: Vec<u64>,
}

impl Blocks {
    /// Blocks covering `tile`, every one empty until [`Blocks::refresh`].
    pub(crate) fn new(tile: &Tile) -> Blocks {
        let cols = tile.width().div_ceil(BLOCK);
        let count = (cols * tile.height().div_ceil(BLOCK)) as usize;
        Blocks {
            cols,
            lo: vec![u64::MAX; count],
            hi: vec![0; count],
        }
    }

    /// Recomputes every block from its pixels: `range(i)` is pixel `i`'s
    /// candidate range `[lo, hi)`, or `None` for a pixel with no candidate
    /// left.
    pub(crate) fn refresh(&mut self, tile: &Tile, range: impl Fn(usize) -> Option<(u64, u64)>) {
        self.lo.fill(u64::MAX);
        self.hi.fill(0);
        let w = tile.width();
        for ly in 0..tile.height() {
            let row = (ly / BLOCK * self.cols) as usize;
            for lx in 0..w {
                if let Some((lo, hi)) = range((ly * w + lx) as usize) {
                    let b = row + (lx / BLOCK) as usize;
                    self.lo[b] = self.lo[b].min(lo);
                    self.hi[b] = self.hi[b].max(hi);
                }
            }
        }
    }

    /// A key per block (for [`Blocks::maxima`] and [`Blocks::minima`]).
    pub(crate) fn empty_keys(&self) -> Vec<u64> {
        vec![0; self.lo.len()]
    }

    /// Per block, the least of `keys` (per pixel of `tile`) over its
    /// pixels, into `out`.
    pub(crate) fn minima(&self, tile: &Tile, keys: &[u64], out: &mut [u64]) {
        self.fold(tile, keys, out, u64::MAX, u64::min);
    }

    /// Per block, the greatest of `keys` (per pixel of `tile`) over its
    /// pixels, into `out`.
    pub(crate) fn maxima(&self, tile: &Tile, keys: &[u64], out: &mut [u64]) {
        self.fold(tile, keys, out, 0, u64::max);
    }

    /// Per block, `keys` over its pixels folded by `op` from `init`.
    fn fold(&self, tile: &Tile, keys: &[u64], out: &mut [u64], init: u64, op: fn(u64, u64) -> u64) {
        out.fill(init);
        let w = tile.width() as usize;
        for (ly, row) in keys.chunks_exact(w).enumerate() {
            let first = ly / BLOCK as usize * self.cols as usize;
            for (c, run) in row.chunks(BLOCK as usize).enumerate() {
                out[first + c] = run.iter().copied().fold(out[first + c], op);
            }
        }
    }

    /// Whether `test(b)` holds for every block `b` that `sub`'s bounding
    /// box meets in `tile` (true when it meets none).
    fn every_block(&self, tile: &Tile, sub: &SubTri, test: impl Fn(usize) -> bool) -> bool {
        let t = &sub.tri;
        let (x0, x1) = (t.x0.max(tile.x0), t.x1.min(tile.x1));
        let (y0, y1) = (t.y0.max(tile.y0), t.y1.min(tile.y1));
        if x0 > x1 || y0 > y1 {
            return true;
        }
        for by in (y0 - tile.y0) / BLOCK..=(y1 - tile.y0) / BLOCK {
            let row = by * self.cols;
            for bx in (x0 - tile.x0) / BLOCK..=(x1 - tile.x0) / BLOCK {
                if !test((row + bx) as usize) {
                    return false;
                }
            }
        }
        true
    }

    /// Whether `sub`'s keys lie strictly between `near[b]` and `far[b]` in
    /// every block `b` its bounding box meets (`near` an upper bound of a
    /// pass's nearest keys, `far` a lower bound of its farthest): then it
    /// can lower no pixel's nearest key and raise no farthest.
    pub(crate) fn between(&self, tile: &Tile, sub: &SubTri, near: &[u64], far: &[u64]) -> bool {
        let (kmin, kmax) = (min_key(sub), max_key(sub));
        self.every_block(tile, sub, |b| kmin > near[b] && kmax < far[b])
    }

    /// Whether `sub`'s least key lies behind `near[b]` in every block `b`
    /// its bounding box meets (`near` an upper bound of a pass's nearest
    /// keys): then it cannot lower any pixel's nearest key.
    pub(crate) fn behind(&self, tile: &Tile, sub: &SubTri, near: &[u64]) -> bool {
        let kmin = min_key(sub);
        self.every_block(tile, sub, |b| kmin > near[b])
    }

    /// Whether no pixel of `tile` can take a candidate from `sub`: in every
    /// block its bounding box meets, its keys lie outside the block's range.
    pub(crate) fn culls(&self, tile: &Tile, sub: &SubTri) -> bool {
        let (kmin, kmax) = (min_key(sub), max_key(sub));
        self.every_block(tile, sub, |b| kmax < self.lo[b] || kmin >= self.hi[b])
    }
}

/// An upper bound of the keys a screen triangle can produce: its largest
/// vertex depth plus 8 ulps, with the largest id. The interpolated depth
/// (`depth_at`) is a dot product of three non-negative f32 weights (each
/// rounded from f64 weights that sum to 1) with the vertex depths: its
/// relative error is below 4 * 2^-24, under 4 ulps of the largest depth.
#[inline]
pub(crate) fn max_key(sub: &SubTri) -> u64 {
    let z = sub.z[0].max(sub.z[1]).max(sub.z[2]);
    sort_key(f32::from_bits(z.to_bits() + 8), u32::MAX)
}

/// A lower bound of the keys a screen triangle can produce: its least
/// vertex depth less 16 ulps (the error bound of [`max_key`] below it, 7 *
/// 2^-24 relative, is under 7 ulps of the least depth, or 14 of the binade
/// below), with id 0; 0 for a depth at or below 0 (`depth_at` clamps there).
#[inline]
pub(crate) fn min_key(sub: &SubTri) -> u64 {
    let z = sub.z[0].min(sub.z[1]).min(sub.z[2]);
    if z.is_nan() || z <= 0.0 {
        return 0;
    }
    sort_key(f32::from_bits(z.to_bits().saturating_sub(16)), 0)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::cpu::raster::{snap, ScreenTri};
    use glam::Vec3;

    /// A small xorshift: the cases are reproducible without a seed file.
    struct Rng(u64);
    impl Rng {
        fn next(&mut self) -> u64 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            self.0
        }
        fn unit(&mut self) -> f32 {
            (self.next() >> 40) as f32 / (1u64 << 24) as f32
        }
        fn below(&mut self, n: u32) -> u32 {
            (self.next() % u64::from(n)) as u32
        }
    }

    const SIZE: u32 = 48;

    /// Vertex depths of the kinds that stress the bounds: anywhere in [0,
    /// 1], equal (a flat triangle, where the bounds are tightest), a few
    /// ulps either side of a binade edge (0.5), tiny, and 0 or 1 exactly.
    fn depths(r: &mut Rng) -> [f32; 3] {
        let near_half = |r: &mut Rng| f32::from_bits(0.5f32.to_bits() - 8 + r.below(16));
        match r.below(6) {
            0 => [r.unit(), r.unit(), r.unit()],
            1 => [r.unit(); 3].map(|z| z.max(1e-3)),
            2 => [near_half(r), near_half(r), near_half(r)],
            3 => [1e-30, 1e-20, 1e-10].map(|z| z * (1.0 + r.unit())),
            4 => [0.0, 1.0, r.unit()],
            _ => [f32::from_bits(1.0f32.to_bits() - r.below(4)); 3],
        }
    }

    /// A random screen triangle over a `SIZE` square viewport, a little
    /// beyond it at times, or `None` when degenerate.
    fn triangle(r: &mut Rng) -> Option<SubTri> {
        let scale = if r.below(2) == 0 {
            12.0
        } else {
            SIZE as f32 + 8.0
        };
        let (cx, cy) = (r.unit() * SIZE as f32, r.unit() * SIZE as f32);
        let p = [(); 3].map(|_| (cx + (r.unit() - 0.5) * scale, cy + (r.unit() - 0.5) * scale));
        let (tri, _, _) = ScreenTri::new(p.map(|v| snap(v.0)), p.map(|v| snap(v.1)), SIZE, SIZE)?;
        Some(SubTri {
            tri,
            prim: 7,
            z: depths(r),
            inv_w: [1.0; 3],
            lambda: [Vec3::X, Vec3::Y, Vec3::Z],
        })
    }

    /// Calls `f` with every tile of `preset` at `w x h`, its translucent
    /// list and its opaque tile, as the CPU driver would.
    pub(crate) fn each_tile(
        preset: &str,
        w: u32,
        h: u32,
        f: impl FnMut(&Prepared, &Tile, &[u32], &OpaqueTile, ShadeParams),
    ) {
        each_tile_with_alpha(preset, None, w, h, f)
    }

    /// [`each_tile`] of `preset` with every material's alpha forced to
    /// `alpha` where it is given (`scene::load_with_alpha`).
    pub(crate) fn each_tile_with_alpha(
        preset: &str,
        alpha: Option<f32>,
        w: u32,
        h: u32,
        mut f: impl FnMut(&Prepared, &Tile, &[u32], &OpaqueTile, ShadeParams),
    ) {
        use crate::cpu::{opaque::opaque_tile, tiles};
        let scene = crate::scene::load_with_alpha(preset, alpha).unwrap();
        let prep = Prepared::new(&scene, w, h, None);
        let params = ShadeParams {
            opacity: crate::OpacityModel::Exact,
            grazing: false,
        };
        let (tiles_x, grid) = tiles::grid(w, h);
        let [opaque, translucent] = tiles::bin_opaque_translucent(&prep, tiles_x, grid.len());
        for t in &grid {
            let o = opaque_tile(&prep, t, &opaque[t.index], params, [0.1, 0.2, 0.3, 1.0]);
            f(&prep, t, &translucent[t.index], &o, params);
        }
    }

    /// Per pixel of `tile`, the keys of every fragment of `list` in front
    /// of the opaque surface, ascending: what peeling must peel, found by
    /// brute force (every triangle rasterized, nothing culled).
    pub(crate) fn candidates_sorted(
        prep: &Prepared,
        tile: &Tile,
        list: &[u32],
        opaque: &OpaqueTile,
    ) -> Vec<Vec<u64>> {
        let mut keys = vec![Vec::new(); tile.len()];
        opaque.for_each_in_front(prep, tile, list, |i, _, _, _, k| keys[i].push(k));
        for k in &mut keys {
            k.sort_unstable();
        }
        keys
    }

    /// The fragment of key `k` at tile-local pixel `i`, shaded one at a
    /// time (`shade`, which the batched paths equal bit for bit).
    pub(crate) fn fragment_of(
        prep: &Prepared,
        tile: &Tile,
        i: usize,
        k: u64,
        params: ShadeParams,
    ) -> crate::fragment::Fragment {
        let w = tile.width() as usize;
        let sub = &prep.subs[(k & 0xffff_ffff) as usize];
        let (x, y) = (tile.x0 + (i % w) as u32, tile.y0 + (i / w) as u32);
        crate::cpu::shade::shade(prep, sub, x, y, params)
    }

    /// Peeling is the sorted candidates composited front to back, the
    /// first `max_layers` of each pixel: against that brute force (not
    /// against the plain path, which shares the pass loop), every tile of
    /// six crowded scenes, unlimited and with limits that cut a
    /// rasterization's 8 layers short or leave some over.
    #[test]
    fn peeling_is_the_sorted_candidates_front_to_back() {
        let mut cut = 0;
        for preset in CROWDED {
            each_tile(preset, 96, 80, |prep, tile, list, o, params| {
                if list.is_empty() {
                    return;
                }
                let keys = candidates_sorted(prep, tile, list, o);
                for limit in [None, Some(2), Some(9), Some(13)] {
                    let p = peel_layers(prep, tile, list, o, params, limit);
                    let (mut fragments, mut layers, mut left) = (0u64, 0u32, 0u64);
                    for (i, k) in keys.iter().enumerate() {
                        let take = limit.map_or(k.len(), |l| k.len().min(l as usize));
                        let mut acc = Accum::CLEAR;
                        for &key in &k[..take] {
                            if !acc.is_opaque() {
                                acc = under(acc, &fragment_of(prep, tile, i, key, params));
                            }
                        }
                        let what = format!("{preset} tile {} pixel {i} peel:{limit:?}", tile.index);
                        let bits = |a: Accum| {
                            let (c, t) = (a.color, a.transmittance);
                            [c.x, c.y, c.z, t.x, t.y, t.z].map(f32::to_bits)
                        };
                        assert_eq!(bits(p.acc[i]), bits(acc), "{what}");
                        let bound = if take > 0 {
                            next_bound(k[take - 1])
                        } else {
                            FIRST_BOUND
                        };
                        assert_eq!(p.bound[i], bound, "{what}");
                        fragments += take as u64;
                        layers = layers.max(take as u32);
                        left += (k.len() - take) as u64;
                    }
                    cut += usize::from(left > 0);
                    assert_eq!(
                        (p.fragments, p.layers, p.left_out, p.passes),
                        (fragments, layers, left, layers.max(1)),
                        "{preset} tile {} peel:{limit:?}",
                        tile.index
                    );
                }
            });
        }
        // Not vacuous: limits left layers over in many tiles (32 when
        // written, with tiles of 64x64 pixels).
        assert!(cut > 15, "{cut}");
    }

    /// Scenes whose tiles hold hundreds of triangles (the skip within a
    /// pass starts after `NEAR_REFRESH`), opaque surfaces among them
    /// (`foliage`, `shading`), coplanar layers and a deep stack.
    pub(crate) const CROWDED: [&str; 6] = [
        "spheres",
        "foliage",
        "smoke:particles=250",
        "coplanar",
        "deep:layers=160",
        "shading",
    ];

    #[test]
    fn the_culls_change_nothing_peeling_gives() {
        let (mut tiles, mut culled) = (0, 0);
        for preset in CROWDED {
            each_tile(preset, 96, 80, |prep, tile, list, o, params| {
                for k in [None, Some(1), Some(3), Some(5), Some(8)] {
                    let a = peel_passes(prep, tile, list, o, params, k, Cull::Proven);
                    let b = peel_passes(prep, tile, list, o, params, k, Cull::Nothing);
                    let bits = |p: &Peeled| -> Vec<[u32; 6]> {
                        p.acc
                            .iter()
                            .map(|a| {
                                let (c, t) = (a.color, a.transmittance);
                                [c.x, c.y, c.z, t.x, t.y, t.z].map(f32::to_bits)
                            })
                            .collect()
                    };
                    let what = format!("{preset} tile {} peel:{k:?}", tile.index);
                    assert!(bits(&a) == bits(&b), "{what}: accumulators");
                    assert_eq!(a.bound, b.bound, "{what}");
                    assert_eq!(
                        (a.fragments, a.layers, a.left_out, a.passes),
                        (b.fragments, b.layers, b.left_out, b.passes),
                        "{what}"
                    );
                    // The culled list keeps what the tail can need.
                    assert!(b.live.len() == list.len() && a.live.iter().all(|s| list.contains(s)));
                    tiles += 1;
                    culled += usize::from(a.live.len() < list.len());
                }
            });
        }
        // Not vacuous: the culls removed triangles from most lists.
        assert!(culled * 2 > tiles, "{culled} of {tiles}");
    }

    #[test]
    fn every_key_lies_between_min_key_and_max_key() {
        let mut r = Rng(0x9e37_79b9_7f4a_7c15);
        let mut fragments = 0u64;
        for case in 0..4000 {
            let Some(sub) = triangle(&mut r) else {
                continue;
            };
            let (lo, hi) = (min_key(&sub), max_key(&sub));
            sub.tri.raster(0, 0, SIZE - 1, SIZE - 1, |x, y, e| {
                fragments += 1;
                let k = sort_key(depth_at(&sub, e), sub.prim);
                assert!(
                    lo <= k && k <= hi,
                    "case {case} ({x}, {y}): z {:?}, depth {}, bounds {} {}",
                    sub.z,
                    depth_at(&sub, e),
                    f32::from_bits((lo >> 32) as u32),
                    f32::from_bits((hi >> 32) as u32),
                );
            });
        }
        // Not vacuous: the triangles cover pixels.
        assert!(fragments > 100_000, "{fragments}");
    }

    #[test]
    fn a_culled_triangle_gives_no_pixel_a_candidate() {
        let mut r = Rng(0x2545_f491_4f6c_dd1d);
        let (mut culled, mut cases) = (0, 0);
        for case in 0..4000 {
            let Some(sub) = triangle(&mut r) else {
                continue;
            };
            cases += 1;
            // A tile of the viewport, not always whole blocks.
            let (x0, y0) = (r.below(SIZE / 2), r.below(SIZE / 2));
            let tile = Tile {
                index: 0,
                x0,
                y0,
                x1: (x0 + 4 + r.below(28)).min(SIZE - 1),
                y1: (y0 + 4 + r.below(28)).min(SIZE - 1),
            };
            // Per pixel a candidate range [lo, hi) around the triangle's
            // own keys, varying smoothly across the tile (as peeling's
            // bounds do), some pixels done.
            let (kmin, kmax) = (min_key(&sub), max_key(&sub));
            let span = (kmax - kmin).max(1 << 32);
            let (base, slope) = (r.next() % (3 * span), r.next() % (span / 8 + 1));
            let (far, done) = (r.below(3), r.below(4));
            let range = |x: u32, y: u32| -> Option<(u64, u64)> {
                if (x * 7 + y * 13) % 4 < done % 4 && done > 1 {
                    return None;
                }
                let lo = (kmin + base).saturating_sub(span) + slope * u64::from(x + y) / 8;
                let hi = match far {
                    0 => u64::MAX,
                    1 => lo + span / 2,
                    _ => kmin.saturating_sub(span / 4) + slope * u64::from(x) / 8,
                };
                Some((lo, hi))
            };
            let mut blocks = Blocks::new(&tile);
            blocks.refresh(&tile, |i| {
                let (x, y) = (i as u32 % tile.width(), i as u32 / tile.width());
                range(tile.x0 + x, tile.y0 + y)
            });
            if !blocks.culls(&tile, &sub) {
                continue;
            }
            culled += 1;
            sub.tri
                .raster(tile.x0, tile.y0, tile.x1, tile.y1, |x, y, e| {
                    let k = sort_key(depth_at(&sub, e), sub.prim);
                    if let Some((lo, hi)) = range(x, y) {
                        assert!(
                            !(lo <= k && k < hi),
                            "case {case}: culled, but ({x}, {y}) has key {k} in [{lo}, {hi})"
                        );
                    }
                });
        }
        // Not vacuous: some triangles are culled, not all.
        assert!(
            culled * 10 > cases && culled * 10 < cases * 9,
            "{culled} of {cases}"
        );
    }
}
