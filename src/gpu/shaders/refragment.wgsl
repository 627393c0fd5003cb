// refragment.wgsl: rebuilds, from an A-buffer key (depth bits, primitive
// id) and its pixel, the `VsOut` the fragment shader saw, so that the
// resolve can shade after sorting (as src/cpu/abuffer.rs does) and the
// store pass need keep only the key. Mirrors src/cpu/setup.rs (clipping
// and the viewport transform) and `weights` in src/cpu/shade.rs:
//
// 1. The triangle is clipped as the CPU clips it (Sutherland-Hodgman in
//    homogeneous coordinates against the view volume `|x|, |y| <= w`,
//    `0 <= z <= w`, planes in Mesa's order, only those an original vertex
//    is outside, new vertices from the edge's end nearer the plane), each
//    clipped vertex carrying its barycentrics in the original triangle
//    (`lambda`), interpolated linearly in clip space. A triangle inside
//    every plane is one piece, itself.
// 2. The polygon's vertices go to the screen as on the CPU (`window_xy`:
//    the viewport transform, fused for original vertices; snapped to 1/256
//    pixel as `raster::snap`); the fan piece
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

// setup.rs `NDC_BOUND`.
const NDC_BOUND: f32 = 2.0;
// A triangle clipped by six planes has at most 3 + 6 vertices.
const MAX_CLIP_VERTS: u32 = 9u;

struct ClipPoly {
    n: u32,
    p: array<vec4<f32>, 9>,
    lambda: array<vec3<f32>, 9>,
    // 1 for a vertex of the triangle, 0 for one clipping made.
    original: array<u32, 9>,
}

// setup.rs `plane_dist`: signed distance to view-volume plane `k` (inside
// when >= 0), in Mesa's order.
fn clip_dist(k: u32, p: vec4<f32>) -> f32 {
    var d: f32;
    switch k {
        case 0u: { d = p.w - p.x; }
        case 1u: { d = p.x + p.w; }
        case 2u: { d = p.w - p.y; }
        case 3u: { d = p.y + p.w; }
        case 4u: { d = p.z; }
        default: { d = p.w - p.z; }
    }
    return d;
}

// setup.rs `outside_mask`: bit k when a vertex is outside plane k.
fn outside_mask(c: ClipTri) -> u32 {
    var mask = 0u;
    for (var k = 0u; k < 6u; k++) {
        if clip_dist(k, c.c0) < 0.0 || clip_dist(k, c.c1) < 0.0 || clip_dist(k, c.c2) < 0.0 {
            mask |= 1u << k;
        }
    }
    return mask;
}

// setup.rs `clip_polygon` against plane `k`.
fn clip_polygon(poly: ptr<function, ClipPoly>, k: u32) {
    let n = (*poly).n;
    var out: ClipPoly;
    out.n = 0u;
    for (var i = 0u; i < n; i++) {
        let j = select(i + 1u, 0u, i + 1u == n);
        let prev = (*poly).p[i];
        let cur = (*poly).p[j];
        let dp_prev = clip_dist(k, prev);
        let dp = clip_dist(k, cur);
        var crosses = dp >= 0.0;
        if dp_prev >= 0.0 {
            crosses = dp < 0.0;
            if out.n < MAX_CLIP_VERTS {
                out.p[out.n] = prev;
                out.lambda[out.n] = (*poly).lambda[i];
                out.original[out.n] = (*poly).original[i];
                out.n++;
            }
        }
        if crosses && out.n < MAX_CLIP_VERTS {
            // From the end nearer the plane (the inside end on a tie).
            let denom = dp - dp_prev;
            var from_cur: bool;
            var t: f32;
            if dp < 0.0 {
                from_cur = -dp < dp_prev;
            } else {
                from_cur = !(-dp_prev < dp);
            }
            if from_cur {
                t = dp / denom;
            } else {
                t = -dp_prev / denom;
            }
            let pb = select(prev, cur, from_cur);
            let po = select(cur, prev, from_cur);
            let lb = select((*poly).lambda[i], (*poly).lambda[j], from_cur);
            let lo = select((*poly).lambda[j], (*poly).lambda[i], from_cur);
            out.p[out.n] = pb + (po - pb) * t;
            out.lambda[out.n] = lb + (lo - lb) * t;
            out.original[out.n] = 0u;
            out.n++;
        }
    }
    *poly = out;
}

// setup.rs `raster::snap`: to 1/256 pixel, halves to even, the centre
// offset taken off first; the result in 1/256-pixel units (an integer,
// exact in f32 within `NDC_BOUND`).
fn snap_fixed(v: f32) -> f32 {
    return round((v - 0.5) * 256.0) + 128.0;
}

// setup.rs `window_xy`, snapped: (x, y) in 1/256 pixel, y down, and 1/w.
fn to_screen(p: vec4<f32>, original: u32) -> vec3<f32> {
    let iw = 1.0 / p.w;
    let nx = clamp(p.x * iw, -NDC_BOUND, NDC_BOUND);
    let ny = clamp(p.y * iw, -NDC_BOUND, NDC_BOUND);
    let sx = f32(globals.width) * 0.5;
    let sy = f32(globals.height) * -0.5;
    let tx = sx;
    let ty = -sy;
    var x: f32;
    var y: f32;
    if original != 0u {
        x = fma(nx, sx, tx);
        y = fma(ny, sy, ty);
    } else {
        x = nx * sx + tx;
        y = ny * sy + ty;
    }
    return vec3<f32>(snap_fixed(x), snap_fixed(y), iw);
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
    poly.original = array<u32, 9>(1u, 1u, 1u, 0u, 0u, 0u, 0u, 0u, 0u);
    return poly;
}

// shade.rs `weights` of triangle `c` at the centre of pixel (x, y).
fn pixel_weights(c: ClipTri, x: u32, y: u32) -> PixelWeights {
    var poly = whole_triangle(c);
    let mask = outside_mask(c);
    for (var k = 0u; k < 6u; k++) {
        if (mask & (1u << k)) != 0u && poly.n >= 3u {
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
    let v0 = to_screen(poly.p[0], poly.original[0]);
    for (var k = 1u; k + 1u < poly.n; k++) {
        let v1 = to_screen(poly.p[k], poly.original[k]);
        let v2 = to_screen(poly.p[k + 1u], poly.original[k + 1u]);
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
// polygon (a GPU with a guard band clips elsewhere than the CPU, and a
// near-clipped polygon's fan is its own), so its fragments are rebuilt as
// the A-buffer resolve rebuilds them. Perspective-
// correct attributes need no such care: clipping leaves them exact.
fn raster_fragment(in: VsOut) -> VsOut {
    let tri = triangles[in.prim];
    let m = materials[tri.material];
    if m.unlit != 0u || shading_mode(m) != 1u {
        return in;
    }
    let c = clip_tri(tri);
    if outside_mask(c) == 0u {
        return in;
    }
    let p = pixel_of(in);
    var r = refragment(fragment_key(in), p.x, p.y);
    r.position = in.position;
    return r;
}
