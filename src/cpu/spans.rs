//! A screen triangle's covered pixels a row span at a time, with their
//! depths computed together.
//!
//! Each pass of depth peeling and dual peeling (and the z-buffer's count
//! of hidden fragments) asks of each covered pixel only its depth
//! (`shade::depth_at`), its sort key and a comparison. Along a row the
//! covered pixels are consecutive, so the rasterizer hands them on as
//! spans ([`ScreenTri::spans`]) and [`for_each_span`] computes a span's
//! depths in one loop that the compiler vectorises (four `f64` lanes with
//! AVX2, chosen at run time like the fragment stage's lanes,
//! [`crate::shading::simd::Isa`]); the callers' loops over a span are
//! branch-free, so they vectorise too. Callers whose per-fragment work is
//! heavier (the A-buffer's pushes, shading) gained nothing from spans and
//! keep `ScreenTri::raster`, as do triangles narrower than [`WIDE`].
//!
//! Exactness: pixel `px + d`'s edge values are the integers `e + d *
//! step`. Here they are formed in `f64` as `e as f64 + d as f64 * step as
//! f64`, which is exact while every term is an integer below 2^53 in
//! magnitude: with vertices below 2^24 in fixed point (the set-up makes
//! them below 2^23, `ScreenTri`; a triangle beyond takes the per-pixel
//! path) and pixel centres below 2^22, an edge value is below 2^51 and
//! `d * step` below 2^6 * 2^33. `depth_at` converts the same integer to
//! `f64` exactly, so each weight is the same product `e * inv_area`,
//! rounded once, then to `f32`, and the depth is the same `f32`
//! expression in the same order. Rust neither reassociates nor fuses
//! floating-point operations, so vectorising changes no rounding: each
//! depth is `depth_at`'s bit for bit. (Tested below over random
//! triangles, large ones and ones at the coordinate limit included.)

use super::raster::{ScreenTri, SPAN};
use super::setup::SubTri;
use super::shade::depth_at;
use crate::shading::simd::Isa;

/// Pixels whose depths are computed together (four `f64` lanes).
const CHUNK: usize = 4;
const _: () = assert!(SPAN % CHUNK == 0);

/// Vertex coordinates (fixed point) below which the span path is exact.
const EXACT_COORD: u32 = 1 << 24;

/// Triangles at least this wide (in pixels, within the rectangle) are
/// worth [`for_each_span`]'s spans: narrower ones give spans of a few
/// pixels, where the per-span work costs more than the vectorised loops
/// save, and are better rasterized a pixel at a time (measured with
/// callgrind on `spheres64.gltf`: at 512x512, where most triangles are a
/// few pixels wide, spans for every triangle cost 4% more instructions
/// for peeling and 8% more for dual peeling).
pub const WIDE: u32 = 8;

/// Whether `sub` spans at least [`WIDE`] columns of `[rx0, rx1]`.
#[inline]
pub fn wide(sub: &SubTri, rx0: u32, rx1: u32) -> bool {
    let t = &sub.tri;
    t.x1.min(rx1) + 1 >= t.x0.max(rx0) + WIDE
}

/// Calls `f(px, py, depth)` for every span of `sub`'s covered pixels
/// inside the inclusive rectangle `[rx0, rx1] x [ry0, ry1]`, in
/// [`ScreenTri::raster`]'s order: pixels `px .. px + depth.len()` of row
/// `py`, `depth[d]` being `depth_at` of pixel `px + d` bit for bit.
#[inline]
pub fn for_each_span<F: FnMut(u32, u32, &[f32])>(
    sub: &SubTri,
    rx0: u32,
    ry0: u32,
    rx1: u32,
    ry1: u32,
    mut f: F,
) {
    let t = &sub.tri;
    let small =
        t.x.iter()
            .chain(&t.y)
            .all(|v| v.unsigned_abs() < EXACT_COORD);
    if !small {
        return per_pixel(sub, rx0, ry0, rx1, ry1, f);
    }
    #[cfg(target_arch = "x86_64")]
    if Isa::avx2() {
        // SAFETY: `spans_avx2` needs only that the CPU runs AVX2, which
        // `Isa::avx2` has detected.
        return unsafe { spans_avx2(sub, rx0, ry0, rx1, ry1, &mut f) };
    }
    spans(sub, rx0, ry0, rx1, ry1, &mut f)
}

/// The spans, one pixel's depth at a time through `depth_at` (where the
/// `f64` form might not be exact).
#[cold]
fn per_pixel<F: FnMut(u32, u32, &[f32])>(
    sub: &SubTri,
    rx0: u32,
    ry0: u32,
    rx1: u32,
    ry1: u32,
    mut f: F,
) {
    let step = sub.tri.steps();
    let mut depth = [0f32; SPAN];
    sub.tri.spans(rx0, ry0, rx1, ry1, |x, y, len, e| {
        for (d, out) in depth[..len as usize].iter_mut().enumerate() {
            let d = d as i64;
            *out = depth_at(sub, std::array::from_fn(|k| e[k] + d * step[k]));
        }
        f(x, y, &depth[..len as usize]);
    });
}

/// [`spans`] compiled for AVX2 (the same values, [`Isa::avx2`]).
///
/// # Safety
/// The CPU must run AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn spans_avx2<F: FnMut(u32, u32, &[f32])>(
    sub: &SubTri,
    rx0: u32,
    ry0: u32,
    rx1: u32,
    ry1: u32,
    f: &mut F,
) {
    spans(sub, rx0, ry0, rx1, ry1, f)
}

/// The spans with their depths in the `f64` form (see the module's text).
#[inline(always)]
fn spans<F: FnMut(u32, u32, &[f32])>(
    sub: &SubTri,
    rx0: u32,
    ry0: u32,
    rx1: u32,
    ry1: u32,
    f: &mut F,
) {
    let t: &ScreenTri = &sub.tri;
    let step = t.steps().map(|s| s as f64);
    let inv = t.inv_area;
    let z = sub.z;
    let mut depth = [0f32; SPAN];
    t.spans(rx0, ry0, rx1, ry1, |x, y, len, e| {
        let e = e.map(|v| v as f64);
        let len = len as usize;
        // `ScreenTri::weights` (edge 1 weighs vertex 0, edge 2 vertex 1,
        // edge 0 vertex 2), then `depth_at`'s dot product and clamp, at
        // `d` pixels past the span's start.
        let at = |d: f64| {
            let w0 = ((e[1] + d * step[1]) * inv) as f32;
            let w1 = ((e[2] + d * step[2]) * inv) as f32;
            let w2 = ((e[0] + d * step[0]) * inv) as f32;
            (w0 * z[0] + w1 * z[1] + w2 * z[2]).clamp(0.0, 1.0)
        };
        if len < CHUNK {
            // Short spans (small triangles) one pixel at a time.
            for (d, out) in depth[..len].iter_mut().enumerate() {
                *out = at(d as f64);
            }
        } else {
            // Four pixels at a time, the last four past the span's end if
            // it ends mid-way (their values are not handed on): a loop of
            // unknown length is vectorised only in whole registers.
            for (c, out) in depth[..len.div_ceil(CHUNK) * CHUNK]
                .chunks_exact_mut(CHUNK)
                .enumerate()
            {
                for (l, out) in out.iter_mut().enumerate() {
                    // `d < SPAN`: through `i32`, a conversion that
                    // vectorises.
                    *out = at((c * CHUNK + l) as i32 as f64);
                }
            }
        }
        f(x, y, &depth[..len]);
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cpu::raster::{snap, uniform};
    use glam::Vec3;

    fn sub(x: [i64; 3], y: [i64; 3], z: [f32; 3], w: u32, h: u32) -> Option<SubTri> {
        let (tri, order, _) = ScreenTri::new(x, y, w, h)?;
        Some(SubTri {
            tri,
            prim: 7,
            z: order.map(|i| z[i]),
            inv_w: [1.0; 3],
            lambda: [Vec3::X, Vec3::Y, Vec3::Z],
        })
    }

    /// Each span's depths are `depth_at`'s bit for bit at `raster`'s
    /// pixels, in `raster`'s order: random triangles small to larger than
    /// the frame, over whole frames and over tiles, with depths that
    /// leave [0, 1] (so the clamp acts) and vertices near the exact form's
    /// limit (2^24 in fixed point, so far out of frame); the same through
    /// the per-pixel path.
    #[test]
    fn span_depths_are_depth_at_bit_for_bit() {
        let (w, h) = (301u32, 173u32);
        let mut next = uniform(0x9e37_79b9_7f4a_7c15);
        let (mut cases, mut pixels, mut far) = (0, 0usize, 0);
        for c in 0..600 {
            let scale = [2.0, 9.0, 60.0, 400.0, 60_000.0][c % 5];
            let (cx, cy) = (next(w as f32), next(h as f32));
            let mut v = [(0i64, 0i64); 3];
            for p in &mut v {
                *p = (
                    snap(cx + next(scale) - scale / 2.0),
                    snap(cy + next(scale) - scale / 2.0),
                );
            }
            let z = [next(1.4) - 0.2, next(1.4) - 0.2, next(1.0)];
            let Some(s) = sub(v.map(|p| p.0), v.map(|p| p.1), z, w, h) else {
                continue;
            };
            cases += 1;
            far += usize::from(s.tri.x.iter().any(|x| x.unsigned_abs() >= 1 << 22));
            for (rx0, ry0, rx1, ry1) in [(0, 0, w - 1, h - 1), (32, 64, 63, 95), (290, 0, 300, 31)]
            {
                let mut want = Vec::new();
                s.tri.raster(rx0, ry0, rx1, ry1, |x, y, e| {
                    want.push((x, y, depth_at(&s, e).to_bits()))
                });
                let mut got = Vec::new();
                for_each_span(&s, rx0, ry0, rx1, ry1, |x, y, depth| {
                    for (d, z) in depth.iter().enumerate() {
                        got.push((x + d as u32, y, z.to_bits()));
                    }
                });
                assert_eq!(got, want, "{:?} over ({rx0}, {ry0})-({rx1}, {ry1})", s.tri);
                let mut slow = Vec::new();
                per_pixel(&s, rx0, ry0, rx1, ry1, |x, y, depth| {
                    for (d, z) in depth.iter().enumerate() {
                        slow.push((x + d as u32, y, z.to_bits()));
                    }
                });
                assert_eq!(slow, want);
                pixels += want.len();
            }
        }
        assert!(
            cases > 400 && pixels > 100_000 && far > 20,
            "{cases} {pixels} {far}"
        );
    }
}
