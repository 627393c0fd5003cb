// key.wgsl: the depth of the (depth, primitive id) sort key, computed as
// the CPU computes it, bit for bit (`depth_at` in src/cpu/shade.rs over
// `ScreenTri` in src/cpu/raster.rs), for devices with 64-bit shader
// arithmetic (`Features::SHADER_F64 | SHADER_INT64`; lavapipe has both).
// Every pass that keys a fragment (opaque, A-buffer count and store,
// peel, z-buffer count) calls `key_depth`, so coincident faces are
// ordered as on the CPU: the hardware's interpolated depth differs from
// the CPU's in the last bits, and where two faces lie on each other that
// bit alone decides their order (issue 12: 8.6% of a CSG model's pixels
// off by more than 1/255). Without those features key_hardware.wgsl takes
// this file's place (the hardware's depth, the order of coincident faces
// then left to rounding).
//
// 1. The triangle is clipped and its vertices snapped as on the CPU
//    (clip.wgsl), depth z/w per vertex as setup.rs computes it.
// 2. The fan piece (0, k, k + 1) whose exact integer edge functions
//    (i64, as raster.rs `edge`) cover the pixel centre under the top-left
//    rule is the CPU's screen triangle for this pixel; its vertices are
//    reordered as `ScreenTri::new` reorders them (1 and 2 swapped when
//    clockwise), because the dot product's order of addition follows them.
// 3. Weights `(e as f64 * (1 / area as f64)) as f32`, as
//    `ScreenTri::weights`; depth `w0 z0 + w1 z1 + w2 z2` in f32, each
//    product rounded on its own (`mul_rn`, so that no compiler can
//    contract it), clamped to [0, 1].
// A fragment the hardware drew but no piece covers (coverage differs:
// never seen on lavapipe, see clip.wgsl) keeps the hardware's depth.

// a * b rounded once to f32: the product of two f32 is exact in f64.
fn mul_rn(a: f32, b: f32) -> f32 {
    return f32(f64(a) * f64(b));
}

// a * b + c rounded once, Rust's `f32::mul_add`. WGSL's `fma` is not fused
// on llvmpipe (measured: 5,440 of 20,000 random triples differed from
// `mul_add`). The product is exact in f64; the sum is rounded to odd (its
// rounding error, from Knuth's two-sum, decides the last bit), and an f64
// rounded to odd rounds to f32 as the exact value would.
fn fma_rn(a: f32, b: f32, c: f32) -> f32 {
    let p = f64(a) * f64(b);
    let q = f64(c);
    let s = p + q;
    let bq = s - p;
    let err = (p - (s - bq)) + (q - bq);
    var bits = bitcast<u64>(s);
    if err != 0.0lf && (bits & 1lu) == 0lu {
        if (err > 0.0lf) == (s > 0.0lf) {
            bits += 1lu;
        } else {
            bits -= 1lu;
        }
    }
    return f32(bitcast<f64>(bits));
}

// raster.rs `edge`: E_ab(p), exact.
fn edge_i64(ax: i64, ay: i64, bx: i64, by: i64, px: i64, py: i64) -> i64 {
    return (px - ax) * (by - ay) - (py - ay) * (bx - ax);
}

// raster.rs `is_top_left`, as an edge bias: 0 on a top or left edge, -1 otherwise.
fn edge_bias(dx: i64, dy: i64) -> i64 {
    if (dy == 0li && dx < 0li) || dy > 0li {
        return 0li;
    }
    return -1li;
}

// A polygon vertex on the screen: fixed-point position and depth z/w.
struct KeyVert {
    x: i64,
    y: i64,
    z: f32,
}

fn key_vert(p: vec4<f32>, original: u32) -> KeyVert {
    let s = to_screen(p, original);
    return KeyVert(i64(s.x), i64(s.y), clamp(p.z * s.z, 0.0, 1.0));
}

// The depth of piece (a, b, c) at the pixel centre (cx, cy) in fixed
// point, or a negative value when the piece does not cover it.
fn piece_depth(a_in: KeyVert, b_in: KeyVert, c_in: KeyVert, cx: i64, cy: i64) -> f32 {
    let area_signed = edge_i64(a_in.x, a_in.y, b_in.x, b_in.y, c_in.x, c_in.y);
    if area_signed == 0li {
        return -1.0;
    }
    let a = a_in;
    var b = b_in;
    var c = c_in;
    if area_signed < 0li {
        b = c_in;
        c = b_in;
    }
    let e0 = edge_i64(a.x, a.y, b.x, b.y, cx, cy);
    let e1 = edge_i64(b.x, b.y, c.x, c.y, cx, cy);
    let e2 = edge_i64(c.x, c.y, a.x, a.y, cx, cy);
    let inside = e0 + edge_bias(b.x - a.x, b.y - a.y) >= 0li
        && e1 + edge_bias(c.x - b.x, c.y - b.y) >= 0li
        && e2 + edge_bias(a.x - c.x, a.y - c.y) >= 0li;
    if !inside {
        return -1.0;
    }
    let inv = 1.0lf / f64(abs(area_signed));
    let w0 = f32(f64(e1) * inv);
    let w1 = f32(f64(e2) * inv);
    let w2 = f32(f64(e0) * inv);
    return clamp(mul_rn(w0, a.z) + mul_rn(w1, b.z) + mul_rn(w2, c.z), 0.0, 1.0);
}

// The sort key's depth of fragment `in`: the CPU's `depth_at`. A triangle
// inside every plane (nearly all) is its own one piece and needs no
// polygon: the clipping path's arrays are slow on llvmpipe (they live in
// memory, indexed per lane), and took the A-buffer on `spheres` at
// 512x512 from 1.9 s to 20 s when every fragment went through them.
fn key_depth(in: VsOut) -> f32 {
    let c = clip_tri(triangles[in.prim]);
    let px = vec2<u32>(in.position.xy);
    let cx = i64(px.x) * 256li + 128li;
    let cy = i64(px.y) * 256li + 128li;
    var d = -1.0;
    if outside_mask(c) == 0u {
        d = piece_depth(key_vert(c.c0, 1u), key_vert(c.c1, 1u), key_vert(c.c2, 1u), cx, cy);
    } else {
        d = clipped_depth(c, cx, cy);
    }
    if d >= 0.0 {
        return d;
    }
    return clamp(in.position.z, 0.0, 1.0);
}

// `key_depth` of a triangle that clipping cuts: the fan piece covering
// (cx, cy), negative when none does.
fn clipped_depth(c: ClipTri, cx: i64, cy: i64) -> f32 {
    let poly = clip_triangle(c);
    if poly.n >= 3u {
        let v0 = key_vert(poly.p[0], poly.original[0]);
        for (var k = 1u; k + 1u < poly.n; k++) {
            let d = piece_depth(v0, key_vert(poly.p[k], poly.original[k]), key_vert(poly.p[k + 1u], poly.original[k + 1u]), cx, cy);
            if d >= 0.0 {
                return d;
            }
        }
    }
    return -1.0;
}
