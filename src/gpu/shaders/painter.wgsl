// painter.wgsl: the painters (src/cpu/painter.rs). Triangles arrive in the
// painter's order (`draw_order`, computed on the host by
// `composite::painter`) and are over-blended by the fixed-function blender:
// colour `c + (1 - a) * dst` (per channel with dual-source blending, see
// painter_dual.wgsl; with the source alpha otherwise), and, in a second
// pass over the same order, the per-channel transmittance `(1 - a) * T`.
// `cs_painter_finish` derives the alpha as `composite::finish_over` does.

@group(2) @binding(0) var painter_color: texture_2d<f32>;
@group(2) @binding(1) var painter_trans: texture_2d<f32>;

// Scalar opacity only (every channel equal): blend One, OneMinusSrcAlpha.
@fragment
fn fs_painter_color(in: VsOut, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
    if culled(in, front) || !in_front_of_opaque(in, fragment_key(in)) {
        discard;
    }
    let f = shade(raster_fragment(in));
    return vec4<f32>(f.color, f.opacity.x);
}

// Blend Zero, OneMinusSrc: T *= 1 - a per channel. Counts the fragments.
@fragment
fn fs_painter_transmittance(in: VsOut, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
    if culled(in, front) || !in_front_of_opaque(in, fragment_key(in)) {
        discard;
    }
    atomicAdd(&counters[COUNTER_FRAGMENTS], 1u);
    return vec4<f32>(shade_opacity(in), 0.0);
}

@compute @workgroup_size(64)
fn cs_painter_finish(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = flat_index(gid, nwg);
    if i >= globals.width * globals.height {
        return;
    }
    let xy = vec2<i32>(i32(i % globals.width), i32(i / globals.width));
    let acc = Accum(textureLoad(painter_color, xy, 0).xyz, textureLoad(painter_trans, xy, 0).xyz);
    out_pixels[i] = finish_over(acc, textureLoad(opaque_color, xy, 0).w);
}
