// opaque.wgsl: the opaque pass (src/cpu/opaque.rs), shared by every
// strategy. Drawn in primitive order with a `Less` depth test, so the first
// (lowest-id) primitive wins depth ties as on the CPU; masked materials are
// alpha tested. The depth tested is the key's (`frag_depth`, key.wgsl's,
// the CPU's), not the hardware's, so that coincident opaque faces hide
// each other as on the CPU. It writes the shaded base colour and the
// winner's (depth, primitive id) key, which later passes read to hide
// what is behind.

struct OpaqueOut {
    @location(0) color: vec4<f32>,
    @location(1) key: vec2<u32>,
    @builtin(frag_depth) depth: f32,
}

@fragment
fn fs_opaque(in: VsOut, @builtin(front_facing) front: bool) -> OpaqueOut {
    if culled(in, front) {
        discard;
    }
    let m = materials[triangles[in.prim].material];
    if m.alpha_mode == 1u && !alpha_test(m, alpha_at(in)) {
        discard;
    }
    let f = shade(raster_fragment(in));
    let key = fragment_key(in);
    return OpaqueOut(vec4<f32>(f.color, 1.0), key, bitcast<f32>(key.x));
}

// Counts the opaque fragments that are depth tested (`RenderStats::opaque_fragments`).
// Drawn into a target with an empty write mask (see the lavapipe pitfall).
@fragment
fn fs_opaque_count(in: VsOut, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
    if !culled(in, front) {
        atomicAdd(&counters[COUNTER_OPAQUE], 1u);
    }
    return vec4<f32>(0.0);
}

// The zbuffer strategy (src/gpu/zbuffer.rs): counts the translucent
// fragments in front of the opaque surface in one counter, so that a frame
// with any is refused rather than drawn without them.
@fragment
fn fs_zbuffer_count(in: VsOut, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
    if !culled(in, front) && in_front_of_opaque(in, fragment_key(in)) {
        atomicAdd(&counters[COUNTER_FRAGMENTS], 1u);
    }
    return vec4<f32>(0.0);
}

// The zbuffer strategy's pixels: the opaque pass's colour, composited with
// nothing (`finish` of an empty accumulator, as the CPU's z-buffer tile).
@compute @workgroup_size(64)
fn cs_zbuffer_finish(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = flat_index(gid, nwg);
    if i >= globals.width * globals.height {
        return;
    }
    let x = i % globals.width;
    let y = i / globals.width;
    let base = textureLoad(opaque_color, vec2<i32>(i32(x), i32(y)), 0);
    out_pixels[i] = finish(accum_clear(), base);
}
