// refragment.wgsl: rebuilds, from an A-buffer key (depth bits, primitive
// id) and its pixel, the `VsOut` the fragment shader saw, so that the
// resolve can shade after sorting (as src/cpu/abuffer.rs does) and the
// store pass need keep only the key. Mirrors `weights` in
// src/cpu/shade.rs; the clipping and window transform it starts from are
// clip.wgsl's:
//
// 1. The triangle is clipped as the CPU clips it (`clip_triangle`), each
//    clipped vertex carrying its barycentrics in the original triangle
//    (`lambda`). A triangle inside every plane is one piece, itself.
// 2. The polygon's vertices go to the screen as on the CPU (`to_screen`);
//    the fan piece (0, k, k + 1) containing the pixel centre
//    (x + 0.5, y + 0.5) gives the screen weights `s`,
//    perspective-corrected with the vertices' 1/w as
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
// whose weights agree there up to rounding. Depth is the key's, which
// key.wgsl computes as the CPU does, bit for bit (exact integer edges,
// the top-left rule, f64 weights).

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

// shade.rs `weights` of triangle `c` at the centre of pixel (x, y).
fn pixel_weights(c: ClipTri, x: u32, y: u32) -> PixelWeights {
    var poly = clip_triangle(c);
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
