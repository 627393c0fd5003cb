// texture.wgsl: mirrors src/shading/texture.rs. Trilinear sampling over the
// mip chain, done in the shader from a storage buffer of linear f32 texels
// (not hardware sampling, whose filtering precision is
// implementation-defined): each level bilinear, texel centres at +0.5, wrap
// modes per axis (0 repeat, 1 mirrored repeat, 2 clamp to edge); the level
// of detail from the analytic uv derivatives (`uv_derivatives` in
// interpolate.wgsl), as on the CPU. The CPU reduces coordinates in f64;
// here it is f32, so the fractional weight can differ in the last bits for
// large coordinates. Only variants with a textured material have it
// (src/gpu/variants.rs).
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

// One level of a texture: its first texel and size (the CPU's `Texture::level`).
struct TexLevel {
    offset: u32,
    width: u32,
    height: u32,
}

fn texture_level(ti: u32, k: u32) -> TexLevel {
    let t = textures[ti];
    return TexLevel(textures[ti].level_offsets[k], max(t.width >> k, 1u), max(t.height >> k, 1u));
}

fn texel_at(t: GpuTexture, l: TexLevel, xi: i32, yi: i32) -> vec4<f32> {
    let x = wrap_texel(xi, l.width, t.wrap_u);
    let y = wrap_texel(yi, l.height, t.wrap_v);
    return texels[l.offset + y * l.width + x];
}

// glam's `lerp`: `a * (1 - s) + b * s` (WGSL's `mix` leaves the form open).
fn lerp4(a: vec4<f32>, b: vec4<f32>, s: f32) -> vec4<f32> {
    return a * (1.0 - s) + b * s;
}

fn sample_bilinear(t: GpuTexture, l: TexLevel, uv_in: vec2<f32>) -> vec4<f32> {
    var uv = uv_in;
    if !(is_finite(uv.x) && is_finite(uv.y)) {
        uv = vec2<f32>(0.0);
    }
    let x = reduce_coord(uv.x, t.wrap_u) * f32(l.width) - 0.5;
    let y = reduce_coord(uv.y, t.wrap_v) * f32(l.height) - 0.5;
    let x0 = floor(x);
    let y0 = floor(y);
    let fx = x - x0;
    let fy = y - y0;
    let xi = i32(x0);
    let yi = i32(y0);
    let top = lerp4(texel_at(t, l, xi, yi), texel_at(t, l, xi + 1, yi), fx);
    let bottom = lerp4(texel_at(t, l, xi, yi + 1), texel_at(t, l, xi + 1, yi + 1), fx);
    return lerp4(top, bottom, fy);
}

fn texture_lod(t: GpuTexture, d: UvDerivatives) -> f32 {
    let size = vec2<f32>(f32(t.width), f32(t.height));
    let ex = d.dx * size;
    let ey = d.dy * size;
    let lx = sqrt(dot(ex, ex));
    let ly = sqrt(dot(ey, ey));
    let max_lod = f32(t.levels - 1u);
    if !(is_finite(lx) && is_finite(ly)) {
        return max_lod;
    }
    let rho = max(lx, ly);
    if rho > 1.0 {
        return min(log2(rho), max_lod);
    }
    return 0.0;
}

fn sample_trilinear(ti: u32, uv: vec2<f32>, d: UvDerivatives) -> vec4<f32> {
    let t = textures[ti];
    if t.levels <= 1u {
        return sample_bilinear(t, texture_level(ti, 0u), uv);
    }
    let lod = texture_lod(t, d);
    let l0 = floor(lod);
    let f = lod - l0;
    let k = u32(l0);
    let a = sample_bilinear(t, texture_level(ti, k), uv);
    if f > 0.0 {
        return lerp4(a, sample_bilinear(t, texture_level(ti, k + 1u), uv), f);
    }
    return a;
}
//#endif
