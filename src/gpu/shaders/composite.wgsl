// composite.wgsl: mirrors src/composite/operators.rs: the over and under
// operators on premultiplied colour with per-channel opacity, one line each,
// written as the same plain multiply-adds (the shader compiler may fuse
// them; rustc does not: a last-bit difference the tests allow for).

struct Accum {
    color: vec3<f32>,
    transmittance: vec3<f32>,
}

fn accum_clear() -> Accum {
    return Accum(vec3<f32>(0.0), vec3<f32>(1.0));
}

fn accum_is_opaque(a: Accum) -> bool {
    return all(a.transmittance == vec3<f32>(0.0));
}

fn under(acc: Accum, f: Fragment) -> Accum {
    return Accum(acc.transmittance * f.color + acc.color, acc.transmittance * (vec3<f32>(1.0) - f.opacity));
}

fn over(f: Fragment, dst: Accum) -> Accum {
    let t = vec3<f32>(1.0) - f.opacity;
    return Accum(t * dst.color + f.color, t * dst.transmittance);
}

fn finish(acc: Accum, base: vec4<f32>) -> vec4<f32> {
    let c = acc.transmittance * base.xyz + acc.color;
    let t = (acc.transmittance.x + acc.transmittance.y + acc.transmittance.z) / 3.0;
    return vec4<f32>(c, 1.0 - t * (1.0 - base.w));
}

fn finish_over(acc: Accum, base_alpha: f32) -> vec4<f32> {
    let t = (acc.transmittance.x + acc.transmittance.y + acc.transmittance.z) / 3.0;
    return vec4<f32>(acc.color, 1.0 - t * (1.0 - base_alpha));
}

fn painter_start(base: vec4<f32>) -> Accum {
    return Accum(base.xyz, vec3<f32>(1.0));
}

// The (depth, primitive id) order key as two u32 (high, low), -0.0
// canonicalised to +0.0 as `fragment::sort_key` does.
fn sort_key(depth: f32, prim: u32) -> vec2<u32> {
    let d = select(depth, 0.0, depth <= 0.0);
    return vec2<u32>(bitcast<u32>(d), prim);
}

fn key_less(a: vec2<u32>, b: vec2<u32>) -> bool {
    return a.x < b.x || (a.x == b.x && a.y < b.y);
}

// composite::peel::next_bound: strictly behind `key` (64-bit increment).
fn next_bound(key: vec2<u32>) -> vec2<u32> {
    if key.y == 0xffffffffu {
        return vec2<u32>(key.x + 1u, 0u);
    }
    return vec2<u32>(key.x, key.y + 1u);
}
