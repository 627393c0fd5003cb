//! The CPU's call into the shared fragment stage: interpolate a screen
//! triangle's attributes at a pixel and shade them.

use super::setup::{Lighting, Prepared, SubTri};
use super::tiles::Tile;
use crate::fragment::Fragment;
use crate::shading::interpolate::MIN_NORMAL_LENGTH;
use crate::shading::interpolate::{
    lerp3, orthonormal_tangent, perspective_correct, phong_normal, tangent_frame, uv_derivatives,
    UvDerivatives,
};
use crate::shading::lanes::{
    illuminate_wide, orthonormal_tangent_wide, tangent_frame_wide, Isa, Lanes, LANES, V3, W3,
};
use crate::shading::opacity::slab_opacity;
use crate::shading::opacity::OpacityModel;
#[cfg(target_arch = "x86_64")]
use crate::shading::simd::{Avx2, Sse2};
use crate::shading::simd::{Scalar, Wide, F8};
use crate::shading::{
    illumination::illuminate_prepared, make_fragment, path_factor, surface_albedo,
    surface_radiance, Reflectance,
};
use glam::{Vec2, Vec3, Vec4};

/// What the fragment stage needs besides the scene.
#[derive(Clone, Copy, Debug)]
pub struct ShadeParams {
    /// Opacity model.
    pub opacity: OpacityModel,
    /// Grazing path-length factor on.
    pub grazing: bool,
}

/// Interpolation weights at a pixel: perspective-correct and screen-space,
/// both in the original triangle, and the depth.
#[derive(Clone, Copy, Debug)]
pub struct Weights {
    /// Perspective-correct barycentrics of the original triangle.
    pub persp: Vec3,
    /// Screen-space (affine) barycentrics of the original triangle.
    pub screen: Vec3,
    /// Depth z/w.
    pub depth: f32,
}

/// Weights of `sub` at pixel (x, y).
#[inline]
pub fn weights(sub: &SubTri, x: u32, y: u32) -> Weights {
    let s = sub.tri.weights(sub.tri.edges_at(x, y));
    let p = perspective_correct(s, Vec3::from(sub.inv_w));
    let [l0, l1, l2] = sub.lambda;
    let depth = (s.x * sub.z[0] + s.y * sub.z[1] + s.z * sub.z[2]).clamp(0.0, 1.0);
    Weights {
        persp: lerp3(p, l0, l1, l2),
        screen: lerp3(s, l0, l1, l2),
        depth,
    }
}

/// Depth of `sub` at pixel (x, y) (cheap: no attribute work).
#[inline]
pub fn depth_at(sub: &SubTri, e: [i64; 3]) -> f32 {
    // The same arithmetic as `weights` followed by the dot product, so that
    // every strategy sees the same depth for a fragment. The GPU's
    // `key_depth` (src/gpu/shaders/key.wgsl) repeats it operation for
    // operation: change both or neither.
    let s = sub.tri.weights(e);
    (s.x * sub.z[0] + s.y * sub.z[1] + s.z * sub.z[2]).clamp(0.0, 1.0)
}

/// [`depth_at`] over lanes, bit for bit: lane `j`'s depth from the edge
/// values `e[0][j]`, `e[1][j]`, `e[2][j]` of a triangle within
/// [`LANE_EXTENT`](super::raster::LANE_EXTENT) (where they fit in `i32`),
/// in `isa`'s registers (the baseline's where this CPU lacks `isa`).
pub fn depth_lanes(isa: Isa, sub: &SubTri, e: &[[i32; LANES]; 3]) -> Lanes {
    match isa {
        #[cfg(target_arch = "x86_64")]
        Isa::Avx2 if Avx2::new().is_some() => {
            let w = Avx2::new().expect("checked");
            // SAFETY: the token proves that the CPU runs AVX2, all that
            // `depth_lanes_avx2`'s target feature requires; it touches no
            // memory but through its safe arguments.
            unsafe { depth_lanes_avx2(w, sub, e) }
        }
        #[cfg(target_arch = "x86_64")]
        Isa::Sse2 | Isa::Avx2 if Sse2::new().is_some() => {
            depth_wide(Sse2::new().expect("checked"), sub, e)
        }
        _ => depth_wide(Scalar, sub, e),
    }
}

/// [`depth_wide`] compiled for AVX2.
///
/// # Safety
/// None beyond the token's: it exists only where the CPU has AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn depth_lanes_avx2(w: Avx2, sub: &SubTri, e: &[[i32; LANES]; 3]) -> Lanes {
    depth_wide(w, sub, e)
}

/// [`depth_at`]'s operations over `w`'s lanes: `ScreenTri::weights`
/// (vertex 0 weighed by edge 1, vertex 1 by edge 2, vertex 2 by edge 0),
/// then the same sum in the same order, then the clamp.
#[inline(always)]
fn depth_wide<W: Wide>(w: W, sub: &SubTri, e: &[[i32; LANES]; 3]) -> Lanes {
    let inv = sub.tri.inv_area;
    let s0 = F8::scale_i32(w, &e[1], inv);
    let s1 = F8::scale_i32(w, &e[2], inv);
    let s2 = F8::scale_i32(w, &e[0], inv);
    let z = sub.z;
    let d = s0 * F8::splat(w, z[0]) + s1 * F8::splat(w, z[1]) + s2 * F8::splat(w, z[2]);
    d.clamp(0.0, 1.0).store()
}

/// The interpolated texture coordinate, its screen derivatives at the
/// centre of pixel (x, y) (only for a textured material: they pick the mip
/// level) and the vertex colour.
fn uv_and_color(
    prep: &Prepared,
    sub: &SubTri,
    w: Vec3,
    x: u32,
    y: u32,
) -> (Vec2, UvDerivatives, Vec4) {
    let t = prep.triangle(sub);
    let m = &prep.scene.meshes[t.mesh as usize];
    let [a, b, c] = t.verts.map(|i| i as usize);
    let (uv, duv) = m.uvs.as_ref().map_or_else(Default::default, |u| {
        let uv = lerp3(w, u[a], u[b], u[c]);
        let duv = if prep.scene.materials[m.material]
            .base_color_texture
            .is_some()
        {
            // The clip-space vertices as the set-up computed them.
            let clip = t
                .verts
                .map(|i| prep.view_proj * m.positions[i as usize].extend(1.0));
            uv_derivatives(
                clip,
                [u[a], u[b], u[c]],
                Vec2::new(x as f32 + 0.5, y as f32 + 0.5),
                Vec2::new(prep.width as f32, prep.height as f32),
            )
        } else {
            UvDerivatives::default()
        };
        (uv, duv)
    });
    let col = m
        .colors
        .as_ref()
        .map_or(Vec4::ONE, |u| lerp3(w, u[a], u[b], u[c]));
    (uv, duv, col)
}

/// Alpha of `sub` at (x, y), for the mask test of the opaque pass.
pub fn alpha_at(prep: &Prepared, sub: &SubTri, x: u32, y: u32) -> f32 {
    let w = weights(sub, x, y);
    let t = prep.triangle(sub);
    let mat = &prep.scene.materials[prep.scene.meshes[t.mesh as usize].material];
    let (uv, duv, col) = uv_and_color(prep, sub, w.persp, x, y);
    surface_albedo(mat, &prep.scene.textures, uv, duv, col).w
}

/// The premultiplied colour and opacity of every fragment of `sub`, where
/// they do not vary over it (unlit or flat-lit, no texture, no vertex
/// colours, no grazing factor): the same calls as [`shade_reference`]
/// makes, with the inputs it would give them (albedo `base_color * 1`,
/// path factor 1), so the same values. `None` where they vary.
pub fn constant_colour(
    prep: &Prepared,
    sub: &SubTri,
    params: ShadeParams,
) -> Option<([f32; 3], [f32; 3])> {
    let t = prep.triangle(sub);
    let mesh = &prep.scene.meshes[t.mesh as usize];
    let mat = &prep.scene.materials[mesh.material];
    let constant = matches!(t.lighting, Lighting::None | Lighting::Flat(_))
        && !params.grazing
        && mat.base_color_texture.is_none()
        && mesh.colors.is_none();
    if !constant {
        return None;
    }
    let albedo = surface_albedo(
        mat,
        &prep.scene.textures,
        Vec2::ZERO,
        UvDerivatives::default(),
        Vec4::ONE,
    );
    let refl = match &t.lighting {
        Lighting::Flat(r) => *r,
        _ => Reflectance::default(),
    };
    let radiance = surface_radiance(mat, albedo.truncate(), &refl);
    // The depth does not enter the colour or the opacity.
    let f = make_fragment(
        mat,
        params.opacity,
        radiance,
        albedo.w.clamp(0.0, 1.0),
        1.0,
        0.0,
        sub.prim,
    );
    Some((f.color, f.opacity))
}

/// [`constant_colour`] over a run of screen triangles, remembering the
/// last unlit mesh's answer: without lighting it depends on the mesh (its
/// material and whether it has vertex colours) and the frame's parameters
/// only, so consecutive triangles of one mesh share it (it looked up the
/// triangle's material and worked out the albedo, radiance and opacity,
/// with the opacity model's `ln`/`exp` where the material absorbs or the
/// model is linear, once per triangle per tile). The same values as
/// calling it for each.
#[derive(Default)]
pub struct ConstantColours {
    unlit: Option<(u32, Constant)>,
}

/// What [`constant_colour`] answers: premultiplied colour and opacity, or
/// `None` where they vary over the triangle.
pub type Constant = Option<([f32; 3], [f32; 3])>;

impl ConstantColours {
    /// `constant_colour(prep, sub, params)`.
    #[inline]
    pub fn get(&mut self, prep: &Prepared, sub: &SubTri, params: ShadeParams) -> Constant {
        let t = prep.triangle(sub);
        if !matches!(t.lighting, Lighting::None) {
            return constant_colour(prep, sub, params);
        }
        match self.unlit {
            Some((mesh, c)) if mesh == t.mesh => c,
            _ => {
                let c = constant_colour(prep, sub, params);
                self.unlit = Some((t.mesh, c));
                c
            }
        }
    }
}

/// The fragment of `sub` at pixel (x, y): [`constant_colour`] and the
/// depth where that applies, else [`shade_reference`].
pub fn shade(prep: &Prepared, sub: &SubTri, x: u32, y: u32, params: ShadeParams) -> Fragment {
    if let Some((color, opacity)) = constant_colour(prep, sub, params) {
        return Fragment {
            color,
            opacity,
            depth: depth_at(sub, sub.tri.edges_at(x, y)),
            prim: sub.prim,
        };
    }
    shade_reference(prep, sub, x, y, params)
}

/// The fragment of `sub` at pixel (x, y) through the whole fragment
/// stage, every interpolation done: the oracle [`shade`]'s fast paths are
/// tested against (bit for bit, `tests/shading.rs`).
pub fn shade_reference(
    prep: &Prepared,
    sub: &SubTri,
    x: u32,
    y: u32,
    params: ShadeParams,
) -> Fragment {
    let t = prep.triangle(sub);
    let mesh = &prep.scene.meshes[t.mesh as usize];
    let mat = &prep.scene.materials[mesh.material];
    let w = weights(sub, x, y);
    let (uv, duv, col) = uv_and_color(prep, sub, w.persp, x, y);
    let albedo = surface_albedo(mat, &prep.scene.textures, uv, duv, col);
    let [a, b, c] = t.verts.map(|i| i as usize);
    let needs_pos = matches!(t.lighting, Lighting::PerFragment) || params.grazing;
    let pos = if needs_pos {
        lerp3(
            w.persp,
            mesh.positions[a],
            mesh.positions[b],
            mesh.positions[c],
        )
    } else {
        Vec3::ZERO
    };
    let mut normal = t.face;
    let refl = match &t.lighting {
        Lighting::None => Reflectance::default(),
        Lighting::Flat(r) => *r,
        Lighting::Gouraud([r0, r1, r2]) => Reflectance {
            diffuse: lerp3(w.screen, r0.diffuse, r1.diffuse, r2.diffuse),
            specular: lerp3(w.screen, r0.specular, r1.specular, r2.specular),
        },
        Lighting::PerFragment => {
            let s = if t.flipped { -1.0 } else { 1.0 };
            let n = phong_normal(
                w.persp,
                mesh.normals[a] * s,
                mesh.normals[b] * s,
                mesh.normals[c] * s,
                t.face,
            );
            normal = n;
            // Only the anisotropic model reads the tangent frame; the
            // others get zeros and give the same value as with a frame.
            let (tan, bit) = if !mat.illumination.is_anisotropic() {
                (Vec3::ZERO, Vec3::ZERO)
            } else {
                match &prep.tangents[t.mesh as usize] {
                    Some(tg) => {
                        let tv = lerp3(w.persp, tg[a], tg[b], tg[c]);
                        tangent_frame(n, tv.truncate(), tv.w)
                    }
                    None => tangent_frame(n, orthonormal_tangent(n), 1.0),
                }
            };
            let v = (prep.eye - pos).try_normalize().unwrap_or(n);
            illuminate_prepared(
                &mat.illumination,
                &prep.prepared_lights,
                pos,
                n,
                tan,
                bit,
                v,
            )
        }
    };
    let radiance = surface_radiance(mat, albedo.truncate(), &refl);
    let path = if params.grazing {
        let v = (prep.eye - pos).try_normalize().unwrap_or(normal);
        path_factor(normal.dot(v))
    } else {
        1.0
    };
    make_fragment(
        mat,
        params.opacity,
        radiance,
        albedo.w.clamp(0.0, 1.0),
        path,
        w.depth,
        sub.prim,
    )
}

/// The fragments of `sub` at up to [`LANES`] pixels `at`, into `out`
/// (`out.len() == at.len()`): per-fragment (Phong) lighting goes through
/// the lane-wise fragment stage ([`shade_lanes_with`] on the detected
/// [`Isa`]), every other pixel through [`shade`]. The same values as
/// [`shade_reference`] bit for bit: each lane computes the reference's
/// expressions in the reference's order (`tests/shading.rs` checks it);
/// only the schedule differs.
pub fn shade_lanes(
    prep: &Prepared,
    sub: &SubTri,
    at: &[(u32, u32)],
    params: ShadeParams,
    out: &mut [Fragment],
) {
    shade_lanes_with(Isa::detected(), prep, sub, at, params, out)
}

/// [`shade_lanes`] with its lanes in the registers of `isa` (the
/// baseline where this CPU does not run `isa`): the same values for
/// every `isa`.
pub fn shade_lanes_with(
    isa: Isa,
    prep: &Prepared,
    sub: &SubTri,
    at: &[(u32, u32)],
    params: ShadeParams,
    out: &mut [Fragment],
) {
    assert!(
        at.len() <= LANES && out.len() == at.len(),
        "one batch of at most {LANES}"
    );
    if !matches!(prep.triangle(sub).lighting, Lighting::PerFragment) {
        for (f, &(x, y)) in out.iter_mut().zip(at) {
            *f = shade(prep, sub, x, y, params);
        }
        return;
    }
    match isa {
        #[cfg(target_arch = "x86_64")]
        Isa::Avx2 if Avx2::new().is_some() => {
            let w = Avx2::new().expect("checked");
            // SAFETY: the token proves that the CPU runs AVX2, which is
            // all `phong_lanes_avx2`'s target feature requires; it touches
            // no memory but through its safe arguments.
            unsafe { phong_lanes_avx2(w, prep, sub, at, params, out) }
        }
        #[cfg(target_arch = "x86_64")]
        Isa::Sse2 | Isa::Avx2 if Sse2::new().is_some() => {
            phong_lanes(Sse2::new().expect("checked"), prep, sub, at, params, out)
        }
        _ => phong_lanes(Scalar, prep, sub, at, params, out),
    }
}

/// [`phong_lanes`] compiled for AVX2 (the same code: see
/// [`crate::shading::simd`]).
///
/// # Safety
/// None beyond the token's: it exists only where the CPU has AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn phong_lanes_avx2(
    w: Avx2,
    prep: &Prepared,
    sub: &SubTri,
    at: &[(u32, u32)],
    params: ShadeParams,
    out: &mut [Fragment],
) {
    phong_lanes(w, prep, sub, at, params, out)
}

/// The per-fragment lighting path of [`shade_reference`] over the lanes,
/// in `w`'s registers: the weights, position, normal and view vector of
/// every lane by component ([`W3`]), then the sum over lights
/// ([`illuminate_wide`]), the radiance and the fragment. Each lane's
/// operations are the reference's, in its order (the comments give the
/// scalar expression each step expands); the reference's branches are
/// selections between values computed for every lane. Lanes at or past
/// `at.len()` have no pixel: their screen weights are 0 and their values
/// are not written out. Always inlined, so that each instruction set
/// compiles it for itself.
#[inline(always)]
fn phong_lanes<W: Wide>(
    w: W,
    prep: &Prepared,
    sub: &SubTri,
    at: &[(u32, u32)],
    params: ShadeParams,
    out: &mut [Fragment],
) {
    let t = prep.triangle(sub);
    let live = at.len();
    let mesh = &prep.scene.meshes[t.mesh as usize];
    let mat = &prep.scene.materials[mesh.material];
    let [a, b, c] = t.verts.map(|i| i as usize);
    let k = |v: f32| F8::splat(w, v);
    // Screen-space weights, from the edge functions (integers) per lane.
    let mut screen = V3::default();
    for (i, &(x, y)) in at.iter().enumerate() {
        screen.set(i, sub.tri.weights(sub.tri.edges_at(x, y)));
    }
    let s = screen.load(w);
    // `weights`: p = perspective_correct(s, inv_w): q = s * inv_w,
    // sum = q.x + q.y + q.z, p = q / sum where sum > 0 is finite, else s.
    let [iw0, iw1, iw2] = sub.inv_w;
    let q = W3 {
        x: s.x * k(iw0),
        y: s.y * k(iw1),
        z: s.z * k(iw2),
    };
    let sum = q.x + q.y + q.z;
    // `sum > 0 && sum.is_finite()`: a NaN fails both comparisons.
    let corrected = sum.gt(k(0.0)) & sum.lt(k(f32::INFINITY));
    let p = W3::select(corrected, &q.div(sum), &s);
    // persp = lerp3(p, l0, l1, l2); depth = (s.x z0 + s.y z1 + s.z z2).clamp(0, 1).
    let [l0, l1, l2] = sub.lambda;
    let persp = W3::lerp3(&p, l0, l1, l2);
    let [z0, z1, z2] = sub.z;
    let depth = (s.x * k(z0) + s.y * k(z1) + s.z * k(z2))
        .clamp(0.0, 1.0)
        .store();
    // Albedo: constant where nothing varies over the surface (the value
    // `uv_and_color` gives then: no texture to sample, vertex colour 1).
    let constant_albedo = (mat.base_color_texture.is_none() && mesh.colors.is_none()).then(|| {
        surface_albedo(
            mat,
            &prep.scene.textures,
            Vec2::ZERO,
            UvDerivatives::default(),
            Vec4::ONE,
        )
    });
    let persp_m = persp.store();
    let albedo: [Vec4; LANES] = match constant_albedo {
        Some(c) => [c; LANES],
        None => {
            let mut al = [Vec4::ZERO; LANES];
            for (i, &(x, y)) in at.iter().enumerate() {
                let (uv, duv, col) = uv_and_color(prep, sub, persp_m.get(i), x, y);
                al[i] = surface_albedo(mat, &prep.scene.textures, uv, duv, col);
            }
            al
        }
    };
    let pos = W3::lerp3(
        &persp,
        mesh.positions[a],
        mesh.positions[b],
        mesh.positions[c],
    );
    // phong_normal(persp, n0, n1, n2, face): m = lerp3(persp, n0, n1, n2),
    // len = m.length() = sqrt(m.m); the face normal where !(len >= MIN)
    // or m.face < 0, else m / len.
    let sign = if t.flipped { -1.0 } else { 1.0 };
    let m = W3::lerp3(
        &persp,
        mesh.normals[a] * sign,
        mesh.normals[b] * sign,
        mesh.normals[c] * sign,
    );
    let len = m.dot(&m).sqrt();
    let face = W3::splat(w, t.face);
    let use_face = !len.ge(k(MIN_NORMAL_LENGTH)) | m.dot(&face).lt(k(0.0));
    let n = W3::select(use_face, &face, &m.div(len));
    // The tangent frame, read by the anisotropic model only:
    // tangent_frame(n, t, sign) of the interpolated tangent (lerp3 of the
    // vertices' Vec4, its w the handedness), else of the generated one.
    let zero3 = W3::splat(w, Vec3::ZERO);
    let (tan, bit) = if mat.illumination.is_anisotropic() {
        let (tv, sign) = match &prep.tangents[t.mesh as usize] {
            Some(tg) => {
                let (ta, tb, tc) = (tg[a], tg[b], tg[c]);
                let tv = W3::lerp3(&persp, ta.truncate(), tb.truncate(), tc.truncate());
                let tw = k(ta.w) * persp.x + k(tb.w) * persp.y + k(tc.w) * persp.z;
                (tv, tw.lt(k(0.0)).select(k(-1.0), k(1.0)))
            }
            None => (orthonormal_tangent_wide(&n), k(1.0)),
        };
        tangent_frame_wide(&n, &tv, sign)
    } else {
        (zero3, zero3)
    };
    // v = (eye - pos).try_normalize().unwrap_or(n).
    let (v, _) = pos.from_point(prep.eye).try_normalize_or(&n);
    let (diffuse, specular) = illuminate_wide(
        w,
        &mat.illumination,
        &prep.prepared_lights,
        &pos,
        &n,
        &tan,
        &bit,
        &v,
        live,
    );
    // surface_radiance: lit = albedo diffuse + specular (albedo where
    // unlit); radiance = (lit + emissive).max(0), per channel.
    let alb = match constant_albedo {
        Some(c) => W3::splat(w, c.truncate()),
        None => V3::from_fn(|i| albedo[i].truncate()).load(w),
    };
    let lit = if mat.unlit {
        alb
    } else {
        W3 {
            x: alb.x * diffuse.x + specular.x,
            y: alb.y * diffuse.y + specular.y,
            z: alb.z * diffuse.z + specular.z,
        }
    };
    let e = mat.emissive;
    let radiance = W3 {
        x: (lit.x + k(e.x)).max(k(0.0)),
        y: (lit.y + k(e.y)).max(k(0.0)),
        z: (lit.z + k(e.z)).max(k(0.0)),
    };
    // make_fragment: opacity = slab_opacity(..) for a translucent material
    // (alpha itself, clamped, on its exact plain path), else 1; colour =
    // radiance opacity.
    let alpha: Lanes = std::array::from_fn(|i| albedo[i].w.clamp(0.0, 1.0));
    let plain = (mat.absorption == Vec3::ZERO || mat.thickness == 0.0)
        && !params.grazing
        && params.opacity == OpacityModel::Exact;
    let opacity = if !mat.is_translucent() {
        W3::splat(w, Vec3::ONE)
    } else if plain {
        let o = F8::load(w, &alpha).clamp(0.0, 1.0);
        W3 { x: o, y: o, z: o }
    } else {
        // The view vector the lights used (the reference computes it again).
        let nv = n.dot(&v).store();
        V3::from_fn(|i| {
            let path = if params.grazing {
                path_factor(nv[i])
            } else {
                1.0
            };
            slab_opacity(
                params.opacity,
                alpha[i],
                mat.absorption,
                mat.thickness,
                path,
            )
        })
        .load(w)
    };
    let color = W3 {
        x: radiance.x * opacity.x,
        y: radiance.y * opacity.y,
        z: radiance.z * opacity.z,
    }
    .store();
    let opacity = opacity.store();
    for (i, f) in out.iter_mut().enumerate() {
        *f = Fragment {
            color: [color.x[i], color.y[i], color.z[i]],
            depth: depth[i],
            opacity: [opacity.x[i], opacity.y[i], opacity.z[i]],
            prim: sub.prim,
        };
    }
}

/// Shades one fragment for each `(screen triangle id, tile-local pixel)`
/// of `items` (sorted here, by triangle, then pixel) so that the fragments
/// of one triangle go through [`shade_lanes`] together; `f(id, i,
/// fragment)` gets them in that order. A pixel's fragments therefore come
/// in ascending triangle id: the order of a tile's list, so a caller that
/// gathered them in raster order over its list (as the hybrid's tail)
/// sees each pixel's in the same order as before (a pixel has at most one
/// fragment per screen triangle).
pub fn shade_by_triangle(
    prep: &Prepared,
    tile: &Tile,
    items: &mut [(u32, u32)],
    params: ShadeParams,
    mut f: impl FnMut(u32, usize, &Fragment),
) {
    items.sort_unstable();
    let mut colours = ConstantColours::default();
    for run in items.chunk_by(|a, b| a.0 == b.0) {
        let sub = &prep.subs[run[0].0 as usize];
        // A constant colour is worked out once per run, not per fragment
        // (what `shade` gives: that colour and the depth).
        if let Some((color, opacity)) = colours.get(prep, sub, params) {
            for &(_, i) in run {
                f(
                    run[0].0,
                    i as usize,
                    &constant_fragment(sub, tile, i, color, opacity),
                );
            }
            continue;
        }
        for batch in run.chunks(LANES) {
            let mut at = [(0u32, 0u32); LANES];
            for (a, &(_, i)) in at.iter_mut().zip(batch) {
                *a = (tile.x0 + i % tile.width(), tile.y0 + i / tile.width());
            }
            let mut out = [Fragment::default(); LANES];
            let k = batch.len();
            shade_lanes(prep, sub, &at[..k], params, &mut out[..k]);
            for (frag, &(_, i)) in out.iter().zip(batch) {
                f(run[0].0, i as usize, frag);
            }
        }
    }
}

/// [`shade_by_triangle`] for `items` that name each pixel at most once
/// (a peeling pass's nearest or farthest fragment per pixel), so that the
/// order of `f`'s calls cannot change what the caller makes of them: the
/// fragments of constant colour are handed on in `items`' order, as they
/// come, and only the others are sorted by triangle and shaded in batches
/// (an unlit scene sorts nothing). `items` keeps the varying ones. The
/// fragments are `shade_by_triangle`'s, bit for bit.
pub fn shade_each_pixel_once(
    prep: &Prepared,
    tile: &Tile,
    items: &mut Vec<(u32, u32)>,
    params: ShadeParams,
    mut f: impl FnMut(u32, usize, &Fragment),
) {
    debug_assert!(
        {
            let mut pixels: Vec<u32> = items.iter().map(|&(_, i)| i).collect();
            pixels.sort_unstable();
            pixels.windows(2).all(|w| w[0] != w[1])
        },
        "each pixel at most once"
    );
    let mut colours = ConstantColours::default();
    items.retain(|&(id, i)| {
        let sub = &prep.subs[id as usize];
        let Some((color, opacity)) = colours.get(prep, sub, params) else {
            return true;
        };
        f(
            id,
            i as usize,
            &constant_fragment(sub, tile, i, color, opacity),
        );
        false
    });
    shade_by_triangle(prep, tile, items, params, f);
}

/// The fragment of `sub` at tile-local pixel `i` where its colour and
/// opacity are constant: those and its depth there (what `shade` gives).
#[inline]
fn constant_fragment(
    sub: &SubTri,
    tile: &Tile,
    i: u32,
    color: [f32; 3],
    opacity: [f32; 3],
) -> Fragment {
    let (x, y) = (tile.x0 + i % tile.width(), tile.y0 + i / tile.width());
    Fragment {
        color,
        opacity,
        depth: depth_at(sub, sub.tri.edges_at(x, y)),
        prim: sub.prim,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{Camera, Material, Mesh, Scene, Texture, Wrap};

    /// `ConstantColours` answers what `constant_colour` answers for every
    /// screen triangle, in id order and in an order that goes back and
    /// forth between meshes, for both opacity models and with the grazing
    /// factor (which makes nothing constant), on scenes with several unlit
    /// meshes of different colours and lit ones.
    #[test]
    fn remembered_constant_colours_are_constant_colour() {
        use crate::OpacityModel;
        let mut distinct = 0;
        for name in [
            "stack",
            "cyclic",
            "foliage",
            "shading",
            "smoke:particles=50",
        ] {
            let scene = crate::scene::presets::build(name).unwrap();
            let prep = Prepared::new(&scene, 96, 80, None);
            let ids: Vec<u32> = prep.subs.ids().collect();
            let mut back_and_forth = ids.clone();
            back_and_forth.reverse();
            back_and_forth.extend(ids.iter().step_by(3));
            for opacity in [OpacityModel::Exact, OpacityModel::Linear] {
                for grazing in [false, true] {
                    let params = ShadeParams { opacity, grazing };
                    for order in [&ids, &back_and_forth] {
                        let mut memo = ConstantColours::default();
                        let mut seen = Vec::new();
                        for &s in order.iter() {
                            let sub = &prep.subs[s as usize];
                            let want = constant_colour(&prep, sub, params);
                            assert_eq!(memo.get(&prep, sub, params), want, "{name} {s}");
                            if want.is_some() && !seen.contains(&want) {
                                seen.push(want);
                            }
                        }
                        assert!(!grazing || seen.is_empty());
                        distinct = distinct.max(seen.len());
                    }
                }
            }
        }
        assert!(distinct >= 3, "{distinct} distinct constant colours");
    }

    /// `shade_each_pixel_once` hands each pixel the fragment
    /// `shade_by_triangle` hands it, bit for bit, and keeps in `items` just
    /// the fragments whose colour varies: one fragment per pixel of each
    /// tile (its nearest screen triangle's), on scenes mixing constant
    /// colours (unlit, flat) with varying ones (Phong, textures), with the
    /// grazing factor too (nothing constant).
    /// Normals that are not numbers (which the scene check refuses; the
    /// set-up does not) take the face normal in the lanes as in the
    /// reference (`phong_normal`'s `!(len >= MIN)`), on every instruction
    /// set: lit spheres whose vertex normals are NaN at every third
    /// vertex (the triangles that use one have NaN lengths in every lane;
    /// the others are lit as usual).
    #[test]
    fn nan_normals_take_the_face_normal_in_every_lane() {
        use crate::scene::ShadingMode;
        use crate::OpacityModel;
        let mut scene = crate::scene::presets::build("spheres:count=4,segments=12").unwrap();
        for m in &mut scene.meshes {
            for n in m.normals.iter_mut().step_by(3) {
                *n = Vec3::NAN;
            }
        }
        let (w, h) = (64, 48);
        let prep = Prepared::new(&scene, w, h, Some(ShadingMode::Phong));
        let params = ShadeParams {
            opacity: OpacityModel::Exact,
            grazing: false,
        };
        let bits = |f: &Fragment| {
            (
                f.color.map(f32::to_bits),
                f.opacity.map(f32::to_bits),
                f.depth.to_bits(),
            )
        };
        let mut compared = 0;
        for id in prep.subs.ids() {
            let sub = &prep.subs[id as usize];
            let mut at = Vec::new();
            sub.tri
                .raster(0, 0, w - 1, h - 1, |x, y, _| at.push((x, y)));
            for batch in at.chunks(LANES) {
                let want: Vec<_> = batch
                    .iter()
                    .map(|&(x, y)| bits(&shade_reference(&prep, sub, x, y, params)))
                    .collect();
                for isa in Isa::ALL.into_iter().filter(|i| i.available()) {
                    let mut got = vec![Fragment::default(); batch.len()];
                    shade_lanes_with(isa, &prep, sub, batch, params, &mut got);
                    let got: Vec<_> = got.iter().map(bits).collect();
                    assert_eq!(got, want, "{isa:?} at {batch:?}");
                    compared += batch.len();
                }
            }
        }
        assert!(compared > 1000, "{compared}");
    }

    #[test]
    fn each_pixel_once_shades_as_by_triangle() {
        use crate::cpu::tiles::grid;
        use crate::fragment::sort_key;
        use crate::OpacityModel;
        let (mut constant, mut varying) = (0, 0);
        for name in [
            "shading",
            "foliage",
            "smoke:particles=50",
            "spheres:count=8",
            "stack",
            "cyclic",
        ] {
            let scene = crate::scene::presets::build(name).unwrap();
            let (w, h) = (96, 80);
            let prep = Prepared::new(&scene, w, h, None);
            let (_, tiles) = grid(w, h);
            for grazing in [false, true] {
                let params = ShadeParams {
                    opacity: OpacityModel::Exact,
                    grazing,
                };
                for tile in &tiles {
                    // Each pixel's nearest screen triangle.
                    let mut nearest = vec![(u64::MAX, u32::MAX); tile.len()];
                    for id in prep.subs.ids() {
                        let sub = &prep.subs[id as usize];
                        sub.tri
                            .raster(tile.x0, tile.y0, tile.x1, tile.y1, |x, y, e| {
                                let k = sort_key(depth_at(sub, e), id);
                                let i = tile.local(x, y);
                                nearest[i] = nearest[i].min((k, id));
                            });
                    }
                    let items: Vec<(u32, u32)> = nearest
                        .iter()
                        .enumerate()
                        .filter(|(_, n)| n.1 != u32::MAX)
                        .map(|(i, n)| (n.1, i as u32))
                        .collect();
                    let mut want = vec![None; tile.len()];
                    shade_by_triangle(&prep, tile, &mut items.clone(), params, |id, i, f| {
                        want[i] = Some((id, format!("{f:?}")))
                    });
                    let mut got = vec![None; tile.len()];
                    let mut kept = items.clone();
                    shade_each_pixel_once(&prep, tile, &mut kept, params, |id, i, f| {
                        assert!(got[i].is_none(), "{name}: pixel {i} twice");
                        got[i] = Some((id, format!("{f:?}")))
                    });
                    assert_eq!(got, want, "{name}, grazing {grazing}");
                    let (c, v): (Vec<&(u32, u32)>, Vec<_>) = items.iter().partition(|&&(id, _)| {
                        constant_colour(&prep, &prep.subs[id as usize], params).is_some()
                    });
                    assert_eq!(kept.len(), v.len(), "{name}: the varying ones are kept");
                    constant += c.len();
                    varying += v.len();
                }
            }
        }
        assert!(constant > 1000 && varying > 1000, "{constant} / {varying}");
    }

    /// The texture-coordinate derivatives that pick the mip level are the
    /// slope of the fragment's own coordinate at its own point, the pixel
    /// centre: on a triangle receding in both screen directions (depth
    /// from about 1.5 to 12), `uv_and_color`'s derivatives match the
    /// central differences of the coordinates it interpolates at the
    /// neighbouring pixels. Taken half a pixel off (at the pixel's corner)
    /// they would be the slope one pixel over, off by the second
    /// difference; the bound, a quarter of it, tells the two apart, and the
    /// central difference's own error (the third difference over 6, and
    /// f32 rounding) stays below it: measured 0.04 of it at worst.
    #[test]
    fn uv_derivatives_are_taken_at_the_pixel_centre() {
        let (w, h) = (96u32, 80u32);
        let scene = Scene {
            camera: Some(Camera {
                eye: Vec3::ZERO,
                target: -Vec3::Z,
                up: Vec3::Y,
                yfov: std::f32::consts::FRAC_PI_2,
                znear: 0.1,
                zfar: 100.0,
            }),
            materials: vec![Material {
                unlit: true,
                base_color_texture: Some(0),
                ..Material::default()
            }],
            textures: vec![Texture::base_only(
                "grey",
                2,
                2,
                vec![Vec4::splat(0.5); 4],
                Wrap::Repeat,
                Wrap::Repeat,
            )],
            meshes: vec![Mesh {
                name: "receding".into(),
                positions: vec![
                    Vec3::new(-1.6, -1.2, -1.5),
                    Vec3::new(9.0, -3.0, -12.0),
                    Vec3::new(1.5, 8.0, -7.0),
                ],
                normals: vec![Vec3::Z; 3],
                uvs: Some(vec![
                    Vec2::new(0.0, 0.0),
                    Vec2::new(4.0, 1.0),
                    Vec2::new(-1.0, 3.0),
                ]),
                indices: vec![[0, 1, 2]],
                material: 0,
                ..Mesh::default()
            }],
            ..Scene::default()
        };
        let prep = Prepared::new(&scene, w, h, None);
        // The set-up may cut the triangle into several screen triangles:
        // each pixel remembers which one covers it.
        let mut cover = vec![None; (w * h) as usize];
        for id in prep.subs.ids() {
            prep.subs[id as usize]
                .tri
                .raster(0, 0, w - 1, h - 1, |x, y, _| {
                    cover[(y * w + x) as usize] = Some(id);
                });
        }
        let uv_at = |x: u32, y: u32| {
            let sub = &prep.subs[cover[(y * w + x) as usize].unwrap() as usize];
            uv_and_color(&prep, sub, weights(sub, x, y).persp, x, y)
        };
        let (mut checked, mut worst) = (0, 0f32);
        for y in 1..h - 1 {
            for x in 1..w - 1 {
                let here = cover[(y * w + x) as usize];
                let all_in = [(x - 1, y), (x + 1, y), (x, y - 1), (x, y + 1)]
                    .iter()
                    .all(|&(i, j)| cover[(j * w + i) as usize] == here);
                if here.is_none() || !all_in {
                    continue;
                }
                let (uv, duv, _) = uv_at(x, y);
                let (l, r) = (uv_at(x - 1, y).0, uv_at(x + 1, y).0);
                let (u, d) = (uv_at(x, y - 1).0, uv_at(x, y + 1).0);
                for (got, central, second) in [
                    (duv.dx, (r - l) * 0.5, r - 2.0 * uv + l),
                    (duv.dy, (d - u) * 0.5, d - 2.0 * uv + u),
                ] {
                    for k in 0..2 {
                        // Only where the slope changes measurably from one
                        // pixel to the next can a shift show.
                        if second[k].abs() < 1e-4 {
                            continue;
                        }
                        let off = (got[k] - central[k]).abs() / second[k].abs();
                        worst = worst.max(off);
                        assert!(
                            off <= 0.25,
                            "pixel ({x}, {y}), component {k}: derivative {} against the \
                             central difference {} (second difference {})",
                            got[k],
                            central[k],
                            second[k]
                        );
                        checked += 1;
                    }
                }
            }
        }
        println!("{checked} derivatives checked, worst {worst} of the second difference");
        assert!(checked >= 1000, "only {checked} derivatives checked");
    }
}
