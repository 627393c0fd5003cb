// refragment.wgsl: rebuilds, from an A-buffer key (depth bits, primitive
// id) and its pixel, the `VsOut` the fragment shader saw, so that the
// resolve can shade after sorting (as src/cpu/abuffer.rs does) and the
// store pass need keep only the key. Mirrors src/cpu/setup.rs (clipping
// and the viewport transform) and `weights` in src/cpu/shade.rs:
//
// 1. The triangle is clipped as the CPU clips it (Sutherland-Hodgman in
//    homogeneous coordinates against the near `z >= 0`, far `z <= w` and
//    guard-band `|x|, |y| <= 4 w` planes), each clipped vertex carrying its
//    barycentrics in the original triangle (`lambda`), interpolated linearly
//    in clip space. A triangle inside every plane is one piece, itself.
// 2. The polygon's vertices go to the screen as on the CPU (NDC clamped to
//    the band, y flipped, snapped to 1/256 pixel); the fan piece
//    (0, k, k + 1) containing the pixel centre (x + 0.5, y + 0.5) gives the
//    screen weights `s`, perspective-corrected with the vertices' 1/w as
//    `perspective_correct` does, and both sets are mapped through `lambda`
//    to the original triangle: `bary` and `bary_screen`.
// 3. Flat and Gouraud lighting are the vertex stage's functions
//    (`flat_lighting`, `gouraud_lighting`), the Gouraud values interpolated
//    with `bary_screen` as the rasterizer would.
//
// Differences from the CPU: edge functions are f32 here (i64 there), so
// weights agree to rounding, not bit for bit; the piece is the one whose
// smallest weight is largest, so a centre on a shared piece edge (where
// the top-left rule picks one piece on the CPU) may take the other piece,
// whose weights agree there up to rounding; depth is the key's (the
// hardware rasterizer's, which the count and opaque passes also used).

const GUARD: f32 = 4.0;
// A triangle clipped by six planes has at most 3 + 6 vertices.
const MAX_CLIP_VERTS: u32 = 9u;

struct ClipPoly {
    n: u32,
    p: array<vec4<f32>, 9>,
    lambda: array<vec3<f32>, 9>,
}

// Signed distance to clip plane `k` (inside when >= 0), in the CPU's order.
fn clip_dist(k: u32, p: vec4<f32>) -> f32 {
    var d: f32;
    switch k {
        case 0u: { d = p.z; }
        case 1u: { d = p.w - p.z; }
        case 2u: { d = GUARD * p.w - p.x; }
        case 3u: { d = GUARD * p.w + p.x; }
        case 4u: { d = GUARD * p.w - p.y; }
        default: { d = GUARD * p.w + p.y; }
    }
    return d;
}

fn inside_all_planes(p: vec4<f32>) -> bool {
    var inside = true;
    for (var k = 0u; k < 6u; k++) {
        inside = inside && clip_dist(k, p) >= 0.0;
    }
    return inside;
}

// setup.rs `clip_polygon` against plane `k`.
fn clip_polygon(poly: ptr<function, ClipPoly>, k: u32) {
    let n = (*poly).n;
    var all_in = true;
    for (var i = 0u; i < n; i++) {
        all_in = all_in && clip_dist(k, (*poly).p[i]) >= 0.0;
    }
    if all_in {
        return;
    }
    var out: ClipPoly;
    out.n = 0u;
    for (var i = 0u; i < n; i++) {
        let j = select(i + 1u, 0u, i + 1u == n);
        let a = (*poly).p[i];
        let b = (*poly).p[j];
        let da = clip_dist(k, a);
        let db = clip_dist(k, b);
        if da >= 0.0 && out.n < MAX_CLIP_VERTS {
            out.p[out.n] = a;
            out.lambda[out.n] = (*poly).lambda[i];
            out.n++;
        }
        if (da >= 0.0) != (db >= 0.0) && out.n < MAX_CLIP_VERTS {
            // From the outside vertex towards the inside one, as setup.rs.
            let a_out = da < 0.0;
            let po = select(b, a, a_out);
            let pi = select(a, b, a_out);
            let lo = select((*poly).lambda[j], (*poly).lambda[i], a_out);
            let li = select((*poly).lambda[i], (*poly).lambda[j], a_out);
            let d_o = select(db, da, a_out);
            let d_i = select(da, db, a_out);
            let t = d_o / (d_o - d_i);
            out.p[out.n] = po + (pi - po) * t;
            out.lambda[out.n] = lo + (li - lo) * t;
            out.n++;
        }
    }
    *poly = out;
}

// setup.rs `raster::snap`: to 1/256 pixel, halves away from zero; the
// result in 1/256-pixel units (an integer, exact in f32 within the band).
fn snap_fixed(v: f32) -> f32 {
    let f = v * 256.0;
    return sign(f) * floor(abs(f) + 0.5);
}

// The viewport transform of setup.rs: (x, y) snapped, in 1/256 pixel, y
// down, and 1/w.
fn to_screen(p: vec4<f32>) -> vec3<f32> {
    let iw = 1.0 / p.w;
    let nx = clamp(p.x * iw, -GUARD, GUARD);
    let ny = clamp(p.y * iw, -GUARD, GUARD);
    let w = f32(globals.width);
    let h = f32(globals.height);
    return vec3<f32>(snap_fixed((nx + 1.0) * 0.5 * w), snap_fixed((1.0 - ny) * 0.5 * h), iw);
}

// raster.rs `edge`: E_ab(p).
fn edge_fn(a: vec2<f32>, b: vec2<f32>, p: vec2<f32>) -> f32 {
    return (p.x - a.x) * (b.y - a.y) - (p.y - a.y) * (b.x - a.x);
}

// interpolate.rs `perspective_correct`.
fn perspective_correct(s: vec3<f32>, inv_w: vec3<f32>) -> vec3<f32> {
    let q = s * inv_w;
    let sum = q.x + q.y + q.z;
    if sum > 0.0 && is_finite(sum) {
        return q / sum;
    }
    return s;
}

struct PixelWeights {
    persp: vec3<f32>,
    screen: vec3<f32>,
}

// The unclipped triangle as a polygon.
fn whole_triangle(c: ClipTri) -> ClipPoly {
    var poly: ClipPoly;
    poly.n = 3u;
    poly.p[0] = c.c0;
    poly.p[1] = c.c1;
    poly.p[2] = c.c2;
    poly.lambda[0] = vec3<f32>(1.0, 0.0, 0.0);
    poly.lambda[1] = vec3<f32>(0.0, 1.0, 0.0);
    poly.lambda[2] = vec3<f32>(0.0, 0.0, 1.0);
    return poly;
}

// shade.rs `weights` of triangle `c` at the centre of pixel (x, y).
fn pixel_weights(c: ClipTri, x: u32, y: u32) -> PixelWeights {
    var poly = whole_triangle(c);
    if !(inside_all_planes(c.c0) && inside_all_planes(c.c1) && inside_all_planes(c.c2)) {
        for (var k = 0u; k < 6u; k++) {
            clip_polygon(&poly, k);
        }
    }
    if poly.n < 3u {
        // The CPU drops such a triangle; the hardware drew this fragment of
        // it (a sliver at f32's limits): weights of the whole triangle.
        poly = whole_triangle(c);
    }
    let centre = vec2<f32>(f32(x) * 256.0 + 128.0, f32(y) * 256.0 + 128.0);
    var best_s = vec3<f32>(1.0 / 3.0);
    var best_k = 1u;
    var best_min = -1e30;
    let v0 = to_screen(poly.p[0]);
    for (var k = 1u; k + 1u < poly.n; k++) {
        let v1 = to_screen(poly.p[k]);
        let v2 = to_screen(poly.p[k + 1u]);
        let area = edge_fn(v0.xy, v1.xy, v2.xy);
        if area == 0.0 {
            continue;
        }
        let inv = 1.0 / area;
        let s = vec3<f32>(
            edge_fn(v1.xy, v2.xy, centre) * inv,
            edge_fn(v2.xy, v0.xy, centre) * inv,
            edge_fn(v0.xy, v1.xy, centre) * inv,
        );
        let lo = min(s.x, min(s.y, s.z));
        if lo > best_min {
            best_min = lo;
            best_s = s;
            best_k = k;
        }
    }
    let l0 = poly.lambda[0];
    let l1 = poly.lambda[best_k];
    let l2 = poly.lambda[best_k + 1u];
    let inv_w = vec3<f32>(1.0 / poly.p[0].w, 1.0 / poly.p[best_k].w, 1.0 / poly.p[best_k + 1u].w);
    let p = perspective_correct(best_s, inv_w);
    return PixelWeights(lerp3_v3(p, l0, l1, l2), lerp3_v3(best_s, l0, l1, l2));
}

// The fragment-stage input of the fragment with key `key` at pixel (x, y).
fn refragment(key: vec2<u32>, x: u32, y: u32) -> VsOut {
    let prim = key.y;
    let tri = triangles[prim];
    let m = materials[tri.material];
    let c = clip_tri(tri);
    let flipped = is_flipped(c);
    let w = pixel_weights(c, x, y);
    var v = vs_out_base(prim, tri, m, flipped);
    v.position = vec4<f32>(f32(x) + 0.5, f32(y) + 0.5, bitcast<f32>(key.x), 1.0);
    v.bary = w.persp;
    v.bary_screen = w.screen;
    if m.unlit == 0u && shading_mode(m) == 1u {
        let face = face_normal(tri, flipped);
        let r0 = gouraud_lighting(m, tri, 0u, face, flipped);
        let r1 = gouraud_lighting(m, tri, 1u, face, flipped);
        let r2 = gouraud_lighting(m, tri, 2u, face, flipped);
        v.gouraud_diffuse = lerp3_v3(w.screen, r0.diffuse, r1.diffuse, r2.diffuse);
        v.gouraud_specular = lerp3_v3(w.screen, r0.specular, r1.specular, r2.specular);
    }
    return v;
}

// The fragment-stage input a raster pass (opaque, peel, painters) shades:
// `in` itself, except for a lit Gouraud triangle that clipping cuts: the
// hardware interpolates its screen-affine reflectance over its own clipped
// polygon (its guard band is not the CPU's), which the CPU does not, so its
// fragments are rebuilt as the A-buffer resolve rebuilds them. Perspective-
// correct attributes need no such care: clipping leaves them exact.
fn raster_fragment(in: VsOut) -> VsOut {
    let tri = triangles[in.prim];
    let m = materials[tri.material];
    if m.unlit != 0u || shading_mode(m) != 1u {
        return in;
    }
    let c = clip_tri(tri);
    if inside_all_planes(c.c0) && inside_all_planes(c.c1) && inside_all_planes(c.c2) {
        return in;
    }
    let p = pixel_of(in);
    var r = refragment(fragment_key(in), p.x, p.y);
    r.position = in.position;
    return r;
}
