//! Triangle setup on the CPU: the vertex stage of `vertex/` (view,
//! clipping, window transform, lighting) followed by what is the CPU's own,
//! snapping to the rasterizer's fixed point, facing and culling, and the
//! screen triangles the rasterizer walks, per primitive in parallel.

use super::raster::{snap, ScreenTri};
use crate::scene::{Light, Scene, ShadingMode};
use crate::vertex::clip::{clip_triangle, unplaceable_error, window_xy, MAX_POLY};
use crate::vertex::lighting::LightCtx;
use crate::vertex::{tangents, Triangle, View};
use glam::{Mat4, Vec3, Vec4};
use rayon::prelude::*;

pub use crate::vertex::Lighting;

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

impl<'a> Prepared<'a> {
    /// Runs the vertex stage and triangle setup. `shading` overrides the
    /// materials' shading modes.
    pub fn new(
        scene: &'a Scene,
        width: u32,
        height: u32,
        shading: Option<ShadingMode>,
    ) -> Prepared<'a> {
        let v = View::new(scene, width, height);
        let tangents = tangents::for_scene(scene);
        let mut first_prim = Vec::with_capacity(scene.meshes.len());
        let mut jobs = Vec::with_capacity(scene.triangle_count());
        for (mi, m) in scene.meshes.iter().enumerate() {
            first_prim.push(jobs.len() as u32);
            jobs.extend((0..m.indices.len()).map(|ti| (mi as u32, ti as u32)));
        }
        let ctx = SetupCtx {
            scene,
            vp: v.view_proj,
            eye: v.eye,
            lights: &v.lights,
            tangents: &tangents,
            width,
            height,
            shading,
        };
        // In chunks, each writing its screen triangles into one vector of
        // its own (not a vector per triangle: the allocations cost more than
        // the set-up), then joined in primitive order.
        let chunks: Vec<Chunk> = jobs
            .par_chunks(SETUP_CHUNK)
            .enumerate()
            .map(|(c, jobs)| {
                let mut out = Chunk {
                    tris: Vec::with_capacity(jobs.len()),
                    subs: Vec::with_capacity(jobs.len()),
                    counts: Vec::with_capacity(jobs.len()),
                    unplaceable: Vec::new(),
                };
                for (j, &(mi, ti)) in jobs.iter().enumerate() {
                    let prim = (c * SETUP_CHUNK + j) as u32;
                    let before = out.subs.len();
                    let t = ctx.setup(prim, mi, ti, &mut out.subs).unwrap_or_else(|w| {
                        out.subs.truncate(before);
                        out.unplaceable.push((prim, w));
                        None
                    });
                    out.counts.push((out.subs.len() - before) as u32);
                    out.tris.push(t);
                }
                out
            })
            .collect();
        let n_subs = chunks.iter().map(|c| c.subs.len()).sum();
        let mut tris = Vec::with_capacity(jobs.len());
        let mut subs = Vec::with_capacity(n_subs);
        let mut sub_range = Vec::with_capacity(jobs.len());
        let mut unplaceable = Vec::new();
        for c in chunks {
            for n in c.counts {
                let start = sub_range.last().map_or(0, |&(_, end)| end);
                sub_range.push((start, start + n));
            }
            subs.extend(c.subs);
            tris.extend(c.tris);
            unplaceable.extend(c.unplaceable);
        }
        Prepared {
            scene,
            eye: v.eye,
            view: v.view,
            lights: v.lights,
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

/// Triangles a set-up task takes at a time.
const SETUP_CHUNK: usize = 4096;

/// What one chunk of triangles set up: per triangle its [`Triangle`] and
/// the number of screen triangles it added to `subs`.
struct Chunk {
    tris: Vec<Option<Triangle>>,
    subs: Vec<SubTri>,
    counts: Vec<u32>,
    unplaceable: Vec<(u32, f32)>,
}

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
    /// Sets up triangle `ti` of mesh `mi` (primitive `prim`), appending its
    /// screen triangles to `subs`: the triangle (`None`: nothing of it in
    /// view, or culled), or the `w` that makes it unplaceable (the caller
    /// then drops what was appended).
    fn setup(
        &self,
        prim: u32,
        mi: u32,
        ti: u32,
        subs: &mut Vec<SubTri>,
    ) -> Result<Option<Triangle>, f32> {
        let mesh = &self.scene.meshes[mi as usize];
        let material = &self.scene.materials[mesh.material];
        let idx = mesh.indices[ti as usize];
        let pos = idx.map(|i| mesh.positions[i as usize]);
        let clip = pos.map(|p| self.vp * p.extend(1.0));
        let poly = clip_triangle(clip)?;
        if poly.is_empty() {
            return Ok(None);
        }
        let screen: smallvec::SmallVec<[(i64, i64, f32, f32); MAX_POLY]> = poly
            .iter()
            .map(|v| {
                let (x, y, iw) = window_xy(v.p, self.width, self.height, v.original);
                (snap(x), snap(y), (v.p.z * iw).clamp(0.0, 1.0), iw)
            })
            .collect();
        let first = subs.len();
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
            return Ok(None);
        };
        if subs.len() == first {
            return Ok(None);
        }
        let flipped = !front;
        let sign = if flipped { -1.0 } else { 1.0 };
        let face = (pos[1] - pos[0])
            .cross(pos[2] - pos[0])
            .try_normalize()
            .unwrap_or(Vec3::Z)
            * sign;
        let lighting = LightCtx {
            lights: self.lights,
            eye: self.eye,
            tangents: self.tangents[mi as usize].as_deref(),
            mode: self.shading.unwrap_or(material.shading),
        }
        .light(material, mesh, idx, pos, face, sign);
        Ok(Some(Triangle {
            mesh: mi,
            verts: idx,
            face,
            flipped,
            lighting,
            clip,
        }))
    }
}
