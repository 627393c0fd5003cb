//! Moment-based OIT on the CPU (the per-pixel logic is
//! `composite::mboit`, mirrored by `gpu/shaders/mboit.wgsl`). Two raster
//! passes over the tile's translucent triangles, depth tested against the
//! opaque surface: the first adds each fragment's absorbance and moments
//! per pixel, the second reconstructs each fragment's transmittance from
//! them and adds `T * C` and `T * a`; the resolve normalises those to the
//! coverage `1 - exp(-b0)`.
//!
//! The CPU rasterizes and shades once: the first pass keeps each shaded
//! fragment (its pixel, depth, colour and opacity, 32 bytes) in the
//! worker's scratch, in raster order, and the second pass reads them back
//! in that order, so each pixel adds the same terms in the same order as a
//! second raster pass would (the values are the same bit for bit; a unit
//! test holds the two to each other). A GPU has no such list and runs the
//! raster and the fragment stage twice; the opacity that pass 1 needs
//! depends on the material, its texture, the opacity model and the grazing
//! path factor, i.e. on most of the fragment stage. A tile with more than
//! [`KEEP_MAX`] fragments (a scene of thousands of layers) is rasterized
//! and shaded twice instead, so the scratch stays bounded.
//!
//! Storage per pixel: `b0` (3 f32) and the set's 2k moments, then the
//! weighted sums (7 f32): `composite::mboit::cpu_bytes_per_pixel`; the
//! scratch adds 36 bytes per fragment of the tile in hand (the fragment and
//! its index in pass 2's grouping by pixel) and 4 per pixel, per worker, up
//! to [`KEEP_MAX`] fragments (9 MiB), reused from tile to tile.
//!
//! Pass 2 runs pixel by pixel, each pixel's kept fragments in raster
//! order: what the reconstruction needs from the moments alone (their LDL
//! factors, `composite::mboit::Reconstruction`) is worked out once per
//! pixel instead of once per fragment, the values bit for bit the same.

use super::opaque::OpaqueTile;
use super::setup::Prepared;
use super::shade::ShadeParams;
use super::tiles::Tile;
use super::TileOut;
use crate::composite::mboit::{
    add_moments, add_weighted, floats, moment_terms, resolve, transmittance, transmittance_at,
    weighted_terms, DepthWarp, Moments, Reconstruction, Weighted,
};
use crate::fragment::Fragment;
use crate::strategy::{Demand, MomentSet, Strategy};
use std::cell::RefCell;

/// Fragments of one tile kept between the passes, at most: beyond, the
/// tile is rasterized and shaded again in pass 2 (the same values).
pub const KEEP_MAX: usize = 1 << 18;

/// A fragment of pass 1 as pass 2 needs it: its tile-local pixel, warped
/// depth, colour and opacity.
#[derive(Clone, Copy)]
struct Kept {
    pixel: u32,
    z: f32,
    color: [f32; 3],
    opacity: [f32; 3],
}

/// A worker's scratch, reused from tile to tile: the kept fragments, and
/// for pass 2 their indices grouped by pixel (`order`, where pixel `i`'s
/// are `starts[i]..starts[i + 1]`).
#[derive(Default)]
struct Scratch {
    kept: Vec<Kept>,
    order: Vec<u32>,
    starts: Vec<u32>,
}

thread_local! {
    /// The worker's scratch.
    static SCRATCH: RefCell<Scratch> = RefCell::new(Scratch::default());
}

/// Composites one tile with the moment set `set`.
pub fn mboit_tile(
    prep: &Prepared,
    tile: &Tile,
    list: &[u32],
    opaque: &OpaqueTile,
    params: ShadeParams,
    set: MomentSet,
    warp: DepthWarp,
) -> TileOut {
    SCRATCH.with(|scratch| {
        mboit_tile_keeping(
            &mut scratch.borrow_mut(),
            KEEP_MAX,
            prep,
            tile,
            list,
            opaque,
            params,
            set,
            warp,
        )
    })
}

/// [`mboit_tile`], keeping up to `keep_max` fragments in the scratch
/// between the passes.
#[allow(clippy::too_many_arguments)]
fn mboit_tile_keeping(
    scratch: &mut Scratch,
    keep_max: usize,
    prep: &Prepared,
    tile: &Tile,
    list: &[u32],
    opaque: &OpaqueTile,
    params: ShadeParams,
    set: MomentSet,
    warp: DepthWarp,
) -> TileOut {
    let n = tile.len();
    // b0 and the set's moments, `stride` floats per pixel.
    let used = floats(set);
    let stride = 3 + used;
    let mut moments = vec![0.0f32; n * stride];
    let Scratch {
        kept,
        order,
        starts,
    } = scratch;
    kept.clear();
    let mut overflow = false;
    opaque.for_each_shaded_in_front(prep, tile, list, params, |i, _, f| {
        let z = warp.warp(f.depth);
        let t = moment_terms(set, z, f.opacity);
        let mut m = load(&moments[i * stride..(i + 1) * stride], used);
        add_moments(&mut m, &t);
        store(&mut moments[i * stride..(i + 1) * stride], &m, used);
        if kept.len() < keep_max {
            kept.push(Kept {
                pixel: i as u32,
                z,
                color: f.color,
                opacity: f.opacity,
            });
        } else {
            overflow = true;
        }
    });
    let mut sums = vec![Weighted::default(); n];
    let mut fragments = 0u64;
    let mut weigh = |i: usize, z: f32, color: [f32; 3], opacity: [f32; 3]| {
        fragments += 1;
        let m = load(&moments[i * stride..(i + 1) * stride], used);
        let (t, guarded) = transmittance(set, &m, z);
        add_weighted(&mut sums[i], &weighted_terms(t, color, opacity, guarded));
    };
    if overflow {
        opaque.for_each_shaded_in_front(prep, tile, list, params, |i, _, f: &Fragment| {
            weigh(i, warp.warp(f.depth), f.color, f.opacity)
        });
    } else {
        // Pixel by pixel, each pixel's kept fragments in raster order (a
        // stable counting sort of their indices): the same terms added in
        // the same order as fragment by fragment, and the pixel's moments
        // loaded and factored once for all of its fragments
        // (`Reconstruction`: the same values as `transmittance`).
        order.clear();
        order.resize(kept.len(), 0);
        starts.clear();
        starts.resize(n + 1, 0);
        for k in kept.iter() {
            starts[k.pixel as usize + 1] += 1;
        }
        for i in 0..n {
            starts[i + 1] += starts[i];
        }
        // `starts[p]` walks pixel p's part and ends at the next pixel's
        // start, so the starts are shifted back afterwards.
        for (j, k) in kept.iter().enumerate() {
            let o = &mut starts[k.pixel as usize];
            order[*o as usize] = j as u32;
            *o += 1;
        }
        starts.copy_within(0..n, 1);
        starts[0] = 0;
        for i in 0..n {
            let (a, b) = (starts[i] as usize, starts[i + 1] as usize);
            if a == b {
                continue;
            }
            let m = load(&moments[i * stride..(i + 1) * stride], used);
            let rec = Reconstruction::new(set, &m);
            for &j in &order[a..b] {
                let k = &kept[j as usize];
                let (t, guarded) = transmittance_at(set, &rec, &m, k.z);
                add_weighted(
                    &mut sums[i],
                    &weighted_terms(t, k.color, k.opacity, guarded),
                );
            }
        }
        fragments += kept.len() as u64;
    }
    let (mut guarded, mut underflow) = (0u64, 0u64);
    let pixels = (0..n)
        .map(|i| {
            let b0 = load(&moments[i * stride..(i + 1) * stride], used).b0;
            let (p, under) = resolve(b0, &sums[i], opaque.base[i]);
            guarded += u64::from(sums[i].guarded > 0.0);
            underflow += u64::from(under);
            p
        })
        .collect();
    TileOut {
        pixels,
        fragments,
        bytes: Strategy::Mboit { moments: set }.cpu_bytes(&Demand {
            pixels: n as u64,
            ..Demand::default()
        }),
        layers: 0,
        left_out: 0,
        guarded_pixels: guarded,
        underflow_pixels: underflow,
        // The moments pass and the weighted pass.
        passes: if list.is_empty() { 0 } else { 2 },
        ..Default::default()
    }
}

fn load(px: &[f32], used: usize) -> Moments {
    let mut m = Moments {
        b0: [px[0], px[1], px[2]],
        ..Moments::default()
    };
    m.m[..used].copy_from_slice(&px[3..3 + used]);
    m
}

fn store(px: &mut [f32], m: &Moments, used: usize) {
    px[..3].copy_from_slice(&m.b0);
    px[3..3 + used].copy_from_slice(&m.m[..used]);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cpu::peel::tests::{each_tile, each_tile_with_alpha};

    /// Pass 2 over the kept fragments is a second raster pass bit for bit:
    /// every tile of four presets (lit spheres, 40 full-screen layers, the
    /// shading models, textured smoke) and every moment set, against the
    /// fallback that
    /// rasterizes and shades again (a cap of 0 keeps nothing; a cap of 5
    /// overflows mid-tile, so the fallback must not reuse what was kept).
    #[test]
    fn kept_fragments_are_a_second_raster_pass_bit_for_bit() {
        let (mut tiles, mut fragments) = (0, 0);
        for preset in [
            "spheres:count=8",
            "deep:layers=40",
            "shading",
            "smoke:particles=100",
        ] {
            each_tile(preset, 96, 64, |prep, tile, list, opaque, params| {
                if list.is_empty() {
                    return;
                }
                tiles += 1;
                let warp = DepthWarp::new(0.1, 100.0);
                for set in MomentSet::ALL {
                    let mut sc = Scratch::default();
                    let mut run = |cap: usize| {
                        let out = mboit_tile_keeping(
                            &mut sc, cap, prep, tile, list, opaque, params, set, warp,
                        );
                        assert!(sc.kept.len() <= cap, "the scratch past its bound");
                        let bits: Vec<[u32; 4]> =
                            out.pixels.iter().map(|p| p.map(f32::to_bits)).collect();
                        (
                            bits,
                            out.fragments,
                            out.guarded_pixels,
                            out.underflow_pixels,
                        )
                    };
                    let want = run(0);
                    fragments += want.1;
                    assert_eq!(run(KEEP_MAX), want, "{preset} {set:?}");
                    assert_eq!(run(5), want, "{preset} {set:?}, capped");
                }
            });
        }
        assert!(tiles >= 6 && fragments > 10_000, "{tiles} {fragments}");
    }

    /// Each pixel's MBOIT colour is its own fragments' moments and
    /// weighted sums, resolved: a reference that keeps one `Moments` and
    /// one `Weighted` per pixel (no packed rows, no strides), fed the same
    /// fragments in the same raster order, so the values agree bit for
    /// bit. Neighbouring pixels hold different moments here (lit spheres'
    /// edges, smoke's particles), so a pass that read another pixel's row
    /// would differ. And 200 coincident layers of opacity 0.99 underflow
    /// every pixel's weighted opacity (`sum(T a)` is 0 where the coverage
    /// is not): every covered pixel there underflows, and no pixel of the
    /// other scenes, empty ones included;
    /// the guarded pixels are counted from `transmittance`'s flag, not
    /// from the sums under test.
    #[test]
    fn each_pixel_is_resolved_from_its_own_moments() {
        let (mut tiles, mut differ, mut underflowed, mut guards, mut empty) = (0, 0, 0, 0, 0);
        for (preset, alpha, (w, h)) in [
            ("spheres:count=8", None, (96, 64)),
            ("smoke:particles=100", None, (96, 64)),
            ("shading", None, (96, 64)),
            ("coplanar:layers=200", Some(0.99), (40, 8)),
        ] {
            each_tile_with_alpha(preset, alpha, w, h, |prep, tile, list, opaque, params| {
                if list.is_empty() {
                    return;
                }
                tiles += 1;
                let warp = DepthWarp::new(0.1, 100.0);
                let n = tile.len();
                // Per pixel: each fragment's warped depth, colour, opacity.
                type Frag = (f32, [f32; 3], [f32; 3]);
                let mut frags: Vec<Vec<Frag>> = vec![Vec::new(); n];
                opaque.for_each_shaded_in_front(prep, tile, list, params, |i, _, f| {
                    frags[i].push((warp.warp(f.depth), f.color, f.opacity))
                });
                // Not vacuous: some pixel's moments differ from the next
                // pixel's.
                differ += frags.windows(2).filter(|w| w[0] != w[1]).count();
                empty += frags.iter().filter(|px| px.is_empty()).count();
                for set in MomentSet::ALL {
                    let out = mboit_tile(prep, tile, list, opaque, params, set, warp);
                    let (mut guarded, mut underflow) = (0u64, 0u64);
                    for (i, px) in frags.iter().enumerate() {
                        let mut m = Moments::default();
                        for &(z, _, a) in px {
                            add_moments(&mut m, &moment_terms(set, z, a));
                        }
                        let mut w = Weighted::default();
                        // Counted here, not read back from `w.guarded`,
                        // so that a wrong sum in `add_weighted` (which
                        // this reference shares) still shows.
                        let mut any_guard = false;
                        for &(z, c, a) in px {
                            let (t, g) = transmittance(set, &m, z);
                            any_guard |= g;
                            add_weighted(&mut w, &weighted_terms(t, c, a, g));
                        }
                        let (want, under) = resolve(m.b0, &w, opaque.base[i]);
                        guarded += u64::from(any_guard);
                        underflow += u64::from(under);
                        assert_eq!(
                            out.pixels[i].map(f32::to_bits),
                            want.map(f32::to_bits),
                            "{preset} {set:?} tile {} pixel {i}: {} fragments",
                            tile.index,
                            px.len()
                        );
                    }
                    let total: usize = frags.iter().map(Vec::len).sum();
                    // Which pixels underflow, known without `resolve`:
                    // every covered pixel of the 200 layers, and none of
                    // the other scenes (at most a few layers, and the
                    // empty pixels have no coverage).
                    let covered = frags.iter().filter(|px| !px.is_empty()).count() as u64;
                    let expected = if alpha.is_some() { covered } else { 0 };
                    assert_eq!(underflow, expected, "{preset} {set:?} tile {}", tile.index);
                    underflowed += underflow;
                    guards += guarded;
                    assert_eq!(
                        (out.fragments, out.guarded_pixels, out.underflow_pixels),
                        (total as u64, guarded, underflow),
                        "{preset} {set:?} tile {}",
                        tile.index
                    );
                }
            });
        }
        assert!(tiles >= 6 && differ > 1_000, "{tiles} {differ}");
        assert!(underflowed >= 320, "{underflowed} pixels underflowed");
        assert!(
            empty > 1_000,
            "{empty} empty pixels in tiles with fragments"
        );
        // Power8's pivots fail in f32 on a few pixels of `smoke` and
        // `shading` (16 pixels when written: 3 and 13), so the guard count
        // is checked where it is not 0.
        assert!(guards >= 1, "{guards} pixels guarded");
    }
}
