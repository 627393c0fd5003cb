//! Homogeneous clipping, the window transform and the placeability check:
//! the back-end-neutral half of turning a triangle into screen space (its
//! WGSL twin is `gpu/shaders/clip.wgsl`; the CPU snaps the result in
//! `cpu/setup.rs`, the GPU's hardware rasterizer clips by itself).
//!
//! Clipping is Sutherland-Hodgman in homogeneous coordinates against
//! Vulkan's view volume, `|x|, |y| <= w`, `0 <= z <= w`, which makes
//! triangles crossing the camera plane correct and keeps fixed-point
//! coordinates small. Every clipped vertex carries its barycentric
//! coordinates in the original triangle, interpolated linearly in clip
//! space, so attributes are always interpolated from the original three
//! vertices.
//!
//! In exact arithmetic clipping at the view volume or at any guard band
//! outside it covers the same pixels; in f32 a clipped vertex is rounded,
//! which moves its edges by a last bit and can flip a pixel centre that
//! lies within a 1/256-pixel step of them. Where Vulkan leaves that
//! rounding to the implementation, this file rounds as Mesa's draw module
//! and llvmpipe do (lavapipe is the GPU the tests run on; llvmpipe
//! enables a guard band only for a lone RGBA8/BGRA8 colour target without
//! depth, and every pass here binds an R8 dummy, RGBA32F or a depth
//! buffer instead): planes in Mesa's order (x, y, near,
//! far), only the planes some original vertex lies outside, each new
//! vertex interpolated from the edge's end nearer the plane, window
//! coordinates `x / w * s + t` rounded once per operation for new
//! vertices and fused (`mul_add`) for original ones, as llvmpipe's JIT
//! fuses them, and `cpu::raster::snap` as llvmpipe snaps. Measured on lavapipe
//! (`tests/gpu.rs`): the CPU and GPU then cover the same pixels on the
//! shared glTF files, the presets and 280 random triangles, 240 of them
//! reaching past the frame's edges or across the camera plane (0 of
//! 273,794 pixels differ). The planes are what matters: with the x/y
//! planes at a 4x guard band instead, 11 pixels of those triangles
//! differed, as did one of AlphaBlendModeTest and one on a quad's diagonal. Reverting the
//! rounding details one at a time (plane order, nearer-end interpolation,
//! the fused transform, the snap) changed no pixel there: they are kept
//! because they are lavapipe's, not because a test needed each.

use crate::scene::Scene;
use glam::{Vec3, Vec4};
use rayon::prelude::*;

/// NDC bound a window coordinate is clamped to. After clipping every
/// vertex is within `[-1, 1]` up to rounding; the clamp only bounds the
/// fixed-point coordinates of a vertex whose `w` is too small for f32.
pub const NDC_BOUND: f32 = 2.0;

/// A vertex of a clipped polygon.
#[derive(Clone, Copy)]
pub struct ClipVert {
    /// Clip-space position.
    pub p: Vec4,
    /// Barycentric coordinates in the original triangle.
    pub lambda: Vec3,
    /// A vertex of the triangle, not one clipping made (their window
    /// coordinates round differently, see the module docs).
    pub original: bool,
}

/// Signed distance of `p` to view-volume plane `k` (inside when `>= 0`),
/// planes in Mesa's order: `x <= w`, `x >= -w`, `y <= w`, `y >= -w`,
/// `z >= 0`, `z <= w`.
#[inline]
fn plane_dist(k: u32, p: Vec4) -> f32 {
    match k {
        0 => p.w - p.x,
        1 => p.x + p.w,
        2 => p.w - p.y,
        3 => p.y + p.w,
        4 => p.z,
        _ => p.w - p.z,
    }
}

/// The planes (bit `k` for plane `k`) that some of `clip` lies strictly
/// outside; NaN distances set no bit.
pub fn outside_mask(clip: &[Vec4; 3]) -> u32 {
    (0..6)
        .filter(|&k| clip.iter().any(|&c| plane_dist(k, c) < 0.0))
        .fold(0, |m, k| m | (1 << k))
}

/// The planes (bit `k` for plane `k`) that the vertex `p` lies strictly
/// outside; NaN distances set no bit. A triangle's [`outside_mask`] is the
/// bitwise or of its vertices' codes.
#[inline]
pub fn outcode(p: Vec4) -> u32 {
    (0..6)
        .filter(|&k| plane_dist(k, p) < 0.0)
        .fold(0, |m, k| m | (1 << k))
}

/// Whether f32 can place the clipped vertex at `p` (what
/// [`clip_triangle_into`] checks of every vertex of its polygon): `1 / w`
/// finite and `w` positive.
#[inline]
pub fn placeable(p: Vec4) -> bool {
    (1.0 / p.w).is_finite() && p.w > 0.0
}

/// Most vertices a clipped triangle can have: each of the six planes adds
/// at most one to a convex polygon (3 + 6).
pub const MAX_POLY: usize = 9;

/// A clipped polygon, on the stack up to [`MAX_POLY`] vertices: the
/// vertex stage clips every triangle of a frame, and a heap allocation per
/// triangle cost more than the clipping itself. In f32 a clipped polygon
/// need not be exactly convex, so a plane could add more than one vertex;
/// such a polygon spills to the heap rather than fail.
pub type Polygon = smallvec::SmallVec<[ClipVert; MAX_POLY]>;

/// Clips `poly` against plane `k` into `out`. `Err` when a distance is NaN
/// (a vertex overflowed f32), which no plane can place.
fn clip_polygon(poly: &Polygon, out: &mut Polygon, k: u32) -> Result<(), ()> {
    out.clear();
    let n = poly.len();
    for i in 0..n {
        let (prev, cur) = (poly[i], poly[(i + 1) % n]);
        let (dp_prev, dp) = (plane_dist(k, prev.p), plane_dist(k, cur.p));
        if dp.is_nan() || dp_prev.is_nan() {
            return Err(());
        }
        let crosses = if dp_prev >= 0.0 {
            out.push(prev);
            dp < 0.0
        } else {
            dp >= 0.0
        };
        if crosses {
            // From the end nearer the plane (the inside end on a tie),
            // whichever way the polygon walks the edge: an edge two
            // triangles share is clipped to the same point in both (no
            // crack, no double coverage), the point Mesa's clipper finds.
            let denom = dp - dp_prev;
            let (base, other, t) = if dp < 0.0 {
                if -dp < dp_prev {
                    (cur, prev, dp / denom)
                } else {
                    (prev, cur, -dp_prev / denom)
                }
            } else if -dp_prev < dp {
                (prev, cur, -dp_prev / denom)
            } else {
                (cur, prev, dp / denom)
            };
            out.push(ClipVert {
                p: base.p + (other.p - base.p) * t,
                lambda: base.lambda + (other.lambda - base.lambda) * t,
                original: false,
            });
        }
    }
    Ok(())
}

/// Clips the triangle with clip-space vertices `clip` to the view volume:
/// the polygon, empty when nothing of it is in view. `Err(w)` when f32
/// cannot place it: a clipped vertex's `w` rounds to zero, a subnormal or
/// below (`w`), or a clip coordinate overflowed (NaN).
pub fn clip_triangle(clip: [Vec4; 3]) -> Result<Polygon, f32> {
    let mut poly = Polygon::new();
    clip_triangle_into(clip, &mut poly)?;
    Ok(poly)
}

/// [`clip_triangle`] into `poly` (cleared first), for the vertex stage's
/// loop: a polygon is some 440 bytes, and moving one out per triangle
/// cost more than clipping.
pub fn clip_triangle_into(clip: [Vec4; 3], poly: &mut Polygon) -> Result<(), f32> {
    poly.clear();
    for (lambda, p) in [Vec3::X, Vec3::Y, Vec3::Z].into_iter().zip(clip) {
        poly.push(ClipVert {
            p,
            lambda,
            original: true,
        });
    }
    let mut mask = outside_mask(&clip);
    if mask != 0 {
        // Ping-pong between `poly` and `scratch`, copying back at the end
        // when the result lies in `scratch`.
        let mut scratch = Polygon::new();
        let mut in_poly = true;
        while mask != 0 && (if in_poly { poly.len() } else { scratch.len() }) >= 3 {
            let k = mask.trailing_zeros();
            mask &= mask - 1;
            let clipped = if in_poly {
                clip_polygon(poly, &mut scratch, k)
            } else {
                clip_polygon(&scratch, poly, k)
            };
            if clipped.is_err() {
                return Err(f32::NAN);
            }
            in_poly = !in_poly;
        }
        if !in_poly {
            poly.clear();
            poly.extend_from_slice(&scratch);
        }
    }
    if poly.len() < 3 {
        poly.clear();
        return Ok(());
    }
    // Clipping bounds `|x|, |y| <= w` and `w >= znear` exactly, but not in
    // f32: a vertex interpolated onto the near plane can round to a
    // subnormal, zero or negative `w` (a `znear` near 1e-38, or cancellation
    // in a triangle that crosses the camera plane with coordinates some 1e7
    // times `znear`), whose `1 / w` is infinite or meaningless and whose NDC
    // is far out, which overflowed the rasterizer's i64 edge functions (found
    // by fuzzing). f32 cannot place such a vertex: the triangle is reported
    // (`unplaceable`) and the render refused, never drawn without it.
    // Otherwise NDC is clamped to `NDC_BOUND`, which moves no vertex
    // clipping left.
    if let Some(v) = poly.iter().find(|v| !placeable(v.p)) {
        return Err(v.p.w);
    }
    Ok(())
}

/// The error for a scene whose triangle `tri` of mesh `mesh` (primitive
/// `prim`) cannot be placed, its clipped `w` being `w` (NaN: overflow), with
/// `count` such triangles in all.
pub fn unplaceable_error(
    scene: &Scene,
    mesh: usize,
    tri: u32,
    prim: u32,
    w: f32,
    count: usize,
) -> crate::Error {
    let cam = scene.camera_or_framing();
    let why = if w.is_nan() {
        "its clip-space coordinates overflow f32 (a vertex too far from the camera \
         for the projection); move the geometry closer or scale the scene down"
            .to_string()
    } else {
        format!(
            "clipped to the near plane (znear = {:e}) a vertex's w rounds to {w:e}; move \
             the near plane out or the geometry away from the camera plane",
            cam.znear
        )
    };
    crate::Error::InvalidScene {
        location: format!(
            "mesh {mesh} (\"{}\") triangle {tri} (primitive {prim})",
            scene.meshes[mesh].name
        ),
        message: format!("cannot be placed on screen in f32: {why} ({count} triangle(s) in all)"),
    }
}

/// The placeability check of `cpu::setup::Prepared::check_placeable` for a back end
/// that clips elsewhere (the GPU's hardware would draw what it can of such
/// a triangle, or drop it): transforms and clips every triangle as the CPU
/// does, nothing more. `width` and `height` give the aspect ratio.
pub fn check_scene_placeable(scene: &Scene, width: u32, height: u32) -> crate::Result<()> {
    let vp = super::View::new(scene, width, height).view_proj;
    let mut first: Option<(usize, u32, u32, f32)> = None;
    let mut count = 0;
    let mut prim = 0u32;
    for (mi, m) in scene.meshes.iter().enumerate() {
        let bad: Vec<(u32, f32)> = m
            .indices
            .par_iter()
            .enumerate()
            .filter_map(|(ti, idx)| {
                let clip = idx.map(|i| vp * m.positions[i as usize].extend(1.0));
                if outside_mask(&clip) == 0 {
                    return None;
                }
                clip_triangle(clip).err().map(|w| (ti as u32, w))
            })
            .collect();
        if let (None, Some(&(ti, w))) = (first, bad.first()) {
            first = Some((mi, ti, prim + ti, w));
        }
        count += bad.len();
        prim += m.indices.len() as u32;
    }
    match first {
        Some((mesh, tri, prim, w)) => Err(unplaceable_error(scene, mesh, tri, prim, w, count)),
        None => Ok(()),
    }
}

/// Window coordinates (pixels, y down) of clip-space `p`: Vulkan's
/// viewport transform `x_d * s + t` with wgpu's flipped viewport
/// (`s_y = -h / 2`), fused for an original vertex, see the module docs;
/// and `1 / w`.
#[inline]
pub fn window_xy(p: Vec4, width: u32, height: u32, original: bool) -> (f32, f32, f32) {
    let iw = 1.0 / p.w;
    let (nx, ny) = (
        (p.x * iw).clamp(-NDC_BOUND, NDC_BOUND),
        (p.y * iw).clamp(-NDC_BOUND, NDC_BOUND),
    );
    let (sx, tx) = (width as f32 * 0.5, width as f32 * 0.5);
    let (sy, ty) = (height as f32 * -0.5, height as f32 * 0.5);
    if original {
        (nx.mul_add(sx, tx), ny.mul_add(sy, ty), iw)
    } else {
        (nx * sx + tx, ny * sy + ty, iw)
    }
}
