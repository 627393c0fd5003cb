// clip.wgsl: the vertex stage's geometry, mirroring src/vertex/clip.rs
// (and `snap` in src/cpu/raster.rs, the CPU's half), so that the shaders can place a triangle on the
// screen exactly where the CPU does. Used by the vertex shader
// (vertex.wgsl: the clip-space position), the A-buffer resolve
// (refragment.wgsl: barycentrics) and the sort key (key.wgsl).
//
// 1. `clip_point`: the view-projection product in glam's order,
//    ((c0 x + c1 y) + c2 z) + c3, each operation rounded. WGSL's
//    `mat4x4 * vec4` is another order on llvmpipe: measured on lavapipe,
//    15,092 of 20,000 random points differed from the CPU's in some last
//    bit, and such a bit moves a snapped vertex by 1/256 pixel now and
//    then, which flipped pixel centres lying within that step of an edge
//    (AlphaBlendModeTest: (184, 162) at 256x256, and a row of pixels along
//    one long edge near y = 321..325 at 512x512; with this order, none).
//    Written out, 0 of 20,000 differed (llvmpipe does not contract a
//    multiply and an add).
// 2. Clipping as the CPU clips (Sutherland-Hodgman in homogeneous
//    coordinates against `|x|, |y| <= w`, `0 <= z <= w`, planes in Mesa's
//    order, only those an original vertex is outside, new vertices from
//    the edge's end nearer the plane), each clipped vertex carrying its
//    barycentrics in the original triangle (`lambda`).
// 3. `to_screen`: setup.rs `window_xy` (the viewport transform, fused for
//    original vertices through `fma_rn`, see key.wgsl) and raster.rs
//    `snap`, in 1/256 pixel.

// setup.rs `NDC_BOUND`.
const NDC_BOUND: f32 = 2.0;
// A triangle clipped by six planes has at most 3 + 6 vertices.
const MAX_CLIP_VERTS: u32 = 9u;

// The clip-space positions of a triangle's vertices.
struct ClipTri {
    c0: vec4<f32>,
    c1: vec4<f32>,
    c2: vec4<f32>,
}

// glam's `Mat4 * Vec4` with w = 1 (see 1.).
fn clip_point(m: mat4x4<f32>, p: vec3<f32>) -> vec4<f32> {
    return ((m[0] * p.x + m[1] * p.y) + m[2] * p.z) + m[3];
}

fn clip_tri(tri: GpuTriangle) -> ClipTri {
    return ClipTri(
        clip_point(globals.view_proj, vertices[tri.v0].position.xyz),
        clip_point(globals.view_proj, vertices[tri.v1].position.xyz),
        clip_point(globals.view_proj, vertices[tri.v2].position.xyz),
    );
}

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

// setup.rs `clip_triangle`: the planes some vertex is outside, in order.
// Fewer than 3 vertices: nothing of it in view (the CPU drops it).
fn clip_triangle(c: ClipTri) -> ClipPoly {
    var poly = whole_triangle(c);
    let mask = outside_mask(c);
    for (var k = 0u; k < 6u; k++) {
        if (mask & (1u << k)) != 0u && poly.n >= 3u {
            clip_polygon(&poly, k);
        }
    }
    return poly;
}

// raster.rs `snap`: to 1/256 pixel, halves to even, the centre offset
// taken off first; the result in 1/256-pixel units (an integer, exact in
// f32 within `NDC_BOUND`).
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
        x = fma_rn(nx, sx, tx);
        y = fma_rn(ny, sy, ty);
    } else {
        x = nx * sx + tx;
        y = ny * sy + ty;
    }
    return vec3<f32>(snap_fixed(x), snap_fixed(y), iw);
}
