//! Vertex stage and triangle setup on the CPU: transform to clip space,
//! homogeneous clipping, facing and culling, per-triangle and per-vertex
//! lighting (flat and Gouraud), and the screen triangles the rasterizer walks.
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
//! fuses them, and [`snap`] as llvmpipe snaps. Measured on lavapipe
//! (`tests/gpu.rs`): the CPU and GPU then cover the same pixels on the
//! shared glTF files, the presets and 280 random triangles, 240 of them
//! reaching past the frame's edges or across the camera plane (0 of
//! 273,794 pixels differ). The planes are what matters: with the x/y
//! planes at a 4x guard band instead, 11 pixels of those triangles
//! differed, as did one of AlphaBlendModeTest and one on a quad's diagonal. Reverting the
//! rounding details one at a time (plane order, nearer-end interpolation,
//! the fused transform, the snap) changed no pixel there: they are kept
//! because they are lavapipe's, not because a test needed each.

use super::raster::{snap, ScreenTri};
use crate::scene::{Light, Mesh, Scene, ShadingMode};
use crate::shading::illumination::{illuminate, Reflectance};
use crate::shading::interpolate::{orthonormal_tangent, tangent_frame};
use glam::{Mat4, Vec3, Vec4};
use rayon::prelude::*;

/// NDC bound a window coordinate is clamped to. After clipping every
/// vertex is within `[-1, 1]` up to rounding; the clamp only bounds the
/// fixed-point coordinates of a vertex whose `w` is too small for f32.
const NDC_BOUND: f32 = 2.0;

/// How a triangle is lit.
#[derive(Clone, Debug)]
pub enum Lighting {
    /// Unlit material: colour is the albedo.
    None,
    /// Flat: one reflectance for the whole triangle.
    Flat(Reflectance),
    /// Gouraud: one per vertex, interpolated in screen space.
    Gouraud([Reflectance; 3]),
    /// Phong: lit per fragment.
    PerFragment,
}

/// A triangle after setup, indexed by primitive id.
#[derive(Clone, Debug)]
pub struct Triangle {
    /// Mesh index.
    pub mesh: u32,
    /// Vertex indices in the mesh.
    pub verts: [u32; 3],
    /// Unit face normal, towards the viewer's side when the back face is shown.
    pub face: Vec3,
    /// Whether the back face is shown (normals flipped).
    pub flipped: bool,
    /// Lighting of this triangle.
    pub lighting: Lighting,
    /// Clip-space vertices (before clipping), for the texture coordinate's
    /// screen derivatives (`shading::interpolate::uv_derivatives`).
    pub clip: [Vec4; 3],
}

/// A screen triangle: a rasterizable piece of a (possibly clipped) triangle.
#[derive(Clone, Debug)]
pub struct SubTri {
    /// Edge functions and bounds.
    pub tri: ScreenTri,
    /// Primitive id of the original triangle.
    pub prim: u32,
    /// Depth (z/w) at the (reordered) vertices.
    pub z: [f32; 3],
    /// 1/w at the vertices.
    pub inv_w: [f32; 3],
    /// Barycentric coordinates of the vertices in the original triangle.
    pub lambda: [Vec3; 3],
}

/// A scene prepared for one view and size.
pub struct Prepared<'a> {
    /// The scene.
    pub scene: &'a Scene,
    /// Lights in use (the scene's or the defaults).
    pub lights: Vec<Light>,
    /// Eye position.
    pub eye: Vec3,
    /// World-to-view matrix.
    pub view: Mat4,
    /// Triangles by primitive id.
    pub tris: Vec<Option<Triangle>>,
    /// Screen triangles in primitive order.
    pub subs: Vec<SubTri>,
    /// For each primitive, the range of its screen triangles in `subs`.
    pub sub_range: Vec<(u32, u32)>,
    /// Per mesh: tangents (generated when needed and missing), else `None`.
    pub tangents: Vec<Option<Vec<Vec4>>>,
    /// First primitive id of each mesh.
    pub first_prim: Vec<u32>,
    /// Viewport width.
    pub width: u32,
    /// Viewport height.
    pub height: u32,
    /// Primitives that cannot be placed on screen in f32, with the `w` a
    /// clipped vertex rounded to, NaN when the clip-space coordinates
    /// overflowed (see `SetupCtx::setup`). Renders refuse a
    /// scene with any ([`Prepared::check_placeable`]) rather than drop them.
    pub unplaceable: Vec<(u32, f32)>,
}

#[derive(Clone, Copy)]
struct ClipVert {
    p: Vec4,
    lambda: Vec3,
    /// A vertex of the triangle, not one clipping made (their window
    /// coordinates round differently, see the module docs).
    original: bool,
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
fn outside_mask(clip: &[Vec4; 3]) -> u32 {
    (0..6)
        .filter(|&k| clip.iter().any(|&c| plane_dist(k, c) < 0.0))
        .fold(0, |m, k| m | (1 << k))
}

/// Clips `poly` against plane `k`. `Err` when a distance is NaN (a vertex
/// overflowed f32), which no plane can place.
fn clip_polygon(poly: &mut Vec<ClipVert>, scratch: &mut Vec<ClipVert>, k: u32) -> Result<(), ()> {
    scratch.clear();
    let n = poly.len();
    for i in 0..n {
        let (prev, cur) = (poly[i], poly[(i + 1) % n]);
        let (dp_prev, dp) = (plane_dist(k, prev.p), plane_dist(k, cur.p));
        if dp.is_nan() || dp_prev.is_nan() {
            return Err(());
        }
        let crosses = if dp_prev >= 0.0 {
            scratch.push(prev);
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
            scratch.push(ClipVert {
                p: base.p + (other.p - base.p) * t,
                lambda: base.lambda + (other.lambda - base.lambda) * t,
                original: false,
            });
        }
    }
    std::mem::swap(poly, scratch);
    Ok(())
}

/// Clips the triangle with clip-space vertices `clip` to the view volume:
/// the polygon, empty when nothing of it is in view. `Err(w)` when f32
/// cannot place it: a clipped vertex's `w` rounds to zero, a subnormal or
/// below (`w`), or a clip coordinate overflowed (NaN).
fn clip_triangle(clip: [Vec4; 3]) -> Result<Vec<ClipVert>, f32> {
    let mut poly: Vec<ClipVert> = [Vec3::X, Vec3::Y, Vec3::Z]
        .iter()
        .zip(clip)
        .map(|(&lambda, p)| ClipVert {
            p,
            lambda,
            original: true,
        })
        .collect();
    let mut scratch = Vec::with_capacity(9);
    let mut mask = outside_mask(&clip);
    while mask != 0 && poly.len() >= 3 {
        let k = mask.trailing_zeros();
        mask &= mask - 1;
        if clip_polygon(&mut poly, &mut scratch, k).is_err() {
            return Err(f32::NAN);
        }
    }
    if poly.len() < 3 {
        poly.clear();
        return Ok(poly);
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
    if let Some(v) = poly
        .iter()
        .find(|v| !(1.0 / v.p.w).is_finite() || v.p.w <= 0.0)
    {
        return Err(v.p.w);
    }
    Ok(poly)
}

/// The error for a scene whose triangle `tri` of mesh `mesh` (primitive
/// `prim`) cannot be placed, its clipped `w` being `w` (NaN: overflow), with
/// `count` such triangles in all.
fn unplaceable_error(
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

/// The placeability check of [`Prepared::check_placeable`] for a back end
/// that clips elsewhere (the GPU's hardware would draw what it can of such
/// a triangle, or drop it): transforms and clips every triangle as the CPU
/// does, nothing more. `width` and `height` give the aspect ratio.
pub fn check_scene_placeable(scene: &Scene, width: u32, height: u32) -> crate::Result<()> {
    let cam = scene.camera_or_framing();
    let vp = cam.projection(width as f32 / height as f32) * cam.view();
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
fn window_xy(p: Vec4, width: u32, height: u32, original: bool) -> (f32, f32, f32) {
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

/// Tangents for a mesh: from the file, else per-triangle from the UV
/// derivatives summed per vertex, else `None` (frames are then generated per
/// fragment from the normal).
pub fn generate_tangents(mesh: &Mesh) -> Option<Vec<Vec4>> {
    if let Some(t) = &mesh.tangents {
        return Some(t.clone());
    }
    let uvs = mesh.uvs.as_ref()?;
    let mut tan = vec![Vec3::ZERO; mesh.positions.len()];
    let mut bit = vec![Vec3::ZERO; mesh.positions.len()];
    for t in &mesh.indices {
        let [a, b, c] = t.map(|i| i as usize);
        let (e1, e2) = (
            mesh.positions[b] - mesh.positions[a],
            mesh.positions[c] - mesh.positions[a],
        );
        let (d1, d2) = (uvs[b] - uvs[a], uvs[c] - uvs[a]);
        let det = d1.x * d2.y - d2.x * d1.y;
        if det.abs() < 1e-20 {
            continue;
        }
        let r = 1.0 / det;
        let s = (e1 * d2.y - e2 * d1.y) * r;
        let u = (e2 * d1.x - e1 * d2.x) * r;
        for i in [a, b, c] {
            tan[i] += s;
            bit[i] += u;
        }
    }
    Some(
        tan.iter()
            .zip(&bit)
            .zip(&mesh.normals)
            .map(|((t, b), n)| {
                let (t, _) = tangent_frame(*n, *t, 1.0);
                let t = if t.is_finite() {
                    t
                } else {
                    orthonormal_tangent(*n)
                };
                let sign = if n.cross(t).dot(*b) < 0.0 { -1.0 } else { 1.0 };
                t.extend(sign)
            })
            .collect(),
    )
}

impl<'a> Prepared<'a> {
    /// Runs the vertex stage and triangle setup. `shading` overrides the
    /// materials' shading modes.
    pub fn new(
        scene: &'a Scene,
        width: u32,
        height: u32,
        shading: Option<ShadingMode>,
    ) -> Prepared<'a> {
        let cam = scene.camera_or_framing();
        let view = cam.view();
        let vp = cam.projection(width as f32 / height as f32) * view;
        let lights = if scene.lights.is_empty() {
            Scene::default_lights()
        } else {
            scene.lights.clone()
        };
        let tangents: Vec<_> = scene
            .meshes
            .iter()
            .map(|m| {
                if scene.materials[m.material].illumination.is_anisotropic() {
                    generate_tangents(m)
                } else {
                    None
                }
            })
            .collect();
        let mut first_prim = Vec::with_capacity(scene.meshes.len());
        let mut jobs = Vec::with_capacity(scene.triangle_count());
        for (mi, m) in scene.meshes.iter().enumerate() {
            first_prim.push(jobs.len() as u32);
            jobs.extend((0..m.indices.len()).map(|ti| (mi as u32, ti as u32)));
        }
        let ctx = SetupCtx {
            scene,
            vp,
            eye: cam.eye,
            lights: &lights,
            tangents: &tangents,
            width,
            height,
            shading,
        };
        let per_tri: Vec<SetupResult> = jobs
            .par_iter()
            .enumerate()
            .map(|(prim, &(mi, ti))| ctx.setup(prim as u32, mi, ti))
            .collect();
        let mut tris = Vec::with_capacity(per_tri.len());
        let mut subs = Vec::new();
        let mut sub_range = Vec::with_capacity(per_tri.len());
        let mut unplaceable = Vec::new();
        for (prim, r) in per_tri.into_iter().enumerate() {
            let (t, s) = r.unwrap_or_else(|w| {
                unplaceable.push((prim as u32, w));
                (None, Vec::new())
            });
            let start = subs.len() as u32;
            subs.extend(s);
            sub_range.push((start, subs.len() as u32));
            tris.push(t);
        }
        Prepared {
            scene,
            eye: cam.eye,
            view,
            lights,
            tris,
            subs,
            sub_range,
            tangents,
            first_prim,
            width,
            height,
            unplaceable,
        }
    }

    /// `Err` naming the first primitive that cannot be placed on screen in
    /// f32 (a clipped vertex's `w` rounds to zero, a subnormal or below:
    /// a near plane far too close for the scene's coordinates), and how many
    /// there are. Renders call it before drawing, so no triangle is dropped
    /// silently.
    pub fn check_placeable(&self) -> crate::Result<()> {
        let Some(&(prim, w)) = self.unplaceable.first() else {
            return Ok(());
        };
        let mesh = self.first_prim.partition_point(|&f| f <= prim) - 1;
        Err(unplaceable_error(
            self.scene,
            mesh,
            prim - self.first_prim[mesh],
            prim,
            w,
            self.unplaceable.len(),
        ))
    }

    /// The triangle of a screen triangle.
    #[inline]
    pub fn triangle(&self, sub: &SubTri) -> &Triangle {
        self.tris[sub.prim as usize]
            .as_ref()
            .expect("screen triangles exist only for set-up triangles")
    }

    /// Whether a screen triangle belongs to a translucent material.
    #[inline]
    pub fn is_translucent(&self, sub: &SubTri) -> bool {
        let t = self.triangle(sub);
        self.scene.materials[self.scene.meshes[t.mesh as usize].material].is_translucent()
    }
}

/// A triangle after setup (`None`: nothing of it in view or culled) and
/// its screen triangles, or the `w` that makes it unplaceable.
type SetupResult = Result<(Option<Triangle>, Vec<SubTri>), f32>;

struct SetupCtx<'s> {
    scene: &'s Scene,
    vp: Mat4,
    eye: Vec3,
    lights: &'s [Light],
    tangents: &'s [Option<Vec<Vec4>>],
    width: u32,
    height: u32,
    shading: Option<ShadingMode>,
}

impl SetupCtx<'_> {
    fn setup(&self, prim: u32, mi: u32, ti: u32) -> SetupResult {
        let mesh = &self.scene.meshes[mi as usize];
        let material = &self.scene.materials[mesh.material];
        let idx = mesh.indices[ti as usize];
        let pos = idx.map(|i| mesh.positions[i as usize]);
        let clip = pos.map(|p| self.vp * p.extend(1.0));
        let poly = clip_triangle(clip)?;
        if poly.is_empty() {
            return Ok((None, Vec::new()));
        }
        let screen: Vec<(i64, i64, f32, f32)> = poly
            .iter()
            .map(|v| {
                let (x, y, iw) = window_xy(v.p, self.width, self.height, v.original);
                (snap(x), snap(y), (v.p.z * iw).clamp(0.0, 1.0), iw)
            })
            .collect();
        let mut subs = Vec::new();
        let mut facing: Option<bool> = None;
        for k in 1..poly.len() - 1 {
            let vi = [0, k, k + 1];
            let Some((tri, order, front)) = ScreenTri::new(
                vi.map(|i| screen[i].0),
                vi.map(|i| screen[i].1),
                self.width,
                self.height,
            ) else {
                continue;
            };
            // All pieces of a clipped triangle share its orientation; the first decides.
            let front = *facing.get_or_insert(front);
            if !front && !material.double_sided {
                break;
            }
            let v = order.map(|o| vi[o]);
            subs.push(SubTri {
                tri,
                prim,
                z: v.map(|i| screen[i].2),
                inv_w: v.map(|i| screen[i].3),
                lambda: v.map(|i| poly[i].lambda),
            });
        }
        let Some(front) = facing else {
            return Ok((None, Vec::new()));
        };
        if subs.is_empty() {
            return Ok((None, Vec::new()));
        }
        let flipped = !front;
        let sign = if flipped { -1.0 } else { 1.0 };
        let face = (pos[1] - pos[0])
            .cross(pos[2] - pos[0])
            .try_normalize()
            .unwrap_or(Vec3::Z)
            * sign;
        let mode = self.shading.unwrap_or(material.shading);
        let lighting = if material.unlit {
            Lighting::None
        } else {
            let frame = |n: Vec3, vtx: Option<u32>| match (vtx, &self.tangents[mi as usize]) {
                (Some(i), Some(t)) => {
                    let t = t[i as usize];
                    tangent_frame(n, t.truncate(), t.w)
                }
                _ => tangent_frame(n, orthonormal_tangent(n), 1.0),
            };
            match mode {
                ShadingMode::Flat => {
                    let c = (pos[0] + pos[1] + pos[2]) / 3.0;
                    let v = (self.eye - c).try_normalize().unwrap_or(face);
                    let (t, b) = frame(face, None);
                    Lighting::Flat(illuminate(
                        &material.illumination,
                        self.lights,
                        c,
                        face,
                        t,
                        b,
                        v,
                    ))
                }
                ShadingMode::Gouraud => Lighting::Gouraud(std::array::from_fn(|k| {
                    // Renormalised as Phong shading does per fragment: the
                    // scene's normals need not be unit, and an unnormalised
                    // one (1e29 long, found by fuzzing) overflowed the
                    // reflection vector to inf - inf = NaN. Too long or
                    // too short to normalise: the face normal.
                    let n = (mesh.normals[idx[k] as usize] * sign)
                        .try_normalize()
                        .unwrap_or(face);
                    let v = (self.eye - pos[k]).try_normalize().unwrap_or(n);
                    let (t, b) = frame(n, Some(idx[k]));
                    illuminate(&material.illumination, self.lights, pos[k], n, t, b, v)
                })),
                ShadingMode::Phong => Lighting::PerFragment,
            }
        };
        Ok((
            Some(Triangle {
                mesh: mi,
                verts: idx,
                face,
                flipped,
                lighting,
                clip,
            }),
            subs,
        ))
    }
}
