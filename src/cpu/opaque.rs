//! The opaque pass, shared by every strategy: a z-buffer over opaque and
//! masked geometry with (depth, primitive id) keys, shaded once per pixel
//! after visibility is known. Its keys hide the translucent fragments behind
//! it; its colours are the base the translucent result is composited over.

use super::setup::{Prepared, SubTri};
use super::shade::{
    alpha_at, depth_at, depth_lanes, shade, shade_lanes, Constant, ConstantColours, ShadeParams,
};
use super::tiles::Tile;
use crate::fragment::{sort_key, Fragment};
use crate::shading::alpha_test;
use crate::shading::lanes::LANES;
use crate::shading::simd::{Isa, Lanes};

/// Up to [`LANES`] fragments of one screen triangle in front of the
/// opaque surface, in raster order
/// ([`OpaqueTile::for_each_batch_shaded_in_front`]).
pub struct Batch<'a> {
    /// Each fragment's pixel (its index in the tile).
    pub pixels: &'a [usize],
    /// Each fragment's depth, in the lanes of the fragments (those past
    /// `pixels.len()` hold what an earlier batch left: a full set of lanes,
    /// so that a consumer over lanes copies nothing, `cpu/wboit.rs`).
    pub depths: &'a Lanes,
    /// Their colours and opacities.
    pub shaded: Shaded<'a>,
}

/// The colours and opacities of a [`Batch`].
pub enum Shaded<'a> {
    /// One for every fragment of the triangle (`shade::constant_colour`).
    Constant {
        /// Premultiplied colour.
        color: [f32; 3],
        /// Per-channel opacity.
        opacity: [f32; 3],
        /// The triangle's primitive id.
        prim: u32,
    },
    /// Shaded fragment by fragment (`shade::shade_lanes`).
    Each(&'a [Fragment]),
}

impl Batch<'_> {
    /// Fragment `j`: `shade`'s bit for bit.
    #[inline(always)]
    pub fn fragment(&self, j: usize) -> Fragment {
        match self.shaded {
            Shaded::Constant {
                color,
                opacity,
                prim,
            } => Fragment {
                color,
                opacity,
                depth: self.depths[j],
                prim,
            },
            Shaded::Each(f) => f[j],
        }
    }
}

/// Where [`OpaqueTile::shaded_in_front`] hands its fragments.
trait Sink {
    /// Whether fragments of constant colour are handed on one at a time,
    /// each as a batch of one, as soon as they are found (else they are
    /// batched too).
    const EACH: bool;
    /// A batch, with its fragments' sort keys.
    fn batch(&mut self, b: &Batch, keys: &[u64]);
}

/// Fragments one at a time: `f(i, key, fragment)`.
struct Each<F>(F);

impl<F: FnMut(usize, u64, &Fragment)> Sink for Each<F> {
    const EACH: bool = true;
    #[inline(always)]
    fn batch(&mut self, b: &Batch, keys: &[u64]) {
        for (j, (&i, &k)) in b.pixels.iter().zip(keys).enumerate() {
            (self.0)(i, k, &b.fragment(j));
        }
    }
}

/// Fragments a batch at a time: `f(batch)` (without their keys).
struct Batches<F>(F);

impl<F: FnMut(&Batch)> Sink for Batches<F> {
    const EACH: bool = false;
    #[inline(always)]
    fn batch(&mut self, b: &Batch, _: &[u64]) {
        (self.0)(b)
    }
}

/// The batch of the fragments of `sub` at pixels `at`: shaded into `out`
/// unless of constant colour.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn batch<'a>(
    prep: &Prepared,
    sub: &SubTri,
    params: ShadeParams,
    constant: Constant,
    at: &[(u32, u32)],
    pixels: &'a [usize],
    depths: &'a Lanes,
    out: &'a mut [Fragment; LANES],
) -> Batch<'a> {
    let shaded = match constant {
        Some((color, opacity)) => Shaded::Constant {
            color,
            opacity,
            prim: sub.prim,
        },
        None => {
            let n = at.len();
            shade_lanes(prep, sub, at, params, &mut out[..n]);
            Shaded::Each(&out[..n])
        }
    };
    Batch {
        pixels,
        depths,
        shaded,
    }
}

/// The opaque pass of one tile.
pub struct OpaqueTile {
    /// Key of the nearest opaque fragment per pixel (`u64::MAX`: none).
    pub keys: Vec<u64>,
    /// Premultiplied RGBA base per pixel: the opaque surface or the background.
    pub base: Vec<[f32; 4]>,
    /// Opaque fragments depth tested.
    pub fragments: u64,
}

impl OpaqueTile {
    /// Calls `f(i, x, y, sub, key)` for every fragment of the screen
    /// triangles `list` in `tile` that lies in front of the opaque surface,
    /// in list order (`i`: the pixel's index in the tile, `key`: the
    /// fragment's (depth, primitive) sort key).
    #[inline]
    pub fn for_each_in_front<'p>(
        &self,
        prep: &'p Prepared,
        tile: &Tile,
        list: &[u32],
        mut f: impl FnMut(usize, u32, u32, &'p SubTri, u64),
    ) {
        self.for_each_in_front_at(prep, tile, list, |_, i, x, y, sub, k| f(i, x, y, sub, k));
    }

    /// [`for_each_in_front`](Self::for_each_in_front) with each fragment
    /// shaded: `f(i, key, fragment)`, in the same order. A screen triangle
    /// of constant colour is shaded once per tile (`shade::constant_colour`),
    /// the others [`LANES`] fragments at a time (`shade::shade_lanes`),
    /// each batch handed on before the next triangle starts, so that every
    /// pixel sees its fragments in list order as before. The fragments are
    /// `shade`'s bit for bit.
    pub fn for_each_shaded_in_front(
        &self,
        prep: &Prepared,
        tile: &Tile,
        list: &[u32],
        params: ShadeParams,
        f: impl FnMut(usize, u64, &Fragment),
    ) {
        self.shaded_in_front(prep, tile, list, params, Each(f));
    }

    /// [`for_each_shaded_in_front`](Self::for_each_shaded_in_front) a
    /// batch at a time: `f(batch)` with up to [`LANES`] fragments of one
    /// screen triangle (so at distinct pixels), the batches in the order
    /// of their fragments. For the strategies whose per-fragment work runs
    /// over lanes too (`cpu/wboit.rs`).
    pub fn for_each_batch_shaded_in_front(
        &self,
        prep: &Prepared,
        tile: &Tile,
        list: &[u32],
        params: ShadeParams,
        f: impl FnMut(&Batch),
    ) {
        if self.keys.iter().all(|&k| k == u64::MAX) {
            self.batches_in_open_tile(prep, tile, list, params, f);
        } else {
            self.shaded_in_front(prep, tile, list, params, Batches(f));
        }
    }

    /// The loop of both: fragments of constant colour handed on one at a
    /// time where the sink takes them so ([`Sink::EACH`]: batching them
    /// cost the painters 9% more instructions on `spheres64.gltf`), the
    /// others shaded a batch at a time.
    #[inline(always)]
    fn shaded_in_front<S: Sink>(
        &self,
        prep: &Prepared,
        tile: &Tile,
        list: &[u32],
        params: ShadeParams,
        mut sink: S,
    ) {
        let mut at = [(0u32, 0u32); LANES];
        let mut pixels = [0usize; LANES];
        let mut keys = [0u64; LANES];
        let mut depths = [0f32; LANES];
        let mut out = [Fragment::default(); LANES];
        let mut colours = ConstantColours::default();
        for (j, &s) in list.iter().enumerate() {
            prefetch_ahead(prep, list, j, true);
            let sub = &prep.subs[s as usize];
            let constant = colours.get(prep, sub, params);
            let mut n = 0;
            sub.tri
                .raster(tile.x0, tile.y0, tile.x1, tile.y1, |x, y, e| {
                    let i = tile.local(x, y);
                    let depth = depth_at(sub, e);
                    let k = sort_key(depth, s);
                    if k >= self.keys[i] {
                        return;
                    }
                    if let (true, Some((color, opacity))) = (S::EACH, constant) {
                        depths[0] = depth;
                        let b = Batch {
                            pixels: &[i],
                            depths: &depths,
                            shaded: Shaded::Constant {
                                color,
                                opacity,
                                prim: sub.prim,
                            },
                        };
                        sink.batch(&b, &[k]);
                        return;
                    }
                    pixels[n] = i;
                    keys[n] = k;
                    depths[n] = depth;
                    at[n] = (x, y);
                    n += 1;
                    if n == LANES {
                        let b = batch(prep, sub, params, constant, &at, &pixels, &depths, &mut out);
                        sink.batch(&b, &keys);
                        n = 0;
                    }
                });
            if n > 0 {
                let b = batch(
                    prep,
                    sub,
                    params,
                    constant,
                    &at[..n],
                    &pixels[..n],
                    &depths,
                    &mut out,
                );
                sink.batch(&b, &keys[..n]);
            }
        }
    }

    /// [`for_each_batch_shaded_in_front`](Self::for_each_batch_shaded_in_front)
    /// where no opaque surface covers the tile, so that every fragment is
    /// in front: the depth test goes, and with it the need for a
    /// fragment's depth before its batch is full. A triangle within
    /// [`LANE_EXTENT`](super::raster::LANE_EXTENT) keeps its fragments' edge values (they fit in
    /// `i32` there) and works out the batch's depths over lanes
    /// (`shade::depth_lanes`, `depth_at`'s bit for bit). Wider ones take
    /// `depth_at` per fragment. On a 1024x1024 WBOIT frame of
    /// `spheres64.gltf` this is 8% fewer instructions; the time saved was
    /// within the noise in a quiet hour (the core already ran 3.4
    /// instructions a cycle).
    #[inline(always)]
    fn batches_in_open_tile(
        &self,
        prep: &Prepared,
        tile: &Tile,
        list: &[u32],
        params: ShadeParams,
        mut f: impl FnMut(&Batch),
    ) {
        let isa = Isa::detected();
        let mut at = [(0u32, 0u32); LANES];
        let mut pixels = [0usize; LANES];
        let mut edges = [[0i32; LANES]; 3];
        let mut depths = [0f32; LANES];
        let mut out = [Fragment::default(); LANES];
        let mut colours = ConstantColours::default();
        for (j, &s) in list.iter().enumerate() {
            prefetch_ahead(prep, list, j, true);
            let sub = &prep.subs[s as usize];
            let constant = colours.get(prep, sub, params);
            let lanes = sub.tri.within_lane_extent();
            // The batch of the first `n` fragments held.
            macro_rules! flush {
                ($n:expr) => {{
                    let n = $n;
                    if lanes {
                        depths = depth_lanes(isa, sub, &edges);
                    }
                    f(&batch(
                        prep,
                        sub,
                        params,
                        constant,
                        &at[..n],
                        &pixels[..n],
                        &depths,
                        &mut out,
                    ));
                }};
            }
            let mut n = 0;
            sub.tri
                .raster(tile.x0, tile.y0, tile.x1, tile.y1, |x, y, e| {
                    pixels[n] = tile.local(x, y);
                    at[n] = (x, y);
                    if lanes {
                        // Exact: within `LANE_EXTENT` an edge value at a
                        // covered pixel is below 2^30 in magnitude.
                        for k in 0..3 {
                            edges[k][n] = e[k] as i32;
                        }
                    } else {
                        depths[n] = depth_at(sub, e);
                    }
                    n += 1;
                    if n == LANES {
                        flush!(LANES);
                        n = 0;
                    }
                });
            if n > 0 {
                flush!(n);
            }
        }
    }

    /// [`for_each_in_front`](Self::for_each_in_front), also giving each
    /// fragment's screen triangle's position `j` in `list`.
    #[inline]
    pub fn for_each_in_front_at<'p>(
        &self,
        prep: &'p Prepared,
        tile: &Tile,
        list: &[u32],
        mut f: impl FnMut(usize, usize, u32, u32, &'p SubTri, u64),
    ) {
        for (j, &s) in list.iter().enumerate() {
            prefetch_ahead(prep, list, j, false);
            let sub = &prep.subs[s as usize];
            sub.tri
                .raster(tile.x0, tile.y0, tile.x1, tile.y1, |x, y, e| {
                    let i = tile.local(x, y);
                    let k = sort_key(depth_at(sub, e), s);
                    if k < self.keys[i] {
                        f(j, i, x, y, sub, k);
                    }
                });
        }
    }
}

/// Visibility of the opaque pass: the nearest key and screen triangle per
/// pixel, and the count of fragments tested. No shading.
pub fn opaque_visibility(prep: &Prepared, tile: &Tile, list: &[u32]) -> (Vec<u64>, Vec<u32>, u64) {
    let n = tile.len();
    let mut keys = vec![u64::MAX; n];
    let mut winner = vec![u32::MAX; n];
    let mut fragments = 0u64;
    for &s in list {
        let sub = &prep.subs[s as usize];
        let mat =
            &prep.scene.materials[prep.scene.meshes[prep.triangle(sub).mesh as usize].material];
        let masked = matches!(mat.alpha_mode, crate::scene::AlphaMode::Mask { .. });
        sub.tri
            .raster(tile.x0, tile.y0, tile.x1, tile.y1, |x, y, e| {
                fragments += 1;
                let k = sort_key(depth_at(sub, e), s);
                let i = tile.local(x, y);
                if k < keys[i] && (!masked || alpha_test(mat, alpha_at(prep, sub, x, y))) {
                    keys[i] = k;
                    winner[i] = s;
                }
            });
    }
    (keys, winner, fragments)
}

/// Runs the opaque pass over `list` (screen triangles of opaque materials):
/// visibility, then one shading per covered pixel.
pub fn opaque_tile(
    prep: &Prepared,
    tile: &Tile,
    list: &[u32],
    params: ShadeParams,
    background: [f32; 4],
) -> OpaqueTile {
    let n = tile.len();
    let (keys, winner, fragments) = opaque_visibility(prep, tile, list);
    let mut base = vec![background; n];
    for (i, &s) in winner.iter().enumerate() {
        if s != u32::MAX {
            let (x, y) = (
                tile.x0 + i as u32 % tile.width(),
                tile.y0 + i as u32 / tile.width(),
            );
            let f = shade(prep, &prep.subs[s as usize], x, y, params);
            base[i] = [f.color[0], f.color[1], f.color[2], 1.0];
        }
    }
    OpaqueTile {
        keys,
        base,
        fragments,
    }
}

/// Asks for the screen triangle four entries after `list[j]`, and
/// where `shaded`, for the set-up triangle of the one two after (its
/// screen triangle asked for two entries before). A tile's list picks
/// screen triangles far apart in memory, and without this the first
/// touch of each can wait on memory. Measured on WBOIT, `spheres64.gltf`,
/// 1024x1024, one thread: 4-9% fewer cycles in a loaded hour, within the
/// noise in a quiet one (`abuffer`: no change either way).
#[inline(always)]
fn prefetch_ahead(prep: &Prepared, list: &[u32], j: usize, shaded: bool) {
    if let Some(&ahead) = list.get(j + 4) {
        prefetch(&prep.subs[ahead as usize]);
    }
    if let (true, Some(&ahead)) = (shaded, list.get(j + 2)) {
        prefetch(prep.triangle(&prep.subs[ahead as usize]));
    }
}

/// Asks for the cache line holding the start of `v`.
#[inline(always)]
fn prefetch<T>(v: &T) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: SSE is part of the x86-64 baseline, and a prefetch reads
    // nothing and cannot fault (here the address is a reference's anyway).
    unsafe {
        use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
        _mm_prefetch::<_MM_HINT_T0>((v as *const T).cast::<i8>());
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cpu::peel::tests::each_tile;

    /// A batch, owned: its pixels, its fragments' depths and the bits of
    /// every fragment.
    type Owned = (Vec<usize>, Vec<u32>, Vec<[u32; 8]>);

    fn own(b: &Batch) -> Owned {
        let n = b.pixels.len();
        let bits = |f: Fragment| {
            let [r, g, bl] = f.color.map(f32::to_bits);
            let [a, c, d] = f.opacity.map(f32::to_bits);
            [r, g, bl, a, c, d, f.depth.to_bits(), f.prim]
        };
        (
            b.pixels.to_vec(),
            b.depths[..n].iter().map(|d| d.to_bits()).collect(),
            (0..n).map(|j| bits(b.fragment(j))).collect(),
        )
    }

    /// The batches of a tile without an opaque surface (depths over lanes
    /// once a batch is full, `batches_in_open_tile`) are the batches of
    /// the loop that works out each fragment's depth and tests it as it
    /// comes (`shaded_in_front`), bit for bit: the same fragments in the
    /// same batches, lit and unlit, on triangles within `LANE_EXTENT` and
    /// wider, slanted in depth, clipped at the near plane.
    #[test]
    fn open_tiles_batch_as_the_depth_tested_loop() {
        // [open tiles, their fragments within LANE_EXTENT, wider ones,
        // fragments hidden in tiles the opaque surface covers in part,
        // and in tiles it covers whole]
        let mut seen = [0usize; 5];
        for (preset, w, h) in [
            ("cyclic", 48, 40),
            ("cyclic", 300, 200),
            ("spheres:count=8", 96, 80),
            ("far", 200, 120),
            ("smoke:particles=60", 96, 64),
            ("shading", 120, 90),
            ("order", 128, 64),
            ("hair:strands=300", 128, 128),
            ("foliage:leaves=80", 128, 96),
            ("order", 512, 256),
        ] {
            each_tile(preset, w, h, |prep, tile, list, opaque, params| {
                let mut want: Vec<Owned> = Vec::new();
                opaque.shaded_in_front(
                    prep,
                    tile,
                    list,
                    params,
                    Batches(|b: &Batch| want.push(own(b))),
                );
                let mut got: Vec<Owned> = Vec::new();
                opaque
                    .for_each_batch_shaded_in_front(prep, tile, list, params, |b| got.push(own(b)));
                assert_eq!(
                    got, want,
                    "{preset} {w}x{h}, tile at {}, {}",
                    tile.x0, tile.y0
                );
                let open = opaque.keys.iter().filter(|&&k| k == u64::MAX).count();
                if open < tile.len() {
                    let (mut in_front, mut all) = (0, 0);
                    opaque.for_each_in_front(prep, tile, list, |_, _, _, _, _| in_front += 1);
                    for &s in list {
                        let t = &prep.subs[s as usize].tri;
                        t.raster(tile.x0, tile.y0, tile.x1, tile.y1, |_, _, _| all += 1);
                    }
                    seen[if open == 0 { 4 } else { 3 }] += all - in_front;
                }
                if open == tile.len() {
                    seen[0] += 1;
                    for &s in list {
                        let sub = &prep.subs[s as usize];
                        let mut n = 0;
                        sub.tri
                            .raster(tile.x0, tile.y0, tile.x1, tile.y1, |_, _, _| n += 1);
                        seen[if sub.tri.within_lane_extent() { 1 } else { 2 }] += n;
                    }
                }
            });
        }
        // Both kinds of triangle in many open tiles (46 tiles of 64x64
        // pixels, 13,176 and 124,743 fragments when written), and
        // fragments to hide where the opaque surface leaves part of a tile
        // open (1,470) and where it covers the whole tile (1,690, in
        // `order` at 512x256).
        assert!(
            seen[0] > 20 && seen[1] > 10_000 && seen[2] > 10_000,
            "{seen:?}"
        );
        assert!(seen[3] > 1000 && seen[4] > 800, "{seen:?}");
    }
}
