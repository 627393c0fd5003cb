//! Weighted blended OIT on the CPU (McGuire & Bavoil 2013; the per-pixel
//! logic is `composite::wboit`, mirrored on the GPU by `gpu/wboit.rs`).
//!
//! One rasterization pass per tile over the translucent triangles in
//! submission order: every fragment in front of the opaque surface is
//! shaded once and added to its pixel's accumulators (weighted colour,
//! weighted opacity, revealage), rounded as the chosen precision's target
//! rounds them; then each pixel is resolved over its base. No sort, no
//! per-fragment storage.
//!
//! Storage: one `WboitAccum` (40 bytes) per pixel, for both precisions
//! (half-precision values are kept widened to f32).

use super::opaque::OpaqueTile;
use super::setup::Prepared;
use super::shade::ShadeParams;
use super::tiles::Tile;
use super::TileOut;
use crate::composite::wboit::{fragment_weight, Precision, WboitAccum};
use crate::strategy::{Demand, Strategy, WboitWeight};

/// Accumulates and resolves one tile.
pub fn wboit_tile(
    prep: &Prepared,
    tile: &Tile,
    list: &[u32],
    opaque: &OpaqueTile,
    params: ShadeParams,
    weight: WboitWeight,
    fp16: bool,
) -> TileOut {
    let n = tile.len();
    let precision = Precision::of(fp16);
    let cam = prep.scene.camera_or_framing();
    let mut acc = vec![WboitAccum::CLEAR; n];
    let mut fragments = 0u64;
    opaque.for_each_shaded_in_front(prep, tile, list, params, |i, _, f| {
        let w = fragment_weight(weight, f, cam.znear, cam.zfar);
        acc[i].add(f, w, precision);
        fragments += 1;
    });
    let mut out = TileOut {
        pixels: Vec::with_capacity(n),
        fragments,
        bytes: Strategy::Wboit { weight, fp16 }.cpu_bytes(&Demand {
            pixels: n as u64,
            ..Demand::default()
        }),
        layers: 0,
        left_out: 0,
        passes: 1,
        ..Default::default()
    };
    for (a, base) in acc.iter().zip(&opaque.base) {
        let r = a.resolve(*base, precision);
        out.pixels.push(r.pixel);
        out.saturated_pixels += u64::from(r.saturated);
        out.underflow_pixels += u64::from(r.underflow);
        out.guarded_pixels += u64::from(r.guarded);
    }
    out
}
