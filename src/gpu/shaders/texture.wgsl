// texture.wgsl: mirrors src/shading/texture.rs. Bilinear sampling done in
// the shader from a storage buffer of linear f32 texels (not hardware
// sampling, whose filtering precision is implementation-defined), texel
// centres at +0.5, wrap modes per axis (0 repeat, 1 mirrored repeat,
// 2 clamp to edge). The CPU reduces coordinates in f64; here it is f32, so
// the fractional weight can differ in the last bits for large coordinates.
// Only variants with a textured material have it (src/gpu/variants.rs).
//#if textures

fn wrap_texel(i: i32, n: u32, mode: u32) -> u32 {
    let ni = i32(n);
    var r: i32;
    if mode == 0u {
        r = ((i % ni) + ni) % ni;
    } else if mode == 1u {
        let p = ((i % (2 * ni)) + 2 * ni) % (2 * ni);
        r = select(2 * ni - 1 - p, p, p < ni);
    } else {
        r = clamp(i, 0, ni - 1);
    }
    return u32(r);
}

fn reduce_coord(c: f32, mode: u32) -> f32 {
    if mode == 0u {
        return c - floor(c);
    } else if mode == 1u {
        return c - 2.0 * floor(c * 0.5);
    }
    return clamp(c, -1.0, 2.0);
}

fn texel_at(t: GpuTexture, xi: i32, yi: i32) -> vec4<f32> {
    let x = wrap_texel(xi, t.width, t.wrap_u);
    let y = wrap_texel(yi, t.height, t.wrap_v);
    return texels[t.offset + y * t.width + x];
}

// glam's `lerp`: `a * (1 - s) + b * s` (WGSL's `mix` leaves the form open).
fn lerp4(a: vec4<f32>, b: vec4<f32>, s: f32) -> vec4<f32> {
    return a * (1.0 - s) + b * s;
}

fn sample_bilinear(t: GpuTexture, uv_in: vec2<f32>) -> vec4<f32> {
    var uv = uv_in;
    if !(is_finite(uv.x) && is_finite(uv.y)) {
        uv = vec2<f32>(0.0);
    }
    let x = reduce_coord(uv.x, t.wrap_u) * f32(t.width) - 0.5;
    let y = reduce_coord(uv.y, t.wrap_v) * f32(t.height) - 0.5;
    let x0 = floor(x);
    let y0 = floor(y);
    let fx = x - x0;
    let fy = y - y0;
    let xi = i32(x0);
    let yi = i32(y0);
    let top = lerp4(texel_at(t, xi, yi), texel_at(t, xi + 1, yi), fx);
    let bottom = lerp4(texel_at(t, xi, yi + 1), texel_at(t, xi + 1, yi + 1), fx);
    return lerp4(top, bottom, fy);
}
//#endif
