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
//! The fragments come a batch of up to eight at a time, from one screen
//! triangle (`OpaqueTile::for_each_batch_shaded_in_front`), and their
//! weights are computed over SIMD lanes (`composite::wboit::
//! fragment_weights`, the scalar `fragment_weight` bit for bit: its
//! divisions were most of the per-fragment cost). The accumulation stays
//! in fragment order, so the result is the one-fragment-at-a-time loop's
//! bit for bit.
//!
//! Storage: one `WboitAccum` (40 bytes) per pixel, for both precisions
//! (half-precision values are kept widened to f32).

use super::opaque::{Batch, OpaqueTile, Shaded};
use super::setup::Prepared;
use super::shade::ShadeParams;
use super::tiles::Tile;
use super::TileOut;
use crate::composite::wboit::{
    fragment_weights, scalar_opacity, scalar_opacity_of, Precision, WboitAccum,
};
use crate::shading::lanes::LANES;
use crate::shading::simd::{Isa, Lanes};
use crate::strategy::{Demand, Strategy, WboitWeight};
use glam::Vec3;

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
    let isa = Isa::detected();
    let mut acc = vec![WboitAccum::CLEAR; n];
    let mut fragments = 0u64;
    // A copy of the loop per precision, so that each rounds without a
    // branch per value; a batch of one colour and opacity works out `1 -
    // a` once (`WboitAccum::add_parts`, what `add` computes per fragment).
    #[inline(always)]
    fn add_all(acc: &mut [WboitAccum], b: &Batch, w: &Lanes, p: Precision) {
        match b.shaded {
            Shaded::Constant { color, opacity, .. } => {
                let (c, a) = (Vec3::from(color), Vec3::from(opacity));
                let keep = Vec3::ONE - a;
                for (&i, &w) in b.pixels.iter().zip(w) {
                    acc[i].add_parts(c, a, keep, w, p);
                }
            }
            Shaded::Each(frags) => {
                for ((&i, &w), f) in b.pixels.iter().zip(w).zip(frags) {
                    acc[i].add(f, w, p);
                }
            }
        }
    }
    let mut alpha = [0f32; LANES];
    opaque.for_each_batch_shaded_in_front(prep, tile, list, params, |b| {
        match b.shaded {
            Shaded::Constant { opacity, .. } => {
                alpha = [scalar_opacity_of(opacity); LANES];
            }
            Shaded::Each(frags) => {
                for (a, f) in alpha.iter_mut().zip(frags) {
                    *a = scalar_opacity(f);
                }
            }
        }
        // All lanes, those past the batch's fragments too (their weights
        // are not used): a copy of the batch's part was a `memmove` call
        // per batch, 2% of a 1024x1024 frame of `spheres64.gltf`.
        let w = fragment_weights(isa, weight, b.depths, &alpha, cam.znear, cam.zfar);
        match precision {
            Precision::F32 => add_all(&mut acc, b, &w, Precision::F32),
            Precision::F16 => add_all(&mut acc, b, &w, Precision::F16),
        }
        fragments += b.pixels.len() as u64;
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
