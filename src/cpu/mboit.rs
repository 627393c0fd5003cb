//! Moment-based OIT on the CPU (the per-pixel logic is
//! `composite::mboit`, mirrored by `gpu/shaders/mboit.wgsl`). Two raster
//! passes over the tile's translucent triangles, depth tested against the
//! opaque surface: the first adds each fragment's absorbance and moments
//! per pixel, the second reconstructs each fragment's transmittance from
//! them and adds `T * C` and `T * a`; the resolve normalises those to the
//! coverage `1 - exp(-b0)`. Both passes shade the fragment: the opacity
//! (pass 1 needs only it) depends on the material, its texture, the opacity
//! model and the grazing path factor, i.e. on most of the fragment stage,
//! so the CPU shades twice rather than keep a second copy of it.
//!
//! Storage per pixel: `b0` (3 f32) and the set's 2k moments, then the
//! weighted sums (7 f32): `composite::mboit::cpu_bytes_per_pixel`.

use super::opaque::OpaqueTile;
use super::setup::Prepared;
use super::shade::ShadeParams;
use super::tiles::Tile;
use super::TileOut;
use crate::composite::mboit::{
    add_moments, add_weighted, floats, moment_terms, resolve, transmittance, weighted_terms,
    DepthWarp, Moments, Weighted,
};
use crate::strategy::{Demand, MomentSet, Strategy};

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
    let n = tile.len();
    // b0 and the set's moments, `stride` floats per pixel.
    let used = floats(set);
    let stride = 3 + used;
    let mut moments = vec![0.0f32; n * stride];
    opaque.for_each_shaded_in_front(prep, tile, list, params, |i, _, f| {
        let t = moment_terms(set, warp.warp(f.depth), f.opacity);
        let mut m = load(&moments[i * stride..(i + 1) * stride], used);
        add_moments(&mut m, &t);
        store(&mut moments[i * stride..(i + 1) * stride], &m, used);
    });
    let mut sums = vec![Weighted::default(); n];
    let mut fragments = 0u64;
    opaque.for_each_shaded_in_front(prep, tile, list, params, |i, _, f| {
        fragments += 1;
        let m = load(&moments[i * stride..(i + 1) * stride], used);
        let (t, guarded) = transmittance(set, &m, warp.warp(f.depth));
        add_weighted(
            &mut sums[i],
            &weighted_terms(t, f.color, f.opacity, guarded),
        );
    });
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
