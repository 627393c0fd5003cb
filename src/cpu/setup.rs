//! Triangle setup on the CPU: the vertex stage of `vertex/` (view,
//! clipping, window transform, lighting) followed by what is the CPU's own,
//! snapping to the rasterizer's fixed point, facing and culling, and the
//! screen triangles the rasterizer walks, per primitive in parallel.

use super::memory::advise_huge_pages;
use super::raster::{snap, ScreenTri};
use crate::scene::{Light, Scene, ShadingMode};
use crate::shading::illumination::{prepare_lights, PreparedLight};
use crate::vertex::clip::{
    clip_triangle_into, outcode, placeable, unplaceable_error, window_xy, Polygon, MAX_POLY,
};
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

impl SubTri {
    /// What fills a screen-triangle slot that no id reaches.
    fn placeholder() -> SubTri {
        SubTri {
            tri: ScreenTri::empty(),
            prim: u32::MAX,
            z: [0.0; 3],
            inv_w: [0.0; 3],
            lambda: [Vec3::ZERO; 3],
        }
    }
}

/// A scene prepared for one view and size.
pub struct Prepared<'a> {
    /// The scene.
    pub scene: &'a Scene,
    /// Lights in use (the scene's or the defaults).
    pub lights: Vec<Light>,
    /// The same, prepared for per-fragment lighting.
    pub prepared_lights: Vec<PreparedLight>,
    /// Eye position.
    pub eye: Vec3,
    /// World-to-view matrix.
    pub view: Mat4,
    /// World-to-clip matrix.
    pub view_proj: Mat4,
    /// Triangles by primitive id.
    pub tris: Tris,
    /// Screen triangles in primitive order, by id.
    pub subs: SubTris,
    /// For each primitive, the range of its screen triangles' ids.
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
    /// The first primitive of a set-up chunk whose screen triangles did
    /// not fit its id range (only degenerate clipping can do that; the
    /// render is refused).
    pub overfull: Option<u32>,
}

/// Screen-triangle ids: chunk `c`'s `k`-th screen triangle has id
/// `c << SUB_SHIFT | k`, so ids increase in primitive order (the sort keys'
/// tie-break needs that) whatever the number of screen triangles each
/// chunk made.
pub const SUB_SHIFT: u32 = 15;
/// Screen triangles a chunk can hold: 8 per triangle, above the 7 that
/// clipping a triangle to six planes can make (a convex polygon of at most
/// 9 vertices, fanned).
const SUB_CAP: usize = 1 << SUB_SHIFT;

/// Screen triangles by id ([`SUB_SHIFT`]). Set-up chunk `c` owns the
/// `slots` entries of `main` from `c * SETUP_CHUNK` on, one per triangle it
/// sets up (one contiguous buffer for the frame, advised huge pages: see
/// `cpu::memory`), of which its first `counts[c]` hold its screen
/// triangles; those past its slots (clipping made more than one per
/// triangle on average) are in `over[c]`. Slots past a chunk's count hold
/// a placeholder that no id reaches.
pub struct SubTris {
    main: Vec<SubTri>,
    counts: Vec<u32>,
    over: Vec<Vec<SubTri>>,
}

impl SubTris {
    /// Every id, in primitive order.
    pub fn ids(&self) -> impl Iterator<Item = u32> + Clone + '_ {
        self.counts.iter().enumerate().flat_map(|(c, &n)| {
            let base = (c as u32) << SUB_SHIFT;
            (0..n.min(SUB_CAP as u32)).map(move |k| base | k)
        })
    }

    /// The number of screen triangles.
    pub fn count(&self) -> usize {
        self.counts.iter().map(|&n| n as usize).sum()
    }

    /// Chunk `c`'s slots in `main`.
    #[inline]
    fn slots(&self, c: usize) -> usize {
        (self.main.len() - c * SETUP_CHUNK).min(SETUP_CHUNK)
    }
}

impl std::ops::Index<usize> for SubTris {
    type Output = SubTri;
    #[inline]
    fn index(&self, id: usize) -> &SubTri {
        let (c, k) = (id >> SUB_SHIFT, id & (SUB_CAP - 1));
        // In chunk c's slots when k is below both its share and the end.
        if k < SETUP_CHUNK {
            if let Some(sub) = self.main.get(c * SETUP_CHUNK + k) {
                return sub;
            }
        }
        &self.over[c][k - self.slots(c)]
    }
}

/// Set-up triangles by primitive id (one contiguous buffer, advised huge
/// pages).
pub struct Tris(Vec<Option<Triangle>>);

impl Tris {
    /// The number of primitives.
    pub fn len(&self) -> usize {
        self.0.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }

    /// Every primitive's triangle, in primitive order.
    pub fn iter(&self) -> impl Iterator<Item = &Option<Triangle>> + '_ {
        self.0.iter()
    }
}

impl std::ops::Index<usize> for Tris {
    type Output = Option<Triangle>;
    #[inline]
    fn index(&self, prim: usize) -> &Option<Triangle> {
        &self.0[prim]
    }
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
        let vertices = vertex_pass(scene, v.view_proj, width, height);
        let ctx = SetupCtx::new(scene, &v, &vertices, &tangents, (width, height), shading);
        // In chunks, each writing its triangles and one screen triangle per
        // triangle into its own part of two buffers allocated once for the
        // frame (a vector per triangle cost more in allocations than the
        // set-up; a vector per chunk, joined afterwards, cost as much again
        // in the copy; kept per chunk, they were too small for huge pages),
        // and what clipping adds beyond into a vector of its own.
        let n = jobs.len();
        let mut tris: Vec<Option<Triangle>> = Vec::with_capacity(n);
        let mut main: Vec<SubTri> = Vec::with_capacity(n);
        advise_huge_pages(tris.spare_capacity_mut());
        advise_huge_pages(main.spare_capacity_mut());
        let chunks: Vec<Chunk> = jobs
            .par_chunks(SETUP_CHUNK)
            .zip(tris.spare_capacity_mut()[..n].par_chunks_mut(SETUP_CHUNK))
            .zip(main.spare_capacity_mut()[..n].par_chunks_mut(SETUP_CHUNK))
            .enumerate()
            .map(|(c, ((jobs, tri_slots), sub_slots))| {
                let mut out = Chunk {
                    count: 0,
                    over: Vec::new(),
                    ranges: Vec::with_capacity(jobs.len()),
                    unplaceable: Vec::new(),
                };
                // Chunks past the id space lose their high bits here; they
                // are refused (`overfull`) before anything is drawn.
                let base = (c as u32) << SUB_SHIFT;
                let mut made = smallvec::SmallVec::<[SubTri; MAX_POLY]>::new();
                let (mut count, mut over) = (0, Vec::new());
                for (j, &(mi, ti)) in jobs.iter().enumerate() {
                    let prim = (c * SETUP_CHUNK + j) as u32;
                    let before = count;
                    let mut emit = |sub: SubTri| {
                        match sub_slots.get_mut(count) {
                            Some(slot) => {
                                slot.write(sub);
                            }
                            None => over.push(sub),
                        }
                        count += 1;
                    };
                    let t = ctx
                        .setup(prim, mi, ti, &mut made, &mut emit)
                        .unwrap_or_else(|w| {
                            out.unplaceable.push((prim, w));
                            None
                        });
                    // Ids past the chunk's range are not made: the chunk
                    // is reported instead (`check_placeable`).
                    let id = |n: usize| base + n.min(SUB_CAP) as u32;
                    out.ranges.push((id(before), id(count)));
                    tri_slots[j].write(t);
                }
                (out.count, out.over) = (count, over);
                for slot in sub_slots.iter_mut().skip(out.count) {
                    slot.write(SubTri::placeholder());
                }
                out
            })
            .collect();
        // SAFETY: the zipped `par_chunks_mut` above split the first `n`
        // slots of each buffer's spare capacity into the chunks of `jobs`
        // (the same chunk size, so the same lengths), and each chunk wrote
        // every slot of its share: `tri_slots[j]` for each of its jobs, and
        // every `sub_slots` entry, a screen triangle or a placeholder. So
        // elements 0..n of both are initialized. (A panic in a chunk
        // propagates out of `collect` before this line: the vectors then
        // drop with length 0, leaking nothing that needs a destructor.)
        unsafe {
            tris.set_len(n);
            main.set_len(n);
        }
        let mut counts = Vec::with_capacity(chunks.len());
        let mut over = Vec::with_capacity(chunks.len());
        let mut sub_range = Vec::with_capacity(n);
        let mut unplaceable = Vec::new();
        let mut overfull = None;
        for (c, chunk) in chunks.into_iter().enumerate() {
            let ids_left = c < 1 << (32 - SUB_SHIFT);
            if (chunk.count > SUB_CAP || !ids_left) && overfull.is_none() {
                overfull = Some((c * SETUP_CHUNK) as u32);
            }
            sub_range.extend(chunk.ranges);
            counts.push(chunk.count.min(u32::MAX as usize) as u32);
            over.push(chunk.over);
            unplaceable.extend(chunk.unplaceable);
        }
        let tris = Tris(tris);
        let subs = SubTris { main, counts, over };
        Prepared {
            scene,
            eye: v.eye,
            view: v.view,
            view_proj: v.view_proj,
            prepared_lights: prepare_lights(&v.lights),
            lights: v.lights,
            tris,
            subs,
            sub_range,
            tangents,
            first_prim,
            width,
            height,
            unplaceable,
            overfull,
        }
    }

    /// `Err` naming the first primitive that cannot be placed on screen in
    /// f32 (a clipped vertex's `w` rounds to zero, a subnormal or below:
    /// a near plane far too close for the scene's coordinates), and how many
    /// there are. Renders call it before drawing, so no triangle is dropped
    /// silently.
    pub fn check_placeable(&self) -> crate::Result<()> {
        if let Some(prim) = self.overfull {
            return Err(overfull_error(prim));
        }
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

/// What one chunk of triangles set up besides what it wrote into the
/// frame's buffers: its number of screen triangles, those past its slots,
/// and per triangle the range of ids of its screen triangles.
struct Chunk {
    count: usize,
    over: Vec<SubTri>,
    ranges: Vec<(u32, u32)>,
    unplaceable: Vec<(u32, f32)>,
}

/// A vertex as the set-up sees it, worked out once per vertex instead of
/// once per triangle using it (each vertex of a closed mesh is in about
/// six triangles): its snapped window position, depth and `1 / w` as an
/// original vertex (what `SetupCtx::clipped` computes for the vertices of
/// a triangle that needs no clipping, by the same expressions).
///
/// `in_view` tells that the vertex lies inside every plane of the view
/// volume ([`outcode`] 0), f32 can place it ([`placeable`]) and its
/// snapped position fits `i32` (`ScreenTri` narrows to it; a vertex in
/// view always does). Where it is false only that is meaningful: a
/// triangle using the vertex is clipped from its clip-space positions.
#[derive(Clone, Copy, Debug)]
struct SetupVertex {
    x: i32,
    y: i32,
    z: f32,
    inv_w: f32,
    in_view: bool,
}

impl SetupVertex {
    /// The vertex at world position `p`.
    #[inline]
    fn new(vp: Mat4, p: Vec3, width: u32, height: u32) -> SetupVertex {
        let clip = vp * p.extend(1.0);
        let (x, y, iw) = window_xy(clip, width, height, true);
        let (x, y) = (i32::try_from(snap(x)).ok(), i32::try_from(snap(y)).ok());
        SetupVertex {
            x: x.unwrap_or(0),
            y: y.unwrap_or(0),
            z: (clip.z * iw).clamp(0.0, 1.0),
            inv_w: iw,
            in_view: outcode(clip) == 0 && placeable(clip) && x.is_some() && y.is_some(),
        }
    }
}

/// The vertex pass: per mesh, every vertex's [`SetupVertex`], in parallel;
/// `None` for a mesh with more than three vertices per triangle (most of
/// them unused: its triangles work out their own).
fn vertex_pass(scene: &Scene, vp: Mat4, width: u32, height: u32) -> Vec<Option<Vec<SetupVertex>>> {
    scene
        .meshes
        .par_iter()
        .map(|m| {
            (m.positions.len() <= 3 * m.indices.len()).then(|| {
                m.positions
                    .par_iter()
                    .with_min_len(4096)
                    .map(|&p| SetupVertex::new(vp, p, width, height))
                    .collect()
            })
        })
        .collect()
}

struct SetupCtx<'s> {
    scene: &'s Scene,
    /// Per mesh, its vertices' [`SetupVertex`] (`vertex_pass`).
    vertices: &'s [Option<Vec<SetupVertex>>],
    vp: Mat4,
    eye: Vec3,
    lights: &'s [Light],
    tangents: &'s [Option<Vec<Vec4>>],
    width: u32,
    height: u32,
    shading: Option<ShadingMode>,
}

impl<'s> SetupCtx<'s> {
    /// The context for `scene` seen by `view` at `size`.
    fn new(
        scene: &'s Scene,
        view: &'s View,
        vertices: &'s [Option<Vec<SetupVertex>>],
        tangents: &'s [Option<Vec<Vec4>>],
        (width, height): (u32, u32),
        shading: Option<ShadingMode>,
    ) -> SetupCtx<'s> {
        SetupCtx {
            scene,
            vertices,
            vp: view.view_proj,
            eye: view.eye,
            lights: &view.lights,
            tangents,
            width,
            height,
            shading,
        }
    }

    /// Sets up triangle `ti` of mesh `mi` (primitive `prim`), handing its
    /// screen triangles to `emit` in order (`subs` is scratch for a clipped
    /// one's): the triangle (`None`: nothing of it in view, or culled), or
    /// the `w` that makes it unplaceable (then nothing was emitted).
    fn setup(
        &self,
        prim: u32,
        mi: u32,
        ti: u32,
        subs: &mut smallvec::SmallVec<[SubTri; MAX_POLY]>,
        emit: &mut impl FnMut(SubTri),
    ) -> Result<Option<Triangle>, f32> {
        let mesh = &self.scene.meshes[mi as usize];
        let material = &self.scene.materials[mesh.material];
        let idx = mesh.indices[ti as usize];
        let pos = idx.map(|i| mesh.positions[i as usize]);
        // (Indexed one by one: `idx.map` with the lookup called a closure
        // per vertex.)
        let [a, b, c] = [idx[0] as usize, idx[1] as usize, idx[2] as usize];
        let vs = match &self.vertices[mi as usize] {
            Some(vs) => [vs[a], vs[b], vs[c]],
            None => {
                let at = |p: Vec3| SetupVertex::new(self.vp, p, self.width, self.height);
                [at(pos[0]), at(pos[1]), at(pos[2])]
            }
        };
        let front = if vs.iter().all(|v| v.in_view) {
            // In view whole: clipping would return the three vertices as
            // they are (`clip_triangle_into` clips at the planes some
            // vertex lies outside, and checks each vertex's `w`), and
            // their window positions are the vertex pass's.
            let Some((sub, front)) = self.screen_triangle(prim, &vs, material.double_sided) else {
                return Ok(None);
            };
            emit(sub);
            front
        } else {
            subs.clear();
            let clip = pos.map(|p| self.vp * p.extend(1.0));
            let facing = self.clipped(prim, clip, subs, material.double_sided)?;
            let Some(front) = facing.filter(|_| !subs.is_empty()) else {
                return Ok(None);
            };
            subs.drain(..).for_each(&mut *emit);
            front
        };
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
        }))
    }

    /// The screen triangle of a triangle that needs no clipping and whether
    /// it faces the viewer; `None` when it covers no pixel centre, has no
    /// area or is culled. What [`SetupCtx::clipped`] makes of a polygon of
    /// the three original vertices.
    #[inline]
    fn screen_triangle(
        &self,
        prim: u32,
        vs: &[SetupVertex; 3],
        double_sided: bool,
    ) -> Option<(SubTri, bool)> {
        let (tri, order, front) = ScreenTri::new(
            vs.map(|v| i64::from(v.x)),
            vs.map(|v| i64::from(v.y)),
            self.width,
            self.height,
        )?;
        const LAMBDA: [Vec3; 3] = [Vec3::X, Vec3::Y, Vec3::Z];
        (front || double_sided).then(|| {
            let sub = SubTri {
                tri,
                prim,
                z: order.map(|o| vs[o].z),
                inv_w: order.map(|o| vs[o].inv_w),
                lambda: order.map(|o| LAMBDA[o]),
            };
            (sub, front)
        })
    }

    /// Clips the triangle with clip-space vertices `clip` and appends the
    /// fan of screen triangles of its polygon to `subs` (all or none: the
    /// first piece's facing decides for all, and a culled one ends it);
    /// whether it faces the viewer (`None`: nothing in view or no piece
    /// with area), or the `w` that makes it unplaceable.
    fn clipped(
        &self,
        prim: u32,
        clip: [Vec4; 3],
        subs: &mut smallvec::SmallVec<[SubTri; MAX_POLY]>,
        double_sided: bool,
    ) -> Result<Option<bool>, f32> {
        let mut poly = Polygon::new();
        clip_triangle_into(clip, &mut poly)?;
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
            if !front && !double_sided {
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
        Ok(facing)
    }
}

/// The error for the set-up chunk starting at primitive `prim` whose
/// screen triangles do not fit its id range (`SUB_CAP`), or which lies past
/// the id space altogether.
fn overfull_error(prim: u32) -> crate::Error {
    let numbered = SETUP_CHUNK << (32 - SUB_SHIFT);
    crate::Error::InvalidScene {
        location: format!("primitives {prim} to {}", prim as usize + SETUP_CHUNK - 1),
        message: if prim as usize >= numbered {
            format!("the CPU rasterizer numbers at most {numbered} triangles")
        } else {
            format!(
                "clipping these {SETUP_CHUNK} triangles made more than {SUB_CAP} \
                 screen triangles, more than convex clipping can (7 each): degenerate \
                 geometry the rasterizer cannot place"
            )
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::presets;

    /// Screen-triangle ids span several set-up chunks (spheres:count=8 has
    /// 18,432 triangles, 5 chunks): they increase in primitive order, each
    /// primitive's range holds exactly its own screen triangles, and
    /// indexing finds them, so the sort keys' tie-break is as it was with
    /// one vector.
    #[test]
    fn ids_increase_in_primitive_order_across_chunks() {
        let scene = presets::build("spheres:count=8").unwrap();
        let prep = Prepared::new(&scene, 96, 64, None);
        prep.check_placeable().unwrap();
        let ids: Vec<u32> = prep.subs.ids().collect();
        assert_eq!(ids.len(), prep.subs.count());
        assert!(
            ids.len() > 2 * SETUP_CHUNK,
            "{} screen triangles",
            ids.len()
        );
        assert!(ids.windows(2).all(|w| w[0] < w[1]));
        assert!(ids
            .windows(2)
            .all(|w| prep.subs[w[0] as usize].prim <= prep.subs[w[1] as usize].prim));
        assert!(ids.iter().any(|&id| id >> SUB_SHIFT >= 2));
        let mut seen = 0;
        for (prim, &(a, b)) in prep.sub_range.iter().enumerate() {
            for id in a..b {
                assert_eq!(prep.subs[id as usize].prim, prim as u32);
                assert_eq!(
                    prep.tris[prim].as_ref().unwrap().mesh,
                    prep.triangle(&prep.subs[id as usize]).mesh
                );
            }
            seen += (b - a) as usize;
            assert_eq!(prep.tris[prim].is_some(), b > a, "primitive {prim}");
        }
        assert_eq!(seen, ids.len());
        assert_eq!(prep.tris.len(), scene.triangle_count());
        assert!(!prep.tris.is_empty());
        let visible = prep.tris.iter().flatten().count();
        assert_eq!(visible, prep.sub_range.iter().filter(|r| r.1 > r.0).count());
        assert!(visible > SETUP_CHUNK, "{visible} visible triangles");
        let in_order: Vec<_> = prep
            .tris
            .iter()
            .map(|t| t.as_ref().map(|t| (t.mesh, t.verts)))
            .collect();
        let indexed: Vec<_> = (0..prep.tris.len())
            .map(|p| prep.tris[p].as_ref().map(|t| (t.mesh, t.verts)))
            .collect();
        assert_eq!(in_order, indexed, "`iter` is primitive order");
    }

    /// The vertex pass's shortcut for a triangle in view (no clipping, the
    /// window positions worked out once per vertex) makes the screen
    /// triangle clipping makes of it, field for field, and the same facing
    /// and culling; and the shortcut is taken for exactly the triangles
    /// that need no clipping. Scenes with triangles across the frame's
    /// edges and the near plane (a camera inside a sphere cluster, `far`),
    /// both single and double sided, at two sizes.
    #[test]
    fn triangles_in_view_set_up_as_clipping_sets_them_up() {
        let mut close = presets::build("spheres:count=8").unwrap();
        let cam = close.camera_or_framing();
        // The eye inside the cluster, near and far planes through it: some
        // vertices in the frame lie in front of the near plane or past the
        // far one.
        let dist = (cam.eye - cam.target).length();
        close.camera = Some(crate::scene::Camera {
            eye: cam.target + (cam.eye - cam.target) * 0.3,
            znear: 0.1 * dist,
            zfar: 0.5 * dist,
            ..cam
        });
        let far = presets::build("far").unwrap();
        let mut two_sided = close.clone();
        for m in &mut two_sided.materials {
            m.double_sided = true;
        }
        let (mut shortcut, mut clipped_only, mut culled, mut depth_cut) = (0, 0, 0, 0);
        for (scene, w, h) in [
            (&close, 96, 64),
            (&close, 301, 173),
            (&two_sided, 128, 128),
            (&far, 97, 61),
        ] {
            let v = View::new(scene, w, h);
            let tangents = tangents::for_scene(scene);
            let vertices = vertex_pass(scene, v.view_proj, w, h);
            let ctx = SetupCtx::new(scene, &v, &vertices, &tangents, (w, h), None);
            for (mi, m) in scene.meshes.iter().enumerate() {
                let sided = scene.materials[m.material].double_sided;
                for (ti, idx) in m.indices.iter().enumerate() {
                    let vs = idx.map(|i| vertices[mi].as_ref().unwrap()[i as usize]);
                    let clip = idx.map(|i| v.view_proj * m.positions[i as usize].extend(1.0));
                    let in_view = clip.iter().all(|&c| outcode(c) == 0 && placeable(c));
                    depth_cut += clip
                        .iter()
                        .any(|c| c.x.abs() <= c.w && c.y.abs() <= c.w && (c.z < 0.0 || c.z > c.w))
                        as usize;
                    assert_eq!(vs.iter().all(|v| v.in_view), in_view, "mesh {mi} tri {ti}");
                    if !in_view {
                        clipped_only += 1;
                        continue;
                    }
                    let mut subs = smallvec::SmallVec::new();
                    let facing = ctx.clipped(7, clip, &mut subs, sided).unwrap();
                    let fast = ctx.screen_triangle(7, &vs, sided);
                    match (&fast, facing) {
                        (Some((sub, front)), Some(f)) => {
                            assert_eq!(*front, f);
                            assert_eq!(subs.len(), 1, "mesh {mi} tri {ti}");
                            assert_eq!(format!("{sub:?}"), format!("{:?}", subs[0]));
                            shortcut += 1;
                        }
                        (None, _) => {
                            assert!(subs.is_empty(), "mesh {mi} tri {ti}: {facing:?}");
                            culled += 1;
                        }
                        (Some(_), None) => panic!("mesh {mi} tri {ti}: only the shortcut made one"),
                    }
                }
            }
        }
        // Each kind occurs often enough to mean something.
        assert!(shortcut > 10_000, "{shortcut} in view");
        assert!(clipped_only > 1_000, "{clipped_only} clipped");
        assert!(culled > 1_000, "{culled} culled or empty");
        assert!(
            depth_cut > 100,
            "{depth_cut} cut by the near or far plane only"
        );
    }

    #[test]
    fn tris_is_empty_only_without_primitives() {
        assert!(Tris(vec![]).is_empty());
        assert!(!Tris(vec![None]).is_empty());
        assert_eq!(Tris(vec![None, None, None]).len(), 3);
    }

    fn sub(prim: u32) -> SubTri {
        SubTri {
            prim,
            ..SubTri::placeholder()
        }
    }

    fn prims_by_id(subs: &SubTris) -> Vec<u32> {
        let ids: Vec<u32> = subs.ids().collect();
        assert_eq!(ids.len(), subs.count());
        assert!(ids.windows(2).all(|w| w[0] < w[1]));
        ids.iter().map(|&id| subs[id as usize].prim).collect()
    }

    /// A chunk's screen triangles past its slots (clipping made more than
    /// one per triangle) are found in its overflow, for a full chunk and for
    /// the last one, whose slots are fewer than `SETUP_CHUNK`; the
    /// placeholders in unused slots are reached by no id.
    #[test]
    fn ids_reach_the_slots_and_the_overflow_of_every_chunk() {
        // Chunk 0: its SETUP_CHUNK slots used and 2 more; chunk 1 (the
        // last, 4 triangles): 2 of its 4 slots used.
        let mut main: Vec<SubTri> = (0..SETUP_CHUNK as u32).map(sub).collect();
        main.extend([
            sub(10_000),
            sub(10_001),
            SubTri::placeholder(),
            SubTri::placeholder(),
        ]);
        let subs = SubTris {
            main,
            counts: vec![SETUP_CHUNK as u32 + 2, 2],
            over: vec![vec![sub(5_000), sub(5_001)], vec![]],
        };
        let mut want: Vec<u32> = (0..SETUP_CHUNK as u32).collect();
        want.extend([5_000, 5_001, 10_000, 10_001]);
        assert_eq!(prims_by_id(&subs), want);
        // One chunk of 3 triangles that made 5 screen triangles.
        let subs = SubTris {
            main: (0..3).map(sub).collect(),
            counts: vec![5],
            over: vec![vec![sub(3), sub(4)]],
        };
        assert_eq!(prims_by_id(&subs), vec![0, 1, 2, 3, 4]);
    }

    /// Unreachable by any scene this suite can hold in memory (2^29
    /// triangles, or non-convex clipping), so the messages are checked here.
    #[test]
    fn an_overfull_chunk_names_its_primitives_and_the_cause() {
        let e = overfull_error(2 * SETUP_CHUNK as u32).to_string();
        assert!(e.contains("primitives 8192 to 12287"), "{e}");
        assert!(
            e.contains("clipping these 4096 triangles made more than 32768"),
            "{e}"
        );
        let past = (SETUP_CHUNK << (32 - SUB_SHIFT)) as u32;
        let e = overfull_error(past).to_string();
        assert!(e.contains("numbers at most 536870912 triangles"), "{e}");
        let e = overfull_error(past - SETUP_CHUNK as u32).to_string();
        assert!(e.contains("clipping these"), "{e}");
    }
}
